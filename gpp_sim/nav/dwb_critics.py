"""DWB's trajectory critics (Nav2 dwb_critics), scoring a whole batch of trajectories at once.

A batch is what :mod:`gpp_sim.nav.dwb` generates: ``poses`` (k, n, 3) in the map frame with
``counts`` (k,) valid poses per row, ``twists`` (k, 3) the sampled commands (x, y, theta),
``dts`` (k,) the time step of each row. Every critic's ``score(ctx, batch)`` returns the raw
scores (k,) and an illegal code per row (0: legal; the others are ``ILLEGAL_REASONS``), which
stand for the IllegalTrajectoryException the C++ throws. The planner weighs the raw scores
with ``scale_for(ctx)`` (Nav2's ``getScale``) and skips critics whose scale is 0, as
DWBLocalPlanner::scoreTrajectory does.

Semantics follow the sources in ../shared/anchors/nav2/nav2_dwb_controller/dwb_critics:

* BaseObstacle: the cost of the cell under each pose; LETHAL, INSCRIBED and NO_INFORMATION
  are illegal, a pose off the local cost map too; the last pose's cost, or the sum with
  ``sum_scores``;
* ObstacleFootprint: the footprint polygon's edges walked cell by cell (dwb's LineIterator,
  Bresenham); LETHAL and NO_INFORMATION illegal, the highest cost met is the pose's score;
* the MapGrid critics (PathDist, GoalDist, PathAlign, GoalAlign) propagate Manhattan
  distances over the local cost map from the plan's cells (PathDist, PathAlign) or the last
  plan cell on the map (GoalDist, GoalAlign; the goal moved ``forward_point_distance``
  along the robot-to-goal bearing for GoalAlign) with costmap_queue's expansion: a priority
  queue on the Manhattan distance to the source a cell was reached from, first-in first-out
  among equals, 4 neighbours, a cell taken when first queued. Cells never reached keep the
  unreachable score (cells + 1). Nav2's queue (Humble's as main's; ROS 1's dwb stopped at
  obstacle cells) accepts every cell, as here: the grid is the Manhattan distance to the
  nearest source whatever lies between, so a plan that turns back within the window can pull
  the robot at a wall (a local minimum of DWB's, left as it is). ``aggregation_type`` last / sum / product; PathDist and GoalDist make off-grid,
  obstacle and unreachable scores illegal (stop_on_failure), the Align critics score only
  the last pose with "last" and fail only off the grid. Their scale is
  ``resolution * 0.5 * scale``; PathAlign's is 0 within ``forward_point_distance`` of the goal;
* RotateToGoal, Oscillation, PreferForward and Twirling: as their sources (see each class).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any, Mapping

import numpy as np

from ..map.costmap import INSCRIBED, LETHAL, NO_INFORMATION
from ..errors import ConfigError
from ..kernels import njit

__all__ = [
    "CRITIC_TYPES", "ILLEGAL_REASONS", "AlignParams", "BaseObstacleParams", "CriticParams", "MapGridParams",
    "OscillationParams", "PreferForwardParams", "RotateToGoalParams", "critic_class_name", "make_critic",
    "manhattan_distance_grid", "adjust_plan_resolution", "project_pose", "shortest_angular_distance",
]

#: illegal codes -> the reason the C++ exception gives
ILLEGAL_REASONS = {1: "Trajectory Goes Off Grid.", 2: "Trajectory Hits Obstacle.",
                   3: "Trajectory Hits Unreachable Area.", 4: "Trajectory Hits Unknown Region.",
                   5: "Footprint Goes Off Grid.", 6: "Not slowing down near goal.",
                   7: "Nonrotation command near goal.", 8: "Trajectory is oscillating."}
_OFF_GRID, _OBSTACLE, _UNREACHABLE, _UNKNOWN, _FOOTPRINT_OFF, _NOT_SLOWING, _NOT_ROTATING, _OSCILLATING = range(1, 9)

_AGGREGATION = {"last": 0, "sum": 1, "product": 2}


def shortest_angular_distance(a, b):
    """angles::shortest_angular_distance(a, b): b - a wrapped to [-pi, pi] (works on arrays)."""
    d = np.remainder(np.asarray(b, dtype=np.float64) - a + math.pi, 2.0 * math.pi) - math.pi
    return d


# --------------------------------------------------------------------------- parameters

@dataclass(frozen=True)
class CriticParams:
    """``<Critic>.scale`` (TrajectoryCritic's default 1.0); every critic has it."""

    scale: float = 1.0

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if f.type in ("bool", bool):
                if not isinstance(v, (bool, np.bool_)):
                    raise ConfigError(f"{f.name} must be true or false, got {v!r}")
            elif f.type in ("str", str):
                if not isinstance(v, str) or v.lower() not in _AGGREGATION:
                    raise ConfigError(f"{f.name} must be one of {', '.join(_AGGREGATION)}, got {v!r}")
                object.__setattr__(self, f.name, v.lower())
            else:
                if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float)) or not math.isfinite(v):
                    raise ConfigError(f"{f.name} must be a finite number, got {v!r}")
                if f.name in _NON_NEGATIVE and v < 0:
                    raise ConfigError(f"{f.name} must be >= 0, got {v!r}")
                object.__setattr__(self, f.name, float(v))

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any], *, source: str = "parameters") -> "CriticParams":
        names = {f.name for f in fields(cls)}
        unknown = sorted(k for k in values if k not in names)
        if unknown:
            raise ConfigError(f"{source}: unknown parameter {unknown[0]!r} (known: {', '.join(sorted(names))})")
        try:
            return cls(**dict(values))
        except ConfigError as exc:
            raise ConfigError(f"{source}.{exc}") from None


#: values that are lengths, weights or times where a negative value has no meaning
_NON_NEGATIVE = frozenset({"scale", "slowing_factor", "forward_point_distance", "penalty", "strafe_x",
                           "strafe_theta", "theta_scale"})


@dataclass(frozen=True)
class RotateToGoalParams(CriticParams):
    """RotateToGoal: ``slowing_factor`` 5.0, ``lookahead_time`` -1 (< 0: the last pose's yaw)."""

    slowing_factor: float = 5.0
    lookahead_time: float = -1.0


@dataclass(frozen=True)
class OscillationParams(CriticParams):
    """Oscillation: a negative reset distance, angle or time disables that reset condition."""

    oscillation_reset_dist: float = 0.05
    oscillation_reset_angle: float = 0.2
    oscillation_reset_time: float = -1.0
    x_only_threshold: float = 0.05


@dataclass(frozen=True)
class BaseObstacleParams(CriticParams):
    """BaseObstacle / ObstacleFootprint: ``sum_scores`` adds every pose's cost (default: the last)."""

    sum_scores: bool = False


@dataclass(frozen=True)
class MapGridParams(CriticParams):
    """PathDist / GoalDist: ``aggregation_type`` last, sum or product."""

    aggregation_type: str = "last"


@dataclass(frozen=True)
class AlignParams(MapGridParams):
    """PathAlign / GoalAlign: the pose scored is ``forward_point_distance`` ahead of each pose."""

    forward_point_distance: float = 0.325


@dataclass(frozen=True)
class PreferForwardParams(CriticParams):
    penalty: float = 1.0
    strafe_x: float = 0.1
    strafe_theta: float = 0.2
    theta_scale: float = 10.0


def critic_class_name(name: str) -> str:
    """``dwb_critics::PathAlignCritic`` / ``PathAlignCritic`` / ``PathAlign`` -> ``PathAlign``
    (DWBLocalPlanner::resolveCriticClassName in reverse)."""
    base = name.rsplit("::", 1)[-1]
    return base[:-len("Critic")] if base.endswith("Critic") else base


# --------------------------------------------------------------------------- kernels

@njit(cache=True)
def _world_to_map(wx, wy, ox, oy, res, w, h):
    """Costmap2D::worldToMap: (mx, my), or (-1, -1) off the grid."""
    if wx < ox or wy < oy:
        return -1, -1
    mx = int((wx - ox) / res)
    my = int((wy - oy) / res)
    if mx < w and my < h:
        return mx, my
    return -1, -1


@njit(cache=True)
def _pose_cells(poses, counts, ox, oy, res, w, h):
    """Flat cell index (my * w + mx) of each pose, -1 off the grid; entries past counts unset."""
    cells = np.empty(poses.shape[:2], np.int64)
    for i in range(poses.shape[0]):
        for j in range(counts[i]):
            mx, my = _world_to_map(poses[i, j, 0], poses[i, j, 1], ox, oy, res, w, h)
            cells[i, j] = my * w + mx if mx >= 0 else -1
    return cells


@njit(cache=True)
def _base_obstacle(cells, counts, cost, sum_scores, out, bad):
    flat = cost.ravel()
    for i in range(cells.shape[0]):
        score = 0.0
        for j in range(counts[i]):
            idx = cells[i, j]
            if idx < 0:
                bad[i] = 1
                break
            c = flat[idx]
            if c == LETHAL or c == INSCRIBED or c == NO_INFORMATION:
                bad[i] = 2
                break
            score = (score if sum_scores else 0.0) + c
        out[i] = score


@njit(cache=True)
def _line_cost(cost, x0, y0, x1, y1):
    """dwb LineIterator over the cells from (x0, y0) to (x1, y1): the highest cost, or -1 on
    LETHAL, -2 on NO_INFORMATION."""
    dx, dy = abs(x1 - x0), abs(y1 - y0)
    xinc1 = xinc2 = 1 if x1 >= x0 else -1
    yinc1 = yinc2 = 1 if y1 >= y0 else -1
    if dx >= dy:
        xinc1, yinc2, den, num, numadd, npix = 0, 0, dx, dx // 2, dy, dx
    else:
        xinc2, yinc1, den, num, numadd, npix = 0, 0, dy, dy // 2, dx, dy
    x, y = x0, y0
    best = 0.0
    for _ in range(npix + 1):
        c = cost[y, x]
        if c == LETHAL:
            return -1.0
        if c == NO_INFORMATION:
            return -2.0
        if c > best:
            best = c
        num += numadd
        if num >= den:
            num -= den
            x += xinc1
            y += yinc1
        x += xinc2
        y += yinc2
    return best


@njit(cache=True)
def _footprint(poses, counts, cost, ox, oy, res, poly, sum_scores, out, bad):
    h, w = cost.shape
    m = poly.shape[0]
    cx = np.empty(m, np.int64)
    cy = np.empty(m, np.int64)
    for i in range(poses.shape[0]):
        score = 0.0
        for j in range(counts[i]):
            x, y, th = poses[i, j, 0], poses[i, j, 1], poses[i, j, 2]
            mx, my = _world_to_map(x, y, ox, oy, res, w, h)
            if mx < 0:
                bad[i] = 1
                break
            c, s = math.cos(th), math.sin(th)
            for k in range(m):
                cx[k], cy[k] = _world_to_map(x + poly[k, 0] * c - poly[k, 1] * s, y + poly[k, 0] * s + poly[k, 1] * c,
                                             ox, oy, res, w, h)
                if cx[k] < 0:
                    bad[i] = 5
                    break
            if bad[i] != 0:
                break
            fp = 0.0
            for k in range(m):
                k1 = (k + 1) % m
                lc = _line_cost(cost, cx[k], cy[k], cx[k1], cy[k1])
                if lc < 0.0:
                    bad[i] = 2 if lc == -1.0 else 4
                    break
                fp = max(fp, lc)
            if bad[i] != 0:
                break
            score = (score if sum_scores else 0.0) + fp
        out[i] = score


@njit(cache=True)
def _map_grid(poses, counts, cells, values, ox, oy, res, fwd, aggregation, last_only, stop_on_failure,
              obstacle_score, out, bad):
    """MapGridCritic::scoreTrajectory; the poses' own cells (``cells``) unless ``fwd`` moves the point."""
    h, w = values.shape
    flat = values.ravel()
    unreachable = obstacle_score + 1.0
    for i in range(poses.shape[0]):
        score = 1.0 if aggregation == 2 else 0.0
        j0 = counts[i] - 1 if last_only else 0
        for j in range(j0, counts[i]):
            if fwd != 0.0:
                mx, my = _world_to_map(poses[i, j, 0] + fwd * math.cos(poses[i, j, 2]),
                                       poses[i, j, 1] + fwd * math.sin(poses[i, j, 2]), ox, oy, res, w, h)
                idx = my * w + mx if mx >= 0 else -1
            else:
                idx = cells[i, j]
            if idx < 0:
                bad[i] = 1
                break
            g = flat[idx]
            if stop_on_failure:
                if g == obstacle_score:
                    bad[i] = 2
                    break
                if g == unreachable:
                    bad[i] = 3
                    break
            if aggregation == 0:
                score = g
            elif aggregation == 1:
                score += g
            elif score > 0:
                score *= g
        out[i] = score


@njit(cache=True)
def _propagate(h, w, src_x, src_y):
    """costmap_queue (Manhattan) from the source cells in order; every cell may be queued."""
    n = h * w
    values = np.full(n, n + 1.0)
    seen = np.zeros(n, np.bool_)
    nb = h + w + 1
    head = np.full(nb, -1, np.int64)
    tail = np.full(nb, -1, np.int64)
    nxt = np.full(n, -1, np.int64)
    e_cell = np.empty(n, np.int64)
    e_src = np.empty(n, np.int64)
    used = 0
    queued = 0
    cur = 0
    for k in range(src_x.size):
        idx = src_y[k] * w + src_x[k]
        if seen[idx]:
            continue
        seen[idx] = True
        e_cell[used], e_src[used] = idx, idx
        if tail[0] < 0:
            head[0] = used
        else:
            nxt[tail[0]] = used
        tail[0] = used
        used += 1
        queued += 1
    while queued > 0:
        while head[cur] < 0:
            cur += 1
        e = head[cur]
        head[cur] = nxt[e]
        if head[cur] < 0:
            tail[cur] = -1
        queued -= 1
        idx, s = e_cell[e], e_src[e]
        x, y, sx, sy = idx % w, idx // w, e_src[e] % w, e_src[e] // w
        values[idx] = abs(sx - x) + abs(sy - y)
        for d in range(4):
            if d == 0:
                if x == 0:
                    continue
                nx, ny = x - 1, y
            elif d == 1:
                if y == 0:
                    continue
                nx, ny = x, y - 1
            elif d == 2:
                if x == w - 1:
                    continue
                nx, ny = x + 1, y
            else:
                if y == h - 1:
                    continue
                nx, ny = x, y + 1
            ni = ny * w + nx
            if seen[ni]:
                continue
            seen[ni] = True
            p = abs(sx - nx) + abs(sy - ny)
            e_cell[used], e_src[used] = ni, s
            if tail[p] < 0:
                head[p] = used
            else:
                nxt[tail[p]] = used
            tail[p] = used
            used += 1
            queued += 1
            if p < cur:
                cur = p
    return values.reshape(h, w)


@njit(cache=True)
def _adjust_resolution(xyt, res):
    """nav_2d_utils::adjustPlanResolution: points put in between poses farther apart than ``res``."""
    n = xyt.shape[0]
    if n == 0:
        return xyt.copy()
    total = n
    for i in range(1, n):
        d2 = (xyt[i, 0] - xyt[i - 1, 0]) ** 2 + (xyt[i, 1] - xyt[i - 1, 1]) ** 2
        if d2 > res * res:
            total += int(math.ceil((math.sqrt(d2) - res) / res) + 1.0) - 1
    out = np.empty((total, 3))
    out[0] = xyt[0]
    k = 1
    for i in range(1, n):
        lx, ly, lt = xyt[i - 1, 0], xyt[i - 1, 1], xyt[i - 1, 2]
        d2 = (xyt[i, 0] - lx) ** 2 + (xyt[i, 1] - ly) ** 2
        if d2 > res * res:
            steps = int(math.ceil((math.sqrt(d2) - res) / res) + 1.0)
            ddx, ddy, ddt = (xyt[i, 0] - lx) / steps, (xyt[i, 1] - ly) / steps, (xyt[i, 2] - lt) / steps
            for j in range(1, steps):
                out[k, 0], out[k, 1], out[k, 2] = lx + j * ddx, ly + j * ddy, lt + j * ddt
                k += 1
        out[k] = xyt[i]
        k += 1
    return out


@njit(cache=True)
def _source_cells(pts, cost, ox, oy, res):
    """Map (x, y) of the points from the first on the map and known up to the first after it that is not."""
    h, w = cost.shape
    out = np.empty((pts.shape[0], 2), np.int64)
    k = 0
    for i in range(pts.shape[0]):
        mx, my = _world_to_map(pts[i, 0], pts[i, 1], ox, oy, res, w, h)
        if mx >= 0 and cost[my, mx] != NO_INFORMATION:
            out[k, 0], out[k, 1] = mx, my
            k += 1
        elif k > 0:
            break
    return out[:k]


def adjust_plan_resolution(plan: np.ndarray, resolution: float) -> np.ndarray:
    """(n, 3) plan with points added so that no two are farther apart than ``resolution``."""
    return _adjust_resolution(np.ascontiguousarray(plan, dtype=np.float64), float(resolution))


def manhattan_distance_grid(shape: tuple[int, int], cells_xy: np.ndarray) -> np.ndarray:
    """MapGridCritic's grid after propagateManhattanDistances from ``cells_xy`` ((m, 2) map x, y, queued in order).

    From one cell (GoalDist, GoalAlign) every cell is reached through a neighbour one step
    nearer, so its value is the Manhattan distance itself, computed directly here.
    """
    cells = np.asarray(cells_xy, dtype=np.int64).reshape(-1, 2)
    h, w = int(shape[0]), int(shape[1])
    if len(cells) == 1:
        return np.abs(np.arange(h, dtype=np.float64)[:, None] - cells[0, 1]) + \
            np.abs(np.arange(w, dtype=np.float64)[None, :] - cells[0, 0])
    return _propagate(h, w, np.ascontiguousarray(cells[:, 0]), np.ascontiguousarray(cells[:, 1]))


# --------------------------------------------------------------------------- critics

def project_pose(poses: np.ndarray, counts: np.ndarray, dts: np.ndarray, time: float) -> np.ndarray:
    """dwb_core::projectPose for each row: the pose at ``time`` with pose i at i * dt, the first
    before the start, the last after the end, linear in x and y and along the shorter arc in
    yaw (the slerp of two rotations about z) in between. (k, 3)."""
    rows = np.arange(counts.size)
    last = counts - 1
    pos = np.clip(time / dts, 0.0, last.astype(np.float64))
    i0 = np.minimum(np.floor(pos).astype(np.int64), last)
    i1 = np.minimum(i0 + 1, last)
    r = pos - i0
    a, b = poses[rows, i0], poses[rows, i1]
    out = a * (1.0 - r[:, None]) + b * r[:, None]
    out[:, 2] = a[:, 2] + r * shortest_angular_distance(a[:, 2], b[:, 2])
    return out


class _Context:
    """What a control cycle hands every critic: robot pose and velocity, goal, transformed plan,
    the local cost map (uint8 [row, col]) with its frame, the footprint and the time."""

    __slots__ = ("pose", "vel", "goal", "plan", "cost", "frame", "footprint", "t", "cache")

    def __init__(self, pose, vel, goal, plan, cost, frame, footprint, t):
        self.pose, self.vel, self.goal, self.plan = pose, vel, goal, plan
        self.cost, self.frame, self.footprint, self.t = cost, frame, footprint, t
        self.cache: dict = {}     # what critics of the same sources share within the cycle


def pose_cells(ctx, batch) -> np.ndarray:
    """The batch's pose cells on the context's cost map, computed once per batch and shared."""
    poses, counts = batch[0], batch[1]
    hit = ctx.cache.get("pose_cells")
    if hit is not None and hit[0] is poses:
        return hit[1]
    f = ctx.frame
    cells = _pose_cells(poses, counts, f.origin_x, f.origin_y, f.resolution, f.width, f.height)
    ctx.cache["pose_cells"] = (poses, cells)
    return cells


class _Critic:
    params_type = CriticParams

    def __init__(self, name: str, params: CriticParams, dwb) -> None:
        self.name, self.params = name, params
        self.reset()

    def reset(self) -> None:
        """The plan changed (DWBLocalPlanner::newPathReceived)."""

    def prepare(self, ctx: _Context) -> bool:
        return True

    def scale_for(self, ctx: _Context) -> float:
        return self.params.scale

    def score(self, ctx: _Context, batch) -> tuple[np.ndarray, np.ndarray]:
        raise NotImplementedError

    def debrief(self, cmd, ctx: _Context) -> None:
        """The command chosen this cycle (zero when none was legal)."""


class BaseObstacle(_Critic):
    params_type = BaseObstacleParams

    def score(self, ctx, batch):
        counts = batch[1]
        out, bad = np.zeros(counts.size), np.zeros(counts.size, np.int64)
        _base_obstacle(pose_cells(ctx, batch), counts, np.ascontiguousarray(ctx.cost), self.params.sum_scores,
                       out, bad)
        return out, bad


class ObstacleFootprint(BaseObstacle):
    def prepare(self, ctx):
        return ctx.footprint is not None and len(ctx.footprint) > 0

    def score(self, ctx, batch):
        poses, counts = batch[0], batch[1]
        out, bad = np.zeros(counts.size), np.zeros(counts.size, np.int64)
        if ctx.footprint is None or len(ctx.footprint) == 0:   # Nav2 scores a point robot then: BaseObstacle's cell
            return super().score(ctx, batch)
        f = ctx.frame
        _footprint(poses, counts, ctx.cost, f.origin_x, f.origin_y, f.resolution,
                   np.ascontiguousarray(ctx.footprint, dtype=np.float64), self.params.sum_scores, out, bad)
        return out, bad


class _MapGrid(_Critic):
    params_type = MapGridParams
    stop_on_failure = True
    forward = 0.0

    def reset(self):
        self.values: np.ndarray | None = None

    def scale_for(self, ctx):
        return ctx.frame.resolution * 0.5 * self.params.scale

    def _fill(self, ctx, cells, key=None) -> None:
        """The grid propagated from ``cells``; ``key`` shares it with critics of the same sources this cycle."""
        if key is not None and key in ctx.cache:
            self.values = ctx.cache[key]
            return
        f = ctx.frame
        self.values = manhattan_distance_grid((f.height, f.width), cells) if len(cells) else \
            np.full((f.height, f.width), f.height * f.width + 1.0)
        if key is not None:
            ctx.cache[key] = self.values

    def _plan_cells(self, ctx, plan) -> np.ndarray:
        """Map cells (x, y) of the plan at the cost map's resolution, from its first point on the
        map and known to the first after it that is not."""
        f = ctx.frame
        return _source_cells(adjust_plan_resolution(plan, f.resolution), ctx.cost, f.origin_x, f.origin_y,
                             f.resolution)

    def score(self, ctx, batch):
        poses, counts = batch[0], batch[1]
        out, bad = np.zeros(counts.size), np.zeros(counts.size, np.int64)
        f, p = ctx.frame, self.params
        values = self.values if self.values is not None else np.full((f.height, f.width), f.height * f.width + 1.0)
        agg = _AGGREGATION[p.aggregation_type]
        last_only = agg == 0 and not self.stop_on_failure
        cells = pose_cells(ctx, batch) if self.forward == 0.0 else np.empty((0, 0), np.int64)
        _map_grid(poses, counts, cells, values, f.origin_x, f.origin_y, f.resolution, self.forward, agg,
                  last_only, self.stop_on_failure, float(f.height * f.width), out, bad)
        return out, bad


class PathDist(_MapGrid):
    """Distance from the trajectory to the (transformed) plan's cells."""

    def prepare(self, ctx):
        if "plan_cells" not in ctx.cache:
            ctx.cache["plan_cells"] = self._plan_cells(ctx, ctx.plan)
        cells = ctx.cache["plan_cells"]
        self._fill(ctx, cells, key="plan_grid")
        return len(cells) > 0


class GoalDist(_MapGrid):
    """Distance from the trajectory to the last plan cell on the local cost map."""

    def prepare(self, ctx):
        if "plan_cells" not in ctx.cache:
            ctx.cache["plan_cells"] = self._plan_cells(ctx, ctx.plan)
        cells = ctx.cache["plan_cells"][-1:]
        self._fill(ctx, cells, key="goal_grid")
        return len(cells) > 0


class PathAlign(PathDist):
    """PathDist scored at a point ``forward_point_distance`` ahead of each pose; off within
    that distance of the goal (scale 0)."""

    params_type = AlignParams
    stop_on_failure = False

    def reset(self):
        super().reset()
        self.zero_scale = False

    @property
    def forward(self):
        return self.params.forward_point_distance

    def prepare(self, ctx):
        d = self.params.forward_point_distance
        self.zero_scale = (ctx.pose[0] - ctx.goal[0]) ** 2 + (ctx.pose[1] - ctx.goal[1]) ** 2 <= d * d
        return True if self.zero_scale else super().prepare(ctx)

    def scale_for(self, ctx):
        return 0.0 if self.zero_scale else super().scale_for(ctx)


class GoalAlign(GoalDist):
    """GoalDist from a goal moved ``forward_point_distance`` along the robot-to-goal bearing,
    scored ahead of each pose."""

    params_type = AlignParams
    stop_on_failure = False

    @property
    def forward(self):
        return self.params.forward_point_distance

    def prepare(self, ctx):
        a = math.atan2(ctx.goal[1] - ctx.pose[1], ctx.goal[0] - ctx.pose[0])
        plan = np.array(ctx.plan, dtype=np.float64, copy=True)
        plan[-1, 0] += self.params.forward_point_distance * math.cos(a)
        plan[-1, 1] += self.params.forward_point_distance * math.sin(a)
        cells = self._plan_cells(ctx, plan)[-1:]
        self._fill(ctx, cells)
        return len(cells) > 0


class RotateToGoal(_Critic):
    """Within ``xy_goal_tolerance`` of the goal: first slow down (a trajectory not slower than the robot is
    illegal; score speed^2 * slowing_factor + yaw error), then, once slower than
    ``trans_stopped_velocity``, rotate in place (any translation illegal; score the yaw error
    at the trajectory's end or at ``lookahead_time``). Both phases latch until the plan changes."""

    params_type = RotateToGoalParams

    def __init__(self, name, params, dwb):
        self.xy_tol_sq = dwb.xy_goal_tolerance ** 2
        self.stopped_sq = dwb.trans_stopped_velocity ** 2
        super().__init__(name, params, dwb)

    def reset(self):
        self.in_window = self.rotating = False
        self.speed_sq = 0.0
        self.goal_yaw = 0.0

    def prepare(self, ctx):
        d2 = (ctx.pose[0] - ctx.goal[0]) ** 2 + (ctx.pose[1] - ctx.goal[1]) ** 2
        self.in_window = self.in_window or d2 <= self.xy_tol_sq
        self.speed_sq = ctx.vel[0] ** 2 + ctx.vel[1] ** 2
        self.rotating = self.rotating or (self.in_window and self.speed_sq <= self.stopped_sq)
        self.goal_yaw = float(ctx.goal[2])
        return True

    def _end_yaw(self, batch):
        poses, counts, _, dts = batch[:4]
        lt = self.params.lookahead_time
        if lt < 0.0:
            return poses[np.arange(counts.size), counts - 1, 2]
        # the repeated last point has no time of its own
        timed = np.where(counts >= 2, counts - 1, counts) if batch[4] else counts
        return project_pose(poses, timed, dts, lt)[:, 2]

    def score(self, ctx, batch):
        twists = batch[2]
        k = twists.shape[0]
        out, bad = np.zeros(k), np.zeros(k, np.int64)
        if not self.in_window:
            return out, bad
        rot = np.abs(shortest_angular_distance(self._end_yaw(batch), self.goal_yaw))
        speed_sq = twists[:, 0] ** 2 + twists[:, 1] ** 2
        if not self.rotating:
            bad[speed_sq >= self.speed_sq] = _NOT_SLOWING
            return speed_sq * self.params.slowing_factor + rot, bad
        bad[(np.abs(twists[:, 0]) > 0) | (np.abs(twists[:, 1]) > 0)] = _NOT_ROTATING
        return rot, bad


class _Trend:
    """OscillationCritic::CommandTrend: which sign a velocity component may not take again."""

    __slots__ = ("sign", "positive_only", "negative_only")

    def __init__(self):
        self.reset()

    def reset(self):
        self.sign, self.positive_only, self.negative_only = 0, False, False

    def update(self, v: float) -> bool:
        flag = False
        if v < 0.0:
            if self.sign > 0:
                self.negative_only = flag = True
            self.sign = -1
        elif v > 0.0:
            if self.sign < 0:
                self.positive_only = flag = True
            self.sign = 1
        return flag

    def oscillating(self, v: np.ndarray) -> np.ndarray:
        return (self.positive_only & (v < 0.0)) | (self.negative_only & (v > 0.0))

    def flipped(self) -> bool:
        return self.positive_only or self.negative_only


class Oscillation(_Critic):
    """A command whose x, y or theta sign flips back after a flip is illegal, until the robot
    has moved ``oscillation_reset_dist`` / turned ``oscillation_reset_angle`` (or waited
    ``oscillation_reset_time``) since the flip."""

    params_type = OscillationParams

    def __init__(self, name, params, dwb):
        self.trends = (_Trend(), _Trend(), _Trend())
        self.prev_pose = (0.0, 0.0, 0.0)
        self.prev_time = 0.0
        self.pose = (0.0, 0.0, 0.0)
        super().__init__(name, params, dwb)

    def reset(self):
        for tr in self.trends:
            tr.reset()

    def prepare(self, ctx):
        self.pose = tuple(float(v) for v in ctx.pose[:3])
        return True

    def score(self, ctx, batch):
        tw = batch[2]
        bad = np.zeros(tw.shape[0], np.int64)
        for axis, trend in enumerate(self.trends):
            if trend.flipped():
                bad[trend.oscillating(tw[:, axis])] = _OSCILLATING
        return np.zeros(tw.shape[0]), bad

    def debrief(self, cmd, ctx):
        p = self.params
        x_tr, y_tr, th_tr = self.trends
        flag = x_tr.update(cmd[0])
        if p.x_only_threshold < 0.0 or abs(cmd[0]) <= p.x_only_threshold:
            flag |= y_tr.update(cmd[1])
            flag |= th_tr.update(cmd[2])
        if flag:
            self.prev_pose, self.prev_time = self.pose, ctx.t
        if any(tr.flipped() for tr in self.trends) and self._reset_available(ctx.t):
            self.reset()

    def _reset_available(self, t: float) -> bool:
        p = self.params
        dx, dy = self.pose[0] - self.prev_pose[0], self.pose[1] - self.prev_pose[1]
        if p.oscillation_reset_dist >= 0.0 and dx * dx + dy * dy > p.oscillation_reset_dist ** 2:
            return True
        if p.oscillation_reset_angle >= 0.0 and \
                abs(float(shortest_angular_distance(self.pose[2], self.prev_pose[2]))) > p.oscillation_reset_angle:
            return True
        return p.oscillation_reset_time >= 0.0 and t - self.prev_time > p.oscillation_reset_time


class PreferForward(_Critic):
    """``penalty`` for reversing or for creeping (x < strafe_x) without turning (|theta| < strafe_theta);
    otherwise |theta| * theta_scale."""

    params_type = PreferForwardParams

    def score(self, ctx, batch):
        tw = batch[2]
        p = self.params
        pen = (tw[:, 0] < 0.0) | ((tw[:, 0] < p.strafe_x) & (np.abs(tw[:, 2]) < p.strafe_theta))
        return np.where(pen, p.penalty, np.abs(tw[:, 2]) * p.theta_scale), np.zeros(tw.shape[0], np.int64)


class Twirling(_Critic):
    """|theta| of the command: a cost for spinning."""

    def score(self, ctx, batch):
        tw = batch[2]
        return np.abs(tw[:, 2]), np.zeros(tw.shape[0], np.int64)


#: class name (without "Critic") -> critic class; the ones of dwb_critics this port has
CRITIC_TYPES: Mapping[str, type] = {
    "BaseObstacle": BaseObstacle, "ObstacleFootprint": ObstacleFootprint, "PathDist": PathDist,
    "GoalDist": GoalDist, "PathAlign": PathAlign, "GoalAlign": GoalAlign, "RotateToGoal": RotateToGoal,
    "Oscillation": Oscillation, "PreferForward": PreferForward, "Twirling": Twirling,
}


def make_critic(name: str, class_name: str, params: CriticParams, dwb) -> _Critic:
    """A critic named ``name`` of ``class_name`` (a key of CRITIC_TYPES) with the planner's params ``dwb``."""
    return CRITIC_TYPES[class_name](name, params, dwb)
