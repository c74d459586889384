"""The interpretable interference monitor (paper Sec. IV-B to IV-F).

Pure: numpy, scipy, scikit-learn and numba, plus :mod:`interpnav.types` and
:mod:`interpnav.config`. numba is used for speed only: the local trees and the neighbourhood
index run compiled kernels that give the same answers, bit for bit, as the plain
numpy/scipy/scikit-learn code (:class:`~interpnav.monitor.reference.ReferenceMonitor`); one
switch, :mod:`interpnav.monitor.compiled`, turns them on or off (``docs/architecture.md``,
"The compiled path"). :class:`InterferenceMonitor` predicts, explains and corrects
interference with local decision trees; the value types it returns serialize to JSON and
render as the paper prints them.
"""

from interpnav.monitor.attributes import (
    attributes_batch,
    compute_attributes,
    nearest_lane,
    wrap_degrees,
)
from interpnav.monitor.correction import (
    CandidateLeaf,
    LeafStats,
    command_change,
    grid_target,
    rank_candidates,
    score_leaf,
)
from interpnav.monitor.monitor import (
    TARGET_LOCAL_SIZE,
    Correction,
    Decision,
    InterferenceMonitor,
    MonitorError,
    Prediction,
    WhatIfOption,
)
from interpnav.monitor.neighbourhood import AttributeScaler, BufferedIndex
from interpnav.monitor.rules import Condition, Rule
from interpnav.monitor.store import SampleStore
from interpnav.monitor.validation import in_convex_hull, outside_bounds

__all__ = [
    "TARGET_LOCAL_SIZE",
    "AttributeScaler",
    "BufferedIndex",
    "CandidateLeaf",
    "Condition",
    "Correction",
    "Decision",
    "InterferenceMonitor",
    "LeafStats",
    "MonitorError",
    "Prediction",
    "Rule",
    "SampleStore",
    "WhatIfOption",
    "attributes_batch",
    "command_change",
    "compute_attributes",
    "grid_target",
    "in_convex_hull",
    "nearest_lane",
    "outside_bounds",
    "rank_candidates",
    "score_leaf",
    "wrap_degrees",
]
