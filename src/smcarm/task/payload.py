"""Payloads picked up and released during a run: the plant changes, the controller's
model is not told.

A `Payload` is a rigid body held at the tool: its mass, its centre of mass in the tip
frame and its rotational inertia about that centre. A `PayloadSchedule` is the
sequence of picks and places of one run; the plant carries nothing before the first
pick, the payload between a pick and its place. While it is carried, the payload is
lumped into the arm's last body (`smcarm.model.chain.Chain.with_payload`: masses
add, the parallel-axis theorem moves the inertias), so M(q), C(q, dq) and G(q) change
by exactly the payload's spatial inertia.

The simulator reads the schedule as a scheduled plant pack
(`smcarm.model.arm_dynamics.plant_at`); a sampled loop switches at the first
integration step that starts at or after an event, so an event on the control
grid (`PayloadSchedule.on_grid`) changes the plant exactly then.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from smcarm import _checks as v
from smcarm.model import arm_dynamics as ad
from smcarm.model.chain import check_inertia

ACTIONS = ("pick", "place")


def _inertia(name: str, value) -> np.ndarray:
    """3 numbers (principal, tip-frame axes), 6 (xx, yy, zz, xy, xz, yz) or 3 x 3."""
    a = np.asarray(value, dtype=float)
    if a.shape == (3,):
        a = np.diag(a)
    elif a.shape == (6,):
        xx, yy, zz, xy, xz, yz = a
        a = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
    elif a.shape != (3, 3):
        raise ValueError(f"{name} must be 3 numbers (principal moments), 6 (xx, yy, zz, xy, "
                         f"xz, yz) or a 3 x 3 matrix (kg m^2), got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite, got {a.tolist()}")
    check_inertia(name, a)  # the chain's rule for a body's inertia
    return a


@dataclass(frozen=True, kw_only=True, eq=False)
class Payload:
    """A rigid payload held at the tool.

    Parameters
    ----------
    mass : float, kg, > 0
    com : 3 floats, m
        Its centre of mass in the arm's tip frame (default the tip origin).
    inertia : 3, 6 or 3 x 3 floats, kg m^2
        Rotational inertia about the centre of mass in the tip frame's axes
        (default zero: a point mass).
    name : str
    """

    mass: float
    com: tuple[float, float, float] = (0.0, 0.0, 0.0)
    inertia: object = (0.0, 0.0, 0.0)
    name: str = "payload"

    def __post_init__(self):
        object.__setattr__(self, "mass", v.positive("payload.mass", self.mass))
        object.__setattr__(self, "com", tuple(map(float, v.vector("payload.com", self.com, 3))))
        object.__setattr__(self, "inertia", _inertia("payload.inertia", self.inertia))

    def on(self, arm):
        """``arm`` carrying this payload."""
        return arm.with_payload(self.mass, self.com, self.inertia if self.inertia.any() else None)


@dataclass(frozen=True, kw_only=True)
class PayloadEvent:
    """At ``time`` (s) the tool picks up ``payload`` or places what it carries."""

    time: float
    action: str
    payload: Payload | None = None
    label: str = ""

    def __post_init__(self):
        object.__setattr__(self, "time", v.nonnegative("time", self.time))
        v.choice("action", self.action, ACTIONS)
        if (self.action == "pick") != (self.payload is not None):
            raise ValueError("a pick names its payload; a place releases what is carried")


@dataclass(frozen=True)
class PayloadSchedule:
    """The picks and places of one run, in time order: pick, place, pick, place, ...
    (one payload at a time)."""

    events: tuple[PayloadEvent, ...] = ()

    def __post_init__(self):
        events = tuple(sorted(self.events, key=lambda e: e.time))
        carrying = None
        for e in events:
            what = f"payload event at t = {v.number(e.time)} s ({e.label or e.action})"
            if e.action == "pick" and carrying is not None:
                raise ValueError(f"{what}: picks while it still carries {carrying.name!r} "
                                 f"(place it first)")
            if e.action == "place" and carrying is None:
                raise ValueError(f"{what}: places with nothing carried")
            carrying = e.payload if e.action == "pick" else None
        times = [e.time for e in events]
        if len(set(times)) != len(times):
            raise ValueError(f"payload events must have distinct times, got {times}")
        object.__setattr__(self, "events", events)

    @property
    def active(self) -> bool:
        return bool(self.events)

    def segments(self) -> list[tuple[float, Payload | None]]:
        """(start time, what is carried from then on), the first from -inf."""
        out = [(-np.inf, None)]
        for e in self.events:
            out.append((e.time, e.payload))
        return out

    def check(self, t_final: float, period: float | None = None) -> None:
        """Every event inside the run [0, t_final) and, with a control ``period``, on
        its grid (so the plant switches exactly at the event)."""
        for e in self.events:
            what = f"payload event {e.label or e.action!r} at t = {v.number(e.time)} s"
            if not 0.0 <= e.time < t_final:
                raise ValueError(f"{what} is outside the run [0, {v.number(t_final)}) s")
            if period is not None and not self.on_grid(e.time, period):
                raise ValueError(f"{what} is not on the control grid of {v.number(period)} s")

    @staticmethod
    def on_grid(t: float, period: float) -> bool:
        k = round(t / period)
        return abs(k * period - t) <= 1e-9 * max(1.0, abs(t))

    def arm_at(self, arm, t: float):
        """The plant at time ``t``: ``arm`` with what it carries then."""
        carried = None
        for start, payload in self.segments():
            if t >= start:
                carried = payload
        return arm if carried is None else carried.on(arm)

    def pack(self, arm) -> np.ndarray:
        """The plant's scheduled pack (`smcarm.model.arm_dynamics`), or ``arm.pack()``
        without events."""
        if not self.events:
            return arm.pack()
        packs = [arm.pack() if p is None else p.on(arm).pack() for _, p in self.segments()]
        size = packs[0].size
        if any(p.size != size for p in packs):  # pragma: no cover - one arm, one layout
            raise ValueError("payload packs differ in size")
        times = [e.time for e in self.events]
        return np.concatenate([[ad.SCHEDULED, arm.n_joints, len(packs), size], times, *packs])
