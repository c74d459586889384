"""The run directory: everything one closed-loop episode produced, as files anyone can read.

A run directory holds::

    metrics.json       the run's numbers (:class:`RunMetrics`) and the episode's end state
    decisions.jsonl    one JSON object per monitor decision (see :func:`decision_record`)
    trajectory.csv     per step: robot state, ghost, planner mode, decision time
    humans.csv         per step and person present: true and intended (robot-free) position
    tracks.csv         per step and track the planner saw: the tracker's position and velocity
    scenario.toml      the resolved scenario, so that the directory describes itself; in a
                       map its ``[[obstacles]]`` tables are the map (:attr:`RunRecord.obstacles`)

``trajectory.csv`` columns: ``step, time_s, x, y, heading, vx, vy, ghost_x, ghost_y, mode,
query_is_ghost, cmd_speed, cmd_turn_rate, cmd_direction, decision_ms`` (m, rad, m/s, m/s,
rad/s, rad, ms; the wall-clock column last; ghost and decision time empty when there is
none; the command is what the planner asked at that step, empty at the last row, which no
command follows, and ``cmd_direction`` empty for a unicycle's command). ``tracks.csv``
columns: ``step, time_s, human_id, x, y, vx, vy`` (m, m/s: what the planner's observation
held). Run directories written before the command columns and ``tracks.csv`` existed (or
from a record without them) are read with ``command`` and ``tracks`` None. ``humans.csv``
columns: ``step, time_s, human_id, x, y, vx, vy, intended_x, intended_y`` (rows only where
the person is in the scene; the intended position is empty where the shadow person is
absent). Floats are written with ``repr``, so a file read back
gives the same numbers bit for bit, and the same run writes the same bytes except for the
wall-clock ``decision_ms`` column and the ``timings_ms`` of the decisions.

In a map every decision record also has ``nearest_obstacle``: ``{"obstacle": i, "distance_m":
d}``, the obstacle nearest to the robot's centre at the decision time (its index in the
``[[obstacles]]`` tables, from 0) and the distance from the centre to its boundary (m, 0 inside
it); open-space records have no such key, so that they stay as they were, byte for byte.

A ``TREE`` (the local trees and the correction tree of a decision record) is the fitted
scikit-learn tree as plain arrays, see :func:`tree_to_dict`.

This module is the one reader and writer of the directory: the runner writes it
(:func:`write_run`), the figures and the tests read it (:func:`read_run`); a new column is one
edit here.
"""

from __future__ import annotations

import csv
import json
import math
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import MISSING, asdict, dataclass, fields
from pathlib import Path
from typing import Any, Final

import numpy as np
from numpy.typing import NDArray

from interpnav.types import (
    BoolArray,
    Command,
    EpisodeRecord,
    FloatArray,
    IntArray,
    InterferenceEvent,
    InterpnavError,
    TrackedHuman,
)

__all__ = [
    "DECISIONS_FILE",
    "HUMANS_FILE",
    "METRICS_FILE",
    "SCENARIO_FILE",
    "TRACKS_FILE",
    "TRAJECTORY_FILE",
    "PlannerTrace",
    "RunMetrics",
    "RunRecord",
    "RunRecordError",
    "SeenTracks",
    "command_rows",
    "leaf_tree_dict",
    "obstacle_polygons",
    "read_run",
    "tree_to_dict",
    "write_run",
]

METRICS_FILE: Final[str] = "metrics.json"
DECISIONS_FILE: Final[str] = "decisions.jsonl"
TRAJECTORY_FILE: Final[str] = "trajectory.csv"
HUMANS_FILE: Final[str] = "humans.csv"
SCENARIO_FILE: Final[str] = "scenario.toml"
TRACKS_FILE: Final[str] = "tracks.csv"

TRAJECTORY_COLUMNS: Final[tuple[str, ...]] = (
    "step",
    "time_s",
    "x",
    "y",
    "heading",
    "vx",
    "vy",
    "ghost_x",
    "ghost_y",
    "mode",
    "query_is_ghost",
    "cmd_speed",
    "cmd_turn_rate",
    "cmd_direction",
    "decision_ms",
)
#: The columns of a ``trajectory.csv`` written before the command was recorded.
_OLD_TRAJECTORY_COLUMNS: Final[tuple[str, ...]] = tuple(
    c for c in TRAJECTORY_COLUMNS if not c.startswith("cmd_")
)
TRACKS_COLUMNS: Final[tuple[str, ...]] = ("step", "time_s", "human_id", "x", "y", "vx", "vy")
HUMANS_COLUMNS: Final[tuple[str, ...]] = (
    "step",
    "time_s",
    "human_id",
    "x",
    "y",
    "vx",
    "vy",
    "intended_x",
    "intended_y",
)


class RunRecordError(InterpnavError):
    """A run directory is missing a file or holds a malformed one; the message names it."""


# ------------------------------------------------------------------------------ trees


def tree_to_dict(tree: Any, feature_names: Sequence[str]) -> dict[str, Any]:
    """A fitted scikit-learn ``DecisionTreeClassifier`` on boolean labels as plain arrays.

    Parameters
    ----------
    tree : sklearn.tree.DecisionTreeClassifier
        Fitted on labels ``True`` (interfering) / ``False``, with both classes present.
    feature_names : sequence of str
        Names of the columns it was fitted on, in order.

    Returns
    -------
    dict
        ``feature_names``; per node (arrays of length n_nodes): ``feature`` (column index,
        -2 at leaves), ``threshold`` (split value in the column's unit, -2 at leaves; the left
        child takes ``x <= threshold``), ``children_left``, ``children_right`` (-1 at leaves),
        ``n_samples`` (training samples reaching the node), ``value_interfering`` and
        ``value_total`` (weighted sample counts), ``interfering`` (class predicted).
    """
    arrays = tree.tree_
    classes = np.asarray(tree.classes_)
    value = np.asarray(arrays.value[:, 0, :], dtype=np.float64)
    # scikit-learn stores class fractions (>= 1.4) or counts; fractions times the node's
    # weighted size give weighted counts either way.
    sums = value.sum(axis=1, keepdims=True)
    fractions = np.divide(value, sums, out=np.zeros_like(value), where=sums > 0)
    total = np.asarray(arrays.weighted_n_node_samples, dtype=np.float64)
    true_columns = np.flatnonzero(classes.astype(bool))
    interfering_weight = (
        fractions[:, int(true_columns[0])] * total if true_columns.size else np.zeros_like(total)
    )
    predicted = classes[np.argmax(value, axis=1)].astype(bool)
    return {
        "feature_names": list(feature_names),
        "feature": [int(f) for f in arrays.feature],
        "threshold": [float(t) for t in arrays.threshold],
        "children_left": [int(c) for c in arrays.children_left],
        "children_right": [int(c) for c in arrays.children_right],
        "n_samples": [int(n) for n in arrays.n_node_samples],
        "value_interfering": [float(v) for v in interfering_weight],
        "value_total": [float(v) for v in total],
        "interfering": [bool(p) for p in predicted],
    }


def leaf_tree_dict(
    labels: BoolArray, feature_names: Sequence[str], weights: FloatArray | None = None
) -> dict[str, Any]:
    """The one-leaf TREE of a sample set with a single class (no tree was fitted).

    Parameters
    ----------
    labels : bool array of shape (n,)
        The samples' labels.
    feature_names : sequence of str
        Column names, as :func:`tree_to_dict` gives them.
    weights : array of shape (n,), optional
        Sample weights (1 each by default).
    """
    labels = np.asarray(labels, dtype=bool)
    w = np.ones(labels.shape[0]) if weights is None else np.asarray(weights, dtype=np.float64)
    interfering_weight = float(w[labels].sum())
    total = float(w.sum())
    return {
        "feature_names": list(feature_names),
        "feature": [-2],
        "threshold": [-2.0],
        "children_left": [-1],
        "children_right": [-1],
        "n_samples": [int(labels.shape[0])],
        "value_interfering": [interfering_weight],
        "value_total": [total],
        "interfering": [bool(total > 0 and interfering_weight > total - interfering_weight)],
    }


# ------------------------------------------------------------------------------ records


@dataclass(frozen=True)
class RunMetrics:
    """The numbers of one run (the content of ``metrics.json`` besides the end state).

    Attributes
    ----------
    scenario : str
        Scenario name.
    seed : int
        The run's seed.
    planner : str
        Planner name (``dt``, ``straight``, ...).
    interference_free : bool
        No interference event.
    interference_events : int
        Number of interference events (entries into ``delta_th``).
    min_distance_m : float
        Minimum robot-human distance, m (``inf`` written as null when nobody was there).
    max_path_deviation_m : float
        Largest deviation of any person from their intended path, m.
    reached_goal : bool
        The robot ended within its goal tolerance.
    time_to_goal_s : float or None
        Time at which it did, s.
    path_length_m : float
        Length of the robot's path, m.
    corrections : int
        Decisions whose action was ``correct``.
    explorations : int
        Decisions whose action was ``explore``.
    failsafe_steps : int
        Control steps driven in fail-safe mode.
    samples_added : int
        Samples learned at run time (Case 1 and Case 2).
    decision_ms : dict
        ``p50``, ``p95``, ``max`` of the decision wall time per decision, ms (0 without any).
    delta_th_m : float
        Interference threshold, m.
    decisions : int
        Number of monitor decisions.
    interfering_predictions : int
        Decisions with at least one interfering prediction.
    steps : int
        Control steps taken.
    dt_s : float
        Control step, s.
    learning : str
        ``off``, ``memory`` or ``disk``.
    correction : str
        The monitor's correction method (``tree`` / ``whatif``; empty for planners without).
    robot_model : str
        ``unicycle`` or ``omni``.
    collisions : int or None
        Contact events: entries into a centre distance below robot radius + person radius,
        each counted once per person (:func:`interpnav.metrics.collision_count`).
    collision_free : bool or None
        No contact event.
    min_time_to_collision_s : float or None
        Smallest constant-velocity time to collision with any person, s (``inf``, written as
        null, when nobody was on a collision course).
    intimate_time_share, personal_time_share, social_time_share : float or None
        Share of the episode's rows with somebody within 0.45, 1.2 and 3.6 m of the robot's
        body edge (:func:`interpnav.metrics.zone_time_shares`), in [0, 1].
    path_irregularity_rad : float or None
        Mean absolute angle between the robot's heading and the direction to its goal, rad.
    mean_jerk_mps3 : float or None
        The robot's mean absolute jerk, m/s^3 (None for fewer than 3 rows).
    applied_corrections : int or None
        Corrections the planner applied, each counted once when it started (a change of
        command or of the people who triggered it; :mod:`interpnav.runner.corrections`
        says which decisions of which planner are corrections); 0 for planners without.
    valid_corrections : int or None
        Of them, those after which every person who triggered it stayed at or beyond
        ``delta_th`` (centre distance) at every recorded row within ``correction_horizon_s``
        (:func:`interpnav.metrics.correction_validity`).
    correction_validity : float or None
        ``valid_corrections / applied_corrections`` in [0, 1]; None without corrections.
    correction_horizon_s : float or None
        The horizon the corrections were judged over, s.
    wall_collisions : int or None
        Entries of the robot into contact with an obstacle, each counted once
        (:func:`interpnav.metrics.wall_collision_count`); 0 in open space.
    max_obstacle_overlap_m : float or None
        The deepest any person's disc reached into an obstacle over the episode, m
        (:func:`interpnav.metrics.max_obstacle_overlap`); 0 in open space.
    collisions_while_moving : int or None
        Contact events that began while the robot moved faster than
        :data:`interpnav.metrics.MOVING_SPEED_MPS`.
    contacts : list of dict or None
        Every contact event (:meth:`interpnav.metrics.ContactEvent.to_dict`): time, person,
        speeds, closing speeds and ``mover``, who moved into whom.
    sensor : str
        The profile of the robot's people sensor (``ideal``, ``lidar``, ``rgbd``).
    tracking : dict or None
        The tracker against the truth (:func:`interpnav.metrics.tracking.clear_mot` at
        :data:`~interpnav.metrics.tracking.MOT_THRESHOLD_M`, over every row, the people
        present within sensing range against the confirmed tracks): ``threshold_m``,
        ``truth``, ``matches``, ``misses``, ``false_tracks``, ``id_switches``, ``mota``,
        ``motp_m`` (m). None under the ideal sensor, whose tracks are the people themselves.

    The fields from ``collisions`` on are None when read from a ``metrics.json`` written before
    they existed.
    """

    scenario: str
    seed: int
    planner: str
    interference_free: bool
    interference_events: int
    min_distance_m: float
    max_path_deviation_m: float
    reached_goal: bool
    time_to_goal_s: float | None
    path_length_m: float
    corrections: int
    explorations: int
    failsafe_steps: int
    samples_added: int
    decision_ms: dict[str, float]
    delta_th_m: float
    decisions: int = 0
    interfering_predictions: int = 0
    steps: int = 0
    dt_s: float = 0.1
    learning: str = "off"
    correction: str = ""
    robot_model: str = "unicycle"
    collisions: int | None = None
    collision_free: bool | None = None
    min_time_to_collision_s: float | None = None
    intimate_time_share: float | None = None
    personal_time_share: float | None = None
    social_time_share: float | None = None
    path_irregularity_rad: float | None = None
    mean_jerk_mps3: float | None = None
    applied_corrections: int | None = None
    valid_corrections: int | None = None
    correction_validity: float | None = None
    correction_horizon_s: float | None = None
    wall_collisions: int | None = None
    max_obstacle_overlap_m: float | None = None
    collisions_while_moving: int | None = None
    contacts: list[dict[str, Any]] | None = None
    sensor: str = "ideal"
    tracking: dict[str, Any] | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (an infinite distance or time to collision becomes null)."""
        data = asdict(self)
        if not math.isfinite(self.min_distance_m):
            data["min_distance_m"] = None
        ttc = self.min_time_to_collision_s
        if ttc is not None and not math.isfinite(ttc):
            data["min_time_to_collision_s"] = None
        return data

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], where: str = METRICS_FILE) -> RunMetrics:
        """Metrics from their JSON form; unknown keys are ignored (newer writers may add)."""
        names = {f.name for f in fields(cls)}
        required = {f.name for f in fields(cls) if f.default is MISSING}
        missing = sorted(k for k in required if k not in data)
        if missing:
            raise RunRecordError(f"{where}: key {missing[0]!r} is missing")
        kwargs = {k: v for k, v in data.items() if k in names}
        if kwargs.get("min_distance_m") is None:
            kwargs["min_distance_m"] = math.inf
        # null is "never on a collision course"; a missing key is an older file: None.
        if "min_time_to_collision_s" in kwargs and kwargs["min_time_to_collision_s"] is None:
            kwargs["min_time_to_collision_s"] = math.inf
        return cls(**kwargs)


@dataclass(frozen=True, eq=False)
class PlannerTrace:
    """What the planner did at every step (the planner columns of ``trajectory.csv``).

    Parameters
    ----------
    ghost_position : array of shape (T, 2)
        The ghost the robot pursued, m; NaN where there was none.
    mode : str array of shape (T,)
        The planner's mode at each step (``nominal``, ``correct``, ...); row 0 is the mode of
        the first command (the reset row), the last row repeats the last command's mode.
    query_is_ghost : bool array of shape (T,)
        The monitor was asked with the ghost's state.
    decision_ms : array of shape (T,)
        Wall time of the step's decision, ms; NaN where no decision was made.
    command : array of shape (T, 3) or None
        The command the planner asked at each row: speed (m/s), turn rate (rad/s) and
        direction (rad, NaN for a unicycle's command); NaN where none was asked (the last
        row). None for a run directory written before commands were recorded.
    """

    ghost_position: FloatArray
    mode: NDArray[np.str_]
    query_is_ghost: BoolArray
    decision_ms: FloatArray
    command: FloatArray | None = None


def command_rows(commands: Sequence[Command], rows: int) -> FloatArray:
    """The :attr:`PlannerTrace.command` array of ``commands`` (one per row from row 0).

    Parameters
    ----------
    commands : sequence of Command
        The commands asked at rows 0, 1, ... (at most ``rows``).
    rows : int
        Rows of the episode, T.

    Returns
    -------
    array of shape (T, 3)
        Speed (m/s), turn rate (rad/s), direction (rad, NaN for None); NaN rows after the
        last command.
    """
    out = np.full((rows, 3), np.nan)
    for k, command in enumerate(commands[:rows]):
        out[k, 0] = command.speed
        out[k, 1] = command.turn_rate
        if command.direction is not None:
            out[k, 2] = command.direction
    return out


@dataclass(frozen=True, eq=False)
class SeenTracks:
    """The tracks the planner saw, one row per (episode row, track): ``tracks.csv``.

    Parameters
    ----------
    step : int array of shape (n,)
        The episode row of each entry, non-decreasing.
    human_id : int array of shape (n,)
        The track's id.
    position : array of shape (n, 2)
        The tracker's position, world frame, m.
    velocity : array of shape (n, 2)
        The tracker's velocity estimate, m/s.
    """

    step: IntArray
    human_id: IntArray
    position: FloatArray
    velocity: FloatArray

    @classmethod
    def from_rows(cls, rows: Sequence[Sequence[TrackedHuman]]) -> SeenTracks:
        """The tracks of every row (``rows[k]``: what the observation of row k held)."""
        steps = [k for k, seen in enumerate(rows) for _ in seen]
        people = [h for seen in rows for h in seen]
        return cls(
            step=np.asarray(steps, dtype=np.int64),
            human_id=np.asarray([h.human_id for h in people], dtype=np.int64),
            position=np.asarray([h.position for h in people], dtype=np.float64).reshape(-1, 2),
            velocity=np.asarray([h.velocity for h in people], dtype=np.float64).reshape(-1, 2),
        )

    def at(self, row: int) -> list[TrackedHuman]:
        """The tracks of one episode row, in the order seen (no history)."""
        lo, hi = np.searchsorted(self.step, [row, row + 1])
        return [
            TrackedHuman(
                human_id=int(self.human_id[i]),
                position=self.position[i],
                velocity=self.velocity[i],
            )
            for i in range(int(lo), int(hi))
        ]


@dataclass(frozen=True, eq=False)
class RunRecord:
    """One closed-loop run: its metrics, the episode, the planner's trace and its decisions.

    Parameters
    ----------
    metrics : RunMetrics
        The run's numbers.
    episode : EpisodeRecord
        Robot and people at every step (T rows), with the intended paths and the events.
    trace : PlannerTrace
        The planner's ghost, mode, query and decision time at every row.
    decisions : tuple of dict
        The decision records, in time order (made by :mod:`interpnav.runner.episode`).
    scenario_toml : str
        The resolved scenario as TOML text.
    tracks : SeenTracks or None
        The tracks the planner saw at every row; None for a run directory written before
        they were recorded.
    """

    metrics: RunMetrics
    episode: EpisodeRecord
    trace: PlannerTrace
    decisions: tuple[dict[str, Any], ...]
    scenario_toml: str
    tracks: SeenTracks | None = None

    @property
    def obstacles(self) -> tuple[FloatArray, ...]:
        """The map's obstacles, read from ``scenario_toml`` (see :func:`obstacle_polygons`)."""
        return obstacle_polygons(self.scenario_toml)

    def __post_init__(self) -> None:
        rows = self.episode.times.shape[0]
        for name, array in (
            ("ghost_position", self.trace.ghost_position),
            ("mode", self.trace.mode),
            ("query_is_ghost", self.trace.query_is_ghost),
            ("decision_ms", self.trace.decision_ms),
        ):
            if np.asarray(array).shape[0] != rows:
                raise RunRecordError(
                    f"planner trace {name} has {np.asarray(array).shape[0]} rows, "
                    f"the episode {rows}"
                )
        command = self.trace.command
        if command is not None and np.asarray(command).shape != (rows, 3):
            raise RunRecordError(
                f"planner trace command has shape {np.asarray(command).shape}, expected ({rows}, 3)"
            )
        if (
            self.tracks is not None
            and self.tracks.step.size
            and (int(self.tracks.step.max()) >= rows or int(self.tracks.step.min()) < 0)
        ):
            raise RunRecordError(f"tracks name a row outside the episode's {rows} rows")


def obstacle_polygons(scenario_toml: str, where: str = SCENARIO_FILE) -> tuple[FloatArray, ...]:
    """The obstacles of a resolved scenario: the ``polygon`` of every ``[[obstacles]]`` table.

    Parameters
    ----------
    scenario_toml : str
        The resolved scenario (``scenario.toml`` of a run directory).
    where : str
        Named in errors.

    Returns
    -------
    tuple of arrays of shape (k_i, 2)
        Obstacle ``i``'s vertices in file order, world frame, m; empty in open space.

    Raises
    ------
    RunRecordError
        The text is not TOML, or an obstacle's polygon is not a list of ``[x, y]`` numbers.
    """
    try:
        data = tomllib.loads(scenario_toml)
    except tomllib.TOMLDecodeError as error:
        raise RunRecordError(f"{where}: not valid TOML: {error}") from None
    tables = data.get("obstacles", [])
    if not isinstance(tables, list):
        raise RunRecordError(f"{where}: 'obstacles' must be an array of tables")
    polygons: list[FloatArray] = []
    for i, table in enumerate(tables):
        polygon = table.get("polygon") if isinstance(table, dict) else None
        try:
            vertices = np.asarray(polygon, dtype=np.float64)
        except (TypeError, ValueError):
            vertices = np.empty(0)
        if vertices.ndim != 2 or vertices.shape[1] != 2 or vertices.shape[0] < 3:
            raise RunRecordError(
                f"{where}: obstacles[{i}].polygon must be 3 or more [x, y] pairs, got {polygon!r}"
            )
        polygons.append(vertices)
    return tuple(polygons)


# ------------------------------------------------------------------------------ writing


def _num(value: float) -> str:
    """A float as text that reads back bit for bit; empty for NaN."""
    return "" if math.isnan(value) else repr(float(value))


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"not JSON-serialisable: {type(value).__name__}")


def _finite_json(value: Any) -> Any:
    """Replace non-finite floats by null, recursively (JSON has no inf or NaN)."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _finite_json(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite_json(v) for v in value]
    return value


def _dumps(value: Any) -> str:
    return json.dumps(_finite_json(value), default=_json_default, allow_nan=False)


def _end_state(episode: EpisodeRecord) -> dict[str, Any]:
    return {
        "robot_goal": [float(v) for v in episode.robot_goal],
        "terminated": bool(episode.terminated),
        "truncated": bool(episode.truncated),
        "events": [asdict(e) for e in episode.events],
        "human_ids": [int(h) for h in episode.human_ids],
    }


def write_run(record: RunRecord, out_dir: str | Path) -> Path:
    """Write a run directory (created if missing; the five files are replaced).

    Parameters
    ----------
    record : RunRecord
        The run.
    out_dir : path-like
        The directory.

    Returns
    -------
    Path
        ``out_dir``.
    """
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise RunRecordError(f"{out}: cannot create the run directory ({error.strerror})") from None
    metrics = {**record.metrics.to_dict(), **_end_state(record.episode)}
    (out / METRICS_FILE).write_text(
        json.dumps(_finite_json(metrics), indent=2, default=_json_default, allow_nan=False) + "\n"
    )
    with (out / DECISIONS_FILE).open("w") as handle:
        for decision in record.decisions:
            handle.write(_dumps(decision) + "\n")
    episode, trace = record.episode, record.trace
    rows = episode.times.shape[0]
    command = trace.command if trace.command is not None else np.full((rows, 3), np.nan)
    with (out / TRAJECTORY_FILE).open("w", newline="") as handle:
        writer = csv.writer(handle, lineterminator="\n")
        writer.writerow(TRAJECTORY_COLUMNS)
        for k in range(episode.times.shape[0]):
            writer.writerow(
                [
                    k,
                    _num(episode.times[k]),
                    _num(episode.robot_position[k, 0]),
                    _num(episode.robot_position[k, 1]),
                    _num(episode.robot_heading[k]),
                    _num(episode.robot_velocity[k, 0]),
                    _num(episode.robot_velocity[k, 1]),
                    _num(trace.ghost_position[k, 0]),
                    _num(trace.ghost_position[k, 1]),
                    str(trace.mode[k]),
                    int(bool(trace.query_is_ghost[k])),
                    _num(command[k, 0]),
                    _num(command[k, 1]),
                    _num(command[k, 2]),
                    _num(trace.decision_ms[k]),
                ]
            )
    with (out / HUMANS_FILE).open("w", newline="") as handle:
        writer = csv.writer(handle, lineterminator="\n")
        writer.writerow(HUMANS_COLUMNS)
        present = ~np.isnan(episode.human_position[..., 0])
        for k in range(episode.times.shape[0]):
            for column in np.flatnonzero(present[k]):
                writer.writerow(
                    [
                        k,
                        _num(episode.times[k]),
                        int(episode.human_ids[column]),
                        _num(episode.human_position[k, column, 0]),
                        _num(episode.human_position[k, column, 1]),
                        _num(episode.human_velocity[k, column, 0]),
                        _num(episode.human_velocity[k, column, 1]),
                        _num(episode.intended_position[k, column, 0]),
                        _num(episode.intended_position[k, column, 1]),
                    ]
                )
    tracks_path = out / TRACKS_FILE
    if record.tracks is None:
        # A record without tracks (an old directory read back) leaves no stale file behind.
        tracks_path.unlink(missing_ok=True)
    else:
        tracks = record.tracks
        with tracks_path.open("w", newline="") as handle:
            writer = csv.writer(handle, lineterminator="\n")
            writer.writerow(TRACKS_COLUMNS)
            for i in range(tracks.step.shape[0]):
                k = int(tracks.step[i])
                writer.writerow(
                    [
                        k,
                        _num(episode.times[k]),
                        int(tracks.human_id[i]),
                        _num(tracks.position[i, 0]),
                        _num(tracks.position[i, 1]),
                        _num(tracks.velocity[i, 0]),
                        _num(tracks.velocity[i, 1]),
                    ]
                )
    (out / SCENARIO_FILE).write_text(record.scenario_toml)
    return out


# ------------------------------------------------------------------------------ reading


def _read_text(path: Path) -> str:
    try:
        return path.read_text()
    except FileNotFoundError:
        raise RunRecordError(f"{path}: no such file (not a run directory?)") from None


def _rows(
    path: Path, columns: tuple[str, ...], *older: tuple[str, ...]
) -> tuple[tuple[str, ...], list[tuple[int, dict[str, str]]]]:
    """The header (``columns`` or one of the ``older`` headers) and the numbered rows."""
    lines = _read_text(path).splitlines()
    reader = csv.DictReader(lines)
    header = tuple(reader.fieldnames or ())
    if header != columns and header not in older:
        raise RunRecordError(
            f"{path}: header {reader.fieldnames} differs from the expected {list(columns)}"
        )
    return header, list(enumerate(reader, start=2))


def _float(text: str, path: Path, line: int, column: str) -> float:
    if text == "":
        return math.nan
    try:
        return float(text)
    except ValueError:
        raise RunRecordError(
            f"{path}:{line}: column {column!r} is not a number: {text!r}"
        ) from None


def _int(text: str, path: Path, line: int, column: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise RunRecordError(
            f"{path}:{line}: column {column!r} is not an integer: {text!r}"
        ) from None


def read_run(out_dir: str | Path) -> RunRecord:
    """Read a run directory written by :func:`write_run`.

    Parameters
    ----------
    out_dir : path-like
        The run directory.

    Returns
    -------
    RunRecord
        The same numbers that were written, bit for bit.

    Raises
    ------
    RunRecordError
        A file is missing or malformed (named with its line where it applies).
    """
    out = Path(out_dir)
    metrics_path = out / METRICS_FILE
    try:
        metrics_data = json.loads(_read_text(metrics_path))
    except json.JSONDecodeError as error:
        raise RunRecordError(f"{metrics_path}: not valid JSON: {error}") from None
    if not isinstance(metrics_data, dict):
        raise RunRecordError(f"{metrics_path}: expected a JSON object")
    metrics = RunMetrics.from_dict(metrics_data, str(metrics_path))
    for key in ("robot_goal", "terminated", "truncated", "events", "human_ids"):
        if key not in metrics_data:
            raise RunRecordError(f"{metrics_path}: key {key!r} is missing")

    traj_path = out / TRAJECTORY_FILE
    traj_header, traj = _rows(traj_path, TRAJECTORY_COLUMNS, _OLD_TRAJECTORY_COLUMNS)
    n = len(traj)
    command: FloatArray | None = (
        np.full((n, 3), np.nan) if traj_header == TRAJECTORY_COLUMNS else None
    )
    times = np.empty(n)
    position = np.empty((n, 2))
    heading = np.empty(n)
    velocity = np.empty((n, 2))
    ghost = np.empty((n, 2))
    modes: list[str] = []
    query = np.zeros(n, dtype=bool)
    decision_ms = np.empty(n)
    for k, (line, row) in enumerate(traj):
        if _int(row["step"], traj_path, line, "step") != k:
            raise RunRecordError(f"{traj_path}:{line}: expected step {k}, got {row['step']}")

        def f(column: str, _row: dict[str, str] = row, _line: int = line) -> float:
            return _float(_row[column], traj_path, _line, column)

        times[k] = f("time_s")
        position[k] = (f("x"), f("y"))
        heading[k] = f("heading")
        velocity[k] = (f("vx"), f("vy"))
        ghost[k] = (f("ghost_x"), f("ghost_y"))
        modes.append(row["mode"])
        query[k] = _int(row["query_is_ghost"], traj_path, line, "query_is_ghost") == 1
        decision_ms[k] = f("decision_ms")
        if command is not None:
            command[k] = (f("cmd_speed"), f("cmd_turn_rate"), f("cmd_direction"))

    human_ids = np.array(metrics_data["human_ids"], dtype=np.int64)
    column_of = {int(h): i for i, h in enumerate(human_ids)}
    h = human_ids.shape[0]
    human_position = np.full((n, h, 2), np.nan)
    human_velocity = np.full((n, h, 2), np.nan)
    intended = np.full((n, h, 2), np.nan)
    humans_path = out / HUMANS_FILE
    for line, row in _rows(humans_path, HUMANS_COLUMNS)[1]:
        k = _int(row["step"], humans_path, line, "step")
        human = _int(row["human_id"], humans_path, line, "human_id")
        if not 0 <= k < n or human not in column_of:
            raise RunRecordError(f"{humans_path}:{line}: unknown step {k} or human {human}")
        c = column_of[human]

        def g(column: str, _row: dict[str, str] = row, _line: int = line) -> float:
            return _float(_row[column], humans_path, _line, column)

        human_position[k, c] = (g("x"), g("y"))
        human_velocity[k, c] = (g("vx"), g("vy"))
        intended[k, c] = (g("intended_x"), g("intended_y"))

    events = tuple(
        InterferenceEvent(
            human_id=int(e["human_id"]),
            step=int(e["step"]),
            time_s=float(e["time_s"]),
            distance_m=float(e["distance_m"]),
        )
        for e in metrics_data["events"]
    )
    episode = EpisodeRecord(
        dt_s=metrics.dt_s,
        delta_th_m=metrics.delta_th_m,
        times=times,
        robot_position=position,
        robot_heading=heading,
        robot_velocity=velocity,
        human_ids=human_ids,
        human_position=human_position,
        human_velocity=human_velocity,
        intended_position=intended,
        events=events,
        robot_goal=np.asarray(metrics_data["robot_goal"], dtype=np.float64),
        reached_goal=metrics.reached_goal,
        terminated=bool(metrics_data["terminated"]),
        truncated=bool(metrics_data["truncated"]),
    )
    decisions_path = out / DECISIONS_FILE
    decisions: list[dict[str, Any]] = []
    for line, text in enumerate(_read_text(decisions_path).splitlines(), start=1):
        if not text.strip():
            continue
        try:
            decisions.append(json.loads(text))
        except json.JSONDecodeError as error:
            raise RunRecordError(f"{decisions_path}:{line}: not valid JSON: {error}") from None
    if command is not None and np.isnan(command[:, 0]).all():
        command = None  # written from a record without commands
    trace = PlannerTrace(
        ghost_position=ghost,
        mode=np.array(modes, dtype=np.str_),
        query_is_ghost=query,
        decision_ms=decision_ms,
        command=command,
    )
    tracks_path = out / TRACKS_FILE
    return RunRecord(
        metrics=metrics,
        episode=episode,
        trace=trace,
        decisions=tuple(decisions),
        scenario_toml=_read_text(out / SCENARIO_FILE),
        tracks=_read_tracks(tracks_path, n) if tracks_path.exists() else None,
    )


def _read_tracks(path: Path, rows: int) -> SeenTracks:
    steps: list[int] = []
    ids: list[int] = []
    values: list[list[float]] = []
    last = 0
    for line, row in _rows(path, TRACKS_COLUMNS)[1]:
        k = _int(row["step"], path, line, "step")
        if not last <= k < rows:
            raise RunRecordError(f"{path}:{line}: step {k} out of order or outside the run")
        last = k
        steps.append(k)
        ids.append(_int(row["human_id"], path, line, "human_id"))
        values.append([_float(row[c], path, line, c) for c in ("x", "y", "vx", "vy")])
    array = np.asarray(values, dtype=np.float64).reshape(-1, 4)
    return SeenTracks(
        step=np.asarray(steps, dtype=np.int64),
        human_id=np.asarray(ids, dtype=np.int64),
        position=array[:, :2].copy(),
        velocity=array[:, 2:].copy(),
    )
