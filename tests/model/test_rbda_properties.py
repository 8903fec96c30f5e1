"""Physical and algebraic properties of the rigid-body kernels, from analysis alone.

Differences of our own M and P stand in for their derivatives; the tolerances
follow from the difference steps (each test says how), and every property
compares two different algorithms or an algorithm with calculus, never a kernel
with itself.
"""

from __future__ import annotations

import sys

import numpy as np
import pytest
from numba.core.registry import CPUDispatcher

from _rigid_body import Ours, chain_named, rel, states

from smcarm import _jit
from smcarm.model import rbda

ARMS = ("planar3", "ur5", "panda", "mixed")
EPS = np.finfo(float).eps


@pytest.fixture(scope="module", params=ARMS)
def arm(request, tmp_path_factory):
    chain = chain_named(request.param, tmp_path_factory.mktemp("urdf"))
    return request.param, chain, Ours(chain)


def central(f, x, direction, h):
    return (f(x + h * direction) - f(x - h * direction)) / (2.0 * h)


# Central differences: truncation ~ h^2 |f'''| / 6 and rounding ~ eps |f| / h, both
# relative to |f| for these smooth trigonometric functions of O(1) angles. At
# h = 1e-5 that is ~2e-11 + 2e-11; the tolerance 1e-8 leaves a factor 100 for the
# constants, and a wrong sign or factor in any term is O(1).
H = 1e-5
FD_RTOL = 1e-8


def test_coriolis_is_the_christoffel_factorisation(arm):
    """C_ij = sum_k Gamma_ijk dq_k with Gamma_ijk = (dM_ij/dq_k + dM_ik/dq_j - dM_jk/dq_i) / 2:
    the factorisation for which dM/dt - 2C is skew (and the one Slotine--Li uses)."""
    name, chain, ours = arm
    n = chain.n_joints
    for q, dq, _ in states(chain, 21, 16):
        dm = np.array([central(ours.mass_matrix, q, np.eye(n)[k], H) for k in range(n)])  # [k, i, j]
        gamma = 0.5 * (dm.transpose(1, 2, 0) + dm.transpose(1, 0, 2) - dm)  # [i, j, k]
        c = ours.coriolis_matrix(q, dq)
        assert rel(c, gamma @ dq) <= FD_RTOL, name


def test_mdot_minus_2c_is_skew(arm):
    name, chain, ours = arm
    for q, dq, _ in states(chain, 22):
        mdot = central(ours.mass_matrix, q, dq, H)  # dM/dt along the motion
        n = mdot - 2.0 * ours.coriolis_matrix(q, dq)
        assert np.linalg.norm(n + n.T) <= FD_RTOL * np.linalg.norm(mdot), name


def test_slotine_li_is_m_a_plus_c_v_plus_g(arm):
    """The recursion against the matrices formed explicitly (M by CRBA, G by RNEA),
    and with v = dq, a = ddq against RNEA itself."""
    name, chain, ours = arm
    rng = np.random.default_rng(23)
    for q, dq, a in states(chain, 23):
        v = rng.uniform(-3.0, 3.0, chain.n_joints)
        explicit = ours.mass_matrix(q) @ a + ours.coriolis_matrix(q, dq) @ v + ours.gravity(q)
        assert rel(ours.slotine_li(q, dq, v, a), explicit) <= 1e-12, name
        assert rel(ours.slotine_li(q, dq, dq, a), ours.inverse_dynamics(q, dq, a)) <= 1e-12, name


def test_inverse_dynamics_undoes_forward_dynamics(arm):
    name, chain, ours = arm
    for q, dq, tau in states(chain, 24):
        for fd in (ours.forward_dynamics, ours.forward_dynamics_aba):
            back = ours.inverse_dynamics(q, dq, fd(q, dq, tau))
            # M ddq ~ tau - bias: the solve's error is cond(M) eps relative, M's condition
            # number at most ~1e4 on these arms
            assert rel(back, tau) <= 1e-10, (name, fd.__name__)


def test_mass_matrix_is_symmetric_positive_definite_and_gives_kinetic_energy(arm):
    name, chain, ours = arm
    for q, dq, _ in states(chain, 25):
        m = ours.mass_matrix(q)
        assert np.array_equal(m, m.T), name
        assert np.linalg.eigvalsh(m).min() > 0.0, name
        assert abs(ours.kinetic_energy(q, dq) - 0.5 * dq @ m @ dq) <= 1e-13 * (0.5 * dq @ m @ dq), name


def test_gravity_is_the_gradient_of_the_potential(arm):
    name, chain, ours = arm
    n = chain.n_joints
    for q, _, _ in states(chain, 26):
        grad = np.array([central(ours.potential_energy, q, np.eye(n)[k], H) for k in range(n)])
        g = ours.gravity(q)
        # rounding relative to P (not to G, which can be small): eps |P| / H
        scale = np.linalg.norm(g) + abs(ours.potential_energy(q))
        assert np.linalg.norm(grad - g) <= FD_RTOL * scale, name


def test_jacobian_maps_rates_to_the_tip_velocity(arm):
    """Linear: d(p_tip)/dt; angular: the axial vector of dR/dt R^T."""
    name, chain, ours = arm
    for q, dq, _ in states(chain, 27):
        dt = central(ours.tip_pose, q, dq, H)
        r = ours.tip_pose(q)[:3, :3]
        w = dt[:3, :3] @ r.T
        twist = np.concatenate([dt[:3, 3], [w[2, 1], w[0, 2], w[1, 0]]])
        assert rel(ours.jacobian(q) @ dq, twist) <= FD_RTOL, name


def test_tip_pose_is_a_rigid_motion(arm):
    name, chain, ours = arm
    for q, _, _ in states(chain, 28, 8):
        t = ours.tip_pose(q)
        assert np.abs(t[:3, :3] @ t[:3, :3].T - np.eye(3)).max() <= 8 * EPS * chain.n_joints, name
        assert t[3].tolist() == [0.0, 0.0, 0.0, 1.0], name


def rk4_energy_drift(ours, q, dq, h, t_end=1.0):
    """Largest |E(t) - E(0)| along a torque-free RK4 run of forward_dynamics."""
    n, zero = len(q), np.zeros(len(q))

    def f(x):
        return np.concatenate([x[n:], ours.forward_dynamics(x[:n], x[n:], zero)])

    def energy(x):
        return ours.kinetic_energy(x[:n], x[n:]) + ours.potential_energy(x[:n])

    x = np.concatenate([q, dq])
    e0, drift = energy(x), 0.0
    for _ in range(round(t_end / h)):
        k1 = f(x)
        k2 = f(x + 0.5 * h * k1)
        k3 = f(x + 0.5 * h * k2)
        k4 = f(x + h * k3)
        x = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        drift = max(drift, abs(energy(x) - e0))
    return drift, e0


@pytest.mark.parametrize("name", ["planar3", "panda"])
def test_energy_is_conserved_without_torque(name, tmp_path):
    """RK4's energy error is O(h^4): bounded, and ~16x smaller per halving of h.

    Steps 4 ms and 2 ms keep the drift far above rounding (~1e-13 J) and in the
    asymptotic range, so the ratio is 16 within the spread of its constants."""
    chain = chain_named(name, tmp_path)
    ours = Ours(chain)
    rng = np.random.default_rng(29)
    q, dq = rng.uniform(-1.0, 1.0, chain.n_joints), rng.uniform(-2.0, 2.0, chain.n_joints)
    coarse, e0 = rk4_energy_drift(ours, q, dq, 4e-3)
    fine, _ = rk4_energy_drift(ours, q, dq, 2e-3)
    scale = abs(e0) + ours.kinetic_energy(q, dq)
    assert coarse <= 1e-5 * scale, (name, coarse)
    assert 10.0 <= coarse / fine <= 24.0, (name, coarse / fine)


def test_views_and_stale_work_give_the_same_bits():
    """Kernels index their vectors from 0, so slices of one state vector work, and a
    work buffer longer than needed and full of garbage changes nothing."""
    chain = chain_named("panda")
    n, mp = chain.n_joints, chain.pack().copy()
    rng = np.random.default_rng(30)
    x = rng.uniform(-1.0, 1.0, 3 * n + 5)
    q, dq, tau = x[1:1 + n], x[1 + n:1 + 2 * n], x[1 + 2 * n:1 + 3 * n]
    clean = np.zeros(rbda.work_size(n))
    dirty = rng.uniform(-1e6, 1e6, rbda.work_size(n) + 50)
    out = np.zeros(n + 4)
    expected = np.zeros(n)
    rbda.forward_dynamics(mp, q.copy(), dq.copy(), tau.copy(), expected, clean)
    rbda.forward_dynamics(mp, q, dq, tau, out[2:2 + n], dirty)
    assert np.array_equal(out[2:2 + n], expected)
    assert out[0] == out[1] == out[-1] == 0.0
    rbda.slotine_li(mp, q.copy(), dq.copy(), dq.copy(), tau.copy(), expected, clean)
    rbda.slotine_li(mp, q, dq, dq, tau, out[2:2 + n], dirty)
    assert np.array_equal(out[2:2 + n], expected)


def test_work_size_is_one_formula_from_python_and_kernels():
    assert all(rbda.work_size(n) == rbda.work_size_k(n) for n in range(1, 10))
    assert rbda.work_size(7) == 7 * rbda.WORK_JOINT_SIZE + 49 + rbda.WORK_VECTORS * 7


def test_kernels_compile_without_reference_counting():
    """With numba's runtime off a kernel cannot allocate: an array creation inside one
    would fail to compile. Every kernel here must be compiled that way."""
    _jit.materialize()  # kernels are numba dispatchers from their first use on
    found = {name: d for name, d in vars(rbda).items() if isinstance(d, CPUDispatcher)}
    assert {"forward_dynamics", "inverse_dynamics", "slotine_li", "gravity", "mass_matrix",
            "coriolis_matrix", "tip_pose", "jacobian", "kinetic_energy", "potential_energy",
            "work_size_k"} <= set(found)
    assert all(d.targetoptions.get("_nrt") is False for d in found.values()), sys.version


def test_callable_from_a_kernel_on_views_of_one_state():
    """As the simulator calls them: from compiled code without reference counting, on
    slices of one state vector, the work buffer sized by work_size_k inside."""
    from smcarm._jit import kernel

    @kernel
    def derivative(mp, x, tau, dx, work):
        n = int(mp[1])
        if work.size < work_size_k(n):
            return False
        for i in range(n):
            dx[i] = x[n + i]
        forward_dynamics(mp, x[:n], x[n:2 * n], tau, dx[n:2 * n], work)
        return True

    work_size_k, forward_dynamics = rbda.work_size_k, rbda.forward_dynamics
    chain = chain_named("panda")
    n, ours = chain.n_joints, Ours(chain)
    rng = np.random.default_rng(31)
    x, tau = rng.uniform(-1.0, 1.0, 2 * n), rng.uniform(-5.0, 5.0, n)
    dx = np.zeros(2 * n)
    assert derivative(chain.pack().copy(), x, tau, dx, np.zeros(rbda.work_size(n)))
    assert np.array_equal(dx[:n], x[n:])
    assert np.array_equal(dx[n:], ours.forward_dynamics(x[:n], x[n:], tau))
