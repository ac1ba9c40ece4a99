"""Nav2's DWB controller (dwb_core::DWBLocalPlanner with dwb_plugins' generators and dwb_critics).

Each control cycle, as Humble's DWBLocalPlanner::computeVelocityCommands does:

1. the global plan is pruned and cut to the local cost map (``prune_plan``, ``prune_distance``,
   ``forward_prune_distance``, ``shorten_transformed_plan``; see :func:`transform_plan`); the
   goal is the plan's last pose;
2. every critic ``prepare``s (the MapGrid critics propagate their distance grids over the
   local cost map); one that cannot is reported in ``prepare_failures`` and still scores, as
   in Nav2;
3. the trajectory generator samples the velocity space (XYThetaIterator over the window that
   the kinematic limits and the accelerations allow within ``sim_time`` for the
   StandardTrajectoryGenerator, within ``sim_period`` for the LimitedAccelGenerator) and
   rolls every sample out for ``sim_time`` in steps that move at most ``linear_granularity``
   metres and ``angular_granularity`` radians (or ``time_granularity`` seconds), the velocity
   ramping from the current one by the acceleration limits (StandardTrajectoryGenerator) or
   jumping to the sample (LimitedAccelGenerator);
4. each trajectory's cost is the sum of critic score x scale; a trajectory any critic finds
   illegal is dropped; the lowest total wins (the first among equals). Short-circuit
   evaluation (``short_circuit_trajectory_evaluation``) stops adding critics once a
   trajectory is worse than the best so far: it changes what is computed, never which
   trajectory wins, so every critic is evaluated here over the whole batch at once;
5. no legal trajectory: the critics are debriefed with a zero command and
   :class:`~gpp_sim.errors.NoValidControl` is raised, which the navigator handles as Nav2's
   controller server does (zero command, FollowPath fails after ``failure_tolerance``).

Not modelled: ``transform_tolerance`` (there is no TF tree; every pose is in the map frame),
``debug_trajectory_details`` and the publishers (the candidates are exposed as
``candidates`` for the rerun log instead), dynamic speed limits.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, fields
from typing import Any, Callable, Mapping

import numpy as np

from ..config import ParameterWarning
from .dwb_critics import CRITIC_TYPES, ILLEGAL_REASONS, AlignParams, BaseObstacleParams, CriticParams, MapGridParams, OscillationParams, PreferForwardParams, RotateToGoalParams, _Context, critic_class_name, make_critic, shortest_angular_distance
from ..errors import ConfigError, InvalidPoseError, NoValidControl
from ..map.grid import GridFrame
from ..kernels import njit

__all__ = ["DWBLocalPlanner", "DWBParams", "KinematicParameters", "clamp_to_robot", "generate_trajectories",
           "is_valid_speed",
           "transform_plan", "twist_samples", "velocity_samples"]

#: dwb_plugins' OneDVelocityIterator tolerance
EPSILON = 1e-5
_FLT_EPS = float(np.finfo(np.float32).eps)

GENERATORS = ("dwb_plugins::StandardTrajectoryGenerator", "dwb_plugins::LimitedAccelGenerator")

#: default parameters of each critic class (its own keys, under ``<Critic name>.``)
CRITIC_PARAMS: Mapping[str, type] = {
    "BaseObstacle": BaseObstacleParams, "ObstacleFootprint": BaseObstacleParams, "PathDist": MapGridParams,
    "GoalDist": MapGridParams, "PathAlign": AlignParams, "GoalAlign": AlignParams,
    "RotateToGoal": RotateToGoalParams, "Oscillation": OscillationParams, "PreferForward": PreferForwardParams,
    "Twirling": CriticParams,
}

_HUMBLE_CRITICS = ("RotateToGoal", "Oscillation", "BaseObstacle", "GoalAlign", "PathAlign", "PathDist", "GoalDist")


# --------------------------------------------------------------------------- parameters

def _number(name: str, v: Any, *, lo: float | None = None, lo_incl: bool = True, hi: float | None = None,
            integer: bool = False) -> float:
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float, np.integer, np.floating)) \
            or not math.isfinite(v) or (integer and float(v) != int(v)):
        raise ConfigError(f"{name} must be a finite {'integer' if integer else 'number'}, got {v!r}")
    ok = (lo is None or (v >= lo if lo_incl else v > lo)) and (hi is None or v <= hi)
    if not ok:
        rng = " and ".join(s for s in ((f"{'>=' if lo_incl else '>'} {lo:g}" if lo is not None else ""),
                                       (f"<= {hi:g}" if hi is not None else "")) if s)
        raise ConfigError(f"{name} must be {rng}, got {v!r}")
    return int(v) if integer else float(v)


@dataclass(frozen=True)
class KinematicParameters:
    """dwb_plugins::KinematicParameters (Nav2 names).

    Nav2's defaults are all 0 (a robot that cannot move); these are the TurtleBot3 values of
    Humble's nav2_params.yaml within the Burger's limits (max_vel_x / max_speed_xy 0.22, not
    0.26). A negative ``min_speed_xy``, ``max_speed_xy`` or ``min_speed_theta`` switches that
    check of isValidSpeed off, as in the source; acceleration limits are >= 0, deceleration
    limits <= 0.
    """

    min_vel_x: float = 0.0
    min_vel_y: float = 0.0
    max_vel_x: float = 0.22
    max_vel_y: float = 0.0
    max_vel_theta: float = 1.0
    min_speed_xy: float = 0.0
    max_speed_xy: float = 0.22
    min_speed_theta: float = 0.0
    acc_lim_x: float = 2.5
    acc_lim_y: float = 0.0
    acc_lim_theta: float = 3.2
    decel_lim_x: float = -2.5
    decel_lim_y: float = 0.0
    decel_lim_theta: float = -3.2

    def __post_init__(self) -> None:
        for f in fields(self):
            name = f.name
            if name.startswith("acc_lim") or name in ("max_vel_theta",):
                v = _number(name, getattr(self, name), lo=0.0)
            elif name.startswith("decel_lim"):
                v = _number(name, getattr(self, name), hi=0.0)
            else:
                v = _number(name, getattr(self, name))
            object.__setattr__(self, name, v)
        for axis in ("x", "y"):
            lo, hi = getattr(self, f"min_vel_{axis}"), getattr(self, f"max_vel_{axis}")
            if hi < lo:
                raise ConfigError(f"max_vel_{axis} ({hi:g}) must be >= min_vel_{axis} ({lo:g})")

    def limits(self) -> np.ndarray:
        """(3, 4) rows x, y, theta: min, max, acceleration, deceleration."""
        return np.array([[self.min_vel_x, self.max_vel_x, self.acc_lim_x, self.decel_lim_x],
                         [self.min_vel_y, self.max_vel_y, self.acc_lim_y, self.decel_lim_y],
                         [-self.max_vel_theta, self.max_vel_theta, self.acc_lim_theta, self.decel_lim_theta]])


#: DWBParams' own fields that hold numbers, with (lower bound, inclusive, upper bound)
_RANGES: Mapping[str, tuple[float | None, bool, float | None]] = {
    "vx_samples": (1, True, None), "vy_samples": (1, True, None), "vtheta_samples": (1, True, None),
    "sim_time": (0.0, False, None), "sim_period": (0.0, False, None), "linear_granularity": (0.0, False, None),
    "angular_granularity": (0.0, False, None), "time_granularity": (0.0, False, None),
    "prune_distance": (0.0, False, None), "forward_prune_distance": (0.0, False, None),
    "transform_tolerance": (0.0, True, None), "xy_goal_tolerance": (0.0, True, None),
    "trans_stopped_velocity": (0.0, True, None),
    "yaw_goal_tolerance": (0.0, True, math.pi), "controller_frequency": (0.0, False, None),
}
_INTS = frozenset({"vx_samples", "vy_samples", "vtheta_samples"})
#: keys Nav2's DWB reads that change nothing here
_ACCEPTED = frozenset({"debug_trajectory_details", "default_critic_namespaces", "publish_evaluation",
                       "publish_global_plan", "publish_transformed_plan", "publish_local_plan",
                       "publish_trajectories", "publish_cost_grid_pc", "marker_lifetime", "plugin"})


@dataclass(frozen=True)
class DWBParams:
    """FollowPath parameters of dwb_core::DWBLocalPlanner (Nav2 names and defaults; the
    kinematic limits are :class:`KinematicParameters`' own fields, read from the same block).

    ``critics`` are the critic names in scoring order (Humble's file's list by default) and
    ``critic_params`` their parameters: ``((name, class name, params), ...)``, from
    ``<name>.scale`` etc. (``<name>.class`` names another class). ``sim_period`` None takes
    1 / controller_frequency (LimitedAccelGenerator). ``yaw_goal_tolerance`` (the goal
    checker's, not DWB's) tells when the final rotation is done (``goal_reached``).
    ``transform_tolerance`` is accepted, not modelled. Nav2 main's RotateToGoal also asks
    for a transformed plan shorter than ``path_length_tolerance``; main's controller server
    cuts the plan at the robot, Humble's DWB keeps up to ``prune_distance`` behind it, so
    that condition belongs to main's pruning and is not ported with Humble's.
    """

    kinematics: KinematicParameters = KinematicParameters()
    trajectory_generator_name: str = "dwb_plugins::StandardTrajectoryGenerator"
    vx_samples: int = 20
    vy_samples: int = 5
    vtheta_samples: int = 20
    sim_time: float = 1.7
    sim_period: float | None = None
    discretize_by_time: bool = False
    time_granularity: float = 0.5
    linear_granularity: float = 0.5
    angular_granularity: float = 0.025
    include_last_point: bool = True
    limit_vel_cmd_in_traj: bool = False
    short_circuit_trajectory_evaluation: bool = True
    prune_plan: bool = True
    prune_distance: float = 2.0
    forward_prune_distance: float = 2.0
    shorten_transformed_plan: bool = True
    transform_tolerance: float = 0.1
    xy_goal_tolerance: float = 0.25
    trans_stopped_velocity: float = 0.25
    yaw_goal_tolerance: float = 0.25
    controller_frequency: float = 20.0
    critics: tuple[str, ...] = _HUMBLE_CRITICS
    critic_params: tuple = ()

    def __post_init__(self) -> None:
        if not isinstance(self.kinematics, KinematicParameters):
            raise ConfigError(f"kinematics must be KinematicParameters, got {type(self.kinematics).__name__}")
        if self.trajectory_generator_name not in GENERATORS:
            raise ConfigError(f"trajectory_generator_name must be one of {', '.join(GENERATORS)}, "
                              f"got {self.trajectory_generator_name!r}")
        for f in fields(self):
            name, v = f.name, getattr(self, f.name)
            if f.type in ("bool", bool):
                if not isinstance(v, (bool, np.bool_)):
                    raise ConfigError(f"{name} must be true or false, got {v!r}")
                object.__setattr__(self, name, bool(v))
            elif name in _RANGES and not (name == "sim_period" and v is None):
                lo, incl, hi = _RANGES[name]
                object.__setattr__(self, name, _number(name, v, lo=lo, lo_incl=incl, hi=hi, integer=name in _INTS))
        crit = self.critics
        if isinstance(crit, str) or not all(isinstance(c, str) for c in crit):
            raise ConfigError(f"critics must be a list of critic names, got {crit!r}")
        object.__setattr__(self, "critics", tuple(crit))
        given = {c[0]: c for c in self.critic_params}
        full = []
        for name in self.critics:
            if name in given:
                cname, cls, params = given[name]
                if not isinstance(params, CRITIC_PARAMS.get(cls, CriticParams)):
                    raise ConfigError(f"{name}: parameters must be {CRITIC_PARAMS[cls].__name__}")
            else:
                cls = critic_class_name(name)
                if cls not in CRITIC_TYPES:
                    continue          # from_mapping warns; a direct caller gets the same: dropped
                params = CRITIC_PARAMS[cls]()
            full.append((name, cls, params))
        object.__setattr__(self, "critic_params", tuple(full))

    @property
    def acceleration_time(self) -> float:
        """The time the velocity window is projected over: sim_time (standard generator) or sim_period."""
        if self.trajectory_generator_name == GENERATORS[0]:
            return self.sim_time
        return self.sim_period if self.sim_period is not None else 1.0 / self.controller_frequency

    @property
    def desired_linear_vel(self) -> float:
        """The top speed (the closed loop sizes its time limit with it)."""
        return self.kinematics.max_vel_x

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any], *, source: str = "parameters", strict: bool = False,
                     warn: Callable[[str], None] | None = None) -> "DWBParams":
        """From a FollowPath block (flat ``Critic.param`` keys or nested ``Critic: {param: ...}``).

        A critic this port lacks and an unknown key give a warning (``warn``, else a
        ParameterWarning) and are skipped; ``strict`` makes an unknown key an error.
        """
        say = warn or (lambda text: warnings.warn(f"{source}: {text}", ParameterWarning, stacklevel=3))
        flat: dict[str, Any] = {}
        for key, value in values.items():
            if isinstance(value, Mapping) and key not in ("kinematics",):
                for sub, v in value.items():
                    flat[f"{key}.{sub}"] = v
            else:
                flat[key] = value
        kin_names = {f.name for f in fields(KinematicParameters)}
        own = {f.name for f in fields(cls)} - {"kinematics", "critic_params"}
        kin = {k: v for k, v in flat.items() if k in kin_names}
        kwargs = {k: v for k, v in flat.items() if k in own}
        if isinstance(flat.get("kinematics"), KinematicParameters):
            base = {f.name: getattr(flat["kinematics"], f.name) for f in fields(KinematicParameters)}
            kin = base | kin
        names = flat.get("critics", cls.critics)
        if isinstance(names, str):
            names = [names]
        if not isinstance(names, (list, tuple)) or not all(isinstance(c, str) for c in names):
            raise ConfigError(f"{source}: critics must be a list of critic names, got {names!r}")
        if not names:
            raise ConfigError(f"{source}: critics: no critics defined (Nav2 refuses to start without any)")
        given = {c[0]: c for c in flat.get("critic_params", ())}    # a DWBParams' own, as make_controller passes
        critic_params, kept, used = [], [], set(kin) | set(kwargs) | {"kinematics", "critic_params"}
        for name in names:
            sub = {k.split(".", 1)[1]: v for k, v in flat.items() if k.startswith(f"{name}.")}
            used |= {f"{name}.{k}" for k in sub}
            if name in given:
                _, cls_name, base = given[name]
                sub = {f.name: getattr(base, f.name) for f in fields(base)} | sub
                sub.setdefault("class", cls_name)
            cname = critic_class_name(str(sub.pop("class", name)))
            if cname not in CRITIC_TYPES:
                say(f"critics: critic {name!r} ({cname}) is not available here; the controller runs without it")
                continue
            try:
                params = CRITIC_PARAMS[cname].from_mapping(sub, source=f"{source}: {name}")
            except ConfigError:
                if strict:
                    raise
                known = {f.name for f in fields(CRITIC_PARAMS[cname])}
                for k in sorted(set(sub) - known):
                    say(f"{name}.{k}: unknown parameter of {cname}, ignored")
                params = CRITIC_PARAMS[cname].from_mapping({k: v for k, v in sub.items() if k in known},
                                                            source=f"{source}: {name}")
            critic_params.append((name, cname, params))
            kept.append(name)
        for key in sorted(set(flat) - used - {"critics"}):
            if key in _ACCEPTED or key.split(".", 1)[0] in names:
                continue
            if strict:
                raise ConfigError(f"{source}: unknown DWB parameter {key!r}")
            say(f"{key}: unknown DWB parameter, ignored")
        try:
            return cls(kinematics=KinematicParameters(**kin), critics=tuple(kept), critic_params=tuple(critic_params),
                       **{k: v for k, v in kwargs.items() if k != "critics"})
        except ConfigError as exc:
            raise ConfigError(f"{source}: {exc}") from None


def clamp_to_robot(values: Mapping[str, Any], max_linear: float, max_angular: float
                   ) -> tuple[dict[str, Any], list[tuple[str, str]]]:
    """FollowPath values with speeds beyond the robot's clamped: ``(values, [(key, message), ...])``.

    |x| speeds above ``max_linear`` m/s, ``max_vel_theta`` above ``max_angular`` rad/s, and
    any lateral speed (a differential drive has none) are clamped, each with a message.
    """
    out, messages = dict(values), []
    limits = {"max_vel_x": (max_linear, "m/s"), "max_speed_xy": (max_linear, "m/s"),
              "max_vel_theta": (max_angular, "rad/s"), "min_vel_x": (max_linear, "m/s"),
              "max_vel_y": (0.0, "m/s"), "min_vel_y": (0.0, "m/s")}
    for key, (limit, unit) in limits.items():
        v = out.get(key)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or abs(v) <= limit:
            continue
        clamped = math.copysign(limit, v)
        why = "a differential drive has no lateral speed" if key.endswith("_y") else \
            f"beyond the TurtleBot3 Burger's {limit:g} {unit}"
        messages.append((key, f"{v:g} {unit} is {why}; clamped to {clamped:g}"))
        out[key] = clamped
    return out, messages


# --------------------------------------------------------------------------- velocity samples

@njit(cache=True)
def project_velocity(v0, accel, decel, dt, target):
    """dwb_plugins::projectVelocity: v0 moved towards ``target`` by at most accel * dt (decel * dt down)."""
    if v0 < target:
        return min(target, v0 + accel * dt)
    return max(target, v0 + decel * dt)


def velocity_samples(current: float, lo: float, hi: float, acc: float, decel: float, acc_time: float,
                     num_samples: int) -> list[float]:
    """The values OneDVelocityIterator gives: ``num_samples`` evenly spaced over the window
    reachable from ``current`` (clamped to [lo, hi]) within ``acc_time``, with 0 put in where
    the window spans it."""
    project = project_velocity.py_func     # scalars: the Python function, without a kernel call
    current = float(min(max(current, lo), hi))
    v_max = float(project(current, acc, decel, acc_time, hi))
    v_min = float(project(current, acc, decel, acc_time, lo))
    if abs(v_min - v_max) < EPSILON:
        return [v_min]
    inc = (v_max - v_min) / max(1, max(2, num_samples) - 1)
    out, cur, zero_pending = [v_min], v_min, True
    while True:
        if zero_pending and cur < 0.0 < cur + inc and cur + inc <= v_max + EPSILON:
            zero_pending = False
            out.append(0.0)          # the iterator returns 0 once, then the value it skipped to
        else:
            cur += inc
            if cur > v_max + EPSILON:
                return out
            out.append(cur)


def is_valid_speed(kin: KinematicParameters, x, y, theta):
    """KinematicParameters::isValidSpeed on arrays."""
    x, y, theta = (np.asarray(v, dtype=np.float64) for v in (x, y, theta))
    vmag_sq = x * x + y * y
    ok = np.ones(np.broadcast(x, y, theta).shape, dtype=bool)
    if kin.max_speed_xy >= 0.0:
        ok &= ~(vmag_sq > kin.max_speed_xy ** 2 + _FLT_EPS)
    if kin.min_speed_xy >= 0.0 and kin.min_speed_theta >= 0.0:
        ok &= ~((vmag_sq + _FLT_EPS < kin.min_speed_xy ** 2) & (np.abs(theta) + _FLT_EPS < kin.min_speed_theta))
    ok &= ~((vmag_sq == 0.0) & (theta == 0.0))
    return ok


def twist_samples(params: DWBParams, current_velocity, cache: dict | None = None) -> np.ndarray:
    """XYThetaIterator: every valid (x, y, theta) sample, x slowest and theta fastest, (k, 3).

    ``cache`` (a dict the caller keeps) holds the last result by its three sample axes: with
    the standard generator the window (``sim_time`` of acceleration) usually spans the whole
    velocity range, so the samples repeat from cycle to cycle.
    """
    kin, dt = params.kinematics, params.acceleration_time
    lim = kin.limits()
    axes = [velocity_samples(float(current_velocity[i]), lim[i, 0], lim[i, 1], lim[i, 2], lim[i, 3], dt, n)
            for i, n in enumerate((params.vx_samples, params.vy_samples, params.vtheta_samples))]
    key = tuple(tuple(a) for a in axes)
    if cache is not None and cache.get("key") == key:
        return cache["twists"]
    nx, ny, nt = (len(a) for a in axes)
    grid = np.empty((nx * ny * nt, 3))
    grid[:, 0] = np.repeat(axes[0], ny * nt)
    grid[:, 1] = np.tile(np.repeat(axes[1], nt), nx)
    grid[:, 2] = np.tile(axes[2], nx * ny)
    twists = grid[is_valid_speed(kin, grid[:, 0], grid[:, 1], grid[:, 2])]
    if cache is not None:
        twists.flags.writeable = False
        cache.update(key=key, twists=twists)
    return twists


# --------------------------------------------------------------------------- trajectories

@njit(cache=True)
def _rollouts(x0, y0, th0, v0, twists, sim_time, lin_g, ang_g, by_time, time_g, acc, decel, include_last,
              ramp, limit_cmd):
    k = twists.shape[0]
    steps = np.empty(k, np.int64)
    for i in range(k):
        if by_time:
            n = int(math.ceil(sim_time / time_g))
        else:
            vmag = math.hypot(twists[i, 0], twists[i, 1])
            n = int(math.ceil(max(vmag * sim_time / lin_g, abs(twists[i, 2]) * sim_time / ang_g)))
        steps[i] = max(n, 1)
    extra = 2 if include_last else 1
    poses = np.empty((k, steps.max() + extra, 3))
    counts = steps + extra
    dts = np.empty(k)
    cmds = twists.copy()
    half_pi = math.pi / 2.0
    for i in range(k):
        n = steps[i]
        dt = sim_time / n
        dts[i] = dt
        x, y, th = x0, y0, th0
        vx, vy, vth = v0[0], v0[1], v0[2]
        cx, cy, cth = twists[i, 0], twists[i, 1], twists[i, 2]
        poses[i, 0, 0], poses[i, 0, 1], poses[i, 0, 2] = x, y, th
        for j in range(n):
            if ramp:
                vx = project_velocity(vx, acc[0], decel[0], dt, cx)
                vy = project_velocity(vy, acc[1], decel[1], dt, cy)
                vth = project_velocity(vth, acc[2], decel[2], dt, cth)
            else:
                vx, vy, vth = cx, cy, cth
            if j == 0 and limit_cmd:
                cmds[i, 0], cmds[i, 1], cmds[i, 2] = vx, vy, vth
            if vy == 0.0:        # the same sums without the lateral terms (both exactly 0)
                x = x + (vx * math.cos(th)) * dt
                y = y + (vx * math.sin(th)) * dt
            else:
                x = x + (vx * math.cos(th) + vy * math.cos(half_pi + th)) * dt
                y = y + (vx * math.sin(th) + vy * math.sin(half_pi + th)) * dt
            th = th + vth * dt
            poses[i, j + 1, 0], poses[i, j + 1, 1], poses[i, j + 1, 2] = x, y, th
        if include_last:
            poses[i, n + 1, 0], poses[i, n + 1, 1], poses[i, n + 1, 2] = x, y, th
    return poses, counts, dts, cmds


def generate_trajectories(params: DWBParams, pose, velocity, twists: np.ndarray):
    """generateTrajectory for every twist: ``(poses (k, n, 3), counts (k,), dts (k,), commands (k, 3))``.

    Row i holds ``counts[i]`` poses: the start, one per time step, and the last again with
    ``include_last_point``; what follows in the row is undefined (see :func:`padded`). The
    commands are the twists, or the first integrated velocity with ``limit_vel_cmd_in_traj``.
    """
    kin = params.kinematics
    lim = kin.limits()
    tw = np.ascontiguousarray(np.asarray(twists, dtype=np.float64).reshape(-1, 3))
    v0 = np.asarray([float(velocity[0]), float(velocity[1]), float(velocity[2])])
    ramp = params.trajectory_generator_name == GENERATORS[0]
    return _rollouts(float(pose[0]), float(pose[1]), float(pose[2]), v0, tw, params.sim_time,
                     params.linear_granularity, params.angular_granularity, params.discretize_by_time,
                     params.time_granularity, np.ascontiguousarray(lim[:, 2]), np.ascontiguousarray(lim[:, 3]),
                     params.include_last_point, ramp, params.limit_vel_cmd_in_traj)


def padded(poses: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """``poses`` with each row's entries past ``counts`` set to its last pose (for drawing)."""
    last = poses[np.arange(len(counts)), counts - 1]
    beyond = np.arange(poses.shape[1])[None, :] >= counts[:, None]
    return np.where(beyond[:, :, None], last[:, None, :], poses)


# --------------------------------------------------------------------------- plan pruning

@njit(cache=True)
def _transform_bounds(xs, ys, rx, ry, prune_dist, start_thr, end_thr):
    n = xs.size
    prune_point = n
    d = 0.0
    for i in range(n - 1):
        d += math.hypot(xs[i + 1] - xs[i], ys[i + 1] - ys[i])
        if d > prune_dist:
            prune_point = i + 1
            break
    begin = prune_point
    for i in range(prune_point):
        if math.hypot(xs[i] - rx, ys[i] - ry) < start_thr:
            begin = i
            break
    end = n
    for i in range(begin, n):
        if math.hypot(xs[i] - rx, ys[i] - ry) > end_thr:
            end = i
            break
    return begin, end


def transform_plan(plan: np.ndarray, pose, frame: GridFrame, params: DWBParams) -> tuple[int, int]:
    """Humble's DWBLocalPlanner::transformGlobalPlan on a plan already in the cost map's frame:
    ``(begin, end)`` such that ``plan[begin:end]`` is the part handed to the critics and
    ``plan[:begin]`` what ``prune_plan`` removes.

    The search for the robot stops at the first pose more than ``prune_distance`` of path from
    the plan's start (Humble's code; Nav2 from Iron on bounds it by ``forward_prune_distance``); the part kept starts at the first pose nearer the robot than
    half the local cost map's larger side (or ``prune_distance`` with ``prune_plan``, whichever
    is smaller) and ends before the first pose after it farther than that half side (or
    ``forward_prune_distance`` with ``shorten_transformed_plan``), Euclidean distances from
    the robot both. (Humble's code; the anchors hold Nav2 main, whose controller server prunes
    the plan instead.)
    """
    half = max(frame.width, frame.height) * frame.resolution / 2.0
    start_thr = min(half, params.prune_distance) if params.prune_plan else half
    end_thr = min(half, params.forward_prune_distance) if params.shorten_transformed_plan else half
    b, e = _transform_bounds(np.ascontiguousarray(plan[:, 0]), np.ascontiguousarray(plan[:, 1]), float(pose[0]),
                             float(pose[1]), params.prune_distance, start_thr, end_thr)
    return int(b), int(e)


# --------------------------------------------------------------------------- the controller

class DWBLocalPlanner:
    """The DWB controller behind the closed loop's controller interface (see the module docstring).

    ``set_local_costmap(local, footprint)`` (the navigator calls it) gives the rolling local
    cost map the critics read; without one (ground-truth runs) the cost map passed to
    ``reset`` is cut to a window of the local cost map's default size round the robot.

    After each ``command``: ``candidates`` = (legal trajectories' xy (k, n, 2), the chosen one's
    (n, 2)) in the map frame, ``carrot`` the chosen trajectory's end (the navigator's
    collision check looks that far), ``cross_track_error`` (m, robot to the nearest pose of
    the transformed plan), ``remaining_m`` (plan length from that pose), ``scores`` (the
    chosen trajectory's scale x score per critic), ``totals`` (every sample's cost, inf where
    illegal) and ``best`` (the chosen sample's index), ``prepare_failures`` (critics that could
    not prepare), ``mode`` ("follow", "rotate_to_goal", "done") and ``goal_reached``: the
    final rotation within ``yaw_goal_tolerance`` and the robot slower than
    ``trans_stopped_velocity``.
    """

    name = "dwb"
    params_type = DWBParams

    def __init__(self, params: DWBParams | None = None) -> None:
        self.params = params if params is not None else DWBParams()
        if not isinstance(self.params, DWBParams):
            raise ConfigError(f"params must be DWBParams, got {type(self.params).__name__}")
        self.critics = [make_critic(name, cls, cp, self.params) for name, cls, cp in self.params.critic_params]
        self._local = None
        self._twist_cache: dict = {}
        self._footprint: np.ndarray | None = None
        self._costmap = None
        self._plan: np.ndarray | None = None
        self._clear_state()

    def _clear_state(self) -> None:
        self._done = False
        self._at_goal = False
        self._rollouts: tuple | None = None
        self.carrot: tuple[float, float] | None = None
        self.cross_track_error = 0.0
        self.remaining_m = 0.0 if self._plan is None else float(self._arc[-1])
        self.scores: dict[str, float] = {}
        self.totals: np.ndarray | None = None
        self.best: int | None = None
        self.prepare_failures: list[str] = []
        self.mode = "idle"

    @property
    def candidates(self) -> tuple[np.ndarray, np.ndarray] | None:
        """(legal trajectories' xy (k, n, 2), the chosen one's xy (n, 2)) of the last command;
        None before one or after a cycle without a legal trajectory. Made on demand (a copy of
        hundreds of rollouts that only a log needs)."""
        if self._rollouts is None:
            return None
        poses, counts, legal, chosen = self._rollouts
        return padded(poses[legal, :, :2], counts[legal]), chosen

    def set_local_costmap(self, local, footprint=None) -> None:
        """The local cost map (anything with ``cost`` and ``frame``) and the footprint polygon (n, 2)."""
        self._local = local
        self._footprint = None if footprint is None else np.asarray(footprint, dtype=np.float64).reshape(-1, 2)

    @property
    def goal_reached(self) -> bool:
        """In RotateToGoal's rotation phase with the yaw within ``yaw_goal_tolerance`` (this cycle)."""
        return self._done or self._at_goal

    def notify_goal_reached(self) -> None:
        """The goal checker says the goal is reached: every later command is (0, 0)."""
        self._done = True
        self.mode = "done"

    def reset(self, plan_poses, costmap=None) -> None:
        """A new plan (N x 3: x, y, yaw; N x 2 takes the last segment's bearing as the goal yaw):
        the critics and the generator start over (newPathReceived)."""
        poses = np.asarray(plan_poses, dtype=np.float64)
        if poses.ndim != 2 or poses.shape[0] < 1 or poses.shape[1] not in (2, 3):
            raise ValueError(f"plan_poses must be an N x 3 array of (x, y, yaw), got shape {poses.shape}")
        if not np.all(np.isfinite(poses)):
            bad = int(np.argwhere(~np.isfinite(poses))[0, 0])
            raise InvalidPoseError(f"plan pose {bad} is not finite: {poses[bad].tolist()}")
        if poses.shape[1] == 2:
            yaw = np.zeros(len(poses))
            if len(poses) > 1:
                d = np.diff(poses, axis=0)
                yaw[1:] = np.arctan2(d[:, 1], d[:, 0])
                yaw[0] = yaw[1]
            poses = np.column_stack([poses, yaw])
        self._plan = np.ascontiguousarray(poses)
        self._arc = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(poses[:, 0]), np.diff(poses[:, 1])))])
        self._costmap = costmap
        for c in self.critics:
            c.reset()
        self._clear_state()

    def _local_map(self, x: float, y: float) -> tuple[np.ndarray, GridFrame]:
        if self._local is not None:
            return self._local.cost, self._local.frame
        if self._costmap is None:
            raise ConfigError("DWB needs a cost map: pass costmap= to reset() or call set_local_costmap()")
        from .layers import LOCAL_COSTMAP

        f = self._costmap.frame
        half_w = int(round(LOCAL_COSTMAP.width / f.resolution)) // 2
        half_h = int(round(LOCAL_COSTMAP.height / f.resolution)) // 2
        r, c = f.world_to_cell(x, y)
        r0, r1 = max(0, r - half_h), min(f.height, r + half_h)
        c0, c1 = max(0, c - half_w), min(f.width, c + half_w)
        if r1 <= r0 or c1 <= c0:
            raise InvalidPoseError(f"robot at ({x:.2f}, {y:.2f}) is off the cost map")
        frame = GridFrame(c1 - c0, r1 - r0, f.resolution, f.origin_x + c0 * f.resolution,
                          f.origin_y + r0 * f.resolution)
        return np.ascontiguousarray(self._costmap.cost[r0:r1, c0:c1]), frame

    def command(self, pose, velocity, t: float) -> tuple[float, float]:
        """Velocity command (v m/s, w rad/s) for the robot at ``pose`` moving at ``velocity``
        (v, w) at time ``t``; raises NoValidControl when no trajectory is legal."""
        if self._plan is None:
            raise RuntimeError("DWBLocalPlanner.command() called before reset(plan_poses)")
        x, y, yaw = float(pose[0]), float(pose[1]), float(pose[2])
        vel = np.array([float(velocity[0]), 0.0, float(velocity[1])])
        if not all(math.isfinite(q) for q in (x, y, yaw, vel[0], vel[2], float(t))):
            raise InvalidPoseError(f"robot state is not finite: pose {pose!r}, velocity {velocity!r}, t {t!r}")
        if self._done:
            return 0.0, 0.0
        p = self.params
        cost, frame = self._local_map(x, y)
        begin, end = transform_plan(self._plan, (x, y), frame, p)
        if p.prune_plan and begin > 0:
            self._plan, self._arc = self._plan[begin:], self._arc[begin:]
            end -= begin
            begin = 0
        plan = self._plan[begin:end]
        if len(plan) == 0:
            raise NoValidControl("DWB: the transformed plan has 0 poses (the robot is far from the plan)")
        goal = self._plan[-1]
        d = np.hypot(plan[:, 0] - x, plan[:, 1] - y)
        i = int(np.argmin(d))
        self.cross_track_error = float(d[i])
        self.remaining_m = float(self._arc[-1] - self._arc[begin + i])
        ctx = _Context((x, y, yaw), vel, goal, plan, cost, frame, self._footprint, float(t))
        self.prepare_failures = [c.name for c in self.critics if not c.prepare(ctx)]

        twists = twist_samples(p, vel, self._twist_cache)
        poses, counts, dts, cmds = generate_trajectories(p, (x, y, yaw), vel, twists)
        batch = (poses, counts, cmds, dts, p.include_last_point)
        total = np.zeros(len(cmds))
        illegal = np.zeros(len(cmds), dtype=np.int64)
        weighted, flagged = [], []
        for c in self.critics:
            scale = c.scale_for(ctx)
            if scale == 0.0:
                weighted.append(None)
                continue
            raw, bad = c.score(ctx, batch)
            flagged.append((c.name, bad))
            illegal |= bad
            weighted.append(raw * scale)
            total += raw * scale
        legal = illegal == 0
        rotating = any(getattr(c, "rotating", False) for c in self.critics)
        self.mode = "rotate_to_goal" if rotating else "follow"
        if not legal.any():
            for c in self.critics:
                c.debrief((0.0, 0.0, 0.0), ctx)
            self._rollouts, self.carrot, self.scores = None, None, {}
            self.totals, self.best = np.full(len(cmds), np.inf), None
            detail = ", ".join(f"{n}: {k}" for n, k in _illegal_tally(flagged))
            raise NoValidControl(f"DWB: no legal trajectory among {len(cmds)} ({detail})")
        self.totals = np.where(legal, total, np.inf)
        best = int(np.argmin(self.totals))      # the first of the lowest, as the C++ keeps a strictly better one
        self.best = best
        cmd = cmds[best]
        for c in self.critics:
            c.debrief((float(cmd[0]), float(cmd[1]), float(cmd[2])), ctx)
        self.scores = {c.name: float(w[best]) for c, w in zip(self.critics, weighted) if w is not None}
        chosen = poses[best, :counts[best], :2]
        self._rollouts = (poses, counts, legal, chosen)
        self.carrot = (float(chosen[-1, 0]), float(chosen[-1, 1]))
        self._at_goal = rotating and abs(float(shortest_angular_distance(yaw, goal[2]))) <= p.yaw_goal_tolerance
        return float(cmd[0]), float(cmd[2])



def _illegal_tally(flagged) -> list[tuple[str, int]]:
    """IllegalTrajectoryTracker's counts: each trajectory charged to the first critic that refused it."""
    seen = np.zeros(len(flagged[0][1]) if flagged else 0, dtype=bool)
    tally: dict[str, int] = {}
    for name, bad in flagged:
        newly = (bad != 0) & ~seen
        for code in np.unique(bad[newly]):
            tally[f"{name}/{ILLEGAL_REASONS[int(code)]}"] = int(np.count_nonzero(bad[newly] == code))
        seen |= newly
    return sorted(tally.items(), key=lambda kv: -kv[1])
