"""Adaptive-gain super-twisting sliding-mode control (AGSTA), written against the
public controller interface only (`smcarm.control.api`).

Source: Y. Shtessel, M. Taleb and F. Plestan, "A novel adaptive-gain supertwisting
sliding mode controller: Methodology and application", Automatica 48 (5), 759–769,
2012, doi:10.1016/j.automatica.2012.02.024 (the law and the gain adaptation of
their Theorem 1).

Per joint, with e = q − q_d and the sliding variable of relative degree one
σ = ė + c e, the super-twisting control with time-varying gains α(t), β(t)

    v_st = −α |σ|^½ sgn(σ) + v,      v̇ = −β sgn(σ)

and the gain adaptation

    α̇ = ω1 √(γ1/2) sgn(|σ| − μ)   if α > α_m,      α̇ = η   if α <= α_m,
    β = 2 ε α + λ + 4 ε²

(ε, λ, γ1, ω1, η, μ > 0; α_m > 0 the floor): α grows at the rate ω1 √(γ1/2) while
|σ| exceeds μ (no real sliding yet) and decreases at that rate once |σ| <= μ, so it
does not overestimate the perturbation's bound; below α_m it grows back at η. The
control uses max(α, α_m), so the gain applied is never below the floor (a sampled
state can dip under it by at most one sample of decrease).

The control is an error acceleration, mapped to torque through the controller's
model (computed-torque form: the gains mean the same on any arm),

    τ = M̂(q) (q̈_d − c ė + v_st) + Ĉ(q, q̇) q̇ + Ĝ(q),

so σ̇ = v_st + δ, δ the acceleration the model lacks (friction, disturbance,
parameter error). Boundary-layer option: ``phi`` > 0 replaces sgn(σ) in v̇ by
sat(σ/φ) (the law itself is continuous; φ = 0 is the published law).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from smcarm.control import api


def agsta_step(cp, t, q, dq, ref, z, dz, u, w):
    n = q.shape[0]
    g = api.gains_at(cp)
    eta, phi = cp[g + api.offset(ETA_AT, n)], cp[g + api.offset(PHI_AT, n)]
    a = w[:n]
    for j in range(n):
        c = cp[g + api.offset(C_AT, n) + j]
        rate = (cp[g + api.offset(OMEGA1_AT, n) + j]
                * math.sqrt(0.5 * cp[g + api.offset(GAMMA1_AT, n) + j]))
        mu, floor = cp[g + api.offset(MU_AT, n) + j], cp[g + api.offset(ALPHA_MIN_AT, n) + j]
        eps, lam = cp[g + api.offset(EPSILON_AT, n) + j], cp[g + api.offset(LAM_AT, n) + j]
        de = dq[j] - ref[n + j]
        s = de + c * (q[j] - ref[j])
        alpha = z[n + j]
        gain = alpha if alpha > floor else floor
        beta = 2.0 * eps * gain + lam + 4.0 * eps * eps
        a[j] = ref[2 * n + j] - c * de - gain * api.sqrt_sgn(s) + z[j]
        dz[j] = -beta * api.sat(s, phi)
        dz[n + j] = rate * api.sgn(abs(s) - mu) if alpha > floor else eta
        u[2 * n + j] = s
        u[n + j] = 0.0
    api.inverse_dynamics(api.model_of(cp), q, dq, a, u[:n], w[n:])


@dataclass(frozen=True, kw_only=True)
class AGSTA(api.Controller):
    """Per joint: surface slope ``c``; adaptation rate constants ``omega1``, ``gamma1``
    (α changes at ω1 √(γ1/2)); band ``mu`` of the real sliding mode; floor
    ``alpha_min`` and start ``alpha0`` of α; ``epsilon`` and ``lam`` of β = 2εα + λ +
    4ε². Scalars: the regrowth rate ``eta``; boundary layer ``phi``. State: v (n),
    then α (n)."""

    name: ClassVar[str] = "agsta"
    label: ClassVar[str] = "AG-STA"
    colour: ClassVar[str] = "C9"
    sliding: ClassVar[bool] = True
    # from rho = 2 |M^-1(q0)| (Fc + Fv 0.3) + 5 rad/s^2 (as ismc, nftsmc) and L = 5 rho:
    # alpha0 = 1.5 sqrt(L) (Levant's rule), alpha_min about alpha0 / 2, lam = 1.1 L
    presets: ClassVar[dict] = {
        "physical": dict(alpha0=[9.5, 10.0], alpha_min=[5.0, 5.0], lam=[44.0, 49.0]),
        "ur5": dict(alpha0=[14.5, 13.5, 19.1, 18.7, 12.6, 41.5],
                    alpha_min=[7.0, 7.0, 10.0, 10.0, 6.0, 20.0],
                    lam=[103.0, 90.0, 178.0, 171.0, 77.0, 841.0]),
        "panda": dict(alpha0=[13.6, 10.1, 10.6, 12.8, 19.6, 21.5, 37.8],
                      alpha_min=[7.0, 5.0, 5.0, 6.0, 10.0, 11.0, 19.0],
                      lam=[90.0, 50.0, 55.0, 80.0, 187.0, 225.0, 697.0]),
    }
    law: ClassVar = agsta_step

    c = api.gain(10.0, "1/s", "slope of σ = ė + c e", check="positive")
    omega1 = api.gain(50.0, "—", "ω1: α changes at ω1 √(γ1/2) (rad^½/s^(5/2))",
                      check="positive")
    gamma1 = api.gain(2.0, "—", "γ1 of the rate ω1 √(γ1/2)", check="positive")
    mu = api.gain(1e-3, "rad/s", "band |σ| ≤ μ of the real sliding mode", check="positive")
    alpha_min = api.gain(5.0, "rad^½/s^(3/2)", "floor α_m of α", check="positive")
    # alpha0 below alpha_min is no error: the law uses max(α, alpha_min), and α rises
    # at eta until it reaches the floor (so a tune may vary the two independently)
    alpha0 = api.gain(10.0, "rad^½/s^(3/2)", "α(0) (below alpha_min it acts as the floor)",
                      check="positive", packed=False)
    epsilon = api.gain(1.0, "rad^½/s^(3/2)", "ε of β = 2εα + λ + 4ε²", check="positive")
    lam = api.gain(50.0, "rad/s³", "λ of β = 2εα + λ + 4ε²", check="positive")
    eta = api.gain(1.0, "rad^½/s^(5/2)", "rate at which α regrows below the floor",
                   check="positive", per_joint=False)
    phi = api.gain(0.0, "rad/s", "boundary layer of sat(σ/φ) in v̇; 0: sgn, as published",
                   check="nonnegative", per_joint=False)

    states = (("v", 1), ("alpha", 1))

    def initial_state(self, n):
        return np.array([0.0] * n + list(self._joint("alpha0", n)))


(C_AT, OMEGA1_AT, GAMMA1_AT, MU_AT, ALPHA_MIN_AT, EPSILON_AT, LAM_AT, ETA_AT,
 PHI_AT) = AGSTA.offsets("c", "omega1", "gamma1", "mu", "alpha_min", "epsilon", "lam", "eta",
                         "phi")
