"""Interference-free rates over several seed ranges of the same scenarios, and pooled.

Usage::

    python benchmarks/seed_ranges.py DIR [DIR ...] [--out FILE]

Each ``DIR`` is the output of ``interpnav bench`` (or of ``benchmarks/planner_ablation.py``):
its ``trials.csv`` has one row per trial with the scenario, the planner, the seed, whether it
stayed interference-free and its contacts. A table of 50 seeds moves by a few trials on its
own (a 95% interval of about +-0.1 at 0.9), so a difference of one or two trials between two
planners on one range says little; this script puts the ranges side by side and pools them
(Wilson 95% intervals), per scenario and planner, and counts, for every pair of planners run
on the same seeds, the trials one kept clear and the other did not, with the difference of
their rates, its 95% interval (Newcombe's paired score interval) and the exact McNemar
p-value (:func:`interpnav.bench.stats.paired_difference`): "above" in the issues is an
interval wholly above 0, "not below" one that is not wholly below it. (The pooled rates of
two planners run on different seeds are not paired: read the per-range counts or the pairs.)
Where ``trials.csv`` has them (tables made since issue 31), the success rate, the contacts
while the robot moved (``collisions_while_moving``) and the wall contacts are pooled too.
A directory run under a sensor other than ``ideal`` (its ``summary.json`` says which) is its
own table: its scenario reads ``crowd (lidar)``. Every trial must have status "ok": a failed
one is an error, not left out.

Writes ``benchmarks/results/seed_ranges.json`` (or ``--out FILE``) and prints a Markdown table.
"""

from __future__ import annotations

from _common import read_trials  # before numpy: one thread per library

# isort: split
import argparse
import itertools
import json
import sys
from collections import defaultdict
from pathlib import Path

from interpnav.bench.stats import paired_difference, wilson_interval

RESULTS = Path(__file__).resolve().parent / "results"
#: The columns of ``trials.csv`` read here.
NEEDED = {"scenario", "planner", "seed", "status", "interference_free", "collisions"}
#: Columns pooled when every directory of a (scenario, planner) has them.
OPTIONAL_COUNTS = ("collisions_while_moving", "wall_collisions")


def _runs(seeds: list[int]) -> str:
    """The seeds as runs of consecutive ones: "0..49", or "0..9+20..29" where there is a gap."""
    runs: list[tuple[int, int]] = []
    for seed in sorted(seeds):
        if runs and seed == runs[-1][1] + 1:
            runs[-1] = (runs[-1][0], seed)
        else:
            runs.append((seed, seed))
    return "+".join(f"{low}..{high}" if high > low else str(low) for low, high in runs)


def _sensor(directory: Path) -> str:
    """The sensor profile a bench directory ran under (its ``summary.json``; ideal without)."""
    summary = directory / "summary.json"
    if not summary.is_file():
        return "ideal"
    return str(json.loads(summary.read_text()).get("sensor", "ideal"))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("directories", nargs="+", type=Path, help="bench output directories")
    parser.add_argument("--out", type=Path, default=RESULTS / "seed_ranges.json")
    args = parser.parse_args(argv)
    # (scenario, planner) -> seed -> (interference-free, contacts); a planner's ablation name
    # "base/variant" is kept as it is.
    trials: dict[tuple[str, str], dict[int, tuple[bool, int]]] = defaultdict(dict)
    # (scenario, planner) -> seed -> the optional columns of that trial ("" where absent).
    extras: dict[tuple[str, str], dict[int, dict[str, str]]] = defaultdict(dict)
    ranges: dict[tuple[str, str], list[tuple[str, int, int, int]]] = defaultdict(list)
    for directory in args.directories:
        by_key: dict[tuple[str, str], list[tuple[int, bool, int]]] = defaultdict(list)
        sensor = _sensor(directory)
        for row in read_trials(directory, NEEDED, "seed_ranges"):
            if sensor != "ideal":  # the same scenario under another sensor is another table
                row = {**row, "scenario": f"{row['scenario']} ({sensor})"}
            if row["status"] != "ok":
                raise SystemExit(
                    f"seed_ranges: {directory}: trial {row['seed']} of {row['planner']} failed"
                )
            key = (row["scenario"], row["planner"])
            seed = int(row["seed"])
            if seed in trials[key]:
                where = (
                    "twice in this directory"
                    if any(seed == earlier for earlier, *_ in by_key[key])
                    else "in an earlier directory too"
                )
                raise SystemExit(
                    f"seed_ranges: {directory}: {row['planner']} on {row['scenario']} seed "
                    f"{seed} is {where}"
                )
            outcome = (row["interference_free"] == "true", int(row["collisions"]))
            trials[key][seed] = outcome
            extras[key][seed] = {
                name: row.get(name, "") or "" for name in ("success", *OPTIONAL_COUNTS)
            }
            by_key[key].append((seed, *outcome))
        for key, rows in by_key.items():
            free = sum(1 for _, ok, _ in rows if ok)
            label = _runs([seed for seed, _, _ in rows])
            ranges[key].append((label, len(rows), free, sum(c for *_, c in rows)))
    summary: list[dict[str, object]] = []
    for (scenario, planner), outcomes in sorted(trials.items()):
        free = sum(ok for ok, _ in outcomes.values())
        low, high = wilson_interval(free, len(outcomes))
        pooled: dict[str, object] = {}
        columns = extras[(scenario, planner)].values()
        if all(c["success"] for c in columns):
            pooled["success_rate"] = sum(c["success"] == "true" for c in columns) / len(outcomes)
        for name in OPTIONAL_COUNTS:
            if all(c[name] for c in columns):
                pooled[name] = sum(int(c[name]) for c in columns)
        summary.append(
            {
                "scenario": scenario,
                "planner": planner,
                "ranges": [
                    {"seeds": name, "trials": n, "interference_free": k, "contacts": c}
                    for name, n, k, c in ranges[(scenario, planner)]
                ],
                "trials": len(outcomes),
                "interference_free_rate": free / len(outcomes),
                "interference_free_rate_ci95": [low, high],
                "contacts": sum(c for _, c in outcomes.values()),
                **pooled,
            }
        )
    pairs: list[dict[str, object]] = []
    scenarios = sorted({scenario for scenario, _ in trials})
    for scenario in scenarios:
        planners = sorted(p for s, p in trials if s == scenario)
        for first, second in itertools.combinations(planners, 2):
            a, b = trials[(scenario, first)], trials[(scenario, second)]
            common = sorted(set(a) & set(b))
            if not common:
                continue
            paired = paired_difference(
                both=sum(1 for s in common if a[s][0] and b[s][0]),
                only_first=sum(1 for s in common if a[s][0] and not b[s][0]),
                only_second=sum(1 for s in common if b[s][0] and not a[s][0]),
                neither=sum(1 for s in common if not a[s][0] and not b[s][0]),
            )
            pairs.append(
                {
                    "scenario": scenario,
                    "planners": [first, second],
                    "trials": len(common),
                    "both_clear": paired.both,
                    "only_first_clear": paired.only_first,
                    "only_second_clear": paired.only_second,
                    "neither_clear": paired.neither,
                    "difference": paired.difference,
                    "difference_ci95": [paired.ci95_low, paired.ci95_high],
                    "mcnemar_p": paired.mcnemar_p,
                    "first_vs_second": paired.verdict,
                }
            )
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(
        json.dumps(
            {
                "directories": [str(d) for d in args.directories],
                "planners": summary,
                "pairs": pairs,
            },
            indent=2,
        )
        + "\n"
    )
    print(
        "| scenario | planner | per seed range: clear / trials (contacts) | pooled (95% CI) "
        "| contacts | while moving | wall contacts | success |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for entry in summary:
        per_range = ", ".join(
            f"{r['seeds']}: {r['interference_free']}/{r['trials']} ({r['contacts']})"
            for r in entry["ranges"]  # type: ignore[attr-defined]
        )
        low, high = entry["interference_free_rate_ci95"]  # type: ignore[misc]
        success = entry.get("success_rate")
        print(
            f"| {entry['scenario']} | {entry['planner']} | {per_range} | "
            f"{entry['interference_free_rate']:.3f} [{low:.2f}, {high:.2f}] | {entry['contacts']} "
            f"| {entry.get('collisions_while_moving', 'n/a')} "
            f"| {entry.get('wall_collisions', 'n/a')} "
            f"| {'n/a' if success is None else format(success, '.2f')} |"
        )
    print()
    print(
        "| scenario | planners | common trials | only the first clear | only the second clear "
        "| difference (95% CI) | McNemar p | first vs second |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for pair in pairs:
        first, second = pair["planners"]  # type: ignore[misc]
        d_low, d_high = pair["difference_ci95"]  # type: ignore[misc]
        print(
            f"| {pair['scenario']} | {first} vs {second} | {pair['trials']} | "
            f"{pair['only_first_clear']} | {pair['only_second_clear']} | "
            f"{pair['difference']:+.3f} [{d_low:+.3f}, {d_high:+.3f}] | "
            f"{pair['mcnemar_p']:.3g} | {pair['first_vs_second']} |"
        )
    print(f"\nwrote {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
