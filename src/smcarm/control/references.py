"""Joint references q_d(t) with exact dq_d and ddq_d.

Each reference packs into a float vector ``rp`` = (kind, n, parameters...) evaluated
by the compiled `reference` kernel, which writes q_d, dq_d and ddq_d of the n joints
into ``ref[0:n]``, ``ref[n:2n]`` and ``ref[2n:3n]``. Per-joint parameters are a
number for every joint or one number per joint.

Kinds: `Sinusoid` (the thesis's q_d = (0.5 sin t, 0.3 sin t)), `Step`, `Quintic`
(rest-to-rest point-to-point move), and Cartesian paths `CartesianCircle`,
`CartesianLine` turned into joint references through inverse kinematics, with
velocities and accelerations through the Jacobian and its derivative (the planar
two-link arm's closed-form IK).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from smcarm import _checks as v
from smcarm._jit import kernel
from smcarm.model.kinematics import ELBOWS, SINGULAR_TOL, cartesian_to_joint, cartesian_to_joint_kernel

P = 2  # parameters start after (kind, n)
SINUSOID, STEP, QUINTIC, CIRCLE, LINE, PIECEWISE = range(6)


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
def reference(rp, t, ref):
    """q_d, dq_d, ddq_d at time ``t`` into ref[0:n], ref[n:2n], ref[2n:3n]."""
    kind = int(rp[0])
    n = int(rp[1])
    if kind == SINUSOID:
        # amplitude[n], frequency[n], phase[n], offset[n]
        x_prev = math.nan
        s = c = 0.0
        for j in range(n):
            a, w = rp[P + j], rp[P + n + j]
            x = w * t + rp[P + 2 * n + j]
            if x != x_prev:  # the thesis's joints share one angle: one sin, one cos
                s, c = math.sin(x), math.cos(x)
                x_prev = x
            ref[j] = rp[P + 3 * n + j] + a * s
            ref[n + j] = a * w * c
            ref[2 * n + j] = -a * w * w * s
    elif kind == STEP:
        # initial[n], final[n], time
        k = P + n if t >= rp[P + 2 * n] else P
        for j in range(n):
            ref[j] = rp[k + j]
            ref[n + j] = 0.0
            ref[2 * n + j] = 0.0
    elif kind == QUINTIC:
        # start[n], end[n], t0, duration
        s, ds, dds = quintic_profile(t, rp[P + 2 * n], rp[P + 2 * n + 1])
        for j in range(n):
            d = rp[P + n + j] - rp[P + j]
            ref[j] = rp[P + j] + d * s
            ref[n + j] = d * ds
            ref[2 * n + j] = d * dds
    elif kind == PIECEWISE:
        piecewise_reference(rp, t, n, ref)
    else:
        r = cartesian_reference(rp, t)
        ref[0], ref[1], ref[n], ref[n + 1], ref[2 * n], ref[2 * n + 1] = r


@kernel
def piecewise_reference(rp, t, n, ref):
    """A `JointTrajectory`: m segments of degree d, breaks at rp[P+2 : P+3+m], then
    segment i's coefficients of joint j (ascending powers of t - breaks[i]) at
    rp[c + (i n + j)(d + 1)]. Before the first break it holds the first point, after
    the last the last, at rest; the segment is found by bisection."""
    m = int(rp[P])
    d = int(rp[P + 1])
    b = P + 2
    c = b + m + 1
    rest = t < rp[b] or t > rp[b + m]
    if t < rp[b]:
        i, tau = 0, 0.0
    elif t >= rp[b + m]:
        i, tau = m - 1, rp[b + m] - rp[b + m - 1]
    else:
        lo, hi = 0, m - 1
        while lo < hi:  # the last segment whose break is <= t
            mid = (lo + hi + 1) // 2
            if rp[b + mid] <= t:
                lo = mid
            else:
                hi = mid - 1
        i, tau = lo, t - rp[b + lo]
    for j in range(n):
        k0 = c + (i * n + j) * (d + 1)
        q = rp[k0 + d]
        dq = d * rp[k0 + d] if d >= 1 else 0.0
        ddq = d * (d - 1) * rp[k0 + d] if d >= 2 else 0.0
        for k in range(d - 1, -1, -1):
            q = q * tau + rp[k0 + k]
            if k >= 1:
                dq = dq * tau + k * rp[k0 + k]
            if k >= 2:
                ddq = ddq * tau + k * (k - 1) * rp[k0 + k]
        ref[j] = q
        ref[n + j] = 0.0 if rest else dq
        ref[2 * n + j] = 0.0 if rest else ddq


@kernel
def cartesian_path(rp, t):
    """End-effector (x, y, dx, dy, ddx, ddy) of a Cartesian reference."""
    kind = int(rp[0])
    if kind == CIRCLE:
        cx, cy, radius, w, phase = rp[P], rp[P + 1], rp[P + 2], rp[P + 3], rp[P + 4]
        a = w * t + phase
        c, s = math.cos(a), math.sin(a)
        return (cx + radius * c, cy + radius * s, -radius * w * s, radius * w * c,
                -radius * w * w * c, -radius * w * w * s)
    s, ds, dds = quintic_profile(t, rp[P + 4], rp[P + 5])
    dx, dy = rp[P + 2] - rp[P], rp[P + 3] - rp[P + 1]
    return rp[P] + dx * s, rp[P + 1] + dy * s, dx * ds, dy * ds, dx * dds, dy * dds


#: Where a Cartesian reference keeps the arm's link lengths and elbow sign.
ARM_AT = P + 11


@kernel
def cartesian_reference(rp, t):
    """Joint reference of a Cartesian path through IK and the Jacobian (thesis 3.24–3.28).

    Lengths and elbow branch sit at rp[ARM_AT:ARM_AT+3]; an unreachable or singular
    point gives NaN, which the simulator reports as divergence (paths are checked
    when packed, so this only guards the kernel)."""
    x, y, dx, dy, ddx, ddy = cartesian_path(rp, t)
    a = ARM_AT
    r = cartesian_to_joint_kernel(rp[a], rp[a + 1], x, y, dx, dy, ddx, ddy, rp[a + 2], SINGULAR_TOL)
    if r[6] != 0:
        return math.nan, math.nan, math.nan, math.nan, math.nan, math.nan
    return r[0], r[1], r[2], r[3], r[4], r[5]


class Reference:
    """Base of all references: `pack` for the kernel, `evaluate` for users."""

    kind: ClassVar[int]

    def _params(self, arm, n: int) -> list[float]:
        raise NotImplementedError

    def _broadcast(self, name, n):
        return v.broadcast(f"reference.{name}", getattr(self, name), n)

    def pack(self, arm=None, n: int | None = None) -> np.ndarray:
        """(kind, n, parameters) for the kernel; n from ``arm`` (default 2)."""
        n = n if n is not None else (arm.n_joints if arm is not None else 2)
        return np.array([self.kind, n, *self._params(arm, n)], dtype=float)

    def evaluate(self, t, arm=None, n: int | None = None) -> np.ndarray:
        """Array (len(t), 3n): q_d (n), dq_d (n), ddq_d (n) at times ``t``."""
        rp = self.pack(arm, n)
        n = int(rp[1])
        out = np.empty((np.size(t), 3 * n))
        for k, tk in enumerate(np.atleast_1d(t)):
            reference(rp, float(tk), out[k])
        return out


@dataclass(frozen=True, kw_only=True)
class Sinusoid(Reference):
    """q_d,i = offset_i + amplitude_i sin(frequency_i t + phase_i); rad, rad/s."""

    kind: ClassVar[int] = SINUSOID
    amplitude: float | tuple[float, ...] = v.per_joint_field((0.5, 0.3))
    frequency: float | tuple[float, ...] = v.per_joint_field(1.0)
    phase: float | tuple[float, ...] = v.per_joint_field(0.0)
    offset: float | tuple[float, ...] = v.per_joint_field(0.0)

    def __post_init__(self):
        for name in ("amplitude", "frequency", "phase", "offset"):
            object.__setattr__(self, name, v.per_joint(name, getattr(self, name)))

    @classmethod
    def thesis(cls) -> "Sinusoid":
        """q_d1 = 0.5 sin t, q_d2 = 0.3 sin t (thesis §5.3)."""
        return cls()

    def _params(self, arm, n):
        return [x for name in ("amplitude", "frequency", "phase", "offset")
                for x in self._broadcast(name, n)]


@dataclass(frozen=True, kw_only=True)
class Step(Reference):
    """q_d = initial before ``time``, final from ``time`` on (s)."""

    kind: ClassVar[int] = STEP
    initial: float | tuple[float, ...] = v.per_joint_field(0.0)
    final: float | tuple[float, ...] = v.per_joint_field((0.5, 0.3))
    time: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "initial", v.per_joint("initial", self.initial))
        object.__setattr__(self, "final", v.per_joint("final", self.final))
        object.__setattr__(self, "time", v.nonnegative("time", self.time))

    def _params(self, arm, n):
        return [*self._broadcast("initial", n), *self._broadcast("final", n), self.time]


@dataclass(frozen=True, kw_only=True)
class Quintic(Reference):
    """Rest-to-rest quintic move from ``start`` to ``end`` (rad) over
    [``t0``, ``t0 + duration``] (s); zero velocity and acceleration at both ends."""

    kind: ClassVar[int] = QUINTIC
    start: float | tuple[float, ...] = v.per_joint_field(0.0)
    end: float | tuple[float, ...] = v.per_joint_field((0.5, 0.3))
    t0: float = 0.0
    duration: float = 2.0

    def __post_init__(self):
        object.__setattr__(self, "start", v.per_joint("start", self.start))
        object.__setattr__(self, "end", v.per_joint("end", self.end))
        object.__setattr__(self, "t0", v.nonnegative("t0", self.t0))
        object.__setattr__(self, "duration", v.positive("duration", self.duration))

    def _params(self, arm, n):
        return [*self._broadcast("start", n), *self._broadcast("end", n), self.t0, self.duration]


class Cartesian(Reference):
    """A task-space path followed through inverse kinematics on one elbow branch."""

    def _path(self) -> list[float]:
        raise NotImplementedError

    def _params(self, arm, n):
        if arm is None:
            raise ValueError(f"{type(self).__name__}.pack needs the arm (its link lengths)")
        if not arm.is_two_link_planar:
            raise ValueError(f"reference.kind {type(self).__name__} follows a path through the "
                             f"planar two-link arm's inverse kinematics; this arm has "
                             f"{arm.n_joints} joints: use a joint-space reference (sinusoid, "
                             f"step, quintic)")
        v.choice("elbow", self.elbow, tuple(ELBOWS))
        params = self._path()
        params += [0.0] * (ARM_AT - P - len(params)) + [*arm.lengths, ELBOWS[self.elbow]]
        # check the whole path once, so that the compiled loop never meets a bad point
        rp = np.array([self.kind, n, *params], dtype=float)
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


@dataclass(frozen=True, kw_only=True, eq=False)
class Trajectory(Reference):
    """A joint trajectory given as piecewise polynomials in time
    (`smcarm.task.trajectory.JointTrajectory`): a task's waypoints after inverse
    kinematics and timing, or a recorded trajectory. Evaluated exactly in the
    compiled loop; at rest at its first point before it starts and at its last
    after it ends."""

    kind: ClassVar[int] = PIECEWISE
    trajectory: object

    def _params(self, arm, n):
        return list(self.pack(arm, n)[2:])

    def pack(self, arm=None, n: int | None = None) -> np.ndarray:
        """(kind, n, segments, degree, breaks, coefficients): the layout `_params`
        describes, joined as arrays (a planned task has thousands of coefficients)."""
        n = n if n is not None else (arm.n_joints if arm is not None else 2)
        tr = self.trajectory
        if tr.n_joints != n:
            raise ValueError(f"reference: the trajectory has {tr.n_joints} joints, the arm {n}")
        return np.concatenate([np.array([self.kind, n, tr.segments, tr.degree], dtype=float),
                               np.asarray(tr.breaks, dtype=float).ravel(),
                               np.asarray(tr.coefficients, dtype=float).ravel()])


REFERENCES = {"sinusoid": Sinusoid, "step": Step, "quintic": Quintic,
              "cartesian-circle": CartesianCircle, "cartesian-line": CartesianLine}
