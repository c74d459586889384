"""One closed-loop run: a scenario, a planner, a seed -> a :class:`RunRecord`.

:func:`run_episode` is the loop: build the seeded scene, reset the world and the planner,
then step until the goal or the time limit, recording every planner output. With learning on
disk, the samples the planner learns are appended to the dataset in batches (each append is
crash-safe, see :func:`interpnav.io.append`), so a run killed at any moment leaves a loadable
dataset holding every batch appended before the kill.

:func:`scenario_dataset` finds the training data of a scenario (the built-in library for its
``delta_th``, or a given dataset, checked against the scenario) and :func:`planner_context`
turns a scenario, its training data and a seed into what a planner may know
(:func:`interpnav.planners.registry.build_planner` makes the planner from it).
"""

from __future__ import annotations

import gc
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Final, Literal

import numpy as np

from interpnav.config import DatasetConfig
from interpnav.geometry import Map, Route
from interpnav.io import Dataset, append, load
from interpnav.io.run_dir import (
    PlannerTrace,
    RunMetrics,
    RunRecord,
    SeenTracks,
    command_rows,
    leaf_tree_dict,
    tree_to_dict,
)
from interpnav.library.builtin import builtin_library
from interpnav.metrics import EpisodeMetrics, correction_validity, episode_metrics
from interpnav.metrics.corrections import AppliedCorrection
from interpnav.metrics.tracking import MOT_THRESHOLD_M, MotFrame, clear_mot, track_identities
from interpnav.monitor import Decision
from interpnav.planners.base import Planner, PlannerOutput
from interpnav.planners.monitored import MonitoredPlanner
from interpnav.planners.registry import (
    NO_TRAINING,
    ROUTE_MARGIN_M,
    PlannerContext,
    TrainingSource,
    build_planner,
    fit_global_tree,
)
from interpnav.planners.validation import LearningPlanner, leaf_provenance
from interpnav.runner.corrections import (
    applied_corrections,
    correction_horizon_s,
    correction_rule,
)
from interpnav.runner.map_record import nearest_obstacle_record
from interpnav.scenarios import Scenario, ScenarioError, Scene
from interpnav.sim import World
from interpnav.types import (
    ATTRIBUTE_NAMES,
    ROBOT_ATTRIBUTES,
    InterpnavError,
    LaneFrame,
    Observation,
    RobotState,
    SampleBatch,
    TrackedHuman,
)

if TYPE_CHECKING:
    from interpnav.monitor.global_tree import GlobalTreeMonitor

__all__ = [
    "APPEND_BATCH_SAMPLES",
    "DatasetTraining",
    "DecisionStep",
    "DecisionStepper",
    "EpisodeStart",
    "LearningMode",
    "decision_record",
    "episode_route",
    "make_planner",
    "planner_context",
    "planner_correction",
    "run_episode",
    "scenario_dataset",
    "start_episode",
]

LearningMode = Literal["off", "memory", "disk"]
#: Learned samples are appended to the dataset on disk at every violation (Case 1) and
#: otherwise once this many are pending (an append re-reads the whole dataset and costs a few
#: fsyncs, so not every step), samples.
APPEND_BATCH_SAMPLES: Final[int] = 64


# ------------------------------------------------------------------------------ data


def scenario_dataset(
    scenario: Scenario,
    dataset_path: str | Path | None = None,
    *,
    on_rebuild: Callable[[str], None] | None = None,
) -> Dataset:
    """The training data of a scenario, checked against its ``delta_th`` and training grid.

    Parameters
    ----------
    scenario : Scenario
        The scenario.
    dataset_path : path-like or None
        A dataset directory; ``None``: the built-in library generated for the scenario's
        ``delta_th`` (built into the cache on first use).
    on_rebuild : callable, optional
        Told in one line why a cached library is being built.

    Returns
    -------
    Dataset
        The whole dataset (the scenario's exclusions are applied by :class:`DatasetTraining`).

    Raises
    ------
    InterpnavError
        The dataset's ``delta_th`` or grid disagrees with the scenario, or it is unreadable.
    """
    grid = scenario.grid
    if dataset_path is not None:
        return load(dataset_path, expect_delta_th_m=scenario.delta_th_m, expect_grid=grid)
    defaults = DatasetConfig()
    if grid != defaults.grid:
        raise ScenarioError(
            f"{scenario.source}: the built-in library has the velocity set "
            f"{list(defaults.velocities_mps)} m/s and lane set {list(defaults.lanes_m)} m; "
            "this scenario expects another grid, so give it a dataset (--dataset)"
        )
    return builtin_library(scenario.delta_th_m, on_rebuild=on_rebuild)


class DatasetTraining:
    """The training data of one loaded dataset, for one scenario (selected and fitted once).

    Parameters
    ----------
    dataset : Dataset
        The dataset, already checked against the scenario's ``delta_th`` and grid.
    scenario : Scenario
        Its ``[training]`` table selects the samples; its settings fit the global tree.
    """

    def __init__(self, dataset: Dataset, scenario: Scenario) -> None:
        self.dataset = dataset
        self.scenario = scenario
        self._samples: SampleBatch | None = None
        self._global_tree: GlobalTreeMonitor | None = None

    @property
    def library_kind(self) -> str:
        """The dataset's library kind (from its manifest)."""
        return self.dataset.metadata.library_kind

    def samples(self) -> SampleBatch:
        """The dataset's samples the scenario's ``[training]`` table keeps (computed once).

        Raises
        ------
        ScenarioError
            When the exclusions remove every sample.
        """
        if self._samples is None:
            samples = self.scenario.config.training.select(self.dataset.samples)
            if len(samples) == 0:
                raise ScenarioError(
                    f"{self.scenario.source}: [training] exclude removes every sample"
                )
            self._samples = samples
        return self._samples

    def global_tree(self) -> GlobalTreeMonitor:
        """The global tree on :meth:`samples` (fitted once)."""
        if self._global_tree is None:
            config = self.scenario.config
            self._global_tree = fit_global_tree(
                self.samples(),
                monitor=config.monitor,
                sensing_range_m=config.world.sensing_range_m,
                grid=self.scenario.grid,
            )
        return self._global_tree


def episode_route(scenario: Scenario) -> Route | None:
    """The robot's route through the scenario's map, the one its planners follow.

    Parameters
    ----------
    scenario : Scenario
        The scene.

    Returns
    -------
    Route or None
        The shortest path on the map inflated by the robot's radius and
        :data:`ROUTE_MARGIN_M` (by the radius alone through a passage narrower than that);
        None in open space, where the route is the start-goal line.
    """
    if scenario.map.is_empty:
        return None
    try:
        return scenario.robot_route(ROUTE_MARGIN_M)
    except ScenarioError:  # a passage narrower than the margin: the tightest route
        return scenario.robot_route(0.0)


def planner_context(
    scenario: Scenario,
    training: TrainingSource = NO_TRAINING,
    *,
    seed: int = 0,
    learning: bool | None = None,
) -> PlannerContext:
    """What a planner of ``scenario`` may know for the episode of ``seed``.

    The one place a scenario becomes a :class:`~interpnav.planners.registry.PlannerContext`:
    ``run``, ``bench``, ``demo`` and the environment make their planners' contexts here. The
    scenario itself is passed on only as the oracles' shadow world.

    Parameters
    ----------
    scenario : Scenario
        Robot, planner, monitor, world and people settings, and the training grid.
    training : TrainingSource
        The training data (and their kind).
    seed : int
        The episode's seed, >= 0.
    learning : bool or None
        Online validation on for the planners that learn; ``None``: on unless the
        scenario's learning mode is ``off``.
    """
    config = scenario.config
    obstacles = scenario.map
    route = episode_route(scenario)
    return PlannerContext(
        robot=config.robot,
        planner=config.planner,
        monitor=config.monitor,
        world=scenario.world_config,
        humans=config.humans,
        grid=scenario.grid,
        training=training,
        seed=seed,
        learning=config.scenario.learning != "off" if learning is None else learning,
        shadow=scenario,
        map=obstacles,
        route=route,
        planner_params=config.planners,
        sensor=scenario.sensor,
    )


def make_planner(
    name: str,
    scenario: Scenario,
    dataset: Dataset | None = None,
    *,
    learning: bool | None = None,
    seed: int = 0,
) -> Planner:
    """The planner ``name`` for ``scenario`` and a loaded dataset, not yet reset.

    Shorthand for ``build_planner(name, planner_context(scenario, DatasetTraining(dataset,
    scenario), seed=seed, learning=learning))``, for callers holding a loaded dataset.

    Parameters
    ----------
    name : str
        A name of :func:`interpnav.planners.registry.planner_names`.
    scenario : Scenario
        Planner, monitor, robot and world configuration come from it.
    dataset : Dataset or None
        Training data (required by the planners that need a dataset); the scenario's
        exclusions are applied and its library kind fixes the question the trees are asked.
    learning : bool or None
        Online validation on; ``None``: on unless the scenario's learning mode is ``off``.
    seed : int
        The run's seed (the oracle reads that seed's crowd).

    Raises
    ------
    InterpnavError
        An unknown name (listing the known ones), or a planner that needs data given none.
    """
    training = NO_TRAINING if dataset is None else DatasetTraining(dataset, scenario)
    return build_planner(name, planner_context(scenario, training, seed=seed, learning=learning))


@dataclass(frozen=True, eq=False)
class EpisodeStart:
    """An episode of a scenario at time 0: the seeded scene, reset, and the planner's stream.

    Parameters
    ----------
    scenario : Scenario
        The scenario with everything its seed decides made explicit (:meth:`Scenario.for_seed`).
    scene : Scene
        The seeded scene; its world is reset.
    observation : Observation
        What the robot senses at time 0.
    planner_rng : numpy.random.Generator
        The planner's only randomness (seeded from the scene's planner seed).
    """

    scenario: Scenario
    scene: Scene
    observation: Observation
    planner_rng: np.random.Generator

    @property
    def world(self) -> World:
        """The scene's world (reset)."""
        return self.scene.world


def start_episode(scenario: Scenario, seed: int) -> EpisodeStart:
    """Build the scene of ``seed``, reset its world, and seed the planner's generator.

    The one place an episode is seeded: :func:`run_episode` (and so ``interpnav run`` and
    every benchmark trial) and the Gymnasium environment start their episodes here, so the
    same scenario and seed give the same crowd everywhere.

    Parameters
    ----------
    scenario : Scenario
        The scene description.
    seed : int
        The run's seed, >= 0.

    Returns
    -------
    EpisodeStart
    """
    # What the seed leaves open (a recorded scene's window and line) is fixed first, so the
    # scenario written with the run is the one that ran.
    scenario = scenario.for_seed(seed)
    scene = scenario.build(seed)
    observation = scene.world.reset(seed=scene.world_seed)
    return EpisodeStart(
        scenario=scenario,
        scene=scene,
        observation=observation,
        planner_rng=np.random.default_rng(scene.planner_seed),
    )


# ------------------------------------------------------------------------------ records


def _query_state(
    output: PlannerOutput, robot: RobotState, frame: LaneFrame, route: Route | None
) -> dict[str, float]:
    """The state the monitor was asked with (the ghost's or the robot's); in a map the lane is
    the offset from the route, as the planners measure it."""
    decision = output.decision
    assert decision is not None
    if output.query_is_ghost and output.ghost_position is not None:
        # The ghost drives along the frame (the route) at its speed, in its lane (the
        # current command).
        speed, lane = decision.current_command
        x, y = (float(v) for v in output.ghost_position)
        if route is None:
            heading = frame.angle
        else:
            heading = float(route.heading_at(route.project(output.ghost_position)[0])[0])
    else:
        x, y = (float(v) for v in robot.position)
        speed, heading = robot.speed, robot.motion_heading
        if route is None:
            lane = float(frame.to_frame(robot.position)[1])
        else:
            lane = float(route.lateral_offset_m(robot.position)[0])
    return {"x": x, "y": y, "heading": heading, "speed": speed, "lane": lane}


def _correction_tree(decision: Decision) -> dict[str, Any] | None:
    correction = decision.correction
    if correction is None:
        return None
    if correction.tree is not None:
        return tree_to_dict(correction.tree, ROBOT_ATTRIBUTES)
    return None


def _learned_record(
    planner: Planner, decision: Decision, learned_before: int
) -> dict[str, Any] | None:
    """Where the leaf samples of a decision's predictions came from, when any was learned."""
    if not isinstance(planner, LearningPlanner):
        return None
    record: dict[str, Any] = {}
    predictions = leaf_provenance(planner, decision.predictions, learned_before=learned_before)
    if predictions:
        record["predictions"] = predictions
    chosen = [
        o
        for o in decision.whatif
        if decision.command is not None
        and tuple(o.command) == tuple(decision.command)
        and (o.admissible or o.fallback)
    ]
    if chosen:
        option = leaf_provenance(planner, chosen[-1].predictions, learned_before=learned_before)
        if option:
            record["chosen_option"] = option
    return record or None


def decision_record(
    step: int,
    time_s: float,
    output: PlannerOutput,
    robot: RobotState,
    frame: LaneFrame,
    learned: dict[str, Any] | None = None,
    *,
    decision_json: dict[str, Any] | None = None,
    route: Route | None = None,
) -> dict[str, Any]:
    """The JSON record of one decision (one line of ``decisions.jsonl``).

    Parameters
    ----------
    step : int
        Control step of the decision.
    time_s : float
        Its time, s.
    output : PlannerOutput
        The planner's output of that step (with a decision).
    robot : RobotState
        The robot's state at that step.
    frame : LaneFrame
        The start-goal frame.
    learned : dict or None
        Where the leaf samples came from when some were learned at run time (see
        :func:`interpnav.planners.validation.leaf_provenance`): ``predictions`` (human id ->
        counts) and ``chosen_option`` (the same for the chosen what-if option's predictions).
    decision_json : dict or None
        ``output.decision.to_dict()`` when the caller made it already (made here otherwise).
    route : Route or None
        The robot's route through a map: the recorded lane is then the offset from it, as
        the planners measure it (None: open space, the offset from ``frame``'s line).

    Returns
    -------
    dict
        ``step``, ``time_s``, ``query`` ("robot" or "ghost"), ``query_state`` (x, y m,
        heading rad, speed m/s, lane m), ``mode``, ``decision_ms``, ``decision``
        (:meth:`Decision.to_dict`), ``local_trees`` (human id -> TREE),
        ``correction_tree`` (TREE or null), ``return_check`` (the nominal-command decision
        when the planner asked whether to return to nominal, else null), ``learned``
        (``learned`` above, or null when no leaf sample was learned at run time).
    """
    decision = output.decision
    if decision is None:
        raise InterpnavError(f"step {step}: no decision to record")
    local_trees: dict[str, Any] = {}
    for prediction in decision.predictions:
        key = str(prediction.human_id)
        if prediction.tree is not None:
            local_trees[key] = tree_to_dict(prediction.tree, ATTRIBUTE_NAMES)
        else:
            local_trees[key] = leaf_tree_dict(prediction.local_labels, ATTRIBUTE_NAMES)
    return {
        "step": step,
        "time_s": time_s,
        "query": "ghost" if output.query_is_ghost else "robot",
        "query_state": _query_state(output, robot, frame, route),
        "mode": output.mode,
        "decision_ms": output.decision_ms,
        "decision": decision.to_dict() if decision_json is None else decision_json,
        "local_trees": local_trees,
        "correction_tree": _correction_tree(decision),
        "return_check": output.return_check.to_dict() if output.return_check else None,
        "learned": learned,
    }


def planner_correction(planner: Planner) -> str:
    """The correction a planner's own monitor makes (``tree``, ``whatif``; "" for none)."""
    if isinstance(planner, MonitoredPlanner) and planner.decision_source is None:
        return planner.monitor_config.correction
    return ""


def episode_fields(metrics: EpisodeMetrics) -> dict[str, Any]:
    """The :class:`~interpnav.io.run_dir.RunMetrics` fields read off an episode's metrics, the
    same for a simulated run and a replay (undefined values, NaN, as None)."""
    return {
        "interference_free": metrics.interference_free,
        "interference_events": metrics.interference_count,
        "min_distance_m": metrics.min_robot_human_distance_m,
        "path_length_m": metrics.robot_path_length_m,
        "collisions": metrics.collision_count,
        "collision_free": metrics.collision_free,
        "min_time_to_collision_s": metrics.min_time_to_collision_s,
        "intimate_time_share": metrics.intimate_time_share,
        "personal_time_share": metrics.personal_time_share,
        "social_time_share": metrics.social_time_share,
        "path_irregularity_rad": _defined(metrics.path_irregularity_rad),
        "mean_jerk_mps3": _defined(metrics.mean_jerk_mps3),
        "wall_collisions": metrics.wall_collisions,
        "max_obstacle_overlap_m": metrics.max_obstacle_overlap_m,
        "collisions_while_moving": metrics.collisions_while_moving,
        "contacts": (
            None if metrics.contacts is None else [event.to_dict() for event in metrics.contacts]
        ),
    }


def _percentiles(values: list[float]) -> dict[str, float]:
    if not values:
        return {"p50": 0.0, "p95": 0.0, "max": 0.0}
    array = np.asarray(values)
    return {
        "p50": float(np.percentile(array, 50)),
        "p95": float(np.percentile(array, 95)),
        "max": float(array.max()),
    }


def _defined(value: float) -> float | None:
    """A metric that may be undefined (NaN, e.g. the jerk of a 2-row episode) as None."""
    return None if np.isnan(value) else float(value)


def _triggered_by_people(
    corrections: list[AppliedCorrection], identities: list[dict[int, int]]
) -> list[AppliedCorrection]:
    """Corrections with their triggering tracks replaced by the people the tracks were.

    Under a non-ideal sensor a decision names tracks; the validity is judged on the truth, so
    each track becomes the person it was matched to at that row
    (:func:`~interpnav.metrics.tracking.track_identities`). A correction that only false
    tracks triggered has nobody to judge by and is left out.
    """
    people = []
    for correction in corrections:
        who = identities[correction.step] if correction.step < len(identities) else {}
        ids = sorted({who[t] for t in correction.trigger_ids if t in who})
        if ids:
            people.append(
                AppliedCorrection(
                    step=correction.step,
                    time_s=correction.time_s,
                    command=correction.command,
                    trigger_ids=tuple(ids),
                )
            )
    return people


# ------------------------------------------------------------------------------ one decision


@dataclass(frozen=True, eq=False)
class DecisionStep:
    """What one control step of the planner gave.

    Parameters
    ----------
    step : int
        The control step (0 for the first).
    output : PlannerOutput
        The planner's output: the command, the mode, the decision.
    record : dict or None
        The decision's JSON record (:func:`decision_record`: the decision, its explanation,
        the trees); None when no decision was made this step or records are off.
    """

    step: int
    output: PlannerOutput
    record: dict[str, Any] | None


class DecisionStepper:
    """The per-decision part of an episode: observation -> ``planner.act`` -> the records.

    The one code path of a decision: :func:`run_episode` (and so every simulated run) and
    the streaming :class:`interpnav.Navigator` (and so ``interpnav replay`` and a ROS node)
    both call :meth:`step`, so a decision made on a robot is made as the simulator makes it.

    Parameters
    ----------
    planner : Planner
        The planner, already reset.
    frame : LaneFrame
        The episode's start-goal frame.
    make_records : bool
        Make the JSON record of every decision (:attr:`DecisionStep.record`).
    keep_records : bool
        Keep those records in :attr:`decisions` (off saves memory in large benchmarks).
    obstacles : Map or None
        The map: each record then names the nearest obstacle and its distance (None or an
        empty map: open space, records without that key).
    route : Route or None
        The robot's route through the map (:func:`episode_route`): the records' lanes are
        offsets from it. None in open space.
    """

    def __init__(
        self,
        planner: Planner,
        frame: LaneFrame,
        *,
        make_records: bool = True,
        keep_records: bool = True,
        obstacles: Map | None = None,
        route: Route | None = None,
    ) -> None:
        self.planner = planner
        self.frame = frame
        self.obstacles = obstacles
        self.route = route
        self.make_records = make_records or keep_records
        self.keep_records = keep_records
        self.learned_before = len(planner.learned) if isinstance(planner, LearningPlanner) else 0
        #: Every output, one per step.
        self.outputs: list[PlannerOutput] = []
        #: The tracks of every step's observation.
        self.seen: list[tuple[TrackedHuman, ...]] = []
        #: The decision records kept (``keep_records``).
        self.decisions: list[dict[str, Any]] = []
        #: The decisions the correction rules read (kept even when the records are not).
        self.decisions_read: list[dict[str, Any]] = []

    def step(self, observation: Observation) -> DecisionStep:
        """One control step: the planner acts on ``observation``; its records are made.

        Parameters
        ----------
        observation : Observation
            What the robot knows now.

        Returns
        -------
        DecisionStep
        """
        output = self.planner.act(observation)
        step = len(self.outputs)
        self.outputs.append(output)
        self.seen.append(observation.humans)
        record = None
        if output.decision is not None:
            # The decision's one JSON form, made once: the correction rules read it, and it
            # is the record's "decision".
            decision_json = output.decision.to_dict()
            self.decisions_read.append(
                {"step": step, "time_s": observation.time, "decision": decision_json}
            )
            if self.make_records:
                learned_record = _learned_record(self.planner, output.decision, self.learned_before)
                record = decision_record(
                    step,
                    observation.time,
                    output,
                    observation.robot,
                    self.frame,
                    learned_record,
                    decision_json=decision_json,
                    route=self.route,
                )
                if self.obstacles is not None:
                    record.update(
                        nearest_obstacle_record(self.obstacles, observation.robot.position)
                    )
                if self.keep_records:
                    self.decisions.append(record)
        return DecisionStep(step=step, output=output, record=record)

    def counts(self) -> dict[str, Any]:
        """The :class:`~interpnav.io.run_dir.RunMetrics` fields of the decisions so far:
        corrections, explorations, fail-safe steps, decisions, interfering predictions and
        the decision-time percentiles (ms; all 0 without decisions)."""
        outputs = self.outputs
        actions = [o.decision.action for o in outputs if o.decision is not None]
        timings = [o.decision_ms for o in outputs if o.decision_ms is not None]
        return {
            "corrections": actions.count("correct"),
            "explorations": actions.count("explore"),
            "failsafe_steps": sum(1 for o in outputs if o.mode == "failsafe"),
            "decision_ms": _percentiles(timings),
            "decisions": len(actions),
            "interfering_predictions": sum(
                1 for o in outputs if o.decision is not None and o.decision.any_interfering
            ),
        }

    def trace(self, rows: int) -> PlannerTrace:
        """The planner's trace over an episode of ``rows`` rows (one more than the steps).

        Row ``k`` holds the output of step ``k``; rows past the last step repeat the last
        mode and have no ghost, decision time or command.
        """
        outputs = self.outputs
        ghost = np.full((rows, 2), np.nan)
        modes = np.empty(rows, dtype="<U8")
        query = np.zeros(rows, dtype=bool)
        decision_ms = np.full(rows, np.nan)
        for k, output in enumerate(outputs[:rows]):
            if output.ghost_position is not None:
                ghost[k] = output.ghost_position
            modes[k] = output.mode
            query[k] = output.query_is_ghost
            if output.decision_ms is not None:
                decision_ms[k] = output.decision_ms
        modes[len(outputs) :] = outputs[-1].mode if outputs else "nominal"
        return PlannerTrace(
            ghost_position=ghost,
            mode=modes.astype(np.str_),
            query_is_ghost=query,
            decision_ms=decision_ms,
            command=command_rows([o.command for o in outputs], rows),
        )

    def tracks(self, final: Observation | None = None) -> SeenTracks:
        """The tracks of every step's observation (and of ``final``, the last row's)."""
        rows = list(self.seen)
        if final is not None:
            rows.append(final.humans)
        return SeenTracks.from_rows(rows)


# ------------------------------------------------------------------------------ the loop


def run_episode(
    scenario: Scenario,
    planner: Planner,
    *,
    seed: int,
    learning: LearningMode = "off",
    learn_path: str | Path | None = None,
    record_decisions: bool = True,
    on_decision: Callable[[dict[str, Any]], None] | None = None,
) -> RunRecord:
    """Run one episode of ``scenario`` with ``planner``.

    Parameters
    ----------
    scenario : Scenario
        The scene description.
    planner : Planner
        The planner; reset here with the seed's planner stream.
    seed : int
        The run's seed: the same scenario, planner and seed give the same trajectory.
    learning : {"off", "memory", "disk"}
        Recorded in the metrics; with ``"disk"`` the samples the planner learns are appended
        to ``learn_path`` in batches (the planner itself must have learning on).
    learn_path : path-like or None
        The dataset directory to grow (``learning="disk"``).
    record_decisions : bool
        Keep every decision record (with trees); off saves memory in large benchmarks.
    on_decision : callable, optional
        Called with every decision record as it is made (e.g. to print the first one).

    Returns
    -------
    RunRecord
    """
    if learning == "disk" and learn_path is None:
        raise InterpnavError("learning on disk needs the dataset path to grow")
    start = start_episode(scenario, seed)
    scenario, world, observation = start.scenario, start.world, start.observation
    planner.reset(observation, start.planner_rng)
    stepper = DecisionStepper(
        planner,
        observation.lane_frame,
        make_records=record_decisions or on_decision is not None,
        keep_records=record_decisions,
        obstacles=world.obstacles,
        route=episode_route(scenario),
    )
    pending: list[SampleBatch] = []
    samples_added = 0

    def flush() -> None:
        nonlocal pending
        batch = SampleBatch.concatenate(pending)
        pending = []
        if learning == "disk" and len(batch) and learn_path is not None:
            append(learn_path, batch)

    # A full cyclic garbage collection walks every live object (with a fitted monitor,
    # numba and scikit-learn loaded, ~180,000: 60-200 ms) and lands inside whichever decision
    # allocates at that moment; frozen, the objects made before the episode are left out of
    # it until the episode ends. (A caller who froze them already keeps them frozen.)
    freeze = gc.get_freeze_count() == 0
    if freeze:
        # What the previous episode left (a planner's former monitor, whose objects refer
        # to one another) is collected first: frozen, it would stay in memory through this
        # episode and then sit in the oldest generation, which a long run of episodes seldom
        # collects (the first crowd soak of benchmarks/learning_soak.py grew ~2.9 KiB per
        # learned sample without this, ~2.0 KiB with it, before the cells were bounded).
        gc.collect()
        gc.freeze()
    try:
        while not (world.terminated or world.truncated):
            done = stepper.step(observation)
            output = done.output
            if len(output.learned):
                samples_added += len(output.learned)
                pending.append(output.learned)
                violation = bool(np.any(output.learned.source == "threshold_violation"))
                if violation or sum(len(b) for b in pending) >= APPEND_BATCH_SAMPLES:
                    flush()
            if done.record is not None and on_decision is not None:
                on_decision(done.record)
            observation = world.step(output.command).observation
        finish = getattr(planner, "finish", None)
        if callable(finish):
            final: SampleBatch = finish(observation)
            samples_added += len(final)
            pending.append(final)
        flush()
    finally:
        if freeze:
            gc.unfreeze()

    episode = world.episode()
    metrics = episode_metrics(
        episode,
        robot_radius_m=scenario.config.robot.radius_m,
        human_radius_m=scenario.config.humans.radius_m,
        obstacles=scenario.map,
    )
    rule = correction_rule(planner)
    corrections = applied_corrections(stepper.decisions_read, rule) if rule is not None else []
    tracking = None
    if not world.sensor.is_ideal:
        frames = [MotFrame(*frame) for frame in world.scoring_frames()]
        score = clear_mot(frames, threshold_m=MOT_THRESHOLD_M)
        tracking = {"threshold_m": MOT_THRESHOLD_M, **score.to_dict()}
        corrections = _triggered_by_people(
            corrections, track_identities(frames, threshold_m=MOT_THRESHOLD_M)
        )
    validity = correction_validity(
        episode,
        corrections,
        horizon_s=correction_horizon_s(planner),
        delta_th_m=scenario.delta_th_m,
    )
    run_metrics = RunMetrics(
        scenario=scenario.name,
        seed=seed,
        planner=planner.name,
        max_path_deviation_m=metrics.max_path_deviation_m,
        reached_goal=metrics.reached_goal,
        time_to_goal_s=metrics.time_to_goal_s,
        samples_added=samples_added,
        delta_th_m=scenario.delta_th_m,
        steps=episode.n_steps,
        dt_s=episode.dt_s,
        learning=learning,
        correction=planner_correction(planner),
        robot_model=scenario.config.robot.model,
        applied_corrections=validity.corrections,
        valid_corrections=validity.valid,
        correction_validity=validity.share,
        correction_horizon_s=validity.horizon_s,
        sensor=world.sensor.profile,
        tracking=tracking,
        **episode_fields(metrics),
        **stepper.counts(),
    )
    return RunRecord(
        metrics=run_metrics,
        episode=episode,
        trace=stepper.trace(episode.times.shape[0]),
        decisions=tuple(stepper.decisions),
        scenario_toml=scenario.to_toml(),
        tracks=stepper.tracks(observation),
    )
