"""The monitored planner: nominal go-to-goal, corrected by the monitor through a ghost (Sec. IV-D).

Nominal behaviour: drive to the goal at the nominal speed in the goal's lane (lane 0 of the
start-goal frame). Every decision step the monitor is asked about the people in range:

* ``correct`` / ``explore`` with a target ``(v*, lane*)`` that differs from the command being
  followed: a *ghost* is placed where the robot would be had it applied the target at that
  instant -- the robot's along-track position, in lane ``lane*`` -- and moves along the
  frame's x axis at ``v*``. The robot pursues it (pure pursuit on the ghost's lane line, with
  the speed closing the along-track gap) and the monitor is asked with the *ghost's* state
  until the robot is within ``tracking_tolerance_m`` of it, then with the robot's own again.
* ``nominal`` while a correction is followed: the monitor is asked once more with the state
  the robot would have under the nominal command (its along-track position, lane 0, nominal
  speed); when every person in range is predicted non-interfering under it, the planner
  returns to nominal the same way, through a ghost at nominal speed in lane 0.
* ``failsafe``: very low speed (the monitor's fail-safe speed) and reactive avoidance (the
  goal direction pushed away from every person closer than twice ``delta_th``), until the
  monitor offers a correction or clears the nominal command.

Near the goal the robot returns to the goal's lane (lane changes are no longer taken, speed
corrections still are) and stops at the goal.

With a counterfactual library (``library_kind="counterfactual"``, issue 18) nothing is asked
with a made-up state: the monitor is asked with the robot's real state and the command it
follows (:mod:`interpnav.monitor.queries`, "command" mode), the nominal command is checked the
same way, and the ghost only carries the correction's speed and lane for the pursuit.
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Protocol

import numpy as np

from interpnav.config import MonitorConfig, MonitoredParams, PlannerConfig, RobotConfig
from interpnav.geometry import Map, Route
from interpnav.monitor import Decision, InterferenceMonitor
from interpnav.monitor.queries import query_mode_of, require_library_kind
from interpnav.planners.base import Mode, PlannerOutput
from interpnav.planners.pursuit import (
    RobotModelName,
    follow_lane,
    lookahead_distance,
    pursue_point,
)
from interpnav.planners.steering import next_waypoint
from interpnav.planners.validation import LearningPlanner, OnlineValidator
from interpnav.types import (
    Command,
    FloatArray,
    InterpnavError,
    LaneFrame,
    LibraryKind,
    Observation,
    RobotState,
    SampleBatch,
    TrackedHuman,
    TrainingGrid,
)

__all__ = ["DecisionSource", "MonitoredPlanner"]

#: Gain of the speed loop that closes the along-track gap to the ghost, 1/s.
_GAP_GAIN_PER_S = 1.0
#: Within this along-track distance of the goal the robot returns to the goal's lane, m, plus
#: this many metres per metre of lateral offset (a lane change needs room).
_FINAL_APPROACH_M = 1.0
_FINAL_APPROACH_PER_OFFSET = 1.5
#: The fail-safe's reactive avoidance pushes away from people closer than this many delta_th.
_AVOID_RANGE_FACTOR = 2.0
#: A lane line is checked for obstacles at this many points over the look-ahead.
_LANE_CHECK_POINTS = 9


class DecisionSource(Protocol):
    """What the planner asks at a decision step (an :class:`InterferenceMonitor` is one)."""

    #: Speed of the fail-safe order, m/s.
    failsafe_speed_mps: float

    def decide(
        self,
        robot: RobotState,
        humans: Sequence[TrackedHuman],
        *,
        frame: LaneFrame | None = None,
        current_command: tuple[float, float] | None = None,
    ) -> Decision:
        """Predict, explain and, if needed, correct at one instant."""
        ...


@dataclass
class _Ghost:
    """The virtual vehicle carrying a command: along-track position in the frame, lane, speed."""

    along_m: float
    lane_m: float
    speed_mps: float

    def state(self, frame: LaneFrame) -> RobotState:
        """The ghost as a robot driving along the frame's x axis."""
        direction = np.array([math.cos(frame.angle), math.sin(frame.angle)])
        return RobotState(
            position=frame.to_world(np.array([self.along_m, self.lane_m])),
            heading=frame.angle,
            velocity=self.speed_mps * direction,
        )


class MonitoredPlanner(LearningPlanner):
    """Go to the goal; predict, explain and correct interference with the monitor (``dt``).

    Parameters
    ----------
    samples : SampleBatch
        The training data; a fresh monitor is fitted on them at every :meth:`reset` (plus
        what was learned in earlier episodes, with ``learning``).
    grid : TrainingGrid
        The training grid (velocity and lane sets).
    planner_config : PlannerConfig
        Nominal speed, decision cadence, look-ahead, tracking tolerance.
    monitor_config : MonitorConfig
        The monitor's parameters (``correction`` and ``criterion`` among them).
    delta_th_m : float
        Interference threshold, m (fail-safe avoidance range, online validation).
    sensing_range_m : float
        The monitor considers people this close, m.
    robot_model : {"unicycle", "omni"}
        The kinematic model the commands are made for.
    learning : bool
        Online validation on (Case 1 and 2, and the hindsight replay of the encounters in
        which Case 1 fired: :class:`~interpnav.planners.validation.OnlineValidator`): the
        monitor grows during the episode, and what it learned is kept for later episodes of
        this planner.
    decision_source : DecisionSource or None
        A fitted decision source used as it is in every episode instead of a fresh
        monitor fitted on ``samples`` (the global-tree ablation); it does not learn, so
        ``learning`` must be off, and ``samples`` may be empty.
    library_kind : {"paper", "counterfactual"}
        The kind of the training library (``DatasetMetadata.library_kind``); it fixes how the
        monitor is asked (:func:`interpnav.monitor.queries.query_mode_of`).
    params : MonitoredParams
        The ghost query, the pursuit, the return delay and the label horizon (defaults in
        :class:`~interpnav.config.MonitoredParams`).
    world_map : Map or None
        The static obstacles: a correction to a lane whose line (along the route) comes
        closer to one than ``robot_radius_m + obstacle_margin_m`` within the look-ahead is
        not taken, and the decision says so. None or empty: open space.
    route : Route or None
        The robot's route; when it bends, lanes, the ghost and the lane attribute are its
        offsets (else, and when None, the start-goal line).
    robot_radius_m, obstacle_margin_m : float
        The robot's radius and the clearance kept from obstacles beyond it, m.
    """

    name = "dt"

    def __init__(
        self,
        samples: SampleBatch,
        grid: TrainingGrid,
        *,
        planner_config: PlannerConfig = PlannerConfig(),
        monitor_config: MonitorConfig = MonitorConfig(),
        delta_th_m: float = 1.5,
        sensing_range_m: float = 5.0,
        robot_model: RobotModelName = "unicycle",
        learning: bool = False,
        decision_source: DecisionSource | None = None,
        library_kind: LibraryKind = "paper",
        params: MonitoredParams = MonitoredParams(),
        world_map: Map | None = None,
        route: Route | None = None,
        robot_radius_m: float = RobotConfig.radius_m,
        obstacle_margin_m: float = 0.1,
    ) -> None:
        self.params = params
        self.world_map = world_map if world_map is not None and not world_map.is_empty else None
        self.route = route if route is not None and not route.is_straight else None
        self.obstacle_clearance_m = robot_radius_m + obstacle_margin_m
        self.library_kind: LibraryKind = library_kind
        self.query_mode = query_mode_of(library_kind)
        ghost_query = params.ghost_query
        if ghost_query is None:
            ghost_query = self.query_mode == "teleport"
        if ghost_query:
            # Asking with the ghost's state teleports the robot into the ghost's lane.
            require_library_kind(
                library_kind, "teleport", what="the monitored planner's ghost query"
            )
        if decision_source is None and len(samples) == 0:
            raise InterpnavError("the monitored planner needs training samples, got none")
        if decision_source is not None and learning:
            raise InterpnavError("a given decision source does not learn: turn learning off")
        self.decision_source = decision_source
        #: Whether the monitor is asked with the ghost's state (``params.ghost_query``
        #: resolved for the library's kind).
        self.ghost_query: bool = ghost_query
        self.pursuit = params.pursuit
        self.return_after_clear_s = params.return_after_clear_s
        self.samples = samples
        self.grid = grid
        self.config = planner_config
        self.monitor_config = monitor_config
        self.delta_th_m = delta_th_m
        self.sensing_range_m = sensing_range_m
        self.robot_model: RobotModelName = robot_model
        self.learning = learning
        self.label_horizon_s = params.label_horizon_s
        self.learned = SampleBatch.empty()
        self.monitor: DecisionSource | None = None
        self._validator: OnlineValidator | None = None
        self._frame = LaneFrame()
        self._goal = np.zeros(2)
        self._goal_along = 0.0
        self._nominal: tuple[float, float] = (planner_config.nominal_speed_mps, 0.0)
        self._target: tuple[float, float] = self._nominal
        self._ghost: _Ghost | None = None
        self._mode: Mode = "nominal"
        self._steps = 0
        self._last_time = 0.0
        self._clear_since: float | None = None

    # ------------------------------------------------------------------ episode

    def reset(self, observation: Observation, rng: np.random.Generator) -> None:
        """Fit a fresh monitor (seeded from ``rng``) and start driving nominally."""
        if self.decision_source is not None:
            self.monitor = self.decision_source
            self._validator = None
        else:
            data = SampleBatch.concatenate([self.samples, self.learned])
            monitor = InterferenceMonitor.from_config(
                self.monitor_config,
                sensing_range_m=self.sensing_range_m,
                random_state=rng,
                query=self.query_mode,
            ).fit(data, self.grid)
            self.monitor = monitor
            self._validator = (
                self.validator_factory(
                    monitor, delta_th_m=self.delta_th_m, label_horizon_s=self.label_horizon_s
                )
                if self.learning
                else None
            )
        self._frame = observation.lane_frame
        self._goal = np.array(observation.goal, dtype=np.float64)
        self._goal_along = float(self._frame.to_frame(self._goal)[0])
        if self.route is not None:
            self._goal_along = self.route.length_m
        self._target = self._nominal
        self._ghost = None
        self._mode = "nominal"
        self._steps = 0
        self._last_time = observation.time
        self._clear_since = None

    # ------------------------------------------------------------------ decisions

    def _coordinates(self, position: FloatArray) -> tuple[float, float]:
        """Along-track and lateral coordinates of a world point: in the start-goal frame, or
        arc length and offset on a bent route, m."""
        if self.route is None:
            along, lateral = (float(v) for v in self._frame.to_frame(position))
            return along, lateral
        arc, offset = self.route.project(position)
        return float(arc[0]), float(offset[0])

    def _lane_frame(self, position: FloatArray) -> LaneFrame:
        """The frame of the ``lane`` attribute at ``position``: the start-goal frame, or the
        frame of the route segment beside it (lane = the offset from the route)."""
        if self.route is None:
            return self._frame
        return self.route.segment_frame(self._coordinates(position)[0])

    def _ghost_state(self, ghost: _Ghost) -> RobotState:
        """The ghost as a robot driving along its lane line (on a route: along the route)."""
        if self.route is None:
            return ghost.state(self._frame)
        heading = float(self.route.heading_at(ghost.along_m)[0])
        return RobotState(
            position=self.route.point_at(ghost.along_m, ghost.lane_m)[0],
            heading=heading,
            velocity=ghost.speed_mps * np.array([math.cos(heading), math.sin(heading)]),
        )

    def lane_blocked(self, robot: RobotState, lane_m: float) -> str:
        """Why the lane line ``lane_m`` is not free over the look-ahead ahead of the robot
        ("" when it is free, or in open space).

        The line (along the route when it bends) is sampled from the robot's along-track
        position to one top look-ahead ahead (``lookahead_max_m``, never past the goal).
        """
        if self.world_map is None:
            return ""
        along = self._coordinates(robot.position)[0]
        reach = min(self.config.lookahead_max_m, max(self._goal_along - along, 0.0))
        ahead = np.linspace(0.0, reach, _LANE_CHECK_POINTS)
        if self.route is None:
            points = self._frame.to_world(
                np.column_stack([along + ahead, np.full_like(ahead, lane_m)])
            )
        else:
            points = self.route.point_at(along + ahead, lane_m)
        near = self.world_map.nearest(points)
        inside = near.signed_distance_m < self.obstacle_clearance_m
        if not inside.any():
            return ""
        first = int(np.argmax(inside))
        return (
            f"blocked: obstacle {int(near.obstacle[first])} {float(ahead[first]):.1f} m ahead "
            f"({float(near.signed_distance_m[first]):.2f} m < {self.obstacle_clearance_m:.2f} m)"
        )

    def _in_final_approach(self, robot: RobotState) -> bool:
        along, lateral = self._coordinates(robot.position)
        room = _FINAL_APPROACH_M + _FINAL_APPROACH_PER_OFFSET * abs(lateral)
        return self._goal_along - along <= room

    def _place_ghost(self, robot: RobotState, command: tuple[float, float]) -> None:
        """A ghost where the robot would be had it applied ``command`` now."""
        along = self._coordinates(robot.position)[0]
        self._target = command
        if not self.pursuit:  # direct lane following: the target is driven as it is
            self._ghost = None
            return
        self._ghost = _Ghost(along_m=along, lane_m=command[1], speed_mps=command[0])

    def _nominal_clear(
        self, robot: RobotState, humans: tuple[TrackedHuman, ...]
    ) -> tuple[bool, Decision]:
        """Whether every person in range is predicted non-interfering under the nominal command."""
        assert self.monitor is not None
        state = robot
        if self.query_mode == "teleport":  # the paper: the robot as if it were in lane
            along = self._coordinates(robot.position)[0]
            probe = _Ghost(along_m=along, lane_m=self._nominal[1], speed_mps=self._nominal[0])
            state = self._ghost_state(probe)
        check = self.monitor.decide(
            state, humans, frame=self._lane_frame(robot.position), current_command=self._nominal
        )
        return not check.any_interfering, check

    def _ask(
        self,
        query: RobotState,
        humans: tuple[TrackedHuman, ...],
        frame: LaneFrame,
        lane_blocked: Callable[[float], str] | None,
    ) -> Decision:
        """The monitor's decision for ``query``; the lane check only where there is one."""
        assert self.monitor is not None
        if lane_blocked is None:
            return self.monitor.decide(query, humans, frame=frame, current_command=self._target)
        assert isinstance(self.monitor, InterferenceMonitor)
        return self.monitor.decide(
            query, humans, frame=frame, current_command=self._target, lane_blocked=lane_blocked
        )

    def _decide(self, observation: Observation) -> tuple[Decision, Decision | None, bool]:
        """Ask the monitor and act on its answer; returns (decision, return check, ghost query)."""
        assert self.monitor is not None
        robot = observation.robot
        query_is_ghost = self._ghost is not None and self.ghost_query
        query = self._ghost_state(self._ghost) if query_is_ghost and self._ghost else robot
        frame = self._lane_frame(robot.position)
        # In a map the tree correction takes only lanes free of obstacles (its next-best leaf
        # when the best one's lane is blocked); in open space every lane is free. The what-if
        # and global-tree searches choose without the map, and are checked after.
        checks_lanes = isinstance(self.monitor, InterferenceMonitor) and (
            self.monitor.correction == "tree"
        )
        blocked = (
            functools.partial(self.lane_blocked, robot)
            if self.world_map is not None and checks_lanes
            else None
        )
        decision = self._ask(query, observation.humans, frame, blocked)
        if query_is_ghost and decision.action == "failsafe":
            # The ghost's situation has no answer; the robot's own state may still have one,
            # and failing safe on the ghost's word alone would drop a correction that the
            # robot's state supports (and flap between the two every step).
            query_is_ghost = False
            decision = self._ask(robot, observation.humans, frame, blocked)
        final = self._in_final_approach(robot)
        if decision.action in ("correct", "explore") and decision.command is not None:
            why = self.lane_blocked(robot, decision.command[1])
            if why:
                # The what-if correction chooses without the map: a blocked lane is not taken,
                # the robot keeps what it was doing, and says why.
                decision = replace(
                    decision,
                    reason=f"{decision.reason}; lane {decision.command[1]:g} m not taken ({why})",
                )
                if decision.any_interfering:
                    self._clear_since = None
                if self._validator is not None and not query_is_ghost:
                    self._validator.consider(observation.time, decision.predictions)
                return decision, None, query_is_ghost
        return_check: Decision | None = None
        if decision.action in ("correct", "explore") and decision.command is not None:
            command = (decision.command[0], self._nominal[1]) if final else decision.command
            if command != self._target or self._mode == "failsafe":
                self._place_ghost(robot, command)
            self._mode = "correct" if decision.action == "correct" else "explore"
        elif decision.action == "failsafe":
            self._mode = "failsafe"
            self._ghost = None
            self._target = (self.monitor.failsafe_speed_mps, self._target[1])
        elif self._target != self._nominal or self._mode == "failsafe":
            clear, return_check = self._nominal_clear(robot, observation.humans)
            if not clear:
                self._clear_since = None
            elif self._clear_since is None:
                self._clear_since = observation.time
            if (
                self._clear_since is not None
                and observation.time - self._clear_since >= self.return_after_clear_s - 1e-9
            ):
                self._place_ghost(robot, self._nominal)
                self._mode = "correct"
                self._clear_since = None
        if decision.any_interfering:
            self._clear_since = None
        if self._validator is not None and not query_is_ghost:
            self._validator.consider(observation.time, decision.predictions)
        return decision, return_check, query_is_ghost

    # ------------------------------------------------------------------ control

    def _failsafe_command(self, observation: Observation) -> Command:
        """Very low speed towards the goal (the route's next waypoint), pushed away from
        people that are close."""
        robot = observation.robot
        to_goal = self._goal - robot.position
        if self.route is not None:
            to_goal = next_waypoint(self.route, robot.position)[0] - robot.position
        direction = to_goal / max(float(np.hypot(to_goal[0], to_goal[1])), 1e-9)
        reach = _AVOID_RANGE_FACTOR * self.delta_th_m
        for human in observation.humans:
            away = robot.position - human.position
            distance = float(np.hypot(away[0], away[1]))
            if 1e-9 < distance < reach:
                direction = direction + (away / distance) * (reach / distance - 1.0)
        norm = float(np.hypot(direction[0], direction[1]))
        if norm < 1e-9:
            return Command(speed=0.0)
        point = robot.position + lookahead_distance(self.config, robot.speed) * direction / norm
        assert self.monitor is not None
        return pursue_point(robot, point, self.monitor.failsafe_speed_mps, self.robot_model)

    def _drive(self, robot: RobotState) -> Command:
        """Pure pursuit of the ghost (or of the target lane once caught), then the goal."""
        along = self._coordinates(robot.position)[0]
        speed, lane = self._target
        if self._ghost is not None:
            gap = self._ghost.along_m - along
            speed = self._ghost.speed_mps + _GAP_GAIN_PER_S * gap
            lane = self._ghost.lane_m
        if self._in_final_approach(robot):
            lane = self._nominal[1]
        # The ghost's catch-up speed is never a retreat: a negative one stops.
        return follow_lane(
            robot,
            self._frame if self.route is None else self.route,
            self._goal,
            max(speed, 0.0),
            lane,
            planner=self.config,
            model=self.robot_model,
            goal_lane_m=self._nominal[1],
        )

    def act(self, observation: Observation) -> PlannerOutput:
        """One control step: decide (every ``decision_every_steps``), learn, pursue."""
        if self.monitor is None:
            raise InterpnavError("call reset(observation, rng) before act()")
        robot = observation.robot
        if self._ghost is not None:
            self._ghost.along_m += self._ghost.speed_mps * (observation.time - self._last_time)
        self._last_time = observation.time
        learned: list[SampleBatch] = []
        if self._validator is not None:
            learned.append(
                self._validator.observe(
                    observation.time, robot, observation.humans, self._lane_frame(robot.position)
                )
            )
        decision: Decision | None = None
        return_check: Decision | None = None
        decision_ms: float | None = None
        query_is_ghost = False
        if self._steps % self.config.decision_every_steps == 0:
            started = time.perf_counter()
            decision, return_check, query_is_ghost = self._decide(observation)
            decision_ms = (time.perf_counter() - started) * 1e3
        self._steps += 1
        # The ghost of this step is reported even when the robot catches it now.
        ghost_position = None if self._ghost is None else self._ghost_state(self._ghost).position
        if ghost_position is not None:
            error = float(math.dist(ghost_position, robot.position))
            if error < self.config.tracking_tolerance_m:
                self._ghost = None  # caught: predict with the robot's own state again
        if self._mode == "failsafe":
            command = self._failsafe_command(observation)
        else:
            command = self._drive(robot)
            if self._ghost is None and self._target == self._nominal:
                self._mode = "nominal"
        batch = SampleBatch.concatenate([b for b in learned if len(b)])
        self._keep(batch)
        return PlannerOutput(
            command=command,
            mode=self._mode,
            ghost_position=ghost_position,
            decision=decision,
            decision_ms=decision_ms,
            query_is_ghost=query_is_ghost,
            learned=batch,
            return_check=return_check,
        )
