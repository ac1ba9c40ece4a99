"""The controller server's own rules (nav2_controller ``controller_server.cpp``), apart from its plugins.

* ``failure_tolerance``: a controller that finds no valid command (RPP's collision ahead) makes
  the server publish a zero command and try again; once more than ``failure_tolerance`` seconds
  have passed since the last valid command (or since FollowPath started), FollowPath fails.
  0 fails at the first invalid command; -1 never gives up.
* the measured velocity handed to the controller and the goal checker is thresholded: a
  component whose magnitude does not exceed ``min_{x,y,theta}_velocity_threshold`` reads 0.
* ``controller_frequency``: the control period (the closed loop's rate).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from ..errors import ConfigError
from .nav2_plugin_params import PluginParams

__all__ = ["ControllerPatience", "ControllerServerParams", "thresholded_twist"]


@dataclass(frozen=True)
class ControllerServerParams(PluginParams):
    """controller_server parameters (Nav2 names, Nav2 main's defaults)."""

    controller_frequency: float = 20.0
    failure_tolerance: float = 0.0
    min_x_velocity_threshold: float = 0.0001
    min_y_velocity_threshold: float = 0.0001
    min_theta_velocity_threshold: float = 0.0001

    _RANGES: ClassVar = {"controller_frequency": (0.0, False, None), "failure_tolerance": (-1.0, True, None),
                         "min_x_velocity_threshold": (0.0, True, None), "min_y_velocity_threshold": (0.0, True, None),
                         "min_theta_velocity_threshold": (0.0, True, None)}

    def __post_init__(self) -> None:
        super().__post_init__()
        if -1.0 < self.failure_tolerance < 0.0:
            raise ConfigError(f"failure_tolerance must be >= 0 s or -1 (never give up), got {self.failure_tolerance!r}")


def thresholded_twist(velocity, params: ControllerServerParams = ControllerServerParams()) -> tuple[float, ...]:
    """getThresholdedTwist: (vx, wz) or (vx, vy, wz) with each component at or below its threshold set to 0."""
    v = tuple(float(q) for q in velocity)
    if len(v) == 2:
        th = (params.min_x_velocity_threshold, params.min_theta_velocity_threshold)
    else:
        th = (params.min_x_velocity_threshold, params.min_y_velocity_threshold, params.min_theta_velocity_threshold)
    return tuple(q if abs(q) > t else 0.0 for q, t in zip(v, th))


class ControllerPatience:
    """The ``failure_tolerance`` clock of one FollowPath: :meth:`valid` after each valid command,
    :meth:`exceeded` after an invalid one (whether FollowPath fails now)."""

    def __init__(self, failure_tolerance: float):
        self.failure_tolerance = float(failure_tolerance)
        self.last_valid: float | None = None

    def start(self, t: float) -> None:
        """FollowPath starts (or restarts): the clock counts from ``t``."""
        self.last_valid = float(t)

    def valid(self, t: float) -> None:
        self.last_valid = float(t)

    def exceeded(self, t: float) -> bool:
        """An invalid command at ``t``: True when FollowPath must fail (the server then stops the clock)."""
        tol = self.failure_tolerance
        if self.last_valid is None:
            self.last_valid = float(t)
        if tol == -1.0:
            return False
        if tol <= 0.0 or float(t) - self.last_valid > tol:
            self.last_valid = None
            return True
        return False
