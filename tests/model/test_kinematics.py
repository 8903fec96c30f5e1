"""Kinematics against hand formulas, basic-transform products, finite differences and IK∘FK."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numba import njit

from smcarm.model import kinematics as kin

THESIS = (1.0, 0.8)  # Table 5.2

lengths_st = st.tuples(st.floats(0.1, 3.0), st.floats(0.1, 3.0))
angle_st = st.floats(-math.pi, math.pi)
q_st = st.tuples(angle_st, angle_st)
rate_st = st.tuples(st.floats(-5.0, 5.0), st.floats(-5.0, 5.0))


def hand_fk(l1, l2, q1, q2):
    return (l1 * math.cos(q1) + l2 * math.cos(q1 + q2),
            l1 * math.sin(q1) + l2 * math.sin(q1 + q2))


def rot_z(t):
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def rot_x(t):
    c, s = math.cos(t), math.sin(t)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def trans(x, y, z):
    t = np.eye(4)
    t[:3, 3] = (x, y, z)
    return t


def dh_basic(a, alpha, d, theta):
    """3.2: Rot_z(theta) Trans_z(d) Trans_x(a) Rot_x(alpha), built from elementary moves."""
    return rot_z(theta) @ trans(0, 0, d) @ trans(a, 0, 0) @ rot_x(alpha)


def wrap(a):
    return (a + math.pi) % (2 * math.pi) - math.pi


# -- forward kinematics ---------------------------------------------------------------


@settings(deadline=None)  # the first call compiles the kernels
@given(lengths_st, q_st)
def test_forward_kinematics_matches_hand_formula(lengths, q):
    l1, l2 = lengths
    x, y = hand_fk(l1, l2, *q)
    q12 = q[0] + q[1]
    tol = 1e-14 * (l1 + l2)
    pose = kin.forward_kinematics(lengths, q)
    np.testing.assert_allclose(pose[:2, 3], [x, y], rtol=0, atol=tol)
    np.testing.assert_allclose(pose[:2, :2], [[math.cos(q12), -math.sin(q12)],
                                              [math.sin(q12), math.cos(q12)]], atol=1e-15)
    np.testing.assert_allclose(pose[2:], [[0, 0, 1, 0], [0, 0, 0, 1]], atol=0)
    xe, ye, phi = kin.end_effector(lengths, q)
    np.testing.assert_allclose([xe, ye], [x, y], rtol=0, atol=tol)
    assert phi == pytest.approx(q12, abs=1e-15)


@settings(deadline=None)  # the first call compiles the kernels
@given(lengths_st, q_st)
def test_link_transforms_are_dh_products(lengths, q):
    t10, t21, t20 = kin.link_transforms(lengths, q)
    ref10 = dh_basic(lengths[0], 0.0, 0.0, q[0])
    ref21 = dh_basic(lengths[1], 0.0, 0.0, q[1])
    np.testing.assert_allclose(t10, ref10, atol=1e-15)
    np.testing.assert_allclose(t21, ref21, atol=1e-15)
    np.testing.assert_allclose(t20, ref10 @ ref21, atol=1e-14 * sum(lengths))


@settings(deadline=None)  # the first call compiles the kernels
@given(st.floats(-2, 2), angle_st, st.floats(-2, 2), angle_st)
def test_dh_transform_general_parameters(a, alpha, d, theta):
    np.testing.assert_allclose(kin.dh_transform(a, alpha, d, theta),
                               dh_basic(a, alpha, d, theta), atol=1e-15)


# -- Jacobian and its derivative ------------------------------------------------------


@settings(deadline=None)  # the first call compiles the kernels
@given(lengths_st, q_st)
def test_jacobian_matches_central_differences_of_fk(lengths, q):
    h = 1e-6
    q = np.array(q)
    fd = np.empty((2, 2))
    for k in range(2):
        e = np.zeros(2)
        e[k] = h
        fd[:, k] = (kin.end_effector(lengths, q + e)[:2] - kin.end_effector(lengths, q - e)[:2]) / (2 * h)
    # truncation ~ h² (l1 + l2), rounding ~ eps (l1 + l2) / h
    np.testing.assert_allclose(kin.jacobian(lengths, q), fd, rtol=0, atol=1e-8 * sum(lengths))


@settings(deadline=None)  # the first call compiles the kernels
@given(lengths_st, q_st, rate_st)
def test_jacobian_dot_matches_central_differences_along_path(lengths, q, dq):
    h = 1e-6
    q, dq = np.array(q), np.array(dq)
    fd = (kin.jacobian(lengths, q + h * dq) - kin.jacobian(lengths, q - h * dq)) / (2 * h)
    scale = sum(lengths) * (1 + np.abs(dq).sum()) ** 3
    np.testing.assert_allclose(kin.jacobian_dot(lengths, q, dq), fd, rtol=0, atol=1e-8 * scale)


def test_jacobian_determinant_is_l1_l2_sin_q2():
    q = np.array([0.3, 1.1])
    assert np.linalg.det(kin.jacobian(THESIS, q)) == pytest.approx(0.8 * math.sin(1.1), rel=1e-13)


# -- inverse kinematics ---------------------------------------------------------------


@st.composite
def reachable(draw):
    l1, l2 = draw(lengths_st)
    inner, outer = abs(l1 - l2), l1 + l2
    r = inner + (outer - inner) * draw(st.floats(0.0, 1.0))
    a = draw(angle_st)
    return (l1, l2), np.array([r * math.cos(a), r * math.sin(a)])


@pytest.mark.parametrize("elbow", ["down", "up"])
@settings(deadline=None)  # the first call compiles the kernels
@given(case=reachable())
def test_fk_of_ik_is_identity_on_both_branches(elbow, case):
    lengths, target = case
    q = kin.inverse_kinematics(lengths, target, elbow=elbow)
    assert -math.pi <= q[1] <= math.pi
    assert -math.pi <= q[0] <= math.pi
    assert (q[1] >= 0) if elbow == "down" else (q[1] <= 0)
    np.testing.assert_allclose(hand_fk(*lengths, *q), target, rtol=0, atol=1e-13 * sum(lengths))


@pytest.mark.parametrize("elbow, sign", [("down", 1.0), ("up", -1.0)])
@settings(deadline=None)  # the first call compiles the kernels
@given(lengths=lengths_st, q1=angle_st, mag=st.floats(1e-3, math.pi - 1e-3))
def test_ik_of_fk_recovers_q_on_its_branch(elbow, sign, lengths, q1, mag):
    q = np.array([q1, sign * mag])
    p = hand_fk(*lengths, *q)
    got = kin.inverse_kinematics(lengths, p, elbow=elbow)
    # q2 is conditioned like 1 / sin q2 near the stretched and folded arm.
    tol = 1e-12 / math.sin(mag)
    assert got[1] == pytest.approx(q[1], abs=tol)
    assert abs(wrap(got[0] - q[0])) < tol * (1 + sum(lengths) / min(lengths))


def test_ik_branches_are_mirror_images():
    target = np.array([-0.7, -1.1])  # third quadrant: the printed tan⁻¹ form fails here
    down = kin.inverse_kinematics(THESIS, target, elbow="down")
    up = kin.inverse_kinematics(THESIS, target, elbow="up")
    assert down[1] == pytest.approx(-up[1], abs=1e-14)
    # Both elbow points lie on opposite sides of the shoulder-to-target line.
    def side(q):
        elbow_pt = np.array([math.cos(q[0]), math.sin(q[0])]) * THESIS[0]
        return np.sign(target[0] * elbow_pt[1] - target[1] * elbow_pt[0])
    assert side(down) == -1.0 and side(up) == 1.0  # "down": elbow clockwise of the line
    for q in (down, up):
        np.testing.assert_allclose(hand_fk(*THESIS, *q), target, atol=1e-14)


def test_ik_on_the_annulus_boundaries():
    for elbow in ("down", "up"):
        q = kin.inverse_kinematics(THESIS, (0.0, 1.8), elbow=elbow)
        np.testing.assert_allclose(q, [math.pi / 2, 0.0], atol=1e-7)  # sqrt of a rounding error
    np.testing.assert_allclose(kin.inverse_kinematics(THESIS, (0.2, 0.0), "down"), [0.0, math.pi],
                               atol=1e-7)
    np.testing.assert_allclose(kin.inverse_kinematics(THESIS, (0.2, 0.0), "up"), [0.0, -math.pi],
                               atol=1e-7)
    # FK of the folded arm lands a few ulps off the boundary; it is still reachable.
    p = hand_fk(*THESIS, 0.4, math.pi)
    np.testing.assert_allclose(hand_fk(*THESIS, *kin.inverse_kinematics(THESIS, p)), p, atol=1e-14)


@pytest.mark.parametrize("target", [(3.0, 0.0), (0.0, -1.80001), (0.1, 0.1), (0.0, 0.0)])
def test_unreachable_target_names_the_annulus(target):
    with pytest.raises(ValueError, match=r"out of reach.*\[0\.2, 1\.8\].*annulus"):
        kin.inverse_kinematics(THESIS, target)
    with pytest.raises(ValueError, match="annulus"):
        kin.cartesian_to_joint(THESIS, target, (0, 0), (0, 0))


def test_unreachable_message_names_target_and_distance():
    with pytest.raises(ValueError, match=r"target \(3, 0\) is out of reach: distance 3 must lie in"):
        kin.inverse_kinematics(THESIS, (3.0, 0.0))


def test_ik_kernel_flags_unreachable_without_nan_leak():
    q1, q2, ok = kin.ik_kernel(1.0, 0.8, 2.0, 0.0, 1.0)
    assert not ok and math.isnan(q1) and math.isnan(q2)


# -- Cartesian paths ------------------------------------------------------------------


def circle(t):
    """A smooth path inside the thesis arm's annulus, with its exact derivatives."""
    c, w, a = np.array([0.9, 0.4]), 1.3, 0.35
    ang = w * t + 0.2 * t * t
    dang = w + 0.4 * t
    p = c + a * np.array([math.cos(ang), math.sin(ang)])
    dp = a * dang * np.array([-math.sin(ang), math.cos(ang)])
    ddp = (a * 0.4 * np.array([-math.sin(ang), math.cos(ang)])
           - a * dang ** 2 * np.array([math.cos(ang), math.sin(ang)]))
    return p, dp, ddp


@pytest.mark.parametrize("elbow", ["down", "up"])
@pytest.mark.parametrize("t", [0.0, 0.7, 1.9, 3.3])
def test_cartesian_to_joint_matches_differences_of_ik(elbow, t):
    def ik(s):
        return kin.inverse_kinematics(THESIS, circle(s)[0], elbow=elbow)

    q, dq, ddq = kin.cartesian_to_joint(THESIS, *circle(t), elbow=elbow)
    np.testing.assert_allclose(q, ik(t), atol=1e-15)
    h = 1e-5
    np.testing.assert_allclose(dq, (ik(t + h) - ik(t - h)) / (2 * h), rtol=0, atol=1e-8)
    h = 1e-4  # second difference: truncation ~ h², rounding ~ eps / h²
    np.testing.assert_allclose(ddq, (ik(t + h) - 2 * ik(t) + ik(t - h)) / h ** 2, rtol=0, atol=1e-6)


def test_cartesian_to_joint_reproduces_the_cartesian_motion():
    q, dq, ddq = kin.cartesian_to_joint(THESIS, *circle(0.5))
    _, dp, ddp = circle(0.5)
    np.testing.assert_allclose(kin.jacobian(THESIS, q) @ dq, dp, atol=1e-14)
    np.testing.assert_allclose(kin.jacobian(THESIS, q) @ ddq + kin.jacobian_dot(THESIS, q, dq) @ dq,
                               ddp, atol=1e-13)


@pytest.mark.parametrize("p", [(1.8, 0.0), (0.0, -0.2)])
def test_cartesian_to_joint_refuses_singular_configuration(p):
    with pytest.raises(ValueError, match="singular configuration"):
        kin.cartesian_to_joint(THESIS, p, (0.0, 0.1), (0.0, 0.0))


def test_kernels_run_inside_compiled_code():
    @njit
    def joint_path(ts):
        out = np.empty((ts.size, 7))
        for k in range(ts.size):
            ang = ts[k]
            x, y = 0.9 + 0.35 * math.cos(ang), 0.4 + 0.35 * math.sin(ang)
            dx, dy = -0.35 * math.sin(ang), 0.35 * math.cos(ang)
            q1, q2, dq1, dq2, ddq1, ddq2, status = kin.cartesian_to_joint_kernel(
                1.0, 0.8, x, y, dx, dy, -dy, dx, 1.0, kin.SINGULAR_TOL)
            out[k, 0], out[k, 1], out[k, 2] = q1, q2, dq1
            out[k, 3], out[k, 4], out[k, 5], out[k, 6] = dq2, ddq1, ddq2, status
        return out

    ts = np.linspace(0.0, 6.0, 7)
    got = joint_path(ts)
    assert np.all(got[:, 6] == kin.OK)
    for k, ang in enumerate(ts):
        p = (0.9 + 0.35 * math.cos(ang), 0.4 + 0.35 * math.sin(ang))
        dp = (-0.35 * math.sin(ang), 0.35 * math.cos(ang))
        ddp = (-dp[1], dp[0])
        np.testing.assert_allclose(got[k, :6], np.concatenate(kin.cartesian_to_joint(THESIS, p, dp, ddp)),
                                   atol=1e-13)


# -- bad input ------------------------------------------------------------------------


@pytest.mark.parametrize("lengths, field", [((-1.0, 0.8), "lengths[0]"), ((1.0, 0.0), "lengths[1]"),
                                            ((math.nan, 0.8), "lengths[0]"), ((1.0,), "lengths"),
                                            ((1.0, 0.8, 0.5), "lengths")])
def test_bad_lengths_named(lengths, field):
    for call in (lambda: kin.forward_kinematics(lengths, (0, 0)),
                 lambda: kin.jacobian(lengths, (0, 0)),
                 lambda: kin.inverse_kinematics(lengths, (1, 0))):
        with pytest.raises(ValueError, match=rf"^{re_escape(field)} must"):
            call()


def re_escape(s):
    import re
    return re.escape(s)


@pytest.mark.parametrize("call, field", [
    (lambda: kin.end_effector(THESIS, (0.0, 1.0, 2.0)), "q"),
    (lambda: kin.jacobian(THESIS, (math.nan, 0.0)), "q"),
    (lambda: kin.jacobian_dot(THESIS, (0.0, 0.0), (1.0,)), "dq"),
    (lambda: kin.inverse_kinematics(THESIS, (1.0, math.inf)), "target"),
    (lambda: kin.inverse_kinematics(THESIS, [[1.0, 0.0]]), "target"),
    (lambda: kin.inverse_kinematics(THESIS, (1.0, 0.0), elbow="left"), "elbow"),
    (lambda: kin.cartesian_to_joint(THESIS, (1, 0.5), (0, 0), (0, 0, 0)), "ddp"),
    (lambda: kin.cartesian_to_joint(THESIS, (1, 0.5), (0, 0), (0, 0), singular_tol=0.0),
     "singular_tol"),
    (lambda: kin.dh_transform(1.0, 0.0, math.nan, 0.0), "d"),
])
def test_bad_arguments_named(call, field):
    with pytest.raises(ValueError, match=rf"^{re_escape(field)} must"):
        call()
