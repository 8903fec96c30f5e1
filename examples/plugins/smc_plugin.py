"""The built-in sliding-mode controller, written as a plugin: only smcarm's public
controller interface (`smcarm.control.api`) is used.

    tau = M̂ ddq_r + Ĉ dq_r + Ĝ − K sat(s / phi),    s = de + c e

(thesis eq. 4.34; phi = 0 is sgn(s), phi > 0 the boundary layer). Its torques and
metrics equal the built-in ``smc``'s to the bit:

    smcarm compare examples/plugins/smc_plugin.toml --plugin examples/plugins/smc_plugin.py
"""

from dataclasses import dataclass
from typing import ClassVar

from smcarm.control import api


def smc_step(cp, t, q, dq, ref, z, dz, u, w):
    n = q.shape[0]
    g = api.gains_at(cp)            # the gains, in the order of _gains: c (n), K (n), phi
    tau, s = u[:n], u[2 * n:]
    api.equivalent_control(cp, g, q, dq, ref, tau, s, w)   # M ddq_r + C dq_r + G, and s
    phi = cp[g + 2 * n]
    for j in range(n):
        tau[j] = tau[j] - cp[g + n + j] * api.sat(s[j], phi)
        u[n + j] = 0.0              # no friction estimate


@dataclass(frozen=True, kw_only=True)
class SMCPlugin(api.Controller):
    """Surface slope ``c`` (1/s, > 0) and switching gain ``K`` (N·m, >= 0) per joint;
    boundary layer ``phi`` (>= 0; 0 = sgn)."""

    name: ClassVar[str] = "smc-plugin"
    label: ClassVar[str] = "SMC (plugin)"
    colour: ClassVar[str] = "C6"
    presets: ClassVar[dict] = {"table-5.4": dict(c=10.0, K=20.0)}
    law: ClassVar = smc_step

    c: float | tuple[float, ...] = api.per_joint_field(10.0)
    K: float | tuple[float, ...] = api.per_joint_field(20.0)
    phi: float = 0.0

    def __post_init__(self):
        super().__post_init__()
        object.__setattr__(self, "c", api.per_joint("c", self.c, api.positive))
        object.__setattr__(self, "K", api.per_joint("K", self.K, api.nonnegative))
        object.__setattr__(self, "phi", api.nonnegative("phi", self.phi))

    def _gains(self, n):
        return [*self._joint("c", n), *self._joint("K", n), self.phi]
