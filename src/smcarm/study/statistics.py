"""What a sweep's table says: statistics per controller and metric, failures, worst samples.

Every metric is a cost (smaller is better), so the *worst* value is the largest one.
The statistics are over the runs with status ok; ``failure_rate`` is the fraction of
the others (lost tracking, diverged, step budget, invalid): a run that completed but
lost tracking is a failure, and its indices are left out of the statistics. The worst samples are written back as
runnable scenarios: the resolved scenario with the sample's values and only that
controller, which ``smcarm run`` reproduces exactly.
"""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import numpy as np

from smcarm._io import atomic_text
from smcarm.scenario.schema import Scenario, derived_name, to_toml
from smcarm.study import runner
from smcarm.study.spec import SweepSpec
from smcarm.study.sweep_folder import metric_columns

#: The metric the worst samples are ranked by (summed over the joints, dense).
SCORE = "IAE"
#: Metric families plotted (box plots, scatter against each parameter).
PLOTTED = ("IAE", "ISE", "TV", "energy", "max_error")
WORST = 3  # worst completed samples per controller, and as many failures


def joints(table, metric: str, grid: str = "") -> list[str]:
    """The columns of one metric, joint by joint: ``IAE_1``, ``IAE_2``, ... (or
    ``IAE_1@0.05``, ... for ``grid="@0.05"``)."""
    pattern = re.compile(rf"^{re.escape(metric)}_(\d+){re.escape(grid)}$")
    found = [(int(m.group(1)), c) for c in table.columns if (m := pattern.match(c))]
    return [c for _, c in sorted(found)]


def joint_sum(table, metric: str, grid: str = ""):
    """A metric summed over the joints (NaN where a run did not complete)."""
    cols = joints(table, metric, grid)
    if not cols:
        raise ValueError(f"metric {metric!r}{grid} is not in the table")
    return table[cols].sum(axis=1, min_count=len(cols))


def summary(table, sp: SweepSpec):
    """Rows ``controller, metric, runs, failures, failure_rate, median, p10, p90, worst,
    worst_sample`` for every controller and metric column."""
    import pandas as pd

    rows = []
    for label in sp.controllers:
        sub = table[table["controller"] == label]
        ok = sub["status"] == "ok"
        n, failures = len(sub), int((~ok).sum())
        for col in metric_columns(table):
            values = sub.loc[ok, col].to_numpy(dtype=float)
            values = values[np.isfinite(values)]
            row = {"controller": label, "metric": col, "runs": n, "failures": failures,
                   "failure_rate": failures / n if n else float("nan")}
            if values.size:
                worst = int(np.argmax(values))
                row.update(median=float(np.median(values)), p10=float(np.percentile(values, 10)),
                           p90=float(np.percentile(values, 90)), worst=float(values[worst]),
                           worst_sample=int(sub.loc[ok, "sample"].to_numpy()[
                               np.isfinite(sub.loc[ok, col].to_numpy(dtype=float))][worst]))
            else:
                row.update(median=np.nan, p10=np.nan, p90=np.nan, worst=np.nan, worst_sample=-1)
            rows.append(row)
    return pd.DataFrame(rows)


def worst_samples(table, sp: SweepSpec, k: int = WORST):
    """Per controller: the ``k`` completed samples with the largest `SCORE` (summed over
    joints), then up to ``k`` samples that did not complete; a frame with ``why``."""
    import pandas as pd

    score = joint_sum(table, SCORE) if joints(table, SCORE) else None
    parts = []
    for label in sp.controllers:
        sub = table[table["controller"] == label]
        ok = sub["status"] == "ok"
        if score is not None:
            top = score[sub.index][ok].sort_values(ascending=False, kind="stable").head(k)
            parts.append(sub.loc[top.index].assign(why=f"worst {SCORE}", score=top))
        parts.append(sub[~ok].head(k).assign(why="failed", score=np.nan))
    return pd.concat(parts) if parts else table.head(0)


def sample_scenario(sc: Scenario, sp: SweepSpec, row) -> Scenario:
    """The scenario of one table row: its sample's values, only its controller."""
    resolved = sc.resolved(per_joint_lists=True)
    raw = runner.apply(sc.raw, sp.fixed, resolved)
    values = {p.target: _python(row[p.path]) for p in sp.parameters}
    one = runner.build(raw, values, resolved, sc.source)
    label = row["controller"]
    return dataclasses.replace(one, name=derived_name(sc.name, f"-s{int(row['sample'])}-{label}"),
                               controllers={label: one.controllers[label]})


def write_worst(sc: Scenario, sp: SweepSpec, worst, root) -> list[Path]:
    """``root/worst/<label>-<why>-s<sample>.toml`` for each row of `worst_samples`."""
    out = []
    for _, row in worst.iterrows():
        scenario = sample_scenario(sc, sp, row)
        why = "failed" if row["why"] == "failed" else SCORE
        path = Path(root) / "worst" / f"{_safe(row['controller'])}-{why}-s{int(row['sample']):06d}.toml"
        values = ", ".join(f"{p.path} = {row[p.path]!r}" for p in sp.parameters)
        head = (f"# sample {int(row['sample'])} of the sweep of {sc.name!r} ({row['why']}; status "
                f"{row['status']}): {values}\n# reproduce it with: smcarm run {path.name}\n")
        atomic_text(path, head + to_toml(scenario))
        out.append(path)
    return out


def write_findings(sc: Scenario, sp: SweepSpec, table, root) -> tuple:
    """summary.csv and worst/*.toml in ``root``; returns what a report draws from them:
    the statistics (`summary`), the worst samples (`worst_samples`) and their files."""
    root = Path(root)
    stats = summary(table, sp)
    atomic_text(root / "summary.csv", stats.to_csv(index=False, float_format="%.10g"))
    worst = worst_samples(table, sp)
    from smcarm.output_folder import listed_files, remove_listed
    # an earlier session's worst samples (smcarm's: the folder's manifest lists them)
    remove_listed([p for p in listed_files(root) if p.parent == root / "worst"], root)
    return stats, worst, write_worst(sc, sp, worst, root)


def _python(value):
    return value.item() if isinstance(value, np.generic) else value


def _safe(label: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.\-]+", "_", str(label))
