"""``dt`` on the counterfactual library against ``dt`` on the paper's (issue 18, closed loop).

Usage::

    python benchmarks/counterfactual_closed_loop.py --counterfactual DIR [--paper DIR]
        [--scenarios crowd crowd-sparse] [--trials 50] [--jobs 2]

Runs the benchmark of ``interpnav bench SCENARIO --planners dt`` once per library. Until the
planner registry passes the dataset's kind to ``dt`` itself, the ``dt`` of the counterfactual
library is made here: the registry's planner, rebuilt with ``library_kind="counterfactual"``
(real geometry and command queries, no ghost query). Writes each run's bench outputs under
``benchmarks/results/counterfactual-closed-loop/<scenario>-<library>/`` and a summary
``benchmarks/results/counterfactual_closed_loop.json``.
"""

from __future__ import annotations

import argparse
import functools
import importlib
import json
import os
import sys
from pathlib import Path

from interpnav.experiments.bench import (
    BenchSpec,
    TrainingData,
    make_planner,
    run_benchmark,
    write_benchmark,
)
from interpnav.experiments.run import builtin_library
from interpnav.planners.base import Planner
from interpnav.planners.monitored import MonitoredPlanner
from interpnav.scenarios import Scenario

RESULTS = Path(__file__).resolve().parent / "results"


@functools.lru_cache(maxsize=4)
def _kind(dataset: str) -> str:
    manifest = json.loads((Path(dataset) / "manifest.json").read_text())
    return str(manifest["metadata"].get("library_kind", "paper"))


def kind_aware_planner(name: str, scenario: Scenario, data: TrainingData, seed: int) -> Planner:
    """The registry's planner; ``dt`` told the kind of its library."""
    planner = make_planner(name, scenario, data, seed)
    if name != "dt" or _kind(data.dataset) == "paper":
        return planner
    assert isinstance(planner, MonitoredPlanner)
    return MonitoredPlanner(
        planner.samples,
        planner.grid,
        planner_config=planner.config,
        monitor_config=planner.monitor_config,
        delta_th_m=planner.delta_th_m,
        sensing_range_m=planner.sensing_range_m,
        robot_model=planner.robot_model,
        learning=planner.learning,
        label_horizon_s=planner.label_horizon_s,
        library_kind="counterfactual",
    )


def main() -> None:
    """Run both libraries on every scenario and print the interference-free shares."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--counterfactual", required=True)
    parser.add_argument("--paper")
    parser.add_argument("--scenarios", nargs="+", default=["crowd", "crowd-sparse"])
    parser.add_argument("--trials", type=int, default=50)
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args()
    # The workers unpickle the factory by module name: make this file importable as one.
    here = str(Path(__file__).resolve().parent)
    os.environ["PYTHONPATH"] = os.pathsep.join(
        p for p in (here, os.environ.get("PYTHONPATH", "")) if p
    )
    sys.path.insert(0, here)
    factory = importlib.import_module("counterfactual_closed_loop").kind_aware_planner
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
            result = run_benchmark(spec, jobs=args.jobs, factory=factory, progress=False)
            out = RESULTS / "counterfactual-closed-loop" / f"{scenario}-{label}"
            write_benchmark(result, out, figures=False)
            table = json.loads((out / "summary.json").read_text())
            summary[f"{scenario}/{label}"] = table
            print(f"{scenario} dt on the {label} library: see {out / 'table.md'}")
            print((out / "table.md").read_text())
    (RESULTS / "counterfactual_closed_loop.json").write_text(json.dumps(summary, indent=2) + "\n")


if __name__ == "__main__":
    main()
