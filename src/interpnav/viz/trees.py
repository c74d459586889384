"""Decision-tree figures: the local prediction tree (paper Fig. 7) and the correction tree (Fig. 8).

A tree is drawn top-down. Internal nodes show their test (``d_dot <= 0.24``; the left branch is
"yes", scikit-learn's convention), leaves are coloured by class and show their support. Nodes
deeper than ``max_depth`` are summarised as one box ("… 7 leaves, 2 interfering") except along
the bold path, which is always drawn in full, so the bold path in the figure is exactly the
decision path given.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from interpnav.monitor.rules import format_number
from interpnav.types import BoolArray, FloatArray, IntArray
from interpnav.viz.common import VizError, new_figure, save_figure, wrap_text

__all__ = ["TreeDrawing", "TreeView", "plot_tree"]

#: Colours of the classes (leaf fill) and of a summarised subtree.
INTERFERING_COLOUR = "#e8a0a0"
NOT_INTERFERING_COLOUR = "#a8d5a2"
BOLD_INTERFERING_COLOUR = "#b22222"
BOLD_NOT_INTERFERING_COLOUR = "#2e7d32"
SUMMARY_COLOUR = "#e0e0e0"
#: Width given to each drawn terminal box (leaf or summary) and height per level, inches.
_INCHES_PER_TERMINAL = 1.45
_INCHES_PER_LEVEL = 1.05
_FONT_SIZE_PT = 8.5
#: Characters of 8.5 pt text that fit in one inch of caption.
_CHARS_PER_INCH = 16
_LEAF = -1
_TREE_KEYS = (
    "feature_names",
    "feature",
    "threshold",
    "children_left",
    "children_right",
    "n_samples",
    "value_interfering",
    "value_total",
    "interfering",
)


@dataclass(frozen=True, eq=False)
class TreeView:
    """The arrays of a fitted binary classification tree that a figure needs.

    Parameters
    ----------
    feature_names : tuple of str
        Name of every column the tree was fitted on.
    feature : int array of shape (n_nodes,)
        Column tested at each node; negative at leaves.
    threshold : array of shape (n_nodes,)
        Split threshold of each internal node, in the tested column's unit.
    children_left, children_right : int arrays of shape (n_nodes,)
        Child node ids, -1 at leaves.
    n_samples : int array of shape (n_nodes,)
        Training samples reaching each node.
    value_interfering, value_total : arrays of shape (n_nodes,)
        Interfering and total sample weight reaching each node (counts when unweighted).
    interfering : bool array of shape (n_nodes,)
        Class each node predicts.
    """

    feature_names: tuple[str, ...]
    feature: IntArray
    threshold: FloatArray
    children_left: IntArray
    children_right: IntArray
    n_samples: IntArray
    value_interfering: FloatArray
    value_total: FloatArray
    interfering: BoolArray

    def __post_init__(self) -> None:
        n = int(np.asarray(self.children_left).shape[0])
        for name in _TREE_KEYS[1:]:
            array = np.asarray(getattr(self, name)).reshape(-1)
            if array.shape[0] != n:
                raise VizError(f"tree {name} has {array.shape[0]} nodes, expected {n}")
        if n == 0:
            raise VizError("a tree needs at least one node")
        object.__setattr__(self, "feature_names", tuple(str(f) for f in self.feature_names))
        object.__setattr__(self, "feature", np.asarray(self.feature, dtype=np.int64))
        object.__setattr__(self, "threshold", np.asarray(self.threshold, dtype=np.float64))
        object.__setattr__(self, "children_left", np.asarray(self.children_left, dtype=np.int64))
        object.__setattr__(self, "children_right", np.asarray(self.children_right, dtype=np.int64))
        object.__setattr__(self, "n_samples", np.asarray(self.n_samples, dtype=np.int64))
        object.__setattr__(
            self, "value_interfering", np.asarray(self.value_interfering, dtype=np.float64)
        )
        object.__setattr__(self, "value_total", np.asarray(self.value_total, dtype=np.float64))
        object.__setattr__(self, "interfering", np.asarray(self.interfering, dtype=np.bool_))
        internal = self.children_left >= 0
        bad_child = (self.children_left >= n) | (self.children_right >= n)
        if np.any(bad_child) or np.any(internal != (self.children_right >= 0)):
            raise VizError("tree children must be node ids below n_nodes, both -1 at leaves")
        columns = self.feature[internal]
        if np.any((columns < 0) | (columns >= len(self.feature_names))):
            raise VizError(
                f"tree tests a column outside its {len(self.feature_names)} feature names"
            )

    @property
    def n_nodes(self) -> int:
        """Number of nodes."""
        return int(self.children_left.shape[0])

    def is_leaf(self, node: int) -> bool:
        """Whether ``node`` is a leaf."""
        return bool(self.children_left[node] < 0)

    @classmethod
    def from_estimator(cls, estimator: Any, feature_names: Sequence[str]) -> TreeView:
        """Read a fitted scikit-learn ``DecisionTreeClassifier`` trained on boolean labels."""
        if not hasattr(estimator, "tree_"):
            raise VizError(f"expected a fitted decision tree, got {type(estimator).__name__}")
        tree = estimator.tree_
        classes = np.asarray(estimator.classes_)
        value = np.asarray(tree.value[:, 0, :], dtype=np.float64)
        # Recent scikit-learn stores class fractions, older versions weighted counts.
        fractions = value / np.maximum(value.sum(axis=1, keepdims=True), 1e-300)
        total = np.asarray(tree.weighted_n_node_samples, dtype=np.float64)
        true_columns = np.flatnonzero(classes.astype(bool))
        share = fractions[:, true_columns[0]] if true_columns.size else np.zeros(value.shape[0])
        return cls(
            feature_names=tuple(feature_names),
            feature=np.asarray(tree.feature),
            threshold=np.asarray(tree.threshold),
            children_left=np.asarray(tree.children_left),
            children_right=np.asarray(tree.children_right),
            n_samples=np.asarray(tree.n_node_samples),
            value_interfering=share * total,
            value_total=total,
            interfering=classes[np.argmax(value, axis=1)].astype(bool),
        )

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], where: str = "tree") -> TreeView:
        """Read the run-record form (the keys of :meth:`to_dict`); errors name ``where``."""
        if not isinstance(data, Mapping):
            raise VizError(f"{where}: a tree must be a JSON object, got {type(data).__name__}")
        missing = [k for k in _TREE_KEYS if k not in data]
        if missing:
            raise VizError(f"{where}: tree lacks {', '.join(missing)}")
        try:
            return cls(**{k: data[k] for k in _TREE_KEYS})
        except (TypeError, ValueError) as exc:
            raise VizError(f"{where}: malformed tree ({exc})") from None
        except VizError as exc:
            raise VizError(f"{where}: {exc}") from None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (the run-record ``TREE``)."""
        return {
            "feature_names": list(self.feature_names),
            "feature": self.feature.tolist(),
            "threshold": self.threshold.tolist(),
            "children_left": self.children_left.tolist(),
            "children_right": self.children_right.tolist(),
            "n_samples": self.n_samples.tolist(),
            "value_interfering": self.value_interfering.tolist(),
            "value_total": self.value_total.tolist(),
            "interfering": self.interfering.tolist(),
        }

    def subtree_leaves(self, node: int) -> list[int]:
        """Leaf ids under ``node`` (itself when a leaf), left first."""
        leaves: list[int] = []
        stack = [node]
        while stack:
            current = stack.pop()
            if self.is_leaf(current):
                leaves.append(current)
            else:
                stack.append(int(self.children_right[current]))
                stack.append(int(self.children_left[current]))
        return leaves

    def check_path(self, path: Sequence[int], what: str) -> None:
        """Raise when ``path`` is not a root-to-leaf path of this tree."""
        if not path:
            return
        if path[0] != 0:
            raise VizError(f"{what} must start at the root (node 0), got {list(path)}")
        for parent, child in itertools.pairwise(path):
            if not 0 <= parent < self.n_nodes or child not in (
                self.children_left[parent],
                self.children_right[parent],
            ):
                raise VizError(f"{what} {list(path)}: node {child} is not a child of {parent}")
        if not self.is_leaf(path[-1]):
            raise VizError(f"{what} {list(path)} does not end at a leaf")


@dataclass(frozen=True, eq=False)
class TreeDrawing:
    """A tree figure and what it shows.

    Parameters
    ----------
    path : Path
        The PNG written.
    drawn_nodes : tuple of int
        Node ids drawn as boxes (internal nodes, leaves and summarised subtrees), in draw order.
    bold_nodes : tuple of int
        The bold path, root first (the decision path given).
    summarised : dict of int to (int, int)
        Subtree root -> (leaves below it, interfering leaves below it), for every summary box.
    labels : dict of int to str
        The text of every drawn box.
    positions : dict of int to (float, float)
        Box centres in data coordinates (x: terminal order, y: minus the depth).
    """

    path: Path
    drawn_nodes: tuple[int, ...]
    bold_nodes: tuple[int, ...]
    summarised: dict[int, tuple[int, int]]
    labels: dict[int, str]
    positions: dict[int, tuple[float, float]]


def _node_label(tree: TreeView, node: int) -> str:
    n = int(tree.n_samples[node])
    if tree.is_leaf(node):
        total = float(tree.value_total[node])
        share = float(tree.value_interfering[node]) / total if total > 0 else 0.0
        name = "Interfering" if tree.interfering[node] else "Not interfering"
        return f"{name}\nn = {n}, {100 * share:.0f}% int."
    column = int(tree.feature[node])
    test = f"{tree.feature_names[column]} <= {format_number(float(tree.threshold[node]))}"
    return f"{test}\nn = {n}"


def _layout(
    tree: TreeView, max_depth: int, bold: set[int]
) -> tuple[dict[int, tuple[float, float]], dict[int, tuple[int, int]], list[tuple[int, int, str]]]:
    """Box centres, summarised subtrees and drawn edges (parent, child, 'yes'/'no')."""
    positions: dict[int, tuple[float, float]] = {}
    summarised: dict[int, tuple[int, int]] = {}
    edges: list[tuple[int, int, str]] = []
    next_x = [0.0]

    def place(node: int, depth: int) -> float:
        if tree.is_leaf(node):
            x = next_x[0]
            next_x[0] += 1.0
        elif depth >= max_depth and node not in bold:
            leaves = tree.subtree_leaves(node)
            summarised[node] = (len(leaves), int(sum(bool(tree.interfering[k]) for k in leaves)))
            x = next_x[0]
            next_x[0] += 1.0
        else:
            left, right = int(tree.children_left[node]), int(tree.children_right[node])
            x = 0.5 * (place(left, depth + 1) + place(right, depth + 1))
            edges.append((node, left, "yes"))
            edges.append((node, right, "no"))
        positions[node] = (x, -float(depth))
        return x

    place(0, 0)
    return positions, summarised, edges


def plot_tree(
    tree: TreeView,
    bold_path: Sequence[int],
    path: str | Path,
    *,
    title: str = "",
    caption: str = "",
    max_depth: int = 4,
) -> TreeDrawing:
    """Draw a decision tree with one root-to-leaf path bold.

    Parameters
    ----------
    tree : TreeView
        The tree (see :meth:`TreeView.from_estimator` and :meth:`TreeView.from_dict`).
    bold_path : sequence of int
        Node ids from the root to a leaf (the observation's decision path, or the chosen
        counterfactual's leaf path); empty draws nothing bold.
    path : str or Path
        PNG to write.
    title : str
        Figure title (wrapped).
    caption : str
        Text under the tree, e.g. the explanation (wrapped).
    max_depth : int
        Levels drawn in full; deeper subtrees off the bold path become summary boxes.

    Returns
    -------
    TreeDrawing
    """
    if max_depth < 1:
        raise VizError(f"max_depth must be >= 1, got {max_depth}")
    bold_nodes = tuple(int(n) for n in bold_path)
    tree.check_path(bold_nodes, "bold path")
    bold = set(bold_nodes)
    positions, summarised, edges = _layout(tree, max_depth, bold)
    labels = {
        node: (
            f"… {summarised[node][0]} leaves,\n{summarised[node][1]} interfering"
            if node in summarised
            else _node_label(tree, node)
        )
        for node in positions
    }
    n_terminal = 1 + int(max(x for x, _ in positions.values()))
    n_levels = 1 + int(-min(y for _, y in positions.values()))
    width_in = max(6.0, n_terminal * _INCHES_PER_TERMINAL)
    wrap_chars = int(width_in * _CHARS_PER_INCH)
    title_text = wrap_text(title, wrap_chars)
    caption_text = wrap_text(caption, wrap_chars)
    extra_in = 0.25 * (title_text.count("\n") + caption_text.count("\n") + 2)
    height_in = max(3.0, n_levels * _INCHES_PER_LEVEL) + extra_in
    figure = new_figure(width_in, height_in)
    axes = figure.add_axes(
        (
            0.01,
            0.01 + 0.25 * (caption_text.count("\n") + 1) / height_in,
            0.98,
            0.98 - extra_in / height_in,
        )
    )
    axes.set_axis_off()
    axes.set_xlim(-0.55, n_terminal - 0.45)
    axes.set_ylim(-(n_levels - 1) - 0.45, 0.45)
    for parent, child, answer in edges:
        on_path = parent in bold and child in bold
        (x0, y0), (x1, y1) = positions[parent], positions[child]
        axes.plot(
            [x0, x1],
            [y0 - 0.2, y1 + 0.2],
            color="black" if on_path else "#808080",
            linewidth=3.2 if on_path else 1.0,
            zorder=1,
        )
        axes.text(
            0.5 * (x0 + x1),
            0.5 * (y0 + y1),
            answer,
            fontsize=_FONT_SIZE_PT - 1,
            ha="center",
            va="center",
            color="#404040",
            bbox={"boxstyle": "round,pad=0.1", "fc": "white", "ec": "none"},
            zorder=2,
        )
    for node, (x, y) in positions.items():
        on_path = node in bold
        if node in summarised:
            face, edge, text_colour = SUMMARY_COLOUR, "#808080", "black"
        elif tree.is_leaf(node):
            interfering = bool(tree.interfering[node])
            if on_path:
                face = BOLD_INTERFERING_COLOUR if interfering else BOLD_NOT_INTERFERING_COLOUR
                text_colour = "white"
            else:
                face = INTERFERING_COLOUR if interfering else NOT_INTERFERING_COLOUR
                text_colour = "black"
            edge = "black"
        else:
            face, edge, text_colour = "white", "black", "black"
        axes.text(
            x,
            y,
            labels[node],
            fontsize=_FONT_SIZE_PT,
            fontweight="bold" if on_path else "normal",
            ha="center",
            va="center",
            color=text_colour,
            bbox={
                "boxstyle": "square,pad=0.3",
                "fc": face,
                "ec": edge,
                "lw": 2.6 if on_path else 0.8,
            },
            zorder=3,
        )
    if title_text:
        figure.suptitle(title_text, fontsize=_FONT_SIZE_PT + 1.5, y=0.995, va="top")
    if caption_text:
        figure.text(0.01, 0.01, caption_text, fontsize=_FONT_SIZE_PT, ha="left", va="bottom")
    written = save_figure(figure, path)
    drawn = tuple(positions)
    return TreeDrawing(
        path=written,
        drawn_nodes=drawn,
        bold_nodes=bold_nodes,
        summarised=summarised,
        labels=labels,
        positions=positions,
    )


def depth_of(tree: TreeView) -> int:
    """Depth of the tree (0 for a single leaf)."""
    depth = 0
    stack = [(0, 0)]
    while stack:
        node, d = stack.pop()
        depth = max(depth, d)
        if not tree.is_leaf(node):
            stack.append((int(tree.children_left[node]), d + 1))
            stack.append((int(tree.children_right[node]), d + 1))
    return depth
