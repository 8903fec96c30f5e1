"""Obstacles, the arm's collision geometry and its clearance (smcarm.task.obstacles,
smcarm.task.geometry): link and shape poses against Pinocchio, clearance against
closed-form distances and against coal pair by pair, collisions found on the coarse
grid, the grid's bound, via points around a box, and the input checks."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from smcarm import Arm
from smcarm.model.robots import DATA
from smcarm.task import distance
from smcarm.task.geometry import arm_geometry, frame_poses
from smcarm.task.obstacles import (Box, Capsule, Cylinder, Sphere, _pack, check_path, clear_via_points,
                                   clearance, linear_joint_path, obstacle_from_table)

RADIUS = 0.05  # the default capsule radius, restated: a change must show here


@pytest.fixture(scope="module")
def ur5():
    arm = Arm(robot="ur5")
    return arm, arm_geometry(arm)


@pytest.fixture(scope="module")
def planar():
    """Two links of 1 and 0.8 m in the x-y plane, capsules of 0.05 m."""
    arm = Arm(masses=(1.0, 1.0), lengths=(1.0, 0.8))
    return arm, arm_geometry(arm)


def pinocchio_q(pin, model, arm, q):
    """Pinocchio's configuration of the full URDF model: our joints, others at 0."""
    full = pin.neutral(model)
    for k, name in enumerate(arm.joint_names):
        full[model.joints[model.getJointId(name)].idx_q] = q[k]
    return full


# -- poses -----------------------------------------------------------------------------


@pytest.mark.parametrize("robot", ["ur5", "panda"])
def test_every_link_pose_matches_pinocchio(robot):
    pin = pytest.importorskip("pinocchio")
    arm = Arm(robot=robot)
    geometry = arm_geometry(arm)
    model = pin.buildModelFromUrdf(str(DATA / f"{robot}.urdf"))
    data = model.createData()
    rng = np.random.default_rng(7)
    qs = rng.uniform(-math.pi, math.pi, (25, arm.n_joints))
    poses = geometry.link_poses(qs)
    assert len(poses) >= arm.n_joints + 1
    for i, q in enumerate(qs):
        pin.forwardKinematics(model, data, pinocchio_q(pin, model, arm, q))
        pin.updateFramePlacements(model, data)
        for name, T in poses.items():
            reference = data.oMf[model.getFrameId(name, pin.BODY)].homogeneous
            np.testing.assert_allclose(T[i], reference, rtol=0, atol=1e-12, err_msg=name)
        np.testing.assert_allclose(frame_poses(arm.chain, q)[-1], arm.forward_kinematics(q),
                                   rtol=0, atol=1e-12)


TOY = """<?xml version="1.0"?>
<robot name="toy">
  <link name="base"/>
  <link name="a">
    <inertial><mass value="1"/><inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0 0 0.2" rpy="0.1 0.2 0.3"/><geometry><box size="0.1 0.12 0.4"/></geometry></collision>
    <collision><origin xyz="0.05 0 0.4"/><geometry><sphere radius="0.07"/></geometry></collision>
  </link>
  <link name="b">
    <inertial><mass value="1"/><inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0.15 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.04" length="0.3"/></geometry></collision>
  </link>
  <link name="c">
    <inertial><mass value="0.5"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    LINK_C
  </link>
  <link name="tool"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="a"/>
    <origin xyz="0 0 0.1" rpy="0 0 0.4"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="a"/><child link="b"/>
    <origin xyz="0 0 0.45" rpy="0.3 0 0"/><axis xyz="1 0 1"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="j3" type="prismatic"><parent link="b"/><child link="c"/>
    <origin xyz="0.3 0 0"/><axis xyz="0 0 -1"/><limit lower="-0.2" upper="0.2" effort="1" velocity="1"/></joint>
  <joint name="jt" type="fixed"><parent link="c"/><child link="tool"/><origin xyz="0 0.1 0.05"/></joint>
</robot>
"""


def toy(tmp_path, link_c: str) -> Arm:
    path = tmp_path / "toy.urdf"
    path.write_text(TOY.replace("LINK_C", link_c))
    return Arm.from_urdf(path)


def test_urdf_primitives_sit_where_pinocchio_puts_them(tmp_path):
    """Joint axes off z (y, x+z, -z prismatic) exercise the link-to-joint-frame turn."""
    pin = pytest.importorskip("pinocchio")
    arm = toy(tmp_path, "")
    geometry = arm_geometry(arm)
    path = str(tmp_path / "toy.urdf")
    model = pin.buildModelFromUrdf(path)
    data = model.createData()
    geom = pin.buildGeomFromUrdf(model, path, pin.GeometryType.COLLISION)
    gdata = pin.GeometryData(geom)
    primitives = [s for s in geometry.shapes if not s.fallback]
    assert [(s.link, s.shape.kind) for s in primitives] == [("a", "box"), ("a", "sphere"),
                                                           ("b", "cylinder")]
    qs = np.random.default_rng(3).uniform(-1.0, 1.0, (10, 3))
    R, p = geometry.shape_poses(qs)
    for i, q in enumerate(qs):
        pin.forwardKinematics(model, data, q)
        pin.updateGeometryPlacements(model, data, geom, gdata)
        for k in range(len(primitives)):
            np.testing.assert_allclose(R[i, k], gdata.oMg[k].rotation, rtol=0, atol=1e-12)
            np.testing.assert_allclose(p[i, k], gdata.oMg[k].translation, rtol=0, atol=1e-12)
    # link c has no collision: a capsule from its joint's origin to the tip (0, 0.1, 0.05)
    (fallback,) = [s for s in geometry.shapes if s.fallback]
    assert (fallback.link, fallback.body, fallback.shape.kind) == ("c", 2, "capsule")
    assert fallback.shape.length == pytest.approx(math.hypot(0.1, 0.05), abs=1e-15)
    assert fallback.shape.radius == RADIUS


def test_a_mesh_collision_gets_a_capsule_of_the_given_radius(tmp_path):
    mesh = '<collision><geometry><mesh filename="package://toy/c.stl"/></geometry></collision>'
    geometry = arm_geometry(toy(tmp_path, mesh), radius=0.02)
    (shape,) = [s for s in geometry.shapes if s.link == "c"]
    assert shape.fallback and shape.shape.kind == "capsule" and shape.shape.radius == 0.02
    assert [s.fallback for s in geometry.shapes] == [False, False, False, True]


def test_shipped_arms_get_capsules_along_their_links():
    ur5 = arm_geometry(Arm(robot="ur5"))
    assert [s.shape.kind for s in ur5.shapes] == ["capsule"] * 6
    # the forearm: elbow to wrist 1, 0.39225 m in the URDF
    assert ur5.shapes[2].link == "forearm_link"
    assert ur5.shapes[2].shape.length == pytest.approx(0.39225, abs=1e-15)
    panda = arm_geometry(Arm(robot="panda"), radius=0.06)
    kinds = [(s.link, s.shape.kind) for s in panda.shapes]
    # joints 2 and 6 sit at the origins of frames 1 and 5: spheres there; the hand is one
    # capsule from the flange to the tool centre point (the fingers lie on it)
    assert kinds[0] == ("panda_link1", "sphere") and kinds[4] == ("panda_link5", "sphere")
    assert kinds[-1] == ("panda_hand", "capsule")
    assert panda.shapes[-1].shape.length == pytest.approx(0.1034, abs=1e-15)
    assert {s.shape.radius for s in panda.shapes} == {0.06}


# -- clearance against closed forms ----------------------------------------------------


def segment_distance(point, end):
    """Distance from ``point`` to the segment from the origin to ``end``."""
    s = np.clip(point @ end / (end @ end), 0.0, 1.0)
    return np.linalg.norm(point - s * end)


def test_sphere_clearance_is_centre_distance_minus_radii(planar):
    arm, geometry = planar
    ball = Sphere(radius=0.1, position=(0.3, 0.6, 0.05), name="ball")
    theta = np.linspace(-0.5, 2.0, 1201)
    q = np.column_stack([theta, np.zeros_like(theta)])  # a straight arm swinging
    c = clearance(arm, [ball], q, geometry, stride=1)
    ends = 1.0 * np.column_stack([np.cos(theta), np.sin(theta), np.zeros_like(theta)])
    centre = np.array(ball.position)
    expected = np.array([segment_distance(centre, e) for e in ends]) - 0.1 - RADIUS
    np.testing.assert_allclose(c.distance, expected, rtol=0, atol=1e-9)
    assert set(c.link.tolist()) == {0} and c.closest == ("link1", "ball")
    assert c.index == int(np.argmin(expected))


def test_box_face_parallel_to_a_link(planar):
    arm, geometry = planar
    # the forearm (x from 1.0 to 1.8 at q = 0) runs 0.3 m above the box's top face
    box = Box(size=(0.4, 0.2, 0.3), position=(1.4, -0.4, 0.0), name="block")
    q = np.array([[0.0, 0.0], [0.0, 0.0]])
    c = clearance(arm, [box], q, geometry, stride=1)
    np.testing.assert_allclose(c.distance, 0.3 - RADIUS, rtol=0, atol=1e-9)
    assert c.closest == ("link2", "block")
    # tilted down by joint 2's angle a, the forearm comes nearest the box's edge at
    # (1.6, -0.3): its distance from the forearm's line through (1, 0)
    a = -0.2
    c = clearance(arm, [box], np.array([[0.0, a]]), geometry, stride=1)
    edge = abs(0.6 * math.sin(a) + 0.3 * math.cos(a))
    assert c.minimum == pytest.approx(edge - RADIUS, abs=1e-9)


def test_clearance_is_the_least_over_every_pair_by_coal(ur5):
    """The culling never drops the pair that gives the minimum; coal agrees."""
    coal = pytest.importorskip("coal")
    arm, geometry = ur5
    obstacles = [Box(size=(0.3, 0.2, 0.4), position=(0.4, 0.2, 0.3), rpy=(0.2, 0.1, 0.5)),
                 Cylinder(radius=0.05, length=0.6, position=(0.1, -0.4, 0.4), rpy=(1.2, 0, 0)),
                 Sphere(radius=0.08, position=(-0.3, 0.2, 0.6))]
    qs = np.random.default_rng(11).uniform(-math.pi, math.pi, (60, 6))
    c = clearance(arm, obstacles, qs, geometry, stride=1)
    R, p = geometry.shape_poses(qs)
    m = len(geometry.shapes)
    e, s = np.repeat(np.arange(len(qs)), m), np.tile(np.arange(m), len(qs))
    every = np.stack([distance.pair_distances(e, s, 0 * e, R, p, _pack(g.shape for g in geometry.shapes),
                                              (*_pack([o]), o.rotation[None].copy(),
                                               np.array([o.position])))
                      for o in obstacles], axis=-1).reshape(len(qs), -1)
    np.testing.assert_array_equal(c.distance, every.min(axis=1))
    request = coal.DistanceRequest()
    request.gjk_tolerance = 1e-10  # coal's default, 1e-6, is ~1e-6 m off on a cylinder
    for i in range(len(qs)):
        best = math.inf
        for k, shape in enumerate(geometry.shapes):
            for o in obstacles:
                result = coal.DistanceResult()
                coal.distance(shape.shape.coal(), coal.Transform3s(R[i, k], p[i, k]), o.coal(),
                              coal.Transform3s(o.rotation, np.array(o.position)), request, result)
                best = min(best, result.min_distance)
        if best > 0.0:
            assert c.distance[i] == pytest.approx(best, abs=1e-9)
        else:  # in contact: the deepest ball's depth (smcarm.task.distance), not EPA's
            assert c.distance[i] <= 0.0


def test_every_arm_shape_against_every_obstacle_by_coal(tmp_path):
    """URDF boxes and cylinders too: against a sphere or capsule by the obstacle's
    segment, against a box or cylinder by coal (smcarm.task.distance has no such pair)."""
    coal = pytest.importorskip("coal")
    arm = toy(tmp_path, "")
    geometry = arm_geometry(arm)
    obstacles = [Box(size=(0.2, 0.3, 0.1), position=(0.2, 0.1, 0.4), rpy=(0.1, 0.2, 0.3)),
                 Cylinder(radius=0.05, length=0.4, position=(-0.2, 0.1, 0.4), rpy=(0.3, 1.0, 0)),
                 Sphere(radius=0.06, position=(0.1, -0.2, 0.5)),
                 Capsule(radius=0.04, length=0.3, position=(0.0, 0.2, 0.3), rpy=(1.0, 0, 0))]
    rng = np.random.default_rng(8)
    qs = np.c_[rng.uniform(-1.5, 1.5, (100, 2)), rng.uniform(-0.2, 0.2, 100)]
    R, p = geometry.shape_poses(qs)
    tight = coal.DistanceRequest()
    tight.gjk_tolerance = 1e-10  # coal's default, 1e-6, is ~1e-6 m off on a cylinder
    for k, shape in enumerate(geometry.shapes):
        alone = dataclasses.replace(geometry, shapes=(shape,))
        for o in obstacles:
            c = clearance(arm, [o], qs, alone, stride=1)
            # by coal, the clearance asks with coal's default request; so does this
            by_coal = {shape.shape.kind, o.kind} <= {"box", "cylinder"}
            request = coal.DistanceRequest() if by_coal else tight
            theirs = np.array([coal.distance(shape.shape.coal(), coal.Transform3s(R[i, k], p[i, k]),
                                             o.coal(), coal.Transform3s(o.rotation, np.array(o.position)),
                                             request, coal.DistanceResult()) for i in range(len(qs))])
            apart = theirs > 1e-6
            assert apart.sum() > len(qs) // 2, (shape.shape.kind, o.kind)
            np.testing.assert_allclose(c.distance[apart], theirs[apart], rtol=0, atol=1e-9)
            assert np.all(c.distance[~apart] <= 1e-6)


# -- collisions and the coarse grid ----------------------------------------------------


def test_collision_found_on_the_coarse_grid_with_link_obstacle_and_time(planar):
    arm, geometry = planar
    t = np.linspace(0.0, 2.0, 2001)
    theta = -1.0 + t  # the upper arm sweeps through the ball at angle 0.5
    q = np.column_stack([theta, 0.3 * np.ones_like(t)])
    ball = Sphere(radius=0.1, position=(0.6 * math.cos(0.5), 0.6 * math.sin(0.5), 0.0),
                  name="ball")
    far = Box(size=(0.1, 0.1, 0.1), position=(0.0, -2.0, 0.0), name="far")
    c = clearance(arm, [far, ball], q, geometry, t=t)  # stride 10
    # contact when 0.6 |sin(theta - 0.5)| = 0.1 + 0.05
    first = int(np.flatnonzero(0.6 * np.abs(np.sin(theta - 0.5)) <= 0.15)[0])
    assert c.collision and c.first_collision == first
    k = int(np.searchsorted(c.samples, first))
    assert (c.link_names[c.link[k]], c.obstacle_names[c.obstacle[k]]) == ("link1", "ball")
    assert c.t[first] == pytest.approx(0.5 - math.asin(0.25) + 1.0, abs=1e-3)
    assert "collision at sample" in c.describe() and "'link1' hits 'ball'" in c.describe()
    assert c.samples.size < q.shape[0] / 2  # a coarse grid, refined near the ball only


def grazing_run(arm, geometry):
    """A UR5 joint sinusoid of 10 s at 1 kHz, a sphere it grazes by 1 mm, a far box."""
    t = np.linspace(0.0, 10.0, 10001)
    home = np.array([0.0, -1.57, 1.57, -1.57, -1.57, 0.0])
    q = home + np.array([0.8, 0.3, 0.4, 0.5, 0.5, 1.0]) * np.sin(1.2566 * t[:, None]
                                                                + np.arange(6))
    far = Box(size=(0.2, 0.2, 0.2), position=(-1.5, 0.0, 0.0), name="far")
    probe = Sphere(radius=0.05, position=(0.5, 0.35, 0.35), name="ball")
    gap = clearance(arm, [probe], q, geometry, stride=1).minimum
    ball = Sphere(radius=0.05 + gap - 1e-3, position=probe.position, name="ball")
    return t, q, [far, ball]


def test_coarse_grid_bound_and_refinement_match_every_sample(ur5):
    arm, geometry = ur5
    t, q, obstacles = grazing_run(arm, geometry)
    dense = clearance(arm, obstacles, q, geometry, stride=1)
    assert dense.minimum == pytest.approx(1e-3, abs=1e-9)
    exact = clearance(arm, obstacles, q, geometry, stride=10, tolerance=0.0)
    assert abs(exact.minimum - dense.minimum) <= 1e-9 and exact.index == dense.index
    assert exact.samples.size < q.shape[0] / 2
    coarse = clearance(arm, obstacles, q, geometry, stride=25)
    for c in (exact, coarse):
        assert np.all(dense.distance >= c.lower - 1e-12)  # the bound holds at every sample
        np.testing.assert_array_equal(c.lower[c.samples], c.distance)
    assert 0.0 <= coarse.minimum - dense.minimum <= coarse.grid_bound
    assert coarse.lower.min() <= dense.minimum
    # a bound of half the grid interval's travel: 2.5 times finer with stride 10 than 25
    assert exact.grid_bound < 0.5 * coarse.grid_bound


def test_margin_evaluates_every_close_sample(ur5):
    arm, geometry = ur5
    t, q, obstacles = grazing_run(arm, geometry)
    dense = clearance(arm, obstacles, q, geometry, stride=1)
    c = clearance(arm, obstacles, q, geometry, stride=20, margin=0.02)
    close = np.flatnonzero(dense.distance < 0.02)
    assert close.size > 0 and np.isin(close, c.samples).all()
    np.testing.assert_allclose(c.distance[np.isin(c.samples, close)], dense.distance[close],
                               rtol=0, atol=1e-12)


# -- paths -----------------------------------------------------------------------------


def test_via_point_clears_a_segment_blocked_by_a_box(ur5):
    arm, geometry = ur5
    home = np.array([0.0, -1.57, 1.57, -1.57, -1.57, 0.0])
    a, b = home + [-0.6, 0, 0, 0, 0, 0], home + [0.6, 0, 0, 0, 0, 0]
    mid = arm.forward_kinematics(0.5 * (a + b))[:3, 3]
    # a box whose top is 5 cm above the tool's path at the path's middle
    wall = Box(size=(0.2, 0.2, 0.4), position=(mid[0], mid[1], mid[2] - 0.15), name="wall")
    blocked = check_path(arm, [wall], [("pick->place", linear_joint_path(a, b))],
                         margin=0.02, geometry=geometry)
    assert blocked.blocked == 0 and not blocked.ok and "'pick->place' blocked" in blocked.describe()
    plan = clear_via_points(arm, [wall], [a, b], margin=0.02, geometry=geometry)
    assert plan.inserted == (1,) and plan.waypoints.shape == (3, 6)
    assert 0.05 < plan.heights[0] <= 0.5
    assert plan.check.ok and min(c.minimum for c in plan.check.clearances) > 0.02
    tool = arm.forward_kinematics(plan.waypoints[1])[:3, 3]
    assert tool[2] == pytest.approx(mid[2] + plan.heights[0], abs=1e-6)
    with pytest.raises(ValueError, match=r"segment 0 -> 1: no via point up to max_height 0.05 m"):
        clear_via_points(arm, [wall], [a, b], margin=0.02, max_height=0.05, geometry=geometry)
    clear = clear_via_points(arm, [wall], [a, a + [0, 0.1, 0, 0, 0, 0]], geometry=geometry)
    assert clear.inserted == () and clear.waypoints.shape == (2, 6)


# -- input checks ----------------------------------------------------------------------


@pytest.mark.parametrize("make, message", [
    (lambda: Box(size=(1.0, -1.0, 1.0)), r"^size\[1\] must be a finite number > 0, got -1.0$"),
    (lambda: Box(size=(1.0, 1.0)), r"^size must be 3 numbers"),
    (lambda: Sphere(radius=0.0), r"^radius must be a finite number > 0"),
    (lambda: Cylinder(radius=0.1, length=math.nan), r"^length must be a finite number > 0"),
    (lambda: Sphere(radius=1.0, position=(0, 0)), r"^position must be 3 numbers"),
    (lambda: Box(size=(1, 1, 1), name=""), r"^name must be a non-empty string"),
])
def test_shape_checks(make, message):
    with pytest.raises(ValueError, match=message):
        make()


@pytest.mark.parametrize("table, message", [
    ({"shape": "box", "size": [1, 2]}, r"^obstacles\[1\]\.size must be 3 numbers"),
    ({"shape": "sphere", "radius": 0.1, "radus": 2},
     r"^obstacles\[1\]: unknown key 'radus' for a sphere; allowed: shape, radius, position, name$"),
    ({"shape": "cone"}, r"^obstacles\[1\]\.shape must be one of 'box', 'sphere', 'cylinder'"),
    ({"radius": 0.1}, r"^obstacles\[1\]\.shape must be one of"),
    ({"shape": "cylinder", "radius": 0.1}, r"^obstacles\[1\]\.length is missing"),
    ({"shape": "sphere", "radius": -1}, r"^obstacles\[1\]\.radius must be a finite number > 0"),
    ({"shape": "box", "size": [1, 1, 1], "rpy": [0, "x", 0]},
     r"^obstacles\[1\]\.rpy\[1\] must be a number"),
])
def test_obstacle_table_errors_name_the_field(table, message):
    with pytest.raises(ValueError, match=message):
        obstacle_from_table(1, table)


def test_obstacle_from_table_reads_each_shape():
    box = obstacle_from_table(0, {"shape": "box", "size": [0.1, 0.2, 0.3], "position": [1, 2, 3],
                                  "rpy": [0, 0, 0.5], "name": "crate"})
    assert box == Box(size=(0.1, 0.2, 0.3), position=(1.0, 2.0, 3.0), rpy=(0.0, 0.0, 0.5),
                      name="crate")
    assert obstacle_from_table(2, {"shape": "sphere", "radius": 0.1}).name == "obstacles[2]"
    cylinder = obstacle_from_table(3, {"shape": "cylinder", "radius": 0.1, "length": 0.5})
    assert isinstance(cylinder, Cylinder) and cylinder.position == (0.0, 0.0, 0.0)


def test_clearance_input_checks(planar):
    arm, geometry = planar
    ball = Sphere(radius=0.1, position=(0.0, 1.0, 0.0))
    with pytest.raises(ValueError, match=r"^q must have shape \(samples, 2\)"):
        clearance(arm, [ball], np.zeros((5, 3)), geometry)
    with pytest.raises(ValueError, match=r"^stride must be an integer >= 1, got 0$"):
        clearance(arm, [ball], np.zeros((5, 2)), geometry, stride=0)
    with pytest.raises(ValueError, match=r"^obstacles\[1\] must be a Box, Sphere or Cylinder"):
        clearance(arm, [ball, {"shape": "box"}], np.zeros((5, 2)), geometry)
    with pytest.raises(ValueError, match=r"^radius must be a finite number > 0"):
        arm_geometry(arm, radius=0.0)
    with pytest.raises(ValueError, match=r"^segments\[0\] must be a \(name, q_samples\) pair"):
        check_path(arm, [ball], [np.zeros((3, 2))], geometry=geometry)
