"""Where the thesis's printed index values come from: a search over the readings a
careful reader would try, decided for whole rows and columns of Tables 5.5–5.6.

A printed value is compared with one of our numbers under a *hypothesis*: which of
our runs (preset, solver setting, gain reading), which index and link, which grid,
which unit. "As printed" is the same index and link on the thesis's 0.05 s grid,
the preset's own setting and gains, in radians. Each other choice is a departure:

    exchanged index   the printed index is our value of another index
    exchanged link    the printed link is our other link
    grid              our dense (solver-integrated) value instead of the 0.05 s grid
    setting           the thesis's ode45 setting instead of the preset's own
    gain reading      the super-twisting controller with another of its named gain sets
    unit              degrees: IAE, ITAE × 180/π; ISE, ITSE × (180/π)²

The preset (thesis-code, thesis-corrected, physical) is free and not a departure.

A single value matching under some hypothesis is no evidence: with this many
readings about half of any table of numbers of these sizes matches one of them by
chance (the report counts how many, on the real and on shuffled tables). So a
hypothesis is *accepted* only for a whole group: a controller's four indices on one
link (a column of the printed table) or one index across the four controllers on
one link (a row; each controller with its preset's own gains), every printed value
of the group within `TOL` of ours under that one hypothesis. Of the hypotheses
accepted for a group the one kept explains the most values (the group's and those
carried over, below), then has the fewest departures, then is the closest (RMS
log-ratio). It is tried, unchanged, on the same controller's (or index's) other
link: where it matches at least `MIN_CARRIED` of the four values there, those are
"carried over".
The chance baseline reruns the whole search on shuffled and on jittered tables.

Pure computation over metric records and the printed tables: no plotting, no runs.
The records come from `smcarm.thesis.reproduce` (`candidate_records`, which also plans
the runs the search needs beyond the reproduction's own, `extra_jobs`); the report's
section on the search is `smcarm.thesis.explain_report`.
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import math
from dataclasses import dataclass, field

import numpy as np

from smcarm.control.registry import THESIS_CONTROLLERS, label
from smcarm.thesis.tables import CONTROLLERS, INDICES, TABLES

TOL = 0.10
DEG = 180.0 / math.pi
UNIT = {"IAE": DEG, "ITAE": DEG, "ISE": DEG ** 2, "ITSE": DEG ** 2}
PRINTED_GRID = "0.05"
GRIDS = (PRINTED_GRID, "dense")
KINDS = ("as printed", "exchanged index", "exchanged link", "grid", "setting", "gain reading",
         "unit", "none")
#: the order in which a value's departures name its kind
KIND_ORDER = ("exchanged index", "exchanged link", "unit", "gain reading", "setting", "grid")
#: the thesis's laws by their display names, as their classes give them
LABELS = {name: label(name) for name in THESIS_CONTROLLERS}
#: a reading accepted for a group is carried over to the same controller's (index's)
#: other link only where it matches at least this many of that link's four values
MIN_CARRIED = 3
N_NULL = 500
SEED = 20220
JITTER = 10 ** 0.5  # jittered null: each printed value times a log-uniform factor in [1/J, J]

M = INDICES
C = CONTROLLERS
PERMS = np.array(list(itertools.permutations(range(4))))
IDENTITY = 0  # PERMS[0] is the identity


# -- the candidate values ------------------------------------------------------------------

@dataclass(frozen=True)
class Source:
    """One run's indices. ``setting`` / ``gains`` are None for the preset's own."""

    scenario: str
    controller: str
    setting: str | None
    gains: str | None
    setting_name: str      # the run's setting, named
    gains_name: str | None  # the run's gain set, named (None if the controller has none)
    values: dict = field(compare=False, hash=False)  # (metric, joint, grid) -> value

    def value(self, metric, joint, grid) -> float:
        return self.values.get((metric, joint, grid), math.nan)


def sources_from_records(records) -> list[Source]:
    """Group candidate records into sources. A record: scenario, controller, setting
    (name), gains (name or None), main_setting, main_gains (bool), joint, metric,
    grid, value — as `candidate_records` writes them."""
    by = {}
    for r in records:
        if r["metric"] not in M or r["controller"] not in C:
            continue
        key = (r["scenario"], r["controller"], None if r["main_setting"] else r["setting"],
               None if r["main_gains"] else r["gains"])
        src = by.get(key)
        if src is None:
            src = by[key] = Source(*key, setting_name=r["setting"], gains_name=r["gains"], values={})
        src.values[(r["metric"], r["joint"], r["grid"])] = float(r["value"])
    return list(by.values())


# -- hypotheses ----------------------------------------------------------------------------

@dataclass(frozen=True)
class Hypothesis:
    """A reading of printed values: ``metric_map`` maps printed index -> our index
    (only the printed indices it covers), ``swap`` the links."""

    scenario: str
    setting: str | None
    gains: str | None
    metric_map: tuple  # ((printed, used), ...)
    swap: bool
    grid: str
    unit: str  # "rad" | "deg"

    def used(self, metric: str) -> str:
        return dict(self.metric_map).get(metric, metric)

    def joint_used(self, joint: int) -> int:
        return 3 - joint if self.swap else joint

    def departures(self, metrics=None) -> list[str]:
        metrics = [p for p, _ in self.metric_map] if metrics is None else metrics
        out = []
        if any(self.used(m) != m for m in metrics):
            out.append("exchanged index")
        if self.swap:
            out.append("exchanged link")
        if self.unit == "deg":
            out.append("unit")
        if self.gains is not None:
            out.append("gain reading")
        if self.setting is not None:
            out.append("setting")
        if self.grid != PRINTED_GRID:
            out.append("grid")
        return out

    def describe(self, metrics=None) -> str:
        metrics = [p for p, _ in self.metric_map] if metrics is None else metrics
        parts = [self.scenario]
        moved = [(m, self.used(m)) for m in metrics if self.used(m) != m]
        if moved:
            parts.append(exchange_text(moved))
        if self.swap:
            parts.append("links exchanged")
        if self.unit == "deg":
            parts.append("in degrees")
        if self.gains is not None:
            parts.append(f"gains {self.gains}")
        if self.setting is not None:
            parts.append(f"setting {self.setting}")
        if self.grid != PRINTED_GRID:
            parts.append("dense grid")
        if len(parts) == 1:
            parts.append("as printed")
        return ", ".join(parts)


def exchange_text(moved) -> str:
    pairs = dict(moved)
    done, out = set(), []
    for a, b in moved:
        if a in done:
            continue
        if pairs.get(b) == a:
            out.append(f"{a} and {b} exchanged")
            done |= {a, b}
        else:
            out.append(f"printed {a} is our {b}")
            done.add(a)
    return "; ".join(out)


def ratio_text(x) -> str:
    """A ratio: 4 digits, so that 1.098 does not read as 1.1 beside a 10 % bound."""
    return "–" if x is None or not np.isfinite(x) else f"{x:.4g}"


def _unit(metric, unit) -> float:
    return UNIT[metric] if unit == "deg" else 1.0


@dataclass(frozen=True)
class Group:
    kind: str        # "column" (a controller) or "row" (an index)
    joint: int
    name: str        # the controller or the index
    cells: tuple     # ((controller, joint, metric), ...)

    @property
    def title(self) -> str:
        who = LABELS.get(self.name, self.name)
        return f"{who} link {self.joint}"

    def sibling(self) -> "Group":
        return make_group(self.kind, 3 - self.joint, self.name)


def make_group(kind, joint, name) -> Group:
    if kind == "column":
        cells = tuple((name, joint, m) for m in M)
    else:
        cells = tuple((c, joint, name) for c in C)
    return Group(kind, joint, name, cells)


GROUPS = tuple(make_group(k, j, n) for k, names in (("column", C), ("row", M))
               for j in (1, 2) for n in names)


class Space:
    """Every hypothesis for every group, with our values under it, precomputed so
    that a printed table is searched with a few array operations."""

    def __init__(self, sources):
        self.sources = list(sources)
        self.index = {(s.scenario, s.controller, s.setting, s.gains): s for s in self.sources}
        self.columns = {}  # (controller, joint) -> (hyps, V (H, 4 used), dep (H,))
        for c in C:
            for j in (1, 2):
                hyps, rows, deps = [], [], []
                for s in self.sources:
                    if s.controller != c:
                        continue
                    for swap, grid, unit in itertools.product((False, True), GRIDS, ("rad", "deg")):
                        vals = [s.value(m, 3 - j if swap else j, grid) * _unit(m, unit) for m in M]
                        if not all(np.isfinite(vals)):
                            continue
                        h = Hypothesis(s.scenario, s.setting, s.gains, tuple((m, m) for m in M),
                                       swap, grid, unit)
                        hyps.append(h)
                        rows.append(vals)
                        deps.append(len(h.departures()))
                self.columns[(c, j)] = (hyps, np.array(rows).reshape(-1, 4), np.array(deps, int))
        self.rows = {}  # joint -> (hyps without metric_map, W (H, 4 used, 4 controllers), dep)
        keys = sorted({(s.scenario, s.setting) for s in self.sources if s.gains is None},
                      key=lambda k: (k[0], k[1] or ""))
        for j in (1, 2):
            hyps, rows, deps = [], [], []
            for (scen, setting), swap, grid, unit in itertools.product(
                    keys, (False, True), GRIDS, ("rad", "deg")):
                srcs = [self.index.get((scen, c, setting, None)) for c in C]
                if any(s is None for s in srcs):
                    continue
                w = [[s.value(mu, 3 - j if swap else j, grid) * _unit(mu, unit) for s in srcs]
                     for mu in M]
                if not np.all(np.isfinite(w)):
                    continue
                h = Hypothesis(scen, setting, None, (), swap, grid, unit)
                hyps.append(h)
                rows.append(w)
                deps.append(len(h.departures()))
            self.rows[j] = (hyps, np.array(rows).reshape(-1, 4, 4), np.array(deps, int))

    def value(self, h: Hypothesis, cell) -> float:
        c, j, m = cell
        s = self.index.get((h.scenario, c, h.setting, h.gains))
        if s is None:
            return math.nan
        mu = h.used(m)
        return s.value(mu, h.joint_used(j), h.grid) * _unit(mu, h.unit)

    # -- search ------------------------------------------------------------------------

    def search(self, group: Group, printed: np.ndarray, closest: bool = True):
        """(accepted, closest) for one group's printed values (4,): accepted = every
        hypothesis under which all of them are within TOL, as (hypothesis, RMS
        log-ratio), fewest departures first, then closest; closest = the smallest
        RMS log-ratio, accepted or not (None unless asked for). None when no run
        covers the group."""
        if group.kind == "column":
            hyps, V, dep = self.columns[(group.name, group.joint)]
            if not len(hyps):
                return None
            R = V[:, :, None] / printed[None, None, :]           # (H, used, printed)
            cols = np.arange(4)
            ok = (np.abs(R - 1) <= TOL)[:, PERMS, cols].all(-1)  # (H, 24)

            def rms(i, k):
                return np.sqrt((np.log(R[i[:, None], PERMS[k], cols]) ** 2).mean(-1))

            def n_dep(i, k):
                return dep[i] + (k != IDENTITY)

            def make(i, k):
                perm = PERMS[k]
                return dataclasses.replace(hyps[i], metric_map=tuple((M[a], M[perm[a]])
                                                                     for a in range(4)))
        else:
            hyps, W, dep = self.rows[group.joint]
            if not len(hyps):
                return None
            R = W / printed[None, None, :]                        # (H, used, controllers)
            ok = (np.abs(R - 1) <= TOL).all(-1)                   # (H, 4 used)
            own = M.index(group.name)

            def rms(i, k):
                return np.sqrt((np.log(R[i, k]) ** 2).mean(-1))

            def n_dep(i, k):
                return dep[i] + (k != own)

            def make(i, k):
                return dataclasses.replace(hyps[i], metric_map=((group.name, M[k]),))
        i, k = np.nonzero(ok)
        accepted = []
        if len(i):
            r, nd = rms(i, k), n_dep(i, k)
            order = np.lexsort((r, nd))
            accepted = [(make(i[o], k[o]), float(r[o])) for o in order]
        near = None
        if closest:
            ii, kk = np.indices(ok.shape).reshape(2, -1)
            r = rms(ii, kk)
            o = int(np.argmin(r))
            near = (make(ii[o], kk[o]), float(r[o]))
        return accepted, near

    def single_cell(self, cell, printed) -> list[tuple[Hypothesis, float]]:
        """Every one-value reading of a printed value within TOL (the coincidences)."""
        c, j, m = cell
        out = []
        hyps, V, _ = self.columns[(c, j)]
        for i, h in enumerate(hyps):
            for a, mu in enumerate(M):
                r = V[i, a] / printed
                if abs(r - 1) <= TOL:
                    out.append((dataclasses.replace(h, metric_map=((m, mu),)), r))
        return out

    def n_single(self, tables) -> int:
        """How many printed values match at least one one-value reading."""
        n = 0
        for c in C:
            for j in (1, 2):
                _, V, _ = self.columns[(c, j)]
                if not len(V):
                    continue
                p = np.array([tables[j][c][m] for m in M])
                n += int((np.abs(V[:, :, None] / p[None, None, :] - 1) <= TOL).any((0, 1)).sum())
        return n


# -- the explanation -----------------------------------------------------------------------

def _printed(tables, group: Group) -> np.ndarray:
    return np.array([tables[j][c][m] for c, j, m in group.cells], float)


def decide(space: Space, tables) -> dict:
    """Which hypothesis explains each printed value.

    Returns {"cells": cell -> (hypothesis, how, group), "chosen": group ->
    (hypothesis, [(hypothesis, n explained, departures, rms), ...])}: ``how`` is
    "group" (accepted for the group) or "carried" (accepted for the sibling group on
    the other link, within TOL here and for at least MIN_CARRIED values of this
    link's group). Of a group's accepted hypotheses the one
    that also explains the most values of the sibling group is chosen, then the one
    with the fewest departures, then the smallest RMS log-ratio over all the values
    it explains."""
    cells, chosen = {}, {}
    for g in GROUPS:
        res = space.search(g, _printed(tables, g), closest=False)
        if not res or not res[0]:
            continue
        options = []
        for h, _ in res[0]:
            logs = [math.log(space.value(h, cell) / tables[cell[1]][cell[0]][cell[2]])
                    for cell in g.cells]
            carried = []
            for cell in g.sibling().cells:
                ours = space.value(h, cell)
                p = tables[cell[1]][cell[0]][cell[2]]
                if np.isfinite(ours) and abs(ours / p - 1) <= TOL:
                    carried.append(cell)
            matched = len(carried)
            if matched < MIN_CARRIED:
                carried = []
            for cell in carried:
                logs.append(math.log(space.value(h, cell) / tables[cell[1]][cell[0]][cell[2]]))
            rms = math.sqrt(sum(x * x for x in logs) / len(logs))
            options.append((h, len(g.cells) + len(carried), len(h.departures()), rms, carried,
                            matched))
        options.sort(key=lambda o: (-o[1], o[2], o[3]))
        chosen[g] = (options[0][0], options)
    # a group's own hypothesis first; a value two groups claim goes to the simpler one
    for g, (h, options) in chosen.items():
        for cell in g.cells:
            key = (0, len(h.departures()), options[0][3])
            if cell not in cells or key < cells[cell][3]:
                cells[cell] = (h, "group", g, key)
    for g, (h, options) in chosen.items():
        for cell in options[0][4]:
            key = (1, len(h.departures()), options[0][3])
            if cell not in cells or key < cells[cell][3]:
                cells[cell] = (h, "carried", g, key)
    return {"cells": cells, "chosen": chosen}


def baseline(space: Space, tables, n: int = N_NULL, seed: int = SEED) -> dict:
    """The same search on tables with no structure left: the 32 printed values
    shuffled over the cells, and each printed value jittered by a log-uniform factor
    in [1/JITTER, JITTER]. Counts the cells explained by a row/column reading, the
    groups accepted, the values some one-value reading matches, and how many values
    each reading chosen on the real tables matches in its controller (or index) on
    both links."""
    rng = np.random.default_rng(seed)
    cells = [(c, j, m) for j in (1, 2) for c in C for m in M]
    values = np.array([tables[j][c][m] for c, j, m in cells])
    real = decide(space, tables)["chosen"]
    fixed = []  # (group, hypothesis, its cells on both links)
    for g, (h, _) in real.items():
        fixed.append((g, h, g.cells + g.sibling().cells))
    out = {}
    for kind in ("shuffled", "jittered"):
        counts, groups, singles = [], [], []
        hits = [[] for _ in fixed]
        for _ in range(n):
            if kind == "shuffled":
                v = rng.permutation(values)
            else:
                v = values * JITTER ** rng.uniform(-1, 1, values.size)
            t = {1: {c: {} for c in C}, 2: {c: {} for c in C}}
            for (c, j, m), x in zip(cells, v):
                t[j][c][m] = float(x)
            d = decide(space, t)
            counts.append(len(d["cells"]))
            groups.append(len(d["chosen"]))
            singles.append(space.n_single(t))
            for k, (_g, h, hc) in enumerate(fixed):
                hits[k].append(sum(abs(space.value(h, cell) / t[cell[1]][cell[0]][cell[2]] - 1) <= TOL
                                   for cell in hc))
        counts = np.array(counts)
        out[kind] = {"n": n, "mean_cells": float(counts.mean()),
                     "p95_cells": float(np.percentile(counts, 95)), "max_cells": int(counts.max()),
                     "share_with_a_group": float(np.mean(np.array(groups) > 0)),
                     "mean_single_cell": float(np.mean(singles)),
                     "readings": [{"group": g.title, "hypothesis": h.describe(), "cells": len(hc),
                                   "real": sum(abs(space.value(h, cell) / tables[cell[1]][cell[0]][cell[2]] - 1)
                                               <= TOL for cell in hc),
                                   "mean": float(np.mean(hk)), "max": int(np.max(hk))}
                                  for (g, h, hc), hk in zip(fixed, hits)]}
    return out


@dataclass
class Explanation:
    """`records`: one per printed value (the explanations.json list); `groups`: the
    verdict on every row and column; `baseline`: the same search on tables without
    structure; `single_cell`: printed values that some one-value reading matches;
    `consistency`: the printed tables' internal checks with exchanged indices put
    back; `n_hypotheses`: group readings searched."""

    records: list
    groups: list
    baseline: dict
    single_cell: int
    consistency: list
    n_hypotheses: int

    def counts(self) -> dict:
        out = {k: 0 for k in ("group", "carried", "as printed", "none")}
        for r in self.records:
            out[r["hypothesis"]["support"]] += 1
        return out


def explain(records, tables=None, *, n_null: int = N_NULL, seed: int = SEED) -> Explanation:
    """Explain every printed value from candidate records (`candidate_records`)."""
    tables = TABLES if tables is None else tables
    space = Space(sources_from_records(records))
    d = decide(space, tables)
    recs = [_record(space, tables, d, (c, j, m)) for j in (1, 2) for c in C for m in M]
    groups = [_group(space, tables, d, g) for g in GROUPS]
    n_hyp = (sum(len(v[0]) * len(PERMS) for v in space.columns.values())
             + sum(len(v[0]) * 4 for v in space.rows.values()))
    return Explanation(recs, [g for g in groups if g], baseline(space, tables, n_null, seed)
                       if n_null else {}, space.n_single(tables), _consistency(d, tables), n_hyp)


def _as_printed(space, tables, cells):
    """Our same-index, same-link numbers on the 0.05 s grid (the preset's own setting
    and gains, radians) for ``cells``, from the preset that comes closest (RMS
    log-ratio): (scenario, [ours]) or None."""
    best = None
    for scen in sorted({s.scenario for s in space.sources}):
        h = Hypothesis(scen, None, None, (), False, PRINTED_GRID, "rad")
        ours = [space.value(h, cell) for cell in cells]
        if not all(np.isfinite(ours)) or min(ours) <= 0:
            continue
        rms = math.sqrt(np.mean([math.log(o / tables[j][c][m]) ** 2
                                 for o, (c, j, m) in zip(ours, cells)]))
        if best is None or rms < best[2]:
            best = (scen, ours, rms)
    return best


def _record(space, tables, d, cell) -> dict:
    c, j, m = cell
    p = tables[j][c][m]
    base = {"controller": c, "joint": j, "metric": m, "printed": p,
            "same_printed_as": [f"{LABELS[c2]} {m2} link {j2}" for j2 in (1, 2) for c2 in C for m2 in M
                                if (c2, j2, m2) != cell and tables[j2][c2][m2] == p]}
    ap = _as_printed(space, tables, [cell])
    base_ap = (None if ap is None else
               {"scenario": ap[0], "ours": ap[1][0], "ratio": ap[1][0] / p})
    if cell in d["cells"]:
        h, how, g, _ = d["cells"][cell]
        ours = space.value(h, cell)
        deps = h.departures([m])
        kind = next((k for k in KIND_ORDER if k in deps), "as printed")
        n = next(o[1] for o in d["chosen"][g][1] if o[0] == h)
        where = f"the {g.kind} {g.title}" if how == "group" else \
            f"the {g.kind} {g.title} (carried over to link {j})"
        detail = (f"{h.describe([x[2] for x in g.cells])}: accepted for {where}; this reading "
                  f"explains {n} printed values within {TOL:.0%}")
        if kind != "as printed" and base_ap and abs(base_ap["ratio"] - 1) <= TOL:
            detail += f"; as printed ({base_ap['scenario']}) it is within {TOL:.0%} too " \
                      f"(ratio {ratio_text(base_ap['ratio'])})"
        return {**base, "ours": ours, "ratio": ours / p,
                "hypothesis": _hyp(kind, h, cell, space, detail, how, g), "as_printed": base_ap}
    if ap is None:
        return {**base, "ours": None, "ratio": None,
                "hypothesis": {"kind": "none", "detail": "no run of this controller",
                               "metric_used": m, "joint_used": j, "grid": PRINTED_GRID,
                               "setting": None, "scenario": None, "gains": None, "unit": "rad",
                               "departures": [], "support": "none", "group": None},
                "as_printed": None}
    h = Hypothesis(ap[0], None, None, ((m, m),), False, PRINTED_GRID, "rad")
    if abs(base_ap["ratio"] - 1) <= TOL:
        kind = how = "as printed"
        detail = (f"matched as printed by {ap[0]} only; no reading holds for this value's "
                  f"row or column as a whole")
    else:
        kind = how = "none"
        detail = _none_text(space, tables, d, cell)
    return {**base, "ours": base_ap["ours"], "ratio": base_ap["ratio"],
            "hypothesis": _hyp(kind, h, cell, space, detail, how, None), "as_printed": base_ap}


def _none_text(space, tables, d, cell) -> str:
    c, j, m = cell
    p = tables[j][c][m]
    singles = space.single_cell(cell, p)
    parts = []
    for g, (h, _) in d["chosen"].items():  # the reading accepted for this controller or index
        if g.kind == "column" and g.name == c or g.kind == "row" and g.name == m:
            ours = space.value(h, cell)
            if np.isfinite(ours):
                parts.append(f"under the reading accepted for {g.title} ({h.describe([m])}) ours "
                             f"is {ours:.4g}, ratio {ratio_text(ours / p)}")
    if singles:
        h, r = min(singles, key=lambda hr: (len(hr[0].departures()), abs(math.log(hr[1]))))
        parts.append(f"{len(singles)} one-value readings come within {TOL:.0%} (the simplest: "
                     f"{h.describe()}, ratio {ratio_text(r)}), but none holds for its row or column")
    else:
        parts.append(f"no reading of any run comes within {TOL:.0%}")
    return "; ".join(parts)


def _hyp(kind, h: Hypothesis, cell, space, detail, how, group) -> dict:
    c, j, m = cell
    s = space.index.get((h.scenario, c, h.setting, h.gains))
    return {"kind": kind, "detail": detail, "metric_used": h.used(m), "joint_used": h.joint_used(j),
            "grid": h.grid, "setting": s.setting_name if s else h.setting, "scenario": h.scenario,
            "gains": s.gains_name if s else h.gains, "unit": h.unit,
            "departures": h.departures([m]), "support": how,
            "group": None if group is None else group.title}


def _group(space, tables, d, g: Group) -> dict | None:
    res = space.search(g, _printed(tables, g))
    if res is None:
        return None
    accepted, closest = res
    metrics = [cell[2] for cell in g.cells]
    out = {"group": g.title, "kind": g.kind, "joint": g.joint, "name": g.name,
           "accepted": bool(accepted), "n_accepted": len(accepted)}
    if g in d["chosen"]:
        h, options = d["chosen"][g]
        out["alternatives"] = [{"hypothesis": o[0].describe(metrics), "explained": o[1],
                                "departures": o[2], "rms_log_ratio": o[3],
                                "other_link_matched": o[5]} for o in options]
    else:
        h = closest[0]
    out["hypothesis"] = h.describe(metrics)
    out["departures"] = h.departures(metrics)
    out["cells"] = [{"controller": c, "joint": j, "metric": m, "metric_used": h.used(m),
                     "joint_used": h.joint_used(j), "printed": tables[j][c][m],
                     "ours": space.value(h, (c, j, m)),
                     "ratio": space.value(h, (c, j, m)) / tables[j][c][m]}
                    for c, j, m in g.cells]
    out["rms_log_ratio"] = math.sqrt(np.mean([math.log(x["ratio"]) ** 2 for x in out["cells"]]))
    ap = _as_printed(space, tables, g.cells)
    out["as_printed"] = None if ap is None else {
        "scenario": ap[0], "rms_log_ratio": ap[2],
        "ratios": [o / tables[j][c][m] for o, (c, j, m) in zip(ap[1], g.cells)]}
    return out


def _consistency(d, tables) -> list[dict]:
    """For each controller and link whose chosen reading exchanges indices: the
    internal checks of the printed column (implied peak |e| >= ISE/IAE, mean error
    time ITAE/IAE) as printed and with the values put back under the indices the
    reading gives them."""
    out = []
    for g, (h, _) in d["chosen"].items():
        if g.kind != "column":
            continue
        for j in (g.joint, 3 - g.joint):
            col = tables[j][g.name]
            if "exchanged index" not in h.departures() or any(x["group"] == f"{LABELS[g.name]} link {j}"
                                                               for x in out):
                continue
            back = {h.used(m): col[m] for m in M}
            out.append({"group": f"{LABELS[g.name]} link {j}", "reading": h.describe(),
                        "printed": {"peak": col["ISE"] / col["IAE"],
                                    "mean_time": col["ITAE"] / col["IAE"]},
                        "reordered": {"peak": back["ISE"] / back["IAE"],
                                      "mean_time": back["ITAE"] / back["IAE"]}})
    return out


# -- explanations.json -----------------------------------------------------------------------

def to_json(ex: Explanation) -> str:
    from smcarm.simulation.result import finite_json
    return json.dumps(finite_json(ex.records), indent=1, allow_nan=False)


def write(ex: Explanation, out):
    """explanations.json in ``out`` (beside metrics.json), atomically."""
    from pathlib import Path

    from smcarm._io import atomic_text
    return atomic_text(Path(out) / "explanations.json", to_json(ex))
