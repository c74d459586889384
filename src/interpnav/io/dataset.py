"""The dataset store: labelled samples in Parquet part files listed by a manifest.

A dataset is a directory::

    PATH/
        manifest.json                  schema version, metadata, the list of parts
        part-00000-<sha256[:16]>.parquet
        part-00001-<sha256[:16]>.parquet   (one more per run-time append)
        .lock                          fcntl lock file of the appenders

``manifest.json`` is the single source of truth: a part file that it does not list (left by
an append that was killed) is ignored by :func:`load` and removed by the next successful
:func:`append`. Each listed part carries its row count, size in bytes and sha256 checksum,
all checked on load.

Columns of every part: the 8 attributes (float64, named by
:data:`interpnav.types.ATTRIBUTE_NAMES`), ``interfering`` (bool), ``run_id``, ``human_id``,
``seed`` (int64), ``time`` (float64, s) and ``source`` (string, one of
:data:`interpnav.types.SAMPLE_SOURCES`).

Crash safety of :func:`append`: the new part is written under a fresh name and fsynced, the
new manifest is written to a temporary file and fsynced, then ``os.replace`` swaps it over
``manifest.json`` (atomic) and the directory is fsynced. A ``kill -9`` at any moment leaves
either the old manifest (old samples) or the new one (old + new samples). Appenders hold an
exclusive ``fcntl.flock`` on ``PATH/.lock`` so concurrent appends never lose each other's
samples. Readers take no lock: parts listed by any manifest are never modified or removed.

Fault injection (tests only): when the environment variable ``INTERPNAV_FAULT_INJECT`` is
``append:<point>``, the process sends itself SIGKILL at that point of :func:`append`. The
points, in order, are :data:`APPEND_FAULT_POINTS`:

``after_lock``
    the lock is held, nothing written yet;
``mid_part_write``
    half of the new part file is written;
``after_part_write``
    the part file is written, not yet fsynced;
``after_part_fsync``
    the part file and its directory entry are durable;
``mid_manifest_tmp``
    half of the temporary manifest is written;
``after_manifest_tmp``
    the temporary manifest is written and fsynced;
``after_replace``
    ``manifest.json`` has been replaced (the append is visible);
``after_dir_fsync``
    the directory is fsynced, unlisted files not yet cleaned up.

A kill at any point before ``after_replace`` leaves the old samples, from ``after_replace``
on the old + new samples.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
import math
import os
import shutil
import signal
import uuid
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, Final, cast

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from numpy.typing import NDArray

from interpnav import __version__
from interpnav.types import (
    ATTRIBUTE_INDEX,
    ATTRIBUTE_NAMES,
    ATTRIBUTE_UNITS,
    LIBRARY_KINDS,
    SAMPLE_SOURCES,
    BoolArray,
    FloatArray,
    IntArray,
    InterpnavError,
    LibraryKind,
    SampleBatch,
    TrainingGrid,
)

#: Version of the on-disk layout this code writes and reads.
SCHEMA_VERSION: Final[int] = 1
MANIFEST_NAME: Final[str] = "manifest.json"
LOCK_NAME: Final[str] = ".lock"
_MANIFEST_TMP_NAME: Final[str] = ".manifest.json.tmp"
_PART_PREFIX: Final[str] = "part-"
_PART_SUFFIX: Final[str] = ".parquet"
#: Environment variable of the fault-injection hook (tests only).
FAULT_INJECT_ENV: Final[str] = "INTERPNAV_FAULT_INJECT"
APPEND_FAULT_POINTS: Final[tuple[str, ...]] = (
    "after_lock",
    "mid_part_write",
    "after_part_write",
    "after_part_fsync",
    "mid_manifest_tmp",
    "after_manifest_tmp",
    "after_replace",
    "after_dir_fsync",
)
#: Sources an append may add: the run-time reasons (paper Sec. IV-F).
RUNTIME_SOURCES: Final[tuple[str, ...]] = tuple(s for s in SAMPLE_SOURCES if s != "generated")
#: How far a stored velocity or lane may be from a value of the grid and still match it
#: (float noise of the generator's arithmetic), m/s or m.
GRID_TOLERANCE: Final[float] = 1e-6

_INT_COLUMNS: Final[tuple[str, ...]] = ("run_id", "human_id", "seed")
#: The Arrow type of every column, in file order.
COLUMN_TYPES: Final[dict[str, pa.DataType]] = {
    **{name: pa.float64() for name in ATTRIBUTE_NAMES},
    "interfering": pa.bool_(),
    "run_id": pa.int64(),
    "human_id": pa.int64(),
    "seed": pa.int64(),
    "time": pa.float64(),
    "source": pa.string(),
}
_METADATA_KEYS: Final[dict[str, tuple[type, ...]]] = {
    "delta_th_m": (float, int),
    "velocities_mps": (list,),
    "lanes_m": (list,),
    "attribute_names": (list,),
    "attribute_units": (list,),
    "generator_config": (dict,),
    "generator_seed": (int,),
    "interpnav_version": (str,),
    "created_utc": (str,),
}

#: Keys a manifest may lack (added after schema version 1 was fixed), with their default.
_OPTIONAL_METADATA_KEYS: Final[dict[str, str]] = {"library_kind": "paper"}


class DatasetError(InterpnavError):
    """A dataset file is missing, corrupt or disagrees with what the run expects.

    The message is one line naming the file and what is wrong with it.
    """


def _now_utc() -> str:
    return datetime.now(UTC).replace(microsecond=0).isoformat()


def _json_roundtrip(value: Mapping[str, Any], what: str) -> dict[str, Any]:
    try:
        text = json.dumps(dict(value), allow_nan=False, sort_keys=True)
    except (TypeError, ValueError) as error:
        raise DatasetError(f"{what} is not JSON-serialisable: {error}") from None
    loaded: dict[str, Any] = json.loads(text)
    return loaded


@dataclass(frozen=True)
class DatasetMetadata:
    """What a dataset was made from and for.

    Parameters
    ----------
    delta_th_m : float
        Interference threshold the labels were computed with, m.
    velocities_mps : tuple of float
        The velocity set of the training grid, m/s (stored sorted).
    lanes_m : tuple of float
        The lane set of the training grid, m (stored sorted).
    generator_config : mapping
        The generator's configuration, JSON-serialisable (stored as its JSON round trip, so
        tuples become lists).
    generator_seed : int
        Seed of the generator.
    attribute_names, attribute_units : tuple of str
        Names and units of the 8 attribute columns; must equal
        :data:`interpnav.types.ATTRIBUTE_NAMES` and :data:`interpnav.types.ATTRIBUTE_UNITS`.
    interpnav_version : str
        Version of interpnav that created the dataset.
    created_utc : str
        Creation time, ISO 8601, UTC. Pass a fixed value for byte-identical manifests.
    library_kind : {"paper", "counterfactual"}
        Which library the samples are (:data:`interpnav.types.LibraryKind`): the paper's
        non-reactive encounters, or forked encounters whose ``lane`` is the displacement the
        command asks for. A manifest written before the key existed reads as "paper".
    """

    delta_th_m: float
    velocities_mps: tuple[float, ...]
    lanes_m: tuple[float, ...]
    generator_config: dict[str, Any]
    generator_seed: int
    attribute_names: tuple[str, ...] = ATTRIBUTE_NAMES
    attribute_units: tuple[str, ...] = ATTRIBUTE_UNITS
    interpnav_version: str = __version__
    created_utc: str = field(default_factory=_now_utc)
    library_kind: LibraryKind = "paper"

    def __post_init__(self) -> None:
        if self.library_kind not in LIBRARY_KINDS:
            raise DatasetError(
                f"metadata library_kind must be one of {list(LIBRARY_KINDS)}, "
                f"got {self.library_kind!r}"
            )
        if not (math.isfinite(self.delta_th_m) and self.delta_th_m > 0):
            raise DatasetError(
                f"metadata delta_th_m must be a positive number, got {self.delta_th_m}"
            )
        try:
            grid = TrainingGrid(velocities=tuple(self.velocities_mps), lanes=tuple(self.lanes_m))
        except InterpnavError as error:
            raise DatasetError(f"metadata grid: {error}") from None
        if tuple(self.attribute_names) != ATTRIBUTE_NAMES:
            raise DatasetError(
                f"metadata attribute_names {list(self.attribute_names)} differ from "
                f"{list(ATTRIBUTE_NAMES)}"
            )
        if tuple(self.attribute_units) != ATTRIBUTE_UNITS:
            raise DatasetError(
                f"metadata attribute_units {list(self.attribute_units)} differ from "
                f"{list(ATTRIBUTE_UNITS)}"
            )
        object.__setattr__(self, "delta_th_m", float(self.delta_th_m))
        object.__setattr__(self, "velocities_mps", grid.velocities)
        object.__setattr__(self, "lanes_m", grid.lanes)
        object.__setattr__(self, "attribute_names", tuple(self.attribute_names))
        object.__setattr__(self, "attribute_units", tuple(self.attribute_units))
        object.__setattr__(
            self,
            "generator_config",
            _json_roundtrip(self.generator_config, "metadata generator_config"),
        )
        object.__setattr__(self, "generator_seed", int(self.generator_seed))

    @property
    def grid(self) -> TrainingGrid:
        """The training grid of velocities and lanes."""
        return TrainingGrid(velocities=self.velocities_mps, lanes=self.lanes_m)

    def to_json(self) -> dict[str, Any]:
        """The metadata as stored in the manifest (a JSON-serialisable dict)."""
        return {
            "delta_th_m": self.delta_th_m,
            "velocities_mps": list(self.velocities_mps),
            "lanes_m": list(self.lanes_m),
            "attribute_names": list(self.attribute_names),
            "attribute_units": list(self.attribute_units),
            "generator_config": self.generator_config,
            "generator_seed": self.generator_seed,
            "interpnav_version": self.interpnav_version,
            "created_utc": self.created_utc,
            "library_kind": self.library_kind,
        }

    @classmethod
    def from_json(cls, data: object, where: str = "metadata") -> DatasetMetadata:
        """Metadata from its manifest form, checking every key and type.

        Raises
        ------
        DatasetError
            A key is missing, unknown or of the wrong type; ``where`` prefixes the message.
        """
        if not isinstance(data, dict):
            raise DatasetError(f"{where}: 'metadata' must be an object, got {type(data).__name__}")
        missing = [key for key in _METADATA_KEYS if key not in data]
        if missing:
            raise DatasetError(f"{where}: metadata key {missing[0]!r} is missing")
        unknown = sorted(set(data) - set(_METADATA_KEYS) - set(_OPTIONAL_METADATA_KEYS))
        if unknown:
            raise DatasetError(f"{where}: unknown metadata key {unknown[0]!r}")
        for key, types in _METADATA_KEYS.items():
            value = data[key]
            if isinstance(value, bool) or not isinstance(value, types):
                raise DatasetError(
                    f"{where}: metadata key {key!r} must be "
                    f"{' or '.join(t.__name__ for t in types)}, got {type(value).__name__}"
                )
        for key in ("velocities_mps", "lanes_m"):
            if not all(isinstance(v, int | float) and not isinstance(v, bool) for v in data[key]):
                raise DatasetError(f"{where}: metadata key {key!r} must be a list of numbers")
        for key in ("attribute_names", "attribute_units"):
            if not all(isinstance(v, str) for v in data[key]):
                raise DatasetError(f"{where}: metadata key {key!r} must be a list of strings")
        kind = data.get("library_kind", "paper")  # older manifests: the paper's library
        if not isinstance(kind, str) or kind not in LIBRARY_KINDS:
            raise DatasetError(
                f"{where}: metadata key 'library_kind' must be one of {list(LIBRARY_KINDS)}, "
                f"got {kind!r}"
            )
        try:
            return cls(
                library_kind=cast(LibraryKind, kind),
                delta_th_m=float(data["delta_th_m"]),
                velocities_mps=tuple(float(v) for v in data["velocities_mps"]),
                lanes_m=tuple(float(v) for v in data["lanes_m"]),
                generator_config=data["generator_config"],
                generator_seed=data["generator_seed"],
                attribute_names=tuple(data["attribute_names"]),
                attribute_units=tuple(data["attribute_units"]),
                interpnav_version=data["interpnav_version"],
                created_utc=data["created_utc"],
            )
        except DatasetError as error:
            raise DatasetError(f"{where}: {error}") from None


@dataclass(frozen=True, eq=False)
class Dataset:
    """A dataset in memory: where it lives, what it was made from, its samples.

    Parameters
    ----------
    path : Path
        The dataset directory.
    metadata : DatasetMetadata
        Its metadata.
    samples : SampleBatch
        Every sample, the generated ones first, then the run-time additions in append order.
    """

    path: Path
    metadata: DatasetMetadata
    samples: SampleBatch

    def __len__(self) -> int:
        return len(self.samples)


# ---------------------------------------------------------------------------------------
# Validation shared by create, load and append


def check_expectations(
    metadata: DatasetMetadata,
    where: str,
    *,
    expect_delta_th_m: float | None = None,
    expect_grid: TrainingGrid | None = None,
) -> None:
    """Check that metadata agrees with the run's threshold and training grid.

    Parameters
    ----------
    metadata : DatasetMetadata
        The metadata to check.
    where : str
        The file named in the error message.
    expect_delta_th_m : float or None
        The run's interference threshold, m; ``None`` skips the check.
    expect_grid : TrainingGrid or None
        The run's velocity and lane sets; ``None`` skips the check.

    Raises
    ------
    DatasetError
        The metadata disagrees.
    """
    if expect_delta_th_m is not None and not math.isclose(
        metadata.delta_th_m, expect_delta_th_m, rel_tol=0.0, abs_tol=1e-9
    ):
        raise DatasetError(
            f"{where}: dataset delta_th_m is {metadata.delta_th_m} m "
            f"but the run expects {expect_delta_th_m} m"
        )
    if expect_grid is not None:
        if not _same_values(metadata.lanes_m, expect_grid.lanes):
            raise DatasetError(
                f"{where}: dataset lane set {list(metadata.lanes_m)} m "
                f"differs from the expected {list(expect_grid.lanes)} m"
            )
        if not _same_values(metadata.velocities_mps, expect_grid.velocities):
            raise DatasetError(
                f"{where}: dataset velocity set {list(metadata.velocities_mps)} m/s "
                f"differs from the expected {list(expect_grid.velocities)} m/s"
            )


def _same_values(a: tuple[float, ...], b: tuple[float, ...]) -> bool:
    return len(a) == len(b) and all(abs(x - y) <= GRID_TOLERANCE for x, y in zip(a, b, strict=True))


def _on_grid(values: np.ndarray, grid_values: tuple[float, ...]) -> np.ndarray:
    """Mask of the values within :data:`GRID_TOLERANCE` of some value of the grid."""
    grid_array = np.asarray(grid_values, dtype=np.float64)
    index = np.clip(np.searchsorted(grid_array, values), 1, max(len(grid_array) - 1, 1))
    below = grid_array[index - 1]
    above = grid_array[np.minimum(index, len(grid_array) - 1)]
    distance = np.minimum(np.abs(values - below), np.abs(values - above))
    return np.asarray(distance <= GRID_TOLERANCE)


def _value_problem(
    attributes: FloatArray,
    time: FloatArray,
    source_codes: IntArray,
    source_names: tuple[str, ...],
    grid: TrainingGrid,
) -> tuple[int, str] | None:
    """The first bad sample (its row and what is wrong), or None.

    Sources come as codes into ``source_names`` so that a million strings are never compared.
    """
    bad_names = [i for i, name in enumerate(source_names) if name not in SAMPLE_SOURCES]
    if bad_names:
        row = int(np.argmax(np.isin(source_codes, bad_names)))
        return row, (
            f"has unknown source {source_names[source_codes[row]]!r} "
            f"(known: {', '.join(SAMPLE_SOURCES)})"
        )
    finite = np.isfinite(attributes)
    if not finite.all():
        row, col = (int(i) for i in np.argwhere(~finite)[0])
        return row, f"has a non-finite {ATTRIBUTE_NAMES[col]} ({attributes[row, col]})"
    if not np.isfinite(time).all():
        row = int(np.argmax(~np.isfinite(time)))
        return row, f"has a non-finite time ({time[row]})"
    for name in ("d", "v_h", "v_r"):
        column = attributes[:, ATTRIBUTE_INDEX[name]]
        if (column < 0).any():
            row = int(np.argmax(column < 0))
            return row, f"has a negative {name} ({column[row]})"
    theta = attributes[:, ATTRIBUTE_INDEX["theta"]]
    outside = np.abs(theta) > 180.0
    if outside.any():
        row = int(np.argmax(outside))
        return row, f"has theta {theta[row]} deg outside [-180, 180]"
    lane = attributes[:, ATTRIBUTE_INDEX["lane"]]
    off_lane = ~_on_grid(lane, grid.lanes)
    if off_lane.any():
        row = int(np.argmax(off_lane))
        return row, f"has lane {lane[row]} m, not in the lane set {list(grid.lanes)} m"
    if "generated" in source_names:
        generated = source_codes == source_names.index("generated")
        v_r = attributes[:, ATTRIBUTE_INDEX["v_r"]]
        off_speed = generated & ~_on_grid(v_r, grid.velocities)
        if off_speed.any():
            row = int(np.argmax(off_speed))
            return row, (
                f"is generated with v_r {v_r[row]} m/s, not in the velocity set "
                f"{list(grid.velocities)} m/s"
            )
    return None


def check_samples(samples: SampleBatch, grid: TrainingGrid, where: str) -> None:
    """Check the values of a batch against the dataset's grid.

    The checks: every column of shape (n,); attributes and times finite; sources known;
    ``d``, ``v_h`` and ``v_r`` not negative; ``theta`` within [-180, 180] deg; every ``lane``
    a lane of the set (within :data:`GRID_TOLERANCE`); the ``v_r`` of every generated sample
    a velocity of the set (run-time samples may have any speed).

    Parameters
    ----------
    samples : SampleBatch
        The batch; its arrays are re-checked, since arrays stay mutable after construction.
    grid : TrainingGrid
        The dataset's velocity and lane sets.
    where : str
        The file or batch named in the error message.

    Raises
    ------
    DatasetError
        The first problem found, naming the sample index and column.
    """
    attributes = samples.attributes
    n = len(samples)
    if attributes.shape != (n, len(ATTRIBUTE_NAMES)):
        raise DatasetError(f"{where}: attributes have shape {attributes.shape}")
    for name, column in (
        ("interfering", samples.interfering),
        ("run_id", samples.run_id),
        ("human_id", samples.human_id),
        ("seed", samples.seed),
        ("time", samples.time),
        ("source", samples.source),
    ):
        if column.shape != (n,):
            raise DatasetError(
                f"{where}: column {name!r} has shape {column.shape}, expected ({n},)"
            )
    names, codes = np.unique(np.asarray(samples.source, dtype=np.str_), return_inverse=True)
    problem = _value_problem(
        attributes,
        samples.time,
        codes.astype(np.int64),
        tuple(str(name) for name in names),
        grid,
    )
    if problem is not None:
        row, what = problem
        raise DatasetError(f"{where}: sample {row} {what}")


# ---------------------------------------------------------------------------------------
# Parquet encoding


def _to_table(samples: SampleBatch) -> pa.Table:
    arrays: list[pa.Array] = [
        pa.array(samples.attributes[:, i], type=pa.float64()) for i in range(len(ATTRIBUTE_NAMES))
    ]
    arrays += [
        pa.array(samples.interfering, type=pa.bool_()),
        pa.array(samples.run_id, type=pa.int64()),
        pa.array(samples.human_id, type=pa.int64()),
        pa.array(samples.seed, type=pa.int64()),
        pa.array(samples.time, type=pa.float64()),
        pa.array(samples.source.astype(object), type=pa.string()),
    ]
    return pa.Table.from_arrays(arrays, schema=pa.schema(list(COLUMN_TYPES.items())))


def _encode_part(samples: SampleBatch) -> bytes:
    sink = pa.BufferOutputStream()
    # Dictionary encoding keeps the repetitive source column tiny; statistics help no reader.
    pq.write_table(
        _to_table(samples),
        sink,
        compression="lz4",
        use_dictionary=["source"],
        write_statistics=False,
    )
    return bytes(sink.getvalue().to_pybytes())


@dataclass(frozen=True, eq=False)
class _PartColumns:
    """The columns of one part file, sources as codes into a few names."""

    attributes: FloatArray
    interfering: BoolArray
    run_id: IntArray
    human_id: IntArray
    seed: IntArray
    time: FloatArray
    source_codes: IntArray
    source_names: tuple[str, ...]

    def sources(self) -> NDArray[np.str_]:
        """The source column as strings, shape (n,)."""
        return np.asarray(self.source_names, dtype="<U19")[self.source_codes]


def _decode_part(data: bytes, where: str, expected_rows: int) -> _PartColumns:
    try:
        table = pq.read_table(pa.BufferReader(data))
    except (pa.ArrowException, OSError) as error:
        message = str(error).splitlines()[0] if str(error) else type(error).__name__
        raise DatasetError(f"{where}: not a readable Parquet file ({message})") from None
    names = table.schema.names
    if names != list(COLUMN_TYPES):
        missing = [n for n in COLUMN_TYPES if n not in names]
        extra = [n for n in names if n not in COLUMN_TYPES]
        detail = f"missing {missing}" if missing else f"unexpected {extra}" if extra else "order"
        raise DatasetError(f"{where}: wrong columns ({detail}); expected {list(COLUMN_TYPES)}")
    for name, expected in COLUMN_TYPES.items():
        actual = table.schema.field(name).type
        is_string = name == "source" and (
            actual in (pa.string(), pa.large_string())
            or (pa.types.is_dictionary(actual) and actual.value_type == pa.string())
        )
        if actual != expected and not is_string:
            raise DatasetError(f"{where}: column {name!r} has type {actual}, expected {expected}")
        nulls = table.column(name).null_count
        if nulls:
            raise DatasetError(f"{where}: column {name!r} has {nulls} null values")
    if table.num_rows != expected_rows:
        raise DatasetError(
            f"{where}: holds {table.num_rows} rows but the manifest says {expected_rows}"
        )
    attributes = np.empty((table.num_rows, len(ATTRIBUTE_NAMES)), dtype=np.float64)
    for i, name in enumerate(ATTRIBUTE_NAMES):
        attributes[:, i] = table.column(name).to_numpy()
    source_column = table.column("source").combine_chunks()
    if not pa.types.is_dictionary(source_column.type):
        source_column = source_column.dictionary_encode()
    return _PartColumns(
        attributes=attributes,
        interfering=np.asarray(table.column("interfering").to_numpy(), dtype=np.bool_),
        run_id=np.asarray(table.column("run_id").to_numpy(), dtype=np.int64),
        human_id=np.asarray(table.column("human_id").to_numpy(), dtype=np.int64),
        seed=np.asarray(table.column("seed").to_numpy(), dtype=np.int64),
        time=np.asarray(table.column("time").to_numpy(), dtype=np.float64),
        source_codes=np.asarray(
            source_column.indices.to_numpy(zero_copy_only=False), dtype=np.int64
        ),
        source_names=tuple(str(name) for name in source_column.dictionary.to_pylist()),
    )


# ---------------------------------------------------------------------------------------
# Durable file operations


def _fault_point(point: str) -> None:
    """Kill the process at ``point`` of an append when the test hook asks for it."""
    request = os.environ.get(FAULT_INJECT_ENV)
    if request == f"append:{point}":
        os.kill(os.getpid(), signal.SIGKILL)


def _check_fault_request() -> None:
    request = os.environ.get(FAULT_INJECT_ENV)
    if request is None or not request.startswith("append:"):
        return
    if request.removeprefix("append:") not in APPEND_FAULT_POINTS:
        raise DatasetError(
            f"{FAULT_INJECT_ENV}={request!r} names no append point "
            f"(known: {', '.join(APPEND_FAULT_POINTS)})"
        )


def _write_durable(
    path: Path, data: bytes, *, mid_fault: str | None = None, unsynced_fault: str | None = None
) -> None:
    """Write ``data`` to ``path`` and fsync it; the faults name test kill points on the way."""
    with open(path, "wb") as handle:
        half = len(data) // 2 if mid_fault is not None else len(data)
        handle.write(data[:half])
        if mid_fault is not None:
            handle.flush()
            _fault_point(mid_fault)
        handle.write(data[half:])
        handle.flush()
        if unsynced_fault is not None:
            _fault_point(unsynced_fault)
        os.fsync(handle.fileno())


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY | os.O_DIRECTORY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


@contextlib.contextmanager
def _exclusive_lock(lock_path: Path) -> Iterator[None]:
    with open(lock_path, "a") as handle:
        fcntl.flock(handle.fileno(), fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle.fileno(), fcntl.LOCK_UN)


def _part_entry(index: int, data: bytes, rows: int) -> dict[str, Any]:
    digest = hashlib.sha256(data).hexdigest()
    return {
        "file": f"{_PART_PREFIX}{index:05d}-{digest[:16]}{_PART_SUFFIX}",
        "rows": rows,
        "bytes": len(data),
        "sha256": digest,
    }


def _manifest_bytes(metadata: DatasetMetadata, parts: list[dict[str, Any]]) -> bytes:
    manifest = {"schema_version": SCHEMA_VERSION, "metadata": metadata.to_json(), "parts": parts}
    return (json.dumps(manifest, indent=2, sort_keys=True, allow_nan=False) + "\n").encode()


# ---------------------------------------------------------------------------------------
# Reading


def _read_manifest(path: Path) -> tuple[DatasetMetadata, list[dict[str, Any]]]:
    if not path.exists():
        raise DatasetError(f"{path}: dataset not found")
    if not path.is_dir():
        raise DatasetError(
            f"{path}: not a dataset directory (expected a folder with {MANIFEST_NAME})"
        )
    manifest_path = path / MANIFEST_NAME
    where = str(manifest_path)
    try:
        text = manifest_path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise DatasetError(
            f"{where}: missing (not a dataset, or its creation never finished)"
        ) from None
    except (OSError, UnicodeDecodeError) as error:
        raise DatasetError(f"{where}: cannot be read ({error})") from None
    try:
        manifest = json.loads(text)
    except json.JSONDecodeError as error:
        raise DatasetError(f"{where}: not valid JSON ({error})") from None
    if not isinstance(manifest, dict):
        raise DatasetError(f"{where}: must hold a JSON object")
    version = manifest.get("schema_version")
    if version is None:
        raise DatasetError(f"{where}: key 'schema_version' is missing")
    if isinstance(version, bool) or not isinstance(version, int):
        raise DatasetError(f"{where}: schema_version must be an integer, got {version!r}")
    if version != SCHEMA_VERSION:
        raise DatasetError(
            f"{where}: schema version {version}, but this interpnav reads version {SCHEMA_VERSION}"
        )
    for key in ("metadata", "parts"):
        if key not in manifest:
            raise DatasetError(f"{where}: key {key!r} is missing")
    metadata = DatasetMetadata.from_json(manifest["metadata"], where)
    parts = manifest["parts"]
    if not isinstance(parts, list):
        raise DatasetError(f"{where}: 'parts' must be a list")
    seen: set[str] = set()
    for i, part in enumerate(parts):
        if not isinstance(part, dict) or set(part) != {"file", "rows", "bytes", "sha256"}:
            raise DatasetError(f"{where}: part {i} must have exactly file, rows, bytes, sha256")
        name = part["file"]
        if (
            not isinstance(name, str)
            or Path(name).name != name
            or not (name.startswith(_PART_PREFIX) and name.endswith(_PART_SUFFIX))
        ):
            raise DatasetError(f"{where}: part {i} has a bad file name {name!r}")
        if name in seen:
            raise DatasetError(f"{where}: part {name} is listed twice")
        seen.add(name)
        for key in ("rows", "bytes"):
            value = part[key]
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise DatasetError(f"{where}: part {i} {key} must be a non-negative integer")
        if not isinstance(part["sha256"], str) or len(part["sha256"]) != 64:
            raise DatasetError(f"{where}: part {i} sha256 must be 64 hex digits")
    return metadata, parts


def _read_part(path: Path, part: dict[str, Any]) -> _PartColumns:
    part_path = path / part["file"]
    where = str(part_path)
    try:
        data = part_path.read_bytes()
    except FileNotFoundError:
        raise DatasetError(f"{where}: part file listed in the manifest is missing") from None
    except OSError as error:
        raise DatasetError(f"{where}: cannot be read ({error})") from None
    if len(data) < part["bytes"]:
        raise DatasetError(
            f"{where}: truncated ({len(data)} bytes, the manifest says {part['bytes']})"
        )
    if len(data) > part["bytes"]:
        raise DatasetError(
            f"{where}: {len(data)} bytes, longer than the {part['bytes']} the manifest says"
        )
    digest = hashlib.sha256(data).hexdigest()
    if digest != part["sha256"]:
        raise DatasetError(
            f"{where}: checksum mismatch (sha256 {digest[:16]}..., "
            f"the manifest says {part['sha256'][:16]}...): the file is corrupt"
        )
    return _decode_part(data, where, part["rows"])


def _load_unlocked(
    path: Path, expect_delta_th_m: float | None, expect_grid: TrainingGrid | None
) -> tuple[Dataset, list[dict[str, Any]]]:
    metadata, parts = _read_manifest(path)
    check_expectations(
        metadata,
        str(path / MANIFEST_NAME),
        expect_delta_th_m=expect_delta_th_m,
        expect_grid=expect_grid,
    )
    grid = metadata.grid
    columns = []
    for part in parts:
        part_columns = _read_part(path, part)
        problem = _value_problem(
            part_columns.attributes,
            part_columns.time,
            part_columns.source_codes,
            part_columns.source_names,
            grid,
        )
        if problem is not None:
            raise DatasetError(f"{path / part['file']}: sample {problem[0]} {problem[1]}")
        columns.append(part_columns)
    if not columns:
        samples = SampleBatch.empty()
    else:
        # One SampleBatch for all parts: its own validation is the costly step of a load.
        samples = SampleBatch(
            attributes=np.concatenate([c.attributes for c in columns]),
            interfering=np.concatenate([c.interfering for c in columns]),
            run_id=np.concatenate([c.run_id for c in columns]),
            human_id=np.concatenate([c.human_id for c in columns]),
            time=np.concatenate([c.time for c in columns]),
            seed=np.concatenate([c.seed for c in columns]),
            source=np.concatenate([c.sources() for c in columns]),
        )
    return Dataset(path=path, metadata=metadata, samples=samples), parts


def load(
    path: str | os.PathLike[str],
    *,
    expect_delta_th_m: float | None = None,
    expect_grid: TrainingGrid | None = None,
) -> Dataset:
    """Load and validate a dataset.

    Validated: the manifest (schema version, metadata keys and types, part list), each
    listed part (size, sha256, Parquet readability, column names and types, no nulls, row
    count) and the values (see :func:`check_samples`). Part files the manifest does not list
    are ignored. Nothing on disk is modified.

    Parameters
    ----------
    path : path-like
        The dataset directory.
    expect_delta_th_m : float or None
        The run's interference threshold, m; the dataset's must match it.
    expect_grid : TrainingGrid or None
        The run's velocity and lane sets; the dataset's must match them.

    Returns
    -------
    Dataset
        The samples in stored order: generated first, then run-time additions.

    Raises
    ------
    DatasetError
        One line naming the file and what is wrong.
    """
    dataset, _ = _load_unlocked(Path(path), expect_delta_th_m, expect_grid)
    return dataset


def read_metadata(path: str | os.PathLike[str]) -> DatasetMetadata:
    """A dataset's metadata from its manifest alone (no part is read or checked).

    Raises
    ------
    DatasetError
        One line naming the file: missing, unreadable or malformed manifest.
    """
    metadata, _ = _read_manifest(Path(path))
    return metadata


# ---------------------------------------------------------------------------------------
# Writing


def _is_dataset_leftover(name: str) -> bool:
    return name in (MANIFEST_NAME, LOCK_NAME, _MANIFEST_TMP_NAME) or (
        name.startswith(_PART_PREFIX) and name.endswith(_PART_SUFFIX)
    )


def create(
    path: str | os.PathLike[str],
    samples: SampleBatch,
    metadata: DatasetMetadata,
    *,
    overwrite: bool = False,
) -> Dataset:
    """Write a new dataset atomically.

    Everything is written into a temporary sibling directory, fsynced, then renamed to
    ``path``; a crash leaves either no dataset at ``path`` or a complete one (plus possibly a
    hidden ``.NAME.tmp-*`` sibling). With ``overwrite``, an existing dataset is moved aside
    and removed only once the new one is in place.

    Parameters
    ----------
    path : path-like
        The dataset directory to create (parents are created).
    samples : SampleBatch
        The samples, of shape (n,) per column, attributes (n, 8).
    metadata : DatasetMetadata
        Their metadata; the samples must fit its grid.
    overwrite : bool
        Replace an existing dataset. A directory holding anything but dataset files is never
        replaced.

    Returns
    -------
    Dataset
        The dataset as written.

    Raises
    ------
    DatasetError
        ``path`` exists (without ``overwrite``) or holds other files; the samples are invalid.
    """
    target = Path(path)
    check_samples(samples, metadata.grid, f"samples to write to {target}")
    if target.exists() or target.is_symlink():
        if not overwrite:
            raise DatasetError(f"{target}: already exists (pass overwrite to replace it)")
        if not target.is_dir():
            raise DatasetError(f"{target}: exists and is not a dataset directory; not replacing it")
        foreign = sorted(p.name for p in target.iterdir() if not _is_dataset_leftover(p.name))
        if foreign:
            raise DatasetError(
                f"{target}: holds {foreign[0]!r}, which is not a dataset file; not replacing it"
            )
    target.parent.mkdir(parents=True, exist_ok=True)
    token = uuid.uuid4().hex[:12]
    staging = target.parent / f".{target.name}.tmp-{token}"
    staging.mkdir()
    try:
        parts = []
        if len(samples):
            data = _encode_part(samples)
            entry = _part_entry(0, data, len(samples))
            _write_durable(staging / entry["file"], data)
            parts.append(entry)
        _write_durable(staging / MANIFEST_NAME, _manifest_bytes(metadata, parts))
        _write_durable(staging / LOCK_NAME, b"")
        _fsync_dir(staging)
        retired: Path | None = None
        if target.exists():
            retired = target.parent / f".{target.name}.old-{token}"
            os.rename(target, retired)
        try:
            os.rename(staging, target)
        except OSError as error:
            if retired is not None:
                os.rename(retired, target)
            raise DatasetError(f"{target}: cannot be created ({error.strerror})") from None
        _fsync_dir(target.parent)
        if retired is not None:
            shutil.rmtree(retired, ignore_errors=True)
    finally:
        if staging.exists():
            shutil.rmtree(staging, ignore_errors=True)
    return Dataset(path=target, metadata=metadata, samples=samples)


def append(path: str | os.PathLike[str], samples: SampleBatch) -> Dataset:
    """Add run-time samples to a dataset, crash-safely (see the module docstring).

    The samples are validated against the dataset's grid before anything is touched: a
    failed append leaves every file byte-identical. Concurrent appenders are serialised by an
    exclusive ``fcntl.flock`` on ``PATH/.lock``; part files left unlisted by killed appends
    are removed after a successful one.

    Parameters
    ----------
    path : path-like
        The dataset directory.
    samples : SampleBatch
        The new samples; each one's ``source`` gives the reason it was added, one of
        :data:`RUNTIME_SOURCES` (``"threshold_violation"`` or ``"out_of_bounds"``).

    Returns
    -------
    Dataset
        The whole dataset after the append (every earlier sample, then ``samples``).

    Raises
    ------
    DatasetError
        The dataset is missing or invalid, or a sample is invalid (non-finite, off the lane
        set, or with a source that is not a run-time reason).
    """
    target = Path(path)
    _check_fault_request()
    metadata, _ = _read_manifest(target)
    where = f"samples to append to {target}"
    not_runtime = ~np.isin(np.asarray(samples.source), np.asarray(RUNTIME_SOURCES))
    if not_runtime.any():
        row = int(np.argmax(not_runtime))
        raise DatasetError(
            f"{where}: sample {row} has source {str(samples.source[row])!r}; appended samples "
            f"must give a run-time reason ({', '.join(RUNTIME_SOURCES)})"
        )
    check_samples(samples, metadata.grid, where)
    if len(samples) == 0:
        return load(target)
    with _exclusive_lock(target / LOCK_NAME):
        _fault_point("after_lock")
        # Another appender may have grown the dataset since the manifest was read above.
        existing, parts = _load_unlocked(target, None, None)
        data = _encode_part(samples)
        entry = _part_entry(len(parts), data, len(samples))
        part_path = target / entry["file"]
        _write_durable(
            part_path, data, mid_fault="mid_part_write", unsynced_fault="after_part_write"
        )
        # The part's directory entry must be durable before a manifest can name it.
        _fsync_dir(target)
        _fault_point("after_part_fsync")
        new_parts = [*parts, entry]
        tmp_path = target / _MANIFEST_TMP_NAME
        _write_durable(
            tmp_path, _manifest_bytes(existing.metadata, new_parts), mid_fault="mid_manifest_tmp"
        )
        _fault_point("after_manifest_tmp")
        os.replace(tmp_path, target / MANIFEST_NAME)
        _fault_point("after_replace")
        _fsync_dir(target)
        _fault_point("after_dir_fsync")
        listed = {p["file"] for p in new_parts}
        for leftover in target.iterdir():
            name = leftover.name
            if name.startswith(_PART_PREFIX) and name.endswith(_PART_SUFFIX) and name not in listed:
                leftover.unlink(missing_ok=True)
    return Dataset(
        path=target,
        metadata=existing.metadata,
        samples=SampleBatch.concatenate([existing.samples, samples]),
    )


__all__ = [
    "APPEND_FAULT_POINTS",
    "COLUMN_TYPES",
    "FAULT_INJECT_ENV",
    "GRID_TOLERANCE",
    "LOCK_NAME",
    "MANIFEST_NAME",
    "RUNTIME_SOURCES",
    "SCHEMA_VERSION",
    "Dataset",
    "DatasetError",
    "DatasetMetadata",
    "append",
    "check_expectations",
    "check_samples",
    "create",
    "load",
]
