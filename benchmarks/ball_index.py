"""Neighbourhood queries: CompiledBallIndex against the two scipy cKDTree ball queries.

Usage::

    python benchmarks/ball_index.py [--quick]

On the monitor's own normalized data (the set ``benchmarks/decision_latency.py`` builds: the
default library resampled to 100k and 1M samples, ``InterferenceMonitor(random_state=0).fit``,
its scales, its ``delta`` and its codes ``2 * cell + label``), every query is answered twice in
the same run, in alternating order:

- the current way: the monitor's human-space cKDTree ball (7 coordinates) with the per-code
  counts of its members, and its full-space cKDTree ball (9 coordinates), sorted;
- :meth:`interpnav.monitor.ball_index.CompiledBallIndex.query` (one call, both answers).

Query points: the people of simulated crowd runs (``observations(10, 300, seed=110)`` of
decision_latency.py, those within sensing range, attributes as ``InterferenceMonitor.decide``
computes them) and samples of the data set moved by a small normal step. Every answer of the
index is checked against ``split_ball`` on a cKDTree superset (radius ``1.25 delta``), which is
what the monitor computes today. Everything runs on one core.

Writes ``benchmarks/results/ball_index.json`` and prints a table.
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
import json  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402
from scipy.spatial import cKDTree  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from decision_latency import observations, percentiles, resampled  # noqa: E402
from interpnav.experiments.run import builtin_library  # noqa: E402
from interpnav.monitor import InterferenceMonitor  # noqa: E402
from interpnav.monitor.attributes import attributes_batch  # noqa: E402
from interpnav.monitor.ball_index import CompiledBallIndex  # noqa: E402
from interpnav.monitor.neighbourhood import split_ball  # noqa: E402
from interpnav.types import FloatArray, IntArray  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results" / "ball_index.json"
#: Human-side coordinates of the 9 normalized ones.
N_HUMAN = 7
#: Step added to dataset samples to make query points (normalized units, per coordinate).
SAMPLE_NOISE = 0.05
#: Leaf sizes timed; the first is the default.
LEAF_SIZES = (32, 16, 64)


def crowd_queries(monitor: InterferenceMonitor, n_humans: int, n_snapshots: int) -> FloatArray:
    """Normalized points of the people within sensing range in crowd snapshots, shape (m, 9)."""
    rows = []
    for robot, humans, frame in observations(n_humans, n_snapshots, seed=110):
        near = [
            h
            for h in humans
            if float(np.hypot(*(h.position - robot.position))) <= monitor.sensing_range_m
        ]
        if not near:
            continue
        rows.append(
            attributes_batch(
                np.repeat(robot.position[None, :], len(near), axis=0),
                np.repeat(robot.velocity[None, :], len(near), axis=0),
                np.full(len(near), robot.motion_heading),
                np.array([h.position for h in near]),
                np.array([h.velocity for h in near]),
                monitor.grid_.lanes,
                frame,
            )
        )
    return monitor.scaler_.embed(np.concatenate(rows))


def scipy_way(
    monitor: InterferenceMonitor, codes: IntArray, n_codes: int, q: FloatArray, radius: float
) -> tuple[IntArray, int, IntArray]:
    """The two cKDTree questions of the current monitor: human ball counts, full ball sorted."""
    human = monitor.human_index_.ball(q[:N_HUMAN], radius, ordered=False)
    counts = np.bincount(codes[human], minlength=n_codes)
    full = monitor.index_.ball(q, radius, ordered=True)
    return counts, int(human.size), full


def reference(
    points: FloatArray,
    superset_tree: cKDTree,
    codes: IntArray,
    n_codes: int,
    q: FloatArray,
    radius: float,
) -> tuple[IntArray, int, IntArray]:
    """split_ball on a cKDTree superset: the monitor's sets, arithmetic included."""
    candidates = np.sort(
        np.asarray(superset_tree.query_ball_point(q[:N_HUMAN], 1.25 * radius), dtype=np.int64)
    )
    human, full = split_ball(points, candidates, q, N_HUMAN, radius)
    return np.bincount(codes[human], minlength=n_codes), int(human.size), full


def time_queries(
    index: CompiledBallIndex,
    monitor: InterferenceMonitor,
    codes: IntArray,
    n_codes: int,
    queries: FloatArray,
    radius: float,
) -> dict[str, Any]:
    """Both ways on every query, alternating which goes first; latencies in ms."""
    ours: list[float] = []
    theirs: list[float] = []
    sizes = []
    for i, q in enumerate(queries):
        for compiled_turn in (i % 2 == 0, i % 2 != 0):
            started = time.perf_counter()
            if compiled_turn:
                _, size, full = index.query(q, radius)
                ours.append((time.perf_counter() - started) * 1e3)
            else:
                scipy_way(monitor, codes, n_codes, q, radius)
                theirs.append((time.perf_counter() - started) * 1e3)
        sizes.append((size, full.size))
    ours_stats, theirs_stats = percentiles(ours), percentiles(theirs)
    size_array = np.asarray(sizes, dtype=np.float64)
    return {
        "queries": int(queries.shape[0]),
        "compiled_ms": ours_stats,
        "ckdtree_two_queries_ms": theirs_stats,
        "speedup_p50": theirs_stats["p50"] / ours_stats["p50"],
        "speedup_p95": theirs_stats["p95"] / ours_stats["p95"],
        "human_ball_size_median": float(np.median(size_array[:, 0])),
        "full_ball_size_median": float(np.median(size_array[:, 1])),
    }


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; print the table; write the JSON."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="100k samples, fewer queries")
    args = parser.parse_args(argv)
    quick = bool(args.quick)
    sizes = [100_000] if quick else [100_000, 1_000_000]
    n_snapshots = 30 if quick else 300
    n_sample_queries = 200 if quick else 1000

    started_all = time.perf_counter()
    base = builtin_library(1.5).samples
    rng = np.random.default_rng(0)
    results: dict[str, Any] = {
        "command": "python benchmarks/ball_index.py" + (" --quick" if quick else ""),
        "machine": {
            "python": platform.python_version(),
            "platform": platform.platform(),
            "cpus": os.cpu_count(),
            "load_average_at_start": os.getloadavg(),
        },
        "cases": [],
    }
    # Compile (or load from numba's disk cache) before any timing.
    warm = rng.normal(size=(2000, 9))
    CompiledBallIndex(warm, np.zeros(2000, dtype=np.int64), 2, N_HUMAN).query(warm[0], 1.0)

    for size in sizes:
        samples = resampled(base, size, rng)
        monitor = InterferenceMonitor(random_state=0).fit(samples)
        radius = monitor.delta_
        points = monitor.scaler_.embed(samples.attributes)
        codes = 2 * monitor._cell_code[:size] + monitor._labels[:size].astype(np.int64)
        n_codes = 2 * len(monitor._cell_pairs)
        crowd = crowd_queries(monitor, 10, n_snapshots)
        picked = points[rng.choice(size, size=n_sample_queries, replace=False)]
        near_samples = picked + rng.normal(0.0, SAMPLE_NOISE, size=picked.shape)

        started = time.perf_counter()
        cKDTree(points[:, :N_HUMAN])
        cKDTree(points)
        scipy_build_s = time.perf_counter() - started
        scipy_nbytes = 0
        for buffered in (monitor.index_, monitor.human_index_):
            tree = buffered._tree
            # Points, permutation and ~2 n / leafsize nodes of a few dozen bytes + two k-vectors.
            scipy_nbytes += int(buffered._tree_points.nbytes) + int(tree.indices.nbytes)
            scipy_nbytes += int(tree.size) * (48 + 16 * tree.m)

        superset_tree = monitor.human_index_._tree
        for leaf_size in LEAF_SIZES:
            started = time.perf_counter()
            index = CompiledBallIndex(points, codes, n_codes, N_HUMAN, leaf_size)
            build_s = time.perf_counter() - started
            case: dict[str, Any] = {
                "samples": size,
                "leaf_size": leaf_size,
                "delta": radius,
                "n_codes": n_codes,
                "build_s": build_s,
                "nbytes": index.nbytes,
                "ckdtree_pair_build_s": scipy_build_s,
                "ckdtree_pair_nbytes_estimate": scipy_nbytes,
                "query_sets": {},
            }
            for name, queries in (("crowd", crowd), ("near_samples", near_samples)):
                row = time_queries(index, monitor, codes, n_codes, queries, radius)
                # Exactness against the monitor's present sets, outside the timing.
                identical = 0
                for q in queries:
                    got = index.query(q, radius)
                    want = reference(points, superset_tree, codes, n_codes, q, radius)
                    identical += bool(
                        np.array_equal(got[0], want[0])
                        and got[1] == want[1]
                        and np.array_equal(got[2], want[2])
                    )
                row["identical_to_split_ball"] = f"{identical}/{queries.shape[0]}"
                case["query_sets"][name] = row
                print(
                    f"{size:>9,} samples leaf {leaf_size:>2} {name:>12}: compiled p50 "
                    f"{row['compiled_ms']['p50']:.3f} p95 {row['compiled_ms']['p95']:.3f} ms | "
                    f"cKDTree x2 p50 {row['ckdtree_two_queries_ms']['p50']:.3f} p95 "
                    f"{row['ckdtree_two_queries_ms']['p95']:.3f} ms | x{row['speedup_p50']:.1f} "
                    f"| identical {row['identical_to_split_ball']}",
                    flush=True,
                )
            results["cases"].append(case)
            del index
        del monitor, samples, points
    results["elapsed_s"] = time.perf_counter() - started_all
    print()
    print(table(results))
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(results, indent=2) + "\n")
    print(f"\nwrote {RESULTS} in {results['elapsed_s']:.0f} s")
    return 0


def table(results: dict[str, Any]) -> str:
    """The markdown table of a result dictionary."""
    lines = [
        "| samples | leaf | queries | compiled p50 ms | p95 ms | cKDTree x2 p50 ms | p95 ms "
        "| speed-up p50 | p95 | balls (human / full) | build s | MiB | identical |",
        "|---:|---:|---|---:|---:|---:|---:|---:|---:|---|---:|---:|---|",
    ]
    for c in results["cases"]:
        for name, row in c["query_sets"].items():
            ours, theirs = row["compiled_ms"], row["ckdtree_two_queries_ms"]
            lines.append(
                f"| {c['samples']:,} | {c['leaf_size']} | {name} | {ours['p50']:.3f} | "
                f"{ours['p95']:.3f} | {theirs['p50']:.3f} | {theirs['p95']:.3f} | "
                f"{row['speedup_p50']:.1f}x | {row['speedup_p95']:.1f}x | "
                f"{row['human_ball_size_median']:.0f} / {row['full_ball_size_median']:.0f} | "
                f"{c['build_s']:.2f} | {c['nbytes'] / 2**20:.0f} | "
                f"{row['identical_to_split_ball']} |"
            )
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
