"""The thesis's system, built from the core's classes: Table 5.2's arm, the appendix
code's friction, the §5.3 reference and Table 3.3's motor.

    import smcarm
    arm = smcarm.thesis.arm()                     # m = (1, 1.5) kg, l = (1, 0.8) m, ...
    code = smcarm.thesis.arm("thesis-code")       # the appendix S-function's model
    friction = smcarm.thesis.friction()           # 15 dq + 6 sgn(dq) per joint

The core has no constructor of its own for them: the arm is also the shipped model
``robot = "thesis"`` (`smcarm.model.robots.THESIS`), and the reference's and motor's
numbers are their classes' defaults.
"""

from __future__ import annotations

from smcarm import _checks as v
from smcarm.control.references import Sinusoid
from smcarm.model import two_link
from smcarm.model.arm import Arm
from smcarm.model.friction import Friction
from smcarm.model.motor import Motor
from smcarm.model.robots import THESIS


def arm(model: str = "physical") -> Arm:
    """Table 5.2: m = (1, 1.5) kg, l = (1, 0.8) m, I = (12, 26) kg·m², g = 9.8.

    For ``model="thesis-code"`` the inertias are set to zero (the code has none);
    g is kept at 9.8 but unused, since the code's gravity vector omits it.
    """
    v.choice("model", model, tuple(two_link.MODELS))
    inertias = (0.0, 0.0) if model == "thesis-code" else THESIS["inertias"]
    return Arm(**{**THESIS, "inertias": inertias}, model=model)


def friction(law: str = "sgn") -> Friction:
    """15 dq + 6 sgn(dq) per joint (appendix code); ``law="sin"`` for the text's."""
    return Friction(viscous=(15.0, 15.0), coulomb=(6.0, 6.0), law=law)


def reference() -> Sinusoid:
    """q_d1 = 0.5 sin t, q_d2 = 0.3 sin t (§5.3)."""
    return Sinusoid(amplitude=(0.5, 0.3), frequency=1.0, phase=0.0, offset=0.0)


def motor() -> Motor:
    """Table 3.3: J = 0.0236, Ra = 7.72, La = 0.16273, B = 0.003, k = 1.25, direct drive."""
    return Motor()
