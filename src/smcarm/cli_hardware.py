"""``smcarm validate`` and ``smcarm estimate``: the command-line side of `smcarm.validate`
and `smcarm.estimator_comparison` (registered into the main parser by `register`, dispatched
through `COMMANDS`, so `smcarm.cli` needs two lines for them)."""

from __future__ import annotations

import sys


def register(subparsers) -> None:
    """Add the ``validate`` subcommand to the main parser's ``subparsers``."""
    from smcarm.validate import CHECKED, Q_TOL, REL_TOL, SHADOW_DELTA, SHADOWS, SPREAD_FACTOR

    p = subparsers.add_parser(
        "validate", help="run each controller on smcarm's plant and on MuJoCo's and compare",
        description=(f"Run each controller of SCENARIO on the compiled simulator and on MuJoCo "
                     f"integrating the same arm, and print per controller and joint the largest "
                     f"trajectory difference and each index's relative difference. Exit 0 when "
                     f"they agree (max|Δq| <= {Q_TOL:g} rad; {', '.join(CHECKED)} within "
                     f"{100 * REL_TOL:g} %, or within {SPREAD_FACTOR:g} x their spread over "
                     f"{SHADOWS} smcarm runs from initial positions moved by <= "
                     f"{SHADOW_DELTA:g} rad where the loop is that sensitive), 1 when not, 2 for a scenario that cannot be "
                     f"validated (the thesis's printed and code models are no rigid body). "
                     f"MuJoCo's step: --set plant.timestep=1e-5 --set plant.integrator=RK4."))
    p.add_argument("scenario", metavar="SCENARIO")
    p.add_argument("--controller", metavar="NAME", help="only this controller of the scenario")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario field (repeatable)")
    p.add_argument("--quiet", action="store_true", help="no progress display")

    e = subparsers.add_parser(
        "estimate", help="compare exact state, finite difference and EKF for each controller",
        description=("Run each controller of SCENARIO three ways -- exact state, the encoder "
                     "(sensors.encoder_counts) with a filtered finite difference "
                     "(sensors.cutoff), the encoder with the EKF (sensors.ekf_*) -- and print IAE, "
                     "the torque's total variation and the RMS velocity-estimate error per joint. "
                     "--markdown FILE also writes the table as a Markdown section."))
    e.add_argument("scenario", metavar="SCENARIO")
    e.add_argument("--controller", metavar="NAME", help="only this controller of the scenario")
    e.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario field (repeatable)")
    e.add_argument("--markdown", metavar="FILE", help="also write the table as Markdown")
    e.add_argument("--quiet", action="store_true", help="no progress display")


def _labels(sc, name):
    labels = list(sc.controllers)
    if name:
        if name not in sc.controllers:
            raise ValueError(f"--controller must be one of {', '.join(labels)} (the scenario's "
                             f"controllers), got {name!r}")
        labels = [name]
    return labels


def cmd_validate(args) -> int:
    from smcarm.scenario import load
    from smcarm.validate import (REL_TOL, Q_TOL, SHADOWS, SPREAD_FACTOR, check_scenario,
                                 describe, table, validate)

    sc = load(args.scenario, args.overrides)
    check_scenario(sc)
    labels = _labels(sc, args.controller)
    progress = None if args.quiet else (lambda m: print(m, file=sys.stderr, flush=True))
    agreements = validate(sc, labels, progress)
    print(f"validate {sc.name}: {describe(sc)}")
    for line in table(agreements):
        print(line)
    print(f"relative differences (MuJoCo - smcarm) / |smcarm|; tolerances: max|Δq| <= {Q_TOL:g} rad, "
          f"indices within max({100 * REL_TOL:g} %, {SPREAD_FACTOR:g} x the spread of {SHADOWS} "
          f"shadow runs) except TV (shown, not checked)")
    bad = [a for a in agreements if not a.ok]
    for a in bad:
        print(f"smcarm validate: {a.label}: {a.reason}", file=sys.stderr)
    print("agree" if not bad else f"differ: {', '.join(a.label for a in bad)}")
    return 1 if bad else 0


def cmd_estimate(args) -> int:
    from pathlib import Path

    from smcarm._io import atomic_text
    from smcarm.estimator_comparison import check, compare, markdown, table
    from smcarm.scenario import load

    sc = load(args.scenario, args.overrides)
    if not sc.sensors.quantised and "sensors" not in sc.raw:
        # a scenario with no measurement chain (every preset): a common 12-bit encoder
        sc = load(args.scenario, [*args.overrides, "sensors.encoder_counts=4096"])
        print(f"smcarm: note: scenario {sc.name} has no encoder; estimating with 4096 counts/rev "
              f"on every joint (--set sensors.encoder_counts=N for yours)", file=sys.stderr)
    check(sc)
    labels = _labels(sc, args.controller)
    progress = None if args.quiet else (lambda m: print(m, file=sys.stderr, flush=True))
    rows = compare(sc, labels, progress)
    s = sc.sensors
    print(f"estimate {sc.name}: {sc.settings.rate:g} Hz, encoder {s.encoder_counts} counts/rev "
          f"({s.encoder_side} side), difference cut-off {s.cutoff:g} Hz, EKF bandwidth "
          f"{s.ekf_bandwidth:g} Hz{' with disturbance' if s.ekf_disturbance else ''}, delay {s.delay}, "
          f"jitter {s.jitter:g} s; values per joint")
    for line in table(rows):
        print(line)
    if args.markdown:
        atomic_text(Path(args.markdown), markdown(rows, f"Measurement chain and estimator: {sc.name}"))
        print(f"markdown: {args.markdown}")
    return 1 if any(r.status != "ok" for r in rows) else 0


COMMANDS = {"validate": cmd_validate, "estimate": cmd_estimate}
