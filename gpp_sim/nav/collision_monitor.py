"""Nav2's collision monitor: zones round the robot that stop, slow or limit the command.

The last stage of Nav2's command path (``cmd_vel_smoothed`` in, ``cmd_vel`` out). Each
control period the monitor takes the newest scan's points in the robot frame and, for every
enabled zone in the order of ``polygons``:

- ``stop``: at least ``min_points`` points inside the zone -> zero velocity (no later zone is
  looked at);
- ``slowdown``: -> the command times ``slowdown_ratio``;
- ``limit``: -> the command scaled by one ratio (curvature kept) so that |v| <= ``linear_limit``
  and |w| <= ``angular_limit``;
- ``approach``: the robot's footprint moved along the command in ``simulation_time_step``
  steps up to ``time_before_collision``; at the first step where at least ``min_points``
  points lie inside, the command is scaled by (time of that step / ``time_before_collision``),
  so the robot keeps that much time from contact. Points already inside the footprint stop it.

A zone's result replaces the current one only when it is slower (Nav2 compares v^2 + w^2).
``trigger_consecutive_points`` / ``release_consecutive_points`` debounce the stop / slowdown /
limit zones as Nav2's do. A scan older than ``source_timeout`` (0: never too old) is an
invalid source and stops the robot. With ``base_shift_correction`` the points are moved to
where the robot is now (Nav2 transforms them through the odometry frame); without it they
stay where they were seen relative to the robot.

Zones are ``type: polygon`` (``points``; an approach zone without points is the robot's
footprint, as ``local_costmap/published_footprint`` gives it) or ``type: circle``
(``radius``). Not modelled: ``velocity_polygon`` zones, dynamic zones from topics,
exclusion zones, and sources other than the laser scan (:func:`unmodelled` names them).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np

from ..errors import ConfigError
from ..kernels import njit

ACTIONS = ("stop", "slowdown", "limit", "approach", "none")
ZONE_TYPES = ("polygon", "circle")
SOURCE_TYPES = ("scan",)
#: Points of the footprint Nav2 publishes for a round robot (costmap_2d makeFootprintFromRadius).
RADIUS_FOOTPRINT_POINTS = 16


def radius_footprint(radius: float) -> np.ndarray:
    """The polygon costmap_2d publishes for a round robot: 16 points on the circle, from angle 0."""
    a = np.arange(RADIUS_FOOTPRINT_POINTS) * (2.0 * math.pi / RADIUS_FOOTPRINT_POINTS)
    return np.column_stack([np.cos(a) * radius, np.sin(a) * radius])


def parse_points(value: Any, where: str) -> np.ndarray:
    """A zone's ``points``: Nav2's string form ``"[[x, y], ...]"`` or a YAML list; at least 4
    vertices, as the collision monitor requires."""
    import yaml

    pts = value
    if isinstance(value, str):
        try:
            pts = yaml.safe_load(value)
        except yaml.YAMLError:
            pts = None
    try:
        arr = np.asarray(pts, dtype=float)
    except (TypeError, ValueError):
        arr = np.zeros((0,))
    if arr.ndim != 2 or arr.shape[1] != 2 or len(arr) < 4 or not np.isfinite(arr).all():
        raise ConfigError(f"{where}: points must be at least 4 [x, y] vertices in metres, e.g. "
                          f"\"[[0.3, 0.3], [0.3, -0.3], [0.0, -0.3], [0.0, 0.3]]\", got {value!r}")
    return arr


def points_in_polygon(px: np.ndarray, py: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Crossing-number test of every point against ``poly`` (nav2_util's isPointInsidePolygon:
    an edge counts when the point's y lies in (min, max] of its ends, a crossing when the edge
    meets the +x ray strictly beyond the point)."""
    inside = np.zeros(px.shape, dtype=bool)
    n = len(poly)
    for j in range(n):
        xi, yi = poly[j - 1]
        xj, yj = poly[j]
        spans = (py <= yi) == (py > yj)
        if not spans.any():
            continue
        with np.errstate(divide="ignore", invalid="ignore"):
            x_cross = xi + (py - yi) * (xj - xi) / (yj - yi)
        inside ^= spans & (x_cross > px)
    return inside


@njit(cache=True)
def _count_inside(px, py, poly, radius, x, y, cos_t, sin_t):
    """How many points lie inside ``poly`` (a circle of ``radius`` if it has no vertices) placed
    at (x, y) with heading cos_t, sin_t: the points are moved into its frame and tested as
    :func:`points_in_polygon` (crossings) or ``_inside`` (circle) does."""
    n, m = px.size, poly.shape[0]
    count = 0
    for i in range(n):
        dx, dy = px[i] - x, py[i] - y
        qx = dx * cos_t + dy * sin_t
        qy = -dx * sin_t + dy * cos_t
        if m == 0:
            count += qx * qx + qy * qy < radius * radius
            continue
        inside = False
        for j in range(m):
            xi, yi = poly[j - 1, 0], poly[j - 1, 1]
            xj, yj = poly[j, 0], poly[j, 1]
            if (qy <= yi) == (qy > yj) and xi + (qy - yi) * (xj - xi) / (yj - yi) > qx:
                inside = not inside
        count += inside
    return count


@njit(cache=True)
def _approach_time(px, py, poly, radius, v, w, dt, horizon, min_points):
    """CollisionMonitor's approach simulation (see ``_collision_time``); ``poly`` without
    vertices: a circle of ``radius``."""
    if _count_inside(px, py, poly, radius, 0.0, 0.0, 1.0, 0.0) >= min_points:
        return 0.0
    x = y = th = 0.0
    vx, vy = v, 0.0
    time = 0.0
    while time <= horizon:
        dth = w * dt
        x += vx * dt
        y += vy * dt
        th += dth
        c, s = math.cos(dth), math.sin(dth)
        vx, vy = vx * c - vy * s, vx * s + vy * c
        if _count_inside(px, py, poly, radius, x, y, math.cos(th), math.sin(th)) >= min_points:
            return time
        time += dt
    return -1.0


def _num(where: str, key: str, v: Any, *, lo: float | None = None, positive: bool = False,
         integer: bool = False) -> Any:
    bad = isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v)
    if integer:
        bad = bad or not isinstance(v, int)
    if bad or (positive and v <= 0) or (lo is not None and v < lo):
        rng = "an integer" if integer else "a number"
        rng += " > 0" if positive else f" >= {lo:g}" if lo is not None else ""
        raise ConfigError(f"{where}.{key} must be {rng}, got {v!r}")
    return v


@dataclass(frozen=True)
class ZoneParams:
    """One entry of ``polygons`` (Nav2's names and defaults)."""

    name: str
    action_type: str
    type: str = "polygon"
    points: tuple[tuple[float, float], ...] | None = None     # None: an approach zone uses the footprint
    radius: float | None = None
    min_points: int = 4
    trigger_consecutive_points: int = 1
    release_consecutive_points: int = 1
    slowdown_ratio: float = 0.5
    linear_limit: float = 0.5
    angular_limit: float = 0.5
    time_before_collision: float = 2.0
    simulation_time_step: float = 0.1
    enabled: bool = True
    sources_names: tuple[str, ...] | None = None             # None: every observation source

    def __post_init__(self) -> None:
        w = self.name
        if self.action_type not in ACTIONS:
            raise ConfigError(f"{w}.action_type must be one of {', '.join(ACTIONS)}, got {self.action_type!r}")
        if self.type not in ZONE_TYPES:
            raise ConfigError(f"{w}.type must be one of {', '.join(ZONE_TYPES)}, got {self.type!r}")
        if self.type == "circle":
            if self.radius is None:
                raise ConfigError(f"{w}.radius is needed for a circle zone (metres > 0)")
            _num(w, "radius", self.radius, positive=True)
        elif self.points is None and self.action_type != "approach":
            raise ConfigError(f"{w}.points is needed for a {self.action_type} polygon "
                              "(only an approach zone may take the robot's footprint)")
        _num(w, "min_points", self.min_points, lo=1, integer=True)
        _num(w, "trigger_consecutive_points", self.trigger_consecutive_points, lo=1, integer=True)
        _num(w, "release_consecutive_points", self.release_consecutive_points, lo=1, integer=True)
        if not 0.0 <= _num(w, "slowdown_ratio", self.slowdown_ratio) <= 1.0:
            raise ConfigError(f"{w}.slowdown_ratio must lie in [0, 1], got {self.slowdown_ratio!r}")
        _num(w, "linear_limit", self.linear_limit, lo=0)
        _num(w, "angular_limit", self.angular_limit, lo=0)
        _num(w, "time_before_collision", self.time_before_collision, positive=True)
        _num(w, "simulation_time_step", self.simulation_time_step, positive=True)
        if not isinstance(self.enabled, bool):
            raise ConfigError(f"{w}.enabled must be true or false, got {self.enabled!r}")

    @classmethod
    def from_mapping(cls, name: str, values: Mapping[str, Any], *, source: str) -> "ZoneParams":
        """A zone from its Nav2 block; the deprecated ``max_points`` means ``min_points`` = it + 1."""
        where = f"{source}.{name}"
        if "action_type" not in values:
            raise ConfigError(f"{where}.action_type is required ({', '.join(ACTIONS)})")
        kw: dict[str, Any] = {"name": where}
        for key in ("action_type", "type", "radius", "min_points", "trigger_consecutive_points",
                    "release_consecutive_points", "slowdown_ratio", "linear_limit", "angular_limit",
                    "time_before_collision", "simulation_time_step", "enabled"):
            if key in values:
                kw[key] = values[key]
        if "max_points" in values:
            kw["min_points"] = _num(where, "max_points", values["max_points"], lo=0, integer=True) + 1
        if "points" in values:
            kw["points"] = tuple(map(tuple, parse_points(values["points"], where).tolist()))
        if "sources_names" in values:
            kw["sources_names"] = tuple(str(s) for s in values["sources_names"])
        return cls(**kw)


@dataclass(frozen=True)
class CollisionMonitorParams:
    """The ``collision_monitor`` node (Nav2's names; defaults of its source)."""

    enabled: bool = True
    source_timeout: float = 2.0
    base_shift_correction: bool = True
    polygons: tuple[ZoneParams, ...] = ()
    observation_sources: tuple[str, ...] = ("scan",)
    source_enabled: Mapping[str, bool] = field(default_factory=dict)
    source_timeouts: Mapping[str, float] = field(default_factory=dict)   # per-source override

    def __post_init__(self) -> None:
        if not isinstance(self.enabled, bool) or not isinstance(self.base_shift_correction, bool):
            raise ConfigError("collision_monitor: enabled and base_shift_correction must be true or false")
        _num("collision_monitor", "source_timeout", self.source_timeout, lo=0)
        for z in self.polygons:
            for s in z.sources_names or ():
                if s not in self.observation_sources:
                    raise ConfigError(f"{z.name}.sources_names: {s!r} is not one of observation_sources "
                                      f"({', '.join(self.observation_sources)})")

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any], *, source: str = "collision_monitor.ros__parameters"
                     ) -> "CollisionMonitorParams":
        """From the node's ``ros__parameters``: zones listed in ``polygons`` are read (others are
        ignored, as Nav2 ignores them); a zone or source of a type not modelled is skipped (see
        :func:`unmodelled`)."""
        kw: dict[str, Any] = {}
        for key in ("enabled", "source_timeout", "base_shift_correction"):
            if key in values:
                kw[key] = values[key]
        names = [str(n) for n in values.get("polygons", ())]
        sources = tuple(str(s) for s in values.get("observation_sources", ("scan",)))
        zones = []
        for n in names:
            block = values.get(n)
            if not isinstance(block, Mapping):
                raise ConfigError(f"{source}.polygons names {n!r}, but {source}.{n} is not a mapping of its settings")
            if block.get("type", "polygon") not in ZONE_TYPES:
                continue
            zones.append(ZoneParams.from_mapping(n, block, source=source))
        enabled, timeouts = {}, {}
        for s in sources:
            block = values.get(s)
            if not isinstance(block, Mapping) or block.get("type", "scan") not in SOURCE_TYPES:
                continue
            enabled[s] = block.get("enabled", True)
            if not isinstance(enabled[s], bool):
                raise ConfigError(f"{source}.{s}.enabled must be true or false, got {enabled[s]!r}")
            if "source_timeout" in block:
                timeouts[s] = _num(f"{source}.{s}", "source_timeout", block["source_timeout"], lo=0)
        return cls(polygons=tuple(zones), observation_sources=sources, source_enabled=enabled,
                   source_timeouts=timeouts, **kw)


def unmodelled(values: Mapping[str, Any], *, source: str = "collision_monitor.ros__parameters"
               ) -> list[tuple[str, str]]:
    """(path, reason) for each zone or source the port skips, so the reader can report them."""
    out = []
    for n in values.get("polygons", ()):
        block = values.get(n)
        if isinstance(block, Mapping) and block.get("type", "polygon") not in ZONE_TYPES:
            out.append((f"{source}.{n}", f"zone type {block.get('type')!r} is not modelled "
                                         f"(only {', '.join(ZONE_TYPES)}): the zone does not run"))
    for s in values.get("observation_sources", ("scan",)):
        block = values.get(s)
        if isinstance(block, Mapping) and block.get("type", "scan") not in SOURCE_TYPES:
            out.append((f"{source}.{s}", f"source type {block.get('type')!r} is not simulated "
                                         "(the robot has a 2-D lidar only): the source gives no points"))
    return out


@dataclass(frozen=True)
class MonitorAction:
    """What the monitor did this period: ``action`` (none | stop | slowdown | limit | approach),
    the zone that caused it (or ``invalid source``) and the command sent on."""

    action: str
    zone: str
    v: float
    w: float


def _slower(v: float, w: float, than_v: float, than_w: float) -> bool:
    return v * v + w * w < than_v * than_v + than_w * than_w


class CollisionMonitor:
    """The monitor's state (debounce counters, newest scan) over a run."""

    def __init__(self, params: CollisionMonitorParams, footprint: np.ndarray):
        self.params = params
        self.footprint = np.asarray(footprint, dtype=float)
        self._shapes = []
        for z in params.polygons:
            shape = (None if z.type == "circle"
                     else np.asarray(z.points, dtype=float) if z.points is not None else self.footprint)
            self._shapes.append(shape)
        self._hits = [0] * len(params.polygons)
        self._releases = [0] * len(params.polygons)
        self._active = [False] * len(params.polygons)
        self._scans: dict[str, tuple[float, np.ndarray, tuple[float, float, float]]] = {}
        self.last = MonitorAction("none", "", 0.0, 0.0)

    def add_scan(self, t: float, points_world: np.ndarray, robot_pose, source: str = "scan") -> None:
        """The newest scan of ``source``: its hit points in the map frame and the robot pose it was
        taken from."""
        self._scans[source] = (float(t), np.asarray(points_world, dtype=float).reshape(-1, 2),
                               tuple(float(v) for v in robot_pose))

    def _points(self, t: float, pose) -> dict[str, np.ndarray] | None:
        """Each enabled source's points in the robot frame now; None for an invalid source."""
        p = self.params
        out = {}
        for s in p.observation_sources:
            if not p.source_enabled.get(s, s in self._scans or s == "scan"):
                continue
            timeout = p.source_timeouts.get(s, p.source_timeout)
            got = self._scans.get(s)
            if got is None or (timeout != 0.0 and t - got[0] > timeout):
                if timeout != 0.0:
                    return None
                out[s] = np.zeros((0, 2))
                continue
            _, pts, seen_from = got
            x, y, yaw = pose if p.base_shift_correction else seen_from
            c, sn = math.cos(yaw), math.sin(yaw)
            d = pts - (x, y)
            out[s] = np.column_stack([d[:, 0] * c + d[:, 1] * sn, -d[:, 0] * sn + d[:, 1] * c])
        return out

    def _inside(self, k: int, px: np.ndarray, py: np.ndarray) -> np.ndarray:
        z = self.params.polygons[k]
        if z.type == "circle":
            return px * px + py * py < z.radius * z.radius
        return points_in_polygon(px, py, self._shapes[k])

    def _triggered(self, k: int, n_inside: int) -> bool:
        z = self.params.polygons[k]
        hit = n_inside >= z.min_points
        if z.trigger_consecutive_points == 1 and z.release_consecutive_points == 1:
            self._active[k] = hit
        elif hit:
            self._hits[k] += 1
            self._releases[k] = 0
            if self._hits[k] >= z.trigger_consecutive_points:
                self._active[k] = True
        else:
            self._releases[k] += 1
            self._hits[k] = 0
            if self._releases[k] >= z.release_consecutive_points:
                self._active[k] = False
        return self._active[k]

    def _collision_time(self, k: int, pts: np.ndarray, v: float, w: float) -> float:
        """Nav2's approach simulation: the time of the first step whose footprint holds at least
        ``min_points`` points (0 if they are inside already), -1 if none within the horizon."""
        z = self.params.polygons[k]
        if len(pts) == 0:
            return -1.0
        px, py = np.ascontiguousarray(pts[:, 0], dtype=np.float64), np.ascontiguousarray(pts[:, 1], dtype=np.float64)
        shape = np.zeros((0, 2)) if z.type == "circle" else np.ascontiguousarray(self._shapes[k], dtype=np.float64)
        return float(_approach_time(px, py, shape, float(z.radius or 0.0), float(v), float(w),
                                    float(z.simulation_time_step), float(z.time_before_collision), int(z.min_points)))

    def process(self, t: float, pose, v: float, w: float) -> MonitorAction:
        """The command to send on, given the command ``(v, w)`` in and the robot pose now."""
        p = self.params
        if not p.enabled:
            self.last = MonitorAction("none", "", v, w)
            return self.last
        sources = self._points(t, pose)
        if sources is None:
            self.last = MonitorAction("stop", "invalid source", 0.0, 0.0)
            return self.last
        act, zone, ov, ow = "none", "", v, w
        for k, z in enumerate(p.polygons):
            if not z.enabled:
                continue
            if act == "stop":
                break
            names = z.sources_names if z.sources_names is not None else p.observation_sources
            chunks = [sources[s] for s in names if s in sources]
            pts = np.vstack(chunks) if chunks else np.zeros((0, 2))
            if z.action_type in ("stop", "slowdown", "limit"):
                n_in = int(self._inside(k, pts[:, 0], pts[:, 1]).sum()) if len(pts) else 0
                if not self._triggered(k, n_in):
                    continue
                if z.action_type == "stop":
                    act, zone, ov, ow = "stop", z.name, 0.0, 0.0
                    continue
                if z.action_type == "slowdown":
                    sv, sw = v * z.slowdown_ratio, w * z.slowdown_ratio
                else:
                    ratio = 1.0
                    if v != 0.0:
                        ratio = min(ratio, z.linear_limit / abs(v))
                    if w != 0.0:
                        ratio = min(ratio, z.angular_limit / abs(w))
                    ratio = min(max(ratio, 0.0), 1.0)
                    sv, sw = v * ratio, w * ratio
                if _slower(sv, sw, ov, ow):
                    act, zone, ov, ow = z.action_type, z.name, sv, sw
            elif z.action_type == "approach":
                tc = self._collision_time(k, pts, v, w)
                if tc >= 0.0:
                    ratio = tc / z.time_before_collision
                    sv, sw = v * ratio, w * ratio
                    if _slower(sv, sw, ov, ow):
                        act, zone, ov, ow = "approach", z.name, sv, sw
        self.last = MonitorAction(act, zone, ov, ow)
        return self.last


def monitor_footprint(polygon: Sequence[Sequence[float]] | None, robot_radius: float) -> np.ndarray:
    """The footprint an approach zone takes: the cost map's polygon, or Nav2's 16-point circle
    for ``robot_radius``."""
    if polygon is not None:
        return np.asarray(polygon, dtype=float)
    return radius_footprint(robot_radius)
