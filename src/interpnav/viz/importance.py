"""Attribute importance over random local trees (paper Sec. IV-A, Fig. 3).

Each tree is the monitor's local tree of one observation drawn at random from the dataset (its
local set found as at run time); the importance of an attribute in a tree is scikit-learn's
``feature_importances_`` (the Gini decrease it brings, normalised per tree). The figure shows
the mean over the trees, as a share of the total.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from interpnav.config import MonitorConfig
from interpnav.monitor import InterferenceMonitor
from interpnav.types import ATTRIBUTE_NAMES, ATTRIBUTE_UNITS, FloatArray, IntArray, SampleBatch
from interpnav.viz.common import VizError, new_figure, save_figure

__all__ = ["AttributeImportance", "attribute_importance", "plot_attribute_importance"]

#: Draws allowed per tree wanted: observations whose local set holds one class give no tree.
_DRAWS_PER_TREE = 20


@dataclass(frozen=True, eq=False)
class AttributeImportance:
    """Importance of the 8 attributes over random local trees.

    Parameters
    ----------
    attribute_names : tuple of str
        The attributes, in the order of the arrays.
    per_tree : array of shape (n_trees, 8)
        ``feature_importances_`` of every tree (each row sums to 1).
    observation_index : int array of shape (n_trees,)
        Dataset row of the observation each tree was built around.
    mean : array of shape (8,)
        Mean importance over the trees.
    share : array of shape (8,)
        ``mean / mean.sum()``: the share of the total importance (sums to 1).
    draws : int
        Observations drawn, including those whose local set held one class (no tree).
    """

    attribute_names: tuple[str, ...]
    per_tree: FloatArray
    observation_index: IntArray
    mean: FloatArray
    share: FloatArray
    draws: int

    def render(self) -> str:
        """A table: attribute, unit, mean importance, share of the total."""
        lines = [f"{'attribute':<10} {'unit':<6} {'mean':>8} {'share':>8}"]
        for name, unit, mean, share in zip(
            self.attribute_names, ATTRIBUTE_UNITS, self.mean, self.share, strict=True
        ):
            lines.append(f"{name:<10} {unit:<6} {mean:>8.4f} {100 * share:>7.1f}%")
        lines.append(
            f"({self.per_tree.shape[0]} local trees from {self.draws} random observations)"
        )
        return "\n".join(lines)


def attribute_importance(
    samples: SampleBatch,
    *,
    n_trees: int = 100,
    seed: int = 0,
    monitor_config: MonitorConfig = MonitorConfig(),
) -> AttributeImportance:
    """Mean importance of the attributes over ``n_trees`` random local trees.

    Parameters
    ----------
    samples : SampleBatch
        The dataset; its both classes must be present.
    n_trees : int
        Local trees to average over.
    seed : int
        Seeds the observation draws and the monitor (same seed, same result).
    monitor_config : MonitorConfig
        Neighbourhood and tree parameters of the local trees.

    Returns
    -------
    AttributeImportance
    """
    if n_trees < 1:
        raise VizError(f"n_trees must be >= 1, got {n_trees}")
    if len(samples) == 0:
        raise VizError("cannot compute attribute importance of an empty dataset")
    n_interfering = int(np.count_nonzero(samples.interfering))
    if n_interfering in (0, len(samples)):
        raise VizError("the dataset holds one class only, so no local tree can be fitted")
    rng = np.random.default_rng(seed)
    monitor = InterferenceMonitor.from_config(monitor_config, random_state=rng).fit(samples)
    per_tree: list[FloatArray] = []
    chosen: list[int] = []
    draws = 0
    while len(per_tree) < n_trees and draws < n_trees * _DRAWS_PER_TREE:
        index = int(rng.integers(len(samples)))
        draws += 1
        prediction = monitor.predict(samples.attributes[index])[0]
        if prediction.tree is None:
            continue
        per_tree.append(np.asarray(prediction.tree.feature_importances_, dtype=np.float64))
        chosen.append(index)
    if len(per_tree) < n_trees:
        raise VizError(
            f"only {len(per_tree)} of {draws} random observations had a two-class local set; "
            f"{n_trees} trees were asked for"
        )
    matrix = np.stack(per_tree)
    mean = matrix.mean(axis=0)
    total = float(mean.sum())
    share = mean / total if total > 0 else np.full(mean.shape, 1.0 / mean.size)
    return AttributeImportance(
        attribute_names=ATTRIBUTE_NAMES,
        per_tree=matrix,
        observation_index=np.asarray(chosen, dtype=np.int64),
        mean=mean,
        share=share,
        draws=draws,
    )


def plot_attribute_importance(
    importance: AttributeImportance, path: str | Path, *, title: str = ""
) -> Path:
    """Bar chart of each attribute's share of the total importance (paper Fig. 3).

    Parameters
    ----------
    importance : AttributeImportance
    path : str or Path
        PNG to write.
    title : str
        Figure title.

    Returns
    -------
    Path
        The PNG written.
    """
    figure = new_figure(7.0, 3.8)
    axes = figure.add_subplot(1, 1, 1)
    positions = np.arange(len(importance.attribute_names))
    axes.bar(positions, importance.share, color="#1f4fbf")
    for x, share in zip(positions, importance.share, strict=True):
        axes.text(x, share + 0.005, f"{100 * share:.1f}%", ha="center", va="bottom", fontsize=8)
    axes.set_xticks(positions, list(importance.attribute_names))
    axes.set_ylabel("share of total importance")
    axes.set_ylim(0.0, max(float(np.max(importance.share)), 0.05) * 1.18)
    axes.grid(True, axis="y", lw=0.3, alpha=0.5)
    axes.set_title(
        title
        or f"Attribute importance: mean over {importance.per_tree.shape[0]} random local trees",
        fontsize=10,
    )
    figure.tight_layout()
    return save_figure(figure, path)
