"""Printing: the benchmark's header, its one table and the notes below it."""

from __future__ import annotations

import math
from pathlib import Path

def fmt_t(s):
    if s is None or not math.isfinite(s):
        return "-"
    if s < 1e-3:
        return f"{s * 1e6:.0f} us"
    if s < 1.0:
        return f"{s * 1e3:.2f} ms"
    return f"{s:.2f} s"


def fmt_n(n):
    return "-" if n is None else f"{n}"


def fmt_iae(x):
    return "-" if x is None else f"{x:.4g}"


HEAD = ("controller", "mode", "tol/rate", "horizon", "ours wall", "ours evals", "ours IAE1",
        "ours IAE2", "base wall", "base evals", "base IAE1", "base IAE2", "IAE 3sf", "speed-up",
        "per-eval", "max|Δq|", "target")


def table_lines(rows):
    out = []
    for r in rows:
        o, b = r["ours"], r.get("baseline")
        status = "" if o["ok"] else f" [{o['status']}]"
        if b is not None:
            agree = "/".join(r["iae_verdict"])
            base = (fmt_t(b["wall_s"]) + ("" if b["ok"] else " [fail]"), fmt_n(b["evaluations"]),
                    fmt_iae(b["iae"][0]), fmt_iae(b["iae"][1]), agree, f"{r['ratio']:.0f}x",
                    f"{r['ratio_per_evaluation']:.0f}x", f"{r['max_q_deviation_rad']:.1e}")
        else:
            base = ("-",) * 8
        tgt = r.get("target")
        tgt = "-" if tgt is None else ("yes" if tgt["met"] else "no: " + "; ".join(tgt["reasons"]))
        horizon = f"{r['horizon_s']:g} s"
        if not o["ok"]:
            horizon += f" (stopped at {o['t_end_s']:.3g} s)"
        out.append((r["controller"], r["mode"], r["setting"], horizon,
                    fmt_t(o["wall_s"]) + status, fmt_n(o["evaluations"]), fmt_iae(o["iae"][0]),
                    fmt_iae(o["iae"][1]), *base, tgt))
    widths = [max(len(h), *(len(x[i]) for x in out)) for i, h in enumerate(HEAD)]
    lines = ["  ".join(h.ljust(w) for h, w in zip(HEAD, widths)),
             "  ".join("-" * w for w in widths)]
    lines += ["  ".join(c.ljust(w) for c, w in zip(x, widths)) for x in out]
    return lines



def print_report(out: dict, *, baseline_style: str, repeat: int, budget: float, deltas,
                 other_style: str) -> None:
    """The header (machine, versions, what was compared), the table, the notes on runs
    that did not complete, the start-up times and the total time, from the collected
    ``out`` (``info``, ``rows``, optionally ``startup``)."""
    info, rows = out["info"], out["rows"]
    print()
    print(f"smcarm {info['smcarm']} ({info.get('git', '?')}), Python {info['python']}, numpy "
          f"{info['numpy']}, scipy {info['scipy']}, numba {info['numba']} "
          f"({info['numba_threads']} threads), {info['cpus']} CPUs, load average "
          f"{info['load_avg_start'][0]:.2f} at start, {info['load_avg_end'][0]:.2f} at end")
    print("plant smcarm.thesis.arm('thesis-code'), smcarm.thesis.friction() (15 dq + 6 sgn dq); reference "
          "0.5 sin t, 0.3 sin t; controllers SMC/STSMC table-5.4, AFSMC table-5.4 + code basis, "
          "AFSTSMC appendix; no quirks")
    print(f"baseline: plain Python ({baseline_style} style); continuous vs "
          f"scipy.integrate.solve_ivp(RK45, atol 1e-6); sampled vs a fixed-step loop (ZOH, "
          f"forward-Euler controller state, one RK4 step per sample)")
    print("ours wall: best of up to "
          f"{repeat} runs after a warm-up (one run when a run takes over {budget:g} s); "
          "baseline wall: one run. IAE on the 0.05 s grid (trapezoid), per joint.")
    print("IAE 3sf, per joint: '=' equal to 3 significant figures; '~' not equal, but "
          "rounding-level changes (q1(0) moved by ±" + ", ±".join(f"{d:g}" for d in deltas)
          + f" rad in smcarm; the baseline in {other_style} style) move IAE by at least a third "
          "of the difference: a rounding-sensitive loop, not a mismatch; '≠' a difference "
          "that rounding does not explain.")
    print("speed-up = baseline wall / ours wall on the SAME horizon; per-eval = the same per "
          "right-hand-side evaluation; max|Δq| = max |q_ours − q_base| (rad) on a 1 ms grid. "
          "Rows without a baseline are smcarm alone on the full horizon.")
    print()
    for line in table_lines(rows):
        print(line)
    notes = [r for r in rows if not r["ours"]["ok"]]
    for r in notes:
        print(f"  [{r['ours']['status']}] {r['controller']} {r['mode']} {r['setting']} "
              f"{r['horizon_s']:g} s: {r['ours']['message']}; its IAE covers the output up to "
              f"t = {r['ours']['t_end_s']:.4g} s only")
    if "startup" in out:
        s = out["startup"]
        print()
        print("start-up in a fresh interpreter (import smcarm; first sampled simulate; first "
              "continuous simulate; whole process incl. interpreter):")
        for key, label in (("warm_prime", "first process (compiles if the sources changed)"),
                           ("warm", "warm cache"), ("cold", "empty cache (--cold)")):
            if key in s:
                x = s[key]
                if "error" in x:
                    print(f"  {label:48s} failed: {x['error']}")
                    continue
                print(f"  {label:48s} import {fmt_t(x['import_s'])}, sampled "
                      f"{fmt_t(x['first_sampled_s'])}, continuous {fmt_t(x['first_continuous_s'])}"
                      f", total {fmt_t(x['total_s'])} (process {fmt_t(x['process_wall_s'])})")
    if info["cache_dir_start"] != info["cache_dir_end"]:
        print("\nWARNING: the package sources changed during the run (cache key "
              f"{Path(info['cache_dir_start']).name} -> {Path(info['cache_dir_end']).name}); "
              "the timed runs use the sources imported at the start"
              + ("; the start-up numbers may belong to other sources" if "startup" in out
                 else ""))
    print(f"\ntotal benchmark time {info['total_s']:.0f} s")
