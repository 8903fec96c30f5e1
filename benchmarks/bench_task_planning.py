#!/usr/bin/env python
"""Planning time of `smcarm.task.timing.time_optimal` on a 4-waypoint UR5 path, against
toppra's own ``compute_trajectory`` on the same path, grid and limits.

Rows:

* **velocity + acceleration**: the UR5's joint speed limits and 8-12 rad/s²;
* **+ torque**: torque limits below what that motion needs (the torque constraint
  binds; each gridpoint calls ``Arm.inverse_dynamics`` three times);
* **IK + plan**: the four tool poses (forward kinematics of the waypoints) solved
  back by `Arm.inverse_kinematics` (each from the previous solution), then planned
  with velocity and acceleration limits -- the issue's target is <= 0.5 s.

The baseline builds toppra's path (a not-a-knot ``SplineInterpolator`` over the
chord length), the same constraints and grid (time_optimal's default) and calls
``TOPPRA(..., parametrizer="ParametrizeConstAccel").compute_trajectory(0, 0)``: the
difference is what time_optimal adds (checks, the grid, the exact degree-6
composition). Wall and CPU time are the medians of ``--repeat`` interleaved runs,
after a warm-up run of each; the first calls (importing toppra, 0.3-0.5 s, and
loading the compiled kernels) are printed apart.

    python benchmarks/bench_task_planning.py            # ~5 s
    python benchmarks/bench_task_planning.py --repeat 41

A script, not a test: nothing here fails on a missed target.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

WAYPOINTS = np.array([[0.0, -1.2, 1.0, -1.4, -1.57, 0.0],
                      [0.8, -1.0, 1.3, -1.8, -1.2, 0.5],
                      [1.5, -1.6, 0.7, -0.9, -1.57, 1.2],
                      [2.0, -1.2, 1.2, -1.5, -1.0, 0.3]])
VELOCITY = np.array([3.15, 3.15, 3.15, 3.2, 3.2, 3.2])
ACCELERATION = np.array([8.0, 8.0, 8.0, 12.0, 12.0, 12.0])
TORQUE = np.array([13.5, 52.0, 20.6, 1.1, 1.25, 0.22])


def toppra_baseline(arm, torque):
    """toppra's own planning call on time_optimal's path and grid."""
    import toppra
    import toppra.algorithm as algo
    import toppra.constraint as con

    from smcarm.task.timing import _gridpoints

    knots = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(WAYPOINTS, axis=0), axis=1))])
    grid = _gridpoints(knots, toppra.SplineInterpolator(knots, WAYPOINTS)(knots, 2), None)

    def run():
        path = toppra.SplineInterpolator(knots, WAYPOINTS, bc_type="not-a-knot")
        interpolation = con.DiscretizationType.Interpolation
        constraints = [con.JointVelocityConstraint(VELOCITY),
                       con.JointAccelerationConstraint(ACCELERATION, interpolation)]
        if torque is not None:
            constraints.append(con.JointTorqueConstraint(
                arm.inverse_dynamics, np.column_stack([-torque, torque]), np.zeros(6),
                discretization_scheme=interpolation))
        instance = algo.TOPPRA(constraints, path, gridpoints=grid, solver_wrapper="seidel",
                               parametrizer="ParametrizeConstAccel")
        return instance.compute_trajectory(0.0, 0.0)
    return run


def ours(arm, torque, ik: bool):
    from smcarm.task.timing import time_optimal

    poses = [arm.forward_kinematics(q) for q in WAYPOINTS]

    def run():
        if ik:
            q, waypoints = WAYPOINTS[0] + 0.05, []
            for pose in poses:
                q = arm.inverse_kinematics(pose, q0=q)
                waypoints.append(q)
        else:
            waypoints = WAYPOINTS
        return time_optimal(waypoints, velocity=VELOCITY, acceleration=ACCELERATION,
                            torque=torque, arm=arm if torque is not None else None)
    return run


def timed(run) -> tuple[float, float, object]:
    w, c = time.perf_counter(), time.process_time()
    out = run()
    return time.perf_counter() - w, time.process_time() - c, out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=21, help="timed runs of each (median)")
    args = ap.parse_args(argv)

    from smcarm import Arm

    arm = Arm(robot="ur5")
    plain, torqued = ours(arm, None, False), ours(arm, TORQUE, False)
    first = timed(plain)[0], timed(torqued)[0]
    print(f"first calls: {first[0] * 1e3:.0f} ms (imports toppra), + torque {first[1] * 1e3:.0f} "
          f"ms (loads the compiled inverse dynamics)")
    rows = [("velocity + acceleration", plain, toppra_baseline(arm, None)),
            ("+ torque", torqued, toppra_baseline(arm, TORQUE)),
            ("IK + plan", ours(arm, None, True), None)]
    print(f"{'case':<24} {'segments':>8} {'ours ms':>8} {'CPU ms':>7} {'toppra ms':>10} "
          f"{'CPU ms':>7} {'ratio':>6}  duration s (ours, toppra)")
    for name, mine, base in rows:
        runs = [mine] + ([base] if base else [])
        for run in runs:  # warm up
            run()
        wall = [[] for _ in runs]
        cpu = [[] for _ in runs]
        for _ in range(args.repeat):
            for k, run in enumerate(runs):
                w, c, out = timed(run)
                wall[k].append(w)
                cpu[k].append(c)
        tr = mine()
        w0, c0 = statistics.median(wall[0]) * 1e3, statistics.median(cpu[0]) * 1e3
        if base:
            ref = base()
            w1, c1 = statistics.median(wall[1]) * 1e3, statistics.median(cpu[1]) * 1e3
            tail = f"{w1:10.1f} {c1:7.1f} {w0 / w1:6.2f}  {tr.duration:.6f}, {ref.duration:.6f}"
        else:
            tail = f"{'-':>10} {'-':>7} {'-':>6}  {tr.duration:.6f}"
        print(f"{name:<24} {tr.segments:8d} {w0:8.1f} {c0:7.1f} {tail}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
