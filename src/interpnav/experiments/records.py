"""The run directory's records, kept here for the imports that name this module.

They live in :mod:`interpnav.io.run_dir`, the one reader and writer of a run directory.
"""

from interpnav.io.run_dir import (
    DECISIONS_FILE,
    HUMANS_FILE,
    METRICS_FILE,
    SCENARIO_FILE,
    TRAJECTORY_FILE,
    PlannerTrace,
    RunMetrics,
    RunRecord,
    RunRecordError,
    leaf_tree_dict,
    read_run,
    tree_to_dict,
    write_run,
)

__all__ = [
    "DECISIONS_FILE",
    "HUMANS_FILE",
    "METRICS_FILE",
    "SCENARIO_FILE",
    "TRAJECTORY_FILE",
    "PlannerTrace",
    "RunMetrics",
    "RunRecord",
    "RunRecordError",
    "leaf_tree_dict",
    "read_run",
    "tree_to_dict",
    "write_run",
]
