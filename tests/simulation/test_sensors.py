"""The measurement chain of the sampled-data loop (`smcarm.simulation.sensors`)."""

from __future__ import annotations

import contextlib
import io
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import smcarm
from smcarm import DiscreteController, Sampled, simulate
from smcarm.cli import main
from smcarm.simulation import sensors as sn
from smcarm.simulation.estimators import Difference
from smcarm.simulation.sensors import Sensors

RATE = 1000.0
SC = smcarm.load_scenario("physical")


def run(sensors=None, label="afstsmc-retuned", t_final=2.0, **kw):
    c = SC.controllers[label]
    return simulate(SC.plant, c, reference=SC.reference, friction=SC.friction,
                    settings=kw.pop("settings", Sampled(rate=RATE)), t_final=t_final,
                    sensors=sensors, **kw)


@settings(max_examples=300, deadline=None)
@given(x=st.floats(-50.0, 50.0), counts=st.integers(1, 1 << 20))
def test_quantiser_error_is_at_most_half_a_count(x, counts):
    step = 2 * math.pi / counts
    y = sn.quantise(step, x)
    assert abs(y - x) <= 0.5 * step * (1 + 1e-12)
    assert abs(y / step - round(y / step)) < 1e-6  # a whole number of counts


@pytest.mark.parametrize("side,gear", [("joint", 1.0), ("motor", 50.0)])
def test_measured_angles_are_counts_within_half_a_count(side, gear):
    s = Sensors(encoder_counts=2048, encoder_side=side, gear_ratio=gear)
    r = run(s)
    step = 2 * math.pi / (2048 * gear)
    err = np.abs(r.q_measured - r.q)
    assert err.max() <= 0.5 * step * (1 + 1e-9)
    assert err.max() > 0.4 * step  # the quantiser acts: errors fill the half count
    counts = r.q_measured / step
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-6)
    np.testing.assert_array_equal(r.dq_measured, r.dq)  # velocity stays exact


@pytest.mark.parametrize("delay", [1, 3])
def test_a_delay_of_k_samples_shifts_the_torque_by_exactly_k(delay):
    r = run(Sensors(delay=delay))
    # the torques the controller computed from the run's own samples
    c = SC.controllers["afstsmc-retuned"]
    computed = DiscreteController(c, SC.plant, rate=RATE, reference=SC.reference).step_many(r.t, r.q, r.dq)
    np.testing.assert_array_equal(r.tau[delay:], computed[:-delay])
    np.testing.assert_array_equal(r.tau[:delay], 0.0)
    assert not np.array_equal(r.tau[1:], computed[1:])


def test_difference_is_the_backward_difference_of_the_measured_angles():
    r = run(Sensors(encoder_counts=4096, velocity="difference"))
    np.testing.assert_allclose(r.dq_measured[1:], np.diff(r.q_measured, axis=0) * RATE,
                               rtol=1e-12, atol=1e-9)
    assert np.all(r.dq_measured[0] == 0.0)


def test_the_difference_filter_is_a_first_order_lag():
    cutoff = 30.0
    r = run(Sensors(velocity="difference", cutoff=cutoff))
    raw = np.diff(r.q, axis=0) * RATE
    a = 1 - math.exp(-2 * math.pi * cutoff / RATE)
    v = np.zeros(2)
    for k in range(1, r.t.size):
        v = v + a * (raw[k - 1] - v)
        np.testing.assert_allclose(r.dq_measured[k], v, rtol=1e-10, atol=1e-12)


def test_jitter_moves_the_samples_within_its_bound_and_repeats():
    bound = 2e-4
    a = run(Sensors(jitter=bound, seed=1))
    b = run(Sensors(jitter=bound, seed=1))
    c = run(Sensors(jitter=bound, seed=2))
    nominal = np.arange(a.t.size) / RATE
    dev = a.t - nominal
    assert np.abs(dev).max() <= bound and np.abs(dev).max() > 0.9 * bound
    assert dev[0] == 0.0 and dev[-1] == 0.0
    assert abs(dev.mean()) < 0.1 * bound  # uniform about zero
    np.testing.assert_array_equal(a.t, b.t)
    np.testing.assert_array_equal(a.q, b.q)
    assert not np.array_equal(a.t, c.t)
    # the dense IAE hardly moves: the same loop, sampled a little off the grid
    assert np.allclose(a.integral("IAE"), run().integral("IAE"), rtol=0.05)


def test_sensors_off_is_the_plain_loop():
    np.testing.assert_array_equal(run(Sensors()).tau, run().tau)
    assert run(Sensors()).q_measured is None


@pytest.mark.parametrize("estimator,velocity", [
    (Difference(cutoff=50.0), dict(velocity="difference", cutoff=50.0)),
    ("ekf", dict(velocity="ekf")),
])
def test_deployed_estimator_reproduces_the_loop_bit_for_bit(estimator, velocity):
    """A DiscreteController given the encoder counts computes the loop's torques."""
    s = Sensors(encoder_counts=4096, **velocity)
    r = run(s, label="afstsmc")
    est = s.estimator(2) if estimator == "ekf" else estimator
    dc = DiscreteController(SC.controllers["afstsmc"], SC.plant, rate=RATE, reference=SC.reference,
                            estimator=est)
    counts = np.array([[sn.quantise(2 * math.pi / 4096, x) for x in row] for row in r.q])
    np.testing.assert_array_equal(dc.step_many(r.t, counts), r.tau)
    dc.reset()
    np.testing.assert_array_equal(dc.step(r.t[0], counts[0]), r.tau[0])
    np.testing.assert_array_equal(dc.step(r.t[1], counts[1]), r.tau[1])
    np.testing.assert_array_equal(dc.estimate[1], r.dq_measured[1])


def _cli(*args):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(list(args))
    return rc, out.getvalue(), err.getvalue()


@pytest.mark.parametrize("setting,match", [
    ("sensors.delay=-1", "sensors.delay must be an integer >= 0"),
    ("sensors.delay=1.5", "sensors.delay must be an integer"),
    ("sensors.velocity=kalman", "sensors.velocity must be one of"),
    ("sensors.encoder_counts=[1024, 1024, 1024]", "sensors.encoder_counts must hold one number per joint"),
    ("sensors.encoder_counts=-4", "sensors.encoder_counts must be a finite number >= 0"),
    ("sensors.encoder_side=shaft", "sensors.encoder_side must be one of"),
    ("sensors.cutoff=0", "sensors.cutoff must be a number > 0"),
    ("sensors.jitter=1e-3", "sensors.jitter must be below half the controller period"),
    ("sensors.velocity=ekf", "sensors.ekf_measurement_std is needed"),
    ("sensors.rate=3", "sensors.rate: unknown key"),
])
def test_bad_sensors_exit_2_naming_the_field(setting, match, tmp_path):
    rc, out, err = _cli("run", "physical", "--set", setting, "--out", str(tmp_path / "o"), "--quiet")
    assert rc == 2
    assert match in err and err.count("\n") == 1, err
    assert not (tmp_path / "o").exists()


def test_sensors_need_the_sampled_mode(tmp_path):
    rc, out, err = _cli("show", "physical", "--set", "simulation.preset=ode45", "--set",
                        "sensors.delay=1")
    assert rc == 2 and "sensors: the measurement chain needs simulation.mode" in err


def test_scenario_sensors_reach_the_run():
    sc = smcarm.load_scenario("physical", ["sensors.encoder_counts=1024", "sensors.velocity=difference",
                                           "simulation.t_final=0.1"])
    r = smcarm.simulate_scenario(sc, "smc")
    step = 2 * math.pi / 1024
    assert r.q_measured is not None and np.abs(r.q_measured - r.q).max() <= step / 2
    assert sc.resolved()["sensors"]["encoder_counts"] == 1024
