"""Where a first run's compile time goes: each compiled function's own compile time.

    python benchmarks/bench_compile.py [--top N] [--json FILE] [-- SMCARM ARGS ...]

Runs one smcarm command in this process with an empty kernel cache (default: ``run
physical --controller afstsmc --no-figures --quiet``, the first run the README times;
`bench_first_run.py` times it as a fresh process) and listens to numba's compile
events. For every compiled function it prints its exclusive time -- its own typing,
lowering and code generation, without the functions it compiled on the way (numba
compiles a callee inside its caller's compile) -- and how often it was compiled, then
the command's total wall time and the sum of the compile times.

Run it on two trees (``PYTHONPATH=<tree>/src``) back to back to see where a change
moves compile time: on a shared machine single totals swing by a few seconds, the
per-function rows much less.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time

DEFAULT = ["run", "physical", "--controller", "afstsmc", "--no-figures", "--quiet"]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--top", type=int, default=25, help="rows to print (default 25)")
    parser.add_argument("--json", metavar="FILE", help="write {function: [s, compiles]} here")
    parser.add_argument("command", nargs=argparse.REMAINDER,
                        help="smcarm's arguments after --, default: " + " ".join(DEFAULT))
    args = parser.parse_args(argv)
    command = [a for a in args.command if a != "--"] or DEFAULT
    os.environ["SMCARM_CACHE_DIR"] = tempfile.mkdtemp(prefix="smcarm-cache-")

    from numba.core import event

    stack, own = [], {}

    class Listener(event.Listener):
        def on_start(self, ev):
            f = ev.data["dispatcher"].py_func
            stack.append([f"{f.__module__}.{f.__qualname__}", time.perf_counter(), 0.0])

        def on_end(self, ev):
            name, t0, inner = stack.pop()
            took = time.perf_counter() - t0
            seconds, count = own.get(name, (0.0, 0))
            own[name] = (seconds + took - inner, count + 1)
            if stack:
                stack[-1][2] += took

    event.register("numba:compile", Listener())
    from smcarm import cli

    out = tempfile.mkdtemp(prefix="smcarm-out-")
    if command[0] in ("run", "compare", "reproduce") and "--out" not in command:
        command = [*command, "--out", out]
    t0, cpu0 = time.perf_counter(), time.process_time()
    status = cli.main(command)
    wall, cpu = time.perf_counter() - t0, time.process_time() - cpu0
    rows = sorted(own.items(), key=lambda kv: -kv[1][0])
    print(f"\nsmcarm {' '.join(command)}: exit {status}, {wall:.1f} s wall, {cpu:.1f} s CPU; "
          f"{len(own)} functions compiled in {sum(s for s, _ in own.values()):.1f} s")
    print(f"{'own s':>7}  {'×':>2}  function")
    for name, (seconds, count) in rows[:args.top]:
        print(f"{seconds:7.2f}  {count:2d}  {name}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({name: list(v) for name, v in own.items()}, f, indent=1)
    return status


if __name__ == "__main__":
    sys.exit(main())
