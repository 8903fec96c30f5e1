#!/usr/bin/env python
"""The wider sliding-mode family (ISMC, NFTSMC, AG-STA) against AF-STSMC, per sample.

The three laws are built-ins written through the public controller interface
(`smcarm.control.api`): the compiled loop calls each through its address, one
indirect call per step. Each row runs AF-STSMC (the scenario's own table) and one
law of the family (its preset for that arm) on the same scenario, alternating, and
prints the median wall and CPU time per sample and the ratio law / AF-STSMC. Target:
ratio <= 1.0 (no slower per sample than AF-STSMC).

    python benchmarks/bench_family.py                 # physical and panda, 10 kHz, 10 s
    python benchmarks/bench_family.py --repeat 15 --t-final 5

A script, not a test: nothing here fails on a missed target.
"""

from __future__ import annotations

import argparse
import statistics
import time

FAMILY = ("ismc", "nftsmc", "agsta")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7, help="timed runs of each (median)")
    ap.add_argument("--scenarios", default="physical,panda")
    ap.add_argument("--t-final", type=float, default=10.0)
    args = ap.parse_args()

    from smcarm.experiment import simulate_scenario
    from smcarm.scenario.schema import load_adding

    print(f"{'scenario':<9} {'law':<7} {'AF-STSMC us/sample':>19} {'law us/sample':>14} "
          f"{'ratio':>6} {'CPU ratio':>9}  max|e| t>2 s (law, AF-STSMC)")
    for name in args.scenarios.split(","):
        for law in FAMILY:
            sc, _ = load_adding(name, [f'controllers.{law}.preset="{name}"',
                                       f"simulation.t_final={args.t_final:g}"], [law])
            runs = {"afstsmc": simulate_scenario(sc, "afstsmc"), law: simulate_scenario(sc, law)}  # warm
            samples = runs[law].t.size * getattr(sc.settings, "output_every", 1)
            wall = {k: [] for k in runs}
            cpu = {k: [] for k in runs}
            for _ in range(args.repeat):
                for key in runs:
                    w0, c0 = time.perf_counter(), time.process_time()
                    simulate_scenario(sc, key)
                    wall[key].append(time.perf_counter() - w0)
                    cpu[key].append(time.process_time() - c0)
            wa, wl = (statistics.median(wall[k]) / samples * 1e6 for k in ("afstsmc", law))
            ca, cl = (statistics.median(cpu[k]) for k in ("afstsmc", law))
            err = {k: abs(r.e[r.t > 2.0]).max() for k, r in runs.items()}
            print(f"{name:<9} {law:<7} {wa:19.2f} {wl:14.2f} {wl / wa:6.3f} {cl / ca:9.3f}  "
                  f"{err[law]:.2e}, {err['afstsmc']:.2e}")


if __name__ == "__main__":
    main()
