"""The reproduction report: Markdown and self-contained HTML twins, from a
`smcarm.thesis.reproduce.Reproduction` (all numbers are computed there, in
`smcarm.thesis.claims` and in `smcarm.thesis.explain`), with the thesis's figures and
the robustness section of ``smcarm reproduce --robustness``."""

from __future__ import annotations

import csv
import io
import json
import platform
from pathlib import Path

import numpy as np

from smcarm import __version__
from smcarm._io import atomic_text
from smcarm.metrics import CHATTER_MIN_HZ
from smcarm.report.document import Document, fmt
from smcarm.report.run_report import records_csv
from smcarm.report.figures import membership_data
from smcarm.report.writer import FigureJob, FigureWriter
from smcarm.scenario.schema import to_toml
from smcarm.simulation.result import finite_json
from smcarm.thesis import explain, explain_report, tables
from smcarm.thesis.figures import THESIS_CAPTIONS, THESIS_FIGURES, thesis_figure_name
from smcarm.thesis.claims import nearest_matches, reading_distance, table_consistency
from smcarm.thesis.reproduce import (CONVERGED_PAIR, CONVERGED_RTOL, CONVERGENCE, QUIRK_TEXT,
                                     Reproduction, explanation)

LABELS = explain.LABELS
#: How the figure writer's workers find the thesis's figures (`smcarm.report.writer`).
DRAW = "smcarm.thesis.figures:thesis_figure"


def write_outputs(rep: Reproduction, out: Path, *, figures: bool = True,
                  formats=("png",), save_runs: bool = True, writer: FigureWriter | None = None,
                  progress=None, on_figure_error=None) -> dict[str, Path]:
    """Write everything into ``out``; each file atomically. Returns the main paths.

    ``save_runs=False`` when the runs were saved already as they finished. The
    thesis's figures are drawn by ``writer`` (a `FigureWriter`; one is started here
    if None) from the saved runs; ``progress(done, total, stem)`` follows them. If
    drawing fails, ``on_figure_error(exc)`` (when given) is told and the report is
    written without figures; without it the error is raised."""
    out = Path(out)
    records = rep.records()
    strict = json.dumps(finite_json(records), indent=1, allow_nan=False)
    paths = {"metrics.json": atomic_text(out / "metrics.json", strict),
             "metrics.csv": atomic_text(out / "metrics.csv", records_csv(records))}
    for name, sc in rep.scenarios.items():
        atomic_text(out / "scenarios" / f"{name}.toml", to_toml(sc))
    for (preset, label), run in rep.runs.items() if save_runs else ():
        run.result.save(out / "runs" / preset / f"{label}.npz", key=run.key)
    atomic_text(out / "convergence.csv", convergence_csv(rep))
    paths["explanations.json"] = explain.write(explanation(rep), out)
    fig_paths = {}
    if figures:
        jobs, where = figure_jobs(rep, out, formats)
        own = writer is None
        writer = writer or FigureWriter()
        written = {}
        try:
            written = writer.write(jobs, progress)
        except Exception as exc:  # noqa: BLE001 -- handed to the caller or raised
            if on_figure_error is None:
                raise
            on_figure_error(exc)
        finally:
            if own:
                writer.close()
        for stem, paths_ in written.items():
            preset, number = where[stem]
            fig_paths.setdefault(preset, {})[number] = paths_
    doc = build(rep, fig_paths, out)
    paths["report.md"] = atomic_text(out / "report.md", doc.markdown())
    paths["report.html"] = atomic_text(out / "report.html", doc.html(out))
    return paths


def figure_jobs(rep: Reproduction, out: Path, formats=("png",)):
    """One `FigureJob` per thesis figure and preset (the presets whose AF-STSMC run
    completed), drawn from the saved runs where they exist; and stem → (preset,
    number)."""
    jobs, where = [], {}
    for preset, sc in rep.scenarios.items():
        runs = {label: rep.runs[(preset, label)] for label in tables.CONTROLLERS
                if (preset, label) in rep.runs}
        for job in preset_figure_jobs(preset, sc, runs, out, formats):
            jobs.append(job)
            where[job.stem] = (preset, job.args[0])
    return jobs, where


def preset_figure_jobs(preset: str, scenario, runs: dict, out: Path, formats=("png",)):
    """The thesis's figures of one preset from its runs (label → `Run`), once its
    AF-STSMC run completed: every figure number, named as the thesis numbers it."""
    results = {}
    for label in tables.CONTROLLERS:
        run = runs.get(label)
        if run is None or not run.result.completed:
            continue
        saved = out / "runs" / preset / f"{label}.npz"
        results[label] = str(saved) if saved.is_file() else run.result
    if "afstsmc" not in results:
        return []
    basis = scenario.controllers["afstsmc"].basis if "afstsmc" in scenario.controllers else None
    jobs = []
    for number, (function, _) in THESIS_FIGURES.items():
        stem = out / "figures" / preset / thesis_figure_name(number)
        compare = function.__name__.startswith("compare")
        given = results if compare else {"afstsmc": results["afstsmc"]}
        if number == "5.2":
            jobs.append(FigureJob(stem, DRAW, None,
                                  {"basis": membership_data(basis)}, tuple(formats),
                                  args=(number, None), cost=0.5))
        else:
            jobs.append(FigureJob(stem, DRAW, given, {}, tuple(formats),
                                  args=(number,), cost=len(given)))
    return jobs


def convergence_csv(rep: Reproduction) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["scenario", "label", "setting", "status", "evaluations", "IAE1", "IAE2", "ISE1", "ISE2"])
    for (preset, label, setting), run in sorted(rep.convergence.items()):
        r = run.result
        vals = ([r.metric(m, j) for m in ("IAE", "ISE") for j in (1, 2)] if r.completed else [""] * 4)
        w.writerow([preset, label, setting, r.status, r.stats["evaluations"], *vals])
    return buf.getvalue()


# -- the document -----------------------------------------------------------------------------

def build(rep: Reproduction, fig_paths: dict, root: Path) -> Document:
    doc = Document("smcarm: reproduction of the AF-STSMC thesis (2022), Chapter 5")
    doc.p(f"Generated by smcarm {__version__} (Python {platform.python_version()}) in "
          f"{rep.elapsed:.1f} s of simulation. Presets: {', '.join(rep.presets)}. Every number "
          f"below comes from a simulation in this run; the thesis's printed values are shown "
          f"beside them and never used to tune anything.")
    _summary(doc, rep)
    for preset in rep.presets:
        _preset_section(doc, rep, preset, fig_paths.get(preset, {}), root)
    _convergence(doc, rep)
    _quirks(doc, rep)
    _readings(doc, rep)
    _consistency(doc, rep)
    explain_report.add_section(doc, explanation(rep))
    _claims(doc, rep)
    return doc


def _summary(doc, rep):
    doc.h(1, "Summary")
    items = []
    for preset in rep.presets:
        cl = [c for c in rep.claims if c.preset == preset]
        sup = sum(1 for c in cl if c.supported)
        decided = sum(1 for c in cl if c.supported is not None)
        items.append(f"{preset}: {sup} of {decided} checked claims supported"
                     + (f" ({len(cl) - decided} not decided)" if decided < len(cl) else ""))
    for preset in rep.presets:
        run = rep.runs.get((preset, "afstsmc"))
        if run is not None and run.result.completed:
            ratios = [run.result.metric("IAE", j, "0.05") / tables.TABLES[j]["afstsmc"]["IAE"]
                      for j in (1, 2)]
            items.append(f"{preset}: AF-STSMC IAE is {ratios[0]:.3g}× / {ratios[1]:.3g}× the "
                         f"printed value (link 1 / link 2, 0.05 s grid)")
    matches = nearest_matches(rep)
    close = [m for m in matches if abs(m["ratio"] - 1) <= 0.1]
    items.append(f"printed index values matched within 10 % by any of our runs: {len(close)} of "
                 f"{len(matches)} ({', '.join(sorted({LABELS[m['controller']] + ' ' + m['metric'] + ' link ' + str(m['joint']) for m in close})) or 'none'})")
    readings = {k: reading_distance(r) for k, r in rep.reading_runs.items()}
    if readings:
        best = min(readings, key=readings.get)
        items.append(f"gain reading closest to the printed IAE (thesis-corrected plant): {best} "
                     f"(RMS log-ratio {readings[best]:.3g}, i.e. within "
                     f"{100 * (np.exp(readings[best]) - 1):.2g} %)")
    items.append(explain_report.summary_line(explanation(rep)))
    bad = [c for c in table_consistency() if c["problems"]]
    items.append(f"printed table rows with internal inconsistencies: {len(bad)} of "
                 f"{len(table_consistency())}")
    doc.bullets(items)


def _settings_text(sc, run) -> str:
    st = run.result.settings
    if st.get("mode") == "sampled":
        return (f"sampled-data: controller at {st['rate']:g} Hz with zero-order hold, plant by "
                f"{st['substeps']} {st['method']} step(s) per sample")
    return f"continuous DP5: rtol {st['rtol']:g}, atol {st['atol']:g}, step budget {st['max_steps']}"


def _dense(result, metric: str, joint: int, transient: float):
    """A dense index as the tables show it: the chatter columns hold the chattering peak
    (`smcarm.Result.chatter`, NaN for none), the records the band's largest value."""
    if metric in ("chatter_frequency", "chatter_amplitude"):
        freq, amp = result.chatter(transient)
        return float((freq if metric == "chatter_frequency" else amp)[joint - 1])
    return result.metric(metric, joint, "dense")


def _preset_section(doc, rep, preset, figs, root):
    sc = rep.scenarios[preset]
    doc.h(1, f"Preset {preset}")
    doc.p(sc.description)
    labels = list(sc.controllers)
    rows = []
    for label in labels:
        run = rep.runs[(preset, label)]
        st = run.result.stats
        rows.append([label, _settings_text(sc, run), run.result.status, st["steps"], st["rejected"],
                     st["evaluations"], run.result.message])
    doc.table(["controller", "solver", "status", "steps", "rejected", "evaluations", "message"], rows,
              f"Solver settings and statistics ({preset}, setting '{sc.setting_name}')")
    metrics = tables.INDICES + ("TV", "chatter_frequency", "chatter_amplitude", "energy",
                                "max_error_after_transient")
    heads = list(tables.INDICES) + ["TV (N·m)", "chatter f (Hz)", "chatter amplitude (N·m)",
                                    "energy (J)", f"max |e| after {sc.metrics.transient:g} s (rad)"]
    on_grid = tables.INDICES + ("TV",)
    for j in sorted(tables.TABLES):
        rows = []
        for c in tables.CONTROLLERS:
            run = rep.runs.get((preset, c))
            ok = run is not None and run.result.completed
            rows.append([LABELS[c], "thesis",
                         *(tables.TABLES[j][c].get(m) for m in metrics)])
            rows.append(["", "ours 0.05 s",
                         *((run.result.metric(m, j, "0.05") if ok and m in on_grid else None)
                           for m in metrics)])
            rows.append(["", "ours dense",
                         *((_dense(run.result, m, j, sc.metrics.transient) if ok else None)
                           for m in metrics)])
        doc.table(["controller", "values"] + heads, rows,
                  f"Table 5.{4 + j} (link {j}), {preset}: the thesis's printed value (thesis) "
                  f"beside ours on its 0.05 s grid (ours 0.05 s) and on the solver's dense "
                  f"output (ours dense). IAE, ITAE (rad·s, "
                  f"rad·s²), ISE, ITSE (rad²·s, rad²·s²); TV = total variation of tau (N·m); "
                  f"chatter = the torque's chattering peak at or above {CHATTER_MIN_HZ:g} Hz "
                  f"after {sc.metrics.transient:g} s and its amplitude (– for none, "
                  f"docs/guide/metrics.md#chatter); energy = ∫tau·dq dt (J)")
    extra = [label for label in labels if label not in tables.CONTROLLERS]
    for label in extra:
        run = rep.runs[(preset, label)]
        if run.result.completed:
            joints = range(1, run.result.n_joints + 1)
            doc.p(f"{label} (beside the thesis's gains): IAE " +
                  ", ".join(f"link {j} {run.result.metric('IAE', j):.4g} rad·s" for j in joints) +
                  "; max error after 2 s " + ", ".join(
                      f"link {j} {run.result.metric('max_error_after_transient', j):.3g} rad"
                      for j in joints) + ".")
    if figs:
        doc.h(2, f"Figures ({preset})")
        for number, paths in figs.items():
            png = next(p for p in paths if p.suffix == ".png")
            doc.figure(png.relative_to(root), f"Fig. {number} ({preset}): {THESIS_CAPTIONS[number]}")


def _convergence(doc, rep):
    doc.h(1, "Convergence")
    doc.p("Each controller's IAE as the sampled-data rate rises and as the continuous solver's "
          "tolerance tightens. A number counts as converged when the "
          f"{CONVERGED_PAIR[0]} and {CONVERGED_PAIR[1]} runs agree to {CONVERGED_RTOL:.0%} "
          "(IAE and ISE, both links). Switching controllers (SMC, AF-SMC) chatter at the "
          "sample rate, so their indices move with the step; with sgn(s) and Coulomb "
          "friction in the loop an adaptive solver's step collapses at tight tolerance "
          "(a Filippov system) and the run spends its step budget instead of finishing.")
    settings = list(CONVERGENCE)
    for preset in rep.presets:
        rows = []
        for label in rep.scenarios[preset].controllers:
            row = [label]
            for s in settings:
                run = rep.convergence.get((preset, label, s))
                if run is None:
                    row.append("–")
                elif run.result.completed:
                    row.append(f"{fmt(run.result.metric('IAE', 1))} / {fmt(run.result.metric('IAE', 2))}")
                else:
                    row.append(f"{run.result.status} at t = {run.result.stats['t_status']:.3g} s")
            c = rep.converged(preset, label)
            row.append("–" if c is None else ("yes" if c else "no"))
            rows.append(row)
        doc.table(["controller"] + settings + ["converged"], rows,
                  f"{preset}: IAE link 1 / link 2 (rad·s, dense) per solver setting")


def _quirks(doc, rep):
    if not rep.quirk_runs:
        return
    doc.h(1, "The published code's errors and their measured effect")
    doc.p("AF-STSMC on the thesis-corrected preset with one published coding error put back "
          "at a time (docs/thesis.md#errors-in-the-code), then all of them (= the thesis-code controller), then the "
          "plant and parameter choices of items 4 and 5 changed one at a time. Item 4 changes "
          "the plant and the controllers' model together (both use the scenario's arm), so "
          "the equivalent control cancels it; it matters where the model is mismatched.")
    base = rep.runs.get(("thesis-corrected", "afstsmc"))
    rows = []
    if base is not None and base.result.completed:
        rows.append(["none (thesis-corrected)", base.result.status,
                     base.result.metric("IAE", 1), base.result.metric("IAE", 2),
                     float(np.max(np.abs(base.result.controller_state[:, 2:])))])
    for key, run in rep.quirk_runs.items():
        r = run.result
        what = QUIRK_TEXT.get(key, key)
        if r.completed:
            rows.append([what, r.status, r.metric("IAE", 1), r.metric("IAE", 2),
                         float(np.max(np.abs(r.controller_state[:, 2:])))])
        else:
            rows.append([what, r.message, None, None, None])
    doc.table(["change", "status", "IAE link 1", "IAE link 2", "max |θ|"], rows,
              "Effect of each error of the published code (docs/thesis.md#errors-in-the-code) "
              "on AF-STSMC (rad·s, dense)")


def _readings(doc, rep):
    if not rep.reading_runs:
        return
    doc.h(1, "Which reading of the super-twisting gains reproduces Tables 5.5–5.6")
    doc.p("Eq. 4.7 makes k1 the square-root gain; the appendix code names the integral gain k1. "
          "Each reading runs on the thesis-corrected plant; the distance is the RMS over both "
          "links of log(our IAE / printed IAE) on the 0.05 s grid.")
    rows = []
    for key, run in rep.reading_runs.items():
        r = run.result
        c = run.controller
        rows.append([key, r.metric("IAE", 1, "0.05") if r.completed else None, tables.TABLES[1][c]["IAE"],
                     r.metric("IAE", 2, "0.05") if r.completed else None, tables.TABLES[2][c]["IAE"],
                     reading_distance(run)])
    doc.table(["gain set", "IAE link 1 ours", "thesis", "IAE link 2 ours", "thesis", "distance"],
              rows, "Gain readings against the printed IAE")


def _consistency(doc, rep):
    doc.h(1, "Internal consistency of the printed tables")
    doc.p("What the printed numbers imply on their own: ISE ≤ max|e| · IAE, so ISE/IAE is a lower "
          "bound on the peak error; ITAE/IAE is the error's mean time, which on a 0.05 s grid "
          "starting from e(0) = 0 cannot be below 0.05 s.")
    rows = [[f"{LABELS[c['controller']]} link {c['joint']}", c["implied_peak"], c["mean_time"],
             "; ".join(c["problems"]) or "none found"] for c in table_consistency()]
    doc.table(["row", "implied peak |e| ≥ (rad)", "mean error time (s)", "problems"], rows)
    doc.p("For each printed value, the closest of our numbers for the same controller, link and "
          "index (any preset, either grid): a ratio near 1 suggests how the value was obtained.")
    rows = [[f"{LABELS[m['controller']]} link {m['joint']}", m["metric"], m["printed"], m["value"],
             m["scenario"], m["grid"], m["ratio"]] for m in nearest_matches(rep)]
    doc.table(["row", "index", "printed", "nearest ours", "preset", "grid", "ratio"], rows)


def _claims(doc, rep):
    doc.h(1, "The thesis's claims, checked")
    rows = [[c.preset, c.text, {True: "supported", False: "not supported"}.get(c.supported,
                                                                               "not decided"),
             c.evidence]
            for c in rep.claims]
    doc.table(["preset", "claim", "verdict", "evidence"], rows)


# -- the robustness section (smcarm reproduce --robustness) ------------------------------

def robustness_section(results, samples: int, root) -> Document:
    """The answer of `smcarm.thesis.robustness` for each preset, as a document whose
    title is the section's heading."""
    root = Path(root)
    doc = Document("Robustness across the thesis's uncertainty")
    doc.h(1, "Robustness across the thesis's uncertainty")
    if not results:
        doc.p("No reproduced preset has a [sweep] table and an afstsmc controller.")
        return doc
    doc.p(f"Each preset's [sweep] table -- friction coefficients, payload, the controllers' "
          f"mass error and a bounded torque disturbance; the ranges are ours (the thesis gives "
          f"none; the preset files say why each was chosen) -- sampled {samples} times, every "
          f"controller on the same samples. AF-STSMC counts as more robust than a controller "
          f"when it fails no more often and its 90th percentile of Σ IAE (IAE summed over the "
          f"joints, dense) is lower. Spread: (p90 − p10) / median of Σ IAE.")
    for r in results:
        doc.h(2, f"{r.preset}: AF-STSMC {'is' if r.answer else 'is not'} more robust than "
                 f"every other controller")
        rows = []
        for label, st in r.stats.items():
            win = r.wins.get(label)
            verdict = r.verdict.get(label)
            rows.append([r.names.get(label, label), fmt(st["failure_rate"]), fmt(st["median"]),
                         fmt(st["p10"]), fmt(st["p90"]), fmt(st["spread"]),
                         "–" if win is None else fmt(win),
                         "(AF-STSMC)" if verdict is None else ("yes" if verdict else "no")])
        doc.table(["controller", "failure rate", "Σ IAE median", "p10", "p90", "spread",
                   "AF-STSMC lower on (share of samples)", "AF-STSMC more robust"], rows,
                  caption=f"{r.samples} samples of {r.preset}'s [sweep]")
        rel = Path(r.folder).resolve()
        try:
            rel = rel.relative_to(root.resolve())
        except ValueError:
            pass
        doc.p(f"Full sweep: {Path(rel).as_posix()}/report.html (table samples.parquet, "
              f"summary.csv, worst samples as scenarios in worst/).")
        fig = root / rel / "figures" / "box-IAE.png"
        if fig.exists():
            doc.figure(Path(rel) / "figures" / "box-IAE.png",
                       f"{r.preset}: IAE per joint across the samples")
    return doc


def append_robustness(results, samples: int, report_md: Path, report_html: Path) -> None:
    """Add the robustness section (``results``: `smcarm.thesis.robustness.Comparison`
    of each preset) to a reproduction report (both twins), atomically."""
    root = Path(report_md).parent
    doc = robustness_section(results, samples, root)
    md = doc.markdown().split("\n", 1)[1]  # without the document's own title
    atomic_text(report_md, Path(report_md).read_text().rstrip() + "\n\n" + md)
    body = doc.html(root)
    fragment = body[body.index("</h1>") + len("</h1>"):body.rindex("</body>")]
    html = Path(report_html).read_text()
    at = html.rindex("</body>")
    atomic_text(report_html, html[:at] + fragment + html[at:])
