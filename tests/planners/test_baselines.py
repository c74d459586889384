"""The reactive baselines: steering, social force (closed form), ORCA (pyrvo), missing pyrvo."""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest

from interpnav.config import RobotConfig
from interpnav.metrics import episode_metrics
from interpnav.planners.base import Planner
from interpnav.planners.orca import OrcaPlanner
from interpnav.planners.social_force import SocialForceParameters, SocialForcePlanner
from interpnav.planners.steering import VelocitySteering, goal_velocity
from interpnav.sim import HumanSpec, World
from interpnav.types import Command, InterpnavError, Observation, RobotState, TrackedHuman


def observation(
    humans: tuple[TrackedHuman, ...] = (),
    *,
    position: tuple[float, float] = (0.0, 0.0),
    heading: float = 0.0,
    speed: float = 0.6,
    goal: tuple[float, float] = (10.0, 0.0),
) -> Observation:
    robot = RobotState(
        position=np.array(position),
        heading=heading,
        velocity=speed * np.array([math.cos(heading), math.sin(heading)]),
    )
    return Observation(time=0.0, robot=robot, humans=humans, start=np.zeros(2), goal=np.array(goal))


def person(
    human_id: int, position: tuple[float, float], velocity: tuple[float, float] = (0.0, 0.0)
) -> TrackedHuman:
    return TrackedHuman(human_id=human_id, position=np.array(position), velocity=np.array(velocity))


def closed_loop(planner: Planner, humans: list[HumanSpec], seed: int = 0) -> World:
    world = World(humans, robot_start=(0.0, 0.0), robot_goal=(10.0, 0.0))
    obs = world.reset(seed=seed)
    planner.reset(obs, np.random.default_rng(seed))
    while not (world.terminated or world.truncated):
        obs = world.step(planner.act(obs).command).observation
    return world


HEAD_ON = [HumanSpec(0, start=(10.0, 0.2), goal=(0.0, 0.2), preferred_speed_mps=1.0)]


# ------------------------------------------------------------------ steering


def test_goal_velocity_cruises_then_slows_within_the_arrival_distance() -> None:
    far = goal_velocity(observation(goal=(3.0, 4.0)), 0.6, 0.5)
    np.testing.assert_allclose(far, [0.36, 0.48])
    near = goal_velocity(observation(goal=(0.25, 0.0)), 0.6, 0.5)
    np.testing.assert_allclose(near, [0.3, 0.0])
    np.testing.assert_array_equal(goal_velocity(observation(goal=(0.0, 0.0)), 0.6, 0.5), [0, 0])


def test_omni_steering_passes_the_velocity_through_capped_at_the_speed_limit() -> None:
    steering = VelocitySteering(RobotConfig(model="omni", max_speed_mps=1.0))
    robot = observation().robot
    command = steering.command(robot, np.array([0.0, 0.5]))
    assert command.speed == pytest.approx(0.5)
    assert command.direction == pytest.approx(math.pi / 2)
    assert steering.command(robot, np.array([3.0, 4.0])).speed == pytest.approx(1.0)


def test_unicycle_steering_turns_toward_the_velocity_and_drives_only_its_forward_part() -> None:
    steering = VelocitySteering(RobotConfig(), heading_gain_per_s=2.0)
    robot = observation(heading=0.0).robot
    left = steering.command(robot, np.array([0.0, 0.6]))  # 90 deg to the left
    assert left.speed == pytest.approx(0.0, abs=1e-12)
    assert left.turn_rate == pytest.approx(2.0 * math.pi / 2)
    behind = steering.command(robot, np.array([-0.6, -1e-6]))
    assert behind.speed == 0.0 and behind.turn_rate < 0
    ahead_left = steering.command(robot, np.array([0.6, 0.6]))
    assert ahead_left.speed == pytest.approx(math.hypot(0.6, 0.6) * math.cos(math.pi / 4))
    assert steering.command(robot, np.zeros(2)) == Command(speed=0.0)


def test_steering_rejects_a_bad_gain() -> None:
    with pytest.raises(InterpnavError, match="heading_gain_per_s"):
        VelocitySteering(heading_gain_per_s=0.0)


# ------------------------------------------------------------------ social force


def test_social_force_repulsion_matches_the_closed_form() -> None:
    params = SocialForceParameters(repulsion_strength_mps2=2.0, repulsion_range_m=0.5)
    planner = SocialForcePlanner(params)
    # A person 2 m to the left, perpendicular to the motion: phi = 90 deg, w = (1 + lambda) / 2.
    obs = observation((person(1, (0.0, 2.0)),))
    weight = params.anisotropy + (1 - params.anisotropy) * 0.5
    expected = 2.0 * weight * math.exp((0.3 + 0.35 - 2.0) / 0.5)
    np.testing.assert_allclose(planner.repulsion(obs), [0.0, -expected], atol=1e-12)
    # Ahead (w = 1) pushes more than behind (w = lambda) at the same distance.
    ahead = planner.repulsion(observation((person(1, (2.0, 0.0)),)))
    behind = planner.repulsion(observation((person(1, (-2.0, 0.0)),)))
    assert ahead[0] < 0 < behind[0]
    assert abs(ahead[0]) / abs(behind[0]) == pytest.approx(1.0 / params.anisotropy)


def test_social_force_goes_straight_when_alone_and_ignores_people_out_of_range() -> None:
    planner = SocialForcePlanner()
    alone = planner.act(observation())
    assert alone.mode == "reactive"
    assert alone.command.speed == pytest.approx(0.6)
    assert alone.command.turn_rate == pytest.approx(0.0)
    far = planner.act(observation((person(1, (0.0, 5.5)),)))
    assert far.command == alone.command


def test_social_force_turns_away_from_a_person_ahead_on_the_left() -> None:
    command = SocialForcePlanner().act(observation((person(1, (1.5, 0.4)),))).command
    assert command.turn_rate < 0  # turning right, away from the person
    assert command.speed < 0.6


def straight_min_distance_m(humans: list[HumanSpec]) -> float:
    world = World(humans, robot_start=(0.0, 0.0), robot_goal=(10.0, 0.0))
    world.reset(seed=0)
    while not (world.terminated or world.truncated):
        world.step(Command(speed=0.6))
    return episode_metrics(world.episode()).min_robot_human_distance_m


def test_social_force_keeps_farther_from_a_head_on_person_than_driving_straight() -> None:
    reactive = episode_metrics(closed_loop(SocialForcePlanner(), HEAD_ON).episode())
    assert reactive.reached_goal
    assert reactive.min_robot_human_distance_m > straight_min_distance_m(HEAD_ON) + 0.1


def test_stopping_at_halts_the_robot_at_that_distance_from_a_person_ahead() -> None:
    params = SocialForceParameters.stopping_at(1.7, repulsion_range_m=0.8)
    planner = SocialForcePlanner(params)
    at_stop = planner.desired_velocity(observation((person(1, (1.7, 0.0)),)))
    np.testing.assert_allclose(at_stop, [0.0, 0.0], atol=1e-12)
    nearer = planner.desired_velocity(observation((person(1, (1.5, 0.0)),)))
    farther = planner.desired_velocity(observation((person(1, (2.0, 0.0)),)))
    assert nearer[0] < 0.0 < farther[0] < 0.6
    with pytest.raises(InterpnavError, match="stop distance"):
        SocialForceParameters.stopping_at(0.0)


def test_social_force_parameters_are_checked() -> None:
    with pytest.raises(InterpnavError, match="tau_s"):
        SocialForceParameters(tau_s=0.0)
    with pytest.raises(InterpnavError, match="anisotropy"):
        SocialForceParameters(anisotropy=1.5)


# ------------------------------------------------------------------ ORCA


def test_orca_alone_drives_its_preferred_velocity() -> None:
    velocity = OrcaPlanner().desired_velocity(observation())
    np.testing.assert_allclose(velocity, [0.6, 0.0], atol=1e-6)


def test_orca_changes_velocity_for_a_person_coming_head_on() -> None:
    obs = observation((person(1, (2.0, 0.05), (-1.0, 0.0)),))
    velocity = OrcaPlanner().desired_velocity(obs)
    assert abs(velocity[1]) > 0.05 or velocity[0] < 0.5


def test_orca_avoids_the_collision_straight_driving_has_and_reaches_the_goal() -> None:
    world = closed_loop(OrcaPlanner(), HEAD_ON)
    metrics = episode_metrics(world.episode())
    assert metrics.reached_goal
    # Bodies (0.3 m + 0.35 m) never touch, where driving straight runs into the person.
    assert straight_min_distance_m(HEAD_ON) < 0.65 < metrics.min_robot_human_distance_m


def test_orca_runs_are_deterministic() -> None:
    first = closed_loop(OrcaPlanner(), HEAD_ON).episode()
    second = closed_loop(OrcaPlanner(), HEAD_ON).episode()
    np.testing.assert_array_equal(first.robot_position, second.robot_position)


def test_orca_without_pyrvo_says_how_to_install_it(monkeypatch: pytest.MonkeyPatch) -> None:
    # A None entry in sys.modules makes `import pyrvo` raise ImportError, as if not installed.
    monkeypatch.setitem(sys.modules, "pyrvo", None)
    with pytest.raises(InterpnavError, match=r"pip install interpnav\[orca\]"):
        OrcaPlanner()
