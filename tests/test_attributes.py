"""The 8 attributes on hand-computed examples (``docs/architecture.md``, "Terms")."""

from __future__ import annotations

import math

import numpy as np
import pytest

from interpnav.monitor.attributes import (
    compute_attributes,
    nearest_lane,
    wrap_degrees,
)
from interpnav.types import ATTRIBUTE_NAMES, LaneFrame, RobotState, TrackedHuman

LANES = (-2.0, -1.0, 0.0, 1.0, 2.0)


def _human(x: float, y: float, vx: float, vy: float) -> TrackedHuman:
    return TrackedHuman(human_id=1, position=(x, y), velocity=(vx, vy))


def test_feature_names_in_paper_order() -> None:
    assert ATTRIBUTE_NAMES == ("dx", "dy", "theta", "d", "d_dot", "v_h", "v_r", "lane")


def test_hand_computed_crossing_example() -> None:
    # Robot at (1, 0.4) driving +x at 0.6 m/s; human at (4, 4.4) walking straight down at 1 m/s.
    robot = RobotState(position=(1.0, 0.4), heading=0.0, velocity=(0.6, 0.0))
    human = _human(4.0, 4.4, 0.0, -1.0)
    attrs = dict(zip(ATTRIBUTE_NAMES, compute_attributes(robot, human, LANES), strict=True))
    assert attrs["dx"] == pytest.approx(3.0)
    assert attrs["dy"] == pytest.approx(4.0)
    assert attrs["theta"] == pytest.approx(-90.0)
    assert attrs["d"] == pytest.approx(5.0)
    # d_dot = (rel . rel_vel) / d = (3 * -0.6 + 4 * -1.0) / 5
    assert attrs["d_dot"] == pytest.approx(-5.8 / 5.0)
    assert attrs["v_h"] == pytest.approx(1.0)
    assert attrs["v_r"] == pytest.approx(0.6)
    assert attrs["lane"] == 0.0  # 0.4 m rounds to lane 0


def test_theta_wraps_to_half_open_interval() -> None:
    # Robot heading +170 deg, human heading -170 deg: difference -340 -> +20.
    robot = RobotState(
        position=(0.0, 0.0),
        heading=math.radians(170),
        velocity=(math.cos(math.radians(170)), math.sin(math.radians(170))),
    )
    human = _human(1.0, 1.0, math.cos(math.radians(-170)), math.sin(math.radians(-170)))
    theta = compute_attributes(robot, human, LANES)[2]
    assert theta == pytest.approx(20.0)
    # Head-on: exactly 180 deg wraps to -180.
    assert wrap_degrees(180.0) == -180.0
    assert wrap_degrees(-180.0) == -180.0
    assert wrap_degrees(540.0) == -180.0


def test_lane_rounding() -> None:
    assert nearest_lane(1.49, LANES) == 1.0
    assert nearest_lane(1.51, LANES) == 2.0
    assert nearest_lane(-7.0, LANES) == -2.0
    assert nearest_lane(0.5, LANES) == 0.0  # a tie goes to the lower lane


def test_lane_frame_rotates_positions_and_headings() -> None:
    # The same encounter as the first test, rotated by 90 deg with the start at (10, 10).
    frame = LaneFrame(origin=(10.0, 10.0), angle=math.pi / 2)
    robot = RobotState(position=(10.0 - 0.4, 11.0), heading=math.pi / 2, velocity=(0.0, 0.6))
    human = _human(10.0 - 4.4, 14.0, 1.0, 0.0)
    attrs = compute_attributes(robot, human, LANES, frame)
    expected = compute_attributes(
        RobotState(position=(1.0, 0.4), heading=0.0, velocity=(0.6, 0.0)),
        _human(4.0, 4.4, 0.0, -1.0),
        LANES,
    )
    np.testing.assert_allclose(attrs, expected, atol=1e-12)


def test_human_at_robot_position_is_defined() -> None:
    robot = RobotState(position=(0.0, 0.0), heading=0.0, velocity=(0.5, 0.0))
    attrs = compute_attributes(robot, _human(0.0, 0.0, 0.0, 0.0), LANES)
    assert np.all(np.isfinite(attrs))
    assert attrs[3] == 0.0 and attrs[4] == 0.0
