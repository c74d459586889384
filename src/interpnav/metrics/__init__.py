"""Metrics: pure functions from a recorded episode to numbers."""

from interpnav.metrics.episode import (
    EpisodeMetrics,
    episode_metrics,
    first_interference_times,
    interference_count,
    interference_counts,
    interference_events,
    interference_free,
    max_path_deviation,
    min_distance_per_human,
    min_robot_human_distance,
    path_deviation_per_human,
    reached_goal,
    robot_path_length,
    time_to_goal,
)

__all__ = [
    "EpisodeMetrics",
    "episode_metrics",
    "first_interference_times",
    "interference_count",
    "interference_counts",
    "interference_events",
    "interference_free",
    "max_path_deviation",
    "min_distance_per_human",
    "min_robot_human_distance",
    "path_deviation_per_human",
    "reached_goal",
    "robot_path_length",
    "time_to_goal",
]
