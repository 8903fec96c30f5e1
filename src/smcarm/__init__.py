"""smcarm: robust control of uncertain robot manipulators.

Sliding-mode, super-twisting and adaptive-fuzzy controllers for a two-link arm,
a compiled closed-loop simulator, and a reproduction of the 2022 AF-STSMC thesis.
"""

from smcarm.model.arm import Arm
from smcarm.model.disturbance import Disturbance
from smcarm.model.friction import Friction

__all__ = ["Arm", "Disturbance", "Friction"]
__version__ = "0.1.0"
