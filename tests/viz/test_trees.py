"""Tree figures: the bold path is the decision path, deep subtrees are summarised correctly."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from sklearn.tree import DecisionTreeClassifier

from interpnav.io.run_dir import tree_to_dict
from interpnav.monitor import InterferenceMonitor
from interpnav.monitor.rules import format_number
from interpnav.types import ATTRIBUTE_NAMES, RobotState, TrackedHuman
from interpnav.viz import TreeView, VizError, plot_tree
from interpnav.viz.trees import depth_of

MIN_PNG_BYTES = 10_000


def _check_png(path: Path, min_width: int = 400, min_height: int = 250) -> tuple[int, int]:
    assert path.is_file()
    assert path.stat().st_size > MIN_PNG_BYTES
    with Image.open(path) as image:
        assert image.format == "PNG"
        width, height = image.size
    assert width >= min_width and height >= min_height
    return width, height


def _crossing_prediction(monitor: InterferenceMonitor):  # type: ignore[no-untyped-def]
    robot = RobotState(position=np.zeros(2), heading=0.0, velocity=np.array([0.6, 0.0]))
    human = TrackedHuman(human_id=3, position=np.array([2.5, 3.0]), velocity=np.array([0, -1.0]))
    decision = monitor.decide(robot, [human])
    (prediction,) = decision.predictions
    assert prediction.tree is not None, "the fixture observation must have a two-class local set"
    return decision, prediction


def _deep_tree(seed: int = 0) -> tuple[DecisionTreeClassifier, np.ndarray]:
    """An unpruned tree on noisy data (deep), and its training points."""
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(400, 3)).astype(np.float32)
    y = (x[:, 0] + 0.3 * rng.normal(size=400)) > 0
    return DecisionTreeClassifier(random_state=0).fit(x, y), x


def test_tree_view_matches_the_run_record_form(monitor: InterferenceMonitor) -> None:
    _, prediction = _crossing_prediction(monitor)
    mine = TreeView.from_estimator(prediction.tree, ATTRIBUTE_NAMES)
    theirs = TreeView.from_dict(tree_to_dict(prediction.tree, ATTRIBUTE_NAMES))
    for name in ("feature", "children_left", "children_right", "n_samples", "interfering"):
        np.testing.assert_array_equal(getattr(mine, name), getattr(theirs, name))
    internal = mine.children_left >= 0
    np.testing.assert_allclose(mine.threshold[internal], theirs.threshold[internal])
    np.testing.assert_allclose(mine.value_interfering, theirs.value_interfering)
    np.testing.assert_allclose(mine.value_total, theirs.value_total)
    again = TreeView.from_dict(mine.to_dict())
    np.testing.assert_array_equal(again.threshold, mine.threshold)


def test_bold_path_is_the_observation_decision_path(
    monitor: InterferenceMonitor, tmp_path: Path
) -> None:
    _, prediction = _crossing_prediction(monitor)
    tree = TreeView.from_estimator(prediction.tree, ATTRIBUTE_NAMES)
    drawing = plot_tree(tree, prediction.decision_path, tmp_path / "tree.png", max_depth=2)
    _check_png(drawing.path)
    assert drawing.bold_nodes == prediction.decision_path
    assert drawing.bold_nodes[-1] == prediction.leaf_id
    # The whole path is drawn even below max_depth, and none of it is summarised.
    assert set(prediction.decision_path) <= set(drawing.drawn_nodes)
    assert not set(prediction.decision_path) & set(drawing.summarised)
    for node in prediction.decision_path[:-1]:
        column = int(tree.feature[node])
        test = f"{ATTRIBUTE_NAMES[column]} <= {format_number(float(tree.threshold[node]))}"
        assert drawing.labels[node].splitlines()[0] == test
        assert drawing.labels[node].splitlines()[1] == f"n = {tree.n_samples[node]}"
    leaf_class = "Interfering" if prediction.interfering else "Not interfering"
    assert drawing.labels[prediction.leaf_id].splitlines()[0] == leaf_class


def test_deep_tree_is_summarised_below_the_depth(tmp_path: Path) -> None:
    estimator, x = _deep_tree()
    tree = TreeView.from_estimator(estimator, ("a", "b", "c"))
    assert depth_of(tree) > 5
    paths = estimator.decision_path(x)
    deepest = int(np.argmax(np.diff(paths.indptr)))
    path = [int(n) for n in paths[deepest].indices]
    assert len(path) - 1 > 3
    drawing = plot_tree(tree, path, tmp_path / "deep.png", max_depth=3)
    _check_png(drawing.path)
    assert drawing.bold_nodes == tuple(path)
    all_leaves = {int(n) for n in np.flatnonzero(tree.children_left < 0)}
    drawn_leaves = {n for n in drawing.drawn_nodes if tree.is_leaf(n)}
    summarised_leaves: set[int] = set()
    for node, (n_leaves, n_interfering) in drawing.summarised.items():
        below = set(tree.subtree_leaves(node))
        assert n_leaves == len(below)
        assert n_interfering == sum(bool(tree.interfering[k]) for k in below)
        assert drawing.labels[node] == f"… {n_leaves} leaves,\n{n_interfering} interfering"
        summarised_leaves |= below
    assert drawing.summarised
    # Every leaf is shown exactly once: drawn, or counted in one summary box.
    assert drawn_leaves | summarised_leaves == all_leaves
    assert not drawn_leaves & summarised_leaves
    # Off the bold path nothing is drawn deeper than max_depth.
    on_path = set(path)
    for node, (_, y) in drawing.positions.items():
        parent_on_path = any(
            node in (tree.children_left[p], tree.children_right[p]) for p in on_path
        )
        if node not in on_path and not parent_on_path:
            assert -y <= 3


def test_a_path_that_is_not_in_the_tree_is_refused(tmp_path: Path) -> None:
    tree = TreeView.from_estimator(_deep_tree()[0], ("a", "b", "c"))
    with pytest.raises(VizError, match="not a child"):
        plot_tree(tree, [0, 99999], tmp_path / "x.png")
    with pytest.raises(VizError, match="start at the root"):
        plot_tree(tree, [1, 2], tmp_path / "x.png")
    with pytest.raises(VizError, match="does not end at a leaf"):
        plot_tree(tree, [0], tmp_path / "x.png")


def test_malformed_record_tree_names_where(monitor: InterferenceMonitor) -> None:
    _, prediction = _crossing_prediction(monitor)
    data = TreeView.from_estimator(prediction.tree, ATTRIBUTE_NAMES).to_dict()
    del data["threshold"]
    with pytest.raises(VizError, match=r"decisions\.jsonl line 4: tree lacks threshold"):
        TreeView.from_dict(data, "decisions.jsonl line 4")
    data = TreeView.from_estimator(prediction.tree, ATTRIBUTE_NAMES).to_dict()
    data["n_samples"] = data["n_samples"][:-1]
    with pytest.raises(VizError, match="n_samples has"):
        TreeView.from_dict(data, "here")
