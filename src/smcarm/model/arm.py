"""Parameters of the two-link planar arm and its public dynamics API."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from smcarm import _validate as v
from smcarm.model import dynamics as dyn
from smcarm.model import kinematics as kin
from smcarm.model.disturbance import Disturbance, disturbance_torque
from smcarm.model.friction import Friction, friction_torque


@dataclass(frozen=True, kw_only=True)
class Arm:
    """Two-link planar arm in a vertical plane (SPEC §1, thesis 3.38–3.63).

    Parameters
    ----------
    masses : (m1, m2), kg, > 0
        Point masses at the far end of each link.
    lengths : (l1, l2), m, > 0
    inertias : (I1, I2), kg·m², >= 0
        Rotational inertia of link i about its mass point.
    gravity : float, m/s², >= 0
        Acts along −y; q1 is measured from the horizontal.
    model : {"physical", "thesis-printed", "thesis-code"}
        Which equations of motion (see `smcarm.model.dynamics`).

    All array arguments of the methods are joint vectors of shape (2,).
    """

    masses: tuple[float, float]
    lengths: tuple[float, float]
    inertias: tuple[float, float] = (0.0, 0.0)
    gravity: float = 9.81
    model: str = "physical"

    def __post_init__(self):
        object.__setattr__(self, "masses", v.pair("masses", self.masses, v.positive))
        object.__setattr__(self, "lengths", v.pair("lengths", self.lengths, v.positive))
        object.__setattr__(self, "inertias", v.pair("inertias", self.inertias, v.nonnegative))
        object.__setattr__(self, "gravity", v.nonnegative("gravity", self.gravity))
        v.choice("model", self.model, tuple(dyn.MODELS))
        object.__setattr__(self, "_packed", self._pack())

    @classmethod
    def thesis(cls, model: str = "physical") -> "Arm":
        """Table 5.2: m = (1, 1.5) kg, l = (1, 0.8) m, I = (12, 26) kg·m², g = 9.8.

        For ``model="thesis-code"`` the inertias are set to zero (the code has none);
        g is kept at 9.8 but unused, since the code's gravity vector omits it.
        """
        v.choice("model", model, tuple(dyn.MODELS))
        if model == "thesis-code":
            return cls(masses=(1.0, 1.5), lengths=(1.0, 0.8), inertias=(0.0, 0.0),
                       gravity=9.8, model=model)
        return cls(masses=(1.0, 1.5), lengths=(1.0, 0.8), inertias=(12.0, 26.0),
                   gravity=9.8, model=model)

    def _pack(self) -> np.ndarray:
        p = np.empty(len(dyn.ARM_FIELDS))
        p[:] = (*self.masses, *self.lengths, *self.inertias, self.gravity, dyn.MODELS[self.model])
        p.setflags(write=False)
        return p

    def pack(self) -> np.ndarray:
        """The packed parameter vector used by the compiled kernels (read-only)."""
        return self._packed

    @property
    def reach(self) -> tuple[float, float]:
        """Inner and outer radius of the reachable annulus, |l1 − l2| and l1 + l2."""
        l1, l2 = self.lengths
        return abs(l1 - l2), l1 + l2

    # -- kinematics (SPEC §2; see smcarm.model.kinematics) -----------------------------

    def forward_kinematics(self, q) -> np.ndarray:
        """End-effector pose T_2^0, shape (4, 4) (thesis 3.11)."""
        return kin.forward_kinematics(self.lengths, q)

    def jacobian(self, q) -> np.ndarray:
        """Planar position Jacobian, shape (2, 2) (thesis 3.19)."""
        return kin.jacobian(self.lengths, q)

    def jacobian_dot(self, q, dq) -> np.ndarray:
        return kin.jacobian_dot(self.lengths, q, dq)

    def inverse_kinematics(self, target, elbow: str = "down") -> np.ndarray:
        """Joint angles (2,) that put the end effector at ``target`` = (x, y).

        ``elbow="down"`` gives q2 in [0, π], ``"up"`` q2 in [−π, 0]; an unreachable
        target raises ValueError naming it and the reachable annulus."""
        return kin.inverse_kinematics(self.lengths, target, elbow)

    # -- dynamics ---------------------------------------------------------------------

    def mass_matrix(self, q) -> np.ndarray:
        """M(q), shape (2, 2), symmetric positive definite."""
        q = v.vector("q", q, 2)
        m11, m12, m22 = dyn.mass_matrix(self._packed, q[1])
        return np.array([[m11, m12], [m12, m22]])

    def coriolis_matrix(self, q, dq) -> np.ndarray:
        """C(q, dq), shape (2, 2)."""
        q, dq = v.vector("q", q, 2), v.vector("dq", dq, 2)
        c = dyn.coriolis_matrix(self._packed, q[1], dq[0], dq[1])
        return np.array(c).reshape(2, 2)

    def gravity_vector(self, q) -> np.ndarray:
        """G(q), shape (2,)."""
        q = v.vector("q", q, 2)
        return np.array(dyn.gravity_vector(self._packed, q[0], q[1]))

    def bias_forces(self, q, dq) -> np.ndarray:
        """C(q, dq) dq + G(q), shape (2,)."""
        q, dq = v.vector("q", q, 2), v.vector("dq", dq, 2)
        return np.array(dyn.bias_forces(self._packed, q[0], q[1], dq[0], dq[1]))

    def forward_dynamics(self, q, dq, tau, *, friction: Friction | None = None,
                         disturbance: Disturbance | None = None, t: float = 0.0) -> np.ndarray:
        """ddq from M ddq + C dq + G + F(dq) = tau + tau_d(t) (thesis 3.63)."""
        q, dq, tau = v.vector("q", q, 2), v.vector("dq", dq, 2), v.vector("tau", tau, 2)
        net = tau.copy()
        if friction is not None:
            net -= friction_torque(friction.pack(), dq[0], dq[1])
        if disturbance is not None:
            net += disturbance_torque(disturbance.pack(), v.finite("t", t))
        return np.array(dyn.forward_dynamics(self._packed, q[0], q[1], dq[0], dq[1], net[0], net[1]))

    def inverse_dynamics(self, q, dq, ddq) -> np.ndarray:
        """tau = M(q) ddq + C(q, dq) dq + G(q), shape (2,)."""
        q, dq, ddq = v.vector("q", q, 2), v.vector("dq", dq, 2), v.vector("ddq", ddq, 2)
        return np.array(dyn.inverse_dynamics(self._packed, q[0], q[1], dq[0], dq[1], ddq[0], ddq[1]))

    def kinetic_energy(self, q, dq) -> float:
        """½ dqᵀ M(q) dq, J."""
        q, dq = v.vector("q", q, 2), v.vector("dq", dq, 2)
        return float(dyn.kinetic_energy(self._packed, q[1], dq[0], dq[1]))

    def potential_energy(self, q) -> float:
        """Gravitational potential, J, zero at shoulder height.

        The thesis-code gravity (no g, cos q2 in G1) is not the gradient of any
        potential, so it has no potential energy.
        """
        if self.model == "thesis-code":
            raise ValueError("model 'thesis-code' has no potential energy: its gravity vector "
                             "is not conservative; use model 'physical' or 'thesis-printed'")
        q = v.vector("q", q, 2)
        return float(dyn.potential_energy(self._packed, q[0], q[1]))

    def total_energy(self, q, dq) -> float:
        return self.kinetic_energy(q, dq) + self.potential_energy(q)
