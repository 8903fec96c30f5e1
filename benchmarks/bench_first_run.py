"""The first-run times the README and the docs state, measured: each documented command
as a fresh process with an empty kernel cache, then once more with the cache warm.

    python benchmarks/bench_first_run.py [--skip-reproduce] [--json FILE]

Rows (each in its own empty output folder, from a temporary working directory):

* ``smcarm run physical --controller afstsmc --no-figures``, empty cache: the first
  compile of the kernels a run uses (the README's "The first run compiles the numerical
  kernels it uses (about N s on 2 cores: C s measured ...)", within 20 %);
* the same with the cache warm: "later runs start in about a second" is this row's
  wall time minus the simulation;
* ``smcarm reproduce``, empty cache, figures included: the README's first command after
  the install (docs/getting-started.md and docs/guide/cli.md state its wall time).

Wall and CPU seconds (user + system of the command and every process it started) are
printed side by side; on a shared machine the wall time grows with the load, the CPU
time much less. The stated ranges are read from README.md, and each row says whether
its measurement lies inside the range the text gives. Nothing fails when it does not:
the text is then to be corrected to what this script prints.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def timed(args, env, cwd):
    """(wall s, CPU s of the child and its children, exit status) of one process."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "smcarm", *args], env=env, cwd=cwd,
                          stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    if proc.returncode != 0:
        sys.exit(f"smcarm {' '.join(args)} failed ({proc.returncode}):\n{proc.stderr}")
    return wall, cpu


#: How far from the README's "about N s" a measurement may lie and still be "about" it.
ABOUT = 0.2


def stated_compile_range(readme: str):
    """(low, high) seconds of the README's "compiles the numerical kernels it uses (about
    N s": N within `ABOUT`."""
    m = re.search(r"compiles the numerical kernels it uses \(about (\d+) s", readme)
    return (float(m.group(1)) * (1 - ABOUT), float(m.group(1)) * (1 + ABOUT)) if m else None


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--skip-reproduce", action="store_true",
                    help="leave out the cold `smcarm reproduce` (2-4 min)")
    ap.add_argument("--json", type=Path, help="also write the rows to this file")
    args = ap.parse_args(argv)
    rows = {}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        env = {**os.environ, "SMCARM_CACHE_DIR": str(tmp / "cache")}
        run = ["run", "physical", "--controller", "afstsmc", "--no-figures", "--quiet"]
        rows["run, empty cache"] = timed([*run, "--out", str(tmp / "cold")], env, tmp)
        rows["run, warm cache"] = timed([*run, "--out", str(tmp / "warm")], env, tmp)
        if not args.skip_reproduce:
            env = {**env, "SMCARM_CACHE_DIR": str(tmp / "cache-reproduce")}
            rows["reproduce, empty cache"] = timed(["reproduce", "--quiet", "--out",
                                                    str(tmp / "reproduce")], env, tmp)
    stated = stated_compile_range((ROOT / "README.md").read_text(encoding="utf-8"))
    load = os.getloadavg()[0]
    print(f"first-run times (load average {load:.1f} on {os.cpu_count()} CPUs)")
    print(f"    {'command':26s} {'wall s':>8s} {'CPU s':>8s}")
    for name, (wall, cpu) in rows.items():
        print(f"    {name:26s} {wall:8.1f} {cpu:8.1f}")
    wall = rows["run, empty cache"][0]
    if stated is None:
        print("    README.md states no compile time (\"compiles the numerical kernels it uses "
              "(about N s\")")
    else:
        inside = stated[0] <= wall <= stated[1]
        print(f"    README.md states about {sum(stated) / 2:.0f} s for the first run "
              f"({stated[0]:.0f}-{stated[1]:.0f} s): "
              f"{wall:.1f} s measured is {'inside' if inside else 'OUTSIDE'} it")
    if args.json:
        args.json.write_text(json.dumps({k: {"wall_s": w, "cpu_s": c}
                                         for k, (w, c) in rows.items()}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
