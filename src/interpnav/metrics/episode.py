"""Metrics of one recorded episode: pure functions of an :class:`~interpnav.types.EpisodeRecord`.

Distances are centre to centre, m. A person is compared only at rows where they are in the
scene (their position is not NaN); path deviation ``max_t ||q_h(t) - q*_h(t)||`` only at rows
where both the real person and their shadow are in the scene. The contact and comfort metrics
of :class:`EpisodeMetrics` are those of :mod:`interpnav.metrics.contact` and
:mod:`interpnav.metrics.comfort`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from interpnav.metrics.comfort import mean_jerk, path_irregularity, zone_time_shares
from interpnav.metrics.contact import (
    ContactEvent,
    centre_distances,
    collision_counts,
    contact_events,
    min_time_to_collision,
)
from interpnav.metrics.walls import ObstacleQueries, max_obstacle_overlap, wall_collision_count
from interpnav.types import EpisodeRecord, InterferenceEvent, InterpnavError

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


def interference_events(record: EpisodeRecord) -> tuple[InterferenceEvent, ...]:
    """Every interference event of the episode, in time order."""
    return tuple(sorted(record.events, key=lambda e: (e.step, e.human_id)))


def interference_count(record: EpisodeRecord) -> int:
    """Number of interference events (entries into ``delta_th``) of the episode."""
    return len(record.events)


def interference_counts(record: EpisodeRecord) -> dict[int, int]:
    """Number of interference events of every person of the scene (0 included)."""
    counts = {int(h): 0 for h in record.human_ids}
    for event in record.events:
        counts[event.human_id] = counts.get(event.human_id, 0) + 1
    return counts


def first_interference_times(record: EpisodeRecord) -> dict[int, float | None]:
    """Time of each person's first interference event, s; ``None`` for never."""
    first: dict[int, float | None] = {int(h): None for h in record.human_ids}
    for event in interference_events(record):
        if first.get(event.human_id) is None:
            first[event.human_id] = event.time_s
    return first


def interference_free(record: EpisodeRecord) -> bool:
    """No interference event at all."""
    return not record.events


def min_distance_per_human(record: EpisodeRecord) -> dict[int, float]:
    """Each person's minimum distance to the robot while in the scene, m (inf: never there)."""
    distance = centre_distances(record)
    result: dict[int, float] = {}
    for column, human in enumerate(record.human_ids):
        present = distance[:, column][~np.isnan(distance[:, column])]
        result[int(human)] = float(present.min()) if present.size else math.inf
    return result


def min_robot_human_distance(record: EpisodeRecord) -> float:
    """Minimum robot-human distance over all people and rows they are present, m.

    ``inf`` when nobody was ever in the scene.
    """
    return min(min_distance_per_human(record).values(), default=math.inf)


def path_deviation_per_human(record: EpisodeRecord) -> dict[int, float]:
    """``max_t ||q_h(t) - q*_h(t)||`` of each person, m.

    NaN for a person who is never in both the real and the shadow scene at one row (e.g. an
    episode recorded without a shadow world).
    """
    offset = record.human_position - record.intended_position
    deviation = np.hypot(offset[..., 0], offset[..., 1])
    result: dict[int, float] = {}
    for column, human in enumerate(record.human_ids):
        comparable = deviation[:, column][~np.isnan(deviation[:, column])]
        result[int(human)] = float(comparable.max()) if comparable.size else math.nan
    return result


def max_path_deviation(record: EpisodeRecord) -> float:
    """The largest path deviation of any person, m (0 when no person is comparable)."""
    values = [v for v in path_deviation_per_human(record).values() if not math.isnan(v)]
    return max(values, default=0.0)


def reached_goal(record: EpisodeRecord) -> bool:
    """The robot ended within its goal tolerance."""
    return bool(record.reached_goal)


def time_to_goal(record: EpisodeRecord) -> float | None:
    """Time at which the robot reached its goal (the episode's last row), s; ``None`` if not."""
    if not record.reached_goal:
        return None
    return float(record.times[-1])


def robot_path_length(record: EpisodeRecord) -> float:
    """Length of the robot's polyline path, m."""
    steps = np.diff(record.robot_position, axis=0)
    return float(np.sum(np.hypot(steps[:, 0], steps[:, 1])))


@dataclass(frozen=True)
class EpisodeMetrics:
    """All metrics of one episode (see the functions of the same names for definitions).

    The contact metrics (``collision_count``, ``collision_counts``, ``collision_free``,
    ``min_time_to_collision_s``) need both body radii, the zone shares the robot's; they are
    None when :func:`episode_metrics` was not given them.

    Attributes
    ----------
    interference_count : int
        Number of interference events (entries into ``delta_th``).
    interference_counts : dict of int to int
        Interference events per person.
    first_interference_times : dict of int to float or None
        Time of each person's first interference event, s.
    interference_free : bool
        No interference event.
    min_robot_human_distance_m : float
        Minimum centre distance, m (``inf``: nobody was there).
    path_deviation_m : dict of int to float
        ``max_t ||q_h(t) - q*_h(t)||`` per person, m.
    max_path_deviation_m : float
        The largest of them, m.
    reached_goal : bool
        The robot ended within its goal tolerance.
    time_to_goal_s : float or None
        When it did, s.
    robot_path_length_m : float
        Length of the robot's path, m.
    collision_count : int or None
        Contact events (entries into a centre distance below the sum of the radii).
    collision_counts : dict of int to int or None
        Contact events per person.
    collision_free : bool or None
        No contact event.
    min_time_to_collision_s : float or None
        Smallest constant-velocity time to collision of any person, s (``inf``: never).
    intimate_time_share, personal_time_share, social_time_share : float or None
        Share of the rows with somebody within 0.45, 1.2, 3.6 m of the robot's body edge.
    path_irregularity_rad : float
        Mean absolute angle between heading and direction to the goal, rad.
    mean_jerk_mps3 : float
        Mean magnitude of the robot's jerk, m/s^3 (NaN for fewer than 3 rows).
    wall_collisions : int
        Entries of the robot into contact with an obstacle, each counted once
        (:func:`~interpnav.metrics.wall_collision_count`); 0 in open space.
    max_obstacle_overlap_m : float
        The deepest any person's disc reached into an obstacle over the episode's steps, m
        (:func:`~interpnav.metrics.max_obstacle_overlap`); 0 in open space.
    contacts : tuple of ContactEvent or None
        Every contact event, with the speeds and who moved into whom
        (:func:`~interpnav.metrics.contact_events`).
    collisions_while_moving : int or None
        Of them, those that began while the robot moved faster than
        :data:`~interpnav.metrics.MOVING_SPEED_MPS`.
    """

    interference_count: int
    interference_counts: dict[int, int]
    first_interference_times: dict[int, float | None]
    interference_free: bool
    min_robot_human_distance_m: float
    path_deviation_m: dict[int, float]
    max_path_deviation_m: float
    reached_goal: bool
    time_to_goal_s: float | None
    robot_path_length_m: float
    collision_count: int | None
    collision_counts: dict[int, int] | None
    collision_free: bool | None
    min_time_to_collision_s: float | None
    intimate_time_share: float | None
    personal_time_share: float | None
    social_time_share: float | None
    path_irregularity_rad: float
    mean_jerk_mps3: float
    wall_collisions: int = 0
    max_obstacle_overlap_m: float = 0.0
    contacts: tuple[ContactEvent, ...] | None = None
    collisions_while_moving: int | None = None


def episode_metrics(
    record: EpisodeRecord,
    *,
    robot_radius_m: float | None = None,
    human_radius_m: float | ArrayLike | None = None,
    obstacles: ObstacleQueries | None = None,
) -> EpisodeMetrics:
    """Every metric of ``record``.

    Parameters
    ----------
    record : EpisodeRecord
        The episode.
    robot_radius_m : float, optional
        Robot body radius, m (``RobotConfig.radius_m``). Needed, with ``human_radius_m``,
        for the contact metrics, alone for the zone shares (None without).
    human_radius_m : float or array of shape (H,), optional
        Body radius of the people, one for all or one per person, m (``HumanConfig.radius_m``).
    obstacles : ObstacleQueries or None, optional
        The episode's map (e.g. ``Scenario.map``, an :class:`interpnav.geometry.Map`), for
        ``wall_collisions`` and ``max_obstacle_overlap_m``; needs both radii. ``None`` or an
        empty map (open space): both 0.

    Raises
    ------
    InterpnavError
        Obstacles without both radii.

    Returns
    -------
    EpisodeMetrics
        The episode's numbers.
    """
    counts: dict[int, int] | None = None
    contacts: tuple[ContactEvent, ...] | None = None
    ttc: float | None = None
    zones: dict[str, float | None] = dict.fromkeys(("intimate", "personal", "social"))
    if robot_radius_m is not None and human_radius_m is not None:
        counts = collision_counts(
            record, robot_radius_m=robot_radius_m, human_radius_m=human_radius_m
        )
        contacts = contact_events(
            record, robot_radius_m=robot_radius_m, human_radius_m=human_radius_m
        )
        ttc = min_time_to_collision(
            record, robot_radius_m=robot_radius_m, human_radius_m=human_radius_m
        )
    if robot_radius_m is not None:
        zones = {**zone_time_shares(record, robot_radius_m=robot_radius_m)}
    wall_collisions, overlap_m = 0, 0.0
    if obstacles is not None and not obstacles.is_empty:
        if robot_radius_m is None or human_radius_m is None:
            raise InterpnavError(
                "episode_metrics: obstacles need robot_radius_m and human_radius_m"
            )
        wall_collisions = wall_collision_count(record, obstacles, robot_radius_m=robot_radius_m)
        overlap_m = max_obstacle_overlap(record, obstacles, human_radius_m=human_radius_m)
    return EpisodeMetrics(
        interference_count=interference_count(record),
        interference_counts=interference_counts(record),
        first_interference_times=first_interference_times(record),
        interference_free=interference_free(record),
        min_robot_human_distance_m=min_robot_human_distance(record),
        path_deviation_m=path_deviation_per_human(record),
        max_path_deviation_m=max_path_deviation(record),
        reached_goal=reached_goal(record),
        time_to_goal_s=time_to_goal(record),
        robot_path_length_m=robot_path_length(record),
        collision_count=None if counts is None else sum(counts.values()),
        collision_counts=counts,
        collision_free=None if counts is None else not any(counts.values()),
        min_time_to_collision_s=ttc,
        intimate_time_share=zones["intimate"],
        personal_time_share=zones["personal"],
        social_time_share=zones["social"],
        path_irregularity_rad=path_irregularity(record),
        mean_jerk_mps3=mean_jerk(record),
        wall_collisions=wall_collisions,
        max_obstacle_overlap_m=overlap_m,
        contacts=contacts,
        collisions_while_moving=(
            None if contacts is None else sum(event.robot_moving for event in contacts)
        ),
    )
