"""Timing a task for energy and cycle time, with the controller in the closed loop.

The decision variables are the cycle's moves' paces: move i runs ``stretch[i]`` >= 1
times slower than its time-optimal (or jerk-limited, or given quintic) timing
(`smcarm.task.plan.stretched`: q(t / λ), so every limit the fastest timing respects
still holds); the waypoints, the dwells and the path stay. Each trial simulates the
whole task -- every cycle, with the scenario's plant, friction, motors and payload
events -- with the chosen controller, on the path every command takes
(`smcarm.experiment.inputs` / `simulate_inputs`), and scores

* the cycle time, and
* the energy per cycle: the energy drawn from the supply with ``[motors]``
  (`smcarm.task.metrics.cycle_table`), else the positive mechanical work
  ∫ max(Σ τ_j dq_j, 0) dt (what a drive without regeneration must supply).

A trial whose run does not complete or loses tracking is infeasible.

Two studies per controller, on Optuna (seeded, so a plan is reproducible):

* the Pareto front energy against cycle time (NSGA-II over the stretches in
  [1, ``max_stretch``]);
* the energy-optimal timing at a given cycle time, ``factor`` × the minimum: the
  slack (factor − 1) × T_min is shared among the moves by weights w_i in (0, 1]
  (TPE), move i taking d_i + slack w_i / Σ w -- every trial has exactly that cycle
  time -- against the uniform stretch (every move slowed alike) at the same cycle
  time and the time-optimal timing.

Trials are simulated in batches of `BATCH` (one compiled call each).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from smcarm.task.metrics import cycle_table
from smcarm.task.plan import assemble, run_length

BATCH = 10


def _energy(result, plan, motors) -> float:
    rows = cycle_table(plan, result, motors)
    if not rows:
        return math.nan
    if rows[0]["supply_energy"] is not None:
        return float(np.mean([r["supply_energy"] for r in rows]))
    power = np.maximum(np.sum(result.tau * result.dq, axis=1), 0.0)
    t = result.t
    ends = plan.cycle_starts
    sel = (t >= ends[0]) & (t <= ends[-1])
    return float(np.trapezoid(power[sel], t[sel]) / (len(ends) - 1))


def energy_measure(scenario) -> str:
    return ("supply energy per cycle (J)" if scenario.motors is not None else
            "positive mechanical work per cycle (J)")


class Evaluator:
    """Simulates a scenario's task with one controller at given move stretches."""

    def __init__(self, scenario, label, max_stretch: float):
        if scenario.plan is None or scenario.plan.moves is None:
            raise ValueError("plan needs a scenario with a [task] of waypoints (timing "
                             "time-optimal, jerk-limited or quintic)")
        self.scenario, self.label = scenario, label
        self.parts = scenario.plan.moves
        self.period = scenario.settings.period
        self.durations = np.array([m.duration for m in self.parts.moves])
        #: the cycle at the fastest pace: the moves and the dwells between them
        self.minimum_cycle_time = scenario.plan.cycle_time
        dwells = self.minimum_cycle_time - self.durations.sum()
        longest = max_stretch * self.durations.sum() + dwells
        end = longest * scenario.task.cycles + scenario.task.settle
        # one length for every trial, so that a batch shares one compiled call
        self.t_final = run_length(end, scenario.settings)

    def run(self, stretches) -> list[dict]:
        from smcarm.control.references import Trajectory
        from smcarm.experiment import Job, inputs, simulate_inputs

        sc = self.scenario
        runs, plans = [], []
        for stretch in stretches:
            p = assemble(sc.task, self.parts, self.period, stretch)
            trial = dataclasses.replace(sc, plan=p, reference=Trajectory(trajectory=p.trajectory),
                                        t_final=self.t_final)
            runs.append(inputs(Job(trial, self.label, sc.settings, sc.setting_name)))
            plans.append(p)
        out = []
        for p, stretch, result in zip(plans, stretches, simulate_inputs(runs)):
            ok = result.ok
            out.append({"stretch": [float(x) for x in stretch], "cycle_time": p.cycle_time,
                        "energy": _energy(result, p, sc.motors) if result.completed else math.nan,
                        "status": result.status, "feasible": bool(ok)})
        return out


def _optuna():
    import optuna
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    return optuna


def pareto(ev: Evaluator, trials: int, max_stretch: float, seed: int) -> list[dict]:
    """Every trial of the NSGA-II study, the front marked (``front``)."""
    optuna = _optuna()
    sampler = optuna.samplers.NSGAIISampler(seed=seed, population_size=min(20, max(trials, 2)))
    study = optuna.create_study(directions=["minimize", "minimize"], sampler=sampler)
    k = len(ev.durations)
    rows = []
    # the time-optimal timing first: the front's fast end
    study.enqueue_trial({f"stretch_{i}": 1.0 for i in range(k)})
    while len(rows) < trials:
        batch = [study.ask() for _ in range(min(BATCH, trials - len(rows)))]
        stretches = [[t.suggest_float(f"stretch_{i}", 1.0, max_stretch) for i in range(k)]
                     for t in batch]
        for t, r in zip(batch, ev.run(stretches)):
            if r["feasible"] and math.isfinite(r["energy"]):
                study.tell(t, [r["cycle_time"], r["energy"]])
            else:
                study.tell(t, state=optuna.trial.TrialState.FAIL)
            rows.append({"trial": t.number, **r})
    feasible = [r for r in rows if r["feasible"] and math.isfinite(r["energy"])]
    for r in rows:
        r["front"] = r in feasible and not any(
            o["cycle_time"] <= r["cycle_time"] and o["energy"] <= r["energy"] and
            (o["cycle_time"] < r["cycle_time"] or o["energy"] < r["energy"]) for o in feasible)
    return rows


def at_cycle_time(ev: Evaluator, factor: float, trials: int, seed: int) -> dict:
    """The energy-optimal sharing of the slack at ``factor`` × the minimum cycle time,
    with the uniform stretch and the time-optimal timing beside it."""
    optuna = _optuna()
    d = ev.durations
    slack = (factor - 1.0) * ev.minimum_cycle_time
    k = len(d)

    def stretch_of(weights):
        w = np.asarray(weights, dtype=float)
        return (d + slack * w / w.sum()) / d

    uniform = stretch_of(d)  # slack shared in proportion: every move slowed alike
    fastest, even = ev.run([np.ones(k), uniform])
    study = optuna.create_study(direction="minimize",
                                sampler=optuna.samplers.TPESampler(seed=seed))
    study.enqueue_trial({f"w_{i}": float(x / d.max()) for i, x in enumerate(d)})
    best = None
    done = 0
    while done < trials:
        batch = [study.ask() for _ in range(min(BATCH, trials - done))]
        stretches = [stretch_of([t.suggest_float(f"w_{i}", 0.01, 1.0) for i in range(k)])
                     for t in batch]
        for t, r in zip(batch, ev.run(stretches)):
            if r["feasible"] and math.isfinite(r["energy"]):
                study.tell(t, r["energy"])
                if best is None or r["energy"] < best["energy"]:
                    best = r
            else:
                study.tell(t, state=optuna.trial.TrialState.FAIL)
        done += len(batch)
    return {"factor": factor, "time_optimal": fastest, "uniform": even, "best": best}


def optimise(scenario, labels, *, trials: int = 100, factor: float = 1.2,
             max_stretch: float = 2.0, seed: int = 0) -> dict:
    """For each controller label: the Pareto front and the energy-optimal timing at
    ``factor`` × the minimum cycle time (module docstring)."""
    out = {}
    for label in labels:
        ev = Evaluator(scenario, label, max(max_stretch, factor))
        front = pareto(ev, trials, max_stretch, seed)
        chosen = at_cycle_time(ev, factor, trials, seed)
        fast, best = chosen["time_optimal"], chosen["best"]
        saving = (math.nan if best is None or not fast["feasible"] else
                  1.0 - best["energy"] / fast["energy"])
        out[label] = {"controller": scenario.controllers[label].name,
                      "minimum_cycle_time": ev.minimum_cycle_time, "trials": front,
                      "at_cycle_time": chosen, "saving": saving}
    return out
