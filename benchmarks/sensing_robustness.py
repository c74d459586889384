"""Interference and contacts on ``crowd`` as the robot's sensing worsens (issue 32, item 5).

Usage::

    python benchmarks/sensing_robustness.py [--trials 50] [--seed 0] [--jobs N]
        [--planners dt-rh,cv-mpc,orca] [--sigmas 0,0.05,0.1,0.2,0.4]
        [--probabilities 1.0,0.9,0.7,0.5] [--scenario crowd] [--base-sensor lidar]
        [--dataset PATH] [--out DIR] [--quick] [--no-figure]

Every point of the sweep is the ``lidar`` profile of :func:`interpnav.config.sensor_profile`
with one quantity changed:

* the position noise ``noise_sigma_m`` (``--sigmas``; the detection stays lidar's 0.95 falling
  to 0.7 at 10 m), or
* the detection probability (``--probabilities``): ``detection_probability = p`` at every range
  (``detection_probability_far`` set to None, so that the falloff does not mix a second
  probability into the point; the noise stays lidar's 0.05 m).

Field of view, range, occlusion, false positives, latency and the tracker stay lidar's. Each
point runs every planner on the seeds ``seed .. seed + trials - 1`` (all planners and points
face the same crowds) through the bench harness (:class:`interpnav.bench.TrialTask` with the
point's :class:`~interpnav.config.SensorConfig`, :func:`interpnav.bench.run_trial`), all the
points' trials in one pool of ``--jobs`` worker processes. Reported per point and planner:
trials, interference-free count, rate and Wilson 95% interval
(:func:`interpnav.bench.stats.wilson_interval`), contact events, contact events that began
while the robot moved faster than ``MOVING_SPEED_MPS`` (0.05 m/s; the passive-safety
criterion of the issue: a robot at rest when a contact begins did not drive into it), and the
success count and rate; and every trial's outcome, so that points can be paired seed by seed.

Writes ``benchmarks/results/sensing-robustness/sensing_robustness.json``, the two-panel
figure ``sensing_robustness.png`` (interference-free rate and contacts against sigma and
against p) and ``README.md`` (the caption, the table and how to rerun) in that folder
(``--out DIR`` elsewhere; ``--quick``: 2 trials of one point per sweep, into
``benchmarks/results/sensing-robustness-quick/`` unless ``--out`` is given).
"""

from __future__ import annotations

import _common  # before numpy: one thread per library

# isort: split
import argparse
import math
import os
import sys
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from interpnav.bench import BenchError, TrialTask, parse_planners, run_trial
from interpnav.bench.stats import TrialOutcome, wilson_interval
from interpnav.config import SENSOR_PROFILES, ConfigError, SensorConfig, sensor_profile
from interpnav.metrics import MOVING_SPEED_MPS
from interpnav.planners.registry import planner_entry
from interpnav.scenarios.ethucy import resolve_scenario
from interpnav.types import InterpnavError

SCRIPT = "sensing_robustness"
RESULTS = Path(__file__).resolve().parent / "results" / "sensing-robustness"
QUICK_RESULTS = Path(__file__).resolve().parent / "results" / "sensing-robustness-quick"
JSON_NAME = "sensing_robustness.json"
FIGURE_NAME = "sensing_robustness.png"
#: The issue's sweep values.
DEFAULT_SIGMAS_M = (0.0, 0.05, 0.1, 0.2, 0.4)
DEFAULT_PROBABILITIES = (1.0, 0.9, 0.7, 0.5)
DEFAULT_PLANNERS = ("dt-rh", "cv-mpc", "orca")
DEFAULT_TRIALS = 50
#: ``--quick``: one point of each sweep, two trials.
QUICK_SIGMAS_M = (0.0,)
QUICK_PROBABILITIES = (0.5,)
QUICK_TRIALS = 2
#: The two sweeps: their key in the JSON, and the axis label of their panel.
SWEEP_LABELS = {
    "noise_sigma_m": "position noise sigma (m)",
    "detection_probability": "detection probability p",
}


class UsageError(Exception):
    """Bad command-line input: one line, exit 2."""


# ------------------------------------------------------------------------------ points


@dataclass(frozen=True)
class Point:
    """One point of a sweep: the base profile with one quantity changed.

    Parameters
    ----------
    sweep : {"noise_sigma_m", "detection_probability"}
        Which quantity the point changes.
    value : float
        Its value (m for the noise, a probability for the detection).
    overrides : dict
        The :class:`~interpnav.config.SensorConfig` fields changed from the base profile.
    sensor : SensorConfig
        The resulting sensor.
    """

    sweep: str
    value: float
    overrides: dict[str, Any]
    sensor: SensorConfig


def make_point(base: str, sweep: str, value: float) -> Point:
    """The point of ``sweep`` at ``value`` over the profile ``base``.

    Raises
    ------
    UsageError
        For an unknown sweep or a value the sensor refuses (named with its option).
    """
    if sweep == "noise_sigma_m":
        overrides: dict[str, Any] = {"noise_sigma_m": value}
        option = "--sigmas"
    elif sweep == "detection_probability":
        # One probability at every range: the base's falloff would mix in a second one.
        overrides = {"detection_probability": value, "detection_probability_far": None}
        option = "--probabilities"
    else:
        raise UsageError(f"unknown sweep {sweep!r} (known: {', '.join(SWEEP_LABELS)})")
    try:
        sensor = sensor_profile(base, **overrides)
    except ConfigError as error:
        raise UsageError(f"{option}: {value:g}: {error}") from None
    return Point(sweep=sweep, value=value, overrides=overrides, sensor=sensor)


def sweep_points(
    base: str, sigmas_m: Sequence[float], probabilities: Sequence[float]
) -> list[Point]:
    """The noise points, then the detection points, in the order given."""
    return [make_point(base, "noise_sigma_m", s) for s in sigmas_m] + [
        make_point(base, "detection_probability", p) for p in probabilities
    ]


@dataclass(frozen=True)
class PointTrial:
    """One trial of one point: the harness's outcome and the contacts while moving.

    Parameters
    ----------
    point : int
        Index of the point in the sweep.
    outcome : TrialOutcome
        What :func:`interpnav.bench.run_trial` gave.
    contacts_while_moving : int or None
        Contact events that began while the robot moved faster than
        :data:`interpnav.metrics.MOVING_SPEED_MPS` (the trial's
        ``collisions_while_moving``); None for a failed trial.
    """

    point: int
    outcome: TrialOutcome
    contacts_while_moving: int | None


def run_point_trial(point: int, task: TrialTask) -> PointTrial:
    """Run one trial through the harness."""
    outcome = run_trial(task)
    return PointTrial(
        point=point, outcome=outcome, contacts_while_moving=outcome.collisions_while_moving
    )


def run_trials(work: list[tuple[int, TrialTask]], n_jobs: int) -> Iterator[PointTrial]:
    """Every ``(point, task)`` through :func:`run_point_trial`, in order; ``n_jobs`` processes."""
    if n_jobs == 1:
        yield from (run_point_trial(point, task) for point, task in work)
        return
    from joblib import Parallel, delayed

    parallel = Parallel(n_jobs=n_jobs, return_as="generator", batch_size=1)
    yield from parallel(delayed(run_point_trial)(point, task) for point, task in work)


# ------------------------------------------------------------------------------ summaries


def trial_entry(trial: PointTrial) -> dict[str, Any]:
    """One trial's outcome as JSON (no timings: the same seed gives the same entry)."""
    o = trial.outcome
    if o.status != "ok":
        return {"seed": o.seed, "status": o.status, "error": o.error}
    return {
        "seed": o.seed,
        "status": o.status,
        "interference_free": o.interference_free,
        "interference_events": o.interference_events,
        "contacts": o.collisions,
        "contacts_while_moving": trial.contacts_while_moving,
        "success": o.success,
        "min_distance_m": o.min_distance_m if math.isfinite(o.min_distance_m or 0.0) else None,
        "time_to_goal_s": o.time_to_goal_s,
    }


def point_entry(point: Point, planner: str, trials: Sequence[PointTrial]) -> dict[str, Any]:
    """The figures of one planner at one point."""
    ok = [t for t in trials if t.outcome.status == "ok"]
    n = len(ok)
    free = sum(1 for t in ok if t.outcome.interference_free)
    success = sum(1 for t in ok if t.outcome.success)
    low, high = wilson_interval(free, n) if n else (None, None)
    return {
        "sweep": point.sweep,
        "value": point.value,
        "sensor_overrides": dict(point.overrides),
        "planner": planner,
        "trials": len(trials),
        "failed": len(trials) - n,
        "errors": sorted({t.outcome.error for t in trials if t.outcome.status != "ok"}),
        "interference_free": free,
        "interference_free_rate": free / n if n else None,
        "interference_free_ci95": [low, high],
        "contacts": sum(int(t.outcome.collisions or 0) for t in ok),
        "contacts_while_moving": sum(int(t.contacts_while_moving or 0) for t in ok),
        "trials_with_contact": sum(1 for t in ok if t.outcome.collisions),
        "success": success,
        "success_rate": success / n if n else None,
        "per_trial": [trial_entry(t) for t in trials],
    }


# ------------------------------------------------------------------------------ outputs


def _or_nan(value: float | None) -> float:
    return math.nan if value is None else float(value)


def plot(results: dict[str, Any], path: Path) -> None:
    """Two panels, against sigma and against p: the rate with its interval, contacts dashed.

    Both x axes run from the better sensor on the left to the worse on the right (the p axis
    is reversed); the planners are set a little apart along x so that their intervals can be
    told apart, and the contacts share one scale in both panels.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    planners = results["planners"]
    colours = {name: f"C{i}" for i, name in enumerate(planners)}
    most_contacts = max((p["contacts"] for p in results["points"]), default=0)
    figure, axes = plt.subplots(1, 2, figsize=(11.0, 4.4), constrained_layout=True)
    legend: tuple[list[Any], list[str]] = ([], [])
    for ax, (sweep, label) in zip(axes, SWEEP_LABELS.items(), strict=True):
        contacts_ax = ax.twinx()
        rows = [p for p in results["points"] if p["sweep"] == sweep]
        values = [p["value"] for p in rows]
        span = (max(values) - min(values)) if len(set(values)) > 1 else 1.0
        for k, name in enumerate(planners):
            mine = sorted((p for p in rows if p["planner"] == name), key=lambda p: p["value"])
            if not mine:
                continue
            x = np.array([p["value"] for p in mine]) + (k - (len(planners) - 1) / 2) * 0.012 * span
            rate = np.array([_or_nan(p["interference_free_rate"]) for p in mine])
            low = np.array([_or_nan(p["interference_free_ci95"][0]) for p in mine])
            high = np.array([_or_nan(p["interference_free_ci95"][1]) for p in mine])
            line = ax.errorbar(
                x, rate, yerr=[rate - low, high - rate], color=colours[name], marker="o", capsize=3
            )
            (dashed,) = contacts_ax.plot(
                x,
                [p["contacts"] for p in mine],
                color=colours[name],
                linestyle="--",
                marker="s",
                markerfacecolor="none",
                alpha=0.8,
            )
            if len(legend[1]) < 2 * len(planners):
                legend[0].extend([line, dashed])
                legend[1].extend([f"{name}: interference-free", f"{name}: contacts"])
        if sweep == "detection_probability":
            ax.invert_xaxis()  # worse to the right, as sigma
        ax.set_xlabel(label)
        ax.set_ylabel("interference-free rate (95% Wilson interval)")
        ax.set_ylim(0.0, 1.02)
        contacts_ax.set_ylabel(f"contact events over {results['trials']} trials (dashed)")
        contacts_ax.set_ylim(0.0, 1.1 * max(most_contacts, 2))
        contacts_ax.yaxis.get_major_locator().set_params(integer=True)
        ax.grid(alpha=0.3)
        ax.axvline(results["base_sensor_config"][sweep], color="0.5", linestyle=":")
        ax.set_title(
            f"{results['scenario']}: {results['base_sensor']}, {label.split(' (')[0]} changed "
            f"(dotted: {results['base_sensor']}'s own)",
            fontsize=9,
        )
    if legend[0]:
        axes[0].legend(*legend, fontsize=7, loc="lower left", ncols=2)
    figure.savefig(path, dpi=130)
    plt.close(figure)


def _rate(entry: dict[str, Any]) -> str:
    if entry["interference_free_rate"] is None:
        return "n/a"
    low, high = entry["interference_free_ci95"]
    return (
        f"{entry['interference_free']}/{entry['trials'] - entry['failed']} = "
        f"{entry['interference_free_rate']:.2f} [{low:.2f}, {high:.2f}]"
    )


def readme(results: dict[str, Any], command: str) -> str:
    """The folder's README: the caption, the table and how to rerun."""
    base = results["base_sensor"]
    config = results["base_sensor_config"]
    low, high = results["seeds"]
    planners = ", ".join(f"`{p}`" for p in results["planners"])
    lines = [
        f"# Sensing robustness on `{results['scenario']}` (issue 32, item 5)",
        "",
        f"![interference-free rate and contacts against noise and detection]({FIGURE_NAME})",
        "",
        f"**Figure.** Interference-free rate (solid, 95% Wilson intervals) and contact events "
        f"(dashed, right axis) of {planners} on `{results['scenario']}`, {results['trials']} "
        f"trials a point (seeds {low}..{high}, the same crowds for every planner and point), "
        f"against the position noise sigma (left; detection as `{base}`'s) and against the "
        f"detection probability p, the same at every range (right; noise as `{base}`'s "
        f"{config['noise_sigma_m']:g} m). Every point is the `{base}` profile of "
        "`interpnav.config.sensor_profile` with that one quantity changed: field of view "
        f"({config['fov_deg']:g} deg), range ({config['min_range_m']:g}-{config['max_range_m']:g}"
        f" m), occlusion, false positives ({config['false_positives_per_s']:g}/s), latency "
        f"({config['latency_s']:g} s) and the tracker stay `{base}`'s. The dotted line of each "
        f"panel marks `{base}`'s own value (the point sigma = {config['noise_sigma_m']:g} m is "
        f"the `{base}` profile itself). This sweep is a figure of its own: the other "
        f"`{base}` figures (the tables of item 5, `interpnav bench --sensor {base}`) are "
        f"unchanged and run the `{base}` profile itself.",
        "",
        f"A contact is a centre distance below the two radii; *while moving*: the contact began "
        f"while the robot was faster than {results['moving_speed_mps']:g} m/s.",
        "",
        "| sweep | value | planner | interference-free [95% CI] | contacts | contacts while "
        "moving | success |",
        "|---|---:|---|---|---:|---:|---:|",
    ]
    for entry in results["points"]:
        failed = f" ({entry['failed']} failed)" if entry["failed"] else ""
        success = "n/a" if entry["success_rate"] is None else f"{entry['success_rate']:.2f}"
        lines.append(
            f"| {entry['sweep']} | {entry['value']:g} | {entry['planner']}{failed} | "
            f"{_rate(entry)} | {entry['contacts']} | {entry['contacts_while_moving']} | "
            f"{success} |"
        )
    lines += [
        "",
        "## Rerun",
        "",
        "This folder was written by",
        "",
        f"    {command}",
        "",
        f"in {results['elapsed_s']:.0f} s ({results['jobs']} worker process(es)). The full "
        "sweep (9 points x 3 planners x 50 trials = 1350 trials; a trial takes about a second):",
        "",
        "    PYTHONPATH=src python benchmarks/sensing_robustness.py --jobs 2",
        "",
        "The values, planners and trials are options (`--sigmas 0,0.1`, `--probabilities 0.7`, "
        "`--planners dt-rh,orca`, `--trials 10`, `--seed 100`); `--quick` runs 2 trials of one "
        "point per sweep into `benchmarks/results/sensing-robustness-quick/`. The same seeds "
        "give the same counts, whatever `--jobs`. `sensing_robustness.json` holds every point "
        "(its sensor overrides, planner, counts, rates and interval) and every trial's outcome, "
        "so that two points or planners can be paired seed by seed.",
        "",
    ]
    return "\n".join(lines)


def sensor_json(config: SensorConfig) -> dict[str, Any]:
    """A sensor's fields as JSON values (tuples as lists, an infinite range as None)."""
    import dataclasses

    out: dict[str, Any] = {}
    for f in dataclasses.fields(config):
        value = getattr(config, f.name)
        if dataclasses.is_dataclass(value) and not isinstance(value, type):
            value = dataclasses.asdict(value)
        elif isinstance(value, tuple):
            value = list(value)
        elif isinstance(value, float) and not math.isfinite(value):
            value = None
        out[f.name] = value
    return out


# ------------------------------------------------------------------------------ main


def _floats(text: str, option: str) -> tuple[float, ...]:
    values = []
    for part in (p.strip() for p in text.split(",")):
        if not part:
            continue
        try:
            value = float(part)
        except ValueError:
            raise UsageError(f"{option}: {part!r} is not a number") from None
        if not math.isfinite(value):
            raise UsageError(f"{option}: {part!r} is not a finite number")
        if value in values:
            raise UsageError(f"{option}: {part} is listed twice")
        values.append(value)
    return tuple(values)


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    """The command line (values checked in :func:`run`)."""
    parser = argparse.ArgumentParser(description=(__doc__ or "").split("\n\n")[0])
    parser.add_argument("--scenario", default="crowd", help="scenario name or TOML path")
    parser.add_argument("--base-sensor", default="lidar", help="profile the points start from")
    parser.add_argument(
        "--planners", help=f"comma-separated (default {','.join(DEFAULT_PLANNERS)})"
    )
    parser.add_argument("--sigmas", help="noise sigmas, m, comma-separated ('' skips the sweep)")
    parser.add_argument("--probabilities", help="detection probabilities ('' skips the sweep)")
    parser.add_argument("--trials", type=int, help=f"trials a point (default {DEFAULT_TRIALS})")
    parser.add_argument("--seed", type=int, default=0, help="trial i uses seed SEED + i")
    parser.add_argument("--jobs", type=int, default=1, help="worker processes")
    parser.add_argument("--dataset", help="dataset directory (default: the built-in library)")
    parser.add_argument("--out", type=Path, help="output folder")
    parser.add_argument("--quick", action="store_true", help="2 trials, one point per sweep")
    parser.add_argument("--no-figure", action="store_true", help="skip the PNG")
    return parser.parse_args(argv)


def run(args: argparse.Namespace, command: str) -> dict[str, Any]:
    """Run the sweep of ``args``; write and return the results.

    Raises
    ------
    UsageError, BenchError, InterpnavError
        Bad input (one line, naming the option or file).
    """
    started = time.perf_counter()
    trials = (
        args.trials if args.trials is not None else QUICK_TRIALS if args.quick else DEFAULT_TRIALS
    )
    if trials < 1:
        raise UsageError(f"--trials must be a positive integer, got {trials}")
    if args.seed < 0:
        raise UsageError(f"--seed must be non-negative, got {args.seed}")
    if args.jobs < 1:
        raise UsageError(f"--jobs must be a positive integer, got {args.jobs}")
    if args.base_sensor not in SENSOR_PROFILES:
        raise UsageError(
            f"--base-sensor must be one of {list(SENSOR_PROFILES)}, got {args.base_sensor!r}"
        )
    planners = parse_planners(args.planners) if args.planners is not None else DEFAULT_PLANNERS
    sigmas = (
        _floats(args.sigmas, "--sigmas")
        if args.sigmas is not None
        else QUICK_SIGMAS_M
        if args.quick
        else DEFAULT_SIGMAS_M
    )
    probabilities = (
        _floats(args.probabilities, "--probabilities")
        if args.probabilities is not None
        else QUICK_PROBABILITIES
        if args.quick
        else DEFAULT_PROBABILITIES
    )
    points = sweep_points(args.base_sensor, sigmas, probabilities)
    if not points:
        raise UsageError("--sigmas and --probabilities are both empty: no point to run")
    out = args.out if args.out is not None else QUICK_RESULTS if args.quick else RESULTS
    scenario = resolve_scenario(args.scenario)
    entries = [planner_entry(name) for name in planners]
    for entry in entries:
        entry.check_available()
    dataset = ""
    if any(entry.needs_dataset for entry in entries):
        from interpnav.runner.episode import scenario_dataset

        built = scenario_dataset(scenario, args.dataset, on_rebuild=lambda why: print(why))
        dataset = os.fspath(Path(built.path).resolve())

    work = [
        (
            k,
            TrialTask(
                scenario=args.scenario,
                planner=name,
                trial=i,
                seed=args.seed + i,
                dataset=dataset,
                sensor=point.sensor,
            ),
        )
        for k, point in enumerate(points)
        for name in planners
        for i in range(trials)
    ]
    done: dict[tuple[int, str], list[PointTrial]] = {
        (k, name): [] for k in range(len(points)) for name in planners
    }
    per_point = len(planners) * trials
    finished = 0
    for trial in run_trials(work, args.jobs):
        done[(trial.point, trial.outcome.planner)].append(trial)
        finished += 1
        if finished % per_point == 0:
            point = points[trial.point]
            figures = []
            for name in planners:
                mine = done[(trial.point, name)]
                clear = sum(bool(t.outcome.interference_free) for t in mine)
                contacts = sum(int(t.outcome.collisions or 0) for t in mine)
                figures.append(f"{name} {clear}/{trials} clear, {contacts} contacts")
            print(f"{point.sweep} = {point.value:g}: {'; '.join(figures)}", flush=True)

    failed = [t.outcome for trials_ in done.values() for t in trials_ if t.outcome.status != "ok"]
    if failed:
        print(
            f"{SCRIPT}: warning: {len(failed)} trial(s) failed, e.g. {failed[0].planner} seed "
            f"{failed[0].seed}: {failed[0].error} (counted in 'failed', left out of the rates)",
            file=sys.stderr,
        )
    results: dict[str, Any] = {
        "command": command,
        "machine": _common.machine_info(),
        "source": _common.source_state(),
        "scenario": scenario.name,
        "scenario_source": args.scenario,
        "base_sensor": args.base_sensor,
        "base_sensor_config": sensor_json(sensor_profile(args.base_sensor)),
        "trials": trials,
        "seed": args.seed,
        "seeds": [args.seed, args.seed + trials - 1],
        "planners": list(planners),
        "sweeps": {"noise_sigma_m": list(sigmas), "detection_probability": list(probabilities)},
        "moving_speed_mps": MOVING_SPEED_MPS,
        "dataset": dataset,
        "jobs": args.jobs,
        "points": [
            point_entry(point, name, sorted(done[(k, name)], key=lambda t: t.outcome.trial))
            for k, point in enumerate(points)
            for name in planners
        ],
    }
    results["machine"]["load_average_at_end"] = os.getloadavg()
    results["elapsed_s"] = time.perf_counter() - started
    _common.write_results(out / JSON_NAME, results)
    if not args.no_figure:
        plot(results, out / FIGURE_NAME)
    (out / "README.md").write_text(readme(results, command))
    return results


def main(argv: Sequence[str] | None = None) -> int:
    """Run the sweep; 2 with one line on standard error for bad input."""
    given = list(sys.argv[1:] if argv is None else argv)
    args = parse_args(given)
    command = " ".join(["python benchmarks/sensing_robustness.py", *given])
    try:
        run(args, command)
    except (UsageError, BenchError, InterpnavError) as error:
        print(f"{SCRIPT}: error: {' '.join(str(error).split())}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
