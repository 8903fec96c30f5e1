"""animation.html, the 3-D view of runs (`smcarm.report.view3d`): the poses it shows are
the arm's forward kinematics, it is decimated to at most 30 frames per second of run,
it places a URDF's visual geometry where the links hang (falling back to collision
geometry where a mesh is missing), it is self-contained -- and, in headless Chromium
(skipped, saying why, where there is none), it loads offline with no script error and
the arm moves."""

from __future__ import annotations

import html
import re
import subprocess
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

import smcarm
from smcarm import Arm
from smcarm.report import view3d


def fake_run(arm, duration=2.0, rate=200.0, controller="ctc"):
    """A Result-like run: a sinusoid about 0.3 rad of every joint, q_d a little ahead."""
    t = np.arange(0.0, duration + 1e-9, 1.0 / rate)
    n = arm.n_joints
    phase = np.arange(n)[None, :]
    qd = 0.3 + 0.4 * np.sin(2.0 * t[:, None] + phase)
    q = 0.3 + 0.4 * np.sin(2.0 * t[:, None] + phase - 0.1)
    return SimpleNamespace(t=t, q=q, qd=qd, controller=controller, status="ok", completed=True)


ARMS = {"panda": lambda: Arm(robot="panda"), "ur5": lambda: Arm(robot="ur5"),
        "planar3": lambda: Arm(robot="planar3"), "two-link": smcarm.thesis.arm,
        "mounted": lambda: Arm(robot="ur5", mount=(np.pi, 0.0, 0.0))}


@pytest.mark.parametrize("name", ARMS)
def test_the_tip_frame_is_the_arms_forward_kinematics(name):
    arm = ARMS[name]()
    chain = view3d.view_chain(arm)
    q = np.random.default_rng(1).uniform(-2, 2, (5, arm.n_joints))
    poses = view3d.frame_poses(chain, q)
    assert poses.shape == (5, arm.n_joints + 2, 4, 4)
    for k in range(5):
        np.testing.assert_allclose(poses[k, -1], arm.forward_kinematics(q[k]), atol=1e-12)
        np.testing.assert_allclose(poses[k, 0], np.eye(4))


def test_a_prismatic_joint_slides_its_frame_along_z():
    from smcarm.model.chain import Chain
    chain = Chain(joint_names=("slide", "turn"), joint_types=("prismatic", "revolute"),
                  rotations=np.tile(np.eye(3), (2, 1, 1)), translations=[[0, 0, 0.1], [0.2, 0, 0]],
                  masses=[1.0, 1.0], coms=np.zeros((2, 3)), inertias=np.tile(np.eye(3), (2, 1, 1)),
                  tip_translation=[0.3, 0, 0])
    p = view3d.frame_poses(chain, [[0.5, np.pi / 2]])[0]
    np.testing.assert_allclose(p[1, :3, 3], [0, 0, 0.6])
    np.testing.assert_allclose(p[3, :3, 3], [0.2, 0.3, 0.6], atol=1e-12)


def test_the_world_stands_a_planar_arm_up_and_turns_a_mounted_one():
    W = view3d.world_rotation(smcarm.thesis.arm())
    np.testing.assert_allclose(W @ [0, 1, 0], [0, 0, 1])  # the planar arm's up (-g) is +z
    np.testing.assert_allclose(view3d.world_rotation(Arm(robot="panda")), np.eye(3))
    np.testing.assert_allclose(view3d.world_rotation(Arm(robot="ur5", mount=(np.pi, 0, 0))) @ [0, 0, 1],
                               [0, 0, -1], atol=1e-12)


def test_quaternions_give_back_the_rotations():
    from scipy.spatial.transform import Rotation
    R = Rotation.random(50, random_state=3).as_matrix()
    R[0], R[1] = np.eye(3), np.diag([1.0, -1.0, -1.0])  # the branches of the conversion
    R[2] = np.diag([-1.0, 1.0, -1.0])
    R[3] = np.diag([-1.0, -1.0, 1.0])
    back = Rotation.from_quat(view3d._quaternions(R)).as_matrix()
    np.testing.assert_allclose(back, R, atol=1e-12)


def floats(s):
    import base64
    return np.frombuffer(base64.b64decode(s), dtype=np.float32)


def test_a_run_is_decimated_to_30_frames_per_second_and_its_paths_are_fk():
    arm = Arm(robot="panda")
    run = fake_run(arm, duration=10.0, rate=1000.0)
    data = view3d.page_data([("ctc", run)], arm, "t")
    r = data["runs"][0]
    assert len(r["t"]) == 301 and r["t"][0] == 0.0 and r["t"][-1] == pytest.approx(10.0)
    assert np.all(np.diff(r["t"]) > 0)
    pos = floats(r["pos"]).reshape(301, arm.n_joints + 2, 3)
    quat = floats(r["quat"]).reshape(301, arm.n_joints + 2, 4)
    k = 150
    i = int(np.searchsorted(run.t, r["t"][k]))
    T = arm.forward_kinematics(run.q[i])
    np.testing.assert_allclose(pos[k, -1], T[:3, 3], atol=1e-6)
    np.testing.assert_allclose(r["tool_base"][k], T[:3, 3], atol=1e-6)
    np.testing.assert_allclose(np.linalg.norm(quat, axis=-1), 1.0, atol=1e-6)
    tool_d = floats(r["tool_d"]).reshape(-1, 3)
    assert len(tool_d) <= view3d.MAX_PATH + 301
    np.testing.assert_allclose(tool_d[0], arm.forward_kinematics(run.qd[0])[:3, 3], atol=1e-6)
    assert r["counts"][-1] == len(tool_d) and r["counts"] == sorted(r["counts"])
    assert data["shapes"] == [] and "capsules" in data["note"]


def test_a_long_run_keeps_at_most_max_frames():
    arm = smcarm.thesis.arm()
    run = fake_run(arm, duration=400.0, rate=50.0)
    r = view3d.page_data([("smc", run)], arm, "t")["runs"][0]
    assert len(r["t"]) <= view3d.MAX_FRAMES


URDF = """<?xml version="1.0"?>
<robot name="demo">
  <material name="red"><color rgba="1 0 0 1"/></material>
  <link name="base"><visual><geometry><box size="0.2 0.2 0.1"/></geometry></visual>
    <inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="upper">
    <visual><origin xyz="0 0 0.15"/><geometry><mesh filename="meshes/upper.stl" scale="1 1 2"/></geometry>
      <material name="red"/></visual>
    <inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="fore">
    <visual><geometry><mesh filename="package://demo/meshes/fore.dae"/></geometry></visual>
    <collision><origin xyz="0.1 0 0" rpy="0 1.5707963 0"/><geometry><cylinder radius="0.03" length="0.2"/></geometry></collision>
    <inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="hand"><visual><origin xyz="0.05 0 0"/><geometry><sphere radius="0.04"/></geometry></visual></link>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="upper"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="2"/></joint>
  <joint name="elbow" type="revolute"><parent link="upper"/><child link="fore"/>
    <origin xyz="0 0 0.3" rpy="0.3 0 0"/><axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="10" velocity="2"/></joint>
  <joint name="wrist_mount" type="fixed"><parent link="fore"/><child link="hand"/><origin xyz="0.2 0 0"/></joint>
</robot>
"""


@pytest.fixture
def demo_urdf(tmp_path):
    import trimesh
    (tmp_path / "meshes").mkdir()
    trimesh.creation.box(extents=(0.05, 0.05, 0.15)).export(tmp_path / "meshes" / "upper.stl")
    path = tmp_path / "demo.urdf"
    path.write_text(URDF)
    return path


def test_a_urdfs_geometry_hangs_where_its_links_do(demo_urdf):
    """A box on the base, the STL (scaled, coloured) on the upper arm, the missing DAE
    replaced by the forearm's collision cylinder, the hand's sphere behind a fixed
    joint: each shape's pose through the chain's frames is yourdfpy's link pose."""
    import yourdfpy
    arm = Arm(urdf=str(demo_urdf))
    chain = view3d.view_chain(arm)
    shapes, note = view3d.urdf_shapes(arm, chain)
    kinds = sorted((s["body"], s["kind"]) for s in shapes)
    assert kinds == [(0, "box"), (1, "mesh"), (2, "cylinder"), (2, "sphere")]
    assert "fore.dae" in note and "visual" in note and "collision" in note
    mesh = next(s for s in shapes if s["kind"] == "mesh")
    assert mesh["colour"] == "#ff0000"
    v = floats(mesh["vertices"]).reshape(-1, 3)
    np.testing.assert_allclose(v.max(axis=0), [0.025, 0.025, 0.15], atol=1e-6)  # z scaled by 2

    q = np.array([0.7, -0.4])
    robot = yourdfpy.URDF.load(str(demo_urdf), load_meshes=False, build_scene_graph=True,
                               load_collision_meshes=False)
    robot.update_cfg(q)
    poses = view3d.frame_poses(chain, q[None])[0]
    link_of = {(0, "box"): "base", (1, "mesh"): "upper", (2, "cylinder"): "fore",
               (2, "sphere"): "hand"}
    origin = {"box": np.eye(4), "mesh": np.eye(4), "sphere": np.eye(4), "cylinder": np.eye(4)}
    origin["mesh"][2, 3] = 0.15
    origin["sphere"][0, 3] = 0.05
    from smcarm.model.arm import rpy_matrix
    origin["cylinder"][:3, :3] = rpy_matrix((0, 1.5707963, 0))
    origin["cylinder"][0, 3] = 0.1
    for s in shapes:
        got = poses[s["body"]] @ np.reshape(s["pose"], (4, 4))
        want = robot.get_transform(link_of[(s["body"], s["kind"])], "base") @ origin[s["kind"]]
        np.testing.assert_allclose(got, want, atol=1e-9)


def test_a_urdf_without_readable_geometry_gets_capsules(tmp_path):
    text = re.sub(r"<visual>.*?</visual>|<collision>.*?</collision>", "", URDF, flags=re.S)
    (tmp_path / "bare.urdf").write_text(text)
    arm = Arm(urdf=str(tmp_path / "bare.urdf"))
    shapes, note = view3d.urdf_shapes(arm, view3d.view_chain(arm))
    assert shapes == [] and "capsules" in note and "no visual or collision geometry" in note


def test_the_page_is_self_contained_and_written_atomically(tmp_path):
    arm = Arm(robot="panda")
    path = view3d.write(tmp_path / "animation.html", [("ctc", fake_run(arm)), ("smc", fake_run(arm))],
                        arm, "smcarm compare: demo </script>")
    text = path.read_text()
    assert [p.name for p in tmp_path.iterdir()] == ["animation.html"]  # no temporary left
    assert not re.search(r"<(script|link|img)[^>]+(src|href)=", text)  # nothing fetched
    assert text.count("</script>") == 4  # the title's '</script>' was escaped
    assert "<option value='1'>smc (ok)</option>" in text
    assert len(text) < 1_500_000


# -- in a browser ------------------------------------------------------------------------

from browser_helpers import find_chromium  # noqa: E402

CHROMIUM = find_chromium()

browser = pytest.mark.skipif(
    CHROMIUM is None, reason="no Chromium found (Debian: apt-get install chromium; .ci/run "
    "installs it): animation.html is not checked in a browser")

FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
         "--no-first-run", "--disable-component-update", "--disable-sync",
         "--enable-unsafe-swiftshader", "--enable-logging=stderr", "--v=0"]


def open_page(url: str, tmp_path: Path, *extra, budget=3000) -> tuple[dict, str]:
    """The <body>'s data attributes after ``budget`` ms of virtual time, and Chromium's
    console lines."""
    profile = tmp_path / f"profile-{len(list(tmp_path.iterdir()))}"
    cmd = [CHROMIUM, *FLAGS, f"--user-data-dir={profile}", "--window-size=1000,700",
           f"--virtual-time-budget={budget}", *extra, "--dump-dom", url]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=180)
    m = re.search(r"<body([^>]*)>", p.stdout)
    assert m, f"Chromium did not render the page (rc {p.returncode}): {p.stderr[-2000:]}"
    attrs = {k: html.unescape(v) for k, v in re.findall(r'data-([a-z]+)="([^"]*)"', m.group(1))}
    console = [line for line in p.stderr.splitlines() if "CONSOLE" in line]
    return attrs, "\n".join(console)


@browser
def test_the_page_plays_in_chromium_offline_with_no_errors(tmp_path):
    arm = Arm(robot="panda")
    runs = [("ctc", fake_run(arm, duration=4.0)), ("smc", fake_run(arm, duration=3.0, controller="smc"))]
    path = view3d.write(tmp_path / "site" / "animation.html", runs, arm, "demo")
    data = view3d.page_data(runs, arm, "demo")
    # playing from t = 0: after some (virtual) time the arm has moved; a loaded machine
    # may spend the first budget on starting WebGL, so a longer one follows
    for budget in (3000, 10000, 30000):
        attrs, console = open_page(path.as_uri(), tmp_path, budget=budget)
        assert attrs["errors"] == "", attrs["errors"]
        assert not re.search(r"Uncaught|Error|Failed to load", console), console
        assert attrs["state"] in ("ready", "no-webgl"), attrs
        assert attrs["state"] == "ready", "Chromium gave the page no WebGL (SwiftShader)"
        if int(attrs["frame"]) > 0:
            break
    assert int(attrs["frame"]) > 0 and float(attrs["time"]) > 0, attrs
    start = np.array(data["runs"][0]["tool_base"][0])
    assert np.linalg.norm(np.array(attrs["tool"].split(","), float) - start) > 1e-3, attrs
    # opened paused at t = 2.5 on the second run: that frame's tool position, FK's
    attrs, console = open_page(path.as_uri() + "#t=2.5&run=smc", tmp_path, budget=1000)
    assert attrs["errors"] == "" and attrs["run"] == "smc"
    r = data["runs"][1]
    k = int(attrs["frame"])
    assert r["t"][k] == pytest.approx(2.5, abs=1 / 30)
    np.testing.assert_allclose(np.array(attrs["tool"].split(","), float), r["tool_base"][k], atol=1e-5)
    i = int(np.argmin(np.abs(runs[1][1].t - r["t"][k])))
    np.testing.assert_allclose(r["tool_base"][k], arm.forward_kinematics(runs[1][1].q[i])[:3, 3],
                               atol=1e-5)


@browser
def test_a_urdf_arms_meshes_render_in_chromium(demo_urdf, tmp_path):
    arm = Arm(urdf=str(demo_urdf))
    path = view3d.write(tmp_path / "out" / "animation.html", [("pd", fake_run(arm, 1.0))], arm,
                        "demo")
    attrs, console = open_page(path.as_uri() + "#t=0.5", tmp_path, budget=1000)
    assert attrs["errors"] == "" and attrs["state"] == "ready", (attrs, console)
    assert float(attrs["time"]) == pytest.approx(0.5, abs=0.04)
