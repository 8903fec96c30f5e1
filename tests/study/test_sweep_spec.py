"""Sweep specifications: the laws, the design (seeded, independent of chunking and of the
paths' order, the same for every controller), the adapter's writes into the raw scenario
for any number of joints, and every bad specification refused with one line, exit 2,
before anything is written."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest
from scipy import stats

from smcarm.scenario import load
from smcarm.study import runner, spec
from smcarm.study.spec import SpecError
from study_helpers import SHORT, call, one_line_error

BASE = load("thesis-corrected", SHORT)


def resolve(*vary, **kw):
    return spec.resolve(BASE, vary=list(vary), **kw)


# -- laws ------------------------------------------------------------------------------------

@pytest.mark.parametrize("text, cls, args", [
    ("uniform(1.2, 1.8)", spec.Uniform, (1.2, 1.8)),
    ("normal(6,1)", spec.Normal, (6, 1)),
    ("log_uniform(0.1, 10)", spec.LogUniform, (0.1, 10)),
    ("truncnormal(6, 1, 0, inf)", spec.TruncNormal, (6, 1, 0, math.inf)),
    ("lognormal(0, 0.2)", spec.LogNormal, (0, 0.2)),
    ("choice(sgn, tanh)", spec.Choice, ("sgn", "tanh")),
    ("choice(1, 2.5)", spec.Choice, (1.0, 2.5)),
    ("grid(0, 1, 3)", spec.Grid, (0, 1, 3)),
])
def test_laws_parse(text, cls, args):
    law = spec.parse_law(text)
    assert type(law) is cls and law.args == args


def test_draws_follow_their_law():
    """Kolmogorov–Smirnov against the law's own CDF; truncation respected."""
    rng = np.random.default_rng(1)
    x = np.array(spec.parse_law("uniform(1.2, 1.8)").draw(rng, 4000))
    assert stats.kstest(x, stats.uniform(1.2, 0.6).cdf).pvalue > 1e-3
    x = np.array(spec.parse_law("truncnormal(6, 1, 5, 12)").draw(rng, 4000))
    assert x.min() >= 5 and x.max() <= 12
    assert stats.kstest(x, stats.truncnorm(-1, 6, loc=6, scale=1).cdf).pvalue > 1e-3
    x = np.array(spec.parse_law("log_uniform(0.1, 10)").draw(rng, 4000))
    assert stats.kstest(np.log10(x), stats.uniform(-1, 2).cdf).pvalue > 1e-3


# -- the design ------------------------------------------------------------------------------

def test_design_is_seeded_and_independent_of_path_order():
    a = resolve("arm.masses[1]=uniform(1.2,1.8)", "friction.coulomb=uniform(4,8)",
                samples=50, seed=3)
    b = resolve("friction.coulomb=uniform(4,8)", "arm.masses[1]=uniform(1.2,1.8)",
                samples=50, seed=3)
    da, db = np.array(a.design()), np.array(b.design())
    assert np.array_equal(da, db[:, ::-1])
    assert np.array_equal(da, np.array(a.design()))             # repeatable
    c = resolve("arm.masses[1]=uniform(1.2,1.8)", "friction.coulomb=uniform(4,8)",
                samples=50, seed=4)
    assert not np.array_equal(da, np.array(c.design()))          # the seed matters
    # more samples extend the design: the first 50 are the same draws
    d = resolve("arm.masses[1]=uniform(1.2,1.8)", "friction.coulomb=uniform(4,8)",
                samples=80, seed=3)
    assert np.array_equal(np.array(d.design())[:50], da)


def test_grid_is_a_full_factorial_with_draws_at_each_point():
    sp = resolve("friction.viscous[0]=grid(10, 20, 3)", "friction.coulomb=grid(5, 6, 2)",
                 "arm.masses[1]=uniform(1, 2)", samples=4)
    design = sp.design()
    assert sp.size == len(design) == 3 * 2 * 4
    points = sorted({(v, c) for v, c, _ in design})
    assert points == [(10.0, 5.0), (10.0, 6.0), (15.0, 5.0), (15.0, 6.0), (20.0, 5.0),
                      (20.0, 6.0)]
    masses = [m for _, _, m in design]
    assert len(set(masses)) == len(masses)  # random draws, not repeated per point
    only_grid = resolve("friction.viscous[0]=grid(10, 20, 5)", samples=7)
    assert only_grid.size == 5


def test_every_controller_gets_the_same_samples():
    sp = resolve("arm.masses[1]=uniform(1.2,1.8)", samples=6)
    design = sp.design()
    chunks = {label: [c for _, c in spec_chunks(sp, design, label)] for label in sp.controllers}
    seen = {label: [s for c in cs for s in c.samples] for label, cs in chunks.items()}
    first = next(iter(seen.values()))
    assert all(v == first for v in seen.values())
    assert len(sp.controllers) == len(BASE.controllers) > 1


def spec_chunks(sp, design, label):
    from smcarm.study.montecarlo import chunks
    todo = {lab: list(range(len(design))) if lab == label else [] for lab in sp.controllers}
    return chunks(BASE, sp, design, todo, 4)


# -- the adapter writes any number of joints ---------------------------------------------------

def test_targets_and_apply_for_three_joints():
    resolved = {"arm": {"masses": [1.0, 2.0, 3.0], "gravity": 9.8},
                "controllers": {"x": {"c": [1.0, 1.0, 1.0], "basis": {"width": 0.5}}}}
    raw = {"arm": {"masses": [1.0, 2.0, 3.0]}, "controllers": {"x": {"basis": "code"}}}
    one = runner.target("arm.masses[2]", resolved)
    every = runner.target("controllers.x.c", resolved)
    width = runner.target("controllers.x.basis.width", resolved)
    data = runner.apply(raw, {one: 9.0, every: 4.0, width: 0.1}, resolved)
    assert data["arm"]["masses"] == [1.0, 2.0, 9.0]
    assert data["controllers"]["x"]["c"] == [4.0, 4.0, 4.0]
    assert data["controllers"]["x"]["basis"] == {"width": 0.1}
    assert raw["arm"]["masses"] == [1.0, 2.0, 3.0]  # the base is not touched
    with pytest.raises(ValueError, match="out of range"):
        runner.target("arm.masses[3]", resolved)


def test_result_columns_take_joints_from_the_records():
    class Fake:  # a three-joint result, as the n-joint core will produce
        ok, completed, status, message = True, True, "ok", "completed"
        tau = np.arange(12.0).reshape(4, 3)

        def check_tracking(self, bound=None, **kw):
            return self

        def metrics(self, **kw):
            return [{"metric": "IAE", "joint": j, "grid": g, "value": float(j)}
                    for j in (1, 2, 3) for g in ("dense", "0.05")]

    cols = runner.result_columns(Fake(), BASE)
    assert cols["IAE_3"] == 3.0 and cols["IAE_3@0.05"] == 3.0
    assert [cols[f"max_torque_{j}"] for j in (1, 2, 3)] == [9.0, 10.0, 11.0]


def test_importing_smcarm_does_not_import_dask_or_optuna():
    code = ("import sys, smcarm; import smcarm.cli as c; c.build_parser(); "
            "print(any(m in sys.modules for m in ('dask', 'distributed', 'optuna')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


# -- bad specifications: one line, exit 2, nothing written ---------------------------------------

SWEEP_TOML = """\
name = "mini"
[friction]
viscous = [15.0, 15.0]
coulomb = [6.0, 6.0]
[simulation]
preset = "hardware-1k"
t_final = 1.0
[controllers.smc]
preset = "table-5.4"
[sweep]
samples = 4
{extra}
"""

BAD = [
    (["--vary", "arm.mases=uniform(1,2)"], "did you mean 'arm.masses'"),
    (["--vary", "arm.masses[1]=normal(1.5,0.1)"], "truncnormal"),
    (["--vary", "friction.coulomb=normal(6,1)"], "can produce friction.coulomb = -1e+300"),
    (["--vary", "arm.masses[1]=uniform(-1,2)"], "must be a finite number > 0"),
    (["--vary", "arm.masses[1]=unifrom(1,2)"], "did you mean 'uniform'"),
    (["--vary", "arm.masses[1]=uniform(2,1)"], "needs a < b"),
    (["--vary", "arm.masses[1]=uniform(1)"], "takes 2 numbers"),
    (["--vary", "arm.masses[1]=grid(1,2,2.5)"], "whole number"),
    (["--vary", "arm.masses[5]=uniform(1,2)"], "out of range"),
    (["--vary", "arm.gravity[0]=uniform(1,2)"], "single value"),
    (["--vary", "simulation.rate=uniform(1000,2000)"], "cannot vary"),
    (["--vary", "controllers.smc.type=choice(stsmc)"], "cannot vary"),
    (["--vary", "arm.masses"], "PATH=LAW"),
    (["--vary", "arm.masses=1.5"], "is not a law"),
    (["--vary", "friction.law=choice(sgn, nope)"], "must be one of"),
    (["--vary", "disturbance.seed=uniform(1, 3)"], "must be an integer"),
    (["--vary", "arm.masses[1]=uniform(1,2)", "--vary", "arm.masses=uniform(1,2)"],
     "same field"),
    (["--vary", "arm.masses[1]=uniform(1,2)", "--controller", "smx"], "did you mean 'smc'"),
    (["--vary", "arm.masses[1]=uniform(1,2)", "--samples", "0"], "--samples"),
    (["--vary", "arm.masses[1]=uniform(1,2)", "--workers", "0"], "--workers"),
    (["--vary", "arm.masses[1]=uniform(1,2)", "--seed", "-1"], "--seed"),
    (["--vary", "arm.masses[1]=uniform(1,2)", "--scheduler", "tcp://10.1.2.3:8786"],
     "tls://"),
    (["--vary", "arm.masses[1]=uniform(1,2)", "--scheduler", "8786"], "tcp://HOST:PORT"),
    (["--vary", "arm.masses[1]=uniform(1,2)", "--scheduler", "tls://10.1.2.3:8786",
      "--tls-config", "/nonexistent.toml"], "cannot read"),
    ([], "nothing varies"),
]


@pytest.mark.parametrize("argv, message", BAD, ids=[" ".join(a) or "empty" for a, _ in BAD])
def test_bad_command_line(tmp_path, argv, message):
    path = tmp_path / "mini.toml"
    path.write_text(SWEEP_TOML.format(extra=""))
    out = tmp_path / "out"
    rc, _, err = call(["sweep", path, "--out", out, *argv])
    assert rc == 2
    line = one_line_error(err)
    assert message in line, line
    assert not out.exists()


BAD_TABLES = [
    ('samles = 3', "did you mean 'samples'"),
    ('controllers = "smc"', "list of the scenario's controller labels"),
    ('[sweep.vary]\n"arm.masses[1]" = "normal(1.5, 0.1)"', "[sweep.vary] arm.masses[1]"),
    ('[sweep.vary]\n"arm.masses[1]" = 1.5', "must be written as a string"),
    ('[sweep.set]\n"arm.masses" = [-1.0, 1.0]', "[sweep.set]"),
    ('[sweep.set]\n"arm.masses" = [1.0, 1.0]\n[sweep.vary]\n"arm.masses[0]" = "uniform(1,2)"',
     "both varied and set"),
]


@pytest.mark.parametrize("extra, message", BAD_TABLES, ids=[m for _, m in BAD_TABLES])
def test_bad_sweep_table(tmp_path, extra, message):
    path = tmp_path / "mini.toml"
    path.write_text(SWEEP_TOML.replace("samples = 4\n", "samples = 4\n" + extra + "\n")
                    .format(extra=""))
    out = tmp_path / "out"
    vary = [] if "[sweep.vary]" in extra else ["--vary", "friction.coulomb=uniform(4,8)"]
    rc, _, err = call(["sweep", path, "--out", out, *vary])
    assert rc == 2
    line = one_line_error(err)
    assert message in line and "mini.toml" in line, line
    assert not out.exists()


def test_scalar_law_on_a_list_sets_every_joint():
    sp = resolve("friction.coulomb=uniform(4, 8)", samples=3)
    value = sp.design()[0][0]
    raw = runner.apply(BASE.raw, {sp.parameters[0].target: value}, BASE.resolved())
    sc = runner.build(BASE.raw, {sp.parameters[0].target: value}, BASE.resolved(), BASE.source)
    assert raw["friction"]["coulomb"] == [value, value]
    assert sc.friction.coulomb == (value, value)


def test_spec_errors_are_value_errors():
    assert issubclass(SpecError, ValueError)  # the CLI's exit 2, one line
