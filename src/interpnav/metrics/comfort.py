"""Comfort of the people and smoothness of the robot's motion: proxemic zones, path
irregularity, jerk.

Definitions follow HuNavSim's evaluator (Pérez-Higueras et al. 2023, ``hunav_evaluator``) and
SocNavBench (Biswas et al. 2022); where they leave a choice open, or their code and text
disagree, the docstrings say which choice is made here. All are pure functions of an
:class:`~interpnav.types.EpisodeRecord`; a row is one recorded state, ``dt_s`` apart, row 0
the state at reset.
"""

from __future__ import annotations

import math
from typing import Final

import numpy as np

from interpnav.metrics.contact import centre_distances
from interpnav.types import EpisodeRecord, InterpnavError

__all__ = [
    "PROXEMIC_ZONES_M",
    "mean_jerk",
    "path_irregularity",
    "zone_time_share",
    "zone_time_shares",
]

#: Outer radius of Hall's proxemic zones as HuNavSim's evaluator uses them, m.
PROXEMIC_ZONES_M: Final[dict[str, float]] = {"intimate": 0.45, "personal": 1.2, "social": 3.6}


def zone_time_share(record: EpisodeRecord, zone_radius_m: float, *, robot_radius_m: float) -> float:
    """Share of the episode's rows at which some person is within ``zone_radius_m`` of the robot.

    The distance is HuNavSim's: from the robot's body edge to the person's centre, i.e. the
    centre distance minus ``robot_radius_m`` (HuNavSim's ``space_intrusions``; the other
    metrics of interpnav use centre distances). A row counts when the closest person present
    is closer than ``zone_radius_m`` by that distance; rows without anybody in the scene
    count as outside. The zones are nested: a person in the intimate zone is also within the
    personal and the social zone (HuNavSim reports exclusive bands, e.g. personal = [0.45,
    1.2) m; the band's share is the difference of two nested shares). With all rows ``dt_s``
    apart, the share of rows is the share of time.

    Parameters
    ----------
    record : EpisodeRecord
        The episode: robot positions (T, 2) and people's positions (T, H, 2), m.
    zone_radius_m : float
        Outer radius of the zone, m, > 0 (see :data:`PROXEMIC_ZONES_M`).
    robot_radius_m : float
        Robot body radius, m, >= 0.

    Returns
    -------
    float
        Share in [0, 1] (NaN for an episode without rows).

    Raises
    ------
    InterpnavError
        For a zone radius that is not positive or a negative robot radius.
    """
    if not (math.isfinite(zone_radius_m) and zone_radius_m > 0):
        raise InterpnavError(f"zone_radius_m must be a positive number, got {zone_radius_m}")
    if not (math.isfinite(robot_radius_m) and robot_radius_m >= 0):
        raise InterpnavError(f"robot_radius_m must be a non-negative number, got {robot_radius_m}")
    rows = int(record.times.shape[0])
    if rows == 0:
        return math.nan
    distance = centre_distances(record) - robot_radius_m
    with np.errstate(invalid="ignore"):
        inside = np.any(distance < zone_radius_m, axis=1)  # NaN (absent) compares False
    return int(np.count_nonzero(inside)) / rows


def zone_time_shares(record: EpisodeRecord, *, robot_radius_m: float) -> dict[str, float]:
    """:func:`zone_time_share` of the intimate, personal and social zones.

    Parameters
    ----------
    record : EpisodeRecord
        The episode.
    robot_radius_m : float
        Robot body radius, m.

    Returns
    -------
    dict of str to float
        ``{"intimate": ..., "personal": ..., "social": ...}``, shares in [0, 1], nested
        (intimate <= personal <= social).
    """
    return {
        name: zone_time_share(record, radius, robot_radius_m=robot_radius_m)
        for name, radius in PROXEMIC_ZONES_M.items()
    }


def path_irregularity(record: EpisodeRecord) -> float:
    """Mean absolute angle between the robot's heading and the direction to its goal, rad.

    At every row ``k`` where the robot is not exactly on its goal,
    ``|wrap(heading_k - atan2(goal_y - y_k, goal_x - x_k))|`` in [0, pi], with the recorded
    body heading and the episode's goal ``record.robot_goal`` (also for a robot that did not
    reach it); the mean over those rows. This is what SocNavBench's ``path_irregularity``
    computes (its docstring describes Guzzi et al.'s unnecessary turning per metre, a
    different quantity); HuNavSim's evaluator lists the metric without an implementation. 0
    for a robot heading straight at its goal throughout. An omnidirectional robot keeps its
    body heading, so for it the value says how far the goal is from straight ahead of the
    body, not how its path turned.

    Parameters
    ----------
    record : EpisodeRecord
        The episode: robot positions (T, 2), m, and body headings (T,), rad.

    Returns
    -------
    float
        Mean angle, rad, in [0, pi] (NaN when no row has a direction to the goal).
    """
    to_goal = record.robot_goal[None, :] - record.robot_position
    defined = np.hypot(to_goal[:, 0], to_goal[:, 1]) > 0
    if not np.any(defined):
        return math.nan
    bearing = np.arctan2(to_goal[defined, 1], to_goal[defined, 0])
    difference = record.robot_heading[defined] - bearing
    angle = np.abs(np.arctan2(np.sin(difference), np.cos(difference)))
    return float(np.mean(angle))


def mean_jerk(record: EpisodeRecord) -> float:
    """The robot's mean absolute jerk, m/s^3.

    The jerk at interior row ``k`` (1 <= k <= T - 2) is the second central difference of the
    recorded robot velocity at the episode's step ``dt = record.dt_s``,
    ``j_k = (v_{k+1} - 2 v_k + v_{k-1}) / dt^2`` (the third difference of the positions that
    SocNavBench's ``robot_jerk`` takes, on the velocities the simulator records); its
    magnitude ``||j_k||`` averaged over the T - 2 interior rows.

    Parameters
    ----------
    record : EpisodeRecord
        The episode: robot velocities (T, 2), m/s, and ``dt_s``, s.

    Returns
    -------
    float
        Mean jerk magnitude, m/s^3, >= 0 (NaN for fewer than 3 rows).
    """
    velocity = record.robot_velocity
    if velocity.shape[0] < 3:
        return math.nan
    jerk = np.diff(velocity, n=2, axis=0) / (record.dt_s * record.dt_s)
    return float(np.mean(np.hypot(jerk[:, 0], jerk[:, 1])))
