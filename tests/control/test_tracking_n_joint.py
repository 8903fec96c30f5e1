"""Every controller tracks on the shipped UR5 and Panda presets (6 and 7 joints).

The sliding-mode family is held to a stated bound. The two baselines without
friction compensation are held to the quasi-static error physics predicts for them,
evaluated along the run: computed torque leaves e ≈ −M(q)⁻¹ F / ω² (its closed loop
is ë + Kd ė + Kp e = −M⁻¹ F), PD with gravity compensation e ≈ −(F + M q̈_d + C q̇)
/ Kp (nothing feeds the inertia forward). The margin of 10 % covers the lag of the
second-order error dynamics behind a slowly varying F (measured: up to 5.4 %).
"""

from __future__ import annotations

import numpy as np
import pytest

import smcarm

#: Largest error after the transient (t > 2 s) allowed for the four sliding-mode
#: controllers at the converged 10 kHz setting (measured: at most 8.6e-4 rad).
SLIDING_BOUND = 2e-3
OMEGA = 30.0  # the presets' natural frequency for computed torque and PD


def _runs(name):
    scenario = smcarm.load_scenario(name, ["simulation.t_final=4.0"])
    return scenario, {label: smcarm.simulate_scenario(scenario, label) for label in scenario.controllers}


@pytest.fixture(scope="module", params=["ur5", "panda"])
def preset_runs(request):
    return _runs(request.param)


def test_every_controller_runs_and_has_one_column_per_joint(preset_runs):
    scenario, runs = preset_runs
    n = scenario.n_joints
    assert n == {"ur5": 6, "panda": 7}[scenario.name]
    for label, r in runs.items():
        assert r.ok, (label, r.message)
        assert r.q.shape[1] == n and r.tau.shape[1] == n
        assert {rec["joint"] for rec in r.metrics()} == set(range(1, n + 1))


@pytest.mark.parametrize("label", ["smc", "stsmc", "afsmc", "afstsmc"])
def test_sliding_mode_controllers_track_within_the_bound(preset_runs, label):
    scenario, runs = preset_runs
    r = runs[label]
    err = np.abs(r.e[r.t > 2.0]).max(axis=0)
    assert np.all(err < SLIDING_BOUND), (scenario.name, label, err)


def _quasi_static_error(scenario, r, label, every=20):
    """max over t > 2 s of the predicted |e_j(t)|, per joint."""
    arm = scenario.plant
    n = arm.n_joints
    ref = scenario.reference.evaluate(r.t, arm)
    out = np.zeros(n)
    for k in np.nonzero(r.t > 2.0)[0][::every]:
        q, dq, f = r.q[k], r.dq[k], r.friction[k]
        if label == "ctc":
            eps = np.linalg.solve(arm.mass_matrix(q), f) / OMEGA ** 2
        else:
            kp = np.broadcast_to(scenario.controllers[label].Kp, (n,))
            eps = (f + arm.mass_matrix(q) @ ref[k, 2 * n:] + arm.coriolis_matrix(q, dq) @ dq) / kp
        out = np.maximum(out, np.abs(eps))
    return out


@pytest.mark.parametrize("label", ["ctc", "pd"])
def test_baselines_leave_the_friction_error_physics_predicts(preset_runs, label):
    scenario, runs = preset_runs
    r = runs[label]
    predicted = _quasi_static_error(scenario, r, label)
    err = np.abs(r.e[r.t > 2.0]).max(axis=0)
    assert np.all(err <= 1.1 * predicted), (scenario.name, label, err / predicted)
    assert np.all(err >= 0.5 * predicted), (scenario.name, label, err / predicted)
    # friction is what the sliding-mode controllers handle: they do much better
    assert err.max() > 5 * np.abs(runs["afstsmc"].e[r.t > 2.0]).max()


def test_a_model_of_another_joint_count_is_a_clear_error():
    panda, ur5 = smcarm.Arm.shipped("panda"), smcarm.Arm.shipped("ur5")
    with pytest.raises(ValueError, match="model has 6 joints, the plant 7"):
        smcarm.simulate(panda, smcarm.SMC(model=ur5), t_final=0.01)
