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
    g = api.gains_at(cp)            # where the gains start; each at api.offset(..._AT, n)
    tau, s = u[:n], u[2 * n:]
    api.equivalent_control(cp, g + api.offset(C_AT, n), q, dq, ref, tau, s, w)  # and s
    phi = cp[g + api.offset(PHI_AT, n)]
    k = g + api.offset(K_AT, n)
    for j in range(n):
        tau[j] = tau[j] - cp[k + j] * api.sat(s[j], phi)
        u[n + j] = 0.0              # no friction estimate


@dataclass(frozen=True, kw_only=True)
class SMCPlugin(api.Controller):
    """tau = M ddq_r + C dq_r + G - K sat(s / phi), s = de + c e."""

    name: ClassVar[str] = "smc-plugin"
    label: ClassVar[str] = "SMC (plugin)"
    colour: ClassVar[str] = "C6"
    presets: ClassVar[dict] = {"table-5.4": dict(c=10.0, K=20.0)}
    law: ClassVar = smc_step

    c = api.gain(10.0, "1/s", "slope of the sliding surface", check="positive")
    K = api.gain(20.0, "N·m", "switching gain", check="nonnegative", inertia=1,
                 acceleration_unit="rad/s²")
    phi = api.gain(0.0, "rad/s", "boundary layer; 0: sgn(s)", check="nonnegative",
                   per_joint=False)


C_AT, K_AT, PHI_AT = SMCPlugin.offsets("c", "K", "phi")
