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
from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt
from numpy.typing import ArrayLike

from interpnav.types import MOVING_SPEED_MPS, EpisodeRecord, FloatArray, InterpnavError

__all__ = [
    "MOVING_SPEED_MPS",
    "ContactEvent",
    "centre_distances",
    "collision_count",
    "collision_counts",
    "collision_free",
    "contact_events",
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


def _contact_onsets(
    record: EpisodeRecord, robot_radius_m: float, human_radius_m: float | ArrayLike
) -> npt.NDArray[np.bool_]:
    """Where a contact begins, shape (T, H): in contact at the row, not at the row before
    (or absent, or row 0)."""
    radii = contact_radii(record, robot_radius_m=robot_radius_m, human_radius_m=human_radius_m)
    distance = centre_distances(record)
    with np.errstate(invalid="ignore"):
        inside = ~np.isnan(distance) & (distance < radii[None, :])
    before = np.vstack([np.zeros((1, inside.shape[1]), dtype=bool), inside[:-1]])
    return np.asarray(inside & ~before, dtype=np.bool_)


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
    entries = _contact_onsets(record, robot_radius_m, human_radius_m).sum(axis=0)
    return {int(h): int(n) for h, n in zip(record.human_ids, entries, strict=True)}


#: Who closed the gap at the start of a contact (see :class:`ContactEvent`).
Mover = Literal["robot", "person", "both", "neither"]


@dataclass(frozen=True)
class ContactEvent:
    """The start of one contact between the robot and a person, and who moved into whom.

    The speeds are those recorded at the contact's first row (the motion that closed the gap
    over the step before it). A closing speed is the component of a body's velocity along the
    line of centres, towards the other body: positive when it moves into the other.

    Attributes
    ----------
    time_s : float
        Time of the first row in contact, s.
    row : int
        That row's index.
    person_id : int
        The person touched.
    distance_m : float
        Centre distance at that row, m (below the sum of the radii).
    robot_speed_mps, person_speed_mps : float
        Speeds of the two bodies, m/s.
    robot_closing_mps, person_closing_mps : float
        Their closing speeds along the line of centres, m/s.
    """

    time_s: float
    row: int
    person_id: int
    distance_m: float
    robot_speed_mps: float
    person_speed_mps: float
    robot_closing_mps: float
    person_closing_mps: float

    @property
    def robot_moving(self) -> bool:
        """The robot was faster than :data:`MOVING_SPEED_MPS`."""
        return self.robot_speed_mps > MOVING_SPEED_MPS

    @property
    def mover(self) -> Mover:
        """Who moved into whom: the body (or bodies) closing faster than
        :data:`MOVING_SPEED_MPS`; ``neither`` for a graze at a standstill or sideways."""
        robot = self.robot_closing_mps > MOVING_SPEED_MPS
        person = self.person_closing_mps > MOVING_SPEED_MPS
        if robot and person:
            return "both"
        return "robot" if robot else "person" if person else "neither"

    def to_dict(self) -> dict[str, float | int | str | bool]:
        """JSON-ready form, with :attr:`mover` and :attr:`robot_moving`."""
        return {
            "time_s": self.time_s,
            "row": self.row,
            "person_id": self.person_id,
            "distance_m": self.distance_m,
            "robot_speed_mps": self.robot_speed_mps,
            "person_speed_mps": self.person_speed_mps,
            "robot_closing_mps": self.robot_closing_mps,
            "person_closing_mps": self.person_closing_mps,
            "mover": self.mover,
            "robot_moving": self.robot_moving,
        }


def contact_events(
    record: EpisodeRecord, *, robot_radius_m: float, human_radius_m: float | ArrayLike
) -> tuple[ContactEvent, ...]:
    """Every contact event of the episode (those :func:`collision_counts` counts), in time order.

    Parameters
    ----------
    record : EpisodeRecord
        The episode: positions (T, 2), (T, H, 2) and velocities of the robot and the people.
    robot_radius_m : float
        Robot body radius, m.
    human_radius_m : float or array of shape (H,)
        Person body radius (one for all, or one per person), m.

    Returns
    -------
    tuple of ContactEvent
        One per entry into contact, ordered by row, then by person column.
    """
    onsets = _contact_onsets(record, robot_radius_m, human_radius_m)
    events: list[ContactEvent] = []
    for row, column in zip(*np.nonzero(onsets), strict=True):
        offset = record.human_position[row, column] - record.robot_position[row]
        norm = float(np.hypot(offset[0], offset[1]))
        # Coincident centres have no line between them: nobody's closing speed is defined.
        towards = offset / norm if norm > 0.0 else np.zeros(2)
        robot_velocity = record.robot_velocity[row]
        person_velocity = np.nan_to_num(record.human_velocity[row, column])
        events.append(
            ContactEvent(
                time_s=float(record.times[row]),
                row=int(row),
                person_id=int(record.human_ids[column]),
                distance_m=norm,
                robot_speed_mps=float(np.hypot(*robot_velocity)),
                person_speed_mps=float(np.hypot(*person_velocity)),
                robot_closing_mps=float(robot_velocity @ towards),
                person_closing_mps=float(-(person_velocity @ towards)),
            )
        )
    return tuple(events)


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
