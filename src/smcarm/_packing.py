"""Packed vectors laid out by one declaration: the one place where starts are counted.

A declaration lists a packed vector's blocks in order, each as ``(name, *size)`` with
its size given as integer coefficients of the vector's dimensions -- most packs as
(entries per joint, scalar entries), the run's state and output rows as (per joint,
per controller state, scalar). `starts` adds the sizes up into each block's start, in
the same coefficients, and the kernels read an index with `joint_at` (a n + b) or
`at` (a n + c nc + b). The starts are module constants, so the compiler folds them:

    FRICTION = (("law", 0, 1), ("epsilon", 0, 1), ("viscous", 1, 0), ("coulomb", 1, 0))
    F_LAW, F_EPSILON, F_VISCOUS, F_COULOMB = starts(FRICTION).values()   # and "end"
    b_j = fp[joint_at(F_VISCOUS, n) + j]

`pack` builds a vector from its declaration and one value (or sequence) per block,
checking each block's size, so the Python side cannot drift from the kernels' side.

A work array whose blocks have sizes known only at run time (the scratch, the
estimators' states, a trajectory's breaks and coefficients) declares their names in
order, with a kernel returning their sizes in that order, and takes its views with
`block`:

    SCRATCH = ("ref", "u", ...)                 # the declaration's names
    R_REF, R_U, ... = range(len(SCRATCH))
    sizes = scratch_sizes(n, nc)                # one size per name
    ref = block(sw, sizes, R_REF)
"""

from __future__ import annotations

import numpy as np

from smcarm._jit import kernel


def starts(blocks, head: int = 0, width: int = 2) -> dict[str, tuple[int, ...]]:
    """Each block's start as ``width`` coefficients (missing trailing ones are 0), in
    declaration order, then ``"end"`` (the vector's size); ``head`` scalar entries come
    before the first block."""
    out, at = {}, (0,) * (width - 1) + (head,)
    for name, *size in blocks:
        if name == "end" or name in out:
            raise ValueError(f"block {name!r}: a declaration's names are its own and not 'end'")
        if len(size) > width:
            raise ValueError(f"block {name!r}: {len(size)} size coefficients, at most {width}")
        out[name] = at
        at = tuple(a + b for a, b in zip(at, (*size, *(0,) * (width - len(size)))))
    out["end"] = at
    return out


def index(where, *dims: int) -> int:
    """The entry a n + ... + b of a start ``where`` for the vector's dimensions
    ``dims`` (Python's copy of `joint_at` and `at`)."""
    return sum(a * d for a, d in zip(where, dims)) + where[-1]


def pack(blocks, n: int, **values) -> np.ndarray:
    """The float vector of a (per joint, scalar) declaration for n joints, block by
    block in declaration order: a number for a one-entry block, a sequence of the
    block's size otherwise. A missing or wrongly sized block is a `ValueError`."""
    out = []
    for name, *size in blocks:
        if name not in values:
            raise ValueError(f"pack: no value for block {name!r}")
        want = index(tuple(size), n)
        got = np.atleast_1d(np.asarray(values.pop(name), dtype=float)).ravel()
        if got.size != want:
            raise ValueError(f"pack: block {name!r} has {got.size} entries, its "
                             f"declaration {want} for n = {n}")
        out.append(got)
    if values:
        raise ValueError(f"pack: no block named {sorted(values)!r} in the declaration")
    return np.concatenate(out) if out else np.empty(0)


@kernel(inline="always")
def joint_at(where, n):
    """The index a n + b of a start (a, b) of `starts`, for n joints."""
    return where[0] * n + where[1]


@kernel(inline="always")
def at(where, n, nc):
    """The index a n + c nc + b of a start (a, c, b) of `starts` with ``width=3``, for
    n joints and nc controller states."""
    return where[0] * n + where[1] * nc + where[2]


@kernel(inline="always")
def start(sizes, i):
    """Where block i of a run-time declaration starts: the sum of the sizes before it."""
    at = 0
    for j in range(i):
        at += sizes[j]
    return at


@kernel(inline="always")
def block(buf, sizes, i):
    """Block i of ``buf`` packed as ``sizes`` (a tuple of ints, one per block in order)."""
    at = start(sizes, i)
    return buf[at:at + sizes[i]]


@kernel(inline="always")
def total(sizes):
    """The packed array's size."""
    return start(sizes, len(sizes))
