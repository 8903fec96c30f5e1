"""Super-twisting sliding-mode control (thesis 4.34, 4.7):

    tau = M ddq_r + C dq_r + G − k_sqrt |s|^½ sgn(s) + z,     dz/dt = −k_int sgn(s)

The thesis names the gains k1, k2 ambiguously: eq. 4.7 makes k1 the square-root
gain, the appendix code makes k1 the integral gain. Both readings are presets.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from smcarm import _validate as v
from smcarm._jit import kernel
from smcarm.control.base import HEADER, Q_C21, Q_TWISTING_J2, Controller
from smcarm.control.surface import equivalent_control, sgn, sqrt_sgn, surface

CODE = 1


def twisting_gains(self):
    object.__setattr__(self, "k_sqrt", v.pair("k_sqrt", self.k_sqrt, v.nonnegative))
    object.__setattr__(self, "k_int", v.pair("k_int", self.k_int, v.nonnegative))


@dataclass(frozen=True, kw_only=True)
class STSMC(Controller):
    """Parameters per joint: ``c`` (1/s, > 0), ``k_sqrt`` (N·m/(rad/s)^½, >= 0),
    ``k_int`` (N·m/s, >= 0). State: the integral term z (2)."""

    name: ClassVar[str] = "stsmc"
    code: ClassVar[int] = CODE
    presets: ClassVar[dict] = {
        # Table 5.4, K1 = 20, K2 = 50, read as eq. 4.7 does (K1 the sqrt gain)
        "table-5.4": dict(c=(10.0, 10.0), k_sqrt=(20.0, 20.0), k_int=(50.0, 50.0)),
        # the same table read as the appendix code names its gains (K1 the integral gain)
        "table-5.4-code-reading": dict(c=(10.0, 10.0), k_sqrt=(50.0, 50.0), k_int=(20.0, 20.0)),
    }

    c: tuple[float, float] = (10.0, 10.0)
    k_sqrt: tuple[float, float] = (20.0, 20.0)
    k_int: tuple[float, float] = (50.0, 50.0)

    def __post_init__(self):
        super().__post_init__()
        object.__setattr__(self, "c", v.pair("c", self.c, v.positive))
        twisting_gains(self)

    @property
    def state_size(self):
        return 2

    def state_labels(self):
        return ["z1", "z2"]

    def _gains(self):
        return [*self.c, *self.k_sqrt, *self.k_int]


@kernel
def twisting(cp, g, s1, s2, x, xo, bits):
    """−k_sqrt |s|^½ sgn(s) + z with gains at cp[g:g+2] and z = x[xo:xo+2]."""
    w1 = -cp[g] * sqrt_sgn(s1) + x[xo]
    w2 = x[xo + 1]
    if not bits & Q_TWISTING_J2:
        w2 -= cp[g + 1] * sqrt_sgn(s2)
    return w1, w2


@kernel
def output(cp, t, q1, q2, dq1, dq2, ref, x, xo):
    g = HEADER
    bits = int(cp[10])
    u1, u2, s1, s2 = equivalent_control(cp, cp[g], cp[g + 1], q1, q2, dq1, dq2, ref, bits & Q_C21)
    w1, w2 = twisting(cp, g + 2, s1, s2, x, xo, bits)
    return u1 + w1, u2 + w2, 0.0, 0.0, s1, s2


@kernel
def derivative(cp, t, q1, q2, dq1, dq2, ref, x, xo, dx, do):
    g = HEADER
    s1 = surface(cp[g], q1 - ref[0], dq1 - ref[2])
    s2 = surface(cp[g + 1], q2 - ref[1], dq2 - ref[3])
    dx[do] = -cp[g + 4] * sgn(s1)
    dx[do + 1] = -cp[g + 5] * sgn(s2)
