"""Crash safety and concurrency of appends, with real processes killed by SIGKILL."""

from __future__ import annotations

import fcntl
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from _dataset_samples import assert_same_samples, make_metadata, make_samples, read_manifest

from interpnav.io import append, create, load
from interpnav.io.dataset import APPEND_FAULT_POINTS
from interpnav.types import SampleBatch

HERE = Path(__file__).resolve().parent

#: Runs one append of ``make_samples(n, seed, "threshold_violation", run_offset)``.
APPEND_SCRIPT = """
import sys
sys.path.insert(0, sys.argv[1])
from _dataset_samples import make_samples
from interpnav.io import append
path, n, seed, run_offset, repeats = sys.argv[2], *map(int, sys.argv[3:7])
for i in range(repeats):
    append(path, make_samples(n, seed + i, "threshold_violation", run_offset))
"""

#: Where a kill leaves the dataset: the old samples, or old + new.
OUTCOME = {
    "after_lock": "old",
    "mid_part_write": "old",
    "after_part_write": "old",
    "after_part_fsync": "old",
    "mid_manifest_tmp": "old",
    "after_manifest_tmp": "old",
    "after_replace": "old+new",
    "after_dir_fsync": "old+new",
}


def _run_append(
    path: Path,
    n: int,
    seed: int,
    *,
    fault: str | None = None,
    run_offset: int = 0,
    repeats: int = 1,
) -> subprocess.Popen[bytes]:
    env = dict(os.environ)
    env.pop("INTERPNAV_FAULT_INJECT", None)
    if fault is not None:
        env["INTERPNAV_FAULT_INJECT"] = f"append:{fault}"
    command = [sys.executable, "-c", APPEND_SCRIPT, str(HERE), str(path), str(n), str(seed)]
    return subprocess.Popen(
        [*command, str(run_offset), str(repeats)],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )


def test_every_fault_point_has_an_expected_outcome() -> None:
    assert set(OUTCOME) == set(APPEND_FAULT_POINTS)


@pytest.mark.parametrize("point", APPEND_FAULT_POINTS)
def test_kill_during_append_leaves_old_or_old_plus_new(tmp_path: Path, point: str) -> None:
    path = tmp_path / "data"
    old = make_samples(200, seed=1)
    create(path, old, make_metadata())
    new = make_samples(50, seed=77, source="threshold_violation")

    process = _run_append(path, 50, 77, fault=point)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == -signal.SIGKILL, stderr.decode()

    loaded = load(path)
    if OUTCOME[point] == "old":
        assert_same_samples(loaded.samples, old)
    else:
        assert_same_samples(loaded.samples, SampleBatch.concatenate([old, new]))

    # The next append works and cleans up whatever the killed one left behind.
    more = make_samples(5, seed=78, source="out_of_bounds")
    after = append(path, more)
    assert len(after) == len(loaded) + 5
    listed = {part["file"] for part in read_manifest(path)["parts"]}
    on_disk = {p.name for p in path.iterdir() if p.name.startswith("part-")}
    assert on_disk == listed
    assert not (path / ".manifest.json.tmp").exists()


def test_kill_after_the_part_is_durable_leaves_an_ignored_orphan(tmp_path: Path) -> None:
    path = tmp_path / "data"
    create(path, make_samples(100, seed=1), make_metadata())
    process = _run_append(path, 30, 5, fault="after_part_fsync")
    process.communicate(timeout=60)
    assert process.returncode == -signal.SIGKILL
    parts = sorted(p.name for p in path.glob("part-*.parquet"))
    assert len(parts) == 2  # the orphan is on disk ...
    assert len(read_manifest(path)["parts"]) == 1  # ... but not listed
    assert len(load(path)) == 100


def test_a_held_lock_makes_an_appender_wait(tmp_path: Path) -> None:
    path = tmp_path / "data"
    create(path, make_samples(100, seed=1), make_metadata())
    with open(path / ".lock", "a") as handle:
        fcntl.flock(handle.fileno(), fcntl.LOCK_EX)
        process = _run_append(path, 10, 9)
        time.sleep(2.0)
        assert process.poll() is None, "the appender did not wait for the lock"
        assert len(load(path)) == 100
        fcntl.flock(handle.fileno(), fcntl.LOCK_UN)
    process.communicate(timeout=60)
    assert process.returncode == 0
    assert len(load(path)) == 110


def test_concurrent_appenders_lose_no_samples(tmp_path: Path) -> None:
    path = tmp_path / "data"
    old = make_samples(100, seed=1)
    create(path, old, make_metadata())
    # Disjoint run ids tell the two writers' samples apart.
    first = _run_append(path, 3, 100, run_offset=1000, repeats=6)
    second = _run_append(path, 3, 200, run_offset=2000, repeats=6)
    for process in (first, second):
        _, stderr = process.communicate(timeout=120)
        assert process.returncode == 0, stderr.decode()
    loaded = load(path).samples
    assert len(loaded) == 100 + 2 * 6 * 3
    assert_same_samples(loaded.subset(slice(0, 100)), old)  # type: ignore[arg-type]
    for offset, seed in ((1000, 100), (2000, 200)):
        mine = loaded.subset((loaded.run_id >= offset) & (loaded.run_id < offset + 1000))
        expected = SampleBatch.concatenate(
            [make_samples(3, seed + i, "threshold_violation", offset) for i in range(6)]
        )
        assert_same_samples(mine, expected)


@pytest.mark.parametrize("delay_s", [0.0, 0.013, 0.037])
def test_kill_at_an_arbitrary_moment_leaves_whole_appends_only(
    tmp_path: Path, delay_s: float
) -> None:
    path = tmp_path / "data"
    old = make_samples(100, seed=1)
    create(path, old, make_metadata())
    batches = [make_samples(20, 300 + i, "threshold_violation") for i in range(400)]
    process = _run_append(path, 20, 300, repeats=len(batches))
    # Kill once the appender is in its stride, at a moment no code chose.
    deadline = time.monotonic() + 60.0
    while len(read_manifest(path)["parts"]) < 3 and time.monotonic() < deadline:
        time.sleep(0.002)
    time.sleep(delay_s)
    process.send_signal(signal.SIGKILL)
    process.communicate(timeout=60)
    assert process.returncode == -signal.SIGKILL, "the appender finished before the kill"
    loaded = load(path).samples
    whole_appends, torn = divmod(len(loaded) - 100, 20)
    assert torn == 0
    assert whole_appends >= 2
    assert_same_samples(loaded, SampleBatch.concatenate([old, *batches[:whole_appends]]))
