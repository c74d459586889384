"""Decision latency of the receding-horizon planners on closed-loop crowd observations.

Usage::

    python benchmarks/planner_latency.py [--quick] [--seeds 900 901 ...]
                                         [--scenarios crowd crowd-dense]
                                         [--sensor lidar] [--out FILE]

Issue 17 bounds the decision latency of the default planner ``dt-rh`` at p95 <= 20 ms for ten
people on the default library (``interpnav.library.builtin.builtin_library(1.5)``). This
measures it on the observations the planner meets in closed loop, for each scenario
(``crowd``: ten people, the issue's case; ``crowd-dense``: twenty, because in ``crowd`` no more
than about five people are ever within the 5 m sensing range at once, and the decisions with
>= 8 people in range only occur there) on seeds 900-904 (not 0-49, the evaluation seeds):

1. *Closed loop.* ``dt-rh`` (built through the registry, as ``interpnav run`` builds it) drives
   the episodes; every observation is recorded, with the latency the planner reports for its
   decision (``PlannerOutput.decision_ms``: the wall time of ``choose`` inside ``act``).
2. *Replay.* The recorded observations are fed in time order to freshly built and reset
   ``dt-whatif`` (the paper's monitored planner with the what-if correction: the in-run
   baseline), ``cv-mpc`` (``dt-rh`` without trees) and ``dt-rh`` again, episode by episode,
   the planners' order rotated between episodes, so that all three meet the same
   observations under the same machine noise. ``dt-rh``'s replayed commands must equal its
   closed-loop ones (it is deterministic given the observations and its seed). Besides the
   reported latency, the wall and the thread CPU time of every ``act`` call are taken: on a
   shared machine the wall time also counts the time the process waited for a core.
3. *Stages.* One more ``dt-rh`` replay with the functions of a decision wrapped in CPU-time
   timers (``time.thread_time``):
   the robot rollouts of the 189 candidates, the people's constant-velocity prediction, the
   clearances, the ranking, the attribute rows of the judged candidates and the local trees'
   judgements (``InterferenceMonitor.judge``). It is a separate pass, so the timers do not
   touch the figures of 1 and 2.

Reported for each: p50/p95/p99/max of the decision latency (ms) over all decisions and over
those with >= 8 people in sensing range, the latency by the number of people in range, and the
local-tree questions per decision: the predictions listed in ``decision.whatif`` (every tree
``dt-rh`` grew; for ``dt-whatif`` also the trees of its observed state, ``decision.predictions``,
and of its return-to-nominal check). Ratios are taken against ``dt-whatif`` of the same run,
because the machine is shared and noisy. As ``interpnav run`` does, the objects alive after
setup are frozen out of the cyclic garbage collector during an episode. Everything runs on one
core (BLAS/OpenMP/numba threads set to 1 before numpy is imported).

With ``--sensor NAME`` (a profile of :func:`interpnav.config.sensor_profile`) every scenario
runs under that sensor (:meth:`~interpnav.scenarios.Scenario.with_sensor`, as ``interpnav run
--sensor NAME``): the planners decide on the tracks of the sensor's detections, and "people in
range" counts those tracks. Issue 32 asks for dt-rh's p95 <= 20 ms under ``lidar`` on ``crowd``::

    python benchmarks/planner_latency.py --scenarios crowd --sensor lidar

Writes ``benchmarks/results/planner_latency.json`` (``planner_latency-NAME.json`` under
``--sensor NAME``; ``--out FILE`` elsewhere) and prints a table.
"""

from __future__ import annotations

import _common  # before numpy: one thread per library

# isort: split
import argparse
import gc
import os
import sys
import time
from collections import defaultdict
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ParamSpec, TypeVar

import numpy as np

import interpnav.planners.receding as receding
from interpnav.config import SENSOR_PROFILES
from interpnav.library.builtin import builtin_library
from interpnav.metrics import episode_metrics
from interpnav.planners.base import Planner, PlannerOutput
from interpnav.planners.registry import (
    build_planner,
)
from interpnav.runner import DatasetTraining, planner_context, start_episode
from interpnav.scenarios import Scenario, load_scenario
from interpnav.types import Observation

RESULTS = Path(__file__).resolve().parent / "results" / "planner_latency.json"
#: Ten people (the issue's case), and twenty: in ``crowd`` no more than ~5 are ever within
#: the 5 m sensing range at once, so the >= 8 subset comes from ``crowd-dense``.
DEFAULT_SCENARIOS = ("crowd", "crowd-dense")
#: Crowd seeds recorded (the evaluation seeds are 0..49).
DEFAULT_SEEDS = (900, 901, 902, 903, 904)
QUICK_SEEDS = (900, 901)
#: The planner measured, the one without trees, and the in-run baseline.
MEASURED = "dt-rh"
PLANNERS = ("dt-whatif", "cv-mpc", "dt-rh")
BASELINE = "dt-whatif"
#: Issue 17: dt-rh's p95 decision latency with ten people, ms.
BUDGET_P95_MS = 20.0
#: Decisions with at least this many people in sensing range form the crowded subset.
CROWDED_PEOPLE = 8
#: Steps of the warm-up (numba kernels loaded, caches filled) before anything is timed.
WARM_UP_STEPS = 60
#: The stages of a dt-rh decision timed in the stage pass, in decision order.
STAGES = (
    "rollout",
    "predict",
    "clearances",
    "rank",
    "evaluate_other",
    "judge_rows",
    "judge",
    "choose_other",
)

P = ParamSpec("P")
R = TypeVar("R")


@dataclass
class Episode:
    """One closed-loop ``dt-rh`` episode: every observation and what the planner did.

    Parameters
    ----------
    seed : int
        The scenario seed.
    planner_seed : int
        Seed of the planner's generator (the monitor's ``random_state`` at reset).
    observations : list of Observation
        Every control step's observation, in time order.
    decision_ms : list of float or None
        The decision latency ``dt-rh`` reported at each step, ms (None: no decision).
    act_cpu_ms : list of float
        CPU time of this thread in each step's ``act`` call, ms.
    commands : list of tuple or None
        The command each decision chose, ``(v, lane)`` (None: no decision).
    metrics : dict
        Interference-free, minimum distance (m), reached goal, steps.
    """

    seed: int
    planner_seed: int
    observations: list[Observation] = field(default_factory=list)
    decision_ms: list[float | None] = field(default_factory=list)
    act_cpu_ms: list[float] = field(default_factory=list)
    commands: list[tuple[float, float] | None] = field(default_factory=list)
    metrics: dict[str, Any] = field(default_factory=dict)


@dataclass
class Sample:
    """One timed decision.

    Parameters
    ----------
    decision_ms : float
        The latency the planner reports for the decision, ms.
    act_ms : float
        Wall time of the whole ``act`` call around it, ms.
    act_cpu_ms : float
        CPU time of this thread in that call, ms (what the machine's other load leaves
        out: the wall time also counts the time the process waited for a core).
    people : int
        People in sensing range.
    questions : int
        Local-tree predictions the decision made (see :func:`questions`).
    action : str
        The decision's action (``nominal``, ``correct``, ``failsafe``, ...; ``cv`` for a
        planner without trees).
    command : tuple or None
        The ``(v, lane)`` it chose, when it says.
    """

    decision_ms: float
    act_ms: float
    act_cpu_ms: float
    people: int
    questions: int
    action: str
    command: tuple[float, float] | None


def counts(values: list[int]) -> dict[str, float | int | None]:
    """Mean, p50, p95 and max of a count, and the number of values."""
    if not values:
        return {"mean": None, "p50": None, "p95": None, "max": None, "n": 0}
    array = np.asarray(values, dtype=np.float64)
    return {
        "mean": float(array.mean()),
        "p50": float(np.percentile(array, 50)),
        "p95": float(np.percentile(array, 95)),
        "max": int(array.max()),
        "n": int(array.size),
    }


def questions(output: PlannerOutput, *, receding_planner: bool) -> int:
    """Local-tree predictions behind a step's decision.

    Those listed in ``decision.whatif`` (every candidate ``dt-rh`` asked about, every grid
    command the what-if correction judged); for a monitored planner (``dt-whatif``) also the
    trees of its observed state (``decision.predictions``) and of its return check. A
    receding planner's ``decision.predictions`` are its chosen option's, already counted.
    """
    decision = output.decision
    if decision is None:
        return 0
    asked = sum(len(option.predictions) for option in decision.whatif)
    if not receding_planner:
        asked += len(decision.predictions)
        if output.return_check is not None:
            asked += len(output.return_check.predictions)
    return asked


def make_planner(name: str, scenario: Scenario, training: DatasetTraining, seed: int) -> Planner:
    """The registry's planner ``name`` for one episode of ``scenario`` (not yet reset)."""
    return build_planner(name, planner_context(scenario, training, seed=seed))


@contextmanager
def frozen_gc() -> Iterator[None]:
    """Objects alive now are left out of the cyclic collector (as ``run_episode`` does)."""
    gc.collect()
    gc.freeze()
    try:
        yield
    finally:
        gc.unfreeze()


def record(scenario: Scenario, training: DatasetTraining, seed: int) -> Episode:
    """Drive one closed-loop ``dt-rh`` episode; keep every observation and decision."""
    start = start_episode(scenario, seed)
    world, observation = start.world, start.observation
    planner = make_planner(MEASURED, start.scenario, training, seed)
    planner.reset(observation, start.planner_rng)
    episode = Episode(seed=seed, planner_seed=start.scene.planner_seed)
    with frozen_gc():
        while not (world.terminated or world.truncated):
            cpu_started = time.thread_time()
            output = planner.act(observation)
            episode.act_cpu_ms.append((time.thread_time() - cpu_started) * 1e3)
            episode.observations.append(observation)
            episode.decision_ms.append(output.decision_ms)
            decision = output.decision
            episode.commands.append(
                None if decision is None or decision.command is None else decision.command
            )
            observation = world.step(output.command).observation
    config = start.scenario.config
    metrics = episode_metrics(
        world.episode(), robot_radius_m=config.robot.radius_m, human_radius_m=config.humans.radius_m
    )
    episode.metrics = {
        "interference_free": bool(metrics.interference_free),
        "min_distance_m": float(metrics.min_robot_human_distance_m),
        "reached_goal": bool(metrics.reached_goal),
        "steps": len(episode.observations),
    }
    return episode


def replay(
    name: str, scenario: Scenario, training: DatasetTraining, episode: Episode
) -> list[Sample]:
    """Feed an episode's observations in order to a fresh planner ``name``; time every decision."""
    planner = make_planner(name, scenario.for_seed(episode.seed), training, episode.seed)
    observations = episode.observations
    planner.reset(observations[0], np.random.default_rng(episode.planner_seed))
    is_receding = isinstance(planner, receding.RolloutPlanner)
    samples: list[Sample] = []
    with frozen_gc():
        for observation in observations:
            cpu_started = time.thread_time()
            started = time.perf_counter()
            output = planner.act(observation)
            act_ms = (time.perf_counter() - started) * 1e3
            act_cpu_ms = (time.thread_time() - cpu_started) * 1e3
            if output.decision_ms is None:
                continue
            decision = output.decision
            samples.append(
                Sample(
                    decision_ms=output.decision_ms,
                    act_ms=act_ms,
                    act_cpu_ms=act_cpu_ms,
                    people=len(observation.humans),
                    questions=questions(output, receding_planner=is_receding),
                    action="cv" if decision is None else decision.action,
                    command=None if decision is None else decision.command,
                )
            )
    return samples


def _timed(spent: dict[str, float], key: str, function: Callable[P, R]) -> Callable[P, R]:
    """``function`` adding the CPU time of this thread it takes (ms) to ``spent[key]``."""

    def wrapper(*args: P.args, **kwargs: P.kwargs) -> R:
        started = time.thread_time()
        try:
            return function(*args, **kwargs)
        finally:
            spent[key] += (time.thread_time() - started) * 1e3

    return wrapper


def stages(
    scenario: Scenario, training: DatasetTraining, episode: Episode
) -> list[tuple[int, dict[str, float]]]:
    """Replay an episode through ``dt-rh`` with its stages timed: (people, ms by stage) a decision.

    The stages are timed in CPU time of this thread (wall time on this shared machine counts
    the waits for a core into whichever stage they interrupt).

    The rollout functions are wrapped where :mod:`interpnav.planners.receding` calls them, the
    planner's public ``evaluate``, ``predict``, ``judge_rows`` and ``choose`` and its monitor's
    ``judge`` on the instance; all are restored afterwards.
    """
    planner = make_planner(MEASURED, scenario.for_seed(episode.seed), training, episode.seed)
    assert isinstance(planner, receding.TreeRecedingPlanner)
    observations = episode.observations
    planner.reset(observations[0], np.random.default_rng(episode.planner_seed))
    assert planner.monitor is not None
    spent: dict[str, float] = defaultdict(float)
    # (owner, attribute, stage): module functions where receding.py looks them up, the rest
    # on the instances.
    wrapped: list[tuple[object, str, str]] = [
        (receding, "rollout", "rollout"),
        (receding, "clearances", "clearances"),
        (receding, "rank_candidates", "rank"),
        (planner, "predict", "predict"),
        (planner, "evaluate", "evaluate"),
        (planner, "judge_rows", "judge_rows"),
        (planner, "choose", "choose"),
        (planner.monitor, "judge", "judge"),
    ]
    originals = [getattr(owner, attribute) for owner, attribute, _ in wrapped]
    for (owner, attribute, key), original in zip(wrapped, originals, strict=True):
        setattr(owner, attribute, _timed(spent, key, original))
    out: list[tuple[int, dict[str, float]]] = []
    try:
        with frozen_gc():
            for observation in observations:
                spent.clear()
                output = planner.act(observation)
                if output.decision_ms is None:
                    continue
                inner = sum(spent[k] for k in ("rollout", "predict", "clearances", "rank"))
                row = {
                    key: spent[key]
                    for key in ("rollout", "predict", "clearances", "rank", "judge_rows", "judge")
                }
                row["evaluate_other"] = spent["evaluate"] - inner
                row["choose_other"] = (
                    spent["choose"] - spent["evaluate"] - spent["judge_rows"] - spent["judge"]
                )
                row["total"] = spent["choose"]
                out.append((len(observation.humans), row))
    finally:
        for (owner, attribute, _), original in zip(wrapped, originals, strict=True):
            if owner is receding:
                setattr(owner, attribute, original)
            else:  # the instance attribute shadowed the class's method
                delattr(owner, attribute)
    return out


def summarize(samples: list[Sample]) -> dict[str, Any]:
    """Latency (all, crowded, by people in range), questions and actions of some decisions."""
    crowded = [s for s in samples if s.people >= CROWDED_PEOPLE]
    by_people: dict[str, Any] = {}
    for k in sorted({s.people for s in samples}):
        chosen = [s.decision_ms for s in samples if s.people == k]
        stats = _common.percentiles(chosen)
        by_people[str(k)] = {"n": stats["n"], "p50": stats["p50"], "p95": stats["p95"]}
    actions: dict[str, int] = defaultdict(int)
    for s in samples:
        actions[s.action] += 1
    return {
        "decision_ms": _common.percentiles([s.decision_ms for s in samples]),
        "decision_ms_crowded": _common.percentiles([s.decision_ms for s in crowded]),
        "act_ms": _common.percentiles([s.act_ms for s in samples]),
        "act_cpu_ms": _common.percentiles([s.act_cpu_ms for s in samples]),
        "questions": counts([s.questions for s in samples]),
        "questions_crowded": counts([s.questions for s in crowded]),
        "people_in_range": counts([s.people for s in samples]),
        "by_people_in_range": by_people,
        "actions": dict(sorted(actions.items())),
    }


def summarize_stages(rows: list[tuple[int, dict[str, float]]]) -> dict[str, Any]:
    """p50/p95/mean of every stage (ms), its share of the mean total; all and crowded."""
    out: dict[str, Any] = {}
    for label, chosen in (
        ("all", [r for _, r in rows]),
        ("crowded", [r for k, r in rows if k >= CROWDED_PEOPLE]),
    ):
        if not chosen:
            out[label] = {"n": 0}
            continue
        total_mean = float(np.mean([r["total"] for r in chosen]))
        table: dict[str, Any] = {"n": len(chosen)}
        for key in (*STAGES, "total"):
            values = np.asarray([r[key] for r in chosen])
            table[key] = {
                "p50": float(np.percentile(values, 50)),
                "p95": float(np.percentile(values, 95)),
                "mean": float(values.mean()),
                "share_of_mean_total": float(values.mean() / total_mean) if total_mean else 0.0,
            }
        out[label] = table
    return out


def warm_up(scenario: Scenario, training: DatasetTraining, seed: int) -> None:
    """Load the kernels and fill the caches: a short closed loop, replayed by every planner."""
    start = start_episode(scenario, seed)
    world, observation = start.world, start.observation
    planner = make_planner(MEASURED, start.scenario, training, seed)
    planner.reset(observation, start.planner_rng)
    episode = Episode(seed=seed, planner_seed=start.scene.planner_seed)
    for _ in range(WARM_UP_STEPS):
        if world.terminated or world.truncated:
            break
        episode.observations.append(observation)
        observation = world.step(planner.act(observation).command).observation
    for name in PLANNERS:
        replay(name, scenario, training, episode)


def ratio(a: float | int | None, b: float | int | None) -> float | None:
    """``a / b``, or None when either is missing."""
    return None if a is None or not b else float(a) / float(b)


def scenario_for(name: str, sensor: str | None = None) -> Scenario:
    """The scenario ``name`` as measured: under the profile ``sensor``, or its own (None)."""
    scenario = load_scenario(name)
    return scenario if sensor is None else scenario.with_sensor(sensor)


def measure(name: str, seeds: tuple[int, ...], sensor: str | None = None) -> dict[str, Any]:
    """Closed loop, replay and stages on one scenario's seeds: its part of the results.

    ``sensor``: a profile the scenario runs under (None: its own ``[sensor]``, and the part
    of the results is as before the option existed).
    """
    scenario = scenario_for(name, sensor)
    library = builtin_library(scenario.delta_th_m)
    training = DatasetTraining(library, scenario)
    out: dict[str, Any] = {
        "people": scenario.config.crowd.count,
        "seeds": list(seeds),
        "library": {
            "path": str(library.path),
            "samples": len(library),
            "delta_th_m": library.metadata.delta_th_m,
        },
    }
    if sensor is not None:
        out["sensor"] = scenario.sensor.profile
    warm_up(scenario, training, seeds[0])

    episodes = []
    for seed in seeds:
        episode = record(scenario, training, seed)
        episodes.append(episode)
        timed = [ms for ms in episode.decision_ms if ms is not None]
        print(
            f"{name} closed loop seed {seed}: {len(timed)} decisions, p50 "
            f"{np.percentile(timed, 50):.2f} p95 {np.percentile(timed, 95):.2f} max "
            f"{max(timed):.2f} ms | interference-free {episode.metrics['interference_free']}, "
            f"min distance {episode.metrics['min_distance_m']:.2f} m, goal "
            f"{episode.metrics['reached_goal']}",
            flush=True,
        )
    closed: list[Sample] = [
        Sample(ms, ms, cpu, len(obs.humans), 0, "", cmd)
        for episode in episodes
        for ms, cpu, obs, cmd in zip(
            episode.decision_ms,
            episode.act_cpu_ms,
            episode.observations,
            episode.commands,
            strict=True,
        )
        if ms is not None
    ]
    closed_summary = summarize(closed)
    for key in ("act_ms", "questions", "questions_crowded", "actions"):
        closed_summary.pop(key)
    out["closed_loop"] = {
        "planner": MEASURED,
        **closed_summary,
        "episodes": [{"seed": e.seed, **e.metrics} for e in episodes],
    }

    replayed: dict[str, list[Sample]] = {planner: [] for planner in PLANNERS}
    identical = True
    for i, episode in enumerate(episodes):
        order = PLANNERS[i % len(PLANNERS) :] + PLANNERS[: i % len(PLANNERS)]
        for planner in order:
            samples = replay(planner, scenario, training, episode)
            replayed[planner].extend(samples)
            if planner == MEASURED:
                recorded = [
                    command
                    for command, ms in zip(episode.commands, episode.decision_ms, strict=True)
                    if ms is not None
                ]
                identical &= [s.command for s in samples] == recorded
        print(f"{name} replayed seed {episode.seed} ({', '.join(order)})", flush=True)
    out["replay"] = {planner: summarize(replayed[planner]) for planner in PLANNERS}
    out["replay_dt_rh_identical_to_closed_loop"] = identical
    base = out["replay"][BASELINE]
    out["ratios_to_baseline"] = {
        planner: {
            f"{subset}_{key}": ratio(out["replay"][planner][subset][key], base[subset][key])
            for subset in ("decision_ms", "decision_ms_crowded", "act_cpu_ms")
            for key in ("p50", "p95", "p99")
        }
        for planner in PLANNERS
        if planner != BASELINE
    }
    stage_rows = [row for episode in episodes for row in stages(scenario, training, episode)]
    out["dt_rh_stages_ms"] = summarize_stages(stage_rows)
    p95_closed = out["closed_loop"]["decision_ms"]["p95"]
    p95_replay = out["replay"][MEASURED]["decision_ms"]["p95"]
    out["meets_budget"] = {
        "closed_loop": p95_closed is not None and p95_closed <= BUDGET_P95_MS,
        "replay": p95_replay is not None and p95_replay <= BUDGET_P95_MS,
    }
    return out


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; print the tables; write the JSON."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="two episodes of each scenario")
    parser.add_argument(
        "--seeds", type=int, nargs="+", help=f"scenario seeds (default {list(DEFAULT_SEEDS)})"
    )
    parser.add_argument(
        "--scenarios", nargs="+", help=f"scenarios (default {' '.join(DEFAULT_SCENARIOS)})"
    )
    parser.add_argument(
        "--sensor", help=f"run under this sensor profile ({', '.join(SENSOR_PROFILES)})"
    )
    parser.add_argument("--out", type=Path, help="the JSON file to write")
    args = parser.parse_args(argv)
    if args.sensor is not None and args.sensor not in SENSOR_PROFILES:
        print(
            f"planner_latency: error: --sensor must be one of {list(SENSOR_PROFILES)}, "
            f"got {args.sensor!r}",
            file=sys.stderr,
        )
        return 2
    seeds = tuple(args.seeds) if args.seeds else QUICK_SEEDS if args.quick else DEFAULT_SEEDS
    scenarios = tuple(args.scenarios) if args.scenarios else DEFAULT_SCENARIOS
    started_all = time.perf_counter()
    command = "python benchmarks/planner_latency.py" + (" --quick" if args.quick else "")
    if args.seeds:
        command += " --seeds " + " ".join(str(s) for s in seeds)
    if args.scenarios:
        command += " --scenarios " + " ".join(scenarios)
    if args.sensor is not None:
        command += f" --sensor {args.sensor}"
    if args.out is not None:
        command += f" --out {args.out}"
    results: dict[str, Any] = {
        "command": command,
        "machine": _common.machine_info(),
        "source": _common.source_state(),
        "planners": list(PLANNERS),
        "baseline": BASELINE,
        "budget_p95_ms": BUDGET_P95_MS,
        "crowded_people": CROWDED_PEOPLE,
        "scenarios": {},
    }
    if args.sensor is not None:
        results["sensor"] = args.sensor
    for name in scenarios:
        results["scenarios"][name] = measure(name, seeds, args.sensor)
    results["machine"]["load_average_at_end"] = os.getloadavg()
    results["elapsed_s"] = time.perf_counter() - started_all
    for name, part in results["scenarios"].items():
        print()
        under = f", sensor {part['sensor']}" if "sensor" in part else ""
        print(f"## {name} ({part['people']} people, seeds {part['seeds']}{under})")
        print()
        print(table(part))
    if args.out is not None:
        path = args.out
    elif args.sensor is not None:
        path = RESULTS.with_name(f"{RESULTS.stem}-{args.sensor}.json")
    else:
        path = RESULTS
    _common.write_results(path, results)
    return 0


def _ms(value: float | int | None) -> str:
    return "-" if value is None else f"{value:.2f}"


def table(part: dict[str, Any]) -> str:
    """The markdown tables of one scenario's results."""
    lines = [
        f"| run | planner | decisions | p50 ms | p95 ms | p99 ms | max ms | >= "
        f"{CROWDED_PEOPLE} people: n | p50 | p95 | p99 | max | act CPU p50 ms | p95 "
        f"| questions mean | p95 | max | p95 / {BASELINE} p95 |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    rows: list[tuple[str, str, dict[str, Any], float | None]] = [
        ("closed loop", MEASURED, part["closed_loop"], None)
    ]
    base_p95 = part["replay"][BASELINE]["decision_ms"]["p95"]
    for name in PLANNERS:
        summary = part["replay"][name]
        rows.append(("replay", name, summary, ratio(summary["decision_ms"]["p95"], base_p95)))
    for run, name, summary, p95_ratio in rows:
        lat, crowd = summary["decision_ms"], summary["decision_ms_crowded"]
        cpu = summary.get("act_cpu_ms")
        cpu_text = f"{_ms(cpu['p50'])} | {_ms(cpu['p95'])}" if cpu else "- | -"
        asked = summary.get("questions")
        asked_text = (
            f"{asked['mean']:.1f} | {asked['p95']:.0f} | {asked['max']}"
            if asked and asked["n"]
            else "- | - | -"
        )
        lines.append(
            f"| {run} | {name} | {lat['n']} | {_ms(lat['p50'])} | {_ms(lat['p95'])} | "
            f"{_ms(lat['p99'])} | {_ms(lat['max'])} | {crowd['n']} | {_ms(crowd['p50'])} | "
            f"{_ms(crowd['p95'])} | {_ms(crowd['p99'])} | {_ms(crowd['max'])} | {cpu_text} | "
            f"{asked_text} | {'-' if p95_ratio is None else f'{p95_ratio:.2f}'} |"
        )
    stage = part["dt_rh_stages_ms"]
    lines += [
        "",
        f"| {MEASURED} stage, CPU time | all: p50 ms | p95 ms | mean ms | share | "
        f">= {CROWDED_PEOPLE} people: p50 ms | p95 ms | share |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    crowded = part["dt_rh_stages_ms"].get("crowded", {})
    for key in (*STAGES, "total"):
        a = stage["all"][key]
        c = crowded.get(key)
        crowd_text = (
            f"{c['p50']:.2f} | {c['p95']:.2f} | {c['share_of_mean_total']:.0%}"
            if c
            else "- | - | -"
        )
        lines.append(
            f"| {key} | {a['p50']:.2f} | {a['p95']:.2f} | {a['mean']:.2f} | "
            f"{a['share_of_mean_total']:.0%} | {crowd_text} |"
        )
    people = part["closed_loop"]["people_in_range"]
    lines += [
        "",
        f"people in range: mean {people['mean']:.1f}, max {people['max']}; replayed "
        f"{MEASURED} commands identical to the closed loop: "
        f"{part['replay_dt_rh_identical_to_closed_loop']}; p95 <= {BUDGET_P95_MS:g} ms: "
        f"closed loop {part['meets_budget']['closed_loop']}, "
        f"replay {part['meets_budget']['replay']}",
    ]
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
