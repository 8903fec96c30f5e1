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

numba is imported when a kernel is first needed, not when its module is imported:
importing numba costs about 0.2 s, and reading a scenario, ``smcarm --help`` or
drawing figures calls no kernel. Until then a kernel is a `Deferred` placeholder; the
first call of any kernel from Python, the first compiled function that refers to one
(numba types it through ``_numba_type_``), or `materialize` turns every placeholder
into its numba dispatcher and puts the dispatcher in the placeholder's place in every
``smcarm`` module. A kernel module imported after that gets dispatchers directly.
"""

from __future__ import annotations

import functools
import sys
import threading

import numpy as np

_PENDING: list[Deferred] = []
_LOCK = threading.RLock()
_NJIT: list = []  # [numba.njit] once numba is in use


def _options() -> dict:
    from numba.core.options import DefaultOptions

    # ``_nrt`` is numba's switch for its runtime's reference counting, there since the
    # runtime was introduced; should a numba version drop it, kernels still run, slower
    no_refcount = {"_nrt": False} if hasattr(DefaultOptions, "_nrt") else {}
    return dict(cache=True, error_model="numpy", **no_refcount)


def _opts() -> dict:
    """`OPTIONS`, read from numba on first use."""
    options = globals().get("OPTIONS")
    if options is None:
        options = globals()["OPTIONS"] = _options()
    return options


def __getattr__(name):
    if name == "OPTIONS":  # numba's options are read when first asked for (imports numba)
        return _opts()
    raise AttributeError(f"module 'smcarm._jit' has no attribute {name!r}")


class Deferred:
    """A kernel whose numba dispatcher is made on first use (see the module's notes).

    Calling it, or reading any dispatcher attribute (``signatures``, ``targetoptions``,
    ...), makes the dispatcher; ``py_func`` is the Python function.
    """

    def __init__(self, fn, options: dict):
        functools.update_wrapper(self, fn)
        self.py_func = fn
        self.options = options
        self.dispatcher = None

    def _real(self):
        if self.dispatcher is None:
            materialize()
            if self.dispatcher is None:  # made by hand, not by `kernel`
                self._make()
        return self.dispatcher

    def _make(self):
        if self.dispatcher is None:
            self.dispatcher = _njit()(self.py_func, **_opts(), **self.options)
        return self.dispatcher

    def __call__(self, *args, **kwargs):
        return self._real()(*args, **kwargs)

    @property
    def _numba_type_(self):  # how numba types a global, closure or argument holding this
        return self._real()._numba_type_

    def __getattr__(self, name):
        if name.startswith("__") or name in ("py_func", "options", "dispatcher"):
            raise AttributeError(name)
        return getattr(self._real(), name)

    def __reduce__(self):  # pickled by name, as a function is
        return (_resolve, (self.py_func.__module__, self.py_func.__qualname__))

    def __repr__(self):
        return f"<smcarm kernel {self.py_func.__module__}.{self.py_func.__qualname__} (deferred)>"


def _resolve(module: str, qualname: str):
    import importlib

    obj = importlib.import_module(module)
    for part in qualname.split("."):
        obj = getattr(obj, part)
    return obj


def _njit():
    if not _NJIT:
        from numba import njit

        _NJIT.append(njit)
    return _NJIT[0]


def materialize() -> None:
    """Make the numba dispatcher of every kernel defined so far (imports numba; compiles
    nothing: numba compiles a dispatcher on its first call, or loads it from the cache),
    and put each in its placeholder's place in the ``smcarm`` modules."""
    with _LOCK:
        if not _PENDING:
            return
        while _PENDING:
            _PENDING.pop()._make()
        for name, module in list(sys.modules.items()):
            if name == "smcarm" or name.startswith("smcarm."):
                space = vars(module)
                for attr, obj in list(space.items()):
                    if isinstance(obj, Deferred) and obj.dispatcher is not None:
                        space[attr] = obj.dispatcher


def kernel(fn=None, /, **options):
    """Compile ``fn`` as a scalar kernel; ``options`` add to `OPTIONS` (e.g. ``inline``).

    Returns numba's dispatcher when numba is in use already, otherwise a `Deferred`
    that becomes one on first use."""
    if fn is None:
        return lambda f: kernel(f, **options)
    with _LOCK:
        if _NJIT:
            return _njit()(fn, **_opts(), **options)
        d = Deferred(fn, options)
        _PENDING.append(d)
        return d


def offset(value: int) -> np.int64:
    """A layout offset as kernels should receive it. numba compiles a callee once per
    literal integer a kernel passes it (a 4 and a 0 make two machine-code copies of
    the whole call tree); a NumPy integer constant is typed int64, so one compiled
    version serves every offset."""
    return np.int64(value)
