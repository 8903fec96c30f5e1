"""Computed-torque baseline: tau = M(q) (ddq_d − Kd de − Kp e) + C(q, dq) dq + G(q).

On an exact model the error obeys de² + Kd de + Kp e = 0 per joint; the controller's
own arm model sets how far from that a mismatched plant ends up.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from smcarm import _validate as v
from smcarm._jit import kernel
from smcarm.control.base import HEADER, Controller
from smcarm.model.dynamics import inverse_dynamics

CODE = 5


@dataclass(frozen=True, kw_only=True)
class CTC(Controller):
    """Per-joint ``Kp`` (1/s², > 0) and ``Kd`` (1/s, >= 0); defaults give a critically
    damped error with natural frequency 10 rad/s."""

    name: ClassVar[str] = "ctc"
    code: ClassVar[int] = CODE
    presets: ClassVar[dict] = {"critical-10": dict(Kp=(100.0, 100.0), Kd=(20.0, 20.0))}

    Kp: tuple[float, float] = (100.0, 100.0)
    Kd: tuple[float, float] = (20.0, 20.0)

    def __post_init__(self):
        super().__post_init__()
        object.__setattr__(self, "Kp", v.pair("Kp", self.Kp, v.positive))
        object.__setattr__(self, "Kd", v.pair("Kd", self.Kd, v.nonnegative))

    def _gains(self):
        return [*self.Kp, *self.Kd]


@kernel
def output(cp, t, q1, q2, dq1, dq2, ref, x, xo):
    g = HEADER
    a1 = ref[4] - cp[g + 2] * (dq1 - ref[2]) - cp[g] * (q1 - ref[0])
    a2 = ref[5] - cp[g + 3] * (dq2 - ref[3]) - cp[g + 1] * (q2 - ref[1])
    tau1, tau2 = inverse_dynamics(cp, q1, q2, dq1, dq2, a1, a2)
    return tau1, tau2, 0.0, 0.0, 0.0, 0.0


@kernel
def derivative(cp, t, q1, q2, dq1, dq2, ref, x, xo, dx, do):
    pass
