"""The rollout pieces against closed-form motion, distances and orderings."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from interpnav.config import PlannerConfig, RobotConfig
from interpnav.planners.pursuit import lane_point, lookahead_distance, pursue_point
from interpnav.planners.rollout import (
    CandidateScores,
    CandidateSet,
    ContactCritic,
    EffortCritic,
    ProgressCritic,
    RestAtContactCritic,
    SafetyCritic,
    breach_times,
    clearances,
    constant_velocity,
    moving_contact_times,
    rank_candidates,
    rollout,
)
from interpnav.sim.robot import make_robot_model

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _rollout_reference import array_rollout

from interpnav.types import InterpnavError, LaneFrame, RobotState, TrainingGrid

PLANNER = PlannerConfig()
OMNI = RobotConfig(model="omni")


def test_fine_set_is_the_issue_grid() -> None:
    fine = CandidateSet.fine()
    assert fine.speeds_mps == (0.0, 0.2, 0.4, 0.6, 0.8, 1.0, 1.2)
    assert fine.lanes_m[0] == -3.0 and fine.lanes_m[-1] == 3.0 and len(fine.lanes_m) == 13
    assert fine.commands.shape == (91, 2)
    grid = CandidateSet.of_grid(TrainingGrid(velocities=(0.2, 0.6), lanes=(-1.0, 0.0, 1.0)))
    assert grid.speeds_mps == (0.0, 0.2, 0.6)
    with pytest.raises(InterpnavError, match="ascending"):
        CandidateSet(speeds_mps=(0.6, 0.2), lanes_m=(0.0,))


def test_rollout_straight_at_constant_speed() -> None:
    paths = rollout(
        np.zeros(2),
        0.6,
        np.array([[0.6, 0.0]]),
        steps=10,
        dt_s=0.1,
        planner=PLANNER,
        robot=OMNI,
        goal_x_m=100.0,
    )
    np.testing.assert_allclose(paths.positions[0, :, 0], 0.06 * np.arange(1, 11))
    np.testing.assert_allclose(paths.positions[0, :, 1], 0.0)
    np.testing.assert_allclose(paths.velocities[0, -1], [0.6, 0.0])


def test_rollout_accelerates_at_the_limit_and_stops_at_the_goal() -> None:
    # From rest to 1 m/s at 1 m/s^2: speed 0.1 k after step k, x = 0.01 k (k + 1) / 2.
    paths = rollout(
        np.zeros(2),
        0.0,
        np.array([[1.0, 0.0]]),
        steps=5,
        dt_s=0.1,
        planner=PLANNER,
        robot=OMNI,
        goal_x_m=100.0,
    )
    k = np.arange(1, 6)
    np.testing.assert_allclose(paths.positions[0, :, 0], 0.01 * k * (k + 1) / 2)
    assert paths.final_speed[0] == pytest.approx(0.5)
    near_goal = rollout(
        np.array([9.5, 0.0]),
        1.0,
        np.array([[1.0, 0.0]]),
        steps=10,
        dt_s=0.1,
        planner=PLANNER,
        robot=OMNI,
        goal_x_m=10.0,
    )
    # It arrives within the goal tolerance at its first step there and stays.
    # Braking at 1 m/s^2 (the stopping speed sqrt(2 a d) is below it): 0.9, 0.8, 0.7, 0.6 m/s,
    # inside 0.2 m of the goal after the fourth step.
    along = near_goal.positions[0, :, 0]
    np.testing.assert_allclose(along[:4], [9.59, 9.67, 9.74, 9.80])
    np.testing.assert_allclose(along[4:], 9.80)
    np.testing.assert_allclose(near_goal.velocities[0, 4:], 0.0)


@pytest.mark.parametrize("model", ["unicycle", "omni"])
def test_rollout_is_the_robot_model_under_lane_pursuit(model: str) -> None:
    """Step for step what the simulated robot does when it pursues the lane line."""
    robot = RobotConfig(model=model)  # type: ignore[arg-type]
    commands = np.array([[1.0, 1.5], [0.4, -2.0], [0.0, 0.0], [1.2, 0.0]])
    paths = rollout(
        np.zeros(2),
        0.6,
        commands,
        steps=30,
        dt_s=0.1,
        planner=PLANNER,
        robot=robot,
        goal_x_m=100.0,
    )
    kinematics = make_robot_model(robot)
    frame = LaneFrame()
    for i, (speed, lane) in enumerate(commands):
        state = RobotState(position=np.zeros(2), heading=0.0, velocity=np.array([0.6, 0.0]))
        for k in range(30):
            point = lane_point(frame, state, float(lane), lookahead_distance(PLANNER, state.speed))
            state = kinematics.step(state, pursue_point(state, point, float(speed), model), 0.1)  # type: ignore[arg-type]
            np.testing.assert_allclose(paths.positions[i, k], state.position, atol=1e-9)
            np.testing.assert_allclose(paths.velocities[i, k], state.velocity, atol=1e-9)


def _driven_retreats(
    robot: RobotConfig, commands: np.ndarray, speed_mps: float, steps: int, *, spot_turn: bool
) -> np.ndarray:
    """The simulated robot following each retreat from the origin, positions (n, steps, 2)."""
    kinematics = make_robot_model(robot)
    frame = LaneFrame()
    positions = np.empty((commands.shape[0], steps, 2))
    for i, (speed, lane) in enumerate(commands):
        state = RobotState(position=np.zeros(2), heading=0.0, velocity=np.array([speed_mps, 0.0]))
        for k in range(steps):
            ahead = lookahead_distance(PLANNER, state.speed)
            point = lane_point(frame, state, float(lane), -ahead)
            spot = robot.max_omega_radps if spot_turn else None
            command = pursue_point(state, point, -float(speed), robot.model, spot_turn_radps=spot)
            state = kinematics.step(state, command, 0.1)
            positions[i, k] = state.position
    return positions


@pytest.mark.parametrize("model", ["unicycle", "omni"])
def test_a_retreat_is_the_robot_model_driving_the_lane_away_from_the_goal(model: str) -> None:
    """A negative speed: the look-ahead point behind, driven at ``|v|``; it ends behind."""
    robot = RobotConfig(model=model)  # type: ignore[arg-type]
    commands = np.array([[-0.6, 0.0], [-0.6, 1.0]])
    paths = rollout(
        np.zeros(2),
        0.6,
        commands,
        steps=40,
        dt_s=0.1,
        planner=PLANNER,
        robot=robot,
        goal_x_m=100.0,
        spot_turn_retreat=False,
    )
    driven = _driven_retreats(robot, commands, 0.6, 40, spot_turn=False)
    np.testing.assert_allclose(paths.positions, driven, atol=1e-9)
    # Turned round (a unicycle) or reversed (omni): heading back, behind where it began.
    assert np.all(paths.velocities[:, -1, 0] < -0.3)
    assert np.all(paths.positions[:, -1, 0] < 0.0)
    assert CandidateSet.fine(retreat_mps=0.6).speeds_mps[0] == -0.6


@pytest.mark.parametrize("model", ["unicycle", "omni"])
def test_a_spot_turn_retreat_is_the_robot_model_turning_on_the_spot(model: str) -> None:
    """``spot_turn_retreat``: step for step the robot turning on the spot (``pursue_point``)."""
    robot = RobotConfig(model=model)  # type: ignore[arg-type]
    commands = np.array([[-1.2, 0.0], [-1.2, 1.0], [-0.6, -2.0]])
    options = dict(steps=50, dt_s=0.1, planner=PLANNER, robot=robot, goal_x_m=100.0)
    paths = rollout(np.zeros(2), 0.8, commands, spot_turn_retreat=True, **options)  # type: ignore[arg-type]
    arcs = rollout(np.zeros(2), 0.8, commands, spot_turn_retreat=False, **options)  # type: ignore[arg-type]
    driven = _driven_retreats(robot, commands, 0.8, 50, spot_turn=True)
    np.testing.assert_allclose(paths.positions, driven, atol=1e-9)
    assert np.all(paths.velocities[:, -1, 0] < -0.3)  # it does retreat: heading back
    if model == "omni":  # nothing to turn: the same motion
        np.testing.assert_array_equal(paths.positions, arcs.positions)
    else:
        # Braking from 0.8 m/s at 1 m/s^2 while it turns: it stops within 0.8 * 0.8 / 2 m of
        # where it began, where the pursuit arc sweeps on at |v| (0.8 m radius at 1.2 m/s).
        # (Only the lane straight behind: a lane to the side comes ahead of the robot before it
        # faces back, and it sets off along it sooner.)
        first_second = np.hypot(*paths.positions[:1, :10].transpose(2, 0, 1))
        assert first_second.max() <= 0.32 + 1e-9
        swept = np.hypot(*arcs.positions[:, :20].transpose(2, 0, 1))
        assert swept.max() > 1.0


def test_clearances_and_breach_against_hand_values() -> None:
    paths = rollout(
        np.zeros(2),
        1.0,
        np.array([[1.0, 0.0], [1.0, 0.0]]),
        steps=20,
        dt_s=0.1,
        planner=PLANNER,
        robot=OMNI,
        goal_x_m=100.0,
    )
    times = 0.1 * np.arange(1, 21)
    # One person standing at (3, 1), one never there (NaN).
    people = np.stack(
        [
            constant_velocity(np.array([[3.0, 1.0]]), np.zeros((1, 2)), times)[:, 0],
            np.full((20, 2), np.nan),
        ],
        axis=1,
    )
    clear = clearances(paths, people)
    # The robot reaches x = 2 at t = 2 s: distance hypot(1, 1).
    assert clear[0, 0] == pytest.approx(math.sqrt(2.0))
    assert np.isinf(clear[:, 1]).all()
    # Inside 1.5 m from x > 3 - sqrt(1.25) = 1.882 m: at t = 1.9 s (x = 1.9 m).
    assert breach_times(paths, people, 1.5)[0] == pytest.approx(1.9)
    assert np.isinf(breach_times(paths, people, 1.0)[0])


def test_a_contact_at_rest_is_not_a_moving_contact() -> None:
    """A walker meets the robot head on: driving on touches them moving, a stop at rest."""
    paths = rollout(
        np.zeros(2),
        1.0,
        np.array([[1.0, 0.0], [0.0, 0.0]]),
        steps=40,
        dt_s=0.1,
        planner=PLANNER,
        robot=OMNI,
        goal_x_m=100.0,
    )
    times = 0.1 * np.arange(1, 41)
    walker = constant_velocity(np.array([[4.0, 0.0]]), np.array([[-1.0, 0.0]]), times)
    touch = breach_times(paths, walker, 0.65)
    moving = moving_contact_times(paths, walker, 0.65)
    # Driving on at 1 m/s: the gap 4 - 2 t falls below 0.65 m after t = 1.675 s.
    assert moving[0] == pytest.approx(1.7)
    assert touch[0] == pytest.approx(1.7)
    # A contact later than the window can still be braked for at a later decision.
    assert np.isinf(moving_contact_times(paths, walker, 0.65, within_s=1.6)[0])
    assert moving_contact_times(paths, walker, 0.65, within_s=1.7)[0] == pytest.approx(1.7)
    # One window per rollout.
    each = moving_contact_times(paths, walker, 0.65, within_s=np.array([1.6, 4.0]))
    assert np.isinf(each).all()
    each = moving_contact_times(paths, walker, 0.65, within_s=np.array([1.7, 4.0]))
    assert each[0] == pytest.approx(1.7) and np.isinf(each[1])
    # Braking at 1 m/s^2 the robot is at rest at x = 0.5 m from t = 1 s on (to a step); the
    # walker touches it after t = 2.85 s, which is theirs, not a moving contact.
    assert paths.positions[1, 10:, 0] == pytest.approx(0.5, abs=0.06)
    assert touch[1] == pytest.approx(2.9, abs=0.11)
    assert np.isinf(moving[1])
    # Nobody there: no contact at all.
    assert np.isinf(moving_contact_times(paths, np.zeros((40, 0, 2)), 0.65)).all()


def test_ranking_is_safety_then_progress_then_effort() -> None:
    candidates = CandidateSet(speeds_mps=(0.0, 0.6, 1.0), lanes_m=(0.0, 1.0))
    commands = candidates.commands  # (0,0) (0,1) (0.6,0) (0.6,1) (1,0) (1,1)
    worst = np.array([5.0, 5.0, 1.0, 5.0, 1.6, 5.0])
    progress = np.array([0.0, 0.0, 2.4, 2.4, 4.0, 4.0])
    scores = CandidateScores(commands=commands, worst_clearance_m=worst, progress_m=progress)
    effort = EffortCritic(
        current=(0.6, 0.0),
        speed_span_mps=candidates.speed_span_mps,
        lane_span_m=candidates.lane_span_m,
    )
    safety, ahead = SafetyCritic(required_clearance_m=1.7), ProgressCritic(cap_m=2.4)
    # Safe: 0, 1, 3, 5. Progress capped at 2.4: 3 and 5 tie; 3 changes less. Then 0 (lane 0)
    # before 1; then the unsafe by clearance: 4 (1.6 m) before 2 (1.0 m).
    assert rank_candidates(scores, (safety, ahead, effort)).tolist() == [3, 5, 0, 1, 4, 2]
    # The least effort before progress (the yield ablation): the smallest change of the safe.
    assert rank_candidates(scores, (safety, effort, ahead)).tolist() == [0, 3, 5, 1, 4, 2]
    # Without the safety critic (the trees-only ablation): progress (capped), then effort.
    assert rank_candidates(scores, (ahead, effort)).tolist() == [2, 4, 3, 5, 0, 1]
    # Contact first: a candidate touching someone later beats one touching sooner.
    contact = np.array([np.inf, np.inf, np.inf, 1.0, np.inf, 2.0])
    with_contact = CandidateScores(
        commands=commands, worst_clearance_m=worst, progress_m=progress, contact_s=contact
    )
    order = rank_candidates(with_contact, (ContactCritic(), safety, ahead, effort)).tolist()
    assert order == [0, 1, 4, 2, 5, 3]
    with pytest.raises(InterpnavError, match="contact time"):
        rank_candidates(scores, (ContactCritic(),))
    # At rest at every contact: those tie with the untouched, and the clearance decides among
    # them; a moving contact ranks after them, the later first.
    moving = np.array([np.inf, np.inf, 0.5, 1.0, np.inf, 2.0])
    with_moving = CandidateScores(
        commands=commands, worst_clearance_m=worst, progress_m=progress, moving_contact_s=moving
    )
    order = rank_candidates(with_moving, (RestAtContactCritic(), safety, ahead, effort)).tolist()
    assert order == [0, 1, 4, 5, 3, 2]
    with pytest.raises(InterpnavError, match="contact time"):
        rank_candidates(scores, (RestAtContactCritic(),))


@pytest.mark.parametrize("model", ["unicycle", "omni"])
@pytest.mark.parametrize("spot_turn_retreat", [False, True])
def test_the_compiled_rollout_equals_the_array_expressions_bit_for_bit(
    model: str, spot_turn_retreat: bool
) -> None:
    """Random starts, headings, turn rates, speeds and goals (some within reach), 189 commands."""
    robot = RobotConfig(model=model)  # type: ignore[arg-type]
    commands = CandidateSet.fine(max_speed_mps=1.2, max_lane_m=5.0, retreat_mps=(0.6, 1.2)).commands
    rng = np.random.default_rng(17)
    for trial in range(25):
        start = rng.uniform([-1.0, -4.0], [14.0, 4.0])
        goal_x = float(rng.choice([14.0, start[0] + rng.uniform(0.0, 1.0)]))
        speed = float(rng.choice([0.0, rng.uniform(0.0, 1.2)]))
        heading = 0.0 if trial % 7 == 0 else float(rng.uniform(-math.pi, math.pi))
        omega = 0.0 if trial % 7 == 0 else float(rng.uniform(-1.0, 1.0))
        options = dict(
            steps=40,
            dt_s=0.1,
            planner=PLANNER,
            robot=robot,
            goal_x_m=goal_x,
            heading_rad=heading,
            omega_radps=omega,
            spot_turn_retreat=spot_turn_retreat,
        )
        compiled = rollout(start, speed, commands, **options)  # type: ignore[arg-type]
        reference = array_rollout(start, speed, commands, **options)  # type: ignore[arg-type]
        for field in ("positions", "velocities", "final_speed"):
            got, want = getattr(compiled, field), getattr(reference, field)
            assert got.shape == want.shape
            np.testing.assert_array_equal(got.view(np.int64), want.view(np.int64), err_msg=field)
