#!/usr/bin/env python
"""A task's cost: planning, a pick-and-place run against the same run on a sinusoid,
and the energy-against-cycle-time optimisation.

Rows (median of ``--repeat``, wall and CPU seconds; this machine is shared, so read
the ratios):

* plan: inverse kinematics and TOPP-RA of ur5-pick-place's cycle (`plan_moves`),
  warm. Target <= 0.5 s.
* run: one controller on ur5-pick-place (two cycles, motors, payload events, the
  clearance check and the task metrics included), against the same scenario with the
  ur5 preset's joint sinusoid as its reference over the same horizon (the
  baseline). Target ratio <= 1.5.
* optimise: `smcarm.task.optimise.optimise` with 100 trials per study on one
  controller (both studies: the front and the energy-optimal timing at 1.2x).
  Target <= 120 s.

    python benchmarks/bench_task.py [--repeat 7] [--controller ctc] [--no-optimise]

A script, not a test: nothing here fails on a missed target.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time


def timed(fn, repeat):
    walls, cpus = [], []
    for _ in range(repeat):
        w, c = time.perf_counter(), time.process_time()
        fn()
        walls.append(time.perf_counter() - w)
        cpus.append(time.process_time() - c)
    return statistics.median(walls), statistics.median(cpus)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--controller", default="ctc")
    ap.add_argument("--no-optimise", action="store_true")
    args = ap.parse_args()

    import smcarm
    from smcarm.experiment import run_one
    from smcarm.task.plan import plan_moves

    sc = smcarm.load_scenario("ur5-pick-place")
    ur5 = smcarm.load_scenario("ur5")
    sinusoid = dataclasses.replace(sc, task=None, plan=None, reference=ur5.reference,
                                   initial=ur5.initial)
    label = args.controller

    def task_run():
        run = run_one(sc, label)
        run.records()

    def sinusoid_run():
        run = run_one(sinusoid, label)
        run.records()

    task_run(), sinusoid_run()  # compile and warm
    w, c = timed(lambda: plan_moves(sc.task, sc.plant, ur5.initial.q), args.repeat)
    print(f"plan (IK + TOPP-RA, {len(sc.task.waypoints)} waypoints): {w * 1e3:.1f} ms wall, "
          f"{c * 1e3:.1f} ms CPU (target <= 500 ms)")
    wt, ct = timed(task_run, args.repeat)
    ws, cs = timed(sinusoid_run, args.repeat)
    print(f"run {label}, {sc.t_final:g} s at {sc.settings.rate:g} Hz: task {wt * 1e3:.1f} ms wall "
          f"({ct * 1e3:.1f} ms CPU), sinusoid {ws * 1e3:.1f} ms wall ({cs * 1e3:.1f} ms CPU): "
          f"ratio {wt / ws:.2f} (target <= 1.5)")
    if not args.no_optimise:
        from smcarm.task.optimise import optimise
        w, c = time.perf_counter(), time.process_time()
        out = optimise(sc, [label], trials=100)
        w, c = time.perf_counter() - w, time.process_time() - c
        r = out[label]
        print(f"optimise {label}, 2 x 100 trials: {w:.1f} s wall, {c:.1f} s CPU (target <= "
              f"120 s); saving at 1.2x the minimum cycle time {100 * r['saving']:.1f} %")


if __name__ == "__main__":
    main()
