"""``dt-rh`` in the map scenarios on the open-space library and on libraries generated in maps.

Usage::

    python benchmarks/map_library.py [--scenarios corridor doorway corner hall]
        [--libraries builtin map union others] [--trials 20] [--seed 300] [--jobs 1]
        [--reuse] [--out DIR]

The local trees of ``dt-rh`` learn from the open-space library (walkers crossing a straight
line in an empty plane). Hypothesis (issue 31, item 6): in corridors, doorways, corners and
halls the situations differ -- people walk along the walls, appear at doors and round
corners, and nobody can step far aside -- so a library generated in the map
(:mod:`interpnav.library.in_map`) keeps people clear more often. The libraries compared, for
each scenario:

``builtin``
    the open-space library of the scenario's ``delta_th`` (today's default);
``map``
    generated in the scenario's own map with its own crowd generator, on people seeds
    far from every benchmark's (:data:`interpnav.library.in_map.PEOPLE_SEED_LOW`);
``union``
    both, concatenated;
``others``
    generated in the other scenarios' maps only (leave one map out): what a map library
    does on a map it was not generated in.

Every library runs ``interpnav bench SCENARIO --planners dt-rh --dataset LIBRARY`` on the same
seeds (trial ``i`` with seed ``seed + i``): DEVELOPMENT seeds, 300..319 by default, never the
seeds of the committed tables (0..49, 1000..1049). Per scenario and library the table gives
interference-free (95% Wilson interval), contacts with people, wall contacts, success and
the mean time to goal; against ``builtin`` the paired counts (trials only ``builtin`` kept
clear, trials only the other kept clear) with the exact two-sided McNemar p-value, and the
same pooled over the scenarios.

Each run's bench outputs go to ``OUT/<scenario>-<library>/``; ``--reuse`` reads a run whose
``trials.csv`` is there already (with the right seeds) instead of running it again. The
summary goes to ``OUT/summary.json`` and ``OUT/table.md``; ``OUT`` defaults to
``benchmarks/results/map-library/``.
"""

from __future__ import annotations

import _common  # before numpy: one thread per library

# isort: split
import argparse
import math
import time
from pathlib import Path
from typing import Any

from interpnav.bench.harness import BenchSpec, run_benchmark, write_benchmark
from interpnav.bench.stats import wilson_interval
from interpnav.io import DatasetMetadata, create, default_cache_dir, load
from interpnav.library.builtin import builtin_library, map_library
from interpnav.scenarios import load_scenario
from interpnav.types import SampleBatch

DEFAULT_OUT = _common.RESULTS_DIR / "map-library"
MAP_SCENARIOS = ("corridor", "doorway", "corner", "hall")
LIBRARIES = ("builtin", "map", "union", "others")
#: The columns of ``trials.csv`` read here.
NEEDED = {
    "seed",
    "status",
    "interference_free",
    "collisions",
    "wall_collisions",
    "success",
    "time_to_goal_s",
}


def union_library(first: Path, second: Path, name: str) -> Path:
    """The two datasets' samples in one dataset in the cache (built once), its path."""
    path = default_cache_dir() / "datasets" / f"union-{name}"
    a, b = load(first), load(second)
    try:
        existing = load(path)
        if existing.metadata.generator_config.get("union") == [a.path.name, b.path.name]:
            return existing.path
    except Exception:  # missing or stale: built anew below
        pass
    metadata = DatasetMetadata(
        delta_th_m=a.metadata.delta_th_m,
        velocities_mps=a.metadata.velocities_mps,
        lanes_m=a.metadata.lanes_m,
        generator_config={"union": [a.path.name, b.path.name]},
        generator_seed=a.metadata.generator_seed,
        library_kind=a.metadata.library_kind,
    )
    samples = SampleBatch.concatenate([a.samples, b.samples])
    return create(path, samples, metadata, overwrite=True).path


def library_for(label: str, scenario: str) -> Path:
    """The dataset of library ``label`` for ``scenario`` (generated into the cache once)."""
    own = load_scenario(scenario)
    if label == "builtin":
        return builtin_library(own.delta_th_m, on_rebuild=print).path
    if label == "map":
        return map_library([own], on_rebuild=print).path
    if label == "union":
        return union_library(
            library_for("builtin", scenario),
            library_for("map", scenario),
            f"{scenario}-dth{own.delta_th_m:g}",
        )
    if label == "others":
        others = [load_scenario(s) for s in MAP_SCENARIOS if s != scenario]
        return map_library(others, on_rebuild=print).path
    raise SystemExit(f"map_library.py: unknown library {label!r}; known: {', '.join(LIBRARIES)}")


def mcnemar_p(only_a: int, only_b: int) -> float:
    """Exact two-sided McNemar p-value of the discordant pairs (binomial, p = 1/2)."""
    n = only_a + only_b
    if n == 0:
        return 1.0
    k = min(only_a, only_b)
    tail = sum(math.comb(n, i) for i in range(k + 1)) / 2.0**n
    return min(1.0, 2.0 * tail)


def figures(rows: list[dict[str, str]]) -> dict[str, Any]:
    """The table's figures of one run's trials."""
    n = len(rows)
    clear = sum(r["interference_free"] == "true" for r in rows)
    low, high = wilson_interval(clear, n)
    times = [float(r["time_to_goal_s"]) for r in rows if r["time_to_goal_s"] not in ("", "nan")]
    return {
        "trials": n,
        "interference_free": clear,
        "interference_free_rate": clear / n,
        "interference_free_ci95": [low, high],
        "contacts": sum(int(r["collisions"]) for r in rows),
        "trials_with_contact": sum(int(r["collisions"]) > 0 for r in rows),
        "wall_contacts": sum(int(r["wall_collisions"]) for r in rows),
        "success_rate": sum(r["success"] == "true" for r in rows) / n,
        "mean_time_to_goal_s": sum(times) / len(times) if times else None,
    }


def paired(base: list[dict[str, str]], other: list[dict[str, str]]) -> dict[str, Any]:
    """Trials only ``base`` kept clear and only ``other`` kept clear, matched by seed."""
    clear_base = {r["seed"]: r["interference_free"] == "true" for r in base}
    clear_other = {r["seed"]: r["interference_free"] == "true" for r in other}
    if set(clear_base) != set(clear_other):
        raise SystemExit("map_library.py: two runs of one scenario on different seeds")
    only_base = sum(clear_base[s] and not clear_other[s] for s in clear_base)
    only_other = sum(clear_other[s] and not clear_base[s] for s in clear_base)
    return {
        "only_builtin_clear": only_base,
        "only_this_clear": only_other,
        "mcnemar_p": mcnemar_p(only_base, only_other),
    }


def run_or_reuse(
    scenario: str,
    label: str,
    dataset: Path,
    args: argparse.Namespace,
    sensor: str | None = None,
    script: str = "map_library.py",
) -> list[dict[str, str]]:
    """The trials of ``scenario`` on library ``label``: run, or read back with ``--reuse``.

    ``args`` gives ``out``, ``seed``, ``trials``, ``jobs`` and ``reuse``; ``sensor`` replaces
    the scenario's (``--sensor``).
    """
    out = args.out / f"{scenario}-{label}"
    seeds = {str(args.seed + i) for i in range(args.trials)}
    if args.reuse and (out / "trials.csv").is_file():
        rows = _common.read_trials(out, NEEDED, script)
        if {r["seed"] for r in rows} == seeds:
            print(f"{scenario} on the {label} library: reused {out / 'trials.csv'}", flush=True)
            return rows
    spec = BenchSpec(
        scenario=scenario,
        trials=args.trials,
        seed=args.seed,
        planners=("dt-rh",),
        dataset=str(dataset),
        sensor=sensor,
    )
    result = run_benchmark(spec, jobs=args.jobs, progress=False)
    write_benchmark(result, out, figures=False)
    print(f"{scenario} on the {label} library: {out / 'table.md'}", flush=True)
    rows = _common.read_trials(out, NEEDED, script)
    failed = [r["seed"] for r in rows if r["status"] != "ok"]
    if failed:
        raise SystemExit(f"{script}: {out}: trials failed on seeds {failed}")
    return rows


HEADER = (
    "| scenario | library | trials | interference-free (95% CI) | only builtin clear / "
    "only this clear (McNemar p) | contacts (trials) | wall contacts | success | "
    "mean time to goal (s) |\n|---|---|---|---|---|---|---|---|---|"
)


def _line(scenario: str, label: str, f: dict[str, Any], pair: dict[str, Any] | None) -> str:
    low, high = f["interference_free_ci95"]
    versus = (
        "--"
        if pair is None
        else f"{pair['only_builtin_clear']} / {pair['only_this_clear']} "
        f"(p = {pair['mcnemar_p']:.2f})"
    )
    time_text = "n/a" if f["mean_time_to_goal_s"] is None else f"{f['mean_time_to_goal_s']:.1f}"
    return (
        f"| {scenario} | {label} | {f['trials']} | {f['interference_free_rate']:.2f} "
        f"[{low:.2f}, {high:.2f}] | {versus} | {f['contacts']} ({f['trials_with_contact']}) | "
        f"{f['wall_contacts']} | {f['success_rate']:.2f} | {time_text} |"
    )


def main() -> None:
    """Run ``dt-rh`` on every library in every scenario; write and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenarios", nargs="+", default=list(MAP_SCENARIOS))
    parser.add_argument("--libraries", nargs="+", default=list(LIBRARIES))
    parser.add_argument("--trials", type=int, default=20)
    parser.add_argument("--seed", type=int, default=300)
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--reuse", action="store_true", help="read runs already in OUT")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    args = parser.parse_args()
    if "builtin" not in args.libraries:
        args.libraries.insert(0, "builtin")
    evaluated = set(range(0, 50)) | set(range(1000, 1050))
    if evaluated & set(range(args.seed, args.seed + args.trials)):
        raise SystemExit(
            "map_library.py: --seed/--trials reach the seeds of the committed tables "
            "(0..49, 1000..1049); a library is chosen on development seeds only"
        )
    started = time.perf_counter()
    machine = _common.machine_info()
    trials: dict[str, dict[str, list[dict[str, str]]]] = {}
    datasets: dict[str, dict[str, str]] = {}
    for scenario in args.scenarios:
        trials[scenario] = {}
        datasets[scenario] = {}
        for label in args.libraries:
            dataset = library_for(label, scenario)
            datasets[scenario][label] = dataset.name
            trials[scenario][label] = run_or_reuse(scenario, label, dataset, args)
    rows: list[dict[str, Any]] = []
    lines: list[str] = []
    for scenario in [*args.scenarios, "pooled"]:
        for label in args.libraries:
            if scenario == "pooled":
                mine = [r for s in args.scenarios for r in trials[s][label]]
                base = [r for s in args.scenarios for r in trials[s]["builtin"]]
                # Seeds repeat across scenarios: pair within each scenario.
                pair_counts = [
                    paired(trials[s]["builtin"], trials[s][label]) for s in args.scenarios
                ]
                pair = {
                    "only_builtin_clear": sum(p["only_builtin_clear"] for p in pair_counts),
                    "only_this_clear": sum(p["only_this_clear"] for p in pair_counts),
                }
                pair["mcnemar_p"] = mcnemar_p(pair["only_builtin_clear"], pair["only_this_clear"])
                del base
            else:
                mine = trials[scenario][label]
                pair = paired(trials[scenario]["builtin"], mine)
            f = figures(mine)
            shown = None if label == "builtin" else pair
            rows.append({"scenario": scenario, "library": label, **f, "paired": shown})
            lines.append(_line(scenario, label, f, shown))
    table = HEADER + "\n" + "\n".join(lines) + "\n"
    command = (
        f"python benchmarks/map_library.py --scenarios {' '.join(args.scenarios)} "
        f"--libraries {' '.join(args.libraries)} --trials {args.trials} --seed {args.seed} "
        f"--jobs {args.jobs}"
    )
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "table.md").write_text(
        f"`{command}` (dt-rh, development seeds {args.seed}..{args.seed + args.trials - 1}).\n\n"
        + table
    )
    print(table)
    _common.write_results(
        args.out / "summary.json",
        {
            "command": command,
            "machine": machine,
            "seeds": [args.seed, args.seed + args.trials - 1],
            "datasets": datasets,
            "rows": rows,
            "elapsed_s": time.perf_counter() - started,
        },
    )


if __name__ == "__main__":
    main()
