"""``dt`` on the counterfactual library against ``dt`` on the paper's (issue 18, closed loop).

Usage::

    python benchmarks/counterfactual_closed_loop.py --counterfactual DIR [--paper DIR]
        [--scenarios crowd crowd-sparse] [--trials 50] [--jobs 2]

Runs the benchmark of ``interpnav bench SCENARIO --planners dt --dataset DIR`` once per
library (``dt`` asks a counterfactual library command queries: real geometry and command, no
ghost query; :func:`interpnav.experiments.run.for_library`). Writes each run's bench outputs
under ``benchmarks/results/counterfactual-closed-loop/<scenario>-<library>/`` and a summary
``benchmarks/results/counterfactual_closed_loop.json``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from interpnav.experiments.bench import (
    BenchSpec,
    run_benchmark,
    write_benchmark,
)
from interpnav.experiments.run import builtin_library
from interpnav.io import read_metadata

RESULTS = Path(__file__).resolve().parent / "results"


def _kind(dataset: str) -> str:
    return read_metadata(dataset).library_kind


def main() -> None:
    """Run both libraries on every scenario and print the interference-free shares."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--counterfactual", required=True)
    parser.add_argument("--paper")
    parser.add_argument("--scenarios", nargs="+", default=["crowd", "crowd-sparse"])
    parser.add_argument("--trials", type=int, default=50)
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args()
    paper = args.paper or str(builtin_library(1.5).path)
    libraries = {"paper": paper, "counterfactual": str(Path(args.counterfactual).resolve())}
    summary: dict[str, object] = {}
    for scenario in args.scenarios:
        for label, dataset in libraries.items():
            if _kind(dataset) != label:
                raise SystemExit(f"{dataset} is a {_kind(dataset)} library, not {label}")
            spec = BenchSpec(
                scenario=scenario, trials=args.trials, planners=("dt",), dataset=dataset
            )
            result = run_benchmark(spec, jobs=args.jobs, progress=False)
            out = RESULTS / "counterfactual-closed-loop" / f"{scenario}-{label}"
            write_benchmark(result, out, figures=False)
            table = json.loads((out / "summary.json").read_text())
            summary[f"{scenario}/{label}"] = table
            print(f"{scenario} dt on the {label} library: see {out / 'table.md'}")
            print((out / "table.md").read_text())
    (RESULTS / "counterfactual_closed_loop.json").write_text(json.dumps(summary, indent=2) + "\n")


if __name__ == "__main__":
    main()
