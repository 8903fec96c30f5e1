"""A controller's gains are declared once (`smcarm.control.gains.gain`): the field, its
check, its packing and the offsets the step reads come from that one line."""

from __future__ import annotations

import dataclasses
from typing import ClassVar

import numpy as np
import pytest

import smcarm
from smcarm.control import api
from smcarm.control.base import GAINS_AT
from smcarm.control.gains import Gain, gain
from smcarm.control.gains_table import table
from smcarm.control.registry import BUILT_IN, CONTROLLERS


def _value(ctrl, g, n):
    x = getattr(ctrl, g.name)
    return np.broadcast_to(np.asarray(x, dtype=float), (n,)) if g.per_joint else float(x)


@pytest.mark.parametrize("name", BUILT_IN)
@pytest.mark.parametrize("arm", ["two-link", "panda"])
def test_every_declared_gain_is_packed_where_its_offset_says(name, arm):
    """For each built-in, with gains that differ from one another, the packed vector
    holds each declared gain at gains_at + a n + b -- what the step reads."""
    plant = smcarm.thesis.arm() if arm == "two-link" else smcarm.load_scenario("panda").plant
    n = plant.n_joints
    cls = CONTROLLERS[name]
    rng = np.random.default_rng(7)
    given = {}
    for g in cls.gains():
        if g.check == "boolean":
            given[g.name] = False
        elif g.name == "lambda1":
            given[g.name] = 1.9
        elif g.name == "lambda2":
            given[g.name] = 1.4
        elif g.optional:
            continue
        elif g.per_joint:
            given[g.name] = tuple(rng.uniform(1.0, 2.0, n))
        else:
            given[g.name] = float(rng.uniform(0.1, 0.9))
    ctrl = cls(**given)
    cp = ctrl.pack(plant, law=False)
    g0 = int(cp[GAINS_AT])
    packed = [g for g in cls.gains() if g.packed]
    assert packed, f"{name} declares no packed gain"
    for g, (a, b) in zip(packed, cls.offsets(*(g.name for g in packed))):
        at = g0 + a * n + b
        got = cp[at:at + n] if g.per_joint else cp[at]
        np.testing.assert_array_equal(got, _value(ctrl, g, n), err_msg=f"{name}.{g.name}")
    (end,) = cls.offsets("end")
    assert g0 + end[0] * n + end[1] <= cp.size


@pytest.mark.parametrize("name", BUILT_IN)
def test_declarations_make_the_fields_and_their_checks(name):
    cls = CONTROLLERS[name]
    fields = {f.name: f for f in dataclasses.fields(cls)}
    for g in cls.gains():
        assert isinstance(g, Gain) and g.name in fields
        assert fields[g.name].metadata["gain"] is g
        assert fields[g.name].metadata["per_joint"] == g.per_joint
        assert g.doc and g.describe_constraint()
        if g.check in ("positive", "nonnegative"):
            with pytest.raises(ValueError, match=rf"^{g.name}(\[0\])? must be a finite number >"):
                cls(**{g.name: -1.0 if not g.per_joint else (-1.0, 1.0)})
    assert cls.inertia_gains == {g.name: g.inertia for g in cls.gains() if g.inertia}
    assert f"| `{cls.gains()[0].name}` |" in table(cls)


def test_a_range_and_an_unknown_name():
    with pytest.raises(ValueError, match="^lambda2 must be a finite number > 1 and < 2"):
        smcarm.NFTSMC(lambda2=2.0)
    with pytest.raises(ValueError, match="packs no gain 'alpha0'"):
        smcarm.AGSTA.offsets("alpha0")  # declared, but not read by the step
    with pytest.raises(ValueError, match="check must be one of"):
        gain(1.0, check="big")


def _law(cp, t, q, dq, ref, z, dz, u, w):
    n = q.shape[0]
    g = api.gains_at(cp)
    for j in range(n):
        u[j] = -cp[g + api.offset(KP_AT, n) + j] * (q[j] - ref[j]) + cp[g + api.offset(BIAS_AT, n)]
        u[n + j] = 0.0
        u[2 * n + j] = 0.0


@dataclasses.dataclass(frozen=True, kw_only=True)
class Declared(api.Controller):
    name: ClassVar[str] = "declared-test"
    law: ClassVar = _law
    bias = api.gain(0.5, "N·m", "a constant torque", per_joint=False)
    kp = api.gain(3.0, "N·m/rad", "stiffness", check="positive")


BIAS_AT, KP_AT = Declared.offsets("bias", "kp")


@dataclasses.dataclass(frozen=True, kw_only=True)
class OldStyle(api.Controller):
    """A plugin written before declarations: plain fields and _gains."""

    name: ClassVar[str] = "old-style-test"
    law: ClassVar = _law
    kp: float | tuple[float, ...] = api.per_joint_field(3.0)
    bias: float = 0.5

    def __post_init__(self):
        super().__post_init__()
        object.__setattr__(self, "kp", api.per_joint("kp", self.kp, api.positive))

    def _gains(self, n):
        return [self.bias, *self._joint("kp", n)]


def test_an_old_style_plugin_packs_as_a_declared_one():
    """Plain fields and _gains still work; the two write the same vector, and the
    declared one's offsets follow its declaration order (scalar bias first)."""
    plant = smcarm.thesis.arm()
    assert OldStyle.gains() == () and [g.name for g in Declared.gains()] == ["bias", "kp"]
    assert BIAS_AT == (0, 0) and KP_AT == (0, 1)
    new = Declared(kp=(2.0, 4.0)).pack(plant, law=False)
    old = OldStyle(kp=(2.0, 4.0)).pack(plant, law=False)
    np.testing.assert_array_equal(new, old)
    with pytest.raises(ValueError, match=r"^kp\[1\] must be a finite number > 0"):
        Declared(kp=(1.0, 0.0))


def test_an_annotated_declaration_keeps_its_annotation_and_field_order():
    """``c: float = api.gain(...)`` works as ``c = api.gain(...)``; fields keep the order
    the body writes them, gains and plain fields mixed."""

    @dataclasses.dataclass(frozen=True, kw_only=True)
    class Mixed(api.Controller):
        name: ClassVar[str] = "mixed-test"
        law: ClassVar = _law
        a = api.gain(1.0, "1/s", "first")
        flag: bool = False
        b: float = api.gain(2.0, "", "second", per_joint=False)

    names = [f.name for f in dataclasses.fields(Mixed)][-3:]
    assert names == ["a", "flag", "b"]
    assert dataclasses.fields(Mixed)[-1].type == "float"
    assert Mixed.offsets("a", "b", "end") == ((0, 0), (1, 0), (1, 1))
    with pytest.raises(ValueError, match="^b must be a number"):
        Mixed(b="x")


def test_state_names_and_size_come_from_the_declared_blocks():
    """`states` declares the internal state's blocks: state_size and state_labels are
    read from it, for every built-in and for a block of several entries per joint."""
    from dataclasses import dataclass
    from typing import ClassVar

    from smcarm.control.pid import PID

    @dataclass(frozen=True, kw_only=True)
    class TwoBlocks(PID):
        name: ClassVar[str] = "two-blocks-test"
        states = (("a", 1), ("b", 2))

    c = TwoBlocks()
    assert c.state_size(3) == 9
    assert c.state_labels(3) == ["a1", "a2", "a3", "b1_1", "b1_2", "b2_1", "b2_2", "b3_1", "b3_2"]
    for name, cls in CONTROLLERS.items():
        law = cls()
        assert len(law.state_labels(4)) == law.state_size(4) == law.initial_state(4).size, name
    assert CONTROLLERS["afstsmc"]().state_labels(2)[:3] == ["z1", "z2", "theta1_1"]
