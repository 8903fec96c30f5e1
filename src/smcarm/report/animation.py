"""A GIF of the arm following its reference, drawn from a `Result`.

The links are drawn from q (solid), the reference pose from q_d (faint, dashed), and
the end effector leaves a trace. Positions come from the model's forward-kinematics
kernel (`smcarm.model.kinematics.fk_kernel`, thesis 3.12–3.13), so the equation lives
in one place. Frames are grabbed by matplotlib's `PillowWriter` from one figure whose
artists are updated in place (``set_data``): the static background (axes, grid,
legend) is rendered once and each frame only blits the moving artists onto it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.animation import PillowWriter
from PIL import Image
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from smcarm import _checks as v
from smcarm.model.kinematics import fk_kernel
from smcarm.report.figures import atomic_target, controller_colour, controller_label


class _BlitPillowWriter(PillowWriter):
    """`PillowWriter` that grabs the canvas as last blitted instead of re-rendering
    the whole figure through ``savefig`` for every frame (about 20× faster)."""

    def grab_frame(self, **savefig_kwargs):
        canvas = self.fig.canvas
        size = canvas.get_width_height(physical=True)
        frame = Image.frombuffer("RGBA", size, canvas.buffer_rgba(), "raw", "RGBA", 0, 1)
        self._frames.append(frame.convert("RGB"))

    def finish(self):
        # One palette for all frames, taken from the last (which shows every colour:
        # arm, reference, the full trace), mapped without dithering: an adaptive
        # quantisation of every frame would take most of the time.
        palette = self._frames[-1].quantize(colors=255, method=Image.Quantize.MEDIANCUT)
        frames = [f.quantize(palette=palette, dither=Image.Dither.NONE) for f in self._frames]
        frames[0].save(self.outfile, format="GIF", save_all=True, append_images=frames[1:],
                       duration=int(round(1000 / self.fps)), loop=0)


def frame_indices(t, fps: float, duration: float | None = None) -> np.ndarray:
    """Sample indices shown in the GIF.

    The GIF plays for ``duration`` seconds (default: the run's length, real time) at
    ``fps`` frames per second: ``round(duration * fps) + 1`` frames at evenly spaced
    times from ``t[0]`` to ``t[-1]`` (both shown), each the nearest output sample.
    """
    t = np.asarray(t, dtype=float)
    fps = v.positive("fps", fps)
    span = float(t[-1] - t[0]) if t.size else 0.0
    play = span if duration is None else v.positive("duration", duration)
    n = max(int(round(play * fps)), 1) + 1
    times = np.linspace(t[0], t[-1], n)
    idx = np.clip(np.searchsorted(t, times), 0, t.size - 1)
    prev = np.clip(idx - 1, 0, t.size - 1)
    return np.where(np.abs(t[prev] - times) < np.abs(t[idx] - times), prev, idx)


def _points(lengths, q) -> tuple[np.ndarray, np.ndarray]:
    """Elbow and tip positions (N, 2) for joint angles q (N, 2)."""
    l1, l2 = lengths
    elbow = np.array([fk_kernel(l1, 0.0, a, b)[:2] for a, b in q])
    tip = np.array([fk_kernel(l1, l2, a, b)[:2] for a, b in q])
    return elbow.reshape(-1, 2), tip.reshape(-1, 2)


def animate(result, arm_lengths, path, fps: float = 25, duration: float | None = None, *,
            dpi: int = 80, size: float = 4.8) -> Path:
    """Write a GIF of ``result`` to ``path`` (atomically) and return the path.

    Parameters
    ----------
    result : Result
        A run; its ``t``, ``q`` and ``qd`` are used.
    arm_lengths : (l1, l2) or Arm
        Link lengths in m (an `Arm` gives its ``lengths``).
    fps : float
        Frames per second of the GIF.
    duration : float, optional
        Playing time in s; default the run's length (real time). See `frame_indices`.
    dpi, size : int, float
        Resolution and side of the square figure (inches).
    """
    lengths = v.pair("arm_lengths", getattr(arm_lengths, "lengths", arm_lengths), v.positive)
    path = Path(path)
    idx = frame_indices(result.t, fps, duration)
    t = result.t
    elbow, tip = _points(lengths, result.q[idx])
    elbow_d, tip_d = _points(lengths, result.qd[idx])
    # The trace runs through every output sample up to the frame, not just frame times.
    trace = _points(lengths, result.q[: idx[-1] + 1])[1]

    reach = 1.1 * (lengths[0] + lengths[1])
    fig = Figure(figsize=(size, size), dpi=dpi, layout="constrained")
    FigureCanvasAgg(fig)  # an Agg canvas of its own: no pyplot, no GUI
    ax = fig.add_subplot()
    ax.set_xlim(-reach, reach)
    ax.set_ylim(-reach, reach)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    label = controller_label(result.controller)
    ax.set_title(f"Two-link arm — {label}")
    ax.grid(True, linewidth=0.4, alpha=0.6)
    ax.plot([0.0], [0.0], "ks", markersize=6)
    colour = controller_colour(result.controller, "C0")
    (ref_line,) = ax.plot([], [], "o--", color="0.25", alpha=0.6, linewidth=1.5, markersize=3,
                          label="reference pose ($q_d$)", animated=True)
    (trace_line,) = ax.plot([], [], "-", color=colour, alpha=0.5, linewidth=0.8,
                            label="end-effector trace", animated=True)
    (arm_line,) = ax.plot([], [], "o-", color=colour, linewidth=3.0, markersize=6,
                          label=f"arm ($q$), {label}", animated=True)
    clock = ax.text(0.02, 0.97, "", transform=ax.transAxes, va="top", family="monospace",
                    animated=True)
    ax.legend(loc="lower right", fontsize="small")
    moving = (trace_line, arm_line, ref_line, clock)  # the faint reference on top
    canvas = fig.canvas
    canvas.draw()  # lays out and renders everything but the moving artists, once
    fig.set_layout_engine("none")
    background = canvas.copy_from_bbox(fig.bbox)

    writer = _BlitPillowWriter(fps=fps)
    with atomic_target(path) as tmp:
        with writer.saving(fig, tmp, dpi):
            for k, i in enumerate(idx):
                arm_line.set_data([0.0, elbow[k, 0], tip[k, 0]], [0.0, elbow[k, 1], tip[k, 1]])
                ref_line.set_data([0.0, elbow_d[k, 0], tip_d[k, 0]],
                                  [0.0, elbow_d[k, 1], tip_d[k, 1]])
                trace_line.set_data(trace[: i + 1, 0], trace[: i + 1, 1])
                clock.set_text(f"t = {t[i]:5.2f} s")
                canvas.restore_region(background)
                for artist in moving:
                    ax.draw_artist(artist)
                writer.grab_frame()
    return path
