"""One parameter tree: every part's parameters read from a Nav2 file (or a flat mapping).

A *part* is declared once, in :data:`PARTS`, as (key, frozen params dataclass, where its
keys live in a Nav2 file, optional rules). Where is a tuple of :class:`Source`: a node's
``ros__parameters`` (``global_costmap: global_costmap: ros__parameters`` for cost maps), or
a plugin namespace under it (``controller_server.ros__parameters.FollowPath``), chosen
the way Nav2 loads plugins: the first name of a list key (``controller_plugins``) or, for
cost-map layers, the listed plugin whose ``plugin:`` type the part models. The reader
fills each part, records every leaf it used by its full dotted path with the value used
(``config``), and reports every other leaf with its path and why (``parameter_warnings``):
an unknown key, a key that is not modelled, a plugin type that is not available (and what
runs instead), a value clamped to the robot or replaced by another. A node the project
does not model is reported once, by its own path, which covers every key under it; such
nodes are never type-checked (Nav2's files hold launch placeholders there).

A flat mapping (``inflation_radius: 0.3``, a scenario's ``params:``, the project's own
``gpp_sim`` node) sends each key to every part that has a field of that name; its values
are recorded under the part's path in Nav2's bringup file. With no file, ``config`` holds
every part's defaults under those paths.

Declaring a part (one entry in :func:`parts`; nothing else to edit for the reader)::

    # node-level keys of behavior_server: every readable field of the dataclass, clamped to the robot
    Part("behavior_server", BehaviorServerParams, (Source("behavior_server"),),
         rules=(clamp("max_rotational_vel", BURGER.max_angular_speed, "rad/s", "TurtleBot3 Burger"),))
    # a plugin chosen by type among a list (behavior_plugins: [spin, backup, ...])
    Part("backup", BackUpParams, (Source("behavior_server", "backup", ("behavior_plugins",),
                                         {"BackUp": "backup"}, by_type=True),))
    # the controller plugin: the first of controller_plugins; its registry name runs when it matches
    Part("dwb", DWBParams, (Source("controller_server", "FollowPath", ("controller_plugins",),
                                   {"DWBLocalPlanner": "dwb"}),), role="controller")

The part's object is then ``SimConfig.parts[key]`` (with ``role="controller"`` also
``SimConfig.controller.params`` when its plugin is the one loaded); its used keys land in
``config``, the keys of its namespace it does not read in ``parameter_warnings``. ``Source``
takes ``fields=`` to read only some fields there (the rest from a later source, e.g.
``Source("gpp_sim")`` for project keys), ``scan_fields=`` for keys in an obstacle layer's
observation source, ``nested=True`` for cost-map nodes; ``Rule(field, check)`` replaces a
value with a message (``clamp`` is one); ``base=`` gives defaults other than the class's.
Flat files and scenario ``params`` reach every field of a part by its name (``flat=False``
opts out).
"""

from __future__ import annotations

import difflib
import os
import warnings
from dataclasses import dataclass, field, fields, replace
from pathlib import PurePosixPath
from typing import Any, Callable, Iterable, Mapping

from ..config import ParameterWarning, read_yaml
from .control import RegulatedPurePursuitParams
from ..map.costmap import CostmapParams
from ..errors import ConfigError
from .layers import GLOBAL_COSTMAP, LAYER_KINDS, LOCAL_COSTMAP, LayeredCostmapParams, ObstacleLayerParams
from .behaviors import BehaviorServerParams, DriveOnHeadingParams
from .navigator import NavigatorParams
from ..param_reader import coerce, kind_of, read_dataclass, readable_fields
from ..world.physics_pool import PoolParams
from ..planner.params import PlannerParams
from ..world.robot import BURGER
from .collision_monitor import CollisionMonitorParams, unmodelled as monitor_unmodelled
from ..sim import SimParams
from .velocity_smoother import VelocitySmootherParams
from .goal_checkers import GOAL_CHECKERS
from .progress_checkers import PROGRESS_CHECKERS
from ..world.scene import WorldParams

ROS = "ros__parameters"
DEFAULT_BT = "navigate_to_pose_w_replanning_and_recovery.xml"


# --------------------------------------------------------------------------- small parts' params


@dataclass(frozen=True)
class GoalCheckerParams:
    """nav2_controller::SimpleGoalChecker's keys, and StoppedGoalChecker's stopped velocities
    (project tolerances are tighter than Nav2's 0.25 / 0.25; the rest are Nav2 main's defaults)."""

    xy_goal_tolerance: float = SimParams.xy_goal_tolerance
    yaw_goal_tolerance: float = SimParams.yaw_goal_tolerance
    stateful: bool = True
    path_length_tolerance: float = SimParams.path_length_tolerance
    xy_goal_tolerance_buffer: float = SimParams.xy_goal_tolerance_buffer
    symmetric_yaw_tolerance: bool = SimParams.symmetric_yaw_tolerance
    trans_stopped_velocity: float = SimParams.trans_stopped_velocity
    rot_stopped_velocity: float = SimParams.rot_stopped_velocity


@dataclass(frozen=True)
class ProgressCheckerParams:
    """nav2_controller::SimpleProgressChecker's keys, and PoseProgressChecker's angle."""

    required_movement_radius: float = SimParams.required_movement_radius
    movement_time_allowance: float = SimParams.movement_time_allowance
    required_movement_angle: float = SimParams.required_movement_angle


#: The checker parts' plugin registries and the plugin that runs when a file names none; a key
#: the running plugin's parameters lack (the other plugin's) is not read.
_CHECKERS = {"goal_checker": (GOAL_CHECKERS, "SimpleGoalChecker"),
             "progress_checker": (PROGRESS_CHECKERS, "SimpleProgressChecker")}


@dataclass(frozen=True)
class ReplanParams:
    """The project's replanning round FollowPath: replan when the robot strays from the plan."""

    replan_distance: float = SimParams.replan_distance
    max_replans: int = SimParams.max_replans


@dataclass(frozen=True)
class PlannerServerParams:
    """The planner plugin's own keys beside the planner's parameters: NavFn's goal ``tolerance``
    (m; the nearest reachable point within it is planned to) and ``use_astar`` (kept for the record)."""

    tolerance: float = 0.0
    use_astar: bool = False

    def __post_init__(self) -> None:
        if isinstance(self.tolerance, bool) or not self.tolerance >= 0:
            raise ConfigError(f"tolerance must be a number >= 0 m, got {self.tolerance!r}")


@dataclass(frozen=True)
class KeylessPluginParams:
    """A plugin modelled with no keys of its own (nav2_behaviors' Spin and Wait take theirs from
    behavior_server and the tree's ports)."""


@dataclass(frozen=True)
class BtNavigatorParams:
    """bt_navigator: the tree that runs is always the default one (``navigator.py``)."""

    default_nav_to_pose_bt_xml: str = ""


# --------------------------------------------------------------------------- declarations


@dataclass(frozen=True)
class Source:
    """Where (some of) a part's keys live in a Nav2 file.

    ``node``: the node (``controller_server``); ``nested``: ``node: node: ros__parameters``
    (cost maps). ``namespace``: a plugin namespace under the node, by its name in Nav2's
    bringup file; with ``listed_by`` (keys naming the list of namespaces, alternatives in
    order) the one Nav2 loads is used: the first listed, or with ``by_type`` the listed one
    whose plugin class is in ``types``. ``types``: plugin class -> the registry name the
    part stands for (None: the namespace has no ``plugin:`` to check). ``fields``: the fields
    read here (None: every readable field); ``scan_fields`` of those live in the observation
    source blocks named by ``observation_sources``. ``fallback``: what runs when the loaded
    plugin's type is not one this source models.
    """

    node: str
    namespace: str | None = None
    listed_by: tuple[str, ...] = ()
    types: Mapping[str, str] | None = None
    by_type: bool = False
    fields: tuple[str, ...] | None = None
    scan_fields: tuple[str, ...] = ()
    nested: bool = False
    fallback: str = ""

    @property
    def base(self) -> str:
        return f"{self.node}.{self.node}.{ROS}" if self.nested else f"{self.node}.{ROS}"

    def canonical(self, name: str) -> str:
        ns = f".{self.namespace}" if self.namespace else ""
        scan = ".scan" if name in self.scan_fields else ""
        return f"{self.base}{ns}{scan}.{name}"


@dataclass(frozen=True)
class Rule:
    """``check(value)`` -> None (accepted) or (value used, message) for the field's warning."""

    field: str
    check: Callable[[Any], tuple[Any, str] | None]


@dataclass(frozen=True)
class Part:
    """One part's parameters: ``key`` in the result, its dataclass, where its keys live, rules."""

    key: str
    cls: type
    sources: tuple[Source, ...]
    rules: tuple[Rule, ...] = ()
    flat: bool = True
    base: Any = None          # an instance whose values are the part's defaults (None: the class's)
    role: str | None = None   # "planner" / "controller": a matched plugin makes its registry name the one that runs
    # a plugin whose keys nest (critic namespaces): reader(block, source, warn(key, text)) -> (object, values
    # used by key); its block's leaves are recorded from what it reports, not read field by field
    reader: Callable[..., tuple[Any, Mapping[str, Any]]] | None = None

    def field_sources(self) -> dict[str, Source]:
        """Each readable field -> the source that holds it (the first that names it)."""
        readable = readable_fields(self.cls)
        out: dict[str, Source] = {}
        for src in self.sources:
            for name in (src.fields if src.fields is not None else readable):
                if name in readable:
                    out.setdefault(name, src)
        return out


def clamp(name: str, limit: float, unit: str, what: str) -> Rule:
    """A value above ``limit`` is clamped to it (the robot cannot do more)."""
    def check(v):
        if isinstance(v, (int, float)) and not isinstance(v, bool) and v > limit:
            return limit, f"{v:g} {unit} is beyond the {what}'s {limit:g} {unit}; clamped to {limit:g}"
        return None
    return Rule(name, check)


def _bt_check(v):
    if v and PurePosixPath(str(v)).name != DEFAULT_BT:
        return v, (f"{v} is not the default tree; the default tree ({DEFAULT_BT}: replanning at 1 Hz, "
                   "recoveries, retries) runs instead")
    return None


def _astar_check(v):
    if v:
        return v, ("NavFn's A* variant is not available; the planner searches in its own order and is used "
                   "as it is")
    return None


_RPP = {"RegulatedPurePursuitController": "regulated_pure_pursuit"}
_RPP_COLLISION = ("use_collision_detection", "max_allowed_time_to_collision_up_to_carrot")
_SCAN = ("obstacle_max_range", "obstacle_min_range", "raytrace_max_range", "raytrace_min_range",
         "observation_persistence", "clearing", "marking", "inf_is_valid")
_OBSTACLE_TYPES = {"ObstacleLayer": "obstacle", "VoxelLayer": "obstacle"}
_SIM_ELSEWHERE = {"xy_goal_tolerance", "yaw_goal_tolerance", "required_movement_radius", "movement_time_allowance",
                  "replan_distance", "max_replans", "goal_checker_plugin", "goal_checker_stateful",
                  "path_length_tolerance", "xy_goal_tolerance_buffer", "symmetric_yaw_tolerance",
                  "trans_stopped_velocity", "rot_stopped_velocity", "progress_checker_plugin",
                  "required_movement_angle"}


def _planner_types() -> dict[str, str]:
    from ..planner import PLANNERS

    return {"NavfnPlanner": "navfn", **{name: name for name in PLANNERS}}


#: The cost map node's own keys (costmap_2d's StaticLayer reads track_unknown_space, lethal_cost_threshold and
#: unknown_cost_value there).
_COSTMAP_NODE_KEYS = ("robot_radius", "footprint", "track_unknown_space", "lethal_cost_threshold",
                      "unknown_cost_value")


def _costmap_sources(node: str, node_fields: tuple[str, ...]) -> tuple[Source, ...]:
    return (Source(node, nested=True, fields=node_fields),
            Source(node, "inflation_layer", ("plugins",), {"InflationLayer": "inflation"}, by_type=True, nested=True,
                   fields=("inflation_radius", "cost_scaling_factor", "inflate_unknown")),
            Source(node, "static_layer", ("plugins",), {"StaticLayer": "static"}, by_type=True, nested=True,
                   fields=()),
            Source("gpp_sim", fields=("solid_cells",)))


def _obstacle_source(node: str, namespace: str) -> tuple[Source, ...]:
    return (Source(node, namespace, ("plugins",), _OBSTACLE_TYPES, by_type=True, nested=True, scan_fields=_SCAN),)


def _dwb_params():
    from .dwb import DWBParams

    return DWBParams


def _read_dwb(block: Mapping[str, Any], source: str, warn: Callable[[str, str], None]):
    """DWB's FollowPath block (``Critic.param`` keys, nested or flat), speeds clamped to the Burger."""
    from .dwb import DWBParams, clamp_to_robot

    values, messages = clamp_to_robot(block, BURGER.max_linear_speed, BURGER.max_angular_speed)
    for key, text in messages:
        warn(key, text)
    unread: set[str] = set()

    def say(text: str) -> None:       # DWB's messages start with the key they are about
        key, sep, rest = text.partition(": ")
        if key == "critics":
            warn(key, rest)
        elif sep:
            unread.add(key)
            warn(key, rest)
        else:
            warn("", text)

    obj = DWBParams.from_mapping({k: v for k, v in values.items() if k != "plugin"}, source=source, warn=say)
    used = {k: v for k, v in _leaves_of(values) if k not in unread}
    return obj, used


def _mppi_params():
    from .mppi import MPPIParams

    return MPPIParams


def _read_mppi(block: Mapping[str, Any], source: str, warn: Callable[[str, str], None]):
    """MPPI's FollowPath block (critic, validator and motion-model namespaces nested), speeds
    clamped to the Burger; a critic the port lacks is left out with a warning, as are the
    blocks of critics the ``critics`` list does not load."""
    from dataclasses import fields as fields_of

    from .mppi import _ROS_ONLY, MPPIParams, TrajectoryValidatorParams, drive_limits_clamped
    from .mppi_critics import CRITICS

    values = drive_limits_clamped(block, BURGER.max_linear_speed, BURGER.max_angular_speed, warn)
    names = values.get("critics", list(MPPIParams.critics))
    if isinstance(names, (list, tuple)) and all(isinstance(n, str) for n in names):
        lacking = [n for n in names if n not in CRITICS]
        for n in lacking:
            warn("critics", f"critic {n!r} is not available here; the controller runs without it")
        if lacking:
            values["critics"] = [n for n in names if n in CRITICS]
    loaded = set(values.get("critics", MPPIParams.critics) or ())
    obj = MPPIParams.from_mapping({k: v for k, v in values.items() if k != "plugin"}, source=source)
    own = {f.name for f in fields_of(MPPIParams)}
    model = values.get("motion_model", MPPIParams.motion_model)
    validator = {f.name for f in fields_of(TrajectoryValidatorParams)} | {"plugin"}
    used: dict[str, Any] = {}
    for key, v in _leaves_of(values):
        head, _, sub = key.partition(".")
        if key == "plugin" or head == model:
            used[key] = v
        elif head in _ROS_ONLY:
            warn(key, "ROS visualisation: no counterpart in the simulation")
        elif head in CRITICS and head not in loaded:
            warn(key, f"{head} is not in critics: not loaded, as in Nav2")
        elif head not in own:
            warn(key, "unknown MPPI parameter, ignored")
        elif head in CRITICS and sub and sub not in {f.name for f in fields_of(CRITICS[head][0])}:
            warn(key, f"unknown parameter of {head}, ignored")
        elif head == "TrajectoryValidator" and sub and sub not in validator:
            warn(key, "unknown parameter of the trajectory validator, ignored")
        else:
            used[key] = block.get(key, v) if key == "critics" else v
    if "critics" in used:
        used["critics"] = list(values["critics"])
    return obj, used


def parts() -> tuple[Part, ...]:
    """Every part the project models, in reading order. To add one: append a Part here."""
    readable_sim = tuple(k for k in readable_fields(SimParams) if k not in _SIM_ELSEWHERE | {"controller_frequency"})
    burger = "TurtleBot3 Burger"
    return (
        Part("global_costmap", CostmapParams,
             _costmap_sources("global_costmap", _COSTMAP_NODE_KEYS)),
        Part("global_update", LayeredCostmapParams,
             (Source("global_costmap", nested=True, fields=("update_frequency",)),), base=GLOBAL_COSTMAP),
        Part("global_obstacle_layer", ObstacleLayerParams, _obstacle_source("global_costmap", "obstacle_layer")),
        Part("local_costmap", CostmapParams,
             _costmap_sources("local_costmap", _COSTMAP_NODE_KEYS)),
        Part("local_update", LayeredCostmapParams,
             (Source("local_costmap", nested=True,
                     fields=("update_frequency", "width", "height", "resolution", "rolling_window")),),
             base=LOCAL_COSTMAP),
        Part("local_obstacle_layer", ObstacleLayerParams, _obstacle_source("local_costmap", "voxel_layer")),
        Part("planner", PlannerParams,
             (Source("planner_server", "GridBased", ("planner_plugins",), _planner_types(),
                     fallback=f"the project's default planner ({SimParams.planner})"),), role="planner",
             base=PlannerParams(max_cycles_factor=4)),     # NavfnPlanner's default, as the planner server runs it
        Part("planner_server", PlannerServerParams,
             (Source("planner_server", "GridBased", ("planner_plugins",), _planner_types()),),
             rules=(Rule("use_astar", _astar_check),)),
        Part("controller", RegulatedPurePursuitParams,
             (Source("controller_server", "FollowPath", ("controller_plugins",), _RPP,
                     fields=tuple(k for k in readable_fields(RegulatedPurePursuitParams) if k not in _RPP_COLLISION),
                     fallback="Regulated Pure Pursuit with the Burger's defaults"),),
             rules=tuple(clamp(k, lim, u, burger) for k, lim, u in (
                 ("desired_linear_vel", BURGER.max_linear_speed, "m/s"),
                 ("regulated_linear_scaling_min_speed", BURGER.max_linear_speed, "m/s"),
                 ("min_approach_linear_velocity", BURGER.max_linear_speed, "m/s"),
                 ("max_angular_vel", BURGER.max_angular_speed, "rad/s"),
                 ("rotate_to_heading_angular_vel", BURGER.max_angular_speed, "rad/s"))), role="controller"),
        Part("dwb", _dwb_params(), (Source("controller_server", "FollowPath", ("controller_plugins",),
                                            {"DWBLocalPlanner": "dwb"}),), role="controller", reader=_read_dwb),
        Part("mppi", _mppi_params(), (Source("controller_server", "FollowPath", ("controller_plugins",),
                                             {"MPPIController": "mppi"}),), role="controller", reader=_read_mppi),
        Part("goal_checker", GoalCheckerParams,
             (Source("controller_server", "general_goal_checker", ("goal_checker_plugins", "goal_checker_plugin"),
                     {"SimpleGoalChecker": "simple", "StoppedGoalChecker": "stopped"},
                     fallback="nav2_controller::SimpleGoalChecker"),)),
        Part("progress_checker", ProgressCheckerParams,
             (Source("controller_server", "progress_checker", ("progress_checker_plugins", "progress_checker_plugin"),
                     {"SimpleProgressChecker": "simple", "PoseProgressChecker": "pose"},
                     fallback="nav2_controller::SimpleProgressChecker"),)),
        Part("navigator", NavigatorParams,
             (Source("controller_server", fields=("failure_tolerance",)),
              Source("controller_server", "FollowPath", ("controller_plugins",), _RPP, fields=_RPP_COLLISION),
              Source("gpp_sim"))),
        Part("behavior_server", BehaviorServerParams, (Source("behavior_server"),),
             rules=(clamp("max_rotational_vel", BURGER.max_angular_speed, "rad/s", burger),)),
        Part("behavior_backup", DriveOnHeadingParams,
             (Source("behavior_server", "backup", ("behavior_plugins",), {"BackUp": "backup"}, by_type=True),)),
        Part("behavior_drive_on_heading", DriveOnHeadingParams,
             (Source("behavior_server", "drive_on_heading", ("behavior_plugins",),
                     {"DriveOnHeading": "drive_on_heading"}, by_type=True),)),
        Part("behavior_spin", KeylessPluginParams,
             (Source("behavior_server", "spin", ("behavior_plugins",), {"Spin": "spin"}, by_type=True),)),
        Part("behavior_wait", KeylessPluginParams,
             (Source("behavior_server", "wait", ("behavior_plugins",), {"Wait": "wait"}, by_type=True),)),
        Part("bt_navigator", BtNavigatorParams, (Source("bt_navigator"),),
             rules=(Rule("default_nav_to_pose_bt_xml", _bt_check),)),
        Part("replan", ReplanParams, (Source("gpp_sim"),)),
        Part("velocity_smoother", VelocitySmootherParams, (Source("velocity_smoother"),)),
        Part("sim", SimParams, (Source("controller_server", fields=("controller_frequency",)),
                                Source("gpp_sim", fields=readable_sim))),
        Part("world", WorldParams, (Source("gpp_sim"),)),
        Part("pool", PoolParams, (Source("gpp_sim"),)),
    )


#: Nodes with no counterpart here: reported once each, never read.
UNMODELLED_NODES = {
    **{n: "a ROS helper node" for n in (
        "bt_navigator_navigate_through_poses_rclcpp_node", "bt_navigator_navigate_to_pose_rclcpp_node",
        "controller_server_rclcpp_node", "planner_server_rclcpp_node", "global_costmap_client",
        "local_costmap_client")},
    **{n: "costmap filters (keepout, speed) are not simulated" for n in (
        "keepout_filter_mask_server", "keepout_costmap_filter_info_server", "speed_filter_mask_server",
        "speed_costmap_filter_info_server", "costmap_filter_info_server", "filter_mask_server")},
    "recoveries_server": "the older name of behavior_server; rename the node to have its keys read",
    "amcl": "localisation is the simulator's pose or wheel odometry (localization)",
    "map_server": "the map is the --map / scenario map", "map_saver": "no maps are saved",
    "smoother_server": "plans are followed as the planner gives them (no smoother)",
    "waypoint_follower": "one goal per run",
    "docking_server": "no docking", "route_server": "no route graph", "robot_state_publisher": "no tf tree",
    "loopback_simulator": "MuJoCo is the simulator", "lifecycle_manager": "no ROS lifecycle",
}
#: Keys with no counterpart in a simulation on a static map, and why.
_PLUMBING = "ROS plumbing (time, frames, topics, QoS, lifecycle): no counterpart in the simulation"
NOTES = {k: _PLUMBING for k in (
    "use_sim_time", "global_frame", "robot_base_frame", "local_frame", "publish_frequency", "always_send_full_costmap",
    "map_subscribe_transient_local", "topic", "data_type", "odom_topic", "speed_limit_topic", "map_topic",
    "subscribe_to_updates", "sensor_frame", "introspection_mode", "costmap_update_timeout", "use_realtime_priority",
    "costmap_topic", "footprint_topic", "local_costmap_topic", "global_costmap_topic", "local_footprint_topic",
    "global_footprint_topic", "bt_loop_duration", "default_server_timeout", "default_cancel_timeout",
    "wait_for_service_timeout", "plugin_lib_names", "bt_search_directories", "error_code_name_prefixes",
    "filter_duration", "expected_update_rate", "debug_trajectory_details")}
NOTES.update({
    "transform_tolerance": "not modelled: poses come from the simulator, there is no tf lag",
    "max_obstacle_height": "not modelled: a 2-D scan sees one height", "min_obstacle_height":
    "not modelled: a 2-D scan sees one height", "publish_voxel_map": "not modelled: a VoxelLayer runs as an ObstacleLayer",
    "origin_z": "not modelled: a VoxelLayer runs as an ObstacleLayer", "z_resolution": "not modelled: a VoxelLayer "
    "runs as an ObstacleLayer", "z_voxels": "not modelled: a VoxelLayer runs as an ObstacleLayer",
    "mark_threshold": "not modelled: a VoxelLayer runs as an ObstacleLayer", "unknown_threshold":
    "not modelled: a VoxelLayer runs as an ObstacleLayer",
    "inflate_around_unknown": "not modelled: unknown cells are not inflated around",
    "footprint_padding": "not modelled: the footprint is used as given",
    "expected_planner_frequency": "not modelled: the planner runs when the behaviour tree asks (replan_frequency)",
    "allow_partial_planning": "not modelled: a plan reaches the goal or fails",
    "min_x_velocity_threshold": "not modelled: odometry is not thresholded",
    "min_y_velocity_threshold": "not modelled: odometry is not thresholded",
    "min_theta_velocity_threshold": "not modelled: odometry is not thresholded",
    "use_interpolation": "not modelled: RPP's carrot is interpolated on the path segment",
    "allow_reversing": "not modelled: RPP drives forward only here",
    "use_final_approach_orientation": "not modelled: the goal's yaw is the planner's last pose",
    "navigators": "not modelled: one NavigateToPose per run",
    "filters": "not modelled: costmap filters (keepout, speed) are not simulated",
    "path_handler_plugins": "not modelled: the plan is followed as the planner gives it (no path handler)",
    "restore_cleared_footprint": "not modelled: the footprint is cleared by the obstacle layer",
    "trinary_costmap": "not modelled: map values are read trinary (map_server's rule)",
    "unknown_cost_value": "not modelled: unknown map cells are map_server's -1",
    "use_maximum": "not modelled: layers combine by maximum",
    "origin_x": "replaced by the map's origin", "origin_y": "replaced by the map's origin",
})
#: The collision monitor's keys the port reads (node, zone, scan source) and its ROS plumbing.
_MONITOR_NODE_KEYS = ("enabled", "source_timeout", "base_shift_correction", "polygons", "observation_sources")
_MONITOR_ZONE_KEYS = ("type", "action_type", "points", "radius", "min_points", "max_points",
                      "trigger_consecutive_points", "release_consecutive_points", "slowdown_ratio", "linear_limit",
                      "angular_limit", "time_before_collision", "simulation_time_step", "enabled", "sources_names")
_MONITOR_SCAN_KEYS = ("type", "enabled", "source_timeout")
_MONITOR_PLUMBING = ("base_frame_id", "odom_frame_id", "cmd_vel_in_topic", "cmd_vel_out_topic", "state_topic",
                     "stop_pub_timeout", "visualize", "polygon_pub_topic", "polygon_sub_topic", "footprint_topic",
                     "polygon_subscribe_transient_local", "topic")
#: Plugin lists whose plugins the project runs its own way, and what happens to their blocks.
_LISTED_NOT_READ = {
    "navigators": "navigator plugin block not read: one NavigateToPose with the default tree per run",
}
#: Global cost map keys the map decides (the static layer sizes the global cost map, as in Nav2).
_GLOBAL_FROM_MAP = {
    "resolution": "replaced by the map's resolution (the static layer sizes the global cost map to the map, "
                  "as in Nav2)",
    "width": "replaced by the map's size", "height": "replaced by the map's size",
    "rolling_window": "not modelled: the global cost map is the map's frame",
}
#: Nav2's default layers when a cost map gives no ``plugins`` list.
_DEFAULT_PLUGINS = {"global_costmap": ("static_layer", "obstacle_layer", "inflation_layer"),
                    "local_costmap": ("voxel_layer", "inflation_layer")}


def _leaves_of(block: Mapping[str, Any], prefix: str = ""):
    """(dotted key, value) of every leaf under ``block`` (lists are leaves)."""
    for k, v in block.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping) and v:
            yield from _leaves_of(v, key + ".")
        else:
            yield key, v


def _plugin_class(plugin: str) -> str:
    """``nav2_navfn_planner/NavfnPlanner`` or ``pkg::Class`` -> ``NavfnPlanner``."""
    return plugin.replace("::", "/").rsplit("/", 1)[-1]


# --------------------------------------------------------------------------- result


@dataclass(frozen=True)
class PlannerConfig:
    """The planner server's plugin: which project planner, its parameters, NavFn's tolerance."""

    name: str = "gpp"
    params: PlannerParams = PlannerParams()
    tolerance: float = 0.0
    use_astar: bool = False
    plugin: str | None = None


@dataclass(frozen=True)
class ControllerConfig:
    """The controller server's FollowPath plugin."""

    name: str = "regulated_pure_pursuit"
    params: Any = RegulatedPurePursuitParams()     # the FollowPath plugin's params (RPP, DWB or MPPI)
    plugin: str | None = None


@dataclass(frozen=True)
class SimConfig:
    """Every part's parameters, read once (file, scenario params, options).

    ``sim`` is the SimParams the loop takes (its checker, replanning, navigator and cost-map
    fields are the parts' objects); ``parts`` holds every part's object by key;
    ``config`` maps each used parameter's dotted path to the value used and
    ``parameter_warnings`` lists ``{path, message}`` (a node or plugin path covers the keys
    under it); ``warnings`` are the same as one-line texts for the CLI.
    """

    global_costmap: CostmapParams = CostmapParams()
    local_costmap: CostmapParams = CostmapParams()
    planner: PlannerConfig = PlannerConfig()
    controller: ControllerConfig = ControllerConfig()
    goal_checker: GoalCheckerParams = GoalCheckerParams()
    progress_checker: ProgressCheckerParams = ProgressCheckerParams()
    replan: ReplanParams = ReplanParams()
    sim: SimParams = SimParams()
    world: WorldParams = WorldParams()
    pool: PoolParams = PoolParams()
    parts: Mapping[str, Any] = field(default_factory=dict, compare=False)
    config: Mapping[str, Any] = field(default_factory=dict, compare=False)
    parameter_warnings: tuple[Mapping[str, str], ...] = field(default=(), compare=False)
    warnings: tuple[str, ...] = field(default=(), compare=False)
    explicit: frozenset = field(default=frozenset(), compare=False)   # "part.key" set by the user

    def given(self, part: str, key: str) -> bool:
        """Whether the user set ``key`` of ``part`` (rather than a default applying)."""
        return f"{part}.{key}" in self.explicit

    def closed_loop_planner_params(self) -> PlannerParams:
        """The planner's parameters in a MuJoCo world: the file's, ``allow_unknown`` included
        (Nav2's semantics: with perception the planner may cross the map's unknown cells, which
        the cost map keeps at NO_INFORMATION, and finds walls there with the lidar)."""
        return self.planner.params

    def footprints(self) -> dict[str, str]:
        """Which footprint the planner (global cost map) and the controller (local cost map) use."""
        def one(cm: CostmapParams, where: str) -> str:
            if cm.footprint is not None:
                return (f"{where} footprint polygon {[list(p) for p in cm.footprint]} (inscribed "
                        f"{cm.inscribed_radius:.3f} m, circumscribed {cm.circumscribed_radius:.3f} m)")
            return (f"{where} robot_radius {cm.robot_radius:g} m (a circle; the Burger's own radius is "
                    f"{CostmapParams().robot_radius:g} m)")
        turning = ("the global cost map's footprint polygon" if self.global_costmap.footprint is not None
                   else "the robot model's own footprint polygon")
        return {"planner": one(self.global_costmap, "global cost map"),
                "controller": one(self.local_costmap, "local cost map") + f"; turning in place and footprint "
                f"clearing use {turning}"}


# --------------------------------------------------------------------------- reader


class _Reader:
    """Collects each part's field values with their paths from one or more mappings."""

    def __init__(self, source: str, extra_parts: tuple[Part, ...] = ()):
        self.source = source
        self.parts = parts() + tuple(extra_parts)
        self.values: dict[str, dict[str, tuple[Any, str, str, str]]] = {p.key: {} for p in self.parts}
        self.warned: list[tuple[str, str, str]] = []          # (source, path, message)
        self.used_leaves: dict[str, Any] = {}                   # selection keys (plugins lists, plugin types)
        self.matched: dict[str, tuple[str, str]] = {}           # part key -> (plugin type, registry name)
        self.layers: dict[str, tuple[str, ...]] = {}            # cost map node -> layer kinds loaded
        self._sources = [(p, s) for p in self.parts for s in p.sources]
        self.collision_monitor: CollisionMonitorParams | None = None   # runs only when a file enables it
        self.custom: dict[str, Any] = {}                        # part key -> object its own reader built
        self._custom_blocks: dict[str, Mapping[str, Any]] = {}
        self._fields = {p.key: p.field_sources() for p in self.parts}

    # ---- messages
    def warn(self, path: str, text: str) -> None:
        self.warned.append((self.source, path, text))

    def error(self, path: str, text: str) -> ConfigError:
        return ConfigError(f"{self.source}: {path}: {text}")

    def unknown(self, path: str, key: str, known: Iterable[str]) -> None:
        close = difflib.get_close_matches(key, sorted(set(known)), n=1, cutoff=0.7)
        self.warn(path, "unknown parameter, ignored" + (f" (did you mean {close[0]}?)" if close else ""))

    def not_used(self, path: str, key: str, known: Iterable[str]) -> None:
        """Report a key no part reads: why, or that it is unknown (with the closest known name)."""
        if key in NOTES:
            self.warn(path, NOTES[key])
        else:
            self.unknown(path, key, set(known) | set(NOTES))

    def put(self, part: str, name: str, value: Any, path: str, config_path: str) -> None:
        old = self.values[part].get(name)
        if old is not None and (old[3], old[1]) != (self.source, path) and \
                (old[3], old[1], f"replaced by {self.source}: {path}") not in self.warned:
            self.warned.append((old[3], old[1], f"replaced by {self.source}: {path}"))
        self.values[part][name] = (value, path, config_path, self.source)

    # ---- flat
    def read_flat(self, mapping: Mapping[str, Any], prefix: str = "") -> None:
        every = {k for part in self.parts if part.flat for k in self._fields[part.key]}
        for key, value in mapping.items():
            path = f"{prefix}{key}"
            if not isinstance(key, str):
                raise self.error(path, "parameter names must be strings")
            hit = False
            for part in self.parts:
                fs = self._fields[part.key]
                if part.flat and key in fs:
                    self.put(part.key, key, value, path, path if prefix else fs[key].canonical(key))
                    hit = True
            if not hit:
                self.not_used(path, key, every)

    # ---- Nav2
    def _params_of(self, node: str, block: Any) -> tuple[Mapping[str, Any], str]:
        """A node's ``ros__parameters`` (``node: node: ros__parameters`` for cost maps)."""
        path = node
        if not isinstance(block, Mapping):
            raise self.error(path, f"expected a mapping (ros__parameters: ...), got {kind_of(block)}")
        if set(block) == {node}:
            block, path = block[node], f"{path}.{node}"
            if not isinstance(block, Mapping):
                raise self.error(path, f"expected a mapping, got {kind_of(block)}")
        if ROS in block:
            for extra in sorted(set(block) - {ROS}):
                self.unknown(f"{path}.{extra}", extra, [ROS])
            block, path = block[ROS], f"{path}.{ROS}"
            if not isinstance(block, Mapping):
                raise self.error(path, f"expected a mapping of parameters, got {kind_of(block)}")
        return block, path

    def _names(self, value: Any, path: str) -> list[str]:
        if isinstance(value, str):
            return value.split() if " " in value.strip() else ([value] if value else [])
        if isinstance(value, list) and all(isinstance(v, str) for v in value):
            return list(value)
        raise self.error(path, f"expected a string or a list of strings, got {kind_of(value)}")

    def _plugin(self, block: Any, path: str) -> str:
        if not isinstance(block, Mapping):
            raise self.error(path, f"expected a plugin block (a mapping with plugin: TYPE), got {kind_of(block)}")
        plugin = block.get("plugin")
        if plugin is None:
            raise self.error(path, "plugin block has no 'plugin:' key; add e.g. plugin: \"nav2_navfn_planner/NavfnPlanner\"")
        if not isinstance(plugin, str):
            raise self.error(f"{path}.plugin", f"expected a string (plugin type), got {kind_of(plugin)}")
        return plugin

    def read_nav2(self, doc: Mapping[str, Any]) -> None:
        modelled = {s.node for _, s in self._sources}
        flat: dict[str, Any] = {}
        for node, block in doc.items():
            if node == "gpp_sim":
                params, path = self._params_of(node, block)
                self.read_flat(params, prefix=f"{path}.")
            elif node == "collision_monitor":
                self._collision_monitor(*self._params_of(node, block))
            elif node in modelled:
                self._node(node, *self._params_of(node, block))
            elif node in UNMODELLED_NODES:
                self.warn(node, f"node not modelled: {UNMODELLED_NODES[node]}; its keys are not read")
            elif isinstance(block, Mapping):
                close = difflib.get_close_matches(node, sorted(modelled | set(UNMODELLED_NODES)), n=1, cutoff=0.7)
                self.warn(node, "node not modelled by gpp_sim; its keys are not read"
                          + (f" (did you mean {close[0]}?)" if close else ""))
            else:
                flat[node] = block
        if flat:
            self.read_flat(flat)

    def _collision_monitor(self, params: Mapping[str, Any], path: str) -> None:
        """The collision monitor's node: its zones (those ``polygons`` lists) and scan sources are
        read by :class:`CollisionMonitorParams`; every leaf is recorded or reported here."""
        obj = CollisionMonitorParams.from_mapping(params, source=f"{self.source}: {path}")
        self.collision_monitor = obj if obj.enabled else None
        skipped = dict(monitor_unmodelled(params, source=path))
        for p, why in skipped.items():
            self.warn(p, why)
        zones = [str(n) for n in params.get("polygons", ())]
        sources = [str(n) for n in params.get("observation_sources", ("scan",))]
        for key, value in params.items():
            kp = f"{path}.{key}"
            if key in _MONITOR_NODE_KEYS:
                self.used_leaves[kp] = value
            elif key in zones or key in sources:
                if kp in skipped:
                    continue
                keys = _MONITOR_ZONE_KEYS if key in zones else _MONITOR_SCAN_KEYS
                for k, v in (value.items() if isinstance(value, Mapping) else ()):
                    if k in keys:
                        self.used_leaves[f"{kp}.{k}"] = v
                    elif key in sources and k in ("min_height", "max_height"):
                        self.warn(f"{kp}.{k}", "not read by Nav2's scan source (a laser scan has no height filter)")
                    elif k in _MONITOR_PLUMBING or k in NOTES:
                        self.warn(f"{kp}.{k}", NOTES.get(k, _PLUMBING))
                    else:
                        self.unknown(f"{kp}.{k}", k, keys)
            elif isinstance(value, Mapping):
                self.warn(kp, "not listed in polygons or observation_sources: not loaded, as in Nav2")
            elif key in _MONITOR_PLUMBING or key in NOTES:
                self.warn(kp, NOTES.get(key, _PLUMBING))
            else:
                self.unknown(kp, key, _MONITOR_NODE_KEYS)

    def _node(self, node: str, params: Mapping[str, Any], path: str) -> None:
        here = [(p, s) for p, s in self._sources if s.node == node]
        claimed: set[str] = set()
        known: set[str] = set()
        # node-level fields
        for part, src in here:
            fs = self._fields[part.key]
            names = [k for k, s in fs.items() if s is src] if src.namespace is None else []
            known.update(names)
            for name in names:
                if name in params:
                    self.put(part.key, name, params[name], f"{path}.{name}", f"{path}.{name}")
                    claimed.add(name)
        # plugin namespaces, grouped by the list that selects them
        groups: dict[tuple[tuple[str, ...], str | None, bool], list] = {}
        for part, src in here:
            if src.namespace is not None:
                groups.setdefault((src.listed_by, src.namespace if not src.listed_by else None, src.by_type),
                                  []).append((part, src))
        listed_all: dict[str, str] = {}     # namespace -> list key naming it
        for (listed_by, fixed_ns, by_type), members in groups.items():
            list_key = next((k for k in listed_by if k in params), None)
            if list_key is not None:
                names = self._names(params[list_key], f"{path}.{list_key}")
                self.used_leaves[f"{path}.{list_key}"] = params[list_key]
                claimed.add(list_key)
                for k in listed_by:
                    known.add(k)
            else:
                names = list(_DEFAULT_PLUGINS.get(node, ())) if by_type else [fixed_ns or members[0][1].namespace]
            for n in names:
                listed_all.setdefault(n, list_key or "")
            if by_type and node in _DEFAULT_PLUGINS:
                self._layers(node, path, names, members, params, claimed)
                continue
            if by_type:
                self._typed(path, names, members, params, claimed)
                continue
            if list_key is not None and len(names) > 1:
                self.warn(f"{path}.{list_key}", f"{len(names)} plugins listed ({', '.join(names)}); the first, "
                                                f"{names[0]}, runs")
            if not names:
                continue
            self._namespace(path, names[0], members, params, claimed, required=list_key is not None)
        # everything else at node level
        for key, value in params.items():
            if key in claimed:
                continue
            kpath = f"{path}.{key}"
            if isinstance(value, Mapping) and "plugin" in value:
                by = listed_all.get(key)
                kind = value.get("plugin")
                if by is None:
                    lists = [k for k, v in params.items() if isinstance(v, (list, str)) and k not in claimed
                             and key in (v if isinstance(v, list) else str(v).split())]
                    if lists:
                        self.warn(kpath, _LISTED_NOT_READ.get(lists[0], f"plugin {kind} (listed by {lists[0]}) is "
                                                                        "not modelled; not run"))
                    else:
                        self.warn(kpath, f"not listed in any plugins list of {node}: Nav2 does not load it, "
                                         "nor does gpp_sim")
                else:
                    self.warn(kpath, f"listed by {by} after the first; only the first runs")
            elif node == "global_costmap" and key in _GLOBAL_FROM_MAP:
                self.warn(kpath, _GLOBAL_FROM_MAP[key])
            elif isinstance(value, Mapping):
                self.warn(kpath, "not modelled; its keys are not read")
            else:
                self.not_used(kpath, key, known)

    def _namespace(self, path: str, ns: str, members, params, claimed, *, required: bool) -> None:
        """Read plugin namespace ``ns`` for the parts of ``members`` whose type it is."""
        npath = f"{path}.{ns}"
        if ns not in params:
            if required and members[0][1].types is not None and members[0][1].fallback:
                self.warn(npath, f"no block for the listed plugin {ns}; {members[0][1].fallback} runs")
            return
        block = params[ns]
        claimed.add(ns)
        plugin = self._plugin(block, npath) if members[0][1].types is not None else None
        cls_name = _plugin_class(plugin) if plugin else None
        readers = [(p, s) for p, s in members if s.types is None or cls_name in s.types]
        if not readers:
            fallback = next((s.fallback for _, s in members if s.fallback), "the project's default")
            self.warn(npath, f"plugin {plugin} is not available here; {fallback} runs instead; its keys are not read")
            return
        for part, src in readers:
            if plugin:
                self.matched[part.key] = (plugin, src.types[cls_name])
        custom = [p for p, _ in readers if p.reader is not None]
        if custom:
            self._custom_block(npath, block, custom[0])
            return
        self._block(npath, block, readers)

    def _custom_block(self, npath: str, block: Mapping[str, Any], part: Part) -> None:
        """A plugin that reads its nested block itself (DWB, MPPI): every leaf is recorded with the
        value used, or reported with the reader's message."""
        if not isinstance(block, Mapping):
            raise self.error(npath, f"expected a mapping (the plugin's parameters), got {kind_of(block)}")
        told: dict[str, list[str]] = {}
        obj, used = part.reader(dict(block), f"{self.source}: {npath}",
                                lambda key, text: told.setdefault(key, []).append(text))
        self.custom[part.key] = obj
        self._custom_blocks[part.key] = block
        for key, value in _leaves_of(block):
            path = f"{npath}.{key}"
            heads = [k for k in told if key == k or key.startswith(k + ".")]
            for k in heads:
                for text in told.pop(k):
                    self.warn(path if k == key else f"{npath}.{k}", text)
            if key in used:
                self.used_leaves[path] = list(used[key]) if isinstance(used[key], tuple) else used[key]
            elif not heads:
                self.warn(path, "not read by the plugin")
        for k, texts in told.items():
            for text in texts:
                self.warn(f"{npath}.{k}" if k else npath, text)

    def _block(self, npath: str, block: Mapping[str, Any], readers) -> None:
        """A plugin block's keys into the parts reading it; the rest reported."""
        fields_of = {}
        scan_of = {}
        for part, src in readers:
            for name, s in self._fields[part.key].items():
                if s is src:
                    (scan_of if name in src.scan_fields else fields_of).setdefault(name, []).append(part)
        if "plugin" in block:
            self.used_leaves[f"{npath}.plugin"] = block["plugin"]
        sources: list[str] = []
        if scan_of and "observation_sources" in block:
            sources = self._names(block["observation_sources"], f"{npath}.observation_sources")
            self.used_leaves[f"{npath}.observation_sources"] = block["observation_sources"]
            if len(sources) > 1:
                self.warn(f"{npath}.observation_sources", f"{len(sources)} sources listed; the first, {sources[0]}, "
                                                          "is the simulated lidar scan, the others are not read")
        for key, value in block.items():
            kpath = f"{npath}.{key}"
            if key in ("plugin", "observation_sources") or f"{npath}.{key}" in self.used_leaves:
                continue
            if key in fields_of:
                for part in fields_of[key]:
                    self.put(part.key, key, value, kpath, kpath)
            elif sources and key == sources[0]:
                if not isinstance(value, Mapping):
                    raise self.error(kpath, f"expected a mapping (observation source), got {kind_of(value)}")
                for skey, svalue in value.items():
                    spath = f"{kpath}.{skey}"
                    if skey in scan_of:
                        for part in scan_of[skey]:
                            self.put(part.key, skey, svalue, spath, spath)
                    else:
                        self.not_used(spath, skey, scan_of)
            elif key in sources:
                self.warn(kpath, "observation source not simulated (the one lidar scan is the first source)")
            elif isinstance(value, Mapping):
                self.warn(kpath, "not modelled; its keys are not read")
            else:
                self.not_used(kpath, key, set(fields_of) | set(scan_of))

    def _typed(self, path: str, names: list[str], members, params, claimed) -> None:
        """Each listed plugin read by the parts whose types include its class (behaviours and the like)."""
        for ns in names:
            if ns not in params:
                continue
            npath = f"{path}.{ns}"
            plugin = self._plugin(params[ns], npath)
            cls_name = _plugin_class(plugin)
            readers = [(p, s) for p, s in members if cls_name in (s.types or {})]
            claimed.add(ns)
            if not readers:
                self.warn(npath, f"plugin {plugin} is not modelled; not run")
                continue
            for part, src in readers:
                self.matched[part.key] = (plugin, src.types[cls_name])
            self._block(npath, params[ns], readers)

    def _layers(self, node: str, path: str, names: list[str], members, params, claimed) -> None:
        """A cost map's ``plugins``: each listed layer read by the part modelling its type."""
        kinds: list[str] = []
        for ns in names:
            npath = f"{path}.{ns}"
            if ns not in params:
                kinds.append({"static_layer": "static", "inflation_layer": "inflation"}.get(ns, "obstacle")
                             if ns in _DEFAULT_PLUGINS.get(node, ()) else "")
                if not kinds[-1]:
                    self.warn(npath, "listed in plugins with no block (no plugin type); not run")
                continue
            block = params[ns]
            claimed.add(ns)
            plugin = self._plugin(block, npath)
            cls_name = _plugin_class(plugin)
            kind = LAYER_KINDS.get(cls_name)
            readers = [(p, s) for p, s in members if cls_name in (s.types or {})]
            if kind is None:
                self.warn(npath, f"layer plugin {plugin} is not simulated; the cost map runs without it")
                continue
            if kind in kinds:
                self.warn(npath, f"a second {kind} layer is not simulated; only the first runs")
                continue
            if cls_name == "VoxelLayer":
                self.warn(f"{npath}.plugin", "nav2_costmap_2d::VoxelLayer is read as an ObstacleLayer: a 2-D scan "
                                             "sees one height")
            if kind == "static" and node == "local_costmap":
                self.warn(npath, "a static layer in the local cost map is not simulated; not run")
                continue
            if kind != "obstacle" and "enabled" in block:     # the obstacle layer's enabled is its own field
                self.used_leaves[f"{npath}.enabled"] = block["enabled"]
                if block["enabled"] is False:
                    self.warn(npath, f"the {kind} layer is disabled (enabled: false): not run")
                    continue
                if block["enabled"] is not True:
                    raise self.error(f"{npath}.enabled", f"expected true or false, got {kind_of(block['enabled'])}")
            kinds.append(kind)
            for part, _src in readers:
                self.matched[part.key] = (plugin, kind)
            self._block(npath, block, readers)
        self.layers[node] = tuple(k for k in kinds if k)
        for kind in ("static", "inflation"):
            if node == "global_costmap" and kind not in self.layers[node]:
                self.warn(f"{path}.plugins", f"no {kind} layer loaded: the global cost map is the map's inflated "
                                             f"cost map here (the MuJoCo world is built from it), so it runs anyway")

    # ---- build
    def build(self) -> SimConfig:
        built: dict[str, Any] = {}
        config: dict[str, Any] = {}
        for part in self.parts:
            built[part.key] = self.custom[part.key] if part.key in self.custom else self._build_part(part)
        gname, gmatch, _ = self._registry("planner", SimParams.planner)
        cname, cmatch, ckey = self._registry("controller", SimParams.controller)
        g_layers = self.layers.get("global_costmap", GLOBAL_COSTMAP.layers)
        l_layers = self.layers.get("local_costmap", LOCAL_COSTMAP.layers)
        g_update = replace(built["global_update"], layers=g_layers, obstacle_layer=built["global_obstacle_layer"])
        l_update = replace(built["local_update"], layers=l_layers, obstacle_layer=built["local_obstacle_layer"])
        gc, pc, rp = built["goal_checker"], built["progress_checker"], built["replan"]
        checker = {key: _plugin_class(self.matched[key][0]) if key in self.matched else default
                   for key, (_, default) in _CHECKERS.items()}
        behavior = replace(built["behavior_server"], backup=built["behavior_backup"],
                           drive_on_heading=built["behavior_drive_on_heading"])
        navigator = built["navigator"] = replace(built["navigator"], behavior_server=behavior)
        sim = replace(built["sim"], planner=gname, controller=cname, xy_goal_tolerance=gc.xy_goal_tolerance,
                      yaw_goal_tolerance=gc.yaw_goal_tolerance, required_movement_radius=pc.required_movement_radius,
                      movement_time_allowance=pc.movement_time_allowance,
                      goal_checker_plugin=checker["goal_checker"],
                      goal_checker_stateful=gc.stateful, path_length_tolerance=gc.path_length_tolerance,
                      xy_goal_tolerance_buffer=gc.xy_goal_tolerance_buffer,
                      symmetric_yaw_tolerance=gc.symmetric_yaw_tolerance,
                      trans_stopped_velocity=gc.trans_stopped_velocity, rot_stopped_velocity=gc.rot_stopped_velocity,
                      progress_checker_plugin=checker["progress_checker"],
                      required_movement_angle=pc.required_movement_angle, replan_distance=rp.replan_distance,
                      max_replans=rp.max_replans, navigator=navigator, global_costmap=g_update,
                      local_costmap=l_update, local_costmap_costs=built["local_costmap"],
                      velocity_smoother=built["velocity_smoother"], collision_monitor=self.collision_monitor)
        # the goal checker owns the tolerances; the controller reads them from it at run time
        built["controller"] = replace(built["controller"], controller_frequency=sim.controller_frequency)
        ps = built["planner_server"]
        planner = PlannerConfig(name=gname, params=built["planner"], tolerance=ps.tolerance, use_astar=ps.use_astar,
                                plugin=gmatch)
        if ckey != "controller":          # DWB / MPPI: the controller server's rate, the goal checker's tolerances
            own = self.values[ckey]
            fix = {"controller_frequency": sim.controller_frequency}
            block_keys = {k for k, _ in _leaves_of(self._custom_blocks.get(ckey, {}))}
            for k in ("xy_goal_tolerance", "yaw_goal_tolerance"):
                if hasattr(built[ckey], k) and k not in own and k not in block_keys:
                    fix[k] = getattr(gc, k)
            built[ckey] = replace(built[ckey], **{k: v for k, v in fix.items() if hasattr(built[ckey], k)})
        controller = ControllerConfig(name=cname, params=built[ckey], plugin=cmatch)
        explicit = frozenset(f"{_ALIAS.get(p, p)}.{k}" for p, vals in self.values.items() for k in vals)
        built.update(sim=sim, global_update=g_update, local_update=l_update)
        for part in self.parts:       # the values used, after the parts' objects are put together
            obj, vals = built[part.key], self.values[part.key]
            skip = ()
            if part.key in _CHECKERS:     # the other checker plugin's keys: the running plugin never declares them
                declared = {f.name for f in fields(_CHECKERS[part.key][0][checker[part.key]].params_type)}
                skip = [name for name in self._fields[part.key] if name not in declared]
            for name in skip:
                if name in vals:
                    self.warned.append((vals[name][3], vals[name][2],
                                        f"not read: {checker[part.key]} does not declare it"))
            for name, src in self._fields[part.key].items():
                if name in skip:
                    continue
                value = getattr(obj, name)
                config[vals[name][2] if name in vals else src.canonical(name)] = \
                    [list(p) for p in value] if name == "footprint" and value else \
                    list(value) if isinstance(value, tuple) else value
        config.update(self.used_leaves)
        msgs = tuple({"path": p, "message": m} for _, p, m in self.warned)
        texts = tuple(f"{s}: {p}: {m}" if p else f"{s}: {m}" for s, p, m in self.warned)
        return SimConfig(global_costmap=built["global_costmap"], local_costmap=built["local_costmap"],
                         planner=planner, controller=controller, goal_checker=gc, progress_checker=pc, replan=rp,
                         sim=sim, world=built["world"], pool=built["pool"], parts=built, config=config,
                         parameter_warnings=msgs, warnings=texts, explicit=explicit)

    def _registry(self, role: str, default: str) -> tuple[str, str | None, str]:
        """(registry name, plugin type, part key) of what runs as ``role``: the part whose plugin matched,
        else the flat ``planner`` / ``controller`` key (its part: the one whose types name it), else the default."""
        cast = [p for p in self.parts if p.role == role]
        chosen = self.values["sim"].get(role)
        for part in cast:    # the file's plugin, unless a command-line option names another
            if part.key in self.matched and not (chosen is not None and chosen[3] == "options"
                                                 and chosen[0] != self.matched[part.key][1]):
                plugin, name = self.matched[part.key]
                return name, plugin, part.key
        name = default
        sim_vals = self.values["sim"]
        if role in sim_vals:
            value, path, _, source = sim_vals[role]
            if not isinstance(value, str):
                raise ConfigError(f"{source}: {path}: expected a string ({role} name), got {kind_of(value)}")
            if role == "planner":
                from ..planner import PLANNERS

                if value not in PLANNERS:
                    raise ConfigError(f"{source}: {path}: {_unknown_name('planner', value, PLANNERS)}")
            name = value
        owner = next((p.key for p in cast for s in p.sources if name in (s.types or {}).values()), cast[0].key)
        return name, None, owner

    def _build_part(self, part: Part):
        vals = self.values[part.key]
        raw = {k: v[0] for k, v in vals.items()}
        paths = {k: v[1] for k, v in vals.items()}
        sources = {v[3] for v in vals.values()}
        source = sources.pop() if len(sources) == 1 else self.source
        fixed = {}
        if part.base is not None:
            readable = readable_fields(part.cls)
            raw = {**{k: v for k, v in part.base.__dict__.items() if k in readable}, **raw}
            fixed = {k: v for k, v in part.base.__dict__.items() if k not in readable}
        if part.cls is SimParams:     # nested objects are the other parts'; filled in build()
            fixed = {"navigator": NavigatorParams(), "global_costmap": GLOBAL_COSTMAP, "local_costmap": LOCAL_COSTMAP}
        for rule in part.rules:
            if rule.field in raw:
                try:
                    value = coerce(raw[rule.field], readable_fields(part.cls)[rule.field])
                except ValueError:
                    continue     # read_dataclass names the type error
                out = rule.check(value)
                if out is not None:
                    raw[rule.field] = out[0]
                    self.warned.append((vals[rule.field][3], paths[rule.field], out[1]))
        return read_dataclass(part.cls, raw, source=source, paths=paths, fixed=fixed)


#: Part keys as the former ``SimConfig.given`` components.
_ALIAS = {"planner_server": "planner"}


def _unknown_name(what: str, name: str, known: Iterable[str]) -> str:
    known = list(known)
    close = difflib.get_close_matches(name, known, n=1, cutoff=0.5)
    hint = f"did you mean {close[0]}? " if close else ""
    return f"unknown {what} {name!r}; {hint}choose one of {', '.join(known)}"


def did_you_mean(what: str, name: str, known: Iterable[str]) -> ConfigError:
    """A ConfigError for an unknown name, suggesting the closest known one."""
    return ConfigError(_unknown_name(what, name, known))


def _is_nav2(doc: Mapping[str, Any]) -> bool:
    for key, value in doc.items():
        if key in UNMODELLED_NODES or key in ("global_costmap", "local_costmap", "planner_server",
                                              "controller_server", "behavior_server", "bt_navigator", "gpp_sim"):
            return True
        if isinstance(value, Mapping) and (ROS in value or any(isinstance(v, Mapping) and ROS in v
                                                                for v in value.values())):
            return True
    return False


def _read(doc: Any, reader: _Reader) -> None:
    if doc is None:
        return
    if not isinstance(doc, Mapping):
        raise ConfigError(f"{reader.source}: a parameter file must be a mapping (Nav2 nodes or name: value), "
                          f"got {kind_of(doc)}")
    if _is_nav2(doc):
        reader.read_nav2(doc)
    else:
        reader.read_flat(doc)


def load_config(path: str | os.PathLike | None = None, *, overrides: Mapping[str, Any] | None = None,
                defaults: Mapping[str, Any] | None = None, source: str | None = None,
                extra_parts: tuple[Part, ...] = ()) -> SimConfig:
    """Read a parameter file (Nav2 or flat) into one SimConfig: ``defaults`` (flat, e.g. a
    scenario's ``params``) first, then the file, then ``overrides`` (flat, command-line options).
    Each warning is also issued as a :class:`ParameterWarning` (the CLI prints one line each).
    ``extra_parts``: parts read beside :func:`parts` (to try a declaration before adding it there)."""
    reader = _Reader("scenario params", extra_parts)
    if defaults:
        _read(dict(defaults), reader)
    if path is not None:
        reader.source = source or str(path)
        _read(read_yaml(path, what="parameter file"), reader)
    if overrides:
        reader.source = "options"
        _read(dict(overrides), reader)
    reader.source = source or (str(path) if path is not None else "parameters")
    return _built(reader)


def config_from_mapping(values: Mapping[str, Any] | None, *, source: str = "parameters",
                        extra_parts: tuple[Part, ...] = ()) -> SimConfig:
    """The SimConfig of an in-memory mapping (Nav2 or flat), e.g. a scenario's ``params``."""
    reader = _Reader(source, extra_parts)
    _read(dict(values or {}), reader)
    return _built(reader)


def _built(reader: _Reader) -> SimConfig:
    config = reader.build()
    for text in config.warnings:
        warnings.warn(text, ParameterWarning, stacklevel=3)
    return config


#: Order in which a part's value wins in the flat view (the local cost map's never does).
_FLAT_ORDER = ("global_costmap", "planner", "planner_server", "controller", "goal_checker", "progress_checker",
               "replan", "navigator", "sim", "world", "pool")


def flat_values(path: str | os.PathLike | None) -> dict[str, Any]:
    """A parameter file as one flat ``name: value`` dict of the values it sets (for ``bench``, whose
    parts each take the keys they know); a Nav2 file's local cost map values never become the global ones."""
    if path is None:
        return {}
    reader = _Reader(str(path))
    _read(read_yaml(path, what="parameter file"), reader)
    config = _built(reader)
    out: dict[str, Any] = {}
    for key in _FLAT_ORDER:
        obj = config.parts[key]
        for name in reader.values[key]:
            out.setdefault(name, getattr(obj, name))
    if "planner" in reader.matched:
        out.setdefault("planner", config.planner.name)
    return out
