"""PD/PID baseline: tau = −Kp e − Kd de − Ki ∫e dt (+ G(q) from the controller's model).

State: the error integral ∫e (n). With ``Ki = 0`` this is PD; gravity compensation
makes PD globally stable for a set point on an exact model (Takegaki–Arimoto).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from smcarm import _validate as v
from smcarm._jit import kernel
from smcarm.control.base import Controller, gains_at, model_of
from smcarm.model import arm_dynamics

CODE = 4


@dataclass(frozen=True, kw_only=True)
class PID(Controller):
    """Per-joint gains ``Kp`` (N·m/rad), ``Kd`` (N·m·s/rad), ``Ki`` (N·m/(rad·s)), all
    >= 0, and ``gravity_compensation`` (add G(q) of the controller's model)."""

    name: ClassVar[str] = "pid"
    label: ClassVar[str] = "PID"
    colour: ClassVar[str] = "C4"
    code: ClassVar[int] = CODE
    presets: ClassVar[dict] = {
        "pd-gravity": dict(Kp=(900.0, 500.0), Kd=(120.0, 70.0), Ki=0.0, gravity_compensation=True),
        "pid": dict(Kp=(900.0, 500.0), Kd=(120.0, 70.0), Ki=(400.0, 200.0), gravity_compensation=False),
    }

    Kp: float | tuple[float, ...] = v.per_joint_field((900.0, 500.0))
    Kd: float | tuple[float, ...] = v.per_joint_field((120.0, 70.0))
    Ki: float | tuple[float, ...] = v.per_joint_field(0.0)
    gravity_compensation: bool = True

    def __post_init__(self):
        super().__post_init__()
        for name in ("Kp", "Kd", "Ki"):
            object.__setattr__(self, name, v.per_joint(name, getattr(self, name), v.nonnegative))
        if not isinstance(self.gravity_compensation, bool):
            raise ValueError(f"gravity_compensation must be true or false, got {self.gravity_compensation!r}")

    def state_size(self, n):
        return n

    def state_labels(self, n):
        return [f"int_e{j + 1}" for j in range(n)]

    def _gains(self, n):
        return [*self._joint("Kp", n), *self._joint("Kd", n), *self._joint("Ki", n),
                float(self.gravity_compensation)]


@kernel
def step(cp, t, q, dq, ref, z, dz, u, w):
    n = q.shape[0]
    g = gains_at(cp)
    for j in range(n):
        e = q[j] - ref[j]
        u[j] = -cp[g + j] * e - cp[g + n + j] * (dq[j] - ref[n + j]) - cp[g + 2 * n + j] * z[j]
        u[n + j] = 0.0
        u[2 * n + j] = 0.0
        dz[j] = e
    if cp[g + 3 * n] != 0.0:
        grav = w[:n]
        arm_dynamics.gravity(model_of(cp), q, grav, w[n:])
        for j in range(n):
            u[j] += grav[j]
