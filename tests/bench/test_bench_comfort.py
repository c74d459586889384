"""Contact and comfort metrics through the benchmark: trials, summaries, tables, files."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import pytest

from interpnav.bench.harness import (
    BenchResult,
    BenchSpec,
    markdown_table,
    run_benchmark,
    write_benchmark,
)
from interpnav.bench.stats import TrialOutcome, summarize_planner, wilson_interval
from interpnav.metrics import collision_count, min_time_to_collision, zone_time_shares
from interpnav.planners.straight import StraightPlanner
from interpnav.runner import run_episode
from interpnav.scenarios import load_scenario

NEW_TRIAL_COLUMNS = (
    "collision_free",
    "collisions",
    "intimate_time_share",
    "personal_time_share",
    "social_time_share",
    "min_time_to_collision_s",
    "path_irregularity_rad",
    "mean_jerk_mps3",
)


def trial(trial: int, **metrics: object) -> TrialOutcome:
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
        planner="dt",
        trial=trial,
        seed=trial,
        status="ok",
        **base,  # type: ignore[arg-type]
    )


def hand_made_trials() -> list[TrialOutcome]:
    return [
        trial(
            0,
            collision_free=True,
            collisions=0,
            intimate_time_share=0.0,
            personal_time_share=0.1,
            social_time_share=0.5,
            min_time_to_collision_s=math.inf,
            path_irregularity_rad=0.2,
            mean_jerk_mps3=1.0,
        ),
        trial(
            1,
            collision_free=False,
            collisions=3,
            collisions_while_moving=2,
            intimate_time_share=0.05,
            personal_time_share=0.3,
            social_time_share=0.7,
            min_time_to_collision_s=0.5,
            path_irregularity_rad=0.4,
            mean_jerk_mps3=2.0,
        ),
        trial(
            2,
            collision_free=False,
            collisions=1,
            collisions_while_moving=0,
            intimate_time_share=0.1,
            personal_time_share=0.2,
            social_time_share=0.6,
            min_time_to_collision_s=1.5,
            path_irregularity_rad=0.6,
            mean_jerk_mps3=6.0,
        ),
        TrialOutcome(scenario="s", planner="dt", trial=3, seed=3, status="failed", error="x"),
    ]


def test_summary_of_contact_and_comfort() -> None:
    summary = summarize_planner("dt", hand_made_trials())
    assert summary.collision_free_rate == pytest.approx(1 / 3)
    low, high = wilson_interval(1, 3)
    assert summary.collision_free_rate_ci95_low == pytest.approx(low)
    assert summary.collision_free_rate_ci95_high == pytest.approx(high)
    assert summary.collisions == 4  # 0 + 3 + 1, the failed trial not counted
    assert summary.collisions_while_moving == 2  # of the trials that counted them
    assert summary.mean_intimate_time_share == pytest.approx(0.05)
    assert summary.mean_personal_time_share == pytest.approx(0.2)
    assert summary.mean_social_time_share == pytest.approx(0.6)
    # The trial never on a collision course (inf) is left out: (0.5 + 1.5) / 2.
    assert summary.mean_min_time_to_collision_s == pytest.approx(1.0)
    assert summary.mean_path_irregularity_rad == pytest.approx(0.4)
    assert summary.mean_jerk_mps3 == pytest.approx(3.0)
    figures = summary.to_dict()
    assert figures["collisions"] == 4 and figures["collision_free_rate"] == pytest.approx(1 / 3)


def test_trials_without_contact_figures_summarise_to_none() -> None:
    summary = summarize_planner("dt", [trial(0)])
    assert summary.collision_free_rate is None and summary.collisions is None
    assert summary.mean_personal_time_share is None and summary.mean_jerk_mps3 is None


def test_trial_row_has_the_new_columns() -> None:
    row = hand_made_trials()[1].row()
    assert [row[c] for c in NEW_TRIAL_COLUMNS] == [False, 3, 0.05, 0.3, 0.7, 0.5, 0.4, 2.0]
    assert hand_made_trials()[0].row()["min_time_to_collision_s"] == math.inf


def hand_made_result(outcomes: tuple[TrialOutcome, ...] | None = None) -> BenchResult:
    outcomes = tuple(hand_made_trials()) if outcomes is None else outcomes
    return BenchResult(
        spec=BenchSpec("s", trials=len(outcomes), planners=("dt",)),
        scenario_name="s",
        delta_th_m=1.5,
        time_limit_s=20.0,
        dataset="",
        outcomes=outcomes,
        summaries=(summarize_planner("dt", outcomes),),
    )


def test_table_has_the_collision_and_comfort_columns() -> None:
    header, rule, row = markdown_table(hand_made_result()).splitlines()
    names = [c.strip() for c in header.strip("|").split("|")]
    assert names == [
        "planner",
        "trials",
        "interference-free (95% CI)",
        "collision-free",
        "collisions (while moving)",
        "wall contacts",
        "mean min distance (m)",
        "success",
        "mean time to goal (s)",
        "mean max path deviation (m)",
        "mean interference events",
        "time in personal zone",
        "min TTC (s)",
        "jerk (m/s^3)",
        "correction validity (95% CI) / corrections",
        "decision ms p50 / p95 / max",
    ]
    assert rule.count("---") == len(names)
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert len(cells) == len(names)
    assert cells[:5] == ["dt", "4 (1 failed)", "1.00 [0.44, 1.00]", "0.33", "4 (2)"]
    assert cells[5] == "n/a"  # these hand-made trials counted no wall contacts
    assert cells[11:15] == ["0.20", "1.00", "3.00", "n/a"]  # no correction counted


def test_summary_files_carry_the_new_figures(tmp_path: Path) -> None:
    out = write_benchmark(hand_made_result(), tmp_path, figures=False)
    figures = json.loads((out / "summary.json").read_text())["results"]["dt"]
    assert figures["collisions"] == 4
    assert figures["mean_min_time_to_collision_s"] == pytest.approx(1.0)
    (row,) = csv.DictReader((out / "summary.csv").open())
    assert row["collisions"] == "4" and float(row["mean_jerk_mps3"]) == pytest.approx(3.0)
    trials = list(csv.DictReader((out / "trials.csv").open()))
    assert set(NEW_TRIAL_COLUMNS) <= set(trials[0])
    assert trials[0]["min_time_to_collision_s"] == "inf"  # never on a collision course
    assert trials[3]["collisions"] == ""  # the failed trial


def test_a_benchmark_trial_has_the_runs_contact_and_comfort_metrics(tiny_scenario: str) -> None:
    spec = BenchSpec(tiny_scenario, trials=2, seed=3, planners=("straight",))
    result = run_benchmark(spec, jobs=1, progress=False)
    scenario = load_scenario(tiny_scenario)
    radii = {
        "robot_radius_m": scenario.config.robot.radius_m,
        "human_radius_m": scenario.config.humans.radius_m,
    }
    for outcome in result.outcomes:
        assert outcome.status == "ok"
        record = run_episode(scenario, StraightPlanner(), seed=outcome.seed)
        episode = record.episode
        assert outcome.collisions == record.metrics.collisions == collision_count(episode, **radii)
        assert outcome.collision_free == (outcome.collisions == 0)
        assert outcome.min_time_to_collision_s == min_time_to_collision(episode, **radii)
        shares = zone_time_shares(episode, robot_radius_m=radii["robot_radius_m"])
        assert outcome.personal_time_share == shares["personal"]
        assert outcome.path_irregularity_rad == record.metrics.path_irregularity_rad
        assert outcome.mean_jerk_mps3 == record.metrics.mean_jerk_mps3
        assert outcome.mean_jerk_mps3 is not None and outcome.mean_jerk_mps3 >= 0.0


def test_table_shows_the_pooled_correction_validity_with_its_interval() -> None:
    outcomes = (
        trial(0, applied_corrections=10, valid_corrections=9, correction_validity=0.9),
        trial(1, applied_corrections=2, valid_corrections=0, correction_validity=0.0),
    )
    header, _, row = markdown_table(hand_made_result(outcomes)).splitlines()
    names = [c.strip() for c in header.strip("|").split("|")]
    cells = dict(zip(names, (c.strip() for c in row.strip("|").split("|")), strict=True))
    low, high = wilson_interval(9, 12)
    assert cells["correction validity (95% CI) / corrections"] == (
        f"0.75 [{low:.2f}, {high:.2f}] / 12"
    )
