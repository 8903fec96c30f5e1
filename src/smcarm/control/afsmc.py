"""Adaptive fuzzy sliding-mode control (thesis 4.35): SMC plus the fuzzy estimate F̂.

    tau = M ddq_r + C dq_r + G + F̂(dq) − K sat(s / phi),   dθ_j/dt = −Γ_j⁻¹ s_j xi(dq_j)
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from smcarm import _validate as v
from smcarm._jit import kernel
from smcarm.control.base import Controller, gains_at
from smcarm.control.fuzzy import FuzzyBasis, compensate_and_adapt, pack_fuzzy
from smcarm.control.surface import equivalent_control, sat

CODE = 2


class AdaptiveFuzzy:
    """Fields, state and kernel pieces shared by the two adaptive-fuzzy controllers:
    the state is (z: `twisting_states` per joint, then θ_1 … θ_n, each basis.size)."""

    twisting_states = 0

    def _check_fuzzy(self):
        if not isinstance(self.basis, FuzzyBasis):
            raise ValueError(f"basis must be an smcarm FuzzyBasis, got {type(self.basis).__name__}")
        object.__setattr__(self, "gamma", v.per_joint("gamma", self.gamma, v.positive))
        object.__setattr__(self, "theta0", v.per_joint("theta0", self.theta0))

    def state_size(self, n):
        return (self.twisting_states + self.basis.size) * n

    def state_labels(self, n):
        nb = self.basis.size
        return ([f"z{j + 1}" for j in range(self.twisting_states * n)]
                + [f"theta{j + 1}_{l + 1}" for j in range(n) for l in range(nb)])

    def initial_state(self, n):
        x = np.zeros(self.state_size(n))
        # each joint's weights start at its theta0
        x[self.twisting_states * n:] = np.repeat(self._joint("theta0", n), self.basis.size)
        return x

    def _fuzzy(self, n):
        return pack_fuzzy(self.basis, self._joint("gamma", n), self._joint("theta0", n)[0])


@dataclass(frozen=True, kw_only=True)
class AFSMC(AdaptiveFuzzy, Controller):
    """Parameters: ``c``, ``K``, ``phi`` as `SMC`; fuzzy ``basis``, adaptation gain
    ``gamma`` (Γ per joint, > 0), initial weights ``theta0``. State: θ_1 … θ_n."""

    name: ClassVar[str] = "afsmc"
    label: ClassVar[str] = "AF-SMC"
    colour: ClassVar[str] = "C2"
    sliding: ClassVar[bool] = True
    code: ClassVar[int] = CODE
    inertia_gains: ClassVar[dict] = {'K': 1, 'gamma': -1, 'theta0': 1}
    presets: ClassVar[dict] = {"table-5.4": dict(c=10.0, K=20.0)}

    c: float | tuple[float, ...] = v.per_joint_field(10.0)
    K: float | tuple[float, ...] = v.per_joint_field(20.0)
    phi: float = 0.0
    basis: FuzzyBasis = field(default_factory=FuzzyBasis.text)
    gamma: float | tuple[float, ...] = v.per_joint_field(1e-4)
    theta0: float | tuple[float, ...] = v.per_joint_field(0.1)

    def __post_init__(self):
        super().__post_init__()
        object.__setattr__(self, "c", v.per_joint("c", self.c, v.positive))
        object.__setattr__(self, "K", v.per_joint("K", self.K, v.nonnegative))
        object.__setattr__(self, "phi", v.nonnegative("phi", self.phi))
        self._check_fuzzy()

    @classmethod
    def suggested_gains(cls, *, bandwidth=10.0, disturbance=None):
        """c = ω; K = 2 L, φ = 0.05 L/ω as `SMC`; Γ = 1/ω² (the weights adapt on the
        loop's time scale); θ(0) = 0."""
        omega, bound = cls._rule_inputs(bandwidth, disturbance)
        return dict(c=omega, K=2.0 * bound, phi=0.05 * bound / omega, gamma=1.0 / omega ** 2,
                    theta0=0.0)

    def _gains(self, n):
        return [*self._joint("c", n), *self._joint("K", n), self.phi, *self._fuzzy(n)]


@kernel
def step(cp, t, q, dq, ref, z, dz, u, w):
    n = q.shape[0]
    g = gains_at(cp)
    tau, f, s = u[:n], u[n:2 * n], u[2 * n:]
    equivalent_control(cp, g, q, dq, ref, tau, s, w)
    compensate_and_adapt(cp, g + 2 * n + 1, z, dq, s, dz, f)
    phi = cp[g + 2 * n]
    for j in range(n):
        tau[j] = tau[j] + f[j] - cp[g + n + j] * sat(s[j], phi)
