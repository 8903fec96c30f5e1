"""The result of one closed-loop run: signals, solver statistics, status, metrics."""

from __future__ import annotations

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

STATUS = {0: "ok", 1: "diverged", 2: "step-budget", 3: "step-too-small", 4: "bad-controller"}


@dataclass(frozen=True, kw_only=True)
class Result:
    """Signals at the output times (arrays of shape (N,) or (N, n) for n joints).

    ``tau`` is the torque actually applied at each output time (after saturation;
    held by the sampled-data controller; with motors, the torque demanded of their
    drive, and the motors' own torque is N kt ``current``), ``fhat`` the controller's
    friction estimate, ``friction`` the plant's true friction, ``integrals`` the
    running index integrals carried by the solver, (N, len(QUAD) n), kind-major (kind
    k of joint j in column k n + j; with motors the work and effort integrands are
    the motors' torque at the joints).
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
    # metrics() by its arguments; not an init field, so dataclasses.replace starts afresh
    _metrics: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    @classmethod
    def from_rows(cls, controller, rows, stats_vec, labels, settings, message, stats_names,
                  n_joints=2, joint_names=()):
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
                   joint_names=tuple(joint_names) or tuple(f"joint{j + 1}" for j in range(n_joints)))

    @property
    def ok(self) -> bool:
        return self.status == "ok"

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

    def plot(self, quantity: str = "tracking", *, ax=None):
        """Draw one quantity for every joint (one panel each); returns the axes.

        ``quantity``: one of `smcarm.report.figures.QUANTITIES` ("tracking", "error",
        "velocity", "torque", "friction_estimate", "sliding_surface"). ``ax``: axes to
        draw into, one per joint (None: a new figure). See
        `smcarm.report.figures.plot_joints`."""
        from smcarm.report.figures import plot_joints
        return plot_joints(self, quantity, axes=ax)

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

    # -- metrics ------------------------------------------------------------------------

    def metrics(self, *, grid: float = mx.THESIS_GRID, transient: float = 2.0,
                threshold: float = 0.01) -> list[dict]:
        """Records {"controller", "joint", "metric", "grid", "value"}, joints 1 … n.

        grid "dense": indices integrated by the solver along the solution, TV over
        all output samples; grid "0.05": trapezoid/TV on the thesis's 0.05 s grid,
        left out when the output times do not contain that grid.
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
        import pandas as pd
        return pd.DataFrame(self.columns())

    def save(self, path, *, key: str | None = None) -> tuple[Path, Path]:
        """Write the trajectories to ``path`` (.npz) and the metrics beside it
        (``<stem>.metrics.json``), each atomically: complete or not at all.

        The ``.npz`` is uncompressed (compression saves about 13 % at 14 times the
        time; a 10 s run with 10 001 output rows is about 3.5 MB). ``key`` (see
        `smcarm.store.run_key`) is stored in both files, so a rerun can tell that
        they hold this very run. Non-finite numbers are written as JSON null. The
        metrics are computed first, so a run whose metrics cannot be computed writes
        nothing."""
        path = Path(path).with_suffix(".npz")
        meta = {"controller": self.controller, "status": self.status, "message": self.message,
                "stats": self.stats, "settings": self.settings,
                "state_labels": list(self.state_labels), "n_joints": self.n_joints,
                "joint_names": list(self.joint_names), "key": key}
        records = self.metrics() if self.ok else []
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
            return cls(controller=meta["controller"], t=t, q=joints("q"), dq=joints("dq"),
                       qd=joints("qd"), dqd=joints("dqd"), tau=joints("tau"),
                       fhat=joints("fhat"), friction=joints("friction"), s=joints("s"),
                       integrals=np.column_stack([data[k_] for k_ in data.files
                                                  if k_.startswith("int_")]),
                       controller_state=state, state_labels=labels, status=meta["status"],
                       message=meta["message"], stats=stats, settings=settings,
                       joint_names=tuple(meta.get("joint_names") or ()), **optional)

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
