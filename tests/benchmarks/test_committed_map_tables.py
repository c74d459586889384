"""The committed map tables (issue 31): no person's disc overlapped an obstacle by more than
0.05 m in any committed trial, and every table's trials ran."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

#: Issue 31: no person's disc overlaps an obstacle by more than this, m.
MAX_OBSTACLE_OVERLAP_M = 0.05

RESULTS = Path(__file__).resolve().parents[2] / "benchmarks" / "results"
MAP_SCENARIOS = {"corridor", "doorway", "corner", "hall"}
#: Map scenarios of the development probes only (``maps/dev-keep-right/corner-right.toml``).
PROBE_MAP_SCENARIOS = {"corner-right.toml"}


def _map_trials() -> list[tuple[Path, dict[str, str]]]:
    rows = []
    for path in sorted(RESULTS.rglob("trials.csv")):
        with path.open(newline="") as handle:
            for row in csv.DictReader(handle):
                if row["scenario"] in MAP_SCENARIOS | PROBE_MAP_SCENARIOS:
                    rows.append((path, row))
    return rows


def test_the_map_tables_are_committed() -> None:
    scenarios = {row["scenario"] for _, row in _map_trials()}
    assert scenarios == MAP_SCENARIOS | PROBE_MAP_SCENARIOS


@pytest.mark.parametrize("scenario", sorted(MAP_SCENARIOS | PROBE_MAP_SCENARIOS))
def test_no_committed_trial_has_a_person_deep_in_an_obstacle(scenario: str) -> None:
    rows = [(path, row) for path, row in _map_trials() if row["scenario"] == scenario]
    assert rows
    for path, row in rows:
        assert row["status"] == "ok", f"{path}: {row['planner']} seed {row['seed']} failed"
        overlap = float(row["max_obstacle_overlap_m"])
        assert 0.0 <= overlap <= MAX_OBSTACLE_OVERLAP_M, (
            f"{path}: {row['planner']} seed {row['seed']}: {overlap:.3f} m"
        )
