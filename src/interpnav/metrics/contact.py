"""Physical contact between the robot and the people: contact events and time to collision.

Robot and people are discs: the robot of radius ``robot_radius_m`` (``RobotConfig.radius_m``,
0.3 m by default), each person of radius ``human_radius_m`` (``HumanConfig.radius_m``,
0.35 m). They are in contact while their centre distance is below the sum of the two radii
(0.65 m with the defaults). Like the rest of :mod:`interpnav.metrics`, these are pure
functions of an :class:`~interpnav.types.EpisodeRecord`; the radii are passed in, since the
record does not hold them (the metrics part may not read the configuration).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from interpnav.types import EpisodeRecord, FloatArray, InterpnavError

__all__ = [
    "centre_distances",
    "collision_count",
    "collision_counts",
    "collision_free",
    "contact_radii",
    "min_time_to_collision",
    "min_time_to_collision_per_human",
    "time_to_collision",
]


def contact_radii(
    record: EpisodeRecord, *, robot_radius_m: float, human_radius_m: float | ArrayLike
) -> FloatArray:
    """The centre distance below which the robot touches each person, m.

    Parameters
    ----------
    record : EpisodeRecord
        The episode (gives the number of people ``H``).
    robot_radius_m : float
        Robot body radius, m, > 0.
    human_radius_m : float or array of shape (H,)
        Body radius of every person (one value for all, or one per person in the column order
        of ``record.human_ids``), m, > 0.

    Returns
    -------
    array of shape (H,)
        ``robot_radius_m + human_radius_m`` per person, m.

    Raises
    ------
    InterpnavError
        For a radius that is not a positive finite number or a per-person array of the wrong
        length.
    """
    n_humans = record.human_ids.shape[0]
    robot = float(robot_radius_m)
    humans = np.asarray(human_radius_m, dtype=np.float64)
    if humans.ndim > 1 or (humans.ndim == 1 and humans.shape[0] != n_humans):
        raise InterpnavError(
            f"human_radius_m must be one number or one per person ({n_humans}), "
            f"got shape {humans.shape}"
        )
    if not (math.isfinite(robot) and robot > 0):
        raise InterpnavError(f"robot_radius_m must be a positive number, got {robot_radius_m}")
    if not np.all(np.isfinite(humans) & (humans > 0)):
        raise InterpnavError(f"human_radius_m must be positive numbers, got {humans.tolist()}")
    return np.asarray(robot + np.broadcast_to(humans, (n_humans,)), dtype=np.float64)


def centre_distances(record: EpisodeRecord) -> FloatArray:
    """Robot-human centre distances, shape (T, H), m; NaN where a person is absent."""
    offset = record.human_position - record.robot_position[:, None, :]
    return np.asarray(np.hypot(offset[..., 0], offset[..., 1]), dtype=np.float64)


def collision_counts(
    record: EpisodeRecord, *, robot_radius_m: float, human_radius_m: float | ArrayLike
) -> dict[int, int]:
    """Number of contact events of every person of the scene (0 included).

    A contact event starts at a row where the person is in the scene and their centre
    distance to the robot is below ``robot_radius_m + human_radius_m`` while at the row before
    it was not (or the person was absent, or it is row 0): each entry into contact counts
    once, however long the contact lasts. The rows are the recorded states, ``dt_s`` apart;
    a contact that begins and ends between two rows is not seen. This is the rising edge that
    :mod:`interpnav.sim.world` uses for interference events, at the contact distance instead
    of ``delta_th``.

    Parameters
    ----------
    record : EpisodeRecord
        The episode: robot positions (T, 2) and people's positions (T, H, 2), m.
    robot_radius_m : float
        Robot body radius, m.
    human_radius_m : float or array of shape (H,)
        Person body radius (one for all, or one per person), m.

    Returns
    -------
    dict of int to int
        Person id to their number of contact events.
    """
    radii = contact_radii(record, robot_radius_m=robot_radius_m, human_radius_m=human_radius_m)
    distance = centre_distances(record)
    with np.errstate(invalid="ignore"):
        inside = ~np.isnan(distance) & (distance < radii[None, :])
    before = np.vstack([np.zeros((1, inside.shape[1]), dtype=bool), inside[:-1]])
    entries = (inside & ~before).sum(axis=0)
    return {int(h): int(n) for h, n in zip(record.human_ids, entries, strict=True)}


def collision_count(
    record: EpisodeRecord, *, robot_radius_m: float, human_radius_m: float | ArrayLike
) -> int:
    """Number of contact events of the episode, over all people (see :func:`collision_counts`).

    Parameters
    ----------
    record : EpisodeRecord
        The episode.
    robot_radius_m : float
        Robot body radius, m.
    human_radius_m : float or array of shape (H,)
        Person body radius (one for all, or one per person), m.

    Returns
    -------
    int
        Total number of entries into contact, >= 0.
    """
    counts = collision_counts(record, robot_radius_m=robot_radius_m, human_radius_m=human_radius_m)
    return sum(counts.values())


def collision_free(
    record: EpisodeRecord, *, robot_radius_m: float, human_radius_m: float | ArrayLike
) -> bool:
    """The robot touched nobody at any recorded row (no contact event).

    Parameters
    ----------
    record : EpisodeRecord
        The episode.
    robot_radius_m : float
        Robot body radius, m.
    human_radius_m : float or array of shape (H,)
        Person body radius (one for all, or one per person), m.

    Returns
    -------
    bool
        ``collision_count(...) == 0``.
    """
    return (
        collision_count(record, robot_radius_m=robot_radius_m, human_radius_m=human_radius_m) == 0
    )


def time_to_collision(
    relative_position: ArrayLike, relative_velocity: ArrayLike, radius_m: ArrayLike
) -> FloatArray:
    """Constant-velocity time to collision of pairs of discs, s.

    The first ``t >= 0`` at which ``||p + v t|| = R``: the time until two discs whose centres
    are ``p`` apart, moving apart at the constant relative velocity ``v``, touch, where ``R``
    is the sum of their radii. 0 for discs already overlapping (``||p|| < R``) or touching
    and closing in; ``inf`` when they never touch (moving apart, not moving, or passing
    with a miss distance of at least ``R``); NaN where an input is NaN.

    Parameters
    ----------
    relative_position : array of shape (..., 2)
        ``p``: position of the other disc minus this one's, m.
    relative_velocity : array of shape (..., 2)
        ``v``: velocity of the other disc minus this one's, m/s.
    radius_m : array broadcastable to shape (...)
        ``R``: sum of the two radii, m.

    Returns
    -------
    array of shape (...)
        Time to collision, s.
    """
    p = np.asarray(relative_position, dtype=np.float64)
    v = np.asarray(relative_velocity, dtype=np.float64)
    radius = np.asarray(radius_m, dtype=np.float64)
    c = np.sum(p * p, axis=-1) - radius * radius  # > 0: apart
    a = np.sum(v * v, axis=-1)
    b = np.sum(p * v, axis=-1)  # < 0: closing in
    with np.errstate(invalid="ignore", divide="ignore"):
        discriminant = b * b - a * c
        # The smaller root (-b - sqrt(D)) / a, written as c / (-b + sqrt(D)): no cancellation.
        root = c / (-b + np.sqrt(np.maximum(discriminant, 0.0)))
        hits = (b < 0) & (discriminant >= 0)
        ttc = np.where(c < 0, 0.0, np.where(hits, np.maximum(root, 0.0), np.inf))
    unknown = np.isnan(c) | np.isnan(a) | np.isnan(b)
    return np.asarray(np.where(unknown, np.nan, ttc), dtype=np.float64)


def min_time_to_collision_per_human(
    record: EpisodeRecord, *, robot_radius_m: float, human_radius_m: float | ArrayLike
) -> dict[int, float]:
    """Each person's smallest constant-velocity time to collision with the robot, s.

    At every row where the person is in the scene, :func:`time_to_collision` of the robot's
    and the person's discs (radii summed) with their recorded positions and velocities;
    the minimum over the rows. ``inf`` for a person never on a collision course (or never in
    the scene).

    Parameters
    ----------
    record : EpisodeRecord
        The episode: positions (m) and velocities (m/s) of the robot (T, 2) and people
        (T, H, 2).
    robot_radius_m : float
        Robot body radius, m.
    human_radius_m : float or array of shape (H,)
        Person body radius (one for all, or one per person), m.

    Returns
    -------
    dict of int to float
        Person id to their minimum time to collision, s.
    """
    radii = contact_radii(record, robot_radius_m=robot_radius_m, human_radius_m=human_radius_m)
    ttc = time_to_collision(
        record.human_position - record.robot_position[:, None, :],
        record.human_velocity - record.robot_velocity[:, None, :],
        radii[None, :],
    )
    result: dict[int, float] = {}
    for column, human in enumerate(record.human_ids):
        present = ttc[:, column][~np.isnan(ttc[:, column])]
        result[int(human)] = float(present.min()) if present.size else math.inf
    return result


def min_time_to_collision(
    record: EpisodeRecord, *, robot_radius_m: float, human_radius_m: float | ArrayLike
) -> float:
    """The smallest constant-velocity time to collision of any person with the robot, s.

    See :func:`min_time_to_collision_per_human`; ``inf`` when nobody was ever on a collision
    course.

    Parameters
    ----------
    record : EpisodeRecord
        The episode.
    robot_radius_m : float
        Robot body radius, m.
    human_radius_m : float or array of shape (H,)
        Person body radius (one for all, or one per person), m.

    Returns
    -------
    float
        Minimum time to collision, s, >= 0 or ``inf``.
    """
    per_human = min_time_to_collision_per_human(
        record, robot_radius_m=robot_radius_m, human_radius_m=human_radius_m
    )
    return min(per_human.values(), default=math.inf)
