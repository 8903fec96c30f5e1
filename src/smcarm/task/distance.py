"""Signed distances of the collision shapes, by one deterministic method (numba kernels).

Why not coal
------------
coal's GJK/EPA answers for a capsule and a box differ in the last digits (up to about
1e-11 m) with what the process computed before -- even for fresh coal objects and a
fresh request and result per call: one unrelated first call changes most later
answers. A metric must not depend on what else a command computed, so the distances
of `smcarm.task.obstacles` are these instead: each a function of the two shapes'
poses alone, the same to the bit in every process on one machine.

Shapes
------
A shape is a kind (`SPHERE`, `CAPSULE`, `BOX`, `CYLINDER`) and three sizes: a
sphere (radius), a capsule (radius, half its segment's length), a box (half its side
lengths), a cylinder (radius, half its length), centred on its frame, axis z
(`smcarm.task.geometry`'s conventions). `_sdf` is each one's signed distance function
at a point of its frame: the distance from the shape outside, minus the distance to
its boundary inside.

The distance of a swept sphere
------------------------------
A sphere and a capsule are swept spheres: the points within a radius r of a segment
a -> b (a = b for a sphere). The signed distance of one from a shape C is

    D = min_{0 <= t <= 1} sdf_C(a + t (b - a)) - r.

Outside C it is the distance between the two, as coal computes it. Where they
overlap, -D is the depth of the deepest of the swept sphere's balls in C -- exact
for a sphere; for a capsule whose segment crosses C it can be less than the
translation that would part the two (coal's EPA depth): D lies in [coal's, 0]. So
D <= 0 exactly where the shapes touch, and D changes no faster than the shapes'
points move (sdf is 1-Lipschitz).

sdf_C is convex (C is), so along the segment it is convex in t, and `_swept` finds
its minimum by bisection on the sign of its slope (``grad sdf . (b - a)``, `_slope`):
`STEPS` halvings of [0, 1] keep a minimiser in a bracket of width 2^-STEPS, so the
least of sdf at the bracket's two ends is within |b - a| 2^-STEPS of the minimum
(about 2e-16 m per metre of segment). A pair is computed with the swept sphere
on the arm when the arm's shape is one, else on the obstacle (`pair_distances`);
a pair with no swept sphere (a URDF box or cylinder against a box or cylinder) is
not computed here (NaN: `smcarm.task.obstacles` hands it to coal).
"""

from __future__ import annotations

import math

import numpy as np

from smcarm._jit import kernel

SPHERE, CAPSULE, BOX, CYLINDER = 0, 1, 2, 3
#: Bisection steps along a segment (module docstring).
STEPS = 52


@kernel
def _sdf(kind, size, x, y, z):
    """Signed distance of the point (x, y, z) of the shape's frame from the shape."""
    if kind == SPHERE:
        return math.sqrt(x * x + y * y + z * z) - size[0]
    if kind == CAPSULE:
        w = z - min(max(z, -size[1]), size[1])
        return math.sqrt(x * x + y * y + w * w) - size[0]
    if kind == BOX:
        qx, qy, qz = abs(x) - size[0], abs(y) - size[1], abs(z) - size[2]
        ox, oy, oz = max(qx, 0.0), max(qy, 0.0), max(qz, 0.0)
        return math.sqrt(ox * ox + oy * oy + oz * oz) + min(max(qx, qy, qz), 0.0)
    qr, qz = math.sqrt(x * x + y * y) - size[0], abs(z) - size[1]
    orr, oz = max(qr, 0.0), max(qz, 0.0)
    return math.sqrt(orr * orr + oz * oz) + min(max(qr, qz), 0.0)


@kernel
def _slope(kind, size, x, y, z, dx, dy, dz):
    """A positive multiple of g . (dx, dy, dz), g a subgradient of `_sdf` at (x, y, z):
    its sign is that of sdf's slope along the direction."""
    if kind == SPHERE:
        return x * dx + y * dy + z * dz
    if kind == CAPSULE:
        return x * dx + y * dy + (z - min(max(z, -size[1]), size[1])) * dz
    if kind == BOX:
        qx, qy, qz = abs(x) - size[0], abs(y) - size[1], abs(z) - size[2]
        if qx > 0.0 or qy > 0.0 or qz > 0.0:  # outside: towards the nearest point
            return (math.copysign(max(qx, 0.0), x) * dx + math.copysign(max(qy, 0.0), y) * dy
                    + math.copysign(max(qz, 0.0), z) * dz)
        if qx >= qy and qx >= qz:  # inside: the nearest face's normal
            return math.copysign(1.0, x) * dx
        return math.copysign(1.0, y) * dy if qy >= qz else math.copysign(1.0, z) * dz
    rho = math.sqrt(x * x + y * y)
    qr, qz = rho - size[0], abs(z) - size[1]
    if qr > 0.0 or qz > 0.0:
        radial = max(qr, 0.0) / rho if qr > 0.0 else 0.0
        return radial * (x * dx + y * dy) + math.copysign(max(qz, 0.0), z) * dz
    return x * dx + y * dy if qr >= qz else math.copysign(1.0, z) * dz


@kernel
def _swept(kind, size, ax, ay, az, dx, dy, dz):
    """min over t in [0, 1] of sdf(a + t d) (module docstring)."""
    if dx == 0.0 and dy == 0.0 and dz == 0.0:  # a sphere
        return _sdf(kind, size, ax, ay, az)
    lo, hi = 0.0, 1.0
    for _ in range(STEPS):
        t = 0.5 * (lo + hi)
        if _slope(kind, size, ax + t * dx, ay + t * dy, az + t * dz, dx, dy, dz) > 0.0:
            hi = t
        else:
            lo = t
    return min(_sdf(kind, size, ax + lo * dx, ay + lo * dy, az + lo * dz),
               _sdf(kind, size, ax + hi * dx, ay + hi * dy, az + hi * dz))


@kernel
def _turn(R, x, y, z):
    """R^T (x, y, z)."""
    return (R[0, 0] * x + R[1, 0] * y + R[2, 0] * z,
            R[0, 1] * x + R[1, 1] * y + R[2, 1] * z,
            R[0, 2] * x + R[1, 2] * y + R[2, 2] * z)


@kernel
def _local(R, p, x, y, z):
    """R^T ((x, y, z) - p): a point of the base frame in the frame (R, p)."""
    return _turn(R, x - p[0], y - p[1], z - p[2])


@kernel
def _between(kind, size, R, p, sweep, Rs, ps):
    """D of the swept sphere ``sweep`` (a sphere's or capsule's sizes) posed at (Rs, ps)
    from the shape (kind, size) posed at (R, p)."""
    h = sweep[1]  # half the segment (0 for a sphere)
    cx, cy, cz = _local(R, p, ps[0], ps[1], ps[2])
    wx, wy, wz = _turn(R, h * Rs[0, 2], h * Rs[1, 2], h * Rs[2, 2])  # the half axis h z_s
    return _swept(kind, size, cx - wx, cy - wy, cz - wz, 2.0 * wx, 2.0 * wy, 2.0 * wz) - sweep[0]


@kernel
def _pairs(e, s, o, R, P, arm_kind, arm_size, kind, size, Ro, Po, out):
    for k in range(e.size):
        ek, sk, ok = e[k], s[k], o[k]
        if arm_kind[sk] <= CAPSULE:
            out[k] = _between(kind[ok], size[ok], Ro[ok], Po[ok], arm_size[sk], R[ek, sk], P[ek, sk])
        elif kind[ok] <= CAPSULE:
            out[k] = _between(arm_kind[sk], arm_size[sk], R[ek, sk], P[ek, sk], size[ok], Ro[ok], Po[ok])
        else:
            out[k] = np.nan


@kernel
def _gaps(kind, size, R, p, X, out):
    for k in range(X.shape[0]):
        x, y, z = _local(R, p, X[k, 0], X[k, 1], X[k, 2])
        out[k] = max(_sdf(kind, size, x, y, z), 0.0)


def point_gaps(kind: int, size, R, p, points) -> np.ndarray:
    """Distance of each of ``points`` (..., 3) from the shape (kind, size) posed at (R, p);
    0 inside. Shape (...)."""
    X = np.ascontiguousarray(points, dtype=float)
    out = np.empty(X.shape[:-1])
    _gaps(kind, np.asarray(size, dtype=float), np.ascontiguousarray(R, dtype=float),
          np.asarray(p, dtype=float), X.reshape(-1, 3), out.reshape(-1))
    return out


def pair_distances(e, s, o, R, P, arm, obstacles) -> np.ndarray:
    """D (module docstring) of arm shape s[k] at sample e[k] and obstacle o[k], for each k.

    Parameters
    ----------
    e, s, o : (K,) int arrays
    R, P : (E, m, 3, 3), (E, m, 3) arrays
        The m arm shapes' rotations and positions at E samples.
    arm, obstacles : (kinds (m,) int array, sizes (m, 3) array)
        The arm's shapes; the obstacles' as (kinds, sizes, rotations, positions).

    Returns
    -------
    (K,) array, m; NaN for a pair with no swept sphere.
    """
    out = np.empty(len(e))
    _pairs(np.asarray(e, dtype=np.int64), np.asarray(s, dtype=np.int64),
           np.asarray(o, dtype=np.int64), np.ascontiguousarray(R), np.ascontiguousarray(P),
           *arm, *obstacles, out)
    return out
