"""Orientation filter: ROS global_planner's modes, without its bugs.

Modes (``PlannerParams.orientation_mode``):

- ``none``: leave the yaws as the planner made them (0, the goal keeps its yaw);
- ``forward``: each pose faces the next one (position derivative over
  ``window_size`` poses on either side); the last keeps the goal yaw;
- ``backward`` / ``leftward`` / ``rightward``: forward + pi / - pi/2 / + pi/2;
- ``interpolate`` (the paper's, Eq. 15): yaw_i = yaw_start + i * shortest_angular_distance(yaw_start, yaw_goal) / (n - 1);
- ``forward_then_interpolate``: forward, then interpolate from the last pose
  whose forward yaw differs from the final straight stretch by more than
  0.35 rad to the goal.

Fixed relative to global_planner: one pose (n = 1) no longer divides by zero
(it takes the goal yaw), and interpolation over [i0, i1] uses the offset
``i - i0`` instead of the absolute index ``i``; short paths (n < 3) no longer
index before the start.
"""

from __future__ import annotations

import math

import numpy as np

from .params import ORIENTATION_MODES


def normalize_angle(a):
    """Wrap to [-pi, pi)."""
    return (np.asarray(a) + math.pi) % (2 * math.pi) - math.pi


def shortest_angular_distance(a: float, b: float) -> float:
    return float(normalize_angle(b - a))


def _forward(poses: np.ndarray, window: int) -> None:
    n = len(poses)
    if n < 2:
        return
    idx = np.arange(n - 1)
    i0 = np.maximum(0, idx - window)
    i1 = np.minimum(n - 1, idx + window)
    dx = poses[i1, 0] - poses[i0, 0]
    dy = poses[i1, 1] - poses[i0, 1]
    poses[:-1, 2] = np.arctan2(dy, dx)


def _interpolate(poses: np.ndarray, i0: int, i1: int) -> None:
    if i1 <= i0:
        return
    y0 = float(poses[i0, 2])
    diff = shortest_angular_distance(y0, float(poses[i1, 2]))
    k = np.arange(i1 - i0 + 1)
    poses[i0:i1 + 1, 2] = normalize_angle(y0 + diff * k / (i1 - i0))


def apply_orientation(poses: np.ndarray, mode: str, *, start_yaw: float, goal_yaw: float,
                      window_size: int = 1) -> np.ndarray:
    """Return a copy of ``poses`` (N x 3) with yaws set by ``mode``; pose N-1 ends at the goal yaw."""
    if mode not in ORIENTATION_MODES:
        raise ValueError(f"unknown orientation mode {mode!r}")
    out = np.array(poses, dtype=np.float64, copy=True)
    n = len(out)
    if n == 0:
        return out
    out[-1, 2] = goal_yaw
    if n == 1:
        return out
    if mode == "none":
        return out
    if mode == "interpolate":
        out[0, 2] = start_yaw
        _interpolate(out, 0, n - 1)
        return out
    _forward(out, window_size)
    if mode == "forward":
        return out
    if mode == "backward":
        out[:-1, 2] = normalize_angle(out[:-1, 2] + math.pi)
        return out
    if mode == "leftward":
        out[:-1, 2] = normalize_angle(out[:-1, 2] - math.pi / 2)
        return out
    if mode == "rightward":
        out[:-1, 2] = normalize_angle(out[:-1, 2] + math.pi / 2)
        return out
    # forward_then_interpolate
    i = max(n - 3, 0)
    last = float(out[i, 2])
    while i > 0:
        if abs(shortest_angular_distance(float(out[i - 1, 2]), last)) > 0.35:
            break
        i -= 1
    out[0, 2] = start_yaw
    _interpolate(out, i, n - 1)
    return out
