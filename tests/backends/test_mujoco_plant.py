"""MuJoCo as an independent plant: the MJCF of any arm, the closed loop around it, and
``smcarm validate``."""

from __future__ import annotations

import contextlib
import io

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

import smcarm  # noqa: E402
from smcarm import Arm, Sampled  # noqa: E402
from smcarm.backends.mujoco import MujocoArm  # noqa: E402
from smcarm.backends.mujoco_plant import simulate_mujoco  # noqa: E402
from smcarm.cli import main  # noqa: E402
from smcarm.model.robots import DATA  # noqa: E402

RTOL = 1e-9


def _states(n, count=8, seed=3):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        yield rng.uniform(-2, 2, n), rng.uniform(-3, 3, n), rng.uniform(-20, 20, n)


def _rel(a, b):
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


def test_chain_mjcf_is_mujocos_own_urdf_model():
    """The MJCF written from our UR5 chain against MuJoCo's own URDF loader."""
    ours = MujocoArm(Arm(robot="ur5"))
    model = mujoco.MjModel.from_xml_path(str(DATA / "ur5.urdf"))
    data = mujoco.MjData(model)
    assert model.nv == 6
    for q, dq, tau in _states(6):
        data.qpos[:], data.qvel[:], data.qfrc_applied[:] = q, dq, tau
        mujoco.mj_forward(model, data)
        assert _rel(ours.forward_dynamics(q, dq, tau), data.qacc) < RTOL
        assert _rel(ours.bias_forces(q, dq), data.qfrc_bias) < RTOL


@pytest.mark.parametrize("arm", [
    Arm(robot="panda").with_payload(1.5).scaled(mass=1.1),
    Arm.planar(masses=(2.0, 1.5, 1.0), lengths=(0.5, 0.4, 0.3), inertias=(0.05, 0.0, 0.01)),
], ids=["panda+payload", "planar3-point-mass"])
def test_mujoco_arm_is_our_arm(arm):
    """Payload, scaled masses and a point-mass link reach MuJoCo's model exactly."""
    plant = MujocoArm(arm)
    for q, dq, tau in _states(arm.n_joints):
        assert _rel(plant.mass_matrix(q), arm.mass_matrix(q)) < RTOL
        assert _rel(plant.forward_dynamics(q, dq, tau), arm.forward_dynamics(q, dq, tau)) < RTOL


def _validate(*args):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(["validate", *args, "--quiet"])
    return rc, out.getvalue(), err.getvalue()


@pytest.mark.parametrize("t_final", [pytest.param(2.0, id="2s"),
                                     pytest.param(10.0, id="10s", marks=pytest.mark.slow)])
def test_validate_physical_agrees(t_final):
    rc, out, err = _validate("physical", "--set", f"simulation.t_final={t_final}")
    assert rc == 0, out + err
    assert out.strip().endswith("agree")
    for label in ("smc", "stsmc", "afsmc", "afstsmc", "afstsmc-retuned"):
        assert f"\n{label} " in out


def test_validate_physical_afstsmc_agrees_within_a_tenth_of_a_percent():
    rc, out, err = _validate("physical", "--controller", "afstsmc", "--set", "simulation.t_final=1")
    assert rc == 0, out + err
    rows = [line.split() for line in out.splitlines() if line.split()[:1] in (["afstsmc"], ["2"])]
    iae = [float(r[-7].rstrip("%")) for r in rows]  # columns: IAE ... TV
    assert len(iae) == 2 and max(abs(x) for x in iae) < 0.1


def test_difference_shrinks_with_the_mujoco_step():
    """First order in MuJoCo's step with its Euler integrator."""
    sc = smcarm.load_scenario("physical")
    c = sc.controllers["afstsmc"]
    kw = dict(reference=sc.reference, friction=sc.friction, t_final=2.0)
    ref = smcarm.simulate(sc.plant, c, settings=Sampled(rate=1000.0, substeps=10), **kw)
    dq, diae = [], []
    for step in (5e-4, 2.5e-4, 1.25e-4):
        r = simulate_mujoco(sc.plant, c, settings=Sampled(rate=1000.0), timestep=step,
                            integrator="Euler", **kw)
        dq.append(np.abs(r.q - ref.q).max())
        diae.append(np.abs(r.integral("IAE") / ref.integral("IAE") - 1).max())
    for worse, better in zip(dq, dq[1:]):
        assert 1.6 < worse / better < 2.5, dq
    for worse, better in zip(diae, diae[1:]):
        assert 1.6 < worse / better < 2.5, diae
    assert diae[-1] < 0.01


def test_friction_acts_at_every_mujoco_stage():
    """The Panda's AF-STSMC, whose chattering crosses dq = 0 all the time on joints with
    Coulomb friction: with the friction evaluated at each RK4 stage on both plants they
    agree to rounding over 0.2 s."""
    sc = smcarm.load_scenario("panda", ["simulation.t_final=0.2"])
    ours = smcarm.simulate_scenario(sc, "afstsmc")
    theirs = smcarm.simulate_scenario(smcarm.load_scenario(
        "panda", ["simulation.t_final=0.2", "plant.engine=mujoco"]), "afstsmc")
    assert np.abs(theirs.q - ours.q).max() < 1e-9
    assert np.abs(theirs.dq - ours.dq).max() < 1e-7


def test_the_passive_callback_is_given_back():
    """MuJoCo's mjcb_passive is process-wide: a run installs its dispatcher only while
    it runs and restores the callback installed before it (here none)."""
    import smcarm.backends.mujoco_plant as mp

    assert mujoco.get_mjcb_passive() is None
    r = simulate_mujoco(Arm(robot="panda"), smcarm.CTC(model=Arm(robot="panda")),
                        reference=smcarm.Sinusoid(amplitude=0.1), t_final=0.001,
                        settings=Sampled(rate=1000.0), timestep=1e-3)
    assert r.ok
    assert mujoco.get_mjcb_passive() is None and not mp._RUNNING


def test_validate_panda_afstsmc_agrees():
    """The report that validate said "differ" on the Panda's AF-STSMC (IAE of joint 7
    +9 %, ISE +22 %): the friction held over each MuJoCo step. 2 s: long enough for
    the chattering to decorrelate the two runs (max|Δq| 4e-6 rad), where the indices of
    joint 7 differ by 1-4 %, as smcarm's own shadow runs do."""
    rc, out, err = _validate("panda", "--controller", "afstsmc", "--set", "simulation.t_final=2")
    assert rc == 0, out + err
    assert out.strip().endswith("agree") and "shadows: smcarm from q0 moved" in out


def test_validate_still_finds_a_plant_that_differs(monkeypatch):
    """The shadow rule widens a tolerance only to the loop's own sensitivity: the old
    MuJoCo plant (friction and disturbance held over each step) still differs."""
    import smcarm.backends.mujoco_plant as mp

    real, packs = mujoco.mj_step, {}

    def held(model, data):
        tau = data.qfrc_applied.copy()
        force = np.zeros_like(tau)
        mp.add_plant_forces(packs["fp"], packs["dp"], data.time, data.qvel.copy(), force)
        data.qfrc_applied[:] = tau + force
        real(model, data)
        data.qfrc_applied[:] = tau

    monkeypatch.setattr(mp, "_attach", lambda data, fp, dp: packs.update(fp=fp, dp=dp))
    monkeypatch.setattr(mp, "_detach", lambda data: None)
    monkeypatch.setattr(mujoco, "mj_step", held)
    rc, out, err = _validate("panda", "--controller", "afstsmc", "--set", "simulation.t_final=2")
    assert rc == 1 and "differ: afstsmc" in out
    assert "of joint 7 differs by" in err


def test_shadows_widen_the_tolerance_only_where_the_loop_is_sensitive():
    from smcarm.scenario import load
    from smcarm.validate import REL_TOL, validate

    sc = load("panda", ["simulation.t_final=2"])
    sensitive, smooth = validate(sc, ["afstsmc", "ctc"])
    assert sensitive.ok and smooth.ok
    assert sensitive.tolerance("ITSE").max() > REL_TOL
    assert max(smooth.spread[k].max() for k in smooth.spread) < 1e-6
    assert all((smooth.tolerance(k) == REL_TOL).all() for k in smooth.spread)
    assert smooth.max_dq.max() < 1e-12 and sensitive.max_dq.max() < 1e-4


def test_validate_ur5_at_a_fine_step():
    rc, out, err = _validate("ur5", "--controller", "afstsmc", "--set", "simulation.t_final=0.5",
                             "--set", "simulation.substeps=4", "--set", "plant.timestep=2.5e-5")
    assert rc == 0, out + err


def test_validate_planar3_with_noise_draws_the_same_noise():
    """A three-link arm; both plants see the same measurement noise realisation (with
    different draws the trajectories would differ by the noise's effect)."""
    from smcarm.scenario.schema import from_dict
    from smcarm.validate import validate

    data = {"arm": {"masses": [2.0, 1.5, 1.0], "lengths": [0.5, 0.4, 0.3],
                    "inertias": [0.05, 0.03, 0.01]},
            "friction": {"viscous": 1.0, "coulomb": 0.5},
            "reference": {"amplitude": [0.3, 0.2, 0.1]},
            "noise": {"q_std": 1e-3, "dq_std": 0.1, "seed": 4},
            "simulation": {"t_final": 1.0},
            "controllers": {"stsmc": {"k_sqrt": 3.0, "k_int": 5.0}}}
    (a,) = validate(from_dict(data))
    assert a.ok, a.reason
    assert a.max_dq.shape == (3,) and a.max_dq.max() < 1e-4
    # another draw of the same noise moves the trajectory far more than the plants differ
    other = smcarm.simulate_scenario(from_dict({**data, "noise": {**data["noise"], "seed": 5}}), "stsmc")
    assert np.abs(other.q - smcarm.simulate_scenario(from_dict(data), "stsmc").q).max() > 30 * a.max_dq.max()


def test_validate_says_when_they_differ():
    rc, out, err = _validate("physical", "--controller", "afstsmc", "--set", "simulation.rate=1000",
                             "--set", "simulation.output_every=1", "--set", "simulation.t_final=2",
                             "--set", "plant.integrator=Euler", "--set", "plant.timestep=1e-3")
    assert rc == 1
    assert "differ: afstsmc" in out
    assert "IAE of joint 1 differs by" in err


def test_validate_refuses_to_call_two_falling_arms_agreeing():
    """With a 5 N·m torque limit the arm falls on both plants, and falls alike; that the
    two lost runs agree says nothing of the plants, so validate says they differ."""
    rc, out, err = _validate("physical", "--controller", "afstsmc", "--set", "simulation.t_final=3",
                             "--set", "controllers.afstsmc.torque_limit=5")
    assert rc == 1
    assert "differ: afstsmc" in out
    assert "the smcarm run lost tracking" in err and "lost tracking at t = " in err
    from smcarm.scenario import load
    from smcarm.validate import compare
    sc = load("physical", ["simulation.t_final=3", "controllers.afstsmc.torque_limit=5"])
    lost = smcarm.simulate_scenario(sc, "afstsmc")
    assert lost.status == "lost-tracking"
    verdict = compare("afstsmc", lost, lost)  # the very same run: still not an agreement
    assert not verdict.ok and "lost tracking" in verdict.reason


@pytest.mark.parametrize("args,match", [
    (("thesis-code",), "arm.model is 'thesis-code'"),
    (("physical", "--set", "plant.integrator=RK5"), "plant.integrator must be one of"),
    (("physical", "--set", "plant.timestep=-1"), "plant.timestep must be a finite number >= 1e-08 and <= 1"),
    (("physical", "--set", "plant.timestep=3e-5"), "plant.timestep must divide the controller period"),
    (("physical", "--set", "simulation.mode=continuous"), "needs simulation.mode"),
    (("physical", "--controller", "pid"), "--controller must be one of"),
])
def test_validate_refuses_with_one_line(args, match):
    rc, out, err = _validate(*args)
    assert rc == 2
    assert match in err and err.count("\n") == 1 and not out


def test_scenario_runs_on_the_mujoco_engine():
    sc = smcarm.load_scenario("physical", ["plant.engine=mujoco", "simulation.t_final=0.05"])
    r = smcarm.simulate_scenario(sc, "afstsmc")
    assert r.ok and r.settings["engine"] == "mujoco" and r.t[-1] == pytest.approx(0.05)
    assert "plant" in sc.resolved() and sc.resolved()["plant"]["engine"] == "mujoco"


@pytest.mark.parametrize("setting,match", [
    ("simulation.mode=continuous", "plant.engine = \"mujoco\" runs the sampled-data loop"),
    ("arm.model=thesis-code", "needs arm.model = \"physical\""),
])
def test_mujoco_engine_refuses_what_it_cannot_integrate(setting, match):
    with pytest.raises(ValueError, match=match):
        smcarm.load_scenario("physical", ["plant.engine=mujoco", setting])


# -- the measurement chain on MuJoCo's plant ---------------------------------------------

CHAINS = {
    "encoder": dict(encoder_counts=4096),
    "encoder+ekf+delay": dict(encoder_counts=4096, velocity="ekf", delay=2),
    "encoder+difference+jitter": dict(encoder_counts=4096, velocity="difference", cutoff=50.0,
                                      jitter=2e-4, delay=1),
}


@pytest.mark.parametrize("chain", list(CHAINS))
def test_the_measurement_chain_runs_on_mujocos_plant(chain):
    """The same chain on both plants: the same sample times (jitter included), angles on
    the encoder's grid, and AF-STSMC's IAE within 1 % (at 1 kHz, MuJoCo RK4 at 1e-4 s)."""
    from smcarm.simulation.sensors import Sensors
    sc = smcarm.load_scenario("physical", ["simulation.preset=hardware-1k",
                                           "simulation.substeps=10"])
    sensors = Sensors(**CHAINS[chain])
    kw = dict(reference=sc.reference, friction=sc.friction, settings=sc.settings, t_final=5.0,
              sensors=sensors)
    ours = smcarm.simulate(sc.plant, sc.controllers["afstsmc"], **kw)
    theirs = simulate_mujoco(sc.plant, sc.controllers["afstsmc"], timestep=1e-4, **kw)
    assert ours.ok and theirs.ok
    assert np.array_equal(ours.t, theirs.t)
    if sensors.jitter:
        assert np.abs(np.diff(theirs.t) - 1e-3).max() > 1e-4  # the samples did move
    step = 2 * np.pi / 4096
    if sensors.velocity == "exact":  # the controller saw the encoder's counts
        np.testing.assert_allclose(theirs.q_measured / step, np.round(theirs.q_measured / step),
                                   atol=1e-9)
        assert np.abs(theirs.q_measured - theirs.q).max() <= step / 2 + 1e-12
    np.testing.assert_allclose(theirs.integral("IAE"), ours.integral("IAE"), rtol=1e-2)
    if sensors.delay:  # nothing reaches the arm before the first computed torque arrives
        assert np.all(theirs.tau[:sensors.delay] == 0.0)
        assert np.any(theirs.tau[sensors.delay] != 0.0)


def test_estimate_runs_on_mujocos_plant():
    from smcarm.estimator_comparison import compare
    sc = smcarm.load_scenario("physical", ["plant.engine=mujoco", "simulation.preset=hardware-1k",
                                           "simulation.t_final=1", "sensors.encoder_counts=4096"])
    rows = compare(sc, ["afstsmc"])
    assert [r.source for r in rows] == ["exact", "difference", "ekf"]
    assert all(r.status == "ok" for r in rows)
    assert rows[2].velocity_rms.max() < rows[1].velocity_rms.min()  # the EKF's velocity is better


def test_validate_refuses_motors():
    rc, out, err = _validate("physical-motors")
    assert rc == 2 and "MuJoCo's plant does not have" in err and err.count("\n") == 1


def test_validate_with_the_measurement_chain_agrees():
    """Both plants behind the same encoder and EKF: they agree, and the header says so."""
    rc, out, err = _validate("physical", "--controller", "afstsmc", "--set", "simulation.t_final=1",
                             "--set", "sensors.encoder_counts=4096", "--set", "sensors.velocity=ekf")
    assert rc == 0, out + err
    assert "both with the measurement chain (encoder 4096.0 counts/rev, velocity by ekf)" in out


def test_two_mujoco_runs_in_threads_both_complete():
    """`smcarm compare` runs its controllers in threads: MuJoCo compiles a model while
    another run's passive callback is installed only under the plant's lock (it failed
    with 'engine error: Python exception raised' without it)."""
    from concurrent.futures import ThreadPoolExecutor

    from smcarm.experiment import inputs, plan, simulate_inputs
    sc = smcarm.load_scenario("physical", ["simulation.preset=hardware-1k",
                                           "simulation.t_final=0.2", 'plant.engine="mujoco"'])
    labels = ["smc", "stsmc", "afsmc", "afstsmc"]
    with ThreadPoolExecutor(2) as pool:
        got = list(pool.map(lambda lab: simulate_inputs([inputs(plan(sc, lab))])[0], labels))
    alone = [simulate_inputs([inputs(plan(sc, lab))])[0] for lab in labels]
    for a, b in zip(got, alone):
        assert a.status == "ok" and np.array_equal(a.q, b.q)
