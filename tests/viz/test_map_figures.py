"""The figures of a run in a map draw its obstacles grey under the paths and name the nearest
obstacle of a decision (issue 31, deliverable 7); open-space figures draw no obstacle layer.

One real ``dt-rh`` run of a short corridor (``interpnav run`` on a small library, figures on).
"""

from __future__ import annotations

import io
import shutil
import sys
from contextlib import redirect_stdout
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from numpy.typing import NDArray
from PIL import Image

from interpnav.cli import main
from interpnav.viz import SceneFrame, animate_run, caption_at, draw_scene_frame, read_run_view
from interpnav.viz.common import OBSTACLE_COLOUR
from interpnav.viz.run_figures import plot_candidates, plot_paths
from interpnav.viz.scene_frame import scene_view

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "experiments"))
from _closed_loop import SHORT_CORRIDOR, small_library_path

OBSTACLE_RGB = np.array([int(OBSTACLE_COLOUR[i : i + 2], 16) for i in (1, 3, 5)])


def _obstacle_pixels(image: NDArray[np.uint8]) -> NDArray[np.bool_]:
    return np.all(np.abs(image[..., :3].astype(np.int64) - OBSTACLE_RGB) <= 3, axis=-1)


@pytest.fixture(scope="module")
def map_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    scenario = tmp_path_factory.mktemp("scenario") / "short-corridor.toml"
    scenario.write_text(SHORT_CORRIDOR)
    out = tmp_path_factory.mktemp("map") / "short-corridor-0"
    argv = ["run", str(scenario), "--dataset", str(small_library_path()), "--seed", "0"]
    with redirect_stdout(io.StringIO()):
        assert main([*argv, "--planner", "dt-rh", "--out", str(out)]) == 0
    return out


def test_the_run_view_reads_the_map_from_the_run_directory(map_run: Path, run_dir: Path) -> None:
    run = read_run_view(map_run)
    assert len(run.obstacles) == 2
    np.testing.assert_array_equal(run.obstacles[1][0], [-2.0, -1.6])
    assert read_run_view(run_dir).obstacles == ()  # open space


def test_the_paths_figure_fills_the_walls_grey(
    map_run: Path, run_dir: Path, tmp_path: Path
) -> None:
    drawn = plot_paths(read_run_view(map_run), tmp_path / "map.png")
    assert len(drawn.obstacles) == 2
    with Image.open(drawn.path) as png:
        grey = _obstacle_pixels(np.asarray(png.convert("RGB")))
    # Two 10 m x 0.2 m walls at some tens of pixels a metre: thousands of grey pixels, in two
    # long horizontal bands (the rows where a band is wider than half the figure).
    assert grey.sum() > 2000
    band_rows = np.flatnonzero(grey.sum(axis=1) > grey.shape[1] / 2)
    assert band_rows.size >= 4
    # Exactly two bands (a dotted lane drawn over a wall may split a band by a few rows).
    assert np.count_nonzero(np.diff(band_rows) > 5) == 1
    open_space = plot_paths(read_run_view(run_dir), tmp_path / "open.png")
    assert open_space.obstacles == ()
    with Image.open(open_space.path) as png:
        open_grey = _obstacle_pixels(np.asarray(png.convert("RGB")))
    # Only the shading of dark edges passes through the obstacles' grey there: no band.
    assert open_grey.sum() < grey.sum() / 10
    assert not np.any(open_grey.sum(axis=1) > open_grey.shape[1] / 2)


def test_the_animation_draws_the_walls(map_run: Path, tmp_path: Path) -> None:
    run = read_run_view(map_run)
    result = animate_run(run, tmp_path / "map.gif", max_frames=3)
    with Image.open(result.path) as gif:
        first = np.asarray(gif.convert("RGB"))
    grey = _obstacle_pixels(first)
    assert np.count_nonzero(grey.sum(axis=1) > first.shape[1] / 2) >= 2


def test_decisions_name_the_nearest_obstacle_in_captions_and_candidates(
    map_run: Path, tmp_path: Path
) -> None:
    run = read_run_view(map_run)
    first = run.decisions[0]
    assert first.nearest_obstacle == {"obstacle": 1, "distance_m": pytest.approx(1.4)}
    assert first.obstacle_text == "nearest obstacle 1: 1.40 m"
    assert (
        caption_at(run, run.row_of_step(first.step))
        .splitlines()[0]
        .endswith("nearest obstacle 1: 1.40 m")
    )
    rejecting = next(d for d in run.decisions if d.whatif_rejections)
    figure = plot_candidates(run, tmp_path / "candidates.png", step=rejecting.step)
    assert f"{rejecting.obstacle_text} from the robot's centre" in figure.texts


def _without_obstacles(run_dir: Path, target: Path) -> Path:
    """A copy of a run directory whose scenario.toml has no [[obstacles]] tables."""
    shutil.copytree(run_dir, target)
    blocks = (target / "scenario.toml").read_text().split("\n\n")
    kept = [b for b in blocks if not b.startswith("[[obstacles]]")]
    assert len(kept) == len(blocks) - 2
    (target / "scenario.toml").write_text("\n\n".join(kept))
    return target


def test_the_candidate_grid_shows_the_scene_beside_it_in_a_map_only(
    map_run: Path, tmp_path: Path
) -> None:
    run = read_run_view(map_run)
    rejecting = next(d for d in run.decisions if d.whatif_rejections)
    drawn = plot_candidates(run, tmp_path / "map.png", step=rejecting.step)
    robot = run.robot_xy[run.row_of_step(rejecting.step)]
    assert drawn.scene_window_m is not None
    x0, x1, y0, y1 = drawn.scene_window_m
    assert ((x0 + x1) / 2, (y0 + y1) / 2) == pytest.approx(tuple(robot))
    with Image.open(drawn.path) as png:
        map_png = np.asarray(png.convert("RGB"))
    # Both walls lie within 5 m of the robot: two grey bands across the panel (the figure's
    # right-hand 2.5 inches; the grid's text elsewhere has grey in its shading only).
    panel = _obstacle_pixels(map_png[:, -int(2.5 * 110) :])
    band_rows = np.flatnonzero(panel.sum(axis=1) > 100)
    assert band_rows.size >= 4
    assert np.count_nonzero(np.diff(band_rows) > 5) == 1
    bare = read_run_view(_without_obstacles(map_run, tmp_path / "bare"))
    assert bare.obstacles == ()
    plain = plot_candidates(bare, tmp_path / "plain.png", step=rejecting.step)
    assert plain.scene_window_m is None
    assert plain.texts == drawn.texts  # the text is the record's: the same
    with Image.open(plain.path) as png:
        plain_png = np.asarray(png.convert("RGB"))
    assert plain_png.shape[1] < map_png.shape[1]  # no panel
    assert not np.any(_obstacle_pixels(plain_png).sum(axis=1) > 100)


def test_the_scene_frame_paints_only_the_obstacle_grey() -> None:
    steps = 4
    scene = SceneFrame(
        robot_xy=np.column_stack([np.linspace(0.0, 1.0, steps), np.zeros(steps)]),
        robot_heading_rad=0.0,
        human_xy=np.full((steps, 1, 2), [[5.0, 1.0]]),
        intended_xy=np.full((steps, 1, 2), np.nan),
        start=np.zeros(2),
        goal=np.array([8.0, 0.0]),
        lanes_m=(0.0,),
        robot_radius_m=0.3,
        human_radius_m=0.35,
        delta_th_m=1.5,
    )
    pillar = np.array([[3.0, -2.6], [4.2, -2.6], [4.2, -1.4], [3.0, -1.4]])
    view = scene_view(np.array([[0.0, 0.0], [8.0, 0.0], [4.0, -3.0], [4.0, 2.0]]))
    plain = draw_scene_frame(scene, view)
    walled = draw_scene_frame(replace(scene, obstacles=(pillar,)), view)
    row, column = view.pixel((3.6, -2.0))
    assert np.all(np.abs(walled[row, column].astype(np.int64) - OBSTACLE_RGB) <= 3)
    assert not np.all(np.abs(plain[row, column].astype(np.int64) - OBSTACLE_RGB) <= 3)
    # Nothing outside the pillar's pixels changed.
    top, left = view.pixel(pillar[3])
    bottom, right = view.pixel(pillar[1])
    changed = np.any(walled != plain, axis=2)
    changed[top - 2 : bottom + 3, left - 2 : right + 3] = False
    assert not changed.any()


def test_the_paths_figure_marks_the_hidden_space_that_held_the_speed(
    map_run: Path, tmp_path_factory: pytest.TempPathFactory
) -> None:
    scenario = tmp_path_factory.mktemp("scenario-lidar") / "short-corridor.toml"
    scenario.write_text(SHORT_CORRIDOR)
    out = tmp_path_factory.mktemp("lidar") / "short-corridor-0"
    argv = ["run", str(scenario), "--dataset", str(small_library_path()), "--seed", "0"]
    with redirect_stdout(io.StringIO()):
        assert main([*argv, "--sensor", "lidar", "--no-figures", "--out", str(out)]) == 0
    run = read_run_view(out)
    recorded = [d.passive_safety for d in run.decisions if d.passive_safety is not None]
    points = [r["point"] for r in recorded if r["point"] is not None]
    assert points  # the first decision has seen nothing yet, at least
    drawn = plot_paths(run, out / "paths.png")
    np.testing.assert_array_equal(drawn.hidden_xy, np.array(points))
    # Under the ideal sensor nothing is hidden and nothing is drawn.
    assert plot_paths(read_run_view(map_run), out / "ideal.png").hidden_xy.shape == (0, 2)
