"""Figures: one panel per joint for any number of joints, the display reduction, the
thesis figures and the arm animation: content, labels, files."""

from __future__ import annotations

import dataclasses
import os
import re
import stat
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from matplotlib.figure import Figure
from PIL import Image

import smcarm
from smcarm.control.registry import THESIS_CONTROLLERS
from smcarm.report import animation as A
from smcarm.report import figures as F
from smcarm.thesis import figures as TF

PRESETS = {"smc": "table-5.4", "stsmc": "table-5.4", "afsmc": "table-5.4", "afstsmc": "table-5.3"}
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
UNITS = re.compile(r"\((s|rad|rad/s|N·m|–|m|V|A)\)$")


@pytest.fixture(scope="module")
def results(thesis_arm, thesis_friction):
    arm, friction = thesis_arm, thesis_friction
    settings = smcarm.Sampled(rate=10000, output_every=10)
    out = {name: smcarm.simulate(arm, smcarm.CONTROLLERS[name].preset(PRESETS[name]),
                                 friction=friction, settings=settings, t_final=2.0)
           for name in THESIS_CONTROLLERS}
    assert all(r.ok for r in out.values())
    return out


@pytest.fixture(scope="module")
def proposed(results):
    return results["afstsmc"]


def labelled_lines(ax):
    return [line for line in ax.get_lines() if not line.get_label().startswith("_")]


def check_axes(fig):
    """One axes; both axis labels end in a unit; legend lists exactly the labelled lines."""
    assert isinstance(fig, Figure)
    (ax,) = fig.axes
    assert UNITS.search(ax.get_xlabel()), ax.get_xlabel()
    assert UNITS.search(ax.get_ylabel()), ax.get_ylabel()
    assert ax.get_title()
    assert all(any(g.get_visible() for g in axis.get_gridlines()) for axis in (ax.xaxis, ax.yaxis))
    lines = labelled_lines(ax)
    assert lines
    legend = ax.get_legend()
    assert legend is not None
    assert [t.get_text() for t in legend.get_texts()] == [line.get_label() for line in lines]
    return ax


def no_temp_files(folder):
    return [p.name for p in folder.iterdir() if p.name.startswith(".") or p.suffix == ".tmp"]


# -- per-result figures ---------------------------------------------------------------------

#: function → the series it must draw, (reference or None, signal), for joint j (0-based).
SIGNALS = {
    F.position_tracking: lambda r, j: [r.qd[:, j], r.q[:, j]],
    F.position_error: lambda r, j: [r.e[:, j]],
    F.velocity_tracking: lambda r, j: [r.dqd[:, j], r.dq[:, j]],
    F.velocity_error: lambda r, j: [r.de[:, j]],
    F.control_input: lambda r, j: [r.tau[:, j]],
    F.friction_estimate: lambda r, j: [r.friction[:, j], r.fhat[:, j]],
    F.friction_estimation_error: lambda r, j: [r.friction_error[:, j]],
}
UNIT_OF = {F.position_tracking: "(rad)", F.position_error: "(rad)",
           F.velocity_tracking: "(rad/s)", F.velocity_error: "(rad/s)",
           F.control_input: "(N·m)", F.friction_estimate: "(N·m)",
           F.friction_estimation_error: "(N·m)"}


@pytest.mark.parametrize("joint", [1, 2])
@pytest.mark.parametrize("function", list(SIGNALS), ids=lambda f: f.__name__)
def test_single_result_figure_draws_its_signals(proposed, function, joint):
    fig = function(proposed, joint, reduce=False)  # every sample (default: for display)
    ax = check_axes(fig)
    assert ax.get_xlabel().endswith("(s)")
    assert ax.get_ylabel().endswith(UNIT_OF[function])
    assert f"link {joint}" in ax.get_title() and "AF-STSMC" in ax.get_title()
    lines = labelled_lines(ax)
    expected = SIGNALS[function](proposed, joint - 1)
    assert len(lines) == len(expected)
    for line, y in zip(lines, expected):
        np.testing.assert_array_equal(line.get_xdata(), proposed.t)
        np.testing.assert_array_equal(line.get_ydata(), y)
    assert ax.get_xlim() == (proposed.t[0], proposed.t[-1])
    # by default the same signals, reduced for display (`display_trace`)
    reduced = labelled_lines(function(proposed, joint).axes[0])
    for line, y in zip(reduced, expected):
        tx, ty = F.display_trace(proposed.t, y, F._bins(line.axes))
        np.testing.assert_array_equal(line.get_xdata(), tx)
        np.testing.assert_array_equal(line.get_ydata(), ty)


def test_chattering_signals_use_thin_lines(proposed):
    for function in (F.control_input, F.friction_estimate, F.friction_estimation_error):
        ax = function(proposed, 1).axes[0]
        assert all(0.5 <= line.get_linewidth() <= 0.8 for line in labelled_lines(ax))


def test_figure_size_and_draws_into_a_given_axes(proposed):
    fig = F.position_error(proposed, 1)
    assert tuple(fig.get_size_inches()) == pytest.approx(F.FIGSIZE)
    host = Figure()
    left, right = host.subplots(1, 2)
    assert F.position_tracking(proposed, 2, ax=right) is host
    assert not left.get_lines() and len(labelled_lines(right)) == 2


def test_bad_joint_is_refused(proposed, results):
    with pytest.raises(ValueError, match="joint must be 1 or 2, got 3"):
        F.position_tracking(proposed, 3)
    with pytest.raises(ValueError, match="quantity must be one of"):
        F.plot_joints(proposed, "nope")
    with pytest.raises(ValueError, match="joint must be 1 or 2"):
        F.compare_errors(results, 0)
    with pytest.raises(ValueError, match="at least one Result"):
        F.compare_tracking([], 1)


# -- membership functions (5.2) --------------------------------------------------------------

@pytest.mark.parametrize("basis", [smcarm.FuzzyBasis.text(), smcarm.FuzzyBasis.code()],
                         ids=["text", "code"])
def test_membership_curves_peak_at_their_centres(basis):
    fig = F.membership_functions(basis)
    ax = check_axes(fig)
    assert ax.get_xlabel().endswith("(rad/s)")
    lines = labelled_lines(ax)
    assert [line.get_label().split()[0] for line in lines] == ["NB", "NS", "ZO", "PS", "PB"]
    for line, centre in zip(lines, basis.centres):
        x, y = np.asarray(line.get_xdata()), np.asarray(line.get_ydata())
        assert y.max() == 1.0
        assert x[np.argmax(y)] == centre
        assert np.all((y >= 0) & (y <= 1))
    # The set names annotate each peak.
    assert [t.get_text() for t in ax.texts] == ["NB", "NS", "ZO", "PS", "PB"]
    width = "π/4" if basis.width == smcarm.FuzzyBasis.text().width else "π/24"
    assert width in ax.get_title()


def test_membership_on_a_given_grid():
    x = np.linspace(-1, 1, 11)
    line = labelled_lines(F.membership_functions(smcarm.FuzzyBasis.text(), x).axes[0])[2]
    np.testing.assert_array_equal(line.get_xdata(), np.union1d(x, smcarm.FuzzyBasis.text().centres))


# -- comparisons (5.18–5.21) ---------------------------------------------------------------

@pytest.mark.parametrize("joint", [1, 2])
@pytest.mark.parametrize("function", [F.compare_tracking, F.compare_errors],
                         ids=lambda f: f.__name__)
def test_compare_has_one_line_per_controller_and_the_reference(results, function, joint):
    ax = check_axes(function(results, joint))
    lines = labelled_lines(ax)
    assert len(lines) == len(results) + 1
    labels = [line.get_label() for line in lines]
    assert "reference" in labels[0]
    assert labels[1:] == ["SMC", "ST-SMC", "AF-SMC", "AF-STSMC"]
    assert f"link {joint}" in ax.get_title()
    for name in ("SMC", "ST-SMC", "AF-SMC", "AF-STSMC"):
        assert name in ax.get_title()
    for line, r in zip(lines[1:], results.values()):
        y = r.q if function is F.compare_tracking else r.e
        np.testing.assert_array_equal(line.get_ydata(), F.display_trace(
            r.t, y[:, joint - 1], F._bins(ax))[1])
    if function is F.compare_tracking:
        np.testing.assert_array_equal(lines[0].get_ydata(), F.display_trace(
            results["smc"].t, results["smc"].qd[:, joint - 1], F._bins(ax))[1])
    else:
        assert set(lines[0].get_ydata()) == {0.0}


def test_compare_accepts_a_sequence_and_label_overrides(results):
    ax = F.compare_tracking(list(results.values())[:2], 1, labels={"smc": "baseline"}).axes[0]
    assert [line.get_label() for line in labelled_lines(ax)][1:] == ["baseline", "ST-SMC"]


# -- the thesis figure list, names and files -------------------------------------------------

def test_thesis_figure_table():
    numbers = ["5.2"] + [f"5.{k}" for k in range(4, 22)]
    assert list(TF.THESIS_FIGURES) == numbers
    assert set(TF.THESIS_CAPTIONS) == set(numbers)
    for number, (_function, kwargs) in TF.THESIS_FIGURES.items():
        caption = TF.THESIS_CAPTIONS[number]
        if "joint" in kwargs:
            assert f"Link-{kwargs['joint']}" in caption
    assert TF.THESIS_FIGURES["5.6"] == (F.position_tracking, {"joint": 2})
    assert TF.THESIS_FIGURES["5.21"] == (F.compare_errors, {"joint": 2})


def test_thesis_figure_names():
    assert TF.thesis_figure_name("5.4") == "fig5.4_position_tracking_link1"
    assert TF.thesis_figure_name("5.2") == "fig5.2_membership_functions"
    assert TF.thesis_figure_name("5.10") == "fig5.10_velocity_tracking_link2"
    assert TF.thesis_figure_name("5.4", "position_tracking", 1) == "fig5.4_position_tracking_link1"
    with pytest.raises(ValueError, match="number must be one of the thesis figures"):
        TF.thesis_figure_name("5.3")


def test_thesis_figure_picks_the_proposed_controller(results):
    ax = TF.thesis_figure("5.12", results, reduce=False).axes[0]
    assert "AF-STSMC" in ax.get_title()
    np.testing.assert_array_equal(labelled_lines(ax)[0].get_ydata(), results["afstsmc"].tau[:, 0])
    ax = TF.thesis_figure("5.12", results["smc"]).axes[0]
    assert "SMC" in ax.get_title() and "AF-STSMC" not in ax.get_title()
    with pytest.raises(ValueError, match="must hold a 'afstsmc' result"):
        TF.thesis_figure("5.4", [results["smc"], results["stsmc"]])


def check_png(path):
    data = path.read_bytes()
    assert data.startswith(PNG_SIGNATURE)
    with Image.open(path) as im:
        im.verify()


def check_svg(path):
    root = ET.parse(path).getroot()
    assert root.tag.endswith("svg")
    assert len(list(root.iter())) > 10


@pytest.mark.slow
def test_save_thesis_figures_writes_every_figure(results, tmp_path):
    written = TF.save_thesis_figures(results, tmp_path / "figs", formats=("png", "svg"))
    assert list(written) == list(TF.THESIS_FIGURES)
    for number, paths in written.items():
        stem = TF.thesis_figure_name(number)
        assert [p.name for p in paths] == [f"{stem}.png", f"{stem}.svg"]
        for p in paths:
            assert p.stat().st_size > 1000
        check_png(paths[0])
        check_svg(paths[1])
    with Image.open(written["5.4"][0]) as im:
        assert im.size == (round(F.FIGSIZE[0] * F.DPI), round(F.FIGSIZE[1] * F.DPI))
    assert len(list((tmp_path / "figs").iterdir())) == 2 * len(TF.THESIS_FIGURES)
    assert no_temp_files(tmp_path / "figs") == []


def test_save_figure_keeps_dotted_stems_and_ordinary_permissions(proposed, tmp_path):
    paths = F.save_figure(F.position_error(proposed, 1), tmp_path / "fig5.5_x", formats=("svg",))
    assert paths == [tmp_path / "fig5.5_x.svg"]
    check_svg(paths[0])
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(paths[0].stat().st_mode) == 0o666 & ~umask


def test_failed_save_leaves_nothing(proposed, tmp_path):
    with pytest.raises(ValueError):
        F.save_figure(F.position_error(proposed, 1), tmp_path / "broken", formats=("nope",))
    assert list(tmp_path.iterdir()) == []


# -- animation --------------------------------------------------------------------------------

def test_gif_has_one_frame_per_tick(proposed, thesis_arm, tmp_path):
    path = A.animate(proposed, thesis_arm.lengths, tmp_path / "arm.gif", fps=25)
    assert path == tmp_path / "arm.gif"
    data = path.read_bytes()
    assert data.startswith(b"GIF8") and len(data) > 1000
    with Image.open(path) as im:
        assert im.n_frames == round(2.0 * 25) + 1
        assert im.info["duration"] == 40
        first = np.asarray(im.convert("RGB"))
        im.seek(im.n_frames - 1)
        last = np.asarray(im.convert("RGB"))
    assert np.any(first != last)  # the arm moved
    assert no_temp_files(tmp_path) == []


def test_gif_duration_and_arm_argument(proposed, thesis_arm, tmp_path):
    path = A.animate(proposed, thesis_arm, tmp_path / "short.gif", fps=10, duration=1.0)
    with Image.open(path) as im:
        assert im.n_frames == 11
    idx = A.frame_indices(proposed.t, 10, 1.0)
    assert idx[0] == 0 and idx[-1] == len(proposed.t) - 1
    np.testing.assert_allclose(proposed.t[idx], np.linspace(0, 2, 11), atol=1e-9)
    assert no_temp_files(tmp_path) == []


def test_animation_rejects_bad_lengths(proposed, tmp_path):
    with pytest.raises(ValueError, match="arm_lengths"):
        A.animate(proposed, (1.0, -0.8), tmp_path / "x.gif")
    assert list(tmp_path.iterdir()) == []


# -- display reduction ------------------------------------------------------------------------

def test_display_trace_keeps_each_columns_range_and_the_ends():
    rng = np.random.default_rng(0)
    t = np.linspace(0.0, 10.0, 20_001)
    y = np.sin(t) + np.where(rng.random(t.size) < 0.01, rng.normal(0, 5, t.size), 0.0)
    bins = 700
    tr, yr = F.display_trace(t, y, bins)
    assert tr.size <= 2 * bins + 4 and tr.size < t.size / 10
    assert (tr[0], yr[0], tr[-1], yr[-1]) == (t[0], y[0], t[-1], y[-1])
    assert np.all(np.diff(tr) > 0)  # in time order, samples of the original
    idx = np.searchsorted(t, tr)
    np.testing.assert_array_equal(y[idx], yr)
    # every run of samples, the last one too, keeps its minimum and maximum: the
    # drawn envelope is the same
    k = -(-t.size // bins)
    for b in list(range(0, bins, 37)) + [t.size // k]:
        sel = (idx >= b * k) & (idx < (b + 1) * k)
        run = y[b * k:(b + 1) * k]
        assert yr[sel].min() == run.min() and yr[sel].max() == run.max()
    assert yr.min() == y.min() and yr.max() == y.max()
    # and no stretch longer than two runs is drawn as one straight segment
    assert np.diff(idx).max() <= 2 * k


@pytest.mark.parametrize("samples", [10_001, 20_001, 9_999])
def test_display_trace_draws_the_end_of_a_trace(samples):
    """A chattering trace stays a band to its last sample: the samples that do not fill
    a whole run are not reduced to two points (a straight line across the end)."""
    t = np.linspace(0.0, 10.0, samples)
    y = np.where(np.arange(samples) % 2, 1.0, -1.0)
    tr, yr = F.display_trace(t, y, 600)
    late = tr > 9.5
    assert late.sum() > 20 and set(yr[late]) == {-1.0, 1.0}


def test_display_trace_leaves_short_traces_alone():
    t = np.linspace(0, 1, 100)
    tr, yr = F.display_trace(t, t ** 2, 700)
    assert tr is t or np.array_equal(tr, t)
    np.testing.assert_array_equal(yr, t ** 2)


# -- one panel per joint ------------------------------------------------------------------------

def fake_result(n_joints: int, controller="afstsmc", samples=3001, ok=True):
    """A result of ``n_joints`` joints with known signals (the figures read nothing else)."""
    t = np.linspace(0.0, 3.0, samples)
    k = np.arange(1, n_joints + 1)
    q = np.sin(t[:, None] * k) * 0.1
    z = np.zeros_like(q)
    return smcarm.Result(controller=controller, t=t, q=q, dq=np.cos(t[:, None] * k),
                         qd=q + 0.01, dqd=z, tau=np.sign(np.sin(400 * t))[:, None] * k,
                         fhat=q * 2, friction=q * 3, s=q - 0.5, integrals=np.zeros((samples, 1)),
                         controller_state=np.empty((samples, 0)), state_labels=(),
                         status="ok" if ok else "diverged", message="", stats={}, settings={},
                         voltage=q * 100, current=q * 10)


@pytest.mark.parametrize("n", [1, 2, 6, 7])
def test_joint_figure_has_one_labelled_panel_per_joint(n):
    results = {"afstsmc": fake_result(n), "smc": fake_result(n, "smc")}
    fig = F.joint_figure(results, "tracking")
    axes = fig.axes
    assert len(axes) == n
    rows, cols = F.joint_grid(n)
    assert cols == (1 if n <= 3 else 2) and rows * cols >= n > (rows - 1) * cols
    for j, ax in enumerate(axes, 1):
        assert ax.get_ylabel() == f"q{F.subscript(j)} (rad)"
        lines = labelled_lines(ax)
        assert [line.get_label() for line in lines] == ["reference", "AF-STSMC", "SMC"]
        assert all(line.get_xdata().size < 3001 for line in lines)  # reduced for display
    # the time axis is shared and labelled under the last panel of each column
    assert sum(1 for ax in axes if ax.get_xlabel() == "time t (s)") == min(cols, n)
    assert n == 1 or all(ax.get_shared_x_axes().joined(axes[0], ax) for ax in axes[1:])
    (legend,) = fig.legends
    assert [t.get_text() for t in legend.get_texts()] == ["reference", "AF-STSMC", "SMC"]
    # a 7-joint figure stays readable: panels at least 1.5 in tall, 4 in wide
    w, h = fig.get_size_inches()
    for ax in axes:
        box = ax.get_position()
        assert box.height * h >= 1.5 and box.width * w >= 4.0


@pytest.mark.parametrize("quantity", list(F.QUANTITIES))
def test_every_quantity_draws_its_signal_for_every_joint(quantity):
    n = 3
    r = fake_result(n)
    spec = F.QUANTITIES[quantity]
    axes = F.plot_joints(r, quantity, reduce=False)
    assert len(axes) == n
    for j, ax in enumerate(axes):
        assert UNITS.search(ax.get_ylabel()) and ax.get_ylabel().endswith(f"({spec.unit})")
        (own,) = [line for line in labelled_lines(ax) if line.get_label() == "AF-STSMC"]
        np.testing.assert_array_equal(own.get_ydata(), getattr(r, spec.signal)[:, j])


def test_friction_figure_only_for_controllers_that_estimate_it():
    estimating, plain = fake_result(2), fake_result(2, "smc")
    plain = dataclasses.replace(plain, fhat=np.zeros_like(plain.fhat))
    assert F.joint_figure_quantities([plain]) == [q for q in F.REPORT_QUANTITIES
                                                  if q != "friction_estimate"]
    assert F.joint_figure_quantities([plain], list(F.QUANTITIES)) == [
        q for q in F.QUANTITIES if q != "friction_estimate"]
    assert "friction_estimate" in F.joint_figure_quantities([plain, estimating])
    ax = F.plot_joints({"a": estimating, "b": plain}, "friction_estimate")[0]
    assert [line.get_label() for line in labelled_lines(ax)] == ["AF-STSMC (a)"]


def test_plot_delegates_and_accepts_axes():
    r = fake_result(2)
    axes = smcarm.plot(r)
    assert len(axes) == 2 and axes[0].get_ylabel() == "q₁ (rad)"
    host = Figure()
    mine = host.subplots(1, 2)
    got = smcarm.plot(r, "torque", ax=mine)
    assert list(got) == list(mine) and got[1].get_ylabel() == "τ₂ (N·m)"
    with pytest.raises(ValueError, match="one axes per joint"):
        smcarm.plot(r, "error", ax=[mine[0]])


def test_plot_is_a_pyplot_figure(tmp_path):
    """smcarm.plot(r) then plt.savefig saves what was drawn (pyplot tracks the figure), as a
    notebook cell shows it."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    r = fake_result(2)
    axes = smcarm.plot(r, "error")
    assert plt.gcf() is axes[0].figure
    path = tmp_path / "error.png"
    plt.savefig(path)
    plt.close("all")
    from matplotlib.image import imread
    image = imread(path)
    assert image.shape[0] > 300 and image[..., :3].std() > 0.05  # drawn, not blank


def test_failed_run_is_labelled_with_its_status():
    ax = F.plot_joints({"smc": fake_result(2, "smc", ok=False)}, "error")[0]
    assert [line.get_label() for line in labelled_lines(ax)] == ["SMC [diverged]"]


def test_two_labels_of_one_controller_get_two_colours():
    results = {"afstsmc": fake_result(2), "afstsmc-retuned": fake_result(2), "smc": fake_result(2, "smc")}
    lines = labelled_lines(F.plot_joints(results, "error")[0])
    colours = [line.get_color() for line in lines]
    assert len(set(colours)) == 3
    assert colours[0] == F.controller_colour("afstsmc") and colours[2] == F.controller_colour("smc")


# -- display labels and joint names ---------------------------------------------------------

@pytest.mark.parametrize("label, controller, shown", [
    ("ctc", "ctc", "CTC"), ("afstsmc", "afstsmc", "AF-STSMC"), ("pd", "pid", "PID (pd)"),
    ("afstsmc-retuned", "afstsmc", "AF-STSMC-retuned"), ("smc_fast", "smc", "SMC_fast"),
    ("baseline", "smc", "SMC (baseline)"), ("smcx", "smc", "SMC (smcx)"),
    ("mine", "mine", "MINE"), ("stsmc", None, "ST-SMC"), ("other", None, "other")])
def test_display_label_is_one_rule_for_every_label(label, controller, shown):
    assert F.display_label(label, controller) == shown


def test_legend_names_every_controller_the_same_way():
    """The panda preset's labels: registry names (ctc) and a label of its own (pd, a PID)."""
    results = {"ctc": fake_result(2, "ctc"), "pd": fake_result(2, "pid"),
               "afstsmc-retuned": fake_result(2)}
    fig = F.joint_figure(results, "error")
    (legend,) = fig.legends
    assert [t.get_text() for t in legend.get_texts()] == ["CTC", "PID (pd)", "AF-STSMC-retuned"]


def test_panels_are_titled_with_the_arm_joint_names():
    names = ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint")
    r = dataclasses.replace(fake_result(3), joint_names=names)
    fig = F.joint_figure({"afstsmc": r}, "tracking")
    assert [ax.get_title(loc="left") for ax in fig.axes] == list(names)
    assert [ax.get_ylabel() for ax in fig.axes] == [f"q{F.subscript(j)} (rad)" for j in (1, 2, 3)]
    # the titles take room of their own: no panel title overlaps the panel above it
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    renderer = canvas.get_renderer()
    for upper, lower in zip(fig.axes, fig.axes[1:]):  # the title is in the panel's tight box
        assert lower.get_tightbbox(renderer).y1 < upper.get_window_extent(renderer).y0
    # names given win; generic names (a planar arm's joint1, joint2, ...) draw no titles
    axes = F.plot_joints(r, "error", names=["a", "b", "c"])
    assert [ax.get_title(loc="left") for ax in axes] == ["a", "b", "c"]
    planar = dataclasses.replace(fake_result(2), joint_names=("joint1", "joint2"))
    assert [ax.get_title(loc="left") for ax in F.joint_figure(planar).axes] == ["", ""]
    with pytest.raises(ValueError, match="one name per joint"):
        F.plot_joints(r, "error", names=["a", "b"])


def test_a_figure_job_carries_the_scenario_joint_names(tmp_path):
    """A run reused from an older file has no names; the job takes the scenario's."""
    from smcarm.report.run_report import figure_jobs
    from smcarm.scenario import load

    sc = load("panda")

    class Run:
        label, result = "ctc", fake_result(7, "ctc")

    (job, *_) = figure_jobs(sc, [Run()], tmp_path, {})
    assert job.kwargs["names"] == list(sc.plant.joint_names)
    assert F.joint_figure({"ctc": Run.result}, **job.kwargs).axes[0].get_title(loc="left") \
        == sc.plant.joint_names[0]
