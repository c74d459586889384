"""Benchmark statistics: Wilson intervals against published values, per-planner figures."""

from __future__ import annotations

import math

import pytest
from scipy.stats import binomtest

from interpnav.bench.stats import (
    TrialOutcome,
    paired_difference,
    summarize_planner,
    wilson_interval,
)
from interpnav.types import InterpnavError

# Newcombe (1998), Statistics in Medicine 17:857-872, Table I, method 3 (Wilson score).
NEWCOMBE_WILSON = [
    (81, 263, 0.2553, 0.3662),
    (15, 148, 0.0624, 0.1605),
    (0, 20, 0.0000, 0.1611),
    (1, 29, 0.0061, 0.1718),
]


@pytest.mark.parametrize(("k", "n", "low", "high"), NEWCOMBE_WILSON)
def test_wilson_interval_matches_newcombes_table(k: int, n: int, low: float, high: float) -> None:
    got_low, got_high = wilson_interval(k, n)
    assert got_low == pytest.approx(low, abs=5e-5)
    assert got_high == pytest.approx(high, abs=5e-5)


@pytest.mark.parametrize(("k", "n"), [(36, 50), (50, 50), (7, 10), (3, 1000)])
def test_wilson_interval_matches_scipy(k: int, n: int) -> None:
    expected = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    low, high = wilson_interval(k, n)
    assert low == pytest.approx(expected.low, abs=1e-12)
    assert high == pytest.approx(expected.high, abs=1e-12)


def test_wilson_interval_of_the_papers_72_percent_over_50_trials() -> None:
    low, high = wilson_interval(36, 50)
    assert (round(low, 4), round(high, 4)) == (0.5833, 0.8253)
    assert wilson_interval(50, 50)[1] == 1.0 and wilson_interval(0, 50)[0] == 0.0


def test_wilson_interval_narrows_with_confidence() -> None:
    wide = wilson_interval(30, 50, 0.99)
    narrow = wilson_interval(30, 50, 0.90)
    assert wide[0] < narrow[0] < 0.6 < narrow[1] < wide[1]


@pytest.mark.parametrize(
    ("k", "n", "confidence", "message"),
    [
        (0, 0, 0.95, "at least one trial"),
        (6, 5, 0.95, "successes"),
        (-1, 5, 0.95, "successes"),
        (1, 5, 1.0, "confidence"),
    ],
)
def test_wilson_interval_rejects_bad_input(k: int, n: int, confidence: float, message: str) -> None:
    with pytest.raises(InterpnavError, match=message):
        wilson_interval(k, n, confidence)


def outcome(planner: str, trial: int, **metrics: object) -> TrialOutcome:
    base: dict[str, object] = {
        "interference_free": True,
        "interference_events": 0,
        "min_distance_m": 2.0,
        "max_path_deviation_m": 0.0,
        "reached_goal": True,
        "success": True,
        "time_to_goal_s": 20.0,
        "path_length_m": 12.0,
    }
    base.update(metrics)
    return TrialOutcome(
        scenario="s",
        planner=planner,
        trial=trial,
        seed=trial,
        status="ok",
        **base,  # type: ignore[arg-type]
    )


def test_summary_figures_of_hand_made_trials() -> None:
    outcomes = [
        outcome("dt", 0, decision_ms=(1.0, 2.0, 3.0)),
        outcome(
            "dt",
            1,
            interference_free=False,
            interference_events=2,
            min_distance_m=1.0,
            max_path_deviation_m=0.4,
            decision_ms=(4.0,),
        ),
        outcome(
            "dt",
            2,
            success=False,
            reached_goal=False,
            time_to_goal_s=None,
            min_distance_m=3.0,
            decision_ms=(5.0,),
        ),
        TrialOutcome(scenario="s", planner="dt", trial=3, seed=3, status="failed", error="boom"),
        outcome("straight", 0, min_distance_m=0.1),
    ]
    summary = summarize_planner("dt", outcomes)
    assert summary.trials == 4 and summary.failed_trials == 1
    assert summary.interference_free_rate == pytest.approx(2 / 3)
    low, high = wilson_interval(2, 3)
    assert summary.interference_free_rate_ci95_low == pytest.approx(low)
    assert summary.interference_free_rate_ci95_high == pytest.approx(high)
    assert summary.mean_min_distance_m == pytest.approx(2.0)
    assert summary.success_rate == pytest.approx(2 / 3)
    assert summary.mean_time_to_goal_s == pytest.approx(20.0)
    assert summary.mean_max_path_deviation_m == pytest.approx(0.4 / 3)
    assert summary.mean_interference_events == pytest.approx(2 / 3)
    # Pooled over the five decisions: 1, 2, 3, 4, 5.
    assert summary.decision_ms_p50 == pytest.approx(3.0)
    assert summary.decision_ms_p95 == pytest.approx(4.8)
    assert summary.decision_ms_max == pytest.approx(5.0)
    assert set(summary.to_dict()) >= {
        "trials",
        "interference_free_rate",
        "mean_min_distance_m",
        "success_rate",
        "mean_time_to_goal_s",
        "mean_max_path_deviation_m",
        "mean_interference_events",
        "decision_ms_p50",
        "decision_ms_p95",
        "decision_ms_max",
    }


def test_summary_without_decisions_or_runs_is_none_not_nan() -> None:
    straight = summarize_planner("straight", [outcome("straight", 0)])
    assert straight.decision_ms_p50 is None and straight.decision_ms_max is None
    failed = TrialOutcome(scenario="s", planner="orca", trial=0, seed=0, status="failed", error="x")
    nothing = summarize_planner("orca", [failed])
    assert nothing.trials == 1 and nothing.failed_trials == 1
    assert nothing.interference_free_rate is None and nothing.mean_min_distance_m is None


def test_trial_row_reduces_decision_times_and_keeps_infinite_distance() -> None:
    row = outcome("dt", 0, min_distance_m=math.inf, decision_ms=(2.0, 4.0)).row()
    assert row["decisions"] == 2 and row["decision_ms_p50"] == pytest.approx(3.0)
    assert row["min_distance_m"] == math.inf


def test_correction_validity_is_pooled_over_the_corrections_of_every_trial() -> None:
    outcomes = [
        outcome("dt", 0, applied_corrections=10, valid_corrections=9, correction_validity=0.9),
        outcome("dt", 1, applied_corrections=2, valid_corrections=0, correction_validity=0.0),
        outcome("dt", 2, applied_corrections=0, valid_corrections=0, correction_validity=None),
        TrialOutcome(scenario="s", planner="dt", trial=3, seed=3, status="failed", error="x"),
    ]
    summary = summarize_planner("dt", outcomes)
    # 9 of 12 corrections, not the mean of the trials' shares (0.45).
    assert (summary.applied_corrections, summary.valid_corrections) == (12, 9)
    assert summary.correction_validity == pytest.approx(0.75)
    low, high = wilson_interval(9, 12)
    assert summary.correction_validity_ci95_low == pytest.approx(low)
    assert summary.correction_validity_ci95_high == pytest.approx(high)
    assert summary.to_dict()["correction_validity"] == pytest.approx(0.75)
    row = outcomes[0].row()
    assert (row["applied_corrections"], row["valid_corrections"]) == (10, 9)
    assert row["correction_validity"] == 0.9
    # Trials without corrections: counted (0) but no validity.
    none = summarize_planner("dt", outcomes[2:])
    assert none.applied_corrections == 0 and none.correction_validity is None
    assert none.correction_validity_ci95_low is None
    # Trials that did not count them (older outcomes): None, not 0.
    assert summarize_planner("straight", [outcome("straight", 0)]).applied_corrections is None


def test_paired_difference_matches_the_published_example() -> None:
    # Fagerland, Lydersen and Laake (2014), the airway hyper-responsiveness example: 21
    # paired trials, 1 both, 1 only the first, 7 only the second, 12 neither. They give the
    # difference -0.286, Newcombe's hybrid score interval (-0.502, -0.036) and the exact
    # McNemar p = 0.070 (2 * 9/256).
    result = paired_difference(1, 1, 7, 12)
    assert result.difference == pytest.approx(-6 / 21)
    assert (result.ci95_low, result.ci95_high) == pytest.approx((-0.502, -0.036), abs=5e-4)
    assert result.mcnemar_p == pytest.approx(2 * 9 / 256)
    assert result.verdict == "below"


def test_paired_difference_is_antisymmetric_and_near_wald_for_many_trials() -> None:
    forward = paired_difference(700, 120, 60, 120)
    backward = paired_difference(700, 60, 120, 120)
    assert backward.difference == -forward.difference
    assert (backward.ci95_low, backward.ci95_high) == pytest.approx(
        (-forward.ci95_high, -forward.ci95_low)
    )
    # The Wald interval of a paired difference: (b - c)/n +- z sqrt(b + c - (b - c)^2/n)/n.
    n, b, c = 1000, 120, 60
    half = 1.959964 * math.sqrt(b + c - (b - c) ** 2 / n) / n
    assert forward.ci95_low == pytest.approx(0.06 - half, abs=2e-3)
    assert forward.ci95_high == pytest.approx(0.06 + half, abs=2e-3)
    assert forward.verdict == "above"
    assert forward.mcnemar_p == pytest.approx(binomtest(60, 180, 0.5).pvalue, rel=1e-9)


def test_paired_difference_without_discordant_trials_is_not_a_point() -> None:
    same = paired_difference(90, 0, 0, 10)
    assert same.difference == 0.0 and same.mcnemar_p == 1.0 and same.verdict == "within"
    assert same.ci95_low < 0.0 < same.ci95_high
    # Ten wins out of ten discordant trials: above, however small n is.
    assert paired_difference(40, 10, 0, 50).verdict == "above"
    with pytest.raises(InterpnavError, match="at least one trial"):
        paired_difference(0, 0, 0, 0)
    with pytest.raises(InterpnavError, match="counts >= 0"):
        paired_difference(1, -1, 0, 0)
