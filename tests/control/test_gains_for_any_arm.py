"""Gains that fit the arm: acceleration units and ``gains = "auto"``.

A sliding-mode law's gains in torque units do not transfer between arms; in
acceleration units they are mapped per joint by the model inertia M̂_jj at the design
pose, so the README's n-joint example and the automatic gains track on arms nobody
here wrote (tests/data/arms, example-robot-data's UR10, UR3, Kinova j2s6s200 and
xArm7, meshes absent), while the same numbers in torque units are reported lost.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from cli_helpers import call

import smcarm
from smcarm.control.registry import THESIS_CONTROLLERS

ARMS = Path(__file__).resolve().parents[1] / "data" / "arms"
URDFS = ["ur10_robot.urdf", "ur3_robot.urdf", "kinova.urdf", "xarm7.urdf"]
POSE = [0.3, -1.0, 1.2, -0.8, 0.6, 0.4, 0.2]
BOUND = 2e-3  # rad: max |e| after 2 s, every joint


def _track(arm, controller, t_final=4.0):
    q = POSE[:arm.n_joints]
    r = smcarm.simulate(arm, controller, reference=smcarm.Sinusoid(amplitude=0.2, offset=q),
                        x0=q + [0.0] * arm.n_joints, t_final=t_final)
    late = r.t >= 2.0
    return r, (np.abs(r.e[late]).max(axis=0) if late.any() else None)


@pytest.fixture(scope="module", params=URDFS)
def arm(request):
    return smcarm.Arm.from_urdf(ARMS / request.param)


def test_the_readme_example_tracks_in_acceleration_units(arm):
    q = POSE[:arm.n_joints]
    ctrl = smcarm.AFSTSMC(c=10.0, k_sqrt=5.0, k_int=12.0, gamma=1e-2, theta0=0.0,
                          units="acceleration", pose=q)
    r, late = _track(arm, ctrl)
    assert r.status == "ok", r.message
    assert np.all(late <= BOUND), late


@pytest.mark.parametrize("name", THESIS_CONTROLLERS)
def test_suggested_gains_track(arm, name):
    ctrl = smcarm.suggest_gains(arm, name, bandwidth=10.0, pose=POSE[:arm.n_joints])
    assert ctrl.units == "acceleration"
    r, late = _track(arm, ctrl)
    assert r.status == "ok", r.message
    assert np.all(late <= BOUND), late


def test_the_same_numbers_in_torque_units_are_reported_lost(arm):
    """Shoulder-sized gains on a 1e-3 kg m2 wrist: the run must not say ok."""
    ctrl = smcarm.AFSTSMC(c=10.0, k_sqrt=5.0, k_int=12.0, gamma=1e-2, theta0=0.0)
    r, _ = _track(arm, ctrl)
    assert r.status != "ok"


def test_acceleration_gains_are_torque_gains_times_the_model_inertia():
    """in_torque_units multiplies K, k_sqrt, k_int, theta0 by M̂_jj(pose) and divides the
    adaptation gain Γ by it; the run equals the hand-scaled torque-unit controller's to
    the bit."""
    arm = smcarm.Arm.from_urdf(ARMS / "ur3_robot.urdf")
    q = POSE[:6]
    m = np.diag(arm.mass_matrix(q))
    accel = smcarm.AFSTSMC(c=10.0, k_sqrt=5.0, k_int=[12.0, 11, 10, 9, 8, 7], gamma=1e-2,
                           theta0=0.5, units="acceleration", pose=q)
    torque = accel.in_torque_units(arm)
    np.testing.assert_array_equal(torque.k_sqrt, 5.0 * m)
    np.testing.assert_array_equal(torque.k_int, np.array([12.0, 11, 10, 9, 8, 7]) * m)
    np.testing.assert_array_equal(torque.gamma, 1e-2 / m)
    np.testing.assert_array_equal(torque.theta0, 0.5 * m)
    assert torque.units == "torque" and torque.in_torque_units(arm) is torque
    by_hand = smcarm.AFSTSMC(c=10.0, k_sqrt=tuple(5.0 * m), k_int=tuple(np.array([12.0, 11, 10, 9, 8, 7]) * m),
                             gamma=tuple(1e-2 / m), theta0=tuple(0.5 * m))
    a, _ = _track(arm, accel, t_final=0.5)
    b, _ = _track(arm, by_hand, t_final=0.5)
    np.testing.assert_array_equal(a.tau, b.tau)
    # the controller's own model, not the plant, gives the inertia
    heavy = arm.scaled(mass=2.0)
    assert np.allclose(smcarm.SMC(units="acceleration", pose=q, model=heavy).inertia_scale(arm),
                       np.diag(heavy.mass_matrix(q)))


def _scenario(tmp_path, controllers: str) -> Path:
    (tmp_path / "arm.urdf").write_text((ARMS / "xarm7.urdf").read_text())
    q = POSE[:7]
    path = tmp_path / "xarm.toml"
    path.write_text(f'''name = "xarm"
[arm]
urdf = "arm.urdf"
[initial]
q = {q}
[reference]
kind = "sinusoid"
offset = {q}
amplitude = 0.2
[simulation]
preset = "hardware-1k"
t_final = 4.0
{controllers}''')
    return path


def test_gains_auto_scenario(tmp_path):
    path = _scenario(tmp_path, '[controllers.afstsmc]\ngains = "auto"\nbandwidth = 10.0\n'
                               '[controllers.smc]\ngains = "auto"\n')
    sc = smcarm.load_scenario(path)
    c = sc.controllers["afstsmc"]
    assert c.units == "acceleration" and c.c == 10.0 and c.pose == tuple(POSE[:7])
    rc, shown, err = call(["show", path])
    assert rc == 0, err
    assert 'units = "acceleration"' in shown and 'gains = "auto"' not in shown  # the numbers
    out = tmp_path / "out"
    rc, _, err = call(["compare", path, "--no-figures", "--out", out])
    assert rc == 0, err
    records = json.loads((out / "metrics.json").read_text())
    worst = max(r["value"] for r in records if r["metric"] == "max_error_after_transient")
    assert worst <= BOUND


@pytest.mark.parametrize("table, field, words", [
    ('gains = "auto"\nc = 5.0', "controllers.x.c", "gains = \"auto\" picks"),
    ('gains = "auto"\npreset = "table-5.4"', "controllers.x.preset", "remove preset"),
    ('gains = "manual"', "controllers.x.gains", "the only value of gains"),
    ('bandwidth = 5.0', "controllers.x.bandwidth", "bandwidth goes with gains"),
    ('gains = "auto"\nbandwidth = -1.0', "controllers.x.gains", "bandwidth must be"),
])
def test_bad_auto_gains_name_the_field(tmp_path, table, field, words):
    path = _scenario(tmp_path, f'[controllers.x]\ntype = "smc"\n{table}\n')
    rc, _, err = call(["run", path, "--out", tmp_path / "o"])
    assert rc == 2
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    assert field in err and words in err, err
    assert not (tmp_path / "o").exists()


def test_units_on_a_law_without_torque_gains_is_refused(tmp_path):
    path = _scenario(tmp_path, '[controllers.x]\ntype = "ctc"\nunits = "acceleration"\n')
    rc, _, err = call(["run", path, "--out", tmp_path / "o"])
    assert rc == 2 and "controllers.x" in err and "no torque-unit gains" in err, err
