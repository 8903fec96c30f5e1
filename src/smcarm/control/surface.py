"""Sliding surface, reference-error terms and switching functions (thesis 4.14–4.19).

Error convention: e = q − q_d (thesis 4.1 and the appendix code; 4.14 flips it).

    s = de + c e,    dq_r = dq_d − c e,    ddq_r = ddq_d − c de

per joint, and the equivalent control M(q) ddq_r + C(q, dq) dq_r + G(q) from the
controller's own arm model (`smcarm.model.arm_dynamics.slotine_li`).
"""

from __future__ import annotations

import math

from smcarm._jit import kernel
from smcarm.control.base import model_of
from smcarm.model import arm_dynamics
from smcarm.model.friction import sgn  # one sgn for plant and control


@kernel
def sat(x, phi):
    """Boundary-layer saturation sat(x/phi); phi = 0 gives sgn(x)."""
    if phi <= 0.0:
        return sgn(x)
    y = x / phi
    if y > 1.0:
        return 1.0
    if y < -1.0:
        return -1.0
    return y


@kernel
def sqrt_sgn(x):
    """|x|^½ sgn(x), the super-twisting term."""
    return math.sqrt(abs(x)) * sgn(x)


@kernel
def surface(c, e, de):
    """s = de + c e for one joint."""
    return de + c * e


@kernel
def sliding_variable(cp, c_at, q, dq, ref, s):
    """s_j = de_j + c_j e_j into s, with the slopes c at cp[c_at:c_at+n]."""
    n = q.shape[0]
    for j in range(n):
        s[j] = surface(cp[c_at + j], q[j] - ref[j], dq[j] - ref[n + j])


@kernel(inline="always")
def reference_terms(cp, c_at, q, dq, ref, dqr, ddqr, s):
    """dq_r, ddq_r and the sliding variable s of every joint into dqr, ddqr, s; slopes
    c at cp[c_at:c_at+n]."""
    n = q.shape[0]
    for j in range(n):
        c = cp[c_at + j]
        e = q[j] - ref[j]
        de = dq[j] - ref[n + j]
        dqr[j] = ref[n + j] - c * e
        ddqr[j] = ref[2 * n + j] - c * de
        s[j] = surface(c, e, de)


@kernel
def equivalent_control(cp, c_at, q, dq, ref, u, s, w):
    """u = M ddq_r + C(q, dq) dq_r + G from the controller's own arm model (4.34), and
    the sliding variable s; slopes c at cp[c_at:c_at+n], scratch ``w`` (dq_r, ddq_r in
    its first 2n entries)."""
    n = q.shape[0]
    dqr = w[:n]
    ddqr = w[n:2 * n]
    reference_terms(cp, c_at, q, dq, ref, dqr, ddqr, s)
    arm_dynamics.slotine_li(model_of(cp), q, dq, dqr, ddqr, u, w[2 * n:])
