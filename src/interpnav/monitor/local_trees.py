"""How the monitor judges one observation: its neighbourhoods, its local tree, its correction.

:class:`LocalTrees` is the fast pipeline behind
:class:`~interpnav.monitor.monitor.InterferenceMonitor`: the local and correction sets from
one walk of the store's compiled index, the local CART grown by the compiled kernel, the
correction tree fitted on the pooled sets' merged ``(v_r, lane, label)`` rows.
:class:`~interpnav.monitor.reference.ReferenceTrees` computes the same the plain way; the two
must give identical decisions (``docs/architecture.md``, "The compiled path").

It is made by ``fit`` with the fitted parameters (``delta_``, the tree seed) and holds no
state of its own but the buffers the kernel grows trees into.
"""

from __future__ import annotations

import time as _time
from collections.abc import Callable, Sequence

from sklearn.tree import DecisionTreeClassifier

from interpnav.monitor.correction import Criterion
from interpnav.monitor.correction_tree import correction_from_rows, pooled_cells
from interpnav.monitor.fast_cart import LocalTree, TreeScratch, fit_gini_tree, fit_local_tree
from interpnav.monitor.neighbourhood import AttributeScaler
from interpnav.monitor.results import Correction, Prediction, prediction_of
from interpnav.monitor.store import CorrectionSet, SampleStore
from interpnav.types import BoolArray, FloatArray, IntArray, TrainingGrid

__all__ = ["LocalTrees"]


class LocalTrees:
    """The per-observation pipeline of a fitted monitor (the fast path).

    Parameters
    ----------
    store : SampleStore
        The samples and their indices.
    scaler : AttributeScaler
        The monitor's normalization.
    delta : float
        Neighbourhood radius, normalized (dimensionless).
    min_local_size : int
        Fewer samples within ``delta``: the nearest ``min_local_size`` are taken.
    max_depth : int or None
        Depth limit of the local and correction trees.
    min_samples_leaf : int
        Minimum samples per leaf of both.
    tree_seed : int
        scikit-learn's ``random_state`` of every tree.
    compiled : bool
        Whether the monitor may take the compiled path (the reference never does).
    """

    def __init__(
        self,
        store: SampleStore,
        scaler: AttributeScaler,
        *,
        delta: float,
        min_local_size: int,
        max_depth: int | None,
        min_samples_leaf: int,
        tree_seed: int,
        compiled: bool = True,
    ) -> None:
        self.store = store
        self.scaler = scaler
        self.delta = delta
        self.min_local_size = min_local_size
        self.max_depth = max_depth
        self.min_samples_leaf = min_samples_leaf
        self.tree_seed = tree_seed
        self.compiled = compiled
        self._scratch = TreeScratch()

    def _embedded(self, row: FloatArray, point: FloatArray | None) -> FloatArray:
        return self.scaler.embed(row[None, :])[0] if point is None else point

    def local_set(
        self, row: FloatArray, point: FloatArray | None = None
    ) -> tuple[IntArray, bool, IntArray | None]:
        """:meth:`SampleStore.local_set` of ``row`` (``point``: ``row`` already embedded)."""
        return self.store.local_set(self._embedded(row, point), self.delta, self.min_local_size)

    def neighbourhoods(
        self, row: FloatArray, point: FloatArray | None = None
    ) -> tuple[IntArray, bool, CorrectionSet, bool]:
        """:meth:`SampleStore.neighbourhoods` of ``row`` (``point``: ``row`` embedded); the
        correction set's members are looked up only when the correction tree needs samples,
        not counts (``min_samples_leaf > 1``)."""
        return self.store.neighbourhoods(
            self._embedded(row, point),
            self.delta,
            self.min_local_size,
            members=self.min_samples_leaf != 1,
        )

    def local_tree(
        self, row: FloatArray, indices: IntArray, positions: IntArray | None
    ) -> LocalTree:
        """The local set's rows (in ``indices`` order; ``positions``: where they lie in the
        index's walk order, when known) and its local CART tree with the leaf of ``row``, in
        one compiled call (scikit-learn's tree, see :func:`fit_local_tree`)."""
        source, where = self.store.local_rows(indices, positions)
        return fit_local_tree(
            source,
            indices,
            where,
            max_depth=self.max_depth,
            min_samples_leaf=self.min_samples_leaf,
            random_state=self.tree_seed,
            scratch=self._scratch,
            query=row,
        )

    def fit_correction_tree(
        self, x: FloatArray, y: BoolArray, weight: FloatArray
    ) -> DecisionTreeClassifier:
        """The weighted correction tree on ``(v_r, lane)`` rows (compiled; scikit-learn's)."""
        return fit_gini_tree(
            x,
            y,
            max_depth=self.max_depth,
            min_samples_leaf=self.min_samples_leaf,
            random_state=self.tree_seed,
            sample_weight=weight,
        )

    def pooled_cells(
        self, sets: Sequence[CorrectionSet]
    ) -> tuple[FloatArray, BoolArray, FloatArray, IntArray]:
        """The pooled correction sets as merged ``(v_r, lane, label)`` rows
        (:func:`~interpnav.monitor.correction_tree.pooled_cells`)."""
        return pooled_cells(sets, self.store.cell_pairs)

    def predict(
        self,
        row: FloatArray,
        human_id: int | None,
        timings: dict[str, float] | None = None,
        *,
        correction_set: bool = True,
        point: FloatArray | None = None,
        counterfactuals: bool = True,
    ) -> tuple[Prediction, CorrectionSet | None]:
        """The prediction for one row and its correction set (None when ``correction_set`` is
        False: then only the local set is looked up), around ``point``, the embedded row,
        when given. Without ``counterfactuals`` only the explanation's rule is extracted;
        ``timings["neighbourhood"]`` gains the neighbourhood lookup's wall time, ms."""
        started = _time.perf_counter()
        correction: CorrectionSet | None = None
        positions: IntArray | None = None
        if correction_set:
            indices, expanded, correction, _ = self.neighbourhoods(row, point)
        else:
            indices, expanded, positions = self.local_set(row, point)
        if timings is not None:
            timings["neighbourhood"] += (_time.perf_counter() - started) * 1e3
        local = self.local_tree(row, indices, positions)
        prediction = prediction_of(
            local,
            row,
            human_id,
            expanded=expanded,
            indices=indices,
            counterfactuals=counterfactuals,
        )
        return prediction, correction

    def correction(
        self,
        predictions: Sequence[Prediction],
        sets: Sequence[CorrectionSet],
        current: tuple[float, float],
        *,
        criterion: Criterion,
        grid: TrainingGrid,
        allowed: Callable[[tuple[float, float]], bool] | None = None,
    ) -> tuple[Correction, FloatArray]:
        """The correction tree over the pooled correction sets ``sets`` (one per prediction),
        and the ``(v_r, lane)`` rows it was fitted on; ``allowed`` says which leaf targets may
        be chosen (:func:`~interpnav.monitor.correction_tree.correction_from_rows`).

        With ``min_samples_leaf == 1`` the tree is fitted on the merged ``(v_r, lane, label)``
        rows (:meth:`pooled_cells`); a leaf-size limit counts samples, so then the pooled
        samples themselves are used.
        """
        if self.min_samples_leaf != 1:
            rows = self.store.pooled_sample_rows(sets)
        else:
            rows = self.pooled_cells(sets)
        correction = correction_from_rows(
            rows,
            predictions,
            sets,
            fit_tree=self.fit_correction_tree,
            criterion=criterion,
            grid=grid,
            current=current,
            compiled=self.compiled,
            allowed=allowed,
        )
        return correction, rows[0]
