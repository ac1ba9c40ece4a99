"""Regulated Pure Pursuit follower alone, on an exactly integrated kinematic unicycle at 20 Hz.

Cross-track errors are measured by an independent brute-force distance to the plan
polyline, not by the controller's own attribute (which is checked against it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest

from gpp_sim.nav.control import (
    CONTROLLERS,
    RegulatedPurePursuit,
    RegulatedPurePursuitParams,
    make_controller,
    twist_from_wheel_speeds,
    wheel_speeds,
)
from gpp_sim.map.costmap import Costmap, CostmapParams, cost_of_distance
from gpp_sim.errors import ConfigError, InvalidPoseError
from gpp_sim.map.grid import GridFrame

DT = 0.05


# ----------------------------------------------------------------------------- helpers

def unicycle_step(x: float, y: float, th: float, v: float, w: float, dt: float) -> tuple[float, float, float]:
    """Exact integration of a unicycle under constant (v, w) for dt."""
    if abs(w) > 1e-12:
        x += v / w * (math.sin(th + w * dt) - math.sin(th))
        y -= v / w * (math.cos(th + w * dt) - math.cos(th))
    else:
        x += v * dt * math.cos(th)
        y += v * dt * math.sin(th)
    return x, y, th + w * dt


def polyline_distance(px: float, py: float, path: np.ndarray) -> float:
    """Brute-force distance from a point to every segment of the polyline."""
    if len(path) == 1:
        return math.hypot(px - path[0, 0], py - path[0, 1])
    a, b = path[:-1, :2], path[1:, :2]
    d = b - a
    l2 = np.maximum((d ** 2).sum(1), 1e-300)
    u = np.clip(((px - a[:, 0]) * d[:, 0] + (py - a[:, 1]) * d[:, 1]) / l2, 0.0, 1.0)
    return float(np.min(np.hypot(a[:, 0] + u * d[:, 0] - px, a[:, 1] + u * d[:, 1] - py)))


@dataclass
class Run:
    ctrl: RegulatedPurePursuit
    t: np.ndarray
    pose: np.ndarray     # pose at which each command was computed
    cmd: np.ndarray      # (v, w) commanded
    cte: np.ndarray      # oracle cross-track error at each pose
    cte_ctrl: np.ndarray  # controller's cross_track_error
    progress: np.ndarray
    carrot_arc: np.ndarray
    mode: list[str]

    @property
    def final(self) -> np.ndarray:
        return self.pose[-1]


def drive(path: np.ndarray, start, *, t_max: float = 60.0, costmap=None, **params) -> Run:
    ctrl = make_controller("regulated_pure_pursuit", **params)
    ctrl.reset(path, costmap=costmap)
    x, y, th = start
    v = w = 0.0
    rows, modes = [], []
    t = 0.0
    for _ in range(int(round(t_max / DT))):
        v, w = ctrl.command((x, y, th), (v, w), t)
        rows.append((t, x, y, th, v, w, polyline_distance(x, y, path), ctrl.cross_track_error,
                     ctrl.progress_m, ctrl.carrot_arc_m))
        modes.append(ctrl.mode)
        if ctrl.goal_reached:
            break
        x, y, th = unicycle_step(x, y, th, v, w, DT)
        t += DT
    r = np.array(rows)
    return Run(ctrl, r[:, 0], r[:, 1:4], r[:, 4:6], r[:, 6], r[:, 7], r[:, 8], r[:, 9], modes)


def line_path(length: float = 5.0, step: float = 0.05, yaw_goal: float = 0.0) -> np.ndarray:
    n = int(round(length / step)) + 1
    p = np.c_[np.linspace(0.0, length, n), np.zeros(n), np.zeros(n)]
    p[-1, 2] = yaw_goal
    return p


def circle_path(radius: float, n: int = 400, turns: float = 1.0) -> np.ndarray:
    """Counter-clockwise circle through the origin, tangent to +x there."""
    a = np.linspace(0.0, 2.0 * math.pi * turns, n)
    return np.c_[radius * np.sin(a), radius - radius * np.cos(a), a]


def corner_path(leg: float = 3.0, step: float = 0.05) -> np.ndarray:
    n = int(round(leg / step))
    a = np.c_[np.linspace(0.0, leg, n + 1), np.zeros(n + 1), np.zeros(n + 1)]
    b = np.c_[np.full(n, leg), np.linspace(step, leg, n), np.full(n, math.pi / 2)]
    return np.r_[a, b]


def yaw_error(a: float, b: float) -> float:
    return abs(math.remainder(a - b, 2.0 * math.pi))


def assert_arrived(run: Run, path: np.ndarray, xy_tol: float = 0.05, yaw_tol: float = 0.1) -> None:
    assert run.ctrl.goal_reached, f"did not finish; last mode {run.mode[-1]}, final pose {run.final}"
    assert math.hypot(run.final[0] - path[-1, 0], run.final[1] - path[-1, 1]) <= xy_tol + 1e-9
    assert yaw_error(run.final[2], path[-1, 2]) <= yaw_tol
    assert tuple(run.cmd[-1]) == (0.0, 0.0)


# ----------------------------------------------------------------------------- tracking

def test_straight_line_tracks_and_arrives():
    path = line_path(5.0)
    run = drive(path, (0.0, 0.05, 0.0))  # 5 cm to the side of the path
    settled = run.t >= 3.0
    assert run.cte[settled].max() < 0.01
    assert_arrived(run, path)
    # Reaches the desired speed on the straight and takes about length / speed.
    assert run.cmd[:, 0].max() == pytest.approx(0.22)
    assert run.t[-1] < 5.0 / 0.22 * 1.3
    np.testing.assert_allclose(run.cte_ctrl, run.cte, atol=1e-9)


def test_circle_cross_track_bound():
    path = circle_path(1.0, n=400)  # closed loop: the goal is the start
    run = drive(path, (0.0, 0.0, 0.0))
    assert run.cte.max() < 0.03
    assert_arrived(run, path)
    # It went all the way round (the start is not taken for the goal).
    assert run.progress.max() > 0.95 * 2.0 * math.pi
    assert run.pose[:, 1].max() > 1.95
    # Radius 1 m > regulated_linear_scaling_min_radius: full speed on the circle.
    track = np.array([m == "track" for m in run.mode]) & (run.progress < 5.0)
    assert np.median(run.cmd[track, 0]) == pytest.approx(0.22)


def test_right_angle_corner_cross_track_bound():
    path = corner_path(3.0)
    run = drive(path, (0.0, 0.0, 0.0), lookahead_dist=0.35)
    assert run.cte.max() < 0.10
    assert_arrived(run, path)
    # Cross-track error is small again once the robot is well onto the second leg.
    late = run.pose[:, 1] > 1.5
    assert run.cte[late].max() < 0.01


def test_rotates_to_heading_when_path_starts_behind():
    path = line_path(3.0)
    run = drive(path, (0.0, 0.0, math.pi))
    first = run.mode[:5]
    assert all(m == "rotate_to_path" for m in first)
    # Rotating in place: no forward speed until the carrot is within the heading angle.
    rot = np.array([m == "rotate_to_path" for m in run.mode])
    n_rot = int(np.argmin(rot))  # first non-rotating step
    assert n_rot > 5 and not rot[n_rot:].any()
    assert np.all(run.cmd[:n_rot, 0] == 0.0)
    assert np.all(np.abs(run.cmd[1:n_rot, 1]) > 0.0)
    assert math.hypot(*run.pose[n_rot, :2]) < 1e-9  # has not moved while rotating
    assert yaw_error(run.pose[n_rot, 2], 0.0) <= 0.785 + 1e-9
    assert_arrived(run, path)


def test_final_rotation_to_goal_yaw():
    path = line_path(2.0, yaw_goal=math.pi / 2)
    run = drive(path, (0.0, 0.0, 0.0))
    assert "rotate_to_goal" in run.mode
    i = run.mode.index("rotate_to_goal")
    assert all(m in ("rotate_to_goal", "done") for m in run.mode[i:])
    assert run.cmd[i + 3:, 0].max() == 0.0  # stopped translating within a few steps
    assert_arrived(run, path)
    assert yaw_error(run.final[2], math.pi / 2) <= 0.1


def test_interpolate_curvature_after_goal_extends_the_last_segment():
    path = line_path(2.0)
    ctrl = make_controller("regulated_pure_pursuit", interpolate_curvature_after_goal=True, lookahead_dist=0.3)
    ctrl.reset(path)
    ctrl.command((1.6, 0.0, 0.0), (0.2, 0.0), 0.0)   # progress window reaches the end
    ctrl.command((1.85, 0.02, 0.0), (0.2, 0.0), 0.05)  # 0.15 m before the end, 2 cm to the side
    cx, cy = ctrl.carrot
    assert cy == 0.0 and cx > 2.0
    assert math.hypot(cx - 1.85, cy - 0.02) == pytest.approx(0.3)
    run = drive(path, (0.0, 0.04, 0.0), interpolate_curvature_after_goal=True)
    assert_arrived(run, path)


@pytest.mark.parametrize("refine", [True, False])
def test_goal_approach_inside_tolerance(refine):
    path = line_path(2.0, yaw_goal=-1.0)
    run = drive(path, (0.0, 0.01, 0.0), approach_goal_within_tolerance=refine)
    assert_arrived(run, path)
    err = math.hypot(run.final[0] - 2.0, run.final[1])
    if refine:
        # Keeps closing on the goal inside the tolerance, then rotates: stops close to it,
        # and settles the yaw well inside its tolerance.
        assert "approach_goal" in run.mode
        assert err < 0.005
        assert yaw_error(run.final[2], -1.0) <= 0.025 + 1e-9
    else:
        # Nav2's behaviour: rotates as soon as it is within xy_goal_tolerance.
        assert "approach_goal" not in run.mode
        assert 0.04 < err <= 0.05


def test_approach_scaling_near_goal_is_nav2s_formula():
    path = line_path(3.0)
    run = drive(path, (0.0, 0.0, 0.0), use_regulated_linear_velocity_scaling=False)
    track = np.array([m == "track" for m in run.mode])
    remaining = 3.0 - run.progress
    sel = track & (remaining < 0.6) & (run.t > 1.0)
    assert sel.sum() > 20
    dist = np.hypot(3.0 - run.pose[sel, 0], 0.0 - run.pose[sel, 1])
    expected = np.minimum(0.22, np.maximum(0.22 * dist / 0.6, 0.05))
    np.testing.assert_allclose(run.cmd[sel, 0], expected, rtol=0, atol=1e-12)


# ----------------------------------------------------------------------------- limits

def test_acceleration_and_angular_limits_respected():
    params = dict(max_linear_accel=0.5, max_linear_decel=0.8, max_angular_accel=1.5,
                  max_angular_vel=1.5, rotate_to_heading_angular_vel=1.2)
    for path, start in ((corner_path(2.0), (0.0, 0.0, 0.0)), (line_path(2.0), (0.0, 0.0, math.pi))):
        run = drive(path, start, **params)
        assert run.ctrl.goal_reached
        v, w = run.cmd[:-1, 0], run.cmd[:-1, 1]   # the last row is the final stop (0, 0)
        dv, dw = np.diff(np.r_[0.0, v]), np.diff(np.r_[0.0, w])
        assert dv.max() <= 0.5 * DT + 1e-12
        assert dv.min() >= -0.8 * DT - 1e-12
        assert np.abs(dw).max() <= 1.5 * DT + 1e-12
        assert np.abs(w).max() <= 1.5 + 1e-12
        assert v.min() >= 0.0 and v.max() <= 0.22 + 1e-12
        # The final stop itself is within the limits too.
        assert abs(run.cmd[-2, 0]) <= 0.8 * DT + 1e-12 and abs(run.cmd[-2, 1]) <= 1.5 * DT + 1e-12
        # The limits bind: the unconstrained controller would have jumped faster.
        assert dv.max() == pytest.approx(0.5 * DT)


def test_angular_saturation_keeps_curvature():
    radius = 0.2  # v / R = 1.1 rad/s at 0.22 m/s > max_angular_vel 1.0
    path = circle_path(radius, n=600, turns=1.9)
    run = drive(path, (0.0, 0.0, 0.0), max_angular_vel=1.0, rotate_to_heading_angular_vel=1.0,
                use_regulated_linear_velocity_scaling=False, lookahead_dist=0.25)
    assert_arrived(run, path)
    length = 1.9 * 2 * math.pi * radius
    steady = np.array([m == "track" for m in run.mode]) & (run.t > 2.0) & (run.progress < length - 0.7)
    assert steady.sum() > 10
    v, w = run.cmd[steady, 0], run.cmd[steady, 1]
    np.testing.assert_allclose(w, 1.0, atol=1e-9)
    # w = v * k: v was lowered to keep the path's curvature 1 / R.
    np.testing.assert_allclose(v / w, radius, rtol=0.03)
    assert run.cte[run.t > 2.0].max() < 0.02


def test_curvature_regulation_slows_on_tight_curves():
    radius = 0.3
    path = circle_path(radius, n=450, turns=1.5)
    run = drive(path, (0.0, 0.0, 0.0), regulated_linear_scaling_min_radius=0.9, lookahead_dist=0.3)
    assert_arrived(run, path)
    length = 1.5 * 2 * math.pi * radius
    steady = np.array([m == "track" for m in run.mode]) & (run.t > 2.0) & (run.progress < length - 0.7)
    assert steady.sum() > 10
    # On the circle the carrot's curvature is exactly 1 / R: v = desired * R / min_radius.
    np.testing.assert_allclose(run.cmd[steady, 0], 0.22 * radius / 0.9, rtol=0.03)
    off = drive(path, (0.0, 0.0, 0.0), use_regulated_linear_velocity_scaling=False, lookahead_dist=0.3)
    steady_off = np.array([m == "track" for m in off.mode]) & (off.t > 2.0)
    assert np.median(off.cmd[steady_off, 0]) == pytest.approx(0.22)


def _wall_costmap() -> Costmap:
    """10 m x 2 m at 0.05 m with a wall along the bottom row (cell centres y = 0.025)."""
    frame = GridFrame(200, 40, 0.05)
    occ = np.zeros((40, 200), dtype=np.int8)
    occ[0, :] = 100
    return Costmap.from_occupancy(occ, CostmapParams(), frame=frame)


def test_cost_regulation_slows_near_obstacles():
    cm = _wall_costmap()
    d_wall = 0.25  # path on the centres of row 5: exactly 5 cells from the wall row
    y = 0.025 + d_wall
    path = np.c_[np.linspace(0.5, 4.5, 81), np.full(81, y), np.zeros(81)]
    near = drive(path, (0.5, y, 0.0), t_max=90.0, costmap=cm, use_cost_regulated_linear_velocity_scaling=True)
    assert_arrived(near, path)
    cruise = (near.progress > 0.5) & (near.progress < 3.0)
    expected = 0.22 * d_wall / 0.6  # Nav2: v *= gain * d / cost_scaling_dist
    np.testing.assert_allclose(near.cmd[cruise, 0], expected, rtol=0.01)
    assert near.ctrl.obstacle_distance_m is None or abs(near.ctrl.obstacle_distance_m - d_wall) < 0.01
    # The cost the inversion starts from is costmap_2d's value at that distance.
    row, col = cm.frame.world_to_cell(2.0, y)
    assert int(cm.cost[row, col]) == cost_of_distance(d_wall, 0.105, 0.55, 10.0)

    # Far from the wall (beyond the inflation radius) the speed is not regulated.
    y_far = 1.025
    far_path = path.copy()
    far_path[:, 1] = y_far
    far = drive(far_path, (0.5, y_far, 0.0), costmap=cm, use_cost_regulated_linear_velocity_scaling=True)
    cruise = (far.progress > 0.5) & (far.progress < 3.0)
    np.testing.assert_allclose(far.cmd[cruise, 0], 0.22)
    # A mismatched inflation_cost_scaling_factor changes the recovered distance (so it is used).
    other = drive(path, (0.5, y, 0.0), t_max=10.0, costmap=cm, use_cost_regulated_linear_velocity_scaling=True,
                  inflation_cost_scaling_factor=3.0)
    assert other.ctrl.obstacle_distance_m > 0.5


def test_cost_regulation_needs_a_costmap():
    ctrl = make_controller("regulated_pure_pursuit", use_cost_regulated_linear_velocity_scaling=True)
    with pytest.raises(ConfigError, match="costmap"):
        ctrl.reset(line_path(1.0))


# ----------------------------------------------------------------------------- path progress

def _hairpin() -> np.ndarray:
    """2 m out, a U-turn of radius 0.15 m, 2 m back: the legs are 0.3 m apart."""
    a = np.c_[np.linspace(0.0, 2.0, 81), np.zeros(81)]
    ang = np.linspace(-math.pi / 2, math.pi / 2, 25)[1:-1]
    u = np.c_[2.0 + 0.15 * np.cos(ang), 0.15 + 0.15 * np.sin(ang)]
    b = np.c_[np.linspace(2.0, 0.0, 81), np.full(81, 0.3)]
    return np.c_[np.r_[a, u, b], np.r_[np.zeros(len(a)), ang + math.pi / 2, np.full(len(b), math.pi)]]


def test_hairpin_is_followed_round_the_turn():
    path = _hairpin()
    run = drive(path, (0.0, 0.0, 0.0), lookahead_dist=0.2, min_lookahead_dist=0.1)
    assert_arrived(run, path)
    assert np.all(np.diff(run.progress) >= 0.0)
    # Progress slides along the path; it never skips to the return leg 0.3 m away.
    assert np.diff(run.progress).max() < 0.05
    assert np.all(run.carrot_arc >= run.progress - 1e-12)
    assert run.pose[:, 0].max() > 2.1  # went round the apex (x = 2.15)
    assert run.cte.max() < 0.05


def test_hairpin_with_lookahead_wider_than_the_gap():
    # Pure pursuit cuts across a U-turn narrower than its lookahead; the progress and
    # the carrot still only move forward and the robot finishes on the return leg.
    path = _hairpin()
    run = drive(path, (0.0, 0.0, 0.0), lookahead_dist=0.35)
    assert_arrived(run, path)
    assert np.all(np.diff(run.progress) >= 0.0)
    assert np.all(run.carrot_arc >= run.progress - 1e-12)
    back = run.pose[:, 0] < 0.8
    back &= np.cumsum(run.pose[:, 0] > 1.5) > 0  # on the way back
    assert run.cte[back].max() < 0.01


def test_self_crossing_loop_is_followed():
    # Along x to (2, 0), a full counter-clockwise loop of radius 0.5 back through (2, 0), on to (4, 0).
    a = np.c_[np.linspace(0.0, 2.0, 41), np.zeros(41)]
    ang = np.linspace(0.0, 2.0 * math.pi, 120)[1:]
    loop = np.c_[2.0 + 0.5 * np.sin(ang), 0.5 - 0.5 * np.cos(ang)]
    b = np.c_[np.linspace(2.05, 4.0, 40), np.zeros(40)]
    xy = np.r_[a, loop, b]
    path = np.c_[xy, np.r_[np.zeros(len(a)), ang, np.zeros(len(b))]]
    run = drive(path, (0.0, 0.0, 0.0))
    assert_arrived(run, path)
    assert run.pose[:, 1].max() > 0.9  # went round the top of the loop
    assert np.all(np.diff(run.progress) >= 0.0)
    total = float(np.sum(np.hypot(*np.diff(xy, axis=0).T)))
    assert run.progress[-1] == pytest.approx(total, abs=0.06)


def test_carrot_is_on_the_lookahead_circle():
    path = corner_path(2.0)
    ctrl = make_controller("regulated_pure_pursuit", lookahead_dist=0.4)
    ctrl.reset(path)
    for pose in ((0.5, 0.05, 0.0), (1.8, -0.05, 0.3), (2.0, 0.5, 1.5)):
        ctrl.command(pose, (0.0, 0.0), 0.0)
        cx, cy = ctrl.carrot
        assert math.hypot(cx - pose[0], cy - pose[1]) == pytest.approx(0.4, abs=1e-9)
        assert polyline_distance(cx, cy, path) < 1e-9
        # Curvature is 2 y / L^2 of the carrot in the robot frame.
        yr = -math.sin(pose[2]) * (cx - pose[0]) + math.cos(pose[2]) * (cy - pose[1])
        assert ctrl.curvature == pytest.approx(2.0 * yr / 0.16, rel=1e-9)
    # Near the end, the carrot is the path end.
    ctrl.command((2.0, 1.8, math.pi / 2), (0.1, 0.0), 0.0)
    assert ctrl.carrot == (2.0, 2.0)


def test_velocity_scaled_lookahead():
    ctrl = make_controller("regulated_pure_pursuit", use_velocity_scaled_lookahead_dist=True,
                           min_lookahead_dist=0.25, max_lookahead_dist=0.6, lookahead_time=1.5)
    ctrl.reset(line_path(5.0))
    ctrl.command((1.0, 0.0, 0.0), (0.0, 0.0), 0.0)
    assert ctrl.lookahead == 0.25
    ctrl.command((1.0, 0.0, 0.0), (0.2, 0.0), 0.05)
    assert ctrl.lookahead == pytest.approx(0.3)
    ctrl.command((1.0, 0.0, 0.0), (1.0, 0.0), 0.1)
    assert ctrl.lookahead == 0.6


def test_goal_reached_notification_stops():
    ctrl = make_controller("regulated_pure_pursuit")
    ctrl.reset(line_path(3.0))
    v, w = ctrl.command((0.0, 0.0, 0.0), (0.0, 0.0), 0.0)
    assert v > 0.0
    ctrl.notify_goal_reached()
    assert ctrl.goal_reached
    assert ctrl.command((0.1, 0.0, 0.0), (0.1, 0.0), 0.05) == (0.0, 0.0)
    ctrl.reset(line_path(3.0))  # a new plan starts again
    assert not ctrl.goal_reached
    assert ctrl.command((0.0, 0.0, 0.0), (0.0, 0.0), 0.0)[0] > 0.0


def test_single_pose_plan_rotates_then_stops():
    run = drive(np.array([[1.0, 1.0, 1.0]]), (1.0, 1.0, 0.0), t_max=5.0)
    assert_arrived(run, np.array([[1.0, 1.0, 1.0]]))


def test_final_rotation_gives_up_on_an_unresponsive_robot_within_tolerance():
    # The robot sits 0.06 rad off the goal yaw (inside the 0.1 tolerance) and does not
    # respond to the small turn commanded: after a second at rest the controller finishes.
    ctrl = make_controller("regulated_pure_pursuit")
    ctrl.reset(np.array([[1.0, 1.0, 0.06]]))
    t, n = 0.0, 0
    while not ctrl.goal_reached and n < 100:
        v, w = ctrl.command((1.0, 1.0, 0.0), (0.0, 0.0), t)
        assert v == 0.0 and (w > 0.0 or ctrl.goal_reached)
        t += DT
        n += 1
    assert ctrl.goal_reached and 20 <= n <= 23
    # Outside the tolerance it keeps trying.
    ctrl.reset(np.array([[1.0, 1.0, 0.3]]))
    for k in range(100):
        ctrl.command((1.0, 1.0, 0.0), (0.0, 0.0), k * DT)
    assert not ctrl.goal_reached and ctrl.mode == "rotate_to_goal"


# ----------------------------------------------------------------------------- wheels, config

def test_wheel_speeds_and_inverse():
    left, right = wheel_speeds(0.22, 0.0, 0.033, 0.160)
    assert left == right == pytest.approx(0.22 / 0.033)
    left, right = wheel_speeds(0.0, 2.84, 0.033, 0.160)
    assert right == pytest.approx(2.84 * 0.08 / 0.033) and left == pytest.approx(-right)
    rng = np.random.default_rng(3)
    for v, w in rng.uniform(-1, 1, size=(20, 2)):
        assert twist_from_wheel_speeds(*wheel_speeds(v, w, 0.033, 0.16), 0.033, 0.16) == pytest.approx((v, w))
    left, right = wheel_speeds(0.22, 1.0, 0.033, 0.160, max_wheel_speed=6.67)
    assert max(abs(left), abs(right)) == pytest.approx(6.67)
    v, w = twist_from_wheel_speeds(left, right, 0.033, 0.160)
    assert v / w == pytest.approx(0.22 / 1.0)  # turning radius kept


def test_registry_and_params():
    assert "regulated_pure_pursuit" in CONTROLLERS
    ctrl = make_controller("regulated_pure_pursuit")
    assert isinstance(ctrl, RegulatedPurePursuit)
    p = ctrl.params
    assert (p.desired_linear_vel, p.max_angular_vel) == (0.22, 2.84)
    # the tolerances are the goal checker's (the controller server's, shared with the run's arrival)
    assert (ctrl.goal_checker.xy_goal_tolerance, ctrl.goal_checker.yaw_goal_tolerance) == (0.05, 0.1)
    ctrl = make_controller("regulated_pure_pursuit", {"lookahead_dist": 0.5, "inflation_radius": 0.55},
                           desired_linear_vel=0.1)
    assert ctrl.params.lookahead_dist == 0.5 and ctrl.params.desired_linear_vel == 0.1
    ctrl = make_controller("regulated_pure_pursuit", RegulatedPurePursuitParams(lookahead_dist=0.45))
    assert ctrl.params.lookahead_dist == 0.45
    p = RegulatedPurePursuitParams.from_mapping({"desired_linear_vel": 1, "robot_radius": 0.1})
    assert p.desired_linear_vel == 1.0 and isinstance(p.desired_linear_vel, float)


@pytest.mark.parametrize("kwargs, field", [
    ({"desired_linear_vel": -0.1}, "desired_linear_vel"),
    ({"lookahead_dist": 0.0}, "lookahead_dist"),
    ({"max_angular_accel": float("nan")}, "max_angular_accel"),
    ({"rotate_to_heading_min_angle": 4.0}, "rotate_to_heading_min_angle"),
    ({"use_rotate_to_heading": "yes"}, "use_rotate_to_heading"),
    ({"max_linear_accel": "fast"}, "max_linear_accel"),
    ({"min_lookahead_dist": 0.8, "max_lookahead_dist": 0.5}, "max_lookahead_dist"),
    ({"rotate_to_heading_angular_vel": 3.0}, "rotate_to_heading_angular_vel"),
    ({"controller_frequency": 0.0}, "controller_frequency"),
])
def test_param_validation_names_the_field(kwargs, field):
    with pytest.raises(ConfigError, match=field):
        RegulatedPurePursuitParams(**kwargs)
    with pytest.raises(ConfigError, match=field):
        make_controller("regulated_pure_pursuit", **kwargs)


def test_bad_names_and_inputs():
    with pytest.raises(ConfigError, match="unknown controller 'teb'"):
        make_controller("teb")
    with pytest.raises(ConfigError, match="lookahead_distance"):
        make_controller("regulated_pure_pursuit", lookahead_distance=0.5)
    ctrl = make_controller("regulated_pure_pursuit")
    with pytest.raises(RuntimeError, match="reset"):
        ctrl.command((0, 0, 0), (0, 0), 0.0)
    with pytest.raises(InvalidPoseError, match="plan pose 1"):
        ctrl.reset(np.array([[0, 0, 0], [np.nan, 0, 0]], dtype=float))
    with pytest.raises(ValueError, match="N x 3"):
        ctrl.reset(np.zeros((0, 3)))
    ctrl.reset(line_path(1.0))
    with pytest.raises(InvalidPoseError):
        ctrl.command((0, float("inf"), 0), (0, 0), 0.0)
