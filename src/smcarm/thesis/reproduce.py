"""The thesis reproduction: the presets' runs, the convergence study, the quirk and
gain-reading variants, and the runs and records the explanation search needs.

Everything the report (`smcarm.thesis.report`) shows is computed here and in
`smcarm.thesis.claims` and `smcarm.thesis.explain` from simulations; the report only
renders it. Claims are decided from the numbers, never written in.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

from smcarm.experiment import Job, Progress, Run, plan, run_many
from smcarm.scenario.schema import SETTINGS, Scenario, ScenarioError, load
from smcarm.simulation.settings import Continuous, Sampled
from smcarm.thesis import explain
from smcarm.thesis.claims import Claim, claims
from smcarm.thesis.quirks import with_quirks
from smcarm.thesis.tables import CONTROLLERS

DEFAULT_PRESETS = ("thesis-code", "thesis-corrected", "physical")

#: The convergence study: no conclusion may rest on one solver setting.
CONVERGENCE = {
    "sampled 1 kHz": Sampled(rate=1_000.0),
    "sampled 10 kHz": SETTINGS["converged"],
    "sampled 100 kHz": Sampled(rate=100_000.0, output_every=100),
    "ode45 rtol 1e-3": SETTINGS["ode45"],
    # a tighter tolerance on a short step budget: shows where the step collapses
    "rtol 1e-6": Continuous(rtol=1e-6, atol=1e-9, max_steps=20_000),
}
#: Settings expected to end a run early: status and why (the progress line says so).
EXPECTED = {"rtol 1e-6": ("step-budget", "a 20 000-step budget at tight tolerance shows where "
                                         "the step collapses")}
#: The convergence study's ode45 setting: the explanation search may read a printed
#: value as this setting's number instead of the preset's own.
ODE45 = "ode45"
#: Two settings whose indices must agree for a number to count as converged.
CONVERGED_PAIR = ("sampled 10 kHz", "sampled 100 kHz")
CONVERGED_RTOL = 0.01

QUIRK_TEXT = {
    "adaptive-inputs": "1: adaptive law takes memberships from q1 and dq1 (and e2 = dq1 - qd2)",
    "adaptive-error-rate": "2: adaptive law uses de = qd - dqd",
    "coriolis-c21": "3: equivalent control builds C21 = h q1 instead of h dq1",
    "twisting-joint2": "6: super-twisting sqrt term lost on joint 2 (MATLAB broadcasting)",
}


@dataclass
class Reproduction:
    presets: tuple[str, ...]
    scenarios: dict[str, Scenario]
    runs: dict[tuple[str, str], Run]
    convergence: dict[tuple[str, str, str], Run]
    quirk_runs: dict[str, Run]
    reading_runs: dict[str, Run]
    claims: list[Claim] = field(default_factory=list)
    elapsed: float = 0.0
    explain_runs: dict[str, Run] = field(default_factory=dict)  # the other gain readings
    explanations: explain.Explanation | None = None  # see `explanation`

    def records(self) -> list[dict]:
        return [r for run in self.runs.values() for r in run.records()]

    def converged(self, preset: str, label: str) -> bool | None:
        a, b = (self.convergence.get((preset, label, s)) for s in CONVERGED_PAIR)
        if a is None or b is None or not (a.result.completed and b.result.completed):
            return None
        return all(_close(a.result.metric(m, j), b.result.metric(m, j), CONVERGED_RTOL)
                   for m in ("IAE", "ISE") for j in range(1, a.result.n_joints + 1))


@dataclass(frozen=True)
class Plan:
    """What a reproduction will run: the scenarios and every job, planned (`plan`:
    output fitted to the memory budget, impossible requests refused) before any runs."""

    scenarios: dict[str, Scenario]
    jobs: list[Job]
    keys: list[tuple]
    convergence: bool

    def main_jobs(self) -> list[Job]:
        """The presets' own runs (saved under runs/<preset>/ and reused by a rerun)."""
        return [job for job, key in zip(self.jobs, self.keys) if key[0] == "run"]


def thesis_laws(sc: Scenario) -> Scenario:
    """``sc`` with only the controllers whose type is one of the thesis's four laws
    (`smcarm.thesis.tables.CONTROLLERS`; a relabelled one, ``afstsmc-retuned``, stays):
    what the reproduction runs, so that a preset may list other laws for
    ``smcarm compare`` (physical lists the wider family) and the records stay the
    thesis's."""
    kept = {label: c for label, c in sc.controllers.items() if c.name in CONTROLLERS}
    return sc if len(kept) == len(sc.controllers) else dataclasses.replace(sc, controllers=kept)


def reproduce(presets=DEFAULT_PRESETS, overrides=(), progress: Progress | None = None,
              convergence: bool = True, on_done=None, reuse=None) -> Reproduction:
    """Run the presets, their convergence study, quirk and gain-reading variants.

    ``on_done(run)`` sees each main run as it finishes (the CLI saves it at once);
    ``reuse(job)`` may hand back a main run's saved result instead of running it."""
    return run_plan(plan_reproduction(presets, overrides, convergence), progress, on_done, reuse)


def plan_reproduction(presets=DEFAULT_PRESETS, overrides=(), convergence: bool = True) -> Plan:
    """Load the presets and plan every run of their thesis controllers (`thesis_laws`);
    raises ValueError (naming the field) for a scenario or a request that cannot be met,
    before anything runs."""
    scenarios = {}
    for preset in presets:  # by the scenario's name: a preset may be a path to a file
        sc = thesis_laws(load(preset, list(overrides)))
        if sc.name in scenarios:
            raise ScenarioError(f"{preset}: another scenario to reproduce is named "
                                f"{sc.name!r} too; give each a name of its own")
        scenarios[sc.name] = sc
    jobs, keys = [], []
    for name, sc in scenarios.items():
        for label in sc.controllers:
            jobs.append((sc, label, None, None))
            keys.append(("run", name, label, None))
            if convergence:
                for sname, st in CONVERGENCE.items():
                    if st == sc.settings:  # the main run already is this one
                        continue
                    jobs.append((sc, label, st, sname, EXPECTED.get(sname)))
                    keys.append(("conv", name, label, sname))
    quirk_jobs = _quirk_jobs(scenarios) if convergence else {}
    reading_jobs = _reading_jobs(scenarios) if convergence else {}
    for key, job in quirk_jobs.items():
        jobs.append(job)
        keys.append(("quirk", key, None, None))
    for key, job in reading_jobs.items():
        jobs.append(job)
        keys.append(("reading", key, None, None))
    for key, job in (extra_jobs(scenarios, reading_jobs.values()) if convergence else {}).items():
        jobs.append(job)
        keys.append(("explain", key, None, None))
    planned = [plan(*job) for job in jobs]
    return Plan(scenarios, planned, keys, convergence)


def run_plan(p: Plan, progress: Progress | None = None, on_done=None, reuse=None) -> Reproduction:
    start = time.perf_counter()
    scenarios, jobs, keys = p.scenarios, p.jobs, p.keys
    presets = tuple(scenarios)
    # the long runs first, so the two cores finish together
    order = sorted(range(len(jobs)), key=lambda i: -_cost(jobs[i]))
    main = {id(job) for job in p.main_jobs()}
    done = run_many([jobs[i] for i in order], progress,
                    on_done=None if on_done is None else
                    (lambda run: on_done(run) if run.setting == run.scenario.setting_name
                     and run.scenario is scenarios.get(run.scenario.name) else None),
                    reuse=None if reuse is None else
                    (lambda job: reuse(job) if id(job) in main else None))
    runs, conv, quirks, readings, extra = {}, {}, {}, {}, {}
    for i, run in zip(order, done):
        kind, a, b, c = keys[i]
        if kind == "run":
            runs[(a, b)] = run
        elif kind == "conv":
            conv[(a, b, c)] = run
        elif kind == "quirk":
            quirks[a] = run
        elif kind == "reading":
            readings[a] = run
        else:
            extra[a] = run
    if p.convergence:
        for (name, label), run in runs.items():
            for sname, st in CONVERGENCE.items():
                if st == scenarios[name].settings:
                    conv[(name, label, sname)] = run
    rep = Reproduction(tuple(presets), scenarios, runs, conv, quirks, readings, explain_runs=extra)
    rep.claims = [c for name in presets for c in claims(rep, name)]
    rep.elapsed = time.perf_counter() - start
    rep.explanations = explain.explain(candidate_records(rep))
    return rep


def _cost(job: Job) -> float:
    st = job.settings
    return st.rate if isinstance(st, Sampled) else 5e4 / st.rtol ** 0.2


def _quirk_jobs(scenarios) -> dict[str, tuple]:
    """thesis-corrected AF-STSMC with one published coding error put back at a time,
    all of them, and the plant and parameter choices of quirks 4 and 5 changed."""
    if "thesis-corrected" not in scenarios:
        return {}
    base = scenarios["thesis-corrected"]
    proposed = base.controllers["afstsmc"]
    jobs = {}
    for quirk in QUIRK_TEXT:
        sc = _with_controller(base, with_quirks(proposed, (quirk,)))
        jobs[quirk] = (sc, "afstsmc", None, "quirk " + quirk)
    sc = _with_controller(base, with_quirks(proposed, tuple(QUIRK_TEXT)))
    jobs["all"] = (sc, "afstsmc", None, "all coding errors")
    physical_g = load("thesis-corrected", ["arm.model=physical"])
    jobs["4: physical gravity and Coriolis"] = (physical_g, "afstsmc", None, "physical G, C")
    text_sets = load("thesis-corrected", ["controllers.afstsmc.basis=text"])
    jobs["5: text's fuzzy sets (pi/4, eps 0)"] = (text_sets, "afstsmc", None, "sigma pi/4")
    sin_friction = load("thesis-corrected", ["friction.law=sin"])
    jobs["5: text's friction 6 sin(dq)"] = (sin_friction, "afstsmc", None, "sin friction")
    return jobs


def _reading_jobs(scenarios) -> dict[str, tuple]:
    """Both readings of the super-twisting gain names on the code's corrected plant."""
    if "thesis-corrected" not in scenarios:
        return {}
    out = {}
    for kind, preset in (("stsmc", "table-5.4"), ("stsmc", "table-5.4-code-reading"),
                         ("afstsmc", "table-5.3"), ("afstsmc", "table-5.3-code-reading"),
                         ("afstsmc", "appendix")):
        sc = load("thesis-corrected", [f"controllers.{kind}.preset={preset}"] +
                  (["controllers.afstsmc.basis=code"] if kind == "afstsmc" else []))
        out[f"{kind} {preset}"] = (sc, kind, None, preset)
    return out


def _with_controller(sc: Scenario, controller) -> Scenario:
    return dataclasses.replace(sc, controllers={**sc.controllers, "afstsmc": controller})


def _close(a, b, rtol) -> bool:
    return abs(a - b) <= rtol * max(abs(a), abs(b), 1e-300)


# -- the explanation search's runs and records ------------------------------------------------------------------

def gains_of(controller) -> dict:
    """The controller's gains, as its class declares them (`Controller.gains`): what a
    gain reading (a named gain set) changes; quirks, basis and limits are not gains."""
    return {g.name: getattr(controller, g.name) for g in type(controller).gains()}


def _preset_gains(controller, preset) -> dict:
    """The gains a named gain set gives (lists as tuples, as the fields hold them)."""
    names = {g.name for g in type(controller).gains()}
    return {k: tuple(v) if isinstance(v, (list, tuple)) else v for k, v in preset.items()
            if k in names}


def gain_name(controller) -> str | None:
    own = gains_of(controller)
    for name, preset in type(controller).presets.items():
        g = _preset_gains(controller, preset)
        if g and all(own.get(k) == v for k, v in g.items()):
            return name
    return None


def _variants(controller):
    """The controller with each of its other named gain sets (gains only)."""
    own = gains_of(controller)
    for name, preset in type(controller).presets.items():
        g = _preset_gains(controller, preset)
        if g and any(own.get(k) != v for k, v in g.items()):
            yield name, dataclasses.replace(controller, **g)


def extra_jobs(scenarios, existing=()) -> dict:
    """The runs the search needs that the reproduction does not run already: each
    super-twisting controller of each preset with its other named gain sets.
    ``existing``: jobs ``(scenario, label, settings, name)`` already planned."""
    have = {(sc.name, sc.controllers[label]) for sc, label, st, _ in existing if st is None}
    out = {}
    for name, sc in scenarios.items():
        for label in ("stsmc", "afstsmc"):
            ctrl = sc.controllers.get(label)
            if ctrl is None or ctrl.name != label:
                continue
            for gname, variant in _variants(ctrl):
                if (name, variant) in have:
                    continue
                job_sc = dataclasses.replace(sc, controllers={**sc.controllers, label: variant})
                out[f"{name} {label} {gname}"] = (job_sc, label, None, gname)
    return out


def candidate_records(rep) -> list[dict]:
    """Every number the search may use, from a `Reproduction`: the
    main runs, their ode45 runs from the convergence study, and the gain-reading runs
    (of the reproduction and of `extra_jobs`). Runs that change anything but the
    gains or the setting (the quirk runs) are left out."""
    runs = [(run, None) for run in rep.runs.values()]
    runs += [(run, ODE45) for (p, l, s), run in rep.convergence.items()
             if CONVERGENCE[s] == SETTINGS[ODE45] and rep.scenarios[p].settings != SETTINGS[ODE45]]
    runs += [(run, None) for run in rep.reading_runs.values()]
    runs += [(run, None) for run in getattr(rep, "explain_runs", {}).values()]
    out, seen = [], set()
    for run, setting in runs:
        name = run.scenario.name
        main_sc = rep.scenarios.get(name)
        if main_sc is None or run.label not in CONTROLLERS or run.label not in main_sc.controllers:
            continue
        main = main_sc.controllers[run.label]
        ctrl = run.scenario.controllers[run.label]
        if ctrl.name != run.label or dataclasses.replace(ctrl, **gains_of(main)) != main:
            continue
        if run.scenario.settings != main_sc.settings and setting is None:
            continue
        main_gains = gains_of(ctrl) == gains_of(main)
        key = (name, run.label, setting, main_gains or gain_name(ctrl))
        if key in seen:
            continue
        seen.add(key)
        for r in run.records():
            out.append({**r, "setting": setting or main_sc.setting_name, "gains": gain_name(ctrl),
                        "main_setting": setting is None, "main_gains": main_gains})
    return out


def explanation(rep) -> explain.Explanation:
    """The reproduction's explanation (computed once, kept on it)."""
    ex = getattr(rep, "explanations", None)
    if ex is None:
        ex = explain.explain(candidate_records(rep))
        try:
            rep.explanations = ex
        except AttributeError:
            pass
    return ex
