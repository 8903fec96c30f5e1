"""The ``smcarm sweep`` and ``smcarm tune`` subcommands: parse, call the API, print.

`register` adds them to the main parser; each sets ``handler``. Dask and Optuna are
imported only when a command runs, so ``smcarm --help`` stays fast.
"""

from __future__ import annotations

import sys
from pathlib import Path

from smcarm.output_folder import out_dir

SWEEP_EPILOG = ("LAW is uniform(a,b), log_uniform(a,b), normal(mu,sigma), "
                "truncnormal(mu,sigma,lo,hi), lognormal(mu,sigma), choice(v1,v2,...) or "
                "grid(a,b,n); PATH any scenario field, one element as arm.masses[1]; a "
                "scalar law on a per-joint list sets every joint. The scenario's [sweep] "
                "table gives the defaults; the command line wins (--vary replaces "
                "[sweep.vary]).")


def register(sub) -> None:
    """Add ``sweep`` and ``tune`` to the subparsers ``sub`` of the main parser."""
    s = sub.add_parser("sweep", help="Monte Carlo sweep of a scenario's uncertainty on Dask",
                       epilog=SWEEP_EPILOG)
    s.add_argument("scenario", metavar="SCENARIO")
    s.add_argument("--samples", type=_count, metavar="N",
                   help="random draws (per grid point with grid laws); default [sweep].samples")
    s.add_argument("--vary", action="append", default=[], metavar="PATH=LAW",
                   help="vary a field (repeatable; replaces [sweep.vary]), e.g. "
                        "arm.masses[1]=uniform(1.2,1.8)")
    s.add_argument("--controller", action="append", default=[], metavar="LABEL",
                   help="compare only these controllers (repeatable; default all): labels of the scenario, or registered controllers (added with their default gains)")
    s.add_argument("--seed", type=_seed, metavar="S", help="seed of the samples")
    _cluster(s)
    s.add_argument("--chunk-size", type=_count, metavar="N",
                   help="samples per task (default: about 4 tasks per worker)")
    s.add_argument("--out", type=out_dir, metavar="DIR",
                   help="output folder (default ./smcarm-out/<name>-sweep)")
    s.add_argument("--resume", action="store_true", help="continue the sweep in DIR")
    s.add_argument("--quiet", action="store_true", help="no progress bar or final line")
    s.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario field (repeatable)")
    s.set_defaults(handler=cmd_sweep)

    t = sub.add_parser("tune", help="tune a controller's gains with Optuna on Dask")
    t.add_argument("scenario", metavar="SCENARIO")
    t.add_argument("--controller", required=True, metavar="LABEL",
                   help="the controller to tune: a label of the scenario, or any registered controller (added with its default gains)")
    t.add_argument("--trials", type=_count, metavar="N", help="trials (default [tune].trials or 50)")
    t.add_argument("--objective", metavar="EXPR",
                   help="a metric (its sum over the joints), a weighted sum such as "
                        "IAE+0.01*energy, or several separated by commas for a Pareto front")
    t.add_argument("--robust", type=_count0, metavar="N",
                   help="score each trial on N samples of the scenario's sweep (p90)")
    t.add_argument("--seed", type=_seed, metavar="S", help="seed of the sampler")
    _cluster(t)
    t.add_argument("--out", type=out_dir, metavar="DIR",
                   help="output folder (default ./smcarm-out/<name>-tune-<label>)")
    t.add_argument("--resume", action="store_true", help="continue the study in DIR")
    t.add_argument("--quiet", action="store_true", help="no progress bar or final line")
    t.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario field (repeatable)")
    t.set_defaults(handler=cmd_tune)


def _cluster(p):
    p.add_argument("--workers", type=_workers, metavar="W",
                   help="local worker processes (default: the machine's cores)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="an existing Dask scheduler: tcp://127.0.0.1:PORT, or tls://HOST:PORT")
    p.add_argument("--tls-config", type=Path, metavar="FILE",
                   help="TOML with ca_file, cert, key for a tls:// scheduler")
    p.add_argument("--plain-tcp", action="store_true",
                   help="accept a tcp:// scheduler on the loopback, which authenticates "
                        "nobody (any process of this machine can use it)")


def _count(text: str) -> int:
    return _whole(text, 1)


def _workers(text: str) -> int:
    import argparse

    from smcarm.study.spec import SpecError, check_workers
    try:
        return check_workers(_whole(text, 1), "")
    except SpecError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _count0(text: str) -> int:
    return _whole(text, 0)


def _seed(text: str) -> int:
    return _whole(text, 0)


def _whole(text: str, low: int) -> int:
    import argparse
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number >= {low}, got {text!r}") from None
    if value < low:
        raise argparse.ArgumentTypeError(f"must be a whole number >= {low}, got {text!r}")
    return value


def cmd_sweep(args) -> int:
    from smcarm.scenario.schema import adding_note, load_adding
    from smcarm.output_folder import default_out
    from smcarm.studies import sweep

    sc, added = load_adding(args.scenario, args.overrides, args.controller or ())
    if added:
        print(adding_note(sc, added, args.scenario), file=sys.stderr)
    out = args.out or default_out(f"{sc.name}-sweep")
    try:
        table = sweep(sc, vary=args.vary, samples=args.samples, seed=args.seed,
                      controllers=args.controller or None, workers=args.workers,
                      scheduler=args.scheduler, tls_config=args.tls_config,
                      plain_tcp=args.plain_tcp, out=out,
                      resume=args.resume, chunk_size=args.chunk_size,
                      progress=False if args.quiet else None)
    except KeyboardInterrupt:
        print(f"smcarm: interrupted; finished chunks are kept in {out}: continue with "
              f"--resume", file=sys.stderr)
        return 130
    failed = int((table["status"] != "ok").sum())
    print(f"{table['sample'].nunique()} samples × {table['controller'].nunique()} controllers: "
          f"{len(table) - failed} runs ok, {failed} not")
    print(f"table: {out / 'samples.parquet'}; report: {out / 'report.html'} "
          f"(and report.md, summary.csv)")
    return 0


def cmd_tune(args) -> int:
    from smcarm.scenario.schema import adding_note, load_adding
    from smcarm.output_folder import default_out
    from smcarm.studies import tune

    sc, added = load_adding(args.scenario, args.overrides, [args.controller])
    if added:
        print(adding_note(sc, added, args.scenario), file=sys.stderr)
    out = args.out or default_out(f"{sc.name}-tune-{args.controller}")
    try:
        table = tune(sc, controller=args.controller, trials=args.trials,
                     objective=args.objective, robust=args.robust, seed=args.seed,
                     workers=args.workers, scheduler=args.scheduler,
                     tls_config=args.tls_config, plain_tcp=args.plain_tcp, out=out,
                     resume=args.resume,
                     progress=False if args.quiet else None)
    except KeyboardInterrupt:
        print(f"smcarm: interrupted; the study is kept in {out}: continue with --resume",
              file=sys.stderr)
        return 130
    a = table.attrs
    if a["best_number"] < 0:
        print(f"no feasible trial in {len(table)}: every one failed a run or a torque limit; "
              f"see {out / 'trials.csv'}")
        return 1
    values = ", ".join(f"{n} {v:.4g} (preset {p:.4g})" for n, v, p in
                       zip(a["objectives"], a["best_values"], a["preset_values"]))
    print(f"best of {len(table)} trials (trial {a['best_number']}): {values}")
    print("gains: " + ", ".join(f"{k} = {v:.4g} (preset {a['preset_params'][k]:.4g})"
                                for k, v in a["best_params"].items()))
    print(f"scenario: {out / 'best.toml'}; trials: {out / 'trials.csv'}; report: "
          f"{out / 'report.html'}")
    return 0
