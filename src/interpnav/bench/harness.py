"""The benchmark harness: one scenario, several planners, the same seeds, one table.

``run_benchmark`` runs trial ``i`` of every planner with seed ``S + i`` (so all planners face
the same crowds), in this process, in parallel with joblib, or on a Dask cluster -- the same
numbers either way, since a trial depends only on its scenario, planner, seed and dataset.
A trial that raises is recorded as failed (its error in ``trials.csv``) and the benchmark goes
on. ``write_benchmark`` writes::

    summary.json    the benchmark's settings and every planner's figures
    summary.csv     one row per planner (the same figures)
    table.md        the figures as a Markdown table
    trials.csv      one row per (planner, trial): status, error and every per-trial metric
    contacts.csv    one row per contact event: the trial, the speeds, who moved into whom
    interference_free.png, min_distance.png, decision_time.png

What is done once per worker process (memos keyed by dataset path and scenario): loading the
dataset, and fitting the global tree, which neither learns nor draws and so is shared by the
trials. Every trial gets a freshly made planner, so no trial sees another's state and a
worker's order of trials does not matter. The ``dt`` planners fit their monitor's
neighbourhood index at every reset from the trial's generator, as ``interpnav run`` does, so
benchmark trial ``i`` replays exactly as ``interpnav run SCENARIO --seed S+i --planner NAME``
(both make their planners with :func:`interpnav.planners.registry.build_planner`, from the
context :func:`interpnav.runner.planner_context` makes). Workers
(joblib's processes or a Dask cluster's) read the dataset from its path, so on a cluster the
path must be readable by every worker.
"""

from __future__ import annotations

import csv
import functools
import importlib
import json
import math
import os
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from interpnav.bench.stats import (
    PlannerSummary,
    TrialOutcome,
    summarize_planner,
)
from interpnav.config import SENSOR_PROFILES, SensorConfig
from interpnav.monitor.global_tree import GlobalTreeMonitor
from interpnav.planners.registry import (
    PlannerEntry,
    PlannerError,
    bench_default_planners,
    fit_global_tree,
    planner_entry,
    planner_names,
)
from interpnav.scenarios import Scenario
from interpnav.scenarios.ethucy import resolve_scenario
from interpnav.types import InterpnavError, SampleBatch
from interpnav.viz.bench_figures import plot_bench_figures

if TYPE_CHECKING:
    pass

__all__ = [
    "ACCEPTED_PLANNERS",
    "CONTACT_COLUMNS",
    "DEFAULT_PLANNERS",
    "KNOWN_PLANNERS",
    "BenchError",
    "BenchResult",
    "BenchSpec",
    "TrainingData",
    "TrialTask",
    "contact_rows",
    "parse_planners",
    "run_benchmark",
    "run_trial",
    "write_benchmark",
]

#: Every planner the benchmark knows, by name (the registry's,
#: :data:`interpnav.planners.registry.PLANNERS`).
KNOWN_PLANNERS: tuple[str, ...] = planner_names()
#: The names ``--planners`` accepts: the planners and the ablation's rows
#: (:data:`interpnav.planners.registry.ABLATIONS`).
ACCEPTED_PLANNERS: tuple[str, ...] = planner_names(ablations=True)
#: The planners of the issue's crowd table (the registry's ``bench_default`` entries).
DEFAULT_PLANNERS: tuple[str, ...] = bench_default_planners()
#: Seconds to wait for a Dask scheduler before giving up.
SCHEDULER_TIMEOUT_S = 5.0


class BenchError(InterpnavError):
    """Bad benchmark input: no trials, an unknown planner, an unreachable scheduler."""


def parse_planners(text: str, known: Sequence[str] = ACCEPTED_PLANNERS) -> tuple[str, ...]:
    """Planner names from a comma-separated list, checked against ``known``.

    Raises
    ------
    BenchError
        For an empty list, an unknown name (listing the known ones) or a repeated name.
    """
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    # The ablation's rows ("base/change") are known too, but too many to list.
    listed = ", ".join(n for n in known if "/" not in n)
    if not names:
        raise BenchError(f"no planner given (known planners: {listed})")
    for name in names:
        if name not in known:
            raise BenchError(f"unknown planner {name!r} (known planners: {listed})")
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise BenchError(f"planner {repeated[0]!r} is listed twice")
    return names


# ------------------------------------------------------------------------------ training data


@functools.lru_cache(maxsize=8)
def _scenario(name_or_path: str, sensor: str | SensorConfig | None = None) -> Scenario:
    # Also the eth-ucy family's "eth-ucy:<scene>" form, so workers rebuild recorded scenes.
    scenario = resolve_scenario(name_or_path)
    return scenario if sensor is None else scenario.with_sensor(sensor)


@functools.lru_cache(maxsize=2)
def _samples(dataset: str, scenario: str) -> SampleBatch:
    """The dataset's samples restricted by the scenario's ``[training]`` table (per process)."""
    from interpnav.io import load

    if not dataset:
        raise BenchError("this planner needs a dataset; pass --dataset PATH")
    s = _scenario(scenario)
    loaded = load(dataset, expect_delta_th_m=s.delta_th_m, expect_grid=s.grid)
    samples = s.config.training.select(loaded.samples)
    if len(samples) == 0:
        raise BenchError(f"{s.source}: [training] exclude removes every sample of {dataset}")
    return samples


@functools.lru_cache(maxsize=2)
def _global_tree(dataset: str, scenario: str) -> GlobalTreeMonitor:
    """The global tree, fitted once per process (it neither learns nor draws: shareable)."""
    s = _scenario(scenario)
    return fit_global_tree(
        _samples(dataset, scenario),
        monitor=s.config.monitor,
        sensing_range_m=s.config.world.sensing_range_m,
        grid=s.grid,
    )


@dataclass(frozen=True)
class TrainingData:
    """The benchmark's training data as a worker process sees it: read and fitted once.

    Parameters
    ----------
    dataset : str
        Dataset directory ("" when no planner of the benchmark reads one).
    scenario : str
        The scenario (name or path) whose ``[training]`` table and grid apply.
    """

    dataset: str
    scenario: str

    def samples(self) -> SampleBatch:
        """The training samples (loaded once per process)."""
        return _samples(self.dataset, self.scenario)

    def global_tree(self) -> GlobalTreeMonitor:
        """The fitted global tree (fitted once per process)."""
        return _global_tree(self.dataset, self.scenario)

    @property
    def library_kind(self) -> str:
        """The dataset's ``library_kind`` ("paper" without a dataset)."""
        return _library_kind(self.dataset) if self.dataset else "paper"


@functools.lru_cache(maxsize=4)
def _library_kind(dataset: str) -> str:
    """The dataset's ``library_kind`` (its manifest only is read; once per process)."""
    from interpnav.io import read_metadata

    return read_metadata(dataset).library_kind


# ------------------------------------------------------------------------------ trials


@dataclass(frozen=True)
class TrialTask:
    """One trial to run: everything a worker needs, small and picklable.

    Parameters
    ----------
    scenario : str
        Built-in scenario name or TOML path.
    planner : str
        Planner name.
    trial : int
        Trial index ``i``.
    seed : int
        The trial's seed ``S + i``.
    dataset : str
        Path of the dataset directory ("" when no planner of the benchmark needs one).
    extra : tuple of PlannerEntry
        Entries beside the registry's (tests inject planners here; their factories must
        pickle to run in other processes).
    sensor : str, SensorConfig or None
        The sensor the trial runs under: a profile name or a whole configuration (a profile
        with some fields changed, :func:`~interpnav.config.sensor_profile`); None: the
        scenario's.
    """

    scenario: str
    planner: str
    trial: int
    seed: int
    dataset: str
    extra: tuple[PlannerEntry, ...] = ()
    sensor: str | SensorConfig | None = None


def _entry(name: str, extra: Sequence[PlannerEntry] = ()) -> PlannerEntry:
    """The entry of ``name``: one of ``extra``, else the registry's."""
    for entry in extra:
        if entry.name == name:
            return entry
    try:
        return planner_entry(name)
    except PlannerError as error:
        raise BenchError(str(error)) from None


def _one_line(error: BaseException) -> str:
    text = " ".join(str(error).split())
    return f"{type(error).__name__}: {text}" if text else type(error).__name__


def run_trial(task: TrialTask) -> TrialOutcome:
    """Run one trial; an exception becomes a failed outcome with its error, never a raise.

    Parameters
    ----------
    task : TrialTask
        What to run.

    Returns
    -------
    TrialOutcome
        Its metrics (status ``ok``) or its error (status ``failed``).
    """
    from interpnav.runner.episode import planner_context, run_episode

    started = time.perf_counter()
    try:
        scenario = _scenario(task.scenario, task.sensor)
        data = TrainingData(task.dataset, task.scenario)
        entry = _entry(task.planner, task.extra)
        planner = entry.build(planner_context(scenario, data, seed=task.seed))
        record = run_episode(scenario, planner, seed=task.seed, record_decisions=False)
    except Exception as error:  # a failing trial is data: record it, the benchmark goes on
        return TrialOutcome(
            scenario=task.scenario,
            planner=task.planner,
            trial=task.trial,
            seed=task.seed,
            status="failed",
            error=_one_line(error),
            wall_s=time.perf_counter() - started,
        )
    metrics = record.metrics
    decision_ms = record.trace.decision_ms
    return TrialOutcome(
        scenario=task.scenario,
        planner=task.planner,
        trial=task.trial,
        seed=task.seed,
        status="ok",
        interference_free=bool(metrics.interference_free),
        interference_events=int(metrics.interference_events),
        min_distance_m=float(metrics.min_distance_m),
        max_path_deviation_m=float(metrics.max_path_deviation_m),
        reached_goal=bool(metrics.reached_goal),
        # The scenario's time limit (2x the nominal travel time for the crowd) ends the
        # episode, so reaching the goal at all is reaching it within the limit.
        success=bool(metrics.reached_goal),
        time_to_goal_s=metrics.time_to_goal_s,
        path_length_m=float(metrics.path_length_m),
        corrections=int(metrics.corrections),
        explorations=int(metrics.explorations),
        failsafe_steps=int(metrics.failsafe_steps),
        collision_free=metrics.collision_free,
        collisions=metrics.collisions,
        collisions_while_moving=metrics.collisions_while_moving,
        contacts=tuple(metrics.contacts or ()),
        wall_collisions=metrics.wall_collisions,
        max_obstacle_overlap_m=metrics.max_obstacle_overlap_m,
        intimate_time_share=metrics.intimate_time_share,
        personal_time_share=metrics.personal_time_share,
        social_time_share=metrics.social_time_share,
        min_time_to_collision_s=metrics.min_time_to_collision_s,
        path_irregularity_rad=metrics.path_irregularity_rad,
        mean_jerk_mps3=metrics.mean_jerk_mps3,
        applied_corrections=metrics.applied_corrections,
        valid_corrections=metrics.valid_corrections,
        correction_validity=metrics.correction_validity,
        decision_ms=tuple(float(v) for v in decision_ms[np.isfinite(decision_ms)]),
        wall_s=time.perf_counter() - started,
    )


# ------------------------------------------------------------------------------ benchmark


@dataclass(frozen=True)
class BenchSpec:
    """What to benchmark.

    Parameters
    ----------
    scenario : str
        Built-in scenario name or TOML path.
    trials : int
        Trials per planner, >= 1.
    seed : int
        Trial ``i`` uses seed ``seed + i``, >= 0.
    planners : tuple of str
        Planner names, in table order.
    dataset : str or None
        Dataset directory; None: the built-in default dataset (built on first use).
    sensor : str, SensorConfig or None
        A sensor profile (``--sensor``) or a whole configuration replacing the scenario's
        ``[sensor]`` (:meth:`~interpnav.scenarios.Scenario.with_sensor`); None: the
        scenario's own.
    """

    scenario: str
    trials: int
    seed: int = 0
    planners: tuple[str, ...] = DEFAULT_PLANNERS
    dataset: str | None = None
    sensor: str | SensorConfig | None = None

    def check(self, known: Sequence[str] = ACCEPTED_PLANNERS) -> None:
        """Raise :class:`BenchError` for no trials, a negative seed, an unknown planner, a bad
        sensor."""
        if isinstance(self.trials, bool) or not isinstance(self.trials, int) or self.trials < 1:
            raise BenchError(f"--trials must be a positive integer, got {self.trials}")
        if self.seed < 0:
            raise BenchError(f"--seed must be non-negative, got {self.seed}")
        parse_planners(",".join(self.planners) or " ", known)
        if isinstance(self.sensor, str) and self.sensor not in SENSOR_PROFILES:
            raise BenchError(
                f"--sensor must be one of {list(SENSOR_PROFILES)}, got {self.sensor!r}"
            )
        if not isinstance(self.sensor, str | SensorConfig | None):
            raise BenchError(
                f"sensor must be a profile name or a SensorConfig, got {type(self.sensor).__name__}"
            )

    def tasks(self, dataset: str, extra: tuple[PlannerEntry, ...] = ()) -> list[TrialTask]:
        """Every trial, planner by planner (so a worker's memos are reused while they last)."""
        return [
            TrialTask(
                scenario=self.scenario,
                planner=planner,
                trial=i,
                seed=self.seed + i,
                dataset=dataset,
                extra=extra,
                sensor=self.sensor,
            )
            for planner in self.planners
            for i in range(self.trials)
        ]


@dataclass(frozen=True)
class BenchResult:
    """A finished benchmark.

    Parameters
    ----------
    spec : BenchSpec
        What was run.
    scenario_name : str
        The scenario's name.
    delta_th_m : float
        Its interference threshold, m.
    time_limit_s : float
        Its episode time limit (a trial succeeds when the goal is reached before it), s.
    dataset : str
        The dataset path used.
    outcomes : tuple of TrialOutcome
        Every trial, planner by planner, trial by trial.
    summaries : tuple of PlannerSummary
        One per planner, in ``spec.planners`` order.
    wall_s : float
        Wall time of the whole benchmark, s.
    runner : str
        ``local``, ``joblib (N jobs)`` or ``dask (ADDRESS)``.
    sensor : str
        The profile of the sensor the trials ran under.
    """

    spec: BenchSpec
    scenario_name: str
    delta_th_m: float
    time_limit_s: float
    dataset: str
    outcomes: tuple[TrialOutcome, ...]
    summaries: tuple[PlannerSummary, ...] = field(default=())
    wall_s: float = 0.0
    runner: str = "local"
    sensor: str = "ideal"


def _progress_bar(total: int, progress: bool | None) -> Any:
    from tqdm import tqdm

    show = sys.stderr.isatty() if progress is None else progress
    return tqdm(total=total, desc="trials", unit="trial", disable=not show, file=sys.stderr)


def _run_local(tasks: list[TrialTask], jobs: int) -> Iterator[TrialOutcome]:
    if jobs == 1:
        yield from (run_trial(t) for t in tasks)
        return
    from joblib import Parallel, delayed

    parallel = Parallel(n_jobs=jobs, return_as="generator", batch_size=1)
    yield from parallel(delayed(run_trial)(t) for t in tasks)


def _connect(address: str) -> Any:
    try:
        distributed: Any = importlib.import_module("dask.distributed")
    except ImportError as error:
        raise BenchError(
            f"--scheduler needs dask.distributed ({error}); "
            "install it with: pip install interpnav[distributed]"
        ) from None
    try:
        return distributed.Client(address, timeout=SCHEDULER_TIMEOUT_S, set_as_default=False)
    except (OSError, TimeoutError, ValueError) as error:
        raise BenchError(
            f"cannot reach the Dask scheduler at {address!r} within {SCHEDULER_TIMEOUT_S:g} s "
            f"({_one_line(error)})"
        ) from None


def _run_dask(tasks: list[TrialTask], client: Any) -> Iterator[tuple[int, TrialOutcome]]:
    distributed: Any = importlib.import_module("dask.distributed")
    futures = client.map(run_trial, tasks, pure=False)
    index = {f.key: i for i, f in enumerate(futures)}
    for future in distributed.as_completed(futures, loop=client.loop):
        yield index[future.key], future.result()


def _resolve_dataset(
    spec: BenchSpec,
    on_rebuild: Callable[[str], None] | None,
    extra: tuple[PlannerEntry, ...] = (),
) -> str:
    """The dataset path, checked against the scenario in this process (clear errors early)."""
    if not any(_entry(p, extra).needs_dataset for p in spec.planners):
        return "" if spec.dataset is None else os.fspath(Path(spec.dataset).resolve())
    from interpnav.runner.episode import scenario_dataset

    dataset = scenario_dataset(_scenario(spec.scenario), spec.dataset, on_rebuild=on_rebuild)
    return os.fspath(Path(dataset.path).resolve())


def run_benchmark(
    spec: BenchSpec,
    *,
    jobs: int = 1,
    scheduler: str | None = None,
    progress: bool | None = None,
    extra: Sequence[PlannerEntry] = (),
    on_rebuild: Callable[[str], None] | None = None,
) -> BenchResult:
    """Run every trial of every planner and summarise.

    Parameters
    ----------
    spec : BenchSpec
        Scenario, trials, seed, planners, dataset.
    jobs : int
        Worker processes for a local run (1: in this process).
    scheduler : str or None
        Address of a running Dask scheduler (``tcp://host:port``); overrides ``jobs``.
    progress : bool or None
        Progress bar on standard error; None: only on a terminal.
    extra : sequence of PlannerEntry
        Planners beside the registry's, by name (tests inject planners here).
    on_rebuild : callable, optional
        Told in one line when the default dataset is being built.

    Returns
    -------
    BenchResult

    Raises
    ------
    BenchError
        For bad input (see :meth:`BenchSpec.check`), ``jobs < 1`` or an unreachable scheduler.
    """
    started = time.perf_counter()
    extra = tuple(extra)
    spec.check((*ACCEPTED_PLANNERS, *(entry.name for entry in extra)))
    if jobs < 1:
        raise BenchError(f"--jobs must be a positive integer, got {jobs}")
    for name in spec.planners:
        _entry(name, extra).check_available()  # say it once, up front, not in every trial
    scenario = _scenario(spec.scenario, spec.sensor)
    client = _connect(scheduler) if scheduler is not None else None
    try:
        dataset = _resolve_dataset(spec, on_rebuild, extra)
        tasks = spec.tasks(dataset, extra)
        outcomes: list[TrialOutcome | None] = [None] * len(tasks)
        with _progress_bar(len(tasks), progress) as bar:
            if client is not None:
                for i, outcome in _run_dask(tasks, client):
                    outcomes[i] = outcome
                    bar.update(1)
                runner = f"dask ({scheduler})"
            else:
                for i, outcome in enumerate(_run_local(tasks, jobs)):
                    outcomes[i] = outcome
                    bar.update(1)
                runner = "local" if jobs == 1 else f"joblib ({jobs} jobs)"
    finally:
        if client is not None:
            client.close()
    done = tuple(o for o in outcomes if o is not None)
    return BenchResult(
        spec=spec,
        scenario_name=scenario.name,
        delta_th_m=scenario.delta_th_m,
        time_limit_s=scenario.world_config.time_limit_s,
        dataset=dataset,
        outcomes=done,
        summaries=tuple(summarize_planner(p, done) for p in spec.planners),
        wall_s=time.perf_counter() - started,
        runner=runner,
        sensor=scenario.sensor.profile,
    )


# ------------------------------------------------------------------------------ outputs


def _json_value(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _csv_value(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


#: The columns of ``contacts.csv``: the trial, then :meth:`interpnav.metrics.ContactEvent.to_dict`.
CONTACT_COLUMNS = (
    "scenario",
    "planner",
    "seed",
    "time_s",
    "row",
    "person_id",
    "distance_m",
    "robot_speed_mps",
    "person_speed_mps",
    "robot_closing_mps",
    "person_closing_mps",
    "mover",
    "robot_moving",
)


def contact_rows(outcomes: Sequence[TrialOutcome]) -> list[dict[str, Any]]:
    """One ``contacts.csv`` row per contact event of the ok trials, in trial order.

    Parameters
    ----------
    outcomes : sequence of TrialOutcome
        The benchmark's trials.

    Returns
    -------
    list of dict
        Keyed by :data:`CONTACT_COLUMNS`.
    """
    rows: list[dict[str, Any]] = []
    for outcome in outcomes:
        for event in outcome.contacts:
            trial = {"scenario": outcome.scenario, "planner": outcome.planner}
            rows.append({**trial, "seed": outcome.seed, **event})
    return [{column: row[column] for column in CONTACT_COLUMNS} for row in rows]


def _write_csv(
    path: Path, rows: Sequence[dict[str, Any]], columns: Sequence[str] | None = None
) -> None:
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle, lineterminator="\n")
        writer.writerow(list(rows[0]) if columns is None else list(columns))
        for row in rows:
            writer.writerow([_csv_value(v) for v in row.values()])


def _fmt(value: float | None, digits: int = 2) -> str:
    return "n/a" if value is None else f"{value:.{digits}f}"


def markdown_table(result: BenchResult) -> str:
    """The per-planner figures as a Markdown table (one row per planner).

    Besides the interference figures: ``collision-free`` (share of trials without a contact
    event), ``collisions (while moving)`` (contact events over all trials, and in brackets
    those that began while the robot moved faster than
    :data:`interpnav.metrics.MOVING_SPEED_MPS`), ``wall contacts`` (the robot's
    obstacle contacts over all trials, 0 in open space), and three comfort columns: the
    mean share of time somebody is in the personal zone (1.2 m from the robot's edge), the
    mean minimum time to collision (s, over the trials with one) and the mean jerk (m/s^3).
    ``correction validity`` is the share of applied corrections, pooled over the trials, after
    which the people who triggered them stayed beyond ``delta_th`` for the horizon, with its
    95% Wilson interval and the number of corrections (n/a: none applied).
    """
    header = (
        "| planner | trials | interference-free (95% CI) | collision-free | "
        "collisions (while moving) | "
        "wall contacts | "
        "mean min distance (m) | success | mean time to goal (s) | mean max path deviation (m) "
        "| mean interference events | time in personal zone | min TTC (s) | jerk (m/s^3) | "
        "correction validity (95% CI) / corrections | decision ms p50 / p95 / max |"
    )
    lines = [header, "|" + "---|" * 16]
    for s in result.summaries:
        failed = f" ({s.failed_trials} failed)" if s.failed_trials else ""
        free = (
            "n/a"
            if s.interference_free_rate is None
            else f"{s.interference_free_rate:.2f} [{_fmt(s.interference_free_rate_ci95_low)}, "
            f"{_fmt(s.interference_free_rate_ci95_high)}]"
        )
        timing = (
            "n/a"
            if s.decision_ms_p50 is None
            else f"{_fmt(s.decision_ms_p50, 1)} / {_fmt(s.decision_ms_p95, 1)} / "
            f"{_fmt(s.decision_ms_max, 1)}"
        )
        collisions = "n/a" if s.collisions is None else str(s.collisions)
        if s.collisions is not None and s.collisions_while_moving is not None:
            collisions += f" ({s.collisions_while_moving})"
        walls = "n/a" if s.wall_collisions is None else str(s.wall_collisions)
        validity = (
            "n/a"
            if s.correction_validity is None
            else f"{s.correction_validity:.2f} [{_fmt(s.correction_validity_ci95_low)}, "
            f"{_fmt(s.correction_validity_ci95_high)}] / {s.applied_corrections}"
        )
        lines.append(
            f"| {s.planner} | {s.trials}{failed} | {free} | {_fmt(s.collision_free_rate)} | "
            f"{collisions} | {walls} | {_fmt(s.mean_min_distance_m)} | "
            f"{_fmt(s.success_rate)} | {_fmt(s.mean_time_to_goal_s, 1)} | "
            f"{_fmt(s.mean_max_path_deviation_m)} | {_fmt(s.mean_interference_events)} | "
            f"{_fmt(s.mean_personal_time_share)} | {_fmt(s.mean_min_time_to_collision_s)} | "
            f"{_fmt(s.mean_jerk_mps3)} | {validity} | {timing} |"
        )
    return "\n".join(lines) + "\n"


def write_benchmark(result: BenchResult, out_dir: str | Path, *, figures: bool = True) -> Path:
    """Write ``summary.json``, ``summary.csv``, ``table.md``, ``trials.csv``, ``contacts.csv``
    and the figures.

    Parameters
    ----------
    result : BenchResult
        The benchmark.
    out_dir : path-like
        Directory (created if missing; the files are replaced).
    figures : bool
        Also draw the three PNG figures.

    Returns
    -------
    Path
        ``out_dir``.
    """
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise BenchError(f"{out}: cannot create the output directory ({error.strerror})") from None
    spec = result.spec
    summary = {
        "scenario": result.scenario_name,
        "scenario_source": spec.scenario,
        "trials": spec.trials,
        "seed": spec.seed,
        "seeds": [spec.seed, spec.seed + spec.trials - 1],
        "planners": list(spec.planners),
        "sensor": result.sensor,
        "dataset": result.dataset,
        "delta_th_m": result.delta_th_m,
        "time_limit_s": result.time_limit_s,
        "runner": result.runner,
        "wall_s": result.wall_s,
        "results": {
            s.planner: {k: _json_value(v) for k, v in s.to_dict().items() if k != "planner"}
            for s in result.summaries
        },
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2, allow_nan=False) + "\n")
    _write_csv(out / "summary.csv", [s.to_dict() for s in result.summaries])
    (out / "table.md").write_text(
        f"Scenario `{result.scenario_name}`, {spec.trials} trials per planner, seeds "
        f"{spec.seed}..{spec.seed + spec.trials - 1}, delta_th = {result.delta_th_m:g} m, "
        f"success = goal reached within {result.time_limit_s:.1f} s"
        + (f", sensor `{result.sensor}`" if result.sensor != "ideal" else "")
        + ".\n\n"
        + markdown_table(result)
    )
    _write_csv(out / "trials.csv", [o.row() for o in result.outcomes])
    _write_csv(out / "contacts.csv", contact_rows(result.outcomes), CONTACT_COLUMNS)
    if figures:
        plot_bench_figures(
            result.summaries,
            result.outcomes,
            scenario_name=result.scenario_name,
            delta_th_m=result.delta_th_m,
            out_dir=out,
        )
    return out
