"""Nav2's progress checkers (nav2_controller plugins SimpleProgressChecker and PoseProgressChecker).

``check(pose, t)`` is false (no progress) once the robot has stayed within
``required_movement_radius`` of the baseline pose for more than ``movement_time_allowance``
seconds; moving farther than the radius (strictly) resets the baseline to the current pose
and time. The first check after :meth:`SimpleProgressChecker.reset` sets the baseline. There
is no exemption near the goal: the goal checker ends the run first, or the robot must keep
moving. The pose checker also counts a rotation by more than ``required_movement_angle`` as
progress. Time is the caller's (simulated) clock.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar, Mapping

from .goal_checkers import shortest_angular_distance
from .nav2_plugin_params import PluginParams, make_plugin

__all__ = ["PROGRESS_CHECKERS", "PoseProgressChecker", "PoseProgressCheckerParams", "SimpleProgressChecker",
           "SimpleProgressCheckerParams", "make_progress_checker"]


@dataclass(frozen=True)
class SimpleProgressCheckerParams(PluginParams):
    """nav2_controller::SimpleProgressChecker parameters, Nav2 main's defaults."""

    required_movement_radius: float = 0.5
    movement_time_allowance: float = 10.0

    _RANGES: ClassVar = {"required_movement_radius": (0.0, True, None), "movement_time_allowance": (0.0, True, None)}


@dataclass(frozen=True)
class PoseProgressCheckerParams(SimpleProgressCheckerParams):
    """nav2_controller::PoseProgressChecker: also ``required_movement_angle`` (rad)."""

    required_movement_angle: float = 0.5

    _RANGES: ClassVar = {**SimpleProgressCheckerParams._RANGES, "required_movement_angle": (0.0, True, None)}


class SimpleProgressChecker:
    """Fails when the robot stays within a radius of its baseline for longer than the allowance."""

    params_type: ClassVar = SimpleProgressCheckerParams

    def __init__(self, params: SimpleProgressCheckerParams | None = None):
        self.params = params if params is not None else self.params_type()
        self.reset()

    @property
    def radius(self) -> float:
        return self.params.required_movement_radius

    @property
    def allowance(self) -> float:
        return self.params.movement_time_allowance

    def reset(self) -> None:
        """Forget the baseline: the next check sets it."""
        self.baseline = None
        self.baseline_t = 0.0

    def moved_enough(self, pose) -> bool:
        b = self.baseline
        return math.hypot(float(pose[0]) - b[0], float(pose[1]) - b[1]) > self.params.required_movement_radius

    def check(self, pose, t: float) -> bool:
        """Whether the robot is making progress at time ``t`` (seconds)."""
        if self.baseline is None or self.moved_enough(pose):
            self.baseline = tuple(float(q) for q in pose[:3]) if len(pose) >= 3 else (float(pose[0]), float(pose[1]), 0.0)
            self.baseline_t = float(t)
            return True
        return not (float(t) - self.baseline_t > self.params.movement_time_allowance)


class PoseProgressChecker(SimpleProgressChecker):
    """Progress is a move beyond the radius or a turn beyond ``required_movement_angle``."""

    params_type: ClassVar = PoseProgressCheckerParams

    def moved_enough(self, pose) -> bool:
        turned = abs(shortest_angular_distance(self.baseline[2], float(pose[2]))) > self.params.required_movement_angle
        return super().moved_enough(pose) or turned


#: Progress checkers by their Nav2 plugin class name.
PROGRESS_CHECKERS: Mapping[str, type] = {"SimpleProgressChecker": SimpleProgressChecker,
                                         "PoseProgressChecker": PoseProgressChecker}


def make_progress_checker(plugin: str = "SimpleProgressChecker", values: Mapping[str, Any] | None = None, *,
                          source: str = "progress_checker") -> SimpleProgressChecker:
    """The progress checker ``plugin`` (``nav2_controller::`` prefix optional) with ``values``' parameters."""
    return make_plugin(PROGRESS_CHECKERS, plugin, values, kind="progress checker", source=source)
