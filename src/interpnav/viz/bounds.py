"""The local data's bounds before and after online learning (paper Figs. 5d, 5e).

An 8-D hull cannot be drawn, so, as in the paper, three attributes are chosen and the convex
hull of the local set's points in those three is drawn, with the observation in red, once for
the local set found in the dataset before the run-time additions and once after them. The
monitor is fitted once on the data before; the additions are then added to it, so both local
sets are found with the same scales and the same ``delta``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from interpnav.config import MonitorConfig
from interpnav.monitor import InterferenceMonitor
from interpnav.types import (
    ATTRIBUTE_INDEX,
    ATTRIBUTE_NAMES,
    ATTRIBUTE_UNITS,
    FloatArray,
    IntArray,
    SampleBatch,
)
from interpnav.viz.common import VizError, new_figure, save_figure

__all__ = ["BoundsFigure", "LocalBounds", "local_bounds", "plot_bounds_before_after"]

DEFAULT_VIEW_ATTRIBUTES = ("dx", "dy", "d_dot")


@dataclass(frozen=True, eq=False)
class LocalBounds:
    """One observation's local set, before or after learning, in three attributes.

    Parameters
    ----------
    attributes : tuple of 3 str
        The attributes drawn.
    points : array of shape (m, 3)
        The local set in those attributes.
    labels : bool array of shape (m,)
        Their labels (True: interfering).
    observation : array of shape (3,)
        The observation in those attributes.
    hull_vertices : int array of shape (k,)
        Rows of ``points`` on their 3-D convex hull (empty when the points are flat).
    hull_simplices : int array of shape (f, 3)
        Triangles of the hull, rows of ``points``.
    outside_bounds : bool
        The observation lies outside the per-attribute min/max of the local set in all 8
        attributes (the monitor's Case 2 test).
    outside_view_bounds : bool
        The same test in the three drawn attributes only.
    outside_attributes : tuple of str
        The attributes (of all 8) in which the observation is below the local set's minimum or
        above its maximum.
    """

    attributes: tuple[str, ...]
    points: FloatArray
    labels: np.ndarray
    observation: FloatArray
    hull_vertices: IntArray
    hull_simplices: IntArray
    outside_bounds: bool
    outside_view_bounds: bool
    outside_attributes: tuple[str, ...]


def _columns(attributes: Sequence[str]) -> list[int]:
    if len(attributes) != 3:
        raise VizError(f"a bounds view takes 3 attributes, got {list(attributes)}")
    unknown = [a for a in attributes if a not in ATTRIBUTE_INDEX]
    if unknown:
        raise VizError(f"unknown attribute(s) {unknown}; known: {list(ATTRIBUTE_INDEX)}")
    return [ATTRIBUTE_INDEX[a] for a in attributes]


def _view(
    local_set: FloatArray,
    labels: np.ndarray,
    observation: FloatArray,
    columns: list[int],
    attributes: tuple[str, ...],
    outside: bool,
) -> LocalBounds:
    beyond = (observation < local_set.min(axis=0)) | (observation > local_set.max(axis=0))
    from scipy.spatial import ConvexHull, QhullError

    points = np.ascontiguousarray(local_set[:, columns])
    vertices = np.zeros(0, dtype=np.int64)
    simplices = np.zeros((0, 3), dtype=np.int64)
    if points.shape[0] >= 4:
        try:
            hull = ConvexHull(points)
            vertices = np.asarray(hull.vertices, dtype=np.int64)
            simplices = np.asarray(hull.simplices, dtype=np.int64)
        except QhullError:
            pass  # flat or degenerate point set: drawn as points only
    point = observation[columns]
    inside_view = bool(np.all(point >= points.min(axis=0)) and np.all(point <= points.max(axis=0)))
    return LocalBounds(
        attributes=attributes,
        points=points,
        labels=np.asarray(labels, dtype=bool),
        observation=point,
        hull_vertices=vertices,
        hull_simplices=simplices,
        outside_bounds=outside,
        outside_view_bounds=not inside_view,
        outside_attributes=tuple(ATTRIBUTE_NAMES[i] for i in np.flatnonzero(beyond)),
    )


def local_bounds(
    samples_before: SampleBatch,
    learned: SampleBatch,
    observation: FloatArray,
    *,
    attributes: Sequence[str] | None = None,
    monitor_config: MonitorConfig = MonitorConfig(),
    seed: int = 0,
) -> tuple[LocalBounds, LocalBounds]:
    """The observation's local set before and after adding ``learned`` to the dataset.

    Parameters
    ----------
    samples_before : SampleBatch
        The dataset before the run-time additions.
    learned : SampleBatch
        The additions (Case 1 and Case 2 samples).
    observation : array of shape (8,)
        The observation's attributes.
    attributes : sequence of 3 str, optional
        The attributes to view. By default ``dx, dy, d_dot``, except that when the observation
        lies outside the data's bounds before learning only in attributes not among these, the
        first of them replaces ``d_dot`` (so the view shows why it was out of bounds).
    monitor_config : MonitorConfig
        Neighbourhood parameters (as in the run).
    seed : int
        Seeds the monitor (the data-driven ``delta`` probes).

    Returns
    -------
    before, after : LocalBounds
    """
    if attributes is not None:
        _columns(attributes)
    row = np.asarray(observation, dtype=np.float64).reshape(-1)
    if row.shape != (len(ATTRIBUTE_INDEX),):
        raise VizError(
            f"the observation must have {len(ATTRIBUTE_INDEX)} attributes, got {row.shape}"
        )
    if len(samples_before) == 0:
        raise VizError("the dataset before learning is empty")
    monitor = InterferenceMonitor.from_config(monitor_config, random_state=seed).fit(samples_before)
    before = monitor.predict(row)[0]
    if attributes is None:
        attributes = DEFAULT_VIEW_ATTRIBUTES
        beyond = (row < before.local_set.min(axis=0)) | (row > before.local_set.max(axis=0))
        outside = [ATTRIBUTE_NAMES[i] for i in np.flatnonzero(beyond)]
        if outside and not set(outside) & set(attributes):
            attributes = (*DEFAULT_VIEW_ATTRIBUTES[:2], outside[0])
    columns = _columns(attributes)
    names = tuple(attributes)
    view_before = _view(
        before.local_set,
        before.local_labels,
        row,
        columns,
        names,
        monitor.out_of_bounds(row, before.local_set),
    )
    monitor.add_samples(learned)
    after = monitor.predict(row)[0]
    view_after = _view(
        after.local_set,
        after.local_labels,
        row,
        columns,
        names,
        monitor.out_of_bounds(row, after.local_set),
    )
    return view_before, view_after


@dataclass(frozen=True, eq=False)
class BoundsFigure:
    """The before/after bounds figure and what it shows.

    Parameters
    ----------
    path : Path
        The PNG written (two 3-D panels, before and after).
    before, after : LocalBounds
        The data of each panel.
    """

    path: Path
    before: LocalBounds
    after: LocalBounds


def _draw_panel(axes: Any, view: LocalBounds, title: str) -> None:
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # type: ignore[import-untyped]

    points = view.points
    if view.hull_simplices.size:
        faces = points[view.hull_simplices]
        axes.add_collection3d(
            Poly3DCollection(faces, facecolor="#1f4fbf", edgecolor="#1f4fbf", alpha=0.08, lw=0.3)
        )
    colours = np.where(view.labels, "#d62728", "#2e7d32")
    axes.scatter(
        points[:, 0], points[:, 1], points[:, 2], s=5, c=colours, alpha=0.45, depthshade=False
    )
    axes.scatter(
        [view.observation[0]],
        [view.observation[1]],
        [view.observation[2]],
        s=90,
        c="red",
        edgecolors="black",
        linewidths=1.0,
        depthshade=False,
    )
    units = [ATTRIBUTE_UNITS[ATTRIBUTE_INDEX[a]] for a in view.attributes]
    axes.set_xlabel(f"{view.attributes[0]} ({units[0]})", fontsize=8)
    axes.set_ylabel(f"{view.attributes[1]} ({units[1]})", fontsize=8)
    axes.set_zlabel(f"{view.attributes[2]} ({units[2]})", fontsize=8)
    axes.tick_params(labelsize=7)
    where = (
        f"outside the bounds in {', '.join(view.outside_attributes)}"
        if view.outside_bounds
        else "inside the bounds"
    )
    axes.set_title(f"{title}\n{points.shape[0]} local samples; observation {where}", fontsize=9)


def plot_bounds_before_after(
    before: LocalBounds, after: LocalBounds, path: str | Path, *, title: str = ""
) -> BoundsFigure:
    """Two 3-D panels: the local data's hull with the observation (red), before and after.

    Parameters
    ----------
    before, after : LocalBounds
        From :func:`local_bounds`.
    path : str or Path
        PNG to write.
    title : str
        Figure title.

    Returns
    -------
    BoundsFigure
    """
    if before.attributes != after.attributes:
        raise VizError(f"before and after views differ: {before.attributes} vs {after.attributes}")
    figure = new_figure(10.0, 5.0)
    every = np.concatenate([before.points, after.points, before.observation[None, :]])
    low, high = every.min(axis=0), every.max(axis=0)
    pad = 0.05 * np.maximum(high - low, 1e-6)
    for k, (view, name) in enumerate(
        ((before, "Partial convex hull before updates"), (after, "after updates"))
    ):
        axes = figure.add_subplot(1, 2, k + 1, projection="3d")
        _draw_panel(axes, view, name)
        axes.set_xlim(low[0] - pad[0], high[0] + pad[0])
        axes.set_ylim(low[1] - pad[1], high[1] + pad[1])
        axes.set_zlim(low[2] - pad[2], high[2] + pad[2])
    if title:
        figure.suptitle(title, fontsize=10)
    from matplotlib.lines import Line2D

    legend = [
        Line2D([], [], ls="none", marker="o", ms=5, color="#d62728", label="interfering sample"),
        Line2D([], [], ls="none", marker="o", ms=5, color="#2e7d32", label="not interfering"),
        Line2D([], [], ls="none", marker="o", ms=9, color="red", mec="black", label="observation"),
    ]
    figure.legend(handles=legend, loc="lower center", ncol=3, fontsize=8, frameon=False)
    figure.subplots_adjust(left=0.02, right=0.96, bottom=0.08, top=0.86, wspace=0.12)
    written = save_figure(figure, path)
    return BoundsFigure(path=written, before=before, after=after)
