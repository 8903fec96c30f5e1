"""Adaptive fuzzy super-twisting sliding-mode control, the thesis's proposal (4.24):

    tau = M ddq_r + C dq_r + G + F̂(dq) − k_sqrt |s|^½ sgn(s) + z
    dz/dt = −k_int sgn(s),     dθ_j/dt = −Γ_j⁻¹ s_j xi(dq_j)

(4.31 prints M ddq + C dq: a typo for the _r terms.)
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

from smcarm import _validate as v
from smcarm._jit import kernel
from smcarm.control.afsmc import AdaptiveFuzzy
from smcarm.control.base import Controller, gains_at
from smcarm.control.fuzzy import FuzzyBasis, compensate_and_adapt
from smcarm.control.stsmc import twisting, twisting_gains
from smcarm.control.surface import equivalent_control

CODE = 3


@dataclass(frozen=True, kw_only=True)
class AFSTSMC(AdaptiveFuzzy, Controller):
    """Parameters: ``c``, ``k_sqrt``, ``k_int``, ``perturbation_bound`` as `STSMC`; ``basis``, ``gamma``,
    ``theta0`` as `AFSMC`. State: z (n), then θ_1 … θ_n."""

    name: ClassVar[str] = "afstsmc"
    label: ClassVar[str] = "AF-STSMC"
    colour: ClassVar[str] = "C3"
    sliding: ClassVar[bool] = True
    code: ClassVar[int] = CODE
    twisting_states = 1
    inertia_gains: ClassVar[dict] = {'k_sqrt': 1, 'k_int': 1, 'perturbation_bound': 1,
                                     'gamma': -1, 'theta0': 1}
    presets: ClassVar[dict] = {
        # Table 5.3 read as eq. 4.7 does: k1 = 0.5 the sqrt gain, k2 = 2 the integral gain
        "table-5.3": dict(c=10.0, k_sqrt=0.5, k_int=2.0),
        # Table 5.3 read as the appendix code names them: k1 = 0.5 the integral gain
        "table-5.3-code-reading": dict(c=10.0, k_sqrt=2.0, k_int=0.5),
        # what the appendix code runs: sqrt gain 5, integral gain 0.2, sigma = pi/24
        "appendix": dict(c=10.0, k_sqrt=5.0, k_int=0.2, basis=FuzzyBasis.code()),
    }

    c: float | tuple[float, ...] = v.per_joint_field(10.0)
    k_sqrt: float | tuple[float, ...] = v.per_joint_field(0.5)
    k_int: float | tuple[float, ...] = v.per_joint_field(2.0)
    perturbation_bound: float | tuple[float, ...] | None = v.per_joint_field(None)
    basis: FuzzyBasis = field(default_factory=FuzzyBasis.text)
    gamma: float | tuple[float, ...] = v.per_joint_field(1e-4)
    theta0: float | tuple[float, ...] = v.per_joint_field(0.1)

    def __post_init__(self):
        super().__post_init__()
        object.__setattr__(self, "c", v.per_joint("c", self.c, v.positive))
        twisting_gains(self)
        self._check_fuzzy()

    @classmethod
    def suggested_gains(cls, *, bandwidth=10.0, disturbance=None):
        """c = ω; k_sqrt = 1.5 √L, k_int = 1.1 L (Levant), L the perturbation bound;
        Γ = 1/ω²; θ(0) = 0."""
        omega, bound = cls._rule_inputs(bandwidth, disturbance)
        return dict(c=omega, k_sqrt=1.5 * bound ** 0.5, k_int=1.1 * bound,
                    perturbation_bound=bound, gamma=1.0 / omega ** 2, theta0=0.0)

    def _gains(self, n):
        return [*self._joint("c", n), *self._joint("k_sqrt", n), *self._joint("k_int", n),
                *self._fuzzy(n)]


@kernel
def step(cp, t, q, dq, ref, z, dz, u, w):
    n = q.shape[0]
    g = gains_at(cp)
    tau, f, s = u[:n], u[n:2 * n], u[2 * n:]
    equivalent_control(cp, g, q, dq, ref, tau, s, w)
    twisting(cp, g + n, s, z[:n], dz[:n], tau)
    compensate_and_adapt(cp, g + 3 * n, z[n:], dq, s, dz[n:], f)
    for j in range(n):
        tau[j] = tau[j] + f[j]
