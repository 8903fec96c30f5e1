"""A task's measures of a run: the tool's error, each payload event's disturbance and
recovery, and each cycle's time and energy.

Tool error: the tool pose reached, T(q), against the one asked for, T(q_d), at every
output sample -- the position error |p(q) − p(q_d)| (mm) and the orientation error,
the angle of R(q_d)ᵀ R(q) (deg). Their IAE over the whole run (mm s, deg s; trapezoid
on the output samples) and maximum after the transient (t >= ``metrics.transient``);
the position error's RMS both over the whole run (``tool_position_rms``) and after the
transient (``tool_position_rms_after_transient``), and its maximum over the whole run.

Events: for each pick and place, the peak tool position error from the event to the
next event (or the run's end), and the settling time: from the event to the first
sample after which the error stays within `SETTLE_BAND_MM` of the tool-position
error's level before the event (its maximum over the `PRE_WINDOW` s before).

Clearance: the least distance between the arm's collision shapes and the task's
obstacles along the run (mm; `run_clearance`); a run that reaches zero has status
"collision".

Cycles: per cycle (`smcarm.task.plan.Plan.cycle_starts`), the mechanical work
∫ τ·dq dt, and with motors the energy drawn from the supply ∫ V i dt and the copper
loss ∫ R i² dt, for the arm (summed over joints, joint 0 of the records) and for each
joint (joints 1..n) -- from the solver's running integrals, read at the cycle
boundaries by linear interpolation between output samples -- and the peak mechanical
power max |Σ τ_j dq_j| (per joint max |τ_j dq_j|; peak supply power Σ V_j i_j with
motors). τ is the torque the joints receive: the command without motors, the motors'
N kt i with them, as in the work integral.
"""

from __future__ import annotations

import math

import numpy as np

from smcarm._jit import kernel
from smcarm.model import rbda
from smcarm.simulation.layout import QUAD

SETTLE_BAND_MM = 1.0
PRE_WINDOW = 0.1


@kernel
def _tool_poses(mp, Q, out, work):
    for k in range(Q.shape[0]):
        rbda.tip_pose(mp, Q[k], out[k], work)


def tool_poses(arm, Q) -> np.ndarray:
    """Tool (tip-frame) poses (N, 4, 4) in the base frame at the joint vectors Q (N, n)."""
    chain = arm.as_chain()  # with mimic joints, every joint on it follows the arm's
    Q = np.ascontiguousarray(chain.positions(np.asarray(Q, dtype=float)), dtype=float)
    out = np.empty((Q.shape[0], 4, 4))
    _tool_poses(np.array(chain.pack(), dtype=float), Q, out,
                np.empty(rbda.work_size(chain.n_joints)))
    return out


def tool_errors(arm, result) -> tuple[np.ndarray, np.ndarray]:
    """Tool position error (mm) and orientation error (deg) at each output sample,
    computed once per result and arm (the records, the event table and the figures all
    read them)."""
    key = ("tool errors", arm.pack().tobytes())
    if key not in result._metrics:
        errors = _tool_errors(arm, result)
        for e in errors:
            e.setflags(write=False)
        result._metrics[key] = errors
    return result._metrics[key]


#: The reference's tool poses of the last few (arm, q_d) pairs: every controller of a
#: comparison, and every run of a scenario, follows the same q_d on the same samples.
_REFERENCE_POSES: dict = {}
_REFERENCE_POSES_KEPT = 8


def reference_tool_poses(arm, qd) -> np.ndarray:
    """`tool_poses` of the reference ``qd`` (read-only; computed once per arm and q_d)."""
    import hashlib
    qd = np.ascontiguousarray(qd, dtype=float)
    key = (arm.pack().tobytes(), qd.shape, hashlib.blake2b(qd.data, digest_size=16).digest())
    poses = _REFERENCE_POSES.pop(key, None)
    if poses is None:
        poses = tool_poses(arm, qd)
        poses.setflags(write=False)
    _REFERENCE_POSES[key] = poses  # the newest last
    while len(_REFERENCE_POSES) > _REFERENCE_POSES_KEPT:
        del _REFERENCE_POSES[next(iter(_REFERENCE_POSES))]
    return poses


def _tool_errors(arm, result) -> tuple[np.ndarray, np.ndarray]:
    T = tool_poses(arm, result.q)
    Td = reference_tool_poses(arm, result.qd)
    position = 1e3 * np.linalg.norm(T[:, :3, 3] - Td[:, :3, 3], axis=1)
    R = np.einsum("nji,njk->nik", Td[:, :3, :3], T[:, :3, :3])
    c = np.clip((np.trace(R, axis1=1, axis2=2) - 1.0) / 2.0, -1.0, 1.0)
    return position, np.degrees(np.arccos(c))


def run_clearance(arm, obstacles, result):
    """The arm's clearance from ``obstacles`` along the run
    (`smcarm.task.obstacles.clearance`: every 20th output sample, refined wherever the
    points' travel allows a closer one -- tolerance 0 -- so the minimum is exact on the
    output samples, as if every one were evaluated), computed once per result."""
    from smcarm.task.obstacles import clearance
    cache = result._metrics
    if "clearance" not in cache:
        cache["clearance"] = clearance(arm, obstacles, result.q, stride=20, tolerance=0.0,
                                       t=result.t)
    return cache["clearance"]


def judge_clearance(arm, obstacles, result):
    """``result`` with status "collision" where the arm touched an obstacle (a
    completed run only; the first contact, link and obstacle in its message)."""
    from smcarm.simulation.result import replace_status
    if not result.completed:
        return result
    c = run_clearance(arm, obstacles, result)
    if not c.collision:
        return result
    out = replace_status(result, "collision", c.describe())
    out._metrics["clearance"] = c
    return out


def _at(t, y, times) -> np.ndarray:
    """Running integrals y (N, ...) at ``times`` by linear interpolation."""
    y = np.asarray(y).reshape(len(t), -1)
    return np.stack([np.interp(times, t, y[:, k]) for k in range(y.shape[1])], axis=1)


def cycle_table(plan, result, motors) -> list[dict]:
    """One row per completed cycle: cycle, start, duration (s), work, supply_energy,
    copper_loss (J; None without motors), peak_power, peak_supply_power (W) of the
    whole arm, and ``joints``: the same five for each joint (a list of n dicts; a
    joint's peak power is its own, |tau_j dq_j|, so the arm's is at most their sum).
    ``motors``: the run's `smcarm.Motors` or None; with motors the joint torque is
    the motors' N kt i, as in the work integral, not the controller's command.
    Computed once per result, cycle boundaries and motors (the records, the report's
    tables and its figure all read it); each call returns its own copy."""
    key = ("cycles", np.asarray(plan.cycle_starts).tobytes(), motors)
    if key not in result._metrics:
        result._metrics[key] = _cycle_table(plan, result, motors)
    return [{**row, "joints": [dict(j) for j in row["joints"]]} for row in result._metrics[key]]


def _cycle_table(plan, result, motors) -> list[dict]:
    t = result.t
    n = result.n_joints
    k = QUAD.index("work")
    work = result.integrals[:, k * n:(k + 1) * n]
    starts = plan.cycle_starts
    done = starts[starts <= t[-1] + 1e-9]
    W = _at(t, work.sum(axis=1), done)[:, 0]
    Wj = _at(t, work, done)
    E = C = Ej = Cj = None
    if result.supply_energy is not None:
        E = _at(t, result.supply_energy.sum(axis=1), done)[:, 0]
        C = _at(t, result.copper_loss.sum(axis=1), done)[:, 0]
        Ej, Cj = _at(t, result.supply_energy, done), _at(t, result.copper_loss, done)
    tau = result.tau if motors is None else motors.joint_torque(result.current)
    joint_power = tau * result.dq
    power = np.sum(joint_power, axis=1)
    joint_supply = None if result.voltage is None else result.voltage * result.current
    supply = None if joint_supply is None else np.sum(joint_supply, axis=1)
    # the samples of cycle c, t in [done[c], done[c + 1]] (t is increasing)
    first = np.searchsorted(t, done, side="left")
    last = np.searchsorted(t, done, side="right")
    rows = []
    for c in range(len(done) - 1):
        sel = slice(first[c], last[c + 1])
        peak = np.max(np.abs(joint_power[sel]), axis=0)
        peak_supply = None if joint_supply is None else np.max(joint_supply[sel], axis=0)
        joints = [{"work": float(Wj[c + 1, j] - Wj[c, j]),
                   "supply_energy": None if Ej is None else float(Ej[c + 1, j] - Ej[c, j]),
                   "copper_loss": None if Cj is None else float(Cj[c + 1, j] - Cj[c, j]),
                   "peak_power": float(peak[j]),
                   "peak_supply_power": None if peak_supply is None else float(peak_supply[j])}
                  for j in range(n)]
        rows.append({"cycle": c + 1, "start": float(done[c]),
                     "duration": float(done[c + 1] - done[c]),
                     "work": float(W[c + 1] - W[c]),
                     "supply_energy": None if E is None else float(E[c + 1] - E[c]),
                     "copper_loss": None if C is None else float(C[c + 1] - C[c]),
                     "peak_power": float(np.max(np.abs(power[sel]))),
                     "peak_supply_power": None if supply is None else float(np.max(supply[sel])),
                     "joints": joints})
    return rows


def event_table(arm, plan, result, position_mm=None) -> list[dict]:
    """One row per payload event inside the run: label, action, time, the tool error
    before it, peak tool error (mm) until the next event, settling time (s; NaN if it
    never settles)."""
    t = result.t
    if position_mm is None:
        position_mm = tool_errors(arm, result)[0]
    events = plan.schedule.events
    rows = []
    for i, e in enumerate(events):
        if e.time > t[-1]:
            break
        end = events[i + 1].time if i + 1 < len(events) else t[-1] + 1.0
        window = (t >= e.time) & (t < end)
        before = (t >= e.time - PRE_WINDOW) & (t < e.time)
        level = float(np.max(position_mm[before])) if np.any(before) else 0.0
        err = position_mm[window]
        tw = t[window]
        outside = np.nonzero(err > level + SETTLE_BAND_MM)[0]
        if outside.size == 0:
            settle = 0.0
        elif outside[-1] == err.size - 1:
            settle = math.nan
        else:
            settle = float(tw[outside[-1] + 1] - e.time)
        rows.append({"event": e.label, "action": e.action, "time": float(e.time),
                     "error_before": level, "peak_error": float(np.max(err)) if err.size else math.nan,
                     "settling_time": settle})
    return rows


def _cycle_records(joint: int, rows: list[dict]) -> list[dict]:
    """The per-cycle quantities of one joint (0: the arm) over the cycles: energies as
    their mean per cycle, powers as their peak."""
    def record(metric, value):
        return {"joint": joint, "metric": metric, "grid": "dense", "value": float(value)}

    out = [record("work_per_cycle", np.mean([r["work"] for r in rows])),
           record("peak_power", max(r["peak_power"] for r in rows))]
    if rows[0]["supply_energy"] is not None:
        out += [record("supply_energy_per_cycle", np.mean([r["supply_energy"] for r in rows])),
                record("copper_loss_per_cycle", np.mean([r["copper_loss"] for r in rows])),
                record("peak_supply_power", max(r["peak_supply_power"] for r in rows))]
    return out


def task_records(scenario, result) -> list[dict]:
    """Task metrics of a completed run as {"joint", "metric", "grid", "value"}
    records (joint 0: the tool or the whole arm), beside the joint metrics."""
    plan = scenario.plan
    if plan is None:
        return []
    transient = scenario.metrics.transient
    position, orientation = tool_errors(scenario.plant, result)
    t = result.t
    late = t >= transient
    out = []

    def add(metric, value):
        out.append({"joint": 0, "metric": metric, "grid": "dense",
                    "value": float("nan") if value is None else float(value)})

    add("tool_position_IAE", np.trapezoid(position, t))
    add("tool_position_rms", np.sqrt(np.mean(position ** 2)))  # the whole run
    add("tool_position_rms_after_transient",
        np.sqrt(np.mean(position[late] ** 2)) if np.any(late) else None)
    add("tool_position_max", np.max(position))
    add("tool_position_max_after_transient", np.max(position[late]) if np.any(late) else None)
    add("tool_orientation_IAE", np.trapezoid(orientation, t))
    add("tool_orientation_max_after_transient",
        np.max(orientation[late]) if np.any(late) else None)
    if scenario.task.obstacles:
        add("min_clearance", 1e3 * run_clearance(scenario.plant, scenario.task.obstacles,
                                                 result).minimum)
    cycles = cycle_table(plan, result, scenario.motors)
    if cycles:
        add("cycle_time", np.mean([c["duration"] for c in cycles]))
        out += _cycle_records(0, cycles)
    events = event_table(scenario.plant, plan, result, position)
    for action in ("pick", "place"):
        rows = [e for e in events if e["action"] == action]
        if rows:
            add(f"{action}_peak_error", max(e["peak_error"] for e in rows))
            add(f"{action}_settling_time", max(e["settling_time"] for e in rows))
    for j in range(result.n_joints if cycles else 0):  # each joint's share of the cycle
        out += _cycle_records(j + 1, [c["joints"][j] for c in cycles])
    return out
