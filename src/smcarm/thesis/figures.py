"""The thesis's Chapter 5 figure set: which of the core's plots draws each figure, its
caption, its file name.

Figure numbers follow the thesis's captions (5.4 position tracking of link 1, 5.5 its
error, 5.6 position tracking of link 2, …); `THESIS_FIGURES` maps each number, as a
string ("5.10" must not collapse into 5.1), to the plot function of
`smcarm.report.figures` and the keyword arguments that draw it, and `thesis_figure` /
`save_thesis_figures` draw them all. The reproduction report draws them through
`smcarm.report.writer` as ``"smcarm.thesis.figures:thesis_figure"``.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING

from smcarm.report.figures import (DPI, compare_errors, compare_tracking, control_input,
                                   friction_estimate, friction_estimation_error,
                                   membership_functions, position_error, position_tracking,
                                   save_figure, velocity_error, velocity_tracking)

if TYPE_CHECKING:  # matplotlib is imported where a figure is made, not on import
    from matplotlib.figure import Figure

    from smcarm.control.fuzzy import FuzzyBasis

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
    if joint is not None and (isinstance(joint, bool) or joint not in (1, 2)):
        raise ValueError(f"joint must be 1 or 2 (the thesis's two links), got {joint!r}")
    return f"fig{number}_{slug}" + ("" if joint is None else f"_link{int(joint)}")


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
    if hasattr(results, "controller"):
        items = [results]
    else:
        items = list(results.values()) if isinstance(results, Mapping) else list(results)
    if function in _COMPARE:
        return function(items, **kw)
    chosen = [r for r in items if r.controller == proposed]
    if not chosen and len(items) == 1:
        chosen = items
    if not chosen:
        raise ValueError(f"results must hold a {proposed!r} result for figure {number}, got "
                         f"{', '.join(r.controller for r in items)}")
    return function(chosen[0], **kw)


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
