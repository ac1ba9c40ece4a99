"""The critics of Nav2's MPPI controller (nav2_mppi_controller/src/critics), their parameters and
the data they score.

Each critic adds a cost per sampled trajectory to ``data.costs``; the optimizer's softmax turns
the summed costs into weights. Semantics, defaults and thresholds are those of the Nav2 sources
(Nav2 main, 2026-08): a critic's ``cost_power`` > 1 raises its weighted term to that power, and
each critic is skipped below / above its ``threshold_to_consider`` on the local path length as
the source does. Batches are ``(batch_size, time_steps)`` float32 arrays; the per-trajectory
loops that numpy cannot express (cost-map look-ups, path alignment, the furthest reached path
point) are numba kernels.

Only the differential-drive motion model is simulated (the TurtleBot3 Burger), so the critics'
omnidirectional (``vy``) and Ackermann branches are not ported.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from types import MappingProxyType
from typing import Any, Mapping

import numpy as np

from ..map.costmap import INSCRIBED, LETHAL, NO_INFORMATION
from ..errors import ConfigError
from ..kernels import njit

__all__ = [
    "CRITICS", "CriticData", "ConstraintCriticParams", "CostCriticParams", "GoalAngleCriticParams",
    "GoalCriticParams", "ObstaclesCriticParams", "PathAlignCriticParams", "PathAngleCriticParams",
    "PathFollowCriticParams", "PreferForwardCriticParams", "TwirlingCriticParams",
    "VelocityDeadbandCriticParams", "footprint_cost", "furthest_reached_path_point", "normalize_angles",
    "path_points_valid", "pose_point_angle", "shortest_angular_distance",
]

_PI = np.float32(math.pi)
_TWO_PI = np.float32(2.0 * math.pi)


# --------------------------------------------------------------------------- parameters

def check_fields(obj, ranges: Mapping[str, tuple[float, float | None, bool]], ints: frozenset = frozenset(),
                 bools: frozenset = frozenset(), strings: frozenset = frozenset()) -> None:
    """Type and range checks of a frozen params dataclass; a ConfigError names the key, the value
    and the allowed range. ``ranges``: key -> (lower, upper or None, lower inclusive?)."""
    for f in fields(obj):
        name, value = f.name, getattr(obj, f.name)
        if name in bools:
            if not isinstance(value, (bool, np.bool_)):
                raise ConfigError(f"{name} must be true or false, got {value!r}")
            object.__setattr__(obj, name, bool(value))
        elif name in strings:
            if not isinstance(value, str):
                raise ConfigError(f"{name} must be a string, got {value!r}")
        elif name in ranges:
            lo, hi, lo_incl = ranges[name]
            if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
                raise ConfigError(f"{name} must be a number, got {value!r}")
            if name in ints:
                if float(value) != int(value):
                    raise ConfigError(f"{name} must be an integer, got {value!r}")
                value = int(value)
            else:
                value = float(value)
            ok = math.isfinite(value) and (value >= lo if lo_incl else value > lo) and (hi is None or value <= hi)
            if not ok:
                rng = f"{'>=' if lo_incl else '>'} {lo:g}" + (f" and <= {hi:g}" if hi is not None else "")
                raise ConfigError(f"{name} must be {rng}, got {getattr(obj, name)!r}")
            object.__setattr__(obj, name, value)


def from_mapping_of(cls, values: Mapping[str, Any], source: str, strict: bool = True):
    """``cls`` from a mapping of its Nav2 keys; an unknown key (when ``strict``) or a bad value is
    a ConfigError naming ``source``, the key and the value."""
    if not isinstance(values, Mapping):
        raise ConfigError(f"{source}: expected a mapping of parameters, got {values!r}")
    names = {f.name for f in fields(cls)}
    unknown = sorted(k for k in values if k not in names)
    if strict and unknown:
        raise ConfigError(f"{source}: unknown parameter {unknown[0]!r} (known: {', '.join(sorted(names))})")
    try:
        return cls(**{k: v for k, v in values.items() if k in names})
    except ConfigError as exc:
        raise ConfigError(f"{source}: {exc}") from None


_WEIGHT = (0.0, None, True)
_POWER = (1, None, True)
_THRESHOLD = (0.0, None, True)


class _CriticParams:
    """Shared ``from_mapping`` and checks of the critics' parameter dataclasses."""

    _ranges: Mapping[str, tuple[float, float | None, bool]] = MappingProxyType({})
    _ints: frozenset = frozenset({"cost_power"})
    _bools: frozenset = frozenset({"enabled"})
    _strings: frozenset = frozenset()

    def __post_init__(self) -> None:
        ranges = {"cost_weight": _WEIGHT, "cost_power": _POWER, **self._ranges}
        check_fields(self, ranges, self._ints, self._bools, self._strings)

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any], *, source: str = "parameters"):
        """From a Nav2 critic namespace (e.g. ``FollowPath.CostCritic``); unknown keys are errors."""
        return from_mapping_of(cls, values, source)


@dataclass(frozen=True)
class ConstraintCriticParams(_CriticParams):
    """Penalises velocities outside [vx_min, vx_max] (the optimizer's limits)."""

    enabled: bool = True
    cost_weight: float = 4.0
    cost_power: int = 1


@dataclass(frozen=True)
class CostCriticParams(_CriticParams):
    """Scores the inflated cost under each (strided) trajectory point; ``cost_weight`` is divided by
    254 as Nav2 does. ``near_collision_cost``: costs at or above it add ``critical_cost``."""

    enabled: bool = True
    cost_weight: float = 3.81
    cost_power: int = 1
    consider_footprint: bool = False
    critical_cost: float = 300.0
    near_collision_cost: int = 253
    collision_cost: float = 1000000.0
    near_goal_distance: float = 0.5
    inflation_layer_name: str = ""
    trajectory_point_step: int = 2

    _ranges = MappingProxyType({"critical_cost": _WEIGHT, "near_collision_cost": (0, 255, True),
                                "collision_cost": _WEIGHT, "near_goal_distance": _THRESHOLD,
                                "trajectory_point_step": (1, None, True)})
    _ints = frozenset({"cost_power", "near_collision_cost", "trajectory_point_step"})
    _bools = frozenset({"enabled", "consider_footprint"})
    _strings = frozenset({"inflation_layer_name"})


@dataclass(frozen=True)
class GoalCriticParams(_CriticParams):
    """Mean distance of each trajectory to the path's last point, within ``threshold_to_consider`` of the goal."""

    enabled: bool = True
    cost_weight: float = 5.0
    cost_power: int = 1
    threshold_to_consider: float = 1.4

    _ranges = MappingProxyType({"threshold_to_consider": _THRESHOLD})


@dataclass(frozen=True)
class GoalAngleCriticParams(_CriticParams):
    """Mean yaw error to the path's last pose, within ``threshold_to_consider`` of the goal."""

    enabled: bool = True
    cost_weight: float = 3.0
    cost_power: int = 1
    threshold_to_consider: float = 0.5
    symmetric_yaw_tolerance: bool = False

    _ranges = MappingProxyType({"threshold_to_consider": _THRESHOLD})
    _bools = frozenset({"enabled", "symmetric_yaw_tolerance"})


@dataclass(frozen=True)
class ObstaclesCriticParams(_CriticParams):
    """Distance-to-obstacle costs recovered from the inflation formula (no ``cost_weight``: its
    two weights are ``critical_weight`` and ``repulsion_weight``)."""

    enabled: bool = True
    cost_power: int = 1
    consider_footprint: bool = False
    critical_weight: float = 20.0
    repulsion_weight: float = 1.5
    collision_cost: float = 100000.0
    collision_margin_distance: float = 0.10
    near_goal_distance: float = 0.5
    inflation_layer_name: str = ""

    _ranges = MappingProxyType({"critical_weight": _WEIGHT, "repulsion_weight": _WEIGHT,
                                "collision_cost": _WEIGHT, "collision_margin_distance": _THRESHOLD,
                                "near_goal_distance": _THRESHOLD})
    _bools = frozenset({"enabled", "consider_footprint"})
    _strings = frozenset({"inflation_layer_name"})

    def __post_init__(self) -> None:
        check_fields(self, {"cost_power": _POWER, **self._ranges}, self._ints, self._bools, self._strings)


@dataclass(frozen=True)
class PathAlignCriticParams(_CriticParams):
    """Mean distance of trajectory points to the path point at the same arc length."""

    enabled: bool = True
    cost_weight: float = 10.0
    cost_power: int = 1
    max_path_occupancy_ratio: float = 0.07
    offset_from_furthest: int = 20
    trajectory_point_step: int = 4
    threshold_to_consider: float = 0.5
    use_path_orientations: bool = False

    _ranges = MappingProxyType({"max_path_occupancy_ratio": (0.0, 1.0, True), "offset_from_furthest": (0, None, True),
                                "trajectory_point_step": (1, None, True), "threshold_to_consider": _THRESHOLD})
    _ints = frozenset({"cost_power", "offset_from_furthest", "trajectory_point_step"})
    _bools = frozenset({"enabled", "use_path_orientations"})


@dataclass(frozen=True)
class PathAngleCriticParams(_CriticParams):
    """Heading of each trajectory's end towards a path point ahead, when the robot faces away from it.
    ``mode``: 0 forward preference, 1 no directional preference, 2 the path's orientations."""

    enabled: bool = True
    cost_weight: float = 2.2
    cost_power: int = 1
    offset_from_furthest: int = 4
    threshold_to_consider: float = 0.5
    max_angle_to_furthest: float = 0.785398
    mode: int = 0

    _ranges = MappingProxyType({"offset_from_furthest": (0, None, True), "threshold_to_consider": _THRESHOLD,
                                "max_angle_to_furthest": (0.0, math.pi, True), "mode": (0, 2, True)})
    _ints = frozenset({"cost_power", "offset_from_furthest", "mode"})


@dataclass(frozen=True)
class PathFollowCriticParams(_CriticParams):
    """Distance of each trajectory's end to a valid path point ``offset_from_furthest`` ahead."""

    enabled: bool = True
    cost_weight: float = 5.0
    cost_power: int = 1
    offset_from_furthest: int = 6
    threshold_to_consider: float = 1.4

    _ranges = MappingProxyType({"offset_from_furthest": (0, None, True), "threshold_to_consider": _THRESHOLD})
    _ints = frozenset({"cost_power", "offset_from_furthest"})


@dataclass(frozen=True)
class PreferForwardCriticParams(_CriticParams):
    """Penalises reverse motion farther than ``threshold_to_consider`` from the goal."""

    enabled: bool = True
    cost_weight: float = 5.0
    cost_power: int = 1
    threshold_to_consider: float = 0.5

    _ranges = MappingProxyType({"threshold_to_consider": _THRESHOLD})


@dataclass(frozen=True)
class TwirlingCriticParams(_CriticParams):
    """Penalises mean |wz| outside the goal checker's xy tolerance."""

    enabled: bool = True
    cost_weight: float = 10.0
    cost_power: int = 1


@dataclass(frozen=True)
class VelocityDeadbandCriticParams(_CriticParams):
    """Penalises |vx| and |wz| below ``deadband_velocities`` [vx, vy, wz] (vy unused: DiffDrive)."""

    enabled: bool = True
    cost_weight: float = 35.0
    cost_power: int = 1
    deadband_velocities: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        v = self.deadband_velocities
        try:
            vals = tuple(float(x) for x in v)
        except (TypeError, ValueError):
            raise ConfigError(f"deadband_velocities must be three numbers [vx, vy, wz], got {v!r}") from None
        if len(vals) != 3 or not all(math.isfinite(x) for x in vals):
            raise ConfigError(f"deadband_velocities must be three finite numbers [vx, vy, wz], got {v!r}")
        object.__setattr__(self, "deadband_velocities", vals)
        super().__post_init__()


# --------------------------------------------------------------------------- data

class CriticData:
    """What the critics read and write in one optimisation (Nav2's CriticData and State).

    ``vx``/``wz``: the rolled-out velocities, (B, T) float32; ``traj_x``/``traj_y``/``traj_yaw``:
    the integrated poses; ``path_*``: the pruned plan (float32); ``pose``: the robot (x, y, yaw);
    ``costs``: (B,) float32, accumulated; ``fail_flag``: set by the cost-map critics when every
    trajectory collides. ``furthest_reached`` and ``path_pts_valid`` are computed once, on first use.
    The cost map: ``cost`` (rows = y), ``origin`` (x, y), ``resolution``, ``track_unknown``;
    the robot: ``footprint`` (n, 2), ``inscribed_radius``, ``circumscribed_radius``; inflation:
    ``inflation_radius``, ``cost_scaling_factor`` (0 / 0: no inflation layer).
    ``goal_xy_tolerance``: the goal checker's (None without one).
    """

    def __init__(self, *, vx, wz, traj_x, traj_y, traj_yaw, path_x, path_y, path_yaw, pose,
                 local_path_length: float, model_dt: float, costs=None, vx_max: float = 0.5, vx_min: float = -0.35,
                 goal_xy_tolerance: float | None = None, cost=None, origin=(0.0, 0.0), resolution: float = 0.05,
                 track_unknown: bool = True, footprint=None, inscribed_radius: float = 0.0,
                 circumscribed_radius: float = 0.0, inflation_radius: float = 0.0, cost_scaling_factor: float = 0.0,
                 furthest_reached: int | None = None, path_pts_valid=None):
        f32 = np.float32
        self.vx, self.wz = np.asarray(vx, f32), np.asarray(wz, f32)
        self.traj_x, self.traj_y, self.traj_yaw = (np.asarray(a, f32) for a in (traj_x, traj_y, traj_yaw))
        self.path_x, self.path_y, self.path_yaw = (np.ascontiguousarray(a, f32) for a in (path_x, path_y, path_yaw))
        self.pose = tuple(float(v) for v in pose)
        self.local_path_length = float(local_path_length)
        self.model_dt = float(model_dt)
        self.costs = np.zeros(self.traj_x.shape[0], f32) if costs is None else costs
        self.vx_max, self.vx_min = float(vx_max), float(vx_min)
        self.goal_xy_tolerance = goal_xy_tolerance
        self.cost = cost
        self.origin = (float(origin[0]), float(origin[1]))
        self.resolution = float(resolution)
        self.track_unknown = bool(track_unknown)
        self.footprint = None if footprint is None else np.ascontiguousarray(footprint, np.float64)
        self.inscribed_radius, self.circumscribed_radius = float(inscribed_radius), float(circumscribed_radius)
        self.inflation_radius, self.cost_scaling_factor = float(inflation_radius), float(cost_scaling_factor)
        self.fail_flag = False
        self.furthest_reached = furthest_reached
        self.path_pts_valid = path_pts_valid

        self.sums: tuple | None = None

    def velocity_sums(self, dvx: float = 0.0, dwz: float = 0.0) -> tuple[np.ndarray, ...]:
        """Per trajectory, in one pass over vx / wz: sum of excess beyond [vx_min, vx_max], sum of
        reverse speed, sum of |wz|, sum of shortfall below the deadband (dvx, dwz). The optimizer
        computes them once per rollout (``set_rollout_sums``); otherwise they are computed here."""
        if self.sums is not None and self.sums[0] == (dvx, dwz):
            return self.sums[1]
        return _velocity_sums(self.vx, self.wz, np.float32(self.vx_max), np.float32(self.vx_min),
                              np.float32(dvx), np.float32(dwz))

    def set_rollout_sums(self, dvx: float = 0.0, dwz: float = 0.0) -> None:
        """The rollouts were just made: compute their velocity sums once for every critic."""
        self.sums = None
        self.sums = ((dvx, dwz), self.velocity_sums(dvx, dwz))


@njit(cache=True)
def _velocity_sums(vx, wz, vmax, vmin, dvx, dwz):
    b, t = vx.shape
    over = np.zeros(b, np.float32)
    back = np.zeros(b, np.float32)
    spin = np.zeros(b, np.float32)
    dead = np.zeros(b, np.float32)
    zero = np.float32(0.0)
    for r in range(b):
        o = bk = sp = de = zero
        for i in range(t):
            v, w = vx[r, i], wz[r, i]
            o += max(v - vmax, zero) + max(vmin - v, zero)
            bk += max(-v, zero)
            sp += abs(w)
            de += max(dvx - abs(v), zero) + max(dwz - abs(w), zero)
        over[r], back[r], spin[r], dead[r] = o, bk, sp, de
    return over, back, spin, dead


def _add(data: CriticData, term, weight: float, power: int) -> None:
    """costs += (term * weight) ** power, as every critic ends."""
    t = term * np.float32(weight)
    data.costs += t ** power if power > 1 else t


# --------------------------------------------------------------------------- shared utilities

def normalize_angles(a):
    """Nav2's utils::normalize_angles: into [-pi, pi) by fmod (arrays or scalars, float32)."""
    r = np.fmod(np.asarray(a, np.float32) + _PI, _TWO_PI)
    return np.where(r < 0.0, r + _PI, r - _PI)


def shortest_angular_distance(frm, to):
    """``to - from`` normalised (Nav2's utils::shortest_angular_distance)."""
    return normalize_angles(np.asarray(to, np.float32) - np.asarray(frm, np.float32))


def _angle_dist(a: float, b: float) -> float:
    """angles::shortest_angular_distance(a, b) for scalars (in double, as angles does)."""
    d = math.fmod(b - a + math.pi, 2.0 * math.pi)
    d = d + math.pi if d < 0.0 else d - math.pi
    return d


def pose_point_angle(pose, px: float, py: float, forward_preference: bool | None = None,
                     point_yaw: float | None = None) -> float:
    """Nav2's utils::posePointAngle: |angle| between the robot's heading and the bearing to (px, py);
    without forward preference the smaller of heading and reversed heading; with ``point_yaw`` the
    bearing is flipped when it points against the point's orientation."""
    x, y, yaw = pose
    bearing = math.atan2(py - y, px - x)
    if point_yaw is not None:
        if abs(_angle_dist(bearing, point_yaw)) > math.pi / 2:
            bearing = _angle_dist(0.0, bearing + math.pi)
        return abs(_angle_dist(bearing, yaw))
    if forward_preference is False:
        return min(abs(_angle_dist(bearing, yaw)), abs(_angle_dist(bearing, _angle_dist(0.0, yaw + math.pi))))
    return abs(_angle_dist(bearing, yaw))


@njit(cache=True)
def _furthest_reached(tx, ty, px, py):
    b, t = tx.shape
    n = px.size
    s = np.zeros(n, np.float32)
    for i in range(1, n):
        s[i] = s[i - 1] + math.sqrt((px[i] - px[i - 1]) ** 2 + (py[i] - py[i - 1]) ** 2)
    best = 0
    for r in range(b):
        arc = np.float32(0.0)
        for c in range(1, t):
            arc += math.sqrt((tx[r, c] - tx[r, c - 1]) ** 2 + (ty[r, c] - ty[r, c - 1]) ** 2)
        lim = np.searchsorted(s, arc)      # lower_bound: first arc length >= the trajectory's
        if lim > n - 1:
            lim = n - 1
        ex, ey = tx[r, t - 1], ty[r, t - 1]
        idx, dmin = 0, np.inf
        for k in range(lim + 1):
            d = (px[k] - ex) ** 2 + (py[k] - ey) ** 2
            if d < dmin:
                dmin, idx = d, k
        if idx > best:
            best = idx
        if best == n - 1:
            break
    return best


def furthest_reached_path_point(data: CriticData) -> int:
    """Nav2's findPathFurthestReachedPoint: the furthest path index that a trajectory's end is
    closest to, searching only path points within that trajectory's own arc length."""
    if data.furthest_reached is None:
        if data.path_x.size == 0 or data.traj_x.shape[1] == 0:
            data.furthest_reached = 0
        else:
            data.furthest_reached = int(_furthest_reached(data.traj_x, data.traj_y, data.path_x, data.path_y))
    return data.furthest_reached


@njit(cache=True)
def cells_cost(xs, ys, cost, ox, oy, res):
    """Costmap2D::worldToMap + getCost for each point (x, y) in double: the cell's cost, or -1
    off the map (left of / below the origin or past the last cell)."""
    h, w = cost.shape
    out = np.full(xs.size, -1, np.int64)
    for i in range(xs.size):
        x, y = np.float64(xs[i]), np.float64(ys[i])
        if x < ox or y < oy:
            continue
        mx, my = int((x - ox) / res), int((y - oy) / res)
        if mx < w and my < h:
            out[i] = cost[my, mx]
    return out


def path_points_valid(data: CriticData) -> np.ndarray:
    """Nav2's findPathCosts: for each path point but the last, whether it is on the cost map and
    neither LETHAL nor INSCRIBED (unknown is valid when the cost map tracks unknown space)."""
    if data.path_pts_valid is None:
        n = max(data.path_x.size - 1, 0)
        if data.cost is None or not n:
            data.path_pts_valid = np.zeros(n, bool)
        else:
            c = cells_cost(data.path_x[:n], data.path_y[:n], data.cost, data.origin[0], data.origin[1],
                           data.resolution)
            data.path_pts_valid = (c >= 0) & ((c < INSCRIBED) | ((c == NO_INFORMATION) & data.track_unknown))
    return data.path_pts_valid


@njit(cache=True)
def _point_cost(cost, mx, my):
    return cost[my, mx]


@njit(cache=True)
def _line_cost(cost, x0, y0, x1, y1):
    """Max cost on the Bresenham line between two cells (LETHAL ends it; off-grid cells are skipped)."""
    h, w = cost.shape
    dx, dy = abs(x1 - x0), abs(y1 - y0)
    sx = 1 if x1 >= x0 else -1
    sy = 1 if y1 >= y0 else -1
    err = dx - dy
    best = 0
    while True:
        if 0 <= x0 < w and 0 <= y0 < h:
            c = cost[y0, x0]
            if c == LETHAL:
                return LETHAL
            if c > best:
                best = c
        if x0 == x1 and y0 == y1:
            return best
        e2 = 2 * err
        if e2 > -dy:
            err -= dy
            x0 += sx
        if e2 < dx:
            err += dx
            y0 += sy


@njit(cache=True)
def _footprint_cost(cost, ox, oy, res, poly, x, y, th):
    h, w = cost.shape
    n = poly.shape[0]
    c, s = math.cos(th), math.sin(th)
    xs = np.empty(n, np.int64)
    ys = np.empty(n, np.int64)
    for k in range(n):
        wx = x + c * poly[k, 0] - s * poly[k, 1]
        wy = y + s * poly[k, 0] + c * poly[k, 1]
        if wx < ox or wy < oy:
            return LETHAL
        mx, my = int((wx - ox) / res), int((wy - oy) / res)
        if mx >= w or my >= h:
            return LETHAL
        xs[k], ys[k] = mx, my
    best = 0
    for k in range(n):
        lc = _line_cost(cost, xs[k], ys[k], xs[(k + 1) % n], ys[(k + 1) % n])
        if lc == LETHAL:
            return LETHAL
        if lc > best:
            best = lc
    return best


def footprint_cost(cost, origin, resolution: float, footprint, pose) -> int:
    """costmap_2d's FootprintCollisionChecker::footprintCostAtPose: the highest cost on the
    footprint polygon's edges placed at ``pose``; LETHAL when a vertex is off the map."""
    return int(_footprint_cost(cost, float(origin[0]), float(origin[1]), float(resolution),
                               np.ascontiguousarray(footprint, np.float64), float(pose[0]), float(pose[1]),
                               float(pose[2])))


def compute_cost(distance_m: float, inscribed: float, scaling: float) -> float:
    """costmap_2d InflationLayer::computeCost of a distance in metres (cells x resolution)."""
    if distance_m == 0.0:
        return float(LETHAL)
    if distance_m <= inscribed:
        return float(INSCRIBED)
    return float(math.floor((INSCRIBED - 1) * math.exp(-scaling * (distance_m - inscribed))))


def circumscribed_cost(data: CriticData, *, strict_radius: bool) -> float:
    """The cost at the circumscribed radius, below which a footprint check is never needed (-1
    without an inflation layer; with ``strict_radius`` (CostCritic) 0 when the inflation radius
    is smaller than the circumscribed radius)."""
    if data.inflation_radius <= 0.0:
        return -1.0
    if strict_radius and data.inflation_radius < data.circumscribed_radius:
        return 0.0
    return compute_cost(data.circumscribed_radius, data.inscribed_radius, data.cost_scaling_factor)


# --------------------------------------------------------------------------- critics

def score_constraint(p: ConstraintCriticParams, data: CriticData) -> None:
    if not p.enabled:
        return
    _add(data, data.velocity_sums()[0] * np.float32(data.model_dt), p.cost_weight, p.cost_power)


def score_goal(p: GoalCriticParams, data: CriticData) -> None:
    if not p.enabled or data.local_path_length > p.threshold_to_consider:
        return
    gx, gy = data.path_x[-1], data.path_y[-1]
    d = np.sqrt((data.traj_x - gx) ** 2 + (data.traj_y - gy) ** 2).mean(axis=1)
    _add(data, d, p.cost_weight, p.cost_power)


def score_goal_angle(p: GoalAngleCriticParams, data: CriticData) -> None:
    if not p.enabled or data.local_path_length > p.threshold_to_consider:
        return
    goal_yaw = data.path_yaw[-1]
    d = np.abs(shortest_angular_distance(data.traj_yaw, goal_yaw))
    if p.symmetric_yaw_tolerance:
        flipped = np.float32(_angle_dist(0.0, float(goal_yaw) + math.pi))
        d = np.minimum(d, np.abs(shortest_angular_distance(data.traj_yaw, flipped)))
    _add(data, d.mean(axis=1), p.cost_weight, p.cost_power)


def score_prefer_forward(p: PreferForwardCriticParams, data: CriticData) -> None:
    if not p.enabled or data.local_path_length < p.threshold_to_consider:
        return
    _add(data, data.velocity_sums()[1] * np.float32(data.model_dt), p.cost_weight, p.cost_power)


def score_twirling(p: TwirlingCriticParams, data: CriticData) -> None:
    if not p.enabled:
        return
    if data.goal_xy_tolerance is not None and data.local_path_length < data.goal_xy_tolerance:
        return
    _add(data, data.velocity_sums()[2] / np.float32(data.wz.shape[1]), p.cost_weight, p.cost_power)


def score_velocity_deadband(p: VelocityDeadbandCriticParams, data: CriticData) -> None:
    if not p.enabled:
        return
    dvx, _, dwz = (abs(v) for v in p.deadband_velocities)
    _add(data, data.velocity_sums(dvx, dwz)[3] * np.float32(data.model_dt), p.cost_weight, p.cost_power)


def score_path_follow(p: PathFollowCriticParams, data: CriticData) -> None:
    if not p.enabled or data.path_x.size < 2 or data.local_path_length < p.threshold_to_consider:
        return
    furthest = furthest_reached_path_point(data)
    valid = path_points_valid(data)
    last = data.path_x.size - 1
    idx = min(furthest + p.offset_from_furthest, last)
    while idx < last - 1 and not valid[idx]:
        idx += 1
    d = np.sqrt((data.traj_x[:, -1] - data.path_x[idx]) ** 2 + (data.traj_y[:, -1] - data.path_y[idx]) ** 2)
    _add(data, d, p.cost_weight, p.cost_power)


def score_path_angle(p: PathAngleCriticParams, data: CriticData, *, mode: int | None = None) -> None:
    """``mode`` overrides ``p.mode`` (the optimizer passes the effective one: no directional
    preference falls back to forward preference when reversing is not allowed)."""
    if not p.enabled or data.local_path_length < p.threshold_to_consider:
        return
    mode = p.mode if mode is None else mode
    idx = min(furthest_reached_path_point(data) + p.offset_from_furthest, data.path_x.size - 1)
    gx, gy, gyaw = float(data.path_x[idx]), float(data.path_y[idx]), float(data.path_yaw[idx])
    if mode == 0:
        angle = pose_point_angle(data.pose, gx, gy, True)
    elif mode == 1:
        angle = pose_point_angle(data.pose, gx, gy, False)
    else:
        angle = pose_point_angle(data.pose, gx, gy, point_yaw=gyaw)
    if angle < p.max_angle_to_furthest:
        return
    last_yaw = data.traj_yaw[:, -1]
    bearing = np.arctan2(np.float32(gy) - data.traj_y[:, -1], np.float32(gx) - data.traj_x[:, -1])
    if mode == 1:
        flip = np.abs(shortest_angular_distance(last_yaw, bearing)) >= _PI / 2
        bearing = np.where(flip, normalize_angles(bearing + _PI), bearing)
    elif mode == 2:
        flip = np.abs(normalize_angles(bearing - np.float32(gyaw))) >= _PI / 2
        bearing = np.where(flip, normalize_angles(bearing + _PI), bearing)
    _add(data, np.abs(shortest_angular_distance(last_yaw, bearing)), p.cost_weight, p.cost_power)


@njit(cache=True)
def _closest_path_pt(s, dist, init):
    """Nav2's findClosestPathPt: the index of the cumulative distance nearest ``dist``, from ``init`` on."""
    prev = s[init] if init != 0 else np.float32(0.0)
    n = s.size
    for i in range(init + 1, n):
        cur = s[i]
        if cur > dist:
            if dist - prev < cur - dist:
                return i - 1
            return i
        prev = cur
    return n - 1


@njit(cache=True)
def _path_align(tx, ty, tyaw, px, py, pyaw, valid, step, use_orient):
    b, t = tx.shape
    n = px.size                      # the path's first ``furthest`` points
    s = np.zeros(n, np.float32)
    for i in range(1, n):
        s[i] = s[i - 1] + math.sqrt((px[i] - px[i - 1]) ** 2 + (py[i] - py[i - 1]) ** 2)
    cols = (t - 1) // step + 1
    out = np.zeros(b, np.float32)
    for r in range(b):
        total = np.float32(0.0)
        samples = 0
        arc = np.float32(0.0)
        pt = 0
        x0, y0 = tx[r, 0], ty[r, 0]
        for q in range(1, cols):
            c = q * step
            x, y = tx[r, c], ty[r, c]
            arc += math.sqrt((x - x0) ** 2 + (y - y0) ** 2)
            x0, y0 = x, y
            pt = _closest_path_pt(s, arc, pt)
            if valid[pt]:
                dx, dy = px[pt] - x, py[pt] - y
                samples += 1
                if use_orient:
                    dyaw = (tyaw[r, c] - pyaw[pt] + math.pi) % (2.0 * math.pi) - math.pi
                    total += math.sqrt(dx * dx + dy * dy + dyaw * dyaw)
                else:
                    total += math.sqrt(dx * dx + dy * dy)
        if samples > 0:
            out[r] = total / samples
    return out


def score_path_align(p: PathAlignCriticParams, data: CriticData) -> None:
    if not p.enabled or data.local_path_length < p.threshold_to_consider:
        return
    n = furthest_reached_path_point(data)
    if n < p.offset_from_furthest:
        return
    valid = path_points_valid(data)
    invalid = np.cumsum(~valid[:n])
    # the source gives up as soon as the running count of blocked points passes both limits
    if np.any((invalid / np.float32(n) > p.max_path_occupancy_ratio) & (invalid > 2)):
        return
    cost = _path_align(data.traj_x, data.traj_y, data.traj_yaw, data.path_x[:n], data.path_y[:n],
                       data.path_yaw[:n], np.ascontiguousarray(valid[:n]), p.trajectory_point_step,
                       p.use_path_orientations)
    _add(data, cost, p.cost_weight, p.cost_power)


@njit(cache=True)
def _cost_critic(tx, ty, tyaw, cost, ox, oy, res, step, track_unknown, footprint, use_fp, possible,
                 collision_cost, critical_cost, near_collision, near_goal, collided):
    b, t = tx.shape
    h, w = cost.shape
    cols = (t - 1) // step + 1
    out = np.zeros(b, np.float32)
    all_collide = True
    ox32, oy32, res32 = np.float32(ox), np.float32(oy), np.float32(res)
    for r in range(b):
        hit = False
        acc = np.float32(0.0)
        for q in range(cols):
            c = q * step
            x, y = tx[r, c], ty[r, c]
            if x < ox32 or y < oy32:
                pc = np.float32(NO_INFORMATION)
            else:
                mx = int((x - ox32) / res32)
                my = int((y - oy32) / res32)
                if mx < w and my < h:
                    pc = np.float32(cost[my, mx])
                    if pc < 1.0:
                        continue
                else:
                    pc = np.float32(NO_INFORMATION)
            score = pc
            if use_fp and (pc >= possible or possible < 1.0):
                score = np.float32(_footprint_cost(cost, ox, oy, res, footprint, float(x), float(y), float(tyaw[r, c])))
            v = int(score)
            coll = v == LETHAL or (v == INSCRIBED and not use_fp) or (v == NO_INFORMATION and not track_unknown)
            if coll:
                acc = np.float32(collision_cost)
                hit = True
                collided[r] = True
                break
            if pc >= near_collision:
                acc += np.float32(critical_cost)
            elif not near_goal:
                acc += pc
        out[r] = acc
        all_collide = all_collide and hit
    return out, all_collide


def score_cost(p: CostCriticParams, data: CriticData, collided: np.ndarray | None = None) -> None:
    """CostCritic: costs under every ``trajectory_point_step``-th point, summed and normalised by
    the number of points evaluated; a collision replaces the sum with ``collision_cost``."""
    if not p.enabled or data.cost is None:
        return
    possible = circumscribed_cost(data, strict_radius=True) if p.consider_footprint else 0.0
    fp = data.footprint if data.footprint is not None else np.zeros((0, 2))
    if collided is None:
        collided = np.zeros(data.traj_x.shape[0], bool)
    near_goal = data.local_path_length < p.near_goal_distance
    cost, all_collide = _cost_critic(data.traj_x, data.traj_y, data.traj_yaw, data.cost, data.origin[0],
                                     data.origin[1], data.resolution, p.trajectory_point_step, data.track_unknown,
                                     np.ascontiguousarray(fp, np.float64), p.consider_footprint, np.float32(possible),
                                     p.collision_cost, p.critical_cost, p.near_collision_cost, near_goal, collided)
    cols = (data.traj_x.shape[1] - 1) // p.trajectory_point_step + 1
    _add(data, cost, p.cost_weight / 254.0 / cols, p.cost_power)
    data.fail_flag = bool(all_collide)


@njit(cache=True)
def _obstacles_critic(tx, ty, tyaw, cost, ox, oy, res, track_unknown, footprint, use_fp, possible,
                      inflation_radius, scale, inscribed, margin, near_goal, collision_cost, collided):
    b, t = tx.shape
    h, w = cost.shape
    raw = np.zeros(b, np.float32)
    rep = np.zeros(b, np.float32)
    all_collide = True
    log253 = math.log(253.0)
    for r in range(b):
        hit = False
        acc = np.float32(0.0)
        for c in range(t):
            x, y = tx[r, c], ty[r, c]
            fpc = False
            if x < ox or y < oy or int((x - ox) / res) >= w or int((y - oy) / res) >= h:
                pc = np.float32(NO_INFORMATION)
            else:
                pc = np.float32(cost[int((y - oy) / res), int((x - ox) / res)])
                if use_fp and (pc >= possible or possible < 1.0):
                    pc = np.float32(_footprint_cost(cost, ox, oy, res, footprint, float(x), float(y),
                                                    float(tyaw[r, c])))
                    fpc = True
            if pc < 1.0:
                continue
            v = int(pc)
            if v == LETHAL or (v == INSCRIBED and not use_fp) or (v == NO_INFORMATION and not track_unknown):
                hit = True
                break
            if inflation_radius == 0.0 or scale == 0.0:
                continue
            d = (scale * inscribed - math.log(pc) + log253) / scale
            if not fpc:
                d -= inscribed
            if d < margin:
                acc += np.float32(margin - d)
            if not near_goal:
                rep[r] += np.float32(inflation_radius - d)
        if not hit:
            all_collide = False
        raw[r] = np.float32(collision_cost) if hit else acc
        if hit:
            collided[r] = True
    return raw, rep, all_collide


def score_obstacles(p: ObstaclesCriticParams, data: CriticData, collided: np.ndarray | None = None) -> None:
    """ObstaclesCritic: distances to obstacles recovered from the inflation formula; the
    repulsive term is normalised by its minimum over the batch and the trajectory length."""
    if not p.enabled or data.cost is None:
        return
    possible = circumscribed_cost(data, strict_radius=False) if p.consider_footprint else 0.0
    fp = data.footprint if data.footprint is not None else np.zeros((0, 2))
    if collided is None:
        collided = np.zeros(data.traj_x.shape[0], bool)
    near_goal = data.local_path_length < p.near_goal_distance
    raw, rep, all_collide = _obstacles_critic(
        data.traj_x, data.traj_y, data.traj_yaw, data.cost, data.origin[0], data.origin[1], data.resolution,
        data.track_unknown, np.ascontiguousarray(fp, np.float64), p.consider_footprint, np.float32(possible),
        data.inflation_radius, data.cost_scaling_factor, data.inscribed_radius, p.collision_margin_distance,
        near_goal, p.collision_cost, collided)
    rep_n = (rep - rep.min()) / np.float32(data.traj_x.shape[1])
    term = np.float32(p.critical_weight) * raw + np.float32(p.repulsion_weight) * rep_n
    data.costs += term ** p.cost_power if p.cost_power > 1 else term
    data.fail_flag = bool(all_collide)


#: critic name (Nav2's, as in ``critics: [...]``) -> (parameter dataclass, scoring function)
CRITICS: Mapping[str, tuple[type, Any]] = MappingProxyType({
    "ConstraintCritic": (ConstraintCriticParams, score_constraint),
    "CostCritic": (CostCriticParams, score_cost),
    "GoalCritic": (GoalCriticParams, score_goal),
    "GoalAngleCritic": (GoalAngleCriticParams, score_goal_angle),
    "ObstaclesCritic": (ObstaclesCriticParams, score_obstacles),
    "PathAlignCritic": (PathAlignCriticParams, score_path_align),
    "PathAngleCritic": (PathAngleCriticParams, score_path_angle),
    "PathFollowCritic": (PathFollowCriticParams, score_path_follow),
    "PreferForwardCritic": (PreferForwardCriticParams, score_prefer_forward),
    "TwirlingCritic": (TwirlingCriticParams, score_twirling),
    "VelocityDeadbandCritic": (VelocityDeadbandCriticParams, score_velocity_deadband),
})
