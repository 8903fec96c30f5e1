"""Ctrl-C during a sweep or a tune: exit 130, one line saying what is kept, no worker
traceback; the folder resumes."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SHORT = ["--set", "simulation.preset=hardware-1k", "--set", "simulation.t_final=2"]


def _interrupt(argv, ready) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src") + os.pathsep + os.environ.get("PYTHONPATH", ""))
    p = subprocess.Popen([sys.executable, "-m", "smcarm", *argv], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, env=env)
    end = time.monotonic() + 300
    while not ready() and time.monotonic() < end and p.poll() is None:
        time.sleep(0.1)
    assert p.poll() is None, "the command ended before it could be interrupted"
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=120)
    return subprocess.CompletedProcess(p.args, p.returncode, out, err)


@pytest.mark.slow
def test_ctrl_c_during_a_sweep_is_one_line_and_resumes(tmp_path):
    out = tmp_path / "sweep"
    log = out / "sweep.log"
    argv = ["sweep", "physical", "--samples", "60", "--workers", "2", "--out", str(out), *SHORT]
    done = _interrupt(argv, lambda: log.exists() and '"event": "chunk"' in log.read_text())
    assert done.returncode == 130, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in done.stderr, done.stderr
    assert lines[0].startswith("smcarm: interrupted; finished chunks are kept in")
    again = subprocess.run([sys.executable, "-m", "smcarm", *argv, "--resume", "--quiet"],
                           capture_output=True, text=True, timeout=600,
                           env=dict(os.environ, PYTHONPATH=str(ROOT / "src")))
    assert again.returncode == 0, again.stderr
    assert (out / "samples.parquet").is_file()


@pytest.mark.slow
def test_ctrl_c_during_a_tune_is_one_line(tmp_path):
    out = tmp_path / "tune"
    db = out / "study.db"
    argv = ["tune", "physical", "--controller", "smc", "--trials", "300", "--workers", "2",
            "--out", str(out), *SHORT]
    started = []

    def ready():
        if db.exists() and db.stat().st_size > 0:
            started.append(time.monotonic())
        return bool(started) and time.monotonic() - started[0] > 3.0

    done = _interrupt(argv, ready)
    assert done.returncode == 130, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in done.stderr, done.stderr
    assert lines[0].startswith("smcarm: interrupted; the study is kept in")
