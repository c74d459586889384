"""The global-tree ablation as a planner: the ``dt`` planner deciding with one tree.

The ghost, the pure pursuit and the fail-safe are the monitored planner's; only the decision
source differs: one tree fitted on the whole dataset
(:class:`~interpnav.monitor.global_tree.GlobalTreeMonitor`) instead of local trees, so the
benchmark measures locality and nothing else.
"""

from __future__ import annotations

from interpnav.config import PlannerConfig
from interpnav.monitor.global_tree import GlobalTreeMonitor
from interpnav.planners.monitored import MonitoredPlanner
from interpnav.planners.pursuit import RobotModelName
from interpnav.types import InterpnavError, SampleBatch

__all__ = ["GlobalTreePlanner"]


class GlobalTreePlanner(MonitoredPlanner):
    """The monitored planner with one global tree as its decision source (``global-tree``).

    Parameters
    ----------
    monitor : GlobalTreeMonitor
        Fitted; shared safely between episodes, since it neither learns nor draws.
    planner_config : PlannerConfig
        Nominal speed, decision cadence, look-ahead, tracking tolerance.
    delta_th_m : float
        Interference threshold, m (the fail-safe's avoidance range).
    sensing_range_m : float
        People this close are considered, m.
    robot_model : {"unicycle", "omni"}
        The kinematic model the commands are made for.
    """

    name = "global-tree"

    def __init__(
        self,
        monitor: GlobalTreeMonitor,
        *,
        planner_config: PlannerConfig = PlannerConfig(),
        delta_th_m: float = 1.5,
        sensing_range_m: float = 5.0,
        robot_model: RobotModelName = "unicycle",
    ) -> None:
        if not hasattr(monitor, "tree_"):
            raise InterpnavError("the global-tree planner needs a fitted GlobalTreeMonitor")
        super().__init__(
            SampleBatch.empty(),
            monitor.grid_,
            planner_config=planner_config,
            delta_th_m=delta_th_m,
            sensing_range_m=sensing_range_m,
            robot_model=robot_model,
            decision_source=monitor,
        )
