"""Receding-horizon pieces shared by the rollout planners: candidates, robot rollouts, ranking.

A *candidate* is one constant command ``(v, lane)``: drive at ``v`` towards the lane line
``y = lane`` of the start-goal frame. :func:`rollout` predicts where the robot would be under
each candidate for the next few seconds, on the model the planners drive with: the speed moves
from the robot's current speed to ``v`` within the robot's acceleration limit, and the robot
heads for the point of the lane line one look-ahead ahead (the pure-pursuit point of
:mod:`interpnav.planners.pursuit`), never past the goal. :func:`clearances` measures how close
every predicted person comes to every rollout, and :func:`rank_candidates` orders the
candidates: safety first (the worst clearance, counted up to the clearance demanded), then
progress towards the goal (counted up to the nominal pace), then the least effort (offset from
the start-goal line and change from the command now followed).

All positions here are in the start-goal frame (x along the line to the goal, y the lateral
offset), m; times in s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NotRequired, TypedDict, Unpack

import numpy as np

from interpnav.config import PlannerConfig, RobotConfig
from interpnav.planners._rollout_kernel import contingency_loop, model_array, rollout_loop
from interpnav.planners.pursuit import GOAL_CREEP_MPS, GOAL_DECEL_MPS2
from interpnav.types import FloatArray, IntArray, InterpnavError, TrainingGrid

__all__ = [
    "CandidateSet",
    "RolloutModel",
    "Rollouts",
    "breach_times",
    "clearances",
    "constant_velocity",
    "contingency_clearances",
    "rank_candidates",
    "rollout",
]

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
    """The keyword arguments :func:`rollout` and :func:`contingency_clearances` share.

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
    goal_tolerance_m: float = 0.2,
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
    goal_tolerance_m: float = 0.2,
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


def contingency_clearances(
    start: FloatArray,
    speed_mps: float,
    commands: FloatArray,
    follow_ups: FloatArray,
    people: FloatArray,
    *,
    switch_s: float,
    enough_m: float,
    growth_mps: float = 0.0,
    **model: Unpack[RolloutModel],
) -> tuple[FloatArray, IntArray, FloatArray]:
    """How clear each command stays if the robot may change command once, after ``switch_s``.

    Each command is rolled out as :func:`rollout` does for ``switch_s``; from where that puts
    the robot (pose, speed, turn rate), each of ``follow_ups`` is rolled out for the rest of
    the ``steps``. A command's *contingency clearance* is the largest, over its follow-ups, of
    the worst clearance to anyone over both segments: what a planner that re-plans can still
    keep, where :func:`clearances` asks what holding one command for the whole horizon keeps.

    Parameters
    ----------
    start, speed_mps, commands
        As for :func:`rollout`.
    **model
        The rest of :func:`rollout`'s arguments (:class:`RolloutModel`): ``steps``, ``dt_s``,
        ``planner``, ``robot``, ``goal_x_m``, and optionally ``heading_rad``, ``omega_radps``,
        ``velocity``, ``goal_tolerance_m``, ``spot_turn_retreat``.
    follow_ups : array of shape (m, 2)
        ``(v, lane)`` of the commands the robot may switch to, (m/s, m).
    people : array of shape (steps, h, 2)
        Predicted frame positions, m (NaN: not there).
    switch_s : float
        When the robot switches, s (rounded to a step).
    enough_m : float
        A clearance beyond which more is no safer, m: the search among follow-ups stops at the
        first that reaches it.
    growth_mps : float
        As for :func:`clearances`.

    Raises
    ------
    InterpnavError
        For ``people`` that are not one row of positions per step.

    Returns
    -------
    worst_m : array of shape (n,)
        Each command's contingency clearance, m (inf with nobody predicted).
    follow_up : int array of shape (n,)
        Index into ``follow_ups`` of the follow-up that keeps it (the first one where the first
        segment alone decides; -1 where none was searched: nobody predicted, or ``switch_s`` at
        or after the horizon).
    per_person_m : array of shape (n, h)
        That follow-up's clearance per person over both segments, m.
    """
    steps = model["steps"]
    if people.ndim != 3 or people.shape[0] != steps or people.shape[2] != 2:
        raise InterpnavError(
            f"contingency clearances need people of shape ({steps}, h, 2), one row per step, "
            f"got {people.shape}"
        )
    worst, follow_up, per_person = contingency_loop(
        np.ascontiguousarray(commands, dtype=np.float64),
        np.ascontiguousarray(follow_ups, dtype=np.float64),
        max(1, round(switch_s / model["dt_s"])),
        np.ascontiguousarray(people, dtype=np.float64),
        float(growth_mps),
        float(enough_m),
        *_model_arguments(start, speed_mps, **model),
    )
    return worst, follow_up, per_person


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
    n = rollouts.positions.shape[0]
    if people.shape[1] == 0:
        return np.full(n, np.inf)
    offset = rollouts.positions[:, :, None, :] - people[None, :, :, :]
    with np.errstate(invalid="ignore"):
        inside = (offset[..., 0] ** 2 + offset[..., 1] ** 2) < required_m**2
    inside_any = np.any(inside, axis=2)  # (n, steps)
    first = np.where(np.any(inside_any, axis=1), np.argmax(inside_any, axis=1) + 1, 0)
    return np.where(first > 0, first * rollouts.dt_s, np.inf)


def clearances(rollouts: Rollouts, people: FloatArray, growth_mps: float = 0.0) -> FloatArray:
    """The closest each predicted person comes to each rollout, m.

    Parameters
    ----------
    rollouts : Rollouts
        ``n`` robot rollouts of ``steps`` steps.
    people : array of shape (steps, h, 2)
        Predicted frame positions of ``h`` people at the same steps, m; NaN where a person is
        not there (gone, or not predicted that far).
    growth_mps : float
        The distance at prediction time ``t`` counts as ``distance - growth_mps * t``, m/s:
        positive demands more clearance of a later (less certain) prediction, negative less
        (a later conflict can still be re-planned); 0 counts every step alike.

    Returns
    -------
    array of shape (n, h)
        Minimum (growth-adjusted) centre distance over the horizon, m (inf for a person never
        there).
    """
    if people.shape[1] == 0:
        return np.full((rollouts.positions.shape[0], 0), np.inf)
    offset = rollouts.positions[:, :, None, :] - people[None, :, :, :]
    with np.errstate(invalid="ignore"):
        distance = np.hypot(offset[..., 0], offset[..., 1])
    distance = np.where(np.isnan(distance), np.inf, distance)
    if growth_mps != 0.0:
        times = rollouts.dt_s * np.arange(1, distance.shape[1] + 1, dtype=np.float64)
        distance = distance - growth_mps * times[None, :, None]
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


def rank_candidates(
    commands: FloatArray,
    worst_clearance_m: FloatArray,
    progress_m: FloatArray,
    *,
    required_clearance_m: float,
    progress_cap_m: float,
    current: tuple[float, float],
    candidates: CandidateSet,
    admissible: np.ndarray | None = None,
    breach_s: FloatArray | None = None,
    nominal_speed_mps: float | None = None,
    safety_resolution_m: float = 0.0,
    progress_first: bool = True,
) -> IntArray:
    """Candidate indices, best first.

    The order is lexicographic: the worst clearance counted up to ``required_clearance_m``
    (larger first), then, among equally safe candidates, those ``admissible`` (when given),
    then progress counted up to ``progress_cap_m`` (to :data:`PROGRESS_RESOLUTION_M`, larger
    first), then the least effort ``|lane| / lane_span + |v - v_now| / v_span + |lane -
    lane_now| / lane_span``, then the higher speed.

    Parameters
    ----------
    commands : array of shape (n, 2)
        ``(v, lane)`` candidates, (m/s, m).
    worst_clearance_m : array of shape (n,)
        Each candidate's closest predicted approach to anyone, m.
    progress_m : array of shape (n,)
        Each candidate's predicted progress towards the goal over the horizon, m.
    required_clearance_m : float
        Clearance beyond which more is no safer, m.
    progress_cap_m : float
        Progress beyond which more is not sought, m (the nominal pace over the horizon).
    current : tuple of (float, float)
        The command now followed, (m/s, m).
    candidates : CandidateSet
        For the effort's spans.
    admissible : bool array of shape (n,), optional
        A second judgement consulted between safety and progress.
    breach_s : array of shape (n,), optional
        When each candidate first comes inside a distance (the required clearance, or contact),
        s (inf: never): consulted before the clearance itself (later first) when given.
    nominal_speed_mps : float, optional
        Also count the speed's distance from this one in the effort, m/s.
    safety_resolution_m : float
        Clearances are compared to this resolution, m (0: exactly), so that nearly equally
        safe candidates tie and the least change decides between them.
    progress_first : bool
        Progress before effort (the default); off, the least effort (with ``nominal_speed_mps``:
        the command closest to the nominal one, as ORCA keeps the velocity closest to the
        preferred one) comes before progress.
    """
    safety = np.minimum(worst_clearance_m, required_clearance_m)
    if safety_resolution_m > 0:
        safety = np.floor(safety / safety_resolution_m) * safety_resolution_m
    progress = np.round(np.minimum(progress_m, progress_cap_m) / PROGRESS_RESOLUTION_M)
    effort = (
        np.abs(commands[:, 1]) / candidates.lane_span_m
        + np.abs(commands[:, 0] - current[0]) / candidates.speed_span_mps
        + np.abs(commands[:, 1] - current[1]) / candidates.lane_span_m
    )
    if nominal_speed_mps is not None:
        effort = effort + np.abs(commands[:, 0] - nominal_speed_mps) / candidates.speed_span_mps
    keys: list[np.ndarray] = (
        [-commands[:, 0], np.round(effort, 9), -progress]
        if progress_first
        else [-commands[:, 0], -progress, np.round(effort, 9)]
    )
    if admissible is not None:
        keys.append(~np.asarray(admissible, dtype=bool))
    keys.append(-np.round(safety, 9))
    if breach_s is not None:
        keys.append(-np.asarray(breach_s))
    return np.lexsort(tuple(keys)).astype(np.int64)
