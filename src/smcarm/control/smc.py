"""Sliding-mode control (thesis 4.34): tau = M ddq_r + C dq_r + G − K sat(s / phi).

phi = 0 (the default) is the thesis's discontinuous sgn(s); phi > 0 gives the
boundary-layer SMC, continuous and chattering-free at the cost of an O(phi) error.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from smcarm import _validate as v
from smcarm._jit import kernel
from smcarm.control.base import HEADER, Q_C21, Controller
from smcarm.control.surface import equivalent_control, sat

CODE = 0


@dataclass(frozen=True, kw_only=True)
class SMC(Controller):
    """Parameters: surface slope ``c`` (1/s, > 0), switching gain ``K`` (N·m, >= 0),
    boundary layer ``phi`` (>= 0, 0 = sgn); each per joint except phi."""

    name: ClassVar[str] = "smc"
    code: ClassVar[int] = CODE
    presets: ClassVar[dict] = {"table-5.4": dict(c=(10.0, 10.0), K=(20.0, 20.0))}

    c: tuple[float, float] = (10.0, 10.0)
    K: tuple[float, float] = (20.0, 20.0)
    phi: float = 0.0

    def __post_init__(self):
        super().__post_init__()
        object.__setattr__(self, "c", v.pair("c", self.c, v.positive))
        object.__setattr__(self, "K", v.pair("K", self.K, v.nonnegative))
        object.__setattr__(self, "phi", v.nonnegative("phi", self.phi))

    def _gains(self):
        return [*self.c, *self.K, self.phi]


@kernel
def output(cp, t, q1, q2, dq1, dq2, ref, x, xo):
    g = HEADER
    bits = int(cp[10])
    u1, u2, s1, s2 = equivalent_control(cp, cp[g], cp[g + 1], q1, q2, dq1, dq2, ref, bits & Q_C21)
    phi = cp[g + 4]
    return u1 - cp[g + 2] * sat(s1, phi), u2 - cp[g + 3] * sat(s2, phi), 0.0, 0.0, s1, s2


@kernel
def derivative(cp, t, q1, q2, dq1, dq2, ref, x, xo, dx, do):
    pass
