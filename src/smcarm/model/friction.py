"""Joint friction F(dq): viscous plus Coulomb, per joint (SPEC §1).

    F_i(dq_i) = b_i dq_i + f_i * coulomb_law(dq_i)

Coulomb laws: ``"sgn"`` (the appendix code, the default), ``"sin"`` (the thesis text
prints 6 sin(dq)), and ``"tanh"`` -- tanh(dq / epsilon), a smooth law for users who
want a differentiable plant.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from smcarm import _validate as v
from smcarm._jit import kernel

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


@kernel(inline="always")
def friction_torque(fp, dq1, dq2):
    """Friction torques ``(F1, F2)`` for the packed parameters ``fp`` (`Friction.pack`)."""
    law = int(fp[4])
    eps = fp[5]
    return (fp[0] * dq1 + fp[2] * coulomb_shape(law, eps, dq1),
            fp[1] * dq2 + fp[3] * coulomb_shape(law, eps, dq2))


@dataclass(frozen=True, kw_only=True)
class Friction:
    """Viscous (N·m·s/rad) and Coulomb (N·m) friction coefficients per joint."""

    viscous: tuple[float, float] = (0.0, 0.0)
    coulomb: tuple[float, float] = (0.0, 0.0)
    law: str = "sgn"
    epsilon: float = 0.01

    def __post_init__(self):
        object.__setattr__(self, "viscous", v.pair("viscous", self.viscous, v.nonnegative))
        object.__setattr__(self, "coulomb", v.pair("coulomb", self.coulomb, v.nonnegative))
        v.choice("law", self.law, tuple(LAWS))
        object.__setattr__(self, "epsilon", v.positive("epsilon", self.epsilon))
        packed = np.array([*self.viscous, *self.coulomb, LAWS[self.law], self.epsilon])
        packed.setflags(write=False)
        object.__setattr__(self, "_packed", packed)

    @classmethod
    def thesis(cls, law: str = "sgn") -> "Friction":
        """15 dq + 6 sgn(dq) per joint (appendix code); ``law="sin"`` for the text's."""
        return cls(viscous=(15.0, 15.0), coulomb=(6.0, 6.0), law=law)

    def pack(self) -> np.ndarray:
        """The packed parameter vector used by the compiled kernel (read-only)."""
        return self._packed

    def torque(self, dq) -> np.ndarray:
        """Friction torque (2,) at joint velocity ``dq`` (2,)."""
        dq = v.vector("dq", dq, 2)
        return np.array(friction_torque(self.pack(), dq[0], dq[1]))
