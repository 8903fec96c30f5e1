"""Packed work arrays cut by one declaration: a kernel states each array's blocks once,
as a tuple of names and a kernel returning their sizes in that order, and takes its
views with `block` -- no offsets counted by hand.

    SCRATCH = ("ref", "u", ...)                 # the declaration's names
    R_REF, R_U, ... = range(len(SCRATCH))
    sizes = scratch_sizes(n, nc)                # one size per name
    ref = block(sw, sizes, R_REF)
"""

from __future__ import annotations

from smcarm._jit import kernel


@kernel(inline="always")
def start(sizes, i):
    """Where block i starts: the sum of the sizes before it."""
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


@kernel(inline="always")
def at(where, n, nc):
    """The index a n + c nc + b of a start (a, c, b) of `layout.STATE_AT` or
    `layout.ROW_AT`, for n joints and nc controller states (constants fold)."""
    return where[0] * n + where[1] * nc + where[2]


@kernel(inline="always")
def joint_at(where, n):
    """The index a n + b of a start (a, b) of `layout.joint_starts`, for n joints."""
    return where[0] * n + where[1]
