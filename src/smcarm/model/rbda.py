"""Compiled rigid-body algorithms over a packed `smcarm.model.chain.Chain`.

Every function here is a `smcarm._jit.kernel`: it takes the packed chain ``mp``
(`Chain.pack`), 1-D float64 joint vectors of shape (n,) -- views into larger
arrays are fine, they are indexed from 0 -- and a scratch buffer ``work`` of at
least ``work_size(n)`` float64, and it allocates nothing. Outputs are written
into arrays the caller passes.

Equations (Featherstone, *Rigid Body Dynamics Algorithms*, Springer 2008, "RBDA")
---------------------------------------------------------------------------------
Spatial vectors are (angular; linear) in the body's own joint frame: a velocity
v = (w; v_O), a force f = (n_O; f), both about the frame origin O. Joint i moves
along +z of its frame (the joint-axis specialisation, see `chain`), so its
motion subspace s_i is e_z in the angular (revolute) or linear (prismatic) half,
and s_i^T f is one component of f.

* Transforms are never 6x6 matrices (RBDA ch. 2). Frame i's pose in frame i-1
  is (R, r); with E = R^T a motion vector goes to frame i as
  ``w' = E w, v' = E (v + w x r)`` and a force comes back as
  ``f = E^T f', n = E^T n' + r x f``.
* Rigid-body inertia about O: mass m, first moment h = m c, rotational inertia
  Ibar about O; ``I (w; v) = (Ibar w + h x v; m v - h x w)``.
* RNEA (RBDA ch. 5): v_i = X_i v_{i-1} + s_i dq_i,
  a_i = X_i a_{i-1} + s_i ddq_i + v_i x s_i dq_i with a_0 = (0; -g),
  f_i = I_i a_i + v_i x* I_i v_i + sum_children X^T f_child, tau_i = s_i^T f_i.
* The Slotine--Li term tau = M(q) a + C(q, dq) v + G(q), with the factorisation
  C for which dM/dt - 2C is skew-symmetric, by the recursion of Echeandia &
  Wensing ("Numerical methods to compute the Coriolis matrix and Christoffel
  symbols for rigid-body systems", J. Comput. Nonlinear Dynam. 16(9), 2021):
  for joint-space v and a, a body "reference velocity"
  w_i = X_i w_{i-1} + s_i v[i] propagates beside the body velocity v_i,
  a_i = X_i a_{i-1} + s_i a[i] + v_i x s_i v[i] (a_0 = (0; -g)), and
  f_i = I_i a_i + B(I_i, v_i) w_i with
  ``B(I, v) w = 1/2 [v x* (I w) + w x* (I v) - I (v x w)]``.
  This C is the one from the Christoffel symbols of the first kind -- the tests
  check it against differences of M and against Pinocchio's
  ``computeCoriolisMatrix``.
* CRBA (RBDA ch. 6): composite inertias I^c_i = I_i + X^T I^c_{i+1} X,
  M_ii = s_i^T I^c_i s_i (+ a_i), M_ji = s_j^T (X^T ... I^c_i s_i) for j < i. A
  composite of rigid bodies is a rigid body, so I^c travels as (m, h, Ibar):
  rotated, then shifted by the parallel-axis theorem -- ten numbers, not 21.
* ABA (RBDA ch. 7), articulated inertias as three 3x3 blocks.
* Armature a_i (a rotor's inertia reflected through its gear, `chain`): a body
  that turns with the joint coordinate alone, so M becomes M + diag(a) and
  nothing else does. RNEA and Slotine--Li add a_i ddq_i (a_i a[i]) to tau_i,
  CRBA a_i to M_ii, ABA a_i to D_i = s_i^T I^A_i s_i, the kinetic energy
  1/2 a_i dq_i^2; C, G, the potential and the kinematics have no term in it.

Forward dynamics: CRBA + LDL^T, not ABA
---------------------------------------
`forward_dynamics` solves M ddq = tau - (C dq + G) with M from CRBA, the bias
from RNEA, and M factorised in place as L D L^T (square-root-free Cholesky).
Measured per call from compiled code on this machine (Intel Xeon with AVX-512,
numba 0.68, best of 100 by benchmarks/bench_rigid_body.py, machine shared):
UR5 0.51 us against ABA 0.55 us, Panda 0.62 us against 0.64 us; Pinocchio's
``aba`` from Python takes 1.9 and 2.1 us there. The margin is small: ABA's
articulated inertias are general symmetric 6x6 matrices whose transform costs
several times CRBA's ten-number one, which pays for the O(n^3) factorisation
at n <= 7. `forward_dynamics_aba` is kept for that comparison (the benchmark
and the tests run both).

Work buffer
-----------
Velocities and accelerations travel in registers. Per joint, ``work`` holds a
block of `WORK_JOINT_FIELDS` (the joint transform, the body's force, ABA's
bias acceleration, articulated inertia, bias force, U column, D and u, and the
frame's pose in the base frame), then an n x n matrix (M, factorised in place)
and `WORK_VECTORS` n-vectors; the offsets are generated from the declaration.
"""

from __future__ import annotations

import math

from smcarm._jit import kernel
from smcarm.model.chain import (GRAVITY, HEADER_SIZE, J_ARMATURE, J_FIRST_MOMENT, J_INERTIA,
                                J_MASS, J_ROTATION, J_TRANSLATION, J_TYPE, JOINT_SIZE, N,
                                PRISMATIC, REVOLUTE, TIP_ROTATION, TIP_TRANSLATION, _offsets)

WORK_JOINT_FIELDS = (("rotation", 9), ("offset", 3), ("force", 6), ("bias_acceleration", 6),
                     ("articulated", 21), ("bias_force", 6), ("u_column", 6), ("d_u", 2),
                     ("world_rotation", 9), ("world_origin", 3))
_WORK, WORK_JOINT_SIZE = _offsets(WORK_JOINT_FIELDS)
(W_E, W_R, W_F, W_C, W_IA, W_PA, W_U, W_DU, W_WR, W_WO) = (
    _WORK[k] for k, _ in WORK_JOINT_FIELDS)
#: n-vectors after the joint blocks and the n x n matrix
WORK_VECTORS = 3

_REVOLUTE = float(REVOLUTE)
assert PRISMATIC == 1 - REVOLUTE  # the kernels branch on "revolute or not"


def _work_size(n):
    return n * WORK_JOINT_SIZE + n * n + WORK_VECTORS * n


work_size_k = kernel(_work_size)


def work_size(n) -> int:
    """Length of the ``work`` buffer the kernels need for an n-joint chain.

    Plain Python; `work_size_k` is the same formula compiled for kernels."""
    return int(_work_size(int(n)))


# -- spatial algebra on scalars (RBDA ch. 2) ------------------------------------------


@kernel
def _rot(work, o, x, y, z):
    """E (x, y, z) with E the row-major 3x3 at work[o:o+9]."""
    return (work[o] * x + work[o + 1] * y + work[o + 2] * z,
            work[o + 3] * x + work[o + 4] * y + work[o + 5] * z,
            work[o + 6] * x + work[o + 7] * y + work[o + 8] * z)


@kernel
def _rot_t(work, o, x, y, z):
    """E^T (x, y, z)."""
    return (work[o] * x + work[o + 3] * y + work[o + 6] * z,
            work[o + 1] * x + work[o + 4] * y + work[o + 7] * z,
            work[o + 2] * x + work[o + 5] * y + work[o + 8] * z)


@kernel
def _motion_in(work, o, wx, wy, wz, vx, vy, vz):
    """Motion vector from the parent's frame into joint frame (block at o)."""
    rx, ry, rz = work[o + W_R], work[o + W_R + 1], work[o + W_R + 2]
    ax, ay, az = _rot(work, o + W_E, wx, wy, wz)
    bx, by, bz = _rot(work, o + W_E, vx + wy * rz - wz * ry, vy + wz * rx - wx * rz,
                      vz + wx * ry - wy * rx)
    return ax, ay, az, bx, by, bz


@kernel
def _force_out(work, o, nx, ny, nz, fx, fy, fz):
    """Force from joint frame (block at o) into the parent's frame."""
    rx, ry, rz = work[o + W_R], work[o + W_R + 1], work[o + W_R + 2]
    gx, gy, gz = _rot_t(work, o + W_E, fx, fy, fz)
    mx, my, mz = _rot_t(work, o + W_E, nx, ny, nz)
    return mx + ry * gz - rz * gy, my + rz * gx - rx * gz, mz + rx * gy - ry * gx, gx, gy, gz


@kernel
def _inertia_times(mp, b, wx, wy, wz, vx, vy, vz):
    """I (w; v) for the rigid-body inertia of joint block b."""
    m = mp[b + J_MASS]
    hx, hy, hz = mp[b + J_FIRST_MOMENT], mp[b + J_FIRST_MOMENT + 1], mp[b + J_FIRST_MOMENT + 2]
    o = b + J_INERTIA
    ixx, iyy, izz, ixy, ixz, iyz = mp[o], mp[o + 1], mp[o + 2], mp[o + 3], mp[o + 4], mp[o + 5]
    return (ixx * wx + ixy * wy + ixz * wz + hy * vz - hz * vy,
            ixy * wx + iyy * wy + iyz * wz + hz * vx - hx * vz,
            ixz * wx + iyz * wy + izz * wz + hx * vy - hy * vx,
            m * vx - hy * wz + hz * wy,
            m * vy - hz * wx + hx * wz,
            m * vz - hx * wy + hy * wx)


@kernel
def _cross_force(wx, wy, wz, vx, vy, vz, nx, ny, nz, fx, fy, fz):
    """(w; v) x* (n; f) = (w x n + v x f; w x f)."""
    return (wy * nz - wz * ny + vy * fz - vz * fy,
            wz * nx - wx * nz + vz * fx - vx * fz,
            wx * ny - wy * nx + vx * fy - vy * fx,
            wy * fz - wz * fy, wz * fx - wx * fz, wx * fy - wy * fx)


@kernel
def _sym_congruence(work, e, a0, a1, a2, a3, a4, a5):
    """E^T S E for S symmetric as (xx, yy, zz, xy, xz, yz); same order out.

    t_k = E^T S[:, k] are the columns of E^T S; row k of (E^T S) E is E^T applied
    to row k of E^T S, and symmetry leaves three of its nine entries to compute
    once.
    """
    t0x, t0y, t0z = _rot_t(work, e, a0, a3, a4)
    t1x, t1y, t1z = _rot_t(work, e, a3, a1, a5)
    t2x, t2y, t2z = _rot_t(work, e, a4, a5, a2)
    xx, xy, xz = _rot_t(work, e, t0x, t1x, t2x)
    yy = t0y * work[e + 1] + t1y * work[e + 4] + t2y * work[e + 7]
    yz = t0y * work[e + 2] + t1y * work[e + 5] + t2y * work[e + 8]
    zz = t0z * work[e + 2] + t1z * work[e + 5] + t2z * work[e + 8]
    return xx, yy, zz, xy, xz, yz


@kernel
def _full_congruence(work, e, b0, b1, b2, b3, b4, b5, b6, b7, b8):
    """E^T B E for a row-major 3x3 B; row-major out (as `_sym_congruence`)."""
    t0x, t0y, t0z = _rot_t(work, e, b0, b3, b6)
    t1x, t1y, t1z = _rot_t(work, e, b1, b4, b7)
    t2x, t2y, t2z = _rot_t(work, e, b2, b5, b8)
    c0, c1, c2 = _rot_t(work, e, t0x, t1x, t2x)
    c3, c4, c5 = _rot_t(work, e, t0y, t1y, t2y)
    c6, c7, c8 = _rot_t(work, e, t0z, t1z, t2z)
    return c0, c1, c2, c3, c4, c5, c6, c7, c8


# -- kinematics ------------------------------------------------------------------------


@kernel
def _transforms(mp, q, work):
    """Joint transforms (E_i, r_i) at q into the work blocks.

    Revolute: R_i Rz(q) has columns R e_x c + R e_y s, -R e_x s + R e_y c, R e_z,
    and E = (R_i Rz(q))^T has them as rows; prismatic: E = R_i^T, r = p + q R e_z.
    """
    n = int(mp[N])
    for i in range(n):
        b = HEADER_SIZE + i * JOINT_SIZE
        o = i * WORK_JOINT_SIZE
        rb = b + J_ROTATION
        px, py, pz = mp[b + J_TRANSLATION], mp[b + J_TRANSLATION + 1], mp[b + J_TRANSLATION + 2]
        if mp[b + J_TYPE] == _REVOLUTE:
            c, s = math.cos(q[i]), math.sin(q[i])
            for k in range(3):
                r0, r1, r2 = mp[rb + 3 * k], mp[rb + 3 * k + 1], mp[rb + 3 * k + 2]
                work[o + W_E + k] = r0 * c + r1 * s
                work[o + W_E + 3 + k] = r1 * c - r0 * s
                work[o + W_E + 6 + k] = r2
            work[o + W_R], work[o + W_R + 1], work[o + W_R + 2] = px, py, pz
        else:
            for k in range(3):
                for m in range(3):
                    work[o + W_E + 3 * m + k] = mp[rb + 3 * k + m]
            x = q[i]
            work[o + W_R] = px + x * mp[rb + 2]
            work[o + W_R + 1] = py + x * mp[rb + 5]
            work[o + W_R + 2] = pz + x * mp[rb + 8]


@kernel
def _world_poses(mp, work):
    """Pose (R0_i, o_i) of every joint frame in the base frame, after `_transforms`:
    R0_i = R0_{i-1} E_i^T, o_i = o_{i-1} + R0_{i-1} r_i. Returns the last one's
    block offset."""
    n = int(mp[N])
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0
    ox = oy = oz = 0.0
    o = 0
    for i in range(n):
        o = i * WORK_JOINT_SIZE
        e = o + W_E
        rx, ry, rz = work[o + W_R], work[o + W_R + 1], work[o + W_R + 2]
        ox += r00 * rx + r01 * ry + r02 * rz
        oy += r10 * rx + r11 * ry + r12 * rz
        oz += r20 * rx + r21 * ry + r22 * rz
        # rows of R0 times E^T: (R0 E^T)[k, l] = R0[k, :] . E[l, :]
        r00, r01, r02 = _rot(work, e, r00, r01, r02)
        r10, r11, r12 = _rot(work, e, r10, r11, r12)
        r20, r21, r22 = _rot(work, e, r20, r21, r22)
        w = o + W_WR
        work[w], work[w + 1], work[w + 2] = r00, r01, r02
        work[w + 3], work[w + 4], work[w + 5] = r10, r11, r12
        work[w + 6], work[w + 7], work[w + 8] = r20, r21, r22
        work[o + W_WO], work[o + W_WO + 1], work[o + W_WO + 2] = ox, oy, oz
    return o


@kernel
def _tip_origin(mp, work, o):
    """Tip origin in the base frame from the last joint's world pose (block o)."""
    tx, ty, tz = mp[TIP_TRANSLATION], mp[TIP_TRANSLATION + 1], mp[TIP_TRANSLATION + 2]
    x, y, z = _rot(work, o + W_WR, tx, ty, tz)
    return x + work[o + W_WO], y + work[o + W_WO + 1], z + work[o + W_WO + 2]


# -- recursions over the stored transforms -------------------------------------------


@kernel
def _rnea(mp, dq, ddq, gscale, tau, work):
    """RNEA after `_transforms`: tau = M ddq + C dq + gscale G (RBDA ch. 5)."""
    n = int(mp[N])
    wx = wy = wz = vx = vy = vz = 0.0
    ax = ay = az = 0.0
    lx, ly, lz = -gscale * mp[GRAVITY], -gscale * mp[GRAVITY + 1], -gscale * mp[GRAVITY + 2]
    for i in range(n):
        b = HEADER_SIZE + i * JOINT_SIZE
        o = i * WORK_JOINT_SIZE
        wx, wy, wz, vx, vy, vz = _motion_in(work, o, wx, wy, wz, vx, vy, vz)
        ax, ay, az, lx, ly, lz = _motion_in(work, o, ax, ay, az, lx, ly, lz)
        qd, qdd = dq[i], ddq[i]
        # v x s dq with v before or after adding s dq alike, since s x s = 0
        if mp[b + J_TYPE] == _REVOLUTE:
            ax += wy * qd
            ay -= wx * qd
            az += qdd
            lx += vy * qd
            ly -= vx * qd
            wz += qd
        else:
            lx += wy * qd
            ly -= wx * qd
            lz += qdd
            vz += qd
        pn0, pn1, pn2, pf0, pf1, pf2 = _inertia_times(mp, b, wx, wy, wz, vx, vy, vz)
        c0, c1, c2, c3, c4, c5 = _cross_force(wx, wy, wz, vx, vy, vz, pn0, pn1, pn2, pf0, pf1, pf2)
        f0, f1, f2, f3, f4, f5 = _inertia_times(mp, b, ax, ay, az, lx, ly, lz)
        k = o + W_F
        work[k], work[k + 1], work[k + 2] = f0 + c0, f1 + c1, f2 + c2
        work[k + 3], work[k + 4], work[k + 5] = f3 + c3, f4 + c4, f5 + c5
    _backward_forces(mp, ddq, tau, work)


@kernel
def _backward_forces(mp, acc, tau, work):
    """tau_i = s_i^T f_i + a_i acc[i] with f_i the body's own force plus its
    children's, summed from the tip down (RBDA ch. 5, the backward loop), and a_i
    the joint's armature times its acceleration."""
    n = int(mp[N])
    nx = ny = nz = fx = fy = fz = 0.0
    for i in range(n - 1, -1, -1):
        b = HEADER_SIZE + i * JOINT_SIZE
        o = i * WORK_JOINT_SIZE
        k = o + W_F
        nx += work[k]
        ny += work[k + 1]
        nz += work[k + 2]
        fx += work[k + 3]
        fy += work[k + 4]
        fz += work[k + 5]
        tau[i] = (nz if mp[b + J_TYPE] == _REVOLUTE else fz) + mp[b + J_ARMATURE] * acc[i]
        if i > 0:
            nx, ny, nz, fx, fy, fz = _force_out(work, o, nx, ny, nz, fx, fy, fz)


@kernel
def _slotine_li(mp, dq, vr, ar, gscale, tau, work):
    """tau = M ar + C(q, dq) vr + gscale G after `_transforms` (Echeandia & Wensing 2021).

    f_i = I_i a_i + B(I_i, v_i) w_i is evaluated as
    I_i (a_i - (v_i x w_i) / 2) + [v_i x* (I_i w_i) + w_i x* (I_i v_i)] / 2,
    one inertia product fewer than B written out.
    """
    n = int(mp[N])
    wx = wy = wz = vx = vy = vz = 0.0  # actual velocity v_i
    ux = uy = uz = sx = sy = sz = 0.0  # reference velocity w_i
    ax = ay = az = 0.0
    lx, ly, lz = -gscale * mp[GRAVITY], -gscale * mp[GRAVITY + 1], -gscale * mp[GRAVITY + 2]
    for i in range(n):
        b = HEADER_SIZE + i * JOINT_SIZE
        o = i * WORK_JOINT_SIZE
        wx, wy, wz, vx, vy, vz = _motion_in(work, o, wx, wy, wz, vx, vy, vz)
        ux, uy, uz, sx, sy, sz = _motion_in(work, o, ux, uy, uz, sx, sy, sz)
        ax, ay, az, lx, ly, lz = _motion_in(work, o, ax, ay, az, lx, ly, lz)
        qd, qr, qa = dq[i], vr[i], ar[i]
        if mp[b + J_TYPE] == _REVOLUTE:
            ax += wy * qr
            ay -= wx * qr
            az += qa
            lx += vy * qr
            ly -= vx * qr
            wz += qd
            uz += qr
        else:
            lx += wy * qr
            ly -= wx * qr
            lz += qa
            vz += qd
            sz += qr
        # v x w = (w_v x w_u; w_v x s + v x w_u)
        d0 = 0.5 * (wy * uz - wz * uy)
        d1 = 0.5 * (wz * ux - wx * uz)
        d2 = 0.5 * (wx * uy - wy * ux)
        d3 = 0.5 * (wy * sz - wz * sy + vy * uz - vz * uy)
        d4 = 0.5 * (wz * sx - wx * sz + vz * ux - vx * uz)
        d5 = 0.5 * (wx * sy - wy * sx + vx * uy - vy * ux)
        f0, f1, f2, f3, f4, f5 = _inertia_times(mp, b, ax - d0, ay - d1, az - d2,
                                                lx - d3, ly - d4, lz - d5)
        p0, p1, p2, p3, p4, p5 = _inertia_times(mp, b, ux, uy, uz, sx, sy, sz)
        c0, c1, c2, c3, c4, c5 = _cross_force(wx, wy, wz, vx, vy, vz, p0, p1, p2, p3, p4, p5)
        p0, p1, p2, p3, p4, p5 = _inertia_times(mp, b, wx, wy, wz, vx, vy, vz)
        e0, e1, e2, e3, e4, e5 = _cross_force(ux, uy, uz, sx, sy, sz, p0, p1, p2, p3, p4, p5)
        k = o + W_F
        work[k] = f0 + 0.5 * (c0 + e0)
        work[k + 1] = f1 + 0.5 * (c1 + e1)
        work[k + 2] = f2 + 0.5 * (c2 + e2)
        work[k + 3] = f3 + 0.5 * (c3 + e3)
        work[k + 4] = f4 + 0.5 * (c4 + e4)
        work[k + 5] = f5 + 0.5 * (c5 + e5)
    _backward_forces(mp, ar, tau, work)


@kernel
def _crba(mp, work):
    """M(q) after `_transforms`, full and symmetric, into the work matrix (RBDA ch. 6).

    The composite inertia (m, h, Ibar) of bodies i..n-1 is carried in registers
    from the tip down; moved into frame i-1 it becomes
    h' = E^T h + m r and Ibar' = E^T Ibar E + 2 (r . k) 1 - (r k^T + k r^T)
    with k = E^T h + m r / 2 (the parallel-axis theorem with the first moment).
    """
    n = int(mp[N])
    wm = n * WORK_JOINT_SIZE
    m = hx = hy = hz = 0.0
    ixx = iyy = izz = ixy = ixz = iyz = 0.0
    for i in range(n - 1, -1, -1):
        b = HEADER_SIZE + i * JOINT_SIZE
        o = i * WORK_JOINT_SIZE
        p = b + J_INERTIA
        m += mp[b + J_MASS]
        hx += mp[b + J_FIRST_MOMENT]
        hy += mp[b + J_FIRST_MOMENT + 1]
        hz += mp[b + J_FIRST_MOMENT + 2]
        ixx += mp[p]
        iyy += mp[p + 1]
        izz += mp[p + 2]
        ixy += mp[p + 3]
        ixz += mp[p + 4]
        iyz += mp[p + 5]
        # F = I^c_i s_i
        if mp[b + J_TYPE] == _REVOLUTE:
            nx, ny, nz, fx, fy, fz = ixz, iyz, izz, -hy, hx, 0.0
            work[wm + i * n + i] = nz + mp[b + J_ARMATURE]
        else:
            nx, ny, nz, fx, fy, fz = hy, -hx, 0.0, 0.0, 0.0, m
            work[wm + i * n + i] = fz + mp[b + J_ARMATURE]
        for j in range(i, 0, -1):
            nx, ny, nz, fx, fy, fz = _force_out(work, j * WORK_JOINT_SIZE, nx, ny, nz, fx, fy, fz)
            sj = nz if mp[HEADER_SIZE + (j - 1) * JOINT_SIZE + J_TYPE] == _REVOLUTE else fz
            work[wm + (j - 1) * n + i] = sj
            work[wm + i * n + j - 1] = sj
        if i == 0:
            break
        e = o + W_E
        rx, ry, rz = work[o + W_R], work[o + W_R + 1], work[o + W_R + 2]
        hx, hy, hz = _rot_t(work, e, hx, hy, hz)
        ixx, iyy, izz, ixy, ixz, iyz = _sym_congruence(work, e, ixx, iyy, izz, ixy, ixz, iyz)
        kx, ky, kz = hx + 0.5 * m * rx, hy + 0.5 * m * ry, hz + 0.5 * m * rz
        tr = 2.0 * (rx * kx + ry * ky + rz * kz)
        ixx += tr - 2.0 * rx * kx
        iyy += tr - 2.0 * ry * ky
        izz += tr - 2.0 * rz * kz
        ixy -= rx * ky + kx * ry
        ixz -= rx * kz + kx * rz
        iyz -= ry * kz + ky * rz
        hx += m * rx
        hy += m * ry
        hz += m * rz


@kernel
def _ldlt_solve(work, n, b, x):
    """Solve M x = b with M in the work matrix, factorised in place as L D L^T.

    The square-root-free Cholesky factorisation (Golub & Van Loan, *Matrix
    Computations*, 4th ed., 2013, ch. 4): unit lower L below the diagonal, D
    on it and 1/D in a work vector, so the factorisation divides once per row and
    the triangular solves not at all. Uses the last two work n-vectors.
    """
    wm = n * WORK_JOINT_SIZE
    v = wm + n * n + n  # v_k = L_jk D_k for the row j in hand
    r = v + n  # 1 / D_j
    for j in range(n):
        rj = wm + j * n
        d = work[rj + j]
        for k in range(j):
            vk = work[rj + k] * work[wm + k * n + k]
            work[v + k] = vk
            d -= work[rj + k] * vk
        work[rj + j] = d
        inv = 1.0 / d
        work[r + j] = inv
        for i in range(j + 1, n):
            ri = wm + i * n
            s = work[ri + j]
            for k in range(j):
                s -= work[ri + k] * work[v + k]
            work[ri + j] = s * inv
    for i in range(n):  # L y = b
        ri = wm + i * n
        s = b[i]
        for k in range(i):
            s -= work[ri + k] * x[k]
        x[i] = s
    for i in range(n - 1, -1, -1):  # L^T x = D^-1 y
        s = x[i] * work[r + i]
        for k in range(i + 1, n):
            s -= work[wm + k * n + i] * x[k]
        x[i] = s


@kernel
def _articulated_to_parent(work, o, p):
    """Add X^T Ia X to the parent's articulated inertia (at p), Ia at block o.

    With Ia = [[A, B], [B^T, D]] rotated to A', B', D' (E^T . E), the shift by r
    gives A' + Q + Q^T - W r~, B' + W, D' with Q = r~ B'^T and W = r~ D', since
    X = diag(E, E) [[1, 0], [-r~, 1]].
    """
    k = o + W_IA
    a0, a1, a2, a3, a4, a5 = _sym_congruence(work, o + W_E, work[k], work[k + 1], work[k + 2],
                                              work[k + 3], work[k + 4], work[k + 5])
    b0, b1, b2, b3, b4, b5, b6, b7, b8 = _full_congruence(
        work, o + W_E, work[k + 6], work[k + 7], work[k + 8], work[k + 9], work[k + 10],
        work[k + 11], work[k + 12], work[k + 13], work[k + 14])
    d0, d1, d2, d3, d4, d5 = _sym_congruence(work, o + W_E, work[k + 15], work[k + 16],
                                              work[k + 17], work[k + 18], work[k + 19],
                                              work[k + 20])
    rx, ry, rz = work[o + W_R], work[o + W_R + 1], work[o + W_R + 2]
    # column l of Q = r x (row l of B'); of W = r x (column l of D')
    q00, q10, q20 = ry * b2 - rz * b1, rz * b0 - rx * b2, rx * b1 - ry * b0
    q01, q11, q21 = ry * b5 - rz * b4, rz * b3 - rx * b5, rx * b4 - ry * b3
    q02, q12, q22 = ry * b8 - rz * b7, rz * b6 - rx * b8, rx * b7 - ry * b6
    w00, w10, w20 = ry * d4 - rz * d3, rz * d0 - rx * d4, rx * d3 - ry * d0
    w01, w11, w21 = ry * d5 - rz * d1, rz * d3 - rx * d5, rx * d1 - ry * d3
    w02, w12, w22 = ry * d2 - rz * d5, rz * d4 - rx * d2, rx * d5 - ry * d4
    # row k of W r~ is (row k of W) x r
    k = p + W_IA
    work[k] += a0 + 2.0 * q00 - (w01 * rz - w02 * ry)
    work[k + 1] += a1 + 2.0 * q11 - (w12 * rx - w10 * rz)
    work[k + 2] += a2 + 2.0 * q22 - (w20 * ry - w21 * rx)
    work[k + 3] += a3 + q01 + q10 - (w02 * rx - w00 * rz)
    work[k + 4] += a4 + q02 + q20 - (w00 * ry - w01 * rx)
    work[k + 5] += a5 + q12 + q21 - (w10 * ry - w11 * rx)
    work[k + 6] += b0 + w00
    work[k + 7] += b1 + w01
    work[k + 8] += b2 + w02
    work[k + 9] += b3 + w10
    work[k + 10] += b4 + w11
    work[k + 11] += b5 + w12
    work[k + 12] += b6 + w20
    work[k + 13] += b7 + w21
    work[k + 14] += b8 + w22
    work[k + 15] += d0
    work[k + 16] += d1
    work[k + 17] += d2
    work[k + 18] += d3
    work[k + 19] += d4
    work[k + 20] += d5


@kernel
def _aba(mp, dq, tau, ddq, work):
    """Articulated-body algorithm after `_transforms` (RBDA ch. 7).

    Articulated inertias are [[A, B], [B^T, D]] at W_IA as A and D symmetric
    (xx, yy, zz, xy, xz, yz) and B row-major; with s_i = e_z, U_i = I^A_i s_i is
    one column of it, and D_i = s_i^T U_i + a_i (the armature).
    """
    n = int(mp[N])
    wx = wy = wz = vx = vy = vz = 0.0
    for i in range(n):
        b = HEADER_SIZE + i * JOINT_SIZE
        o = i * WORK_JOINT_SIZE
        wx, wy, wz, vx, vy, vz = _motion_in(work, o, wx, wy, wz, vx, vy, vz)
        qd = dq[i]
        c = o + W_C
        if mp[b + J_TYPE] == _REVOLUTE:
            work[c], work[c + 1], work[c + 2] = wy * qd, -wx * qd, 0.0
            work[c + 3], work[c + 4], work[c + 5] = vy * qd, -vx * qd, 0.0
            wz += qd
        else:
            work[c], work[c + 1], work[c + 2] = 0.0, 0.0, 0.0
            work[c + 3], work[c + 4], work[c + 5] = wy * qd, -wx * qd, 0.0
            vz += qd
        p0, p1, p2, p3, p4, p5 = _inertia_times(mp, b, wx, wy, wz, vx, vy, vz)
        p0, p1, p2, p3, p4, p5 = _cross_force(wx, wy, wz, vx, vy, vz, p0, p1, p2, p3, p4, p5)
        k = o + W_PA
        work[k], work[k + 1], work[k + 2], work[k + 3], work[k + 4], work[k + 5] = p0, p1, p2, p3, p4, p5
        k = o + W_IA
        for j in range(6):
            work[k + j] = mp[b + J_INERTIA + j]
        hx, hy, hz = mp[b + J_FIRST_MOMENT], mp[b + J_FIRST_MOMENT + 1], mp[b + J_FIRST_MOMENT + 2]
        work[k + 6], work[k + 7], work[k + 8] = 0.0, -hz, hy
        work[k + 9], work[k + 10], work[k + 11] = hz, 0.0, -hx
        work[k + 12], work[k + 13], work[k + 14] = -hy, hx, 0.0
        m = mp[b + J_MASS]
        work[k + 15], work[k + 16], work[k + 17] = m, m, m
        work[k + 18], work[k + 19], work[k + 20] = 0.0, 0.0, 0.0
    for i in range(n - 1, -1, -1):
        b = HEADER_SIZE + i * JOINT_SIZE
        o = i * WORK_JOINT_SIZE
        k, u, p = o + W_IA, o + W_U, o + W_PA
        if mp[b + J_TYPE] == _REVOLUTE:  # column 2: (A[:, 2]; B[2, :])
            u0, u1, u2 = work[k + 4], work[k + 5], work[k + 2]
            u3, u4, u5 = work[k + 12], work[k + 13], work[k + 14]
            d, uu = u2 + mp[b + J_ARMATURE], tau[i] - work[p + 2]
        else:  # column 5: (B[:, 2]; D[:, 2])
            u0, u1, u2 = work[k + 8], work[k + 11], work[k + 14]
            u3, u4, u5 = work[k + 19], work[k + 20], work[k + 17]
            d, uu = u5 + mp[b + J_ARMATURE], tau[i] - work[p + 5]
        work[u], work[u + 1], work[u + 2], work[u + 3], work[u + 4], work[u + 5] = u0, u1, u2, u3, u4, u5
        work[o + W_DU], work[o + W_DU + 1] = d, uu
        if i == 0:
            break
        inv = 1.0 / d
        # Ia = I^A - U U^T / D, in place
        work[k] -= u0 * u0 * inv
        work[k + 1] -= u1 * u1 * inv
        work[k + 2] -= u2 * u2 * inv
        work[k + 3] -= u0 * u1 * inv
        work[k + 4] -= u0 * u2 * inv
        work[k + 5] -= u1 * u2 * inv
        work[k + 6] -= u0 * u3 * inv
        work[k + 7] -= u0 * u4 * inv
        work[k + 8] -= u0 * u5 * inv
        work[k + 9] -= u1 * u3 * inv
        work[k + 10] -= u1 * u4 * inv
        work[k + 11] -= u1 * u5 * inv
        work[k + 12] -= u2 * u3 * inv
        work[k + 13] -= u2 * u4 * inv
        work[k + 14] -= u2 * u5 * inv
        work[k + 15] -= u3 * u3 * inv
        work[k + 16] -= u4 * u4 * inv
        work[k + 17] -= u5 * u5 * inv
        work[k + 18] -= u3 * u4 * inv
        work[k + 19] -= u3 * u5 * inv
        work[k + 20] -= u4 * u5 * inv
        # pa = p + Ia c + U u / D
        c = o + W_C
        c0, c1, c2, c3, c4, c5 = (work[c], work[c + 1], work[c + 2], work[c + 3], work[c + 4],
                                  work[c + 5])
        s = uu * inv
        n0 = (work[p] + work[k] * c0 + work[k + 3] * c1 + work[k + 4] * c2
              + work[k + 6] * c3 + work[k + 7] * c4 + work[k + 8] * c5 + u0 * s)
        n1 = (work[p + 1] + work[k + 3] * c0 + work[k + 1] * c1 + work[k + 5] * c2
              + work[k + 9] * c3 + work[k + 10] * c4 + work[k + 11] * c5 + u1 * s)
        n2 = (work[p + 2] + work[k + 4] * c0 + work[k + 5] * c1 + work[k + 2] * c2
              + work[k + 12] * c3 + work[k + 13] * c4 + work[k + 14] * c5 + u2 * s)
        f0 = (work[p + 3] + work[k + 6] * c0 + work[k + 9] * c1 + work[k + 12] * c2
              + work[k + 15] * c3 + work[k + 18] * c4 + work[k + 19] * c5 + u3 * s)
        f1 = (work[p + 4] + work[k + 7] * c0 + work[k + 10] * c1 + work[k + 13] * c2
              + work[k + 18] * c3 + work[k + 16] * c4 + work[k + 20] * c5 + u4 * s)
        f2 = (work[p + 5] + work[k + 8] * c0 + work[k + 11] * c1 + work[k + 14] * c2
              + work[k + 19] * c3 + work[k + 20] * c4 + work[k + 17] * c5 + u5 * s)
        n0, n1, n2, f0, f1, f2 = _force_out(work, o, n0, n1, n2, f0, f1, f2)
        pp = o - WORK_JOINT_SIZE + W_PA
        work[pp] += n0
        work[pp + 1] += n1
        work[pp + 2] += n2
        work[pp + 3] += f0
        work[pp + 4] += f1
        work[pp + 5] += f2
        _articulated_to_parent(work, o, o - WORK_JOINT_SIZE)
    ax = ay = az = 0.0
    lx, ly, lz = -mp[GRAVITY], -mp[GRAVITY + 1], -mp[GRAVITY + 2]
    for i in range(n):
        b = HEADER_SIZE + i * JOINT_SIZE
        o = i * WORK_JOINT_SIZE
        ax, ay, az, lx, ly, lz = _motion_in(work, o, ax, ay, az, lx, ly, lz)
        c, u = o + W_C, o + W_U
        ax += work[c]
        ay += work[c + 1]
        az += work[c + 2]
        lx += work[c + 3]
        ly += work[c + 4]
        lz += work[c + 5]
        x = (work[o + W_DU + 1] - (work[u] * ax + work[u + 1] * ay + work[u + 2] * az
                                   + work[u + 3] * lx + work[u + 4] * ly + work[u + 5] * lz)
             ) / work[o + W_DU]
        ddq[i] = x
        if mp[b + J_TYPE] == _REVOLUTE:
            az += x
        else:
            lz += x


# -- public kernels -------------------------------------------------------------------


@kernel
def inverse_dynamics(mp, q, dq, ddq, tau, work):
    """tau = M(q) ddq + C(q, dq) dq + G(q) by RNEA; writes ``tau`` (n,)."""
    _transforms(mp, q, work)
    _rnea(mp, dq, ddq, 1.0, tau, work)


@kernel
def forward_dynamics(mp, q, dq, tau, ddq, work):
    """ddq = M(q)^-1 (tau - C(q, dq) dq - G(q)); writes ``ddq`` (n,).

    Bias by RNEA at ddq = 0 (``ddq`` itself is the zero acceleration), M by CRBA,
    solved by L D L^T (see the module docstring for why not ABA).
    """
    n = int(mp[N])
    _transforms(mp, q, work)
    bias = work[n * WORK_JOINT_SIZE + n * n:n * WORK_JOINT_SIZE + n * n + n]
    for i in range(n):
        ddq[i] = 0.0
    _rnea(mp, dq, ddq, 1.0, bias, work)
    for i in range(n):
        bias[i] = tau[i] - bias[i]
    _crba(mp, work)
    _ldlt_solve(work, n, bias, ddq)


@kernel
def slotine_li(mp, q, dq, v, a, tau, work):
    """tau = M(q) a + C(q, dq) v + G(q) with dM/dt - 2C skew-symmetric; writes ``tau``.

    The passivity-based controller's model term (Slotine & Li, 1987), computed
    without forming C by the recursion of Echeandia & Wensing (2021).
    With v = dq, a = ddq it equals `inverse_dynamics`.
    """
    _transforms(mp, q, work)
    _slotine_li(mp, dq, v, a, 1.0, tau, work)


@kernel
def gravity(mp, q, g, work):
    """G(q) = dP/dq, the joint forces that hold the chain at rest; writes ``g`` (n,)."""
    n = int(mp[N])
    _transforms(mp, q, work)
    zero = work[n * WORK_JOINT_SIZE + n * n:n * WORK_JOINT_SIZE + n * n + n]
    for i in range(n):
        zero[i] = 0.0
    _rnea(mp, zero, zero, 1.0, g, work)


@kernel
def mass_matrix(mp, q, M, work):
    """M(q) by CRBA; writes the full symmetric (n, n) array ``M``."""
    n = int(mp[N])
    _transforms(mp, q, work)
    _crba(mp, work)
    wm = n * WORK_JOINT_SIZE
    for i in range(n):
        for j in range(n):
            M[i, j] = work[wm + i * n + j]


@kernel
def coriolis_matrix(mp, q, dq, C, work):
    """C(q, dq), the factorisation of `slotine_li`; writes the (n, n) array ``C``.

    Column j is the Slotine--Li recursion with v = e_j, a = 0 and no gravity.
    """
    n = int(mp[N])
    _transforms(mp, q, work)
    coriolis_columns(mp, dq, work)
    wm = n * WORK_JOINT_SIZE
    for i in range(n):
        for j in range(n):
            C[i, j] = work[wm + i * n + j]


@kernel
def coriolis_columns(mp, dq, work):
    """C(q, dq) row-major into the work's n x n matrix slot (at n `WORK_JOINT_SIZE`),
    the transforms at q already in ``work``: column j is the Slotine--Li recursion
    with v = e_j, a = 0 and no gravity (which leaves that slot alone)."""
    n = int(mp[N])
    wm = n * WORK_JOINT_SIZE
    t = wm + n * n
    zero, unit, col = work[t:t + n], work[t + n:t + 2 * n], work[t + 2 * n:t + 3 * n]
    for i in range(n):
        zero[i] = 0.0
        unit[i] = 0.0
    for j in range(n):
        unit[j] = 1.0
        _slotine_li(mp, dq, unit, zero, 0.0, col, work)
        unit[j] = 0.0
        for i in range(n):
            work[wm + i * n + j] = col[i]


@kernel
def tip_pose(mp, q, T, work):
    """Homogeneous pose (4, 4) of the tip frame in the base frame; writes ``T``."""
    _transforms(mp, q, work)
    o = _world_poses(mp, work)
    w = o + W_WR
    for k in range(3):
        r0, r1, r2 = work[w + 3 * k], work[w + 3 * k + 1], work[w + 3 * k + 2]
        for col in range(3):
            T[k, col] = (r0 * mp[TIP_ROTATION + col] + r1 * mp[TIP_ROTATION + 3 + col]
                         + r2 * mp[TIP_ROTATION + 6 + col])
        T[3, k] = 0.0
    T[0, 3], T[1, 3], T[2, 3] = _tip_origin(mp, work, o)
    T[3, 3] = 1.0


@kernel
def jacobian(mp, q, J, work):
    """Geometric Jacobian (6, n) of the tip origin in the base frame; writes ``J``.

    Rows 0-2 map dq to the tip origin's linear velocity, rows 3-5 to the tip's
    angular velocity. Column i is (z_i x (p_tip - o_i); z_i) for a revolute joint
    and (z_i; 0) for a prismatic one, z_i the joint axis in the base frame.
    """
    n = int(mp[N])
    _transforms(mp, q, work)
    px, py, pz = _tip_origin(mp, work, _world_poses(mp, work))
    for i in range(n):
        o = i * WORK_JOINT_SIZE
        zx, zy, zz = work[o + W_WR + 2], work[o + W_WR + 5], work[o + W_WR + 8]
        if mp[HEADER_SIZE + i * JOINT_SIZE + J_TYPE] == _REVOLUTE:
            dx, dy, dz = px - work[o + W_WO], py - work[o + W_WO + 1], pz - work[o + W_WO + 2]
            J[0, i], J[1, i], J[2, i] = zy * dz - zz * dy, zz * dx - zx * dz, zx * dy - zy * dx
            J[3, i], J[4, i], J[5, i] = zx, zy, zz
        else:
            J[0, i], J[1, i], J[2, i] = zx, zy, zz
            J[3, i], J[4, i], J[5, i] = 0.0, 0.0, 0.0


@kernel
def kinetic_energy(mp, q, dq, work):
    """T = 1/2 dq^T M(q) dq = 1/2 sum_i (v_i^T I_i v_i + a_i dq_i^2), J (a_i the
    armature)."""
    n = int(mp[N])
    _transforms(mp, q, work)
    wx = wy = wz = vx = vy = vz = 0.0
    total = 0.0
    for i in range(n):
        b = HEADER_SIZE + i * JOINT_SIZE
        wx, wy, wz, vx, vy, vz = _motion_in(work, i * WORK_JOINT_SIZE, wx, wy, wz, vx, vy, vz)
        qd = dq[i]
        if mp[b + J_TYPE] == _REVOLUTE:
            wz += qd
        else:
            vz += qd
        n0, n1, n2, f0, f1, f2 = _inertia_times(mp, b, wx, wy, wz, vx, vy, vz)
        total += (wx * n0 + wy * n1 + wz * n2 + vx * f0 + vy * f1 + vz * f2
                  + mp[b + J_ARMATURE] * qd * qd)
    return 0.5 * total


@kernel
def potential_energy(mp, q, work):
    """P(q) = -g . sum_i m_i c_i (c_i the centre of mass in the base frame), J;
    zero for every mass at the base origin, and G = dP/dq."""
    n = int(mp[N])
    _transforms(mp, q, work)
    _world_poses(mp, work)
    sx = sy = sz = 0.0
    for i in range(n):
        b = HEADER_SIZE + i * JOINT_SIZE
        o = i * WORK_JOINT_SIZE
        m = mp[b + J_MASS]
        x, y, z = _rot(work, o + W_WR, mp[b + J_FIRST_MOMENT], mp[b + J_FIRST_MOMENT + 1],
                       mp[b + J_FIRST_MOMENT + 2])
        sx += m * work[o + W_WO] + x
        sy += m * work[o + W_WO + 1] + y
        sz += m * work[o + W_WO + 2] + z
    return -(mp[GRAVITY] * sx + mp[GRAVITY + 1] * sy + mp[GRAVITY + 2] * sz)


@kernel
def forward_dynamics_aba(mp, q, dq, tau, ddq, work):
    """`forward_dynamics` by the articulated-body algorithm (RBDA ch. 7).

    The same ddq to rounding; slower on the shipped arms (module docstring), kept
    for that comparison in the benchmark and tested like the rest.
    """
    _transforms(mp, q, work)
    _aba(mp, dq, tau, ddq, work)
