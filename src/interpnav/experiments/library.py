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
    RobotConfig,
    WorldConfig,
    replace,
)
from interpnav.experiments.recorded import load_scene, recorded_humans
from interpnav.io import DatasetMetadata
from interpnav.io.ethucy import Recording, crossing_line
from interpnav.monitor.attributes import attributes_batch
from interpnav.sim import HumanSpec, World
from interpnav.types import Command, FloatArray, InterpnavError, LaneFrame, SampleBatch

__all__ = [
    "EncounterPlan",
    "build_dataset",
    "generate_library",
    "label_interfering",
    "plan_encounters",
    "plan_recorded_encounters",
    "run_encounter",
]

#: Encounters simulated per parallel task: large enough to amortise task overhead.
_ENCOUNTERS_PER_TASK = 25
#: Random windows tried before giving up on finding people in a recording.
_WINDOW_ATTEMPTS = 100
#: The robot's goal lies this far beyond where it can get in an encounter, so it never
#: arrives (an arrival would end the encounter early), m.
_GOAL_MARGIN_M = 50.0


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
    """

    run_id: int
    robot_speed_mps: float
    lane_m: float
    humans: tuple[HumanSpec, ...]
    world_seed: int
    frame: LaneFrame = field(default_factory=LaneFrame)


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


def label_interfering(inside: np.ndarray, horizon_steps: int | None) -> np.ndarray:
    """Labels from the steps at which the robot is within ``delta_th`` of one person.

    Parameters
    ----------
    inside : array of shape (T,), bool
        Whether the robot is closer than ``delta_th`` to the person at each step.
    horizon_steps : int or None
        A step is interfering when ``inside`` holds at it or within this many later steps;
        ``None``: at any later step.

    Returns
    -------
    array of shape (T,), bool
    """
    inside = np.asarray(inside, dtype=bool)
    steps = inside.shape[0]
    # Index of the next step (>= k) at which the robot is inside, or a sentinel past the end.
    sentinel = np.iinfo(np.int64).max // 2
    marks = np.where(inside, np.arange(steps), sentinel)
    next_inside = np.minimum.accumulate(marks[::-1])[::-1]
    if horizon_steps is None:
        return np.asarray(next_inside < sentinel)
    return np.asarray(next_inside - np.arange(steps) <= horizon_steps)


def run_encounter(
    plan: EncounterPlan,
    config: DatasetConfig,
    world_config: WorldConfig,
    human_config: HumanConfig,
    *,
    generator_seed: int,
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
    """
    dt = world_config.dt_s
    world_config = replace(world_config, time_limit_s=config.encounter_duration_s)
    frame = plan.frame
    travel_m = plan.robot_speed_mps * config.encounter_duration_s + _GOAL_MARGIN_M
    world = World(
        plan.humans,
        robot_start=frame.to_world(np.array([0.0, plan.lane_m])),
        robot_goal=frame.to_world(np.array([travel_m, plan.lane_m])),
        robot_initial_speed_mps=plan.robot_speed_mps,
        world=world_config,
        human_config=human_config,
        # The library's robot holds its speed exactly: no acceleration limit gets in the way.
        robot_config=RobotConfig(max_speed_mps=max(plan.robot_speed_mps, 1e-3)),
        shadow=False,
        record=True,
        tracking_noise_m=config.tracking_noise_m,
    )
    world.reset(seed=plan.world_seed)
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
            for h in observation.humans:
                steps.append(step)
                columns.append(human_column[h.human_id])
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

    episode = world.episode()
    offset = episode.human_position - episode.robot_position[:, None, :]
    with np.errstate(invalid="ignore"):
        inside = np.hypot(offset[..., 0], offset[..., 1]) < world_config.delta_th_m
    horizon = (
        None if config.label_horizon_s is None else math.ceil(config.label_horizon_s / dt - 1e-9)
    )
    labels = np.stack([label_interfering(inside[:, i], horizon) for i in range(inside.shape[1])], 1)
    step_index = np.array(steps, dtype=np.int64)
    column_index = np.array(columns, dtype=np.int64)
    n = step_index.shape[0]
    return SampleBatch(
        attributes=attributes,
        interfering=labels[step_index, column_index],
        run_id=np.full(n, plan.run_id, dtype=np.int64),
        human_id=np.array([plan.humans[c].human_id for c in columns], dtype=np.int64),
        time=step_index.astype(np.float64) * dt,
        seed=np.full(n, generator_seed, dtype=np.int64),
        source=np.full(n, "generated"),
    )


def _run_chunk(
    plans: Sequence[EncounterPlan],
    config: DatasetConfig,
    world_config: WorldConfig,
    human_config: HumanConfig,
    generator_seed: int,
) -> SampleBatch:
    return SampleBatch.concatenate(
        [
            run_encounter(p, config, world_config, human_config, generator_seed=generator_seed)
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

    Returns
    -------
    SampleBatch
        Samples in encounter order, ``source == "generated"``.
    """
    rng = np.random.default_rng(seed)
    plans = (
        plan_recorded_encounters(config, recordings, rng)
        if recordings
        else plan_encounters(config, rng)
    )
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
                batches.append(_run_chunk(chunk, config, world_config, human_config, seed))
                if bar is not None:
                    bar.update(len(chunk))
        else:
            from joblib import Parallel, delayed

            results = Parallel(n_jobs=jobs, return_as="generator")(
                delayed(_run_chunk)(chunk, config, world_config, human_config, seed)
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
    )
    generator_config: dict[str, object] = asdict(config)
    if recordings:
        generator_config["humans_from"] = [Path(p).name for p in humans_from]
    metadata = DatasetMetadata(
        delta_th_m=config.world.delta_th_m,
        velocities_mps=config.dataset.velocities_mps,
        lanes_m=config.dataset.lanes_m,
        generator_config=generator_config,
        generator_seed=seed,
    )
    created = _created_utc()
    if created is not None:
        metadata = dataclasses.replace(metadata, created_utc=created)
    return samples, metadata
