"""Bodies in the scan that the tracker does not know yet (issue 32, hypothesis H8).

A tracker confirms a person only after several detections (three hits, 0.3 s at 10 Hz, after
the sensor's latency), but the range scan shows their body from the first frame: a person
who steps into the robot's view close by is in the scan 0.3 s before a planner that acts on
confirmed tracks hears of them. A robot's costmap keeps laser returns it cannot explain as
obstacles; :func:`unknown_bodies` finds them the same way: every run of neighbouring rays
that ends neither on a wall of the map nor on a tracked person's body is one body, whose
centre lies one person's radius behind the nearest point the scan saw of it. ``dt-rh`` keeps
its clearance from such a body as from a person standing there
(:attr:`~interpnav.config.TreeRecedingParams.standing_bodies`).

A scan cannot tell a person from a bin: an unknown body is kept clear as a person would be.
Detections the sensor invents (false positives) are not in the scan, so they never become
bodies here; people it fails to detect are.
"""

from __future__ import annotations

import math
from typing import Final

import numpy as np

from interpnav.geometry import Map
from interpnav.types import FloatArray, Scan

__all__ = ["ON_TRACK_M", "ON_WALL_M", "unknown_bodies"]

#: A ray that ends this close to a wall of the map ended on the wall, m (the map is the
#: robot's own; 0.1 m is a cell of the visibility grid).
ON_WALL_M: Final[float] = 0.1
#: A ray that ends within a person's radius plus this of a track's position ended on that
#: tracked person, m (the tracks' position error under ``lidar`` is a few centimetres; the
#: passive-safety limit uses the same slack).
ON_TRACK_M: Final[float] = 0.3


def unknown_bodies(
    scan: Scan,
    people: FloatArray,
    *,
    human_radius_m: float,
    world_map: Map | None = None,
    within_m: float = math.inf,
) -> FloatArray:
    """Centres of the bodies ``scan`` shows that are neither walls nor tracked people, m.

    Parameters
    ----------
    scan : Scan
        The newest scan.
    people : array of shape (k, 2)
        The tracked people's positions at the scan's stamp, world frame, m.
    human_radius_m : float
        A person's radius, m: a body's centre lies that far behind the nearest point seen of
        it, and two ray ends farther apart than a body's width are two bodies.
    world_map : Map or None
        The robot's map (rays that end on its walls are walls).
    within_m : float
        Only bodies whose nearest point is within this of the sensor, m.

    Returns
    -------
    array of shape (b, 2)
        One centre per body, world frame, m, in the order of the rays.

    Examples
    --------
    >>> from interpnav.types import Scan
    >>> ranges = np.full(360, 10.0)
    >>> ranges[178:183] = [2.1, 2.02, 2.0, 2.02, 2.1]  # a body 2 m straight ahead
    >>> scan = Scan(0.0, np.zeros(2), 0.0, 360.0, 0.1, 10.0, ranges)
    >>> unknown_bodies(scan, np.zeros((0, 2)), human_radius_m=0.3).round(2)
    array([[2.3 , 0.02]])
    >>> unknown_bodies(scan, np.array([[2.3, 0.0]]), human_radius_m=0.3).shape  # tracked
    (0, 2)
    """
    ranges = scan.ranges_m
    angles = scan.angles_rad
    direction = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    ends = scan.origin + ranges[:, None] * direction
    body = (ranges < scan.max_range_m - 1e-9) & (ranges >= scan.min_range_m) & (ranges <= within_m)
    if world_map is not None and body.any():
        body[body] = world_map.distance_m(ends[body]) > ON_WALL_M
    people = np.asarray(people, dtype=np.float64).reshape(-1, 2)
    if len(people) and body.any():
        gap = np.hypot(*(ends[body][:, None, :] - people[None, :, :]).transpose(2, 0, 1))
        body[body] = ~(gap <= human_radius_m + ON_TRACK_M).any(axis=1)
    rays = np.flatnonzero(body)
    if rays.size == 0:
        return np.zeros((0, 2))
    # Runs of neighbouring rays whose ends lie within a body's width of each other; a
    # 360 deg scan closes on itself.
    width = 2.0 * human_radius_m
    step = np.hypot(*(ends[rays[1:]] - ends[rays[:-1]]).T)
    cut = (np.diff(rays) > 1) | (step > width)
    run = np.concatenate([[0], np.cumsum(cut)])
    wraps = (
        scan.fov_deg >= 360.0
        and rays[0] == 0
        and rays[-1] == ranges.size - 1
        and run[-1] > 0
        and float(np.hypot(*(ends[rays[0]] - ends[rays[-1]]))) <= width
    )
    if wraps:
        run[run == run[-1]] = 0
    centres = []
    for label in np.unique(run):
        members = rays[run == label]
        nearest = members[int(np.argmin(ranges[members]))]
        centres.append(ends[nearest] + human_radius_m * direction[nearest])
    return np.asarray(centres, dtype=np.float64).reshape(-1, 2)
