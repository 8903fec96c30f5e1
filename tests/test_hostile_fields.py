"""Every field of every shipped scenario, given values that no field of its kind accepts:
refused before any work, in one line naming the field (exit 2 on the command line).

The cases are generated from the scenarios themselves: each leaf of a preset's resolved
scenario (`Scenario.resolved`, with per-joint lists) gets bad values chosen by what the
leaf holds -- a string where a number goes, NaN, a list of the wrong length, a table,
an unknown choice -- and every table gets an unknown key. A field added to the schema
appears in `resolved()` and so joins this table without anyone writing its cases.
"""

from __future__ import annotations

import dataclasses

import pytest

from cli_helpers import call, one_line_error
from smcarm import experiment
from smcarm.scenario import load, preset_names
from smcarm.study.runner import leaves

#: free text: any string is a valid value (a name has its own rule, tested in
#: test_hostile_inputs)
FREE_TEXT = {"name", "description"}


def _objects(sc) -> dict[str, object]:
    """Table path -> the object whose dataclass fields it holds (for per-joint metadata)."""
    out = {"arm": sc.arm, "friction": sc.friction, "disturbance": sc.disturbance,
           "noise": sc.noise, "mismatch": sc.mismatch, "initial": sc.initial,
           "reference": sc.reference, "sensors": sc.sensors, "motors": sc.motors,
           "simulation": sc.settings, "metrics": sc.metrics, "outputs": sc.outputs,
           "plant": sc.engine}
    out.update({f"controllers.{label}": c for label, c in sc.controllers.items()})
    return {k: v for k, v in out.items() if v is not None}


def _per_joint(objects, key: str) -> bool:
    table, _, name = key.rpartition(".")
    obj = objects.get(table)
    if obj is None or not dataclasses.is_dataclass(obj):
        return False
    return any(f.name == name and f.metadata.get("per_joint") for f in dataclasses.fields(obj))


def _number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def bad_values(key: str, value, per_joint: bool, n: int) -> list[str]:
    """TOML literals that no field holding ``value`` accepts."""
    if isinstance(value, bool):
        return ["3", '"yes"', "[true]"]
    if isinstance(value, int):
        return ['"x"', "true", "nan", "2.5", "[1]", "{a = 1}"]
    if isinstance(value, float):
        return ['"x"', "true", "nan", "[1.0, 2.0]", "{a = 1}"]
    if isinstance(value, str):
        out = ["1.5", "true", "[]", "{a = 1}"]
        return out if key.rpartition(".")[2] in FREE_TEXT else [*out, '"no-such-choice"']
    if isinstance(value, list) and value and all(map(_number, value)):
        out = ['["x"]', "[true]", "[" + ", ".join(["nan"] * len(value)) + "]", '"x"']
        return [*out, "[" + ", ".join(["1.0"] * (n + 1)) + "]"] if per_joint else out
    if isinstance(value, list) and value and all(isinstance(x, str) for x in value):
        return ["[1]", "[[]]", "3"]
    if isinstance(value, list) and value and all(isinstance(x, dict) for x in value):
        return ["[1]", "3", '"x"']
    return []


def _tables(data: dict, prefix: str = ""):
    for k, v in data.items():
        if isinstance(v, dict):
            path = f"{prefix}{k}"
            yield path
            yield from _tables(v, path + ".")


def cases() -> list:
    """(preset, key, bad literal) for every field of the presets, each field path once
    (on the first preset that has it)."""
    out, seen = [], set()
    for preset in preset_names():
        sc = load(preset)
        objects = _objects(sc)
        resolved = sc.resolved(per_joint_lists=True)
        for key, value in leaves(resolved).items():
            if key in seen:
                continue
            seen.add(key)
            for bad in bad_values(key, value, _per_joint(objects, key), sc.n_joints):
                out.append(pytest.param(preset, key, bad, id=f"{preset}:{key}={bad}"))
        for table in _tables(resolved):
            key = f"{table}.no_such_field"
            if key not in seen:
                seen.add(key)
                out.append(pytest.param(preset, key, "1", id=f"{preset}:{key}"))
    return out


CASES = cases()


def _names_the_field(message: str, key: str, bad: str) -> bool:
    name = key.rpartition(".")[2]
    if name in message:
        return True
    # a wrong count of a per-joint list that sets the joint count (a planar arm's
    # masses) is named as the count the other lists then miss
    return bad.count(",") > 0 and "per joint" in message


def test_the_table_covers_every_kind_of_field():
    """The generator reaches every table of the schema and every kind of value."""
    keys = {c.values[1] for c in CASES}
    tables = {k.split(".")[0] for k in keys}
    assert {"arm", "friction", "disturbance", "noise", "mismatch", "initial", "reference",
            "task", "simulation", "metrics", "outputs", "plant", "sensors", "motors",
            "controllers"} <= tables, tables
    assert len(CASES) > 500, len(CASES)


@pytest.mark.parametrize("preset,key,bad", CASES)
def test_a_bad_value_is_refused_naming_its_field(preset, key, bad):
    with pytest.raises(ValueError) as info:
        sc = load(preset, [f"{key}={bad}"])
        experiment.plan_scenario(sc, list(sc.controllers))  # the cross-field checks
    message = str(info.value)
    assert "\n" not in message, message
    assert _names_the_field(message, key, bad), message


@pytest.mark.parametrize("preset,key,bad", [c for c in CASES if c.values[0] == "physical"])
def test_the_command_line_refuses_it_in_one_line(preset, key, bad, tmp_path, no_simulation):
    out = tmp_path / "out"
    rc, stdout, err = call(["run", preset, "--set", f"{key}={bad}", "--out", out, "--quiet"])
    assert rc == 2, (rc, stdout, err)
    line = one_line_error(err)
    assert line.startswith("smcarm: error: "), line
    assert _names_the_field(line, key, bad), line
    assert not out.exists()  # nothing written


@pytest.mark.parametrize("preset", ["panda", "ur5"])
@pytest.mark.parametrize("inertias", ["nan", "1.0", "[0.1, 0.1]"])
def test_planar_inertias_on_a_shipped_arm_are_refused(preset, inertias):
    """``arm.inertias`` belongs to a planar arm; a URDF or shipped arm's links carry
    their own, so a value there would be silently unused (it is not in their resolved
    scenario, so the generated table above cannot give it)."""
    assert "inertias" not in load(preset).resolved()["arm"]
    with pytest.raises(ValueError, match=r"arm\.inertias apply to a planar arm"):
        load(preset, [f"arm.inertias={inertias}"])
    assert load(preset, ["arm.inertias=0"]).arm == load(preset).arm
