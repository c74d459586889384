"""The trajectory library: encounters with a non-reactive robot, labelled (paper Sec. IV-A).

In every encounter the robot drives along +x at one velocity of the velocity set in one lane
of the lane set and never reacts to people, so the data show which velocities and lanes lead
to interference. People are social-force walkers of the world's model crossing the robot's
corridor at every angle (crossing, head-on, overtaking, diagonal), timed to meet the robot.
Their paths are drawn in world coordinates, independently of the robot's lane -- as fixed
start and goal positions of recorded people would be -- so that lanes differ in outcome.

Every decision step, each person within sensing range gives one sample: the 8 attributes as
the robot's tracker sees them, and the label: interfering when the robot comes within
``delta_th`` of that person within the label horizon (the rest of the encounter by default).

Determinism: every encounter is planned up front from one ``numpy.random.Generator`` seeded
with the generator seed; encounters are then simulated independently (their only draws, the
tracker's noise, come from a per-encounter seed drawn in planning) and concatenated in plan
order. The result is the same whatever the number of jobs.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import os
import sys
from collections.abc import Callable, Iterator, Sequence
from dataclasses import asdict, dataclass, field
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from interpnav.config import (
    DatasetConfig,
    HumanConfig,
    LibraryConfig,
    PlannerConfig,
    RobotConfig,
    SensorConfig,
    WorldConfig,
    replace,
)
from interpnav.io import DatasetMetadata
from interpnav.io.ethucy import Recording, crossing_line
from interpnav.monitor.attributes import attributes_batch, label_interfering
from interpnav.monitor.queries import command_columns
from interpnav.scenarios.recorded import load_scene, recorded_humans
from interpnav.sim import Crowd, HumanSpec, World
from interpnav.types import (
    Command,
    EpisodeRecord,
    FloatArray,
    IntArray,
    InterpnavError,
    LaneFrame,
    LibraryKind,
    Observation,
    SampleBatch,
)

__all__ = [
    "EncounterPlan",
    "branch_commands",
    "build_dataset",
    "generate_library",
    "generator_recipe",
    "label_interfering",
    "labelled_samples",
    "plan_encounters",
    "plan_forks",
    "plan_recorded_encounters",
    "run_counterfactual_encounter",
    "run_encounter",
]

#: Encounters simulated per parallel task: large enough to amortise task overhead.
_ENCOUNTERS_PER_TASK = 25
#: Random windows tried before giving up on finding people in a recording.
_WINDOW_ATTEMPTS = 100
#: The robot's goal lies this far beyond where it can get in an encounter, so it never
#: arrives (an arrival would end the encounter early), m.
_GOAL_MARGIN_M = 50.0
#: A track follows the true person it is matched to within this distance, m (the MOT
#: metrics' association threshold, :data:`interpnav.metrics.tracking.MOT_THRESHOLD_M`).
TRACK_MATCH_M = 0.5


@dataclass(frozen=True, eq=False)
class EncounterPlan:
    """One encounter, fully determined before it is simulated.

    Parameters
    ----------
    run_id : int
        Index of the encounter in the library.
    robot_speed_mps : float
        The robot's constant speed, m/s.
    lane_m : float
        The robot's lane (lateral offset of its straight line), m.
    humans : tuple of HumanSpec
        The people of the encounter.
    world_seed : int
        Seed of the encounter's world (tracker noise).
    frame : LaneFrame
        The robot's line of travel: it drives along the frame's x axis at lateral offset
        ``lane_m``, and the attributes are measured in this frame. The world frame for
        simulated walkers; a line across the scene for recorded people.
    fork_seed : int or None
        Seed of the encounter's fork moments and command subsets (counterfactual library);
        ``None`` for the paper's library.
    """

    run_id: int
    robot_speed_mps: float
    lane_m: float
    humans: tuple[HumanSpec, ...]
    world_seed: int
    frame: LaneFrame = field(default_factory=LaneFrame)
    fork_seed: int | None = None


def _plan_human(
    human_id: int,
    robot_speed_mps: float,
    config: DatasetConfig,
    rng: np.random.Generator,
) -> HumanSpec:
    duration = config.encounter_duration_s
    # Where and when the person crosses the robot's corridor: the robot is at x = v t then,
    # so the crossing happens near it; the lateral spread makes some pass far away.
    meet_time_s = rng.uniform(0.2 * duration, 0.7 * duration)
    meet = np.array(
        [
            robot_speed_mps * meet_time_s + rng.uniform(-1.0, 1.0),
            rng.uniform(-config.corridor_half_width_m, config.corridor_half_width_m),
        ]
    )
    heading = rng.uniform(-math.pi, math.pi)
    direction = np.array([math.cos(heading), math.sin(heading)])
    speed = rng.uniform(*config.human_speed_mps)
    before_m = rng.uniform(*config.approach_distance_m)
    after_m = rng.uniform(*config.approach_distance_m)
    return HumanSpec.crossing(human_id, meet, direction, speed, before_m, after_m, meet_time_s)


def plan_encounters(config: DatasetConfig, rng: np.random.Generator) -> list[EncounterPlan]:
    """Plan every encounter of the library: each (velocity, lane) pair ``runs_per_command`` times.

    Parameters
    ----------
    config : DatasetConfig
        The generator's configuration.
    rng : numpy.random.Generator
        The one generator every draw comes from.

    Returns
    -------
    list of EncounterPlan
        Velocity-major, then lane, then repetition.
    """
    plans: list[EncounterPlan] = []
    low, high = config.humans_per_run
    for velocity in config.grid.velocities:
        for lane in config.grid.lanes:
            for _ in range(config.runs_per_command):
                n_humans = int(rng.integers(low, high + 1))
                humans = tuple(_plan_human(h, velocity, config, rng) for h in range(n_humans))
                plans.append(
                    EncounterPlan(
                        run_id=len(plans),
                        robot_speed_mps=velocity,
                        lane_m=lane,
                        humans=humans,
                        world_seed=int(rng.integers(0, 2**31 - 1)),
                    )
                )
    return plans


def plan_recorded_encounters(
    config: DatasetConfig,
    recordings: Sequence[Recording],
    rng: np.random.Generator,
) -> list[EncounterPlan]:
    """Plan encounters with recorded people instead of simulated walkers.

    Every (velocity, lane) pair gets ``runs_per_command`` encounters; each draws a recording,
    a time window of ``encounter_duration_s`` with people in it, and a line across the
    scene's main flow through where they walk (:func:`interpnav.io.ethucy.crossing_line`);
    the robot drives along that line at the lane's offset.

    Parameters
    ----------
    config : DatasetConfig
        Velocity and lane sets, encounters per command, encounter duration.
    recordings : sequence of Recording
        The scenes to draw from.
    rng : numpy.random.Generator
        The one generator every draw comes from.
    """
    if not recordings:
        raise InterpnavError("no recordings to build the library from")
    duration = config.encounter_duration_s
    plans: list[EncounterPlan] = []
    for velocity in config.grid.velocities:
        for lane in config.grid.lanes:
            for _ in range(config.runs_per_command):
                for _attempt in range(_WINDOW_ATTEMPTS):
                    recording = recordings[int(rng.integers(len(recordings)))]
                    t_first, t_last = recording.time_range()
                    t0 = float(rng.uniform(t_first, max(t_first, t_last - duration)))
                    humans = recorded_humans(recording, t0, duration)
                    if humans:
                        break
                else:
                    raise InterpnavError(
                        f"found nobody in {_WINDOW_ATTEMPTS} random windows of "
                        f"{duration} s of the recordings"
                    )
                start, goal = crossing_line(recording, t0, duration, rng, velocity * duration)
                plans.append(
                    EncounterPlan(
                        run_id=len(plans),
                        robot_speed_mps=velocity,
                        lane_m=lane,
                        humans=tuple(humans),
                        world_seed=int(rng.integers(0, 2**31 - 1)),
                        frame=LaneFrame.from_start_goal(start, goal),
                    )
                )
    return plans


def _encounter_world(
    plan: EncounterPlan,
    config: DatasetConfig,
    world_config: WorldConfig,
    human_config: HumanConfig,
    sensor: SensorConfig | None = None,
) -> World:
    """The reset world of one library encounter: the robot on its lane at its speed.

    ``sensor``: the robot's people sensor (None: the ideal one, today's path).
    """
    world_config = replace(world_config, time_limit_s=config.encounter_duration_s)
    travel_m = plan.robot_speed_mps * config.encounter_duration_s + _GOAL_MARGIN_M
    world = World(
        plan.humans,
        robot_start=plan.frame.to_world(np.array([0.0, plan.lane_m])),
        robot_goal=plan.frame.to_world(np.array([travel_m, plan.lane_m])),
        robot_initial_speed_mps=plan.robot_speed_mps,
        world=world_config,
        human_config=human_config,
        # The library's robot holds its speed exactly: no acceleration limit gets in the way.
        robot_config=RobotConfig(max_speed_mps=max(plan.robot_speed_mps, 1e-3)),
        shadow=False,
        record=True,
        tracking_noise_m=config.tracking_noise_m,
        sensor=None if sensor is None or sensor.is_ideal else sensor,
    )
    world.reset(seed=plan.world_seed)
    return world


def _people_behind_tracks(world: World, observation: Observation) -> dict[int, int]:
    """Which person (world column) each reported track follows now: ``{track_id: column}``.

    The confirmed tracks in range, extrapolated to now, matched one to one to the true people
    in range (:func:`scipy.optimize.linear_sum_assignment` on the distance, pairs farther
    than :data:`TRACK_MATCH_M` forbidden: the MOT metrics' threshold). A track matched to
    nobody (a false positive, or one that has drifted off) follows no one.
    """
    from scipy.optimize import linear_sum_assignment

    truth_ids, truth_position, track_ids, track_position = world.perception.scoring_frame(
        observation.time, observation.robot
    )
    if not len(truth_ids) or not len(track_ids):
        return {}
    gap = track_position[:, None, :] - truth_position[None, :, :]
    distance = np.hypot(gap[..., 0], gap[..., 1])
    rows, cols = linear_sum_assignment(np.where(distance <= TRACK_MATCH_M, distance, 1e9))
    column_of = {int(h): i for i, h in enumerate(world.human_ids)}
    return {
        int(track_ids[r]): column_of[int(truth_ids[c])]
        for r, c in zip(rows.tolist(), cols.tolist(), strict=True)
        if distance[r, c] <= TRACK_MATCH_M
    }


def run_encounter(
    plan: EncounterPlan,
    config: DatasetConfig,
    world_config: WorldConfig,
    human_config: HumanConfig,
    *,
    generator_seed: int,
    sensor: SensorConfig | None = None,
) -> SampleBatch:
    """Simulate one encounter and return its labelled samples.

    Parameters
    ----------
    plan : EncounterPlan
        The encounter.
    config : DatasetConfig
        Decision step, label horizon, encounter duration, lane set.
    world_config, human_config : configs
        ``delta_th``, sensing range and ``dt``; the social forces.
    generator_seed : int
        Recorded as every sample's provenance.
    sensor : SensorConfig or None
        The robot's people sensor; None or an ideal one: the true people (today's library).
        Another (``lidar``, ``rgbd``): the samples' attributes are the tracks the planner would
        be given (positions and velocities as the tracker estimates them), each labelled by
        the true person it follows (:func:`_people_behind_tracks`; a track that follows nobody
        gives no sample), so that the trees learn what a tracked observation leads to.
    """
    dt = world_config.dt_s
    frame = plan.frame
    world = _encounter_world(plan, config, world_config, human_config, sensor)
    tracked = sensor is not None and not sensor.is_ideal
    command = Command(speed=plan.robot_speed_mps)
    every = max(1, round(config.decision_dt_s / dt))
    # Raw states per sample; the attributes are computed for all of them at once at the end.
    steps: list[int] = []
    columns: list[int] = []
    robot_rows: list[tuple[FloatArray, FloatArray, float]] = []
    human_rows: list[tuple[FloatArray, FloatArray]] = []
    human_column = {h.human_id: i for i, h in enumerate(plan.humans)}
    step = 0
    while True:
        if step % every == 0:
            observation = world.observe()
            robot = observation.robot
            behind = _people_behind_tracks(world, observation) if tracked else None
            for h in observation.humans:
                if behind is None:
                    column = human_column[h.human_id]
                elif h.human_id in behind:
                    column = behind[h.human_id]
                else:
                    continue
                steps.append(step)
                columns.append(column)
                robot_rows.append((robot.position, robot.velocity, robot.motion_heading))
                human_rows.append((h.position, h.velocity))
        if world.terminated or world.truncated:
            break
        world.advance(command)
        step += 1
    if not steps:
        return SampleBatch.empty()
    attributes = attributes_batch(
        np.array([r[0] for r in robot_rows]),
        np.array([r[1] for r in robot_rows]),
        np.array([r[2] for r in robot_rows]),
        np.array([h[0] for h in human_rows]),
        np.array([h[1] for h in human_rows]),
        config.lanes_m,
        frame,
    )

    return labelled_samples(
        world.episode(),
        attributes,
        steps,
        columns,
        human_ids=[h.human_id for h in plan.humans],
        run_id=plan.run_id,
        generator_seed=generator_seed,
        delta_th_m=world_config.delta_th_m,
        label_horizon_s=config.label_horizon_s,
    )


def labelled_samples(
    episode: EpisodeRecord,
    attributes: FloatArray,
    steps: Sequence[int],
    columns: Sequence[int],
    *,
    human_ids: Sequence[int],
    run_id: int,
    generator_seed: int,
    delta_th_m: float,
    label_horizon_s: float | None,
) -> SampleBatch:
    """An encounter's samples, each labelled by whether its person comes within ``delta_th``.

    Parameters
    ----------
    episode : EpisodeRecord
        The encounter as the world recorded it (positions of the robot and the people, m).
    attributes : array of shape (m, 8)
        The samples' attributes, in the order of ``steps``.
    steps, columns : sequence of int
        Each sample's step and its person's column of ``episode``.
    human_ids : sequence of int
        The person id of each column.
    run_id : int
        The encounter's index in the library.
    generator_seed : int
        Recorded as every sample's provenance.
    delta_th_m : float
        The interference threshold, m.
    label_horizon_s : float or None
        How far ahead a sample's label looks, s (None: to the encounter's end;
        :func:`label_interfering`).

    Returns
    -------
    SampleBatch
        ``source == "generated"``.
    """
    dt = episode.dt_s
    offset = episode.human_position - episode.robot_position[:, None, :]
    with np.errstate(invalid="ignore"):
        inside = np.hypot(offset[..., 0], offset[..., 1]) < delta_th_m
    horizon = None if label_horizon_s is None else math.ceil(label_horizon_s / dt - 1e-9)
    labels = np.stack([label_interfering(inside[:, i], horizon) for i in range(inside.shape[1])], 1)
    step_index = np.array(steps, dtype=np.int64)
    column_index = np.array(columns, dtype=np.int64)
    n = step_index.shape[0]
    return SampleBatch(
        attributes=attributes,
        interfering=labels[step_index, column_index],
        run_id=np.full(n, run_id, dtype=np.int64),
        human_id=np.array([human_ids[c] for c in columns], dtype=np.int64),
        time=step_index.astype(np.float64) * dt,
        seed=np.full(n, generator_seed, dtype=np.int64),
        source=np.full(n, "generated"),
    )


# ---------------------------------------------------------------------- counterfactual library


def plan_forks(plans: Sequence[EncounterPlan], rng: np.random.Generator) -> list[EncounterPlan]:
    """The same encounters with a fork seed each, drawn after every plan from ``rng``.

    Drawing them after the plans keeps the encounters of a counterfactual library those of
    the paper's library with the same seed (the same people, speeds and lanes).
    """
    seeds = rng.integers(0, 2**31 - 1, size=len(plans))
    return [dataclasses.replace(p, fork_seed=int(s)) for p, s in zip(plans, seeds, strict=True)]


def branch_commands(config: DatasetConfig) -> FloatArray:
    """The commands a fork branches into: ``(v, displacement)`` of the grid, velocity-major.

    The displacement is a lane of the lane set read as "this far to the left of where the
    robot is at the fork" (m): the branch tracks the lane line ``lateral + displacement``, and
    its samples' ``lane`` is that displacement (:mod:`interpnav.monitor.queries`).

    Returns
    -------
    array of shape (k, 2)
        ``(v, displacement)``, (m/s, m).
    """
    return np.array(config.grid.commands(), dtype=np.float64).reshape(-1, 2)


@functools.lru_cache(maxsize=64)
def _relative_branches(
    speed_mps: float,
    commands: tuple[tuple[float, float], ...],
    steps: int,
    dt_s: float,
    robot_config: RobotConfig,
    planner_config: PlannerConfig,
) -> FloatArray:
    """Frame positions relative to the fork under each command, shape (k, steps, 2), m.

    The robot starts on its lane line, heading along the frame at ``speed_mps`` and not
    turning -- the state of every fork of a paper encounter -- and follows each command with
    the planners' lane following and its own limits (:func:`interpnav.planners.rollout.
    rollout`). Lane following depends only on the offset from the lane line and the goal is
    out of reach, so one rollout from the origin serves every fork of every encounter at that
    speed: a branch is the fork's position plus this.
    """
    from interpnav.planners.rollout import rollout

    result = rollout(
        np.zeros(2),
        speed_mps,
        np.array(commands, dtype=np.float64).reshape(-1, 2),
        steps=steps,
        dt_s=dt_s,
        planner=planner_config,
        robot=robot_config,
        goal_x_m=1e12,
    )
    positions: FloatArray = result.positions
    positions.setflags(write=False)
    return positions


def _continuation(
    real_positions: FloatArray,
    snapshot: Crowd | None,
    from_step: int,
    last_step: int,
    needed: IntArray,
) -> FloatArray:
    """The people's robot-free positions, shape (last_step + 1, h, 2), m, NaN when absent.

    Equal to the recorded ``real_positions`` up to ``from_step`` (nobody was inside
    ``delta_th`` before, so the robot pushed nobody), then ``snapshot`` (the crowd at
    ``from_step``) walked on without the robot -- until the people of columns ``needed``
    (those labelled from it, all in the scene at ``from_step``) have all left, after which
    nobody's position matters any more.
    """
    out = real_positions.copy()
    if snapshot is None:
        return out
    crowd = snapshot.copy()
    for step in range(from_step, last_step):
        if not crowd.present[needed].any():
            out[step + 1 :] = np.nan  # everyone labelled from here has left for good
            break
        crowd.step(step, None)
        out[step + 1] = np.where(crowd.present[:, None], crowd.position, np.nan)
    return out


def run_counterfactual_encounter(
    plan: EncounterPlan,
    config: DatasetConfig,
    world_config: WorldConfig,
    human_config: HumanConfig,
    *,
    generator_seed: int,
    robot_config: RobotConfig = RobotConfig(),
    planner_config: PlannerConfig = PlannerConfig(),
    fork_steps: Sequence[int] | None = None,
) -> SampleBatch:
    """Simulate one encounter, fork it and return the labelled samples of every branch.

    The encounter is first simulated as in the paper's library (:func:`run_encounter`: the
    robot holds its speed in its lane). Then ``forks_per_run`` fork moments are drawn (from
    ``plan.fork_seed``) among the decision steps with someone in sensing range, and from each
    the robot follows each command of :func:`branch_commands` (all, or ``commands_per_fork``
    of them drawn per fork): from its real pose and speed, with its real kinematics
    (``robot_config``'s speed, turn-rate and acceleration limits) and the planners' pure
    pursuit of the lane line (``planner_config``'s look-ahead), the lane transition included.

    Samples: at each fork, for each person in sensing range and each command, one sample
    whose six human-side attributes are those of the real situation (as the robot's tracker
    sees it; the same for every command), ``v_r`` the command's speed, ``lane`` its
    displacement (the lane line still asked for minus the robot's lateral offset, rounded to
    the lane set; see :mod:`interpnav.monitor.queries` for why), and the branch's label:
    interfering when, under that command, the robot comes within ``delta_th`` of the person
    within the label horizon (:func:`label_interfering`'s rule).

    People in a branch: a person reacts to the robot only once it is inside ``delta_th``
    (:class:`~interpnav.sim.forces.RobotRepulsion`), and a label is decided by the first such
    moment. Until the robot of a branch first comes inside ``delta_th`` of anyone, the people
    walk exactly as they would without a robot; a branch therefore needs no simulation of its
    own: the people's robot-free continuation from the fork (shared by all its branches, and
    equal to the recorded encounter until the real robot first touches someone) gives every
    label exactly, except when the branch's robot pushes one person whose changed path then
    decides whether the robot reaches another (``benchmarks/counterfactual_generation.py``
    measures how often a full re-simulation disagrees). No tracker runs in the branches: the
    labels use true positions, as the paper library's do.

    Parameters
    ----------
    plan : EncounterPlan
        The encounter; ``fork_seed`` must be set.
    config : DatasetConfig
        Decision step, label horizon, duration, grid, ``forks_per_run``, ``commands_per_fork``.
    world_config, human_config : configs
        ``delta_th``, sensing range and ``dt``; the social forces.
    generator_seed : int
        Recorded as every sample's provenance.
    robot_config : RobotConfig
        The branches' kinematics.
    planner_config : PlannerConfig
        The branches' look-ahead rule.
    fork_steps : sequence of int, optional
        Fork at these steps instead of drawn ones (steps with nobody in range give nothing).

    Returns
    -------
    SampleBatch
        Fork by fork in time order, then command (velocity-major), then person; ``time`` is
        the fork's time, s.
    """
    if plan.fork_seed is None:
        raise InterpnavError(
            f"encounter {plan.run_id} has no fork seed (not a counterfactual plan)"
        )
    dt = world_config.dt_s
    delta_th = world_config.delta_th_m
    frame = plan.frame
    world = _encounter_world(plan, config, world_config, human_config)
    command = Command(speed=plan.robot_speed_mps)
    every = max(1, round(config.decision_dt_s / dt))
    # Per decision step with someone in range: who, and the tracker's positions and velocities.
    observed: dict[int, tuple[IntArray, FloatArray, FloatArray]] = {}
    # The crowd at every step at which the robot is inside delta_th of someone: where a
    # robot-free continuation leaves the recorded encounter.
    snapshots: dict[int, Crowd] = {}
    step = 0
    while True:
        if step % every == 0:
            visible, tracked_position, tracked_velocity = world.tracked()
            if visible.any():
                observed[step] = (visible.nonzero()[0], tracked_position, tracked_velocity)
        offset = world.human_positions - world.robot.position
        with np.errstate(invalid="ignore"):
            if bool(np.any(np.hypot(offset[:, 0], offset[:, 1]) < delta_th)):
                snapshots[step] = world.crowd_copy()
        if world.terminated or world.truncated:
            break
        world.advance(command)
        step += 1
    last = step
    # The encounter's one generator: fork moments first, then each fork's command subset.
    rng = np.random.default_rng(plan.fork_seed)
    if fork_steps is None:
        candidates = np.array(sorted(observed), dtype=np.int64)
        n_forks = min(config.forks_per_run, candidates.size)
        forks = sorted(int(k) for k in rng.choice(candidates, size=n_forks, replace=False))
    else:
        forks = sorted(int(k) for k in fork_steps if int(k) in observed)
    if not forks:
        return SampleBatch.empty()
    episode = world.episode()
    real_humans = episode.human_position  # (T + 1, H, 2), NaN when absent
    commands = branch_commands(config)
    relative = _relative_branches(
        float(plan.robot_speed_mps),
        tuple((float(v), float(d)) for v, d in commands),
        last,
        dt,
        robot_config,
        planner_config,
    )
    horizon = (
        None if config.label_horizon_s is None else math.ceil(config.label_horizon_s / dt - 1e-9)
    )
    contact_steps = np.array(sorted(snapshots), dtype=np.int64)
    from_steps: dict[int, int] = {}
    needed: dict[int, set[int]] = {}
    for fork in forks:
        later = contact_steps[contact_steps >= fork]
        from_steps[fork] = int(later[0]) if later.size else -1
        needed.setdefault(from_steps[fork], set()).update(observed[fork][0].tolist())
    continuations: dict[int, FloatArray] = {}
    human_ids = np.array([h.human_id for h in plan.humans], dtype=np.int64)
    batches: list[SampleBatch] = []
    for fork in forks:
        from_step = from_steps[fork]
        if from_step not in continuations:
            continuations[from_step] = _continuation(
                real_humans,
                snapshots.get(from_step),
                from_step,
                last,
                np.array(sorted(needed[from_step]), dtype=np.int64),
            )
        people = continuations[from_step]
        columns, tracked_position, tracked_velocity = observed[fork]
        robot_position = episode.robot_position[fork]
        robot_velocity = episode.robot_velocity[fork]
        n = columns.size
        picked = np.arange(commands.shape[0])
        if config.commands_per_fork:
            picked = np.sort(rng.choice(commands.shape[0], config.commands_per_fork, replace=False))
        fork_frame = frame.to_frame(robot_position)
        # Branch positions at steps fork..last, frame then world: (k, last - fork + 1, 2).
        path = np.concatenate(
            [np.zeros((picked.size, 1, 2)), relative[picked, : last - fork]], axis=1
        )
        path = frame.to_world(path + fork_frame)
        end = last + 1 if horizon is None else min(last, fork + horizon) + 1
        window = people[fork:end][:, columns]  # (t, n, 2)
        gap = window[None, :, :, :] - path[:, : end - fork, None, :]
        with np.errstate(invalid="ignore"):
            inside = np.hypot(gap[..., 0], gap[..., 1]) < delta_th  # (k, t, n)
        labels = inside.any(axis=1)  # (k, n)
        # RobotState.motion_heading, as the paper library's observations give it.
        moving = float(np.hypot(robot_velocity[0], robot_velocity[1])) > 1e-9
        heading = (
            math.atan2(robot_velocity[1], robot_velocity[0])
            if moving
            else float(episode.robot_heading[fork])
        )
        rows = attributes_batch(
            np.repeat(robot_position[None, :], n, axis=0),
            np.repeat(robot_velocity[None, :], n, axis=0),
            np.full(n, heading),
            tracked_position[columns],
            tracked_velocity[columns],
            config.lanes_m,
            frame,
        )
        lateral = float(fork_frame[1])
        lane_lines = commands[picked] + np.array([0.0, lateral])
        samples = command_columns(rows, np.full(n, lateral), lane_lines, config.lanes_m)
        m = samples.shape[0]
        batches.append(
            SampleBatch(
                attributes=samples,
                interfering=labels.reshape(-1),
                run_id=np.full(m, plan.run_id, dtype=np.int64),
                human_id=np.tile(human_ids[columns], picked.size),
                time=np.full(m, fork * dt),
                seed=np.full(m, generator_seed, dtype=np.int64),
                source=np.full(m, "generated"),
            )
        )
    return SampleBatch.concatenate(batches)


def _run_chunk(
    plans: Sequence[EncounterPlan],
    config: DatasetConfig,
    world_config: WorldConfig,
    human_config: HumanConfig,
    generator_seed: int,
    robot_config: RobotConfig = RobotConfig(),
    planner_config: PlannerConfig = PlannerConfig(),
    sensor: SensorConfig | None = None,
) -> SampleBatch:
    if config.counterfactual:
        return SampleBatch.concatenate(
            [
                run_counterfactual_encounter(
                    p,
                    config,
                    world_config,
                    human_config,
                    generator_seed=generator_seed,
                    robot_config=robot_config,
                    planner_config=planner_config,
                )
                for p in plans
            ]
        )
    return SampleBatch.concatenate(
        [
            run_encounter(
                p, config, world_config, human_config, generator_seed=generator_seed, sensor=sensor
            )
            for p in plans
        ]
    )


def _chunks(plans: list[EncounterPlan], size: int) -> Iterator[list[EncounterPlan]]:
    for i in range(0, len(plans), size):
        yield plans[i : i + size]


def generate_library(
    config: DatasetConfig = DatasetConfig(),
    *,
    seed: int = 0,
    jobs: int = 1,
    world_config: WorldConfig = WorldConfig(),
    human_config: HumanConfig = HumanConfig(),
    progress: bool | None = None,
    plan_filter: Callable[[EncounterPlan], bool] | None = None,
    recordings: Sequence[Recording] = (),
    robot_config: RobotConfig = RobotConfig(),
    planner_config: PlannerConfig = PlannerConfig(),
    sensor: SensorConfig | None = None,
) -> SampleBatch:
    """Generate the labelled trajectory library.

    Parameters
    ----------
    config : DatasetConfig
        Velocity and lane sets, encounters per command, people, label horizon.
    seed : int
        The generator seed; the same seed and config give the same samples bit for bit,
        whatever ``jobs``.
    jobs : int
        Parallel worker processes (joblib); 1 runs in this process.
    world_config, human_config : configs
        ``dt``, sensing range and ``delta_th``; the social forces.
    progress : bool or None
        Show a progress bar; ``None``: only when standard error is a terminal.
    plan_filter : callable, optional
        Keep only the planned encounters for which it returns True (to build partial
        libraries, e.g. with some situations removed).
    recordings : sequence of Recording
        When given, the people are these recorded pedestrians instead of simulated walkers
        (:func:`plan_recorded_encounters`).
    robot_config, planner_config : configs
        Kinematics and look-ahead of the counterfactual branches (``config.counterfactual``).
    sensor : SensorConfig or None
        The paper library's observations through this sensor and its tracker instead of the
        true people (:func:`run_encounter`); None: the true ones.

    Returns
    -------
    SampleBatch
        Samples in encounter order, ``source == "generated"``. With ``config.counterfactual``
        the encounters are those of the paper's library with the same seed, forked
        (:func:`run_counterfactual_encounter`); their fork seeds are drawn after the plans.
    """
    if sensor is not None and not sensor.is_ideal and (config.counterfactual or recordings):
        raise InterpnavError(
            "a library through a sensor is generated for the paper's library of simulated "
            "walkers only (not the counterfactual one, not recorded people)"
        )
    rng = np.random.default_rng(seed)
    plans = (
        plan_recorded_encounters(config, recordings, rng)
        if recordings
        else plan_encounters(config, rng)
    )
    if config.counterfactual:
        plans = plan_forks(plans, rng)
    if plan_filter is not None:
        plans = [p for p in plans if plan_filter(p)]
    chunks = list(_chunks(plans, _ENCOUNTERS_PER_TASK))
    show = sys.stderr.isatty() if progress is None else progress
    bar = None
    if show:
        from tqdm import tqdm

        bar = tqdm(total=len(plans), desc="generating encounters", unit="enc", file=sys.stderr)
    batches: list[SampleBatch] = []
    try:
        if jobs == 1:
            for chunk in chunks:
                batches.append(
                    _run_chunk(
                        chunk,
                        config,
                        world_config,
                        human_config,
                        seed,
                        robot_config,
                        planner_config,
                        sensor,
                    )
                )
                if bar is not None:
                    bar.update(len(chunk))
        else:
            from joblib import Parallel, delayed

            results = Parallel(n_jobs=jobs, return_as="generator")(
                delayed(_run_chunk)(
                    chunk,
                    config,
                    world_config,
                    human_config,
                    seed,
                    robot_config,
                    planner_config,
                    sensor,
                )
                for chunk in chunks
            )
            for chunk, batch in zip(chunks, results, strict=True):
                batches.append(batch)
                if bar is not None:
                    bar.update(len(chunk))
    finally:
        if bar is not None:
            bar.close()
    return SampleBatch.concatenate(batches)


#: Keys of :class:`~interpnav.config.LibraryConfig` / its ``dataset`` table that only the
#: counterfactual library uses: left out of a paper library's recipe, so that its recorded
#: configuration (and the built-in library's cache key) is what it was before they existed.
_COUNTERFACTUAL_ONLY_KEYS: tuple[str, ...] = ("robot", "planner")
_COUNTERFACTUAL_ONLY_DATASET_KEYS: tuple[str, ...] = (
    "counterfactual",
    "forks_per_run",
    "commands_per_fork",
)


def library_kind_of(config: LibraryConfig) -> LibraryKind:
    """The kind of library ``config`` generates: "counterfactual" or "paper"."""
    return "counterfactual" if config.dataset.counterfactual else "paper"


def generator_recipe(config: LibraryConfig) -> dict[str, object]:
    """The generator configuration as recorded in a manifest (and hashed for the cache).

    ``asdict(config)``, without the keys only the counterfactual library reads when it is the
    paper's library that is generated.
    """
    recipe: dict[str, object] = asdict(config)
    if not config.dataset.counterfactual:
        for key in _COUNTERFACTUAL_ONLY_KEYS:
            recipe.pop(key)
        dataset = recipe["dataset"]
        assert isinstance(dataset, dict)
        for key in _COUNTERFACTUAL_ONLY_DATASET_KEYS:
            dataset.pop(key)
    return recipe


def _created_utc() -> str | None:
    """``SOURCE_DATE_EPOCH`` as an ISO time, for byte-reproducible datasets; else None."""
    epoch = os.environ.get("SOURCE_DATE_EPOCH")
    if not epoch:
        return None
    try:
        moment = datetime.fromtimestamp(int(epoch), tz=UTC)
    except (ValueError, OverflowError):
        raise InterpnavError(f"SOURCE_DATE_EPOCH must be an integer, got {epoch!r}") from None
    return moment.isoformat()


def build_dataset(
    config: LibraryConfig = LibraryConfig(),
    *,
    seed: int = 0,
    jobs: int = 1,
    progress: bool | None = None,
    humans_from: Sequence[str | os.PathLike[str]] = (),
    sensor: SensorConfig | None = None,
) -> tuple[SampleBatch, DatasetMetadata]:
    """Generate the library and the metadata that goes with it in the dataset store.

    Parameters
    ----------
    config : LibraryConfig
        Generator, world and social-force configuration.
    seed : int
        The generator seed.
    jobs : int
        Parallel worker processes.
    progress : bool or None
        Progress bar; ``None``: only on a terminal.
    humans_from : sequence of path
        ETH/UCY recordings whose people replace the simulated walkers.
    sensor : SensorConfig or None
        Observations through this sensor and its tracker (:func:`run_encounter`); recorded
        in the metadata's generator configuration when it is not the ideal one.

    Returns
    -------
    (SampleBatch, DatasetMetadata)
        Ready for :func:`interpnav.io.create`. With ``SOURCE_DATE_EPOCH`` set, the metadata's
        creation time is that instant, so the same seed gives byte-identical files.
    """
    recordings = [load_scene(Path(path)) for path in humans_from]
    samples = generate_library(
        config.dataset,
        seed=seed,
        jobs=jobs,
        world_config=config.world,
        human_config=config.humans,
        progress=progress,
        recordings=recordings,
        robot_config=config.robot,
        planner_config=config.planner,
        sensor=sensor,
    )
    generator_config: dict[str, object] = generator_recipe(config)
    if recordings:
        generator_config["humans_from"] = [Path(p).name for p in humans_from]
    if sensor is not None and not sensor.is_ideal:
        generator_config["sensor"] = asdict(sensor)
    metadata = DatasetMetadata(
        delta_th_m=config.world.delta_th_m,
        velocities_mps=config.dataset.velocities_mps,
        lanes_m=config.dataset.lanes_m,
        generator_config=generator_config,
        generator_seed=seed,
        library_kind=library_kind_of(config),
    )
    created = _created_utc()
    if created is not None:
        metadata = dataclasses.replace(metadata, created_utc=created)
    return samples, metadata
