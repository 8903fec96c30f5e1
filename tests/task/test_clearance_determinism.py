"""Clearances are a function of the poses alone (smcarm.task.distance): the same to the
bit in a fresh process and after other distance queries, in any order and batch; and
they agree with coal outside contact, with an independent minimisation everywhere, and
with closed forms."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from smcarm import Arm
from smcarm.task import distance
from smcarm.task.geometry import Box, Capsule, Cylinder, Sphere, arm_geometry
from smcarm.task.obstacles import _pack, clearance

OBSTACLES = [Box(size=(0.3, 0.2, 0.4), position=(0.4, 0.2, 0.3), rpy=(0.2, 0.1, 0.5)),
             Cylinder(radius=0.05, length=0.6, position=(0.1, -0.4, 0.4), rpy=(1.2, 0, 0)),
             Sphere(radius=0.08, position=(-0.3, 0.2, 0.6)),
             Capsule(radius=0.06, length=0.3, position=(0.2, 0.3, 0.5), rpy=(0.4, 0.3, 0.0))]
# an arm shape of each kind against an obstacle of each kind; a pair with no sphere or
# capsule (a URDF box or cylinder against a box or cylinder) is coal's, not these
ARM_SHAPES = [Capsule(radius=0.05, length=0.4), Sphere(radius=0.07), Box(size=(0.1, 0.2, 0.3)),
              Cylinder(radius=0.06, length=0.3)]
OWN = [(a, o) for a in ARM_SHAPES for o in OBSTACLES
       if a.kind in ("capsule", "sphere") or o.kind in ("capsule", "sphere")]
IDS = [f"{a.kind}-{o.kind}" for a, o in OWN]


def poses(count, seed, near=(0.1, 0.0, 0.3)):
    """Random rotations, and positions within 0.35 m (each axis) of ``near``."""
    R = Rotation.random(count, random_state=seed).as_matrix()
    return R, np.random.default_rng(seed).uniform(-0.35, 0.35, (count, 3)) + near


def distances(shape, obstacle, R, p):
    """D of ``shape`` posed at each (R[i], p[i]) from ``obstacle``."""
    n = len(R)
    solids = (*_pack([obstacle]), obstacle.rotation[None].copy(), np.array([obstacle.position]))
    return distance.pair_distances(np.arange(n), np.zeros(n, int), np.zeros(n, int),
                                   R[:, None], p[:, None], _pack([shape]), solids)


# -- history independence ---------------------------------------------------------------

SCRIPT = """
import sys
import numpy as np
from smcarm import Arm
from smcarm.task.geometry import arm_geometry
from smcarm.task.obstacles import Box, Cylinder, Sphere, clearance
if sys.argv[1] == "after":  # an unrelated capsule-box query first
    planar = Arm(masses=(1.0, 1.0), lengths=(1.0, 0.8))
    clearance(planar, [Box(size=(0.4, 0.2, 0.3), position=(1.4, -0.4, 0.0))],
              np.array([[0.0, -0.2]]), stride=1)
arm = Arm(robot="ur5")
obstacles = [Box(size=(0.3, 0.2, 0.4), position=(0.4, 0.2, 0.3), rpy=(0.2, 0.1, 0.5)),
             Cylinder(radius=0.05, length=0.6, position=(0.1, -0.4, 0.4), rpy=(1.2, 0, 0)),
             Sphere(radius=0.08, position=(-0.3, 0.2, 0.6))]
q = np.random.default_rng(11).uniform(-np.pi, np.pi, (200, 6))
c = clearance(arm, obstacles, q, arm_geometry(arm), stride=1)
print(" ".join(float(x).hex() for x in c.distance))
"""


def test_clearance_is_the_same_in_a_fresh_process_and_after_another_query():
    """coal's capsule-box answers changed in the last digits with one earlier query."""
    def run(mode):
        out = subprocess.run([sys.executable, "-c", SCRIPT, mode], capture_output=True,
                             text=True, check=True)
        return out.stdout.split()
    fresh, after = run("fresh"), run("after")
    assert len(fresh) == 200 and fresh == after


def test_clearance_is_the_same_in_any_order_and_batch():
    arm = Arm(robot="ur5")
    geometry = arm_geometry(arm)
    q = np.random.default_rng(12).uniform(-math.pi, math.pi, (300, 6))
    first = clearance(arm, OBSTACLES, q, geometry, stride=1).distance
    clearance(arm, OBSTACLES[::-1], q[::7], geometry, stride=1)  # unrelated queries between
    R, p = poses(50, 1)
    for shape, obstacle in OWN:
        distances(shape, obstacle, R, p)
    reverse = clearance(arm, OBSTACLES, q[::-1], geometry, stride=1).distance[::-1]
    halves = np.r_[clearance(arm, OBSTACLES, q[:111], geometry, stride=1).distance,
                   clearance(arm, OBSTACLES, q[111:], geometry, stride=1).distance]
    assert np.array_equal(first, reverse) and np.array_equal(first, halves)


@pytest.mark.parametrize("shape, obstacle", OWN, ids=IDS)
def test_pair_distance_is_the_same_in_any_order(shape, obstacle):
    R, p = poses(400, 2, obstacle.position)
    forward = distances(shape, obstacle, R, p)
    distances(shape, OBSTACLES[0], R[::3], p[::3])
    assert np.array_equal(forward, distances(shape, obstacle, R[::-1], p[::-1])[::-1])


# -- accuracy -------------------------------------------------------------------------------


def sdf(shape, x):
    """The signed distance of local points x (N, 3) from ``shape``, restated in numpy."""
    if shape.kind == "sphere":
        return np.linalg.norm(x, axis=1) - shape.radius
    if shape.kind == "capsule":
        z = np.clip(x[:, 2], -0.5 * shape.length, 0.5 * shape.length)
        return np.linalg.norm(x - np.c_[0 * z, 0 * z, z], axis=1) - shape.radius
    if shape.kind == "box":
        q = np.abs(x) - 0.5 * np.array(shape.size)
    else:
        q = np.c_[np.hypot(x[:, 0], x[:, 1]) - shape.radius, np.abs(x[:, 2]) - 0.5 * shape.length]
    return np.linalg.norm(np.maximum(q, 0.0), axis=1) + np.minimum(q.max(axis=1), 0.0)


def golden(shape, obstacle, R, p):
    """D by golden-section search on the values, all poses at once: the swept sphere's
    segment in the other shape's frame, the least sdf along it, less the radius."""
    if shape.kind in ("capsule", "sphere"):
        sweep, Rs, ps = shape, R, p
        conv, Rc, pc = obstacle, obstacle.rotation[None], np.array(obstacle.position)[None]
    else:
        sweep, conv, Rc, pc = obstacle, shape, R, p
        Rs, ps = obstacle.rotation[None], np.array(obstacle.position)[None]
    h = 0.5 * sweep.length if sweep.kind == "capsule" else 0.0
    axis = h * Rs[:, :, 2]
    a = np.einsum("nji,nj->ni", Rc, ps - axis - pc)
    d = np.einsum("nji,nj->ni", Rc, 2.0 * axis + 0.0 * pc)
    lo, hi = np.zeros(len(a)), np.ones(len(a))
    g = 0.5 * (math.sqrt(5.0) - 1.0)
    for _ in range(90):
        t1, t2 = hi - g * (hi - lo), lo + g * (hi - lo)
        left = sdf(conv, a + t1[:, None] * d) <= sdf(conv, a + t2[:, None] * d)
        hi, lo = np.where(left, t2, hi), np.where(left, lo, t1)
    ends = [sdf(conv, a + t[:, None] * d) for t in (lo, hi, 0 * lo, 1 + 0 * lo)]
    return np.min(ends, axis=0) - sweep.radius


@pytest.mark.parametrize("shape, obstacle", OWN, ids=IDS)
def test_distance_is_the_least_along_the_segment_inside_and_out(shape, obstacle):
    """An independent minimisation (golden section on the values, numpy's sdf)."""
    R, p = poses(2000, 3, obstacle.position)
    ours, ref = distances(shape, obstacle, R, p), golden(shape, obstacle, R, p)
    assert (ours < 0).sum() > 50 and (ours > 0).sum() > 500  # both sides of contact
    np.testing.assert_allclose(ours, ref, rtol=0, atol=1e-12)
    points = p + 0.3 * np.random.default_rng(4).standard_normal(p.shape)
    local = (points - obstacle.position) @ obstacle.rotation
    np.testing.assert_allclose(obstacle.gap(points), np.maximum(sdf(obstacle, local), 0.0),
                               rtol=0, atol=1e-15)


@pytest.mark.parametrize("shape, obstacle", OWN, ids=IDS)
def test_distance_agrees_with_coal_outside_contact(shape, obstacle):
    coal = pytest.importorskip("coal")
    R, p = poses(1000, 5, obstacle.position)
    ours = distances(shape, obstacle, R, p)
    request = coal.DistanceRequest()
    request.gjk_tolerance = 1e-10  # coal's default, 1e-6, is ~1e-6 m off on a cylinder
    tf = coal.Transform3s(obstacle.rotation, np.array(obstacle.position))
    theirs = np.array([coal.distance(shape.coal(), coal.Transform3s(R[i], p[i]), obstacle.coal(),
                                     tf, request, coal.DistanceResult()) for i in range(len(R))])
    apart = theirs > 1e-6
    assert apart.sum() > 500
    np.testing.assert_allclose(ours[apart], theirs[apart], rtol=0, atol=1e-9)
    assert np.all(ours[theirs < -1e-6] <= 0.0)
    if obstacle.kind != "cylinder" and shape.kind != "cylinder":
        # inside: the deepest ball's depth, at most coal's (EPA) depth of the whole shape;
        # coal's sphere-cylinder depth ignores the caps (test_closed_forms)
        assert np.all(ours[theirs < -1e-6] >= theirs[theirs < -1e-6] - 1e-9)


UP = np.eye(3)
ALONG_X = Rotation.from_euler("y", 90, degrees=True).as_matrix()  # local z along base x


@pytest.mark.parametrize("shape, R, p, obstacle, expected", [
    # outside
    (Capsule(radius=0.05, length=1.0), ALONG_X, (0.0, 0.0, 0.3),
     Capsule(radius=0.1, length=1.0, rpy=(math.pi / 2, 0, 0)), 0.3 - 0.15),
    (Capsule(radius=0.05, length=0.4), UP, (0.4, 0.0, 0.0),
     Cylinder(radius=0.1, length=0.5), 0.3 - 0.05),
    (Capsule(radius=0.05, length=0.4), ALONG_X, (0.0, 0.0, 0.55),
     Cylinder(radius=0.1, length=0.5), 0.3 - 0.05),
    (Sphere(radius=0.1), UP, (0.3, 0.4, 0.0), Sphere(radius=0.2), 0.5 - 0.3),
    # inside: the deepest ball's depth
    (Sphere(radius=0.02), UP, (0.05, 0.0, 0.0), Box(size=(0.3, 0.2, 0.4)), -0.1 - 0.02),
    (Capsule(radius=0.05, length=0.4), UP, (0.0, 0.0, 0.0), Box(size=(1.2, 1.2, 0.05)),
     -0.025 - 0.05),  # a link through a table top: coal's depth is 0.275 (pull it out)
    (Sphere(radius=0.01), UP, (0.0, 0.0, 0.2), Cylinder(radius=0.1, length=0.5),
     -0.05 - 0.01),  # near the cap: coal says -0.11, the radial depth
])
def test_closed_forms(shape, R, p, obstacle, expected):
    d = distances(shape, obstacle, np.array([R]), np.array([p], dtype=float))
    assert d[0] == pytest.approx(expected, abs=1e-15)
