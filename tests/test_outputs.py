"""Outputs that never fail late: the output folder is checked, locked and keyed before
any simulation; memory is bounded whatever the horizon; an interrupted command
continues where it stopped, reusing finished runs by their key, never by file name."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time

import numpy as np
import pytest

from smcarm import experiment, output_folder
from smcarm.scenario import load
from test_cli import SMC_ONLY, call, one_line_error, scenario_file

TWO = SMC_ONLY.replace('name = "smc-only"', 'name = "two"') + """
[controllers.stsmc]
preset = "table-5.4"
"""
OTHER = TWO.replace('name = "two"', 'name = "other"').replace("viscous = [15.0, 15.0]",
                                                              "viscous = [10.0, 10.0]")


def refused(argv) -> str:
    rc, stdout, err = call(argv)
    assert rc == 2, (stdout, err)
    assert stdout == ""
    line = one_line_error(err)
    assert line.startswith("smcarm: error: ")
    return line


# -- the folder is checked before anything runs ----------------------------------------------

def test_out_under_a_file_is_refused_before_any_simulation(tmp_path, no_simulation):
    f = tmp_path / "file"
    f.write_text("x")
    line = refused(["run", scenario_file(tmp_path), "--out", f / "sub" / "out"])
    assert f"is under {f}, which is a file" in line
    line = refused(["compare", scenario_file(tmp_path), "--out", f])
    assert "is a file, not a folder" in line
    assert f.read_text() == "x"


def test_folder_that_cannot_be_created_or_written_is_refused(tmp_path, no_simulation):
    # /proc refuses new entries even to root
    line = refused(["run", scenario_file(tmp_path), "--out", "/proc/self/smcarm-out"])
    assert "cannot create the folder" in line
    # /proc/self holds files smcarm did not write: refused before anything is tried
    line = refused(["run", scenario_file(tmp_path), "--out", "/proc/self"])
    assert "already holds files smcarm did not write" in line


def test_empty_folder_that_cannot_be_written_is_refused(tmp_path, no_simulation, monkeypatch):
    out = tmp_path / "out"
    out.mkdir()

    def refuse(self, data):
        raise PermissionError(13, "Permission denied")
    monkeypatch.setattr(type(out), "write_bytes", refuse)
    line = refused(["run", scenario_file(tmp_path), "--out", out])
    assert "cannot write into the folder (Permission denied)" in line


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_read_only_folder_is_refused(tmp_path, no_simulation):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        assert "cannot write" in refused(["run", scenario_file(tmp_path), "--out", ro])
    finally:
        ro.chmod(0o700)


def test_check_folder_creates_it(tmp_path):
    assert output_folder.check_folder(tmp_path / "a" / "b") == tmp_path / "a" / "b"
    assert (tmp_path / "a" / "b").is_dir()
    assert list((tmp_path / "a" / "b").iterdir()) == []  # the probe is gone


# -- memory bound --------------------------------------------------------------------------

def test_huge_horizon_is_refused_at_once(tmp_path, no_simulation):
    out = tmp_path / "out"
    start = time.perf_counter()
    line = refused(["run", "physical", "--set", "simulation.t_final=1e12", "--out", out])
    assert time.perf_counter() - start < 1.0
    assert "simulation.t_final" in line
    assert not out.exists()


def test_explicit_output_spacing_over_the_budget_names_the_field(tmp_path, no_simulation):
    line = refused(["run", "physical", "--set", "simulation.t_final=100",
                    "--set", "simulation.output_every=1", "--out", tmp_path / "o"])
    assert "simulation.output_every" in line and "200,000" in line
    line = refused(["run", "physical", "--set", "simulation.preset=ode45",
                    "--set", "simulation.t_final=1000", "--set", "simulation.output_dt=1e-3",
                    "--out", tmp_path / "o"])
    assert "simulation.output_dt" in line
    assert not (tmp_path / "o").exists()


def test_long_runs_are_decimated_to_the_row_budget_and_say_so(tmp_path, monkeypatch):
    monkeypatch.setattr(experiment, "MAX_ROWS", 500)
    out = tmp_path / "out"
    rc, _, err = call(["run", scenario_file(tmp_path), "--no-figures", "--out", out])
    assert rc == 0, err
    # 1 s at 10 kHz, output every 10th sample: 1001 rows > 500; the smallest multiple of
    # 10 that divides the 10 000 samples, keeps <= 500 rows and the 0.05 s grid (500
    # samples) is 50: 201 rows
    note = [x for x in err.splitlines() if x.startswith("smcarm: note:")]
    assert len(note) == 1 and "output_every = 50" in note[0] and "1,001 output rows" in note[0]
    with np.load(out / "runs" / "smc.npz") as data:
        assert data["t"].size == 201
        assert json.loads(str(data["meta"]))["settings"]["output_every"] == 50
    records = json.loads((out / "metrics.json").read_text())
    assert {r["grid"] for r in records} == {"dense", "0.05"}


def test_plan_decimates_continuous_runs():
    sc = load("physical", ["simulation.preset=ode45", "simulation.t_final=1000"])
    job = experiment.plan(sc, "smc")
    assert job.settings.output_dt == 0.01  # 1000 s / 199 999 rounded up to 1, 2, 5 × 10^k
    assert "output_dt" in job.note and "100,001 rows" in job.note
    assert round(1000 / job.settings.output_dt) + 1 <= experiment.MAX_ROWS
    small = experiment.plan(load("physical", ["simulation.preset=ode45"]), "smc")
    assert small.note is None and small.settings == small.scenario.settings


# -- identity: one scenario per folder ------------------------------------------------------

def test_folder_of_another_scenario_is_refused_unless_overwrite(tmp_path, no_simulation,
                                                                 monkeypatch):
    out = tmp_path / "out"
    out.mkdir()
    (out / output_folder.MANIFEST).write_text(json.dumps({"command": "run", "scenario": "other",
                                                  "key": "0" * 32}))
    (out / "metrics.json").write_text("[]")
    line = refused(["compare", scenario_file(tmp_path, TWO, "two"), "--out", out])
    assert "holds the results of smcarm run other" in line and "--overwrite" in line
    assert (out / "metrics.json").read_text() == "[]"  # untouched
    monkeypatch.undo()
    (out / "mine.txt").write_text("not smcarm's")
    rc, _, err = call(["compare", scenario_file(tmp_path, TWO, "two"), "--out", out,
                       "--overwrite", "--quiet", "--no-figures"])
    assert rc == 0, err
    assert json.loads((out / output_folder.MANIFEST).read_text())["scenario"] == "two"
    assert (out / "mine.txt").read_text() == "not smcarm's"  # only smcarm's files replaced


def test_two_scenarios_into_one_folder_never_mix(tmp_path):
    out = tmp_path / "out"
    a, b = scenario_file(tmp_path, TWO, "two"), scenario_file(tmp_path, OTHER, "other")
    rc, _, err = call(["compare", a, "--out", out, "--quiet", "--no-figures"])
    assert rc == 0, err
    refused(["compare", b, "--out", out])
    records = json.loads((out / "metrics.json").read_text())
    assert {r["scenario"] for r in records} == {"two"}


def test_the_same_folder_at_the_same_time(tmp_path):
    """Two processes, two scenarios, one --out: one runs, the other is refused (in use or
    another scenario's), and the folder holds one scenario's files only."""
    out = tmp_path / "out"
    files = [scenario_file(tmp_path, TWO, "two"), scenario_file(tmp_path, OTHER, "other")]
    procs = [subprocess.Popen([sys.executable, "-m", "smcarm", "compare", str(f), "--out",
                               str(out), "--quiet", "--no-figures"], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for f in files]
    results = [(p.wait(timeout=300), *p.communicate()) for p in procs]
    codes = sorted(r[0] for r in results)
    assert codes == [0, 2], results
    (loser,) = [r for r in results if r[0] == 2]
    assert loser[2].startswith("smcarm: error: ") and len(loser[2].strip().splitlines()) == 1
    assert "in use by another smcarm command" in loser[2] or "holds the results" in loser[2]
    winner = json.loads((out / output_folder.MANIFEST).read_text())["scenario"]
    assert {r["scenario"] for r in json.loads((out / "metrics.json").read_text())} == {winner}
    for path in (out / "runs").glob("*.npz"):
        with np.load(path) as data:
            key = json.loads(str(data["meta"]))["key"]
        sc = load(str(tmp_path / f"{winner}.toml"))
        job = experiment.plan(sc, path.stem)
        assert key == job.key, path


# -- the lock ----------------------------------------------------------------------------------

def test_locked_folder_is_refused(tmp_path, no_simulation):
    out = tmp_path / "out"
    out.mkdir()
    fd = output_folder.acquire_lock(out)
    try:
        line = refused(["run", scenario_file(tmp_path), "--out", out])
        assert f"is in use by another smcarm command (PID {os.getpid()})" in line
    finally:
        output_folder.release_lock(fd)


def test_folder_locked_by_another_process_is_refused(tmp_path, monkeypatch):
    out = tmp_path / "out"
    out.mkdir()
    holder = subprocess.Popen(
        [sys.executable, "-c", "import sys, time; from smcarm import output_folder; "
         f"output_folder.acquire_lock(__import__('pathlib').Path({str(out)!r})); print('locked', "
         "flush=True); time.sleep(60)"], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        monkeypatch.setattr(experiment, "run_job", None)  # nothing may run
        line = refused(["run", scenario_file(tmp_path), "--out", out])
        assert f"(PID {holder.pid})" in line
    finally:
        holder.kill()
        holder.wait()
        monkeypatch.undo()
    # the holder died: its lock is free again
    rc, _, err = call(["run", scenario_file(tmp_path), "--out", out, "--quiet", "--no-figures"])
    assert rc == 0, err


def test_stale_lock_of_a_dead_process_is_taken_over(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    (out / output_folder.LOCK).write_text(f"{dead.pid}\n")
    rc, _, err = call(["run", scenario_file(tmp_path), "--out", out, "--quiet", "--no-figures"])
    assert rc == 0, err
    assert (out / output_folder.LOCK).read_text() == ""  # released at the end


# -- resume: finished runs are reused by their key ---------------------------------------

def interrupt_after_first(monkeypatch, first):
    original = experiment.run_job

    def run_job(job):
        if job.label != first:
            raise KeyboardInterrupt
        return original(job)
    monkeypatch.setattr(experiment, "run_job", run_job)


def test_rerun_after_interrupt_reuses_finished_runs_and_gives_the_same_result(tmp_path,
                                                                              monkeypatch):
    sc_file = scenario_file(tmp_path, TWO, "two")
    out, fresh = tmp_path / "out", tmp_path / "fresh"
    interrupt_after_first(monkeypatch, "smc")
    rc, _, err = call(["compare", sc_file, "--out", out, "--quiet", "--no-figures"])
    assert rc == 130
    assert one_line_error(err).startswith("smcarm: interrupted; the 1 finished run is kept")
    kept = out / "runs" / "smc.npz"
    before = kept.stat()
    monkeypatch.undo()
    rc, stdout, err = call(["compare", sc_file, "--out", out, "--no-figures"])
    assert rc == 0, err
    assert "smc (converged): ok (reused from the output folder)" in err
    after = kept.stat()
    assert (after.st_ino, after.st_mtime_ns) == (before.st_ino, before.st_mtime_ns)
    rc, _, err = call(["compare", sc_file, "--out", fresh, "--quiet", "--no-figures"])
    assert rc == 0, err
    assert (json.loads((out / "metrics.json").read_text())
            == json.loads((fresh / "metrics.json").read_text()))


def test_reuse_is_keyed_on_the_run_not_the_file_name(tmp_path):
    a, b = scenario_file(tmp_path, TWO, "two"), scenario_file(tmp_path, OTHER, "other")
    oa, ob = tmp_path / "a", tmp_path / "b"
    for f, o in ((a, oa), (b, ob)):
        rc, _, err = call(["compare", f, "--out", o, "--quiet", "--no-figures"])
        assert rc == 0, err
    # another scenario's run file under the same name is not reused
    for name in ("smc.npz", "smc.metrics.json"):
        (oa / "runs" / name).write_bytes((ob / "runs" / name).read_bytes())
    rc, _, err = call(["compare", a, "--out", oa, "--no-figures"])
    assert rc == 0, err
    assert "smc (converged): ok\n" in err + "\n" and "stsmc (converged): ok (reused" in err
    with np.load(oa / "runs" / "smc.npz") as data:
        assert json.loads(str(data["meta"]))["key"] == experiment.plan(load(str(a)), "smc").key
    # a changed gain changes that run's key only: the folder is the same scenario's
    rc, _, err = call(["compare", a, "--set", "controllers.smc.K=[40,40]", "--out", oa,
                       "--no-figures"])
    assert rc == 0, err
    assert "smc (converged): ok\n" in err + "\n" and "stsmc (converged): ok (reused" in err


def test_a_run_file_without_its_metrics_is_not_reused(tmp_path):
    a = scenario_file(tmp_path, TWO, "two")
    out = tmp_path / "out"
    assert call(["compare", a, "--out", out, "--quiet", "--no-figures"])[0] == 0
    (out / "runs" / "smc.metrics.json").unlink()
    rc, _, err = call(["compare", a, "--out", out, "--no-figures"])
    assert rc == 0 and "smc (converged): ok\n" in err + "\n"


def test_reproduce_continues_after_an_interrupt(tmp_path, monkeypatch):
    args = ["reproduce", "thesis-corrected", "--set", "simulation.t_final=1", "--no-convergence",
            "--no-figures", "--quiet"]
    out, fresh = tmp_path / "out", tmp_path / "fresh"
    interrupt_after_first(monkeypatch, "smc")  # the first job: it runs, the others raise
    rc, _, err = call([*args, "--out", out])
    assert rc == 130
    assert one_line_error(err).startswith("smcarm: interrupted; the 1 finished run is kept")
    kept = out / "runs" / "thesis-corrected" / "smc.npz"
    before = kept.stat()
    monkeypatch.undo()
    rc, _, err = call([*args, "--out", out])
    assert rc == 0, err
    after = kept.stat()
    assert (after.st_ino, after.st_mtime_ns) == (before.st_ino, before.st_mtime_ns)
    assert call([*args, "--out", fresh])[0] == 0
    for name in ("metrics.json", "convergence.csv"):
        assert (out / name).read_text() == (fresh / name).read_text()
    # the report's claims are decided from the same numbers
    claims = [x for x in (out / "report.md").read_text().splitlines() if "supported" in x]
    assert claims == [x for x in (fresh / "report.md").read_text().splitlines()
                      if "supported" in x]


def test_interrupt_while_the_figures_are_written_keeps_every_run(tmp_path, monkeypatch):
    from smcarm.report import writer

    def interrupted(self, jobs, progress=None):
        raise KeyboardInterrupt
    monkeypatch.setattr(writer.FigureWriter, "write", interrupted)
    out = tmp_path / "out"
    rc, _, err = call(["compare", scenario_file(tmp_path, TWO, "two"), "--quiet", "--out", out])
    assert rc == 130
    assert one_line_error(err).startswith("smcarm: interrupted; the 2 finished runs are kept")
    assert sorted(p.name for p in (out / "runs").glob("*.npz")) == ["smc.npz", "stsmc.npz"]


def test_figures_that_cannot_be_drawn_leave_the_runs_and_the_report(tmp_path, monkeypatch):
    from smcarm.report import writer

    def broken(self, jobs, progress=None):
        raise RuntimeError("no display for you")
    monkeypatch.setattr(writer.FigureWriter, "write", broken)
    out = tmp_path / "out"
    rc, _, err = call(["compare", scenario_file(tmp_path, TWO, "two"), "--quiet", "--out", out])
    assert rc == 0, err
    line = one_line_error(err)
    assert line.startswith("smcarm: warning: the figures could not be drawn (RuntimeError")
    assert (out / "report.html").is_file() and (out / "metrics.json").is_file()
    assert "<img" not in (out / "report.html").read_text()
