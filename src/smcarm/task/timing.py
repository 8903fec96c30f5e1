"""Joint trajectories through joint waypoints, as exact piecewise polynomials.

Four makers of a `JointTrajectory`:

* `time_optimal`: the fastest motion along a smooth path through the waypoints under
  joint velocity, acceleration and (optionally) torque limits (TOPP-RA);
* `jerk_limited`: a stop at every waypoint, each move the fastest under velocity,
  acceleration and jerk limits, joints synchronised (Ruckig);
* `quintic`: a stop at every waypoint, each move a quintic of a given duration;
* `from_csv`: a recorded trajectory.

toppra and ruckig are imported by the function that needs them.
"""

from __future__ import annotations

import csv
import functools
import math

import numpy as np

from smcarm.task.trajectory import JointTrajectory

# waypoints closer than this (Euclidean, rad or m) count as identical
SAME_POINT = 1e-9
# time_optimal's default grid (see its Notes): on each cubic piece of the path,
# intervals of at most GRID_STEP and with 0.5 max|q''(s)| h² <= GRID_DEVIATION
GRID_DEVIATION = 5e-5
GRID_STEP = 0.02
# jerk_limited: phase boundaries of different joints closer than this (s) are one break
MERGE = 1e-12


def time_optimal(waypoints, *, velocity, acceleration, torque=None, arm=None,
                 gridpoints=None) -> JointTrajectory:
    """The time-optimal rest-to-rest motion along a spline through the waypoints.

    The geometric path is the cubic spline q(s) through the waypoints (toppra's
    `SplineInterpolator`, scipy's ``CubicSpline`` with the 'not-a-knot' end condition)
    over the cumulative joint-space chord length s (rad, or m for prismatic joints).
    'not-a-knot' (the first two and the last two pieces are one cubic each) leaves the
    end slopes free: the path is C² and its tangent q'(s) at the first and last
    waypoint is the neighbouring cubic's, nonzero (for two waypoints the path is the
    straight line, for three one parabola in s); 'clamped' would set q'(s) = 0 at
    the ends, where the path then has no speed to parameterise, and 'natural'
    (q''(s) = 0) bends the end pieces to suit the spline rather than the waypoints.
    The intermediate waypoints are passed through without stopping. TOPP-RA
    (``toppra.algorithm.TOPPRA``, seidel solver, interpolation discretisation of
    the acceleration and torque constraints) finds the fastest path velocity
    profile, zero at both ends, and the output is toppra's "ParametrizeConstAccel":
    on each gridpoint interval the path acceleration is constant, so s(t) is
    quadratic in t and q(t) = q(s(t)) a sextic, stored exactly (degree 6).

    Parameters
    ----------
    waypoints : array_like, shape (k, n)
        Joint waypoints, k >= 2, no two consecutive ones identical.
    velocity, acceleration : float or array_like, shape (n,)
        Symmetric joint limits |dq| <= velocity, |ddq| <= acceleration (> 0).
    torque : float or array_like, shape (n,), optional
        |tau| <= torque with tau = ``arm.inverse_dynamics(q, dq, ddq)`` (rigid body,
        no friction); needs ``arm``.
    arm : smcarm.Arm, optional
        The arm whose inverse dynamics the torque limit applies to (unused without
        ``torque``).
    gridpoints : int or array_like, optional
        The TOPP-RA grid: a number of intervals (spread over the spline's cubic
        pieces in proportion to their length, at least one each), or the path
        positions themselves (0 to the path length, increasing). The spline's knots
        are always added, so each interval lies in one cubic. Default: fine enough
        for the limits to hold within 0.1 % between gridpoints (see Notes).

    Returns
    -------
    JointTrajectory
        Degree 6, one segment per gridpoint interval, breaks from 0; its duration is
        toppra's ``compute_trajectory().duration`` for the same path, grid and limits.

    Raises
    ------
    ValueError
        On bad inputs, and when TOPP-RA finds no parameterisation (limits too tight,
        e.g. a torque limit below the gravity torque somewhere on the path).

    Notes
    -----
    The limits hold at the gridpoints; between them they are not enforced and are
    exceeded by O(h²) (h the interval length). The default grid bounds h on each
    cubic piece by 0.02 and by 0.5 max|q''(s)| h² <= 5e-5 (q'' is linear on a piece,
    so its maximum is at a knot): on the tests' paths (a 4-waypoint UR5 path, with
    and without binding torque limits, and a 4-waypoint 2-joint path) that is about
    500 intervals, and the largest |dq|, |ddq|, |tau| on a 20 000-point time grid
    exceed the limits by less than 5e-5 (relative); 80 uniform intervals already
    keep them within 0.1 %, 40 do not. On 90 random paths (2 and 6 joints, 3 to 10
    waypoints, joint ranges +-0.5 to +-3 rad) the excess stayed below 2.5e-4. The
    UR5 plan takes ~10 ms (~26 ms with torque limits) once toppra is imported
    (benchmarks/bench_task_planning.py).
    """
    import toppra
    import toppra.algorithm as algo
    import toppra.constraint as con

    q = _waypoints(waypoints, "time_optimal")
    n = q.shape[1]
    vmax = _limits("velocity", velocity, n)
    amax = _limits("acceleration", acceleration, n)
    knots = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(q, axis=0), axis=1))])
    path = toppra.SplineInterpolator(knots, q, bc_type="not-a-knot")
    grid = _gridpoints(knots, path(knots, 2), gridpoints)
    interpolation = con.DiscretizationType.Interpolation
    constraints = [con.JointVelocityConstraint(vmax),
                   con.JointAccelerationConstraint(amax, discretization_scheme=interpolation)]
    if torque is not None:
        if arm is None:
            raise ValueError("time_optimal: a torque limit needs the arm (arm=smcarm.Arm(...))")
        if arm.n_joints != n:
            raise ValueError(f"time_optimal: the arm has {arm.n_joints} joints, the waypoints {n}")
        tmax = _limits("torque", torque, n)
        constraints.append(con.JointTorqueConstraint(
            arm.inverse_dynamics, np.column_stack([-tmax, tmax]), np.zeros(n),
            discretization_scheme=interpolation))
    instance = algo.TOPPRA(constraints, path, gridpoints=grid, solver_wrapper="seidel",
                           parametrizer="ParametrizeConstAccel")
    if instance.compute_trajectory(0.0, 0.0) is None:
        raise ValueError("limits make the path infeasible: TOPP-RA found no parameterisation "
                         f"({instance.problem_data.return_code.value}); raise the limits or "
                         "move the waypoints")
    return _const_accel(path, grid, np.asarray(instance.problem_data.sd_vec, dtype=float))


def _const_accel(path, ss: np.ndarray, sd: np.ndarray) -> JointTrajectory:
    """q(s(t)) exactly, s(t) quadratic on each interval (toppra's ParametrizeConstAccel).

    On interval i, with path velocity sd[i] at its start and sd[i + 1] at its end, the
    path acceleration is u = (sd[i + 1]² - sd[i]²) / (2 Δs), the duration
    2 Δs / (sd[i] + sd[i + 1]), and s - ss[i] = w(τ) = sd[i] τ + u τ² / 2. The cubic
    q(s) = sum_k b_k (s - ss[i])^k, b_k = q^(k)(ss[i]) / k!, composed with w gives a
    sextic in τ.
    """
    ds = np.diff(ss)
    v = sd[:-1]
    u = 0.5 * (sd[1:] ** 2 - sd[:-1] ** 2) / ds
    dt = 2 * ds / (sd[:-1] + sd[1:])
    s0 = ss[:-1]
    b = [path(s0, 0), path(s0, 1), path(s0, 2) / 2, path.cspl(s0, 3) / 6]  # (m, n) each
    # ascending coefficients in τ of w, w², w³
    zero = np.zeros_like(v)
    w = [np.stack([zero, v, u / 2] + [zero] * 4, axis=1),
         np.stack([zero, zero, v**2, v * u, u**2 / 4] + [zero] * 2, axis=1),
         np.stack([zero, zero, zero, v**3, 1.5 * v**2 * u, 0.75 * v * u**2, u**3 / 8], axis=1)]
    c = np.zeros((ds.size, b[0].shape[1], 7))
    c[:, :, 0] = b[0]
    for bk, wk in zip(b[1:], w, strict=True):
        c += bk[:, :, None] * wk[:, None, :]
    return JointTrajectory(breaks=np.concatenate([[0.0], np.cumsum(dt)]), coefficients=c)


def _gridpoints(knots: np.ndarray, curvature: np.ndarray, gridpoints) -> np.ndarray:
    """The TOPP-RA grid, the knots always included: by default (``gridpoints`` None)
    uniform on each cubic piece with steps h <= GRID_STEP and 0.5 max|q''| h² <=
    GRID_DEVIATION (q'' is linear on a piece: its largest value is at an end;
    ``curvature`` is q''(knots), shape (k, n)); ``gridpoints`` intervals spread over
    the pieces in proportion to their length; or the given path positions."""
    length = knots[-1]
    pieces = np.diff(knots)
    if gridpoints is None:
        kappa = np.abs(curvature).max(axis=1)
        kappa = np.maximum(kappa[:-1], kappa[1:])
        h = np.minimum(GRID_STEP, np.sqrt(2 * GRID_DEVIATION / np.maximum(kappa, 1e-300)))
        counts = np.ceil(pieces / h).astype(int)
    elif np.ndim(gridpoints) == 0:
        if isinstance(gridpoints, bool) or not isinstance(gridpoints, (int, np.integer)) \
                or gridpoints < 1:
            raise ValueError(f"gridpoints must be a number of intervals >= 1 or an array of "
                             f"path positions, got {gridpoints!r}")
        counts = np.maximum(1, np.round(gridpoints * pieces / length).astype(int))
    if gridpoints is None or np.ndim(gridpoints) == 0:
        return np.concatenate([np.linspace(a, b, c + 1)[:-1] for a, b, c in
                               zip(knots[:-1], knots[1:], counts, strict=True)] + [knots[-1:]])
    s = np.asarray(gridpoints, dtype=float)
    if s.ndim != 1 or s.size < 2 or not np.all(np.isfinite(s)) or not np.all(np.diff(s) > 0):
        raise ValueError("gridpoints must be an increasing 1-D array of finite path positions")
    if s[0] != 0.0 or abs(s[-1] - length) > 1e-9 * max(1.0, length):
        raise ValueError(f"gridpoints must run from 0 to the path length {float(length)!r} "
                         f"(the waypoints' cumulative chord length), got {float(s[0])!r} to "
                         f"{float(s[-1])!r}")
    s = s[1:-1]
    near = np.min(np.abs(s[:, None] - knots[None, :]), axis=1) <= 1e-9 * max(1.0, length)
    return np.union1d(s[~near], knots)


def _waypoints(waypoints, who: str, *, distinct: bool = True) -> np.ndarray:
    """Waypoints as a (k, n) float array, k >= 2, finite, consecutive ones distinct."""
    try:
        q = np.array(waypoints, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{who}: waypoints must be a (k, n) array of numbers") from None
    if q.ndim != 2 or q.shape[0] < 2 or q.shape[1] < 1:
        raise ValueError(f"{who}: waypoints must have shape (k, n) with k >= 2 waypoints, "
                         f"got shape {q.shape}")
    if not np.all(np.isfinite(q)):
        i = int(np.argmax(~np.all(np.isfinite(q), axis=1)))
        raise ValueError(f"{who}: waypoint {i} is not finite: {q[i].tolist()}")
    if distinct:
        gaps = np.linalg.norm(np.diff(q, axis=0), axis=1)
        if np.any(gaps <= SAME_POINT):
            i = int(np.argmax(gaps <= SAME_POINT))
            raise ValueError(f"{who}: waypoints {i} and {i + 1} are identical (closer than "
                             f"{SAME_POINT:g}); remove one")
    return q


def _limits(name: str, value, n: int, per: str = "joint") -> np.ndarray:
    """n positive finite numbers (one number is broadcast), e.g. a symmetric limit."""
    try:
        x = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number or {n} numbers, got {value!r}") from None
    if x.ndim == 0:
        x = np.full(n, float(x))
    if x.shape != (n,):
        raise ValueError(f"{name} must be a number or {n} numbers (one per {per}), got shape "
                         f"{x.shape}")
    if not np.all(np.isfinite(x) & (x > 0)):
        raise ValueError(f"{name} must be finite numbers > 0, got {x.tolist()}")
    return x


def jerk_limited(waypoints, *, velocity, acceleration, jerk) -> JointTrajectory:
    """Stop at every waypoint; each move the fastest under jerk limits (Ruckig).

    Each move between consecutive waypoints is Ruckig's time-optimal rest-to-rest
    (zero velocity and acceleration at both ends) motion, the joints synchronised in
    time (they start and arrive together; `ruckig.Synchronization.Time`). Ruckig's
    profiles are piecewise constant in jerk (up to 7 phases a joint), so the result
    is piecewise cubic and stored exactly: a segment starts at every phase boundary
    of any joint, with Ruckig's own position, velocity and acceleration there
    (``Trajectory.at_time``) and the phase's jerk.

    Parameters
    ----------
    waypoints : array_like, shape (k, n)
        Joint waypoints, k >= 2, no two consecutive ones identical.
    velocity, acceleration, jerk : float or array_like, shape (n,)
        Symmetric joint limits (> 0).

    Returns
    -------
    JointTrajectory
        Degree 3, breaks from 0.
    """
    import ruckig

    q = _waypoints(waypoints, "jerk_limited")
    k, n = q.shape
    limits = [_limits(name, x, n) for name, x in
              (("velocity", velocity), ("acceleration", acceleration), ("jerk", jerk))]
    otg = ruckig.Ruckig(n)
    moves = []
    for i in range(k - 1):
        inp = ruckig.InputParameter(n)
        inp.current_position, inp.target_position = q[i].tolist(), q[i + 1].tolist()
        inp.current_velocity = inp.current_acceleration = [0.0] * n
        inp.target_velocity = inp.target_acceleration = [0.0] * n
        inp.max_velocity, inp.max_acceleration, inp.max_jerk = (x.tolist() for x in limits)
        inp.synchronization = ruckig.Synchronization.Time
        trajectory = ruckig.Trajectory(n)
        result = otg.calculate(inp, trajectory)
        if result not in (ruckig.Result.Working, ruckig.Result.Finished):
            raise ValueError(f"jerk_limited: Ruckig found no trajectory from waypoint {i} to "
                             f"{i + 1} ({result.name})")
        moves.append(_ruckig_segments(trajectory, n))
    return functools.reduce(JointTrajectory.then, moves)


def _ruckig_segments(trajectory, n: int) -> JointTrajectory:
    """One Ruckig trajectory as cubic segments between its joints' phase boundaries."""
    profiles = [trajectory.profiles[0][j] for j in range(n)]  # one section: no waypoints
    ends, jerks = [], []
    for p in profiles:
        if p.brake.duration != 0.0 or p.accel.duration != 0.0:
            raise RuntimeError("jerk_limited: Ruckig planned a brake phase for a move from rest")
        ends.append(np.cumsum(p.t))
        jerks.append(np.asarray(p.j, dtype=float))
    # the joints' phase boundaries (each joint's last is the duration, up to rounding);
    # ones closer than MERGE s to the previous boundary are the same
    duration = trajectory.duration
    inner = np.unique(np.concatenate(ends))
    inner = inner[(inner > MERGE) & (inner < duration - MERGE)]
    keep = np.concatenate([[True], np.diff(inner) > MERGE])
    breaks = np.concatenate([[0.0], inner[keep], [duration]])
    mid = 0.5 * (breaks[:-1] + breaks[1:])
    c = np.zeros((breaks.size - 1, n, 4))
    for i, t in enumerate(breaks[:-1]):
        c[i, :, :3] = np.array(trajectory.at_time(float(t))[:3]).T * (1.0, 1.0, 0.5)
    for j in range(n):
        phase = np.minimum(np.searchsorted(ends[j], mid, side="right"), 6)
        c[:, j, 3] = jerks[j][phase] / 6
    return JointTrajectory(breaks=breaks, coefficients=c)


def quintic(waypoints, durations) -> JointTrajectory:
    """Stop at every waypoint; each move a quintic of the given duration.

    Move i, from waypoint i to i + 1 in T_i s, is q(τ) = q_i + (q_{i+1} - q_i)
    (10 σ³ - 15 σ⁴ + 6 σ⁵), σ = τ / T_i: zero velocity and acceleration at both ends.
    Consecutive waypoints may be equal (a dwell).

    Parameters
    ----------
    waypoints : array_like, shape (k, n)
        Joint waypoints, k >= 2.
    durations : float or array_like, shape (k - 1,)
        Each move's duration, s (> 0); one number is used for every move.

    Returns
    -------
    JointTrajectory
        Degree 5, k - 1 segments, breaks from 0.
    """
    q = _waypoints(waypoints, "quintic", distinct=False)
    T = _limits("durations", durations, q.shape[0] - 1, per="move")
    zero = np.zeros_like(q)
    c = _quintic_hermite(T, q[:-1], zero[:-1], zero[:-1], q[1:], zero[1:], zero[1:])
    return JointTrajectory(breaks=np.concatenate([[0.0], np.cumsum(T)]), coefficients=c)


def _quintic_hermite(h, q0, dq0, ddq0, q1, dq1, ddq1) -> np.ndarray:
    """Ascending coefficients, shape (m, n, 6), of the quintics on intervals of length
    h (m,) matching q, dq, ddq (each (m, n)) at both ends."""
    h = np.asarray(h, dtype=float)[:, None]
    dp = q1 - q0 - dq0 * h - 0.5 * ddq0 * h**2  # what the Taylor part leaves
    dv = dq1 - dq0 - ddq0 * h
    da = ddq1 - ddq0
    return np.stack([q0, dq0, 0.5 * ddq0,
                     (10 * dp - 4 * dv * h + 0.5 * da * h**2) / h**3,
                     (-15 * dp + 7 * dv * h - da * h**2) / h**4,
                     (6 * dp - 3 * dv * h + 0.5 * da * h**2) / h**5], axis=2)


def _cubic_hermite(h, q0, dq0, q1, dq1) -> np.ndarray:
    """Ascending coefficients, shape (m, n, 4), of the cubics on intervals of length h
    (m,) matching q and dq (each (m, n)) at both ends."""
    h = np.asarray(h, dtype=float)[:, None]
    slope = (q1 - q0) / h
    return np.stack([q0, dq0, (3 * slope - 2 * dq0 - dq1) / h,
                     (dq0 + dq1 - 2 * slope) / h**2], axis=2)


def from_csv(path, joint_names, *, rate=None) -> JointTrajectory:
    """A recorded joint trajectory from a CSV file.

    The first row is the header. Columns: ``t`` (s), then one per joint, named by the
    joint (``joint_names``) or ``q1`` .. ``qn``; optionally the velocities
    ``dq_<name>`` (or ``dq1`` .. ``dqn``) and, with them, the accelerations
    ``ddq_<name>`` (or ``ddq1`` .. ``ddqn``). Other columns are ignored; blank lines
    are skipped. The file is data: cells are read as numbers (``float``), nothing is
    evaluated.

    Between consecutive rows the trajectory is

    * with q, dq and ddq: the quintic matching all three at both rows (C², degree 5);
    * with q and dq: the cubic Hermite matching q and dq at both rows (C¹, degree 3);
    * with q alone: scipy's ``CubicSpline`` of q with the 'not-a-knot' end condition
      (C², degree 3). 'not-a-knot' assumes nothing about the ends, so a recording cut
      out of a motion keeps its end velocities; a 'clamped' (zero) end velocity would
      be exact only for a recording that starts and ends at rest, and a recording at
      rest gives a nearly zero end velocity with 'not-a-knot' too.

    Time is shifted to start at 0 (the first row's t is subtracted).

    Parameters
    ----------
    path : str or os.PathLike
    joint_names : sequence of str
        The arm's joint names, in order (their number is n).
    rate : float, optional
        The sampling rate, Hz. Given, every row must lie on the grid t0 + i / rate
        (within 1 % of the period) and the times are replaced by that exact grid.

    Returns
    -------
    JointTrajectory
        One segment per pair of consecutive rows, breaks from 0.

    Raises
    ------
    ValueError
        With the file and line: the file unreadable, a missing column (the columns
        present listed), a cell that is not a number or not finite, a row with the
        wrong number of cells, fewer than 2 rows, time not strictly increasing, a
        row off the ``rate`` grid.
    """
    names = _joint_names(joint_names)
    n = len(names)
    rate = None if rate is None else _rate(rate)
    where = str(path)
    header, rows = _read_rows(path)
    index = {name: i for i, name in enumerate(header)}
    if "t" not in index:
        raise ValueError(f"{where}: no column 't' (time, s); the header has: {', '.join(header)}")
    q_cols = _column_set(where, header, "joint position", [names, [f"q{j + 1}" for j in range(n)]],
                         required=True)
    dq_cols = _column_set(where, header, "joint velocity",
                          [[f"dq_{x}" for x in names], [f"dq{j + 1}" for j in range(n)]])
    ddq_cols = _column_set(where, header, "joint acceleration",
                           [[f"ddq_{x}" for x in names], [f"ddq{j + 1}" for j in range(n)]])
    if ddq_cols is not None and dq_cols is None:
        raise ValueError(f"{where}: acceleration columns ({ddq_cols[0]}, ...) need velocity "
                         f"columns too ({'dq_' + names[0]} or dq1, ...)")
    used = ["t", *q_cols, *(dq_cols or []), *(ddq_cols or [])]
    data = np.empty((len(rows), len(used)))
    for r, (line, row) in enumerate(rows):
        if len(row) != len(header):
            raise ValueError(f"{where}:{line}: {len(row)} cells, the header has {len(header)}")
        for c, name in enumerate(used):
            data[r, c] = _cell(where, line, name, row[index[name]])
    if len(rows) < 2:
        raise ValueError(f"{where}: {len(rows)} data row(s); a trajectory needs at least 2")
    t = data[:, 0]
    lines = [line for line, _ in rows]
    steps = np.diff(t)
    if np.any(steps <= 0):
        r = int(np.argmax(steps <= 0)) + 1
        raise ValueError(f"{where}:{lines[r]}: t = {float(t[r])!r} is not after the previous "
                         f"row's t = {float(t[r - 1])!r}; time must increase strictly")
    if rate is not None:
        t = _on_grid(where, lines, t, rate)
    t = t - t[0]
    q = data[:, 1:1 + n]
    if dq_cols is None:
        from scipy.interpolate import CubicSpline

        spline = CubicSpline(t, q, bc_type="not-a-knot", axis=0)
        return JointTrajectory.from_ppoly(spline.x, spline.c)
    dq = data[:, 1 + n:1 + 2 * n]
    h = np.diff(t)
    if ddq_cols is None:
        c = _cubic_hermite(h, q[:-1], dq[:-1], q[1:], dq[1:])
    else:
        ddq = data[:, 1 + 2 * n:]
        c = _quintic_hermite(h, q[:-1], dq[:-1], ddq[:-1], q[1:], dq[1:], ddq[1:])
    return JointTrajectory(breaks=t, coefficients=c)


def _joint_names(joint_names) -> list[str]:
    if isinstance(joint_names, str):
        raise ValueError(f"joint_names must be a sequence of names, got the string {joint_names!r}")
    names = list(joint_names)
    if not names or not all(isinstance(x, str) and x.strip() for x in names):
        raise ValueError(f"joint_names must be one or more non-empty strings, got {names!r}")
    if len(set(names)) != len(names):
        raise ValueError(f"joint_names must be distinct, got {names!r}")
    return [x.strip() for x in names]


def _read_rows(path) -> tuple[list[str], list[tuple[int, list[str]]]]:
    """The header's stripped names and the data rows with their line numbers (blank
    lines skipped)."""
    where = str(path)
    try:
        with open(path, newline="", encoding="utf-8-sig") as f:
            reader = csv.reader(f)
            header, rows = None, []
            for row in reader:
                if not any(cell.strip() for cell in row):
                    continue
                if header is None:
                    header = [cell.strip() for cell in row]
                else:
                    rows.append((reader.line_num, row))
    except OSError as e:
        raise ValueError(f"cannot read trajectory file {where}: {e.strerror or e}") from None
    except UnicodeDecodeError:
        raise ValueError(f"cannot read trajectory file {where}: not UTF-8 text") from None
    except csv.Error as e:
        raise ValueError(f"{where}:{reader.line_num}: not valid CSV ({e})") from None
    if header is None:
        raise ValueError(f"{where}: empty file; expected a header row (t, then one column "
                         f"per joint)")
    repeated = sorted({x for x in header if header.count(x) > 1})
    if repeated:
        raise ValueError(f"{where}:1: column(s) {', '.join(repeated)} appear more than once")
    return header, rows


def _column_set(where: str, header: list[str], what: str, options: list[list[str]],
                required: bool = False) -> list[str] | None:
    """The first of ``options`` (column-name lists) the header holds in full; None when
    no column of any option is present and the set is optional."""
    present = set(header)
    for option in options:
        if all(x in present for x in option):
            return option
    if not required and not any(x in present for option in options for x in option):
        return None
    best = max(options, key=lambda o: sum(x in present for x in o))
    missing = [x for x in best if x not in present]
    alternatives = " or ".join(f"{o[0]} .. {o[-1]}" if len(o) > 1 else o[0] for o in options)
    raise ValueError(f"{where}: missing {what} column(s) {', '.join(missing)} (expected "
                     f"{alternatives}); the header has: {', '.join(header)}")


def _cell(where: str, line: int, column: str, text: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise ValueError(f"{where}:{line}: column {column!r} holds {text!r}, not a number") from None
    if not math.isfinite(x):
        raise ValueError(f"{where}:{line}: column {column!r} is {text.strip()!r}; values must be "
                         f"finite")
    return x


def _rate(value) -> float:
    try:
        rate = float(value)
    except (TypeError, ValueError):
        rate = math.nan
    if not (math.isfinite(rate) and rate > 0):
        raise ValueError(f"rate must be a finite number > 0 (Hz), got {value!r}")
    return rate


def _on_grid(where: str, lines: list[int], t: np.ndarray, rate: float) -> np.ndarray:
    """The exact grid i / rate (shifted to start at 0), after checking that every row
    lies within 1 % of a period of t[0] + i / rate."""
    grid = np.arange(t.size) / rate
    off = np.abs((t - t[0]) - grid) * rate
    if np.any(off > 0.01):
        r = int(np.argmax(off > 0.01))
        raise ValueError(f"{where}:{lines[r]}: t = {float(t[r])!r} is off the 1/rate = {1 / rate:g} s "
                         f"grid (interval from the previous row {t[r] - t[r - 1]:g} s)")
    return grid
