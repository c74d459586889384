"""Reading ETH/UCY pedestrian recordings and describing their scenes."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from interpnav.io.ethucy import (
    PedestrianTrack,
    Recording,
    RecordingError,
    crossing_line,
    density_at,
    density_over_time,
    finite_difference_velocities,
    load_recording,
    main_flow_direction,
    occupied_area_m2,
)
from interpnav.types import InterpnavError

REPO_ROOT = Path(__file__).resolve().parents[2]

#: Pedestrian counts of the shared files, from their README.
README_PEDESTRIANS = {
    "biwi_eth.txt": 360,
    "biwi_hotel.txt": 389,
    "crowds_zara01.txt": 148,
    "crowds_zara02.txt": 204,
    "crowds_zara03.txt": 137,
    "students001.txt": 415,
    "students003.txt": 434,
}


def _shared_data() -> Path:
    for candidate in (
        REPO_ROOT.parent / "shared" / "data" / "eth-ucy",
        REPO_ROOT / ".." / "shared" / "data" / "eth-ucy",
    ):
        if candidate.is_dir():
            return candidate
    pytest.skip(f"the ETH/UCY files are not at {REPO_ROOT.parent / 'shared' / 'data' / 'eth-ucy'}")


def _write(tmp_path: Path, text: str, name: str = "scene.txt") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


# Pedestrian 1 walks +x at 1 m per 0.4 s step = 2.5 m/s, then speeds up; pedestrian 2 stands
# for two steps. Rows are interleaved and out of frame order, as in the real files.
EXCERPT = """\
10\t1.0\t1.0\t0.0
0\t1.0\t0.0\t0.0
0\t2.0\t5.0\t5.0
20\t1.0\t3.0\t0.0
10\t2.0\t5.0\t5.0
30\t1.0\t5.0\t1.0
"""


def test_velocities_are_central_differences_with_one_sided_ends(tmp_path: Path) -> None:
    recording = load_recording(_write(tmp_path, EXCERPT))
    walker = next(t for t in recording.tracks if t.pedestrian_id == 1)
    np.testing.assert_allclose(walker.times_s, [0.0, 0.4, 0.8, 1.2])
    np.testing.assert_allclose(walker.positions, [[0, 0], [1, 0], [3, 0], [5, 1]])
    # ends: (1-0)/0.4 and ((5,1)-(3,0))/0.4; inside: (3-0)/0.8 and ((5,1)-(1,0))/0.8
    np.testing.assert_allclose(
        walker.velocities, [[2.5, 0.0], [3.75, 0.0], [5.0, 1.25], [5.0, 2.5]]
    )
    np.testing.assert_allclose(walker.speeds[3], math.hypot(5.0, 2.5))
    stander = next(t for t in recording.tracks if t.pedestrian_id == 2)
    np.testing.assert_allclose(stander.velocities, np.zeros((2, 2)))


def test_frames_per_step_is_inferred_and_time_parameters_scale_time(tmp_path: Path) -> None:
    path = _write(tmp_path, EXCERPT)
    inferred = load_recording(path)
    assert inferred.time_step_s == pytest.approx(0.4)
    # Declaring 5 frames a step makes every row gap 2 steps long (one missed detection each,
    # filled in): twice the time, half the speed.
    halved = load_recording(path, frames_per_step=5)
    walker = next(t for t in halved.tracks if t.pedestrian_id == 1)
    np.testing.assert_allclose(walker.times_s, 0.4 * np.arange(7))
    np.testing.assert_array_equal(walker.interpolated, [False, True] * 3 + [False])
    np.testing.assert_allclose(walker.velocities[0], [1.25, 0.0])
    slow = load_recording(path, time_step_s=1.0, time_scale=2.0)
    assert slow.time_step_s == pytest.approx(2.0)
    walker = next(t for t in slow.tracks if t.pedestrian_id == 1)
    np.testing.assert_allclose(walker.velocities[0], [0.5, 0.0])


def test_single_row_track_has_zero_velocity(tmp_path: Path) -> None:
    recording = load_recording(_write(tmp_path, "0 7 1.5 2.5\n"))
    (track,) = recording.tracks
    assert track.pedestrian_id == 7
    np.testing.assert_array_equal(track.velocities, [[0.0, 0.0]])
    np.testing.assert_array_equal(track.position_at(0.0), [1.5, 2.5])


def test_position_at_interpolates_and_refuses_times_outside_the_track(tmp_path: Path) -> None:
    recording = load_recording(_write(tmp_path, EXCERPT))
    walker = next(t for t in recording.tracks if t.pedestrian_id == 1)
    np.testing.assert_allclose(walker.position_at(0.6), [2.0, 0.0])
    np.testing.assert_allclose(walker.position_at(1.0), [4.0, 0.5])
    np.testing.assert_allclose(walker.velocity_at(0.2), [3.125, 0.0])
    with pytest.raises(RecordingError, match=r"pedestrian 1 .* not at 1\.30 s"):
        walker.position_at(1.3)


def test_recording_helpers(tmp_path: Path) -> None:
    recording = load_recording(_write(tmp_path, EXCERPT))
    assert recording.time_range() == pytest.approx((0.0, 1.2))
    assert recording.bounds() == pytest.approx((0.0, 0.0, 5.0, 5.0))
    assert {t.pedestrian_id for t in recording.present_at(0.4)} == {1, 2}
    assert {t.pedestrian_id for t in recording.present_at(0.8)} == {1}
    np.testing.assert_allclose(recording.step_times(), [0.0, 0.4, 0.8, 1.2])
    np.testing.assert_array_equal(recording.count_present(recording.step_times()), [2, 2, 1, 1])
    assert recording.pedestrian_ids == (1, 2)


@pytest.mark.parametrize(
    ("text", "line", "what"),
    [
        ("0 1 0 0\n10 1 1 0 9\n", 2, "expected 4 columns"),
        ("0 1 0 0\n10 1 1\n", 2, "expected 4 columns"),
        ("0 1 0 0\n\n10 1 abc 0\n", 3, "not a number"),
        ("0 1 0 0\n10 1 nan 0\n", 2, "finite"),
        ("0 1 0 0\n10 1 inf 0\n", 2, "finite"),
        ("0 1 0 0\n10 1.5 1 0\n", 2, "not an integer"),
        ("0 1 0 0\n0 2 3 3\n10 1 1 0\n0 1 0.1 0\n", 4, "already has a row for frame 0 .line 1."),
    ],
)
def test_malformed_rows_name_the_file_and_line(
    tmp_path: Path, text: str, line: int, what: str
) -> None:
    path = _write(tmp_path, text)
    with pytest.raises(RecordingError, match=rf"scene\.txt, line {line}: .*{what}"):
        load_recording(path)


def test_missing_and_empty_files_are_clear_errors(tmp_path: Path) -> None:
    with pytest.raises(RecordingError, match="no such recording file"):
        load_recording(tmp_path / "absent.txt")
    with pytest.raises(RecordingError, match="no rows"):
        load_recording(_write(tmp_path, "\n# only a comment\n\n", "empty.txt"))
    assert issubclass(RecordingError, InterpnavError)


def test_frames_off_the_step_grid_are_refused(tmp_path: Path) -> None:
    path = _write(tmp_path, "0 1 0 0\n10 1 1 0\n20 1 2 0\n25 1 2.5 0\n")
    with pytest.raises(RecordingError, match=r"line 4: frame 25 .* pass frames_per_step"):
        load_recording(path)


def test_short_gaps_are_interpolated_and_long_gaps_split_the_track(tmp_path: Path) -> None:
    # Pedestrian 1 misses frames 20 and 30 (2 steps), then vanishes for 9 steps.
    path = _write(tmp_path, "0 1 0 0\n10 1 1 0\n40 1 4 0\n50 1 5 0\n150 1 20 0\n160 1 21 0\n")
    recording = load_recording(path, max_gap_steps=3)
    first, second = recording.tracks
    assert first.pedestrian_id == second.pedestrian_id == 1
    np.testing.assert_allclose(first.times_s, [0.0, 0.4, 0.8, 1.2, 1.6, 2.0])
    np.testing.assert_allclose(first.positions[:, 0], [0, 1, 2, 3, 4, 5])
    np.testing.assert_array_equal(first.interpolated, [False, False, True, True, False, False])
    np.testing.assert_allclose(first.velocities[:, 0], np.full(6, 2.5))
    np.testing.assert_allclose(second.times_s, [6.0, 6.4])
    assert not second.interpolated.any()
    # A tighter limit splits at the short gap too.
    assert len(load_recording(path, max_gap_steps=1).tracks) == 3


def test_bad_parameters_are_refused(tmp_path: Path) -> None:
    path = _write(tmp_path, EXCERPT)
    with pytest.raises(RecordingError, match="time_step_s"):
        load_recording(path, time_step_s=0.0)
    with pytest.raises(RecordingError, match="time_scale"):
        load_recording(path, time_scale=-1.0)
    with pytest.raises(RecordingError, match="frames_per_step"):
        load_recording(path, frames_per_step=0)
    with pytest.raises(RecordingError, match="max_gap_steps"):
        load_recording(path, max_gap_steps=-1)


def test_finite_differences_on_uneven_times() -> None:
    times = np.array([0.0, 1.0, 3.0])
    positions = np.array([[0.0, 0.0], [1.0, 2.0], [5.0, 2.0]])
    np.testing.assert_allclose(
        finite_difference_velocities(times, positions), [[1, 2], [5 / 3, 2 / 3], [2, 0]]
    )


def _straight_walkers(angle: float, *, n: int = 6, speed_mps: float = 1.2) -> Recording:
    """Walkers side by side, alternately in both directions along the axis at ``angle`` (rad)."""
    direction = np.array([math.cos(angle), math.sin(angle)])
    normal = np.array([-direction[1], direction[0]])
    times = 0.4 * np.arange(10, dtype=np.float64)
    tracks = []
    for i in range(n):
        sign = 1.0 if i % 2 == 0 else -1.0
        positions = (
            normal * (i - n / 2)
            + sign * speed_mps * times[:, None] * direction
            + np.array([20.0, 20.0])
        )
        tracks.append(
            PedestrianTrack(
                pedestrian_id=i,
                times_s=times,
                positions=positions,
                velocities=finite_difference_velocities(times, positions),
            )
        )
    return Recording(path=Path("synthetic"), time_step_s=0.4, tracks=tuple(tracks))


@pytest.mark.parametrize("angle_deg", [0.0, 30.0, 90.0, 135.0])
def test_main_flow_is_the_axis_of_opposite_streams(angle_deg: float) -> None:
    angle = math.radians(angle_deg)
    flow = main_flow_direction(_straight_walkers(angle))
    assert 0.0 <= flow < math.pi
    assert flow == pytest.approx(angle % math.pi, abs=1e-9)


def test_main_flow_needs_someone_walking(tmp_path: Path) -> None:
    recording = load_recording(_write(tmp_path, "0 1 0 0\n10 1 0 0\n"))
    with pytest.raises(RecordingError, match="nobody walks"):
        main_flow_direction(recording)


def test_occupied_area_and_density(tmp_path: Path) -> None:
    recording = load_recording(_write(tmp_path, EXCERPT))
    # 1 m cells from (0, 0) holding a row: (0,0) (1,0) (3,0) (5,1) (5,5).
    assert occupied_area_m2(recording) == pytest.approx(5.0)
    assert occupied_area_m2(recording, cell_m=10.0) == pytest.approx(100.0)
    times, density = density_over_time(recording, area_m2=4.0)
    np.testing.assert_allclose(times, [0.0, 0.4, 0.8, 1.2])
    np.testing.assert_allclose(density, [0.5, 0.5, 0.25, 0.25])
    assert density_at(recording, 0.4, 4.0) == pytest.approx(0.5)
    with pytest.raises(RecordingError, match="area_m2"):
        density_at(recording, 0.4, 0.0)


def test_crossing_line_is_perpendicular_to_flow_through_people_and_seeded() -> None:
    recording = _straight_walkers(0.0)  # flow along x; people between y = 17 and y = 22
    window_x = np.concatenate([t.positions[t.times_s <= 2.0, 0] for t in recording.tracks])
    lines = [crossing_line(recording, 0.0, 2.0, np.random.default_rng(s), 3.0) for s in range(30)]
    directions = set()
    for start, goal in lines:
        assert np.linalg.norm(goal - start) == pytest.approx(3.0)
        assert goal[0] == pytest.approx(start[0], abs=1e-9)  # across the x flow
        assert np.min(np.abs(window_x - start[0])) < 1e-9  # at a place someone was in the window
        assert 17.0 - 1e-9 <= min(start[1], goal[1]) and max(start[1], goal[1]) <= 22.0 + 1e-9
        directions.add(bool(goal[1] > start[1]))
    assert directions == {True, False}
    assert len({round(float(start[0]), 6) for start, _ in lines}) > 5
    again = crossing_line(recording, 0.0, 2.0, np.random.default_rng(3), 3.0)
    np.testing.assert_array_equal(again[0], lines[3][0])
    np.testing.assert_array_equal(again[1], lines[3][1])


def test_crossing_line_longer_than_the_walked_span_is_centred_on_it() -> None:
    start, goal = crossing_line(_straight_walkers(0.0), 0.0, 2.0, np.random.default_rng(1), 9.0)
    assert sorted([start[1], goal[1]]) == pytest.approx([15.0, 24.0])


def test_crossing_line_refuses_an_empty_window() -> None:
    with pytest.raises(RecordingError, match=r"nobody is recorded between 100\.00 s"):
        crossing_line(_straight_walkers(0.0), 100.0, 5.0, np.random.default_rng(0), 6.0)


@pytest.mark.parametrize("name", sorted(README_PEDESTRIANS))
def test_shared_files_match_their_readme_and_walk_plausibly(name: str) -> None:
    path = _shared_data() / name
    if not path.is_file():
        pytest.skip(f"{path} is absent")
    recording = load_recording(path)
    assert len(recording.pedestrian_ids) == README_PEDESTRIANS[name]
    assert len(recording.tracks) == README_PEDESTRIANS[name]  # no long gaps in these files
    walking = np.concatenate([t.speeds[t.speeds >= 0.2] for t in recording.tracks])
    median_mps = float(np.median(walking))
    if name == "biwi_eth.txt":
        # The known resampled time base: about 1.6 times too fast until rescaled.
        assert median_mps > 2.0
        rescaled = load_recording(path, time_scale=1 / 0.6)
        walking = np.concatenate([t.speeds[t.speeds >= 0.2] for t in rescaled.tracks])
        median_mps = float(np.median(walking))
    assert 0.5 <= median_mps <= 2.0
