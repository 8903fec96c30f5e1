"""Cross-validation of the simulator against MuJoCo: each controller of a scenario on
both plants, the same controller step (`smcarm.DiscreteController`), the same
sampled-data loop; only the integration of the arm differs.

`validate` returns one `Agreement` per controller; the CLI's ``smcarm validate``
prints it. Two plants agree when, on every joint,

* the trajectories differ by at most `Q_TOL` rad (largest |Δq| over the run), and
* every index of the tracking error and of the torque (`CHECKED`) differs, relative
  to the simulator's value, by at most max(`REL_TOL`, `SPREAD_FACTOR` x its spread),
  the spread being the range of that index (relative to the simulator's value) over
  the simulator's run and its `SHADOWS` shadow runs: smcarm's own plant started from
  initial positions moved by at most `SHADOW_DELTA` rad (`shadow_scenarios`).

Why the shadows. Both plants evaluate the same forces at the same stage states (the
friction and disturbance at every RK stage, `smcarm.backends.mujoco_plant`), and in
open loop they then agree to rounding (1e-15 rad on the Panda, 0.3 s of a
chattering torque). A loop closed by a continuous law (computed torque, PD, ISMC,
NFTSMC, AG-STA on the presets) keeps them there: max|Δq| <= 6e-11 rad, every index
within 0.1 %. A super-twisting law whose sliding variable sits at rounding level
on a joint with Coulomb friction, sgn(dq), does not: each sample's torque depends on
where s and dq cross zero, so any difference, the two engines' rounding included,
doubles in about 0.1 s until it reaches the chattering's own size (on the Panda's
AF-STSMC: 5e-10 rad at 0.1 s, 6e-8 at 1 s, 4e-6 at 2 s). From then on the two runs
are two realisations of the same chattering, and an index of an error that is
chattering only (RMS 5e-5 to 1e-4 rad) differs by what the loop's own sensitivity
makes it differ, not by a plant difference: smcarm against itself from q0 moved by
1e-12 rad differs as much (ITAE of joint 7 by 1.0 %, ITSE by 2.1 % over 2 s, the
same max|Δq| 4e-6 rad as MuJoCo's). The shadows measure that sensitivity on each
run, so the tolerance widens only where it exists; elsewhere the spread is ~1e-10
and the rule is `REL_TOL`. Measured on the shipped presets: MuJoCo's difference over
the shadows' spread is at most 0.95 (Panda AF-STSMC) and 1.63 (Panda ST-SMC) over
the 51 indices whose spread exceeds 0.01 %, hence `SPREAD_FACTOR` = 2; a plant that
does differ stays refused -- the friction held over each MuJoCo step (the cause of
the Panda's reported +9 % to +22 %) gives ratios up to 38 and max|Δq| 8.9e-5 rad
against the shadows' 1.3e-5.

The total variation of the torque is shown but not checked: a switching controller's
chattering depends on where, within a sample, the sliding variable changes sign,
which neither plant resolves better than the other.

Only the physically correct model is a rigid body: the thesis's printed and code
models (docs/thesis.md#plant-models) have no MuJoCo counterpart, and are refused.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # `smcarm validate --help` reads the tolerances below, nothing more
    import numpy as np

    from smcarm.backends.engine import PlantOptions
    from smcarm.scenario.schema import Scenario

#: Indices checked, each a solver-carried "dense" integral (`smcarm.simulation.kernel.QUAD`).
CHECKED = ("IAE", "ITAE", "ISE", "ITSE", "energy", "effort")
SHOWN = CHECKED + ("TV",)
REL_TOL = 0.01
Q_TOL = 1e-3
#: rad (m on a prismatic joint): how far each shadow run's initial positions are moved
SHADOW_DELTA = 1e-12
#: how many shadow runs: shadow i moves joint j by SHADOW_DELTA u_ij, u_i drawn uniform
#: in [-1, 1]^n by numpy.random.default_rng(i)
SHADOWS = 6
#: an index's tolerance is max(REL_TOL, SPREAD_FACTOR x the shadows' spread)
SPREAD_FACTOR = 2.0


@dataclass(frozen=True)
class Agreement:
    """Both plants under one controller: per joint, the largest |Δq| and |Δdq|, and
    each index's relative difference (MuJoCo − smcarm) / |smcarm|."""

    label: str
    controller: str
    max_dq: np.ndarray           # (n,) rad: largest |q_mujoco - q_smcarm|
    max_ddq: np.ndarray          # (n,) rad/s
    relative: dict[str, np.ndarray]   # index -> (n,)
    reason: str                  # "" when they agree
    spread: dict[str, np.ndarray] = dataclasses.field(default_factory=dict)  # index -> (n,)
    shadow_dq: np.ndarray | None = None   # (n,) rad: largest |q_shadow - q_smcarm|

    def tolerance(self, name: str) -> np.ndarray:
        """The relative tolerance of index ``name`` per joint (module docstring)."""
        import numpy as np

        spread = self.spread.get(name)
        if spread is None:
            return np.full(self.max_dq.size, REL_TOL)
        return np.maximum(REL_TOL, SPREAD_FACTOR * spread)

    @property
    def ok(self) -> bool:
        return not self.reason


def check_scenario(scenario: Scenario) -> None:
    """Refuse, with one line, what cannot be validated (before any run)."""
    from smcarm.simulation.settings import Sampled

    if scenario.plant.model != "physical":
        raise ValueError(f"validate compares against MuJoCo's rigid-body dynamics, which is the "
                         f"physically correct model; this scenario's arm.model is "
                         f"{scenario.plant.model!r} (the thesis's {scenario.plant.model[7:]} "
                         f"equations, docs/thesis.md#plant-models), which no rigid body has: "
                         f"nothing to validate (use arm.model = \"physical\")")
    if not isinstance(scenario.settings, Sampled):
        raise ValueError("validate runs the sampled-data loop on both plants: it needs "
                         "simulation.mode = \"sampled\"")
    if scenario.motors is not None:
        raise ValueError("validate compares rigid-body plants; [motors] adds the armatures' "
                         "electrical dynamics, which MuJoCo's plant does not have: remove "
                         "the [motors] table to validate the arm")

    from smcarm._checks import number
    from smcarm.scenario.schema import _divides
    if not _divides(scenario.engine.timestep, scenario.settings.period):
        raise ValueError(f"plant.timestep must divide the controller period (1/rate = "
                         f"{number(scenario.settings.period)} s), got {number(scenario.engine.timestep)}")
    try:
        import mujoco  # noqa: F401
    except ImportError:
        raise ValueError("validate needs MuJoCo: python -m pip install mujoco") from None


def validate(scenario: Scenario, labels=None,
             progress: Callable[[str], None] | None = None) -> list[Agreement]:
    """Run each controller (``labels``; default all) on smcarm's plant, on MuJoCo's and
    on smcarm's `SHADOWS` shadows (`shadow_scenarios`), and `compare` them."""
    from smcarm.experiment import run_one

    check_scenario(scenario)
    labels = list(scenario.controllers) if labels is None else list(labels)
    ours = dataclasses.replace(scenario, engine=dataclasses.replace(scenario.engine, engine="smcarm"))
    theirs = dataclasses.replace(scenario, engine=dataclasses.replace(scenario.engine, engine="mujoco"))
    out = []
    for i, label in enumerate(labels):
        a = run_one(ours, label).result
        b = run_one(theirs, label).result
        shadows = [run_one(s, label).result for s in shadow_scenarios(ours)]
        out.append(compare(label, a, b, shadows))
        if progress:
            progress(f"[{i + 1}/{len(labels)}] {label}: {'agree' if out[-1].ok else 'differ'}")
    return out


def shadow_scenarios(scenario: Scenario) -> list[Scenario]:
    """`SHADOWS` copies of ``scenario`` (smcarm's plant), each started from its initial
    positions moved by at most `SHADOW_DELTA` (shadow i by SHADOW_DELTA u, u drawn
    uniform in [-1, 1]^n by ``numpy.random.default_rng(i)``): the loop's own
    sensitivity to a difference as small as two plants' rounding."""
    import numpy as np

    n = scenario.n_joints
    state = scenario.initial.state(n)
    q = np.asarray(state[:n], dtype=float)
    out = []
    for i in range(SHADOWS):
        u = np.random.default_rng(i).uniform(-1.0, 1.0, n)
        moved = dataclasses.replace(scenario.initial, q=tuple(q + SHADOW_DELTA * u),
                                    dq=tuple(state[n:]))
        out.append(dataclasses.replace(scenario, initial=moved))
    return out


def _indices(r, n):
    import numpy as np

    return {name: np.array([r.metric(name, j + 1) for j in range(n)]) for name in SHOWN}


def compare(label: str, ours, theirs, shadows=()) -> Agreement:
    """The `Agreement` of two `smcarm.Result` of one controller at the same sample times;
    ``shadows``, smcarm's runs from `shadow_scenarios`, give each index's spread (none:
    every tolerance is `REL_TOL`)."""
    import numpy as np

    n = ours.n_joints
    nan = np.full(n, math.nan)
    for name, r in (("smcarm", ours), ("MuJoCo", theirs)):
        if r.status == "lost-tracking":  # two arms that fell alike do not validate a plant
            return Agreement(label, ours.controller, nan, nan, {},
                             f"the {name} run lost tracking, so agreement would say nothing "
                             f"of the plants: {r.message}")
        if not r.ok:
            return Agreement(label, ours.controller, nan, nan, {}, f"the {name} run {r.status}: {r.message}")
    if ours.t.shape != theirs.t.shape or not np.allclose(ours.t, theirs.t, rtol=0, atol=1e-12):
        return Agreement(label, ours.controller, nan, nan, {},
                         "the two runs have different sample times")
    max_dq = np.max(np.abs(theirs.q - ours.q), axis=0)
    max_ddq = np.max(np.abs(theirs.dq - ours.dq), axis=0)
    ia, ib = _indices(ours, n), _indices(theirs, n)
    scale = {name: np.where(a != 0.0, np.abs(a), 1.0) for name, a in ia.items()}
    rel = {name: (ib[name] - ia[name]) / scale[name] for name in SHOWN}
    spread, shadow_dq = {}, None
    runs = [ours]
    for r in shadows:
        if not r.ok or r.t.shape != ours.t.shape:
            return Agreement(label, ours.controller, nan, nan, {},
                             f"a shadow run (smcarm, initial positions moved by "
                             f"{SHADOW_DELTA:g}) {r.status}: {r.message}")
        runs.append(r)
    if shadows:
        values = [ia] + [_indices(r, n) for r in runs[1:]]
        for name in SHOWN:
            v = np.array([x[name] for x in values])
            spread[name] = (v.max(axis=0) - v.min(axis=0)) / scale[name]
        shadow_dq = np.max([np.max(np.abs(r.q - ours.q), axis=0) for r in runs[1:]], axis=0)
    agreement = Agreement(label, ours.controller, max_dq, max_ddq, rel, "", spread, shadow_dq)
    reasons = []
    worst = int(np.argmax(max_dq))
    if not max_dq[worst] <= Q_TOL:
        reasons.append(f"joint {worst + 1}'s trajectories differ by {max_dq[worst]:.3g} rad > {Q_TOL:g}")
    for name in CHECKED:
        tol = agreement.tolerance(name)
        excess = np.abs(rel[name]) / tol
        j = int(np.argmax(np.where(np.isnan(excess), np.inf, excess)))
        if not abs(rel[name][j]) <= tol[j]:
            why = (f"{100 * REL_TOL:g} %" if tol[j] == REL_TOL else
                   f"{100 * tol[j]:.3g} %, {SPREAD_FACTOR:g} x the shadow runs' spread")
            reasons.append(f"{name} of joint {j + 1} differs by {100 * rel[name][j]:+.3g} % "
                           f"(tolerance {why})")
    return dataclasses.replace(agreement, reason="; ".join(reasons))


def describe(scenario: Scenario, engine: PlantOptions | None = None) -> str:
    s, e = scenario.settings, engine or scenario.engine
    c = scenario.sensors
    parts = []
    if c.quantised:
        parts.append(f"encoder {c.encoder_counts} counts/rev")
    if c.velocity != "exact":
        parts.append(f"velocity by {c.velocity}")
    if c.delay:
        parts.append(f"delay {c.delay}")
    if c.jitter:
        parts.append(f"jitter {c.jitter:g} s")
    chain = f"; both with the measurement chain ({', '.join(parts)})" if parts else ""
    return (f"smcarm ({s.method}, {s.substeps} substep{'s' * (s.substeps > 1)} per sample) vs "
            f"MuJoCo ({e.integrator}, timestep {e.timestep:g} s), controller at {s.rate:g} Hz, "
            f"{scenario.t_final:g} s{chain}")


def table(agreements: list[Agreement]) -> list[str]:
    """The CLI's lines: one per controller and joint, then one on its shadow runs."""
    import numpy as np

    head = (f"{'controller':16s} {'joint':>5s} {'max|Δq| rad':>12s} {'max|Δdq| rad/s':>14s} "
            + " ".join(f"{name:>8s}" for name in SHOWN))
    lines = [head, "-" * len(head)]
    for a in agreements:
        if not a.relative:
            lines.append(f"{a.label:16s} {'-':>5s} {a.reason}")
            continue
        for j in range(a.max_dq.size):
            cells = " ".join(f"{100 * a.relative[name][j]:+7.3f}%" for name in SHOWN)
            lines.append(f"{a.label if j == 0 else '':16s} {j + 1:5d} {a.max_dq[j]:12.3g} "
                         f"{a.max_ddq[j]:14.3g} {cells}")
        if a.spread:
            name, j = max(((k, int(np.argmax(a.spread[k]))) for k in CHECKED),
                          key=lambda kj: a.spread[kj[0]][kj[1]])
            widened = [k for k in CHECKED if np.any(a.tolerance(k) > REL_TOL)]
            lines.append(f"{'':16s} shadows: smcarm from q0 moved <= {SHADOW_DELTA:g} rad: "
                         f"max|Δq| {a.shadow_dq.max():.3g} rad, widest spread "
                         f"{100 * a.spread[name][j]:.3g} % ({name}, joint {j + 1})"
                         + (f"; tolerance {SPREAD_FACTOR:g} x spread on {', '.join(widened)}"
                            if widened else ""))
    return lines
