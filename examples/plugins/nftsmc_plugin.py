"""Nonsingular fast terminal sliding-mode control (NFTSMC) written as a plugin against
smcarm's public controller interface (`smcarm.control.api`). smcarm now ships the same
law as the built-in ``nftsmc`` (`smcarm.control.nftsmc`); this example registers as
``nftsmc-plugin`` so that the two can run side by side.

Surface (Yang & Yang 2011, eq. 7), per joint, with e = q − q_d:

    s = e + k1 |e|^λ1 sgn(e) + k2 |ė|^λ2 sgn(ė),     λ1 > λ2,  1 < λ2 < 2

Along the arm's dynamics ṡ = ė + k1 λ1 |e|^(λ1−1) ė + k2 λ2 |ė|^(λ2−1) ë. The law
commands the error acceleration

    ë* = −(1 / (k2 λ2)) |ė|^(2−λ2) sgn(ė) (1 + k1 λ1 |e|^(λ1−1)) − ρ sat(s/φ) − κ s

(the first term is their equivalent control, nonsingular because 2 − λ2 > 0; the
second and third are the reaching law ṡ = −k2 λ2 |ė|^(λ2−1) (ρ sat(s/φ) + κ s)), and
maps it to torque through the controller's model (computed-torque form, so ρ and κ are
in acceleration units and mean the same on any arm):

    tau = M̂(q) (q̈_d + ë*) + Ĉ(q, q̇) q̇ + Ĝ(q)

Source: L. Yang and J. Yang, "Nonsingular fast terminal sliding-mode control for
nonlinear dynamical systems", Int. J. Robust Nonlinear Control 21 (16), 1865–1879,
2011, doi:10.1002/rnc.1666. Run it with

    smcarm run physical --plugin examples/plugins/nftsmc_plugin.py --controller nftsmc-plugin \
        --set controllers.nftsmc-plugin.preset=physical
    smcarm run panda --plugin examples/plugins/nftsmc_plugin.py --controller nftsmc-plugin \
        --set controllers.nftsmc-plugin.preset=panda
"""

import math
from dataclasses import dataclass
from typing import ClassVar

from smcarm.control import api


def nftsmc_step(cp, t, q, dq, ref, z, dz, u, w):
    n = q.shape[0]
    g = api.gains_at(cp)                 # k1 (n), k2 (n), rho (n), kappa (n), l1, l2, phi
    l1, l2, phi = cp[g + 4 * n], cp[g + 4 * n + 1], cp[g + 4 * n + 2]
    a = w[:n]
    for j in range(n):
        k1, k2, rho, kappa = cp[g + j], cp[g + n + j], cp[g + 2 * n + j], cp[g + 3 * n + j]
        e = q[j] - ref[j]
        de = dq[j] - ref[n + j]
        s = e + k1 * abs(e) ** l1 * api.sgn(e) + k2 * abs(de) ** l2 * api.sgn(de)
        equivalent = -(abs(de) ** (2.0 - l2) * api.sgn(de)
                       * (1.0 + k1 * l1 * abs(e) ** (l1 - 1.0))) / (k2 * l2)
        a[j] = ref[2 * n + j] + equivalent - rho * api.sat(s, phi) - kappa * s
        u[2 * n + j] = s
        u[n + j] = 0.0
    api.inverse_dynamics(api.model_of(cp), q, dq, a, u[:n], w[n:])


@dataclass(frozen=True, kw_only=True)
class NFTSMC(api.Controller):
    """Surface gains ``k1`` (rad^(1−λ1)) and ``k2`` (s^λ2 rad^(1−λ2)) per joint,
    exponents ``lambda1`` > ``lambda2`` with 1 < ``lambda2`` < 2; reaching gains ``rho``
    (rad/s², switching) and ``kappa`` (1/s², proportional) per joint; boundary layer
    ``phi`` (rad, >= 0; 0 = sgn)."""

    name: ClassVar[str] = "nftsmc-plugin"
    label: ClassVar[str] = "NFTSMC (plugin)"
    # rho covers the friction the model lacks, over the joint's inertia: 2 x the Coulomb +
    # viscous bound at 0.3 rad/s over M_jj at the home pose, plus 5 rad/s^2
    presets: ClassVar[dict] = {
        "physical": dict(rho=5.0, phi=1e-3),
        "panda": dict(rho=[7.5, 5.8, 6.3, 6.4, 22.0, 18.0, 112.0], phi=1e-3)}
    law: ClassVar = nftsmc_step

    k1: float | tuple[float, ...] = api.per_joint_field(1.0)
    k2: float | tuple[float, ...] = api.per_joint_field(0.05)
    rho: float | tuple[float, ...] = api.per_joint_field(5.0)
    kappa: float | tuple[float, ...] = api.per_joint_field(50.0)
    lambda1: float = 2.0
    lambda2: float = 1.5
    phi: float = 1e-3

    def __post_init__(self):
        super().__post_init__()
        for name in ("k1", "k2"):
            object.__setattr__(self, name, api.per_joint(name, getattr(self, name), api.positive))
        for name in ("rho", "kappa"):
            object.__setattr__(self, name, api.per_joint(name, getattr(self, name),
                                                         api.nonnegative))
        object.__setattr__(self, "lambda2", api.finite("lambda2", self.lambda2, low=1.0, high=2.0,
                                                       low_open=True, high_open=True))
        object.__setattr__(self, "lambda1", api.finite("lambda1", self.lambda1))
        if not self.lambda1 > self.lambda2:
            raise ValueError(f"lambda1 must be > lambda2 = {self.lambda2:g} (Yang & Yang 2011), "
                             f"got {self.lambda1:g}")
        object.__setattr__(self, "phi", api.nonnegative("phi", self.phi))
        if not math.isfinite(self.lambda1):
            raise ValueError("lambda1 must be finite")

    def _gains(self, n):
        return [*self._joint("k1", n), *self._joint("k2", n), *self._joint("rho", n),
                *self._joint("kappa", n), self.lambda1, self.lambda2, self.phi]
