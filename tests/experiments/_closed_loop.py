"""Training libraries for the closed-loop tests, built once per test process.

``built_in_cache()`` generates the two built-in libraries the scenarios use -- the default one
(``delta_th`` 1.5 m) and the lab one (1.0 m) -- exactly as ``interpnav run`` would, into a
temporary cache directory laid out like ``$INTERPNAV_CACHE``, so that the must-show checks run
on a clean checkout on the real data. ``small_library()`` is a small library for the checks
that do not need the real data.
"""

from __future__ import annotations

import functools
import os
import tempfile
from pathlib import Path

from interpnav.config import DatasetConfig, LibraryConfig, WorldConfig, replace
from interpnav.experiments.library import build_dataset
from interpnav.io import SCHEMA_VERSION, Dataset, create, load

JOBS = max(1, min(2, os.cpu_count() or 1))


@functools.cache
def built_in_cache() -> Path:
    """A cache directory holding the built-in libraries for delta_th 1.5 m and 1.0 m."""
    root = Path(tempfile.mkdtemp(prefix="interpnav-cache-"))
    for delta_th_m, name in ((1.5, "default"), (1.0, "default-dth1.0")):
        config = LibraryConfig(world=replace(WorldConfig(), delta_th_m=delta_th_m))
        samples, metadata = build_dataset(config, seed=0, jobs=JOBS, progress=False)
        create(root / "datasets" / f"{name}-v{SCHEMA_VERSION}", samples, metadata)
    return root


def built_in_dataset(delta_th_m: float) -> Dataset:
    """The built-in library for ``delta_th_m`` (1.5 or 1.0 m)."""
    name = "default" if delta_th_m == 1.5 else "default-dth1.0"
    return load(built_in_cache() / "datasets" / f"{name}-v{SCHEMA_VERSION}")


@functools.cache
def small_library_path() -> Path:
    """A small library (two encounters per grid command, delta_th 1.5 m)."""
    config = LibraryConfig(dataset=DatasetConfig(runs_per_command=2, encounter_duration_s=12.0))
    samples, metadata = build_dataset(config, seed=0, jobs=1, progress=False)
    path = Path(tempfile.mkdtemp(prefix="interpnav-small-")) / "small-library"
    create(path, samples, metadata)
    return path
