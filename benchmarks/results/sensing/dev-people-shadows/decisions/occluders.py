"""Tally what limited ``dt-rh``'s speed in run directories, by the occluder's kind.

Usage (from a directory holding the runs, e.g. made with
``interpnav run corner --sensor lidar --planner dt-rh --seed S --out corner-S``)::

    python occluders.py corner doorway

For each prefix: the decisions read, and per occluder kind (``person``, ``obstacle``, ...)
the decisions whose passive-safety record names it, their mean limit (m/s), and those whose
chosen speed was within a grid step (0.2 m/s) of a limit below the top speed.
"""

from __future__ import annotations

import collections
import json
import sys
from pathlib import Path

GRID_STEP_MPS = 0.2
TOP_SPEED_MPS = 1.2


def tally(prefix: str) -> str:
    """One line for the runs ``prefix-*``."""
    count: collections.Counter[str] = collections.Counter()
    binding: collections.Counter[str] = collections.Counter()
    limits: dict[str, list[float]] = collections.defaultdict(list)
    decisions = 0
    for path in sorted(Path().glob(f"{prefix}-*/decisions.jsonl")):
        for line in path.read_text().splitlines():
            decision = json.loads(line)["decision"]
            decisions += 1
            record = decision.get("passive_safety")
            if not record:
                continue
            kind = (record.get("occluder") or {}).get("kind", "none")
            limit = float(record["limit_mps"])
            count[kind] += 1
            limits[kind].append(limit)
            speed = abs(float(decision["command"][0]))
            if limit < TOP_SPEED_MPS and speed >= limit - GRID_STEP_MPS - 1e-9:
                binding[kind] += 1
    parts = [
        f"{kind}: {n} (mean limit {sum(limits[kind]) / n:.2f} m/s, near it {binding[kind]})"
        for kind, n in count.most_common()
    ]
    return f"{prefix}: {decisions} decisions; " + "; ".join(parts)


if __name__ == "__main__":
    for name in sys.argv[1:]:
        print(tally(name))
