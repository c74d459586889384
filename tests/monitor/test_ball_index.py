"""CompiledBallIndex gives exactly the sets of a brute-force scan with split_ball's arithmetic."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import cKDTree

from interpnav.monitor.ball_index import BallIndexError, CompiledBallIndex
from interpnav.monitor.compiled import enabled as compiled_path_enabled
from interpnav.monitor.neighbourhood import split_ball
from interpnav.types import InterpnavError

#: Both query paths; the compiled one only where numba is installed.
PATHS = [
    pytest.param(True, marks=pytest.mark.skipif(not compiled_path_enabled(), reason="no numba")),
    False,
]


def brute_force(
    points: np.ndarray, codes: np.ndarray, n_codes: int, n_human: int, q: np.ndarray, r: float
) -> tuple[np.ndarray, int, np.ndarray]:
    """Both balls by a scan of every point, summing squares column by column like split_ball."""
    total = np.zeros(points.shape[0])
    for j in range(n_human):
        total += (points[:, j] - q[j]) ** 2
    human = total <= r * r
    for j in range(n_human, points.shape[1]):
        total += (points[:, j] - q[j]) ** 2
    full = human & (total <= r * r)
    return np.bincount(codes[human], minlength=n_codes), int(human.sum()), np.flatnonzero(full)


def assert_same(
    index: CompiledBallIndex,
    q: np.ndarray,
    r: float,
    expected: tuple[np.ndarray, int, np.ndarray],
) -> None:
    """Both of the index's queries give the brute-force sets."""
    counts, size, full = index.query(q, r)
    np.testing.assert_array_equal(index.query_full(q, r), expected[2])
    np.testing.assert_array_equal(counts, expected[0])
    assert counts.dtype == np.int64 and full.dtype == np.int64
    assert size == expected[1] == int(counts.sum())
    np.testing.assert_array_equal(full, expected[2])


def grid_data(
    n: int, k: int, n_codes: int, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """Points on a half-unit grid: many duplicates, and squared distances that are exact sums,
    so radii like 1.0 or 1.5 put many points exactly on the sphere."""
    points = rng.integers(-4, 5, size=(n, k)) * 0.5
    return points, rng.integers(0, n_codes, size=n)


@pytest.mark.parametrize("compiled", PATHS)
@pytest.mark.parametrize(
    ("n", "k", "n_human", "leaf_size"),
    [(2000, 9, 7, 32), (700, 9, 7, 1), (400, 3, 1, 4), (300, 4, 4, 8), (1, 9, 7, 32)],
)
def test_query_equals_brute_force(
    compiled: bool, n: int, k: int, n_human: int, leaf_size: int
) -> None:
    rng = np.random.default_rng(n + k)
    n_codes = 11
    for points, codes in (
        (rng.normal(size=(n, k)), rng.integers(0, n_codes, size=n)),
        grid_data(n, k, n_codes, rng),
    ):
        index = CompiledBallIndex(points, codes, n_codes, n_human, leaf_size, compiled=compiled)
        assert len(index) == n and index.n_tree == n
        for trial in range(60):
            kind = trial % 4
            if kind == 0:  # near a sample
                q = points[rng.integers(n)] + rng.normal(0.0, 0.2, size=k)
            elif kind == 1:  # exactly on a sample: ties and radius 0 pick its duplicates
                q = points[rng.integers(n)].copy()
            elif kind == 2:  # on the half grid, so grid points sit exactly at the radius
                q = rng.integers(-4, 5, size=k) * 0.5
            else:  # far outside the data
                q = rng.normal(size=k) * 50.0
            r = float(rng.choice([0.0, 0.5, 1.0, 1.5, 2.0, rng.uniform(0.0, 3.0)]))
            if trial % 3 == 0:
                # The distance of a sample (human or full) as the radius: that sample's squared
                # distance and radius ** 2 differ by rounding alone, and so do box corners at
                # leaf size 1; whether it is inside must still follow the point's own sum.
                other = points[rng.integers(n)]
                used = n_human if trial % 2 else k
                r = float(np.sqrt(np.sum((other[:used] - q[:used]) ** 2)))
            assert_same(index, q, r, brute_force(points, codes, n_codes, n_human, q, r))


@pytest.mark.parametrize("compiled", PATHS)
def test_ties_at_the_radius_are_inside(compiled: bool) -> None:
    # Squared distance exactly 1.0 in the human coordinates and 1.25 in all: inside the human
    # ball of radius 1 (<=), outside the full one.
    points = np.array([[1.0, 0.0, 0.5], [0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [2.0, 0.0, 0.0]])
    index = CompiledBallIndex(points, np.array([0, 1, 1, 2]), 3, 2, compiled=compiled)
    counts, size, full = index.query(np.zeros(3), 1.0)
    np.testing.assert_array_equal(counts, [1, 2, 0])
    assert size == 3
    np.testing.assert_array_equal(full, [1, 2])
    counts, size, full = index.query(np.zeros(3), 0.0)
    np.testing.assert_array_equal(counts, [0, 1, 0])
    np.testing.assert_array_equal(full, [1])


@pytest.mark.parametrize("compiled", PATHS)
def test_added_samples_with_and_without_rebuild(compiled: bool) -> None:
    rng = np.random.default_rng(3)
    n, k, n_human, n_codes = 1500, 9, 7, 6
    points, codes = rng.normal(size=(n, k)), rng.integers(0, n_codes, size=n)
    index = CompiledBallIndex(points, codes, n_codes, n_human, 16, compiled=compiled)
    queries = [points[rng.integers(n)] + rng.normal(0.0, 0.3, size=k) for _ in range(25)]
    for m, rebuilds in ((10, 0), (300, 0), (900, 1), (5, 1)):
        # New codes (a new (v_r, lane) cell) beyond n_codes grow the count vectors.
        new_codes = rng.integers(0, n_codes + 2, size=m)
        new_points = rng.normal(size=(m, k))
        new_points[: m // 2] = points[rng.integers(n, size=m // 2)]  # duplicates of tree rows
        index.add(new_points, new_codes)
        points = np.concatenate([points, new_points])
        codes = np.concatenate([codes, new_codes])
        n_codes = max(n_codes, int(new_codes.max()) + 1)
        assert index.rebuilds == rebuilds
        assert len(index) == points.shape[0]
        assert index.n_codes == n_codes
        # What the index holds, tree and buffer, is what it was given, in insertion order.
        held_points, held_codes = index.points()
        np.testing.assert_array_equal(held_points, points)
        np.testing.assert_array_equal(held_codes, codes)
        for q in queries:
            for r in (0.0, 1.0, 2.5):
                assert_same(index, q, r, brute_force(points, codes, n_codes, n_human, q, r))
    assert index.n_buffered == 5 and index.n_tree == points.shape[0] - 5


@pytest.mark.parametrize("compiled", PATHS)
def test_equals_split_ball_on_a_kd_tree_superset(compiled: bool) -> None:
    """What the monitor computes today: a scipy ball of radius 1.25 delta in the human space,
    split by split_ball into the correction and the local set."""
    rng = np.random.default_rng(5)
    n, n_codes, delta = 20_000, 50, 1.5
    points = rng.normal(size=(n, 9))
    points[:, 7:] = rng.integers(0, 5, size=(n, 2)) * 0.7  # the few (v_r, lane) values
    codes = rng.integers(0, n_codes, size=n)
    index = CompiledBallIndex(points, codes, n_codes, 7, compiled=compiled)
    scipy_tree = cKDTree(points[:, :7])
    checked = 0
    for _ in range(40):
        q = points[rng.integers(n)] + rng.normal(0.0, 0.1, size=9)
        candidates = np.sort(
            np.asarray(scipy_tree.query_ball_point(q[:7], delta * 1.25), dtype=np.int64)
        )
        human, local = split_ball(points, candidates, q, 7, delta)
        counts, size, full = index.query(q, delta)
        np.testing.assert_array_equal(counts, np.bincount(codes[human], minlength=n_codes))
        assert size == human.size
        np.testing.assert_array_equal(full, local)
        checked += local.size
    assert checked > 100  # the local sets were not all empty


@settings(max_examples=60, deadline=None)
@given(
    n=st.integers(1, 120),
    k=st.integers(1, 6),
    data=st.data(),
)
def test_property_grid_points(n: int, k: int, data: st.DataObject) -> None:
    seed = data.draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    n_human = data.draw(st.integers(1, k))
    leaf_size = data.draw(st.integers(1, 40))
    points, codes = grid_data(n, k, 5, rng)
    q = (rng.integers(-5, 6, size=k) * 0.5).astype(np.float64)
    # A radius equal to some sample's distance puts at least that sample on the sphere.
    r = float(np.sqrt(np.sum((points[rng.integers(n)] - q) ** 2)))
    expected = brute_force(points, codes, 5, n_human, q, r)
    for compiled in (True, False) if compiled_path_enabled() else (False,):
        index = CompiledBallIndex(points, codes, 5, n_human, leaf_size, compiled=compiled)
        assert_same(index, q, r, expected)


def test_memory_and_paths() -> None:
    rng = np.random.default_rng(8)
    points, codes = rng.normal(size=(5000, 9)), rng.integers(0, 40, size=5000)
    index = CompiledBallIndex(points, codes, 40, 7)
    assert index.compiled == compiled_path_enabled()
    # At least the coordinates and codes themselves, at most a few times them.
    assert points.nbytes <= index.nbytes <= 4 * (points.nbytes + codes.nbytes)
    # n_codes is a least length: a larger one pads the counts with zeros.
    wide = CompiledBallIndex(points, codes, 64, 7)
    counts, _, _ = wide.query(points[0], 1.0)
    assert counts.shape == (64,) and not counts[40:].any()


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda p, c: CompiledBallIndex(p[:, 0], c, 4, 2), "shape"),
        (lambda p, c: CompiledBallIndex(p[:0], c[:0], 4, 2), "at least one"),
        (lambda p, c: CompiledBallIndex(np.where(p > 1, np.nan, p), c, 4, 2), "not finite"),
        (lambda p, c: CompiledBallIndex(p, c[:-1], 4, 2), "codes must have shape"),
        (lambda p, c: CompiledBallIndex(p, -c - 1, 4, 2), "negative"),
        (lambda p, c: CompiledBallIndex(p, c * 0.5, 4, 2), "integers"),
        (lambda p, c: CompiledBallIndex(p, c, 4, 0), "n_human"),
        (lambda p, c: CompiledBallIndex(p, c, 4, 4), "n_human"),
        (lambda p, c: CompiledBallIndex(p, c, 4, 2, 0), "leaf_size"),
        (lambda p, c: CompiledBallIndex(p, c, 4, 2).query(p[0, :2], 1.0), "point must be"),
        (lambda p, c: CompiledBallIndex(p, c, 4, 2).query(p[0] * np.inf, 1.0), "not finite"),
        (lambda p, c: CompiledBallIndex(p, c, 4, 2).query(p[0], -1.0), "radius"),
        (lambda p, c: CompiledBallIndex(p, c, 4, 2).query(p[0], np.nan), "radius"),
        (lambda p, c: CompiledBallIndex(p, c, 4, 2).add(p[:, :2], c), "shape"),
        (lambda p, c: CompiledBallIndex(p, c, 4, 2).add(p * np.inf, c), "not finite"),
        (lambda p, c: CompiledBallIndex(p, c, 4, 2).add(p, c[:3]), "codes must have shape"),
    ],
)
def test_bad_input_is_named(make: Callable[[np.ndarray, np.ndarray], object], message: str) -> None:
    rng = np.random.default_rng(0)
    points, codes = rng.normal(size=(50, 3)), rng.integers(0, 4, size=50)
    with pytest.raises(BallIndexError, match=message) as raised:
        make(points, codes)
    assert isinstance(raised.value, InterpnavError)


@pytest.mark.parametrize("compiled", PATHS)
@pytest.mark.parametrize("leaf_size", [1, 3])
def test_radius_rounded_below_a_samples_distance(compiled: bool, leaf_size: int) -> None:
    """radius = sqrt(S) of a sample's own squared human distance S: half the time
    ``radius ** 2 < S`` by rounding and that sample is outside; a box bound that rounded the
    other way would count it (and, being far in the robot coordinates, without a point check)."""
    rng = np.random.default_rng(11 + leaf_size)
    n, k, n_human = 400, 9, 7
    points = rng.normal(size=(n, k))
    codes = rng.integers(0, 3, size=n)
    index = CompiledBallIndex(points, codes, 3, n_human, leaf_size, compiled=compiled)
    rounded_out = 0
    for _ in range(300):
        q = rng.normal(size=k)
        q[n_human:] = 50.0  # every sample far outside the full ball
        other = points[rng.integers(n)]
        s = 0.0
        for j in range(n_human):
            s += (other[j] - q[j]) ** 2
        r = float(np.sqrt(s))
        rounded_out += r * r < s
        assert_same(index, q, r, brute_force(points, codes, 3, n_human, q, r))
    assert rounded_out > 20


@pytest.mark.parametrize("compiled", PATHS)
def test_a_full_ball_larger_than_the_first_output_room(compiled: bool) -> None:
    # 9,000 samples all within the radius: more than the 4,096 rows the compiled query first
    # has room for, so it must grow its output and ask again, from the tree and the buffer.
    rng = np.random.default_rng(12)
    points = rng.uniform(-0.1, 0.1, size=(9000, 9))
    codes = rng.integers(0, 4, size=9000)
    index = CompiledBallIndex(points[:8000], codes[:8000], 4, 7, compiled=compiled)
    index.add(points[8000:], codes[8000:])
    assert index.n_buffered == 1000
    for _ in range(2):
        np.testing.assert_array_equal(index.query_full(np.zeros(9), 1.0), np.arange(9000))
    index = CompiledBallIndex(points[:8000], codes[:8000], 4, 7, compiled=compiled)
    index.add(points[8000:], codes[8000:])
    for _ in range(2):
        counts, size, full = index.query(np.zeros(9), 1.0)
        np.testing.assert_array_equal(full, np.arange(9000))
        np.testing.assert_array_equal(counts, np.bincount(codes, minlength=4))
        assert size == 9000


@pytest.mark.parametrize("compiled", PATHS)
def test_a_pickled_index_answers_as_the_original(compiled: bool) -> None:
    import pickle

    rng = np.random.default_rng(21)
    points = rng.normal(size=(3000, 9))
    codes = rng.integers(0, 6, size=3000)
    index = CompiledBallIndex(points[:2500], codes[:2500], 6, 7, compiled=compiled)
    index.add(points[2500:], codes[2500:])
    copy = pickle.loads(pickle.dumps(index))
    assert copy.compiled == index.compiled
    for q in rng.normal(size=(20, 9)):
        assert_same(copy, q, 1.5, brute_force(points, codes, 6, 7, q, 1.5))


def test_sort_non_negative_sorts_by_the_bytes_above_low_bits() -> None:
    from interpnav.monitor._ball_kernels import sort_non_negative

    rng = np.random.default_rng(21)
    for n in (0, 1, 2, 7, 300, 1000):
        for high in (1, 256, 2**20, 2**40, 2**62):
            values = rng.integers(0, high, size=n, dtype=np.int64)
            whole = values.copy()
            sort_non_negative(whole, 0)
            np.testing.assert_array_equal(whole, np.sort(values))
        # (row << 32) | position keys, rows distinct: the row half alone orders them.
        rows = rng.permutation(3 * max(n, 1))[:n].astype(np.int64)
        keys = (rows << 32) | rng.integers(0, 2**31, size=n)
        by_row = keys.copy()
        sort_non_negative(by_row, 32)
        np.testing.assert_array_equal(by_row, np.sort(keys))
