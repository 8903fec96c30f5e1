"""A status that tells the truth: a completed run whose tracking error leaves its bound
after the transient is "lost-tracking" (the time, joint and bound in its message, its
metrics kept), and the share of samples at the torque limit is measured per joint.

The two runs that used to pass as "ok": the 7-joint Panda under AF-STSMC gains sized
for the two-link arm (torque units that cannot hold seven joints against gravity), and
the physical two-link arm with a 5 N·m torque limit, which lets it fall."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

import smcarm
from smcarm.experiment import Run
from smcarm.scenario import ScenarioError, load
from smcarm.simulation.result import (DEFAULT_TRACKING_BOUND, SATURATION_WARNING, Result,
                                      saturation_warnings)

DATA = Path(__file__).parents[1] / "data" / "arms"


def first_violation(r: Result, bounds, t0):
    """Independently of `check_tracking`: the first output time >= t0 at which some
    |e_j| > bound_j, and the joints above their bound then."""
    e = np.abs(r.q - r.qd)
    for k in range(r.t.size):
        if r.t[k] >= t0 and np.any(e[k] > bounds):
            return r.t[k], np.nonzero(e[k] > bounds)[0]
    return None, None


def same_records(a, b) -> bool:
    """Two record lists equal, NaN equal to NaN."""
    return len(a) == len(b) and all(
        {k: v for k, v in x.items() if k != "value"} == {k: v for k, v in y.items() if k != "value"}
        and np.array_equal(x["value"], y["value"], equal_nan=True) for x, y in zip(a, b))


# -- the two runs that were "ok" -------------------------------------------------------------

@pytest.fixture(scope="module")
def panda_lost():
    arm = smcarm.Arm.shipped("panda")
    ctrl = smcarm.AFSTSMC(c=10.0, k_sqrt=5.0, k_int=12.0, gamma=1e-2)
    return smcarm.simulate(arm, ctrl, reference=smcarm.Sinusoid(amplitude=0.2))


def test_panda_with_two_link_gains_loses_tracking_when_and_where_it_does(panda_lost):
    r = panda_lost
    assert r.status == "lost-tracking" and not r.ok and r.completed
    assert r.t[-1] == pytest.approx(10.0)  # it ran to the end: the solver had no complaint
    t_lost, joints = first_violation(r, np.ones(7), 2.0)
    assert t_lost is not None
    assert f"lost tracking at t = {t_lost:.4g} s" in r.message
    j = joints[np.argmax(np.abs(r.e[np.searchsorted(r.t, t_lost), joints]))]
    assert f"joint {j + 1} ({r.joint_names[j]})" in r.message
    assert "> 1 rad (metrics.tracking_bound" in r.message
    # the metrics are those of the run, and they say it
    assert r.metric("max_error", int(j) + 1) > 1.0
    assert repr(r).endswith(f"{r.message!r})")


def test_check_is_idempotent_and_gives_the_solvers_outcome_back(panda_lost):
    r = panda_lost
    again = r.check_tracking()
    assert (again.status, again.message) == (r.status, r.message)
    # without a bound, the falling arm still broke the Panda's velocity limits
    fast = r.check_tracking(math.inf)
    assert fast.status == "velocity-limit" and fast.message.startswith("velocity limit exceeded")
    assert fast.check_tracking().message == r.message
    free = dataclasses.replace(r, velocity_limit=None).check_tracking(math.inf)
    assert (free.status, free.message) == ("ok", "completed")
    assert free.check_tracking().message == r.message
    # judging changes no number
    for name in ("t", "q", "dq", "qd", "tau", "integrals"):
        assert np.array_equal(getattr(free, name), getattr(r, name))
    assert same_records(free.metrics(), r.metrics())


def test_physical_arm_with_a_5_Nm_limit_falls_and_is_lost_and_saturated():
    sc = load("physical", ["controllers.afstsmc.torque_limit=5"])
    run = Run(sc, "afstsmc", smcarm.simulate_scenario(sc, "afstsmc"), sc.setting_name)
    r = run.result
    assert r.status == "lost-tracking"
    t_lost, joints = first_violation(r, np.ones(2), sc.metrics.transient)
    assert f"lost tracking at t = {t_lost:.4g} s" in r.message and "joint 1 (joint1)" in r.message
    assert r.torque_limit == (5.0, 5.0)
    sat = r.saturation(sc.metrics.transient)
    k0 = np.searchsorted(r.t, sc.metrics.transient)
    expected = (np.abs(r.tau[k0:]) >= 5.0).mean(axis=0)
    assert np.array_equal(sat, expected) and sat[0] > 0.9
    records = run.records()  # a lost run keeps its metrics
    assert {x["metric"] for x in records} >= {"IAE", "max_error", "saturation"}
    got = {x["joint"]: x["value"] for x in records if x["metric"] == "saturation"}
    assert got == {1: sat[0], 2: sat[1]}
    (line,) = saturation_warnings("afstsmc", r, sc.metrics.transient)
    assert "afstsmc" in line and "joint 1" in line and f"{100 * SATURATION_WARNING:g} %" in line


# -- the rule, on a run whose error is set by hand ----------------------------------------------

@pytest.fixture(scope="module")
def base():
    """A 3 s thesis run (1 kHz output), tracking well: |e| < 0.05 rad."""
    r = smcarm.simulate(smcarm.thesis.arm(), smcarm.AFSTSMC.preset("appendix"), t_final=3.0)
    assert r.ok and np.abs(r.e).max() < 0.05
    return r


def with_error(r, e):
    """``r`` with q = qd + e (as the solver left it: status ok, its message)."""
    return dataclasses.replace(r, q=r.qd + e)


def test_an_error_inside_the_transient_is_not_lost_tracking(base):
    e = np.zeros_like(base.q)
    e[base.t < 1.9, 0] = 2.5  # e.g. a start far from the reference
    assert with_error(base, e).check_tracking().status == "ok"
    assert with_error(base, e).check_tracking(transient=0.0).status == "lost-tracking"


def test_an_error_after_the_transient_is_lost_at_its_first_sample(base):
    t = base.t
    k1, k2, k3 = (int(np.searchsorted(t, x)) for x in (1.0, 2.5, 2.7))
    e = np.zeros_like(base.q)
    e[k2:, 1] = -1.2
    e[k1:k1 + 500, 1] = 3.0  # during the transient too
    r = with_error(base, e).check_tracking()
    assert r.status == "lost-tracking"
    assert r.message.startswith(f"lost tracking at t = {t[k2]:.4g} s: |e| of joint 2 (joint2) "
                                f"reached 1.2 rad > 1 rad (metrics.tracking_bound")
    assert f"first above it at t = {t[k1]:.4g} s" in r.message
    # a bound per joint (q = qd + e rounds: the bound a hair above the error)
    assert with_error(base, e).check_tracking([1.0, 1.2 + 1e-9]).status == "ok"
    e[k3:, 0] = 0.5  # later, and only beyond a tight bound of joint 1
    assert f"at t = {t[k2]:.4g} s: |e| of joint 2" in \
        with_error(base, e).check_tracking([0.1, 1.1]).message
    assert f"at t = {t[k3]:.4g} s: |e| of joint 1" in \
        with_error(base, e).check_tracking([0.1, 1.3]).message


def test_a_run_no_longer_than_the_transient_is_judged_on_its_last_sample(base):
    e = np.zeros_like(base.q)
    e[-1, 0] = 1.5
    assert with_error(base, e).check_tracking(transient=10.0).status == "lost-tracking"
    e[-1, 0] = 0.0
    e[:-1, 0] = 1.5
    assert with_error(base, e).check_tracking(transient=10.0).status == "ok"


def test_a_prismatic_joint_is_bounded_in_metres(base):
    assert DEFAULT_TRACKING_BOUND == {"revolute": 1.0, "prismatic": 0.5}
    e = np.zeros_like(base.q)
    e[base.t >= 1.5, 1] = 0.6
    r = dataclasses.replace(with_error(base, e), joint_types=("revolute", "prismatic"))
    assert list(r.tracking_bounds()) == [1.0, 0.5]
    lost = r.check_tracking()
    assert lost.status == "lost-tracking" and "reached 0.6 m > 0.5 m" in lost.message
    assert with_error(base, e).check_tracking().status == "ok"  # 0.6 rad is within 1 rad


def test_failed_runs_keep_their_status_and_bad_bounds_are_refused(base):
    e = np.full_like(base.q, 5.0)
    diverged = dataclasses.replace(with_error(base, e), status="diverged", message="diverged")
    assert diverged.check_tracking() is diverged and not diverged.completed
    for bad in (0.0, -1.0, [1.0, 0.0], [1.0, 1.0, 1.0], math.nan):
        with pytest.raises(ValueError, match="tracking_bound"):
            base.check_tracking(bad)


def test_the_solvers_message_survives_lost_tracking(base):
    collapsed = "completed, but the step collapsed below 1e-10 s on 3 steps"
    r = dataclasses.replace(with_error(base, np.full_like(base.q, 2.0)), message=collapsed)
    lost = r.check_tracking()
    assert lost.status == "lost-tracking" and lost.message.endswith("; " + collapsed)
    assert lost.check_tracking(10.0).message == collapsed


# -- saturation ----------------------------------------------------------------------------------

def test_saturation_is_the_share_of_samples_after_the_transient_at_the_limit(base):
    assert base.torque_limit is None and base.saturation() is None
    assert "saturation" not in {x["metric"] for x in base.metrics()}
    tau = np.zeros_like(base.tau)
    late = np.nonzero(base.t >= 2.0)[0]
    tau[late[: late.size // 4], 0] = -7.0          # a quarter of the late samples, at -limit
    tau[base.t < 2.0, 1] = 3.0                      # only during the transient
    r = dataclasses.replace(base, tau=tau, torque_limit=(7.0, 3.0))
    assert np.allclose(r.saturation(), [(late.size // 4) / late.size, 0.0])
    assert saturation_warnings("x", r) and not saturation_warnings(
        "x", dataclasses.replace(r, torque_limit=(8.0, 3.0)))
    # the records gain one row per joint; every other record is unchanged
    plain = dataclasses.replace(base, tau=tau).metrics()
    limited = r.metrics()
    assert same_records([x for x in limited if x["metric"] != "saturation"], plain)
    assert [x["joint"] for x in limited if x["metric"] == "saturation"] == [1, 2]


def test_simulate_records_the_controllers_limit(base):
    r = smcarm.simulate(smcarm.thesis.arm(), smcarm.AFSTSMC.preset("appendix", torque_limit=[50, 20]),
                        t_final=3.0)
    assert r.torque_limit == (50.0, 20.0) and r.joint_types == ("revolute", "revolute")
    assert np.all(np.abs(r.tau) <= [50.0, 20.0])


def test_save_and_load_keep_status_types_and_limit(panda_lost, tmp_path):
    r = dataclasses.replace(panda_lost, torque_limit=(100.0,) * 7)
    npz, mpath = r.save(tmp_path / "lost")
    back = Result.load(npz)
    assert (back.status, back.message) == (r.status, r.message)
    assert back.joint_types == r.joint_types == ("revolute",) * 7
    assert back.joint_names == r.joint_names and back.torque_limit == r.torque_limit
    import json
    saved = json.loads(mpath.read_text())["metrics"]
    assert saved and any(x["metric"] == "saturation" for x in saved)


# -- the scenario field --------------------------------------------------------------------------

def test_scenario_bound_is_checked_and_judges_the_run():
    sc = load("thesis-corrected", ["simulation.preset=hardware-1k", "simulation.t_final=3"])
    assert sc.metrics.tracking_bound is None
    run = Run(sc, "smc", smcarm.simulate_scenario(sc, "smc"), sc.setting_name)
    assert run.result.ok
    tight = load("thesis-corrected", ["simulation.preset=hardware-1k", "simulation.t_final=3",
                                      "metrics.tracking_bound=[1e-6, 1]"])
    lost = Run(tight, "smc", run.result, sc.setting_name)  # the same result, judged again
    assert lost.result.status == "lost-tracking" and "> 1e-06 rad" in lost.result.message
    assert same_records(lost.records(), run.records())  # its metrics stay
    assert smcarm.simulate_scenario(tight, "smc").status == "lost-tracking"
    assert load("thesis-corrected", ["metrics.tracking_bound=inf"]).metrics.tracking_bound == math.inf
    for bad, needle in (("0", "> 0"), ("-1", "> 0"), ("[1, -2]", "tracking_bound[1]"),
                        ("[1, 2, 3]", "one number per joint"), ("true", "number")):
        with pytest.raises(ScenarioError, match="metrics.tracking_bound") as info:
            load("thesis-corrected", [f"metrics.tracking_bound={bad}"])
        assert needle in str(info.value)


# -- the URDF's limits: effort as the default torque limit, velocity checked ----------------

def _slow_ur3(tmp_path, speed: float) -> Path:
    """tests/data/arms/ur3_robot.urdf with every joint's velocity limit set to ``speed``."""
    import re
    text = (DATA / "ur3_robot.urdf").read_text()
    path = tmp_path / "slow_ur3.urdf"
    path.write_text(re.sub(r'velocity="[0-9.]+"', f'velocity="{speed}"', text))
    return path


def _ur3_scenario(tmp_path, urdf: Path) -> Path:
    path = tmp_path / "ur3.toml"
    path.write_text(f"""\
name = "ur3-limits"
[arm]
urdf = "{urdf}"
[initial]
q = [0.0, -1.571, 1.571, -1.571, -1.571, 0.0]
[reference]
kind = "sinusoid"
offset = [0.0, -1.571, 1.571, -1.571, -1.571, 0.0]
amplitude = 0.3
frequency = 1.0
[simulation]
preset = "hardware-1k"
t_final = 3.0
[controllers.ctc]
Kp = 900.0
Kd = 60.0
""")
    return path


def test_a_scenarios_controllers_take_the_urdfs_effort_limits(tmp_path):
    """Without a torque_limit of their own, a URDF arm's controllers saturate at its
    <limit effort> (what its actuators can give); one given is kept."""
    sc = load(_ur3_scenario(tmp_path, DATA / "ur3_robot.urdf"))
    effort = tuple(sc.plant.effort_limits)
    assert effort == (330.0, 330.0, 150.0, 54.0, 54.0, 54.0)
    assert sc.controllers["ctc"].torque_limit == effort
    assert sc.resolved()["controllers"]["ctc"]["torque_limit"] == list(effort)
    r = smcarm.simulate_scenario(sc, "ctc")
    assert r.torque_limit == effort and r.metric("saturation", 1) == 0.0
    own = load(_ur3_scenario(tmp_path, DATA / "ur3_robot.urdf"),
               ["controllers.ctc.torque_limit=20"])
    assert own.controllers["ctc"].torque_limit == 20.0
    assert load("physical").controllers["smc"].torque_limit is None   # no URDF: no limit


def test_a_run_faster_than_the_arms_velocity_limits_says_so(tmp_path):
    """The reference moves each joint at up to 0.3 rad/s: within the UR3's own limits
    (2.16-3.2 rad/s) the run is ok; with every limit at 0.2 rad/s it tracks but is
    "velocity-limit", naming when and which joint, with its metrics kept."""
    fast = load(_ur3_scenario(tmp_path, DATA / "ur3_robot.urdf"))
    r = smcarm.simulate_scenario(fast, "ctc")
    assert r.status == "ok" and r.velocity_limit == tuple(fast.plant.velocity_limits)
    slow = load(_ur3_scenario(tmp_path, _slow_ur3(tmp_path, 0.2)))
    r = smcarm.simulate_scenario(slow, "ctc")
    assert r.status == "velocity-limit" and r.completed and not r.ok
    dq = np.abs(r.dq)
    k = int(np.argmax((dq > 0.2).any(axis=1)))       # independently: the first sample over
    j = int(np.argmax(dq[k] > 0.2))
    assert f"at t = {r.t[k]:.4g} s: |dq| of joint {j + 1}" in r.message
    assert math.isfinite(r.metric("IAE", 1))
    # judged again: the same; lost tracking outranks it
    assert r.check_tracking(transient=2.0) is r
    assert r.check_tracking(1e-9, transient=0.5).status == "lost-tracking"
    run = Run(slow, "ctc", r, "hardware-1k")
    assert run.result.status == "velocity-limit" and run.records()


def test_save_and_load_keep_the_velocity_limit(tmp_path):
    sc = load(_ur3_scenario(tmp_path, _slow_ur3(tmp_path, 0.2)))
    r = smcarm.simulate_scenario(sc, "ctc")
    path, _ = r.save(tmp_path / "run")
    back = Result.load(path)
    assert back.velocity_limit == r.velocity_limit and back.status == "velocity-limit"
