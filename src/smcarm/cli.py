"""The `smcarm` command line: parse arguments, call the layers, nothing else.

Exit codes: 0 ok, 1 a run failed or diverged, 2 bad input, usage or an output folder
that cannot be used (one line on stderr starting ``smcarm: error:``, no traceback,
checked before any simulation), 130 interrupted (finished runs are kept, and the
same command with the same --out continues from them).
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import textwrap
import threading
import time
import warnings
from pathlib import Path

from smcarm.cli_errors import UsageError

EPILOG = ("SCENARIO is a shipped preset (thesis-code, thesis-corrected, physical, "
          "physical-motors, ur5, panda, ur5-pick-place, panda-pick-place) "
          "or a path to a .toml file. --set KEY=VALUE overrides any field, e.g. "
          "--set arm.masses=[1,2] --set simulation.rate=20000 --set controllers.smc.K=[30,30]")

OUT_HELP = ("Each run is saved as DIR/runs/LABEL.npz (uncompressed NumPy arrays, about 3.5 MB "
            "for a 10 s run with 10 001 output rows) with its metrics; output rows are kept "
            "to at most 200 000 per run (the output spacing is raised, and said so, beyond "
            "that). A rerun with the same --out reuses the runs whose scenario, settings and "
            "version match.")

FORMATS = ("png", "svg", "pdf")
EXPORTS = ("csv", "mat")


class Interrupted(Exception):
    """Ctrl-C, with the line that says what was kept."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2, no usage dump
        raise UsageError(f"{message} (see {self.prog} --help)")


def _choices(name: str, allowed):
    def parse(text: str) -> tuple[str, ...]:
        items = tuple(x.strip().lower().lstrip(".") for x in text.split(",") if x.strip())
        bad = [x for x in items if x not in allowed]
        if bad or not items:
            raise argparse.ArgumentTypeError(
                f"{name} must be a comma-separated list of {', '.join(allowed)}, got {text!r}")
        return tuple(dict.fromkeys(items))
    return parse


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="smcarm", description="Design, simulate and compare robust controllers "
                "for uncertain robot arms; reproduce the 2022 AF-STSMC thesis.", epilog=EPILOG)
    from smcarm import __version__
    from smcarm.output_folder import out_dir
    p.add_argument("--version", action="version", version=f"smcarm {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    def common(sp, out=True):
        sp.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="override a scenario field (repeatable)")
        if out:
            sp.add_argument("--out", type=out_dir, metavar="DIR",
                            help="output folder (default ./smcarm-out/<name>). " + OUT_HELP)
            sp.add_argument("--overwrite", action="store_true",
                            help="replace the results of another scenario in --out")
            sp.add_argument("--quiet", action="store_true", help="no progress display")
            sp.add_argument("--no-figures", action="store_true",
                            help="skip the figures (the report is still written)")
            sp.add_argument("--format", dest="formats", type=_choices("--format", FORMATS),
                            metavar="png,svg,pdf",
                            help="figure formats (default: the scenario's outputs.formats, png)")

    r = sub.add_parser("run", help="simulate a scenario's controllers", epilog=EPILOG)
    r.add_argument("scenario", metavar="SCENARIO")
    r.add_argument("--controller", metavar="NAME",
                   help="only this controller: a label of the scenario, or any registered "
                        "controller (added with its default gains)")
    r.add_argument("--animate", action="store_true",
                   help="also write animation.html, a 3-D view of the run (and a GIF of it for "
                   "a planar two-link arm)")
    r.add_argument("--export", type=_choices("--export", EXPORTS), metavar="csv,mat",
                   help="also write each run's trajectories as CSV and/or MATLAB .mat")
    common(r)
    c = sub.add_parser("compare", help="simulate all controllers and compare them", epilog=EPILOG)
    c.add_argument("scenario", metavar="SCENARIO")
    c.add_argument("--animate", action="store_true",
                   help="also write animation.html, a 3-D view of the runs, one controller at a "
                   "time (and a GIF of each for a planar two-link arm)")
    c.add_argument("--export", type=_choices("--export", EXPORTS), metavar="csv,mat",
                   help="also write each run's trajectories as CSV and/or MATLAB .mat")
    common(c)
    rp = sub.add_parser("reproduce", help="regenerate the thesis's figures and tables with an "
                        "honest report", epilog=EPILOG)
    rp.add_argument("presets", nargs="*", metavar="PRESET",
                    help="presets to reproduce (default: thesis-code thesis-corrected physical)")
    rp.add_argument("--no-convergence", action="store_true",
                    help="skip the convergence study and the variant runs (faster)")
    rp.add_argument("--robustness", type=int, default=0, metavar="N",
                    help="add a robustness section: N samples of each preset's [sweep] "
                         "(smcarm sweep; default 0, off)")
    common(rp)
    s = sub.add_parser("show", help="print the resolved scenario as TOML", epilog=EPILOG)
    s.add_argument("scenario", metavar="SCENARIO")
    common(s, out=False)
    sub.add_parser("presets", help="list the shipped scenario presets")
    ct = sub.add_parser("controllers", help="list the registered controllers (built-in and "
                        "--plugin), or one controller's gains and presets")
    ct.add_argument("controller", nargs="?", metavar="NAME",
                    help="a registered controller: print its gains (unit, per joint, allowed, "
                         "default, meaning) and presets")
    sub.add_parser("robots", help="list the arms [arm] robot = NAME accepts: the shipped "
                   "models and the example-robot-data catalogue (smcarm[robots])")
    pl = sub.add_parser("plot", help="draw saved runs (RUN.npz) as figures", epilog=EPILOG)
    pl.add_argument("runs", nargs="+", type=Path, metavar="RUN.npz",
                    help="runs saved by run/compare (DIR/runs/LABEL.npz); several are drawn "
                         "together, one line each")
    pl.add_argument("--quantity", dest="quantities", action="append", metavar="NAME",
                    help="what to draw (repeatable): tracking, error, torque, ... (an unknown "
                         "name lists them); default every one the runs have")
    pl.add_argument("--out", type=Path, metavar="DIR",
                    help="output folder (default ./smcarm-out/plot-<first run's name>)")
    pl.add_argument("--format", dest="formats", type=_choices("--format", FORMATS),
                    metavar="png,svg,pdf", help="figure formats (default png)")
    pl.add_argument("--overwrite", action="store_true",
                    help="replace the figures of other runs that smcarm plot wrote in --out")
    from smcarm.cli_hardware import register; register(sub)  # noqa: E702  validate, estimate
    from smcarm.study.cli import register as register_study
    register_study(sub)  # sweep, tune: each sets its own handler
    from smcarm.task.cli import register as register_plan
    register_plan(sub)  # plan: a task's timing for energy against cycle time
    for sp in sub.choices.values():  # every command may use controllers of a plugin
        sp.add_argument("--plugin", dest="plugins", action="append", default=[],
                        metavar="MODULE",
                        help="load controllers from a module name or a .py file (repeatable); "
                             "a scenario can then name them in type = \"...\"")
    return p


def main(argv: list[str] | None = None) -> int:
    try:
        args = build_parser().parse_args(argv)
        if args.command is None:
            build_parser().print_help()
            return 2
        if args.plugins:
            from smcarm.plugins import load_plugin
            for spec in args.plugins:
                load_plugin(spec)
        if args.command in ("run", "compare", "reproduce") and not args.no_figures:
            from smcarm.report.writer import warm_up
            # the figure workers' server imports matplotlib while we simulate
            warm_up(mathtext=args.command == "reproduce")
        with warnings.catch_warnings():
            warnings.showwarning = _warning_line(warnings.showwarning)
            return (getattr(args, "handler", None) or COMMANDS[args.command])(args)
    except (UsageError, ValueError) as exc:  # ScenarioError, OutputError, parameter checks
        print(f"smcarm: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except Interrupted as exc:
        print(exc, file=sys.stderr)
        return 130
    except KeyboardInterrupt:
        print("smcarm: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # stdout closed early (smcarm presets | head): stop quietly
        import os
        try:
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        except (OSError, ValueError):
            pass
        return 141
    except OSError as exc:  # e.g. the disk filled up while writing
        print(f"smcarm: error: {_one_line(exc)}", file=sys.stderr)
        return 2


def console() -> None:
    """The `smcarm` script and ``python -m smcarm``: `main`, then leave without the
    interpreter's teardown, which costs numba's runtime about 0.3 s. By then every
    output file is written (atomically) and closed, the worker pools are shut down,
    and both streams are flushed here."""
    try:
        code = main()
    except SystemExit as exc:  # --help, --version
        code = exc.code
    if code is None:
        code = 0
    elif not isinstance(code, int):
        print(code, file=sys.stderr)
        code = 1
    try:
        sys.stdout.flush()
        sys.stderr.flush()
    except (OSError, ValueError):
        pass
    if "smcarm.report.writer" in sys.modules:
        sys.modules["smcarm.report.writer"].stop_server()
    import os
    os._exit(code)


def _one_line(exc) -> str:
    return " ".join(str(exc).split())


def _warning_line(show):
    """``warnings.showwarning`` that writes smcarm's own warnings (an impossible inertia,
    what a xacro file says) as one line, ``smcarm: warning: ...``, and hands the others
    to ``show``."""
    def showwarning(message, category, filename, lineno, file=None, line=None):
        if category.__module__.split(".")[0] == "smcarm":
            print(f"smcarm: warning: {_one_line(message)}", file=sys.stderr)
        else:
            show(message, category, filename, lineno, file, line)
    return showwarning


# -- shared pieces -----------------------------------------------------------------------------

class _Progress:
    """Progress on stderr: one updating line on a terminal, plain lines otherwise."""

    def __init__(self, args):
        self.on = not getattr(args, "quiet", False)
        self.tty = sys.stderr.isatty()
        self.open = False

    def __call__(self, message: str):
        if not self.on:
            return
        if self.tty:
            print(f"\r\033[K{message}", end="", file=sys.stderr, flush=True)
            self.open = True
        else:
            print(message, file=sys.stderr, flush=True)

    def end(self):
        if self.open:
            print(file=sys.stderr, flush=True)
            self.open = False

    def note(self, message: str):
        """A line that stays (also with --quiet: it says something the user must know)."""
        self.end()
        print(message, file=sys.stderr, flush=True)


def _compile_note(progress: _Progress, jobs):
    from smcarm.experiment import needs_compiling
    if progress.on and jobs and needs_compiling(jobs):
        progress.note("smcarm: compiling the simulation kernels (first run of this version; "
                      "about a minute on 2 cores, cached for later runs)")


def _figure_progress(progress: _Progress, started: float):
    def show(done: int, total: int, stem: Path):
        if progress.tty or done == total or done == 1:
            progress(f"figures [{done}/{total}] {stem.name} ({time.perf_counter() - started:.1f} s)")
    return show


def _figures_failed(progress: _Progress, exc: BaseException):
    progress.note(f"smcarm: warning: the figures could not be drawn "
                  f"({type(exc).__name__}: {_one_line(exc)}); the report is written without them")


def _interrupted(kept: int, out: Path) -> Interrupted:
    if kept:
        what = (f"the {kept} finished run{'s are' if kept != 1 else ' is'} kept in "
                f"{out / 'runs'}")
        return Interrupted(f"smcarm: interrupted; {what}; rerun the same command with "
                           f"--out {out} to continue from them")
    return Interrupted(f"smcarm: interrupted; no run had finished, so nothing is kept in {out}")


# -- commands ---------------------------------------------------------------------------------

def cmd_show(args) -> int:
    from smcarm.scenario import load, to_toml
    sys.stdout.write(to_toml(load(args.scenario, args.overrides), studies=True))
    return 0


def cmd_presets(args) -> int:
    from smcarm.scenario import load, preset_names
    names = preset_names()
    width = max(map(len, names)) + 2
    columns = max(40, shutil.get_terminal_size((100, 24)).columns)
    for name in names:
        text = " ".join(load(name).description.split())
        lines = textwrap.wrap(text, width=columns - width, break_on_hyphens=False,
                              break_long_words=False) or [""]
        print(f"{name:{width}s}{lines[0]}")
        for line in lines[1:]:
            print(" " * width + line)
    return 0


def cmd_controllers(args) -> int:
    """The registered controllers (name, label, source, gains), or one's gains table,
    all read from the classes' declarations."""
    from smcarm.control.registry import SOURCES
    from smcarm.plugins import known
    controllers = known()
    if args.controller is None:
        rows = [(name, cls.label, SOURCES.get(name, "?"),
                 " ".join(g.name for g in cls.gains()) or "(not declared)")
                for name, cls in controllers.items()]
        head = ("name", "label", "source", "gains")
        widths = [max(len(r[i]) for r in (head, *rows)) for i in range(3)]
        for r in (head, *rows):
            print("  ".join(x.ljust(w) for x, w in zip(r[:3], widths)) + "  " + r[3])
        return 0
    if args.controller not in controllers:
        raise UsageError(f"controller {args.controller!r} is not registered; registered: "
                         f"{', '.join(controllers)} (a plugin's: --plugin MODULE)")
    cls = controllers[args.controller]
    print(f"{cls.name}: {cls.label} ({SOURCES.get(cls.name, '?')})")
    rows = [("gain", "unit", "per joint", "allowed", "default", "meaning")]
    for g in cls.gains():
        unit = g.unit or "-"
        if g.inertia and g.acceleration_unit:
            unit += f" ({g.acceleration_unit} in acceleration units)"
        rows.append((g.name, unit, "per joint" if g.per_joint else "one number",
                     g.describe_constraint().replace("`", ""), _shown(g.default), g.doc))
    widths = [max(len(r[i]) for r in rows) for i in range(5)]
    for r in rows:
        print("  ".join(x.ljust(w) for x, w in zip(r[:5], widths)) + "  " + r[5])
    if cls.presets:
        print(f"presets: {', '.join(cls.presets)}")
    try:  # with its default fields (the fuzzy laws' blocks follow their basis)
        blocks = cls().state_blocks()
    except Exception:  # noqa: BLE001 -- a plugin whose fields have no defaults
        blocks = cls.states
    if blocks:
        print("state: " + ", ".join(f"{name} ({k} per joint)" if k != 1 else f"{name}1 … {name}n"
                                    for name, k in blocks))
    return 0


def _shown(value) -> str:
    from smcarm.control.gains_table import default_text
    return default_text(value)


def cmd_robots(args) -> int:
    """The shipped models, then the catalogue: name, joints, source file, available."""
    from smcarm.model import catalogue, robots
    rows = [(name, str(robots.shipped(name).n_joints),
             f"smcarm (model/data/{name}.urdf)" if name in ("ur5", "panda") else "smcarm",
             "yes") for name in robots.SHIPPED]
    folder = catalogue.robots_folder()
    for row in catalogue.listing():
        rows.append((row["name"], str(row["joints"]), f"example-robot-data ({row['file']})",
                     "yes" if row["available"] else "no"))
    head = ("name", "joints", "source", "available")
    widths = [max(len(r[i]) for r in (head, *rows)) for i in range(len(head))]
    for r in (head, *rows):
        print("  ".join(x.ljust(w) for x, w in zip(r, widths)).rstrip())
    print()
    print(f"example-robot-data: {folder}" if folder is not None
          else f"example-robot-data is not installed: {catalogue.INSTALL}")
    return 0


def _scenario_for_run(args):
    """The scenario, with ``--controller NAME`` added from the registry if it lacks it."""
    from smcarm.plugins import known
    from smcarm.scenario.schema import adding_note, load_adding

    name = getattr(args, "controller", None)
    sc, added = load_adding(args.scenario, args.overrides, [name] if name else [])
    if not name:
        return sc, list(sc.controllers), None
    if name in sc.controllers:
        return sc, [name], adding_note(sc, added, args.scenario)
    controllers = known()
    raise UsageError(f"--controller must be one of {', '.join(sc.controllers)} (the scenario's "
                     f"controllers) or {', '.join(c for c in controllers if c not in sc.controllers)}"
                     f" (added with default gains), got {name!r}")


def cmd_run(args, compare: bool = False) -> int:
    from smcarm import __version__, experiment, output_folder

    sc, labels, added = _scenario_for_run(args)
    jobs = experiment.plan_scenario(sc, labels)  # refuses what cannot be met, before anything
    out = args.out or output_folder.default_out(sc.name)
    identity = {"command": "run", "scenario": sc.name, "version": __version__,
                "key": output_folder.scenario_key(sc, controllers=False)}
    progress = _Progress(args)
    figures = not args.no_figures and sc.outputs.figures
    formats = args.formats or sc.outputs.formats
    with output_folder.OutputFolder(out, identity, overwrite=args.overwrite) as folder:
        for note in filter(None, [added, *(j.note for j in jobs)]):
            progress.note(f"smcarm: note: {note}" if not note.startswith("smcarm:") else note)
        from smcarm.report.writer import FigureWriter
        writer = FigureWriter.start() if figures else None
        try:
            paths = {job.label: folder.run_path(job.label) for job in jobs}
            fresh = [job for job in jobs if not folder.reusable(paths[job.label], job.key)]
            _compile_note(progress, fresh)
            kept = []

            def save(run):
                run.result.save(paths[run.label], key=run.key)
                kept.append(run.label)

            start = time.perf_counter()
            try:
                runs = experiment.run_many(
                    jobs, progress, on_done=save,
                    reuse=lambda job: folder.reuse(paths[job.label], job.key))
                elapsed = time.perf_counter() - start
                progress.end()
                _write_run_outputs(sc, runs, folder, paths, writer, progress, formats=formats,
                                   animate=args.animate, exports=args.export or (),
                                   command="compare" if compare else "run", elapsed=elapsed,
                                   notes=[j.note for j in jobs if j.note])
            except KeyboardInterrupt:  # while running, or while writing the figures
                progress.end()
                raise _interrupted(len(kept) + len(jobs) - len(fresh), out) from None
        finally:
            if writer is not None:
                writer.close()
    failed = [r for r in runs if not r.result.ok]
    for run in failed:
        print(f"smcarm: {run.label}: {run.result.message}", file=sys.stderr)
    return 1 if failed else 0


def cmd_compare(args) -> int:
    return cmd_run(args, compare=True)


def _write_run_outputs(sc, runs, folder, paths, writer, progress, *, formats, animate, exports,
                       command, elapsed, notes):
    from smcarm._io import atomic_text
    from smcarm.report import run_report
    from smcarm.scenario import to_toml
    from smcarm.simulation.result import finite_json

    out = folder.path
    print(run_report.results_text(sc, runs), flush=True)  # results first
    records = [r for run in runs for r in run.records()]
    atomic_text(out / "metrics.json", json.dumps(finite_json(records), indent=1, allow_nan=False))
    atomic_text(out / "metrics.csv", run_report.records_csv(records))
    atomic_text(out / "scenario.toml", to_toml(sc))
    for run in runs:
        if exports:
            run.result.export(paths[run.label].with_suffix(""), exports)
    written = {}
    if writer is not None:
        jobs = run_report.figure_jobs(sc, runs, out / "figures", paths, formats)
        _clear_figures(folder, jobs)
        started = time.perf_counter()
        try:
            written = writer.write(jobs, _figure_progress(progress, started))
        except Exception as exc:  # noqa: BLE001 -- the runs and their report still count
            _figures_failed(progress, exc)
        progress.end()
    animation = None
    if animate or sc.outputs.animation:
        animation = _write_animation(sc, runs, out, command)
    doc = run_report.build(sc, runs, written, out, command=command, elapsed=elapsed, notes=notes,
                        animation=animation)
    atomic_text(out / "report.md", doc.markdown())
    atomic_text(out / "report.html", doc.html(out))
    print(f"report: {out / 'report.html'} (and report.md); outputs in {out}")


def _write_animation(sc, runs, out, command):
    """``animation.html`` (the 3-D view, any arm) of the runs that completed, and a GIF of
    each for a planar two-link arm; the page's path, or None where no run completed."""
    from smcarm.report import view3d

    done = [run for run in runs if run.result.completed]
    if sc.plant.is_two_link_planar:
        from smcarm.report.animation import animate as gif
        for run in done:
            gif(run.result, sc.plant, out / f"{run.label}.gif")
    if not done:
        return None
    return view3d.write(out / "animation.html", [(run.label, run.result) for run in done],
                        sc.plant, f"smcarm {command}: {sc.name}")


def _clear_figures(folder, jobs):
    """Remove the figures under ``figures/`` that an earlier command wrote (the folder's
    manifest lists them) and this one does not write (other controllers); a file
    smcarm did not write stays."""
    keep = {p for job in jobs for p in job.paths()}
    figures = folder.path / "figures"
    folder.remove(p for p in folder.listed() if figures in p.parents and p not in keep
                  and p.suffix.lstrip(".") in FORMATS)


def cmd_reproduce(args) -> int:
    from smcarm import __version__, output_folder
    from smcarm.report import run_report
    from smcarm.thesis import tables
    from smcarm.thesis.report import preset_figure_jobs, write_outputs
    from smcarm.thesis.reproduce import DEFAULT_PRESETS, plan_reproduction, run_plan

    presets = tuple(args.presets) or DEFAULT_PRESETS
    from smcarm.study.spec import MAX_DESIGN
    if not 0 <= args.robustness <= MAX_DESIGN:
        raise UsageError(f"smcarm reproduce: --robustness must be a whole number between 0 and "
                         f"{MAX_DESIGN:,} (samples of each preset's sweep), got "
                         f"{args.robustness}")
    # every scenario loaded and every run planned before anything runs or is written
    plan = plan_reproduction(presets, args.overrides, convergence=not args.no_convergence)
    if args.robustness:
        from smcarm.study.spec import resolve
        for sc in plan.scenarios.values():
            if isinstance(sc.raw.get("sweep"), dict):
                resolve(sc, samples=args.robustness)
    out = args.out or output_folder.default_out("reproduce" if not args.presets
                                        else "-".join(plan.scenarios))
    identity = {"command": "reproduce", "scenario": " ".join(presets), "version": __version__,
                "key": output_folder.key_of(*(output_folder.scenario_key(sc) for sc in plan.scenarios.values()))}
    progress = _Progress(args)
    figures = not args.no_figures
    formats = args.formats or ("png",)
    with output_folder.OutputFolder(out, identity, overwrite=args.overwrite) as folder:
        for note in dict.fromkeys(j.note for j in plan.jobs if j.note):
            progress.note(f"smcarm: note: {note}")
        from smcarm.report.writer import FigureWriter, warm_up
        warm_up(mathtext=True)  # the thesis's figures use mathtext (a no-op if started)
        writer = FigureWriter.start() if figures else None
        try:
            main_paths = {id(j): folder.run_path(j.scenario.name, j.label) for j in plan.main_jobs()}
            reusable = {id(j) for j in plan.main_jobs()
                        if folder.reusable(main_paths[id(j)], j.key)}
            _compile_note(progress, [j for j in plan.jobs if id(j) not in reusable])
            kept = []
            finished: dict[str, dict] = {name: {} for name in plan.scenarios}
            lock = threading.Lock()

            def early_figures(run):
                """Once a preset's thesis controllers are done, draw its figures while
                the other runs go on."""
                name = run.scenario.name
                with lock:
                    finished[name][run.label] = run
                    done = set(finished[name]) >= set(tables.CONTROLLERS) & set(
                        plan.scenarios[name].controllers)
                    runs = dict(finished[name]) if done else None
                if runs is not None and writer is not None:
                    writer.submit(preset_figure_jobs(name, plan.scenarios[name], runs, out,
                                                     formats))

            def save(run):
                run.result.save(folder.run_path(run.scenario.name, run.label), key=run.key)
                kept.append(run.label)
                early_figures(run)

            def reuse(job):
                result = folder.reuse(main_paths[id(job)], job.key)
                if result is not None:
                    from smcarm.experiment import Run
                    early_figures(Run(job.scenario, job.label, result, job.setting, True,
                                      job.key))
                return result

            try:
                rep = run_plan(plan, progress, on_done=save, reuse=reuse)
                progress.end()
                for name, sc in rep.scenarios.items():  # results first
                    runs = [run for (p, _), run in rep.runs.items() if p == name]
                    print(run_report.results_text(sc, runs), flush=True)
                supported = sum(1 for c in rep.claims if c.supported)
                decided = sum(1 for c in rep.claims if c.supported is not None)
                undecided = len(rep.claims) - decided
                print(f"reproduced {', '.join(presets)} in {rep.elapsed:.1f} s of simulation; "
                      f"{supported} of {decided} checked claims supported"
                      + (f" ({undecided} not decided)" if undecided else ""), flush=True)
                started = time.perf_counter()
                paths = write_outputs(rep, out, figures=figures, formats=formats,
                                      save_runs=False, writer=writer,
                                      progress=_figure_progress(progress, started),
                                      on_figure_error=lambda e: _figures_failed(progress, e))
                progress.end()
            except KeyboardInterrupt:  # while running, or while writing the figures
                progress.end()
                raise _interrupted(len(kept) + len(reusable), out) from None
        finally:
            if writer is not None:
                writer.close()
        if args.robustness:  # the same machinery as smcarm sweep
            from smcarm.thesis import robustness as rb
            from smcarm.thesis.report import append_robustness
            found = rb.robustness(presets, args.robustness, args.overrides, out / "robustness")
            append_robustness(found, args.robustness, paths["report.md"], paths["report.html"])
            print(f"robustness ({args.robustness} samples): {rb.headline(found)}")
    print(f"report: {paths['report.html']} (and {paths['report.md'].name})")
    # a thesis preset that diverges is a finding the report shows, not a failure
    return 0


def cmd_plot(args) -> int:
    """Draw saved runs: one figure per quantity, one panel per joint, one line per run."""
    from smcarm import __version__, output_folder
    from smcarm.simulation.result import Result

    results = {}
    for path in args.runs:
        if path.suffix != ".npz" or not path.is_file():
            raise UsageError(f"{path}: no saved run there (a RUN.npz that smcarm run or compare "
                             f"wrote, DIR/runs/LABEL.npz)")
        try:
            result = Result.load(path)
        except (OSError, ValueError, KeyError) as exc:
            raise UsageError(f"{path}: not a run smcarm saved ({_one_line(exc)})") from None
        label = path.stem if path.stem not in results else f"{path.parent.parent.name}/{path.stem}"
        results[label] = result
    first = next(iter(results.values()))
    if any(r.n_joints != first.n_joints for r in results.values()):
        raise UsageError("runs drawn together must have one joint count, got "
                         f"{sorted({r.n_joints for r in results.values()})}")
    from smcarm.report.figures import (QUANTITIES, joint_figure_quantities, plot_joints,
                                       save_figure)
    for q in args.quantities or ():
        if q not in QUANTITIES:
            import difflib
            close = difflib.get_close_matches(q, list(QUANTITIES), n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise UsageError(f"--quantity must be one of {', '.join(QUANTITIES)}, got {q!r}{hint}")
    quantities = list(dict.fromkeys(args.quantities)) if args.quantities else \
        joint_figure_quantities(results)
    out = args.out or output_folder.default_out(f"plot-{args.runs[0].stem}")
    identity = {"command": "plot", "runs": [str(p.resolve()) for p in args.runs],
                "version": __version__}
    with output_folder.OutputFolder(out, identity, overwrite=args.overwrite) as folder:
        written = []
        for q in quantities:
            axes = plot_joints(results, q)
            written += save_figure(axes[0].figure, folder.path / q, args.formats or ("png",))
    for path in written:
        print(path)
    return 0


COMMANDS = {"run": cmd_run, "compare": cmd_compare, "reproduce": cmd_reproduce, "show": cmd_show,
            "presets": cmd_presets, "robots": cmd_robots, "plot": cmd_plot,
            "controllers": cmd_controllers}
from smcarm.cli_hardware import COMMANDS as _HARDWARE; COMMANDS.update(_HARDWARE)  # noqa: E402,E702,I001


if __name__ == "__main__":
    sys.exit(main())
