"""ETH/UCY pedestrian recordings: reading them and describing their scenes.

The ETH (Pellegrini et al., ICCV 2009) and UCY (Lerner et al., Eurographics 2007) files hold one
observation a line, whitespace (tab) separated: ``frame pedestrian_id x y``, positions in metres
in the scene's world frame. Consecutive rows of one pedestrian are ``frames_per_step`` video
frames apart (10 in the common copies), which is ``time_step_s`` seconds (0.4 s, 2.5 Hz). A frame
number ``f`` is at time ``f / frames_per_step * time_step_s * time_scale`` seconds.

Missed detections. A pedestrian whose frames skip steps has a gap. Gaps of at most
``max_gap_steps`` missing steps are filled by linear interpolation at the step grid (the filled
rows are flagged in :attr:`PedestrianTrack.interpolated`), because a person does not vanish for a
second and a half and the simulation that replays them needs a position at every step. Longer
gaps split the pedestrian into several tracks that share the ``pedestrian_id``: across a long gap
an interpolated straight line would be an invention. The shared ETH/UCY files have no gaps.

Nothing is downloaded: the user points :func:`load_recording` at their own copy of a file.

The scene helpers (:func:`main_flow_direction`, :func:`occupied_area_m2`,
:func:`density_over_time`, :func:`crossing_line`) are pure functions of a :class:`Recording`.
"""

from __future__ import annotations

import itertools
import math
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Final

import numpy as np

from interpnav.types import BoolArray, FloatArray, IntArray, InterpnavError

#: Default time between consecutive rows of one pedestrian, s (the files are 2.5 Hz).
DEFAULT_TIME_STEP_S: Final[float] = 0.4
#: Default longest run of missing steps filled by interpolation instead of splitting the track.
DEFAULT_MAX_GAP_STEPS: Final[int] = 3
#: Below this speed a velocity sample counts as standing, m/s; it also keeps noise out of flows.
STANDING_SPEED_MPS: Final[float] = 0.2
#: Side of the grid cells whose union is a scene's occupied (walked-on) area, m.
OCCUPANCY_CELL_M: Final[float] = 1.0

_COLUMNS: Final[int] = 4


class RecordingError(InterpnavError):
    """A pedestrian recording cannot be read or used: names the file and, for a row, its line."""


@dataclass(frozen=True, eq=False)
class PedestrianTrack:
    """One pedestrian's recorded trajectory (one uninterrupted track).

    Parameters
    ----------
    pedestrian_id : int
        The identifier in the file. A pedestrian split at a long gap has several tracks.
    times_s : array of shape (k,)
        Times of the rows, strictly increasing, s.
    positions : array of shape (k, 2)
        Positions, world frame of the scene, m.
    velocities : array of shape (k, 2)
        Velocities, m/s: central differences ``(p[i+1] - p[i-1]) / (t[i+1] - t[i-1])`` inside,
        one-sided differences at the two ends, zero for a single-row track.
    interpolated : array of shape (k,), bool
        True for a row filled in by interpolation across a short gap, False for a recorded one.
    """

    pedestrian_id: int
    times_s: FloatArray
    positions: FloatArray
    velocities: FloatArray
    interpolated: BoolArray = field(default_factory=lambda: np.zeros(0, dtype=np.bool_))

    def __post_init__(self) -> None:
        k = self.times_s.shape[0]
        if k == 0:
            raise RecordingError(f"pedestrian {self.pedestrian_id}: a track needs at least one row")
        if self.positions.shape != (k, 2) or self.velocities.shape != (k, 2):
            raise RecordingError(
                f"pedestrian {self.pedestrian_id}: positions {self.positions.shape} and "
                f"velocities {self.velocities.shape} must both be ({k}, 2)"
            )
        if self.interpolated.shape[0] == 0:
            object.__setattr__(self, "interpolated", np.zeros(k, dtype=np.bool_))
        elif self.interpolated.shape != (k,):
            raise RecordingError(
                f"pedestrian {self.pedestrian_id}: interpolated flags must have shape ({k},)"
            )
        if k > 1 and not np.all(np.diff(self.times_s) > 0.0):
            raise RecordingError(f"pedestrian {self.pedestrian_id}: times must increase")

    @property
    def start_time_s(self) -> float:
        """Time of the first row, s."""
        return float(self.times_s[0])

    @property
    def end_time_s(self) -> float:
        """Time of the last row, s."""
        return float(self.times_s[-1])

    @property
    def speeds(self) -> FloatArray:
        """Speed at each row, m/s, shape (k,)."""
        return np.asarray(np.hypot(self.velocities[:, 0], self.velocities[:, 1]))

    def is_present_at(self, t: float) -> bool:
        """Whether the track covers time ``t`` (s), ends included."""
        return self.start_time_s <= t <= self.end_time_s

    def position_at(self, t: float) -> FloatArray:
        """Position at time ``t`` (s), linearly interpolated between rows, m, shape (2,).

        Raises
        ------
        RecordingError
            When ``t`` is outside the track's time span.
        """
        self._check_covers(t)
        return np.array(
            [
                np.interp(t, self.times_s, self.positions[:, 0]),
                np.interp(t, self.times_s, self.positions[:, 1]),
            ]
        )

    def velocity_at(self, t: float) -> FloatArray:
        """Velocity at time ``t`` (s), linearly interpolated between rows, m/s, shape (2,)."""
        self._check_covers(t)
        return np.array(
            [
                np.interp(t, self.times_s, self.velocities[:, 0]),
                np.interp(t, self.times_s, self.velocities[:, 1]),
            ]
        )

    def _check_covers(self, t: float) -> None:
        if not self.is_present_at(t):
            raise RecordingError(
                f"pedestrian {self.pedestrian_id} is recorded from {self.start_time_s:.2f} s "
                f"to {self.end_time_s:.2f} s, not at {t:.2f} s"
            )


@dataclass(frozen=True, eq=False)
class Recording:
    """All the tracks of one recorded scene.

    Parameters
    ----------
    path : Path
        The file the recording was read from.
    time_step_s : float
        Time between consecutive rows of one pedestrian, s (after ``time_scale``).
    tracks : tuple of PedestrianTrack
        Tracks ordered by start time, then pedestrian id.
    """

    path: Path
    time_step_s: float
    tracks: tuple[PedestrianTrack, ...]

    def __post_init__(self) -> None:
        if not self.tracks:
            raise RecordingError(f"{self.path}: a recording needs at least one track")
        if not (math.isfinite(self.time_step_s) and self.time_step_s > 0.0):
            raise RecordingError(f"{self.path}: time step must be positive, got {self.time_step_s}")

    @property
    def pedestrian_ids(self) -> tuple[int, ...]:
        """The distinct pedestrian ids, sorted."""
        return tuple(sorted({track.pedestrian_id for track in self.tracks}))

    def time_range(self) -> tuple[float, float]:
        """First and last recorded time, s."""
        return (
            min(track.start_time_s for track in self.tracks),
            max(track.end_time_s for track in self.tracks),
        )

    def present_at(self, t: float) -> list[PedestrianTrack]:
        """The tracks that cover time ``t`` (s)."""
        return [track for track in self.tracks if track.is_present_at(t)]

    def bounds(self) -> tuple[float, float, float, float]:
        """Bounding box of every recorded position: ``(x_min, y_min, x_max, y_max)``, m."""
        points = self.all_positions()
        return (
            float(points[:, 0].min()),
            float(points[:, 1].min()),
            float(points[:, 0].max()),
            float(points[:, 1].max()),
        )

    def all_positions(self) -> FloatArray:
        """Every row's position stacked, shape (n_rows, 2), m."""
        return np.concatenate([track.positions for track in self.tracks], axis=0)

    def all_velocities(self) -> FloatArray:
        """Every row's velocity stacked, shape (n_rows, 2), m/s."""
        return np.concatenate([track.velocities for track in self.tracks], axis=0)

    def step_times(self) -> FloatArray:
        """The time grid ``t_0, t_0 + step, ...`` up to the last recorded time, s, shape (n,)."""
        t_first, t_last = self.time_range()
        n_steps = round((t_last - t_first) / self.time_step_s)
        return t_first + self.time_step_s * np.arange(n_steps + 1, dtype=np.float64)

    def count_present(self, times_s: FloatArray) -> IntArray:
        """Number of tracks covering each of ``times_s`` (shape (n,), s), shape (n,)."""
        times = np.asarray(times_s, dtype=np.float64).reshape(-1, 1)
        starts = np.array([track.start_time_s for track in self.tracks])
        ends = np.array([track.end_time_s for track in self.tracks])
        # A hair of slack: grid times and row times are computed differently and may differ in the
        # last bits, which must not drop a person for one step.
        slack_s = 1e-6 * self.time_step_s
        covered = (starts - slack_s <= times) & (times <= ends + slack_s)
        return np.asarray(covered.sum(axis=1), dtype=np.int64)


def load_recording(
    path: str | Path,
    *,
    time_step_s: float = DEFAULT_TIME_STEP_S,
    frames_per_step: int | None = None,
    time_scale: float = 1.0,
    max_gap_steps: int = DEFAULT_MAX_GAP_STEPS,
) -> Recording:
    """Read an ETH/UCY text file into per-pedestrian tracks.

    Parameters
    ----------
    path : str or Path
        The file: one row a line, ``frame pedestrian_id x y`` separated by tabs or spaces,
        positions in m. Blank lines and lines starting with ``#`` are skipped. Rows of different
        pedestrians may be interleaved and need not be sorted.
    time_step_s : float
        Time between consecutive rows of one pedestrian, s.
    frames_per_step : int or None
        Video frames between consecutive rows of one pedestrian. None infers it as the most
        common frame difference between consecutive rows of the same pedestrian (10 in the
        shared files).
    time_scale : float
        Multiplies every time (and the step): speeds are divided by it. ``biwi_eth.txt`` has
        resampled frame numbers that make speeds about 1.6 times too fast at 0.4 s a step;
        ``time_scale=1 / 0.6`` corrects it.
    max_gap_steps : int
        Longest run of missing steps filled by linear interpolation; a longer gap splits the
        pedestrian into two tracks with the same id.

    Returns
    -------
    Recording

    Raises
    ------
    RecordingError
        The file is missing or has no rows; a row (named by file and line number) does not
        have 4 columns, is not numeric, is not finite, has a non-integer pedestrian id, or
        repeats a frame of the same pedestrian; a pedestrian's frames are not on the step grid;
        or a parameter is out of range.
    """
    file_path = Path(path)
    if not (math.isfinite(time_step_s) and time_step_s > 0.0):
        raise RecordingError(f"time_step_s must be positive and finite, got {time_step_s}")
    if not (math.isfinite(time_scale) and time_scale > 0.0):
        raise RecordingError(f"time_scale must be positive and finite, got {time_scale}")
    if frames_per_step is not None and frames_per_step <= 0:
        raise RecordingError(f"frames_per_step must be positive, got {frames_per_step}")
    if max_gap_steps < 0:
        raise RecordingError(f"max_gap_steps must be >= 0, got {max_gap_steps}")

    rows = _read_rows(file_path)
    by_pedestrian: dict[int, list[tuple[float, float, float, int]]] = {}
    for line_number, frame, pedestrian_id, x, y in rows:
        by_pedestrian.setdefault(pedestrian_id, []).append((frame, x, y, line_number))

    first_line_of_frame: dict[tuple[int, float], int] = {}
    for pedestrian_id, pedestrian_rows in by_pedestrian.items():
        pedestrian_rows.sort(key=lambda row: row[0])
        for frame, _x, _y, line_number in pedestrian_rows:
            key = (pedestrian_id, frame)
            if key in first_line_of_frame:
                raise RecordingError(
                    f"{file_path}, line {line_number}: pedestrian {pedestrian_id} already has "
                    f"a row for frame {frame:g} (line {first_line_of_frame[key]})"
                )
            first_line_of_frame[key] = line_number

    step_frames = (
        frames_per_step if frames_per_step is not None else _infer_frames_per_step(by_pedestrian)
    )
    seconds_per_frame = time_step_s * time_scale / step_frames

    tracks: list[PedestrianTrack] = []
    for pedestrian_id, pedestrian_rows in by_pedestrian.items():
        frames = np.array([row[0] for row in pedestrian_rows])
        positions = np.array([[row[1], row[2]] for row in pedestrian_rows])
        steps = (frames - frames[0]) / step_frames
        off_grid = np.flatnonzero(np.abs(steps - np.round(steps)) > 1e-6)
        if off_grid.size:
            bad = pedestrian_rows[int(off_grid[0])]
            raise RecordingError(
                f"{file_path}, line {bad[3]}: frame {bad[0]:g} of pedestrian {pedestrian_id} is "
                f"not a whole number of steps ({step_frames} frames) after its first frame "
                f"{frames[0]:g}; pass frames_per_step explicitly"
            )
        step_index = np.round(steps).astype(np.int64)
        for piece_steps, piece_positions, piece_filled in _fill_or_split(
            step_index, positions, max_gap_steps
        ):
            times_s = (frames[0] + piece_steps * step_frames) * seconds_per_frame
            tracks.append(
                PedestrianTrack(
                    pedestrian_id=pedestrian_id,
                    times_s=times_s,
                    positions=piece_positions,
                    velocities=finite_difference_velocities(times_s, piece_positions),
                    interpolated=piece_filled,
                )
            )
    tracks.sort(key=lambda track: (track.start_time_s, track.pedestrian_id))
    return Recording(path=file_path, time_step_s=time_step_s * time_scale, tracks=tuple(tracks))


def finite_difference_velocities(times_s: FloatArray, positions: FloatArray) -> FloatArray:
    """Velocities of a sampled path: central differences inside, one-sided at the ends.

    Parameters
    ----------
    times_s : array of shape (k,)
        Strictly increasing sample times, s.
    positions : array of shape (k, 2)
        Positions, m.

    Returns
    -------
    array of shape (k, 2)
        Velocities, m/s; all zero when ``k == 1``.
    """
    k = times_s.shape[0]
    velocities = np.zeros((k, 2))
    if k < 2:
        return velocities
    dt = times_s[2:] - times_s[:-2]
    velocities[1:-1] = (positions[2:] - positions[:-2]) / dt[:, None]
    velocities[0] = (positions[1] - positions[0]) / (times_s[1] - times_s[0])
    velocities[-1] = (positions[-1] - positions[-2]) / (times_s[-1] - times_s[-2])
    return velocities


def _read_rows(path: Path) -> list[tuple[int, float, int, float, float]]:
    """Rows as ``(line_number, frame, pedestrian_id, x, y)``, lines numbered from 1."""
    if not path.is_file():
        raise RecordingError(f"{path}: no such recording file")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as error:
        raise RecordingError(f"{path}: cannot be read as text ({error})") from error
    rows: list[tuple[int, float, int, float, float]] = []
    for line_number, line in enumerate(text.splitlines(), start=1):
        stripped = line.strip()
        if not stripped or stripped.startswith("#"):
            continue
        fields = stripped.split()
        if len(fields) != _COLUMNS:
            raise RecordingError(
                f"{path}, line {line_number}: expected {_COLUMNS} columns "
                f"(frame pedestrian_id x y), found {len(fields)}: {stripped!r}"
            )
        try:
            frame, pedestrian, x, y = (float(value) for value in fields)
        except ValueError:
            raise RecordingError(
                f"{path}, line {line_number}: a column is not a number: {stripped!r}"
            ) from None
        if not all(math.isfinite(value) for value in (frame, pedestrian, x, y)):
            raise RecordingError(f"{path}, line {line_number}: values must be finite: {stripped!r}")
        if pedestrian != round(pedestrian):
            raise RecordingError(
                f"{path}, line {line_number}: pedestrian id {pedestrian:g} is not an integer"
            )
        rows.append((line_number, frame, round(pedestrian), x, y))
    if not rows:
        raise RecordingError(f"{path}: the file has no rows")
    return rows


def _infer_frames_per_step(
    by_pedestrian: dict[int, list[tuple[float, float, float, int]]],
) -> int:
    gaps: Counter[float] = Counter()
    for pedestrian_rows in by_pedestrian.values():
        frames = [row[0] for row in pedestrian_rows]
        gaps.update(b - a for a, b in itertools.pairwise(frames))
    if not gaps:
        # Every pedestrian has one row: no time base to infer; any step gives zero velocities.
        return 1
    most_common_gap = gaps.most_common(1)[0][0]
    if most_common_gap != round(most_common_gap):
        raise RecordingError(
            f"the most common frame gap {most_common_gap:g} is not a whole number of frames; "
            "pass frames_per_step explicitly"
        )
    return round(most_common_gap)


def _fill_or_split(
    step_index: IntArray, positions: FloatArray, max_gap_steps: int
) -> list[tuple[IntArray, FloatArray, BoolArray]]:
    """Pieces of one pedestrian's rows: short gaps interpolated, long gaps cut."""
    cut_after = np.flatnonzero(np.diff(step_index) > max_gap_steps + 1)
    bounds = [0, *(cut_after + 1).tolist(), step_index.shape[0]]
    pieces: list[tuple[IntArray, FloatArray, BoolArray]] = []
    for begin, end in itertools.pairwise(bounds):
        steps = step_index[begin:end]
        full_steps = np.arange(steps[0], steps[-1] + 1, dtype=np.int64)
        filled = np.column_stack(
            [
                np.interp(full_steps, steps, positions[begin:end, 0]),
                np.interp(full_steps, steps, positions[begin:end, 1]),
            ]
        )
        pieces.append((full_steps, filled, ~np.isin(full_steps, steps)))
    return pieces


def main_flow_direction(
    recording: Recording, *, min_speed_mps: float = STANDING_SPEED_MPS
) -> float:
    """The dominant walking direction of a scene, as an axis (direction and its opposite).

    The principal eigenvector of ``sum_i |v_i| u_i u_i^T`` over every row with speed at least
    ``min_speed_mps`` (``u_i`` the unit velocity): each row votes for its axis with its speed, so
    two opposite streams along one corridor give that corridor's axis.

    Parameters
    ----------
    recording : Recording
    min_speed_mps : float
        Rows slower than this (standing people, tracker noise) do not vote, m/s.

    Returns
    -------
    float
        Angle of the axis, rad, in ``[0, pi)`` from the world x axis.

    Raises
    ------
    RecordingError
        When no row is at least ``min_speed_mps`` fast.
    """
    velocities = recording.all_velocities()
    return _flow_axis(velocities, min_speed_mps, f"{recording.path}")


def _flow_axis(velocities: FloatArray, min_speed_mps: float, where: str) -> float:
    speeds = np.hypot(velocities[:, 0], velocities[:, 1])
    moving = speeds >= min_speed_mps
    if not np.any(moving):
        raise RecordingError(f"{where}: nobody walks at {min_speed_mps} m/s or faster")
    # |v| u u^T = v v^T / |v|: speed-weighted and blind to the sign of v.
    v = velocities[moving]
    tensor = (v / speeds[moving][:, None]).T @ v
    eigenvalues, eigenvectors = np.linalg.eigh(tensor)
    axis = eigenvectors[:, int(np.argmax(eigenvalues))]
    return float(math.atan2(axis[1], axis[0]) % math.pi)


def occupied_area_m2(recording: Recording, *, cell_m: float = OCCUPANCY_CELL_M) -> float:
    """The area people walked on: the union of ``cell_m`` square cells holding a position, m^2.

    A scene's bounding box includes walls, benches and empty corners; dividing head counts by it
    understates how crowded the walkable part is.

    Parameters
    ----------
    recording : Recording
    cell_m : float
        Side of the grid cells, m; the grid is anchored at the scene's lower-left corner.

    Returns
    -------
    float
        Occupied area, m^2.
    """
    if not (math.isfinite(cell_m) and cell_m > 0.0):
        raise RecordingError(f"cell_m must be positive, got {cell_m}")
    points = recording.all_positions()
    cells = np.floor((points - points.min(axis=0)) / cell_m).astype(np.int64)
    return float(np.unique(cells, axis=0).shape[0] * cell_m * cell_m)


def density_over_time(
    recording: Recording, *, area_m2: float | None = None
) -> tuple[FloatArray, FloatArray]:
    """People per square metre at every step of the recording.

    Parameters
    ----------
    recording : Recording
    area_m2 : float or None
        The area to divide by, m^2; None uses :func:`occupied_area_m2`.

    Returns
    -------
    times_s : array of shape (n,)
        The step grid of the recording, s.
    density : array of shape (n,)
        People present at each time divided by the area, 1/m^2.
    """
    area = occupied_area_m2(recording) if area_m2 is None else area_m2
    if not (math.isfinite(area) and area > 0.0):
        raise RecordingError(f"area_m2 must be positive, got {area}")
    times = recording.step_times()
    return times, recording.count_present(times) / area


def density_at(recording: Recording, t: float, area_m2: float) -> float:
    """People present at time ``t`` (s) per square metre of ``area_m2`` (m^2), 1/m^2."""
    if not (math.isfinite(area_m2) and area_m2 > 0.0):
        raise RecordingError(f"area_m2 must be positive, got {area_m2}")
    return len(recording.present_at(t)) / area_m2


def crossing_line(
    recording: Recording,
    t_start: float,
    duration_s: float,
    rng: np.random.Generator,
    length_m: float,
) -> tuple[FloatArray, FloatArray]:
    """A robot start and goal across the scene's main flow, through where people are.

    The line's midpoint is a position drawn uniformly from the rows recorded in the window
    ``[t_start, t_start + duration_s]``, so busy places are chosen in proportion to how busy they
    are. The line runs perpendicular to :func:`main_flow_direction` of the whole recording
    (one window's flow is noisy), in a direction whose sign is drawn at random. The midpoint is
    then slid along the line (never along the flow) so that both ends lie within the span of the
    whole recording's positions across the flow, or the line is centred on that span when it is
    shorter than ``length_m``: a robot should start and end where people can walk, not inside
    the buildings at the edge of the picture.

    Parameters
    ----------
    recording : Recording
    t_start : float
        Start of the window, s.
    duration_s : float
        Length of the window, s (> 0).
    rng : numpy.random.Generator
        The only source of randomness: two draws and nothing else.
    length_m : float
        Distance from start to goal, m (> 0).

    Returns
    -------
    start, goal : arrays of shape (2,)
        World positions, m.

    Raises
    ------
    RecordingError
        When nobody is recorded in the window, or an argument is out of range.
    """
    if not (math.isfinite(duration_s) and duration_s > 0.0):
        raise RecordingError(f"duration_s must be positive, got {duration_s}")
    if not (math.isfinite(length_m) and length_m > 0.0):
        raise RecordingError(f"length_m must be positive, got {length_m}")
    t_end = t_start + duration_s
    in_window = [
        track.positions[(track.times_s >= t_start) & (track.times_s <= t_end)]
        for track in recording.tracks
        if track.end_time_s >= t_start and track.start_time_s <= t_end
    ]
    points = np.concatenate([np.zeros((0, 2)), *in_window], axis=0)
    if points.shape[0] == 0:
        raise RecordingError(
            f"{recording.path}: nobody is recorded between {t_start:.2f} s and {t_end:.2f} s"
        )
    midpoint = points[int(rng.integers(points.shape[0]))]
    flow = main_flow_direction(recording)
    across = flow + math.pi / 2.0 + (math.pi if rng.random() < 0.5 else 0.0)
    unit = np.array([math.cos(across), math.sin(across)])
    walked = recording.all_positions() @ unit
    lowest_m, highest_m = float(walked.min()), float(walked.max())
    along_m = float(midpoint @ unit)
    if highest_m - lowest_m >= length_m:
        target_m = min(max(along_m, lowest_m + 0.5 * length_m), highest_m - 0.5 * length_m)
    else:
        target_m = 0.5 * (lowest_m + highest_m)
    centre = midpoint + (target_m - along_m) * unit
    half = 0.5 * length_m * unit
    return centre - half, centre + half
