"""Continuous mode against scipy's ``solve_ivp(method="RK45")`` on a smooth loop.

The closed loop (boundary-layer SMC on the thesis arm with smooth tanh Coulomb
friction) is transcribed here in plain Python from the `Arm` methods and the thesis's
equations — an independent code path. Our step control mirrors scipy's RK45
(same tableau, error norm, safety factors, initial step), so at the same rtol/atol
the two solutions must agree far inside the tolerance, and take (nearly) the same
steps; both must also be as far from the true solution as each other.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import smcarm

ARM = smcarm.thesis.arm()
VISCOUS, COULOMB, EPS = 15.0, 6.0, 0.05
FRICTION = smcarm.Friction(viscous=(VISCOUS, VISCOUS), coulomb=(COULOMB, COULOMB), law="tanh",
                           epsilon=EPS)
SMC = smcarm.SMC(phi=0.05)
T_FINAL = 3.0
OUTPUT_DT = 0.01


def closed_loop(t, y):
    """SMC (4.34) with sat(s/phi) on M ddq + C dq + G + F(dq) = tau, e = q − q_d."""
    q, dq = y[:2], y[2:]
    amp = np.array([0.5, 0.3])
    qd, dqd, ddqd = amp * np.sin(t), amp * np.cos(t), -amp * np.sin(t)
    c, K = np.array(SMC.c), np.array(SMC.K)
    e, de = q - qd, dq - dqd
    s = de + c * e
    dqr, ddqr = dqd - c * e, ddqd - c * de
    M, C, G = ARM.mass_matrix(q), ARM.coriolis_matrix(q, dq), ARM.gravity_vector(q)
    tau = M @ ddqr + C @ dqr + G - K * np.clip(s / SMC.phi, -1.0, 1.0)
    F = VISCOUS * dq + COULOMB * np.tanh(dq / EPS)
    return np.r_[dq, np.linalg.solve(M, tau - F - C @ dq - G)]


T_EVAL = np.linspace(0.0, T_FINAL, int(round(T_FINAL / OUTPUT_DT)) + 1)


@pytest.fixture(scope="module")
def truth():
    sol = solve_ivp(closed_loop, (0.0, T_FINAL), np.zeros(4), method="DOP853", rtol=1e-12,
                    atol=1e-14, t_eval=T_EVAL)
    assert sol.success
    return sol.y.T


@pytest.mark.parametrize("rtol, atol", [(1e-3, 1e-6), (1e-6, 1e-9), (1e-8, 1e-10)])
def test_continuous_mode_is_scipy_rk45(truth, rtol, atol):
    ref = solve_ivp(closed_loop, (0.0, T_FINAL), np.zeros(4), method="RK45", rtol=rtol,
                    atol=atol, t_eval=T_EVAL, dense_output=True)
    assert ref.success
    r = smcarm.simulate(ARM, SMC, friction=FRICTION, t_final=T_FINAL,
                        settings=smcarm.Continuous(rtol=rtol, atol=atol, output_dt=OUTPUT_DT))
    assert r.ok, r.message
    np.testing.assert_allclose(r.t, T_EVAL, rtol=0, atol=1e-12)
    ours, theirs = np.c_[r.q, r.dq], ref.y.T
    scale = atol + rtol * np.abs(theirs)
    # same algorithm: the difference is far below one unit of the requested tolerance
    assert np.max(np.abs(ours - theirs) / scale) < 1.0
    # ... which is much less than either's distance from the truth at the looser tolerances
    # (global error accumulates), and the two distances agree
    err_ours = np.max(np.abs(ours - truth) / scale)
    err_theirs = np.max(np.abs(theirs - truth) / scale)
    assert abs(err_ours - err_theirs) <= 0.05 * err_theirs + 1.0
    # step counts: scipy's accepted steps are its dense-output segments
    accepted = len(ref.sol.ts) - 1
    assert abs(r.stats["steps"] - accepted) <= 1 + 0.005 * accepted, (r.stats, accepted)
    # scipy: 1 evaluation at t0, 1 in select_initial_step, 6 per attempted step (FSAL)
    attempts = (ref.nfev - 2) // 6
    assert abs((r.stats["steps"] + r.stats["rejected"]) - attempts) <= 1 + 0.005 * attempts
    assert abs(r.stats["evaluations"] - ref.nfev) <= 6 + 0.005 * ref.nfev


def test_tighter_tolerance_converges_to_truth(truth):
    """The continuous mode's global error falls as rtol tightens. The boundary layer
    makes the right-hand side only C0 in s (sat has kinks at |s| = phi), which costs
    order on the steps that cross a kink, so no asymptotic rate is asked: only a
    monotone decrease and at least two decades of error over four of rtol."""
    errs = []
    for rtol in (1e-5, 1e-7, 1e-9):
        r = smcarm.simulate(ARM, SMC, friction=FRICTION, t_final=T_FINAL,
                            settings=smcarm.Continuous(rtol=rtol, atol=rtol * 1e-3,
                                                       output_dt=OUTPUT_DT))
        errs.append(np.max(np.abs(np.c_[r.q, r.dq] - truth)))
    errs = np.array(errs)
    assert np.all(np.diff(errs) < 0), errs
    assert errs[-1] < 1e-2 * errs[0], errs
