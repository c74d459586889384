"""The trajectory library in a map: encounters in corridors, doorways, corners and halls.

The open-space library (:mod:`interpnav.library.generator`) drives its robot along +x through
walkers crossing at every angle. In a building, people walk along corridors, step out of doors
and come round corners, and the robot cannot step far aside: the situations its local trees
are asked about differ. This module generates the same kind of library there.

A :class:`MapSite` is a map, the robot's route through it (as the planners plan it:
:func:`interpnav.runner.planner_context`) and the people who walk there, drawn for a seed by
the scenario's own crowd generator (``[[map_crowd]]``: starts and goals in free space, routes
round the obstacles). In every encounter the robot holds one velocity of the velocity set in
one lane of the lane set -- the lane an offset of the route, driven with the planners' own
lane following (:func:`interpnav.planners.pursuit.follow_lane`) -- and never reacts to people.
A (velocity, lane) pair whose lane line comes closer to an obstacle than the robot's radius
plus :data:`LANE_CLEARANCE_M` within the stretch the robot drives is not generated on that
site (a corridor 3.8 m wide has no lane 2 m off its centre line); a pair no site admits has no
encounters at all (the planners block those candidates there anyway).

The samples are the open-space library's: every decision step, each person within sensing
range gives the 8 attributes and the label (inside ``delta_th`` within the label horizon). The
attributes are measured as the planners measure them on the route (:meth:`MapSite.lane_frame`,
the frame of :meth:`~interpnav.planners.receding.CvMpcPlanner.lane_frame_now`): ``dx``, ``dy``
and ``theta`` in the frame of the route segment beside the robot, ``lane`` the robot's offset
from the route.

Determinism: every encounter is planned up front from one ``numpy.random.Generator`` (site,
people seed, world seed); the people of a seed come from the site's crowd generator, which
draws from that seed alone.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from interpnav.config import (
    DatasetConfig,
    HumanConfig,
    LibraryConfig,
    PlannerConfig,
    RobotConfig,
    WorldConfig,
    replace,
)
from interpnav.geometry import Map, Route
from interpnav.library.generator import labelled_samples
from interpnav.monitor.attributes import attributes_batch
from interpnav.sim import HumanSpec, World
from interpnav.types import (
    EpisodeRecord,
    FloatArray,
    InterpnavError,
    LaneFrame,
    Observation,
    SampleBatch,
)

__all__ = [
    "LANE_CLEARANCE_M",
    "PEOPLE_SEED_LOW",
    "MapEncounter",
    "MapEncounterPlan",
    "MapSite",
    "generate_map_library",
    "lane_is_clear",
    "plan_map_encounters",
    "run_map_encounter",
    "simulate_map_encounter",
]

#: A lane line must keep the robot's radius plus this from every obstacle, m.
LANE_CLEARANCE_M = 0.05
#: People seeds of map encounters are drawn in [PEOPLE_SEED_LOW, 2**31 - 1): far from the
#: seeds any table or development run uses (0..~2000), so no library meets a benchmark's crowd.
PEOPLE_SEED_LOW = 1_000_000_000
#: The encounter ends this far (along the route) before the route's end, so the robot never
#: slows down for its goal and holds its velocity throughout, m.
_END_MARGIN_M = 2.0
#: Spacing of the points at which a lane line is checked against the obstacles, m.
_CHECK_STEP_M = 0.1


@dataclass(frozen=True, eq=False)
class MapSite:
    """Where map encounters happen: a map and the robot's route through it.

    Parameters
    ----------
    name : str
        The site's name (its scenario's), recorded in the library's manifest.
    obstacles : Map
        The static obstacles.
    route : Route
        The robot's route from its start to its goal (lanes are offsets of it).
    """

    name: str
    obstacles: Map
    route: Route

    def lane_frame(self, position: FloatArray) -> LaneFrame:
        """The frame the planners measure the attributes of a robot at ``position`` in.

        :meth:`~interpnav.planners.receding.CvMpcPlanner.lane_frame_now`'s rule: on a straight
        route the start-goal frame, on a bent one the frame of the route segment beside the
        robot (``lane`` its offset from the route).

        Parameters
        ----------
        position : array of shape (2,)
            The robot's world position, m.
        """
        waypoints = self.route.waypoints
        if self.route.is_straight:
            return LaneFrame.from_start_goal(waypoints[0], waypoints[-1])
        arc = float(self.route.project(np.asarray(position, dtype=np.float64))[0][0])
        return self.route.segment_frame(arc)


@dataclass(frozen=True, eq=False)
class MapEncounterPlan:
    """One map encounter, fully determined before it is simulated.

    Parameters
    ----------
    run_id : int
        Index of the encounter in the library.
    site : MapSite
        The map and route.
    robot_speed_mps : float
        The robot's speed, m/s.
    lane_m : float
        The robot's lane: its offset from the route, m (left positive).
    humans : tuple of HumanSpec
        The people of the encounter (the site's crowd for ``people_seed``).
    people_seed : int
        The seed the people were drawn with.
    world_seed : int
        Seed of the encounter's world (tracker noise).
    """

    run_id: int
    site: MapSite
    robot_speed_mps: float
    lane_m: float
    humans: tuple[HumanSpec, ...]
    people_seed: int
    world_seed: int


def _driven_length_m(site: MapSite, speed_mps: float, duration_s: float) -> float:
    """How far along the route an encounter at ``speed_mps`` drives, m."""
    return max(0.0, min(speed_mps * duration_s, site.route.length_m - _END_MARGIN_M))


def lane_is_clear(
    site: MapSite, speed_mps: float, lane_m: float, duration_s: float, robot_radius_m: float
) -> bool:
    """Whether the lane line ``lane_m`` keeps the robot clear of the obstacles where it drives.

    The lane line (the route's points at offset ``lane_m``) is checked every
    ``_CHECK_STEP_M`` along the stretch an encounter at ``speed_mps`` drives, plus one robot
    radius beyond, against ``robot_radius_m + LANE_CLEARANCE_M``.

    Parameters
    ----------
    site : MapSite
        The map and route.
    speed_mps, lane_m : float
        The encounter's velocity (m/s) and lane (m).
    duration_s : float
        The encounter's length, s.
    robot_radius_m : float
        The robot's radius, m.
    """
    if site.obstacles.is_empty:
        return True
    driven_m = _driven_length_m(site, speed_mps, duration_s)
    length_m = min(driven_m + robot_radius_m, site.route.length_m)
    arc = np.arange(0.0, length_m + 1e-9, _CHECK_STEP_M)
    points = site.route.point_at(arc, np.full(arc.shape, lane_m))
    return bool(site.obstacles.signed_distance_m(points).min() >= robot_radius_m + LANE_CLEARANCE_M)


def plan_map_encounters(
    config: DatasetConfig,
    sites: Sequence[MapSite],
    people: Callable[[int, int], tuple[HumanSpec, ...]],
    rng: np.random.Generator,
    *,
    robot_radius_m: float,
) -> list[MapEncounterPlan]:
    """Plan every map encounter: each (velocity, lane) pair ``runs_per_command`` times.

    Each encounter draws, from ``rng``, a site among those whose lane line is clear for that
    pair (:func:`lane_is_clear`), a people seed and a world seed. A pair no site admits gets
    no encounter and draws nothing.

    Parameters
    ----------
    config : DatasetConfig
        Velocity and lane sets, encounters per command, encounter duration.
    sites : sequence of MapSite
        Where the encounters happen.
    people : callable
        ``people(site_index, seed)``: the site's people for a seed (the scenario's crowd).
    rng : numpy.random.Generator
        The one generator every draw comes from.
    robot_radius_m : float
        The robot's radius, m (for the lane check).

    Returns
    -------
    list of MapEncounterPlan
        Velocity-major, then lane, then repetition.

    Raises
    ------
    InterpnavError
        No site is given.
    """
    if not sites:
        raise InterpnavError("no map site to build the library in")
    duration = config.encounter_duration_s
    plans: list[MapEncounterPlan] = []
    for velocity in config.grid.velocities:
        for lane in config.grid.lanes:
            admitted = [
                i
                for i, site in enumerate(sites)
                if lane_is_clear(site, velocity, lane, duration, robot_radius_m)
            ]
            if not admitted:
                continue
            for _ in range(config.runs_per_command):
                index = admitted[int(rng.integers(len(admitted)))]
                people_seed = int(rng.integers(PEOPLE_SEED_LOW, 2**31 - 1))
                plans.append(
                    MapEncounterPlan(
                        run_id=len(plans),
                        site=sites[index],
                        robot_speed_mps=float(velocity),
                        lane_m=float(lane),
                        humans=people(index, people_seed),
                        people_seed=people_seed,
                        world_seed=int(rng.integers(0, 2**31 - 1)),
                    )
                )
    return plans


def _map_world(
    plan: MapEncounterPlan,
    config: DatasetConfig,
    world_config: WorldConfig,
    human_config: HumanConfig,
    robot_config: RobotConfig,
) -> World:
    """The reset world of one map encounter: the robot in its lane at its speed."""
    route = plan.site.route
    start = route.point_at(0.0, plan.lane_m)[0]
    goal = route.point_at(route.length_m, plan.lane_m)[0]
    world = World(
        plan.humans,
        robot_start=start,
        robot_goal=goal,
        robot_heading=float(route.headings_rad[0]),
        robot_initial_speed_mps=plan.robot_speed_mps,
        world=replace(world_config, time_limit_s=config.encounter_duration_s),
        human_config=human_config,
        # The robot's own turn limits (it must follow the route round bends) but its speed
        # capped at the encounter's, so it holds that speed as the open-space library's does.
        robot_config=replace(robot_config, max_speed_mps=max(plan.robot_speed_mps, 1e-3)),
        shadow=False,
        record=True,
        tracking_noise_m=config.tracking_noise_m,
        obstacles=plan.site.obstacles,
    )
    world.reset(seed=plan.world_seed)
    return world


@dataclass(frozen=True, eq=False)
class MapEncounter:
    """One simulated map encounter.

    Parameters
    ----------
    samples : SampleBatch
        Its labelled samples.
    episode : EpisodeRecord
        The world's record (people and robot at every step, wall contacts).
    observations : tuple of Observation
        The observations the samples were computed from, one per decision step with someone
        in range (kept only when asked for: a test's, not the generator's).
    """

    samples: SampleBatch
    episode: EpisodeRecord
    observations: tuple[Observation, ...] = ()


def run_map_encounter(
    plan: MapEncounterPlan,
    config: DatasetConfig,
    world_config: WorldConfig,
    human_config: HumanConfig,
    *,
    generator_seed: int,
    robot_config: RobotConfig = RobotConfig(),
    planner_config: PlannerConfig = PlannerConfig(),
) -> SampleBatch:
    """Simulate one map encounter and return its labelled samples.

    :func:`simulate_map_encounter`'s samples; the parameters are its.
    """
    return simulate_map_encounter(
        plan,
        config,
        world_config,
        human_config,
        generator_seed=generator_seed,
        robot_config=robot_config,
        planner_config=planner_config,
    ).samples


def simulate_map_encounter(
    plan: MapEncounterPlan,
    config: DatasetConfig,
    world_config: WorldConfig,
    human_config: HumanConfig,
    *,
    generator_seed: int,
    robot_config: RobotConfig = RobotConfig(),
    planner_config: PlannerConfig = PlannerConfig(),
    keep_observations: bool = False,
) -> MapEncounter:
    """Simulate one map encounter: its labelled samples and the world's record.

    The robot follows its lane of the route with the planners' lane following at the plan's
    speed until ``encounter_duration_s`` or until it is ``_END_MARGIN_M`` from the route's end.

    Parameters
    ----------
    plan : MapEncounterPlan
        The encounter.
    config : DatasetConfig
        Decision step, label horizon, encounter duration, lane set.
    world_config, human_config : configs
        ``delta_th``, sensing range and ``dt``; the social forces.
    generator_seed : int
        Recorded as every sample's provenance.
    robot_config : RobotConfig
        The robot's radius, model and turn limits (its speed limit is the plan's speed).
    planner_config : PlannerConfig
        The look-ahead of the lane following.
    keep_observations : bool
        Keep the observations the samples come from (:attr:`MapEncounter.observations`).

    Returns
    -------
    MapEncounter
        Samples step by step, then person; ``source == "generated"``.
    """
    from interpnav.planners.pursuit import follow_lane

    dt = world_config.dt_s
    site = plan.site
    route = site.route
    world = _map_world(plan, config, world_config, human_config, robot_config)
    goal = route.waypoints[-1]
    stop_at_m = route.length_m - _END_MARGIN_M
    every = max(1, round(config.decision_dt_s / dt))
    human_column = {h.human_id: i for i, h in enumerate(plan.humans)}
    steps: list[int] = []
    columns: list[int] = []
    rows: list[FloatArray] = []
    kept: list[Observation] = []
    step = 0
    while True:
        robot = world.robot
        if step % every == 0:
            observation = world.observe()
            if observation.humans:
                if keep_observations:
                    kept.append(observation)
                n = len(observation.humans)
                rows.append(
                    attributes_batch(
                        np.repeat(robot.position[None, :], n, axis=0),
                        np.repeat(robot.velocity[None, :], n, axis=0),
                        np.full(n, robot.motion_heading),
                        np.array([h.position for h in observation.humans]),
                        np.array([h.velocity for h in observation.humans]),
                        config.lanes_m,
                        site.lane_frame(robot.position),
                    )
                )
                steps.extend([step] * n)
                columns.extend(human_column[h.human_id] for h in observation.humans)
        arc = float(route.project(robot.position)[0][0])
        if world.terminated or world.truncated or arc >= stop_at_m:
            break
        command = follow_lane(
            robot,
            route,
            goal,
            plan.robot_speed_mps,
            plan.lane_m,
            planner=planner_config,
            model=robot_config.model,
            goal_lane_m=None,
            cap_speed="last-stretch",
        )
        world.advance(command)
        step += 1
    episode = world.episode()
    if not steps:
        return MapEncounter(SampleBatch.empty(), episode)
    samples = labelled_samples(
        episode,
        np.concatenate(rows),
        steps,
        columns,
        human_ids=[h.human_id for h in plan.humans],
        run_id=plan.run_id,
        generator_seed=generator_seed,
        delta_th_m=world_config.delta_th_m,
        label_horizon_s=config.label_horizon_s,
    )
    return MapEncounter(samples, episode, tuple(kept))


#: Encounters simulated per parallel task.
_ENCOUNTERS_PER_TASK = 25


def _run_chunk(
    plans: Sequence[MapEncounterPlan], config: LibraryConfig, generator_seed: int
) -> SampleBatch:
    return SampleBatch.concatenate(
        [
            run_map_encounter(
                p,
                config.dataset,
                config.world,
                config.humans,
                generator_seed=generator_seed,
                robot_config=config.robot,
                planner_config=config.planner,
            )
            for p in plans
        ]
    )


def generate_map_library(
    config: LibraryConfig,
    sites: Sequence[MapSite],
    people: Callable[[int, int], tuple[HumanSpec, ...]],
    *,
    seed: int = 0,
    jobs: int = 1,
    progress: bool | None = None,
) -> SampleBatch:
    """Generate the labelled library of encounters in ``sites``.

    Parameters
    ----------
    config : LibraryConfig
        The encounters (``dataset``: grid, encounters per command, duration, label horizon),
        the world (``dt``, sensing range, ``delta_th``), the walkers' forces, the robot
        (radius, model, turn limits) and the planner (look-ahead of the lane following).
    sites : sequence of MapSite
        Where the encounters happen.
    people : callable
        ``people(site_index, seed)``: the site's people for a seed.
    seed : int
        The generator seed; the same seed, config and sites give the same samples bit for
        bit, whatever ``jobs``.
    jobs : int
        Parallel worker processes (joblib); 1 runs in this process.
    progress : bool or None
        Show a progress bar; ``None``: only when standard error is a terminal.

    Returns
    -------
    SampleBatch
        Samples in encounter order (:func:`plan_map_encounters`), ``source == "generated"``.

    Raises
    ------
    InterpnavError
        The counterfactual library is asked for (it is not generated in maps), or no site.
    """
    if config.dataset.counterfactual:
        raise InterpnavError("the counterfactual library is not generated in maps")
    rng = np.random.default_rng(seed)
    plans = plan_map_encounters(
        config.dataset, sites, people, rng, robot_radius_m=config.robot.radius_m
    )
    chunks = [
        plans[i : i + _ENCOUNTERS_PER_TASK] for i in range(0, len(plans), _ENCOUNTERS_PER_TASK)
    ]
    show = sys.stderr.isatty() if progress is None else progress
    bar = None
    if show:
        from tqdm import tqdm

        bar = tqdm(total=len(plans), desc="generating map encounters", unit="enc", file=sys.stderr)
    batches: list[SampleBatch] = []
    try:
        if jobs == 1:
            for chunk in chunks:
                batches.append(_run_chunk(chunk, config, seed))
                if bar is not None:
                    bar.update(len(chunk))
        else:
            from joblib import Parallel, delayed

            results = Parallel(n_jobs=jobs, return_as="generator")(
                delayed(_run_chunk)(chunk, config, seed) for chunk in chunks
            )
            for chunk, batch in zip(chunks, results, strict=True):
                batches.append(batch)
                if bar is not None:
                    bar.update(len(chunk))
    finally:
        if bar is not None:
            bar.close()
    return SampleBatch.concatenate(batches)
