"""Super-twisting sliding-mode control (thesis 4.34, 4.7):

    tau = M ddq_r + C dq_r + G − k_sqrt |s|^½ sgn(s) + z,     dz/dt = −k_int sgn(s)

The thesis names the gains k1, k2 ambiguously: eq. 4.7 makes k1 the square-root
gain, the appendix code makes k1 the integral gain. Both readings are presets.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from smcarm._jit import kernel
from smcarm.control.base import Controller, gains_at
from smcarm.control.gains import gain, offset
from smcarm.control.smc import SLOPE
from smcarm.control.surface import equivalent_control, sgn, sqrt_sgn

CODE = 1

#: The super-twisting gains, shared by ST-SMC and AF-STSMC (which changes the defaults).
K_SQRT = gain(20.0, "N·m/(rad/s)^½", "square-root gain: the torque −k_sqrt |s|^½ sgn(s)",
              check="nonnegative", inertia=1, acceleration_unit="rad^½/s^(3/2)")
K_INT = gain(50.0, "N·m/s", "integral gain: dz/dt = −k_int sgn(s)", check="nonnegative",
             inertia=1, acceleration_unit="rad/s³", exceeds="perturbation_bound")
PERTURBATION_BOUND = gain(None, "N·m/s", "L, the bound on the rate of the torque the model "
                          "lacks (given: k_int > L is checked, and reports show the "
                          "Moreno–Osorio reaching bound)", check="nonnegative", inertia=1,
                          acceleration_unit="rad/s³", packed=False, optional=True, tune=False)


def twisting_gains(self):
    """Where the perturbation's rate bound L (``perturbation_bound``) is given, the
    super-twisting algorithm's necessary condition k_sqrt > 0, k_int > L on every joint
    (`smcarm.lyapunov`)."""
    if self.perturbation_bound is None:
        return
    bound = self.perturbation_bound
    sizes = {np.size(x) for x in (self.k_sqrt, self.k_int, bound)} - {1}
    if len(sizes) > 1:  # lists of different lengths: the arm's joint count decides
        return
    k1, k2, L = np.broadcast_arrays(*(np.atleast_1d(np.asarray(x, dtype=float))
                                      for x in (self.k_sqrt, self.k_int, bound)))
    for j in range(k1.size):
        where = f" (joint {j + 1})" if k1.size > 1 else ""
        if not k1[j] > 0.0:
            raise ValueError(f"k_sqrt must be > 0 where perturbation_bound is given: the "
                             f"super-twisting algorithm needs k_sqrt > 0 and k_int > "
                             f"perturbation_bound to converge{where}, got k_sqrt {k1[j]:g}")
        if not k2[j] > L[j]:
            raise ValueError(f"k_int must exceed perturbation_bound: the super-twisting "
                             f"algorithm converges only if k_int > L, the bound on the "
                             f"perturbation's rate (Moreno & Osorio 2012){where}; got k_int "
                             f"{k2[j]:g} <= perturbation_bound {L[j]:g}")


@dataclass(frozen=True, kw_only=True)
class STSMC(Controller):
    """Slope ``c``, super-twisting gains ``k_sqrt``, ``k_int`` per joint; optional
    ``perturbation_bound`` L: given, the gains must satisfy k_sqrt > 0 and k_int > L,
    and reports show the Moreno–Osorio reaching bound (`smcarm.lyapunov`). State: the
    integral term z (n)."""

    name: ClassVar[str] = "stsmc"
    label: ClassVar[str] = "ST-SMC"
    colour: ClassVar[str] = "C1"
    sliding: ClassVar[bool] = True
    code: ClassVar[int] = CODE
    presets: ClassVar[dict] = {
        # Table 5.4, K1 = 20, K2 = 50, read as eq. 4.7 does (K1 the sqrt gain)
        "table-5.4": dict(c=10.0, k_sqrt=20.0, k_int=50.0),
        # the same table read as the appendix code names its gains (K1 the integral gain)
        "table-5.4-code-reading": dict(c=10.0, k_sqrt=50.0, k_int=20.0),
    }

    c = SLOPE
    k_sqrt = K_SQRT
    k_int = K_INT
    perturbation_bound = PERTURBATION_BOUND

    def __post_init__(self):
        super().__post_init__()
        twisting_gains(self)

    states = (("z", 1),)

    @classmethod
    def suggested_gains(cls, *, bandwidth=10.0, disturbance=None):
        """c = ω; Levant's rule on the bound L: k_sqrt = 1.5 √L, k_int = 1.1 L (and L
        as the perturbation bound)."""
        omega, bound = cls._rule_inputs(bandwidth, disturbance)
        return dict(c=omega, k_sqrt=1.5 * bound ** 0.5, k_int=1.1 * bound,
                    perturbation_bound=bound)



C_AT, K_SQRT_AT, K_INT_AT = STSMC.offsets("c", "k_sqrt", "k_int")


@kernel
def twisting(cp, k_at, int_at, s, z, dz, tau):
    """Add −k_sqrt |s|^½ sgn(s) + z to tau and write dz = −k_int sgn(s); k_sqrt at
    cp[k_at:k_at+n], k_int at cp[int_at:int_at+n]."""
    n = s.shape[0]
    for j in range(n):
        w = -cp[k_at + j] * sqrt_sgn(s[j]) + z[j]
        tau[j] = tau[j] + w
        dz[j] = -cp[int_at + j] * sgn(s[j])


@kernel
def step(cp, t, q, dq, ref, z, dz, u, w):
    n = q.shape[0]
    g = gains_at(cp)
    tau, s = u[:n], u[2 * n:]
    equivalent_control(cp, g + offset(C_AT, n), q, dq, ref, tau, s, w)
    twisting(cp, g + offset(K_SQRT_AT, n), g + offset(K_INT_AT, n), s, z, dz, tau)
    for j in range(n):
        u[n + j] = 0.0
