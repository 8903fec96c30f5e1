"""Adaptive fuzzy sliding-mode control (thesis 4.35): SMC plus the fuzzy estimate F̂.

    tau = M ddq_r + C dq_r + G + F̂(dq) − K sat(s / phi),   dθ_j/dt = −Γ_j⁻¹ s_j xi(dq_j)
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from smcarm._jit import kernel
from smcarm.control.base import Controller, gains_at
from smcarm.control.fuzzy import FuzzyBasis, compensate_and_adapt, pack_fuzzy
from smcarm.control.gains import gain, offset
from smcarm.control.smc import LAYER, SLOPE, SWITCHING
from smcarm.control.surface import equivalent_control, sat

CODE = 2

#: The adaptive law's gains, shared by AF-SMC and AF-STSMC (packed in the fuzzy block,
#: `smcarm.control.fuzzy.pack_fuzzy`, after the declared gains).
GAMMA = gain(1e-4, "rad/(N·m)", "Γ of the adaptive law dθ/dt = −Γ⁻¹ s ξ(dq): the "
             "adaptation gain is Γ⁻¹", check="positive", inertia=-1,
             acceleration_unit="s²", packed=False)
THETA0 = gain(0.1, "N·m", "every initial weight θ(0) of the joint", inertia=1,
              acceleration_unit="rad/s²", packed=False)


class AdaptiveFuzzy:
    """Fields, state and kernel pieces shared by the two adaptive-fuzzy controllers:
    the state is the class's `states` (AF-STSMC's z, n entries), then θ_1 … θ_n, each
    basis.size."""

    def __post_init__(self):
        super().__post_init__()
        if not isinstance(self.basis, FuzzyBasis):
            raise ValueError(f"basis must be an smcarm FuzzyBasis, got {type(self.basis).__name__}")

    def state_blocks(self):
        return (*self.states, ("theta", self.basis.size))

    def initial_state(self, n):
        x = np.zeros(self.state_size(n))
        # each joint's weights start at its theta0
        x[self.state_slices(n)["theta"]] = np.repeat(self._joint("theta0", n), self.basis.size)
        return x

    def _gains(self, n):
        """The declared gains, then the fuzzy block (`pack_fuzzy`)."""
        return [*super()._gains(n),
                *pack_fuzzy(self.basis, self._joint("gamma", n), self._joint("theta0", n)[0])]


@dataclass(frozen=True, kw_only=True)
class AFSMC(AdaptiveFuzzy, Controller):
    """``c``, ``K``, ``phi`` as `SMC`; the fuzzy ``basis`` (a `FuzzyBasis`), ``gamma``
    and ``theta0`` of the adaptive law. State: θ_1 … θ_n."""

    name: ClassVar[str] = "afsmc"
    label: ClassVar[str] = "AF-SMC"
    colour: ClassVar[str] = "C2"
    sliding: ClassVar[bool] = True
    code: ClassVar[int] = CODE
    presets: ClassVar[dict] = {"table-5.4": dict(c=10.0, K=20.0)}

    c = SLOPE
    K = SWITCHING
    phi = LAYER
    basis: FuzzyBasis = field(default_factory=FuzzyBasis.text)
    gamma = GAMMA
    theta0 = THETA0

    @classmethod
    def suggested_gains(cls, *, bandwidth=10.0, disturbance=None):
        """c = ω; K = 2 L, φ = 0.05 L/ω as `SMC`; Γ = 1/ω² (the weights adapt on the
        loop's time scale); θ(0) = 0."""
        omega, bound = cls._rule_inputs(bandwidth, disturbance)
        return dict(c=omega, K=2.0 * bound, phi=0.05 * bound / omega, gamma=1.0 / omega ** 2,
                    theta0=0.0)



C_AT, K_AT, PHI_AT, FUZZY_AT = AFSMC.offsets("c", "K", "phi", "end")


@kernel
def step(cp, t, q, dq, ref, z, dz, u, w):
    n = q.shape[0]
    g = gains_at(cp)
    tau, f, s = u[:n], u[n:2 * n], u[2 * n:]
    c = g + offset(C_AT, n)
    equivalent_control(cp, c, q, dq, ref, tau, s, w)
    compensate_and_adapt(cp, g + offset(FUZZY_AT, n), z, dq, s, dz, f)
    phi = cp[g + offset(PHI_AT, n)]
    k = g + offset(K_AT, n)
    for j in range(n):
        tau[j] = tau[j] + f[j] - cp[k + j] * sat(s[j], phi)
