"""Reading a chain from a URDF: what is kept, what is lumped, the defaults, and a
one-line error naming the file for every way a file can be wrong.

The dynamics of what is read are checked against Pinocchio and MuJoCo elsewhere
(test_rbda_against_*); here the chain's fields are checked against numbers
worked out by hand from the files.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from _rigid_body import URDF_ARMS, write_mixed

from smcarm.model.robots import DATA, shipped
from smcarm.model.urdf import chain_from_urdf

INERTIAL = ('<inertial><origin xyz="{x} 0 0"/><mass value="{m}"/>'
            '<inertia ixx="{i}" ixy="0" ixz="0" iyy="{i}" iyz="0" izz="{i}"/></inertial>')


def urdf(body: str) -> str:
    return f'<?xml version="1.0"?>\n<robot name="t">{body}</robot>'


def link(name, m=1.0, x=0.0, i=0.01):
    return f'<link name="{name}">' + (INERTIAL.format(x=x, m=m, i=i) if m is not None else "") + "</link>"


def joint(name, parent, child, kind="revolute", xyz="0 0 0", rpy="0 0 0", axis="0 0 1"):
    return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="{xyz}" rpy="{rpy}"/><axis xyz="{axis}"/></joint>')


TWO_LINK = (link("base", m=None) + joint("j1", "base", "a") + link("a", x=0.5)
            + joint("j2", "a", "b", xyz="1 0 0") + link("b", x=0.4))


def write(tmp_path, text, name="robot.urdf"):
    path = tmp_path / name
    path.write_text(text)
    return path


# -- the shipped files ----------------------------------------------------------------


def test_ur5_chain():
    c = shipped("ur5")
    assert c.joint_names == ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint",
                             "wrist_1_joint", "wrist_2_joint", "wrist_3_joint")
    assert (c.base, c.tip) == ("base_link", "tool0")
    assert c.masses.tolist() == [3.7, 8.393, 2.275, 1.219, 1.219, 0.1879]
    np.testing.assert_array_equal(c.gravity, (0.0, 0.0, -9.81))
    assert c.limits[2].tolist() == [-3.14159265359, 3.14159265359]


def test_panda_keeps_the_hand_and_fingers_in_the_last_body():
    c = shipped("panda")
    assert c.n_joints == 7 and (c.base, c.tip) == ("panda_link0", "panda_link8")
    # link 7 (0.735522) + hand (0.73) + two fingers (0.015 each), all below panda_link7
    assert c.masses[-1] == pytest.approx(0.735522 + 0.73 + 2 * 0.015, rel=1e-15)
    # link 7's com (0.010517, -0.004252, 0.061597); the hand's (-0.01, 0, 0.03) turned by -pi/4
    # about z and lifted by 0.107; the fingers at rest at z = 0.107 + 0.0584 on the axis
    h = 0.5 ** 0.5 * np.array([-0.01, 0.01, 0.0]) + [0, 0, 0.107 + 0.03]
    expected = (0.735522 * np.array([0.010517, -0.004252, 0.061597]) + 0.73 * h
                + 0.03 * np.array([0.0, 0.0, 0.107 + 0.0584])) / c.masses[-1]
    np.testing.assert_allclose(c.coms[-1], expected, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(c.tip_translation, (0.0, 0.0, 0.107))


def test_meshes_need_not_exist(tmp_path):
    chain = chain_from_urdf(write_mixed(tmp_path), base="base", tip="tool")
    assert chain.joint_types == ("revolute", "prismatic", "revolute", "revolute", "revolute")
    # continuous j3: no limits; prismatic j2 keeps its own
    assert chain.limits[2].tolist() == [-math.inf, math.inf]
    assert chain.limits[1].tolist() == [-0.2, 0.3]


# -- defaults -------------------------------------------------------------------------


def test_default_base_is_the_root_and_tip_the_single_leaf(tmp_path):
    text = urdf(TWO_LINK + joint("tool_joint", "b", "tool", kind="fixed", xyz="0.4 0 0")
                + link("tool", m=None))
    c = chain_from_urdf(write(tmp_path, text))
    assert (c.base, c.tip) == ("base", "tool")
    np.testing.assert_array_equal(c.tip_translation, (0.4, 0.0, 0.0))


def test_default_tip_is_the_end_of_the_moving_joints_when_leaves_branch():
    c = chain_from_urdf(URDF_ARMS["ur5"][0])  # root world; wrist_3_link carries ee_link and tool0
    assert (c.base, c.tip, c.n_joints) == ("world", "wrist_3_link", 6)


@pytest.mark.parametrize("path, ends", [(DATA / "panda.urdf", "'panda_leftfinger', 'panda_rightfinger'")])
def test_branching_moving_joints_need_a_tip(path, ends):
    with pytest.raises(ValueError, match=f"end in 2 links \\({ends}\\); pass tip="):
        chain_from_urdf(path)


def test_gravity_magnitude_or_vector(tmp_path):
    path = write(tmp_path, urdf(TWO_LINK))
    np.testing.assert_array_equal(chain_from_urdf(path, gravity=3.7).gravity, (0, 0, -3.7))
    np.testing.assert_array_equal(chain_from_urdf(path, gravity=(1, 2, 3)).gravity, (1, 2, 3))
    with pytest.raises(ValueError, match="gravity"):
        chain_from_urdf(path, gravity=-1.0)


# -- lumping and re-orientation, by hand -----------------------------------------------


def test_fixed_and_off_chain_bodies_are_lumped_by_the_parallel_axis_theorem(tmp_path):
    # body a: 1 kg at x = 0.5 on a, plus 2 kg on a fixed child at x = 1.1 (0.2 + 0.9),
    # plus 0.5 kg on a locked revolute branch at x = 0.2 + 0.3; tip b moves alone
    text = urdf(link("base", m=None) + joint("j1", "base", "a") + link("a", m=1.0, x=0.5, i=0.01)
                + joint("f", "a", "a2", kind="fixed", xyz="0.2 0 0") + link("a2", m=2.0, x=0.9, i=0.02)
                + joint("side", "a", "s", xyz="0.2 0 0", axis="1 0 0") + link("s", m=0.5, x=0.3, i=0.0)
                + joint("j2", "a", "b", xyz="1 0 0") + link("b", x=0.4))
    c = chain_from_urdf(write(tmp_path, text), tip="b")
    assert c.joint_names == ("j1", "j2")
    assert c.masses[0] == 3.5
    com = (1.0 * 0.5 + 2.0 * 1.1 + 0.5 * 0.5) / 3.5
    assert c.coms[0].tolist() == pytest.approx([com, 0.0, 0.0], abs=1e-15)
    # about the com: own inertias plus m d^2 on the y and z axes (points on the x axis)
    spread = 1.0 * (0.5 - com) ** 2 + 2.0 * (1.1 - com) ** 2 + 0.5 * (0.5 - com) ** 2
    np.testing.assert_allclose(np.diag(c.inertias[0]), [0.03, 0.03 + spread, 0.03 + spread],
                               rtol=1e-14)


@pytest.mark.parametrize("axis", ["0 0 1", "0 0 -1", "0 1 0", "1 0 0", "0 -1 0", "0.48 0.6 0.64",
                                  "0 0 2"])
def test_every_axis_becomes_local_z(tmp_path, axis):
    """The joint frame is re-oriented so that its +z is the URDF axis: the rotation
    into the parent maps e_z to that (unit) axis; an axis-aligned one exactly."""
    text = urdf(link("base", m=None) + joint("j", "base", "a", axis=axis, rpy="0 0 0") + link("a"))
    c = chain_from_urdf(write(tmp_path, text))
    a = np.array(axis.split(), dtype=float)
    a /= np.linalg.norm(a)
    aligned = np.count_nonzero(a) == 1
    atol = 0.0 if aligned else 4 * np.finfo(float).eps  # a few roundings in Rodrigues' formula
    np.testing.assert_allclose(c.rotations[0] @ [0, 0, 1], a, rtol=0, atol=atol)
    if aligned:
        assert set(np.unique(c.rotations[0])) <= {-1.0, 0.0, 1.0}
    # the tip frame is the child link's own, whatever the re-orientation
    np.testing.assert_allclose(c.rotations[0] @ c.tip_rotation, np.eye(3), rtol=0, atol=atol)


# -- errors: one line, naming the file ------------------------------------------------


ERRORS = {
    "not XML": ("<robot name='t'><link", {}, "not an XML file"),
    "not a URDF": ("<?xml version='1.0'?><sdf version='1.6'/>", {}, "not a URDF (root element <sdf>"),
    "unknown base": (urdf(TWO_LINK), dict(base="bse"), "unknown base link 'bse'; did you mean 'base'"),
    "unknown tip": (urdf(TWO_LINK), dict(tip="c"), "unknown tip link 'c'"),
    "tip not below base": (urdf(TWO_LINK), dict(base="b", tip="a"),
                           "tip link 'a' is not below base link 'b'"),
    "tip is base": (urdf(TWO_LINK), dict(base="a", tip="a"), "tip link 'a' is not below base link 'a'"),
    "floating on chain": (urdf(link("base", m=None) + joint("free", "base", "a", kind="floating")
                               + link("a") + joint("j", "a", "b") + link("b")), {},
                          "joint 'free' on the chain from 'base' to 'b' is 'floating'"),
    "planar on chain": (urdf(link("base", m=None) + joint("p", "base", "a", kind="planar")
                             + link("a") + joint("j", "a", "b") + link("b")), {},
                        "joint 'p' on the chain from 'base' to 'b' is 'planar'"),
    "unknown type on chain": (urdf(link("base", m=None) + joint("h", "base", "a", kind="helical")
                                   + link("a") + joint("j", "a", "b") + link("b")), {},
                              "joint 'h' on the chain from 'base' to 'b' is 'helical'"),
    "zero mass": (urdf(link("base") + joint("j1", "base", "a") + link("a", m=0.0, i=0.0)
                       + joint("j2", "a", "b") + link("b", m=None)), {},
                  "no mass on the chain from 'base' to 'b'"),
    "no moving joint": (urdf(link("base") + joint("f", "base", "a", kind="fixed") + link("a")), {},
                        "no revolute or prismatic joint below link 'base'"),
    "unknown link in joint": (urdf(link("base") + joint("j", "base", "nowhere")), {},
                              "joint 'j' names unknown child link 'nowhere'"),
    "two roots": (urdf(link("base") + link("other") + joint("j", "base", "a") + link("a")), {},
                  "one root link, this has 2"),
    "bad inertia": (urdf(link("base", m=None) + joint("j", "base", "a")
                         + '<link name="a"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" '
                           'iyy="1" iyz="0" izz="-1"/></inertial></link>'), {},
                    "link 'a' inertia must be positive semi-definite"),
    "negative mass": (urdf(link("base", m=None) + joint("j", "base", "a") + link("a", m=-1.0)), {},
                      "link 'a' mass must be a finite number >= 0"),
    "bad number": (urdf(link("base", m=None) + joint("j", "base", "a") + link("a", m="heavy")), {},
                   "not a valid URDF"),
    "zero axis": (urdf(link("base", m=None) + joint("j", "base", "a", axis="0 0 0") + link("a")), {},
                  "joint 'j' axis must be 3 finite numbers, not all zero"),
}


@pytest.mark.parametrize("case", ERRORS)
def test_bad_urdf_fails_in_one_line_naming_the_file(tmp_path, case):
    text, kwargs, expected = ERRORS[case]
    path = write(tmp_path, text)
    with pytest.raises(ValueError) as info:
        chain_from_urdf(path, **kwargs)
    message = str(info.value)
    assert message.startswith(f"{path}: ") and "\n" not in message, message
    assert expected in message, message


def test_missing_file(tmp_path):
    path = tmp_path / "absent.urdf"
    with pytest.raises(ValueError, match=f"^{path}: no such file$"):
        chain_from_urdf(path)


def test_joints_off_the_chain_may_be_of_any_type(tmp_path):
    """A floating joint off the chain is locked at identity like any other."""
    text = urdf(TWO_LINK + joint("loose", "a", "c", kind="floating", xyz="0 1 0") + link("c", m=2.0))
    c = chain_from_urdf(write(tmp_path, text), tip="b")
    assert c.masses[0] == 3.0
    assert c.coms[0].tolist() == pytest.approx([0.5 / 3, 2.0 / 3, 0.0], abs=1e-15)
