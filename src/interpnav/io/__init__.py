"""Persistence: the crash-safe dataset store and its cache, and the run directory.

See :mod:`interpnav.io.dataset` for the dataset's on-disk layout and the crash-safety design,
:mod:`interpnav.io.run_dir` for the run directory (its one reader and writer).
"""

from interpnav.io.cache import default_cache_dir, load_or_create
from interpnav.io.dataset import (
    SCHEMA_VERSION,
    Dataset,
    DatasetError,
    DatasetMetadata,
    append,
    create,
    load,
    read_metadata,
)
from interpnav.io.run_dir import RunRecord, RunRecordError, read_run, write_run
from interpnav.io.summary import AttributeRange, CommandBalance, DatasetSummary, summarize

__all__ = [
    "SCHEMA_VERSION",
    "AttributeRange",
    "CommandBalance",
    "Dataset",
    "DatasetError",
    "DatasetMetadata",
    "DatasetSummary",
    "RunRecord",
    "RunRecordError",
    "append",
    "create",
    "default_cache_dir",
    "load",
    "load_or_create",
    "read_metadata",
    "read_run",
    "summarize",
    "write_run",
]
