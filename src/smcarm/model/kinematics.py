"""Kinematics of the two-link planar arm (thesis 3.1–3.28; docs/thesis.md#kinematics).

Angles follow the dynamics: ``q1`` from the horizontal x axis, ``q2`` relative to
link 1, counter-clockwise positive, y up. The DH table 3.2 has a_i = l_i and
alpha_i = d_i = 0, so every transform is a rotation about z followed by a
translation l_i along the new x axis.

The scalar equations live in the numba kernels (``fk_kernel``, ``jacobian_kernel``,
``jacobian_dot_kernel``, ``ik_kernel``, ``cartesian_to_joint_kernel``), so a compiled
simulator can turn a Cartesian reference into joint references at every step; the
public functions validate their input, call the same kernels and return arrays.

Elbow branches
--------------
The two inverse-kinematics solutions differ in the sign of q2:

``"down"`` (elbow sign +1)
    q2 in [0, pi]. Link 2 turns counter-clockwise from link 1, so the elbow lies
    clockwise of the shoulder-to-target line: below it for a target to the right
    of the base (the usual "elbow down" picture).
``"up"`` (elbow sign -1)
    q2 in [-pi, 0], the mirror image across the shoulder-to-target line.

On the outer boundary r = l1 + l2 both branches give q2 = 0; on the inner one
r = |l1 - l2| they give q2 = +pi and -pi.
"""

from __future__ import annotations

import math

import numpy as np

from smcarm import _checks as v
from smcarm._jit import kernel

#: Elbow branch names and their signs of q2.
ELBOWS = {"down": 1.0, "up": -1.0}

#: Targets this far outside the annulus (relative to l1 + l2) are still accepted
#: and put on its boundary: an end-effector position computed by FK at a
#: stretched or folded arm lands a few ulps outside it.
REACH_RTOL = 1e-12

#: Default singularity threshold: |det J| = l1 l2 |sin q2| below
#: ``singular_tol * l1 * l2`` counts as singular. It sits well above sqrt(eps):
#: a target on the annulus boundary, rounded by one ulp, yields |sin q2| ~ 1e-8.
SINGULAR_TOL = 1e-6

#: Status codes of `cartesian_to_joint_kernel`.
OK, UNREACHABLE, SINGULAR = 0, 1, 2


# -- compiled kernels -----------------------------------------------------------------


@kernel
def fk_kernel(l1, l2, q1, q2):
    """End-effector ``(x, y, phi)``: position (3.12–3.13) and orientation q1 + q2 (3.15)."""
    q12 = q1 + q2
    return (l1 * math.cos(q1) + l2 * math.cos(q12),
            l1 * math.sin(q1) + l2 * math.sin(q12),
            q12)


@kernel
def jacobian_kernel(l1, l2, q1, q2):
    """Entries ``(J11, J12, J21, J22)`` of the position Jacobian (3.19)."""
    s1, c1 = math.sin(q1), math.cos(q1)
    s12, c12 = math.sin(q1 + q2), math.cos(q1 + q2)
    return -l1 * s1 - l2 * s12, -l2 * s12, l1 * c1 + l2 * c12, l2 * c12


@kernel
def jacobian_dot_kernel(l1, l2, q1, q2, dq1, dq2):
    """Entries of dJ/dt = d/dt (3.19) along the joint velocity ``(dq1, dq2)``."""
    s1, c1 = math.sin(q1), math.cos(q1)
    s12, c12 = math.sin(q1 + q2), math.cos(q1 + q2)
    w12 = dq1 + dq2
    return (-l1 * c1 * dq1 - l2 * c12 * w12, -l2 * c12 * w12,
            -l1 * s1 * dq1 - l2 * s12 * w12, -l2 * s12 * w12)


@kernel
def ik_kernel(l1, l2, x, y, elbow_sign):
    """Joint angles ``(q1, q2, ok)`` that put the end effector at ``(x, y)``.

    The atan2 form of 3.24 and 3.28. q2 comes from the half-angle identity
    tan²(q2/2) = ((l1 + l2)² − r²) / (r² − (l1 − l2)²), which keeps full precision
    near the stretched and folded arm where acos of 3.24 does not. ``elbow_sign``
    is +1 for q2 >= 0 ("down"), −1 for q2 <= 0 ("up"). ``ok`` is False (and the
    angles NaN) when r lies outside |l1 − l2| <= r <= l1 + l2.
    """
    r = math.hypot(x, y)
    outer = l1 + l2
    inner = abs(l1 - l2)
    slack = REACH_RTOL * outer
    if r > outer + slack or r < inner - slack:
        return math.nan, math.nan, False
    # Factored differences of squares: no cancellation when r is near a boundary.
    far = max(outer - r, 0.0) * (outer + r)
    near = max(r - inner, 0.0) * (r + inner)
    q2 = elbow_sign * 2.0 * math.atan2(math.sqrt(far), math.sqrt(near))
    # [x, y] = Rot(q1) [k1, k2] with k = (l1 + l2 c2, l2 s2), so one atan2 gives q1
    # in [-pi, pi] in every quadrant (3.28's difference of tan⁻¹ loses quadrants).
    k1 = l1 + l2 * math.cos(q2)
    k2 = l2 * math.sin(q2)
    q1 = math.atan2(k1 * y - k2 * x, k1 * x + k2 * y)
    return q1, q2, True


@kernel
def cartesian_to_joint_kernel(l1, l2, x, y, dx, dy, ddx, ddy, elbow_sign, singular_tol):
    """Joint position, velocity and acceleration for a Cartesian point of a path.

    q by `ik_kernel`, dq = J⁻¹ dp and ddq = J⁻¹ (ddp − dJ/dt dq) (from 3.18 and its
    time derivative). Returns ``(q1, q2, dq1, dq2, ddq1, ddq2, status)``, status
    `OK`, `UNREACHABLE` or `SINGULAR` (|det J| < singular_tol · l1 l2); the
    joint values are NaN where they do not exist.
    """
    nan = math.nan
    q1, q2, ok = ik_kernel(l1, l2, x, y, elbow_sign)
    if not ok:
        return nan, nan, nan, nan, nan, nan, UNREACHABLE
    j11, j12, j21, j22 = jacobian_kernel(l1, l2, q1, q2)
    det = j11 * j22 - j12 * j21  # = l1 l2 sin q2
    if abs(det) < singular_tol * l1 * l2:
        return q1, q2, nan, nan, nan, nan, SINGULAR
    dq1 = (j22 * dx - j12 * dy) / det
    dq2 = (j11 * dy - j21 * dx) / det
    d11, d12, d21, d22 = jacobian_dot_kernel(l1, l2, q1, q2, dq1, dq2)
    rx = ddx - (d11 * dq1 + d12 * dq2)
    ry = ddy - (d21 * dq1 + d22 * dq2)
    return q1, q2, dq1, dq2, (j22 * rx - j12 * ry) / det, (j11 * ry - j21 * rx) / det, OK


# -- public API -----------------------------------------------------------------------


def dh_transform(a, alpha, d, theta) -> np.ndarray:
    """Standard Denavit–Hartenberg homogeneous transform, shape (4, 4) (3.2–3.4).

    Rot_z(theta) · Trans_z(d) · Trans_x(a) · Rot_x(alpha).
    """
    a, alpha = v.finite("a", a), v.finite("alpha", alpha)
    d, theta = v.finite("d", d), v.finite("theta", theta)
    ct, st = math.cos(theta), math.sin(theta)
    ca, sa = math.cos(alpha), math.sin(alpha)
    return np.array([[ct, -st * ca, st * sa, a * ct],
                     [st, ct * ca, -ct * sa, a * st],
                     [0.0, sa, ca, d],
                     [0.0, 0.0, 0.0, 1.0]])


def link_transforms(lengths, q) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(T10, T21, T20)``: T_1^0, T_2^1 from DH table 3.2 (3.8) and T_2^0 = T_1^0 T_2^1 (3.9).

    Parameters
    ----------
    lengths : (l1, l2), m, > 0
    q : array, shape (2,)
        Joint angles, rad.
    """
    l1, l2 = v.pair("lengths", lengths, v.positive)
    q = v.vector("q", q, 2)
    t10 = dh_transform(l1, 0.0, 0.0, q[0])
    t21 = dh_transform(l2, 0.0, 0.0, q[1])
    return t10, t21, t10 @ t21


def forward_kinematics(lengths, q) -> np.ndarray:
    """Pose T_2^0 of the end-effector frame, shape (4, 4) (3.11)."""
    return link_transforms(lengths, q)[2]


def end_effector(lengths, q) -> np.ndarray:
    """``[x, y, phi]``: end-effector position (3.12–3.13) and orientation phi = q1 + q2."""
    l1, l2 = v.pair("lengths", lengths, v.positive)
    q = v.vector("q", q, 2)
    return np.array(fk_kernel(l1, l2, q[0], q[1]))


def jacobian(lengths, q) -> np.ndarray:
    """Position Jacobian J(q) with d[x, y]/dt = J dq, shape (2, 2) (3.19)."""
    l1, l2 = v.pair("lengths", lengths, v.positive)
    q = v.vector("q", q, 2)
    return np.array(jacobian_kernel(l1, l2, q[0], q[1])).reshape(2, 2)


def jacobian_dot(lengths, q, dq) -> np.ndarray:
    """dJ/dt along the joint velocity ``dq`` (2,), shape (2, 2)."""
    l1, l2 = v.pair("lengths", lengths, v.positive)
    q, dq = v.vector("q", q, 2), v.vector("dq", dq, 2)
    return np.array(jacobian_dot_kernel(l1, l2, q[0], q[1], dq[0], dq[1])).reshape(2, 2)


def inverse_kinematics(lengths, target, elbow: str = "down") -> np.ndarray:
    """Joint angles ``q`` (2,) that put the end effector at ``target`` = (x, y) (3.24, 3.28).

    Parameters
    ----------
    lengths : (l1, l2), m, > 0
    target : array, shape (2,)
        End-effector position, m.
    elbow : {"down", "up"}
        ``"down"``: q2 in [0, pi]; ``"up"``: q2 in [-pi, 0] (see the module notes).

    Returns
    -------
    q : ndarray, shape (2,)
        q1 and q2 in [-pi, pi].

    Raises
    ------
    ValueError
        If the target lies outside the annulus |l1 - l2| <= r <= l1 + l2.
    """
    l1, l2 = v.pair("lengths", lengths, v.positive)
    p = v.vector("target", target, 2)
    sign = ELBOWS[v.choice("elbow", elbow, tuple(ELBOWS))]
    q1, q2, ok = ik_kernel(l1, l2, p[0], p[1], sign)
    if not ok:
        raise ValueError(_out_of_reach(l1, l2, p))
    return np.array([q1, q2])


def cartesian_to_joint(lengths, p, dp, ddp, elbow: str = "down", *,
                       singular_tol: float = SINGULAR_TOL
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Joint ``(q, dq, ddq)`` for a Cartesian point ``p`` moving with ``dp``, ``ddp``.

    q by `inverse_kinematics`, dq = J⁻¹ dp, ddq = J⁻¹ (ddp − dJ/dt dq).

    Parameters
    ----------
    lengths : (l1, l2), m, > 0
    p, dp, ddp : array, shape (2,)
        End-effector position (m), velocity (m/s) and acceleration (m/s²).
    elbow : {"down", "up"}
    singular_tol : float, > 0
        The configuration is singular when |det J| = l1 l2 |sin q2| < singular_tol · l1 l2.

    Raises
    ------
    ValueError
        If ``p`` is out of reach, or the arm is (nearly) stretched or folded there,
        where J has no inverse and no finite joint velocity follows a general dp.
    """
    l1, l2 = v.pair("lengths", lengths, v.positive)
    p, dp, ddp = v.vector("p", p, 2), v.vector("dp", dp, 2), v.vector("ddp", ddp, 2)
    sign = ELBOWS[v.choice("elbow", elbow, tuple(ELBOWS))]
    tol = v.positive("singular_tol", singular_tol)
    q1, q2, dq1, dq2, ddq1, ddq2, status = cartesian_to_joint_kernel(
        l1, l2, p[0], p[1], dp[0], dp[1], ddp[0], ddp[1], sign, tol)
    if status == UNREACHABLE:
        raise ValueError(_out_of_reach(l1, l2, p))
    if status == SINGULAR:
        raise ValueError(
            f"p ({p[0]:g}, {p[1]:g}) is a singular configuration (q2 = {q2:.6g} rad, "
            f"|det J| = {abs(l1 * l2 * math.sin(q2)):.3g} < {tol:g} * l1 * l2): the arm is "
            f"stretched or folded there; keep the path inside |l1 - l2| < r < l1 + l2")
    return np.array([q1, q2]), np.array([dq1, dq2]), np.array([ddq1, ddq2])


def _out_of_reach(l1: float, l2: float, p: np.ndarray) -> str:
    return (f"target ({p[0]:g}, {p[1]:g}) is out of reach: distance {math.hypot(p[0], p[1]):g} "
            f"must lie in [{abs(l1 - l2):g}, {l1 + l2:g}] "
            f"(the arm's annulus |l1 - l2| <= r <= l1 + l2)")
