"""The `smcarm` command line: every command, every exit code, the files it writes, and
bad input (one line on stderr, exit 2, no traceback, nothing written)."""

from __future__ import annotations

import json
import re
import shutil
import signal
import subprocess
import sys
import threading
import tomllib
from pathlib import Path

import numpy as np
import pytest
from cli_helpers import call, one_line_error

import smcarm
from smcarm import cli
from smcarm.control.registry import CONTROLLERS
from smcarm.report.run_report import RECORD_KEYS
from smcarm.scenario import load, preset_names

PNG = b"\x89PNG\r\n\x1a\n"
PRESETS = preset_names()
PRESET = "thesis-corrected" if "thesis-corrected" in PRESETS else PRESETS[0]
SHORT = ["--set", "simulation.t_final=1"]
COMMANDS = ["run", "compare", "reproduce", "show", "presets", "robots", "controllers"]

#: A one-controller scenario of our own (the presets' contents change).
SMC_ONLY = """\
name = "smc-only"
[friction]
viscous = [15.0, 15.0]
coulomb = [6.0, 6.0]
[simulation]
preset = "converged"
t_final = 1.0
[outputs]
formats = ["png"]
[controllers.smc]
preset = "table-5.4"
"""


def scenario_file(tmp_path, text=SMC_ONLY, name="smc-only") -> Path:
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return path


def check_png(path: Path):
    data = path.read_bytes()
    assert data.startswith(PNG), path
    assert len(data) > 1000, path


def check_svg(path: Path):
    text = path.read_text()
    assert "<svg" in text and text.rstrip().endswith("</svg>"), path


def check_records(path: Path, sc, labels):
    records = json.loads(path.read_text())
    assert records
    for r in records:
        assert {"scenario", "controller", "joint", "metric", "grid", "value"} <= set(r)
        assert r["scenario"] == sc.name
        assert r["controller"] in CONTROLLERS
        assert r["controller"] == sc.controllers[r["label"]].name
        # joint 0: a task's measures of the tool or the whole arm (a task scenario only)
        assert (0 if sc.task is not None else 1) <= r["joint"] <= sc.n_joints
        # a number; an index that does not exist for this run (e.g. the error after a
        # 2 s transient in a 1 s run) is not a number -- see test_metrics_json_is_strict_json
        assert r["value"] is None or isinstance(r["value"], float)
    assert {r["label"] for r in records} == set(labels)
    return records


def check_csv(path: Path, records):
    lines = path.read_text().splitlines()
    assert lines[0].split(",") == list(RECORD_KEYS)
    assert len(lines) == len(records) + 1


# -- help, version, presets, show --------------------------------------------------------

def test_top_level_help(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith("usage: smcarm")
    for command in COMMANDS:
        assert command in out
    for name in PRESETS:
        assert name in out  # the epilog names the presets


@pytest.mark.parametrize("command", COMMANDS)
def test_subcommand_help(command, capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main([command, "--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith(f"usage: smcarm {command}")


def test_controllers_lists_the_registry_and_a_class_declaration(capsys):
    """smcarm controllers: every registered name with its label and declared gains;
    smcarm controllers NAME: that class's gains, as declared; an unknown name exit 2."""
    assert cli.main(["controllers"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split() == ["name", "label", "source", "gains"]
    for name, cls in CONTROLLERS.items():
        (row,) = [line for line in lines[1:] if line.split()[0] == name]
        assert cls.label in row and " ".join(g.name for g in cls.gains()) in row
    assert cli.main(["controllers", "ismc"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0] == "ismc: ISMC (built-in)"
    gains = [line.split()[0] for line in out[2:] if not line.startswith(("presets:", "state:"))]
    assert gains == [g.name for g in CONTROLLERS["ismc"].gains()]
    assert out[-1] == "state: z1 … zn"  # ISMC's declared state
    assert cli.main(["controllers", "afsmc"]) == 0
    assert capsys.readouterr().out.splitlines()[-1] == "state: theta (5 per joint)"
    assert any(line.startswith("rho ") and "rad/s²" in line and "≥ 0" in line for line in out)
    assert cli.main(["controllers", "smcc"]) == 2
    assert "controller 'smcc' is not registered" in capsys.readouterr().err


def test_version(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"smcarm {smcarm.__version__}"


def test_no_command_prints_help_and_exits_2(capsys):
    assert cli.main([]) == 2
    assert capsys.readouterr().out.startswith("usage: smcarm")


def test_presets(capsys, monkeypatch):
    monkeypatch.setenv("COLUMNS", "72")
    assert cli.main(["presets"]) == 0
    lines = capsys.readouterr().out.splitlines()
    names = [line.split()[0] for line in lines if not line.startswith(" ")]
    assert names == PRESETS
    # each description whole, wrapped to the terminal, continuation lines indented
    assert all(len(line) <= 72 for line in lines)
    text = " ".join(" ".join(lines).split())
    for name in PRESETS:
        assert " ".join(load(name).description.split()) in text


@pytest.mark.parametrize("name", PRESETS)
def test_show_prints_toml_that_parses(name, capsys):
    t_final = 10 if name.endswith("pick-place") else 2  # a task's run holds its task
    assert cli.main(["show", name, "--set", f"simulation.t_final={t_final}"]) == 0
    out = capsys.readouterr().out
    data = tomllib.loads(out)
    sc = load(name, [f"simulation.t_final={t_final}"])
    # the resolved scenario, and its [sweep] and [tune] tables as written
    assert data == {**sc.resolved(), **{k: sc.raw[k] for k in ("sweep", "tune") if k in sc.raw}}
    assert data["simulation"]["t_final"] == t_final


def test_show_a_file(tmp_path, capsys):
    path = scenario_file(tmp_path)
    assert cli.main(["show", str(path)]) == 0
    assert tomllib.loads(capsys.readouterr().out)["name"] == "smc-only"


# -- run ---------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def single_run(tmp_path_factory):
    """`run PRESET --controller afstsmc` for 1 s, with figures (PNG, the default)."""
    out = tmp_path_factory.mktemp("run") / "out"
    rc, stdout, stderr = call(["run", PRESET, "--controller", "afstsmc", *SHORT, "--out", out])
    return rc, stdout, stderr, out


def result_rows(stdout: str) -> list[list[str]]:
    """The rows of the printed results table (after its column header)."""
    lines = stdout.splitlines()
    start = next(i for i, line in enumerate(lines) if line.split()[:2] == ["controller", "joint"])
    rows = []
    for line in lines[start + 1:]:
        if line.startswith(("report:", "reproduced ")) or not line.strip():
            break
        rows.append(line.split())
    return rows


def row_labels(stdout: str) -> list[str]:
    """The controllers of the results table, in order (a row per controller and joint)."""
    return [r[0] for r in result_rows(stdout) if len(r) > 1 and r[1] in ("1", "–")]


@pytest.mark.slow
def test_run_exit_code_and_summary(single_run):
    rc, stdout, stderr, out = single_run
    assert rc == 0, stderr
    lines = stdout.splitlines()
    # a header naming the columns, the joints and the units, TV spelled out
    header = "\n".join(lines[:4])
    assert "joints 1–2" in header and "TV = total variation of tau" in header
    for unit in ("(rad·s)", "(N·m)", "(Hz)", "(rad)"):
        assert unit in header
    rows = result_rows(stdout)
    assert rows[0][:3] == ["afstsmc", "1", "ok"] and rows[1][0] == "2"
    assert len(rows) == 2  # only the chosen controller ran, one row per joint
    assert lines[-1] == f"report: {out / 'report.html'} (and report.md); outputs in {out}"
    # progress goes to stderr, not stdout
    assert "afstsmc" in stderr and "Traceback" not in stderr


@pytest.mark.slow
def test_run_writes_metrics(single_run):
    _, _, _, out = single_run
    sc = load(PRESET, ["simulation.t_final=1"])
    records = check_records(out / "metrics.json", sc, ["afstsmc"])
    check_csv(out / "metrics.csv", records)
    # the dense and the thesis-grid indices, for both joints
    keys = {(r["metric"], r["joint"], r["grid"]) for r in records}
    for j in (1, 2):
        assert ("IAE", j, "dense") in keys and ("IAE", j, f"{sc.metrics.grid:g}") in keys


def strict_json(path: Path):
    def refuse(constant):
        raise ValueError(f"{path.name} is not strict JSON: it contains {constant}")
    return json.loads(path.read_text(), parse_constant=refuse)


@pytest.mark.slow
def test_metrics_json_is_strict_json(single_run):
    _, _, _, out = single_run
    strict_json(out / "metrics.json")


@pytest.mark.slow
def test_run_writes_the_scenario_it_ran(single_run):
    _, _, _, out = single_run
    written = load(str(out / "scenario.toml"))
    assert written.resolved() == load(PRESET, ["simulation.t_final=1"]).resolved()


@pytest.mark.slow
def test_run_writes_only_the_chosen_run(single_run):
    _, _, _, out = single_run
    assert sorted(p.name for p in (out / "runs").iterdir()) == ["afstsmc.metrics.json", "afstsmc.npz"]
    with np.load(out / "runs" / "afstsmc.npz") as data:
        t = data["t"]
        assert t[0] == 0.0 and t[-1] == pytest.approx(1.0)
        assert json.loads(str(data["meta"]))["status"] == "ok"


#: The figures of `run` and `compare`: one file per quantity, named for what it shows,
#: and, for sliding-mode laws, the phase portrait (`smcarm.report.lyapunov`).
QUANTITY_FIGURES = {"tracking", "error", "torque", "friction_estimate",
                    "sliding_surface", "phase_portrait"}


@pytest.mark.slow
def test_run_writes_figures(single_run):
    _, _, _, out = single_run
    folder = out / "figures"
    assert not [p for p in folder.iterdir() if p.is_dir()]
    # one PNG per quantity (PNG only by default); AF-STSMC estimates friction, so the
    # friction figure is there, it has fuzzy sets, and the thesis's Lyapunov function
    assert {p.name for p in folder.iterdir()} == {
        f"{stem}.png" for stem in QUANTITY_FIGURES | {"membership_functions", "lyapunov"}}
    for path in folder.glob("*.png"):
        check_png(path)


def test_run_format_option_writes_each_format(tmp_path):
    out = tmp_path / "out"
    rc, _, err = call(["run", scenario_file(tmp_path), "--set", "simulation.t_final=0.2",
                       "--format", "png,svg,pdf", "--out", out, "--quiet"])
    assert rc == 0, err
    stems = {p.stem for p in (out / "figures").iterdir()}
    for stem in stems:
        check_png(out / "figures" / f"{stem}.png")
        check_svg(out / "figures" / f"{stem}.svg")
        assert (out / "figures" / f"{stem}.pdf").read_bytes().startswith(b"%PDF")
    line, _ = check_bad(tmp_path / "x", ["run", PRESET, "--format", "png,gif"], None)
    assert "--format" in line


@pytest.mark.slow
def test_run_without_friction_estimate_has_no_friction_figures(tmp_path):
    out = tmp_path / "out"
    rc, _, err = call(["run", scenario_file(tmp_path), "--out", out, "--quiet"])
    assert rc == 0, err
    stems = {p.stem for p in (out / "figures").glob("*.png")}
    # SMC estimates no friction and has no fuzzy sets
    assert stems == QUANTITY_FIGURES - {"friction_estimate"}


@pytest.mark.slow
def test_compare_writes_the_comparison_figures(tmp_path):
    out = tmp_path / "out"
    rc, stdout, err = call(["compare", scenario_file(tmp_path), "--out", out, "--quiet"])
    assert rc == 0, err
    assert result_rows(stdout)[0][:3] == ["smc", "1", "ok"]
    pngs = {p.stem: p for p in (out / "figures").glob("*.png")}
    assert set(pngs) == QUANTITY_FIGURES - {"friction_estimate"}
    for p in pngs.values():
        check_png(p)
    assert not list((out / "figures").glob("*.svg"))  # the scenario asks for png only


@pytest.mark.parametrize("how", [["--animate"], ["--set", "outputs.animation=true"]])
def test_animate_writes_a_gif_and_the_3d_view(tmp_path, how):
    out = tmp_path / "out"
    rc, _, err = call(["run", scenario_file(tmp_path), "--set", "simulation.t_final=0.5", *how,
                       "--no-figures", "--out", out, "--quiet"])
    assert rc == 0, err
    gif = out / "smc.gif"
    data = gif.read_bytes()
    assert data[:6] in (b"GIF87a", b"GIF89a") and len(data) > 1000
    assert (out / "animation.html").read_text().startswith("<!DOCTYPE html>")
    assert "href='animation.html'" in (out / "report.html").read_text()
    assert not (out / "figures").exists()


def test_animate_draws_any_arm_in_3d_and_overwrite_knows_the_page(tmp_path):
    """--animate on the 7-joint Panda writes animation.html (no GIF: that is the planar
    two-link arm's), listed in the folder's manifest and linked from report.html; a
    later --overwrite with another scenario removes it with the rest."""
    out = tmp_path / "out"
    rc, _, err = call(["run", "panda", "--controller", "ctc", "--set", "simulation.t_final=0.3",
                       "--animate", "--no-figures", "--out", out, "--quiet"])
    assert rc == 0, err
    page = out / "animation.html"
    text = page.read_text()
    assert "smcarm run: panda" in text and '"joints":["panda_joint1"' in text
    assert not list(out.glob("*.gif"))
    assert "animation.html" in json.loads((out / ".smcarm-folder.json").read_text())["files"]
    assert "[animation.html](animation.html)" in (out / "report.md").read_text()
    rc, _, err = call(["run", scenario_file(tmp_path), "--set", "simulation.t_final=0.2",
                       "--no-figures", "--out", out, "--quiet", "--overwrite"])
    assert rc == 0, err
    assert not page.exists()
    assert "animation" not in (out / "report.md").read_text().lower()


@pytest.mark.parametrize("name", PRESETS)
def test_each_preset_runs_end_to_end(name, tmp_path):
    out = tmp_path / "out"
    # a task's run is as long as its task: one cycle of it
    overrides = ["task.cycles=1"] if name.endswith("pick-place") else ["simulation.t_final=0.5"]
    rc, stdout, err = call(["run", name, *[a for o in overrides for a in ("--set", o)],
                            "--no-figures", "--quiet", "--out", out])
    assert rc == 0, err
    sc = load(name, overrides)
    records = check_records(out / "metrics.json", sc, list(sc.controllers))
    check_csv(out / "metrics.csv", records)
    assert sorted(p.name for p in (out / "runs").glob("*.npz")) == sorted(
        f"{label}.npz" for label in sc.controllers)
    assert load(str(out / "scenario.toml")).resolved() == sc.resolved()
    assert row_labels(stdout) == list(sc.controllers)
    assert not (out / "figures").exists()
    assert (out / "report.html").is_file() and (out / "report.md").is_file()


def test_default_output_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    rc, _, err = call(["run", PRESET, "--controller", "smc", "--set", "simulation.t_final=0.2",
                       "--no-figures", "--quiet"])
    assert rc == 0, err
    name = load(PRESET).name
    assert (tmp_path / "smcarm-out" / name / "metrics.json").is_file()


# -- exit 1: a run that fails ------------------------------------------------------------

@pytest.mark.parametrize("override", ["controllers.smc.K=[1e9,1e9]", "simulation.q_max=0.01"])
def test_diverging_run_exits_1_naming_time_and_joint(tmp_path, override):
    out = tmp_path / "out"
    rc, stdout, err = call(["run", PRESET, "--controller", "smc", *SHORT, "--set", override,
                            "--out", out, "--quiet"])
    assert rc == 1
    assert "Traceback" not in err
    (line,) = [x for x in err.splitlines() if x.startswith("smcarm: smc:")]
    m = re.search(r"diverged at t = ([0-9.eE+-]+) s: joint ([12])\b", line)
    assert m, line
    # the message agrees with what the solver recorded
    with np.load(out / "runs" / "smc.npz") as data:
        meta = json.loads(str(data["meta"]))
    assert meta["status"] == "diverged"
    assert float(m.group(1)) == pytest.approx(meta["stats"]["t_status"], rel=1e-3)
    assert int(m.group(2)) == meta["stats"]["joint"]
    assert float(m.group(1)) < 1.0  # it stopped early
    assert "diverged" in stdout
    assert json.loads((out / "metrics.json").read_text()) == []  # no metrics of a failed run


def test_falling_arm_is_lost_tracking_exits_1_and_keeps_its_metrics(tmp_path):
    """The physical arm with a 5 N·m torque limit falls: status lost-tracking (it used to
    be ok), the time and joint on stderr, its indices in the table and metrics.json, the
    share of samples at the limit in the sat % column and a warning about it."""
    out = tmp_path / "out"
    rc, stdout, err = call(["run", "physical", "--controller", "afstsmc", "--set",
                            "controllers.afstsmc.torque_limit=5", "--out", out, "--quiet",
                            "--no-figures"])
    assert rc == 1, err
    (line,) = [x for x in err.splitlines() if x.startswith("smcarm: afstsmc:")]
    assert re.search(r"lost tracking at t = [0-9.]+ s: \|e\| of joint 1 \(joint1\) reached "
                     r"[0-9.]+ rad > 1 rad \(metrics.tracking_bound", line), line
    head = next(x for x in stdout.splitlines() if x.startswith("controller"))
    assert head.split()[-2:] == ["sat", "%"]
    row = next(x for x in stdout.splitlines() if x.startswith("afstsmc"))
    assert row.split()[2] == "lost-tracking" and float(row.split()[-1]) > 90
    assert re.search(r"^warning: afstsmc: torque at its limit .* on more than 5 % of the "
                     r"samples", stdout, re.M)
    records = json.loads((out / "metrics.json").read_text())
    sat = {r["joint"]: r["value"] for r in records if r["metric"] == "saturation"}
    assert set(sat) == {1, 2} and sat[1] > 0.9
    assert any(r["metric"] == "IAE" for r in records)
    report = (out / "report.md").read_text()
    assert "lost-tracking" in report and "Warning: afstsmc: torque at its limit" in report
    assert "sat (%)" in report


def test_runs_without_a_limit_show_no_saturation(tmp_path):
    out = tmp_path / "out"
    rc, stdout, err = call(["run", PRESET, "--controller", "smc", *SHORT, "--out", out,
                            "--quiet", "--no-figures"])
    assert rc == 0, err
    row = next(x for x in stdout.splitlines() if x.startswith("smc "))
    assert row.split()[2] == "ok" and row.split()[-1] == "–"
    assert "warning:" not in stdout
    records = json.loads((out / "metrics.json").read_text())
    assert records and not any(r["metric"] == "saturation" for r in records)


# -- exit 2: bad input -------------------------------------------------------------------

BAD_SETS = [
    "arm.masses", "=1", "arm..masses=1", "arm.masses=[1,", "arm.masses=-1", "arm.masses=[1,-2]",
    "arm.masses.x=1", "arm=3", "simulation.t_final=0", "simulation.t_final=abc",
    "simulation.t_final=1e400", "simulation.rate=0", "friction.law=tanh2",
    "controllers.smc.K=[a,b]", "controllers.smc.K='x'", "controllers.smc.type=foo",
    "controllers.zzz.K=[1,2]", 'controllers.smc.quirks=["nope"]', "reference.kind=sine",
    "simulation.bogus=1", "name=", "name=a b", 'outputs.formats=["gif"]',
    "controllers.afstsmc.basis=txt", "arm.mass=[1,2]", "name.x=1",
    "simulation.t_final=1.00003", "metrics.tracking_bound=0", "metrics.tracking_bound=-1",
    "metrics.tracking_bound=[1,0]", "metrics.tracking_bound=[1,1,1]",
    pytest.param("controllers.smc.type=[1]"),
]


def check_bad(tmp_path, argv, monkeypatch):
    tmp_path.mkdir(parents=True, exist_ok=True)
    if monkeypatch is not None:
        monkeypatch.chdir(tmp_path)
    out = tmp_path / "out"
    rc, stdout, err = call([*argv, "--out", out] if argv[0] != "show" else argv)
    assert rc == 2, (stdout, err)
    line = one_line_error(err)
    assert line.startswith("smcarm: error: ")
    assert not out.exists()
    assert not (tmp_path / "smcarm-out").exists()
    return line, stdout


@pytest.mark.parametrize("item", BAD_SETS)
@pytest.mark.parametrize("command", ["run", "compare"])
def test_bad_set_exits_2(tmp_path, monkeypatch, command, item):
    line, stdout = check_bad(tmp_path, [command, PRESET, "--set", item], monkeypatch)
    assert stdout == ""
    assert line.startswith("smcarm: error:")
    key = item.split("=", 1)[0].strip()
    if key and re.fullmatch(r"[A-Za-z0-9_.\-]+", key) and ".." not in key:
        assert ".".join(key.split(".")[:2]) in line  # the message names the field


BAD_MOTORS = ["motors.gear_ratio=-1", "motors.inductance=0", "motors.drive=torque",
              "motors.resistance=[1,2,3]", "motors.current_rate=15000",
              "motors.current_bandwidth=5000", "motors.bogus=1", "motors.model_rotors=1"]


@pytest.mark.parametrize("item", BAD_MOTORS)
def test_bad_motors_exit_2(tmp_path, monkeypatch, item):
    line, stdout = check_bad(tmp_path, ["compare", "physical-motors", "--set", item], monkeypatch)
    assert stdout == "" and item.split("=")[0] in line


@pytest.mark.parametrize("item", ["arm.masses=[1,", "simulation.t_final=0", "reference.kind=sine"])
def test_bad_set_show_and_reproduce(tmp_path, monkeypatch, item):
    check_bad(tmp_path, ["show", PRESET, "--set", item], monkeypatch)
    check_bad(tmp_path, ["reproduce", PRESET, "--set", item], monkeypatch)


def test_output_period_error_names_the_field(tmp_path, monkeypatch):
    line, _ = check_bad(tmp_path, ["run", PRESET, "--set", "simulation.preset=converged",
                                   "--set", "simulation.t_final=1.0003"], monkeypatch)
    assert "simulation." in line and ".toml" in line


@pytest.mark.parametrize("argv, needle", [
    (["run", "no-such-preset"], "no-such-preset"),
    (["run", PRESET[:-1]], f"did you mean {PRESET!r}"),
    (["run", "missing.toml"], "missing.toml does not exist"),
    (["compare", "missing.toml"], "missing.toml"),
    (["reproduce", "no-such-preset"], "no-such-preset"),
    (["reproduce", PRESET, "no-such-preset"], "no-such-preset"),
    (["run", PRESET, "--controller", "nope"], "--controller must be one of"),
    (["run"], "required"),
    (["bogus"], "invalid choice"),
    (["run", PRESET, "--bogus"], "unrecognized arguments"),
    (["show", "no-such-preset"], "no-such-preset"),
])
def test_bad_input_exits_2(tmp_path, monkeypatch, argv, needle):
    line, _ = check_bad(tmp_path, argv, monkeypatch)
    assert needle in line


@pytest.mark.parametrize("text, needle", [
    ("name = = 1\n", "invalid TOML"),
    ("[arm]\nmasses = [-1, 1]\n[controllers.smc]\n", "bad.toml:2: arm.masses[0]"),
    ("[controllers.smc]\nKK = 1\n", "bad.toml:2: controllers.smc.KK"),
    ("[controllers.smc]\n[simulation]\nt_final = 1.00003\n", "bad.toml:3: simulation.t_final"),
    ('[reference]\nkind = "sine"\n[controllers.smc]\n', "bad.toml:2: reference.kind"),
    ("", "controllers"),
])
@pytest.mark.parametrize("command", ["run", "compare", "show"])
def test_bad_file_exits_2(tmp_path, monkeypatch, command, text, needle):
    path = scenario_file(tmp_path, text, "bad")
    line, _ = check_bad(tmp_path, [command, path], monkeypatch)
    assert needle in line
    assert "bad.toml" in line


def test_controller_choice_names_the_scenario_controllers(tmp_path, monkeypatch):
    line, _ = check_bad(tmp_path, ["run", PRESET, "--controller", "nope"], monkeypatch)
    for label in load(PRESET).controllers:
        assert label in line


# -- exit 130: interrupted ---------------------------------------------------------------

def test_interrupt_exits_130_and_keeps_completed_runs(tmp_path, monkeypatch):
    import smcarm.experiment as experiment
    original = experiment.run_job
    first = next(iter(load(PRESET).controllers))

    def interrupted(job):
        if job.label != first:  # Ctrl-C while the others run: the first one completes
            raise KeyboardInterrupt
        return original(job)

    monkeypatch.setattr(experiment, "run_job", interrupted)
    out = tmp_path / "out"
    rc, _, err = call(["run", PRESET, "--set", "simulation.t_final=0.2", "--no-figures",
                       "--quiet", "--out", out])
    assert rc == 130
    line = one_line_error(err)
    assert line.startswith("smcarm: interrupted; the 1 finished run is kept in")
    assert "rerun the same command" in line
    assert [p.name for p in (out / "runs").glob("*.npz")] == [f"{first}.npz"]


# -- a real process ----------------------------------------------------------------------

def run_process(*args, timeout=120, module="smcarm.cli"):
    return subprocess.run([sys.executable, "-m", module, *map(str, args)],
                          capture_output=True, text=True, timeout=timeout)


def test_process_help_and_bad_input(tmp_path):
    p = run_process("--help")
    assert p.returncode == 0 and p.stdout.startswith("usage: smcarm")
    out = tmp_path / "out"
    p = run_process("run", PRESET, "--set", "arm.masses=[1,", "--out", out)
    assert p.returncode == 2
    assert "Traceback" not in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1 and p.stdout == ""
    assert not out.exists()


def test_python_dash_m_smcarm(tmp_path):
    p = run_process("--help", module="smcarm")
    assert p.returncode == 0 and p.stdout.startswith("usage: smcarm")
    out = tmp_path / "out"
    # with figures: the workers re-import the main module, which must not rerun the command
    p = run_process("run", scenario_file(tmp_path), "--set", "simulation.t_final=0.2",
                    "--out", out, module="smcarm", timeout=300)
    assert p.returncode == 0, p.stderr
    assert p.stdout.count("report: ") == 1 and "Traceback" not in p.stderr
    assert (out / "figures" / "tracking.png").is_file()


def test_console_script(tmp_path):
    script = shutil.which("smcarm") or str(Path(sys.executable).with_name("smcarm"))
    assert Path(script).exists(), "the smcarm console script is not installed"
    p = subprocess.run([script, "presets"], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0
    assert [x.split()[0] for x in p.stdout.splitlines() if not x.startswith(" ")] == PRESETS
    p = subprocess.run([script, "run", "missing.toml", "--out", tmp_path / "out"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and "Traceback" not in p.stderr
    assert p.stderr.strip() == "smcarm: error: scenario file missing.toml does not exist"
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_process_diverging_run_exits_1(tmp_path):
    p = run_process("run", PRESET, "--controller", "smc", *SHORT, "--set",
                    "controllers.smc.K=[1e9,1e9]", "--no-figures", "--quiet", "--out", tmp_path / "o")
    assert p.returncode == 1
    assert "Traceback" not in p.stderr
    assert re.search(r"smcarm: smc: diverged at t = \S+ s: joint [12]", p.stderr), p.stderr


@pytest.mark.slow
def test_process_sigint_exits_130(tmp_path):
    out = tmp_path / "out"
    p = subprocess.Popen([sys.executable, "-m", "smcarm.cli", "run", PRESET, "--set",
                          "simulation.t_final=20", "--no-figures", "--out", str(out)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         start_new_session=True)
    watchdog = threading.Timer(180, p.kill)  # never hang the suite on a stuck child
    watchdog.start()
    try:
        first = p.stderr.readline()  # progress: the first run is done and saved
        while first.startswith("smcarm: "):  # a note (kernels compiling) comes first
            first = p.stderr.readline()
        assert re.match(r"\[\d+/\d+\] ", first), first
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=120)
    finally:
        watchdog.cancel()
        if p.poll() is None:
            p.kill()
            p.wait()
    assert p.returncode == 130, err
    assert "Traceback" not in err
    last = err.strip().splitlines()[-1]
    assert last.startswith("smcarm: interrupted; the ")
    kept = list((out / "runs").glob("*.npz"))
    assert kept
    # the message counts what is kept
    assert f"the {len(kept)} finished run" in last
    for path in kept:
        with np.load(path) as data:
            assert data["t"][-1] == pytest.approx(20.0)


# -- polish ------------------------------------------------------------------------------

def test_show_prints_lists_on_one_line_and_stays_short(capsys):
    assert cli.main(["show", "physical"]) == 0
    out = capsys.readouterr().out
    lines = out.splitlines()
    # the resolved scenario (eight controllers: 176 lines) and its [sweep] table
    assert len(lines) <= 190
    assert not [x for x in lines if x.rstrip().endswith(("[", ","))]  # no list spread out
    assert "masses = [1.0, 1.5]" in lines
    assert max(len(x) for x in lines if not x.startswith(("basis", "description"))) <= 100


def test_controller_from_the_registry_is_added_with_default_gains(tmp_path):
    out = tmp_path / "out"
    rc, stdout, err = call(["run", scenario_file(tmp_path), "--controller", "pid",
                            "--set", "simulation.t_final=0.2", "--no-figures", "--out", out])
    assert rc == 0, err
    (note,) = [x for x in err.splitlines() if "has no controller" in x]
    assert note.startswith("smcarm: note: scenario smc-only has no controller 'pid'")
    assert "default gains" in note
    assert row_labels(stdout) == ["pid"]
    written = load(str(out / "scenario.toml"))
    from smcarm.control.pid import PID
    assert written.controllers["pid"].Kp == PID().Kp  # the registry's defaults


def test_export_writes_csv_and_mat_beside_each_run(tmp_path):
    from scipy.io import loadmat
    out = tmp_path / "out"
    rc, _, err = call(["compare", scenario_file(tmp_path), "--set", "simulation.t_final=0.2",
                       "--export", "csv,mat", "--no-figures", "--quiet", "--out", out])
    assert rc == 0, err
    with np.load(out / "runs" / "smc.npz") as data:
        t, tau1 = data["t"], data["tau1"]
    header = (out / "runs" / "smc.csv").read_text().splitlines()[0].split(",")
    table = np.loadtxt(out / "runs" / "smc.csv", delimiter=",", skiprows=1)
    np.testing.assert_array_equal(table[:, header.index("tau1")], tau1)
    mat = loadmat(out / "runs" / "smc.mat")
    np.testing.assert_array_equal(mat["t"].ravel(), t)
    line, _ = check_bad(tmp_path / "bad", ["run", PRESET, "--export", "xlsx"], None)
    assert "--export" in line


def test_help_states_the_size_of_a_saved_run(capsys):
    with pytest.raises(SystemExit):
        cli.main(["run", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert re.search(r"about \d+(\.\d+)? MB for a 10 s run", text)


def test_cold_kernel_cache_is_announced_before_the_first_simulation(tmp_path, monkeypatch):
    import smcarm.experiment as experiment
    monkeypatch.setattr(experiment, "needs_compiling", lambda jobs: True)
    rc, _, err = call(["run", scenario_file(tmp_path), "--set", "simulation.t_final=0.2",
                       "--no-figures", "--out", tmp_path / "out"])
    assert rc == 0, err
    lines = err.splitlines()
    assert lines[0].startswith("smcarm: compiling the simulation kernels")
    assert "about a minute" in lines[0]
    assert lines[1].startswith("[1/1] ")
    rc, _, err = call(["run", scenario_file(tmp_path), "--set", "simulation.t_final=0.2",
                       "--no-figures", "--quiet", "--out", tmp_path / "out2"])
    assert rc == 0 and err == ""


def test_needs_compiling_reads_the_cache_index():
    from smcarm import _cache
    from smcarm.experiment import needs_compiling, plan
    from smcarm.simulation import kernel
    smcarm.simulate(smcarm.thesis.arm(), smcarm.SMC(), t_final=0.01)  # compiled now
    assert _cache.compiled(kernel.sampled_loop)  # every variant of the loop: one index
    assert not needs_compiling([plan(load(PRESET), "smc")])

    class Fake:
        class _cache:
            class _cache_file:
                _index_path = "/nonexistent/kernel.run_sampled-1.py311.nbi"
    assert not _cache.compiled(Fake)
    assert _cache.compiled(object())  # cannot tell: no message


def test_progress_says_a_step_budget_run_is_expected(capsys):
    from smcarm.experiment import run_many
    from smcarm.simulation.settings import Continuous
    sc = load(PRESET, ["simulation.t_final=0.2"])
    short = Continuous(rtol=1e-9, atol=1e-12, max_steps=5)
    lines = []
    (run,) = run_many([(sc, "smc", short, "tight", ("step-budget", "a 5-step budget"))],
                      lines.append)
    assert run.result.status == "step-budget"
    assert lines == ["[1/1] thesis-corrected smc (tight): step-budget (expected: a 5-step budget)"]


def test_output_cut_short_by_a_pipe_is_not_an_error():
    """The reader goes away before smcarm writes (as `smcarm show X | head -1` does on
    longer output): no error message, exit 141 as a SIGPIPE'd command."""
    p = subprocess.Popen([sys.executable, "-m", "smcarm", "show", "physical"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    p.stdout.close()  # long before the child has imported anything
    err = p.stderr.read()
    assert p.wait(timeout=120) == 141
    assert err == ""


def test_plot_draws_saved_runs_and_touches_no_other_folder(tmp_path):
    """`smcarm plot RUN.npz`: one figure per quantity, every run one line; a run folder
    (another command's) is refused as --out; bad files and names are one line."""
    from matplotlib.image import imread

    out = tmp_path / "run"
    rc, _, err = call(["compare", "physical", "--set", "simulation.preset=hardware-1k",
                       "--set", "simulation.t_final=1", "--no-figures", "--out", out, "--quiet"])
    assert rc == 0, err
    runs = [out / "runs" / "smc.npz", out / "runs" / "afstsmc.npz"]
    figures = tmp_path / "figs"
    rc, stdout, err = call(["plot", *runs, "--out", figures])
    assert rc == 0, err
    names = {p.stem for p in figures.glob("*.png")}
    assert {"tracking", "error", "torque", "friction_estimate", "sliding_surface"} <= names
    assert sorted(stdout.split()) == sorted(str(p) for p in figures.glob("*.png"))
    image = imread(figures / "error.png")
    assert image[..., :3].std() > 0.05  # drawn
    rc, _, err = call(["plot", runs[0], "--quantity", "error", "--format", "svg", "--out",
                       tmp_path / "one"])
    assert rc == 0 and [p.name for p in (tmp_path / "one").iterdir()
                        if not p.name.startswith(".")] == ["error.svg"]
    before = sorted(p.name for p in out.rglob("*"))
    for argv, words in ((["plot", runs[0], "--out", out], "not a plot folder"),
                        (["plot", tmp_path / "nothing.npz"], "no saved run there"),
                        (["plot", runs[0], "--quantity", "torqe"], "did you mean 'torque'")):
        rc, _, err = call(argv)
        assert rc == 2 and words in err and len(err.strip().splitlines()) == 1, err
    assert sorted(p.name for p in out.rglob("*")) == before
