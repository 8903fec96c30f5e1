"""Joint-state estimators for a controller that measures angles only: a filtered
finite difference and an extended Kalman filter on the controller's own arm model.

Both run inside compiled loops -- the simulator's measurement chain
(`smcarm.simulation.sensors`) and the deployable controller (`smcarm.DiscreteController`)
-- through two kernels, called once per sample:

    update(ep, es, cp, y, q_hat, dq_hat)    the measured angles y (n) in, the
                                            estimate (q̂, dq̂) out
    predict(ep, es, cp, tau)                after the controller: the estimate
                                            carried to the next sample under the
                                            torque tau applied over the period

``ep`` is the packed estimator (`Difference.pack`, `EKF.pack`; layout `PACK_HEAD` then
the kind's parameters, `ALPHA_AT` or `EKF_PACK`), ``es`` its state and scratch
(`state_size(ep)` entries, laid out by `DIFFERENCE_STATE` or `EKF_STATE`),
``cp`` the controller's pack (the EKF's model is `smcarm.control.base.model_of`).

Filtered difference (first-order low-pass of the backward difference, the lag
discretised exactly for a held input)::

    v_k = v_{k-1} + α ((y_k − y_{k−1}) / T − v_{k−1}),   α = 1 − exp(−2π f_c T)

EKF, state x = (q, dq[, d]) with d a lumped joint disturbance torque (random walk):

    dq/dt = dq,   d(dq)/dt = M(q)⁻¹ (tau + d − C(q, dq) dq − G(q)),   dd/dt = w_d
    y_k = q(t_k) + v_k,   v_k ~ N(0, R),   R = diag(σ_y²)

The mean is carried over the period by one classical RK4 step of that model
(`smcarm.model.arm_dynamics.forward_dynamics`, the one forward-dynamics kernel);
the covariance by P ← F P Fᵀ + Q with F = I + T ∂f/∂x, whose acceleration rows
are forward differences of the same kernel (its columns in tau are M⁻¹ exactly,
forward dynamics being affine in tau). Q is white acceleration noise of density
q_a per joint, ``q_a [[T³/3, T²/2], [T²/2, T]]`` on (q_j, dq_j), and q_d T on d_j.
The update is the textbook one (Simon, *Optimal State Estimation*, 2006, §13.2):
S = H P Hᵀ + R, K = P Hᵀ S⁻¹ (Cholesky), x += K (y − H x), P ← (I − K H) P,
symmetrised.

Default noise: an encoder of Δ = 2π / counts rad per count has the quantisation
variance Δ²/12 (uniform error, Widrow & Kollár, *Quantization Noise*, 2008, ch. 4),
so σ_y = Δ / √12. The acceleration noise follows from the bandwidth wanted: the
steady-state Kalman filter of a double integrator with measurement density
R_c = σ_y² T and acceleration density q_a has the poles of s² + √2 ω s + ω²,
ω = (q_a / R_c)^¼, hence q_a = σ_y² T (2π f)⁴ for a bandwidth f.

Why compiled and not filterpy: filterpy's ``ExtendedKalmanFilter`` takes Python
callables for f, its Jacobian and h and works on NumPy matrices, some 30-100 µs of
Python per sample for these sizes -- more than the whole sampled-data step -- and
it cannot be called from the compiled loop. The equations are few; they are
written here once, and the tests check them against filterpy's
``KalmanFilter`` step by step (tests/control/test_estimators.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from smcarm import _checks as v
from smcarm._jit import kernel
from smcarm.control.base import model_of
from smcarm.model import arm_dynamics
from smcarm.model.cholesky import cholesky
from smcarm.simulation import rk
from smcarm._packing import block, joint_at, starts, total
from smcarm.simulation.tableaux import RK4

NONE, DIFFERENCE, EKF_KIND = 0, 1, 2
#: Pack head: kind, n, period; the kind's parameters follow.
PACK_HEAD = ("kind", "n", "period")
HEAD = len(PACK_HEAD)
KIND_AT, N_AT, T_AT = range(HEAD)
#: The difference's parameters after the head: the filter's alpha.
ALPHA_AT = HEAD
#: The EKF's parameters after the head, as (name, entries per joint, scalar entries):
#: m, with disturbance, σ_y², q_a, q_d per joint, the initial variances of dq and d.
EKF_PACK = (("m", 0, 1), ("disturbance", 0, 1), ("r", 1, 0), ("qa", 1, 0), ("qd", 1, 0),
            ("var_dq0", 0, 1), ("var_d0", 0, 1))
#: Where each starts, as (a, b): entry a n + b (`smcarm._packing.joint_at`); E_M, E_DIST, E_R
#: are the plain indices of the ones with no per-joint entry before them.
E_M_AT, E_DIST_AT, E_R_AT, E_QA_AT, E_QD_AT, E_VAR_DQ0_AT, E_VAR_D0_AT = (
    starts(EKF_PACK, HEAD)[name] for name, *_ in EKF_PACK)
E_M, E_DIST, E_R = E_M_AT[1], E_DIST_AT[1], E_R_AT[1]

#: The state (and scratch) of each kind, in order. Both start with the flag "started"
#: (0 until the first measurement). The difference: the last measured angles y and the
#: filtered velocity v (n each). The EKF (sizes in `_ekf_sizes`): the mean x (m), the
#: covariance P, the Jacobian F and a product T1 (m × m each, row-major), X = H P (n × m),
#: S (n × n), the mean's RK stages and stage state (2n each), two accelerations, a
#: torque and an innovation (n each), the arm's work.
STARTED = 0
DIFFERENCE_STATE = ("started", "y", "v")
D_STARTED, D_Y, D_V = range(len(DIFFERENCE_STATE))
EKF_STATE = ("started", "x", "P", "F", "T1", "X", "S", "Ks", "xs", "a0", "a1", "tq", "dv", "aw")
(E_STARTED, E_X, E_P, E_F, E_T1, E_X_HP, E_S, E_KS, E_XS, E_A0, E_A1, E_TQ, E_DV,
 E_AW) = range(len(EKF_STATE))

# the mean's integrator: RK4's tableau as constants of the compiled code
_C, _A, _B = RK4.C.copy(), RK4.A.copy(), RK4.B.copy()
TABLEAU = RK4


# -- parameters -------------------------------------------------------------------------


@dataclass(frozen=True, kw_only=True)
class Difference:
    """Velocity as the backward difference of the measured angles, low-passed at
    ``cutoff`` Hz (first order; ``inf``: unfiltered)."""

    cutoff: float = math.inf

    def __post_init__(self):
        c = self.cutoff
        if isinstance(c, bool) or not isinstance(c, (int, float)) or not c > 0:
            raise ValueError(f"cutoff must be a number > 0 (Hz; inf for no filter), got {c!r}")
        object.__setattr__(self, "cutoff", float(c))

    def alpha(self, period: float) -> float:
        return 1.0 if math.isinf(self.cutoff) else 1.0 - math.exp(-2.0 * math.pi * self.cutoff * period)

    def pack(self, n: int, period: float) -> np.ndarray:
        return np.array([DIFFERENCE, n, period, self.alpha(period)])


@dataclass(frozen=True, kw_only=True)
class EKF:
    """Extended Kalman filter on the controller's arm model (module docstring).

    Parameters
    ----------
    encoder_counts : float or n floats, counts per joint revolution, >= 0
        Sets the measurement noise σ_y = Δ/√12, Δ = 2π/counts (0: no encoder).
    measurement_std : float or n floats, rad, > 0, or None
        σ_y itself (overrides ``encoder_counts``). One of the two is needed.
    bandwidth : float, Hz, > 0
        Sets the acceleration noise q_a = σ_y² T (2π bandwidth)⁴.
    accel_std : float or n floats, or None
        q_a given directly as its square root, rad/s²/√Hz (overrides ``bandwidth``).
    disturbance : bool
        Estimate a lumped joint disturbance torque d (friction, load, model error).
    disturbance_std : float or n floats, N·m/√s, > 0
        Random-walk density of d (its square is q_d).
    velocity_std0, disturbance_std0 : float
        Initial standard deviations of dq (rad/s) and d (N·m); q starts at the first
        measurement with variance σ_y².
    """

    encoder_counts: float | tuple[float, ...] = v.per_joint_field(0.0)
    measurement_std: float | tuple[float, ...] | None = v.per_joint_field(None)
    bandwidth: float = 20.0
    accel_std: float | tuple[float, ...] | None = v.per_joint_field(None)
    disturbance: bool = False
    disturbance_std: float | tuple[float, ...] = v.per_joint_field(100.0)
    velocity_std0: float = 1.0
    disturbance_std0: float = 10.0

    def __post_init__(self):
        object.__setattr__(self, "encoder_counts",
                           v.per_joint("encoder_counts", self.encoder_counts, v.nonnegative))
        for name in ("measurement_std", "accel_std"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, v.per_joint(name, getattr(self, name), v.positive))
        if not isinstance(self.disturbance, bool):
            raise ValueError(f"disturbance must be true or false, got {self.disturbance!r}")
        object.__setattr__(self, "bandwidth", v.positive("bandwidth", self.bandwidth))
        object.__setattr__(self, "disturbance_std",
                           v.per_joint("disturbance_std", self.disturbance_std, v.positive))
        object.__setattr__(self, "velocity_std0", v.positive("velocity_std0", self.velocity_std0))
        object.__setattr__(self, "disturbance_std0",
                           v.positive("disturbance_std0", self.disturbance_std0))
        if self.measurement_std is None and not np.any(np.asarray(self.encoder_counts) > 0):
            raise ValueError("measurement_std is needed: give it (rad) or encoder_counts (counts "
                             "per revolution, σ = Δ/√12)")

    def measurement_variance(self, n: int) -> np.ndarray:
        if self.measurement_std is not None:
            return np.square(v.broadcast("measurement_std", self.measurement_std, n))
        counts = np.array(v.broadcast("encoder_counts", self.encoder_counts, n))
        if np.any(counts <= 0):
            raise ValueError("encoder_counts must be > 0 on every joint when measurement_std is "
                             f"not given, got {counts.tolist()}")
        step = 2.0 * math.pi / counts
        return step * step / 12.0

    def pack(self, n: int, period: float) -> np.ndarray:
        r = self.measurement_variance(n)
        if self.accel_std is not None:
            qa = np.square(v.broadcast("accel_std", self.accel_std, n))
        else:
            qa = r * period * (2.0 * math.pi * self.bandwidth) ** 4
        qd = np.square(v.broadcast("disturbance_std", self.disturbance_std, n))
        m = (3 if self.disturbance else 2) * n
        return np.array([EKF_KIND, n, period, m, float(self.disturbance), *r, *qa, *qd,
                         self.velocity_std0 ** 2, self.disturbance_std0 ** 2])


def resolve(estimator, n: int):
    """None, "difference", "ekf" or an estimator object → an estimator object or None."""
    if estimator is None or isinstance(estimator, (Difference, EKF)):
        return estimator
    if estimator == "difference":
        return Difference()
    if estimator == "ekf":  # no default noise: the EKF's gains follow from it
        raise ValueError("estimator='ekf' needs the measurement noise (measurement_std is "
                         "needed): give estimator=EKF(encoder_counts=4096) (σ = Δ/√12, "
                         "Δ = 2π/counts) or estimator=EKF(measurement_std=...) in rad, EKF "
                         "from smcarm.simulation.estimators; or estimator='difference'")
    raise ValueError(f"estimator must be None, 'difference', 'ekf', Difference(...) or EKF(...), "
                     f"got {estimator!r}")


def state_size(ep: np.ndarray) -> int:
    """Entries of the estimator state and scratch for the pack ``ep`` (0 if empty)."""
    if ep.shape[0] == 0:
        return 0
    return int(state_size_k(ep))


@kernel
def state_size_k(ep):
    kind = int(ep[KIND_AT])
    n = int(ep[N_AT])
    if kind == DIFFERENCE:
        return total(_difference_sizes(n))
    if kind == EKF_KIND:
        return total(_ekf_sizes(n, int(ep[E_M])))
    return 0


@kernel(inline="always")
def _difference_sizes(n):
    """The size of each `DIFFERENCE_STATE` block."""
    return (1, n, n)


@kernel(inline="always")
def _ekf_sizes(n, m):
    """The size of each `EKF_STATE` block, for n joints and m = 2n or 3n states."""
    ns = _B.shape[0]
    return (1, m, m * m, m * m, m * m, n * m, n * n, ns * 2 * n, 2 * n, n, n, n, n,
            arm_dynamics.work_size_k(n))


# -- kernels ----------------------------------------------------------------------------


@kernel(inline="always")
def _difference_views(ep, es):
    """y, v of the difference's state (`DIFFERENCE_STATE`)."""
    s = _difference_sizes(int(ep[N_AT]))
    return block(es, s, D_Y), block(es, s, D_V)


@kernel(inline="always")
def _ekf_views(ep, es):
    """n, m, then the EKF's state blocks after "started", in `EKF_STATE`'s order."""
    n = int(ep[N_AT])
    m = int(ep[E_M])
    s = _ekf_sizes(n, m)
    return (n, m, block(es, s, E_X), block(es, s, E_P), block(es, s, E_F), block(es, s, E_T1),
            block(es, s, E_X_HP), block(es, s, E_S), block(es, s, E_KS), block(es, s, E_XS),
            block(es, s, E_A0), block(es, s, E_A1), block(es, s, E_TQ), block(es, s, E_DV),
            block(es, s, E_AW))


@kernel
def start(ep, es, q0):
    """Reset the state; ``q0`` (n) the initial angles, or empty to start at the first
    measurement."""
    for i in range(es.shape[0]):
        es[i] = 0.0
    if q0.shape[0] > 0:
        _initialise(ep, es, q0)


@kernel
def _initialise(ep, es, y):
    kind = int(ep[KIND_AT])
    n = int(ep[N_AT])
    es[STARTED] = 1.0
    if kind == DIFFERENCE:
        ys, vs = _difference_views(ep, es)
        for j in range(n):
            ys[j] = y[j]
            vs[j] = 0.0
    elif kind == EKF_KIND:
        n, m, x, P, F, T1, X, S, Ks, xs, a0, a1, tq, dv, aw = _ekf_views(ep, es)
        for i in range(m):
            x[i] = 0.0
        for i in range(m * m):
            P[i] = 0.0
        for j in range(n):
            x[j] = y[j]
            P[j * m + j] = ep[E_R + j]
            P[(n + j) * m + n + j] = ep[joint_at(E_VAR_DQ0_AT, n)]
        if m > 2 * n:
            for j in range(n):
                P[(2 * n + j) * m + 2 * n + j] = ep[joint_at(E_VAR_D0_AT, n)]


@kernel
def update(ep, es, cp, y, q_hat, dq_hat):
    """The estimate (q̂, dq̂) after the measured angles ``y`` (n)."""
    kind = int(ep[KIND_AT])
    n = int(ep[N_AT])
    if es[STARTED] == 0.0:
        _initialise(ep, es, y)
        for j in range(n):
            q_hat[j] = y[j]
            dq_hat[j] = 0.0
        if kind == EKF_KIND:
            x = _ekf_views(ep, es)[2]
            for j in range(n):
                q_hat[j] = x[j]
                dq_hat[j] = x[n + j]
        return
    if kind == DIFFERENCE:
        period = ep[T_AT]
        alpha = ep[ALPHA_AT]
        ys, vs = _difference_views(ep, es)
        for j in range(n):
            raw = (y[j] - ys[j]) / period
            vj = vs[j]
            vj = vj + alpha * (raw - vj)
            vs[j] = vj
            ys[j] = y[j]
            q_hat[j] = y[j]
            dq_hat[j] = vj
    elif kind == EKF_KIND:
        _ekf_update(ep, es, y)
        x = _ekf_views(ep, es)[2]
        for j in range(n):
            q_hat[j] = x[j]
            dq_hat[j] = x[n + j]


@kernel
def predict(ep, es, cp, tau):
    """Carry the estimate over one period under the applied torque ``tau`` (n)."""
    if int(ep[KIND_AT]) == EKF_KIND and es[STARTED] != 0.0:
        _ekf_predict(ep, es, model_of(cp), tau)


@kernel
def _ekf_update(ep, es, y):
    n, m, x, P, F, T1, X, S, Ks, xs, a0, a1, tq, dv, aw = _ekf_views(ep, es)
    # S = H P H^T + R (H selects q), X = H P (n × m)
    for i in range(n):
        for j in range(n):
            S[i * n + j] = P[i * m + j]
        S[i * n + i] += ep[E_R + i]
        for j in range(m):
            X[i * m + j] = P[i * m + j]
    if not cholesky(S, n):
        return
    # X <- S^-1 H P by forward and back substitution, column by column
    for c in range(m):
        for i in range(n):
            a = X[i * m + c]
            for k in range(i):
                a -= S[i * n + k] * X[k * m + c]
            X[i * m + c] = a / S[i * n + i]
        for i in range(n - 1, -1, -1):
            a = X[i * m + c]
            for k in range(i + 1, n):
                a -= S[k * n + i] * X[k * m + c]
            X[i * m + c] = a / S[i * n + i]
    # K = X^T (m × n); x += K (y - H x); P <- P - K H P, symmetrised
    for i in range(n):
        dv[i] = y[i] - x[i]
    for r in range(m):
        a = 0.0
        for i in range(n):
            a += X[i * m + r] * dv[i]
        x[r] += a
    for r in range(m):
        for c in range(m):
            a = 0.0
            for i in range(n):
                a += X[i * m + r] * P[i * m + c]
            T1[r * m + c] = P[r * m + c] - a
    for r in range(m):
        for c in range(r, m):
            a = 0.5 * (T1[r * m + c] + T1[c * m + r])
            P[r * m + c] = a
            P[c * m + r] = a


@kernel
def _acceleration(mp, q, dq, tau, d, with_d, out, tq, aw):
    """ddq of the model under tau (+ d when with_d)."""
    n = q.shape[0]
    for j in range(n):
        tq[j] = tau[j] + d[j] if with_d else tau[j]
    arm_dynamics.forward_dynamics(mp, q, dq, tq, out, aw)


@kernel(inline="always")
def _model(ctx, t, t_ref, xs, k, b):
    """The right-hand side of the mean's RK4 step (`smcarm.simulation.rk.stages`' f):
    k = (dq, ddq) at xs = (q, dq) with tau (and d, with_d) held."""
    mp, tau, d, with_d, tq, aw = ctx
    n = tau.shape[0]
    for j in range(n):
        k[j] = xs[n + j]
    _acceleration(mp, xs[0:n], xs[n:2 * n], tau, d, with_d, k[n:2 * n], tq, aw)
    return t_ref


@kernel
def _ekf_predict(ep, es, mp, tau):
    n, m, x, P, F, T1, X, S, Ks, xs, a0, a1, tq, dv, aw = _ekf_views(ep, es)
    T = ep[T_AT]
    with_d = m > 2 * n
    d = x[2 * n:m] if with_d else x[0:n]
    q, dq = x[0:n], x[n:2 * n]
    # F = I + T J at the current estimate; J's acceleration rows by forward differences
    for i in range(m * m):
        F[i] = 0.0
    for i in range(m):
        F[i * m + i] = 1.0
    for j in range(n):
        F[j * m + n + j] = T
    _acceleration(mp, q, dq, tau, d, with_d, a0, tq, aw)
    for c in range(2 * n):
        xc = x[c]
        h = 1.4901161193847656e-08 * max(1.0, abs(xc))
        x[c] = xc + h
        h = x[c] - xc
        _acceleration(mp, q, dq, tau, d, with_d, a1, tq, aw)
        x[c] = xc
        for j in range(n):
            F[(n + j) * m + c] += T * (a1[j] - a0[j]) / h
    if with_d:
        for c in range(n):
            for j in range(n):
                dv[j] = tau[j] + d[j]
            dv[c] += 1.0
            arm_dynamics.forward_dynamics(mp, q, dq, dv, a1, aw)
            for j in range(n):
                F[(n + j) * m + 2 * n + c] = T * (a1[j] - a0[j])
    # the mean: one RK4 step of (q, dq) with tau and d held
    rk.step(_model, (mp, tau, d, with_d, tq, aw), (_C, _A, _B), (0.0, T, T), x, 2 * n, Ks, xs, 0.0)
    # P <- F P F^T + Q
    for r in range(m):
        for c in range(m):
            a = 0.0
            for k in range(m):
                a += F[r * m + k] * P[k * m + c]
            T1[r * m + c] = a
    for r in range(m):
        for c in range(r, m):
            a = 0.0
            for k in range(m):
                a += T1[r * m + k] * F[c * m + k]
            P[r * m + c] = a
            P[c * m + r] = a
    for j in range(n):
        qa = ep[joint_at(E_QA_AT, n) + j]
        P[j * m + j] += qa * T * T * T / 3.0
        P[j * m + n + j] += qa * T * T / 2.0
        P[(n + j) * m + j] += qa * T * T / 2.0
        P[(n + j) * m + n + j] += qa * T
        if with_d:
            P[(2 * n + j) * m + 2 * n + j] += ep[joint_at(E_QD_AT, n) + j] * T
