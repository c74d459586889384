"""Persistence: the crash-safe dataset store and its cache.

See :mod:`interpnav.io.dataset` for the on-disk layout and the crash-safety design.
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
from interpnav.io.summary import AttributeRange, CommandBalance, DatasetSummary, summarize

__all__ = [
    "SCHEMA_VERSION",
    "AttributeRange",
    "CommandBalance",
    "Dataset",
    "DatasetError",
    "DatasetMetadata",
    "DatasetSummary",
    "append",
    "create",
    "default_cache_dir",
    "load",
    "load_or_create",
    "read_metadata",
    "summarize",
]
