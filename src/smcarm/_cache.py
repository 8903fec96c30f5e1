"""Where compiled kernels are cached: one folder per version of the package source.

numba keys each cached function on its own file only, so a kernel that calls a
changed function in another file would load stale machine code. Keying the
whole cache on a hash of every source file makes any edit recompile everything
(once), and an unchanged install start in well under a second.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path


def configure() -> Path:
    import numba

    root = Path(__file__).parent
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        digest.update(path.relative_to(root).as_posix().encode())
        digest.update(path.read_bytes())
    base = Path(os.environ.get("SMCARM_CACHE_DIR")
                or Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "smcarm")
    folder = base / f"numba-{numba.__version__}-{digest.hexdigest()[:16]}"
    numba.config.CACHE_DIR = str(folder)
    return folder
