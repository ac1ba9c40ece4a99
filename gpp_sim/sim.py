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

import copy
import math
import time
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from .control import make_controller
from .checkers import CollisionChecker, GoalChecker, ProgressChecker, angle_diff
from .costmap import LETHAL, CostmapParams
from .errors import ConfigError, InputError, InvalidPoseError, MapError, NoPathError
from .footprint import footprint_fill_cells, footprint_hits
from .kernels import njit
from .layers import (GLOBAL_COSTMAP, LOCAL_COSTMAP, GlobalCostmap, LayeredCostmapParams, LocalCostmap,
                     ObstacleLayerParams, params_from_mapping)
from .lidar import Lidar, LidarParams
from .navigator import Navigator, NavigatorParams
from .obstacles import ACTOR_PREFIX, OBSTACLE_PREFIX, Actor, ActorDriver, Obstacle
from .maps import OccupancyMap
from .physics_pool import CollisionPool, PoolParams
from .robot import DiffDriveSpec, RobotHandles
from .world import (FLOOR_GEOM, WALL_CLASS, WALL_GROUP, WorldParams, build_world_model, check_world_agreement,
                    rects_mask, sim_costmap, sim_static_layer, usable_cells, wall_geom_ids, wall_rects, world_spec)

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
    max_time: float | None = None              # None: 2 x (plan length / desired speed) + 30 s (perception: 3 x + 120 s)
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
    navigator: NavigatorParams = NavigatorParams()
    obstacle_layer: ObstacleLayerParams = ObstacleLayerParams()
    global_costmap: LayeredCostmapParams = GLOBAL_COSTMAP
    local_costmap: LayeredCostmapParams = LOCAL_COSTMAP
    local_costmap_costs: CostmapParams | None = None   # the local cost map's inflation; None: the global one's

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

        if self.navigator.perception and not self.lidar:
            raise ConfigError("perception needs the lidar: set lidar: true, or perception: false for the "
                              "ground-truth loop")

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any], *, source: str = "parameters") -> "SimParams":
        """Flat keys for the loop, the navigator and the obstacle layer; ``global_costmap`` /
        ``local_costmap`` may be mappings of their update settings."""
        nested = {"navigator", "obstacle_layer", "global_costmap", "local_costmap", "local_costmap_costs"}
        names = {f.name for f in fields(cls)} - nested
        kwargs: dict[str, Any] = {k: v for k, v in values.items() if k in names}
        kwargs["navigator"] = NavigatorParams.from_mapping(values, source=source)
        kwargs["obstacle_layer"] = params_from_mapping(ObstacleLayerParams, values, source=source)
        for key, base in (("global_costmap", GLOBAL_COSTMAP), ("local_costmap", LOCAL_COSTMAP)):
            sub = values.get(key)
            if sub is not None:
                if not isinstance(sub, Mapping):
                    raise ConfigError(f"{source}: {key} must be a mapping of its settings")
                kwargs[key] = params_from_mapping(LayeredCostmapParams, {**base.__dict__, **sub},
                                                  source=f"{source}: {key}")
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
    ``scene_model`` holds every wall (rendering, clearance, the pose checks); ``model`` is
    what is stepped: the scene itself, or with ``pool_params.collision_pool`` (the default)
    the robot, the floor, the obstacles, the actors and a pool of wall slots refilled near
    the robot (physics_pool.py, docs/physics.md). The slots live in ``model``, so one
    SimWorld runs one run at a time (not from two threads).
    """

    def __init__(self, occ: OccupancyMap, *, costmap_params: CostmapParams = CostmapParams(),
                 world_params: WorldParams = WorldParams(), physics_timestep: float | None = None,
                 pool_params: PoolParams = PoolParams()):
        self.occ = occ
        self.pool_params = pool_params
        self.world_params = world_params
        self.costmap_params = costmap_params
        self.physics_timestep = physics_timestep
        self._rects = wall_rects(occ, world_params, costmap_params)
        self.static_layer = sim_static_layer(occ, world_params, costmap_params, rects=self._rects)
        self.costmap = sim_costmap(occ, world_params, costmap_params, rects=self._rects)
        if not usable_cells(self.costmap.cost).any():
            raise MapError(f"{occ.source or 'map'}: every free cell lies within the robot's inscribed radius "
                           f"{self.costmap.params.inscribed_radius:g} m of a wall, so nothing is plannable; "
                           "use a map with wider free space or a smaller robot_radius / footprint")
        self.obstacles: tuple[Obstacle, ...] = ()
        self.actors: tuple[Actor, ...] = ()
        self.pool: CollisionPool | None = None
        self._bind(self._build())

    def _build(self, obstacles=(), actors=()):
        model = build_world_model(self.occ, self.world_params, name=Path(self.occ.source or "world").stem,
                                  costmap_params=self.costmap_params, rects=self._rects,
                                  obstacles=obstacles, actors=actors)
        if self.physics_timestep is not None:
            model.opt.timestep = float(self.physics_timestep)
        return model

    def _pool_for(self, scene_model) -> CollisionPool:
        """The collision pool of ``scene_model``: its physics and ray models are built from the
        same world without the wall boxes (obstacles and actors kept as ordinary geoms)."""
        spec = world_spec(self.occ, self.world_params, name=Path(self.occ.source or "world").stem,
                          costmap_params=self.costmap_params, rects=self._rects, obstacles=self.obstacles,
                          actors=self.actors, walls=False)
        free = ~rects_mask(self._rects, self.occ.data.shape)
        return CollisionPool.build(spec, scene_model, self.pool_params, wall_group=WALL_GROUP, wall_class=WALL_CLASS,
                                   free_mask=free, frame=self.occ.frame, source=self.occ.source or "the map",
                                   like=self.pool)

    def with_scene(self, obstacles: Sequence[Obstacle] = (), actors: Sequence[Actor] = ()) -> "SimWorld":
        """The same map with things it does not hold (a new MuJoCo model; cost map and walls shared)."""
        obstacles, actors = tuple(obstacles), tuple(actors)
        if obstacles == self.obstacles and actors == self.actors:
            return self
        other = copy.copy(self)
        other.obstacles, other.actors = obstacles, actors
        other._bind(self._build(obstacles, actors))
        return other

    def _bind(self, model) -> None:
        """Resolve ids and per-geom tables of a compiled scene model (and its pool's physics model)."""
        import mujoco

        self.scene_model = model
        self.pool = self._pool_for(model) if self.pool_params.collision_pool else None
        self.model = m = self.pool.model if self.pool is not None else model
        self.handles = h = RobotHandles.from_model(m)
        self.drive = DiffDriveSpec.from_model(m)
        self.wall_ids = wall_geom_ids(model)                 # the scene's walls
        self.floor_id = int(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, FLOOR_GEOM))
        name = lambda prefix, k: int(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"{prefix}{k}"))
        self.obstacle_ids = np.array([name(OBSTACLE_PREFIX, k) for k in range(len(self.obstacles))], dtype=np.int32)
        self.actor_geoms = np.array([name(ACTOR_PREFIX, k) for k in range(len(self.actors))], dtype=np.int32)
        self._actor_mocap = [int(m.body_mocapid[m.geom_bodyid[g]]) for g in self.actor_geoms]
        self._actor_radii = [(int(g), a.radius) for g, a in zip(self.actor_geoms, self.actors)]
        # Static solids of the stepped model for the clearance query, by xy extent: wall boxes exactly
        # (without the pool; with it the pool's index finds the scene's walls), obstacles by bounding radius.
        walls = self.wall_ids if self.pool is None else np.zeros(0, np.int32)
        pos, size = m.geom_pos[walls], m.geom_size[walls]
        lo, hi = pos[:, :2] - size[:, :2], pos[:, :2] + size[:, :2]
        if len(self.obstacle_ids):
            op, rb = m.geom_pos[self.obstacle_ids, :2], m.geom_rbound[self.obstacle_ids, None]
            lo, hi = np.vstack([lo, op - rb]), np.vstack([hi, op + rb])
        self._solid_ids = np.concatenate([walls, self.obstacle_ids]).astype(np.int32)
        self._wall_lo, self._wall_hi = lo, hi
        self._robot_collide = np.array(sorted(h.collision_geoms), dtype=np.int32)
        self._robot_collide_list = self._robot_collide.tolist()
        self._contact_table = _contact_table(m, h)
        self._scene_table = (self._contact_table if self.pool is None
                             else _contact_table(model, RobotHandles.from_model(model)))
        self.reach_m = self._robot_reach()
        self._reach_3d = self._robot_reach(planar=False)

    def place_actors(self, data, positions) -> None:
        """Move the actors' mocap bodies to ``positions`` ((x, y) per actor)."""
        mocap = data.mocap_pos
        for b, (x, y) in zip(self._actor_mocap, positions):
            mocap[b, 0] = x
            mocap[b, 1] = y

    def actor_distance(self, data, *, exact_within: float = 1.0, floor: float = math.inf) -> float:
        """Robot body to the nearest actor (m): exact (``mj_geomDistance``) within ``exact_within``,
        beyond it the lower bound centre distance - radius - robot reach; inf without actors.
        ``floor``: the caller needs no value from ``floor`` up, so an actor whose lower bound is
        already there gets the bound too (the loop: the smallest distance so far, and the guard)."""
        import mujoco

        if not self.actors:
            return math.inf
        x, y, _ = data.xpos[self.handles.base_body].tolist()
        gxpos = data.geom_xpos
        best = math.inf
        for g, radius in self._actor_radii:
            ax, ay, _ = gxpos[g].tolist()
            bound = math.hypot(ax - x, ay - y) - radius - self.reach_m
            if bound > exact_within or bound >= floor:
                best = min(best, bound)
                continue
            for rg in self._robot_collide_list:
                best = min(best, mujoco.mj_geomDistance(self.model, data, rg, g, exact_within, None))
        return float(best)

    def _robot_reach(self, *, planar: bool = True) -> float:
        """Farthest point of any robot collision geom from the axle centre in the floor plane (m);
        not ``planar``: in 3-D, which bounds the planar reach whatever the robot's attitude."""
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
                        best = max(best, math.hypot(p[0], p[1]) if planar else float(np.linalg.norm(p)))
        return best

    def contacts(self, data, *, scene: bool = False) -> tuple[int, tuple[int, int] | None]:
        """(number of collision contacts now, (robot geom, other geom) of the first one), in the
        stepped model (``scene``: in the scene model, for a ``data`` of it)."""
        n = data.ncon
        if not n:
            return 0, None
        kind, floor = self._scene_table if scene else self._contact_table
        hits, r, o = _robot_contacts(data.contact.geom[:n], kind, floor)
        return hits, ((r, o) if hits else None)

    def geom_name(self, g: int, *, scene: bool = False) -> str:
        """Name of geom ``g`` of the stepped model (``scene``: of the scene model); a pool slot is
        named by the scene wall it holds (``wall_<k>``)."""
        g = int(g)
        if not scene and self.pool is not None and self.pool.is_slot(g):
            w = self.pool.wall_of(g)
            return self.scene_model.geom(w).name if w >= 0 else f"geom {g}"
        return (self.scene_model if scene else self.model).geom(g).name or f"geom {g}"

    def pose_contacts(self, x: float, y: float, yaw: float) -> tuple[int, tuple[str, str] | None]:
        """Robot collision contacts with the robot at rest at (x, y, yaw) in the scene (every wall):
        their number and the (robot geom, other geom) names of the first."""
        import mujoco

        sm = self.scene_model
        d = mujoco.MjData(sm)
        self.handles.set_pose(sm, d, x, y, yaw)
        n, first = self.contacts(d, scene=True)
        return n, (None if first is None else (self.geom_name(first[0], scene=True),
                                               self.geom_name(first[1], scene=True)))

    def prepare_pool(self, control_period: float, *, ray_cutoff: float | None = None) -> None:
        """Start of a run with the pool: check its radii against the robot's reach plus the travel
        bound of one control period (:func:`contact_guard`, the loop's own) and the lidar's ray
        cutoff (ConfigError naming the smallest safe value), and empty its slots."""
        if self.pool is not None:
            self.pool.prepare(self.reach_m, contact_guard(self.drive, self.reach_m, control_period), control_period,
                              ray_cutoff=ray_cutoff)

    def render_data(self, data):
        """State to draw in ``scene_model``: ``data`` itself, or the scene's data with ``data``'s state
        copied in (pool)."""
        return data if self.pool is None else self.pool.scene_state(data)

    @property
    def ray_scene(self):
        """``(origin, data) -> (model, data)`` the lidar casts into (the pool's ray model), or None:
        the stepped model."""
        return None if self.pool is None else self.pool.ray_target

    def check_agreement(self) -> None:
        """Raise ``MapError`` unless no wall face lies within the inscribed radius of a usable cell."""
        check_world_agreement(self.scene_model, self.costmap.cost, self.costmap.frame,
                              self.costmap.params.inscribed_radius, where=self.occ.source or "map")

    @classmethod
    def from_map(cls, map_path: str | Path, params: Mapping[str, Any] | None = None,
                 *, physics_timestep: float | None = None, resolution: float | None = None,
                 map_edit=None) -> "SimWorld":
        """``resolution``: cell size of a MovingAI ``.map`` (default 1 m); ``map_edit``: a scenario's
        :class:`gpp_sim.map_edit.MapEdit`, applied to the map as loaded."""
        params = dict(params or {})
        occ = OccupancyMap.load(map_path, resolution=resolution)
        if map_edit is not None:
            occ = map_edit.apply(occ)
        return cls(occ, costmap_params=CostmapParams.from_mapping(params, source="parameters"),
                   world_params=_world_params(params), physics_timestep=physics_timestep,
                   pool_params=PoolParams.from_mapping(params, source="parameters"))

    def clearance(self, data, *, reach: float = CLEARANCE_REACH_M, floor: float = math.inf) -> float:
        """Smallest distance (m) between any robot collision geom and any wall or obstacle; ``reach`` if
        none is closer. Candidates are measured nearest first (:func:`_nearest_first`). ``floor``:
        the caller needs no value from ``floor`` up, so the answer is min(distance, ``floor``)
        and walls that cannot come nearer than ``floor`` are not measured (the loop: the
        smallest clearance so far, and the guard)."""
        x, y = float(data.xpos[self.handles.base_body, 0]), float(data.xpos[self.handles.base_body, 1])
        best = min(reach, floor)
        if self.pool is not None:  # the walls live in the scene: measure there, robot geom poses copied over
            ids, dist = self.pool.walls.index.query(x, y, float(reach), square=True, ordered=False)
            if len(ids) and float(dist.min()) - self._reach_3d < best:
                geoms = self.pool.sync_robot_geoms(data, self._robot_collide).tolist()
                best = _nearest_first(self.scene_model, self.pool.scene_data, geoms, self.pool.walls.ids[ids],
                                      dist, best, reach, self._reach_3d)
        lo, hi = self._wall_lo, self._wall_hi
        if len(lo):
            near = np.flatnonzero((lo[:, 0] < x + reach) & (hi[:, 0] > x - reach)
                                  & (lo[:, 1] < y + reach) & (hi[:, 1] > y - reach))
            if len(near):
                dx = np.maximum(np.maximum(lo[near, 0] - x, x - hi[near, 0]), 0.0)
                dy = np.maximum(np.maximum(lo[near, 1] - y, y - hi[near, 1]), 0.0)
                best = _nearest_first(self.model, data, self._robot_collide_list, self._solid_ids[near],
                                      np.hypot(dx, dy), best, reach, self._reach_3d)
        return float(best)


def _nearest_first(model, data, geoms, solids, dist, best: float, reach: float, bound: float) -> float:
    """min(``best``, distance between robot ``geoms`` and ``solids``), visiting solids by ascending
    xy box distance ``dist`` from the axle centre: that less the robot's 3-D reach ``bound``
    bounds a solid's distance from below (tilted too), so once it is no better than the best
    so far the rest cannot change the result and are not measured."""
    import mujoco

    for k in np.argsort(dist, kind="stable").tolist():
        if dist[k] - bound >= best:
            break
        w = int(solids[k])
        for g in geoms:
            best = min(best, mujoco.mj_geomDistance(model, data, g, w, reach, None))
    return best


@njit(cache=True)
def _robot_contacts(pairs, kind, floor):
    """(collision contacts among the geom ``pairs``, robot geom and other geom of the first):
    a robot collision geom (``kind`` > 0) on a non-robot geom (0), except a floor-resting part
    (1) on the ``floor``."""
    hits, first_r, first_o = 0, -1, -1
    for i in range(pairs.shape[0]):
        a, b = pairs[i, 0], pairs[i, 1]
        ka, kb = kind[a], kind[b]
        if ka > 0 and kb == 0:
            r, o, k = a, b, ka
        elif kb > 0 and ka == 0:
            r, o, k = b, a, kb
        else:
            continue
        if k == 1 and o == floor:
            continue
        if hits == 0:
            first_r, first_o = r, o
        hits += 1
    return hits, first_r, first_o


def _contact_table(m, h: RobotHandles) -> tuple[np.ndarray, int]:
    """Per geom of ``m``: 0 not the robot's, 1 robot part that may rest on the floor, 2 any other
    robot collision part, -1 visual only (never in a contact); and the floor's id."""
    import mujoco

    kind = np.zeros(m.ngeom, dtype=np.int8)
    kind[list(h.collision_geoms)] = 2
    kind[list(h.wheel_geoms | h.caster_geoms)] = 1
    kind[list(h.robot_geoms - h.collision_geoms)] = -1
    return kind, int(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, FLOOR_GEOM))


def _world_params(params: Mapping[str, Any]) -> WorldParams:
    return WorldParams.from_mapping(params, source="parameters")


def check_pose_on_map(world: SimWorld, pose, name: str) -> None:
    """Start/goal off the map, or whose footprint (at its yaw) overlaps a wall or lethal cell, or
    whose robot body touches a world geom: InvalidPoseError naming the pose and what it overlaps.
    ``world`` may be anything with ``occ`` alone: then only the centre cell is checked."""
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
    n, first = world.pose_contacts(x, y, yaw)
    if n:
        raise InvalidPoseError(f"{desc}: the robot's {first[0]} overlaps {first[1]}; move the pose away from it")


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


class Costmaps:
    """The perception cost maps and their schedule: scans are buffered as they come (costmap_2d's
    ObservationBuffer: the newest one, or those within ``observation_persistence`` of it) and the
    buffer is folded into the global (``global_costmap.update_frequency``) and local cost maps
    when each is due."""

    def __init__(self, world: SimWorld, params: SimParams):
        static = world.costmap
        self.footprint = np.asarray(static.params.footprint or world.drive.footprint, dtype=np.float64)
        self.global_cm = GlobalCostmap(world.static_layer, static.frame, static.params, params.obstacle_layer,
                                       params.global_costmap, inflated=static.cost)
        self.local = LocalCostmap(params.local_costmap_costs or static.params, params.obstacle_layer,
                                  params.local_costmap)
        self.persistence = params.obstacle_layer.observation_persistence
        self.observations: list = []       # the buffer, oldest first
        self._next_global = 0.0
        self._next_local = 0.0

    def add_scan(self, scan) -> None:
        """Buffer ``scan`` and drop the ones it makes stale."""
        keep = self.observations if self.persistence > 0 else []
        self.observations = [s for s in keep if scan.time - s.time <= self.persistence] + [scan]

    def update(self, t: float, pose) -> bool:
        """Fold the buffer into the cost maps that are due; whether the global one changed."""
        changed = False
        fp = lambda frame: footprint_fill_cells(frame, self.footprint, pose)
        if t >= self._next_local - 1e-9:
            self._next_local = t + 1.0 / self.local.update_params.update_frequency
            self.local.update(self.observations, pose, fp)
        if t >= self._next_global - 1e-9:
            self._next_global = t + 1.0 / self.global_cm.update_params.update_frequency
            changed = self.global_cm.update(self.observations, fp(self.global_cm.frame))
        return changed


def run(world: SimWorld, start, goal, *, params: SimParams = SimParams(),
        planner_params: Mapping[str, Any] | None = None, controller_params: Mapping[str, Any] | None = None,
        logger=None, video=None, on_progress: Callable[[float, float], None] | None = None) -> RunResult:
    """Drive the robot from ``start`` to ``goal`` (x, y, yaw) and report what happened.

    The world's obstacles and actors (:meth:`SimWorld.with_scene`) are in the physics and seen
    by the lidar, never in the map. ``logger`` (a ``RerunLogger``) and ``video`` (a
    ``VideoRecorder``, finished here with the final state) only read the state;
    ``on_progress(sim_time, remaining_m)`` is called at the control rate.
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
    actor_reach = guard + 2.0 * max((a.speed for a in world.actors), default=0.0) * dt_ctrl
    above_guard, above_actor_reach = math.nextafter(guard, math.inf), math.nextafter(actor_reach, math.inf)
    lidar_params = LidarParams(rate_hz=params.lidar_frequency, seed=params.seed)
    world.prepare_pool(dt_ctrl, ray_cutoff=lidar_params.cutoff if params.lidar else None)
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
    walkers = ActorDriver(world.actors, world.reach_m)
    walkers.period(0.0, start[:2])
    world.place_actors(data, walkers.positions(0.0))
    h.set_pose(m, data, *start)
    lidar = Lidar(m, lidar_params, scene=world.ray_scene) if params.lidar else None
    nav_p = params.navigator
    costmaps = Costmaps(world, params) if nav_p.perception else None

    result = RunResult(status="no_plan")
    events: list = result.events

    def on_event(t: float, kind: str, text: str) -> None:
        events.append([round(t, 6), kind, text])
        if logger is not None:
            level = "ERROR" if kind == "aborted" else "WARN" if kind != "replan" or not nav_p.perception else "INFO"
            logger.log_event(t, text, level=level)

    navigator = Navigator(planner=planner, controller=controller, goal=goal, params=nav_p,
                          global_costmap=costmaps.global_cm if costmaps else None,
                          local=costmaps.local if costmaps else None, static_costmap=world.costmap,
                          progress=ProgressChecker(start[:2], radius=params.required_movement_radius,
                                                   allowance=params.movement_time_allowance),
                          replan_distance=params.replan_distance, max_replans=params.max_replans,
                          reach_m=world.reach_m, on_event=on_event,
                          footprint=costmaps.footprint if costmaps else None)
    next_scan = 0.0
    if costmaps is not None:  # the cost maps run before navigation starts: see the start pose first
        scan = lidar.scan(data)
        next_scan += lidar.params.period
        costmaps.add_scan(scan)
        costmaps.update(0.0, start)
    try:
        plan = navigator.start(0.0, start)
    except NoPathError as exc:
        result.message = str(exc)
        result.wall_time_s = time.perf_counter() - wall0
        if logger is not None:
            logger.log_event(0.0, f"no plan: {exc}", level="ERROR")
        return result
    result.planning_time_s = float(plan.planning_time_s)
    result.path_length_m = float(plan.path_length_m)
    result.plan_poses = navigator.poses
    if logger is not None:
        logger.log_static(world.occ, world.costmap, drive.footprint)
        logger.log_event(0.0, f"start ({start[0]:.2f}, {start[1]:.2f}) -> goal ({goal[0]:.2f}, {goal[1]:.2f}), "
                              f"plan {len(navigator.poses)} poses, {result.path_length_m:.2f} m")
        logger.log_plan(0.0, navigator.poses, replan_index=0)
        if hasattr(logger, "log_scene"):
            logger.log_scene(world.obstacles)

    speed = float(getattr(controller.params, "desired_linear_vel", drive.max_linear_speed))
    # with perception, detours round what the map does not hold and recoveries take time too
    max_time = params.max_time or ((3.0 * result.path_length_m / speed + 120.0) if nav_p.perception
                                   else (2.0 * result.path_length_m / speed + 30.0))
    enc_pos = h.encoder_pos_adr
    enc_vel = h.encoder_vel_adr
    odom = _Odometry(start, [data.sensordata[a] for a in enc_pos], drive) if params.localization == "odometry" else None
    goal_check = GoalChecker(goal, xy_tolerance=params.xy_goal_tolerance, yaw_tolerance=params.yaw_goal_tolerance,
                             settle_timeout=params.goal_settle_timeout, settle_time=params.settle_time)
    collision_check = CollisionChecker(world)

    traj: list[tuple[float, float, float, float]] = []
    collisions = 0
    min_clear = math.inf
    min_actor = math.inf
    travelled = 0.0
    last_xy = start[:2]
    status = None
    steps = 0
    plan_seen = navigator.plan
    trail: list[tuple[float, float]] = [start[:2]]

    while status is None:
        t = float(data.time)
        true_pose = h.pose(data)
        pose = odom.update([data.sensordata[a] for a in enc_pos]) if odom is not None else true_pose
        sensors = data.sensordata
        left, right = float(sensors[enc_vel[0]]), float(sensors[enc_vel[1]])
        meas = drive.twist(left, right)
        traj.append((t, *true_pose))
        travelled += math.hypot(true_pose[0] - last_xy[0], true_pose[1] - last_xy[1])
        last_xy = true_pose[:2]
        # distances at or above the smallest so far and above the guard change nothing below
        clear = world.clearance(data, reach=reach, floor=max(min_clear, above_guard))
        min_clear = min(min_clear, clear)
        actor_d = world.actor_distance(data, floor=max(min_actor, above_actor_reach))
        min_actor = min(min_actor, actor_d)

        scan = None
        if lidar is not None and t >= next_scan - 1e-9:
            scan = lidar.scan(data)
            next_scan += lidar.params.period
            if costmaps is not None:
                costmaps.add_scan(scan)
        if costmaps is not None:
            costmaps.update(t, pose)

        if goal_check.arrived_at is not None:
            cmd = (0.0, 0.0)
            if goal_check.settled(t):
                status = "arrived"
                break
        else:
            dxy, dyaw = goal_check.errors(pose)
            # Within tolerance the controller may still be closing in and stopping;
            # the run is "arrived" once it has, or after goal_settle_timeout.
            if goal_check.update(t, pose, controller.goal_reached):
                controller.notify_goal_reached()
                cmd = (0.0, 0.0)
                if logger is not None:
                    logger.log_event(t, f"goal reached: {dxy * 100:.1f} cm, {math.degrees(dyaw):.1f} deg")
            else:
                cmd = navigator.command(t, pose, meas, dxy)
                if navigator.status is not None:
                    status = navigator.status
                    result.message = navigator.message
                    break
            if t >= max_time:
                status = "timeout"
                result.message = f"not at the goal after {max_time:.1f} s of simulated time"
                break

        lw, rw = drive.wheel_speeds(*cmd)
        ctrl = data.ctrl
        ctrl[h.wheel_actuators[0]] = lw
        ctrl[h.wheel_actuators[1]] = rw

        if logger is not None:
            if navigator.plan is not plan_seen:
                plan_seen = navigator.plan
                logger.log_plan(t, navigator.poses, replan_index=navigator.replans)
            carrot = getattr(controller, "carrot", None)
            logger.log_state(t, pose=true_pose, cmd=cmd, meas=meas,
                             cross_track_error=float(controller.cross_track_error), clearance=clear, carrot=carrot)
            if scan is not None:
                logger.log_scan(t, pose=true_pose, angles=scan.angles, ranges=scan.ranges)
            if hasattr(logger, "log_actors") and world.actors:
                logger.log_actors(t, walkers.positions(t), [a.radius for a in world.actors])
            if costmaps is not None and scan is not None and hasattr(logger, "log_costmaps"):
                logger.log_costmaps(t, costmaps.global_cm, costmaps.local)
        if video is not None and video.due(t):
            if math.hypot(true_pose[0] - trail[-1][0], true_pose[1] - trail[-1][1]) > 0.02:
                trail.append(true_pose[:2])
            try:
                video.capture(world.render_data(data), plan_xy=navigator.poses[:, :2], trail_xy=trail)
            except InputError as exc:  # a failing video must not cost the run: report it after
                result.output_errors.append(exc)
                video = None
        if on_progress is not None:
            on_progress(t, float(getattr(controller, "remaining_m", 0.0)))

        # Farther than the guard from every wall and obstacle (and from every actor by its
        # travel too) no point of the robot can touch one within a control period, so the
        # period is stepped in one call and contacts are checked at its end (tipping onto
        # the floor persists and is seen there); nearer, every step is checked, and actors
        # are moved every step.
        hit = None
        walkers.period(t, true_pose[:2])
        if world.pool is not None:
            world.pool.update(data)  # slots hold every wall reachable before the next control step
        if clear > guard and actor_d > actor_reach:
            mujoco.mj_step(m, data, n_sub)
            steps += n_sub
            hit = collision_check.check(data)
        else:
            for _ in range(n_sub):
                world.place_actors(data, walkers.positions(float(data.time)))
                mujoco.mj_step(m, data)
                steps += 1
                hit = collision_check.check(data)
                if hit is not None:
                    break
        world.place_actors(data, walkers.positions(float(data.time)))
        if hit is not None:
            collisions += hit.count
            status = "collision"
            p = h.pose(data)
            result.collision_part, result.collision_geom, result.collided_with = hit.part, hit.geom, hit.kind
            result.message = (f"robot {hit.part} touched {hit.geom} at ({p[0]:.2f}, {p[1]:.2f}), "
                              f"t = {data.time:.2f} s")
            if logger is not None:
                logger.log_event(float(data.time), result.message, level="ERROR")

    final = h.pose(data)
    traj.append((float(data.time), *final))
    if video is not None:  # the last frames are due up to the final state, which lives here
        try:
            video.close(final_data=world.render_data(data), plan_xy=navigator.poses[:, :2], trail_xy=np.asarray(trail + [final[:2]]))
        except InputError as exc:
            result.output_errors.append(exc)
    result.status = status
    result.collisions = collisions
    result.sim_time_s = float(data.time)
    result.physics_steps = steps
    result.travelled_m = travelled + math.hypot(final[0] - last_xy[0], final[1] - last_xy[1])
    result.final_position_error_m = math.hypot(goal[0] - final[0], goal[1] - final[1])
    result.final_yaw_error_rad = abs(angle_diff(goal[2], final[2]))
    result.min_clearance_m = float(min_clear) if min_clear < reach else math.nan
    result.min_actor_distance_m = float(min_actor) if world.actors else math.nan
    result.replans = navigator.replans
    result.recoveries = len(navigator.recoveries)
    result.recovery_kinds = {k: navigator.recoveries.count(k) for k in sorted(set(navigator.recoveries))}
    cte = navigator.cross_track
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
