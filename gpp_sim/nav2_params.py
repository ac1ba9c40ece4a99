"""Parameter files read as Nav2 reads them: one typed, frozen object per component.

A Nav2 file (``nav2_params.yaml``) is read by node and plugin namespace:

* ``global_costmap`` / ``local_costmap`` (``<name>: <name>: ros__parameters``, or one
  level less): the cost map's own keys, then each layer listed in ``plugins`` by its
  ``plugin:`` type (StaticLayer, InflationLayer, ObstacleLayer / VoxelLayer with their
  observation sources);
* ``planner_server``: the first of ``planner_plugins`` (NavfnPlanner -> ``navfn`` with
  ``tolerance``, ``use_astar``, ``allow_unknown``; ``gpp_sim::NAME`` -> a project planner);
* ``controller_server``: ``controller_frequency``, the first of ``controller_plugins``
  (RegulatedPurePursuitController -> Regulated Pure Pursuit), the goal checker named
  by ``goal_checker_plugins`` and the progress checker named by ``progress_checker_plugin``;
* ``gpp_sim`` (optional): this project's own keys (sim, world, collision pool, navigator, planner name).

Nodes with no counterpart here (amcl, map_server, bt_navigator, behavior_server,
smoother, velocity smoother, ...) are skipped whole: the simulation has no such part. A plugin type this
project does not have (DWB, MPPI, Smac) gives a warning naming it and what is used
instead; values beyond the TurtleBot3 Burger's limits are clamped with a warning;
an unknown key gives a warning with its full path and the closest known name.

A *flat* mapping (``inflation_radius: 0.3``) still works: each key goes to every
component that has a parameter of that name. Scenario ``params:`` are flat.

Bad input raises ``ConfigError`` naming the file, the key path and the expected
type: a file that is not a mapping, a plugin block without ``plugin:``, a value of
the wrong type. Everything is read once, at the edge (the CLI), and each part of
the simulator gets only its own object.
"""

from __future__ import annotations

import difflib
import math
import os
import warnings
from dataclasses import dataclass, field, fields, replace
from typing import Any, Iterable, Mapping

import yaml

from .config import ParameterWarning, read_yaml
from .control import RegulatedPurePursuitParams
from .costmap import CostmapParams
from .errors import ConfigError
from .planner.params import PlannerParams
from .robot import BURGER
from .layers import LayeredCostmapParams, ObstacleLayerParams
from .navigator import NavigatorParams as NavigationParams
from .sim import SimParams
from .physics_pool import PoolParams
from .world import WorldParams



# --------------------------------------------------------------------------- component objects


@dataclass(frozen=True)
class LocalCostmapParams:
    """Nav2 local cost map: a rolling window around the robot with its own inflation."""

    width: float = 3.0
    height: float = 3.0
    resolution: float = 0.05
    update_frequency: float = 5.0
    rolling_window: bool = True
    costmap: CostmapParams = CostmapParams()
    obstacle_layer: ObstacleLayerParams = ObstacleLayerParams()

    def __post_init__(self) -> None:
        for name in ("width", "height", "resolution", "update_frequency"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ConfigError(f"{name} must be a number > 0, got {v!r}")


@dataclass(frozen=True)
class PlannerConfig:
    """The planner server's plugin: which project planner and its parameters.

    ``tolerance`` (metres) is NavFn's goal tolerance: when the goal cell cannot be
    reached, the nearest reachable point within it is planned to (``goal_tolerance``).
    ``use_astar`` is kept for the record: see the warning the reader gives.
    """

    name: str = "gpp"
    params: PlannerParams = PlannerParams()
    tolerance: float = 0.0
    use_astar: bool = False
    plugin: str | None = None

    def __post_init__(self) -> None:
        if not (math.isfinite(self.tolerance) and self.tolerance >= 0):
            raise ConfigError(f"tolerance must be a number >= 0 m, got {self.tolerance!r}")


@dataclass(frozen=True)
class ControllerConfig:
    """The controller server's FollowPath plugin."""

    name: str = "regulated_pure_pursuit"
    params: Any = RegulatedPurePursuitParams()        # the controller's params_type (RPP, MPPIParams)
    plugin: str | None = None


@dataclass(frozen=True)
class GoalCheckerParams:
    """nav2_controller::SimpleGoalChecker (project defaults are tighter than Nav2's 0.25 / 0.25)."""

    xy_goal_tolerance: float = SimParams.xy_goal_tolerance
    yaw_goal_tolerance: float = SimParams.yaw_goal_tolerance
    stateful: bool = True


@dataclass(frozen=True)
class ProgressCheckerParams:
    """nav2_controller::SimpleProgressChecker."""

    required_movement_radius: float = SimParams.required_movement_radius
    movement_time_allowance: float = SimParams.movement_time_allowance


@dataclass(frozen=True)
class NavigatorParams:
    """What the navigator does around FollowPath: replan when the robot strays from the plan."""

    replan_distance: float = SimParams.replan_distance
    max_replans: int = SimParams.max_replans


@dataclass(frozen=True)
class SimConfig:
    """Every component's parameters, read once from a file (and scenario overrides).

    ``sim`` is the SimParams the closed loop takes; its planner, controller, checker
    and navigator fields are the ones of the component objects (built so, not copied
    by hand). ``warnings`` are the reader's messages, for the caller to print.
    """

    global_costmap: CostmapParams = CostmapParams()
    local_costmap: LocalCostmapParams = LocalCostmapParams()
    planner: PlannerConfig = PlannerConfig()
    controller: ControllerConfig = ControllerConfig()
    goal_checker: GoalCheckerParams = GoalCheckerParams()
    progress_checker: ProgressCheckerParams = ProgressCheckerParams()
    navigator: NavigatorParams = NavigatorParams()
    sim: SimParams = SimParams()
    world: WorldParams = WorldParams()
    pool: PoolParams = PoolParams()
    warnings: tuple[str, ...] = field(default=(), compare=False)
    explicit: frozenset = field(default=frozenset(), compare=False)   # "component.key" set by the user

    def given(self, component: str, key: str) -> bool:
        """Whether the user set ``key`` of ``component`` (rather than a default applying)."""
        return f"{component}.{key}" in self.explicit

    def closed_loop_planner_params(self) -> PlannerParams:
        """The planner's parameters in a MuJoCo world: where unknown cells are walls there
        (``world.unknown == 'wall'``), the planner does not cross them unless ``allow_unknown``
        was set explicitly."""
        pp = self.planner.params
        if self.world.unknown == "wall" and not self.given("planner", "allow_unknown"):
            pp = replace(pp, allow_unknown=False)
        return pp


# --------------------------------------------------------------------------- key tables

#: component -> parameter names it takes (flat files send a key to each component naming it).
_SIM_NESTED = {"navigator", "obstacle_layer", "global_costmap", "local_costmap", "local_costmap_costs"}
_SIM_OWN = tuple(f.name for f in fields(SimParams)
                 if f.name not in {f2.name for f2 in fields(GoalCheckerParams)}
                 | {f2.name for f2 in fields(ProgressCheckerParams)} | {f2.name for f2 in fields(NavigatorParams)}
                 | {"planner", "controller"} | _SIM_NESTED)
#: bt_navigator / behavior_server / controller_server behaviour (navigator.NavigatorParams)
_NAVIGATION = tuple(f.name for f in fields(NavigationParams))
_RPP_COLLISION = ("use_collision_detection", "max_allowed_time_to_collision_up_to_carrot")
_LOCAL_OWN = ("width", "height", "resolution", "update_frequency", "rolling_window")
_OBSTACLE = tuple(f.name for f in fields(ObstacleLayerParams))
_COSTMAP = tuple(f.name for f in fields(CostmapParams))
_PLANNER = tuple(f.name for f in fields(PlannerParams)) + ("tolerance", "use_astar")
_RPP = tuple(f.name for f in fields(RegulatedPurePursuitParams))
FLAT_KEYS: Mapping[str, tuple[str, ...]] = {
    "global_costmap": _COSTMAP,
    "local_costmap": _COSTMAP + _LOCAL_OWN + _OBSTACLE,
    "planner": _PLANNER + ("planner",),
    "controller": _RPP + ("controller",),
    "goal_checker": tuple(f.name for f in fields(GoalCheckerParams)),
    "progress_checker": tuple(f.name for f in fields(ProgressCheckerParams)),
    "navigator": tuple(f.name for f in fields(NavigatorParams)),
    "navigation": _NAVIGATION,
    "sim": _SIM_OWN,
    "world": tuple(f.name for f in fields(WorldParams)),
    "pool": tuple(f.name for f in fields(PoolParams)),
}

#: Nav2 plumbing with no counterpart in a simulation on a static map: accepted silently.
_ROS_ONLY = frozenset({
    "use_sim_time", "global_frame", "robot_base_frame", "publish_frequency", "always_send_full_costmap",
    "map_subscribe_transient_local", "transform_tolerance", "topic", "data_type", "clearing", "marking",
    "max_obstacle_height", "min_obstacle_height", "raytrace_min_range", "obstacle_min_range",
    "publish_voxel_map", "origin_z", "z_resolution", "z_voxels", "mark_threshold", "unknown_threshold",
    "observation_sources", "expected_planner_frequency", "min_x_velocity_threshold",
    "min_y_velocity_threshold", "min_theta_velocity_threshold", "footprint_padding", "use_interpolation",
    "allow_reversing", "use_final_approach_orientation", "map_topic", "subscribe_to_updates",
    "inf_is_valid", "expected_update_rate", "sensor_frame",
    "trans_stopped_velocity", "rot_stopped_velocity", "required_movement_angle",
    "enabled", "odom_topic", "speed_limit_topic", "costmap_update_timeout",
})
#: Nodes a simulation of one robot on a static map has no use for.
_OTHER_NODES = frozenset({
    "amcl", "map_server", "map_saver", "bt_navigator", "bt_navigator_navigate_through_poses_rclcpp_node",
    "bt_navigator_navigate_to_pose_rclcpp_node", "smoother_server", "behavior_server", "recoveries_server",
    "waypoint_follower", "velocity_smoother", "robot_state_publisher", "lifecycle_manager",
    "collision_monitor", "docking_server", "route_server", "controller_server_rclcpp_node",
    "planner_server_rclcpp_node", "global_costmap_client", "local_costmap_client",
})
_NODES = frozenset({"global_costmap", "local_costmap", "planner_server", "controller_server", "gpp_sim"})

_PLANNER_PLUGINS = {"NavfnPlanner": "navfn"}
_CONTROLLER_PLUGINS = {"RegulatedPurePursuitController": "regulated_pure_pursuit", "MPPIController": "mppi"}


def _plugin_class(plugin: str) -> str:
    """``nav2_navfn_planner/NavfnPlanner`` or ``pkg::Class`` -> ``NavfnPlanner``."""
    return plugin.replace("::", "/").rsplit("/", 1)[-1]


# --------------------------------------------------------------------------- reader


class _Reader:
    """Collects (component, key) -> (value, path) from one or more layers, then builds objects."""

    def __init__(self, source: str):
        self.source = source
        self.values: dict[str, dict[str, tuple[Any, str]]] = {c: {} for c in FLAT_KEYS}
        self.values["_ignore"] = {}       # known keys of layers that have no counterpart here
        self.warnings: list[str] = []

    # ---- messages
    def warn(self, path: str, text: str) -> None:
        self.warnings.append(f"{self.source}: {path}: {text}" if path else f"{self.source}: {text}")

    def unknown(self, path: str, key: str, known: Iterable[str]) -> None:
        close = difflib.get_close_matches(key, sorted(set(known)), n=1, cutoff=0.7)
        hint = f" (did you mean {close[0]}?)" if close else ""
        self.warn(path, f"unknown parameter, ignored{hint}")

    def error(self, path: str, text: str) -> ConfigError:
        return ConfigError(f"{self.source}: {path}: {text}")

    def put(self, component: str, key: str, value: Any, path: str) -> None:
        self.values[component][key] = (value, path)

    # ---- flat
    def read_flat(self, mapping: Mapping[str, Any], prefix: str = "") -> None:
        every = {k for keys in FLAT_KEYS.values() for k in keys}
        for key, value in mapping.items():
            path = f"{prefix}{key}"
            if not isinstance(key, str):
                raise self.error(path, "parameter names must be strings")
            hit = [c for c, keys in FLAT_KEYS.items() if key in keys]
            if not hit:
                if key in _ROS_ONLY:
                    continue
                self.unknown(path, key, every)
                continue
            for component in hit:
                self.put(component, key, value, path)

    # ---- Nav2
    def _params_of(self, node: str, block: Any) -> tuple[Mapping[str, Any], str]:
        """A node's ``ros__parameters`` (``node: node: ros__parameters`` for cost maps)."""
        path = node
        if not isinstance(block, Mapping):
            raise self.error(path, f"expected a mapping (ros__parameters: ...), got {_kind(block)}")
        if set(block) == {node}:                       # global_costmap: global_costmap: ...
            block, path = block[node], f"{path}.{node}"
            if not isinstance(block, Mapping):
                raise self.error(path, f"expected a mapping, got {_kind(block)}")
        if "ros__parameters" in block:
            extra = sorted(set(block) - {"ros__parameters"})
            if extra:
                self.unknown(f"{path}.{extra[0]}", extra[0], ["ros__parameters"])
            block, path = block["ros__parameters"], f"{path}.ros__parameters"
            if not isinstance(block, Mapping):
                raise self.error(path, f"expected a mapping of parameters, got {_kind(block)}")
        return block, path

    def _plugin(self, block: Any, path: str) -> str:
        if not isinstance(block, Mapping):
            raise self.error(path, f"expected a plugin block (a mapping with plugin: TYPE), got {_kind(block)}")
        plugin = block.get("plugin")
        if plugin is None:
            raise self.error(path, "plugin block has no 'plugin:' key; add e.g. plugin: \"nav2_navfn_planner/NavfnPlanner\"")
        if not isinstance(plugin, str):
            raise self.error(f"{path}.plugin", f"expected a string (plugin type), got {_kind(plugin)}")
        return plugin

    def _names(self, value: Any, path: str) -> list[str]:
        if isinstance(value, str):
            return [value]
        if isinstance(value, list) and all(isinstance(v, str) for v in value):
            return list(value)
        raise self.error(path, f"expected a string or a list of strings, got {_kind(value)}")

    def _keys(self, block: Mapping[str, Any], path: str, component: str, known: Iterable[str],
              *, skip: Iterable[str] = (), rename: Mapping[str, str] | None = None) -> None:
        """Put the block's known keys into ``component``; warn on the unknown ones."""
        known = set(known)
        skip = set(skip) | {"plugin"}
        for key, value in block.items():
            kpath = f"{path}.{key}"
            if key in skip:
                continue
            name = (rename or {}).get(key, key)
            if name in known:
                self.put(component, name, value, kpath)
            elif key not in _ROS_ONLY:
                self.unknown(kpath, key, known | _ROS_ONLY)

    def read_nav2(self, doc: Mapping[str, Any]) -> None:
        flat: dict[str, Any] = {}
        for node, block in doc.items():
            if node in _OTHER_NODES:
                continue
            elif node == "global_costmap" or node == "local_costmap":
                self._costmap(node, *self._params_of(node, block))
            elif node == "planner_server":
                self._planner_server(*self._params_of(node, block))
            elif node == "controller_server":
                self._controller_server(*self._params_of(node, block))
            elif node == "gpp_sim":
                params, path = self._params_of(node, block)
                self.read_flat(params, prefix=f"{path}.")
            elif isinstance(block, Mapping):
                close = difflib.get_close_matches(node, sorted(_NODES | _OTHER_NODES), n=1, cutoff=0.7)
                hint = f" (did you mean {close[0]}?)" if close else ""
                self.warn(node, f"unknown node, ignored{hint}")
            else:
                flat[node] = block
        if flat:
            self.read_flat(flat)

    def _costmap(self, node: str, params: Mapping[str, Any], path: str) -> None:
        own = _COSTMAP + (_LOCAL_OWN if node == "local_costmap" else ())
        plugins = self._names(params["plugins"], f"{path}.plugins") if "plugins" in params else \
            (["static_layer", "obstacle_layer", "inflation_layer"] if node == "global_costmap"
             else ["voxel_layer", "inflation_layer"])
        layer_keys = set()
        for name in plugins:
            lpath = f"{path}.{name}"
            if name not in params:
                continue        # Nav2 runs a layer with its defaults when its block is absent
            layer_keys.add(name)
            block = params[name]
            kind = _plugin_class(self._plugin(block, lpath))
            if kind == "InflationLayer":
                self._keys(block, lpath, node, ("inflation_radius", "cost_scaling_factor", "inflate_unknown",
                                                "inflate_around_unknown"))   # the last: no counterpart
            elif kind == "StaticLayer":
                self._keys(block, lpath, node, ("track_unknown_space", "lethal_cost_threshold"))
            elif kind in ("ObstacleLayer", "VoxelLayer"):
                sources = self._names(block.get("observation_sources", ""), f"{lpath}.observation_sources") \
                    if isinstance(block.get("observation_sources", ""), list) else \
                    str(block.get("observation_sources", "")).split()
                # only the local cost map has an object for its obstacle layer; the global one's is checked
                target = "local_costmap" if node == "local_costmap" else "_ignore"
                self._keys(block, lpath, target, _OBSTACLE, skip=sources)
                for src in sources:
                    if src in block:
                        spath = f"{lpath}.{src}"
                        if not isinstance(block[src], Mapping):
                            raise self.error(spath, f"expected a mapping (observation source), got {_kind(block[src])}")
                        self._keys(block[src], spath, target, ("obstacle_max_range", "raytrace_max_range"))
            else:
                self.warn(lpath, f"layer {block['plugin']} is not simulated; ignored")
        # Layer blocks not listed in ``plugins`` are not loaded by Nav2 either (the humble
        # file's local static_layer): skipped silently, as there.
        unlisted = {k for k, v in params.items() if isinstance(v, Mapping) and "plugin" in v}
        # The global cost map takes its size and resolution from the map; it is static here.
        fixed = {"update_frequency", "resolution", "width", "height", "rolling_window", "origin_x",
                 "origin_y"} if node == "global_costmap" else set()
        self._keys(params, path, node, own, skip=layer_keys | {"plugins"} | set(plugins) | unlisted | fixed)

    def _planner_server(self, params: Mapping[str, Any], path: str) -> None:
        names = self._names(params.get("planner_plugins", ["GridBased"]), f"{path}.planner_plugins")
        self._keys(params, path, "planner", (), skip=set(names) | {"planner_plugins"})
        if not names:
            return
        if len(names) > 1:
            self.warn(f"{path}.planner_plugins", f"{len(names)} planners listed; the first, {names[0]}, is used")
        name = names[0]
        if name not in params:
            self.warn(f"{path}.{name}", "no block for the listed planner; the project's default planner is used")
            return
        ppath = f"{path}.{name}"
        block = params[name]
        plugin = self._plugin(block, ppath)
        kind = _plugin_class(plugin)
        from .planner import PLANNERS

        if kind in _PLANNER_PLUGINS or plugin.startswith("gpp_sim"):
            planner = _PLANNER_PLUGINS.get(kind, kind)
            if planner not in PLANNERS:
                raise self.error(f"{ppath}.plugin", _unknown_name("planner", planner, PLANNERS))
            self.put("planner", "planner", planner, f"{ppath}.plugin")
            self.put("planner", "_plugin", plugin, f"{ppath}.plugin")
            self._keys(block, ppath, "planner", _PLANNER)
        else:
            self.warn(f"{ppath}.plugin", f"planner plugin {plugin} is not available here; the project's "
                                         f"default planner ({SimParams.planner}) is used instead, "
                                         f"its keys are ignored")

    def _controller_server(self, params: Mapping[str, Any], path: str) -> None:
        ctrl = self._names(params.get("controller_plugins", ["FollowPath"]), f"{path}.controller_plugins")
        goal = self._names(params.get("goal_checker_plugins", params.get("goal_checker_plugin", ["goal_checker"])),
                           f"{path}.goal_checker_plugins")
        prog = self._names(params.get("progress_checker_plugin", params.get("progress_checker_plugins",
                                                                             ["progress_checker"])),
                           f"{path}.progress_checker_plugin")
        blocks = set(ctrl) | set(goal) | set(prog)
        lists = {"controller_plugins", "goal_checker_plugins", "goal_checker_plugin", "progress_checker_plugin",
                 "progress_checker_plugins"}
        if "controller_frequency" in params:
            for comp in ("sim", "controller"):
                self.put(comp, "controller_frequency", params["controller_frequency"], f"{path}.controller_frequency")
        if "failure_tolerance" in params:
            self.put("navigation", "failure_tolerance", params["failure_tolerance"], f"{path}.failure_tolerance")
        self._keys(params, path, "sim", (), skip=blocks | lists | {"controller_frequency", "failure_tolerance"})
        for names, what in ((ctrl, "controller"), (goal, "goal checker"), (prog, "progress checker")):
            if len(names) > 1:
                self.warn(path, f"{len(names)} {what}s listed ({', '.join(names)}); the first, {names[0]}, is used")
        if ctrl and ctrl[0] in params:
            cpath = f"{path}.{ctrl[0]}"
            plugin = self._plugin(params[ctrl[0]], cpath)
            kind = _plugin_class(plugin)
            if kind in _CONTROLLER_PLUGINS:
                self.put("controller", "controller", _CONTROLLER_PLUGINS[kind], f"{cpath}.plugin")
                self.put("controller", "_plugin", plugin, f"{cpath}.plugin")
                if _CONTROLLER_PLUGINS[kind] == "mppi":   # nested critic namespaces: read by MPPIParams
                    self.put("controller", "_mppi", dict(params[ctrl[0]]), cpath)
                    return self._checkers(params, path, goal, prog)
                self._keys(params[ctrl[0]], cpath, "controller", _RPP, skip=_RPP_COLLISION)
                for key in _RPP_COLLISION:   # RPP's collision detection is the navigator's check here
                    if key in params[ctrl[0]]:
                        self.put("navigation", key, params[ctrl[0]][key], f"{cpath}.{key}")
            else:
                self.warn(f"{cpath}.plugin", f"controller plugin {plugin} is not available here; Regulated Pure "
                                             "Pursuit with the Burger's defaults is used instead, its keys are ignored")
        self._checkers(params, path, goal, prog)

    def _checkers(self, params: Mapping[str, Any], path: str, goal: list[str], prog: list[str]) -> None:
        for names, component, kinds, what in (
                (goal, "goal_checker", ("SimpleGoalChecker", "StoppedGoalChecker"), "goal checker"),
                (prog, "progress_checker", ("SimpleProgressChecker", "PoseProgressChecker"), "progress checker")):
            if names and names[0] in params:
                self._checker(params[names[0]], f"{path}.{names[0]}", component, kinds, what)

    def _checker(self, block: Any, path: str, component: str, kinds: tuple[str, ...], what: str) -> None:
        plugin = self._plugin(block, path)
        if _plugin_class(plugin) not in kinds:
            self.warn(f"{path}.plugin", f"{what} {plugin} is not available here; {kinds[0]} is used instead")
        self._keys(block, path, component, FLAT_KEYS[component])

    # ---- build
    def build(self) -> SimConfig:
        explicit = frozenset(f"{c}.{k}" for c, vals in self.values.items() for k in vals if not k.startswith("_"))

        def typed(cls, component: str, **fixed: Any):
            kinds = {f.name: f.type for f in fields(cls)}
            kwargs = {}
            for key, (value, path) in self.values[component].items():
                if key in kinds:
                    kwargs[key] = _coerce(value, kinds[key], path, self)
            kwargs.update(fixed)
            try:
                return cls(**kwargs)
            except ConfigError as exc:   # a range check: name the key's path when the message names the key
                key = str(exc).split(" ", 1)[0]
                where = self.values[component].get(key, (None, component))[1]
                raise ConfigError(f"{self.source}: {where}: {exc}") from None

        gcm = typed(CostmapParams, "global_costmap")
        local_cm = typed(CostmapParams, "local_costmap")
        lcm = typed(LocalCostmapParams, "local_costmap", costmap=local_cm,
                    obstacle_layer=typed(ObstacleLayerParams, "local_costmap"))
        pname = self._name("planner", "planner", SimParams.planner)
        pp = typed(PlannerParams, "planner")
        planner = typed(PlannerConfig, "planner", name=pname, params=pp,
                        plugin=self.values["planner"].get("_plugin", (None,))[0])
        if planner.use_astar:
            self.warn(self.values["planner"]["use_astar"][1],
                      f"use_astar: the project's {pname} searches in its own order; NavFn's A* variant is not "
                      "available and the planner is used as it is")
        goal_checker = typed(GoalCheckerParams, "goal_checker")
        progress = typed(ProgressCheckerParams, "progress_checker")
        navigator = typed(NavigatorParams, "navigator")
        sim_kwargs = {f.name: getattr(goal_checker, f.name) for f in fields(GoalCheckerParams)
                      if f.name in {g.name for g in fields(SimParams)}}
        sim_kwargs.update({f.name: getattr(progress, f.name) for f in fields(ProgressCheckerParams)})
        sim_kwargs.update({f.name: getattr(navigator, f.name) for f in fields(NavigatorParams)})
        cname = self._name("controller", "controller", SimParams.controller)
        sim_kwargs.update(
            navigator=typed(NavigationParams, "navigation"),
            obstacle_layer=lcm.obstacle_layer,
            local_costmap=LayeredCostmapParams(update_frequency=lcm.update_frequency, rolling_window=lcm.rolling_window,
                                               width=lcm.width, height=lcm.height, resolution=lcm.resolution),
            local_costmap_costs=local_cm)
        sim = typed(SimParams, "sim", planner=pname, controller=cname, **sim_kwargs)
        ctrl_fixed = {"xy_goal_tolerance": goal_checker.xy_goal_tolerance,
                      "yaw_goal_tolerance": goal_checker.yaw_goal_tolerance,
                      "controller_frequency": sim.controller_frequency}
        for key in list(ctrl_fixed):   # a value set on FollowPath itself wins
            if key in self.values["controller"] and key != "controller_frequency":
                ctrl_fixed.pop(key)
        if cname == "mppi":
            cparams = self._mppi(sim.controller_frequency)
        else:
            self._clamp_rpp()
            cparams = typed(RegulatedPurePursuitParams, "controller", **ctrl_fixed)
        controller = ControllerConfig(name=cname, params=cparams,
                                      plugin=self.values["controller"].get("_plugin", (None,))[0])
        world = typed(WorldParams, "world")
        pool = typed(PoolParams, "pool")
        return SimConfig(global_costmap=gcm, local_costmap=lcm, planner=planner, controller=controller,
                         goal_checker=goal_checker, progress_checker=progress, navigator=navigator, sim=sim,
                         world=world, pool=pool, warnings=tuple(self.warnings), explicit=explicit)

    def _name(self, component: str, key: str, default: str) -> str:
        if key not in self.values[component]:
            return default
        value, path = self.values[component][key]
        if not isinstance(value, str):
            raise self.error(path, f"expected a string ({key} name), got {_kind(value)}")
        if component == "planner":
            from .planner import PLANNERS

            if value not in PLANNERS:
                raise self.error(path, _unknown_name("planner", value, PLANNERS))
        return value

    def _mppi(self, controller_frequency: float):
        """MPPIParams from the FollowPath block, its speeds clamped to the Burger's (with warnings)."""
        from .mppi import MPPIParams, drive_limits_clamped

        block, path = self.values["controller"].get("_mppi", ({}, "controller"))
        block = drive_limits_clamped(block, BURGER.max_linear_speed, BURGER.max_angular_speed,
                                     lambda key, text: self.warn(f"{path}.{key}", text))
        block["controller_frequency"] = controller_frequency
        return MPPIParams.from_mapping(block, source=f"{self.source}: {path}")

    def _clamp_rpp(self) -> None:
        """Speeds beyond what the Burger can do are clamped (with a warning), as its motors would."""
        limits = {"desired_linear_vel": (BURGER.max_linear_speed, "m/s"),
                  "regulated_linear_scaling_min_speed": (BURGER.max_linear_speed, "m/s"),
                  "min_approach_linear_velocity": (BURGER.max_linear_speed, "m/s"),
                  "max_angular_vel": (BURGER.max_angular_speed, "rad/s"),
                  "rotate_to_heading_angular_vel": (BURGER.max_angular_speed, "rad/s")}
        vals = self.values["controller"]
        for key, (limit, unit) in limits.items():
            if key not in vals:
                continue
            value, path = vals[key]
            v = _coerce(value, "float", path, self)
            if v > limit:
                self.warn(path, f"{v:g} {unit} is beyond the TurtleBot3 Burger's {limit:g} {unit}; "
                                f"clamped to {limit:g}")
                vals[key] = (limit, path)


def _unknown_name(what: str, name: str, known: Iterable[str]) -> str:
    known = list(known)
    close = difflib.get_close_matches(name, known, n=1, cutoff=0.5)
    hint = f"did you mean {close[0]}? " if close else ""
    return f"unknown {what} {name!r}; {hint}choose one of {', '.join(known)}"


def did_you_mean(what: str, name: str, known: Iterable[str]) -> ConfigError:
    """A ConfigError for an unknown name, suggesting the closest known one."""
    return ConfigError(_unknown_name(what, name, known))


def _kind(value: Any) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return f"a boolean ({value})"
    if isinstance(value, (int, float)):
        return f"a number ({value!r})"
    if isinstance(value, str):
        return f"a string ({value!r})"
    if isinstance(value, Mapping):
        return "a mapping"
    if isinstance(value, list):
        return "a list"
    return type(value).__name__


def _coerce(value: Any, kind: str, path: str, reader: _Reader) -> Any:
    """Check a YAML value against a dataclass field type; a ConfigError names the path and the type."""
    def bad(expected: str) -> ConfigError:
        return reader.error(path, f"expected {expected}, got {_kind(value)}")

    optional = kind.endswith("| None")
    base = kind.replace("| None", "").strip()
    if value is None:
        if optional:
            return None
        raise bad({"float": "a number", "int": "an integer", "bool": "true or false", "str": "a string"}.get(base, base))
    if base == "bool":
        if not isinstance(value, bool):
            raise bad("true or false")
        return value
    if base == "float":
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise bad("a number")
        return float(value)
    if base == "int":
        if isinstance(value, bool) or not isinstance(value, (int, float)) or float(value) != int(value):
            raise bad("an integer")
        return int(value)
    if base == "str":
        if path.endswith("orientation_mode") and isinstance(value, int) and not isinstance(value, bool):
            return value
        if not isinstance(value, str):
            raise bad("a string")
        return value
    if base.startswith("tuple[tuple[float, float]"):     # footprint: a list or Nav2's string form
        if isinstance(value, str):
            if value.strip() in ("", "[]"):
                return None
            try:
                value = yaml.safe_load(value)
            except yaml.YAMLError:
                raise bad("a polygon [[x, y], ...]") from None
        if not (isinstance(value, list) and all(isinstance(p, list) and len(p) == 2 and
                                                 all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                                     for v in p) for p in value)):
            raise bad("a polygon [[x, y], ...] in metres")
        return tuple((float(x), float(y)) for x, y in value) if value else None
    return value


def _is_nav2(doc: Mapping[str, Any]) -> bool:
    for key, value in doc.items():
        if key in _NODES or key in _OTHER_NODES:
            return True
        if isinstance(value, Mapping) and ("ros__parameters" in value or
                                           any(isinstance(v, Mapping) and "ros__parameters" in v
                                               for v in value.values())):
            return True
    return False


def read_mapping(doc: Any, *, source: str, reader: _Reader | None = None) -> _Reader:
    reader = reader or _Reader(source)
    if doc is None:
        return reader
    if not isinstance(doc, Mapping):
        raise ConfigError(f"{source}: a parameter file must be a mapping (Nav2 nodes or name: value), "
                          f"got {_kind(doc)}")
    if _is_nav2(doc):
        reader.read_nav2(doc)
    else:
        reader.read_flat(doc)
    return reader


def load_config(path: str | os.PathLike | None = None, *, overrides: Mapping[str, Any] | None = None,
                defaults: Mapping[str, Any] | None = None, source: str | None = None) -> SimConfig:
    """Read a parameter file (Nav2 or flat) into one SimConfig.

    ``defaults`` (flat, e.g. a scenario's ``params``) apply first, then the file,
    then ``overrides`` (flat, e.g. command-line options).
    """
    src = source or (str(path) if path is not None else "parameters")
    reader = _Reader("scenario params")
    if defaults:
        read_mapping(dict(defaults), source="scenario params", reader=reader)
    if path is not None:
        reader.source = src
        read_mapping(read_yaml(path, what="parameter file"), source=src, reader=reader)
    if overrides:
        reader.source = "options"
        read_mapping(dict(overrides), source="options", reader=reader)
    reader.source = src
    return _built(reader)


def config_from_mapping(values: Mapping[str, Any] | None, *, source: str = "parameters") -> SimConfig:
    """The SimConfig of an in-memory mapping (Nav2 or flat), e.g. a scenario's ``params``."""
    return _built(read_mapping(dict(values or {}), source=source))


def _built(reader: _Reader) -> SimConfig:
    config = reader.build()
    for text in config.warnings:
        warnings.warn(text, ParameterWarning, stacklevel=3)
    return config


#: Order in which a component's value wins for the flat view (the local cost map never does).
_FLAT_ORDER = ("global_costmap", "planner", "controller", "goal_checker", "progress_checker", "navigator",
               "sim", "world", "pool")


def flat_values(path: str | os.PathLike | None) -> dict[str, Any]:
    """A parameter file as one flat ``name: value`` dict, for code that takes the keys it knows.

    Read by namespace first, so a Nav2 file's ``local_costmap`` values never become the
    global cost map's or the planner's; warnings as for :func:`load_config`.
    """
    if path is None:
        return {}
    reader = read_mapping(read_yaml(path, what="parameter file"), source=str(path))
    _built(reader)          # types and ranges checked, warnings given
    out: dict[str, Any] = {}
    for component in _FLAT_ORDER:
        for key, (value, _) in reader.values[component].items():
            if not key.startswith("_"):
                out.setdefault(key, value)
    return out
