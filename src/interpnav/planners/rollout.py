"""Receding-horizon pieces shared by the rollout planners: candidates, robot rollouts, ranking.

A *candidate* is one constant command ``(v, lane)``: drive at ``v`` towards the lane line
``y = lane`` of the start-goal frame. :func:`rollout` predicts where the robot would be under
each candidate for the next few seconds, on the model the planners drive with: the speed moves
from the robot's current speed to ``v`` within the robot's acceleration limit, and the robot
heads for the point of the lane line one look-ahead ahead (the pure-pursuit point of
:mod:`interpnav.planners.pursuit`), never past the goal. :func:`clearances` measures how close
every predicted person comes to every rollout, and :func:`rank_candidates` orders the
candidates by small named scoring terms (:class:`Critic`): safety first
(:class:`SafetyCritic`, the worst clearance counted up to the clearance demanded), then
progress towards the goal (:class:`ProgressCritic`, counted up to the nominal pace), then the
least effort (:class:`EffortCritic`: offset from the start-goal line and change from the
command now followed), then the higher speed.

All positions here are in the start-goal frame (x along the line to the goal, y the lateral
offset), m; times in s. Once the world has a map, the lanes are offsets of the robot's route
(:func:`rollout_route`, world frame) and :class:`ObstacleCritic` ranks the candidates that
:func:`obstacle_check` finds too close to an obstacle after every free one.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Final, NotRequired, Protocol, TypedDict

import numpy as np
import numpy.typing as npt

from interpnav.config import PlannerConfig, RobotConfig, WorldConfig
from interpnav.geometry import Map, Route
from interpnav.planners._obstacle_kernel import first_blocked
from interpnav.planners._rollout_kernel import model_array, rollout_loop, rollout_route_loop
from interpnav.planners.pursuit import GOAL_CREEP_MPS, GOAL_DECEL_MPS2
from interpnav.types import (
    MOVING_SPEED_MPS,
    BoolArray,
    FloatArray,
    IntArray,
    InterpnavError,
    TrainingGrid,
)

__all__ = [
    "CandidateScores",
    "CandidateSet",
    "ContactCritic",
    "Critic",
    "EffortCritic",
    "FasterCritic",
    "KeptLaneCritic",
    "ObstacleCheck",
    "ObstacleCritic",
    "ProgressCritic",
    "RestAtContactCritic",
    "RolloutModel",
    "Rollouts",
    "SafetyCritic",
    "breach_times",
    "clearances",
    "constant_velocity",
    "moving_contact_times",
    "obstacle_check",
    "rank_candidates",
    "rollout",
    "rollout_route",
]

#: The world's goal tolerance by default, m (the episode ends within it; the planners pass
#: their world's).
DEFAULT_GOAL_TOLERANCE_M: Final[float] = WorldConfig().goal_tolerance_m
#: Progress is compared to this resolution, m, so that equal progress ties go to the least
#: effort instead of to a millimetre's difference.
PROGRESS_RESOLUTION_M = 0.01


@dataclass(frozen=True, eq=False)
class CandidateSet:
    """The constant commands a rollout planner chooses from.

    Parameters
    ----------
    speeds_mps : tuple of float
        Candidate speeds, ascending, m/s (0 is a stop; a negative speed drives the lane line
        away from the goal at ``|v|``: a retreat, which a unicycle makes by turning round).
    lanes_m : tuple of float
        Candidate lanes, ascending, lateral offsets from the start-goal line, m.
    """

    speeds_mps: tuple[float, ...]
    lanes_m: tuple[float, ...]

    def __post_init__(self) -> None:
        for name, values in (("speeds_mps", self.speeds_mps), ("lanes_m", self.lanes_m)):
            if not values or list(values) != sorted(set(values)):
                raise InterpnavError(f"candidate {name} must be distinct and ascending: {values}")
            if not all(math.isfinite(v) for v in values):
                raise InterpnavError(f"candidate {name} must be finite: {values}")

    @classmethod
    def of_grid(cls, grid: TrainingGrid) -> CandidateSet:
        """The training grid's commands plus a stop (the oracle's and ``dt-whatif``'s set)."""
        return cls(speeds_mps=tuple(sorted({0.0, *grid.velocities})), lanes_m=tuple(grid.lanes))

    @classmethod
    def fine(
        cls,
        max_speed_mps: float = 1.2,
        max_lane_m: float = 3.0,
        retreat_mps: float | tuple[float, ...] | None = None,
    ) -> CandidateSet:
        """Speeds ``0, 0.2, ..., max_speed`` m/s and lanes ``-max_lane..max_lane`` every 0.5 m.

        The set of the planner issue's row 16 (7 speeds with a stop, 13 half-metre lanes);
        ``retreat_mps`` (one speed or several, m/s) adds each speed ``-retreat_mps`` (every
        lane driven away from the goal).
        """
        n_speeds = round(max_speed_mps / 0.2)
        n_lanes = round(max_lane_m / 0.5)
        if retreat_mps is None:
            retreat: tuple[float, ...] = ()
        else:
            backwards = retreat_mps if isinstance(retreat_mps, tuple) else (retreat_mps,)
            retreat = tuple(sorted(-abs(v) for v in backwards))
        return cls(
            speeds_mps=(*retreat, *(round(0.2 * k, 10) for k in range(n_speeds + 1))),
            lanes_m=tuple(round(0.5 * k, 10) for k in range(-n_lanes, n_lanes + 1)),
        )

    @property
    def commands(self) -> FloatArray:
        """Every ``(v, lane)``, speed-major, shape (n, 2), (m/s, m)."""
        return np.array(
            [(v, lane) for v in self.speeds_mps for lane in self.lanes_m], dtype=np.float64
        )

    @property
    def speed_span_mps(self) -> float:
        """Range of the candidate speeds, m/s (1 when there is one speed)."""
        return (self.speeds_mps[-1] - self.speeds_mps[0]) or 1.0

    @property
    def lane_span_m(self) -> float:
        """Range of the candidate lanes, m (1 when there is one lane)."""
        return (self.lanes_m[-1] - self.lanes_m[0]) or 1.0


class RolloutModel(TypedDict):
    """The keyword arguments of :func:`rollout` but the start and the commands.

    ``steps``, ``dt_s`` (s), ``planner``, ``robot``, ``goal_x_m`` (m), and optionally
    ``heading_rad`` (rad), ``omega_radps`` (rad/s), ``velocity`` (frame, m/s),
    ``goal_tolerance_m`` (m), ``spot_turn_retreat``: as for :func:`rollout`, with its defaults.
    """

    steps: int
    dt_s: float
    planner: PlannerConfig
    robot: RobotConfig
    goal_x_m: float
    heading_rad: NotRequired[float]
    omega_radps: NotRequired[float]
    velocity: NotRequired[FloatArray | None]
    goal_tolerance_m: NotRequired[float]
    spot_turn_retreat: NotRequired[bool]


@dataclass(frozen=True, eq=False)
class Rollouts:
    """Predicted robot motion under every candidate.

    Parameters
    ----------
    positions : array of shape (n, steps, 2)
        Frame positions after each step, m.
    velocities : array of shape (n, steps, 2)
        Frame velocities during each step, m/s.
    dt_s : float
        Step length, s.
    final_speed : array of shape (n,)
        The speed the robot has reached at the end, m/s.
    """

    positions: FloatArray
    velocities: FloatArray
    dt_s: float
    final_speed: FloatArray

    def at(self, time_s: float) -> tuple[FloatArray, FloatArray]:
        """Positions and velocities of every rollout at ``time_s`` (rounded to a step), m, m/s."""
        k = min(max(round(time_s / self.dt_s) - 1, 0), self.positions.shape[1] - 1)
        return self.positions[:, k], self.velocities[:, k]


def _model_arguments(
    start: FloatArray,
    speed_mps: float,
    *,
    steps: int,
    dt_s: float,
    planner: PlannerConfig,
    robot: RobotConfig,
    goal_x_m: float,
    heading_rad: float = 0.0,
    omega_radps: float = 0.0,
    velocity: FloatArray | None = None,
    goal_tolerance_m: float = DEFAULT_GOAL_TOLERANCE_M,
    spot_turn_retreat: bool = False,
) -> tuple[FloatArray, int, FloatArray]:
    """The start state (x, y, heading, omega, speed, vx, vy), steps and model of the loops."""
    if velocity is None:
        velocity = speed_mps * np.array([math.cos(heading_rad), math.sin(heading_rad)])
    start_state = np.array(
        [start[0], start[1], heading_rad, omega_radps, speed_mps, velocity[0], velocity[1]],
        dtype=np.float64,
    )
    model = model_array(
        dt_s,
        planner.lookahead_gain_s,
        planner.lookahead_min_m,
        planner.lookahead_max_m,
        GOAL_DECEL_MPS2,
        GOAL_CREEP_MPS,
        goal_x_m,
        goal_tolerance_m,
        robot.max_accel_mps2,
        robot.max_angular_accel_radps2,
        robot.max_speed_mps,
        robot.max_omega_radps,
        robot.model == "omni",
        spot_turn_retreat,
    )
    return start_state, int(steps), model


def rollout(
    start: FloatArray,
    speed_mps: float,
    commands: FloatArray,
    *,
    steps: int,
    dt_s: float,
    planner: PlannerConfig,
    robot: RobotConfig,
    goal_x_m: float,
    heading_rad: float = 0.0,
    omega_radps: float = 0.0,
    velocity: FloatArray | None = None,
    goal_tolerance_m: float = DEFAULT_GOAL_TOLERANCE_M,
    spot_turn_retreat: bool = False,
) -> Rollouts:
    """Robot motion under each constant command on the robot's own model, start-goal frame.

    Each step does what the planner's lane following and the simulated robot do: the point of
    the lane line one look-ahead ahead (``clamp(gain * speed, min, max)``, never past the
    goal), the pure-pursuit command towards it (unicycle: curvature ``2 y / l^2``; omni:
    straight at it), the speed capped to stop at the goal, and the model's speed, turn-rate
    and acceleration limits (:mod:`interpnav.sim.robot`), for ``n`` candidates at once.

    Parameters
    ----------
    start : array of shape (2,)
        The robot's frame position now, m.
    speed_mps : float
        Its speed now, m/s.
    commands : array of shape (n, 2)
        ``(v, lane)`` of each candidate, (m/s, m).
    steps : int
        Steps to predict.
    dt_s : float
        Step length, s.
    planner : PlannerConfig
        The look-ahead rule.
    robot : RobotConfig
        The model (``unicycle`` or ``omni``) and its limits.
    goal_x_m : float
        Frame x of the goal (on the frame's x axis), m.
    heading_rad, omega_radps : float
        Body heading in the frame (rad) and turn rate (rad/s) now (unicycle).
    velocity : array of shape (2,), optional
        Frame velocity now, m/s (omni; default: ``speed`` along the heading).
    goal_tolerance_m : float
        Within this distance of the goal the robot has arrived and stays, m (the episode ends
        there).
    spot_turn_retreat : bool
        A unicycle's retreat whose look-ahead point is behind it turns on the spot (speed 0,
        the top turn rate towards the point) until the point is ahead, then drives
        (:func:`~interpnav.planners.pursuit.pursue_point` with ``spot_turn_radps``); off: it
        turns round on the pure-pursuit arc at ``|v|``.

    Returns
    -------
    Rollouts
    """
    positions, velocities, final_speed = rollout_loop(
        np.ascontiguousarray(commands, dtype=np.float64),
        *_model_arguments(
            start,
            speed_mps,
            steps=steps,
            dt_s=dt_s,
            planner=planner,
            robot=robot,
            goal_x_m=goal_x_m,
            heading_rad=heading_rad,
            omega_radps=omega_radps,
            velocity=velocity,
            goal_tolerance_m=goal_tolerance_m,
            spot_turn_retreat=spot_turn_retreat,
        ),
    )
    return Rollouts(positions=positions, velocities=velocities, dt_s=dt_s, final_speed=final_speed)


def rollout_route(
    start: FloatArray,
    speed_mps: float,
    commands: FloatArray,
    route: Route,
    goal: FloatArray,
    *,
    steps: int,
    dt_s: float,
    planner: PlannerConfig,
    robot: RobotConfig,
    goal_x_m: float | None = None,
    heading_rad: float = 0.0,
    omega_radps: float = 0.0,
    velocity: FloatArray | None = None,
    goal_tolerance_m: float = DEFAULT_GOAL_TOLERANCE_M,
    spot_turn_retreat: bool = False,
) -> Rollouts:
    """Robot motion under each constant command with lanes as offsets of ``route``, world frame.

    :func:`rollout` with the route for the start-goal line: each step pursues the point at
    lateral offset ``lane`` one look-ahead further along the route (never past its end going
    forward; a retreat one look-ahead back), as :func:`~interpnav.planners.pursuit.follow_lane`
    drives a route.

    Parameters
    ----------
    start : array of shape (2,)
        The robot's world position now, m.
    speed_mps : float
        Its speed now, m/s.
    commands : array of shape (n, 2)
        ``(v, lane)`` of each candidate, (m/s, m; the lane an offset of the route).
    route : Route
        The robot's route.
    goal : array of shape (2,)
        The goal, world frame, m.
    steps, dt_s, planner, robot, heading_rad, omega_radps, velocity, goal_tolerance_m, \
spot_turn_retreat
        As for :func:`rollout`, in the world frame.
    goal_x_m : float or None
        Unused: the route's length stands for it (taken so that one :class:`RolloutModel`
        drives both rollouts).

    Returns
    -------
    Rollouts
        World positions and velocities.
    """
    state, n_steps, model = _model_arguments(
        start,
        speed_mps,
        steps=steps,
        dt_s=dt_s,
        planner=planner,
        robot=robot,
        goal_x_m=route.length_m,
        heading_rad=heading_rad,
        omega_radps=omega_radps,
        velocity=velocity,
        goal_tolerance_m=goal_tolerance_m,
        spot_turn_retreat=spot_turn_retreat,
    )
    positions, velocities, final_speed = rollout_route_loop(
        np.ascontiguousarray(commands, dtype=np.float64),
        state,
        n_steps,
        model,
        route.as_array(),
        np.ascontiguousarray(goal, dtype=np.float64),
    )
    return Rollouts(positions=positions, velocities=velocities, dt_s=dt_s, final_speed=final_speed)


@dataclass(frozen=True, eq=False)
class ObstacleCheck:
    """Which rollouts come too close to the map's obstacles, when first, and to which.

    Parameters
    ----------
    blocked_s : array of shape (n,)
        Time of each rollout's first step closer than the clearance kept, s (inf: never).
    obstacle : int array of shape (n,)
        The obstacle nearest at that step (-1: never blocked).
    distance_m : array of shape (n,)
        That step's distance to it, m (inf: never blocked).
    required_m : float
        The clearance the rollouts had to keep, m.
    """

    blocked_s: FloatArray
    obstacle: IntArray
    distance_m: FloatArray
    required_m: float

    @property
    def blocked(self) -> npt.NDArray[np.bool_]:
        """Rollouts that come too close, shape (n,)."""
        return np.asarray(np.isfinite(self.blocked_s))

    def reason(self, candidate: int) -> str:
        """Why ``candidate`` is blocked, in words ("blocked: obstacle 2 at 3.1 s"), "" if not."""
        if not math.isfinite(float(self.blocked_s[candidate])):
            return ""
        return (
            f"blocked: obstacle {int(self.obstacle[candidate])} at "
            f"{float(self.blocked_s[candidate]):.1f} s "
            f"({float(self.distance_m[candidate]):.2f} m < {self.required_m:.2f} m)"
        )


def obstacle_check(
    world_positions: FloatArray,
    obstacles: Map,
    *,
    now_m: float,
    required_m: float,
    dt_s: float,
) -> ObstacleCheck:
    """The rollouts that come closer to an obstacle than ``min(required_m, now_m)``.

    Exact distances to the map's edges in a compiled loop
    (:func:`~interpnav.planners._obstacle_kernel.first_blocked`, the map's own distance rule),
    not a precomputed distance grid: an exact distance needs no resolution to choose against a
    0.1 m wall and no slack to make an interpolated grid safe, and the maps have tens of
    edges, so 189 candidates x 40 steps x 30 edges cost well under a millisecond with each
    rollout's check ending at its first blocked step (numpy's
    :meth:`~interpnav.geometry.Map.nearest` over every step took 6 ms on ``hall``, three
    quarters of a ``dt-rh`` decision).

    Parameters
    ----------
    world_positions : array of shape (n, steps, 2)
        The rollouts, world frame, m.
    obstacles : Map
        The map.
    now_m : float
        The robot's distance to the nearest obstacle now, m: a robot already closer than
        ``required_m`` must not come closer still (so that it can leave where it is).
    required_m : float
        The clearance to keep, m (robot radius plus margin).
    dt_s : float
        The rollouts' step, s.

    Returns
    -------
    ObstacleCheck
    """
    # A hair below the robot's own distance, so that a rollout that stands still is not blocked.
    limit = min(required_m, now_m - 1e-9)
    edge_start, edge_end, edge_obstacle = obstacles.edges
    step, obstacle, distance_m = first_blocked(
        np.ascontiguousarray(world_positions, dtype=np.float64),
        np.ascontiguousarray(edge_start),
        np.ascontiguousarray(edge_end),
        np.ascontiguousarray(edge_obstacle),
        len(obstacles),
        limit,
    )
    blocked_s = np.where(step >= 0, (step + 1) * dt_s, np.inf)
    return ObstacleCheck(
        blocked_s=np.asarray(blocked_s, dtype=np.float64),
        obstacle=np.asarray(obstacle, dtype=np.int64),
        distance_m=np.asarray(distance_m, dtype=np.float64),
        required_m=limit,
    )


def breach_times(rollouts: Rollouts, people: FloatArray, required_m: float) -> FloatArray:
    """When each rollout first comes closer than ``required_m`` to anyone, s (inf: never).

    Parameters
    ----------
    rollouts : Rollouts
        ``n`` robot rollouts of ``steps`` steps.
    people : array of shape (steps, h, 2)
        Predicted frame positions, m (NaN: not there).
    required_m : float
        The clearance demanded, m.

    Returns
    -------
    array of shape (n,)
        Time of the first step inside ``required_m``, s.
    """
    return _first_time_s(_inside_anyone(rollouts, people, required_m), rollouts.dt_s)


def _inside_anyone(rollouts: Rollouts, people: FloatArray, distance_m: float) -> BoolArray:
    """At which steps each rollout is closer than ``distance_m`` to anyone, shape (n, steps)."""
    if people.shape[1] == 0:
        return np.zeros(rollouts.positions.shape[:2], dtype=np.bool_)
    offset = rollouts.positions[:, :, None, :] - people[None, :, :, :]
    with np.errstate(invalid="ignore"):
        inside = (offset[..., 0] ** 2 + offset[..., 1] ** 2) < distance_m**2
    return np.asarray(np.any(inside, axis=2), dtype=np.bool_)


def _first_time_s(mask: BoolArray, dt_s: float) -> FloatArray:
    """Time of each row's first true step of ``mask`` (n, steps), s (inf: none)."""
    first = np.where(np.any(mask, axis=1), np.argmax(mask, axis=1) + 1, 0)
    return np.where(first > 0, first * dt_s, np.inf)


def moving_contact_times(
    rollouts: Rollouts,
    people: FloatArray,
    contact_m: float,
    within_s: float | FloatArray = math.inf,
) -> FloatArray:
    """When each rollout first touches anyone while still moving, s (inf: never).

    A step counts when the robot is within ``contact_m`` of a predicted person and its
    rollout speed is above :data:`~interpnav.types.MOVING_SPEED_MPS`: a contact predicted
    once the robot is at rest is the walker's, which no command of the robot can prevent
    (passive safety, Bouraine, Fraichard and Salhi 2012), so it does not count; nor does one
    later than ``within_s``, which a later decision can still brake for.

    Parameters
    ----------
    rollouts : Rollouts
        ``n`` robot rollouts of ``steps`` steps.
    people : array of shape (steps, h, 2)
        Predicted frame positions, m (NaN: not there).
    contact_m : float
        Centre distance of contact (robot radius plus a person's), m.
    within_s : float or array of shape (n,)
        Only contacts up to this time ahead count, s (one for all rollouts, or one each).

    Returns
    -------
    array of shape (n,)
        Time of the first such step, s.
    """
    n = rollouts.positions.shape[0]
    speed = np.hypot(rollouts.velocities[..., 0], rollouts.velocities[..., 1])
    # Steps, not times, so that a window of k steps holds k steps whatever the rounding.
    last_step = np.broadcast_to(np.asarray(within_s, dtype=np.float64), (n,)) / rollouts.dt_s
    steps = np.arange(1, speed.shape[1] + 1)
    in_window = steps[None, :] <= last_step[:, None] + 1e-9
    touching = _inside_anyone(rollouts, people, contact_m) & (speed > MOVING_SPEED_MPS) & in_window
    return _first_time_s(touching, rollouts.dt_s)


def clearances(rollouts: Rollouts, people: FloatArray) -> FloatArray:
    """The closest each predicted person comes to each rollout, m.

    Parameters
    ----------
    rollouts : Rollouts
        ``n`` robot rollouts of ``steps`` steps.
    people : array of shape (steps, h, 2)
        Predicted frame positions of ``h`` people at the same steps, m; NaN where a person is
        not there (gone, or not predicted that far).

    Returns
    -------
    array of shape (n, h)
        Minimum centre distance over the horizon, m (inf for a person never there).
    """
    if people.shape[1] == 0:
        return np.full((rollouts.positions.shape[0], 0), np.inf)
    offset = rollouts.positions[:, :, None, :] - people[None, :, :, :]
    with np.errstate(invalid="ignore"):
        distance = np.hypot(offset[..., 0], offset[..., 1])
    distance = np.where(np.isnan(distance), np.inf, distance)
    return np.asarray(distance.min(axis=1), dtype=np.float64)


def constant_velocity(
    positions: FloatArray, velocities: FloatArray, times_s: FloatArray
) -> FloatArray:
    """People extrapolated at constant velocity, shape (len(times), h, 2), m.

    Parameters
    ----------
    positions, velocities : arrays of shape (h, 2)
        Frame positions (m) and velocities (m/s) now.
    times_s : array of shape (steps,)
        Times ahead, s.
    """
    return np.asarray(
        positions[None, :, :] + times_s[:, None, None] * velocities[None, :, :], dtype=np.float64
    )


@dataclass(frozen=True, eq=False)
class CandidateScores:
    """What the rollouts say about every candidate, as the critics read it.

    Parameters
    ----------
    commands : array of shape (n, 2)
        ``(v, lane)`` candidates, (m/s, m).
    worst_clearance_m : array of shape (n,)
        Each candidate's closest predicted approach to anyone, m.
    progress_m : array of shape (n,)
        Each candidate's predicted progress towards the goal over the horizon, m.
    contact_s : array of shape (n,) or None
        When each candidate first comes within contact of anyone, s (inf: never); None when
        no critic asks.
    blocked_s : array of shape (n,) or None
        When each candidate's rollout first comes too close to an obstacle, s (inf: never);
        None in open space.
    moving_contact_s : array of shape (n,) or None
        When each candidate first touches anyone while still moving
        (:func:`moving_contact_times`), s (inf: never); None when no critic asks.
    """

    commands: FloatArray
    worst_clearance_m: FloatArray
    progress_m: FloatArray
    contact_s: FloatArray | None = None
    blocked_s: FloatArray | None = None
    moving_contact_s: FloatArray | None = None


class Critic(Protocol):
    """One scoring term of the choice: a sort key per candidate, smaller first.

    :func:`rank_candidates` orders the candidates lexicographically by the critics' keys, the
    first critic deciding first (as Nav2's MPPI critics or PythonRobotics' DWA cost functions
    are small named pieces, except that here they rank instead of adding up).
    """

    @property
    def name(self) -> str:
        """What the term judges, one word."""
        ...

    def key(self, scores: CandidateScores) -> FloatArray:
        """The key of every candidate, shape (n,); smaller ranks first."""
        ...


@dataclass(frozen=True)
class ContactCritic:
    """A candidate predicted to touch someone later beats one that touches sooner."""

    name: str = "contact"

    def key(self, scores: CandidateScores) -> FloatArray:
        """Minus the time of the first predicted contact, s (-inf: none)."""
        if scores.contact_s is None:
            raise InterpnavError("the contact critic needs each candidate's contact time")
        return -np.asarray(scores.contact_s, dtype=np.float64)


@dataclass(frozen=True)
class RestAtContactCritic:
    """A candidate at rest at every predicted contact beats one that is still moving at one.

    Of two that touch someone while moving, the later touch ranks first; those at rest at
    every contact (or touching nobody) tie here and the clearance decides among them.
    """

    name: str = "rest-at-contact"

    def key(self, scores: CandidateScores) -> FloatArray:
        """Minus the time of the first contact predicted while moving, s (-inf: none)."""
        if scores.moving_contact_s is None:
            raise InterpnavError("the rest-at-contact critic needs each candidate's contact time")
        return -np.asarray(scores.moving_contact_s, dtype=np.float64)


@dataclass(frozen=True)
class ObstacleCritic:
    """Candidates blocked by an obstacle rank after every free one, the later blocked first.

    The planners take a blocked candidate only when every candidate is blocked (then the
    one that keeps its clearance longest); :func:`obstacle_check` says which are.
    """

    name: str = "obstacle"

    def key(self, scores: CandidateScores) -> FloatArray:
        """Minus the time of the first step too close to an obstacle, s (-inf: none)."""
        if scores.blocked_s is None:
            raise InterpnavError("the obstacle critic needs each candidate's blocked time")
        return -np.asarray(scores.blocked_s, dtype=np.float64)


@dataclass(frozen=True)
class SafetyCritic:
    """The worst clearance, counted up to the clearance demanded (more is no safer), m."""

    required_clearance_m: float
    name: str = "safety"

    def key(self, scores: CandidateScores) -> FloatArray:
        """Minus the capped worst clearance, to a nanometre, m."""
        safety = np.minimum(scores.worst_clearance_m, self.required_clearance_m)
        return np.asarray(-np.round(safety, 9), dtype=np.float64)


@dataclass(frozen=True)
class KeptLaneCritic:
    """Of equally safe candidates, the forward one whose lane is nearest the lane kept, m.

    Near a bend of a narrow passage the lane kept is the one by the bend's outer wall
    (``bend_outside_passage_m``): the people coming round a blind corner the other way cut its
    inside. It ranks after safety, so it never trades clearance for the side, and before
    progress, which a lane change always costs at the same speed. It keeps the side while
    driving on: a stop or a retreat ranks after every forward candidate here (else a stop in
    the lane kept would beat driving on in another).
    """

    kept_lane_m: float
    name: str = "kept lane"

    def key(self, scores: CandidateScores) -> FloatArray:
        """The lane's distance from the lane kept, to a nanometre, m (inf: not forward)."""
        speed, lane = scores.commands[:, 0], scores.commands[:, 1]
        distance = np.round(np.abs(lane - self.kept_lane_m), 9)
        return np.asarray(np.where(speed > 0.0, distance, np.inf), dtype=np.float64)


@dataclass(frozen=True)
class ProgressCritic:
    """Progress towards the goal, counted up to the nominal pace over the horizon."""

    cap_m: float
    name: str = "progress"

    def key(self, scores: CandidateScores) -> FloatArray:
        """Minus the capped progress in :data:`PROGRESS_RESOLUTION_M` steps."""
        capped = np.minimum(scores.progress_m, self.cap_m)
        return np.asarray(-np.round(capped / PROGRESS_RESOLUTION_M), dtype=np.float64)


@dataclass(frozen=True)
class EffortCritic:
    """The least effort: the sum of its terms, each normalized by the candidates' spans.

    ``|lane| / lane_span`` (the offset from the start-goal line), ``|v - v_now| / v_span`` and
    ``|lane - lane_now| / lane_span`` (the change from the command now followed) and, with
    ``nominal_speed_mps``, ``|v - v_nominal| / v_span`` (the pull to the nominal speed).

    Parameters
    ----------
    current : tuple of (float, float)
        The command now followed, (m/s, m).
    speed_span_mps, lane_span_m : float
        The candidates' speed and lane ranges (:class:`CandidateSet`), m/s, m.
    nominal_speed_mps : float or None
        Also count the speed's distance from this one, m/s; None: not.
    """

    current: tuple[float, float]
    speed_span_mps: float
    lane_span_m: float
    nominal_speed_mps: float | None = None
    name: str = "effort"

    def key(self, scores: CandidateScores) -> FloatArray:
        """The effort, to 1e-9."""
        speed, lane = scores.commands[:, 0], scores.commands[:, 1]
        effort = (
            np.abs(lane) / self.lane_span_m
            + np.abs(speed - self.current[0]) / self.speed_span_mps
            + np.abs(lane - self.current[1]) / self.lane_span_m
        )
        if self.nominal_speed_mps is not None:
            effort = effort + np.abs(speed - self.nominal_speed_mps) / self.speed_span_mps
        return np.asarray(np.round(effort, 9), dtype=np.float64)


@dataclass(frozen=True)
class FasterCritic:
    """The last word: of otherwise equal candidates, the faster."""

    name: str = "faster"

    def key(self, scores: CandidateScores) -> FloatArray:
        """Minus the speed, m/s."""
        return np.asarray(-scores.commands[:, 0], dtype=np.float64)


def rank_candidates(scores: CandidateScores, critics: Sequence[Critic]) -> IntArray:
    """Candidate indices, best first: lexicographic in the critics' keys, the first deciding.

    Parameters
    ----------
    scores : CandidateScores
        The candidates and what their rollouts predict.
    critics : sequence of Critic
        The scoring terms, the most important first; :class:`FasterCritic` is the last
        word after them.

    Returns
    -------
    int array of shape (n,)
    """
    keys = [critic.key(scores) for critic in (*critics, FasterCritic())]
    # np.lexsort sorts by its last key first.
    return np.lexsort(tuple(reversed(keys))).astype(np.int64)
