"""Permanent-magnet DC motor driving one joint (thesis 3.65–3.81, Table 3.3; docs/thesis.md#motor).

Armature circuit and rotor (3.69, 3.74), with motor-shaft speed w and load torque T_L:

    La di/dt = Va − Ra i − kv w
    J  dw/dt = kt i − B w − T_L

so w/Va = kt / ((Ra + La s)(J s + B) + kt kv) (3.79). The thesis's 3.80 is this
expanded, not a small-La simplification; neglecting La gives the first-order
kt / (Ra J s + Ra B + kt kv).

Motor in the loop. A gear of ratio N (motor turns per joint turn) links the motor
to joint j: w = N dq_j, and the joint receives N kt i while the motor carries the
joint's load T_L = tau_load / N. Eliminating w and T_L, the joint equation becomes

    (M(q) + diag(N² J)) ddq + C dq + G + F(dq) + diag(N² B) dq = N kt i

with La di/dt = Va − Ra i − kv N dq_j: each joint's state gains its armature
current, and the rotor's inertia and damping act on the joint reflected by N²
(`Motor.reflected_inertia`, `Motor.reflected_damping`). A controller's joint-torque
demand becomes a voltage through `voltage_for_torque`.

The kernels work on the packed vector ``mp`` of `Motor.pack` (layout `MOTOR_FIELDS`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from smcarm import _checks as v
from smcarm._jit import kernel

if TYPE_CHECKING:  # python-control (and scipy.signal under it) is imported by the methods
    import control

#: Layout of the packed parameter vector ``mp``.
MOTOR_FIELDS = ("inertia", "resistance", "inductance", "damping", "torque_constant",
                "back_emf_constant", "gear_ratio", "voltage_limit")
J, RA, LA, B, KT, KV, N, VMAX = range(len(MOTOR_FIELDS))


# -- compiled kernels -----------------------------------------------------------------


@kernel
def motor_derivatives(mp, current, speed, voltage, load_torque):
    """``(di/dt, dw/dt)`` from 3.69 and 3.74.

    ``speed`` and ``load_torque`` are on the motor shaft (w = N dq for a geared
    joint). The voltage is applied as given: clip it with `clip_voltage` first.
    """
    di = (voltage - mp[RA] * current - mp[KV] * speed) / mp[LA]
    dw = (mp[KT] * current - mp[B] * speed - load_torque) / mp[J]
    return di, dw


@kernel(inline="always")
def current_derivative(mp, current, dq_joint, voltage):
    """di/dt of the armature of a geared motor driving a joint at rate ``dq_joint``:
    (V − Ra i − kv N dq) / La (3.69 with w = N dq)."""
    return (voltage - mp[RA] * current - mp[KV] * mp[N] * dq_joint) / mp[LA]


@kernel(inline="always")
def reflected_damping_torque(mp, dq_joint):
    """Torque N² B dq that the rotor's viscous damping takes from its joint, N·m."""
    n = mp[N]
    return n * n * mp[B] * dq_joint


@kernel
def clip_voltage(mp, voltage):
    """The armature voltage limited to ±voltage_limit."""
    vmax = mp[VMAX]
    return min(max(voltage, -vmax), vmax)


@kernel(inline="always")
def joint_torque(mp, current):
    """Torque N kt i that the motor applies to its joint, N·m."""
    return mp[N] * mp[KT] * current


@kernel
def voltage_for_torque(mp, tau_joint, dq_joint):
    """Armature voltage that delivers the joint torque ``tau_joint`` at joint rate ``dq_joint``.

    Quasi-static inverse of the armature circuit (La di/dt neglected): the current
    i = tau / (N kt) needs V = Ra i + kv N dq, clipped to ±voltage_limit. The rotor's
    inertia and damping are not compensated here; they belong to the joint model
    (reflected N² J, N² B).
    """
    return clip_voltage(mp, mp[RA] * current_for_torque(mp, tau_joint) + back_emf(mp, dq_joint))


@kernel(inline="always")
def current_for_torque(mp, tau_joint):
    """Armature current i = tau / (N kt) whose torque at the joint is ``tau_joint``, A."""
    return tau_joint / (mp[N] * mp[KT])


@kernel(inline="always")
def back_emf(mp, dq_joint):
    """Back-EMF kv N dq of the motor driving its joint at rate ``dq_joint``, V."""
    return mp[KV] * mp[N] * dq_joint


# -- public API -----------------------------------------------------------------------


@dataclass(frozen=True, kw_only=True)
class Motor:
    """One PMDC motor with its gear (Table 3.3 defaults, same motor on both joints).

    Parameters
    ----------
    inertia : float, kg·m², > 0
        Rotor (and motor-side load) inertia J.
    resistance : float, Ω, > 0
        Armature resistance Ra.
    inductance : float, H, > 0
        Armature inductance La.
    damping : float, N·m·s/rad, >= 0
        Viscous damping B of the rotor.
    torque_constant : float, N·m/A, > 0
        kt in T_e = kt i (3.71).
    back_emf_constant : float, V·s/rad, > 0
        kv in V_c = kv w (3.68); equal to kt in SI units for an ideal motor.
    gear_ratio : float, > 0
        N = motor speed / joint speed (1: direct drive, as in the thesis).
    voltage_limit : float, V, > 0
        Supply limit |Va| <= voltage_limit; ``inf`` for none.
    """

    inertia: float = 0.0236
    resistance: float = 7.72
    inductance: float = 0.16273
    damping: float = 0.003
    torque_constant: float = 1.25
    back_emf_constant: float = 1.25
    gear_ratio: float = 1.0
    voltage_limit: float = math.inf

    def __post_init__(self):
        for name in ("inertia", "resistance", "inductance", "torque_constant",
                     "back_emf_constant", "gear_ratio"):
            object.__setattr__(self, name, v.positive(name, getattr(self, name)))
        object.__setattr__(self, "damping", v.nonnegative("damping", self.damping))
        object.__setattr__(self, "voltage_limit", _limit("voltage_limit", self.voltage_limit))

    def pack(self) -> np.ndarray:
        """The packed parameter vector used by the compiled kernels (layout `MOTOR_FIELDS`)."""
        return np.array([getattr(self, name) for name in MOTOR_FIELDS], dtype=float)

    def reflected_inertia(self) -> float:
        """Rotor inertia seen at the joint, N² J, kg·m²."""
        return self.gear_ratio ** 2 * self.inertia

    def reflected_damping(self) -> float:
        """Rotor damping seen at the joint, N² B, N·m·s/rad."""
        return self.gear_ratio ** 2 * self.damping

    def state_space(self) -> control.StateSpace:
        """Linear model with state [i, w], inputs [Va, T_L] and outputs [w, i] (3.75–3.76).

        Motor-shaft quantities; the voltage limit is not part of the linear model.
        """
        import control

        ja, ra, la, b = self.inertia, self.resistance, self.inductance, self.damping
        kt, kv = self.torque_constant, self.back_emf_constant
        a = [[-ra / la, -kv / la], [kt / ja, -b / ja]]
        bm = [[1.0 / la, 0.0], [0.0, -1.0 / ja]]
        c = [[0.0, 1.0], [1.0, 0.0]]
        return control.ss(a, bm, c, np.zeros((2, 2)), states=["i", "w"],
                          inputs=["Va", "T_L"], outputs=["w", "i"], name="pmdc")

    def transfer_function(self) -> control.TransferFunction:
        """w/Va = kt / ((Ra + La s)(J s + B) + kt kv) (3.79), denominator expanded (3.80).

        With Table 3.3 this is 1.25 / (0.0038 s² + 0.1827 s + 1.5856) (3.81).
        """
        import control

        den = np.polyadd(np.polymul([self.inductance, self.resistance],
                                    [self.inertia, self.damping]),
                         [self.torque_constant * self.back_emf_constant])
        return control.tf([self.torque_constant], den, inputs="Va", outputs="w", name="pmdc")

    def first_order_transfer_function(self) -> control.TransferFunction:
        """w/Va with La neglected: kt / (Ra J s + Ra B + kt kv)."""
        import control

        ra = self.resistance
        den = [ra * self.inertia, ra * self.damping + self.torque_constant * self.back_emf_constant]
        return control.tf([self.torque_constant], den, inputs="Va", outputs="w",
                          name="pmdc-first-order")

    def step_response(self, t=None) -> control.TimeResponseData:
        """Speed response to a 1 V step of Va (`transfer_function`); ``t`` as python-control's ``timepts``."""
        import control

        return control.step_response(self.transfer_function(), timepts=t)


def _limit(name: str, value) -> float:
    """A positive number or +inf (no limit)."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        x = math.nan
    if not (x > 0.0):  # also catches NaN
        raise ValueError(f"{name} must be a number > 0 (inf for no limit), got {value!r}")
    return x
