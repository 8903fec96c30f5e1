"""Mimic joints as coupled joints, against Pinocchio's own mimic joints.

tests/data/mimic_gripper.urdf: a two-link arm, a wrist on the chain that mimics
the elbow (q = -0.5 q_elbow + 0.1), and two fingers, the second mimicking the first
(q = q_finger1 + 0.003). The chain to ``right_finger`` has the joints shoulder, elbow,
wrist and finger2 and follows three coordinates (shoulder, elbow, finger1): finger1
moves the other finger, off the chain (a branch); the chain to ``left_finger`` has
finger1 on it and finger2 on the branch. Both are the whole robot, the system that
Pinocchio builds with ``mimic=True``, and two truths are compared at 16 random states
each: Pinocchio's mimic model, and Pinocchio's model of five independent joints
reduced by hand (M_r = G^T M G, h_r = G^T h(G q + b, G dq)).

Pinocchio 4.1's ``crba`` on a mimic model gives a wrong M when its Data object was
used before at another configuration (the coupling entries keep stale terms): each
evaluation here takes a fresh Data.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from smcarm import Arm
from smcarm.model.urdf import chain_from_urdf

pin = pytest.importorskip("pinocchio")

URDF = Path(__file__).resolve().parents[1] / "data" / "mimic_gripper.urdf"
STATES = 16
TOL = 1e-9

#: the coupling by hand: q_full (shoulder, elbow, wrist, finger1, finger2) = G q + b
G = np.array([[1, 0, 0], [0, 1, 0], [0, -0.5, 0], [0, 0, 1], [0, 0, 1]], dtype=float)
B = np.array([0.0, 0.0, 0.1, 0.0, 0.003])


def states(seed=0):
    rng = np.random.default_rng(seed)
    for _ in range(STATES):
        yield (rng.uniform([-2.5, -1.5, 0.0], [2.5, 1.5, 0.037]), rng.normal(size=3),
               rng.normal(size=3), rng.normal(size=3))


def pinocchio_terms(model, q, dq):
    data = model.createData()  # fresh: see the module docstring
    M = pin.crba(model, data, q).copy()
    M = np.triu(M) + np.triu(M, 1).T
    h = pin.rnea(model, model.createData(), q, dq, np.zeros(model.nv)).copy()
    g = pin.computeGeneralizedGravity(model, model.createData(), q).copy()
    return M, h, g


@pytest.fixture(scope="module")
def models():
    mimic = pin.buildModelFromUrdf(str(URDF), mimic=True)
    full = pin.buildModelFromUrdf(str(URDF))
    assert mimic.nq == 3 and full.nq == 5
    return mimic, full


@pytest.mark.parametrize("tip", ["right_finger", "left_finger"])
def test_the_coupled_chain_agrees_with_pinocchio(models, tip):
    mimic, full = models
    arm = Arm.from_urdf(URDF, tip=tip)
    assert arm.n_joints == 3
    assert arm.joint_names == ("shoulder", "elbow", "finger1")
    order = [mimic.joints[mimic.getJointId(name)].idx_q for name in arm.joint_names]
    assert order == [0, 1, 2]
    worst = {}
    for q, dq, tau, a in states():
        M, h, g = pinocchio_terms(mimic, q, dq)
        Mf, hf, gf = pinocchio_terms(full, G @ q + B, G @ dq)
        data = mimic.createData()
        pin.framesForwardKinematics(mimic, data, q)
        T = data.oMf[mimic.getFrameId(tip)].homogeneous
        ddq = np.linalg.solve(M, tau - h)
        ours = dict(M=arm.mass_matrix(q), h=arm.bias_forces(q, dq), g=arm.gravity_vector(q),
                    fd=arm.forward_dynamics(q, dq, tau), fk=arm.forward_kinematics(q),
                    id=arm.inverse_dynamics(q, dq, a))
        for key, truth in dict(M=M, h=h, g=g, fd=ddq, fk=T, id=M @ a + h).items():
            worst[key] = max(worst.get(key, 0.0), float(np.abs(ours[key] - truth).max()))
        # the second truth: the independent model reduced by hand
        for key, truth in dict(M=G.T @ Mf @ G, h=G.T @ hf, g=G.T @ gf).items():
            worst[key + " (by hand)"] = max(worst.get(key + " (by hand)", 0.0),
                                            float(np.abs(ours[key] - truth).max()))
    assert max(worst.values()) < TOL, worst


def test_the_jacobian_is_the_chains_times_the_coupling(models):
    """J_r = J G: the tip's twist from pinocchio's frame Jacobian of the mimic model."""
    mimic, _ = models
    arm = Arm.from_urdf(URDF, tip="right_finger")
    frame = mimic.getFrameId("right_finger")
    for q, *_ in states(1):
        data = mimic.createData()
        J = pin.computeFrameJacobian(mimic, data, q, frame, pin.LOCAL_WORLD_ALIGNED)
        np.testing.assert_allclose(arm.geometric_jacobian(q), J, rtol=0, atol=TOL)


def test_coriolis_energy_and_slotine_li_are_consistent(models):
    """C_r dq = h - g, dM_r/dt - 2 C_r skew (central differences of M_r along dq),
    T = 1/2 dq^T M_r dq, dP/dq = G_r, and Slotine--Li = M_r a + C_r v + G_r; armature
    on a coordinate adds to M_r's diagonal alone."""
    arm = Arm.from_urdf(URDF, tip="right_finger", armature=(0.1, 0.2, 0.3))
    for q, dq, v, a in states(2):
        M, C, g = arm.mass_matrix(q), arm.coriolis_matrix(q, dq), arm.gravity_vector(q)
        np.testing.assert_allclose(C @ dq, arm.bias_forces(q, dq) - g, rtol=0, atol=TOL)
        eps = 1e-6
        dM = (arm.mass_matrix(q + eps * dq) - arm.mass_matrix(q - eps * dq)) / (2 * eps)
        S = dM - 2 * C
        np.testing.assert_allclose(S, -S.T, rtol=0, atol=1e-7)
        assert arm.kinetic_energy(q, dq) == pytest.approx(0.5 * dq @ M @ dq, abs=TOL)
        grad = [(arm.potential_energy(q + eps * e) - arm.potential_energy(q - eps * e))
                / (2 * eps) for e in np.eye(3)]
        np.testing.assert_allclose(grad, g, rtol=0, atol=1e-7)
        np.testing.assert_allclose(arm.slotine_li(q, dq, v, a), M @ a + C @ v + g,
                                   rtol=0, atol=TOL)
    bare = Arm.from_urdf(URDF, tip="right_finger")
    np.testing.assert_allclose(arm.mass_matrix(q) - bare.mass_matrix(q), np.diag([0.1, 0.2, 0.3]),
                               rtol=0, atol=1e-15)


def test_limits_are_the_coordinates_narrowed_by_their_followers():
    """The wrist's [-0.7, 1.2] through q = -0.5 q_elbow + 0.1 leaves the elbow
    [-1.9, 1.6] of its [-1.9, 1.9]; finger2's [0, 0.04] through q = q_1 + 0.003 leaves
    finger1 [0, 0.037]; the wrist's 1 rad/s leaves the elbow 2 rad/s; effort: the
    coordinate's own joint's."""
    arm = Arm.from_urdf(URDF, tip="right_finger")
    np.testing.assert_allclose(arm.position_limits, [[-2.8, 2.8], [-1.9, 1.6], [0.0, 0.037]],
                               rtol=1e-15)
    np.testing.assert_array_equal(arm.velocity_limits, [2.0, 2.0, 0.2])
    np.testing.assert_array_equal(arm.effort_limits, [80.0, 40.0, 20.0])
    # inverse kinematics honours them, as for any arm
    q = np.array([0.4, 1.2, 0.02])
    target = arm.forward_kinematics(q)[:3, 3]
    solution = arm.inverse_kinematics(target, q0=q + 0.05)
    np.testing.assert_allclose(arm.forward_kinematics(solution)[:3, 3], target, atol=1e-9)


def test_the_chain_keeps_every_joint_and_its_law():
    chain = chain_from_urdf(URDF, tip="right_finger")
    assert chain.joint_names == ("shoulder", "elbow", "wrist", "finger2")
    assert chain.n_coordinates == 3
    np.testing.assert_allclose(chain.positions(np.array([0.3, 0.4, 0.01])),
                               [0.3, 0.4, -0.5 * 0.4 + 0.1, 0.01 + 0.003], rtol=1e-15)
    (branch,) = chain.coupling.branches
    assert branch.chain.joint_names == ("shoulder", "elbow", "wrist", "finger1")
    assert branch.chain.masses[:3].tolist() == [0.0, 0.0, 0.0]
    assert branch.chain.masses[3] == pytest.approx(0.05)


def test_payload_and_mass_scaling_reach_every_path():
    arm = Arm.from_urdf(URDF, tip="right_finger")
    q, dq = np.array([0.3, -0.4, 0.02]), np.array([0.5, -0.2, 0.01])
    assert not np.allclose(arm.with_payload(0.5).mass_matrix(q), arm.mass_matrix(q))
    np.testing.assert_allclose(arm.scaled(mass=2.0).bias_forces(q, dq),
                               2.0 * arm.bias_forces(q, dq), rtol=1e-13)
    # the finger coordinate's factor scales both fingers: a factor on it alone scales
    # its column of M where only the fingers move
    scaled = arm.scaled(mass=(1.0, 1.0, 3.0))
    assert scaled.mass_matrix(q)[2, 2] == pytest.approx(3.0 * arm.mass_matrix(q)[2, 2])


def test_an_arm_without_mimic_joints_has_no_coupling():
    arm = Arm.shipped("panda")
    assert arm.chain.coupling is None and not arm.is_coupled
    assert arm.n_joints == arm.chain.n_joints == 7


@pytest.mark.parametrize("text, message", [
    ('<mimic joint="nowhere"/>', "joint 'wrist' mimics 'nowhere', which is no joint"),
    ('<mimic joint="hand_mount"/>', "joint 'wrist' mimics 'hand_mount', which is a fixed joint"),
])
def test_a_mimic_of_what_cannot_lead_is_refused(tmp_path, text, message):
    path = tmp_path / "bad.urdf"
    path.write_text(URDF.read_text().replace(
        '<mimic joint="elbow" multiplier="-0.5" offset="0.1"/>', text))
    with pytest.raises(ValueError) as info:
        chain_from_urdf(path, tip="right_finger")
    assert str(info.value).startswith(f"{path}: {message}")


def test_a_loop_of_mimic_joints_is_refused(tmp_path):
    path = tmp_path / "loop.urdf"
    text = URDF.read_text().replace('<limit lower="-1.9" upper="1.9" effort="40" velocity="2.5"/>',
                                    '<limit lower="-1.9" upper="1.9" effort="40" velocity="2.5"/>'
                                    '<mimic joint="wrist"/>')
    path.write_text(text)
    with pytest.raises(ValueError, match="mimic joints form a loop"):
        chain_from_urdf(path, tip="right_finger")


# -- the Panda's gripper ----------------------------------------------------------------------


def panda_with_mimic(tmp_path) -> Path:
    """The shipped Panda with the mimic element example-robot-data's file has (the
    shipped copy drops it: `smcarm.model.data`)."""
    from smcarm.model.robots import DATA

    text = (DATA / "panda.urdf").read_text()
    head, tail = text.split('<joint name="panda_finger_joint2"')
    tail = tail.replace("</joint>", '<mimic joint="panda_finger_joint1" /></joint>', 1)
    path = tmp_path / "panda.urdf"
    path.write_text(head + '<joint name="panda_finger_joint2"' + tail)
    return path


def erd_panda(_) -> Path:
    from smcarm.model import catalogue

    root = catalogue.robots_folder()
    if root is None:
        pytest.skip("example-robot-data is not installed (pip install 'smcarm[robots]')")
    return root / "panda_description" / "urdf" / "panda.urdf"


@pytest.mark.parametrize("source", [panda_with_mimic, erd_panda])
def test_the_panda_to_its_right_finger_agrees_with_pinocchio(tmp_path, source):
    """The chain to panda_rightfinger has finger_joint2, which mimics finger_joint1 on
    the other finger: 8 coordinates, the left finger on a branch."""
    urdf = source(tmp_path)
    arm = Arm.from_urdf(urdf, tip="panda_rightfinger")
    assert arm.n_joints == 8 and arm.joint_names[-1] == "panda_finger_joint1"
    assert arm.chain.joint_names[-1] == "panda_finger_joint2"
    mimic = pin.buildModelFromUrdf(str(urdf), mimic=True)
    assert mimic.nq == 8
    order = [mimic.joints[mimic.getJointId(name)].idx_q for name in arm.joint_names]
    rng = np.random.default_rng(3)
    lower, upper = arm.position_limits.T
    for _ in range(STATES):
        q, dq, tau = rng.uniform(lower, upper), rng.normal(size=8), rng.normal(size=8)
        qp, vp = np.zeros(mimic.nq), np.zeros(mimic.nv)
        qp[order], vp[order] = q, dq
        M, h, g = pinocchio_terms(mimic, qp, vp)
        M, h, g = M[np.ix_(order, order)], h[order], g[order]
        data = mimic.createData()
        pin.framesForwardKinematics(mimic, data, qp)
        T = data.oMf[mimic.getFrameId("panda_rightfinger")].homogeneous
        np.testing.assert_allclose(arm.mass_matrix(q), M, rtol=0, atol=TOL)
        np.testing.assert_allclose(arm.bias_forces(q, dq), h, rtol=0, atol=TOL)
        np.testing.assert_allclose(arm.gravity_vector(q), g, rtol=0, atol=TOL)
        np.testing.assert_allclose(arm.forward_dynamics(q, dq, tau), np.linalg.solve(M, tau - h),
                                   rtol=0, atol=TOL)
        np.testing.assert_allclose(arm.forward_kinematics(q), T, rtol=0, atol=TOL)


def test_the_scratch_holds_the_largest_path():
    """A coupled arm's kernels run in the caller's work (arm_dynamics.work_size): the
    reduced matrix, then a path's vectors and rbda's work for the longest path allowed."""
    from smcarm.model import arm_dynamics, coupled, rbda

    for n in range(1, 10):
        m = coupled.path_joints_max(n)
        assert coupled.scratch_size(n) == n * n + coupled.PATH_VECTORS * m + rbda.work_size(m)
        assert arm_dynamics.work_size(n) >= coupled.scratch_size(n)


def test_a_closed_loop_run_drives_the_coordinates(tmp_path):
    """`smcarm run` on tests/data/mimic_gripper.toml (computed torque): three
    joints, named after the coordinates, tracking the reference; the 3-D view's poses
    and the tool's follow the coupled chain."""
    import json

    from smcarm.cli import main

    out = tmp_path / "out"
    scenario = URDF.with_suffix(".toml")
    assert main(["run", str(scenario), "--controller", "ctc", "--out", str(out), "--quiet",
                 "--no-figures", "--animate"]) == 0
    run = np.load(out / "runs" / "ctc.npz")
    meta = json.loads(str(run["meta"]))
    assert meta["n_joints"] == 3 and meta["joint_names"] == ["shoulder", "elbow", "finger1"]
    assert "q4" not in run
    for j in (1, 2, 3):
        assert np.abs(run[f"q{j}"] - run[f"qd{j}"])[len(run["t"]) // 2:].max() < 1e-6
    assert (out / "animation.html").is_file()
    # the tool pose the metrics read is the coupled chain's
    from smcarm.task.metrics import tool_poses

    arm = Arm.from_urdf(URDF, tip="right_finger")
    Q = np.column_stack([run[f"q{j}"] for j in (1, 2, 3)])[::500]
    np.testing.assert_allclose(tool_poses(arm, Q), [arm.forward_kinematics(q) for q in Q],
                               rtol=0, atol=1e-15)


def test_mujoco_refuses_a_coupled_arm_in_one_line():
    pytest.importorskip("mujoco")
    from smcarm.backends.mujoco import arm_mjcf

    with pytest.raises(ValueError) as info:
        arm_mjcf(Arm.from_urdf(URDF, tip="right_finger"))
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith("arm: joints 'wrist', 'finger2', 'finger1' are coupled (URDF mimic")


def test_collision_geometry_moves_with_the_coupled_chain():
    """The shapes ride on the chain's frames at the expanded positions, and the
    clearance's refinement (a bound on the shapes' travel per chain joint) stays exact."""
    from smcarm.task.geometry import Sphere, arm_geometry, frame_poses
    from smcarm.task.obstacles import clearance

    arm = Arm.from_urdf(URDF, tip="right_finger")
    geometry = arm_geometry(arm)
    t = np.linspace(0.0, 2.0, 400)
    Q = np.column_stack([0.8 * np.sin(t), 1.2 * np.cos(t), 0.02 + 0.01 * np.sin(3 * t)])
    np.testing.assert_allclose(frame_poses(arm.chain, Q)[:, -1],
                               [arm.forward_kinematics(q) for q in Q], rtol=0, atol=1e-14)
    obstacles = [Sphere(radius=0.05, position=(0.3, 0.1, 0.6))]
    coarse = clearance(arm, obstacles, Q, geometry, stride=10, tolerance=0.0)
    every = clearance(arm, obstacles, Q, geometry, stride=1)
    assert coarse.distance.min() == every.distance.min()


def test_a_leader_above_the_base_is_refused():
    """From link2 the wrist would follow an elbow the chain does not hold."""
    with pytest.raises(ValueError) as info:
        chain_from_urdf(URDF, base="link2", tip="right_finger")
    assert str(info.value) == (
        f"{URDF}: joint 'wrist' on the chain from 'link2' to 'right_finger' moves with "
        f"'elbow', and joint 'elbow' with it is not below 'link2': choose a base above 'elbow'")


def test_a_path_longer_than_the_scratch_allows_is_refused(tmp_path):
    """Seven joints following one coordinate: more than path_joints_max(1) = 6."""
    links = "".join(f'<link name="l{i}"><inertial><mass value="1"/><inertia ixx="0.01" '
                    f'iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>'
                    for i in range(1, 8))
    joints = "".join(
        f'<joint name="j{i}" type="revolute"><parent link="{"base" if i == 1 else f"l{i - 1}"}"/>'
        f'<child link="l{i}"/><origin xyz="0.1 0 0"/><axis xyz="0 0 1"/>'
        + ("" if i == 1 else '<mimic joint="j1" multiplier="0.5"/>') + "</joint>"
        for i in range(1, 8))
    path = tmp_path / "linkage.urdf"
    path.write_text(f'<robot name="linkage"><link name="base"/>{links}{joints}</robot>')
    with pytest.raises(ValueError, match=r"a serial path of 7 joints following 1 coordinates: "
                                         r"at most 6 are supported"):
        chain_from_urdf(path)
    # six are fine
    path.write_text(path.read_text().replace('<mimic joint="j1" multiplier="0.5"/></joint></robot>',
                                             "</joint></robot>"))
    assert Arm.from_urdf(path).n_joints == 2
