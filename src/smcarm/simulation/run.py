"""Assemble closed loops and run them through the compiled kernels.

`simulate` runs one parameter set; `simulate_batch` runs many (plants, gains,
initial states) in one compiled call. Both take the same arguments, the batch
taking sequences where a single run takes one value.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Sequence

import numpy as np

from smcarm import _checks as v
from smcarm.control.base import Controller
from smcarm.control.references import Reference, Sinusoid
from smcarm.model.arm import Arm
from smcarm.model.disturbance import Disturbance
from smcarm.model.friction import Friction
from smcarm.simulation import drive
from smcarm.simulation import kernel as k
from smcarm.simulation.drive import Motors
from smcarm.simulation.layout import extra_layout
from smcarm.simulation.result import Result
from smcarm.simulation.sensors import Sensors, measurement_pack
from smcarm.simulation.settings import Continuous, MeasurementNoise, Sampled
from smcarm.simulation.tableaux import DP5, FIXED_STEP


class SolverWarning(UserWarning):
    """The adaptive step collapsed: the loop is sliding or chattering."""


#: Sampled runs of a two-link closed-form arm with a 4-stage method take
#: `kernel.held_step_two_link` (the generic step's numbers, faster); False forces the
#: generic n-joint step.
TWO_LINK_FAST_PATH = True


def state_names(n: int) -> list[str]:
    return [f"q{j + 1}" for j in range(n)] + [f"dq{j + 1}" for j in range(n)]

# what an omitted argument means; built once (frozen), since short runs feel the cost
_DEFAULTS = dict(reference=Sinusoid(), friction=Friction(), disturbance=Disturbance(),
                 noise=MeasurementNoise())


def simulate(arm: Arm, controller: Controller, *, reference: Reference | None = None,
             friction: Friction | None = None, disturbance: Disturbance | None = None,
             noise: MeasurementNoise | None = None,
             settings: Continuous | Sampled | None = None, t_final: float = 10.0,
             x0=None, sensors: Sensors | None = None, motors: Motors | None = None,
             tracking_bound=None, transient: float = 2.0, payloads=None,
             payloads_in_model: bool = False) -> Result:
    """Simulate one closed loop from ``x0`` (q then dq, 2n entries; default rest at 0).

    Defaults: the thesis reference, no friction, no disturbance, no measurement
    noise, no motors, sampled-data at 1 kHz. A completed run whose |e_j| exceeds
    ``tracking_bound`` (one number or one per joint; default 1 rad for a revolute
    joint, 0.5 m for a prismatic one; ``math.inf``: no bound) at some t >=
    ``transient`` has status "lost-tracking" (`Result.check_tracking`). ``payloads``:
    a `smcarm.task.payload.PayloadSchedule` of picks and places: the plant changes,
    and the controller's model too with ``payloads_in_model`` (it is not told by
    default).
    """
    return simulate_batch([arm], [controller], reference=reference, friction=friction,
                          disturbance=disturbance, noise=noise, settings=settings,
                          t_final=t_final, x0=None if x0 is None else [x0], sensors=sensors,
                          motors=motors, tracking_bound=tracking_bound, transient=transient,
                          payloads=payloads, payloads_in_model=payloads_in_model)[0]


def simulate_batch(arms: Sequence[Arm] | Arm, controllers: Sequence[Controller] | Controller, *,
                   reference=None, friction=None, disturbance=None, noise=None,
                   settings: Continuous | Sampled | None = None, t_final: float = 10.0,
                   x0=None, sensors: Sensors | None = None,
                   motors: Motors | None = None, tracking_bound=None,
                   transient: float = 2.0, payloads=None,
                   payloads_in_model: bool = False) -> list[Result]:
    """Run a batch in one compiled call; each argument is one value or a sequence of
    length B (one per run). All arms must have one joint count, all controllers one
    class and state size. ``sensors`` (one for the whole batch; sampled-data mode):
    the measurement chain, `smcarm.simulation.sensors.Sensors`. ``motors`` (one, or
    one per run; sampled-data mode): a motor on every joint,
    `smcarm.simulation.drive.Motors`; the plant arms get the rotors' reflected
    inertia. A controller without a model of its own knows the plant exactly, rotors
    included; one with a model knows what it is given (`Motors.with_rotors` adds
    them). ``tracking_bound`` (one for the batch), ``transient``, ``payloads`` (one
    schedule, or one per run) and ``payloads_in_model`` (one for the batch): as
    `simulate`."""
    settings = Sampled() if settings is None else settings
    if not isinstance(settings, (Continuous, Sampled)):
        raise ValueError("settings must be smcarm.Continuous or smcarm.Sampled, "
                         f"got {type(settings).__name__}")
    t_final = v.positive("t_final", t_final)
    arms, controllers, refs, frics, dists = (
        _as_list(arms, "arms"), _as_list(controllers, "controllers"),
        _as_list(reference if reference is not None else _DEFAULTS["reference"], "reference"),
        _as_list(friction if friction is not None else _DEFAULTS["friction"], "friction"),
        _as_list(disturbance if disturbance is not None else _DEFAULTS["disturbance"],
                 "disturbance"))
    noises = _as_list(noise if noise is not None else _DEFAULTS["noise"], "noise")
    x0s = [None] if x0 is None else list(x0)
    size = max(map(len, (arms, controllers, refs, frics, dists, noises, x0s)))
    arms, controllers, refs, frics, dists, noises, x0s = (
        _broadcast(a, size, name) for a, name in
        ((arms, "arms"), (controllers, "controllers"), (refs, "reference"), (frics, "friction"),
         (dists, "disturbance"), (noises, "noise"), (x0s, "x0")))
    if isinstance(settings, Continuous) and any(n.active for n in noises):
        raise ValueError("noise needs sampled-data simulation (settings=Sampled(...)): "
                         "a continuous solver cannot integrate white measurement noise")
    sensing = sensors is not None and sensors.active
    if sensing and isinstance(settings, Continuous):
        raise ValueError("sensors need sampled-data simulation (settings=Sampled(...))")
    motors = None if motors is None else _broadcast(_as_list(motors, "motors"), size, "motors")
    if motors is not None and not all(isinstance(m, Motors) for m in motors):
        raise ValueError("motors must be smcarm.Motors (or one per run), got "
                         f"{sorted({type(m).__name__ for m in motors})}")
    if motors is not None and isinstance(settings, Continuous):
        raise ValueError("motors need sampled-data simulation (settings=Sampled(...)): their "
                         "drive runs at the controller's samples")
    first = controllers[0]
    for a in arms:
        if not isinstance(a, Arm):
            raise ValueError(f"arms must be smcarm.Arm, got {type(a).__name__}")
    n = arms[0].n_joints
    if any(a.n_joints != n for a in arms):
        raise ValueError("arms of one batch must share one joint count, got "
                         f"{sorted({a.n_joints for a in arms})}")
    for c in controllers:
        if not isinstance(c, Controller):
            raise ValueError(f"controllers must be smcarm controllers, got {type(c).__name__}")
        if type(c) is not type(first) or c.state_size(n) != first.state_size(n):
            raise ValueError("controllers of one batch must share one class and state size")
    nc = first.state_size(n)
    layout = k.state_layout(n, nc)
    plants = arms if motors is None else [m.with_rotors(a) for m, a in zip(motors, arms)]
    # acceleration-unit gains mapped to torque by each controller's model inertia
    controllers = [c.in_torque_units(p) for c, p in zip(controllers, plants)]
    X0 = np.zeros((size, k.state_size(n, nc, motors is not None)))
    for b in range(size):
        if x0s[b] is not None:
            X0[b, :2 * n] = v.vector("x0", x0s[b], 2 * n)
        X0[b, layout["controller"]] = controllers[b].initial_state_at(
            n, X0[b, :n].copy(), X0[b, n:2 * n].copy())
    if payloads_in_model not in (True, False):
        raise ValueError(f"payloads_in_model must be true or false, got {payloads_in_model!r}")
    if payloads is None:
        if payloads_in_model:
            raise ValueError("payloads_in_model goes with payloads (a PayloadSchedule)")
        schedules = [None] * size
        pp = _stack([a.pack() for a in plants])
    else:
        schedules = _broadcast(_as_list(payloads, "payloads"), size, "payloads")
        for sc in schedules:
            sc.check(t_final, settings.period if isinstance(settings, Sampled) else None)
        pp = _stack([sc.pack(a) for sc, a in zip(schedules, plants)])
    fp = np.array([f.pack(n) for f in frics])
    dp = np.array([d.pack(n) for d in dists])
    cp = _stack([c.pack(p, schedule=sc if payloads_in_model else None)
                 for c, p, sc in zip(controllers, plants, schedules)])
    rp = _stack([r.pack(a) for r, a in zip(refs, arms)])
    stats = np.zeros((size, len(k.STATS)))
    code = first.code
    # the measurement chain's and the motors' signals after the row (sampled mode only)
    extras = extra_layout(n, nc, sensing, motors is not None)
    width = k.row_size(n, nc) + n * len(extras)
    if isinstance(settings, Continuous):
        steps = max(1, int(round(t_final / settings.output_dt)))
        t_eval = np.arange(steps + 1) * (t_final / steps)  # np.linspace's values, faster
        t_eval[-1] = t_final
        rows = np.empty((size, steps + 1, width))  # the kernel fills what it returns
        solver = (t_eval, float(settings.rtol), float(settings.atol), float(settings.max_step),
                  float(settings.first_step or 0.0), int(settings.max_steps),
                  float(settings.q_max), float(settings.dq_max), float(settings.collapse_step))
        tableau = (DP5.C, DP5.A, DP5.B, DP5.E, DP5.P)  # as k.SOLVER, k.TABLEAU name them
        if size == 1:
            # one run goes straight to the serial kernel: threads may run several at
            # once, and numba's default threading layer cannot nest parallel regions
            k.run_continuous_one(X0[0], (n, nc), solver, (pp[0], fp[0], dp[0]),
                                 (code, cp[0], rp[0]), tableau, rows[0], stats[0])
        else:
            k.batch_continuous(X0, (n, nc), solver, (pp, fp, dp), (code, cp, rp), tableau, rows,
                               stats)
    else:
        samples = int(round(t_final * settings.rate))
        if not math.isclose(samples / settings.rate, t_final, rel_tol=1e-9):
            raise ValueError(f"t_final must be a whole number of controller periods "
                             f"(1/rate = {v.number(settings.period)} s), got {v.number(t_final)}")
        if samples % settings.output_every:
            raise ValueError(f"output_every must divide the number of samples ({samples}), "
                             f"got {settings.output_every}")
        tab = FIXED_STEP[settings.method]
        dv = (np.repeat(drive.OFF[None, :], size, axis=0) if motors is None else
              np.array([m.pack(n, settings.rate, int(settings.substeps)) for m in motors]))
        rows = np.empty((size, samples // settings.output_every + 1, width))
        noise_p = np.array([measurement_pack(x, sensors if sensing else None, n, settings.period)
                            for x in noises])
        setting = (float(t_final), float(settings.period), int(settings.substeps),
                   int(settings.output_every), float(settings.q_max), float(settings.dq_max),
                   bool(TWO_LINK_FAST_PATH))  # as k.SAMPLED names them
        tableau = (tab.C, tab.A, tab.B)
        if size == 1:
            k.run_sampled_one(X0[0], (n, nc), setting, (pp[0], fp[0], dp[0], dv[0]),
                              (code, cp[0], rp[0], noise_p[0]), tableau, rows[0], stats[0])
        else:
            k.batch_sampled(X0, (n, nc), setting, (pp, fp, dp, dv), (code, cp, rp, noise_p),
                            tableau, rows, stats)
    described = {**settings.describe(), "t_final": t_final}
    results = []
    for b in range(size):
        message = _message(stats[b], settings, n, first.state_labels(n))
        if stats[b, k.S_COLLAPSED] > 0:
            warnings.warn(message, SolverWarning, stacklevel=2)
        result = Result.from_rows(first.name, rows[b], stats[b], first.state_labels(n),
                                  described, message, list(k.STATS), n, arms[b].joint_names,
                                  arms[b].joint_types, torque_limit(controllers[b], n),
                                  arms[b].limits_on_every_joint("velocity"))
        if extras:
            count = result.t.size
            result = dataclasses.replace(result, **{name: rows[b, :count, at]
                                                    for name, at in extras.items()})
        results.append(result.check_tracking(tracking_bound, transient=transient))
    return results


def torque_limit(controller: Controller, n: int) -> tuple[float, ...] | None:
    """The controller's saturation as n numbers, or None without one."""
    if controller.torque_limit is None:
        return None
    return v.broadcast("torque_limit", controller.torque_limit, n)


def _message(st, settings, n, labels) -> str:
    status = int(st[k.S_STATUS])
    t = st[k.S_T_STATUS]
    if status == k.BAD_CONTROLLER:
        return "the controller's code is unknown to the compiled dispatch: no run was made"
    if status == k.DIVERGED:
        joint = int(st[k.S_JOINT])
        what = (f"joint {joint} left |q| <= {settings.q_max:g} rad, |dq| <= {settings.dq_max:g} "
                f"rad/s or turned NaN" if 1 <= joint <= n else "the controller state turned NaN")
        return (f"diverged at t = {t:.4g} s: {what}; check gains and model, or reduce the step "
                f"(sampled rate / rtol)")
    if status == k.STEP_BUDGET:
        return (f"step budget of {settings.max_steps} steps spent at t = {t:.4g} s; the step "
                f"collapsed (smallest {st[k.S_H_MIN]:.3g} s at t = {st[k.S_T_H_MIN]:.4g} s); use "
                f"sampled-data simulation, a boundary layer, or a looser rtol")
    if status == k.STEP_TOO_SMALL:
        return f"step size fell below machine precision at t = {t:.4g} s"
    if int(st[k.S_COLLAPSED]) > 0:
        comp = int(st[k.S_STIFF])
        names = state_names(n) + list(labels)
        where = names[comp] if 0 <= comp < len(names) else "?"
        return (f"completed, but the step collapsed below {settings.collapse_step:g} s on "
                f"{int(st[k.S_COLLAPSED])} steps (first at t = {st[k.S_T_COLLAPSE]:.4g} s; "
                f"smallest {st[k.S_H_MIN]:.3g} s at t = {st[k.S_T_H_MIN]:.4g} s, limited by "
                f"{where}): the loop slides or chatters on a switching surface (sgn(s) or "
                f"Coulomb friction at dq = 0)")
    return "completed"


def _stack(vectors) -> np.ndarray:
    """Packed vectors of the runs of a batch as the rows of one array, each padded
    with zeros to the longest (kernels read a pack by its own header): a task's
    trajectories and payload schedules differ in length between runs."""
    size = max(p.size for p in vectors)
    if all(p.size == size for p in vectors):
        return np.array(vectors)
    out = np.zeros((len(vectors), size))
    for row, p in zip(out, vectors):
        row[:p.size] = p
    return out


def _as_list(x, name):
    if isinstance(x, (list, tuple)) and not (x and isinstance(x[0], (int, float))):
        return list(x)
    return [x]


def _broadcast(items, size, name):
    if len(items) == size:
        return items
    if len(items) == 1:
        return items * size
    raise ValueError(f"{name} must hold 1 or {size} entries (the batch size), got {len(items)}")
