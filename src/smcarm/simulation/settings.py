"""How to simulate: continuous (adaptive DP5) or sampled-data (fixed-rate controller)."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from smcarm import _checks as v
from smcarm.simulation.tableaux import FIXED_STEP

#: Plant steps per controller sample at most (`Sampled.substeps`).
MAX_SUBSTEPS = 10_000


@dataclass(frozen=True, kw_only=True)
class Continuous:
    """Plant and controller states integrated together by Dormand–Prince 5(4).

    ``rtol``/``atol`` as ode45 (defaults are ode45's: 1e-3, 1e-6); ``max_step`` and
    ``first_step`` in s (None: chosen as scipy/ode45 do); ``max_steps`` is a step
    budget that ends a run with status "step-budget" instead of hanging;
    ``output_dt`` the spacing of the dense output; a step shorter than
    ``collapse_step`` counts as collapsed (sliding/chattering) and is warned about.
    ``q_max``/``dq_max`` bound the state: leaving them ends the run as diverged.
    """

    rtol: float = 1e-3
    atol: float = 1e-6
    max_step: float = math.inf
    first_step: float | None = None
    max_steps: int = 5_000_000
    output_dt: float = 1e-3
    collapse_step: float = 1e-6
    q_max: float = 1e3
    dq_max: float = 1e4

    mode = "continuous"

    def __post_init__(self):
        v.finite("rtol", self.rtol, low=0.0, high=1.0, low_open=True, high_open=True)
        v.positive("atol", self.atol)
        if not (self.max_step > 0):
            raise ValueError(f"max_step must be a number > 0 (inf allowed), got {self.max_step!r}")
        if self.first_step is not None:
            v.positive("first_step", self.first_step)
        if int(self.max_steps) != self.max_steps or self.max_steps < 1:
            raise ValueError(f"max_steps must be an integer >= 1, got {self.max_steps!r}")
        v.positive("output_dt", self.output_dt)
        v.nonnegative("collapse_step", self.collapse_step)
        v.positive("q_max", self.q_max)
        v.positive("dq_max", self.dq_max)

    def describe(self) -> dict:
        return {"mode": self.mode, **{f.name: getattr(self, f.name) for f in fields(self)}}


@dataclass(frozen=True, kw_only=True)
class Sampled:
    """The controller runs at ``rate`` Hz with zero-order hold, as on hardware.

    Between samples the plant is integrated by ``substeps`` steps of the fixed-step
    ``method`` ("rk4", "dp5" or "euler"); output every ``output_every`` samples.
    """

    rate: float = 1000.0
    substeps: int = 1
    method: str = "rk4"
    output_every: int = 1
    q_max: float = 1e3
    dq_max: float = 1e4

    mode = "sampled"

    def __post_init__(self):
        v.positive("rate", self.rate)
        for name in ("substeps", "output_every"):
            value = getattr(self, name)
            if isinstance(value, bool) or int(value) != value or value < 1:
                raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
        if self.substeps > MAX_SUBSTEPS:
            raise ValueError(f"substeps must be an integer between 1 and {MAX_SUBSTEPS:,} "
                             f"(plant steps per controller sample), got {self.substeps!r}")
        v.choice("method", self.method, tuple(FIXED_STEP))
        v.positive("q_max", self.q_max)
        v.positive("dq_max", self.dq_max)

    @property
    def period(self) -> float:
        return 1.0 / self.rate

    def describe(self) -> dict:
        return {"mode": self.mode, **{f.name: getattr(self, f.name) for f in fields(self)}}


#: What `MeasurementNoise.pack` holds, in order.
NOISE_PACK = ("q_std", "dq_std", "seed")


@dataclass(frozen=True, kw_only=True)
class MeasurementNoise:
    """White Gaussian noise on the q (rad) and dq (rad/s) the controller measures,
    drawn at each controller sample (sampled-data mode only); ``seed`` repeats it."""

    q_std: float = 0.0
    dq_std: float = 0.0
    seed: int = 0

    def __post_init__(self):
        v.nonnegative("q_std", self.q_std)
        v.nonnegative("dq_std", self.dq_std)
        v.integer("seed", self.seed)

    @property
    def active(self) -> bool:
        return self.q_std > 0 or self.dq_std > 0

    def pack(self):
        """The entries `NOISE_PACK` names, in its order (the head of the measurement pack,
        `smcarm.simulation.sensors.measurement_pack`)."""
        return [float(getattr(self, name)) for name in NOISE_PACK]
