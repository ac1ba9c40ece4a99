"""Nav2's goal checkers (nav2_controller plugins SimpleGoalChecker and StoppedGoalChecker).

The controller server asks its goal checker every cycle whether the goal is reached, and
the controller (RPP's rotate to heading) asks it whether the goal's position is: the goal
tolerances live here and nowhere else.

* ``is_goal_xy_reached``: false while the remaining (transformed) plan is longer than
  ``path_length_tolerance`` (a looping path that passes near its end); otherwise the squared
  distance to the goal against ``xy_goal_tolerance``. With ``stateful`` the first success is
  latched (``check_xy`` false) until :meth:`SimpleGoalChecker.reset` or, with a positive
  ``xy_goal_tolerance_buffer``, until the robot leaves ``xy_goal_tolerance + buffer``.
* ``is_goal_reached``: position reached and the yaw error within ``yaw_goal_tolerance``
  (either heading with ``symmetric_yaw_tolerance``); the stopped checker also needs the
  measured speed within ``trans_stopped_velocity`` (``hypot(vx, vy)``) and ``|wz|`` within
  ``rot_stopped_velocity``.

Velocities are (vx, wz) or (vx, vy, wz); plans are (N, >= 2) arrays of positions, or the remaining
plan's length in metres where the caller tracks it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar, Mapping

import numpy as np

from .nav2_plugin_params import PluginParams, make_plugin

__all__ = ["DEFAULT_GOAL_CHECKER", "GOAL_CHECKERS", "SimpleGoalChecker", "SimpleGoalCheckerParams", "StoppedGoalChecker",
           "StoppedGoalCheckerParams", "make_goal_checker", "path_length", "shortest_angular_distance"]

_NONNEG = (0.0, True, None)


def shortest_angular_distance(a: float, b: float) -> float:
    """angles::shortest_angular_distance(a, b): b - a wrapped to [-pi, pi]."""
    d = math.fmod(b - a + math.pi, 2.0 * math.pi)
    if d < 0.0:
        d += 2.0 * math.pi
    return d - math.pi


def path_length(poses) -> float:
    """nav2_util calculate_path_length: the sum of the segment lengths (0 for fewer than two poses)."""
    p = np.asarray(poses, dtype=np.float64)
    if p.ndim != 2 or len(p) < 2:
        return 0.0
    return float(np.hypot(np.diff(p[:, 0]), np.diff(p[:, 1])).sum())


def _twist(velocity) -> tuple[float, float, float]:
    v = tuple(float(q) for q in velocity)
    if len(v) == 2:
        return v[0], 0.0, v[1]
    if len(v) == 3:
        return v
    raise ValueError(f"velocity must be (vx, wz) or (vx, vy, wz), got {velocity!r}")


@dataclass(frozen=True)
class SimpleGoalCheckerParams(PluginParams):
    """nav2_controller::SimpleGoalChecker parameters, Nav2 main's defaults."""

    xy_goal_tolerance: float = 0.25
    xy_goal_tolerance_buffer: float = 0.0
    yaw_goal_tolerance: float = 0.25
    path_length_tolerance: float = 1.0
    stateful: bool = True
    symmetric_yaw_tolerance: bool = False

    _RANGES: ClassVar = {"xy_goal_tolerance": _NONNEG, "xy_goal_tolerance_buffer": _NONNEG,
                         "yaw_goal_tolerance": _NONNEG, "path_length_tolerance": _NONNEG}


@dataclass(frozen=True)
class StoppedGoalCheckerParams(SimpleGoalCheckerParams):
    """nav2_controller::StoppedGoalChecker: the simple checker's and the stopped velocities."""

    rot_stopped_velocity: float = 0.25
    trans_stopped_velocity: float = 0.25

    _RANGES: ClassVar = {**SimpleGoalCheckerParams._RANGES, "rot_stopped_velocity": _NONNEG,
                         "trans_stopped_velocity": _NONNEG}


#: The closed loop's goal checker when neither file nor caller says otherwise: the project's
#: tolerances (5 cm, 0.1 rad; tighter than Nav2's 0.25 / 0.25, so runs end at the goal).
DEFAULT_GOAL_CHECKER = SimpleGoalCheckerParams(xy_goal_tolerance=0.05, yaw_goal_tolerance=0.1)


class SimpleGoalChecker:
    """Position within ``xy_goal_tolerance`` (latched when stateful) and yaw within ``yaw_goal_tolerance``."""

    params_type: ClassVar = SimpleGoalCheckerParams

    def __init__(self, params: SimpleGoalCheckerParams | None = None):
        self.params = params if params is not None else self.params_type()
        p = self.params
        self._xy_sq = p.xy_goal_tolerance ** 2
        self._reset_sq = (p.xy_goal_tolerance + p.xy_goal_tolerance_buffer) ** 2
        self.check_xy = True

    @property
    def xy_goal_tolerance(self) -> float:
        return self.params.xy_goal_tolerance

    @property
    def yaw_goal_tolerance(self) -> float:
        return self.params.yaw_goal_tolerance

    def reset(self) -> None:
        """A new plan: the position is checked again."""
        self.check_xy = True

    def is_goal_xy_reached(self, pose, goal, velocity=(0.0, 0.0), transformed_plan=()) -> bool:
        p = self.params
        remaining = transformed_plan if isinstance(transformed_plan, (int, float)) else path_length(transformed_plan)
        if remaining > p.path_length_tolerance:
            return False
        dx, dy = float(pose[0]) - float(goal[0]), float(pose[1]) - float(goal[1])
        if self.check_xy:
            if dx * dx + dy * dy > self._xy_sq:
                return False
            if p.stateful:
                self.check_xy = False
        elif p.stateful and p.xy_goal_tolerance_buffer > 0.0 and dx * dx + dy * dy > self._reset_sq:
            self.check_xy = True
            return False
        return True

    def is_goal_reached(self, pose, goal, velocity=(0.0, 0.0), transformed_plan=()) -> bool:
        if not self.is_goal_xy_reached(pose, goal, velocity, transformed_plan):
            return False
        p = self.params
        yaw, goal_yaw = float(pose[2]), float(goal[2])
        if abs(shortest_angular_distance(yaw, goal_yaw)) <= p.yaw_goal_tolerance:
            return True
        return p.symmetric_yaw_tolerance and abs(
            shortest_angular_distance(yaw, goal_yaw + math.pi)) <= p.yaw_goal_tolerance

    def tolerances(self) -> dict[str, float]:
        """getTolerances: what the checker accepts (velocity entries only where it checks them)."""
        p = self.params
        return {"xy": p.xy_goal_tolerance, "yaw": p.yaw_goal_tolerance, "path_length": p.path_length_tolerance}


class StoppedGoalChecker(SimpleGoalChecker):
    """The simple checker, and the measured velocity below the stopped thresholds."""

    params_type: ClassVar = StoppedGoalCheckerParams

    def is_goal_reached(self, pose, goal, velocity=(0.0, 0.0), transformed_plan=()) -> bool:
        if not super().is_goal_reached(pose, goal, velocity, transformed_plan):
            return False
        vx, vy, wz = _twist(velocity)
        p = self.params
        return abs(wz) <= p.rot_stopped_velocity and math.hypot(vx, vy) <= p.trans_stopped_velocity

    def tolerances(self) -> dict[str, float]:
        p = self.params
        return {**super().tolerances(), "trans_stopped_velocity": p.trans_stopped_velocity,
                "rot_stopped_velocity": p.rot_stopped_velocity}


#: Goal checkers by their Nav2 plugin class name.
GOAL_CHECKERS: Mapping[str, type] = {"SimpleGoalChecker": SimpleGoalChecker, "StoppedGoalChecker": StoppedGoalChecker}


def make_goal_checker(plugin: str = "SimpleGoalChecker", values: Mapping[str, Any] | None = None, *,
                      source: str = "goal_checker") -> SimpleGoalChecker:
    """The goal checker ``plugin`` (``nav2_controller::`` prefix optional) with ``values``' parameters."""
    return make_plugin(GOAL_CHECKERS, plugin, values, kind="goal checker", source=source)
