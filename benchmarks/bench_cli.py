"""Whole-process wall time of the `smcarm` commands: start-up, and with and without figures.

    python benchmarks/bench_cli.py [--repeat N] [--startup-repeat N] [--only NAME] [--json FILE]

**Start-up** (``--only startup``): ``smcarm --help``, ``import smcarm;
smcarm.load_scenario("thesis-corrected")`` and ``smcarm compare thesis-corrected
--no-figures``, each a fresh process, ``--startup-repeat`` times (default 5; medians),
against the same commands run on a baseline version of the package in the same run
(``--baseline-ref``, default a8f55a4: the last version that imported python-control,
scipy.signal and numba with the package; its sources are taken with ``git archive``),
and the bare interpreter (``python -c pass``) beside them. Targets: ``--help`` at most
0.3 s in all; ``load_scenario`` at most 0.2 s from the start of ``import smcarm`` to the
scenario, measured inside the process (the interpreter's own start is the
``python -c pass`` row). Bytecode is cached (in a temporary ``PYTHONPYCACHEPREFIX``, as
an installed package has its ``.pyc`` files) even where ``PYTHONDONTWRITEBYTECODE`` is
set; ``--no-bytecode`` keeps the environment's setting.

**Figures**:

Each command runs as its own process (``python -m smcarm ...``) into a fresh output
folder (so no run is reused), alternately with and without ``--no-figures``, ``N``
times each (default 3); the table shows the medians, the difference (what the figures
add) and whether each target is met:

* ``run physical --controller afstsmc``: figures add at most 1 s;
* ``compare thesis-corrected``: figures add at most 1.5 s;
* ``reproduce``: at most 12 s in all, figures included.

The kernels are compiled (or loaded) once before timing, so every timed process
starts with a warm cache. The machine's load average is printed beside the table:
on a shared machine, other processes lengthen every number; the CPU seconds (user +
system, of the command and every process it started, the figure writer's included)
depend far less on them.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: The version the start-up rows compare with (the last one with eager heavy imports).
BASELINE_REF = "a8f55a4"

#: Prints the seconds from the start of ``import smcarm`` to the loaded scenario: wall, CPU.
LOAD = ("import time; t0, c0 = time.perf_counter(), time.process_time(); import smcarm; "
        "smcarm.load_scenario('thesis-corrected'); "
        "print(time.perf_counter() - t0, time.process_time() - c0)")

#: (name, python arguments, {"inner": the target is on the printed in-process time}, limit s)
STARTUP = [
    ("python -c pass (the interpreter)", ["-c", "pass"], False, None),
    ("smcarm --help", ["-m", "smcarm", "--help"], False, 0.3),
    ("import smcarm + load_scenario", ["-c", LOAD], True, 0.2),
    ("smcarm compare thesis-corrected --no-figures",
     ["-m", "smcarm", "compare", "thesis-corrected", "--no-figures", "--quiet", "--out", "{out}"],
     False, None),
]

#: (name, arguments, what the target limits, limit in s)
CASES = [
    ("run physical --controller afstsmc", ["run", "physical", "--controller", "afstsmc"],
     "difference", 1.0),
    ("compare thesis-corrected", ["compare", "thesis-corrected"], "difference", 1.5),
    ("reproduce", ["reproduce"], "total", 12.0),
]


def env(src: Path | None = None, pycache: Path | None = None) -> dict:
    e = dict(os.environ)
    src = str(src or ROOT / "src")
    e["PYTHONPATH"] = src + (os.pathsep + e["PYTHONPATH"] if e.get("PYTHONPATH") else "")
    if pycache is not None:
        e.pop("PYTHONDONTWRITEBYTECODE", None)
        e["PYTHONPYCACHEPREFIX"] = str(pycache)
    return e


def subreaper() -> bool:
    """Become the reaper of orphaned descendants (Linux), so that the CPU time of the
    figure writer's forkserver and workers is counted too."""
    try:
        import ctypes
        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(36, 1, 0, 0, 0) == 0  # PR_SET_CHILD_SUBREAPER
    except (OSError, AttributeError):
        return False


def reap() -> None:
    """Wait for every finished descendant (their CPU time joins RUSAGE_CHILDREN)."""
    deadline = time.monotonic() + 5.0
    while time.monotonic() < deadline:
        try:
            pid, _ = os.waitpid(-1, os.WNOHANG)
        except ChildProcessError:
            return
        if pid == 0:
            time.sleep(0.01)


def cpu_children() -> float:
    import resource
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def smcarm(args, out: Path) -> tuple[float, float]:
    """Wall time of one ``python -m smcarm ARGS --out OUT --quiet`` process, and the CPU
    time of it and every process it started."""
    cpu = cpu_children()
    start = time.perf_counter()
    p = subprocess.run([sys.executable, "-m", "smcarm", *args, "--out", str(out), "--quiet"],
                       env=env(), capture_output=True, text=True)
    elapsed = time.perf_counter() - start
    reap()
    if p.returncode not in (0, 1):
        raise SystemExit(f"smcarm {' '.join(args)} failed ({p.returncode}):\n{p.stderr}")
    return elapsed, cpu_children() - cpu


def python(args, environ) -> tuple[float, float, str]:
    """Wall and CPU time (of it and its children) of one ``python ARGS`` process, and its
    stdout."""
    cpu = cpu_children()
    start = time.perf_counter()
    p = subprocess.run([sys.executable, *args], env=environ, capture_output=True, text=True)
    elapsed = time.perf_counter() - start
    reap()
    if p.returncode not in (0, 1):
        raise SystemExit(f"python {' '.join(args)} failed ({p.returncode}):\n{p.stderr}")
    return elapsed, cpu_children() - cpu, p.stdout


def baseline_sources(ref: str, into: Path) -> Path:
    """The package sources of git ``ref``, extracted under ``into``; returns their src/."""
    into.mkdir(parents=True)
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", ref, "src"], check=True,
                             capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(into)], input=archive, check=True)
    return into / "src"


def startup_rows(tmp: Path, repeat: int, ref: str | None, bytecode: bool) -> list[dict]:
    """The start-up table: each command ``repeat`` times on this version and on ``ref``'s,
    alternately, after one untimed run of each (bytecode written, kernels compiled)."""
    pycache = tmp / "pycache" if bytecode else None
    versions = {"this": env(pycache=pycache)}
    if ref:
        versions[ref] = env(baseline_sources(ref, tmp / "baseline"), pycache)
    rows = []
    for name, args, inner, limit in STARTUP:
        got = {v: {"wall": [], "cpu": [], "inner": [], "inner_cpu": []} for v in versions}
        for k in range(repeat + 1):
            for v, environ in versions.items():
                a = [x.replace("{out}", str(tmp / f"startup-{v}-{len(rows)}-{k}")) for x in args]
                wall, cpu, out = python(a, environ)
                if k == 0:
                    continue  # warm-up: writes the bytecode, compiles the kernels
                got[v]["wall"].append(wall)
                got[v]["cpu"].append(cpu)
                if inner:
                    wall_in, cpu_in = out.split()[-2:]
                    got[v]["inner"].append(float(wall_in))
                    got[v]["inner_cpu"].append(float(cpu_in))
        row = {"command": name, "target_s": limit, "inner": inner}
        for v in versions:
            key = "this" if v == "this" else "baseline"
            row[f"{key}_wall_s"] = statistics.median(got[v]["wall"])
            row[f"{key}_cpu_s"] = statistics.median(got[v]["cpu"])
            row[f"{key}_inner_s"] = statistics.median(got[v]["inner"]) if inner else None
            row[f"{key}_inner_cpu_s"] = statistics.median(got[v]["inner_cpu"]) if inner else None
            row[f"{key}_all_wall_s"] = got[v]["wall"]
        measured = row["this_inner_s"] if inner else row["this_wall_s"]
        row["met"] = None if limit is None else measured <= limit
        rows.append(row)
    return rows


def print_startup(rows, ref, repeat, bytecode) -> None:
    base = ref is not None
    head = ["command", "this: wall s", "CPU s"] + (["baseline: wall s", "CPU s", "ratio"] if base
                                                     else []) + ["in-process wall / CPU s", "target", "met"]
    table = [head]
    for r in rows:
        inner = (f"{r['this_inner_s']:.3f} / {r['this_inner_cpu_s']:.3f}"
                 + (f" ({r['baseline_inner_s']:.3f} / {r['baseline_inner_cpu_s']:.3f})" if base
                    else "") if r["inner"] else "")
        line = [r["command"], f"{r['this_wall_s']:.3f}", f"{r['this_cpu_s']:.3f}"]
        if base:
            line += [f"{r['baseline_wall_s']:.3f}", f"{r['baseline_cpu_s']:.3f}",
                     f"{r['baseline_wall_s'] / r['this_wall_s']:.1f}x"]
        target = "" if r["target_s"] is None else (
            f"≤ {r['target_s']:g} s" + (" in-process" if r["inner"] else " in all"))
        line += [inner, target, "" if r["met"] is None else ("yes" if r["met"] else "NO")]
        table.append(line)
    width = [max(len(row[i]) for row in table) for i in range(len(head))]
    for i, row in enumerate(table):
        print("  ".join(x.ljust(w) if j == 0 else x.rjust(w)
                        for j, (x, w) in enumerate(zip(row, width))))
        if i == 0:
            print("  ".join("-" * w for w in width))
    print(f"\nstart-up: medians of {repeat} fresh processes each"
          + (f", alternating with the baseline {ref} (ratio = baseline wall / this wall; "
             "in-process: import smcarm to the loaded scenario, wall / CPU, the baseline's in "
             "brackets)"
             if base else "")
          + ("; bytecode cached" if bytecode else "; bytecode as the environment says")
          + f"; CPU s = user + system of the process and its children; load average {load()}")


def load() -> str:
    try:
        return " ".join(f"{x:.1f}" for x in os.getloadavg())
    except OSError:
        return "?"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=3, help="timed runs per variant (median)")
    ap.add_argument("--json", type=Path, help="also write the numbers as JSON")
    ap.add_argument("--only", help="run only the cases whose name contains this "
                                   "('startup': the start-up table only)")
    ap.add_argument("--startup-repeat", type=int, default=5,
                    help="fresh processes per start-up command and version (median)")
    ap.add_argument("--baseline-ref", default=BASELINE_REF,
                    help=f"git ref of the start-up baseline (default {BASELINE_REF}; 'none': "
                         "no baseline)")
    ap.add_argument("--no-bytecode", action="store_true",
                    help="start-up: keep the environment's PYTHONDONTWRITEBYTECODE")
    args = ap.parse_args(argv)
    cases = [c for c in CASES if not args.only or args.only in c[0]]
    ref = None if args.baseline_ref.lower() == "none" else args.baseline_ref
    rows = []
    counted = subreaper()
    with tempfile.TemporaryDirectory(prefix="smcarm-bench-") as tmp:
        tmp = Path(tmp)
        start = []
        if not args.only or args.only in "startup":
            start = startup_rows(tmp, args.startup_repeat, ref, not args.no_bytecode)
            print_startup(start, ref, args.startup_repeat, not args.no_bytecode)
            if args.only:
                cases = []
            if cases:
                print()
        if not cases:
            if args.json:
                args.json.write_text(json.dumps({"startup": start}, indent=1))
            return 0 if all(r["met"] is not False for r in start) else 1
        print("warming the kernel cache (compiles on the first run of a version) ... ",
              end="", flush=True, file=sys.stderr)
        t, _ = smcarm(["reproduce", "--no-figures"], tmp / "warm")
        print(f"{t:.1f} s", file=sys.stderr)
        before = load()
        for name, cmd, kind, limit in cases:
            times = {True: [], False: []}
            cpus = {True: [], False: []}
            for k in range(args.repeat):
                for figures in (True, False):
                    extra = [] if figures else ["--no-figures"]
                    out = tmp / f"{len(rows)}-{k}-{figures}"
                    wall, cpu = smcarm(cmd + extra, out)
                    times[figures].append(wall)
                    cpus[figures].append(cpu)
            with_f = statistics.median(times[True])
            without = statistics.median(times[False])
            diff = with_f - without
            value = diff if kind == "difference" else with_f
            rows.append({"command": f"smcarm {name}", "no_figures_s": without,
                         "figures_s": with_f, "difference_s": diff, "target": kind,
                         "limit_s": limit, "met": value <= limit,
                         "cpu_no_figures_s": statistics.median(cpus[False]),
                         "cpu_figures_s": statistics.median(cpus[True]),
                         "all_figures_s": times[True], "all_no_figures_s": times[False]})
        after = load()
    head = ("command", "--no-figures (s)", "with figures (s)", "difference (s)", "target", "met",
            "CPU s: no fig / fig")
    table = [head] + [(r["command"], f"{r['no_figures_s']:.2f}", f"{r['figures_s']:.2f}",
                       f"{r['difference_s']:+.2f}",
                       (f"figures add ≤ {r['limit_s']:g} s" if r["target"] == "difference"
                        else f"≤ {r['limit_s']:g} s in all"), "yes" if r["met"] else "NO",
                       f"{r['cpu_no_figures_s']:.1f} / {r['cpu_figures_s']:.1f}")
                      for r in rows]
    width = [max(len(row[i]) for row in table) for i in range(len(head))]
    for i, row in enumerate(table):
        print("  ".join(x.ljust(w) if j in (0, 4) else x.rjust(w)
                        for j, (x, w) in enumerate(zip(row, width))))
        if i == 0:
            print("  ".join("-" * w for w in width))
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    print(f"\nmedians of {args.repeat} runs each, fresh --out per run, warm kernel cache; "
          f"{cores} cores; load average before {before}, after {after}; CPU s = user + system "
          f"time of the command and every process it started"
          + ("" if counted else " (not of orphaned ones: no subreaper here)"))
    if args.json:
        args.json.write_text(json.dumps({"rows": rows, "startup": start, "load_before": before,
                                         "load_after": after, "cores": cores}, indent=1))
    return 0 if all(r["met"] for r in rows) and all(r["met"] is not False for r in start) else 1


if __name__ == "__main__":
    sys.exit(main())
