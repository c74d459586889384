"""Episode metrics on hand-built records with answers worked out by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from interpnav.metrics import (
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
from interpnav.types import EpisodeRecord, InterferenceEvent, InterpnavError

NAN = math.nan


def record(
    *, reached: bool = True, events: tuple[InterferenceEvent, ...] | None = None
) -> EpisodeRecord:
    # Robot: (0,0) -> (3,4) -> (3,4) -> (6,8): path length 5 + 0 + 5 = 10 m.
    robot = np.array([[0.0, 0.0], [3.0, 4.0], [3.0, 4.0], [6.0, 8.0]])
    # Human 10: distances 2, 1, 2, absent. Human 20: absent, absent, 0.5, 2. Human 30: never.
    humans = np.array(
        [
            [[0.0, 2.0], [NAN, NAN], [NAN, NAN]],
            [[3.0, 5.0], [NAN, NAN], [NAN, NAN]],
            [[3.0, 6.0], [3.0, 4.5], [NAN, NAN]],
            [[NAN, NAN], [6.0, 10.0], [NAN, NAN]],
        ]
    )
    # Shadow: human 10 deviates by 0, 0.5, 2 (row 3 not comparable); human 20 by 0.75 at row 3.
    intended = np.array(
        [
            [[0.0, 2.0], [NAN, NAN], [NAN, NAN]],
            [[3.0, 5.5], [NAN, NAN], [NAN, NAN]],
            [[3.0, 8.0], [NAN, NAN], [NAN, NAN]],
            [[3.0, 9.0], [6.0, 10.75], [NAN, NAN]],
        ]
    )
    if events is None:
        events = (
            InterferenceEvent(human_id=20, step=2, time_s=1.0, distance_m=0.5),
            InterferenceEvent(human_id=10, step=1, time_s=0.5, distance_m=1.0),
            InterferenceEvent(human_id=10, step=3, time_s=1.5, distance_m=1.2),
        )
    return EpisodeRecord(
        dt_s=0.5,
        delta_th_m=1.5,
        times=np.arange(4) * 0.5,
        robot_position=robot,
        robot_heading=np.zeros(4),
        robot_velocity=np.zeros((4, 2)),
        human_ids=np.array([10, 20, 30]),
        human_position=humans,
        human_velocity=np.zeros((4, 3, 2)),
        intended_position=intended,
        events=events,
        robot_goal=np.array([6.0, 8.0]),
        reached_goal=reached,
        terminated=reached,
        truncated=not reached,
    )


def test_interference_metrics() -> None:
    r = record()
    assert interference_count(r) == 3
    assert interference_counts(r) == {10: 2, 20: 1, 30: 0}
    assert first_interference_times(r) == {10: 0.5, 20: 1.0, 30: None}
    assert [e.step for e in interference_events(r)] == [1, 2, 3]
    assert not interference_free(r)
    assert interference_free(record(events=()))


def test_distances() -> None:
    r = record()
    assert min_distance_per_human(r) == {10: 1.0, 20: 0.5, 30: math.inf}
    assert min_robot_human_distance(r) == 0.5


def test_path_deviation() -> None:
    r = record()
    deviation = path_deviation_per_human(r)
    assert deviation[10] == pytest.approx(2.0)
    assert deviation[20] == pytest.approx(0.75)
    assert math.isnan(deviation[30])
    assert max_path_deviation(r) == pytest.approx(2.0)


def test_goal_and_path_length() -> None:
    assert reached_goal(record()) and time_to_goal(record()) == 1.5
    assert not reached_goal(record(reached=False)) and time_to_goal(record(reached=False)) is None
    assert robot_path_length(record()) == pytest.approx(10.0)


def test_episode_metrics_collects_everything() -> None:
    metrics = episode_metrics(record())
    assert metrics.interference_count == 3
    assert metrics.min_robot_human_distance_m == 0.5
    assert metrics.max_path_deviation_m == pytest.approx(2.0)
    assert metrics.time_to_goal_s == 1.5
    assert metrics.robot_path_length_m == pytest.approx(10.0)


def test_empty_crowd_metrics() -> None:
    r = EpisodeRecord(
        dt_s=0.1,
        delta_th_m=1.5,
        times=np.arange(3) * 0.1,
        robot_position=np.array([[0.0, 0.0], [0.1, 0.0], [0.2, 0.0]]),
        robot_heading=np.zeros(3),
        robot_velocity=np.zeros((3, 2)),
        human_ids=np.zeros(0, dtype=np.int64),
        human_position=np.zeros((3, 0, 2)),
        human_velocity=np.zeros((3, 0, 2)),
        intended_position=np.zeros((3, 0, 2)),
        events=(),
        robot_goal=np.array([0.2, 0.0]),
        reached_goal=True,
        terminated=True,
        truncated=False,
    )
    assert interference_free(r)
    assert min_robot_human_distance(r) == math.inf
    assert max_path_deviation(r) == 0.0
    assert path_deviation_per_human(r) == {}
    assert robot_path_length(r) == pytest.approx(0.2)


def test_record_with_inconsistent_shapes_is_rejected() -> None:
    good = record()
    with pytest.raises(InterpnavError, match="human_position must have shape"):
        EpisodeRecord(
            dt_s=good.dt_s,
            delta_th_m=good.delta_th_m,
            times=good.times,
            robot_position=good.robot_position,
            robot_heading=good.robot_heading,
            robot_velocity=good.robot_velocity,
            human_ids=good.human_ids,
            human_position=good.human_position[:, :2],
            human_velocity=good.human_velocity,
            intended_position=good.intended_position,
            events=good.events,
            robot_goal=good.robot_goal,
            reached_goal=True,
            terminated=True,
            truncated=False,
        )
