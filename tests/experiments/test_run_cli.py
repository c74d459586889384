"""``interpnav demo`` on the built-in default data (a fresh cache, generated once)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from _closed_loop import built_in_cache

from interpnav.cli import main


def test_demo_runs_baseline_and_says_where_the_files_are(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.setenv("INTERPNAV_CACHE", str(built_in_cache()))
    monkeypatch.chdir(tmp_path)
    assert main(["demo"]) == 0
    printed = capsys.readouterr().out
    out = tmp_path / "runs" / "baseline-0"
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["scenario"] == "baseline" and metrics["planner"] == "dt-rh"
    assert metrics["interference_free"] and metrics["reached_goal"]
    assert "first interfering prediction" in printed
    # The candidates the trees rejected, each with the person and the rule; the one taken,
    # with the rule that clears it.
    assert ": rejected (human 0 interfering because {" in printed
    assert ": admissible (human 0 not interfering because {" in printed
    assert "runs/baseline-0/" in printed
    assert str(built_in_cache()) in printed  # the dataset used, from the cache
    figures = {p.name for p in (out / "figures").iterdir()}
    assert {"paths.png", "distance.png"} <= figures
