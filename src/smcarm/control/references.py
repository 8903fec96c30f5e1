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

from smcarm import _validate as v
from smcarm._jit import kernel
from smcarm.model.kinematics import ELBOWS, SINGULAR_TOL, cartesian_to_joint, cartesian_to_joint_kernel

SIZE = 16
SINUSOID, STEP, QUINTIC, CIRCLE, LINE = range(5)


@kernel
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


@kernel
def reference(rp, t):
    """(qd1, qd2, dqd1, dqd2, ddqd1, ddqd2) at time ``t``."""
    kind = int(rp[0])
    if kind == SINUSOID:
        a1, a2, w1, w2, p1, p2, o1, o2 = rp[1], rp[2], rp[3], rp[4], rp[5], rp[6], rp[7], rp[8]
        x1, x2 = w1 * t + p1, w2 * t + p2
        s1, c1 = math.sin(x1), math.cos(x1)
        if x2 == x1:  # the thesis's case: one angle for both joints
            s2, c2 = s1, c1
        else:
            s2, c2 = math.sin(x2), math.cos(x2)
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


@kernel
def cartesian_path(rp, t):
    """End-effector (x, y, dx, dy, ddx, ddy) of a Cartesian reference."""
    kind = int(rp[0])
    if kind == CIRCLE:
        cx, cy, radius, w, phase = rp[1], rp[2], rp[3], rp[4], rp[5]
        a = w * t + phase
        c, s = math.cos(a), math.sin(a)
        return (cx + radius * c, cy + radius * s, -radius * w * s, radius * w * c,
                -radius * w * w * c, -radius * w * w * s)
    s, ds, dds = quintic_profile(t, rp[5], rp[6])
    dx, dy = rp[3] - rp[1], rp[4] - rp[2]
    return rp[1] + dx * s, rp[2] + dy * s, dx * ds, dy * ds, dx * dds, dy * dds


@kernel
def cartesian_reference(rp, t):
    """Joint reference of a Cartesian path through IK and the Jacobian (SPEC §2).

    Lengths and elbow branch sit at rp[12:15]; an unreachable or singular point
    gives NaN, which the simulator reports as divergence (paths are checked when
    packed, so this only guards the kernel)."""
    x, y, dx, dy, ddx, ddy = cartesian_path(rp, t)
    r = cartesian_to_joint_kernel(rp[12], rp[13], x, y, dx, dy, ddx, ddy, rp[14], SINGULAR_TOL)
    if r[6] != 0:
        return math.nan, math.nan, math.nan, math.nan, math.nan, math.nan
    return r[0], r[1], r[2], r[3], r[4], r[5]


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


class Cartesian(Reference):
    """A task-space path followed through inverse kinematics on one elbow branch."""

    def _path(self) -> list[float]:
        raise NotImplementedError

    def _params(self, arm):
        if arm is None:
            raise ValueError(f"{type(self).__name__}.pack needs the arm (its link lengths)")
        v.choice("elbow", self.elbow, tuple(ELBOWS))
        params = self._path()
        params += [0.0] * (11 - len(params)) + [*arm.lengths, ELBOWS[self.elbow]]
        # check the whole path once, so that the compiled loop never meets a bad point
        rp = np.zeros(SIZE)
        rp[0], rp[1:1 + len(params)] = self.kind, params
        for t in np.linspace(0.0, self._check_span(), 2001):
            x, y, dx, dy, ddx, ddy = cartesian_path(rp, t)
            cartesian_to_joint(arm.lengths, (x, y), (dx, dy), (ddx, ddy), self.elbow)
        return params

    def _check_span(self) -> float:
        raise NotImplementedError


@dataclass(frozen=True, kw_only=True)
class CartesianCircle(Cartesian):
    """End effector on a circle: centre (m), radius (m), angular rate (rad/s), phase."""

    kind: ClassVar[int] = CIRCLE
    centre: tuple[float, float] = (1.0, 0.6)
    radius: float = 0.3
    rate: float = 1.0
    phase: float = 0.0
    elbow: str = "down"

    def __post_init__(self):
        object.__setattr__(self, "centre", v.pair("centre", self.centre))
        object.__setattr__(self, "radius", v.positive("radius", self.radius))
        object.__setattr__(self, "rate", v.finite("rate", self.rate))
        object.__setattr__(self, "phase", v.finite("phase", self.phase))
        v.choice("elbow", self.elbow, tuple(ELBOWS))

    def _path(self):
        return [*self.centre, self.radius, self.rate, self.phase]

    def _check_span(self):
        return 2.0 * math.pi / abs(self.rate) if self.rate else 0.0


@dataclass(frozen=True, kw_only=True)
class CartesianLine(Cartesian):
    """Rest-to-rest straight line from ``start`` to ``end`` (m) over
    [``t0``, ``t0 + duration``] (s), with a quintic time law."""

    kind: ClassVar[int] = LINE
    start: tuple[float, float] = (1.2, 0.3)
    end: tuple[float, float] = (0.6, 1.0)
    t0: float = 0.0
    duration: float = 2.0
    elbow: str = "down"

    def __post_init__(self):
        object.__setattr__(self, "start", v.pair("start", self.start))
        object.__setattr__(self, "end", v.pair("end", self.end))
        object.__setattr__(self, "t0", v.nonnegative("t0", self.t0))
        object.__setattr__(self, "duration", v.positive("duration", self.duration))
        v.choice("elbow", self.elbow, tuple(ELBOWS))

    def _path(self):
        return [*self.start, *self.end, self.t0, self.duration]

    def _check_span(self):
        return self.t0 + self.duration


REFERENCES = {"sinusoid": Sinusoid, "step": Step, "quintic": Quintic,
              "cartesian-circle": CartesianCircle, "cartesian-line": CartesianLine}
