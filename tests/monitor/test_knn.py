"""The k nearest samples have one exact definition, and both indexes follow it.

Samples are ordered by (squared distance summed coordinate by coordinate in column order in
float64, row) and the first k are taken, returned as ascending rows. Every case is checked
against a brute-force lexsort of that key over every sample, for
``CompiledBallIndex.nearest`` (numba kernel and numpy path) and ``BufferedIndex.nearest``.
"""

from __future__ import annotations

import pickle
from collections.abc import Callable

import numpy as np
import pytest
from scipy.spatial import cKDTree

from interpnav.monitor.ball_index import BallIndexError, CompiledBallIndex
from interpnav.monitor.compiled import enabled as compiled_path_enabled
from interpnav.monitor.neighbourhood import BufferedIndex, NeighbourhoodError, exact_nearest
from interpnav.types import InterpnavError

#: Both paths of CompiledBallIndex; the compiled one only where numba is installed.
PATHS = [
    pytest.param(True, marks=pytest.mark.skipif(not compiled_path_enabled(), reason="no numba")),
    False,
]


def brute_nearest(points: np.ndarray, q: np.ndarray, k: int, n_coords: int) -> np.ndarray:
    """The definition itself: lexsort of (column-order squared sum, row) over every sample."""
    total = np.zeros(points.shape[0])
    for j in range(n_coords):
        d = points[:, j] - q[j]
        total += d * d
    order = np.lexsort((np.arange(points.shape[0]), total))
    return np.sort(order[:k]).astype(np.int64)


def lattice(n: int, k: int, rng: np.random.Generator) -> np.ndarray:
    """Points on a half-unit lattice of few values: many duplicates and exact equal sums."""
    return rng.integers(-2, 3, size=(n, k)) * 0.5


def queries(points: np.ndarray, rng: np.random.Generator, n_queries: int) -> list[np.ndarray]:
    """On samples (ties with their duplicates), near them, on the lattice and far outside."""
    n, k = points.shape
    out = []
    for trial in range(n_queries):
        kind = trial % 4
        if kind == 0:
            out.append(points[rng.integers(n)].copy())
        elif kind == 1:
            out.append(points[rng.integers(n)] + rng.normal(0.0, 0.3, size=k))
        elif kind == 2:
            out.append(rng.integers(-3, 4, size=k) * 0.5)
        else:
            out.append(rng.normal(size=k) * 40.0)
    return out


def ks_for(n: int, rng: np.random.Generator) -> list[int]:
    """k = 1, a few middling ones, k near n, k = n and k > n."""
    return sorted({1, 2, 7, 50, max(1, n - 1), n, n + 5, int(rng.integers(1, n + 1))})


def check_all(
    index: CompiledBallIndex,
    buffered_full: BufferedIndex,
    buffered_human: BufferedIndex,
    points: np.ndarray,
    n_human: int,
    rng: np.random.Generator,
    n_queries: int,
) -> None:
    """Every index, in both spaces, equals the brute force on every query and k."""
    n = points.shape[0]
    for q in queries(points, rng, n_queries):
        for k in ks_for(n, rng):
            want_full = brute_nearest(points, q, k, points.shape[1])
            want_human = brute_nearest(points, q, k, n_human)
            got = index.nearest(q, k)
            assert got.dtype == np.int64 and got.shape == (min(k, n),)
            np.testing.assert_array_equal(got, want_full)
            np.testing.assert_array_equal(index.nearest(q, k, human_space=True), want_human)
            np.testing.assert_array_equal(
                index.nearest(q[:n_human], k, human_space=True), want_human
            )
            np.testing.assert_array_equal(buffered_full.nearest(q, k), want_full)
            np.testing.assert_array_equal(buffered_human.nearest(q[:n_human], k), want_human)


@pytest.mark.parametrize("compiled", PATHS)
@pytest.mark.parametrize(
    ("n", "k", "n_human", "leaf_size"),
    [(3000, 9, 7, 32), (700, 9, 7, 1), (400, 3, 1, 4), (120, 4, 4, 8), (1, 9, 7, 32), (2, 5, 2, 1)],
)
def test_nearest_equals_brute_force(
    compiled: bool, n: int, k: int, n_human: int, leaf_size: int
) -> None:
    rng = np.random.default_rng(100 * n + k)
    for points in (rng.normal(size=(n, k)), lattice(n, k, rng)):
        index = CompiledBallIndex(
            points, np.zeros(n, dtype=np.int64), 1, n_human, leaf_size, compiled=compiled
        )
        assert index.compiled == (compiled and compiled_path_enabled())
        check_all(
            index,
            BufferedIndex(points),
            BufferedIndex(np.ascontiguousarray(points[:, :n_human])),
            points,
            n_human,
            rng,
            24,
        )


@pytest.mark.parametrize("compiled", PATHS)
def test_equidistant_duplicates_go_to_the_lowest_rows(compiled: bool) -> None:
    # Ten copies of one point at rows 3, 13, ..., 93 among far-away others: the 4 nearest of a
    # query on it are its 4 lowest copies, whatever order a tree walk meets them in.
    rng = np.random.default_rng(5)
    points = rng.normal(size=(100, 3)) + 20.0
    copies = np.arange(3, 100, 10)
    points[copies] = [1.0, 2.0, 3.0]
    expected = copies[:4]
    for leaf_size in (1, 3, 32):
        index = CompiledBallIndex(
            points, np.zeros(100, dtype=np.int64), 1, 2, leaf_size, compiled=compiled
        )
        np.testing.assert_array_equal(index.nearest(np.array([1.0, 2.0, 3.0]), 4), expected)
        np.testing.assert_array_equal(
            index.nearest(np.array([1.0, 2.0]), 4, human_space=True), expected
        )
    np.testing.assert_array_equal(
        BufferedIndex(points).nearest(np.array([1.0, 2.0, 3.0]), 4), expected
    )


@pytest.mark.parametrize("compiled", PATHS)
def test_the_column_order_sum_decides_between_equally_distant_points(compiled: bool) -> None:
    # The six orderings of three coordinates are equally far from 0 in exact arithmetic, but
    # their float sums in column order differ in the last bits: the nearest is the ordering
    # with the smallest such sum (the lowest row among equal sums), not what another summation
    # order, or scipy's arithmetic, would pick.
    rng = np.random.default_rng(17)
    checked = 0
    for _ in range(200):
        a, b, c = rng.uniform(0.1, 1.0, size=3)
        perms = np.array([[a, b, c], [a, c, b], [b, a, c], [b, c, a], [c, a, b], [c, b, a]])
        sums = [(x * x + y * y) + z * z for x, y, z in perms]
        if len(set(sums)) < 2:
            continue
        checked += 1
        points = np.concatenate([perms, rng.normal(size=(30, 3)) + 5.0])
        expected = int(np.lexsort((np.arange(6), sums))[0])
        index = CompiledBallIndex(points, np.zeros(36, dtype=np.int64), 1, 3, 1, compiled=compiled)
        np.testing.assert_array_equal(index.nearest(np.zeros(3), 1), [expected])
        np.testing.assert_array_equal(BufferedIndex(points).nearest(np.zeros(3), 1), [expected])
        two = np.sort(np.lexsort((np.arange(6), sums))[:2])
        np.testing.assert_array_equal(index.nearest(np.zeros(3), 2), two)
    assert checked > 50


@pytest.mark.parametrize("compiled", PATHS)
def test_nearest_with_rows_in_the_buffer(compiled: bool) -> None:
    rng = np.random.default_rng(3)
    n, k, n_human = 1500, 9, 7
    points = lattice(n, k, rng)
    index = CompiledBallIndex(
        points, np.zeros(n, dtype=np.int64), 1, n_human, 16, compiled=compiled
    )
    buffered_full = BufferedIndex(points)
    buffered_human = BufferedIndex(np.ascontiguousarray(points[:, :n_human]))
    for m, rebuilds in ((10, 0), (300, 0), (900, 1), (5, 1)):
        new_points = lattice(m, k, rng)
        # Duplicates of tree rows: equal keys across tree and buffer, the tree's lower rows win.
        new_points[: m // 2] = points[rng.integers(points.shape[0], size=m // 2)]
        index.add(new_points, np.zeros(m, dtype=np.int64))
        buffered_full.add(new_points)
        buffered_human.add(np.ascontiguousarray(new_points[:, :n_human]))
        points = np.concatenate([points, new_points])
        assert index.rebuilds == rebuilds and buffered_full.rebuilds == rebuilds
        # Buffered rows at every step but the one that merged them into the trees.
        assert index.n_buffered == buffered_full.n_buffered
        assert (index.n_buffered > 0) == (m != 900)
        check_all(index, buffered_full, buffered_human, points, n_human, rng, 8)


def test_nearest_of_an_index_whose_rows_are_all_buffered() -> None:
    # BufferedIndex with an empty tree: the buffer alone answers.
    rng = np.random.default_rng(4)
    points = lattice(60, 3, rng)
    buffered = BufferedIndex(np.zeros((0, 3)))
    buffered.add(points)
    for q in queries(points, rng, 12):
        for k in (1, 10, 60, 70):
            np.testing.assert_array_equal(buffered.nearest(q, k), brute_nearest(points, q, k, 3))


@pytest.mark.parametrize("compiled", PATHS)
def test_a_pickled_index_finds_the_same_nearest(compiled: bool) -> None:
    rng = np.random.default_rng(21)
    points = lattice(3000, 9, rng)
    index = CompiledBallIndex(
        points[:2500], np.zeros(2500, dtype=np.int64), 1, 7, compiled=compiled
    )
    index.add(points[2500:], np.zeros(500, dtype=np.int64))
    if not compiled:
        index.nearest(points[0], 3)  # its lazily built full-space tree goes into the pickle
    copy = pickle.loads(pickle.dumps(index))
    assert copy.compiled == index.compiled and copy.n_buffered == 500
    for q in queries(points, rng, 12):
        for k in (1, 50, 3000):
            np.testing.assert_array_equal(copy.nearest(q, k), brute_nearest(points, q, k, 9))
            np.testing.assert_array_equal(
                copy.nearest(q, k, human_space=True), brute_nearest(points, q, k, 7)
            )


@pytest.mark.skipif(not compiled_path_enabled(), reason="no numba")
def test_compiled_and_numpy_paths_agree_on_clustered_data() -> None:
    # Tight clusters of near-duplicates: the boxes' distances nearly equal the k-th one, where
    # pruning with >= instead of > would drop equally distant lower rows.
    rng = np.random.default_rng(9)
    centres = lattice(40, 9, rng)
    points = centres[rng.integers(40, size=4000)]
    points[::3] += rng.normal(0.0, 1e-12, size=points[::3].shape)
    compiled = CompiledBallIndex(points, np.zeros(4000, dtype=np.int64), 1, 7, 8)
    numpy_path = CompiledBallIndex(points, np.zeros(4000, dtype=np.int64), 1, 7, 8, compiled=False)
    for q in queries(points, rng, 40):
        for k in (1, 50, 150):
            for human_space in (False, True):
                want = brute_nearest(points, q, k, 7 if human_space else 9)
                np.testing.assert_array_equal(compiled.nearest(q, k, human_space=human_space), want)
                np.testing.assert_array_equal(
                    numpy_path.nearest(q, k, human_space=human_space), want
                )


class BallCountingTree(cKDTree):  # type: ignore[misc]
    """A cKDTree that counts its ball queries."""

    balls = 0

    def query_ball_point(self, *args: object, **kwargs: object) -> object:
        self.balls += 1
        return super().query_ball_point(*args, **kwargs)


def test_exact_nearest_asks_scipys_ball_only_when_the_next_sample_ties() -> None:
    # Four samples exactly 1 from the origin (rows 1, 2, 4, 5), two far: the 2 nearest are
    # rows 1 and 2, the 3 nearest add row 4. The (k+1)-th is as far as the k-th, so scipy's
    # k + 1 nearest cannot settle which equidistant rows are in: its ball must be asked.
    points = np.array([[5.0, 5.0], [0.0, -1.0], [-1.0, 0.0], [5.0, 5.0], [0.0, 1.0], [1.0, 0.0]])
    for leafsize in (1, 16):
        for k, expected in ((2, [1, 2]), (3, [1, 2, 4]), (4, [1, 2, 4, 5])):
            tree = BallCountingTree(points, leafsize=leafsize)
            got = exact_nearest(tree, points, np.zeros((0, 2)), np.zeros(2), k)
            np.testing.assert_array_equal(got, expected)
            assert tree.balls == (1 if k < 4 else 0)
    # Distinct distances: scipy's k + 1 nearest settle the set without a ball.
    tree = BallCountingTree(points)
    got = exact_nearest(tree, points, np.zeros((0, 2)), np.array([0.9, 0.1]), 1)
    np.testing.assert_array_equal(got, [5])
    assert tree.balls == 0


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda ix: ix.nearest(np.zeros(3), 0), "k must be"),
        (lambda ix: ix.nearest(np.zeros(3), -2), "k must be"),
        (lambda ix: ix.nearest(np.zeros(3), 2.5), "k must be"),
        (lambda ix: ix.nearest(np.zeros(3), True), "k must be"),
        (lambda ix: ix.nearest(np.zeros(2), 3), "point must be 3"),
        (lambda ix: ix.nearest(np.zeros(1), 3, human_space=True), "point must be 2 or 3"),
        (lambda ix: ix.nearest(np.zeros((1, 3)), 3), "point must be"),
        (lambda ix: ix.nearest(np.array([0.0, np.nan, 0.0]), 3), "not finite"),
    ],
)
@pytest.mark.parametrize("compiled", PATHS)
def test_bad_nearest_input_is_named(
    call: Callable[[CompiledBallIndex], object], message: str, compiled: bool
) -> None:
    rng = np.random.default_rng(0)
    index = CompiledBallIndex(
        rng.normal(size=(50, 3)), np.zeros(50, dtype=np.int64), 1, 2, compiled=compiled
    )
    with pytest.raises(BallIndexError, match=message) as raised:
        call(index)
    assert isinstance(raised.value, InterpnavError)


@pytest.mark.parametrize(
    ("k", "point", "message"),
    [
        (0, np.zeros(3), "k must be"),
        (2, np.zeros(2), "point must be 3"),
        (2, np.zeros(4), "point must be 3"),
        (2, np.full(3, np.inf), "finite"),
    ],
)
def test_bad_buffered_nearest_input_is_named(k: int, point: np.ndarray, message: str) -> None:
    index = BufferedIndex(np.random.default_rng(1).normal(size=(20, 3)))
    with pytest.raises(NeighbourhoodError, match=message) as raised:
        index.nearest(point, k)
    assert isinstance(raised.value, InterpnavError)
