#!/usr/bin/env python
"""What the band-limited noise disturbance costs a run, and its kernel against the
sum of sines it evaluates.

1. **Per run**: `physical` with AF-STSMC at hardware-1k (1 kHz, RK4), 10 s, the
   disturbance ``none``, ``sinusoid`` and ``noise`` (5 Hz, the sweep's), alternating,
   median wall and CPU time of each. Target: the noise adds at most what one sinusoid
   per joint adds several times over, not 16 sines per joint and stage (before: ~10 ms
   of CPU per run here, against 6 ms for the whole run without a disturbance).
2. **Per evaluation**: the compiled noise (`smcarm.model.disturbance`) at the stage
   times of a 1 kHz RK4 run (t, t + h/2 twice, t + h), against the same sum written
   as its definition, sixteen ``sin`` per joint (compiled here, the baseline), and
   the largest difference of the two.

    python benchmarks/bench_disturbance.py
    python benchmarks/bench_disturbance.py --repeat 15

A script, not a test: nothing here fails on a missed target.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import numpy as np


def _clock(fn):
    w, c = time.perf_counter(), time.process_time()
    out = fn()
    return time.perf_counter() - w, time.process_time() - c, out


def per_run(repeat: int) -> None:
    from smcarm.experiment import simulate_scenario
    from smcarm.scenario import load

    kinds = ("none", "sinusoid", "noise")
    scenarios = {k: load("physical", ["simulation.preset=hardware-1k", "simulation.t_final=10",
                                      f"disturbance.kind={k}", "disturbance.amplitude=[5.4, 4.2]",
                                      "disturbance.frequency=5.0"]) for k in kinds}
    for sc in scenarios.values():
        simulate_scenario(sc, "afstsmc")  # compiled and warm
    times = {k: [] for k in kinds}
    for _ in range(repeat):
        for k in kinds:
            wall, cpu, _ = _clock(lambda sc=scenarios[k]: simulate_scenario(sc, "afstsmc"))
            times[k].append((wall, cpu))
    print(f"1. per run (physical, AF-STSMC, 1 kHz RK4, 10 s), median of {repeat}")
    print(f"   {'disturbance':<12} {'wall ms':>8} {'CPU ms':>8} {'CPU / none':>11}")
    base = statistics.median(c for _, c in times["none"])
    for k in kinds:
        wall = statistics.median(w for w, _ in times[k])
        cpu = statistics.median(c for _, c in times[k])
        print(f"   {k:<12} {1e3 * wall:>8.2f} {1e3 * cpu:>8.2f} {cpu / base:>11.2f}")


def per_evaluation(repeat: int) -> None:
    from numba import njit

    from smcarm.model.disturbance import (NOISE_TERMS, Disturbance, disturbance_torque,
                                          noise_layout)

    n, h, steps = 2, 1e-3, 10_000
    d = Disturbance(kind="noise", amplitude=(5.4, 4.2), frequency=5.0, seed=3)
    p = d.pack(n)
    fo, po = noise_layout(n)[:2]
    f, phase = p[fo:fo + NOISE_TERMS].copy(), p[po:po + n * NOISE_TERMS].copy()
    amplitude = np.array([5.4, 4.2])

    @njit(cache=False)
    def compiled(p, out):
        acc = 0.0
        for i in range(steps):
            t = i * h
            for c in (0.0, 0.5, 0.5, 1.0):
                disturbance_torque(p, t + c * h, out)
                acc += out[0] + out[1]
        return acc

    @njit(cache=False)
    def sines(f, phase, amplitude, out):
        acc = 0.0
        m = f.shape[0]
        for i in range(steps):
            t = i * h
            for c in (0.0, 0.5, 0.5, 1.0):
                s = t + c * h
                for j in range(2):
                    x = 0.0
                    for k in range(m):
                        x += math.sin(2.0 * math.pi * f[k] * s + phase[j * m + k])
                    out[j] = amplitude[j] * x / m
                acc += out[0] + out[1]
        return acc

    out = np.empty(n)
    compiled(d.pack(n), out)
    sines(f, phase, amplitude, out)
    rows = {"compiled noise": [], "16 sines per joint": []}
    for _ in range(repeat):
        rows["compiled noise"].append(_clock(lambda: compiled(d.pack(n), out))[:2])
        rows["16 sines per joint"].append(_clock(lambda: sines(f, phase, amplitude, out))[:2])
    ts = np.arange(steps) * h
    got, want = np.empty(n), np.empty(n)
    worst = 0.0
    for t in np.concatenate([ts, ts + 0.5 * h]):
        disturbance_torque(p, t, got)
        want[:] = amplitude * np.sin(2 * np.pi * f * t + phase.reshape(n, -1)).mean(axis=1)
        worst = max(worst, float(np.max(np.abs(got - want))))
    evaluations = 4 * steps
    print(f"2. per evaluation ({evaluations} stage times of a 1 kHz RK4 run, 2 joints), "
          f"median of {repeat}")
    print(f"   {'':<20} {'ns per stage':>13} {'CPU ns':>8}")
    cpus = {}
    for name, values in rows.items():
        wall = statistics.median(w for w, _ in values)
        cpus[name] = statistics.median(c for _, c in values)
        print(f"   {name:<20} {1e9 * wall / evaluations:>13.1f} "
              f"{1e9 * cpus[name] / evaluations:>8.1f}")
    print(f"   ratio sines / compiled (CPU): "
          f"{cpus['16 sines per joint'] / cpus['compiled noise']:.1f}; "
          f"max |compiled - sines| = {worst:.2e} N·m (amplitudes 5.4, 4.2)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=9, help="timed runs of each (median)")
    args = ap.parse_args()
    per_run(args.repeat)
    per_evaluation(args.repeat)


if __name__ == "__main__":
    main()
