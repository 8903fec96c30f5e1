"""Adaptive fuzzy approximator of the joint friction (thesis 4.8–4.12, 4.32–4.33).

Per joint i, Gaussian sets on x = dq_i (NB NS ZO PS PB by default):

    mu_l(x) = exp(−((x − x̄_l) / sigma)²)
    xi_l(x) = mu_l / (Σ_k mu_k + epsilon)           normalised basis
    F̂_i     = θ_iᵀ xi(x)
    dθ_i/dt = −Γ_i⁻¹ s_i xi(x)                       adaptive law (4.32)

The text gives sigma = π/4 (5.2) and epsilon = 0; the appendix code uses sigma = π/24
and epsilon = 0.001. Both are named here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from smcarm import _checks as v
from smcarm._jit import kernel

#: Centres of NB NS ZO PS PB (thesis 5.2).
THESIS_CENTRES = (-math.pi / 6, -math.pi / 12, 0.0, math.pi / 12, math.pi / 6)
WIDTH_TEXT = math.pi / 4
WIDTH_CODE = math.pi / 24
UNDERFLOW = 746.0  # exp(-x) rounds to 0.0 for every x above this


@dataclass(frozen=True, kw_only=True)
class FuzzyBasis:
    """Gaussian membership functions and their normalisation."""

    centres: tuple[float, ...] = THESIS_CENTRES
    width: float = WIDTH_TEXT
    epsilon: float = 0.0

    def __post_init__(self):
        c = tuple(v.finite(f"centres[{i}]", x) for i, x in enumerate(self.centres))
        if not c:
            raise ValueError("centres must hold at least one number")
        object.__setattr__(self, "centres", c)
        object.__setattr__(self, "width", v.positive("width", self.width))
        object.__setattr__(self, "epsilon", v.nonnegative("epsilon", self.epsilon))

    @classmethod
    def text(cls) -> "FuzzyBasis":
        """sigma = π/4, epsilon = 0 (thesis 5.2)."""
        return cls(width=WIDTH_TEXT, epsilon=0.0)

    @classmethod
    def code(cls) -> "FuzzyBasis":
        """sigma = π/24, epsilon = 0.001 (appendix code)."""
        return cls(width=WIDTH_CODE, epsilon=0.001)

    @property
    def size(self) -> int:
        return len(self.centres)

    def memberships(self, x) -> np.ndarray:
        """mu_l(x) for each set; shape (len(x), size)."""
        x = np.atleast_1d(np.asarray(x, dtype=float))
        out = np.empty((x.size, self.size))
        centres = np.asarray(self.centres)
        for k, xk in enumerate(x):
            memberships(centres, 0, self.size, self.width, xk, out[k], 0)
        return out

    def basis(self, x) -> np.ndarray:
        """xi_l(x); shape (len(x), size)."""
        out = self.memberships(x)
        total = out.sum(axis=1, keepdims=True) + self.epsilon
        return out / np.where(total > 0.0, total, 1.0)


# Compiled kernels. Vectors travel as (array, offset) pairs, the simulator's convention
# (`smcarm.simulation.kernel`): centres inside the packed controller vector, weights
# inside the state.

@kernel
def membership(centre, width, x):
    y = (x - centre) / width
    y2 = y * y
    # exp(-y2) is exactly 0 for y2 > 745.2; libm takes a slow error path to say so
    return math.exp(-y2) if y2 < UNDERFLOW else 0.0


@kernel
def memberships(p, co, n, width, x, mu, mo):
    """Write mu_l(x) for the centres p[co:co+n] into mu[mo:mo+n]; return their sum."""
    total = 0.0
    for l in range(n):
        m = membership(p[co + l], width, x)
        mu[mo + l] = m
        total += m
    return total


@kernel
def estimate(p, co, n, width, epsilon, theta, to, x):
    """F̂ = θᵀ xi(x) for one joint: centres p[co:co+n], weights theta[to:to+n].

    Far outside the sets every mu_l underflows to 0; with epsilon = 0 the basis is
    then taken as 0 (no rule fires) rather than 0/0.
    """
    total = epsilon
    f = 0.0
    for l in range(n):
        mu = membership(p[co + l], width, x)
        total += mu
        f += theta[to + l] * mu
    return f / total if total > 0.0 else 0.0


@kernel
def adapt(p, co, n, width, epsilon, gamma, s, x, dtheta, do):
    """Write dθ/dt = −Γ⁻¹ s xi(x) for one joint into dtheta[do:do+n]."""
    total = epsilon + memberships(p, co, n, width, x, dtheta, do)
    gain = -s / (gamma * total) if total > 0.0 else 0.0
    for l in range(n):
        dtheta[do + l] *= gain


@kernel
def estimate_and_adapt(p, co, n, width, epsilon, gamma, s, x, theta, to, dtheta, do):
    """`estimate` and `adapt` at one input, each membership computed once."""
    total = epsilon + memberships(p, co, n, width, x, dtheta, do)
    if not total > 0.0:
        for l in range(n):
            dtheta[do + l] = 0.0
        return 0.0
    f = 0.0
    gain = -s / gamma
    for l in range(n):
        xi = dtheta[do + l] / total
        f += theta[to + l] * xi
        dtheta[do + l] = gain * xi
    return f


# -- the adaptive-fuzzy compensation as packed for the compiled controllers ----------------

#: Layout from offset F in ``cp``: nb, width, epsilon, theta0, gamma[n], centres[nb].
FUZZY_HEAD = 4


def pack_fuzzy(basis: FuzzyBasis, gamma, theta0) -> list[float]:
    return [basis.size, basis.width, basis.epsilon, theta0, *gamma, *basis.centres]


@kernel
def compensation(cp, off, theta, x, f):
    """F̂_j = θ_jᵀ xi(x_j) into f for every joint j; θ_j = theta[j nb:(j+1) nb]."""
    nb = int(cp[off])
    n = x.shape[0]
    width, eps, co = cp[off + 1], cp[off + 2], off + FUZZY_HEAD + n
    for j in range(n):
        f[j] = estimate(cp, co, nb, width, eps, theta, j * nb, x[j])


@kernel
def adaptation(cp, off, s, x, dtheta):
    """dθ_j/dt = −Γ_j⁻¹ s_j xi(x_j) into dtheta[j nb:(j+1) nb] for every joint j."""
    nb = int(cp[off])
    n = x.shape[0]
    width, eps, co = cp[off + 1], cp[off + 2], off + FUZZY_HEAD + n
    for j in range(n):
        adapt(cp, co, nb, width, eps, cp[off + FUZZY_HEAD + j], s[j], x[j], dtheta, j * nb)


@kernel
def compensate_and_adapt(cp, off, theta, x, s, dtheta, f):
    """`compensation` and `adaptation` together when both see the same inputs x:
    each membership is computed once."""
    nb = int(cp[off])
    n = x.shape[0]
    width, eps, co = cp[off + 1], cp[off + 2], off + FUZZY_HEAD + n
    for j in range(n):
        f[j] = estimate_and_adapt(cp, co, nb, width, eps, cp[off + FUZZY_HEAD + j], s[j], x[j],
                                  theta, j * nb, dtheta, j * nb)
