"""Nav2's MPPI controller (nav2_mppi_controller) for the differential-drive TurtleBot3 Burger.

Each control cycle (Nav2's Optimizer::evalControl):

1. *prepare*: the robot's speed predicted one controller period towards the last command
   (clamped by the acceleration limits; ``open_loop`` takes the last command itself), the path
   pruned to ``prune_distance`` ahead of the robot (the controller server's path handler on
   Nav2 main; here the controller does it, see :class:`PathPruner`);
2. ``iteration_count`` times: the first control pinned to the current speed (``shift``) or
   clamped to what one controller period allows; ``batch_size`` noised control sequences =
   the optimal sequence + N(0, vx_std / wz_std) noise of ``time_steps`` steps (regenerated
   each iteration with ``regenerate_noises``, else drawn once per reset), rolled out by the
   DiffDrive motion model (acceleration limits ``ax_max`` / ``ax_min`` / ``az_max`` per
   ``model_dt``, optional input delays) and integrated to poses; the critics score them; the
   sequence becomes the softmax-weighted mean (``temperature``, plus ``gamma``'s control cost
   term), smoothed by the Savitzky-Golay filter and clamped to the velocity and acceleration limits;
3. the optimal trajectory is checked by the trajectory validator (INSCRIBED / LETHAL cells
   within ``collision_lookahead_time``); a failed check or every trajectory colliding resets
   the optimizer and retries, up to ``retry_attempt_limit`` times, then the cycle fails
   (:class:`MPPIFailure`);
4. the command is the sequence's first (or, when shifting, second) control; with
   ``controller_frequency`` equal to ``1 / model_dt`` the sequence is shifted one step.

Batches are (batch_size, time_steps) float32 arrays, as Nav2's Eigen arrays; the sequential
parts (the motion model's clamps, the cost-map look-ups) are numba kernels. Only the DiffDrive
motion model is simulated (no ``vy``: Omni and Ackermann models are not ported).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, fields
from types import MappingProxyType
from typing import Any, Callable, Mapping

import numpy as np

from ..map.costmap import INSCRIBED, LETHAL
from ..errors import ConfigError, InvalidPoseError
from ..kernels import njit
from .path_handler import closest_point, first_after_integrated_distance
from .mppi_critics import CRITICS, ConstraintCriticParams, CostCriticParams, CriticData, GoalAngleCriticParams, GoalCriticParams, ObstaclesCriticParams, PathAlignCriticParams, PathAngleCriticParams, PathFollowCriticParams, PreferForwardCriticParams, TwirlingCriticParams, VelocityDeadbandCriticParams, cells_cost, check_fields, footprint_cost, from_mapping_of, score_path_angle

__all__ = ["MPPIController", "MPPIFailure", "MPPIOptimizer", "MPPIParams", "PathPruner",
           "TrajectoryValidatorParams", "savitzky_golay", "clamp_velocity_by_accel", "fill_normal", "rng_state"]

#: main's bringup file (nav2_bringup/params/nav2_params.yaml, FollowPath.critics)
MAIN_CRITICS = ("ConstraintCritic", "CostCritic", "GoalCritic", "GoalAngleCritic", "PathAlignCritic",
                "PathFollowCritic", "PathAngleCritic", "PreferForwardCritic")
_DIFF_DRIVE = "mppi::DiffDriveMotionModel"
_EPS = 1e-6
#: keys of the FollowPath block that drive ROS visualisation / publishing only (accepted, unused)
_ROS_ONLY = frozenset({"plugin", "visualize", "critic_index_to_visualize", "publish_optimal_trajectory",
                       "TrajectoryVisualizer"})
_MAX_CANDIDATES = 32


class MPPIFailure(RuntimeError):
    """No valid control after ``retry_attempt_limit`` soft resets (Nav2's NoValidControl)."""


@dataclass(frozen=True)
class TrajectoryValidatorParams:
    """mppi::DefaultOptimalTrajectoryValidator (``FollowPath.TrajectoryValidator``)."""

    collision_lookahead_time: float = 2.0
    consider_footprint: bool = False

    def __post_init__(self) -> None:
        check_fields(self, {"collision_lookahead_time": (0.0, None, False)}, bools=frozenset({"consider_footprint"}))

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any], *, source: str = "parameters") -> "TrajectoryValidatorParams":
        values = dict(values)
        plugin = values.pop("plugin", "mppi::DefaultOptimalTrajectoryValidator")
        if plugin != "mppi::DefaultOptimalTrajectoryValidator":
            raise ConfigError(f"{source}: plugin {plugin!r} is not available; use "
                              "mppi::DefaultOptimalTrajectoryValidator")
        return from_mapping_of(cls, values, source)


_CRITIC_FIELDS = tuple(CRITICS)
_INTS = frozenset({"iteration_count", "batch_size", "time_steps", "retry_attempt_limit", "sgf_order", "seed"})
_BOOLS = frozenset({"regenerate_noises", "open_loop", "clamp_raw_controls"})
_RANGES = MappingProxyType({
    "controller_frequency": (0.0, None, False),
    "iteration_count": (1, None, True), "batch_size": (1, None, True), "time_steps": (2, None, True),
    "model_dt": (0.0, None, False),
    "model_delay_vx": (0.0, None, True), "model_delay_vy": (0.0, None, True), "model_delay_wz": (0.0, None, True),
    "vx_std": (0.0, None, False), "vy_std": (0.0, None, True), "wz_std": (0.0, None, True),
    "vx_max": (-math.inf, None, False), "vx_min": (-math.inf, None, False), "vy_max": (0.0, None, True),
    "wz_max": (0.0, None, True),
    "ax_max": (-math.inf, None, False), "ax_min": (-math.inf, None, False),
    "ay_max": (-math.inf, None, False), "ay_min": (-math.inf, None, False), "az_max": (0.0, None, True),
    "temperature": (0.0, None, False), "gamma": (0.0, None, True),
    "retry_attempt_limit": (0, None, True), "sgf_order": (1, 2, True), "seed": (0, None, True),
    "prune_distance": (0.0, None, False), "max_robot_pose_search_dist": (0.0, None, False),
})


@dataclass(frozen=True)
class MPPIParams:
    """nav2_mppi_controller parameters (FollowPath's names), Nav2 main's source defaults.

    Differences from Nav2's defaults: ``vx_max`` / ``vx_min`` are Nav2's 0.5 / -0.35 m/s clamped
    to the Burger's 0.22 m/s; ``critics`` defaults to main's bringup list (Nav2's default is
    empty, which optimises nothing). Critic namespaces are fields named as in Nav2
    (``CostCritic`` ...), as is ``TrajectoryValidator``. From the controller server:
    ``controller_frequency`` (its period vs ``model_dt`` decides the sequence shift) and
    the path handler's ``prune_distance`` / ``max_robot_pose_search_dist`` (None: half the
    local cost map's larger side, Nav2's default). ``seed`` (not in Nav2) seeds the noise.
    ``motion_model`` names the namespace whose plugin must be mppi::DiffDriveMotionModel.
    """

    controller_frequency: float = 20.0
    motion_model: str = "diff_drive"
    critics: tuple[str, ...] = MAIN_CRITICS
    iteration_count: int = 1
    batch_size: int = 1000
    time_steps: int = 56
    model_dt: float = 0.05
    model_delay_vx: float = 0.0
    model_delay_vy: float = 0.0
    model_delay_wz: float = 0.0
    clamp_raw_controls: bool = False
    vx_std: float = 0.2
    vy_std: float = 0.2
    wz_std: float = 0.4
    vx_max: float = 0.22
    vx_min: float = -0.22
    vy_max: float = 0.5
    wz_max: float = 1.9
    ax_max: float = 3.0
    ax_min: float = -3.0
    ay_max: float = 3.0
    ay_min: float = -3.0
    az_max: float = 3.5
    temperature: float = 0.3
    gamma: float = 0.015
    retry_attempt_limit: int = 1
    regenerate_noises: bool = False
    open_loop: bool = False
    sgf_order: int = 2
    seed: int = 0
    prune_distance: float = 2.0
    max_robot_pose_search_dist: float | None = None
    TrajectoryValidator: TrajectoryValidatorParams = TrajectoryValidatorParams()
    ConstraintCritic: ConstraintCriticParams = ConstraintCriticParams()
    CostCritic: CostCriticParams = CostCriticParams()
    GoalCritic: GoalCriticParams = GoalCriticParams()
    GoalAngleCritic: GoalAngleCriticParams = GoalAngleCriticParams()
    ObstaclesCritic: ObstaclesCriticParams = ObstaclesCriticParams()
    PathAlignCritic: PathAlignCriticParams = PathAlignCriticParams()
    PathAngleCritic: PathAngleCriticParams = PathAngleCriticParams()
    PathFollowCritic: PathFollowCriticParams = PathFollowCriticParams()
    PreferForwardCritic: PreferForwardCriticParams = PreferForwardCriticParams()
    TwirlingCritic: TwirlingCriticParams = TwirlingCriticParams()
    VelocityDeadbandCritic: VelocityDeadbandCriticParams = VelocityDeadbandCriticParams()

    def __post_init__(self) -> None:
        ranges = dict(_RANGES)
        if self.max_robot_pose_search_dist is None:
            ranges.pop("max_robot_pose_search_dist")
        check_fields(self, ranges, _INTS, _BOOLS, frozenset({"motion_model"}))
        crit = self.critics
        if isinstance(crit, str) or not all(isinstance(c, str) for c in crit):
            raise ConfigError(f"critics must be a list of critic names, got {crit!r}")
        for c in crit:
            if c not in CRITICS:
                raise ConfigError(f"critics: unknown critic {c!r} (known: {', '.join(CRITICS)})")
        object.__setattr__(self, "critics", tuple(crit))
        if self.vx_max < self.vx_min:
            raise ConfigError(f"vx_max ({self.vx_max:g}) must be >= vx_min ({self.vx_min:g})")
        period = 1.0 / self.controller_frequency
        if period > self.model_dt + _EPS:
            raise ConfigError(f"controller_frequency {self.controller_frequency:g} Hz: its period {period:g} s is "
                              f"longer than model_dt {self.model_dt:g} s; set model_dt to the controller period "
                              "(Nav2 refuses this too)")
        for name, cls in (("TrajectoryValidator", TrajectoryValidatorParams),
                          *((n, CRITICS[n][0]) for n in _CRITIC_FIELDS)):
            if not isinstance(getattr(self, name), cls):
                raise ConfigError(f"{name} must be {cls.__name__}, got {getattr(self, name)!r}")

    @property
    def desired_linear_vel(self) -> float:
        """The top forward speed (the loop's time budget reads this name)."""
        return self.vx_max

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any], *, source: str = "parameters",
                     strict: bool = False) -> "MPPIParams":
        """From a FollowPath block: flat keys plus the critic / validator / motion-model namespaces
        as nested mappings. Visualisation keys are accepted and unused; other unknown keys are
        ignored unless ``strict``."""
        if not isinstance(values, Mapping):
            raise ConfigError(f"{source}: expected a mapping of MPPI parameters, got {values!r}")
        names = {f.name for f in fields(cls)}
        model = values.get("motion_model", cls.motion_model)
        kwargs: dict[str, Any] = {}
        for key, value in values.items():
            if key == model and isinstance(value, Mapping):
                plugin = value.get("plugin", _DIFF_DRIVE)
                if plugin != _DIFF_DRIVE:
                    raise ConfigError(f"{source}: {key}.plugin {plugin!r}: only {_DIFF_DRIVE} is simulated "
                                      "(the TurtleBot3 Burger is a differential drive)")
                continue
            if key in _ROS_ONLY:
                continue
            if key not in names:
                if strict:
                    raise ConfigError(f"{source}: unknown MPPI parameter {key!r}")
                continue
            if key == "TrajectoryValidator":
                value = value if isinstance(value, TrajectoryValidatorParams) else \
                    TrajectoryValidatorParams.from_mapping(value, source=f"{source}: {key}")
            elif key in CRITICS and not isinstance(value, CRITICS[key][0]):
                value = CRITICS[key][0].from_mapping(value, source=f"{source}: {key}")
            elif key == "critics" and isinstance(value, list):
                value = tuple(value)
            kwargs[key] = value
        if model != cls.motion_model and model not in values:
            raise ConfigError(f"{source}: motion_model {model!r} has no namespace declaring its plugin "
                              f"(add {model}: {{plugin: \"{_DIFF_DRIVE}\"}})")
        try:
            return cls(**kwargs)
        except ConfigError as exc:
            raise ConfigError(f"{source}: {exc}") from None


def drive_limits_clamped(values: Mapping[str, Any], max_linear: float, max_angular: float,
                         warn: Callable[[str, str], None]) -> dict[str, Any]:
    """``values`` (a FollowPath block) with vx_max / vx_min / wz_max inside the robot's limits,
    ``warn(key, text)`` for each one clamped and for a sampling std beyond the clamped range."""
    out = dict(values)
    for key, limit, unit in (("vx_max", max_linear, "m/s"), ("vx_min", -max_linear, "m/s"),
                             ("wz_max", max_angular, "rad/s")):
        v = out.get(key, getattr(MPPIParams, key))
        if isinstance(v, (int, float)) and not isinstance(v, bool) and abs(v) > abs(limit) and key in out:
            warn(key, f"{v:g} {unit} is beyond the TurtleBot3 Burger's {abs(limit):g} {unit}; clamped to {limit:g}")
            out[key] = limit
    for std, lim_keys in (("vx_std", ("vx_max", "vx_min")), ("wz_std", ("wz_max",))):
        s = out.get(std, getattr(MPPIParams, std))
        span = max(abs(float(out.get(k, getattr(MPPIParams, k)))) for k in lim_keys)
        if isinstance(s, (int, float)) and not isinstance(s, bool) and s > span:
            warn(std, f"sampling std {s:g} exceeds the clamped velocity range (+-{span:g}); kept as given, "
                      "most samples will be clipped by the limits")
    return out


# --------------------------------------------------------------------------- small utilities

@njit(cache=True)
def clamp_velocity_by_accel(last, cur, min_delta, max_delta):
    """Nav2's utils::clampVelocityByAccel: ``max_delta`` speeds up, ``min_delta`` (<= 0) slows down,
    forwards or in reverse."""
    if last >= 0:
        return min(last + max_delta, max(cur, last + min_delta))
    return min(last - min_delta, max(cur, last - max_delta))


_SGF = {1: np.full(9, 1.0 / 9.0, np.float32),
        2: (np.array([-21.0, 14.0, 39.0, 54.0, 59.0, 54.0, 39.0, 14.0, -21.0]) / 231.0).astype(np.float32)}


def savitzky_golay(seq: np.ndarray, history: np.ndarray, order: int) -> np.ndarray:
    """Nav2's savitskyGolayFilter on one axis: a 9-point window over the 4 previous commands and
    the sequence (its last point repeated past the end); the last point is left as it is. Sequences
    with fewer than 21 points are not smoothed."""
    n = seq.size - 1
    if n < 20:
        return seq
    ext = np.concatenate([history.astype(np.float32), seq, np.repeat(seq[-1:], 4)])
    out = seq.copy()
    out[:n] = np.convolve(ext, _SGF[order][::-1], mode="valid")[:n]
    return out


class PathPruner:
    """The controller server's path handling that MPPI relies on (Nav2 main's FeasiblePathHandler,
    without its inversion / rotation options): the closest plan pose to the robot, searched among
    the poses within ``max_search`` metres of path from the previous closest one (so progress
    never jumps back across a self-crossing plan), and the plan from there to the first pose
    beyond ``prune_distance`` metres of path (exclusive)."""

    def __init__(self, poses: np.ndarray, prune_distance: float, max_search: float):
        self.poses = np.asarray(poses, dtype=np.float64)
        self.prune_distance, self.max_search = prune_distance, max_search
        self.closest = 0

    def prune(self, x: float, y: float) -> tuple[int, int]:
        """(closest, end) indices of the local plan for the robot at (x, y)."""
        xy = self.poses[:, :2]
        upper = first_after_integrated_distance(xy, self.closest, len(xy), self.max_search)
        self.closest = closest_point(xy, self.closest, upper, x, y)
        return self.closest, first_after_integrated_distance(xy, self.closest, len(xy), self.prune_distance)


# --------------------------------------------------------------------------- noise

_M64 = (1 << 64) - 1


def rng_state(seed: int) -> np.ndarray:
    """The four 64-bit words of a xoshiro256++ generator seeded from ``seed`` by SplitMix64
    (the seeding its authors recommend)."""
    s, out = int(seed) & _M64, []
    for _ in range(4):
        s = (s + 0x9E3779B97F4A7C15) & _M64
        z = s
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & _M64
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & _M64
        out.append(z ^ (z >> 31))
    return np.array(out, np.uint64)


def _ziggurat_tables(n: int = 256, r: float = 3.6541528853610088, v: float = 4.92867323399e-3):
    """Layer edges x_0 > x_1 = r > ... > x_n = 0 of the normal density's ziggurat (Marsaglia and
    Tsang's 256 layers of area ``v``; x_0 = v / f(r) is the base strip's width with its tail)
    and the ratios x_(i+1) / x_i under which a point is inside without evaluating the density."""
    x = np.zeros(n + 1)
    x[0], x[1] = v / math.exp(-0.5 * r * r), r
    for i in range(1, n - 1):
        x[i + 1] = math.sqrt(-2.0 * math.log(v / x[i] + math.exp(-0.5 * x[i] * x[i])))
    ratio = x[1:] / x[:-1]
    x.setflags(write=False)
    ratio.setflags(write=False)
    return x, ratio


_ZIG_X, _ZIG_RATIO = _ziggurat_tables()
_ZIG_X32, _ZIG_RATIO32 = _ZIG_X.astype(np.float32), _ZIG_RATIO.astype(np.float32)
_U = np.uint64
_TO_UNIT = 1.0 / 9007199254740992.0       # 2^-53


@njit(cache=True, inline="always")
def _rotl(x, k):
    return (x << _U(k)) | (x >> _U(64 - k))


@njit(cache=True, inline="always")
def _next_u64(s):
    """xoshiro256++ (Blackman and Vigna): the next 64 random bits; ``s`` is the state, in place."""
    s0, s1, s2, s3 = s[0], s[1], s[2], s[3]
    out = _rotl(s0 + s3, 23) + s0
    t = s1 << _U(17)
    s2 ^= s0
    s3 ^= s1
    s1 ^= s2
    s0 ^= s3
    s2 ^= t
    s3 = _rotl(s3, 45)
    s[0], s[1], s[2], s[3] = s0, s1, s2, s3
    return out


@njit(cache=True, inline="always")
def _unit(z):
    """A uniform double in (0, 1) from the top 53 bits of ``z``."""
    return (np.float64(z >> _U(11)) + 0.5) * _TO_UNIT


@njit(cache=True)
def _slow_normal(s, i, u):
    """The ziggurat's rare branches for layer ``i`` and abscissa ``u`` in (-1, 1) outside the
    layer's rectangle: the tail beyond r (Marsaglia's method) or the wedge's density test (a
    new layer and abscissa from fresh bits when it fails)."""
    x, ratio = _ZIG_X, _ZIG_RATIO
    r = x[1]
    while True:
        if abs(u) < ratio[i]:
            return u * x[i]
        if i == 0:
            while True:
                a = math.log(_unit(_next_u64(s))) / r
                b = math.log(_unit(_next_u64(s)))
                if -2.0 * b >= a * a:
                    return a - r if u < 0.0 else r - a
        val = u * x[i]
        f0 = math.exp(-0.5 * (x[i] * x[i] - val * val))
        f1 = math.exp(-0.5 * (x[i + 1] * x[i + 1] - val * val))
        if f1 + _unit(_next_u64(s)) * (f0 - f1) < 1.0:
            return val
        z = _next_u64(s)
        i = np.int64(z & _U(255))
        u = 2.0 * _unit(z) - 1.0


@njit(cache=True)
def fill_normal(state, out, std):
    """``out`` (float32, any shape) filled with N(0, ``std``) draws of the ziggurat method
    (Marsaglia and Tsang's 256 layers, Doornik's layer bits apart from the abscissa's, exact
    wedge and tail tests). Each 64 random bits of the xoshiro256++ generator ``state``
    (advanced in place) give two draws, 8 bits of layer and 24 of signed abscissa each, as
    float32 needs; the rare draws outside a layer's rectangle take fresh bits in float64."""
    x32, ratio32 = _ZIG_X32, _ZIG_RATIO32
    flat = out.reshape(-1)
    n = flat.size
    s = state.copy()
    k = 0
    scale = np.float32(1.0 / 8388608.0)          # 2^-23
    one = np.float32(1.0)
    mask = _U(0xFFFFFFFF)
    while k < n:
        z = _next_u64(s)
        for half in range(2):
            w = (z >> _U(32 * half)) & mask
            i = np.int64(w & _U(255))
            u = np.float32(w >> _U(8)) * scale - one
            if abs(u) < ratio32[i]:
                val = u * x32[i]
            else:
                val = np.float32(_slow_normal(s, i, np.float64(u)))
            if k < n:
                flat[k] = val * std
                k += 1
    state[:] = s


# --------------------------------------------------------------------------- kernels

@njit(cache=True)
def _predict(vx, wz, cvx, cwz, dt, ax_max, ax_min, az_max, clamp_raw):
    """DiffDrive MotionModel::predict: each step's velocity is the previous step's control
    clamped to what the acceleration limits allow in ``dt`` (speeding up / slowing down, forwards
    or in reverse); column 0 holds the initial speed."""
    b, t = vx.shape
    dmax, dmin, dw = dt * ax_max, dt * ax_min, dt * az_max
    for r in range(b):
        p, pw = vx[r, 0], wz[r, 0]
        for i in range(1, t):
            if p > 0:
                lo, hi = p + dmin, p + dmax
            else:
                lo, hi = p - dmax, p - dmin
            p = min(max(cvx[r, i - 1], lo), hi)
            pw = min(max(cwz[r, i - 1], pw - dw), pw + dw)
            vx[r, i] = p
            wz[r, i] = pw
            if clamp_raw:
                cvx[r, i - 1] = p
                cwz[r, i - 1] = pw


@njit(cache=True)
def _noised_rollout(noise_vx, noise_wz, seq_vx, seq_wz, v0, w0, dt, ax_max, ax_min, az_max, cvx, cwz, vx, wz,
                    yaw0, out_yaw, prev_yaw, vmax, vmin, dvx, dwz, sums):
    """In one pass over the batch: the noised controls (noise + sequence), their DiffDrive rollout
    (:func:`_predict`), the yaws it integrates to (:func:`_accumulate_yaw`) and, per trajectory,
    the velocity sums the critics read (``CriticData.velocity_sums``: excess beyond [vmin, vmax],
    reverse speed, |wz|, shortfall below the deadband (dvx, dwz)) and the control cost's sums
    of (noised - sequence) * sequence for vx and wz (rows 4 and 5 of ``sums``)."""
    b, t = vx.shape
    dmax, dmin, dw = dt * ax_max, dt * ax_min, dt * az_max
    zero = np.float32(0.0)
    for r in range(b):
        p, pw = v0, w0
        vx[r, 0], wz[r, 0] = p, pw
        yaw = yaw0
        o = bk = sp = de = gv = gw = zero
        for i in range(t):
            sv, sw = seq_vx[i], seq_wz[i]
            c = noise_vx[r, i] + sv
            cw = noise_wz[r, i] + sw
            cvx[r, i], cwz[r, i] = c, cw
            gv += (c - sv) * sv
            gw += (cw - sw) * sw
            prev_yaw[r, i] = yaw
            yaw += pw * dt
            out_yaw[r, i] = yaw
            o += max(p - vmax, zero) + max(vmin - p, zero)
            bk += max(-p, zero)
            sp += abs(pw)
            de += max(dvx - abs(p), zero) + max(dwz - abs(pw), zero)
            if i + 1 < t:
                if p > 0:
                    lo, hi = p + dmin, p + dmax
                else:
                    lo, hi = p - dmax, p - dmin
                p = min(max(c, lo), hi)
                pw = min(max(cw, pw - dw), pw + dw)
                vx[r, i + 1] = p
                wz[r, i + 1] = pw
        sums[0, r], sums[1, r], sums[2, r], sums[3, r] = o, bk, sp, de
        sums[4, r], sums[5, r] = gv, gw


@njit(cache=True)
def _accumulate_yaw(wz, yaw0, dt, out_yaw, prev_yaw):
    """yaw_i = yaw_(i-1) + wz_i dt from the robot's yaw; ``prev_yaw`` the yaw each step starts from."""
    b, t = wz.shape
    for r in range(b):
        yaw = yaw0
        for i in range(t):
            prev_yaw[r, i] = yaw
            yaw += wz[r, i] * dt
            out_yaw[r, i] = yaw


@njit(cache=True)
def _accumulate_xy(vx, cos_prev, sin_prev, x0, y0, dt, out_x, out_y):
    """x_i = x_(i-1) + vx_i cos(yaw_(i-1)) dt (and y), from the robot's position."""
    b, t = vx.shape
    for r in range(b):
        x, y = x0, y0
        for i in range(t):
            x += vx[r, i] * cos_prev[r, i] * dt
            y += vx[r, i] * sin_prev[r, i] * dt
            out_x[r, i], out_y[r, i] = x, y


def _integrate(vx, wz, x0, y0, yaw0, dt, out_x, out_y, out_yaw, work=None):
    """integrateStateVelocities: yaw_i = yaw_(i-1) + wz_i dt; x_i = x_(i-1) + vx_i cos(yaw_(i-1)) dt
    (yaw_(-1) the robot's), in float32 as Nav2's Eigen arrays (cos / sin by numpy's SIMD loops).
    ``work``: three scratch arrays of the batch's shape (allocated when None)."""
    f32 = np.float32
    prev, c, s = work if work is not None else (np.empty_like(out_yaw) for _ in range(3))
    _accumulate_yaw(wz, f32(yaw0), f32(dt), out_yaw, prev)
    np.cos(prev, out=c)
    np.sin(prev, out=s)
    _accumulate_xy(vx, c, s, f32(x0), f32(y0), f32(dt), out_x, out_y)


def integrate(vx: np.ndarray, wz: np.ndarray, pose, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Poses (x, y, yaw) of velocity rollouts ``vx``/``wz`` (B, T) from ``pose``; see :func:`_integrate`."""
    vx = np.ascontiguousarray(np.atleast_2d(vx), np.float32)
    wz = np.ascontiguousarray(np.atleast_2d(wz), np.float32)
    out = [np.empty_like(vx) for _ in range(3)]
    _integrate(vx, wz, float(pose[0]), float(pose[1]), float(pose[2]), float(dt), *out)
    return out[0], out[1], out[2]


def delay_shift(vel: np.ndarray, offset: int, history: np.ndarray) -> None:
    """MotionModel::applyDelayShift on one axis, in place: columns move right by ``offset - 1``
    and columns 1 .. offset-1 replay the last commands sent (``history``, oldest first)."""
    cols = vel.shape[1]
    if offset == 0 or cols == 0:
        return
    for k in range(cols - offset if offset < cols else 0, 0, -1):
        vel[:, offset + k - 1] = vel[:, k]
    for j in range(1, min(offset, cols)):
        vel[:, j] = history[j]


@njit(cache=True)
def _constrain_sequence(vx, wz, v_last, w_last, first_dt, dt, vx_min, vx_max, wz_max, ax_min, ax_max, az_max):
    """applyControlSequenceConstraints on the (T,) sequence in place (see MPPIOptimizer.apply_constraints)."""
    step = first_dt
    for i in range(vx.size):
        if i == 1:
            step = dt
        v = clamp_velocity_by_accel(v_last, min(vx_max, max(vx[i], vx_min)), step * ax_min, step * ax_max)
        w = clamp_velocity_by_accel(w_last, min(wz_max, max(wz[i], -wz_max)), -step * az_max, step * az_max)
        vx[i], wz[i] = v, w
        v_last, w_last = v, w


@njit(cache=True)
def _add_control_costs(costs, cvx, cwz, seq_vx, seq_wz, g_vx, g_wz):
    """costs += gamma / std^2 * sum((noised - sequence) * sequence) for vx and wz (MPPI's control
    cost term), in one pass."""
    b, t = cvx.shape
    for r in range(b):
        a = np.float32(0.0)
        c = np.float32(0.0)
        for i in range(t):
            a += (cvx[r, i] - seq_vx[i]) * seq_vx[i]
            c += (cwz[r, i] - seq_wz[i]) * seq_wz[i]
        costs[r] += g_vx * a + g_wz * c


def _steps(delay: float, dt: float) -> int:
    return 0 if delay <= 0.0 or dt <= 0.0 else int(math.floor(delay / dt + 0.5))


# --------------------------------------------------------------------------- optimizer

class MPPIOptimizer:
    """Nav2's mppi::Optimizer for the DiffDrive model: state, noise, rollouts, critics and the
    softmax update (see the module docstring). Arrays are float32, shaped (batch_size, time_steps)."""

    def __init__(self, params: MPPIParams = MPPIParams(), *, on_warning: Callable[[str], None] | None = None):
        self.params = p = params
        warn = on_warning or (lambda text: warnings.warn(text, stacklevel=3))
        self.ax_max, self.ax_min = abs(p.ax_max), p.ax_min
        if p.ax_min > 0.0:
            self.ax_min = -p.ax_min
            warn("MPPI: the sign of ax_min is incorrect, consider setting it negative (used negated)")
        self.az_max = p.az_max
        self.vx_max, self.vx_min, self.wz_max = p.vx_max, p.vx_min, p.wz_max
        self.model_dt = p.model_dt
        self.controller_period = float(np.float32(1.0 / p.controller_frequency))
        period = 1.0 / p.controller_frequency
        self.shift = abs(period - p.model_dt) < _EPS
        if not self.shift:
            warn("MPPI: controller period is less than model_dt, consider setting it equal")
        self.path_angle_mode = p.PathAngleCritic.mode
        if abs(p.vx_min) < 1e-6 and self.path_angle_mode == 1:
            self.path_angle_mode = 0
            warn("MPPI: PathAngleCritic mode 1 (no directional preference) but vx_min is 0 (no reversing); "
                 "using forward preference")
        self.offsets = (_steps(p.model_delay_vx, p.model_dt), _steps(p.model_delay_wz, p.model_dt))
        self.validator_steps = min(int(np.float32(p.TrajectoryValidator.collision_lookahead_time) /
                                       np.float32(p.model_dt)), p.time_steps)
        self.rng_state = rng_state(p.seed)
        self._fallbacks = 0
        self.speed = (0.0, 0.0)
        self.vx = None
        self.noise_vx = None
        self.rollout_sums = None
        self._control_dots = None
        self.reset()

    # -- state ------------------------------------------------------------------
    def reset(self) -> None:
        """Zero the state, the control sequence and its history, the last command and the costs
        (in place: a cycle's critic data keeps pointing at them); new noise."""
        p = self.params
        b, t = p.batch_size, p.time_steps
        if getattr(self, "vx", None) is None or self.vx.shape != (b, t):
            z = lambda: np.zeros((b, t), np.float32)
            self.vx, self.wz, self.cvx, self.cwz = z(), z(), z(), z()
            self.traj_x, self.traj_y, self.traj_yaw = z(), z(), z()
            self._work = (z(), z(), z())
            self._sums = np.zeros((6, b), np.float32)
            self.costs = np.zeros(b, np.float32)
        for a in (self.vx, self.wz, self.cvx, self.cwz, self.traj_x, self.traj_y, self.traj_yaw, self.costs):
            a.fill(0.0)
        self.seq_vx, self.seq_wz = np.zeros(t, np.float32), np.zeros(t, np.float32)
        self.history = np.zeros((4, 2), np.float32)     # the last 4 commands (vx, wz), oldest first
        self.cmd_history = [np.zeros(n, np.float32) for n in self.offsets]
        self.last_cmd = (0.0, 0.0)
        self._generate_noise()

    def _draw(self, bufs: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """N(0, vx_std) and N(0, wz_std) drawn into ``bufs`` (batch_size x time_steps each), in
        that order, from the optimizer's own generator (:func:`fill_normal`)."""
        p = self.params
        for buf, std in zip(bufs, (p.vx_std, p.wz_std)):
            fill_normal(self.rng_state, buf, np.float32(std))
        return bufs

    def _generate_noise(self) -> None:
        """New noise now (NoiseGenerator::generateNoisedControls)."""
        p = self.params
        shape = (p.batch_size, p.time_steps)
        if self.noise_vx is None or self.noise_vx.shape != shape:
            self.noise_vx, self.noise_wz = np.empty(shape, np.float32), np.empty(shape, np.float32)
        self._draw((self.noise_vx, self.noise_wz))

    def fallback(self, fail: bool) -> bool:
        """Nav2's Optimizer::fallback: on failure reset and retry, up to ``retry_attempt_limit`` times."""
        if not fail:
            self._fallbacks = 0
            return False
        self.reset()
        self._fallbacks += 1
        if self._fallbacks > self.params.retry_attempt_limit:
            self._fallbacks = 0
            raise MPPIFailure("Optimizer fail to compute path")
        return True

    # -- one cycle --------------------------------------------------------------
    def prepare(self, speed) -> None:
        """The speed the rollouts start from: measured, predicted one controller period towards
        the last command (or the last command itself with ``open_loop``)."""
        if self.params.open_loop:
            self.speed = self.last_cmd
            return
        dt = self.controller_period
        v, w = float(speed[0]), float(speed[1])
        lv, lw = self.last_cmd
        self.speed = (min(max(lv, v + dt * self.ax_min), v + dt * self.ax_max),
                      min(max(lw, w - dt * self.az_max), w + dt * self.az_max))

    def inter_iteration_constraints(self) -> None:
        """The sequence's first control: pinned to the current speed when shifting (it stands for
        'now'), else clamped to what one controller period allows from it."""
        v, w = self.speed
        if self.shift:
            self.seq_vx[0], self.seq_wz[0] = v, w
        else:
            dt = self.controller_period
            self.seq_vx[0] = clamp_velocity_by_accel(v, float(self.seq_vx[0]), dt * self.ax_min, dt * self.ax_max)
            self.seq_wz[0] = clamp_velocity_by_accel(w, float(self.seq_wz[0]), -dt * self.az_max, dt * self.az_max)

    def generate_noised_trajectories(self, pose) -> None:
        """Noised controls, their velocity rollout and the integrated poses (and, without input
        delays, the critics' velocity sums: ``rollout_sums``)."""
        self.inter_iteration_constraints()
        f32 = np.float32
        p = self.params
        self.rollout_sums = None
        self._control_dots = None
        if p.clamp_raw_controls:
            np.add(self.noise_vx, self.seq_vx, out=self.cvx)
            np.add(self.noise_wz, self.seq_wz, out=self.cwz)
            self.vx[:, 0], self.wz[:, 0] = self.speed
            _predict(self.vx, self.wz, self.cvx, self.cwz, f32(self.model_dt), f32(self.ax_max), f32(self.ax_min),
                     f32(self.az_max), True)
        else:
            dead = p.VelocityDeadbandCritic.deadband_velocities
            _noised_rollout(self.noise_vx, self.noise_wz, self.seq_vx, self.seq_wz, f32(self.speed[0]),
                            f32(self.speed[1]), f32(self.model_dt), f32(self.ax_max), f32(self.ax_min),
                            f32(self.az_max), self.cvx, self.cwz, self.vx, self.wz, f32(pose[2]), self.traj_yaw,
                            self._work[0], f32(self.vx_max), f32(self.vx_min), f32(abs(dead[0])), f32(abs(dead[2])),
                            self._sums)
            self._control_dots = self._sums[4:]
        if p.regenerate_noises:     # the next iteration's noise (the controls hold this one's)
            self._generate_noise()
        if p.clamp_raw_controls or any(self.offsets):
            for vel, off, hist in ((self.vx, self.offsets[0], self.cmd_history[0]),
                                   (self.wz, self.offsets[1], self.cmd_history[1])):
                delay_shift(vel, off, hist)
            _integrate(self.vx, self.wz, float(pose[0]), float(pose[1]), float(pose[2]), self.model_dt,
                       self.traj_x, self.traj_y, self.traj_yaw, self._work)
            return
        self.rollout_sums = tuple(self._sums[:4])
        prev, c, s = self._work
        np.cos(prev, out=c)
        np.sin(prev, out=s)
        _accumulate_xy(self.vx, c, s, f32(pose[0]), f32(pose[1]), f32(self.model_dt), self.traj_x, self.traj_y)

    def predict(self) -> None:
        """The motion model on the current noised controls: acceleration-limited velocities from
        the initial speed in column 0, then the input-delay replay."""
        f32 = np.float32
        _predict(self.vx, self.wz, self.cvx, self.cwz, f32(self.model_dt), f32(self.ax_max), f32(self.ax_min),
                 f32(self.az_max), self.params.clamp_raw_controls)
        for vel, off, hist in ((self.vx, self.offsets[0], self.cmd_history[0]),
                               (self.wz, self.offsets[1], self.cmd_history[1])):
            delay_shift(vel, off, hist)

    def update_control_sequence(self) -> None:
        """Softmax of the costs (plus gamma's control cost) over the batch; the weighted mean of
        the noised controls becomes the sequence, smoothed and clamped."""
        p = self.params
        f32 = np.float32
        g_wz = f32(p.gamma / (f32(p.wz_std) * f32(p.wz_std))) if p.wz_std > 0.0 else f32(0.0)
        g_vx = f32(p.gamma / (f32(p.vx_std) * f32(p.vx_std)))
        if self._control_dots is not None:     # summed by the rollout from the same controls
            self.costs += g_vx * self._control_dots[0] + g_wz * self._control_dots[1]
            self._control_dots = None
        else:
            _add_control_costs(self.costs, self.cvx, self.cwz, self.seq_vx, self.seq_wz, g_vx, g_wz)
        w = np.exp(np.float32(-1.0 / p.temperature) * (self.costs - self.costs.min()))
        w /= w.sum()
        self.weights = w
        self.seq_vx = w @ self.cvx
        self.seq_wz = w @ self.cwz
        self.seq_vx = savitzky_golay(self.seq_vx, self.history[:, 0], p.sgf_order)
        self.seq_wz = savitzky_golay(self.seq_wz, self.history[:, 1], p.sgf_order)
        if self.seq_vx.size - 1 >= 20:
            k = 1 if self.shift else 0
            self.history[:3] = self.history[1:]
            self.history[3] = (self.seq_vx[k], self.seq_wz[k])
        self.apply_constraints()

    def apply_constraints(self) -> None:
        """Velocity limits and acceleration limits along the sequence, from the current speed
        (the first step over one controller period, the others over model_dt)."""
        v_last, w_last = self.speed
        if self.shift:
            self.seq_vx[0], self.seq_wz[0] = v_last, w_last
        f32 = np.float32
        _constrain_sequence(self.seq_vx, self.seq_wz, f32(v_last), f32(w_last), f32(self.controller_period),
                            f32(self.model_dt), f32(self.vx_min), f32(self.vx_max), f32(self.wz_max),
                            f32(self.ax_min), f32(self.ax_max), f32(self.az_max))

    def shift_control_sequence(self) -> None:
        """Drop the first control, repeat the last."""
        for s in (self.seq_vx, self.seq_wz):
            s[:-1] = s[1:].copy()
            s[-1] = s[-2]

    def optimal_trajectory(self, pose) -> np.ndarray:
        """The optimal sequence integrated from ``pose``: (time_steps, 3) x, y, yaw."""
        x, y, yaw = integrate(self.seq_vx[None], self.seq_wz[None], pose, self.model_dt)
        return np.column_stack([x[0], y[0], yaw[0]])

    def control(self) -> tuple[float, float]:
        """The command to send and the motion model's command history update."""
        k = 1 if self.shift else 0
        v, w = float(self.seq_vx[k]), float(self.seq_wz[k])
        for hist, val in zip(self.cmd_history, (v, w)):
            if hist.size:
                hist[:-1] = hist[1:].copy()
                hist[-1] = val
        return v, w

    def eval_control(self, pose, speed, data_factory: Callable[["MPPIOptimizer"], CriticData],
                     validate: Callable[[np.ndarray], bool]) -> tuple[float, float, np.ndarray]:
        """One control cycle: (v, w, optimal trajectory). ``data_factory`` builds the critics'
        data for the current rollouts; ``validate`` checks the optimal trajectory."""
        self.prepare(speed)
        self.costs.fill(0.0)
        # one critic data per cycle, as Nav2's: the furthest reached path point, the path's
        # validity and the failure flag stay set across iterations and soft resets
        data = data_factory(self)
        data.costs = self.costs
        while True:
            dead = self.params.VelocityDeadbandCritic.deadband_velocities
            for _ in range(self.params.iteration_count):
                self.generate_noised_trajectories(pose)
                if self.rollout_sums is not None:
                    data.sums = ((abs(dead[0]), abs(dead[2])), self.rollout_sums)
                else:
                    data.set_rollout_sums(abs(dead[0]), abs(dead[2]))
                self.evaluate_critics(data)
                self.update_control_sequence()
            optimal = self.optimal_trajectory(pose)
            valid = validate(optimal)
            if not self.fallback(data.fail_flag or not valid):
                break
        v, w = self.control()
        self.last_cmd = (v, w)
        if self.shift:
            self.shift_control_sequence()
        return v, w, optimal

    def evaluate_critics(self, data: CriticData) -> None:
        """The configured critics in order; a critic that finds every trajectory in collision stops the rest."""
        p = self.params
        for name in p.critics:
            if data.fail_flag:
                break
            params, score = getattr(p, name), CRITICS[name][1]
            if score is score_path_angle:
                score(params, data, mode=self.path_angle_mode)
            else:
                score(params, data)


# --------------------------------------------------------------------------- controller

class MPPIController:
    """The closed loop's MPPI controller: the interface of :class:`~gpp_sim.nav.control.RegulatedPurePursuit`.

    ``reset(plan_poses, costmap)`` takes a new plan (the optimizer's warm start is kept across
    replans to the same goal, as Nav2 keeps it across new paths; a new goal resets it);
    ``bind_local_costmap(local)`` makes the critics read the rolling local cost map (Nav2's
    controller cost map), else the ``costmap`` given to ``reset`` is read. ``command(pose,
    velocity, t)`` -> (v, w). After each command: ``candidates`` = (rollouts_xy (k, n, 2) of at
    most 32 sampled rollouts, chosen_xy (n, 2) the optimal trajectory), ``carrot`` (the optimal
    trajectory's end), ``cross_track_error`` and ``remaining_m`` (to / along the plan),
    ``failure`` (a message when the optimizer found no valid control: the command is then
    (0, 0) and the navigator treats it as a failed FollowPath). ``goal_reached`` is the goal
    checker's (``notify_goal_reached``): MPPI has no finish of its own.
    """

    name = "mppi"
    params_type = MPPIParams

    def __init__(self, params: MPPIParams | None = None) -> None:
        self.params = params if params is not None else MPPIParams()
        if not isinstance(self.params, MPPIParams):
            raise ConfigError(f"params must be MPPIParams, got {type(self.params).__name__}")
        self.optimizer = MPPIOptimizer(self.params)
        self.goal_xy_tolerance: float | None = None
        self._local = None
        self._costmap = None
        self._pruner: PathPruner | None = None
        self._goal: tuple[float, float] | None = None
        self._done = False
        self._clear_outputs()

    def _clear_outputs(self) -> None:
        self.candidates = None
        self.carrot: tuple[float, float] | None = None
        self.cross_track_error = 0.0
        self.remaining_m = 0.0 if self._pruner is None else self._path_length(0)
        self.failure: str | None = None

    @property
    def goal_reached(self) -> bool:
        return self._done

    def bind_local_costmap(self, local) -> None:
        """Read ``local`` (a LocalCostmap: ``cost``, ``frame``, ``params``) every cycle."""
        self._local = local

    def reset(self, plan_poses, costmap=None) -> None:
        """Follow ``plan_poses`` (N x 3: x, y, yaw in the map frame)."""
        poses = np.asarray(plan_poses, dtype=np.float64)
        if poses.ndim != 2 or poses.shape[0] < 1 or poses.shape[1] not in (2, 3):
            raise ValueError(f"plan_poses must be an N x 3 array of (x, y, yaw), got shape {poses.shape}")
        if not np.all(np.isfinite(poses)):
            bad = int(np.argwhere(~np.isfinite(poses))[0, 0])
            raise InvalidPoseError(f"plan pose {bad} is not finite: {poses[bad].tolist()}")
        if poses.shape[1] == 2:
            d = np.diff(poses, axis=0)
            yaw = np.append(np.arctan2(d[:, 1], d[:, 0]), 0.0) if len(poses) > 1 else np.zeros(1)
            if len(poses) > 1:
                yaw[-1] = yaw[-2]
            poses = np.column_stack([poses, yaw])
        goal = (float(poses[-1, 0]), float(poses[-1, 1]))
        if goal != self._goal or self._done:
            self.optimizer.reset()
            self._done = False
        self._goal = goal
        self._costmap = costmap
        search = self.params.max_robot_pose_search_dist
        if search is None:
            search = 1.5 if self._local is None else 0.5 * max(self._local.frame.width, self._local.frame.height) \
                * self._local.frame.resolution
        self._pruner = PathPruner(poses, self.params.prune_distance, search)
        self._poses = poses
        self._seg = np.hypot(np.diff(poses[:, 0]), np.diff(poses[:, 1]))
        self._clear_outputs()

    def on_goal_exit(self) -> None:
        """Nav2's MPPIController::reset, which the controller server calls whenever a FollowPath
        goal ends (onGoalExit: failure, cancel or success): the optimizer starts over (its control
        sequence, history and last command zeroed, new noise); the path and goal are kept."""
        self.optimizer.reset()

    def notify_goal_reached(self) -> None:
        """The goal checker says the goal is reached: every later command is (0, 0)."""
        self._done = True

    def _path_length(self, start: int, end: int | None = None) -> float:
        return float(self._seg[start:end].sum()) if hasattr(self, "_seg") else 0.0

    def _cost_view(self) -> tuple[np.ndarray, Any, Any]:
        cm = self._local if self._local is not None else self._costmap
        if cm is None:
            raise ConfigError("MPPI needs a cost map: pass costmap= to reset() or bind_local_costmap()")
        return cm.cost, cm.frame, cm.params

    def command(self, pose, velocity, t: float) -> tuple[float, float]:
        """Velocity command (v m/s, w rad/s) for the robot at ``pose`` moving at ``velocity``."""
        if self._pruner is None:
            raise RuntimeError("MPPIController.command() called before reset(plan_poses)")
        x, y, yaw = (float(pose[0]), float(pose[1]), float(pose[2]))
        v_meas, w_meas = float(velocity[0]), float(velocity[1])
        if not all(math.isfinite(q) for q in (x, y, yaw, v_meas, w_meas, float(t))):
            raise InvalidPoseError(f"robot state is not finite: pose {pose!r}, velocity {velocity!r}, t {t!r}")
        self.failure = None
        if self._done:
            return 0.0, 0.0
        lo, hi = self._pruner.prune(x, y)
        local = self._poses[lo:hi]
        self.remaining_m = self._path_length(lo)
        self.cross_track_error = _distance_to_polyline(local[:, :2], x, y)
        cost, frame, cparams = self._cost_view()
        p = self.params
        footprint = None if cparams.footprint is None else np.asarray(cparams.footprint, np.float64)
        if footprint is None and (p.CostCritic.consider_footprint or p.ObstaclesCritic.consider_footprint
                                  or p.TrajectoryValidator.consider_footprint):
            raise ConfigError("MPPI: consider_footprint is set but the cost map gives a robot_radius, "
                              "not a footprint; disable consider_footprint (Nav2 refuses this too)")
        path_len = self._path_length(lo, hi - 1) if hi - lo > 1 else 0.0

        def data_factory(opt: MPPIOptimizer) -> CriticData:
            return CriticData(
                vx=opt.vx, wz=opt.wz, traj_x=opt.traj_x, traj_y=opt.traj_y, traj_yaw=opt.traj_yaw,
                path_x=local[:, 0], path_y=local[:, 1], path_yaw=local[:, 2], pose=(x, y, yaw),
                local_path_length=path_len, model_dt=p.model_dt, vx_max=p.vx_max, vx_min=p.vx_min,
                goal_xy_tolerance=self.goal_xy_tolerance, cost=cost, origin=(frame.origin_x, frame.origin_y),
                resolution=frame.resolution, track_unknown=cparams.track_unknown_space, footprint=footprint,
                inscribed_radius=cparams.inscribed_radius, circumscribed_radius=cparams.circumscribed_radius,
                inflation_radius=cparams.inflation_radius, cost_scaling_factor=cparams.cost_scaling_factor)

        def validate(traj: np.ndarray) -> bool:
            return trajectory_valid(traj, self.optimizer.validator_steps, cost, frame, footprint,
                                    p.TrajectoryValidator.consider_footprint)

        opt = self.optimizer
        try:
            v, w, optimal = opt.eval_control((x, y, yaw), (v_meas, w_meas), data_factory, validate)
        except MPPIFailure as exc:
            self.failure = f"MPPI: {exc}"
            self.candidates = None
            return 0.0, 0.0
        k = min(_MAX_CANDIDATES, p.batch_size)
        pick = np.linspace(0, p.batch_size - 1, k).round().astype(np.int64)
        rollouts = np.stack([opt.traj_x[pick], opt.traj_y[pick]], axis=-1).astype(np.float64)
        self.candidates = (rollouts, optimal[:, :2].astype(np.float64))
        self.carrot = (float(optimal[-1, 0]), float(optimal[-1, 1]))
        return v, w


def trajectory_valid(traj: np.ndarray, steps: int, cost: np.ndarray, frame, footprint, consider_footprint: bool) -> bool:
    """DefaultOptimalTrajectoryValidator: the first ``steps`` poses of the optimal trajectory are
    off INSCRIBED and LETHAL cells (off-map poses are skipped), or with ``consider_footprint`` the
    footprint there is not LETHAL."""
    pts = np.asarray(traj[:steps], np.float64)
    if consider_footprint:
        origin = (frame.origin_x, frame.origin_y)
        return not any(footprint_cost(cost, origin, frame.resolution, footprint, q) == LETHAL for q in pts)
    c = cells_cost(np.ascontiguousarray(pts[:, 0]), np.ascontiguousarray(pts[:, 1]), cost, float(frame.origin_x),
                   float(frame.origin_y), float(frame.resolution))
    return not bool(np.any((c == INSCRIBED) | (c == LETHAL)))


def _distance_to_polyline(xy: np.ndarray, x: float, y: float) -> float:
    """Distance from (x, y) to the polyline through ``xy`` (to its point when it has one)."""
    if len(xy) == 1:
        return float(math.hypot(xy[0, 0] - x, xy[0, 1] - y))
    a, b = xy[:-1], xy[1:]
    d = b - a
    L2 = np.maximum((d * d).sum(axis=1), 1e-18)
    u = np.clip(((x - a[:, 0]) * d[:, 0] + (y - a[:, 1]) * d[:, 1]) / L2, 0.0, 1.0)
    px, py = a[:, 0] + u * d[:, 0], a[:, 1] + u * d[:, 1]
    return float(np.hypot(px - x, py - y).min())
