"""Nonsingular fast terminal sliding-mode control (NFTSMC), written against the public
controller interface only (`smcarm.control.api`); the plugin example
``examples/plugins/nftsmc_plugin.py`` (registered as ``nftsmc-plugin``) is the same law.

Source: L. Yang and J. Yang, "Nonsingular fast terminal sliding-mode control for
nonlinear dynamical systems", Int. J. Robust Nonlinear Control 21 (16), 1865–1879,
2011, doi:10.1002/rnc.1666.

Surface, per joint, with e = q − q_d:

    s = e + k1 |e|^λ1 sgn(e) + k2 |ė|^λ2 sgn(ė),     λ1 > λ2,  1 < λ2 < 2

(the published ranges; both are checked, and a gain outside them is refused naming
the field). Along the arm ṡ = ė (1 + k1 λ1 |e|^(λ1−1)) + k2 λ2 |ė|^(λ2−1) ë. The law
commands the error acceleration

    ë* = −(1 / (k2 λ2)) |ė|^(2−λ2) sgn(ė) (1 + k1 λ1 |e|^(λ1−1)) − ρ sat(s/φ) − κ s

(the first term is their equivalent control, free of singularity because 2 − λ2 > 0;
with the rest, ṡ = −k2 λ2 |ė|^(λ2−1) (ρ sat(s/φ) + κ s) + k2 λ2 |ė|^(λ2−1) δ, δ the
acceleration the model lacks), mapped to torque through the controller's model, so
ρ and κ are in acceleration units and mean the same on any arm:

    τ = M̂(q) (q̈_d + ë*) + Ĉ(q, q̇) q̇ + Ĝ(q)

On s = 0 the error reaches zero in the finite time

    T(e0) = ∫_0^|e0| (k2 / (x + k1 x^λ1))^(1/λ2) dx

(finite because 1/λ2 < 1; their closed form is a hypergeometric function).
"""

from __future__ import annotations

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


def check_exponents(self):
    """The published ranges (Yang & Yang 2011): λ1 > λ2 (1 < λ2 < 2 is declared)."""
    if not self.lambda1 > self.lambda2:
        raise ValueError(f"lambda1 must be > lambda2 = {self.lambda2:g} (Yang & Yang 2011), "
                         f"got {self.lambda1:g}")


@dataclass(frozen=True, kw_only=True)
class NFTSMC(api.Controller):
    """Surface gains ``k1``, ``k2`` per joint, exponents ``lambda1`` > ``lambda2`` with
    1 < ``lambda2`` < 2; reaching gains ``rho`` and ``kappa`` per joint; boundary layer
    ``phi``. No state."""

    name: ClassVar[str] = "nftsmc"
    label: ClassVar[str] = "NFTSMC"
    colour: ClassVar[str] = "C8"
    sliding: ClassVar[bool] = True
    # rho covers the friction the model lacks, over the arm's inertia:
    # 2 |M^-1(q0)| (Fc + Fv 0.3 rad/s) + 5 rad/s^2 (|.| entrywise; docs/guide/controllers.md)
    presets: ClassVar[dict] = {
        "physical": dict(rho=[8.0, 9.0], phi=1e-3),
        "ur5": dict(rho=[19.0, 16.0, 32.0, 31.0, 14.0, 153.0], phi=1e-3),
        "panda": dict(rho=[16.0, 9.0, 10.0, 15.0, 34.0, 41.0, 127.0], phi=1e-3)}
    law: ClassVar = nftsmc_step

    k1 = api.gain(1.0, "rad^(1−λ1)", "weight of the terminal term |e|^λ1", check="positive")
    k2 = api.gain(0.05, "s^λ2 rad^(1−λ2)", "weight of the term |ė|^λ2", check="positive")
    rho = api.gain(5.0, "rad/s²", "switching gain of the reaching law", check="nonnegative")
    kappa = api.gain(50.0, "1/s²", "proportional gain of the reaching law",
                     check="nonnegative")
    lambda1 = api.gain(2.0, "—", "exponent of e", per_joint=False,
                       constraint="finite, > `lambda2`")
    lambda2 = api.gain(1.5, "—", "exponent of ė", per_joint=False, low=1.0, high=2.0,
                       low_open=True, high_open=True)
    phi = api.gain(1e-3, "rad", "boundary layer of sat(s/φ); 0: sgn", check="nonnegative",
                   per_joint=False)

    def __post_init__(self):
        super().__post_init__()
        check_exponents(self)


K1_AT, K2_AT, RHO_AT, KAPPA_AT, LAMBDA1_AT, LAMBDA2_AT, PHI_AT = NFTSMC.offsets(
    "k1", "k2", "rho", "kappa", "lambda1", "lambda2", "phi")
