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

KINDS = {"none": 0, "constant": 1, "sinusoid": 2, "step": 3, "noise": 4}
NONE, CONSTANT, SINUSOID, STEP, NOISE = range(5)
NOISE_TERMS = 16
#: Packed layout: kind, n, frequency, phase-or-t0, amplitude[n]; for noise then the
#: parts of `noise_layout`.
HEAD = 4
#: The noise's phasors are kept on a grid of GRID_PER_PERIOD points per period of the
#: band edge, restarted from sin and cos every ANCHOR points.
GRID_PER_PERIOD = 64
ANCHOR = 64


def noise_layout(n):
    """Offsets of the noise's parts in the packed vector, for n joints (plain Python:
    `pack` calls it, and the kernels compile the same function as `_noise_at`):

    ``frequency`` (NOISE_TERMS, Hz), ``phase`` (n × NOISE_TERMS, joint-major),
    ``spacing`` (the grid's Δ, s), ``omega`` (2π frequency), ``rotation`` (cos, sin
    of omega Δ per term), then the cache: ``grid`` (the index g whose phasors are
    held), ``time`` (the t whose offsets are held), ``offset`` (cos, sin of omega
    (t - gΔ) per term), ``phasor`` (cos, sin of the phase at gΔ, per joint and term),
    and ``end``."""
    m = NOISE_TERMS
    frequency = HEAD + n
    phase = frequency + m
    spacing = phase + n * m
    omega = spacing + 1
    rotation = omega + m
    grid = rotation + 2 * m
    time = grid + 1
    offset = time + 1
    phasor = offset + 2 * m
    end = phasor + 2 * n * m
    return frequency, phase, spacing, omega, rotation, grid, time, offset, phasor, end


_noise_at = kernel(inline="always")(noise_layout)


@kernel  # not inlined: called once per grid point, and inlined at every call site of
# joint_disturbance it would multiply the compiled code (and the first compile's time)
def _move_phasors(dp, g, n):
    """Set the held phasors to grid point g: the phasors of g are those of its anchor
    a (ANCHOR ⌊g / ANCHOR⌋, from sin and cos) rotated g - a times, one rotation at a
    time, so they are one function of g whichever point was held before (from a
    held point of the same block the same rotations continue)."""
    m = NOISE_TERMS
    _, po, so, oo, ro, go, _, _, zo, _ = _noise_at(n)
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
    packed vector itself (`noise_layout`); both are caches of a function of t."""
    m = NOISE_TERMS
    _, _, so, oo, _, go, to, wo, zo, _ = _noise_at(n)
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
    kind = int(dp[0])
    if kind == NONE:
        return 0.0
    if kind == CONSTANT:
        return dp[HEAD + j]
    if kind == SINUSOID:
        return dp[HEAD + j] * math.sin(2.0 * math.pi * dp[2] * t + dp[3])
    if kind == STEP:
        return dp[HEAD + j] if t >= dp[3] else 0.0
    return dp[HEAD + j] * _noise_mean(dp, t, n, j)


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
        layout = noise_layout(n)
        out = np.zeros(layout[-1] if self.kind == "noise" else HEAD + n)
        out[:HEAD + n] = (KINDS[self.kind], n, self.frequency,
                          self.start if self.kind == "step" else self.phase, *amplitude)
        if self.kind == "noise":  # a generator costs ~50 µs: only where it is used
            fo, po, so, oo, ro, go, to, _, _, _ = layout
            m = NOISE_TERMS
            # joint j's phases are drawn as they were for two joints, so the thesis
            # arm's noise is unchanged
            rng = np.random.default_rng(self.seed)
            f = self.frequency * (np.arange(m) + rng.random(m)) / m
            out[fo:fo + m] = f
            out[po:po + n * m] = rng.uniform(0.0, 2.0 * math.pi, n * m)
            spacing = 1.0 / (GRID_PER_PERIOD * self.frequency)
            out[so] = spacing
            out[oo:oo + m] = 2.0 * math.pi * f
            out[ro:ro + 2 * m:2] = np.cos(out[oo:oo + m] * spacing)
            out[ro + 1:ro + 2 * m:2] = np.sin(out[oo:oo + m] * spacing)
            out[go] = out[to] = np.nan  # nothing held yet
        return out

    def torque(self, t: float, n: int) -> np.ndarray:
        """tau_d(t), shape (n,)."""
        d = np.empty(n)
        disturbance_torque(self.pack(n), v.finite("t", t), d)
        return d
