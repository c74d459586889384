"""Proxemic zone shares, path irregularity and jerk on hand-made episodes, worked out by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest
from _episodes import NAN, episode

from interpnav.metrics import (
    PROXEMIC_ZONES_M,
    episode_metrics,
    mean_jerk,
    path_irregularity,
    zone_time_share,
    zone_time_shares,
)
from interpnav.types import EpisodeRecord, InterpnavError


def zone_episode() -> EpisodeRecord:
    # The robot (radius 0.3 m) stands at the origin for five rows. Centre distances:
    # person 1: 0.7, 1.4, 3.0, 5.0, absent; person 2: absent, absent, 1.0, absent, 3.8.
    # From the robot's edge (minus 0.3): row 0 nearest 0.4 (intimate), row 1 1.1 (personal),
    # row 2 min(2.7, 0.7) = 0.7 (personal), row 3 4.7 (outside all), row 4 3.5 (social).
    humans = np.full((5, 2, 2), NAN)
    humans[:4, 0] = [[0.7, 0.0], [0.0, 1.4], [-3.0, 0.0], [0.0, -5.0]]
    humans[2, 1] = [0.6, 0.8]
    humans[4, 1] = [3.8, 0.0]
    return episode(np.zeros((5, 2)), humans)


def test_zone_shares_are_nested_shares_of_rows_from_the_robots_edge() -> None:
    r = zone_episode()
    shares = zone_time_shares(r, robot_radius_m=0.3)
    assert shares == {"intimate": 0.2, "personal": 0.6, "social": 0.8}
    # Measured from the centre (robot radius 0), nearest 0.7, 1.4, 1.0, 5.0, 3.8: nobody within
    # 0.45 m; rows 0 and 2 within 1.2 m; rows 0, 1 and 2 within 3.6 m.
    assert zone_time_shares(r, robot_radius_m=0.0) == {
        "intimate": 0.0,
        "personal": 0.4,
        "social": 0.6,
    }
    assert zone_time_share(r, 5.0, robot_radius_m=0.3) == 1.0
    assert PROXEMIC_ZONES_M == {"intimate": 0.45, "personal": 1.2, "social": 3.6}


def test_zone_shares_without_people_are_zero_and_bad_radii_errors() -> None:
    empty = episode(np.zeros((4, 2)))
    assert zone_time_shares(empty, robot_radius_m=0.3) == {
        "intimate": 0.0,
        "personal": 0.0,
        "social": 0.0,
    }
    with pytest.raises(InterpnavError, match="zone_radius_m must be a positive number"):
        zone_time_share(empty, 0.0, robot_radius_m=0.3)
    with pytest.raises(InterpnavError, match="robot_radius_m must be a non-negative number"):
        zone_time_share(empty, 1.2, robot_radius_m=-0.1)


def test_path_irregularity_is_the_mean_heading_error_to_the_goal() -> None:
    robot = [[0.0, 0.0], [0.5, 0.0], [1.0, 0.0], [1.5, 0.0], [2.0, 0.0]]
    # The goal (4, 0) is straight along +x from every row. Heading errors: 0, pi/2, pi/4,
    # 3 pi/2 (wrapped: pi/2), 0 -> mean (pi/2 + pi/4 + pi/2) / 5 = pi/4.
    heading = [0.0, math.pi / 2, -math.pi / 4, 3 * math.pi / 2, 0.0]
    r = episode(robot, heading=heading, goal=(4.0, 0.0))
    assert path_irregularity(r) == pytest.approx(math.pi / 4, abs=1e-12)
    # With the goal at the last row's position, that row has no direction and is left out:
    # (pi/2 + pi/4 + pi/2) / 4 = 5 pi / 16.
    at_goal = episode(robot, heading=heading, goal=(2.0, 0.0))
    assert path_irregularity(at_goal) == pytest.approx(5 * math.pi / 16, abs=1e-12)


def test_path_irregularity_measures_against_the_bearing_of_the_goal() -> None:
    # From (0, 0) the goal (1, 1) bears pi/4; from (1, 0) it bears pi/2; from (2, 2), -3 pi/4.
    # Heading 0 throughout: errors pi/4, pi/2, 3 pi/4 -> mean pi/2.
    r = episode([[0.0, 0.0], [1.0, 0.0], [2.0, 2.0]], goal=(1.0, 1.0))
    assert path_irregularity(r) == pytest.approx(math.pi / 2, abs=1e-12)
    assert math.isnan(path_irregularity(episode([[1.0, 1.0]], goal=(1.0, 1.0))))


def test_mean_jerk_from_second_differences_of_the_velocity() -> None:
    # dt 0.5 s, velocities (0, 0), (0, 0), (0.3, 0.4), (0.3, 0.4), (0.3, 0.4) m/s.
    # j_1 = ((0.3, 0.4) - 0 + 0) / 0.25 = (1.2, 1.6): 2 m/s^3; j_2 = ((0.3, 0.4) - (0.6, 0.8)
    # + 0) / 0.25: 2 m/s^3; j_3 = 0. Mean (2 + 2 + 0) / 3 = 4/3.
    velocity = [[0.0, 0.0], [0.0, 0.0], [0.3, 0.4], [0.3, 0.4], [0.3, 0.4]]
    r = episode(np.zeros((5, 2)), robot_velocity=velocity, dt_s=0.5)
    assert mean_jerk(r) == pytest.approx(4 / 3, abs=1e-12)
    # The same velocities at dt 0.1 s: 25 times the jerk.
    assert mean_jerk(episode(np.zeros((5, 2)), robot_velocity=velocity, dt_s=0.1)) == (
        pytest.approx(100 / 3, abs=1e-9)
    )
    constant = episode(np.zeros((4, 2)), robot_velocity=np.tile([0.6, 0.0], (4, 1)))
    assert mean_jerk(constant) == 0.0
    assert math.isnan(mean_jerk(episode(np.zeros((2, 2)))))


def test_episode_metrics_gathers_contact_and_comfort() -> None:
    r = zone_episode()
    metrics = episode_metrics(r, robot_radius_m=0.3, human_radius_m=0.35)
    # Person 1 at 0.7 m from the origin at row 0: not below 0.65 m; nobody else closer.
    assert metrics.collision_count == 0 and metrics.collision_free
    assert metrics.collision_counts == {1: 0, 2: 0}
    assert metrics.min_time_to_collision_s == math.inf  # everybody stands still
    assert (metrics.intimate_time_share, metrics.personal_time_share) == (0.2, 0.6)
    assert metrics.social_time_share == 0.8
    assert metrics.path_irregularity_rad == 0.0  # heading 0, goal (10, 0)
    assert metrics.mean_jerk_mps3 == 0.0
    closer = episode_metrics(r, robot_radius_m=0.4, human_radius_m=0.35)  # contact < 0.75
    assert closer.collision_count == 1 and closer.collision_free is False
    bare = episode_metrics(r)
    assert bare.collision_count is None and bare.collision_free is None
    assert bare.min_time_to_collision_s is None and bare.personal_time_share is None
    assert bare.path_irregularity_rad == 0.0
