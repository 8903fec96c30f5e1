"""Gain tuning with Optuna, trials evaluated on a Dask cluster, resumable.

The search space is one parameter per gain of the controller, per joint, log-uniform
over [preset / 10, preset × 10] by default (a super-twisting law given its
``perturbation_bound`` L searches ``k_int`` from 1.01 L up: it must exceed L; the
torque limit, the design ``pose`` and L itself are not gains); the scenario's
``[tune]`` table overrides it and the other defaults::

    [tune]
    trials = 50
    objective = "IAE+0.01*energy"   # or "IAE,energy,TV" for a Pareto front
    robust = 20                     # score each trial on 20 samples of [sweep] (p90)
    max_torque = [200.0, 100.0]     # N·m per joint (default: the controller's torque_limit)
    sampler = "tpe"                 # or "nsga2"
    seed = 0
    [tune.space.afstsmc]            # per controller label, paths relative to it
    c = "log_uniform(1, 100)"       # a scalar law on a per-joint list: one value, every joint
    "k_int[1]" = "uniform(0, 50)"
    gamma = "fixed"                 # keep the preset's value

Objectives (`Objective`): a metric name alone is its sum over the joints on the dense
grid (``IAE``); a column names one joint (``IAE_1``) and ``@`` a grid (``IAE@0.05``);
``+``, ``-``, ``*``, ``/`` with numbers make weighted sums. All are minimised. With
``robust = N`` a trial's score is the 90th percentile over N samples of the scenario's
sweep (the same N for every trial). Constraints: every run completes and tracks its
reference (status "ok": a "lost-tracking" run is a failed run, whatever its indices),
and max |tau_j| <= max_torque_j; infeasible trials are told to the sampler as such
(`optuna.trial.Trial.set_constraint`), so that it ranks them below every feasible one.

The study lives in ``DIR/study.db`` (SQLite); ``resume`` continues it.
"""

from __future__ import annotations

import ast
import dataclasses
import json
import logging
import math
import operator
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from smcarm._io import DiskFull, atomic_text, disk_full
from smcarm.scenario.schema import Scenario, derived_name, load, to_toml
from smcarm.simulation.result import COMPLETED
from smcarm.output_folder import OutputFolder, listed_files, remove_listed
from smcarm.study import runner, spec as specs
from smcarm.study.montecarlo import folder_identity
from smcarm.study.spec import Parameter, SpecError

PENALTY = 1e12  # the value told for an objective no run could compute
#: Trials per study at most: each is a row of study.db and of trials.csv.
MAX_TRIALS = 100_000
def _divide(a: float, b: float) -> float:
    """a / b; NaN (no score) where b is 0 -- a metric that came out zero."""
    return a / b if b != 0 else math.nan


_BINOPS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul,
           ast.Div: _divide}


# -- objectives ------------------------------------------------------------------------------

@dataclass(frozen=True)
class Objective:
    """A cost over one run's row; ``text`` as written (see the module docstring)."""

    text: str

    def __post_init__(self):
        try:
            tree = ast.parse(self.text.strip(), mode="eval")
        except SyntaxError:
            raise SpecError(f"--objective {self.text!r} is not an expression such as IAE, "
                            f"IAE_1, IAE@0.05 or IAE+0.01*energy") from None
        object.__setattr__(self, "_tree", tree.body)
        self._check(tree.body)

    def _check(self, node):
        if isinstance(node, ast.BinOp) and isinstance(node.op, ast.MatMult):
            grid = getattr(node.right, "value", None)
            if not (isinstance(node.left, ast.Name) and isinstance(node.right, ast.Constant)
                    and isinstance(grid, (int, float)) and not isinstance(grid, bool)
                    and math.isfinite(grid) and grid > 0):
                raise SpecError(f"--objective {self.text!r}: write a grid as NAME@0.05 (a "
                                f"number > 0 after @)")
        elif isinstance(node, ast.BinOp) and type(node.op) in _BINOPS:
            self._check(node.left)
            self._check(node.right)
            if isinstance(node.op, ast.Div) and isinstance(node.right, ast.Constant) \
                    and node.right.value == 0:
                raise SpecError(f"--objective {self.text!r}: a division by zero")
        elif isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            self._check(node.operand)
        elif isinstance(node, ast.Constant):
            if isinstance(node.value, bool) or not isinstance(node.value, (int, float)):
                raise SpecError(f"--objective {self.text!r}: {node.value!r} is not a number")
        elif not isinstance(node, ast.Name):
            raise SpecError(f"--objective {self.text!r}: only metric names, numbers and "
                            f"+ - * / are allowed")

    def names(self) -> list[tuple[str, str]]:
        """``(name, grid suffix)`` of every metric the expression uses."""
        out = []
        for node in ast.walk(self._tree):
            if isinstance(node, ast.BinOp) and isinstance(node.op, ast.MatMult):
                out.append((node.left.id, f"@{node.right.value:g}"))
        inside = {id(n.left) for n in ast.walk(self._tree)
                  if isinstance(n, ast.BinOp) and isinstance(n.op, ast.MatMult)}
        out += [(n.id, "") for n in ast.walk(self._tree) if isinstance(n, ast.Name)
                and id(n) not in inside]
        return out

    def check_columns(self, row: dict) -> None:
        for name, grid in self.names():
            if _value(row, name, grid, probe=True) is None:
                metrics = sorted({c.rsplit("_", 1)[0] for c in row if "_" in c and
                                  c.rsplit("_", 1)[-1].split("@")[0].isdigit()})
                raise SpecError(f"--objective {self.text!r}: unknown metric {name + grid!r}; "
                                f"metrics: {', '.join(metrics)} (a name alone sums the joints; "
                                f"NAME_J one joint; NAME@GRID a grid)")

    def __call__(self, row: dict) -> float:
        return float(self._eval(self._tree, row))

    def _eval(self, node, row):
        if isinstance(node, ast.BinOp) and isinstance(node.op, ast.MatMult):
            return _value(row, node.left.id, f"@{node.right.value:g}")
        if isinstance(node, ast.BinOp):
            return _BINOPS[type(node.op)](self._eval(node.left, row), self._eval(node.right, row))
        if isinstance(node, ast.UnaryOp):
            x = self._eval(node.operand, row)
            return -x if isinstance(node.op, ast.USub) else x
        if isinstance(node, ast.Constant):
            return float(node.value)
        return _value(row, node.id, "")


def _value(row: dict, name: str, grid: str, probe: bool = False):
    if f"{name}{grid}" in row and "_" in name:
        return float(row[f"{name}{grid}"])
    cols = sorted((int(c[len(name) + 1:len(c) - len(grid)]), c) for c in row
                  if c.startswith(name + "_") and c.endswith(grid)
                  and c[len(name) + 1:len(c) - len(grid)].isdigit())
    if not cols:
        if probe:
            return None
        return float("nan")
    return float(sum(float(row[c]) for _, c in cols))


def objectives(text: str) -> list[Objective]:
    parts = [p.strip() for p in str(text).split(",")]
    if not all(parts):
        raise SpecError(f"--objective {text!r}: an empty objective between commas")
    return [Objective(p) for p in parts]


# -- the specification ------------------------------------------------------------------------

@dataclass(frozen=True)
class TuneSpec:
    label: str
    space: dict[str, Parameter]     # Optuna name (path relative to the controller) -> parameter
    fixed_text: dict[str, str]      # gains kept at the preset, and why
    objectives: tuple[Objective, ...]
    trials: int
    robust: int
    seed: int
    max_torque: tuple[float, ...] | None
    sampler: str
    sweep: specs.SweepSpec | None   # the samples of a robust score

    def canonical(self) -> dict:
        return {"label": self.label, "space": {k: p.law.text for k, p in self.space.items()},
                "objectives": [o.text for o in self.objectives], "robust": self.robust,
                "seed": self.seed, "max_torque": list(self.max_torque or []),
                "sampler": self.sampler,
                "sweep": self.sweep.canonical() if self.sweep is not None else None}


def resolve(sc: Scenario, *, controller: str, trials=None, objective=None, robust=None,
            seed=None, table: dict | None = None) -> TuneSpec:
    """Merge ``[tune]`` with the arguments and check everything (before anything runs)."""
    src = sc.source
    table = sc.raw.get("tune", {}) if table is None else table
    if not isinstance(table, dict):
        raise SpecError(f"{src}: tune must be a table ([tune]), got {table!r}")
    specs._unknown(table, {"trials", "objective", "robust", "seed", "max_torque", "sampler",
                           "space"}, f"{src}: [tune]")
    if controller not in sc.controllers:
        import difflib
        close = difflib.get_close_matches(str(controller), list(sc.controllers), n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise SpecError(f"--controller {controller!r} is not a controller of the scenario{hint}; "
                        f"it has {', '.join(sc.controllers)}")
    where = "--trials" if trials is not None else f"{src}: tune.trials"
    n = _whole(trials if trials is not None else table.get("trials", 50), where, 1)
    if n > MAX_TRIALS:
        raise SpecError(f"{where} = {n:,} is more than a study holds (at most {MAX_TRIALS:,}; "
                        f"every trial is kept in study.db): ask for fewer, and --resume to add")
    r = _whole(robust if robust is not None else table.get("robust", 0),
               "--robust" if robust is not None else f"{src}: tune.robust", 0)
    if r > specs.MAX_DESIGN:
        raise SpecError(f"{'--robust' if robust is not None else f'{src}: tune.robust'} must "
                        f"be a whole number between 0 and {specs.MAX_DESIGN:,} (samples of the "
                        f"sweep per trial), got {r!r}")
    s = _whole(seed if seed is not None else table.get("seed", 0),
               "--seed" if seed is not None else f"{src}: tune.seed", 0)
    text = objective if objective is not None else table.get("objective", "IAE")
    if not isinstance(text, str):
        raise SpecError(f"{src}: tune.objective must be a string such as \"IAE\", got {text!r}")
    objs = tuple(objectives(text))
    sampler = table.get("sampler", "tpe")
    if sampler not in ("tpe", "nsga2"):
        raise SpecError(f"{src}: tune.sampler must be 'tpe' or 'nsga2', got {sampler!r}")
    resolved = sc.resolved(per_joint_lists=True)
    space, fixed = _space(sc, controller, table.get("space", {}), resolved, src)
    if not space and not type(sc.controllers[controller]).gains():
        raise SpecError(f"{src}: controller {controller!r} declares no gains (its class packs "
                        f"plain fields, not smcarm.control.api.gain): give ranges in "
                        f"[tune.space.{controller}]")
    if not space:
        raise SpecError(f"{src}: controller {controller!r} has no gain to tune (all fixed or "
                        f"zero); give ranges in [tune.space.{controller}]")
    limits = table.get("max_torque", resolved["controllers"][controller].get("torque_limit"))
    if limits is not None:
        n_joints = sc.n_joints
        if (not isinstance(limits, list) or len(limits) != n_joints or
                not all(isinstance(x, (int, float)) and not isinstance(x, bool) and x > 0
                        for x in limits)):
            raise SpecError(f"{src}: tune.max_torque must be {n_joints} numbers > 0 (N·m, one "
                            f"per joint), got {limits!r}")
        limits = tuple(float(x) for x in limits)
    sweep = None
    if r:
        if not isinstance(sc.raw.get("sweep"), dict):
            raise SpecError(f"--robust {r} needs the scenario's [sweep] table (the uncertainty "
                            f"to score on)")
        sweep = specs.resolve(sc, samples=r, controllers=[controller])
        overlap = {p.target.keys for p in sweep.parameters} & {p.target.keys for p in space.values()}
        if overlap:
            raise SpecError(f"{src}: [sweep] varies {', '.join('.'.join(k) for k in overlap)}, "
                            f"which tuning searches")
    return TuneSpec(label=controller, space=space, fixed_text=fixed, objectives=objs, trials=n,
                    robust=r, seed=s, max_torque=limits, sampler=sampler, sweep=sweep)


#: A gain declared to exceed another (``exceeds``: a super-twisting law's k_int and its
#: perturbation bound L) is searched from this many times that one up (the algorithm
#: needs k_int > L: `smcarm.control.stsmc.twisting_gains`).
SUPER_TWISTING_MARGIN = 1.01


def _space(sc, label, table, resolved, src):
    """Default ranges for every gain of ``label``, then the table's overrides, checked."""
    if not isinstance(table, dict):
        raise SpecError(f"{src}: tune.space must be a table of [tune.space.LABEL] tables")
    for key in table:
        if key not in sc.controllers:
            raise SpecError(f"{src}: [tune.space.{key}]: {key!r} is not a controller of the "
                            f"scenario ({', '.join(sc.controllers)})")
    body = table.get(label, {})
    if not isinstance(body, dict):
        raise SpecError(f"{src}: tune.space.{label} must be a table of gain = \"LAW\"")
    gains = resolved["controllers"][label]
    prefix = f"controllers.{label}"
    # the gains the class declares tunable (`smcarm.control.gains.Gain.tunable`: its
    # per-joint numbers, not a bound they are designed against)
    declared = {g.name: g for g in type(sc.controllers[label]).gains() if g.tunable}
    space, fixed = {}, {}
    for name, value in gains.items():
        if name not in declared or not isinstance(value, list) or not value or \
                not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in value):
            continue
        bound = gains.get(declared[name].exceeds) if declared[name].exceeds else None
        for i, x in enumerate(value):
            key = f"{name}[{i}]"
            if x > 0:
                low = x / 10
                if isinstance(bound, list) and i < len(bound):
                    low = max(low, SUPER_TWISTING_MARGIN * bound[i])  # e.g. k_int > L
                law = specs.LogUniform(args=(low, max(x * 10, 10 * low)))
                space[key] = Parameter(runner.target(f"{prefix}.{key}", resolved), law)
            else:
                fixed[key] = f"preset {x:g}: no log range around it (give one in [tune.space])"
    raw = sc.raw
    for key, text in specs._flatten(body).items():
        where = f"{src}: [tune.space.{label}] {key}"
        tgt = specs._target(f"{prefix}.{key}", resolved, where)
        covered = [k for k in set(space) | set(fixed) if k == key or k.split("[")[0] == key
                   or key.split("[")[0] == k]
        for k in covered:
            space.pop(k, None)
            fixed.pop(k, None)
        if text == "fixed":
            fixed[key] = "fixed by [tune.space]"
            continue
        try:
            law = specs.parse_law(text)
        except ValueError as exc:
            raise SpecError(f"{where}: {exc}") from None
        if not isinstance(law, (specs.Uniform, specs.LogUniform, specs.Choice, specs.Grid)):
            raise SpecError(f"{where}: tuning searches a range: use uniform, log_uniform, "
                            f"choice or grid, or \"fixed\"; got {law.text}")
        space[key] = Parameter(tgt, law)
    for key, p in space.items():
        specs._probe(f"{src}: tune {label}.{key}", p, raw, resolved, src)
    return dict(sorted(space.items(), key=lambda kv: list(gains).index(kv[0].split("[")[0])
                       if kv[0].split("[")[0] in gains else 99)), fixed


def _whole(value, where, low):
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise SpecError(f"{where} must be a whole number >= {low}, got {value!r}")
    return value


def distribution(law):
    """The Optuna distribution of a tuning law."""
    import optuna.distributions as d

    if isinstance(law, specs.LogUniform):
        return d.FloatDistribution(*law.args, log=True)
    if isinstance(law, specs.Uniform):
        return d.FloatDistribution(*law.args)
    if isinstance(law, specs.Choice):
        return d.CategoricalDistribution(law.args)
    a, b, n = law.args
    return d.FloatDistribution(a, b, step=(b - a) / (int(n) - 1)) if n > 1 else \
        d.CategoricalDistribution([float(a)])


# -- evaluation (runs on a worker) ------------------------------------------------------------

@dataclass(frozen=True)
class Evaluation:
    """A trial's gains over the scenario (and the robust samples): one `runner.Chunk`."""

    chunk: runner.Chunk
    objectives: tuple[Objective, ...]
    max_torque: tuple[float, ...] | None
    robust: bool


def evaluate(ev: Evaluation) -> dict:
    """Scores and constraints of one trial (a worker runs this).

    ``values``: each objective (p90 over the samples when robust), over the runs with
    status "ok"; ``constraints``: [runs that failed (lost tracking included), max over
    runs and joints of |tau| / max_torque − 1], feasible when
    every entry is <= 0."""
    rows, log = runner.run_chunk(ev.chunk)
    ok = [r for r in rows if r["status"] == "ok"]
    values = []
    for obj in ev.objectives:
        scores = np.array([obj(r) for r in ok], dtype=float)
        scores = scores[np.isfinite(scores)]
        if scores.size == 0:
            values.append(PENALTY)
        elif ev.robust:
            values.append(float(np.percentile(scores, 90)))
        else:
            values.append(float(scores.max()))
    failed = len(rows) - len(ok)
    ratio = -1.0
    if ev.max_torque and ok:
        ratio = max(r[f"max_torque_{j + 1}"] / lim - 1.0 for r in ok
                    for j, lim in enumerate(ev.max_torque))
    messages = [f"sample {r['sample']}: {r['status']}: {r['message']}" for r in rows
                if r["status"] != "ok"][:2]
    return {"values": values, "constraints": [float(failed), ratio], "failed": failed,
            "runs": len(rows), "messages": messages, "log": log}


def _evaluation(sc, ts: TuneSpec, params: dict[str, Any]) -> Evaluation:
    gains = {ts.space[name].target: value for name, value in params.items()}
    resolved = sc.resolved(per_joint_lists=True)
    if ts.sweep is not None:
        raw = runner.apply(sc.raw, ts.sweep.fixed, resolved)
        targets = tuple(gains) + tuple(p.target for p in ts.sweep.parameters)
        samples = tuple((i, tuple(gains.values()) + values)
                        for i, values in enumerate(ts.sweep.design()))
    else:
        raw, targets, samples = sc.raw, tuple(gains), ((0, tuple(gains.values())),)
    from smcarm.plugins import needed
    chunk = runner.Chunk(raw=raw, resolved=resolved, source=sc.source, label=ts.label,
                         targets=targets, samples=samples, plugins=needed(sc))
    return Evaluation(chunk=chunk, objectives=ts.objectives, max_torque=ts.max_torque,
                      robust=ts.sweep is not None)


# -- the search -------------------------------------------------------------------------------

def search(study, distributions: dict, score: Callable[[dict], Any], trials: int, *,
           submit=None, parallel: int = 1, enqueue: dict | None = None,
           on_told: Callable | None = None) -> None:
    """Ask-and-tell until ``study`` holds ``trials`` finished trials.

    ``score(params)`` returns the payload ``submit(evaluate, payload)`` runs (on Dask),
    or with ``submit=None`` the result itself. A result is `evaluate`'s dict. ``enqueue``:
    parameters of a first trial (the preset) for a new study."""
    from optuna.trial import TrialState

    def finished():
        return sum(1 for t in study.get_trials(deepcopy=False)
                   if t.state in (TrialState.COMPLETE, TrialState.PRUNED))

    if enqueue is not None and not study.get_trials(deepcopy=False):
        study.enqueue_trial(enqueue, user_attrs={"preset": True})
    for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING, TrialState.WAITING)):
        if t.state == TrialState.RUNNING:  # left by an interrupted session: redo its point
            study.tell(t.number, state=TrialState.FAIL)
            study.enqueue_trial(t.params, user_attrs=dict(t.user_attrs))
    pending = {}

    def tell(trial, result):
        # feasible when both are <= 0; the samplers rank infeasible trials below the rest
        failed, torque = result["constraints"]
        trial.set_constraint("failed_runs", failed)
        trial.set_constraint("torque_excess", torque)
        trial.set_user_attr("constraints", result["constraints"])
        trial.set_user_attr("failed_runs", result["failed"])
        trial.set_user_attr("runs", result["runs"])
        if result["messages"]:
            trial.set_user_attr("messages", result["messages"])
        study.tell(trial, result["values"] if len(result["values"]) > 1 else result["values"][0])
        if on_told:
            on_told(trial, result)

    try:
        while finished() + len(pending) < trials or pending:
            while finished() + len(pending) < trials and len(pending) < max(1, parallel):
                trial = study.ask(distributions)
                payload = score(dict(trial.params))
                if submit is None:
                    tell(trial, payload)
                else:
                    pending[submit(payload)] = trial
            if pending:
                from distributed import wait
                done, _ = wait(list(pending), return_when="FIRST_COMPLETED")
                for future in done:
                    tell(pending.pop(future), future.result())
    except BaseException:
        for future in pending:
            future.cancel()
        raise


def sampler(ts: TuneSpec, seed: int):
    """TPE (single or multi-objective) or NSGA-II; both honour the trials' constraints."""
    import optuna

    if ts.sampler == "nsga2":
        return optuna.samplers.NSGAIISampler(seed=seed,
                                             population_size=max(4, min(50, ts.trials // 5)))
    return optuna.samplers.TPESampler(seed=seed, multivariate=True,
                                      n_startup_trials=min(10, max(2, ts.trials // 3)))


# -- the API ---------------------------------------------------------------------------------

@dataclass
class Tuning:
    """What a tuning run found (the CLI prints it; the report renders it)."""

    scenario: Scenario
    label: str
    objectives: list[str]
    trials: Any                      # pandas.DataFrame, one row per trial
    space_text: dict[str, str]
    preset_params: dict[str, float]
    preset_values: list[float]
    best_params: dict[str, float]
    best_values: list[float]
    best_number: int
    front: list[int] = field(default_factory=list)
    robust: int = 0
    max_torque: tuple | None = None
    sampler: str = "tpe"



def finished_trials(path: Path) -> int:
    """How many trials of the study in ``path`` are complete, read without writing (0
    where it cannot be read, e.g. a study whose creation the full disk cut short)."""
    import contextlib
    import sqlite3

    try:
        with contextlib.closing(sqlite3.connect(f"{path.resolve().as_uri()}?mode=ro",
                                                uri=True)) as db:
            return int(db.execute("SELECT COUNT(*) FROM trials WHERE state = 'COMPLETE'")
                       .fetchone()[0])
    except (sqlite3.Error, OSError):
        return 0


def tune(scenario, *, controller: str, trials: int | None = None, objective: str | None = None,
         robust: int | None = None, seed: int | None = None, overrides=(),
         workers: int | None = None, scheduler=None, tls_config=None, plain_tcp: bool = False,
         out=None,
         resume: bool = False, retries: int = 2, progress: bool | None = None, report=None):
    """Tune ``controller``'s gains on ``scenario``; return the trials as a DataFrame.

    Parameters as `smcarm.study.montecarlo.sweep`, and: ``controller``, the label to
    tune; ``trials``, ``objective``, ``robust``, ``seed`` over the ``[tune]`` table (see
    the module docstring). ``out``: the folder (study.db, best.toml, trials.csv,
    pareto/, report) -- default a temporary one, removed afterwards. ``report``:
    ``report(tuning, root)`` writes the report (a `Tuning`) once trials.csv, best.toml
    and pareto/ are written, the folder still locked (`smcarm.tune` passes
    `smcarm.report.study_report.tune_report`); None: no report.

    Returns
    -------
    pandas.DataFrame
        One row per trial: ``number``, ``state``, ``value`` (or ``value_0``, ...; the
        objectives in order), ``feasible``, ``failed_runs``, ``preset`` and each gain.
        ``.attrs`` holds ``objectives``, ``best_params``, ``best_values``,
        ``preset_params``, ``preset_values``, ``best_number`` and ``front`` (the Pareto
        trials).
    """
    import tempfile

    sc = scenario if isinstance(scenario, Scenario) else load(scenario, list(overrides))
    ts = resolve(sc, controller=controller, trials=trials, objective=objective, robust=robust,
                 seed=seed)
    if isinstance(scheduler, str):
        from smcarm.study.cluster import check_address
        check_address(scheduler, tls_config, plain_tcp)
    specs.check_workers(workers)
    temporary = out is None
    root = Path(tempfile.mkdtemp(prefix="smcarm-tune-")) if temporary else Path(out)
    try:
        # the folder checked and locked before the nominal run that checks the objectives
        with OutputFolder(root, folder_identity("tune", sc)):
            manifest = _open(sc, ts, root, resume)
            check_objectives(sc, ts)
            if not (root / "tune.json").exists():  # a new study
                atomic_text(root / "tune.json", json.dumps(manifest, indent=1, sort_keys=True))
            result = _tune(sc, ts, root, workers=workers, scheduler=scheduler,
                           tls_config=tls_config, retries=retries, progress=progress,
                           write=not temporary, report=report)
    except Exception as exc:
        if not disk_full(exc):
            raise
        kept = finished_trials(root / "study.db")
        raise DiskFull(root, f"its {kept} finished trial{'s are' if kept != 1 else ' is'} kept "
                       f"in {root / 'study.db'}" if kept else
                       f"no trial had finished in {root}") from None
    finally:
        if temporary:
            import shutil
            shutil.rmtree(root, ignore_errors=True)
    table = result.trials
    table.attrs.update(objectives=result.objectives, best_params=result.best_params,
                       best_values=result.best_values, preset_params=result.preset_params,
                       preset_values=result.preset_values, best_number=result.best_number,
                       front=result.front)
    return table


def _open(sc, ts: TuneSpec, root: Path, resume: bool) -> dict:
    """Check ``root``'s ``tune.json`` against this study (``resume`` to continue it);
    return this study's manifest (what ``tune.json`` holds)."""
    from smcarm.study.sweep_folder import StoreError, scenario_hash

    manifest = {"format": 1, "scenario": sc.name,
                "scenario_sha256": scenario_hash(sc.resolved(), sc.files),
                "spec": ts.canonical()}
    path = root / "tune.json"
    if path.exists():
        old = json.loads(path.read_text())
        if not resume:
            raise StoreError(f"{root} already holds a tuning study; pass --resume to continue "
                             f"it, or choose another --out")
        if old != manifest:
            differ = [k for k in ("scenario", "scenario_sha256") if old.get(k) != manifest.get(k)]
            differ += [f"spec.{k}" for k in sorted(set(old.get("spec", {})) | set(ts.canonical()))
                       if old.get("spec", {}).get(k) != ts.canonical().get(k)]
            raise StoreError(f"cannot resume {root}: it holds a different tuning study "
                             f"({', '.join(differ)} differ); use the same scenario and options, "
                             f"or another --out")
    return manifest


def quiet_storage_logs() -> None:
    """SQLAlchemy logs a cursor it could not close (as when Ctrl-C lands inside a fetch
    from the study's database) with its traceback, through logging's last resort to
    stderr; the failure itself reaches the command, which says in one line what is
    kept. A handler on its logger that drops the records keeps stderr to that line."""
    logger = logging.getLogger("sqlalchemy")
    if not any(isinstance(h, logging.NullHandler) for h in logger.handlers):
        logger.addHandler(logging.NullHandler())


def _tune(sc, ts: TuneSpec, root: Path, *, workers, scheduler, tls_config, retries, progress,
          write, report):
    import optuna

    from smcarm.study.cluster import connect

    distributions = {name: distribution(p.law) for name, p in ts.space.items()}
    preset = {name: _preset(sc, p) for name, p in ts.space.items()}
    inside = all(_inside(distributions[n], v) for n, v in preset.items())
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    quiet_storage_logs()
    storage = optuna.storages.RDBStorage(f"sqlite:///{(root / 'study.db').resolve()}")
    try:
        study = optuna.create_study(
            storage=storage, study_name="smcarm-tune",
            directions=["minimize"] * len(ts.objectives), sampler=sampler(ts, ts.seed),
            load_if_exists=True)
        bar = _bar(ts.trials, progress)
        started = time.perf_counter()
        with connect(workers, scheduler, tls_config) as client:
            parallel = max(1, sum(client.nthreads().values()))
            first = client.submit(evaluate, _evaluation(sc, ts, preset), pure=False,
                                  retries=retries).result()  # the preset's score, for the report

            def told(trial, result):
                if bar is not None:
                    bar.update(1)

            search(study, distributions, lambda params: _evaluation(sc, ts, params),
                   ts.trials, submit=lambda ev: client.submit(evaluate, ev, pure=False,
                                                              retries=retries),
                   parallel=parallel, enqueue=preset if inside else None, on_told=told)
        if bar is not None:
            bar.close()
        elif progress is not False:
            print(f"tune done: {ts.trials} trials in {time.perf_counter() - started:.1f} s",
                  file=sys.stderr)
        result = _result(sc, ts, study, preset, first["values"])
        if write:
            _write(sc, ts, result, root)
            if report is not None:
                report(result, root)
        return result
    finally:  # the database closed now, not when collected (a full disk leaves it locked)
        storage.engine.dispose()


def check_objectives(sc: Scenario, ts: TuneSpec) -> None:
    """Each objective's metrics exist: checked on the nominal run in this process (the
    metric names are the records a run produces)."""
    result = runner.simulate_scenarios([sc], ts.label)[0]
    row = runner.result_columns(result, sc)
    if row["status"] in COMPLETED:  # a lost nominal run still has every column
        for obj in ts.objectives:
            obj.check_columns(row)


def _inside(dist, value) -> bool:
    import optuna.distributions as d
    if isinstance(dist, d.CategoricalDistribution):
        return value in dist.choices
    return dist.step is None and dist.low <= value <= dist.high


def _preset(sc, p: Parameter):
    value = runner.leaves(sc.resolved(per_joint_lists=True))[".".join(p.target.keys)]
    return value[p.target.index] if p.target.index is not None else \
        (value[0] if isinstance(value, list) else value)


def _bar(total, progress):
    if progress or (progress is None and sys.stderr.isatty()):
        from tqdm import tqdm
        return tqdm(total=total, unit="trial", file=sys.stderr, desc="tune", dynamic_ncols=True)
    return None


def _result(sc, ts, study, preset, preset_values) -> Tuning:
    import pandas as pd
    from optuna.trial import TrialState

    k = len(ts.objectives)
    names = ["value"] if k == 1 else [f"value_{i}" for i in range(k)]
    rows = []
    for t in study.get_trials(deepcopy=False):
        if t.state == TrialState.FAIL:
            continue
        cons = t.user_attrs.get("constraints", [0.0])
        row = {"number": t.number, "state": t.state.name,
               **dict(zip(names, t.values if t.values is not None else [np.nan] * k)),
               "feasible": bool(t.values is not None and all(c <= 0 for c in cons)),
               "failed_runs": int(t.user_attrs.get("failed_runs", 0)),
               "preset": bool(t.user_attrs.get("preset", False)),
               **{name: t.params.get(name, np.nan) for name in ts.space}}
        rows.append(row)
    table = pd.DataFrame(rows)
    feasible = table[(table["state"] == "COMPLETE") & table["feasible"]] if len(table) else table
    front: list[int] = []
    if feasible.empty:
        best_number, best_params, best_values = -1, dict(preset), [math.nan] * k
    else:
        values = feasible[names].to_numpy(dtype=float)
        front = [int(feasible["number"].iloc[i]) for i in pareto_front(values)]
        i = int(np.argmin(values[:, 0]))
        best = feasible.iloc[i]
        best_number = int(best["number"])
        best_params = {name: float(best[name]) for name in ts.space}
        best_values = [float(best[n]) for n in names]
    return Tuning(scenario=sc, label=ts.label, objectives=[o.text for o in ts.objectives],
                  trials=table, space_text={n: p.law.text for n, p in ts.space.items()},
                  preset_params=preset, preset_values=list(preset_values),
                  best_params=best_params, best_values=best_values, best_number=best_number,
                  front=sorted(front) if k > 1 else [], robust=ts.robust,
                  max_torque=ts.max_torque, sampler=ts.sampler)


def pareto_front(values) -> list[int]:
    """Rows of ``values`` (trials × objectives, minimised) that no other row dominates."""
    v = np.asarray(values, dtype=float)
    return [i for i in range(len(v))
            if not np.any(np.all(v <= v[i], axis=1) & np.any(v < v[i], axis=1))]


def tuned_scenario(sc: Scenario, ts: TuneSpec, params: dict) -> Scenario:
    """The scenario with ``params`` written into the tuned controller."""
    values = {ts.space[name].target: value for name, value in params.items()}
    return runner.build(sc.raw, values, sc.resolved(per_joint_lists=True), sc.source)


def _write(sc, ts, result: Tuning, root: Path):
    import tomli_w

    table = result.trials
    atomic_text(root / "trials.csv", table.to_csv(index=False, float_format="%.10g"))
    extra = {k: sc.raw[k] for k in ("sweep",) if isinstance(sc.raw.get(k), dict)}

    def toml(params, number, note):
        tuned = dataclasses.replace(tuned_scenario(sc, ts, params), name=derived_name(sc.name, "-tuned"))
        gains = ", ".join(f"{k} = {v:.6g} (preset {result.preset_params[k]:.6g})"
                          for k, v in params.items())
        head = (f"# {ts.label} tuned by smcarm tune, trial {number} ({note}): "
                f"{', '.join(result.objectives)}\n# {gains}\n")
        return head + to_toml(tuned) + ("\n" + tomli_w.dumps(extra) if extra else "")

    # the front of an earlier session (smcarm's: the folder's manifest lists it)
    remove_listed([p for p in listed_files(root) if p.parent == root / "pareto"], root)
    if result.best_number >= 0:
        note = "lowest " + result.objectives[0] + (" on the Pareto front" if result.front else "")
        atomic_text(root / "best.toml", toml(result.best_params, result.best_number, note))
        for number in result.front:
            row = table[table["number"] == number].iloc[0]
            params = {name: float(row[name]) for name in ts.space}
            atomic_text(root / "pareto" / f"trial-{number:04d}.toml",
                        toml(params, number, "on the Pareto front"))
