"""Physical properties of the arm models, friction laws and disturbances (docs/thesis.md#plant-models).

Each property is checked against something the code under test does not compute
itself: finite differences of its own M and P, an integrator (scipy's DOP853),
hand-written formulas.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

import smcarm
from smcarm import Arm, Disturbance, Friction

MODELS = ("physical", "thesis-printed", "thesis-code")
POINT_MASS = Arm(masses=(1.0, 1.5), lengths=(1.0, 0.8), inertias=(0.0, 0.0), gravity=9.8)
TABLE_5_2 = smcarm.thesis.arm()

angle = st.floats(-2 * math.pi, 2 * math.pi)
rate = st.floats(-10.0, 10.0)
torque = st.floats(-100.0, 100.0)
joint = st.tuples
q_st = joint(angle, angle).map(np.array)
dq_st = joint(rate, rate).map(np.array)
tau_st = joint(torque, torque).map(np.array)
positive = st.floats(0.1, 5.0)
arm_st = st.builds(
    lambda m, l, i, g, model: Arm(masses=m, lengths=l, inertias=i, gravity=g, model=model),
    joint(positive, positive), joint(positive, positive),
    joint(st.floats(0.0, 30.0), st.floats(0.0, 30.0)), st.floats(0.0, 20.0),
    st.sampled_from(MODELS))

FAST = settings(max_examples=60, deadline=None)


def d_dt(f, q, dq, h=1e-3):
    """d/dt f(q(t)) along q' = dq: fourth-order central difference in t."""
    return (-f(q + 2 * h * dq) + 8 * f(q + h * dq) - 8 * f(q - h * dq) + f(q - 2 * h * dq)) / (12 * h)


def grad(f, q, h=1e-3):
    """∂f/∂q by fourth-order central differences."""
    return np.array([d_dt(f, q, e, h) for e in np.eye(len(q))])


# -- inertia matrix ---------------------------------------------------------------------


@FAST
@given(arm=arm_st, q=q_st)
def test_mass_matrix_symmetric_positive_definite(arm, q):
    m = arm.mass_matrix(q)
    assert m[0, 1] == m[1, 0]
    assert m[0, 0] > 0 and np.linalg.det(m) > 0
    np.linalg.cholesky(m)


@pytest.mark.parametrize("model", MODELS)
def test_mass_matrix_positive_definite_for_table_5_2(model):
    arm = dataclasses.replace(TABLE_5_2, model=model)
    for q2 in np.linspace(-math.pi, math.pi, 73):
        assert np.all(np.linalg.eigvalsh(arm.mass_matrix([0.3, q2])) > 0)


# -- passivity: dM/dt - 2C skew ---------------------------------------------------------


def skew_defect(arm, q, dq):
    """|N + Nᵀ| / scale for N = dM/dt - 2C, dM/dt by finite differences of M.

    dM/dt = |dq| (directional derivative of M along dq / |dq|), so the difference
    step does not shrink with dq. Both dM/dt and C are O(m2 l1 l2 |dq|): that is
    the scale, and it stays meaningful where sin q2 = 0 makes both vanish.
    """
    speed = np.max(np.abs(dq))  # the inf-norm: no underflow for tiny dq
    c = arm.coriolis_matrix(q, dq)
    if speed == 0.0:
        assert np.all(c == 0.0)
        return 0.0
    m_dot = speed * d_dt(arm.mass_matrix, q, dq / speed, h=1e-2)
    n = m_dot - 2 * c
    scale = arm.masses[1] * arm.lengths[0] * arm.lengths[1] * speed
    return np.linalg.norm(n + n.T) / scale


@FAST
@given(arm=arm_st.filter(lambda a: a.model != "thesis-code"), q=q_st, dq=dq_st)
def test_mdot_minus_2c_skew_symmetric(arm, q, dq):
    assert skew_defect(arm, q, dq) <= 1e-8


@pytest.mark.parametrize("arm", [dataclasses.replace(TABLE_5_2, model="thesis-printed"),
                                 TABLE_5_2], ids=["printed", "physical"])
def test_skew_check_holds_on_a_grid(arm):
    for q2 in np.linspace(-3.0, 3.0, 13):
        assert skew_defect(arm, np.array([0.1, q2]), np.array([1.3, -2.1])) <= 1e-8


def test_skew_check_detects_the_thesis_code_coriolis():
    # thesis-code's C lacks l2 while its M has it: the property must fail there,
    # or the check above proves nothing.
    arm = smcarm.thesis.arm(model="thesis-code")
    assert skew_defect(arm, np.array([0.1, 0.7]), np.array([1.3, -2.1])) > 1e-2


# -- energy ---------------------------------------------------------------------------


def energy_drift(arm, x0, t_end=10.0):
    def rhs(t, x):
        return np.concatenate([x[2:], arm.forward_dynamics(x[:2], x[2:], np.zeros(2))])

    sol = solve_ivp(rhs, (0.0, t_end), x0, method="DOP853", rtol=1e-12, atol=1e-12)
    assert sol.success, sol.message
    energy = np.array([arm.total_energy(x[:2], x[2:]) for x in sol.y.T])
    return np.max(np.abs(energy - energy[0])) / abs(energy[0]), sol


ENERGY_CASES = {
    "physical I=0": POINT_MASS,
    "physical Table 5.2": TABLE_5_2,
    "printed Table 5.2": dataclasses.replace(TABLE_5_2, model="thesis-printed"),
}


@pytest.mark.parametrize("name", ENERGY_CASES)
@pytest.mark.parametrize("x0", [(0.3, -0.5, 0.0, 0.0), (1.2, 0.4, 2.0, -3.0)])
def test_energy_conserved_without_torque_or_friction(name, x0):
    arm = ENERGY_CASES[name]
    drift, sol = energy_drift(arm, np.array(x0))
    assert drift <= 1e-8
    # It moved: this is a swinging arm, not a resting one.
    assert np.ptp(sol.y[1]) > 0.1


def test_energy_check_detects_friction():
    arm = TABLE_5_2
    friction = Friction(viscous=(0.5, 0.5))

    def rhs(t, x):
        return np.concatenate([x[2:], arm.forward_dynamics(x[:2], x[2:], np.zeros(2),
                                                           friction=friction)])

    sol = solve_ivp(rhs, (0.0, 2.0), [0.3, -0.5, 0.0, 0.0], method="DOP853", rtol=1e-10, atol=1e-10)
    e = [arm.total_energy(x[:2], x[2:]) for x in sol.y.T]
    assert e[-1] < e[0] - 1e-3


@FAST
@given(arm=arm_st.filter(lambda a: a.model != "thesis-code"), q=q_st)
def test_gravity_is_gradient_of_potential(arm, q):
    g = arm.gravity_vector(q)
    fd = grad(arm.potential_energy, q)
    scale = arm.gravity * sum(arm.masses) * sum(arm.lengths)
    assert np.linalg.norm(g - fd) <= 1e-10 * max(scale, 1.0)


@FAST
@given(arm=arm_st, q=q_st, dq=dq_st)
def test_kinetic_energy_is_half_dq_m_dq(arm, q, dq):
    assert arm.kinetic_energy(q, dq) == pytest.approx(0.5 * dq @ arm.mass_matrix(q) @ dq,
                                                      rel=1e-12, abs=1e-300)


@pytest.mark.parametrize("call", [lambda a: a.potential_energy([0.0, 0.0]),
                                  lambda a: a.total_energy([0.0, 0.0], [0.0, 0.0])],
                         ids=["potential", "total"])
def test_thesis_code_has_no_potential_energy(call):
    with pytest.raises(ValueError, match="thesis-code.*no potential energy"):
        call(smcarm.thesis.arm(model="thesis-code"))


# -- forward and inverse dynamics ------------------------------------------------------


@FAST
@given(arm=arm_st, q=q_st, dq=dq_st, tau=tau_st)
def test_inverse_dynamics_inverts_forward_dynamics(arm, q, dq, tau):
    ddq = arm.forward_dynamics(q, dq, tau)
    back = arm.inverse_dynamics(q, dq, ddq)
    scale = np.linalg.norm(tau) + np.linalg.norm(arm.bias_forces(q, dq)) + 1e-300
    cond = np.linalg.cond(arm.mass_matrix(q))
    assert np.linalg.norm(back - tau) <= 1e-13 * cond * scale


@FAST
@given(arm=arm_st, q=q_st, dq=dq_st, tau=tau_st)
def test_forward_dynamics_solves_the_equation_of_motion(arm, q, dq, tau):
    ddq = arm.forward_dynamics(q, dq, tau)
    expected = np.linalg.solve(arm.mass_matrix(q), tau - arm.coriolis_matrix(q, dq) @ dq
                               - arm.gravity_vector(q))
    cond = np.linalg.cond(arm.mass_matrix(q))
    assert np.linalg.norm(ddq - expected) <= 1e-13 * cond * (np.linalg.norm(expected) + 1.0)


@FAST
@given(q=q_st, dq=dq_st)
def test_bias_forces_are_c_dq_plus_g(q, dq):
    for model in MODELS:
        arm = dataclasses.replace(TABLE_5_2, model=model)
        expected = arm.coriolis_matrix(q, dq) @ dq + arm.gravity_vector(q)
        np.testing.assert_allclose(arm.bias_forces(q, dq), expected, rtol=1e-13, atol=1e-12)


# -- friction --------------------------------------------------------------------------


def hand_friction(viscous, coulomb, law, eps, dq):
    shape = {"sgn": lambda x: float(np.sign(x)), "sin": math.sin,
             "tanh": lambda x: math.tanh(x / eps)}[law]
    return np.array([viscous[i] * dq[i] + coulomb[i] * shape(dq[i]) for i in range(2)])


@pytest.mark.parametrize("law", ["sgn", "sin", "tanh"])
@FAST
@given(dq=dq_st)
def test_friction_laws_match_hand_formulas(law, dq):
    f = Friction(viscous=(15.0, 2.5), coulomb=(6.0, 0.75), law=law, epsilon=0.05)
    np.testing.assert_allclose(f.torque(dq), hand_friction((15.0, 2.5), (6.0, 0.75), law, 0.05, dq),
                               rtol=1e-14, atol=1e-14)


def test_sgn_of_zero_is_zero():
    f = smcarm.thesis.friction()
    np.testing.assert_array_equal(f.torque([0.0, 0.0]), [0.0, 0.0])
    np.testing.assert_array_equal(f.torque([0.0, -0.0]), [0.0, 0.0])
    np.testing.assert_array_equal(f.torque([1e-300, -1e-300]), [6.0, -6.0])


def test_thesis_friction_is_15_dq_plus_6_sgn():
    np.testing.assert_allclose(smcarm.thesis.friction().torque([0.2, -0.1]), [15 * 0.2 + 6, -15 * 0.1 - 6])
    np.testing.assert_allclose(smcarm.thesis.friction(law="sin").torque([0.2, -0.1]),
                               [15 * 0.2 + 6 * math.sin(0.2), -15 * 0.1 + 6 * math.sin(-0.1)])


def test_tanh_law_tends_to_sgn():
    f = Friction(coulomb=(1.0, 1.0), law="tanh", epsilon=1e-6)
    np.testing.assert_allclose(f.torque([1e-3, -1e-3]), [1.0, -1.0], rtol=1e-12)


@FAST
@given(q=q_st, dq=dq_st, tau=tau_st)
def test_friction_enters_forward_dynamics_as_a_torque(q, dq, tau):
    f = smcarm.thesis.friction(law="sin")
    arm = TABLE_5_2
    np.testing.assert_allclose(arm.forward_dynamics(q, dq, tau, friction=f),
                               arm.forward_dynamics(q, dq, tau - hand_friction(
                                   (15.0, 15.0), (6.0, 6.0), "sin", 0.01, dq)),
                               rtol=1e-12, atol=1e-12)


# -- disturbances ----------------------------------------------------------------------

T = np.linspace(0.0, 10.0, 2001)


def torques(d: Disturbance, ts=T, n: int = 2) -> np.ndarray:
    return np.array([d.torque(t, n) for t in ts])


def test_no_disturbance_is_zero():
    assert np.all(torques(Disturbance(amplitude=(3.0, 4.0))) == 0.0)


def test_constant_disturbance():
    assert np.all(torques(Disturbance(kind="constant", amplitude=(1.5, -2.0))) == [1.5, -2.0])


def test_sinusoid_disturbance():
    d = Disturbance(kind="sinusoid", amplitude=(2.0, 0.5), frequency=0.7, phase=0.3)
    s = np.sin(2 * math.pi * 0.7 * T + 0.3)
    np.testing.assert_allclose(torques(d), np.column_stack([2.0 * s, 0.5 * s]), rtol=1e-13,
                               atol=1e-13)


def test_step_disturbance():
    d = Disturbance(kind="step", amplitude=(2.0, -1.0), start=2.5)
    np.testing.assert_array_equal(d.torque(2.5 - 1e-12, 2), [0.0, 0.0])
    np.testing.assert_array_equal(d.torque(2.5, 2), [2.0, -1.0])
    expected = np.where((T >= 2.5)[:, None], [2.0, -1.0], [0.0, 0.0])
    np.testing.assert_array_equal(torques(d), expected)


@pytest.mark.parametrize("seed", [0, 1, 12345])
def test_noise_bounded_by_amplitude(seed):
    a = np.array([2.0, 0.5])
    d = Disturbance(kind="noise", amplitude=tuple(a), frequency=5.0, seed=seed)
    tau = torques(d, np.linspace(0.0, 50.0, 5001))
    assert np.all(np.abs(tau) <= a)
    # Not trivially bounded: it is a genuine signal with spread on both joints.
    assert np.all(np.std(tau, axis=0) > 0.05 * a)
    assert np.all(np.max(np.abs(tau), axis=0) > 0.3 * a)


def test_noise_is_band_limited():
    f = 2.0
    d = Disturbance(kind="noise", amplitude=(1.0, 1.0), frequency=f, seed=3)
    dt = 1e-4
    ts = np.linspace(0.0, 5.0, 401)
    slope = (torques(d, ts + dt) - torques(d, ts - dt)) / (2 * dt)
    # Each component sits at or below f, so |d tau/dt| <= 2 pi f a.
    assert np.all(np.abs(slope) <= 2 * math.pi * f * 1.0 * (1 + 1e-6))


def test_noise_deterministic_by_seed():
    def make(seed):
        return Disturbance(kind="noise", amplitude=(1.0, 1.0), frequency=3.0, seed=seed)

    np.testing.assert_array_equal(torques(make(7)), torques(make(7)))
    assert not np.allclose(torques(make(7)), torques(make(8)))
    # Evaluation order does not matter: it is a function of t.
    d = make(7)
    np.testing.assert_array_equal(d.torque(3.2, 2), torques(d, [5.0, 3.2, 0.1])[1])


def _sines(d: Disturbance, n: int, ts) -> np.ndarray:
    """The noise as its definition says: the mean of its sinusoids, each evaluated by
    NumPy from the frequencies and phases `Disturbance.pack` drew."""
    from smcarm._packing import index
    from smcarm.model.disturbance import D_TERMS_FREQUENCY, D_TERMS_PHASE, NOISE_TERMS
    fo, po = index(D_TERMS_FREQUENCY, n), index(D_TERMS_PHASE, n)
    p = d.pack(n)
    f, phase = p[fo:fo + NOISE_TERMS], p[po:po + n * NOISE_TERMS].reshape(n, NOISE_TERMS)
    a = np.broadcast_to(d.amplitude, (n,))
    return np.array([a * np.sin(2 * math.pi * f * t + phase).mean(axis=1) for t in ts])


@pytest.mark.parametrize("n,frequency", [(2, 5.0), (7, 40.0), (1, 0.3)])
def test_noise_is_the_mean_of_its_sinusoids(n, frequency):
    """The compiled noise (phasors on a grid, rotated, times a Taylor series) equals
    the sum of sines at random times, on the grid and halfway between its points, over
    a long horizon: to the rounding of the sines' own arguments (|2 pi f t| ulps)."""
    from smcarm.model.disturbance import GRID_PER_PERIOD, disturbance_torque
    d = Disturbance(kind="noise", amplitude=tuple(np.linspace(1.0, 3.0, n)),
                    frequency=frequency, seed=11)
    spacing = 1.0 / (GRID_PER_PERIOD * frequency)
    rng = np.random.default_rng(5)
    horizon = 200.0 / frequency
    ts = np.concatenate([np.sort(rng.uniform(0.0, horizon, 3000)),
                         spacing * np.arange(0, 200), spacing * (np.arange(0, 200) + 0.5)])
    p, out, got = d.pack(n), np.empty(n), []
    for t in ts:
        disturbance_torque(p, t, out)
        got.append(out.copy())
    rounding = 2 * math.pi * frequency * horizon * np.finfo(float).eps * 4
    np.testing.assert_allclose(np.array(got), _sines(d, n, ts), rtol=0, atol=3.0 * rounding)


def test_noise_is_one_function_of_t_whatever_was_evaluated_before():
    """The packed vector caches the last grid point's phasors and the last t's offsets:
    values at the same times, evaluated in another order (forward, backward, jumps
    across anchors, repeats) on one vector, are bit for bit those of a fresh vector."""
    from smcarm.model.disturbance import disturbance_torque
    d = Disturbance(kind="noise", amplitude=(2.0, 0.5, 1.0), frequency=5.0, seed=2)
    rng = np.random.default_rng(9)
    ts = np.concatenate([np.arange(0.0, 3.0, 1e-3), rng.uniform(0.0, 30.0, 500)])
    out = np.empty(3)

    def fresh(t):
        disturbance_torque(d.pack(3), t, out)
        return out.copy()

    expected = {t: fresh(t) for t in ts}
    p = d.pack(3)
    for t in [*ts, *ts[::-1], *rng.permutation(ts), *np.repeat(ts[:50], 3)]:
        disturbance_torque(p, t, out)
        assert np.array_equal(out, expected[t]), t


def test_disturbance_enters_forward_dynamics_as_a_torque():
    d = Disturbance(kind="sinusoid", amplitude=(3.0, 1.0), frequency=0.5)
    q, dq, tau = np.array([0.2, -0.4]), np.array([0.5, 1.0]), np.array([1.0, 2.0])
    for t in (0.0, 0.3, 1.7):
        np.testing.assert_allclose(TABLE_5_2.forward_dynamics(q, dq, tau, disturbance=d, t=t),
                                   TABLE_5_2.forward_dynamics(q, dq, tau + d.torque(t, 2)),
                                   rtol=1e-13, atol=1e-13)
