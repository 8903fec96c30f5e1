"""Run a scenario: every controller on its plant, with the scenario's settings.

Runs share the machine's cores (the compiled kernels release the GIL), and each
result carries the records that `metrics.json` lists.

Memory stays bounded whatever the horizon: before anything runs, `plan` estimates
each run's output (rows × columns × 8 bytes) and keeps at most `MAX_ROWS` output rows
per run by raising the output spacing (``output_every`` for sampled-data runs,
``output_dt`` for continuous ones) -- saying so -- or refuses a request that cannot
be met, naming the field.
"""

from __future__ import annotations

import math
import os
import threading
import warnings
from collections.abc import Callable, Iterable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, replace
from functools import cached_property

from smcarm.scenario.schema import Scenario, ScenarioError
from smcarm.simulation.result import Result
from smcarm.simulation.run import SolverWarning
from smcarm.simulation.settings import Continuous, Sampled

Progress = Callable[[str], None]

#: Output rows kept per run at most (a 10 s run at 1 kHz output has 10 001).
MAX_ROWS = 200_000
#: Controller samples per sampled-data run at most (about 5-10 min of compute).
MAX_SAMPLES = 1_000_000_000


@dataclass(frozen=True)
class Run:
    """One controller of one scenario under one simulation setting.

    ``result`` is judged against the scenario's ``metrics.tracking_bound`` after
    ``metrics.transient`` (`Result.check_tracking`; a fresh, a reused and a replaced
    result alike), so its status is that of this scenario."""

    scenario: Scenario
    label: str
    result: Result
    setting: str
    #: True when the result was loaded from a previous command's files
    reused: bool = False
    #: the run's key (`smcarm.output_folder.run_key`), stored with its files
    key: str | None = None

    def __post_init__(self):
        m = self.scenario.metrics
        object.__setattr__(self, "result", self.result.check_tracking(
            m.tracking_bound, transient=m.transient))

    @property
    def controller(self) -> str:
        return self.scenario.controllers[self.label].name

    def records(self) -> list[dict]:
        """metrics.json records: scenario, controller (registry name), label, joint,
        metric, grid, value -- of a completed run (`Result.completed`: "ok" or
        "lost-tracking", whose metrics say how far it was lost); [] for one that
        ended early."""
        if not self.result.completed:
            return []
        out = []
        for r in metric_records(self.scenario, self.result):
            out.append({"scenario": self.scenario.name, "controller": self.controller,
                        "label": self.label, "setting": self.setting, "joint": r["joint"],
                        "metric": r["metric"], "grid": r["grid"], "value": r["value"]})
        return out


def metric_records(scenario: Scenario, result: Result) -> list[dict]:
    """Every metric of a completed run as {"joint", "metric", "grid", "value"}: the
    joint indices under the scenario's ``[metrics]`` options (`Result.metrics`), then
    its task's (`smcarm.task.metrics.task_records`, joint 0: the tool, the whole arm).
    What metrics.json and a study's columns are made of."""
    from smcarm.task.metrics import task_records
    m = scenario.metrics
    return [*result.metrics(grid=m.grid, transient=m.transient, threshold=m.threshold),
            *task_records(scenario, result)]


@dataclass(frozen=True)
class Job:
    """One run to do: ``settings`` are those that will run (after `plan`), ``setting``
    their name, ``note`` what `plan` changed, ``expected`` a status the run is
    expected to end with and why (e.g. a step budget set short on purpose)."""

    scenario: Scenario
    label: str
    settings: Continuous | Sampled
    setting: str
    note: str | None = None
    expected: tuple[str, str] | None = None

    @cached_property
    def key(self) -> str:
        from smcarm.output_folder import run_key
        return run_key(self.scenario, self.label, self.setting, self.settings)


# -- planning: memory bound, refusals -------------------------------------------------------

def output_columns(scenario: Scenario, label: str) -> int:
    """Columns of one output row: the signals, the index integrals, the controller state,
    the measurement chain's and the motors' signals."""
    from smcarm.simulation.layout import extra_layout, row_size
    n = scenario.n_joints
    nc = scenario.controllers[label].state_size(n)
    extras = extra_layout(n, nc, scenario.sensors.active, scenario.motors is not None)
    return row_size(n, nc) + n * len(extras)


def plan(scenario: Scenario, label: str, settings: Continuous | Sampled | None = None,
         setting: str | None = None, expected=None) -> Job:
    """The `Job` for one run, its output fitted to `MAX_ROWS`.

    Raises `ScenarioError` naming ``simulation.t_final``, ``simulation.output_every``
    or ``simulation.output_dt`` for a request that cannot be met: more than
    `MAX_SAMPLES` controller samples, or an output spacing set explicitly in the
    scenario that would keep more than `MAX_ROWS` rows."""
    settings = settings or scenario.settings
    own = settings is scenario.settings  # the scenario's own fields were given by the user
    given = set(scenario.raw.get("simulation", {})) if own else set()
    t_final = scenario.t_final
    cols = output_columns(scenario, label)
    where = f"{scenario.name} {label}"
    if isinstance(settings, Sampled):
        samples = int(round(t_final * settings.rate))
        if samples > MAX_SAMPLES:
            raise ScenarioError(
                f"simulation.t_final = {t_final:g} s at {settings.rate:g} Hz is {samples:.3g} "
                f"controller samples; a run is limited to {MAX_SAMPLES:,}: shorten "
                f"simulation.t_final or lower simulation.rate")
        if samples * settings.substeps > MAX_SAMPLES:
            raise ScenarioError(
                f"simulation.substeps = {settings.substeps:,} over {samples:,} controller "
                f"samples is {samples * settings.substeps:.3g} plant steps; a run is limited "
                f"to {MAX_SAMPLES:,}: lower simulation.substeps or shorten simulation.t_final")
        rows = samples // settings.output_every + 1
        if rows <= MAX_ROWS:
            return Job(scenario, label, settings, setting or scenario.setting_name, None, expected)
        if "output_every" in given:
            need = math.ceil(samples / (MAX_ROWS - 1))
            raise ScenarioError(
                f"simulation.output_every = {settings.output_every} keeps {rows:,} output rows "
                f"per run ({_size(rows, cols)}); at most {MAX_ROWS:,}: set it to at least "
                f"{need} (a divisor of the {samples} samples), or leave it out and smcarm "
                f"chooses")
        every = _divisor(samples, settings.output_every, samples / (MAX_ROWS - 1),
                         scenario.metrics.grid * settings.rate)
        if every is None:
            raise ScenarioError(
                f"simulation.t_final = {t_final:g} s gives {samples} samples, and no multiple "
                f"of output_every = {settings.output_every} that divides them keeps at most "
                f"{MAX_ROWS:,} output rows; choose a rounder simulation.t_final")
        fitted = replace(settings, output_every=every)
        kept = samples // every + 1
        note = (f"{where}: {rows:,} output rows ({_size(rows, cols)}) would exceed the "
                f"{MAX_ROWS:,}-row budget per run; keeping every {every}th controller sample "
                f"(output_every = {every}: {kept:,} rows, {_size(kept, cols)})")
        return Job(scenario, label, fitted, setting or scenario.setting_name, note, expected)
    rows = max(1, int(round(t_final / settings.output_dt))) + 1
    if rows <= MAX_ROWS:
        return Job(scenario, label, settings, setting or scenario.setting_name, None, expected)
    if "output_dt" in given:
        raise ScenarioError(
            f"simulation.output_dt = {settings.output_dt:g} s keeps {rows:,} output rows per run "
            f"({_size(rows, cols)}); at most {MAX_ROWS:,}: set it to at least "
            f"{t_final / (MAX_ROWS - 1):.3g} s, or leave it out and smcarm chooses")
    dt = _nice_at_least(t_final / (MAX_ROWS - 1))
    fitted = replace(settings, output_dt=dt)
    kept = max(1, int(round(t_final / dt))) + 1
    note = (f"{where}: {rows:,} output rows ({_size(rows, cols)}) would exceed the "
            f"{MAX_ROWS:,}-row budget per run; writing the solution every {dt:g} s "
            f"(output_dt: {kept:,} rows, {_size(kept, cols)})")
    return Job(scenario, label, fitted, setting or scenario.setting_name, note, expected)


def _size(rows: int, cols: int) -> str:
    b = rows * cols * 8
    for unit, scale in (("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if b >= scale:
            return f"{b / scale:.3g} {unit}"
    return f"{b} B"


def _divisor(samples: int, base: int, at_least: float, grid_samples: float) -> int | None:
    """The smallest multiple of ``base`` that divides ``samples`` and is >= ``at_least``,
    preferring one that also divides the metrics grid (in samples), so that the grid
    indices survive; None if there is none."""
    if samples % base:
        return None
    rest, low = samples // base, max(1, math.ceil(at_least / base))
    g = round(grid_samples)
    if g > 0 and math.isclose(g, grid_samples) and g % base == 0:
        for m in _divisors_from(math.gcd(rest, g // base), low):
            return base * m
    for m in _divisors_from(rest, low):
        return base * m
    return None


def _divisors_from(n: int, low: int):
    """Divisors of ``n`` that are >= ``low``, smallest first."""
    small, large = [], []
    i = 1
    while i * i <= n:
        if n % i == 0:
            small.append(i)
            if i != n // i:
                large.append(n // i)
        i += 1
    for d in small + large[::-1]:
        if d >= low:
            yield d


def _nice_at_least(x: float) -> float:
    """The smallest of 1, 2, 5 × 10^k that is >= x."""
    k = math.floor(math.log10(x))
    for m in (1, 2, 5, 10):
        if m * 10.0 ** k >= x * (1 - 1e-12):
            return m * 10.0 ** k
    return 10.0 ** (k + 1)


def plan_scenario(scenario: Scenario, labels: Iterable[str] | None = None) -> list[Job]:
    labels = list(labels) if labels is not None else list(scenario.controllers)
    return [plan(scenario, label) for label in labels]


def needs_compiling(jobs: Iterable[Job]) -> bool:
    """Whether a run of ``jobs`` would first compile kernels (no cached machine code)."""
    from smcarm import _cache
    from smcarm.simulation import kernel

    entries = {"sampled": kernel.sampled_loop, "continuous": kernel.continuous_loop}
    modes = {job.settings.mode for job in jobs}
    return any(not _cache.compiled(entries[m]) for m in modes if m in entries)


# -- the one path from a scenario to a simulation --------------------------------------------

@dataclass(frozen=True, kw_only=True)
class RunInputs:
    """Everything one simulation of a scenario takes: what `smcarm.simulate` (or, with
    ``engine`` MuJoCo, `smcarm.backends.mujoco_plant.simulate_mujoco`) is called with.

    Built by `inputs` only, so that every command -- run, compare, reproduce, sweep,
    tune, validate, estimate -- simulates a scenario from the same initial state, on
    the same plant engine, with the same settings. ``noise``, ``sensors`` and ``motors``
    are None where they do not apply (a continuous setting; motors on MuJoCo's plant)."""

    arm: object                 # smcarm.Arm: the plant (the nominal arm with the payload)
    controller: object          # smcarm controller, with the scenario's model
    reference: object
    friction: object
    disturbance: object
    noise: object | None
    settings: Continuous | Sampled
    t_final: float
    x0: tuple[float, ...]       # q then dq, 2n numbers
    sensors: object | None = None
    motors: object | None = None
    engine: object | None = None  # PlantOptions when MuJoCo integrates the plant
    tracking_bound: object = None  # metrics.tracking_bound: what makes a run lost
    transient: float = 2.0         # metrics.transient: when the bound starts to apply
    payloads: object | None = None  # the task's picks and places (PayloadSchedule)
    payloads_in_model: bool = False  # the controller's model carries them too
    obstacles: tuple = ()           # the task's obstacles: a run that touches one collides

    def batches_with(self, other: "RunInputs") -> bool:
        """Whether ``other`` can share one compiled `simulate_batch` call with this run."""
        return (self.engine is None and other.engine is None
                and self.settings == other.settings and self.t_final == other.t_final
                and self.sensors == other.sensors
                and (self.motors is None) == (other.motors is None)
                and self.tracking_bound == other.tracking_bound
                and self.transient == other.transient
                and (self.payloads is None) == (other.payloads is None)
                and self.payloads_in_model == other.payloads_in_model
                and type(self.controller) is type(other.controller)
                and self.arm.n_joints == other.arm.n_joints)


def inputs(job: Job) -> RunInputs:
    """The simulator's inputs for one planned run (`plan`): the scenario's plant,
    controller, reference, friction, disturbance, initial state and engine under the
    job's settings. The scenario schema has checked the scenario's own setting; a
    study's other setting (e.g. the convergence study's continuous solver) drops what
    only the sampled-data loop has: the measurement noise, the measurement chain and
    the motors."""
    sc, settings = job.scenario, job.settings
    sampled = isinstance(settings, Sampled)
    payloads = sc.plan.schedule if sc.plan is not None and sc.plan.schedule.active else None
    return RunInputs(
        arm=sc.plant, controller=sc.controllers[job.label], reference=sc.reference,
        friction=sc.friction, disturbance=sc.disturbance,
        noise=sc.noise if sampled else None, settings=settings, t_final=sc.t_final,
        x0=tuple(sc.initial.state(sc.n_joints)),
        sensors=sc.sensors if sampled and sc.sensors.active else None,
        motors=sc.motors if sampled and not sc.engine.mujoco else None,
        engine=sc.engine if sc.engine.mujoco else None,
        tracking_bound=sc.metrics.tracking_bound, transient=sc.metrics.transient,
        payloads=payloads,
        payloads_in_model=payloads is not None and sc.task.payload_in_model,
        obstacles=sc.task.obstacles if sc.task is not None else ())


def simulate_inputs(runs: list[RunInputs]) -> list[Result]:
    """Simulate each of ``runs``, in order: runs on smcarm's plant that can share a
    compiled batch (`RunInputs.batches_with`) go through one `simulate_batch` call,
    runs on MuJoCo's plant one by one."""
    from smcarm.simulation.run import simulate_batch

    results: list[Result | None] = [None] * len(runs)
    with warnings.catch_warnings():
        # a collapsing step is reported in each result's message (and the report)
        warnings.simplefilter("ignore", SolverWarning)
        pending = list(range(len(runs)))
        while pending:
            first = runs[pending[0]]
            if first.engine is not None:
                results[pending.pop(0)] = _simulate_mujoco(first)
                continue
            group = [i for i in pending if first.batches_with(runs[i])]
            grouped = set(group)
            pending = [i for i in pending if i not in grouped]
            batch = [runs[i] for i in group]
            motors = None if first.motors is None else [r.motors for r in batch]
            out = simulate_batch(
                [r.arm for r in batch], [r.controller for r in batch],
                reference=[r.reference for r in batch], friction=[r.friction for r in batch],
                disturbance=[r.disturbance for r in batch],
                noise=[r.noise for r in batch] if first.noise is not None else None,
                settings=first.settings, t_final=first.t_final, x0=[r.x0 for r in batch],
                sensors=first.sensors, motors=motors, tracking_bound=first.tracking_bound,
                transient=first.transient,
                payloads=None if first.payloads is None else [r.payloads for r in batch],
                payloads_in_model=first.payloads_in_model)
            for i, result in zip(group, out):
                results[i] = result
    if any(run.obstacles for run in runs):
        from smcarm.task.metrics import judge_clearance
        for i, run in enumerate(runs):
            if run.obstacles:
                results[i] = judge_clearance(run.arm, run.obstacles, results[i])
    return results


def discrete_controller(scenario: Scenario, label: str, settings: Sampled | None = None):
    """`smcarm.DiscreteController` running controller ``label`` of ``scenario`` as the
    scenario's simulation runs it (`inputs`): the same controller and model, plant
    arm, reference, rate and the measurement chain's velocity estimator. ``settings``
    (sampled-data) overrides the scenario's."""
    from smcarm.deploy import DiscreteController

    settings = settings or scenario.settings
    if not isinstance(settings, Sampled):
        raise ScenarioError("simulation.mode: a DiscreteController runs at a fixed rate; the "
                            "scenario's simulation is continuous: set simulation.mode = "
                            "\"sampled\" or pass settings=smcarm.Sampled(rate=...)")
    run = inputs(Job(scenario, label, settings, scenario.setting_name))
    estimator = None
    if run.sensors is not None:
        estimator = run.sensors.estimator(scenario.n_joints, scenario.noise.q_std)
    return DiscreteController(run.controller, run.arm, rate=settings.rate,
                              reference=run.reference, estimator=estimator,
                              payloads=run.payloads if run.payloads_in_model else None)


def _simulate_mujoco(run: RunInputs) -> Result:
    from smcarm.backends.mujoco_plant import simulate_mujoco
    return simulate_mujoco(run.arm, run.controller, reference=run.reference,
                           friction=run.friction, disturbance=run.disturbance, noise=run.noise,
                           settings=run.settings, t_final=run.t_final, x0=run.x0,
                           timestep=run.engine.timestep, integrator=run.engine.integrator,
                           sensors=run.sensors, tracking_bound=run.tracking_bound,
                           transient=run.transient, payloads=run.payloads,
                           payloads_in_model=run.payloads_in_model)


# -- running ---------------------------------------------------------------------------------

def run_job(job: Job) -> Run:
    result, = simulate_inputs([inputs(job)])
    return Run(job.scenario, job.label, result, job.setting, key=job.key)


def run_one(scenario: Scenario, label: str, settings: Continuous | Sampled | None = None,
            setting: str | None = None) -> Run:
    """One run, its output fitted to `MAX_ROWS` (see `plan`)."""
    return run_job(plan(scenario, label, settings, setting))


def simulate_scenario(scenario: Scenario, label: str,
                      settings: Continuous | Sampled | None = None,
                      t_final: float | None = None) -> Result:
    """Run controller ``label`` on ``scenario``'s plant -- the path the CLI takes -- and
    return its `smcarm.Result`; ``settings`` and ``t_final`` override the scenario's."""
    from smcarm import _checks as v

    v.choice("label", label, tuple(scenario.controllers))
    if t_final is not None:
        scenario = replace(scenario, t_final=v.positive("t_final", t_final))
    return run_one(scenario, label, settings).result


def _as_job(job) -> Job:
    if isinstance(job, Job):
        return job
    scenario, label, *rest = job
    settings = rest[0] if rest else None
    setting = rest[1] if len(rest) > 1 else None
    expected = rest[2] if len(rest) > 2 else None
    return plan(scenario, label, settings, setting, expected)


def run_many(jobs: Iterable, progress: Progress | None = None,
             workers: int | None = None, on_done: Callable[[Run], None] | None = None,
             reuse: Callable[[Job], Result | None] | None = None) -> list[Run]:
    """Run jobs (`Job`, or ``(scenario, label[, settings, setting_name])`` tuples) on
    all cores, in order.

    ``reuse(job)`` may return a finished `Result` of that very job (its key matched)
    instead of running it; ``on_done(run)`` is called as each new run finishes (e.g. to
    save it at once). On KeyboardInterrupt the jobs not yet started are cancelled, the
    running ones finish (and reach ``on_done``), then the interrupt propagates."""
    jobs = [_as_job(j) for j in jobs]
    if not jobs:
        return []
    workers = workers or max(1, min(len(jobs), os.cpu_count() or 1))
    count = [0]
    lock = threading.Lock()

    def work(job: Job) -> Run:
        old = reuse(job) if reuse else None
        if old is not None:
            run = Run(job.scenario, job.label, old, job.setting, reused=True, key=job.key)
        else:
            run = run_job(job)
            if on_done:  # outside the lock: saving is I/O and touches only this run's files
                on_done(run)
        with lock:
            count[0] += 1
            if progress:
                progress(f"[{count[0]}/{len(jobs)}] {run.scenario.name} {run.label} "
                         f"({run.setting}): {_outcome(job, run)}")
        return run

    pool = ThreadPoolExecutor(workers)
    try:
        futures = [pool.submit(work, job) for job in jobs]
        return [f.result() for f in futures]
    except BaseException:
        pool.shutdown(wait=True, cancel_futures=True)
        raise
    finally:
        pool.shutdown(wait=True)


def _outcome(job: Job, run: Run) -> str:
    status = run.result.status
    if run.reused:
        return f"{status} (reused from the output folder)"
    if job.expected and job.expected[0] == status:
        return f"{status} (expected: {job.expected[1]})"
    return status


def run_scenario(scenario: Scenario, labels: Iterable[str] | None = None,
                 progress: Progress | None = None,
                 on_done: Callable[[Run], None] | None = None,
                 reuse: Callable[[Job], Result | None] | None = None) -> list[Run]:
    return run_many(plan_scenario(scenario, labels), progress, on_done=on_done, reuse=reuse)
