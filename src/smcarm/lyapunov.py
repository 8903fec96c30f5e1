"""The Lyapunov and reaching view of a sliding-mode run (docs/guide/metrics.md#reaching).

- **Reaching time** of joint j: the first time from which |s_j| stays within the band
  |s_j| <= ``[metrics] threshold`` to the end of the run (`smcarm.metrics.reaching_time`).
- **The super-twisting bound** (`sta_reaching_bound`): for the super-twisting algorithm

      ẋ1 = −k1 |x1|^½ sgn(x1) + x2,      ẋ2 = −k2 sgn(x1) + ρ(t),      |ρ(t)| <= L,

  the strict Lyapunov function V = ζᵀ P ζ, ζ = (|x1|^½ sgn(x1), x2), of J. A. Moreno and
  M. Osorio, "Strict Lyapunov functions for the super-twisting algorithm", IEEE Trans.
  Automatic Control 57 (4), 1035–1040, 2012, doi:10.1109/TAC.2012.2186179. Along a
  solution ζ̇ = |ζ1|⁻¹ (A ζ + B ρ |ζ1|), A = [[−k1/2, 1/2], [−k2, 0]], B = (0, 1)ᵀ, so for
  every admissible ρ

      V̇ <= −W(ζ) / |ζ1|,      W(ζ) = −ζᵀ(AᵀP + PA)ζ − 2 L |ζ1| |(Pζ)_2|,

  and V̇ <= −γ V^½ with γ = min over ζ ≠ 0 of W(ζ) / (|ζ1| V(ζ)^½) (a function of the
  direction of ζ alone, as W is homogeneous of degree 2): x reaches 0 no later than
  T = 2 V(x(0))^½ / γ. This is the paper's estimate with the robustness condition
  (its algebraic Riccati inequality) evaluated exactly for the bound L rather than
  through a quadratic majorant; P (free up to a scale, which T does not depend on) is
  chosen to make T least. No such P exists unless k1 > 0 and k2 > L (then ρ = L sgn(x1)
  holds x1 off zero: the condition is necessary too).

  A joint j of an arm under a super-twisting law (torque-unit gains k_sqrt, k_int and the
  perturbation's rate bound ``perturbation_bound``, N·m/s) is this system with x1 = s_j
  when its inertia is constant and decoupled, M_jj ṡ_j = −k_sqrt |s_j|^½ sgn(s_j) + z_j +
  δ_j: k1 = k_sqrt / M_jj, k2 = k_int / M_jj, L = perturbation_bound / M_jj, M_jj the
  plant's at the initial pose, x2(0) = ṡ_j(0) + k1 |s_j(0)|^½ sgn(s_j(0)) from the run's
  first two samples. Where the arm couples its joints or its inertia changes along the
  run, the assumptions hold only approximately, and the bound is an estimate.
- **The adaptive laws' composite Lyapunov function** (`composite_lyapunov`; thesis 4.17):
  V = ½ sᵀ M(q) s + ½ Σ_i Γ_i |θ̃_i|², θ̃_i = θ_i − θ*_i, along an AF-STSMC or AF-SMC run,
  with θ*_i the weights that best represent (least squares of minimum norm over the
  run's samples, `IDEAL_RCOND`) the friction the plant applied, 4.26's ideal weights.
  The proof (4.23–4.30) says V̇ <= 0.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from smcarm import _checks as v

#: Directions of ζ on which γ is searched: while P is chosen, and (then refined to
#: 1e-12 rad about the least) for the bound's own P (`sta_reaching_bound`).
SEARCH_DIRECTIONS = 721
DIRECTIONS = 4001


@dataclass(frozen=True)
class StaBound:
    """The super-twisting reaching bound of `sta_reaching_bound`."""

    #: s: x reaches 0 no later than this; inf when no function of this form proves it
    time: float
    #: the Lyapunov function's matrix (P[1, 1] = 1), None without a bound
    P: np.ndarray | None
    #: V̇ <= −γ V^½
    gamma: float
    #: V at the initial state
    V0: float
    #: why there is no bound ("" when there is one)
    why: str = ""


def _matrix(p):
    a, b = p
    p12 = -math.exp(a)
    return np.array([[p12 * p12 + math.exp(b), p12], [p12, 1.0]])


def _gamma(P, k1, k2, L, directions: int = DIRECTIONS, refine: bool = True) -> float:
    """min over directions of W(ζ) / (|ζ1| V(ζ)^½); 0 when W is not positive somewhere."""
    A = np.array([[-0.5 * k1, 0.5], [-k2, 0.0]])
    S = A.T @ P + P @ A

    def ratio(theta):
        z1, z2 = np.cos(theta), np.sin(theta)
        quad = S[0, 0] * z1 * z1 + 2 * S[0, 1] * z1 * z2 + S[1, 1] * z2 * z2
        w = -quad - 2.0 * L * np.abs(z1) * np.abs(P[1, 0] * z1 + P[1, 1] * z2)
        v = P[0, 0] * z1 * z1 + 2 * P[0, 1] * z1 * z2 + P[1, 1] * z2 * z2
        return w, w / (np.abs(z1) * np.sqrt(v))

    # on ζ1 = 0 (theta = ±π/2) W = −S[1, 1] = −P[0, 1]: positive, so the ratio grows
    # without bound there and its least value lies inside
    if -S[1, 1] <= 0.0:
        return 0.0
    theta = -0.5 * math.pi + math.pi * (np.arange(directions) + 0.5) / directions
    w, r = ratio(theta)
    if np.min(w) <= 0.0:
        return 0.0
    k = int(np.argmin(r))
    if not refine:
        return float(r[k])
    lo, hi = theta[max(k - 1, 0)], theta[min(k + 1, directions - 1)]
    from scipy.optimize import minimize_scalar
    best = minimize_scalar(lambda x: float(ratio(x)[1]), bounds=(lo, hi), method="bounded",
                           options={"xatol": 1e-12})
    return float(min(best.fun, r[k]))


def sta_reaching_bound(k1: float, k2: float, L: float, x1: float, x2: float) -> StaBound:
    """The time within which the super-twisting algorithm with gains ``k1``, ``k2`` and a
    perturbation |ρ| <= ``L`` brings (x1, x2) = (``x1``, ``x2``) to the origin, for every
    such perturbation (module docstring: Moreno & Osorio 2012's strict Lyapunov
    function, P chosen to make the bound least)."""
    k1, k2, L = float(k1), float(k2), float(L)
    if not (k1 > 0.0 and k2 > L >= 0.0 and all(map(math.isfinite, (k1, k2, L)))):
        return StaBound(math.inf, None, 0.0, math.nan,
                        f"no bound: the super-twisting algorithm needs k1 > 0 and k2 > L "
                        f"(k1 {k1:g}, k2 {k2:g}, L {L:g})")
    zeta = np.array([math.copysign(math.sqrt(abs(x1)), x1), x2])
    t, P, g, v0 = _least_bound(k1, k2, L, zeta)
    if not math.isfinite(t):
        why = "no bound: no strict Lyapunov function of this form for these gains"
        if L > 0.0:
            need = least_sqrt_gain(float(f"{k2 / L:.4g}"))
            why += (f" (k1 = {k1 / math.sqrt(L):.3g} sqrt(L); with k2 = {k2 / L:.3g} L they "
                    f"need k1 > {need:.3g} sqrt(L))")
        return StaBound(math.inf, None, 0.0, math.nan, why)
    return StaBound(t, P, g, v0)


def _least_bound(k1, k2, L, zeta):
    """(T, P, γ, V0) of the least bound over P (inf, None, 0, nan where none is found)."""
    from scipy.optimize import minimize

    def bound(p, final=False):
        P = _matrix(p)
        g = (_gamma(P, k1, k2, L) if final else
             _gamma(P, k1, k2, L, SEARCH_DIRECTIONS, refine=False))
        v0 = float(zeta @ P @ zeta)
        return (2.0 * math.sqrt(v0) / g if g > 0.0 else math.inf), P, g, v0

    def objective(p):
        t = bound(p)[0]
        return math.log(t) if math.isfinite(t) and t > 0 else 1e3

    # start from the paper's P for the unperturbed algorithm, ½[[4k2 + k1², −k1], [−k1, 2]]
    # (scaled to P[1, 1] = 1), and a few others about it
    p12 = -0.5 * k1
    starts = [(math.log(-p12 * f), math.log(max(k2 * g, 1e-300)))
              for f in (1.0, 0.3, 3.0) for g in (2.0, 8.0)]
    if not np.any(zeta):
        g = _gamma(_matrix(starts[0]), k1, k2, L)
        return (0.0 if g > 0.0 else math.inf), _matrix(starts[0]), g, 0.0
    best = None
    for p0 in starts:
        if objective(p0) >= 1e3:
            continue
        res = minimize(objective, p0, method="Nelder-Mead",
                       options={"xatol": 1e-4, "fatol": 1e-6, "maxiter": 200})
        if best is None or res.fun < best.fun:
            best = res
    if best is None or best.fun >= 1e3:
        return math.inf, None, 0.0, math.nan
    return bound(best.x, final=True)  # inf if the search's directions missed where W fails


@functools.lru_cache(maxsize=64)
def least_sqrt_gain(ratio: float) -> float:
    """The least k1 / √L for which `sta_reaching_bound` finds a bound with k2 = ``ratio``
    L (> 1), to 3 digits. The algorithm's gains scale as k1 ∝ √L, k2 ∝ L (x1 ∝ L,
    time unchanged), so this depends on the ratio alone."""
    if not ratio > 1.0:
        return math.inf
    unit = np.array([1.0, 0.0])
    lo, hi = 0.0, 1.0
    while not math.isfinite(_least_bound(hi, ratio, 1.0, unit)[0]):
        lo, hi = hi, 2.0 * hi
        if hi > 1e6:
            return math.inf
    while hi - lo > 1e-3 * hi:
        mid = 0.5 * (lo + hi)
        if math.isfinite(_least_bound(mid, ratio, 1.0, unit)[0]):
            hi = mid
        else:
            lo = mid
    return hi


# -- a run's view ------------------------------------------------------------------------

def super_twisting_gains(controller) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """(k_sqrt, k_int, perturbation_bound) in torque units, per joint, of a fixed-gain
    super-twisting law (one with fields ``k_sqrt``, ``k_int`` and ``perturbation_bound``);
    None for any other law, or one whose perturbation bound is not given."""
    if not all(hasattr(controller, f) for f in ("k_sqrt", "k_int", "perturbation_bound")):
        return None
    if controller.perturbation_bound is None:
        return None
    return controller.k_sqrt, controller.k_int, controller.perturbation_bound


@dataclass(frozen=True)
class JointReaching:
    """One joint's reaching view (`reaching`)."""

    joint: int
    #: the band's half-width: |s| <= band (the scenario's ``[metrics] threshold``)
    band: float
    #: s: when |s| entered the band for good; nan if it never stays
    time: float
    s0: float
    #: the super-twisting bound (`sta_reaching_bound`), None for other laws
    bound: StaBound | None = None


def reaching(scenario, label: str, result) -> list[JointReaching]:
    """Each joint's reaching time into the band of ``scenario`` (``[metrics]
    threshold``) and, for a fixed-gain super-twisting law given its perturbation bound,
    the Moreno–Osorio bound at the run's initial state (module docstring)."""
    from smcarm.metrics import reaching_time
    from smcarm.model.arm import Arm

    band = scenario.metrics.threshold
    n = result.n_joints
    controller = scenario.controllers[label]
    plant = scenario.plant
    st = None
    if isinstance(plant, Arm):
        torque = controller.in_torque_units(plant)
        got = super_twisting_gains(torque)
        if got is not None:
            k1, k2, L = (np.asarray(v.broadcast(name, x, n), dtype=float)
                         for name, x in zip(("k_sqrt", "k_int", "perturbation_bound"), got))
            m = np.diag(plant.mass_matrix(result.q[0]))
            st = (k1 / m, k2 / m, L / m)
    t, s = result.t, result.s
    out = []
    for j in range(n):
        bound = None
        if st is not None and t.size > 1:
            k1, k2, L = (x[j] for x in st)
            ds0 = (s[1, j] - s[0, j]) / (t[1] - t[0])
            s0 = float(s[0, j])
            x2 = ds0 + k1 * math.copysign(math.sqrt(abs(s0)), s0)
            bound = sta_reaching_bound(k1, k2, L, s0, x2)
        out.append(JointReaching(j + 1, band, reaching_time(t, s[:, j], band),
                                 float(s[0, j]), bound))
    return out


#: θ* is the least-squares fit of minimum norm with the basis's singular values below
#: this fraction of the largest left out: the Gaussian sets overlap (σ = π/4 spans
#: three centres), so the plain fit is ill-determined (weights of 10³ that cancel).
IDEAL_RCOND = 1e-2


@dataclass(frozen=True)
class LyapunovTrace:
    """The composite Lyapunov function of an adaptive fuzzy law along a run
    (`composite_lyapunov`)."""

    t: np.ndarray
    #: V = V_s + V_theta
    V: np.ndarray
    #: ½ sᵀ M(q) s
    V_s: np.ndarray
    #: ½ Σ Γ_i |θ_i − θ*_i|²
    V_theta: np.ndarray
    #: the ideal weights θ*, (n, basis size)
    theta_star: np.ndarray
    #: RMS of F − θ*ᵀξ over the run: what the basis cannot represent (4.26's ω)
    residual: np.ndarray
    #: fraction of output intervals on which V rises (after ``since``)
    rising: float
    #: the largest rise of V over one output interval, and when it ended
    largest_rise: float
    largest_rise_at: float
    since: float


def composite_lyapunov(scenario, label: str, result, since: float = 0.0) -> LyapunovTrace | None:
    """The composite Lyapunov function V = ½ sᵀ M(q) s + ½ Σ Γ_i |θ̃_i|² (the thesis's
    4.17) along ``result``, a run of an
    adaptive fuzzy law (fields ``basis`` and ``gamma``); None for any other law or a
    plant that is not an `smcarm.Arm`. M is the plant's; θ̃ against the least-squares
    weights of the friction the run met (module docstring). ``rising``: the share of
    output intervals after ``since`` on which V grows by more than rounding."""
    from smcarm.model.arm import Arm

    controller = scenario.controllers[label]
    plant = scenario.plant
    if not (hasattr(controller, "basis") and hasattr(controller, "gamma")
            and isinstance(plant, Arm)):
        return None
    # V along the run is the same for every `since`: computed once per result, plant
    # and controller (a report draws it and tabulates it)
    key = ("composite lyapunov", plant.pack().tobytes(), repr(controller))
    if key not in result._metrics:
        got = _composite_lyapunov(controller, plant, result)
        if got is None:
            return None
        for a in got:
            a.setflags(write=False)
        result._metrics[key] = got
    V, V_s, V_theta, star, residual = result._metrics[key]
    dV = np.diff(V)
    late = result.t[1:] > since
    tol = 1e-12 * max(float(np.max(np.abs(V))), 1e-300)
    rises = dV[late] > tol
    k = int(np.argmax(np.where(late, dV, -np.inf)))
    return LyapunovTrace(result.t, V, V_s, V_theta, star, residual,
                         float(np.mean(rises)) if rises.size else math.nan,
                         float(dV[k]), float(result.t[k + 1]), since)


def _composite_lyapunov(controller, plant, result):
    """(V, V_s, V_theta, θ*, residual) of `composite_lyapunov`; None where the run's state
    does not hold the weights θ."""
    n = result.n_joints
    torque = controller.in_torque_units(plant)
    gamma = np.asarray(v.broadcast("gamma", torque.gamma, n), dtype=float)
    basis = controller.basis
    size = basis.size
    block = controller.state_slices(n).get("theta")
    if block is None or result.controller_state.shape[1] != controller.state_size(n):
        return None
    theta = result.controller_state[:, block].reshape(result.t.size, n, size)
    V_s = np.empty(result.t.size)
    for i in range(result.t.size):
        s = result.s[i]
        V_s[i] = 0.5 * s @ plant.mass_matrix(result.q[i]) @ s
    star = np.empty((n, size))
    residual = np.empty(n)
    for j in range(n):
        xi = basis.basis(result.dq[:, j])
        star[j], *_ = np.linalg.lstsq(xi, result.friction[:, j], rcond=IDEAL_RCOND)
        residual[j] = math.sqrt(np.mean((result.friction[:, j] - xi @ star[j]) ** 2))
    V_theta = 0.5 * np.einsum("j,tjk->t", gamma, (theta - star[None]) ** 2)
    return V_s + V_theta, V_s, V_theta, star, residual
