"""A small builder of hand-made episode records for the metric tests."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from interpnav.types import EpisodeRecord

NAN = math.nan


def episode(
    robot: ArrayLike,
    humans: ArrayLike | None = None,
    *,
    dt_s: float = 0.5,
    heading: ArrayLike | None = None,
    robot_velocity: ArrayLike | None = None,
    human_velocity: ArrayLike | None = None,
    human_ids: ArrayLike | None = None,
    goal: ArrayLike = (10.0, 0.0),
) -> EpisodeRecord:
    """A record with robot positions (T, 2) and people's positions (T, H, 2); zeros elsewhere.

    People's velocities default to zero where they are present and NaN where they are not,
    as the simulator records them.
    """
    robot_position = np.asarray(robot, dtype=np.float64)
    rows = robot_position.shape[0]
    people = np.zeros((rows, 0, 2)) if humans is None else np.asarray(humans, dtype=np.float64)
    n = people.shape[1]
    if human_velocity is None:
        velocities = np.where(np.isnan(people), np.nan, 0.0)
    else:
        velocities = np.asarray(human_velocity, dtype=np.float64)
    return EpisodeRecord(
        dt_s=dt_s,
        delta_th_m=1.5,
        times=np.arange(rows) * dt_s,
        robot_position=robot_position,
        robot_heading=np.zeros(rows) if heading is None else np.asarray(heading, dtype=float),
        robot_velocity=(
            np.zeros((rows, 2)) if robot_velocity is None else np.asarray(robot_velocity, float)
        ),
        human_ids=np.arange(1, n + 1) if human_ids is None else np.asarray(human_ids),
        human_position=people,
        human_velocity=velocities,
        intended_position=np.full((rows, n, 2), np.nan),
        events=(),
        robot_goal=np.asarray(goal, dtype=np.float64),
        reached_goal=False,
        terminated=False,
        truncated=True,
    )
