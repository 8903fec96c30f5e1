"""Joint references q_d(t) with exact dq_d and ddq_d.

Each reference packs into a float vector ``rp`` = (kind, n, parameters...) evaluated
by the compiled `reference` kernel, which writes q_d, dq_d and ddq_d of the n joints
into ``ref[0:n]``, ``ref[n:2n]`` and ``ref[2n:3n]``. Each kind declares its
parameters' blocks (`HEAD`, then the class's ``BLOCKS``; `smcarm._packing`), and the
kernel reads them at the starts the declarations give. Per-joint parameters are a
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
from smcarm._packing import block, joint_at, pack, starts
from smcarm.model.kinematics import ELBOWS, SINGULAR_TOL, cartesian_to_joint, cartesian_to_joint_kernel

SINUSOID, STEP, QUINTIC, CIRCLE, LINE, PIECEWISE = range(6)

#: Every reference's first blocks, as (name, entries per joint, scalar entries); each
#: kind's own ``BLOCKS`` follow.
HEAD = (("kind", 0, 1), ("joints", 0, 1))
KIND_AT, JOINTS_AT = (starts(HEAD)[name][1] for name, *_ in HEAD)  # plain indices
SINUSOID_BLOCKS = (("amplitude", 1, 0), ("frequency", 1, 0), ("phase", 1, 0), ("offset", 1, 0))
STEP_BLOCKS = (("initial", 1, 0), ("final", 1, 0), ("time", 0, 1))
QUINTIC_BLOCKS = (("start", 1, 0), ("stop", 1, 0), ("t0", 0, 1), ("duration", 0, 1))
#: A Cartesian path's blocks end in the planar arm's link lengths and elbow sign.
ARM_BLOCKS = (("lengths", 0, 2), ("elbow", 0, 1))
CIRCLE_BLOCKS = (("centre", 0, 2), ("radius", 0, 1), ("rate", 0, 1), ("phase", 0, 1),
                 *ARM_BLOCKS)
LINE_BLOCKS = (("start", 0, 2), ("stop", 0, 2), ("t0", 0, 1), ("duration", 0, 1), *ARM_BLOCKS)
#: A piecewise trajectory's fixed blocks; its breaks (segments + 1) and coefficients
#: (segments × n × (degree + 1)) follow, sized at run time (`piecewise_reference`).
PIECEWISE_BLOCKS = (("segments", 0, 1), ("degree", 0, 1))
S_AMPLITUDE, S_FREQUENCY, S_PHASE, S_OFFSET, _ = starts(SINUSOID_BLOCKS, len(HEAD)).values()
ST_INITIAL, ST_FINAL, ST_TIME, _ = starts(STEP_BLOCKS, len(HEAD)).values()
Q_START, Q_STOP, Q_T0, Q_DURATION, _ = starts(QUINTIC_BLOCKS, len(HEAD)).values()
C_CENTRE, C_RADIUS, C_RATE, C_PHASE, C_LENGTHS, C_ELBOW, _ = starts(
    CIRCLE_BLOCKS, len(HEAD)).values()
L_START, L_STOP, L_T0, L_DURATION, L_LENGTHS, L_ELBOW, _ = starts(LINE_BLOCKS, len(HEAD)).values()
PW_SEGMENTS, PW_DEGREE, PW_TAIL = starts(PIECEWISE_BLOCKS, len(HEAD)).values()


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
    kind = int(rp[KIND_AT])
    n = int(rp[JOINTS_AT])
    if kind == SINUSOID:
        x_prev = math.nan
        s = c = 0.0
        for j in range(n):
            a, w = rp[joint_at(S_AMPLITUDE, n) + j], rp[joint_at(S_FREQUENCY, n) + j]
            x = w * t + rp[joint_at(S_PHASE, n) + j]
            if x != x_prev:  # joints that share one angle: one sin, one cos
                s, c = math.sin(x), math.cos(x)
                x_prev = x
            ref[j] = rp[joint_at(S_OFFSET, n) + j] + a * s
            ref[n + j] = a * w * c
            ref[2 * n + j] = -a * w * w * s
    elif kind == STEP:
        k = joint_at(ST_FINAL if t >= rp[joint_at(ST_TIME, n)] else ST_INITIAL, n)
        for j in range(n):
            ref[j] = rp[k + j]
            ref[n + j] = 0.0
            ref[2 * n + j] = 0.0
    elif kind == QUINTIC:
        s, ds, dds = quintic_profile(t, rp[joint_at(Q_T0, n)], rp[joint_at(Q_DURATION, n)])
        for j in range(n):
            d = rp[joint_at(Q_STOP, n) + j] - rp[joint_at(Q_START, n) + j]
            ref[j] = rp[joint_at(Q_START, n) + j] + d * s
            ref[n + j] = d * ds
            ref[2 * n + j] = d * dds
    elif kind == PIECEWISE:
        piecewise_reference(rp, t, n, ref)
    else:
        r = cartesian_reference(rp, t)
        ref[0], ref[1], ref[n], ref[n + 1], ref[2 * n], ref[2 * n + 1] = r


@kernel
def piecewise_reference(rp, t, n, ref):
    """A `JointTrajectory`: m segments of degree d (`PIECEWISE_BLOCKS`), then the
    breaks (m + 1) and segment i's coefficients of joint j (ascending powers of
    t - breaks[i]) at coefficients[(i n + j)(d + 1)]. Before the first break it holds
    the first point, after the last the last, at rest; the segment is found by
    bisection."""
    m = int(rp[joint_at(PW_SEGMENTS, n)])
    d = int(rp[joint_at(PW_DEGREE, n)])
    tail, sizes = rp[joint_at(PW_TAIL, n):], (m + 1, m * n * (d + 1))
    br, cf = block(tail, sizes, 0), block(tail, sizes, 1)
    rest = t < br[0] or t > br[m]
    if t < br[0]:
        i, tau = 0, 0.0
    elif t >= br[m]:
        i, tau = m - 1, br[m] - br[m - 1]
    else:
        lo, hi = 0, m - 1
        while lo < hi:  # the last segment whose break is <= t
            mid = (lo + hi + 1) // 2
            if br[mid] <= t:
                lo = mid
            else:
                hi = mid - 1
        i, tau = lo, t - br[lo]
    for j in range(n):
        k0 = (i * n + j) * (d + 1)
        q = cf[k0 + d]
        dq = d * cf[k0 + d] if d >= 1 else 0.0
        ddq = d * (d - 1) * cf[k0 + d] if d >= 2 else 0.0
        for k in range(d - 1, -1, -1):
            q = q * tau + cf[k0 + k]
            if k >= 1:
                dq = dq * tau + k * cf[k0 + k]
            if k >= 2:
                ddq = ddq * tau + k * (k - 1) * cf[k0 + k]
        ref[j] = q
        ref[n + j] = 0.0 if rest else dq
        ref[2 * n + j] = 0.0 if rest else ddq


@kernel
def cartesian_path(rp, t):
    """End-effector (x, y, dx, dy, ddx, ddy) of a Cartesian reference."""
    if int(rp[KIND_AT]) == CIRCLE:
        c0, radius = joint_at(C_CENTRE, 2), rp[joint_at(C_RADIUS, 2)]
        w, phase = rp[joint_at(C_RATE, 2)], rp[joint_at(C_PHASE, 2)]
        cx, cy = rp[c0], rp[c0 + 1]
        a = w * t + phase
        c, s = math.cos(a), math.sin(a)
        return (cx + radius * c, cy + radius * s, -radius * w * s, radius * w * c,
                -radius * w * w * c, -radius * w * w * s)
    s, ds, dds = quintic_profile(t, rp[joint_at(L_T0, 2)], rp[joint_at(L_DURATION, 2)])
    x0, x1 = joint_at(L_START, 2), joint_at(L_STOP, 2)
    dx, dy = rp[x1] - rp[x0], rp[x1 + 1] - rp[x0 + 1]
    return rp[x0] + dx * s, rp[x0 + 1] + dy * s, dx * ds, dy * ds, dx * dds, dy * dds


@kernel
def cartesian_reference(rp, t):
    """Joint reference of a Cartesian path through IK and the Jacobian (thesis 3.24–3.28).

    The link lengths and elbow branch end the path's blocks (`ARM_BLOCKS`); an
    unreachable or singular point gives NaN, which the simulator reports as divergence
    (paths are checked when packed, so this only guards the kernel)."""
    x, y, dx, dy, ddx, ddy = cartesian_path(rp, t)
    circle = int(rp[KIND_AT]) == CIRCLE
    a = joint_at(C_LENGTHS if circle else L_LENGTHS, 2)
    e = rp[joint_at(C_ELBOW if circle else L_ELBOW, 2)]
    r = cartesian_to_joint_kernel(rp[a], rp[a + 1], x, y, dx, dy, ddx, ddy, e, SINGULAR_TOL)
    if r[6] != 0:
        return math.nan, math.nan, math.nan, math.nan, math.nan, math.nan
    return r[0], r[1], r[2], r[3], r[4], r[5]


class Reference:
    """Base of all references: `pack` for the kernel, `evaluate` for users. A kind
    declares ``kind``, its parameters' ``BLOCKS`` and ``_values`` (one value per
    block)."""

    kind: ClassVar[int]
    BLOCKS: ClassVar[tuple]

    def _values(self, arm, n: int) -> dict:
        raise NotImplementedError

    def _broadcast(self, name, n):
        return v.broadcast(f"reference.{name}", getattr(self, name), n)

    def _joints(self, arm, n) -> int:
        """n as given, else the arm's joints, else the longest per-joint tuple of the
        reference's own values."""
        if n is not None:
            return n
        if arm is not None:
            return arm.n_joints
        sizes = [len(x) for x in vars(self).values() if isinstance(x, tuple)
                 and all(isinstance(e, (int, float)) for e in x)]
        if not sizes:
            raise ValueError(f"{type(self).__name__}: give the arm or n: the reference's "
                             f"values do not say how many joints it has")
        return max(sizes)

    def pack(self, arm=None, n: int | None = None) -> np.ndarray:
        """(kind, n, parameters) for the kernel, laid out by `HEAD` and ``BLOCKS``; n
        from ``n``, else ``arm``, else the reference's per-joint values."""
        n = self._joints(arm, n)
        return pack(HEAD + self.BLOCKS, n, kind=self.kind, joints=n, **self._values(arm, n))

    def evaluate(self, t, arm=None, n: int | None = None) -> np.ndarray:
        """Array (len(t), 3n): q_d (n), dq_d (n), ddq_d (n) at times ``t``."""
        rp = self.pack(arm, n)
        n = int(rp[JOINTS_AT])
        out = np.empty((np.size(t), 3 * n))
        for k, tk in enumerate(np.atleast_1d(t)):
            reference(rp, float(tk), out[k])
        return out


@dataclass(frozen=True, kw_only=True)
class Sinusoid(Reference):
    """q_d,i = offset_i + amplitude_i sin(frequency_i t + phase_i); rad, rad/s."""

    kind: ClassVar[int] = SINUSOID
    BLOCKS: ClassVar[tuple] = SINUSOID_BLOCKS
    amplitude: float | tuple[float, ...] = v.per_joint_field((0.5, 0.3))
    frequency: float | tuple[float, ...] = v.per_joint_field(1.0)
    phase: float | tuple[float, ...] = v.per_joint_field(0.0)
    offset: float | tuple[float, ...] = v.per_joint_field(0.0)

    def __post_init__(self):
        for name in ("amplitude", "frequency", "phase", "offset"):
            object.__setattr__(self, name, v.per_joint(name, getattr(self, name)))

    def _values(self, arm, n):
        return {name: self._broadcast(name, n) for name, *_ in self.BLOCKS}


@dataclass(frozen=True, kw_only=True)
class Step(Reference):
    """q_d = initial before ``time``, final from ``time`` on (s)."""

    kind: ClassVar[int] = STEP
    BLOCKS: ClassVar[tuple] = STEP_BLOCKS
    initial: float | tuple[float, ...] = v.per_joint_field(0.0)
    final: float | tuple[float, ...] = v.per_joint_field((0.5, 0.3))
    time: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "initial", v.per_joint("initial", self.initial))
        object.__setattr__(self, "final", v.per_joint("final", self.final))
        object.__setattr__(self, "time", v.nonnegative("time", self.time))

    def _values(self, arm, n):
        return dict(initial=self._broadcast("initial", n), final=self._broadcast("final", n),
                    time=self.time)


@dataclass(frozen=True, kw_only=True)
class Quintic(Reference):
    """Rest-to-rest quintic move from ``start`` to ``end`` (rad) over
    [``t0``, ``t0 + duration``] (s); zero velocity and acceleration at both ends."""

    kind: ClassVar[int] = QUINTIC
    BLOCKS: ClassVar[tuple] = QUINTIC_BLOCKS
    start: float | tuple[float, ...] = v.per_joint_field(0.0)
    end: float | tuple[float, ...] = v.per_joint_field((0.5, 0.3))
    t0: float = 0.0
    duration: float = 2.0

    def __post_init__(self):
        object.__setattr__(self, "start", v.per_joint("start", self.start))
        object.__setattr__(self, "end", v.per_joint("end", self.end))
        object.__setattr__(self, "t0", v.nonnegative("t0", self.t0))
        object.__setattr__(self, "duration", v.positive("duration", self.duration))

    def _values(self, arm, n):
        return dict(start=self._broadcast("start", n), stop=self._broadcast("end", n),
                    t0=self.t0, duration=self.duration)


class Cartesian(Reference):
    """A task-space path followed through inverse kinematics on one elbow branch."""

    def _path(self) -> dict:
        raise NotImplementedError

    def _values(self, arm, n):
        if arm is None:
            raise ValueError(f"{type(self).__name__}.pack needs the arm (its link lengths)")
        if not arm.is_two_link_planar:
            raise ValueError(f"reference.kind {type(self).__name__} follows a path through the "
                             f"planar two-link arm's inverse kinematics; this arm has "
                             f"{arm.n_joints} joints: use a joint-space reference (sinusoid, "
                             f"step, quintic)")
        v.choice("elbow", self.elbow, tuple(ELBOWS))
        values = dict(self._path(), lengths=arm.lengths, elbow=ELBOWS[self.elbow])
        # check the whole path once, so that the compiled loop never meets a bad point
        rp = pack(HEAD + self.BLOCKS, n, kind=self.kind, joints=n, **values)
        for t in np.linspace(0.0, self._check_span(), 2001):
            x, y, dx, dy, ddx, ddy = cartesian_path(rp, t)
            cartesian_to_joint(arm.lengths, (x, y), (dx, dy), (ddx, ddy), self.elbow)
        return values

    def _check_span(self) -> float:
        raise NotImplementedError


@dataclass(frozen=True, kw_only=True)
class CartesianCircle(Cartesian):
    """End effector on a circle: centre (m), radius (m), angular rate (rad/s), phase."""

    kind: ClassVar[int] = CIRCLE
    BLOCKS: ClassVar[tuple] = CIRCLE_BLOCKS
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
        return dict(centre=self.centre, radius=self.radius, rate=self.rate, phase=self.phase)

    def _check_span(self):
        return 2.0 * math.pi / abs(self.rate) if self.rate else 0.0


@dataclass(frozen=True, kw_only=True)
class CartesianLine(Cartesian):
    """Rest-to-rest straight line from ``start`` to ``end`` (m) over
    [``t0``, ``t0 + duration``] (s), with a quintic time law."""

    kind: ClassVar[int] = LINE
    BLOCKS: ClassVar[tuple] = LINE_BLOCKS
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
        return dict(start=self.start, stop=self.end, t0=self.t0, duration=self.duration)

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
    BLOCKS: ClassVar[tuple] = PIECEWISE_BLOCKS
    trajectory: object

    def pack(self, arm=None, n: int | None = None) -> np.ndarray:
        """`HEAD` and `PIECEWISE_BLOCKS`, then the breaks and the coefficients (sized
        by the trajectory: a planned task has thousands of coefficients)."""
        tr = self.trajectory
        n = n if n is not None else (arm.n_joints if arm is not None else tr.n_joints)
        if tr.n_joints != n:
            raise ValueError(f"reference: the trajectory has {tr.n_joints} joints, the arm {n}")
        head = pack(HEAD + self.BLOCKS, n, kind=self.kind, joints=n, segments=tr.segments,
                    degree=tr.degree)
        return np.concatenate([head, np.asarray(tr.breaks, dtype=float).ravel(),
                               np.asarray(tr.coefficients, dtype=float).ravel()])


REFERENCES = {"sinusoid": Sinusoid, "step": Step, "quintic": Quintic,
              "cartesian-circle": CartesianCircle, "cartesian-line": CartesianLine}
