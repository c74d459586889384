"""The built-in default data: the default trajectory library, generated once and cached."""

from __future__ import annotations

import os
from collections.abc import Callable

from interpnav.config import LibraryConfig
from interpnav.experiments.library import build_dataset
from interpnav.io import Dataset, default_dataset_path, load_or_create

__all__ = ["DEFAULT_SEED", "default_dataset"]

#: Seed of the default library.
DEFAULT_SEED = 0


def default_dataset(
    *,
    on_rebuild: Callable[[str], None] | None = None,
    progress: bool | None = None,
) -> Dataset:
    """The default dataset: loaded from the cache, or generated into it when missing or corrupt.

    Parameters
    ----------
    on_rebuild : callable, optional
        Told in one line why the cache is being (re)built.
    progress : bool or None
        Progress bar while generating; ``None``: only on a terminal.

    Returns
    -------
    Dataset
        The default library (``$INTERPNAV_CACHE`` or the platform cache directory).
    """
    config = LibraryConfig()
    jobs = max(1, min(2, os.cpu_count() or 1))
    return load_or_create(
        default_dataset_path(),
        lambda: build_dataset(config, seed=DEFAULT_SEED, jobs=jobs, progress=progress),
        expect_delta_th_m=config.world.delta_th_m,
        expect_grid=config.dataset.grid,
        on_rebuild=on_rebuild,
    )
