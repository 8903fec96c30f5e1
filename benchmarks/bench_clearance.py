#!/usr/bin/env python
"""Clearance of a UR5 run from two obstacles: the coarse grid with its refinement
against evaluating every sample, and both against the simulation that made the run.

The run is the ``ur5`` preset's AF-STSMC closed loop (a joint sinusoid about an
elbow-up pose), sampled-data at 1 kHz for 10 s with every sample kept: 10,001 joint
configurations. The obstacles: a table the base stands on (its top at z = 0) and a
ball of 0.1 m radius 2.5 cm from the wrist's path. The arm's geometry is built once
(its time printed apart): six capsules of 0.05 m along the UR5's links.

Rows, each the best of ``--repeat`` interleaved runs, wall and CPU time:

* ``every sample``: ``stride=1``, the baseline -- coal on every sample;
* ``grid 10 + refine``: ``stride=10`` and the default tolerance: the grid, plus the
  samples the travel bound leaves open to a collision; minimum within the grid bound;
* ``grid 10, exact min``: ``stride=10, tolerance=0``: also the samples that could
  hold a lower minimum -- the minimum and its sample exact.

Checks printed: each row's minimum against the baseline's, and the bound (every
sample's clearance >= the row's ``lower``). Target: the clearance of a 10-s run
<= 20 ms, half a 40 ms simulation.

    python benchmarks/bench_clearance.py              # ~10 s
    python benchmarks/bench_clearance.py --repeat 20 --stride 20

A script, not a test: nothing here fails on a missed target.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np


def timed(fn, runs: dict, key: str):
    """Append (wall, cpu) of one call of fn to runs[key]; return its value."""
    w0, c0 = time.perf_counter(), time.process_time()
    out = fn()
    runs.setdefault(key, []).append((time.perf_counter() - w0, time.process_time() - c0))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=10, help="interleaved runs; the best counts")
    ap.add_argument("--stride", type=int, default=10, help="grid spacing in samples")
    args = ap.parse_args(argv)

    from smcarm.experiment import simulate_scenario
    from smcarm.scenario.schema import load
    from smcarm.task.geometry import arm_geometry
    from smcarm.task.obstacles import Box, Sphere, clearance

    sc = load("ur5", ['simulation.mode="sampled"', "simulation.rate=1000",
                      "simulation.output_every=1"])
    run = simulate_scenario(sc, "afstsmc")  # compiles and warms up
    q, t, arm = run.q, run.t, sc.arm
    w0 = time.perf_counter()
    geometry = arm_geometry(arm)
    t_geometry = time.perf_counter() - w0
    obstacles = [Box(size=(1.2, 1.2, 0.05), position=(0.2, 0.0, -0.025), name="table"),
                 Sphere(radius=0.1, position=(0.6, 0.3, 0.45), name="ball")]
    rows = {"every sample": dict(stride=1),
            f"grid {args.stride} + refine": dict(stride=args.stride),
            f"grid {args.stride}, exact min": dict(stride=args.stride, tolerance=0.0)}
    results, runs = {}, {}
    for _ in range(args.repeat):
        timed(lambda: simulate_scenario(sc, "afstsmc"), runs, "simulation")
        for name, kw in rows.items():
            results[name] = timed(lambda kw=kw: clearance(arm, obstacles, q, geometry, t=t, **kw),
                                  runs, name)
    best = {k: (min(w for w, _ in v), min(c for _, c in v)) for k, v in runs.items()}

    cpu = next((line.split(":", 1)[1].strip() for line in open("/proc/cpuinfo")
                if line.startswith("model name")), platform.processor()) if os.path.exists(
        "/proc/cpuinfo") else platform.processor()
    S = q.shape[0]
    base = results["every sample"]
    print(f"{cpu}; load average {os.getloadavg()[0]:.2f}; best of {args.repeat}")
    print(f"UR5, {S} samples (10 s at 1 kHz), {len(geometry.shapes)} arm shapes, "
          f"{len(obstacles)} obstacles; geometry built once in {t_geometry * 1e3:.1f} ms")
    print(f"baseline: {base.describe()}")
    head = ("", "wall ms", "CPU ms", "us/sample", "evaluated", "every/this", "of sim",
            "min - baseline m", "grid bound m", "bound holds")
    print(f"{head[0]:24s} {head[1]:>8s} {head[2]:>8s} {head[3]:>10s} {head[4]:>10s} "
          f"{head[5]:>10s} {head[6]:>7s} {head[7]:>17s} {head[8]:>13s} {head[9]:>12s}")
    wall_sim, cpu_sim = best["simulation"]
    print(f"{'simulation (AF-STSMC)':24s} {wall_sim * 1e3:8.2f} {cpu_sim * 1e3:8.2f} "
          f"{wall_sim / S * 1e6:10.3f}")
    for name in rows:
        c, (wall, cpu_time) = results[name], best[name]
        holds = bool(np.all(base.distance >= c.lower - 1e-12))
        print(f"{name:24s} {wall * 1e3:8.2f} {cpu_time * 1e3:8.2f} {wall / S * 1e6:10.3f} "
              f"{c.samples.size:10d} {best['every sample'][0] / wall:10.2f} "
              f"{wall / wall_sim:7.1%} {c.minimum - base.minimum:17.3e} {c.grid_bound:13.3e} "
              f"{str(holds):>12s}")
    print("us/sample: wall time over all samples; every/this: the baseline's wall time over "
          "this row's; of sim: this row's wall time over the simulation's")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
