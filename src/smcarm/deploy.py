"""A controller to run on hardware: `DiscreteController`.

The sampled-data simulator (`smcarm.simulation.kernel.sampled_loop`) runs a
controller as a discrete-time implementation does: at each sample it reads the
measured joint state, evaluates the reference, calls the compiled controller
(`smcarm.control.dispatch.controller_step`: torque, limits applied), holds the
torque for one period, and advances the controller's own state (super-twisting
integral z, adaptive weights θ) by forward Euler over the period. A
`DiscreteController` is that same sequence, one sample per call, for a user's own
loop -- a ROS 2 timer callback, a real-time thread, a test bench. Fed the
simulator's measured samples it returns the simulator's torques bit for bit
(tests/test_deploy.py).

The sample is the simulator's own kernel (`smcarm.simulation.sample.sample`), so the
two cannot drift apart. Every call goes to one compiled entry point (`deploy_step`) on buffers
preallocated at construction: nothing is allocated per call, in Python or in
compiled code. The returned torque is a read-only view of the controller's
buffer, overwritten by the next call (copy it to keep it).

Velocity estimation: with ``estimator="difference"`` (or an
`smcarm.simulation.estimators.Difference` / `EKF` object, e.g.
``EKF(encoder_counts=4096)``: the filter needs its measurement noise) `step` takes the joint
angles only and estimates the velocities itself, with the kernels the simulator's
measurement chain uses (`smcarm.simulation.estimators`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from smcarm import _checks as v
from smcarm._jit import OPTIONS, kernel
from smcarm.control.base import Controller, work_size
from smcarm.control.references import Reference
from smcarm.model.arm import Arm
from smcarm.simulation import drive
from smcarm.simulation import estimators as est
from smcarm.simulation import sensors as sensors_
from smcarm._packing import block, start
from smcarm.simulation.sample import advance, sample, seed
from smcarm.simulation.settings import MeasurementNoise

#: The error for a missing dq: the calls that work, in full (the EKF needs its noise).
NO_DQ = ("dq is needed: this controller has no estimator; give dq, or estimate it from q "
         "with estimator='difference' or estimator=EKF(encoder_counts=4096) (or "
         "EKF(measurement_std=...) in rad), EKF from smcarm.simulation.estimators")

#: What the buffer of a DiscreteController holds, in order (sizes for n joints,
#: nc controller states): reference (3n), controller output u (3n: tau, F̂, s),
#: controller state z (nc), its derivative dz (max(nc, 1)), estimated q and dq
#: (2n), the controller's scratch (`smcarm.control.base.work_size`), then the
#: measurement chain's state with its estimator's (`smcarm.simulation.sensors.work_size_k`).
BUFFER = ("ref", "u", "z", "dz", "q_hat", "dq_hat", "scratch", "chain")
B_REF, B_U, B_Z, B_DZ, B_Q_HAT, B_DQ_HAT, B_SCRATCH, B_CHAIN = range(len(BUFFER))


@kernel
def buffer_sizes(n, nc, ws, chain):
    """The size of each `BUFFER` block, in its order (``ws`` the controller's scratch,
    ``chain`` the measurement chain's state)."""
    return (3 * n, 3 * n, nc, max(nc, 1), n, n, ws, chain)


@kernel(inline="always")
def _views(buf, n, nc, ws):
    """The views of the buffer, in `BUFFER`'s order (the chain's state: the rest)."""
    s = buffer_sizes(n, nc, ws, buf.shape[0] - start(buffer_sizes(n, nc, ws, 0), B_CHAIN))
    return (block(buf, s, B_REF), block(buf, s, B_U), block(buf, s, B_Z), block(buf, s, B_DZ),
            block(buf, s, B_Q_HAT), block(buf, s, B_DQ_HAT), block(buf, s, B_SCRATCH),
            block(buf, s, B_CHAIN))


#: `deploy_step` status codes.
OK, UNKNOWN_CODE, BAD_Q, BAD_DQ = 0, 1, 2, 3


@kernel
def deploy_step(code, cp, rp, mp, buf, t, q, dq, period, n, nc, ws):
    """One sample of the discrete-time controller; returns a status (`OK` ...).

    ``q`` (n) is the measured joint position; ``dq`` (n) the measured velocity,
    ignored when the measurement pack ``mp`` (`smcarm.simulation.sensors.measurement_pack`)
    has an estimator (it then makes q̂, dq̂ from ``q``). The reference is evaluated
    from ``rp`` at ``t``, or, when ``rp`` is empty, read from the buffer as the caller
    left it. The sample itself is the simulator's (`smcarm.simulation.sample.sample`:
    noise, chain, controller, delay); then z advances by ``period`` dz (forward Euler).
    A non-finite measurement or an unknown controller code changes nothing and
    returns its status."""
    ref, u, z, dz, qh, dqh, w, chain = _views(buf, n, nc, ws)
    estimated = sensors_.estimates(mp)
    for j in range(n):
        if not math.isfinite(q[j]):
            return BAD_Q
        if not estimated and not math.isfinite(dq[j]):
            return BAD_DQ
    for j in range(n):
        qh[j] = q[j]
        dqh[j] = dq[j]
    known, _ = sample((code, cp, rp, mp), chain, (drive.OFF, buf[0:0]), t, math.nan, period,
                      (qh, dqh), (ref, z, dz, u, w), True, False)
    if not known:
        return UNKNOWN_CODE
    advance(z, dz, period)
    return OK


@njit(**OPTIONS)
def deploy_many(code, cp, rp, mp, buf, t, q, dq, period, n, nc, ws, out):
    """`deploy_step` for each row k of ``t`` (N), ``q`` (N, n), ``dq`` (N, n); the
    torques into ``out`` (N, n). Returns (samples done, status of the first failure)."""
    u = _views(buf, n, nc, ws)[B_U]
    for k in range(t.shape[0]):
        status = deploy_step(code, cp, rp, mp, buf, t[k], q[k], dq[k], period, n, nc, ws)
        if status != OK:
            return k, status
        for j in range(n):
            out[k, j] = u[j]
    return t.shape[0], OK


_FAILURES = {UNKNOWN_CODE: "the controller's code is unknown to the compiled dispatch",
             BAD_Q: "q must be finite (no NaN or inf)", BAD_DQ: "dq must be finite (no NaN or inf)"}


class DiscreteController:
    """A controller for a real-time loop at a fixed ``rate``.

    Parameters
    ----------
    controller : smcarm controller (SMC, STSMC, AFSMC, AFSTSMC, PID, CTC)
        Gains, torque limits and the controller's own arm model (``controller.model``;
        ``arm`` if it has none).
    arm : smcarm.Arm
        The arm the controller drives (its joint count; its model where the
        controller has none).
    rate : float, Hz, > 0
        The sample rate; the controller's state advances by 1/rate per `step`.
    reference : smcarm reference (Sinusoid, Step, Quintic, ...) or None
        Evaluated at the ``t`` of each `step`. None: the caller streams the
        reference with `set_reference` (a set point, or a trajectory generator's
        q_d, dq_d, ddq_d each sample); after `reset` it holds the reset pose.
    estimator : None, "difference", or an estimator object
        None: `step` takes measured q and dq. Otherwise `step` takes q only and the
        velocities come from a filtered finite difference
        (`smcarm.simulation.estimators.Difference`, default: unfiltered) or an
        extended Kalman filter on the controller's model
        (`smcarm.simulation.estimators.EKF`; it needs its measurement noise, e.g.
        ``EKF(encoder_counts=4096)``, so ``"ekf"`` alone is refused with that call).
    payloads : smcarm.task.payload.PayloadSchedule or None
        Picks and places the controller is told of: from each event's time (the ``t``
        of `step`) its model carries the payload picked, until it is placed.
    sensors, noise : smcarm.Sensors, smcarm.MeasurementNoise, or None
        The simulator's measurement chain and noise, for a plant simulated outside
        smcarm's own loop (the MuJoCo plant drives one this way): `step` then takes
        the plant's true q and dq and adds what the simulator adds -- the noise
        (drawn from numba's generator, seeded by `reset`), the encoder, the velocity
        estimator, the delay line; `tau` is the torque applied. Not with ``estimator``
        (the chain's ``velocity`` chooses it).

    All joint vectors have shape (n,), n = ``arm.n_joints``, dtype float64.
    """

    def __init__(self, controller: Controller, arm: Arm, *, rate: float,
                 reference: Reference | None = None, estimator=None, payloads=None,
                 sensors=None, noise: MeasurementNoise | None = None):
        if not isinstance(controller, Controller):
            raise ValueError(f"controller must be an smcarm controller, got {type(controller).__name__}")
        if not isinstance(arm, Arm):
            raise ValueError(f"arm must be an smcarm.Arm, got {type(arm).__name__}")
        if reference is not None and not isinstance(reference, Reference):
            raise ValueError(f"reference must be an smcarm reference or None, got "
                             f"{type(reference).__name__}")
        self.controller, self.arm = controller, arm
        self.rate = v.positive("rate", rate)
        self.period = 1.0 / self.rate  # as smcarm.Sampled.period
        n = arm.n_joints
        nc = controller.state_size(n)
        self.n_joints, self._nc, self._ws = n, nc, work_size(n)
        self._code = int(controller.code)
        self._run = controller.in_torque_units(arm)  # what the loop runs: torque-unit gains
        self._cp = self._run.pack(arm, schedule=payloads)
        self._rp = reference.pack(arm) if reference is not None else np.empty(0)
        self.reference = reference
        self.estimator = est.resolve(estimator, n)
        if noise is not None and not isinstance(noise, MeasurementNoise):
            raise ValueError(f"noise must be an smcarm.MeasurementNoise or None, got "
                             f"{type(noise).__name__}")
        if sensors is not None and not isinstance(sensors, sensors_.Sensors):
            raise ValueError(f"sensors must be an smcarm.Sensors or None, got "
                             f"{type(sensors).__name__}")
        if sensors is not None and self.estimator is not None:
            raise ValueError("sensors and estimator do not go together: the chain's velocity "
                             "field chooses its estimator")
        noise = noise or MeasurementNoise()
        self.sensors, self.noise = sensors, noise
        if self.estimator is not None:  # the chain with its estimator only
            ep = self.estimator.pack(n, self.period)
            chain = sensors_.chain_pack(n, np.zeros(n), ep)
            self._mp = np.concatenate([noise.pack(), chain])
        else:
            self._mp = sensors_.measurement_pack(noise, sensors, n, self.period)
        self._estimates = self.estimator is not None
        sizes = buffer_sizes(n, nc, self._ws, int(sensors_.work_size_k(self._mp)))
        self._buf = np.zeros(sum(sizes))
        ref, u, z, dz, qh, dqh, w, chain_state = self._views()
        self._ref, self._z, self._chain = ref, z, chain_state
        self._qh, self._dqh = qh, dqh
        self._tau, self._fhat, self._s = (_readonly(u[0:n]), _readonly(u[n:2 * n]),
                                          _readonly(u[2 * n:3 * n]))
        self._desired = _readonly(ref)
        self._zeros = np.zeros(n)
        self._shape = (n,)
        self.reset()

    def _views(self):
        """The buffer's blocks (`BUFFER`)."""
        sizes = buffer_sizes(self.n_joints, self._nc, self._ws, 0)[:-1]
        ends = np.cumsum(sizes)
        b = self._buf
        return (*(b[e - s:e] for s, e in zip(sizes, ends)), b[ends[-1]:])

    # -- the loop -------------------------------------------------------------------------

    def reset(self, q0=None) -> None:
        """Back to the initial controller state (z = 0, θ = θ0), torque zero.

        ``q0`` (n), the joint positions at the start: with a streamed reference it
        becomes the held set point; an estimator starts from it (without it, from
        the first measurement)."""
        n = self.n_joints
        q0 = None if q0 is None else v.vector("q0", q0, n)
        self._buf[:] = 0.0
        # the arm is taken to start at rest, at q0 where it is given
        self._z[:] = self._run.initial_state_at(
            n, np.zeros(n) if q0 is None else q0.copy(), np.zeros(n))
        if self.reference is None and q0 is not None:
            self._ref[0:n] = q0
        if sensors_.active(self._mp):
            sensors_.start(self._mp, self._chain, np.empty(0) if q0 is None else q0)
        seed(self._mp)

    def set_reference(self, qd, dqd=None, ddqd=None) -> None:
        """The reference for the next `step` calls (streamed reference only): q_d, and
        dq_d, ddq_d (zero when omitted)."""
        if self.reference is not None:
            raise ValueError("set_reference: this controller evaluates its own reference "
                             f"({type(self.reference).__name__}); make it with reference=None to "
                             "stream one")
        n = self.n_joints
        r = self._ref
        r[0:n] = _vec(qd, self._shape, "qd")
        r[n:2 * n] = self._zeros if dqd is None else _vec(dqd, self._shape, "dqd")
        r[2 * n:] = self._zeros if ddqd is None else _vec(ddqd, self._shape, "ddqd")

    def step(self, t: float, q, dq=None) -> np.ndarray:
        """The joint torque (n) to apply until the next sample, from the measured q (and
        dq, which must be omitted when an estimator is configured) at time ``t``.

        The result is a read-only view, overwritten by the next call."""
        if q.__class__ is not np.ndarray or q.dtype != np.float64 or q.shape != self._shape:
            q = _vec(q, self._shape, "q")
        if self._estimates:
            if dq is not None:
                raise ValueError("dq must be omitted: this controller estimates the velocities "
                                 f"({type(self.estimator).__name__})")
            dq = self._zeros
        elif dq is None:
            raise ValueError(NO_DQ)
        elif dq.__class__ is not np.ndarray or dq.dtype != np.float64 or dq.shape != self._shape:
            dq = _vec(dq, self._shape, "dq")
        status = deploy_step(self._code, self._cp, self._rp, self._mp, self._buf, float(t), q, dq,
                             self.period, self.n_joints, self._nc, self._ws)
        if status:
            raise ValueError(_FAILURES[status])
        return self._tau

    def step_many(self, t, q, dq=None) -> np.ndarray:
        """`step` for each sample of ``t`` (N), ``q`` (N, n) and ``dq`` (N, n; omitted
        with an estimator), in one compiled call; returns the torques (N, n), a new
        array. The controller's state carries on from where it was and is left after
        the last sample."""
        n = self.n_joints
        t = np.ascontiguousarray(t, dtype=float)
        if t.ndim != 1:
            raise ValueError(f"t must have shape (N,), got shape {t.shape}")
        q = _samples(q, (t.size, n), "q")
        if self._estimates:
            if dq is not None:
                raise ValueError("dq must be omitted: this controller estimates the velocities "
                                 f"({type(self.estimator).__name__})")
            dq = q
        elif dq is None:
            raise ValueError(NO_DQ)
        else:
            dq = _samples(dq, (t.size, n), "dq")
        out = np.empty((t.size, n))
        done, status = deploy_many(self._code, self._cp, self._rp, self._mp, self._buf, t, q, dq,
                                   self.period, n, self._nc, self._ws, out)
        if status:
            raise ValueError(f"sample {done}: {_FAILURES[status]}")
        return out

    # -- what it holds ---------------------------------------------------------------------

    @property
    def tau(self) -> np.ndarray:
        """The torque of the last `step` (read-only view)."""
        return self._tau

    @property
    def fhat(self) -> np.ndarray:
        """The friction estimate F̂ of the last `step` (zeros for controllers without one)."""
        return self._fhat

    @property
    def s(self) -> np.ndarray:
        """The sliding variable of the last `step`."""
        return self._s

    @property
    def state(self) -> np.ndarray:
        """A copy of the controller's internal state (labels: ``controller.state_labels``)."""
        return self._z.copy()

    @property
    def estimate(self) -> tuple[np.ndarray, np.ndarray]:
        """Copies of the (q, dq) the controller used at the last `step`: the
        estimator's, or what the measurement chain made of those given (with neither,
        those given)."""
        return self._qh.copy(), self._dqh.copy()

    @property
    def desired(self) -> np.ndarray:
        """The reference the last `step` used (read-only view of 3n: q_d, dq_d, ddq_d)."""
        return self._desired

    def sample_time(self, k: int, samples: int) -> float:
        """The true time of sample k of ``samples``: k / rate, moved by the measurement
        chain's jitter (`smcarm.Sensors`), as the simulator samples."""
        if not sensors_.active(self._mp):
            return k * self.period
        return float(sensors_.sample_time(self._mp, k, samples, self.period))

    def __repr__(self) -> str:
        return (f"DiscreteController({self.controller.name}, {self.n_joints} joints, "
                f"{self.rate:g} Hz, estimator={type(self.estimator).__name__ if self.estimator else None})")


def _readonly(a: np.ndarray) -> np.ndarray:
    view = a.view()
    view.setflags(write=False)
    return view


def _vec(x, shape, name) -> np.ndarray:
    a = v.vector(name, x, shape[0])
    return np.ascontiguousarray(a, dtype=np.float64)


def _samples(x, shape, name) -> np.ndarray:
    try:
        a = np.ascontiguousarray(x, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be an array of numbers of shape {shape}, got {x!r}") from None
    if a.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite (no NaN or inf)")
    return a


__all__ = ["DiscreteController"]
