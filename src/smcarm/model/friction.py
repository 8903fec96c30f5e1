"""Joint friction F(dq): viscous plus Coulomb, per joint (thesis 3.63, 5.1).

    F_i(dq_i) = b_i dq_i + f_i * coulomb_law(dq_i)

Coulomb laws: ``"sgn"`` (the appendix code, the default), ``"sin"`` (the thesis text
prints 6 sin(dq)), and ``"tanh"`` -- tanh(dq / epsilon), a smooth law for users who
want a differentiable plant.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from smcarm import _checks as v
from smcarm._jit import kernel
from smcarm._packing import joint_at, pack, starts

LAWS = {"sgn": 0, "sin": 1, "tanh": 2}
SGN, SIN, TANH = 0, 1, 2


@kernel
def sgn(x):
    """Sign with sgn(0) = 0, as MATLAB's sign()."""
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    return 0.0


@kernel
def coulomb_shape(law, epsilon, dq):
    if law == SGN:
        return sgn(dq)
    if law == SIN:
        return math.sin(dq)
    return math.tanh(dq / epsilon)


#: The packed parameters' blocks, as (name, entries per joint, scalar entries).
PACK = (("law", 0, 1), ("epsilon", 0, 1), ("joints", 0, 1), ("viscous", 1, 0),
        ("coulomb", 1, 0))
F_LAW, F_EPSILON, F_JOINTS, F_VISCOUS, F_COULOMB, F_END = starts(PACK).values()


@kernel(inline="always")
def joint_friction(fp, n, j, dq):
    """Friction torque F_j(dq) of joint j of n, for packed ``fp`` (`Friction.pack`)."""
    return (fp[joint_at(F_VISCOUS, n) + j] * dq + fp[joint_at(F_COULOMB, n) + j]
            * coulomb_shape(int(fp[joint_at(F_LAW, n)]), fp[joint_at(F_EPSILON, n)], dq))


@kernel(inline="always")
def friction_torque(fp, dq, f):
    """Friction torques F(dq) into f, for the packed parameters ``fp`` (`Friction.pack`)."""
    n = dq.shape[0]
    for j in range(n):
        f[j] = joint_friction(fp, n, j, dq[j])


@dataclass(frozen=True, kw_only=True)
class Friction:
    """Viscous (N·m·s/rad) and Coulomb (N·m) friction coefficients per joint: a
    number for every joint or one per joint."""

    viscous: float | tuple[float, ...] = v.per_joint_field(0.0)
    coulomb: float | tuple[float, ...] = v.per_joint_field(0.0)
    law: str = "sgn"
    epsilon: float = 0.01

    def __post_init__(self):
        object.__setattr__(self, "viscous", v.per_joint("viscous", self.viscous, v.nonnegative))
        object.__setattr__(self, "coulomb", v.per_joint("coulomb", self.coulomb, v.nonnegative))
        v.choice("law", self.law, tuple(LAWS))
        object.__setattr__(self, "epsilon", v.positive("epsilon", self.epsilon))

    def pack(self, n: int) -> np.ndarray:
        """The packed parameter vector of the compiled kernel, for n joints (`PACK`)."""
        return pack(PACK, n, law=LAWS[self.law], epsilon=self.epsilon, joints=n,
                    viscous=v.broadcast("friction.viscous", self.viscous, n),
                    coulomb=v.broadcast("friction.coulomb", self.coulomb, n))

    def torque(self, dq) -> np.ndarray:
        """Friction torque (n,) at joint velocity ``dq`` (n,)."""
        dq = np.asarray(v.vector("dq", dq, np.size(dq)), dtype=float)
        f = np.empty(dq.size)
        friction_torque(self.pack(dq.size), dq, f)
        return f
