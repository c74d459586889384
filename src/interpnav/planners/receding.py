"""Receding-horizon planners over constant ``(v, lane)`` commands: ``cv-mpc`` and ``dt-rh``.

Every decision step (``PlannerConfig.decision_every_steps``, 10 Hz by default) both predict the
robot's motion under every candidate command for ``horizon_s`` (:func:`~interpnav.planners.
rollout.rollout`), predict the people in sensing range over the same horizon, and pick one
command; the robot then follows that command's lane line directly with pure pursuit (no
ghost) until the next decision. A negative speed is a retreat: the lane line driven away from
the goal at ``|v|`` (a unicycle first turns round on the spot), for a person who walks at the
robot faster than any forward command can clear.

``cv-mpc`` (:class:`CvMpcPlanner`) is what a roboticist would try first: people extrapolated at
constant velocity (Schöller et al., "What the constant velocity model can teach us about
pedestrian motion prediction", RA-L 2020), candidates ranked by safety (the worst predicted
clearance, counted up to ``delta_th + margin``), then progress at the nominal pace, then the
least change.

``dt-rh`` (:class:`TreeRecedingPlanner`) lets the local trees judge the candidates inside that
choice. A candidate is *clear* when every person's local tree predicts it non-interfering in
the situation the command leads to -- the robot where the rollout puts it once it holds the
command's lane (or after ``judge_after_s``), driving along the lane at the command's speed,
each person extrapolated to that moment -- and its constant-velocity clearance reaches
``delta_th + margin``. Candidates are asked in the ``cv-mpc`` order, so the chosen command is
the best one that both judges clear; the people who rejected an earlier candidate are asked
first. Every decision lists the candidates it rejected with each one's reason (the rule of the
tree that predicted interference, or the clearance check) and the chosen one with every
person's rule that clears it. When no candidate is clear within the question budget the
planner takes the safest candidate by clearance (a stop, when nothing moves away) and says so:
the safety fallback, recorded and explained like any other command.

With a counterfactual library (``library_kind="counterfactual"``, issue 18) ``dt-rh`` asks its
trees the library's own question: the robot's real geometry at the decision (pose, speed and
heading, as the tracker sees the people now) with the candidate as the command it will track,
``v_r`` its speed and ``lane`` the displacement its lane line asks for
(:func:`~interpnav.monitor.queries.command_rows`) -- no robot moved into the lane, no rollout
point. A retreat (negative speed) lies outside every command of that library (its robots never
drive away from their goal, and the real geometry cannot say that the robot turns round), so
the trees are not asked about it: it is judged by the constant-velocity clearance check alone,
and its option says so. The stop and the top speed (0 and 1.2 m/s) lie outside the library's
``v_r`` range too but are asked as they are (the trees' splits on ``v_r`` put them with the
slowest or fastest commands), as they are with the paper's library.

With a map (``world_map``) all three drop the candidates whose rollout, within the horizon,
comes closer to an obstacle than the robot's radius plus ``obstacle_margin_m`` (or closer
than the robot is now, when it already is): :class:`~interpnav.planners.rollout.ObstacleCritic`
ranks them after every free candidate, and the decision names the obstacle
and the time ("blocked: obstacle 2 at 3.1 s"). Along a bent ``route`` the candidates' lanes,
the rollouts, the lane following and the ``lane`` attribute are offsets of the route.

Under a sensor that does not see everything, ``dt-rh`` also keeps a speed that respects what
the robot cannot see (:mod:`~interpnav.planners.passive_safety`, ``passive_safety``): a
candidate faster than the robot could stop from before a person stepping out of unseen space
reaches it is dropped -- ranked after every candidate that is slow enough, so never chosen
while one is (a stop always is) -- rather than clipped, because a clipped command would be one
the trees and the clearance check never judged. The decision says the limit and what hides
the space it comes from ("speed held at 0.47 m/s: obstacle 2 hides space 2.4 m ahead ...").
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np

from interpnav.config import (
    HumanConfig,
    MonitorConfig,
    PlannerConfig,
    RecedingParams,
    RobotConfig,
    SensorConfig,
    TreeRecedingParams,
    WorldConfig,
)
from interpnav.geometry import Map, Route
from interpnav.monitor import Decision, InterferenceMonitor, Prediction, WhatIfOption
from interpnav.monitor.attributes import attributes_batch
from interpnav.monitor.queries import command_rows, query_mode_of
from interpnav.planners.base import Mode, PlannerOutput
from interpnav.planners.passive_safety import PassiveSafety, SpeedLimits
from interpnav.planners.pursuit import RobotModelName, follow_lane
from interpnav.planners.rollout import (
    CandidateScores,
    CandidateSet,
    ContactCritic,
    Critic,
    EffortCritic,
    KeptLaneCritic,
    ObstacleCheck,
    ObstacleCritic,
    ProgressCritic,
    RestAtContactCritic,
    RolloutModel,
    Rollouts,
    SafetyCritic,
    breach_times,
    clearances,
    constant_velocity,
    moving_contact_times,
    obstacle_check,
    rank_candidates,
    rollout,
    rollout_route,
)
from interpnav.planners.steering import VelocitySteering
from interpnav.planners.validation import LearningPlanner, OnlineValidator
from interpnav.types import (
    BoolArray,
    Command,
    FloatArray,
    IntArray,
    InterpnavError,
    LaneFrame,
    LibraryKind,
    Observation,
    SampleBatch,
    TrainingGrid,
)

__all__ = ["CvMpcPlanner", "RolloutPlanner", "TreeRecedingPlanner"]

#: Step of the search for the walls across the route (``bend_outside_passage_m``), m.
WALL_SEARCH_STEP_M = 0.05
#: How much the route must turn near the robot to be a bend (``bend_outside_passage_m``), rad:
#: a corner, not the kink of a route round a pillar's inflated edge.
BEND_RAD = math.radians(45.0)


def _first_wall_m(across_m: FloatArray, signed_distance_m: FloatArray) -> float:
    """The first offset whose point is inside an obstacle, m (inf: none within reach)."""
    inside = np.flatnonzero(signed_distance_m <= 0.0)
    return float(across_m[inside[0]]) if inside.size else math.inf


@dataclass(frozen=True, eq=False)
class Evaluation:
    """What the rollouts say about every candidate at one decision.

    Parameters
    ----------
    order : int array of shape (n,)
        Candidate indices, best first.
    worst_clearance_m : array of shape (n,)
        Each candidate's closest predicted approach to anyone, m.
    clearance_by_person_m : array of shape (n, h)
        The same per person in range, m.
    progress_m : array of shape (n,)
        Predicted progress towards the goal over the horizon, m.
    held : Rollouts
        Each candidate held for the whole horizon (where the trees judge it).
    obstacles : ObstacleCheck or None
        Which candidates come too close to the map's obstacles; None in open space.
    moving_contact_s : array of shape (n,) or None
        When each candidate first touches anyone while moving, within ``rest_window_s``, s
        (inf: never); None without ``rest_at_contact_m``.
    rest_window_s : array of shape (n,) or None
        How far ahead each candidate's contacts count, s; None without ``rest_at_contact_m``.
    kept_lane_m : float or None
        The lane kept, m, near a bend of a narrow passage (``bend_outside_passage_m``); None
        elsewhere.
    passage_m : float or None
        The width of the passage at the robot, wall to wall, m, when it is narrow enough to
        keep to the outside of a bend (``bend_outside_passage_m``); None otherwise.
    """

    order: IntArray
    worst_clearance_m: FloatArray
    clearance_by_person_m: FloatArray
    progress_m: FloatArray
    held: Rollouts
    obstacles: ObstacleCheck | None = None
    moving_contact_s: FloatArray | None = None
    rest_window_s: FloatArray | None = None
    kept_lane_m: float | None = None
    passage_m: float | None = None

    def kept_summary(self) -> str:
        """Which lane is kept, for a reason ("" outside a narrow passage)."""
        if self.passage_m is None or self.kept_lane_m is None:
            return ""
        return (
            f"; keeping to the outside of the bend in a {self.passage_m:.1f} m passage "
            f"(lane {self.kept_lane_m:g} m first among equally safe candidates)"
        )

    def rest_summary(self, candidate: int) -> str:
        """What the rest-at-contact ranking says of ``candidate``, for a reason ("" when off)."""
        if self.moving_contact_s is None or self.rest_window_s is None:
            return ""
        touch_s = float(self.moving_contact_s[candidate])
        window_s = float(self.rest_window_s[candidate])
        if math.isinf(touch_s):
            return (
                f"; no contact predicted while moving within {window_s:.1f} s (its stop after"
                " one decision period; a later one can still be braked for)"
            )
        return (
            f"; every candidate touches someone while moving before it could stop, this one"
            f" latest (at {touch_s:.1f} s, its stop taking {window_s:.1f} s)"
        )

    def blocked(self, candidate: int) -> str:
        """Why ``candidate`` is blocked by an obstacle ("" when it is not)."""
        return self.obstacles.reason(candidate) if self.obstacles is not None else ""

    def blocked_summary(self) -> str:
        """How many candidates the obstacles block, for a decision's reason ("" for none)."""
        if self.obstacles is None or not self.obstacles.blocked.any():
            return ""
        check = self.obstacles
        first = int(np.argmin(check.blocked_s))
        return (
            f"; {int(np.count_nonzero(check.blocked))} of {len(check.blocked_s)} candidates "
            f"blocked by obstacles (soonest: obstacle {int(check.obstacle[first])} at "
            f"{float(check.blocked_s[first]):.1f} s)"
        )


class RolloutPlanner:
    """A receding-horizon choice among constant commands, people predicted by :meth:`predict`.

    Parameters
    ----------
    candidates : CandidateSet
        The commands chosen from.
    params : RecedingParams
        The choice's own parameters (horizon, margin, the ranking's switches, the safety
        layer); :class:`~interpnav.config.RecedingParams` holds their defaults.
    planner_config : PlannerConfig
        Nominal speed, decision cadence and look-ahead rule.
    robot : RobotConfig
        The robot's model and acceleration limit (for the rollouts and the steering).
    delta_th_m : float
        Interference threshold, m.
    dt_s : float
        Step of the rollouts, s (the world's step).
    goal_tolerance_m : float
        The world's goal tolerance, m: a rollout that arrives within it stays.
    world_map : Map or None
        The static obstacles; candidates whose rollout comes closer to one than the robot's
        radius plus ``params.obstacle_margin_m`` are blocked. None or empty: open space.
    route : Route or None
        The robot's route; lanes are its offsets when it bends (else, and when None, the
        start-goal line of the first observation).
    perception_delay_s : float
        How old the people the planner is given are, s (the sensor's latency: tracks are
        estimates at their frame's stamp); a predicted contact comes that much sooner. 0 for a
        planner that reads the true futures now.
    """

    name = "rollout"

    def __init__(
        self,
        *,
        candidates: CandidateSet,
        params: RecedingParams = RecedingParams(),
        planner_config: PlannerConfig = PlannerConfig(),
        robot: RobotConfig = RobotConfig(),
        delta_th_m: float = WorldConfig.delta_th_m,
        dt_s: float = WorldConfig.dt_s,
        goal_tolerance_m: float = WorldConfig.goal_tolerance_m,
        world_map: Map | None = None,
        route: Route | None = None,
        perception_delay_s: float = 0.0,
    ) -> None:
        if not (params.horizon_s >= dt_s > 0):
            raise InterpnavError(
                f"rollout planner needs horizon_s >= dt_s > 0, got {params.horizon_s}"
            )
        self.params = params
        self.candidates = candidates
        self.config = planner_config
        self.robot = robot
        self.robot_model: RobotModelName = robot.model
        self.delta_th_m = delta_th_m
        self.dt_s = dt_s
        self.goal_tolerance_m = goal_tolerance_m
        self.steps = max(1, round(params.horizon_s / dt_s))
        self.commands = candidates.commands
        self._frame = LaneFrame()
        self._goal = np.zeros(2)
        self._goal_x = 0.0
        self._nominal = (planner_config.nominal_speed_mps, 0.0)
        self._command: tuple[float, float] = self._nominal
        self._steps_done = 0
        #: The latest decision; its action sets the mode between decisions.
        self._last_decision: Decision | None = None
        self._steering = VelocitySteering(robot=robot)
        self.world_map = world_map if world_map is not None and not world_map.is_empty else None
        self.route = route
        #: The bent route followed this episode (None: the start-goal line, today's frame).
        self._route: Route | None = None
        if not (math.isfinite(perception_delay_s) and perception_delay_s >= 0):
            raise InterpnavError(
                f"rollout planner needs perception_delay_s >= 0, got {perception_delay_s}"
            )
        self.perception_delay_s = perception_delay_s

    @property
    def horizon_s(self) -> float:
        """Length of the rollouts, s."""
        return self.params.horizon_s

    @property
    def required_clearance_m(self) -> float:
        """``delta_th + margin``, m."""
        return self.delta_th_m + self.params.margin_m

    def critics(
        self, *, by_clearance: bool = True, kept_lane_m: float | None = None
    ) -> tuple[Critic, ...]:
        """The scoring terms of the choice, the most important first.

        At rest at every contact (with ``rest_at_contact_m``), contact (with ``contact_m``),
        safety (the clearance; off when ``by_clearance`` is off: the trees-only ablation ranks
        by progress and effort alone), the lane kept (with ``kept_lane_m``, m, the outside of
        a bend of a narrow passage: :meth:`kept_lane`), then progress and the least effort (the
        other way round with ``progress_first`` off).
        """
        params = self.params
        effort = EffortCritic(
            current=self._command,
            speed_span_mps=self.candidates.speed_span_mps,
            lane_span_m=self.candidates.lane_span_m,
            nominal_speed_mps=self._nominal[0] if params.pull_nominal else None,
        )
        progress = ProgressCritic(cap_m=self.config.nominal_speed_mps * params.horizon_s)
        first: list[Critic] = []
        if self.world_map is not None:
            first.append(ObstacleCritic())
        if params.rest_at_contact_m is not None:
            first.append(RestAtContactCritic())
        if params.contact_m is not None:
            first.append(ContactCritic())
        if by_clearance:
            first.append(SafetyCritic(required_clearance_m=self.required_clearance_m))
        if kept_lane_m is not None:
            first.append(KeptLaneCritic(kept_lane_m=kept_lane_m))
        later: list[Critic] = [progress, effort] if params.progress_first else [effort, progress]
        return (*first, *later)

    def reset(self, observation: Observation, rng: np.random.Generator) -> None:
        """Start an episode at ``observation`` (draws nothing from ``rng``)."""
        self._route = self.route if self.route is not None and not self.route.is_straight else None
        # Along a bent route everything is in the world frame and lanes are route offsets.
        self._frame = observation.lane_frame if self._route is None else LaneFrame()
        self._goal = np.asarray(observation.goal, dtype=np.float64)
        self._goal_x = float(self._frame.to_frame(self._goal)[0])
        self._command = self._nominal
        self._steps_done = 0
        self._last_decision = None

    # ------------------------------------------------------------------ prediction

    def predict(self, observation: Observation, times_s: FloatArray) -> FloatArray:
        """Frame positions of the people in ``observation`` at ``times_s`` ahead, (steps, h, 2).

        Constant velocity here; the oracle-visible ceiling reads the true futures instead.
        """
        humans = observation.humans
        if not humans:
            return np.zeros((times_s.size, 0, 2))
        positions = self._frame.to_frame(np.array([h.position for h in humans]))
        velocities = self._frame.rotate_to_frame(np.array([h.velocity for h in humans]))
        return constant_velocity(positions, velocities, times_s)

    def evaluate(self, observation: Observation, *, by_clearance: bool = True) -> Evaluation:
        """Every candidate's rollout, clearance and progress, and the candidates in rank order.

        ``by_clearance`` off ranks by progress and effort alone (the trees-only ablation).
        """
        robot = observation.robot
        start = self._frame.to_frame(robot.position)
        n = self.commands.shape[0]
        model = RolloutModel(
            steps=self.steps,
            dt_s=self.dt_s,
            planner=self.config,
            robot=self.robot,
            goal_x_m=self._goal_x,
            heading_rad=robot.heading - self._frame.angle,
            omega_radps=robot.omega,
            velocity=self._frame.rotate_to_frame(robot.velocity),
            goal_tolerance_m=self.goal_tolerance_m,
            spot_turn_retreat=self.params.spot_turn_retreat,
        )
        if self._route is None:
            held = rollout(start, robot.speed, self.commands, **model)
        else:
            held = rollout_route(
                start, robot.speed, self.commands, self._route, self._goal, **model
            )
        times = self.dt_s * np.arange(1, self.steps + 1, dtype=np.float64)
        people = self.predict(observation, times)
        per_person = clearances(held, people)
        contact = None
        if self.params.contact_m is not None:
            # Contact first: a candidate predicted to touch someone later beats one that
            # touches sooner, whatever their clearance; those that touch nobody tie here.
            contact = breach_times(held, people, self.params.contact_m)
        moving_contact = None
        within_s: FloatArray | None = None
        if self.params.rest_at_contact_m is not None:
            # A moving contact later than the robot needs to stop once it has held a
            # candidate for one decision period (from that candidate's speed then, on people
            # seen the latency ago) can still be braked for at the next decision; only the
            # ones sooner are committed to.
            steps_held = min(self.config.decision_every_steps, held.velocities.shape[1])
            speed_then = np.hypot(*held.velocities[:, steps_held - 1].T)
            within_s = (
                steps_held * self.dt_s
                + self.perception_delay_s
                + speed_then / self.robot.max_accel_mps2
            )
            moving_contact = moving_contact_times(
                held, people, self.params.rest_at_contact_m, within_s=within_s
            )
        worst = per_person.min(axis=1) if per_person.shape[1] else np.full(n, np.inf)
        if self._route is None:
            goal_frame = np.array([self._goal_x, 0.0])
            before = float(np.hypot(*(goal_frame - start)))
            progress = before - np.hypot(*(goal_frame[None, :] - held.positions[:, -1]).T)
        else:
            # The distance still to go is hypot(route length left, lateral offset): the
            # start-goal frame's distance to the goal when the route is straight.
            length = self._route.length_m
            arc_now, offset_now = self._route.project(start)
            arc_end, offset_end = self._route.project(held.positions[:, -1])
            before = float(np.hypot(length - arc_now[0], offset_now[0]))
            progress = before - np.hypot(length - arc_end, offset_end)
        check = None
        if self.world_map is not None:
            check = obstacle_check(
                self._frame.to_world(held.positions) if self._route is None else held.positions,
                self.world_map,
                now_m=float(self.world_map.signed_distance_m(robot.position)[0]),
                required_m=self.robot.radius_m + self.params.obstacle_margin_m,
                dt_s=self.dt_s,
            )
        scores = CandidateScores(
            commands=self.commands,
            worst_clearance_m=worst,
            progress_m=progress,
            contact_s=contact,
            blocked_s=check.blocked_s if check is not None else None,
            moving_contact_s=moving_contact,
        )
        kept_lane, passage = self.kept_lane(
            observation, check.blocked if check is not None else None
        )
        order = rank_candidates(
            scores, self.critics(by_clearance=by_clearance, kept_lane_m=kept_lane)
        )
        return Evaluation(
            order=order,
            worst_clearance_m=worst,
            clearance_by_person_m=per_person,
            progress_m=progress,
            held=held,
            obstacles=check,
            moving_contact_s=moving_contact,
            rest_window_s=within_s,
            kept_lane_m=kept_lane,
            passage_m=passage,
        )

    def kept_lane(
        self, observation: Observation, blocked: BoolArray | None
    ) -> tuple[float | None, float | None]:
        """The lane kept, m, and the passage's width, m (both None away from a narrow bend).

        Where the route turns by at least :data:`BEND_RAD` within the horizon at top speed on
        either side of the robot, and the passage across the route at the robot is narrower
        than ``bend_outside_passage_m`` from wall to wall, the lane kept is the one nearest
        the bend's outer wall that stays the robot's radius plus ``obstacle_margin_m`` clear
        of it and whose candidate at the nominal speed (the nearest candidate speed, when the
        nominal one is not) the obstacles do not block (``blocked``, one flag a candidate).
        Elsewhere (a straight route, a wide room, no lane
        that fits, the last stretch: the goal within the nominal pace over the horizon along
        the route) and without the option or a map, no lane is kept.
        """
        passage_limit = self.params.bend_outside_passage_m
        if passage_limit is None or self.world_map is None or self._route is None:
            return None, None
        route = self._route
        arc = float(route.project(observation.robot.position)[0][0])
        if route.length_m - arc < self.config.nominal_speed_mps * self.params.horizon_s:
            return None, None
        reach_m = self.params.horizon_s * self.robot.max_speed_mps
        turn = route.turn_rad(arc - reach_m, arc + reach_m)
        if abs(turn) < BEND_RAD:
            return None, None
        # A left turn's outside is on the right: negative lanes.
        outside = -1.0 if turn > 0 else 1.0
        across = np.arange(0.0, passage_limit + 0.5 * WALL_SEARCH_STEP_M, WALL_SEARCH_STEP_M)
        outer_wall = _first_wall_m(
            across, self.world_map.signed_distance_m(route.point_at(arc, outside * across))
        )
        inner_wall = _first_wall_m(
            across, self.world_map.signed_distance_m(route.point_at(arc, -outside * across))
        )
        passage = outer_wall + inner_wall
        if not passage < passage_limit:
            return None, None
        furthest = outer_wall - self.robot.radius_m - self.params.obstacle_margin_m
        speed, lane = self.commands[:, 0], self.commands[:, 1]
        forward = np.unique(speed[speed > 0.0])
        if forward.size == 0:
            return None, None
        # The nominal speed, or the candidate speed nearest it when it is not one.
        pace = forward[int(np.argmin(np.abs(forward - self._nominal[0])))]
        fitting = (speed == pace) & (outside * lane <= furthest + 1e-9)
        if blocked is not None:
            fitting &= ~blocked
        if not fitting.any():
            return None, None
        kept = lane[fitting][int(np.argmax(outside * lane[fitting]))]
        return float(kept), float(passage)

    def lane_frame_now(self, observation: Observation) -> LaneFrame:
        """The frame of the ``lane`` attribute now: the start-goal frame, or along a bent route
        the frame of the route segment beside the robot (lane = its offset from the route)."""
        if self._route is None:
            return self._frame
        arc = float(self._route.project(observation.robot.position)[0][0])
        return self._route.segment_frame(arc)

    def _lateral_m(self, positions: FloatArray) -> FloatArray:
        """Lateral offsets of frame positions (..., 2) from the lanes' reference line, m."""
        if self._route is None:
            return np.asarray(positions[..., 1], dtype=np.float64)
        flat = positions.reshape(-1, 2)
        return self._route.lateral_offset_m(flat).reshape(positions.shape[:-1])

    def choose(self, observation: Observation) -> tuple[tuple[float, float], Decision | None]:
        """The command for the next decision period and the decision behind it.

        In open space no decision is recorded (the ranking is the whole story); with a map
        the decision says how many candidates the obstacles blocked and, if the chosen one is
        blocked too (every candidate was), by what.
        """
        started = time.perf_counter()
        evaluation = self.evaluate(observation)
        best = int(evaluation.order[0])
        v, lane = self.commands[best]
        command = (float(v), float(lane))
        if evaluation.obstacles is None:
            return command, None
        blocked = evaluation.blocked(best)
        clearance = float(evaluation.worst_clearance_m[best])
        option = WhatIfOption(
            command=command,
            admissible=not blocked,
            cost=0.0,
            predictions=(),
            clearance_m=clearance if math.isfinite(clearance) else None,
            required_clearance_m=self.required_clearance_m,
            fallback=bool(blocked),
            note=blocked,
        )
        reason = (
            "the best candidate by the ranking (obstacles, safety, progress, least change)"
            + (f", although every candidate is blocked ({blocked})" if blocked else "")
            + evaluation.blocked_summary()
            + evaluation.kept_summary()
        )
        return command, Decision(
            action="failsafe"
            if blocked
            else ("nominal" if command == self._nominal else "correct"),
            command=command,
            current_command=self._command,
            predictions=(),
            correction=None,
            whatif=(option,),
            reactive_avoidance=False,
            reason=reason,
            timings_ms={"total": (time.perf_counter() - started) * 1e3},
        )

    # ------------------------------------------------------------------ control

    def _drive(self, observation: Observation) -> Command:
        """Pure pursuit of the command's lane line (the goal itself on the last stretch)."""
        speed, lane = self._command
        spot = self.robot.max_omega_radps if self.params.spot_turn_retreat else None
        return follow_lane(
            observation.robot,
            self._frame if self._route is None else self._route,
            self._goal,
            speed,
            lane,
            planner=self.config,
            model=self.robot_model,
            clip_at_goal=True,
            spot_turn_radps=spot,
        )

    def _mode(self, decision: Decision | None) -> Mode:
        if decision is not None and decision.action == "failsafe":
            return "failsafe"
        return "nominal" if self._command == self._nominal else "correct"

    def act(self, observation: Observation) -> PlannerOutput:
        """Re-plan every ``decision_every_steps`` control steps, then follow the command."""
        decision: Decision | None = None
        decision_ms: float | None = None
        started = time.perf_counter()
        self._sense(observation)
        if self._steps_done % self.config.decision_every_steps == 0:
            self._command, decision = self.choose(observation)
            decision_ms = (time.perf_counter() - started) * 1e3
            self._last_decision = decision
        self._steps_done += 1
        command = self._drive(observation)
        mode = self._mode(self._last_decision)
        evasion = self._evasion(observation)
        if evasion is not None:
            command, why = evasion
            mode = "failsafe"
            if decision is not None:
                decision = replace(
                    decision,
                    action="failsafe",
                    reason=f"safety layer: {why} (the choice was {decision.command}: "
                    f"{decision.reason})",
                )
        return PlannerOutput(
            command=command,
            mode=mode,
            decision=decision,
            decision_ms=decision_ms,
            learned=self._learned_now(observation, decision),
        )

    def _sense(self, observation: Observation) -> None:
        """Take in what the sensor gives at every step, decision or not (nothing here)."""

    def _evasion(self, observation: Observation) -> tuple[Command, str] | None:
        """The safety layer: away from anyone closer than ``evade_within_m``, at nominal speed.

        A planner whose rollouts all drive forward cannot back away from a person who walks
        at the robot (or appears next to it); this moves the robot straight away from the
        nearest such person instead, turning first if it must (a unicycle cannot go sideways).
        """
        evade_within_m = self.params.evade_within_m
        if evade_within_m is None or not observation.humans:
            return None
        robot = observation.robot
        offsets = np.array([robot.position - h.position for h in observation.humans])
        distances = np.hypot(offsets[:, 0], offsets[:, 1])
        nearest = int(np.argmin(distances))
        if distances[nearest] >= evade_within_m:
            return None
        away = offsets[nearest] / max(float(distances[nearest]), 1e-9)
        command = self._steering.command(robot, self._nominal[0] * away)
        why = (
            f"human {observation.humans[nearest].human_id} at {distances[nearest]:.2f} m "
            f"(< {evade_within_m:.2f} m): moving straight away"
        )
        return command, why

    def _learned_now(self, observation: Observation, decision: Decision | None) -> SampleBatch:
        return SampleBatch.empty()


class CvMpcPlanner(RolloutPlanner):
    """``cv-mpc``: constant-velocity prediction of the people in range, the rollout ranking."""

    name = "cv-mpc"


def passive_cone_deg(sensor: SensorConfig) -> float:
    """The passive-safety cone by sensor, deg: 90 (the half plane ahead of the motion), at
    most 5 deg inside the field of view's edge (24 deg for the 58 deg RGB-D camera)."""
    return max(1.0, min(90.0, sensor.fov_deg / 2.0 - 5.0))


#: Candidates whose attribute rows are computed together, in the order they are asked.
ROWS_PER_BATCH = 8

#: What a retreat's option says when a counterfactual library cannot judge it.
RETREAT_NOT_ASKED = (
    "a retreat: not asked of the local trees (the counterfactual library has no robot driving "
    "away from its goal), judged by the constant-velocity clearance check alone"
)


class TreeRecedingPlanner(RolloutPlanner, LearningPlanner):
    """``dt-rh``: the local trees judge every candidate the receding-horizon choice considers.

    Parameters
    ----------
    samples : SampleBatch
        Training data; a fresh monitor is fitted on them at every :meth:`reset`.
    grid : TrainingGrid
        The training grid (the lane set of the attributes).
    candidates : CandidateSet
        The commands chosen from.
    params : TreeRecedingParams
        The choice's parameters and the trees' (``judge``, ``judge_after_s``,
        ``max_questions``, ``label_horizon_s``); defaults in
        :class:`~interpnav.config.TreeRecedingParams`.
    monitor_config : MonitorConfig
        The local trees' parameters.
    sensing_range_m : float
        People this close are judged, m.
    learning : bool
        Online validation (Case 1 and 2) on, as the monitored planner's.
    library_kind : {"paper", "counterfactual"}
        The kind of the training library (``DatasetMetadata.library_kind``): "paper", the trees
        are asked about the situation the command leads to (the robot where the rollout puts
        it, in the lane); "counterfactual", about the robot's real geometry now with the
        command (see the module's docstring; retreats by the clearance check alone).
    sensor : SensorConfig
        The robot's sensor: with ``params.passive_safety`` None, the passive-safety limit is
        on exactly when it is not ideal (the ideal sensor sees everything, so nothing is
        hidden under it whatever the switch).
    human_radius_m : float
        A person's radius, m (the passive-safety limit).
    planner_config, robot, delta_th_m, dt_s, goal_tolerance_m, world_map, route
        As for :class:`RolloutPlanner`.
    """

    name = "dt-rh"
    params: TreeRecedingParams

    def __init__(
        self,
        samples: SampleBatch,
        grid: TrainingGrid,
        *,
        candidates: CandidateSet,
        params: TreeRecedingParams = TreeRecedingParams(),
        monitor_config: MonitorConfig = MonitorConfig(),
        sensing_range_m: float = WorldConfig.sensing_range_m,
        learning: bool = False,
        library_kind: LibraryKind = "paper",
        planner_config: PlannerConfig = PlannerConfig(),
        robot: RobotConfig = RobotConfig(),
        delta_th_m: float = WorldConfig.delta_th_m,
        dt_s: float = WorldConfig.dt_s,
        goal_tolerance_m: float = WorldConfig.goal_tolerance_m,
        world_map: Map | None = None,
        route: Route | None = None,
        sensor: SensorConfig = SensorConfig(),
        human_radius_m: float = HumanConfig.radius_m,
    ) -> None:
        super().__init__(
            candidates=candidates,
            params=params,
            planner_config=planner_config,
            robot=robot,
            delta_th_m=delta_th_m,
            dt_s=dt_s,
            goal_tolerance_m=goal_tolerance_m,
            world_map=world_map,
            route=route,
            perception_delay_s=sensor.latency_s,
        )
        if len(samples) == 0:
            raise InterpnavError("the dt-rh planner needs training samples, got none")
        rest = params.rest_at_contact
        if rest is None:
            rest = self.world_map is not None or params.rest_at_contact_m is not None
        if not rest:
            self.params = replace(params, rest_at_contact_m=None)
        elif params.rest_at_contact_m is None:
            self.params = replace(params, rest_at_contact_m=robot.radius_m + human_radius_m)
        self.library_kind: LibraryKind = library_kind
        #: "teleport" (the paper's library) or "command" (a counterfactual one).
        self.query_mode = query_mode_of(library_kind)
        self.samples = samples
        self.grid = grid
        self.monitor_config = monitor_config
        self.sensing_range_m = sensing_range_m
        self.learning = learning
        self.learned = SampleBatch.empty()
        self.monitor: InterferenceMonitor | None = None
        self._validator: OnlineValidator | None = None
        #: Per person of the last decision: was its prediction made from the robot's own state
        #: (a candidate in the current lane, judged now)? Only those feed Case 2.
        self._judged_now: list[bool] = []
        wanted = params.passive_safety if params.passive_safety is not None else True
        #: The speed limit from what the robot cannot see; None when off.
        self.passive: PassiveSafety | None = (
            PassiveSafety(
                robot_radius_m=robot.radius_m,
                human_radius_m=human_radius_m,
                decel_mps2=robot.max_accel_mps2,
                period_s=planner_config.decision_every_steps * dt_s,
                memory_s=params.passive_memory_s,
                hidden_speed_mps=params.hidden_speed_mps,
                cone_deg=params.passive_cone_deg
                if params.passive_cone_deg is not None
                else passive_cone_deg(sensor),
                world_map=self.world_map,
                people_hide=params.passive_people_hide,
            )
            if wanted and not sensor.is_ideal
            else None
        )

    def reset(self, observation: Observation, rng: np.random.Generator) -> None:
        """Fit a fresh monitor (seeded from ``rng``) and start with the nominal command."""
        super().reset(observation, rng)
        if self.passive is not None:
            self.passive.reset()
        data = SampleBatch.concatenate([self.samples, self.learned])
        self.monitor = InterferenceMonitor.from_config(
            self.monitor_config,
            sensing_range_m=self.sensing_range_m,
            random_state=rng,
            query=self.query_mode,
        ).fit(data, self.grid)
        self._validator = (
            self.validator_factory(
                self.monitor,
                delta_th_m=self.delta_th_m,
                label_horizon_s=self.params.label_horizon_s,
            )
            if self.learning
            else None
        )

    def _sense(self, observation: Observation) -> None:
        """The visibility memory takes in the step's scan (with passive safety on)."""
        if self.passive is not None:
            self.passive.observe(observation)

    def motion_directions(self, observation: Observation, paths: Rollouts) -> FloatArray:
        """Each candidate's direction of motion while it could still brake, world frame, rad,
        shape (n,).

        A unicycle driving forward moves along its heading (the centre of its view): it turns
        into a lane as it goes, looking where it turns, and the next decision judges the new
        heading with a new scan; a unicycle's retreat (which brakes, turns round and drives
        back) along its lane line backwards. An omnidirectional robot goes where its rollout
        is after a second, along the lane line (backwards for a retreat) when that is not 5 cm
        away.
        """
        m = min(paths.positions.shape[1], max(1, round(1.0 / self.dt_s))) - 1
        start = self._frame.to_frame(observation.robot.position)
        moved = paths.positions[:, m] - start[None, :]
        angle = np.arctan2(moved[:, 1], moved[:, 0]) + self._frame.angle
        lane_angle = self.lane_frame_now(observation).angle
        backwards = self.commands[:, 0] < 0.0
        along = lane_angle + np.where(backwards, math.pi, 0.0)
        direction = np.where(np.hypot(moved[:, 0], moved[:, 1]) >= 0.05, angle, along)
        if self.robot_model == "unicycle":
            direction = np.where(backwards, along, observation.robot.heading)
        return np.asarray(direction, dtype=np.float64)

    def passive_check(
        self, observation: Observation, evaluation: Evaluation
    ) -> tuple[BoolArray, SpeedLimits] | None:
        """Which candidates the passive-safety limit lets through, and the limits (None: off).

        A candidate passes when its speed is at most the limit along its direction of motion;
        a stop always passes (at rest, a contact is the other's).
        """
        if self.passive is None:
            return None
        directions = self.motion_directions(observation, evaluation.held)
        limits = self.passive.limits(observation.time, observation.robot.position, directions)
        speed = np.abs(self.commands[:, 0])
        ok = (speed <= np.maximum(limits.limit_mps, 0.0) + 1e-9) | (speed == 0.0)
        return np.asarray(ok, dtype=np.bool_), limits

    def _learned_now(self, observation: Observation, decision: Decision | None) -> SampleBatch:
        if self._validator is None:
            return SampleBatch.empty()
        if decision is not None:
            # Case 2 looks at predictions made from the robot's own state only.
            own = [
                p
                for p, at_once in zip(decision.predictions, self._judged_now, strict=False)
                if at_once
            ]
            self._validator.consider(observation.time, own)
        batch = self._validator.observe(
            observation.time,
            observation.robot,
            observation.humans,
            self.lane_frame_now(observation),
        )
        self._keep(batch)
        return batch

    # ------------------------------------------------------------------ judging

    def judge_rows(
        self, observation: Observation, paths: Rollouts, candidates: list[int]
    ) -> dict[int, tuple[FloatArray, float]]:
        """Attribute rows of every person for each of ``candidates``, and the time judged at.

        What the local trees are asked about each candidate (a stage of :meth:`choose`, public
        so that a profiler can time it on the instance). One array computation for all of them
        (a decision asks up to ``max_questions`` candidates, and a call per candidate cost more
        than the arithmetic).

        Parameters
        ----------
        observation : Observation
            What the robot sees now.
        paths : Rollouts
            The candidates' rollouts (:meth:`evaluate`'s).
        candidates : list of int
            Indices into the planner's ``commands``.

        Returns
        -------
        dict of int to (array of shape (n_people, 8), float)
            Per candidate: each person's attribute row, and the time ahead it is judged at, s.
        """
        chosen = np.asarray(candidates, dtype=np.int64)
        humans = observation.humans
        n = len(humans)
        lanes_frame = self.lane_frame_now(observation)
        if self.query_mode == "command":
            # The counterfactual library's question: the real robot now, tracking (v, lane).
            when = np.zeros(chosen.size)
            rows = command_rows(
                observation.robot,
                humans,
                self.commands[chosen],
                lanes_m=self.grid.lanes,
                library_kind=self.library_kind,
                frame=lanes_frame,
            )
        else:
            speed = self.commands[chosen, 0]
            lane = self.commands[chosen, 1]
            # Judged once the rollout holds the lane (now, if it does already), at most after
            # judge_after_s.
            settled = np.abs(self._lateral_m(paths.positions[chosen]) - lane[:, None]) < 0.05
            start = self._frame.to_frame(observation.robot.position)
            when = np.where(
                np.abs(float(self._lateral_m(start)) - lane) < 0.05,
                0.0,
                np.where(
                    settled.any(axis=1),
                    np.minimum(
                        (np.argmax(settled, axis=1) + 1) * self.dt_s, self.params.judge_after_s
                    ),
                    self.params.judge_after_s,
                ),
            )
            step = np.clip(
                np.rint(when / self.dt_s).astype(np.int64) - 1, 0, paths.positions.shape[1] - 1
            )
            position = np.where(
                (when == 0.0)[:, None], start[None, :], paths.positions[chosen, step]
            )
            direction = np.array([math.cos(lanes_frame.angle), math.sin(lanes_frame.angle)])
            human_positions = np.array([h.position for h in humans])
            human_velocities = np.array([h.velocity for h in humans])
            rows = attributes_batch(
                np.repeat(self._frame.to_world(position), n, axis=0),
                np.repeat(speed[:, None] * direction[None, :], n, axis=0),
                # A retreat drives the lane the other way round.
                np.repeat(lanes_frame.angle + np.where(speed < 0, math.pi, 0.0), n),
                # Each person extrapolated to the moment judged (the one constant-velocity
                # predictor, as the clearance check's).
                constant_velocity(human_positions, human_velocities, when).reshape(-1, 2),
                np.tile(human_velocities, (chosen.size, 1)),
                self.grid.lanes,
                lanes_frame,
            )
        return {
            candidate: (rows[k * n : (k + 1) * n], float(when[k]))
            for k, candidate in enumerate(candidates)
        }

    def _unasked_retreat(self, command: tuple[float, float], observation: Observation) -> bool:
        """A retreat the trees are not asked about (a counterfactual library, people in range)."""
        return self.query_mode == "command" and command[0] < 0.0 and bool(observation.humans)

    def choose(self, observation: Observation) -> tuple[tuple[float, float], Decision | None]:
        """Ask the trees about the candidates in the ``cv-mpc`` order; take the first clear one."""
        assert self.monitor is not None
        started = time.perf_counter()
        # Judged by the trees alone, the candidates are asked in progress order only.
        evaluation = self.evaluate(observation, by_clearance=self.params.judge == "trees+cv")
        passive = self.passive_check(observation, evaluation)
        passive_text = ""
        passive_record: dict[str, object] | None = None
        if passive is not None:
            ok, limits = passive
            order = evaluation.order
            dropped = int(np.count_nonzero(~ok))
            if dropped:
                # The candidate the robot would have taken: the best one dropped for its speed
                # if it came first, else the best one dropped (whose limit holds the speed).
                wanted = int(order[~ok[order]][0])
                assert self.passive is not None
                passive_text, passive_record = self.passive.explain(
                    limits, wanted, observation, dropped=dropped, total=len(ok)
                )
                # Too fast ranks after every candidate slow enough, in the ranking's order.
                evaluation = replace(
                    evaluation, order=np.concatenate([order[ok[order]], order[~ok[order]]])
                )
        order = evaluation.order
        worst = evaluation.worst_clearance_m
        per_person = evaluation.clearance_by_person_m
        paths = evaluation.held
        humans = observation.humans
        ids = [int(h.human_id) for h in humans]
        required = self.required_clearance_m
        options: list[WhatIfOption] = []
        rejecters: list[int] = []  # people (index) who rejected a candidate, latest first
        questions = 0
        chosen: WhatIfOption | None = None
        judged: dict[int, tuple[FloatArray, float]] = {}  # candidate: rows, time judged at
        self._judged_now = [False] * len(humans)
        for rank, candidate in enumerate(order.tolist()):
            command = (float(self.commands[candidate, 0]), float(self.commands[candidate, 1]))
            nearest = int(np.argmin(per_person[candidate])) if humans else None
            clearance = float(worst[candidate])
            cv_ok = clearance >= required - 1e-9
            check = dict(
                clearance_m=clearance if math.isfinite(clearance) else None,
                required_clearance_m=required if self.params.judge == "trees+cv" else None,
                nearest_human_id=ids[nearest] if nearest is not None else None,
            )
            if passive is not None and not passive[0][candidate]:
                # Too fast ranks after every candidate slow enough: all the rest are too.
                limit = float(passive[1].limit_mps[candidate])
                options.append(
                    WhatIfOption(
                        command=command,
                        admissible=False,
                        cost=float(rank),
                        predictions=(),
                        note=f"passive safety: {abs(command[0]):g} m/s is faster than the "
                        f"{max(limit, 0.0):.2f} m/s the robot can stop from before a person "
                        "stepping out of unseen space reaches it",
                        **check,  # type: ignore[arg-type]
                    )
                )
                break
            blocked = evaluation.blocked(candidate)
            if blocked:
                # Blocked candidates rank after every free one: all the rest are blocked too.
                options.append(
                    WhatIfOption(
                        command=command,
                        admissible=False,
                        cost=float(rank),
                        predictions=(),
                        note=blocked,
                        **check,  # type: ignore[arg-type]
                    )
                )
                break
            if self.params.judge == "trees+cv" and not cv_ok:
                # The order is safest first: no later candidate passes the check either.
                break
            if self._unasked_retreat(command, observation):
                # A retreat lies outside the counterfactual library's commands: the clearance
                # check (passed above) judges it alone; with the trees alone nothing does.
                retreat = WhatIfOption(
                    command=command,
                    admissible=self.params.judge == "trees+cv",
                    cost=float(rank),
                    predictions=(),
                    note=(
                        RETREAT_NOT_ASKED
                        if self.params.judge == "trees+cv"
                        else "a retreat: not asked of the local trees (the counterfactual "
                        "library has no robot driving away from its goal) and no clearance "
                        "check to judge it"
                    ),
                    **check,  # type: ignore[arg-type]
                )
                options.append(retreat)
                if retreat.admissible:
                    chosen = retreat
                    break
                continue
            if questions + len(humans) > self.params.max_questions and options:
                break
            if humans and candidate not in judged:
                judged.update(
                    self.judge_rows(
                        observation, paths, order[rank : rank + ROWS_PER_BATCH].tolist()
                    )
                )
            rows, when = judged[candidate] if humans else (None, 0.0)
            asked: dict[int, Prediction] = {}
            blocker: int | None = None
            for j in [*rejecters, *(j for j in range(len(humans)) if j not in rejecters)]:
                assert rows is not None
                asked[j] = self.monitor.judge(rows[j : j + 1], [ids[j]])[0]
                questions += 1
                if asked[j].interfering:
                    blocker = j
                    break
            if blocker is None:
                chosen = WhatIfOption(
                    command=command,
                    admissible=True,
                    cost=float(rank),
                    predictions=tuple(asked[j] for j in range(len(humans))),
                    **check,  # type: ignore[arg-type]
                )
                self._judged_now = [when == 0.0] * len(humans)
                options.append(chosen)
                break
            options.append(
                WhatIfOption(
                    command=command,
                    admissible=False,
                    cost=float(rank),
                    predictions=tuple(asked.values()),
                    **check,  # type: ignore[arg-type]
                )
            )
            if blocker in rejecters:
                rejecters.remove(blocker)
            rejecters.insert(0, blocker)
        timings = {"total": (time.perf_counter() - started) * 1e3}
        n_clear = int(np.count_nonzero(worst >= required - 1e-9))
        clear_count = f"; {n_clear} of {len(worst)} candidates keep {required:g} m"
        checked = (
            (f"{clear_count} under constant velocity" if self.params.judge == "trees+cv" else "")
            + evaluation.blocked_summary()
            + evaluation.kept_summary()
        )
        if passive_text:
            checked += f"; {passive_text}"
        if chosen is not None:
            reason = (
                "the best candidate (safety, progress, least change) that every person's local "
                "tree predicts non-interfering"
                + (
                    " and whose constant-velocity clearance suffices"
                    if self.params.judge == "trees+cv"
                    else ""
                )
            )
            if self._unasked_retreat(chosen.command, observation):
                reason = (
                    "the best candidate (safety, progress, least change) whose "
                    f"constant-velocity clearance suffices: {chosen.note}"
                )
            elif chosen.note:
                reason = f"{reason} ({chosen.note})"
            action: Literal["nominal", "correct"] = (
                "nominal" if chosen.command == self._nominal and not options[:-1] else "correct"
            )
            return chosen.command, Decision(
                action=action,
                command=chosen.command,
                current_command=self._command,
                predictions=chosen.predictions,
                correction=None,
                whatif=tuple(options),
                reactive_avoidance=False,
                reason=reason + checked,
                timings_ms=timings,
                passive_safety=passive_record,
            )
        # Safety fallback: nothing is clear; the safest candidate by clearance.
        if self.params.judge == "trees+cv":
            best = int(order[0])
        else:  # the trees alone: yield, the slowest candidate in the current lane
            best = int(
                np.lexsort(
                    (np.abs(self.commands[:, 1] - self._command[1]), np.abs(self.commands[:, 0]))
                )[0]
            )
        command = (float(self.commands[best, 0]), float(self.commands[best, 1]))
        if self.params.judge == "trees+cv":
            reason = (
                f"no candidate is cleared by every local tree and the clearance check "
                f"({questions} questions asked); the safest by constant-velocity clearance"
                + evaluation.rest_summary(best)
            )
        else:
            reason = (
                f"no candidate is cleared by every local tree ({questions} questions asked); "
                "the slowest in the current lane"
            )
        nearest = int(np.argmin(per_person[best])) if humans else None
        fallback = WhatIfOption(
            command=command,
            admissible=False,
            cost=float(np.flatnonzero(order == best)[0]),
            predictions=(),
            clearance_m=float(worst[best]) if math.isfinite(float(worst[best])) else None,
            required_clearance_m=required,
            nearest_human_id=ids[nearest] if nearest is not None else None,
            fallback=True,
            note=evaluation.blocked(best),
        )
        predictions = options[-1].predictions if options else ()
        return command, Decision(
            action="failsafe",
            command=command,
            current_command=self._command,
            predictions=predictions,
            correction=None,
            whatif=(*options, fallback),
            reactive_avoidance=False,
            reason=reason + checked,
            timings_ms=timings,
            passive_safety=passive_record,
        )
