"""What every controller shares: its own arm model, torque limits, quirks, packing.

A controller is a frozen dataclass of gains. For the compiled simulator it packs
into one float vector ``cp``:

    cp[0:8]    the controller's model of the arm (`smcarm.Arm.pack`), which may
               differ from the plant's -- that is how parameter mismatch is studied
    cp[8:10]   per-joint torque limits (inf: none)
    cp[10]     bit set of reproduced appendix-code quirks (`QUIRKS`)
    cp[11:]    the controller's own gains (`Controller._gains`)

Its internal state (super-twisting integral z, adaptive weights θ) is a float vector
of `state_size` entries, integrated together with the plant.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import ClassVar

import numpy as np

from smcarm import _validate as v
from smcarm.model.arm import Arm

HEADER = 11
TAU_MAX = 8
QUIRK_BITS = 10

#: Coding errors of the published S-functions that a controller can reproduce (SPEC §5).
QUIRKS = {
    # 1: the adaptive law takes memberships from q1 and dq1, and e2 = dq1 - qd2
    "adaptive-inputs": 1,
    # 2: the adaptive law uses de = qd - dqd instead of dq - dqd
    "adaptive-error-rate": 2,
    # 3: the equivalent control builds C21 = h q1 instead of h dq1
    "coriolis-c21": 4,
    # 6: the super-twisting sqrt term of joint 2 is lost to MATLAB broadcasting
    "twisting-joint2": 8,
}
Q_ADAPTIVE_INPUTS, Q_ADAPTIVE_DE, Q_C21, Q_TWISTING_J2 = 1, 2, 4, 8


@dataclass(frozen=True, kw_only=True)
class Controller:
    """Base of all controllers; subclasses add their gains as fields.

    Parameters
    ----------
    model : Arm or None
        The controller's model of the arm; None uses the plant's own parameters.
    torque_limit : (float, float) or None
        Symmetric per-joint saturation of the applied torque, N·m, > 0.
    quirks : tuple of str
        Appendix-code errors to reproduce (keys of `QUIRKS`); empty for correct code.
    """

    name: ClassVar[str]
    code: ClassVar[int]
    presets: ClassVar[dict[str, dict]] = {}

    model: Arm | None = None
    torque_limit: tuple[float, float] | None = None
    quirks: tuple[str, ...] = field(default=())

    def __post_init__(self):
        if self.model is not None and not isinstance(self.model, Arm):
            raise ValueError(f"model must be an smcarm.Arm or None, got {type(self.model).__name__}")
        if self.torque_limit is not None:
            object.__setattr__(self, "torque_limit", v.pair("torque_limit", self.torque_limit, v.positive))
        quirks = tuple(self.quirks)
        for q in quirks:
            v.choice("quirks", q, tuple(QUIRKS))
        object.__setattr__(self, "quirks", quirks)

    @classmethod
    def preset(cls, name: str, **overrides) -> "Controller":
        """Named gain set (see `presets`); keyword arguments override fields."""
        v.choice(f"{cls.name} preset", name, tuple(cls.presets))
        return cls(**{**cls.presets[name], **overrides})

    def with_model(self, model: Arm) -> "Controller":
        return replace(self, model=model)

    @property
    def state_size(self) -> int:
        return 0

    def state_labels(self) -> list[str]:
        return []

    def initial_state(self) -> np.ndarray:
        return np.zeros(self.state_size)

    def _gains(self) -> list[float]:
        return []

    def pack(self, plant: Arm) -> np.ndarray:
        """Packed parameters ``cp`` for the compiled kernels; ``plant`` if no own model."""
        model = self.model if self.model is not None else plant
        limits = self.torque_limit if self.torque_limit is not None else (math.inf, math.inf)
        bits = sum(QUIRKS[q] for q in self.quirks)
        return np.array([*model.pack(), *limits, bits, *self._gains()], dtype=float)
