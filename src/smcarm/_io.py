"""Atomic file writes: a file appears complete or not at all."""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path


def _umask() -> int:
    """The process umask, read without changing it (os.umask would race other threads)."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    return 0o022


@contextlib.contextmanager
def atomic_target(path):
    """Yield a temporary path beside ``path``; on success rename it over ``path``
    (``os.replace``), on failure remove it. The file gets the permissions an ordinary
    ``open`` would give (``mkstemp`` creates it private)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        yield tmp
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write(path, write) -> Path:
    """Call ``write(binary_file)`` on a temporary file, then rename it over ``path``."""
    with atomic_target(path) as tmp:
        with open(tmp, "wb") as f:
            write(f)
    return Path(path)


def atomic_text(path, text: str) -> Path:
    return atomic_write(path, lambda f: f.write(text.encode()))


def disk_full(exc: BaseException) -> bool:
    """Whether ``exc`` says the disk (or the user's quota) is full: an ``OSError``
    ENOSPC/EDQUOT, or SQLite's "database or disk is full" (as sqlite3 raises it, or
    wrapped by SQLAlchemy, Optuna's storage, in ``.orig``)."""
    import errno
    import sqlite3

    while exc is not None:
        if isinstance(exc, OSError) and exc.errno in (errno.ENOSPC, errno.EDQUOT):
            return True
        if isinstance(exc, sqlite3.OperationalError) and "full" in str(exc):
            return True
        exc = getattr(exc, "orig", None) or exc.__cause__
    return False


class DiskFull(OSError):
    """The disk filled up during a study: one line saying what is kept (``kept``) and
    how to go on."""

    def __init__(self, root, kept: str):
        import errno
        super().__init__(errno.ENOSPC, f"the disk holding {root} is full; {kept}: free space "
                         f"and rerun the same command with --resume to continue")

    def __str__(self) -> str:
        return self.strerror
