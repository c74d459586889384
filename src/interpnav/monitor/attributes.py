"""The 8 attributes of a (human, robot) pair (paper Eq. 2; ``docs/architecture.md``, "Terms"),
and the label rule of a sample (:func:`label_interfering`).

``dx, dy`` are the human's position minus the robot's, ``theta`` the human's heading minus the
robot's (degrees, wrapped to [-180, 180)), ``d`` their distance, ``d_dot`` its rate of change,
``v_h`` and ``v_r`` the speeds and ``lane`` the robot's lateral offset from its start-goal line
rounded to the nearest lane of the lane set. Positions and headings are expressed in the
start-goal frame (:class:`~interpnav.types.LaneFrame`), which is the world frame for a robot
driving along +x from the origin, as in the training runs.

``d_dot`` comes from the tracked history, not from ground truth: the human's velocity is the
tracker's finite-difference estimate, and ``d_dot = (p_h - p_r) . (v_h - v_r) / d`` is the
derivative of ``d`` under those velocities. It is therefore defined on the first observation
of a track too (with whatever velocity the tracker reports for a new track).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from interpnav.types import (
    ATTRIBUTE_INDEX,
    ATTRIBUTE_NAMES,
    ATTRIBUTE_UNITS,
    N_ATTRIBUTES,
    FloatArray,
    InterpnavError,
    LaneFrame,
    RobotState,
    TrackedHuman,
)

__all__ = [
    "ATTRIBUTE_INDEX",
    "ATTRIBUTE_NAMES",
    "ATTRIBUTE_UNITS",
    "N_ATTRIBUTES",
    "attributes_batch",
    "compute_attributes",
    "label_interfering",
    "nearest_lane",
    "observation_rows",
    "within_range",
    "wrap_degrees",
]

#: Below this distance the relative direction is undefined; ``d_dot`` is then taken as 0, m.
_MIN_DISTANCE_M = 1e-9


def wrap_degrees(angle_deg: FloatArray | float) -> FloatArray:
    """Wrap angles to [-180, 180) degrees."""
    return np.mod(np.asarray(angle_deg, dtype=np.float64) + 180.0, 360.0) - 180.0


def nearest_lane(offset_m: FloatArray | float, lanes_m: tuple[float, ...]) -> FloatArray:
    """Round lateral offsets (m) to the nearest lane of ``lanes_m``; ties go to the lower lane."""
    lanes = np.sort(np.asarray(lanes_m, dtype=np.float64))
    if lanes.size == 0:
        raise InterpnavError("the lane set is empty")
    offsets = np.asarray(offset_m, dtype=np.float64)
    index = np.argmin(np.abs(offsets[..., None] - lanes), axis=-1)
    return np.asarray(lanes[index], dtype=np.float64)


def attributes_batch(
    robot_position: FloatArray,
    robot_velocity: FloatArray,
    robot_heading: FloatArray,
    human_position: FloatArray,
    human_velocity: FloatArray,
    lanes_m: tuple[float, ...],
    frame: LaneFrame | None = None,
) -> FloatArray:
    """Attributes of many (human, robot) pairs at once.

    Parameters
    ----------
    robot_position, robot_velocity : arrays of shape (n, 2)
        Robot positions (m) and velocities (m/s), world frame.
    robot_heading : array of shape (n,)
        Robot headings, rad (the direction of motion for an omnidirectional robot).
    human_position, human_velocity : arrays of shape (n, 2)
        Human positions (m) and tracked velocities (m/s), world frame.
    lanes_m : tuple of float
        The lane set, m.
    frame : LaneFrame, optional
        The start-goal frame; the world frame by default.

    Returns
    -------
    array of shape (n, 8)
        Attributes in the order of :data:`ATTRIBUTE_NAMES`.
    """
    frame = frame if frame is not None else LaneFrame()
    rp = np.asarray(robot_position, dtype=np.float64).reshape(-1, 2)
    rv = np.asarray(robot_velocity, dtype=np.float64).reshape(-1, 2)
    rh = np.asarray(robot_heading, dtype=np.float64).reshape(-1)
    hp = np.asarray(human_position, dtype=np.float64).reshape(-1, 2)
    hv = np.asarray(human_velocity, dtype=np.float64).reshape(-1, 2)
    for name, array in (
        ("robot position", rp),
        ("robot velocity", rv),
        ("robot heading", rh),
        ("human position", hp),
        ("human velocity", hv),
    ):
        if not np.all(np.isfinite(array)):
            raise InterpnavError(f"{name} is not finite: {array.tolist()}")
    rel = frame.rotate_to_frame(hp - rp)
    rel_vel = frame.rotate_to_frame(hv - rv)
    distance = np.hypot(rel[:, 0], rel[:, 1])
    safe = np.maximum(distance, _MIN_DISTANCE_M)
    d_dot = np.where(distance > _MIN_DISTANCE_M, np.einsum("ij,ij->i", rel, rel_vel) / safe, 0.0)
    human_speed = np.hypot(hv[:, 0], hv[:, 1])
    # A standing person has no heading of their own; facing the robot's way is the neutral
    # choice (theta = 0), which keeps theta defined without inventing a direction.
    robot_heading_deg = np.degrees(rh - frame.angle)
    human_heading_deg = np.where(
        human_speed > 1e-9,
        np.degrees(np.arctan2(hv[:, 1], hv[:, 0]) - frame.angle),
        robot_heading_deg,
    )
    theta = wrap_degrees(human_heading_deg - robot_heading_deg)
    robot_speed = np.hypot(rv[:, 0], rv[:, 1])
    lateral = frame.to_frame(rp)[:, 1]
    out = np.empty((rp.shape[0], N_ATTRIBUTES))
    out[:, ATTRIBUTE_INDEX["dx"]] = rel[:, 0]
    out[:, ATTRIBUTE_INDEX["dy"]] = rel[:, 1]
    out[:, ATTRIBUTE_INDEX["theta"]] = theta
    out[:, ATTRIBUTE_INDEX["d"]] = distance
    out[:, ATTRIBUTE_INDEX["d_dot"]] = d_dot
    out[:, ATTRIBUTE_INDEX["v_h"]] = human_speed
    out[:, ATTRIBUTE_INDEX["v_r"]] = robot_speed
    out[:, ATTRIBUTE_INDEX["lane"]] = nearest_lane(lateral, lanes_m)
    return out


def compute_attributes(
    robot: RobotState,
    human: TrackedHuman,
    lanes_m: tuple[float, ...],
    frame: LaneFrame | None = None,
) -> FloatArray:
    """The 8 attributes of one (human, robot) pair.

    Parameters
    ----------
    robot : RobotState
        The robot (or the ghost standing in for it).
    human : TrackedHuman
        One tracked person; their ``velocity`` is the tracker's estimate.
    lanes_m : tuple of float
        The lane set, m.
    frame : LaneFrame, optional
        The start-goal frame; the world frame by default.

    Returns
    -------
    array of shape (8,)
        ``dx, dy`` (m), ``theta`` (deg), ``d`` (m), ``d_dot``, ``v_h``, ``v_r`` (m/s), ``lane`` (m).
    """
    return np.asarray(observation_rows(robot, [human], lanes_m, frame)[0], dtype=np.float64)


def observation_rows(
    robot: RobotState,
    humans: Sequence[TrackedHuman],
    lanes_m: tuple[float, ...],
    frame: LaneFrame | None = None,
) -> FloatArray:
    """:func:`compute_attributes` of the robot with each of ``humans`` (a sequence, in order),
    one row each: an array of shape (len(humans), 8)."""
    n = len(humans)
    if n == 0:
        return np.zeros((0, N_ATTRIBUTES))
    return attributes_batch(
        np.repeat(robot.position[None, :], n, axis=0),
        np.repeat(robot.velocity[None, :], n, axis=0),
        np.full(n, robot.motion_heading),
        np.array([h.position for h in humans]),
        np.array([h.velocity for h in humans]),
        lanes_m,
        frame,
    )


def within_range(
    robot: RobotState, humans: Sequence[TrackedHuman], range_m: float
) -> list[TrackedHuman]:
    """The humans whose centre is at most ``range_m`` (m) from the robot's, in order."""
    return [h for h in humans if float(np.hypot(*(h.position - robot.position))) <= range_m]


def label_interfering(inside: np.ndarray, horizon_steps: int | None) -> np.ndarray:
    """Labels from the steps at which the robot is within ``delta_th`` of one person.

    Parameters
    ----------
    inside : array of shape (T,), bool
        Whether the robot is closer than ``delta_th`` to the person at each step.
    horizon_steps : int or None
        A step is interfering when ``inside`` holds at it or within this many later steps;
        ``None``: at any later step.

    Returns
    -------
    array of shape (T,), bool
    """
    inside = np.asarray(inside, dtype=bool)
    steps = inside.shape[0]
    # Index of the next step (>= k) at which the robot is inside, or a sentinel past the end.
    sentinel = np.iinfo(np.int64).max // 2
    marks = np.where(inside, np.arange(steps), sentinel)
    next_inside = np.minimum.accumulate(marks[::-1])[::-1]
    if horizon_steps is None:
        return np.asarray(next_inside < sentinel)
    return np.asarray(next_inside - np.arange(steps) <= horizon_steps)
