"""Motors in the loop (`smcarm.simulation.drive`): checked against python-control's
transfer function of the motor (thesis 3.79), the reflected inertia, the energy
balance of the armature, and the current loop's designed bandwidth."""

from __future__ import annotations

import dataclasses
import math

import control
import numpy as np
import pytest

import smcarm
from smcarm.control.pid import PID
from smcarm.control.references import Step
from smcarm.scenario import ScenarioError
from smcarm.simulation.drive import Motors


def _pushing_pid():
    """A PD pushing joint 1 towards a far-away reference: its demand stays large and
    positive, so a drive with a voltage limit applies a constant voltage (a step)."""
    return PID(Kp=1e6, Kd=0.0, Ki=0.0, gravity_compensation=False)


def _single_joint(inertia):
    """One revolute joint without gravity: a link of rotational inertia ``inertia``
    (a point mass of 1e-9 kg at 1e-3 m adds 1e-15 kg·m²)."""
    return smcarm.Arm.planar(masses=[1e-9], lengths=[1e-3], inertias=[inertia], gravity=0.0)


def _step_run(arm, motors, t_final=0.5, rate=10_000.0):
    ref = Step(final=[100.0], time=0.0)
    # the step only saturates the drive: an open-loop experiment, no tracking to judge
    return smcarm.simulate(arm, _pushing_pid(), reference=ref, motors=motors,
                           settings=smcarm.Sampled(rate=rate, substeps=1), t_final=t_final,
                           tracking_bound=math.inf)


def test_step_response_equals_the_motor_transfer_function():
    """With the link's inertia negligible, the joint is the motor's shaft: a 1 V step
    (the drive saturated at 1 V) gives the speed of w/Va = kt / ((Ra + La s)(J s + B)
    + kt kv) (3.79) exactly, to the integrator's error."""
    motors = Motors(voltage_limit=1.0)
    r = _step_run(_single_joint(0.0), motors)
    assert r.ok, r.message
    assert np.all(r.voltage[:, 0] == 1.0)
    resp = control.step_response(smcarm.thesis.motor().transfer_function(), timepts=r.t)
    w = np.asarray(resp.outputs).reshape(-1)
    assert np.max(np.abs(r.dq[:, 0] - w)) < 1e-6 * np.max(np.abs(w))
    # the current too: i/Va = (J s + B) / ((Ra + La s)(J s + B) + kt kv)
    m = smcarm.thesis.motor()
    den = m.transfer_function().den[0][0]
    i_tf = control.tf([m.inertia, m.damping], den)
    i = np.asarray(control.step_response(i_tf, timepts=r.t).outputs).reshape(-1)
    assert np.max(np.abs(r.current[:, 0] - i)) < 1e-6 * np.max(np.abs(i))


@pytest.mark.parametrize("gear", [1.0, 10.0])
def test_reflected_inertia_and_damping(gear):
    """A link of inertia I_L behind a gear N: the motor sees J + I_L / N² and the joint
    moves at w / N; the transfer function with that inertia predicts the joint's speed,
    and the one without the reflection (J + I_L) does not."""
    link = 0.5
    motors = Motors(voltage_limit=1.0, gear_ratio=gear)
    r = _step_run(_single_joint(link), motors)
    assert r.ok, r.message
    m = smcarm.thesis.motor()
    loaded = dataclasses.replace(m, inertia=m.inertia + link / gear ** 2)
    w = np.asarray(control.step_response(loaded.transfer_function(), timepts=r.t).outputs)
    predicted = w.reshape(-1) / gear
    assert np.max(np.abs(r.dq[:, 0] - predicted)) < 1e-6 * np.max(np.abs(predicted))
    unreflected = dataclasses.replace(m, inertia=m.inertia + link)
    w0 = np.asarray(control.step_response(unreflected.transfer_function(), timepts=r.t).outputs)
    if gear > 1.0:
        assert np.max(np.abs(r.dq[:, 0] - w0.reshape(-1) / gear)) > 0.1 * np.max(predicted)


def test_the_plant_gets_the_rotors_and_the_acceleration_they_predict():
    """The reflected inertia in the two-link arm: the plant's armature is N² J, and the
    simulated acceleration equals (M + diag N² J)⁻¹ (N kt i − N² B dq − F − C dq − G)
    at the state and currents the run logged -- not M⁻¹ (...)."""
    arm = smcarm.thesis.arm()
    motors = Motors(gear_ratio=[20.0, 10.0], drive="current")
    plant = motors.with_rotors(arm)
    np.testing.assert_allclose(plant.armature, [400 * 0.0236, 100 * 0.0236], rtol=1e-15)
    # viscous friction only: a Coulomb term's sign flips make a difference quotient of
    # dq meaningless where a joint stops
    friction = smcarm.Friction(viscous=[15.0, 15.0], coulomb=[0.0, 0.0])
    pd = PID(Kp=[900.0, 500.0], Kd=[120.0, 70.0], Ki=0.0, gravity_compensation=True)
    r = smcarm.simulate(arm, pd, friction=friction, motors=motors,
                        settings=smcarm.Sampled(rate=10_000.0), t_final=0.2)
    assert r.ok
    gear = np.array([20.0, 10.0])
    h = r.t[1] - r.t[0]
    for k in (500, 1000, 1500):
        ddq = (r.dq[k + 1] - r.dq[k - 1]) / (2 * h)
        tau = gear * 1.25 * r.current[k] - gear ** 2 * 0.003 * r.dq[k] - friction.torque(r.dq[k])
        expected = plant.forward_dynamics(r.q[k], r.dq[k], tau)
        np.testing.assert_allclose(ddq, expected, rtol=1e-5)
        without = arm.forward_dynamics(r.q[k], r.dq[k], tau)
        assert np.max(np.abs(without - ddq)) > 0.05 * np.max(np.abs(ddq))


def test_supply_energy_balance():
    """∫V i dt = ∫Ra i² dt + ½ La i(T)² + ∫kv N i dq dt: with kt = kv the last is the
    run's energy index (the motors' work at the joints), per joint."""
    sc = smcarm.load_scenario("physical-motors")
    r = smcarm.simulate_scenario(sc, "afstsmc", t_final=2.0)
    assert r.ok
    la = 0.16273
    lhs = r.supply_energy[-1]
    rhs = r.copper_loss[-1] + 0.5 * la * r.current[-1] ** 2 + r.integral("work")
    np.testing.assert_allclose(lhs, rhs, rtol=1e-7)
    assert np.all(lhs > 0)
    rec = {(m["metric"], m["joint"]): m["value"] for m in r.metrics()}
    assert rec[("supply_energy", 1)] == lhs[0] and rec[("copper_loss", 2)] == r.copper_loss[-1, 1]


def test_current_loop_tracks_with_its_bandwidth():
    """The PI loop (Kp = La ωc, Ki = Ra ωc) makes i/i* = ωc / (s + ωc) once back-EMF is
    fed forward: a locked joint (huge link inertia) and a step demand give
    i(t) = i*(1 − exp(−ωc t)), to the discretisation of a 50 kHz loop."""
    bw = 200.0
    motors = Motors(drive="current", current_rate=50_000.0, current_bandwidth=bw)
    arm = _single_joint(1e9)
    # the joint barely moves, so the demand tau = Kp (q_d − q) stays 2 N·m
    ctrl = PID(Kp=1.0, Kd=0.0, Ki=0.0, gravity_compensation=False)
    ref = Step(final=[2.0], time=0.0)
    r = smcarm.simulate(arm, ctrl, reference=ref, motors=motors,
                        settings=smcarm.Sampled(rate=1000.0, substeps=50), t_final=0.05,
                        tracking_bound=math.inf)  # the joint is locked on purpose
    assert r.ok, r.message
    demand = r.tau[:, 0] / 1.25
    wc = 2 * math.pi * bw
    expected = demand * (1.0 - np.exp(-wc * r.t))
    assert np.max(np.abs(r.current[:, 0] - expected)) < 0.02 * np.max(np.abs(demand))
    assert abs(r.current[-1, 0] - demand[-1]) < 1e-3 * abs(demand[-1])


def test_voltage_limit_holds():
    motors = Motors(voltage_limit=24.0, drive="current")
    sc = smcarm.load_scenario("physical-motors")
    r = smcarm.simulate(sc.plant, sc.controllers["smc"], reference=sc.reference,
                        friction=sc.friction, motors=motors,
                        settings=smcarm.Sampled(rate=10_000.0), t_final=1.0)
    assert np.max(np.abs(r.voltage)) == 24.0


def test_motors_on_a_urdf_arm():
    """n joints: UR5 with a motor on each of its six joints tracks its preset reference.

    The motors are the thesis's (§3.6: rotor 0.0236 kg·m²): through a gear of 10 they
    add 2.4 kg·m² to each joint. (Through 50 they would add 59 kg·m² to a wrist of
    0.01, which the UR5's 28 N·m wrist actuators -- its URDF's effort limits, the
    controllers' torque limit -- cannot accelerate: it lags 0.09 rad.)"""
    sc = smcarm.load_scenario("ur5", ["motors.gear_ratio=10.0",
                                      "motors.drive=\"current\""])
    assert sc.controllers["smc"].torque_limit == (150.0, 150.0, 150.0, 28.0, 28.0, 28.0)
    r = smcarm.simulate_scenario(sc, "smc", t_final=1.0)
    assert r.ok, r.message
    assert r.current.shape == (r.t.size, 6) and r.voltage.shape == (r.t.size, 6)
    assert np.max(np.abs(r.e[r.t > 0.5])) < 0.05


def test_without_motors_nothing_changes():
    """No [motors]: the run is the one of the direct-torque loop, bit for bit."""
    sc = smcarm.load_scenario("physical")
    a = smcarm.simulate_scenario(sc, "afstsmc", t_final=0.5)
    b = smcarm.simulate(sc.plant, sc.controllers["afstsmc"], reference=sc.reference,
                        friction=sc.friction, settings=sc.settings, t_final=0.5, motors=None)
    assert np.array_equal(a.q, b.q) and a.voltage is None


def test_saved_run_keeps_the_motor_and_measured_signals(tmp_path):
    sc = smcarm.load_scenario("physical-motors", ["sensors.encoder_counts=4096",
                                                  'sensors.velocity="difference"'])
    r = smcarm.simulate_scenario(sc, "smc", t_final=0.1)
    path, _ = r.save(tmp_path / "run")
    back = smcarm.Result.load(path)
    for name in ("voltage", "current", "supply_energy", "copper_loss", "q_measured",
                 "dq_measured"):
        assert getattr(r, name) is not None
        assert np.array_equal(getattr(back, name), getattr(r, name))
    assert np.array_equal(back.q, r.q)


@pytest.mark.parametrize("key, value, field", [
    ("motors.gear_ratio", -1.0, "motors.gear_ratio"),
    ("motors.inductance", 0.0, "motors.inductance"),
    ("motors.drive", "torque", "motors.drive"),
    ("motors.resistance", [1.0, 2.0, 3.0], "motors.resistance"),
    ("motors.current_rate", 15000.0, "motors.current_rate"),
    ("motors.current_bandwidth", 5000.0, "motors.current_bandwidth"),
    ("motors.voltage_limit", 0.0, "motors.voltage_limit"),
    ("simulation.mode", "continuous", "motors"),
    ("plant.engine", "mujoco", "motors"),
])
def test_bad_motors_values_name_the_field(key, value, field):
    import json
    with pytest.raises(ScenarioError) as info:
        smcarm.load_scenario("physical-motors", [f"{key}={json.dumps(value)}"])
    text = str(info.value)
    assert "\n" not in text and field in text


def test_continuous_mode_is_refused():
    with pytest.raises(ValueError, match="motors need sampled-data"):
        smcarm.simulate(smcarm.thesis.arm(), _pushing_pid(), motors=Motors(),
                        settings=smcarm.Continuous())


def test_a_motor_side_encoder_turns_with_the_motors_gear():
    sc = smcarm.load_scenario("physical-motors", ["sensors.encoder_counts=1000",
                                                  "sensors.encoder_side=\"motor\""])
    np.testing.assert_allclose(sc.sensors.steps(2), 2 * math.pi / (1000 * 20.0))
    with pytest.raises(ScenarioError, match="sensors.gear_ratio must equal motors.gear_ratio"):
        smcarm.load_scenario("physical-motors", ["sensors.encoder_counts=1000",
                                                 "sensors.encoder_side=\"motor\"",
                                                 "sensors.gear_ratio=10.0"])


def test_a_controller_without_a_model_knows_the_rotors(monkeypatch):
    """model None means the exact plant: with motors, the rotors are part of it (the
    packed controller the kernel receives carries the plant with its armature)."""
    from smcarm.simulation import kernel
    arm = smcarm.thesis.arm()
    motors = Motors(gear_ratio=20.0)
    captured = {}
    real = kernel.run_sampled_one  # a single run's entry point

    def spy(x0, dims, setting, plant, control, *rest):
        captured["pp"], captured["cp"] = plant[0].copy(), control[1].copy()
        return real(x0, dims, setting, plant, control, *rest)
    monkeypatch.setattr(kernel, "run_sampled_one", spy)
    smcarm.simulate(arm, _pushing_pid(), motors=motors, t_final=0.01)
    plant = motors.with_rotors(arm)
    np.testing.assert_array_equal(captured["pp"], plant.pack())
    np.testing.assert_array_equal(captured["cp"], _pushing_pid().pack(plant))


@pytest.mark.parametrize("drive", ["voltage", "current"])
def test_motor_work_becomes_the_arms_energy(drive):
    """The mechanical side: without friction and rotor damping, the motors' work at the
    joints ∫N kt i dq dt is the change of the arm's energy, rotors included
    (½ dqᵀ (M + diag N² J) dq + P), and not of the arm's alone."""
    arm = smcarm.thesis.arm()
    motors = Motors(gear_ratio=[20.0, 10.0], damping=0.0, drive=drive)
    pd = PID(Kp=[900.0, 500.0], Kd=[120.0, 70.0], Ki=0.0, gravity_compensation=True)
    r = smcarm.simulate(arm, pd, motors=motors, settings=smcarm.Sampled(rate=10_000.0),
                        t_final=1.0)
    assert r.ok
    plant = motors.with_rotors(arm)
    change = plant.total_energy(r.q[-1], r.dq[-1]) - plant.total_energy(r.q[0], r.dq[0])
    work = r.integral("work").sum()
    assert abs(work - change) < 1e-8 * abs(change)
    bare = arm.total_energy(r.q[-1], r.dq[-1]) - arm.total_energy(r.q[0], r.dq[0])
    assert abs(work - bare) > 1e-3 * abs(change)
