"""One controller sample of a sampled-data loop, written once: `sample`.

At each sample a discrete-time implementation, given the plant's state,

    measure    white measurement noise on q and dq, then the measurement chain
               (`smcarm.simulation.sensors`: encoder quantisation, the velocity
               estimator's update)
    reference  q_d, dq_d, ddq_d at the sample's time
    control    the compiled controller (`smcarm.control.dispatch.controller_step`:
               torque, limits applied; the derivative of its own state)
    delay      the chain's delay line on the torque, then the estimator's
               prediction under the torque actually applied
    drive      with motors, the drive's first update of the period
               (`smcarm.simulation.drive.command`)

and then holds the torque over the period while the plant moves, and advances the
controller's state by forward Euler over the period (`advance`).

Three loops run this one kernel: the simulator's (`smcarm.simulation.kernel.sampled_loop`,
which integrates the held plant itself), a `smcarm.DiscreteController` (one sample
per call, for a user's real-time loop) and the MuJoCo plant
(`smcarm.backends.mujoco_plant`, which drives a `DiscreteController` and lets MuJoCo
integrate the held plant).
"""

from __future__ import annotations

import numpy as np

from smcarm._jit import kernel
from smcarm.control.dispatch import controller_step
from smcarm.control.references import reference
from smcarm.simulation import drive, sensors


@kernel(inline="always")
def reference_at(rp, t, t_ref, ref):
    """The time of ``ref``: it is recomputed at t unless it was computed there (RK
    stages, sample times and step ends often share a time)."""
    if t != t_ref:
        reference(rp, t, ref)
    return t


@kernel
def seed(mp):
    """Seed the compiled generator of the measurement noise from the pack ``mp``
    (`sensors.measurement_pack`), when the noise is on."""
    if sensors.noisy(mp):
        np.random.seed(int(mp[sensors.NOISE_SEED]))


@kernel(inline="always")
def sample(control, chain, motors, t, t_ref, period, measured, held, with_chain, with_motors):
    """One sample (module docstring) at time t; returns (the controller's code was
    known, the time of the reference in ``ref``).

    ``with_chain`` and ``with_motors``: whether the measurement chain and the motors
    may be on, constants of the caller (False: their code is not compiled in; True:
    the packs say whether they are on).

    ``control`` = (code, cp, rp, mp): the controller's code and pack, the reference pack
    (empty: ``ref`` holds the reference already, as the caller left it; ``t_ref`` is the
    time it was computed at) and the measurement pack (`sensors.measurement_pack`),
    ``chain`` the chain's state. ``motors`` = (dv, ds): the drive's pack (`drive.OFF` for
    none) and its state. ``measured`` = (mq, mdq), n each: the plant's q and dq in, what
    the controller used out (noisy, quantised, estimated). ``held`` = (ref, z, dz, u, cw):
    out, ``u`` (3n: the applied torque, F̂, s) and ``dz`` the controller state's
    derivative (``z`` is not advanced: `advance`); ``cw`` the controller's scratch."""
    code, cp, rp, mp = control
    dv, ds = motors
    mq, mdq = measured
    ref, z, dz, u, cw = held
    n = mq.shape[0]
    if sensors.noisy(mp):
        for j in range(n):
            mq[j] += mp[sensors.Q_STD] * np.random.standard_normal()
        for j in range(n):
            mdq[j] += mp[sensors.DQ_STD] * np.random.standard_normal()
    sensing = sensors.active(mp)
    if with_chain and sensing:
        sensors.measure(mp, chain, cp, mq, mdq)
    if rp.shape[0] > 0:
        t_ref = reference_at(rp, t, t_ref, ref)
    if not controller_step(code, cp, t, mq, mdq, ref, z, dz, u, cw):
        return False, t_ref
    if with_chain and sensing:
        sensors.actuate(mp, chain, cp, u)
    if with_motors and drive.active(dv):
        drive.command(dv, ds, u, mdq, period / int(dv[drive.TICKS]))
    return True, t_ref


@kernel(inline="always")
def advance(z, dz, period):
    """The controller's state over one period by forward Euler: z += period dz."""
    for i in range(z.shape[0]):
        z[i] += period * dz[i]
