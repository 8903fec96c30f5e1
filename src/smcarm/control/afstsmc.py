"""Adaptive fuzzy super-twisting sliding-mode control, the thesis's proposal (4.24):

    tau = M ddq_r + C dq_r + G + F̂(dq) − k_sqrt |s|^½ sgn(s) + z
    dz/dt = −k_int sgn(s),     dθ_j/dt = −Γ_j⁻¹ s_j xi(dq_j)

(4.31 prints M ddq + C dq: a typo for the _r terms.)
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import ClassVar

from smcarm._jit import kernel
from smcarm.control.afsmc import GAMMA, THETA0, AdaptiveFuzzy
from smcarm.control.base import Controller, gains_at
from smcarm.control.fuzzy import FuzzyBasis, compensate_and_adapt
from smcarm.control.gains import offset
from smcarm.control.smc import SLOPE
from smcarm.control.stsmc import K_INT, K_SQRT, PERTURBATION_BOUND, twisting, twisting_gains
from smcarm.control.surface import equivalent_control

CODE = 3


@dataclass(frozen=True, kw_only=True)
class AFSTSMC(AdaptiveFuzzy, Controller):
    """``c``, ``k_sqrt``, ``k_int``, ``perturbation_bound`` as `STSMC`; ``basis``,
    ``gamma``, ``theta0`` as `AFSMC`. State: z (n), then θ_1 … θ_n."""

    name: ClassVar[str] = "afstsmc"
    label: ClassVar[str] = "AF-STSMC"
    colour: ClassVar[str] = "C3"
    sliding: ClassVar[bool] = True
    code: ClassVar[int] = CODE
    states = (("z", 1),)
    presets: ClassVar[dict] = {
        # Table 5.3 read as eq. 4.7 does: k1 = 0.5 the sqrt gain, k2 = 2 the integral gain
        "table-5.3": dict(c=10.0, k_sqrt=0.5, k_int=2.0),
        # Table 5.3 read as the appendix code names them: k1 = 0.5 the integral gain
        "table-5.3-code-reading": dict(c=10.0, k_sqrt=2.0, k_int=0.5),
        # what the appendix code runs: sqrt gain 5, integral gain 0.2, sigma = pi/24
        "appendix": dict(c=10.0, k_sqrt=5.0, k_int=0.2, basis=FuzzyBasis.code()),
    }

    c = SLOPE
    # Table 5.3 read as eq. 4.7 does
    k_sqrt = replace(K_SQRT, default=0.5)
    k_int = replace(K_INT, default=2.0)
    perturbation_bound = PERTURBATION_BOUND
    basis: FuzzyBasis = field(default_factory=FuzzyBasis.text)
    gamma = GAMMA
    theta0 = THETA0

    def __post_init__(self):
        super().__post_init__()
        twisting_gains(self)

    @classmethod
    def suggested_gains(cls, *, bandwidth=10.0, disturbance=None):
        """c = ω; k_sqrt = 1.5 √L, k_int = 1.1 L (Levant), L the perturbation bound;
        Γ = 1/ω²; θ(0) = 0."""
        omega, bound = cls._rule_inputs(bandwidth, disturbance)
        return dict(c=omega, k_sqrt=1.5 * bound ** 0.5, k_int=1.1 * bound,
                    perturbation_bound=bound, gamma=1.0 / omega ** 2, theta0=0.0)



C_AT, K_SQRT_AT, K_INT_AT, FUZZY_AT = AFSTSMC.offsets("c", "k_sqrt", "k_int", "end")


@kernel
def step(cp, t, q, dq, ref, z, dz, u, w):
    n = q.shape[0]
    g = gains_at(cp)
    tau, f, s = u[:n], u[n:2 * n], u[2 * n:]
    c = g + offset(C_AT, n)
    equivalent_control(cp, c, q, dq, ref, tau, s, w)
    twisting(cp, g + offset(K_SQRT_AT, n), g + offset(K_INT_AT, n), s, z[:n], dz[:n], tau)
    compensate_and_adapt(cp, g + offset(FUZZY_AT, n), z[n:], dq, s, dz[n:], f)
    for j in range(n):
        tau[j] = tau[j] + f[j]
