"""Planner parameters with ROS ``global_planner`` / Nav2 names (frozen, loadable from YAML)."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, Mapping

from ..param_reader import read_dataclass
from ..errors import ConfigError

HEURISTICS = ("euclidean", "manhattan", "none", "coarse")
ORIENTATION_MODES = ("none", "forward", "interpolate", "forward_then_interpolate",
                     "backward", "leftward", "rightward")
#: ROS global_planner's integer codes for ``orientation_mode``.
ORIENTATION_CODES = {i: name for i, name in enumerate(ORIENTATION_MODES)}
STOP_RULES = ("proof",)
SEARCHES = ("astar", "pruned")


@dataclass(frozen=True)
class PlannerParams:
    """Options shared by every planner in the registry.

    Cost mapping and potential follow ROS global_planner: a cost map value
    ``c < lethal_cost`` costs ``neutral_cost + cost_factor * c`` (capped at
    ``lethal_cost - 1``); unknown (255) costs ``lethal_cost - 1`` when
    ``allow_unknown``; anything else is never entered.

    ``search`` (gpp only): ``pruned`` (default) is the exact search (Dijkstra order,
    label-correcting) pruned where the potential plus ``heuristic``'s lower bound of the
    rest exceeds a bound on the route's cost (so gpp's path is the exact potential's,
    issue 23); ``astar`` is the paper's Bidirectional A* with the heuristic in the keys
    (approximate potentials). ``heuristic`` / ``heuristic_weight`` set the A* key ``P + weight *
    neutral_cost * distance`` (cells; ``manhattan`` is the paper's choice, A* only), or for
    ``coarse`` (gpp only; the default) ``P + weight * estimate``, the estimate being the
    potential solved first on a grid of 8 x 8-cell blocks (:mod:`.lower_bound`: it knows the
    walls, so inflated aisles cost it little); ``pruned`` uses the same estimates as lower
    bounds (the weight does not apply). Planners that take no heuristic ignore both; astar-pf
    has its own default (manhattan).
    ``stop_rule`` and ``stop_tolerance`` set when the bidirectional search
    stops (see ``expanders.bidirectional_search``). Searches in Dijkstra
    order (``heuristic: none``, navfn) re-expand cells whose potential dropped
    (exact); ``reopen`` asks for that under A* order too (it cascades: slow).
    """

    neutral_cost: float = 50.0
    cost_factor: float = 3.0
    lethal_cost: int = 253
    allow_unknown: bool = True
    use_quadratic: bool = True
    use_grid_path: bool = False
    heuristic: str = "coarse"
    heuristic_weight: float = 1.0
    stop_rule: str = "proof"
    stop_tolerance: float = 0.0
    reopen: bool = False
    search: str = "pruned"
    orientation_mode: str | int = "interpolate"   # a name, or ROS global_planner's integer code
    orientation_window_size: int = 1
    path_step: float = 0.5
    # navfn: navfn_ros's calcPath(nx * 4) step limit (long plans truncated, as ROS ships it)
    navfn_step_limit: bool = True
    # navfn as Nav2's NavfnPlanner: max_cycles_factor x the larger map side path extraction
    # cycles, and a descent that runs out of them is no path (None: navfn_ros, above)
    max_cycles_factor: int | None = None
    # Player wavefront driver
    dist_penalty: float = 1.0
    max_radius: float | None = None

    def __post_init__(self) -> None:
        if not (math.isfinite(self.neutral_cost) and 1.0 <= self.neutral_cost <= 252.0):
            raise ConfigError(f"neutral_cost must be in 1..252, got {self.neutral_cost!r}")
        if not (math.isfinite(self.cost_factor) and self.cost_factor >= 0):
            raise ConfigError(f"cost_factor must be finite and >= 0, got {self.cost_factor!r}")
        if not 1 <= int(self.lethal_cost) <= 255:
            raise ConfigError(f"lethal_cost must be in 1..255, got {self.lethal_cost!r}")
        mode = self.orientation_mode
        if isinstance(mode, int) and not isinstance(mode, bool):
            if mode not in ORIENTATION_CODES:
                raise ConfigError(f"orientation_mode code must be 0..6, got {mode!r}")
            object.__setattr__(self, "orientation_mode", ORIENTATION_CODES[mode])
        elif mode not in ORIENTATION_MODES:
            raise ConfigError(f"orientation_mode must be one of {', '.join(ORIENTATION_MODES)}, got {mode!r}")
        if int(self.orientation_window_size) < 1:
            raise ConfigError(f"orientation_window_size must be >= 1, got {self.orientation_window_size!r}")
        if self.heuristic not in HEURISTICS:
            raise ConfigError(f"heuristic must be one of {', '.join(HEURISTICS)}, got {self.heuristic!r}")
        if not (math.isfinite(self.heuristic_weight) and 0 <= self.heuristic_weight <= 2):
            raise ConfigError(f"heuristic_weight must be in 0..2, got {self.heuristic_weight!r}")
        if self.search not in SEARCHES:
            raise ConfigError(f"search must be one of {', '.join(SEARCHES)}, got {self.search!r}")
        if self.stop_rule not in STOP_RULES:
            raise ConfigError(f"stop_rule must be one of {', '.join(STOP_RULES)}, got {self.stop_rule!r}")
        if not (math.isfinite(self.stop_tolerance) and 0 <= self.stop_tolerance <= 100):
            raise ConfigError(f"stop_tolerance must be in [0, 100], got {self.stop_tolerance!r}")
        if not (math.isfinite(self.path_step) and 0.05 <= self.path_step <= 1.0):
            raise ConfigError(f"path_step must be in 0.05..1 cell, got {self.path_step!r}")
        if not (math.isfinite(self.dist_penalty) and self.dist_penalty >= 0):
            raise ConfigError(f"dist_penalty must be finite and >= 0, got {self.dist_penalty!r}")
        if self.max_radius is not None and not (math.isfinite(self.max_radius) and self.max_radius >= 0):
            raise ConfigError(f"max_radius must be finite and >= 0 m, got {self.max_radius!r}")
        f = self.max_cycles_factor
        if f is not None and (isinstance(f, bool) or not isinstance(f, int) or f < 1):
            raise ConfigError(f"max_cycles_factor must be an integer >= 1 (cycles = factor x the larger map "
                              f"side), got {f!r}")
        object.__setattr__(self, "lethal_cost", int(self.lethal_cost))
        object.__setattr__(self, "orientation_window_size", int(self.orientation_window_size))

    def replace(self, **changes: Any) -> "PlannerParams":
        return replace(self, **changes)

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any], *, source: str = "parameters") -> "PlannerParams":
        """Build from a flat dict (e.g. YAML), ignoring keys of other components (types and ranges checked)."""
        return read_dataclass(cls, values, source=source)
