"""``dt-rh`` under a real sensor on the true-people library and on one seen through that sensor.

Usage::

    python benchmarks/tracked_library.py [--scenarios crowd] [--sensor lidar]
        [--libraries builtin tracked] [--trials 30] [--seed 300] [--jobs 1] [--reuse]
        [--out DIR]

The built-in library's samples are the true people (exact positions, velocities from a noise-free
history, everyone in range from the first step). Under ``--sensor lidar`` the planner is given
tracks: noisy, a frame late, born only after a few detections, lost behind other people, now and
then a false one. Hypothesis (issue 32, item 6): local trees that learned from what the tracker
shows (:func:`interpnav.library.builtin.tracked_library`: the same encounters, their samples the
confirmed tracks, each labelled by the true person it follows) judge tracked situations better.
The libraries compared:

``builtin``
    the true-people library of the scenario's ``delta_th`` (today's default);
``tracked``
    the same encounters seen through the sensor and its tracker.

Every library runs ``interpnav bench SCENARIO --planners dt-rh --sensor SENSOR --dataset
LIBRARY`` on the same DEVELOPMENT seeds (300..329 by default; never the committed tables'
0..49 and 1000..1049). The table is :mod:`map_library`'s: interference-free (95% Wilson
interval), the paired counts against ``builtin`` (trials only it kept clear / only the other
did) with the exact McNemar p-value, contacts, wall contacts, success, mean time to goal.

Each run's bench outputs go to ``OUT/<scenario>-<library>/``; ``OUT`` defaults to
``benchmarks/results/tracked-library/``.
"""

from __future__ import annotations

import _common  # before numpy: one thread per library

# isort: split
import argparse
import time
from pathlib import Path
from typing import Any

from interpnav.config import sensor_profile
from interpnav.library.builtin import builtin_library, tracked_library
from interpnav.scenarios import load_scenario
from map_library import HEADER, _line, figures, paired, run_or_reuse

DEFAULT_OUT = _common.RESULTS_DIR / "tracked-library"
LIBRARIES = ("builtin", "tracked")


def library_for(label: str, scenario: str, sensor: str) -> Path:
    """The dataset of library ``label`` for ``scenario`` under ``sensor`` (cached once)."""
    delta_th_m = load_scenario(scenario).delta_th_m
    if label == "builtin":
        return builtin_library(delta_th_m, on_rebuild=print).path
    if label == "tracked":
        return tracked_library(delta_th_m, sensor_profile(sensor), on_rebuild=print).path
    raise SystemExit(
        f"tracked_library.py: unknown library {label!r}; known: {', '.join(LIBRARIES)}"
    )


def main() -> None:
    """Run ``dt-rh`` on both libraries under the sensor; write and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenarios", nargs="+", default=["crowd"])
    parser.add_argument("--sensor", default="lidar")
    parser.add_argument("--libraries", nargs="+", default=list(LIBRARIES))
    parser.add_argument("--trials", type=int, default=30)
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
            "tracked_library.py: --seed/--trials reach the seeds of the committed tables "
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
            dataset = library_for(label, scenario, args.sensor)
            datasets[scenario][label] = dataset.name
            trials[scenario][label] = run_or_reuse(
                scenario, label, dataset, args, sensor=args.sensor, script="tracked_library.py"
            )
    rows: list[dict[str, Any]] = []
    lines: list[str] = []
    for scenario in args.scenarios:
        for label in args.libraries:
            mine = trials[scenario][label]
            shown = None if label == "builtin" else paired(trials[scenario]["builtin"], mine)
            f = figures(mine)
            rows.append({"scenario": scenario, "library": label, **f, "paired": shown})
            lines.append(_line(scenario, label, f, shown))
    table = HEADER + "\n" + "\n".join(lines) + "\n"
    command = (
        f"python benchmarks/tracked_library.py --scenarios {' '.join(args.scenarios)} "
        f"--sensor {args.sensor} --libraries {' '.join(args.libraries)} --trials {args.trials} "
        f"--seed {args.seed} --jobs {args.jobs}"
    )
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "table.md").write_text(
        f"`{command}` (dt-rh under --sensor {args.sensor}, development seeds "
        f"{args.seed}..{args.seed + args.trials - 1}).\n\n" + table
    )
    print(table)
    _common.write_results(
        args.out / "summary.json",
        {
            "command": command,
            "machine": machine,
            "sensor": args.sensor,
            "seeds": [args.seed, args.seed + args.trials - 1],
            "datasets": datasets,
            "rows": rows,
            "elapsed_s": time.perf_counter() - started,
        },
    )


if __name__ == "__main__":
    main()
