"""`smcarm.DiscreteController` against the sampled-data simulator: the same torques,
bit for bit, from the simulator's own measured samples."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import smcarm
from smcarm import DiscreteController, Sampled, load_scenario, simulate
from smcarm.control.registry import CONTROLLERS

RATE = 1000.0


def _thesis_runs():
    arm = smcarm.thesis.arm()
    for name, cls in CONTROLLERS.items():
        # a torque limit that binds in the transient, so the saturation is exercised
        yield name, arm, cls(torque_limit=(60.0, 40.0)), smcarm.thesis.reference()


@pytest.mark.parametrize("name,arm,controller,reference", list(_thesis_runs()),
                         ids=[n for n in CONTROLLERS])
def test_thesis_arm_torques_bit_for_bit(name, arm, controller, reference):
    run = simulate(arm, controller, reference=reference, friction=smcarm.thesis.friction(),
                   settings=Sampled(rate=RATE), t_final=1.0, x0=[0.2, -0.1, 0.0, 0.0])
    assert run.ok
    dc = DiscreteController(controller, arm, rate=RATE, reference=reference)
    one = np.array([dc.step(t, q, dq).copy() for t, q, dq in zip(run.t, run.q, run.dq)])
    np.testing.assert_array_equal(one, run.tau)
    dc.reset()
    np.testing.assert_array_equal(dc.step_many(run.t, run.q, run.dq), run.tau)
    if name in ("smc", "stsmc"):  # the saturation acted on these
        assert np.any(np.abs(run.tau) == np.array([60.0, 40.0]))


def test_controller_state_follows_the_simulator():
    """After sample k the controller's state is the simulator's state at sample k + 1."""
    arm, c = smcarm.thesis.arm(), smcarm.AFSTSMC()
    run = simulate(arm, c, friction=smcarm.thesis.friction(), settings=Sampled(rate=RATE), t_final=0.2)
    dc = DiscreteController(c, arm, rate=RATE, reference=smcarm.thesis.reference())
    np.testing.assert_array_equal(dc.state, run.controller_state[0])
    for k in range(len(run.t) - 1):
        dc.step(run.t[k], run.q[k], run.dq[k])
        np.testing.assert_array_equal(dc.state, run.controller_state[k + 1])


@pytest.fixture(scope="module")
def panda():
    return load_scenario("panda")


@pytest.mark.parametrize("label", ["smc", "stsmc", "afsmc", "afstsmc", "ctc", "pd"])
def test_panda_torques_bit_for_bit(panda, label):
    settings = Sampled(rate=RATE)
    run = smcarm.simulate_scenario(panda, label, settings=settings, t_final=0.3)
    assert run.ok
    dc = DiscreteController(panda.controllers[label], panda.plant, rate=RATE,
                            reference=panda.reference)
    np.testing.assert_array_equal(dc.step_many(run.t, run.q, run.dq), run.tau)
    dc.reset()
    for k in (0, 1, 2):
        np.testing.assert_array_equal(dc.step(run.t[k], run.q[k], run.dq[k]), run.tau[k])


def test_streamed_reference_equals_the_evaluated_one():
    arm, c = smcarm.thesis.arm(), smcarm.STSMC()
    ref = smcarm.thesis.reference()
    a = DiscreteController(c, arm, rate=RATE, reference=ref)
    b = DiscreteController(c, arm, rate=RATE)
    rng = np.random.default_rng(1)
    for k in range(50):
        t = k / RATE
        q, dq = rng.normal(size=2), rng.normal(size=2)
        r = ref.evaluate(t, arm)[0]
        b.set_reference(r[:2], r[2:4], r[4:])
        np.testing.assert_array_equal(a.step(t, q, dq), b.step(t, q, dq))


def test_reset_holds_the_start_pose_and_repeats():
    arm, c = smcarm.thesis.arm(), smcarm.PID()
    dc = DiscreteController(c, arm, rate=RATE)
    dc.reset(q0=[0.3, -0.2])
    # at the held pose the PD torque is the gravity compensation alone
    np.testing.assert_allclose(dc.step(0.0, np.array([0.3, -0.2]), np.zeros(2)),
                               arm.gravity_vector([0.3, -0.2]), rtol=1e-12)
    first = [dc.step(k / RATE, np.array([0.31, -0.2]), np.zeros(2)).copy() for k in range(5)]
    dc.reset(q0=[0.3, -0.2])
    dc.step(0.0, np.array([0.3, -0.2]), np.zeros(2))
    again = [dc.step(k / RATE, np.array([0.31, -0.2]), np.zeros(2)).copy() for k in range(5)]
    np.testing.assert_array_equal(first, again)


def test_returned_torque_is_a_read_only_view():
    dc = DiscreteController(smcarm.SMC(), smcarm.thesis.arm(), rate=RATE, reference=smcarm.thesis.reference())
    tau = dc.step(0.0, np.zeros(2), np.zeros(2))
    with pytest.raises(ValueError):
        tau[0] = 1.0


@pytest.mark.parametrize("call,match", [
    (lambda dc: dc.step(0.0, np.zeros(3), np.zeros(2)), r"q must have shape \(2,\)"),
    (lambda dc: dc.step(0.0, [0.0, np.nan], [0.0, 0.0]), r"q must be finite"),
    (lambda dc: dc.step(0.0, np.array([0.0, np.nan]), np.zeros(2)), r"q must be finite"),
    (lambda dc: dc.step(0.0, np.zeros(2), np.array([np.inf, 0.0])), r"dq must be finite"),
    (lambda dc: dc.step(0.0, np.zeros(2)), r"dq is needed"),
    (lambda dc: dc.step_many(np.zeros(3), np.zeros((3, 2)), np.zeros((2, 2))), r"dq must have shape"),
    (lambda dc: dc.set_reference([0.0, 0.0]), r"set_reference"),
])
def test_bad_calls_name_the_argument(call, match):
    dc = DiscreteController(smcarm.SMC(), smcarm.thesis.arm(), rate=RATE, reference=smcarm.thesis.reference())
    with pytest.raises(ValueError, match=match):
        call(dc)


@pytest.mark.parametrize("kwargs,match", [
    (dict(rate=0.0), r"rate must be a finite number > 0"),
    (dict(rate=RATE, reference="sin"), r"reference must be an smcarm reference"),
    (dict(rate=RATE, estimator="kalman"), r"estimator must be None"),
    (dict(rate=RATE, estimator="ekf"), r"measurement_std is needed.*EKF\(encoder_counts=4096\)"),
])
def test_bad_construction_names_the_field(kwargs, match):
    with pytest.raises(ValueError, match=match):
        DiscreteController(smcarm.SMC(), smcarm.thesis.arm(), **kwargs)


def test_controller_model_mismatch_is_carried():
    """The controller's own model (not the arm) drives its equivalent control."""
    arm = smcarm.thesis.arm()
    model = arm.scaled(mass=1.2)
    c = dataclasses.replace(smcarm.SMC(), model=model)
    a = DiscreteController(c, arm, rate=RATE, reference=smcarm.thesis.reference())
    b = DiscreteController(smcarm.SMC(), arm, rate=RATE, reference=smcarm.thesis.reference())
    q, dq = np.array([0.1, 0.2]), np.array([0.3, -0.1])
    assert not np.array_equal(a.step(0.01, q, dq), b.step(0.01, q, dq))


@pytest.mark.parametrize("name, label", [("panda", "afstsmc"), ("ur5", "ctc"),
                                         ("physical", "stsmc")])
def test_built_from_a_scenario_as_its_run(name, label):
    """`experiment.discrete_controller` takes the run's own inputs (`experiment.inputs`):
    on a scenario's run it gives the simulator's torques to the bit."""
    from smcarm import experiment

    sc = load_scenario(name, ["simulation.preset=hardware-1k", "simulation.t_final=0.3",
                              "noise.q_std=0", "noise.dq_std=0"])
    run = smcarm.simulate_scenario(sc, label)
    assert run.ok
    dc = experiment.discrete_controller(sc, label)
    assert dc.rate == sc.settings.rate
    np.testing.assert_array_equal(dc.step_many(run.t, run.q, run.dq), run.tau)


def test_a_continuous_scenario_has_no_discrete_controller():
    from smcarm import experiment
    from smcarm.scenario.schema import ScenarioError

    sc = load_scenario("thesis-corrected", ["simulation.mode=\"continuous\""])
    with pytest.raises(ScenarioError, match="simulation.mode"):
        experiment.discrete_controller(sc, "smc")


def test_the_calls_the_errors_suggest_work():
    """The missing-dq error and the bare "ekf" error name the same calls, and they run."""
    from smcarm.simulation.estimators import EKF

    arm, ref = smcarm.thesis.arm(), smcarm.thesis.reference()
    plain = DiscreteController(smcarm.SMC(), arm, rate=RATE, reference=ref)
    with pytest.raises(ValueError) as no_dq:
        plain.step(0.0, np.zeros(2))
    with pytest.raises(ValueError) as bare:
        DiscreteController(smcarm.SMC(), arm, rate=RATE, estimator="ekf")
    for message in (str(no_dq.value), str(bare.value)):
        assert "EKF(encoder_counts=4096)" in message and "estimator='difference'" in message
        assert "smcarm.simulation.estimators" in message
    for estimator in ("difference", EKF(encoder_counts=4096), EKF(measurement_std=1e-3)):
        dc = DiscreteController(smcarm.SMC(), arm, rate=RATE, reference=ref, estimator=estimator)
        dc.reset(q0=np.zeros(2))
        assert np.all(np.isfinite(dc.step(0.0, np.zeros(2))))
