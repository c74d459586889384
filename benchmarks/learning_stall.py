"""Learning at run time without stalls: index rebuilds in a thread against rebuilds in line.

Usage::

    python benchmarks/learning_stall.py [--quick]

A monitor that learns at run time grows its dataset, and the compiled index is rebuilt when
its buffer of added samples outgrows 1% of the tree: ~0.3 s at the default library's size,
~1-2 s at 1M samples. Done in line, that time lands inside one control step. For the default
library (and 1M samples without ``--quick``) this replays the 10-person crowd observations of
``benchmarks/decision_latency.py`` in time order; before every decision it adds a batch of
samples (resampled from the library, sized so that the run crosses about five rebuilds) and
times ``add_samples`` + ``decide`` together. Once with the rebuilds in a thread (the monitor's
default: the kernels release the GIL, so on this 2-core machine the rebuild runs on the other
core), once in line, in the same run; the decisions of the two must be identical. Both
corrections: a what-if monitor also copies its dataset into the rebuilt index's walk order,
in a thread too (in line for the yardstick, before the decision).

Writes ``benchmarks/results/learning_stall.json`` and prints a table.
"""

from __future__ import annotations

import os

for _variable in (
    "OMP_NUM_THREADS",
    "OPENBLAS_NUM_THREADS",
    "MKL_NUM_THREADS",
    "NUMBA_NUM_THREADS",
):
    os.environ[_variable] = "1"

import argparse  # noqa: E402
import gc  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402

from decision_latency import Snapshot, comparable, observations, percentiles, resampled  # noqa: E402
from interpnav.experiments.run import builtin_library  # noqa: E402
from interpnav.monitor import InterferenceMonitor  # noqa: E402
from interpnav.types import SampleBatch  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results" / "learning_stall.json"
#: Rebuilds the added samples should cross in one replay (the buffer limit is 1% of the tree).
TARGET_REBUILDS = 5
HUMANS = 10


def replay(
    monitor: InterferenceMonitor,
    snapshots: list[Snapshot],
    batches: list[SampleBatch],
    *,
    in_line: bool,
) -> tuple[list[str], list[float], int]:
    """Add a batch, then decide, at every snapshot; wall time of each pair (ms), the
    decisions' JSON (without timings) and the rebuilds the index went through. ``in_line``:
    a what-if monitor's walk-order copies are made before the decision, not in a thread."""
    decisions = []
    latencies = []
    ordered = monitor._ordered_reads
    for (robot, humans, frame), batch in zip(snapshots, batches, strict=True):
        started = time.perf_counter()
        monitor.add_samples(batch)
        if in_line and ordered:
            monitor._walk_copies(block=True)
        decision = monitor.decide(robot, humans, frame=frame)
        latencies.append((time.perf_counter() - started) * 1e3)
        decisions.append(json.dumps(comparable(decision)))
    monitor._ball_index.wait()
    return decisions, latencies, int(monitor._ball_index.rebuilds)


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; print the table; write the JSON."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="the default library only")
    args = parser.parse_args(argv)
    started_all = time.perf_counter()
    base = builtin_library(1.5).samples
    sizes = [len(base)] if args.quick else [len(base), 1_000_000]
    n_steps = 100 if args.quick else 300
    snapshots = observations(HUMANS, n_steps, seed=100 + HUMANS)
    rng = np.random.default_rng(0)
    results: dict[str, Any] = {
        "command": "python benchmarks/learning_stall.py" + (" --quick" if args.quick else ""),
        "machine": {
            "python": platform.python_version(),
            "platform": platform.platform(),
            "cpus": os.cpu_count(),
            "load_average_at_start": os.getloadavg(),
        },
        "humans": HUMANS,
        "steps": n_steps,
        "cases": [],
    }
    for size in sizes:
        samples = resampled(base, size, rng)
        batch_size = max(1, int(np.ceil(TARGET_REBUILDS * 0.01 * size / n_steps)))
        batches = [resampled(base, batch_size, rng) for _ in range(n_steps)]
        for correction in ("tree", "whatif"):
            case: dict[str, Any] = {
                "samples": size,
                "correction": correction,
                "batch_size": batch_size,
            }
            runs = {}
            for mode in ("background", "in_line"):
                monitor = InterferenceMonitor(random_state=0, correction=correction).fit(samples)
                # The index's option (the monitor always sets it): off for the yardstick.
                monitor._ball_index.background_rebuild = mode == "background"
                gc.collect()
                gc.freeze()
                decisions, latencies, rebuilds = replay(
                    monitor, snapshots, batches, in_line=mode == "in_line"
                )
                gc.unfreeze()
                runs[mode] = decisions
                case[mode] = {"latency_ms": percentiles(latencies), "rebuilds": rebuilds}
                del monitor
            case["identical_decisions"] = runs["background"] == runs["in_line"]
            case["max_ratio_in_line_over_background"] = (
                case["in_line"]["latency_ms"]["max"] / case["background"]["latency_ms"]["max"]
            )
            results["cases"].append(case)
            print(
                f"{size:>9,} samples, {correction} correction, +{batch_size} a step: max "
                f"add+decide {case['background']['latency_ms']['max']:.1f} ms in a thread, "
                f"{case['in_line']['latency_ms']['max']:.1f} ms in line "
                f"({case['in_line']['rebuilds']} rebuilds); "
                f"identical: {case['identical_decisions']}",
                flush=True,
            )
    results["elapsed_s"] = time.perf_counter() - started_all
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(results, indent=2) + "\n")
    print()
    print(table(results))
    print(f"\nwrote {RESULTS} in {results['elapsed_s']:.0f} s")
    return 0 if all(c["identical_decisions"] for c in results["cases"]) else 1


def table(results: dict[str, Any]) -> str:
    """The markdown table of a result dictionary."""
    lines = [
        "| samples | correction | added a step | rebuilds | rebuild | p50 ms | p99 ms | max ms "
        "| identical |",
        "|---:|---|---:|---:|---|---:|---:|---:|---|",
    ]
    for c in results["cases"]:
        for mode, label in (("background", "in a thread"), ("in_line", "in line")):
            lat = c[mode]["latency_ms"]
            lines.append(
                f"| {c['samples']:,} | {c['correction']} | {c['batch_size']} | "
                f"{c[mode]['rebuilds']} | {label} | "
                f"{lat['p50']:.1f} | {lat['p99']:.1f} | {lat['max']:.1f} | "
                f"{c['identical_decisions']} |"
            )
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
