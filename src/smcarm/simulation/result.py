"""The result of one closed-loop run: signals, solver statistics, status, metrics."""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from smcarm import metrics as mx
from smcarm._io import atomic_write
from smcarm.simulation.layout import MOTOR_SIGNALS, QUAD, SENSOR_SIGNALS, row_layout

#: Signals a run has only with a measurement chain or motors, (N, n) each.
OPTIONAL_SIGNALS = (*SENSOR_SIGNALS, *MOTOR_SIGNALS)

#: The solver's status codes (`smcarm.simulation.kernel`).
STATUS = {0: "ok", 1: "diverged", 2: "step-budget", 3: "step-too-small", 4: "bad-controller"}
#: Statuses of a run that reached its horizon: its metrics mean something. "ok" tracked
#: the reference; "lost-tracking" (`Result.check_tracking`) did not.
COMPLETED = ("ok", "lost-tracking", "velocity-limit", "collision")
#: The tracking bound on |e_j| of a joint by its type when none is given (rad, m).
DEFAULT_TRACKING_BOUND = {"revolute": 1.0, "prismatic": 0.5}
#: A joint at its torque limit on more than this fraction of the samples after the
#: transient is reported (`saturation_warnings`).
SATURATION_WARNING = 0.05
_UNIT = {"revolute": "rad", "prismatic": "m"}


@dataclass(frozen=True, kw_only=True)
class Result:
    """Signals at the output times (arrays of shape (N,) or (N, n) for n joints).

    ``tau`` is the torque actually applied at each output time (after saturation;
    held by the sampled-data controller; with motors, the torque demanded of their
    drive, and the motors' own torque is N kt ``current``), ``fhat`` the controller's
    friction estimate, ``friction`` the plant's true friction, ``integrals`` the
    running index integrals carried by the solver, (N, len(QUAD) n), kind-major (kind
    k of joint j in column k n + j; with motors the work and effort integrands are
    the motors' torque at the joints). ``joint_types`` ("revolute" / "prismatic", one
    per joint; empty: all revolute) and ``torque_limit`` (the controller's saturation,
    N·m or N per joint; None without one) are what the status and saturation checks
    need to know of the arm and the controller.

    ``status``: the solver's (`STATUS`), or "lost-tracking" for a completed run whose
    tracking error left its bound after the transient, "velocity-limit" for one that
    tracked but moved a joint faster than the arm's ``velocity_limit`` (`check_tracking`).
    """

    controller: str
    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    qd: np.ndarray
    dqd: np.ndarray
    tau: np.ndarray
    fhat: np.ndarray
    friction: np.ndarray
    s: np.ndarray
    integrals: np.ndarray
    controller_state: np.ndarray
    state_labels: tuple[str, ...]
    status: str
    message: str
    stats: dict
    settings: dict = field(default_factory=dict)
    joint_names: tuple[str, ...] = ()
    joint_types: tuple[str, ...] = ()
    torque_limit: tuple[float, ...] | None = None
    #: the arm's joint speed limits (rad/s or m/s; a URDF's ``<limit velocity>``), None
    #: where it has none: a completed run faster than them is "velocity-limit"
    velocity_limit: tuple[float, ...] | None = None
    # with a measurement chain (smcarm.simulation.sensors): the q, dq the controller
    # used at each output time (quantised, estimated), (N, n); None without one
    q_measured: np.ndarray | None = None
    dq_measured: np.ndarray | None = None
    # with motors (smcarm.simulation.drive): armature voltage and current, and the
    # running supply energy ∫ V i dt and copper loss ∫ Ra i² dt, (N, n); None without
    voltage: np.ndarray | None = None
    current: np.ndarray | None = None
    supply_energy: np.ndarray | None = None
    copper_loss: np.ndarray | None = None
    # metrics() by its arguments, check_tracking's peak errors; not an init field, so
    # dataclasses.replace starts afresh
    _metrics: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    @classmethod
    def from_rows(cls, controller, rows, stats_vec, labels, settings, message, stats_names,
                  n_joints, joint_names=(), joint_types=(), torque_limit=None,
                  velocity_limit=None):
        count = int(stats_vec[stats_names.index("rows")])
        r = rows[:count]
        lay = row_layout(n_joints, len(labels))
        stats = {k: float(x) for k, x in zip(stats_names, stats_vec)}
        for k in ("status", "joint", "steps", "rejected", "evaluations", "collapsed_steps", "rows",
                  "stiff_component"):
            stats[k] = int(stats[k])
        signals = {name: r[:, lay[name]] for name in
                   ("q", "dq", "qd", "dqd", "tau", "fhat", "friction", "s")}
        return cls(controller=controller, t=r[:, 0], **signals, integrals=r[:, lay["integrals"]],
                   controller_state=r[:, lay["controller"]], state_labels=tuple(labels),
                   status=STATUS[stats["status"]], message=message, stats=stats,
                   settings=settings,
                   joint_names=tuple(joint_names) or tuple(f"joint{j + 1}" for j in range(n_joints)),
                   joint_types=tuple(joint_types),
                   torque_limit=None if torque_limit is None else tuple(map(float, torque_limit)),
                   velocity_limit=None if velocity_limit is None
                   else tuple(map(float, velocity_limit)))

    @property
    def ok(self) -> bool:
        """The run completed and tracked its reference (status "ok")."""
        return self.status == "ok"

    @property
    def completed(self) -> bool:
        """The run reached its horizon (status in `COMPLETED`: "ok" or
        "lost-tracking"), so its metrics are meaningful, tracked or not."""
        return self.status in COMPLETED

    @property
    def n_joints(self) -> int:
        """Number of joints (columns of ``q``)."""
        return int(self.q.shape[1])

    def __repr__(self) -> str:
        t = (f"t {self.t[0]:g}..{self.t[-1]:g} s" if self.t.size else "no samples")
        head = f"Result({self.controller!r}, {self.status}, {self.t.size} samples, {t}"
        if not self.ok:
            return f"{head}, {self.message!r})"
        iae = ", ".join(f"{x:.4g}" for x in self.integral("IAE"))
        return f"{head}, IAE [{iae}] rad·s)"

    @property
    def e(self) -> np.ndarray:
        """Tracking error e = q − q_d, (N, n)."""
        return self.q - self.qd

    @property
    def de(self) -> np.ndarray:
        return self.dq - self.dqd

    @property
    def friction_error(self) -> np.ndarray:
        """F − F̂, (N, n)."""
        return self.friction - self.fhat

    def integral(self, name: str) -> np.ndarray:
        """Final value of a solver-carried integral, per joint: e.g. "IAE", "work"."""
        k = QUAD.index(name)
        n = self.n_joints
        return self.integrals[-1, k * n:(k + 1) * n].copy()

    def _integral(self, name: str, j: int) -> float:
        return self.integrals[-1, QUAD.index(name) * self.n_joints + j]

    # -- status and saturation checks ---------------------------------------------------

    def tracking_bounds(self, bound=None) -> np.ndarray:
        """The bound on |e_j| per joint, (n,): ``bound`` (one number or one per joint),
        or `DEFAULT_TRACKING_BOUND` by joint type (1 rad revolute, 0.5 m prismatic)."""
        n = self.n_joints
        if bound is None:
            types = self.joint_types or ("revolute",) * n
            return np.array([DEFAULT_TRACKING_BOUND[x] for x in types])
        out = np.broadcast_to(np.asarray(bound, dtype=float), (n,)) if np.ndim(bound) == 0 \
            else np.asarray(bound, dtype=float)
        if out.shape != (n,) or not np.all(out > 0):
            raise ValueError(f"tracking_bound must be a number > 0 or {n} of them (one per "
                             f"joint), got {bound!r}")
        return out

    def check_tracking(self, bound=None, *, transient: float = 2.0) -> "Result":
        """This result, judged: status "lost-tracking" if some |e_j| exceeds its bound at
        an output time t >= ``transient`` (the last sample at least, for a run no longer
        than the transient), else "ok".

        ``bound``: see `tracking_bounds`. Only a completed run is judged (a diverged one
        stays diverged); judging again with another bound starts from the solver's
        outcome, so ``check_tracking`` is idempotent. The message says when and on which
        joint, by how much, and when |e| first left the bound (during the transient,
        possibly). A result within its bounds is returned as it is (the same object), and
        so is one that collided with a task's obstacle (status "collision" outranks)."""
        if not self.completed or not self.t.size or self.status == "collision":
            return self
        bounds = self.tracking_bounds(bound)
        t0 = min(transient, float(self.t[-1]))
        k0 = int(np.searchsorted(self.t, t0, side="left"))
        # the largest |e_j| after t0, kept with the metrics: judging again is free
        key = ("max |e| from", t0)
        peak = self._metrics.get(key)
        if peak is None:
            peak = self._metrics[key] = np.abs(self.q[k0:] - self.qd[k0:]).max(axis=0)
        if np.all(peak <= bounds):
            too_fast = self._too_fast()
            if too_fast is not None:
                if self.status == "velocity-limit":
                    return self
                base = _solver_message(self.message)
                return replace_status(self, "velocity-limit", too_fast if base == "completed"
                                      else f"{too_fast}; {base}")
            if self.status == "ok":
                return self
            return replace_status(self, "ok", _solver_message(self.message))
        err = np.abs(self.q[k0:] - self.qd[k0:])
        over = err > bounds
        if not over.any():  # NaN: not a completed run's numbers
            return self
        k = int(np.argmax(over.any(axis=1)))
        ratio = np.where(over[k], err[k] / bounds, 0.0)
        j = int(np.argmax(ratio))
        types = self.joint_types or ("revolute",) * self.n_joints
        unit = _UNIT[types[j]]
        name = self.joint_names[j] if j < len(self.joint_names) else f"joint{j + 1}"
        t_lost = float(self.t[k0 + k])
        first = int(np.argmax(np.abs(self.q[:, j] - self.qd[:, j]) > bounds[j]))
        peak = int(np.argmax(err[:, j]))
        head = (f"lost tracking at t = {t_lost:.4g} s: |e| of joint {j + 1} ({name}) reached "
                f"{err[k, j]:.3g} {unit} > {bounds[j]:g} {unit} (metrics.tracking_bound, checked "
                f"for t >= {t0:g} s, metrics.transient)")
        if float(self.t[first]) < t_lost:
            head += f", first above it at t = {self.t[first]:.4g} s"
        head += (f", largest {err[peak, j]:.3g} {unit} at t = {self.t[k0 + peak]:.4g} s: the "
                 f"controller does not hold the reference (check its gains, torque_limit and "
                 f"model)")
        base = _solver_message(self.message)
        return replace_status(self, "lost-tracking", head if base == "completed" else
                              f"{head}; {base}")

    def _too_fast(self) -> str | None:
        """Why the run broke the arm's velocity limits (the first sample some |dq_j|
        exceeds its `velocity_limit`, and each such joint's peak), None if it did not."""
        if self.velocity_limit is None:
            return None
        key = "max |dq|"
        peak = self._metrics.get(key)
        if peak is None:
            peak = self._metrics[key] = np.abs(self.dq).max(axis=0)
        limit = np.asarray(self.velocity_limit, dtype=float)
        if not np.any(peak > limit):
            return None
        over = np.abs(self.dq) > limit
        k = int(np.argmax(over.any(axis=1)))
        j = int(np.argmax(over[k]))
        types = self.joint_types or ("revolute",) * self.n_joints
        unit = _UNIT[types[j]] + "/s"
        name = self.joint_names[j] if j < len(self.joint_names) else f"joint{j + 1}"
        joints = ", ".join(f"joint {i + 1} {peak[i]:.3g} > {limit[i]:g}"
                           for i in np.flatnonzero(peak > limit))
        return (f"velocity limit exceeded at t = {self.t[k]:.4g} s: |dq| of joint {j + 1} "
                f"({name}) passed {limit[j]:g} {unit}, the arm's limit (its URDF's <limit "
                f"velocity>), largest {joints} {unit}")

    def saturation(self, transient: float = 2.0) -> np.ndarray | None:
        """Fraction of the output samples at t >= ``transient`` at which joint j's torque
        is at the controller's limit (|tau_j| >= torque_limit_j, the saturation clips to
        it exactly), (n,); None without a limit, NaN with no sample that late. With
        sampled-data output every controller sample (``output_every`` = 1) these are
        the controller's samples."""
        if self.torque_limit is None:
            return None
        k0 = int(np.searchsorted(self.t, transient, side="left"))
        if k0 >= self.t.size:
            return np.full(self.n_joints, np.nan)
        limit = np.broadcast_to(np.asarray(self.torque_limit, dtype=float), (self.n_joints,))
        at = np.abs(self.tau[k0:]) >= limit * (1.0 - 1e-12)
        return at.mean(axis=0)

    # -- metrics ------------------------------------------------------------------------

    def metrics(self, *, grid: float = mx.THESIS_GRID, transient: float = 2.0,
                threshold: float = 0.01) -> list[dict]:
        """Records {"controller", "joint", "metric", "grid", "value"}, joints 1 … n.

        grid "dense": indices integrated by the solver along the solution, TV over
        all output samples; grid "0.05": trapezoid/TV on the thesis's 0.05 s grid,
        left out when the output times do not contain that grid. With a torque limit,
        "saturation" (dense): the fraction of samples after ``transient`` at the limit
        (`saturation`).
        """
        key = (grid, transient, threshold)
        if key not in self._metrics:
            self._metrics[key] = self._compute_metrics(grid, transient, threshold)
        return [dict(r) for r in self._metrics[key]]

    def _compute_metrics(self, grid, transient, threshold) -> list[dict]:
        out = []
        try:
            idx = mx.grid_indices(self.t, grid)
        except ValueError:
            idx = None
        e = self.e
        gname = f"{grid:g}"
        sat = self.saturation(transient)
        for j in range(self.n_joints):
            def add(metric, g, value):
                out.append({"controller": self.controller, "joint": j + 1, "metric": metric,
                            "grid": g, "value": float(value)})
            for name in ("IAE", "ITAE", "ISE", "ITSE"):
                add(name, "dense", self._integral(name, j))
            if idx is not None:
                for name, value in mx.integral_indices(self.t[idx], e[idx, j]).items():
                    add(name, gname, value)
                add("TV", gname, mx.total_variation(self.tau[idx, j]))
            add("TV", "dense", mx.total_variation(self.tau[:, j]))
            add("energy", "dense", self._integral("work", j))
            if self.supply_energy is not None:
                add("supply_energy", "dense", self.supply_energy[-1, j])
                add("copper_loss", "dense", self.copper_loss[-1, j])
            add("effort", "dense", self._integral("effort", j))
            add("rms_error", "dense", mx.rms(e[:, j]))
            add("max_error", "dense", np.max(np.abs(e[:, j])))
            add("max_error_after_transient", "dense", mx.max_abs_after(self.t, e[:, j], transient))
            add("reaching_time", "dense", mx.reaching_time(self.t, self.s[:, j], threshold))
            freq, amp = mx.torque_spectrum(self.t, self.tau[:, j], transient)
            add("chatter_frequency", "dense", freq)
            add("chatter_amplitude", "dense", amp)
            if sat is not None:
                add("saturation", "dense", sat[j])
        return out

    def chatter(self, transient: float = 2.0) -> tuple[np.ndarray, np.ndarray]:
        """Per joint, the torque's chattering peak after ``transient`` s
        (`smcarm.metrics.chatter`): frequencies (Hz) and amplitudes, (n,) each; NaN for a
        joint whose torque has none (a smooth controller). The ``chatter_frequency``
        record is the band's raw peak (`smcarm.metrics.torque_spectrum`)."""
        got = [mx.chatter(self.t, self.tau[:, j], transient) for j in range(self.n_joints)]
        return (np.array([f for f, _ in got], dtype=float),
                np.array([a for _, a in got], dtype=float))

    def metric(self, metric: str, joint: int, grid: str = "dense", **kw) -> float:
        """One value of `metrics`; e.g. ``metric("IAE", 1, "0.05")``."""
        records = self.metrics(**kw)
        for r in records:
            if r["metric"] == metric and r["joint"] == joint and r["grid"] == grid:
                return r["value"]
        names = sorted({r["metric"] for r in records})
        grids = sorted({r["grid"] for r in records})
        raise ValueError(f"metric must be one of {', '.join(names)} with joint 1 … "
                         f"{self.n_joints} and grid "
                         f"in {grids}, got {metric!r}, joint {joint!r}, grid {grid!r}")

    # -- export -------------------------------------------------------------------------

    def columns(self) -> dict[str, np.ndarray]:
        cols = {"t": self.t}
        for j in range(self.n_joints):
            n = j + 1
            cols.update({f"q{n}": self.q[:, j], f"dq{n}": self.dq[:, j], f"qd{n}": self.qd[:, j],
                         f"dqd{n}": self.dqd[:, j], f"e{n}": self.e[:, j], f"s{n}": self.s[:, j],
                         f"tau{n}": self.tau[:, j], f"fhat{n}": self.fhat[:, j],
                         f"friction{n}": self.friction[:, j]})
        n = self.n_joints
        for k, name in enumerate(QUAD):
            for j in range(n):
                cols[f"int_{name}{j + 1}"] = self.integrals[:, k * n + j]
        for k, name in enumerate(self.state_labels):
            cols[name] = self.controller_state[:, k]
        for name in OPTIONAL_SIGNALS:
            value = getattr(self, name)
            if value is not None:
                for j in range(n):
                    cols[f"{name}{j + 1}"] = value[:, j]
        return cols

    def to_pandas(self):
        """The run as a table: one row per output time, the columns of `columns` (t,
        then q1, dq1, ... numbered by joint, as the CSV export writes them). For
        signals labelled by the arm's joint names, use `to_xarray`
        (``r.to_xarray()["q"].to_pandas()``: a t × joint DataFrame)."""
        import pandas as pd
        return pd.DataFrame(self.columns())

    def to_xarray(self):
        """The run as an `xarray.Dataset` with dimensions ``t`` and ``joint`` (the
        arm's joint names as coordinates, ``joint_type`` beside them), and ``state``
        for the controller's states (`state_labels`).

        Data variables: q, dq, qd, dqd, e, s, tau, fhat, friction and, where the run
        has them, q_measured, dq_measured, voltage, current, supply_energy,
        copper_loss, each (t, joint); the running index integrals ``int_IAE``, ...
        (`smcarm.simulation.layout.QUAD`), (t, joint); ``controller_state`` (t,
        state). Attributes: controller, status, message and the settings (as JSON).
        Needs the ``xarray`` package (``pip install smcarm[xarray]``)."""
        try:
            import xarray as xr
        except ImportError:
            raise ImportError("Result.to_xarray needs the xarray package: pip install "
                              "'smcarm[xarray]' (or pip install xarray)") from None
        n = self.n_joints
        joint = ("t", "joint")
        data = {name: (joint, getattr(self, name)) for name in
                ("q", "dq", "qd", "dqd", "e", "s", "tau", "fhat", "friction")}
        data.update({name: (joint, getattr(self, name)) for name in OPTIONAL_SIGNALS
                     if getattr(self, name) is not None})
        data.update({f"int_{name}": (joint, self.integrals[:, k * n:(k + 1) * n])
                     for k, name in enumerate(QUAD)})
        data["controller_state"] = (("t", "state"), self.controller_state)
        coords = {"t": self.t, "joint": list(self.joint_names),
                  "joint_type": ("joint", list(self.joint_types or ("revolute",) * n)),
                  "state": list(self.state_labels)}
        attrs = {"controller": self.controller, "status": self.status, "message": self.message,
                 "settings": json.dumps(finite_json(self.settings), sort_keys=True)}
        return xr.Dataset(data, coords=coords, attrs=attrs)

    def save(self, path, *, key: str | None = None) -> tuple[Path, Path]:
        """Write the trajectories to ``path`` (.npz) and the metrics beside it
        (``<stem>.metrics.json``), each atomically: complete or not at all.

        The ``.npz`` is uncompressed (compression saves about 13 % at 14 times the
        time; a 10 s run with 10 001 output rows is about 3.5 MB). ``key`` (see
        `smcarm.output_folder.run_key`) is stored in both files, so a rerun can tell that
        they hold this very run. Non-finite numbers are written as JSON null. The
        metrics are computed first, so a run whose metrics cannot be computed writes
        nothing."""
        path = Path(path).with_suffix(".npz")
        meta = {"controller": self.controller, "status": self.status, "message": self.message,
                "stats": self.stats, "settings": self.settings,
                "state_labels": list(self.state_labels), "n_joints": self.n_joints, "key": key,
                "joint_names": list(self.joint_names), "joint_types": list(self.joint_types),
                "torque_limit": None if self.torque_limit is None else list(self.torque_limit),
                "velocity_limit": None if self.velocity_limit is None
                else list(self.velocity_limit)}
        records = self.metrics() if self.completed else []
        text = json.dumps(finite_json({**meta, "metrics": records}), indent=1, allow_nan=False)
        atomic_write(path, lambda f: np.savez(
            f, meta=json.dumps(finite_json(meta), allow_nan=False), **self.columns()))
        mpath = path.with_name(path.stem + ".metrics.json")
        atomic_write(mpath, lambda f: f.write(text.encode()))
        return path, mpath

    @classmethod
    def load(cls, path) -> "Result":
        """The `Result` written by `save` (the same arrays, bit for bit)."""
        with np.load(Path(path), allow_pickle=False) as data:
            meta = json.loads(str(data["meta"]))
            n = int(meta.get("n_joints") or sum(1 for k in data.files if k[:1] == "q"
                                                and k[1:].isdigit()))

            def joints(name):
                return np.column_stack([data[f"{name}{j}"] for j in range(1, n + 1)])

            labels = tuple(meta.get("state_labels", ()))
            t = data["t"]
            state = (np.column_stack([data[x] for x in labels]) if labels
                     else np.empty((t.size, 0)))
            stats = {k_: (math.nan if x is None else x) for k_, x in meta["stats"].items()}
            settings = meta.get("settings") or {}
            for k_, x in settings.items():  # JSON writes inf as null
                if x is None and k_ in ("max_step",):
                    settings[k_] = math.inf
            optional = {name: joints(name) for name in OPTIONAL_SIGNALS
                        if f"{name}1" in data.files}
            limit, speed = meta.get("torque_limit"), meta.get("velocity_limit")
            return cls(controller=meta["controller"], t=t, q=joints("q"), dq=joints("dq"),
                       qd=joints("qd"), dqd=joints("dqd"), tau=joints("tau"),
                       fhat=joints("fhat"), friction=joints("friction"), s=joints("s"),
                       integrals=np.column_stack([data[k_] for k_ in data.files
                                                  if k_.startswith("int_")]),
                       controller_state=state, state_labels=labels, status=meta["status"],
                       message=meta["message"], stats=stats, settings=settings,
                       joint_names=tuple(meta.get("joint_names") or ()),
                       joint_types=tuple(meta.get("joint_types", ())),
                       torque_limit=None if limit is None else tuple(limit),
                       velocity_limit=None if speed is None else tuple(speed), **optional)

    def matrices(self) -> dict:
        """The trajectories as MATLAB variables (`export`'s ``.mat``): ``t`` (N×1); ``q``,
        ``dq``, ``qd``, ``dqd``, ``e``, ``s``, ``tau``, ``fhat``, ``friction`` and the
        optional signals this run has (N×n, column j joint j); ``int_<index>`` for each
        solver-carried integral (N×n); ``controller_state`` (N×k) with
        ``state_labels`` (1×k cell); ``joint_names`` (1×n cell) and ``controller``."""
        n = self.n_joints
        names = self.joint_names or tuple(f"joint{j + 1}" for j in range(n))
        out = {"t": self.t.reshape(-1, 1)}
        for name in ("q", "dq", "qd", "dqd", "e", "s", "tau", "fhat", "friction"):
            out[name] = np.asarray(getattr(self, name)).reshape(-1, n)
        for name in OPTIONAL_SIGNALS:
            value = getattr(self, name)
            if value is not None:
                out[name] = np.asarray(value).reshape(-1, n)
        for k, name in enumerate(QUAD):
            out[f"int_{name}"] = self.integrals[:, k * n:(k + 1) * n]
        out["controller_state"] = self.controller_state.reshape(self.t.size, -1)
        out["state_labels"] = _cell(self.state_labels)
        out["joint_names"] = _cell(names)
        out["controller"] = self.controller
        return out

    def export(self, stem, formats=("csv",)) -> list[Path]:
        """Write the trajectories as ``<stem>.csv`` (`columns`: one header row, one
        column per joint signal, one row per output time) and/or ``<stem>.mat``
        (MATLAB, `matrices`: ``q`` N×n and so on, via scipy.io.savemat), atomically;
        returns the paths."""
        stem = Path(stem)
        cols = self.columns()
        out = []
        for fmt in formats:
            path = stem.with_name(f"{stem.name}.{fmt}")
            if fmt == "csv":
                table = np.column_stack(list(cols.values()))
                header = ",".join(cols)

                def write(f, table=table, header=header):
                    np.savetxt(f, table, delimiter=",", header=header, comments="", fmt="%.17g")
                atomic_write(path, write)
            elif fmt == "mat":
                from scipy.io import savemat
                mats = self.matrices()
                atomic_write(path, lambda f: savemat(f, mats, do_compression=False,
                                                     oned_as="column"))
            elif fmt == "npz":
                path = self.save(stem)[0]
            else:
                raise ValueError(f"formats must hold 'csv', 'mat' or 'npz', got {fmt!r}")
            out.append(path)
        return out


def replace_status(result: Result, status: str, message: str) -> Result:
    """``result`` with another status and message, its signals and cached metrics kept
    (the metrics do not depend on the status)."""
    out = dataclasses.replace(result, status=status, message=message)
    out._metrics.update(result._metrics)
    return out


def _solver_message(message: str) -> str:
    """The solver's message of a completed run ("completed", or "completed, but ..."),
    from its message after `Result.check_tracking` (which puts its own in front of it,
    "lost tracking ...; " or "velocity limit exceeded ...; ", and writes no ";" of its
    own)."""
    if message.startswith(("lost tracking", "velocity limit exceeded")):
        return message.split("; ", 1)[1] if "; " in message else "completed"
    return message


def saturation_warnings(label: str, result: Result, transient: float = 2.0) -> list[str]:
    """One line for a run with a joint at its torque limit on more than
    `SATURATION_WARNING` of the samples after the transient; [] otherwise."""
    sat = result.saturation(transient) if result.completed else None
    if sat is None:
        return []
    hot = [j for j in range(result.n_joints) if sat[j] > SATURATION_WARNING]
    if not hot:
        return []
    joints = ", ".join(f"joint {j + 1} {100 * sat[j]:.0f} %" for j in hot)
    return [f"warning: {label}: torque at its limit (torque_limit) on more than "
            f"{100 * SATURATION_WARNING:g} % of the samples after t = {transient:g} s ({joints}): "
            f"the controller asks for more than the actuator gives"]


def _cell(names) -> np.ndarray:
    """Strings as a 1×k MATLAB cell array (scipy.io.savemat writes object arrays so)."""
    cell = np.empty((1, len(names)), dtype=object)
    for k, name in enumerate(names):
        cell[0, k] = str(name)
    return cell


def saved_key(path) -> str | None:
    """The run key stored with a saved run (`Result.save`), or None when the ``.npz``
    or its ``.metrics.json`` is missing, unreadable or the two disagree."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as data:
            key = json.loads(str(data["meta"])).get("key")
        mpath = path.with_name(path.stem + ".metrics.json")
        other = json.loads(mpath.read_text()).get("key")
    except (OSError, ValueError, KeyError):
        return None
    return key if key is not None and key == other else None


def finite_json(obj):
    """A copy of JSON-ready data with NaN and infinities replaced by None."""
    if isinstance(obj, dict):
        return {k: finite_json(x) for k, x in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [finite_json(x) for x in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj
