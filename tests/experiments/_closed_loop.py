"""Training libraries for the closed-loop tests, built once per test process.

``built_in_cache()`` generates the two built-in libraries the scenarios use -- the default one
(``delta_th`` 1.5 m) and the lab one (1.0 m) -- exactly as ``interpnav run`` would, into a
temporary cache directory laid out like ``$INTERPNAV_CACHE``, so that the must-show checks run
on a clean checkout on the real data. ``small_library()`` is a small library for the checks
that do not need the real data; ``SHORT_CORRIDOR`` the short map scenario the map records'
and figures' tests run.
"""

from __future__ import annotations

import contextlib
import functools
import os
import tempfile
from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path

from interpnav.config import DatasetConfig, LibraryConfig, WorldConfig
from interpnav.io import Dataset, create, load
from interpnav.library.builtin import builtin_library, library_path
from interpnav.library.generator import build_dataset

JOBS = max(1, min(2, os.cpu_count() or 1))

#: A 6 m corridor (wall faces at y = 1.9 and y = -1.4, so the two differ) with one person
#: walking toward the robot, deciding every 5 steps: the map tests' short closed-loop run.
SHORT_CORRIDOR = """
[scenario]
name = "short-corridor"
robot_start = [0.0, 0.0]
robot_goal = [6.0, 0.0]
robot_initial_speed_mps = 0.6
time_limit_factor = 2.0

[planner]
decision_every_steps = 5

[[obstacles]]
polygon = [[-2.0, 1.9], [8.0, 1.9], [8.0, 2.1], [-2.0, 2.1]]

[[obstacles]]
polygon = [[-2.0, -1.6], [8.0, -1.6], [8.0, -1.4], [-2.0, -1.4]]

[[people]]
start = [7.0, 0.4]
goal = [-1.0, 0.4]
speed_mps = 1.0
"""


@contextlib.contextmanager
def _cache_at(root: Path) -> Iterator[None]:
    previous = os.environ.get("INTERPNAV_CACHE")
    os.environ["INTERPNAV_CACHE"] = str(root)
    try:
        yield
    finally:
        if previous is None:
            del os.environ["INTERPNAV_CACHE"]
        else:
            os.environ["INTERPNAV_CACHE"] = previous


@functools.cache
def built_in_cache() -> Path:
    """A cache directory holding the built-in libraries for delta_th 1.5 m and 1.0 m."""
    root = Path(tempfile.mkdtemp(prefix="interpnav-cache-"))
    with _cache_at(root):
        for delta_th_m in (1.5, 1.0):
            builtin_library(delta_th_m)
    return root


def built_in_dataset(delta_th_m: float) -> Dataset:
    """The built-in library for ``delta_th_m`` (1.5 or 1.0 m)."""
    with _cache_at(built_in_cache()):
        return load(library_path(delta_th_m))


@functools.cache
def small_library_path(delta_th_m: float = 1.5) -> Path:
    """A small library (two encounters per grid command, ``delta_th`` 1.5 m or as given)."""
    config = LibraryConfig(
        dataset=DatasetConfig(runs_per_command=2, encounter_duration_s=12.0),
        world=replace(WorldConfig(), delta_th_m=delta_th_m),
    )
    samples, metadata = build_dataset(config, seed=0, jobs=1, progress=False)
    path = Path(tempfile.mkdtemp(prefix="interpnav-small-")) / "small-library"
    create(path, samples, metadata)
    return path
