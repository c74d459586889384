"""Planners: the one :class:`Planner` protocol, the monitored planner and the baselines."""

from interpnav.planners.base import Mode, Planner, PlannerOutput
from interpnav.planners.monitored import MonitoredPlanner
from interpnav.planners.straight import StraightPlanner
from interpnav.planners.validation import OnlineValidator

__all__ = [
    "Mode",
    "MonitoredPlanner",
    "OnlineValidator",
    "Planner",
    "PlannerOutput",
    "StraightPlanner",
]
