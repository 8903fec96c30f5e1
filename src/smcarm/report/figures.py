"""Figures drawn from `Result` objects: one panel per joint for any number of joints
(`plot_joints`, `joint_figure`), and the single-axes plots the thesis's Chapter 5
figures are drawn with.

`joint_figure` draws one quantity (`QUANTITIES`: tracking, error, velocity, torque,
friction estimate, sliding surface) of every controller, one small panel per joint on
a shared time axis -- a column for up to three joints, a two-column grid beyond
(seven joints: four rows). Long traces are reduced for display (`display_trace`: the
minimum and maximum of the samples under each pixel column), which draws the same
picture from a fraction of the points; pass ``reduce=False`` for every sample.

Every thesis plot function draws one axes and returns its `~matplotlib.figure.Figure`.
Pass ``ax=`` to draw into an axes of your own figure (the axes' figure is returned);
otherwise a new figure of `FIGSIZE` is made. Figures are built with
`matplotlib.figure.Figure` directly, never through pyplot, so they work headless and
from several threads at once. Nothing here computes: the signals come from the
`Result` (``t``, ``q``, ``qd``, ``dq``, ``dqd``, ``e``, ``de``, ``tau``, ``fhat``,
``friction``, ``friction_error``) and the memberships from `FuzzyBasis.memberships`.

Which of these draws each thesis figure, with its caption and file name, is the
thesis's layer's (`smcarm.thesis.figures`).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from smcarm._io import atomic_target

if TYPE_CHECKING:  # matplotlib is imported where a figure is made, not on import
    from matplotlib.figure import Figure

    from smcarm.control.fuzzy import FuzzyBasis

#: Default figure size (inches) and PNG resolution (dots per inch).
FIGSIZE = (6.4, 3.6)
DPI = 100

#: Line widths: smooth signals, and dense (chattering) torque/friction signals.
LW = 1.0
LW_THIN = 0.6

#: The reference: dashed black, drawn above the tracking lines so it stays visible.
REFERENCE_STYLE = {"color": "k", "linestyle": "--", "linewidth": LW, "zorder": 3}

#: Names of the fuzzy sets, in the order of the thesis's centres.
SET_NAMES = ("NB", "NS", "ZO", "PS", "PB")


def controller_label(name: str) -> str:
    """A controller's display name, as its class gives it (``"afstsmc"`` → ``"AF-STSMC"``)."""
    from smcarm.control.registry import label
    return label(name)


def controller_colour(name: str, default: str | None = None) -> str | None:
    """A controller's colour, the same in every figure, as its class gives it (``default``
    for a name no registered class has, or a class without one)."""
    from smcarm.control.registry import colour
    return colour(name) or default


def display_label(label: str, controller: str | None = None) -> str:
    """How a legend names a scenario's controller ``label`` (of registry type
    ``controller``), one rule for every label: the law's display name
    (`controller_label`) first, the label's own words after it.

    * the type's registry name (``"ctc"``): the display name (``"CTC"``);
    * the type's name and a suffix (``"afstsmc-retuned"``): the display name and the
      suffix as written (``"AF-STSMC-retuned"``);
    * any other label (``"pd"`` of type pid): the display name and the label in
      parentheses (``"PID (pd)"``); as written when the type is not known.
    """
    if controller is None:
        from smcarm.control.registry import CONTROLLERS
        return controller_label(label) if label in CONTROLLERS else label
    if label == controller:
        return controller_label(controller)
    if label.startswith(controller) and label[len(controller)] in "-_ .":
        return controller_label(controller) + label[len(controller):]
    return f"{controller_label(controller)} ({label})"


def joint_names(results) -> tuple[str, ...] | None:
    """The joint names the panels are titled with: the first result's (an arm built from a
    URDF or a shipped model names its joints), None for generic ones (``joint1`` …)."""
    if hasattr(results, "controller"):
        first = results
    elif isinstance(results, Mapping):
        first = next(iter(results.values()), None)
    else:
        first = next(iter(results), None)
    return specific_names(getattr(first, "joint_names", ()))


def specific_names(names) -> tuple[str, ...] | None:
    """``names`` as a tuple, or None when empty or generic (``joint1``, ``joint2``, …)."""
    names = tuple(str(x) for x in (names or ()))
    if not names or names == tuple(f"joint{j + 1}" for j in range(len(names))):
        return None
    return names


# -- helpers ---------------------------------------------------------------------------

def new_figure(figsize=FIGSIZE, dpi: int = DPI, layout=None) -> "Figure":
    """A `matplotlib.figure.Figure` made without pyplot (headless, thread-safe)."""
    from matplotlib.figure import Figure
    return Figure(figsize=figsize, dpi=dpi, layout=layout)


#: Margins of a one-axes figure, inches (fixed: a constrained layout costs a third
#: of the time of a whole PNG).
MARGINS = {"left": 0.9, "right": 0.15, "top": 0.35, "bottom": 0.5}


def _margins(fig, left, right, top, bottom, **kw):
    w, h = fig.get_size_inches()
    fig.subplots_adjust(left=left / w, right=1 - right / w, top=1 - top / h,
                        bottom=bottom / h, **kw)


def _axes(ax, figsize=FIGSIZE):
    if ax is None:
        fig = new_figure(figsize)
        _margins(fig, **MARGINS)
        return fig, fig.add_subplot()
    return ax.figure, ax


def _joint(joint, n: int) -> int:
    if isinstance(joint, bool) or not isinstance(joint, (int, np.integer)) or not 1 <= joint <= n:
        allowed = "1 or 2" if n == 2 else f"1 to {n}"
        raise ValueError(f"joint must be {allowed}, got {joint!r}")
    return int(joint)


def display_trace(t, y, bins: int):
    """``(t, y)`` reduced for display to at most about ``2 bins + 4`` points.

    The samples are cut into at most ``bins`` runs of k = ⌈N / bins⌉ samples and a
    shorter last one; of each run the samples holding its minimum and its maximum are
    kept, in time order, with the first and last sample. Drawn as a line with at most
    one run per pixel column, it covers the pixels the full trace covers: every column
    spans its run's range, and consecutive columns join as before (the runs are no
    longer than a column, so no stretch of the trace is drawn as one straight
    segment). Returned unchanged with fewer than ``2 bins`` samples."""
    t, y = np.asarray(t), np.asarray(y)
    n = y.size
    if bins < 1 or n <= 2 * bins + 2:
        return t, y
    k = -(-n // bins)
    full = n // k
    m = k * full
    runs = y[:m].reshape(full, k)
    lo, hi = runs.argmin(axis=1), runs.argmax(axis=1)
    start = np.arange(full) * k
    idx = np.empty((full, 2), dtype=np.int64)
    idx[:, 0] = start + np.minimum(lo, hi)
    idx[:, 1] = start + np.maximum(lo, hi)
    parts = [[0], idx.ravel()]
    if m < n:
        tail = y[m:]
        parts.append(sorted({m + int(np.argmin(tail)), m + int(np.argmax(tail))}))
    parts.append([n - 1])
    keep = np.unique(np.concatenate(parts))
    return t[keep], y[keep]


def _bins(ax) -> int:
    """The pixel width of ``ax`` (an upper bound before the figure is drawn)."""
    fig = ax.figure
    return max(1, int(math.ceil(ax.get_position().width * fig.get_figwidth() * fig.dpi)))


def _plot(ax, t, y, reduce: bool = True, **kw):
    if reduce:
        t, y = display_trace(t, y, _bins(ax))
    return ax.plot(t, y, **kw)


def _finish(ax, title: str, ylabel: str, t=None, legend_loc="best"):
    ax.set_title(title)
    ax.set_xlabel("time $t$ (s)")
    ax.set_ylabel(ylabel)
    if t is not None and len(t) > 1:
        ax.set_xlim(t[0], t[-1])
    ax.grid(True, linewidth=0.4, alpha=0.6)
    ax.legend(loc=legend_loc, fontsize="small")
    return ax.figure


def _title(what: str, joint: int, result) -> str:
    status = "" if result.ok else f" [{result.status}]"
    return f"{what} of link {joint} — {controller_label(result.controller)}{status}"


def _zero_line(ax):
    ax.axhline(0.0, color="0.5", linewidth=0.5, zorder=0)


def _pi_fraction(x: float) -> str:
    """``π/4`` for 0.785…, else the number."""
    f = Fraction(x / math.pi).limit_denominator(96)
    if f and math.isclose(float(f) * math.pi, x, rel_tol=1e-9):
        num = "" if f.numerator == 1 else ("−" if f.numerator == -1 else str(f.numerator))
        return f"{num}π" + ("" if f.denominator == 1 else f"/{f.denominator}")
    return f"{x:.4g}"


def _results(results) -> list:
    """A list of results from a sequence or a name → result mapping."""
    items = list(results.values()) if isinstance(results, Mapping) else list(results)
    if not items:
        raise ValueError("results must hold at least one Result")
    return items


# -- Figure 5.2: membership functions ----------------------------------------------------

@dataclass(frozen=True)
class Memberships:
    """A fuzzy basis's membership curves as plain arrays (`membership_data`): what
    `membership_functions` draws, computed where the basis lives, so that a worker
    process draws them without importing the compiled kernels."""

    centres: tuple[float, ...]
    width: float
    x: np.ndarray
    mu: np.ndarray

    @property
    def size(self) -> int:
        return len(self.centres)


def membership_data(basis: "FuzzyBasis | None" = None, x=None) -> Memberships:
    """mu_l(x) of ``basis`` (default `FuzzyBasis.text`: sigma = π/4, 5.2) on ``x``
    (default a grid over the centres ± 2.5 sigma); the centres are always added to
    ``x``, so each curve is drawn through its peak mu = 1."""
    if isinstance(basis, Memberships):
        return basis
    if basis is None:
        from smcarm.control.fuzzy import FuzzyBasis
        basis = FuzzyBasis.text()
    centres = np.asarray(basis.centres, dtype=float)
    if x is None:
        x = np.linspace(centres.min() - 2.5 * basis.width, centres.max() + 2.5 * basis.width, 801)
    x = np.union1d(np.asarray(x, dtype=float).ravel(), centres)
    return Memberships(tuple(basis.centres), float(basis.width), x, basis.memberships(x))


def membership_functions(basis: "FuzzyBasis | Memberships | None" = None, x=None, *, ax=None,
                         names: Iterable[str] | None = None) -> Figure:
    """Degree of membership mu_l(x) of each fuzzy set against x = dq (thesis Fig. 5.2).

    ``basis``: a `FuzzyBasis` (default `FuzzyBasis.text`, sigma = π/4, 5.2) or its
    `Memberships`; ``x`` as `membership_data`. ``names`` defaults to NB NS ZO PS PB
    for five sets, A1 … An otherwise.
    """
    data = membership_data(basis, x)
    centres, x, mu = np.asarray(data.centres, dtype=float), data.x, data.mu
    if names is None:
        names = SET_NAMES if data.size == len(SET_NAMES) else [f"A{l + 1}" for l in range(data.size)]
    names = list(names)
    if len(names) != data.size:
        raise ValueError(f"names must hold one name per fuzzy set ({data.size}), got {len(names)}")
    if ax is None:  # the legend stands beside the axes: a wider right margin
        fig = new_figure()
        _margins(fig, left=0.75, right=1.75, top=0.35, bottom=0.55)
        ax = fig.add_subplot()
    fig = ax.figure
    for l, (name, c) in enumerate(zip(names, centres)):
        (line,) = ax.plot(x, mu[:, l], linewidth=1.2, label=f"{name} (x̄ = {_pi_fraction(c)})")
        ax.annotate(name, (c, 1.0), xytext=(0, 3), textcoords="offset points", ha="center",
                    va="bottom", fontsize="small", color=line.get_color())
    ax.set_xlim(x[0], x[-1])
    ax.set_ylim(0.0, 1.12)
    ax.set_title(f"Membership functions (σ = {_pi_fraction(data.width)})")
    ax.set_xlabel("joint velocity q̇ᵢ (rad/s)")
    ax.set_ylabel("degree of membership μ (–)")
    ax.grid(True, linewidth=0.4, alpha=0.6)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, fontsize="small")
    return fig


# -- Figures 5.4–5.17: one controller, one link -------------------------------------------

def position_tracking(result, joint: int, *, ax=None, reduce: bool = True) -> Figure:
    """q_i and q_di against t (thesis Figs 5.4, 5.6)."""
    j = _joint(joint, result.n_joints)
    fig, ax = _axes(ax)
    _plot(ax, result.t, result.qd[:, j - 1], reduce, label=f"$q_{{d{j}}}$ reference", **REFERENCE_STYLE)
    _plot(ax, result.t, result.q[:, j - 1], reduce, color=controller_colour(result.controller, "C0"),
            linewidth=LW, label=f"$q_{j}$ {controller_label(result.controller)}")
    return _finish(ax, _title("Position tracking", j, result), f"position $q_{j}$ (rad)", result.t)


def position_error(result, joint: int, *, ax=None, reduce: bool = True) -> Figure:
    """e_i = q_i − q_di against t (thesis Figs 5.5, 5.7)."""
    j = _joint(joint, result.n_joints)
    fig, ax = _axes(ax)
    _zero_line(ax)
    _plot(ax, result.t, result.e[:, j - 1], reduce, color=controller_colour(result.controller, "C0"),
            linewidth=LW, label=f"$e_{j} = q_{j} - q_{{d{j}}}$")
    return _finish(ax, _title("Position tracking error", j, result), f"error $e_{j}$ (rad)", result.t)


def velocity_tracking(result, joint: int, *, ax=None, reduce: bool = True) -> Figure:
    """dq_i and dq_di against t (thesis Figs 5.8, 5.10)."""
    j = _joint(joint, result.n_joints)
    fig, ax = _axes(ax)
    _plot(ax, result.t, result.dqd[:, j - 1], reduce, label=f"$\\dot q_{{d{j}}}$ reference", **REFERENCE_STYLE)
    _plot(ax, result.t, result.dq[:, j - 1], reduce, color=controller_colour(result.controller, "C0"),
            linewidth=LW, label=f"$\\dot q_{j}$ {controller_label(result.controller)}")
    return _finish(ax, _title("Angular velocity tracking", j, result),
                   f"velocity $\\dot q_{j}$ (rad/s)", result.t)


def velocity_error(result, joint: int, *, ax=None, reduce: bool = True) -> Figure:
    """de_i = dq_i − dq_di against t (thesis Figs 5.9, 5.11)."""
    j = _joint(joint, result.n_joints)
    fig, ax = _axes(ax)
    _zero_line(ax)
    _plot(ax, result.t, result.de[:, j - 1], reduce, color=controller_colour(result.controller, "C0"),
            linewidth=LW, label=f"$\\dot e_{j} = \\dot q_{j} - \\dot q_{{d{j}}}$")
    return _finish(ax, _title("Angular velocity tracking error", j, result),
                   f"velocity error $\\dot e_{j}$ (rad/s)", result.t)


def control_input(result, joint: int, *, ax=None, reduce: bool = True) -> Figure:
    """Applied torque tau_i against t (thesis Figs 5.12, 5.13); thin line for chattering."""
    j = _joint(joint, result.n_joints)
    fig, ax = _axes(ax)
    _plot(ax, result.t, result.tau[:, j - 1], reduce, color=controller_colour(result.controller, "C0"),
            linewidth=LW_THIN, label=f"$\\tau_{j}$ {controller_label(result.controller)}")
    return _finish(ax, _title("Control input", j, result), f"torque $\\tau_{j}$ (N·m)", result.t)


def friction_estimate(result, joint: int, *, ax=None, reduce: bool = True) -> Figure:
    """True friction F_i and the controller's estimate F̂_i against t (Figs 5.14, 5.16)."""
    j = _joint(joint, result.n_joints)
    fig, ax = _axes(ax)
    _plot(ax, result.t, result.friction[:, j - 1], reduce, color="k", linewidth=LW_THIN,
            label=f"$F_{j}$ actual")
    _plot(ax, result.t, result.fhat[:, j - 1], reduce, color=controller_colour(result.controller, "C3"),
            linewidth=LW_THIN + 0.2, linestyle="--",
            label=f"$\\hat F_{j}$ estimate ({controller_label(result.controller)})")
    return _finish(ax, _title("Friction estimation", j, result), f"friction $F_{j}$ (N·m)", result.t)


def friction_estimation_error(result, joint: int, *, ax=None, reduce: bool = True) -> Figure:
    """F_i − F̂_i against t (thesis Figs 5.15, 5.17)."""
    j = _joint(joint, result.n_joints)
    fig, ax = _axes(ax)
    _zero_line(ax)
    _plot(ax, result.t, result.friction_error[:, j - 1], reduce,
            color=controller_colour(result.controller, "C0"), linewidth=LW_THIN,
            label=f"$F_{j} - \\hat F_{j}$")
    return _finish(ax, _title("Friction estimation error", j, result),
                   f"estimation error $F_{j} - \\hat F_{j}$ (N·m)", result.t)


# -- Figures 5.18–5.21: all controllers on one axes ---------------------------------------

def _compare_title(what: str, joint: int, results) -> str:
    names = ", ".join(controller_label(r.controller) + ("" if r.ok else f" [{r.status}]")
                      for r in results)
    return f"{what} of link {joint} — {names}"


def compare_tracking(results, joint: int, *, ax=None,
                     labels: Mapping[str, str] | None = None, reduce: bool = True) -> Figure:
    """q_i of every controller and the reference q_di against t (Figs 5.18, 5.20).

    ``results``: a sequence of `Result` or a name → `Result` mapping; the reference is
    taken from the first. ``labels`` overrides `controller_label` per controller name.
    """
    items = _results(results)
    j = _joint(joint, items[0].n_joints)
    labels = {} if labels is None else dict(labels)
    fig, ax = _axes(ax)
    ref = items[0]
    _plot(ax, ref.t, ref.qd[:, j - 1], reduce, label=f"$q_{{d{j}}}$ reference", **REFERENCE_STYLE)
    for r in items:
        _plot(ax, r.t, r.q[:, j - 1], reduce, color=controller_colour(r.controller), linewidth=LW,
                label=labels.get(r.controller, controller_label(r.controller)))
    return _finish(ax, _compare_title("Position tracking", j, items), f"position $q_{j}$ (rad)",
                   ref.t)


def compare_errors(results, joint: int, *, ax=None,
                   labels: Mapping[str, str] | None = None, reduce: bool = True) -> Figure:
    """e_i of every controller against t, with the zero-error reference (Figs 5.19, 5.21)."""
    items = _results(results)
    j = _joint(joint, items[0].n_joints)
    labels = {} if labels is None else dict(labels)
    fig, ax = _axes(ax)
    ax.axhline(0.0, label="reference $e = 0$", **REFERENCE_STYLE)
    for r in items:
        _plot(ax, r.t, r.e[:, j - 1], reduce, color=controller_colour(r.controller), linewidth=LW,
                label=labels.get(r.controller, controller_label(r.controller)))
    return _finish(ax, _compare_title("Position tracking error", j, items),
                   f"error $e_{j} = q_{j} - q_{{d{j}}}$ (rad)", items[0].t)


# -- one quantity, every joint, every controller ------------------------------------------------

@dataclass(frozen=True)
class Quantity:
    """A per-joint signal of a `Result` as `plot_joints` draws it."""

    title: str
    symbol: str          # the signal's symbol; the joint number is written as its subscript
    unit: str
    signal: str          # the Result attribute, shape (N, n_joints)
    reference: str | None = None   # drawn dashed black (from the first result)
    actual: str | None = None      # drawn dashed in the controller's colour
    zero_line: bool = False
    thin: bool = False
    only_if: str | None = None     # draw only results whose this signal is not all zero
    file: str = ""


QUANTITIES: dict[str, Quantity] = {
    "tracking": Quantity("Position tracking", "q", "rad", "q", reference="qd",
                         file="tracking"),
    "error": Quantity("Position tracking error", "e", "rad", "e", zero_line=True,
                      file="error"),
    "velocity": Quantity("Velocity tracking", "q̇", "rad/s", "dq", reference="dqd",
                         file="velocity"),
    "torque": Quantity("Applied torque", "τ", "N·m", "tau", thin=True, file="torque"),
    "friction_estimate": Quantity("Friction estimate F̂ (solid) and actual friction F (dashed)",
                                  "F̂", "N·m", "fhat", actual="friction", thin=True,
                                  only_if="fhat", file="friction_estimate"),
    "sliding_surface": Quantity("Sliding surface", "s", "rad/s", "s", zero_line=True,
                                thin=True, file="sliding_surface"),
    # runs with motors only (smcarm.simulation.drive)
    "voltage": Quantity("Armature voltage", "V", "V", "voltage", thin=True, only_if="voltage",
                        file="voltage"),
    "current": Quantity("Armature current", "i", "A", "current", thin=True, only_if="current",
                        file="current"),
}


def _quantity(name) -> Quantity:
    if name not in QUANTITIES:
        raise ValueError(f"quantity must be one of {', '.join(QUANTITIES)}, got {name!r}")
    return QUANTITIES[name]


_SUBSCRIPTS = str.maketrans("0123456789", "₀₁₂₃₄₅₆₇₈₉")


def subscript(n: int) -> str:
    """``n`` in Unicode subscript digits (plain text draws faster than mathtext)."""
    return str(n).translate(_SUBSCRIPTS)


def joint_grid(n_joints: int) -> tuple[int, int]:
    """(rows, columns) of the panels for ``n_joints``: one column up to three joints,
    two beyond."""
    cols = 1 if n_joints <= 3 else 2
    return math.ceil(n_joints / cols), cols


def joint_axes(n_joints: int, *, fig=None, title: str | None = None, legend: bool | int = False,
               names: bool = False):
    """A figure with one panel per joint on a shared time axis; returns (fig, axes),
    ``axes`` an array of ``n_joints`` axes (unused grid cells are removed). ``title``
    and ``legend`` leave room above the panels for a title and a legend of one row
    (``True``) or of ``legend`` rows;
    ``names`` above each panel for its joint's name."""
    rows, cols = joint_grid(n_joints)
    width = 7.0 if cols == 1 else 11.0
    named = 0.2 if names else 0.0
    top = 0.15 + (0.3 if title else 0.0) + 0.3 * int(legend) + named
    height = top + 0.55 + (1.75 + named) * rows
    if fig is None:
        fig = new_figure((width, height))
    else:  # a figure of the caller's (pyplot's, for `plot`): sized as ours
        fig.set_size_inches(width, height)
    grid = fig.subplots(rows, cols, sharex=True, squeeze=False)
    axes = grid.ravel()
    for ax in axes[n_joints:]:
        ax.remove()
    for ax in axes[:n_joints]:
        ax.grid(True, linewidth=0.4, alpha=0.6)
    for c in range(cols):  # the time label under the last panel of each column
        col = list(axes[c:n_joints:cols])
        if col:
            col[-1].set_xlabel("time t (s)")
            col[-1].xaxis.set_tick_params(labelbottom=True)
    _margins(fig, left=0.8, right=0.2, top=top, bottom=0.55, hspace=0.12 + named / 1.75,
             wspace=0.22 * cols)
    if title:
        fig.suptitle(title, y=1 - 0.08 / height, va="top", fontsize="medium")
    return fig, axes[:n_joints]


def plot_joints(results, quantity: str = "tracking", *, axes=None, reduce: bool = True,
                labels: Mapping[str, str] | None = None, names=None, fig=None):
    """Draw ``quantity`` (a key of `QUANTITIES`) of every result, one panel per joint.

    ``results``: one `Result`, a sequence, or a label → `Result` mapping (the labels
    name the lines, as `display_label` writes them). ``axes``: one axes per joint
    to draw into; None makes a figure (`joint_axes`). Returns the array of axes.
    Every panel's y label names the joint's signal and its unit; its title the
    joint's name, ``names`` (n strings) or the arm's (`joint_names`: a URDF's or a
    shipped model's; planar arms have none)."""
    spec = _quantity(quantity)
    if hasattr(results, "controller"):
        named = {results.controller: results}
    elif isinstance(results, Mapping):
        named = dict(results)
    else:
        named = {r.controller: r for r in results}
    if not named:
        raise ValueError("results must hold at least one Result")
    items = list(named.items())
    n = items[0][1].n_joints
    names = joint_names(items[0][1]) if names is None else specific_names(names)
    if names is not None and len(names) != n:
        raise ValueError(f"names must hold one name per joint ({n}), got {len(names)}")
    if axes is None:
        _, axes = joint_axes(n, names=names is not None, fig=fig)
    axes = np.atleast_1d(np.asarray(axes, dtype=object)).ravel()
    if axes.size < n:
        raise ValueError(f"axes must hold one axes per joint ({n}), got {axes.size}")
    labels = {} if labels is None else dict(labels)
    width = LW_THIN if spec.thin else LW
    colours = line_colours(items)
    for j, ax in enumerate(axes[:n]):
        if spec.zero_line:
            _zero_line(ax)
        first = items[0][1]
        if spec.reference is not None:
            _plot(ax, first.t, getattr(first, spec.reference)[:, j], reduce,
                  label="reference", **REFERENCE_STYLE)
        for label, r in items:
            if spec.only_if is not None and not np.any(getattr(r, spec.only_if)):
                continue
            colour = colours[label]
            name = labels.get(label, display_label(label, r.controller))
            if not r.ok:
                name += f" [{r.status}]"
            if spec.actual is not None:
                _plot(ax, r.t, getattr(r, spec.actual)[:, j], reduce, color=colour,
                      linewidth=width, linestyle="--", alpha=0.8)
            _plot(ax, r.t, getattr(r, spec.signal)[:, j], reduce, color=colour,
                  linewidth=width, label=name)
        ax.set_ylabel(f"{spec.symbol}{subscript(j + 1)} ({spec.unit})")
        if names is not None:
            ax.set_title(names[j], loc="left", fontsize="small", pad=2)
        if first.t.size > 1:
            ax.set_xlim(first.t[0], first.t[-1])
    return axes[:n]


def plot(results, quantity: str = "tracking", *, ax=None):
    """Draw one quantity of a `smcarm.Result` (or of several, as `plot_joints` takes
    them) for every joint, one panel each; returns the axes (``smcarm.plot``).

    ``quantity``: a key of `QUANTITIES` ("tracking", "error", "velocity", "torque",
    "friction_estimate", "sliding_surface"). ``ax``: axes to draw into, one per joint;
    None makes a new pyplot figure (``plt.gcf()``), so that ``plt.savefig``,
    ``plt.show`` and a notebook show it as any other."""
    if ax is not None:
        return plot_joints(results, quantity, axes=ax)
    import matplotlib.pyplot as plt
    return plot_joints(results, quantity, fig=plt.figure())


def line_colours(items) -> dict[str, str]:
    """label → colour for ``(label, result)`` pairs: the controller's own colour
    (`controller_colour`), or the first unused one where two labels share a
    controller (e.g. afstsmc and afstsmc-retuned)."""
    out: dict[str, str] = {}
    for label, r in items:  # first: each controller's first label keeps its colour
        colour = controller_colour(r.controller)
        if colour is not None and colour not in out.values():
            out[label] = colour
    palette = [f"C{k}" for k in range(10)]
    for label, _ in items:
        if label not in out:
            out[label] = next((c for c in palette if c not in out.values()), "0.3")
    return {label: out[label] for label, _ in items}


#: Entries per row of a joint figure's legend, for one and for two columns of panels
#: (7 and 11 inches wide); more make more rows, each given room.
LEGEND_COLUMNS = {1: 5, 2: 7}


def joint_figure(results, quantity: str = "tracking", *, reduce: bool = True,
                 labels: Mapping[str, str] | None = None, title: str | None = None,
                 names=None) -> "Figure":
    """One figure: ``quantity`` of every result, one panel per joint (`plot_joints`;
    each titled with its joint's name where the arm has names, or ``names``), a title
    and one legend for all panels above them."""
    spec = _quantity(quantity)
    named = results if isinstance(results, Mapping) else None
    first = (next(iter(named.values())) if named else
             (results if hasattr(results, "controller") else list(results)[0]))
    n = first.n_joints
    title = title or (f"{spec.title}, joints 1–{n}" if n > 1 else spec.title)
    names = joint_names(first) if names is None else specific_names(names)
    runs = len(named) if named else (1 if hasattr(results, "controller") else len(results))
    entries = runs + (spec.reference is not None) + (spec.actual is not None)
    per_row = LEGEND_COLUMNS[joint_grid(n)[1]]
    fig, axes = joint_axes(n, title=title, legend=max(1, -(-entries // per_row)),
                           names=names is not None)
    plot_joints(results, quantity, axes=axes, reduce=reduce, labels=labels, names=names)
    handles, names = axes[0].get_legend_handles_labels()
    if spec.actual is not None:
        from matplotlib.lines import Line2D
        handles.append(Line2D([], [], color="0.35", linestyle="--", linewidth=LW_THIN))
        names.append("actual (dashed)")
    if handles:
        h = fig.get_figheight()
        fig.legend(handles, names, loc="upper center", bbox_to_anchor=(0.5, 1 - 0.4 / h),
                   ncols=min(len(names), per_row), fontsize="small", frameon=False,
                   handlelength=1.8, columnspacing=1.2)
    return fig


#: The quantities `smcarm run` and `smcarm compare` draw (velocity is left to
#: `plot`: its error is the position error's derivative).
REPORT_QUANTITIES = ("tracking", "error", "torque", "friction_estimate", "sliding_surface",
                     "voltage", "current")


def joint_figure_quantities(results, quantities=REPORT_QUANTITIES) -> list[str]:
    """The ``quantities`` worth drawing for ``results``: less the friction estimate
    when no controller estimates friction, less the motors' signals without motors."""
    items = list(results.values()) if isinstance(results, Mapping) else list(results)
    return [q for q in quantities if QUANTITIES[q].only_if is None
            or any(np.any(getattr(r, QUANTITIES[q].only_if)) for r in items)]


# -- saving ------------------------------------------------------------------------------

def save_figure(fig: Figure, path_without_suffix, formats=("png", "svg"), *,
                dpi: int | None = None) -> list[Path]:
    """Write ``fig`` as ``<path_without_suffix>.<fmt>`` for each format, atomically
    (a temporary file in the same folder, then renamed over the target), at ``dpi``
    (None: the figure's own); returns the paths. The suffix is appended, not substituted, so stems with dots such as
    ``fig5.4_position_tracking_link1`` keep their name.
    """
    base = Path(path_without_suffix)
    paths = []
    for fmt in formats:
        fmt = str(fmt).lower().lstrip(".")
        path = base.with_name(f"{base.name}.{fmt}")
        metadata = {"Date": None} if fmt in ("svg", "pdf") else None  # reproducible files
        # PNG: zlib level 3 writes 10 % faster than the default 6 for 10 % more bytes
        extra = {"pil_kwargs": {"compress_level": 3}} if fmt == "png" else {}
        with atomic_target(path) as tmp:
            fig.savefig(tmp, format=fmt, dpi=fig.dpi if dpi is None else dpi,
                        metadata=metadata, **extra)
        paths.append(path)
    return paths
