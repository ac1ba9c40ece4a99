"""Path follower: Nav2's Regulated Pure Pursuit (RPP) for a differential-drive robot.

A controller is anything with ``reset(plan_poses, costmap=None)`` and
``command(pose, velocity, t) -> (v, w)``; controllers are registered by name in
``CONTROLLERS`` and built with ``make_controller(name, **params)``.

Semantics follow nav2_regulated_pure_pursuit_controller:

* progress is tracked along the plan: each cycle the robot is projected onto the
  polyline inside a window that starts at the previous projection and reaches
  ``max_robot_pose_search_dist`` metres of path ahead, so the tracked point never
  moves back (hairpins, self-crossing paths);
* the carrot is the point on the path at Euclidean distance ``L`` (the lookahead)
  from the robot, interpolated on the first segment that leaves the lookahead
  circle (circle-segment intersection); the path end when the rest of the path is
  shorter than ``L``;
* curvature ``k = 2 y / d^2`` with the carrot at (x, y), d^2 = x^2 + y^2, in the
  robot frame;
* rotate in place when the carrot's bearing exceeds ``rotate_to_heading_min_angle``;
  once within the goal checker's ``xy_goal_tolerance`` of the path end, rotate to the goal yaw (the
  yaw of the last plan pose) and stop. With ``approach_goal_within_tolerance``
  (not in Nav2) the robot first keeps closing on the goal point while it lies ahead,
  so it stops near the goal rather than on the tolerance circle; the final rotation
  settles within a quarter of ``yaw_goal_tolerance`` (or within the tolerance after
  a second at rest), leaving margin for an external goal checker;
* linear speed regulated by curvature (``v *= r / r_min`` when the turning radius
  r < ``regulated_linear_scaling_min_radius``), by cost (the distance to the
  nearest obstacle recovered from the cost under the robot by inverting the
  costmap_2d inflation formula, ``v *= gain * d / cost_scaling_dist`` when d <
  ``cost_scaling_dist``), floored at ``regulated_linear_scaling_min_speed``, then by
  the approach to the goal (``v *= dist_to_end / approach_velocity_scaling_dist``,
  not below ``min_approach_linear_velocity``).

Beyond Nav2's RPP (which leaves limits to the velocity smoother), the command is
made feasible here: linear and angular accelerations are limited with the control
period taken from successive ``t`` values, ``|w| <= max_angular_vel``, and while
tracking, ``v`` is lowered rather than ``w`` clipped so that ``w = v k`` keeps the
path's curvature whenever the limits allow it. Acceleration limits are applied
open-loop (from the previous command, as Nav2's velocity smoother does by
default); the first command after ``reset`` starts from the measured velocity.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from types import MappingProxyType
from typing import Any, Mapping, Protocol

import numpy as np
from ..kernels import njit

from ..map.costmap import FREE_SPACE, NO_INFORMATION
from ..param_reader import read_dataclass
from ..errors import ConfigError, InvalidPoseError
from .goal_checkers import DEFAULT_GOAL_CHECKER, SimpleGoalChecker
from .rpp_functions import approach_scaling, approach_velocity_constraint, calculate_curvature, cost_constraint, curvature_constraint, lookahead_distance, rotate_to_heading, should_rotate_to_path

__all__ = [
    "CONTROLLERS",
    "Controller",
    "RegulatedPurePursuit",
    "RegulatedPurePursuitParams",
    "make_controller",
    "twist_from_wheel_speeds",
    "wheel_speeds",
]


class Controller(Protocol):
    """What the closed loop needs from a path follower."""

    def reset(self, plan_poses: np.ndarray, costmap: Any = None) -> None: ...

    def command(self, pose, velocity, t: float) -> tuple[float, float]: ...


#: The final rotation ends when the yaw error is within this fraction of
#: yaw_goal_tolerance and the robot has stopped, leaving margin for the goal checker.
_FINAL_YAW_SETTLE = 0.25


def _angle_diff(a: float, b: float) -> float:
    """Shortest signed angle a - b in (-pi, pi]."""
    d = math.fmod(a - b, 2.0 * math.pi)
    if d > math.pi:
        d -= 2.0 * math.pi
    elif d <= -math.pi:
        d += 2.0 * math.pi
    return d


def _clamp(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else hi if x > hi else x


# --------------------------------------------------------------------------- params

_BOOL_FIELDS = frozenset({
    "use_velocity_scaled_lookahead_dist", "use_regulated_linear_velocity_scaling",
    "use_cost_regulated_linear_velocity_scaling", "use_rotate_to_heading",
    "interpolate_curvature_after_goal", "stateful", "approach_goal_within_tolerance",
})
# field -> (lower bound, lower bound inclusive?, upper bound or None)
_RANGES: Mapping[str, tuple[float, bool, float | None]] = MappingProxyType({
    "desired_linear_vel": (0.0, False, None),
    "lookahead_dist": (0.0, False, None),
    "min_lookahead_dist": (0.0, False, None),
    "max_lookahead_dist": (0.0, False, None),
    "lookahead_time": (0.0, False, None),
    "rotate_to_heading_angular_vel": (0.0, False, None),
    "max_angular_vel": (0.0, False, None),
    "regulated_linear_scaling_min_radius": (0.0, False, None),
    "regulated_linear_scaling_min_speed": (0.0, True, None),
    "cost_scaling_dist": (0.0, False, None),
    "cost_scaling_gain": (0.0, False, None),
    "inflation_cost_scaling_factor": (0.0, False, None),
    "approach_velocity_scaling_dist": (0.0, True, None),
    "min_approach_linear_velocity": (0.0, False, None),
    "rotate_to_heading_min_angle": (0.0, False, math.pi),
    "max_angular_accel": (0.0, False, None),
    "max_linear_accel": (0.0, False, None),
    "max_linear_decel": (0.0, False, None),
    "max_robot_pose_search_dist": (0.0, False, None),
    "controller_frequency": (0.0, False, None),
})


@dataclass(frozen=True)
class RegulatedPurePursuitParams:
    """Nav2 RPP parameters (nav2_params.yaml names), TurtleBot3 Burger defaults.

    Defaults differ from Nav2's where the Burger needs it: desired_linear_vel 0.22
    (TB3 maximum; Nav2 0.5), shorter lookahead (0.3 m, in [0.25, 0.6] when velocity
    scaled; Nav2 0.6 in [0.3, 0.9]) for a 0.2 m robot in narrow corridors (pure
    pursuit cuts corners by up to about a third of the lookahead), regulated_linear_scaling_min_radius
    0.5 (Nav2 0.9) and regulated_linear_scaling_min_speed 0.05 (Nav2 0.25, which is
    above the Burger's top speed and would disable the regulation).
    ``inflation_cost_scaling_factor`` None takes the costmap's ``cost_scaling_factor``
    (Nav2 asks users to keep the two equal). ``max_angular_vel`` and the linear
    acceleration limits are this project's additions (Nav2 keeps them in the
    velocity smoother); the goal tolerances are the goal checker's (the controller's
    ``goal_checker``), as in Nav2, and nowhere here;
    ``controller_frequency`` (the controller server's name) sets the period assumed
    for the first command after ``reset``. ``max_robot_pose_search_dist`` is the
    progress window (Nav2: the local costmap's half size). ``stateful`` latches the
    final rotation once the goal's xy tolerance is reached (Nav2 Jazzy's parameter).
    """

    desired_linear_vel: float = 0.22
    lookahead_dist: float = 0.3
    min_lookahead_dist: float = 0.25
    max_lookahead_dist: float = 0.6
    lookahead_time: float = 1.5
    use_velocity_scaled_lookahead_dist: bool = False
    rotate_to_heading_angular_vel: float = 1.8
    max_angular_vel: float = 2.84
    use_regulated_linear_velocity_scaling: bool = True
    regulated_linear_scaling_min_radius: float = 0.5
    regulated_linear_scaling_min_speed: float = 0.05
    use_cost_regulated_linear_velocity_scaling: bool = False
    cost_scaling_dist: float = 0.6
    cost_scaling_gain: float = 1.0
    inflation_cost_scaling_factor: float | None = None
    approach_velocity_scaling_dist: float = 0.6
    min_approach_linear_velocity: float = 0.05
    use_rotate_to_heading: bool = True
    rotate_to_heading_min_angle: float = 0.785
    max_angular_accel: float = 3.2
    max_linear_accel: float = 2.5
    max_linear_decel: float = 2.5
    max_robot_pose_search_dist: float = 1.0
    interpolate_curvature_after_goal: bool = False
    stateful: bool = True
    approach_goal_within_tolerance: bool = True
    controller_frequency: float = 20.0

    def __post_init__(self) -> None:
        for f in fields(self):
            name, value = f.name, getattr(self, f.name)
            if name in _BOOL_FIELDS:
                if not isinstance(value, (bool, np.bool_)):
                    raise ConfigError(f"{name} must be true or false, got {value!r}")
                object.__setattr__(self, name, bool(value))
                continue
            if name == "inflation_cost_scaling_factor" and value is None:
                continue
            if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
                raise ConfigError(f"{name} must be a number, got {value!r}")
            value = float(value)
            lo, lo_incl, hi = _RANGES[name]
            ok = math.isfinite(value) and (value >= lo if lo_incl else value > lo) and (hi is None or value <= hi)
            if not ok:
                bound = f"{'>=' if lo_incl else '>'} {lo:g}" + (f" and <= {hi:g}" if hi is not None else "")
                raise ConfigError(f"{name} must be a finite number {bound}, got {getattr(self, name)!r}")
            object.__setattr__(self, name, value)
        if self.max_lookahead_dist < self.min_lookahead_dist:
            raise ConfigError(f"max_lookahead_dist ({self.max_lookahead_dist:g}) must be >= "
                              f"min_lookahead_dist ({self.min_lookahead_dist:g})")
        if self.rotate_to_heading_angular_vel > self.max_angular_vel:
            raise ConfigError(f"rotate_to_heading_angular_vel ({self.rotate_to_heading_angular_vel:g}) must be <= "
                              f"max_angular_vel ({self.max_angular_vel:g})")

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any], *, source: str = "parameters",
                     strict: bool = False) -> "RegulatedPurePursuitParams":
        """Build from a dict (e.g. YAML). Keys of other components are ignored unless ``strict``."""
        names = {f.name for f in fields(cls)}
        unknown = sorted(k for k in values if k not in names)
        if strict and unknown:
            raise ConfigError(f"{source}: unknown controller parameter {unknown[0]!r} "
                              f"(known: {', '.join(sorted(names))})")
        return read_dataclass(cls, values, source=source)


# --------------------------------------------------------------------------- path geometry

@njit(cache=True)
def _project(xs, ys, s, x, y, seg0, u0, s_max):
    """Closest point on segments seg0.. of the polyline up to arc length s_max (numba: runs every cycle)."""
    best_i, best_u, best_d = seg0, u0, np.inf
    for i in range(seg0, xs.size - 1):
        if s[i] > s_max:
            break
        ax, ay = xs[i], ys[i]
        dx, dy = xs[i + 1] - ax, ys[i + 1] - ay
        l2 = dx * dx + dy * dy
        u = 0.0 if l2 <= 0.0 else ((x - ax) * dx + (y - ay) * dy) / l2
        lo = u0 if i == seg0 else 0.0
        hi = 1.0
        if l2 > 0.0 and s[i] + math.sqrt(l2) > s_max:  # window ends inside this segment
            hi = max(lo, (s_max - s[i]) / math.sqrt(l2))
        u = min(max(u, lo), hi)
        d = math.hypot(ax + u * dx - x, ay + u * dy - y)
        if d < best_d - 1e-12:
            best_i, best_u, best_d = i, u, d
    return best_i, best_u, best_d


class _Polyline:
    """Plan positions with cumulative arc length, as plain floats for fast scalar loops."""

    __slots__ = ("xs", "ys", "s", "n", "length", "end_dir", "_xa", "_ya", "_sa")

    def __init__(self, xy: np.ndarray, goal_yaw: float) -> None:
        self._xa = np.array(xy[:, 0], dtype=np.float64)
        self._ya = np.array(xy[:, 1], dtype=np.float64)
        self.xs = self._xa.tolist()
        self.ys = self._ya.tolist()
        self.n = len(self.xs)
        self._sa = np.zeros(self.n, dtype=np.float64)
        np.cumsum(np.hypot(np.diff(self._xa), np.diff(self._ya)), out=self._sa[1:])
        self.s = s = self._sa.tolist()
        self.length = s[-1]
        # Direction of the last non-degenerate segment (for extrapolation past the end).
        self.end_dir = (math.cos(goal_yaw), math.sin(goal_yaw))
        for i in range(self.n - 1, 0, -1):
            dx, dy = self.xs[i] - self.xs[i - 1], self.ys[i] - self.ys[i - 1]
            d = math.hypot(dx, dy)
            if d > 1e-9:
                self.end_dir = (dx / d, dy / d)
                break

    def point(self, seg: int, u: float) -> tuple[float, float]:
        if seg >= self.n - 1:
            return self.xs[-1], self.ys[-1]
        xs, ys = self.xs, self.ys
        return xs[seg] + u * (xs[seg + 1] - xs[seg]), ys[seg] + u * (ys[seg + 1] - ys[seg])

    def arc(self, seg: int, u: float) -> float:
        if seg >= self.n - 1:
            return self.length
        return self.s[seg] + u * (self.s[seg + 1] - self.s[seg])

    def project(self, x: float, y: float, seg0: int, u0: float, window: float) -> tuple[int, float, float]:
        """Closest point to (x, y) on the path from (seg0, u0) to ``window`` m of arc ahead.

        Returns (segment, parameter, distance); ties go to the earliest point.
        """
        if self.n == 1:
            return 0, 0.0, math.hypot(x - self.xs[0], y - self.ys[0])
        seg, u, d = _project(self._xa, self._ya, self._sa, x, y, seg0, u0, self.arc(seg0, u0) + window)
        return int(seg), float(u), float(d)

    def carrot(self, x: float, y: float, seg: int, u: float, lookahead: float) -> tuple[float, float, float, bool]:
        """First point after (seg, u) at distance ``lookahead`` from (x, y).

        Returns (cx, cy, arc length, is_path_end). Interpolates on the segment that
        crosses the lookahead circle; the projection point itself when the robot is
        already farther than ``lookahead`` from the path.
        """
        px, py = self.point(seg, u)
        if math.hypot(px - x, py - y) >= lookahead:
            return px, py, self.arc(seg, u), seg >= self.n - 1
        xs, ys = self.xs, self.ys
        l2 = lookahead * lookahead
        for j in range(seg + 1, self.n):
            bx, by = xs[j], ys[j]
            if (bx - x) ** 2 + (by - y) ** 2 >= l2:
                # |P + t (B - P) - c| = L, with |P - c| < L <= |B - c|: the larger root.
                dx, dy = bx - px, by - py
                fx, fy = px - x, py - y
                a = dx * dx + dy * dy
                b = 2.0 * (fx * dx + fy * dy)
                c = fx * fx + fy * fy - l2
                t = _clamp((-b + math.sqrt(max(0.0, b * b - 4.0 * a * c))) / (2.0 * a), 0.0, 1.0)
                s_prev = self.arc(seg, u) if j == seg + 1 else self.s[j - 1]
                return px + t * dx, py + t * dy, s_prev + t * (self.s[j] - s_prev), False
            px, py = bx, by
        return xs[-1], ys[-1], self.length, True


# --------------------------------------------------------------------------- controller

class RegulatedPurePursuit:
    """Nav2 Regulated Pure Pursuit with feasibility limits (see the module docstring).

    Logging attributes, updated by every ``command`` call: ``carrot`` (x, y) world
    point or None, ``carrot_arc_m``, ``lookahead`` (m), ``curvature`` (1/m),
    ``cross_track_error`` (m, robot to the tracked part of the path), ``progress_m``
    (arc length of the robot's projection, never decreasing), ``remaining_m``,
    ``path_length_m``, ``obstacle_distance_m`` (from the cost under the robot; None
    without cost regulation or on free / unknown cells), ``dt`` (s), ``mode``
    ("idle", "track", "rotate_to_path", "approach_goal", "rotate_to_goal", "done") and
    ``goal_reached`` (the controller's own finish, stricter than a goal checker with
    the same tolerances; an external goal checker calls ``notify_goal_reached``).
    """

    name = "regulated_pure_pursuit"
    params_type = RegulatedPurePursuitParams
    #: the controller server runs RPP's isCollisionImminent on its commands (``use_collision_detection``)
    collision_ahead_check = True

    def __init__(self, params: RegulatedPurePursuitParams | None = None, goal_checker=None) -> None:
        """``goal_checker``: the controller server's goal checker, whose tolerances the controller uses
        (None: a SimpleGoalChecker with the project's defaults, :data:`gpp_sim.nav.goal_checkers.DEFAULT_GOAL_CHECKER`)."""
        self.params = params if params is not None else RegulatedPurePursuitParams()
        if not isinstance(self.params, RegulatedPurePursuitParams):
            raise ConfigError(f"params must be RegulatedPurePursuitParams, got {type(self.params).__name__}")
        self.goal_checker = goal_checker if goal_checker is not None else SimpleGoalChecker(DEFAULT_GOAL_CHECKER)
        self._path: _Polyline | None = None
        self._costmap = None
        self._clear_state()

    # -- state --------------------------------------------------------------
    def _clear_state(self) -> None:
        self._seg, self._u = 0, 0.0
        self._t_prev: float | None = None
        self._cmd = (0.0, 0.0)
        self._at_goal_xy = False
        self._settle_cycles = 0
        self._done = False
        self.carrot: tuple[float, float] | None = None
        self.carrot_arc_m = 0.0
        self.lookahead = self.params.lookahead_dist
        self.curvature = 0.0
        self.cross_track_error = 0.0
        self.progress_m = 0.0
        self.remaining_m = 0.0 if self._path is None else self._path.length
        self.path_length_m = self.remaining_m
        self.obstacle_distance_m: float | None = None
        self.dt = 0.0
        self.mode = "idle"

    @property
    def goal_reached(self) -> bool:
        return self._done

    @property
    def goal_pose(self) -> tuple[float, float, float] | None:
        if self._path is None:
            return None
        return self._path.xs[-1], self._path.ys[-1], self._goal_yaw

    def reset(self, plan_poses, costmap=None) -> None:
        """Start following ``plan_poses`` (N x 3: x, y, yaw; metres, radians).

        The goal yaw is the last pose's yaw. ``costmap`` (a ``Costmap``) is needed only
        with ``use_cost_regulated_linear_velocity_scaling``.
        """
        poses = np.asarray(plan_poses, dtype=np.float64)
        if poses.ndim != 2 or poses.shape[0] < 1 or poses.shape[1] not in (2, 3):
            raise ValueError(f"plan_poses must be an N x 3 array of (x, y, yaw), got shape {poses.shape}")
        if not np.all(np.isfinite(poses)):
            bad = int(np.argwhere(~np.isfinite(poses))[0, 0])
            raise InvalidPoseError(f"plan pose {bad} is not finite: {poses[bad].tolist()}")
        if self.params.use_cost_regulated_linear_velocity_scaling and costmap is None:
            raise ConfigError("use_cost_regulated_linear_velocity_scaling needs a costmap: pass costmap= to reset()")
        if poses.shape[1] == 3:
            self._goal_yaw = float(poses[-1, 2])
        else:
            self._goal_yaw = math.atan2(poses[-1, 1] - poses[max(0, len(poses) - 2), 1],
                                        poses[-1, 0] - poses[max(0, len(poses) - 2), 0])
        self._path = _Polyline(poses[:, :2], self._goal_yaw)
        self._costmap = costmap
        self.goal_checker.reset()      # a new plan: the controller server resets its goal checker
        self._clear_state()

    def notify_goal_reached(self) -> None:
        """The goal checker says the goal is reached: every later command is (0, 0)."""
        self._done = True
        self.mode = "done"
        self._cmd = (0.0, 0.0)

    # -- control ------------------------------------------------------------
    def command(self, pose, velocity, t: float) -> tuple[float, float]:
        """Velocity command (v m/s, w rad/s) for the robot at ``pose`` moving at ``velocity`` at time ``t``."""
        if self._path is None:
            raise RuntimeError("RegulatedPurePursuit.command() called before reset(plan_poses)")
        x, y, yaw = (float(pose[0]), float(pose[1]), float(pose[2]))
        v_meas, w_meas = float(velocity[0]), float(velocity[1])
        t = float(t)
        if not all(math.isfinite(q) for q in (x, y, yaw, v_meas, w_meas, t)):
            raise InvalidPoseError(f"robot state is not finite: pose {pose!r}, velocity {velocity!r}, t {t!r}")
        p = self.params
        if self._t_prev is None:
            dt = 1.0 / p.controller_frequency
            v0, w0 = v_meas, w_meas
        else:
            dt = max(0.0, t - self._t_prev)
            v0, w0 = self._cmd
        self._t_prev = t
        self.dt = dt
        if self._done:
            self._cmd = (0.0, 0.0)
            return 0.0, 0.0

        path = self._path
        self._seg, self._u, self.cross_track_error = path.project(x, y, self._seg, self._u,
                                                                  p.max_robot_pose_search_dist)
        self.progress_m = path.arc(self._seg, self._u)
        self.remaining_m = path.length - self.progress_m
        gx, gy = path.xs[-1], path.ys[-1]
        dist_to_goal = math.hypot(gx - x, gy - y)

        # The end must also lie within the search window ahead, so that a loop
        # (goal at the start) is followed rather than taken as already done.
        xy_tol, yaw_tol = self.goal_checker.xy_goal_tolerance, self.goal_checker.yaw_goal_tolerance
        near_end = dist_to_goal <= xy_tol and self.remaining_m <= p.max_robot_pose_search_dist
        cos_y, sin_y = math.cos(yaw), math.sin(yaw)
        if near_end and not self._at_goal_xy and p.stateful and p.approach_goal_within_tolerance:
            # Keep closing on the goal point while it lies ahead (more than one step),
            # then latch the final rotation: the robot stops near the goal, not on the
            # tolerance circle.
            gxr = cos_y * (gx - x) + sin_y * (gy - y)
            gyr = -sin_y * (gx - x) + cos_y * (gy - y)
            if (gxr > p.min_approach_linear_velocity * dt
                    and abs(math.atan2(gyr, gxr)) <= p.rotate_to_heading_min_angle):
                self.mode = "approach_goal"
                self.carrot, self.carrot_arc_m, self.lookahead = (gx, gy), path.length, dist_to_goal
                self.curvature = 2.0 * gyr / (dist_to_goal * dist_to_goal)
                v_target = min(self._regulated_speed(x, y, self.curvature, dist_to_goal),
                               gxr / dt if dt > 0.0 else math.inf)
                return self._set(*self._feasible_tracking(v_target, self.curvature, v0, w0, dt))
        if self._at_goal_xy or near_end:
            self._at_goal_xy = p.stateful
            self.mode = "rotate_to_goal"
            self.carrot, self.carrot_arc_m, self.curvature = (gx, gy), path.length, 0.0
            err = _angle_diff(self._goal_yaw, yaw)
            v_stop, w_stop = p.max_linear_decel * dt + 1e-12, p.max_angular_accel * dt + 1e-12
            at_rest = abs(v_meas) <= v_stop and abs(w_meas) <= w_stop
            stopped = at_rest and abs(v0) <= v_stop and abs(w0) <= w_stop
            # Settle well inside the yaw tolerance; accept the tolerance itself after a
            # second at rest there (a robot that does not respond to the last small turn).
            self._settle_cycles = self._settle_cycles + 1 if at_rest and abs(err) <= yaw_tol else 0
            if ((stopped and abs(err) <= _FINAL_YAW_SETTLE * yaw_tol)
                    or self._settle_cycles > p.controller_frequency):
                self.notify_goal_reached()
                return 0.0, 0.0
            return self._set(*self._rotate(err, v0, w0, dt))

        lookahead = lookahead_distance(p, v_meas)
        self.lookahead = lookahead
        cx, cy, c_arc, at_end = path.carrot(x, y, self._seg, self._u, lookahead)
        self.carrot, self.carrot_arc_m = (cx, cy), c_arc
        if at_end and p.interpolate_curvature_after_goal:
            # Extend the last segment to a point at the lookahead distance (curvature only).
            ex, ey = path.end_dir
            fx, fy = cx - x, cy - y
            b = fx * ex + fy * ey
            c = fx * fx + fy * fy - lookahead * lookahead
            if c < 0.0:
                tt = -b + math.sqrt(b * b - c)
                cx, cy = cx + tt * ex, cy + tt * ey
                self.carrot = (cx, cy)
        dx, dy = cx - x, cy - y
        xr, yr = cos_y * dx + sin_y * dy, -sin_y * dx + cos_y * dy
        curvature = calculate_curvature(xr, yr)
        self.curvature = curvature
        rotate, angle = should_rotate_to_path(p, (xr, yr))

        if rotate:
            self.mode = "rotate_to_path"
            return self._set(*self._rotate(angle, v0, w0, dt))

        self.mode = "track"
        v_target = self._regulated_speed(x, y, curvature, dist_to_goal)
        return self._set(*self._feasible_tracking(v_target, curvature, v0, w0, dt))

    def _set(self, v: float, w: float) -> tuple[float, float]:
        self._cmd = (v, w)
        return v, w

    def _regulated_speed(self, x: float, y: float, curvature: float, dist_to_goal: float) -> float:
        """Nav2 RPP applyConstraints: curvature, cost and approach scaling of the linear speed."""
        p = self.params
        v = p.desired_linear_vel
        curvature_vel = cost_vel = v
        if p.use_regulated_linear_velocity_scaling:
            curvature_vel = curvature_constraint(v, curvature, p.regulated_linear_scaling_min_radius)
        self.obstacle_distance_m = None
        if p.use_cost_regulated_linear_velocity_scaling and self._costmap is not None:
            cm = self._costmap
            row, col = cm.frame.world_to_cell(x, y)
            cost = float(cm.cost[row, col]) if cm.frame.contains(row, col) else float(FREE_SPACE)
            factor = p.inflation_cost_scaling_factor
            if factor is None:
                factor = cm.params.cost_scaling_factor
            cost_vel = cost_constraint(v, cost, cm.params.inscribed_radius, p, factor)
            if cost not in (float(FREE_SPACE), float(NO_INFORMATION)):
                self.obstacle_distance_m = cm.params.inscribed_radius + (math.log(253.0) - math.log(cost)) / factor
        v = max(min(curvature_vel, cost_vel), p.regulated_linear_scaling_min_speed)
        v = approach_velocity_constraint(v, None, p.min_approach_linear_velocity, p.approach_velocity_scaling_dist,
                                         scaling=approach_scaling(self.remaining_m, dist_to_goal,
                                                                  p.approach_velocity_scaling_dist))
        return _clamp(v, 0.0, p.desired_linear_vel)

    def _windows(self, v0: float, w0: float, dt: float) -> tuple[float, float, float, float]:
        p = self.params
        v_lo, v_hi = v0 - p.max_linear_decel * dt, v0 + p.max_linear_accel * dt
        w_lo = max(w0 - p.max_angular_accel * dt, -p.max_angular_vel)
        w_hi = min(w0 + p.max_angular_accel * dt, p.max_angular_vel)
        if w_lo > w_hi:  # previous w beyond the limit: get back as fast as allowed
            w_lo = w_hi = _clamp(w0, -p.max_angular_vel, p.max_angular_vel)
            w_lo = w_hi = _clamp(w_lo, w0 - p.max_angular_accel * dt, w0 + p.max_angular_accel * dt)
        return v_lo, v_hi, w_lo, w_hi

    def _rotate(self, err: float, v0: float, w0: float, dt: float) -> tuple[float, float]:
        """Rotate in place towards ``err`` (rad): Nav2's rotateToHeading from the previous command, then
        no farther than ``err`` in one period and inside the feasible window."""
        v_lo, v_hi, w_lo, w_hi = self._windows(v0, w0, dt)
        _, w = rotate_to_heading(self.params, err, w0, dt)
        if dt > 0.0 and abs(w) > abs(err) / dt:
            w = math.copysign(abs(err) / dt, w)
        w = _clamp(w, w_lo, w_hi)
        v = _clamp(0.0, v_lo, v_hi)
        return v, w

    def _feasible_tracking(self, v_target: float, k: float, v0: float, w0: float, dt: float) -> tuple[float, float]:
        """The fastest v <= v_target inside the limits with w = v k; if none keeps k, the closest."""
        v_lo, v_hi, w_lo, w_hi = self._windows(v0, w0, dt)
        lo = max(v_lo, 0.0)
        hi = min(v_hi, max(v_target, v_lo))
        if hi < lo:  # only when the previous speed was negative (measured, first command)
            lo = hi = v_hi
        # v interval on which v * k stays inside [w_lo, w_hi]
        if abs(k) < 1e-12:
            k_lo, k_hi = (-math.inf, math.inf) if w_lo <= 0.0 <= w_hi else (math.inf, -math.inf)
        elif k > 0.0:
            k_lo, k_hi = w_lo / k, w_hi / k
        else:
            k_lo, k_hi = w_hi / k, w_lo / k
        c_lo, c_hi = max(lo, k_lo), min(hi, k_hi)
        if c_lo <= c_hi:
            v = c_hi  # hi <= v_target, so the fastest feasible speed
        else:
            v = lo if k_hi < lo else hi  # nearest end of the speed window to the curvature-keeping set
        w = _clamp(v * k, w_lo, w_hi)
        return v, w


# --------------------------------------------------------------------------- wheels

def wheel_speeds(v: float, w: float, wheel_radius: float, wheel_separation: float, *,
                 max_wheel_speed: float | None = None) -> tuple[float, float]:
    """(left, right) wheel angular speeds in rad/s for body twist (v m/s, w rad/s).

    With ``max_wheel_speed`` both wheels are scaled by the same factor when one
    exceeds it, which keeps the turning radius v / w.
    """
    half = 0.5 * wheel_separation * w
    left, right = (v - half) / wheel_radius, (v + half) / wheel_radius
    if max_wheel_speed is not None:
        m = max(abs(left), abs(right))
        if m > max_wheel_speed:
            s = max_wheel_speed / m
            left, right = left * s, right * s
    return left, right


def twist_from_wheel_speeds(left: float, right: float, wheel_radius: float,
                            wheel_separation: float) -> tuple[float, float]:
    """Body twist (v m/s, w rad/s) from (left, right) wheel speeds in rad/s; inverse of ``wheel_speeds``."""
    return (0.5 * wheel_radius * (left + right), wheel_radius * (right - left) / wheel_separation)


# --------------------------------------------------------------------------- registry

#: Controller classes by name; each has a ``params_type`` frozen dataclass.
def _controllers() -> Mapping[str, type]:
    from .dwb import DWBLocalPlanner
    from .mppi import MPPIController

    return MappingProxyType({"regulated_pure_pursuit": RegulatedPurePursuit, "dwb": DWBLocalPlanner,
                             "mppi": MPPIController})


CONTROLLERS: Mapping[str, type] = _controllers()


def make_controller(name: str, params: Any = None, /, **overrides: Any):
    """Build the controller registered as ``name``.

    ``params`` may be the controller's params dataclass or a mapping (keys of other
    components ignored); ``overrides`` are Nav2 parameter names and must all be known.
    """
    cls = CONTROLLERS.get(name)
    if cls is None:
        raise ConfigError(f"unknown controller {name!r} (known: {', '.join(sorted(CONTROLLERS))})")
    ptype = cls.params_type
    if params is None:
        base: dict[str, Any] = {}
    elif isinstance(params, ptype):
        base = {f.name: getattr(params, f.name) for f in fields(ptype)}
    elif isinstance(params, Mapping):
        names = {f.name for f in fields(ptype)}
        base = {k: v for k, v in params.items() if k in names}
    else:
        raise ConfigError(f"controller params must be a mapping or {ptype.__name__}, got {type(params).__name__}")
    if overrides:
        ptype.from_mapping(overrides, source=f"controller {name}", strict=True)  # names every bad key
        base.update(overrides)
    return cls(ptype.from_mapping(base, source=f"controller {name}"))
