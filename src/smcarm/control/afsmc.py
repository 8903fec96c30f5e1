"""Adaptive fuzzy sliding-mode control (thesis 4.35): SMC plus the fuzzy estimate F̂.

    tau = M ddq_r + C dq_r + G + F̂(dq) − K sat(s / phi),   dθ_i/dt = −Γ_i⁻¹ s_i xi(dq_i)
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from smcarm import _validate as v
from smcarm._jit import kernel, offset
from smcarm.control.base import HEADER, Q_ADAPTIVE_DE, Q_ADAPTIVE_INPUTS, Q_C21, Controller
from smcarm.control.fuzzy import (FuzzyBasis, adaptation, adaptive_law_inputs,
                                  compensate_and_adapt, compensation, pack_fuzzy)
from smcarm.control.surface import equivalent_control, sat

CODE = 2
FUZZY = offset(HEADER + 5)


class AdaptiveFuzzy:
    """Fields and state shared by the two adaptive-fuzzy controllers."""

    def _check_fuzzy(self):
        if not isinstance(self.basis, FuzzyBasis):
            raise ValueError(f"basis must be an smcarm FuzzyBasis, got {type(self.basis).__name__}")
        object.__setattr__(self, "gamma", v.pair("gamma", self.gamma, v.positive))
        object.__setattr__(self, "theta0", v.finite("theta0", self.theta0))

    @property
    def weights_offset(self) -> int:
        return 0

    @property
    def state_size(self):
        return self.weights_offset + 2 * self.basis.size

    def state_labels(self):
        n = self.basis.size
        return ([f"z{i + 1}" for i in range(self.weights_offset)]
                + [f"theta{j + 1}_{l + 1}" for j in range(2) for l in range(n)])

    def initial_state(self):
        x = np.zeros(self.state_size)
        x[self.weights_offset:] = self.theta0
        return x


@dataclass(frozen=True, kw_only=True)
class AFSMC(AdaptiveFuzzy, Controller):
    """Parameters: ``c``, ``K``, ``phi`` as `SMC`; fuzzy ``basis``, adaptation gain
    ``gamma`` (Γ per joint, > 0), initial weights ``theta0``. State: θ1, θ2."""

    name: ClassVar[str] = "afsmc"
    code: ClassVar[int] = CODE
    presets: ClassVar[dict] = {"table-5.4": dict(c=(10.0, 10.0), K=(20.0, 20.0))}

    c: tuple[float, float] = (10.0, 10.0)
    K: tuple[float, float] = (20.0, 20.0)
    phi: float = 0.0
    basis: FuzzyBasis = field(default_factory=FuzzyBasis.text)
    gamma: tuple[float, float] = (1e-4, 1e-4)
    theta0: float = 0.1

    def __post_init__(self):
        super().__post_init__()
        object.__setattr__(self, "c", v.pair("c", self.c, v.positive))
        object.__setattr__(self, "K", v.pair("K", self.K, v.nonnegative))
        object.__setattr__(self, "phi", v.nonnegative("phi", self.phi))
        self._check_fuzzy()

    def _gains(self):
        return [*self.c, *self.K, self.phi, *pack_fuzzy(self.basis, self.gamma, self.theta0)]


@kernel
def _torque(cp, u1, u2, s1, s2, f1, f2):
    g = HEADER
    phi = cp[g + 4]
    return u1 + f1 - cp[g + 2] * sat(s1, phi), u2 + f2 - cp[g + 3] * sat(s2, phi), f1, f2, s1, s2


@kernel
def output(cp, t, q1, q2, dq1, dq2, ref, x, xo):
    g = HEADER
    bits = int(cp[10])
    u1, u2, s1, s2 = equivalent_control(cp, cp[g], cp[g + 1], q1, q2, dq1, dq2, ref, bits & Q_C21)
    f1, f2 = compensation(cp, FUZZY, x, xo, dq1, dq2)
    return _torque(cp, u1, u2, s1, s2, f1, f2)


@kernel
def derivative(cp, t, q1, q2, dq1, dq2, ref, x, xo, dx, do):
    g = HEADER
    s1, s2, x1, x2 = adaptive_law_inputs(cp[g], cp[g + 1], q1, q2, dq1, dq2, ref, int(cp[10]))
    adaptation(cp, FUZZY, s1, s2, x1, x2, dx, do)


@kernel
def output_and_derivative(cp, t, q1, q2, dq1, dq2, ref, x, xo, dx, do):
    """`output` and `derivative` at one point, each membership computed once."""
    bits = int(cp[10])
    if bits & (Q_ADAPTIVE_INPUTS | Q_ADAPTIVE_DE):  # the law sees other inputs
        derivative(cp, t, q1, q2, dq1, dq2, ref, x, xo, dx, do)
        return output(cp, t, q1, q2, dq1, dq2, ref, x, xo)
    g = HEADER
    u1, u2, s1, s2 = equivalent_control(cp, cp[g], cp[g + 1], q1, q2, dq1, dq2, ref, bits & Q_C21)
    f1, f2 = compensate_and_adapt(cp, FUZZY, x, xo, dq1, dq2, s1, s2, dx, do)
    return _torque(cp, u1, u2, s1, s2, f1, f2)
