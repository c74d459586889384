"""The side-by-side rows of ``benchmarks/counterfactual_closed_loop.py``."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

from interpnav.experiments.stats import TrialOutcome, summarize_planner, wilson_interval

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "counterfactual_closed_loop.py"


def _load() -> ModuleType:
    sys.path.insert(0, str(SCRIPT.parent))  # as when run: ``_common`` beside it
    spec = importlib.util.spec_from_file_location("counterfactual_closed_loop", SCRIPT)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


closed_loop = _load()


def _trial(trial: int, free: bool, applied: int, valid: int) -> TrialOutcome:
    return TrialOutcome(
        scenario="crowd",
        planner="dt-rh",
        trial=trial,
        seed=trial,
        status="ok",
        interference_free=free,
        success=True,
        collisions=trial,
        applied_corrections=applied,
        valid_corrections=valid,
        correction_validity=valid / applied if applied else None,
    )


def test_a_row_holds_both_rates_with_their_intervals() -> None:
    outcomes = [_trial(0, True, 8, 8), _trial(1, False, 4, 1), _trial(2, True, 0, 0)]
    row = closed_loop.row("crowd", "counterfactual", summarize_planner("dt-rh", outcomes))
    assert row["interference_free_rate"] == 2 / 3
    assert row["interference_free_rate_ci95"] == list(wilson_interval(2, 3))
    assert (row["applied_corrections"], row["valid_corrections"]) == (12, 9)
    assert row["correction_validity_ci95"] == list(wilson_interval(9, 12))
    cells = [c.strip() for c in row["text"].strip("|").split("|")]
    header = [c.strip() for c in closed_loop.HEADER.splitlines()[0].strip("|").split("|")]
    assert len(cells) == len(header)
    low, high = wilson_interval(9, 12)
    assert cells[:4] == ["crowd", "dt-rh", "counterfactual", "3"]
    assert cells[5] == f"0.75 [{low:.2f}, {high:.2f}]" and cells[6:8] == ["12", "3"]
