"""Regulated Pure Pursuit's building blocks as nav2_regulated_pure_pursuit_controller defines them
(``regulated_pure_pursuit_controller.cpp`` and ``regulation_functions.hpp``), each a pure function
of the same inputs as Nav2's, so its unit tests' numbers apply unchanged.

``params`` is a :class:`gpp_sim.nav.control.RegulatedPurePursuitParams` (``desired_linear_vel`` is
Nav2's ``max_linear_vel`` under its older name). Poses and points given "in the robot frame" are
(x forward, y left) relative to the robot; paths are (N, >= 2) arrays.
"""

from __future__ import annotations

import math

import numpy as np

from ..kernels import njit
from ..map.costmap import FREE_SPACE, NO_INFORMATION

__all__ = ["apply_constraints", "approach_scaling", "approach_velocity_constraint", "approach_velocity_scaling_factor",
           "calculate_curvature", "cost_constraint", "curvature_constraint", "lookahead_distance",
           "rotate_to_heading", "should_rotate_to_goal_heading", "should_rotate_to_path"]


def lookahead_distance(params, speed: float) -> float:
    """getLookAheadDistance: ``lookahead_dist``, or |v| ``lookahead_time`` clamped to
    [``min_lookahead_dist``, ``max_lookahead_dist``] with a velocity-scaled lookahead."""
    return _lookahead(params.use_velocity_scaled_lookahead_dist, params.lookahead_dist, params.lookahead_time,
                      params.min_lookahead_dist, params.max_lookahead_dist, float(speed))


@njit(cache=True)
def _lookahead(scaled, lookahead_dist, lookahead_time, lo, hi, speed):
    """:func:`lookahead_distance` on the parameters' values (the compiled controller calls it)."""
    if not scaled:
        return lookahead_dist
    return min(max(abs(speed) * lookahead_time, lo), hi)


@njit(cache=True)
def calculate_curvature(x: float, y: float) -> float:
    """calculateCurvature: 2 y / d^2 for the carrot at (x, y) in the robot frame; 0 when d^2 <= 0.001."""
    d2 = x * x + y * y
    return 2.0 * y / d2 if d2 > 0.001 else 0.0


def should_rotate_to_path(params, carrot_xy, x_vel_sign: float = 1.0) -> tuple[bool, float]:
    """shouldRotateToPath: (rotate?, angle to the carrot), the angle taken from behind when reversing."""
    angle = math.atan2(float(carrot_xy[1]), float(carrot_xy[0]))
    if x_vel_sign < 0.0:
        angle = math.remainder(angle + math.pi, 2.0 * math.pi)
    return params.use_rotate_to_heading and abs(angle) > params.rotate_to_heading_min_angle, angle


def should_rotate_to_goal_heading(params, goal_checker, robot_pose, goal_pose, speed, transformed_plan) -> bool:
    """shouldRotateToGoalHeading: with rotate to heading, whether the goal checker has the goal's position."""
    return params.use_rotate_to_heading and goal_checker.is_goal_xy_reached(robot_pose, goal_pose, speed,
                                                                            transformed_plan)


def rotate_to_heading(params, angle_to_path: float, angular_speed: float, dt: float) -> tuple[float, float]:
    """rotateToHeading: (0, w) with w = ±``rotate_to_heading_angular_vel`` kept within ``max_angular_accel``
    dt of the current angular speed, then no faster than sqrt(2 a |angle|), so it can stop in time."""
    return 0.0, _heading_rate(params.rotate_to_heading_angular_vel, params.max_angular_accel, float(angle_to_path),
                              float(angular_speed), float(dt))


@njit(cache=True)
def _heading_rate(heading_vel, a, angle_to_path, angular_speed, dt):
    """The w of :func:`rotate_to_heading` on the parameters' values."""
    sign = 1.0 if angle_to_path > 0.0 else -1.0
    w = min(max(sign * heading_vel, angular_speed - a * dt), angular_speed + a * dt)
    stop = math.sqrt(2.0 * a * abs(angle_to_path))
    if abs(w) > stop:
        w = sign * stop
    return w


@njit(cache=True)
def curvature_constraint(linear_vel: float, curvature: float, min_radius: float) -> float:
    """curvatureConstraint: v r / r_min on turns tighter than ``min_radius``."""
    radius = abs(1.0 / curvature) if curvature != 0.0 else math.inf
    if radius < min_radius:
        return linear_vel * (1.0 - abs(radius - min_radius) / min_radius)
    return linear_vel


def cost_constraint(linear_vel: float, pose_cost: float, inscribed_radius: float, params,
                    inflation_cost_scaling_factor: float | None = None) -> float:
    """costConstraint: the obstacle distance implied by the cost under the robot (the inflation formula
    inverted, with 253 as Nav2 writes it) below ``cost_scaling_dist`` scales v by gain d / cost_scaling_dist."""
    if pose_cost in (float(NO_INFORMATION), float(FREE_SPACE)):
        return linear_vel
    k = inflation_cost_scaling_factor if inflation_cost_scaling_factor is not None else params.inflation_cost_scaling_factor
    if k is None:
        raise ValueError("cost regulation needs inflation_cost_scaling_factor (or the cost map's cost_scaling_factor)")
    return _cost_scaled(float(linear_vel), float(pose_cost), float(inscribed_radius), float(k),
                        params.cost_scaling_dist, params.cost_scaling_gain)


@njit(cache=True)
def _cost_scaled(linear_vel, pose_cost, inscribed_radius, k, cost_scaling_dist, cost_scaling_gain):
    """:func:`cost_constraint` of a cost that is neither free nor unknown, on the parameters' values."""
    d = (k * inscribed_radius - math.log(pose_cost) + math.log(253.0)) / k
    if d < cost_scaling_dist:
        return linear_vel * (cost_scaling_gain * d / cost_scaling_dist)
    return linear_vel


def _path_length(path) -> float:
    p = np.asarray(path, dtype=np.float64)
    return float(np.hypot(np.diff(p[:, 0]), np.diff(p[:, 1])).sum()) if len(p) > 1 else 0.0


@njit(cache=True)
def approach_scaling(remaining_m: float, dist_to_end_m: float, approach_velocity_scaling_dist: float) -> float:
    """The approach factor from the remaining path length and the straight distance to its end."""
    if remaining_m < approach_velocity_scaling_dist:
        return dist_to_end_m / approach_velocity_scaling_dist
    return 1.0


def approach_velocity_scaling_factor(path_in_robot_frame, approach_velocity_scaling_dist: float) -> float:
    """approachVelocityScalingFactor: once the remaining path is shorter than the scaling distance, the
    straight distance to its last pose over that distance; 1 before."""
    p = np.asarray(path_in_robot_frame, dtype=np.float64)
    return approach_scaling(_path_length(p), math.hypot(p[-1, 0], p[-1, 1]), approach_velocity_scaling_dist)


def approach_velocity_constraint(constrained_linear_vel: float, path_in_robot_frame, min_approach_velocity: float,
                                 approach_velocity_scaling_dist: float, *, scaling: float | None = None) -> float:
    """approachVelocityConstraint: v scaled on the approach, not below ``min_approach_velocity`` (nor above v);
    ``scaling`` given (from :func:`approach_scaling`) stands in for the path."""
    if scaling is None:
        scaling = approach_velocity_scaling_factor(path_in_robot_frame, approach_velocity_scaling_dist)
    return _approach_limited(constrained_linear_vel, scaling, min_approach_velocity)


@njit(cache=True)
def _approach_limited(v, scaling, min_approach_velocity):
    """:func:`approach_velocity_constraint`'s arithmetic: v scaled, not below the minimum nor above v."""
    return min(v, max(v * scaling, min_approach_velocity))


def apply_constraints(params, curvature: float, pose_cost: float, path_in_robot_frame, linear_vel: float,
                      sign: float = 1.0, *, inscribed_radius: float = 0.0,
                      inflation_cost_scaling_factor: float | None = None) -> float:
    """applyConstraints: the curvature and cost regulations (the lower wins), floored at
    ``regulated_linear_scaling_min_speed``, the approach regulation, |v| clamped to the maximum, signed."""
    curvature_vel = cost_vel = linear_vel
    if params.use_regulated_linear_velocity_scaling:
        curvature_vel = curvature_constraint(linear_vel, curvature, params.regulated_linear_scaling_min_radius)
    if params.use_cost_regulated_linear_velocity_scaling:
        cost_vel = cost_constraint(linear_vel, pose_cost, inscribed_radius, params, inflation_cost_scaling_factor)
    v = max(min(cost_vel, curvature_vel), params.regulated_linear_scaling_min_speed)
    v = approach_velocity_constraint(v, path_in_robot_frame, params.min_approach_linear_velocity,
                                     params.approach_velocity_scaling_dist)
    return sign * min(max(abs(v), 0.0), params.desired_linear_vel)
