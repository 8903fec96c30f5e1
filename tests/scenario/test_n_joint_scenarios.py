"""Scenarios for n joints: an [arm] from a URDF file beside the scenario, per-joint
lists checked against the arm with file:line errors, shipped robots."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

import smcarm
from smcarm.model import robots
from smcarm.scenario.schema import ScenarioError, load

DATA = Path(robots.__file__).parent / "data"

SCENARIO = """name = "my-arm"
[arm]
urdf = "arms/ur5.urdf"
base = "base_link"
tip = "tool0"

[friction]
viscous = {viscous}

[reference]
kind = "sinusoid"
amplitude = 0.1

[simulation]
preset = "hardware-1k"
t_final = 0.5

[controllers.smc]
K = 5.0
"""


def write(tmp_path, viscous="1.0"):
    (tmp_path / "arms").mkdir()
    shutil.copy(DATA / "ur5.urdf", tmp_path / "arms" / "ur5.urdf")
    path = tmp_path / "scenario.toml"
    path.write_text(SCENARIO.format(viscous=viscous))
    return path


def test_urdf_path_is_relative_to_the_scenario_file(tmp_path, monkeypatch):
    path = write(tmp_path)
    monkeypatch.chdir("/")  # the working directory does not matter
    scenario = load(str(path))
    assert scenario.n_joints == 6
    assert scenario.plant.joint_names[0] == "shoulder_pan_joint"
    r = smcarm.simulate_scenario(scenario, "smc")
    assert r.ok and r.q.shape[1] == 6


def test_a_per_joint_list_of_the_wrong_length_names_the_field_and_line(tmp_path):
    path = write(tmp_path, viscous="[1.0, 2.0]")
    with pytest.raises(ScenarioError, match=r"^scenario.toml:8: friction.viscous must hold one "
                                            r"number per joint \(6 for this arm\)"):
        load(str(path))


def test_an_armature_of_the_wrong_length_names_the_field_and_line(tmp_path):
    path = write(tmp_path)
    path.write_text(path.read_text().replace('tip = "tool0"\n', 'tip = "tool0"\narmature = [0.1, 0.2]\n'))
    with pytest.raises(ScenarioError, match=r"^scenario.toml:6: arm.armature must hold one "
                                            r"number per joint \(6 for this arm\), got 2"):
        load(str(path))


def test_an_armature_reaches_the_chain_of_a_urdf_arm(tmp_path):
    path = write(tmp_path)
    path.write_text(path.read_text().replace('tip = "tool0"\n', 'tip = "tool0"\narmature = 0.4\n'))
    scenario = load(str(path))
    assert scenario.plant.chain.armature.tolist() == [0.4] * 6


def test_resolved_scenario_loads_back_the_same(tmp_path):
    import tomllib

    from smcarm.scenario.schema import from_dict, to_toml

    scenario = load(str(write(tmp_path)))
    again = from_dict(tomllib.loads(to_toml(scenario)))
    assert again.resolved() == scenario.resolved()


@pytest.mark.parametrize("name,n", [("ur5", 6), ("panda", 7)])
def test_shipped_presets_have_their_joint_count(name, n):
    scenario = smcarm.load_scenario(name)
    assert scenario.n_joints == n
    assert len(scenario.initial.q) == n


def test_thesis_quirks_on_a_chain_are_refused():
    with pytest.raises(ScenarioError, match="quirks reproduce the thesis code on the two-link"):
        smcarm.load_scenario("ur5", ['controllers.smc.quirks=["coriolis-c21"]'])


def test_thesis_model_on_more_joints_is_refused():
    with pytest.raises(ScenarioError, match="model 'thesis-code' is the thesis's two-link"):
        smcarm.load_scenario("physical", ["arm.masses=[1, 1, 1]", "arm.lengths=[1, 1, 1]",
                                          "arm.inertias=0", "arm.model=thesis-code"])


@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_shipped_n_joint_presets_round_trip(name):
    import tomllib

    from smcarm.scenario.schema import from_dict, to_toml

    scenario = smcarm.load_scenario(name, ["mismatch.payload=0.5", "mismatch.mass_scale=0.9"])
    again = from_dict(tomllib.loads(to_toml(scenario)))
    assert again.resolved() == scenario.resolved()
    assert again.plant.chain == scenario.plant.chain  # the payload is in the plant
    assert again.model.chain == scenario.model.chain  # the scaling in the model
