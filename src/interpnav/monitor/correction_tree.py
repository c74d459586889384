"""The correction tree over the pooled correction sets (paper Sec. IV-E).

When a local tree predicts interference, the monitor pools every human's correction set
(samples local in the six human-side attributes, any ``v_r`` and ``lane``), weighting human
i's samples ``1 / |S_c,i|`` so every human counts the same, fits a weighted Gini tree on
``(v_r, lane)``, and ranks its non-interfering leaves (:mod:`interpnav.monitor.correction`).

A weighted Gini tree without a leaf-size limit depends on the data only through the weighted
class counts at each distinct feature value, so the monitor fits it on the merged
``(v_r, lane, label)`` rows of the pooled sets (:func:`pooled_cells`): a few dozen rows
instead of thousands, the same tree.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from dataclasses import replace

import numpy as np
from sklearn.tree import DecisionTreeClassifier

from interpnav.monitor.attributes import nearest_lane
from interpnav.monitor.correction import Criterion, LeafStats, make_candidate, rank_candidates
from interpnav.monitor.fast_cart import repeated_sum
from interpnav.monitor.results import Action, Correction, Prediction
from interpnav.monitor.rules import (
    Rule,
    TreeArrays,
    apply_rows,
    class_label,
    leaf_rules,
    leaves_of,
)
from interpnav.monitor.store import CorrectionSet
from interpnav.types import ROBOT_ATTRIBUTES, BoolArray, FloatArray, IntArray, TrainingGrid

__all__ = ["correction_from_rows", "pooled_cells", "tree_choice", "unexplored_commands"]


@functools.lru_cache(maxsize=4096)
def _unit_total(n: int, compiled: bool) -> float:
    """``1 / n`` added up ``n`` times in order: a human's total weight in the correction tree."""
    return repeated_sum(1.0 / n, n, compiled=compiled)


def pooled_cells(
    sets: Sequence[CorrectionSet], cell_pairs: Sequence[tuple[float, float]]
) -> tuple[FloatArray, BoolArray, FloatArray, IntArray]:
    """The pooled correction sets as merged ``(v_r, lane, label)`` rows.

    A row's weight is ``sum_i count_i / |S_c,i|`` over the humans in order (``count_i`` of
    human i's samples in that cell with that label), its count the pooled samples in it.
    Rows are in ascending ``(v_r, lane, label)`` order.

    Parameters
    ----------
    sets : sequence of CorrectionSet
        One per human, counts per code ``2 * cell + label``.
    cell_pairs : sequence of (float, float)
        The ``(v_r m/s, lane m)`` of each cell number.

    Returns
    -------
    x : array of shape (r, 2)
        ``(v_r, lane)`` of each row.
    y : bool array of shape (r,)
        Label of each row.
    weight : array of shape (r,)
        Summed sample weight of each row.
    count : int array of shape (r,)
        Pooled samples in each row.
    """
    n_codes = 2 * len(cell_pairs)
    weights = np.zeros(n_codes)
    counts = np.zeros(n_codes, dtype=np.int64)
    for correction_set in sets:
        per_cell = correction_set.cell_counts(n_codes)
        weights += per_cell / correction_set.size
        counts += per_cell
    rows = np.flatnonzero(counts)
    pairs = np.asarray(cell_pairs, dtype=np.float64)[rows // 2]
    row_labels = (rows % 2).astype(np.bool_)
    order = np.lexsort((row_labels, pairs[:, 1], pairs[:, 0]))
    return (
        np.ascontiguousarray(pairs[order]),
        row_labels[order],
        weights[rows][order],
        counts[rows][order],
    )


def correction_from_rows(
    rows: tuple[FloatArray, BoolArray, FloatArray, IntArray],
    predictions: Sequence[Prediction],
    sets: Sequence[CorrectionSet],
    *,
    fit_tree: Callable[[FloatArray, BoolArray, FloatArray], DecisionTreeClassifier],
    criterion: Criterion,
    grid: TrainingGrid,
    current: tuple[float, float],
    compiled: bool = True,
    allowed: Callable[[tuple[float, float]], bool] | None = None,
) -> Correction:
    """The correction tree fitted on pooled rows and its ranked non-interfering leaves.

    Parameters
    ----------
    rows : (x, y, weight, count)
        ``(v_r, lane)`` rows, their labels, weights and the pooled samples each stands for
        (:func:`pooled_cells`, or one row per pooled sample, count 1).
    predictions : sequence of Prediction
        The humans' predictions, one per correction set.
    sets : sequence of CorrectionSet
        The humans' correction sets.
    fit_tree : callable
        Fits the weighted Gini tree on ``(x, y, weight)`` (both classes present).
    criterion : {"node-risk", "laplace"}
        How leaves are scored.
    grid : TrainingGrid
        The training commands a leaf's target is read from.
    current : tuple of (float, float)
        The command now followed, (m/s, m).
    compiled : bool
        Sum the humans' weights with the compiled helper when the compiled path is on.
    allowed : callable or None
        Whether a leaf's target ``(speed m/s, lane m)`` may be taken (e.g. its lane is free of
        obstacles); the chosen leaf is the best allowed one. None: every target is.

    Returns
    -------
    Correction
    """
    fit_x, fit_y, fit_weight, fit_count = rows
    n_pooled = int(fit_count.sum())
    total = float(np.sum(fit_weight))
    tree: DecisionTreeClassifier | None = None
    n_interfering = int(fit_count[fit_y].sum())
    leaves: list[tuple[Rule, LeafStats, list[int]]]
    if n_interfering in (0, n_pooled):
        interfering = n_interfering > 0
        rule = Rule(
            conditions=(),
            interfering=interfering,
            leaf_id=0,
            n_samples=n_pooled,
            note=f"all {n_pooled} correction samples are {class_label(interfering).lower()}",
        )
        stats = LeafStats(total, total if interfering else 0.0, total, n_pooled)
        leaves = [] if interfering else [(rule, stats, [0])]
    else:
        tree = fit_tree(fit_x, fit_y, fit_weight)
        arrays = TreeArrays.from_estimator(tree)
        leaf_of_row = apply_rows(arrays, fit_x)
        n_nodes = arrays.children_left.size
        leaf_weight = np.bincount(leaf_of_row, weights=fit_weight, minlength=n_nodes)
        leaf_int = np.bincount(
            leaf_of_row, weights=np.where(fit_y, fit_weight, 0.0), minlength=n_nodes
        )
        leaf_count = np.bincount(leaf_of_row, weights=fit_count, minlength=n_nodes)
        leaves = []
        # Only the non-interfering leaves are candidates; a rule's sample count is the
        # pooled samples reaching it, not the merged rows the tree was grown on.
        pooled = replace(arrays, n_samples=leaf_count.astype(np.int64))
        correction_rules = leaf_rules(pooled, tuple(ROBOT_ATTRIBUTES), ~arrays.interfering)
        for node, path in leaves_of(arrays).items():
            if arrays.interfering[node]:
                continue
            stats = LeafStats(float(leaf_weight[node]), float(leaf_int[node]), total, n_pooled)
            leaves.append((correction_rules[node], stats, path))
    scored = [
        (make_candidate(rule, stats, criterion, grid, current), path)
        for rule, stats, path in leaves
    ]
    ranked = rank_candidates([c for c, _ in scored])
    without_target = [c for c, _ in scored if c.target is None]
    takeable = [
        c for c in ranked if allowed is None or (c.target is not None and allowed(c.target))
    ]
    chosen = takeable[0] if takeable else None
    chosen_path: tuple[int, ...] = ()
    if chosen is not None:
        chosen_path = tuple(next(p for c, p in scored if c is chosen))
    return Correction(
        criterion=criterion,
        human_ids=tuple(p.human_id if p.human_id is not None else -1 for p in predictions),
        correction_set_sizes=tuple(m.size for m in sets),
        human_weights=tuple(_unit_total(m.size, compiled) for m in sets),
        candidates=tuple(ranked + without_target),
        chosen=chosen,
        decision_path=chosen_path,
        tree=tree,
    )


def unexplored_commands(x: FloatArray, grid: TrainingGrid) -> list[tuple[float, float]]:
    """Grid commands no pooled ``(v_r, lane)`` row of ``x`` is nearest to, velocity-major."""
    velocities = np.asarray(grid.velocities)
    seen_v = velocities[np.argmin(np.abs(x[:, 0:1] - velocities), axis=1)]
    seen_lane = nearest_lane(x[:, 1], grid.lanes)
    seen = set(zip(seen_v.tolist(), seen_lane.tolist(), strict=True))
    return [c for c in grid.commands() if c not in seen]


def tree_choice(
    correction: Correction,
    pooled_x: FloatArray,
    *,
    grid: TrainingGrid,
    exploration: bool,
    rng: np.random.Generator,
    failsafe: tuple[float, float],
    allowed: Callable[[tuple[float, float]], bool] | None = None,
) -> tuple[Action, tuple[float, float], str]:
    """The action, command and reason the correction tree leads to.

    The chosen leaf's grid command; with none, and ``exploration``, a grid command drawn from
    ``rng`` among those absent from the pooled ``(v_r, lane)`` rows ``pooled_x`` (and, given
    ``allowed``, among those it allows); with none left, the fail-safe ``(speed m/s, lane m)``.
    """
    chosen = correction.chosen
    if chosen is not None and chosen.target is not None:
        return (
            "correct",
            chosen.target,
            f"best non-interfering leaf of the correction tree ({correction.criterion} score "
            f"{chosen.score:.3g})",
        )
    unexplored = unexplored_commands(pooled_x, grid)
    if allowed is not None:
        unexplored = [c for c in unexplored if allowed(c)]
    if exploration and unexplored:
        pick = unexplored[int(rng.integers(len(unexplored)))]
        return (
            "explore",
            pick,
            f"no non-interfering leaf; trying one of {len(unexplored)} grid commands absent "
            "from the correction data",
        )
    why = "no non-interfering leaf and " + (
        "exploration is off" if not exploration else "every grid command occurs in the data"
    )
    return "failsafe", failsafe, why + "; slow down and avoid reactively"
