"""Motors in the loop: a PMDC motor behind a gear on every joint (the scenario's
``[motors]`` table), with its armature current as plant state and a drive that turns
the controller's torque demand into the armature voltage.

Joint j, with the motor parameters of `smcarm.model.motor.Motor` (rotor inertia J,
damping B, Ra, La, kt, kv, gear ratio N: motor turns per joint turn)::

    (M(q) + diag(N² J)) ddq + C dq + G + F(dq) = N kt i − N² B dq + tau_d
    La di/dt = V − Ra i − kv N dq

The rotor is assumed to spin only through its own joint (the usual model of a geared
arm, and MuJoCo's and Pinocchio's ``armature``): its inertia adds N² J to the
diagonal of the mass matrix, as the plant arm's `smcarm.Arm.armature`. With
``model_rotors`` (default) the controllers' model carries it too, as a designer reads
it off the motor's data sheet; without, it is a model error the controllers must
reject.

The drive, at every controller sample, takes the torque demand tau (after the
measurement chain's delay) as the current demand i* = tau / (N kt):

* ``"voltage"``: V = Ra i* + kv N dq_m (`smcarm.model.motor.voltage_for_torque`, the
  quasi-static inverse of the armature, dq_m the velocity the controller sees), held
  over the period: the torque follows the demand with the electrical time constant
  La / Ra.
* ``"current"``: a PI current loop at ``current_rate`` on the measured current,
  V = Kp e + Ki ∫e dt + kv N dq_m with e = i* − i, tuned by pole-zero cancellation
  (Kp = La ωc, Ki = Ra ωc: the loop i/i* = ωc / (s + ωc)), ωc = 2π
  ``current_bandwidth``; the integral holds while the voltage saturates
  (anti-windup).

Every voltage is clipped to ±``voltage_limit``. Logged per joint: V, i, the energy
drawn from the supply ∫ V i dt and the copper loss ∫ Ra i² dt, integrated along the
solution like the indices. The run's ``energy`` index is then the motor's
electromechanical work ∫ N kt i dq dt, so that with kt = kv
supply = copper + ½ La i² + energy (tested).

Motors need sampled-data simulation (the drive is digital) and smcarm's own plant.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from smcarm import _checks as v
from smcarm._jit import kernel
from smcarm.model import motor as mo
from smcarm.model.motor import MOTOR_FIELDS, Motor
from smcarm.simulation.layout import DRIVE_STATE, MOTOR_SIGNALS

DRIVES = ("voltage", "current")
VOLTAGE, CURRENT = 0, 1

# the pack: a header, then one block per joint (the Motor pack, then the PI gains)
ACTIVE, MODE, TICKS, HEADER = 0, 1, 2, 3
KP, KI = len(MOTOR_FIELDS), len(MOTOR_FIELDS) + 1
BLOCK = len(MOTOR_FIELDS) + 2

(I_CUR, I_SUPPLY, I_COPPER, I_VOLT, I_INT, I_DEMAND, I_FF) = range(len(DRIVE_STATE))


@dataclass(frozen=True, kw_only=True)
class Motors:
    """A PMDC motor and gear on every joint, and their drive (module docstring).

    Every motor field takes one number for all joints or one per joint; the
    defaults are the thesis's motor (Table 3.3) in direct drive.

    Parameters
    ----------
    inertia, resistance, inductance, damping, torque_constant, back_emf_constant,
    gear_ratio, voltage_limit
        As `smcarm.model.motor.Motor` (``voltage_limit`` inf: no limit).
    drive : "voltage" or "current"
    current_rate : Hz, the current loop's rate: a whole multiple of the controller
        rate that divides the plant's step rate (rate × substeps); 0: every plant step
    current_bandwidth : Hz, > 0, the current loop's ωc / 2π; 0: current rate / 20
    model_rotors : whether the controllers' model carries the rotors' reflected inertia
    """

    inertia: float | tuple[float, ...] = v.per_joint_field(Motor.inertia)
    resistance: float | tuple[float, ...] = v.per_joint_field(Motor.resistance)
    inductance: float | tuple[float, ...] = v.per_joint_field(Motor.inductance)
    damping: float | tuple[float, ...] = v.per_joint_field(Motor.damping)
    torque_constant: float | tuple[float, ...] = v.per_joint_field(Motor.torque_constant)
    back_emf_constant: float | tuple[float, ...] = v.per_joint_field(Motor.back_emf_constant)
    gear_ratio: float | tuple[float, ...] = v.per_joint_field(Motor.gear_ratio)
    voltage_limit: float | tuple[float, ...] = v.per_joint_field(Motor.voltage_limit)
    drive: str = "voltage"
    current_rate: float = 0.0
    current_bandwidth: float = 0.0
    model_rotors: bool = True

    def __post_init__(self):
        for name in MOTOR_FIELDS:
            check = (v.nonnegative if name == "damping" else
                     mo._limit if name == "voltage_limit" else v.positive)
            object.__setattr__(self, name, v.per_joint(name, getattr(self, name), check))
        v.choice("drive", self.drive, DRIVES)
        object.__setattr__(self, "current_rate", v.nonnegative("current_rate", self.current_rate))
        object.__setattr__(self, "current_bandwidth",
                           v.nonnegative("current_bandwidth", self.current_bandwidth))
        if not isinstance(self.model_rotors, bool):
            raise ValueError(f"model_rotors must be true or false, got {self.model_rotors!r}")

    def motors(self, n: int) -> list[Motor]:
        """The n joints' motors."""
        cols = {name: v.broadcast(name, getattr(self, name), n) for name in MOTOR_FIELDS}
        return [Motor(**{name: cols[name][j] for name in MOTOR_FIELDS}) for j in range(n)]

    def joint_torque(self, current) -> np.ndarray:
        """N kt i: the torque the motors apply to their joints (what the run's work
        integral ∫ τ dq dt integrates; `smcarm.model.motor.joint_torque` in the
        kernels), for currents of shape (..., n), N·m."""
        current = np.asarray(current, dtype=float)
        n = current.shape[-1]
        return current * np.array([mj.gear_ratio * mj.torque_constant for mj in self.motors(n)])

    def reflected_inertia(self, n: int) -> np.ndarray:
        """N² J per joint, the armature the rotors add to the arm, kg·m²."""
        return np.array([m.reflected_inertia() for m in self.motors(n)])

    def with_rotors(self, arm):
        """``arm`` with the rotors' reflected inertia added to its armature."""
        n = arm.n_joints
        armature = np.array(v.broadcast("armature", arm.armature, n)) + self.reflected_inertia(n)
        return dataclasses.replace(arm, armature=tuple(float(x) for x in armature))

    def ticks(self, rate: float, substeps: int) -> int:
        """Current-loop updates per controller period (`current_rate`, checked)."""
        if self.current_rate == 0.0:
            return int(substeps)
        ratio = self.current_rate / rate
        ticks = int(round(ratio))
        if ticks < 1 or not math.isclose(ratio, ticks, rel_tol=1e-9) or substeps % ticks:
            raise ValueError(f"current_rate must be a whole multiple of the controller rate "
                             f"({v.number(rate)} Hz) that divides rate × substeps "
                             f"({v.number(rate * substeps)} Hz), got {v.number(self.current_rate)}")
        return ticks

    def bandwidth(self, rate: float, substeps: int) -> float:
        """The current loop's bandwidth, Hz (checked against its rate)."""
        loop_rate = rate * self.ticks(rate, substeps)
        if self.current_bandwidth == 0.0:
            return loop_rate / 20.0
        if self.current_bandwidth > loop_rate / 5.0:
            raise ValueError(f"current_bandwidth must be at most a fifth of the current loop's "
                             f"rate ({loop_rate / 5.0:g} Hz) for a stable discrete PI, got "
                             f"{self.current_bandwidth:g}")
        return self.current_bandwidth

    def pack(self, n: int, rate: float, substeps: int) -> np.ndarray:
        """The packed drive of an n-joint run (layout in this module)."""
        ticks = self.ticks(rate, substeps)
        wc = 2.0 * math.pi * self.bandwidth(rate, substeps)
        out = np.zeros(HEADER + n * BLOCK)
        out[:HEADER] = (1.0, DRIVES.index(self.drive), ticks)
        for j, m in enumerate(self.motors(n)):
            b = HEADER + j * BLOCK
            out[b:b + len(MOTOR_FIELDS)] = m.pack()
            out[b + KP] = m.inductance * wc
            out[b + KI] = m.resistance * wc
        return out


#: The pack of a run without motors.
OFF = np.zeros(1)


# -- kernels ----------------------------------------------------------------------------


@kernel(inline="always")
def active(dv):
    return dv.shape[0] > 1 and dv[ACTIVE] != 0.0


@kernel(inline="always")
def motor(dv, j):
    """Joint j's block: a `Motor` pack followed by the PI gains."""
    b = HEADER + j * BLOCK
    return dv[b:b + BLOCK]


@kernel(inline="always")
def _pi(mj, ds, n, j, dt):
    """One current-loop update of joint j: the voltage into ``ds``, the integral kept
    while the voltage saturates."""
    e = ds[I_DEMAND * n + j] - ds[I_CUR * n + j]
    integral = ds[I_INT * n + j] + dt * e
    volt = mj[KP] * e + mj[KI] * integral + ds[I_FF * n + j]
    clipped = mo.clip_voltage(mj, volt)
    if clipped == volt:
        ds[I_INT * n + j] = integral
    else:
        clipped = mo.clip_voltage(mj, mj[KP] * e + mj[KI] * ds[I_INT * n + j] + ds[I_FF * n + j])
    ds[I_VOLT * n + j] = clipped


@kernel
def command(dv, ds, tau, mdq, dt):
    """At a controller sample: the torque demand ``tau`` seen through the drive, with
    ``mdq`` the velocity the controller used; the current loop makes its first update
    of the period (``dt`` its period). ``ds``: the drive's state (`layout.DRIVE_STATE`)."""
    n = mdq.shape[0]
    for j in range(n):
        mj = motor(dv, j)
        if dv[MODE] == VOLTAGE:
            ds[I_VOLT * n + j] = mo.voltage_for_torque(mj, tau[j], mdq[j])
        else:
            ds[I_DEMAND * n + j] = mo.current_for_torque(mj, tau[j])
            ds[I_FF * n + j] = mo.back_emf(mj, mdq[j])
            _pi(mj, ds, n, j, dt)


@kernel
def tick(dv, ds, n, dt):
    """A current-loop update between samples (current drive only)."""
    if dv[MODE] == CURRENT:
        for j in range(n):
            _pi(motor(dv, j), ds, n, j, dt)


@kernel(inline="always")
def joint_torques(dv, current, dq, em, net):
    """The motors' torque at the joints, N kt i (``em``), and less the rotor damping,
    what the joints receive (``net``)."""
    for j in range(dq.shape[0]):
        mj = motor(dv, j)
        em[j] = mo.joint_torque(mj, current[j])
        net[j] = em[j] - mo.reflected_damping_torque(mj, dq[j])


@kernel(inline="always")
def add_stage(dv, ds, current, dq, di, b, acc):
    """di/dt of every armature at this stage into ``di``, and b × the supply power V i
    and the copper loss Ra i² into ``acc`` (2n: supply, then copper)."""
    n = dq.shape[0]
    for j in range(n):
        mj = motor(dv, j)
        volt = ds[I_VOLT * n + j]
        i = current[j]
        di[j] = mo.current_derivative(mj, i, dq[j], volt)
        acc[j] += b * (volt * i)
        acc[n + j] += b * (mj[mo.RA] * i * i)


#: Where each of `layout.MOTOR_SIGNALS` is in the drive's state (`DRIVE_STATE`), in order.
RECORDED = tuple(DRIVE_STATE.index(name) for name in MOTOR_SIGNALS)


@kernel
def record(row, at, ds, n):
    """`layout.MOTOR_SIGNALS` into row[at:at + len(MOTOR_SIGNALS) n], n columns each."""
    for k in range(len(RECORDED)):
        src = RECORDED[k] * n
        for j in range(n):
            row[at + k * n + j] = ds[src + j]
