"""A URDF's mimic joints are never read as independent, and a link whose moments of
inertia no rigid body has is named in a warning.

Mimic: a mimic joint on the chain follows its leader as a coupled joint, and so does one
off the chain that follows a joint on it (its body on a branch, `smcarm.model.coupled`;
their dynamics against Pinocchio: tests/model/test_mimic.py); one off the chain
following another off it is locked and lumped like any other.

Inertia: principal moments I1 <= I2 <= I3 with I1 + I2 < I3 (beyond TRIANGLE_TOL) warn
with the link's name and moments (MuJoCo refuses such a body); what check_inertia
refuses (not symmetric, not positive semi-definite) is still refused.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from _rigid_body import URDF_ARMS
from smcarm.model.chain import TRIANGLE_TOL, InertiaWarning
from smcarm.model.robots import DATA
from smcarm.model.urdf import chain_from_urdf

ARMS = Path(__file__).resolve().parents[1] / "data" / "arms"


def inertial(m, ixx, iyy, izz, ixy=0.0, ixz=0.0, iyz=0.0, xyz="0 0 0"):
    return (f'<inertial><origin xyz="{xyz}"/><mass value="{m}"/><inertia ixx="{ixx}" '
            f'ixy="{ixy}" ixz="{ixz}" iyy="{iyy}" iyz="{iyz}" izz="{izz}"/></inertial>')


def joint(name, kind, parent, child, xyz="0 0 0", axis="0 0 1", extra=""):
    limit = '<limit lower="-1" upper="1" effort="10" velocity="1"/>'
    return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="{xyz}"/><axis xyz="{axis}"/>{limit}{extra}</joint>')


#: A Panda-like arm: two revolute joints, a hand on a fixed joint, and two fingers on
#: prismatic joints, the second mimicking the first (as franka_description writes them).
FINGERS = ('<?xml version="1.0"?><robot name="gripper"><link name="base"/>'
           + joint("j1", "revolute", "base", "link1")
           + f'<link name="link1">{inertial(2.0, 0.02, 0.02, 0.01, xyz="0 0 0.1")}</link>'
           + joint("j2", "revolute", "link1", "link2", xyz="0 0 0.3", axis="0 1 0")
           + f'<link name="link2">{inertial(1.5, 0.01, 0.01, 0.005, xyz="0 0 0.15")}</link>'
           + '<joint name="hand_joint" type="fixed"><parent link="link2"/><child link="hand"/>'
             '<origin xyz="0 0 0.3"/></joint>'
           + f'<link name="hand">{inertial(0.73, 0.001, 0.0025, 0.0017, xyz="0 0 0.03")}</link>'
           + joint("finger_joint1", "prismatic", "hand", "left_finger", xyz="0 0 0.0584",
                   axis="0 1 0")
           + joint("finger_joint2", "prismatic", "hand", "right_finger", xyz="0 0 0.0584",
                   axis="0 -1 0", extra='<mimic joint="finger_joint1" multiplier="1" offset="0"/>')
           + f'<link name="left_finger">{inertial(0.015, 2e-6, 2e-6, 1e-6)}</link>'
           + f'<link name="right_finger">{inertial(0.015, 2e-6, 2e-6, 1e-6)}</link>'
           + "</robot>")


@pytest.fixture
def fingers(tmp_path) -> Path:
    path = tmp_path / "gripper.urdf"
    path.write_text(FINGERS)
    return path


def test_a_mimic_joint_on_the_chain_follows_its_leader(fingers):
    """finger_joint2 on the chain follows finger_joint1, which moves the other finger:
    three coordinates, never four independent joints."""
    chain = chain_from_urdf(fingers, tip="right_finger")
    assert chain.joint_names == ("j1", "j2", "finger_joint2")
    assert chain.coupling.names == ("j1", "j2", "finger_joint1")
    (branch,) = chain.coupling.branches
    assert branch.chain.joint_names == ("j1", "j2", "finger_joint1")


def test_a_joint_off_the_chain_follows_one_on_it(fingers):
    chain = chain_from_urdf(fingers, tip="left_finger")
    assert chain.joint_names == ("j1", "j2", "finger_joint1")
    assert chain.coupling.names == ("j1", "j2", "finger_joint1")
    (branch,) = chain.coupling.branches
    assert branch.chain.joint_names == ("j1", "j2", "finger_joint2")
    # the right finger moves on its branch, not lumped into the hand
    assert chain.masses[-1] == pytest.approx(0.015, rel=1e-15)


def test_the_arm_above_the_fingers_carries_them_locked(fingers):
    """The tip the messages suggest: both fingers off the chain, at q = 0, lumped."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        chain = chain_from_urdf(fingers, tip="hand")
    assert chain.joint_names == ("j1", "j2")
    assert chain.masses[-1] == pytest.approx(1.5 + 0.73 + 2 * 0.015, rel=1e-15)


def test_a_mimic_of_a_joint_off_the_chain_stays_locked(tmp_path):
    """A mimic joint that follows a joint below the tip, itself below the tip."""
    text = FINGERS.replace('<mimic joint="finger_joint1"', '<mimic joint="j3"').replace(
        "</robot>", joint("j3", "revolute", "left_finger", "knuckle")
        + f'<link name="knuckle">{inertial(0.01, 1e-6, 1e-6, 1e-6)}</link></robot>')
    path = tmp_path / "gripper.urdf"
    path.write_text(text)
    assert chain_from_urdf(path, tip="hand").joint_names == ("j1", "j2")
    assert chain_from_urdf(path, tip="hand").coupling is None
    # with j3 on the chain, finger_joint2 follows it on a branch
    chain = chain_from_urdf(path, tip="knuckle")
    assert chain.coupling.names == ("j1", "j2", "finger_joint1", "j3")
    assert chain.coupling.branches[0].chain.joint_names == ("j1", "j2", "finger_joint2")


def test_a_gripper_alone_is_one_coordinate(fingers):
    """From the hand, the chain to a finger is that finger's joint and the other finger
    on a branch right below the base."""
    chain = chain_from_urdf(fingers, base="hand", tip="right_finger")
    assert chain.joint_names == ("finger_joint2",)
    assert chain.coupling.names == ("finger_joint1",)
    assert chain.coupling.branches[0].chain.joint_names == ("finger_joint1",)


# -- the triangle inequality of the principal moments -----------------------------------------

def one_link(tmp_path, **moments) -> Path:
    path = tmp_path / "one.urdf"
    path.write_text('<?xml version="1.0"?><robot name="one"><link name="base"/>'
                    + joint("j", "revolute", "base", "rod")
                    + f'<link name="rod">{inertial(1.0, **moments)}</link></robot>')
    return path


def test_impossible_moments_warn_naming_the_link(tmp_path):
    path = one_link(tmp_path, ixx=0.1, iyy=0.1, izz=0.3)
    with pytest.warns(InertiaWarning) as caught:
        chain = chain_from_urdf(path)
    assert len(caught) == 1
    message = str(caught[0].message)
    assert message.startswith(f"{path}: link 'rod': principal moments of inertia 0.1, 0.1, 0.3 "
                              f"kg m^2 break the triangle inequality (0.1 + 0.1 < 0.3)"), message
    assert "MuJoCo" in message
    assert chain.inertias[0, 2, 2] == 0.3  # read as given


def test_the_moments_are_the_principal_ones(tmp_path):
    """Diagonal entries that pass (0.225 + 0.225 >= 0.3), a product of inertia that
    makes the moments fail: [[0.225, 0, 0.175], [0, 0.3, 0], [0.175, 0, 0.225]] is
    diag(0.05, 0.3, 0.4) turned 45 degrees about y."""
    path = one_link(tmp_path, ixx=0.225, iyy=0.3, izz=0.225, ixz=0.175)
    with pytest.warns(InertiaWarning, match=r"link 'rod': principal moments of inertia 0\.05, "
                                            r"0\.3, 0\.4 "):
        chain_from_urdf(path)


@pytest.mark.parametrize("excess, warns", [(0.0, False), (0.5 * TRIANGLE_TOL, False),
                                           (2 * TRIANGLE_TOL, True)])
def test_a_thin_plate_passes_within_the_tolerance(tmp_path, excess, warns):
    """A flat body sits on the boundary, I1 + I2 = I3, and its rounding may cross it."""
    path = one_link(tmp_path, ixx=0.02, iyy=0.03, izz=0.05 * (1 + excess))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        chain_from_urdf(path)
    assert [w.category for w in caught] == ([InertiaWarning] if warns else [])


@pytest.mark.parametrize("moments, refusal", [
    (dict(ixx=0.1, iyy=0.1, izz=0.1, ixy=0.2), "must be positive semi-definite"),
    (dict(ixx=-0.1, iyy=0.1, izz=0.1), "must be positive semi-definite"),
])
def test_what_check_inertia_refuses_is_still_refused(tmp_path, moments, refusal):
    with pytest.raises(ValueError, match=rf"link 'rod' inertia {refusal}"):
        chain_from_urdf(one_link(tmp_path, **moments))


ALL_URDFS = [(DATA / "ur5.urdf", "base_link", "tool0"), (DATA / "panda.urdf", "panda_link0",
                                                          "panda_link8"),
             *URDF_ARMS.values(),
             *((path, None, None) for path in sorted(ARMS.glob("*.urdf")))]


@pytest.mark.parametrize("path, base, tip", ALL_URDFS,
                         ids=[f"{p.name}:{t}" for p, _, t in ALL_URDFS])
def test_the_shipped_and_test_arms_warn_nothing(path, base, tip):
    from smcarm.model.urdf import _load

    with warnings.catch_warnings():
        warnings.simplefilter("error", InertiaWarning)
        if base is None:  # every link of the file, whatever chain is taken
            robot = _load(path)
            from smcarm.model.chain import check_triangle
            for link in robot.links:
                if link.inertial is not None and link.inertial.inertia is not None:
                    assert check_triangle(link.name, np.array(link.inertial.inertia, float))
        else:
            chain_from_urdf(path, base=base, tip=tip)
