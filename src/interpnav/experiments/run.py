"""One closed-loop run: a scenario, a planner, a seed -> a :class:`RunRecord`.

:func:`run_episode` is the loop: build the seeded scene, reset the world and the planner,
then step until the goal or the time limit, recording every planner output. With learning on
disk, the samples the planner learns are appended to the dataset in batches (each append is
crash-safe, see :func:`interpnav.io.append`), so a run killed at any moment leaves a loadable
dataset holding every batch appended before the kill.

:func:`scenario_dataset` finds the training data of a scenario (the built-in library for its
``delta_th``, or a given dataset, checked against the scenario) and :func:`make_planner`
builds the planner a run asks for by name.
"""

from __future__ import annotations

import gc
import hashlib
import json
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final, Literal

import numpy as np

from interpnav.config import DatasetConfig, LibraryConfig, WorldConfig, replace
from interpnav.experiments.corrections import (
    applied_corrections,
    correction_horizon_s,
    correction_rule,
    decision_outline,
)
from interpnav.experiments.library import build_dataset, generator_recipe
from interpnav.experiments.planners import (
    NO_TRAINING,
    DatasetTraining,
    PlannerContext,
    build_planner,
    planner_names,
)
from interpnav.io import (
    Dataset,
    append,
    default_cache_dir,
    load,
    load_or_create,
)
from interpnav.io.dataset import SCHEMA_VERSION
from interpnav.io.run_dir import (
    PlannerTrace,
    RunMetrics,
    RunRecord,
    leaf_tree_dict,
    tree_to_dict,
)
from interpnav.metrics import correction_validity, episode_metrics
from interpnav.monitor import Decision
from interpnav.monitor.queries import query_mode_of
from interpnav.planners.base import Planner, PlannerOutput
from interpnav.planners.monitored import MonitoredPlanner
from interpnav.planners.receding import TreeRecedingPlanner
from interpnav.planners.validation import LearningPlanner, leaf_provenance, render_provenance
from interpnav.scenarios import Scenario, ScenarioError, Scene
from interpnav.sim import World
from interpnav.types import (
    ATTRIBUTE_NAMES,
    ROBOT_ATTRIBUTES,
    InterpnavError,
    LaneFrame,
    LibraryKind,
    Observation,
    RobotState,
    SampleBatch,
)

__all__ = [
    "PLANNER_NAMES",
    "EpisodeStart",
    "LearningMode",
    "builtin_library",
    "builtin_library_config",
    "decision_record",
    "for_library",
    "library_path",
    "make_planner",
    "planner_correction",
    "run_episode",
    "scenario_dataset",
    "start_episode",
]

LearningMode = Literal["off", "memory", "disk"]
#: Planners :func:`make_planner` builds by name (every planner of the registry).
PLANNER_NAMES: Final[tuple[str, ...]] = planner_names()
#: Learned samples are appended to the dataset on disk at every violation (Case 1) and
#: otherwise once this many are pending (an append re-reads the whole dataset and costs a few
#: fsyncs, so not every step), samples.
APPEND_BATCH_SAMPLES: Final[int] = 64
#: Seed of the built-in libraries.
LIBRARY_SEED: Final[int] = 0
#: Bump when the generator's output changes in a way its configuration does not show (a
#: change of the simulation, the labels or the attributes), so that cached libraries made by
#: older code are rebuilt.
LIBRARY_REVISION: Final[int] = 1


# ------------------------------------------------------------------------------ data


def builtin_library_config(delta_th_m: float) -> LibraryConfig:
    """The configuration of the built-in library for a threshold: the defaults but ``delta_th``."""
    return LibraryConfig(world=replace(WorldConfig(), delta_th_m=delta_th_m))


def library_path(delta_th_m: float) -> Path:
    """Where the built-in library for ``delta_th_m`` is cached.

    ``<cache>/datasets/library-dth<delta_th>-<digest>-v<schema>``, the digest being that of the
    generator's configuration, seed and :data:`LIBRARY_REVISION`: a library cached by code
    that generated it differently is never mistaken for the current one (it is rebuilt).
    """
    text = f"{delta_th_m:g}"
    if "." not in text and "e" not in text:
        text += ".0"
    recipe = {
        "revision": LIBRARY_REVISION,
        "seed": LIBRARY_SEED,
        "config": generator_recipe(builtin_library_config(delta_th_m)),
    }
    digest = hashlib.sha256(json.dumps(recipe, sort_keys=True).encode()).hexdigest()[:12]
    return default_cache_dir() / "datasets" / f"library-dth{text}-{digest}-v{SCHEMA_VERSION}"


def builtin_library(
    delta_th_m: float, *, on_rebuild: Callable[[str], None] | None = None
) -> Dataset:
    """The built-in library for ``delta_th_m``: from the cache, or generated into it.

    Parameters
    ----------
    delta_th_m : float
        The interference threshold the labels are computed with, m.
    on_rebuild : callable, optional
        Told in one line why the cache is being (re)built (missing, corrupt, ...).
    """
    config = builtin_library_config(delta_th_m)
    jobs = max(1, min(2, os.cpu_count() or 1))
    return load_or_create(
        library_path(delta_th_m),
        lambda: build_dataset(config, seed=LIBRARY_SEED, jobs=jobs),
        expect_delta_th_m=delta_th_m,
        expect_grid=config.dataset.grid,
        on_rebuild=on_rebuild,
    )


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
        The whole dataset (the scenario's exclusions are applied by :func:`make_planner`).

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


def make_planner(
    name: str,
    scenario: Scenario,
    dataset: Dataset | None = None,
    *,
    learning: bool | None = None,
    seed: int = 0,
) -> Planner:
    """The planner named ``name`` for ``scenario``, from the planner registry.

    A thin alias of :func:`interpnav.experiments.planners.build_planner` for callers holding a
    loaded dataset (the registry's entries are the only place planners are made).

    Parameters
    ----------
    name : str
        A name of :func:`interpnav.experiments.planners.planner_names` (``dt``, ``straight``,
        ``orca``, ...).
    scenario : Scenario
        Planner, monitor, robot and world configuration come from it.
    dataset : Dataset or None
        Training data (required by the planners that need a dataset); the scenario's
        exclusions are applied.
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
    planner = build_planner(name, PlannerContext(scenario, training, seed, learning))
    if dataset is None:
        return planner
    return for_library(planner, name, dataset.metadata.library_kind)


def for_library(planner: Planner, name: str, library_kind: str) -> Planner:
    """``planner`` made to ask its training library the questions that library answers.

    A paper library answers teleport queries (the robot moved into the candidate lane), a
    counterfactual one command queries (:mod:`interpnav.monitor.queries`). A planner that
    declares the kind it was made for (``library_kind``) is kept when it matches; the paper's
    monitored planner (``dt``, ``dt-whatif`` and their ablations) and ``dt-rh`` (and its
    ablation rows) are remade for the library's kind; any other planner is taken to ask
    teleport queries.

    Raises
    ------
    InterpnavError
        A planner that can only ask teleport queries, given a counterfactual library.
    """
    if getattr(planner, "library_kind", None) == library_kind:
        return planner
    if type(planner) is MonitoredPlanner and planner.decision_source is None:
        return planner.for_library(query_kind(library_kind))
    if isinstance(planner, TreeRecedingPlanner):
        return planner.for_library(query_kind(library_kind))
    if library_kind == "paper":
        return planner
    raise InterpnavError(
        f"planner {name!r} asks its trees about a robot placed in the candidate lane "
        f"('teleport' queries, which need a 'paper' library), but the dataset is a "
        f"{library_kind!r} library; use dt, dt-whatif or dt-rh, or a paper library"
    )


def query_kind(library_kind: str) -> LibraryKind:
    """``library_kind`` checked: "paper" or "counterfactual"."""
    query_mode_of(library_kind)  # raises for an unknown kind
    return "counterfactual" if library_kind == "counterfactual" else "paper"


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


def _query_state(output: PlannerOutput, robot: RobotState, frame: LaneFrame) -> dict[str, float]:
    """The state the monitor was asked with (the ghost's or the robot's)."""
    decision = output.decision
    assert decision is not None
    if output.query_is_ghost and output.ghost_position is not None:
        # The ghost drives along the frame at its speed, in its lane (the current command).
        speed, lane = decision.current_command
        x, y = (float(v) for v in output.ghost_position)
        heading = frame.angle
    else:
        x, y = (float(v) for v in robot.position)
        speed, heading = robot.speed, robot.motion_heading
        lane = float(frame.to_frame(robot.position)[1])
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
        "query_state": _query_state(output, robot, frame),
        "mode": output.mode,
        "decision_ms": output.decision_ms,
        "decision": decision.to_dict(),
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
    learned_before = len(planner.learned) if isinstance(planner, LearningPlanner) else 0
    frame = observation.lane_frame
    outputs: list[PlannerOutput] = []
    decisions: list[dict[str, Any]] = []
    # What the correction rules read of every decision (kept even when the records are not).
    outlines: list[dict[str, Any]] = []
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
            output = planner.act(observation)
            step = len(outputs)
            outputs.append(output)
            if len(output.learned):
                samples_added += len(output.learned)
                pending.append(output.learned)
                violation = bool(np.any(output.learned.source == "threshold_violation"))
                if violation or sum(len(b) for b in pending) >= APPEND_BATCH_SAMPLES:
                    flush()
            if output.decision is not None:
                outlines.append(
                    {
                        "step": step,
                        "time_s": observation.time,
                        "decision": decision_outline(output.decision),
                    }
                )
            if output.decision is not None and (record_decisions or on_decision is not None):
                learned_record = _learned_record(planner, output.decision, learned_before)
                record = decision_record(
                    step, observation.time, output, observation.robot, frame, learned_record
                )
                if record_decisions:
                    decisions.append(record)
                if on_decision is not None:
                    on_decision(record)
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
    )
    rule = correction_rule(planner)
    validity = correction_validity(
        episode,
        applied_corrections(outlines, rule) if rule is not None else [],
        horizon_s=correction_horizon_s(planner),
        delta_th_m=scenario.delta_th_m,
    )
    rows = episode.times.shape[0]
    ghost = np.full((rows, 2), np.nan)
    modes = np.empty(rows, dtype="<U8")
    query = np.zeros(rows, dtype=bool)
    decision_ms = np.full(rows, np.nan)
    for k, output in enumerate(outputs):
        if output.ghost_position is not None:
            ghost[k] = output.ghost_position
        modes[k] = output.mode
        query[k] = output.query_is_ghost
        if output.decision_ms is not None:
            decision_ms[k] = output.decision_ms
    modes[len(outputs) :] = outputs[-1].mode if outputs else "nominal"
    actions = [o.decision.action for o in outputs if o.decision is not None]
    timings = [o.decision_ms for o in outputs if o.decision_ms is not None]
    run_metrics = RunMetrics(
        scenario=scenario.name,
        seed=seed,
        planner=planner.name,
        interference_free=metrics.interference_free,
        interference_events=metrics.interference_count,
        min_distance_m=metrics.min_robot_human_distance_m,
        max_path_deviation_m=metrics.max_path_deviation_m,
        reached_goal=metrics.reached_goal,
        time_to_goal_s=metrics.time_to_goal_s,
        path_length_m=metrics.robot_path_length_m,
        corrections=actions.count("correct"),
        explorations=actions.count("explore"),
        failsafe_steps=sum(1 for o in outputs if o.mode == "failsafe"),
        samples_added=samples_added,
        decision_ms=_percentiles(timings),
        delta_th_m=scenario.delta_th_m,
        decisions=len(actions),
        interfering_predictions=sum(
            1 for o in outputs if o.decision is not None and o.decision.any_interfering
        ),
        steps=episode.n_steps,
        dt_s=episode.dt_s,
        learning=learning,
        correction=planner_correction(planner),
        robot_model=scenario.config.robot.model,
        collisions=metrics.collision_count,
        collision_free=metrics.collision_free,
        min_time_to_collision_s=metrics.min_time_to_collision_s,
        intimate_time_share=metrics.intimate_time_share,
        personal_time_share=metrics.personal_time_share,
        social_time_share=metrics.social_time_share,
        path_irregularity_rad=_defined(metrics.path_irregularity_rad),
        mean_jerk_mps3=_defined(metrics.mean_jerk_mps3),
        applied_corrections=validity.corrections,
        valid_corrections=validity.valid,
        correction_validity=validity.share,
        correction_horizon_s=validity.horizon_s,
    )
    trace = PlannerTrace(
        ghost_position=ghost,
        mode=modes.astype(np.str_),
        query_is_ghost=query,
        decision_ms=decision_ms,
    )
    return RunRecord(
        metrics=run_metrics,
        episode=episode,
        trace=trace,
        decisions=tuple(decisions),
        scenario_toml=scenario.to_toml(),
    )


# ------------------------------------------------------------------------------ summaries


def first_interfering(
    decisions: list[dict[str, Any]] | tuple[dict[str, Any], ...],
) -> dict[str, Any] | None:
    """The first decision record with an interfering prediction, or None.

    A receding-horizon decision (``dt-rh``) counts when its trees predicted interference
    under a candidate it rejected.
    """
    for record in decisions:
        decision = record["decision"]
        if any(p["interfering"] for p in decision["predictions"]):
            return record
        for option in decision.get("whatif", ()):
            if any(p["interfering"] for p in option["predictions"]):
                return record
    return None


def first_learned(
    decisions: list[dict[str, Any]] | tuple[dict[str, Any], ...],
) -> dict[str, Any] | None:
    """The first decision record in which a leaf held samples learned at run time, or None."""
    for record in decisions:
        learned = record.get("learned") or {}
        for group in learned.values():
            if any(entry["leaf_learned"] for entry in group.values()):
                return record
    return None


def render_decision(record: dict[str, Any]) -> str:
    """A decision record as the paper prints it: explanation, correction, action.

    Parameters
    ----------
    record : dict
        One record of ``decisions.jsonl`` (see :func:`decision_record`).
    """
    decision = record["decision"]
    lines = [
        f"t = {record['time_s']:.1f} s, monitor asked with the {record['query']}'s state:",
    ]
    learned = (record.get("learned") or {}).get("predictions", {})
    for prediction in decision["predictions"]:
        provenance = learned.get(str(prediction["human_id"]))
        if not prediction["interfering"] and provenance is None:
            continue
        lines.append(f"  human {prediction['human_id']}:")
        if prediction["interfering"]:
            lines.extend("    " + line for line in prediction["text"].splitlines())
        else:
            lines.append("    " + prediction["text"].splitlines()[0])
        if provenance is not None:
            lines.append("    " + render_provenance(provenance))
    for option in decision.get("whatif", ()):
        lines.append("  " + option["text"])
    for human_id, provenance in (record.get("learned") or {}).get("chosen_option", {}).items():
        lines.append(f"  chosen command, human {human_id}: {render_provenance(provenance)}")
    correction = decision.get("correction")
    if correction is not None and correction.get("chosen") is not None:
        chosen = correction["chosen"]
        lines.append(f"  correction tree: Not interfering when: {chosen['rule']['text']}")
    if decision["command"] is not None:
        v, lane = decision["command"]
        lines.append(f"  {decision['action']}: v_r = {v:g} m/s, lane = {lane:g} m")
    else:
        lines.append(f"  {decision['action']}")
    lines.append(f"  ({decision['reason']})")
    return "\n".join(lines)


def _validity_text(metrics: RunMetrics) -> str:
    applied, valid = metrics.applied_corrections, metrics.valid_corrections
    if not applied or valid is None:
        return "- (no correction applied)" if applied == 0 else "-"
    horizon = metrics.correction_horizon_s
    within = f" for {horizon:g} s" if horizon is not None else ""
    return (
        f"{valid / applied:.2f} ({valid} of {applied} corrections kept their triggers "
        f"beyond delta_th{within})"
    )


def render_metrics(metrics: RunMetrics) -> str:
    """The run's metrics, one per line, with units."""
    ms = metrics.decision_ms
    time_to_goal = "-" if metrics.time_to_goal_s is None else f"{metrics.time_to_goal_s:.1f} s"
    rows = [
        ("interference-free", "yes" if metrics.interference_free else "no"),
        ("interference events", str(metrics.interference_events)),
        ("min distance", f"{metrics.min_distance_m:.2f} m (delta_th {metrics.delta_th_m:g} m)"),
        ("max path deviation", f"{metrics.max_path_deviation_m:.2f} m"),
        ("reached goal", f"{'yes' if metrics.reached_goal else 'no'} ({time_to_goal})"),
        ("path length", f"{metrics.path_length_m:.2f} m"),
        (
            "decisions",
            f"{metrics.decisions} ({metrics.corrections} corrections, "
            f"{metrics.explorations} explorations, {metrics.failsafe_steps} fail-safe steps)",
        ),
        ("correction validity", _validity_text(metrics)),
        ("samples added", str(metrics.samples_added)),
        (
            "decision time",
            f"p50 {ms['p50']:.1f} ms, p95 {ms['p95']:.1f} ms, max {ms['max']:.1f} ms",
        ),
    ]
    width = max(len(name) for name, _ in rows)
    return "\n".join(f"  {name:<{width}}  {value}" for name, value in rows)
