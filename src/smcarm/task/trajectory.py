"""A joint trajectory as piecewise polynomials in time: what the compiled loop follows.

On segment i, ``breaks[i] <= t <= breaks[i + 1]``, joint j's position is

    q_j(t) = sum_k coefficients[i, j, k] (t - breaks[i])**k,   k = 0 .. d,

ascending powers of the local time, one degree d (<= 7) for all segments. Before
``breaks[0]`` the trajectory holds its first point and after ``breaks[-1]`` its last,
at rest (zero velocity and acceleration). The makers are in `smcarm.task.timing`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MAX_DEGREE = 7
# joins (`then`, `repeated`) need positions that agree this closely, rad (or m)
JOIN_TOL = 1e-8


@dataclass(frozen=True, kw_only=True, eq=False)
class JointTrajectory:
    """m polynomial segments of n joints.

    Parameters
    ----------
    breaks : array_like, shape (m + 1,)
        Segment boundaries, s, strictly increasing.
    coefficients : array_like, shape (m, n, d + 1)
        ``coefficients[i, j, k]``: joint j's coefficient of ``(t - breaks[i])**k`` on
        segment i, d <= 7.

    Both are stored as read-only float arrays.
    """

    breaks: np.ndarray
    coefficients: np.ndarray

    def __post_init__(self):
        b = _floats("breaks", self.breaks)
        c = _floats("coefficients", self.coefficients)
        if b.ndim != 1 or b.size < 2:
            raise ValueError(f"breaks must be a 1-D array of at least 2 times, got shape {b.shape}")
        if c.ndim != 3 or c.shape[0] != b.size - 1 or c.shape[1] < 1 or c.shape[2] < 1:
            raise ValueError(f"coefficients must have shape (m, n, d + 1) = ({b.size - 1}, n, d + 1) "
                             f"for {b.size} breaks, got shape {c.shape}")
        if c.shape[2] > MAX_DEGREE + 1:
            raise ValueError(f"coefficients have degree {c.shape[2] - 1}; at most {MAX_DEGREE} "
                             f"is supported")
        for name, arr in (("breaks", b), ("coefficients", c)):
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"{name} must be finite (no NaN or inf)")
        steps = np.diff(b)
        if not np.all(steps > 0):
            i = int(np.argmax(steps <= 0))
            raise ValueError(f"breaks must be strictly increasing: breaks[{i + 1}] = "
                             f"{float(b[i + 1])!r} <= breaks[{i}] = {float(b[i])!r}")
        b.flags.writeable = False
        c.flags.writeable = False
        object.__setattr__(self, "breaks", b)
        object.__setattr__(self, "coefficients", c)

    # -- shape ------------------------------------------------------------------------

    @property
    def duration(self) -> float:
        """breaks[-1] - breaks[0], s."""
        return float(self.breaks[-1] - self.breaks[0])

    @property
    def n_joints(self) -> int:
        return self.coefficients.shape[1]

    @property
    def degree(self) -> int:
        """d: the polynomials' degree (the highest power stored, zeros included)."""
        return self.coefficients.shape[2] - 1

    @property
    def segments(self) -> int:
        """m: the number of polynomial segments."""
        return self.coefficients.shape[0]

    @property
    def start(self) -> np.ndarray:
        """The first point, shape (n,)."""
        return self.coefficients[0, :, 0].copy()

    @property
    def end(self) -> np.ndarray:
        """The last point, shape (n,)."""
        return _horner(self.coefficients[-1], self.breaks[-1] - self.breaks[-2])

    # -- evaluation -------------------------------------------------------------------

    def evaluate(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity and acceleration at the times ``t``.

        Parameters
        ----------
        t : array_like, shape (N,) (a number counts as N = 1)

        Returns
        -------
        q, dq, ddq : ndarray, shape (N, n) each
            At t < breaks[0] the first point and at t > breaks[-1] the last, with zero
            dq and ddq; at a break the later segment (the last segment at breaks[-1]).
        """
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if t.ndim != 1:
            raise ValueError(f"t must be a number or a 1-D array of times, got shape {t.shape}")
        if not np.all(np.isfinite(t)):
            raise ValueError("t must be finite (no NaN or inf)")
        b, m = self.breaks, self.segments
        i = np.clip(np.searchsorted(b, t, side="right") - 1, 0, m - 1)
        tau = np.clip(t, b[0], b[-1]) - b[i]
        c = self.coefficients[i]  # (N, n, d + 1)
        powers = np.arange(c.shape[2])
        dc = c[..., 1:] * powers[1:]
        ddc = dc[..., 1:] * powers[1:-1]
        q, dq, ddq = (_horner(x, tau[:, None]) for x in (c, dc, ddc))
        moving = ((t >= b[0]) & (t <= b[-1]))[:, None]
        return q, dq * moving, ddq * moving

    # -- composition ------------------------------------------------------------------

    def then(self, other: "JointTrajectory", dwell: float = 0.0) -> "JointTrajectory":
        """This trajectory, a dwell of ``dwell`` s at its last point, then ``other``
        (shifted in time to start there). ``other`` must start where this one ends
        (within 1e-8); velocities are joined as they are."""
        if not isinstance(other, JointTrajectory):
            raise ValueError(f"then: other must be a JointTrajectory, got {type(other).__name__}")
        if other.n_joints != self.n_joints:
            raise ValueError(f"then: other has {other.n_joints} joints, this trajectory "
                             f"{self.n_joints}")
        dwell = _seconds("dwell", dwell, allow_zero=True)
        _check_join(self.end, other.start, "then: other must start where this trajectory ends",
                    "ends", "other starts")
        first = self.hold(dwell) if dwell > 0 else self
        return _concatenate([first, other])

    def hold(self, duration: float) -> "JointTrajectory":
        """This trajectory followed by ``duration`` s at its last point (a constant
        segment)."""
        duration = _seconds("hold duration", duration)
        d = self.degree
        c = np.zeros((1, self.n_joints, d + 1))
        c[0, :, 0] = self.end
        rest = JointTrajectory(breaks=np.array([0.0, duration]), coefficients=c)
        return _concatenate([self, rest])

    def repeated(self, cycles: int) -> "JointTrajectory":
        """The trajectory ``cycles`` times back to back; it must end where it starts
        (within 1e-8)."""
        if isinstance(cycles, bool) or not isinstance(cycles, (int, np.integer)) or cycles < 1:
            raise ValueError(f"cycles must be an integer >= 1, got {cycles!r}")
        _check_join(self.end, self.start, "repeated: the trajectory must end where it starts",
                    "ends", "starts")
        return _concatenate([self] * int(cycles))

    @classmethod
    def from_ppoly(cls, x, c) -> "JointTrajectory":
        """Convert scipy's piecewise-polynomial layout (`scipy.interpolate.PPoly`'s
        ``x`` and ``c``: pass ``pp.x, pp.c``).

        Parameters
        ----------
        x : array_like, shape (m + 1,)
            Breakpoints (kept as they are: the result starts at x[0]).
        c : array_like, shape (k + 1, m, n) or (k + 1, m)
            Coefficients in descending powers of t - x[i]; 2-D means one joint.
        """
        c = _floats("c", c)
        if c.ndim == 2:
            c = c[:, :, None]
        if c.ndim != 3:
            raise ValueError(f"c must have shape (k + 1, m, n) or (k + 1, m), got shape {c.shape}")
        return cls(breaks=x, coefficients=np.ascontiguousarray(c[::-1].transpose(1, 2, 0)))


def _horner(c: np.ndarray, tau) -> np.ndarray:
    """sum_k c[..., k] tau**k (ascending powers in the last axis)."""
    out = np.zeros(np.broadcast_shapes(c.shape[:-1], np.shape(tau)))
    for k in range(c.shape[-1] - 1, -1, -1):
        out = out * tau + c[..., k]
    return out


def _concatenate(parts: list[JointTrajectory]) -> JointTrajectory:
    """The parts back to back in time, starting at the first part's start; degrees
    padded with zeros to the highest."""
    d = max(p.degree for p in parts)
    breaks, coefficients = [parts[0].breaks[:1]], []
    for p in parts:
        breaks.append(breaks[-1][-1] + (p.breaks[1:] - p.breaks[0]))
        coefficients.append(np.pad(p.coefficients, ((0, 0), (0, 0), (0, d - p.degree))))
    return JointTrajectory(breaks=np.concatenate(breaks), coefficients=np.concatenate(coefficients))


def _check_join(end: np.ndarray, start: np.ndarray, rule: str, ends: str, starts: str) -> None:
    """ValueError naming the joint furthest apart where ``end`` and ``start`` differ
    by more than JOIN_TOL."""
    gap = np.abs(end - start)
    if np.any(gap > JOIN_TOL):
        j = int(np.argmax(gap))
        raise ValueError(f"{rule}: joint {j + 1} {ends} at {float(end[j])!r} and {starts} at "
                         f"{float(start[j])!r} (gap {gap[j]:.3g}, tolerance {JOIN_TOL:g})")


def _floats(name: str, value) -> np.ndarray:
    try:
        return np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be an array of numbers") from None


def _seconds(name: str, value, *, allow_zero: bool = False) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        x = float("nan")
    if not (np.isfinite(x) and (x > 0 or (allow_zero and x == 0))):
        raise ValueError(f"{name} must be a finite number {'>=' if allow_zero else '>'} 0 s, "
                         f"got {value!r}")
    return x
