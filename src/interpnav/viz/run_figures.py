"""Figures of one run: paths (paper Figs. 4, 5a, 6), distances (Fig. 5c), the decision timeline
(Fig. 5b), the trees of one decision (Figs. 7, 8) and the candidate commands one decision judged
(chosen, rejected by whose local tree or by the clearance check, and why).

Each function draws from a :class:`~interpnav.viz.run_view.RunView`, writes one PNG and returns
the written path together with the data it drew.
"""

from __future__ import annotations

import itertools
import math
import textwrap
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from interpnav.monitor.monitor import COUNTERFACTUALS_NOT_COMPUTED
from interpnav.types import ROBOT_ATTRIBUTES, FloatArray, IntArray, InterpnavError, LaneFrame
from interpnav.viz.common import (
    VizError,
    draw_obstacles,
    new_figure,
    obstacle_points,
    save_figure,
)
from interpnav.viz.run_view import DecisionView, RunView
from interpnav.viz.trees import TreeDrawing, TreeView, plot_tree

__all__ = [
    "CandidateCell",
    "CandidatesFigure",
    "DistanceFigure",
    "PathsFigure",
    "TimelineFigure",
    "candidate_cells",
    "plot_candidates",
    "plot_correction_tree",
    "plot_distances",
    "plot_paths",
    "plot_prediction_tree",
    "plot_timeline",
    "timeline_data",
]

ROBOT_COLOUR = "#1f4fbf"
GHOST_COLOUR = "#f2b705"
#: People: red and magenta first, as in the paper, then colours distinct from the robot's blue
#: and the ghost's yellow (12 before they repeat).
HUMAN_COLOURS = (
    "#d62728",
    "#c2185b",
    "#8c564b",
    "#ff7f0e",
    "#9467bd",
    "#7f7f7f",
    "#17becf",
    "#2ca02c",
    "#e377c2",
    "#6b3d9a",
    "#b15928",
    "#000000",
)
HIGHLIGHT_COLOUR = "#ffd400"
#: Markers drawn along each path (every k-th row so that about this many show).
_MARKERS_PER_PATH = 40
#: Opacity of the first and of the last marker of a path (markers fade as time increases).
_ALPHA_START, _ALPHA_END = 1.0, 0.15
#: A correction bar gets its target written in it when the text fits: width of one 7 pt
#: character and of the timeline's time axis, inches.
_TIMELINE_CHAR_WIDTH_IN = 7 * 0.6 / 72
_TIMELINE_AXES_WIDTH_IN = 5.6
#: Height of the scene in the paths figure and width kept for its legend, inches.
_PATHS_PLOT_HEIGHT_IN = 5.0
_LEGEND_WIDTH_IN = 2.4


def human_colour(index: int) -> str:
    """Colour of the ``index``-th person (red first, as in the paper, then magenta...)."""
    return HUMAN_COLOURS[index % len(HUMAN_COLOURS)]


@dataclass(frozen=True, eq=False)
class PathsFigure:
    """The paths figure and what it shows.

    Parameters
    ----------
    path : Path
        The PNG written.
    robot_xy : array of shape (T, 2)
        Robot path, m.
    ghost_xy : array of shape (T, 2)
        Ghost positions, m (NaN where none).
    human_xy, intended_xy : arrays of shape (T, H, 2)
        Actual and intended paths, m.
    marker_rows : int array of shape (k,)
        Rows at which markers are drawn; ``marker_alpha`` (shape (k,)) their opacity.
    marker_alpha : array of shape (k,)
    prediction_step : int or None
        Step of the first interfering prediction (highlighted), None when there is none.
    prediction_point : array of shape (2,) or None
        Where the robot (or the ghost it was asked with) was at that step, m.
    prediction_human_xy : array of shape (n, 2) or None
        Where the people predicted interfering were at that step, m.
    obstacles : tuple of arrays of shape (k_i, 2)
        The obstacles drawn, m (empty in open space).
    hidden_xy : array of shape (m, 2)
        The hidden places that held the robot's speed (``dt-rh``'s passive-safety limit), one
        per decision that recorded one, m (empty when none did).
    """

    path: Path
    robot_xy: FloatArray
    ghost_xy: FloatArray
    human_xy: FloatArray
    intended_xy: FloatArray
    marker_rows: IntArray
    marker_alpha: FloatArray
    prediction_step: int | None
    prediction_point: FloatArray | None
    prediction_human_xy: FloatArray | None
    obstacles: tuple[FloatArray, ...] = ()
    hidden_xy: FloatArray = field(default_factory=lambda: np.zeros((0, 2)))


def _hidden_places(run: RunView) -> FloatArray:
    """The hidden place of every decision whose passive-safety limit dropped candidates."""
    points = [
        record.passive_safety["point"]
        for record in run.decisions
        if record.passive_safety is not None and record.passive_safety.get("point") is not None
    ]
    return np.array(points, dtype=np.float64).reshape(-1, 2)


def _marker_rows(n_rows: int) -> tuple[IntArray, FloatArray]:
    stride = max(1, math.ceil(n_rows / _MARKERS_PER_PATH))
    rows = np.arange(0, n_rows, stride, dtype=np.int64)
    fraction = rows / max(n_rows - 1, 1)
    return rows, _ALPHA_START + (_ALPHA_END - _ALPHA_START) * fraction


def _faded(colour: str, alpha: FloatArray) -> FloatArray:
    from matplotlib.colors import to_rgba

    rgba = np.tile(np.asarray(to_rgba(colour)), (alpha.shape[0], 1))
    rgba[:, 3] = alpha
    return rgba


def _lane_segments(run: RunView, span: tuple[float, float]) -> list[FloatArray]:
    """World-frame end points of every lane line, over ``span`` along the start-goal line."""
    if run.goal is None:
        return []
    try:
        frame = LaneFrame.from_start_goal(run.start, run.goal)
    except InterpnavError:  # a start on the goal has no lanes to draw
        return []
    return [frame.to_world(np.array([[span[0], lane], [span[1], lane]])) for lane in run.lanes]


def plot_paths(run: RunView, path: str | Path, *, title: str = "") -> PathsFigure:
    """Robot, ghost, the people's actual and intended paths, the goal, the lanes, and the point
    of the first interfering prediction; in a map the obstacles, filled grey under the paths
    (the limits then hold the whole map).

    Parameters
    ----------
    run : RunView
    path : str or Path
        PNG to write.
    title : str
        Figure title; by default names the run directory.

    Returns
    -------
    PathsFigure
    """
    n_rows = run.robot_xy.shape[0]
    rows, alpha = _marker_rows(n_rows)
    all_points = [run.robot_xy, run.human_xy.reshape(-1, 2), run.intended_xy.reshape(-1, 2)]
    if run.goal is not None:
        all_points.append(run.goal[None, :])
    all_points.append(obstacle_points(run.obstacles))  # the whole map shows (none in open space)
    finite = np.concatenate([p[np.all(np.isfinite(p), axis=1)] for p in all_points])
    low, high = finite.min(axis=0) - 0.5, finite.max(axis=0) + 0.5
    # The axes keep equal scales, so the figure takes the scene's aspect (within limits) and
    # the legend gets its own column instead of leaving a blank band beside a tall scene.
    aspect = float((high[0] - low[0]) / max(high[1] - low[1], 1e-9))
    plot_height_in = _PATHS_PLOT_HEIGHT_IN
    plot_width_in = min(max(plot_height_in * aspect, 3.5), 10.0)
    figure = new_figure(plot_width_in + _LEGEND_WIDTH_IN, plot_height_in + 1.0)
    axes = figure.add_axes(
        (
            0.8 / (plot_width_in + _LEGEND_WIDTH_IN),
            0.6 / (plot_height_in + 1.0),
            (plot_width_in - 0.9) / (plot_width_in + _LEGEND_WIDTH_IN),
            (plot_height_in - 0.1) / (plot_height_in + 1.0),
        )
    )
    draw_obstacles(axes, run.obstacles)
    if run.goal is not None:
        length = float(np.hypot(*(run.goal - run.start)))
        for segment in _lane_segments(run, (-1.0, length + 1.0)):
            axes.plot(segment[:, 0], segment[:, 1], color="#b0b0b0", linestyle=":", lw=1.0)
        axes.plot([], [], color="#b0b0b0", linestyle=":", lw=1.0, label="lanes")
        axes.plot(
            *run.goal,
            marker="*",
            markersize=16,
            color=ROBOT_COLOUR,
            mec="black",
            ls="none",
            label="robot goal",
            zorder=5,
        )
    axes.plot(run.robot_xy[:, 0], run.robot_xy[:, 1], color=ROBOT_COLOUR, lw=1.2, zorder=3)
    axes.scatter(
        run.robot_xy[rows, 0],
        run.robot_xy[rows, 1],
        s=28,
        c=_faded(ROBOT_COLOUR, alpha),
        edgecolors="none",
        zorder=4,
    )
    # Legend entries are drawn at full opacity (the first marker of a late person is faint).
    axes.plot([], [], color=ROBOT_COLOUR, marker="o", ms=5, lw=1.2, label="robot")
    ghost_rows = np.flatnonzero(np.all(np.isfinite(run.ghost_xy), axis=1))
    if ghost_rows.size:
        shown = ghost_rows[:: max(1, math.ceil(ghost_rows.size / _MARKERS_PER_PATH))]
        axes.scatter(
            run.ghost_xy[shown, 0],
            run.ghost_xy[shown, 1],
            s=30,
            marker="D",
            c=_faded(GHOST_COLOUR, np.interp(shown, [0, max(n_rows - 1, 1)], [1.0, 0.3])),
            edgecolors="#8a6d00",
            linewidths=0.5,
            zorder=4,
        )
        axes.plot([], [], color=GHOST_COLOUR, marker="D", mec="#8a6d00", ls="none", label="ghost")
    for j, human_id in enumerate(run.human_ids):
        colour = human_colour(j)
        actual = run.human_xy[:, j]
        intended = run.intended_xy[:, j]
        axes.plot(intended[:, 0], intended[:, 1], color=colour, lw=1.0, ls="--", alpha=0.7)
        axes.plot(actual[:, 0], actual[:, 1], color=colour, lw=1.2, zorder=3)
        present = rows[np.all(np.isfinite(actual[rows]), axis=1)]
        axes.scatter(
            actual[present, 0],
            actual[present, 1],
            s=24,
            marker="o",
            c=_faded(colour, alpha[np.searchsorted(rows, present)]),
            edgecolors="none",
            zorder=4,
        )
        axes.plot([], [], color=colour, marker="o", ms=5, lw=1.2, label=f"human {human_id}")
    axes.plot([], [], color="#505050", ls="--", lw=1.0, label="intended paths")
    hidden = _hidden_places(run)
    if len(hidden):
        axes.scatter(
            hidden[:, 0],
            hidden[:, 1],
            s=14,
            marker="x",
            c="#6a3d9a",
            linewidths=0.8,
            alpha=0.6,
            zorder=5,
            label="hidden space that held the speed",
        )
    first = run.first_interfering_decision()
    point: FloatArray | None = None
    human_points: FloatArray | None = None
    if first is not None:
        row = run.row_of_step(first.step)
        state = first.query_state
        point = (
            np.array([state["x"], state["y"]])
            if "x" in state and "y" in state
            else run.robot_xy[row].copy()
        )
        # Tracks (a non-ideal sensor) are not people: only the prediction's point is drawn.
        columns = (
            []
            if run.tracked
            else [int(np.searchsorted(run.human_ids, h)) for h in first.flagged_ids]
        )
        human_points = run.human_xy[row, columns].reshape(-1, 2)
        axes.scatter(
            [point[0]],
            [point[1]],
            s=220,
            c=HIGHLIGHT_COLOUR,
            edgecolors="black",
            linewidths=1.2,
            zorder=6,
            label=f"interfering prediction (t = {first.time_s:.1f} s)",
        )
        axes.scatter(
            human_points[:, 0],
            human_points[:, 1],
            s=220,
            facecolors="none",
            edgecolors=HIGHLIGHT_COLOUR,
            linewidths=2.5,
            zorder=6,
        )
    axes.set_xlim(low[0], high[0])
    axes.set_ylim(low[1], high[1])
    axes.set_aspect("equal", adjustable="box")
    axes.set_xlabel("x (m)")
    axes.set_ylabel("y (m)")
    axes.grid(True, lw=0.3, alpha=0.5)
    axes.set_title(title or f"Paths — {run.run_dir.name}")
    axes.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8, framealpha=0.9)
    written = save_figure(figure, path)
    return PathsFigure(
        path=written,
        robot_xy=run.robot_xy,
        ghost_xy=run.ghost_xy,
        human_xy=run.human_xy,
        intended_xy=run.intended_xy,
        marker_rows=rows,
        marker_alpha=alpha,
        prediction_step=first.step if first is not None else None,
        prediction_point=point,
        prediction_human_xy=human_points,
        obstacles=run.obstacles,
        hidden_xy=hidden,
    )


@dataclass(frozen=True, eq=False)
class DistanceFigure:
    """The distance figure and what it shows.

    Parameters
    ----------
    path : Path
        The PNG written.
    times : array of shape (T,)
        Times, s.
    human_ids : int array of shape (H,)
    distances : array of shape (H, T)
        Robot-human centre distance, m; NaN while a person is absent.
    delta_th_m : float
        The threshold drawn, m.
    minimum_m : float
        Smallest distance drawn, m (NaN when no one was present).
    """

    path: Path
    times: FloatArray
    human_ids: IntArray
    distances: FloatArray
    delta_th_m: float
    minimum_m: float


def plot_distances(run: RunView, path: str | Path, *, title: str = "") -> DistanceFigure:
    """Distance from the robot to every person over time, with ``delta_th`` (paper Fig. 5c).

    Parameters
    ----------
    run : RunView
    path : str or Path
        PNG to write.
    title : str
        Figure title.

    Returns
    -------
    DistanceFigure
    """
    distances = run.distances()
    figure = new_figure(7.0, 3.8)
    axes = figure.add_subplot(1, 1, 1)
    for j, human_id in enumerate(run.human_ids):
        axes.plot(run.times, distances[j], color=human_colour(j), lw=1.5, label=f"human {human_id}")
    axes.axhline(
        run.delta_th_m,
        color="black",
        ls="--",
        lw=1.2,
        label=rf"$\delta_{{th}}$ = {run.delta_th_m:g} m",
    )
    axes.axhspan(0.0, run.delta_th_m, color="#d62728", alpha=0.07, lw=0)
    minimum = float(np.nanmin(distances)) if np.any(np.isfinite(distances)) else math.nan
    if math.isfinite(minimum):
        closest_row = int(np.unravel_index(int(np.nanargmin(distances)), distances.shape)[1])
        axes.plot(run.times[closest_row], minimum, marker="v", color="black", ls="none")
        axes.annotate(
            f"min {minimum:.2f} m",
            (run.times[closest_row], minimum),
            textcoords="offset points",
            xytext=(8, 4),
            fontsize=8,
        )
        axes.set_ylim(0.0, float(np.nanmax(distances)) * 1.05)
    axes.set_xlabel("time (s)")
    axes.set_ylabel("robot-human distance (m)")
    axes.grid(True, lw=0.3, alpha=0.5)
    axes.set_title(title or "Distance to every person")
    axes.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    figure.tight_layout()
    written = save_figure(figure, path)
    return DistanceFigure(
        path=written,
        times=run.times,
        human_ids=run.human_ids,
        distances=distances,
        delta_th_m=run.delta_th_m,
        minimum_m=minimum,
    )


@dataclass(frozen=True, eq=False)
class TimelineFigure:
    """The decision timeline and what it shows.

    Parameters
    ----------
    path : Path
        The PNG written.
    times : array of shape (T,)
        Times, s.
    prediction : int array of shape (H, T)
        Per person and step: 1 predicted interfering, 0 predicted not, -1 no prediction (out of
        range or before the first decision). A decision holds until the next one.
    human_ids : int array of shape (H,)
    modes : dict of str to bool array of shape (T,)
        ``correction``, ``ghost tracking``, ``exploration``, ``fail-safe`` in force per step.
    """

    path: Path
    times: FloatArray
    prediction: IntArray
    human_ids: IntArray
    modes: dict[str, np.ndarray]


def _held_decision_rows(run: RunView) -> IntArray:
    """For every row, the index of the latest decision at or before it (-1 before the first)."""
    decision_steps = np.array([d.step for d in run.decisions], dtype=np.int64)
    return np.searchsorted(decision_steps, run.steps, side="right").astype(np.int64) - 1


def timeline_data(run: RunView) -> tuple[IntArray, dict[str, np.ndarray]]:
    """The per-step prediction matrix (H, T) and mode rows of :func:`plot_timeline`."""
    held = _held_decision_rows(run)
    per_decision = np.full((len(run.decisions), run.human_ids.size), -1, dtype=np.int64)
    for k, decision in enumerate(run.decisions):
        for p in decision.predictions:
            if p.get("human_id") is None or run.tracked:  # a track's id is not a person's
                continue
            column = int(np.searchsorted(run.human_ids, int(p["human_id"])))
            if column < run.human_ids.size and run.human_ids[column] == int(p["human_id"]):
                per_decision[k, column] = 1 if p.get("interfering") else 0
    prediction = np.full((run.human_ids.size, run.steps.size), -1, dtype=np.int64)
    has = held >= 0
    prediction[:, has] = per_decision[held[has]].T
    ghost = np.all(np.isfinite(run.ghost_xy), axis=1) | run.query_is_ghost
    modes = {
        "correction": run.mode == "correct",
        "ghost tracking": ghost,
        "exploration": run.mode == "explore",
        "fail-safe": run.mode == "failsafe",
    }
    return prediction, modes


def _runs_of(mask: np.ndarray) -> list[tuple[int, int]]:
    """(first, last + 1) of every run of True in a boolean array."""
    padded = np.concatenate([[False], mask.astype(bool), [False]])
    edges = np.flatnonzero(np.diff(padded.astype(np.int8)))
    return [(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2], strict=True)]


def plot_timeline(run: RunView, path: str | Path, *, title: str = "") -> TimelineFigure:
    """Per step: the prediction about every person, and the correction, ghost tracking,
    exploration and fail-safe in force (paper Fig. 5b).

    Parameters
    ----------
    run : RunView
    path : str or Path
        PNG to write.
    title : str
        Figure title.

    Returns
    -------
    TimelineFigure
    """
    prediction, modes = timeline_data(run)
    times = run.times
    dt = float(np.median(np.diff(times))) if times.size > 1 else 0.1
    row_names = [f"human {h}" for h in run.human_ids] + list(modes)
    n_rows = len(row_names)
    figure = new_figure(8.0, 1.2 + 0.42 * n_rows)
    axes = figure.add_subplot(1, 1, 1)
    mode_colours = {
        "correction": "#1f77b4",
        "ghost tracking": GHOST_COLOUR,
        "exploration": "#9467bd",
        "fail-safe": "#404040",
    }

    def bars(y: float, mask: np.ndarray, colour: str) -> None:
        spans = [(times[a], times[b - 1] - times[a] + dt) for a, b in _runs_of(mask)]
        if spans:
            axes.broken_barh(spans, (y - 0.35, 0.7), facecolors=colour, edgecolors="none")

    for j in range(run.human_ids.size):
        y = n_rows - 1 - j
        bars(y, prediction[j] == 1, "#d62728")
        bars(y, prediction[j] == 0, "#a8d5a2")
    for k, name in enumerate(modes):
        bars(n_rows - 1 - (run.human_ids.size + k), modes[name], mode_colours[name])
    # The target of each correction, written inside its bar when the bar is long enough.
    span_s = float(times[-1] - times[0]) + dt if times.size else dt
    for a, b in _runs_of(modes["correction"]):
        decision = _decision_at(run, int(run.steps[a]))
        command = decision.decision.get("command") if decision is not None else None
        if not command:
            continue
        label = f"v_r={command[0]:g}, lane={command[1]:g}"
        label_s = 1.15 * len(label) * _TIMELINE_CHAR_WIDTH_IN * span_s / _TIMELINE_AXES_WIDTH_IN
        if times[b - 1] - times[a] + dt >= label_s:
            axes.text(
                times[a] + 0.2 * dt,
                n_rows - 1 - run.human_ids.size,
                label,
                fontsize=7,
                color="white",
                va="center",
                ha="left",
                clip_on=True,
            )
    if not run.decisions:
        axes.text(
            0.5,
            0.5,
            "no monitor decisions recorded (planner without a monitor)",
            transform=axes.transAxes,
            ha="center",
            va="center",
            fontsize=9,
            color="#606060",
        )
    axes.set_yticks(range(n_rows), list(reversed(row_names)))
    axes.set_ylim(-0.6, n_rows - 0.4)
    if times.size:
        axes.set_xlim(times[0], times[-1] + dt)
    axes.set_xlabel("time (s)")
    axes.grid(True, axis="x", lw=0.3, alpha=0.5)
    from matplotlib.patches import Patch

    legend = [
        Patch(color="#d62728", label="predicted interfering"),
        Patch(color="#a8d5a2", label="predicted not interfering"),
    ]
    axes.legend(handles=legend, fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    axes.set_title(title or "Decision timeline")
    figure.tight_layout()
    written = save_figure(figure, path)
    return TimelineFigure(
        path=written, times=times, prediction=prediction, human_ids=run.human_ids, modes=modes
    )


def _decision_at(run: RunView, step: int) -> DecisionView | None:
    """The latest decision at or before ``step``."""
    latest = None
    for decision in run.decisions:
        if decision.step > step:
            break
        latest = decision
    return latest


def _is_split(tree: TreeView | None) -> bool:
    """Whether a tree exists and has a split (a one-class set gives a single leaf)."""
    return tree is not None and not tree.is_leaf(0)


def _choose_decision(run: RunView, step: int | None, need_correction: bool) -> DecisionView:
    if not run.decisions:
        raise VizError(f"{run.run_dir}: the run recorded no decisions")
    if step is not None:
        found = next((d for d in run.decisions if d.step == step), None)
        if found is None:
            raise VizError(f"{run.run_dir}: no decision at step {step}")
        return found
    for decision in run.decisions:
        if not decision.interfering_ids:
            continue
        if need_correction and not _is_split(decision.correction_tree):
            continue
        if not need_correction and not any(
            _is_split(decision.local_trees.get(h)) for h in decision.interfering_ids
        ):
            continue
        return decision
    what = "a correction tree" if need_correction else "an interfering local tree"
    raise VizError(f"{run.run_dir}: no decision has {what}")


def _prediction_caption(prediction: Mapping[str, Any]) -> str:
    """The prediction's explanation and counterfactuals, or, for a question asked without
    counterfactuals (``counterfactuals_computed`` false), the explanation and a note saying so
    (an empty list of counterfactuals would read as "no leaf of that class")."""
    text = str(prediction.get("text", ""))
    if prediction.get("counterfactuals_computed", True):
        return text
    because = text.splitlines()[0] if text else ""
    return f"{because}\n{COUNTERFACTUALS_NOT_COMPUTED}"


def plot_prediction_tree(
    run: RunView,
    path: str | Path,
    *,
    step: int | None = None,
    human_id: int | None = None,
    max_depth: int = 4,
) -> TreeDrawing:
    """The local tree of one decision with the observation's path bold (paper Fig. 7).

    Parameters
    ----------
    run : RunView
    path : str or Path
        PNG to write.
    step : int, optional
        The decision's step; by default the first decision with an interfering prediction.
    human_id : int, optional
        Whose tree; by default the first person predicted interfering.
    max_depth : int
        Levels drawn in full off the bold path.

    Returns
    -------
    TreeDrawing
    """
    decision = _choose_decision(run, step, need_correction=False)
    if human_id is None:
        candidates = [h for h in decision.interfering_ids if _is_split(decision.local_trees.get(h))]
        human_id = candidates[0] if candidates else next(iter(decision.local_trees), None)
    if human_id is None or human_id not in decision.local_trees:
        raise VizError(
            f"{run.run_dir}: the decision at step {decision.step} has no tree for human {human_id}"
        )
    prediction = decision.prediction_of(human_id)
    if prediction is None:
        raise VizError(f"{run.run_dir}: step {decision.step} has no prediction of human {human_id}")
    attributes = prediction.get("attributes", {})
    observed = ", ".join(f"{k} = {float(v):.2f}" for k, v in attributes.items())
    return plot_tree(
        decision.local_trees[human_id],
        [int(n) for n in prediction.get("decision_path", [])],
        path,
        title=f"Local tree of human {human_id} at t = {decision.time_s:.1f} s "
        f"(query: {decision.query})\nobservation: {observed}",
        caption=_prediction_caption(prediction),
        max_depth=max_depth,
    )


def plot_correction_tree(
    run: RunView, path: str | Path, *, step: int | None = None, max_depth: int = 4
) -> TreeDrawing:
    """The correction tree of one decision with the chosen counterfactual bold (paper Fig. 8).

    Parameters
    ----------
    run : RunView
    path : str or Path
        PNG to write.
    step : int, optional
        The decision's step; by default the first decision with a correction tree.
    max_depth : int
        Levels drawn in full off the bold path.

    Returns
    -------
    TreeDrawing
    """
    decision = _choose_decision(run, step, need_correction=True)
    tree = decision.correction_tree
    if tree is None:
        raise VizError(
            f"{run.run_dir}: the decision at step {decision.step} has no correction tree"
        )
    correction: dict[str, Any] = decision.decision.get("correction") or {}
    chosen = correction.get("chosen")
    current = decision.decision.get("current_command") or []
    now = f"current v_r = {current[0]:.2g} m/s, lane = {current[1]:g} m; " if current else ""
    if chosen is None:
        caption = f"{now}no non-interfering leaf; action: {decision.decision.get('action')}"
    elif chosen.get("target") is None:
        caption = f"{now}chosen counterfactual: {chosen['rule']['text']}"
    else:
        target = chosen["target"]
        caption = (
            f"{now}chosen counterfactual: {chosen['rule']['text']} -> target v_r = "
            f"{target[0]:g} m/s, lane = {target[1]:g} m (score {chosen['score']:.3g})"
        )
    names = ", ".join(tree.feature_names) or ", ".join(ROBOT_ATTRIBUTES)
    return plot_tree(
        tree,
        [int(n) for n in correction.get("decision_path", [])],
        path,
        title=f"Correction tree on ({names}) at t = {decision.time_s:.1f} s, humans "
        f"{', '.join(str(h) for h in correction.get('human_ids', []))}",
        caption=caption,
        max_depth=max_depth,
    )


# ------------------------------------------------------------------ candidates of one decision

#: What happened to a candidate command of a decision (see :func:`plot_candidates`).
CandidateStatus = Literal["chosen", "tree", "clearance", "fallback", "rejected", "not asked"]

#: Cell colours of the candidate grid, by status.
CANDIDATE_COLOURS: dict[str, str] = {
    "chosen": "#5cb85c",
    "tree": "#e8796f",
    "clearance": "#f5b849",
    "fallback": "#9a8fd1",
    "rejected": "#b5b5b5",
    "not asked": "#eeeeee",
}
_CANDIDATE_LEGEND = {
    "chosen": "chosen: every local tree predicts\nnot interfering (and clearance ok)",
    "tree": "rejected: this person's local tree\npredicts interference",
    "clearance": "rejected: constant-velocity\nclearance (m) below the required",
    "fallback": "safety fallback (nothing clear):\nits clearance (m)",
    "rejected": "rejected (other reason)",
    "not asked": "not asked (ranked after the\nlast candidate asked)",
}
#: Size of one cell of the candidate grid, inches; width kept for the legend, inches.
_CELL_WIDTH_IN, _CELL_HEIGHT_IN = 0.62, 0.5
_CANDIDATE_LEGEND_IN = 2.7
#: The scene panel of the candidate grid in a map: its width (inches) and the half-width of
#: the world window it shows round the robot (m, the default sensing range).
_SCENE_PANEL_IN = 3.0
_SCENE_HALF_WIDTH_M = 5.0
#: Font size of the text below the grid, points, and the height of one of its lines, inches.
_CANDIDATE_TEXT_PT = 8.0
_CANDIDATE_LINE_IN = 0.165
#: Values within this of each other are one speed or one lane.
_COMMAND_DECIMALS = 6


@dataclass(frozen=True)
class CandidateCell:
    """What a decision did with one candidate command.

    Parameters
    ----------
    command : tuple of (float, float)
        (speed m/s, lane m).
    status : {"chosen", "tree", "clearance", "fallback", "rejected", "not asked"}
        Chosen (every local tree clears it); rejected by a person's local tree; rejected by the
        constant-velocity clearance check; the safety fallback taken when nothing was clear;
        rejected for another reason; not asked.
    order : int or None
        1-based position among the options the decision judged (the first time it was
        judged); None when it was not asked, or is the fallback only.
    interfering_ids : tuple of int
        People whose local tree predicted interference under this command.
    clearance_m : float or None
        Its constant-velocity clearance, m (None when not checked).
    required_clearance_m : float or None
        The clearance the check demands, m.
    nearest_human_id : int or None
        Who comes closest in that check.
    """

    command: tuple[float, float]
    status: CandidateStatus
    order: int | None = None
    interfering_ids: tuple[int, ...] = ()
    clearance_m: float | None = None
    required_clearance_m: float | None = None
    nearest_human_id: int | None = None

    @property
    def clearance_failed(self) -> bool:
        """The clearance check was made and failed."""
        if self.clearance_m is None or self.required_clearance_m is None:
            return False
        return self.clearance_m < self.required_clearance_m - 1e-9

    @property
    def label(self) -> str:
        """The text written in the cell (the rejecting person, or a clearance in m)."""
        people = ",".join(str(h) for h in self.interfering_ids)
        clearance = "" if self.clearance_m is None else f"{self.clearance_m:.2f} m"
        if self.status == "chosen":
            return "chosen"
        if self.status == "tree":
            return f"human {people}" if len(self.interfering_ids) == 1 else f"humans\n{people}"
        if self.status == "clearance":
            return clearance
        if self.status == "fallback":
            return "\n".join(
                part
                for part in ("fallback", clearance, f"(human {people})" if people else "")
                if part
            )
        return ""


@dataclass(frozen=True, eq=False)
class CandidatesFigure:
    """The candidate grid of one decision and what it shows.

    Parameters
    ----------
    path : Path
        The PNG written.
    step : int
        The decision's step.
    time_s : float
        Its time, s.
    action : str
        Its action (``correct``, ``failsafe``, ...).
    speeds_mps : tuple of float
        Rows of the grid, ascending, m/s.
    lanes_m : tuple of float
        Columns of the grid, ascending, m.
    status : str array of shape (len(speeds_mps), len(lanes_m))
        The status of every cell (see :class:`CandidateCell`).
    cells : dict of (float, float) to CandidateCell
        Every command the decision judged or fell back to, by (speed, lane).
    taken : tuple of (float, float) or None
        The decision's command (outlined bold), None for ``nominal`` without one.
    current : tuple of (float, float) or None
        The command the decision was made against (outlined dashed).
    texts : tuple of str
        The lines written below the grid, before wrapping: the action and its reason, the
        chosen option's (or the fallback's) explanation, then the first rejections.
    scene_window_m : tuple of (float, float, float, float) or None
        In a map: ``(x_min, x_max, y_min, y_max)`` (m) of the scene panel beside the grid (the
        obstacles, the robot and the people at the decision time); None in open space,
        where no panel is drawn.
    """

    path: Path
    step: int
    time_s: float
    action: str
    speeds_mps: tuple[float, ...]
    lanes_m: tuple[float, ...]
    status: np.ndarray
    cells: dict[tuple[float, float], CandidateCell]
    taken: tuple[float, float] | None
    current: tuple[float, float] | None
    texts: tuple[str, ...]
    scene_window_m: tuple[float, float, float, float] | None = None


def _command_key(command: Sequence[Any]) -> tuple[float, float]:
    return (
        round(float(command[0]), _COMMAND_DECIMALS),
        round(float(command[1]), _COMMAND_DECIMALS),
    )


def _optional_float(value: Any) -> float | None:
    return None if value is None else float(value)


def _option_cell(option: Mapping[str, Any], order: int | None, fallback: bool) -> CandidateCell:
    """The cell of one what-if option (``WhatIfOption.to_dict()``)."""
    interfering = tuple(
        int(p["human_id"])
        for p in option.get("predictions") or []
        if p.get("interfering") and p.get("human_id") is not None
    )
    clearance = _optional_float(option.get("clearance_m"))
    required = _optional_float(option.get("required_clearance_m"))
    status: CandidateStatus
    if fallback:
        status = "fallback"
    elif option.get("admissible"):
        status = "chosen"
    elif interfering:
        status = "tree"
    elif clearance is not None and required is not None and clearance < required - 1e-9:
        status = "clearance"
    else:
        status = "rejected"
    nearest = option.get("nearest_human_id")
    return CandidateCell(
        command=_command_key(option["command"]),
        status=status,
        order=order,
        interfering_ids=interfering,
        clearance_m=clearance,
        required_clearance_m=required,
        nearest_human_id=None if nearest is None else int(nearest),
    )


def candidate_cells(decision: DecisionView) -> dict[tuple[float, float], CandidateCell]:
    """Every command a decision judged or fell back to, by (speed m/s, lane m).

    A command judged twice (the safety fallback is often a candidate a tree rejected) keeps its
    first position in the order and the people who rejected it, with the later status.

    Parameters
    ----------
    decision : DecisionView

    Returns
    -------
    dict of (float, float) to CandidateCell
    """
    options = decision.whatif
    fallback = decision.whatif_fallback
    cells: dict[tuple[float, float], CandidateCell] = {}
    for k, option in enumerate(options):
        is_fallback = fallback is not None and k == len(options) - 1
        cell = _option_cell(option, None if is_fallback else k + 1, is_fallback)
        earlier = cells.get(cell.command)
        if earlier is not None:
            cell = CandidateCell(
                command=cell.command,
                status=cell.status,
                order=earlier.order,
                interfering_ids=earlier.interfering_ids + cell.interfering_ids,
                clearance_m=(
                    cell.clearance_m if cell.clearance_m is not None else earlier.clearance_m
                ),
                required_clearance_m=(
                    cell.required_clearance_m
                    if cell.required_clearance_m is not None
                    else earlier.required_clearance_m
                ),
                nearest_human_id=cell.nearest_human_id,
            )
        cells[cell.command] = cell
    return cells


def _grid_axis(values: set[float]) -> tuple[float, ...]:
    """The values, ascending, with the gaps of a regular grid filled in (when they lie on one)."""
    ordered = sorted(values)
    if len(ordered) < 2:
        return tuple(ordered)
    step = min(b - a for a, b in itertools.pairwise(ordered))
    n = round((ordered[-1] - ordered[0]) / step)
    on_grid = all(
        abs((v - ordered[0]) / step - round((v - ordered[0]) / step)) < 1e-6 for v in ordered
    )
    if not on_grid or n > 60:
        return tuple(ordered)
    return tuple(round(ordered[0] + k * step, _COMMAND_DECIMALS) for k in range(n + 1))


def _candidate_axes(
    run: RunView, decision: DecisionView
) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Speeds and lanes of the candidate grid: every command any decision of the run judged or
    took (the run directory does not list the planner's candidates), gaps of a regular grid
    filled in."""
    speeds: set[float] = set()
    lanes: set[float] = set()
    for record in run.decisions:
        commands = [o["command"] for o in record.whatif if o.get("command")]
        if record.decision.get("command") and (record.whatif or record is decision):
            commands.append(record.decision["command"])
        for command in commands:
            v, lane = _command_key(command)
            speeds.add(v)
            lanes.add(lane)
    current = decision.decision.get("current_command")
    if current:
        v, lane = _command_key(current)
        speeds.add(v)
        lanes.add(lane)
    return _grid_axis(speeds), _grid_axis(lanes)


def _format_command(command: tuple[float, float]) -> str:
    return f"v_r = {command[0]:g} m/s, lane = {command[1]:g} m"


def _clearance_phrase(cell: CandidateCell) -> str:
    if cell.clearance_m is None or cell.required_clearance_m is None:
        return ""
    relation = "<" if cell.clearance_failed else ">="
    closest = (
        f" (closest: human {cell.nearest_human_id})" if cell.nearest_human_id is not None else ""
    )
    return (
        f"constant-velocity clearance {cell.clearance_m:.2f} m {relation} "
        f"{cell.required_clearance_m:.2f} m{closest}"
    )


def _rejection_reason(option: Mapping[str, Any]) -> str:
    """Why one option was rejected: the interfering person's rule, else the clearance check."""
    cell = _option_cell(option, None, fallback=False)
    reasons = [
        f"human {p['human_id']} interfering because {p['explanation']['text']}"
        for p in option.get("predictions") or []
        if p.get("interfering")
    ]
    if cell.clearance_failed:
        reasons.append(_clearance_phrase(cell))
    return "; ".join(reasons) or str(option.get("text", "")) or "no reason recorded"


def _candidate_texts(
    decision: DecisionView,
    cells: Mapping[tuple[float, float], CandidateCell],
    max_rejections: int,
) -> list[str]:
    """The lines below the grid (unwrapped)."""
    record = decision.decision
    lines = [f"action: {record.get('action')} — {record.get('reason', '')}"]
    if decision.obstacle_text:
        lines.append(f"{decision.obstacle_text} from the robot's centre")
    options = decision.whatif
    chosen = next((o for o in options if o.get("admissible")), None)
    fallback = decision.whatif_fallback
    if chosen is not None:
        cell = cells[_command_key(chosen["command"])]
        lines.append(f"chosen: {_format_command(cell.command)} (candidate #{cell.order})")
        if chosen.get("note"):
            lines.append(f"    {chosen['note']}")
        for p in chosen.get("predictions") or []:
            lines.append(
                f"    human {p['human_id']} not interfering because {p['explanation']['text']}"
            )
        if _clearance_phrase(cell):
            lines.append("    " + _clearance_phrase(cell))
    elif fallback is not None:
        cell = cells[_command_key(fallback["command"])]
        lines.append(
            f"safety fallback {_format_command(cell.command)}: no candidate is clear; "
            + (_clearance_phrase(cell) or "no clearance recorded")
        )
    elif record.get("command") is not None:
        lines.append(f"taken {_format_command(_command_key(record['command']))}: no option chosen")
    # Rejections with one reason (often one person's rule over several lanes) go on one line.
    rejections = decision.whatif_rejections
    groups: dict[str, list[CandidateCell]] = {}
    for option in rejections:
        cell = cells[_command_key(option["command"])]
        groups.setdefault(_rejection_reason(option), []).append(cell)
    if rejections:
        lines.append(
            f"rejected: {len(rejections)} candidate{'s' if len(rejections) != 1 else ''} "
            f"(v_r m/s, lane m), in the order asked:"
        )
    for reason, group in list(groups.items())[:max_rejections]:
        commands = ", ".join(f"#{c.order} ({c.command[0]:g}, {c.command[1]:g})" for c in group)
        lines.append(f"    {commands}: {reason}")
    left = len(groups) - max_rejections
    if left > 0:
        shown = sum(len(g) for g in list(groups.values())[:max_rejections])
        lines.append(
            f"    ... {len(rejections) - shown} more with {left} other reason"
            f"{'s' if left != 1 else ''} (every one is in decisions.jsonl)"
        )
    return lines


def _wrap_rules(text: str, width_chars: int) -> str:
    """Every line of ``text`` wrapped to ``width_chars``, continued 4 spaces deeper than it
    starts, broken between a rule's conditions rather than inside one (``theta <= 98.92``
    stays whole)."""
    lines: list[str] = []
    for line in text.splitlines():
        kept = line
        for operator in ("<=", ">=", "<", ">"):
            kept = kept.replace(f" {operator} ", f"\u00a0{operator}\u00a0")
        indent = " " * (len(kept) - len(kept.lstrip(" ")) + 4)
        wrapped = textwrap.wrap(kept, width_chars, subsequent_indent=indent) or [""]
        lines.extend(w.replace("\u00a0", " ") for w in wrapped)
    return "\n".join(lines)


def _choose_candidate_decision(run: RunView, step: int | None) -> DecisionView:
    if not run.decisions:
        raise VizError(f"{run.run_dir}: the run recorded no decisions")
    if step is not None:
        found = next((d for d in run.decisions if d.step == step), None)
        if found is None:
            raise VizError(f"{run.run_dir}: no decision at step {step}")
        if not found.whatif:
            raise VizError(f"{run.run_dir}: the decision at step {step} judged no candidates")
        return found
    found = next((d for d in run.decisions if d.whatif_rejections), None)
    if found is None:
        raise VizError(f"{run.run_dir}: no decision rejected a candidate command")
    return found


def _draw_decision_scene(
    axes: Any, run: RunView, decision: DecisionView
) -> tuple[float, float, float, float]:
    """The scene of a decision round the robot: obstacles, the robot's path so far and body,
    the people there; returns the window drawn, ``(x_min, x_max, y_min, y_max)``, m."""
    from matplotlib.patches import Circle

    row = run.row_of_step(decision.step)
    robot = run.robot_xy[row]
    x0, x1 = float(robot[0]) - _SCENE_HALF_WIDTH_M, float(robot[0]) + _SCENE_HALF_WIDTH_M
    y0, y1 = float(robot[1]) - _SCENE_HALF_WIDTH_M, float(robot[1]) + _SCENE_HALF_WIDTH_M
    draw_obstacles(axes, run.obstacles, label="")
    axes.plot(run.robot_xy[: row + 1, 0], run.robot_xy[: row + 1, 1], color=ROBOT_COLOUR, lw=1.0)
    for j in range(run.human_ids.size):
        position = run.human_xy[row, j]
        if np.all(np.isfinite(position)):
            axes.add_patch(
                Circle(position, run.human_radius_m, fc=human_colour(j), ec="black", lw=0.6)
            )
    axes.add_patch(Circle(robot, run.robot_radius_m, fc=ROBOT_COLOUR, ec="black", zorder=5))
    axes.set_xlim(x0, x1)
    axes.set_ylim(y0, y1)
    axes.set_aspect("equal", adjustable="box")
    axes.tick_params(labelsize=7)
    axes.grid(True, lw=0.3, alpha=0.5)
    title = decision.obstacle_text or "the scene"
    axes.set_title(f"t = {decision.time_s:.1f} s: {title}", fontsize=8)
    return (x0, x1, y0, y1)


def plot_candidates(
    run: RunView,
    path: str | Path,
    *,
    step: int | None = None,
    title: str = "",
    max_rejections: int = 4,
    speeds_mps: Sequence[float] | None = None,
    lanes_m: Sequence[float] | None = None,
) -> CandidatesFigure:
    """The candidate commands of one decision: which was chosen, which rejected, by whom and why.

    A table over lane (x, m) and speed (y, m/s): the chosen command in green, each command a
    person's local tree rejected in red with that person's id, each the constant-velocity
    clearance check rejected in orange with its clearance (m), the safety fallback (taken when
    nothing is clear) in violet, the rest grey (not asked). The decision's command is outlined
    bold, the command it was made against dashed, and a small ``#k`` is the order in
    which the candidates were asked. Below the grid: the action and its reason, every person's
    rule that clears the chosen command, and the first rejections' rules (one line per reason).
    In a map a panel beside the legend shows the scene at the decision time, 5 m round the
    robot: the obstacles grey, the robot's path and body, the people; the text names the
    nearest obstacle.

    Parameters
    ----------
    run : RunView
    path : str or Path
        PNG to write.
    step : int, optional
        The decision's step; by default the first decision that rejected a candidate.
    title : str
        Figure title; by default names the decision's time and step.
    max_rejections : int
        Rejection reasons written below the grid (each with the commands it rejected).
    speeds_mps, lanes_m : sequence of float, optional
        The grid's rows and columns; by default every command any decision of the run judged
        (the run directory does not list the planner's candidates), gaps of a regular grid
        filled in.

    Returns
    -------
    CandidatesFigure
    """
    from matplotlib.patches import Patch, Rectangle

    decision = _choose_candidate_decision(run, step)
    cells = candidate_cells(decision)
    inferred_speeds, inferred_lanes = _candidate_axes(run, decision)
    speeds = (
        tuple(sorted(_command_key((v, 0.0))[0] for v in speeds_mps))
        if speeds_mps
        else inferred_speeds
    )
    lanes = tuple(sorted(_command_key((0.0, x))[1] for x in lanes_m)) if lanes_m else inferred_lanes
    outside = [c for c in cells if c[0] not in speeds or c[1] not in lanes]
    if outside:
        raise VizError(
            f"{run.run_dir}: step {decision.step} judged {outside[0]}, outside the grid drawn"
        )
    status = np.full((len(speeds), len(lanes)), "not asked", dtype=object)
    for (v, lane), cell in cells.items():
        status[speeds.index(v), lanes.index(lane)] = cell.status
    record = decision.decision
    taken = _command_key(record["command"]) if record.get("command") else None
    current = _command_key(record["current_command"]) if record.get("current_command") else None

    texts = _candidate_texts(decision, cells, max_rejections)
    if not (speeds_mps and lanes_m):
        texts.append("(grid: the speeds and lanes judged anywhere in this run)")
    grid_w, grid_h = len(lanes) * _CELL_WIDTH_IN, len(speeds) * _CELL_HEIGHT_IN
    width_in = max(grid_w, 4.0) + _CANDIDATE_LEGEND_IN + 1.0
    # In a map the scene at the decision time goes beside the legend (none in open space).
    scene_in = _SCENE_PANEL_IN if run.obstacles else 0.0
    width_in += scene_in
    wrap_chars = int((width_in - 0.5) * 72 / (_CANDIDATE_TEXT_PT * 0.6))  # monospace
    wrapped = _wrap_rules("\n".join(texts), wrap_chars)
    n_lines = wrapped.count("\n") + 1
    text_h = n_lines * _CANDIDATE_LINE_IN + 0.3
    title_h = 0.7
    height_in = title_h + grid_h + 0.6 + text_h
    figure = new_figure(width_in, height_in)
    axes = figure.add_axes(
        (0.8 / width_in, (text_h + 0.6) / height_in, grid_w / width_in, grid_h / height_in)
    )
    for i, v in enumerate(speeds):
        for j, lane in enumerate(lanes):
            kind = str(status[i, j])
            axes.add_patch(
                Rectangle(
                    (j - 0.5, i - 0.5),
                    1.0,
                    1.0,
                    facecolor=CANDIDATE_COLOURS[kind],
                    edgecolor="white",
                    linewidth=1.5,
                    zorder=1,
                )
            )
            asked = cells.get((v, lane))
            if asked is None:
                continue
            label = asked.label
            axes.text(
                j,
                i - 0.08,
                label,
                ha="center",
                va="center",
                fontsize=7.5 if label.count("\n") < 2 else 6.5,
                linespacing=1.1,
                zorder=3,
            )
            if asked.order is not None:
                axes.text(
                    j - 0.38,
                    i + 0.38,
                    f"#{asked.order}",
                    ha="left",
                    va="top",
                    fontsize=6.5,
                    color="#303030",
                    zorder=3,
                )
    if taken is not None and taken[0] in speeds and taken[1] in lanes:
        i, j = speeds.index(taken[0]), lanes.index(taken[1])
        axes.add_patch(
            Rectangle(
                (j - 0.47, i - 0.47),
                0.94,
                0.94,
                facecolor="none",
                edgecolor="black",
                linewidth=2.8,
                zorder=4,
            )
        )
    if current is not None and current[0] in speeds and current[1] in lanes:
        i, j = speeds.index(current[0]), lanes.index(current[1])
        axes.add_patch(
            Rectangle(
                (j - 0.42, i - 0.42),
                0.84,
                0.84,
                facecolor="none",
                edgecolor="#202020",
                linewidth=1.2,
                linestyle=(0, (2.5, 1.5)),
                zorder=4,
            )
        )
    axes.set_xlim(-0.5, len(lanes) - 0.5)
    axes.set_ylim(-0.5, len(speeds) - 0.5)
    axes.set_xticks(range(len(lanes)), [f"{x:g}" for x in lanes], fontsize=8)
    axes.set_yticks(range(len(speeds)), [f"{v:g}" for v in speeds], fontsize=8)
    axes.tick_params(length=0)
    for spine in axes.spines.values():
        spine.set_visible(False)
    axes.set_xlabel("lane (m, offset from the start-goal line)")
    axes.set_ylabel("speed v_r (m/s)", labelpad=8)
    shown = [k for k in CANDIDATE_COLOURS if np.any(status == k)]
    handles: list[Any] = [
        Patch(facecolor=CANDIDATE_COLOURS[k], label=_CANDIDATE_LEGEND[k]) for k in shown
    ]
    handles.append(
        Patch(facecolor="white", edgecolor="black", linewidth=2.0, label="the decision's command")
    )
    if current is not None:
        handles.append(
            Patch(
                facecolor="white",
                edgecolor="#202020",
                linewidth=1.2,
                linestyle=(0, (2.5, 1.5)),
                label="the command it was made against",
            )
        )
    axes.legend(
        handles=handles,
        loc="upper left",
        bbox_to_anchor=(1.02, 1.0),
        fontsize=7.5,
        frameon=False,
        labelspacing=0.9,
    )
    n_asked = sum(1 for c in cells.values() if c.order is not None)
    axes.set_title(
        title
        or f"Candidate commands at t = {decision.time_s:.1f} s (step {decision.step}): "
        f"{n_asked} asked, {len(decision.whatif_rejections)} rejected — {record.get('action')}",
        fontsize=10,
        loc="left",
    )
    window: tuple[float, float, float, float] | None = None
    if scene_in:
        # Beside the grid, as tall as it (the equal-aspect window centres itself in it).
        scene_axes = figure.add_axes(
            (
                (width_in - scene_in + 0.1) / width_in,
                (text_h + 0.6) / height_in,
                (scene_in - 0.3) / width_in,
                grid_h / height_in,
            )
        )
        window = _draw_decision_scene(scene_axes, run, decision)
    figure.text(
        0.8 / width_in * 0.5,
        (text_h - 0.1) / height_in,
        wrapped,
        ha="left",
        va="top",
        fontsize=_CANDIDATE_TEXT_PT,
        family="monospace",
    )
    written = save_figure(figure, path)
    return CandidatesFigure(
        path=written,
        step=decision.step,
        time_s=decision.time_s,
        action=str(record.get("action", "")),
        speeds_mps=speeds,
        lanes_m=lanes,
        status=status,
        cells=cells,
        taken=taken,
        current=current,
        texts=tuple(texts),
        scene_window_m=window,
    )
