"""PD/PID baseline: tau = −Kp e − Kd de − Ki ∫e dt (+ G(q) from the controller's model).

State: the error integral ∫e (2). With ``Ki = 0`` this is PD; gravity compensation
makes PD globally stable for a set point on an exact model (Takegaki–Arimoto).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from smcarm import _validate as v
from smcarm._jit import kernel
from smcarm.control.base import HEADER, Controller
from smcarm.model.dynamics import gravity_vector

CODE = 4


@dataclass(frozen=True, kw_only=True)
class PID(Controller):
    """Per-joint gains ``Kp`` (N·m/rad), ``Kd`` (N·m·s/rad), ``Ki`` (N·m/(rad·s)), all
    >= 0, and ``gravity_compensation`` (add G(q) of the controller's model)."""

    name: ClassVar[str] = "pid"
    code: ClassVar[int] = CODE
    presets: ClassVar[dict] = {
        "pd-gravity": dict(Kp=(900.0, 500.0), Kd=(120.0, 70.0), Ki=(0.0, 0.0), gravity_compensation=True),
        "pid": dict(Kp=(900.0, 500.0), Kd=(120.0, 70.0), Ki=(400.0, 200.0), gravity_compensation=False),
    }

    Kp: tuple[float, float] = (900.0, 500.0)
    Kd: tuple[float, float] = (120.0, 70.0)
    Ki: tuple[float, float] = (0.0, 0.0)
    gravity_compensation: bool = True

    def __post_init__(self):
        super().__post_init__()
        for name in ("Kp", "Kd", "Ki"):
            object.__setattr__(self, name, v.pair(name, getattr(self, name), v.nonnegative))
        if not isinstance(self.gravity_compensation, bool):
            raise ValueError(f"gravity_compensation must be true or false, got {self.gravity_compensation!r}")

    @property
    def state_size(self):
        return 2

    def state_labels(self):
        return ["int_e1", "int_e2"]

    def _gains(self):
        return [*self.Kp, *self.Kd, *self.Ki, float(self.gravity_compensation)]


@kernel
def output(cp, t, q1, q2, dq1, dq2, ref, x, xo):
    g = HEADER
    e1, e2 = q1 - ref[0], q2 - ref[1]
    de1, de2 = dq1 - ref[2], dq2 - ref[3]
    tau1 = -cp[g] * e1 - cp[g + 2] * de1 - cp[g + 4] * x[xo]
    tau2 = -cp[g + 1] * e2 - cp[g + 3] * de2 - cp[g + 5] * x[xo + 1]
    if cp[g + 6] != 0.0:
        g1, g2 = gravity_vector(cp, q1, q2)
        tau1 += g1
        tau2 += g2
    return tau1, tau2, 0.0, 0.0, 0.0, 0.0


@kernel
def derivative(cp, t, q1, q2, dq1, dq2, ref, x, xo, dx, do):
    dx[do] = q1 - ref[0]
    dx[do + 1] = q2 - ref[1]
