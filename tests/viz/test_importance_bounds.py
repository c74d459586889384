"""Attribute importance (Fig. 3) and the bounds before and after learning (Figs. 5d, 5e)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from scipy.spatial import ConvexHull

from interpnav.cli import main
from interpnav.monitor import InterferenceMonitor
from interpnav.types import ATTRIBUTE_INDEX, ATTRIBUTE_NAMES, SampleBatch
from interpnav.viz import (
    VizError,
    attribute_importance,
    local_bounds,
    plot_attribute_importance,
    plot_bounds_before_after,
)

N_TREES = 30


def test_importance_is_the_mean_of_the_local_trees_as_shares(samples: SampleBatch) -> None:
    result = attribute_importance(samples, n_trees=N_TREES, seed=3)
    assert result.per_tree.shape == (N_TREES, len(ATTRIBUTE_NAMES))
    np.testing.assert_allclose(result.per_tree.sum(axis=1), 1.0)
    np.testing.assert_allclose(result.mean, result.per_tree.mean(axis=0))
    assert result.share.sum() == pytest.approx(1.0)
    np.testing.assert_allclose(result.share, result.mean / result.mean.sum())
    assert result.draws >= N_TREES
    # Each tree is the monitor's local tree of the dataset row it was drawn for.
    monitor = InterferenceMonitor(random_state=np.random.default_rng(3)).fit(samples)
    index = int(result.observation_index[0])
    tree = monitor.predict(samples.attributes[index])[0].tree
    assert tree is not None
    assert result.per_tree.shape[1] == tree.feature_importances_.shape[0]
    assert result.attribute_names == ATTRIBUTE_NAMES


def test_importance_is_reproducible_and_seed_dependent(samples: SampleBatch) -> None:
    a = attribute_importance(samples, n_trees=10, seed=1)
    b = attribute_importance(samples, n_trees=10, seed=1)
    c = attribute_importance(samples, n_trees=10, seed=2)
    np.testing.assert_array_equal(a.per_tree, b.per_tree)
    np.testing.assert_array_equal(a.observation_index, b.observation_index)
    assert not np.array_equal(a.observation_index, c.observation_index)


def test_importance_refuses_one_class_data(samples: SampleBatch) -> None:
    only_safe = samples.subset(~samples.interfering)
    with pytest.raises(VizError, match="one class"):
        attribute_importance(only_safe, n_trees=5)
    with pytest.raises(VizError, match="n_trees"):
        attribute_importance(samples, n_trees=0)


def test_importance_figure_and_command(
    samples: SampleBatch, dataset_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    result = attribute_importance(samples, n_trees=10, seed=0)
    png = plot_attribute_importance(result, tmp_path / "importance.png")
    with Image.open(png) as image:
        assert image.size[0] > 500 and image.size[1] > 300
    out = tmp_path / "cli.png"
    status = main(["dataset", "importance", str(dataset_dir), "--trees", "10", "--out", str(out)])
    assert status == 0
    printed = capsys.readouterr().out
    for name, share in zip(ATTRIBUTE_NAMES, result.share, strict=True):
        # The command on the same data and seed prints the same shares.
        assert any(
            line.split()[0] == name and line.split()[-1] == f"{100 * share:.1f}%"
            for line in printed.splitlines()
            if line.strip()
        )
    assert out.is_file() and out.stat().st_size > 10_000


def _split_far_corner(samples: SampleBatch) -> tuple[SampleBatch, SampleBatch, np.ndarray]:
    """An observation at the dataset's largest dx, the data before without that corner."""
    dx = samples.attributes[:, ATTRIBUTE_INDEX["dx"]]
    observation = samples.attributes[int(np.argmax(dx))].copy()
    corner = dx >= np.quantile(dx, 0.97)
    return samples.subset(~corner), samples.subset(corner), observation


def test_bounds_before_and_after_learning(samples: SampleBatch, tmp_path: Path) -> None:
    before_data, learned, observation = _split_far_corner(samples)
    before, after = local_bounds(before_data, learned, observation)
    columns = [ATTRIBUTE_INDEX[a] for a in ("dx", "dy", "d_dot")]
    np.testing.assert_array_equal(before.observation, observation[columns])
    # Before: the observation's dx is beyond every sample; after, it is a sample itself.
    assert before.outside_bounds and before.outside_view_bounds
    assert not after.outside_bounds and not after.outside_view_bounds
    assert np.any(np.all(after.points == observation[columns], axis=1))
    learned_view = learned.attributes[:, columns]
    assert not np.any((before.points[:, None, :] == learned_view[None, :, :]).all(axis=2))
    # The hull drawn is the hull of the points drawn; its vertices span their bounding box.
    for view in (before, after):
        hull = ConvexHull(view.points)
        assert set(view.hull_vertices.tolist()) == set(hull.vertices.tolist())
        vertices = view.points[view.hull_vertices]
        np.testing.assert_array_equal(vertices.min(axis=0), view.points.min(axis=0))
        np.testing.assert_array_equal(vertices.max(axis=0), view.points.max(axis=0))
    figure = plot_bounds_before_after(before, after, tmp_path / "bounds.png")
    with Image.open(figure.path) as image:
        assert image.size[0] > 800 and image.size[1] > 350
    assert figure.path.stat().st_size > 30_000


def test_bounds_view_needs_three_known_attributes(samples: SampleBatch) -> None:
    before_data, learned, observation = _split_far_corner(samples)
    with pytest.raises(VizError, match="3 attributes"):
        local_bounds(before_data, learned, observation, attributes=("dx", "dy"))
    with pytest.raises(VizError, match="unknown attribute"):
        local_bounds(before_data, learned, observation, attributes=("dx", "dy", "speed"))
    with pytest.raises(VizError, match="8 attributes"):
        local_bounds(before_data, learned, observation[:5])


def test_default_view_shows_the_attribute_that_was_out_of_bounds(samples: SampleBatch) -> None:
    lane = samples.attributes[:, ATTRIBUTE_INDEX["lane"]]
    # The data before hold no sample in the top lane; the observation drives in it.
    top = lane == lane.max()
    observation = samples.attributes[np.flatnonzero(top)[0]].copy()
    before, after = local_bounds(samples.subset(~top), samples.subset(top), observation)
    assert "lane" in before.outside_attributes
    assert not set(before.outside_attributes) & {"dx", "dy", "d_dot"}
    assert before.attributes == ("dx", "dy", before.outside_attributes[0])
    assert after.attributes == before.attributes
    assert after.outside_attributes == ()
    explicit, _ = local_bounds(
        samples.subset(~top), samples.subset(top), observation, attributes=("dx", "dy", "d_dot")
    )
    assert explicit.attributes == ("dx", "dy", "d_dot") and explicit.outside_bounds
