"""The search for where the printed index values come from: planted readings are
recovered for whole rows and columns, single-value coincidences are not, and
explanations.json agrees with the runs and metrics.json."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from smcarm.thesis import explain, explain_report, reproduce
from smcarm.thesis.explain import KINDS, TOL
from smcarm.thesis.tables import CONTROLLERS, INDICES, TABLES

DEG = 180 / math.pi
#: degrees: IAE, ITAE scale by 180/pi, ISE, ITSE by its square (written out, not taken
#: from the module under test)
UNIT = {"IAE": DEG, "ITAE": DEG, "ISE": DEG ** 2, "ITSE": DEG ** 2}

C, M = CONTROLLERS, INDICES
SCENARIOS = ("A", "B")
CELLS = [(c, j, m) for j in (1, 2) for c in C for m in M]


# -- synthetic runs and tables -------------------------------------------------------------

def synthetic_records(seed: int = 1) -> list[dict]:
    """Candidate records for two presets: each controller's own run, its ode45 run,
    and for the super-twisting ones an "alt" gain set; every value drawn at random
    over 8 decades, the dense grid 1.3 × the 0.05 s grid (distinguishable at 10 %)."""
    rng = np.random.default_rng(seed)
    out = []
    for scen in SCENARIOS:
        for c in C:
            variants = [(None, None), ("ode45", None)] + ([(None, "alt")] if "st" in c else [])
            for setting, gains in variants:
                for j in (1, 2):
                    for m in M:
                        v = 10 ** rng.uniform(-6, 2)
                        for grid, x in (("0.05", v), ("dense", 1.3 * v)):
                            out.append({"scenario": scen, "controller": c,
                                        "setting": setting or "converged",
                                        "gains": gains or "own", "main_setting": setting is None,
                                        "main_gains": gains is None, "joint": j, "metric": m,
                                        "grid": grid, "value": x})
    return out


def ours(records, scen, c, m, j, grid="0.05", setting=None, gains=None) -> float:
    (v,) = [r["value"] for r in records if r["scenario"] == scen and r["controller"] == c
            and r["metric"] == m and r["joint"] == j and r["grid"] == grid
            and r["main_setting"] == (setting is None) and r["main_gains"] == (gains is None)
            and (setting is None or r["setting"] == setting) and (gains is None or r["gains"] == gains)]
    return v


def random_tables(seed: int = 2) -> dict:
    rng = np.random.default_rng(seed)
    return {j: {c: {m: float(10 ** rng.uniform(-6, 2)) for m in M} for c in C} for j in (1, 2)}


def noise(rng) -> float:
    """A small departure, so that no planted value is exact."""
    return float(rng.uniform(0.96, 1.04))


PLANTS = {
    # kind: (how printed (c, j, m) is made from ours, expected record fields per printed metric)
    "as printed": lambda recs, c, j, m: ours(recs, "A", c, m, j),
    "exchanged index": lambda recs, c, j, m: ours(recs, "A", c, {"ISE": "ITSE", "ITSE": "ISE"}.get(m, m), j),
    "exchanged link": lambda recs, c, j, m: ours(recs, "B", c, m, 3 - j),
    "grid": lambda recs, c, j, m: ours(recs, "A", c, m, j, grid="dense"),
    "setting": lambda recs, c, j, m: ours(recs, "B", c, m, j, setting="ode45"),
    "gain reading": lambda recs, c, j, m: ours(recs, "A", c, m, j, gains="alt"),
    "unit": lambda recs, c, j, m: ours(recs, "B", c, m, j) * UNIT[m],
}


def plant_column(tables, recs, kind, c, j, metrics=M, seed=3):
    rng = np.random.default_rng(seed)
    for m in metrics:
        tables[j][c][m] = PLANTS[kind](recs, c, j, m) * noise(rng)
    return tables


def accepted(ex) -> set[str]:
    return {g["group"] for g in ex.groups if g["accepted"]}


def record(ex, c, j, m) -> dict:
    (r,) = [r for r in ex.records if (r["controller"], r["joint"], r["metric"]) == (c, j, m)]
    return r


@pytest.fixture(scope="module")
def recs():
    return synthetic_records()


def test_random_tables_explain_nothing(recs):
    ex = explain.explain(recs, random_tables(), n_null=0)
    assert accepted(ex) == set()
    assert {r["hypothesis"]["support"] for r in ex.records} <= {"none", "as printed"}


# -- planted readings ----------------------------------------------------------------------

@pytest.mark.parametrize("kind", list(PLANTS))
@pytest.mark.parametrize("c, j", [("afstsmc", 1), ("stsmc", 2)])
def test_planted_column_reading_is_recovered(recs, kind, c, j):
    tables = plant_column(random_tables(), recs, kind, c, j)
    ex = explain.explain(recs, tables, n_null=0)
    assert accepted(ex) == {f"{explain.LABELS[c]} link {j}"}
    (g,) = [g for g in ex.groups if g["accepted"]]
    assert g["departures"] == ([] if kind == "as printed" else [kind])
    for m in M:
        r = record(ex, c, j, m)
        h = r["hypothesis"]
        moved = kind == "exchanged index" and m in ("ISE", "ITSE")
        assert h["kind"] == ("exchanged index" if moved else
                             "as printed" if kind == "exchanged index" else kind)
        assert h["support"] == "group"
        assert h["metric_used"] == ({"ISE": "ITSE", "ITSE": "ISE"}[m] if moved else m)
        assert h["joint_used"] == (3 - j if kind == "exchanged link" else j)
        assert h["grid"] == ("dense" if kind == "grid" else "0.05")
        assert h["setting"] == ("ode45" if kind == "setting" else "converged")
        assert h["gains"] == ("alt" if kind == "gain reading" else "own")
        assert h["unit"] == ("deg" if kind == "unit" else "rad")
        assert abs(r["ratio"] - 1) <= 0.05
    # nothing else is claimed
    others = [r for r in ex.records if (r["controller"], r["joint"]) != (c, j)]
    assert all(r["hypothesis"]["support"] in ("none", "as printed") for r in others)


def test_planted_row_exchange_is_recovered(recs):
    """Printed ITSE on link 2 is our ITAE for all four controllers (preset B)."""
    tables = random_tables()
    rng = np.random.default_rng(4)
    for c in C:
        tables[2][c]["ITSE"] = ours(recs, "B", c, "ITAE", 2) * noise(rng)
    ex = explain.explain(recs, tables, n_null=0)
    assert accepted(ex) == {"ITSE link 2"}
    for c in C:
        h = record(ex, c, 2, "ITSE")["hypothesis"]
        assert (h["kind"], h["metric_used"], h["joint_used"], h["scenario"], h["support"]) == \
            ("exchanged index", "ITAE", 2, "B", "group")


def test_a_link_swap_of_both_links_is_one_reading(recs):
    tables = random_tables()
    rng = np.random.default_rng(5)
    for j in (1, 2):
        for m in M:
            tables[j]["afsmc"][m] = ours(recs, "A", "afsmc", m, 3 - j) * noise(rng)
    ex = explain.explain(recs, tables, n_null=0)
    assert accepted(ex) == {"AF-SMC link 1", "AF-SMC link 2"}
    assert all(record(ex, "afsmc", j, m)["hypothesis"]["kind"] == "exchanged link"
               for j in (1, 2) for m in M)


# -- what is not accepted ------------------------------------------------------------------

def test_single_value_coincidence_is_rejected(recs):
    """One printed value that equals one of ours under a reading (degrees, the other
    link) while the rest of its row and column do not: no explanation."""
    tables = random_tables()
    tables[1]["smc"]["ITAE"] = ours(recs, "A", "smc", "ITAE", 2) * DEG
    ex = explain.explain(recs, tables, n_null=0)
    space = explain.Space(explain.sources_from_records(recs))
    assert space.single_cell(("smc", 1, "ITAE"), tables[1]["smc"]["ITAE"])  # it does match alone
    assert accepted(ex) == set()
    assert record(ex, "smc", 1, "ITAE")["hypothesis"]["kind"] == "none"


def test_three_of_four_is_not_a_column(recs):
    tables = plant_column(random_tables(), recs, "exchanged index", "afstsmc", 1,
                          metrics=("IAE", "ISE", "ITSE"))
    ex = explain.explain(recs, tables, n_null=0)
    assert accepted(ex) == set()
    assert record(ex, "afstsmc", 1, "ISE")["hypothesis"]["kind"] == "none"


def test_accepted_reading_is_carried_to_the_other_link(recs):
    """Link 1's column holds; on link 2 the same reading fits three of four values."""
    three = ("ITAE", "ISE", "ITSE")
    tables = plant_column(random_tables(), recs, "exchanged index", "afstsmc", 1)
    plant_column(tables, recs, "exchanged index", "afstsmc", 2, metrics=three, seed=6)
    ex = explain.explain(recs, tables, n_null=0)
    assert accepted(ex) == {"AF-STSMC link 1"}
    got = {m: record(ex, "afstsmc", 2, m)["hypothesis"] for m in M}
    assert got["ITAE"]["support"] == "carried" and got["ITAE"]["kind"] == "as printed"
    assert got["ISE"]["support"] == "carried" and got["ISE"]["metric_used"] == "ITSE"
    assert got["ITSE"]["support"] == "carried" and got["ITSE"]["metric_used"] == "ISE"
    assert got["IAE"]["kind"] == "none"
    # two of four on link 2 are not enough to carry the reading over
    two = plant_column(random_tables(), recs, "exchanged index", "afstsmc", 1)
    plant_column(two, recs, "exchanged index", "afstsmc", 2, metrics=three[:explain.MIN_CARRIED - 1],
                 seed=6)
    ex = explain.explain(recs, two, n_null=0)
    assert all(record(ex, "afstsmc", 2, m)["hypothesis"]["support"] in ("none", "as printed")
               for m in M)
    assert record(ex, "afstsmc", 2, "ISE")["hypothesis"]["kind"] == "none"
    # the same three values without the link-1 column: not explained
    alone = plant_column(random_tables(), recs, "exchanged index", "afstsmc", 2, metrics=three, seed=6)
    ex = explain.explain(recs, alone, n_null=0)
    assert accepted(ex) == set()
    assert record(ex, "afstsmc", 2, "ISE")["hypothesis"]["kind"] == "none"
    assert record(ex, "afstsmc", 2, "ITAE")["hypothesis"]["support"] == "as printed"


# -- the chance baseline -------------------------------------------------------------------

def test_baseline_is_far_below_a_planted_table(recs):
    tables = plant_column(random_tables(), recs, "exchanged index", "afstsmc", 1)
    space = explain.Space(explain.sources_from_records(recs))
    b = explain.baseline(space, tables, n=40, seed=0)
    assert b == explain.baseline(space, tables, n=40, seed=0)  # seeded
    real = len(explain.decide(space, tables)["cells"])
    assert real == 4
    for kind in ("shuffled", "jittered"):
        assert b[kind]["n"] == 40
        assert b[kind]["mean_cells"] < 1
        assert 0 <= b[kind]["share_with_a_group"] < 0.5
        (reading,) = b[kind]["readings"]
        assert reading["real"] == 4 and reading["mean"] < 1
    # single values match by chance about as often on shuffled tables as on this one
    assert b["shuffled"]["mean_single_cell"] > 0


# -- explanations.json ---------------------------------------------------------------------

FIELDS = {"controller", "joint", "metric", "printed", "ours", "ratio", "hypothesis"}
HYP_FIELDS = {"kind", "detail", "metric_used", "joint_used", "grid", "setting"}


def check_file(path, tables):
    data = json.loads(path.read_text())
    assert isinstance(data, list) and len(data) == 32
    assert sorted((r["controller"], r["joint"], r["metric"]) for r in data) == sorted(CELLS)
    for r in data:
        assert FIELDS <= set(r) and HYP_FIELDS <= set(r["hypothesis"])
        h = r["hypothesis"]
        assert h["kind"] in KINDS
        assert r["printed"] == tables[r["joint"]][r["controller"]][r["metric"]]
        if r["ours"] is not None:
            assert r["ratio"] == pytest.approx(r["ours"] / r["printed"])
        assert h["metric_used"] in M and h["joint_used"] in (1, 2)
        if h["support"] in ("group", "carried"):
            assert abs(r["ratio"] - 1) <= TOL
        if h["kind"] == "as printed":
            assert (h["metric_used"], h["joint_used"], h["unit"]) == (r["metric"], r["joint"], "rad")
    return data


def test_explanations_json(recs, tmp_path):
    tables = plant_column(random_tables(), recs, "unit", "afsmc", 2)
    ex = explain.explain(recs, tables, n_null=5)
    path = explain.write(ex, tmp_path)
    assert path == tmp_path / "explanations.json"
    data = check_file(path, tables)
    assert {r["hypothesis"]["kind"] for r in data if r["controller"] == "afsmc" and r["joint"] == 2} \
        == {"unit"}
    assert not list(tmp_path.glob(".*.tmp"))
    md = explain_report.markdown_section(ex)
    assert f"\n## {explain_report.TITLE}\n" in md and "AF-SMC link 2" in md


# -- the extra runs ------------------------------------------------------------------------

def test_extra_jobs_change_only_the_gains():
    from smcarm.scenario.schema import load

    scenarios = {n: load(n) for n in ("thesis-code", "thesis-corrected", "physical")}
    jobs = reproduce.extra_jobs(scenarios, reproduce._reading_jobs(scenarios).values())
    assert jobs
    assert not any(k.startswith("thesis-corrected") for k in jobs)  # the reproduction runs those
    for _key, (sc, label, settings, name) in jobs.items():
        main = scenarios[sc.name].controllers[label]
        ctrl = sc.controllers[label]
        assert settings is None and label in ("stsmc", "afstsmc")
        assert reproduce.gains_of(ctrl) != reproduce.gains_of(main)
        assert dataclasses.replace(ctrl, **reproduce.gains_of(main)) == main  # quirks, basis kept
        assert reproduce.gain_name(ctrl) == name
    names = {k for k in jobs if k.startswith("thesis-code afstsmc")}
    assert names == {"thesis-code afstsmc table-5.3", "thesis-code afstsmc table-5.3-code-reading"}


# -- the real reproduction -----------------------------------------------------------------

@pytest.mark.slow
def test_real_reproduction_is_consistent_with_metrics_json(tmp_path):
    from smcarm.thesis.report import write_outputs

    rep = reproduce.reproduce()
    write_outputs(rep, tmp_path, figures=False)
    data = check_file(tmp_path / "explanations.json", TABLES)
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    main = {(r["scenario"], r["controller"], r["metric"], r["joint"], r["grid"]): r["value"]
            for r in metrics if r["label"] == r["controller"]}
    cands = {(r["scenario"], r["controller"], r["setting"], r["gains"], r["metric"], r["joint"],
              r["grid"]): r["value"] for r in reproduce.candidate_records(rep)}
    for r in data:
        h = r["hypothesis"]
        if r["ours"] is None:
            continue
        factor = UNIT[h["metric_used"]] if h["unit"] == "deg" else 1.0
        key = (h["scenario"], r["controller"], h["metric_used"], h["joint_used"], h["grid"])
        if not {"setting", "gain reading"} & set(h["departures"]):
            assert r["ours"] == pytest.approx(main[key] * factor, rel=1e-12)
        ck = (h["scenario"], r["controller"], h["setting"], h["gains"], h["metric_used"],
              h["joint_used"], h["grid"])
        assert r["ours"] == pytest.approx(cands[ck] * factor, rel=1e-12)
        ap = r["as_printed"]
        assert ap["ours"] == pytest.approx(main[(ap["scenario"], r["controller"], r["metric"],
                                                 r["joint"], "0.05")], rel=1e-12)
    report = (tmp_path / "report.md").read_text()
    assert f"# {explain_report.TITLE}" in report
    assert explain_report.summary_line(rep.explanations) in report
    assert math.isfinite(rep.explanations.baseline["shuffled"]["mean_cells"])


def test_the_reading_that_explains_more_values_is_kept():
    """Both the own and the "alt" gains fit AF-STSMC link 1 (alt is own × 1.05 there);
    only alt fits link 2, for three of its four values. The reading kept is alt,
    although it departs more, because it also explains those three."""
    recs = synthetic_records()
    own = {(r["scenario"], r["metric"], r["joint"], r["grid"]): r["value"] for r in recs
           if r["controller"] == "afstsmc" and r["main_setting"] and r["main_gains"]}
    for r in recs:
        if r["controller"] == "afstsmc" and r["gains"] == "alt" and r["joint"] == 1:
            r["value"] = 1.05 * own[(r["scenario"], r["metric"], r["joint"], r["grid"])]
    tables = plant_column(random_tables(), recs, "as printed", "afstsmc", 1)
    plant_column(tables, recs, "gain reading", "afstsmc", 2, metrics=("IAE", "ITAE", "ISE"), seed=7)
    tables[2]["afstsmc"]["ITSE"] = 3 * ours(recs, "A", "afstsmc", "ITSE", 2, gains="alt")
    ex = explain.explain(recs, tables, n_null=0)
    (g,) = [g for g in ex.groups if g["group"] == "AF-STSMC link 1"]
    assert g["accepted"] and g["departures"] == ["gain reading"]
    assert (g["alternatives"][0]["departures"], g["alternatives"][0]["explained"]) == (1, 7)
    assert any(a["departures"] == 0 and a["explained"] == 4 for a in g["alternatives"])
    for j, m in [(1, m) for m in M] + [(2, "IAE"), (2, "ITAE"), (2, "ISE")]:
        h = record(ex, "afstsmc", j, m)["hypothesis"]
        assert (h["kind"], h["gains"]) == ("gain reading", "alt")
        assert h["support"] == ("group" if j == 1 else "carried")
    assert record(ex, "afstsmc", 2, "ITSE")["hypothesis"]["kind"] == "none"
