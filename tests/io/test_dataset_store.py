"""The dataset store: round trips, appends, summaries and every bad input."""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest
from _dataset_samples import (
    DELTA_TH_M,
    GRID,
    assert_same_samples,
    make_metadata,
    make_samples,
    part_table,
    read_manifest,
    replace_part,
    snapshot,
    write_manifest,
)
from hypothesis import given, settings
from hypothesis import strategies as st

from interpnav import __version__
from interpnav.io import (
    SCHEMA_VERSION,
    DatasetError,
    DatasetMetadata,
    append,
    create,
    load,
    summarize,
)
from interpnav.types import (
    ATTRIBUTE_INDEX,
    ATTRIBUTE_NAMES,
    InterpnavError,
    SampleBatch,
    TrainingGrid,
)


@pytest.fixture
def dataset_path(tmp_path: Path) -> Path:
    path = tmp_path / "data"
    create(path, make_samples(300, seed=1), make_metadata())
    return path


def _error(path: Path, **expect: object) -> str:
    with pytest.raises(DatasetError) as caught:
        load(path, **expect)  # type: ignore[arg-type]
    message = str(caught.value)
    assert "\n" not in message, message
    return message


# --------------------------------------------------------------------------- round trips


def test_create_then_load_gives_back_every_column_and_the_metadata(tmp_path: Path) -> None:
    samples = make_samples(500, seed=3)
    metadata = make_metadata()
    created = create(tmp_path / "data", samples, metadata)
    loaded = load(tmp_path / "data", expect_delta_th_m=DELTA_TH_M, expect_grid=GRID)
    assert len(loaded) == len(created) == 500
    assert_same_samples(loaded.samples, samples)
    assert loaded.metadata == metadata
    assert loaded.metadata.grid == GRID
    assert loaded.metadata.interpnav_version == __version__
    # Tuples of the generator config come back as JSON lists, on both sides.
    assert loaded.metadata.generator_config["human_speed_mps"] == [0.5, 1.5]
    manifest = read_manifest(tmp_path / "data")
    assert manifest["schema_version"] == SCHEMA_VERSION == 1
    assert manifest["metadata"]["attribute_names"] == list(ATTRIBUTE_NAMES)
    assert [part["rows"] for part in manifest["parts"]] == [500]


def test_same_samples_and_metadata_give_byte_identical_files(tmp_path: Path) -> None:
    create(tmp_path / "a", make_samples(200, seed=5), make_metadata())
    create(tmp_path / "b", make_samples(200, seed=5), make_metadata())
    assert snapshot(tmp_path / "a") == snapshot(tmp_path / "b")
    create(tmp_path / "c", make_samples(200, seed=6), make_metadata())
    assert snapshot(tmp_path / "a") != snapshot(tmp_path / "c")


def test_empty_dataset_round_trips(tmp_path: Path) -> None:
    create(tmp_path / "empty", SampleBatch.empty(), make_metadata())
    loaded = load(tmp_path / "empty")
    assert len(loaded) == 0
    assert read_manifest(tmp_path / "empty")["parts"] == []


def test_create_refuses_an_existing_dataset_unless_overwrite(dataset_path: Path) -> None:
    before = snapshot(dataset_path)
    with pytest.raises(DatasetError, match="already exists"):
        create(dataset_path, make_samples(10, seed=9), make_metadata())
    assert snapshot(dataset_path) == before
    create(dataset_path, make_samples(10, seed=9), make_metadata(), overwrite=True)
    assert_same_samples(load(dataset_path).samples, make_samples(10, seed=9))
    assert not [p for p in dataset_path.parent.iterdir() if p.name.startswith(".")]


def test_overwrite_never_deletes_a_folder_that_is_not_a_dataset(tmp_path: Path) -> None:
    folder = tmp_path / "mine"
    folder.mkdir()
    (folder / "thesis.tex").write_text("precious")
    with pytest.raises(DatasetError, match=r"thesis\.tex"):
        create(folder, make_samples(10, seed=9), make_metadata(), overwrite=True)
    assert (folder / "thesis.tex").read_text() == "precious"


def test_create_with_invalid_samples_writes_nothing(tmp_path: Path) -> None:
    samples = make_samples(20, seed=2)
    samples.attributes[4, ATTRIBUTE_INDEX["v_r"]] = 0.45  # a generated speed off the grid
    with pytest.raises(DatasetError, match=r"sample 4 is generated with v_r 0.45 m/s"):
        create(tmp_path / "data", samples, make_metadata())
    assert list(tmp_path.iterdir()) == []


def test_metadata_rejects_bad_values() -> None:
    with pytest.raises(DatasetError, match="velocity set is empty"):
        DatasetMetadata(
            delta_th_m=1.5, velocities_mps=(), lanes_m=(0.0,), generator_config={}, generator_seed=0
        )
    with pytest.raises(DatasetError, match="delta_th_m must be a positive number"):
        DatasetMetadata(
            delta_th_m=-1.0,
            velocities_mps=(1.0,),
            lanes_m=(0.0,),
            generator_config={},
            generator_seed=0,
        )
    with pytest.raises(DatasetError, match="generator_config is not JSON-serialisable"):
        DatasetMetadata(
            delta_th_m=1.5,
            velocities_mps=(1.0,),
            lanes_m=(0.0,),
            generator_config={"x": object()},
            generator_seed=0,
        )
    assert issubclass(DatasetError, InterpnavError)


# --------------------------------------------------------------------------- appends


def test_append_adds_runtime_samples_after_the_old_ones(dataset_path: Path) -> None:
    old = load(dataset_path).samples
    first = make_samples(7, seed=20, source="threshold_violation")
    second = make_samples(4, seed=21, source="out_of_bounds")
    after_first = append(dataset_path, first)
    assert len(after_first) == 307
    returned = append(dataset_path, second)
    loaded = load(dataset_path, expect_delta_th_m=DELTA_TH_M, expect_grid=GRID)
    expected = SampleBatch.concatenate([old, first, second])
    assert_same_samples(loaded.samples, expected)
    assert_same_samples(returned.samples, expected)
    assert [part["rows"] for part in read_manifest(dataset_path)["parts"]] == [300, 7, 4]


def test_runtime_samples_may_have_any_speed_but_must_be_in_a_lane(dataset_path: Path) -> None:
    off_speed = make_samples(3, seed=22, source="out_of_bounds")
    off_speed.attributes[:, ATTRIBUTE_INDEX["v_r"]] = 0.33
    append(dataset_path, off_speed)
    assert summarize(load(dataset_path)).n_off_grid == 3
    off_lane = make_samples(3, seed=23, source="out_of_bounds")
    off_lane.attributes[1, ATTRIBUTE_INDEX["lane"]] = 0.5
    with pytest.raises(DatasetError, match=r"sample 1 has lane 0.5 m, not in the lane set"):
        append(dataset_path, off_lane)


def test_append_of_nothing_changes_nothing(dataset_path: Path) -> None:
    before = snapshot(dataset_path)
    assert len(append(dataset_path, SampleBatch.empty())) == 300
    assert snapshot(dataset_path) == before


@pytest.mark.parametrize(
    ("spoil", "message"),
    [
        (
            lambda b: b.attributes.__setitem__((2, ATTRIBUTE_INDEX["d_dot"]), np.nan),
            r"samples to append to .*: sample 2 has a non-finite d_dot \(nan\)",
        ),
        (
            lambda b: b.attributes.__setitem__((0, ATTRIBUTE_INDEX["dx"]), np.inf),
            r"sample 0 has a non-finite dx \(inf\)",
        ),
        (lambda b: b.time.__setitem__(3, np.nan), r"sample 3 has a non-finite time"),
        (
            lambda b: b.attributes.__setitem__((1, ATTRIBUTE_INDEX["d"]), -0.1),
            r"sample 1 has a negative d",
        ),
        (
            lambda b: b.attributes.__setitem__((1, ATTRIBUTE_INDEX["theta"]), 270.0),
            r"sample 1 has theta 270.0 deg outside \[-180, 180\]",
        ),
        (
            lambda b: b.source.__setitem__(2, "generated"),
            r"sample 2 has source 'generated'; appended samples must give a run-time reason",
        ),
    ],
)
def test_a_failed_append_leaves_every_file_byte_identical(
    dataset_path: Path, spoil: object, message: str
) -> None:
    before = snapshot(dataset_path)
    batch = make_samples(5, seed=30, source="threshold_violation")
    spoil(batch)  # type: ignore[operator]
    with pytest.raises(DatasetError, match=message):
        append(dataset_path, batch)
    assert snapshot(dataset_path) == before
    assert len(load(dataset_path)) == 300


def test_append_to_a_corrupt_dataset_fails_and_writes_nothing(dataset_path: Path) -> None:
    part = next(dataset_path.glob("part-*.parquet"))
    data = bytearray(part.read_bytes())
    data[100] ^= 0xFF
    part.write_bytes(bytes(data))
    before = snapshot(dataset_path)
    with pytest.raises(DatasetError, match="checksum mismatch"):
        append(dataset_path, make_samples(5, seed=31, source="threshold_violation"))
    assert snapshot(dataset_path) == before


def test_append_to_a_missing_dataset_says_so(tmp_path: Path) -> None:
    with pytest.raises(DatasetError, match=r"nowhere: dataset not found"):
        append(tmp_path / "nowhere", make_samples(5, seed=31, source="threshold_violation"))
    assert not (tmp_path / "nowhere").exists()


def test_unknown_fault_point_is_refused(
    dataset_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("INTERPNAV_FAULT_INJECT", "append:after_lunch")
    with pytest.raises(DatasetError, match="names no append point"):
        append(dataset_path, make_samples(5, seed=32, source="threshold_violation"))


# --------------------------------------------------------------------------- summary


def test_summary_counts_classes_per_cell_ranges_and_additions(tmp_path: Path) -> None:
    grid = TrainingGrid(velocities=(0.5, 1.0), lanes=(0.0, 1.0))
    # (v_r, lane, interfering) per sample; hand-counted below.
    rows = [(0.5, 0.0, True), (0.5, 0.0, False), (0.5, 0.0, False), (1.0, 1.0, True)]
    attributes = np.array([[1.0, -2.0, 10.0, 3.0, -0.5, 1.2, v, lane] for v, lane, _ in rows])
    attributes[1, :6] = [-4.0, 3.0, -170.0, 0.5, 0.7, 0.6]
    samples = SampleBatch.from_attributes(attributes, np.array([r[2] for r in rows]))
    metadata = make_metadata(grid=grid)
    create(tmp_path / "d", samples, metadata)
    extra = SampleBatch.from_attributes(
        np.array([[0.0, 1.0, 0.0, 1.0, 0.0, 1.0, 0.7, 1.0]]),
        np.array([True]),
        source="out_of_bounds",
    )
    summary = summarize(append(tmp_path / "d", extra))
    assert summary.n_samples == 5
    assert summary.n_interfering == 3
    assert summary.interfering_fraction == pytest.approx(0.6)
    cells = {
        (c.velocity_mps, c.lane_m): (c.n_samples, c.n_interfering) for c in summary.per_command
    }
    assert cells == {(0.5, 0.0): (3, 1), (0.5, 1.0): (0, 0), (1.0, 0.0): (0, 0), (1.0, 1.0): (1, 1)}
    assert summary.n_off_grid == 1
    assert dict(summary.runtime_additions) == {
        "threshold_violation": 0,
        "out_of_bounds": 1,
        "hindsight_violation": 0,
        "hindsight_unbounded": 0,
    }
    assert summary.n_runtime_additions == 1
    ranges = {r.name: (r.minimum, r.maximum) for r in summary.attribute_ranges}
    assert ranges["dx"] == (-4.0, 1.0)
    assert ranges["theta"] == (-170.0, 10.0)
    assert ranges["v_r"] == (0.5, 1.0)
    text = summary.render()
    assert "samples 5: 3 interfering (60.0%)" in text
    assert "out_of_bounds 1" in text
    assert any(line.split() == ["0.5", "0", "3", "1", "33.3%"] for line in text.splitlines())
    assert any(line.split() == ["theta", "deg", "-170", "10"] for line in text.splitlines())


def test_summary_of_an_empty_dataset_renders(tmp_path: Path) -> None:
    dataset = create(tmp_path / "e", SampleBatch.empty(), make_metadata())
    summary = summarize(dataset)
    assert summary.n_samples == 0
    assert np.isnan(summary.interfering_fraction)
    assert "samples 0: 0 interfering (-)" in summary.render()


# --------------------------------------------------------------------------- bad files


def test_missing_path(tmp_path: Path) -> None:
    message = _error(tmp_path / "absent")
    assert message == f"{tmp_path / 'absent'}: dataset not found"


def test_a_file_instead_of_a_folder(tmp_path: Path) -> None:
    (tmp_path / "data.parquet").write_bytes(b"PAR1")
    assert "not a dataset directory" in _error(tmp_path / "data.parquet")


def test_missing_manifest(dataset_path: Path) -> None:
    (dataset_path / "manifest.json").unlink()
    message = _error(dataset_path)
    assert message.startswith(f"{dataset_path / 'manifest.json'}: missing")


def test_manifest_that_is_not_json(dataset_path: Path) -> None:
    (dataset_path / "manifest.json").write_text('{"schema_version": 1, "parts": [')
    assert "manifest.json: not valid JSON" in _error(dataset_path)


def test_missing_part_file(dataset_path: Path) -> None:
    part = next(dataset_path.glob("part-*.parquet"))
    part.unlink()
    assert _error(dataset_path) == f"{part}: part file listed in the manifest is missing"


def test_truncated_parquet(dataset_path: Path) -> None:
    part = next(dataset_path.glob("part-*.parquet"))
    data = part.read_bytes()
    part.write_bytes(data[: len(data) // 3])
    message = _error(dataset_path)
    assert message.startswith(f"{part}: truncated ({len(data) // 3} bytes")
    assert f"the manifest says {len(data)}" in message


def test_corrupted_bytes_fail_the_checksum(dataset_path: Path) -> None:
    part = next(dataset_path.glob("part-*.parquet"))
    data = bytearray(part.read_bytes())
    data[len(data) // 2] ^= 0x01
    part.write_bytes(bytes(data))
    message = _error(dataset_path)
    assert message.startswith(f"{part}: checksum mismatch")
    assert "the file is corrupt" in message


def test_a_part_that_is_not_parquet_even_with_a_matching_checksum(dataset_path: Path) -> None:
    manifest = read_manifest(dataset_path)
    part = dataset_path / manifest["parts"][0]["file"]
    garbage = b"this is not parquet at all" * 10
    part.write_bytes(garbage)
    import hashlib

    manifest["parts"][0].update(bytes=len(garbage), sha256=hashlib.sha256(garbage).hexdigest())
    write_manifest(dataset_path, manifest)
    assert _error(dataset_path).startswith(f"{part}: not a readable Parquet file")


def test_wrong_schema_version(dataset_path: Path) -> None:
    manifest = read_manifest(dataset_path)
    manifest["schema_version"] = 2
    write_manifest(dataset_path, manifest)
    assert _error(dataset_path) == (
        f"{dataset_path / 'manifest.json'}: schema version 2, but this interpnav reads version 1"
    )


def test_missing_schema_version(dataset_path: Path) -> None:
    manifest = read_manifest(dataset_path)
    del manifest["schema_version"]
    write_manifest(dataset_path, manifest)
    assert "key 'schema_version' is missing" in _error(dataset_path)


@pytest.mark.parametrize("key", ["delta_th_m", "lanes_m", "generator_seed", "created_utc"])
def test_missing_metadata_key(dataset_path: Path, key: str) -> None:
    manifest = read_manifest(dataset_path)
    del manifest["metadata"][key]
    write_manifest(dataset_path, manifest)
    assert _error(dataset_path) == (
        f"{dataset_path / 'manifest.json'}: metadata key {key!r} is missing"
    )


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("generator_seed", "seven", "metadata key 'generator_seed' must be int, got str"),
        ("delta_th_m", True, "metadata key 'delta_th_m' must be float or int, got bool"),
        ("lanes_m", [0.0, "one"], "metadata key 'lanes_m' must be a list of numbers"),
        ("velocities_mps", [], "the velocity set is empty"),
        ("attribute_names", ["a"] * 8, "metadata attribute_names"),
    ],
)
def test_metadata_of_the_wrong_type(
    dataset_path: Path, key: str, value: object, message: str
) -> None:
    manifest = read_manifest(dataset_path)
    manifest["metadata"][key] = value
    write_manifest(dataset_path, manifest)
    assert message in _error(dataset_path)


def test_unknown_metadata_key(dataset_path: Path) -> None:
    manifest = read_manifest(dataset_path)
    manifest["metadata"]["colour"] = "blue"
    write_manifest(dataset_path, manifest)
    assert "unknown metadata key 'colour'" in _error(dataset_path)


def test_delta_th_disagreeing_with_the_run(dataset_path: Path) -> None:
    assert _error(dataset_path, expect_delta_th_m=1.0) == (
        f"{dataset_path / 'manifest.json'}: dataset delta_th_m is 1.5 m but the run expects 1.0 m"
    )


def test_lane_set_disagreeing_with_the_run(dataset_path: Path) -> None:
    other = TrainingGrid(velocities=GRID.velocities, lanes=(-2.0, 0.0, 2.0))
    message = _error(dataset_path, expect_grid=other)
    assert "dataset lane set [-1.0, 0.0, 1.0] m differs from the expected [-2.0, 0.0, 2.0] m" in (
        message
    )


def test_velocity_set_disagreeing_with_the_run(dataset_path: Path) -> None:
    other = TrainingGrid(velocities=(0.2, 0.6), lanes=GRID.lanes)
    assert "dataset velocity set [0.2, 0.6, 1.0] m/s differs" in _error(
        dataset_path, expect_grid=other
    )


def test_wrong_column_dtype(dataset_path: Path) -> None:
    table = part_table(dataset_path)
    index = table.schema.get_field_index("run_id")
    table = table.set_column(index, "run_id", table.column("run_id").cast(pa.float64()))
    part = replace_part(dataset_path, table)
    assert _error(dataset_path) == f"{part}: column 'run_id' has type double, expected int64"


def test_missing_column(dataset_path: Path) -> None:
    table = part_table(dataset_path).drop_columns(["human_id"])
    part = replace_part(dataset_path, table)
    assert _error(dataset_path).startswith(f"{part}: wrong columns (missing ['human_id'])")


def test_null_values(dataset_path: Path) -> None:
    table = part_table(dataset_path)
    index = table.schema.get_field_index("time")
    values = table.column("time").to_pylist()
    values[5] = None
    table = table.set_column(index, "time", pa.array(values, type=pa.float64()))
    part = replace_part(dataset_path, table)
    assert _error(dataset_path) == f"{part}: column 'time' has 1 null values"


def test_nan_stored_in_a_part(dataset_path: Path) -> None:
    table = part_table(dataset_path)
    index = table.schema.get_field_index("v_h")
    values = table.column("v_h").to_numpy().copy()
    values[12] = np.nan
    table = table.set_column(index, "v_h", pa.array(values))
    part = replace_part(dataset_path, table)
    assert _error(dataset_path) == f"{part}: sample 12 has a non-finite v_h (nan)"


def test_unknown_source_stored_in_a_part(dataset_path: Path) -> None:
    table = part_table(dataset_path)
    index = table.schema.get_field_index("source")
    values = table.column("source").to_pylist()
    values[8] = "made_up"
    table = table.set_column(index, "source", pa.array(values, type=pa.string()))
    part = replace_part(dataset_path, table)
    assert _error(dataset_path).startswith(f"{part}: sample 8 has unknown source 'made_up'")


def test_lane_inconsistent_with_the_lane_set(dataset_path: Path) -> None:
    table = part_table(dataset_path)
    index = table.schema.get_field_index("lane")
    values = table.column("lane").to_numpy().copy()
    values[40] = 3.0
    table = table.set_column(index, "lane", pa.array(values))
    part = replace_part(dataset_path, table)
    assert _error(dataset_path) == (
        f"{part}: sample 40 has lane 3.0 m, not in the lane set [-1.0, 0.0, 1.0] m"
    )


def test_row_count_disagreeing_with_the_manifest(dataset_path: Path) -> None:
    manifest = read_manifest(dataset_path)
    manifest["parts"][0]["rows"] = 301
    write_manifest(dataset_path, manifest)
    part = dataset_path / manifest["parts"][0]["file"]
    assert _error(dataset_path) == f"{part}: holds 300 rows but the manifest says 301"


def test_part_names_cannot_escape_the_folder(dataset_path: Path) -> None:
    manifest = read_manifest(dataset_path)
    manifest["parts"][0]["file"] = "../part-00000-x.parquet"
    write_manifest(dataset_path, manifest)
    assert "part 0 has a bad file name '../part-00000-x.parquet'" in _error(dataset_path)


def test_loading_a_bad_dataset_modifies_nothing(dataset_path: Path) -> None:
    manifest = read_manifest(dataset_path)
    manifest["schema_version"] = 99
    (dataset_path / "manifest.json").write_text(json.dumps(manifest))
    before = snapshot(dataset_path)
    _error(dataset_path)
    assert snapshot(dataset_path) == before


@settings(max_examples=15, deadline=None)
@given(
    sizes=st.lists(st.integers(min_value=0, max_value=40), min_size=1, max_size=4),
    seed=st.integers(min_value=0, max_value=2**31),
)
def test_any_sequence_of_appends_loads_as_their_concatenation(sizes: list[int], seed: int) -> None:
    reasons = ("threshold_violation", "out_of_bounds")
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "data"
        batches = [make_samples(sizes[0], seed)]
        create(path, batches[0], make_metadata())
        for i, n in enumerate(sizes[1:]):
            batches.append(make_samples(n, seed + i + 1, reasons[i % 2]))
            append(path, batches[-1])
        loaded = load(path, expect_delta_th_m=DELTA_TH_M, expect_grid=GRID)
        assert_same_samples(loaded.samples, SampleBatch.concatenate(batches))
        summary = summarize(loaded)
        assert summary.n_runtime_additions == sum(sizes[1:])
        assert sum(c.n_samples for c in summary.per_command) == sizes[0] + sum(sizes[1:])
