"""Controllers written outside the package (`smcarm.plugins`, `smcarm.control.law`).

The shipped example ``examples/plugins/smc_plugin.py`` is the built-in SMC written
only against the public interface: every mode must give the built-in's torques to the
bit (the simulator, a batch, `DiscreteController`, MuJoCo's plant, the CLI). The
second example, a nonsingular fast terminal SMC (registered as ``nftsmc-plugin``: smcarm
ships the same law as the built-in ``nftsmc``), must track. Bad plugins are one
error line, exit 2, before anything runs.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from cli_helpers import call, one_line_error

import smcarm
from smcarm.scenario.schema import load_adding

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples" / "plugins"
SMC_PLUGIN = EXAMPLES / "smc_plugin.py"
NFTSMC = EXAMPLES / "nftsmc_plugin.py"
SHORT = ["simulation.preset=hardware-1k", "simulation.t_final=1"]


@pytest.fixture(scope="module")
def plugin():
    (cls,) = smcarm.load_plugin(SMC_PLUGIN)
    return cls


def _same_gains(plugin, builtin):
    return plugin(c=builtin.c, K=builtin.K, phi=builtin.phi, model=builtin.model,
                  torque_limit=builtin.torque_limit)


@pytest.mark.parametrize("name", ["physical", "panda"])
def test_the_smc_plugin_is_the_builtin_to_the_bit(plugin, name):
    sc = smcarm.load_scenario(name, SHORT)
    builtin = sc.controllers["smc"]
    # the plugin takes torque-unit gains: panda's smc is in acceleration units, mapped
    # by the model's M_jj at the start pose as the simulator maps it
    mine = _same_gains(plugin, builtin.in_torque_units(sc.plant))
    kw = dict(reference=sc.reference, friction=sc.friction, disturbance=sc.disturbance,
              noise=sc.noise, t_final=sc.t_final, settings=sc.settings,
              x0=sc.initial.state(sc.n_joints))
    a = smcarm.simulate(sc.plant, builtin, **kw)
    b = smcarm.simulate(sc.plant, mine, **kw)
    assert a.ok and b.ok
    np.testing.assert_array_equal(a.tau, b.tau)
    np.testing.assert_array_equal(a.q, b.q)
    ma, mb = a.metrics(), b.metrics()
    assert [(m["metric"], m["joint"], m["grid"]) for m in ma] == \
        [(m["metric"], m["joint"], m["grid"]) for m in mb]
    np.testing.assert_array_equal([m["value"] for m in ma], [m["value"] for m in mb])
    # a batch of two plugin runs (the batch kernel) equals the single runs
    batch = smcarm.simulate_batch([sc.plant, sc.plant], [mine, mine], **{**kw, "x0": [kw["x0"]] * 2})
    for r in batch:
        np.testing.assert_array_equal(r.tau, a.tau)


def test_discrete_controller_runs_a_plugin_as_the_simulator(plugin):
    sc = smcarm.load_scenario("panda", SHORT)
    mine = _same_gains(plugin, sc.controllers["smc"])
    run = smcarm.simulate(sc.plant, mine, reference=sc.reference, friction=sc.friction,
                          settings=sc.settings, t_final=0.3, x0=sc.initial.state(7))
    dc = smcarm.DiscreteController(mine, sc.plant, rate=sc.settings.rate, reference=sc.reference)
    np.testing.assert_array_equal(dc.step_many(run.t, run.q, run.dq), run.tau)


def test_mujoco_plant_runs_a_plugin_as_the_builtin(plugin):
    pytest.importorskip("mujoco")
    from smcarm.backends.mujoco_plant import simulate_mujoco

    sc = smcarm.load_scenario("physical", ["simulation.preset=hardware-1k",
                                           "simulation.t_final=0.5"])
    builtin = sc.controllers["smc"]
    kw = dict(reference=sc.reference, friction=sc.friction, settings=sc.settings,
              t_final=sc.t_final, timestep=1e-4)
    a = simulate_mujoco(sc.plant, builtin, **kw)
    b = simulate_mujoco(sc.plant, _same_gains(plugin, builtin), **kw)
    assert a.ok and b.ok
    np.testing.assert_array_equal(a.tau, b.tau)


def test_the_shipped_scenario_compares_equal_rows(plugin, tmp_path):
    out = tmp_path / "out"
    rc, _, err = call(["compare", EXAMPLES / "smc_plugin.toml", "--plugin", SMC_PLUGIN,
                       "--no-figures", "--out", out, *sum((["--set", s] for s in SHORT), [])])
    assert rc == 0, err
    records = json.loads((out / "metrics.json").read_text())
    by = {}
    for r in records:
        by.setdefault(r["label"], {})[(r["metric"], r["joint"], r["grid"])] = r["value"]
    assert set(by) == {"smc", "smc-plugin"}
    assert by["smc"] == by["smc-plugin"]
    from smcarm.report.figures import controller_label
    assert controller_label("smc-plugin") == "SMC (plugin)"  # from the class, as built-ins
    assert controller_label("afstsmc") == "AF-STSMC"


@pytest.mark.parametrize("name", ["physical", "panda"])
def test_the_terminal_sliding_mode_plugin_tracks(name):
    smcarm.load_plugin(NFTSMC)
    sc, added = load_adding(name, [*SHORT, "simulation.t_final=4",
                                   f"controllers.nftsmc-plugin.preset={name!r}".replace("'", '"')],
                            ["nftsmc-plugin"])
    r = smcarm.simulate_scenario(sc, "nftsmc-plugin")
    assert r.ok, r.message
    late = r.t >= 2.0
    assert np.abs(r.e[late]).max() < 2e-3  # rad, every joint
    # its surface is the published one: s = e + k1 |e|^l1 sgn e + k2 |de|^l2 sgn de
    c = sc.controllers["nftsmc-plugin"]
    k = 500
    e, de = r.e[k], r.de[k]
    s = (e + np.asarray(c.k1) * np.abs(e) ** c.lambda1 * np.sign(e)
         + np.asarray(c.k2) * np.abs(de) ** c.lambda2 * np.sign(de))
    np.testing.assert_allclose(r.s[k], s, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("field, value, match", [
    ("lambda2", 2.5, "lambda2 must be a finite number > 1 and < 2"),
    ("lambda1", 1.2, "lambda1 must be > lambda2"),
    ("k1", -1.0, "k1"),
])
def test_a_plugins_gain_conditions_are_checked_before_anything_runs(field, value, match, tmp_path):
    rc, _, err = call(["run", "physical", "--plugin", NFTSMC, "--controller", "nftsmc-plugin",
                       "--set", f"controllers.nftsmc-plugin.{field}={value}", "--out",
                       tmp_path / "o"])
    assert rc == 2
    line = one_line_error(err)
    assert match in line and "controllers.nftsmc-plugin" in line, line
    assert not (tmp_path / "o" / "runs").exists()


def test_a_scenario_alone_cannot_name_a_plugin_controller(tmp_path):
    """Without --plugin the name is unknown: exit 2 with the registered names. (Run in a
    fresh process: this one may have loaded the plugin.)"""
    env_code = textwrap.dedent(f"""
        import sys
        from smcarm import cli
        sys.exit(cli.main(["run", {str(EXAMPLES / "smc_plugin.toml")!r}, "--no-figures",
                           "--out", {str(tmp_path / "o")!r}]))
    """)
    p = subprocess.run([sys.executable, "-c", env_code], capture_output=True, text=True,
                       timeout=300)
    assert p.returncode == 2, p.stderr
    line = one_line_error(p.stderr)
    assert "controllers.smc-plugin" in line and "--plugin" in line
    assert "smc, stsmc, afsmc, afstsmc, pid, ctc" in line


BAD_LAW = '''
from dataclasses import dataclass
from typing import ClassVar
from smcarm.control import api

def broken(cp, t, q, dq, ref, z, dz, u, w):
    u[0] = undefined_name + 1.0

@dataclass(frozen=True, kw_only=True)
class Broken(api.Controller):
    name: ClassVar[str] = "broken"
    law: ClassVar = broken
'''

BAD_DEFAULTS = '''
from dataclasses import dataclass
from typing import ClassVar
from smcarm.control import api

def law(cp, t, q, dq, ref, z, dz, u, w):
    for j in range(q.shape[0]):
        u[j] = 0.0

@dataclass(frozen=True, kw_only=True)
class BadGain(api.Controller):
    name: ClassVar[str] = "bad-gain"
    law: ClassVar = law
    k: float = -1.0

    def __post_init__(self):
        super().__post_init__()
        api.positive("k", self.k)
'''

TAKEN = BAD_DEFAULTS.replace('"bad-gain"', '"smc"').replace("-1.0", "1.0")


@pytest.mark.parametrize("source, match", [
    (BAD_LAW, "Broken.law: the step does not compile"),
    (BAD_DEFAULTS, "BadGain: its default gains are invalid: k must be"),
    (TAKEN, "'smc' is already registered by built-in"),
])
def test_a_bad_plugin_is_one_line_naming_it(source, match, tmp_path):
    path = tmp_path / "my_laws.py"
    path.write_text(source)
    rc, _, err = call(["run", "physical", "--plugin", path, "--out", tmp_path / "o"])
    assert rc == 2
    line = one_line_error(err)
    assert line.startswith(f"smcarm: error: --plugin {path}"), line
    assert match in line, line
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("spec, match", [
    ("no_such_module_xyz", "no module of that name"),
    ("/nonexistent/laws.py", "no such file"),
])
def test_a_missing_plugin_is_one_line_error(spec, match, tmp_path):
    rc, _, err = call(["show", "physical", "--plugin", spec])
    assert rc == 2
    assert match in one_line_error(err)


def test_an_installed_entry_point_adds_its_controllers(tmp_path):
    """A package that declares an entry point in the group smcarm.controllers adds its
    laws by being installed (here: a distribution's metadata on sys.path)."""
    site = tmp_path / "site"
    site.mkdir()
    (site / "third_party_laws.py").write_text(SMC_PLUGIN.read_text().replace(
        '"smc-plugin"', '"smc-installed"'))
    info = site / "third_party_laws-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: third-party-laws\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text(
        "[smcarm.controllers]\nsmc-installed = third_party_laws:SMCPlugin\n")
    out = tmp_path / "o"
    code = textwrap.dedent(f"""
        import sys
        sys.path.insert(0, {str(site)!r})
        from smcarm import cli
        sys.exit(cli.main(["run", "physical", "--controller", "smc-installed", "--no-figures",
                           "--out", {str(out)!r}, "--set", "simulation.preset=hardware-1k",
                           "--set", "simulation.t_final=1"]))
    """)
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    records = json.loads((out / "metrics.json").read_text())
    assert {r["controller"] for r in records} == {"smc-installed"}


def test_a_law_is_compiled_once_when_threads_ask_for_it_together():
    """Runs share a process's threads (`experiment.run_many`), and a pack holds only the
    law's machine-code address: every thread must get the one compiled law, or a second
    compile replacing the first frees code that another thread's loop is calling."""
    import threading
    from dataclasses import dataclass
    from typing import ClassVar

    from smcarm.control import api

    def zero_torque(cp, t, q, dq, ref, z, dz, u, w):
        for j in range(q.shape[0]):
            u[j] = 0.0 * t

    @dataclass(frozen=True, kw_only=True)
    class ZeroTorque(api.Controller):
        name: ClassVar[str] = "zero-torque-threads-test"
        law: ClassVar = zero_torque

    start, got = threading.Barrier(4), []

    def ask():
        start.wait()
        got.append(ZeroTorque.compiled_law())

    threads = [threading.Thread(target=ask) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(got) == 4 and all(c is got[0] for c in got)
    assert ZeroTorque.compiled_law() is got[0]
