"""``dt`` and ``dt-rh`` on the counterfactual library and on the paper's, side by side (issue 18).

Usage::

    python benchmarks/counterfactual_closed_loop.py --counterfactual DIR [--paper DIR]
        [--planners dt dt-rh] [--scenarios crowd crowd-sparse] [--trials 50] [--seed 0]
        [--jobs 2] [--out DIR]

For every scenario and library it runs ``interpnav bench SCENARIO --planners dt,dt-rh
--dataset DIR`` (trial ``i`` with seed ``seed + i``, so both libraries face the same crowds).
With a counterfactual library ``dt`` asks command queries (real geometry and command, no ghost
query) and ``dt-rh`` asks its trees about the real robot under each candidate, retreats by the
clearance check alone (:func:`interpnav.experiments.run.for_library`). Each run's bench outputs
go to ``OUT/<scenario>-<library>/`` and the side-by-side figures -- interference-free rate and
correction validity, each with its 95% Wilson interval, the number of corrections, collisions,
success -- to ``OUT/summary.json`` and ``OUT/table.md``. ``OUT`` defaults to
``benchmarks/results/counterfactual-closed-loop/``; give another for trial runs, so that the
committed tables are not overwritten.
"""

from __future__ import annotations

import _common  # before numpy: one thread per library

# isort: split
import argparse
import time
from pathlib import Path
from typing import Any

from interpnav.experiments.bench import BenchSpec, run_benchmark, write_benchmark
from interpnav.experiments.run import builtin_library
from interpnav.experiments.stats import PlannerSummary
from interpnav.io import read_metadata

DEFAULT_OUT = _common.RESULTS_DIR / "counterfactual-closed-loop"
LIBRARIES = ("paper", "counterfactual")


def _interval(rate: float | None, low: float | None, high: float | None) -> str:
    if rate is None or low is None or high is None:
        return "n/a"
    return f"{rate:.2f} [{low:.2f}, {high:.2f}]"


def row(scenario: str, library: str, summary: PlannerSummary) -> dict[str, Any]:
    """The side-by-side figures of one planner on one scenario and library."""
    return {
        "scenario": scenario,
        "library": library,
        "planner": summary.planner,
        "trials": summary.trials,
        "failed_trials": summary.failed_trials,
        "interference_free_rate": summary.interference_free_rate,
        "interference_free_rate_ci95": [
            summary.interference_free_rate_ci95_low,
            summary.interference_free_rate_ci95_high,
        ],
        "correction_validity": summary.correction_validity,
        "correction_validity_ci95": [
            summary.correction_validity_ci95_low,
            summary.correction_validity_ci95_high,
        ],
        "applied_corrections": summary.applied_corrections,
        "valid_corrections": summary.valid_corrections,
        "collisions": summary.collisions,
        "success_rate": summary.success_rate,
        "mean_min_distance_m": summary.mean_min_distance_m,
        "text": (
            f"| {scenario} | {summary.planner} | {library} | {summary.trials} | "
            + _interval(
                summary.interference_free_rate,
                summary.interference_free_rate_ci95_low,
                summary.interference_free_rate_ci95_high,
            )
            + " | "
            + _interval(
                summary.correction_validity,
                summary.correction_validity_ci95_low,
                summary.correction_validity_ci95_high,
            )
            + f" | {summary.applied_corrections} | {summary.collisions} | "
            + ("n/a" if summary.success_rate is None else f"{summary.success_rate:.2f}")
            + " |"
        ),
    }


HEADER = (
    "| scenario | planner | library | trials | interference-free (95% CI) | "
    "correction validity (95% CI) | corrections | collisions | success |\n"
    "|---|---|---|---|---|---|---|---|---|"
)


def main() -> None:
    """Run both planners on both libraries on every scenario; write and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--counterfactual", required=True, help="counterfactual library")
    parser.add_argument("--paper", help="paper library (default: the built-in one)")
    parser.add_argument("--planners", nargs="+", default=["dt", "dt-rh"])
    parser.add_argument("--scenarios", nargs="+", default=["crowd", "crowd-sparse"])
    parser.add_argument("--trials", type=int, default=50)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    args = parser.parse_args()
    started = time.perf_counter()
    machine = _common.machine_info()
    paper = args.paper or str(builtin_library(1.5).path)
    libraries = {"paper": paper, "counterfactual": str(Path(args.counterfactual).resolve())}
    for label, dataset in libraries.items():
        kind = read_metadata(dataset).library_kind
        if kind != label:
            raise SystemExit(f"{dataset} is a {kind} library, not a {label} one")
    rows: list[dict[str, Any]] = []
    runs: dict[str, Any] = {}
    for scenario in args.scenarios:
        for label in LIBRARIES:
            spec = BenchSpec(
                scenario=scenario,
                trials=args.trials,
                seed=args.seed,
                planners=tuple(args.planners),
                dataset=libraries[label],
            )
            result = run_benchmark(spec, jobs=args.jobs, progress=False)
            out = write_benchmark(result, args.out / f"{scenario}-{label}", figures=False)
            runs[f"{scenario}/{label}"] = {"out": str(out), "wall_s": result.wall_s}
            rows.extend(row(scenario, label, s) for s in result.summaries)
            print(f"{scenario} on the {label} library: {out / 'table.md'}", flush=True)
    # Side by side: per scenario and planner, the paper library's row, then the other's.
    order = {name: k for k, name in enumerate(args.planners)}
    rows.sort(
        key=lambda r: (
            args.scenarios.index(r["scenario"]),
            order[r["planner"]],
            LIBRARIES.index(r["library"]),
        )
    )
    table = HEADER + "\n" + "\n".join(r.pop("text") for r in rows) + "\n"
    command = (
        f"python benchmarks/counterfactual_closed_loop.py --counterfactual {args.counterfactual}"
        f" --planners {' '.join(args.planners)} --scenarios {' '.join(args.scenarios)}"
        f" --trials {args.trials} --seed {args.seed} --jobs {args.jobs}"
    )
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "table.md").write_text(
        f"`{command}` (seeds {args.seed}..{args.seed + args.trials - 1}; paper library "
        f"{paper}, counterfactual library {libraries['counterfactual']}).\n\n" + table
    )
    print(table)
    _common.write_results(
        args.out / "summary.json",
        {
            "command": command,
            "machine": machine,
            "libraries": libraries,
            "rows": rows,
            "runs": runs,
            "elapsed_s": time.perf_counter() - started,
        },
    )


if __name__ == "__main__":
    main()
