"""A xacro file read as a URDF: expanded first (macros, properties, an include, a YAML
file, arguments), to exactly the chain of the same arm written as a plain URDF, with
Pinocchio's dynamics; a failing expansion is one line naming the file and xacro's
reason. What a hostile xacro file is refused: tests/test_hostile_inputs.py."""

from __future__ import annotations

import dataclasses
import shutil
import warnings
from pathlib import Path

import numpy as np
import pytest

from smcarm import Arm
from smcarm.model.urdf import chain_from_urdf
from smcarm.model.xacro_expand import XacroWarning, expand

pytest.importorskip("xacro")

XACRO = Path(__file__).resolve().parents[1] / "data" / "xacro"
ARM3, PLAIN = XACRO / "arm3.urdf.xacro", XACRO / "arm3.urdf"
HEAD = '<?xml version="1.0"?>\n<robot name="t" xmlns:xacro="http://www.ros.org/wiki/xacro">\n'


def write(folder: Path, name: str, body: str) -> Path:
    path = folder / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(HEAD + body + "\n</robot>\n")
    return path


@pytest.fixture
def copy(tmp_path) -> Path:
    """arm3.urdf.xacro and its parts in a folder of their own, to change."""
    shutil.copytree(XACRO, tmp_path / "xacro")
    return tmp_path / "xacro" / ARM3.name


def test_the_expanded_chain_is_the_plain_urdfs_exactly():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        chain = chain_from_urdf(ARM3)
    plain = chain_from_urdf(PLAIN)
    assert chain == plain  # every field and the packed vector, bit for bit
    assert chain.joint_names == ("joint1", "joint2", "joint3")
    assert chain.joint_types == ("revolute", "revolute", "prismatic")
    assert (chain.base, chain.tip) == ("base_link", "tool")
    np.testing.assert_array_equal(chain.limits[:2], np.radians([[-170.0, 170.0], [-120.0, 120.0]]))
    assert Arm(urdf=str(ARM3)).chain == Arm(urdf=str(PLAIN)).chain


def test_the_expanded_collision_shapes_are_the_plain_urdfs():
    from smcarm.task.geometry import arm_geometry

    ours, plain = arm_geometry(Arm(urdf=str(ARM3))), arm_geometry(Arm(urdf=str(PLAIN)))
    assert len(ours.shapes) == len(plain.shapes) == 4
    for a, b in zip(ours.shapes, plain.shapes, strict=True):
        assert (a.body, a.link, a.shape, a.fallback) == (b.body, b.link, b.shape, b.fallback)
        np.testing.assert_array_equal(a.rotation, b.rotation)
        np.testing.assert_array_equal(a.translation, b.translation)


def test_arguments_reach_the_expansion():
    heavy = chain_from_urdf(ARM3, xacro_args={"tool_mass": "0.7"})
    assert heavy.masses[-1] == 0.8 + 0.7
    assert chain_from_urdf(ARM3).masses[-1] == 0.8 + 0.5  # the default
    bare = Arm.from_urdf(ARM3, xacro_args={"with_tool": "false"}).chain
    assert bare.tip == "link3" and bare.masses[-1] == 0.8
    assert Arm(urdf=str(ARM3), xacro_args={"tool_mass": "0.7"}).chain == heavy


def test_the_expanded_arm_against_pinocchio():
    """M, C and G of the chain read from the xacro file against Pinocchio's model built
    from the expanded text itself (its own URDF parser), 1e-9 relative."""
    pin = pytest.importorskip("pinocchio")
    from _rigid_body import Ours, assert_close, states

    chain = chain_from_urdf(ARM3, xacro_args={"tool_mass": "0.9"})
    model = pin.buildModelFromXML(expand(ARM3, {"tool_mass": "0.9"}).text)
    assert tuple(model.names[1:]) == chain.joint_names
    data, ours = model.createData(), Ours(chain)
    for q, dq, _ in states(chain, 11, n=16):
        m = pin.crba(model, data, q)
        assert_close(ours.mass_matrix(q), np.triu(m) + np.triu(m, 1).T, "M")
        assert_close(ours.coriolis_matrix(q, dq), pin.computeCoriolisMatrix(model, data, q, dq), "C")
        assert_close(ours.gravity(q), pin.computeGeneralizedGravity(model, data, q), "G")


def test_a_changed_include_or_yaml_file_is_read_again(copy):
    before = chain_from_urdf(copy)
    limits = copy.parent / "parts" / "limits.yaml"
    limits.write_text(limits.read_text().replace("-170", "-160"))
    after = chain_from_urdf(copy)
    assert after.limits[0, 0] == pytest.approx(np.radians(-160.0))
    assert before.limits[0, 0] == pytest.approx(np.radians(-170.0))
    box = copy.parent / "parts" / "box_link.xacro"
    box.write_text(box.read_text().replace("/ 12}", "/ 6}"))
    assert chain_from_urdf(copy).masses.tolist() == after.masses.tolist()
    assert chain_from_urdf(copy).inertias[0, 0, 0] != after.inertias[0, 0, 0]


def test_the_expansion_lists_every_file_it_read(copy):
    sources = dict(expand(copy).sources)
    assert list(sources) == ["arm3.urdf.xacro", "parts/box_link.xacro", "parts/limits.yaml"]
    assert all(len(digest) == 64 for digest in sources.values())


# -- one line naming the file and xacro's reason -------------------------------------------

FAILING = {
    "unknown macro": ('<xacro:nope/>', "unknown macro name: xacro:nope"),
    "not XML": ('<link name="a">', "not an XML file"),
    "missing include": ('<xacro:include filename="parts/absent.xacro"/>',
                        "cannot read parts/absent.xacro"),
    "undefined property": ('<link name="${radius}"/>', "name 'radius' is not defined"),
    "undefined argument": ('<link name="$(arg side)"/>', "undefined argument 'side'"),
    "division by zero": ('<link name="${1 / 0}"/>', "division by zero"),
    "a macro calling itself": ('<xacro:macro name="m"><xacro:m/></xacro:macro><xacro:m/>',
                               "nested too deeply"),
    "missing parameter": ('<xacro:macro name="m" params="a"><link name="${a}"/></xacro:macro>'
                          '<xacro:m/>', "Undefined parameters [a]"),
}


@pytest.mark.parametrize("case", FAILING)
def test_a_failing_expansion_is_one_line_naming_the_file(tmp_path, case):
    body, reason = FAILING[case]
    path = write(tmp_path, "arm.xacro", body)
    with pytest.raises(ValueError) as info:
        chain_from_urdf(path)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(f"{path}: xacro: ") and reason in message, message


def test_an_error_in_an_include_names_the_include(tmp_path):
    write(tmp_path, "parts/bad.xacro", '<link name="${1 +}"/>')
    path = write(tmp_path, "arm.xacro", '<xacro:include filename="parts/bad.xacro"/>')
    with pytest.raises(ValueError, match=r"arm\.xacro: xacro: invalid expression \$\{1 \+\} .*"
                                         r" \(in parts/bad\.xacro\)$"):
        chain_from_urdf(path)


def test_an_arm_from_a_failing_xacro_file_names_the_field(tmp_path):
    path = write(tmp_path, "arm.urdf.xacro", "<xacro:nope/>")
    with pytest.raises(ValueError, match=rf"^urdf \({path}\): xacro: unknown macro name"):
        Arm(urdf=str(path))


def test_a_xacro_file_not_named_xacro_says_so(tmp_path):
    """What read as "a URDF tree has one root link, this has 0 ()" before."""
    path = tmp_path / "arm.urdf"
    shutil.copy(ARM3, path)
    with pytest.raises(ValueError, match=r"a xacro file \(<xacro:arg>\) with a name that does not "
                                         r"end in \.xacro: name it arm\.urdf\.xacro"):
        chain_from_urdf(path)


def test_what_a_xacro_file_says_is_a_warning(tmp_path):
    path = write(tmp_path, "arm.xacro", '<link name="b${xacro.warning(\'draft model\')}"/>'
                 '<link name="a"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" '
                 'iyy="1" iyz="0" izz="1"/></inertial></link><joint name="j" type="revolute">'
                 '<parent link="b"/><child link="a"/><axis xyz="0 0 1"/></joint>')
    with pytest.warns(XacroWarning, match=rf"{path}: xacro: draft model"):
        chain_from_urdf(path)


# -- xacro_args --------------------------------------------------------------------------------

@pytest.mark.parametrize("args, message", [
    ("tool_mass=0.7", r"xacro_args must be a table of strings \(name = \"value\"\)"),
    ({"tool_mass": 0.7}, r"xacro_args.tool_mass must be a string .*got 0.7"),
    ({"two words": "1"}, r"xacro_args names 'two words', which is no xacro argument name"),
])
def test_xacro_args_are_a_table_of_strings(args, message):
    with pytest.raises(ValueError, match=message):
        Arm(urdf=str(ARM3), xacro_args=args)


def test_xacro_args_apply_to_a_xacro_file():
    with pytest.raises(ValueError, match=r"xacro_args apply to a xacro file .*'[^']*arm3\.urdf'"):
        Arm(urdf=str(PLAIN), xacro_args={"tool_mass": "0.7"})
    with pytest.raises(ValueError, match=r"xacro_args apply to a xacro file"):
        Arm(robot="ur5", xacro_args={})
    with pytest.raises(ValueError, match=r"xacro_args apply to a xacro file"):
        chain_from_urdf(PLAIN, xacro_args={"tool_mass": "0.7"})


def test_an_arm_with_xacro_args_stays_hashable_and_equal():
    a = Arm(urdf=str(ARM3), xacro_args={"tool_mass": "0.7"})
    b = dataclasses.replace(a)
    assert a == b and hash(a.xacro_args) == hash(b.xacro_args)
    with pytest.raises(TypeError):
        a.xacro_args["tool_mass"] = "1"
    import pickle
    assert pickle.loads(pickle.dumps(a.xacro_args)) == {"tool_mass": "0.7"}
