"""The thesis's Chapter 5 figures, drawn from `Result` objects (SPEC §6).

Every plot function draws one axes and returns its `~matplotlib.figure.Figure`.
Pass ``ax=`` to draw into an axes of your own figure (the axes' figure is returned);
otherwise a new figure of `FIGSIZE` is made. Figures are built with
`matplotlib.figure.Figure` directly, never through pyplot, so they work headless and
from several threads at once. Nothing here computes: the signals come from the
`Result` (``t``, ``q``, ``qd``, ``dq``, ``dqd``, ``e``, ``de``, ``tau``, ``fhat``,
``friction``, ``friction_error``) and the memberships from `FuzzyBasis.memberships`.

Figure numbers follow the thesis's captions (5.4 position tracking of link 1,
5.5 its error, 5.6 position tracking of link 2, …); `THESIS_FIGURES` maps each
number, as a string ("5.10" must not collapse into 5.1), to the function and keyword
arguments that draw it, and `thesis_figure` / `save_thesis_figures` draw them all.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping
from fractions import Fraction
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from smcarm._io import atomic_target
from smcarm.control.fuzzy import FuzzyBasis

#: Default figure size (inches) and PNG resolution (dots per inch).
FIGSIZE = (6.4, 3.6)
DPI = 120

#: Line widths: smooth signals, and dense (chattering) torque/friction signals.
LW = 1.0
LW_THIN = 0.6

#: Controller registry name → the label the thesis uses.
CONTROLLER_LABELS = {"smc": "SMC", "stsmc": "ST-SMC", "afsmc": "AF-SMC",
                     "afstsmc": "AF-STSMC", "pid": "PID", "ctc": "CTC"}

#: One colour per controller, the same in every figure.
CONTROLLER_COLOURS = {"smc": "C0", "stsmc": "C1", "afsmc": "C2", "afstsmc": "C3",
                      "pid": "C4", "ctc": "C5"}

#: The reference: dashed black, drawn above the tracking lines so it stays visible.
REFERENCE_STYLE = {"color": "k", "linestyle": "--", "linewidth": LW, "zorder": 3}

#: Names of the fuzzy sets, in the order of the thesis's centres.
SET_NAMES = ("NB", "NS", "ZO", "PS", "PB")


def controller_label(name: str) -> str:
    """The thesis's name for a controller (``"afstsmc"`` → ``"AF-STSMC"``)."""
    return CONTROLLER_LABELS.get(name, name.upper())


# -- helpers ---------------------------------------------------------------------------

def _axes(ax, figsize=FIGSIZE):
    if ax is None:
        fig = Figure(figsize=figsize, dpi=DPI, layout="constrained")
        return fig, fig.add_subplot()
    return ax.figure, ax


def _joint(joint) -> int:
    if joint not in (1, 2):
        raise ValueError(f"joint must be 1 or 2, got {joint!r}")
    return int(joint)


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

def membership_functions(basis: FuzzyBasis | None = None, x=None, *, ax=None,
                         names: Iterable[str] | None = None) -> Figure:
    """Degree of membership mu_l(x) of each fuzzy set against x = dq (thesis Fig. 5.2).

    ``basis`` defaults to `FuzzyBasis.text` (sigma = π/4, 5.2). ``x`` defaults to a
    grid over the centres ± 2.5 sigma; the centres are always added to it, so each
    curve is drawn through its peak mu = 1. ``names`` defaults to NB NS ZO PS PB for
    five sets, A1 … An otherwise.
    """
    basis = FuzzyBasis.text() if basis is None else basis
    centres = np.asarray(basis.centres, dtype=float)
    if x is None:
        x = np.linspace(centres.min() - 2.5 * basis.width, centres.max() + 2.5 * basis.width, 801)
    x = np.union1d(np.asarray(x, dtype=float).ravel(), centres)
    if names is None:
        names = SET_NAMES if basis.size == len(SET_NAMES) else [f"A{l + 1}" for l in range(basis.size)]
    names = list(names)
    if len(names) != basis.size:
        raise ValueError(f"names must hold one name per fuzzy set ({basis.size}), got {len(names)}")
    mu = basis.memberships(x)
    fig, ax = _axes(ax)
    for l, (name, c) in enumerate(zip(names, centres)):
        (line,) = ax.plot(x, mu[:, l], linewidth=1.2, label=f"{name} ($\\bar x$ = {_pi_fraction(c)})")
        ax.annotate(name, (c, 1.0), xytext=(0, 3), textcoords="offset points", ha="center",
                    va="bottom", fontsize="small", color=line.get_color())
    ax.set_xlim(x[0], x[-1])
    ax.set_ylim(0.0, 1.12)
    ax.set_title(f"Membership functions (σ = {_pi_fraction(basis.width)})")
    ax.set_xlabel(r"joint velocity $\dot q_i$ (rad/s)")
    ax.set_ylabel(r"degree of membership $\mu$ (–)")
    ax.grid(True, linewidth=0.4, alpha=0.6)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, fontsize="small")
    return fig


# -- Figures 5.4–5.17: one controller, one link -------------------------------------------

def position_tracking(result, joint: int, *, ax=None) -> Figure:
    """q_i and q_di against t (thesis Figs 5.4, 5.6)."""
    j = _joint(joint)
    fig, ax = _axes(ax)
    ax.plot(result.t, result.qd[:, j - 1], label=f"$q_{{d{j}}}$ reference", **REFERENCE_STYLE)
    ax.plot(result.t, result.q[:, j - 1], color=CONTROLLER_COLOURS.get(result.controller, "C0"),
            linewidth=LW, label=f"$q_{j}$ {controller_label(result.controller)}")
    return _finish(ax, _title("Position tracking", j, result), f"position $q_{j}$ (rad)", result.t)


def position_error(result, joint: int, *, ax=None) -> Figure:
    """e_i = q_i − q_di against t (thesis Figs 5.5, 5.7)."""
    j = _joint(joint)
    fig, ax = _axes(ax)
    _zero_line(ax)
    ax.plot(result.t, result.e[:, j - 1], color=CONTROLLER_COLOURS.get(result.controller, "C0"),
            linewidth=LW, label=f"$e_{j} = q_{j} - q_{{d{j}}}$")
    return _finish(ax, _title("Position tracking error", j, result), f"error $e_{j}$ (rad)", result.t)


def velocity_tracking(result, joint: int, *, ax=None) -> Figure:
    """dq_i and dq_di against t (thesis Figs 5.8, 5.10)."""
    j = _joint(joint)
    fig, ax = _axes(ax)
    ax.plot(result.t, result.dqd[:, j - 1], label=f"$\\dot q_{{d{j}}}$ reference", **REFERENCE_STYLE)
    ax.plot(result.t, result.dq[:, j - 1], color=CONTROLLER_COLOURS.get(result.controller, "C0"),
            linewidth=LW, label=f"$\\dot q_{j}$ {controller_label(result.controller)}")
    return _finish(ax, _title("Angular velocity tracking", j, result),
                   f"velocity $\\dot q_{j}$ (rad/s)", result.t)


def velocity_error(result, joint: int, *, ax=None) -> Figure:
    """de_i = dq_i − dq_di against t (thesis Figs 5.9, 5.11)."""
    j = _joint(joint)
    fig, ax = _axes(ax)
    _zero_line(ax)
    ax.plot(result.t, result.de[:, j - 1], color=CONTROLLER_COLOURS.get(result.controller, "C0"),
            linewidth=LW, label=f"$\\dot e_{j} = \\dot q_{j} - \\dot q_{{d{j}}}$")
    return _finish(ax, _title("Angular velocity tracking error", j, result),
                   f"velocity error $\\dot e_{j}$ (rad/s)", result.t)


def control_input(result, joint: int, *, ax=None) -> Figure:
    """Applied torque tau_i against t (thesis Figs 5.12, 5.13); thin line for chattering."""
    j = _joint(joint)
    fig, ax = _axes(ax)
    ax.plot(result.t, result.tau[:, j - 1], color=CONTROLLER_COLOURS.get(result.controller, "C0"),
            linewidth=LW_THIN, label=f"$\\tau_{j}$ {controller_label(result.controller)}")
    return _finish(ax, _title("Control input", j, result), f"torque $\\tau_{j}$ (N·m)", result.t)


def friction_estimate(result, joint: int, *, ax=None) -> Figure:
    """True friction F_i and the controller's estimate F̂_i against t (Figs 5.14, 5.16)."""
    j = _joint(joint)
    fig, ax = _axes(ax)
    ax.plot(result.t, result.friction[:, j - 1], color="k", linewidth=LW_THIN,
            label=f"$F_{j}$ actual")
    ax.plot(result.t, result.fhat[:, j - 1], color=CONTROLLER_COLOURS.get(result.controller, "C3"),
            linewidth=LW_THIN + 0.2, linestyle="--",
            label=f"$\\hat F_{j}$ estimate ({controller_label(result.controller)})")
    return _finish(ax, _title("Friction estimation", j, result), f"friction $F_{j}$ (N·m)", result.t)


def friction_estimation_error(result, joint: int, *, ax=None) -> Figure:
    """F_i − F̂_i against t (thesis Figs 5.15, 5.17)."""
    j = _joint(joint)
    fig, ax = _axes(ax)
    _zero_line(ax)
    ax.plot(result.t, result.friction_error[:, j - 1],
            color=CONTROLLER_COLOURS.get(result.controller, "C0"), linewidth=LW_THIN,
            label=f"$F_{j} - \\hat F_{j}$")
    return _finish(ax, _title("Friction estimation error", j, result),
                   f"estimation error $F_{j} - \\hat F_{j}$ (N·m)", result.t)


# -- Figures 5.18–5.21: all controllers on one axes ---------------------------------------

def _compare_title(what: str, joint: int, results) -> str:
    names = ", ".join(controller_label(r.controller) + ("" if r.ok else f" [{r.status}]")
                      for r in results)
    return f"{what} of link {joint} — {names}"


def compare_tracking(results, joint: int, *, ax=None,
                     labels: Mapping[str, str] | None = None) -> Figure:
    """q_i of every controller and the reference q_di against t (Figs 5.18, 5.20).

    ``results``: a sequence of `Result` or a name → `Result` mapping; the reference is
    taken from the first. ``labels`` overrides `CONTROLLER_LABELS` per controller name.
    """
    j = _joint(joint)
    items = _results(results)
    labels = {} if labels is None else dict(labels)
    fig, ax = _axes(ax)
    ref = items[0]
    ax.plot(ref.t, ref.qd[:, j - 1], label=f"$q_{{d{j}}}$ reference", **REFERENCE_STYLE)
    for r in items:
        ax.plot(r.t, r.q[:, j - 1], color=CONTROLLER_COLOURS.get(r.controller), linewidth=LW,
                label=labels.get(r.controller, controller_label(r.controller)))
    return _finish(ax, _compare_title("Position tracking", j, items), f"position $q_{j}$ (rad)",
                   ref.t)


def compare_errors(results, joint: int, *, ax=None,
                   labels: Mapping[str, str] | None = None) -> Figure:
    """e_i of every controller against t, with the zero-error reference (Figs 5.19, 5.21)."""
    j = _joint(joint)
    items = _results(results)
    labels = {} if labels is None else dict(labels)
    fig, ax = _axes(ax)
    ax.axhline(0.0, label="reference $e = 0$", **REFERENCE_STYLE)
    for r in items:
        ax.plot(r.t, r.e[:, j - 1], color=CONTROLLER_COLOURS.get(r.controller), linewidth=LW,
                label=labels.get(r.controller, controller_label(r.controller)))
    return _finish(ax, _compare_title("Position tracking error", j, items),
                   f"error $e_{j} = q_{j} - q_{{d{j}}}$ (rad)", items[0].t)


# -- the thesis's figure list -----------------------------------------------------------------

#: Thesis figure number → (plot function, keyword arguments). The function's first
#: argument is a `FuzzyBasis` (5.2), one `Result` (5.4–5.17, the proposed controller)
#: or all results (5.18–5.21); `thesis_figure` supplies the right one.
THESIS_FIGURES: dict[str, tuple[Callable[..., Figure], dict]] = {
    "5.2": (membership_functions, {}),
    "5.4": (position_tracking, {"joint": 1}),
    "5.5": (position_error, {"joint": 1}),
    "5.6": (position_tracking, {"joint": 2}),
    "5.7": (position_error, {"joint": 2}),
    "5.8": (velocity_tracking, {"joint": 1}),
    "5.9": (velocity_error, {"joint": 1}),
    "5.10": (velocity_tracking, {"joint": 2}),
    "5.11": (velocity_error, {"joint": 2}),
    "5.12": (control_input, {"joint": 1}),
    "5.13": (control_input, {"joint": 2}),
    "5.14": (friction_estimate, {"joint": 1}),
    "5.15": (friction_estimation_error, {"joint": 1}),
    "5.16": (friction_estimate, {"joint": 2}),
    "5.17": (friction_estimation_error, {"joint": 2}),
    "5.18": (compare_tracking, {"joint": 1}),
    "5.19": (compare_errors, {"joint": 1}),
    "5.20": (compare_tracking, {"joint": 2}),
    "5.21": (compare_errors, {"joint": 2}),
}

#: The thesis's captions, for reports that print them beside the figures.
THESIS_CAPTIONS = {
    "5.2": "Membership function",
    "5.4": "Position Trajectory Tracking of Link-1",
    "5.5": "Position Trajectory Tracking Error of Link-1",
    "5.6": "Position Trajectory Tracking of Link-2",
    "5.7": "Position Trajectory Tracking Error of Link-2",
    "5.8": "Angular Velocity Trajectory Tracking of Link-1",
    "5.9": "Angular Velocity Trajectory Tracking Error of Link-1",
    "5.10": "Angular Velocity Trajectory Tracking of Link-2",
    "5.11": "Angular Velocity Trajectory Tracking Error of Link-2",
    "5.12": "Overall Controller Input for Link-1",
    "5.13": "Overall Controller Input for Link-2",
    "5.14": "Frictional Uncertainty Estimation of Link-1",
    "5.15": "Frictional Uncertainty Estimation Error of Link-1",
    "5.16": "Frictional Uncertainty Estimation of Link-2",
    "5.17": "Frictional Uncertainty Estimation Error of Link-2",
    "5.18": "Comparison of Position Tracking of Link-1 By Various Controllers",
    "5.19": "Tracking Error of Link-1 With Various Controllers",
    "5.20": "Comparison of Position Tracking of Link-2 By Various Controllers",
    "5.21": "Tracking Error of Link-2 With Various Controllers",
}

_COMPARE = (compare_tracking, compare_errors)


def _number(number) -> str:
    key = str(number)
    if key not in THESIS_FIGURES:
        raise ValueError(f"number must be one of the thesis figures {', '.join(THESIS_FIGURES)}, "
                         f"got {number!r}")
    return key


def thesis_figure_name(number, slug: str | None = None, joint: int | None = None) -> str:
    """File stem for a thesis figure, e.g. ``fig5.4_position_tracking_link1``.

    With only ``number``, the slug (the plot function's name) and the joint come from
    `THESIS_FIGURES`; pass ``slug``/``joint`` to name a figure of your own the same way.
    """
    if slug is None:
        function, kwargs = THESIS_FIGURES[_number(number)]
        slug, joint = function.__name__, kwargs.get("joint", joint)
    return f"fig{number}_{slug}" + ("" if joint is None else f"_link{_joint(joint)}")


def thesis_figure(number, results, *, basis: FuzzyBasis | None = None,
                  proposed: str = "afstsmc", **kwargs) -> Figure:
    """Draw thesis figure ``number`` ("5.2" … "5.21").

    ``results``: one `Result`, a sequence of them, or a name → `Result` mapping.
    Figures 5.4–5.17 show the result whose controller is ``proposed`` (or the only
    one); 5.18–5.21 show all of them; 5.2 shows ``basis`` (default
    `FuzzyBasis.text`). Extra keyword arguments go to the plot function.
    """
    function, fixed = THESIS_FIGURES[_number(number)]
    kw = {**fixed, **kwargs}
    if function is membership_functions:
        return function(basis, **kw)
    items = [results] if hasattr(results, "controller") else _results(results)
    if function in _COMPARE:
        return function(items, **kw)
    chosen = [r for r in items if r.controller == proposed]
    if not chosen and len(items) == 1:
        chosen = items
    if not chosen:
        raise ValueError(f"results must hold a {proposed!r} result for figure {number}, got "
                         f"{', '.join(r.controller for r in items)}")
    return function(chosen[0], **kw)


# -- saving ------------------------------------------------------------------------------

def save_figure(fig: Figure, path_without_suffix, formats=("png", "svg"), *,
                dpi: int = DPI) -> list[Path]:
    """Write ``fig`` as ``<path_without_suffix>.<fmt>`` for each format, atomically
    (a temporary file in the same folder, then renamed over the target); returns
    the paths. The suffix is appended, not substituted, so stems with dots such as
    ``fig5.4_position_tracking_link1`` keep their name.
    """
    base = Path(path_without_suffix)
    paths = []
    for fmt in formats:
        fmt = str(fmt).lower().lstrip(".")
        path = base.with_name(f"{base.name}.{fmt}")
        metadata = {"Date": None} if fmt in ("svg", "pdf") else None  # reproducible files
        with atomic_target(path) as tmp:
            fig.savefig(tmp, format=fmt, dpi=dpi, metadata=metadata)
        paths.append(path)
    return paths


def save_thesis_figures(results, folder, *, basis: FuzzyBasis | None = None,
                        proposed: str = "afstsmc", numbers: Iterable[str] | None = None,
                        formats=("png", "svg"), dpi: int = DPI) -> dict[str, list[Path]]:
    """Draw and save every thesis figure (or ``numbers``) into ``folder``, named by
    `thesis_figure_name`; returns number → written paths."""
    folder = Path(folder)
    out = {}
    for number in (THESIS_FIGURES if numbers is None else numbers):
        fig = thesis_figure(number, results, basis=basis, proposed=proposed)
        out[str(number)] = save_figure(fig, folder / thesis_figure_name(number), formats, dpi=dpi)
    return out
