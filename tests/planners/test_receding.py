"""The receding-horizon planners' choices on hand-made situations, and their explanations."""

from __future__ import annotations

import functools
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from interpnav.config import (
    PlannerConfig,
    RecedingParams,
    RobotConfig,
    SensorConfig,
    TreeRecedingParams,
)
from interpnav.geometry import Map, Route, box_polygon
from interpnav.io import load
from interpnav.monitor import Decision
from interpnav.planners.receding import CvMpcPlanner, TreeRecedingPlanner
from interpnav.planners.rollout import CandidateSet
from interpnav.types import InterpnavError, Observation, RobotState, SampleBatch, TrackedHuman

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "experiments"))
from _closed_loop import small_library_path

DELTA_TH_M = 1.5
REQUIRED_M = DELTA_TH_M + 0.2
GOAL = np.array([14.0, 0.0])


@functools.cache
def _samples() -> tuple[SampleBatch, object]:
    dataset = load(small_library_path())
    return dataset.samples, dataset.metadata.grid


def _observation(*people: tuple[float, float, float, float], speed: float = 0.6) -> Observation:
    humans = tuple(
        TrackedHuman(human_id=i, position=np.array([x, y]), velocity=np.array([vx, vy]))
        for i, (x, y, vx, vy) in enumerate(people)
    )
    return Observation(
        time=0.0,
        robot=RobotState(position=np.zeros(2), heading=0.0, velocity=np.array([speed, 0.0])),
        humans=humans,
        start=np.zeros(2),
        goal=GOAL,
    )


def _cv_mpc() -> CvMpcPlanner:
    return CvMpcPlanner(candidates=CandidateSet.fine(), robot=RobotConfig(), delta_th_m=DELTA_TH_M)


def _dt_rh(
    world_map: Map | None = None, sensor: SensorConfig = SensorConfig(), **options: object
) -> TreeRecedingPlanner:
    samples, grid = _samples()
    return TreeRecedingPlanner(
        samples,
        grid,  # type: ignore[arg-type]
        candidates=CandidateSet.fine(),
        delta_th_m=DELTA_TH_M,
        params=TreeRecedingParams(**options),  # type: ignore[arg-type]
        world_map=world_map,
        sensor=sensor,
    )


#: One person crossing from the left 3 m ahead; one head-on on the robot's line; two crossing
#: from both sides at once.
CROSSING = ((3.0, 2.5, 0.0, -1.0),)
HEAD_ON = ((6.0, 0.0, -1.0, 0.0),)
BOTH_SIDES = ((3.0, 2.5, 0.0, -1.0), (3.5, -2.5, 0.0, 1.0))
SITUATIONS = {"crossing": CROSSING, "head-on": HEAD_ON, "both-sides": BOTH_SIDES}


def _clearance(
    planner: CvMpcPlanner, observation: Observation, command: tuple[float, float]
) -> float:
    evaluation = planner.evaluate(observation)
    index = int(np.flatnonzero((planner.commands == command).all(axis=1))[0])
    return float(evaluation.worst_clearance_m[index])


def test_cv_mpc_keeps_its_nominal_command_when_nobody_is_near() -> None:
    planner = _cv_mpc()
    observation = _observation((12.0, 4.9, 0.0, 1.0))
    planner.reset(observation, np.random.default_rng(0))
    command, decision = planner.choose(observation)
    assert command == (0.6, 0.0) and decision is None


@pytest.mark.parametrize("situation", sorted(SITUATIONS))
def test_cv_mpc_choice_is_the_safest_with_the_most_progress(situation: str) -> None:
    planner = _cv_mpc()
    observation = _observation(*SITUATIONS[situation])
    planner.reset(observation, np.random.default_rng(0))
    command, _ = planner.choose(observation)
    # The straight nominal command runs into each of these people.
    assert _clearance(planner, observation, (0.6, 0.0)) < DELTA_TH_M
    assert _clearance(planner, observation, command) >= REQUIRED_M
    if situation == "head-on":
        # Nobody can stop out of a head-on walker's way: the robot leaves the line.
        assert abs(command[1]) >= 1.5
    evaluation = planner.evaluate(observation)
    safe = evaluation.worst_clearance_m >= REQUIRED_M - 1e-9
    best_progress = np.round(np.minimum(evaluation.progress_m[safe], 0.6 * 4.0), 2).max()
    chosen = int(np.flatnonzero((planner.commands == command).all(axis=1))[0])
    assert round(min(evaluation.progress_m[chosen], 2.4), 2) == pytest.approx(best_progress)


@pytest.mark.parametrize("situation", sorted(SITUATIONS))
def test_dt_rh_chooses_a_command_its_trees_and_the_check_clear(situation: str) -> None:
    planner = _dt_rh()
    observation = _observation(*SITUATIONS[situation])
    planner.reset(observation, np.random.default_rng(0))
    command, decision = planner.choose(observation)
    assert isinstance(decision, Decision)
    assert decision.command == command
    people = {h.human_id for h in observation.humans}
    chosen = decision.whatif[-1]
    # Each situation has a way out that the trees and the check clear (the fail-safe, when
    # none has, is the next test's).
    assert decision.action == "correct"
    assert chosen.admissible and chosen.command == command
    # Every person is named with the rule of the leaf that clears the command.
    assert {p.human_id for p in chosen.predictions} == people
    assert all(not p.interfering for p in chosen.predictions)
    text = chosen.render()
    for p in chosen.predictions:
        assert f"human {p.human_id} not interfering because {p.explanation.render()}" in text
    assert chosen.clearance_m is not None and chosen.clearance_m >= REQUIRED_M - 1e-9
    # Every rejected candidate before it names who was predicted interfering and why.
    for rejected in decision.whatif[:-1]:
        assert not rejected.admissible
        blockers = [p for p in rejected.predictions if p.interfering]
        assert len(blockers) == 1 and blockers[0].human_id in people
        assert f"human {blockers[0].human_id} interfering because" in rejected.render()
    # The decision serializes with its explanations.
    record = decision.to_dict()
    assert record["whatif"][-1]["admissible"] and record["whatif"][-1]["text"] == text


def test_dt_rh_fails_safe_to_the_safest_when_no_candidate_is_cleared() -> None:
    # A library in which every sample interferes: no tree clears any candidate.
    samples, grid = _samples()
    everything = SampleBatch.from_attributes(samples.attributes, np.ones(len(samples), bool))
    planner = TreeRecedingPlanner(
        everything,
        grid,  # type: ignore[arg-type]
        candidates=CandidateSet.fine(),
        delta_th_m=DELTA_TH_M,
    )
    observation = _observation(*HEAD_ON)
    planner.reset(observation, np.random.default_rng(0))
    command, decision = planner.choose(observation)
    assert decision is not None and decision.action == "failsafe"
    assert decision.reason.startswith("no candidate is cleared by every local tree and the")
    *rejected, fallback = decision.whatif
    assert rejected and not any(o.admissible for o in rejected)
    assert all(any(p.interfering for p in o.predictions) for o in rejected if o.predictions)
    assert fallback.fallback and not fallback.admissible and fallback.command == command
    # The first of the ranking (safety, then progress) by constant-velocity clearance alone,
    # and that one keeps the required clearance here.
    evaluation = planner.evaluate(observation)
    best = int(evaluation.order[0])
    assert command == tuple(planner.commands[best])
    assert fallback.clearance_m == pytest.approx(evaluation.worst_clearance_m[best])
    assert fallback.clearance_m >= REQUIRED_M


def test_dt_rh_trees_alone_skip_the_clearance_check() -> None:
    planner = _dt_rh(judge="trees")
    observation = _observation(*HEAD_ON)
    planner.reset(observation, np.random.default_rng(0))
    _, decision = planner.choose(observation)
    assert decision is not None
    assert all(o.required_clearance_m is None for o in decision.whatif)


def test_dt_rh_same_seed_same_choices() -> None:
    observation = _observation(*BOTH_SIDES)
    runs = []
    for _ in range(2):
        planner = _dt_rh()
        planner.reset(observation, np.random.default_rng(7))
        _, decision = planner.choose(observation)
        assert decision is not None
        runs.append([(o.command, o.admissible) for o in decision.whatif])
    assert runs[0] == runs[1]


def test_dt_rh_bounds_its_questions() -> None:
    planner = _dt_rh(max_questions=3)
    crowd = tuple((2.0 + 0.5 * k, 2.0, 0.0, -1.0) for k in range(6))
    observation = _observation(*crowd)
    planner.reset(observation, np.random.default_rng(0))
    _, decision = planner.choose(observation)
    assert decision is not None
    asked = sum(len(o.predictions) for o in decision.whatif)
    assert asked <= 3 + len(crowd)  # the first candidate is always asked in full


def test_bad_parameters_are_named() -> None:
    _, grid = _samples()
    with pytest.raises(InterpnavError, match="judge"):
        TreeRecedingParams(judge="vote")  # type: ignore[arg-type]
    with pytest.raises(InterpnavError, match="horizon_s"):
        RecedingParams(horizon_s=0.0)
    with pytest.raises(InterpnavError, match="horizon_s >= dt_s"):
        CvMpcPlanner(candidates=CandidateSet.fine(), params=RecedingParams(horizon_s=0.05))
    with pytest.raises(InterpnavError, match="samples"):
        TreeRecedingPlanner(SampleBatch.empty(), grid, candidates=CandidateSet.fine())  # type: ignore[arg-type]


def test_cv_mpc_drives_the_chosen_lane_with_pure_pursuit() -> None:
    planner = CvMpcPlanner(
        candidates=CandidateSet.fine(), planner_config=PlannerConfig(), delta_th_m=DELTA_TH_M
    )
    observation = _observation(*HEAD_ON)
    planner.reset(observation, np.random.default_rng(0))
    output = planner.act(observation)
    command, _ = planner.choose(observation)
    # The unicycle turns towards the chosen lane: the turn rate has the lane's sign.
    assert output.mode == "correct"
    assert math.copysign(1.0, output.command.turn_rate) == math.copysign(1.0, command[1])


def test_rest_at_contact_brakes_for_a_contact_it_cannot_escape_and_says_so() -> None:
    # A walker 2.6 m ahead comes straight at the robot (1 m/s) at 1.2 m/s: every candidate
    # falls short of delta_th + margin.
    observation = _observation((2.6, 0.0, -1.2, 0.0), speed=1.0)
    plain, resting = _dt_rh(), _dt_rh(rest_at_contact_m=0.65)
    for planner in (plain, resting):
        planner.reset(observation, np.random.default_rng(0))
    plain_command, before = plain.choose(observation)
    command, decision = resting.choose(observation)
    assert before is not None and decision is not None
    assert before.action == decision.action == "failsafe"
    evaluation = resting.evaluate(observation)
    touch_s, window_s = evaluation.moving_contact_s, evaluation.rest_window_s
    assert touch_s is not None and window_s is not None
    index = {(float(v), float(lane)): i for i, (v, lane) in enumerate(resting.commands)}
    # Each candidate's window: one decision period (0.1 s) and the stop, at 1 m/s^2, from its
    # own speed then: 1.1 m/s speeding up to 1.2, 1.0 holding it, 0.9 braking to a stop.
    assert window_s[index[(1.2, -2.5)]] == pytest.approx(1.2)
    assert window_s[index[(1.0, 0.0)]] == pytest.approx(1.1)
    assert window_s[index[(0.0, 0.0)]] == pytest.approx(1.0)
    # The plain fallback swerves at full speed, the largest clearance, and is predicted to
    # touch the walker while moving 0.9 s ahead; a stop is not (it is at rest by 1 s, the
    # walker arrives later).
    assert plain_command == (1.2, -2.5)
    assert touch_s[index[plain_command]] == pytest.approx(0.9)
    assert math.isinf(touch_s[index[(0.0, 0.0)]])
    # With the option the choice touches no one while moving within the window, and the
    # clearance decides among those: a slower swerve.
    assert math.isinf(touch_s[index[command]]) and command[0] < plain_command[0]
    assert "no contact predicted while moving within 1.0 s" in decision.reason
    assert "while moving" not in before.reason


def test_rest_at_contact_is_on_in_a_map_and_off_in_open_space_unless_forced() -> None:
    from interpnav.config import HumanConfig

    wall = Map([box_polygon(-5.0, 3.0, 20.0, 3.2)])
    contact_m = RobotConfig().radius_m + HumanConfig().radius_m
    assert _dt_rh(None).params.rest_at_contact_m is None
    assert _dt_rh(wall).params.rest_at_contact_m == pytest.approx(contact_m)
    assert _dt_rh(None, rest_at_contact=True).params.rest_at_contact_m == pytest.approx(contact_m)
    assert _dt_rh(wall, rest_at_contact=False).params.rest_at_contact_m is None
    # An explicit distance is kept (and switches it on), unless it is forced off.
    assert _dt_rh(None, rest_at_contact_m=0.8).params.rest_at_contact_m == 0.8
    assert (
        _dt_rh(None, rest_at_contact_m=0.8, rest_at_contact=False).params.rest_at_contact_m is None
    )


def test_under_a_late_sensor_the_rest_window_waits_for_the_people_it_sees() -> None:
    from interpnav.config import sensor_profile

    lidar = sensor_profile("lidar")
    wall = Map([box_polygon(-5.0, 3.0, 20.0, 3.2)])
    late, ideal = _dt_rh(wall, lidar), _dt_rh(wall, SensorConfig())
    assert late.perception_delay_s == lidar.latency_s == pytest.approx(0.1)
    assert ideal.perception_delay_s == 0.0
    observation = _observation((3.0, 1.0, -1.2, 0.5), speed=1.0)
    # The rest-at-contact window of the stop: decision period + latency + the stop from the
    # 0.9 m/s it has after the period, at 1 m/s^2.
    for planner in (late, ideal):
        planner.reset(observation, np.random.default_rng(0))
    stop = int(np.flatnonzero((late.commands[:, 0] == 0.0) & (late.commands[:, 1] == 0.0))[0])
    late_window, ideal_window = (p.evaluate(observation).rest_window_s for p in (late, ideal))
    assert late_window is not None and ideal_window is not None
    assert late_window[stop] == pytest.approx(1.1)
    assert ideal_window[stop] == pytest.approx(1.0)
    np.testing.assert_allclose(late_window - ideal_window, 0.1)


def test_cv_mpc_from_the_registry_waits_for_the_latency_too() -> None:
    from interpnav.config import sensor_profile
    from interpnav.planners.registry import PlannerContext, build_planner

    lidar = sensor_profile("lidar")
    wall = Map([box_polygon(-5.0, 3.0, 20.0, 3.2)])
    late = build_planner("cv-mpc/rest-at-contact", PlannerContext(map=wall, sensor=lidar))
    ideal = build_planner("cv-mpc/rest-at-contact", PlannerContext(map=wall))
    assert isinstance(late, CvMpcPlanner) and isinstance(ideal, CvMpcPlanner)
    assert late.perception_delay_s == lidar.latency_s == pytest.approx(0.1)
    assert ideal.perception_delay_s == 0.0
    observation = _observation((3.0, 1.0, -1.2, 0.5), speed=1.0)
    for planner in (late, ideal):
        planner.reset(observation, np.random.default_rng(0))
    late_window, ideal_window = (p.evaluate(observation).rest_window_s for p in (late, ideal))
    assert late_window is not None and ideal_window is not None
    # Every candidate's window, the stop's too, is the latency longer.
    np.testing.assert_allclose(late_window - ideal_window, lidar.latency_s)


def test_a_negative_perception_delay_is_refused() -> None:
    with pytest.raises(InterpnavError, match=r"perception_delay_s >= 0, got -0\.1"):
        CvMpcPlanner(candidates=CandidateSet.fine(max_speed_mps=1.2), perception_delay_s=-0.1)


def _l_corridor(turn: float) -> tuple[Map, Route]:
    """An L-shaped corridor 3.8 m wide: east along y = 0 to x = 10, then north (``turn`` = 1)
    or south (-1) to the goal 12 m on; its route is the centre line."""

    def box(x0: float, y0: float, x1: float, y1: float) -> list[tuple[float, float]]:
        low, high = sorted((turn * y0, turn * y1))
        return box_polygon(x0, low, x1, high)

    walls = Map(
        [
            box(-3.0, -2.1, 12.1, -1.9),  # the outer wall of the first leg
            box(11.9, -1.9, 12.1, 15.0),  # the outer wall of the second leg
            box(-3.0, 1.9, 8.1, 2.1),  # the inner walls
            box(7.9, 2.1, 8.1, 15.0),
        ]
    )
    return walls, Route(np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 12.0 * turn]]))


def _bend_outside(turn: float) -> CvMpcPlanner:
    walls, route = _l_corridor(turn)
    return CvMpcPlanner(
        candidates=CandidateSet.fine(),
        params=RecedingParams(bend_outside_passage_m=5.0),
        delta_th_m=DELTA_TH_M,
        world_map=walls,
        route=route,
    )


def _at(x: float, y: float, turn: float = 1.0) -> Observation:
    return Observation(
        time=0.0,
        robot=RobotState(position=np.array([x, y]), heading=0.0, velocity=np.array([0.6, 0.0])),
        humans=(),
        start=np.zeros(2),
        goal=np.array([10.0, 12.0 * turn]),
    )


def test_the_route_turns_by_the_sum_of_its_heading_changes_in_the_arc_range() -> None:
    route = Route(np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 5.0], [15.0, 5.0]]))
    assert route.turn_rad(9.0, 11.0) == pytest.approx(math.pi / 2)  # the left turn at 10 m
    assert route.turn_rad(0.0, 30.0) == pytest.approx(0.0)  # then the right turn at 15 m
    assert route.turn_rad(12.0, 14.0) == 0.0
    assert Route(np.array([[0.0, 0.0], [5.0, 0.0]])).turn_rad(-10.0, 10.0) == 0.0


def test_kept_lane_critic_ranks_forward_candidates_by_their_distance_from_the_lane() -> None:
    from interpnav.planners.rollout import CandidateScores, KeptLaneCritic

    commands = np.array([[0.6, 0.0], [0.6, -1.5], [1.2, -1.0], [0.0, -1.5], [-0.6, -1.5]])
    n = len(commands)
    scores = CandidateScores(
        commands=commands, worst_clearance_m=np.full(n, 9.0), progress_m=np.zeros(n)
    )
    key = KeptLaneCritic(kept_lane_m=-1.5).key(scores)
    np.testing.assert_allclose(key[:3], [1.5, 0.0, 0.5])
    # A stop or a retreat in the lane kept ranks after every forward candidate.
    assert np.isinf(key[3:]).all()


@pytest.mark.parametrize("turn", [1.0, -1.0])
def test_near_a_bend_the_lane_kept_is_by_its_outer_wall(turn: float) -> None:
    planner = _bend_outside(turn)
    near = _at(6.0, 0.0, turn)
    planner.reset(near, np.random.default_rng(0))
    lane, passage = planner.kept_lane(near, None)
    # The outer wall 1.9 m away, less the robot's 0.3 m and the 0.1 m margin: 1.5 m out, on
    # the right of a left turn and the left of a right one.
    assert lane == -1.5 * turn
    assert passage == pytest.approx(3.8, abs=0.051)
    # The bend farther than the horizon at top speed (4 s x 1.2 m/s): nothing kept.
    assert planner.kept_lane(_at(2.0, 0.0, turn), None) == (None, None)
    # The last stretch, the goal within 0.6 m/s x 4 s: nothing kept.
    assert planner.kept_lane(_at(10.0, 10.5 * turn, turn), None) == (None, None)


def test_a_nominal_speed_that_is_no_candidate_speed_keeps_a_lane_too() -> None:
    walls, route = _l_corridor(1.0)
    planner = CvMpcPlanner(
        candidates=CandidateSet.fine(),
        params=RecedingParams(bend_outside_passage_m=5.0),
        planner_config=PlannerConfig(nominal_speed_mps=0.65),
        delta_th_m=DELTA_TH_M,
        world_map=walls,
        route=route,
    )
    assert 0.65 not in planner.commands[:, 0]
    observation = _at(6.0, 0.0)
    planner.reset(observation, np.random.default_rng(0))
    assert planner.kept_lane(observation, None)[0] == -1.5


def test_no_lane_is_kept_on_a_straight_route_or_without_the_option() -> None:
    straight = CvMpcPlanner(
        candidates=CandidateSet.fine(),
        params=RecedingParams(bend_outside_passage_m=5.0),
        world_map=_l_corridor(1.0)[0],
    )
    observation = _at(6.0, 0.0)
    straight.reset(observation, np.random.default_rng(0))
    assert straight.kept_lane(observation, None) == (None, None)
    walls, route = _l_corridor(1.0)
    plain = CvMpcPlanner(candidates=CandidateSet.fine(), world_map=walls, route=route)
    plain.reset(observation, np.random.default_rng(0))
    assert plain.kept_lane(observation, None) == (None, None)


def test_near_a_bend_with_nobody_near_the_robot_keeps_to_its_outside_and_says_so() -> None:
    observation = _at(6.0, 0.0)
    planner = _bend_outside(1.0)
    planner.reset(observation, np.random.default_rng(0))
    command, decision = planner.choose(observation)
    assert command[0] > 0 and command[1] < 0
    assert decision is not None
    assert "keeping to the outside of the bend in a 3.8 m passage (lane" in decision.reason
    # The same planner without the option keeps to the route.
    walls, route = _l_corridor(1.0)
    plain = CvMpcPlanner(candidates=CandidateSet.fine(), world_map=walls, route=route)
    plain.reset(observation, np.random.default_rng(0))
    assert plain.choose(observation)[0][1] == 0.0


def test_dt_rh_keeps_to_the_outside_of_bends_by_default_and_cv_mpc_does_not() -> None:
    assert TreeRecedingParams().bend_outside_passage_m == 5.0
    assert RecedingParams().bend_outside_passage_m is None
    walls, route = _l_corridor(-1.0)
    samples, grid = _samples()
    planner = TreeRecedingPlanner(
        samples,
        grid,  # type: ignore[arg-type]
        candidates=CandidateSet.fine(),
        delta_th_m=DELTA_TH_M,
        world_map=walls,
        route=route,
    )
    observation = _at(6.0, 0.0, -1.0)
    planner.reset(observation, np.random.default_rng(0))
    assert planner.kept_lane(observation, None)[0] == 1.5  # the left: a right turn's outside
