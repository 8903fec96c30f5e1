#!/usr/bin/env python
"""Benchmark the compiled simulator against a plain-Python transcription of the same loop.

The four thesis controllers (SMC, ST-SMC, AF-SMC, AF-STSMC) on the appendix code's
plant (``Arm.thesis("thesis-code")``, friction 15 dq + 6 sgn dq), with the code's
controller quirks fixed, tracking the thesis sinusoid from rest:

* continuous mode (Dormand–Prince 5(4), rtol 1e-3 and 1e-6, atol 1e-6) against
  ``scipy.integrate.solve_ivp(method="RK45")`` on the same closed loop written in
  plain Python/NumPy, at equal tolerance and on the same horizon;
* sampled-data mode (controller at 1 kHz, zero-order hold, forward-Euler controller
  state, plant by one RK4 step per sample) against the same fixed-step loop in
  plain Python.

The baseline (``plain_*`` below) is written from the appendix code and SPEC §4, not
from the package's kernels: it shares no code with smcarm. Its gains are checked
against the package's presets at start-up.

Each row prints the wall time, right-hand-side evaluations and IAE per joint (0.05 s
grid, trapezoid) of smcarm and of the baseline on the same horizon, the speed-up and
whether the issue's target is met. Also reported: import + first-simulate time in a
fresh interpreter with the compiled cache present ("warm") and, with ``--cold``,
with an empty cache.

    python benchmarks/bench_simulation.py              # everything, a few minutes
    python benchmarks/bench_simulation.py --help       # options

This is a script, not a test: nothing here fails on a missed target.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

GRID = 0.05          # the thesis's index grid, s
FINE = 1e-3          # spacing of the trajectory comparison (smcarm's default output_dt)
ATOL = 1e-6
CONTROLLERS = ("smc", "stsmc", "afsmc", "afstsmc")
TARGET_SAMPLED_S = 10e-3   # sampled-data 10-s run, per controller
TARGET_SAMPLED_RATIO = 300.0
TARGET_CONTINUOUS_RATIO = 100.0

# ======================================================================================
# Plain-Python transcription of the closed loop (independent of smcarm's kernels)
# ======================================================================================

# Appendix S-function two_dof_robot_plantt: r1 = 1, r2 = 0.8, m1 = 1, m2 = 1.5; the
# code's gravity has no g and cos q2 in G1; the Coriolis coefficient is m2 r1 sin q2.
M1, M2, R1, R2 = 1.0, 1.5, 1.0, 0.8
VISCOUS, COULOMB = 15.0, 6.0                  # Fr = 15 dq + 6 sign(dq)
AMP = np.array([0.5, 0.3])                    # q_d = (0.5 sin t, 0.3 sin t)
A1, A2 = 0.5, 0.3
CENTRES = np.array([-math.pi / 6, -math.pi / 12, 0.0, math.pi / 12, math.pi / 6])
SIGMA = math.pi / 24                          # the code's membership width
EPS = 1e-3                                    # fs = fsu / (fsd + 0.001)
GAMMA = 1e-4
THETA0 = 0.1

#: Gains as the package's presets hold them (checked against smcarm at start-up).
GAINS = {
    "smc": dict(c=10.0, K=20.0),                                   # SMC "table-5.4"
    "stsmc": dict(c=10.0, k_sqrt=20.0, k_int=50.0),                # STSMC "table-5.4"
    "afsmc": dict(c=10.0, K=20.0, fuzzy=True),                     # AFSMC "table-5.4", code basis
    "afstsmc": dict(c=10.0, k_sqrt=5.0, k_int=0.2, fuzzy=True),    # AFSTSMC "appendix"
}


def controller_states(name: str) -> np.ndarray:
    """Initial controller state: z (super-twisting), then θ1 (5), θ2 (5)."""
    g = GAINS[name]
    z = [0.0, 0.0] if "k_int" in g else []
    th = [THETA0] * 10 if g.get("fuzzy") else []
    return np.array(z + th, dtype=float)


# -- NumPy style: the appendix's matrix code, line by line ------------------------------

def mcg(q, dq):
    """M, C, G of the thesis-code model as the appendix writes them."""
    c2 = math.cos(q[1])
    c12 = math.cos(q[0] + q[1])
    m11 = (M1 + M2) * R1 ** 2 + M2 * R2 ** 2 + 2 * M2 * R1 * R2 * c2
    m12 = M2 * R2 ** 2 + M2 * R1 * R2 * c2
    M = np.array([[m11, m12], [m12, M2 * R2 ** 2]])
    h = M2 * R1 * math.sin(q[1])
    C = np.array([[-h * dq[1], -h * (dq[0] + dq[1])], [h * dq[0], 0.0]])
    G = np.array([(M1 + M2) * R1 * math.cos(q[1]) + M2 * R2 * c12, M2 * R2 * c12])
    return M, C, G


def plant_np(q, dq, tau):
    """ddq = M⁻¹ (tau − C dq − G − Fr)."""
    M, C, G = mcg(q, dq)
    fr = VISCOUS * dq + COULOMB * np.sign(dq)
    return np.linalg.solve(M, tau - C @ dq - G - fr)


def fuzzy_basis_np(x):
    mu = np.exp(-((x - CENTRES) / SIGMA) ** 2)
    return mu / (mu.sum() + EPS)


def make_controller_np(name: str):
    """(t, q, dq, xc) -> (tau, dxc), SPEC §4 with e = q − qd, s = de + c e."""
    g = GAINS[name]
    c = g["c"]
    twisting = "k_int" in g
    fuzzy = g.get("fuzzy", False)
    off = 2 if twisting else 0

    def law(t, q, dq, xc):
        st, ct = math.sin(t), math.cos(t)
        qd, dqd, ddqd = AMP * st, AMP * ct, -AMP * st
        e = q - qd
        de = dq - dqd
        s = de + c * e
        dqr = dqd - c * e
        ddqr = ddqd - c * de
        M, C, G = mcg(q, dq)
        tau = M @ ddqr + C @ dqr + G
        parts = []
        if twisting:
            tau = tau - g["k_sqrt"] * np.sqrt(np.abs(s)) * np.sign(s) + xc[0:2]
            parts.append(-g["k_int"] * np.sign(s))
        else:
            tau = tau - g["K"] * np.sign(s)
        if fuzzy:
            th1, th2 = xc[off:off + 5], xc[off + 5:off + 10]
            xi1, xi2 = fuzzy_basis_np(dq[0]), fuzzy_basis_np(dq[1])
            tau = tau + np.array([th1 @ xi1, th2 @ xi2])
            parts += [-1.0 / GAMMA * s[0] * xi1, -1.0 / GAMMA * s[1] * xi2]
        return tau, (np.concatenate(parts) if parts else np.empty(0))

    return law


def make_rhs_np(name: str):
    law = make_controller_np(name)

    def rhs(t, y):
        q, dq = y[0:2], y[2:4]
        tau, dxc = law(t, q, dq, y[4:])
        return np.concatenate((dq, plant_np(q, dq, tau), dxc))

    def plant_held(p, tau):  # plant only, torque held (sampled data)
        return np.concatenate((p[2:4], plant_np(p[0:2], p[2:4], tau)))

    return rhs, law, plant_held


# -- scalar style: the same equations on Python floats (the fastest plain Python) -------

def _sgn(x):
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


def plant_sc(q1, q2, dq1, dq2, tau1, tau2):
    c2 = math.cos(q2)
    c12 = math.cos(q1 + q2)
    m11 = (M1 + M2) * R1 * R1 + M2 * R2 * R2 + 2.0 * M2 * R1 * R2 * c2
    m12 = M2 * R2 * R2 + M2 * R1 * R2 * c2
    m22 = M2 * R2 * R2
    h = M2 * R1 * math.sin(q2)
    g2 = M2 * R2 * c12
    g1 = (M1 + M2) * R1 * c2 + g2
    b1 = tau1 - (-h * dq2 * dq1 - h * (dq1 + dq2) * dq2) - g1 - VISCOUS * dq1 - COULOMB * _sgn(dq1)
    b2 = tau2 - h * dq1 * dq1 - g2 - VISCOUS * dq2 - COULOMB * _sgn(dq2)
    det = m11 * m22 - m12 * m12
    return (m22 * b1 - m12 * b2) / det, (m11 * b2 - m12 * b1) / det


def _basis_sc(x):
    mu = [math.exp(-((x - cl) / SIGMA) ** 2) for cl in CENTRES.tolist()]
    d = sum(mu) + EPS
    return [m / d for m in mu]


def make_controller_sc(name: str):
    g = GAINS[name]
    c = g["c"]
    twisting = "k_int" in g
    fuzzy = g.get("fuzzy", False)
    off = 2 if twisting else 0

    def law(t, q1, q2, dq1, dq2, xc):
        st, ct = math.sin(t), math.cos(t)
        e1, e2 = q1 - A1 * st, q2 - A2 * st
        de1, de2 = dq1 - A1 * ct, dq2 - A2 * ct
        s1, s2 = de1 + c * e1, de2 + c * e2
        dqr1, dqr2 = A1 * ct - c * e1, A2 * ct - c * e2
        ddqr1, ddqr2 = -A1 * st - c * de1, -A2 * st - c * de2
        c2 = math.cos(q2)
        c12 = math.cos(q1 + q2)
        m11 = (M1 + M2) * R1 * R1 + M2 * R2 * R2 + 2.0 * M2 * R1 * R2 * c2
        m12 = M2 * R2 * R2 + M2 * R1 * R2 * c2
        m22 = M2 * R2 * R2
        h = M2 * R1 * math.sin(q2)
        g2 = M2 * R2 * c12
        g1 = (M1 + M2) * R1 * c2 + g2
        tau1 = m11 * ddqr1 + m12 * ddqr2 - h * dq2 * dqr1 - h * (dq1 + dq2) * dqr2 + g1
        tau2 = m12 * ddqr1 + m22 * ddqr2 + h * dq1 * dqr1 + g2
        dxc = []
        if twisting:
            tau1 += -g["k_sqrt"] * math.sqrt(abs(s1)) * _sgn(s1) + xc[0]
            tau2 += -g["k_sqrt"] * math.sqrt(abs(s2)) * _sgn(s2) + xc[1]
            dxc += [-g["k_int"] * _sgn(s1), -g["k_int"] * _sgn(s2)]
        else:
            tau1 -= g["K"] * _sgn(s1)
            tau2 -= g["K"] * _sgn(s2)
        if fuzzy:
            xi1, xi2 = _basis_sc(dq1), _basis_sc(dq2)
            tau1 += sum(xc[off + l] * xi1[l] for l in range(5))
            tau2 += sum(xc[off + 5 + l] * xi2[l] for l in range(5))
            dxc += [-s1 / GAMMA * x for x in xi1] + [-s2 / GAMMA * x for x in xi2]
        return tau1, tau2, dxc

    return law


def make_rhs_sc(name: str):
    law = make_controller_sc(name)

    def rhs(t, y):
        q1, q2, dq1, dq2 = y[0], y[1], y[2], y[3]
        tau1, tau2, dxc = law(t, q1, q2, dq1, dq2, y[4:])
        a1, a2 = plant_sc(q1, q2, dq1, dq2, tau1, tau2)
        return np.array([dq1, dq2, a1, a2, *dxc])

    return rhs, law


# -- the two baseline runs -----------------------------------------------------------

def fine_grid(horizon: float) -> np.ndarray:
    return np.linspace(0.0, horizon, int(round(horizon / FINE)) + 1)


def grid_iae(t, e):
    """IAE per joint on the 0.05 s grid (trapezoid) from samples ``e`` (N, 2) at ``t``."""
    n = int(math.floor(t[-1] / GRID + 1e-9))
    idx = np.searchsorted(t, np.arange(n + 1) * GRID - 1e-9)
    return [float(np.trapezoid(np.abs(e[idx, j]), t[idx])) for j in range(2)]


def plain_solve_ivp(name: str, rtol: float, horizon: float, style: str):
    """solve_ivp(RK45) on the plain-Python loop; dense output sampled every 1 ms."""
    from scipy.integrate import solve_ivp
    rhs = make_rhs_np(name)[0] if style == "numpy" else make_rhs_sc(name)[0]
    y0 = np.concatenate((np.zeros(4), controller_states(name)))
    t_eval = fine_grid(horizon)
    t0 = time.perf_counter()
    sol = solve_ivp(rhs, (0.0, horizon), y0, method="RK45", rtol=rtol, atol=ATOL, t_eval=t_eval)
    wall = time.perf_counter() - t0
    e = (sol.y[0:2] - AMP[:, None] * np.sin(sol.t)).T
    return dict(wall_s=wall, evaluations=int(sol.nfev), steps=None, status=sol.message,
                ok=bool(sol.success), iae=grid_iae(sol.t, e), t=sol.t, q=sol.y[0:2].T)


def plain_fixed_step(name: str, rate: float, horizon: float, style: str):
    """Sampled-data loop: controller at ``rate`` (ZOH, forward-Euler state), one RK4
    plant step per sample; samples the state every 1 ms for the comparison."""
    period = 1.0 / rate
    n = int(round(horizon * rate))
    every = max(1, int(round(FINE * rate)))
    ts, qs = [], []
    xc = controller_states(name)
    t0 = time.perf_counter()
    if style == "numpy":
        _, law, f = make_rhs_np(name)
        p = np.zeros(4)
        for k in range(n + 1):
            t = k * period
            tau, dxc = law(t, p[0:2], p[2:4], xc)
            if k % every == 0:
                ts.append(t)
                qs.append(p[0:2].copy())
            if k == n:
                break
            k1 = f(p, tau)
            k2 = f(p + 0.5 * period * k1, tau)
            k3 = f(p + 0.5 * period * k2, tau)
            k4 = f(p + period * k3, tau)
            p = p + period / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            xc = xc + period * dxc
    else:
        law = make_controller_sc(name)
        xc = xc.tolist()
        q1 = q2 = dq1 = dq2 = 0.0
        h, h2 = period, 0.5 * period
        for k in range(n + 1):
            t = k * period
            tau1, tau2, dxc = law(t, q1, q2, dq1, dq2, xc)
            if k % every == 0:
                ts.append(t)
                qs.append((q1, q2))
            if k == n:
                break
            a1, a2 = plant_sc(q1, q2, dq1, dq2, tau1, tau2)
            b1, b2 = plant_sc(q1 + h2 * dq1, q2 + h2 * dq2, dq1 + h2 * a1, dq2 + h2 * a2, tau1, tau2)
            v1, v2 = dq1 + h2 * a1, dq2 + h2 * a2
            c1, c2 = plant_sc(q1 + h2 * v1, q2 + h2 * v2, dq1 + h2 * b1, dq2 + h2 * b2, tau1, tau2)
            w1, w2 = dq1 + h2 * b1, dq2 + h2 * b2
            d1, d2 = plant_sc(q1 + h * w1, q2 + h * w2, dq1 + h * c1, dq2 + h * c2, tau1, tau2)
            x1, x2 = dq1 + h * c1, dq2 + h * c2
            q1 += h / 6.0 * (dq1 + 2.0 * v1 + 2.0 * w1 + x1)
            q2 += h / 6.0 * (dq2 + 2.0 * v2 + 2.0 * w2 + x2)
            dq1 += h / 6.0 * (a1 + 2.0 * b1 + 2.0 * c1 + d1)
            dq2 += h / 6.0 * (a2 + 2.0 * b2 + 2.0 * c2 + d2)
            xc = [x + period * d for x, d in zip(xc, dxc)]
    wall = time.perf_counter() - t0
    t = np.array(ts)
    q = np.array(qs)
    e = q - AMP * np.sin(t)[:, None]
    return dict(wall_s=wall, evaluations=4 * n, steps=n, status="completed", ok=True,
                iae=grid_iae(t, e), t=t, q=q)


# ======================================================================================
# smcarm side
# ======================================================================================

def smcarm_setup():
    import smcarm
    arm = smcarm.Arm.thesis("thesis-code")
    friction = smcarm.Friction.thesis()
    ctrls = {
        "smc": smcarm.SMC.preset("table-5.4"),
        "stsmc": smcarm.STSMC.preset("table-5.4"),
        "afsmc": smcarm.AFSMC.preset("table-5.4", basis=smcarm.FuzzyBasis.code()),
        "afstsmc": smcarm.AFSTSMC.preset("appendix"),
    }
    check_gains(arm, friction, ctrls)
    return smcarm, arm, friction, ctrls


def check_gains(arm, friction, ctrls):
    """Refuse to compare if the package's presets no longer hold the transcribed gains."""
    problems = []

    def want(what, got, expected):
        if not np.allclose(np.atleast_1d(got).astype(float), expected, rtol=1e-12, atol=0):
            problems.append(f"{what}: package has {got}, baseline uses {expected}")

    want("arm masses", arm.masses, [M1, M2])
    want("arm lengths", arm.lengths, [R1, R2])
    want("arm inertias", arm.inertias, [0.0, 0.0])
    want("friction viscous", friction.viscous, [VISCOUS] * 2)
    want("friction coulomb", friction.coulomb, [COULOMB] * 2)
    if arm.model != "thesis-code" or friction.law != "sgn":
        problems.append(f"model {arm.model!r}, friction law {friction.law!r}")
    for name, c in ctrls.items():
        g = GAINS[name]
        if c.quirks:
            problems.append(f"{name}: quirks {c.quirks} set")
        for field in ("c", "K", "k_sqrt", "k_int"):
            if field in g:
                want(f"{name}.{field}", getattr(c, field), [g[field]] * 2)
        if g.get("fuzzy"):
            want(f"{name}.gamma", c.gamma, [GAMMA] * 2)
            want(f"{name}.theta0", c.theta0, [THETA0])
            want(f"{name}.basis.width", c.basis.width, [SIGMA])
            want(f"{name}.basis.epsilon", c.basis.epsilon, [EPS])
            want(f"{name}.basis.centres", c.basis.centres, CENTRES)
    if problems:
        raise SystemExit("baseline transcription out of date with the package presets:\n  "
                         + "\n  ".join(problems))


def perturbed_iae(smcarm, arm, friction, ctrl, settings, horizon, deltas):
    """IAE per joint of the runs from q1(0) = ±delta (rad) for each delta: how far
    rounding-size changes of the initial state move the index (the loop's sensitivity)."""
    out = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", smcarm.SolverWarning)
        for d in [x for delta in deltas for x in (delta, -delta)]:
            r = smcarm.simulate(arm, ctrl, friction=friction, settings=settings, t_final=horizon,
                                x0=[d, 0.0, 0.0, 0.0])
            out.append([r.metric("IAE", j, "0.05") for j in (1, 2)])
    return out


def time_smcarm(smcarm, arm, friction, ctrl, settings, horizon, repeat, budget):
    """Best wall time of ``simulate`` over up to ``repeat`` runs (at least one, stopping
    once ``budget`` seconds are spent) after an untimed warm-up on a short run."""
    warm_t = GRID if settings.mode == "continuous" else 0.01
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", smcarm.SolverWarning)
        smcarm.simulate(arm, ctrl, friction=friction, settings=settings, t_final=warm_t)
        times = []
        spent = 0.0
        while len(times) < repeat and (not times or spent < budget):
            t0 = time.perf_counter()
            r = smcarm.simulate(arm, ctrl, friction=friction, settings=settings, t_final=horizon)
            dt = time.perf_counter() - t0
            times.append(dt)
            spent += dt
    return dict(wall_s=min(times), wall_all_s=times, evaluations=r.stats["evaluations"],
                steps=r.stats["steps"], rejected=r.stats["rejected"],
                collapsed_steps=r.stats["collapsed_steps"], status=r.status, ok=r.ok,
                t_end_s=float(r.t[-1]) if len(r.t) else 0.0,
                message=r.message, iae=[r.metric("IAE", j, "0.05") for j in (1, 2)],
                iae_dense=[float(x) for x in r.integral("IAE")], t=r.t, q=r.q)


# ======================================================================================
# comparison
# ======================================================================================

def tol_3sf(a: float, b: float) -> float:
    """Half a unit of the third significant figure of the larger of |a|, |b|."""
    big = max(abs(a), abs(b))
    return 0.0 if big == 0.0 else 0.5 * 10.0 ** (math.floor(math.log10(big)) - 2)


def agree_3sf(a: float, b: float) -> bool:
    """|a − b| within half a unit of the third significant figure of the larger."""
    if not (math.isfinite(a) and math.isfinite(b)):
        return False
    return abs(a - b) <= tol_3sf(a, b)


def verdicts(ours_iae, base_iae, alternatives):
    """Per joint: "=" equal to 3 s.f.; "~" different, but the index is not reproducible
    to 3 s.f. under rounding; "≠" a difference that rounding does not explain.

    ``alternatives`` are (reference IAE, IAE of a rounding-level variant) pairs: smcarm
    from a q1(0) moved by 1e-15..1e-9 rad, and the baseline written in the other style.
    Their largest change is the spread; "~" when the smcarm-baseline difference is at
    most 3 spreads, i.e. of the size rounding alone produces."""
    out = []
    for j, (a, b) in enumerate(zip(ours_iae, base_iae)):
        if agree_3sf(a, b):
            out.append("=")
            continue
        spread = max((abs(alt[j] - ref[j]) for ref, alt in alternatives), default=0.0)
        out.append("~" if abs(a - b) <= 3.0 * spread else "≠")
    return out


def max_deviation(ours, base):
    """max |q_smcarm − q_baseline| over the common 1 ms samples."""
    n = min(len(ours["t"]), len(base["t"]))
    if n == 0 or not np.allclose(ours["t"][:n], base["t"][:n], atol=1e-9):
        return math.nan
    return float(np.max(np.abs(ours["q"][:n] - base["q"][:n])))


def row(controller, mode, setting, horizon, ours, base=None, baseline_kind=None, target=None,
        perturbed=None, other=None):
    r = dict(controller=controller, mode=mode, setting=setting, horizon_s=horizon,
             ours={k: v for k, v in ours.items() if k not in ("t", "q")})
    if base is not None:
        r["baseline_kind"] = baseline_kind
        r["baseline"] = {k: v for k, v in base.items() if k not in ("t", "q")}
        r["ratio"] = base["wall_s"] / ours["wall_s"]
        r["ratio_per_evaluation"] = ((base["wall_s"] / base["evaluations"])
                                     / (ours["wall_s"] / ours["evaluations"]))
        r["iae_agree_3sf"] = [agree_3sf(a, b) for a, b in zip(ours["iae"], base["iae"])]
        alternatives = [(ours["iae"], p) for p in perturbed or []]
        if perturbed is not None:
            r["ours_iae_perturbed_q1_0"] = perturbed
        if other is not None:
            r["baseline_other_style"] = {k: v for k, v in other.items() if k not in ("t", "q")}
            alternatives.append((base["iae"], other["iae"]))
        r["iae_verdict"] = verdicts(ours["iae"], base["iae"], alternatives)
        r["max_q_deviation_rad"] = max_deviation(ours, base)
    if target is not None:
        r["target"] = target
    return r


def sampled_target(ours_10s, r):
    """Sampled: 10-s run <= 10 ms and >= 300x the plain fixed-step loop."""
    reasons = []
    if ours_10s is not None and ours_10s["wall_s"] > TARGET_SAMPLED_S:
        reasons.append(f"{ours_10s['wall_s'] * 1e3:.1f} ms > 10 ms")
    if "ratio" in r and r["ratio"] < TARGET_SAMPLED_RATIO:
        reasons.append(f"ratio {r['ratio']:.0f} < 300")
    return dict(met=not reasons, reasons=reasons)


def continuous_target(r):
    """Continuous: >= 100x solve_ivp at equal tolerance, IAE equal to 3 s.f."""
    reasons = []
    if r["ratio"] < TARGET_CONTINUOUS_RATIO:
        reasons.append(f"ratio {r['ratio']:.0f} < 100")
    if not all(r["iae_agree_3sf"]):
        reasons.append("IAE differs at 3 s.f." + (" (rounding-sensitive)"
                                                   if "≠" not in r["iae_verdict"] else ""))
    if not (r["ours"]["ok"] and r["baseline"]["ok"]):
        reasons.append("a run did not complete")
    return dict(met=not reasons, reasons=reasons)


def check_mismatch(ours, base, perturb, other_baseline, no_cross_check, progress):
    """Sensitivity evidence for a comparison whose IAE differs at 3 s.f.: smcarm from
    perturbed initial states and, unless disabled, the baseline in the other style."""
    if all(agree_3sf(a, b) for a, b in zip(ours["iae"], base["iae"])):
        return None, None
    progress("  IAE differs at 3 s.f.: sensitivity reruns")
    return perturb(), (None if no_cross_check else other_baseline())


# ======================================================================================
# cold start
# ======================================================================================

STARTUP_CODE = r"""
import json, sys, time, warnings
t0 = time.perf_counter()
import smcarm
t1 = time.perf_counter()
arm, fr = smcarm.Arm.thesis("thesis-code"), smcarm.Friction.thesis()
c = smcarm.SMC.preset("table-5.4")
warnings.simplefilter("ignore")
smcarm.simulate(arm, c, friction=fr, settings=smcarm.Sampled(rate=1000), t_final=0.05)
t2 = time.perf_counter()
smcarm.simulate(arm, c, friction=fr, settings=smcarm.Continuous(), t_final=0.05)
t3 = time.perf_counter()
from smcarm._cache import configure
print(json.dumps({"import_s": t1 - t0, "first_sampled_s": t2 - t1,
                  "first_continuous_s": t3 - t2, "total_s": t3 - t0,
                  "cache_dir": configure().as_posix()}))
"""


def startup(env_extra=None):
    env = {**os.environ, **(env_extra or {})}
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-c", STARTUP_CODE], env=env, capture_output=True,
                       text=True, timeout=1800)
    wall = time.perf_counter() - t0
    if p.returncode != 0:
        return dict(error=p.stderr.strip().splitlines()[-1] if p.stderr else "failed",
                    process_wall_s=wall)
    out = json.loads(p.stdout.strip().splitlines()[-1])
    out["process_wall_s"] = wall
    return out


def measure_startup(cold: bool):
    res = {}
    # The cache is keyed on a hash of the package sources: if they changed since the
    # last compile, the first fresh process compiles. Prime once, then measure.
    res["warm_prime"] = startup()
    res["warm"] = startup()
    if cold:
        with tempfile.TemporaryDirectory(prefix="smcarm-cold-") as d:
            res["cold"] = startup({"SMCARM_CACHE_DIR": d})
    return res


# ======================================================================================
# printing
# ======================================================================================

def fmt_t(s):
    if s is None or not math.isfinite(s):
        return "-"
    if s < 1e-3:
        return f"{s * 1e6:.0f} us"
    if s < 1.0:
        return f"{s * 1e3:.2f} ms"
    return f"{s:.2f} s"


def fmt_n(n):
    return "-" if n is None else f"{n}"


def fmt_iae(x):
    return "-" if x is None else f"{x:.4g}"


HEAD = ("controller", "mode", "tol/rate", "horizon", "ours wall", "ours evals", "ours IAE1",
        "ours IAE2", "base wall", "base evals", "base IAE1", "base IAE2", "IAE 3sf", "speed-up",
        "per-eval", "max|Δq|", "target")


def table_lines(rows):
    out = []
    for r in rows:
        o, b = r["ours"], r.get("baseline")
        status = "" if o["ok"] else f" [{o['status']}]"
        if b is not None:
            agree = "/".join(r["iae_verdict"])
            base = (fmt_t(b["wall_s"]) + ("" if b["ok"] else " [fail]"), fmt_n(b["evaluations"]),
                    fmt_iae(b["iae"][0]), fmt_iae(b["iae"][1]), agree, f"{r['ratio']:.0f}x",
                    f"{r['ratio_per_evaluation']:.0f}x", f"{r['max_q_deviation_rad']:.1e}")
        else:
            base = ("-",) * 8
        tgt = r.get("target")
        tgt = "-" if tgt is None else ("yes" if tgt["met"] else "no: " + "; ".join(tgt["reasons"]))
        horizon = f"{r['horizon_s']:g} s"
        if not o["ok"]:
            horizon += f" (stopped at {o['t_end_s']:.3g} s)"
        out.append((r["controller"], r["mode"], r["setting"], horizon,
                    fmt_t(o["wall_s"]) + status, fmt_n(o["evaluations"]), fmt_iae(o["iae"][0]),
                    fmt_iae(o["iae"][1]), *base, tgt))
    widths = [max(len(h), *(len(x[i]) for x in out)) for i, h in enumerate(HEAD)]
    lines = ["  ".join(h.ljust(w) for h, w in zip(HEAD, widths)),
             "  ".join("-" * w for w in widths)]
    lines += ["  ".join(c.ljust(w) for c, w in zip(x, widths)) for x in out]
    return lines


# ======================================================================================
# main
# ======================================================================================

def parse_horizons(text: str, rtols):
    """"0.5" (all) or "1e-3=1,1e-6=0.1" -> {rtol: horizon}."""
    out = {}
    for part in text.split(","):
        if "=" in part:
            k, v = part.split("=")
            out[float(k)] = float(v)
        else:
            out = {r: float(part) for r in rtols}
    missing = [r for r in rtols if r not in out]
    if missing:
        raise SystemExit(f"--baseline-horizon gives no horizon for rtol {missing}")
    for h in out.values():
        if h <= 0 or abs(h / GRID - round(h / GRID)) > 1e-9:
            raise SystemExit(f"horizons must be positive multiples of {GRID} s, got {h}")
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--controllers", default=",".join(CONTROLLERS),
                    help="comma-separated subset of %(default)s")
    ap.add_argument("--rtols", default="1e-3,1e-6", help="continuous-mode rtols (atol 1e-6)")
    ap.add_argument("--t-final", type=float, default=10.0,
                    help="horizon of smcarm's own runs, s (default %(default)s)")
    ap.add_argument("--baseline-horizon", default="1e-3=1,1e-6=0.1",
                    help="horizon of the solve_ivp comparison, one value or rtol=value pairs "
                         "(default %(default)s). solve_ivp spends ~50 us per evaluation here and "
                         "the loop needs up to ~5e5 evaluations per simulated second at rtol "
                         "1e-3, ~2e7 at 1e-6: a 10-s comparison takes many minutes")
    ap.add_argument("--fixed-horizon", type=float, default=10.0,
                    help="horizon of the plain-Python fixed-step loop, s (default %(default)s)")
    ap.add_argument("--rate", type=float, default=1000.0, help="sampled-data rate, Hz")
    ap.add_argument("--baseline-style", choices=("numpy", "scalar"), default="numpy",
                    help="numpy: the appendix's matrix code with NumPy arrays (default); "
                         "scalar: the same equations on Python floats (fastest plain Python)")
    ap.add_argument("--no-solve-ivp", action="store_true", help="skip the solve_ivp baseline")
    ap.add_argument("--no-fixed", action="store_true", help="skip the fixed-step baseline")
    ap.add_argument("--repeat", type=int, default=7, help="max timed repeats of each smcarm run")
    ap.add_argument("--budget", type=float, default=3.0,
                    help="stop repeating an smcarm run once this many seconds are spent")
    ap.add_argument("--threads", type=int, default=None,
                    help="set NUMBA_NUM_THREADS for smcarm (default: numba's own choice)")
    ap.add_argument("--perturbations", default="1e-15,1e-12,1e-9",
                    help="q1(0) offsets (rad) of smcarm's sensitivity reruns behind the '~' "
                         "verdict, each run with + and -; empty skips them (default %(default)s)")
    ap.add_argument("--no-cross-check", action="store_true",
                    help="on an IAE mismatch, do not rerun the baseline in the other style")
    ap.add_argument("--no-startup", action="store_true", help="skip the cold-start measurement")
    ap.add_argument("--cold", action="store_true",
                    help="also measure a start with an empty compiled cache (compiles everything)")
    ap.add_argument("--json", metavar="PATH", help="also write all numbers as JSON")
    args = ap.parse_args(argv)

    names = [n.strip() for n in args.controllers.split(",") if n.strip()]
    bad = [n for n in names if n not in CONTROLLERS]
    if bad:
        raise SystemExit(f"unknown controllers {bad}; choose from {CONTROLLERS}")
    rtols = [float(x) for x in args.rtols.split(",") if x.strip()]
    horizons = parse_horizons(args.baseline_horizon, rtols)
    if args.threads is not None:
        os.environ["NUMBA_NUM_THREADS"] = str(args.threads)

    info = dict(python=sys.version.split()[0], platform=platform.platform(),
                cpus=os.cpu_count(), load_avg_start=os.getloadavg(), argv=sys.argv[1:],
                baseline_style=args.baseline_style)
    t_start = time.perf_counter()
    out = dict(info=info)

    if not args.no_startup:
        print("cold start: fresh interpreter, import smcarm + first simulate ...", flush=True)
        out["startup"] = measure_startup(args.cold)

    t0 = time.perf_counter()
    smcarm, arm, friction, ctrls = smcarm_setup()
    import numba
    import scipy
    from smcarm._cache import configure
    info.update(smcarm=smcarm.__version__, numpy=np.__version__, scipy=scipy.__version__,
                numba=numba.__version__, numba_threads=numba.config.NUMBA_NUM_THREADS,
                cache_dir_start=configure().as_posix())
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                                text=True, cwd=Path(__file__).parent).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--", "src"], capture_output=True,
                               text=True, cwd=Path(__file__).parent).stdout.strip()
        info["git"] = commit + (" (src modified)" if dirty else "")
    except OSError:
        pass
    # load (or compile) both kernels once, so that no timed call includes it
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        c0 = ctrls[names[0]]
        smcarm.simulate(arm, c0, friction=friction, settings=smcarm.Sampled(rate=args.rate),
                        t_final=GRID)
        smcarm.simulate(arm, c0, friction=friction, settings=smcarm.Continuous(), t_final=GRID)
    info["in_process_load_s"] = time.perf_counter() - t0

    rows = []
    deltas = [float(x) for x in args.perturbations.split(",") if x.strip() and float(x) != 0]
    other_style = "scalar" if args.baseline_style == "numpy" else "numpy"

    def progress(msg):
        print(f"[{time.perf_counter() - t_start:7.1f} s] {msg}", flush=True)

    for name in names:
        ctrl = ctrls[name]
        # -- sampled data ------------------------------------------------------------
        st = smcarm.Sampled(rate=args.rate)
        rate = f"{args.rate:g} Hz"
        progress(f"{name}: sampled {rate}, smcarm {args.t_final:g} s")
        ours_full = time_smcarm(smcarm, arm, friction, ctrl, st, args.t_final, args.repeat,
                                args.budget)
        if args.no_fixed:
            r = row(name, "sampled", rate, args.t_final, ours_full)
            r["target"] = sampled_target(ours_full, r)
            rows.append(r)
        else:
            H = args.fixed_horizon
            ours_h = ours_full if H == args.t_final else time_smcarm(
                smcarm, arm, friction, ctrl, st, H, args.repeat, args.budget)
            if H != args.t_final:
                r = row(name, "sampled", rate, args.t_final, ours_full)
                r["target"] = sampled_target(ours_full, r)
                rows.append(r)
            progress(f"{name}: sampled {rate}, plain-Python fixed-step loop {H:g} s")
            base = plain_fixed_step(name, args.rate, H, args.baseline_style)
            pert, other = check_mismatch(
                ours_h, base, lambda: perturbed_iae(smcarm, arm, friction, ctrl, st, H, deltas),
                lambda: plain_fixed_step(name, args.rate, H, other_style), args.no_cross_check,
                progress)
            r = row(name, "sampled", rate, H, ours_h, base, "plain-Python fixed-step loop",
                    perturbed=pert, other=other)
            r["target"] = sampled_target(ours_full if H == args.t_final else None, r)
            rows.append(r)
        # -- continuous --------------------------------------------------------------
        for rtol in rtols:
            st = smcarm.Continuous(rtol=rtol, atol=ATOL)
            tol = f"rtol {rtol:g}"
            progress(f"{name}: continuous {tol}, smcarm {args.t_final:g} s")
            ours_full = time_smcarm(smcarm, arm, friction, ctrl, st, args.t_final, args.repeat,
                                    args.budget)
            rows.append(row(name, "continuous", tol, args.t_final, ours_full))
            if args.no_solve_ivp:
                continue
            H = horizons[rtol]
            ours_h = ours_full if H == args.t_final else time_smcarm(
                smcarm, arm, friction, ctrl, st, H, args.repeat, args.budget)
            progress(f"{name}: continuous {tol}, solve_ivp {H:g} s")
            base = plain_solve_ivp(name, rtol, H, args.baseline_style)
            pert, other = check_mismatch(
                ours_h, base, lambda: perturbed_iae(smcarm, arm, friction, ctrl, st, H, deltas),
                lambda: plain_solve_ivp(name, rtol, H, other_style), args.no_cross_check,
                progress)
            r = row(name, "continuous", tol, H, ours_h, base, "scipy solve_ivp RK45",
                    perturbed=pert, other=other)
            r["target"] = continuous_target(r)
            if H == args.t_final:
                rows.pop()
            rows.append(r)

    info["load_avg_end"] = os.getloadavg()
    info["cache_dir_end"] = configure().as_posix()
    info["total_s"] = time.perf_counter() - t_start
    out["rows"] = rows

    # -- report ------------------------------------------------------------------------
    print()
    print(f"smcarm {info['smcarm']} ({info.get('git', '?')}), Python {info['python']}, numpy "
          f"{info['numpy']}, scipy {info['scipy']}, numba {info['numba']} "
          f"({info['numba_threads']} threads), {info['cpus']} CPUs, load average "
          f"{info['load_avg_start'][0]:.2f} at start, {info['load_avg_end'][0]:.2f} at end")
    print("plant Arm.thesis('thesis-code'), Friction.thesis() (15 dq + 6 sgn dq); reference "
          "0.5 sin t, 0.3 sin t; controllers SMC/STSMC table-5.4, AFSMC table-5.4 + code basis, "
          "AFSTSMC appendix; no quirks")
    print(f"baseline: plain Python ({args.baseline_style} style); continuous vs "
          f"scipy.integrate.solve_ivp(RK45, atol 1e-6); sampled vs a fixed-step loop (ZOH, "
          f"forward-Euler controller state, one RK4 step per sample)")
    print("ours wall: best of up to "
          f"{args.repeat} runs after a warm-up (one run when a run takes over {args.budget:g} s); "
          "baseline wall: one run. IAE on the 0.05 s grid (trapezoid), per joint.")
    print("IAE 3sf, per joint: '=' equal to 3 significant figures; '~' not equal, but "
          "rounding-level changes (q1(0) moved by ±" + ", ±".join(f"{d:g}" for d in deltas)
          + f" rad in smcarm; the baseline in {other_style} style) move IAE by at least a third "
          "of the difference: a rounding-sensitive loop, not a mismatch; '≠' a difference "
          "that rounding does not explain.")
    print("speed-up = baseline wall / ours wall on the SAME horizon; per-eval = the same per "
          "right-hand-side evaluation; max|Δq| = max |q_ours − q_base| (rad) on a 1 ms grid. "
          "Rows without a baseline are smcarm alone on the full horizon.")
    print()
    for line in table_lines(rows):
        print(line)
    notes = [r for r in rows if not r["ours"]["ok"]]
    for r in notes:
        print(f"  [{r['ours']['status']}] {r['controller']} {r['mode']} {r['setting']} "
              f"{r['horizon_s']:g} s: {r['ours']['message']}; its IAE covers the output up to "
              f"t = {r['ours']['t_end_s']:.4g} s only")
    if "startup" in out:
        s = out["startup"]
        print()
        print("start-up in a fresh interpreter (import smcarm; first sampled simulate; first "
              "continuous simulate; whole process incl. interpreter):")
        for key, label in (("warm_prime", "first process (compiles if the sources changed)"),
                           ("warm", "warm cache"), ("cold", "empty cache (--cold)")):
            if key in s:
                x = s[key]
                if "error" in x:
                    print(f"  {label:48s} failed: {x['error']}")
                    continue
                print(f"  {label:48s} import {fmt_t(x['import_s'])}, sampled "
                      f"{fmt_t(x['first_sampled_s'])}, continuous {fmt_t(x['first_continuous_s'])}"
                      f", total {fmt_t(x['total_s'])} (process {fmt_t(x['process_wall_s'])})")
    if info["cache_dir_start"] != info["cache_dir_end"]:
        print("\nWARNING: the package sources changed during the run (cache key "
              f"{Path(info['cache_dir_start']).name} -> {Path(info['cache_dir_end']).name}); "
              "the timed runs use the sources imported at the start"
              + ("; the start-up numbers may belong to other sources" if "startup" in out
                 else ""))
    print(f"\ntotal benchmark time {info['total_s']:.0f} s")

    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1, default=float))
        print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
