"""What `smcarm run` and `smcarm compare` show: the results table printed as soon as the
simulations end, the figures (one file per quantity, every joint and controller), and
the report (``report.md`` + self-contained ``report.html``) -- for any scenario and any
number of joints. Every number is read from the runs' metric records
(`smcarm.experiment.Run.records`, computed in `smcarm.simulation.result` and
`smcarm.metrics`); nothing is computed here.
"""

from __future__ import annotations

import csv
import io
import platform
from pathlib import Path

from smcarm import __version__
from smcarm.report.document import Document, fmt
from smcarm.report.writer import FigureJob

#: The columns of ``metrics.csv`` (`records_csv`): run, compare and reproduce write it.
RECORD_KEYS = ("scenario", "controller", "label", "setting", "joint", "metric", "grid", "value")

#: The indices of the per-joint tables: (metric, grid, column header, unit).
COLUMNS = (
    ("IAE", "dense", "IAE", "rad·s"),
    ("ITAE", "dense", "ITAE", "rad·s²"),
    ("ISE", "dense", "ISE", "rad²·s"),
    ("ITSE", "dense", "ITSE", "rad²·s²"),
    ("max_error_after_transient", "dense", "max |e| after transient", "rad"),
    ("rms_error", "dense", "RMS e", "rad"),
    ("TV", "dense", "TV", "N·m"),
    ("chatter_frequency", "dense", "chatter f", "Hz"),
    ("chatter_amplitude", "dense", "chatter amplitude", "N·m"),
    ("energy", "dense", "energy", "J"),
    ("saturation", "dense", "sat", "%"),
)
#: Metrics shown in percent (records hold fractions).
PERCENT = ("saturation",)
#: With motors, after `COLUMNS`.
MOTOR_COLUMNS = (
    ("supply_energy", "dense", "supply energy", "J"),
    ("copper_loss", "dense", "copper loss", "J"),
)
#: The columns of the table printed on stdout.
TEXT_COLUMNS = ("IAE", "ISE", "max_error_after_transient", "TV", "chatter_frequency",
                "chatter_amplitude", "saturation")

CAPTIONS = {
    "tracking": "Position q of each controller (reference q_d dashed black)",
    "error": "Tracking error e = q − q_d",
    "velocity": "Velocity dq of each controller (reference dq_d dashed black)",
    "torque": "Applied torque tau (after saturation, as held by the controller; with "
              "motors the controllers' demand)",
    "voltage": "Armature voltage V of each joint's motor (held by the drive)",
    "current": "Armature current i of each joint's motor",
    "friction_estimate": "The controllers' friction estimate F̂ (solid) and the plant's "
                         "friction F (dashed)",
    "sliding_surface": "Sliding variable s = de + λ e",
}

DOCS_THESIS = "docs/thesis.md"


def n_joints(runs) -> int:
    return runs[0].result.n_joints


def explain(scenario) -> list[str]:
    """What the columns mean, with their units (printed above the results table)."""
    m = scenario.metrics
    from smcarm.metrics import CHATTER_MIN_HZ, CHATTER_MIN_RATIO
    motors = scenario.motors is not None
    torque = "torque tau demanded of the motors' drive" if motors else "applied torque tau"
    energy = ("energy: ∫N kt i·dq dt, the mechanical work of the motors' torque at the joints "
              "(J); supply energy: ∫V i dt, drawn from the supply (J); copper loss: ∫Ra i² dt, "
              "lost in the windings (J). Supply = copper loss + energy + ½ La i² at the end "
              "(rotor damping and inertia are part of the mechanical side)" if motors else
              "energy: ∫tau·dq dt, the mechanical work done by the actuator (J)")
    return [
        "IAE = ∫|e| dt (rad·s), ITAE = ∫t|e| dt (rad·s²), ISE = ∫e² dt (rad²·s), "
        "ITSE = ∫t e² dt (rad²·s²): integrated along the solution (dense), e = q − q_d",
        f"max |e| after transient: largest |e| for t ≥ {m.transient:g} s (rad); "
        "RMS e over the output samples (rad)",
        f"TV: total variation of the {torque}, Σ|tau(k+1) − tau(k)| over the output "
        "samples (N·m): the chattering measure",
        f"chatter f, amplitude: the chattering peak of tau at or above "
        f"{CHATTER_MIN_HZ:g} Hz after t = {m.transient:g} s (Hz) and its amplitude (N·m), "
        f"from a Hann-windowed FFT up to the output Nyquist frequency: the largest value "
        f"over the half octave below it (so not the band's edge), at least "
        f"{100 * CHATTER_MIN_RATIO:g} % of the torque's RMS; – for none (a smooth torque). "
        f"metrics.json keeps the band's largest value (chatter_frequency, chatter_amplitude)",
        energy,
        f"sat: the share of the output samples after t = {m.transient:g} s at which the torque "
        f"is at the controller's torque_limit (%; – without a limit)",
    ]


def _cell(metric: str, value):
    """A record's value as a table shows it (fractions in percent)."""
    if value is not None and metric in PERCENT:
        return 100.0 * value
    return value


def warnings(scenario, runs) -> list[str]:
    """One line per run whose torque sits at its limit on more than
    `smcarm.simulation.result.SATURATION_WARNING` of the samples after the transient."""
    from smcarm.simulation.result import saturation_warnings
    return [line for run in runs
            for line in saturation_warnings(run.label, run.result, scenario.metrics.transient)]


def _records(run, transient: float | None = None) -> dict:
    """The run's records by (metric, joint, grid) as the tables show them: the chatter
    columns hold the chattering peak after ``transient`` s (`smcarm.Result.chatter`,
    NaN: none; default the run's scenario's), where the records keep the band's
    largest value."""
    out = {(r["metric"], r["joint"], r["grid"]): r["value"] for r in run.records()}
    chatter = getattr(run.result, "chatter", None)
    if ("chatter_frequency", 1, "dense") in out and chatter is not None:
        freq, amp = chatter(run.scenario.metrics.transient if transient is None else transient)
        for j in range(freq.size):
            out[("chatter_frequency", j + 1, "dense")] = float(freq[j])
            out[("chatter_amplitude", j + 1, "dense")] = float(amp[j])
    return out


# -- stdout -------------------------------------------------------------------------------

def results_text(scenario, runs) -> str:
    """The results table for the terminal: a header naming the columns, the joints and
    the units, then one row per controller and joint."""
    n = n_joints(runs)
    joints = "joint 1" if n == 1 else f"joints 1–{n}"
    head = [f"{scenario.name}: {len(runs)} run{'s' if len(runs) != 1 else ''} over "
            f"0–{scenario.t_final:g} s, {setting_text(runs[0].result.settings)}; "
            f"one row per controller and joint ({joints}):"]
    m = scenario.metrics
    from smcarm.metrics import CHATTER_MIN_HZ
    head.append("  IAE ∫|e| dt (rad·s), ISE ∫e² dt (rad²·s), max|e| after "
                f"{m.transient:g} s (rad), TV = total variation of tau Σ|Δtau| (N·m),")
    head.append(f"  chatter: the torque's chattering peak ≥ {CHATTER_MIN_HZ:g} Hz after "
                f"{m.transient:g} s (Hz) and its amplitude (N·m), – for none; sat: samples "
                f"after {m.transient:g} s at the torque limit (%)")
    names = ["controller", "joint", "status", "IAE", "ISE", f"max|e|>{m.transient:g}s", "TV",
             "chatter Hz", "chatter N·m", "sat %"]
    columns = TEXT_COLUMNS
    if scenario.motors is not None:
        head.append("  motors: energy ∫N kt i·dq dt at the joints (J), supply ∫V i dt (J), "
                    "copper ∫Ra i² dt (J)")
        names += ["energy J", "supply J", "copper J"]
        columns += ("energy", "supply_energy", "copper_loss")
    rows = []
    for run in runs:
        r = run.result
        status = r.status + (" (reused)" if run.reused else "")
        if not r.completed:
            rows.append([run.label, "–", status, r.message])
            continue
        rec = _records(run, m.transient)
        for j in range(1, n + 1):
            rows.append([run.label if j == 1 else "", str(j), status if j == 1 else "",
                         *(fmt(_cell(c, rec.get((c, j, "dense")))) for c in columns)])
        if not r.ok:  # lost tracking: the indices above, then why
            rows.append(["", "", "", r.message])
    full = [row for row in rows if len(row) == len(names)]
    width = [max([len(names[i])] + [len(row[i]) for row in full]) for i in range(len(names))]
    lines = head + ["  ".join(h.rjust(w) if i >= 3 else h.ljust(w)
                              for i, (h, w) in enumerate(zip(names, width)))]
    for row in rows:
        if len(row) < len(names):  # a failed run: its message
            lines.append("  ".join(x.ljust(w) for x, w in zip(row[:3], width)) + "  " + row[3])
        else:
            lines.append("  ".join(x.rjust(w) if i >= 3 else x.ljust(w)
                                   for i, (x, w) in enumerate(zip(row, width))))
    return "\n".join(lines + warnings(scenario, runs))


def setting_text(st: dict) -> str:
    if st.get("mode") == "sampled":
        out = f"sampled-data {st['rate']:g} Hz, {st['substeps']} {st['method']} step(s) per sample"
        return out + (f", output every {st['output_every']} samples"
                      if st.get("output_every", 1) != 1 else "")
    return (f"continuous DP5, rtol {st['rtol']:g}, atol {st['atol']:g}, output every "
            f"{st['output_dt']:g} s")


# -- figures --------------------------------------------------------------------------------

def figure_jobs(scenario, runs, folder: Path, saved: dict[str, Path], formats=("png",)):
    """The figures of a run or comparison: one per quantity (every controller in it, one
    panel per joint) and the fuzzy sets of the fuzzy controllers. ``saved``: label →
    the run's ``.npz`` (the workers load them); runs that failed are left out."""
    from smcarm.report.figures import (QUANTITIES, joint_figure_quantities, membership_data,
                                       specific_names)

    ok = [run for run in runs if run.result.completed]  # lost tracking shows how
    if not ok:
        return []
    results = {run.label: saved.get(run.label, run.result) for run in ok}
    n = n_joints(ok)
    names = specific_names(scenario.plant.joint_names)  # a run reused from disk may lack them
    named = {"names": list(names)} if names else {}
    jobs = []
    for q in joint_figure_quantities([run.result for run in ok]):
        spec = QUANTITIES[q]
        jobs.append(FigureJob(folder / spec.file, "joint_figure", results,
                              {"quantity": q, "title": _title(spec.title, n, scenario), **named},
                              tuple(formats), cost=len(ok) * n))
    bases = {}
    for run in ok:
        basis = getattr(scenario.controllers[run.label], "basis", None)
        if basis is not None:
            bases.setdefault(basis, []).append(run.label)
    for basis, labels in bases.items():
        stem = "membership_functions" if len(bases) == 1 else f"membership_functions_{labels[0]}"
        jobs.append(FigureJob(folder / stem, "membership_functions", None,
                              {"basis": membership_data(basis)}, tuple(formats), cost=1))
    from smcarm.report import lyapunov
    jobs += lyapunov.figure_jobs(scenario, ok, folder, saved, formats, names)
    if getattr(scenario, "plan", None) is not None:
        from smcarm.report import task
        jobs += task.figure_jobs(scenario, runs, folder, formats)
    return jobs


def _title(what: str, n: int, scenario) -> str:
    joints = "joint 1" if n == 1 else f"joints 1–{n}"
    return f"{what} — {scenario.name}, {joints}"


def figure_caption(stem: str) -> str:
    if stem in CAPTIONS:
        return CAPTIONS[stem] + ", one panel per joint."
    from smcarm.report.lyapunov import CAPTIONS as REACHING
    if stem in REACHING:
        return REACHING[stem]
    if stem.startswith("membership_functions"):
        return "Membership functions of the fuzzy friction approximator's sets."
    return stem


# -- the report -----------------------------------------------------------------------------

def build(scenario, runs, figures: dict[Path, list[Path]], root: Path, *, command: str,
          elapsed: float | None = None, notes=(), files=(), animation: Path | None = None
          ) -> Document:
    """The report of ``smcarm run`` / ``smcarm compare`` for ``scenario``."""
    n = n_joints(runs)
    doc = Document(f"smcarm {command}: {scenario.name}")
    when = f" in {elapsed:.1f} s of simulation" if elapsed is not None else ""
    doc.p(f"Generated by smcarm {__version__} (Python {platform.python_version()}){when}. "
          f"Scenario {scenario.name} (from {scenario.source}; the resolved scenario is "
          f"scenario.toml), {len(runs)} run{'s' if len(runs) != 1 else ''} over "
          f"0–{scenario.t_final:g} s, {n} joint{'s' if n != 1 else ''}, simulation setting "
          f"'{scenario.setting_name}'.")
    if scenario.description:
        doc.p(scenario.description)
    from smcarm.scenario import preset_names
    if scenario.name in preset_names() and scenario.name != "physical" or any(
            getattr(c, "quirks", ()) for c in scenario.controllers.values()):
        doc.p(f"Where this scenario follows the thesis or its published code, the thesis's "
              f"errata and what each preset does about them are in {DOCS_THESIS} "
              f"(The thesis and its errata).")
    for note in notes:
        doc.p(note)

    doc.h(1, "Runs")
    rows = []
    for run in runs:
        r, st = run.result, run.result.stats
        rows.append([run.label, run.controller, r.status + (" (reused)" if run.reused else ""),
                     setting_text(r.settings), st["steps"], st["evaluations"], r.message])
    doc.table(["label", "controller", "status", "solver", "steps", "evaluations", "message"],
              rows, "Each run's controller (registry name), status, solver and statistics")

    for line in warnings(scenario, runs):
        doc.p(line[0].upper() + line[1:])
    ok = [run for run in runs if run.result.completed]
    doc.h(1, "Results per joint")
    doc.p("One table per joint, one row per controller that completed (a run that lost "
          "tracking too: its status and message are in the table above). The columns:")
    doc.bullets(explain(scenario))
    if not ok:
        doc.p("No run completed, so there are no indices to show.")
    records = {run.label: _records(run, scenario.metrics.transient) for run in ok}
    columns = COLUMNS + (MOTOR_COLUMNS if scenario.motors is not None else ())
    for j in range(1, n + 1):
        doc.h(2, f"Joint {j}")
        table = [[run.label + ("" if run.result.ok else f" [{run.result.status}]"),
                  *(_cell(m, records[run.label].get((m, j, g))) for m, g, _, _ in columns)]
                 for run in ok]
        doc.table(["controller", *(f"{h} ({u})" for _, _, h, u in columns)], table,
                  f"Joint {j}: indices over 0–{scenario.t_final:g} s (dense: along the solution)")
    grid = f"{scenario.metrics.grid:g}"
    if ok and any(("IAE", 1, grid) in records[r.label] for r in ok):
        doc.p(f"On the thesis's {grid} s grid (trapezoidal rule, as the thesis computes "
              f"its tables) the indices are in metrics.json and metrics.csv under grid "
              f"\"{grid}\".")

    from smcarm.report import lyapunov
    lyapunov.add_section(doc, scenario, runs)

    if getattr(scenario, "plan", None) is not None:
        from smcarm.report import task
        task.add_section(doc, scenario, runs, figures, root)
        figures = {stem: paths for stem, paths in figures.items()
                   if not task.is_task_figure(Path(stem).name)}

    if animation is not None:
        doc.h(1, "Animation")
        doc.link(Path(animation).relative_to(root).as_posix(), "animation.html",
                 ": the runs in 3-D (the arm, the tool path and the reference tool path) with a "
                 "time slider and play/pause, one controller at a time; a page of its own that "
                 "needs no network.")
    if figures:
        doc.h(1, "Figures")
        for paths in figures.values():
            png = next((p for p in paths if p.suffix == ".png"), None)
            if png is not None:
                doc.figure(png.relative_to(root), f"{png.stem}: {figure_caption(png.stem)}")
    doc.h(1, "Files")
    doc.bullets(list(files) or [
        "metrics.json, metrics.csv: every index of every run and joint (records: scenario, "
        "controller, label, setting, joint, metric, grid, value)",
        "scenario.toml: the resolved scenario (every default filled in); smcarm run "
        "scenario.toml repeats the runs",
        "runs/LABEL.npz (+ LABEL.metrics.json): each run's trajectories, uncompressed NumPy "
        "arrays (numpy.load) with their run key; a rerun with the same --out reuses them",
        "figures/: one figure per quantity, every controller in it, one panel per joint"
        + ("; task_*: the task's figures" if getattr(scenario, "plan", None) is not None else "")]
        + (["animation.html: the runs in 3-D (--animate)"] if animation is not None else []))
    return doc


def records_csv(records) -> str:
    """Metric records (`smcarm.experiment.Run.records`) as ``metrics.csv``."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=RECORD_KEYS, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    w.writerows(records)
    return buf.getvalue()
