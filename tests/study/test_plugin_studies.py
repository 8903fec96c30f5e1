"""A plugin controller in sweeps and tunes: on the local cluster's workers, on external
workers started elsewhere (another working directory, no plugin on their path), and
through the command line. The plugin is the built-in SMC written against the public
interface (examples/plugins/smc_plugin.py), so every row must equal the built-in's."""

from __future__ import annotations

import pandas as pd
import pytest
from cluster_helpers import ROOT, external_cluster
from study_helpers import SHORT, call

import smcarm
from smcarm import plugins

SMC_PLUGIN = ROOT / "examples" / "plugins" / "smc_plugin.py"
VARY = ["friction.coulomb=uniform(4, 8)", "arm.masses[1]=uniform(1.2, 1.8)"]


def _rows_equal(table: pd.DataFrame, a: str, b: str) -> None:
    x = table[table.controller == a].drop(columns=["controller"]).reset_index(drop=True)
    y = table[table.controller == b].drop(columns=["controller"]).reset_index(drop=True)
    assert len(x) and x.shape == y.shape
    pd.testing.assert_frame_equal(x, y, check_exact=True)


@pytest.mark.slow
def test_sweep_and_tune_run_a_plugin_on_the_local_workers(client):
    smcarm.load_plugin(SMC_PLUGIN)
    sc = smcarm.load_scenario("physical", [*SHORT, 'controllers.smc-plugin.type="smc-plugin"'])
    table = smcarm.sweep(sc, vary=VARY, samples=4, seed=3, controllers=["smc", "smc-plugin"],
                         scheduler=client, progress=False, report=False)
    assert (table.status == "ok").all()
    _rows_equal(table, "smc", "smc-plugin")
    # one worker each: with two, the sampler's third point depends on which of the first
    # two trials finished first, and two studies need not propose the same points
    a = smcarm.tune(sc, controller="smc", trials=3, objective="IAE", seed=1, workers=1,
                    progress=False)
    b = smcarm.tune(sc, controller="smc-plugin", trials=3, objective="IAE", seed=1, workers=1,
                    progress=False)
    assert a.attrs["preset_values"] == b.attrs["preset_values"]
    pd.testing.assert_series_equal(a["value"], b["value"])


@pytest.mark.slow
def test_the_command_line_sweeps_a_plugin_on_external_workers(tmp_path):
    """``smcarm sweep physical --plugin smc_plugin.py --controller smc-plugin`` against a
    `dask scheduler` and a `dask worker` started in another folder: the plugin file
    reaches the worker (Dask's upload_file) and the rows equal the built-in's."""
    elsewhere = tmp_path / "worker-home"
    elsewhere.mkdir()
    with external_cluster(elsewhere) as address:
        out = tmp_path / "sweep"
        argv = ["sweep", "physical", "--plugin", SMC_PLUGIN, "--controller", "smc-plugin",
                "--controller", "smc", "--samples", "3", "--scheduler", address, "--plain-tcp",
                "--out", out,
                "--quiet"]
        for v in VARY:
            argv += ["--vary", v]
        for o in SHORT:
            argv += ["--set", o]
        rc, _, err = call(argv)
        assert rc == 0, err
        table = pd.read_parquet(out / "samples.parquet")
        assert (table.status == "ok").all()
        _rows_equal(table, "smc", "smc-plugin")


def test_a_worker_without_the_file_imports_the_shipped_module(tmp_path, monkeypatch):
    """`plugins.load_all` on a worker where the client's path does not exist imports the
    module Dask's upload_file made of it (by the file's name)."""
    shipped = tmp_path / "shipped"
    shipped.mkdir()
    (shipped / "shipped_laws.py").write_text(SMC_PLUGIN.read_text().replace(
        '"smc-plugin"', '"smc-shipped"'))
    monkeypatch.syspath_prepend(str(shipped))
    plugins.load_all(["/nowhere/on/this/worker/shipped_laws.py"])
    assert "smc-shipped" in smcarm.CONTROLLERS
