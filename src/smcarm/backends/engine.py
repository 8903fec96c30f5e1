"""Which engine integrates the plant: the scenario's ``[plant]`` table.

Kept apart from `smcarm.backends.mujoco` so that a scenario can be read (and
checked) where MuJoCo is not installed."""

from __future__ import annotations

from dataclasses import dataclass

from smcarm import _checks as v

ENGINES = ("smcarm", "mujoco")
#: MuJoCo's integrators (``mjtIntegrator``), as MJCF names them.
INTEGRATORS = ("Euler", "RK4", "implicit", "implicitfast")
#: The smallest MuJoCo timestep (s): 10 ns, 10 000 steps per period of a 10 kHz loop.
MIN_TIMESTEP = 1e-8


@dataclass(frozen=True, kw_only=True)
class PlantOptions:
    """``engine``: "smcarm" (the compiled simulator) or "mujoco" (MuJoCo integrates
    the same arm, `smcarm.backends.mujoco_plant`; sampled-data mode, physical model
    only). ``timestep`` (s, between `MIN_TIMESTEP` and 1) and ``integrator`` are
    MuJoCo's; the controller period must be a whole number of timesteps."""

    engine: str = "smcarm"
    timestep: float = 1e-4
    integrator: str = "RK4"

    def __post_init__(self):
        v.choice("engine", self.engine, ENGINES)
        # MuJoCo steps a controller period in period / timestep steps: bounded here
        object.__setattr__(self, "timestep", v.finite("timestep", self.timestep,
                                                      low=MIN_TIMESTEP, high=1.0))
        v.choice("integrator", self.integrator, INTEGRATORS)

    @property
    def mujoco(self) -> bool:
        return self.engine == "mujoco"
