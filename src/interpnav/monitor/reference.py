"""The plain reference pipeline: the monitor's method with no fast path, as the yardstick.

:class:`ReferenceMonitor` is an :class:`~interpnav.monitor.InterferenceMonitor` whose three fast
parts are replaced by the obvious code:

- neighbourhoods: two KD-tree ball queries per observation (scipy ``cKDTree``: the local set in
  the full space, the correction set in the human space), no reuse between decisions;
- local trees: ``sklearn.tree.DecisionTreeClassifier(criterion="gini")`` fitted on each local set;
- the correction tree: the pooled correction sets gathered sample by sample, merged into
  ``(v_r, lane, label)`` rows with ``numpy.unique`` human by human (a row's weight is
  ``sum_i count_i / |S_c,i|``, the humans in order), and fitted with scikit-learn.

Nothing of it runs compiled code (``docs/architecture.md``, "The compiled path"): its sample
store is built with the compiled path off and its trees are scikit-learn's. The method is the
same: decisions of the two must be identical (prediction, explanation,
counterfactuals, correction), which a test checks on recorded observations; the benchmark
``benchmarks/decision_latency.py`` times both in the same run.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import ClassVar, Self

import numpy as np
import sklearn
from sklearn.tree import DecisionTreeClassifier

from interpnav.monitor.fast_cart import LocalTree
from interpnav.monitor.local_trees import LocalTrees
from interpnav.monitor.monitor import InterferenceMonitor
from interpnav.monitor.store import ROBOT_COLUMNS, CorrectionSet
from interpnav.types import (
    BoolArray,
    FloatArray,
    IntArray,
    SampleBatch,
    TrainingGrid,
)

__all__ = ["ReferenceMonitor", "ReferenceTrees"]


class ReferenceTrees(LocalTrees):
    """:class:`~interpnav.monitor.local_trees.LocalTrees` computed the plain way."""

    def neighbourhoods(
        self, row: FloatArray, point: FloatArray | None = None
    ) -> tuple[IntArray, bool, CorrectionSet, bool]:
        full_index, human_index = self.store.kd_trees()
        full_point = self.scaler.embed(row[None, :])[0]
        human_point = self.scaler.embed(row[None, :], human_only=True)[0]
        local = full_index.ball(full_point, self.delta)
        local_expanded = local.size < self.min_local_size
        if local_expanded:
            local = full_index.nearest(full_point, self.min_local_size)
        correction = human_index.ball(human_point, self.delta)
        correction_expanded = correction.size < self.min_local_size
        if correction_expanded:
            correction = human_index.nearest(human_point, self.min_local_size)
        return local, local_expanded, self.store.correction_set_of(correction), correction_expanded

    def local_set(
        self, row: FloatArray, point: FloatArray | None = None
    ) -> tuple[IntArray, bool, IntArray | None]:
        local, expanded = self.neighbourhoods(row)[:2]
        return local, expanded, None

    def local_tree(
        self, row: FloatArray, indices: IntArray, positions: IntArray | None
    ) -> LocalTree:
        return LocalTree.grown_by(
            self.store.attributes[indices],
            self.store.labels[indices],
            row,
            lambda x, y: self._sklearn_tree(x, y, None),
        )

    def fit_correction_tree(
        self, x: FloatArray, y: BoolArray, weight: FloatArray
    ) -> DecisionTreeClassifier:
        return self._sklearn_tree(x, y, weight)

    def _sklearn_tree(
        self, x: FloatArray, y: BoolArray, weight: FloatArray | None
    ) -> DecisionTreeClassifier:
        """A scikit-learn Gini tree with the monitor's parameters, fitted the plain way."""
        tree = DecisionTreeClassifier(
            criterion="gini",
            max_depth=self.max_depth,
            min_samples_leaf=self.min_samples_leaf,
            random_state=self.tree_seed,
        )
        with sklearn.config_context(assume_finite=True, skip_parameter_validation=True):
            tree.fit(x, y, sample_weight=weight)
        return tree

    def pooled_cells(
        self, sets: Sequence[CorrectionSet]
    ) -> tuple[FloatArray, BoolArray, FloatArray, IntArray]:
        weight: dict[tuple[float, float, bool], float] = {}
        count: dict[tuple[float, float, bool], int] = {}
        for correction_set in sets:
            members = correction_set.sample_members()
            x = self.store.attributes[members][:, ROBOT_COLUMNS]
            y = self.store.labels[members]
            rows = np.column_stack([x, y.astype(np.float64)])
            unique, counts = np.unique(rows, axis=0, return_counts=True)
            for (v, lane, label), n in zip(unique.tolist(), counts.tolist(), strict=True):
                key = (float(v), float(lane), bool(label))
                weight[key] = weight.get(key, 0.0) + n / members.size
                count[key] = count.get(key, 0) + int(n)
        keys = sorted(weight)
        return (
            np.array([[v, lane] for v, lane, _ in keys], dtype=np.float64).reshape(-1, 2),
            np.array([label for _, _, label in keys], dtype=np.bool_),
            np.array([weight[k] for k in keys], dtype=np.float64),
            np.array([count[k] for k in keys], dtype=np.int64),
        )


class ReferenceMonitor(InterferenceMonitor):
    """The monitor computed the plain way (same parameters, same decisions, slower).

    It never takes the compiled path: its sample store keeps the index's numpy form (scipy
    KD trees), its trees are scikit-learn's (:class:`ReferenceTrees`), and nothing is warmed
    up.
    """

    _compiled_path: ClassVar[bool] = False
    _local_trees: ClassVar[type[LocalTrees]] = ReferenceTrees

    def fit(self, samples: SampleBatch, grid: TrainingGrid | None = None) -> Self:
        """:meth:`InterferenceMonitor.fit`, and the two KD trees built now, not at the first
        decision (which would then pay for them)."""
        super().fit(samples, grid)
        _ = self.index_, self.human_index_
        return self
