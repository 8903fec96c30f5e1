"""Explicit Runge–Kutta methods as data: each is its Butcher tableau (C, A, B[, E, P]).

One generic step (`smcarm.simulation.rk.stages`) serves them all; the sampled loop
takes an unrolled copy for the two-link arm and 4-stage methods
(`kernel.held_step_two_link`, the same numbers). DP5 is the Dormand–Prince 5(4) pair
that MATLAB's ode45 and scipy's RK45 use, with Shampine's
quartic dense output; its coefficients are those of scipy's ``_ivp/rk.py``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Tableau:
    name: str
    order: int
    C: np.ndarray
    A: np.ndarray
    B: np.ndarray
    E: np.ndarray | None = None  # error weights, on the stages plus the FSAL stage
    P: np.ndarray | None = None  # dense-output polynomial coefficients

    @property
    def stages(self) -> int:
        return len(self.B)


DP5 = Tableau(
    name="dp5",
    order=5,
    C=np.array([0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1]),
    A=np.array([
        [0, 0, 0, 0, 0],
        [1 / 5, 0, 0, 0, 0],
        [3 / 40, 9 / 40, 0, 0, 0],
        [44 / 45, -56 / 15, 32 / 9, 0, 0],
        [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0],
        [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656]]),
    B=np.array([35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84]),
    E=np.array([-71 / 57600, 0, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40]),
    P=np.array([
        [1, -8048581381 / 2820520608, 8663915743 / 2820520608, -12715105075 / 11282082432],
        [0, 0, 0, 0],
        [0, 131558114200 / 32700410799, -68118460800 / 10900136933, 87487479700 / 32700410799],
        [0, -1754552775 / 470086768, 14199869525 / 1410260304, -10690763975 / 1880347072],
        [0, 127303824393 / 49829197408, -318862633887 / 49829197408, 701980252875 / 199316789632],
        [0, -282668133 / 205662961, 2019193451 / 616988883, -1453857185 / 822651844],
        [0, 40617522 / 29380423, -110615467 / 29380423, 69997945 / 29380423]]),
)

RK4 = Tableau(
    name="rk4",
    order=4,
    C=np.array([0, 1 / 2, 1 / 2, 1]),
    A=np.array([[0, 0, 0], [1 / 2, 0, 0], [0, 1 / 2, 0], [0, 0, 1]]),
    B=np.array([1 / 6, 1 / 3, 1 / 3, 1 / 6]),
)

EULER = Tableau(name="euler", order=1, C=np.array([0.0]), A=np.zeros((1, 0)), B=np.array([1.0]))

#: Fixed-step methods for the plant between controller samples.
FIXED_STEP = {t.name: t for t in (RK4, DP5, EULER)}
