"""Explanations and counterfactuals read off local trees (paper Sec. IV-B)."""

from __future__ import annotations

import json
import math

import numpy as np
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st
from monitor_synthetic import GRID, synthetic_samples

from interpnav.monitor import Condition, InterferenceMonitor, Prediction, Rule
from interpnav.types import ATTRIBUTE_NAMES

# Shrinking refits many monitors and can take minutes; a failing example is reported unshrunk.
SETTINGS = settings(
    max_examples=20,
    deadline=None,
    derandomize=True,
    phases=[Phase.explicit, Phase.reuse, Phase.generate],
    suppress_health_check=[HealthCheck.too_slow],
)


def test_condition_renders_like_the_paper() -> None:
    assert Condition("d_dot", upper=0.24, upper_inclusive=True).render() == "d_dot <= 0.24"
    assert Condition("dx", lower=1.15).render() == "dx > 1.15"
    assert Condition("d_dot", lower=-0.45, upper=0.24, upper_inclusive=True).render() == (
        "-0.45 < d_dot <= 0.24"
    )
    assert Condition("theta", lower=-56.0, lower_inclusive=True).render() == "theta >= -56"
    rule = Rule(
        conditions=(
            Condition("d_dot", upper=0.24, upper_inclusive=False),
            Condition("dx", upper=1.76, upper_inclusive=False),
        ),
        interfering=True,
    )
    assert rule.render() == "{d_dot < 0.24, dx < 1.76}"


def test_condition_contains_respects_inclusive_flags() -> None:
    closed = Condition("d", lower=1.0, upper=2.0, lower_inclusive=True, upper_inclusive=True)
    open_ = Condition("d", lower=1.0, upper=2.0)
    assert closed.contains(1.0) and closed.contains(2.0)
    assert not open_.contains(1.0) and not open_.contains(2.0)
    assert open_.contains(1.5) and not open_.contains(2.5)


def _box_points(
    rule: Rule, low: np.ndarray, high: np.ndarray, rng: np.random.Generator, n: int
) -> np.ndarray:
    """``n`` random points satisfying ``rule``; free attributes span [low, high]."""
    lo = low.copy()
    hi = high.copy()
    for c in rule.conditions:
        j = ATTRIBUTE_NAMES.index(c.attribute)
        if math.isfinite(c.lower):
            lo[j] = c.lower
        if math.isfinite(c.upper):
            hi[j] = c.upper
        if not math.isfinite(c.lower):
            lo[j] = min(lo[j], hi[j] - 1.0)
        if not math.isfinite(c.upper):
            hi[j] = max(hi[j], lo[j] + 1.0)
    points = rng.uniform(lo, hi, size=(n, len(ATTRIBUTE_NAMES)))
    # Points on the bounds are the hard cases: the upper bound belongs to the box.
    points[0] = hi
    points[1] = lo
    # scikit-learn routes float32 values; float32-representable points are routed exactly.
    points = points.astype(np.float32).astype(np.float64)
    inside = np.array([rule.contains(dict(zip(ATTRIBUTE_NAMES, p, strict=True))) for p in points])
    return np.asarray(points[inside])


def _check_prediction(p: Prediction, rng: np.random.Generator) -> None:
    rounded = np.asarray(p.attributes, dtype=np.float32).astype(np.float64)
    assert p.explanation.contains(dict(zip(ATTRIBUTE_NAMES, rounded, strict=True)))
    assert p.explanation.interfering == p.interfering
    assert p.local_set.shape == (p.local_set_size, 8)
    json.dumps(p.to_dict())
    if p.tree is None:
        assert p.one_class
        assert np.all(p.local_labels == p.interfering)
        assert p.counterfactuals == ()
        return
    low = p.local_set.min(axis=0) - 1.0
    high = p.local_set.max(axis=0) + 1.0
    assert bool(p.tree.predict(np.array([p.attributes]))[0]) == p.interfering
    assert int(p.tree.apply(np.array([p.attributes]))[0]) == p.leaf_id
    assert p.decision_path[0] == 0 and p.decision_path[-1] == p.leaf_id
    inside = _box_points(p.explanation, low, high, rng, 200)
    assert inside.shape[0] > 0
    assert np.all(p.tree.predict(inside) == p.interfering)
    assert np.all(p.tree.apply(inside) == p.leaf_id)
    assert len(p.counterfactuals) < int(p.tree.get_n_leaves())
    for rule in p.counterfactuals:
        assert rule.interfering != p.interfering
        points = _box_points(rule, low, high, rng, 100)
        assert points.shape[0] > 0
        assert np.all(p.tree.predict(points) != p.interfering)
        assert np.all(p.tree.apply(points) == rule.leaf_id)
    # Every leaf of the opposite class is a counterfactual, and nothing else is.
    leaves = np.flatnonzero(p.tree.tree_.children_left == -1)
    opposite = {
        int(leaf)
        for leaf in leaves
        if bool(p.tree.classes_[np.argmax(p.tree.tree_.value[leaf, 0])]) != p.interfering
    }
    assert {r.leaf_id for r in p.counterfactuals} == opposite


@SETTINGS
@given(
    seed=st.integers(0, 10_000),
    n=st.integers(200, 2000),
    noise=st.floats(0.0, 0.3),
    delta=st.one_of(st.none(), st.floats(0.3, 3.0)),
    max_depth=st.one_of(st.none(), st.integers(1, 8)),
    min_samples_leaf=st.integers(1, 10),
)
def test_explanations_and_counterfactuals_are_the_tree_boxes(
    seed: int,
    n: int,
    noise: float,
    delta: float | None,
    max_depth: int | None,
    min_samples_leaf: int,
) -> None:
    samples = synthetic_samples(n, seed, noise=noise)
    monitor = InterferenceMonitor(
        delta=delta, max_depth=max_depth, min_samples_leaf=min_samples_leaf, random_state=seed
    ).fit(samples, GRID)
    rng = np.random.default_rng(seed)
    observations = np.concatenate(
        [samples.attributes[rng.choice(n, 2)], synthetic_samples(2, seed + 1).attributes]
    )
    for p in monitor.predict(observations):
        _check_prediction(p, rng)
        assert p.local_set_size >= min(monitor.min_local_size, n)


def test_leaf_rules_and_apply_rows_equal_the_per_path_forms() -> None:
    from sklearn.tree import DecisionTreeClassifier

    from interpnav.monitor.rules import TreeArrays, apply_rows, leaf_rule, leaf_rules, leaves_of

    rng = np.random.default_rng(0)
    names = tuple("abcdefgh")
    for trial in range(60):
        n = int(rng.integers(5, 300))
        x = np.round(rng.normal(size=(n, 8)), int(rng.integers(0, 3)))
        y = x[:, 0] + rng.normal(size=n) > 0
        if y.all() or not y.any():
            continue
        depth = int(rng.choice([1, 3, 6, 12]))
        estimator = DecisionTreeClassifier(max_depth=depth, random_state=trial).fit(x, y)
        arrays = TreeArrays.from_estimator(estimator)
        fast = leaf_rules(arrays, names)
        slow = {leaf: leaf_rule(arrays, path, names) for leaf, path in leaves_of(arrays).items()}
        assert list(fast) == list(slow)
        assert all(fast[leaf] == slow[leaf] for leaf in slow)
        # A subset of the leaves: the same rules, in the same order, and no others.
        wanted = rng.random(arrays.children_left.size) < 0.3
        subset = leaf_rules(arrays, names, wanted)
        assert list(subset) == [leaf for leaf in slow if wanted[leaf]]
        assert all(subset[leaf] == slow[leaf] for leaf in subset)
        np.testing.assert_array_equal(apply_rows(arrays, x), estimator.apply(x))
