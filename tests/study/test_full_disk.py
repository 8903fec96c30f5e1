"""A tune or sweep whose disk fills up: one line naming what is kept, the study intact, and
``--resume`` finishing it once there is room again. The disk is a small tmpfs mounted
for the test (which needs the rights to mount one: root, as on CI's machine)."""

from __future__ import annotations

import os
import shutil
import subprocess

import pandas as pd
import pytest

from cli_helpers import call, one_line_error

TRIALS = 60
TUNE = ["tune", "physical", "--controller", "smc", "--trials", TRIALS, "--workers", 1,
        "--seed", 1, "--quiet", "--set", "simulation.t_final=1"]


def _mount(where, size: str):
    return subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(where)],
                          capture_output=True, text=True)


@pytest.fixture
def small_disk(tmp_path):
    """A 160 KiB tmpfs: room for a new study and a few dozen trials or runs, not for all."""
    disk = tmp_path / "disk"
    disk.mkdir()
    if os.geteuid() != 0 or shutil.which("mount") is None:
        pytest.skip("mounting a tmpfs needs root")
    done = _mount(disk, "160k")
    if done.returncode:
        pytest.skip(f"cannot mount a tmpfs here: {done.stderr.strip()}")
    try:
        yield disk
    finally:
        # lazily: this process's Optuna storage may still hold the study's database open
        subprocess.run(["umount", "--lazy", str(disk)], check=True)


def _completed(out) -> pd.DataFrame:
    table = pd.read_csv(out / "trials.csv")
    return table[table["state"] == "COMPLETE"].sort_values("number").reset_index(drop=True)


def test_a_full_disk_ends_a_tune_in_one_line_and_resume_finishes_it(small_disk, tmp_path):
    out = small_disk / "study"
    rc, _, err = call([*TUNE, "--out", out])
    assert rc == 2, err
    line = one_line_error(err)
    assert f"the disk holding {out} is full" in line, line
    assert "--resume" in line, line
    kept = int(line.split("its ")[1].split(" finished")[0])
    assert 0 < kept < TRIALS, line  # the disk filled during the study, not before it

    # room again: the same command with --resume completes the study it kept
    subprocess.run(["mount", "-o", "remount,size=20m", str(small_disk)], check=True)
    rc, _, err = call([*TUNE, "--out", out, "--resume"])
    assert rc == 0, err
    resumed = _completed(out)
    assert len(resumed) == TRIALS

    # the trials finished before the disk filled are those of an undisturbed study
    # (one worker: the seeded sampler proposes the same points in the same order)
    rc, _, err = call([*TUNE, "--out", tmp_path / "undisturbed"])
    assert rc == 0, err
    undisturbed = _completed(tmp_path / "undisturbed")
    gains = [c for c in undisturbed.columns if "[" in c]
    assert gains, undisturbed.columns
    pd.testing.assert_frame_equal(resumed.loc[:kept - 1, ["number", "value", *gains]],
                                  undisturbed.loc[:kept - 1, ["number", "value", *gains]])


SWEEP = ["sweep", "physical", "--controller", "smc", "--samples", 40, "--chunk-size", 4,
         "--workers", 1, "--seed", 1, "--quiet", "--set", "simulation.t_final=1"]


def test_a_full_disk_ends_a_sweep_in_one_line_and_resume_gives_the_undisturbed_table(
        small_disk, tmp_path):
    out = small_disk / "sweep"
    rc, _, err = call([*SWEEP, "--out", out])
    assert rc == 2, err
    line = one_line_error(err)
    assert f"the disk holding {out} is full" in line, line
    kept = int(line.split("its ")[1].split(" finished")[0])
    assert 0 < kept < 40, line

    subprocess.run(["mount", "-o", "remount,size=20m", str(small_disk)], check=True)
    rc, _, err = call([*SWEEP, "--out", out, "--resume"])
    assert rc == 0, err
    rc, _, err = call([*SWEEP, "--out", tmp_path / "undisturbed"])
    assert rc == 0, err
    pd.testing.assert_frame_equal(pd.read_parquet(out / "samples.parquet"),
                                  pd.read_parquet(tmp_path / "undisturbed" / "samples.parquet"))
