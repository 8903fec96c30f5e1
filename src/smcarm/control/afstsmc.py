"""Adaptive fuzzy super-twisting sliding-mode control, the thesis's proposal (4.24):

    tau = M ddq_r + C dq_r + G + F̂(dq) − k_sqrt |s|^½ sgn(s) + z
    dz/dt = −k_int sgn(s),     dθ_i/dt = −Γ_i⁻¹ s_i xi(dq_i)

(4.31 prints M ddq + C dq: a typo for the _r terms.)
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

from smcarm import _validate as v
from smcarm._jit import kernel, offset
from smcarm.control.afsmc import AdaptiveFuzzy
from smcarm.control.base import HEADER, Q_ADAPTIVE_DE, Q_ADAPTIVE_INPUTS, Q_C21, Controller
from smcarm.control.fuzzy import (FuzzyBasis, adaptation, adaptive_law_inputs,
                                  compensate_and_adapt, compensation, pack_fuzzy)
from smcarm.control.stsmc import derivative as twisting_derivative
from smcarm.control.stsmc import twisting, twisting_gains
from smcarm.control.surface import equivalent_control

CODE = 3
FUZZY = offset(HEADER + 6)


@dataclass(frozen=True, kw_only=True)
class AFSTSMC(AdaptiveFuzzy, Controller):
    """Parameters: ``c``, ``k_sqrt``, ``k_int`` as `STSMC`; ``basis``, ``gamma``,
    ``theta0`` as `AFSMC`. State: z (2), then θ1, θ2."""

    name: ClassVar[str] = "afstsmc"
    code: ClassVar[int] = CODE
    presets: ClassVar[dict] = {
        # Table 5.3 read as eq. 4.7 does: k1 = 0.5 the sqrt gain, k2 = 2 the integral gain
        "table-5.3": dict(c=(10.0, 10.0), k_sqrt=(0.5, 0.5), k_int=(2.0, 2.0)),
        # Table 5.3 read as the appendix code names them: k1 = 0.5 the integral gain
        "table-5.3-code-reading": dict(c=(10.0, 10.0), k_sqrt=(2.0, 2.0), k_int=(0.5, 0.5)),
        # what the appendix code runs: sqrt gain 5, integral gain 0.2, sigma = pi/24
        "appendix": dict(c=(10.0, 10.0), k_sqrt=(5.0, 5.0), k_int=(0.2, 0.2),
                         basis=FuzzyBasis.code()),
    }

    c: tuple[float, float] = (10.0, 10.0)
    k_sqrt: tuple[float, float] = (0.5, 0.5)
    k_int: tuple[float, float] = (2.0, 2.0)
    basis: FuzzyBasis = field(default_factory=FuzzyBasis.text)
    gamma: tuple[float, float] = (1e-4, 1e-4)
    theta0: float = 0.1

    def __post_init__(self):
        super().__post_init__()
        object.__setattr__(self, "c", v.pair("c", self.c, v.positive))
        twisting_gains(self)
        self._check_fuzzy()

    @property
    def weights_offset(self) -> int:
        return 2

    def _gains(self):
        return [*self.c, *self.k_sqrt, *self.k_int, *pack_fuzzy(self.basis, self.gamma, self.theta0)]


@kernel
def output(cp, t, q1, q2, dq1, dq2, ref, x, xo):
    g = HEADER
    bits = int(cp[10])
    u1, u2, s1, s2 = equivalent_control(cp, cp[g], cp[g + 1], q1, q2, dq1, dq2, ref, bits & Q_C21)
    w1, w2 = twisting(cp, g + 2, s1, s2, x, xo, bits)
    f1, f2 = compensation(cp, FUZZY, x, xo + 2, dq1, dq2)
    return u1 + w1 + f1, u2 + w2 + f2, f1, f2, s1, s2


@kernel
def derivative(cp, t, q1, q2, dq1, dq2, ref, x, xo, dx, do):
    g = HEADER
    twisting_derivative(cp, t, q1, q2, dq1, dq2, ref, x, xo, dx, do)
    s1, s2, x1, x2 = adaptive_law_inputs(cp[g], cp[g + 1], q1, q2, dq1, dq2, ref, int(cp[10]))
    adaptation(cp, FUZZY, s1, s2, x1, x2, dx, do + 2)


@kernel
def output_and_derivative(cp, t, q1, q2, dq1, dq2, ref, x, xo, dx, do):
    """`output` and `derivative` at one point, each membership computed once."""
    bits = int(cp[10])
    if bits & (Q_ADAPTIVE_INPUTS | Q_ADAPTIVE_DE):  # the law sees other inputs
        derivative(cp, t, q1, q2, dq1, dq2, ref, x, xo, dx, do)
        return output(cp, t, q1, q2, dq1, dq2, ref, x, xo)
    g = HEADER
    u1, u2, s1, s2 = equivalent_control(cp, cp[g], cp[g + 1], q1, q2, dq1, dq2, ref, bits & Q_C21)
    w1, w2 = twisting(cp, g + 2, s1, s2, x, xo, bits)
    twisting_derivative(cp, t, q1, q2, dq1, dq2, ref, x, xo, dx, do)
    f1, f2 = compensate_and_adapt(cp, FUZZY, x, xo + 2, dq1, dq2, s1, s2, dx, do + 2)
    return u1 + w1 + f1, u2 + w2 + f2, f1, f2, s1, s2
