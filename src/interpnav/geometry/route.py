"""Global routes: the shortest path around inflated obstacles, and coordinates along a route.

:func:`plan_route` finds the shortest path from a start to a goal that keeps a body of radius
``r`` (plus a margin) clear of every obstacle: the obstacles are inflated by ``r + margin``
(shapely's buffer, merged with ``union_all``), and the shortest path among the inflated
polygons is searched on their visibility graph (networkx's Dijkstra).

Why a visibility graph and not a grid: among polygonal obstacles the shortest path is a
polyline whose inner vertices are obstacle vertices, and the visibility graph (start, goal and
every vertex, joined wherever the straight segment stays out of the obstacles) contains it, so
the search is exact -- no cell size, no staircase paths to smooth, no resolution to choose
against a 0.9 m doorway. Indoor maps have few vertices (a corridor's walls, a doorway's jambs,
a hall's pillars: tens to a couple of hundred), so the graph is small, and the route is
computed once per episode. A grid would pay for free space the route never uses and still
need smoothing to give straight lines.

A disc's inflation has round corners; the buffer approximates each quarter circle with
``_QUARTER_SEGMENTS`` chords whose vertices lie on a circle slightly larger than the inflation
(``1 / cos(pi / (4 * _QUARTER_SEGMENTS))``), so that the chords, too, keep the full clearance.

:class:`Route` is a polyline from start to goal with a lane-frame-like coordinate system along
it: arc length ``s`` and the signed lateral ``offset`` (positive to the left of the direction of
travel), as :class:`~interpnav.types.LaneFrame` measures the ``lane`` attribute from the
start-goal line today. A two-point route gives exactly (bit for bit) the frame's coordinates,
so the open-space route is today's line.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import networkx as nx
import numpy as np
import shapely
from numpy.typing import ArrayLike

from interpnav.geometry.map import Map, _as_points
from interpnav.types import FloatArray, IntArray, InterpnavError, LaneFrame

__all__ = ["Route", "RouteError", "plan_route"]

#: Chords per quarter circle of an inflated corner.
_QUARTER_SEGMENTS = 3
#: Chord vertices sit on a circle this much larger than the inflation, so chords keep it.
_CHORD_FACTOR = 1.0 / math.cos(math.pi / (4 * _QUARTER_SEGMENTS))
#: A start or goal this close (relative) to the inflated boundary is kept out of it.
_INSIDE_GUARD = 1e-9
#: Consecutive route vertices closer than this are one vertex, m.
_SAME_POINT_M = 1e-12


class RouteError(InterpnavError):
    """No route: the start or goal is inside an obstacle, or the obstacles close the way."""


@dataclass(frozen=True, eq=False)
class Route:
    """A polyline route from start to goal, with arc-length and lateral-offset coordinates.

    Before its first vertex and after its last the route extends along its first and last
    segments, so every point has coordinates and a two-point route is the infinite start-goal
    line of :class:`~interpnav.types.LaneFrame`.

    Parameters
    ----------
    waypoints : array-like of shape (k, 2)
        The vertices from start to goal, k >= 2, world frame, m (consecutive repeats are
        dropped).

    Raises
    ------
    InterpnavError
        Fewer than two distinct vertices, or a non-finite one.
    """

    waypoints: FloatArray
    _cos: FloatArray = field(init=False, repr=False)
    _sin: FloatArray = field(init=False, repr=False)
    _length: FloatArray = field(init=False, repr=False)
    cumulative_m: FloatArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        points = _as_points(self.waypoints, "route waypoints")
        if not np.all(np.isfinite(points)):
            raise InterpnavError(f"route waypoints must be finite, got {points.tolist()}")
        step = np.hypot(*np.diff(points, axis=0).T) if len(points) > 1 else np.zeros(0)
        keep = np.concatenate([[True], step > _SAME_POINT_M])
        points = points[keep]
        if len(points) < 2:
            raise InterpnavError("a route needs two distinct waypoints")
        delta = np.diff(points, axis=0)
        # math.cos/sin of math.atan2, as LaneFrame computes them, so that a two-point route
        # reproduces the frame's coordinates bit for bit.
        angle = [math.atan2(float(dy), float(dx)) for dx, dy in delta]
        object.__setattr__(self, "waypoints", points)
        object.__setattr__(self, "_cos", np.array([math.cos(a) for a in angle]))
        object.__setattr__(self, "_sin", np.array([math.sin(a) for a in angle]))
        length = np.hypot(delta[:, 0], delta[:, 1])
        object.__setattr__(self, "_length", length)
        object.__setattr__(self, "cumulative_m", np.concatenate([[0.0], np.cumsum(length)]))

    @property
    def length_m(self) -> float:
        """Length of the route from start to goal, m."""
        return float(self.cumulative_m[-1])

    @property
    def headings_rad(self) -> FloatArray:
        """Direction of each segment, shape (k - 1,), rad from the world x axis."""
        return np.arctan2(self._sin, self._cos)

    def project(self, points: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Arc length and lateral offset of points relative to the route.

        Each point is referred to its nearest point of the route (the first segment on a
        tie); the offset is the distance to it, positive to the left of the direction of
        travel.

        Parameters
        ----------
        points : array-like of shape (n, 2) or (2,)
            World points, m.

        Returns
        -------
        s_m : array of shape (n,)
            Arc length of the nearest route point, m (negative before the start, beyond
            :attr:`length_m` past the goal).
        offset_m : array of shape (n,)
            Signed lateral offset, m.
        """
        p = _as_points(points, "points")
        start = self.waypoints[:-1]
        shifted_x = p[:, None, 0] - start[:, 0]
        shifted_y = p[:, None, 1] - start[:, 1]
        c, s = self._cos, self._sin
        along = c * shifted_x + s * shifted_y  # (n, k - 1)
        across = -s * shifted_x + c * shifted_y
        low = np.full(len(c), 0.0)
        high = self._length.copy()
        low[0] = -np.inf
        high[-1] = np.inf
        clamped = np.clip(along, low, high)
        distance2 = (along - clamped) ** 2 + across**2
        best = np.argmin(distance2, axis=1)
        rows = np.arange(len(p))
        beside = along[rows, best] == clamped[rows, best]
        lateral = across[rows, best]
        offset = np.where(beside, lateral, np.copysign(np.sqrt(distance2[rows, best]), lateral))
        arc = self.cumulative_m[best] + clamped[rows, best]
        return np.asarray(arc, dtype=np.float64), np.asarray(offset, dtype=np.float64)

    def lateral_offset_m(self, points: ArrayLike) -> FloatArray:
        """Signed lateral offset of points from the route, shape (n,), m (left positive)."""
        return self.project(points)[1]

    def _segment(self, s_m: FloatArray) -> IntArray:
        index = np.searchsorted(self.cumulative_m, s_m, side="right") - 1
        return np.clip(index, 0, len(self._length) - 1).astype(np.int64)

    def point_at(self, s_m: ArrayLike, offset_m: ArrayLike = 0.0) -> FloatArray:
        """The world point at arc length ``s`` and lateral offset ``offset``.

        Parameters
        ----------
        s_m : float or array-like of shape (n,)
            Arc length along the route, m (beyond either end the end segments extend).
        offset_m : float or array-like of shape (n,)
            Lateral offset, m, positive to the left of the segment that holds ``s``.

        Returns
        -------
        array of shape (n, 2)
            World points, m. On the inside of a bend, a large offset at an ``s`` near the
            bend maps to a point whose own :meth:`project` may choose the other segment.
        """
        arc, lateral = np.broadcast_arrays(
            np.atleast_1d(np.asarray(s_m, dtype=np.float64)),
            np.atleast_1d(np.asarray(offset_m, dtype=np.float64)),
        )
        i = self._segment(arc)
        local = arc - self.cumulative_m[i]
        c, s = self._cos[i], self._sin[i]
        origin = self.waypoints[i]
        return np.stack(
            [c * local - s * lateral + origin[:, 0], s * local + c * lateral + origin[:, 1]],
            axis=-1,
        )

    @property
    def is_straight(self) -> bool:
        """A single segment: the start-goal line of :class:`~interpnav.types.LaneFrame`."""
        return len(self.waypoints) == 2

    def segment_frame(self, s_m: float) -> LaneFrame:
        """The lane frame of the segment that holds arc length ``s_m`` (m).

        Its x axis runs along that segment from the segment's first vertex, so that a point
        beside the segment has frame coordinates ``(s - s_segment, offset)``: the frame in
        which the ``lane`` attribute of a robot at ``s_m`` is its lateral offset from the route.
        """
        i = int(self._segment(np.array([float(s_m)]))[0])
        angle = math.atan2(float(self._sin[i]), float(self._cos[i]))
        return LaneFrame(origin=self.waypoints[i].copy(), angle=angle)

    def as_array(self) -> FloatArray:
        """The route as the compiled rollouts read it, shape (k - 1, 6): each segment's start
        x, y (m), direction cos, sin, length (m) and the arc length at its start (m)."""
        return np.ascontiguousarray(
            np.column_stack(
                [self.waypoints[:-1], self._cos, self._sin, self._length, self.cumulative_m[:-1]]
            ),
            dtype=np.float64,
        )

    def turn_rad(self, from_m: float, to_m: float) -> float:
        """How much the route turns between two arc lengths, rad (left positive).

        The sum of the heading changes at the waypoints whose arc length lies in
        ``[from_m, to_m]``, each wrapped to ``[-pi, pi)``; 0 for a straight route.
        """
        inner = self.cumulative_m[1:-1]
        change = np.diff(self.headings_rad)
        change = (change + math.pi) % (2.0 * math.pi) - math.pi
        within = (inner >= from_m) & (inner <= to_m)
        return float(change[within].sum())

    def heading_at(self, s_m: ArrayLike) -> FloatArray:
        """Direction of the route at arc length ``s``, shape (n,), rad from the world x axis."""
        arc = np.atleast_1d(np.asarray(s_m, dtype=np.float64))
        return np.asarray(self.headings_rad[self._segment(arc)], dtype=np.float64)


def _corners(geometry: shapely.Geometry) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The convex corners of a (multi)polygon's obstacles, with their ring neighbours.

    Only a corner where the obstacle bulges into free space can be an inner vertex of a
    shortest path (a path pulled taut never bends round a dent), so the others are dropped.

    Returns
    -------
    vertex, before, after : arrays of shape (v, 2)
        Each convex corner and the vertices before and after it on its ring, m.
    """
    found: list[tuple[FloatArray, FloatArray, FloatArray]] = []
    for part in shapely.get_parts(geometry):
        rings = [part.exterior, *part.interiors]
        for number, ring in enumerate(rings):
            vertex = shapely.get_coordinates(ring)[:-1]
            x, y = vertex[:, 0], vertex[:, 1]
            counter_clockwise = float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y)) > 0
            # Walk every ring with the obstacle on the left: exteriors counter-clockwise,
            # holes (free space enclosed by obstacles) clockwise.
            if counter_clockwise != (number == 0):
                vertex = vertex[::-1]
            before, after = np.roll(vertex, 1, axis=0), np.roll(vertex, -1, axis=0)
            incoming, outgoing = vertex - before, after - vertex
            left_turn = incoming[:, 0] * outgoing[:, 1] - incoming[:, 1] * outgoing[:, 0] > 0.0
            found.append((vertex[left_turn], before[left_turn], after[left_turn]))
    if not found:
        return np.zeros((0, 2)), np.zeros((0, 2)), np.zeros((0, 2))
    vertex, before, after = (np.concatenate(parts) for parts in zip(*found, strict=True))
    return vertex, before, after


def _tangent(
    at: FloatArray, before: FloatArray, after: FloatArray, toward: FloatArray
) -> FloatArray:
    """Whether the line from each corner ``at`` toward ``toward`` leaves both its ring
    neighbours on one side: only such a line can continue a shortest path round the corner."""
    direction = toward - at
    side_before = direction[:, 0] * (before - at)[:, 1] - direction[:, 1] * (before - at)[:, 0]
    side_after = direction[:, 0] * (after - at)[:, 1] - direction[:, 1] * (after - at)[:, 0]
    return np.asarray(side_before * side_after >= 0.0)


def plan_route(
    obstacles: Map,
    start: ArrayLike,
    goal: ArrayLike,
    *,
    radius_m: float,
    margin_m: float = 0.0,
) -> Route:
    """The shortest route from ``start`` to ``goal`` keeping a disc clear of the obstacles.

    Parameters
    ----------
    obstacles : Map
        The obstacles.
    start, goal : array-like of shape (2,)
        Where the route begins and ends, world frame, m; they are its first and last
        waypoints exactly.
    radius_m : float
        The body's radius, m (>= 0).
    margin_m : float
        Extra clearance beyond the radius, m (>= 0). Where the start or goal is closer to an
        obstacle than ``radius_m + margin_m``, the inflation shrinks to what they allow (a body
        must be able to leave where it stands): to ``cos(pi / 12)`` (0.966) times the nearer
        one's clearance, which is below ``radius_m`` only for a start or goal closer than
        ``1.035 radius_m`` to an obstacle.

    Returns
    -------
    Route
        ``[start, goal]`` exactly when the straight segment is clear (always on an empty
        map); else the shortest polyline around the inflated obstacles (the shortest for
        their polygonal buffer: at most a few percent longer round a corner than round the
        exact disc), whose every point keeps at least the (possibly shrunk) inflation from
        every obstacle.

    Raises
    ------
    RouteError
        The start or goal is within ``radius_m`` of an obstacle, or no route exists.
    """
    p_start = _as_points(start, "start")
    p_goal = _as_points(goal, "goal")
    if len(p_start) != 1 or len(p_goal) != 1:
        raise InterpnavError("start and goal must be single points (x, y)")
    if not (np.all(np.isfinite(p_start)) and np.all(np.isfinite(p_goal))):
        raise InterpnavError(
            f"start and goal must be finite, got {p_start[0].tolist()} and {p_goal[0].tolist()}"
        )
    for name, value in (("radius_m", radius_m), ("margin_m", margin_m)):
        if not (math.isfinite(value) and value >= 0):
            raise InterpnavError(f"{name} must be a non-negative number, got {value}")
    if obstacles.is_empty:
        return Route(np.concatenate([p_start, p_goal]))

    ends = np.concatenate([p_start, p_goal])
    near = obstacles.nearest(ends)
    for which, name in enumerate(("start", "goal")):
        distance_m = float(near.signed_distance_m[which])
        if distance_m < radius_m:
            where = (
                f"inside obstacle {int(near.obstacle[which])}"
                if distance_m < 0
                else f"within {radius_m:g} m of obstacle {int(near.obstacle[which])} "
                f"({distance_m:.3g} m from it)"
            )
            raise RouteError(f"the route's {name} {ends[which].tolist()} is {where}")
    inflation_m = radius_m + margin_m
    buffer_m = min(
        inflation_m * _CHORD_FACTOR, (1.0 - _INSIDE_GUARD) * float(near.signed_distance_m.min())
    )
    if buffer_m > 0.0:
        parts = [shape.buffer(buffer_m, quad_segs=_QUARTER_SEGMENTS) for shape in obstacles.shapes]
    else:
        parts = list(obstacles.shapes)
    blocked = shapely.union_all(parts)
    shapely.prepare(blocked)

    direct = shapely.linestrings(ends)
    if shapely.relate_pattern(direct, blocked, "F********"):
        return Route(ends)

    corner, before, after = _corners(blocked)
    nodes = np.concatenate([ends, corner])
    first, second = np.triu_indices(len(nodes), k=1)
    # The reduced visibility graph: an edge at a corner must be tangent there (the start and
    # goal, nodes 0 and 1, are no corners and take any edge). It keeps every shortest path and
    # leaves a fraction of the pairs to the exact, slower shapely test.
    ring_before = np.concatenate([ends, before])
    ring_after = np.concatenate([ends, after])
    tangent = np.ones(len(first), dtype=bool)
    at_first, at_second = first >= 2, second >= 2
    tangent[at_first] &= _tangent(
        nodes[first[at_first]],
        ring_before[first[at_first]],
        ring_after[first[at_first]],
        nodes[second[at_first]],
    )
    tangent[at_second] &= _tangent(
        nodes[second[at_second]],
        ring_before[second[at_second]],
        ring_after[second[at_second]],
        nodes[first[at_second]],
    )
    first, second = first[tangent], second[tangent]
    segments = shapely.linestrings(np.stack([nodes[first], nodes[second]], axis=1))
    # Interior of the segment disjoint from the interior of the inflated obstacles: it may run
    # along their boundary or touch it, as a shortest path does.
    clear = shapely.relate_pattern(segments, blocked, "F********")
    graph = nx.Graph()
    graph.add_nodes_from(range(len(nodes)))
    lengths = np.hypot(*(nodes[second] - nodes[first]).T)
    graph.add_weighted_edges_from(
        zip(first[clear].tolist(), second[clear].tolist(), lengths[clear].tolist(), strict=True)
    )
    try:
        path = nx.dijkstra_path(graph, 0, 1)
    except nx.NetworkXNoPath:
        raise RouteError(
            f"no route from {ends[0].tolist()} to {ends[1].tolist()} around the obstacles "
            f"inflated by {buffer_m / _CHORD_FACTOR:.3g} m"
        ) from None
    return Route(nodes[path])
