"""How the scalar kernels are compiled: one decorator, so the options live in one place.

``kernel`` is `numba.njit` with

* ``cache=True``: machine code is kept on disk, per version of the source (`_cache`);
* ``error_model="numpy"``: x / 0 gives inf or nan as IEEE says, with no division
  checks in the loop (divergence is caught by the simulator's state check);
* no reference counting (numba's ``_nrt=False``): a kernel never allocates, and with
  counting on, every array handed from one kernel to another costs two atomic
  updates -- measured at 30 % of a sampled-data run. The run entry points that
  allocate their work arrays are compiled with plain ``njit`` and hand the arrays
  to kernels.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numba.core.options import DefaultOptions

# ``_nrt`` is numba's switch for its runtime's reference counting, there since the
# runtime was introduced; should a numba version drop it, kernels still run, slower
_NO_REFCOUNT = {"_nrt": False} if hasattr(DefaultOptions, "_nrt") else {}
OPTIONS = dict(cache=True, error_model="numpy", **_NO_REFCOUNT)


def kernel(fn=None, /, **options):
    """Compile ``fn`` as a scalar kernel; ``options`` add to `OPTIONS` (e.g. ``inline``)."""
    if fn is None:
        return lambda f: njit(f, **OPTIONS, **options)
    return njit(fn, **OPTIONS, **options)


def offset(value: int) -> np.int64:
    """A layout offset as kernels should receive it. numba compiles a callee once per
    literal integer a kernel passes it (a 4 and a 0 make two machine-code copies of
    the whole call tree); a NumPy integer constant is typed int64, so one compiled
    version serves every offset."""
    return np.int64(value)
