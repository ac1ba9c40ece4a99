"""Things that are not in the map: static obstacles and kinematic actors (people, carts).

Scenario entries (positions in metres, sizes full lengths)::

    obstacles:
      - {shape: box, pos: [x, y], size: [lx, ly], yaw: 0.0}
      - {shape: cylinder, pos: [x, y], radius: 0.2}
    actors:
      - {radius: 0.25, speed: 0.6, waypoints: [[x, y], [x, y]], mode: pingpong, start_time: 0.0}

In the MuJoCo world obstacles are static geoms ``obstacle_<k>`` and actors mocap
bodies ``actor_<k>`` (a cylinder geom of the same name) moved along their waypoints
at constant speed; both are in geom group 0 with the floor, so the lidar sees them
and contacts with the robot count, while the map's walls stay alone in the wall group.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, fields
from typing import Any, Mapping, Sequence

import numpy as np

from ..errors import ConfigError
from ..kernels import njit

SHAPES = ("box", "cylinder")
MODES = ("once", "loop", "pingpong")
OBSTACLE_PREFIX = "obstacle_"
ACTOR_PREFIX = "actor_"
SCENE_GROUP = 0


def _num(value: Any, where: str, key: str, *, positive: bool = False, nonneg: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(f"{where}: '{key}' must be a finite number, got {value!r}")
    if positive and value <= 0:
        raise ConfigError(f"{where}: '{key}' must be > 0, got {value!r}")
    if nonneg and value < 0:
        raise ConfigError(f"{where}: '{key}' must be >= 0, got {value!r}")
    return float(value)


def _xy(value: Any, where: str, key: str) -> tuple[float, float]:
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        raise ConfigError(f"{where}: '{key}' must be [x, y] in metres, got {value!r}")
    return _num(value[0], where, key), _num(value[1], where, key)


@dataclass(frozen=True)
class Obstacle:
    """A static solid the map does not hold: a box (full sizes ``size``, ``yaw``) or a cylinder."""

    shape: str
    pos: tuple[float, float]
    size: tuple[float, float] = (0.0, 0.0)
    radius: float = 0.0
    yaw: float = 0.0
    height: float = 0.5

    def __post_init__(self) -> None:
        if self.shape not in SHAPES:
            raise ConfigError(f"obstacle shape must be one of {', '.join(SHAPES)}, got {self.shape!r}")

    @classmethod
    def from_entry(cls, e: Any, where: str) -> "Obstacle":
        if not isinstance(e, dict):
            raise ConfigError(f"{where}: an obstacle is a mapping with shape, pos and size or radius")
        bad = set(e) - {"shape", "pos", "size", "radius", "yaw", "height"}
        if bad:
            raise ConfigError(f"{where}: unknown key {sorted(bad)[0]!r} (use shape, pos, size, radius, yaw, height)")
        shape = e.get("shape")
        if shape not in SHAPES:
            raise ConfigError(f"{where}: 'shape' must be one of {', '.join(SHAPES)}, got {shape!r}")
        if "pos" not in e:
            raise ConfigError(f"{where}: missing key 'pos'")
        pos = _xy(e["pos"], where, "pos")
        height = _num(e.get("height", 0.5), where, "height", positive=True)
        yaw = _num(e.get("yaw", 0.0), where, "yaw")
        if shape == "box":
            if "size" not in e:
                raise ConfigError(f"{where}: a box needs 'size: [lx, ly]' (full lengths in metres)")
            size = _xy(e["size"], where, "size")
            if min(size) <= 0:
                raise ConfigError(f"{where}: 'size' lengths must be > 0, got {list(e['size'])!r}")
            return cls("box", pos, size=size, yaw=yaw, height=height)
        if "radius" not in e:
            raise ConfigError(f"{where}: a cylinder needs 'radius' (metres)")
        return cls("cylinder", pos, radius=_num(e["radius"], where, "radius", positive=True), height=height)

    def to_json(self) -> dict[str, Any]:
        if self.shape == "box":
            return {"shape": "box", "pos": list(self.pos), "size": list(self.size), "yaw": self.yaw,
                    "height": self.height}
        return {"shape": "cylinder", "pos": list(self.pos), "radius": self.radius, "height": self.height}

    def polygon(self, segments: int = 16) -> np.ndarray:
        """Outline in the floor plane (m): the box's corners or a polygon round the cylinder."""
        x, y = self.pos
        if self.shape == "box":
            hx, hy = 0.5 * self.size[0], 0.5 * self.size[1]
            c, s = math.cos(self.yaw), math.sin(self.yaw)
            pts = np.array([(-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy)])
            return np.column_stack([x + c * pts[:, 0] - s * pts[:, 1], y + s * pts[:, 0] + c * pts[:, 1]])
        a = np.linspace(0.0, 2.0 * math.pi, segments, endpoint=False)
        r = self.radius / math.cos(math.pi / segments)  # circumscribed polygon: covers the disc
        return np.column_stack([x + r * np.cos(a), y + r * np.sin(a)])

    def mjcf(self, k: int) -> str:
        hz = 0.5 * self.height
        x, y = self.pos
        if self.shape == "box":
            return (f'<geom name="{OBSTACLE_PREFIX}{k}" type="box" group="{SCENE_GROUP}" material="obstacle" '
                    f'pos="{x:.6g} {y:.6g} {hz:.6g}" size="{0.5 * self.size[0]:.6g} {0.5 * self.size[1]:.6g} '
                    f'{hz:.6g}" euler="0 0 {self.yaw:.9g}"/>')
        return (f'<geom name="{OBSTACLE_PREFIX}{k}" type="cylinder" group="{SCENE_GROUP}" material="obstacle" '
                f'pos="{x:.6g} {y:.6g} {hz:.6g}" size="{self.radius:.6g} {hz:.6g}"/>')


@dataclass(frozen=True)
class Actor:
    """A kinematic mover: a cylinder of ``radius`` walking its ``waypoints`` at ``speed`` from
    ``start_time``; ``once`` stops at the last one, ``loop`` returns to the first, ``pingpong``
    walks back and forth."""

    radius: float
    speed: float
    waypoints: tuple[tuple[float, float], ...]
    mode: str = "pingpong"
    start_time: float = 0.0
    height: float = 1.7
    yield_distance: float = 0.0    # > 0: waits while the robot stands this close ahead in its way
    behavior: str = "waypoints"    # waypoints | social_force | orca (gpp_sim.world.pedestrians)
    group: int | None = None       # social_force: members of one group keep together
    model: Any = None              # the behaviour's params (SocialForceParams | OrcaParams), None for waypoints

    def __post_init__(self) -> None:
        from .pedestrians import BEHAVIORS, MODEL_PARAMS

        if self.behavior not in BEHAVIORS:
            raise ConfigError(f"actor behavior must be one of {', '.join(BEHAVIORS)}, got {self.behavior!r}")
        if self.behavior in MODEL_PARAMS and self.model is None:
            object.__setattr__(self, "model", MODEL_PARAMS[self.behavior]())
        want = MODEL_PARAMS.get(self.behavior, type(None))
        if not isinstance(self.model, want):
            takes = "no model parameters" if want is type(None) else f"{want.__name__} parameters"
            raise ConfigError(f"an actor with behavior {self.behavior!r} takes {takes}, got {type(self.model).__name__}")
        if self.mode not in MODES:
            raise ConfigError(f"actor mode must be one of {', '.join(MODES)}, got {self.mode!r}")
        pts = np.asarray(self.waypoints, dtype=np.float64)
        if self.mode == "loop":
            pts = np.vstack([pts, pts[:1]])
        seg = np.hypot(*np.diff(pts, axis=0).T) if len(pts) > 1 else np.zeros(0)
        # Python floats: ``at`` runs per actor several times a control period, where numpy's per-call cost dominates
        object.__setattr__(self, "_pts", tuple(map(tuple, pts.tolist())))
        object.__setattr__(self, "_cum", tuple(np.concatenate([[0.0], np.cumsum(seg)]).tolist()))

    def __repr__(self) -> str:
        """The dataclass repr, without the people's fields while they hold their defaults: the
        scenario-set key (a hash of reprs) of sets without people who react stays as it was."""
        names = [f.name for f in fields(self)
                 if f.name not in ("behavior", "group", "model") or getattr(self, f.name) != f.default]
        return f"Actor({', '.join(f'{k}={getattr(self, k)!r}' for k in names)})"

    @property
    def max_speed(self) -> float:
        """The fastest it can move (m/s): ``speed``, or the model's cap for people who react."""
        return self.speed * self.model.max_speed_multiplier if self.model is not None else self.speed

    @classmethod
    def from_entry(cls, e: Any, where: str, pedestrians: Mapping[str, Any] | None = None) -> "Actor":
        """One ``actors:`` entry; ``pedestrians``: the scenario's defaults of the people's model parameters."""
        from .pedestrians import BEHAVIORS, MAX_SPEED, PARAM_KEYS, model_params

        if not isinstance(e, dict):
            raise ConfigError(f"{where}: an actor is a mapping with radius, speed and waypoints")
        own = {"radius", "speed", "waypoints", "mode", "start_time", "height", "yield_distance", "behavior", "group"}
        bad = set(e) - own - PARAM_KEYS
        if bad:
            raise ConfigError(f"{where}: unknown key {sorted(bad)[0]!r} "
                              "(use radius, speed, waypoints, mode, start_time, height, yield_distance, behavior, "
                              "group or a pedestrian model parameter)")
        behavior = e.get("behavior", "waypoints")
        if behavior not in BEHAVIORS:
            raise ConfigError(f"{where}: 'behavior' must be one of {', '.join(BEHAVIORS)}, got {behavior!r}")
        group = e.get("group")
        if group is not None and (isinstance(group, bool) or not isinstance(group, int)):
            raise ConfigError(f"{where}: 'group' must be an integer (members of one group keep together), got {group!r}")
        if "speed" in e:
            speed = _num(e["speed"], where, "speed")
            if speed > MAX_SPEED or (speed <= 0 if behavior != "waypoints" else speed < 0):
                low = "> 0" if behavior != "waypoints" else ">= 0"
                raise ConfigError(f"{where}: 'speed' must be {low} and <= {MAX_SPEED:g} m/s, got {e['speed']!r}")
        if behavior == "waypoints" and set(e) & PARAM_KEYS:
            raise ConfigError(f"{where}: {sorted(set(e) & PARAM_KEYS)[0]!r} is a pedestrian model parameter; "
                              "set 'behavior: social_force' or 'behavior: orca' to use it")
        model = model_params(behavior, pedestrians, {k: v for k, v in e.items() if k in PARAM_KEYS}, source=where)
        for key in ("radius", "speed", "waypoints"):
            if key not in e:
                raise ConfigError(f"{where}: missing key '{key}'")
        mode = e.get("mode", "pingpong")
        if mode not in MODES:
            raise ConfigError(f"{where}: 'mode' must be one of {', '.join(MODES)}, got {mode!r}")
        wps = e["waypoints"]
        if not isinstance(wps, list) or not wps:
            raise ConfigError(f"{where}: 'waypoints' must be a list of [x, y]")
        pts = tuple(_xy(w, where, "waypoints") for w in wps)
        if mode in ("loop", "pingpong") and len(pts) < 2:
            raise ConfigError(f"{where}: mode '{mode}' needs at least two waypoints, got {len(pts)}")
        return cls(radius=_num(e["radius"], where, "radius", positive=True),
                   speed=_num(e["speed"], where, "speed", nonneg=True), waypoints=pts, mode=mode,
                   start_time=_num(e.get("start_time", 0.0), where, "start_time", nonneg=True),
                   height=_num(e.get("height", 1.7), where, "height", positive=True),
                   yield_distance=_num(e.get("yield_distance", 0.0), where, "yield_distance", nonneg=True),
                   behavior=behavior, group=group, model=model)

    def to_json(self) -> dict[str, Any]:
        from .pedestrians import params_json

        out = {"radius": self.radius, "speed": self.speed, "waypoints": [list(p) for p in self.waypoints],
               "mode": self.mode, "start_time": self.start_time, "height": self.height}
        if self.yield_distance:
            out["yield_distance"] = self.yield_distance
        if self.behavior != "waypoints":
            out["behavior"] = self.behavior
            out.update(params_json(self.model))
        if self.group is not None:
            out["group"] = self.group
        return out

    def position(self, t: float) -> tuple[float, float]:
        """Where the actor is at simulated time ``t`` when nothing holds it up."""
        return self.at(max(0.0, t - self.start_time) * self.speed)

    def heading(self, s: float) -> tuple[float, float]:
        """Unit direction of motion after walking ``s`` metres ((0, 0) once a ``once`` walk is over)."""
        return self.at_and_heading(s)[1]

    def at_and_heading(self, s: float) -> tuple[tuple[float, float], tuple[float, float]]:
        """``at(s)`` and ``heading(s)`` together."""
        a, b = self.at(s), self.at(s + 1e-3)
        d = math.hypot(b[0] - a[0], b[1] - a[1])
        return a, (((b[0] - a[0]) / d, (b[1] - a[1]) / d) if d > 1e-9 else (0.0, 0.0))

    def at(self, s: float) -> tuple[float, float]:
        """Where the actor is after walking ``s`` metres from its first waypoint."""
        pts, cum = self._pts, self._cum
        total = cum[-1]
        if total <= 0.0:
            return pts[0]
        if self.mode == "once":
            s = min(s, total)
        elif self.mode == "loop":
            s = s % total
        else:
            s = s % (2.0 * total)
            if s > total:
                s = 2.0 * total - s
        i = min(bisect.bisect_right(cum, s) - 1, len(pts) - 2)
        f = (s - cum[i]) / max(cum[i + 1] - cum[i], 1e-12)
        (x0, y0), (x1, y1) = pts[i], pts[i + 1]
        return x0 + f * (x1 - x0), y0 + f * (y1 - y0)

    def mjcf(self, k: int) -> str:
        x, y = self.position(0.0)
        hz = 0.5 * self.height
        return (f'<body name="{ACTOR_PREFIX}{k}" mocap="true" pos="{x:.6g} {y:.6g} {hz:.6g}">'
                f'<geom name="{ACTOR_PREFIX}{k}" type="cylinder" group="{SCENE_GROUP}" material="actor" '
                f'size="{self.radius:.6g} {hz:.6g}"/></body>')


class ActorDriver:
    """Walks the actors of one run: each keeps the distance it has walked, and one with a
    ``yield_distance`` stands still for a control period while the robot is in its way
    (ahead of it within its radius + the robot's reach + ``yield_distance``, and within that
    sideways); a ``pingpong`` walker kept waiting ``patience`` seconds turns back, as a person
    would, so that a robot waiting for it is not waited for in turn. Positions inside a
    period move at the speed decided at its start."""

    def __init__(self, actors: Sequence[Actor], robot_reach: float, *, patience: float = 3.0):
        self.actors = tuple(actors)
        self.reach = robot_reach
        self.patience = patience
        self.walked = [0.0] * len(self.actors)
        self.rate = [0.0] * len(self.actors)
        self.waited = [0.0] * len(self.actors)
        self.t0 = 0.0
        # per actor the last s asked for and where it is then (a list of [x, y])
        self._last_s = [math.nan] * len(self.actors)
        self._last_xy = [[0.0, 0.0]] * len(self.actors)
        # for :func:`_walk_positions`: every actor's waypoints (x, y) and arc lengths as rows of one
        # table, and per actor its first row, row count and mode (the index in MODES)
        self._walk_table = np.array([(x, y, c) for a in self.actors for (x, y), c in zip(a._pts, a._cum)],
                                    dtype=np.float64).reshape(-1, 3)
        first = np.cumsum([0] + [len(a._pts) for a in self.actors[:-1]])
        self._walk_index = np.array([(f, len(a._pts), MODES.index(a.mode)) for f, a in zip(first, self.actors)],
                                    dtype=np.int64).reshape(-1, 3)

    def _at(self, i: int, s: float) -> tuple[float, float]:
        """``actors[i].at(s)``; the period's start is where the last period's end left it."""
        if s != self._last_s[i]:
            xy = self.actors[i].at(s)
            self._last_s[i], self._last_xy[i] = s, list(xy)
            return xy
        x, y = self._last_xy[i]
        return x, y

    def period(self, t: float, robot_xy, robot_velocity=(0.0, 0.0)) -> None:
        """Commit the walk up to ``t`` and decide who walks during the next control period
        (``robot_velocity``: the interface of people who react; walkers do not use it)."""
        for i, a in enumerate(self.actors):
            self.walked[i] += self.rate[i] * (t - self.t0)
            if t < a.start_time - 1e-9:
                self.rate[i] = 0.0
                continue
            if self._yields(i, self.walked[i], robot_xy):
                self.waited[i] += t - self.t0
                if self.waited[i] < self.patience or a.mode != "pingpong":
                    self.rate[i] = 0.0
                    continue
                cycle = 2.0 * a._cum[-1]  # the same point of the back-and-forth, walking the other way
                self.walked[i] = cycle - self.walked[i] % cycle
            self.waited[i] = 0.0
            self.rate[i] = a.speed
        self.t0 = t

    def _yields(self, i: int, s: float, robot_xy) -> bool:
        a = self.actors[i]
        if a.yield_distance <= 0:
            return False
        x, y = self._at(i, s)
        vx, vy = robot_xy[0] - x, robot_xy[1] - y
        near = a.radius + self.reach
        if vx * vx + vy * vy >= (near + a.yield_distance) ** 2 + near * near:
            return False  # too far to be both ahead within reach and within it sideways
        dx, dy = a.at_and_heading(s)[1]
        ahead, side = vx * dx + vy * dy, abs(vx * dy - vy * dx)
        return 0.0 < ahead < near + a.yield_distance and side < near

    def positions(self, t: float) -> list[tuple[float, float]]:
        return [self._at(i, self.walked[i] + self.rate[i] * (t - self.t0)) for i in range(len(self.actors))]

    def positions_array(self, t: float) -> np.ndarray:
        """``positions(t)`` as an (actors, 2) array: the same values, computed in one compiled call
        (:func:`_walk_positions`); each actor's (s, position) is kept for the next period's start."""
        walked, rate, dt = self.walked, self.rate, t - self.t0
        s = [walked[i] + rate[i] * dt for i in range(len(walked))]
        out = np.empty((len(s), 2))
        _walk_positions(np.array(s), self._walk_table, self._walk_index, out)
        self._last_s, self._last_xy = s, out.tolist()
        return out

    def velocities(self) -> list[tuple[float, float]]:
        """Each actor's velocity (m/s, map frame) at the start of the current period."""
        out = []
        for i, a in enumerate(self.actors):
            dx, dy = a.heading(self.walked[i]) if self.rate[i] else (0.0, 0.0)
            out.append((self.rate[i] * dx, self.rate[i] * dy))
        return out


@njit(cache=True)
def _walk_positions(s, table, index, out):
    """:meth:`Actor.at` of actor k at ``s[k]`` into ``out[k]``, for every actor: its waypoints and
    their arc lengths are the rows ``index[k, 0]`` to ``index[k, 0] + index[k, 1]`` of ``table``
    (x, y, arc length), its mode ``MODES[index[k, 2]]``; the same float operations in the same
    order as ``Actor.at``, so the same positions."""
    for k in range(s.shape[0]):
        rows = table[index[k, 0]:index[k, 0] + index[k, 1]]
        n, mode = index[k, 1], index[k, 2]
        total = rows[n - 1, 2]
        if total <= 0.0:
            out[k, 0], out[k, 1] = rows[0, 0], rows[0, 1]
            continue
        sk = s[k]
        if mode == 0:
            sk = min(sk, total)
        elif mode == 1:
            sk = sk % total
        else:
            sk = sk % (2.0 * total)
            if sk > total:
                sk = 2.0 * total - sk
        i = n                          # bisect_right: the first row whose arc length exceeds sk
        for r in range(n):
            if rows[r, 2] > sk:
                i = r
                break
        i = min(i - 1, n - 2)
        if i < 0:                      # a tuple's index from the end, as Actor.at indexes
            i += n
        j = i + 1 if i + 1 < n else i + 1 - n
        f = (sk - rows[i, 2]) / max(rows[j, 2] - rows[i, 2], 1e-12)
        out[k, 0] = rows[i, 0] + f * (rows[j, 0] - rows[i, 0])
        out[k, 1] = rows[i, 1] + f * (rows[j, 1] - rows[i, 1])


def parse_scene(obstacles: Any, actors: Any, where: str,
                pedestrians: Any = None) -> tuple[tuple[Obstacle, ...], tuple[Actor, ...]]:
    """Typed obstacles and actors from scenario entries; errors name the entry and the field.
    ``pedestrians``: the scenario's defaults for the people's model parameters (actors' keys win)."""
    out_o, out_a = [], []
    if pedestrians is not None and not isinstance(pedestrians, dict):
        raise ConfigError(f"{where}: 'pedestrians' must be a mapping of pedestrian model parameter: value")
    if pedestrians:
        from .pedestrians import PARAM_KEYS

        bad = sorted(set(pedestrians) - PARAM_KEYS)
        if bad:
            raise ConfigError(f"{where}: pedestrians: unknown parameter {bad[0]!r} "
                              f"(known: {', '.join(sorted(PARAM_KEYS))})")
    if obstacles is not None:
        if not isinstance(obstacles, list):
            raise ConfigError(f"{where}: 'obstacles' must be a list")
        out_o = [Obstacle.from_entry(e, f"{where}: obstacles[{i}]") for i, e in enumerate(obstacles)]
    if actors is not None:
        if not isinstance(actors, list):
            raise ConfigError(f"{where}: 'actors' must be a list")
        out_a = [Actor.from_entry(e, f"{where}: actors[{i}]", pedestrians) for i, e in enumerate(actors)]
    return tuple(out_o), tuple(out_a)


def _poly_overlap(a: np.ndarray, b: np.ndarray) -> bool:
    """Separating-axis test for two convex polygons (vertices in order)."""
    for poly in (a, b):
        edges = np.roll(poly, -1, axis=0) - poly
        normals = np.column_stack([-edges[:, 1], edges[:, 0]])
        for n in normals:
            pa, pb = a @ n, b @ n
            if pa.max() < pb.min() or pb.max() < pa.min():
                return False
    return True


def check_scene(obstacles: Sequence[Obstacle], actors: Sequence[Actor], *, frame, footprint, start, goal,
                where: str, occupancy=None) -> None:
    """Obstacles and actor waypoints must lie on the map; obstacles must not overlap the start or
    goal footprint; a person who reacts (given ``occupancy``, the OccupancyMap) must not start
    inside a wall or an obstacle (``ConfigError`` naming the entry and the field)."""
    from ..map.footprint import footprint_at

    x0, y0 = frame.origin_x, frame.origin_y
    x1, y1 = x0 + frame.size_m[0], y0 + frame.size_m[1]

    def on_map(x, y):
        return x0 <= x <= x1 and y0 <= y <= y1

    for i, o in enumerate(obstacles):
        if not on_map(*o.pos):
            raise ConfigError(f"{where}: obstacles[{i}]: 'pos' {list(o.pos)} is outside the map "
                              f"(x in [{x0:g}, {x1:g}], y in [{y0:g}, {y1:g}])")
        for name, pose in (("start", start), ("goal", goal)):
            if _poly_overlap(o.polygon(), footprint_at(footprint, pose)):
                raise ConfigError(f"{where}: obstacles[{i}] overlaps the robot footprint at the {name} "
                                  f"({pose[0]:g}, {pose[1]:g}); move it or the {name}")
    for i, a in enumerate(actors):
        for j, w in enumerate(a.waypoints):
            if not on_map(*w):
                raise ConfigError(f"{where}: actors[{i}]: 'waypoints'[{j}] {list(w)} is outside the map "
                                  f"(x in [{x0:g}, {x1:g}], y in [{y0:g}, {y1:g}])")
        if a.behavior != "waypoints" and occupancy is not None:
            _check_start_free(a, i, occupancy, obstacles, where)


def _check_start_free(a: Actor, i: int, occupancy, obstacles: Sequence[Obstacle], where: str) -> None:
    """A reacting person's disc at its first waypoint overlaps no occupied cell and no obstacle."""
    x, y = a.waypoints[0]
    f = occupancy.frame
    r0, c0 = f.world_to_cell(x - a.radius, y - a.radius)
    r1, c1 = f.world_to_cell(x + a.radius, y + a.radius)
    r0, c0 = max(r0, 0), max(c0, 0)
    rows, cols = np.nonzero(occupancy.occupied_mask()[r0:r1 + 1, c0:c1 + 1])
    if len(rows):
        lo_x, lo_y = f.origin_x + (cols + c0) * f.resolution, f.origin_y + (rows + r0) * f.resolution
        dx = np.maximum(np.maximum(lo_x - x, x - (lo_x + f.resolution)), 0.0)
        dy = np.maximum(np.maximum(lo_y - y, y - (lo_y + f.resolution)), 0.0)
        if (np.hypot(dx, dy) < a.radius).any():
            raise ConfigError(f"{where}: actors[{i}]: 'waypoints'[0] {list(a.waypoints[0])} puts the person "
                              f"(radius {a.radius:g} m) inside a wall; move it into free space")
    disc = Obstacle("cylinder", (x, y), radius=a.radius).polygon()
    for k, o in enumerate(obstacles):
        if _poly_overlap(disc, o.polygon()):
            raise ConfigError(f"{where}: actors[{i}]: 'waypoints'[0] {list(a.waypoints[0])} puts the person "
                              f"(radius {a.radius:g} m) inside obstacles[{k}]; move one of them")
