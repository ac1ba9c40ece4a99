"""The navigator: what Nav2's default behaviour tree (navigate_to_pose_w_replanning_and_recovery)
does with a planner, a controller and the cost maps.

Perception mode (the default):

- ComputePathToPose under a RateController at ``replan_frequency`` (1 Hz) on the latest
  global cost map; a planning failure clears the global cost map and retries once
  (RecoveryNode(1) with ClearGlobalCostmap). With ``replan_on_change_only`` (the default;
  not in Nav2) a tick is skipped when no cell under the rest of the plan got costlier since
  it was planned: from a point on the plan, the same cost map gives the same path again, one
  cheaper only under the plan keeps it the best, and planning a building-sized map every
  second would cost more than the physics;
- FollowPath with RPP's collision detection: the command is projected ahead for up to
  ``max_allowed_time_to_collision_up_to_carrot`` (and no farther than the carrot) on the
  local cost map, a turn in place by RPP's angular step with the footprint polygon's
  edges checked (its corners sweep past the radius the cost map inflates by); a
  collision ahead holds the robot, and after the controller server's
  ``failure_tolerance`` FollowPath fails; so does the progress checker. A FollowPath
  failure clears the local cost map and retries once (RecoveryNode(1) with
  ClearLocalCostmap);
- when the pipeline fails, the recovery round robin runs its next behaviour: clear
  both cost maps, Spin ``spin_dist`` (1.57 rad), Wait ``wait_duration`` (5 s), BackUp
  ``backup_dist`` (0.30 m) at ``backup_speed`` (0.05 m/s); a behaviour whose collision
  check fails gives way to the next. After ``number_of_retries`` (6) recoveries the next
  failure aborts the run: ``no_plan`` if the planner failed since the last recovery,
  ``stuck`` otherwise.

Ground-truth mode (``perception: false``) is the planner-only loop: one plan on the
static map, a replan when the robot strays ``replan_distance`` from it, and the
progress checker ends the run as ``stuck``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any, Callable, Mapping

import numpy as np
from .kernels import njit

from .checkers import ProgressChecker, angle_diff
from .costmap import FREE_SPACE, INSCRIBED, LETHAL, NO_INFORMATION, Costmap
from .errors import ConfigError, InvalidPoseError, NoPathError

RECOVERIES = ("clear_costmaps", "spin", "wait", "backup")


@dataclass(frozen=True)
class NavigatorParams:
    """bt_navigator / behavior_server / controller_server settings (Nav2 names and defaults)."""

    perception: bool = True
    replan_frequency: float = 1.0
    replan_on_change_only: bool = True
    number_of_retries: int = 6
    use_collision_detection: bool = True
    max_allowed_time_to_collision_up_to_carrot: float = 1.0
    failure_tolerance: float = 0.3
    spin_dist: float = 1.57
    max_rotational_vel: float = 1.0
    min_rotational_vel: float = 0.4
    wait_duration: float = 5.0
    backup_dist: float = 0.30
    backup_speed: float = 0.05
    time_allowance: float = 10.0

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if f.type in ("bool", bool):
                if not isinstance(v, bool):
                    raise ConfigError(f"{f.name} must be true or false, got {v!r}")
            elif f.name == "number_of_retries":
                if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                    raise ConfigError(f"number_of_retries must be an integer >= 0, got {v!r}")
            elif isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0 or (
                    v == 0 and f.name not in ("failure_tolerance", "wait_duration")):
                raise ConfigError(f"{f.name} must be a number > 0, got {v!r}")
        if self.min_rotational_vel > self.max_rotational_vel:
            raise ConfigError("min_rotational_vel must not exceed max_rotational_vel")

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any], *, source: str = "parameters") -> "NavigatorParams":
        from .layers import params_from_mapping

        return params_from_mapping(cls, values, source=source)


def collision_ahead(local, pose, v: float, w: float, horizon_m: float, max_time: float,
                    footprint: np.ndarray | None = None) -> bool:
    """RPP's isCollisionImminent on the local cost map: step the command (v, w) forward in
    cell-sized steps for up to ``max_time`` seconds and ``horizon_m`` metres; a pose whose
    cell is INSCRIBED or LETHAL (unknown and outside the window count as free) collides.
    A turn in place (|v| < 0.01, |w| > 0.01) is stepped by the angle that moves the
    ``footprint``'s farthest point by half a cell, and collides where an edge of the
    footprint polygon (base frame, (n, 2)) crosses a LETHAL cell: the centre cell never
    changes while turning, the corners do."""
    f = local.frame
    if abs(v) < 0.01:
        if abs(w) <= 0.01 or footprint is None:
            return False
        return _turn_collides(local.cost, f.origin_x, f.origin_y, f.resolution, footprint, float(pose[0]),
                              float(pose[1]), float(pose[2]), float(w), float(max_time))
    return _collision_ahead(local.cost, f.origin_x, f.origin_y, f.resolution, float(pose[0]), float(pose[1]),
                            float(pose[2]), float(v), float(w), float(horizon_m), float(max_time))


@njit(cache=True)
def _edges_on_lethal(cost, ox, oy, res, poly, x, y, th):
    """Whether an edge of ``poly`` placed at (x, y, th) crosses a LETHAL cell (Bresenham between
    the vertices' cells, as costmap_2d's footprint cost walks them; cells off the grid are free)."""
    h, wd = cost.shape
    n = poly.shape[0]
    c, s = math.cos(th), math.sin(th)
    for k in range(n):
        ax, ay = poly[k, 0], poly[k, 1]
        bx, by = poly[(k + 1) % n, 0], poly[(k + 1) % n, 1]
        c0 = int(math.floor((x + c * ax - s * ay - ox) / res))
        r0 = int(math.floor((y + s * ax + c * ay - oy) / res))
        c1 = int(math.floor((x + c * bx - s * by - ox) / res))
        r1 = int(math.floor((y + s * bx + c * by - oy) / res))
        dc, dr = abs(c1 - c0), abs(r1 - r0)
        sc = 1 if c1 >= c0 else -1
        sr = 1 if r1 >= r0 else -1
        err = dc - dr
        while True:
            if 0 <= r0 < h and 0 <= c0 < wd and cost[r0, c0] == LETHAL:
                return True
            if c0 == c1 and r0 == r1:
                break
            e2 = 2 * err
            if e2 > -dr:
                err -= dr
                c0 += sc
            if e2 < dc:
                err += dc
                r0 += sr
    return False


@njit(cache=True)
def _turn_collides(cost, ox, oy, res, poly, x, y, th, w, max_time):
    r_max = 0.0
    for k in range(poly.shape[0]):
        r_max = max(r_max, math.hypot(poly[k, 0], poly[k, 1]))
    dt = 2.0 * math.sin(0.5 * res / r_max) / abs(w)
    i = 1
    while i * dt < max_time:
        i += 1
        th += dt * w
        if _edges_on_lethal(cost, ox, oy, res, poly, x, y, th):
            return True
    return False


@njit(cache=True)
def _collision_ahead(cost, ox, oy, res, x, y, th, v, w, horizon_m, max_time):
    h, wd = cost.shape
    dt = res / abs(v)
    t = 0.0
    while True:
        t += dt
        if t > max_time or abs(v) * t > horizon_m + 1e-9:
            return False
        x += v * math.cos(th) * dt
        y += v * math.sin(th) * dt
        th += w * dt
        c = int(math.floor((x - ox) / res))
        r = int(math.floor((y - oy) / res))
        if 0 <= r < h and 0 <= c < wd and INSCRIBED <= cost[r, c] < NO_INFORMATION:
            return True


class _Behavior:
    """A recovery behaviour run at the control rate until done (Nav2's behavior_server)."""

    kind = ""

    def __init__(self, nav: "Navigator", t: float, pose):
        self.nav, self.t0, self.pose0 = nav, t, pose

    def feasible(self) -> bool:
        return True

    def step(self, t: float, pose) -> tuple[tuple[float, float], bool]:
        """(command, finished)."""
        raise NotImplementedError


class _ClearCostmaps(_Behavior):
    kind = "clear_costmaps"

    def step(self, t, pose):
        self.nav.clear_costmaps()
        return (0.0, 0.0), True


class _Spin(_Behavior):
    kind = "spin"

    def feasible(self):
        """Refuse to spin where a lethal cell lies within the robot's reach (its corners would hit)."""
        local, (x, y) = self.nav.local, self.pose0[:2]
        if local is None:
            return True
        f = local.frame
        rows, cols = np.nonzero(local.obstacles.grid >= 254)
        if rows.size == 0:
            return True
        cx, cy = f.cell_to_world(rows, cols)
        half = 0.5 * f.resolution * math.sqrt(2.0)
        return bool(np.min(np.hypot(cx - x, cy - y)) - half > self.nav.reach_m)

    def __init__(self, nav, t, pose):
        super().__init__(nav, t, pose)
        self._turned, self._last = 0.0, pose[2]

    def step(self, t, pose):
        p = self.nav.params
        self._turned += abs(angle_diff(pose[2], self._last))
        self._last = pose[2]
        left = p.spin_dist - self._turned
        if left <= 0.01 or t - self.t0 > p.time_allowance:
            return (0.0, 0.0), True
        return (0.0, min(max(2.0 * left, p.min_rotational_vel), p.max_rotational_vel)), False


class _Wait(_Behavior):
    kind = "wait"

    def step(self, t, pose):
        return (0.0, 0.0), t - self.t0 >= self.nav.params.wait_duration - 1e-9


class _BackUp(_Behavior):
    kind = "backup"

    def feasible(self):
        local = self.nav.local
        if local is None:
            return True
        x, y, th = self.pose0
        d, step = 0.0, local.frame.resolution
        while d < self.nav.params.backup_dist + self.nav.reach_m:
            d += step
            if local.in_collision(x - d * math.cos(th), y - d * math.sin(th)):
                return False
        return True

    def step(self, t, pose):
        p = self.nav.params
        moved = math.hypot(pose[0] - self.pose0[0], pose[1] - self.pose0[1])
        if moved >= p.backup_dist or t - self.t0 > p.time_allowance:
            return (0.0, 0.0), True
        return (-p.backup_speed, 0.0), False


_BEHAVIORS = {"clear_costmaps": _ClearCostmaps, "spin": _Spin, "wait": _Wait, "backup": _BackUp}


class Navigator:
    """Turns poses into commands with a planner and a controller; reports replans, recoveries
    and the status that ends a run (``no_plan`` or ``stuck``), through ``on_event(t, kind, text)``."""

    def __init__(self, *, planner, controller, goal, params: NavigatorParams, global_costmap, local=None,
                 static_costmap=None, progress: ProgressChecker, replan_distance: float, max_replans: int,
                 reach_m: float, on_event: Callable[[float, str, str], None], footprint=None):
        """``footprint``: the robot's polygon (base frame, (n, 2)) for the collision check of
        turns in place; None checks forward motion only."""
        self.planner, self.controller, self.goal = planner, controller, goal
        self.footprint = None if footprint is None else np.asarray(footprint, dtype=np.float64)
        self.params = params
        self.global_cm = global_costmap   # GlobalCostmap (perception) or None
        self.static_costmap = static_costmap
        self.local = local
        bind = getattr(controller, "bind_local_costmap", None)
        if bind is not None and local is not None:   # MPPI's critics read the local cost map
            bind(local)
        self.progress = progress
        self.replan_distance, self.max_replans = replan_distance, max_replans
        self.reach_m = reach_m
        self.on_event = on_event
        self.poses = np.zeros((0, 3))
        self.plan = None
        self.replans = 0
        self.replans_skipped = 0
        self._restarted = False
        self.recoveries: list[str] = []
        self.cross_track: list[float] = []
        self._next_plan = math.inf
        self._behavior: _Behavior | None = None
        self._round_robin = 0
        self._blocked_since: float | None = None
        self._follow_retried = False
        self._planner_failed = False
        self.status: str | None = None
        self.message = ""

    # ------------------------------------------------------------ planning
    @property
    def costmap(self):
        return self.global_cm.costmap if self.global_cm is not None else self.static_costmap

    def _set_plan(self, plan) -> None:
        self.plan = plan
        self.poses = np.asarray(plan.poses, dtype=np.float64)
        self.controller.reset(self.poses, self.costmap)
        f = self.costmap.frame
        self._plan_cells = (np.clip(np.floor((self.poses[:, 1] - f.origin_y) / f.resolution).astype(np.int64), 0,
                                    f.height - 1),
                            np.clip(np.floor((self.poses[:, 0] - f.origin_x) / f.resolution).astype(np.int64), 0,
                                    f.width - 1))
        self._plan_costs = self.costmap.cost[self._plan_cells]
        self._planned_on = self.costmap

    def _plan_still_valid(self, pose) -> bool:
        """No cell under the rest of the plan got costlier since it was planned. Cells that got
        cheaper lower the plan's cost by at least as much as any other path's (they all lie on
        it), so it stays the best one; an unknown cell counts as the dearest passable cost
        (``lethal_cost - 1``), and one observed LETHAL or INSCRIBED got costlier."""
        if self.costmap is self._planned_on:
            return True
        i = int(np.argmin(np.hypot(self.poses[:, 0] - pose[0], self.poses[:, 1] - pose[1])))
        rows, cols = self._plan_cells
        new, old = self.costmap.cost[rows[i:], cols[i:]], self._plan_costs[i:]
        return not bool(np.any((new > old) | ((old == NO_INFORMATION) & (new >= INSCRIBED) & (new != old))))

    def start(self, t: float, pose):
        """The first plan (NoPathError propagates: the run is ``no_plan``)."""
        plan = self.planner.plan(self.costmap, start=pose, goal=self.goal)
        self._set_plan(plan)
        self._next_plan = t + 1.0 / self.params.replan_frequency
        return plan

    def _robot_cell_cleared(self, pose):
        """The cost map with the robot's own cell made free, as navfn_ros and global_planner do
        (clearRobotCell) before they plan: scan marks may have reached into it."""
        cm = self.costmap
        r, c = cm.frame.world_to_cell(pose[0], pose[1])
        if not cm.frame.contains(r, c) or cm.cost[r, c] < INSCRIBED or cm.cost[r, c] == NO_INFORMATION:
            return cm
        cost = cm.cost.copy()
        cost[r, c] = FREE_SPACE
        return Costmap(cost, cm.frame, cm.params)

    def _compute_path(self, t: float, pose) -> bool:
        """ComputePathToPose, with ClearGlobalCostmap and one retry on failure."""
        for attempt in range(2):
            try:
                plan = self.planner.plan(self._robot_cell_cleared(pose), start=pose, goal=self.goal)
            except (NoPathError, InvalidPoseError) as exc:
                self._planner_failed = True
                if attempt == 0:
                    self.on_event(t, "planner_failed", f"planning failed ({exc}); clearing the global cost map")
                    self.global_cm.clear()
                    continue
                self.message = str(exc)
                return False
            self.replans += 1
            self._set_plan(plan)
            self.on_event(t, "replan", f"replan {self.replans}: {len(self.poses)} poses, {plan.path_length_m:.2f} m")
            return True
        return False

    def clear_costmaps(self) -> None:
        if self.global_cm is not None:
            self.global_cm.clear()
        if self.local is not None:
            self.local.clear()

    # ------------------------------------------------------------ ticking
    def command(self, t: float, pose, meas, dist_to_goal: float) -> tuple[float, float]:
        """The command for this control tick; sets ``status`` when the run must end."""
        if not self.params.perception:
            return self._ground_truth(t, pose, meas, dist_to_goal)
        if self._behavior is not None:
            cmd, done = self._behavior.step(t, pose)
            if not done:
                return cmd
            self.on_event(t, "recovery_done", f"{self._behavior.kind} finished")
            self._behavior = None
            self._restart(t, pose)
        if t >= self._next_plan - 1e-9:
            self._next_plan = t + 1.0 / self.params.replan_frequency
            if self.params.replan_on_change_only and self._plan_still_valid(pose) and not self._restarted:
                self.replans_skipped += 1
            elif not self._compute_path(t, pose):
                return self._fail(t, pose, "planning")
            self._restarted = False
        cmd = self.controller.command(pose, meas, t)
        self.cross_track.append(float(self.controller.cross_track_error))
        failure = getattr(self.controller, "failure", None)
        if failure:                                  # no valid control (MPPI): FollowPath failed
            return self._follow_failed(t, pose, failure)
        p = self.params
        turning = abs(cmd[0]) < 0.01 and abs(cmd[1]) > 0.01 and self.footprint is not None
        if p.use_collision_detection and self.local is not None and (cmd[0] > 0.0 or turning):
            carrot = getattr(self.controller, "carrot", None)
            horizon = math.hypot(carrot[0] - pose[0], carrot[1] - pose[1]) if carrot is not None else math.inf
            if collision_ahead(self.local, pose, cmd[0], cmd[1], horizon, p.max_allowed_time_to_collision_up_to_carrot,
                               self.footprint):
                if self._blocked_since is None:
                    self._blocked_since = t
                    self.on_event(t, "collision_ahead", "collision ahead on the local cost map: holding")
                if t - self._blocked_since > p.failure_tolerance:
                    self._blocked_since = None
                    return self._follow_failed(t, pose, "collision ahead")
                return (0.0, 0.0)
        self._blocked_since = None
        if self.progress.update(t, pose, dist_to_goal):
            return self._follow_failed(t, pose, f"no progress: moved less than {self.progress.radius} m in "
                                                f"{self.progress.allowance} s")
        return cmd

    def _follow_failed(self, t, pose, why: str) -> tuple[float, float]:
        if not self._follow_retried:
            self._follow_retried = True
            self.on_event(t, "controller_failed", f"{why}; clearing the local cost map")
            if self.local is not None:
                self.local.clear()
            self.progress.reset(pose[:2], t)
            return (0.0, 0.0)
        self.message = why
        return self._fail(t, pose, "control")

    def _restart(self, t, pose) -> None:
        """The pipeline starts over after a recovery: plan now, retries of its parts reset."""
        self._next_plan = t
        self._restarted = True
        self._follow_retried = False
        self._blocked_since = None
        self._planner_failed = False
        self.progress.reset(pose[:2], t)

    def _fail(self, t, pose, what: str) -> tuple[float, float]:
        if len(self.recoveries) >= self.params.number_of_retries:
            self.status = "no_plan" if self._planner_failed else "stuck"
            self.on_event(t, "aborted", f"navigation aborted after {len(self.recoveries)} recoveries "
                                        f"({what} failed): {self.message}")
            return (0.0, 0.0)
        for _ in range(len(RECOVERIES)):
            kind = RECOVERIES[self._round_robin % len(RECOVERIES)]
            self._round_robin += 1
            b = _BEHAVIORS[kind](self, t, pose)
            if b.feasible():
                break
            self.on_event(t, "recovery_refused", f"{kind} refused: collision risk")
        self.recoveries.append(kind)
        self._behavior = b
        self.on_event(t, "recovery", f"recovery {len(self.recoveries)}: {kind} ({what} failed)")
        cmd, done = b.step(t, pose)
        if done:
            self._behavior = None
            self.on_event(t, "recovery_done", f"{kind} finished")
            self._restart(t, pose)
        return cmd

    def _ground_truth(self, t, pose, meas, dist_to_goal) -> tuple[float, float]:
        cmd = self.controller.command(pose, meas, t)
        err = float(self.controller.cross_track_error)
        self.cross_track.append(err)
        if err > self.replan_distance and self.replans < self.max_replans:
            self.replans += 1
            try:
                plan = self.planner.plan(self.costmap, start=pose, goal=self.goal)
            except (NoPathError, InvalidPoseError) as exc:
                self.on_event(t, "replan_failed", f"replan {self.replans} failed: {exc}")
            else:
                self._set_plan(plan)
                cmd = self.controller.command(pose, meas, t)
                self.on_event(t, "replan", f"replan {self.replans}: {err:.2f} m off the plan")
        if self.progress.update(t, pose, dist_to_goal):
            self.status = "stuck"
            self.message = (f"moved less than {self.progress.radius} m in {self.progress.allowance} s at "
                            f"({pose[0]:.2f}, {pose[1]:.2f})")
        return cmd
