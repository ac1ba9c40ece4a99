"""DWB (gpp_sim.nav.dwb, gpp_sim.nav.dwb_critics) against Nav2's own dwb tests and the sources' formulas.

Ported cases (same inputs, same expected numbers) come from
../shared/anchors/nav2/nav2_dwb_controller: dwb_plugins/test/velocity_iterator_test.cpp,
twist_gen.cpp; dwb_critics/test/base_obstacle_test.cpp, obstacle_footprint_test.cpp,
alignment_util_test.cpp, prefer_forward_test.cpp, twirling_test.cpp; dwb_core/test/utils_test.cpp.
Nav2's test cost map ("test_global_costmap", Costmap2DROS defaults) is 5 x 5 m at 0.1 m from
(0, 0): 50 x 50 cells; its footprint comes back padded by footprint_padding 0.01.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest

from gpp_sim.config import ParameterWarning
from gpp_sim.nav.control import CONTROLLERS, make_controller
from gpp_sim.map.costmap import INSCRIBED, LETHAL, NO_INFORMATION
from gpp_sim.nav.dwb import (DWBLocalPlanner, DWBParams, KinematicParameters, generate_trajectories, transform_plan,
                         twist_samples, velocity_samples)
from gpp_sim.nav.dwb_critics import (_Context, _line_cost, _map_grid, adjust_plan_resolution, make_critic,
                                 manhattan_distance_grid, project_pose)
from gpp_sim.errors import ConfigError, NoValidControl
from gpp_sim.map.grid import GridFrame

#: twist_gen.cpp's getDefaultKinematicParameters
KIN = KinematicParameters(min_vel_x=0.0, max_vel_x=0.55, min_vel_y=-0.1, max_vel_y=0.1, max_vel_theta=1.0,
                          acc_lim_x=2.5, acc_lim_y=2.5, acc_lim_theta=3.2, decel_lim_x=-2.5, decel_lim_y=-2.5,
                          decel_lim_theta=-3.2, min_speed_xy=0.1, max_speed_xy=0.55, min_speed_theta=0.4)
TEST_PARAMS = DWBParams(kinematics=KIN)
LIMITED = "dwb_plugins::LimitedAccelGenerator"
NAV2_FRAME = GridFrame(50, 50, 0.1, 0.0, 0.0)

#: Humble's nav2_params.yaml, controller_server.FollowPath (max_vel_x / max_speed_xy at the Burger's 0.22)
HUMBLE_FOLLOW_PATH = {
    "plugin": "dwb_core::DWBLocalPlanner", "debug_trajectory_details": True, "min_vel_x": 0.0, "min_vel_y": 0.0,
    "max_vel_x": 0.22, "max_vel_y": 0.0, "max_vel_theta": 1.0, "min_speed_xy": 0.0, "max_speed_xy": 0.22,
    "min_speed_theta": 0.0, "acc_lim_x": 2.5, "acc_lim_y": 0.0, "acc_lim_theta": 3.2, "decel_lim_x": -2.5,
    "decel_lim_y": 0.0, "decel_lim_theta": -3.2, "vx_samples": 20, "vy_samples": 5, "vtheta_samples": 20,
    "sim_time": 1.7, "linear_granularity": 0.05, "angular_granularity": 0.025, "transform_tolerance": 0.2,
    "xy_goal_tolerance": 0.25, "trans_stopped_velocity": 0.25, "short_circuit_trajectory_evaluation": True,
    "critics": ["RotateToGoal", "Oscillation", "BaseObstacle", "GoalAlign", "PathAlign", "PathDist", "GoalDist"],
    "BaseObstacle.scale": 0.02, "PathAlign.scale": 32.0, "PathAlign.forward_point_distance": 0.1,
    "GoalAlign.scale": 24.0, "GoalAlign.forward_point_distance": 0.1, "PathDist.scale": 32.0,
    "GoalDist.scale": 24.0, "RotateToGoal.scale": 32.0, "RotateToGoal.slowing_factor": 5.0,
    "RotateToGoal.lookahead_time": -1.0,
}


def humble() -> DWBParams:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return DWBParams.from_mapping(HUMBLE_FOLLOW_PATH, source="humble")


def batch_of(poses, twists=None, dt=0.1, include_last=False):
    """A critic batch from trajectories given as lists of (x, y, theta)."""
    rows = [np.asarray(p, dtype=np.float64).reshape(-1, 3) for p in poses]
    n = max(len(r) for r in rows)
    arr = np.array([np.vstack([r, np.repeat(r[-1:], n - len(r), axis=0)]) for r in rows])
    tw = np.zeros((len(rows), 3)) if twists is None else np.asarray(twists, dtype=np.float64).reshape(-1, 3)
    return arr, np.array([len(r) for r in rows]), tw, np.full(len(rows), dt), include_last


def context(cost, frame=NAV2_FRAME, *, pose=(0.0, 0.0, 0.0), vel=(0.0, 0.0, 0.0), goal=(0.0, 0.0, 0.0),
            plan=None, footprint=None, t=0.0):
    plan = np.zeros((1, 3)) if plan is None else np.asarray(plan, dtype=np.float64)
    return _Context(pose, np.asarray(vel, dtype=np.float64), np.asarray(goal, dtype=np.float64), plan,
                    np.ascontiguousarray(cost, dtype=np.uint8), frame, footprint, t)


def critic(cls_name, dwb=TEST_PARAMS, name=None, **params):
    from gpp_sim.nav.dwb import CRITIC_PARAMS

    return make_critic(name or cls_name, cls_name, CRITIC_PARAMS[cls_name](**params), dwb)


# --------------------------------------------------------------------------- dwb_plugins: velocity_iterator_test.cpp

@pytest.mark.parametrize("args, expected", [
    ((2.0, 0.0, 5.0, 1.0, -1.0, 1.0, 2), [1.0, 3.0]),                           # basics
    ((2.0, 1.5, 2.5, 1.0, -1.0, 1.0, 2), [1.5, 2.5]),                           # limits
    ((2.0, 0.0, 5.0, 0.5, -0.5, 1.0, 2), [1.5, 2.5]),                           # acceleration
    ((2.0, 0.0, 5.0, 1.0, -1.0, 0.5, 2), [1.5, 2.5]),                           # time
    ((2.0, 0.0, 5.0, 1.0, -1.0, 1.0, 3), [1.0, 2.0, 3.0]),                      # samples
    ((2.0, 0.0, 5.0, 1.0, -1.0, 1.0, 5), [1.0, 1.5, 2.0, 2.5, 3.0]),            # samples2
    ((0.0, -5.0, 5.0, 1.0, -1.0, 1.0, 2), [-1.0, 0.0, 1.0]),                    # around_zero
    ((0.0, -5.0, 5.0, 1.0, -1.0, 1.0, 4), [-1.0, -0.3333, 0.0, 0.3333, 1.0]),  # around_zero2
])
def test_one_d_velocity_iterator(args, expected):
    assert velocity_samples(*args) == DOUBLE_EQ(expected, abs=1e-4)   # the C++ test's EPSILON


# --------------------------------------------------------------------------- dwb_plugins: twist_gen.cpp

def DOUBLE_EQ(expected, **tol):
    """gtest's EXPECT_DOUBLE_EQ (within 4 units in the last place), or ``pytest.approx(**tol)``."""
    return pytest.approx(expected, **(tol or {"rel": 4 * np.finfo(float).eps, "abs": 0.0}))


def _limits(twists):
    return (twists[:, 0].min(), twists[:, 0].max(), twists[:, 1].min(), twists[:, 1].max(), twists[:, 2].min(),
            twists[:, 2].max())


@pytest.mark.parametrize("kin, count, max_xy", [
    ({}, 1926, 0.55),                                                            # standard_gen
    ({"max_speed_xy": 1.0}, 2010, math.hypot(0.55, 0.1)),                        # max_xy
    ({"min_speed_xy": -1.0}, 2015, None),                                        # min_xy
    ({"min_speed_theta": -1.0}, 2015, None),                                     # min_theta
    ({"max_speed_xy": -1.0, "min_speed_xy": -1.0, "min_speed_theta": -1.0}, 20 * 20 * 5 + 100 - 1,
     math.hypot(0.55, 0.1)),                                                     # no_limits
])
def test_standard_generator_twists(kin, count, max_xy):
    tw = twist_samples(replace(TEST_PARAMS, kinematics=replace(KIN, **kin)), (0.0, 0.0, 0.0))
    assert len(tw) == count
    assert _limits(tw) == DOUBLE_EQ((0.0, 0.55, -0.1, 0.1, -1.0, 1.0))
    hyp = np.hypot(tw[:, 0], tw[:, 1])
    if max_xy is not None:
        assert hyp.max() == DOUBLE_EQ(max_xy)
    if not kin:
        assert np.all((np.abs(tw[:, 2]) >= 0.4) | (hyp >= 0.1))


def test_no_limits_samples():
    p = replace(TEST_PARAMS, vx_samples=10, vy_samples=3, vtheta_samples=5,
                kinematics=replace(KIN, max_speed_xy=-1.0, min_speed_xy=-1.0, min_speed_theta=-1.0))
    tw = twist_samples(p, (0.0, 0.0, 0.0))
    assert len(tw) == 10 * 3 * 5 - 1
    assert _limits(tw) == DOUBLE_EQ((0.0, 0.55, -0.1, 0.1, -1.0, 1.0))


def test_limited_accel_generator_twists():
    p = replace(TEST_PARAMS, trajectory_generator_name=LIMITED, kinematics=replace(KIN, min_speed_theta=-1.0))
    tw = twist_samples(p, (0.0, 0.0, 0.0))                                          # dwa_gen
    assert len(tw) == 20 * 20 * 5 + 100 - 1
    assert _limits(tw) == DOUBLE_EQ((0.0, 0.125, -0.1, 0.1, -0.16, 0.16))
    assert np.hypot(tw[:, 0], tw[:, 1]).max() == DOUBLE_EQ(math.hypot(0.125, 0.1))
    tw = twist_samples(p, (0.1, -0.08, 0.05))                                       # nonzero
    assert len(tw) == 2519
    assert _limits(tw) == DOUBLE_EQ((0.0, 0.225, -0.1, 0.045, -0.11000000000000003, 0.21))
    assert np.hypot(tw[:, 0], tw[:, 1]).max() == DOUBLE_EQ(0.24622144504490268)


@pytest.mark.parametrize("frequency, period", [(1.0, 1.0), (10.0, 0.1), (50.0, 0.02), (100.0, 0.01)])
def test_limited_accel_period_from_controller_frequency(frequency, period):
    p = replace(TEST_PARAMS, trajectory_generator_name=LIMITED, controller_frequency=frequency)
    assert p.acceleration_time == period
    assert replace(p, sim_period=0.3).acceleration_time == 0.3
    assert replace(p, trajectory_generator_name="dwb_plugins::StandardTrajectoryGenerator").acceleration_time == 1.7


FORWARD = (0.3, 0.0, 0.0)


def rollout(params, start_vel, cmd):
    poses, counts, dts, cmds = generate_trajectories(params, (0.0, 0.0, 0.0), start_vel, np.array([cmd]))
    n = int(counts[0])
    # time_offsets: the start of each step, then the repeated last point's (the rollout's end)
    return poses[0, :n], cmds[0], dts[0] * (n - 2)


def test_trajectory_generator_cases():
    base = replace(TEST_PARAMS, linear_granularity=0.5)
    poses, cmd, end = rollout(base, FORWARD, FORWARD)                                   # basic
    assert tuple(cmd) == FORWARD and end == DOUBLE_EQ(1.7) and len(poses) == 4
    assert tuple(poses[0]) == (0.0, 0.0, 0.0) and poses[-1] == DOUBLE_EQ([1.7 * 0.3, 0, 0])
    poses, cmd, end = rollout(replace(base, include_last_point=False), FORWARD, FORWARD)   # basic_no_last_point
    assert len(poses) == 3 and end == DOUBLE_EQ(1.7 / 2)
    assert poses[-2] == DOUBLE_EQ([0.255, 0, 0])
    poses, cmd, end = rollout(base, (0.2, 0, 0), (0.2, 0, 0))                          # too_slow
    assert len(poses) == 3 and end == DOUBLE_EQ(1.7)
    poses, cmd, end = rollout(base, (0.3, 0.2, 0), (0.3, 0.2, 0))                      # holonomic
    assert len(poses) == 4 and poses[-1] == DOUBLE_EQ([0.3 * 1.7, 0.2 * 1.7, 0])
    twisty = (0.3, -0.2, 0.111)
    poses, cmd, end = rollout(base, twisty, twisty)                                     # twisty
    assert len(poses) == 10 and end == DOUBLE_EQ(1.7, abs=1e-5)
    assert poses[-1] == DOUBLE_EQ([0.5355173615993063, -0.29635287789821596, 0.111 * 1.7], rel=1e-14)
    poses, cmd, end = rollout(replace(base, sim_time=2.5), FORWARD, FORWARD)            # sim_time
    assert len(poses) == 4 and end == DOUBLE_EQ(2.5)
    assert poses[-2] == DOUBLE_EQ([2.5 * 0.3, 0, 0])
    accel = replace(base, sim_time=5.0, discretize_by_time=True, time_granularity=1.0,
                    kinematics=replace(KIN, acc_lim_x=0.1, min_speed_xy=-1.0))
    poses, cmd, end = rollout(accel, (0, 0, 0), FORWARD)                                # accel
    assert tuple(cmd) == FORWARD and end == 5.0 and len(poses) == 7
    assert poses[:6, 0] == DOUBLE_EQ([0.0, 0.1, 0.3, 0.6, 0.9, 1.2])
    assert np.all(poses[:, 1:] == 0.0)
    poses, cmd, end = rollout(replace(accel, sim_period=1.0, trajectory_generator_name=LIMITED), (0, 0, 0),
                              FORWARD)                                                   # dwa
    assert len(poses) == 7 and poses[:6, 0] == DOUBLE_EQ([0.0, 0.3, 0.6, 0.9, 1.2, 1.5])


def test_limit_vel_cmd_in_traj_reports_the_first_step_velocity():
    p = replace(TEST_PARAMS, sim_time=5.0, discretize_by_time=True, time_granularity=1.0, limit_vel_cmd_in_traj=True,
                kinematics=replace(KIN, acc_lim_x=0.1, min_speed_xy=-1.0))
    _, cmd, _ = rollout(p, (0, 0, 0), FORWARD)
    assert cmd == DOUBLE_EQ([0.1, 0.0, 0.0])


# --------------------------------------------------------------------------- dwb_core: utils_test.cpp

def test_project_pose():
    d = np.arange(4.0)
    traj = np.column_stack([d, 30.0 - 2.0 * d, np.full(4, 0.42)])[None]
    cases = [(0.0, 0.0, 30.0), (-1.0, 0.0, 30.0), (0.4, 0.4, 29.2), (0.5, 0.5, 29.0), (0.51, 0.51, 28.98),
             (1.0, 1.0, 28.0), (1.4999, 1.4999, 27.0002), (2.0, 2.0, 26.0), (2.51, 2.51, 24.98), (3.5, 3.0, 24.0)]
    for t, x, y in cases:
        p = project_pose(traj, np.array([4]), np.array([1.0]), t)[0]
        assert p == DOUBLE_EQ([x, y, 0.42]), t


# --------------------------------------------------------------------------- dwb_critics ports

def score(c, ctx, poses, twists=None):
    c.prepare(ctx)
    raw, bad = c.score(ctx, batch_of(poses, twists))
    return raw, bad


def test_base_obstacle_valid_costs():
    cost = np.arange(256, dtype=np.uint8).reshape(16, 16)
    frame = GridFrame(16, 16, 0.1, 0.0, 0.0)
    c = critic("BaseObstacle")
    cells = [((i % 16 + 0.5) * 0.1, (i // 16 + 0.5) * 0.1, 0.0) for i in range(256)]
    raw, bad = score(c, context(cost, frame), [[p] for p in cells])
    invalid = {LETHAL, INSCRIBED, NO_INFORMATION}
    assert [i for i in range(256) if bad[i]] == sorted(invalid)
    assert np.all(raw[[i for i in range(256) if i not in invalid]] == [i for i in range(256) if i not in invalid])


def test_base_obstacle_score_pose():
    cost = np.zeros((50, 50), np.uint8)
    cost[0, 0], cost[1, 0], cost[2, 0] = LETHAL, NO_INFORMATION, 128      # setCost(mx, my): cost[my, mx]
    c = critic("BaseObstacle")
    ctx = context(cost)
    poses = [[(0.0, 0.0, 0.0)], [(0.0, 0.15, 0.0)]]
    poses += [[(0.05, 0.25, (1.0 / 50) * i * math.pi)] for i in range(-50, 150)]
    poses += [[(1.0, -0.1, 0.0)], [(5.1, 1.0, 0.0)], [(1.0, 5.1, 0.0)], [(-0.1, 1.0, 0.0)]]
    raw, bad = score(c, ctx, poses)
    assert list(bad[:2] != 0) == [True, True]
    assert np.all(bad[2:-4] == 0) and np.all(raw[2:-4] == 128)
    assert np.all(bad[-4:] == 1)                                # off the grid


def test_base_obstacle_sum_scores():
    cost = np.zeros((50, 50), np.uint8)
    cost[5, 5], cost[5, 6], cost[5, 7] = 10, 20, 30
    traj = [[(0.55, 0.55, 0.0), (0.65, 0.55, 0.0), (0.75, 0.55, 0.0)]]
    assert score(critic("BaseObstacle"), context(cost), traj)[0][0] == 30                     # the last pose's
    assert score(critic("BaseObstacle", sum_scores=True), context(cost), traj)[0][0] == 60


FOOTPRINT = np.array([[1.81, 1.61], [1.81, -1.61], [-1.81, -1.61], [-1.81, 1.61]])   # +-1.8 x +-1.6 padded by 0.01


def test_obstacle_footprint_prepare_and_score_pose():
    cost = np.zeros((50, 50), np.uint8)
    c = critic("ObstacleFootprint")
    assert not c.prepare(context(cost, footprint=None))
    ctx = context(cost, footprint=FOOTPRINT)
    assert c.prepare(ctx)
    eps = 0.01
    poses = [[(1.8, 1.6 + eps, 0.0)], [(1.8 + eps, 1.6, 0.0)], [(5.0 - 1.8, 5.0 + 1.6 - eps, 0.0)],
             [(5.0 - 1.8 - eps, 5.0 + 1.6, 0.0)], [(1.8 + eps, 1.6 + eps, 0.0)]]
    raw, bad = c.score(ctx, batch_of(poses))
    assert np.all(bad[:4] != 0) and bad[4] == 0 and raw[4] == 0.0
    cost[10, 1:] = LETHAL
    raw, bad = c.score(context(cost, footprint=FOOTPRINT), batch_of(poses[4:]))
    assert bad[0] == 2


def test_obstacle_footprint_point_and_line_cost():
    # 51 cells wide: Nav2's test walks to x = 50 on its 50-cell map, which reads the next row's
    # first cell (0 there); the extra column holds that 0 without reading past the array
    cost = np.zeros((50, 51), np.uint8)
    cost[0, 0], cost[1, 0], cost[2, 0] = LETHAL, NO_INFORMATION, 128
    assert _line_cost(cost, 0, 0, 0, 0) == -1.0 and _line_cost(cost, 0, 1, 0, 1) == -2.0    # pointCost throws
    assert _line_cost(cost, 0, 2, 0, 2) == 128.0

    def line(x0, x1, y0, y1):        # the C++ argument order of lineCost
        return _line_cost(cost, x0, y0, x1, y1)

    cost[:] = 0
    cost[3:5, 3:5] = LETHAL
    for args in ((0, 5, 2, 6), (5, 0, 6, 2), (2, 4, 0, 10), (4, 2, 10, 0)):
        assert line(*args) == -1.0, args
    for args in ((2, 2, 0, 10), (2, 2, 10, 0), (5, 5, 0, 10), (5, 5, 10, 0), (0, 50, 2, 2), (50, 0, 2, 2),
                 (0, 50, 5, 5), (50, 0, 5, 5)):
        assert line(*args) == 0.0, args
    cost[3, 3], cost[4, 3], cost[3, 4], cost[4, 4] = 50, 50, 100, 100     # setCost(3, 3 / 3, 4 / 4, 3 / 4, 4)
    assert line(3, 3, 0, 49) == 50
    assert line(4, 4, 0, 10) == 100
    assert line(0, 50, 3, 3) == 100


def test_obstacle_footprint_rotated_corner_reaches_a_cell():
    # the footprint turned by 90 degrees swaps its half-lengths: a LETHAL cell 1.75 m to the side is hit only then
    cost = np.zeros((50, 50), np.uint8)
    cost[40:44, 25] = LETHAL                                         # 1.45-1.85 m above the centre (2.55, 2.55)
    fp = np.array([[0.5, 1.2], [0.5, -1.2], [-0.5, -1.2], [-0.5, 1.2]])
    ctx = context(cost, footprint=fp)
    raw, bad = critic("ObstacleFootprint").score(ctx, batch_of([[(2.55, 2.55, 0.0)], [(2.55, 2.55, math.pi / 2)]]))
    assert list(bad) == [0, 0]
    fp = np.array([[1.75, 0.3], [1.75, -0.3], [-1.75, -0.3], [-1.75, 0.3]])
    raw, bad = critic("ObstacleFootprint").score(context(cost, footprint=fp),
                                                 batch_of([[(2.55, 2.55, 0.0)], [(2.55, 2.55, math.pi / 2)]]))
    assert list(bad) == [0, 2]


def test_forward_pose_of_the_align_critics():
    # alignment_util_test.cpp: pose (2, -10, 0.54), 1 m ahead -> (2.8577, -9.4858) within 0.01
    frame = GridFrame(2000, 2000, 0.005, -5.0, -15.0)
    values = np.arange(2000 * 2000, dtype=np.float64).reshape(2000, 2000)
    out, bad = np.zeros(2), np.zeros(2, np.int64)
    poses, counts = batch_of([[(1.0, -10.0, 0.0)], [(2.0, -10.0, 0.54)]])[:2]
    _map_grid(poses, counts, np.empty((0, 0), np.int64), values, frame.origin_x, frame.origin_y, frame.resolution,
              1.0, 0, True, False, values.size + 10.0, out, bad)
    xy = [((v % 2000 + 0.5) * 0.005 - 5.0, (v // 2000 + 0.5) * 0.005 - 15.0) for v in out]
    assert xy[0] == DOUBLE_EQ((2.0, -10.0), abs=0.005)
    assert xy[1] == DOUBLE_EQ((2.8577, -9.4858), abs=0.01)


@pytest.mark.parametrize("params, cases", [
    ({}, [((-1.0, 0.0), 1.0), ((-0.00001, 0.0), 1.0), ((-0.1, 0.0), 1.0), ((np.finfo(float).min, 0.0), 1.0),
          ((-np.finfo(float).tiny, 0.0), 1.0), ((0.05, -0.1), 1.0), ((0.0999999, -0.1), 1.0), ((0.000001, -0.1), 1.0),
          ((0.000001, -0.19), 1.0), ((0.000001, 0.19), 1.0), ((0.2, -0.1), 1.0), ((0.2, 0.1), 1.0),
          ((0.2, -0.2), 2.0), ((0.2, 0.2), 2.0), ((0.2, 1.5), 15.0)]),
    ({"penalty": 18.3, "strafe_x": 0.5, "strafe_theta": 0.4, "theta_scale": 15.0},
     [((0.05, -0.1), 18.3), ((0.4, -0.39), 18.3), ((0.0999999, -0.39), 18.3), ((0.000001, -0.39), 18.3),
      ((0.000001, -0.09999), 18.3), ((0.000001, 0.09999), 18.3), ((0.5, -0.1), 0.1 * 15.0), ((0.5, 0.1), 0.1 * 15.0),
      ((0.5, -0.2), 0.2 * 15.0), ((0.5, 0.2), 0.2 * 15.0), ((0.5, 1.5), 1.5 * 15.0)]),
])
def test_prefer_forward(params, cases):
    c = critic("PreferForward", **params)
    tw = [(x, 0.0, th) for (x, th), _ in cases]
    raw, bad = c.score(context(np.zeros((2, 2))), batch_of([[(0, 0, 0)]] * len(cases), tw))
    assert list(raw) == [want for _, want in cases] and not bad.any()


def test_twirling():
    raw, _ = critic("Twirling").score(context(np.zeros((2, 2))), batch_of([[(0, 0, 0)]] * 2, [(0, 0, 1.0),
                                                                                              (0, 0, -1.0)]))
    assert list(raw) == [1.0, 1.0]


# --------------------------------------------------------------------------- critics on hand-made cases

def test_manhattan_propagation_is_the_distance_to_the_nearest_source():
    grid = manhattan_distance_grid((7, 9), [(2, 3)])
    ys, xs = np.mgrid[0:7, 0:9]
    assert np.array_equal(grid, np.abs(xs - 2) + np.abs(ys - 3))
    grid = manhattan_distance_grid((7, 9), [(0, 0), (8, 6)])
    assert np.array_equal(grid, np.minimum(xs + ys, np.abs(xs - 8) + np.abs(ys - 6)))
    assert np.all(manhattan_distance_grid((4, 5), np.zeros((0, 2))) == 21.0)     # no source: unreachable


def test_adjust_plan_resolution():
    plan = np.array([[0.0, 0.0, 0.0], [0.23, 0.0, 0.5], [0.25, 0.0, 0.5]])
    out = adjust_plan_resolution(plan, 0.05)
    # 0.23 apart: ceil((0.23 - 0.05) / 0.05) + 1 = 5 steps, 4 points put in; 0.02 apart: none
    assert out[:, 0] == DOUBLE_EQ([0.0, 0.046, 0.092, 0.138, 0.184, 0.23, 0.25])
    assert out[:, 2] == DOUBLE_EQ([0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.5])


STRAIGHT = np.column_stack([np.arange(0.05, 4.0, 0.1), np.full(40, 2.55), np.zeros(40)])   # along row 25


def test_path_and_goal_dist_scores():
    cost = np.zeros((50, 50), np.uint8)
    ctx = context(cost, pose=(0.55, 2.55, 0.0), goal=STRAIGHT[-1], plan=STRAIGHT)
    traj = [[(0.55, 2.55, 0.0), (0.75, 2.85, 0.0), (1.05, 3.05, 0.0)]]          # ends 5 rows off the path
    raw, bad = score(critic("PathDist"), ctx, traj)
    assert raw[0] == 5.0 and bad[0] == 0
    raw, _ = score(critic("PathDist", aggregation_type="sum"), ctx, traj)
    assert raw[0] == 0 + 3 + 5
    raw, _ = score(critic("PathDist", aggregation_type="product"), ctx, traj)
    assert raw[0] == 0.0                            # Nav2's product stays 0 once a pose scores 0
    raw, _ = score(critic("GoalDist"), ctx, traj)
    assert raw[0] == (39 - 10) + 5                  # goal cell (39, 25), end cell (10, 30)
    raw, bad = score(critic("GoalDist"), ctx, [[(0.55, 2.55, 0.0), (5.2, 2.55, 0.0)]])
    assert bad[0] == 1                              # off the grid: illegal
    assert critic("PathDist", scale=32.0).scale_for(ctx) == 0.1 * 0.5 * 32.0


def test_path_dist_without_plan_on_the_map_makes_everything_illegal():
    cost = np.zeros((50, 50), np.uint8)
    far = STRAIGHT + [10.0, 0.0, 0.0]
    c = critic("PathDist")
    ctx = context(cost, plan=far, goal=far[-1])
    assert not c.prepare(ctx)
    assert c.score(ctx, batch_of([[(0.55, 2.55, 0.0)]]))[1][0] == 3     # unreachable score


def test_path_align_is_off_near_the_goal_and_scores_ahead():
    cost = np.zeros((50, 50), np.uint8)
    c = critic("PathAlign", scale=32.0, forward_point_distance=0.3)
    ctx = context(cost, pose=STRAIGHT[-1] - [0.2, 0, 0], goal=STRAIGHT[-1], plan=STRAIGHT)
    c.prepare(ctx)
    assert c.scale_for(ctx) == 0.0
    ctx = context(cost, pose=(0.55, 2.55, 0.0), goal=STRAIGHT[-1], plan=STRAIGHT)
    # heading 90 deg: the point 0.3 m ahead is 3 rows off the path; only the last pose counts
    raw, bad = score(c, ctx, [[(0.55, 2.05, 0.0), (0.55, 2.55, math.pi / 2)]])
    assert c.scale_for(ctx) == DOUBLE_EQ(1.6) and raw[0] == 3.0 and bad[0] == 0


def test_goal_align_moves_the_goal_along_the_bearing():
    cost = np.zeros((50, 50), np.uint8)
    c = critic("GoalAlign", forward_point_distance=0.5)
    ctx = context(cost, pose=(0.55, 2.55, 0.0), goal=STRAIGHT[-1], plan=STRAIGHT)
    c.prepare(ctx)
    # goal (3.95, 2.55) moved 0.5 m along +x -> (4.45, 2.55): cell (44, 25)
    assert c.values[25, 44] == 0.0 and c.values[25, 39] == 5.0


def test_rotate_to_goal_phases():
    dwb = replace(TEST_PARAMS, xy_goal_tolerance=0.25, trans_stopped_velocity=0.1)
    c = critic("RotateToGoal", dwb=dwb, slowing_factor=5.0)
    cost = np.zeros((50, 50), np.uint8)
    goal = (2.0, 2.0, 1.0)
    traj = [[(1.9, 2.0, 0.0), (1.95, 2.0, 0.2)], [(1.9, 2.0, 0.0), (1.9, 2.0, 0.9)]]
    tw = [(0.1, 0.0, 0.2), (0.0, 0.0, 0.9)]
    raw, bad = score(c, context(cost, pose=(1.0, 2.0, 0.0), vel=(0.2, 0, 0), goal=goal), traj, tw)
    assert not bad.any() and not raw.any()                       # outside the window
    raw, bad = score(c, context(cost, pose=(1.9, 2.0, 0.0), vel=(0.2, 0, 0), goal=goal), traj, tw)
    assert not bad.any()                                         # slowing down: speed^2 * 5 + yaw error
    assert raw == DOUBLE_EQ([0.1 ** 2 * 5.0 + 0.8, 0.0 + 0.1])
    raw, bad = score(c, context(cost, pose=(1.9, 2.0, 0.0), vel=(0.1, 0, 0), goal=goal), traj, tw)
    assert bad[0] == 7 and bad[1] == 0 and raw[1] == DOUBLE_EQ(0.1)  # rotating: translation illegal
    c.reset()
    raw, bad = score(c, context(cost, pose=(1.9, 2.0, 0.0), vel=(0.3, 0, 0), goal=goal), traj,
                     [(0.3, 0.0, 0.2), (0.0, 0.0, 0.9)])
    assert bad[0] == 6                                           # not slowing down


def test_rotate_to_goal_lookahead_time():
    c = critic("RotateToGoal", dwb=TEST_PARAMS, lookahead_time=0.15)
    ctx = context(np.zeros((50, 50)), pose=(2.0, 2.0, 0.0), goal=(2.0, 2.0, 1.0), vel=(0, 0, 0))
    traj = [[(2.0, 2.0, 0.0), (2.0, 2.0, 0.2), (2.0, 2.0, 0.4), (2.0, 2.0, 0.4)]]      # dt 0.1, last repeated
    c.prepare(ctx)
    raw, _ = c.score(ctx, batch_of(traj, [(0, 0, 2.0)], dt=0.1, include_last=True))
    assert raw[0] == DOUBLE_EQ(1.0 - 0.3)


def test_oscillation_flags_and_reset():
    c = critic("Oscillation")
    cost = np.zeros((50, 50), np.uint8)
    tw = [(0.0, 0.0, 0.5), (0.0, 0.0, -0.5), (0.2, 0.0, -0.5)]
    traj = [[(2, 2, 0)]] * 3
    for cmd in ((0.0, 0.0, 0.5), (0.0, 0.0, -0.5)):             # theta flips from + to -
        ctx = context(cost, pose=(2.0, 2.0, 0.0))
        c.prepare(ctx)
        c.debrief(cmd, ctx)
    _, bad = c.score(ctx, batch_of(traj, tw))
    assert list(bad) == [8, 0, 0]                                # theta may not turn positive again
    ctx = context(cost, pose=(2.06, 2.0, 0.0))                   # moved more than oscillation_reset_dist
    c.prepare(ctx)
    c.debrief((0.0, 0.0, -0.5), ctx)
    assert not c.score(ctx, batch_of(traj, tw))[1].any()


# --------------------------------------------------------------------------- planner

def test_defaults_and_humble_block():
    p = DWBParams()
    assert (p.vx_samples, p.vy_samples, p.vtheta_samples, p.sim_time, p.linear_granularity, p.angular_granularity,
            p.time_granularity, p.include_last_point, p.short_circuit_trajectory_evaluation, p.prune_plan,
            p.prune_distance, p.forward_prune_distance, p.trans_stopped_velocity, p.xy_goal_tolerance) == \
        (20, 5, 20, 1.7, 0.5, 0.025, 0.5, True, True, True, 2.0, 2.0, 0.25, 0.25)
    defaults = {name: cp for name, _, cp in DWBParams(critics=("PathAlign", "RotateToGoal", "Oscillation",
                                                                "BaseObstacle")).critic_params}
    assert defaults["PathAlign"].forward_point_distance == 0.325 and defaults["PathAlign"].scale == 1.0
    assert (defaults["RotateToGoal"].slowing_factor, defaults["RotateToGoal"].lookahead_time) == (5.0, -1.0)
    o = defaults["Oscillation"]
    assert (o.oscillation_reset_dist, o.oscillation_reset_angle, o.oscillation_reset_time, o.x_only_threshold) == \
        (0.05, 0.2, -1.0, 0.05)
    assert defaults["BaseObstacle"].sum_scores is False
    pf = critic("PreferForward").params                          # prefer_forward_test.cpp StartNode
    assert (pf.penalty, pf.strafe_x, pf.strafe_theta, pf.theta_scale) == (1.0, 0.1, 0.2, 10.0)
    h = humble()
    assert h.linear_granularity == 0.05 and h.kinematics.max_vel_theta == 1.0 and h.kinematics.decel_lim_x == -2.5
    scales = {name: (cls, cp.scale) for name, cls, cp in h.critic_params}
    assert scales == {"RotateToGoal": ("RotateToGoal", 32.0), "Oscillation": ("Oscillation", 1.0),
                      "BaseObstacle": ("BaseObstacle", 0.02), "GoalAlign": ("GoalAlign", 24.0),
                      "PathAlign": ("PathAlign", 32.0), "PathDist": ("PathDist", 32.0), "GoalDist": ("GoalDist", 24.0)}
    assert dict((n, cp) for n, _, cp in h.critic_params)["GoalAlign"].forward_point_distance == 0.1


def test_unknown_critic_warns_and_runs_without_it():
    block = {"critics": ["PathDist", "Flux", "dwb_critics::GoalDistCritic", "Mine"], "Mine.class": "PathAlignCritic",
             "PathDist.scale": 32.0}
    with pytest.warns(ParameterWarning, match="critic 'Flux'.*not available"):
        p = DWBParams.from_mapping(block)
    assert [(n, c) for n, c, _ in p.critic_params] == [("PathDist", "PathDist"),
                                                        ("dwb_critics::GoalDistCritic", "GoalDist"),
                                                        ("Mine", "PathAlign")]
    assert [c.name for c in DWBLocalPlanner(p).critics] == ["PathDist", "dwb_critics::GoalDistCritic", "Mine"]


@pytest.mark.parametrize("key, value, words", [
    ("PathDist.scale", -1.0, ["scale", "-1"]), ("vx_samples", 0, ["vx_samples", "0"]),
    ("sim_time", 0.0, ["sim_time", "0"]), ("decel_lim_x", 1.0, ["decel_lim_x", "1"]),
    ("acc_lim_theta", -3.2, ["acc_lim_theta", "-3.2"]), ("GoalDist.aggregation_type", "max", ["aggregation_type", "max"]),
    ("linear_granularity", -0.05, ["linear_granularity", "-0.05"]), ("critics", [], ["critics"]),
])
def test_out_of_range_values_are_config_errors(key, value, words):
    with pytest.raises(ConfigError) as err:
        DWBParams.from_mapping(dict(HUMBLE_FOLLOW_PATH, **{key: value}), source="FollowPath")
    assert all(w in str(err.value) for w in words), str(err.value)


def test_registered_and_built_from_params():
    assert CONTROLLERS["dwb"] is DWBLocalPlanner
    c = make_controller("dwb", humble(), **{"PathDist.scale": 5.0})
    assert [cp.scale for n, _, cp in c.params.critic_params if n == "PathDist"] == [5.0]
    assert [cp.scale for n, _, cp in c.params.critic_params if n == "GoalDist"] == [24.0]
    with pytest.raises(ConfigError, match="bogus"):
        make_controller("dwb", humble(), bogus=1)


def test_nav2_file_selects_dwb(extmaps):
    from gpp_sim.nav.nav2_params import load_config

    with pytest.warns(ParameterWarning) as rec:
        cfg = load_config(extmaps / "nav2_params" / "nav2_params_humble.yaml")
    text = "\n".join(str(w.message) for w in rec)
    assert "FollowPath.max_vel_x: 0.26 m/s is beyond the TurtleBot3 Burger's 0.22 m/s; clamped to 0.22" in text
    assert "not available" not in text
    assert cfg.controller.name == "dwb" and cfg.sim.controller == "dwb"
    assert cfg.controller.params == replace(humble(), transform_tolerance=0.2, yaw_goal_tolerance=0.25)


def test_transform_plan_bounds():
    """Humble's transformGlobalPlan: the robot is looked for among the poses before the first
    one more than prune_distance of path from the start (Humble's prune_point; Iron's code
    bounds it by forward_prune_distance instead), the part starts at the first of them nearer
    than min(half window, prune_distance) and ends before the first after it farther than
    min(half window, forward_prune_distance), Euclidean distances from the robot."""
    plan = np.column_stack([0.15 * np.arange(60), np.zeros(60), np.zeros(60)])     # x = 0.15 i
    frame = GridFrame(60, 60, 0.05, 0.0, 0.0)                                       # 3 m: half 1.5 m
    # prune_distance 2 m of path: poses 0..13 are searched (14 is 2.1 m along); the first nearer
    # than 1.5 m to (3, 0.5) is x = 1.65 (i 11, |x - 3| < 1.414); the first after it farther
    # than 1.5 m is x = 4.5 (i 30)
    assert transform_plan(plan, (3.0, 0.5), frame, DWBParams()) == (11, 30)
    assert transform_plan(plan, (6.0, 0.0), frame, DWBParams()) == (14, 14)        # none near: empty
    # prune_distance 1 m: poses 0..6 are searched (7 is 1.05 m along), none within 1 m (nor 1.5 m
    # without prune_plan), so the part starts at 7, already farther than 1.5 m: empty
    assert transform_plan(plan, (3.0, 0.5), frame, DWBParams(prune_distance=1.0)) == (7, 7)
    assert transform_plan(plan, (3.0, 0.5), frame, DWBParams(prune_plan=False, prune_distance=1.0)) == (7, 7)
    # forward_prune_distance moves only the end: 2.2 m is cut to the window's 1.5 m; 1.2 m ends the
    # part at once, since i 11 is 1.44 m from the robot; without shorten_transformed_plan the
    # window's 1.5 m holds
    assert transform_plan(plan, (3.0, 0.5), frame, DWBParams(forward_prune_distance=2.2)) == (11, 30)
    assert transform_plan(plan, (3.0, 0.5), frame, DWBParams(forward_prune_distance=1.2)) == (11, 11)
    assert transform_plan(plan, (3.0, 0.5), frame, DWBParams(forward_prune_distance=1.2,
                                                              shorten_transformed_plan=False)) == (11, 30)


def open_local(x0=0.0, y0=0.0, n=60):
    return SimpleNamespace(cost=np.zeros((n, n), np.uint8), frame=GridFrame(n, n, 0.05, x0, y0))


def test_planner_drives_straight_down_an_open_plan_and_prunes_it():
    c = DWBLocalPlanner(humble())
    local = open_local()
    c.set_local_costmap(local)
    plan = np.column_stack([np.arange(0.5, 2.5, 0.05), np.full(40, 1.525), np.zeros(40)])
    c.reset(plan)
    v, w = c.command((0.5, 1.525, 0.0), (0.0, 0.0), 0.0)
    twists = twist_samples(c.params, (0.0, 0.0, 0.0))
    ties = np.flatnonzero(c.totals == c.totals.min())
    # the two fastest speeds with the three slowest turns end in the same cells: a tie of six,
    # which the first sample (x, then theta ascending) wins, as the C++ keeps only a strictly lower total
    xs, ths = np.unique(twists[:, 0]), np.unique(twists[:, 2])
    z = int(np.flatnonzero(ths == 0.0)[0])
    assert {tuple(t) for t in twists[ties]} == {(vx, 0.0, th) for vx in xs[-2:] for th in ths[z - 1:z + 2]}
    assert (v, w) == (twists[ties[0], 0], twists[ties[0], 2]) == (xs[-2], ths[z - 1])
    assert np.isfinite(c.totals).all()
    rollouts, chosen = c.candidates
    assert rollouts.shape[0] == len(twist_samples(c.params, (0, 0, 0))) and rollouts.shape[2] == 2
    assert chosen[0] == DOUBLE_EQ([0.5, 1.525]) and chosen[-1, 0] > 0.5 + 0.22 * 1.7 - 0.1
    c.command((2.2, 1.525, 0.0), (0.2, 0.0), 0.05)
    # Humble prunes what lies before the first pose within 1.5 m: x 0.5-0.7 here
    assert c._plan[0, 0] == DOUBLE_EQ(0.75) and len(c._plan) == len(plan) - 5


def test_planner_raises_no_valid_control_when_boxed_in():
    c = DWBLocalPlanner(humble())
    local = open_local()
    local.cost[:, 33:] = LETHAL                      # a wall ahead, its inscribed band reaching over the robot
    local.cost[:, 28:33] = INSCRIBED
    c.set_local_costmap(local)
    c.reset(np.column_stack([np.arange(1.5, 2.5, 0.05), np.full(20, 1.5), np.zeros(20)]))
    with pytest.raises(NoValidControl, match="no legal trajectory.*BaseObstacle/Trajectory Hits Obstacle"):
        c.command((1.5, 1.5, 0.0), (0.22, 0.0), 0.0)     # every trajectory starts on an INSCRIBED cell
    assert c.candidates is None


def test_the_controller_server_holds_then_fails_follow_path_on_no_valid_control():
    """NoValidControl is held as Nav2's controller server holds it: a zero command until
    failure_tolerance has passed since the last valid command, then PATIENCE_EXCEEDED."""
    from gpp_sim.nav import bt
    from gpp_sim.nav.checkers import ProgressChecker
    from gpp_sim.nav.navigator import ControllerServer, NavigatorParams

    class Refuses:
        cross_track_error = 0.0

        def reset(self, plan, costmap=None):
            pass

        def command(self, pose, vel, t):
            raise NoValidControl("DWB: no legal trajectory")

    events = []
    cs = ControllerServer(Refuses(), ProgressChecker((0, 0), radius=0.5, allowance=10.0),
                          NavigatorParams(failure_tolerance=0.3), on_event=lambda t, k, m: events.append((t, k)))
    cs.start(0.0, (0.0, 0.0, 0.0))
    out = [cs.compute(t, (0.0, 0.0, 0.0), (0.0, 0.0), 5.0) for t in (0.0, 0.1, 0.2, 0.3, 0.35)]
    assert [cmd for cmd, _, _ in out] == [(0.0, 0.0)] * 5
    assert [code for _, code, _ in out] == [bt.FOLLOW_PATH["NONE"]] * 4 + [bt.FOLLOW_PATH["PATIENCE_EXCEEDED"]]
    assert "no legal trajectory" in out[-1][2] and events == [(0.0, "no_valid_control")]   # held once, then failed


def test_candidates_in_the_rerun_log(tmp_path):
    from gpp_sim.observers import rerun_log as rl
    from gpp_sim.observers.rerun_log import RerunLogger, RerunParams
    from test_rerun_log import read_rows

    c = DWBLocalPlanner(humble())
    c.set_local_costmap(open_local())
    c.reset(np.column_stack([np.arange(0.5, 2.5, 0.05), np.full(40, 1.5), np.zeros(40)]))
    path = tmp_path / "dwb.rrd"
    with RerunLogger(rrd_path=path, params=RerunParams(candidates_rate_hz=10.0)) as lg:
        for k, t in enumerate((0.0, 0.05, 0.1)):          # the second is thinned out at 10 Hz
            c.command((0.5 + 0.01 * k, 1.5, 0.0), (0.1 * k, 0.0), t)
            lg.log_candidates(t, *c.candidates)
        rollouts, chosen = c.candidates
    rows = read_rows(path)
    roll = [r for r in rows[f"/{rl.CANDIDATES}"] if r.get("sim_time") is not None]
    best = [r for r in rows[f"/{rl.CHOSEN}"] if r.get("sim_time") is not None]
    assert [r["sim_time"].total_seconds() for r in roll] == [0.0, 0.1] and len(best) == 2
    strips = roll[-1]["LineStrips3D:strips"]
    assert len(strips) == rollouts.shape[0]
    assert np.allclose(np.asarray(strips[7])[:, :2], rollouts[7], atol=1e-6)
    assert np.allclose(np.asarray(best[-1]["LineStrips3D:strips"][0])[:, :2], chosen, atol=1e-6)


def test_closed_loop_through_the_door_without_contact():
    from gpp_sim.resources import maps_dir
    from gpp_sim.sim import SimParams, SimWorld, run

    world = SimWorld.from_map(maps_dir() / "small.yaml")
    params = SimParams(controller="dwb", xy_goal_tolerance=0.25, yaw_goal_tolerance=0.25)   # Humble's goal checker
    start, goal = (3.2, 2.6, 0.0), (4.8, 3.0, 0.0)
    result = run(world, start, goal, params=params, controller_params=humble())
    assert result.status == "arrived", result.message
    assert result.collisions == 0 and result.min_clearance_m > 0.0
    assert result.final_position_error_m <= 0.25 and result.final_yaw_error_rad <= 0.25
    t, x, y, yaw = result.trajectory[-1]
    assert x > 4.1                                              # through the door in the wall at x = 3.9-4.0


def test_speeds_beyond_the_burger_are_clamped_with_a_message():
    from gpp_sim.nav.dwb import clamp_to_robot

    values, messages = clamp_to_robot({"max_vel_x": 0.26, "min_vel_x": -0.3, "max_vel_y": 0.1, "max_vel_theta": 3.0,
                                       "max_speed_xy": 0.2}, 0.22, 2.84)
    assert values == {"max_vel_x": 0.22, "min_vel_x": -0.22, "max_vel_y": 0.0, "max_vel_theta": 2.84,
                      "max_speed_xy": 0.2}
    assert [k for k, _ in messages] == ["max_vel_x", "max_vel_theta", "min_vel_x", "max_vel_y"]
    assert "0.26 m/s is beyond the TurtleBot3 Burger's 0.22 m/s; clamped to 0.22" in messages[0][1]
    assert "no lateral speed" in messages[3][1]


def test_plan_sources_stop_where_the_plan_leaves_the_map():
    cost = np.zeros((50, 50), np.uint8)
    cost[25, 10] = NO_INFORMATION
    plan = np.column_stack([np.arange(-0.45, 4.0, 0.1), np.full(45, 2.55), np.zeros(45)])   # starts off the map
    c = critic("PathDist")
    c.prepare(context(cost, plan=plan, goal=plan[-1]))
    # sources: x = 0.05 .. 0.95 (cells 0-9); the unknown cell at x = 1.05 ends them
    assert c.values[25, :10].tolist() == [0.0] * 10 and c.values[25, 10] == 1.0 and c.values[25, 20] == 11.0
    g = critic("GoalDist")
    g.prepare(context(cost, plan=plan, goal=plan[-1]))
    assert g.values[25, 9] == 0.0                   # the last source cell, not the plan's end


def test_obstacle_footprint_scores_inscribed_cells():
    cost = np.zeros((50, 50), np.uint8)
    cost[25, 27] = LETHAL                           # inside the polygon: the edges alone are walked
    cost[25, 28] = INSCRIBED                        # on the front edge (x = 2.85)
    fp = np.array([[0.3, 0.1], [0.3, -0.1], [-0.1, -0.1], [-0.1, 0.1]])
    raw, bad = critic("ObstacleFootprint").score(context(cost, footprint=fp), batch_of([[(2.55, 2.55, 0.0)]]))
    assert bad[0] == 0 and raw[0] == INSCRIBED      # only LETHAL and NO_INFORMATION are illegal to it


def test_nested_critic_blocks_read_as_dotted_keys():
    flat = DWBParams.from_mapping({"critics": ["PathAlign"], "PathAlign.scale": 32.0,
                                   "PathAlign.forward_point_distance": 0.1})
    nested = DWBParams.from_mapping({"critics": ["PathAlign"], "PathAlign": {"scale": 32.0,
                                                                              "forward_point_distance": 0.1}})
    assert flat == nested
    assert (nested.critic_params[0][2].scale, nested.critic_params[0][2].forward_point_distance) == (32.0, 0.1)


def test_footprint_from_radius_is_costmap_2ds_sixteen_point_circle():
    """makeFootprintFromRadius: 16 points at angles 2 pi i / 16 on the circle of the radius."""
    from gpp_sim.map.footprint import footprint_from_radius

    fp = footprint_from_radius(0.22)
    assert fp.shape == (16, 2)
    np.testing.assert_allclose(fp[0], [0.22, 0.0])
    np.testing.assert_allclose(fp[4], [0.0, 0.22], atol=1e-15)
    np.testing.assert_allclose(np.hypot(fp[:, 0], fp[:, 1]), 0.22)
    np.testing.assert_allclose(np.diff(np.unwrap(np.arctan2(fp[:, 1], fp[:, 0]))), 2 * math.pi / 16)


def test_convex_fill_cells_is_the_outline_and_the_columns_between():
    """Costmap2D::convexFillCells, worked by hand: a square whose corners lie in cells (10, 10)
    and (15, 15) fills the 6 x 6 block; a triangle fills each column from its lowest to its
    highest outline cell (Bresenham from (2, 2) to (8, 5): y steps at x 3, 5, 7 with error
    3 + 3k against 6); a vertex off the map clears nothing, as setConvexPolygonCost fails."""
    from gpp_sim.map.footprint import convex_fill_cells

    f = GridFrame(20, 20, 0.05, 0.0, 0.0)
    sq = [(0.52, 0.52), (0.78, 0.52), (0.78, 0.78), (0.52, 0.78)]
    r, c = convex_fill_cells(f, sq, (0.0, 0.0, 0.0))
    assert set(zip(r.tolist(), c.tolist())) == {(y, x) for y in range(10, 16) for x in range(10, 16)}
    tri = [(0.125, 0.125), (0.425, 0.275), (0.125, 0.275)]     # cells (2, 2), (8, 5), (2, 5)
    r, c = convex_fill_cells(f, tri, (0.0, 0.0, 0.0))
    low = {2: 2, 3: 3, 4: 3, 5: 4, 6: 4, 7: 5, 8: 5}             # the hypotenuse's Bresenham cells
    want = {(y, x) for x, lo in low.items() for y in range(lo, 6)}
    assert set(zip(r.tolist(), c.tolist())) == want
    r, _ = convex_fill_cells(f, sq, (-0.6, 0.0, 0.0))
    assert r.size == 0


def test_footprint_clearing_clears_the_robot_radius_circle_as_nav2(tmp_path):
    """Costmap2DROS builds the footprint from robot_radius when none is given, and the obstacle
    layer clears that polygon under the robot (ObstacleLayer::updateCosts). With Humble's
    robot_radius 0.22 a hit 0.18 m ahead (outside the Burger's polygon, inside the circle) is
    cleared and the robot's own cell stays below INSCRIBED, so DWB keeps its rotations in place
    (every trajectory starts there); a hit 0.35 m ahead is kept."""
    import textwrap
    from gpp_sim.nav.nav2_params import load_config
    from gpp_sim.sim import Costmaps
    from gpp_sim.world.lidar import LidarScan
    from gpp_sim.map.costmap import Costmap, CostmapParams, inflate

    path = tmp_path / "p.yaml"
    path.write_text(textwrap.dedent("""
        local_costmap:
          local_costmap:
            ros__parameters:
              robot_radius: 0.22
    """))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sim = load_config(path).sim
    static = np.zeros((60, 60), np.uint8)
    cm = Costmap(inflate(static, 0.05, CostmapParams()), GridFrame(60, 60, 0.05), CostmapParams())
    burger = np.array([(-0.105, -0.105), (-0.105, 0.105), (0.041, 0.105), (0.041, -0.105)])
    world = SimpleNamespace(costmap=cm, static_layer=static, planner_costmap=cm, planner_static_layer=static,
                            drive=SimpleNamespace(footprint=burger), footprint=burger)
    maps = Costmaps(world, sim)
    pose = (1.5, 1.5, 0.0)
    maps.add_scan(LidarScan(0.0, np.array([0.0, math.pi / 2]), np.array([0.18, 0.35]), np.array([1.5, 1.5, 0.18]),
                            np.eye(3)))
    maps.update(0.0, pose)
    def marks_within(m, reach):
        f = m.local.frame
        rc = np.argwhere(m.local.obstacles.grid == LETHAL)
        xy = np.column_stack([f.origin_x + (rc[:, 1] + 0.5) * 0.05, f.origin_y + (rc[:, 0] + 0.5) * 0.05])
        return int(np.count_nonzero(np.hypot(xy[:, 0] - 1.5, xy[:, 1] - 1.5) < reach)), len(rc)

    assert marks_within(maps, 0.3) == (0, 1)                   # the 0.18 m hit cleared, the 0.35 m one kept
    assert maps.local.cost_at(1.5, 1.5) < INSCRIBED
    # the project's default cost map (robot_radius 0.105, no footprint) clears its own circle only
    maps = Costmaps(world, sim.__class__())
    maps.add_scan(LidarScan(0.0, np.array([0.0]), np.array([0.18]), np.array([1.5, 1.5, 0.18]), np.eye(3)))
    maps.update(0.0, pose)
    assert marks_within(maps, 0.3) == (1, 1)
