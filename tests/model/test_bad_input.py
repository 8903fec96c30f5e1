"""Bad input fails where it is made, with a ValueError naming the field and its range."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

import smcarm
from smcarm import Arm, Disturbance, Friction

NAN, INF = math.nan, math.inf
GOOD = dict(masses=(1.0, 1.5), lengths=(1.0, 0.8), inertias=(12.0, 26.0), gravity=9.8)
ARM = Arm(**GOOD)
MODELS = "'physical', 'thesis-printed', 'thesis-code'"


def arm(**change):
    return Arm(**{**GOOD, **change})


def msg(field: str, rest: str) -> str:
    """Regex: the message starts with the field name, then says what is allowed."""
    return "^" + re.escape(field) + " " + rest


POSITIVE = r"must be a finite number > 0, got "
NONNEGATIVE = r"must be a finite number >= 0, got "
PER_JOINT = r"must be a number or a list of numbers \(one per joint\), got "
COUNT = r"must hold one number per joint \({n} for this arm\), got {got}"

ARM_CASES = {
    "negative m1": ({"masses": (-1.0, 1.5)}, msg("masses[0]", POSITIVE + "-1.0")),
    "zero m2": ({"masses": (1.0, 0.0)}, msg("masses[1]", POSITIVE + "0.0")),
    "negative l1": ({"lengths": (-0.5, 0.8)}, msg("lengths[0]", POSITIVE + "-0.5")),
    "zero l2": ({"lengths": (1.0, 0)}, msg("lengths[1]", POSITIVE + "0")),
    "negative I1": ({"inertias": (-12.0, 26.0)}, msg("inertias[0]", NONNEGATIVE + "-12.0")),
    "negative I2": ({"inertias": (0.0, -1e-9)}, msg("inertias[1]", NONNEGATIVE)),
    "negative g": ({"gravity": -9.8}, msg("gravity", NONNEGATIVE + "-9.8")),
    "nan m1": ({"masses": (NAN, 1.5)}, msg("masses[0]", POSITIVE + "nan")),
    "inf m2": ({"masses": (1.0, INF)}, msg("masses[1]", POSITIVE + "inf")),
    "nan l2": ({"lengths": (1.0, NAN)}, msg("lengths[1]", POSITIVE + "nan")),
    "-inf l1": ({"lengths": (-INF, 0.8)}, msg("lengths[0]", POSITIVE + "-inf")),
    "nan I1": ({"inertias": (NAN, 26.0)}, msg("inertias[0]", NONNEGATIVE + "nan")),
    "inf I2": ({"inertias": (12.0, INF)}, msg("inertias[1]", NONNEGATIVE + "inf")),
    "nan g": ({"gravity": NAN}, msg("gravity", NONNEGATIVE + "nan")),
    "inf g": ({"gravity": INF}, msg("gravity", NONNEGATIVE + "inf")),
    "text m1": ({"masses": ("heavy", 1.5)}, msg("masses[0]", r"must be a number > 0, got 'heavy'")),
    # the joint count is len(masses); every other list must match it
    "three masses": ({"masses": (1.0, 1.5, 2.0)}, msg("lengths", COUNT.format(n=3, got=2))),
    "one length": ({"lengths": (1.0,)}, msg("lengths", COUNT.format(n=2, got=1))),
    "three inertias": ({"inertias": (1.0, 2.0, 3.0)}, msg("inertias", COUNT.format(n=2, got=3))),
    "string masses": ({"masses": "11"}, msg("masses", PER_JOINT)),
    "2x2 lengths": ({"lengths": [[1.0, 0.8], [1.0, 0.8]]}, msg("lengths", PER_JOINT)),
    "None inertias": ({"inertias": None}, msg("inertias", r"must be a number >= 0, got None")),
    "unknown model": ({"model": "thesis"}, msg("model", f"must be one of {MODELS}, got 'thesis'")),
    "model case": ({"model": "Physical"}, msg("model", "must be one of")),
}


@pytest.mark.parametrize("case", ARM_CASES)
def test_bad_arm_parameters(case):
    change, pattern = ARM_CASES[case]
    with pytest.raises(ValueError, match=pattern):
        arm(**change)


def test_unknown_model_in_thesis_preset():
    with pytest.raises(ValueError, match=msg("model", f"must be one of {MODELS}, got 'code'")):
        smcarm.thesis.arm(model="code")


def test_ragged_pair_names_the_field():
    with pytest.raises(ValueError, match=msg("masses", PER_JOINT)):
        arm(masses=((1.0, 2.0), 1.5))


def test_a_single_inertia_applies_to_every_joint():
    assert arm(inertias=12.0).inertias == (12.0, 12.0)


# -- state vectors ---------------------------------------------------------------------

Q, DQ = np.array([0.1, 0.2]), np.array([0.3, -0.4])
CALLS = {
    "mass_matrix": lambda q=Q, dq=DQ, u=DQ: ARM.mass_matrix(q),
    "coriolis_matrix": lambda q=Q, dq=DQ, u=DQ: ARM.coriolis_matrix(q, dq),
    "gravity_vector": lambda q=Q, dq=DQ, u=DQ: ARM.gravity_vector(q),
    "bias_forces": lambda q=Q, dq=DQ, u=DQ: ARM.bias_forces(q, dq),
    "forward_dynamics": lambda q=Q, dq=DQ, u=DQ: ARM.forward_dynamics(q, dq, u),
    "inverse_dynamics": lambda q=Q, dq=DQ, u=DQ: ARM.inverse_dynamics(q, dq, u),
    "kinetic_energy": lambda q=Q, dq=DQ, u=DQ: ARM.kinetic_energy(q, dq),
    "potential_energy": lambda q=Q, dq=DQ, u=DQ: ARM.potential_energy(q),
    "total_energy": lambda q=Q, dq=DQ, u=DQ: ARM.total_energy(q, dq),
}
USES_DQ = {"coriolis_matrix", "bias_forces", "forward_dynamics", "inverse_dynamics",
           "kinetic_energy", "total_energy"}
THIRD = {"forward_dynamics": "tau", "inverse_dynamics": "ddq"}
BAD_SHAPES = {"scalar": (0.1, r"\(\)"), "three": ([0.1, 0.2, 0.3], r"\(3,\)"),
              "one": ([0.1], r"\(1,\)"), "empty": ([], r"\(0,\)"),
              "2x2": ([[0.1, 0.2], [0.3, 0.4]], r"\(2, 2\)"), "column": ([[0.1], [0.2]], r"\(2, 1\)")}
BAD_VALUES = {"nan": [NAN, 0.0], "inf": [0.0, INF], "-inf": [-INF, 0.0]}


def slots(name):
    out = ["q"]
    if name in USES_DQ:
        out.append("dq")
    if name in THIRD:
        out.append(THIRD[name])
    return out


def call_with(name, slot, value):
    key = {"q": "q", "dq": "dq"}.get(slot, "u")
    return CALLS[name](**{key: value})


SLOT_CASES = [(n, s) for n in CALLS for s in slots(n)]


@pytest.mark.parametrize("shape", BAD_SHAPES)
@pytest.mark.parametrize("name,slot", SLOT_CASES)
def test_wrong_shape(name, slot, shape):
    value, got = BAD_SHAPES[shape]
    with pytest.raises(ValueError, match=msg(slot, r"must have shape \(2,\), got shape " + got)):
        call_with(name, slot, value)


@pytest.mark.parametrize("value", BAD_VALUES)
@pytest.mark.parametrize("name,slot", SLOT_CASES)
def test_non_finite_state(name, slot, value):
    with pytest.raises(ValueError, match=msg(slot, r"must be finite \(no NaN or inf\)")):
        call_with(name, slot, BAD_VALUES[value])


@pytest.mark.parametrize("name,slot", SLOT_CASES)
def test_non_numeric_state(name, slot):
    with pytest.raises(ValueError, match=msg(slot, r"must be an array of 2 numbers")):
        call_with(name, slot, ["a", "b"])


@pytest.mark.parametrize("t", [NAN, INF, "soon"])
def test_bad_time_with_disturbance(t):
    d = Disturbance(kind="constant", amplitude=(1.0, 1.0))
    with pytest.raises(ValueError, match=msg("t", r"must be a (finite )?number")):
        ARM.forward_dynamics(Q, DQ, DQ, disturbance=d, t=t)
    with pytest.raises(ValueError, match=msg("t", r"must be a (finite )?number")):
        d.torque(t, 2)


# -- friction --------------------------------------------------------------------------

FRICTION_CASES = {
    "unknown law": ({"law": "cos"}, msg("law", r"must be one of 'sgn', 'sin', 'tanh', got 'cos'")),
    "negative viscous": ({"viscous": (-15.0, 15.0)}, msg("viscous[0]", NONNEGATIVE + "-15.0")),
    "negative coulomb": ({"coulomb": (6.0, -6.0)}, msg("coulomb[1]", NONNEGATIVE + "-6.0")),
    "nan viscous": ({"viscous": (15.0, NAN)}, msg("viscous[1]", NONNEGATIVE + "nan")),
    "inf coulomb": ({"coulomb": (INF, 6.0)}, msg("coulomb[0]", NONNEGATIVE + "inf")),
    "zero epsilon": ({"law": "tanh", "epsilon": 0.0}, msg("epsilon", POSITIVE + "0.0")),
    "negative epsilon": ({"epsilon": -0.01}, msg("epsilon", POSITIVE + "-0.01")),
    "nan epsilon": ({"epsilon": NAN}, msg("epsilon", POSITIVE + "nan")),
}


@pytest.mark.parametrize("case", FRICTION_CASES)
def test_bad_friction(case):
    change, pattern = FRICTION_CASES[case]
    with pytest.raises(ValueError, match=pattern):
        Friction(**change)


def test_bad_friction_law_in_thesis_preset():
    with pytest.raises(ValueError, match=msg("law", "must be one of")):
        smcarm.thesis.friction(law="sign")


def test_per_joint_lists_must_match_the_arm():
    with pytest.raises(ValueError, match=msg("friction.viscous", COUNT.format(n=2, got=3))):
        Friction(viscous=(1.0, 2.0, 3.0)).pack(2)
    with pytest.raises(ValueError, match=msg("disturbance.amplitude", COUNT.format(n=2, got=1))):
        Disturbance(amplitude=(1.0,)).pack(2)


def test_bad_friction_velocity():
    # thesis friction has two joints' coefficients: a velocity of three joints is refused
    with pytest.raises(ValueError, match=msg("friction.viscous", COUNT.format(n=3, got=2))):
        smcarm.thesis.friction().torque([0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match=msg("dq", r"must be finite")):
        smcarm.thesis.friction().torque([NAN, 0.0])


# -- disturbance -----------------------------------------------------------------------

KINDS = "'none', 'constant', 'sinusoid', 'step', 'noise'"
DISTURBANCE_CASES = {
    "unknown kind": ({"kind": "white"}, msg("kind", f"must be one of {KINDS}, got 'white'")),
    "None kind": ({"kind": None}, msg("kind", f"must be one of {KINDS}, got None")),
    "nan amplitude": ({"amplitude": (1.0, NAN)}, msg("amplitude[1]", r"must be a finite number, got nan")),
    "inf amplitude": ({"amplitude": (INF, 1.0)}, msg("amplitude[0]", r"must be a finite number, got inf")),
    "zero frequency": ({"kind": "sinusoid", "frequency": 0.0}, msg("frequency", POSITIVE + "0.0")),
    "negative frequency": ({"frequency": -1.0}, msg("frequency", POSITIVE + "-1.0")),
    "nan phase": ({"phase": NAN}, msg("phase", r"must be a finite number, got nan")),
    "negative start": ({"kind": "step", "start": -1.0}, msg("start", NONNEGATIVE + "-1.0")),
    "inf start": ({"start": INF}, msg("start", NONNEGATIVE + "inf")),
    "negative seed": ({"kind": "noise", "seed": -1}, msg("seed", "must be an integer >= 0, got -1")),
    "fractional seed": ({"kind": "noise", "seed": 1.7}, msg("seed", "must be an integer >= 0, got 1.7")),
}


@pytest.mark.parametrize("case", DISTURBANCE_CASES)
def test_bad_disturbance(case):
    change, pattern = DISTURBANCE_CASES[case]
    with pytest.raises(ValueError, match=pattern):
        Disturbance(**change)


# -- the objects are frozen -------------------------------------------------------------


def test_parameters_are_frozen():
    import dataclasses

    with pytest.raises(dataclasses.FrozenInstanceError):
        ARM.masses = (2.0, 2.0)
    with pytest.raises(ValueError):
        ARM.pack()[0] = 2.0
