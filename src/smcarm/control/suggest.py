"""Gains that fit the arm: `suggest_gains`.

A sliding-mode law's switching, twisting and adaptation gains in torque units do not
transfer between arms (a wrist of 1e-3 kg·m² needs gains about 10³ smaller than a
shoulder). In acceleration units (``units = "acceleration"``) the same numbers mean the
same on any arm: each is mapped to torque by the joint's model inertia M̂_jj at the
design pose (`smcarm.control.base.Controller.in_torque_units`). `suggest_gains` picks
them from a closed-loop bandwidth by each law's rule (`Controller.suggested_gains`).
"""

from __future__ import annotations

from smcarm.model.arm import Arm


def suggest_gains(arm: Arm, controller, *, bandwidth: float = 10.0,
                  disturbance: float | None = None, pose=None, **fields):
    """A controller of class (or registry name) ``controller`` with gains for ``arm``:
    slope c = ``bandwidth`` (rad/s) and the robust gains the law's rule picks against a
    disturbance bound ``disturbance`` (rad/s², default 0.1 ω²), in acceleration units,
    mapped at ``pose`` (default q = 0; give the pose the arm works about). ``fields``
    add or override fields (``torque_limit``, ``phi``, ``model``, ...)."""
    from smcarm.plugins import get

    cls = get(controller) if isinstance(controller, str) else controller
    if not isinstance(arm, Arm):
        raise ValueError(f"arm must be an smcarm.Arm, got {type(arm).__name__}")
    import dataclasses

    known = {f.name for f in dataclasses.fields(cls) if f.init}
    for name in fields:
        if name not in known:
            raise ValueError(f"{name}: the {cls.name} controller has no such field; its gains: "
                             f"{', '.join(g.name for g in cls.gains()) or '(not declared)'}; "
                             f"its other fields: "
                             f"{', '.join(sorted(known - {g.name for g in cls.gains()}))}")
    gains = cls.suggested_gains(bandwidth=bandwidth, disturbance=disturbance)
    undeclared = sorted(set(gains) - known)
    if undeclared:
        raise ValueError(f"{cls.__qualname__}.suggested_gains names {', '.join(undeclared)}, "
                         f"which the class does not declare")
    out = cls(**{**gains, "units": "acceleration", "pose": pose, **fields})
    out.inertia_scale(arm)  # the pose's length is the arm's
    return out
