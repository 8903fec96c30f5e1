"""Cross-validation of the simulator against MuJoCo: each controller of a scenario on
both plants, the same controller step (`smcarm.DiscreteController`), the same
sampled-data loop; only the integration of the arm differs.

`validate` returns one `Agreement` per controller; the CLI's ``smcarm validate``
prints it. Two plants agree when, on every joint,

* the trajectories differ by at most `Q_TOL` rad (largest |Δq| over the run), and
* every index of the tracking error and of the torque (`CHECKED`) differs by at
  most `REL_TOL` relative to the simulator's value.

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

    from smcarm.backends.plant import PlantOptions
    from smcarm.scenario.schema import Scenario

#: Indices checked, each a solver-carried "dense" integral (`smcarm.simulation.kernel.QUAD`).
CHECKED = ("IAE", "ITAE", "ISE", "ITSE", "energy", "effort")
SHOWN = CHECKED + ("TV",)
REL_TOL = 0.01
Q_TOL = 1e-3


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

    from smcarm._validate import number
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
    """Run each controller (``labels``; default all) on smcarm's plant and on MuJoCo's."""
    from smcarm.experiment import run_one

    check_scenario(scenario)
    labels = list(scenario.controllers) if labels is None else list(labels)
    ours = dataclasses.replace(scenario, engine=dataclasses.replace(scenario.engine, engine="smcarm"))
    theirs = dataclasses.replace(scenario, engine=dataclasses.replace(scenario.engine, engine="mujoco"))
    out = []
    for i, label in enumerate(labels):
        a = run_one(ours, label).result
        b = run_one(theirs, label).result
        out.append(compare(label, a, b))
        if progress:
            progress(f"[{i + 1}/{len(labels)}] {label}: {'agree' if out[-1].ok else 'differ'}")
    return out


def compare(label: str, ours, theirs) -> Agreement:
    """The `Agreement` of two `smcarm.Result` of one controller at the same sample times."""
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
    rel = {}
    for name in SHOWN:
        a = np.array([ours.metric(name, j + 1) for j in range(n)])
        b = np.array([theirs.metric(name, j + 1) for j in range(n)])
        rel[name] = (b - a) / np.where(a != 0.0, np.abs(a), 1.0)
    reasons = []
    worst = int(np.argmax(max_dq))
    if not max_dq[worst] <= Q_TOL:
        reasons.append(f"joint {worst + 1}'s trajectories differ by {max_dq[worst]:.3g} rad > {Q_TOL:g}")
    for name in CHECKED:
        j = int(np.argmax(np.abs(rel[name])))
        if not abs(rel[name][j]) <= REL_TOL:
            reasons.append(f"{name} of joint {j + 1} differs by {100 * rel[name][j]:+.3g} % "
                           f"(tolerance {100 * REL_TOL:g} %)")
    return Agreement(label, ours.controller, max_dq, max_ddq, rel, "; ".join(reasons))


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
    """The CLI's lines: one per controller and joint."""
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
    return lines
