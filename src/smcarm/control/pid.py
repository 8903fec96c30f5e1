"""PD/PID baseline: tau = −Kp e − Kd de − Ki ∫e dt (+ G(q) from the controller's model).

State: the error integral ∫e (n). With ``Ki = 0`` this is PD; gravity compensation
makes PD globally stable for a set point on an exact model (Takegaki–Arimoto).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from smcarm._jit import kernel
from smcarm.control.base import Controller, gains_at, model_of
from smcarm.control.gains import gain, offset
from smcarm.model import arm_dynamics

CODE = 4


@dataclass(frozen=True, kw_only=True)
class PID(Controller):
    """Per-joint gains ``Kp``, ``Kd``, ``Ki`` and the switch ``gravity_compensation``
    (add G(q) of the controller's model). State: ∫e (n)."""

    name: ClassVar[str] = "pid"
    label: ClassVar[str] = "PID"
    colour: ClassVar[str] = "C4"
    code: ClassVar[int] = CODE
    presets: ClassVar[dict] = {
        "pd-gravity": dict(Kp=(900.0, 500.0), Kd=(120.0, 70.0), Ki=0.0, gravity_compensation=True),
        "pid": dict(Kp=(900.0, 500.0), Kd=(120.0, 70.0), Ki=(400.0, 200.0), gravity_compensation=False),
    }

    # two-link numbers: on another arm give one per joint (or one number)
    Kp = gain((900.0, 500.0), "N·m/rad", "proportional gain", check="nonnegative")
    Kd = gain((120.0, 70.0), "N·m·s/rad", "derivative gain", check="nonnegative")
    Ki = gain(0.0, "N·m/(rad·s)", "integral gain (0: PD)", check="nonnegative")
    gravity_compensation = gain(True, "", "add G(q) of the controller's model",
                                check="boolean", per_joint=False)

    states = (("int_e", 1),)



KP_AT, KD_AT, KI_AT, GRAVITY_AT = PID.offsets("Kp", "Kd", "Ki", "gravity_compensation")


@kernel
def step(cp, t, q, dq, ref, z, dz, u, w):
    n = q.shape[0]
    g = gains_at(cp)
    for j in range(n):
        e = q[j] - ref[j]
        u[j] = (-cp[g + offset(KP_AT, n) + j] * e
                - cp[g + offset(KD_AT, n) + j] * (dq[j] - ref[n + j])
                - cp[g + offset(KI_AT, n) + j] * z[j])
        u[n + j] = 0.0
        u[2 * n + j] = 0.0
        dz[j] = e
    if cp[g + offset(GRAVITY_AT, n)] != 0.0:
        grav = w[:n]
        arm_dynamics.gravity(model_of(cp), q, grav, w[n:])
        for j in range(n):
            u[j] += grav[j]
