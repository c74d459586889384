"""Run figures draw exactly the recorded data: paths, distances, timeline, trees."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from interpnav.metrics import episode_metrics
from interpnav.types import EpisodeRecord
from interpnav.viz import (
    VizError,
    plot_correction_tree,
    plot_distances,
    plot_paths,
    plot_prediction_tree,
    plot_timeline,
    read_run_view,
)


def _check_png(path: Path, min_width: int = 400, min_height: int = 250) -> None:
    assert path.is_file() and path.stat().st_size > 10_000
    with Image.open(path) as image:
        assert image.format == "PNG"
        assert image.size[0] >= min_width and image.size[1] >= min_height


def _decision_lines(run_dir: Path) -> list[dict]:  # type: ignore[type-arg]
    return [json.loads(line) for line in (run_dir / "decisions.jsonl").read_text().splitlines()]


def test_reader_gives_the_simulated_episode(recorded_run: tuple[Path, EpisodeRecord]) -> None:
    run_dir, episode = recorded_run
    run = read_run_view(run_dir)
    rows = run.steps.shape[0]
    np.testing.assert_allclose(run.robot_xy, episode.robot_position[:rows])
    np.testing.assert_array_equal(run.human_ids, episode.human_ids)
    np.testing.assert_allclose(run.human_xy, episode.human_position[:rows], equal_nan=True)
    # humans.csv has a row only where the person is in the scene, so the intended path is known
    # there only.
    present = np.isfinite(episode.human_position[:rows, :, 0])
    np.testing.assert_allclose(
        run.intended_xy[present], episode.intended_position[:rows][present], equal_nan=True
    )
    assert np.all(np.isnan(run.intended_xy[~present]))
    assert run.delta_th_m == episode.delta_th_m
    np.testing.assert_allclose(run.goal, episode.robot_goal)
    assert len(run.decisions) == len(_decision_lines(run_dir))


def test_distance_curve_is_the_recorded_distance(
    recorded_run: tuple[Path, EpisodeRecord], tmp_path: Path
) -> None:
    run_dir, episode = recorded_run
    figure = plot_distances(read_run_view(run_dir), tmp_path / "distance.png")
    _check_png(figure.path)
    # Recomputed straight from the CSV files, independently of the reader.
    robot = {}
    with (run_dir / "trajectory.csv").open() as handle:
        for row in csv.DictReader(handle):
            robot[int(row["step"])] = (float(row["x"]), float(row["y"]))
    columns = {int(h): j for j, h in enumerate(figure.human_ids)}
    expected = np.full(figure.distances.shape, math.nan)
    with (run_dir / "humans.csv").open() as handle:
        for row in csv.DictReader(handle):
            step = int(row["step"])
            rx, ry = robot[step]
            expected[columns[int(row["human_id"])], step] = math.hypot(
                float(row["x"]) - rx, float(row["y"]) - ry
            )
    np.testing.assert_allclose(figure.distances, expected, equal_nan=True)
    assert figure.delta_th_m == 1.5
    assert figure.minimum_m == pytest.approx(episode_metrics(episode).min_robot_human_distance_m)


def test_paths_highlight_the_first_interfering_prediction(run_dir: Path, tmp_path: Path) -> None:
    run = read_run_view(run_dir)
    figure = plot_paths(run, tmp_path / "paths.png")
    _check_png(figure.path)
    first = next(
        d
        for d in _decision_lines(run_dir)
        if any(p["interfering"] for p in d["decision"]["predictions"])
    )
    assert figure.prediction_step == first["step"]
    np.testing.assert_allclose(
        figure.prediction_point, [first["query_state"]["x"], first["query_state"]["y"]]
    )
    interfering = [p["human_id"] for p in first["decision"]["predictions"] if p["interfering"]]
    columns = [int(np.searchsorted(run.human_ids, h)) for h in interfering]
    np.testing.assert_allclose(figure.prediction_human_xy, run.human_xy[first["step"], columns])
    # Markers fade as time increases.
    assert np.all(np.diff(figure.marker_alpha) < 0)
    assert figure.marker_rows[0] == 0
    assert np.isfinite(figure.ghost_xy).all(axis=1).any()


def test_timeline_rows_are_the_recorded_predictions_and_modes(
    run_dir: Path, tmp_path: Path
) -> None:
    run = read_run_view(run_dir)
    figure = plot_timeline(run, tmp_path / "timeline.png")
    _check_png(figure.path, min_height=200)
    decisions = _decision_lines(run_dir)
    for record in decisions:
        step = record["step"]
        seen = {p["human_id"]: p["interfering"] for p in record["decision"]["predictions"]}
        for j, human_id in enumerate(figure.human_ids):
            expected = -1 if int(human_id) not in seen else int(seen[int(human_id)])
            assert figure.prediction[j, step] == expected
    # Between decisions, the latest decision holds.
    steps = [d["step"] for d in decisions]
    held_step = steps[1] - 1
    assert held_step > steps[0]
    np.testing.assert_array_equal(figure.prediction[:, held_step], figure.prediction[:, steps[0]])
    with (run_dir / "trajectory.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    np.testing.assert_array_equal(
        figure.modes["correction"], [r["mode"] == "correct" for r in rows]
    )
    np.testing.assert_array_equal(
        figure.modes["ghost tracking"], [r["ghost_x"] != "" for r in rows]
    )
    assert figure.modes["correction"].any()


def test_prediction_tree_of_the_run_bolds_the_recorded_path(run_dir: Path, tmp_path: Path) -> None:
    run = read_run_view(run_dir)
    drawing = plot_prediction_tree(run, tmp_path / "prediction_tree.png")
    _check_png(drawing.path)
    first = next(
        d
        for d in _decision_lines(run_dir)
        if any(
            p["interfering"]
            and str(p["human_id"]) in d["local_trees"]
            and len(d["local_trees"][str(p["human_id"])]["feature"]) > 1
            for p in d["decision"]["predictions"]
        )
    )
    prediction = next(p for p in first["decision"]["predictions"] if p["interfering"])
    assert drawing.bold_nodes == tuple(prediction["decision_path"])
    tree = first["local_trees"][str(prediction["human_id"])]
    assert tree["interfering"][drawing.bold_nodes[-1]] is True


def test_correction_tree_bolds_the_chosen_counterfactual(run_dir: Path, tmp_path: Path) -> None:
    run = read_run_view(run_dir)
    drawing = plot_correction_tree(run, tmp_path / "correction_tree.png")
    _check_png(drawing.path)
    record = next(d for d in _decision_lines(run_dir) if d["correction_tree"] is not None)
    correction = record["decision"]["correction"]
    assert drawing.bold_nodes == tuple(correction["decision_path"])
    leaf = drawing.bold_nodes[-1]
    assert record["correction_tree"]["interfering"][leaf] is False
    assert correction["chosen"]["rule"]["leaf_id"] == leaf
    assert set(record["correction_tree"]["feature_names"]) == {"v_r", "lane"}


def test_asking_for_a_missing_decision_is_an_error(run_dir: Path, tmp_path: Path) -> None:
    run = read_run_view(run_dir)
    with pytest.raises(VizError, match="no decision at step 1"):
        plot_prediction_tree(run, tmp_path / "x.png", step=1)


def test_missing_or_broken_run_files_are_named(tmp_path: Path, run_dir: Path) -> None:
    with pytest.raises(VizError, match="does not exist"):
        read_run_view(tmp_path / "nowhere")
    broken = tmp_path / "broken"
    broken.mkdir()
    for name in ("metrics.json", "trajectory.csv", "scenario.toml", "decisions.jsonl"):
        (broken / name).write_text((run_dir / name).read_text())
    with pytest.raises(VizError, match=r"humans\.csv: no such file"):
        read_run_view(broken)
    (broken / "humans.csv").write_text((run_dir / "humans.csv").read_text())
    (broken / "decisions.jsonl").write_text('{"step": 0, "time_s": 0.0, "decision": {}}\n{oops\n')
    with pytest.raises(VizError, match=r"decisions\.jsonl:2: not valid JSON"):
        read_run_view(broken)
