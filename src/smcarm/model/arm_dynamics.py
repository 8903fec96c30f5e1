"""Compiled dynamics of any packed arm: one entry point per quantity for n joints.

An arm packs into one float vector ``mp`` (`smcarm.Arm.pack`) whose first two
entries say what it is::

    mp[0]   kind: TWO_LINK (0) -- the planar two-link closed form of
            `smcarm.model.two_link`, its parameters at mp[2:12];
            CHAIN (1) -- any serial chain, computed by the recursive algorithms of
            `smcarm.model.rbda` (its own layout after mp[1])
    mp[1]   n, the number of joints

    mp[0]   COUPLED (3) -- a chain with mimic joints: n independent coordinates,
            computed by `smcarm.model.coupled` over its serial paths

A plant whose parameters change during a run (a payload picked up and released)
packs as a schedule, kind SCHEDULED (2): ``(2, n, k, L, t_1 .. t_{k-1}, pack_0, ...,
pack_{k-1})``, k packs of one length L, pack_i in force from t_i on (t_0 = -inf).
Only the simulator's plant reads it (`plant_at`); every function below takes one
arm's pack.

Every function takes joint vectors as 1-D arrays of length n (views of the
simulator's state are fine) and a scratch ``work`` of at least `work_size(n)`
entries, writes its result into the output array it is given, and never
allocates. The closed form is the fast path for the thesis arm; both paths agree
to rounding on a planar two-link arm (tested).
"""

from __future__ import annotations

from smcarm._jit import kernel
from smcarm.model import coupled as cp
from smcarm.model import two_link as tl
from smcarm.model import rbda

TWO_LINK, CHAIN, SCHEDULED, COUPLED = 0, 1, 2, 3
assert COUPLED == cp.COUPLED
HEAD = 2  # kind, n


def work_size(n: int) -> int:
    """Scratch entries any function here needs for an n-joint arm: a chain's, or a
    coupled arm's of n coordinates (`smcarm.model.coupled.scratch_size`)."""
    return max(rbda.work_size(n), cp.scratch_size(n))


@kernel
def work_size_k(n):
    """`work_size` inside compiled code."""
    return max(rbda.work_size_k(n), cp.scratch_size_k(n))


@kernel(inline="always")
def segment_at(pp, t):
    """Which pack of a schedule ``pp`` is in force at time t: the last whose event
    time has come (0 before the first event)."""
    k = int(pp[2])
    i = 0
    while i < k - 1 and t >= pp[4 + i]:
        i += 1
    return i


@kernel(inline="always")
def segment_start(pp, i):
    """Where pack i of a schedule ``pp`` starts in it (each is ``pp[3]`` long)."""
    return 4 + (int(pp[2]) - 1) + i * int(pp[3])


@kernel(inline="always")
def plant_at(pp, t):
    """The arm's pack in force at time t: ``pp`` itself, or of a schedule the pack
    whose time has come (module docstring)."""
    if pp[0] != SCHEDULED:
        return pp[0:pp.shape[0]]
    start = segment_start(pp, segment_at(pp, t))
    return pp[start:start + int(pp[3])]


@kernel(inline="always")
def _p(mp):
    return mp[HEAD:]


@kernel
def forward_dynamics(mp, q, dq, tau, ddq, work):
    """ddq = M(q)^-1 (tau - C(q, dq) dq - G(q)) for the net joint torque tau."""
    if mp[0] == TWO_LINK:
        ddq[0], ddq[1] = tl.forward_dynamics(_p(mp), q[0], q[1], dq[0], dq[1], tau[0], tau[1])
    elif mp[0] == COUPLED:
        cp.forward_dynamics(mp, q, dq, tau, ddq, work)
    else:
        rbda.forward_dynamics(mp, q, dq, tau, ddq, work)


@kernel
def slotine_li(mp, q, dq, v, a, tau, work):
    """tau = M(q) a + C(q, dq) v + G(q), with the C for which dM/dt - 2C is skew.

    The term every sliding-mode controller needs (v = dq_r, a = ddq_r); with
    v = dq it is the inverse dynamics."""
    if mp[0] == TWO_LINK:
        p = _p(mp)
        m11, m12, m22, h, g1, g2 = tl.terms(p, q[0], q[1])
        k1, k2 = tl.coriolis_product(h, dq[0], dq[1], v[0], v[1])
        tau[0] = m11 * a[0] + m12 * a[1] + k1 + g1
        tau[1] = m12 * a[0] + m22 * a[1] + k2 + g2
    elif mp[0] == COUPLED:
        cp.slotine_li(mp, q, dq, v, a, tau, work)
    else:
        rbda.slotine_li(mp, q, dq, v, a, tau, work)


@kernel
def inverse_dynamics(mp, q, dq, ddq, tau, work):
    """tau = M(q) ddq + C(q, dq) dq + G(q)."""
    if mp[0] == TWO_LINK:
        tau[0], tau[1] = tl.inverse_dynamics(_p(mp), q[0], q[1], dq[0], dq[1], ddq[0], ddq[1])
    elif mp[0] == COUPLED:
        cp.inverse_dynamics(mp, q, dq, ddq, tau, work)
    else:
        rbda.inverse_dynamics(mp, q, dq, ddq, tau, work)


@kernel
def gravity(mp, q, g, work):
    """G(q)."""
    if mp[0] == TWO_LINK:
        g[0], g[1] = tl.gravity_vector(_p(mp), q[0], q[1])
    elif mp[0] == COUPLED:
        cp.gravity(mp, q, g, work)
    else:
        rbda.gravity(mp, q, g, work)


@kernel(inline="always")
def _two_link_mass_matrix(mp, q, M, work):
    m11, m12, m22 = tl.mass_matrix(_p(mp), q[1])
    M[0, 0], M[0, 1], M[1, 0], M[1, 1] = m11, m12, m12, m22


@kernel
def mass_matrix(mp, q, M, work):
    """M(q) into the (n, n) array M."""
    if mp[0] == TWO_LINK:
        _two_link_mass_matrix(mp, q, M, work)
    elif mp[0] == COUPLED:
        cp.mass_matrix(mp, q, M, work)
    else:
        rbda.mass_matrix(mp, q, M, work)


def mass_matrix_kernel(kind: float):
    """`mass_matrix`'s branch for one kind, for a caller in Python (`smcarm.Arm`): its
    first call compiles that kind's kernels only, not every kind's (about 2 s of a
    first run, where the gains' units are mapped with the model's inertia)."""
    return {TWO_LINK: _two_link_mass_matrix, COUPLED: cp.mass_matrix}.get(kind, rbda.mass_matrix)


@kernel
def coriolis_matrix(mp, q, dq, C, work):
    """C(q, dq) into the (n, n) array C (dM/dt - 2C skew)."""
    if mp[0] == TWO_LINK:
        c11, c12, c21, c22 = tl.coriolis_matrix(_p(mp), q[1], dq[0], dq[1])
        C[0, 0], C[0, 1], C[1, 0], C[1, 1] = c11, c12, c21, c22
    elif mp[0] == COUPLED:
        cp.coriolis_matrix(mp, q, dq, C, work)
    else:
        rbda.coriolis_matrix(mp, q, dq, C, work)


@kernel
def kinetic_energy(mp, q, dq, work):
    if mp[0] == TWO_LINK:
        return tl.kinetic_energy(_p(mp), q[1], dq[0], dq[1])
    if mp[0] == COUPLED:
        return cp.kinetic_energy(mp, q, dq, work)
    return rbda.kinetic_energy(mp, q, dq, work)


@kernel
def potential_energy(mp, q, work):
    if mp[0] == TWO_LINK:
        return tl.potential_energy(_p(mp), q[0], q[1])
    if mp[0] == COUPLED:
        return cp.potential_energy(mp, q, work)
    return rbda.potential_energy(mp, q, work)
