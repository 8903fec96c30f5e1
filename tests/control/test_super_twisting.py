"""Super-twisting reaches s = 0 in finite time, inside a Lyapunov bound.

Scalar system (the package's `sqrt_sgn` and `sgn`, integrated here by explicit Euler):

    ds/dt = −k1 |s|^½ sgn(s) + z,      dz/dt = −k2 sgn(s) + rho(t),   |rho| <= delta

Moreno & Osorio (2012, IEEE TAC 57(4), "Strict Lyapunov functions for the
super-twisting algorithm"): with zeta = (|s|^½ sgn s, z), d zeta/dt = A(r) zeta / |zeta1|,
A(r) = [[−k1/2, 1/2], [−(k2 − r), 0]], r = rho sgn(s) in [−delta, delta]. If P > 0 and
−(A(r)ᵀP + P A(r)) >= q I at both vertices r = ±delta, V = zetaᵀ P zeta obeys
dV/dt <= −gamma V^½ with gamma = q λmin(P)^½ / λmax(P), so V^½ falls at least like
V(0)^½ − gamma t / 2 and (s, z) = 0 is reached before T = 2 V(0)^½ / gamma.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numba import njit
from scipy.linalg import solve_continuous_lyapunov

import smcarm
from smcarm import metrics as mx
from smcarm.control.surface import sat, sqrt_sgn, surface
from smcarm.model.friction import sgn


def test_building_blocks():
    for x in (-4.0, -0.25, 1e-12, 9.0):
        assert sqrt_sgn(x) == math.copysign(math.sqrt(abs(x)), x)
        assert sgn(x) == math.copysign(1.0, x)
    assert sqrt_sgn(0.0) == 0.0 and sgn(0.0) == 0.0  # MATLAB's sign(0) = 0
    assert sat(0.3, 0.5) == pytest.approx(0.6) and sat(-2.0, 0.5) == -1.0 and sat(0.2, 0.0) == 1.0
    assert surface(10.0, 0.01, -0.3) == pytest.approx(-0.2)


def lyapunov_bound(k1, k2, delta, s0, z0):
    """(T, P, gamma): the Moreno–Osorio reaching-time bound, best over a family of Q."""
    def A(r):
        return np.array([[-k1 / 2, 0.5], [-(k2 - r), 0.0]])

    zeta0 = np.array([math.copysign(math.sqrt(abs(s0)), s0), z0])
    best = (math.inf, None, None)
    for ratio in np.geomspace(1e-3, 1e3, 61):
        for off in (-0.5, 0.0, 0.5):
            Q = np.array([[ratio, off * math.sqrt(ratio)], [off * math.sqrt(ratio), 1.0]])
            P = solve_continuous_lyapunov(A(0.0).T, -Q)
            ev = np.linalg.eigvalsh(P)
            if ev[0] <= 0:
                continue
            q = min(np.linalg.eigvalsh(-(A(r).T @ P + P @ A(r)))[0] for r in (-delta, delta))
            if q <= 0:
                continue
            gamma = q * math.sqrt(ev[0]) / ev[-1]
            T = 2 * math.sqrt(zeta0 @ P @ zeta0) / gamma
            if T < best[0]:
                best = (T, P, gamma)
    assert best[1] is not None, "no valid Lyapunov function in the family"
    return best


@njit(cache=False)
def _euler(k1, k2, s0, z0, h, n, amp, w):
    out = np.empty((n + 1, 2))
    s, z = s0, z0
    out[0, 0], out[0, 1] = s, z
    for i in range(n):
        t = i * h
        ds = -k1 * sqrt_sgn(s) + z
        dz = -k2 * sgn(s) + amp * math.cos(w * t)
        s += h * ds
        z += h * dz
        out[i + 1, 0], out[i + 1, 1] = s, z
    return out


@pytest.mark.parametrize("k1, k2, delta, w", [(1.5, 1.1, 0.0, 0.0), (3.0, 4.0, 0.5, 1.0)],
                         ids=["unperturbed", "perturbed"])
def test_scalar_super_twisting_reaches_zero_within_the_lyapunov_bound(k1, k2, delta, w):
    s0, z0 = 1.0, 0.5
    T, P, gamma = lyapunov_bound(k1, k2, delta, s0, z0)
    h = 1e-5
    out = _euler(k1, k2, s0, z0, h, int(math.ceil(1.2 * T / h)), delta, w)
    t = np.arange(out.shape[0]) * h
    s, z = out[:, 0], out[:, 1]
    # Euler on this Filippov system settles in a band |s| = O(h²), |z| = O(k2 h)
    floor = 10 * (k2 + delta) * h
    reach = {thr: mx.reaching_time(t, s, thr) for thr in (1e-2, 1e-4, 1e-6)}
    assert all(r <= T for r in reach.values()), (reach, T)
    # V^½ falls at least linearly at rate gamma / 2 (up to the discretisation floor)
    zeta = np.c_[np.sqrt(np.abs(s)) * np.sign(s), z]
    root = np.sqrt(np.einsum("ni,ij,nj->n", zeta, P, zeta))
    bound = np.maximum(root[0] - gamma * t / 2, 0.0)
    assert np.all(root <= bound + floor * math.sqrt(np.linalg.eigvalsh(P)[-1]))
    # finite time, not exponential: from the moment |s| <= 1e-2 the remaining time to
    # |s| <= 1e-6 is bounded by the same Lyapunov estimate started there
    i1 = int(round(reach[1e-2] / h))
    assert reach[1e-6] - reach[1e-2] <= 2 * root[i1] / gamma
    # the end state is the origin up to the floor
    assert np.max(np.abs(s[t > T])) < 1e-6 and np.max(np.abs(z[t > T])) < floor * 10


def test_without_the_square_root_term_there_is_no_convergence():
    """k1 = 0 leaves ds/dt = z, dz/dt = −k2 sgn s: closed orbits (the twisting is
    undamped). A check that the convergence above is due to the √ term."""
    out = _euler(0.0, 1.1, 1.0, 0.5, 1e-4, 200_000, 0.0, 0.0)
    assert np.max(np.abs(out[-20_000:, 0])) > 0.5


# -- on the arm --------------------------------------------------------------------------

ARM = smcarm.thesis.arm()


def _inertia_range():
    q2 = np.linspace(-math.pi, math.pi, 721)
    ev = np.array([np.linalg.eigvalsh(ARM.mass_matrix([0.0, a])) for a in q2])
    return ev[:, 0].min(), ev[:, 1].max()


def test_arm_sliding_variable_reaches_zero_before_the_derived_bound():
    """Exact model, no friction: the loop is M(q) ds/dt + C s = −k1 |s|^½ sgn s + z,
    dz/dt = −k2 sgn s (ST-SMC with tau = M ddq_r + C dq_r + G + w).

    Bound (loose, heuristic for the coupled arm): along a direction of M the loop is the
    scalar algorithm with gains k1/m, k2/m, m in [λmin(M), λmax(M)] over all q; we take
    the worst Moreno–Osorio bound over that range and over both joints' s(0) = −dq_d(0)
    (z(0) = 0). The coupling through M's off-diagonal is not covered by this argument."""
    k1, k2 = 100.0, 50.0
    ctrl = smcarm.STSMC(k_sqrt=(k1, k1), k_int=(k2, k2))
    lo, hi = _inertia_range()
    s0 = -np.array(smcarm.thesis.reference().evaluate(0.0)[0][2:4])
    T = max(lyapunov_bound(k1 / m, k2 / m, 0.0, s, 0.0)[0]
            for m in np.geomspace(lo, hi, 9) for s in s0)
    t_final = math.ceil(T) + 1.0
    r = smcarm.simulate(ARM, ctrl, settings=smcarm.Sampled(rate=1000), t_final=t_final)
    assert r.ok
    # 1 kHz zero-order hold leaves a chattering band |s| ~ k1 (k2 period)^½ period / λmin;
    # 1e-3 sits well above it
    for j in (0, 1):
        t_reach = mx.reaching_time(r.t, r.s[:, j], 1e-3)
        assert not math.isnan(t_reach) and t_reach <= T, (j, t_reach, T)
    # once on the surface the error decays like e^(−c t): it is tiny at the end
    assert np.max(np.abs(r.e[r.t > t_final - 1.0])) < 1e-3 / np.broadcast_to(ctrl.c, (2,))[0] * 2
