"""Scoring and ranking of correction-tree leaves on hand-built statistics (paper Sec. IV-C)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from interpnav.monitor import (
    CandidateLeaf,
    Condition,
    LeafStats,
    Rule,
    command_change,
    grid_target,
    rank_candidates,
    score_leaf,
)
from interpnav.monitor.correction import make_candidate
from interpnav.monitor.fast_cart import fit_gini_tree
from interpnav.types import TrainingGrid

GRID = TrainingGrid()


def _rule(*conditions: Condition) -> Rule:
    return Rule(conditions=conditions, interfering=False)


def _candidate(
    score: float, weight: float, target: tuple[float, float] | None, change: float
) -> CandidateLeaf:
    return CandidateLeaf(
        rule=_rule(),
        stats=LeafStats(weight, 0.0, 10.0, 100),
        score=score,
        target=target,
        change=change,
    )


def test_node_error_and_node_risk_follow_their_definitions() -> None:
    stats = LeafStats(weight=2.0, interfering_weight=0.5, total_weight=8.0, n_fitted=80)
    assert stats.node_error == pytest.approx(0.25)
    gini = 1 - 0.25**2 - 0.75**2
    assert stats.node_risk == pytest.approx(gini * 2.0 / 8.0)
    assert score_leaf(stats, "node-risk") == pytest.approx(0.25 * gini * 0.25)
    # Effective counts: 2/8 of 80 samples = 20, of which 5 interfering -> (5+1)/(20+2).
    assert stats.laplace_error == pytest.approx(6 / 22)
    assert score_leaf(stats, "laplace") == pytest.approx(6 / 22)


def test_node_risk_prefers_a_one_sample_pure_leaf_laplace_the_large_nearly_pure_one() -> None:
    tiny_pure = LeafStats(weight=1.0, interfering_weight=0.0, total_weight=200.0, n_fitted=200)
    big_nearly_pure = LeafStats(
        weight=100.0, interfering_weight=1.0, total_weight=200.0, n_fitted=200
    )
    assert score_leaf(tiny_pure, "node-risk") < score_leaf(big_nearly_pure, "node-risk")
    assert score_leaf(big_nearly_pure, "laplace") < score_leaf(tiny_pure, "laplace")
    assert score_leaf(tiny_pure, "laplace") == pytest.approx(1 / 3)
    assert score_leaf(big_nearly_pure, "laplace") == pytest.approx(2 / 102)


def test_ties_go_to_support_then_smaller_change_then_higher_velocity() -> None:
    best_score = _candidate(0.1, 1.0, (0.2, 0.0), 5.0)
    more_support = _candidate(0.2, 9.0, (0.2, 0.0), 5.0)
    less_support = _candidate(0.2, 3.0, (0.4, 0.0), 0.0)
    smaller_change = _candidate(0.2, 3.0, (0.2, 1.0), 0.5)
    higher_velocity = _candidate(0.2, 3.0, (1.0, -1.0), 1.0)
    lower_velocity = _candidate(0.2, 3.0, (0.6, 2.0), 1.0)
    no_target = _candidate(0.0, 50.0, None, math.inf)
    ranked = rank_candidates(
        [
            lower_velocity,
            higher_velocity,
            smaller_change,
            less_support,
            more_support,
            no_target,
            best_score,
        ]
    )
    assert ranked == [
        best_score,
        more_support,
        less_support,
        smaller_change,
        higher_velocity,
        lower_velocity,
    ]


def test_scores_equal_to_twelve_decimals_are_ties() -> None:
    a = _candidate(0.1 + 0.2, 1.0, (0.2, 0.0), 0.0)
    b = _candidate(0.3, 2.0, (0.2, 0.0), 0.0)
    assert rank_candidates([a, b]) == [b, a]


def test_command_change_is_normalised_by_the_grid_spans() -> None:
    # Velocity span 0.8 m/s, lane span 4 m.
    assert command_change((0.6, 0.0), (0.2, 2.0), GRID) == pytest.approx(0.4 / 0.8 + 2.0 / 4.0)
    single = TrainingGrid(velocities=(0.5,), lanes=(0.0,))
    assert command_change((0.5, 0.0), (0.7, 1.0), single) == pytest.approx(0.2 + 1.0)


def test_grid_target_is_the_closest_grid_command_inside_the_box() -> None:
    rule = _rule(
        Condition("v_r", upper=0.5, upper_inclusive=True),
        Condition("lane", lower=0.5),
    )
    assert grid_target(rule, GRID, (0.6, 0.0)) == (0.4, 1.0)
    assert grid_target(rule, GRID, (0.2, 2.0)) == (0.2, 2.0)
    empty = _rule(Condition("v_r", lower=0.45, upper=0.5, upper_inclusive=True))
    assert grid_target(empty, GRID, (0.6, 0.0)) is None
    # Equal distance: the higher velocity wins.
    band = _rule(Condition("lane", upper=-0.5, upper_inclusive=True))
    assert grid_target(band, GRID, (0.6, 0.0)) == (0.6, -1.0)
    wide = _rule(Condition("lane", upper=0.5, upper_inclusive=True))
    assert grid_target(wide, TrainingGrid(velocities=(0.2, 0.6), lanes=(0.0,)), (0.4, 0.0)) == (
        0.6,
        0.0,
    )


def test_make_candidate_scores_and_measures_the_change() -> None:
    rule = _rule(Condition("lane", lower=1.5))
    stats = LeafStats(weight=1.0, interfering_weight=0.0, total_weight=2.0, n_fitted=20)
    candidate = make_candidate(rule, stats, "node-risk", GRID, (0.6, 0.0))
    assert candidate.target == (0.6, 2.0)
    assert candidate.change == pytest.approx(0.5)
    assert candidate.score == 0.0
    assert candidate.to_dict()["target"] == [0.6, 2.0]


def _merge_rows(
    x: np.ndarray, y: np.ndarray, weight: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Identical (features, label) rows merged, their weights summed and counted (rows in
    label-fastest, last-column-slowest code order)."""
    code = y.astype(np.int64)
    stride = 2
    for column in range(x.shape[1]):
        _, inverse = np.unique(x[:, column], return_inverse=True)
        code = code + stride * inverse.reshape(-1).astype(np.int64)
        stride *= int(inverse.max()) + 1
    codes, first, inverse = np.unique(code, return_index=True, return_inverse=True)
    inverse = inverse.reshape(-1)
    merged_weight = np.bincount(inverse, weights=weight, minlength=codes.size)
    count = np.bincount(inverse, minlength=codes.size)
    return np.ascontiguousarray(x[first]), y[first], merged_weight, count


@settings(max_examples=25, deadline=None, derandomize=True)
@given(seed=st.integers(0, 100_000), n=st.integers(20, 3000), max_depth=st.integers(1, 8))
def test_merged_rows_grow_the_same_correction_tree(seed: int, n: int, max_depth: int) -> None:
    rng = np.random.default_rng(seed)
    x = np.column_stack([rng.choice(GRID.velocities, n), rng.choice(GRID.lanes, n)])
    y = rng.random(n) < 0.2 + 0.6 * (x[:, 0] > 0.5) * (np.abs(x[:, 1]) < 1.5)
    if y.all() or not y.any():
        return
    # Powers of two keep every weighted sum exact, so no rounding can break a tie between two
    # equally good splits differently in the raw and the merged data (with 1/7, 1/13, 1/40 it
    # can: seed 197, n 20, depth 1 splits on the other feature).
    weight = rng.choice([1 / 8, 1 / 16, 1 / 32], n)
    raw = fit_gini_tree(
        x, y, max_depth=max_depth, min_samples_leaf=1, random_state=3, sample_weight=weight
    )
    mx, my, mw, count = _merge_rows(x, y, weight)
    assert count.sum() == n and mw.sum() == pytest.approx(weight.sum())
    merged = fit_gini_tree(
        mx, my, max_depth=max_depth, min_samples_leaf=1, random_state=3, sample_weight=mw
    )
    # Raw sums can leave a pure node with impurity 3e-16 > eps, which scikit-learn then splits
    # into same-class leaves; apart from such splits the trees agree.
    grid = np.array(GRID.commands())
    np.testing.assert_array_equal(raw.predict(grid), merged.predict(grid))
    raw_splits = set(zip(raw.tree_.feature.tolist(), raw.tree_.threshold.tolist(), strict=True))
    merged_splits = set(
        zip(merged.tree_.feature.tolist(), merged.tree_.threshold.tolist(), strict=True)
    )
    assert merged_splits <= raw_splits
