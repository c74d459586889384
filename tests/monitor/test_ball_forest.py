"""The per-(v_r, lane) forest of the compiled index answers exactly as the single tree does.

The monitor's samples share a few ``(v_r, lane)`` values (the training grid's cells), so with
``full_space_forest`` the full-space ball and the full-space nearest samples walk one tree per
cell. Every case here is checked against the brute-force definitions and against the same
index without the forest, on data with large cells, cells too small for a tree of their own
(they share one), ties at the radius, a buffer and a rebuild.
"""

from __future__ import annotations

import pickle

import numpy as np
import pytest
from monitor_synthetic import GRID, synthetic_samples

from interpnav.monitor import InterferenceMonitor
from interpnav.monitor.ball_index import CompiledBallIndex
from interpnav.monitor.compiled import enabled as compiled_path_enabled

pytestmark = pytest.mark.skipif(not compiled_path_enabled(), reason="the forest is a numba path")

N_HUMAN = 7
K = 9


def cell_data(
    rng: np.random.Generator, sizes: dict[tuple[float, float], int]
) -> tuple[np.ndarray, np.ndarray]:
    """Human coordinates on a half-unit lattice (exact sums, many points on the sphere) and
    the two robot coordinates fixed per cell, ``sizes`` points per cell, shuffled."""
    blocks = []
    for (v, lane), n in sizes.items():
        block = np.empty((n, K))
        block[:, :N_HUMAN] = rng.integers(-3, 4, size=(n, N_HUMAN)) * 0.5
        block[:, N_HUMAN] = v
        block[:, N_HUMAN + 1] = lane
        blocks.append(block)
    points = np.concatenate(blocks)[rng.permutation(sum(sizes.values()))]
    return points, rng.integers(0, 6, size=points.shape[0])


def brute_full(points: np.ndarray, q: np.ndarray, r: float) -> np.ndarray:
    total = np.zeros(points.shape[0])
    for j in range(K):
        total += (points[:, j] - q[j]) ** 2
    return np.flatnonzero(total <= r * r)


def brute_nearest(points: np.ndarray, q: np.ndarray, k: int) -> np.ndarray:
    total = np.zeros(points.shape[0])
    for j in range(K):
        d = points[:, j] - q[j]
        total += d * d
    return np.sort(np.lexsort((np.arange(points.shape[0]), total))[:k])


def queries(points: np.ndarray, rng: np.random.Generator, n: int) -> list[np.ndarray]:
    """Queries on cells (as the what-if asks), between cells, and off the lattice."""
    out = []
    for i in range(n):
        q = points[rng.integers(points.shape[0])].copy()
        if i % 3 == 1:
            q[N_HUMAN:] += rng.uniform(-0.6, 0.6, size=K - N_HUMAN)
        if i % 3 == 2:
            q[:N_HUMAN] += rng.normal(0.0, 0.3, size=N_HUMAN)
        out.append(q)
    return out


SIZES = {
    (0.0, 0.0): 700,
    (0.0, 1.0): 500,
    (1.0, 0.0): 400,
    (1.0, 1.0): 300,
    # Too small for a tree of their own (8 leaves of 16): they share one.
    (0.5, 0.5): 60,
    (2.0, -1.0): 20,
}


def test_forest_groups_large_cells_and_pools_the_small_ones() -> None:
    points, codes = cell_data(np.random.default_rng(0), SIZES)
    index = CompiledBallIndex(points, codes, 6, N_HUMAN, 16, full_space_forest=True)
    assert index.n_forest_trees == 5
    plain = CompiledBallIndex(points, codes, 6, N_HUMAN, 16)
    assert plain.n_forest_trees == 1
    assert index.nbytes > plain.nbytes
    # One cell only, or continuous robot coordinates: no forest, the single tree serves.
    one_cell, one_codes = cell_data(np.random.default_rng(1), {(0.0, 0.0): 900})
    alone = CompiledBallIndex(one_cell, one_codes, 6, N_HUMAN, 16, full_space_forest=True)
    assert alone.n_forest_trees == 1


@pytest.mark.parametrize("leaf_size", [1, 16])
def test_forest_balls_and_nearest_equal_brute_force(leaf_size: int) -> None:
    rng = np.random.default_rng(2)
    points, codes = cell_data(rng, SIZES)
    index = CompiledBallIndex(points, codes, 6, N_HUMAN, leaf_size, full_space_forest=True)
    plain = CompiledBallIndex(points, codes, 6, N_HUMAN, leaf_size)
    found = 0
    for q in queries(points, rng, 60):
        for r in (0.0, 1.0, 1.5, 2.5):
            expected = brute_full(points, q, r)
            found += expected.size
            np.testing.assert_array_equal(index.query_full(q, r), expected)
            np.testing.assert_array_equal(plain.query_full(q, r), expected)
            np.testing.assert_array_equal(index.query(q, r)[2], expected)
        for k in (1, 7, 50):
            expected = brute_nearest(points, q, k)
            np.testing.assert_array_equal(index.nearest(q, k), expected)
            np.testing.assert_array_equal(plain.nearest(q, k), expected)
    assert found > 1000  # the balls are not empty: the comparison means something


def test_forest_with_a_buffer_a_rebuild_and_a_pickle() -> None:
    rng = np.random.default_rng(3)
    points, codes = cell_data(rng, SIZES)
    index = CompiledBallIndex(points, codes, 6, N_HUMAN, 16, full_space_forest=True)
    # Added samples: some in the cells, some off the grid (what online learning records).
    for m, rebuilds in ((40, 0), (1500, 1)):
        added, added_codes = cell_data(rng, {(0.0, 1.0): m // 2, (0.37, 0.81): m - m // 2})
        index.add(added, added_codes)
        points = np.concatenate([points, added])
        assert index.rebuilds == rebuilds
        for q in queries(points, rng, 30):
            np.testing.assert_array_equal(index.query_full(q, 1.5), brute_full(points, q, 1.5))
            np.testing.assert_array_equal(index.nearest(q, 20), brute_nearest(points, q, 20))
    # After the rebuild the off-grid cell is large enough for a tree of its own.
    assert index.n_forest_trees == 6
    copy = pickle.loads(pickle.dumps(index))
    for q in queries(points, rng, 10):
        np.testing.assert_array_equal(copy.query_full(q, 1.5), index.query_full(q, 1.5))


def assert_positions(index: CompiledBallIndex, q: np.ndarray, r: float) -> int:
    """The positions of :meth:`query_full_positions` point back at the rows it returns."""
    rows, positions = index.query_full_positions(q, r)
    np.testing.assert_array_equal(rows, index.query_full(q, r))
    in_tree = rows < index.n_tree
    np.testing.assert_array_equal(index.walk_order[positions[in_tree]], rows[in_tree])
    np.testing.assert_array_equal(positions[~in_tree], rows[~in_tree])
    # The monitor's unchecked form leaves the same answer in the index's buffers.
    n_full = index.query_full_unchecked(q, r * r)
    np.testing.assert_array_equal(index.last_rows[:n_full], rows)
    np.testing.assert_array_equal(index.last_positions[:n_full], positions)
    return int(rows.size)


@pytest.mark.parametrize("forest", [True, False])
def test_walk_positions_address_the_rows(forest: bool) -> None:
    rng = np.random.default_rng(4)
    points, codes = cell_data(rng, SIZES)
    index = CompiledBallIndex(points, codes, 6, N_HUMAN, 16, full_space_forest=forest)
    found = sum(assert_positions(index, q, 2.0) for q in queries(points, rng, 20))
    added, added_codes = cell_data(rng, {(0.0, 0.0): 30})
    index.add(added, added_codes)
    points = np.concatenate([points, added])
    found += sum(assert_positions(index, q, 2.0) for q in queries(points, rng, 20))
    assert index.n_buffered == 30 and found > 500


def test_whatif_monitor_reads_local_sets_in_walk_order() -> None:
    """The what-if monitor's copies in walk order give the local sets' rows exactly, before
    and after additions (buffered, then a rebuild that renews the copies)."""
    monitor = InterferenceMonitor(random_state=0, correction="whatif").fit(
        synthetic_samples(10_000, 5), GRID
    )
    assert monitor.store_.index.n_forest_trees > 1
    rng = np.random.default_rng(5)
    checked = 0
    for extra in (0, 40, 3000):  # 3,000 > 1% of 10,040: a rebuild
        if extra:
            monitor.add_samples(synthetic_samples(extra, 6 + extra))
            monitor.store_.index.wait()  # the rebuild runs in a thread: check its structures
        rows = monitor.attributes_[rng.integers(monitor.n_samples_, size=25)]
        for row in rows:
            indices, _, positions = monitor.trees_.local_set(row)
            if positions is None:  # expanded to the nearest: read by row
                continue
            local = monitor.trees_.local_tree(row, indices, positions)
            np.testing.assert_array_equal(local.x, monitor.attributes_[indices])
            np.testing.assert_array_equal(local.y, monitor.interfering_[indices])
            assert local.n_true == np.count_nonzero(monitor.interfering_[indices])
            assert (local.tree is None) == (local.n_true in (0, local.y.size))
            # And by row, as the tree-correction monitor reads them: the same tree too.
            by_row = monitor.trees_.local_tree(row, indices, None)
            np.testing.assert_array_equal(by_row.x, local.x)
            np.testing.assert_array_equal(by_row.y, local.y)
            assert by_row.path == local.path and by_row.box == local.box
            if local.tree is not None:
                assert by_row.tree is not None
                np.testing.assert_array_equal(
                    by_row.tree.tree_.threshold, local.tree.tree_.threshold
                )
            checked += 1
    assert monitor.store_.index.rebuilds == 1 and checked > 40
