"""Gravity as a vector and a mounted base (wall, ceiling), checked against Pinocchio.

Independent truth: Pinocchio on the same URDF wrapped under a world link by a fixed
joint at the mount's rpy (gravity along the world's −z, its default), and Pinocchio with
``model.gravity`` set to the vector."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import smcarm

pin = pytest.importorskip("pinocchio")

UR10 = Path(__file__).resolve().parents[1] / "data" / "arms" / "ur10_robot.urdf"
MOUNTS = [(np.pi / 2, 0.0, 0.0), (np.pi, 0.0, 0.0), (0.3, -1.1, 2.0)]


def _wrapped(tmp_path, rpy) -> Path:
    src = UR10.read_text()
    links = re.findall(r'<link name="([^"]+)"', src)
    children = set(re.findall(r'<child link="([^"]+)"', src))
    root = next(name for name in links if name not in children)
    mount = (f'<link name="mount_world"/>\n<joint name="mount" type="fixed">'
             f'<parent link="mount_world"/><child link="{root}"/>'
             f'<origin rpy="{rpy[0]!r} {rpy[1]!r} {rpy[2]!r}" xyz="0.3 -0.2 2.5"/></joint>\n')
    path = tmp_path / "mounted.urdf"
    path.write_text(src.replace(f'<link name="{root}"', mount + f'<link name="{root}"', 1))
    return path


@pytest.mark.parametrize("rpy", MOUNTS)
def test_a_mounted_arm_is_pinocchio_on_the_mounted_urdf(tmp_path, rpy):
    model = pin.buildModelFromUrdf(str(_wrapped(tmp_path, rpy)))
    data = model.createData()
    arm = smcarm.Arm(urdf=str(UR10), mount=rpy)
    upright = smcarm.Arm.from_urdf(UR10)
    rng = np.random.default_rng(1)
    for _ in range(10):
        q, dq, ddq = rng.uniform(-3, 3, (3, 6))
        np.testing.assert_allclose(arm.gravity_vector(q),
                                   pin.computeGeneralizedGravity(model, data, q), atol=1e-9)
        np.testing.assert_allclose(arm.inverse_dynamics(q, dq, ddq),
                                   pin.rnea(model, data, q, dq, ddq), atol=1e-9)
        np.testing.assert_allclose(arm.mass_matrix(q), upright.mass_matrix(q), atol=1e-12)
    q = rng.uniform(-3, 3, 6)
    if rpy != (0.0, 0.0, 0.0):  # the mount matters: upright is wrong for it
        assert np.abs(upright.gravity_vector(q) - arm.gravity_vector(q)).max() > 1.0


def test_gravity_as_a_vector_is_pinocchios_model_gravity():
    g = np.array([1.5, -2.0, -9.0])
    model = pin.buildModelFromUrdf(str(UR10))
    model.gravity.linear = g
    data = model.createData()
    arm = smcarm.Arm(urdf=str(UR10), gravity=tuple(g))
    for q in np.random.default_rng(2).uniform(-3, 3, (10, 6)):
        np.testing.assert_allclose(arm.gravity_vector(q),
                                   pin.computeGeneralizedGravity(model, data, q), atol=1e-9)
    # a shipped arm takes both too; the vector is in the world, the mount turns it
    panda = smcarm.Arm(robot="panda", gravity=(0.0, 0.0, -9.81), mount=(np.pi, 0.0, 0.0))
    np.testing.assert_allclose(panda.gravity_in_base(), [0.0, 0.0, 9.81], atol=1e-12)


def test_a_scenario_mounts_its_arm_and_shows_it(tmp_path):
    path = tmp_path / "wall.toml"
    (tmp_path / "ur10.urdf").write_text(UR10.read_text())
    path.write_text('name = "wall"\n[arm]\nurdf = "ur10.urdf"\nmount = [1.5707963267948966, 0, 0]\n'
                    'gravity = 9.81\n[reference]\namplitude = 0.1\n[controllers.ctc]\n')
    sc = smcarm.load_scenario(path)
    assert sc.plant.mount == (np.pi / 2, 0.0, 0.0)
    from smcarm.scenario.schema import to_toml
    assert "mount = [1.5707963267948966, 0.0, 0.0]" in to_toml(sc)


@pytest.mark.parametrize("arm, words", [
    ('urdf = "ur10.urdf"\ngravity = [1.0, 2.0]', "arm.gravity must be a number or a list of 3"),
    ('urdf = "ur10.urdf"\nmount = [0.0, 1.0]', "mount"),
    ('masses = [1.0, 1.0]\nlengths = [1.0, 1.0]\nmount = [0.0, 0.0, 1.0]', "planar arm"),
])
def test_bad_gravity_or_mount_is_one_line(tmp_path, arm, words):
    import contextlib
    import io

    from smcarm import cli

    (tmp_path / "ur10.urdf").write_text(UR10.read_text())
    path = tmp_path / "bad.toml"
    path.write_text(f'name = "bad"\n[arm]\n{arm}\n[controllers.ctc]\n')
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        rc = cli.main(["show", str(path)])
    assert rc == 2
    lines = err.getvalue().strip().splitlines()
    assert len(lines) == 1 and words in lines[0] and "arm" in lines[0], err.getvalue()
