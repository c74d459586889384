"""A compiled Gini CART that grows exactly scikit-learn's tree, unweighted or weighted.

scikit-learn (1.9) spends most of a small fit on input validation and Python overhead: a local
set of ~300 samples costs it ~1-4 ms, the tree itself well under 0.1 ms. This module grows the
same tree with numba and hands back a real :class:`~sklearn.tree.DecisionTreeClassifier`
holding it, so every caller (``predict``, ``apply``, figures, ``feature_importances_``) sees
scikit-learn's object.

What "the same" rests on (scikit-learn's ``BestSplitter`` + ``DepthFirstTreeBuilder``, read from
its Cython source):

- features are visited in the order of a Fisher-Yates draw from scikit-learn's xorshift
  generator ``our_rand_r``, seeded with ``RandomState(random_state).randint(0, 2**31 - 1)``; the
  ``features`` permutation and the constant-feature bookkeeping carry over from node to node in
  depth-first, left-first order. Both are reproduced step by step, so ties between equally good
  splits on different features go to the same feature;
- a split position lies between consecutive sorted float32 values more than ``1e-7`` apart
  (float32 arithmetic), the threshold is ``v_prev / 2 + v / 2`` in float64, the first strictly
  better proxy ``-w_r g_r - w_l g_l`` wins;
- a node is a leaf at ``max_depth``, below ``max(2, 2 * min_samples_leaf)`` samples, when its
  Gini impurity is at most machine epsilon, or when no feature is non-constant.

With unit weights every class count is an exact integer in float64, so the order in which
samples with equal values are sorted cannot change any sum: the tree depends only on which
samples each node holds, and ``grow`` may keep one presorted order per feature.

With float weights (the correction tree) every sum depends on the order it is accumulated in,
so ``grow_weighted`` replays scikit-learn's bookkeeping instead of only its arithmetic:

- ``Splitter.init`` keeps the samples of non-zero weight in row order and sums all weights in
  row order (``weighted_n_samples``);
- at each node, every visited feature (constant ones too) re-sorts ``samples[start:end]`` in
  place with scikit-learn's ``simultaneous_sort`` (introsort: median-of-3, 3-way partition,
  heapsort after ``2 floor(log2 n)`` levels, insertion sort below 16), which is not stable, so
  equal values end up in exactly scikit-learn's order; the best split then partitions the last
  sorted order by swaps from both ends, and the children inherit that order;
- ``Criterion.init`` sums class weights and the node weight separately in that order;
  ``update`` walks forward from the previous position or, when fewer samples lie beyond the
  new one, resets to the whole node and subtracts backward from the end, so the left sums
  (and ``right = node - left``) are rounded exactly as scikit-learn rounds them; the same
  reset-and-update runs again on the partitioned order for the children's impurities;
- ``weighted_n_node_samples`` is that separately summed node weight and ``value`` holds the
  class weights divided by it (scikit-learn 1.9 stores class fractions);
- candidate splits whose left or right weight, as rounded, is below ``min_weight_leaf`` (0 here:
  backward subtraction can leave a tiny negative) are skipped, as scikit-learn skips them.

Weights that are negative, not finite, or all zero go to scikit-learn itself. Tests compare
whole trees with scikit-learn's on many random data sets of both kinds, ties and constant
features included, and the sort's permutation with scikit-learn's own.

Whether the kernel is used is decided by :func:`interpnav.monitor.compiled.cart_enabled` alone;
numba is imported lazily, on the first compiled fit, and its machine code is cached on disk
(``cache=True``), so importing interpnav never pays for JIT compilation. With the compiled path
off, :func:`fit_gini_tree` fits with scikit-learn itself.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
import sklearn
from sklearn.tree import DecisionTreeClassifier
from sklearn.tree._tree import Tree

from interpnav.monitor.compiled import cart_enabled, tree_kernels
from interpnav.monitor.rules import Link, NodeTables, Number, TreeArrays, leaf_box, leaf_path
from interpnav.types import BoolArray, FloatArray, IntArray

__all__ = [
    "CompiledTreeClassifier",
    "LocalRows",
    "LocalTree",
    "TreeScratch",
    "fit_gini_tree",
    "fit_local_tree",
    "gather_rows",
    "repeated_sum",
    "sklearn_rand_r_seed",
]

#: scikit-learn's ``RAND_R_MAX`` (``sklearn/tree/_utils.pxd``).
_RAND_R_MAX = 2147483647
#: scikit-learn's depth for ``max_depth=None``.
_UNLIMITED_DEPTH = 2**31 - 1


def sklearn_rand_r_seed(random_state: int) -> int:
    """The splitter seed scikit-learn draws for ``random_state`` (one ``randint`` per fit)."""
    return int(np.random.RandomState(random_state).randint(0, _RAND_R_MAX))


def repeated_sum(value: float, n: int, *, compiled: bool = True) -> float:
    """``value`` added up ``n`` times in order, in float64: the last entry of
    ``numpy.cumsum(numpy.full(n, value))`` (compiled when the compiled path is on: ~5x faster).

    Parameters
    ----------
    value : float
        The term.
    n : int
        How many times, >= 0.
    compiled : bool
        Use the kernel when the compiled path is on; False: numpy.

    Returns
    -------
    float
        The sequential sum (0.0 for ``n == 0``).
    """
    if n <= 0:
        return 0.0
    kernels = tree_kernels() if compiled else None
    if kernels is not None:
        return float(kernels.repeated_sum(float(value), int(n)))
    return float(np.cumsum(np.full(n, float(value)))[-1])


class LocalRows(NamedTuple):
    """Where a local set's training rows are read from: the first ``n_walk`` samples from
    copies in an index's walk order (where a ball's members lie in a few blocks), the rest by
    row.

    Parameters
    ----------
    walk_x : array of shape (n_walk, k)
        Attributes of the first ``n_walk`` samples, in walk order.
    walk_y : bool array of shape (n_walk,)
        Their labels, in the same order.
    all_x : array of shape (n, k)
        Attributes of every sample, by row (samples ``>= n_walk`` are read from here).
    all_y : bool array of shape (n,)
        Labels by row.
    n_walk : int
        Number of samples the walk-order copies hold.
    """

    walk_x: FloatArray
    walk_y: BoolArray
    all_x: FloatArray
    all_y: BoolArray
    n_walk: int

    @classmethod
    def by_row(cls, x: FloatArray, y: BoolArray) -> LocalRows:
        """Every row read by row (the 'walk order' is the rows' own; positions are rows)."""
        return cls(x, y, x, y, int(x.shape[0]))


def gather_rows(
    source: LocalRows, rows: IntArray, positions: IntArray
) -> tuple[FloatArray, BoolArray, int]:
    """The training rows of a local set, read from ``source``.

    The numpy form of the compiled path's gather (``_kernels.gather_rows``, which
    :func:`fit_local_tree` runs inside its one compiled call), for when that path is off.

    Parameters
    ----------
    source : LocalRows
        Where the rows are read from.
    rows : int array of shape (m,)
        The samples wanted.
    positions : int array of shape (m,)
        Where each of ``rows`` below ``source.n_walk`` lies in ``source.walk_x``.

    Returns
    -------
    x : array of shape (m, k)
    y : bool array of shape (m,)
    n_true : int
        Number of True labels in ``y``.
    """
    walk_x, walk_y, all_x, all_y, n_walk = source
    in_walk = rows < n_walk
    x = np.empty((rows.size, all_x.shape[1]))
    y = np.empty(rows.size, dtype=np.bool_)
    x[in_walk] = walk_x[positions[in_walk]]
    y[in_walk] = walk_y[positions[in_walk]]
    x[~in_walk] = all_x[rows[~in_walk]]
    y[~in_walk] = all_y[rows[~in_walk]]
    return x, y, int(np.count_nonzero(y))


def _kernels() -> Any:
    """The CART kernels, for a caller that checked
    :func:`~interpnav.monitor.compiled.cart_enabled`."""
    kernels = tree_kernels()
    assert kernels is not None
    return kernels


def _node_dtype() -> np.dtype[Any]:
    probe = DecisionTreeClassifier(max_depth=1).fit(np.array([[0.0], [1.0]]), [0, 1])
    dtype: np.dtype[Any] = probe.tree_.__getstate__()["nodes"].dtype
    return dtype


_NODE_DTYPE = _node_dtype()
_BOOL_CLASSES = np.array([False, True])


def _weights_compiled_exactly(sample_weight: FloatArray, n_rows: int) -> bool:
    """Whether ``grow_weighted`` reproduces scikit-learn for these weights: one per row, all
    finite and >= 0, some positive (anything else is left to scikit-learn's own handling)."""
    if sample_weight.shape != (n_rows,) or n_rows == 0:
        return False
    # With no negative weight the sum is finite exactly when every weight is, and positive
    # exactly when some weight is; a NaN makes the minimum NaN, which fails ">= 0".
    smallest = float(sample_weight.min())
    total = float(sample_weight.sum())
    return smallest >= 0.0 and 0.0 < total < np.inf


def fit_gini_tree(
    x: FloatArray,
    y: BoolArray,
    *,
    max_depth: int | None,
    min_samples_leaf: int,
    random_state: int,
    compiled: bool = True,
    sample_weight: FloatArray | None = None,
) -> DecisionTreeClassifier:
    """A fitted Gini ``DecisionTreeClassifier``, grown by the compiled kernel when possible.

    Parameters
    ----------
    x : array of shape (n, n_features)
        Finite features (validated by the caller).
    y : bool array of shape (n,)
        Labels; both classes must be present.
    max_depth : int or None
        Depth limit (None: unlimited).
    min_samples_leaf : int
        Minimum samples per leaf, >= 1.
    random_state : int
        scikit-learn's ``random_state`` (fixes the order features are visited in).
    compiled : bool
        Use the numba kernel when :func:`interpnav.monitor.compiled.cart_enabled`; False
        always fits with scikit-learn.
    sample_weight : array of shape (n,), optional
        Weight of each row (dimensionless). None: unit weights. Non-negative finite weights
        with a positive one are grown by the compiled weighted kernel; any others are passed
        to scikit-learn as they are.

    Returns
    -------
    DecisionTreeClassifier
        Equal, node for node, to
        ``DecisionTreeClassifier(criterion="gini", max_depth=max_depth,
        min_samples_leaf=min_samples_leaf, random_state=random_state).fit(x, y,
        sample_weight=sample_weight)`` (a :class:`CompiledTreeClassifier` when compiled).
    """
    x32 = np.ascontiguousarray(x, dtype=np.float32)
    labels = np.ascontiguousarray(y, dtype=np.bool_)
    weights = None if sample_weight is None else np.ascontiguousarray(sample_weight, np.float64)
    use_kernel = compiled and cart_enabled()
    if labels.shape != (x32.shape[0],):
        use_kernel = False  # scikit-learn reports the mismatch; the kernel would read past y
    if weights is not None and not _weights_compiled_exactly(weights, x32.shape[0]):
        use_kernel = False
    if not use_kernel:
        # The input is validated on entry to the monitor; scikit-learn's own checks cost about
        # a tenth of a small fit.
        estimator = DecisionTreeClassifier(
            criterion="gini",
            max_depth=max_depth,
            min_samples_leaf=min_samples_leaf,
            random_state=random_state,
        )
        with sklearn.config_context(assume_finite=True, skip_parameter_validation=True):
            estimator.fit(x32, y, sample_weight=weights, check_input=False)
        return estimator
    depth_limit = _UNLIMITED_DEPTH if max_depth is None else int(max_depth)
    seed = sklearn_rand_r_seed_cached(random_state)
    # The kernels write scikit-learn's node records and class fractions straight into these
    # (a binary tree over n samples has at most 2 n - 1 nodes).
    capacity = 2 * x32.shape[0] + 1
    nodes = np.empty(capacity, dtype=_NODE_DTYPE)
    values = np.empty((capacity, 1, 2), dtype=np.float64)
    if weights is None:
        node_count, depth_seen = _kernels().grow(
            x32, labels, depth_limit, int(min_samples_leaf), seed, nodes, values
        )
    else:
        # min_weight_fraction_leaf is 0, so scikit-learn's min_weight_leaf is 0 * sum(w) = 0.
        node_count, depth_seen = _kernels().grow_weighted(
            x32, labels, weights, depth_limit, int(min_samples_leaf), 0.0, seed, nodes, values
        )
    tables = NodeTables(*_kernels().node_tables(nodes, values, node_count))
    grown = _compiled_estimator(max_depth, min_samples_leaf, random_state)
    grown._grown(tables, int(depth_seen), x32.shape[1])
    return grown


def _compiled_estimator(
    max_depth: int | None, min_samples_leaf: int, random_state: int
) -> CompiledTreeClassifier:
    return CompiledTreeClassifier(
        criterion="gini",
        max_depth=max_depth,
        min_samples_leaf=min_samples_leaf,
        random_state=random_state,
    )


class CompiledTreeClassifier(DecisionTreeClassifier):  # type: ignore[misc]  # sklearn: untyped
    """A ``DecisionTreeClassifier`` the compiled kernel grew: scikit-learn's estimator in every
    respect, except that its ``tree_`` is made from the kernel's node records when first read.

    A what-if decision grows ~30 local trees whose estimators are rarely used, and making the
    ``Tree`` (its ``__setstate__`` copies and checks the records) cost ~30 us, a fifth of the
    fit (measured in a decision).
    """

    def _grown(self, tables: NodeTables, depth: int, n_features: int) -> None:
        """Fitted from the kernel's node tables, ``depth`` deep, on ``n_features`` columns."""
        self._grown_state = (tables, depth)
        self.n_features_in_ = n_features
        self.n_outputs_ = 1
        self.classes_ = _BOOL_CLASSES.copy()
        self.n_classes_ = np.int64(2)
        self.max_features_ = n_features

    @property
    def tree_(self) -> Tree:
        """scikit-learn's fitted ``Tree``."""
        tree: Tree | None = self.__dict__.get("_tree")
        if tree is None:
            if "_grown_state" not in self.__dict__:
                raise AttributeError("tree_")  # not fitted: what check_is_fitted expects
            (links, numbers), depth = self._grown_state
            n_nodes = links.shape[0]
            nodes = np.zeros(n_nodes, dtype=_NODE_DTYPE)
            for column, name in (
                (Link.LEFT, "left_child"),
                (Link.RIGHT, "right_child"),
                (Link.FEATURE, "feature"),
                (Link.N_SAMPLES, "n_node_samples"),
                (Link.MISSING_LEFT, "missing_go_to_left"),
            ):
                nodes[name] = links[:, column]
            for number, name in (
                (Number.THRESHOLD, "threshold"),
                (Number.IMPURITY, "impurity"),
                (Number.WEIGHT, "weighted_n_node_samples"),
            ):
                nodes[name] = numbers[:, number]
            fractions = numbers[:, Number.FRACTION_FALSE : Number.FRACTION_TRUE + 1]
            values = np.ascontiguousarray(fractions).reshape(n_nodes, 1, 2)
            tree = Tree(self.n_features_in_, np.array([2], dtype=np.intp), 1)
            tree.__setstate__(
                {"max_depth": depth, "node_count": n_nodes, "nodes": nodes, "values": values}
            )
            self.__dict__["_tree"] = tree
        return tree

    @tree_.setter
    def tree_(self, tree: Tree) -> None:
        # scikit-learn's own fit assigns it.
        self.__dict__["_tree"] = tree


@dataclass(frozen=True, eq=False)
class LocalTree:
    """A local set and its local tree, as :func:`fit_local_tree` gives them.

    Parameters
    ----------
    x : array of shape (m, k)
        The local set's attributes, rows in the order asked for.
    y : bool array of shape (m,)
        Their labels.
    n_true : int
        Number of True labels.
    tree : DecisionTreeClassifier or None
        The tree (a :class:`CompiledTreeClassifier` when compiled); None for a one-class set.
    arrays : TreeArrays or None
        Its rule arrays.
    path : tuple of int
        Node ids from the root to the query's leaf (empty without a tree).
    box : tuple of (int, float, float)
        The leaf's box, as :func:`interpnav.monitor.rules.leaf_box` gives it.
    """

    x: FloatArray
    y: BoolArray
    n_true: int
    tree: DecisionTreeClassifier | None
    arrays: TreeArrays | None
    path: tuple[int, ...]
    box: tuple[tuple[int, float, float], ...]

    @classmethod
    def grown_by(
        cls,
        x: FloatArray,
        y: BoolArray,
        query: FloatArray,
        fit: Callable[[FloatArray, BoolArray], DecisionTreeClassifier],
    ) -> LocalTree:
        """The local set ``x, y`` with the tree ``fit`` grows on it (none for one class) and
        the leaf of ``query``: the uncompiled form of :func:`fit_local_tree`."""
        n_true = int(np.count_nonzero(y))
        if n_true in (0, y.size):
            return cls(x, y, n_true, None, None, (), ())
        estimator = fit(x, y)
        arrays = TreeArrays.from_estimator(estimator)
        path = leaf_path(arrays, query)
        return cls(x, y, n_true, estimator, arrays, tuple(path), tuple(leaf_box(arrays, path)))


class TreeScratch:
    """Buffers the compiled kernel grows trees into, reused from fit to fit (allocating the
    node records cost ~5 us a local tree)."""

    def __init__(self) -> None:
        self.nodes = np.empty(0, dtype=_NODE_DTYPE)
        self.values = np.empty((0, 1, 2), dtype=np.float64)

    def reserve(self, n_rows: int) -> None:
        """Room for a tree over ``n_rows`` samples (at most ``2 n_rows + 1`` nodes)."""
        capacity = 2 * n_rows + 1
        if self.nodes.shape[0] < capacity:
            capacity = max(capacity, 2 * self.nodes.shape[0])
            self.nodes = np.empty(capacity, dtype=_NODE_DTYPE)
            self.values = np.empty((capacity, 1, 2), dtype=np.float64)


def fit_local_tree(
    source: LocalRows,
    rows: IntArray,
    positions: IntArray,
    *,
    max_depth: int | None,
    min_samples_leaf: int,
    random_state: int,
    scratch: TreeScratch,
    query: FloatArray,
) -> LocalTree:
    """A local set's rows (see :func:`gather_rows`) and, when it holds both classes, the
    unweighted Gini tree fit on them with the leaf of ``query``, in one compiled call when
    :func:`interpnav.monitor.compiled.cart_enabled`.

    Parameters
    ----------
    source, rows, positions
        As for :func:`gather_rows`.
    max_depth, min_samples_leaf, random_state
        As for :func:`fit_gini_tree`.
    scratch : TreeScratch
        Buffers the kernel grows the tree into.
    query : array of shape (k,)
        The observation whose leaf is wanted, in the columns' units.

    Returns
    -------
    LocalTree
    """
    if not cart_enabled():
        x, y, _ = gather_rows(source, rows, positions)
        return LocalTree.grown_by(
            x,
            y,
            query,
            lambda x, y: fit_gini_tree(
                x,
                y,
                max_depth=max_depth,
                min_samples_leaf=min_samples_leaf,
                random_state=random_state,
            ),
        )
    scratch.reserve(rows.size)
    depth_limit = _UNLIMITED_DEPTH if max_depth is None else int(max_depth)
    x, y, n_true, node_count, depth, links, numbers, path, box = _kernels().fit_local_tree(
        source.walk_x,
        source.walk_y,
        source.all_x,
        source.all_y,
        rows,
        positions,
        source.n_walk,
        depth_limit,
        int(min_samples_leaf),
        sklearn_rand_r_seed_cached(random_state),
        scratch.nodes,
        scratch.values,
        np.ascontiguousarray(query, dtype=np.float64),
    )
    if node_count == 0:
        return LocalTree(x, y, int(n_true), None, None, (), ())
    tables = NodeTables(links, numbers)
    tree = _compiled_estimator(max_depth, min_samples_leaf, random_state)
    tree._grown(tables, int(depth), x.shape[1])
    arrays = TreeArrays.from_tables(tables)
    box_rows = tuple((int(column), lower, upper) for column, lower, upper in box.tolist())
    return LocalTree(x, y, int(n_true), tree, arrays, tuple(path.tolist()), box_rows)


@functools.lru_cache(maxsize=64)
def sklearn_rand_r_seed_cached(random_state: int) -> int:
    """:func:`sklearn_rand_r_seed`, memoized (a ``RandomState`` costs ~50 us to make)."""
    return sklearn_rand_r_seed(random_state)
