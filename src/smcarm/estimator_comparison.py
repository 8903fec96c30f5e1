"""What the measurement chain and the state estimator cost each controller: the same
scenario run three ways -- exact state (no measurement chain), the encoder with a
filtered finite difference, the encoder with the EKF -- compared on tracking (IAE),
chattering (total variation of the torque) and the RMS error of the velocity the
controller used. ``smcarm estimate`` prints it; `markdown` writes it for a report."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from smcarm import metrics as mx
from smcarm.scenario.schema import Scenario
from smcarm.simulation.sensors import Sensors
from smcarm.simulation.settings import Sampled

#: The three ways of measuring, in the table's order.
SOURCES = ("exact", "difference", "ekf")


@dataclass(frozen=True)
class Row:
    label: str
    source: str
    status: str
    iae: np.ndarray          # (n,) rad s, dense
    tv: np.ndarray           # (n,) N m, over all samples
    velocity_rms: np.ndarray  # (n,) rad/s; zeros for the exact state


def check(scenario: Scenario) -> None:
    if not isinstance(scenario.settings, Sampled):
        raise ValueError("estimate runs the sampled-data loop: it needs simulation.mode = \"sampled\"")
    if not scenario.sensors.quantised:
        raise ValueError("estimate compares estimators on encoder angles: set sensors.encoder_counts "
                         "(e.g. --set sensors.encoder_counts=4096)")


def compare(scenario: Scenario, labels=None, progress=None) -> list[Row]:
    """Each controller (``labels``, default all) with each of `SOURCES`; the scenario's
    encoder, delay, jitter and EKF settings for the last two."""
    from smcarm.experiment import run_one

    check(scenario)
    labels = list(scenario.controllers) if labels is None else list(labels)
    variants = {"exact": Sensors(),
                "difference": dataclasses.replace(scenario.sensors, velocity="difference"),
                "ekf": dataclasses.replace(scenario.sensors, velocity="ekf")}
    for s in variants.values():
        s.estimator(scenario.n_joints, scenario.noise.q_std)  # refuse before any run
    rows = []
    for label in labels:
        for source in SOURCES:
            sc = dataclasses.replace(scenario, sensors=variants[source])
            r = run_one(sc, label).result
            n = r.n_joints
            if r.ok:
                vel = (np.zeros(n) if r.dq_measured is None else
                       np.sqrt(np.mean((r.dq_measured - r.dq) ** 2, axis=0)))
                rows.append(Row(label, source, r.status, r.integral("IAE"),
                                np.array([mx.total_variation(r.tau[:, j]) for j in range(n)]), vel))
            else:
                nan = np.full(n, np.nan)
                rows.append(Row(label, source, r.status, nan, nan, nan))
            if progress:
                progress(f"{label} / {source}: {r.status}")
    return rows


def _cells(a: np.ndarray, fmt: str) -> str:
    return " / ".join(format(x, fmt) for x in a)


def table(rows: list[Row]) -> list[str]:
    """Plain-text lines: per controller and source, per joint values joined by '/'."""
    head = f"{'controller':16s} {'velocity':10s} {'IAE rad s':>24s} {'TV(tau) N m':>24s} {'RMS dq error rad/s':>24s}"
    out = [head, "-" * len(head)]
    for r in rows:
        out.append(f"{r.label:16s} {r.source:10s} {_cells(r.iae, '.4g'):>24s} {_cells(r.tv, '.4g'):>24s} "
                   f"{_cells(r.velocity_rms, '.3g'):>24s}" + ("" if r.status == "ok" else f"  {r.status}"))
    return out


def markdown(rows: list[Row], title: str = "") -> str:
    """A Markdown section: the table with, per controller, each source's IAE and TV
    relative to the exact state."""
    lines = [f"## {title or 'Measurement chain and estimator'}", "",
             "| controller | velocity | IAE (rad s) | TV of tau (N m) | RMS velocity error (rad/s) "
             "| IAE vs exact | TV vs exact |", "|---|---|---|---|---|---|---|"]
    exact = {r.label: r for r in rows if r.source == "exact"}
    for r in rows:
        e = exact.get(r.label)
        ratio = lambda a, b: " / ".join(f"{x / y:.3g}x" for x, y in zip(a, b))  # noqa: E731
        lines.append(f"| {r.label} | {r.source} | {_cells(r.iae, '.4g')} | {_cells(r.tv, '.4g')} | "
                     f"{_cells(r.velocity_rms, '.3g')} | {ratio(r.iae, e.iae) if e else ''} | "
                     f"{ratio(r.tv, e.tv) if e else ''} |")
    return "\n".join(lines) + "\n"
