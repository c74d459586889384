"""A run that learns on disk and is killed mid-run leaves a loadable dataset.

The run is a real ``interpnav run --learn`` subprocess. The dataset store's fault-injection
hook (``INTERPNAV_FAULT_INJECT``) makes the process SIGKILL itself in the middle of its first
append (half a part file written) or just after the new manifest is in place; a third run is
killed from outside as soon as its first append is visible. Each time the dataset loads: with
the old samples, or the old ones plus whole appended batches.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from _closed_loop import small_library_path

from interpnav.io import load

# A person walking straight at the robot: the paper's planner `dt` lets them come within
# delta_th with this little data, so the run appends (a violation is appended at once). (The
# default `dt-rh` backs away from them at 1.2 m/s and needs to learn nothing.)
HEAD_ON = """
[scenario]
robot_start = [0.0, 0.0]
robot_goal = [14.0, 0.0]
robot_initial_speed_mps = 0.6
learning = "disk"
time_limit_factor = 2.0

[[people]]
start = [7.0, 0.0]
goal = [-6.0, 0.0]
speed_mps = 1.2

[[people]]
start = [16.0, 0.2]
goal = [-6.0, 0.2]
speed_mps = 1.2
start_time_s = 6.0
"""


def _command(scene: Path, dataset: Path, out: Path) -> list[str]:
    return [
        sys.executable,
        "-m",
        "interpnav.cli",
        "run",
        str(scene),
        "--dataset",
        str(dataset),
        "--learn",
        "--planner",
        "dt",
        "--out",
        str(out),
        "--no-figures",
    ]


@pytest.fixture()
def setup(tmp_path: Path) -> tuple[Path, Path, int]:
    dataset = tmp_path / "library"
    shutil.copytree(small_library_path(), dataset)
    scene = tmp_path / "head-on.toml"
    scene.write_text(HEAD_ON)
    return scene, dataset, len(load(dataset))


@pytest.mark.parametrize(("point", "grows"), [("mid_part_write", False), ("after_replace", True)])
def test_killed_in_an_append(setup: tuple[Path, Path, int], point: str, grows: bool) -> None:
    scene, dataset, before = setup
    env = {**os.environ, "INTERPNAV_FAULT_INJECT": f"append:{point}"}
    result = subprocess.run(
        _command(scene, dataset, scene.parent / "run"), env=env, capture_output=True, timeout=300
    )
    assert result.returncode == -signal.SIGKILL, result.stderr.decode()[-2000:]
    after = load(dataset)
    if grows:
        assert len(after) > before
    else:
        assert len(after) == before


def test_killed_from_outside_after_its_first_append(setup: tuple[Path, Path, int]) -> None:
    scene, dataset, before = setup
    manifest = dataset / "manifest.json"
    original = manifest.read_bytes()
    process = subprocess.Popen(
        _command(scene, dataset, scene.parent / "run"),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + 300
    try:
        while manifest.read_bytes() == original and process.poll() is None:
            assert time.monotonic() < deadline
            time.sleep(0.01)
    finally:
        process.kill()
        process.wait()
    after = load(dataset)
    assert len(after) > before
