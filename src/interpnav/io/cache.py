"""The cache of the default dataset: generated once, reused, regenerated when corrupt."""

from __future__ import annotations

import contextlib
import fcntl
import os
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Final

import platformdirs

from interpnav.io.dataset import (
    Dataset,
    DatasetError,
    DatasetMetadata,
    check_expectations,
    create,
    load,
)
from interpnav.types import SampleBatch, TrainingGrid

#: Environment variable that overrides the cache directory.
CACHE_ENV: Final[str] = "INTERPNAV_CACHE"


def default_cache_dir() -> Path:
    """The cache directory: ``$INTERPNAV_CACHE`` if set and not empty, else the platform's.

    Returns
    -------
    Path
        For example ``~/.cache/interpnav`` on Linux. Not created here.
    """
    override = os.environ.get(CACHE_ENV)
    if override:
        return Path(override).expanduser()
    return Path(platformdirs.user_cache_dir("interpnav"))


@contextlib.contextmanager
def _builder_lock(path: Path) -> Iterator[None]:
    """Exclusive lock beside ``path`` so two processes do not both build the cache."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path.parent / f".{path.name}.lock", "a") as handle:
        fcntl.flock(handle.fileno(), fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle.fileno(), fcntl.LOCK_UN)


def load_or_create(
    path: str | os.PathLike[str],
    build: Callable[[], tuple[SampleBatch, DatasetMetadata]],
    *,
    expect_delta_th_m: float | None = None,
    expect_grid: TrainingGrid | None = None,
    on_rebuild: Callable[[str], None] | None = None,
) -> Dataset:
    """Load the cached dataset at ``path``, building it anew if it is missing or invalid.

    A cache that fails any check of :func:`interpnav.io.dataset.load` (corrupt, truncated,
    another schema version, metadata disagreeing with the expectations) is never used: it
    is replaced by the output of ``build``. Concurrent callers are serialised by a lock file
    beside ``path``, so the data is built once.

    Parameters
    ----------
    path : path-like
        The cached dataset directory (for example :func:`default_dataset_path`).
    build : callable
        Makes the samples and their metadata (the generator); called only when needed.
    expect_delta_th_m : float or None
        The run's interference threshold, m.
    expect_grid : TrainingGrid or None
        The run's velocity and lane sets.
    on_rebuild : callable or None
        Told, in one line, why the cache is being (re)built, before ``build`` runs.

    Returns
    -------
    Dataset
        The loaded or freshly built dataset.

    Raises
    ------
    DatasetError
        ``build`` returned data that disagrees with the expectations, or ``path`` holds
        files that are not a dataset's (they are never deleted).
    """
    target = Path(path)
    with _builder_lock(target):
        try:
            return load(target, expect_delta_th_m=expect_delta_th_m, expect_grid=expect_grid)
        except DatasetError as error:
            reason = str(error)
        if on_rebuild is not None:
            on_rebuild(f"building the dataset cache: {reason}")
        samples, metadata = build()
        check_expectations(
            metadata,
            f"dataset built for {target}",
            expect_delta_th_m=expect_delta_th_m,
            expect_grid=expect_grid,
        )
        return create(target, samples, metadata, overwrite=True)
