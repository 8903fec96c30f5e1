#!/usr/bin/env python
"""Benchmark the compiled simulator against a plain-Python transcription of the same loop.

The four thesis controllers (SMC, ST-SMC, AF-SMC, AF-STSMC) on the appendix code's
plant (``smcarm.thesis.arm("thesis-code")``, friction 15 dq + 6 sgn dq), with the code's
controller quirks fixed, tracking the thesis sinusoid from rest:

* continuous mode (Dormand–Prince 5(4), rtol 1e-3 and 1e-6, atol 1e-6) against
  ``scipy.integrate.solve_ivp(method="RK45")`` on the same closed loop written in
  plain Python/NumPy, at equal tolerance and on the same horizon;
* sampled-data mode (controller at 1 kHz, zero-order hold, forward-Euler controller
  state, plant by one RK4 step per sample) against the same fixed-step loop in
  plain Python.

The baseline (``plain_*`` in `_baselines`) is written from the appendix code and the
thesis's controller equations (docs/thesis.md#controllers), not from the package's
kernels: it shares no code with smcarm. Its gains are checked against the package's
presets at start-up (`_harness.check_gains`).

Each row prints the wall time, right-hand-side evaluations and IAE per joint (0.05 s
grid, trapezoid) of smcarm and of the baseline on the same horizon, the speed-up and
whether the issue's target is met. Also reported: import + first-simulate time in a
fresh interpreter with the compiled cache present ("warm") and, with ``--cold``,
with an empty cache.

    python benchmarks/bench_simulation.py              # everything, a few minutes
    python benchmarks/bench_simulation.py --help       # options

This is a script, not a test: nothing here fails on a missed target. It is the entry
point; the parts live beside it: `_baselines` (the plain-Python transcriptions),
`_harness` (timing smcarm, comparing runs, the targets, the start-up measurement) and
`_report` (the printed table and notes).
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import platform
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from _baselines import ATOL, CONTROLLERS, GRID, plain_fixed_step, plain_solve_ivp
from _harness import (check_mismatch, continuous_target, measure_startup, perturbed_iae, row,
                      sampled_target, smcarm_setup, time_smcarm)
from _report import print_report


def parse_horizons(text: str, rtols):
    """"0.5" (all) or "1e-3=1,1e-6=0.1" -> {rtol: horizon}."""
    out = {}
    for part in text.split(","):
        if "=" in part:
            k, v = part.split("=")
            out[float(k)] = float(v)
        else:
            out = {r: float(part) for r in rtols}
    missing = [r for r in rtols if r not in out]
    if missing:
        raise SystemExit(f"--baseline-horizon gives no horizon for rtol {missing}")
    for h in out.values():
        if h <= 0 or abs(h / GRID - round(h / GRID)) > 1e-9:
            raise SystemExit(f"horizons must be positive multiples of {GRID} s, got {h}")
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--controllers", default=",".join(CONTROLLERS),
                    help="comma-separated subset of %(default)s")
    ap.add_argument("--rtols", default="1e-3,1e-6", help="continuous-mode rtols (atol 1e-6)")
    ap.add_argument("--t-final", type=float, default=10.0,
                    help="horizon of smcarm's own runs, s (default %(default)s)")
    ap.add_argument("--baseline-horizon", default="1e-3=1,1e-6=0.1",
                    help="horizon of the solve_ivp comparison, one value or rtol=value pairs "
                         "(default %(default)s). solve_ivp spends ~50 us per evaluation here and "
                         "the loop needs up to ~5e5 evaluations per simulated second at rtol "
                         "1e-3, ~2e7 at 1e-6: a 10-s comparison takes many minutes")
    ap.add_argument("--fixed-horizon", type=float, default=10.0,
                    help="horizon of the plain-Python fixed-step loop, s (default %(default)s)")
    ap.add_argument("--rate", type=float, default=1000.0, help="sampled-data rate, Hz")
    ap.add_argument("--baseline-style", choices=("numpy", "scalar"), default="numpy",
                    help="numpy: the appendix's matrix code with NumPy arrays (default); "
                         "scalar: the same equations on Python floats (fastest plain Python)")
    ap.add_argument("--no-solve-ivp", action="store_true", help="skip the solve_ivp baseline")
    ap.add_argument("--no-fixed", action="store_true", help="skip the fixed-step baseline")
    ap.add_argument("--repeat", type=int, default=7, help="max timed repeats of each smcarm run")
    ap.add_argument("--budget", type=float, default=3.0,
                    help="stop repeating an smcarm run once this many seconds are spent")
    ap.add_argument("--threads", type=int, default=None,
                    help="set NUMBA_NUM_THREADS for smcarm (default: numba's own choice)")
    ap.add_argument("--perturbations", default="1e-15,1e-12,1e-9",
                    help="q1(0) offsets (rad) of smcarm's sensitivity reruns behind the '~' "
                         "verdict, each run with + and -; empty skips them (default %(default)s)")
    ap.add_argument("--no-cross-check", action="store_true",
                    help="on an IAE mismatch, do not rerun the baseline in the other style")
    ap.add_argument("--no-startup", action="store_true", help="skip the cold-start measurement")
    ap.add_argument("--cold", action="store_true",
                    help="also measure a start with an empty compiled cache (compiles everything)")
    ap.add_argument("--json", metavar="PATH", help="also write all numbers as JSON")
    args = ap.parse_args(argv)

    names = [n.strip() for n in args.controllers.split(",") if n.strip()]
    bad = [n for n in names if n not in CONTROLLERS]
    if bad:
        raise SystemExit(f"unknown controllers {bad}; choose from {CONTROLLERS}")
    rtols = [float(x) for x in args.rtols.split(",") if x.strip()]
    horizons = parse_horizons(args.baseline_horizon, rtols)
    if args.threads is not None:
        os.environ["NUMBA_NUM_THREADS"] = str(args.threads)

    info = dict(python=sys.version.split()[0], platform=platform.platform(),
                cpus=os.cpu_count(), load_avg_start=os.getloadavg(), argv=sys.argv[1:],
                baseline_style=args.baseline_style)
    t_start = time.perf_counter()
    out = dict(info=info)

    if not args.no_startup:
        print("cold start: fresh interpreter, import smcarm + first simulate ...", flush=True)
        out["startup"] = measure_startup(args.cold)

    t0 = time.perf_counter()
    smcarm, arm, friction, ctrls = smcarm_setup()
    import numba
    import scipy
    from smcarm._cache import configure
    info.update(smcarm=smcarm.__version__, numpy=np.__version__, scipy=scipy.__version__,
                numba=numba.__version__, numba_threads=numba.config.NUMBA_NUM_THREADS,
                cache_dir_start=configure().as_posix())
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                                text=True, cwd=Path(__file__).parent).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--", "src"], capture_output=True,
                               text=True, cwd=Path(__file__).parent).stdout.strip()
        info["git"] = commit + (" (src modified)" if dirty else "")
    except OSError:
        pass
    # load (or compile) both kernels once, so that no timed call includes it
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        c0 = ctrls[names[0]]
        smcarm.simulate(arm, c0, friction=friction, settings=smcarm.Sampled(rate=args.rate),
                        t_final=GRID)
        smcarm.simulate(arm, c0, friction=friction, settings=smcarm.Continuous(), t_final=GRID)
    info["in_process_load_s"] = time.perf_counter() - t0

    rows = []
    deltas = [float(x) for x in args.perturbations.split(",") if x.strip() and float(x) != 0]
    other_style = "scalar" if args.baseline_style == "numpy" else "numpy"

    def progress(msg):
        print(f"[{time.perf_counter() - t_start:7.1f} s] {msg}", flush=True)

    for name in names:
        ctrl = ctrls[name]
        # -- sampled data ------------------------------------------------------------
        st = smcarm.Sampled(rate=args.rate)
        rate = f"{args.rate:g} Hz"
        progress(f"{name}: sampled {rate}, smcarm {args.t_final:g} s")
        ours_full = time_smcarm(smcarm, arm, friction, ctrl, st, args.t_final, args.repeat,
                                args.budget)
        if args.no_fixed:
            r = row(name, "sampled", rate, args.t_final, ours_full)
            r["target"] = sampled_target(ours_full, r)
            rows.append(r)
        else:
            H = args.fixed_horizon
            ours_h = ours_full if H == args.t_final else time_smcarm(
                smcarm, arm, friction, ctrl, st, H, args.repeat, args.budget)
            if H != args.t_final:
                r = row(name, "sampled", rate, args.t_final, ours_full)
                r["target"] = sampled_target(ours_full, r)
                rows.append(r)
            progress(f"{name}: sampled {rate}, plain-Python fixed-step loop {H:g} s")
            base = plain_fixed_step(name, args.rate, H, args.baseline_style)
            pert, other = check_mismatch(
                ours_h, base, functools.partial(perturbed_iae, smcarm, arm, friction, ctrl, st, H, deltas),
                functools.partial(plain_fixed_step, name, args.rate, H, other_style), args.no_cross_check,
                progress)
            r = row(name, "sampled", rate, H, ours_h, base, "plain-Python fixed-step loop",
                    perturbed=pert, other=other)
            r["target"] = sampled_target(ours_full if H == args.t_final else None, r)
            rows.append(r)
        # -- continuous --------------------------------------------------------------
        for rtol in rtols:
            st = smcarm.Continuous(rtol=rtol, atol=ATOL)
            tol = f"rtol {rtol:g}"
            progress(f"{name}: continuous {tol}, smcarm {args.t_final:g} s")
            ours_full = time_smcarm(smcarm, arm, friction, ctrl, st, args.t_final, args.repeat,
                                    args.budget)
            rows.append(row(name, "continuous", tol, args.t_final, ours_full))
            if args.no_solve_ivp:
                continue
            H = horizons[rtol]
            ours_h = ours_full if H == args.t_final else time_smcarm(
                smcarm, arm, friction, ctrl, st, H, args.repeat, args.budget)
            progress(f"{name}: continuous {tol}, solve_ivp {H:g} s")
            base = plain_solve_ivp(name, rtol, H, args.baseline_style)
            pert, other = check_mismatch(
                ours_h, base, functools.partial(perturbed_iae, smcarm, arm, friction, ctrl, st, H, deltas),
                functools.partial(plain_solve_ivp, name, rtol, H, other_style), args.no_cross_check,
                progress)
            r = row(name, "continuous", tol, H, ours_h, base, "scipy solve_ivp RK45",
                    perturbed=pert, other=other)
            r["target"] = continuous_target(r)
            if H == args.t_final:
                rows.pop()
            rows.append(r)

    info["load_avg_end"] = os.getloadavg()
    info["cache_dir_end"] = configure().as_posix()
    info["total_s"] = time.perf_counter() - t_start
    out["rows"] = rows
    print_report(out, baseline_style=args.baseline_style, repeat=args.repeat, budget=args.budget,
                 deltas=deltas, other_style=other_style)

    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1, default=float))
        print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
