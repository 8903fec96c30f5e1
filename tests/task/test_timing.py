"""The makers of joint trajectories: TOPP-RA, Ruckig, quintics and recorded CSV files,
each checked against its own source (toppra's and ruckig's evaluation, the analytic
quintic, the polynomial a CSV was written from)."""

from __future__ import annotations

import numpy as np
import pytest

from smcarm import Arm
from smcarm.task.timing import from_csv, jerk_limited, quintic, time_optimal
from smcarm.task.trajectory import JointTrajectory

# a pick-and-place-like UR5 path (rad) and the UR5's joint speed limits (rad/s)
UR5_WAYPOINTS = np.array([[0.0, -1.2, 1.0, -1.4, -1.57, 0.0],
                          [0.8, -1.0, 1.3, -1.8, -1.2, 0.5],
                          [1.5, -1.6, 0.7, -0.9, -1.57, 1.2],
                          [2.0, -1.2, 1.2, -1.5, -1.0, 0.3]])
UR5_VELOCITY = np.array([3.15, 3.15, 3.15, 3.2, 3.2, 3.2])
UR5_ACCELERATION = np.array([8.0, 8.0, 8.0, 12.0, 12.0, 12.0])
# below what the velocity- and acceleration-limited motion needs (about 23, 75, 28,
# 1.8, 2.0, 0.37 N m) and above gravity on the path (0, 40, 16, 0.17, 0, 0 N m)
UR5_TORQUE = np.array([13.5, 52.0, 20.6, 1.1, 1.25, 0.22])
PLANAR_WAYPOINTS = np.array([[0.0, 0.0], [0.6, 0.9], [1.2, 0.3], [0.4, -0.5]])
PLANAR_VELOCITY, PLANAR_ACCELERATION = np.array([2.0, 3.0]), np.array([5.0, 9.0])
DENSE = 20_000
TOL = 1e-3  # the acceptance: the limits hold within 0.1 % on a dense grid


@pytest.fixture(scope="module")
def ur5() -> Arm:
    return Arm(robot="ur5")


def chord_path(waypoints):
    """toppra's own path as time_optimal documents it: a not-a-knot cubic spline over
    the cumulative joint-space chord length."""
    import toppra

    knots = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(waypoints, axis=0), axis=1))])
    return toppra.SplineInterpolator(knots, waypoints, bc_type="not-a-knot"), knots


def toppra_reference(waypoints, velocity, acceleration, torque=None, arm=None):
    """toppra's own ConstAccel trajectory on toppra's proposed grid plus the knots, and
    that grid."""
    import toppra
    import toppra.algorithm as algo
    import toppra.constraint as con

    path, knots = chord_path(waypoints)
    grid = np.union1d(toppra.interpolator.propose_gridpoints(path, max_err_threshold=1e-4), knots)
    constraints = [con.JointVelocityConstraint(velocity), con.JointAccelerationConstraint(acceleration)]
    if torque is not None:
        constraints.append(con.JointTorqueConstraint(
            arm.inverse_dynamics, np.column_stack([-torque, torque]), np.zeros(len(torque)),
            discretization_scheme=con.DiscretizationType.Interpolation))
    instance = algo.TOPPRA(constraints, path, gridpoints=grid, parametrizer="ParametrizeConstAccel")
    return instance.compute_trajectory(0.0, 0.0), grid


def peak_ratios(tr: JointTrajectory, velocity, acceleration, torque=None, arm=None):
    """max over the dense grid and the joints of |dq| / limit, |ddq| / limit and
    |tau| / limit."""
    t = np.linspace(0.0, tr.duration, DENSE)
    q, dq, ddq = tr.evaluate(t)
    ratios = [np.max(np.abs(dq) / velocity), np.max(np.abs(ddq) / acceleration)]
    if torque is not None:
        tau = np.array([arm.inverse_dynamics(*x) for x in zip(q, dq, ddq, strict=True)])
        ratios.append(np.max(np.abs(tau) / torque))
    return ratios


# -- time_optimal ---------------------------------------------------------------------

@pytest.mark.parametrize("case", ["ur5", "ur5-torque", "planar"])
def test_time_optimal_is_toppras_trajectory_exactly(case, ur5):
    if case == "planar":
        args = (PLANAR_WAYPOINTS, PLANAR_VELOCITY, PLANAR_ACCELERATION)
        torque = None
    else:
        args = (UR5_WAYPOINTS, UR5_VELOCITY, UR5_ACCELERATION)
        torque = UR5_TORQUE if case == "ur5-torque" else None
    ref, grid = toppra_reference(*args, torque=torque, arm=ur5)
    tr = time_optimal(args[0], velocity=args[1], acceleration=args[2], torque=torque, arm=ur5,
                      gridpoints=grid)
    assert tr.degree == 6 and tr.segments == grid.size - 1 and tr.breaks[0] == 0.0
    assert tr.duration == pytest.approx(ref.duration, rel=1e-13)
    t = np.linspace(0.0, ref.duration, 5000)
    for order, got in enumerate(tr.evaluate(t)):
        np.testing.assert_allclose(got, ref(t, order), rtol=0, atol=1e-9)


@pytest.mark.parametrize("case", ["ur5", "planar"])
def test_time_optimal_limits_hold_and_are_reached(case):
    waypoints, velocity, acceleration = ((UR5_WAYPOINTS, UR5_VELOCITY, UR5_ACCELERATION)
                                         if case == "ur5" else
                                         (PLANAR_WAYPOINTS, PLANAR_VELOCITY, PLANAR_ACCELERATION))
    tr = time_optimal(waypoints, velocity=velocity, acceleration=acceleration)
    ratios = peak_ratios(tr, velocity, acceleration)
    assert max(ratios) <= 1 + TOL, ratios
    assert max(ratios) >= 1 - TOL, ratios  # time-optimal: some limit is active
    # rest to rest, through every waypoint (each is a gridpoint: at a break)
    q, dq, ddq = tr.evaluate(tr.breaks)
    np.testing.assert_allclose(q[[0, -1]], waypoints[[0, -1]], rtol=0, atol=1e-12)
    assert np.abs(dq[[0, -1]]).max() < 1e-12
    for w in waypoints:
        assert np.abs(q - w).max(axis=1).min() < 1e-12


def test_time_optimal_torque_limit_holds_and_is_active(ur5):
    tr = time_optimal(UR5_WAYPOINTS, velocity=UR5_VELOCITY, acceleration=UR5_ACCELERATION,
                      torque=UR5_TORQUE, arm=ur5)
    v, a, tau = peak_ratios(tr, UR5_VELOCITY, UR5_ACCELERATION, UR5_TORQUE, ur5)
    assert max(v, a, tau) <= 1 + TOL, (v, a, tau)
    assert tau >= 1 - TOL and v < 0.95 and a < 0.95, (v, a, tau)  # the torque limit binds
    free = time_optimal(UR5_WAYPOINTS, velocity=UR5_VELOCITY, acceleration=UR5_ACCELERATION)
    assert tr.duration > 1.2 * free.duration


def test_a_coarse_grid_breaks_the_limits():
    """Between gridpoints the limits are not enforced: 20 intervals exceed them by more
    than 0.1 % (the check above can fail)."""
    tr = time_optimal(UR5_WAYPOINTS, velocity=UR5_VELOCITY, acceleration=UR5_ACCELERATION,
                      gridpoints=20)
    assert tr.segments == 20
    assert max(peak_ratios(tr, UR5_VELOCITY, UR5_ACCELERATION)) > 1 + TOL


def test_time_optimal_infeasible_torque(ur5):
    torque = UR5_TORQUE.copy()
    torque[1] = 10.0  # below the ~40 N m gravity torque at the shoulder
    with pytest.raises(ValueError, match="limits make the path infeasible: TOPP-RA found no "
                                         "parameterisation"):
        time_optimal(UR5_WAYPOINTS, velocity=UR5_VELOCITY, acceleration=UR5_ACCELERATION,
                     torque=torque, arm=ur5)


@pytest.mark.parametrize("kwargs, match", [
    (dict(waypoints=[[0.0, 1.0]]), r"k >= 2 waypoints, got shape \(1, 2\)"),
    (dict(waypoints=[0.0, 1.0]), r"shape \(k, n\)"),
    (dict(waypoints=[[0.0, 0.0], [1.0, np.nan]]), "waypoint 1 is not finite"),
    (dict(waypoints=[[0.0, 0.0], [1.0, 1.0], [1.0, 1.0]]), "waypoints 1 and 2 are identical"),
    (dict(velocity=0.0), "velocity must be finite numbers > 0"),
    (dict(acceleration=[1.0, np.inf]), "acceleration must be finite numbers > 0"),
    (dict(velocity=[1.0, 2.0, 3.0]), r"velocity must be a number or 2 numbers \(one per joint\)"),
    (dict(torque=5.0), "a torque limit needs the arm"),
    (dict(torque=5.0, arm="ur5"), "the arm has 6 joints, the waypoints 2"),
    (dict(gridpoints=0), "gridpoints must be a number of intervals >= 1"),
    (dict(gridpoints=[0.0, 0.5]), "gridpoints must run from 0 to the path length"),
    (dict(gridpoints=[0.0, 0.5, 0.4, 1.0]), "gridpoints must be an increasing"),
])
def test_time_optimal_bad_input(kwargs, match, ur5):
    args = dict(waypoints=[[0.0, 0.0], [1.0, 1.0]], velocity=1.0, acceleration=1.0)
    args.update(kwargs)
    if args.get("arm") == "ur5":
        args["arm"] = ur5
    with pytest.raises(ValueError, match=match):
        time_optimal(args.pop("waypoints"), **args)


# -- jerk_limited ---------------------------------------------------------------------

JERK_WAYPOINTS = np.array([[0.0, 0.5, -1.0], [1.2, 0.5, -0.2], [0.3, -0.7, 0.4], [0.3, 0.1, 0.4]])
JERK_LIMITS = dict(velocity=[1.0, 1.5, 2.0], acceleration=[3.0, 4.0, 2.5], jerk=[20.0, 30.0, 15.0])


def ruckig_moves(waypoints, limits):
    """ruckig's own trajectory of each move, rest to rest."""
    import ruckig

    n = waypoints.shape[1]
    otg, moves = ruckig.Ruckig(n), []
    for a, b in zip(waypoints[:-1], waypoints[1:], strict=True):
        inp = ruckig.InputParameter(n)
        inp.current_position, inp.target_position = a.tolist(), b.tolist()
        inp.max_velocity = limits["velocity"]
        inp.max_acceleration = limits["acceleration"]
        inp.max_jerk = limits["jerk"]
        trajectory = ruckig.Trajectory(n)
        otg.calculate(inp, trajectory)
        moves.append(trajectory)
    return moves


def test_jerk_limited_is_ruckigs_trajectory_exactly():
    tr = jerk_limited(JERK_WAYPOINTS, **JERK_LIMITS)
    assert tr.degree == 3 and tr.breaks[0] == 0.0
    start = 0.0
    for move in ruckig_moves(JERK_WAYPOINTS, JERK_LIMITS):
        t = np.linspace(0.0, move.duration, 3000)
        want = np.array([move.at_time(x)[:3] for x in t])  # (N, 3, n)
        got = tr.evaluate(start + t)
        for order in range(3):
            np.testing.assert_allclose(got[order], want[:, order], rtol=0, atol=1e-9)
        start += move.duration
    assert tr.duration == pytest.approx(start, rel=1e-14)


def test_jerk_limited_limits_hold_and_it_stops_at_each_waypoint():
    tr = jerk_limited(JERK_WAYPOINTS, **JERK_LIMITS)
    t = np.linspace(0.0, tr.duration, DENSE)
    _, dq, ddq = tr.evaluate(t)
    jerk = 6 * tr.coefficients[:, :, 3]
    for got, name in ((dq, "velocity"), (ddq, "acceleration"), (jerk, "jerk")):
        ratio = np.max(np.abs(got) / JERK_LIMITS[name])
        assert 1 - TOL <= ratio <= 1 + 1e-9, (name, ratio)
    stops = np.cumsum([0.0] + [m.duration for m in ruckig_moves(JERK_WAYPOINTS, JERK_LIMITS)])
    q, dq, ddq = tr.evaluate(stops)
    np.testing.assert_allclose(q, JERK_WAYPOINTS, rtol=0, atol=1e-12)
    assert np.abs(dq).max() < 1e-12 and np.abs(ddq).max() < 1e-12


def test_jerk_limited_bad_input():
    with pytest.raises(ValueError, match="waypoints 0 and 1 are identical"):
        jerk_limited([[0.0], [0.0]], velocity=1, acceleration=1, jerk=1)
    with pytest.raises(ValueError, match="jerk must be finite numbers > 0"):
        jerk_limited([[0.0], [1.0]], velocity=1, acceleration=1, jerk=-1)


# -- quintic --------------------------------------------------------------------------

def test_quintic_is_the_analytic_quintic():
    waypoints = np.array([[0.0, 1.0], [1.0, -0.5], [1.0, -0.5], [-0.3, 0.2]])
    durations = np.array([2.0, 0.5, 1.5])
    tr = quintic(waypoints, durations)
    assert (tr.degree, tr.segments, tr.duration) == (5, 3, 4.0)
    starts = np.concatenate([[0.0], np.cumsum(durations)])
    for i, T in enumerate(durations):
        s = np.linspace(0.0, 1.0, 101)
        d = waypoints[i + 1] - waypoints[i]
        q, dq, ddq = tr.evaluate(starts[i] + s * T)
        s = s[:, None]
        np.testing.assert_allclose(q, waypoints[i] + d * (10 * s**3 - 15 * s**4 + 6 * s**5), atol=1e-12)
        np.testing.assert_allclose(dq, d * (30 * s**2 - 60 * s**3 + 30 * s**4) / T, atol=1e-11)
        np.testing.assert_allclose(ddq, d * (60 * s - 180 * s**2 + 120 * s**3) / T**2, atol=1e-10)
    # finite differences of evaluate against its derivatives (away from the breaks,
    # where the jerk jumps)
    h, t = 1e-5, np.linspace(0.1, 3.9, 77)
    t = t[np.abs(t[:, None] - starts[None, :]).min(axis=1) > 10 * h]
    qp, dqp, _ = tr.evaluate(t + h)
    qm, dqm, _ = tr.evaluate(t - h)
    _, dq, ddq = tr.evaluate(t)
    np.testing.assert_allclose((qp - qm) / (2 * h), dq, atol=1e-8)
    np.testing.assert_allclose((dqp - dqm) / (2 * h), ddq, atol=1e-7)


def test_quintic_one_duration_for_all_and_bad_durations():
    tr = quintic([[0.0], [1.0], [2.0]], 0.5)
    np.testing.assert_array_equal(tr.breaks, [0.0, 0.5, 1.0])
    with pytest.raises(ValueError, match=r"durations must be a number or 2 numbers \(one per move\)"):
        quintic([[0.0], [1.0], [2.0]], [1.0, 1.0, 1.0])
    with pytest.raises(ValueError, match="durations must be finite numbers > 0"):
        quintic([[0.0], [1.0], [2.0]], [1.0, 0.0])


# -- from_csv -------------------------------------------------------------------------

NAMES = ("shoulder", "elbow")
# the recorded polynomial: q_j(t) = sum_k POLY[j, k] t^k (degree 5)
POLY = np.array([[0.1, -0.4, 0.3, 0.2, -0.05, 0.01], [-0.2, 0.5, -0.1, 0.07, 0.02, -0.004]])
P = np.polynomial.polynomial


def truth(t, degree=5):
    c = POLY[:, :degree + 1]
    return [np.stack([P.polyval(t, P.polyder(cj, order)) for cj in c], axis=1) for order in range(3)]


def write_csv(path, t, columns: dict, fmt=repr):
    names = ["t", *columns]
    lines = [",".join(names)]
    for i, ti in enumerate(t):
        lines.append(",".join([fmt(float(ti))] + [fmt(float(v[i])) for v in columns.values()]))
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.mark.parametrize("given, degree, names", [
    ("q dq ddq", 5, "joint"), ("q dq ddq", 5, "index"),
    ("q dq", 3, "joint"), ("q dq", 3, "index"),
    ("q", 3, "joint"), ("q", 3, "index"),
])
def test_csv_round_trip_reproduces_the_polynomial(tmp_path, given, degree, names):
    """Each interpolation reproduces a polynomial of its own degree exactly: quintic
    Hermite a quintic, cubic Hermite and the not-a-knot spline a cubic."""
    t = 0.3 + np.sort(np.random.default_rng(0).uniform(0.0, 2.0, 25))  # not at 0: shifted
    t[0] = 0.3
    q, dq, ddq = truth(t, degree)
    cols = {}
    for j, name in enumerate(NAMES):
        key = name if names == "joint" else f"q{j + 1}"
        cols[key] = q[:, j]
    for prefix, x in (("dq", dq), ("ddq", ddq)):
        if prefix in given.split():
            for j, name in enumerate(NAMES):
                cols[f"{prefix}_{name}" if names == "joint" else f"{prefix}{j + 1}"] = x[:, j]
    tr = from_csv(write_csv(tmp_path / "rec.csv", t, cols), NAMES)
    assert tr.degree == degree and tr.segments == t.size - 1 and tr.breaks[0] == 0.0
    np.testing.assert_allclose(tr.breaks, t - 0.3, rtol=0, atol=1e-15)
    s = np.linspace(0.0, t[-1] - 0.3, 3001)
    for got, want in zip(tr.evaluate(s), truth(s + 0.3, degree), strict=True):
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)


def test_csv_cubic_spline_is_not_a_knot(tmp_path):
    """q only from a recording not at rest: the end velocity is the motion's, not 0."""
    from scipy.interpolate import CubicSpline

    t = np.linspace(0.0, 1.0, 11)
    q = np.column_stack([np.sin(3 * t), np.cos(2 * t)])
    tr = from_csv(write_csv(tmp_path / "r.csv", t, dict(zip(NAMES, q.T, strict=True))), NAMES)
    ref = CubicSpline(t, q, bc_type="not-a-knot")
    s = np.linspace(0, 1, 501)
    for order, got in enumerate(tr.evaluate(s)):
        np.testing.assert_allclose(got, ref(s, order), rtol=0, atol=1e-12)
    assert tr.evaluate(0.0)[1][0, 0] == pytest.approx(3.0, rel=1e-2)


def test_csv_rate_snaps_rounded_times_to_the_grid(tmp_path):
    t = 5.0 + np.arange(200) / 1000.0
    q = truth(t, 3)[0]
    path = write_csv(tmp_path / "r.csv", t, dict(zip(NAMES, q.T, strict=True)), fmt=lambda x: f"{x:.4f}")
    tr = from_csv(path, NAMES, rate=1000.0)
    np.testing.assert_array_equal(tr.breaks, np.arange(200) / 1000.0)


def test_csv_ignores_other_columns_and_blank_lines(tmp_path):
    path = tmp_path / "r.csv"
    path.write_text("t, shoulder ,note,elbow\n0,0,start,1\n\n1,1,,2\n")
    tr = from_csv(path, NAMES)
    np.testing.assert_allclose(tr.evaluate([0.5])[0], [[0.5, 1.5]])


CSV_ERRORS = [
    ("t,q1\n0,0\n1,1\n", r"r.csv: missing joint position column\(s\) q2 \(expected shoulder .. elbow "
                         r"or q1 .. q2\); the header has: t, q1"),
    ("time,shoulder,elbow\n0,0,0\n1,1,1\n", r"r.csv: no column 't' .*the header has: time, shoulder"),
    ("t,shoulder,elbow\n0,0,0\n1,abc,1\n", r"r.csv:3: column 'shoulder' holds 'abc', not a number"),
    ("t,shoulder,elbow\n0,0,0\n1,__import__('os'),1\n", r"r.csv:3: column 'shoulder' holds "),
    ("t,shoulder,elbow\n0,0,nan\n1,1,1\n", r"r.csv:2: column 'elbow' is 'nan'; values must be finite"),
    ("t,shoulder,elbow\n0,0,0\n1,1,-inf\n", r"r.csv:3: column 'elbow' is '-inf'"),
    ("t,shoulder,elbow\n0,0,0\n", r"r.csv: 1 data row\(s\); a trajectory needs at least 2"),
    ("t,shoulder,elbow\n", r"r.csv: 0 data row\(s\)"),
    ("", r"r.csv: empty file"),
    ("t,shoulder,elbow\n0,0,0\n1,1,1\n1,2,2\n", r"r.csv:4: t = 1.0 is not after the previous row's "
                                                r"t = 1.0"),
    ("t,shoulder,elbow\n0,0,0\n\n2,1,1\n1,2,2\n", r"r.csv:5: t = 1.0 is not after"),
    ("t,shoulder,elbow\n0,0,0\n1,1\n", r"r.csv:3: 2 cells, the header has 3"),
    ("t,shoulder,elbow,dq_shoulder\n0,0,0,0\n1,1,1,0\n",
     r"missing joint velocity column\(s\) dq_elbow"),
    ("t,shoulder,elbow,ddq1,ddq2\n0,0,0,0,0\n1,1,1,0,0\n", "acceleration columns .* need velocity"),
    ("t,shoulder,elbow,elbow\n0,0,0,0\n1,1,1,1\n", r"r.csv:1: column\(s\) elbow appear more than once"),
]


@pytest.mark.parametrize("text, match", CSV_ERRORS)
def test_csv_errors(tmp_path, text, match):
    path = tmp_path / "r.csv"
    path.write_text(text)
    with pytest.raises(ValueError, match=match):
        from_csv(path, NAMES)


def test_csv_off_the_rate_grid(tmp_path):
    path = tmp_path / "r.csv"
    path.write_text("t,q1,q2\n0.000,0,0\n0.001,0,0\n0.003,0,0\n0.004,0,0\n")
    with pytest.raises(ValueError, match=r"r.csv:4: t = 0.003 is off the 1/rate = 0.001 s grid "
                                         r"\(interval from the previous row 0.002 s\)"):
        from_csv(path, NAMES, rate=1000)
    with pytest.raises(ValueError, match="rate must be a finite number > 0"):
        from_csv(path, NAMES, rate=0)


def test_csv_unreadable(tmp_path):
    with pytest.raises(ValueError, match="cannot read trajectory file .*nope.csv: No such file"):
        from_csv(tmp_path / "nope.csv", NAMES)
    with pytest.raises(ValueError, match="cannot read trajectory file"):
        from_csv(tmp_path, NAMES)  # a directory
    binary = tmp_path / "b.csv"
    binary.write_bytes(b"t,q1\n\xff\xfe\x00\n")
    with pytest.raises(ValueError, match="not UTF-8 text"):
        from_csv(binary, ["a"])
    with pytest.raises(ValueError, match="joint_names must be a sequence of names"):
        from_csv(binary, "a")
