"""metrics.json: the contact and comfort metrics, written and read back, old files still read."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from typing import Any

from interpnav.io.run_dir import RunMetrics

COMFORT_KEYS = (
    "collisions",
    "collision_free",
    "min_time_to_collision_s",
    "intimate_time_share",
    "personal_time_share",
    "social_time_share",
    "path_irregularity_rad",
    "mean_jerk_mps3",
)


def old_metrics_json() -> dict[str, Any]:
    """A metrics.json as written before the contact and comfort metrics existed."""
    return {
        "scenario": "baseline",
        "seed": 0,
        "planner": "dt",
        "interference_free": True,
        "interference_events": 0,
        "min_distance_m": 1.7,
        "max_path_deviation_m": 0.0,
        "reached_goal": True,
        "time_to_goal_s": 11.2,
        "path_length_m": 6.1,
        "corrections": 2,
        "explorations": 0,
        "failsafe_steps": 0,
        "samples_added": 0,
        "decision_ms": {"p50": 1.0, "p95": 2.0, "max": 3.0},
        "delta_th_m": 1.5,
    }


def test_an_older_metrics_json_is_read_with_the_new_metrics_unknown() -> None:
    metrics = RunMetrics.from_dict(old_metrics_json())
    assert all(getattr(metrics, key) is None for key in COMFORT_KEYS)
    assert metrics.min_distance_m == 1.7


def test_the_new_metrics_round_trip_through_json() -> None:
    base = RunMetrics.from_dict(old_metrics_json())
    metrics = replace(
        base,
        collisions=2,
        collision_free=False,
        min_time_to_collision_s=math.inf,
        intimate_time_share=0.0,
        personal_time_share=0.25,
        social_time_share=0.75,
        path_irregularity_rad=0.125,
        mean_jerk_mps3=1.5,
    )
    text = json.dumps(metrics.to_dict(), allow_nan=False)  # inf must not reach the JSON
    data = json.loads(text)
    assert data["min_time_to_collision_s"] is None  # never on a collision course
    assert data["collisions"] == 2 and data["personal_time_share"] == 0.25
    again = RunMetrics.from_dict(data)
    assert again == metrics and again.min_time_to_collision_s == math.inf
    finite = replace(metrics, min_time_to_collision_s=0.8)
    assert RunMetrics.from_dict(json.loads(json.dumps(finite.to_dict()))) == finite
