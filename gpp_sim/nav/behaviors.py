"""Nav2's behavior server: Spin, BackUp, DriveOnHeading and Wait as its timed behaviours run them.

A timed behaviour (nav2_behaviors' TimedBehavior) gets a goal in ``on_run`` (which may refuse
it), then ``on_cycle_update`` runs at ``cycle_frequency`` until it returns SUCCEEDED or FAILED;
``on_cancel`` stops it. The velocity it last published stays in force between cycles (the
robot base keeps the last ``cmd_vel``), zero once it finishes.

Each cycle Spin and DriveOnHeading (BackUp is one, backwards) simulate the command they are
about to publish ahead over ``simulate_ahead_time`` in steps of one cycle and fail with
COLLISION_AHEAD where the footprint at a simulated pose is in collision on the local cost map
(the costmap topic checker: a pose off the window or a footprint cost >= LETHAL, the cost as
``footprint_check`` computes it). The limits
are the sources': Spin checks ahead only as far as it has already turned (spin.cpp compares the
simulated change with the yaw travelled, not the yaw left), DriveOnHeading as far as the
distance left. Spin's speed is ``sqrt(2 rotational_acc_lim remaining)`` clamped to
[min_rotational_vel, max_rotational_vel]; DriveOnHeading ramps by its acceleration limits from
the last command, slows to stop on the target and never goes below ``minimum_speed``. Both
fail with TIMEOUT after ``time_allowance`` (when > 0).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field, fields
from typing import Any, Mapping

import numpy as np

from ..map.costmap import LETHAL
from ..errors import ConfigError
from .footprint_check import footprint_cost


class BehaviorStatus(enum.Enum):
    SUCCEEDED = 1
    FAILED = 2
    RUNNING = 3


@dataclass(frozen=True)
class ResultStatus:
    status: BehaviorStatus
    error_code: int = 0
    error_msg: str = ""


RUNNING_OK = ResultStatus(BehaviorStatus.RUNNING)
SUCCEEDED = ResultStatus(BehaviorStatus.SUCCEEDED)

#: nav2_msgs action result codes
SPIN_CODES = {"NONE": 0, "UNKNOWN": 700, "TIMEOUT": 701, "TF_ERROR": 702, "COLLISION_AHEAD": 703}
BACKUP_CODES = {"NONE": 0, "UNKNOWN": 710, "TIMEOUT": 711, "TF_ERROR": 712, "INVALID_INPUT": 713,
                "COLLISION_AHEAD": 714}
DRIVE_ON_HEADING_CODES = {"NONE": 0, "UNKNOWN": 720, "TIMEOUT": 721, "TF_ERROR": 722, "COLLISION_AHEAD": 723,
                          "INVALID_INPUT": 724}


def _number(owner: str, name: str, v: Any, lo: float, hi: float = math.inf, *, lo_open: bool = False) -> None:
    bad = isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v)
    bad = bad or v < lo or (lo_open and v == lo) or v > hi
    if bad:
        lo_s = f"{'>' if lo_open else '>='} {lo:g}"
        hi_s = "" if hi == math.inf else f" and <= {hi:g}"
        raise ConfigError(f"{owner}.{name} must be a number {lo_s}{hi_s}, got {v!r}")


@dataclass(frozen=True)
class DriveOnHeadingParams:
    """The per-plugin keys of nav2_behaviors::DriveOnHeading / BackUp (``backup.acceleration_limit``...)."""

    acceleration_limit: float = 2.5
    deceleration_limit: float = -2.5
    minimum_speed: float = 0.10

    def __post_init__(self) -> None:
        _number("drive_on_heading", "acceleration_limit", self.acceleration_limit, 0.0, lo_open=True)
        _number("drive_on_heading", "deceleration_limit", self.deceleration_limit, -math.inf, 0.0)
        if self.deceleration_limit == 0.0:
            raise ConfigError("drive_on_heading.deceleration_limit must be a number < 0, got 0")
        _number("drive_on_heading", "minimum_speed", self.minimum_speed, 0.0)


@dataclass(frozen=True)
class BehaviorServerParams:
    """``behavior_server.ros__parameters`` (Nav2 main's names and defaults)."""

    cycle_frequency: float = 10.0
    simulate_ahead_time: float = 2.0
    max_rotational_vel: float = 1.0
    min_rotational_vel: float = 0.4
    rotational_acc_lim: float = 3.2
    backup: DriveOnHeadingParams = field(default_factory=DriveOnHeadingParams)
    drive_on_heading: DriveOnHeadingParams = field(default_factory=DriveOnHeadingParams)

    def __post_init__(self) -> None:
        owner = "behavior_server"
        _number(owner, "cycle_frequency", self.cycle_frequency, 0.0, lo_open=True)
        _number(owner, "simulate_ahead_time", self.simulate_ahead_time, 0.0)
        _number(owner, "max_rotational_vel", self.max_rotational_vel, 0.0, lo_open=True)
        _number(owner, "min_rotational_vel", self.min_rotational_vel, 0.0, self.max_rotational_vel)
        _number(owner, "rotational_acc_lim", self.rotational_acc_lim, 0.0, lo_open=True)

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any], *, source: str = "behavior_server") -> "BehaviorServerParams":
        """The keys of ``values`` this class knows; ``backup`` / ``drive_on_heading`` may be mappings
        of their plugin keys."""
        names = {f.name for f in fields(cls)}
        kwargs: dict[str, Any] = {}
        try:
            for k, v in values.items():
                if k in ("backup", "drive_on_heading"):
                    if not isinstance(v, Mapping):
                        raise ConfigError(f"{k} must be a mapping of its plugin keys, got {v!r}")
                    own = {f.name for f in fields(DriveOnHeadingParams)}
                    kwargs[k] = DriveOnHeadingParams(**{kk: vv for kk, vv in v.items() if kk in own})
                elif k in names:
                    kwargs[k] = v
            return cls(**kwargs)
        except (ConfigError, TypeError) as exc:
            raise ConfigError(f"{source}: {exc}") from None


# --------------------------------------------------------------------------- collision checking

class LocalCollisionChecker:
    """CostmapTopicCollisionChecker on the local cost map: a pose is free when its centre lies on
    the window and its footprint cost is below LETHAL (NO_INFORMATION counts as a collision)."""

    def __init__(self, local, footprint):
        self.local = local
        self.footprint = np.asarray(footprint, dtype=np.float64)

    def footprint_cost(self, x: float, y: float, th: float) -> float:
        return footprint_cost(self.local, (x, y, th), self.footprint)

    def is_collision_free(self, x: float, y: float, th: float) -> bool:
        f = self.local.frame
        r, c = f.world_to_cell(x, y)
        if not f.contains(r, c):
            return False
        return self.footprint_cost(x, y, th) < LETHAL


# --------------------------------------------------------------------------- behaviours

class TimedBehavior:
    """on_run / on_cycle_update / on_cancel, run by :class:`BehaviorServer` at ``cycle_frequency``.
    ``cmd`` is the velocity (v, w) last published."""

    codes: Mapping[str, int] = {"NONE": 0}

    def __init__(self, server: "BehaviorServer"):
        self.server = server
        self.params = server.params
        self.cmd = (0.0, 0.0)

    def on_run(self, goal: Mapping[str, Any], t: float, pose) -> ResultStatus:
        raise NotImplementedError

    def on_cycle_update(self, t: float, pose) -> ResultStatus:
        raise NotImplementedError

    def on_cancel(self) -> None:
        self.cmd = (0.0, 0.0)

    def stop(self) -> None:
        self.cmd = (0.0, 0.0)

    def _timed_out(self, t: float) -> bool:
        return self.time_allowance > 0.0 and t - self.end_time > 0.0


class Spin(TimedBehavior):
    """Turn ``target_yaw`` radians in place."""

    codes = SPIN_CODES

    def on_run(self, goal, t, pose):
        self.prev_yaw = float(pose[2])
        self.relative_yaw = 0.0
        self.cmd_yaw = float(goal["target_yaw"])
        self.time_allowance = float(goal.get("time_allowance", 10.0))
        self.end_time = t + self.time_allowance
        self.disable_collision_checks = bool(goal.get("disable_collision_checks", False))
        return SUCCEEDED

    def on_cycle_update(self, t, pose):
        if self._timed_out(t):
            self.stop()
            return ResultStatus(BehaviorStatus.FAILED, self.codes["TIMEOUT"],
                                "Exceeded time allowance before reaching the Spin goal")
        yaw = float(pose[2])
        delta = yaw - self.prev_yaw
        if abs(delta) > math.pi:
            delta = math.copysign(2.0 * math.pi - abs(delta), self.prev_yaw)
        self.relative_yaw += delta
        self.prev_yaw = yaw
        remaining = abs(self.cmd_yaw) - abs(self.relative_yaw)
        if remaining < 1e-6:
            self.stop()
            return SUCCEEDED
        p = self.params
        vel = min(max(math.sqrt(2.0 * p.rotational_acc_lim * remaining), p.min_rotational_vel), p.max_rotational_vel)
        w = math.copysign(vel, self.cmd_yaw)
        if not self._collision_free(pose, w):
            self.stop()
            return ResultStatus(BehaviorStatus.FAILED, self.codes["COLLISION_AHEAD"], "Collision Ahead - Exiting Spin")
        self.cmd = (0.0, w)
        return RUNNING_OK

    def _collision_free(self, pose, w: float) -> bool:
        if self.disable_collision_checks or self.server.checker is None:
            return True
        f = self.params.cycle_frequency
        for k in range(int(f * self.params.simulate_ahead_time)):
            change = w * (k / f)
            if abs(self.relative_yaw) - abs(change) <= 0.0:
                break
            if not self.server.checker.is_collision_free(pose[0], pose[1], pose[2] + change):
                return False
        return True


class DriveOnHeading(TimedBehavior):
    """Drive ``target_x`` metres along the current heading at ``speed`` (signs must agree)."""

    codes = DRIVE_ON_HEADING_CODES
    plugin = "drive_on_heading"

    def __init__(self, server):
        super().__init__(server)
        self.limits: DriveOnHeadingParams = getattr(server.params, self.plugin)
        self.last_vel: float | None = None

    def on_run(self, goal, t, pose):
        if goal.get("target_y", 0.0) != 0.0 or goal.get("target_z", 0.0) != 0.0:
            return ResultStatus(BehaviorStatus.FAILED, self.codes["INVALID_INPUT"],
                                "DrivingOnHeading in Y and Z not supported, will only move in X.")
        x, speed = self._command(goal)
        if (x > 0.0) != (speed > 0.0):
            return ResultStatus(BehaviorStatus.FAILED, self.codes["INVALID_INPUT"],
                                "Speed and command sign did not match")
        self.command_x, self.command_speed = x, speed
        self.time_allowance = float(goal.get("time_allowance", 10.0))
        self.end_time = t + self.time_allowance
        self.disable_collision_checks = bool(goal.get("disable_collision_checks", False))
        self.initial = (float(pose[0]), float(pose[1]))
        self.last_vel = None
        return SUCCEEDED

    def _command(self, goal) -> tuple[float, float]:
        return float(goal["target_x"]), float(goal["speed"])

    def on_cycle_update(self, t, pose):
        if self._timed_out(t):
            self.stop()
            return self._done(ResultStatus(BehaviorStatus.FAILED, self.codes["TIMEOUT"],
                                           f"Exceeded time allowance before reaching the {type(self).__name__} goal"))
        distance = math.hypot(self.initial[0] - pose[0], self.initial[1] - pose[1])
        if distance >= abs(self.command_x):
            self.stop()
            return self._done(SUCCEEDED)
        lim, f = self.limits, self.params.cycle_frequency
        current = 0.0 if self.last_vel is None else self.last_vel
        forward = self.command_speed > 0.0
        if forward:
            lo, hi = current + lim.deceleration_limit / f, current + lim.acceleration_limit / f
        else:
            lo, hi = current - lim.acceleration_limit / f, current - lim.deceleration_limit / f
        v = min(max(self.command_speed, lo), hi)
        to_stop = math.sqrt(-2.0 * lim.deceleration_limit * (abs(self.command_x) - distance))
        if to_stop < abs(v):
            v = to_stop if forward else -to_stop
        if abs(v) < lim.minimum_speed:
            v = lim.minimum_speed if forward else -lim.minimum_speed
        if not self._collision_free(distance, v, pose):
            self.stop()
            return self._done(ResultStatus(BehaviorStatus.FAILED, self.codes["COLLISION_AHEAD"],
                                           f"Collision Ahead - Exiting {type(self).__name__}"))
        self.last_vel = v
        self.cmd = (v, 0.0)
        return RUNNING_OK

    def _done(self, result: ResultStatus) -> ResultStatus:
        self.last_vel = None
        return result

    def on_cancel(self):
        super().on_cancel()
        self.last_vel = None

    def _collision_free(self, distance: float, v: float, pose) -> bool:
        if self.disable_collision_checks or self.server.checker is None:
            return True
        f = self.params.cycle_frequency
        left = abs(self.command_x) - distance
        x, y, th = float(pose[0]), float(pose[1]), float(pose[2])
        for k in range(int(f * self.params.simulate_ahead_time)):
            change = v * (k / f)
            if left - abs(change) <= 0.0:
                break
            if not self.server.checker.is_collision_free(x + change * math.cos(th), y + change * math.sin(th), th):
                return False
        return True


class BackUp(DriveOnHeading):
    """DriveOnHeading backwards: the target and the speed are made negative whatever their sign."""

    codes = BACKUP_CODES
    plugin = "backup"

    def _command(self, goal):
        return -abs(float(goal["target_x"])), -abs(float(goal["speed"]))


class Wait(TimedBehavior):
    """Stand still for ``time`` seconds."""

    def on_run(self, goal, t, pose):
        self.wait_end = t + float(goal["time"])
        return SUCCEEDED

    def on_cycle_update(self, t, pose):
        return RUNNING_OK if self.wait_end - t > 1e-9 else SUCCEEDED


BEHAVIORS = {"spin": Spin, "backup": BackUp, "drive_on_heading": DriveOnHeading, "wait": Wait}


class BehaviorServer:
    """Runs one behaviour at a time at ``cycle_frequency`` on the simulated clock.

    ``local`` is the local cost map (anything with ``cost`` and ``frame``) and ``footprint`` the
    robot polygon (base frame); without them behaviours skip their collision checks."""

    def __init__(self, params: BehaviorServerParams = BehaviorServerParams(), *, local=None, footprint=None):
        self.params = params
        self.checker = LocalCollisionChecker(local, footprint) if local is not None and footprint is not None else None
        self.plugins = {name: cls(self) for name, cls in BEHAVIORS.items()}
        self.active: TimedBehavior | None = None
        self._next_cycle = 0.0
        self._start_time = 0.0
        self.total_elapsed_time = 0.0     # of the last goal: 0 when on_run refused it

    def start(self, name: str, goal: Mapping[str, Any], t: float, pose) -> ResultStatus:
        """Accept a goal: ``on_run``; the first cycle runs on the next :meth:`step`."""
        b = self.plugins[name]
        self.total_elapsed_time = 0.0
        result = b.on_run(goal, t, pose)
        if result.status is not BehaviorStatus.SUCCEEDED:
            self.active = None
            return ResultStatus(BehaviorStatus.FAILED, result.error_code, result.error_msg)
        self.active = b
        b.cmd = (0.0, 0.0)
        self._next_cycle = self._start_time = t
        return RUNNING_OK

    def step(self, t: float, pose) -> tuple[ResultStatus, tuple[float, float]]:
        """One control period: a cycle when one is due, and the velocity in force."""
        b = self.active
        if b is None:
            return ResultStatus(BehaviorStatus.FAILED, 0, "no behaviour running"), (0.0, 0.0)
        if t < self._next_cycle - 1e-9:
            return RUNNING_OK, b.cmd
        self._next_cycle = max(self._next_cycle + 1.0 / self.params.cycle_frequency, t)
        result = b.on_cycle_update(t, pose)
        if result.status is not BehaviorStatus.RUNNING:
            self.active = None
            self.total_elapsed_time = t - self._start_time
            b.stop()
        return result, b.cmd

    def cancel(self) -> None:
        if self.active is not None:
            self.active.on_cancel()
            self.active = None
