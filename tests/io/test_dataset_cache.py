"""The dataset cache: where it lives, built once, rebuilt when corrupt or mismatched."""

from __future__ import annotations

from pathlib import Path

import platformdirs
import pytest
from _dataset_samples import (
    GRID,
    assert_same_samples,
    make_metadata,
    make_samples,
    read_manifest,
    snapshot,
)

from interpnav.io import (
    DatasetError,
    DatasetMetadata,
    default_cache_dir,
    load,
    load_or_create,
)
from interpnav.types import SampleBatch, TrainingGrid


class CountingBuild:
    """A stand-in generator that counts its calls."""

    def __init__(self, seed: int = 4, delta_th_m: float = 1.5) -> None:
        self.calls = 0
        self.seed = seed
        self.delta_th_m = delta_th_m

    def __call__(self) -> tuple[SampleBatch, DatasetMetadata]:
        self.calls += 1
        return make_samples(120, seed=self.seed), make_metadata(delta_th_m=self.delta_th_m)


def test_cache_dir_comes_from_the_environment_or_the_platform(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("INTERPNAV_CACHE", str(tmp_path / "cache"))
    assert default_cache_dir() == tmp_path / "cache"
    monkeypatch.delenv("INTERPNAV_CACHE")
    assert default_cache_dir() == Path(platformdirs.user_cache_dir("interpnav"))


def test_built_once_then_reused(tmp_path: Path) -> None:
    build = CountingBuild()
    path = tmp_path / "cache" / "default"
    first = load_or_create(path, build, expect_delta_th_m=1.5, expect_grid=GRID)
    second = load_or_create(path, build, expect_delta_th_m=1.5, expect_grid=GRID)
    assert build.calls == 1
    assert_same_samples(second.samples, first.samples)
    assert_same_samples(second.samples, make_samples(120, seed=4))


@pytest.mark.parametrize(
    ("spoil", "reason"),
    [
        (lambda p: _flip_a_byte(next(p.glob("part-*.parquet"))), "checksum mismatch"),
        (lambda p: (p / "manifest.json").write_text("garbage"), "not valid JSON"),
        (lambda p: (p / "manifest.json").unlink(), "manifest.json: missing"),
        (lambda p: next(p.glob("part-*.parquet")).write_bytes(b"PAR1"), "truncated"),
    ],
)
def test_a_corrupt_cache_is_detected_and_rebuilt(
    tmp_path: Path, spoil: object, reason: str
) -> None:
    path = tmp_path / "cache"
    load_or_create(path, CountingBuild(seed=4))
    spoil(path)  # type: ignore[operator]
    with pytest.raises(DatasetError):
        load(path)
    build = CountingBuild(seed=5)
    told: list[str] = []
    rebuilt = load_or_create(path, build, on_rebuild=told.append)
    assert build.calls == 1
    assert len(told) == 1 and reason in told[0]
    assert_same_samples(rebuilt.samples, make_samples(120, seed=5))
    assert_same_samples(load(path).samples, make_samples(120, seed=5))
    assert len(read_manifest(path)["parts"]) == 1


def _flip_a_byte(part: Path) -> None:
    data = bytearray(part.read_bytes())
    data[len(data) // 2] ^= 0x10
    part.write_bytes(bytes(data))


def test_a_cache_made_for_another_threshold_or_grid_is_rebuilt(tmp_path: Path) -> None:
    path = tmp_path / "cache"
    load_or_create(path, CountingBuild(delta_th_m=1.5))
    build = CountingBuild(delta_th_m=1.0)
    told: list[str] = []
    dataset = load_or_create(path, build, expect_delta_th_m=1.0, on_rebuild=told.append)
    assert build.calls == 1
    assert dataset.metadata.delta_th_m == 1.0
    assert "delta_th_m is 1.5 m but the run expects 1.0 m" in told[0]
    assert load(path, expect_delta_th_m=1.0).metadata.delta_th_m == 1.0


def test_a_build_that_disagrees_with_the_run_is_refused_and_keeps_the_cache(
    tmp_path: Path,
) -> None:
    path = tmp_path / "cache"
    load_or_create(path, CountingBuild())
    before = snapshot(path)
    other_grid = TrainingGrid(velocities=(0.5,), lanes=(0.0,))
    with pytest.raises(DatasetError, match=r"dataset built for .*lane set"):
        load_or_create(path, CountingBuild(), expect_grid=other_grid)
    assert snapshot(path) == before


def test_a_folder_that_is_not_a_dataset_is_never_deleted(tmp_path: Path) -> None:
    path = tmp_path / "cache"
    path.mkdir()
    (path / "notes.txt").write_text("keep me")
    with pytest.raises(DatasetError, match=r"notes\.txt"):
        load_or_create(path, CountingBuild())
    assert (path / "notes.txt").read_text() == "keep me"
