"""``smcarm plan``: time a scenario's task for energy against cycle time, per controller
(`smcarm.task.optimise`), and write the front, the chosen timing and a report."""

from __future__ import annotations

import json
import math
import sys
import time


def register(sub) -> None:
    from smcarm.output_folder import out_dir

    p = sub.add_parser("plan", help="time a task for energy per cycle against cycle time, with "
                       "each controller in the loop (Optuna)")
    p.add_argument("scenario", metavar="SCENARIO")
    p.add_argument("--controller", action="append", default=[], metavar="LABEL",
                   help="only these controllers (repeatable; default all)")
    p.add_argument("--trials", type=int, default=100, metavar="N",
                   help="trials of each study (default 100)")
    p.add_argument("--cycle-time", type=float, default=1.2, metavar="FACTOR",
                   help="the cycle time of the energy-optimal timing, as a multiple of the "
                        "minimum (default 1.2)")
    p.add_argument("--max-stretch", type=float, default=2.0, metavar="FACTOR",
                   help="the slowest pace of a move on the front, times its fastest (default 2)")
    p.add_argument("--seed", type=int, default=0, metavar="S", help="the studies' seed")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario field (repeatable)")
    p.add_argument("--out", type=out_dir, metavar="DIR",
                   help="output folder (default ./smcarm-out/<name>-plan)")
    p.add_argument("--overwrite", action="store_true",
                   help="replace the results of another scenario in --out")
    p.add_argument("--no-figures", action="store_true", help="skip the figure")
    p.set_defaults(handler=cmd_plan)


def _check(args):
    from smcarm.cli_errors import UsageError
    if not 1 <= args.trials <= 100_000:
        raise UsageError(f"--trials must be 1 to 100000, got {args.trials}")
    if not (math.isfinite(args.cycle_time) and 1.0 < args.cycle_time <= 10.0):
        raise UsageError(f"--cycle-time must be a factor in (1, 10], got {args.cycle_time:g}")
    if not (math.isfinite(args.max_stretch) and 1.0 < args.max_stretch <= 10.0):
        raise UsageError(f"--max-stretch must be a factor in (1, 10], got {args.max_stretch:g}")


def cmd_plan(args) -> int:
    from smcarm import __version__, output_folder
    from smcarm.cli_errors import UsageError
    from smcarm.scenario.schema import load
    from smcarm.simulation.settings import Sampled
    from smcarm.task.optimise import optimise

    _check(args)
    sc = load(args.scenario, args.overrides, plugins=args.plugins)
    if sc.plan is None or sc.plan.moves is None:
        raise UsageError(f"plan times a task: scenario {sc.name!r} has no [task] of waypoints "
                         f"(try ur5-pick-place)")
    if not isinstance(sc.settings, Sampled):
        raise UsageError("plan simulates the sampled-data loop: set simulation.mode = \"sampled\"")
    labels = args.controller or list(sc.controllers)
    for label in labels:
        if label not in sc.controllers:
            raise UsageError(f"--controller must be one of {', '.join(sc.controllers)}, got "
                             f"{label!r}")
    out = args.out or output_folder.default_out(f"{sc.name}-plan")
    identity = {"command": "plan", "scenario": sc.name, "version": __version__,
                "key": output_folder.scenario_key(sc, controllers=False)}
    with output_folder.OutputFolder(out, identity, overwrite=args.overwrite) as folder:
        start, cpu = time.perf_counter(), time.process_time()
        results = optimise(sc, labels, trials=args.trials, factor=args.cycle_time,
                           max_stretch=args.max_stretch, seed=args.seed)
        elapsed, cpu = time.perf_counter() - start, time.process_time() - cpu
        _write(sc, results, folder.path, figures=not args.no_figures, elapsed=elapsed, cpu=cpu,
               args=args)
    for label, r in results.items():
        best = r["at_cycle_time"]["best"]
        if best is None:
            print(f"{label}: no feasible timing at {args.cycle_time:g} x the minimum cycle time",
                  file=sys.stderr)
    return 0 if all(r["at_cycle_time"]["best"] is not None for r in results.values()) else 1


def _write(sc, results, out, *, figures, elapsed, cpu, args):
    from smcarm._io import atomic_text
    from smcarm.report.document import Document, fmt
    from smcarm.simulation.result import finite_json
    from smcarm.task.optimise import energy_measure

    from smcarm.report.task import bounds_text, via_text
    from smcarm.task.optimise import via_bounds

    atomic_text(out / "plan.json", json.dumps(finite_json(results), indent=1, allow_nan=False))
    bounds = via_bounds(sc.task)
    lines = ["label,trial,cycle_time,energy,status,front,stretch" + (",via" if bounds else "")]
    for label, r in results.items():
        for t in r["trials"]:
            via = ("," + ";".join(f"{name}={' '.join(f'{x:.6g}' for x in d)}"
                                  for name, d in t["via"].items())) if bounds else ""
            lines.append(f"{label},{t['trial']},{t['cycle_time']!r},{t['energy']!r},{t['status']},"
                         f"{int(t['front'])},{' '.join(f'{x:.6g}' for x in t['stretch'])}{via}")
    atomic_text(out / "plan.csv", "\n".join(lines) + "\n")
    measure = energy_measure(sc)
    doc = Document(f"smcarm plan {sc.name}")
    doc.p(f"The task's moves timed for energy against cycle time with each controller in the "
          f"closed loop: {args.trials} trials per study (seed {args.seed}), energy = "
          f"{measure}. {elapsed:.1f} s wall, {cpu:.1f} s CPU."
          + (f" Via points moved by the plan within their bounds (offsets in the base frame): "
             f"{bounds_text(bounds)}; the time-optimal and uniform timings keep them where "
             f"the scenario gives them." if bounds else ""))
    rows = []
    for label, r in results.items():
        c = r["at_cycle_time"]
        fast, even, best = c["time_optimal"], c["uniform"], c["best"]
        rows.append([label, fmt(r["minimum_cycle_time"]), fmt(fast["energy"]),
                     fmt(fast["cycle_time"] * c["factor"]), fmt(even["energy"]),
                     fmt(best["energy"]) if best else "none feasible",
                     f"{100 * r['saving']:.1f} %" if best else "-",
                     " ".join(f"{x:.3g}" for x in best["stretch"]) if best else "-"]
                    + ([via_text(best["via"] if best else None, bounds)] if bounds else []))
    via_head = ["via-point offsets (mm)"] if bounds else []
    doc.h(1, "Energy-optimal timing")
    doc.table(["controller", "minimum cycle time (s)", "energy, time-optimal (J)",
               "cycle time (s)", "energy, uniform stretch (J)", "energy, optimal (J)",
               "saving vs time-optimal", "stretch per move", *via_head], rows,
              caption=f"At {args.cycle_time:g} x the minimum cycle time.")
    doc.h(1, "Pareto front")
    for label, r in results.items():
        front = sorted((t for t in r["trials"] if t["front"]), key=lambda t: t["cycle_time"])
        doc.table(["cycle time (s)", "energy (J)", "stretch per move", *via_head],
                  [[fmt(t["cycle_time"]), fmt(t["energy"]),
                    " ".join(f"{x:.3g}" for x in t["stretch"])]
                   + ([via_text(t["via"], bounds)] if bounds else []) for t in front],
                  caption=f"{label}: {len(front)} of {len(r['trials'])} trials on the front "
                          f"({sum(not t['feasible'] for t in r['trials'])} infeasible).")
    if figures:
        path = _figure(sc, results, out, measure)
        doc.figure(path.relative_to(out), f"{measure} against cycle time: every feasible trial, "
                   f"the front joined, the energy-optimal timing at {args.cycle_time:g} x the "
                   f"minimum cycle time marked.")
    atomic_text(out / "report.md", doc.markdown())
    atomic_text(out / "report.html", doc.html(out))
    for label, r in results.items():
        best = r["at_cycle_time"]["best"]
        if best is not None:
            print(f"{label}: minimum cycle time {r['minimum_cycle_time']:.3f} s, "
                  f"{r['at_cycle_time']['time_optimal']['energy']:.2f} J; at "
                  f"{best['cycle_time']:.3f} s: {best['energy']:.2f} J "
                  f"({100 * r['saving']:.1f} % less)"
                  + (f", via points {via_text(best['via'], bounds)} mm" if bounds else ""))
    print(f"report: {out / 'report.html'} (and report.md, plan.json, plan.csv)")


def _figure(sc, results, out, measure):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from smcarm._io import atomic_write
    from smcarm.report.figures import controller_colour, display_label

    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for label, r in results.items():
        colour = controller_colour(sc.controllers[label].name, "0.3")
        ok = [t for t in r["trials"] if t["feasible"]]
        ax.scatter([t["cycle_time"] for t in ok], [t["energy"] for t in ok], s=8, alpha=0.35,
                   color=colour)
        front = sorted((t for t in ok if t["front"]), key=lambda t: t["cycle_time"])
        ax.plot([t["cycle_time"] for t in front], [t["energy"] for t in front], "-o", ms=3,
                color=colour, label=display_label(label, sc.controllers[label].name))
        best = r["at_cycle_time"]["best"]
        if best is not None:
            ax.plot(best["cycle_time"], best["energy"], "*", ms=12, color=colour,
                    markeredgecolor="black")
    ax.set_xlabel("cycle time (s)")
    ax.set_ylabel(measure)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    path = out / "figures" / "energy_vs_cycle_time.png"
    atomic_write(path, lambda f: fig.savefig(f, format="png", dpi=120))
    plt.close(fig)
    return path
