"""Integral sliding-mode control (ISMC) on the nominal computed-torque law, written
against the public controller interface only (`smcarm.control.api`).

Source: V. Utkin and J. Shi, "Integral sliding mode in systems operating under
uncertainty conditions", Proc. 35th IEEE Conference on Decision and Control, Kobe,
1996, pp. 4591–4596, doi:10.1109/CDC.1996.577594.

Utkin and Shi split the control of ẋ = f(x) + B(x) u + h (h matched) into a nominal
part u0, designed for the undisturbed plant, and a discontinuous part u1, and slide
on

    s = σ0(x) + z,    ż = −(∂σ0/∂x) (f + B u0),    z(0) = −σ0(x(0)),

so s(0) = 0 whatever the initial state: there is no reaching phase, and from t = 0
the motion is the nominal closed loop's, with h rejected. For the arm
M(q) q̈ + C(q, q̇) q̇ + G(q) = τ − F (F: friction and disturbances the controller's
model lacks), with x = (q, q̇), σ0 = q̇ (so ∂σ0/∂x · B = M̂⁻¹, invertible) and the
computed-torque nominal law (e = q − q_d, per joint)

    a0 = −Kp e − Kd ė,    u0 = M̂(q) (q̈_d + a0) + Ĉ(q, q̇) q̇ + Ĝ(q),

the integral sliding variable and its internal state are

    s = q̇ + z,    ż = −(q̈_d + a0),    z(0) = −q̇(0)

(`initial_state_at`), and the discontinuous part, in acceleration units mapped
through the model so that ρ means the same on any arm, is

    u1 = −M̂(q) ρ sat(s / φ),    τ = u0 + u1

(componentwise; Utkin and Shi's unit vector s/‖s‖ is the vector form; φ = 0 is
sgn, φ > 0 a boundary layer). With an exact model ṡ = −ρ sat(s/φ) − M⁻¹F: for
ρ > |M⁻¹F|_∞ the state stays on s = 0 from t = 0 (within φ |M⁻¹F| / ρ with the
boundary layer), and the equivalent value of u1 cancels F, so the error obeys the
nominal ë + Kd ė + Kp e = 0 from the start. Sampled at period h, s stays O(h).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from smcarm.control import api


def ismc_step(cp, t, q, dq, ref, z, dz, u, w):
    n = q.shape[0]
    g = api.gains_at(cp)
    phi = cp[g + api.offset(PHI_AT, n)]
    kp, kd, rho = (g + api.offset(KP_AT, n), g + api.offset(KD_AT, n),
                   g + api.offset(RHO_AT, n))
    a = w[:n]
    for j in range(n):
        a0 = -cp[kp + j] * (q[j] - ref[j]) - cp[kd + j] * (dq[j] - ref[n + j])
        s = dq[j] + z[j]
        dz[j] = -(ref[2 * n + j] + a0)
        a[j] = ref[2 * n + j] + a0 - cp[rho + j] * api.sat(s, phi)
        u[2 * n + j] = s
        u[n + j] = 0.0              # no friction estimate
    api.inverse_dynamics(api.model_of(cp), q, dq, a, u[:n], w[n:])


@dataclass(frozen=True, kw_only=True)
class ISMC(api.Controller):
    """Nominal gains ``Kp``, ``Kd`` and switching gain ``rho`` per joint; boundary layer
    ``phi``. State: the integral z (n), z(0) = −q̇(0)."""

    name: ClassVar[str] = "ismc"
    label: ClassVar[str] = "ISMC"
    colour: ClassVar[str] = "C7"
    sliding: ClassVar[bool] = True
    # rho: twice the acceleration the unmodelled friction can give at 0.3 rad/s,
    # 2 |M^-1(q0)| (Fc + Fv 0.3) + 5 rad/s^2 (|.| entrywise; docs/guide/controllers.md)
    presets: ClassVar[dict] = {
        "physical": dict(Kp=100.0, Kd=20.0, rho=[8.0, 9.0], phi=0.01),
        "ur5": dict(Kp=100.0, Kd=20.0, rho=[19.0, 16.0, 32.0, 31.0, 14.0, 153.0], phi=0.01),
        "panda": dict(Kp=100.0, Kd=20.0, rho=[16.0, 9.0, 10.0, 15.0, 34.0, 41.0, 127.0], phi=0.01),
    }
    law: ClassVar = ismc_step

    Kp = api.gain(100.0, "1/s²", "stiffness of the nominal error dynamics ë + Kd ė + Kp e = 0",
                  check="positive")
    Kd = api.gain(20.0, "1/s", "damping of the nominal error dynamics (20: critically "
                  "damped at 10 rad/s)", check="positive")
    rho = api.gain(5.0, "rad/s²", "switching gain, above the acceleration M⁻¹F the model "
                   "lacks", check="nonnegative")
    phi = api.gain(0.01, "rad/s", "boundary layer of sat(s/φ); 0: sgn", check="nonnegative",
                   per_joint=False)

    states = (("z", 1),)

    def initial_state_at(self, n, q0, dq0):
        """z(0) = −σ0(x(0)) = −q̇(0): s(0) = 0 (Utkin & Shi 1996)."""
        return -np.asarray(dq0, dtype=float)


KP_AT, KD_AT, RHO_AT, PHI_AT = ISMC.offsets("Kp", "Kd", "rho", "phi")
