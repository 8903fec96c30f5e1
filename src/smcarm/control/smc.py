"""Sliding-mode control (thesis 4.34): tau = M ddq_r + C dq_r + G − K sat(s / phi).

phi = 0 (the default) is the thesis's discontinuous sgn(s); phi > 0 gives the
boundary-layer SMC, continuous and chattering-free at the cost of an O(phi) error.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from smcarm._jit import kernel
from smcarm.control.base import Controller, gains_at
from smcarm.control.gains import gain, offset
from smcarm.control.surface import equivalent_control, sat

CODE = 0

#: The sliding surface's slope, shared by every law on s = de + c e.
SLOPE = gain(10.0, "1/s", "slope of the sliding surface s = de + c e", check="positive")
#: The switching gain and boundary layer of SMC and AF-SMC.
SWITCHING = gain(20.0, "N·m", "switching gain: the torque −K sat(s/φ)", check="nonnegative",
                 inertia=1, acceleration_unit="rad/s²")
LAYER = gain(0.0, "rad/s", "boundary layer φ of sat(s/φ); 0: sgn(s), the thesis's law",
             check="nonnegative", per_joint=False)


@dataclass(frozen=True, kw_only=True)
class SMC(Controller):
    """Surface slope ``c`` and switching gain ``K`` per joint; boundary layer ``phi``
    (0 = sgn). No state."""

    name: ClassVar[str] = "smc"
    label: ClassVar[str] = "SMC"
    colour: ClassVar[str] = "C0"
    sliding: ClassVar[bool] = True
    code: ClassVar[int] = CODE
    presets: ClassVar[dict] = {"table-5.4": dict(c=10.0, K=20.0)}

    c = SLOPE
    K = SWITCHING
    phi = LAYER

    @classmethod
    def suggested_gains(cls, *, bandwidth=10.0, disturbance=None):
        """c = ω; K = 2 L (rad/s²), twice the disturbance bound; a boundary layer
        φ = 0.05 L/ω (rad/s) against chattering (the error it leaves is below φ/c)."""
        omega, bound = cls._rule_inputs(bandwidth, disturbance)
        return dict(c=omega, K=2.0 * bound, phi=0.05 * bound / omega)



C_AT, K_AT, PHI_AT = SMC.offsets("c", "K", "phi")


@kernel
def step(cp, t, q, dq, ref, z, dz, u, w):
    n = q.shape[0]
    g = gains_at(cp)
    tau, s = u[:n], u[2 * n:]
    equivalent_control(cp, g + offset(C_AT, n), q, dq, ref, tau, s, w)
    phi = cp[g + offset(PHI_AT, n)]
    k = g + offset(K_AT, n)
    for j in range(n):
        tau[j] = tau[j] - cp[k + j] * sat(s[j], phi)
        u[n + j] = 0.0
