"""What real crowds look like: walking speeds, head counts and densities of the ETH/UCY scenes.

These numbers justify the simulated crowd parameters (speeds, densities) of the crowd
scenarios. To keep them honest:

- a pedestrian's walking speed is the median of the speeds of their rows; pedestrians whose
  walking speed is below ``STANDING_SPEED_MPS`` count as standing, are left out of the speed
  statistics and reported as a fraction;
- tracks of fewer than ``MIN_ROWS_FOR_SPEED`` rows have no meaningful speed and are left out of
  both (their number is reported);
- ``biwi_eth`` is read with ``time_scale = 1 / 0.6`` (its frame numbers were resampled; see the
  data README); its uncorrected median speed is reported too;
- density is people present divided by the occupied area (the 1 m cells anyone walked on), not
  by the bounding box; the local density around each person (others within 2 m) is reported
  beside it because a scene-wide average hides clusters.

Usage::

    .venv/bin/python benchmarks/ethucy_statistics.py [--data DIR] [--out FILE]
"""

from __future__ import annotations

import _common

# isort: split

import argparse
import math
from pathlib import Path
from typing import Any, Final

import numpy as np

from interpnav.io.ethucy import (
    Recording,
    density_over_time,
    load_recording,
    main_flow_direction,
    occupied_area_m2,
)

REPO_ROOT: Final[Path] = Path(__file__).resolve().parents[1]
DEFAULT_DATA: Final[Path] = REPO_ROOT.parent / "shared" / "data" / "eth-ucy"
DEFAULT_OUT: Final[Path] = REPO_ROOT / "benchmarks" / "results" / "ethucy_statistics.json"

#: A pedestrian whose median row speed is below this is standing, m/s.
STANDING_SPEED_MPS: Final[float] = 0.2
#: Tracks shorter than this many rows (0.8 s at 0.4 s a step) have no meaningful speed.
MIN_ROWS_FOR_SPEED: Final[int] = 3
#: Radius within which neighbours count toward the local density around a person, m.
LOCAL_RADIUS_M: Final[float] = 2.0
#: The resampled time base of biwi_eth: speeds at 0.4 s a step are 1/0.6 times too fast.
TIME_SCALE: Final[dict[str, float]] = {"biwi_eth": 1.0 / 0.6}
SCENES: Final[tuple[str, ...]] = (
    "biwi_eth",
    "biwi_hotel",
    "crowds_zara01",
    "crowds_zara02",
    "crowds_zara03",
    "students001",
    "students003",
)


def _quantiles(values: np.ndarray[Any, Any]) -> dict[str, float]:
    if values.size == 0:
        return {"mean": math.nan, "median": math.nan, "p10": math.nan, "p90": math.nan}
    return {
        "mean": round(float(np.mean(values)), 3),
        "median": round(float(np.median(values)), 3),
        "p10": round(float(np.percentile(values, 10)), 3),
        "p90": round(float(np.percentile(values, 90)), 3),
    }


def _positions_by_step(recording: Recording) -> dict[int, list[np.ndarray[Any, Any]]]:
    t_first, _ = recording.time_range()
    by_step: dict[int, list[np.ndarray[Any, Any]]] = {}
    for track in recording.tracks:
        steps = np.round((track.times_s - t_first) / recording.time_step_s).astype(np.int64)
        for step, position in zip(steps.tolist(), track.positions, strict=True):
            by_step.setdefault(step, []).append(position)
    return by_step


def _local_density_per_m2(recording: Recording) -> np.ndarray[Any, Any]:
    """Others within LOCAL_RADIUS_M of each person, per m^2, one value per person and step."""
    values: list[float] = []
    disc_m2 = math.pi * LOCAL_RADIUS_M**2
    for positions in _positions_by_step(recording).values():
        points = np.array(positions)
        distances = np.linalg.norm(points[:, None, :] - points[None, :, :], axis=-1)
        neighbours = (distances <= LOCAL_RADIUS_M).sum(axis=1) - 1
        values.extend((neighbours / disc_m2).tolist())
    return np.array(values)


def _flow_alignment(recording: Recording, flow_rad: float) -> float:
    """Speed-weighted mean |cos| between moving rows' headings and the flow axis, in [0, 1].

    1 means everyone walks along the axis (either way), 2/pi ~ 0.64 means headings are uniform.
    """
    velocities = recording.all_velocities()
    speeds = np.hypot(velocities[:, 0], velocities[:, 1])
    moving = speeds >= STANDING_SPEED_MPS
    axis = np.array([math.cos(flow_rad), math.sin(flow_rad)])
    cosines = np.abs(velocities[moving] @ axis) / speeds[moving]
    return float(np.sum(cosines * speeds[moving]) / np.sum(speeds[moving]))


def scene_statistics(path: Path, time_scale: float) -> dict[str, Any]:
    """The statistics of one scene file (see the module docstring for the definitions)."""
    recording = load_recording(path, time_scale=time_scale)
    t_first, t_last = recording.time_range()
    long_tracks = [t for t in recording.tracks if t.times_s.shape[0] >= MIN_ROWS_FOR_SPEED]
    walking_speed = np.array([float(np.median(t.speeds)) for t in long_tracks])
    standing = walking_speed < STANDING_SPEED_MPS
    moving_tracks = [t for t, s in zip(long_tracks, standing, strict=True) if not s]
    row_speeds = np.concatenate([t.speeds for t in long_tracks])
    moving_row_speeds = np.concatenate(
        [t.speeds[t.speeds >= STANDING_SPEED_MPS] for t in long_tracks]
    )

    times, density = density_over_time(recording)
    present = recording.count_present(times)
    flow_rad = main_flow_direction(recording)
    statistics: dict[str, Any] = {
        "file": path.name,
        "time_scale": round(time_scale, 4),
        "rows": int(sum(t.times_s.shape[0] for t in recording.tracks)),
        "pedestrians": len(recording.pedestrian_ids),
        "duration_s": round(t_last - t_first, 1),
        "tracks_too_short_for_speed": len(recording.tracks) - len(long_tracks),
        "fraction_pedestrians_standing": round(float(np.mean(standing)), 3),
        "fraction_rows_standing": round(float(np.mean(row_speeds < STANDING_SPEED_MPS)), 3),
        "walking_speed_per_pedestrian_mps": _quantiles(walking_speed[~standing]),
        "speed_of_moving_rows_mps": _quantiles(moving_row_speeds),
        "mean_track_duration_s": round(
            float(np.mean([t.end_time_s - t.start_time_s for t in moving_tracks])), 1
        ),
        "people_present": {
            "median": float(np.median(present)),
            "p90": float(np.percentile(present, 90)),
            "max": int(present.max()),
        },
        "bounding_box_m": [round(v, 2) for v in recording.bounds()],
        "occupied_area_m2": occupied_area_m2(recording),
        "density_per_m2": {
            "median": round(float(np.median(density)), 4),
            "p90": round(float(np.percentile(density, 90)), 4),
            "max": round(float(density.max()), 4),
        },
        "local_density_within_2m_per_m2": _quantiles(_local_density_per_m2(recording)),
        "main_flow_direction_deg": round(math.degrees(flow_rad), 1),
        "flow_alignment": round(_flow_alignment(recording, flow_rad), 3),
    }
    if time_scale != 1.0:
        raw = load_recording(path)
        raw_speeds = np.concatenate([t.speeds for t in raw.tracks])
        statistics["uncorrected_median_speed_of_moving_rows_mps"] = round(
            float(np.median(raw_speeds[raw_speeds >= STANDING_SPEED_MPS])), 3
        )
    return statistics


def _table(results: list[dict[str, Any]]) -> str:
    header = (
        "| scene | peds | dur s | standing | speed mean | med | p10 | p90 | present med | p90 "
        "| area m² | dens med /m² | p90 | local 2 m mean /m² | flow deg | align |"
    )
    lines = [header, "|" + "---|" * (header.count("|") - 1)]
    for r in results:
        speed = r["walking_speed_per_pedestrian_mps"]
        lines.append(
            f"| {r['file'].removesuffix('.txt')} | {r['pedestrians']} | {r['duration_s']:.0f} "
            f"| {r['fraction_pedestrians_standing']:.2f} | {speed['mean']:.2f} "
            f"| {speed['median']:.2f} | {speed['p10']:.2f} | {speed['p90']:.2f} "
            f"| {r['people_present']['median']:.0f} | {r['people_present']['p90']:.0f} "
            f"| {r['occupied_area_m2']:.0f} | {r['density_per_m2']['median']:.3f} "
            f"| {r['density_per_m2']['p90']:.3f} "
            f"| {r['local_density_within_2m_per_m2']['mean']:.3f} "
            f"| {r['main_flow_direction_deg']:.0f} | {r['flow_alignment']:.2f} |"
        )
    return "\n".join(lines)


def main() -> None:
    """Print the table and write the JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=DEFAULT_DATA, help="folder of the .txt files")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="JSON file to write")
    args = parser.parse_args()
    results = []
    for scene in SCENES:
        path = args.data / f"{scene}.txt"
        if not path.is_file():
            print(f"skipping {scene}: {path} is absent")
            continue
        results.append(scene_statistics(path, TIME_SCALE.get(scene, 1.0)))
    print(_table(results))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    document = {
        "definitions": {
            "standing_speed_mps": STANDING_SPEED_MPS,
            "min_rows_for_speed": MIN_ROWS_FOR_SPEED,
            "local_radius_m": LOCAL_RADIUS_M,
            "walking speed": "median of a pedestrian's row speeds (central differences)",
            "density": "people present / occupied area (1 m cells walked on)",
            "flow_alignment": "speed-weighted mean |cos| to the flow axis; 0.64 = no flow",
        },
        "scenes": results,
    }
    _common.write_results(args.out, document)


if __name__ == "__main__":
    main()
