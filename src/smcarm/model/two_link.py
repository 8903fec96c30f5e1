"""Rigid-body dynamics of the two-link planar arm: the one place for each equation.

Every function here is numba-compiled and works on scalars, so the closed-loop
right-hand side calls it directly; `smcarm.Arm` wraps the same functions for the
public API and the tests.

The arm's parameters travel as a packed float vector ``p`` (see `ARM_FIELDS`),
made by `smcarm.Arm.pack`. The equation of motion is (thesis 3.63)

    M(q) ddq + C(q, dq) dq + G(q) = tau_net,     tau_net = tau + tau_d - F(dq)

with three selectable models (docs/thesis.md#plant-models):

``physical`` (code 0)
    point masses m_i at the link tips, rotational inertia I_i of link i about its
    mass point; link 2's inertia sees the *absolute* rate dq1 + dq2. Each joint's
    rotor inertia behind its gear, the armature a_i (N^2 J_rotor), adds to M's
    diagonal: M + diag(a1, a2), as MuJoCo's joint ``armature``.
``thesis-printed`` (code 1)
    eq. 3.60: M11 and M12 without the inertias, M22 = m2 l2^2 + I2.
``thesis-code`` (code 2)
    the appendix S-function: no inertias, gravity without g and with cos q2 in G1,
    and the Coriolis coefficient m2 r1 sin q2 (r2 missing).
"""

from __future__ import annotations

import math

from smcarm._jit import kernel


#: Layout of the packed parameter vector ``p``; the armatures a1, a2 come after
#: "model" (read by the physical model only), so the older offsets stay.
ARM_FIELDS = ("m1", "m2", "l1", "l2", "I1", "I2", "g", "model", "a1", "a2")
M1, M2, L1, L2, I1, I2, G, MODEL, A1, A2 = range(len(ARM_FIELDS))

#: Model names and their codes in ``p[MODEL]``.
MODELS = {"physical": 0, "thesis-printed": 1, "thesis-code": 2}
PHYSICAL, THESIS_PRINTED, THESIS_CODE = 0, 1, 2


@kernel
def terms(p, q1, q2):
    """Every configuration-dependent term in one pass: the one place of the equations.

    Returns ``(M11, M12, M22, h, G1, G2)`` with M21 = M12 and
    C(q, dq) = [[-h dq2, -h (dq1 + dq2)], [h dq1, 0]] (so dM/dt − 2C is skew).
    One flat body keeps the hot path to a single call; sin q2 is used before the
    branch so that the compiler keeps it beside cos q2 and makes one sincos call.
    """
    m1, m2, l1, l2 = p[M1], p[M2], p[L1], p[L2]
    model = int(p[MODEL])
    c2 = math.cos(q2)
    s2 = math.sin(q2)
    m11 = m1 * l1 * l1 + m2 * (l1 * l1 + l2 * l2 + 2.0 * l1 * l2 * c2)
    m12 = m2 * (l2 * l2 + l1 * l2 * c2)
    m22 = m2 * l2 * l2
    h = m2 * l1 * s2  # the appendix code's m2 r1 sin q2; physically times l2
    c12 = math.cos(q1 + q2)
    if model == THESIS_CODE:
        # the appendix S-function: no inertias, m2 r1 sin q2, gravity without g and
        # with cos q2 where cos q1 belongs
        g2 = m2 * l2 * c12
        return m11, m12, m22, h, (m1 + m2) * l1 * c2 + g2, g2
    if model == PHYSICAL:
        m11 += p[I1] + p[I2] + p[A1]
        m12 += p[I2]
        m22 += p[I2] + p[A2]
    else:  # thesis-printed, eq. 3.60
        m22 += p[I2]
    g = p[G]
    g2 = m2 * g * l2 * c12
    return m11, m12, m22, h * l2, (m1 + m2) * g * l1 * math.cos(q1) + g2, g2


@kernel
def coriolis_product(h, dq1, dq2, v1, v2):
    """C(q, dq) v with C = [[-h dq2, -h (dq1 + dq2)], [h dq1, 0]]."""
    return -h * (dq2 * v1 + (dq1 + dq2) * v2), h * dq1 * v1


@kernel
def mass_matrix(p, q2):
    """Inertia matrix entries ``(M11, M12, M22)`` of M(q); M21 = M12."""
    t = terms(p, 0.0, q2)
    return t[0], t[1], t[2]


@kernel
def coriolis_coefficient(p, q2):
    """h(q2) such that C = [[-h dq2, -h (dq1 + dq2)], [h dq1, 0]].

    Physically h = m2 l1 l2 sin q2; the appendix code writes m2 r1 sin q2.
    """
    return terms(p, 0.0, q2)[3]


@kernel
def coriolis_matrix(p, q2, dq1, dq2):
    """Entries ``(C11, C12, C21, C22)`` of C(q, dq), chosen so dM/dt - 2C is skew."""
    h = coriolis_coefficient(p, q2)
    return -h * dq2, -h * (dq1 + dq2), h * dq1, 0.0  # the matrix behind coriolis_product


@kernel
def gravity_vector(p, q1, q2):
    """Gravity torques ``(G1, G2)``; the appendix code's version for thesis-code."""
    t = terms(p, q1, q2)
    return t[4], t[5]


@kernel
def bias_forces(p, q1, q2, dq1, dq2):
    """``C(q, dq) dq + G(q)``, the torque needed to hold ddq = 0."""
    m11, m12, m22, h, g1, g2 = terms(p, q1, q2)
    k1, k2 = coriolis_product(h, dq1, dq2, dq1, dq2)
    return k1 + g1, k2 + g2


@kernel(inline="always")
def forward_dynamics(p, q1, q2, dq1, dq2, tau1, tau2):
    """Joint accelerations ``(ddq1, ddq2)`` for the net joint torque ``tau``."""
    m11, m12, m22, h, g1, g2 = terms(p, q1, q2)
    k1, k2 = coriolis_product(h, dq1, dq2, dq1, dq2)
    r1 = tau1 - k1 - g1
    r2 = tau2 - k2 - g2
    det = m11 * m22 - m12 * m12
    return (m22 * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det


@kernel
def inverse_dynamics(p, q1, q2, dq1, dq2, ddq1, ddq2):
    """Joint torques ``M ddq + C dq + G`` that produce ``ddq``."""
    m11, m12, m22, h, g1, g2 = terms(p, q1, q2)
    k1, k2 = coriolis_product(h, dq1, dq2, dq1, dq2)
    return m11 * ddq1 + m12 * ddq2 + k1 + g1, m12 * ddq1 + m22 * ddq2 + k2 + g2


@kernel
def kinetic_energy(p, q2, dq1, dq2):
    """½ dqᵀ M(q) dq."""
    m11, m12, m22 = mass_matrix(p, q2)
    return 0.5 * (m11 * dq1 * dq1 + 2.0 * m12 * dq1 * dq2 + m22 * dq2 * dq2)


@kernel
def potential_energy(p, q1, q2):
    """Gravitational potential with P = 0 at the shoulder height (G = ∂P/∂q)."""
    m1, m2, l1, l2, g = p[M1], p[M2], p[L1], p[L2], p[G]
    y1 = l1 * math.sin(q1)
    return m1 * g * y1 + m2 * g * (y1 + l2 * math.sin(q1 + q2))
