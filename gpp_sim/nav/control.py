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
from .rpp_functions import _approach_limited, _cost_scaled, _heading_rate, _lookahead, approach_scaling, calculate_curvature, curvature_constraint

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


@njit(cache=True)
def _arc_lengths(xs, ys):
    """Cumulative arc length at each vertex of the polyline (xs, ys)."""
    s = np.zeros(xs.size)
    for i in range(1, xs.size):
        s[i] = s[i - 1] + np.hypot(xs[i] - xs[i - 1], ys[i] - ys[i - 1])
    return s


@njit(cache=True, inline="always")
def _arc(s, n, seg, u, length):
    if seg >= n - 1:
        return length
    return s[seg] + u * (s[seg + 1] - s[seg])


@njit(cache=True)
def _carrot(xs, ys, s, length, x, y, seg, u, lookahead):
    """First point after (seg, u) at distance ``lookahead`` from (x, y): (cx, cy, arc length,
    is_path_end). Interpolates on the segment that crosses the lookahead circle; the projection
    point itself when the robot is already farther than ``lookahead`` from the path."""
    n = xs.size
    if seg >= n - 1:
        px, py = xs[n - 1], ys[n - 1]
    else:
        px, py = xs[seg] + u * (xs[seg + 1] - xs[seg]), ys[seg] + u * (ys[seg + 1] - ys[seg])
    if math.hypot(px - x, py - y) >= lookahead:
        return px, py, _arc(s, n, seg, u, length), seg >= n - 1
    l2 = lookahead * lookahead
    for j in range(seg + 1, n):
        bx, by = xs[j], ys[j]
        if (bx - x) ** 2 + (by - y) ** 2 >= l2:
            # |P + t (B - P) - c| = L, with |P - c| < L <= |B - c|: the larger root.
            dx, dy = bx - px, by - py
            fx, fy = px - x, py - y
            a = dx * dx + dy * dy
            b = 2.0 * (fx * dx + fy * dy)
            c = fx * fx + fy * fy - l2
            t = min(max((-b + math.sqrt(max(0.0, b * b - 4.0 * a * c))) / (2.0 * a), 0.0), 1.0)
            s_prev = _arc(s, n, seg, u, length) if j == seg + 1 else s[j - 1]
            return px + t * dx, py + t * dy, s_prev + t * (s[j] - s_prev), False
        px, py = bx, by
    return xs[n - 1], ys[n - 1], length, True


# The compiled controller's arrays. P: the parameters (RegulatedPurePursuitParams, in this order).
_P_NAMES = ("desired_linear_vel", "lookahead_dist", "min_lookahead_dist", "max_lookahead_dist", "lookahead_time",
            "use_velocity_scaled_lookahead_dist", "rotate_to_heading_angular_vel", "max_angular_vel",
            "use_regulated_linear_velocity_scaling", "regulated_linear_scaling_min_radius",
            "regulated_linear_scaling_min_speed", "use_cost_regulated_linear_velocity_scaling", "cost_scaling_dist",
            "cost_scaling_gain", "approach_velocity_scaling_dist", "min_approach_linear_velocity",
            "use_rotate_to_heading", "rotate_to_heading_min_angle", "max_angular_accel", "max_linear_accel",
            "max_linear_decel", "max_robot_pose_search_dist", "interpolate_curvature_after_goal", "stateful",
            "approach_goal_within_tolerance", "controller_frequency")
(_VMAX, _LA, _LA_MIN, _LA_MAX, _LA_TIME, _LA_SCALED, _HEADING_W, _WMAX, _CURV_REG, _CURV_R, _REG_VMIN, _COST_REG,
 _COST_DIST, _COST_GAIN, _APPROACH_DIST, _APPROACH_VMIN, _ROTATE, _ROTATE_ANGLE, _WACC, _VACC, _VDEC, _SEARCH,
 _INTERP, _STATEFUL, _APPROACH_TOL, _FREQ) = range(len(_P_NAMES))
# S: the state: projection (segment, parameter), previous time (nan before the first command),
# previous command, the final-rotation latch, settle cycles, done; the path's length, end direction
# and goal yaw.
_SEG, _U, _T_PREV, _CMD_V, _CMD_W, _AT_GOAL, _SETTLE, _DONE, _LENGTH, _END_X, _END_Y, _GOAL_YAW = range(12)
# O: what the last command computed (the logging attributes): carrot (nan: none), its arc length,
# lookahead, curvature, cross-track error, progress, remaining, obstacle distance (nan: none), dt, mode.
_CX, _CY, _CARC, _LOOK, _CURV, _CTE, _PROG, _REM, _OBST, _DT, _MODE = range(11)
_MODES = ("idle", "track", "rotate_to_path", "approach_goal", "rotate_to_goal", "done")
_IDLE, _TRACK, _ROTATE_PATH, _APPROACH, _ROTATE_GOAL, _MODE_DONE = range(len(_MODES))


@njit(cache=True, inline="always")
def _clampf(x, lo, hi):
    return lo if x < lo else hi if x > hi else x


@njit(cache=True, inline="always")
def _windows(P, v0, w0, dt):
    v_lo, v_hi = v0 - P[_VDEC] * dt, v0 + P[_VACC] * dt
    w_lo = max(w0 - P[_WACC] * dt, -P[_WMAX])
    w_hi = min(w0 + P[_WACC] * dt, P[_WMAX])
    if w_lo > w_hi:  # previous w beyond the limit: get back as fast as allowed
        w_lo = w_hi = _clampf(w0, -P[_WMAX], P[_WMAX])
        w_lo = w_hi = _clampf(w_lo, w0 - P[_WACC] * dt, w0 + P[_WACC] * dt)
    return v_lo, v_hi, w_lo, w_hi


@njit(cache=True)
def _rotate(P, err, v0, w0, dt):
    """Rotate in place towards ``err`` (rad): Nav2's rotateToHeading from the previous command, then
    no farther than ``err`` in one period and inside the feasible window."""
    v_lo, v_hi, w_lo, w_hi = _windows(P, v0, w0, dt)
    w = _heading_rate(P[_HEADING_W], P[_WACC], err, w0, dt)
    if dt > 0.0 and abs(w) > abs(err) / dt:
        w = math.copysign(abs(err) / dt, w)
    return _clampf(0.0, v_lo, v_hi), _clampf(w, w_lo, w_hi)


@njit(cache=True)
def _feasible_tracking(P, v_target, k, v0, w0, dt):
    """The fastest v <= v_target inside the limits with w = v k; if none keeps k, the closest."""
    v_lo, v_hi, w_lo, w_hi = _windows(P, v0, w0, dt)
    lo = max(v_lo, 0.0)
    hi = min(v_hi, max(v_target, v_lo))
    if hi < lo:  # only when the previous speed was negative (measured, first command)
        lo = hi = v_hi
    # v interval on which v * k stays inside [w_lo, w_hi]
    if abs(k) < 1e-12:
        if w_lo <= 0.0 <= w_hi:
            k_lo, k_hi = -math.inf, math.inf
        else:
            k_lo, k_hi = math.inf, -math.inf
    elif k > 0.0:
        k_lo, k_hi = w_lo / k, w_hi / k
    else:
        k_lo, k_hi = w_hi / k, w_lo / k
    c_lo, c_hi = max(lo, k_lo), min(hi, k_hi)
    if c_lo <= c_hi:
        v = c_hi  # hi <= v_target, so the fastest feasible speed
    else:
        v = lo if k_hi < lo else hi  # nearest end of the speed window to the curvature-keeping set
    return v, _clampf(v * k, w_lo, w_hi)


@njit(cache=True)
def _regulated_speed(P, O, x, y, curvature, dist_to_goal, cost, cm):
    """Nav2 RPP applyConstraints: curvature, cost and approach scaling of the linear speed. ``cm``:
    the cost map's (origin x, origin y, resolution, inscribed radius, cost scaling factor) for
    ``cost``, its grid (cost regulation only)."""
    v = P[_VMAX]
    curvature_vel = cost_vel = v
    if P[_CURV_REG] != 0.0:
        curvature_vel = curvature_constraint(v, curvature, P[_CURV_R])
    O[_OBST] = np.nan
    if P[_COST_REG] != 0.0:
        col = int(math.floor((x - cm[0]) / cm[2]))
        row = int(math.floor((y - cm[1]) / cm[2]))
        c = float(cost[row, col]) if 0 <= row < cost.shape[0] and 0 <= col < cost.shape[1] else float(FREE_SPACE)
        if c != float(FREE_SPACE) and c != float(NO_INFORMATION):
            cost_vel = _cost_scaled(v, c, cm[3], cm[4], P[_COST_DIST], P[_COST_GAIN])
            O[_OBST] = cm[3] + (math.log(253.0) - math.log(c)) / cm[4]
    v = max(min(curvature_vel, cost_vel), P[_REG_VMIN])
    scaling = approach_scaling(O[_REM], dist_to_goal, P[_APPROACH_DIST])
    v = _approach_limited(v, scaling, P[_APPROACH_VMIN])
    return _clampf(v, 0.0, P[_VMAX])


@njit(cache=True)
def _rpp_command(P, S, O, xs, ys, s, x, y, yaw, v_meas, w_meas, t, xy_tol, yaw_tol, cost, cm):
    """One RegulatedPurePursuit.command (see the module docstring) on the arrays above: the state
    ``S`` and the outputs ``O`` are updated in place. Returns (ok, v, w); ok False when the robot
    state is not finite (nothing changed)."""
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(yaw) and math.isfinite(v_meas)
            and math.isfinite(w_meas) and math.isfinite(t)):
        return False, 0.0, 0.0
    if math.isnan(S[_T_PREV]):
        dt = 1.0 / P[_FREQ]
        v0, w0 = v_meas, w_meas
    else:
        dt = max(0.0, t - S[_T_PREV])
        v0, w0 = S[_CMD_V], S[_CMD_W]
    S[_T_PREV] = t
    O[_DT] = dt
    if S[_DONE] != 0.0:
        S[_CMD_V] = S[_CMD_W] = 0.0
        return True, 0.0, 0.0
    n = xs.size
    length = S[_LENGTH]
    seg, u = int(S[_SEG]), S[_U]
    if n == 1:
        seg, u, cte = 0, 0.0, math.hypot(x - xs[0], y - ys[0])
    else:
        seg, u, cte = _project(xs, ys, s, x, y, seg, u, _arc(s, n, seg, u, length) + P[_SEARCH])
    S[_SEG], S[_U], O[_CTE] = seg, u, cte
    O[_PROG] = _arc(s, n, seg, u, length)
    O[_REM] = length - O[_PROG]
    gx, gy = xs[n - 1], ys[n - 1]
    dist_to_goal = math.hypot(gx - x, gy - y)
    # The end must also lie within the search window ahead, so that a loop
    # (goal at the start) is followed rather than taken as already done.
    near_end = dist_to_goal <= xy_tol and O[_REM] <= P[_SEARCH]
    cos_y, sin_y = math.cos(yaw), math.sin(yaw)
    if near_end and S[_AT_GOAL] == 0.0 and P[_STATEFUL] != 0.0 and P[_APPROACH_TOL] != 0.0:
        # Keep closing on the goal point while it lies ahead (more than one step), then latch
        # the final rotation: the robot stops near the goal, not on the tolerance circle.
        gxr = cos_y * (gx - x) + sin_y * (gy - y)
        gyr = -sin_y * (gx - x) + cos_y * (gy - y)
        if gxr > P[_APPROACH_VMIN] * dt and abs(math.atan2(gyr, gxr)) <= P[_ROTATE_ANGLE]:
            O[_MODE] = _APPROACH
            O[_CX], O[_CY], O[_CARC], O[_LOOK] = gx, gy, length, dist_to_goal
            O[_CURV] = 2.0 * gyr / (dist_to_goal * dist_to_goal)
            v_target = min(_regulated_speed(P, O, x, y, O[_CURV], dist_to_goal, cost, cm),
                           gxr / dt if dt > 0.0 else math.inf)
            v, w = _feasible_tracking(P, v_target, O[_CURV], v0, w0, dt)
            S[_CMD_V], S[_CMD_W] = v, w
            return True, v, w
    if S[_AT_GOAL] != 0.0 or near_end:
        S[_AT_GOAL] = P[_STATEFUL]
        O[_MODE] = _ROTATE_GOAL
        O[_CX], O[_CY], O[_CARC], O[_CURV] = gx, gy, length, 0.0
        err = np.fmod(S[_GOAL_YAW] - yaw, 2.0 * math.pi)    # shortest signed angle in (-pi, pi]
        if err > math.pi:
            err -= 2.0 * math.pi
        elif err <= -math.pi:
            err += 2.0 * math.pi
        v_stop, w_stop = P[_VDEC] * dt + 1e-12, P[_WACC] * dt + 1e-12
        at_rest = abs(v_meas) <= v_stop and abs(w_meas) <= w_stop
        stopped = at_rest and abs(v0) <= v_stop and abs(w0) <= w_stop
        # Settle well inside the yaw tolerance; accept the tolerance itself after a second at
        # rest there (a robot that does not respond to the last small turn).
        S[_SETTLE] = S[_SETTLE] + 1.0 if at_rest and abs(err) <= yaw_tol else 0.0
        if (stopped and abs(err) <= _FINAL_YAW_SETTLE * yaw_tol) or S[_SETTLE] > P[_FREQ]:
            S[_DONE] = 1.0
            O[_MODE] = _MODE_DONE
            S[_CMD_V] = S[_CMD_W] = 0.0
            return True, 0.0, 0.0
        v, w = _rotate(P, err, v0, w0, dt)
        S[_CMD_V], S[_CMD_W] = v, w
        return True, v, w
    lookahead = _lookahead(P[_LA_SCALED] != 0.0, P[_LA], P[_LA_TIME], P[_LA_MIN], P[_LA_MAX], v_meas)
    O[_LOOK] = lookahead
    cx, cy, c_arc, at_end = _carrot(xs, ys, s, length, x, y, seg, u, lookahead)
    O[_CX], O[_CY], O[_CARC] = cx, cy, c_arc
    if at_end and P[_INTERP] != 0.0:
        # Extend the last segment to a point at the lookahead distance (curvature only).
        ex, ey = S[_END_X], S[_END_Y]
        fx, fy = cx - x, cy - y
        b = fx * ex + fy * ey
        c = fx * fx + fy * fy - lookahead * lookahead
        if c < 0.0:
            tt = -b + math.sqrt(b * b - c)
            cx, cy = cx + tt * ex, cy + tt * ey
            O[_CX], O[_CY] = cx, cy
    dx, dy = cx - x, cy - y
    xr, yr = cos_y * dx + sin_y * dy, -sin_y * dx + cos_y * dy
    curvature = calculate_curvature(xr, yr)
    O[_CURV] = curvature
    angle = math.atan2(yr, xr)      # shouldRotateToPath (forward)
    if P[_ROTATE] != 0.0 and abs(angle) > P[_ROTATE_ANGLE]:
        O[_MODE] = _ROTATE_PATH
        v, w = _rotate(P, angle, v0, w0, dt)
    else:
        O[_MODE] = _TRACK
        v, w = _feasible_tracking(P, _regulated_speed(P, O, x, y, curvature, dist_to_goal, cost, cm),
                                  curvature, v0, w0, dt)
    S[_CMD_V], S[_CMD_W] = v, w
    return True, v, w


_NO_COST = np.zeros((1, 1), dtype=np.uint8)


class _Path:
    """Plan positions with cumulative arc length (C-contiguous float64, for the compiled controller)."""

    __slots__ = ("xs", "ys", "s", "n", "length", "end_dir")

    def __init__(self, xy: np.ndarray, goal_yaw: float) -> None:
        self.xs = np.ascontiguousarray(xy[:, 0], dtype=np.float64)
        self.ys = np.ascontiguousarray(xy[:, 1], dtype=np.float64)
        self.n = self.xs.size
        self.s = _arc_lengths(self.xs, self.ys)
        self.length = float(self.s[-1])
        # Direction of the last non-degenerate segment (for extrapolation past the end).
        self.end_dir = (math.cos(goal_yaw), math.sin(goal_yaw))
        xs, ys = self.xs, self.ys
        for i in range(self.n - 1, 0, -1):
            dx, dy = float(xs[i] - xs[i - 1]), float(ys[i] - ys[i - 1])
            d = math.hypot(dx, dy)
            if d > 1e-9:
                self.end_dir = (dx / d, dy / d)
                break


# --------------------------------------------------------------------------- controller

class RegulatedPurePursuit:
    """Nav2 Regulated Pure Pursuit with feasibility limits (see the module docstring), compiled
    (:func:`_rpp_command`): it runs every control period.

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
        self._P = np.array([float(getattr(self.params, k)) for k in _P_NAMES])
        self._S = np.zeros(12)
        self._O = np.zeros(11)
        self._path: _Path | None = None
        self._cost, self._cm = _NO_COST, np.ones(5)
        self._clear_state()

    # -- state --------------------------------------------------------------
    def _clear_state(self) -> None:
        S, O = self._S, self._O
        S[_SEG] = S[_U] = S[_CMD_V] = S[_CMD_W] = S[_AT_GOAL] = S[_SETTLE] = S[_DONE] = 0.0
        S[_T_PREV] = np.nan
        length = 0.0 if self._path is None else self._path.length
        O[:] = 0.0
        O[_CX] = O[_CY] = O[_OBST] = np.nan
        O[_LOOK] = self.params.lookahead_dist
        O[_REM] = length
        self.path_length_m = length
        O[_MODE] = _IDLE

    carrot = property(lambda self: None if math.isnan(self._O[_CX]) else (float(self._O[_CX]), float(self._O[_CY])),
                      doc="The carrot (x, y) of the last command, or None.")
    carrot_arc_m = property(lambda self: float(self._O[_CARC]))
    lookahead = property(lambda self: float(self._O[_LOOK]))
    curvature = property(lambda self: float(self._O[_CURV]))
    cross_track_error = property(lambda self: float(self._O[_CTE]))
    progress_m = property(lambda self: float(self._O[_PROG]))
    remaining_m = property(lambda self: float(self._O[_REM]))
    obstacle_distance_m = property(lambda self: None if math.isnan(self._O[_OBST]) else float(self._O[_OBST]))
    dt = property(lambda self: float(self._O[_DT]))
    mode = property(lambda self: _MODES[int(self._O[_MODE])])

    @property
    def goal_reached(self) -> bool:
        return self._S[_DONE] != 0.0

    @property
    def goal_pose(self) -> tuple[float, float, float] | None:
        if self._path is None:
            return None
        return float(self._path.xs[-1]), float(self._path.ys[-1]), self._goal_yaw

    def reset(self, plan_poses, costmap=None) -> None:
        """Start following ``plan_poses`` (N x 3: x, y, yaw; metres, radians).

        The goal yaw is the last pose's yaw. ``costmap`` (a ``Costmap``) is needed only
        with ``use_cost_regulated_linear_velocity_scaling``.
        """
        poses = np.asarray(plan_poses, dtype=np.float64)
        if poses.ndim != 2 or poses.shape[0] < 1 or poses.shape[1] not in (2, 3):
            raise ValueError(f"plan_poses must be an N x 3 array of (x, y, yaw), got shape {poses.shape}")
        if not np.isfinite(poses).all():
            bad = int(np.argwhere(~np.isfinite(poses))[0, 0])
            raise InvalidPoseError(f"plan pose {bad} is not finite: {poses[bad].tolist()}")
        p = self.params
        if p.use_cost_regulated_linear_velocity_scaling and costmap is None:
            raise ConfigError("use_cost_regulated_linear_velocity_scaling needs a costmap: pass costmap= to reset()")
        if poses.shape[1] == 3:
            self._goal_yaw = float(poses[-1, 2])
        else:
            self._goal_yaw = math.atan2(poses[-1, 1] - poses[max(0, len(poses) - 2), 1],
                                        poses[-1, 0] - poses[max(0, len(poses) - 2), 0])
        self._path = path = _Path(poses[:, :2], self._goal_yaw)
        if p.use_cost_regulated_linear_velocity_scaling:
            f, cp = costmap.frame, costmap.params
            factor = p.inflation_cost_scaling_factor
            self._cost = np.ascontiguousarray(costmap.cost, dtype=np.uint8)
            self._cm = np.array([f.origin_x, f.origin_y, f.resolution, cp.inscribed_radius,
                                 cp.cost_scaling_factor if factor is None else factor], dtype=np.float64)
        S = self._S
        S[_LENGTH], (S[_END_X], S[_END_Y]), S[_GOAL_YAW] = path.length, path.end_dir, self._goal_yaw
        self.goal_checker.reset()      # a new plan: the controller server resets its goal checker
        self._clear_state()

    def notify_goal_reached(self) -> None:
        """The goal checker says the goal is reached: every later command is (0, 0)."""
        S = self._S
        S[_DONE] = 1.0
        self._O[_MODE] = _MODE_DONE
        S[_CMD_V] = S[_CMD_W] = 0.0

    # -- control ------------------------------------------------------------
    def command(self, pose, velocity, t: float) -> tuple[float, float]:
        """Velocity command (v m/s, w rad/s) for the robot at ``pose`` moving at ``velocity`` at time ``t``."""
        path = self._path
        if path is None:
            raise RuntimeError("RegulatedPurePursuit.command() called before reset(plan_poses)")
        gc = self.goal_checker
        ok, v, w = _rpp_command(self._P, self._S, self._O, path.xs, path.ys, path.s, float(pose[0]), float(pose[1]),
                                float(pose[2]), float(velocity[0]), float(velocity[1]), float(t),
                                float(gc.xy_goal_tolerance), float(gc.yaw_goal_tolerance), self._cost, self._cm)
        if not ok:
            raise InvalidPoseError(f"robot state is not finite: pose {pose!r}, velocity {velocity!r}, t {t!r}")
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
