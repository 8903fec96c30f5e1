"""The sampled-data closed loop with MuJoCo as the plant.

The same loop as `smcarm.simulation.kernel.sampled_loop`, with the plant integrated
by MuJoCo instead of smcarm's RK steps: at each sample t_k = k T the controller
(`smcarm.DiscreteController`, the same compiled step the simulator uses) reads the
arm's q, dq (plus the scenario's measurement noise, drawn from the same seeded
stream as the simulator's), and its torque is held for the period as
``qfrc_applied`` while MuJoCo takes T / timestep steps.

Friction and disturbance are forces of the plant, not of the controller: smcarm's
RK stages evaluate F(dq) and tau_d(t) at each stage's state and time, and so does
MuJoCo here. They enter as a passive force,

    qfrc_passive += tau_d(d.time) − F(qvel),

added by MuJoCo's passive-force callback (``mjcb_passive``), which MuJoCo calls in
every evaluation of the dynamics -- each stage of its RK4, with ``d.time`` and
``qvel`` at the stage. The sampled torque alone is held. (Holding the friction too,
at each step's start, was a first-order error in the timestep that the Coulomb
term's sgn(dq) makes large wherever dq crosses zero: on the Panda's wrist joint, of
inertia 0.0067 kg m², 0.3 N m of Coulomb friction is 46 rad/s² that switches side
within a step; `smcarm validate` then reported the sliding-mode laws, whose
chattering crosses dq = 0 hundreds of times a second, as differing.)
The callback is process-wide in MuJoCo: `simulate_mujoco` installs one dispatcher
that acts on the ``MjData`` of its running simulations only (threads included) and
hands any other to the callback installed before it.

With a measurement chain (``sensors``, `smcarm.simulation.sensors.Sensors`) the
controller sees what the simulator's controller sees: the `DiscreteController` is
given the chain and the noise (its ``sensors`` and ``noise``), and its step is the
simulator's one sample kernel (`smcarm.simulation.sample.sample`), which quantises the
angles, estimates the velocities, delays the torque and tells the EKF the torque
applied; the plant reads only its public results (`tau`, `fhat`, `s`, `state`,
`estimate`, `desired`, `sample_time`). With jitter each sample period's MuJoCo
steps are stretched to reach the true next sample time (``opt.timestep`` set per
sample).

With payload events (``payloads``, a `smcarm.task.payload.PayloadSchedule`) the
plant changes as smcarm's does: the last link's body carries what is picked, the
combined rigid body of `smcarm.Arm.with_payload` (masses add, the centre of mass is
the mean, the inertias move to it), written into ``mjModel`` (``body_mass``,
``body_ipos``, ``body_inertia``, ``body_iquat``, then ``mj_setConst``:
`smcarm.backends.mujoco.MujocoArm.set_inertial`) before the first MuJoCo step that
starts at or after the event -- the comparison `smcarm.model.arm_dynamics.plant_at`
makes at each of smcarm's held steps, at the same step start times, so on the
control grid both plants switch at the event's sample. A place writes the bare
link back. The values are those MuJoCo compiles for the carried arm (a model of
``payload.on(arm)`` compiled once per payload), so M(q) and G(q) after a pick equal
the carried arm's. With ``payloads_in_model`` the controller's model is told of the
events too (`smcarm.DiscreteController`'s ``payloads``), as `smcarm.simulate` does.

The result is an `smcarm.Result` like the simulator's. Its "dense" indices are the
trapezoidal rule over every MuJoCo step (second order in the timestep, the held
torque of each step in the work and effort integrands); its rows are at the
controller samples (``output_every`` as in `smcarm.Sampled`).
"""

from __future__ import annotations

import dataclasses
import math
import threading

import numpy as np
from numba import njit

from smcarm._jit import OPTIONS
from smcarm._checks import number
from smcarm.control.base import Controller
from smcarm.control.references import Reference, reference
from smcarm.deploy import DiscreteController
from smcarm.model.arm import Arm
from smcarm.model.disturbance import Disturbance, joint_disturbance
from smcarm.model.friction import Friction, joint_friction
from smcarm.simulation import kernel as k
from smcarm.simulation.result import Result
from smcarm.simulation.run import torque_limit
from smcarm.simulation.sensors import Sensors
from smcarm.simulation.settings import MeasurementNoise, Sampled
from smcarm.task.payload import PayloadSchedule


@njit(**OPTIONS)
def add_plant_forces(fp, dp, t, dq, out):
    """out += tau_d(t) − F(dq): the plant's own forces, added to MuJoCo's passive force."""
    n = dq.shape[0]
    for j in range(n):
        out[j] += joint_disturbance(dp, t, n, j) - joint_friction(fp, n, j, dq[j])


#: id(MjData) -> (data, fp, dp, qvel, qfrc_passive) of each running `simulate_mujoco`
_RUNNING: dict = {}
_LOCK = threading.Lock()
#: Held by each run from its model's compilation to its end: MuJoCo calls the passive
#: callback while it compiles a model too, with data of its own that the Python
#: bindings cannot hand over ("engine error: Python exception raised"), so no model may
#: be compiled in this process while a run has the callback installed.
_RUN_LOCK = threading.RLock()
_PREVIOUS = [None]   # the passive callback installed before `_passive`


def _passive(model, data):
    """MuJoCo's ``mjcb_passive``: the plant's friction and disturbance at this stage."""
    entry = _RUNNING.get(id(data))
    if entry is None or entry[0] is not data:
        if _PREVIOUS[0] is not None:
            _PREVIOUS[0](model, data)
        return
    _, fp, dp, qvel, qfrc_passive = entry
    add_plant_forces(fp, dp, data.time, qvel, qfrc_passive)


def _attach(data, fp, dp):
    import mujoco

    with _LOCK:
        if not _RUNNING:
            _PREVIOUS[0] = mujoco.get_mjcb_passive()
            mujoco.set_mjcb_passive(_passive)
        _RUNNING[id(data)] = (data, fp, dp, data.qvel, data.qfrc_passive)


def _detach(data):
    import mujoco

    with _LOCK:
        _RUNNING.pop(id(data), None)
        if not _RUNNING:
            mujoco.set_mjcb_passive(_PREVIOUS[0])
            _PREVIOUS[0] = None


@njit(**OPTIONS)
def references_at(rp, t, out):
    """The reference at each time of ``t`` into the rows of ``out`` (len(t), 3n)."""
    for i in range(t.shape[0]):
        reference(rp, t[i], out[i])


def simulate_mujoco(arm: Arm, controller: Controller, *, reference: Reference,
                    friction: Friction | None = None, disturbance: Disturbance | None = None,
                    noise: MeasurementNoise | None = None, settings: Sampled | None = None,
                    t_final: float = 10.0, x0=None, timestep: float = 1e-4,
                    integrator: str = "RK4", sensors: Sensors | None = None,
                    tracking_bound=None, transient: float = 2.0, payloads=None,
                    payloads_in_model: bool = False) -> Result:
    """Run ``controller`` on ``arm`` integrated by MuJoCo (module docstring).

    Arguments as `smcarm.simulate` (sampled-data settings only; ``sensors`` the
    measurement chain; ``tracking_bound`` and ``transient`` the status check;
    ``payloads`` and ``payloads_in_model`` the picks and places), plus MuJoCo's
    ``timestep`` (s; it must divide the controller period) and ``integrator``.
    Only the physical model is a rigid body: an arm with another ``model`` is
    refused (`smcarm.backends.mujoco.MujocoArm` would build the physical one)."""

    settings = Sampled() if settings is None else settings
    if not isinstance(settings, Sampled):
        raise ValueError("plant.engine = 'mujoco' runs the sampled-data loop: settings must be "
                         f"smcarm.Sampled, got {type(settings).__name__}")
    if arm.model != "physical":
        raise ValueError(f"plant.engine = 'mujoco' integrates rigid bodies: arm.model must be "
                         f"'physical', got {arm.model!r}")
    friction = friction or Friction()
    disturbance = disturbance or Disturbance()
    noise = noise or MeasurementNoise()
    period = settings.period
    sub = int(round(period / timestep))
    if sub < 1 or not math.isclose(sub * timestep, period, rel_tol=1e-9):
        raise ValueError(f"plant.timestep must divide the controller period "
                         f"({number(period)} s), got {number(timestep)}")
    samples = int(round(t_final * settings.rate))
    if not math.isclose(samples / settings.rate, t_final, rel_tol=1e-9):
        raise ValueError(f"t_final must be a whole number of controller periods "
                         f"(1/rate = {number(period)} s), got {number(t_final)}")
    if samples % settings.output_every:
        raise ValueError(f"output_every must divide the number of samples ({samples}), "
                         f"got {settings.output_every}")
    if payloads_in_model not in (True, False):
        raise ValueError(f"payloads_in_model must be true or false, got {payloads_in_model!r}")
    if payloads is not None and not isinstance(payloads, PayloadSchedule):
        raise ValueError(f"payloads must be a smcarm.task.payload.PayloadSchedule, got "
                         f"{type(payloads).__name__}")
    if payloads is None or not payloads.events:
        if payloads_in_model:
            raise ValueError("payloads_in_model goes with payloads (a PayloadSchedule)")
        payloads = None
    else:
        payloads.check(t_final, period)
    h = period / sub
    import mujoco

    from smcarm.backends.mujoco import MujocoArm

    n = arm.n_joints
    with _RUN_LOCK:  # one run at a time: the callback is the process's (`_RUN_LOCK`)
        plant = MujocoArm(arm, timestep=h, integrator=integrator)
        tool = _tool_bodies(plant, arm, payloads, h, integrator)
        assert np.array_equal(plant.qadr, np.arange(n)) and np.array_equal(plant.dofadr, np.arange(n))
        model, data = plant.model, plant.data
        x0 = np.zeros(2 * n) if x0 is None else np.asarray(x0, dtype=float)
        data.qpos[:], data.qvel[:] = x0[:n], x0[n:]
        # the simulator's sample, measurement chain and noise included, through the
        # controller's public interface
        dc = DiscreteController(controller, arm, rate=settings.rate, reference=reference,
                                payloads=payloads if payloads_in_model else None,
                                sensors=sensors if sensors is not None and sensors.active else None,
                                noise=noise)
        fp, dp = friction.pack(n), disturbance.pack(n)
        _attach(data, fp, dp)
        try:
            mujoco.mj_forward(model, data)
            return _loop(plant, dc, arm, controller, reference, fp, dp, noise, settings,
                         sensors, samples, sub, h, t_final, integrator, tracking_bound, transient,
                         tool)
        finally:
            _detach(data)


def _tool_bodies(plant, arm, payloads, h, integrator):
    """(event times, the last link's inertial per schedule segment) for `_loop`:
    segment 0 the bare link, segment i what `PayloadSchedule.segments` carries from
    event i on, each as MuJoCo compiles ``payload.on(arm)`` (`MujocoArm.inertial`).
    None without events."""
    if payloads is None:
        return None
    from smcarm.backends.mujoco import MujocoArm

    bare = plant.inertial()
    carried = {}
    values = []
    for _, payload in payloads.segments():
        if payload is None:
            values.append(bare)
            continue
        if id(payload) not in carried:
            carried[id(payload)] = MujocoArm(payload.on(arm), timestep=h,
                                             integrator=integrator).inertial()
        values.append(carried[id(payload)])
    return np.array([e.time for e in payloads.events]), values


def _loop(plant, dc, arm, controller, reference, fp, dp, noise, settings, sensors,
          samples, sub, h, t_final, integrator, tracking_bound, transient, tool):
    """`simulate_mujoco`'s loop, with `_passive` attached to ``plant.data``; ``tool``
    from `_tool_bodies`."""
    import mujoco

    model, data = plant.model, plant.data
    times, inertials = tool if tool is not None else (np.empty(0), [])
    segment, events = 0, times.size  # the schedule's segment in force on MuJoCo's model
    n = arm.n_joints
    period = settings.period
    qpos, qvel, qfrc = data.qpos, data.qvel, data.qfrc_applied
    nc = controller.state_size(n)
    sensing = sensors is not None and sensors.active
    jitter = sensing and sensors.jitter > 0.0
    # per sample: its time, q, dq, measured q, dq, ref, tau, fhat, s, z
    S = samples + 1
    st = np.empty(S)
    sq, sdq, smq, smdq = (np.empty((S, n)) for _ in range(4))
    stau, sfhat, ss = np.empty((S, n)), np.empty((S, n)), np.empty((S, n))
    sz = np.empty((S, nc))
    sref = np.empty((S, 3 * n))
    # every MuJoCo step's end time and state, for the dense integrals
    steps_t = np.empty(samples * sub + 1)
    steps_q = np.empty((samples * sub + 1, n))
    steps_dq = np.empty((samples * sub + 1, n))
    steps_t[0], steps_q[0], steps_dq[0] = 0.0, qpos, qvel
    mq, mdq, applied = np.empty(n), np.empty(n), np.empty(n)
    status, bad_joint, t_status, done = k.OK, 0, t_final, S
    t_next = 0.0
    for kk in range(S):
        t = t_next
        mq[:] = qpos
        mdq[:] = qvel
        st[kk], sq[kk], sdq[kk] = t, mq, mdq
        sz[kk] = dc.state
        applied[:] = dc.step(t, mq, mdq)  # noise, chain, controller, delay: the torque applied
        smq[kk], smdq[kk] = dc.estimate
        stau[kk], sfhat[kk], ss[kk] = applied, dc.fhat, dc.s
        sref[kk] = dc.desired
        if kk == samples:
            break
        t_next = (kk + 1) * period
        hk = h
        if jitter:  # the period's steps stretched to the true next sample time
            t_next = dc.sample_time(kk + 1, samples)
            hk = (t_next - t) / sub
            model.opt.timestep = hk
        i0 = kk * sub
        qfrc[:] = applied  # held; friction and disturbance come from `_passive` per stage
        for i in range(sub):
            ts = t + i * hk  # the simulator's step times, not a running sum
            if segment < events and ts >= times[segment]:
                # the plant in force at the step's start, as `held_step`'s plant_at(pp, ts)
                while segment < events and ts >= times[segment]:
                    segment += 1
                plant.set_inertial(inertials[segment])
            data.time = ts
            mujoco.mj_step(model, data)
            steps_q[i0 + i + 1], steps_dq[i0 + i + 1] = qpos, qvel
            steps_t[i0 + i + 1] = t_next if i == sub - 1 else t + (i + 1) * hk
        bad = np.nonzero(~(np.abs(qpos) <= settings.q_max) | ~(np.abs(qvel) <= settings.dq_max))[0]
        if bad.size:
            status, bad_joint, t_status, done = k.DIVERGED, int(bad[0]) + 1, t_next, kk + 1
            break
    rows = _rows(dc, reference, arm, st, sq, sdq, sref, stau, sfhat, ss, sz, steps_t, steps_q,
                 steps_dq, fp, sub, done, settings.output_every)
    stats = np.zeros(len(k.STATS))
    stats[k.S_STATUS], stats[k.S_T_STATUS], stats[k.S_JOINT] = status, t_status, bad_joint
    stats[k.S_STEPS] = (done - 1) * sub
    stats[k.S_H_MIN] = h
    stats[k.S_T_COLLAPSE] = math.nan
    stats[k.S_STIFF] = -1
    stats[k.S_ROWS] = rows.shape[0]
    described = {**settings.describe(), "t_final": t_final, "engine": "mujoco",
                 "timestep": h, "integrator": integrator}
    message = ("completed" if status == k.OK else
               f"diverged at t = {t_status:.4g} s: joint {bad_joint} left |q| <= {settings.q_max:g} rad, "
               f"|dq| <= {settings.dq_max:g} rad/s or turned NaN (MuJoCo plant)")
    result = Result.from_rows(controller.name, rows, stats, controller.state_labels(n), described,
                              message, list(k.STATS), n, arm.joint_names, arm.joint_types,
                              torque_limit(controller, n), arm.limits_on_every_joint("velocity"))
    if sensing:
        idx = np.arange(0, done, settings.output_every)
        result = dataclasses.replace(result, q_measured=smq[idx], dq_measured=smdq[idx])
    return result.check_tracking(tracking_bound, transient=transient)


def _rows(dc, ref_obj, arm, st, sq, sdq, sref, stau, sfhat, ss, sz, steps_t, steps_q, steps_dq,
          fp, sub, done, every):
    """Output rows in the simulator's layout (`smcarm.simulation.kernel.row_layout`)."""
    n = sq.shape[1]
    nc = sz.shape[1]
    lay = k.row_layout(n, nc)
    # dense integrals: trapezoid over each MuJoCo step, the sample's torque held
    m = (done - 1) * sub
    t_steps = steps_t[:m + 1]
    ref = np.empty((m + 1, 3 * n))
    references_at(np.asarray(ref_obj.pack(arm)), t_steps, ref)
    e = steps_q[:m + 1] - ref[:, :n]
    tau = np.repeat(stau[:max(done - 1, 0)], sub, axis=0)  # torque over step i
    left = _integrands(t_steps[:-1], e[:-1], steps_dq[:m], tau)
    right = _integrands(t_steps[1:], e[1:], steps_dq[1:m + 1], tau)
    cum = np.zeros((m + 1, left.shape[1]))
    np.cumsum(0.5 * np.diff(t_steps)[:, None] * (left + right), axis=0, out=cum[1:])
    idx = np.arange(0, done, every)
    rows = np.zeros((idx.size, k.row_size(n, nc)))
    rows[:, 0] = st[idx]
    rows[:, lay["q"]], rows[:, lay["dq"]] = sq[idx], sdq[idx]
    rows[:, lay["qd"]], rows[:, lay["dqd"]] = sref[idx, :n], sref[idx, n:2 * n]
    rows[:, lay["tau"]], rows[:, lay["fhat"]], rows[:, lay["s"]] = stau[idx], sfhat[idx], ss[idx]
    f = np.empty(n)
    from smcarm.model.friction import friction_torque
    for r, i in enumerate(idx):
        friction_torque(fp, np.ascontiguousarray(sdq[i]), f)
        rows[r, lay["friction"]] = f
    rows[:, lay["integrals"]] = cum[idx * sub]
    rows[:, lay["controller"]] = sz[idx]
    return rows


def _integrands(t, e, dq, tau):
    """|e|, t|e|, e², t e², tau dq, tau², kind-major (`smcarm.simulation.kernel.QUAD`)."""
    ae = np.abs(e)
    tt = t[:, None]
    return np.hstack([ae, tt * ae, e * e, tt * e * e, tau * dq, tau * tau])
