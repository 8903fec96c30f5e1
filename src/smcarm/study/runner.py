"""The one adapter from a sample to simulations: values → raw scenario → runs → rows.

A *sample* is a mapping ``{dotted path: value}`` over scenario fields, e.g.
``{"arm.masses[1]": 1.53, "friction.coulomb": 5.8}``. For one chunk of samples and one
controller label this module

1. writes each sample's values into a copy of the raw scenario data (as parsed from
   TOML, after ``--set``) -- `apply`;
2. validates it with `smcarm.scenario.schema.from_dict` -- `build`;
3. runs the whole chunk as one compiled `simulate_batch` call and turns each `Result`
   into one row -- `run_chunk`.

Nothing here assumes a number of joints: per-joint lists take their length from the
scenario, and metric columns their joint numbers from the records (1..n).

Row columns: ``sample``, ``controller`` (the scenario's label), every varied path,
``status`` (ok / lost-tracking / diverged / step-budget / step-too-small, or invalid for
a sample the schema rejects; anything but ok is a failure), ``message``, then one column
per metric record: ``{metric}_{joint}`` for the dense records (integrated by the solver;
``saturation_{joint}`` with a torque limit), ``{metric}_{joint}@{grid}`` for the
records on the scenario's metrics grid (e.g. ``IAE_1@0.05``), and ``max_torque_{joint}``
(max |tau|, N·m). Metric columns of a run that did not complete are missing (NaN in
the gathered table); a lost-tracking run has them.
"""

from __future__ import annotations

import copy
import re
import threading
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from smcarm.experiment import metric_records, plan
from smcarm.scenario.schema import Scenario, ScenarioError, from_dict

_PATH = re.compile(r"^([A-Za-z0-9_\-]+(?:\.[A-Za-z0-9_\-]+)*)(?:\[(\d+)\])?$")

# one compiled batch at a time per process: the batch kernel is threaded itself, and a
# worker with several threads would otherwise oversubscribe the cores
_BATCH_LOCK = threading.Lock()


@dataclass(frozen=True)
class Target:
    """Where a value goes in the raw scenario data.

    ``keys``: the table path and field, e.g. ``("arm", "masses")``; ``index``: one
    element of a per-joint list, or None; ``length``: the list's length when the field
    is a list (a scalar value then goes to every element), else None; ``base``: the
    resolved list, so that setting one element keeps the others."""

    path: str
    keys: tuple[str, ...]
    index: int | None = None
    length: int | None = None
    base: tuple | None = None


def leaves(resolved: dict, prefix: str = "") -> dict[str, Any]:
    """Every field of a resolved scenario by dotted path (lists are leaves)."""
    out = {}
    for key, value in resolved.items():
        path = f"{prefix}.{key}" if prefix else key
        if isinstance(value, dict):
            out.update(leaves(value, path))
        else:
            out[path] = value
    return out


def target(path: str, resolved: dict) -> Target:
    """Parse ``path`` (``a.b.c`` or ``a.b.c[i]``) against the resolved scenario.

    Raises ValueError with a did-you-mean hint for a path the scenario does not have."""
    import difflib

    m = _PATH.match(path.strip())
    if not m:
        raise ValueError(f"{path!r} is not a dotted field path such as arm.masses[1] or "
                         f"friction.coulomb")
    dotted, index = m.group(1), m.group(2)
    fields = leaves(resolved)
    if dotted not in fields:
        close = difflib.get_close_matches(dotted, list(fields), n=1, cutoff=0.6)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise ValueError(f"unknown scenario field {dotted!r}{hint}")
    value = fields[dotted]
    keys = tuple(dotted.split("."))
    if isinstance(value, list):
        if index is not None and int(index) >= len(value):
            raise ValueError(f"index {index} is out of range: {dotted} has {len(value)} "
                             f"entries (0..{len(value) - 1})")
        return Target(path=f"{dotted}[{index}]" if index is not None else dotted, keys=keys,
                      index=None if index is None else int(index), length=len(value),
                      base=tuple(value))
    if index is not None:
        raise ValueError(f"{dotted} is a single value, not a list: write {dotted} without [i]")
    return Target(path=dotted, keys=keys)


def apply(raw: dict, values: dict[Target, Any], resolved: dict) -> dict:
    """A copy of ``raw`` with each target set to its value.

    A table that ``raw`` lacks, or holds as a name (``basis = "code"``), is first filled
    from the resolved scenario, so that setting one entry keeps the rest; so is a
    controller table whose gains the schema picks (``gains = "auto"``): a value set in it
    joins the numbers it picked, which the resolved table holds."""
    data = copy.deepcopy(raw)
    for tgt, value in values.items():
        node, res = data, resolved
        for key in tgt.keys[:-1]:
            res = res.get(key, {}) if isinstance(res, dict) else {}
            if not isinstance(node.get(key), dict) or (node[key].get("gains") == "auto"
                                                       and isinstance(res, dict) and res):
                node[key] = copy.deepcopy(res) if isinstance(res, dict) else {}
            node = node[key]
        leaf = tgt.keys[-1]
        if tgt.index is not None:
            current = node.get(leaf)
            items = list(current) if isinstance(current, list) else list(tgt.base)
            items[tgt.index] = value
            node[leaf] = items
        elif tgt.length is not None and not isinstance(value, list):
            node[leaf] = [value] * tgt.length
        else:
            node[leaf] = value
    return data


def build(raw: dict, values: dict[Target, Any], resolved: dict, source: str) -> Scenario:
    """The validated scenario of one sample (ScenarioError if the schema rejects it)."""
    return from_dict(apply(raw, values, resolved), source=source)


@dataclass(frozen=True)
class Chunk:
    """One task: samples ``[(sample number, {path: value})]`` for one controller label.

    ``raw``/``resolved``/``source``: the base scenario, as `apply` needs it;
    ``targets``: the varied paths, parsed once in the client; ``plugins``: the plugins
    that define the scenario's controllers (`smcarm.plugins.needed`), which the worker
    loads before it builds a scenario."""

    raw: dict
    resolved: dict
    source: str
    label: str
    targets: tuple[Target, ...]
    samples: tuple[tuple[int, tuple], ...]
    plugins: tuple[str, ...] = ()

    @property
    def first(self) -> int:
        return self.samples[0][0]


def run_chunk(chunk: Chunk) -> tuple[list[dict], dict]:
    """Run a chunk as one compiled batch; ``(rows, log)``, rows in sample order.

    ``log`` holds what must stay out of the table: host, process, seconds."""
    import os
    import socket

    start = time.perf_counter()
    if chunk.plugins:
        from smcarm.plugins import load_all
        load_all(chunk.plugins)
    rows, scenarios = {}, []
    for number, vals in chunk.samples:
        values = dict(zip(chunk.targets, vals))
        head = {"sample": number, "controller": chunk.label,
                **{t.path: v for t, v in values.items()}}
        try:
            sc = build(chunk.raw, values, chunk.resolved, chunk.source)
            job = plan(sc, chunk.label)
        except ScenarioError as exc:
            rows[number] = {**head, "status": "invalid", "message": str(exc)}
            continue
        scenarios.append((number, head, job))
    built = time.perf_counter()
    if scenarios:
        results = simulate_jobs([job for _, _, job in scenarios])
        for (number, head, job), result in zip(scenarios, results):
            rows[number] = {**head, **result_columns(result, job.scenario)}
    done = time.perf_counter()
    log = {"label": chunk.label, "first": chunk.first, "count": len(chunk.samples),
           "host": socket.gethostname(), "pid": os.getpid(),
           "build_s": built - start, "simulate_s": done - built}
    return [rows[n] for n, _ in chunk.samples], log


def simulate_scenarios(scenarios: list[Scenario], label: str):
    """Run controller ``label`` of each scenario exactly as ``smcarm run`` would."""
    return simulate_jobs([plan(sc, label) for sc in scenarios])


def simulate_jobs(jobs):
    """Simulate planned runs (`smcarm.experiment.plan`) through the one path every
    command takes (`smcarm.experiment.inputs`: the scenario's initial state, plant engine
    and output settings), batched where the runs allow."""
    from smcarm.experiment import inputs, simulate_inputs

    runs = [inputs(job) for job in jobs]
    with _BATCH_LOCK:
        return simulate_inputs(runs)


def result_columns(result, scenario: Scenario) -> dict:
    """status, message and the metric columns of one result (see the module docstring);
    the result is first judged against the scenario's ``metrics.tracking_bound``
    (`Result.check_tracking`), and a lost run keeps its metric columns."""
    m = scenario.metrics
    result = result.check_tracking(m.tracking_bound, transient=m.transient)
    out = {"status": result.status, "message": result.message}
    if not result.completed:
        return out
    for r in metric_records(scenario, result):
        suffix = "" if r["grid"] == "dense" else f"@{r['grid']}"
        joint = f"_{r['joint']}" if r["joint"] else ""  # joint 0: the tool, the whole arm
        out[f"{r['metric']}{joint}{suffix}"] = r["value"]
    tau = np.asarray(result.tau)
    for j in range(tau.shape[1]):
        out[f"max_torque_{j + 1}"] = float(np.max(np.abs(tau[:, j])))
    return out
