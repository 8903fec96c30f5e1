"""Sweeps on real Dask clusters: the same table (byte for byte) from one worker or two,
from a local cluster or a scheduler and workers started as separate processes, with a
worker killed mid-sweep, or with the client interrupted (SIGINT) and resumed; a
diverging sample recorded as a row; the local cluster listening on the loopback only;
the worst samples written as scenarios that `smcarm run` reproduces exactly."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import smcarm
from smcarm.study.sweep_folder import metric_columns
from study_helpers import SHORT, call, one_line_error, scheduler_args

SRC = Path(smcarm.__file__).resolve().parent.parent
VARY = ["arm.masses[1]=uniform(1.2,1.8)", "friction.coulomb=uniform(4,8)",
        "disturbance.seed=choice(1, 2, 3)"]
#: Runs long enough (10 kHz, 10 s, with thesis-corrected's [sweep.set] noise disturbance:
#: about 0.13 s each) that a sweep can be stopped while it runs: at 4 s (0.05 s each
#: since the noise costs what it must) 40 runs could end before a SIGINT sent at the
#: first chunk arrived.
SLOW_RUNS = ["simulation.preset=converged", "simulation.t_final=10"]


def sweep(out, *, overrides=SHORT, samples=12, controllers=("smc", "afstsmc"), **kw):
    return smcarm.sweep("thesis-corrected", vary=VARY, samples=samples, seed=7,
                        controllers=list(controllers), overrides=list(overrides), out=out,
                        progress=False, **kw)


def env():
    out = dict(os.environ)
    out["PYTHONPATH"] = str(SRC) + os.pathsep + out.get("PYTHONPATH", "")
    out["NUMBA_NUM_THREADS"] = "1"
    return out


def wait_for(predicate, timeout: float, what: str):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return
        time.sleep(0.05)
    raise AssertionError(f"timed out waiting for {what}")


# -- one worker, two workers, chunking -----------------------------------------------------------

@pytest.mark.slow
def test_same_table_from_one_or_two_workers_and_any_chunking(client, tmp_path):
    two = sweep(tmp_path / "two", scheduler=client, chunk_size=3)
    one = sweep(tmp_path / "one", workers=1, chunk_size=5)
    a = (tmp_path / "two" / "samples.parquet").read_bytes()
    b = (tmp_path / "one" / "samples.parquet").read_bytes()
    assert a == b
    pd.testing.assert_frame_equal(one, two)
    assert len(two) == 12 * 2
    assert list(two.columns[:2]) == ["sample", "controller"]
    assert list(zip(two["sample"], two["controller"])) == sorted(zip(two["sample"],
                                                                     two["controller"]))
    assert {"arm.masses[1]", "friction.coulomb", "disturbance.seed", "status",
            "message"} <= set(two.columns)
    cols = metric_columns(two)
    assert {"IAE_1", "IAE_2", "ISE_1", "TV_1", "energy_2", "IAE_1@0.05", "TV_2@0.05"} <= set(cols)
    assert not {"host", "worker", "time", "elapsed", "pid"} & set(two.columns)
    # every controller saw the same samples
    by = {c: g[["arm.masses[1]", "friction.coulomb"]].to_numpy()
          for c, g in two.groupby("controller")}
    assert np.array_equal(by["smc"], by["afstsmc"])
    assert (two["status"] == "ok").all()
    # the chunks ran where the log says, and the table names none of it
    log = [json.loads(line) for line in (tmp_path / "two" / "sweep.log").read_text().splitlines()]
    assert len({e["pid"] for e in log if e["event"] == "chunk"}) == 2  # both workers worked


def test_local_cluster_listens_on_loopback_only(tmp_path):
    import psutil

    from smcarm.study.cluster import connect

    with connect(workers=2) as c:
        c.wait_for_workers(2)
        procs = [psutil.Process()] + psutil.Process().children(recursive=True)
        listening = [(p.pid, conn.laddr) for p in procs
                     for conn in p.net_connections(kind="inet") if conn.status == "LISTEN"]
        worker_pids = set(c.run(os.getpid).values())
        # the scheduler, both nannies and both workers listen; all on the loopback
        assert len(listening) >= 5, listening
        assert worker_pids <= {pid for pid, _ in listening}
        assert all(addr.ip in ("127.0.0.1", "::1") for _, addr in listening), listening
        table = sweep(tmp_path / "s", samples=2, controllers=["smc"], scheduler=c)
    assert len(table) == 2


# -- failures, the report, reproducing a sample ---------------------------------------------------

def test_diverging_sample_is_a_row_and_a_failure(client, tmp_path):
    out = tmp_path / "div"
    table = smcarm.sweep("thesis-corrected", vary=["disturbance.amplitude[0]=choice(0, 1e7)"],
                         samples=8, seed=1, controllers=["smc", "afstsmc"],
                         overrides=SHORT + ["disturbance.kind=constant"], out=out,
                         scheduler=client, progress=False)
    bad = table[table["disturbance.amplitude[0]"] == 1e7]
    good = table[table["disturbance.amplitude[0]"] == 0]
    assert len(bad) and len(good)
    assert (bad["status"] == "diverged").all() and (good["status"] == "ok").all()
    assert bad["message"].str.contains(r"diverged at t = [0-9.]+ s: joint 1").all()
    assert bad["IAE_1"].isna().all() and good["IAE_1"].notna().all()
    summary = pd.read_csv(out / "summary.csv")
    rate = summary[(summary["metric"] == "IAE_1")].set_index("controller")["failure_rate"]
    assert np.allclose(rate.to_numpy(), len(bad) / len(table))
    assert sorted(p.name for p in (out / "worst").glob("*failed*.toml"))
    report = (out / "report.md").read_text()
    assert "## Failures" in report and "diverged" in report


def test_lost_tracking_is_a_failure_that_keeps_its_metrics(client, tmp_path):
    """A sample whose arm falls (the physical arm under a 5 N·m torque limit) is a
    lost-tracking row: a failure in the summary and the report, its indices still in the
    table, and the share of samples at the limit a column."""
    out = tmp_path / "lost"
    table = smcarm.sweep("physical", vary=["controllers.afstsmc.torque_limit=choice(5, 1000)"],
                         samples=8, seed=1, controllers=["afstsmc"], scheduler=client,
                         overrides=SHORT + ["controllers.afstsmc.torque_limit=[1000, 1000]"],
                         out=out, progress=False)
    weak = table["controllers.afstsmc.torque_limit"] == 5
    assert weak.any() and (~weak).any()
    assert (table.loc[weak, "status"] == "lost-tracking").all()
    assert (table.loc[~weak, "status"] == "ok").all()
    assert table.loc[weak, "message"].str.startswith("lost tracking at t = ").all()
    assert table["IAE_1"].notna().all()  # the lost runs' indices are kept
    assert (table.loc[weak, "IAE_1"] > 10 * table.loc[~weak, "IAE_1"].max()).all()
    assert (table.loc[weak, "saturation_1"] > 0.5).all()
    assert (table.loc[~weak, "saturation_1"] == 0).all() and "saturation_2" in table
    summary = pd.read_csv(out / "summary.csv")
    rate = summary[summary["metric"] == "IAE_1"]["failure_rate"].to_numpy()
    assert np.allclose(rate, weak.mean())
    report = (out / "report.md").read_text()
    assert "## Failures" in report and "lost-tracking" in report


def test_report_files(client, tmp_path, capsys):
    out = tmp_path / "rep"
    table = smcarm.sweep("thesis-corrected", vary=VARY, samples=12, seed=7,
                         controllers=["smc", "afstsmc"], overrides=SHORT, out=out,
                         scheduler=client, progress=True)
    bar = capsys.readouterr().err
    assert "24/24" in bar and "run/s" in bar  # tqdm: runs done, rate
    summary = pd.read_csv(out / "summary.csv")
    assert list(summary.columns) == ["controller", "metric", "runs", "failures", "failure_rate",
                                     "median", "p10", "p90", "worst", "worst_sample"]
    iae = summary[(summary["controller"] == "smc") & (summary["metric"] == "IAE_1")].iloc[0]
    values = table.loc[table["controller"] == "smc", "IAE_1"].to_numpy()
    assert iae["median"] == pytest.approx(np.median(values), rel=1e-9)
    assert iae["p90"] == pytest.approx(np.percentile(values, 90), rel=1e-9)
    assert iae["worst"] == pytest.approx(values.max(), rel=1e-9)
    md = (out / "report.md").read_text()
    for heading in ("## What varies", "## Summary", "## Failures", "## Worst samples"):
        assert heading in md
    for name in ("box-IAE.png", "scatter-IAE.png", "box-TV.png"):
        assert (out / "figures" / name).read_bytes().startswith(b"\x89PNG")
    html = (out / "report.html").read_text()
    assert html.count("data:image/png;base64,") >= 6
    assert len(list((out / "worst").glob("*.toml"))) == 2 * 3


def test_worst_sample_reproduces_exactly_with_smcarm_run(client, tmp_path):
    out = tmp_path / "w"
    table = sweep(out, scheduler=client)
    path = sorted((out / "worst").glob("afstsmc-IAE-*.toml"))[0]
    sample = int(path.stem.rsplit("-s", 1)[1])
    row = table[(table["sample"] == sample) & (table["controller"] == "afstsmc")].iloc[0]
    run_out = tmp_path / "run"
    rc, stdout, err = call(["run", path, "--out", run_out, "--no-figures", "--quiet"])
    assert rc == 0, err
    records = json.loads((run_out / "metrics.json").read_text())
    assert len(records) > 20
    for r in records:
        col = f"{r['metric']}_{r['joint']}" + ("" if r["grid"] == "dense" else f"@{r['grid']}")
        expected = row[col]
        assert (r["value"] is None and np.isnan(expected)) or r["value"] == expected, col


def test_preset_sweeps_out_of_the_box(client, tmp_path):
    """`smcarm sweep physical`: its [sweep] table (here 2 samples, short runs)."""
    out = tmp_path / "phys"
    rc, stdout, err = call(["sweep", "physical", "--samples", 2, "--out", out,
                            *scheduler_args(client, tmp_path), *sum((["--set", s] for s in SHORT), [])])
    assert rc == 0, err
    table = pd.read_parquet(out / "samples.parquet")
    assert {"friction.viscous[0]", "friction.coulomb[1]", "mismatch.payload",
            "mismatch.mass_scale[0]", "disturbance.amplitude[1]", "disturbance.seed"} <= set(table)
    # its [sweep] table lists the thesis's laws, not the wider family the preset also has
    assert set(table["controller"]) == {"smc", "stsmc", "afsmc", "afstsmc", "afstsmc-retuned"}
    assert set(table["controller"]) < set(smcarm.scenario.load("physical").controllers)
    assert "2 samples × 5 controllers" in stdout


# -- the folder: resume, refusals ------------------------------------------------------------

def test_resume_redoes_nothing_and_refuses_another_spec(client, tmp_path):
    out = tmp_path / "r"
    args = ["sweep", "thesis-corrected", "--samples", 4, "--seed", 7, "--controller", "smc",
            *sum((["--vary", v] for v in VARY), []), *sum((["--set", s] for s in SHORT), []),
            "--out", out, *scheduler_args(client, tmp_path)]
    rc, stdout, err = call(args)
    assert rc == 0, err
    assert "sweep done: 4/4 runs" in err  # the final line when stderr is not a terminal
    chunks = {p: p.stat().st_mtime_ns for p in (out / "chunks").glob("*.parquet")}
    before = (out / "samples.parquet").read_bytes()
    rc, _, err = call(args)
    assert rc == 2 and "pass --resume" in one_line_error(err)
    rc, _, err = call(args + ["--resume"])
    assert rc == 0, err
    assert {p: p.stat().st_mtime_ns for p in (out / "chunks").glob("*.parquet")} == chunks
    assert (out / "samples.parquet").read_bytes() == before
    for change in (["--samples", 5], ["--seed", 8], ["--set", "arm.gravity=9.81"],
                   ["--vary", "friction.viscous=uniform(10, 20)"]):
        rc, _, err = call(args + ["--resume"] + change)
        line = one_line_error(err)
        assert rc == 2 and "different sweep" in line, line


@pytest.mark.slow
def test_interrupted_client_resumes_to_the_same_table(client, tmp_path):
    """SIGINT to `smcarm sweep` once the first chunk is written: exit 130, finished chunks
    kept; --resume finishes the rest; the table equals an uninterrupted sweep's."""
    reference = sweep(tmp_path / "ref", overrides=SLOW_RUNS, samples=20, scheduler=client)
    out = tmp_path / "cut"
    argv = [sys.executable, "-c", "import sys; from smcarm.cli import main; sys.exit(main())",
            "sweep", "thesis-corrected", "--samples", "20", "--seed", "7", "--controller", "smc",
            "--controller", "afstsmc", "--workers", "2", "--chunk-size", "2", "--out", str(out)]
    argv += sum((["--vary", v] for v in VARY), []) + sum((["--set", s] for s in SLOW_RUNS), [])
    proc = subprocess.Popen(argv, env=env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    try:
        wait_for(lambda: any((out / "chunks").glob("*.parquet")) or proc.poll() is not None,
                 120, "the first chunk")
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    assert "--resume" in err
    done = len(pd.read_parquet(out / "chunks")) if (out / "chunks").exists() else 0
    assert 0 < done < 40  # interrupted mid-sweep
    assert not (out / "samples.parquet").exists()
    resumed = subprocess.run(argv + ["--resume"], env=env(), capture_output=True, text=True,
                             timeout=300)
    assert resumed.returncode == 0, resumed.stderr
    assert (out / "samples.parquet").read_bytes() == (tmp_path / "ref" / "samples.parquet").read_bytes()
    pd.testing.assert_frame_equal(pd.read_parquet(out / "samples.parquet"), reference)


@pytest.mark.slow
def test_external_scheduler_and_a_killed_worker(client, tmp_path):
    """`dask scheduler` and two `dask worker` processes on 127.0.0.1; one worker killed
    (SIGKILL) mid-sweep: its chunk is rerun, and the table is the local cluster's."""
    overrides = SLOW_RUNS
    reference = sweep(tmp_path / "ref", overrides=overrides, samples=20, scheduler=client)
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    address = f"tcp://127.0.0.1:{port}"
    dask = [sys.executable, "-m", "dask"]
    procs = [subprocess.Popen(dask + ["scheduler", "--host", "127.0.0.1", "--port", str(port),
                                      "--no-dashboard"], env=env(),
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        for _ in range(2):
            procs.append(subprocess.Popen(
                dask + ["worker", address, "--nthreads", "1", "--nworkers", "1", "--host",
                        "127.0.0.1", "--no-dashboard"], env=env(),
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        from distributed import Client
        wait_for(lambda: _listening(port), 60, "the scheduler")
        with Client(address, timeout="30s") as probe:
            probe.wait_for_workers(2, timeout=120)
        out = tmp_path / "ext"
        box = {}
        runner = threading.Thread(target=lambda: box.setdefault("table", sweep(
            out, overrides=overrides, samples=20, scheduler=address, chunk_size=2,
            plain_tcp=True)))
        runner.start()
        log = out / "sweep.log"
        wait_for(lambda: log.exists() and '"event": "chunk"' in log.read_text(), 180,
                 "the first chunk")
        first = next(json.loads(line) for line in log.read_text().splitlines()
                     if '"event": "chunk"' in line)
        written = len(list((out / "chunks").glob("*.parquet")))
        os.kill(first["pid"], signal.SIGKILL)  # a worker process, busy with its next chunk
        runner.join(timeout=300)
        assert not runner.is_alive()
        assert written < 20  # chunks were left when the worker died
        pids = {json.loads(line)["pid"] for line in log.read_text().splitlines()
                if '"event": "chunk"' in line}
        assert len(pids) >= 2
        assert (out / "samples.parquet").read_bytes() == (tmp_path / "ref" / "samples.parquet").read_bytes()
        pd.testing.assert_frame_equal(box["table"], reference)
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()


def _listening(port: int) -> bool:
    with socket.socket() as s:
        return s.connect_ex(("127.0.0.1", port)) == 0


@pytest.mark.slow
def test_tls_scheduler_with_a_tls_config(client, tmp_path):
    """A scheduler and a worker speaking TLS only; the sweep connects with --tls-config;
    plain tcp:// to the same port is refused by the scheduler."""
    import shutil
    if shutil.which("openssl") is None:
        pytest.skip("openssl is needed to make a test certificate")
    cert, key = tmp_path / "cert.pem", tmp_path / "key.pem"
    subprocess.run(["openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout", key,
                    "-out", cert, "-days", "1", "-subj", "/CN=localhost", "-addext",
                    "subjectAltName=IP:127.0.0.1,DNS:localhost"], check=True,
                   capture_output=True)
    config = tmp_path / "tls.toml"
    config.write_text(f'ca_file = "{cert.name}"\ncert = "{cert.name}"\nkey = "{key.name}"\n')
    tls = ["--tls-ca-file", str(cert), "--tls-cert", str(cert), "--tls-key", str(key)]
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    address = f"tls://127.0.0.1:{port}"
    dask = [sys.executable, "-m", "dask"]
    procs = [subprocess.Popen(dask + ["scheduler", "--host", "tls://127.0.0.1", "--port",
                                      str(port), "--no-dashboard", *tls], env=env(),
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        wait_for(lambda: _listening(port), 60, "the scheduler")
        procs.append(subprocess.Popen(dask + ["worker", address, "--nthreads", "1", "--host",
                                              "127.0.0.1", "--no-dashboard", *tls], env=env(),
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        out = tmp_path / "tls-out"
        rc, stdout, err = call(["sweep", "thesis-corrected", "--samples", 4, "--seed", 7,
                                "--controller", "smc", *sum((["--vary", v] for v in VARY), []),
                                *sum((["--set", s] for s in SHORT), []), "--out", out,
                                "--scheduler", address, "--tls-config", config, "--quiet"])
        assert rc == 0, err
        reference = sweep(tmp_path / "ref", samples=4, controllers=["smc"], scheduler=client)
        pd.testing.assert_frame_equal(pd.read_parquet(out / "samples.parquet"), reference)
        rc, _, err = call(["sweep", "thesis-corrected", "--vary", VARY[0], "--samples", 2,
                           "--out", tmp_path / "plain", "--plain-tcp", "--scheduler",
                           f"tcp://127.0.0.1:{port}"])
        assert rc == 2 and "cannot connect" in one_line_error(err)
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()
