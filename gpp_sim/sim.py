"""Closed-loop navigation in MuJoCo: plan, follow with a registered controller, check arrival.

Physics runs at the model's timestep (or ``physics_timestep``); the controller runs
every ``round(1 / (controller_frequency * timestep))`` physics steps, which must be
a whole number (checked). A collision is any contact between a robot collision geom
(chassis, wheels, caster, lidar turret) and any geom that is not the robot's, except
a wheel or the caster on the floor; the chassis or lidar on the floor (tipped over)
is a collision too. One such contact ends the run as ``collision``, naming the robot
part and the world geom. Far from every wall a control period is stepped in one call
(no point of the robot can reach a wall within it; see :func:`contact_guard`).
Localisation is the simulated base pose, or wheel
odometry integrated from the encoders (which drifts with wheel slip as real
odometry does). A Nav2-style goal checker and progress checker end the run;
the robot replans from its pose when it strays farther than ``replan_distance``
from the plan. Everything is driven by simulated time and seeded noise, so the
same scenario and seed give the same trajectory bit for bit.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from .control import make_controller
from .costmap import LETHAL, CostmapParams
from .errors import ConfigError, InputError, InvalidPoseError, MapError, NoPathError
from .footprint import footprint_hits
from .lidar import Lidar, LidarParams
from .maps import OccupancyMap
from .robot import BURGER, DiffDriveSpec, RobotHandles
from .world import (FLOOR_GEOM, WorldParams, build_world_model, check_world_agreement, sim_costmap,
                    usable_cells, wall_geom_ids, wall_rects)

STATUSES = ("arrived", "collision", "timeout", "no_plan", "stuck")
LOCALIZATION = ("ground_truth", "odometry")
CLEARANCE_REACH_M = 0.6      # body clearance is measured up to this distance; farther is reported as null


@dataclass(frozen=True)
class SimParams:
    """Closed-loop settings; names follow Nav2's controller server where it has one."""

    planner: str = "gpp"
    controller: str = "regulated_pure_pursuit"
    controller_frequency: float = 20.0
    physics_timestep: float | None = None      # None: the model's own timestep
    max_time: float | None = None              # None: 2 x (plan length / desired speed) + 30 s
    xy_goal_tolerance: float = 0.05
    yaw_goal_tolerance: float = 0.1
    required_movement_radius: float = 0.5      # progress checker (SimpleProgressChecker)
    movement_time_allowance: float = 10.0
    replan_distance: float = 0.5               # replan when this far from the plan (m)
    max_replans: int = 20
    localization: str = "ground_truth"
    lidar: bool = True
    lidar_frequency: float = 5.0
    seed: int = 0
    settle_time: float = 0.3                   # zero command after arrival, then final errors
    goal_settle_timeout: float = 2.0           # within tolerance this long counts as arrived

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

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any], *, source: str = "parameters") -> "SimParams":
        names = {f.name for f in fields(cls)}
        kwargs = {k: v for k, v in values.items() if k in names}
        try:
            return cls(**kwargs)
        except (ConfigError, TypeError) as exc:
            raise ConfigError(f"{source}: {exc}") from None


@dataclass
class RunResult:
    """Outcome of one closed-loop run (the DESIGN.md ``run`` JSON keys, and more)."""

    status: str
    collisions: int = 0
    sim_time_s: float = 0.0
    wall_time_s: float = 0.0
    real_time_factor: float = 0.0
    planning_time_s: float = 0.0
    path_length_m: float = 0.0
    travelled_m: float = 0.0
    final_position_error_m: float = math.nan
    final_yaw_error_rad: float = math.nan
    min_clearance_m: float = math.nan          # whole body to the nearest wall; null if none came within reach
    collision_part: str | None = None          # robot geom of the first collision (e.g. "left_wheel")
    collision_geom: str | None = None          # world geom it touched (e.g. "wall_17", "floor")
    replans: int = 0
    cross_track_error_median_m: float = math.nan
    cross_track_error_p95_m: float = math.nan
    physics_steps: int = 0
    message: str = ""
    trajectory: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)), repr=False)  # t, x, y, yaw
    plan_poses: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)), repr=False)
    cross_track: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)  # per control step (m)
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
            out[k] = v
        return out


def _angle_diff(a: float, b: float) -> float:
    return (a - b + math.pi) % (2.0 * math.pi) - math.pi


def contact_guard(drive: DiffDriveSpec, reach_m: float, control_period_s: float, *, margin: float = 2.0) -> float:
    """Clearance (m) beyond which no robot point can touch a wall within one control period.

    A point ``reach_m`` from the axle centre moves at most ``r W max(1, 2 reach / b)``
    (wheel radius r, wheel speed limit W, separation b: both wheels forward, or spinning
    on the spot), times ``margin`` for servo overshoot and sliding, plus 5 mm.
    """
    speed = drive.wheel_radius * drive.max_wheel_speed * max(1.0, 2.0 * reach_m / drive.wheel_separation)
    return margin * speed * control_period_s + 0.005


class SimWorld:
    """A map made ready for closed-loop runs: cost map, compiled MuJoCo world, robot handles.

    The cost map is the world's own (:func:`gpp_sim.world.sim_costmap`): walls are exactly
    its lethal cells and no wall face lies within the inscribed radius of a usable cell.
    Build once per map and reuse across runs (``run`` resets the state each time).
    """

    def __init__(self, occ: OccupancyMap, *, costmap_params: CostmapParams = CostmapParams(),
                 world_params: WorldParams = WorldParams(), physics_timestep: float | None = None):
        import mujoco

        self.occ = occ
        self.world_params = world_params
        rects = wall_rects(occ, world_params, costmap_params)
        self.costmap = sim_costmap(occ, world_params, costmap_params, rects=rects)
        if not usable_cells(self.costmap.cost).any():
            raise MapError(f"{occ.source or 'map'}: every free cell lies within the robot's inscribed radius "
                           f"{self.costmap.params.inscribed_radius:g} m of a wall, so nothing is plannable; "
                           "use a map with wider free space or a smaller robot_radius / footprint")
        self.model = build_world_model(occ, world_params, name=Path(occ.source or "world").stem,
                                       costmap_params=costmap_params, rects=rects)
        if physics_timestep is not None:
            self.model.opt.timestep = float(physics_timestep)
        self.handles = RobotHandles.from_model(self.model)
        self.drive = DiffDriveSpec.from_model(self.model)
        m = self.model
        h = self.handles
        self.wall_ids = wall_geom_ids(m)
        self.floor_id = int(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, FLOOR_GEOM))
        # Wall boxes' xy extents for the clearance query (axis-aligned, static).
        pos, size = m.geom_pos[self.wall_ids], m.geom_size[self.wall_ids]
        self._wall_lo = pos[:, :2] - size[:, :2]
        self._wall_hi = pos[:, :2] + size[:, :2]
        self._robot_collide = np.array(sorted(h.collision_geoms), dtype=np.int32)
        # per geom: 0 not the robot's, 1 robot part that may rest on the floor, 2 any other robot part
        kind = np.zeros(m.ngeom, dtype=np.int8)
        kind[list(h.collision_geoms)] = 2
        kind[list(h.wheel_geoms | h.caster_geoms)] = 1
        kind[list(h.robot_geoms - h.collision_geoms)] = -1  # visual only: never in a contact
        self._kind = kind.tolist()
        self.reach_m = self._robot_reach()

    def _robot_reach(self) -> float:
        """Farthest point of any robot collision geom from the axle centre in the floor plane (m)."""
        import mujoco

        m = self.model
        d = mujoco.MjData(m)
        self.handles.set_pose(m, d, 0.0, 0.0, 0.0)
        best = 0.0
        for g in self._robot_collide:
            c, half = m.geom_aabb[g, :3], m.geom_aabb[g, 3:]
            rot = d.geom_xmat[g].reshape(3, 3)
            for sx in (-1, 1):
                for sy in (-1, 1):
                    for sz in (-1, 1):
                        p = d.geom_xpos[g] + rot @ (c + half * (sx, sy, sz))
                        best = max(best, math.hypot(p[0], p[1]))
        return best

    def contacts(self, data) -> tuple[int, tuple[int, int] | None]:
        """(number of collision contacts now, (robot geom, other geom) of the first one)."""
        n = data.ncon
        if not n:
            return 0, None
        kind, floor = self._kind, self.floor_id
        hits, first = 0, None
        for a, b in data.contact.geom[:n].tolist():
            ka, kb = kind[a], kind[b]
            if ka > 0 and kb == 0:
                r, o, k = a, b, ka
            elif kb > 0 and ka == 0:
                r, o, k = b, a, kb
            else:
                continue
            if k == 1 and o == floor:
                continue
            hits += 1
            if first is None:
                first = (r, o)
        return hits, first

    def geom_name(self, g: int) -> str:
        return self.model.geom(int(g)).name or f"geom {int(g)}"

    def check_agreement(self) -> None:
        """Raise ``MapError`` unless no wall face lies within the inscribed radius of a usable cell."""
        check_world_agreement(self.model, self.costmap.cost, self.costmap.frame,
                              self.costmap.params.inscribed_radius, where=self.occ.source or "map")

    @classmethod
    def from_map(cls, map_path: str | Path, params: Mapping[str, Any] | None = None,
                 *, physics_timestep: float | None = None, resolution: float | None = None) -> "SimWorld":
        """``resolution``: cell size of a MovingAI ``.map`` (default 1 m)."""
        params = dict(params or {})
        occ = OccupancyMap.load(map_path, resolution=resolution)
        return cls(occ, costmap_params=CostmapParams.from_mapping(params, source="parameters"),
                   world_params=_world_params(params), physics_timestep=physics_timestep)

    def clearance(self, data, *, reach: float = CLEARANCE_REACH_M) -> float:
        """Smallest distance (m) between any robot collision geom and any wall; ``reach`` if none is closer."""
        import mujoco

        x, y = data.xpos[self.handles.base_body, :2]
        near = np.flatnonzero((self._wall_lo[:, 0] < x + reach) & (self._wall_hi[:, 0] > x - reach)
                              & (self._wall_lo[:, 1] < y + reach) & (self._wall_hi[:, 1] > y - reach))
        best = reach
        for w in self.wall_ids[near]:
            for g in self._robot_collide:
                best = min(best, mujoco.mj_geomDistance(self.model, data, int(g), int(w), reach, None))
        return float(best)


def _world_params(params: Mapping[str, Any]) -> WorldParams:
    return WorldParams.from_mapping(params, source="parameters")


def check_pose_on_map(world: SimWorld, pose, name: str) -> None:
    """Start/goal off the map, or whose footprint (at its yaw) overlaps a wall or lethal cell, or
    whose robot body touches a world geom: InvalidPoseError naming the pose and what it overlaps.
    ``world`` may be anything with ``occ`` alone: then only the centre cell is checked."""
    import mujoco

    if not all(math.isfinite(float(v)) for v in pose):
        raise InvalidPoseError(f"{name} pose {tuple(pose)} is not finite")
    x, y = float(pose[0]), float(pose[1])
    yaw = float(pose[2]) if len(pose) > 2 else 0.0
    f = world.occ.frame
    r, c = f.world_to_cell(x, y)
    if not f.contains(r, c):
        w, h = f.size_m
        raise InvalidPoseError(f"{name} pose ({x:g}, {y:g}) is off the map (x in [{f.origin_x:g}, "
                               f"{f.origin_x + w:g}], y in [{f.origin_y:g}, {f.origin_y + h:g}])")
    cm = getattr(world, "costmap", None)
    if (world.occ.occupied_at(r, c) if cm is None else cm.cost[r, c] == LETHAL):
        raise InvalidPoseError(f"{name} pose ({x:g}, {y:g}) is inside a wall (cell row {r}, col {c})")
    if cm is None:  # only the map so far (a quick check before the world is built)
        return
    desc = f"{name} pose ({x:g}, {y:g}, yaw {yaw:g})"
    polygon = cm.params.footprint or world.drive.footprint
    hits, off = footprint_hits(f, cm.cost == LETHAL, polygon, (x, y, yaw))
    if hits:
        hr, hc = min(hits, key=lambda rc: math.dist(f.cell_to_world(*rc), (x, y)))
        hx, hy = f.cell_to_world(hr, hc)
        raise InvalidPoseError(f"{desc}: the robot footprint overlaps {len(hits)} wall/lethal cells (nearest: row "
                               f"{hr}, col {hc} at ({hx:.3f}, {hy:.3f})); move the pose away from the wall or "
                               "turn it")
    if off:
        raise InvalidPoseError(f"{desc}: the robot footprint reaches off the map edge; move the pose inwards")
    d = mujoco.MjData(world.model)
    world.handles.set_pose(world.model, d, x, y, yaw)
    n, first = world.contacts(d)
    if n:
        raise InvalidPoseError(f"{desc}: the robot's {world.geom_name(first[0])} overlaps "
                               f"{world.geom_name(first[1])}; move the pose away from it")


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
        self.yaw = _angle_diff(self.yaw + dth, 0.0)
        return self.x, self.y, self.yaw


def run(world: SimWorld, start, goal, *, params: SimParams = SimParams(),
        planner_params: Mapping[str, Any] | None = None, controller_params: Mapping[str, Any] | None = None,
        logger=None, video=None, on_progress: Callable[[float, float], None] | None = None) -> RunResult:
    """Drive the robot from ``start`` to ``goal`` (x, y, yaw) and report what happened.

    ``logger`` (a ``RerunLogger``) and ``video`` (a ``VideoRecorder``, finished here
    with the final state) only read the state; ``on_progress(sim_time, remaining_m)`` is called at the control rate.
    ``planner_params`` / ``controller_params``: the typed objects (PlannerParams, the
    controller's params dataclass) as the CLI builds them, or flat mappings whose known keys are taken.
    """
    import mujoco

    from .planner import PlannerParams, make_planner

    wall0 = time.perf_counter()
    start = tuple(float(v) for v in start)
    goal = tuple(float(v) for v in goal)
    check_pose_on_map(world, start, "start")
    check_pose_on_map(world, goal, "goal")
    m = world.model
    dt_phys = float(m.opt.timestep)
    if params.physics_timestep is not None and abs(params.physics_timestep - dt_phys) > 1e-12:
        raise ConfigError(f"physics_timestep {params.physics_timestep:g} s differs from the world's {dt_phys:g} s; "
                          "build the SimWorld with physics_timestep= (it owns the model)")
    ratio = 1.0 / (params.controller_frequency * dt_phys)
    n_sub = int(round(ratio))
    if n_sub < 1 or abs(ratio - n_sub) > 1e-6:
        raise ConfigError(f"control period 1/{params.controller_frequency:g} s is not a whole number of physics "
                          f"steps of {dt_phys:g} s ({ratio:.4f}); choose controller_frequency so that "
                          "1 / (frequency x timestep) is an integer")
    dt_ctrl = n_sub * dt_phys
    guard = contact_guard(world.drive, world.reach_m, dt_ctrl)
    reach = max(CLEARANCE_REACH_M, 2.0 * guard)  # clearance is measured out to here; beyond it counts as far
    h = world.handles
    drive = world.drive
    if isinstance(planner_params, PlannerParams):   # typed, built at the edge (nav2_params.SimConfig)
        planner = make_planner(params.planner, planner_params)
    else:
        names = {f.name for f in fields(PlannerParams)}
        pp = {k: v for k, v in (planner_params or {}).items() if k in names}
        planner = make_planner(params.planner, **pp)
    if controller_params is not None and not isinstance(controller_params, Mapping):
        controller = make_controller(params.controller, controller_params)   # the controller's params object
    else:
        ctrl_params = dict(controller_params or {})
        ctrl_params.setdefault("xy_goal_tolerance", params.xy_goal_tolerance)
        ctrl_params.setdefault("yaw_goal_tolerance", params.yaw_goal_tolerance)
        ctrl_params.setdefault("controller_frequency", params.controller_frequency)
        controller = make_controller(params.controller, ctrl_params)

    data = mujoco.MjData(m)
    h.set_pose(m, data, *start)
    lidar = Lidar(m, LidarParams(rate_hz=params.lidar_frequency, seed=params.seed)) if params.lidar else None

    result = RunResult(status="no_plan")
    try:
        plan = planner.plan(world.costmap, start=start, goal=goal)
    except NoPathError as exc:
        result.message = str(exc)
        result.wall_time_s = time.perf_counter() - wall0
        if logger is not None:
            logger.log_event(0.0, f"no plan: {exc}", level="ERROR")
        return result
    poses = np.asarray(plan.poses, dtype=np.float64)
    result.planning_time_s = float(plan.planning_time_s)
    result.path_length_m = float(plan.path_length_m)
    result.plan_poses = poses
    controller.reset(poses, world.costmap)
    if logger is not None:
        logger.log_static(world.occ, world.costmap, drive.footprint)
        logger.log_event(0.0, f"start ({start[0]:.2f}, {start[1]:.2f}) -> goal ({goal[0]:.2f}, {goal[1]:.2f}), "
                              f"plan {len(poses)} poses, {result.path_length_m:.2f} m")
        logger.log_plan(0.0, poses, replan_index=0)

    speed = float(getattr(controller.params, "desired_linear_vel", drive.max_linear_speed))
    max_time = params.max_time or (2.0 * result.path_length_m / speed + 30.0)
    enc_pos = h.encoder_pos_adr
    enc_vel = h.encoder_vel_adr
    odom = _Odometry(start, [data.sensordata[a] for a in enc_pos], drive) if params.localization == "odometry" else None

    traj: list[tuple[float, float, float, float]] = []
    cte: list[float] = []
    collisions = 0
    min_clear = math.inf
    travelled = 0.0
    last_xy = start[:2]
    ref_xy, ref_t = start[:2], 0.0
    next_scan = 0.0
    replans = 0
    status = None
    arrived_at = None
    within_since = None
    steps = 0
    trail: list[tuple[float, float]] = [start[:2]]

    while status is None:
        t = float(data.time)
        true_pose = h.pose(data)
        pose = odom.update([data.sensordata[a] for a in enc_pos]) if odom is not None else true_pose
        left, right = (float(data.sensordata[a]) for a in enc_vel)
        meas = drive.twist(left, right)
        traj.append((t, *true_pose))
        travelled += math.hypot(true_pose[0] - last_xy[0], true_pose[1] - last_xy[1])
        last_xy = true_pose[:2]
        clear = world.clearance(data, reach=reach)
        min_clear = min(min_clear, clear)

        if arrived_at is not None:
            cmd = (0.0, 0.0)
            if t - arrived_at >= params.settle_time - 1e-9:
                status = "arrived"
                break
        else:
            dxy = math.hypot(goal[0] - pose[0], goal[1] - pose[1])
            dyaw = abs(_angle_diff(goal[2], pose[2]))
            within = dxy <= params.xy_goal_tolerance and dyaw <= params.yaw_goal_tolerance
            within_since = (within_since if within_since is not None else t) if within else None
            # Within tolerance the controller may still be closing in and stopping;
            # the run is "arrived" once it has, or after goal_settle_timeout.
            if within and (controller.goal_reached or t - within_since >= params.goal_settle_timeout):
                arrived_at = t
                controller.notify_goal_reached()
                cmd = (0.0, 0.0)
                if logger is not None:
                    logger.log_event(t, f"goal reached: {dxy * 100:.1f} cm, {math.degrees(dyaw):.1f} deg")
            else:
                cmd = controller.command(pose, meas, t)
                err = float(controller.cross_track_error)
                cte.append(err)
                if err > params.replan_distance and replans < params.max_replans:
                    replans += 1
                    try:
                        plan = planner.plan(world.costmap, start=pose, goal=goal)
                    except (NoPathError, InvalidPoseError) as exc:
                        if logger is not None:
                            logger.log_event(t, f"replan {replans} failed: {exc}", level="WARN")
                    else:
                        poses = np.asarray(plan.poses, dtype=np.float64)
                        controller.reset(poses, world.costmap)
                        cmd = controller.command(pose, meas, t)
                        if logger is not None:
                            logger.log_event(t, f"replan {replans}: {err:.2f} m off the plan", level="WARN")
                            logger.log_plan(t, poses, replan_index=replans)
                if math.hypot(pose[0] - ref_xy[0], pose[1] - ref_xy[1]) >= params.required_movement_radius:
                    ref_xy, ref_t = pose[:2], t
                elif t - ref_t > params.movement_time_allowance and dxy > params.required_movement_radius:
                    # (the slow final approach and rotation near the goal are left to the timeout)
                    status = "stuck"
                    result.message = (f"moved less than {params.required_movement_radius} m in "
                                      f"{params.movement_time_allowance} s at ({pose[0]:.2f}, {pose[1]:.2f})")
                    break
            if t >= max_time:
                status = "timeout"
                result.message = f"not at the goal after {max_time:.1f} s of simulated time"
                break

        lw, rw = drive.wheel_speeds(*cmd)
        data.ctrl[h.wheel_actuators[0]] = lw
        data.ctrl[h.wheel_actuators[1]] = rw

        if logger is not None:
            carrot = getattr(controller, "carrot", None)
            logger.log_state(t, pose=true_pose, cmd=cmd, meas=meas,
                             cross_track_error=float(controller.cross_track_error), clearance=clear, carrot=carrot)
        if lidar is not None and t >= next_scan - 1e-9:
            scan = lidar.scan(data)
            next_scan += lidar.params.period
            if logger is not None:
                logger.log_scan(t, pose=true_pose, angles=scan.angles, ranges=scan.ranges)
        if video is not None and video.due(t):
            if math.hypot(true_pose[0] - trail[-1][0], true_pose[1] - trail[-1][1]) > 0.02:
                trail.append(true_pose[:2])
            try:
                video.capture(data, plan_xy=poses[:, :2], trail_xy=np.asarray(trail))
            except InputError as exc:  # a failing video must not cost the run: report it after
                result.output_errors.append(exc)
                video = None
        if on_progress is not None:
            on_progress(t, float(getattr(controller, "remaining_m", 0.0)))

        # Farther than the guard from every wall no point of the robot can reach one
        # within a control period, so the period is stepped in one call and contacts
        # are checked at its end (tipping onto the floor persists and is seen there);
        # nearer, every step is checked.
        if clear > guard:
            mujoco.mj_step(m, data, n_sub)
            steps += n_sub
            hits, first = world.contacts(data)
        else:
            hits, first = 0, None
            for _ in range(n_sub):
                mujoco.mj_step(m, data)
                steps += 1
                hits, first = world.contacts(data)
                if hits:
                    break
        if hits:
            collisions += hits
            status = "collision"
            p = h.pose(data)
            result.collision_part = world.geom_name(first[0])
            result.collision_geom = world.geom_name(first[1])
            result.message = (f"robot {result.collision_part} touched {result.collision_geom} at "
                              f"({p[0]:.2f}, {p[1]:.2f}), t = {data.time:.2f} s")
            if logger is not None:
                logger.log_event(float(data.time), result.message, level="ERROR")

    final = h.pose(data)
    traj.append((float(data.time), *final))
    if video is not None:  # the last frames are due up to the final state, which lives here
        try:
            video.close(final_data=data, plan_xy=poses[:, :2], trail_xy=np.asarray(trail + [final[:2]]))
        except InputError as exc:
            result.output_errors.append(exc)
    result.status = status
    result.collisions = collisions
    result.sim_time_s = float(data.time)
    result.physics_steps = steps
    result.travelled_m = travelled + math.hypot(final[0] - last_xy[0], final[1] - last_xy[1])
    result.final_position_error_m = math.hypot(goal[0] - final[0], goal[1] - final[1])
    result.final_yaw_error_rad = abs(_angle_diff(goal[2], final[2]))
    result.min_clearance_m = float(min_clear) if min_clear < reach else math.nan
    result.replans = replans
    result.cross_track = np.asarray(cte)
    if cte:
        result.cross_track_error_median_m = float(np.median(cte))
        result.cross_track_error_p95_m = float(np.percentile(cte, 95))
    result.trajectory = np.asarray(traj)
    result.wall_time_s = time.perf_counter() - wall0
    result.real_time_factor = result.sim_time_s / result.wall_time_s if result.wall_time_s > 0 else 0.0
    if logger is not None and status != "collision":
        logger.log_event(result.sim_time_s, f"run ended: {status}", level="INFO" if status == "arrived" else "WARN")
    return result
