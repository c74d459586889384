"""The compiled CART grows scikit-learn's tree, node for node, on unweighted data."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.tree import DecisionTreeClassifier

from interpnav.monitor.compiled import cart_enabled
from interpnav.monitor.fast_cart import (
    LocalRows,
    TreeScratch,
    fit_gini_tree,
    fit_local_tree,
    gather_rows,
    repeated_sum,
)
from interpnav.monitor.rules import TreeArrays

pytestmark = pytest.mark.skipif(
    not cart_enabled(),
    reason="compiled CART unavailable here (numba, sklearn version, machine)",
)

TREE_ARRAYS = (
    "children_left",
    "children_right",
    "feature",
    "threshold",
    "impurity",
    "n_node_samples",
    "weighted_n_node_samples",
    "value",
)


def _assert_same_tree(expected: DecisionTreeClassifier, actual: DecisionTreeClassifier) -> None:
    assert actual.tree_.node_count == expected.tree_.node_count
    assert actual.tree_.max_depth == expected.tree_.max_depth
    for name in TREE_ARRAYS:
        np.testing.assert_array_equal(
            getattr(actual.tree_, name), getattr(expected.tree_, name), err_msg=name
        )
    np.testing.assert_array_equal(actual.classes_, expected.classes_)


def _features(kind: int, n: int, f: int, rng: np.random.Generator) -> np.ndarray:
    """Continuous, few-valued (many ties), one constant column, or values 1e-8 apart."""
    if kind == 0:
        return rng.normal(size=(n, f))
    if kind == 1:
        return rng.integers(0, 3, size=(n, f)).astype(np.float64)
    if kind == 2:
        x = rng.normal(size=(n, f))
        x[:, int(rng.integers(f))] = 1.0
        x[:, : f // 2] = np.round(x[:, : f // 2], 1)
        return x
    # Differences below float32 resolution / scikit-learn's 1e-7 feature threshold.
    return rng.integers(0, 2, size=(n, f)) * 0.5 + rng.normal(size=(n, f)) * 1e-8


@pytest.mark.parametrize("kind", [0, 1, 2, 3])
def test_compiled_tree_equals_sklearn_tree(kind: int) -> None:
    rng = np.random.default_rng(kind)
    checked = 0
    for _ in range(70):
        n = int(rng.integers(2, 400))
        f = int(rng.integers(1, 9))
        x = _features(kind, n, f, rng)
        if rng.random() < 0.7:
            y = x[:, 0] + rng.normal(0.0, 1.0, n) > 0.0
        else:
            y = rng.random(n) < 0.5
        if y.all() or not y.any():
            continue
        max_depth = [None, 1, 3, 6][int(rng.integers(4))]
        min_samples_leaf = int(rng.choice([1, 1, 2, 5]))
        seed = int(rng.integers(0, 2**31 - 1))
        expected = DecisionTreeClassifier(
            criterion="gini",
            max_depth=max_depth,
            min_samples_leaf=min_samples_leaf,
            random_state=seed,
        ).fit(x, y)
        actual = fit_gini_tree(
            x, y, max_depth=max_depth, min_samples_leaf=min_samples_leaf, random_state=seed
        )
        _assert_same_tree(expected, actual)
        np.testing.assert_array_equal(actual.predict(x), expected.predict(x))
        np.testing.assert_array_equal(actual.apply(x), expected.apply(x))
        np.testing.assert_array_equal(actual.predict_proba(x), expected.predict_proba(x))
        np.testing.assert_array_equal(actual.feature_importances_, expected.feature_importances_)
        checked += 1
    assert checked > 45


def test_exact_ties_between_features_go_where_sklearn_sends_them() -> None:
    # Two identical columns: every split on one is tied with the same split on the other, so
    # only scikit-learn's random feature order decides; each seed must pick the same column.
    rng = np.random.default_rng(5)
    column = rng.normal(size=200)
    x = np.column_stack([column, column, rng.normal(size=200)])
    y = column + rng.normal(0.0, 0.5, 200) > 0.0
    roots = set()
    for seed in range(40):
        expected = DecisionTreeClassifier(max_depth=4, random_state=seed).fit(x, y)
        actual = fit_gini_tree(x, y, max_depth=4, min_samples_leaf=1, random_state=seed)
        _assert_same_tree(expected, actual)
        roots.add(int(actual.tree_.feature[0]))
    assert roots == {0, 1}  # the tie really is broken both ways across seeds


def test_fallback_without_compilation_is_sklearn() -> None:
    rng = np.random.default_rng(1)
    x = rng.normal(size=(120, 4))
    y = x[:, 1] > 0.2
    expected = DecisionTreeClassifier(max_depth=3, random_state=7).fit(x, y)
    actual = fit_gini_tree(x, y, max_depth=3, min_samples_leaf=1, random_state=7, compiled=False)
    _assert_same_tree(expected, actual)


def test_split_ball_kernel_equals_numpy_form_and_brute_force() -> None:
    from interpnav.monitor.neighbourhood import split_ball

    rng = np.random.default_rng(2)
    points = rng.normal(size=(3000, 9))
    candidates = np.sort(rng.choice(3000, size=1500, replace=False))
    query = rng.normal(size=9) * 0.3
    human, full = split_ball(points, candidates, query, 7, 2.5)
    human_np, full_np = split_ball(points, candidates, query, 7, 2.5, compiled=False)
    np.testing.assert_array_equal(human, human_np)
    np.testing.assert_array_equal(full, full_np)
    d_human = np.linalg.norm(points[candidates, :7] - query[:7], axis=1)
    d_full = np.linalg.norm(points[candidates] - query, axis=1)
    np.testing.assert_array_equal(human, candidates[d_human <= 2.5])
    np.testing.assert_array_equal(full, candidates[d_full <= 2.5])
    assert 0 < full.size < human.size < candidates.size


def test_radix_argsort_is_a_stable_argsort() -> None:
    from interpnav.monitor._kernels import radix_argsort

    rng = np.random.default_rng(7)
    cases = [np.zeros(0, np.uint32), np.array([5], np.uint32), np.full(40, 9, np.uint32)]
    for n in (2, 17, 300, 1000):
        cases.append(rng.integers(0, 2**32, size=n, dtype=np.uint32))  # every byte varies
        cases.append(rng.integers(0, 4, size=n, dtype=np.uint32) << np.uint32(24))  # ties
        cases.append(np.uint32(0x3F800000) + rng.integers(0, 300, size=n, dtype=np.uint32))
    for keys in cases:
        expected = np.argsort(keys, kind="stable")
        out = np.empty(keys.size, dtype=np.int64)
        scratch = (np.empty(keys.size, np.uint32), np.empty(keys.size, np.int64))
        radix_argsort(keys.copy(), out, *scratch)
        np.testing.assert_array_equal(out, expected)


def test_few_values_argsort_is_a_stable_argsort_or_declines() -> None:
    from interpnav.monitor._kernels import _FEW_VALUES, few_values_argsort

    rng = np.random.default_rng(8)
    sorted_count = 0
    for n in (0, 1, 2, 17, 300):
        for n_values in (1, 2, 3, _FEW_VALUES, _FEW_VALUES + 1, 50):
            values = rng.integers(0, 2**32, size=n_values, dtype=np.uint32)
            keys = values[rng.integers(0, n_values, size=n)]
            out = np.empty(n, dtype=np.int64)
            done = few_values_argsort(keys, out)
            assert done == (np.unique(keys).size <= _FEW_VALUES)
            if done:
                np.testing.assert_array_equal(out, np.argsort(keys, kind="stable"))
                sorted_count += 1
    assert sorted_count >= 20


def test_repeated_sum_is_the_sequential_sum() -> None:
    from interpnav.monitor._kernels import repeated_sum as compiled_sum

    # 1/n added n times drifts from 1 by a few ulps, differently from a pairwise sum: the
    # value reported as a human's weight is the sequential one.
    drifted = 0
    for n in (1, 2, 3, 7, 10, 333, 4999, 5001, 12345):
        expected = float(np.cumsum(np.full(n, 1.0 / n))[-1])
        assert repeated_sum(1.0 / n, n) == expected == compiled_sum(1.0 / n, n)
        drifted += expected != 1.0
    assert drifted > 0
    assert repeated_sum(0.1, 0) == 0.0 and repeated_sum(0.25, 4) == 1.0


def test_importing_the_package_does_not_import_numba() -> None:
    import subprocess
    import sys

    code = "import sys, interpnav.monitor, interpnav.cli; print('numba' in sys.modules)"
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    )
    assert result.stdout.strip() == "False"


def test_tree_arrays_from_the_kernel_equal_those_read_from_the_estimator() -> None:
    rng = np.random.default_rng(11)
    for _ in range(30):
        n = int(rng.integers(2, 300))
        x = rng.normal(size=(n, 4))
        y = x[:, 1] + rng.normal(0.0, 0.7, n) > 0.0
        if y.all() or not y.any():
            continue
        rows = np.arange(n)
        local = fit_local_tree(
            LocalRows.by_row(x, y),
            rows,
            rows,
            max_depth=5,
            min_samples_leaf=1,
            random_state=int(rng.integers(1000)),
            scratch=TreeScratch(),
            query=x[0],
        )
        estimator, arrays = local.tree, local.arrays
        assert estimator is not None and arrays is not None
        read = TreeArrays.from_estimator(estimator)
        for name in ("children_left", "children_right", "feature", "threshold", "n_samples"):
            np.testing.assert_array_equal(getattr(arrays, name), getattr(read, name), name)
        np.testing.assert_array_equal(arrays.interfering, read.interfering)
        np.testing.assert_array_equal(arrays.class_weight, read.class_weight)
        proba = estimator.predict_proba(x)[:, 1]
        leaves = estimator.apply(x)
        assert [arrays.interfering_fraction(int(leaf)) for leaf in leaves] == proba.tolist()


def test_gather_rows_reads_walk_copies_then_rows() -> None:
    from interpnav.monitor._kernels import gather_rows as compiled_gather_rows

    rng = np.random.default_rng(12)
    all_x = rng.normal(size=(50, 3))
    all_y = rng.random(50) < 0.4
    order = rng.permutation(40)  # the first 40 rows, copied in a walk order
    walk_x, walk_y = all_x[order], all_y[order]
    rows = np.sort(rng.choice(50, size=20, replace=False))
    where = np.argsort(order)  # walk position of each of the first 40 rows
    positions = np.where(rows < 40, where[np.minimum(rows, 39)], rows)
    results = [
        gather_rows(LocalRows(walk_x, walk_y, all_x, all_y, 40), rows, positions),
        compiled_gather_rows(walk_x, walk_y, all_x, all_y, rows, positions, 40),
    ]
    for x, y, n_true in results:
        np.testing.assert_array_equal(x, all_x[rows])
        np.testing.assert_array_equal(y, all_y[rows])
        assert n_true == np.count_nonzero(all_y[rows])
    assert rows.max() >= 40  # some rows really were read past the copies


def test_local_tree_path_and_box_are_leaf_path_and_leaf_rule() -> None:
    from interpnav.monitor.rules import box_rule, leaf_path, leaf_rule

    rng = np.random.default_rng(13)
    names = tuple(f"a{j}" for j in range(5))
    checked = 0
    for _ in range(40):
        n = int(rng.integers(4, 300))
        x = np.round(rng.normal(size=(n, 5)), int(rng.integers(1, 4)))  # ties at thresholds
        y = x[:, 0] + x[:, 3] + rng.normal(0.0, 0.6, n) > 0.0
        rows = np.arange(n)
        query = x[int(rng.integers(n))] + rng.normal(0.0, 0.3, 5) * (rng.random() < 0.5)
        local = fit_local_tree(
            LocalRows.by_row(x, y),
            rows,
            rows,
            max_depth=int(rng.integers(1, 7)),
            min_samples_leaf=1,
            random_state=int(rng.integers(1000)),
            scratch=TreeScratch(),
            query=query,
        )
        if local.tree is None:
            assert local.n_true in (0, n) and local.path == () and local.box == ()
            continue
        assert local.arrays is not None
        path = leaf_path(local.arrays, query)
        assert list(local.path) == path
        assert path[-1] == int(local.tree.apply(query[None, :])[0])
        leaf = path[-1]
        rule = box_rule(
            local.box,
            names,
            interfering=bool(local.arrays.interfering[leaf]),
            leaf_id=leaf,
            n_samples=int(local.arrays.n_samples[leaf]),
        )
        assert rule == leaf_rule(local.arrays, path, names)
        checked += 1
    assert checked > 25
