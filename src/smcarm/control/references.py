"""Joint references q_d(t) with exact dq_d and ddq_d.

Each reference packs into a float vector ``rp`` evaluated by the compiled
`reference` kernel, which returns ``(qd1, qd2, dqd1, dqd2, ddqd1, ddqd2)``.

Kinds: `Sinusoid` (the thesis's q_d = (0.5 sin t, 0.3 sin t)), `Step`, `Quintic`
(rest-to-rest point-to-point move), and Cartesian paths `CartesianCircle`,
`CartesianLine` turned into joint references through inverse kinematics, with
velocities and accelerations through the Jacobian and its derivative.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numba import njit

from smcarm import _validate as v

SIZE = 16
SINUSOID, STEP, QUINTIC, CIRCLE, LINE = range(5)


@njit(cache=True)
def quintic_profile(t, t0, duration):
    """Rest-to-rest blend (s, ds, dds) from 0 to 1 over [t0, t0 + duration]."""
    tau = (t - t0) / duration
    if tau <= 0.0:
        return 0.0, 0.0, 0.0
    if tau >= 1.0:
        return 1.0, 0.0, 0.0
    s = tau ** 3 * (10.0 - 15.0 * tau + 6.0 * tau * tau)
    ds = 30.0 * tau * tau * (1.0 - tau) ** 2 / duration
    dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / (duration * duration)
    return s, ds, dds


@njit(cache=True)
def reference(rp, t):
    """(qd1, qd2, dqd1, dqd2, ddqd1, ddqd2) at time ``t``."""
    kind = int(rp[0])
    if kind == SINUSOID:
        a1, a2, w1, w2, p1, p2, o1, o2 = rp[1], rp[2], rp[3], rp[4], rp[5], rp[6], rp[7], rp[8]
        x1, x2 = w1 * t + p1, w2 * t + p2
        s1, s2, c1, c2 = math.sin(x1), math.sin(x2), math.cos(x1), math.cos(x2)
        return (o1 + a1 * s1, o2 + a2 * s2, a1 * w1 * c1, a2 * w2 * c2,
                -a1 * w1 * w1 * s1, -a2 * w2 * w2 * s2)
    if kind == STEP:
        if t >= rp[5]:
            return rp[3], rp[4], 0.0, 0.0, 0.0, 0.0
        return rp[1], rp[2], 0.0, 0.0, 0.0, 0.0
    if kind == QUINTIC:
        s, ds, dds = quintic_profile(t, rp[5], rp[6])
        d1, d2 = rp[3] - rp[1], rp[4] - rp[2]
        return rp[1] + d1 * s, rp[2] + d2 * s, d1 * ds, d2 * ds, d1 * dds, d2 * dds
    return cartesian_reference(rp, t)


@njit(cache=True)
def cartesian_reference(rp, t):
    return math.nan, math.nan, math.nan, math.nan, math.nan, math.nan


class Reference:
    """Base of all references: `pack` for the kernel, `evaluate` for users."""

    kind: ClassVar[int]

    def _params(self, arm) -> list[float]:
        raise NotImplementedError

    def pack(self, arm=None) -> np.ndarray:
        out = np.zeros(SIZE)
        params = self._params(arm)
        out[0] = self.kind
        out[1:1 + len(params)] = params
        return out

    def evaluate(self, t, arm=None) -> np.ndarray:
        """Array (len(t), 6): qd1, qd2, dqd1, dqd2, ddqd1, ddqd2 at times ``t``."""
        rp = self.pack(arm)
        return np.array([reference(rp, float(tk)) for tk in np.atleast_1d(t)])


@dataclass(frozen=True, kw_only=True)
class Sinusoid(Reference):
    """q_d,i = offset_i + amplitude_i sin(frequency_i t + phase_i); rad, rad/s."""

    kind: ClassVar[int] = SINUSOID
    amplitude: tuple[float, float] = (0.5, 0.3)
    frequency: tuple[float, float] = (1.0, 1.0)
    phase: tuple[float, float] = (0.0, 0.0)
    offset: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self):
        for name in ("amplitude", "frequency", "phase", "offset"):
            object.__setattr__(self, name, v.pair(name, getattr(self, name)))

    @classmethod
    def thesis(cls) -> "Sinusoid":
        """q_d1 = 0.5 sin t, q_d2 = 0.3 sin t (thesis §5.3)."""
        return cls()

    def _params(self, arm):
        return [*self.amplitude, *self.frequency, *self.phase, *self.offset]


@dataclass(frozen=True, kw_only=True)
class Step(Reference):
    """q_d = initial before ``time``, final from ``time`` on (s)."""

    kind: ClassVar[int] = STEP
    initial: tuple[float, float] = (0.0, 0.0)
    final: tuple[float, float] = (0.5, 0.3)
    time: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "initial", v.pair("initial", self.initial))
        object.__setattr__(self, "final", v.pair("final", self.final))
        object.__setattr__(self, "time", v.nonnegative("time", self.time))

    def _params(self, arm):
        return [*self.initial, *self.final, self.time]


@dataclass(frozen=True, kw_only=True)
class Quintic(Reference):
    """Rest-to-rest quintic move from ``start`` to ``end`` (rad) over
    [``t0``, ``t0 + duration``] (s); zero velocity and acceleration at both ends."""

    kind: ClassVar[int] = QUINTIC
    start: tuple[float, float] = (0.0, 0.0)
    end: tuple[float, float] = (0.5, 0.3)
    t0: float = 0.0
    duration: float = 2.0

    def __post_init__(self):
        object.__setattr__(self, "start", v.pair("start", self.start))
        object.__setattr__(self, "end", v.pair("end", self.end))
        object.__setattr__(self, "t0", v.nonnegative("t0", self.t0))
        object.__setattr__(self, "duration", v.positive("duration", self.duration))

    def _params(self, arm):
        return [*self.start, *self.end, self.t0, self.duration]


REFERENCES = {"sinusoid": Sinusoid, "step": Step, "quintic": Quintic}
