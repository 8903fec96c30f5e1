"""Bounded joint torque disturbance tau_d(t), per joint.

Kinds: ``"none"``, ``"constant"`` (tau_d = a), ``"sinusoid"`` (a sin(2π f t + φ)),
``"step"`` (a for t >= t0), and ``"noise"``: band-limited noise made of
`NOISE_TERMS` sinusoids with frequencies spread over (0, f] and random phases,
scaled so that |tau_d,i(t)| <= a_i always. The noise is a deterministic function of
``seed`` and t, so a run can be repeated exactly and evaluated at any solver stage. It
is evaluated as its sinusoids' phasors on a grid of 64 points per period of f, rotated
from point to point and restarted from sin and cos every 64 points, times the Taylor
series of the rotation from the nearest grid point to t: the sum of the sines to
rounding (1e-15), at a small part of the cost of sixteen sines per joint and stage.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from smcarm import _checks as v
from smcarm._jit import kernel
from smcarm._packing import joint_at, pack, starts

KINDS = {"none": 0, "constant": 1, "sinusoid": 2, "step": 3, "noise": 4}
NONE, CONSTANT, SINUSOID, STEP, NOISE = range(5)
NOISE_TERMS = 16
#: The noise's phasors are kept on a grid of GRID_PER_PERIOD points per period of the
#: band edge, restarted from sin and cos every ANCHOR points.
GRID_PER_PERIOD = 64
ANCHOR = 64
#: The packed parameters' blocks, as (name, entries per joint, scalar entries): the
#: kind, n, the frequency (Hz), the phase (sinusoid) or start (step), the amplitudes.
PACK = (("kind", 0, 1), ("joints", 0, 1), ("frequency", 0, 1), ("phase_or_start", 0, 1),
        ("amplitude", 1, 0))
#: For noise, then: the terms' frequencies (Hz), their phases (joint-major), the
#: grid's spacing Δ (s), 2π × the frequencies, the rotation (cos, sin of omega Δ per
#: term); then the cache: the grid index g whose phasors are held, the time t whose
#: offsets are held, the offsets (cos, sin of omega (t - gΔ) per term), the phasors
#: (cos, sin of the phase at gΔ, per joint and term).
NOISE = (("terms_frequency", 0, NOISE_TERMS), ("terms_phase", NOISE_TERMS, 0),
         ("spacing", 0, 1), ("omega", 0, NOISE_TERMS), ("rotation", 0, 2 * NOISE_TERMS),
         ("grid", 0, 1), ("time", 0, 1), ("offset", 0, 2 * NOISE_TERMS),
         ("phasor", 2 * NOISE_TERMS, 0))
(D_KIND, D_JOINTS, D_FREQUENCY, D_PHASE, D_AMPLITUDE, D_TERMS_FREQUENCY, D_TERMS_PHASE,
 D_SPACING, D_OMEGA, D_ROTATION, D_GRID, D_TIME, D_OFFSET, D_PHASOR,
 D_END) = starts(PACK + NOISE).values()


@kernel  # not inlined: called once per grid point, and inlined at every call site of
# joint_disturbance it would multiply the compiled code (and the first compile's time)
def _move_phasors(dp, g, n):
    """Set the held phasors to grid point g: the phasors of g are those of its anchor
    a (ANCHOR ⌊g / ANCHOR⌋, from sin and cos) rotated g - a times, one rotation at a
    time, so they are one function of g whichever point was held before (from a
    held point of the same block the same rotations continue)."""
    m = NOISE_TERMS
    po, so, oo, ro = (joint_at(D_TERMS_PHASE, n), joint_at(D_SPACING, n), joint_at(D_OMEGA, n),
                      joint_at(D_ROTATION, n))
    go, zo = joint_at(D_GRID, n), joint_at(D_PHASOR, n)
    a = ANCHOR * math.floor(g / ANCHOR)
    held = dp[go]
    if held == held and a <= held <= g:  # not NaN: the chain of this block goes on
        steps = int(g - held)
    else:
        ta = a * dp[so]
        for j in range(n):
            for k in range(m):
                theta = dp[oo + k] * ta + dp[po + j * m + k]
                dp[zo + 2 * (j * m + k)] = math.cos(theta)
                dp[zo + 2 * (j * m + k) + 1] = math.sin(theta)
        steps = int(g - a)
    for _ in range(steps):
        for k in range(m):
            c, s = dp[ro + 2 * k], dp[ro + 2 * k + 1]
            for j in range(n):
                i = zo + 2 * (j * m + k)
                x, y = dp[i], dp[i + 1]
                dp[i] = x * c - y * s
                dp[i + 1] = x * s + y * c
    dp[go] = g


@kernel  # not inlined (as `_move_phasors`): one call per joint and stage
def _noise_mean(dp, t, n, j):
    """The mean over the NOISE_TERMS terms of sin(omega_k t + phase_jk), as
    Im(phasor(g) × e^(i omega_k δ)) with g the grid point nearest t and δ = t - gΔ,
    |omega_k δ| <= π / GRID_PER_PERIOD, where e^(i x) is its Taylor series to x^10 (a
    truncation below 1e-22: exact to rounding). The offsets are held for the last t
    (every joint of one stage reads them) and the phasors for the last g, in the
    packed vector itself (`NOISE`); both are caches of a function of t."""
    m = NOISE_TERMS
    so, oo, go, to = joint_at(D_SPACING, n), joint_at(D_OMEGA, n), joint_at(D_GRID, n), joint_at(D_TIME, n)
    wo, zo = joint_at(D_OFFSET, n), joint_at(D_PHASOR, n)
    if t != dp[to]:
        spacing = dp[so]
        g = math.floor(t / spacing + 0.5)
        if g != dp[go]:
            _move_phasors(dp, g, n)
        delta = t - g * spacing
        for k in range(m):
            x = dp[oo + k] * delta
            x2 = x * x
            dp[wo + 2 * k] = 1.0 + x2 * (-1.0 / 2.0 + x2 * (1.0 / 24.0 + x2 * (
                -1.0 / 720.0 + x2 * (1.0 / 40320.0 - x2 / 3628800.0))))
            dp[wo + 2 * k + 1] = x * (1.0 + x2 * (-1.0 / 6.0 + x2 * (1.0 / 120.0 + x2 * (
                -1.0 / 5040.0 + x2 / 362880.0))))
        dp[to] = t
    acc = 0.0
    zj = zo + 2 * m * j
    for k in range(m):
        acc += dp[zj + 2 * k] * dp[wo + 2 * k + 1] + dp[zj + 2 * k + 1] * dp[wo + 2 * k]
    return acc / m


@kernel(inline="always")
def joint_disturbance(dp, t, n, j):
    """tau_d of joint j of n at time t, for packed ``dp`` (`Disturbance.pack`). For
    noise, ``dp`` holds a cache that this call updates (`_noise_mean`)."""
    kind = int(dp[joint_at(D_KIND, n)])
    if kind == NONE:
        return 0.0
    a = dp[joint_at(D_AMPLITUDE, n) + j]
    if kind == CONSTANT:
        return a
    if kind == SINUSOID:
        return a * math.sin(2.0 * math.pi * dp[joint_at(D_FREQUENCY, n)] * t
                            + dp[joint_at(D_PHASE, n)])
    if kind == STEP:
        return a if t >= dp[joint_at(D_PHASE, n)] else 0.0
    return a * _noise_mean(dp, t, n, j)


@kernel(inline="always")
def disturbance_torque(dp, t, d):
    """Disturbance torques tau_d(t) into d, for packed ``dp`` (`Disturbance.pack`)."""
    n = d.shape[0]
    for j in range(n):
        d[j] = joint_disturbance(dp, t, n, j)


@dataclass(frozen=True, kw_only=True)
class Disturbance:
    """Joint torque disturbance; ``amplitude`` (N·m, signed) per joint bounds |tau_d| by |amplitude|."""

    kind: str = "none"
    amplitude: float | tuple[float, ...] = v.per_joint_field(0.0)
    frequency: float = 1.0
    phase: float = 0.0
    start: float = 0.0
    seed: int = 0

    def __post_init__(self):
        v.choice("kind", self.kind, tuple(KINDS))
        object.__setattr__(self, "amplitude", v.per_joint("amplitude", self.amplitude))
        object.__setattr__(self, "frequency", v.positive("frequency", self.frequency))
        object.__setattr__(self, "phase", v.finite("phase", self.phase))
        object.__setattr__(self, "start", v.nonnegative("start", self.start))
        object.__setattr__(self, "seed", v.integer("seed", self.seed))

    def pack(self, n: int) -> np.ndarray:
        """The packed parameter vector of the compiled kernel, for n joints. For noise
        it ends in a cache the kernel writes: one vector per run (or thread)."""
        amplitude = v.broadcast("disturbance.amplitude", self.amplitude, n)
        head = dict(kind=KINDS[self.kind], joints=n, frequency=self.frequency,
                    phase_or_start=self.start if self.kind == "step" else self.phase,
                    amplitude=amplitude)
        if self.kind != "noise":  # a generator costs ~50 µs: only where it is used
            return pack(PACK, n, **head)
        m = NOISE_TERMS
        # joint j's phases are drawn as they were for two joints, so the thesis
        # arm's noise is unchanged
        rng = np.random.default_rng(self.seed)
        f = self.frequency * (np.arange(m) + rng.random(m)) / m
        phase = rng.uniform(0.0, 2.0 * math.pi, n * m)
        spacing = 1.0 / (GRID_PER_PERIOD * self.frequency)
        omega = 2.0 * math.pi * f
        rotation = np.column_stack([np.cos(omega * spacing), np.sin(omega * spacing)])
        return pack(PACK + NOISE, n, **head, terms_frequency=f, terms_phase=phase,
                    spacing=spacing, omega=omega, rotation=rotation,
                    grid=np.nan, time=np.nan,  # nothing held yet
                    offset=np.zeros(2 * m), phasor=np.zeros(2 * n * m))

    def torque(self, t: float, n: int) -> np.ndarray:
        """tau_d(t), shape (n,)."""
        d = np.empty(n)
        disturbance_torque(self.pack(n), v.finite("t", t), d)
        return d
