"""Interference-free runs of the small scenarios with libraries of other generator seeds.

Usage::

    python benchmarks/library_seeds.py [--seeds 0 1 ... 9] [--scenarios baseline lab-1 lab-2]
                                       [--planners dt-rh dt] [--jobs 2] [--library-dir DIR]
                                       [--out FILE]

Issue 17 must show ``baseline``, ``lab-1`` and ``lab-2`` interference-free with the libraries of
9 of 10 generator seeds (0..9): the default planner must not owe its result to the one library
it was tuned on. For every generator seed the library each scenario uses is built -- the
built-in library's configuration (``interpnav.library.builtin.builtin_library_config``: the
defaults but ``delta_th``, the scenario's own: 1.5 m for ``baseline``, 1 m for the lab
scenarios) generated with that seed by ``interpnav.library.generator.build_dataset``; for
seed 0 that is the built-in library itself, read through ``scenario_dataset`` (from the cache
in ``~/.cache/interpnav``, generated into it on first use), as ``interpnav run`` reads it. Each
scenario then runs once, on its own seed, with the default planner ``dt-rh`` and, for
comparison, the paper's planner ``dt``, both built through the planner registry
(``build_planner(name, planner_context(scenario, DatasetTraining(library, scenario), seed=seed))``)
and run by ``interpnav.runner.episode.run_episode``, exactly as ``interpnav run SCENARIO
--planner NAME --dataset LIBRARY`` would. Recorded per run: interference-free, minimum
robot-human distance (m), reached goal, time to goal (s), fail-safe steps, decision latency.

The libraries of the other seeds are written to a temporary directory, removed at the end
(``--library-dir DIR``: kept there instead, and a library already there is reused). Numba,
BLAS and OpenMP run one thread each (set before numpy is imported); the generator uses
``--jobs`` worker processes.

Writes ``benchmarks/results/library_seeds.json`` (or ``--out FILE``) and prints a table.
"""

from __future__ import annotations

import _common  # before numpy: one thread per library

# isort: split
import argparse
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from interpnav import __version__
from interpnav.io import Dataset, create, load
from interpnav.library.builtin import LIBRARY_SEED, builtin_library_config
from interpnav.library.generator import build_dataset
from interpnav.planners.registry import (
    build_planner,
)
from interpnav.runner import DatasetTraining, planner_context, run_episode, scenario_dataset
from interpnav.scenarios import Scenario, load_scenario

RESULTS = Path(__file__).resolve().parent / "results" / "library_seeds.json"
DEFAULT_SEEDS = tuple(range(10))
DEFAULT_SCENARIOS = ("baseline", "lab-1", "lab-2")
#: The default planner, and the paper's for comparison.
DEFAULT_PLANNERS = ("dt-rh", "dt")
#: Issue 17: interference-free with the libraries of at least 9 of 10 seeds.
REQUIRED_SHARE = 0.9


def library(
    scenario: Scenario, seed: int, directory: Path, jobs: int
) -> tuple[Dataset, dict[str, Any]]:
    """The library ``scenario`` uses, generated with ``seed``, and how it was obtained.

    Seed 0 is the built-in library (``scenario_dataset``); another seed's is loaded from
    ``directory`` when it is there, else generated into it.
    """
    started = time.perf_counter()
    if seed == LIBRARY_SEED:
        dataset = scenario_dataset(scenario)
        source = "built-in"
    else:
        delta_th_m = scenario.delta_th_m
        path = directory / f"library-dth{delta_th_m:g}-seed{seed}"
        if path.is_dir():
            dataset = load(path, expect_delta_th_m=delta_th_m, expect_grid=scenario.grid)
            source = "reused"
        else:
            config = builtin_library_config(delta_th_m)
            samples, metadata = build_dataset(config, seed=seed, jobs=jobs, progress=False)
            dataset = create(path, samples, metadata)
            source = "generated"
    info = {
        "delta_th_m": dataset.metadata.delta_th_m,
        "seed": seed,
        "generator_seed": dataset.metadata.generator_seed,
        "source": source,
        "path": str(dataset.path),
        "samples": len(dataset),
        "interfering_share": float(np.mean(dataset.samples.interfering)),
        "seconds": time.perf_counter() - started,
    }
    return dataset, info


def run(scenario: Scenario, planner_name: str, dataset: Dataset) -> dict[str, Any]:
    """One episode of ``scenario`` on its own seed with planner ``planner_name``: its metrics."""
    seed = scenario.config.scenario.seed
    training = DatasetTraining(dataset, scenario)
    planner = build_planner(planner_name, planner_context(scenario, training, seed=seed))
    started = time.perf_counter()
    record = run_episode(scenario, planner, seed=seed, record_decisions=False)
    m = record.metrics
    return {
        "scenario": scenario.name,
        "planner": planner_name,
        "scenario_seed": seed,
        "interference_free": bool(m.interference_free),
        "interference_events": int(m.interference_events),
        "min_distance_m": float(m.min_distance_m),
        "delta_th_m": float(m.delta_th_m),
        "reached_goal": bool(m.reached_goal),
        "time_to_goal_s": m.time_to_goal_s,
        "collision_free": bool(m.collision_free),
        "failsafe_steps": int(m.failsafe_steps),
        "decisions": int(m.decisions),
        "decision_ms": m.decision_ms,
        "seconds": time.perf_counter() - started,
    }


def summarize(
    runs: list[dict[str, Any]], scenarios: tuple[str, ...], planners: tuple[str, ...]
) -> list[dict[str, Any]]:
    """Per scenario and planner: the seeds interference-free, reaching the goal, and the verdict."""
    out = []
    for scenario in scenarios:
        for planner in planners:
            chosen = [r for r in runs if r["scenario"] == scenario and r["planner"] == planner]
            free = [r["library_seed"] for r in chosen if r["interference_free"]]
            distances = [r["min_distance_m"] for r in chosen]
            out.append(
                {
                    "scenario": scenario,
                    "planner": planner,
                    "libraries": len(chosen),
                    "interference_free": len(free),
                    "interference_free_seeds": free,
                    "interfering_seeds": [
                        r["library_seed"] for r in chosen if not r["interference_free"]
                    ],
                    "reached_goal": sum(r["reached_goal"] for r in chosen),
                    "min_distance_m": min(distances) if distances else None,
                    "median_min_distance_m": float(np.median(distances)) if distances else None,
                    "meets_issue_17": bool(chosen)
                    and len(free) >= REQUIRED_SHARE * len(chosen) - 1e-9,
                }
            )
    return out


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; print the table; write the JSON."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument(
        "--seeds", type=int, nargs="+", default=list(DEFAULT_SEEDS), help="generator seeds"
    )
    parser.add_argument(
        "--scenarios", nargs="+", default=list(DEFAULT_SCENARIOS), help="scenario names"
    )
    parser.add_argument(
        "--planners", nargs="+", default=list(DEFAULT_PLANNERS), help="registry planner names"
    )
    parser.add_argument("--jobs", type=int, default=2, help="library generator processes")
    parser.add_argument(
        "--library-dir",
        type=Path,
        help="keep the generated libraries here (and reuse those already there); "
        "default: a temporary directory, removed at the end",
    )
    parser.add_argument(
        "--out", type=Path, default=RESULTS, help=f"the JSON written (default {RESULTS.name})"
    )
    args = parser.parse_args(argv)
    seeds = tuple(int(s) for s in args.seeds)
    scenarios = tuple(load_scenario(name) for name in args.scenarios)
    names = tuple(s.name for s in scenarios)
    planners = tuple(args.planners)
    started_all = time.perf_counter()
    directory = args.library_dir or Path(tempfile.mkdtemp(prefix="interpnav-library-seeds-"))
    directory.mkdir(parents=True, exist_ok=True)
    command = "python benchmarks/library_seeds.py"
    if seeds != DEFAULT_SEEDS:
        command += " --seeds " + " ".join(str(s) for s in seeds)
    if names != DEFAULT_SCENARIOS:
        command += " --scenarios " + " ".join(names)
    if planners != DEFAULT_PLANNERS:
        command += " --planners " + " ".join(planners)
    if args.library_dir is not None:
        command += f" --library-dir {args.library_dir}"
    if args.out != RESULTS:
        command += f" --out {args.out}"
    results: dict[str, Any] = {
        "command": command,
        "interpnav": __version__,
        "machine": _common.machine_info(),
        "source": _common.source_state(),
        "seeds": list(seeds),
        "scenarios": list(names),
        "planners": list(planners),
        "jobs": args.jobs,
        "required_share": REQUIRED_SHARE,
        "libraries": [],
        "runs": [],
    }
    # One library per (delta_th, seed), shared by the scenarios with that threshold.
    thresholds = sorted({s.delta_th_m for s in scenarios}, reverse=True)
    try:
        for delta_th_m in thresholds:
            group = [s for s in scenarios if s.delta_th_m == delta_th_m]
            for seed in seeds:
                dataset, info = library(group[0], seed, directory, args.jobs)
                results["libraries"].append(info)
                print(
                    f"library delta_th {delta_th_m:g} m seed {seed}: {info['samples']:,} samples "
                    f"({100 * info['interfering_share']:.1f}% interfering), {info['source']} "
                    f"in {info['seconds']:.0f} s",
                    flush=True,
                )
                for scenario in group:
                    for planner in planners:
                        row = {"library_seed": seed, **run(scenario, planner, dataset)}
                        results["runs"].append(row)
                        print(
                            f"  {scenario.name:<9} {planner:<6} interference-free "
                            f"{'yes' if row['interference_free'] else 'NO ':<3} min distance "
                            f"{row['min_distance_m']:.2f} m, goal "
                            f"{'yes' if row['reached_goal'] else 'no'}, fail-safe steps "
                            f"{row['failsafe_steps']} ({row['seconds']:.1f} s)",
                            flush=True,
                        )
                del dataset
    finally:
        if args.library_dir is None:
            shutil.rmtree(directory, ignore_errors=True)
    results["summary"] = summarize(results["runs"], names, planners)
    results["machine"]["load_average_at_end"] = os.getloadavg()
    results["elapsed_s"] = time.perf_counter() - started_all
    print()
    print(table(results))
    _common.write_results(args.out, results)
    return 0


def table(results: dict[str, Any]) -> str:
    """The markdown tables of a result dictionary: min distance per seed, then the verdicts."""
    seeds = results["seeds"]
    runs = {(r["scenario"], r["planner"], r["library_seed"]): r for r in results["runs"]}
    lines = [
        "min robot-human distance, m, per library seed (* = interference, g = goal not reached)",
        "",
        "| scenario | planner | delta_th m | " + " | ".join(f"seed {s}" for s in seeds) + " |",
        "|---|---|---:|" + "---:|" * len(seeds),
    ]
    for scenario in results["scenarios"]:
        for planner in results["planners"]:
            cells = []
            delta_th = "-"
            for seed in seeds:
                r = runs.get((scenario, planner, seed))
                if r is None:
                    cells.append("-")
                    continue
                delta_th = f"{r['delta_th_m']:g}"
                mark = ("" if r["interference_free"] else "*") + ("" if r["reached_goal"] else "g")
                cells.append(f"{r['min_distance_m']:.2f}{mark}")
            lines.append(f"| {scenario} | {planner} | {delta_th} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "| scenario | planner | interference-free | reached goal | worst min distance m | "
        f"interfering seeds | >= {REQUIRED_SHARE:.0%} free |",
        "|---|---|---:|---:|---:|---|---|",
    ]
    for s in results["summary"]:
        worst = "-" if s["min_distance_m"] is None else f"{s['min_distance_m']:.2f}"
        lines.append(
            f"| {s['scenario']} | {s['planner']} | {s['interference_free']}/{s['libraries']} | "
            f"{s['reached_goal']}/{s['libraries']} | {worst} | "
            f"{', '.join(str(x) for x in s['interfering_seeds']) or '-'} | "
            f"{'yes' if s['meets_issue_17'] else 'no'} |"
        )
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
