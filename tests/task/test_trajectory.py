"""JointTrajectory: the piecewise-polynomial data the compiled loop follows."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import CubicSpline, PPoly

from smcarm.task.trajectory import JointTrajectory

P = np.polynomial.polynomial


def random_trajectory(rng, m=4, n=3, d=5, start=0.0) -> JointTrajectory:
    breaks = start + np.concatenate([[0.0], np.cumsum(rng.uniform(0.2, 1.0, m))])
    return JointTrajectory(breaks=breaks, coefficients=rng.normal(size=(m, n, d + 1)))


def cyclic(rng) -> JointTrajectory:
    """A C^2 cubic spline that ends where it starts (two joints)."""
    t = np.array([0.0, 0.5, 1.2, 2.0])
    q = rng.normal(size=(4, 2))
    q[-1] = q[0]
    sp = CubicSpline(t, q, bc_type="periodic")
    return JointTrajectory.from_ppoly(sp.x, sp.c)


# -- construction ---------------------------------------------------------------------

def test_shape_properties_and_read_only():
    rng = np.random.default_rng(0)
    b = np.array([0.0, 1.0, 3.0])
    c = rng.normal(size=(2, 3, 4))
    tr = JointTrajectory(breaks=b, coefficients=c)
    assert (tr.segments, tr.n_joints, tr.degree, tr.duration) == (2, 3, 3, 3.0)
    b[1] = 2.5  # the trajectory holds copies
    assert tr.breaks[1] == 1.0
    with pytest.raises(ValueError):
        tr.breaks[0] = 1.0
    with pytest.raises(ValueError):
        tr.coefficients[0, 0, 0] = 1.0


@pytest.mark.parametrize("breaks, coefficients, match", [
    ([0.0], np.zeros((0, 1, 1)), "at least 2"),
    ([[0.0, 1.0]], np.zeros((1, 1, 1)), "1-D"),
    ([0.0, 1.0], np.zeros((2, 1, 1)), r"shape \(m, n, d \+ 1\)"),
    ([0.0, 1.0], np.zeros((1, 1)), r"shape \(m, n, d \+ 1\)"),
    ([0.0, 1.0], np.zeros((1, 0, 2)), r"shape \(m, n, d \+ 1\)"),
    ([0.0, 1.0], np.zeros((1, 2, 9)), "degree 8"),
    ([0.0, np.nan], np.zeros((1, 2, 2)), "breaks must be finite"),
    ([0.0, 1.0], np.full((1, 2, 2), np.inf), "coefficients must be finite"),
    ([0.0, 1.0, 1.0], np.zeros((2, 2, 2)), r"breaks\[2\] = 1.0 <= breaks\[1\]"),
    ([0.0, "a"], np.zeros((1, 1, 1)), "breaks must be an array of numbers"),
])
def test_bad_construction(breaks, coefficients, match):
    with pytest.raises(ValueError, match=match):
        JointTrajectory(breaks=breaks, coefficients=coefficients)


# -- evaluation -----------------------------------------------------------------------

def test_evaluate_matches_each_segment_polynomial():
    rng = np.random.default_rng(1)
    tr = random_trajectory(rng, start=0.5)
    t = rng.uniform(tr.breaks[0], tr.breaks[-1], 500)
    q, dq, ddq = tr.evaluate(t)
    assert q.shape == dq.shape == ddq.shape == (500, 3)
    for row, ti in enumerate(t):
        i = np.searchsorted(tr.breaks, ti, side="right") - 1
        for j in range(3):
            c = tr.coefficients[i, j]
            tau = ti - tr.breaks[i]
            assert q[row, j] == pytest.approx(P.polyval(tau, c), abs=1e-12)
            assert dq[row, j] == pytest.approx(P.polyval(tau, P.polyder(c)), abs=1e-12)
            assert ddq[row, j] == pytest.approx(P.polyval(tau, P.polyder(c, 2)), abs=1e-11)


def test_derivatives_are_finite_differences_of_position():
    rng = np.random.default_rng(2)
    tr = random_trajectory(rng, d=7)
    h = 1e-5
    t = np.concatenate([np.linspace(a + 10 * h, b - 10 * h, 40)
                        for a, b in zip(tr.breaks[:-1], tr.breaks[1:])])
    q, dq, ddq = tr.evaluate(t)
    qp, dqp, _ = tr.evaluate(t + h)
    qm, dqm, _ = tr.evaluate(t - h)
    scale = np.abs(tr.coefficients).max() * 50
    assert np.abs((qp - qm) / (2 * h) - dq).max() < 1e-7 * scale
    assert np.abs((dqp - dqm) / (2 * h) - ddq).max() < 1e-7 * scale
    assert np.abs((qp - 2 * q + qm) / h**2 - ddq).max() < 1e-3 * scale


def test_holds_its_ends_at_rest_outside_the_breaks():
    rng = np.random.default_rng(3)
    tr = random_trajectory(rng, start=1.0)
    q, dq, ddq = tr.evaluate([0.0, 0.999, tr.breaks[-1] + 1e-9, 100.0])
    np.testing.assert_array_equal(q[0], tr.coefficients[0, :, 0])
    np.testing.assert_array_equal(q[1], tr.coefficients[0, :, 0])
    np.testing.assert_allclose(q[2:], [tr.end, tr.end], rtol=0, atol=1e-13)
    assert not dq.any() and not ddq.any()
    # at the last break itself the last polynomial (its derivative, not zero)
    _, dq_end, _ = tr.evaluate(tr.breaks[-1])
    c = tr.coefficients[-1, 0]
    assert dq_end[0, 0] == pytest.approx(P.polyval(tr.breaks[-1] - tr.breaks[-2], P.polyder(c)))


def test_evaluate_scalar_and_bad_times():
    rng = np.random.default_rng(4)
    tr = random_trajectory(rng)
    q, _, _ = tr.evaluate(0.3)
    assert q.shape == (1, 3)
    with pytest.raises(ValueError, match="finite"):
        tr.evaluate([0.0, np.nan])
    with pytest.raises(ValueError, match="1-D"):
        tr.evaluate(np.zeros((2, 2)))


def test_from_ppoly_matches_scipy():
    rng = np.random.default_rng(5)
    x = np.array([0.2, 0.7, 1.1, 2.0])
    pp = PPoly(rng.normal(size=(6, 3, 2)), x)
    tr = JointTrajectory.from_ppoly(pp.x, pp.c)
    assert (tr.segments, tr.n_joints, tr.degree) == (3, 2, 5)
    assert tr.breaks[0] == 0.2
    t = rng.uniform(0.2, 2.0, 300)
    for order, got in enumerate(tr.evaluate(t)):
        np.testing.assert_allclose(got, pp(t, order), rtol=1e-12, atol=1e-12)
    one = JointTrajectory.from_ppoly(x, pp.c[:, :, 0])  # 2-D c: one joint
    np.testing.assert_allclose(one.evaluate(t)[0][:, 0], pp(t)[:, 0], rtol=1e-12, atol=1e-12)
    with pytest.raises(ValueError, match=r"shape \(k \+ 1, m, n\)"):
        JointTrajectory.from_ppoly(x, np.zeros(3))


# -- composition ----------------------------------------------------------------------

def test_then_shifts_the_second_after_a_dwell():
    rng = np.random.default_rng(6)
    a = random_trajectory(rng, m=2, n=2, d=3)
    c = rng.normal(size=(3, 2, 6))
    c[0, :, 0] = a.end
    b = JointTrajectory(breaks=[5.0, 5.5, 6.0, 7.0], coefficients=c)
    ab = a.then(b, dwell=0.25)
    assert ab.degree == 5 and ab.segments == 2 + 1 + 3
    assert ab.duration == pytest.approx(a.duration + 0.25 + b.duration, rel=1e-14)
    t = rng.uniform(0, a.duration, 50)
    for x, y in zip(ab.evaluate(t), a.evaluate(t), strict=True):
        np.testing.assert_allclose(x, y, rtol=1e-12, atol=1e-12)
    t = rng.uniform(0, b.duration, 50)
    for x, y in zip(ab.evaluate(a.duration + 0.25 + t), b.evaluate(5.0 + t), strict=True):
        np.testing.assert_allclose(x, y, rtol=1e-10, atol=1e-10)
    q, dq, _ = ab.evaluate([a.duration + 0.1])
    np.testing.assert_allclose(q[0], a.end, rtol=0, atol=1e-12)
    assert not dq.any()


def test_then_refuses_a_jump_and_other_joint_counts():
    rng = np.random.default_rng(7)
    a = random_trajectory(rng, n=2)
    b = JointTrajectory(breaks=[0.0, 1.0], coefficients=np.zeros((1, 2, 1)))
    with pytest.raises(ValueError, match=r"other must start where this trajectory ends: joint \d"):
        a.then(b)
    with pytest.raises(ValueError, match="other has 3 joints, this trajectory 2"):
        a.then(random_trajectory(rng, n=3))
    with pytest.raises(ValueError, match="dwell must be a finite number >= 0"):
        a.then(a, dwell=-1.0)


def test_hold_appends_a_constant_segment():
    rng = np.random.default_rng(8)
    a = random_trajectory(rng)
    held = a.hold(2.0)
    assert held.segments == a.segments + 1 and held.degree == a.degree
    assert held.duration == pytest.approx(a.duration + 2.0)
    q, dq, ddq = held.evaluate(np.linspace(a.breaks[-1] + 1e-9, held.breaks[-1], 5))
    np.testing.assert_allclose(q, np.tile(a.end, (5, 1)), rtol=0, atol=1e-12)
    assert not dq.any() and not ddq.any()
    with pytest.raises(ValueError, match="hold duration must be a finite number > 0"):
        a.hold(0.0)


def test_repeated_runs_the_cycle_back_to_back():
    rng = np.random.default_rng(9)
    tr = cyclic(rng)
    three = tr.repeated(3)
    assert three.segments == 9 and three.duration == pytest.approx(3 * tr.duration)
    t = rng.uniform(0, tr.duration, 100)
    for k in range(3):
        for x, y in zip(three.evaluate(k * tr.duration + t), tr.evaluate(t), strict=True):
            np.testing.assert_allclose(x, y, rtol=1e-9, atol=1e-9)
    assert tr.repeated(1).segments == tr.segments


def test_repeated_names_the_mismatch():
    rng = np.random.default_rng(10)
    c = np.zeros((1, 2, 2))
    c[0, :, 0] = [0.0, 1.0]
    c[0, 1, 1] = 0.5  # joint 2 moves from 1.0 to 1.5
    tr = JointTrajectory(breaks=[0.0, 1.0], coefficients=c)
    with pytest.raises(ValueError, match=r"must end where it starts: joint 2 ends at 1.5 and starts "
                                         r"at 1.0"):
        tr.repeated(2)
    with pytest.raises(ValueError, match="cycles must be an integer >= 1"):
        cyclic(rng).repeated(0)


@pytest.mark.parametrize("degree", [0, 1, 2, 3, 6])
def test_the_compiled_reference_evaluates_as_evaluate(degree):
    """The loop's reference kernel (`smcarm.control.references.piecewise_reference`,
    bisection and Horner) and `JointTrajectory.evaluate` (numpy) are two evaluations
    of one layout: they agree inside, on the breaks and at rest outside."""
    from smcarm.control.references import Trajectory
    rng = np.random.default_rng(degree)
    tr = random_trajectory(rng, m=7, n=3, d=degree, start=0.0)
    t = np.concatenate([[-0.5, 0.0], tr.breaks, rng.uniform(0.0, tr.duration, 200),
                        [tr.duration, tr.duration + 0.3]])
    compiled = Trajectory(trajectory=tr).evaluate(t, n=3)
    q, dq, ddq = tr.evaluate(t)
    np.testing.assert_allclose(compiled, np.hstack([q, dq, ddq]), rtol=1e-12, atol=1e-12)
