"""Decision latency of the interference monitor, against the plain reference pipeline.

Usage::

    python benchmarks/decision_latency.py [--quick]

For datasets of 10k, 100k, the default library's own size (220,957) and 1M samples (drawn
from the default library,
``interpnav.experiments.run.builtin_library(1.5)``: subsampled without replacement up to its
size, beyond it resampled with replacement and a small jitter on the continuous human-side
attributes) and for 1, 5, 10 and 20 humans, it times ``InterferenceMonitor.decide`` over
realistic observations: simulated crowd runs (random crossing crowds, a straight robot at
0.6 m/s), every control step (0.1 s) at which at least N people are within sensing range, the N
nearest of them. Decisions are made in time order, as a tracker would feed them. The same
observations (a subset) go through :class:`interpnav.monitor.reference.ReferenceMonitor` (the
plain pipeline: two cKDTree ball queries, scikit-learn trees, no reuse) in the same run; the
ratio of medians is the speed-up, and the decisions are compared for identity. The what-if
correction (``correction="whatif"``) is timed the same way. Everything runs on one core
(BLAS/OpenMP threads set to 1 before numpy is imported).

Python's cyclic garbage collector runs whenever enough objects have been allocated, and a full
collection walks every live object of the process (~180,000 here once numba, scikit-learn and
a fitted monitor are loaded: tens of ms). So for 10 humans the same decisions are timed again
with ``gc.freeze()`` after setup (what a real-time loop would do: the objects alive after
setup are never scanned again), and the cost of one full collection is recorded.

Writes ``benchmarks/results/decision_latency.json`` and prints a table.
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
import tracemalloc  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402

from interpnav.experiments.run import builtin_library  # noqa: E402
from interpnav.monitor import Decision, InterferenceMonitor  # noqa: E402
from interpnav.monitor.reference import ReferenceMonitor  # noqa: E402
from interpnav.sim import HumanSpec, World  # noqa: E402
from interpnav.types import (  # noqa: E402
    ATTRIBUTE_INDEX,
    Command,
    LaneFrame,
    RobotState,
    SampleBatch,
    TrackedHuman,
)

RESULTS = Path(__file__).resolve().parent / "results" / "decision_latency.json"
#: Stands in the list of sizes for the default library's own size.
DEFAULT_LIBRARY = -1
#: Robot speed of the crowd runs, m/s (a grid speed, as a straight robot would hold).
ROBOT_SPEED_MPS = 0.6
#: Length of the robot's straight run, m.
RUN_LENGTH_M = 16.0
#: Jitter added to resampled samples: position (m), heading (deg), speeds (m/s).
JITTER_POSITION_M = 0.02
JITTER_HEADING_DEG = 1.0
JITTER_SPEED_MPS = 0.02

#: The human count whose decisions are timed again with the collector frozen after setup.
GC_FROZEN_HUMANS = 10

Snapshot = tuple[RobotState, tuple[TrackedHuman, ...], LaneFrame]


def crowd_run(n_people: int, rng: np.random.Generator) -> list[Snapshot]:
    """One run of a crossing crowd past a straight robot: every step's (robot, humans, frame).

    People start 4-7 m to one side of the robot's line and walk to the other side, at
    0.8-1.5 m/s, appearing during the first 8 s, their crossing points spread along the run.
    """
    humans = []
    for i in range(n_people):
        x = rng.uniform(2.0, RUN_LENGTH_M - 2.0)
        side = float(rng.choice([-1.0, 1.0]))
        humans.append(
            HumanSpec(
                i,
                start=(x + rng.normal(0.0, 1.5), side * rng.uniform(4.0, 7.0)),
                goal=(x + rng.normal(0.0, 1.5), -side * rng.uniform(4.0, 7.0)),
                preferred_speed_mps=rng.uniform(0.8, 1.5),
                start_time_s=rng.uniform(0.0, 8.0),
            )
        )
    world = World(
        humans, robot_start=(0.0, 0.0), robot_goal=(RUN_LENGTH_M, 0.0), shadow=False, record=False
    )
    observation = world.reset(seed=int(rng.integers(2**31)))
    frame = observation.lane_frame
    steps: list[Snapshot] = []
    while not (world.terminated or world.truncated):
        steps.append((observation.robot, observation.humans, frame))
        observation = world.step(Command(speed=ROBOT_SPEED_MPS)).observation
    return steps


def observations(n_humans: int, n_wanted: int, seed: int) -> list[Snapshot]:
    """``n_wanted`` consecutive-step snapshots with the ``n_humans`` nearest people in range."""
    rng = np.random.default_rng(seed)
    n_people = max(6, 4 * n_humans)
    out: list[Snapshot] = []
    while len(out) < n_wanted:
        for step in crowd_run(n_people, rng):
            robot, humans, frame = step
            if len(humans) < n_humans:
                continue
            distance = [float(np.hypot(*(h.position - robot.position))) for h in humans]
            nearest = tuple(humans[i] for i in np.argsort(distance, kind="stable")[:n_humans])
            out.append((robot, nearest, frame))
            if len(out) == n_wanted:
                break
    return out


def resampled(base: SampleBatch, n: int, rng: np.random.Generator) -> SampleBatch:
    """``n`` samples from ``base``: a subsample when ``n <= len(base)``, else resampled with a
    small jitter on the continuous human-side attributes (``d`` kept equal to ``|(dx, dy)|``)."""
    if n <= len(base):
        pick = np.sort(rng.choice(len(base), size=n, replace=False))
        return SampleBatch.from_attributes(base.attributes[pick], base.interfering[pick])
    pick = rng.integers(0, len(base), size=n)
    a = base.attributes[pick].copy()
    dx, dy, theta = ATTRIBUTE_INDEX["dx"], ATTRIBUTE_INDEX["dy"], ATTRIBUTE_INDEX["theta"]
    a[:, dx] += rng.normal(0.0, JITTER_POSITION_M, n)
    a[:, dy] += rng.normal(0.0, JITTER_POSITION_M, n)
    a[:, ATTRIBUTE_INDEX["d"]] = np.hypot(a[:, dx], a[:, dy])
    a[:, theta] = (a[:, theta] + rng.normal(0.0, JITTER_HEADING_DEG, n) + 180.0) % 360.0 - 180.0
    a[:, ATTRIBUTE_INDEX["d_dot"]] += rng.normal(0.0, JITTER_SPEED_MPS, n)
    v_h = ATTRIBUTE_INDEX["v_h"]
    a[:, v_h] = np.abs(a[:, v_h] + rng.normal(0.0, JITTER_SPEED_MPS, n))
    return SampleBatch.from_attributes(a, base.interfering[pick])


def percentiles(values: list[float]) -> dict[str, float]:
    """p50, p95, p99, max and mean of latencies, ms."""
    array = np.asarray(values, dtype=np.float64)
    return {
        "p50": float(np.percentile(array, 50)),
        "p95": float(np.percentile(array, 95)),
        "p99": float(np.percentile(array, 99)),
        "max": float(array.max()),
        "mean": float(array.mean()),
        "n": int(array.size),
    }


def comparable(decision: Decision) -> dict[str, Any]:
    """A decision's JSON form without its timings."""
    data = decision.to_dict()
    data.pop("timings_ms")
    return data


def run_decisions(
    monitor: InterferenceMonitor, snapshots: list[Snapshot]
) -> tuple[list[Decision], list[float]]:
    """Decide on every snapshot in order; wall time of each ``decide`` call, ms."""
    decisions = []
    latencies = []
    for robot, humans, frame in snapshots:
        started = time.perf_counter()
        decision = monitor.decide(robot, humans, frame=frame)
        latencies.append((time.perf_counter() - started) * 1e3)
        decisions.append(decision)
    return decisions, latencies


def rss_bytes() -> int:
    """Resident set size of this process, bytes."""
    with open("/proc/self/statm") as handle:
        return int(handle.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def index_nbytes(monitor: InterferenceMonitor) -> int:
    """Bytes of the numpy arrays the fitted monitor holds for its data and indices (the KD
    trees only the reference pipeline uses are counted when the monitor has built them)."""
    arrays = [
        monitor._attributes,
        monitor._labels,
        monitor._cell_code,
    ]
    total = sum(int(a.nbytes) for a in arrays) + monitor._ball_index.nbytes
    # The what-if monitor's attributes and labels in the forest's order.
    walk_copy = getattr(monitor, "_walk_copy", None)
    total += sum(int(a.nbytes) for a in walk_copy[1:]) if walk_copy is not None else 0
    for index in monitor._kd_indices or ():
        tree = index._tree
        total += int(index._tree_points.nbytes)
        total += int(tree.indices.nbytes)
        # cKDTree nodes: ~ 2 n / leafsize nodes of a few dozen bytes plus two k-vectors each.
        n_nodes = int(tree.size)
        total += n_nodes * (48 + 16 * tree.m)
    return total


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; print the table; write the JSON."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="a subset that runs in < 1 minute")
    args = parser.parse_args(argv)
    quick = bool(args.quick)
    sizes = [10_000, 100_000] if quick else [10_000, 100_000, DEFAULT_LIBRARY, 1_000_000]
    human_counts = [1, 10] if quick else [1, 5, 10, 20]
    n_obs = 40 if quick else 300
    n_reference = 8 if quick else 40
    n_whatif = 30 if quick else 200
    whatif_humans = [10] if quick else [1, 10, 20]

    started_all = time.perf_counter()
    base = builtin_library(1.5).samples
    # The default library itself (every sample, none resampled): what the planners use.
    sizes = [len(base) if size == DEFAULT_LIBRARY else size for size in sizes]
    rng = np.random.default_rng(0)
    snapshots = {n: observations(n, n_obs, seed=100 + n) for n in human_counts}
    results: dict[str, Any] = {
        "command": "python benchmarks/decision_latency.py" + (" --quick" if quick else ""),
        "machine": {
            "python": platform.python_version(),
            "platform": platform.platform(),
            "cpus": os.cpu_count(),
            "load_average_at_start": os.getloadavg(),
        },
        "base_dataset_samples": len(base),
        "observations_per_case": n_obs,
        "reference_observations_per_case": n_reference,
        "cases": [],
        "whatif": [],
        "fit": [],
    }
    # Compile (or load from numba's disk cache) before any timing.
    warm = InterferenceMonitor(random_state=0).fit(resampled(base, 2_000, rng))
    for robot, humans, frame in snapshots[human_counts[-1]][:3]:
        warm.decide(robot, humans, frame=frame)

    for size in sizes:
        samples = resampled(base, size, rng)
        rss_before = rss_bytes()
        tracemalloc.start()
        fit_started = time.perf_counter()
        monitor = InterferenceMonitor(random_state=0).fit(samples)
        fit_s = time.perf_counter() - fit_started
        _, traced_peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        rss_after = rss_bytes()
        reference = ReferenceMonitor(random_state=0).fit(samples)
        results["fit"].append(
            {
                "samples": size,
                "fit_s": fit_s,
                "delta": monitor.delta_,
                "index_nbytes": index_nbytes(monitor),
                "fit_tracemalloc_peak_bytes": traced_peak,
                "fit_rss_growth_bytes": rss_after - rss_before,
            }
        )
        for n_humans in human_counts:
            decisions, latencies = run_decisions(monitor, snapshots[n_humans])
            stages = {
                key: float(np.median([d.timings_ms[key] for d in decisions]))
                for key in ("neighbourhood", "local_trees", "correction", "total")
            }
            subset = snapshots[n_humans][:n_reference]
            ref_decisions, ref_latencies = run_decisions(reference, subset)
            identical = sum(
                comparable(a) == comparable(b)
                for a, b in zip(decisions[:n_reference], ref_decisions, strict=True)
            )
            fast_subset = percentiles(latencies[:n_reference])
            ref_stats = percentiles(ref_latencies)
            results["cases"].append(
                {
                    "samples": size,
                    "humans": n_humans,
                    "latency_ms": percentiles(latencies),
                    "stages_p50_ms": stages,
                    "corrections": int(sum(d.any_interfering for d in decisions)),
                    "reference_latency_ms": ref_stats,
                    "fast_latency_on_reference_subset_ms": fast_subset,
                    "speedup_p50": ref_stats["p50"] / fast_subset["p50"],
                    "identical_to_reference": f"{identical}/{len(subset)}",
                }
            )
            row = results["cases"][-1]
            if n_humans == GC_FROZEN_HUMANS:
                gc.collect()
                gc.freeze()
                try:
                    _, frozen = run_decisions(monitor, snapshots[n_humans])
                finally:
                    gc.unfreeze()
                row["latency_gc_frozen_ms"] = percentiles(frozen)
                started = time.perf_counter()
                gc.collect()
                row["full_gc_collection_ms"] = (time.perf_counter() - started) * 1e3
                print(
                    f"{size:>9,} samples {n_humans:>2} humans, gc.freeze() after setup: p50 "
                    f"{row['latency_gc_frozen_ms']['p50']:6.2f} p95 "
                    f"{row['latency_gc_frozen_ms']['p95']:6.2f} p99 "
                    f"{row['latency_gc_frozen_ms']['p99']:6.2f} max "
                    f"{row['latency_gc_frozen_ms']['max']:6.2f} ms | one full collection "
                    f"{row['full_gc_collection_ms']:.0f} ms",
                    flush=True,
                )
            print(
                f"{size:>9,} samples {n_humans:>2} humans: p50 {row['latency_ms']['p50']:6.2f} "
                f"p95 {row['latency_ms']['p95']:6.2f} p99 {row['latency_ms']['p99']:6.2f} "
                f"max {row['latency_ms']['max']:6.2f} ms | reference p50 "
                f"{ref_stats['p50']:7.2f} ms, x{row['speedup_p50']:.1f} | identical "
                f"{row['identical_to_reference']}",
                flush=True,
            )
        whatif_monitor = InterferenceMonitor(random_state=0, correction="whatif").fit(samples)
        for n_humans in whatif_humans:
            decisions, latencies = run_decisions(whatif_monitor, snapshots[n_humans][:n_whatif])
            results["whatif"].append(
                {
                    "samples": size,
                    "humans": n_humans,
                    "latency_ms": percentiles(latencies),
                    "with_interference": int(sum(d.any_interfering for d in decisions)),
                    "options_judged_mean": float(np.mean([len(d.whatif) for d in decisions])),
                    "index_nbytes": index_nbytes(whatif_monitor),
                }
            )
            stats = results["whatif"][-1]["latency_ms"]
            print(
                f"{size:>9,} samples {n_humans:>2} humans what-if: p50 {stats['p50']:6.2f} "
                f"p95 {stats['p95']:6.2f} p99 {stats['p99']:6.2f} ms",
                flush=True,
            )
        del monitor, reference, whatif_monitor, samples
    results["elapsed_s"] = time.perf_counter() - started_all
    print()
    print(table(results))
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(results, indent=2) + "\n")
    print(f"\nwrote {RESULTS} in {results['elapsed_s']:.0f} s")
    return 0


def table(results: dict[str, Any]) -> str:
    """The markdown tables of a result dictionary."""
    lines = [
        "| samples | humans | p50 ms | p95 ms | p99 ms | max ms | neighbourhood | local trees "
        "| correction | reference p50 ms | speed-up | identical |",
        "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for c in results["cases"]:
        lat, st = c["latency_ms"], c["stages_p50_ms"]
        lines.append(
            f"| {c['samples']:,} | {c['humans']} | {lat['p50']:.2f} | {lat['p95']:.2f} | "
            f"{lat['p99']:.2f} | {lat['max']:.2f} | {st['neighbourhood']:.2f} | "
            f"{st['local_trees']:.2f} | {st['correction']:.2f} | "
            f"{c['reference_latency_ms']['p50']:.2f} | {c['speedup_p50']:.1f}x | "
            f"{c['identical_to_reference']} |"
        )
    lines += [
        "",
        f"| {GC_FROZEN_HUMANS} humans, gc.freeze() after setup: samples | p50 ms | p95 ms "
        "| p99 ms | max ms | one full collection ms |",
        "|---:|---:|---:|---:|---:|---:|",
    ]
    for c in results["cases"]:
        if "latency_gc_frozen_ms" in c:
            lat = c["latency_gc_frozen_ms"]
            lines.append(
                f"| {c['samples']:,} | {lat['p50']:.2f} | {lat['p95']:.2f} | {lat['p99']:.2f} "
                f"| {lat['max']:.2f} | {c['full_gc_collection_ms']:.0f} |"
            )
    lines += [
        "",
        "| what-if: samples | humans | p50 ms | p95 ms | p99 ms | max ms | index MiB (nbytes) |",
    ]
    lines.append("|---:|---:|---:|---:|---:|---:|---:|")
    for w in results["whatif"]:
        lat = w["latency_ms"]
        lines.append(
            f"| {w['samples']:,} | {w['humans']} | {lat['p50']:.2f} | {lat['p95']:.2f} | "
            f"{lat['p99']:.2f} | {lat['max']:.2f} | {w['index_nbytes'] / 2**20:.0f} |"
        )
    lines += ["", "| samples | fit s | index MiB (nbytes) | fit RSS growth MiB | delta |"]
    lines.append("|---:|---:|---:|---:|---:|")
    for f in results["fit"]:
        lines.append(
            f"| {f['samples']:,} | {f['fit_s']:.2f} | {f['index_nbytes'] / 2**20:.0f} | "
            f"{f['fit_rss_growth_bytes'] / 2**20:.0f} | {f['delta']:.3f} |"
        )
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
