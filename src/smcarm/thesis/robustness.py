"""Is AF-STSMC more robust than the others across the thesis's uncertainty?

``smcarm reproduce --robustness N`` sweeps each reproduced preset that has a ``[sweep]``
table (the uncertainty the thesis names, `smcarm.scenario.presets`) over N samples,
every controller on the same samples, and answers per preset from the numbers:

* *failure rate*: runs that did not complete;
* *p90 of Σ IAE* (IAE summed over the joints, dense): the tracking error one can count
  on across the uncertainty, nine samples in ten;
* *spread* (p90 − p10) / median of Σ IAE: how much the uncertainty moves it;
* *paired wins*: on the same samples, how often AF-STSMC's Σ IAE is the lower one.

AF-STSMC is called more robust than a controller when it fails no more often and its
p90 of Σ IAE is lower. Each preset's sweep keeps its own report; the section appended
to the reproduction report is `smcarm.thesis.report.append_robustness`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from smcarm.scenario.schema import load

PROPOSED = "afstsmc"


@dataclass
class Comparison:
    preset: str
    samples: int
    stats: dict          # label -> {failure_rate, median, p10, p90, spread}
    wins: dict           # label -> fraction of shared completed samples AF-STSMC is lower
    verdict: dict        # label -> True (AF-STSMC more robust) / False
    folder: Path
    names: dict          # label -> display name

    @property
    def answer(self) -> bool:
        return bool(self.verdict) and all(self.verdict.values())


def compare(preset: str, table, folder: Path, names: dict) -> Comparison:
    from smcarm.study.statistics import joint_sum

    total = joint_sum(table, "IAE")
    stats, wins, verdict = {}, {}, {}
    present = set(table["controller"])
    labels = [label for label in names if label in present]  # the scenario's order
    for label in labels:
        sel = table["controller"] == label
        ok = sel & (table["status"] == "ok")
        v = total[ok].to_numpy(dtype=float)
        med = float(np.median(v)) if v.size else np.nan
        stats[label] = {"failure_rate": float((table.loc[sel, "status"] != "ok").mean()),
                        "median": med,
                        "p10": float(np.percentile(v, 10)) if v.size else np.nan,
                        "p90": float(np.percentile(v, 90)) if v.size else np.nan}
        stats[label]["spread"] = (stats[label]["p90"] - stats[label]["p10"]) / med \
            if v.size else np.nan
    wide = table.assign(total=total).pivot(index="sample", columns="controller", values="total")
    mine = stats[PROPOSED]
    for label in labels:
        if label == PROPOSED:
            continue
        both = wide[[PROPOSED, label]].dropna()
        wins[label] = float((both[PROPOSED] < both[label]).mean()) if len(both) else np.nan
        other = stats[label]
        verdict[label] = bool(mine["failure_rate"] <= other["failure_rate"] and
                              (np.isnan(other["p90"]) or mine["p90"] < other["p90"]))
    return Comparison(preset=preset, samples=int(table["sample"].nunique()), stats=stats,
                      wins=wins, verdict=verdict, folder=folder, names=names)


def robustness(presets, samples: int, overrides=(), out=None, workers=None, scheduler=None,
               progress=None) -> list[Comparison]:
    """Sweep each preset with a [sweep] table and AF-STSMC over ``samples`` samples."""
    from smcarm.report.study_report import _label
    from smcarm.studies import sweep
    from smcarm.study.sweep_folder import StoreError
    from smcarm.thesis.reproduce import thesis_laws

    out = Path(out)
    found = []
    for preset in presets:
        sc = thesis_laws(load(preset, list(overrides)))  # the thesis's laws only
        if isinstance(sc.raw.get("sweep"), dict) and PROPOSED in sc.controllers:
            found.append((sc.name, sc))  # the name: a preset may be a path to a file
    results = []
    for name, sc in found:
        folder = out / name
        kw = dict(samples=samples, out=folder, resume=True, workers=workers,
                  scheduler=scheduler, progress=progress)
        try:
            table = sweep(sc, **kw)
        except StoreError:  # an earlier reproduction's sweep of another N: regenerated
            from smcarm.output_folder import listed_files, remove_listed
            remove_listed(listed_files(folder), folder)  # smcarm's files only
            table = sweep(sc, **kw)
        results.append(compare(name, table, folder, {label: _label(sc, label)
                                                     for label in sc.controllers}))
    return results


def headline(results: list[Comparison]) -> str:
    """One line per preset for the terminal."""
    parts = []
    for r in results:
        if not r.verdict:
            continue
        beaten = [r.names[k] for k, v in r.verdict.items() if v]
        parts.append(f"{r.preset}: AF-STSMC {'is' if r.answer else 'is not'} more robust than "
                     f"all others (more robust than {len(beaten)} of {len(r.verdict)}"
                     + (f": {', '.join(beaten)}" if beaten else "") + ")")
    return "; ".join(parts) or "no reproduced preset has a [sweep] table and an afstsmc controller"

