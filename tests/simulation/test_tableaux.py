"""The Runge–Kutta tableaux as data (simulation/tableaux.py), and the order the
kernel actually achieves with them.

Order conditions come from Butcher's rooted trees, generated here from scratch: a
tableau has order p iff b·Φ(t) = 1/γ(t) for every rooted tree t with |t| <= p.
The measured order uses the compiled kernel itself (sampled mode, several plant
substeps per held torque) against an independent scipy DOP853 integration of the
same sampled-data loop.
"""

from __future__ import annotations

import itertools
import math
from functools import lru_cache

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.integrate._ivp.rk import RK45

import smcarm
from smcarm.simulation.tableaux import DP5, EULER, FIXED_STEP, RK4

# -- rooted trees -------------------------------------------------------------------------
# A tree is the sorted tuple of its children's subtrees; the leaf is ().


def _canon(children) -> tuple:
    return tuple(sorted(children, key=repr))


@lru_cache(maxsize=None)
def trees(n: int) -> tuple:
    """All rooted trees with n nodes."""
    if n == 1:
        return ((),)
    out = set()
    # children: a multiset of trees whose orders sum to n - 1
    for parts in _partitions(n - 1):
        for combo in itertools.product(*(trees(p) for p in parts)):
            out.add(_canon(combo))
    return tuple(sorted(out, key=repr))


def _partitions(n, largest=None):
    largest = n if largest is None else largest
    if n == 0:
        yield ()
        return
    for k in range(min(n, largest), 0, -1):
        for rest in _partitions(n - k, k):
            yield (k,) + rest


def order(t) -> int:
    return 1 + sum(order(c) for c in t)


def density(t) -> int:
    """Butcher's gamma(t)."""
    return order(t) * math.prod(density(c) for c in t)


def stage_weights(A, t) -> np.ndarray:
    """g(t)_i = prod over children c of (A g(c))_i; the elementary weight is b·g(t)."""
    g = np.ones(A.shape[0])
    for c in t:
        g = g * (A @ stage_weights(A, c))
    return g


def square(tab):
    """(A, b, c) with A padded to a square stages×stages matrix."""
    s = len(tab.B)
    A = np.zeros((s, s))
    A[:, :tab.A.shape[1]] = tab.A[:s]
    return A, np.asarray(tab.B, float), np.asarray(tab.C, float)


def extended_dp5():
    """DP5 with its FSAL stage appended: 7 stages, the 7th row of A is B (c7 = 1)."""
    A6, b, c = square(DP5)
    A = np.zeros((7, 7))
    A[:6, :6] = A6
    A[6, :6] = b
    return A, np.append(b, 0.0), np.append(c, 1.0)


def residuals(A, b, p):
    """{tree: b·Φ(t) − 1/γ(t)} for all trees of order <= p."""
    return {t: float(b @ stage_weights(A, t)) - 1.0 / density(t)
            for n in range(1, p + 1) for t in trees(n)}


def test_tree_generator_counts_match_oeis_a000081():
    # 1, 1, 2, 4, 9, 20 rooted trees with 1..6 nodes: a check on the generator itself
    assert [len(trees(n)) for n in range(1, 7)] == [1, 1, 2, 4, 9, 20]
    assert all(order(t) == n for n in range(1, 7) for t in trees(n))
    # the bushy tree with n nodes has gamma = n, the tall one n!
    tall5 = (((((),),),),)
    assert order(tall5) == 5
    assert density(((),) * 4) == 5 and density(tall5) == 120


# -- the coefficients ---------------------------------------------------------------------

def test_dp5_coefficients_are_scipys():
    """The module says its coefficients are scipy's RK45 ones: compare entry by entry."""
    np.testing.assert_array_equal(DP5.C, RK45.C)
    np.testing.assert_array_equal(DP5.A, RK45.A)
    np.testing.assert_array_equal(DP5.B, RK45.B)
    np.testing.assert_array_equal(DP5.E, RK45.E)
    np.testing.assert_array_equal(DP5.P, RK45.P)
    assert DP5.order == RK45.order == 5


@pytest.mark.parametrize("tab", [DP5, RK4, EULER], ids=lambda t: t.name)
def test_row_sums_equal_nodes_and_weights_sum_to_one(tab):
    A, b, c = square(tab)
    np.testing.assert_allclose(A.sum(axis=1), c, rtol=0, atol=1e-15)
    assert math.isclose(b.sum(), 1.0, abs_tol=1e-15)
    # explicit: strictly lower triangular
    assert np.all(np.triu(A) == 0.0)
    assert tab.stages == len(tab.B) == len(tab.C)


@pytest.mark.parametrize("tab", [DP5, RK4, EULER], ids=lambda t: t.name)
def test_order_conditions_hold_exactly_to_the_stated_order(tab):
    A, b, _ = square(tab)
    res = residuals(A, b, tab.order)
    assert len(res) == sum(len(trees(n)) for n in range(1, tab.order + 1))
    worst = max(abs(r) for r in res.values())
    assert worst < 1e-14, worst
    # ... and not beyond: some tree of order p + 1 is violated by far more than rounding
    nxt = residuals(A, b, tab.order + 1)
    assert max(abs(nxt[t]) for t in trees(tab.order + 1)) > 1e-5


def test_fixed_step_registry_names_its_tableaux():
    assert set(FIXED_STEP) == {"rk4", "dp5", "euler"}
    assert all(FIXED_STEP[name].name == name for name in FIXED_STEP)


def test_dp5_error_weights_embed_a_fourth_order_method():
    """scipy's E is b̂ − b over the 7 stages (FSAL stage included), so b̂ = [B, 0] + E
    on the FSAL-extended tableau must be a 4th-order method that is not 5th order."""
    A, b, _ = extended_dp5()
    E = np.asarray(DP5.E)
    assert E.shape == (7,)
    assert math.isclose(E.sum(), 0.0, abs_tol=1e-16)
    # the extended tableau with weights [B, 0] is still the 5th-order method
    assert max(abs(r) for r in residuals(A, b, 5).values()) < 1e-14
    bhat = b + E
    assert max(abs(r) for r in residuals(A, bhat, 4).values()) < 1e-14
    assert max(abs(residuals(A, bhat, 5)[t]) for t in trees(5)) > 1e-5
    # the published Dormand–Prince 4th-order weights (Hairer–Nørsett–Wanner, Table II.5.2)
    np.testing.assert_allclose(bhat, [5179 / 57600, 0, 7571 / 16695, 393 / 640,
                                      -92097 / 339200, 187 / 2100, 1 / 40], rtol=0, atol=1e-16)


def test_dp5_dense_output_reproduces_b_at_theta_one_and_has_order_four():
    """y(t + θh) = y + h Σ_j b_j(θ) K_j with b_j(θ) = Σ_c P[j, c] θ^(c+1)."""
    A, b, _ = extended_dp5()
    P = np.asarray(DP5.P)

    def b_theta(theta):
        return P @ theta ** np.arange(1, P.shape[1] + 1)

    np.testing.assert_allclose(b_theta(1.0), b, rtol=0, atol=2e-15)
    np.testing.assert_allclose(b_theta(0.0), 0.0, rtol=0, atol=0)
    # continuous order conditions: Σ b_j(θ) Φ_j(t) = θ^|t| / γ(t) for |t| <= 4
    for theta in (0.1, 0.37, 0.5, 0.81):
        bt = b_theta(theta)
        for n in range(1, 5):
            for t in trees(n):
                lhs = float(bt @ stage_weights(A, t))
                assert math.isclose(lhs, theta ** n / density(t), rel_tol=0, abs_tol=1e-14), \
                    (theta, t)
        # not of order 5 inside the step (Shampine's interpolant is quartic)
        worst5 = max(abs(float(bt @ stage_weights(A, t)) - theta ** 5 / density(t))
                     for t in trees(5))
        assert worst5 > 1e-6


# -- measured order in the kernel -----------------------------------------------------------

ARM = smcarm.thesis.arm()
CTC = smcarm.CTC()
REF = smcarm.thesis.reference()
X0 = np.array([0.2, -0.2, 1.0, -1.0])
RATE, T_FINAL = 10.0, 1.0


def _ctc_torque(q, dq, t):
    """tau = M(q) (ddq_d − Kd de − Kp e) + C dq + G from the Arm methods."""
    r = REF.evaluate(t)[0]
    qd, dqd, ddqd = r[0:2], r[2:4], r[4:6]
    a = ddqd - np.array(CTC.Kd) * (dq - dqd) - np.array(CTC.Kp) * (q - qd)
    return ARM.mass_matrix(q) @ a + ARM.bias_forces(q, dq)


@pytest.fixture(scope="module")
def sampled_reference():
    """The sampled-data loop integrated by scipy's DOP853 at 1e-13 between samples:
    torque held from each sample to the next, exactly what the kernel does."""
    period = 1.0 / RATE
    x = X0.copy()
    for k in range(int(round(T_FINAL * RATE))):
        t = k * period
        tau = _ctc_torque(x[:2], x[2:], t)

        def f(_, y, tau=tau):
            q, dq = y[:2], y[2:]
            return np.r_[dq, np.linalg.solve(ARM.mass_matrix(q), tau - ARM.bias_forces(q, dq))]

        sol = solve_ivp(f, (t, t + period), x, method="DOP853", rtol=1e-13, atol=1e-13)
        assert sol.success
        x = sol.y[:, -1]
    return x


@pytest.mark.parametrize("method, substeps, low, high", [
    ("dp5", (1, 2, 4, 8), 4.7, 5.3),
    ("rk4", (1, 2, 4, 8), 3.8, 4.2),
    ("euler", (32, 64, 128, 256), 0.9, 1.1),
])
def test_kernel_fixed_step_order_of_convergence(sampled_reference, method, substeps, low, high):
    """With the controller evaluated only at sample times (CTC, no friction, held
    torque), the plant between samples is a smooth ODE and the final-state error of
    n substeps must fall like (period / n)^order."""
    errors = []
    for n in substeps:
        r = smcarm.simulate(ARM, CTC, reference=REF, x0=X0, t_final=T_FINAL,
                            settings=smcarm.Sampled(rate=RATE, substeps=n, method=method))
        assert r.ok
        errors.append(np.max(np.abs(np.r_[r.q[-1], r.dq[-1]] - sampled_reference)))
    errors = np.array(errors)
    # the smallest error must stay well above the reference's own accuracy (~1e-14)
    assert errors.min() > 1e-11
    slope = -np.polyfit(np.log(substeps), np.log(errors), 1)[0]
    assert low < slope < high, (errors, slope)
    assert np.all(np.diff(errors) < 0)
