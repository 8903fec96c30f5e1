"""Every scalar kernel is compiled through `smcarm._jit.kernel`.

The simulator's speed depends on it: with numba's reference counting on, each array
handed between kernels costs two atomic updates (30 % of a sampled-data run). Only
the run entry points, which allocate their work arrays, may use plain ``njit``.
"""

from __future__ import annotations

import sys

from numba.core.registry import CPUDispatcher

import smcarm  # noqa: F401  (imports every kernel module)
from smcarm import _jit

ALLOCATING = {"run_continuous", "run_sampled", "batch_continuous", "batch_sampled"}


def _dispatchers():
    _jit.materialize()  # kernels are numba dispatchers from their first use on
    for name, module in list(sys.modules.items()):
        if name.startswith("smcarm"):
            for attr, obj in vars(module).items():
                if isinstance(obj, CPUDispatcher) and obj.__module__ == name:
                    yield f"{name}.{attr}", obj


def test_kernels_are_compiled_without_reference_counting():
    found = dict(_dispatchers())
    assert len(found) > 40, "the kernel modules were not imported"
    assert _jit.OPTIONS.get("_nrt") is False, "this numba lost the _nrt option"
    offenders = [name for name, d in found.items()
                 if name.rsplit(".", 1)[1] not in ALLOCATING
                 and d.targetoptions.get("_nrt") is not False]
    assert not offenders, f"compiled with reference counting: {offenders}"
    for name, d in found.items():
        assert type(d._cache).__name__ != "NullCache", f"{name} is not cached on disk"


def twice(x):
    return 2.0 * x


_PLAIN = twice
twice = _DEFERRED = _jit.Deferred(twice, {})  # as `kernel` leaves it before numba is in use


def test_a_deferred_kernel_is_typed_by_numba_as_its_dispatcher():
    """A placeholder still held somewhere (a global, an argument) when compiled code refers
    to it is typed as its dispatcher (``_numba_type_``), so no call site depends on when
    numba was imported."""
    from numba import njit

    @njit
    def through_global(x):
        return _DEFERRED(x) + 1.0

    @njit
    def through_argument(f, x):
        return f(x)

    assert through_global(3.0) == 7.0
    assert through_argument(_DEFERRED, 4.0) == 8.0
    assert _DEFERRED(1.5) == 3.0 and _DEFERRED.py_func is _PLAIN
    assert isinstance(_DEFERRED.dispatcher, CPUDispatcher)
    import pickle
    assert pickle.loads(pickle.dumps(_DEFERRED)) is _DEFERRED
