"""The compiled closed loop for n joints: right-hand side, RK stages, the two run loops.

State vector of one run, laid out by `state_layout` (``size = 2n + nc + NQ n``)::

    x[0:n]            q
    x[n:2n]           dq
    x[2n:2n+nc]       controller state (super-twisting z, adaptive weights θ, ...)
    x[2n+nc:]         running integrals of the indices along the solution, kind-major
                      (`QUAD` kind k of joint j at k n + j), so that the "dense"
                      indices are exact to the solver's order; excluded from step-size
                      control
    then, with motors  the drive's state (`layout.DRIVE_STATE`, n each): armature
                      currents, supply and copper integrals, and what the drive holds
                      (`smcarm.simulation.drive`; sampled loop only)

Each run writes rows laid out by `row_layout` (t, then q, dq, q_d, dq_d, tau, F̂, F,
s with n columns each, then the integrals, then the controller state) at its output
times, and a vector of statistics (`STATS`). A batch is a loop over runs in one
compiled call (threaded with ``prange``); a single run is a batch of one.

The run entry points allocate one work array per run and hand it to a loop compiled
without reference counting (`smcarm._jit`), where views of it cost nothing: every
joint vector is a view (``q = x[0:n]``), the RK stages live in one flat array,
stage s at ``K[s*m:(s+1)*m]``.
"""

from __future__ import annotations

import math
import threading

import numpy as np
from numba import njit, prange

from smcarm._jit import kernel
from smcarm.control.dispatch import controller_step
from smcarm.control.references import reference
from smcarm.model import arm_dynamics
from smcarm.model import two_link
from smcarm.model.disturbance import joint_disturbance
from smcarm.model.friction import friction_torque, joint_friction
from smcarm.simulation import drive, rk, sensors
from smcarm._packing import at, block, joint_at, starts, total
from smcarm.simulation.rk import stage_time
from smcarm.simulation.sample import advance, reference_at, sample, seed
from smcarm.simulation.layout import (NQ, NS, QUAD, ROW_AT, ROW_END, SIGNALS, STATE_AT,  # noqa: F401
                                      row_layout, row_size, state_layout, state_size)

#: Where the state's blocks and the row's columns start (`layout.STATE`, `layout.ROW`):
#: (a, c, b) triples, entry a n + c nc + b (`smcarm._packing.at`), constants of the compiled code.
X_Q, X_DQ, X_Z, X_INTS, X_DRIVE = (STATE_AT[name] for name in
                                   ("q", "dq", "controller", "integrals", "drive"))
(COL_T, COL_Q, COL_DQ, COL_QD, COL_DQD, COL_TAU, COL_FHAT, COL_FRICTION, COL_S, COL_INTS,
 COL_Z) = (ROW_AT[name] for name in ("t", *SIGNALS, "integrals", "controller"))

STATS = ("status", "t_status", "joint", "steps", "rejected", "evaluations", "h_min", "t_h_min",
         "collapsed_steps", "t_first_collapse", "stiff_component", "rows")
(S_STATUS, S_T_STATUS, S_JOINT, S_STEPS, S_REJECTED, S_EVALS, S_H_MIN, S_T_H_MIN,
 S_COLLAPSED, S_T_COLLAPSE, S_STIFF, S_ROWS) = range(len(STATS))

#: Run status codes.
OK, DIVERGED, STEP_BUDGET, STEP_TOO_SMALL, BAD_CONTROLLER = 0, 1, 2, 3, 4

SAFETY, MIN_FACTOR, MAX_FACTOR = 0.9, 0.2, 10.0  # scipy's RK45 step control

#: The packs the run entry points take (`run_continuous`, `run_sampled`, their batches),
#: each a tuple in the order named here: the adaptive solver's settings, the sampled
#: loop's, the plant (the arm's model, friction, disturbance; the sampled loop adds the
#: drive, `drive.OFF` for none), the controller (its code, gains, the reference; the
#: sampled loop adds the measurement pack, `sensors.measurement_pack`) and the tableau.
SOLVER = ("t_eval", "rtol", "atol", "max_step", "first_step", "max_steps", "q_max", "dq_max",
          "collapse_h")
SAMPLED = ("t_end", "period", "substeps", "output_every", "q_max", "dq_max", "two_link_fast")
PLANT = ("pp", "fp", "dp")
SAMPLED_PLANT = PLANT + ("dv",)
CONTROL = ("code", "cp", "rp")
SAMPLED_CONTROL = CONTROL + ("noise",)
TABLEAU = ("C", "A", "B", "E", "P")
FIXED_TABLEAU = ("C", "A", "B")

#: The sampled loop's motor scratch, n entries per unit: the motors' torque at the
#: joints, the net joint torque, the supply and copper integrands, and the RK state
#: (q, dq, currents) of `held_step_motors`.
MOTOR_WORK = (("motor_torque", 1), ("joint_torque", 1), ("energy_rates", 2), ("state", 3))
W_EM, W_TQ, W_EACC, W_STATE, W_END = starts(MOTOR_WORK).values()
MOTOR_WORK_SIZE = W_END[0]  # per joint


@kernel(inline="always")
def _motor_work(dw, n):
    return (dw[joint_at(W_EM, n):joint_at(W_TQ, n)], dw[joint_at(W_TQ, n):joint_at(W_EACC, n)],
            dw[joint_at(W_EACC, n):joint_at(W_STATE, n)], dw[joint_at(W_STATE, n):joint_at(W_END, n)])


#: The per-run scratch, in order: the reference (3n), the controller's output u (3n:
#: tau, F̂, s), the measured q and dq (n each), the net torque (n), the controller
#: state's derivative (max(nc, 1)), the index integrands' sums (NQ n), the controller's
#: work and the arm's (`scratch_sizes`).
SCRATCH = ("ref", "u", "mq", "mdq", "net", "dz", "acc", "cw", "aw")
SW_REF, SW_U, SW_MQ, SW_MDQ, SW_NET, SW_DZ, SW_ACC, SW_CW, SW_AW = range(len(SCRATCH))
#: The adaptive solver's work array: x, the stage state, the new state, the stages
#: (len(B) + 1), the scaled errors (2n + nc), the dense-output weights, the scratch.
CONTINUOUS_WORK = ("x", "xs", "xn", "K", "scaled", "weights", "scratch")
WC_X, WC_XS, WC_XN, WC_K, WC_SCALED, WC_WEIGHTS, WC_SCRATCH = range(len(CONTINUOUS_WORK))
#: The sampled loop's: x, the stage state and the stages of the plant's m entries, the
#: scratch, the measurement chain's state, the motors' scratch (`MOTOR_WORK`).
SAMPLED_WORK = ("x", "xs", "K", "scratch", "chain", "motor")
WS_X, WS_XS, WS_K, WS_SCRATCH, WS_CHAIN, WS_MOTOR = range(len(SAMPLED_WORK))


@kernel(inline="always")
def scratch_sizes(n, nc):
    """The size of each `SCRATCH` block, in its order."""
    aw = arm_dynamics.work_size_k(n)
    return (3 * n, 3 * n, n, n, n, max(nc, 1), NQ * n, 4 * n + n * n + aw, aw)


@kernel(inline="always")
def _scratch(sw, n, nc):
    """The views of the scratch, in `SCRATCH`'s order."""
    s = scratch_sizes(n, nc)
    return (block(sw, s, SW_REF), block(sw, s, SW_U), block(sw, s, SW_MQ), block(sw, s, SW_MDQ),
            block(sw, s, SW_NET), block(sw, s, SW_DZ), block(sw, s, SW_ACC), block(sw, s, SW_CW),
            block(sw, s, SW_AW))


@kernel(inline="always")
def continuous_sizes(size, n, nc, ns):
    """The size of each `CONTINUOUS_WORK` block (``ns`` the tableau's stages)."""
    return (size, size, size, (ns + 1) * size, at(X_INTS, n, nc), ns + 1, scratch_size_k(n, nc))


@kernel(inline="always")
def sampled_sizes(size, n, nc, ns, motors, noise):
    """The size of each `SAMPLED_WORK` block (``ns`` the tableau's stages)."""
    m = 3 * n if motors else 2 * n
    return (size, m, ns * m, scratch_size_k(n, nc), sensors.work_size_k(noise),
            MOTOR_WORK_SIZE * n)


@kernel(inline="always")
def plant_acceleration(t, q, dq, tau, pp, fp, dp, ddq, net, aw):
    """ddq of the plant under the applied torque tau, its friction and disturbance
    (``net`` is scratch of n)."""
    n = q.shape[0]
    for j in range(n):
        net[j] = tau[j] + joint_disturbance(dp, t, n, j) - joint_friction(fp, n, j, dq[j])
    arm_dynamics.forward_dynamics(pp, q, dq, net, ddq, aw)


@kernel(inline="always")
def add_joint_integrands(t, e, dq, tau, b, acc, n, j):
    """acc += b × the integrands of `QUAD` of joint j of n: |e|, t|e|, e², t e², tau dq,
    tau² (kind-major, kind k at k n + j)."""
    ae = abs(e)
    acc[j] += b * ae
    acc[n + j] += b * (t * ae)
    acc[2 * n + j] += b * (e * e)
    acc[3 * n + j] += b * (t * e * e)
    acc[4 * n + j] += b * (tau * dq)
    acc[5 * n + j] += b * (tau * tau)


@kernel(inline="always")
def add_integrands(t, q, dq, ref, tau, b, acc):
    """acc += b × the integrands of `QUAD` of every joint."""
    n = q.shape[0]
    for j in range(n):
        add_joint_integrands(t, q[j] - ref[j], dq[j], tau[j], b, acc, n, j)


@kernel(inline="always")
def rhs(t, x, dx, n, nc, pp, fp, dp, code, cp, sw):
    """dx = d/dt of the whole closed loop at x (controller in the loop, continuous
    mode); the reference at t must be in the scratch ``sw`` already. Returns False
    for an unknown controller code."""
    ref, u, mq, mdq, net, dz, acc, cw, aw = _scratch(sw, n, nc)
    q, dq = x[at(X_Q, n, nc):at(X_DQ, n, nc)], x[at(X_DQ, n, nc):at(X_Z, n, nc)]
    oz = at(X_Z, n, nc)
    known = controller_step(code, cp, t, q, dq, ref, x[oz:oz + nc], dx[oz:oz + nc], u, cw)
    tau = u[0:n]
    for j in range(n):
        dx[j] = dq[j]
    plant_acceleration(t, q, dq, tau, arm_dynamics.plant_at(pp, t), fp, dp, dx[n:2 * n], net,
                       aw)
    oi = at(X_INTS, n, nc)
    ints = dx[oi:oi + NQ * n]
    for i in range(NQ * n):
        ints[i] = 0.0
    add_integrands(t, q, dq, ref, tau, 1.0, ints)
    return known


@kernel(inline="always")
def held_plant(ctx, t, t_ref, xs, k, b):
    """The right-hand side of `held_step` (`rk.stages`' f): k = (dq, ddq) at
    xs = (q, dq) under the held torque, and b × the index integrands into ``acc``."""
    tau, mp, fp, dp, rp, ref, net, acc, aw = ctx
    n = tau.shape[0]
    t_ref = reference_at(rp, t, t_ref, ref)
    q, v = xs[0:n], xs[n:2 * n]
    for j in range(n):
        k[j] = v[j]
    plant_acceleration(t, q, v, tau, mp, fp, dp, k[n:2 * n], net, aw)
    add_integrands(t, q, v, ref, tau, b, acc)
    return t_ref


@kernel(inline="always")
def held_step(span, t_ref, x, nc, tableau, tau, plant, rp, work):
    """One explicit RK step of length h of the plant with the torque held (sampled
    loop): the stages cover the plant's 2n entries only, and the index integrands
    are summed with the weights as they come (into ``acc``). ``ref`` holds the
    reference at ``t_ref``; returns the time of the reference it holds after. The
    plant is the one in force at the step's start (a payload event on the step grid
    changes the plant between steps). ``span`` = (t, t_end, h), ``plant`` as
    `SAMPLED_PLANT`, ``work`` = (K, xs, ref, net, acc, aw) the loop's arrays."""
    h = span[2]
    pp, fp, dp = plant[0], plant[1], plant[2]
    K, xs, ref, net, acc, aw = work
    n = net.shape[0]
    mp = arm_dynamics.plant_at(pp, span[0])
    for i in range(NQ * n):
        acc[i] = 0.0
    t_ref = rk.step(held_plant, (tau, mp, fp, dp, rp, ref, net, acc, aw), tableau, span, x, 2 * n,
                    K, xs, t_ref)
    oi = at(X_INTS, n, nc)
    for i in range(NQ * n):
        x[oi + i] += h * acc[i]
    return t_ref


@kernel(inline="always")
def held_motors(ctx, t, t_ref, xs, k, b):
    """The right-hand side of `held_step_motors`: k = (dq, ddq, di/dt) at
    xs = (q, dq, armature currents) under the drive's held voltage; b × the index
    integrands into ``acc``, × the supply and copper integrands into ``eacc``."""
    dv, ds, mp, fp, dp, rp, ref, net, acc, aw, em, tq, eacc = ctx
    n = net.shape[0]
    t_ref = reference_at(rp, t, t_ref, ref)
    q, v, cur = xs[0:n], xs[n:2 * n], xs[2 * n:3 * n]
    for j in range(n):
        k[j] = v[j]
    drive.joint_torques(dv, cur, v, em, tq)
    plant_acceleration(t, q, v, tq, mp, fp, dp, k[n:2 * n], net, aw)
    drive.add_stage(dv, ds, cur, v, k[2 * n:3 * n], b, eacc)
    add_integrands(t, q, v, ref, em, b, acc)
    return t_ref


@kernel(inline="always")
def held_step_motors(span, t_ref, x, ds, nc, tableau, plant, rp, work, dw):
    """`held_step` with a motor on every joint (`smcarm.simulation.drive`; ``ds`` the
    drive's part of the state): the stages cover q, dq and the armature currents (3n,
    gathered into the scratch ``dw``'s `MOTOR_WORK` "state"), the drive's voltage held;
    the energy integrand is the motors' torque at the joints, and the supply and
    copper integrals are summed beside the indices. Arguments as `held_step`'s."""
    h = span[2]
    pp, fp, dp, dv = plant
    K, xs, ref, net, acc, aw = work
    n = net.shape[0]
    mp = arm_dynamics.plant_at(pp, span[0])
    cur0 = drive.I_CUR * n
    em, tq, eacc, y = _motor_work(dw, n)
    for i in range(NQ * n):
        acc[i] = 0.0
    for i in range(2 * n):
        eacc[i] = 0.0
        y[i] = x[i]
    for i in range(n):
        y[2 * n + i] = ds[cur0 + i]
    t_ref = rk.step(held_motors, (dv, ds, mp, fp, dp, rp, ref, net, acc, aw, em, tq, eacc),
                    tableau, span, y, 3 * n, K, xs, t_ref)
    for i in range(2 * n):
        x[i] = y[i]
    for i in range(n):
        ds[cur0 + i] = y[2 * n + i]
    oi = at(X_INTS, n, nc)
    for i in range(NQ * n):
        x[oi + i] += h * acc[i]
    for i in range(n):
        ds[drive.I_SUPPLY * n + i] += h * eacc[i]
        ds[drive.I_COPPER * n + i] += h * eacc[n + i]
    return t_ref


@kernel(inline="always")
def two_link_stage(t, t_ref, state, tau, plant, rp, ref, b, acc):
    """One stage of `held_step_two_link` at time t and plant ``state`` = (q1, q2, v1, v2):
    returns its derivative's accelerations and the reference's time, and adds b times
    its index integrands to ``acc``."""
    q1, q2, v1, v2 = state
    pp, fp, dp = plant[0], plant[1], plant[2]
    t_ref = reference_at(rp, t, t_ref, ref)
    n1 = tau[0] + joint_disturbance(dp, t, 2, 0) - joint_friction(fp, 2, 0, v1)
    n2 = tau[1] + joint_disturbance(dp, t, 2, 1) - joint_friction(fp, 2, 1, v2)
    a1, a2 = two_link.forward_dynamics(pp[arm_dynamics.HEAD:], q1, q2, v1, v2, n1, n2)
    add_joint_integrands(t, q1 - ref[0], v1, tau[0], b, acc, 2, 0)
    add_joint_integrands(t, q2 - ref[1], v2, tau[1], b, acc, 2, 1)
    return a1, a2, t_ref


@kernel(inline="always")
def held_step_two_link(span, t_ref, x, nc, tableau, tau, plant, rp, ref, acc):
    """`held_step` for the two-link closed form and a 4-stage tableau, with the stage
    derivatives in registers instead of memory: the same operations in the same order,
    so the same numbers (tested: `run.TWO_LINK_FAST_PATH` off runs the generic step).
    The one specialisation of the RK stage loop (`smcarm.simulation.rk`), kept for
    speed: a whole 10-s sampled run of the `physical` scenario at 1 kHz takes 16-25 %
    longer through the generic `held_step` (4.1 against 5.1 ms for SMC, 5.5 against
    6.6 ms for AF-STSMC). Arguments as `held_step`'s."""
    t, t_end, h = span
    C, A, B = tableau
    q1, q2, v1, v2 = x[0], x[1], x[2], x[3]
    for i in range(NQ * 2):
        acc[i] = 0.0
    a01, a02, t_ref = two_link_stage(t, t_ref, (q1, q2, v1, v2), tau, plant, rp, ref, B[0],
                                     acc)
    a = A[1, 0]
    p1, p2 = q1 + h * (0.0 + a * v1), q2 + h * (0.0 + a * v2)
    w1, w2 = v1 + h * (0.0 + a * a01), v2 + h * (0.0 + a * a02)
    a11, a12, t_ref = two_link_stage(stage_time(C[1], t, t_end, h), t_ref, (p1, p2, w1, w2),
                                     tau, plant, rp, ref, B[1], acc)
    a, b = A[2, 0], A[2, 1]
    r1, r2 = q1 + h * (0.0 + a * v1 + b * w1), q2 + h * (0.0 + a * v2 + b * w2)
    y1, y2 = v1 + h * (0.0 + a * a01 + b * a11), v2 + h * (0.0 + a * a02 + b * a12)
    a21, a22, t_ref = two_link_stage(stage_time(C[2], t, t_end, h), t_ref, (r1, r2, y1, y2),
                                     tau, plant, rp, ref, B[2], acc)
    a, b, c = A[3, 0], A[3, 1], A[3, 2]
    s1 = q1 + h * (0.0 + a * v1 + b * w1 + c * y1)
    s2 = q2 + h * (0.0 + a * v2 + b * w2 + c * y2)
    z1 = v1 + h * (0.0 + a * a01 + b * a11 + c * a21)
    z2 = v2 + h * (0.0 + a * a02 + b * a12 + c * a22)
    a31, a32, t_ref = two_link_stage(stage_time(C[3], t, t_end, h), t_ref, (s1, s2, z1, z2),
                                     tau, plant, rp, ref, B[3], acc)
    x[0] = q1 + h * (0.0 + B[0] * v1 + B[1] * w1 + B[2] * y1 + B[3] * z1)
    x[1] = q2 + h * (0.0 + B[0] * v2 + B[1] * w2 + B[2] * y2 + B[3] * z2)
    x[2] = v1 + h * (0.0 + B[0] * a01 + B[1] * a11 + B[2] * a21 + B[3] * a31)
    x[3] = v2 + h * (0.0 + B[0] * a02 + B[1] * a12 + B[2] * a22 + B[3] * a32)
    oi = at(X_INTS, 2, nc)
    for i in range(NQ * 2):
        x[oi + i] += h * acc[i]
    return t_ref


@kernel
def record(out, r, t, x, n, nc, ref, u, fp, f):
    """Write output row ``r`` (`layout.ROW`): state, reference, the applied torque and
    diagnostics (``f`` is scratch of n for the plant's friction). ``ref`` and ``u`` are
    joint-vector triples, (q_d, dq_d, ddq_d) and (tau, F̂, s)."""
    row = out[r]
    row[at(COL_T, n, nc)] = t
    q0, dq0 = at(X_Q, n, nc), at(X_DQ, n, nc)
    friction_torque(fp, x[dq0:dq0 + n], f)
    for j in range(n):
        row[at(COL_Q, n, nc) + j] = x[q0 + j]
        row[at(COL_DQ, n, nc) + j] = x[dq0 + j]
        row[at(COL_QD, n, nc) + j] = ref[j]
        row[at(COL_DQD, n, nc) + j] = ref[n + j]
        row[at(COL_TAU, n, nc) + j] = u[j]
        row[at(COL_FHAT, n, nc) + j] = u[n + j]
        row[at(COL_FRICTION, n, nc) + j] = f[j]
        row[at(COL_S, n, nc) + j] = u[2 * n + j]
    ints, i0 = at(X_INTS, n, nc), at(COL_INTS, n, nc)
    for i in range(NQ * n):
        row[i0 + i] = x[ints + i]
    z, z0 = at(X_Z, n, nc), at(COL_Z, n, nc)
    for i in range(nc):
        row[z0 + i] = x[z + i]


@kernel
def check_state(x, n, nc, q_max, dq_max):
    """0 if the state is finite and inside its bounds, else the offending joint
    (1 … n), or n + 1 for a non-finite controller state."""
    q0, dq0, z = at(X_Q, n, nc), at(X_DQ, n, nc), at(X_Z, n, nc)
    for j in range(n):
        if not (abs(x[q0 + j]) <= q_max) or not (abs(x[dq0 + j]) <= dq_max):
            return j + 1
    for i in range(nc):
        if not math.isfinite(x[z + i]):
            return n + 1
    return 0


@kernel(inline="always")
def closed_loop(ctx, t, t_ref, xs, k, b):
    """The right-hand side of the adaptive solver's stages (`rk.stages`' f): the
    reference at t, then `rhs`."""
    n, nc, pp, fp, dp, code, cp, rp, sw = ctx
    t_ref = reference_at(rp, t, t_ref, _scratch(sw, n, nc)[SW_REF])
    rhs(t, xs, k, n, nc, pp, fp, dp, code, cp, sw)
    return t_ref


@kernel
def _norm(v, m):
    acc = 0.0
    for i in range(m):
        acc += v[i] * v[i]
    return math.sqrt(acc / m)


@njit(cache=True, error_model="numpy", nogil=True)
def run_continuous(x0, dims, solver, plant, control, tableau, out, stats):
    """Adaptive Dormand–Prince 5(4) with scipy's RK45 step control and dense output.
    ``dims`` = (n, nc); the packs as `SOLVER`, `PLANT`, `CONTROL`, `TABLEAU` name them."""
    size = x0.shape[0]
    work = np.zeros(continuous_work_size(size, dims, tableau[2].shape[0]))
    work[:size] = x0
    continuous_loop(work, size, dims, solver, plant, control, tableau, out, stats)


@kernel
def continuous_work_size(size, dims, ns):
    """Entries of `run_continuous`'s work array (``ns`` the tableau's stages)."""
    return total(continuous_sizes(size, dims[0], dims[1], ns))


#: `run_continuous` for one run: the same body run by Python, which allocates the work
#: array and calls `continuous_loop`, so that a first run compiles no entry point above
#: the loop (one would generate machine code for the whole call tree again).
run_continuous_one = run_continuous.py_func


@kernel
def scratch_size_k(n, nc):
    """Entries of the per-run scratch (`SCRATCH`)."""
    return total(scratch_sizes(n, nc))


@kernel(inline="always")
def initial_step(loop, solver, t, state, m, size, t_ref):
    """The first step's length, as scipy's ``select_initial_step`` (error order 4), from
    x and its derivative K[0:size] (``first_step`` > 0: that one); ``loop`` is
    `closed_loop`'s context, ``solver`` as `SOLVER`, ``state`` the solver's arrays
    (`continuous_loop`). Returns (h, t_ref, evaluations made)."""
    t_eval, rtol, atol, max_step, first_step = solver[0], solver[1], solver[2], solver[3], solver[4]
    t_end = t_eval[-1]
    x, xn, K, xs, scaled, weights = state
    if first_step > 0.0:
        return first_step, t_ref, 0
    for i in range(m):
        scaled[i] = x[i] / (atol + abs(x[i]) * rtol)
    d0 = _norm(scaled, m)
    for i in range(m):
        scaled[i] = K[i] / (atol + abs(x[i]) * rtol)
    d1 = _norm(scaled, m)
    h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    h0 = min(h0, t_end - t)
    for i in range(size):
        xs[i] = x[i] + h0 * K[i]
    t_ref = closed_loop(loop, t + h0, t_ref, xs, K[size:2 * size], 0.0)
    for i in range(m):
        scaled[i] = (K[size + i] - K[i]) / (atol + abs(x[i]) * rtol)
    d2 = _norm(scaled, m) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** 0.2
    return min(100.0 * h0, h1, t_end - t, max_step), t_ref, 1


@kernel(inline="always")
def attempt(loop, tableau, t, t_new, hh, state, m, size, tol, t_ref):
    """One try of the step from t to t_new = t + hh (scipy's ``_step_impl`` up to its
    error): the stages (stage 0, K[0:size], is f at (t, x) already), the new state
    ``xn``, its derivative as the last stage (first same as last), and the error
    scaled by atol + rtol max(|x|, |xn|) per entry under control (the first m).
    ``tol`` = (rtol, atol). Returns (its RMS norm, the entry of the largest, t_ref)."""
    n, nc, pp, fp, dp, code, cp, rp, sw = loop
    B, E = tableau[2], tableau[3]
    x, xn, K, xs, scaled, weights = state
    rtol, atol = tol
    ns = B.shape[0]
    t_ref = reference_at(rp, t, t_ref, _scratch(sw, n, nc)[SW_REF])
    t_ref = rk.stages(closed_loop, loop, 1, tableau, (t, t + hh, hh), x, m, size, K, xs, t_ref)
    rk.advance(B, K, size, size, hh, x, xn, xn)
    t_ref = closed_loop(loop, t_new, t_ref, xn, K[ns * size:(ns + 1) * size], 0.0)
    worst = 0
    wmax = -1.0
    rk.combine(E, ns + 1, K, size, 0, m, scaled)
    for i in range(m):
        scaled[i] = hh * scaled[i] / (atol + max(abs(x[i]), abs(xn[i])) * rtol)
        if abs(scaled[i]) > wmax:
            wmax = abs(scaled[i])
            worst = i
    return _norm(scaled, m), worst, t_ref


@kernel(inline="always")
def dense_output(loop, out, k_out, t_eval, t, t_new, hh, state, P, size, t_ref):
    """Rows k_out, ... at every output time in (t, t_new] of the accepted step from x:
    x(t + theta hh) = x + hh sum_j b_j(theta) K_j, b_j = sum_c P[j, c] theta^(c+1)
    (scipy's ``RkDenseOutput``). Returns (the next row, t_ref)."""
    n, nc, pp, fp, dp, code, cp, rp, sw = loop
    x, xn, K, xs, scaled, weights = state
    count = weights.shape[0]
    while k_out < t_eval.shape[0] and t_eval[k_out] <= t_new:
        theta = (t_eval[k_out] - t) / hh
        for j in range(count):
            a = 0.0
            pw = theta
            for c in range(P.shape[1]):
                a += P[j, c] * pw
                pw *= theta
            weights[j] = a
        rk.combine(weights, count, K, size, 0, size, xs)
        for i in range(size):
            xs[i] = x[i] + hh * xs[i]
        t_ref = reference_at(rp, t_eval[k_out], t_ref, _scratch(sw, n, nc)[SW_REF])
        _record_at(out, k_out, t_eval[k_out], xs, n, nc, code, cp, _scratch(sw, n, nc)[SW_REF], sw, fp)
        k_out += 1
    return k_out, t_ref


@kernel(nogil=True)
def continuous_loop(work, size, dims, solver, plant, control, tableau, out, stats):
    """`run_continuous` on the preallocated ``work``: x (starting as x0), xs, xn,
    K (len(B) + 1 stages), scaled errors, dense-output weights, scratch."""
    n, nc = dims
    t_eval, rtol, atol, max_step, first_step, max_steps, q_max, dq_max, collapse_h = solver
    pp, fp, dp = plant
    code, cp, rp = control
    C, A, B, E, P = tableau
    m = at(X_INTS, n, nc)  # the components under error control: q, dq, controller state
    ns = B.shape[0]
    w = continuous_sizes(size, n, nc, ns)
    x, xs, xn, K = (block(work, w, WC_X), block(work, w, WC_XS), block(work, w, WC_XN),
                    block(work, w, WC_K))
    scaled, weights = block(work, w, WC_SCALED), block(work, w, WC_WEIGHTS)
    sw = block(work, w, WC_SCRATCH)
    ref, u, mq, mdq, net, dz, acc, cw, aw = _scratch(sw, n, nc)
    t_end = t_eval[-1]
    t = t_eval[0]
    for i in range(stats.shape[0]):
        stats[i] = 0.0
    stats[S_H_MIN] = math.inf
    stats[S_T_COLLAPSE] = math.nan
    stats[S_STIFF] = -1.0
    reference(rp, t, ref)
    t_ref = t
    if not rhs(t, x, K[0:size], n, nc, pp, fp, dp, code, cp, sw):
        stats[S_STATUS] = BAD_CONTROLLER
        return
    evals = 1
    _record_at(out, 0, t, x, n, nc, code, cp, ref, sw, fp)
    k_out = 1
    loop = (n, nc, pp, fp, dp, code, cp, rp, sw)  # `closed_loop`'s context
    state = (x, xn, K, xs, scaled, weights)  # the solver's arrays
    h, t_ref, first_evals = initial_step(loop, solver, t, state, m, size, t_ref)
    evals += first_evals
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
            err, worst, t_ref = attempt(loop, tableau, t, t_new, hh, state, m, size, (rtol, atol),
                                        t_ref)
            evals += ns
            if err < 1.0:
                if err == 0.0:
                    factor = MAX_FACTOR
                else:
                    factor = min(MAX_FACTOR, SAFETY * err ** -0.2)
                if step_rejected:
                    factor = min(1.0, factor)
                accepted = True
                k_out, t_ref = dense_output(loop, out, k_out, t_eval, t, t_new, hh, state, P, size,
                                            t_ref)
                if hh < stats[S_H_MIN] and t_new < t_end:
                    stats[S_H_MIN] = hh
                    stats[S_T_H_MIN] = t
                    stats[S_STIFF] = worst
                if hh < collapse_h and t_new < t_end:
                    if stats[S_COLLAPSED] == 0.0:
                        stats[S_T_COLLAPSE] = t
                    stats[S_COLLAPSED] += 1.0
                t = t_new
                for i in range(size):
                    x[i] = xn[i]
                    K[i] = K[ns * size + i]
                h = hh * factor
                steps += 1
            else:
                h = hh * max(MIN_FACTOR, SAFETY * err ** -0.2)
                step_rejected = True
                rejected += 1
        if status != OK:
            break
        joint = check_state(x, n, nc, q_max, dq_max)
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


@kernel
def _record_at(out, r, t, x, n, nc, code, cp, ref, sw, fp):
    """Record row r at state x with the controller's output there (its state
    derivative goes to scratch); ``ref`` must be the reference at t."""
    _, u, mq, mdq, net, dz, acc, cw, aw = _scratch(sw, n, nc)
    q0, dq0, oz = at(X_Q, n, nc), at(X_DQ, n, nc), at(X_Z, n, nc)
    controller_step(code, cp, t, x[q0:q0 + n], x[dq0:dq0 + n], ref, x[oz:oz + nc], dz, u, cw)
    record(out, r, t, x, n, nc, ref, u, fp, net)


@njit(cache=True, error_model="numpy", nogil=True)
def run_sampled(x0, dims, setting, plant, control, tableau, out, stats):
    """Sampled-data loop: the controller runs every ``period`` with zero-order hold
    and advances its own state by forward Euler, as a discrete-time implementation
    does (one sample: `smcarm.simulation.sample.sample`); the plant is integrated
    between samples by ``substeps`` fixed RK steps. ``dims`` = (n, nc); the packs as
    `SAMPLED`, `SAMPLED_PLANT`, `SAMPLED_CONTROL`, `FIXED_TABLEAU` name them.

    ``noise``, the measurement pack (`sensors.measurement_pack`): white Gaussian
    measurement noise on what the controller sees, drawn from a generator seeded per
    run (so a run repeats exactly, in a batch too: one run never changes thread),
    then the measurement chain (`smcarm.simulation.sensors`; its state follows the
    scratch). ``dv``: the motors and their drive (`smcarm.simulation.drive`;
    `drive.OFF` for none), whose state ends x0."""
    size = x0.shape[0]
    work = np.zeros(sampled_work_size(size, dims, plant, control, tableau[2].shape[0]))
    work[:size] = x0
    sampled_loop(work, size, dims, setting, plant, control, tableau, out, stats)


@kernel(inline="always")
def takes_two_link_step(two_link_fast, n, pp, ns, motors):
    """Whether the sampled loop takes `held_step_two_link`: asked for (``two_link_fast``),
    a two-link closed-form plant, a 4-stage tableau and no motors."""
    return two_link_fast and n == 2 and pp[0] == arm_dynamics.TWO_LINK and ns == 4 and not motors


def _sampled_loop(CHAIN: bool, MOTORS: bool, FAST: bool, GENERIC: bool):
    """The sampled loop compiled with only the blocks a run may use (constants of the
    compiled code: numba drops the code of a block that is off before it types it,
    so its kernels are not compiled): ``CHAIN`` the measurement chain, ``MOTORS``
    the motors, ``FAST`` the two-link held step, ``GENERIC`` the generic held step.
    A block that is on runs where its pack says so, as in `sampled_loop` (all on)."""

    def sampled_loop(work, size, dims, setting, plant, control, tableau, out, stats):
        """`run_sampled` on the preallocated ``work``: x (starting as x0), xs, the plant's
        RK stages, scratch, the measurement chain's state, the drive's scratch. With
        ``two_link_fast`` a two-link closed-form arm with a 4-stage tableau takes
        `held_step_two_link` (the same numbers, faster)."""
        n, nc = dims
        t_end, period, substeps, output_every, q_max, dq_max, two_link_fast = setting
        pp, fp, dp, dv = plant
        code, cp, rp, noise = control
        C, A, B = tableau
        ns = B.shape[0]
        motors = drive.active(dv)
        w = sampled_sizes(size, n, nc, ns, motors, noise)
        x, xs, K = block(work, w, WS_X), block(work, w, WS_XS), block(work, w, WS_K)
        sw, sense = block(work, w, WS_SCRATCH), block(work, w, WS_CHAIN)
        dw = block(work, w, WS_MOTOR)
        ref, u, mq, mdq, net, dz, acc, cw, aw = _scratch(sw, n, nc)
        ds = x[at(X_DRIVE, n, nc):]
        ticks = int(dv[drive.TICKS]) if motors else 1
        per_tick = substeps // ticks
        for i in range(stats.shape[0]):
            stats[i] = 0.0
        stats[S_H_MIN] = period / substeps
        stats[S_T_COLLAPSE] = math.nan
        stats[S_STIFF] = -1.0
        samples = int(round(t_end / period))
        h = period / substeps
        seed(noise)
        # the measurement chain (smcarm.simulation.sensors): off, one flag, for the default
        sensing = sensors.active(noise)
        if CHAIN and sensing:
            sensors.start(noise, sense, mq[0:0])
        k_out = 0
        evals = 0
        status = OK
        t = 0.0
        reference(rp, 0.0, ref)
        t_ref = 0.0  # the time of the reference in the scratch
        oz = at(X_Z, n, nc)
        z = x[oz:oz + nc]
        work_k = (K, xs, ref, net, acc, aw)  # what the held steps work in
        fast = takes_two_link_step(two_link_fast, n, pp, ns, motors)
        at_sensors = at(ROW_END, n, nc)  # the measurement chain's columns, then the drive's
        at_drive = at_sensors + (2 * n if sensing else 0)
        for k in range(samples + 1):
            t = k * period
            if CHAIN and sensing:
                t = sensors.sample_time(noise, k, samples, period)
            for j in range(n):
                mq[j] = x[at(X_Q, n, nc) + j]
                mdq[j] = x[at(X_DQ, n, nc) + j]
            known, t_ref = sample(control, sense, (dv, ds), t, t_ref, period, (mq, mdq),
                                  (ref, z, dz, u, cw), CHAIN, MOTORS)
            if not known:
                status = BAD_CONTROLLER
                break
            if k % output_every == 0 and k_out < out.shape[0]:
                record(out, k_out, t, x, n, nc, ref, u, fp, net)
                if CHAIN and sensing:
                    sensors.record(out[k_out], at_sensors, mq, mdq)
                if MOTORS and motors:
                    drive.record(out[k_out], at_drive, ds, n)
                k_out += 1
            if k == samples:
                break
            tau = u[0:n]
            t_next = (k + 1) * period
            hk = h
            if CHAIN and sensing:
                t_next = sensors.sample_time(noise, k + 1, samples, period)
                hk = (t_next - t) / substeps
            for sub in range(substeps):
                ts = t + sub * hk
                te = t_next if sub == substeps - 1 else t + (sub + 1) * hk
                if MOTORS and motors:
                    if sub > 0 and sub % per_tick == 0:
                        drive.tick(dv, ds, n, per_tick * hk)
                    t_ref = held_step_motors((ts, te, hk), t_ref, x, ds, nc, tableau, plant, rp,
                                             work_k, dw)
                elif FAST and fast:
                    t_ref = held_step_two_link((ts, te, hk), t_ref, x, nc, tableau, tau, plant, rp,
                                               ref, acc)
                elif GENERIC:
                    t_ref = held_step((ts, te, hk), t_ref, x, nc, tableau, tau, plant, rp, work_k)
                evals += ns
            advance(z, dz, period)
            joint = check_state(x, n, nc, q_max, dq_max)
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

    sampled_loop.__qualname__ = "sampled_loop"  # the name it is cached and pickled by
    return kernel(nogil=True)(sampled_loop)


sampled_loop = _sampled_loop(True, True, True, True)
_SAMPLED_LOOPS = {(True, True, True, True): sampled_loop}
_LOOPS_LOCK = threading.Lock()


def sampled_variant(n, setting, plant, control, tableau) -> tuple[bool, bool, bool, bool]:
    """The blocks one sampled run uses (`_sampled_loop`'s flags), read from its packs
    as the loop reads them."""
    pp, dv, noise = plant[0], plant[3], control[3]
    motors = bool(drive.active.py_func(dv))
    fast = bool(takes_two_link_step.py_func(setting[6], n, pp, tableau[2].shape[0], motors))
    return bool(sensors.active.py_func(noise)), motors, fast, not fast


@kernel
def sampled_work_size(size, dims, plant, control, ns):
    """Entries of `run_sampled`'s work array."""
    n, nc = dims
    return total(sampled_sizes(size, n, nc, ns, drive.active(plant[3]), control[3]))


def run_sampled_one(x0, dims, setting, plant, control, tableau, out, stats):
    """`run_sampled` for one run, through the loop compiled for its blocks only
    (`sampled_variant`): a first run compiles what it uses, not every block, and
    no entry point above the loop."""
    flags = sampled_variant(dims[0], setting, plant, control, tableau)
    loop = _SAMPLED_LOOPS.get(flags)
    if loop is None:
        with _LOOPS_LOCK:  # runs on several threads make one loop per set of blocks
            loop = _SAMPLED_LOOPS.get(flags)
            if loop is None:
                loop = _SAMPLED_LOOPS[flags] = _sampled_loop(*flags)
    size = x0.shape[0]
    work = np.zeros(sampled_work_size(size, dims, plant, control, tableau[2].shape[0]))
    work[:size] = x0
    loop(work, size, dims, setting, plant, control, tableau, out, stats)


@njit(cache=True, error_model="numpy", parallel=True, nogil=True)
def batch_continuous(x0, dims, solver, plant, control, tableau, out, stats):
    """`run_continuous` over the leading (batch) axis of every per-run array."""
    pp, fp, dp = plant
    code, cp, rp = control
    for b in prange(x0.shape[0]):
        run_continuous(x0[b], dims, solver, (pp[b], fp[b], dp[b]), (code, cp[b], rp[b]),
                       tableau, out[b], stats[b])


@njit(cache=True, error_model="numpy", parallel=True, nogil=True)
def batch_sampled(x0, dims, setting, plant, control, tableau, out, stats):
    """`run_sampled` over the leading (batch) axis of every per-run array."""
    pp, fp, dp, dv = plant
    code, cp, rp, noise = control
    for b in prange(x0.shape[0]):
        run_sampled(x0[b], dims, setting, (pp[b], fp[b], dp[b], dv[b]),
                    (code, cp[b], rp[b], noise[b]), tableau, out[b], stats[b])
