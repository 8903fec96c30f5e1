#!/usr/bin/env python
"""Benchmark `smcarm.sweep` on a local Dask cluster against `simulate_batch` in one process.

Measured, each with the shipped preset's [sweep] (physical: friction, payload, mass
error and a band-limited noise disturbance):

1. **Sweep vs one process**: a 400-sample sweep of one controller (AF-STSMC) at the
   converged setting (10 kHz, 10 s), through the API with 2 local workers, start-up
   included (cluster, worker imports, kernel cache), against `simulate_batch` on the
   same runs (the same scenarios, built beforehand) in this process with all its
   kernel threads, in batches of 50 (memory). Target: >= 0.8 of its samples/s.
2. **1 → 2 workers**: the same sweep with 1 worker. Target: >= 1.8x.
3. **10 000 samples × 4 controllers at 1 kHz** (hardware-1k, 10 s) on physical with
   2 workers. Target: <= 3 minutes.
4. **Scheduler overhead per chunk**: a sweep of one-sample chunks whose runs last
   10 controller periods (the simulation is negligible) on an already started
   cluster: wall time / chunks. With the per-run cost of (3) it extrapolates what a
   16-worker cluster would take for 10^6 samples:
   ``max(N × cost / 16, chunks × overhead) + start-up``, since the workers compute
   while the client receives and writes chunks.

Wall times are what the targets are about, but on a shared machine other processes
take cores away from every row. So each row also counts CPU seconds (this process and
its reaped children, i.e. the cluster's workers: `resource.getrusage`), and the
"idle" column estimates the wall time on this machine's cores with nothing else
running: ``CPU / cores used`` (+ the measured start-up for a sweep).

    python benchmarks/bench_sweep.py                # everything: ~15 min on 2 idle cores
    python benchmarks/bench_sweep.py --quick        # 100 / 1 000 samples
    python benchmarks/bench_sweep.py --large 2000   # row 3 on 2 000 samples, scaled up
    python benchmarks/bench_sweep.py --rows 3       # only row 3 (10 000 x 4 at 1 kHz)

A script, not a test: nothing fails on a missed target.
"""

from __future__ import annotations

import argparse
import os
import platform
import resource
import sys
import time


def cpu() -> float:
    """CPU seconds of this process (all threads) and of its reaped children."""
    s, c = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return s.ru_utime + s.ru_stime + c.ru_utime + c.ru_stime


class Clock:
    def __enter__(self):
        self.w, self.c = time.perf_counter(), cpu()
        return self

    def __exit__(self, *exc):
        self.wall, self.cpu = time.perf_counter() - self.w, cpu() - self.c


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--quick", action="store_true", help="100 samples for rows 1-2 and 1 000 "
                   "for row 3 (the targets refer to the full sizes)")
    p.add_argument("--large", type=int, metavar="N", help="samples of row 3 (default 10 000); "
                   "fewer are scaled up to 10 000 in the table")
    p.add_argument("--rows", default="1,2,3,4", help="the rows to measure, e.g. 3 or 1,2 "
                   "(default all; row 4's 10^6 estimate needs row 3's cost per run)")
    args = p.parse_args(argv)
    wanted = {int(r) for r in args.rows.split(",")}
    n1 = 100 if args.quick else 400
    n3 = args.large or (1000 if args.quick else 10_000)
    cores = os.cpu_count() or 1

    import smcarm
    from distributed import Client
    from smcarm.scenario import load
    from smcarm.study import runner, spec as specs
    from smcarm.study.cluster import local_cluster

    print(f"smcarm {smcarm.__version__}, Python {platform.python_version()}, {cores} cores, "
          f"load average before: {_load()}", flush=True)

    with Clock() as up:  # what a sweep's own cluster costs before its first task
        with local_cluster(2) as cluster, Client(cluster) as client:
            client.wait_for_workers(2)
    startup = up.wall
    print(f"local cluster start-up: {startup:.1f} s", flush=True)

    rows, cost = [], None
    label = "afstsmc"
    if wanted & {1, 2}:
        # -- 1 and 2: converged, one controller --------------------------------------------------
        sc = load("physical", ["simulation.preset=converged"])
        sp = specs.resolve(sc, samples=n1, controllers=[label])
        raw = runner.apply(sc.raw, sp.fixed, sc.resolved())
        targets = [p.target for p in sp.parameters]
        scenarios = [runner.build(raw, dict(zip(targets, values)), sc.resolved(), sc.source)
                     for values in sp.design()]
        runner.simulate_scenarios(scenarios[:2], label)  # compiled and loaded
        with Clock() as base:
            for i in range(0, len(scenarios), 50):
                runner.simulate_scenarios(scenarios[i:i + 50], label)
        print(f"simulate_batch, one process: {n1} runs in {base.wall:.1f} s ({base.cpu:.1f} CPU s)",
              flush=True)

        def timed_sweep(workers):
            with Clock() as c:
                smcarm.sweep(sc, samples=n1, controllers=[label], workers=workers, progress=False)
            print(f"sweep, {workers} worker(s): {c.wall:.1f} s ({c.cpu:.1f} CPU s)", flush=True)
            return c

        two, one = timed_sweep(2), timed_sweep(1)
        idle_base = base.cpu / cores
        idle_two = startup + two.cpu / 2
        idle_one = startup + one.cpu / 1
        rows += [
            (f"simulate_batch, 1 process, {cores} threads ({n1} runs, converged)",
             f"{base.wall:.1f} s", f"{base.cpu:.0f}", f"{idle_base:.1f} s",
             f"{n1 / base.wall:.2f} runs/s (idle ~{n1 / idle_base:.2f})", ""),
            ("smcarm.sweep, 2 workers, start-up incl.", f"{two.wall:.1f} s", f"{two.cpu:.0f}",
             f"{idle_two:.1f} s", f"{base.wall / two.wall:.2f} of simulate_batch (idle ~"
             f"{idle_base / idle_two:.2f})",
             f"{_met(base.wall / two.wall >= 0.8)} (idle: {_met(idle_base / idle_two >= 0.8)})"),
            ("smcarm.sweep, 1 worker, start-up incl.", f"{one.wall:.1f} s", f"{one.cpu:.0f}",
             f"{idle_one:.1f} s", f"{one.wall / two.wall:.2f}x from 1 to 2 workers (idle ~"
             f"{idle_one / idle_two:.2f}x)",
             f"{_met(one.wall / two.wall >= 1.8)} (idle: {_met(idle_one / idle_two >= 1.8)})"),
        ]

    if 3 in wanted:
        # -- 3: 10 000 × 4 at 1 kHz -------------------------------------------------------------
        big = load("physical", ["simulation.preset=hardware-1k"])
        four = ["smc", "stsmc", "afsmc", "afstsmc"]
        with Clock() as large:
            table = smcarm.sweep(big, samples=n3, controllers=four, workers=2, progress=None)
        scale = 10_000 / n3
        cost = large.cpu / len(table)  # CPU seconds per run, start-up and client included
        wall10k, idle10k = large.wall * scale, startup + large.cpu * scale / 2
        rows.append(("10 000 samples × 4 controllers, 1 kHz, 2 workers"
                     + ("" if n3 == 10_000 else f" (ran {n3}, ×{scale:g})"),
                     f"{wall10k:.0f} s", f"{large.cpu * scale:.0f}", f"{idle10k:.0f} s",
                     f"{1e3 * cost:.1f} CPU ms/run", f"{_met(wall10k <= 180)} (idle: "
                     f"{_met(idle10k <= 180)})"))
        print(f"large sweep: {large.wall:.1f} s ({large.cpu:.1f} CPU s) for {len(table)} runs",
              flush=True)

    if 4 in wanted:
        # -- 4: scheduler overhead per chunk ----------------------------------------------------
        tiny = load("physical", ["simulation.preset=hardware-1k", "simulation.t_final=0.01"])
        k = 300
        with local_cluster(2) as cluster, Client(cluster) as client:
            client.wait_for_workers(2)
            smcarm.sweep(tiny, samples=4, controllers=[label], scheduler=client, progress=False)
            with Clock() as over:
                smcarm.sweep(tiny, samples=k, controllers=[label], scheduler=client, chunk_size=1,
                             progress=False)
        overhead = over.wall / k
        rows.append(("scheduler overhead per chunk (2 workers, 1-run chunks)",
                     f"{1e3 * overhead:.1f} ms", "", "", f"cluster start-up {startup:.1f} s", ""))
    if 4 in wanted and cost is not None:
        n, w, chunk = 1_000_000, 16, 64
        compute = n * cost / w
        client_side = n / chunk * overhead
        rows.append((f"10^6 samples on 16 workers (1 kHz, one controller, chunks of {chunk})",
                     f"~{(max(compute, client_side) + startup) / 60:.0f} min", "", "",
                     f"compute {compute / 60:.1f} min ({1e3 * cost:.1f} CPU ms/run), client "
                     f"{client_side / 60:.1f} min", "estimate"))

    head = ("measurement", "wall", "CPU s", "idle est.", "rate / ratio", "target")
    width = [max(len(str(r[i])) for r in rows + [head]) for i in range(6)]
    print()
    for r in [head] + rows:
        print("  ".join(f"{str(x):{width[i]}}" for i, x in enumerate(r)).rstrip())
    print(f"\nload average after: {_load()} (other processes on this machine slow every wall "
          f"time; 'idle est.' is CPU / cores used, + start-up for a sweep)")
    return 0


def _met(ok: bool) -> str:
    return "met" if ok else "NOT met"


def _load() -> str:
    try:
        return " ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        return "n/a"


if __name__ == "__main__":
    sys.exit(main())
