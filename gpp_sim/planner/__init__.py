"""Global planners: the paper's Bidirectional A* / quadratic potential planner and baselines.

    planner = make_planner("gpp", **overrides)      # overrides: PlannerParams fields
    plan = planner.plan(costmap, start=(x, y, yaw), goal=(x, y, yaw))

Registered names (``PLANNERS``): ``gpp``, ``astar-pf``, ``relaxed-astar``,
``navfn`` (ROS navfn as navfn_ros runs it), ``global-planner`` (ROS global_planner
defaults), ``wavefront``. Parts (each usable alone): :mod:`.costs` (cost
mapping), :mod:`.potential` (calculators), :mod:`.expanders` (search kernels),
:mod:`.traceback` (gradient / grid path), :mod:`.orientation` (filter).
"""

from __future__ import annotations

from typing import Any

from ..errors import ConfigError
from .params import PlannerParams
from .plan import Plan, path_length, min_clearance, lethal_distance, traversal_cost_of_path
from .planners import (AstarPFPlanner, GlobalPlannerPlanner, GppPlanner, NavfnPlanner, Planner,
                       RelaxedAstarPlanner, WavefrontPlanner)

PLANNERS: dict[str, type[Planner]] = {
    "gpp": GppPlanner,
    "astar-pf": AstarPFPlanner,
    "relaxed-astar": RelaxedAstarPlanner,
    "navfn": NavfnPlanner,
    "global-planner": GlobalPlannerPlanner,
    "wavefront": WavefrontPlanner,
}


def make_planner(name: str, params: PlannerParams | None = None, **overrides: Any) -> Planner:
    """A new planner instance by registry name; ``overrides`` replace PlannerParams fields."""
    try:
        cls = PLANNERS[name]
    except KeyError:
        raise ConfigError(f"unknown planner {name!r}; choose one of {', '.join(PLANNERS)}") from None
    try:
        return cls(params, **overrides)
    except TypeError as exc:
        raise ConfigError(f"planner {name}: {exc}") from None


__all__ = ["PLANNERS", "make_planner", "Plan", "PlannerParams", "Planner", "path_length", "min_clearance",
           "lethal_distance", "traversal_cost_of_path", "GppPlanner", "NavfnPlanner", "GlobalPlannerPlanner", "AstarPFPlanner",
           "RelaxedAstarPlanner", "WavefrontPlanner"]
