"""One compiled entry point for all controllers: dispatch on the controller code.

A controller's state is x[xo:xo+nc] and its derivative goes to dx[do:do+nc]: arrays
with offsets, the simulator's convention (the state and the RK stages each live in
one array).

Branching on an integer inside the compiled loop costs nothing measurable and keeps
one cacheable kernel for every controller (numba cannot cache closures).
"""

from __future__ import annotations

from smcarm._jit import kernel
from smcarm.control import afsmc, afstsmc, ctc, pid, smc, stsmc
from smcarm.control.base import TAU_MAX


@kernel
def _clip(x, limit):
    if x > limit:
        return limit
    if x < -limit:
        return -limit
    return x


@kernel
def _saturate(r, cp):
    """A controller's (tau1, tau2, F̂1, F̂2, s1, s2) with the torque limits applied."""
    return (_clip(r[0], cp[TAU_MAX]), _clip(r[1], cp[TAU_MAX + 1]), r[2], r[3], r[4], r[5])


@kernel
def controller_output(code, cp, t, q1, q2, dq1, dq2, ref, x, xo):
    """(tau1, tau2, F̂1, F̂2, s1, s2): the applied (saturated) torque and diagnostics."""
    if code == smc.CODE:
        r = smc.output(cp, t, q1, q2, dq1, dq2, ref, x, xo)
    elif code == stsmc.CODE:
        r = stsmc.output(cp, t, q1, q2, dq1, dq2, ref, x, xo)
    elif code == afsmc.CODE:
        r = afsmc.output(cp, t, q1, q2, dq1, dq2, ref, x, xo)
    elif code == afstsmc.CODE:
        r = afstsmc.output(cp, t, q1, q2, dq1, dq2, ref, x, xo)
    elif code == pid.CODE:
        r = pid.output(cp, t, q1, q2, dq1, dq2, ref, x, xo)
    else:
        r = ctc.output(cp, t, q1, q2, dq1, dq2, ref, x, xo)
    return _saturate(r, cp)


@kernel
def controller_derivative(code, cp, t, q1, q2, dq1, dq2, ref, x, xo, dx, do):
    """Write the derivative of the controller state x[xo:xo+nc] into dx[do:do+nc]."""
    if code == stsmc.CODE:
        stsmc.derivative(cp, t, q1, q2, dq1, dq2, ref, x, xo, dx, do)
    elif code == afsmc.CODE:
        afsmc.derivative(cp, t, q1, q2, dq1, dq2, ref, x, xo, dx, do)
    elif code == afstsmc.CODE:
        afstsmc.derivative(cp, t, q1, q2, dq1, dq2, ref, x, xo, dx, do)
    elif code == pid.CODE:
        pid.derivative(cp, t, q1, q2, dq1, dq2, ref, x, xo, dx, do)


@kernel
def controller_step(code, cp, t, q1, q2, dq1, dq2, ref, x, xo, dx, do):
    """`controller_output` and `controller_derivative` at one point, sharing work."""
    if code == afsmc.CODE:
        r = afsmc.output_and_derivative(cp, t, q1, q2, dq1, dq2, ref, x, xo, dx, do)
        return _saturate(r, cp)
    if code == afstsmc.CODE:
        r = afstsmc.output_and_derivative(cp, t, q1, q2, dq1, dq2, ref, x, xo, dx, do)
        return _saturate(r, cp)
    controller_derivative(code, cp, t, q1, q2, dq1, dq2, ref, x, xo, dx, do)
    return controller_output(code, cp, t, q1, q2, dq1, dq2, ref, x, xo)
