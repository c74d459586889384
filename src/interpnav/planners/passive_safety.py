"""Speed that respects what the robot cannot see: passive safety for ``dt-rh`` (issue 32).

A person may step out of space the robot does not see -- round a corner, from behind another
person, into a camera's blind zone -- at walking speed. The robot keeps a speed from which it
can still stop before such a person could reach contact distance: the braking
inevitable-collision-state idea of Bouraine, Fraichard and Salhi ("Provably safe navigation
for mobile robots with limited field-of-views in dynamic environments", Autonomous Robots 32,
2012), whose guarantee is *passive safety*: if a contact happens, the robot is at rest.

**The closed form.** With ``d`` the free distance between the robot's body and the nearest
place a hidden person's centre could be, less the person's radius (m), ``v_h`` that person's
speed (1.5 m/s, a brisk walk), ``a`` the robot's deceleration (its acceleration limit) and
``tau`` the decision period (the robot holds its command that long before it can brake), the
robot at speed ``v`` is safe when what it drives before it stands still plus what the person
walks meanwhile fits in ``d``::

    tau v + v^2 / (2 a) + v_h (tau + v / a) <= d

so ``v <= v_max(d) = a (sqrt(b^2 + 2 (d - v_h tau) / a) - b)`` with ``b = tau + v_h / a``
(:func:`speed_limit_mps`; negative when ``d < v_h tau``: then not even a stop is safe in time,
and the robot brakes). The limit is judged along the way the robot moves, not only ahead of
its body: the hidden places within ``cone_deg`` of the direction of motion count (a retreat is
judged by what lies behind it), and towards a place at an angle ``phi`` from the motion the
robot's own travel counts by ``cos phi`` (``cos phi (tau v + v^2 / 2a) + v_h (tau + v / a) <=
d``: a straight path comes no closer to the place than ``d`` less its travel times ``cos phi``,
so the bound stays sound; straight ahead it is the closed form above).

**What is unseen** (:class:`VisibilityMemory`). Every scan (:class:`~interpnav.types.Scan`: the
sensor's rays, cut by walls and by bodies) marks the cells of a robot-centred grid (0.1 m,
10 m across) it sees free. A hidden person's centre can be where a disc of their radius fits
outside what is seen free and outside the walls, and not within two radii of a person the
scan sees now (bodies do not overlap). Each cell keeps its *clearance*, its distance from the
nearest such place, and the clearance shrinks at ``v_h`` while the cell is out of view::

    clearance(t) = max(clearance(t - dt) - v_h dt, distance to hidden places now)

so seen-free space is remembered, and eaten from its edges at walking speed; a cell whose
clearance reaches 0 is unseen again. Remembering is capped at ``memory_s`` (the distance
term is capped at ``v_h memory_s``). The zone inside an RGB-D camera's minimum range is
therefore seen while the robot drives through what it saw ahead, until people could have
walked in from the sides. A hidden person walks round the walls: the distance to a hidden
place is the longer of the straight one and a walk round the map's obstacles
(:meth:`VisibilityMemory.walk_m`, both lower bounds), so that space behind a wall counts by
the way round it, and not at all when no way leads to the robot. (The growth itself is
straight, through walls: conservative.) Between scans only the growth applies; before the
first scan everything is unseen.

Every figure here comes from the scan, the map and the tracks the planner is given; nothing
reads the truth. The ideal sensor delivers no scan (it sees everything): no limit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, Final

import numpy as np
from scipy import ndimage

from interpnav.geometry import Map
from interpnav.types import BoolArray, FloatArray, IntArray, InterpnavError, Observation, Scan

__all__ = [
    "CELL_M",
    "GRID_HALF_WIDTH_M",
    "HIDDEN_SPEED_MPS",
    "Occluder",
    "PassiveSafety",
    "SpeedLimits",
    "VisibilityMemory",
    "speed_limit_mps",
    "stopping_reach_m",
]

#: Speed of a person stepping out of unseen space, m/s: a brisk walk (the crowd's walkers
#: draw 0.9-1.4 m/s; Weidmann's free walking speed is 1.34 m/s).
HIDDEN_SPEED_MPS: Final[float] = 1.5
#: Side of a cell of the visibility grid, m.
CELL_M: Final[float] = 0.1
#: The grid reaches this far from the robot along each axis, m. The limit at the robot's top
#: speed (1.2 m/s at 1 m/s^2) needs d = 2.8 m, 3.5 m from its centre: whatever is hidden
#: farther cannot lower it.
GRID_HALF_WIDTH_M: Final[float] = 5.0
#: Hidden places farther than this from the robot cannot lower the limit below its top speed
#: (d = 2.8 m at 1.2 m/s, plus the contact distance), m: walks are followed this far.
REACH_M: Final[float] = 4.0
#: Bearing sectors in which the nearest hidden place is looked up (1 deg each: a cone's edge
#: is off by at most a degree).
N_SECTORS: Final[int] = 360
#: A track whose disc ends the scan's ray towards it (within this, m) is a person seen now.
_SEEN_BODY_M: Final[float] = 0.3


def stopping_reach_m(
    speed_mps: FloatArray | float,
    *,
    decel_mps2: float,
    period_s: float,
    hidden_speed_mps: float = HIDDEN_SPEED_MPS,
    cos_angle: FloatArray | float = 1.0,
) -> FloatArray:
    """What the robot drives towards a hidden place before it stands still, plus what a
    hidden person walks meanwhile, m (any shape)::

        cos_angle (tau v + v^2 / (2 a)) + v_h (tau + v / a)

    ``cos_angle`` is the cosine of the angle between the motion and the hidden place (1:
    straight at it, the closed form of the module's docstring).
    """
    v = np.abs(np.asarray(speed_mps, dtype=np.float64))
    c = np.asarray(cos_angle, dtype=np.float64)
    return np.asarray(
        c * (period_s * v + v * v / (2.0 * decel_mps2))
        + hidden_speed_mps * (period_s + v / decel_mps2),
        dtype=np.float64,
    )


def speed_limit_mps(
    distance_m: FloatArray | float,
    *,
    decel_mps2: float,
    period_s: float,
    hidden_speed_mps: float = HIDDEN_SPEED_MPS,
    cos_angle: FloatArray | float = 1.0,
) -> FloatArray:
    """The highest speed whose :func:`stopping_reach_m` fits in ``distance_m``, m/s.

    Parameters
    ----------
    distance_m : float or array
        Free distance ``d`` between the robot's body and the nearest place a hidden person's
        centre could be, less the person's radius, m (``inf``: nothing hidden).
    decel_mps2 : float
        The robot's deceleration ``a``, m/s^2 (> 0).
    period_s : float
        ``tau``: how long the robot holds a command before it can brake, s (>= 0).
    hidden_speed_mps : float
        ``v_h``, m/s.
    cos_angle : float or array
        Cosine of the angle between the motion and the hidden place, in [0, 1] (broadcast
        against ``distance_m``): the robot's own travel counts by it. A straight path that
        far comes no closer to the place than ``d`` less its travel times the cosine, so
        the limit stays sound; 1 is the closed form ``v_max(d)``.

    Returns
    -------
    array
        The limit, m/s; negative where ``d < v_h tau`` (no speed is safe: brake), ``inf``
        where ``d`` is.

    Examples
    --------
    >>> float(speed_limit_mps(1.29, decel_mps2=1.0, period_s=0.1))  # doctest: +ELLIPSIS
    0.6...
    """
    if not decel_mps2 > 0.0 or not period_s >= 0.0:
        raise InterpnavError(
            f"speed_limit_mps needs decel_mps2 > 0 and period_s >= 0, got {decel_mps2}, {period_s}"
        )
    d = np.asarray(distance_m, dtype=np.float64)
    c = np.clip(np.asarray(cos_angle, dtype=np.float64), 0.0, 1.0)
    # (c / 2a) v^2 + (c tau + v_h / a) v - (d - v_h tau) <= 0, its positive root written so
    # that it stays exact as c -> 0 (where it is linear).
    spare = d - hidden_speed_mps * period_s
    b = c * period_s + hidden_speed_mps / decel_mps2
    with np.errstate(invalid="ignore"):
        root = np.sqrt(np.maximum(b * b + 2.0 * c * spare / decel_mps2, 0.0))
        limit = 2.0 * spare / (b + root)
    return np.asarray(np.where(np.isinf(d) & (d > 0), np.inf, limit), dtype=np.float64)


@dataclass(frozen=True)
class Occluder:
    """What hides a hidden place from the sensor.

    Parameters
    ----------
    kind : {"obstacle", "person", "body", "fov", "min-range", "range", "unseen"}
        A wall of the map; a tracked person; a body the tracker does not know (yet); the edge
        of the field of view; the blind zone inside the minimum range; beyond the range;
        nothing seen yet.
    ident : int or None
        The obstacle's index or the person's track id.
    text : str
        In words, for the decision's reason ("obstacle 2", "person 7", ...).
    """

    kind: str
    ident: int | None
    text: str


@dataclass(frozen=True, eq=False)
class SpeedLimits:
    """The passive-safety limit along each of several directions of motion.

    Parameters
    ----------
    limit_mps : array of shape (n,)
        ``v_max`` along each direction, m/s (``inf``: nothing hidden within reach; negative:
        brake).
    distance_m : array of shape (n,)
        The ``d`` it comes from, m.
    point : array of shape (n, 2)
        The nearest hidden place within the cone of each direction, world frame, m (NaN
        where none).
    """

    limit_mps: FloatArray
    distance_m: FloatArray
    point: FloatArray


def _dilate(mask: BoolArray, *, diagonal: bool) -> BoolArray:
    """``mask`` grown by one cell: to the 4 neighbours, and the diagonal ones with
    ``diagonal`` (array shifts; a tenth of :func:`scipy.ndimage.binary_dilation`'s time)."""
    out = mask.copy()
    out[1:, :] |= mask[:-1, :]
    out[:-1, :] |= mask[1:, :]
    out[:, 1:] |= mask[:, :-1]
    out[:, :-1] |= mask[:, 1:]
    if diagonal:
        out[1:, 1:] |= mask[:-1, :-1]
        out[1:, :-1] |= mask[:-1, 1:]
        out[:-1, 1:] |= mask[1:, :-1]
        out[:-1, :-1] |= mask[1:, 1:]
    return out


class VisibilityMemory:
    """Where a person the robot does not see could stand: a robot-centred grid of clearances.

    Parameters
    ----------
    human_radius_m : float
        A person's radius, m.
    memory_s : float
        Seen-free space is remembered at most this long, s.
    hidden_speed_mps : float
        Unseen space grows into remembered space this fast, m/s.
    world_map : Map or None
        The walls: no person stands in or within a radius of one, and hidden places a wall
        separates from the robot do not count.
    cell_m, half_width_m : float
        The grid's cell and half width, m.
    """

    def __init__(
        self,
        *,
        human_radius_m: float,
        memory_s: float,
        hidden_speed_mps: float = HIDDEN_SPEED_MPS,
        world_map: Map | None = None,
        cell_m: float = CELL_M,
        half_width_m: float = GRID_HALF_WIDTH_M,
    ) -> None:
        if not (human_radius_m > 0 and memory_s >= 0 and hidden_speed_mps > 0 and cell_m > 0):
            raise InterpnavError(
                "VisibilityMemory needs human_radius_m > 0, memory_s >= 0, hidden_speed_mps > 0 "
                f"and cell_m > 0, got {human_radius_m}, {memory_s}, {hidden_speed_mps}, {cell_m}"
            )
        self.human_radius_m = float(human_radius_m)
        self.memory_s = float(memory_s)
        self.hidden_speed_mps = float(hidden_speed_mps)
        self.cell_m = float(cell_m)
        self.n = 2 * max(1, round(half_width_m / cell_m))
        self.world_map = world_map if world_map is not None and not world_map.is_empty else None
        k = np.arange(self.n, dtype=np.float64)
        # Distance of each cell's centre from the outside of the grid (unknown, so hidden), m.
        edge = np.minimum(k + 0.5, self.n - k - 0.5) * self.cell_m
        self._to_edge = np.minimum(edge[:, None], edge[None, :])
        self._raster: tuple[IntArray, BoolArray, BoolArray] | None = None
        #: The last :meth:`walk_m` and what it was for (the grid's corner, the robot's cell).
        self._walk: tuple[tuple[tuple[int, int], int, int], FloatArray] | None = None
        self.reset()

    def reset(self) -> None:
        """Forget everything: nothing is seen."""
        #: World cell index (i, j) of grid cell [0, 0]; None before the first scan.
        self._corner: tuple[int, int] | None = None
        #: Each cell's clearance from hidden places as of :attr:`stamp_s`, m (-inf: unseen).
        self._clearance = np.full((self.n, self.n), -np.inf)
        #: The stamp of the last scan taken in, s.
        self.stamp_s: float | None = None
        #: The last scan taken in.
        self.scan: Scan | None = None

    # ------------------------------------------------------------------ the grid

    def _centres(self, corner: tuple[int, int]) -> tuple[FloatArray, FloatArray]:
        k = np.arange(self.n, dtype=np.float64)
        return (corner[0] + k + 0.5) * self.cell_m, (corner[1] + k + 0.5) * self.cell_m

    def _recentre(self, position: FloatArray) -> None:
        half = self.n // 2
        corner = (
            math.floor(position[0] / self.cell_m) - half,
            math.floor(position[1] / self.cell_m) - half,
        )
        if self._corner is not None and corner != self._corner:
            shifted = np.full((self.n, self.n), -np.inf)
            di, dj = corner[0] - self._corner[0], corner[1] - self._corner[1]
            if abs(di) < self.n and abs(dj) < self.n:
                src_i = slice(max(di, 0), self.n + min(di, 0))
                dst_i = slice(max(-di, 0), self.n + min(-di, 0))
                src_j = slice(max(dj, 0), self.n + min(dj, 0))
                dst_j = slice(max(-dj, 0), self.n + min(-dj, 0))
                shifted[dst_i, dst_j] = self._clearance[src_i, src_j]
            self._clearance = shifted
        self._corner = corner

    def _map_cells(self, corner: tuple[int, int]) -> tuple[BoolArray, BoolArray]:
        """Walls (n, n) and where a walker's path may pass (n, n: a cell clear of the walls,
        so that no path slips diagonally through a thin one) of the grid at ``corner``;
        outside the rasterized map, free."""
        if self.world_map is None:
            return np.zeros((self.n, self.n), np.bool_), np.ones((self.n, self.n), np.bool_)
        if self._raster is None:
            bounds = self.world_map.bounds
            assert bounds is not None
            margin = self.n * self.cell_m
            low = (
                math.floor((bounds[0] - margin) / self.cell_m),
                math.floor((bounds[1] - margin) / self.cell_m),
            )
            size = (
                math.ceil((bounds[2] + margin) / self.cell_m) - low[0],
                math.ceil((bounds[3] + margin) / self.cell_m) - low[1],
            )
            xs = (low[0] + np.arange(size[0]) + 0.5) * self.cell_m
            ys = (low[1] + np.arange(size[1]) + 0.5) * self.cell_m
            points = np.stack(np.meshgrid(xs, ys, indexing="ij"), axis=-1).reshape(-1, 2)
            wall = np.concatenate(
                [self.world_map.inside(chunk) >= 0 for chunk in np.array_split(points, 16)]
            ).reshape(size)
            passable = ndimage.distance_transform_edt(~wall) * self.cell_m > self.cell_m
            self._raster = (np.array(low, dtype=np.int64), wall, passable)
        origin, wall, passable = self._raster
        ii = corner[0] + np.arange(self.n) - int(origin[0])
        jj = corner[1] + np.arange(self.n) - int(origin[1])
        inside = (
            (ii[:, None] >= 0)
            & (ii[:, None] < wall.shape[0])
            & (jj[None, :] >= 0)
            & (jj[None, :] < wall.shape[1])
        )
        ci = np.clip(ii, 0, wall.shape[0] - 1)
        cj = np.clip(jj, 0, wall.shape[1] - 1)
        cell_wall = np.where(inside, wall[ci[:, None], cj[None, :]], False)
        cell_passable = np.where(inside, passable[ci[:, None], cj[None, :]], True)
        return np.asarray(cell_wall, np.bool_), np.asarray(cell_passable, np.bool_)

    def walk_m(self, position: FloatArray, reach_m: float) -> FloatArray:
        """How far a walker must go from each cell to ``position`` round the walls, a lower
        bound, m, shape (n, n); ``inf`` beyond ``reach_m`` (or without a map: not needed).

        A breadth-first walk over the passable cells, alternating 4- and 8-neighbour steps
        (an octagon, within 8 % of the straight distance in open space, never above it).
        """
        out = np.full((self.n, self.n), np.inf)
        if self.world_map is None or self._corner is None:
            return out
        _, passable = self._map_cells(self._corner)
        i = math.floor(position[0] / self.cell_m) - self._corner[0]
        j = math.floor(position[1] / self.cell_m) - self._corner[1]
        if not (0 <= i < self.n and 0 <= j < self.n):
            return out
        key = (self._corner, i, j)
        if self._walk is not None and self._walk[0] == key:
            return self._walk[1]
        reached = np.zeros((self.n, self.n), np.bool_)
        reached[i, j] = True
        passable = passable | reached
        out[i, j] = 0.0
        for step in range(1, math.ceil(reach_m / self.cell_m) + 1):
            grown = _dilate(reached, diagonal=step % 2 == 0) & passable
            new = grown & ~reached
            if not new.any():
                break
            out[new] = step * self.cell_m
            reached = grown
        self._walk = (key, out)
        return out

    # ------------------------------------------------------------------ taking a scan in

    def update(self, scan: Scan, people: FloatArray) -> None:
        """Take in a scan and the tracked people's positions as of its stamp.

        Parameters
        ----------
        scan : Scan
            What the sensor saw free.
        people : array of shape (k, 2)
            Tracked people, m: one the scan sees now (its disc ends the ray towards it)
            hides nobody within two radii of its centre, as bodies do not overlap.
        """
        if self.stamp_s is not None and scan.time_s <= self.stamp_s:
            return  # already taken in
        self._recentre(scan.origin)
        assert self._corner is not None
        if self.stamp_s is not None:
            self._clearance -= self.hidden_speed_mps * (scan.time_s - self.stamp_s)
        xs, ys = self._centres(self._corner)
        centres = np.stack(np.meshgrid(xs, ys, indexing="ij"), axis=-1)
        seen = scan.seen_free(centres)
        wall, _ = self._map_cells(self._corner)
        blocked = seen | wall
        if blocked.any():
            room = ndimage.distance_transform_edt(~blocked) * self.cell_m
        else:
            room = np.full(blocked.shape, np.inf)
        # A disc of a person's radius fits (to within a cell) outside the seen and the walls.
        hidden = room >= self.human_radius_m - self.cell_m
        people = np.asarray(people, dtype=np.float64).reshape(-1, 2)
        if len(people):
            ray, rho, in_fov = scan.ray_of(people)
            front = rho - self.human_radius_m
            seen_now = in_fov & (np.abs(scan.ranges_m[ray] - front) <= _SEEN_BODY_M)
            reach2 = (2.0 * self.human_radius_m - self.cell_m) ** 2
            for x, y in people[seen_now]:
                near = (xs[:, None] - x) ** 2 + (ys[None, :] - y) ** 2 < reach2
                hidden &= ~near
        if hidden.any():
            clearance = ndimage.distance_transform_edt(~hidden) * self.cell_m
        else:
            clearance = np.full(hidden.shape, np.inf)
        clearance = np.minimum(clearance, self._to_edge)
        clearance = np.minimum(clearance, self.hidden_speed_mps * self.memory_s)
        np.maximum(self._clearance, clearance, out=self._clearance)
        self.stamp_s = float(scan.time_s)
        self.scan = scan

    # ------------------------------------------------------------------ reading it

    def hidden_places(
        self, time_s: float, position: FloatArray, reach_m: float
    ) -> tuple[FloatArray, FloatArray]:
        """Where a hidden person's centre could be at ``time_s``, and their walk to
        ``position``.

        Cells whose clearance, grown at walking speed since the last scan, has reached 0,
        within the grid round ``position``; before the first scan, every cell of a grid round
        it.

        Returns
        -------
        places : array of shape (m, 2)
            Their centres, m.
        walk_m : array of shape (m,)
            Each one's walk to ``position`` round the walls (:meth:`walk_m`, up to
            ``reach_m``; ``inf`` beyond, and without a map), m.
        """
        position = np.asarray(position, dtype=np.float64)
        if self._corner is None or self.stamp_s is None:
            half = self.n // 2
            corner = (
                math.floor(position[0] / self.cell_m) - half,
                math.floor(position[1] / self.cell_m) - half,
            )
            xs, ys = self._centres(corner)
            places = np.stack(np.meshgrid(xs, ys, indexing="ij"), axis=-1).reshape(-1, 2)
            return places, np.full(len(places), np.inf)
        grown = self.hidden_speed_mps * max(0.0, time_s - self.stamp_s)
        i, j = np.nonzero(self._clearance <= grown)
        xs, ys = self._centres(self._corner)
        walk = self.walk_m(position, reach_m)[i, j] if len(i) else np.zeros(0)
        return np.stack([xs[i], ys[j]], axis=-1), np.asarray(walk, dtype=np.float64)


class PassiveSafety:
    """The speed limit of :mod:`this module <interpnav.planners.passive_safety>` for a planner.

    Parameters
    ----------
    robot_radius_m, human_radius_m : float
        Body radii, m.
    decel_mps2 : float
        The robot's deceleration ``a``, m/s^2.
    period_s : float
        ``tau``, the decision period, s.
    memory_s : float
        How long seen-free space is remembered, s.
    hidden_speed_mps : float
        ``v_h``, m/s.
    cone_deg : float
        Hidden places within this angle of the direction of motion count, deg (90: the half
        plane ahead of the motion).
    world_map : Map or None
        The walls.
    """

    def __init__(
        self,
        *,
        robot_radius_m: float,
        human_radius_m: float,
        decel_mps2: float,
        period_s: float,
        memory_s: float,
        hidden_speed_mps: float = HIDDEN_SPEED_MPS,
        cone_deg: float = 90.0,
        world_map: Map | None = None,
        people_hide: bool = True,
    ) -> None:
        if not 0.0 < cone_deg <= 180.0:
            raise InterpnavError(f"passive safety cone_deg must be in (0, 180], got {cone_deg}")
        self.robot_radius_m = float(robot_radius_m)
        self.human_radius_m = float(human_radius_m)
        self.decel_mps2 = float(decel_mps2)
        self.period_s = float(period_s)
        self.hidden_speed_mps = float(hidden_speed_mps)
        self.cone_deg = float(cone_deg)
        self.world_map = world_map if world_map is not None and not world_map.is_empty else None
        #: Tracked people hide what is behind them (the issue's limit); off, a probe: every
        #: ray that ends on a tracked person's body is carried on to the nearest wall.
        self.people_hide = bool(people_hide)
        self.memory = VisibilityMemory(
            human_radius_m=human_radius_m,
            memory_s=memory_s,
            hidden_speed_mps=hidden_speed_mps,
            world_map=self.world_map,
        )
        half = math.floor(self.cone_deg / (360.0 / N_SECTORS) + 1e-9)
        #: For the direction of each sector, the sectors within the cone, (N_SECTORS, 2 half + 1).
        self._windows = (np.arange(N_SECTORS)[:, None] + np.arange(-half, half + 1)) % N_SECTORS
        #: Cosine of the angle from a direction to the nearest edge of each sector of its cone.
        nearest_deg = np.maximum(np.abs(np.arange(-half, half + 1)) - 1, 0) * (360.0 / N_SECTORS)
        self._cosines = np.cos(np.radians(nearest_deg))

    @property
    def contact_m(self) -> float:
        """Centre distance of contact, m."""
        return self.robot_radius_m + self.human_radius_m

    def reset(self) -> None:
        """A new episode: nothing seen."""
        self.memory.reset()

    def observe(self, observation: Observation) -> None:
        """Take in the observation's scan (if it brings one) and its tracks."""
        if observation.scan is not None:
            people = np.array([h.position for h in observation.humans]).reshape(-1, 2)
            scan = observation.scan
            if not self.people_hide and len(people):
                scan = self.through_people(scan, people)
            self.memory.update(scan, people)

    def through_people(self, scan: Scan, people: FloatArray) -> Scan:
        """``scan`` with every ray that ends on a tracked person's body carried on to the
        nearest wall (or the range), as if tracked people hid nothing.

        Parameters
        ----------
        scan : Scan
            The scan as the sensor delivered it.
        people : array of shape (k, 2)
            Tracked people as of its stamp, m.
        """
        angles = scan.angles_rad
        ranges = scan.ranges_m
        ends = scan.origin + ranges[:, None] * np.stack([np.cos(angles), np.sin(angles)], axis=1)
        gap = np.hypot(*(ends[:, None, :] - people[None, :, :]).transpose(2, 0, 1))
        on_body = (gap <= self.human_radius_m + _SEEN_BODY_M).any(axis=1) & (
            ranges < scan.max_range_m
        )
        if not on_body.any():
            return scan
        if self.world_map is None:
            beyond = np.full(int(on_body.sum()), scan.max_range_m)
        else:
            beyond = self.world_map.ray_cast(
                scan.origin, angles[on_body], max_range_m=scan.max_range_m
            ).distance_m[0]
        carried = ranges.copy()
        carried[on_body] = np.maximum(beyond, ranges[on_body])
        return replace(scan, ranges_m=carried)

    def limits(
        self, time_s: float, position: FloatArray, directions_rad: FloatArray
    ) -> SpeedLimits:
        """The limit along each direction of motion from ``position`` at ``time_s``.

        Parameters
        ----------
        time_s : float
            Now, s.
        position : array of shape (2,)
            The robot's centre, m.
        directions_rad : array of shape (n,)
            Directions of motion, world frame, rad.
        """
        position = np.asarray(position, dtype=np.float64)
        directions = np.asarray(directions_rad, dtype=np.float64).reshape(-1)
        places, walk = self.memory.hidden_places(time_s, position, REACH_M)
        offset = places - position
        straight = np.hypot(offset[:, 0], offset[:, 1])
        # Nearer than contact is a contact, not a person hiding.
        keep = straight >= self.contact_m
        places, offset = places[keep], offset[keep]
        # A walker goes round the walls: the longer of the two distances (both lower bounds).
        rho = np.where(
            np.isfinite(walk[keep]), np.maximum(straight[keep], walk[keep]), straight[keep]
        )
        beyond = np.isinf(walk[keep]) & (self.world_map is not None)
        rho = np.where(beyond, np.maximum(rho, REACH_M), rho)
        sector_d = np.full(N_SECTORS, np.inf)
        sector_point = np.full((N_SECTORS, 2), np.nan)
        if len(places):
            width = 2.0 * math.pi / N_SECTORS
            sector = (np.floor(np.arctan2(offset[:, 1], offset[:, 0]) / width) % N_SECTORS).astype(
                np.int64
            )
            order = np.lexsort((rho, sector))
            first = np.unique(sector[order], return_index=True)[1]
            best = order[first]
            sector_d[sector[best]] = rho[best] - self.contact_m
            sector_point[sector[best]] = places[best]
        width = 2.0 * math.pi / N_SECTORS
        along = (np.floor(directions / width) % N_SECTORS).astype(np.int64)
        rows, back = np.unique(along, return_inverse=True)
        window = self._windows[rows]  # (r, cone): the sectors within the cone of each
        # The robot's travel counts by the cosine of the angle to each sector, taken at its
        # nearest edge (the larger cosine, the stricter).
        cosine = self._cosines[None, :]
        per_sector = speed_limit_mps(
            sector_d[window],
            decel_mps2=self.decel_mps2,
            period_s=self.period_s,
            hidden_speed_mps=self.hidden_speed_mps,
            cos_angle=cosine,
        )
        pick = np.argmin(per_sector, axis=1)
        limiting = window[np.arange(len(rows)), pick][back]
        return SpeedLimits(
            limit_mps=per_sector[np.arange(len(rows)), pick][back],
            distance_m=sector_d[limiting],
            point=sector_point[limiting],
        )

    def occluder(self, point: FloatArray, observation: Observation) -> Occluder:
        """What hides ``point`` from the last scan: a wall, a person, a body, the field of
        view's edge, the minimum range or the range."""
        scan = self.memory.scan
        if scan is None:
            return Occluder("unseen", None, "nothing seen yet")
        point = np.asarray(point, dtype=np.float64)
        if bool(scan.seen_free(point)):
            # Seen free by the last scan, and hidden since (unseen space nearby has grown into
            # it over the latency): what hides the nearest unseen place round it.
            ring = np.linspace(0.0, 2.0 * math.pi, 16, endpoint=False)
            for radius in (0.15, 0.3, 0.45, 0.6):
                around = point + radius * np.stack([np.cos(ring), np.sin(ring)], axis=-1)
                unseen = around[~scan.seen_free(around)]
                if len(unseen):
                    near = np.hypot(*(unseen - observation.robot.position).T)
                    point = unseen[int(np.argmin(near))]
                    break
        ray, rho, in_fov = scan.ray_of(point)
        k = int(ray)
        if not bool(in_fov):
            return Occluder("fov", None, "the edge of the field of view")
        if float(rho) < scan.min_range_m:
            return Occluder("min-range", None, f"the sensor's {scan.min_range_m:g} m minimum range")
        end = float(scan.ranges_m[k])
        if end >= scan.max_range_m - 1e-9:
            return Occluder("range", None, f"the sensor's {scan.max_range_m:g} m range")
        angle = float(scan.angles_rad[k])
        hit = scan.origin + end * np.array([math.cos(angle), math.sin(angle)])
        if self.world_map is not None:
            near = self.world_map.nearest(hit)
            if float(near.distance_m[0]) <= 2.0 * CELL_M:
                index = int(near.obstacle[0])
                return Occluder("obstacle", index, f"obstacle {index}")
        best: tuple[float, int] | None = None
        for human in observation.humans:
            gap = float(np.hypot(*(human.position - hit))) - self.human_radius_m
            if gap <= _SEEN_BODY_M and (best is None or gap < best[0]):
                best = (gap, int(human.human_id))
        if best is not None:
            return Occluder("person", best[1], f"person {best[1]}")
        return Occluder("body", None, "a body the tracker does not know yet")

    def explain(
        self,
        limits: SpeedLimits,
        k: int,
        observation: Observation,
        *,
        dropped: int,
        total: int,
    ) -> tuple[str, dict[str, Any]]:
        """The sentence and the record of the limit along direction ``k`` of ``limits``.

        Returns
        -------
        text : str
            "speed held at 0.47 m/s: obstacle 2 hides space 2.4 m ahead within reach (...)".
        record : dict
            ``limit_mps``, ``distance_m``, ``point`` (x, y m), ``occluder`` (kind, id, text),
            ``dropped`` and ``candidates`` (how many candidates were too fast), JSON-ready.
        """
        limit = float(limits.limit_mps[k])
        distance = float(limits.distance_m[k])
        point = limits.point[k]
        robot = observation.robot
        record: dict[str, Any] = {
            "limit_mps": limit if math.isfinite(limit) else None,
            "distance_m": distance if math.isfinite(distance) else None,
            "point": [float(point[0]), float(point[1])] if np.isfinite(point).all() else None,
            "occluder": None,
            "dropped": dropped,
            "candidates": total,
        }
        if not np.isfinite(point).all():
            return "passive safety: nothing hidden within reach", record
        occluder = self.occluder(point, observation)
        record["occluder"] = {"kind": occluder.kind, "id": occluder.ident, "text": occluder.text}
        offset = point - robot.position
        centre = float(np.hypot(offset[0], offset[1]))
        bearing = math.atan2(offset[1], offset[0]) - robot.heading
        bearing = (bearing + math.pi) % (2.0 * math.pi) - math.pi
        where = (
            "ahead"
            if abs(bearing) <= math.pi / 4
            else "behind"
            if abs(bearing) >= 3 * math.pi / 4
            else "to the left"
            if bearing > 0
            else "to the right"
        )
        held = "the robot brakes" if limit < 0.0 else f"speed held at {limit:.2f} m/s"
        hides = (
            "nothing seen yet"
            if occluder.kind == "unseen"
            else f"{occluder.text} hides space {centre:.1f} m {where} within reach"
        )
        text = (
            f"{held}: {hides} (a person stepping out at {self.hidden_speed_mps:g} m/s; "
            f"{dropped} of {total} candidates too fast)"
        )
        return text, record
