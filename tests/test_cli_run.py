"""``interpnav run``: the run directory and summary, and one-line errors for bad input."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from interpnav.cli import main
from interpnav.config import DatasetConfig, LibraryConfig, WorldConfig, replace
from interpnav.io import create
from interpnav.library.generator import build_dataset
from interpnav.scenarios import load_scenario


def _library(path: Path, **changes: object) -> Path:
    dataset = DatasetConfig(runs_per_command=1, encounter_duration_s=8.0)
    world = WorldConfig()
    if "lanes_m" in changes:
        dataset = replace(dataset, lanes_m=changes["lanes_m"])
    if "delta_th_m" in changes:
        world = replace(world, delta_th_m=changes["delta_th_m"])
    samples, metadata = build_dataset(
        LibraryConfig(dataset=dataset, world=world), seed=0, progress=False
    )
    create(path, samples, metadata)
    return path


@pytest.fixture(scope="module")
def tiny_library(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _library(tmp_path_factory.mktemp("data") / "tiny")


def _one_line_error(capsys: pytest.CaptureFixture[str], argv: list[str]) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("interpnav: error: ")
    return lines[0]


def test_unknown_scenario_lists_the_known_ones(capsys: pytest.CaptureFixture[str]) -> None:
    line = _one_line_error(capsys, ["run", "nowhere"])
    for name in ("baseline", "online-learning", "crowd", "lab-1", "lab-2"):
        assert name in line


def test_a_folder_given_as_a_scenario_file(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    folder = tmp_path / "scene.toml"
    folder.mkdir()
    line = _one_line_error(capsys, ["run", str(folder), "--no-figures"])
    assert str(folder) in line and "is a folder" in line


def test_a_folder_named_like_a_built_in_does_not_hide_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # A bench writes its output to a folder named after the scenario; run again beside it,
    # the name must still mean the built-in scenario.
    (tmp_path / "corner").mkdir()
    monkeypatch.chdir(tmp_path)
    scenario = load_scenario("corner")
    assert scenario.source == "<builtin>/corner.toml"
    assert scenario.config.obstacles


def test_a_scenario_file_with_a_bad_key(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    path = tmp_path / "scene.toml"
    path.write_text("[scenario]\nrobot_goal = [6.0, 0.0]\n\n[planner]\nnominal_speed = 0.6\n")
    line = _one_line_error(capsys, ["run", str(path), "--no-figures"])
    assert "planner.nominal_speed" in line and str(path) in line


def test_a_dataset_whose_threshold_disagrees(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    library = _library(tmp_path / "dth1", delta_th_m=1.0)
    line = _one_line_error(capsys, ["run", "baseline", "--dataset", str(library)])
    assert "delta_th" in line and "1.0" in line and "1.5" in line


def test_a_dataset_whose_lane_set_disagrees(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    library = _library(tmp_path / "lanes", lanes_m=(-1.0, 0.0, 1.0))
    line = _one_line_error(capsys, ["run", "baseline", "--dataset", str(library)])
    assert "lane set" in line


def test_a_missing_dataset(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    line = _one_line_error(capsys, ["run", "baseline", "--dataset", str(tmp_path / "none")])
    assert str(tmp_path / "none") in line


def test_run_writes_the_directory_and_prints_the_summary(
    capsys: pytest.CaptureFixture[str], tiny_library: Path, tmp_path: Path
) -> None:
    out = tmp_path / "run"
    argv = ["run", "baseline", "--dataset", str(tiny_library), "--seed", "3", "--planner", "dt"]
    assert main([*argv, "--out", str(out), "--no-figures", "--robot", "omni"]) == 0
    printed = capsys.readouterr().out
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["seed"] == 3 and metrics["planner"] == "dt"
    assert metrics["robot_model"] == "omni"
    assert "interference-free" in printed and "min distance" in printed
    assert f"{metrics['min_distance_m']:.2f} m" in printed
    if metrics["interfering_predictions"]:
        assert "first interfering prediction" in printed
        assert "Interfering because: {" in printed
    for name in ("decisions.jsonl", "trajectory.csv", "humans.csv", "scenario.toml"):
        assert (out / name).is_file()


def test_straight_needs_no_dataset_and_whatif_is_recorded(
    capsys: pytest.CaptureFixture[str], tiny_library: Path, tmp_path: Path
) -> None:
    assert (
        main(
            ["run", "lab-1", "--planner", "straight", "--out", str(tmp_path / "s"), "--no-figures"]
        )
        == 0
    )
    assert json.loads((tmp_path / "s" / "metrics.json").read_text())["planner"] == "straight"
    out = tmp_path / "w"
    argv = ["run", "baseline", "--dataset", str(tiny_library), "--planner", "dt"]
    argv += ["--correction", "whatif"]
    assert main([*argv, "--out", str(out), "--no-figures"]) == 0
    assert json.loads((out / "metrics.json").read_text())["correction"] == "whatif"
    capsys.readouterr()


def test_the_default_planner_explains_every_command(
    capsys: pytest.CaptureFixture[str], tiny_library: Path, tmp_path: Path
) -> None:
    out = tmp_path / "rh"
    argv = ["run", "baseline", "--dataset", str(tiny_library), "--out", str(out), "--no-figures"]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert json.loads((out / "metrics.json").read_text())["planner"] == "dt-rh"
    records = [json.loads(line) for line in (out / "decisions.jsonl").read_text().splitlines()]
    assert records
    for record in records:
        decision = record["decision"]
        options = decision["whatif"]
        assert options, "every dt-rh decision lists the candidates it judged"
        chosen = options[-1]
        assert decision["command"] == chosen["command"]
        if decision["action"] == "failsafe":
            # The safety fallback: its clearance is what the choice rests on.
            assert not chosen["admissible"] and chosen["fallback"]
            assert "constant-velocity clearance" in chosen["text"]
        else:
            assert chosen["admissible"]
            for prediction in chosen["predictions"]:
                assert f"human {prediction['human_id']} not interfering because" in chosen["text"]
        for rejected in options[:-1]:
            assert not rejected["admissible"]
            assert "interfering because" in rejected["text"] or "clearance" in rejected["text"]
    if any(not o["admissible"] for r in records for o in r["decision"]["whatif"]):
        assert "first interfering prediction" in printed and ": rejected (" in printed
