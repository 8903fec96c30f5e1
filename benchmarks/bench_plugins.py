#!/usr/bin/env python
"""A controller written outside the package against its built-in twin.

``examples/plugins/smc_plugin.py`` is the built-in SMC written against the public
controller interface; the compiled loop calls it through its address (one indirect
call per step, `smcarm.control.law`). Each row runs the built-in ``smc`` and the
plugin with the same gains on the same scenario, alternating, and prints the median
wall and CPU time per run and the ratio plugin / built-in. Both runs are checked to
give the same torques to the bit. Target: ratio <= 1.10.

    python benchmarks/bench_plugins.py               # physical (10 kHz) and panda (1 kHz), 10 s
    python benchmarks/bench_plugins.py --repeat 15

A script, not a test: nothing here fails on a missed target.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
PLUGIN = ROOT / "examples" / "plugins" / "smc_plugin.py"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=9, help="timed runs of each (median)")
    ap.add_argument("--scenarios", default="physical,panda")
    args = ap.parse_args()

    import smcarm
    (plugin,) = smcarm.load_plugin(PLUGIN)
    print(f"{'scenario':<10} {'built-in ms':>12} {'plugin ms':>10} {'ratio':>6} "
          f"{'built-in CPU ms':>16} {'plugin CPU ms':>14} {'CPU ratio':>9}  same torques")
    for name in args.scenarios.split(","):
        sc = smcarm.load_scenario(name)
        builtin = sc.controllers["smc"]
        # every field the two share (gains, units, model, limits): the same controller
        shared = {f.name for f in dataclasses.fields(plugin)}
        mine = plugin(**{f.name: getattr(builtin, f.name) for f in dataclasses.fields(builtin)
                         if f.name in shared})
        kw = dict(reference=sc.reference, friction=sc.friction, disturbance=sc.disturbance,
                  noise=sc.noise, settings=sc.settings, t_final=sc.t_final,
                  x0=sc.initial.state(sc.n_joints))
        a = smcarm.simulate(sc.plant, builtin, **kw)  # warm: compiled, caches filled
        b = smcarm.simulate(sc.plant, mine, **kw)
        same = np.array_equal(a.tau, b.tau)
        wall = {"built-in": [], "plugin": []}
        cpu = {"built-in": [], "plugin": []}
        for _ in range(args.repeat):
            for key, c in (("built-in", builtin), ("plugin", mine)):
                w0, c0 = time.perf_counter(), time.process_time()
                smcarm.simulate(sc.plant, c, **kw)
                wall[key].append(time.perf_counter() - w0)
                cpu[key].append(time.process_time() - c0)
        wb, wp = (statistics.median(wall[k]) * 1e3 for k in ("built-in", "plugin"))
        cb, cq = (statistics.median(cpu[k]) * 1e3 for k in ("built-in", "plugin"))
        print(f"{name:<10} {wb:12.1f} {wp:10.1f} {wp / wb:6.3f} {cb:16.1f} {cq:14.1f} "
              f"{cq / cb:9.3f}  {same}")


if __name__ == "__main__":
    main()
