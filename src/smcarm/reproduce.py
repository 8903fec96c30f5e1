"""The thesis reproduction: runs, convergence study, quirk effects, claims, checks.

Everything the report shows is computed here from simulations; the report layer
only renders it. Claims are decided from the numbers, never written in.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field

import numpy as np

from smcarm import explain, thesis
from smcarm.experiment import Job, Progress, Run, plan, run_many
from smcarm.scenario.schema import SETTINGS, Scenario, ScenarioError, load
from smcarm.simulation.settings import Continuous, Sampled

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
class Claim:
    preset: str
    text: str
    supported: bool | None
    evidence: str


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
    explanations: explain.Explanation | None = None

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


def reproduce(presets=DEFAULT_PRESETS, overrides=(), progress: Progress | None = None,
              convergence: bool = True, on_done=None, reuse=None) -> Reproduction:
    """Run the presets, their convergence study, quirk and gain-reading variants.

    ``on_done(run)`` sees each main run as it finishes (the CLI saves it at once);
    ``reuse(job)`` may hand back a main run's saved result instead of running it."""
    return run_plan(plan_reproduction(presets, overrides, convergence), progress, on_done, reuse)


def plan_reproduction(presets=DEFAULT_PRESETS, overrides=(), convergence: bool = True) -> Plan:
    """Load the presets and plan every run; raises ValueError (naming the field) for a
    scenario or a request that cannot be met, before anything runs."""
    scenarios = {}
    for preset in presets:  # by the scenario's name: a preset may be a path to a file
        sc = load(preset, list(overrides))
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
    for key, job in (explain.extra_jobs(scenarios, reading_jobs.values()) if convergence else {}).items():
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
    rep.explanations = explain.explain(explain.candidate_records(rep))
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
        sc = _with_controller(base, dataclasses.replace(proposed, quirks=(quirk,)))
        jobs[quirk] = (sc, "afstsmc", None, "quirk " + quirk)
    sc = _with_controller(base, dataclasses.replace(proposed, quirks=tuple(QUIRK_TEXT)))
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


# -- measures used by the claims ----------------------------------------------------------

def chatter_span(t, tau, window: float = 0.01, level: float = 0.01) -> float:
    """End of the last window (``window`` s) in which tau varies more than a
    monotone signal could: total variation minus net change above ``level`` times
    the torque's range. 0 if it never chatters."""
    t, tau = np.asarray(t), np.asarray(tau)
    dt = t[1] - t[0]
    n = max(2, int(round(window / dt)))
    span = np.ptp(tau)
    if span == 0:
        return 0.0
    last = 0.0
    steps = np.abs(np.diff(tau))
    for start in range(0, len(tau) - n, n):
        seg = slice(start, start + n)
        excess = steps[seg].sum() - abs(tau[start + n] - tau[start])
        if excess > level * span:
            last = float(t[start + n])
    return last


def claims(rep: Reproduction, preset: str) -> list[Claim]:
    runs = {label: rep.runs[(preset, label)] for (p, label) in rep.runs if p == preset}
    four = [c for c in thesis.CONTROLLERS if c in runs]
    out = []

    def ok(*labels):
        return all(runs[x].result.completed for x in labels if x in runs)

    if "afstsmc" in runs and len(four) == 4 and ok(*four):
        for j in (1, 2):
            iae = {c: runs[c].result.metric("IAE", j) for c in four}
            best = min(iae, key=iae.get)
            out.append(Claim(preset, f"AF-STSMC has the lowest IAE of the four controllers (link {j})",
                             best == "afstsmc",
                             "; ".join(f"{c} {iae[c]:.4g}" for c in four) + " rad·s"))
    if "afstsmc" in runs and "smc" in runs and ok("afstsmc", "smc"):
        for j in (1, 2):
            a, b = (runs[c].result.metric("TV", j) for c in ("afstsmc", "smc"))
            out.append(Claim(preset, f"AF-STSMC chatters less than SMC (total variation of tau, link {j})",
                             a < b, f"TV afstsmc {a:.4g} vs smc {b:.4g} N·m"))
    if "afstsmc" in runs and ok("afstsmc"):
        r = runs["afstsmc"].result
        late = r.t >= r.t[-1] - 2.0
        for j in (1, 2):
            err = float(np.sqrt(np.mean(r.friction_error[late, j - 1] ** 2)))
            size = float(np.sqrt(np.mean(r.friction[late, j - 1] ** 2)))
            out.append(Claim(preset, f"the friction estimate converges to the actual friction (link {j})",
                             err <= 0.1 * size,
                             f"RMS(F - F̂) over the last 2 s {err:.3g} N·m vs RMS(F) {size:.3g} N·m "
                             f"(supported if <= 10 %)"))
        for j in (1, 2):
            span = chatter_span(r.t, r.tau[:, j - 1])
            claimed = thesis.CHATTER_SPAN[j]
            out.append(Claim(preset, f"early chattering lasts about {claimed} s (link {j})",
                             0.5 * claimed <= span <= 2 * claimed,
                             f"measured {span:.3g} s (supported within a factor 2)"))
        for j in (1, 2):
            peak = float(np.max(np.abs(r.e[:, j - 1])))
            out.append(Claim(preset, f"position error stays below {thesis.POSITION_ERROR_BOUND} rad (link {j})",
                             peak < thesis.POSITION_ERROR_BOUND, f"max |e| = {peak:.3g} rad"))
            vpeak = float(np.max(np.abs(r.de[:, j - 1])))
            bound = thesis.VELOCITY_ERROR_BOUND[j]
            out.append(Claim(preset, f"velocity error stays below {bound} rad/s (link {j})",
                             vpeak < bound, f"max |de| = {vpeak:.3g} rad/s"))
        for j in (1, 2):
            ours = r.metric("IAE", j, "0.05")
            printed = thesis.TABLES[j]["afstsmc"]["IAE"]
            out.append(Claim(preset, f"Table 5.{4 + j}'s AF-STSMC IAE {printed:g} is reproduced (within 10 %)",
                             abs(ours / printed - 1) <= 0.1, f"ours {ours:.4g} rad·s (0.05 s grid)"))
    for label, run in runs.items():
        if not run.result.completed:
            out.append(Claim(preset, f"{label} completes the {run.scenario.t_final:g} s run", False,
                             run.result.message))
    return out


def table_consistency() -> list[dict]:
    """What the printed indices imply about the error signal behind them.

    ISE = ∫e² <= max|e| · ∫|e|, so ISE / IAE is a lower bound on the peak error;
    ITAE / IAE is the error's mean time. On a 0.05 s grid starting from e(0) = 0,
    every nonzero sample has t >= 0.05 s, so ITAE / IAE >= 0.05 s.
    """
    out = []
    for j in (1, 2):
        for c in thesis.CONTROLLERS:
            row = thesis.TABLES[j][c]
            peak = row["ISE"] / row["IAE"]
            centroid = row["ITAE"] / row["IAE"]
            problems = []
            if c == "afstsmc" and peak > thesis.POSITION_ERROR_BOUND:
                problems.append(f"needs |e| >= {peak:.3g} rad, but the text says |e| < "
                                f"{thesis.POSITION_ERROR_BOUND} rad")
            if centroid < 0.05:
                problems.append(f"mean error time {centroid:.3g} s is below the first grid "
                                f"point (0.05 s)")
            if row["ITAE"] > thesis.HORIZON * row["IAE"]:
                problems.append(f"ITAE > {thesis.HORIZON:g} s × IAE is impossible over "
                                f"0–{thesis.HORIZON:g} s")
            if row["ITSE"] > thesis.HORIZON * row["ISE"]:
                problems.append(f"ITSE > {thesis.HORIZON:g} s × ISE is impossible over "
                                f"0–{thesis.HORIZON:g} s")
            out.append({"joint": j, "controller": c, "implied_peak": peak,
                        "mean_time": centroid, "problems": problems})
    return out


def nearest_matches(rep: Reproduction) -> list[dict]:
    """For each printed value, the closest of our numbers for the same controller,
    joint and index, over every preset and grid (a hint at how it was obtained)."""
    recs = rep.records()
    out = []
    for j in (1, 2):
        for c in thesis.CONTROLLERS:
            for m in thesis.INDICES:
                printed = thesis.TABLES[j][c][m]
                cands = [r for r in recs if r["controller"] == c and r["label"] == c
                         and r["joint"] == j and r["metric"] == m and r["value"] > 0]
                if not cands:
                    continue
                best = min(cands, key=lambda r: abs(math.log(r["value"] / printed)))
                out.append({"joint": j, "controller": c, "metric": m, "printed": printed,
                            "value": best["value"], "scenario": best["scenario"],
                            "grid": best["grid"], "ratio": best["value"] / printed})
    return out


def reading_distance(run: Run) -> float:
    """RMS log-ratio of our IAE (0.05 s grid) to the printed IAE, both links."""
    if not run.result.completed:
        return math.inf
    c = run.controller
    logs = [math.log(run.result.metric("IAE", j, "0.05") / thesis.TABLES[j][c]["IAE"]) for j in (1, 2)]
    return math.sqrt(sum(x * x for x in logs) / 2)


