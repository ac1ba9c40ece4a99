"""RPP's collision check of the command about to be sent (nav2_regulated_pure_pursuit_controller
``CollisionChecker::isCollisionImminent``), on the local cost map.

1. The current pose is checked first: a robot already in collision gets no command.
2. The command (v, w) is integrated from the robot's pose in steps of ``projection_time``:
   one cell (``resolution / |v|``) when driving, and when turning in place (|v| < 0.01 and
   |w| > 0.01) the time in which the circumscribed radius sweeps one cell
   (``2 sin(resolution / 2 / r_max) / |w|``). Reversing (v < 0) is projected the same way.
3. Steps continue while ``i * projection_time < max_allowed_time_to_collision_up_to_carrot``
   (i counts from 2 at the first projected pose, as the C++ increments before it projects),
   and stop once a pose lies farther than the carrot distance from the robot (the command is
   no longer meaningful beyond it).
4. With ``min_distance_to_obstacle`` > 0 the horizon is at least that distance at
   ``max(|v|, min_approach_linear_velocity)``, and with a velocity-scaled lookahead the
   distance limit is ``max(carrot, min(min_distance_to_obstacle, path end))`` (or
   ``max(carrot, min_distance_to_obstacle)`` with ``allow_obstacle_checking_beyond_goal``),
   capped at ``max_lookahead_dist``.

Each pose is judged by :func:`gpp_sim.nav.footprint_check.pose_collides` (footprint cost,
centre off the map is no collision, tracked unknown is free).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from .footprint_check import pose_collides, robot_footprint
from ..kernels import njit
from .nav2_plugin_params import PluginParams

__all__ = ["RppCollisionParams", "is_collision_imminent", "projected_collision", "simulation_limits"]


@dataclass(frozen=True)
class RppCollisionParams(PluginParams):
    """RPP's collision-check parameters (Nav2 names, Nav2 main's defaults)."""

    use_collision_detection: bool = True
    max_allowed_time_to_collision_up_to_carrot: float = 1.0
    min_distance_to_obstacle: float = -1.0
    use_velocity_scaled_lookahead_dist: bool = False
    allow_obstacle_checking_beyond_goal: bool = False
    max_lookahead_dist: float = 0.9
    min_approach_linear_velocity: float = 0.05

    _RANGES: ClassVar = {"max_allowed_time_to_collision_up_to_carrot": (0.0, True, None),
                         "min_distance_to_obstacle": (-math.inf, False, None),
                         "max_lookahead_dist": (0.0, False, None),
                         "min_approach_linear_velocity": (0.0, True, None)}


def simulation_limits(params: RppCollisionParams, v: float, carrot_dist: float,
                      dist_to_path_end: float) -> tuple[float, float]:
    """(time horizon s, distance limit m) of the projection, as isCollisionImminent sets them."""
    max_time, limit = params.max_allowed_time_to_collision_up_to_carrot, float(carrot_dist)
    if params.min_distance_to_obstacle > 0.0:
        d = params.min_distance_to_obstacle
        max_time = max(max_time, d / max(abs(v), params.min_approach_linear_velocity))
        if params.use_velocity_scaled_lookahead_dist:
            base = max(carrot_dist, d if params.allow_obstacle_checking_beyond_goal else min(d, dist_to_path_end))
            limit = min(base, params.max_lookahead_dist)
    return max_time, limit


@njit(cache=True)
def _imminent(cost, ox, oy, res, poly, radius, x, y, th, v, w, max_time, limit, track_unknown):
    """The check on raw arrays; ``radius`` is the circle's, the polygon's farthest vertex counts instead."""
    if pose_collides(cost, ox, oy, res, poly, x, y, th, track_unknown):
        return True
    r_max = radius
    if poly.shape[0]:
        r_max = 0.0
        for k in range(poly.shape[0]):
            r_max = max(r_max, math.hypot(poly[k, 0], poly[k, 1]))
    if abs(v) < 0.01 and abs(w) > 0.01:
        dt = 2.0 * math.sin(0.5 * res / r_max) / abs(w)
    elif v != 0.0:
        dt = res / abs(v)
    else:
        return False                    # no motion to project (the C++ step would be infinite)
    x0, y0 = x, y
    i = 1
    while i * dt < max_time:
        i += 1
        x += dt * v * math.cos(th)
        y += dt * v * math.sin(th)
        th += dt * w
        if math.hypot(x - x0, y - y0) > limit:
            break
        if pose_collides(cost, ox, oy, res, poly, x, y, th, track_unknown):
            return True
    return False


def is_collision_imminent(costmap, pose, v: float, w: float, carrot_dist: float, dist_to_path_end: float,
                          params: RppCollisionParams = RppCollisionParams(), polygon=None) -> bool:
    """Whether the command (v, w) from ``pose`` (x, y, yaw) collides on ``costmap`` (the local
    ``Costmap``) within RPP's horizon. ``polygon`` defaults to the cost map's own footprint
    (its ``footprint`` polygon, else the circle of ``robot_radius``)."""
    max_time, limit = simulation_limits(params, v, carrot_dist, dist_to_path_end)
    return projected_collision(costmap, pose, v, w, max_time, limit, polygon)


def projected_collision(costmap, pose, v: float, w: float, max_time: float, limit: float, polygon=None) -> bool:
    """The projection itself, for a horizon of ``max_time`` s and ``limit`` m already worked out;
    ``polygon`` an (n, 2) float64 array (base frame) or None."""
    cp = costmap.params
    poly = robot_footprint(cp) if polygon is None else np.asarray(polygon, dtype=np.float64)
    f = costmap.frame
    return bool(_imminent(costmap.cost, float(f.origin_x), float(f.origin_y), float(f.resolution), poly,
                          max(cp.robot_radius, 1e-9), float(pose[0]), float(pose[1]), float(pose[2]), float(v),
                          float(w), float(max_time), float(limit), bool(cp.track_unknown_space)))
