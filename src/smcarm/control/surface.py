"""Sliding surface, reference-error terms and switching functions (thesis 4.14–4.19).

Error convention: e = q − q_d (thesis 4.1 and the appendix code; 4.14 flips it).

    s = de + c e,    dq_r = dq_d − c e,    ddq_r = ddq_d − c de
"""

from __future__ import annotations

import math

from smcarm._jit import kernel
from smcarm.model.dynamics import coriolis_product, terms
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
def equivalent_control(cp, c1, c2, q1, q2, dq1, dq2, ref, quirk_c21):
    """M ddq_r + C dq_r + G from the controller's own arm model ``cp[0:8]`` (4.34).

    Returns ``(u1, u2, s1, s2)``. ``ref`` is (qd1, qd2, dqd1, dqd2, ddqd1, ddqd2).
    With ``quirk_c21`` the C21 entry is built from q1 instead of dq1 (SPEC §5, 3).
    """
    qd1, qd2, dqd1, dqd2, ddqd1, ddqd2 = ref
    e1, e2 = q1 - qd1, q2 - qd2
    de1, de2 = dq1 - dqd1, dq2 - dqd2
    dqr1, dqr2 = dqd1 - c1 * e1, dqd2 - c2 * e2
    ddqr1, ddqr2 = ddqd1 - c1 * de1, ddqd2 - c2 * de2
    m11, m12, m22, h, g1, g2 = terms(cp, q1, q2)  # the model arm sits at cp[0:8]
    k1, k2 = coriolis_product(h, dq1, dq2, dqr1, dqr2)
    if quirk_c21:  # the code builds C21 = h q1 instead of h dq1
        k2 = h * q1 * dqr1
    u1 = m11 * ddqr1 + m12 * ddqr2 + k1 + g1
    u2 = m12 * ddqr1 + m22 * ddqr2 + k2 + g2
    return u1, u2, surface(c1, e1, de1), surface(c2, e2, de2)
