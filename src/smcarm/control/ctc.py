"""Computed-torque baseline: tau = M(q) (ddq_d − Kd de − Kp e) + C(q, dq) dq + G(q).

On an exact model the error obeys de² + Kd de + Kp e = 0 per joint; the controller's
own arm model sets how far from that a mismatched plant ends up.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from smcarm._jit import kernel
from smcarm.control.base import Controller, gains_at, model_of
from smcarm.control.gains import gain, offset
from smcarm.model import arm_dynamics

CODE = 5


@dataclass(frozen=True, kw_only=True)
class CTC(Controller):
    """Per-joint ``Kp`` and ``Kd``; the defaults give a critically damped error with
    natural frequency 10 rad/s. No state."""

    name: ClassVar[str] = "ctc"
    label: ClassVar[str] = "CTC"
    colour: ClassVar[str] = "C5"
    code: ClassVar[int] = CODE
    presets: ClassVar[dict] = {"critical-10": dict(Kp=100.0, Kd=20.0)}

    Kp = gain(100.0, "1/s²", "stiffness of the error dynamics ë + Kd ė + Kp e = 0",
              check="positive")
    Kd = gain(20.0, "1/s", "damping of the error dynamics", check="nonnegative")


KP_AT, KD_AT = CTC.offsets("Kp", "Kd")


@kernel
def step(cp, t, q, dq, ref, z, dz, u, w):
    n = q.shape[0]
    g = gains_at(cp)
    a = w[:n]
    for j in range(n):
        a[j] = (ref[2 * n + j] - cp[g + offset(KD_AT, n) + j] * (dq[j] - ref[n + j])
                - cp[g + offset(KP_AT, n) + j] * (q[j] - ref[j]))
        u[n + j] = 0.0
        u[2 * n + j] = 0.0
    arm_dynamics.inverse_dynamics(model_of(cp), q, dq, a, u[:n], w[n:])
