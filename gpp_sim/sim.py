"""A closed-loop run's settings and result, and :func:`run` (one :class:`gpp_sim.episode.Episode`).

Physics runs at the model's timestep (or ``physics_timestep``); the controller runs every
``round(1 / (controller_frequency * timestep))`` physics steps, which must be a whole number
(checked). Localisation is the simulated base pose, or wheel odometry integrated from the
encoders (which drifts with wheel slip as real odometry does). The perception cost maps
(:class:`Costmaps`) fold the scans in on their own schedules. Everything is driven by simulated
time and seeded noise, so the same scenario and seed give the same trajectory bit for bit.
The MuJoCo world is :class:`gpp_sim.world.sim_world.SimWorld` (re-exported here).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from .nav.checkers import angle_diff
from .nav.collision_monitor import CollisionMonitorParams
from .map.costmap import CostmapParams
from .errors import ConfigError
from .map.footprint import convex_fill_cells, footprint_from_radius
from .nav.goal_checkers import DEFAULT_GOAL_CHECKER
from .nav.layers import GLOBAL_COSTMAP, LOCAL_COSTMAP, GlobalCostmap, LayeredCostmapParams, LocalCostmap
from .param_reader import read_dataclass
from .metrics import MetricsParams
from .nav.navigator import NavigatorParams
from .world.robot import DiffDriveSpec
from .nav.velocity_smoother import VelocitySmootherParams
from .world.sim_world import CLEARANCE_REACH_M, SimWorld, check_pose_on_map, contact_guard  # noqa: F401 (re-exported)

STATUSES = ("arrived", "collision", "timeout", "no_plan", "stuck")
LOCALIZATION = ("ground_truth", "odometry")


@dataclass(frozen=True)
class SimParams:
    """Closed-loop settings; names follow Nav2's controller server where it has one."""

    planner: str = "gpp"
    controller: str = "regulated_pure_pursuit"
    controller_frequency: float = 20.0
    physics_timestep: float | None = None      # None: the model's own timestep
    max_time: float | None = None              # None: 2 x (plan length / desired speed) + 30 s (perception: 3 x + 120 s)
    xy_goal_tolerance: float = DEFAULT_GOAL_CHECKER.xy_goal_tolerance    # the goal checker's (its one owner)
    yaw_goal_tolerance: float = DEFAULT_GOAL_CHECKER.yaw_goal_tolerance
    required_movement_radius: float = 0.5      # progress checker (SimpleProgressChecker)
    movement_time_allowance: float = 10.0
    # the controller server's checker plugins (nav2_controller) and their other keys, Nav2 main's defaults
    goal_checker_plugin: str = "SimpleGoalChecker"           # or StoppedGoalChecker
    goal_checker_stateful: bool = True
    path_length_tolerance: float = 1.0
    xy_goal_tolerance_buffer: float = 0.0
    symmetric_yaw_tolerance: bool = False
    trans_stopped_velocity: float = 0.25                     # StoppedGoalChecker's
    rot_stopped_velocity: float = 0.25
    progress_checker_plugin: str = "SimpleProgressChecker"   # or PoseProgressChecker
    required_movement_angle: float = 0.5                     # PoseProgressChecker's (rad)
    replan_distance: float = 0.5               # replan when this far from the plan (m)
    max_replans: int = 20
    localization: str = "ground_truth"
    lidar: bool = True
    lidar_frequency: float = 5.0
    seed: int = 0
    settle_time: float = 0.3                   # zero command after arrival, then final errors
    goal_settle_timeout: float = 2.0           # within tolerance this long counts as arrived
    navigator: NavigatorParams = NavigatorParams()
    global_costmap: LayeredCostmapParams = GLOBAL_COSTMAP
    local_costmap: LayeredCostmapParams = LOCAL_COSTMAP
    local_costmap_costs: CostmapParams | None = None   # the local cost map's inflation; None: the global one's
    velocity_smoother: VelocitySmootherParams = VelocitySmootherParams()   # between the controller and the wheels
    collision_monitor: CollisionMonitorParams | None = None    # after the smoother, when a file enables it

    def __post_init__(self) -> None:
        for name in ("goal_settle_timeout", "controller_frequency", "xy_goal_tolerance", "yaw_goal_tolerance", "required_movement_radius",
                     "movement_time_allowance", "replan_distance", "lidar_frequency"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
                raise ConfigError(f"{name} must be a number > 0, got {v!r}")
        for name in ("physics_timestep", "max_time"):
            v = getattr(self, name)
            if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v)
                                  or v <= 0):
                raise ConfigError(f"{name} must be a number > 0 (or null), got {v!r}")
        if self.localization not in LOCALIZATION:
            raise ConfigError(f"localization must be one of {', '.join(LOCALIZATION)}, got {self.localization!r}")
        if not isinstance(self.max_replans, int) or self.max_replans < 0:
            raise ConfigError(f"max_replans must be an integer >= 0, got {self.max_replans!r}")
        if not isinstance(self.settle_time, (int, float)) or not 0 <= self.settle_time <= 10:
            raise ConfigError(f"settle_time must lie in [0, 10] s, got {self.settle_time!r}")

        self.make_goal_checker()        # the plugin names and their values, checked here
        self.make_progress_checker()
        if self.collision_monitor is not None and not self.lidar:
            raise ConfigError("the collision monitor reads the lidar scan: set lidar: true, or leave the "
                              "collision_monitor node out of the parameter file")
        if self.navigator.perception and not self.lidar:
            raise ConfigError("perception needs the lidar: set lidar: true, or perception: false for the "
                              "ground-truth loop")

    def make_goal_checker(self):
        """The controller server's goal checker (the one owner of the goal tolerances at run time)."""
        from .nav.goal_checkers import make_goal_checker

        # every key; the plugin's parameters take the ones it declares
        values = {"xy_goal_tolerance": self.xy_goal_tolerance, "yaw_goal_tolerance": self.yaw_goal_tolerance,
                  "stateful": self.goal_checker_stateful, "path_length_tolerance": self.path_length_tolerance,
                  "xy_goal_tolerance_buffer": self.xy_goal_tolerance_buffer,
                  "symmetric_yaw_tolerance": self.symmetric_yaw_tolerance,
                  "trans_stopped_velocity": self.trans_stopped_velocity,
                  "rot_stopped_velocity": self.rot_stopped_velocity}
        return make_goal_checker(self.goal_checker_plugin, values, source="goal checker")

    def make_progress_checker(self):
        """The controller server's progress checker."""
        from .nav.progress_checkers import make_progress_checker

        values = {"required_movement_radius": self.required_movement_radius,
                  "movement_time_allowance": self.movement_time_allowance,
                  "required_movement_angle": self.required_movement_angle}
        return make_progress_checker(self.progress_checker_plugin, values, source="progress checker")

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any], *, source: str = "parameters") -> "SimParams":
        """Flat keys for the loop, the navigator and both cost maps' obstacle layers; ``global_costmap``
        / ``local_costmap`` may be mappings of their update settings, ``velocity_smoother`` of the
        smoother's."""
        fixed: dict[str, Any] = {"navigator": NavigatorParams.from_mapping(values, source=source)}
        for key, base in (("global_costmap", GLOBAL_COSTMAP), ("local_costmap", LOCAL_COSTMAP)):
            sub = values.get(key, {})
            if not isinstance(sub, Mapping):
                raise ConfigError(f"{source}: {key} must be a mapping of its settings")
            flat = {k: v for k, v in values.items() if not isinstance(v, Mapping)}
            fixed[key] = LayeredCostmapParams.from_mapping({**{k: v for k, v in flat.items() if k not in
                                                               ("update_frequency", "width", "height", "resolution",
                                                                "rolling_window")}, **sub},
                                                           source=f"{source}: {key}", base=base)
        smoother = values.get("velocity_smoother")
        if smoother is not None:
            if not isinstance(smoother, Mapping):
                raise ConfigError(f"{source}: velocity_smoother must be a mapping of its settings")
            fixed["velocity_smoother"] = VelocitySmootherParams.from_mapping(smoother,
                                                                             source=f"{source}: velocity_smoother")
        return read_dataclass(cls, values, source=source, fixed=fixed)


@dataclass
class RunResult:
    """Outcome of one closed-loop run (the DESIGN.md ``run`` JSON keys, and more)."""

    status: str
    controller: str = ""                       # the controller that ran (registry name: regulated_pure_pursuit | dwb | mppi)
    collisions: int = 0
    sim_time_s: float = 0.0
    wall_time_s: float = 0.0
    real_time_factor: float = 0.0
    planning_time_s: float = 0.0
    planning_time_total_s: float = 0.0         # every plan of the run, the first included
    plans: int = 0                             # how many plans that is
    path_length_m: float = 0.0
    travelled_m: float = 0.0
    final_position_error_m: float = math.nan
    final_yaw_error_rad: float = math.nan
    min_clearance_m: float = math.nan          # whole body to the nearest wall; null if none came within reach
    collision_part: str | None = None          # robot geom of the first collision (e.g. "left_wheel")
    collision_geom: str | None = None          # world geom it touched (e.g. "wall_17", "floor")
    collided_with: str | None = None           # map | obstacle | actor, for a collision
    replans: int = 0
    recoveries: int = 0
    recovery_kinds: dict = field(default_factory=dict)   # kind -> count
    min_actor_distance_m: float = math.nan     # robot body to the nearest actor (exact within 1 m)
    events: list = field(default_factory=list)            # [t, kind, text]: replans, recoveries, ...
    cross_track_error_median_m: float = math.nan
    cross_track_error_p95_m: float = math.nan
    physics_steps: int = 0
    message: str = ""
    trajectory: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)), repr=False)  # t, x, y, yaw
    plan_poses: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)), repr=False)
    cross_track: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)  # per control step (m)
    metrics: dict = field(default_factory=dict)   # crowd-navigation metrics (gpp_sim.metrics.compute_metrics)
    output_errors: list = field(default_factory=list, repr=False)  # video/log failures, reported after the run

    @property
    def ok(self) -> bool:
        return self.status == "arrived"

    def to_json(self) -> dict[str, Any]:
        out = {}
        for f in fields(self):
            k, v = f.name, getattr(self, f.name)
            if k in ("trajectory", "plan_poses", "cross_track", "output_errors"):
                continue
            if isinstance(v, float) and not math.isfinite(v):
                v = None
            elif k == "metrics":
                v = {mk: None if isinstance(mv, float) and not math.isfinite(mv) else mv for mk, mv in v.items()}
            out[k] = v
        return out


class _Odometry:
    """Dead reckoning from wheel encoder angles (midpoint integration)."""

    def __init__(self, pose, enc, drive: DiffDriveSpec):
        self.x, self.y, self.yaw = (float(v) for v in pose)
        self.enc = np.array(enc, dtype=np.float64)
        self.r, self.b = drive.wheel_radius, drive.wheel_separation

    def update(self, enc) -> tuple[float, float, float]:
        enc = np.asarray(enc, dtype=np.float64)
        dl, dr = (enc - self.enc) * self.r
        self.enc = enc.copy()
        ds, dth = 0.5 * (dl + dr), (dr - dl) / self.b
        mid = self.yaw + 0.5 * dth
        self.x += ds * math.cos(mid)
        self.y += ds * math.sin(mid)
        self.yaw = angle_diff(self.yaw + dth, 0.0)
        return self.x, self.y, self.yaw


def _costmap_footprint(params) -> np.ndarray:
    """The footprint a Nav2 cost map with these parameters uses: ``footprint``, else
    makeFootprintFromRadius(``robot_radius``)."""
    if params.footprint is not None:
        return np.asarray(params.footprint, dtype=np.float64)
    return footprint_from_radius(params.robot_radius)


class Costmaps:
    """The perception cost maps and their schedule: scans are buffered as they come (costmap_2d's
    ObservationBuffer: the newest one, or those within ``observation_persistence`` of it) and the
    buffer is folded into the global (``global_costmap.update_frequency``) and local cost maps
    when each is due."""

    def __init__(self, world: SimWorld, params: SimParams):
        static = world.planner_costmap      # Nav2's static layer: unknown cells as the map says
        self.footprint = world.footprint
        local_costs = params.local_costmap_costs or static.params
        # what each cost map's footprint clearing clears: its own footprint as Costmap2DROS makes it
        # (``footprint``, else the 16-point circle of ``robot_radius``), not the drive's polygon
        self.clearing = {"global": _costmap_footprint(static.params), "local": _costmap_footprint(local_costs)}
        self.global_cm = GlobalCostmap(world.planner_static_layer, static.frame, static.params,
                                       params.global_costmap, inflated=static.cost)
        self.local = LocalCostmap(local_costs, params.local_costmap)
        self.persistence = max(params.global_costmap.obstacle_layer.observation_persistence,
                               params.local_costmap.obstacle_layer.observation_persistence)
        self.observations: list = []       # the buffer, oldest first
        self._next_global = 0.0
        self._next_local = 0.0

    def add_scan(self, scan) -> None:
        """Buffer ``scan`` and drop the ones it makes stale."""
        keep = self.observations if self.persistence > 0 else []
        self.observations = [s for s in keep if scan.time - s.time <= self.persistence] + [scan]

    def update(self, t: float, pose) -> None:
        """Queue the buffer's fold into the cost maps that are due (each runs when first read:
        :class:`gpp_sim.nav.layers.GlobalCostmap`'s ``defer``)."""
        pose = (float(pose[0]), float(pose[1]), float(pose[2]))
        if t >= self._next_local - 1e-9:
            self._next_local = t + 1.0 / self.local.update_params.update_frequency
            self.local.defer(self._buffer(self.local), pose, self._clearing("local", pose))
        if t >= self._next_global - 1e-9:
            self._next_global = t + 1.0 / self.global_cm.update_params.update_frequency
            self.global_cm.defer(self._buffer(self.global_cm), self._clearing("global", pose))

    def _clearing(self, which: str, pose):
        """The footprint cells ``which`` cost map clears at ``pose``, as a function of its frame."""
        polygon = self.clearing[which]
        return lambda frame: convex_fill_cells(frame, polygon, pose)

    def _buffer(self, costmap) -> list:
        """The scans ``costmap``'s own obstacle layer keeps: the newest, or those within its persistence."""
        keep = costmap.update_params.obstacle_layer.observation_persistence
        if not self.observations:
            return []
        newest = self.observations[-1].time
        return [s for s in self.observations if newest - s.time <= keep] if keep > 0 else self.observations[-1:]


def run(world: SimWorld, start, goal, *, params: SimParams = SimParams(),
        planner_params: Mapping[str, Any] | None = None, controller_params: Mapping[str, Any] | None = None,
        logger=None, video=None, on_progress: Callable[[float, float], None] | None = None,
        observers: Sequence[Any] = (), metrics_params: MetricsParams = MetricsParams()) -> RunResult:
    """Drive the robot from ``start`` to ``goal`` (x, y, yaw) and report what happened: one
    :class:`gpp_sim.episode.Episode` from reset to its end.

    The world's obstacles and actors (:meth:`SimWorld.with_scene`) are in the physics and seen
    by the lidar, never in the map. ``logger`` (a ``RerunLogger``), ``video`` (a
    ``VideoRecorder``, finished here with the final state) and ``on_progress(sim_time,
    remaining_m)`` become observers (:mod:`gpp_sim.observers.adapters`) after ``observers``; they only read.
    ``planner_params`` / ``controller_params``: the typed objects (PlannerParams, the
    controller's params dataclass) as the CLI builds them, or flat mappings whose known keys are taken.
    ``RunResult.metrics``: :func:`gpp_sim.metrics.compute_metrics` of the states recorded at
    each control period (``metrics_params``: its thresholds).
    """
    from .episode import Episode
    from .observers.adapters import ProgressObserver, RerunObserver, VideoObserver

    obs = list(observers)
    if logger is not None:
        obs.append(RerunObserver(logger))
    if video is not None:
        obs.append(VideoObserver(video))
    if on_progress is not None:
        obs.append(ProgressObserver(on_progress))
    return Episode(world, params=params, planner_params=planner_params, controller_params=controller_params,
                   observers=obs, metrics_params=metrics_params).run(start, goal)
