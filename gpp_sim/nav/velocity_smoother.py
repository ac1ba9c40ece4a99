"""Nav2's velocity smoother (nav2_velocity_smoother), between the controller server and the wheels.

The smoother keeps the latest command it was given and, on its own timer at
``smoothing_frequency``, publishes a command that moves from the current velocity towards it:

* the current velocity is the last published command (``feedback: OPEN_LOOP``) or the
  measured velocity averaged over the last ``odom_duration`` seconds (``CLOSED_LOOP``);
* a command older than ``velocity_timeout`` is replaced by zero (the robot is brought to a
  stop), and once stopped nothing more is published;
* each axis (vx, vy, wz) is clamped to [``min_velocity``, ``max_velocity``];
* per axis the change per tick is bounded: accelerating (|cmd| >= |current| with the same
  sign) within ±``max_accel`` / f, otherwise (slowing down, or crossing zero) within
  ±|``max_decel``| / f;
* with ``scale_velocities`` the change of every axis is scaled by the one factor eta of the axis
  that needs the largest reduction (the axis' bound / its change), so the command keeps its
  direction, then the per-axis bound is applied again;
* an output below ``deadband_velocity`` (per axis) is sent as zero; the smoother's own memory of
  the last command keeps the value before the deadband.

Velocities are (vx, vy, wz); a differential drive passes vy = 0. Times are the caller's
(simulated) clock; each :meth:`VelocitySmoother.update` runs the timer ticks that fell due.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from ..errors import ConfigError
from ..kernels import njit
from .nav2_plugin_params import PluginParams

__all__ = ["VelocitySmoother", "VelocitySmootherParams", "apply_constraints", "find_eta_constraint"]

_TRIPLES = ("max_velocity", "min_velocity", "max_accel", "max_decel", "deadband_velocity")
FEEDBACK = ("OPEN_LOOP", "CLOSED_LOOP")


@dataclass(frozen=True)
class VelocitySmootherParams(PluginParams):
    """velocity_smoother parameters (Nav2 names; Nav2 main's source defaults). Triples are (x, y, theta)."""

    smoothing_frequency: float = 20.0
    scale_velocities: bool = False
    feedback: str = "OPEN_LOOP"
    max_velocity: tuple[float, float, float] = (0.5, 0.0, 2.5)
    min_velocity: tuple[float, float, float] = (-0.5, 0.0, -2.5)
    max_accel: tuple[float, float, float] = (2.5, 0.0, 3.2)
    max_decel: tuple[float, float, float] = (-2.5, 0.0, -3.2)
    odom_duration: float = 0.1
    deadband_velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)
    velocity_timeout: float = 1.0

    _RANGES: ClassVar = {"smoothing_frequency": (0.0, False, None), "odom_duration": (0.0, False, None),
                         "velocity_timeout": (0.0, False, None)}

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.feedback not in FEEDBACK:
            raise ConfigError(f"feedback must be one of {', '.join(FEEDBACK)}, got {self.feedback!r}")
        for name in _TRIPLES:
            v = getattr(self, name)
            try:
                t = tuple(float(q) for q in v)
            except (TypeError, ValueError):
                raise ConfigError(f"{name} must be a list of 3 numbers (x, y, theta), got {v!r}") from None
            if len(t) != 3 or not all(math.isfinite(q) for q in t) or any(isinstance(q, bool) for q in v):
                raise ConfigError(f"{name} must be a list of 3 finite numbers (x, y, theta), got {v!r}")
            object.__setattr__(self, name, t)
        for name, bad, need in (("max_accel", lambda q: q < 0.0, ">= 0"), ("max_decel", lambda q: q > 0.0, "<= 0"),
                                ("deadband_velocity", lambda q: q < 0.0, ">= 0")):
            if any(bad(q) for q in getattr(self, name)):
                raise ConfigError(f"{name} entries must be {need}, got {list(getattr(self, name))}")
        if any(lo > hi for lo, hi in zip(self.min_velocity, self.max_velocity)):
            raise ConfigError(f"min_velocity {list(self.min_velocity)} must not exceed max_velocity "
                              f"{list(self.max_velocity)} on any axis")


@njit(cache=True, inline="always")
def _bounds(v_curr: float, v_cmd: float, accel: float, decel: float, freq: float) -> tuple[float, float]:
    """(lowest, highest) change of one axis in one tick: acceleration limits while speeding up in the
    same direction, deceleration limits otherwise."""
    if abs(v_cmd) >= abs(v_curr) and v_curr * v_cmd >= 0.0:
        return -accel / freq, accel / freq
    return decel / freq, -decel / freq


@njit(cache=True)
def find_eta_constraint(v_curr: float, v_cmd: float, accel: float, decel: float, freq: float) -> float:
    """findEtaConstraint: the factor that brings this axis' change within its bound, or -1 when it is within."""
    dv = v_cmd - v_curr
    lo, hi = _bounds(v_curr, v_cmd, accel, decel, freq)
    if dv > hi:
        return hi / dv
    if dv < lo:
        return lo / dv
    return -1.0


@njit(cache=True)
def apply_constraints(v_curr: float, v_cmd: float, accel: float, decel: float, eta: float, freq: float) -> float:
    """applyConstraints: the next velocity of one axis, its change scaled by ``eta`` and bounded."""
    lo, hi = _bounds(v_curr, v_cmd, accel, decel, freq)
    return v_curr + min(max(eta * (v_cmd - v_curr), lo), hi)


@njit(cache=True)
def _smooth(cur, c0, c1, c2, P):
    """One tick's arithmetic: the command (c0, c1, c2) clamped to the velocity range, the change
    from ``cur`` scaled by the one eta (``scale_velocities``) and bounded per axis; returns the
    result before and after the deadband. ``P``: per axis min, max velocity, max accel and decel,
    deadband (rows), then the frequency and scale_velocities."""
    cmd = (min(max(c0, P[0, 0]), P[1, 0]), min(max(c1, P[0, 1]), P[1, 1]), min(max(c2, P[0, 2]), P[1, 2]))
    f = P[5, 0]
    eta = 1.0
    if P[5, 1] != 0.0:
        for i in range(3):
            e = find_eta_constraint(cur[i], cmd[i], P[2, i], P[3, i], f)
            if e > 0.0 and abs(1.0 - e) > abs(1.0 - eta):
                eta = e
    out = (apply_constraints(cur[0], cmd[0], P[2, 0], P[3, 0], eta, f),
           apply_constraints(cur[1], cmd[1], P[2, 1], P[3, 1], eta, f),
           apply_constraints(cur[2], cmd[2], P[2, 2], P[3, 2], eta, f))
    db = (0.0 if abs(out[0]) < P[4, 0] else out[0], 0.0 if abs(out[1]) < P[4, 1] else out[1],
          0.0 if abs(out[2]) < P[4, 2] else out[2])
    return out, db


def _twist3(v) -> tuple[float, float, float]:
    if len(v) == 2:
        return (float(v[0]), 0.0, float(v[1]))
    return tuple(float(q) for q in v)


class VelocitySmoother:
    """One smoother: :meth:`command` stores the input, :meth:`update` runs the timer up to a time."""

    def __init__(self, params: VelocitySmootherParams | None = None):
        self.params = p = params if params is not None else VelocitySmootherParams()
        self.period = 1.0 / p.smoothing_frequency
        self._closed_loop = p.feedback != "OPEN_LOOP"
        self._P = np.array([p.min_velocity, p.max_velocity, p.max_accel, p.max_decel, p.deadband_velocity,
                            (p.smoothing_frequency, float(p.scale_velocities), 0.0)], dtype=np.float64)
        self.reset()

    def reset(self) -> None:
        self._command: tuple[float, float, float] | None = None
        self._command_t = 0.0
        self._last = (0.0, 0.0, 0.0)          # last command before the deadband (the open-loop state)
        self.output = (0.0, 0.0, 0.0)         # what was last published
        self._stopped = False
        self._next_tick: float | None = None
        self._odom: deque = deque()

    def command(self, cmd, t: float) -> None:
        """A new input command (vx, wz) or (vx, vy, wz) at time ``t``; a non-finite one is ignored."""
        c = _twist3(cmd)
        if math.isfinite(c[0]) and math.isfinite(c[1]) and math.isfinite(c[2]):
            self._command, self._command_t = c, float(t)
            if self._next_tick is None:
                self._next_tick = float(t)

    def odometry(self, velocity, t: float) -> None:
        """A measured velocity at time ``t`` (CLOSED_LOOP feedback: averaged over ``odom_duration``)."""
        self._odom.append((float(t), _twist3(velocity)))
        while self._odom and self._odom[-1][0] - self._odom[0][0] > self.params.odom_duration:
            self._odom.popleft()

    def _current(self) -> tuple[float, float, float]:
        if not self._closed_loop or not self._odom:
            return self._last
        n = len(self._odom)
        sx = sy = sw = 0
        for _, (x, y, w) in self._odom:
            sx += x
            sy += y
            sw += w
        return (sx / n, sy / n, sw / n)

    def tick(self, t: float) -> tuple[float, float, float] | None:
        """One timer tick at ``t``: the published command, or None when nothing is published."""
        p = self.params
        if self._command is None:
            return None
        cmd = self._command
        if t - self._command_t > p.velocity_timeout:
            if self._last == (0.0, 0.0, 0.0) or self._stopped:
                self._stopped = True
                return None
            cmd = self._command = (0.0, 0.0, 0.0)
        self._stopped = False
        self._last, self.output = _smooth(self._current(), cmd[0], cmd[1], cmd[2], self._P)
        return self.output

    def update(self, t: float, measured=None) -> tuple[float, float, float]:
        """Run every tick due by ``t`` (feeding ``measured`` as odometry first) and return the command
        the wheels hold now: the last one published (zero before the first). A tick due within a
        quarter period after ``t`` runs now, so a caller at the smoothing rate gets one tick per call
        whatever its clock's rounding."""
        if measured is not None and self._closed_loop:     # OPEN_LOOP never reads the odometry
            self.odometry(measured, t)
        while self._next_tick is not None and self._next_tick <= t + 0.25 * self.period:
            self.tick(self._next_tick)
            self._next_tick += self.period
        return self.output
