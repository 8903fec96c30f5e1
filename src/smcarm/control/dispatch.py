"""One compiled entry point for all controllers: dispatch on the controller code.

Each controller module keeps the kernel contract of `smcarm.control.base`
(``step(cp, t, q, dq, ref, z, dz, u, w)``); this module adds the torque limits.
Branching on an integer inside the compiled loop costs nothing measurable and keeps
one cacheable kernel for every controller (numba cannot cache closures). A code
that no branch knows returns False, and the simulator ends the run with an error
status instead of running another controller.
"""

from __future__ import annotations

import numpy as np

from smcarm._jit import kernel
from smcarm.control import afsmc, afstsmc, ctc, pid, smc, stsmc
from smcarm.control.base import LAW_AT, LIMITS_AT, PLUGIN_CODE, refresh_model
from smcarm.control.law import call_law


@kernel
def _clip(x, limit):
    if x > limit:
        return limit
    if x < -limit:
        return -limit
    return x


@kernel
def controller_step(code, cp, t, q, dq, ref, z, dz, u, w):
    """The applied (saturated) torque into u[0:n], F̂ into u[n:2n], s into u[2n:3n],
    and the controller-state derivative into dz. False for an unknown code."""
    refresh_model(cp, t)
    if code == smc.CODE:
        smc.step(cp, t, q, dq, ref, z, dz, u, w)
    elif code == stsmc.CODE:
        stsmc.step(cp, t, q, dq, ref, z, dz, u, w)
    elif code == afsmc.CODE:
        afsmc.step(cp, t, q, dq, ref, z, dz, u, w)
    elif code == afstsmc.CODE:
        afstsmc.step(cp, t, q, dq, ref, z, dz, u, w)
    elif code == pid.CODE:
        pid.step(cp, t, q, dq, ref, z, dz, u, w)
    elif code == ctc.CODE:
        ctc.step(cp, t, q, dq, ref, z, dz, u, w)
    elif code == PLUGIN_CODE:  # a law compiled outside the package (smcarm.control.law)
        call_law(np.int64(cp[LAW_AT]), cp, t, q, dq, ref, z, dz, u, w)
    else:
        return False
    lim = int(cp[LIMITS_AT])
    for j in range(q.shape[0]):
        u[j] = _clip(u[j], cp[lim + j])
    return True
