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

from dataclasses import dataclass
from typing import ClassVar

from smcarm.control import api


def nftsmc_step(cp, t, q, dq, ref, z, dz, u, w):
    n = q.shape[0]
    g = api.gains_at(cp)
    l1, l2 = cp[g + api.offset(LAMBDA1_AT, n)], cp[g + api.offset(LAMBDA2_AT, n)]
    phi = cp[g + api.offset(PHI_AT, n)]
    a = w[:n]
    for j in range(n):
        k1, k2 = cp[g + api.offset(K1_AT, n) + j], cp[g + api.offset(K2_AT, n) + j]
        rho, kappa = cp[g + api.offset(RHO_AT, n) + j], cp[g + api.offset(KAPPA_AT, n) + j]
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
    """Surface gains ``k1``, ``k2`` per joint, exponents ``lambda1`` > ``lambda2`` with
    1 < ``lambda2`` < 2; reaching gains ``rho``, ``kappa`` per joint; boundary layer
    ``phi``."""

    name: ClassVar[str] = "nftsmc-plugin"
    label: ClassVar[str] = "NFTSMC (plugin)"
    # rho covers the friction the model lacks, over the joint's inertia: 2 x the Coulomb +
    # viscous bound at 0.3 rad/s over M_jj at the home pose, plus 5 rad/s^2
    presets: ClassVar[dict] = {
        "physical": dict(rho=5.0, phi=1e-3),
        "panda": dict(rho=[7.5, 5.8, 6.3, 6.4, 22.0, 18.0, 112.0], phi=1e-3)}
    law: ClassVar = nftsmc_step

    k1 = api.gain(1.0, "rad^(1−λ1)", "weight of |e|^λ1", check="positive")
    k2 = api.gain(0.05, "s^λ2 rad^(1−λ2)", "weight of |ė|^λ2", check="positive")
    rho = api.gain(5.0, "rad/s²", "switching gain", check="nonnegative")
    kappa = api.gain(50.0, "1/s²", "proportional reaching gain", check="nonnegative")
    lambda1 = api.gain(2.0, "—", "exponent of e (> lambda2)", per_joint=False)
    lambda2 = api.gain(1.5, "—", "exponent of ė", per_joint=False, low=1.0, high=2.0,
                       low_open=True, high_open=True)
    phi = api.gain(1e-3, "rad", "boundary layer; 0: sgn", check="nonnegative", per_joint=False)

    def __post_init__(self):
        super().__post_init__()
        if not self.lambda1 > self.lambda2:
            raise ValueError(f"lambda1 must be > lambda2 = {self.lambda2:g} (Yang & Yang 2011), "
                             f"got {self.lambda1:g}")


K1_AT, K2_AT, RHO_AT, KAPPA_AT, LAMBDA1_AT, LAMBDA2_AT, PHI_AT = NFTSMC.offsets(
    "k1", "k2", "rho", "kappa", "lambda1", "lambda2", "phi")
