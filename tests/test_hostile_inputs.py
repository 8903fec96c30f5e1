"""A scenario file someone sends, a folder someone points --out at: nothing escapes the
output folder, nothing smcarm did not write is lost, and every refusal is one line
(exit 2, the field named, no traceback) before any work.

* names are names: a scenario's ``name`` and a controller's label become file and
  folder names, so they are checked as names in the schema;
* a folder smcarm did not create is not smcarm's: commands write only into a new or
  empty folder or one whose manifest is theirs, and ``--overwrite`` and figure
  clearing remove only the files the manifest lists;
* paths in a scenario are relative to the scenario file, kept absolute, on every
  rebuild (a sweep's samples) and in every working directory;
* a xacro file (``[arm] urdf``) is data too: expanded with only what cannot run code or
  read outside its folder, a hostile one refused in one line, having run nothing;
* ``smcarm show`` writes the ``[sweep]`` and ``[tune]`` tables, so the shown file
  sweeps and tunes the same;
* limits are refused at once.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from smcarm import output_folder
from smcarm.scenario import load, preset_names
from smcarm.scenario.schema import NAME_MAX, default_name, name_problem
from cluster_helpers import external_cluster
from test_cli import SMC_ONLY, call, one_line_error, scenario_file

SHORT_STUDY = ["--set", "simulation.preset=hardware-1k", "--set", "simulation.t_final=1"]


def refused(argv, *fields) -> str:
    """``smcarm ARGV`` exits 2 with one line on stderr naming each of ``fields``."""
    rc, stdout, err = call(argv)
    assert rc == 2, (rc, stdout, err)
    line = one_line_error(err)
    assert line.startswith("smcarm: error: "), line
    for f in fields:
        assert f in line, line
    return line


def tree(root: Path) -> dict[str, bytes]:
    return {p.relative_to(root).as_posix(): p.read_bytes()
            for p in sorted(root.rglob("*")) if p.is_file()}


# -- names are names ---------------------------------------------------------------------------

BAD_LABELS = ["../../../x", "/abs/path/x", "a\u0000b", ".hidden", "a" * (NAME_MAX + 1), "a b",
              "sub/x", "..", "x\\y"]


@pytest.mark.parametrize("label", BAD_LABELS, ids=repr)
def test_a_controller_label_is_a_name(tmp_path, monkeypatch, no_simulation, label):
    monkeypatch.chdir(tmp_path)
    key = json.dumps(label)
    path = scenario_file(tmp_path, f'[controllers.{key}]\ntype = "smc"\n', "labels")
    before = tree(tmp_path)
    line = refused(["run", path, "--out", tmp_path / "out"], "controllers.",
                   "a controller label is a name")
    assert "\u0000" not in line
    assert tree(tmp_path) == before  # nothing written, here or anywhere near


@pytest.mark.parametrize("name", ["/abs/dir", "../../x", "..", ".", "a/b", "a\u0000",
                                  "x" * (NAME_MAX + 1), ""], ids=repr)
def test_a_scenario_name_is_a_name(tmp_path, monkeypatch, no_simulation, name):
    monkeypatch.chdir(tmp_path)
    path = scenario_file(tmp_path, f"name = {json.dumps(name)}\n" + SMC_ONLY.split("\n", 1)[1],
                         "named")
    refused(["run", path], "name: a scenario name is a name")
    refused(["sweep", path, "--vary", "friction.coulomb=uniform(4,8)"], "name:")
    assert not (tmp_path / "smcarm-out").exists()


def test_a_name_set_on_the_command_line_is_checked(tmp_path, monkeypatch, no_simulation):
    monkeypatch.chdir(tmp_path)
    refused(["run", "physical", "--set", 'name="../.."'], "--set name", "a scenario name")
    refused(["compare", "physical", "--set", 'name="/tmp/elsewhere"'], "--set name")
    assert list(tmp_path.iterdir()) == []


def test_shipped_presets_have_names_and_labels():
    for preset in preset_names():
        sc = load(preset)
        assert name_problem(sc.name) is None, preset
        for label in sc.controllers:
            assert name_problem(label) is None, (preset, label)


def test_a_file_without_a_name_gets_one_made_of_its_stem(tmp_path):
    path = tmp_path / "my scenario (v2).toml"
    path.write_text(SMC_ONLY.split("\n", 1)[1])
    sc = load(str(path))
    assert sc.name == "my-scenario-v2" and name_problem(sc.name) is None
    assert default_name("..hidden") == "hidden" and default_name("") == "scenario"
    assert default_name("<dict>") == "dict" and default_name("a..b") == "a-b"


def test_the_default_output_folder_is_under_smcarm_out():
    assert output_folder.default_out("physical") == Path("smcarm-out") / "physical"
    for bad in ("../x", "/abs", ".", "..", "a/b", ""):
        with pytest.raises(output_folder.OutputError):
            output_folder.default_out(bad)


@pytest.mark.parametrize("command", [["run", "physical"], ["compare", "physical"],
                                     ["reproduce", "physical"],
                                     ["sweep", "physical"], ["tune", "physical", "--controller",
                                                             "smc"]])
def test_an_empty_out_is_refused(tmp_path, monkeypatch, no_simulation, command):
    monkeypatch.chdir(tmp_path)
    refused([*command, "--out", ""], "--out", "working directory")
    refused([*command, "--out", " "], "--out")
    assert list(tmp_path.iterdir()) == []


# -- a folder smcarm did not create is not smcarm's ---------------------------------------------

def users_folder(tmp_path) -> Path:
    out = tmp_path / "mine"
    (out / "figures").mkdir(parents=True)
    (out / "figures" / "plot.pdf").write_bytes(b"%PDF-1.4 mine")
    (out / "notes.txt").write_text("my notes")
    (out / "scenario.toml").write_text("# my own scenario")
    return out


@pytest.mark.parametrize("command", [
    ["run", "physical"], ["run", "physical", "--overwrite"], ["compare", "physical"],
    ["reproduce", "physical", "--overwrite"],
    ["sweep", "physical", *SHORT_STUDY], ["sweep", "physical", "--resume", *SHORT_STUDY],
    ["tune", "physical", "--controller", "smc", *SHORT_STUDY],
    ["tune", "physical", "--controller", "smc", "--resume", *SHORT_STUDY]],
    ids=" ".join)
def test_a_users_folder_is_refused_and_left_as_it_is(tmp_path, no_simulation, command):
    out = users_folder(tmp_path)
    before = tree(out)
    line = refused([*command, "--out", out], "smcarm did not write", "notes.txt")
    assert tree(out) == before
    assert sorted(p.name for p in out.iterdir()) == ["figures", "notes.txt", "scenario.toml"]
    assert "figures" in line


def test_hidden_entries_do_not_make_a_folder_someone_elses(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / ".DS_Store").write_bytes(b"x")
    with output_folder.OutputFolder(out, {"command": "run", "key": "a"}) as folder:
        (out / "metrics.json").write_text("[]")
    assert (out / ".DS_Store").read_bytes() == b"x"
    assert folder.listed() == {out / "metrics.json"}


def write_as_smcarm(out: Path, identity: dict, files: dict[str, str]) -> None:
    with output_folder.OutputFolder(out, identity):
        for name, text in files.items():
            (out / name).parent.mkdir(parents=True, exist_ok=True)
            (out / name).write_text(text)


def test_the_manifest_lists_what_smcarm_wrote(tmp_path):
    out = tmp_path / "out"
    write_as_smcarm(out, {"command": "run", "key": "a"},
                    {"runs/smc.npz": "run", "figures/smc/q.png": "png", "report.md": "r"})
    held = json.loads((out / output_folder.MANIFEST).read_text())
    assert held["files"] == ["figures/smc/q.png", "report.md", "runs/smc.npz"]
    assert "open" not in held  # closed cleanly


def test_overwrite_removes_only_what_the_manifest_lists(tmp_path):
    out = tmp_path / "out"
    write_as_smcarm(out, {"command": "run", "scenario": "a", "key": "a"},
                    {"runs/smc.npz": "run", "figures/smc/q.png": "png", "report.html": "r"})
    (out / "figures" / "smc" / "mine.pdf").write_text("mine")   # put there by the user
    (out / "runs" / "keep.npz").write_text("mine")
    (out / "notes.txt").write_text("mine")
    with pytest.raises(output_folder.OutputError, match="holds the results of smcarm run a"):
        output_folder.OutputFolder(out, {"command": "run", "key": "b"}).__enter__()
    with output_folder.OutputFolder(out, {"command": "run", "key": "b"}, overwrite=True) as folder:
        assert folder.listed() == set()
    assert sorted(p for p in tree(out) if not p.startswith(".")) == [
        "figures/smc/mine.pdf", "notes.txt", "runs/keep.npz"]
    assert json.loads((out / output_folder.MANIFEST).read_text())["files"] == []


def test_a_manifest_cannot_point_outside_its_folder(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    victim = tmp_path / "victim.txt"
    victim.write_text("keep me")
    (out / "x.txt").write_text("x")
    (out / output_folder.MANIFEST).write_text(json.dumps({
        "command": "run", "key": "other",
        "files": ["../victim.txt", str(victim), "x.txt/../../victim.txt", ".smcarm.lock"]}))
    with output_folder.OutputFolder(out, {"command": "run", "key": "mine"}, overwrite=True):
        pass
    assert victim.read_text() == "keep me"
    assert (out / "x.txt").exists()  # not listed (the manifest lists nothing usable)


def test_files_of_a_killed_command_are_adopted(tmp_path):
    """A command killed before it recorded its files left ``open`` in the manifest: what
    was written since it opened the folder is smcarm's."""
    out = tmp_path / "out"
    out.mkdir()
    (out / "old.txt").write_text("the user's, from before")
    os.utime(out / "old.txt", ns=(1, 1))
    (out / "runs").mkdir()
    (out / "runs" / "smc.npz").write_text("written by the killed command")
    (out / output_folder.MANIFEST).write_text(json.dumps({"command": "run", "key": "a", "files": [],
                                                  "open": {"pid": 1, "since_ns": 10}}))
    with output_folder.OutputFolder(out, {"command": "run", "key": "a"}) as folder:
        assert folder.listed() == {out / "runs" / "smc.npz"}


def test_figure_clearing_keeps_files_smcarm_did_not_write(tmp_path):
    """A run with fewer controllers removes the figures an earlier command wrote that it
    does not (the fuzzy sets of a controller it leaves out), and nothing else."""
    path = scenario_file(tmp_path, SMC_ONLY + "[controllers.afsmc]\n", "two")
    out = tmp_path / "out"
    rc, _, err = call(["compare", path, "--out", out, "--quiet", "--format", "svg"])
    assert rc == 0, err
    assert (out / "figures" / "membership_functions.svg").is_file()
    (out / "figures" / "mine.svg").write_text("<svg/>")
    (out / "figures" / "membership_functions-annotated.pdf").write_bytes(b"%PDF mine")
    rc, _, err = call(["run", path, "--controller", "smc", "--out", out, "--quiet", "--format",
                       "svg"])
    assert rc == 0, err
    assert not (out / "figures" / "membership_functions.svg").exists()
    assert (out / "figures" / "mine.svg").read_text() == "<svg/>"
    assert (out / "figures" / "membership_functions-annotated.pdf").read_bytes() == b"%PDF mine"
    assert (out / "figures" / "tracking.svg").is_file()


def run_folder(tmp_path) -> Path:
    out = tmp_path / "a-run"
    write_as_smcarm(out, {"command": "run", "scenario": "physical", "key": "k"},
                    {"metrics.json": "[]", "runs/smc.npz": "x"})
    return out


@pytest.mark.parametrize("command", [
    ["sweep", "physical", "--resume", *SHORT_STUDY], ["sweep", "physical", *SHORT_STUDY],
    ["tune", "physical", "--controller", "smc", "--resume", *SHORT_STUDY]], ids=" ".join)
def test_a_study_is_refused_into_a_folder_of_another_command(tmp_path, no_simulation, command):
    out = run_folder(tmp_path)
    before = tree(out)
    refused([*command, "--out", out], "holds the results of smcarm run physical",
            f"not a {command[0]} folder")
    assert tree(out) == before


def test_a_run_is_refused_into_a_sweep_folder(tmp_path, no_simulation):
    out = tmp_path / "s"
    write_as_smcarm(out, {"command": "sweep", "scenario": "physical", "key": None},
                    {"sweep.json": "{}"})
    refused(["run", "physical", "--out", out], "holds the results of smcarm sweep physical",
            "--overwrite")


def hold_lock(out: Path) -> subprocess.Popen:
    holder = subprocess.Popen(
        [sys.executable, "-c", "import sys, time, pathlib; from smcarm import output_folder; "
         f"output_folder.acquire_lock(pathlib.Path({str(out)!r})); print('locked', flush=True); "
         "time.sleep(120)"], stdout=subprocess.PIPE, text=True,
        env={**os.environ, "PYTHONPATH": str(Path(output_folder.__file__).parent.parent)})
    assert holder.stdout.readline().strip() == "locked"
    return holder


@pytest.mark.parametrize("command", [
    ["sweep", "physical", "--resume", *SHORT_STUDY],
    ["tune", "physical", "--controller", "smc", "--resume", *SHORT_STUDY],
    ["reproduce", "physical"]], ids=lambda c: c[0])
def test_a_second_writer_is_refused_naming_the_holder(tmp_path, no_simulation, command):
    out = tmp_path / "busy"
    out.mkdir()
    holder = hold_lock(out)
    try:
        refused([*command, "--out", out], "in use by another smcarm command",
                f"(PID {holder.pid})")
    finally:
        holder.kill()
        holder.wait()


CONCURRENT = {
    "sweep": (["sweep", "thesis-corrected", "--vary", "friction.coulomb=uniform(4,8)",
               "--samples", "40", "--controller", "smc", "--workers", "1", "--quiet", "--set",
               "simulation.preset=converged", "--set", "simulation.t_final=4"],
              "samples.parquet"),
    "tune": (["tune", "physical", "--controller", "smc", "--trials", "40", "--seed", "1",
              "--workers", "1", "--quiet", "--set", "simulation.t_final=2"], "trials.csv"),
}


def _table(path: Path):
    import pandas as pd
    return pd.read_parquet(path) if path.suffix == ".parquet" else pd.read_csv(path)


@pytest.mark.slow
@pytest.mark.parametrize("command", CONCURRENT)
def test_two_concurrent_studies_on_one_folder(tmp_path, command):
    """The second sweep (tune) is refused while the first runs, naming the first's PID;
    the first completes, and its table equals that of a study nobody disturbed."""
    import pandas as pd

    argv, table = CONCURRENT[command]
    out = tmp_path / "study"
    env = {**os.environ, "PYTHONPATH": str(Path(output_folder.__file__).parent.parent)}
    first = subprocess.Popen([sys.executable, "-m", "smcarm", *argv, "--out", str(out)],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env,
                             start_new_session=True)
    try:
        end = time.monotonic() + 120
        while time.monotonic() < end:
            lock = out / output_folder.LOCK
            if lock.exists() and lock.read_text().strip():
                break
            assert first.poll() is None, first.communicate()
            time.sleep(0.05)
        line = refused([*argv, "--out", out, "--resume"], "in use by another smcarm command")
        assert f"(PID {first.pid})" in line
        assert first.poll() is None, "the first study ended before the second was refused"
        _, err = first.communicate(timeout=600)
        assert first.returncode == 0, err
    finally:
        if first.poll() is None:
            os.killpg(first.pid, 9)
            first.wait()
    rc, _, err = call([*argv, "--out", tmp_path / "undisturbed"])
    assert rc == 0, err
    pd.testing.assert_frame_equal(_table(out / table), _table(tmp_path / "undisturbed" / table))


def test_a_dead_holders_lock_is_taken_over(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    (out / output_folder.LOCK).write_text(f"{dead.pid}\n")
    with output_folder.OutputFolder(out, {"command": "sweep", "key": None}):
        assert (out / output_folder.LOCK).read_text().strip() == str(os.getpid())


# -- paths in a scenario are relative to the scenario file ------------------------------------

def two_link_urdf(m1: float, m2: float) -> str:
    def link(name, m):
        return (f'<link name="{name}"><inertial><origin xyz="0.5 0 0"/><mass value="{m}"/>'
                f'<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>'
                f'</inertial></link>')

    def joint(name, parent, child, x):
        return (f'<joint name="{name}" type="revolute"><parent link="{parent}"/>'
                f'<child link="{child}"/><origin xyz="{x} 0 0"/><axis xyz="0 1 0"/>'
                f'<limit lower="-3" upper="3" effort="100" velocity="10"/></joint>')
    return ('<?xml version="1.0"?><robot name="two"><link name="base"/>'
            + joint("j1", "base", "a", 0) + link("a", m1) + joint("j2", "a", "b", 1)
            + link("b", m2) + "</robot>")


#: What the URDF and xacro scenarios share after their [arm]: a short SMC run.
SHORT_SMC_RUN = """\
[reference]
kind = "sinusoid"
amplitude = 0.1
[simulation]
preset = "hardware-1k"
t_final = 0.5
[controllers.smc]
K = 5.0
"""
URDF_SCENARIO = """\
name = "urdf-arm"
[arm]
urdf = "good.urdf"
base = "base"
tip = "b"
""" + SHORT_SMC_RUN + """\
[sweep]
samples = 3
[sweep.vary]
"friction.viscous" = "uniform(0.5, 1.5)"
"""


def urdf_scenario(tmp_path) -> tuple[Path, Path]:
    """The scenario with its URDF in one folder, and a decoy ``good.urdf`` (other masses)
    in another."""
    here, decoy = tmp_path / "project", tmp_path / "elsewhere"
    here.mkdir()
    decoy.mkdir()
    (here / "good.urdf").write_text(two_link_urdf(1.0, 1.5))
    (decoy / "good.urdf").write_text(two_link_urdf(7.0, 9.0))
    path = here / "arm.toml"
    path.write_text(URDF_SCENARIO)
    return path, decoy


def test_a_scenario_keeps_its_urdf_path_absolute(tmp_path, monkeypatch):
    from smcarm.study import runner
    path, decoy = urdf_scenario(tmp_path)
    monkeypatch.chdir(path.parent)
    sc = load("arm.toml")
    assert sc.arm.urdf == str(path.parent / "good.urdf")
    assert sc.raw["arm"]["urdf"] == str(path.parent / "good.urdf")
    monkeypatch.chdir(decoy)
    # a sample rebuilt from the raw data (what a sweep's worker does), in another folder
    resolved = sc.resolved(per_joint_lists=True)
    again = runner.build(sc.raw, {}, resolved, sc.source)
    assert list(again.plant.chain.masses) == list(sc.plant.chain.masses) == [1.0, 1.5]


def test_the_urdfs_content_is_in_the_scenario_key(tmp_path):
    from smcarm.study.sweep_folder import scenario_hash
    path, _ = urdf_scenario(tmp_path)
    sc = load(str(path))
    key, digest = output_folder.scenario_key(sc), scenario_hash(sc.resolved(), sc.files)
    (path.parent / "good.urdf").write_text(two_link_urdf(1.0, 1.6))
    changed = load(str(path))
    assert output_folder.scenario_key(changed) != key
    assert scenario_hash(changed.resolved(), changed.files) != digest


def test_a_urdf_error_names_the_field_and_the_file(tmp_path):
    path = scenario_file(tmp_path, '[arm]\nurdf = "absent.urdf"\n[controllers.smc]\n', "absent")
    line = refused(["show", path], f"arm.urdf ({tmp_path / 'absent.urdf'}): no such file")
    assert "arm./" not in line


@pytest.mark.parametrize("target", ["/dev/zero", "."])
def test_a_urdf_that_is_no_regular_file_is_refused_at_once(tmp_path, target):
    path = scenario_file(tmp_path, f'[arm]\nurdf = "{target}"\n[controllers.smc]\n', "dev")
    start = time.perf_counter()
    refused(["show", path], "arm.urdf (", "not a regular file")
    assert time.perf_counter() - start < 1.0


@pytest.mark.slow
def test_a_urdf_sweep_is_the_same_from_any_working_directory(tmp_path, monkeypatch):
    """From the scenario's folder, from a folder holding another ``good.urdf``, and on
    external workers started in that folder: one table."""
    import pandas as pd
    path, decoy = urdf_scenario(tmp_path)
    tables = []
    for cwd, out in ((path.parent, tmp_path / "s1"), (decoy, tmp_path / "s2")):
        monkeypatch.chdir(cwd)
        rc, _, err = call(["sweep", path if cwd == decoy else "arm.toml", "--workers", "1",
                           "--quiet", "--out", out])
        assert rc == 0, err
        tables.append(pd.read_parquet(out / "samples.parquet"))
    # on an external scheduler and worker whose working directory holds the decoy
    with external_cluster(decoy) as address:
        rc, _, err = call(["sweep", path, "--scheduler", address, "--plain-tcp", "--quiet",
                           "--out", tmp_path / "s3"])
    assert rc == 0, err
    tables.append(pd.read_parquet(tmp_path / "s3" / "samples.parquet"))
    pd.testing.assert_frame_equal(tables[0], tables[1])
    pd.testing.assert_frame_equal(tables[0], tables[2])
    assert (tables[0]["status"] == "ok").all()


# -- a xacro file is data: expanded, never run -------------------------------------------------

XACRO_DATA = Path(__file__).resolve().parent / "data" / "xacro"
XACRO_HEAD = '<?xml version="1.0"?>\n<robot name="t" xmlns:xacro="http://www.ros.org/wiki/xacro">\n'
XACRO_SCENARIO = """\
name = "xacro-arm"
[arm]
urdf = "xacro/arm3.urdf.xacro"
xacro_args = {tool_mass = "0.7"}
""" + SHORT_SMC_RUN


def xacro_scenario(tmp_path, text=XACRO_SCENARIO) -> Path:
    import shutil
    pytest.importorskip("xacro")
    shutil.copytree(XACRO_DATA, tmp_path / "xacro")
    path = tmp_path / "arm.toml"
    path.write_text(text)
    return path


def test_a_xacro_urdf_scenario_expands_with_its_arguments(tmp_path):
    sc = load(str(xacro_scenario(tmp_path)))
    assert sc.arm.urdf == str(tmp_path / "xacro" / "arm3.urdf.xacro")
    assert sc.arm.xacro_args == {"tool_mass": "0.7"}
    assert sc.arm.chain.masses[-1] == 0.8 + 0.7
    assert set(sc.files["arm.urdf.xacro"]) == {"arm3.urdf.xacro", "parts/box_link.xacro",
                                               "parts/limits.yaml"}
    # the resolved scenario loads back the same, its arguments a table
    shown = tmp_path / "shown.toml"
    rc, out, err = call(["show", tmp_path / "arm.toml"])
    assert rc == 0, err
    shown.write_text(out)
    again = load(str(shown))
    assert again.arm == sc.arm and again.files == sc.files


def test_the_xacro_files_are_in_the_urdf_scenario_key(tmp_path):
    """The expansion's URDF and every file it read: a changed include is another
    scenario, even where the URDF it gives is the same (a comment)."""
    from smcarm.study.sweep_folder import scenario_hash
    path = xacro_scenario(tmp_path)
    sc = load(str(path))
    keys = {output_folder.scenario_key(sc)}
    hashes = {scenario_hash(sc.resolved(), sc.files)}
    box = tmp_path / "xacro" / "parts" / "box_link.xacro"
    box.write_text(box.read_text().replace("<robot", "<!-- a comment -->\n<robot"))
    commented = load(str(path))
    assert commented.files["arm.urdf"] == sc.files["arm.urdf"]  # the same URDF
    limits = tmp_path / "xacro" / "parts" / "limits.yaml"
    limits.write_text(limits.read_text().replace("-170", "-160"))
    for changed in (commented, load(str(path)),
                    load(str(path), ['arm.xacro_args={tool_mass = "0.9"}'])):
        keys.add(output_folder.scenario_key(changed))
        hashes.add(scenario_hash(changed.resolved(), changed.files))
    assert len(keys) == len(hashes) == 4


@pytest.mark.parametrize("value, message", [
    ('"0.7"', 'arm.xacro_args must be a table of strings (name = "value"), got \'0.7\''),
    ("{tool_mass = 0.7}", "arm.xacro_args.tool_mass must be a string"),
    ('{"two words" = "1"}', "arm.xacro_args names 'two words', which is no xacro argument name"),
])
def test_bad_xacro_args_are_refused_naming_the_field(tmp_path, value, message):
    path = xacro_scenario(tmp_path, XACRO_SCENARIO.replace('{tool_mass = "0.7"}', value))
    line = refused(["show", path], message)
    assert line.startswith("smcarm: error: arm.toml:4: arm.xacro_args"), line


def test_xacro_args_without_a_xacro_urdf_are_refused(tmp_path):
    path = xacro_scenario(tmp_path, XACRO_SCENARIO.replace("arm3.urdf.xacro", "arm3.urdf"))
    refused(["show", path], "arm.xacro_args apply to a xacro file")


def test_a_failing_xacro_urdf_is_one_line_naming_the_field_and_file(tmp_path):
    path = xacro_scenario(tmp_path, XACRO_SCENARIO.replace('{tool_mass = "0.7"}', "{}"))
    (tmp_path / "xacro" / "parts" / "box_link.xacro").write_text(XACRO_HEAD + "<xacro:oops/></robot>")
    line = refused(["show", path], f"arm.urdf ({tmp_path / 'xacro' / 'arm3.urdf.xacro'}): xacro: "
                                   f"unknown macro name: xacro:oops")
    assert line.endswith(" (in parts/box_link.xacro)"), line


MARKER = "smcarm-xacro-ran"
#: xacro expressions and substitutions that reach outside the file, each refused by
#: smcarm with the reason; each would run or read with xacro 2.2.0 alone
HOSTILE_XACRO = {
    # $(eval) is Python's eval with the real builtins: this one writes a file
    "eval": ('<xacro:property name="p" value="${\'open%c\\\'' + MARKER + '\\\', \\\'w\\\'%c.write%c\\\'x'
             '\\\'%c\' % (40, 41, 40, 41)}"/><link name="$(eval ${p})"/>', "$(eval open("),
    # ${...} reaches every class of the process
    "subclasses": ('<link name="${len(python.vars(python.type)[\'_\' + \'_subclasses__\']'
                   '(python.type(0).mro()[-1]))}"/>', "calling 'vars' is not allowed"),
    "type": ('<link name="${python.type(0)}"/>', "calling 'type' is not allowed"),
    "attribute": ('<link name="${\'a\'.upper()}"/>', "'.upper' on a str"),
    "dunder": ('<link name="${__import__}"/>', "the name '__import__' is not allowed"),
    "lambda": ('<link name="${(lambda: 1)()}"/>', "a lambda is not allowed"),
    "comprehension": ('<link name="${[x for x in [1]]}"/>', "a comprehension is not allowed"),
    "function argument": ('<link name="${sorted([1], key=python.abs)}"/>',
                          "a function as an argument is not allowed"),
    "huge string": ('<link name="${\'x\' * 10**9}"/>', "a value of more than 1,000,000 items"),
    "huge number": ('<link name="${10**10**10}"/>', "a value of more than 1,000,000 items"),
    "huge sum": ('<link name="${python.sum([[1] * 10**6] * 10**6, [])}"/>',
                 "a value of more than 1,000,000 items"),
    "backtracking": ('<link name="${xacro.tokenize(\'x\' * 30, \'a](x+x+)+y[b\')}"/>',
                     "xacro.tokenize with separators"),
    "find": ('<xacro:include filename="$(find some_robot)/urdf/arm.xacro"/>',
             "$(find some_robot) is not allowed: smcarm reads no ROS package"),
    "env": ('<link name="$(env HOME)"/>', "$(env HOME) is not allowed"),
    "optenv": ('<link name="$(optenv HOME x)"/>', "$(optenv HOME x) is not allowed"),
    "cwd": ('<link name="$(cwd)"/>', "$(cwd) is not allowed"),
    "absolute include": ('<xacro:include filename="/etc/passwd"/>',
                         "xacro:include of '/etc/passwd' is outside the xacro file's folder"),
    "include above": ('<xacro:include filename="../secret.xacro"/>',
                      "xacro:include of '../secret.xacro' is outside the xacro file's folder"),
    "include through a link": ('<xacro:include filename="out/secret.xacro"/>',
                               "xacro:include of 'out/secret.xacro' is outside"),
    "wildcard include": ('<xacro:include filename="*.xacro"/>', "wildcards are not allowed"),
    "yaml outside": ('<link name="${xacro.load_yaml(\'/etc/hostname\')}"/>',
                     "xacro.load_yaml of '/etc/hostname' is outside the xacro file's folder"),
    "entities": ('<link name="&x;"/>', "a <!DOCTYPE> is not allowed in a xacro file"),
}


@pytest.mark.parametrize("case", HOSTILE_XACRO)
def test_a_hostile_xacro_urdf_is_refused_and_runs_nothing(tmp_path, monkeypatch, case):
    """Refused in one line naming the field, the file and what is not allowed; no file
    written, nothing of the file outside the folder read, xacro left as it was."""
    pytest.importorskip("xacro")
    import xacro
    body, reason = HOSTILE_XACRO[case]
    project = tmp_path / "project"
    project.mkdir()
    (tmp_path / "secret.xacro").write_text(XACRO_HEAD + '<link name="secret"/></robot>')
    (project / "out").symlink_to(tmp_path)
    head = XACRO_HEAD
    if case == "entities":
        head = head.replace("\n<robot", '\n<!DOCTYPE robot [<!ENTITY x "secret">]>\n<robot', 1)
    (project / "arm.urdf.xacro").write_text(head + body + "\n</robot>\n")
    path = scenario_file(project, '[arm]\nurdf = "arm.urdf.xacro"\n[controllers.smc]\n', "hostile")
    monkeypatch.chdir(tmp_path)  # where a relative write would land
    before = (xacro.safe_eval, xacro.eval_extension, xacro.parse, xacro.get_include_files)
    line = refused(["show", path], f"arm.urdf ({project / 'arm.urdf.xacro'}): xacro: ", reason)
    assert "secret" not in line.replace("secret.xacro", "")
    assert not (tmp_path / MARKER).exists() and not (project / MARKER).exists()
    assert (xacro.safe_eval, xacro.eval_extension, xacro.parse, xacro.get_include_files) == before


def test_the_hostile_eval_runs_with_xacro_alone(tmp_path, monkeypatch):
    """The payload above is live: xacro 2.2.0 on its own runs it (and writes the file)."""
    pytest.importorskip("xacro")
    import xacro
    monkeypatch.chdir(tmp_path)
    (tmp_path / "arm.xacro").write_text(XACRO_HEAD + HOSTILE_XACRO["eval"][0] + "</robot>")
    xacro.process_file(str(tmp_path / "arm.xacro"), verbosity=0)
    assert (tmp_path / MARKER).read_text() == "x"
    (tmp_path / "reach.xacro").write_text(XACRO_HEAD + HOSTILE_XACRO["subclasses"][0] + "</robot>")
    text = xacro.process_file(str(tmp_path / "reach.xacro"), verbosity=0).toprettyxml()
    assert int(text.split('link name="')[1].split('"')[0]) > 100  # every class of the process


def test_a_xacro_urdf_that_expands_without_end_is_stopped(tmp_path, monkeypatch):
    """A macro that calls another twice, 30 deep: 2**30 links, refused at the budget."""
    pytest.importorskip("xacro")
    from smcarm.model import xacro_expand
    monkeypatch.setattr(xacro_expand, "MAX_ELEMENTS", 2_000)
    body = '<xacro:macro name="m0"><link name="x"/></xacro:macro>' + "".join(
        f'<xacro:macro name="m{i}"><xacro:m{i - 1}/><xacro:m{i - 1}/></xacro:macro>'
        for i in range(1, 31)) + "<xacro:m30/>"
    (tmp_path / "arm.urdf.xacro").write_text(XACRO_HEAD + body + "</robot>")
    path = scenario_file(tmp_path, '[arm]\nurdf = "arm.urdf.xacro"\n[controllers.smc]\n', "bomb")
    start = time.perf_counter()
    refused(["show", path], "xacro: the expansion evaluates more than 2,000 elements")
    assert time.perf_counter() - start < 10.0


def test_an_impossible_urdf_inertia_is_one_warning_line(tmp_path):
    """On the command line: ``smcarm: warning: ...`` naming the link, and the command runs."""
    text = two_link_urdf(1.0, 1.5).replace(
        'ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>'
        '<joint name="j2"',
        'ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.03"/></inertial></link>'
        '<joint name="j2"', 1)
    (tmp_path / "good.urdf").write_text(text)
    path = tmp_path / "arm.toml"
    path.write_text(URDF_SCENARIO)
    rc, out, err = call(["show", path])
    assert rc == 0, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(f"smcarm: warning: {tmp_path / 'good.urdf'}: link 'a': principal "
                               f"moments of inertia 0.01, 0.01, 0.03 kg m^2 break the triangle "
                               f"inequality"), lines[0]
    rc, out, err = call(["show", scenario_file(tmp_path, URDF_SCENARIO.replace(
        "good.urdf", str(Path(__file__).resolve().parent / "data" / "arms" / "ur3_robot.urdf")).replace(
        'base = "base"\ntip = "b"\n', ""), "ur3")])
    assert rc == 0 and err == "", err  # a sound arm: not a word


# -- round trips -----------------------------------------------------------------------------

TUNE = ["tune.trials=7", 'tune.objective="IAE,TV"', 'tune.space.afstsmc.c="uniform(1, 50)"']


@pytest.mark.parametrize("preset", ["physical", "thesis-corrected"])
def test_show_writes_the_study_tables(tmp_path, preset):
    """smcarm show PRESET > p.toml; smcarm sweep p.toml sweeps the same (and tunes)."""
    from smcarm.study import spec, tuning
    rc, shown, err = call(["show", preset, *sum((["--set", s] for s in TUNE), [])])
    assert rc == 0, err
    path = tmp_path / "p.toml"
    path.write_text(shown)
    original, again = load(preset, TUNE), load(str(path))
    assert spec.resolve(again).canonical() == spec.resolve(original).canonical()
    assert (tuning.resolve(again, controller="afstsmc").canonical()
            == tuning.resolve(original, controller="afstsmc").canonical())
    assert tuning.resolve(again, controller="afstsmc").trials == 7


# -- one-line errors -----------------------------------------------------------------------------

def test_a_scenario_that_is_not_utf8_names_the_file(tmp_path):
    path = tmp_path / "latin1.toml"
    path.write_bytes('name = "bras-\u00e9l\u00e9gant"\n'.encode("latin-1"))
    refused(["show", path], "latin1.toml: not UTF-8 text")


@pytest.mark.parametrize("objective, message", [
    ("IAE/0", "division by zero"), ('IAE@"x"', "NAME@0.05"), ("IAE@0", "NAME@0.05"),
    ("IAE@true", "NAME@0.05")])
def test_bad_objectives_are_refused_before_any_run(tmp_path, no_simulation, objective, message):
    out = tmp_path / "out"
    refused(["tune", "physical", "--controller", "smc", "--objective", objective, "--out", out],
            "--objective", message)
    assert not out.exists()


def test_a_metric_that_is_zero_divides_to_no_score():
    from smcarm.study.tuning import Objective
    assert Objective("IAE/TV")({"IAE_1": 1.0, "TV_1": 0.0}) != Objective("IAE")(
        {"IAE_1": 1.0})  # NaN, not ZeroDivisionError


@pytest.mark.parametrize("setting, field", [
    ("plant.timestep=1e-300", "plant.timestep"), ("simulation.substeps=1000000000",
                                                  "simulation.substeps")])
def test_absurd_steps_are_refused_in_the_schema(setting, field, no_simulation):
    refused(["show", "physical", "--set", "plant.engine=mujoco", "--set", setting], field)


@pytest.mark.parametrize("command", [["sweep", "physical", *SHORT_STUDY],
                                     ["tune", "physical", "--controller", "smc", *SHORT_STUDY]],
                         ids=lambda c: c[0])
def test_a_study_out_under_a_file_is_refused(tmp_path, no_simulation, command):
    f = tmp_path / "file"
    f.write_text("x")
    line = refused([*command, "--out", f / "sub"], f"is under {f}, which is a file")
    assert "Errno" not in line
    refused([*command, "--out", f], "is a file, not a folder")


def test_tune_checks_its_folder_before_the_nominal_run(tmp_path, no_simulation):
    out = users_folder(tmp_path)
    refused(["tune", "physical", "--controller", "smc", "--out", out], "smcarm did not write")


def test_a_path_varied_twice_is_refused(no_simulation, tmp_path):
    refused(["sweep", "physical", "--vary", "friction.coulomb=uniform(4,8)", "--vary",
             "friction.coulomb=uniform(5,6)", "--out", tmp_path / "o"],
            "--vary friction.coulomb is given twice")


# -- limits refused at once -----------------------------------------------------------------------

LIMITS = [
    (["sweep", "physical", "--vary", "arm.masses[0]=grid(1,2,1000000000)"], "--vary arm.masses[0]",
     "1,000,000"),
    (["sweep", "physical", "--samples", "1000000000000"], "--samples", "1,000,000"),
    (["sweep", "physical", "--vary", "arm.masses[0]=grid(1,2,1000)", "--vary",
      "arm.masses[1]=grid(1,2,1001)", "--samples", "1"], "--vary: the sweep would have 1,001,000 samples",
     "1,000,000"),
    (["tune", "physical", "--controller", "smc", "--robust", "1000000000000"], "--robust",
     "1,000,000"),
    (["reproduce", "physical", "--robustness", "1000000000000"], "--robustness", "1,000,000"),
    (["run", "physical", "--set", "simulation.substeps=1000000000"], "simulation.substeps",
     "10,000"),
    (["sweep", "physical", "--workers", "100000"], "--workers", "8 per core"),
    (["tune", "physical", "--controller", "smc", "--workers", "100000"], "--workers",
     "8 per core"),
]


@pytest.mark.parametrize("argv, field, limit", LIMITS, ids=[" ".join(a[:3]) for a, _, _ in LIMITS])
def test_limits_are_refused_at_once(tmp_path, no_simulation, argv, field, limit):
    call(["show", "physical"])  # imports warm
    start = time.perf_counter()
    refused([*argv, "--out", tmp_path / "o"], field, limit)
    assert time.perf_counter() - start < 1.0
    assert not (tmp_path / "o").exists()


def test_a_scenario_nested_too_deep_is_one_line(tmp_path):
    path = tmp_path / "deep.toml"
    path.write_text("name = \"deep\"\nx = " + "[" * 100_000 + "]" * 100_000 + "\n")
    refused(["show", path], "deep.toml", "nested too deep")
    refused(["show", "physical", "--set", "x=" + "[" * 100_000 + "]" * 100_000],
            "--set x", "nested too deep")


@pytest.mark.parametrize("port", ["99999", "0"])
def test_a_scheduler_port_out_of_range_is_refused_at_once(tmp_path, no_simulation, port):
    start = time.perf_counter()
    refused(["sweep", "physical", "--scheduler", f"tcp://127.0.0.1:{port}", "--plain-tcp",
             "--out", tmp_path / "o"], "--scheduler", "a port is 1-65535")
    assert time.perf_counter() - start < 2.0
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("command", [["sweep", "physical"],
                                     ["tune", "physical", "--controller", "smc"]])
def test_plain_tcp_on_the_loopback_needs_the_flag(tmp_path, no_simulation, command):
    """Nothing authenticates a tcp:// scheduler's clients: refused unless asked for."""
    refused([*command, "--scheduler", "tcp://127.0.0.1:8786", "--out", tmp_path / "o"],
            "--scheduler", "--plain-tcp")
    assert not (tmp_path / "o").exists()


def test_too_many_trials_are_refused_at_once(tmp_path, no_simulation):
    start = time.perf_counter()
    refused(["tune", "physical", "--controller", "smc", "--trials", "100000000", "--out",
             tmp_path / "o"], "--trials", "100,000")
    assert time.perf_counter() - start < 1.0
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("config,pem,message", [
    (b'ca_file = "\xff"\n', None, "not UTF-8 text (byte 0xff at offset 11)"),
    (b'ca_file = "a.pem"\ncert = "a.pem"\nkey = "a.pem"\n', b"\xff\xfe not a certificate",
     "is not PEM text"),
], ids=["config-not-utf8", "file-not-pem"])
def test_a_bad_tls_file_is_named_in_one_line(tmp_path, no_simulation, config, pem, message):
    (tmp_path / "tls.toml").write_bytes(config)
    if pem is not None:
        (tmp_path / "a.pem").write_bytes(pem)
    refused(["sweep", "physical", "--scheduler", "tls://127.0.0.1:8786", "--tls-config",
             tmp_path / "tls.toml", "--out", tmp_path / "o"], "--tls-config", message)
