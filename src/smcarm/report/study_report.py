"""Reports of robustness studies: a sweep's distributions, trends and failures; a tuning
run's history, Pareto front and gains. Everything drawn here is computed in
`smcarm.study` (the tables); figures are built with `matplotlib.figure.Figure`
directly, as in `smcarm.report.figures`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from smcarm._io import atomic_text
from smcarm.report.document import Document, fmt
from smcarm.report.figures import DPI, controller_label, save_figure


def _colour(i: int) -> str:
    return f"C{i % 10}"


def _label(sc, label: str) -> str:
    kind = sc.controllers[label].name
    name = controller_label(kind)
    return name if label == kind else f"{label} ({name})"


# -- sweeps ----------------------------------------------------------------------------------

def box_plots(table, sp, metric: str, sc) -> Figure | None:
    """One box per controller for each joint's ``metric`` (completed runs)."""
    from smcarm.study.statistics import joints

    cols = joints(table, metric)
    if not cols:
        return None
    fig = Figure(figsize=(3.2 * len(cols) + 1, 3.6), dpi=DPI, layout="constrained")
    for k, col in enumerate(cols):
        ax = fig.add_subplot(1, len(cols), k + 1)
        data, names = [], []
        for label in sp.controllers:
            sub = table[(table["controller"] == label) & (table["status"] == "ok")]
            values = sub[col].to_numpy(dtype=float)
            data.append(values[np.isfinite(values)])
            names.append(_label(sc, label))
        ax.boxplot(data, whis=(10, 90), showfliers=True, flierprops={"markersize": 2})
        ax.set_xticks(range(1, len(names) + 1), names, rotation=30, ha="right", fontsize="small")
        positive = [d for d in data if d.size]
        if positive and min(d.min() for d in positive) > 0 and \
                max(d.max() for d in positive) > 50 * min(d.min() for d in positive):
            ax.set_yscale("log")
        ax.set_title(f"{col}", fontsize="medium")
        ax.grid(True, axis="y", linewidth=0.4, alpha=0.6)
    fig.suptitle(f"{metric} per joint across the samples (whiskers p10–p90)", fontsize="medium")
    return fig


def scatter_trends(table, sp, metric: str, sc) -> Figure | None:
    """``metric`` summed over the joints against each varied parameter, one colour per
    controller, with a least-squares line for each."""
    from smcarm.study.statistics import joint_sum, joints

    if not joints(table, metric) or not sp.parameters:
        return None
    total = joint_sum(table, metric)
    n = len(sp.parameters)
    cols = min(n, 3)
    rows = -(-n // cols)
    fig = Figure(figsize=(3.6 * cols + 0.5, 3.0 * rows + 0.6), dpi=DPI, layout="constrained")
    for k, p in enumerate(sp.parameters):
        ax = fig.add_subplot(rows, cols, k + 1)
        x_all = table[p.path]
        numeric = np.issubdtype(np.asarray(x_all).dtype, np.number)
        for i, label in enumerate(sp.controllers):
            sel = (table["controller"] == label) & (table["status"] == "ok")
            y = total[sel].to_numpy(dtype=float)
            x = x_all[sel].to_numpy()
            if not numeric:
                cats = sorted(set(x_all))
                x = np.array([cats.index(v) for v in x], dtype=float)
                ax.set_xticks(range(len(cats)), cats, fontsize="small")
            x = x.astype(float)
            ax.scatter(x, y, s=6, alpha=0.5, color=_colour(i), label=_label(sc, label))
            good = np.isfinite(x) & np.isfinite(y)
            if good.sum() >= 3 and np.ptp(x[good]) > 0:
                slope, intercept = np.polyfit(x[good], y[good], 1)
                xs = np.linspace(x[good].min(), x[good].max(), 20)
                ax.plot(xs, slope * xs + intercept, color=_colour(i), linewidth=1.2)
        ax.set_xlabel(p.path, fontsize="small")
        ax.set_ylabel(f"Σ {metric}", fontsize="small")
        ax.grid(True, linewidth=0.4, alpha=0.6)
        if k == 0:
            ax.legend(fontsize="x-small", markerscale=2)
    fig.suptitle(f"{metric} (sum over joints) against each varied parameter, with linear "
                 f"trends", fontsize="medium")
    return fig


def failure_regions(table, sp, sc) -> Figure | None:
    """Failure rate per controller along each parameter (ten bins, or each value)."""
    if not (table["status"] != "ok").any() or not sp.parameters:
        return None
    n = len(sp.parameters)
    cols = min(n, 3)
    rows = -(-n // cols)
    fig = Figure(figsize=(3.6 * cols + 0.5, 2.8 * rows + 0.6), dpi=DPI, layout="constrained")
    for k, p in enumerate(sp.parameters):
        ax = fig.add_subplot(rows, cols, k + 1)
        x_all = table[p.path]
        numeric = np.issubdtype(np.asarray(x_all).dtype, np.number)
        if numeric and len(set(x_all)) > 10:
            edges = np.linspace(float(x_all.min()), float(x_all.max()), 11)
            centres = (edges[:-1] + edges[1:]) / 2
            bins = np.clip(np.searchsorted(edges, x_all.to_numpy(dtype=float), side="right") - 1,
                           0, 9)
            ticks = None
        else:
            cats = sorted(set(x_all))
            centres = np.arange(len(cats), dtype=float)
            bins = np.array([cats.index(v) for v in x_all])
            ticks = cats
        failed = (table["status"] != "ok").to_numpy()
        for i, label in enumerate(sp.controllers):
            mine = (table["controller"] == label).to_numpy()
            rate = [failed[mine & (bins == b)].mean() if (mine & (bins == b)).any() else np.nan
                    for b in range(len(centres))]
            ax.plot(centres, rate, marker="o", markersize=3, color=_colour(i),
                    label=_label(sc, label))
        if ticks is not None:
            ax.set_xticks(centres, [str(t) for t in ticks], fontsize="small")
        ax.set_ylim(-0.03, 1.03)
        ax.set_xlabel(p.path, fontsize="small")
        ax.set_ylabel("failure rate", fontsize="small")
        ax.grid(True, linewidth=0.4, alpha=0.6)
        if k == 0:
            ax.legend(fontsize="x-small")
    fig.suptitle("Where runs fail: the fraction not completing along each parameter",
                 fontsize="medium")
    return fig


def sweep_report(sc, sp, table, stats, worst, worst_files, root) -> dict[str, Path]:
    """report.md and report.html (with figures/) for a sweep; returns their paths."""
    from smcarm.study.statistics import PLOTTED, SCORE, joint_sum, joints

    root = Path(root)
    doc = Document(f"Robustness sweep of {sc.name}")
    doc.p(f"{sp.size} samples × {len(sp.controllers)} controllers = {len(table)} runs of "
          f"{sc.t_final:g} s ({sc.setting_name}), seed {sp.seed}; every controller sees the same "
          f"samples. Table: samples.parquet (one row per sample and controller); statistics: "
          f"summary.csv.")
    doc.h(1, "What varies")
    doc.table(["field", "law"], [[p.path, p.law.text] for p in sp.parameters] +
              [[t.path, f"fixed at {v!r}"] for t, v in sp.fixed.items()])
    doc.h(1, "Summary")
    doc.p("Over the completed runs: median, 10th and 90th percentile and worst (largest) of "
          "each metric summed over the joints, one table per metric beside its figures; "
          "failure rate: the fraction of runs that did not complete. Per-joint values are "
          "in summary.csv.")
    families = [m for m in PLOTTED if joints(table, m)]
    rows = []
    for label in sp.controllers:
        sel = table["controller"] == label
        rows.append([_label(sc, label), int(sel.sum()),
                     fmt(float((table.loc[sel, "status"] != "ok").mean()))])
    doc.table(["controller", "runs", "failure rate"], rows)
    figdir = root / "figures"
    for m in families:
        # one narrow table per metric: the statistics of all metrics side by side made
        # a table far wider than a page
        doc.h(2, f"Σ {m}")
        rows = []
        for label in sp.controllers:
            ok = (table["controller"] == label) & (table["status"] == "ok")
            v = joint_sum(table, m)[ok].to_numpy(dtype=float)
            v = v[np.isfinite(v)]
            stats = ((np.median(v), np.percentile(v, 10), np.percentile(v, 90), v.max())
                     if v.size else ())
            rows.append([_label(sc, label)] + ([fmt(float(x)) for x in stats] or ["–"] * 4))
        doc.table(["controller", f"Σ {m} median", "p10", "p90", "worst"], rows)
        for kind, draw in (("box", box_plots), ("scatter", scatter_trends)):
            fig = draw(table, sp, m, sc)
            if fig is None:
                continue
            path = save_figure(fig, figdir / f"{kind}-{m}", ("png",))[0]
            caption = (f"{m} per joint for each controller" if kind == "box" else
                       f"Σ {m} against each varied parameter")
            doc.figure(path.relative_to(root), caption)
    doc.h(1, "Failures")
    failed = table[table["status"] != "ok"]
    if failed.empty:
        doc.p("Every run completed and tracked its reference (status ok).")
    else:
        counts = failed.groupby(["controller", "status"]).size()
        doc.table(["controller", "status", "runs"],
                  [[_label(sc, c), s, int(n)] for (c, s), n in counts.items()])
        ranges = []
        for label in sp.controllers:
            sub = failed[failed["controller"] == label]
            if sub.empty:
                continue
            for p in sp.parameters:
                v = sub[p.path]
                span = (f"{fmt(float(v.min()))} – {fmt(float(v.max()))}"
                        if np.issubdtype(np.asarray(v).dtype, np.number)
                        else ", ".join(sorted(map(str, set(v)))))
                ranges.append([_label(sc, label), p.path, span])
        doc.table(["controller", "field", "values where it failed"], ranges)
        fig = failure_regions(table, sp, sc)
        if fig is not None:
            path = save_figure(fig, figdir / "failures", ("png",))[0]
            doc.figure(path.relative_to(root), "failure rate along each parameter")
        doc.p("First messages: " + "; ".join(
            f"sample {int(r['sample'])} {r['controller']}: {r['message']}"
            for _, r in failed.head(3).iterrows()))
    doc.h(1, "Worst samples")
    doc.p(f"Per controller, the completed samples with the largest Σ {SCORE} and the first "
          f"that failed, each written as a scenario that `smcarm run FILE` reproduces.")
    rows = []
    for (_, r), path in zip(worst.iterrows(), worst_files):
        rows.append([_label(sc, r["controller"]), int(r["sample"]), r["why"], r["status"],
                     fmt(float(r["score"])) if np.isfinite(r["score"]) else "–",
                     ", ".join(f"{p.path}={fmt(r[p.path]) if isinstance(r[p.path], float) else r[p.path]}"
                               for p in sp.parameters),
                     path.relative_to(root).as_posix()])
    doc.table(["controller", "sample", "why", "status", f"Σ {SCORE}", "values", "scenario"], rows)
    md = atomic_text(root / "report.md", doc.markdown())
    html = atomic_text(root / "report.html", doc.html(root))
    return {"report.md": md, "report.html": html}


# -- tuning ----------------------------------------------------------------------------------

def history(trials, objectives: list[str], preset_values) -> Figure:
    """Each objective by trial, the best so far, and the preset's value."""
    fig = Figure(figsize=(6.4, 2.6 * len(objectives) + 0.4), dpi=DPI, layout="constrained")
    for k, name in enumerate(objectives):
        ax = fig.add_subplot(len(objectives), 1, k + 1)
        col = f"value_{k}" if len(objectives) > 1 else "value"
        done = trials[trials["state"] == "COMPLETE"]
        feasible = done[done["feasible"]]
        ax.scatter(done["number"], done[col], s=10, color="0.6", label="trial")
        ax.scatter(feasible["number"], feasible[col], s=10, color="C0", label="feasible trial")
        if len(objectives) == 1 and not feasible.empty:
            best = feasible[col].cummin()
            ax.step(feasible["number"], best, where="post", color="C3", label="best so far")
        if preset_values is not None and np.isfinite(preset_values[k]):
            ax.axhline(preset_values[k], color="k", linestyle="--", linewidth=1,
                       label="preset gains")
        values = done[col].to_numpy(dtype=float)
        values = values[np.isfinite(values)]
        if values.size and values.min() > 0 and values.max() > 50 * values.min():
            ax.set_yscale("log")
        ax.set_xlabel("trial")
        ax.set_ylabel(name)
        ax.grid(True, linewidth=0.4, alpha=0.6)
        ax.legend(fontsize="x-small")
    fig.suptitle("Optimisation history", fontsize="medium")
    return fig


def pareto(trials, objectives: list[str], front: list[int], preset_values) -> Figure:
    """The first two objectives of every feasible trial, the Pareto front highlighted."""
    fig = Figure(figsize=(5.2, 4.2), dpi=DPI, layout="constrained")
    ax = fig.add_subplot()
    done = trials[(trials["state"] == "COMPLETE") & trials["feasible"]]
    ax.scatter(done["value_0"], done["value_1"], s=10, color="0.6", label="feasible trial")
    on = done[done["number"].isin(front)].sort_values("value_0")
    ax.plot(on["value_0"], on["value_1"], marker="o", color="C3", label="Pareto front")
    if preset_values is not None:
        ax.scatter([preset_values[0]], [preset_values[1]], marker="*", s=120, color="k",
                   label="preset gains", zorder=4)
    ax.set_xlabel(objectives[0])
    ax.set_ylabel(objectives[1])
    ax.grid(True, linewidth=0.4, alpha=0.6)
    ax.legend(fontsize="x-small")
    ax.set_title("Pareto front", fontsize="medium")
    return fig


def tune_report(result, root) -> dict[str, Path]:
    """report.md and report.html of a tuning run (`smcarm.study.tuning.Tuning`)."""
    root = Path(root)
    r = result
    doc = Document(f"Tuning {r.label} on {r.scenario.name}")
    robust = (f"each trial scored on {r.robust} samples of the scenario's sweep (p90 over "
              f"them)" if r.robust else "each trial scored on the nominal scenario")
    doc.p(f"{len(r.trials)} trials (Optuna, {r.sampler}); objective{'s' if len(r.objectives) > 1 else ''} "
          f"{', '.join(r.objectives)}, minimised; {robust}. Constraints: no run may fail"
          + (f", |tau_j| <= {', '.join(f'{x:g}' for x in r.max_torque)} N·m"
             if r.max_torque else "") + ". Tuned scenario: best.toml; every trial: trials.csv.")
    doc.h(1, "Gains")
    rows = [[name, fmt(r.preset_params.get(name)), fmt(r.best_params.get(name)),
             dist] for name, dist in r.space_text.items()]
    doc.table(["gain", "preset", "tuned", "search range"], rows)
    doc.h(1, "Objective")
    doc.table(["", *r.objectives],
              [["preset gains", *map(fmt, r.preset_values)],
               ["tuned gains", *map(fmt, r.best_values)]])
    figdir = root / "figures"
    path = save_figure(history(r.trials, r.objectives, r.preset_values), figdir / "history",
                       ("png",))[0]
    doc.figure(path.relative_to(root), "objective by trial")
    if len(r.objectives) >= 2:
        path = save_figure(pareto(r.trials, r.objectives, r.front, r.preset_values),
                           figdir / "pareto", ("png",))[0]
        doc.figure(path.relative_to(root), f"Pareto front of {r.objectives[0]} and {r.objectives[1]}")
        doc.table(["trial", *r.objectives],
                  [[n, *(fmt(float(v)) for v in r.trials.loc[r.trials["number"] == n,
                         [f"value_{k}" for k in range(len(r.objectives))]].iloc[0])]
                   for n in r.front], caption="trials on the Pareto front")
    md = atomic_text(root / "report.md", doc.markdown())
    html = atomic_text(root / "report.html", doc.html(root))
    return {"report.md": md, "report.html": html}
