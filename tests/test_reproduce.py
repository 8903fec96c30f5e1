"""The thesis reproduction: claims decided from the numbers, the checks of the printed
tables, the chattering measure, and the report (Markdown + self-contained HTML)."""

from __future__ import annotations

import base64
import contextlib
import dataclasses
import io
import json
import re

import numpy as np
import pytest

from smcarm import cli
from smcarm.control.registry import CONTROLLERS
from smcarm.report.run_report import RECORD_KEYS
from smcarm.thesis import tables as thesis_tables
from smcarm.thesis.claims import chatter_span, claims, nearest_matches, table_consistency
from smcarm.thesis.report import write_outputs
from smcarm.thesis.reproduce import CONVERGED_PAIR, CONVERGED_RTOL, Reproduction, reproduce
from smcarm.scenario import preset_names

PRESET = "thesis-corrected"
T_FINAL = 2.0
PNG = b"\x89PNG\r\n\x1a\n"

pytestmark = pytest.mark.skipif(PRESET not in preset_names(), reason=f"{PRESET} not shipped")


@pytest.fixture(scope="module")
def rep() -> Reproduction:
    return reproduce((PRESET,), overrides=[f"simulation.t_final={T_FINAL:g}"], convergence=False)


# -- helpers -------------------------------------------------------------------------------

def with_result(rep: Reproduction, label: str, **changes) -> Reproduction:
    """A copy of ``rep`` with one run's result changed (dataclasses.replace)."""
    key = (PRESET, label)
    run = rep.runs[key]
    runs = {**rep.runs, key: dataclasses.replace(run, result=dataclasses.replace(run.result, **changes))}
    return dataclasses.replace(rep, runs=runs, claims=[])


def verdict(rep: Reproduction, *words: str) -> bool | None:
    """The verdict of the one claim whose text contains all ``words``."""
    found = [c for c in claims(rep, PRESET) if all(w in c.text for w in words)]
    assert len(found) == 1, [c.text for c in claims(rep, PRESET)]
    return found[0].supported


def result(rep, label):
    return rep.runs[(PRESET, label)].result


def chattering(t, end: float, base=None):
    """A smooth signal plus a ±1 square wave that switches every sample until ``end``."""
    base = np.sin(t) if base is None else base
    square = np.where(np.arange(t.size) % 2 == 0, 1.0, -1.0)
    return base + np.where(t < end, square, 0.0)


# -- the runs ------------------------------------------------------------------------------

def test_reproduction_runs_the_preset(rep):
    assert rep.presets == (PRESET,)
    assert set(rep.runs) == {(PRESET, label) for label in rep.scenarios[PRESET].controllers}
    for run in rep.runs.values():
        assert run.result.t[-1] == pytest.approx(T_FINAL)
        assert run.controller in CONTROLLERS
    assert rep.convergence == {} and rep.quirk_runs == {} and rep.reading_runs == {}
    assert rep.claims == claims(rep, PRESET)
    assert rep.elapsed > 0


def test_records(rep):
    recs = rep.records()
    assert recs
    assert all(set(RECORD_KEYS) <= set(r) for r in recs)
    assert {r["label"] for r in recs} == {label for (_, label), run in rep.runs.items() if run.result.completed}
    for r in recs:
        run = rep.runs[(r["scenario"], r["label"])]
        assert r["controller"] == run.controller
        if r["metric"] == "IAE" and r["grid"] == "dense":
            assert r["value"] == run.result.metric("IAE", r["joint"])


# -- claims are computed from the numbers --------------------------------------------------

def test_every_claim_has_a_verdict_and_evidence(rep):
    assert rep.claims
    for c in rep.claims:
        assert c.preset == PRESET
        assert c.supported in (True, False)
        assert c.evidence


def test_chattering_claim_follows_total_variation(rep):
    for j in (1, 2):
        tv = {c: result(rep, c).metric("TV", j) for c in ("afstsmc", "smc")}
        assert verdict(rep, "chatters less than SMC", f"link {j}") == (tv["afstsmc"] < tv["smc"])
        tau = result(rep, "afstsmc").tau
        # TV scales with the torque: make AF-STSMC's twice SMC's, then half of it
        for factor, expected in ((2.0, False), (0.5, True)):
            scale = factor * tv["smc"] / tv["afstsmc"]
            changed = with_result(rep, "afstsmc", tau=tau * scale)
            assert verdict(changed, "chatters less than SMC", f"link {j}") is expected


def test_chattering_claim_evidence_quotes_the_numbers(rep):
    (c,) = [c for c in rep.claims if "chatters less than SMC" in c.text and "link 1" in c.text]
    a, b = (result(rep, x).metric("TV", 1) for x in ("afstsmc", "smc"))
    assert f"{a:.4g}" in c.evidence and f"{b:.4g}" in c.evidence


def test_lowest_iae_claim_follows_the_indices(rep):
    for j in (1, 2):
        iae = {c: result(rep, c).metric("IAE", j) for c in thesis_tables.CONTROLLERS}
        assert verdict(rep, "lowest IAE", f"link {j}") == (min(iae, key=iae.get) == "afstsmc")
        others = [v for c, v in iae.items() if c != "afstsmc"]
        ints = result(rep, "afstsmc").integrals
        for target, expected in ((0.5 * min(others), True), (2.0 * max(others), False)):
            changed = with_result(rep, "afstsmc", integrals=ints * (target / iae["afstsmc"]))
            assert result(changed, "afstsmc").metric("IAE", j) == pytest.approx(target)
            assert verdict(changed, "lowest IAE", f"link {j}") is expected


def test_friction_claim_follows_the_estimate(rep):
    r = result(rep, "afstsmc")
    for fhat, expected in ((r.friction, True), (0.95 * r.friction, True),
                           (0.5 * r.friction, False), (np.zeros_like(r.friction), False)):
        changed = with_result(rep, "afstsmc", fhat=fhat)
        for j in (1, 2):
            assert verdict(changed, "friction estimate converges", f"link {j}") is expected


def test_error_bound_claims_follow_the_errors_and_the_thesis_bounds(rep, monkeypatch):
    r = result(rep, "afstsmc")
    bound = thesis_tables.POSITION_ERROR_BOUND
    for offset, expected in ((0.5 * bound, True), (2.0 * bound, False)):
        changed = with_result(rep, "afstsmc", q=r.qd + offset)
        for j in (1, 2):
            assert verdict(changed, "position error stays below", f"link {j}") is expected
    for j in (1, 2):
        vb = thesis_tables.VELOCITY_ERROR_BOUND[j]
        for offset, expected in ((0.5 * vb, True), (1.5 * vb, False)):
            dq = r.dq.copy()
            dq[:, j - 1] = r.dqd[:, j - 1] + offset
            changed = with_result(rep, "afstsmc", dq=dq)
            assert verdict(changed, "velocity error stays below", f"(link {j})") is expected
    # the bound is read from smcarm.thesis.tables, not written into the claim
    peak = float(np.max(np.abs(r.e[:, 0])))
    monkeypatch.setattr(thesis_tables, "POSITION_ERROR_BOUND", 2 * peak)
    assert verdict(rep, "position error stays below", "link 1") is True
    monkeypatch.setattr(thesis_tables, "POSITION_ERROR_BOUND", 0.5 * peak)
    assert verdict(rep, "position error stays below", "link 1") is False


def test_chatter_span_claim_follows_the_torque(rep):
    r = result(rep, "afstsmc")
    for j in (1, 2):
        claimed = thesis_tables.CHATTER_SPAN[j]
        for end, expected in ((claimed, True), (4 * claimed, False)):
            tau = r.tau.copy()
            tau[:, j - 1] = chattering(r.t, end, base=5 * np.sin(r.t))
            changed = with_result(rep, "afstsmc", tau=tau)
            assert verdict(changed, f"early chattering lasts about {claimed} s", f"link {j}") is expected


def test_table_iae_claim_compares_with_the_printed_value(rep, monkeypatch):
    for j in (1, 2):
        ours = result(rep, "afstsmc").metric("IAE", j, "0.05")
        printed = thesis_tables.TABLES[j]["afstsmc"]["IAE"]
        assert verdict(rep, f"Table 5.{4 + j}") == (abs(ours / printed - 1) <= 0.1)
        for printed, expected in ((ours * 1.05, True), (ours * 1.5, False), (ours / 1.5, False)):
            monkeypatch.setitem(thesis_tables.TABLES[j]["afstsmc"], "IAE", printed)
            assert verdict(rep, f"Table 5.{4 + j}") is expected


def test_table_iae_claim_from_a_constant_error(rep):
    # a constant error c over [0, T] has IAE = c T exactly, on any grid
    r = result(rep, "afstsmc")
    for j in (1, 2):
        printed = thesis_tables.TABLES[j]["afstsmc"]["IAE"]
        for c, expected in ((printed / T_FINAL, True), (2 * printed / T_FINAL, False)):
            q = r.q.copy()
            q[:, j - 1] = r.qd[:, j - 1] + c
            changed = with_result(rep, "afstsmc", q=q)
            assert result(changed, "afstsmc").metric("IAE", j, "0.05") == pytest.approx(c * T_FINAL)
            assert verdict(changed, f"Table 5.{4 + j}") is expected


def test_a_failed_run_becomes_a_failed_claim(rep):
    changed = with_result(rep, "smc", status="diverged", message="diverged at t = 1 s: joint 1")
    cl = claims(changed, PRESET)
    (failed,) = [c for c in cl if c.text.startswith("smc ")]
    assert failed.supported is False and failed.evidence == "diverged at t = 1 s: joint 1"
    # claims that compare with SMC are not decided on a failed run
    assert not [c for c in cl if "than SMC" in c.text or "lowest IAE" in c.text]
    assert [c for c in cl if "friction estimate" in c.text]  # AF-STSMC's own still are


def test_failed_run_claim_names_the_scenario_length(rep):
    changed = with_result(rep, "smc", status="diverged", message="diverged")
    (failed,) = [c for c in claims(changed, PRESET) if c.text.startswith("smc ")]
    assert f"{T_FINAL:g} s" in failed.text


def test_report_shows_the_computed_verdicts(rep, tmp_path):
    tv_smc = result(rep, "smc").metric("TV", 1)
    tv_af = result(rep, "afstsmc").metric("TV", 1)
    changed = with_result(rep, "afstsmc", tau=result(rep, "afstsmc").tau * (3 * tv_smc / tv_af))
    changed.claims = claims(changed, PRESET)
    write_outputs(changed, tmp_path, figures=False)
    md = (tmp_path / "report.md").read_text()
    row = [line for line in md.splitlines()
           if "chatters less than SMC" in line and "link 1" in line]
    assert len(row) == 1 and "| not supported |" in row[0]
    supported = sum(1 for c in changed.claims if c.supported)
    assert f"{PRESET}: {supported} of {len(changed.claims)} checked claims supported" in md


# -- the printed tables' consistency -------------------------------------------------------

CONSISTENT = {"IAE": 1.0, "ITAE": 2.0, "ISE": 0.005, "ITSE": 0.01}


def consistent_tables():
    return {j: {c: dict(CONSISTENT) for c in thesis_tables.CONTROLLERS} for j in (1, 2)}


def test_table_consistency_derives_from_the_printed_tables():
    rows = table_consistency()
    assert len(rows) == 2 * len(thesis_tables.CONTROLLERS)
    for row in rows:
        printed = thesis_tables.TABLES[row["joint"]][row["controller"]]
        assert row["implied_peak"] == printed["ISE"] / printed["IAE"]
        assert row["mean_time"] == printed["ITAE"] / printed["IAE"]
        # the text's bound on the proposed controller's error against what ISE/IAE implies
        if row["controller"] == "afstsmc":
            implied = printed["ISE"] / printed["IAE"] > thesis_tables.POSITION_ERROR_BOUND
            assert any("|e|" in p for p in row["problems"]) == implied


def test_consistent_tables_have_no_problems(monkeypatch):
    monkeypatch.setattr(thesis_tables, "TABLES", consistent_tables())
    assert all(row["problems"] == [] for row in table_consistency())


@pytest.mark.parametrize("change, needle", [
    ({"ISE": 0.05}, "|e|"),              # ISE/IAE = 0.05 rad > the text's 0.01 rad bound
    ({"ITAE": 0.01}, "mean error time"),  # ITAE/IAE = 0.01 s < the first grid point
    ({"ITAE": 11.0}, "ITAE > 10 s"),       # ITAE > T · IAE
])
def test_each_inconsistency_is_flagged(monkeypatch, change, needle):
    tables = consistent_tables()
    tables[2]["afstsmc"].update(change)
    monkeypatch.setattr(thesis_tables, "TABLES", tables)
    flagged = [(r["joint"], r["controller"]) for r in table_consistency() if r["problems"]]
    assert flagged == [(2, "afstsmc")]
    (row,) = [r for r in table_consistency() if r["problems"]]
    assert any(needle in p for p in row["problems"]), row["problems"]


def test_peak_bound_applies_to_the_proposed_controller_only(monkeypatch):
    tables = consistent_tables()
    tables[1]["smc"]["ISE"] = 0.05
    monkeypatch.setattr(thesis_tables, "TABLES", tables)
    assert all(r["problems"] == [] for r in table_consistency())


def test_itse_inconsistency_names_itse(monkeypatch):
    tables = consistent_tables()
    tables[1]["afstsmc"]["ITSE"] = 11 * CONSISTENT["ISE"]
    monkeypatch.setattr(thesis_tables, "TABLES", tables)
    (row,) = [r for r in table_consistency() if r["problems"]]
    assert any("ITSE" in p for p in row["problems"]), row["problems"]


def test_horizon_bound_reads_the_thesis_horizon(monkeypatch):
    tables = consistent_tables()
    monkeypatch.setattr(thesis_tables, "TABLES", tables)
    ratio = CONSISTENT["ITAE"] / CONSISTENT["IAE"]
    monkeypatch.setattr(thesis_tables, "HORIZON", 0.5 * ratio)  # mean time beyond the horizon
    assert all(r["problems"] for r in table_consistency())


# -- nearest matches -----------------------------------------------------------------------

def test_nearest_matches_picks_the_closest_of_our_numbers(rep, monkeypatch):
    printed = thesis_tables.TABLES[1]["afstsmc"]["IAE"]
    recs = [
        {"scenario": "a", "controller": "afstsmc", "label": "afstsmc", "joint": 1, "metric": "IAE",
         "grid": "dense", "value": printed * 3.0},
        {"scenario": "b", "controller": "afstsmc", "label": "afstsmc", "joint": 1, "metric": "IAE",
         "grid": "0.05", "value": printed / 1.2},           # the closest in log ratio
        {"scenario": "c", "controller": "afstsmc", "label": "afstsmc-retuned", "joint": 1,
         "metric": "IAE", "grid": "dense", "value": printed},  # another label: not this row
        {"scenario": "d", "controller": "afstsmc", "label": "afstsmc", "joint": 1, "metric": "IAE",
         "grid": "dense", "value": 0.0},                      # no log ratio
        {"scenario": "e", "controller": "afstsmc", "label": "afstsmc", "joint": 2, "metric": "IAE",
         "grid": "dense", "value": printed},                  # the other joint
    ]
    fake = dataclasses.replace(rep)
    monkeypatch.setattr(fake, "records", lambda: recs)
    matches = nearest_matches(fake)
    (m,) = [x for x in matches if x["joint"] == 1]
    assert (m["controller"], m["metric"], m["scenario"], m["grid"]) == ("afstsmc", "IAE", "b", "0.05")
    assert m["printed"] == printed
    assert m["ratio"] == pytest.approx(1 / 1.2)
    (m2,) = [x for x in matches if x["joint"] == 2]
    assert m2["value"] == printed and m2["printed"] == thesis_tables.TABLES[2]["afstsmc"]["IAE"]


def test_nearest_matches_covers_every_printed_value_we_computed(rep):
    matches = nearest_matches(rep)
    assert len(matches) == 2 * len(thesis_tables.CONTROLLERS) * len(thesis_tables.INDICES)
    for m in matches:
        assert m["printed"] == thesis_tables.TABLES[m["joint"]][m["controller"]][m["metric"]]
        assert m["ratio"] == pytest.approx(m["value"] / m["printed"])


# -- convergence verdict -------------------------------------------------------------------

def test_converged_compares_the_two_settings(rep):
    run = rep.runs[(PRESET, "afstsmc")]
    a, b = CONVERGED_PAIR

    def scaled(k):
        return dataclasses.replace(run, result=dataclasses.replace(run.result, integrals=run.result.integrals * k))

    for k, expected in ((1 + 0.5 * CONVERGED_RTOL, True), (1 + 2 * CONVERGED_RTOL, False),
                        (1 - 2 * CONVERGED_RTOL, False)):
        fake = dataclasses.replace(rep, convergence={(PRESET, "afstsmc", a): run,
                                                     (PRESET, "afstsmc", b): scaled(k)})
        assert fake.converged(PRESET, "afstsmc") is expected
    assert rep.converged(PRESET, "afstsmc") is None  # no convergence study was run


# -- the chattering measure ----------------------------------------------------------------

DT = 1e-4
T = np.arange(0.0, 1.0 + DT / 2, DT)
WINDOW = 0.01  # chatter_span's default resolution


def test_chatter_span_smooth_signals_are_zero():
    assert chatter_span(T, np.sin(T)) == 0.0
    assert chatter_span(T, 3 * np.sin(2 * np.pi * T) + 1) == 0.0
    assert chatter_span(T, T ** 2) == 0.0
    assert chatter_span(T, np.full_like(T, 2.0)) == 0.0


@pytest.mark.parametrize("end", [0.05, 0.2, 0.3, 0.75])
def test_chatter_span_of_a_square_wave(end):
    span = chatter_span(T, chattering(T, end))
    assert abs(span - end) <= WINDOW + DT  # within one window of the end of the chatter


@pytest.mark.parametrize("window", [0.005, 0.02])
def test_chatter_span_resolution_is_the_window(window):
    span = chatter_span(T, chattering(T, 0.3), window=window)
    assert abs(span - 0.3) <= window + DT


def test_chatter_span_ignores_small_ripple():
    # a ripple far below `level` times the signal's range is not chattering
    ripple = 1e-4 * np.where(np.arange(T.size) % 2 == 0, 1.0, -1.0)
    assert chatter_span(T, 10 * np.sin(T) + ripple) == 0.0


# -- the report, end to end through the CLI -------------------------------------------------

@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce") / "out"
    stdout, stderr = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
        rc = cli.main(["reproduce", PRESET, "--set", f"simulation.t_final={T_FINAL:g}",
                       "--no-convergence", "--quiet", "--out", str(out)])
    return rc, stdout.getvalue(), stderr.getvalue(), out


@pytest.mark.slow
def test_reproduce_command(report):
    rc, stdout, stderr, out = report
    assert rc == 0, stderr
    assert "Traceback" not in stderr
    m = re.search(r"(\d+) of (\d+) checked claims supported", stdout)
    assert m and int(m.group(1)) <= int(m.group(2))
    assert f"report: {out / 'report.html'}" in stdout


@pytest.mark.slow
def test_report_html_is_self_contained(report):
    *_, out = report
    html = (out / "report.html").read_text()
    assert html.startswith("<!DOCTYPE html>")
    srcs = re.findall(r"""\bsrc\s*=\s*['"]([^'"]*)['"]""", html)
    assert srcs, "the report has no images"
    assert all(s.startswith("data:image/png;base64,") for s in srcs)
    for s in srcs:
        data = base64.b64decode(s.split(",", 1)[1], validate=True)
        assert data.startswith(PNG) and len(data) > 1000
    assert not re.search(r"<(link|script|iframe|object|embed)\b", html, re.I)
    assert not re.search(r"""\bhref\s*=\s*['"](?!#)""", html)
    assert "url(" not in html


@pytest.mark.slow
def test_report_md_references_existing_pngs(report):
    *_, out = report
    md = (out / "report.md").read_text()
    refs = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md)
    assert refs
    for ref in refs:
        path = out / ref
        assert path.is_file(), ref
        assert path.suffix == ".png" and path.read_bytes().startswith(PNG)
    html = (out / "report.html").read_text()
    assert len(re.findall(r"<img\b", html)) == len(refs)


@pytest.mark.slow
def test_reproduce_writes_records_runs_and_scenarios(report):
    *_, out = report
    records = json.loads((out / "metrics.json").read_text())
    assert records
    labels = set()
    for r in records:
        assert set(RECORD_KEYS) <= set(r)
        assert r["scenario"] == PRESET
        assert r["controller"] in CONTROLLERS
        labels.add(r["label"])
    lines = (out / "metrics.csv").read_text().splitlines()
    assert lines[0].split(",") == list(RECORD_KEYS) and len(lines) == len(records) + 1
    assert sorted(p.stem for p in (out / "runs" / PRESET).glob("*.npz")) == sorted(labels)
    assert (out / "scenarios" / f"{PRESET}.toml").is_file()
    assert (out / "convergence.csv").read_text().startswith("scenario,label,setting")


@pytest.mark.slow
def test_reproduce_writes_figures(report):
    *_, out = report
    from smcarm.thesis.figures import THESIS_FIGURES, thesis_figure_name
    pngs = list((out / "figures" / PRESET).glob("*.png"))
    # every thesis figure, numbered as the thesis numbers it
    assert {p.stem for p in pngs} == {thesis_figure_name(n) for n in THESIS_FIGURES}
    for p in pngs:
        assert p.read_bytes().startswith(PNG) and p.stat().st_size > 1000
    assert not list((out / "figures").rglob("*.svg"))  # PNG by default (--format for more)


@pytest.mark.slow
def test_report_lists_every_claim(report, rep):
    *_, out = report
    md = (out / "report.md").read_text()
    for c in rep.claims:
        assert c.text in md


def test_reproduce_metrics_json_is_strict_json(tmp_path):
    short = reproduce((PRESET,), overrides=["simulation.t_final=1"], convergence=False)
    write_outputs(short, tmp_path, figures=False)

    def refuse(constant):
        raise ValueError(f"metrics.json contains {constant}")
    json.loads((tmp_path / "metrics.json").read_text(), parse_constant=refuse)


def test_reproduce_bad_preset_writes_nothing(tmp_path):
    out = tmp_path / "out"
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        rc = cli.main(["reproduce", PRESET, "no-such-preset", "--out", str(out)])
    assert rc == 2
    assert len(err.getvalue().strip().splitlines()) == 1 and "no-such-preset" in err.getvalue()
    assert not out.exists()
