"""The MuJoCo world of one map made ready for closed-loop runs: :class:`SimWorld` (cost map, compiled
world, robot handles, collision pool, obstacles and actors, clearance and contacts) and the
checks of a pose on it.

The cost map is the world's own (:func:`gpp_sim.world.scene.sim_costmap`): walls are exactly its
lethal cells and no wall face lies within the inscribed radius of a usable cell. A robot with
perception starts from the planner's cost map (:func:`gpp_sim.world.scene.planner_costmap`):
Nav2's values in the map's unknown cells, the truth elsewhere. A collision
is any contact between a robot collision geom (chassis, wheels, caster, lidar turret) and any
geom that is not the robot's, except a wheel or the caster on the floor; the chassis or lidar
on the floor (tipped over) is a collision too.
"""

from __future__ import annotations

import copy
import math
from functools import cached_property
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from ..map.costmap import LETHAL, CostmapParams
from ..errors import InvalidPoseError, MapError
from ..map.footprint import footprint_hits
from ..kernels import njit
from ..map.maps import OccupancyMap
from .obstacles import ACTOR_PREFIX, OBSTACLE_PREFIX, Actor, Obstacle
from .physics_pool import CollisionPool, PoolParams, rows_slice
from .robot import DiffDriveSpec, RobotHandles
from .scene import (FLOOR_GEOM, WALL_CLASS, WALL_GROUP, WorldParams, build_world_model, check_world_agreement,
                    planner_costmap, planner_static_layer, rects_mask, sim_costmap, sim_static_layer, usable_cells,
                    wall_geom_ids, wall_rects, world_cells, world_spec)

CLEARANCE_REACH_M = 0.6      # body clearance is measured up to this distance; farther is reported as null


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

    The cost map is the world's own (:func:`gpp_sim.world.scene.sim_costmap`): walls are exactly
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

    @cached_property
    def planner_static_layer(self) -> np.ndarray:
        """The static layer a robot with perception starts from (Nav2's values in unknown cells)."""
        static = planner_static_layer(self.occ, self.world_params, self.costmap_params, rects=self._rects)
        return self.static_layer if np.array_equal(static, self.static_layer) else static

    @cached_property
    def planner_costmap(self):
        """The cost map a robot with perception plans its first plan on (before any scan marks);
        the truth itself where the map has no unknown cell."""
        if self.planner_static_layer is self.static_layer:
            return self.costmap
        return planner_costmap(self.occ, self.world_params, self.costmap_params, static=self.planner_static_layer)

    def planning_costmap(self, perception: bool):
        """What the planner starts from: :attr:`planner_costmap` with perception, the truth without."""
        return self.planner_costmap if perception else self.costmap

    @cached_property
    def cells(self) -> dict:
        """What the world builds of the map's cells (:func:`gpp_sim.world.scene.world_cells`)."""
        return world_cells(self.occ, self.world_params, self.costmap_params, rects=self._rects)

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

    def replica(self) -> "SimWorld":
        """The same world in a MuJoCo model of its own (cost map and walls shared): for episodes
        run side by side, since a run changes its model's collision-pool slots."""
        other = copy.copy(self)
        other._bind(self._build(self.obstacles, self.actors))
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
        self.actor_mocap_ids = np.array(self._actor_mocap, dtype=np.intp)   # actor k's row of mocap_pos
        self._actor_rows = rows_slice(self.actor_mocap_ids)
        self._actor_radii = [(int(g), a.radius) for g, a in zip(self.actor_geoms, self.actors)]
        self._actor_geom_rows = rows_slice(self.actor_geoms)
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
        self._scene_scratch = None      # pose_contacts' MjData of the scene, made at first use
        self._valid_poses: set[tuple[float, float, float]] = set()   # check_pose_on_map's passes in this scene

    def solid_field(self):
        """The static geometry people who react avoid (``pedestrians.SolidField``): built at first
        use and kept for this scene (a copy from ``with_scene`` with other obstacles builds its own)."""
        cached = self.__dict__.get("_solid_field")
        if cached is None or cached[0] != self.obstacles:
            from .pedestrians import SolidField

            cached = self._solid_field = (self.obstacles, SolidField.from_world(self))
        return cached[1]

    def place_actors(self, data, positions) -> None:
        """Move the actors' mocap bodies to ``positions`` ((x, y) per actor; an (n, 2) array is
        written in one indexed assignment)."""
        mocap = data.mocap_pos
        if isinstance(positions, np.ndarray):
            mocap[self._actor_rows, :2] = positions
            return
        for b, (x, y) in zip(self._actor_mocap, positions):
            mocap[b, 0] = x
            mocap[b, 1] = y

    @property
    def footprint(self) -> np.ndarray:
        """The robot polygon the cost maps use (base frame): the cost map's ``footprint``, else the drive's."""
        return np.asarray(self.costmap.params.footprint or self.drive.footprint, dtype=np.float64)

    def actor_distance(self, data, *, exact_within: float = 1.0, floor: float = math.inf) -> float:
        """Robot body to the nearest actor (m): exact (``mj_geomDistance``) within ``exact_within``,
        beyond it the lower bound centre distance - radius - robot reach; inf without actors.
        ``floor``: the caller needs no value from ``floor`` up, so an actor whose lower bound is
        already there gets the bound too (the loop: the smallest distance so far, and the guard)."""
        import mujoco

        if not self.actors:
            return math.inf
        x, y, _ = data.xpos[self.handles.base_body].tolist()
        best = math.inf
        # a loop over Python floats (the centres read in one call): at 20 actors numpy's per-call cost is no cheaper
        for (g, radius), (ax, ay, _) in zip(self._actor_radii, data.geom_xpos[self._actor_geom_rows].tolist()):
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
        if self._scene_scratch is None:
            self._scene_scratch = mujoco.MjData(sm)
        d = self._scene_scratch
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
        :class:`gpp_sim.map.map_edit.MapEdit`, applied to the map as loaded."""
        params = dict(params or {})
        occ = OccupancyMap.load(map_path, resolution=resolution)
        if map_edit is not None:
            occ = map_edit.apply(occ)
        return cls(occ, costmap_params=CostmapParams.from_mapping(params, source="parameters"),
                   world_params=_world_params(params), physics_timestep=physics_timestep,
                   pool_params=PoolParams.from_mapping(params, source="parameters"))

    def clearance(self, data, *, reach: float = CLEARANCE_REACH_M, floor: float = math.inf,
                  memo: "ClearanceMemo | None" = None) -> float:
        """Smallest distance (m) between any robot collision geom and any wall or obstacle; ``reach`` if
        none is closer. Candidates are measured nearest first (:func:`_nearest_first`). ``floor``:
        the caller needs no value from ``floor`` up, so the answer is min(distance, ``floor``)
        and walls that cannot come nearer than ``floor`` are not measured (the loop: the
        smallest clearance so far, and the guard). ``memo``: one episode's :class:`ClearanceMemo`,
        which skips box queries that cannot measure anything (the same answer)."""
        x, y = float(data.xpos[self.handles.base_body, 0]), float(data.xpos[self.handles.base_body, 1])
        best = min(reach, floor)
        r3 = self._reach_3d
        if self.pool is not None and (memo is None or memo.may_measure(0, x, y, reach, r3, best)):
            # the walls live in the scene: measure there, robot geom poses copied over
            index = self.pool.walls.index
            n, nearest = index.nearest(x, y, float(reach), square=True)
            if memo is not None:
                memo.queried(0, x, y, reach, nearest if n else math.inf)
            if n and nearest - r3 < best:
                ids, dist = index.last(n)
                geoms = self.pool.sync_robot_geoms(data, self._robot_collide).tolist()
                best = _nearest_first(self.scene_model, self.pool.scene_data, geoms, self.pool.walls.ids[ids],
                                      dist, best, reach, r3)
        lo, hi = self._wall_lo, self._wall_hi
        if len(lo) and (memo is None or memo.may_measure(1, x, y, reach, r3, best)):
            near = np.flatnonzero((lo[:, 0] < x + reach) & (hi[:, 0] > x - reach)
                                  & (lo[:, 1] < y + reach) & (hi[:, 1] > y - reach))
            dist = None
            if len(near):
                dx = np.maximum(np.maximum(lo[near, 0] - x, x - hi[near, 0]), 0.0)
                dy = np.maximum(np.maximum(lo[near, 1] - y, y - hi[near, 1]), 0.0)
                dist = np.hypot(dx, dy)
                best = _nearest_first(self.model, data, self._robot_collide_list, self._solid_ids[near],
                                      dist, best, reach, r3)
            if memo is not None:
                memo.queried(1, x, y, reach, float(dist.min()) if dist is not None else math.inf)
        return float(best)


class ClearanceMemo:
    """The last box queries of one episode's :meth:`SimWorld.clearance` (the pool's walls, the
    scene's solids), so that the next can skip a query that would measure nothing.

    A query at p lists the boxes meeting the open square of half-side ``reach`` round p and
    measures none unless the nearest box distance d less the robot's 3-D reach is below the best
    needed. Box distance moves by at most the robot's move m, and a box outside that square lay
    at least ``reach`` from p, so from a point m away every listed box is at least min(d, reach)
    - m away: while that less the reach is no nearer than the best needed (less 1 nm, for the
    rounding) the query is skipped, with the same answer. The solids do not move."""

    __slots__ = ("_last",)
    MARGIN = 1e-9

    def __init__(self):
        self._last = [None, None]     # per query kind: (x, y, reach, nearest box distance)

    def may_measure(self, kind: int, x: float, y: float, reach: float, reach_3d: float, best: float) -> bool:
        last = self._last[kind]
        if last is None or last[2] != reach:
            return True
        bound = min(last[3], reach) - math.hypot(x - last[0], y - last[1])
        return bound - reach_3d < best + self.MARGIN

    def queried(self, kind: int, x: float, y: float, reach: float, nearest: float) -> None:
        self._last[kind] = (x, y, reach, nearest)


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
    passed = getattr(world, "_valid_poses", None)     # a built world's scene never changes: a pass holds
    if passed is not None and (x, y, yaw) in passed:
        return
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
    hits, off = footprint_hits(f, cm.cost, polygon, (x, y, yaw), value=LETHAL)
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
    if passed is not None:
        if len(passed) >= 4096:
            passed.clear()
        passed.add((x, y, yaw))
