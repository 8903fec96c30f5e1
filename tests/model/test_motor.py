"""PMDC motor: transfer function against 3.79–3.81, state space, kernels and validation."""

import smcarm
import dataclasses
import math
import re

import control
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from smcarm.model import motor as mo
from smcarm.model.motor import Motor

# Table 3.3, typed in from the thesis.
J, R, L, B, K = 0.0236, 7.72, 0.16273, 0.003, 1.25

pos = st.floats(1e-3, 1e2)
motor_st = st.builds(Motor, inertia=pos, resistance=pos, inductance=pos,
                     damping=st.floats(0.0, 10.0), torque_constant=st.floats(1e-2, 10.0),
                     back_emf_constant=st.floats(1e-2, 10.0), gear_ratio=st.floats(0.1, 200.0))


def coeffs(tf):
    return np.asarray(tf.num[0][0], float), np.asarray(tf.den[0][0], float)


def test_thesis_defaults_are_table_3_3():
    m = smcarm.thesis.motor()
    assert (m.inertia, m.resistance, m.inductance, m.damping) == (J, R, L, B)
    assert (m.torque_constant, m.back_emf_constant, m.gear_ratio) == (K, K, 1.0)
    assert m.voltage_limit == math.inf
    assert m == Motor()


def test_transfer_function_is_equation_3_81():
    num, den = coeffs(smcarm.thesis.motor().transfer_function())
    assert num.tolist() == [1.25]
    # 3.81 prints 4 decimals; 0.00384 and 0.18268 are rounded, 1.58566 truncated,
    # so each printed value is within one unit of its last digit.
    np.testing.assert_allclose(den, [0.0038, 0.1827, 1.5856], rtol=0, atol=1e-4)
    # ... and exactly the expanded products of 3.79 (3.80).
    np.testing.assert_allclose(den, [J * L, B * L + R * J, R * B + K * K], rtol=1e-15, atol=0)


@settings(deadline=None)  # the first call compiles the kernels
@given(motor_st, st.floats(1e-3, 1e3))
def test_transfer_function_equals_3_79_on_the_imaginary_axis(m, w):
    s = 1j * w
    expect = m.torque_constant / ((m.resistance + m.inductance * s) * (m.inertia * s + m.damping)
                                  + m.torque_constant * m.back_emf_constant)
    got = complex(m.transfer_function()(s))
    assert abs(got - expect) <= 1e-12 * abs(expect)


@settings(deadline=None)  # the first call compiles the kernels
@given(motor_st)
def test_dc_gain_equals_state_space_steady_state(m):
    sys = m.state_space()
    x_ss = np.linalg.solve(sys.A, -sys.B @ np.array([1.0, 0.0]))  # 1 V, no load
    w_ss = (sys.C @ x_ss)[0]
    hand = m.torque_constant / (m.resistance * m.damping + m.torque_constant * m.back_emf_constant)
    assert m.transfer_function().dcgain() == pytest.approx(w_ss, rel=1e-10)
    assert w_ss == pytest.approx(hand, rel=1e-10)
    assert x_ss[1] == pytest.approx(hand, rel=1e-10)  # state order [i, w]


def test_state_space_step_matches_transfer_function_step():
    m = smcarm.thesis.motor()
    t = np.linspace(0.0, 2.0, 801)
    ss_step = control.step_response(m.state_space(), timepts=t, input_indices=0, output_indices=0)
    tf_step = m.step_response(t)
    assert isinstance(tf_step, control.TimeResponseData)
    ws = np.squeeze(ss_step.outputs)
    wt = np.squeeze(tf_step.outputs)
    np.testing.assert_allclose(ws, wt, rtol=0, atol=1e-10 * np.max(np.abs(wt)))
    assert wt[-1] == pytest.approx(m.transfer_function().dcgain(), rel=1e-6)  # settled by 2 s


def test_step_response_matches_integrated_kernel():
    m = smcarm.thesis.motor()
    mp = m.pack()
    t = np.linspace(0.0, 1.0, 201)

    def rhs(_, x):
        return mo.motor_derivatives(mp, x[0], x[1], 1.0, 0.0)

    sol = solve_ivp(rhs, (0.0, 1.0), [0.0, 0.0], method="DOP853", t_eval=t, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(sol.y[1], np.squeeze(m.step_response(t).outputs), rtol=0, atol=1e-9)


@settings(deadline=None)  # the first call compiles the kernels
@given(motor_st, st.floats(-10, 10), st.floats(-100, 100), st.floats(-50, 50), st.floats(-5, 5))
def test_kernel_derivatives_equal_state_space(m, i, w, va, tl):
    sys = m.state_space()
    expect = sys.A @ np.array([i, w]) + sys.B @ np.array([va, tl])
    got = mo.motor_derivatives(m.pack(), i, w, va, tl)
    np.testing.assert_allclose(got, expect, rtol=1e-12, atol=1e-12 * (1 + np.abs(expect).max()))


def test_state_space_signals_are_named():
    sys = smcarm.thesis.motor().state_space()
    assert sys.state_labels == ["i", "w"]
    assert sys.input_labels == ["Va", "T_L"]
    assert sys.output_labels == ["w", "i"]
    # A load torque slows the rotor.
    assert control.dcgain(sys)[0, 1] < 0


def test_first_order_transfer_function_neglects_inductance():
    m = smcarm.thesis.motor()
    num, den = coeffs(m.first_order_transfer_function())
    assert num.tolist() == [K]
    np.testing.assert_allclose(den, [R * J, R * B + K * K], rtol=1e-15)
    # Same DC gain, but a different (first-order) response: 3.80 is not this.
    full, first = m.transfer_function(), m.first_order_transfer_function()
    assert first.dcgain() == pytest.approx(full.dcgain(), rel=1e-12)
    t = np.linspace(0.0, 0.5, 101)
    gap = np.abs(np.squeeze(control.step_response(first, timepts=t).outputs)
                 - np.squeeze(control.step_response(full, timepts=t).outputs))
    assert gap.max() > 0.05 * full.dcgain()
    # With a vanishing inductance the full model tends to the first-order one.
    tiny = dataclasses.replace(m, inductance=1e-9)
    for w in (0.1, 1.0, 10.0):
        assert complex(tiny.transfer_function()(1j * w)) == pytest.approx(
            complex(first(1j * w)), rel=1e-6)


@settings(deadline=None)  # the first call compiles the kernels
@given(motor_st, st.floats(-50, 50), st.floats(-5, 5))
def test_voltage_for_torque_holds_the_current_that_gives_the_torque(m, tau, dq):
    mp = m.pack()
    volts = mo.voltage_for_torque(mp, tau, dq)
    current = tau / (m.gear_ratio * m.torque_constant)
    assert mo.joint_torque(mp, current) == pytest.approx(tau, rel=1e-12, abs=1e-12)
    di, _ = mo.motor_derivatives(mp, current, m.gear_ratio * dq, volts, 0.0)
    scale = abs(volts) / m.inductance + 1.0
    assert abs(di) <= 1e-12 * scale  # quasi-static: di/dt = 0 at that current and speed


def test_voltage_for_torque_is_clipped_to_the_limit():
    m = Motor(voltage_limit=24.0, gear_ratio=10.0)
    mp = m.pack()
    assert mo.voltage_for_torque(mp, 1e3, 0.0) == 24.0
    assert mo.voltage_for_torque(mp, -1e3, 0.0) == -24.0
    assert mo.voltage_for_torque(mp, 0.0, 100.0) == 24.0  # back-emf alone exceeds the supply
    small = mo.voltage_for_torque(mp, 1.0, 0.1)
    assert small == pytest.approx(R * 1.0 / (10 * K) + K * 10 * 0.1, rel=1e-14)
    assert mo.clip_voltage(mp, 30.0) == 24.0 and mo.clip_voltage(mp, -3.0) == -3.0


def test_reflected_inertia_and_damping_scale_with_gear_ratio_squared():
    m = Motor(gear_ratio=50.0)
    assert m.reflected_inertia() == pytest.approx(2500 * J, rel=1e-15)
    assert m.reflected_damping() == pytest.approx(2500 * B, rel=1e-15)
    assert Motor().reflected_inertia() == J


def test_pack_layout_follows_motor_fields():
    m = Motor(gear_ratio=3.0, voltage_limit=12.0)
    assert dict(zip(mo.MOTOR_FIELDS, m.pack().tolist())) == {
        f.name: getattr(m, f.name) for f in dataclasses.fields(m)}


def test_motor_is_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        Motor().inertia = 1.0


@pytest.mark.parametrize("field", ["inertia", "resistance", "inductance", "torque_constant",
                                   "back_emf_constant", "gear_ratio", "voltage_limit"])
@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, "abc"])
def test_bad_positive_field_is_named(field, bad):
    with pytest.raises(ValueError, match=rf"^{re.escape(field)} must be .*> 0"):
        Motor(**{field: bad})


@pytest.mark.parametrize("bad", [-0.1, math.nan, math.inf])
def test_bad_damping_is_named(bad):
    with pytest.raises(ValueError, match=r"^damping must be a finite number >= 0"):
        Motor(damping=bad)


@pytest.mark.parametrize("field", ["inertia", "resistance", "inductance", "gear_ratio"])
def test_infinite_parameters_rejected(field):
    with pytest.raises(ValueError, match=rf"^{field} must be a finite number"):
        Motor(**{field: math.inf})


def test_zero_damping_and_unlimited_voltage_allowed():
    m = Motor(damping=0.0, voltage_limit=math.inf)
    assert m.damping == 0.0 and m.voltage_limit == math.inf
    assert mo.voltage_for_torque(m.pack(), 1e6, 0.0) > 1e5
