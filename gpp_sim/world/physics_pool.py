"""Physics and lidar cost that do not grow with the map: pools of wall slots refilled near the robot.

MuJoCo spends time on every geom of a model at every step, touched or not
(docs/physics.md has the profile: forward kinematics of each static geom, the
broad phase's per-geom loops, the mid phase's tree over the world body), and a
360-ray ``mj_multiRay`` visits every geom once per scan. So a world is compiled
three times from its spec:

- the *scene* model holds every wall (and the obstacles and actors); it is never
  stepped. The renderer (video: :meth:`CollisionPool.scene_state` copies the physics
  step's kinematic results in), the clearance query (robot geom poses copied in) and
  the start/goal pose checks use it.
- the *physics* model holds the robot without its visual-only geoms (they take part in
  nothing but cost forward kinematics every step), the floor, the scenario's obstacles and actors
  (ordinary geoms: they are near the robot or moving anyway) and ``collision_pool_size`` box
  *slots* in the world body (geom group ``POOL_GROUP``, the walls' default class,
  so the walls' contact parameters). Before each control period
  :meth:`CollisionPool.update` makes sure the slots hold every scene wall box
  within ``collision_pool_radius`` of where the robot may be until the next call,
  reloading them (pose, size, bounding sphere and box, and a refit of the world
  body's bounding-volume tree) when the robot has moved too far from the last fill
  centre. Unused slots sit parked under the floor with contacts disabled.
- the *ray* model holds the floor, the obstacles, the actors (their poses copied from
  the physics data before each scan), the robot's collision geoms (which the lidar never sees) and
  ``lidar_pool_size`` slots refilled with every wall within ``lidar_pool_radius``
  of the scan origin whenever a scan could reach past the last fill
  (:meth:`CollisionPool.ray_target`); parked ray slots sit in a geom group the
  lidar does not cast over.

A slot holding a wall is the same box with the same contact parameters as the
wall in the full world, so contacts, scans, and with them the trajectory, are the
same (tests/test_physics_pool.py compares runs, scans and video frames exactly).

Safety: during one control period no robot point moves farther than the loop's
contact guard (:func:`gpp_sim.sim.contact_guard`: the wheel speed limit, the
farthest collision point from the axle ``SimWorld.reach_m``, a margin of 2); every
wall the robot can touch before the next update then lies within ``reach + guard``
of the fill centre plus the distance already moved. A ``collision_pool_radius`` below
that, or a ``lidar_pool_radius`` below the lidar's ray cutoff, is a ``ConfigError`` naming the smallest safe value,
and so is a pool size smaller than the largest number of wall boxes within the
radius of any free cell of the map (computed when the pool is built).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np
from ..kernels import njit

from ..param_reader import read_dataclass
from ..errors import ConfigError

POOL_GROUP = 4                  # contact slots: not drawn by default, not seen by the lidar (groups 0-1)
RAY_GROUP = 1                   # ray slots holding a wall: the walls' group, seen by the lidar
RAY_PARK_GROUP = 5              # parked ray slots: skipped by the lidar's group filter
SLOT_PREFIX = "pool_"
PARK_DEPTH = -10.0              # parked slots: this far under the floor, contacts off
PARK_HALF = 0.01
RADIUS_SLACK = 0.01             # m added to the smallest safe radius


@dataclass(frozen=True)
class PoolParams:
    """``collision_pool``: use the pools (False: step and ray-cast the full-wall world, the
    reference); ``collision_pool_radius`` (m): walls within this distance of the fill
    centre are loaded into the physics model; ``collision_pool_size``: its number of
    slots (None: the smallest safe number for the map and radius); ``lidar_pool_*``:
    the same for the model the lidar casts into (radius at least the lidar's cutoff,
    range_max + 1 m)."""

    collision_pool: bool = True
    collision_pool_radius: float = 0.35         # safe down to 5 Hz control (0.28 m needed there)
    collision_pool_size: int | None = None
    lidar_pool_radius: float = 5.0
    lidar_pool_size: int | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.collision_pool, bool):
            raise ConfigError(f"collision_pool must be true or false, got {self.collision_pool!r}")
        for name in ("collision_pool_radius", "lidar_pool_radius"):
            r = getattr(self, name)
            if isinstance(r, bool) or not isinstance(r, (int, float)) or not math.isfinite(r) or r <= 0:
                raise ConfigError(f"{name} must be a number > 0 (metres), got {r!r}")
        for name in ("collision_pool_size", "lidar_pool_size"):
            n = getattr(self, name)
            if n is not None and (isinstance(n, bool) or not isinstance(n, int) or n < 1):
                raise ConfigError(f"{name} must be an integer >= 1 (or null for automatic), got {n!r}")

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any], *, source: str = "parameters") -> "PoolParams":
        """Build from a flat dict (e.g. YAML), ignoring keys of other components (types and ranges checked)."""
        return read_dataclass(cls, values, source=source)


# ---------------------------------------------------------------- wall index
@njit(cache=True)
def _cell_span(xlo, ylo, xhi, yhi, x0, y0, cell, nx, ny):
    """Grid cells (clamped, inclusive) covered by the box [xlo, xhi] x [ylo, yhi]."""
    c0 = min(max(int((xlo - x0) / cell), 0), nx - 1)
    c1 = min(max(int((xhi - x0) / cell), 0), nx - 1)
    r0 = min(max(int((ylo - y0) / cell), 0), ny - 1)
    r1 = min(max(int((yhi - y0) / cell), 0), ny - 1)
    return c0, c1, r0, r1


@njit(cache=True)
def _grid_build(lo, hi, x0, y0, cell, nx, ny):
    n = lo.shape[0]
    counts = np.zeros(nx * ny + 1, np.int64)
    for b in range(n):
        c0, c1, r0, r1 = _cell_span(lo[b, 0], lo[b, 1], hi[b, 0], hi[b, 1], x0, y0, cell, nx, ny)
        for r in range(r0, r1 + 1):
            for c in range(c0, c1 + 1):
                counts[r * nx + c + 1] += 1
    ptr = np.cumsum(counts)
    ids = np.empty(ptr[-1], np.int32)
    fill = ptr[:-1].copy()
    for b in range(n):
        c0, c1, r0, r1 = _cell_span(lo[b, 0], lo[b, 1], hi[b, 0], hi[b, 1], x0, y0, cell, nx, ny)
        for r in range(r0, r1 + 1):
            for c in range(c0, c1 + 1):
                k = r * nx + c
                ids[fill[k]] = b
                fill[k] += 1
    return ptr, ids


@njit(cache=True)
def _grid_query(ptr, ids, lo, hi, x0, y0, cell, nx, ny, px, py, radius, square, stamp, tick, out_ids, out_dist):
    c0, c1, r0, r1 = _cell_span(px - radius, py - radius, px + radius, py + radius, x0, y0, cell, nx, ny)
    n = 0
    r2 = radius * radius
    for r in range(r0, r1 + 1):
        for c in range(c0, c1 + 1):
            k = r * nx + c
            for j in range(ptr[k], ptr[k + 1]):
                b = ids[j]
                if stamp[b] == tick:
                    continue
                stamp[b] = tick
                dx = max(lo[b, 0] - px, 0.0, px - hi[b, 0])
                dy = max(lo[b, 1] - py, 0.0, py - hi[b, 1])
                d2 = dx * dx + dy * dy
                if square:  # open square overlap, as SimWorld.clearance's full-wall query
                    ok = (lo[b, 0] < px + radius and hi[b, 0] > px - radius
                          and lo[b, 1] < py + radius and hi[b, 1] > py - radius)
                else:
                    ok = d2 <= r2
                if ok:
                    if n < out_ids.shape[0]:
                        out_ids[n] = b
                        out_dist[n] = math.sqrt(d2)
                    n += 1
    return n


@njit(cache=True)
def _grid_nearest(ptr, ids, lo, hi, x0, y0, cell, nx, ny, px, py, radius, square, stamp, tick, out_ids, out_dist):
    """:func:`_grid_query` and the least distance it found (inf if none)."""
    n = _grid_query(ptr, ids, lo, hi, x0, y0, cell, nx, ny, px, py, radius, square, stamp, tick, out_ids, out_dist)
    best = np.inf
    for k in range(min(n, out_dist.shape[0])):
        best = min(best, out_dist[k])
    return n, best


@njit(cache=True)
def _max_within(lo, hi, x0, y0, res, free, radius):
    """Largest number of boxes within ``radius`` of the centre of a ``free`` cell."""
    h, w = free.shape
    count = np.zeros((h, w), np.int32)
    r2 = radius * radius
    for b in range(lo.shape[0]):
        c0 = max(0, int((lo[b, 0] - radius - x0) / res) - 1)
        c1 = min(w, int((hi[b, 0] + radius - x0) / res) + 2)
        r0 = max(0, int((lo[b, 1] - radius - y0) / res) - 1)
        r1 = min(h, int((hi[b, 1] + radius - y0) / res) + 2)
        for i in range(r0, r1):
            py = y0 + (i + 0.5) * res
            dy = max(lo[b, 1] - py, 0.0, py - hi[b, 1])
            for j in range(c0, c1):
                px = x0 + (j + 0.5) * res
                dx = max(lo[b, 0] - px, 0.0, px - hi[b, 0])
                if dx * dx + dy * dy <= r2:
                    count[i, j] += 1
    best = 0
    for i in range(h):
        for j in range(w):
            if free[i, j] and count[i, j] > best:
                best = count[i, j]
    return best


class WallIndex:
    """Uniform grid over the xy bounding boxes of static boxes: which lie within r of a point."""

    def __init__(self, lo: np.ndarray, hi: np.ndarray, *, cell: float = 0.5):
        self.lo = np.ascontiguousarray(lo, dtype=np.float64)
        self.hi = np.ascontiguousarray(hi, dtype=np.float64)
        n = len(self.lo)
        if n:
            x0, y0 = self.lo.min(axis=0) - cell
            x1, y1 = self.hi.max(axis=0) + cell
        else:
            x0 = y0 = 0.0
            x1 = y1 = cell
        self.x0, self.y0, self.cell = float(x0), float(y0), float(cell)
        self.nx = max(1, int(math.ceil((x1 - x0) / cell)))
        self.ny = max(1, int(math.ceil((y1 - y0) / cell)))
        self.ptr, self.ids = _grid_build(self.lo, self.hi, self.x0, self.y0, self.cell, self.nx, self.ny)
        self._stamp = np.zeros(n, np.int64)
        self._tick = 0
        self._ids = np.empty(max(n, 1), np.int32)
        self._dist = np.empty(max(n, 1), np.float64)

    def nearest(self, x: float, y: float, radius: float, *, square: bool = False) -> tuple[int, float]:
        """(how many boxes :meth:`query` finds, the least of their distances or inf); the boxes
        themselves are ``query``'s unordered answer until the next query: :meth:`last`."""
        self._tick += 1
        return _grid_nearest(self.ptr, self.ids, self.lo, self.hi, self.x0, self.y0, self.cell, self.nx, self.ny,
                             x, y, radius, square, self._stamp, self._tick, self._ids, self._dist)

    def last(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """The last query's ``n`` boxes and distances (unordered)."""
        return self._ids[:n], self._dist[:n]

    def query(self, x: float, y: float, radius: float, *, square: bool = False,
              ordered: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """Indices of the boxes whose xy bounding box lies within ``radius`` of (x, y) (``square``:
        overlaps the open square of half-side ``radius``), and their distances (ascending indices
        if ``ordered``). The arrays are reused by the next query."""
        self._tick += 1
        n = _grid_query(self.ptr, self.ids, self.lo, self.hi, self.x0, self.y0, self.cell, self.nx, self.ny,
                        x, y, radius, square, self._stamp, self._tick, self._ids, self._dist)
        if not ordered:
            return self.last(n)
        order = np.argsort(self._ids[:n], kind="stable")
        return self._ids[:n][order], self._dist[:n][order]


@njit(cache=True)
def _refit_tree(aabb, child, nodeid, adr, num, leaf_box, leaf_of_geom):
    """Refit the bounding boxes of one body's tree (parents precede children): leaves from ``leaf_box``."""
    for i in range(adr + num - 1, adr - 1, -1):
        g = nodeid[i]
        if g >= 0:
            k = leaf_of_geom[g]
            if k >= 0:
                for j in range(6):
                    aabb[i, j] = leaf_box[k, j]
            continue
        a = adr + child[i, 0]
        b = adr + child[i, 1]
        for j in range(3):
            lo = min(aabb[a, j] - aabb[a, j + 3], aabb[b, j] - aabb[b, j + 3])
            hi = max(aabb[a, j] + aabb[a, j + 3], aabb[b, j] + aabb[b, j + 3])
            aabb[i, j] = 0.5 * (hi + lo)
            aabb[i, j + 3] = 0.5 * (hi - lo)


@njit(cache=True)
def _load_slots(ids, slots, gpos, gquat, gsize, grbound, gaabb, gcontype, gconaff, ggroup, wpos, wquat, wsize,
                wrbound, whalf, wleaf, contype, conaffinity, contacts, ray_group, park_group, x, y, depth, half,
                slot_box, held):
    n = ids.shape[0]
    for k in range(slots.shape[0]):
        g = slots[k]
        if k < n:
            b = ids[k]
            for j in range(3):
                gpos[g, j] = wpos[b, j]
                gsize[g, j] = wsize[b, j]
                gaabb[g, 3 + j] = whalf[b, j]
            for j in range(4):
                gquat[g, j] = wquat[b, j]
            grbound[g] = wrbound[b]
            for j in range(6):
                slot_box[k, j] = wleaf[b, j]
            held[k] = b
            on = True
        else:
            gpos[g, 0] = x
            gpos[g, 1] = y
            gpos[g, 2] = depth
            gquat[g, 0] = 1.0
            for j in range(1, 4):
                gquat[g, j] = 0.0
            for j in range(3):
                gsize[g, j] = half
                gaabb[g, 3 + j] = half
            grbound[g] = half * math.sqrt(3.0)
            slot_box[k, 0] = x
            slot_box[k, 1] = y
            slot_box[k, 2] = depth
            for j in range(3, 6):
                slot_box[k, j] = half
            held[k] = -1
            on = False
        if contacts:
            gcontype[g] = contype if on else 0
            gconaff[g] = conaffinity if on else 0
        else:
            ggroup[g] = ray_group if on else park_group


def _reshape_tree(model, body: int, slots: np.ndarray) -> None:
    """Give ``body``'s bounding-volume tree a fixed shape that suits the pool: the root's first
    child holds the body's other geoms (the floor), its second a balanced tree over the slots in
    index order. Fills use the first slots and park the rest, so the parked ones form whole
    subtrees that the mid phase rejects with one box test each, wherever they were compiled."""
    adr, num = int(model.body_bvhadr[body]), int(model.body_bvhnum[body])
    nodeid = model.bvh_nodeid[adr:adr + num]
    leaves = nodeid[nodeid >= 0]
    slot_set = set(int(g) for g in slots)
    others = [int(g) for g in leaves if int(g) not in slot_set]
    if len(leaves) != len(others) + len(slots) or num != 2 * len(leaves) - 1 or not others:
        return  # not the expected full binary tree over the floor and the slots: keep MuJoCo's
    old_box = {int(g): model.bvh_aabb[adr + i].copy() for i, g in enumerate(nodeid) if g >= 0}
    child = np.full((num, 2), -1, np.int32)
    ids = np.full(num, -1, np.int32)
    depth = np.zeros(num, np.int32)
    boxes = model.bvh_aabb[adr:adr + num].copy()
    count = [0]

    def build(items: list[int], d: int) -> int:
        k = count[0]
        count[0] += 1
        depth[k] = d
        if len(items) == 1:
            ids[k] = items[0]
            boxes[k] = old_box[items[0]]
        else:
            h = len(items) // 2
            child[k, 0] = build(items[:h], d + 1)
            child[k, 1] = build(items[h:], d + 1)
        return k

    k = count[0]
    count[0] += 1
    child[k, 0] = build(others, 1)
    child[k, 1] = build([int(g) for g in slots], 1)
    model.bvh_child[adr:adr + num] = child
    model.bvh_nodeid[adr:adr + num] = ids
    model.bvh_depth[adr:adr + num] = depth
    model.bvh_aabb[adr:adr + num] = boxes


def _quat_mats(quat: np.ndarray) -> np.ndarray:
    w, x, y, z = quat.T
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)], -2)


# Contact parameters a slot must share with every wall it may hold.
_CONTACT_FIELDS = ("geom_friction", "geom_solref", "geom_solimp", "geom_condim", "geom_margin", "geom_gap",
                   "geom_priority", "geom_solmix", "geom_contype", "geom_conaffinity", "geom_type")


class SceneWalls:
    """The scene's static wall boxes: poses, sizes, bounds and a grid index over their xy extents."""

    def __init__(self, scene_model, wall_ids: np.ndarray):
        sm = scene_model
        self.ids = np.asarray(wall_ids, dtype=np.int32)       # scene geom id of wall k
        self.pos = sm.geom_pos[self.ids].copy()
        self.quat = sm.geom_quat[self.ids].copy()
        self.size = sm.geom_size[self.ids].copy()
        self.rbound = sm.geom_rbound[self.ids].copy()
        self.aabb_half = sm.geom_aabb[self.ids, 3:].copy()
        half_world = np.einsum("nij,nj->ni", np.abs(_quat_mats(self.quat)), self.aabb_half)
        self.leaf = np.hstack([self.pos, half_world])          # world-frame bounding box of each wall
        self.lo = self.pos[:, :2] - half_world[:, :2]
        self.hi = self.pos[:, :2] + half_world[:, :2]
        self.index = WallIndex(self.lo, self.hi)
        self.contype = int(sm.geom_contype[self.ids[0]]) if len(self.ids) else 1
        self.conaffinity = int(sm.geom_conaffinity[self.ids[0]]) if len(self.ids) else 1

    def __len__(self) -> int:
        return len(self.ids)


class SlotPool:
    """Box slots of one model that take the poses of the scene walls near a point.

    ``park='contacts'``: unused slots lose their contact bits (physics model);
    ``park='rays'``: they move to geom group ``RAY_PARK_GROUP`` that no lidar casts
    over, and the model's own ``data`` gets its kinematics recomputed after a fill.
    """

    def __init__(self, model, slot_ids: np.ndarray, walls: SceneWalls, radius: float, *, park: str,
                 data=None):
        self.model = model
        self.data = data
        self.slot_ids = np.asarray(slot_ids, dtype=np.int32)
        self.size = len(self.slot_ids)
        self.walls = walls
        self.radius = float(radius)
        self.park = park
        self._bvh = (int(model.body_bvhadr[0]), int(model.body_bvhnum[0]))
        self._slot_of_geom = np.full(model.ngeom, -1, np.int32)
        self._slot_of_geom[self.slot_ids] = np.arange(self.size, dtype=np.int32)
        _reshape_tree(model, 0, self.slot_ids)
        self._slot_box = np.zeros((self.size, 6))
        self.held = np.full(self.size, -1, np.int32)          # wall index in slot s, -1: parked
        m = model  # views into the model's arrays, taken once (each attribute access makes a new one)
        self._views = (m.geom_pos, m.geom_quat, m.geom_size, m.geom_rbound, m.geom_aabb, m.geom_contype,
                       m.geom_conaffinity, m.geom_group)
        self.refills = 0
        self.overflows = 0
        self.max_held = 0
        self.cx = self.cy = math.inf                          # centre of the last fill
        self.park_all()

    def fill(self, x: float, y: float) -> None:
        """Load every wall within ``radius`` of (x, y) into the slots (the nearest first if too many)."""
        w = self.walls
        ids, dist = w.index.query(x, y, self.radius)
        if len(ids) > self.size:
            self.overflows += 1
            ids = np.sort(ids[np.argsort(dist, kind="stable")[:self.size]])
        self._load(ids, x, y)
        self.cx, self.cy = x, y
        self.refills += 1
        self.max_held = max(self.max_held, len(ids))

    def _load(self, ids: np.ndarray, x: float, y: float) -> None:
        """Slots 0..n-1 take walls ``ids``, the rest are parked at (x, y) under the floor; tree refitted."""
        w, v = self.walls, self._views
        _load_slots(np.ascontiguousarray(ids, dtype=np.int32), self.slot_ids, *v, w.pos, w.quat, w.size, w.rbound,
                    w.aabb_half, w.leaf, w.contype, w.conaffinity, self.park == "contacts", RAY_GROUP,
                    RAY_PARK_GROUP, float(x), float(y), PARK_DEPTH, PARK_HALF, self._slot_box, self.held)
        m = self.model
        _refit_tree(m.bvh_aabb, m.bvh_child, m.bvh_nodeid, self._bvh[0], self._bvh[1], self._slot_box,
                    self._slot_of_geom)
        if self.data is not None:
            import mujoco

            mujoco.mj_kinematics(m, self.data)

    def park_all(self) -> None:
        """Empty every slot and forget the fill centre."""
        self._load(np.zeros(0, np.int32), 0.0, 0.0)
        self.cx = self.cy = math.inf

    def within(self, x: float, y: float, margin: float) -> bool:
        """True if the disc of radius ``margin`` round (x, y) lies inside the last fill's disc."""
        d = math.hypot(x - self.cx, y - self.cy)
        return d + margin <= self.radius

    def wall_of(self, geom: int) -> int:
        """Scene geom id of the wall slot geom ``geom`` holds (-1 if parked); other geoms map to themselves."""
        k = int(self._slot_of_geom[geom]) if 0 <= geom < len(self._slot_of_geom) else -1
        if k < 0:
            return int(geom)
        w = int(self.held[k])
        return int(self.walls.ids[w]) if w >= 0 else -1

    def held_walls(self) -> np.ndarray:
        """Scene geom ids of the walls the slots hold now."""
        return self.walls.ids[self.held[self.held >= 0]]


def _add_slots(spec, parent, n: int, group: int) -> None:
    import mujoco

    for k in range(n):
        spec.worldbody.add_geom(parent, name=f"{SLOT_PREFIX}{k}", type=mujoco.mjtGeom.mjGEOM_BOX,
                                pos=[0.0, 0.0, PARK_DEPTH], size=[PARK_HALF] * 3, group=group,
                                quat=[1.0, 0.0, 0.0, 0.0])


def _slot_ids(model, n: int) -> np.ndarray:
    import mujoco

    return np.array([mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, f"{SLOT_PREFIX}{k}") for k in range(n)],
                    dtype=np.int32)


def _check_size(name: str, size: int | None, need: int, radius_name: str, radius: float, source: str) -> int:
    if size is None:
        return max(need, 1)
    if size < need:
        raise ConfigError(f"{name} {size} cannot hold the {need} wall boxes that lie within {radius_name} "
                          f"{radius:g} m of a free cell of {source}; set {name} >= {need} (or leave it unset "
                          "for the smallest safe size)")
    return size


class CollisionPool:
    """A scene (every wall, never stepped), its physics model and its ray model, with their wall slots.

    ``model``: the robot, the floor, the obstacles, the actors and ``contact.size`` wall
    slots (what is stepped); ``ray_model``/``ray_data``: the same without the contact slots
    (the robot ignored by the lidar) and ``rays.size`` slots for the walls within the lidar's reach; ``scene_model``/
    ``scene_data``: every wall (rendering, clearance).
    """

    def __init__(self, scene_model, walls: SceneWalls, contact: SlotPool, rays: SlotPool, *, base_body: int,
                 needed_size: int, needed_lidar_size: int):
        import mujoco

        self.scene_model = scene_model
        self.scene_data = mujoco.MjData(scene_model)
        mujoco.mj_forward(scene_model, self.scene_data)
        self.walls = walls
        self.contact = contact
        self.rays = rays
        self.model = contact.model
        self.ray_model, self.ray_data = rays.model, rays.data
        # geoms of bodies other than the world (robot, actors): physics id -> scene id, -> ray model id
        self.mover_map = _body_geom_map(self.model, scene_model)
        self._movers = np.flatnonzero(self.mover_map >= 0)
        self._ray_map = _body_geom_map(self.model, self.ray_model)[self._movers]
        # the same rows as slices where they are consecutive (the usual case): cheaper to copy
        self._ray_rows = (rows_slice(self._ray_map), rows_slice(self._movers))
        # scene geoms of moving bodies the physics model lacks (the robot's visuals): posed for rendering
        moving = np.flatnonzero(scene_model.geom_bodyid > 0)
        self._scene_only = np.setdiff1d(moving, self.mover_map[self._movers]).astype(np.int32)
        self.base_body = int(base_body)
        self.needed_size = needed_size
        self.needed_lidar_size = needed_lidar_size
        self.slack = -math.inf                                 # set by prepare()
        self.ray_cutoff = math.inf
        self._ray_views = None                                  # ray_target's array views

    # ------------------------------------------------------------ construction
    @classmethod
    def build(cls, spec, scene_model, params: PoolParams, *, wall_group: int, wall_class: str, free_mask=None,
              frame=None, source: str = "the map", like: "CollisionPool | None" = None) -> "CollisionPool":
        """Physics and ray models from ``spec``: the scene's spec without its walls (slots of default
        class ``wall_class`` are added to it); ``scene_model`` holds the walls in ``wall_group``.

        ``free_mask``/``frame``: where the robot's centre may be (cells of an occupancy
        grid); an automatic pool size is the most wall boxes within the radius of any
        of those cells (every cell of the walls' extent when not given). ``like``: a pool of the
        same walls and settings (another scene of the same map) whose wall index and sizes are reused.
        """
        import mujoco

        from .robot import BASE_BODY, RobotHandles

        sm = scene_model
        wall_ids = np.flatnonzero((sm.geom_bodyid == 0) & (sm.geom_group == wall_group)).astype(np.int32)
        r_contact = params.collision_pool_radius
        r_rays = params.lidar_pool_radius
        if (like is not None and np.array_equal(like.walls.ids, wall_ids) and like.contact.radius == r_contact
                and like.rays.radius == r_rays):
            walls, need, need_rays = like.walls, like.needed_size, like.needed_lidar_size
        else:
            walls = SceneWalls(sm, wall_ids)
            need = _capacity(sm, wall_ids, r_contact, free_mask, frame)
            need_rays = _capacity(sm, wall_ids, r_rays, free_mask, frame)
        size = _check_size("collision_pool_size", params.collision_pool_size, need, "collision_pool_radius",
                           r_contact, source)
        ray_size = _check_size("lidar_pool_size", params.lidar_pool_size, need_rays, "lidar_pool_radius",
                               r_rays, source)
        parent = spec.find_default(wall_class)
        if parent is None:
            raise ConfigError(f"the world spec lacks the wall default class {wall_class!r}")
        _drop_visual_geoms(spec)
        ray_spec = spec.copy()
        _add_slots(spec, parent, size, POOL_GROUP)
        model = spec.compile()
        _add_slots(ray_spec, parent, ray_size, RAY_PARK_GROUP)
        ray_model = ray_spec.compile()
        for m in (model, ray_model):
            m.opt.timestep = sm.opt.timestep
        slots, ray_slots = _slot_ids(model, size), _slot_ids(ray_model, ray_size)
        if len(wall_ids):
            for name in _CONTACT_FIELDS:
                a, b = getattr(sm, name)[wall_ids], getattr(model, name)[slots]
                if not (a == a[:1]).all() or not (b == a[:1]).all():
                    raise ConfigError(f"the walls' contact parameters ({name}) differ from one another or from "
                                      "the pool slots; the collision pool needs walls of one class")
        hs, hp = RobotHandles.from_model(sm), RobotHandles.from_model(model)
        rs, rp = np.array(sorted(hs.collision_geoms)), np.array(sorted(hp.collision_geoms))
        if len(rs) != len(rp) or not (sm.geom_size[rs] == model.geom_size[rp]).all():
            raise ConfigError("the robot differs between the scene and the physics model")
        for n in ("nbody", "nsite", "ncam", "nlight", "njnt", "nq", "nv", "na", "nu"):
            if getattr(sm, n) != getattr(model, n):
                raise ConfigError(f"the scene and the physics model differ in {n}; the pool removes wall geoms only")
        contact = SlotPool(model, slots, walls, r_contact, park="contacts")
        ray_data = mujoco.MjData(ray_model)
        rays = SlotPool(ray_model, ray_slots, walls, r_rays, park="rays", data=ray_data)
        base = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, BASE_BODY)
        return cls(sm, walls, contact, rays, base_body=base, needed_size=need, needed_lidar_size=need_rays)

    # ------------------------------------------------------------ run-time
    def prepare(self, reach: float, guard: float, control_period: float, *,
                ray_cutoff: float | None = None) -> None:
        """Check the radii against the robot's reach plus its travel bound per control period
        (``guard``, :func:`gpp_sim.sim.contact_guard`) and the lidar's cutoff; empty the slots."""
        need = reach + guard + RADIUS_SLACK
        r = self.contact.radius
        if r < need:
            raise ConfigError(
                f"collision_pool_radius {r:g} m is below the smallest safe value {need:.3f} m for a control "
                f"period of {control_period:g} s (robot reach {reach:.3f} m + travel bound {guard:.3f} m + "
                f"{RADIUS_SLACK:g} m); set collision_pool_radius >= {math.ceil(need * 1000) / 1000:.3f} "
                "or raise controller_frequency")
        if ray_cutoff is not None and self.rays.radius < ray_cutoff:
            raise ConfigError(
                f"lidar_pool_radius {self.rays.radius:g} m is below the lidar's ray cutoff {ray_cutoff:g} m "
                f"(range_max + 1 m), so walls the lidar can see would be missing; set lidar_pool_radius >= "
                f"{ray_cutoff:g}")
        self.slack = r - (reach + guard)
        self.ray_cutoff = math.inf if ray_cutoff is None else float(ray_cutoff)
        self.contact.park_all()
        self.rays.park_all()

    def update(self, data) -> bool:
        """Refill the contact slots if the robot may reach past what they hold before the next call."""
        x, y, _ = data.xpos[self.base_body].tolist()
        c = self.contact
        dx, dy = x - c.cx, y - c.cy
        if dx * dx + dy * dy <= self.slack * self.slack:
            return False
        c.fill(x, y)
        return True

    def ray_target(self, origin, data) -> tuple:
        """(model, data) holding every wall within the lidar cutoff of ``origin`` (refilled if needed)
        and the moving geoms (actors) where they are in the physics ``data``."""
        x, y = float(origin[0]), float(origin[1])
        if not self.rays.within(x, y, self.ray_cutoff):
            self.rays.fill(x, y)
        rd = self.ray_data
        views = self._ray_views
        if views is None or views[0] is not data:
            # (ray data, physics data) array pairs, taken once per physics data (each attribute
            # access of a MuJoCo struct makes a new view); the ray cast culls by body frames
            # too: bodies share ids
            pairs = [(getattr(rd, name), getattr(data, name)) for name in _BODY_POSE]
            views = self._ray_views = (data, pairs, rd.geom_xpos, data.geom_xpos, rd.geom_xmat, data.geom_xmat)
        _, pairs, to_pos, from_pos, to_mat, from_mat = views
        for dst, src in pairs:
            dst[:] = src
        to, frm = self._ray_rows
        to_pos[to] = from_pos[frm]
        to_mat[to] = from_mat[frm]
        return self.ray_model, rd

    # ------------------------------------------------------------ queries
    def is_slot(self, geom: int) -> bool:
        """Whether physics geom ``geom`` is a wall slot."""
        return 0 <= geom < len(self.contact._slot_of_geom) and self.contact._slot_of_geom[geom] >= 0

    def wall_of(self, geom: int) -> int:
        """Scene geom id of the wall a physics geom stands for (slots; -1 if parked), the geom itself otherwise."""
        return self.contact.wall_of(geom)

    def walls_in_square(self, x: float, y: float, half: float) -> np.ndarray:
        """Scene geom ids of the walls whose xy bounding box overlaps the open square of half-side ``half``."""
        ids, _ = self.walls.index.query(x, y, half, square=True, ordered=False)
        return self.walls.ids[ids] if len(ids) else ids

    def sync_robot_geoms(self, data, geoms) -> np.ndarray:
        """Copy the poses of physics robot geoms ``geoms`` into the scene data; their scene ids."""
        s = self.mover_map[geoms]
        sd = self.scene_data
        sd.geom_xpos[s] = data.geom_xpos[geoms]
        sd.geom_xmat[s] = data.geom_xmat[geoms]
        return s

    def scene_state(self, data):
        """The scene data showing ``data``'s state, for rendering: the kinematic results are copied
        as computed by the last step (bodies, sites, cameras and lights share ids; robot and
        actor geoms are mapped, the robot's visual geoms posed from their bodies), so a frame is exactly the frame of the full-wall world in the same state."""
        sd = self.scene_data
        for name in _STATE_COPY:
            getattr(sd, name)[:] = getattr(data, name)
        sd.time = data.time
        movers = self._movers
        sd.geom_xpos[self.mover_map[movers]] = data.geom_xpos[movers]
        sd.geom_xmat[self.mover_map[movers]] = data.geom_xmat[movers]
        self._pose_scene_only(sd)
        return sd

    def _pose_scene_only(self, sd) -> None:
        """Geom poses of the scene-only geoms from their bodies' copied frames, by the call
        mj_kinematics itself makes for every geom (so equal to the full world's, bit for bit)."""
        import mujoco

        sm = self.scene_model
        for g in self._scene_only:
            mujoco.mj_local2Global(sd, sd.geom_xpos[g], sd.geom_xmat[g], sm.geom_pos[g], sm.geom_quat[g],
                                   int(sm.geom_bodyid[g]), int(sm.geom_sameframe[g]))


def rows_slice(ids: np.ndarray):
    """``ids`` as the slice it equals when they are consecutive ascending, else ``ids`` itself."""
    ids = np.asarray(ids)
    if len(ids) and (np.diff(ids) == 1).all():
        return slice(int(ids[0]), int(ids[-1]) + 1)
    return ids


# mjData body poses (the ray model has the physics model's bodies).
_BODY_POSE = ("xpos", "xquat", "xmat", "xipos", "ximat")
# mjData fields sized by bodies, sites, cameras, lights or joints: equal between scene and physics model.
_STATE_COPY = ("qpos", "qvel", "act", "ctrl", "mocap_pos", "mocap_quat", "xpos", "xquat", "xmat", "xipos", "ximat", "subtree_com",
               "site_xpos", "site_xmat", "cam_xpos", "cam_xmat", "light_xpos", "light_xdir", "xanchor", "xaxis")


def _body_geom_map(model, other) -> np.ndarray:
    """Per geom of ``model``: the id of the geom of the same name in ``other`` for geoms of bodies other
    than the world body (bodies share ids), -1 for world geoms."""
    import mujoco

    out = np.full(model.ngeom, -1, np.int32)
    for g in np.flatnonzero(model.geom_bodyid > 0):
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, int(g))
        o = mujoco.mj_name2id(other, mujoco.mjtObj.mjOBJ_GEOM, name) if name else -1
        if o < 0 or int(other.geom_bodyid[o]) != int(model.geom_bodyid[g]):
            raise ConfigError(f"geom {name or g!r} of body {int(model.geom_bodyid[g])} has no namesake on the same "
                              "body in the other model; the collision pool needs named robot and actor geoms")
        out[g] = o
    return out


def _drop_visual_geoms(spec) -> None:
    """Remove the geoms of bodies other than the world body that are visual only (the robot's
    ``visual`` class: no contact bits, mass 0): the stepped and ray models need none of them."""
    from .robot import VISUAL_GROUP

    world = spec.worldbody
    for g in list(spec.geoms):
        if g.parent != world and g.group == VISUAL_GROUP and not g.contype and not g.conaffinity:
            spec.delete(g)


def _capacity(scene_model, walls: np.ndarray, radius: float, free_mask, frame) -> int:
    """Most wall boxes within ``radius`` (+ half a cell diagonal) of a cell where the robot's centre may be."""
    if not len(walls):
        return 0
    pos, half = scene_model.geom_pos[walls], scene_model.geom_aabb[walls, 3:]
    rot = np.abs(_quat_mats(scene_model.geom_quat[walls]))
    hw = np.einsum("nij,nj->ni", rot, half)
    lo, hi = pos[:, :2] - hw[:, :2], pos[:, :2] + hw[:, :2]
    if free_mask is None:
        res = 0.05
        x0, y0 = lo.min(axis=0) - radius
        w = int(math.ceil((hi[:, 0].max() + radius - x0) / res))
        h = int(math.ceil((hi[:, 1].max() + radius - y0) / res))
        free_mask = np.ones((h, w), dtype=np.bool_)
    else:
        res, x0, y0 = frame.resolution, frame.origin_x, frame.origin_y
    margin = res * math.sqrt(0.5)
    return int(_max_within(np.ascontiguousarray(lo), np.ascontiguousarray(hi), float(x0), float(y0), float(res),
                           np.ascontiguousarray(free_mask, dtype=np.bool_), float(radius + margin)))
