"""The compiled closed loop: right-hand side, RK stages, and the two run loops.

State vector of one run (``n = 4 + nc + NQ``)::

    x[0:4]          plant: q1, q2, dq1, dq2
    x[4:4+nc]       controller state (super-twisting z, adaptive weights θ, ...)
    x[4+nc:]        running integrals of the indices along the solution (`QUAD`),
                    so that the "dense" indices are exact to the solver's order;
                    they are excluded from step-size control

Each run writes rows of `COLUMNS` (then its controller state) at its output times,
and a vector of statistics (`STATS`). A batch is a loop over runs in one compiled
call (threaded with ``prange``); a single run is a batch of one.

The run entry points allocate one work array per run and hand it to a loop compiled
without reference counting (`smcarm._jit`), where handing arrays between kernels
costs nothing. Vectors travel as (array, offset) pairs; the RK stages live in one
flat array, stage s at ``K[s*n:(s+1)*n]``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from smcarm._jit import kernel, offset
from smcarm.control.dispatch import controller_output, controller_step
from smcarm.control.references import reference
from smcarm.model.disturbance import disturbance_torque
from smcarm.model.dynamics import forward_dynamics
from smcarm.model.friction import friction_torque

COLUMNS = ("t", "q1", "q2", "dq1", "dq2", "qd1", "qd2", "dqd1", "dqd2", "tau1", "tau2",
           "fhat1", "fhat2", "f1", "f2", "s1", "s2")
QUAD = ("IAE1", "IAE2", "ITAE1", "ITAE2", "ISE1", "ISE2", "ITSE1", "ITSE2",
        "work1", "work2", "effort1", "effort2")
NCOL = len(COLUMNS)
NQ = len(QUAD)

STATS = ("status", "t_status", "joint", "steps", "rejected", "evaluations", "h_min", "t_h_min",
         "collapsed_steps", "t_first_collapse", "stiff_component", "rows")
(S_STATUS, S_T_STATUS, S_JOINT, S_STEPS, S_REJECTED, S_EVALS, S_H_MIN, S_T_H_MIN,
 S_COLLAPSED, S_T_COLLAPSE, S_STIFF, S_ROWS) = range(len(STATS))

XC, ZERO = offset(4), offset(0)  # where the controller state starts in x; a first index

#: Run status codes.
OK, DIVERGED, STEP_BUDGET, STEP_TOO_SMALL = 0, 1, 2, 3

SAFETY, MIN_FACTOR, MAX_FACTOR = 0.9, 0.2, 10.0  # scipy's RK45 step control


@kernel(inline="always")
def plant_acceleration(t, q1, q2, dq1, dq2, tau1, tau2, pp, fp, dp):
    """ddq of the plant under the applied torque, its friction and disturbance."""
    f1, f2 = friction_torque(fp, dq1, dq2)
    d1, d2 = disturbance_torque(dp, t)
    return forward_dynamics(pp, q1, q2, dq1, dq2, tau1 + d1 - f1, tau2 + d2 - f2)


@kernel
def index_integrands(t, q1, q2, dq1, dq2, ref, tau1, tau2):
    """The integrands of `QUAD`: |e|, t|e|, e², t e², tau dq, tau² per joint."""
    e1, e2 = q1 - ref[0], q2 - ref[1]
    return (abs(e1), abs(e2), t * abs(e1), t * abs(e2), e1 * e1, e2 * e2,
            t * e1 * e1, t * e2 * e2, tau1 * dq1, tau2 * dq2, tau1 * tau1, tau2 * tau2)


@kernel(inline="always")
def rhs(t, ref, x, dx, o, nc, held, th1, th2, pp, fp, dp, code, cp, rp):
    """dx[o:o+n] = d/dt of the closed loop at x; ``ref`` is the reference at ``t`` (the
    caller keeps it, since RK stages share times). With ``held`` the torque is
    (th1, th2), held by a sampled-data controller; the controller state then does
    not move and its entries of dx are left as they are."""
    q1, q2, dq1, dq2 = x[0], x[1], x[2], x[3]
    if held:
        tau1, tau2 = th1, th2
    else:
        out = controller_step(code, cp, t, q1, q2, dq1, dq2, ref, x, XC, dx, o + XC)
        tau1, tau2 = out[0], out[1]
    ddq1, ddq2 = plant_acceleration(t, q1, q2, dq1, dq2, tau1, tau2, pp, fp, dp)
    dx[o], dx[o + 1], dx[o + 2], dx[o + 3] = dq1, dq2, ddq1, ddq2
    w = index_integrands(t, q1, q2, dq1, dq2, ref, tau1, tau2)
    k = o + 4 + nc
    for i in range(NQ):
        dx[k + i] = w[i]


@kernel(inline="always")
def reference_at(rp, t, t_ref, ref):
    """(t, reference at t), reusing ``ref`` when it was computed at t_ref = t: RK
    stages, sample times and step ends often share a time."""
    if t != t_ref:
        return t, reference(rp, t)
    return t_ref, ref


@kernel(inline="always")
def stage_time(c, t, t_end, h):
    """t + c h, and exactly t_end for c = 1: a step's last stage then falls on the
    next step's first time, and the reference computed there is reused."""
    return t_end if c == 1.0 else t + c * h


@kernel(inline="always")
def rk_stages(A, C, t, t_end, ref, x, h, K, xs, nc, held, th1, th2, pp, fp, dp, code, cp, rp):
    """Fill stages 1 .. len(C)-1 of the flat ``K`` given stage 0 = f(t, x) and the
    reference ``ref`` at ``t``: the generic explicit RK step of length h, ending at
    t_end (see `stage_time`). Returns the last stage's time and reference, which the
    caller reuses when its next evaluation falls on that time."""
    n = x.shape[0]
    # the right-hand side reads only the plant state and a moving controller state:
    # the index integrals (and a held controller state) are combined once, at the end
    m = 4 if held else 4 + nc
    t_ref = t
    for s in range(1, C.shape[0]):
        t_ref, ref = reference_at(rp, stage_time(C[s], t, t_end, h), t_ref, ref)
        for i in range(m):
            acc = 0.0
            for j in range(s):
                acc += A[s, j] * K[j * n + i]
            xs[i] = x[i] + h * acc
        rhs(t_ref, ref, xs, K, s * n, nc, held, th1, th2, pp, fp, dp, code, cp, rp)
    return t_ref, ref


@kernel(inline="always")
def held_stage(t, t_ref, ref, q1, q2, v1, v2, b, tau1, tau2, pp, fp, dp, rp, acc):
    """One stage of `held_step4` at time t and state (q1, q2, v1, v2): returns its
    derivative (v1, v2, ddq1, ddq2) and the stage's (time, reference), and adds b
    times its index integrands to ``acc``."""
    t_ref, ref = reference_at(rp, t, t_ref, ref)
    a1, a2 = plant_acceleration(t, q1, q2, v1, v2, tau1, tau2, pp, fp, dp)
    w = index_integrands(t, q1, q2, v1, v2, ref, tau1, tau2)
    for i in range(NQ):
        acc[i] += b * w[i]
    return (v1, v2, a1, a2), t_ref, ref


@kernel(inline="always")
def held_step4(t, t_end, ref, t_ref, x, h, nc, C, A, B, tau1, tau2, pp, fp, dp, rp, acc):
    """One step of a 4-stage explicit tableau with the torque held, for the sampled
    loop: `rk_stages` and `advance` unrolled, each stage's plant derivative kept in
    registers and the index integrands summed as they come (``acc``, NQ entries).
    The same operations in the same order as the generic step, so the same numbers,
    in about half the time. Returns the last stage's (time, reference)."""
    q1, q2, v1, v2 = x[0], x[1], x[2], x[3]
    for i in range(NQ):
        acc[i] = 0.0
    k0, t_ref, ref = held_stage(t, t_ref, ref, q1, q2, v1, v2, B[0],
                                tau1, tau2, pp, fp, dp, rp, acc)
    a = A[1, 0]
    k1, t_ref, ref = held_stage(stage_time(C[1], t, t_end, h), t_ref, ref,
                                q1 + h * (0.0 + a * k0[0]), q2 + h * (0.0 + a * k0[1]),
                                v1 + h * (0.0 + a * k0[2]), v2 + h * (0.0 + a * k0[3]),
                                B[1], tau1, tau2, pp, fp, dp, rp, acc)
    a, b = A[2, 0], A[2, 1]
    k2, t_ref, ref = held_stage(stage_time(C[2], t, t_end, h), t_ref, ref,
                                q1 + h * (0.0 + a * k0[0] + b * k1[0]),
                                q2 + h * (0.0 + a * k0[1] + b * k1[1]),
                                v1 + h * (0.0 + a * k0[2] + b * k1[2]),
                                v2 + h * (0.0 + a * k0[3] + b * k1[3]),
                                B[2], tau1, tau2, pp, fp, dp, rp, acc)
    a, b, c = A[3, 0], A[3, 1], A[3, 2]
    k3, t_ref, ref = held_stage(stage_time(C[3], t, t_end, h), t_ref, ref,
                                q1 + h * (0.0 + a * k0[0] + b * k1[0] + c * k2[0]),
                                q2 + h * (0.0 + a * k0[1] + b * k1[1] + c * k2[1]),
                                v1 + h * (0.0 + a * k0[2] + b * k1[2] + c * k2[2]),
                                v2 + h * (0.0 + a * k0[3] + b * k1[3] + c * k2[3]),
                                B[3], tau1, tau2, pp, fp, dp, rp, acc)
    for i in range(4):
        x[i] += h * (0.0 + B[0] * k0[i] + B[1] * k1[i] + B[2] * k2[i] + B[3] * k3[i])
    k = 4 + nc
    for i in range(NQ):
        x[k + i] += h * acc[i]
    return t_ref, ref


@kernel
def record(out, r, t, x, nc, code, cp, rp, fp):
    """Write output row ``r``: state, reference, the applied torque and diagnostics."""
    q1, q2, dq1, dq2 = x[0], x[1], x[2], x[3]
    ref = reference(rp, t)
    u = controller_output(code, cp, t, q1, q2, dq1, dq2, ref, x, XC)
    record_held(out, r, t, x, nc, ref, u, fp)


@kernel
def record_held(out, r, t, x, nc, ref, u, fp):
    f1, f2 = friction_torque(fp, x[2], x[3])
    out[r, 0] = t
    for i in range(4):
        out[r, 1 + i] = x[i]
        out[r, 5 + i] = ref[i]
    for i in range(6):
        out[r, 9 + i if i < 4 else 11 + i] = u[i]
    out[r, 13], out[r, 14] = f1, f2
    for i in range(NQ):
        out[r, NCOL + i] = x[4 + nc + i]
    for i in range(nc):
        out[r, NCOL + NQ + i] = x[4 + i]


@kernel
def check_state(x, nc, q_max, dq_max):
    """0 if the state is finite and inside its bounds, else the offending joint
    (1 or 2), or 3 for a non-finite controller state."""
    for j in range(2):
        if not (abs(x[j]) <= q_max) or not (abs(x[2 + j]) <= dq_max):
            return j + 1
    for i in range(nc):
        if not math.isfinite(x[4 + i]):
            return 3
    return 0


@kernel
def _split_continuous(work, n, ns, m):
    k = (ns + 4) * n
    return (work[:n], work[n:2 * n], work[2 * n:3 * n], work[3 * n:k], work[k:k + m],
            work[k + m:k + m + ns + 1])


@kernel
def _split_sampled(work, n, ns, nc):
    k = (ns + 2) * n
    return work[:n], work[n:2 * n], work[2 * n:k], work[k:k + max(nc, 1)]


@kernel(inline="always")
def combine(w, count, K, n, lo, hi, out):
    """out[i] = sum_{j < count} w[j] K[j*n + i] for lo <= i < hi: a stage sum, added in
    the order of j for each i. Looped j-outer over views indexed from 0, so that the
    inner loop runs over contiguous memory with no negative-index handling and the
    compiler vectorises it (views cost nothing without reference counting)."""
    dst = out[lo:hi]
    for i in range(dst.shape[0]):
        dst[i] = 0.0
    for j in range(count):
        wj = w[j]
        src = K[j * n + lo:j * n + hi]
        for i in range(dst.shape[0]):
            dst[i] += wj * src[i]


@kernel(inline="always")
def advance(x, K, B, ns, n, h, lo, hi):
    """x[i] += h sum_j B[j] K[j*n + i] for lo <= i < hi, summed in the order of j."""
    for i in range(lo, hi):
        acc = 0.0
        for j in range(ns):
            acc += B[j] * K[j * n + i]
        x[i] += h * acc


@kernel
def _norm(v, m):
    acc = 0.0
    for i in range(m):
        acc += v[i] * v[i]
    return math.sqrt(acc / m)


@njit(cache=True, error_model="numpy", nogil=True)
def run_continuous(x0, nc, t_eval, rtol, atol, max_step, first_step, max_steps,
                   q_max, dq_max, collapse_h, pp, fp, dp, code, cp, rp, C, A, B, E, P,
                   out, stats):
    """Adaptive Dormand–Prince 5(4) with scipy's RK45 step control and dense output."""
    n = x0.shape[0]
    work = np.zeros((B.shape[0] + 4) * n + 4 + nc + B.shape[0] + 1)
    work[:n] = x0
    continuous_loop(work, n, nc, t_eval, rtol, atol, max_step, first_step, max_steps,
                    q_max, dq_max, collapse_h, pp, fp, dp, code, cp, rp, C, A, B, E, P,
                    out, stats)


@kernel(nogil=True)
def continuous_loop(work, n, nc, t_eval, rtol, atol, max_step, first_step, max_steps,
                    q_max, dq_max, collapse_h, pp, fp, dp, code, cp, rp, C, A, B, E, P,
                    out, stats):
    """`run_continuous` on the preallocated ``work``: x (starting as x0), xs, xn,
    K (len(B) + 1 stages), scaled errors, dense-output weights. Compiled without
    reference counting, which the allocation above needs and the loop does not."""
    m = 4 + nc  # components under error control
    ns = B.shape[0]
    x, xs, xn, K, scaled, weights = _split_continuous(work, n, ns, m)
    t_end = t_eval[-1]
    t = t_eval[0]
    for i in range(stats.shape[0]):
        stats[i] = 0.0
    stats[S_H_MIN] = math.inf
    stats[S_T_COLLAPSE] = math.nan
    stats[S_STIFF] = -1.0
    ref = reference(rp, t)
    rhs(t, ref, x, K, 0, nc, False, 0.0, 0.0, pp, fp, dp, code, cp, rp)
    evals = 1
    record(out, ZERO, t, x, nc, code, cp, rp, fp)
    k_out = ZERO + 1
    # initial step as scipy's select_initial_step (error order 4)
    if first_step > 0.0:
        h = first_step
    else:
        for i in range(m):
            scaled[i] = x[i] / (atol + abs(x[i]) * rtol)
        d0 = _norm(scaled, m)
        for i in range(m):
            scaled[i] = K[i] / (atol + abs(x[i]) * rtol)
        d1 = _norm(scaled, m)
        h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
        h0 = min(h0, t_end - t)
        for i in range(n):
            xs[i] = x[i] + h0 * K[i]
        rhs(t + h0, reference(rp, t + h0), xs, K, n, nc, False, 0.0, 0.0, pp, fp, dp, code, cp, rp)
        evals += 1
        for i in range(m):
            scaled[i] = (K[n + i] - K[i]) / (atol + abs(x[i]) * rtol)
        d2 = _norm(scaled, m) / h0
        if d1 <= 1e-15 and d2 <= 1e-15:
            h1 = max(1e-6, h0 * 1e-3)
        else:
            h1 = (0.01 / max(d1, d2)) ** 0.2
        h = min(100.0 * h0, h1, t_end - t, max_step)
    status = OK
    steps = 0
    rejected = 0
    while t < t_end:
        if steps >= max_steps:
            status = STEP_BUDGET
            break
        min_step = 10.0 * (np.nextafter(t, math.inf) - t)
        if h > max_step:
            h = max_step
        elif h < min_step:
            h = min_step
        step_rejected = False
        accepted = False
        while not accepted:
            if h < min_step:
                status = STEP_TOO_SMALL
                break
            t_new = t + h
            if t_new > t_end:
                t_new = t_end
            hh = t_new - t
            t_last, ref_last = rk_stages(A, C, t, t + hh, ref, x, hh, K, xs, nc, False,
                                         0.0, 0.0, pp, fp, dp, code, cp, rp)
            combine(B, ns, K, n, 0, n, xn)
            for i in range(n):
                xn[i] = x[i] + hh * xn[i]
            _, ref_new = reference_at(rp, t_new, t_last, ref_last)
            rhs(t_new, ref_new, xn, K, ns * n, nc, False, 0.0, 0.0, pp, fp, dp, code, cp, rp)
            evals += ns
            worst = 0
            wmax = -1.0
            combine(E, ns + 1, K, n, 0, m, scaled)
            for i in range(m):
                scaled[i] = hh * scaled[i] / (atol + max(abs(x[i]), abs(xn[i])) * rtol)
                if abs(scaled[i]) > wmax:
                    wmax = abs(scaled[i])
                    worst = i
            err = _norm(scaled, m)
            if err < 1.0:
                if err == 0.0:
                    factor = MAX_FACTOR
                else:
                    factor = min(MAX_FACTOR, SAFETY * err ** -0.2)
                if step_rejected:
                    factor = min(1.0, factor)
                accepted = True
                # dense output at every output time in (t, t_new]
                while k_out < t_eval.shape[0] and t_eval[k_out] <= t_new:
                    # x(t + theta h) = x + h sum_j b_j(theta) K_j, b_j = sum_c P[j, c] theta^(c+1)
                    theta = (t_eval[k_out] - t) / hh
                    for j in range(ns + 1):
                        acc = 0.0
                        pw = theta
                        for c in range(P.shape[1]):
                            acc += P[j, c] * pw
                            pw *= theta
                        weights[j] = acc
                    combine(weights, ns + 1, K, n, 0, n, xs)
                    for i in range(n):
                        xs[i] = x[i] + hh * xs[i]
                    record(out, k_out, t_eval[k_out], xs, nc, code, cp, rp, fp)
                    k_out += 1
                if hh < stats[S_H_MIN] and t_new < t_end:
                    stats[S_H_MIN] = hh
                    stats[S_T_H_MIN] = t
                    stats[S_STIFF] = worst
                if hh < collapse_h and t_new < t_end:
                    if stats[S_COLLAPSED] == 0.0:
                        stats[S_T_COLLAPSE] = t
                    stats[S_COLLAPSED] += 1.0
                t = t_new
                ref = ref_new
                for i in range(n):
                    x[i] = xn[i]
                    K[i] = K[ns * n + i]
                h = hh * factor
                steps += 1
            else:
                h = hh * max(MIN_FACTOR, SAFETY * err ** -0.2)
                step_rejected = True
                rejected += 1
        if status != OK:
            break
        joint = check_state(x, nc, q_max, dq_max)
        if joint:
            status = DIVERGED
            stats[S_JOINT] = joint
            break
    stats[S_STATUS] = status
    stats[S_T_STATUS] = t
    stats[S_STEPS] = steps
    stats[S_REJECTED] = rejected
    stats[S_EVALS] = evals
    stats[S_ROWS] = k_out


@njit(cache=True, error_model="numpy", nogil=True)
def run_sampled(x0, nc, t_end, period, substeps, output_every, q_max, dq_max,
                pp, fp, dp, code, cp, rp, noise, C, A, B, unrolled, out, stats):
    """Sampled-data loop: the controller runs every ``period`` with zero-order hold
    and advances its own state by forward Euler, as a discrete-time implementation
    does; the plant is integrated between samples by ``substeps`` fixed RK steps.

    ``noise`` = (std of q, std of dq, seed): white Gaussian measurement noise on what
    the controller sees, drawn from a generator seeded per run (so a run repeats
    exactly, in a batch too: one run never changes thread)."""
    n = x0.shape[0]
    work = np.zeros((B.shape[0] + 2) * n + max(nc, 1))
    work[:n] = x0
    sampled_loop(work, n, nc, t_end, period, substeps, output_every, q_max, dq_max,
                 pp, fp, dp, code, cp, rp, noise, C, A, B, unrolled, out, stats)


@kernel(nogil=True)
def sampled_loop(work, n, nc, t_end, period, substeps, output_every, q_max, dq_max,
                 pp, fp, dp, code, cp, rp, noise, C, A, B, unrolled, out, stats):
    """`run_sampled` on the preallocated ``work``: x (starting as x0), xs, K (len(B)
    stages), the controller-state derivative. Compiled without reference counting,
    which the allocation needs and the loop does not. ``unrolled`` (for a 4-stage
    tableau) takes `held_step4`, which gives the generic step's numbers faster."""
    ns = B.shape[0]
    x, xs, K, dxc = _split_sampled(work, n, ns, nc)
    for i in range(stats.shape[0]):
        stats[i] = 0.0
    stats[S_H_MIN] = period / substeps
    stats[S_T_COLLAPSE] = math.nan
    stats[S_STIFF] = -1.0
    samples = int(round(t_end / period))
    h = period / substeps
    noisy = noise[0] > 0.0 or noise[1] > 0.0
    if noisy:
        np.random.seed(int(noise[2]))
    k_out = ZERO
    evals = 0
    status = OK
    t = 0.0
    t_ref = 0.0
    ref = reference(rp, 0.0)  # the reference last evaluated, at t_ref
    for k in range(samples + 1):
        t = k * period
        q1, q2, dq1, dq2 = x[0], x[1], x[2], x[3]
        if noisy:
            q1 += noise[0] * np.random.standard_normal()
            q2 += noise[0] * np.random.standard_normal()
            dq1 += noise[1] * np.random.standard_normal()
            dq2 += noise[1] * np.random.standard_normal()
        t_ref, ref = reference_at(rp, t, t_ref, ref)
        u = controller_step(code, cp, t, q1, q2, dq1, dq2, ref, x, XC, dxc, ZERO)
        if k % output_every == 0 and k_out < out.shape[0]:
            record_held(out, k_out, t, x, nc, ref, u, fp)
            k_out += 1
        if k == samples:
            break
        for sub in range(substeps):
            ts = t + sub * h
            te = (k + 1) * period if sub == substeps - 1 else t + (sub + 1) * h
            if unrolled:
                t_ref, ref = held_step4(ts, te, ref, t_ref, x, h, nc, C, A, B, u[0], u[1],
                                        pp, fp, dp, rp, xs)
            else:
                t_ref, ref = reference_at(rp, ts, t_ref, ref)
                rhs(ts, ref, x, K, 0, nc, True, u[0], u[1], pp, fp, dp, code, cp, rp)
                t_ref, ref = rk_stages(A, C, ts, te, ref, x, h, K, xs, nc, True, u[0], u[1],
                                       pp, fp, dp, code, cp, rp)
                advance(x, K, B, ns, n, h, 0, 4)
                advance(x, K, B, ns, n, h, 4 + nc, n)  # the controller state moves below
            evals += ns
        for i in range(nc):
            x[4 + i] += period * dxc[i]
        joint = check_state(x, nc, q_max, dq_max)
        if joint:
            status = DIVERGED
            stats[S_JOINT] = joint
            t = (k + 1) * period
            break
    stats[S_STATUS] = status
    stats[S_T_STATUS] = t
    stats[S_STEPS] = evals // ns
    stats[S_EVALS] = evals
    stats[S_ROWS] = k_out


@njit(cache=True, error_model="numpy", parallel=True, nogil=True)
def batch_continuous(x0, nc, t_eval, rtol, atol, max_step, first_step, max_steps,
                     q_max, dq_max, collapse_h, pp, fp, dp, code, cp, rp, C, A, B, E, P,
                     out, stats):
    """`run_continuous` over the leading (batch) axis of every per-run array."""
    for b in prange(x0.shape[0]):
        run_continuous(x0[b], nc, t_eval, rtol, atol, max_step, first_step, max_steps,
                       q_max, dq_max, collapse_h, pp[b], fp[b], dp[b], code, cp[b], rp[b],
                       C, A, B, E, P, out[b], stats[b])


@njit(cache=True, error_model="numpy", parallel=True, nogil=True)
def batch_sampled(x0, nc, t_end, period, substeps, output_every, q_max, dq_max,
                  pp, fp, dp, code, cp, rp, noise, C, A, B, unrolled, out, stats):
    """`run_sampled` over the leading (batch) axis of every per-run array."""
    for b in prange(x0.shape[0]):
        run_sampled(x0[b], nc, t_end, period, substeps, output_every, q_max, dq_max,
                    pp[b], fp[b], dp[b], code, cp[b], rp[b], noise[b], C, A, B, unrolled, out[b],
                    stats[b])
