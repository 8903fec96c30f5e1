"""Bounded joint torque disturbance tau_d(t) (SPEC §1).

Kinds: ``"none"``, ``"constant"`` (tau_d = a), ``"sinusoid"`` (a sin(2π f t + φ)),
``"step"`` (a for t >= t0), and ``"noise"``: band-limited noise made of
`NOISE_TERMS` sinusoids with frequencies spread over (0, f] and random phases,
scaled so that |tau_d,i(t)| <= a_i always. The noise is a deterministic function of
``seed``, so a run can be repeated exactly and evaluated at any solver stage.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from smcarm import _validate as v
from smcarm._jit import kernel

KINDS = {"none": 0, "constant": 1, "sinusoid": 2, "step": 3, "noise": 4}
NONE, CONSTANT, SINUSOID, STEP, NOISE = range(5)
NOISE_TERMS = 16
_HEAD = 5  # kind, a1, a2, frequency, phase-or-t0


@kernel(inline="always")
def disturbance_torque(dp, t):
    """Disturbance torques ``(d1, d2)`` at time ``t`` for packed ``dp``."""
    kind = int(dp[0])
    a1, a2 = dp[1], dp[2]
    if kind == NONE:
        return 0.0, 0.0
    if kind == CONSTANT:
        return a1, a2
    if kind == SINUSOID:
        s = math.sin(2.0 * math.pi * dp[3] * t + dp[4])
        return a1 * s, a2 * s
    if kind == STEP:
        if t >= dp[4]:
            return a1, a2
        return 0.0, 0.0
    n = NOISE_TERMS
    d1 = 0.0
    d2 = 0.0
    for k in range(n):
        w = 2.0 * math.pi * dp[_HEAD + k]
        d1 += math.sin(w * t + dp[_HEAD + n + k])
        d2 += math.sin(w * t + dp[_HEAD + 2 * n + k])
    return a1 * d1 / n, a2 * d2 / n


@dataclass(frozen=True, kw_only=True)
class Disturbance:
    """Joint torque disturbance; ``amplitude`` (N·m, signed) per joint bounds |tau_d| by |amplitude|."""

    kind: str = "none"
    amplitude: tuple[float, float] = (0.0, 0.0)
    frequency: float = 1.0
    phase: float = 0.0
    start: float = 0.0
    seed: int = 0

    def __post_init__(self):
        v.choice("kind", self.kind, tuple(KINDS))
        object.__setattr__(self, "amplitude", v.pair("amplitude", self.amplitude))
        object.__setattr__(self, "frequency", v.positive("frequency", self.frequency))
        object.__setattr__(self, "phase", v.finite("phase", self.phase))
        object.__setattr__(self, "start", v.nonnegative("start", self.start))
        object.__setattr__(self, "seed", v.integer("seed", self.seed))
        object.__setattr__(self, "_packed", self._pack())

    def pack(self) -> np.ndarray:
        """The packed parameter vector used by the compiled kernel (read-only)."""
        return self._packed

    def _pack(self) -> np.ndarray:
        out = np.zeros(_HEAD + 3 * NOISE_TERMS)
        out[:_HEAD] = (KINDS[self.kind], *self.amplitude, self.frequency,
                       self.start if self.kind == "step" else self.phase)
        if self.kind == "noise":  # a generator costs ~50 µs: only where it is used
            rng = np.random.default_rng(self.seed)
            out[_HEAD:_HEAD + NOISE_TERMS] = (self.frequency * (np.arange(NOISE_TERMS)
                                              + rng.random(NOISE_TERMS)) / NOISE_TERMS)
            out[_HEAD + NOISE_TERMS:] = rng.uniform(0.0, 2.0 * math.pi, 2 * NOISE_TERMS)
        out.setflags(write=False)
        return out

    def torque(self, t: float) -> np.ndarray:
        return np.array(disturbance_torque(self.pack(), v.finite("t", t)))
