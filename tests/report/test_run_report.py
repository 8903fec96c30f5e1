"""The report of `smcarm run` / `smcarm compare` for a scenario: the results table on
stdout, the per-joint tables (controllers as rows, indices as columns, every number
read from the metric records), the figures it lists, for any number of joints."""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from smcarm.experiment import run_scenario
from smcarm.report import run_report
from smcarm.report.document import fmt
from smcarm.scenario import load

ROOT = Path(__file__).resolve().parents[2]

T = 1.0


@pytest.fixture(scope="module")
def scenario():
    return load("thesis-corrected", [f"simulation.t_final={T:g}", "metrics.transient=0.5"])


@pytest.fixture(scope="module")
def runs(scenario):
    return run_scenario(scenario)


def test_results_text_names_columns_joints_and_units(scenario, runs):
    text = run_report.results_text(scenario, runs)
    head, cols, *rows = text.splitlines()[:3] + text.splitlines()[3:]
    assert "4 runs over 0–1 s" in head and "joints 1–2" in head
    assert "TV = total variation of tau" in text and "(N·m)" in text and "(Hz)" in text
    assert "max|e| after 0.5 s (rad)" in text
    table = text.splitlines()
    start = next(i for i, x in enumerate(table) if x.startswith("controller"))
    body = [x.split() for x in table[start + 1:]]
    assert [r[0] for r in body if r[1] == "1"] == list(scenario.controllers)
    for run, (first, second) in zip(runs, zip(body[::2], body[1::2])):
        iae1, iae2 = run.result.metric("IAE", 1), run.result.metric("IAE", 2)
        assert first[3] == fmt(iae1) and second[1] == fmt(iae2)
        assert first[6] == fmt(run.result.metric("TV", 1))


def test_failed_run_shows_its_message(scenario, runs):
    bad = dataclasses.replace(runs[0], result=dataclasses.replace(
        runs[0].result, status="diverged", message="diverged at t = 0.3 s: joint 2"))
    text = run_report.results_text(scenario, [bad, *runs[1:]])
    (line,) = [x for x in text.splitlines() if x.startswith("smc ")]
    assert "diverged" in line and line.endswith("diverged at t = 0.3 s: joint 2")


def test_lost_run_keeps_its_indices_and_saturation_shows_in_percent(scenario, runs, tmp_path):
    """A lost-tracking run: its rows of indices, its message below them, its share of
    samples at the torque limit as sat %, one warning line; the same in the report."""
    r = runs[0].result
    k0 = np.searchsorted(r.t, scenario.metrics.transient)
    tau = r.tau.copy()
    half = (r.t.size - k0) // 2
    tau[k0:, 0] = 0.0
    tau[k0:k0 + half, 0] = 9.0  # half the late samples at the limit
    q = r.q.copy()
    q[-1, 1] = r.qd[-1, 1] + 1.5
    lost = dataclasses.replace(runs[0], result=dataclasses.replace(
        r, tau=tau, q=q, torque_limit=(9.0, 1e6)))
    assert lost.result.status == "lost-tracking"  # judged as the Run is made
    text = run_report.results_text(scenario, [lost, *runs[1:]])
    lines = text.splitlines()
    i = next(i for i, x in enumerate(lines) if x.startswith("smc "))
    first, second, why = lines[i].split(), lines[i + 1].split(), lines[i + 2].strip()
    assert first[2] == "lost-tracking" and first[3] == fmt(lost.result.metric("IAE", 1))
    sat = lost.result.saturation(scenario.metrics.transient)
    assert first[-1] == fmt(100 * sat[0]) and second[-1] == "0"
    assert why.startswith("lost tracking at t = 1 s: |e| of joint 2 (joint2) reached 1.5 rad")
    assert lines[-1].startswith("warning: smc: torque at its limit") and "(joint 1 50 %)" in lines[-1]
    other = next(x for x in lines if x.startswith("stsmc "))
    assert other.split()[-1] == "–"
    md = run_report.build(scenario, [lost, *runs[1:]], {}, tmp_path, command="compare").markdown()
    assert "| smc [lost-tracking] |" in md and "Warning: smc: torque at its limit" in md


def test_report_has_one_table_per_joint_with_controllers_as_rows(scenario, runs, tmp_path):
    doc = run_report.build(scenario, runs, {}, tmp_path, command="compare")
    md = doc.markdown()
    assert md.startswith("# smcarm compare: thesis-corrected")
    assert "**Contents**" in md and "(#joint-1)" in md and "(#joint-2)" in md
    tables = [b[1] for b in doc.blocks if b[0] == "table"]
    per_joint = [t for t in tables if t.caption.startswith("Joint ")]
    assert len(per_joint) == 2
    for j, t in enumerate(per_joint, 1):
        assert t.headers[0] == "controller"
        assert [h.split(" (")[0] for h in t.headers[1:]] == [c[2] for c in run_report.COLUMNS]
        assert "TV (N·m)" in t.headers and "chatter f (Hz)" in t.headers
        assert [row[0] for row in t.rows] == [r.label for r in runs]
        for row, run in zip(t.rows, runs):
            recs = {(r["metric"], r["joint"], r["grid"]): r["value"] for r in run.records()}
            assert recs[("IAE", j, "dense")] == run.result.metric("IAE", j)
            # the chatter columns: the chattering peak (docs/guide/metrics.md#chatter)
            freq, amp = run.result.chatter(scenario.metrics.transient)
            recs[("chatter_frequency", j, "dense")] = freq[j - 1]
            recs[("chatter_amplitude", j, "dense")] = amp[j - 1]
            for (m, g, _, _), cell in zip(run_report.COLUMNS, row[1:]):
                if m == "saturation":  # no torque limit: no record, an empty cell
                    assert (m, j, g) not in recs and cell is None
                    continue
                want = recs[(m, j, g)]
                assert cell == want or (np.isnan(cell) and np.isnan(want)), (m, j)
    # the thesis's errata are pointed at in the project's own docs, and every document
    # the report cites is a page of them
    cited = set(re.findall(r"[\w./-]+\.md\b", md))
    assert "docs/thesis.md" in cited
    assert all(path.startswith("docs/") and (ROOT / path).is_file() for path in cited), cited


def test_report_lists_the_figures_with_captions(scenario, runs, tmp_path):
    folder = tmp_path / "figures"
    folder.mkdir()
    written = {}
    for name in ("tracking", "torque", "membership_functions"):
        (folder / f"{name}.png").write_bytes(b"\x89PNG\r\n\x1a\n" + b"0" * 100)
        written[folder / name] = [folder / f"{name}.png"]
    doc = run_report.build(scenario, runs, written, tmp_path, command="run")
    figs = [b[1] for b in doc.blocks if b[0] == "fig"]
    assert [f.path.as_posix() for f in figs] == [f"figures/{n}.png" for n in
                                                 ("tracking", "torque", "membership_functions")]
    assert figs[0].caption.startswith("tracking: Position q of each controller")
    html = doc.html(tmp_path)
    assert html.count("<figure>") == 3 and "<div class='figs'>" in html
    assert "<figcaption>" in html


def test_figure_jobs_name_files_for_what_they_show(scenario, runs, tmp_path):
    jobs = run_report.figure_jobs(scenario, runs, tmp_path, {})
    names = [j.stem.name for j in jobs]
    # thesis-corrected's four laws slide (the phase portrait); two adapt fuzzy weights
    # (the thesis's Lyapunov function)
    assert names == ["tracking", "error", "torque", "friction_estimate", "sliding_surface",
                     "membership_functions", "phase_portrait", "lyapunov"]
    assert all(j.formats == ("png",) for j in jobs)
    # a fuzzy basis reaches the workers as plain arrays, not as a kernel-backed object
    (member,) = [j for j in jobs if j.draw == "membership_functions"]
    assert type(member.kwargs["basis"]).__name__ == "Memberships"


def test_any_number_of_joints(tmp_path):
    """The table and the report loop over the joints the results have (7 here)."""
    n = 7
    recs = [{"scenario": "seven", "controller": "smc", "label": "smc", "setting": "s",
             "joint": j, "metric": m, "grid": "dense", "value": float(j)}
            for j in range(1, n + 1) for m, _, _, _ in run_report.COLUMNS]
    result = SimpleNamespace(ok=True, completed=True, status="ok", message="completed", n_joints=n,
                             saturation=lambda transient: np.full(n, 0.5),
                             settings={"mode": "sampled", "rate": 1000.0, "substeps": 1,
                                       "method": "rk4", "output_every": 1},
                             stats={"steps": 10, "evaluations": 40})
    run = SimpleNamespace(label="smc", controller="smc", result=result, reused=False,
                          records=lambda: recs)
    sc = SimpleNamespace(name="seven", t_final=1.0, motors=None,
                         metrics=SimpleNamespace(transient=0.5, grid=0.05),
                         description="", source="seven.toml", setting_name="s",
                         controllers={"smc": object()})
    text = run_report.results_text(sc, [run])
    assert "joints 1–7" in text
    assert "(joint 1 50 %, joint 2 50 %, joint 3 50 %, joint 4 50 %, joint 5 50 %, joint 6 50 %, " \
        "joint 7 50 %)" in text.splitlines()[-1]
    rows = [x.split() for x in text.splitlines() if re.match(r"^(smc)?\s+\d\s", x)]
    assert [r[1] if r[0] == "smc" else r[0] for r in rows] == [str(j) for j in range(1, n + 1)]
    doc = run_report.build(sc, [run], {}, tmp_path, command="compare")
    captions = [b[1].caption for b in doc.blocks if b[0] == "table"]
    assert [c.split(":")[0] for c in captions if c.startswith("Joint")] == \
        [f"Joint {j}" for j in range(1, n + 1)]


def test_chatter_columns_show_a_dash_for_a_smooth_torque(scenario, runs):
    """A smooth torque's band peak (the records' chatter_frequency) is the band's lower
    edge; the tables show no chattering peak for it."""
    run = runs[0]
    t = run.result.t
    smooth = np.column_stack([40 * np.sin(2 * np.pi * t), 5 * np.cos(2 * np.pi * t)])
    calm = dataclasses.replace(run, result=dataclasses.replace(run.result, tau=smooth))
    recs = {(r["metric"], r["joint"], r["grid"]): r["value"] for r in calm.records()}
    assert recs[("chatter_frequency", 1, "dense")] < 12.0  # the band's lowest bin
    shown = run_report._records(calm)
    assert np.isnan(shown[("chatter_frequency", 1, "dense")])
    assert np.isnan(shown[("chatter_amplitude", 2, "dense")])
    text = run_report.results_text(scenario, [calm])
    row = next(x.split() for x in text.splitlines() if x.startswith(run.label + " "))
    assert row[-2:] == ["–", "–"]
