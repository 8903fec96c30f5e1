"""The reaching and Lyapunov section of a run's or a comparison's report, and its two
figures: the sliding surface's phase portrait (e against ė, the surface ė = −c e) and
the composite Lyapunov function (the thesis's 4.17) along each adaptive fuzzy run.
The numbers come from `smcarm.lyapunov`; nothing is computed here but what is drawn.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from smcarm import _checks as v
from smcarm.report.document import fmt
from smcarm.report.writer import FigureJob

PHASE = "phase_portrait"
LYAPUNOV = "lyapunov"
CAPTIONS = {
    PHASE: "Phase portrait of each sliding-mode run: the error e against its rate ė from "
           "t = 0 (a dot) on, and each law's sliding surface ė = −c e (dashed), one panel "
           "per joint.",
    LYAPUNOV: "The composite Lyapunov function V = ½ sᵀ M s + ½ Σ Γ |θ − θ*|² (4.17, solid) "
              "and its part ½ sᵀ M s (dashed) along each adaptive fuzzy run, log scale.",
}


def sliding_runs(scenario, runs) -> list:
    """The completed runs of sliding-mode laws (`Controller.sliding`)."""
    return [run for run in runs if run.result.completed
            and getattr(scenario.controllers[run.label], "sliding", False)]


def slope(controller, n: int) -> list[float] | None:
    """The surface slope c per joint of a law with a field ``c``, else None."""
    c = getattr(controller, "c", None)
    if c is None:
        return None
    return [float(x) for x in v.broadcast("c", c, n)]


# -- figures (drawn in the figure workers) --------------------------------------------------

def phase_portrait(results, *, slopes: Mapping[str, list] | None = None,
                   title: str | None = None, names=None, colours=None):
    """e_j against ė_j of every result, one panel per joint, with each law's surface
    ė = −c_j e (``slopes``: label → c per joint) dashed in the run's colour."""
    from smcarm.report.figures import (LW, display_label, joint_grid, line_colours,
                                       new_figure, specific_names, subscript, _margins)
    from matplotlib.ticker import MaxNLocator

    items = list(results.items())
    n = items[0][1].n_joints
    names = specific_names(names)
    rows, cols = joint_grid(n)
    width = 7.0 if cols == 1 else 11.0
    top = 0.8
    height = top + 0.6 + 2.6 * rows
    fig = new_figure((width, height))
    axes = fig.subplots(rows, cols, squeeze=False).ravel()
    for ax in axes[n:]:
        ax.remove()
    _margins(fig, left=0.8, right=0.2, top=top, bottom=0.6, hspace=0.45, wspace=0.3)
    colours = {**line_colours(items), **dict(colours or {})}
    slopes = dict(slopes or {})
    for j, ax in enumerate(axes[:n]):
        ax.grid(True, linewidth=0.4, alpha=0.6)
        span = 0.0
        for label, r in items:
            e, de = r.e[:, j], r.de[:, j]
            span = max(span, float(np.max(np.abs(e))))
            ax.plot(e, de, color=colours[label], linewidth=LW,
                    label=display_label(label, r.controller))
            ax.plot(e[:1], de[:1], "o", color=colours[label], markersize=3)
        x = np.array([-span, span]) if span > 0 else np.array([-1.0, 1.0])
        for label, _ in items:
            c = slopes.get(label)
            if c is not None:
                ax.plot(x, -c[j] * x, linestyle="--", color=colours[label], linewidth=0.7)
        ax.xaxis.set_major_locator(MaxNLocator(nbins=5))  # the labels of small errors are long
        ax.set_xlabel(f"e{subscript(j + 1)} (rad)")
        ax.set_ylabel(f"ė{subscript(j + 1)} (rad/s)")
        if names is not None:
            ax.set_title(names[j], loc="left", fontsize="small", pad=2)
    if title:
        fig.suptitle(title, y=1 - 0.08 / height, va="top", fontsize="medium")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, 1 - 0.4 / height),
               ncols=min(len(labels), 7), fontsize="small", frameon=False)
    return fig


def lyapunov_figure(traces: Mapping[str, dict], *, title: str | None = None, colours=None):
    """V (solid) and ½ sᵀ M s (dashed) against t, one line per run; ``traces``: label →
    {"t", "V", "V_s", "controller"}."""
    from smcarm.report.figures import (LW, MARGINS, display_label, line_colours, new_figure,
                                       _margins)
    fig = new_figure()
    _margins(fig, **MARGINS)
    ax = fig.add_subplot()
    from types import SimpleNamespace
    colours = {**line_colours([(label, SimpleNamespace(controller=tr["controller"]))
                               for label, tr in traces.items()]), **dict(colours or {})}
    for label, tr in traces.items():
        t = np.asarray(tr["t"])
        floor = np.finfo(float).tiny
        ax.semilogy(t, np.maximum(tr["V"], floor), color=colours[label], linewidth=LW,
                    label=f"{display_label(label, tr['controller'])}: V")
        ax.semilogy(t, np.maximum(tr["V_s"], floor), color=colours[label], linewidth=0.7,
                    linestyle="--", label=f"{display_label(label, tr['controller'])}: ½ sᵀMs")
    ax.set_xlabel("time $t$ (s)")
    ax.set_ylabel("V (J)")
    ax.set_title(title or "Composite Lyapunov function (4.17)")
    ax.grid(True, linewidth=0.4, alpha=0.6)
    ax.legend(loc="best", fontsize="small")
    return fig


# -- the report's jobs and section -----------------------------------------------------------

def figure_jobs(scenario, runs, folder: Path, saved: dict, formats=("png",), names=None):
    """The phase portrait of the sliding-mode runs and the Lyapunov figure of the
    adaptive fuzzy ones (none when there are no such runs)."""
    from smcarm import lyapunov

    from smcarm.report.figures import line_colours

    sliding = sliding_runs(scenario, runs)
    if not sliding:
        return []
    # each label in the colour every other figure of the report gives it
    colours = line_colours([(run.label, run.result) for run in runs if run.result.completed])
    n = sliding[0].result.n_joints
    results = {run.label: saved.get(run.label, run.result) for run in sliding}
    slopes = {run.label: slope(scenario.controllers[run.label], n) for run in sliding}
    named = {"names": list(names)} if names else {}
    jobs = [FigureJob(folder / PHASE, "smcarm.report.lyapunov:phase_portrait", results,
                      {"slopes": {k: c for k, c in slopes.items() if c is not None},
                       "title": f"Sliding surface phase portrait — {scenario.name}",
                       "colours": colours, **named},
                      tuple(formats), cost=len(sliding) * n)]
    traces = {}
    for run in sliding:
        tr = lyapunov.composite_lyapunov(scenario, run.label, run.result)
        if tr is not None:
            traces[run.label] = {"t": tr.t, "V": tr.V, "V_s": tr.V_s,
                                 "controller": run.controller}
    if traces:
        jobs.append(FigureJob(folder / LYAPUNOV, "smcarm.report.lyapunov:lyapunov_figure", None,
                              {"traces": traces,
                               "title": f"Composite Lyapunov function (4.17) — {scenario.name}",
                               "colours": colours},
                              tuple(formats), cost=len(traces)))
    return jobs


def _bound_cell(b) -> str:
    if b is None:
        return "–"
    if not math.isfinite(b.time):
        return "none"
    return fmt(b.time)


def add_section(doc, scenario, runs) -> None:
    """The reaching table (every sliding-mode run and joint: the band, the measured
    reaching time, and for super-twisting laws the Moreno–Osorio bound) and the thesis's
    Lyapunov check of the adaptive fuzzy runs."""
    from smcarm import lyapunov

    sliding = sliding_runs(scenario, runs)
    if not sliding:
        return
    band = scenario.metrics.threshold
    doc.h(1, "Reaching and Lyapunov")
    doc.p(f"Reaching time: the first time from which |s_j| stays within the band "
          f"|s_j| <= {band:g} ([metrics] threshold) to the end of the run; 'never' when it "
          f"does not. Bound: for a super-twisting law given its perturbation_bound L, the "
          f"time within which the Moreno–Osorio strict Lyapunov function (IEEE TAC 2012) "
          f"proves s = ṡ = 0 for every perturbation of rate <= L, from the run's initial "
          f"state, each joint taken as decoupled with the plant's inertia M_jj at the "
          f"start (exact for a joint whose inertia is constant; an estimate otherwise); "
          f"'none' where no such function exists for the gains, '–' for other laws or "
          f"where L is not given.")
    rows, why = [], []
    for run in sliding:
        view = lyapunov.reaching(scenario, run.label, run.result)
        for jr in view:
            within = ""
            if jr.bound is not None and math.isfinite(jr.bound.time) and math.isfinite(jr.time):
                within = "yes" if jr.time <= jr.bound.time else "no"
            rows.append([run.label if jr.joint == 1 else "", jr.joint, jr.s0,
                         jr.time if math.isfinite(jr.time) else "never",
                         _bound_cell(jr.bound), within])
            if jr.bound is not None and jr.bound.why and jr.joint == 1:
                why.append(f"{run.label} — {jr.bound.why}")
    doc.table(["controller", "joint", "s(0) (rad/s)", "reaching time (s)", "bound (s)",
               "within bound"], rows, f"Reaching the band |s| <= {band:g}")
    for line in why:
        doc.p(line + ".")
    checks = []
    for run in sliding:
        tr = lyapunov.composite_lyapunov(scenario, run.label, run.result,
                                      since=scenario.metrics.transient)
        if tr is not None:
            rose = tr.rising > 0
            checks.append([run.label, fmt(tr.V[0]), fmt(tr.V[-1]), 100.0 * tr.rising,
                           fmt(tr.largest_rise) if rose else "–",
                           fmt(tr.largest_rise_at) if rose else "–",
                           ", ".join(fmt(x) for x in tr.residual)])
    if checks:
        doc.p(f"The thesis proves V̇ <= 0 for V = ½ sᵀ M s + ½ Σ Γ |θ − θ*|² (4.17–4.30). "
              f"Along each adaptive fuzzy run, with M the plant's inertia and θ* the weights "
              f"that best fit the friction the run met (least squares of minimum norm, "
              f"smcarm.lyapunov.IDEAL_RCOND): how often V rises "
              f"after {scenario.metrics.transient:g} s, and by how much. The residual is "
              f"what the fuzzy basis cannot represent (4.26's ω), which the proof assumes "
              f"away.")
        doc.table(["controller", "V(0) (J)", "V(end) (J)", "V rises (% of samples)",
                   "largest rise (J)", "at (s)", "residual RMS per joint (N·m)"], checks,
                  "Does V decrease as the proof says?")
