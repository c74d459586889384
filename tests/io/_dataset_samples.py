"""Small, seeded sample batches and dataset helpers shared by the dataset-store tests."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from interpnav.io import DatasetMetadata
from interpnav.types import SampleBatch, TrainingGrid

GRID = TrainingGrid(velocities=(0.2, 0.6, 1.0), lanes=(-1.0, 0.0, 1.0))
DELTA_TH_M = 1.5
CREATED_UTC = "2026-01-01T00:00:00+00:00"


def make_samples(n: int, seed: int, source: str = "generated", run_offset: int = 0) -> SampleBatch:
    """``n`` plausible samples on :data:`GRID`, drawn from ``seed``."""
    rng = np.random.default_rng(seed)
    attributes = np.column_stack(
        [
            rng.uniform(-5.0, 5.0, n),  # dx, m
            rng.uniform(-5.0, 5.0, n),  # dy, m
            rng.uniform(-180.0, 180.0, n),  # theta, deg
            rng.uniform(0.0, 5.0, n),  # d, m
            rng.uniform(-2.0, 2.0, n),  # d_dot, m/s
            rng.uniform(0.5, 1.5, n),  # v_h, m/s
            rng.choice(GRID.velocities, n),  # v_r, m/s
            rng.choice(GRID.lanes, n),  # lane, m
        ]
    )
    return SampleBatch(
        attributes=attributes,
        interfering=rng.random(n) < 0.4,
        run_id=run_offset + rng.integers(0, 50, n),
        human_id=rng.integers(0, 3, n),
        time=rng.uniform(0.0, 20.0, n),
        seed=np.full(n, seed, dtype=np.int64),
        source=np.full(n, source),
    )


def make_metadata(
    delta_th_m: float = DELTA_TH_M, grid: TrainingGrid = GRID, seed: int = 11
) -> DatasetMetadata:
    return DatasetMetadata(
        delta_th_m=delta_th_m,
        velocities_mps=grid.velocities,
        lanes_m=grid.lanes,
        generator_config={"runs_per_command": 2, "human_speed_mps": (0.5, 1.5)},
        generator_seed=seed,
        created_utc=CREATED_UTC,
    )


def assert_same_samples(actual: SampleBatch, expected: SampleBatch) -> None:
    np.testing.assert_array_equal(actual.attributes, expected.attributes)
    np.testing.assert_array_equal(actual.interfering, expected.interfering)
    np.testing.assert_array_equal(actual.run_id, expected.run_id)
    np.testing.assert_array_equal(actual.human_id, expected.human_id)
    np.testing.assert_array_equal(actual.seed, expected.seed)
    np.testing.assert_array_equal(actual.time, expected.time)
    np.testing.assert_array_equal(actual.source, expected.source)


def snapshot(path: Path) -> dict[str, bytes]:
    """Every file under ``path`` with its bytes."""
    return {
        str(p.relative_to(path)): p.read_bytes() for p in sorted(path.rglob("*")) if p.is_file()
    }


def read_manifest(path: Path) -> dict[str, Any]:
    loaded: dict[str, Any] = json.loads((path / "manifest.json").read_text())
    return loaded


def write_manifest(path: Path, manifest: dict[str, Any]) -> None:
    (path / "manifest.json").write_text(json.dumps(manifest))


def replace_part(path: Path, table: pa.Table, index: int = 0) -> Path:
    """Write ``table`` over part ``index`` and make the manifest agree with its bytes."""
    manifest = read_manifest(path)
    entry = manifest["parts"][index]
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink)
    data = sink.getvalue().to_pybytes()
    part_path: Path = path / str(entry["file"])
    part_path.write_bytes(data)
    entry.update(bytes=len(data), sha256=hashlib.sha256(data).hexdigest(), rows=table.num_rows)
    write_manifest(path, manifest)
    return part_path


def part_table(path: Path, index: int = 0) -> pa.Table:
    manifest = read_manifest(path)
    return pq.read_table(path / manifest["parts"][index]["file"])
