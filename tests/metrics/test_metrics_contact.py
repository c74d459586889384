"""Contact events and time to collision on hand-made episodes, answers worked out by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest
from _episodes import NAN, episode

from interpnav.metrics import (
    MOVING_SPEED_MPS,
    ContactEvent,
    collision_count,
    collision_counts,
    collision_free,
    contact_events,
    contact_radii,
    min_time_to_collision,
    min_time_to_collision_per_human,
    time_to_collision,
)
from interpnav.types import EpisodeRecord, InterpnavError

RADII = {"robot_radius_m": 0.3, "human_radius_m": 0.35}  # contact below 0.65 m


def contact_episode() -> EpisodeRecord:
    # The robot stands at the origin for six rows.
    robot = np.zeros((6, 2))
    # Person 1 at distances 2.0, 0.6, 0.5, 0.7, 0.6, 0.65: in contact at rows 1-2 and 4 (two
    # entries); 0.65 is not below 0.65. Person 2: 0.5 at reset (an entry at row 0), absent at
    # row 1, 0.5 again at row 2 (a second entry), then 3.0. Person 3 is never in the scene.
    humans = np.full((6, 3, 2), NAN)
    humans[:, 0] = [[x, 0.0] for x in (2.0, 0.6, 0.5, 0.7, 0.6, 0.65)]
    humans[:, 1] = [[0.0, 0.5], [NAN, NAN], [0.0, -0.5], [0.0, 3.0], [0.0, 3.0], [0.0, 3.0]]
    return episode(robot, humans, human_ids=[10, 20, 30])


def test_each_entry_into_contact_counts_once_per_person() -> None:
    r = contact_episode()
    assert collision_counts(r, **RADII) == {10: 2, 20: 2, 30: 0}
    assert collision_count(r, **RADII) == 4
    assert not collision_free(r, **RADII)


def test_per_person_radii() -> None:
    r = contact_episode()
    # Person 2 as thin as 0.1 m: contact below 0.4 m, and 0.5 m is not.
    radii = {"robot_radius_m": 0.3, "human_radius_m": [0.35, 0.1, 0.35]}
    assert collision_counts(r, **radii) == {10: 2, 20: 0, 30: 0}
    np.testing.assert_allclose(contact_radii(r, **radii), [0.65, 0.4, 0.65])
    # A smaller robot (0.2 m + 0.35 m = 0.55 m): only person 1's 0.5 m and person 2's 0.5 m.
    assert collision_counts(r, robot_radius_m=0.2, human_radius_m=0.35) == {10: 1, 20: 2, 30: 0}


def test_nobody_touched_is_collision_free() -> None:
    r = episode(np.zeros((3, 2)), np.tile([0.5, 0.2], (3, 1, 1)))  # 0.539 m away
    assert collision_free(r, robot_radius_m=0.1, human_radius_m=0.35)  # contact below 0.45
    assert collision_count(r, robot_radius_m=0.3, human_radius_m=0.35) == 1  # one long contact
    assert collision_free(episode(np.zeros((2, 2))), **RADII)  # nobody at all


def test_bad_radii_are_errors() -> None:
    r = contact_episode()
    with pytest.raises(InterpnavError, match="one number or one per person"):
        collision_count(r, robot_radius_m=0.3, human_radius_m=[0.35, 0.35])
    with pytest.raises(InterpnavError, match="robot_radius_m must be a positive number"):
        collision_count(r, robot_radius_m=0.0, human_radius_m=0.35)
    with pytest.raises(InterpnavError, match="human_radius_m must be positive"):
        collision_count(r, robot_radius_m=0.3, human_radius_m=math.nan)


@pytest.mark.parametrize(
    ("position", "velocity", "radius", "expected"),
    [
        ((5.0, 0.0), (-1.0, 0.0), 1.0, 4.0),  # head on: (5 - 1) / 1
        ((3.0, 4.0), (-3.0, -4.0), 2.5, 0.5),  # 5 m apart closing at 5 m/s, touch at 2.5 m
        ((5.0, 1.0), (-2.0, 0.0), 1.0, 2.5),  # grazing: miss distance 1 = R, at (0, 1)
        ((5.0, 2.0), (-2.0, 0.0), 1.0, math.inf),  # passes 2 m off: never touches
        ((5.0, 0.0), (1.0, 0.0), 1.0, math.inf),  # moving apart
        ((3.0, 4.0), (0.0, 0.0), 1.0, math.inf),  # no relative motion
        ((0.5, 0.0), (1.0, 0.0), 1.0, 0.0),  # already overlapping
        ((1.0, 0.0), (-1.0, 0.0), 1.0, 0.0),  # touching and closing in
        ((1.0, 0.0), (1.0, 0.0), 1.0, math.inf),  # touching and moving apart
    ],
)
def test_time_to_collision_closed_form(
    position: tuple[float, float], velocity: tuple[float, float], radius: float, expected: float
) -> None:
    got = float(time_to_collision(position, velocity, radius))
    assert got == pytest.approx(expected, abs=1e-12) if math.isfinite(expected) else got == expected


def test_time_to_collision_is_vectorised_and_nan_for_unknown() -> None:
    got = time_to_collision([[5.0, 0.0], [NAN, NAN]], [[-1.0, 0.0], [0.0, 0.0]], [1.0, 1.0])
    assert got.shape == (2,) and got[0] == pytest.approx(4.0) and math.isnan(got[1])


def ttc_episode() -> EpisodeRecord:
    # The robot drives along +x at 1 m/s: (0, 0), (0.5, 0), (1, 0).
    robot = [[0.0, 0.0], [0.5, 0.0], [1.0, 0.0]]
    # Person 1 walks towards it at 1 m/s from (4, 0): gaps 4, 3, 2 m closing at 2 m/s, so the
    # times to contact (at 0.65 m) are 1.675, 1.175, 0.675 s. Person 2 walks alongside, 3 m
    # to the side at the robot's velocity: never. Person 3 is never in the scene.
    humans = np.full((3, 3, 2), NAN)
    humans[:, 0] = [[4.0, 0.0], [3.5, 0.0], [3.0, 0.0]]
    humans[:, 1] = [[0.0, 3.0], [0.5, 3.0], [1.0, 3.0]]
    velocity = np.full((3, 3, 2), NAN)
    velocity[:, 0] = [-1.0, 0.0]
    velocity[:, 1] = [1.0, 0.0]
    robot_velocity = np.tile([1.0, 0.0], (3, 1))
    return episode(robot, humans, robot_velocity=robot_velocity, human_velocity=velocity)


def test_min_time_to_collision_of_an_episode() -> None:
    r = ttc_episode()
    per_human = min_time_to_collision_per_human(r, **RADII)
    assert per_human[1] == pytest.approx(0.675, abs=1e-12)
    assert per_human[2] == math.inf and per_human[3] == math.inf
    assert min_time_to_collision(r, **RADII) == pytest.approx(0.675, abs=1e-12)
    # Person 1 thinner (0.1 m): contact at 0.4 m, (2 - 0.4) / 2 = 0.8 s.
    thin = min_time_to_collision(r, robot_radius_m=0.3, human_radius_m=[0.1, 0.35, 0.35])
    assert thin == pytest.approx(0.8, abs=1e-12)


def test_min_time_to_collision_without_a_collision_course_is_inf() -> None:
    assert min_time_to_collision(episode(np.zeros((2, 2))), **RADII) == math.inf
    r = episode(np.zeros((2, 2)), np.tile([0.5, 0.0], (2, 1, 1)))  # overlapping, standing
    assert min_time_to_collision(r, **RADII) == 0.0


def test_contact_events_say_who_moved_into_whom() -> None:
    # Row 1: the robot drives at 1 m/s along +x into person 10, who stands 0.6 m ahead.
    # Row 2: person 20 walks at 1.2 m/s along -y into the robot, which has stopped.
    # Row 3: person 30 passes sideways, grazing the standing robot (no closing speed).
    robot = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 0.0], [1.0, 0.0]])
    robot_velocity = np.array([[1.0, 0.0], [1.0, 0.0], [0.0, 0.0], [0.0, 0.0]])
    humans = np.full((4, 3, 2), NAN)
    humans[:, 0] = [[3.0, 0.0], [1.6, 0.0], [3.0, 0.0], [3.0, 0.0]]
    humans[:, 1] = [[1.0, 5.0], [1.0, 3.0], [1.0, 0.6], [1.0, 5.0]]
    humans[:, 2] = [[5.0, 5.0], [5.0, 5.0], [5.0, 5.0], [1.6, 0.0]]
    human_velocity = np.zeros((4, 3, 2))
    human_velocity[:, 1] = [0.0, -1.2]
    human_velocity[:, 2] = [0.0, 1.0]
    r = episode(
        robot,
        humans,
        robot_velocity=robot_velocity,
        human_velocity=human_velocity,
        human_ids=[10, 20, 30],
    )
    events = contact_events(r, **RADII)
    assert [(e.row, e.person_id, e.mover, e.robot_moving) for e in events] == [
        (1, 10, "robot", True),
        (2, 20, "person", False),
        (3, 30, "neither", False),
    ]
    assert events[0].robot_closing_mps == pytest.approx(1.0)
    assert events[0].person_closing_mps == pytest.approx(0.0)
    assert events[1].person_closing_mps == pytest.approx(1.2)
    assert events[1].person_speed_mps == pytest.approx(1.2)
    assert events[2].distance_m == pytest.approx(0.6)
    assert len(events) == collision_count(r, **RADII)
    assert events[1].to_dict()["mover"] == "person"


def test_a_robot_at_the_moving_threshold_counts_as_standing() -> None:
    def event(robot_speed: float, robot_closing: float, person_closing: float) -> ContactEvent:
        return ContactEvent(0.0, 0, 1, 0.6, robot_speed, 1.0, robot_closing, person_closing)

    assert not event(MOVING_SPEED_MPS, MOVING_SPEED_MPS, 1.0).robot_moving
    assert event(MOVING_SPEED_MPS + 1e-9, 0.0, 1.0).robot_moving
    assert event(0.5, 0.5, 0.5).mover == "both"
    assert event(0.5, MOVING_SPEED_MPS, 0.5).mover == "person"
