"""Nav2's MPPI controller: the numeric cases of nav2_mppi_controller/test (critics_tests.cpp,
motion_model_tests.cpp, noise_generator_test.cpp, optimizer_unit_tests.cpp, utils_test.cpp and
nav2_controller's path_handler.cpp) with their inputs and expected numbers, formulas from the
sources on hand-made cases for the critics Nav2 tests only by name (CostCritic, ObstaclesCritic),
seeded runs repeated bit for bit, and a short closed loop round an unmapped box.

Nav2's tests use a default Costmap2DROS: 5 x 5 m at 0.1 m, origin (0, 0), all free.
"""

from __future__ import annotations

import math
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from gpp_sim.nav.control import CONTROLLERS, make_controller
from gpp_sim.map.costmap import INSCRIBED, LETHAL, Costmap, CostmapParams
from gpp_sim.errors import ConfigError
from gpp_sim.map.grid import GridFrame
from gpp_sim.nav.mppi import (MPPIController, MPPIFailure, MPPIOptimizer, MPPIParams, PathPruner, clamp_velocity_by_accel,
                          fill_normal, integrate, rng_state, savitzky_golay, trajectory_valid)
from gpp_sim.nav.mppi_critics import (ConstraintCriticParams, CostCriticParams, CriticData, GoalAngleCriticParams,
                                  GoalCriticParams, ObstaclesCriticParams, PathAlignCriticParams, PathAngleCriticParams,
                                  PathFollowCriticParams, PreferForwardCriticParams, TwirlingCriticParams,
                                  VelocityDeadbandCriticParams, furthest_reached_path_point, normalize_angles,
                                  path_points_valid, pose_point_angle, score_constraint, score_cost, score_goal,
                                  score_goal_angle, score_obstacles, score_path_align, score_path_angle,
                                  score_path_follow, score_prefer_forward, score_twirling, score_velocity_deadband,
                                  shortest_angular_distance)

pytestmark = pytest.mark.filterwarnings("ignore:MPPI. controller period is less than model_dt")

BRINGUP = Path(__file__).resolve().parents[1] / "../shared/anchors/nav2/nav2_bringup/params/nav2_params.yaml"


def nav2_costmap() -> np.ndarray:
    """Nav2's test cost map: 50 x 50 cells of 0.1 m, free (rows = y)."""
    return np.zeros((50, 50), np.uint8)


def data(b=1000, t=30, *, path_n=10, dt=0.1, pose=(0.0, 0.0, 0.0), length=0.0, cost=None, **kw) -> CriticData:
    """Nav2's test CriticData: zero state and trajectories of b x t, a zero path of path_n points."""
    z = np.zeros((b, t), np.float32)
    return CriticData(vx=z.copy(), wz=z.copy(), traj_x=z.copy(), traj_y=z.copy(), traj_yaw=z.copy(),
                      path_x=np.zeros(path_n), path_y=np.zeros(path_n), path_yaw=np.zeros(path_n), pose=pose,
                      local_path_length=length, model_dt=dt, cost=nav2_costmap() if cost is None else cost,
                      origin=(0.0, 0.0), resolution=0.1, **kw)


# ------------------------------------------------------------------------- critics_tests.cpp

def test_constraint_critic_nav2_numbers():
    d = data()
    d.vx[:] = 0.40
    d.wz[:] = 1.0
    p = ConstraintCriticParams()
    score_constraint(p, d)
    assert abs(d.costs.sum()) < 1e-6
    d.vx[999] = 0.60
    score_constraint(p, d)
    assert d.costs[999] == pytest.approx(1.2, abs=0.01)    # 4.0 weight * 0.1 dt * 0.1 over * 30 steps
    d.costs[:] = 0
    d.vx[1] = -0.45
    score_constraint(p, d)
    assert d.costs[1] == pytest.approx(1.2, abs=0.01)
    d.costs[:] = 0
    score_constraint(ConstraintCriticParams(cost_power=2), d)
    assert d.costs[1] == pytest.approx(1.44, abs=0.01)


def test_goal_angle_critic_nav2_numbers():
    d = data(path_n=10)
    d.path_x[9], d.path_yaw[9] = 10.0, 3.14
    p = GoalAngleCriticParams()
    for x in (1.0, 9.2):                           # farther than threshold_to_consider 0.5
        d.local_path_length = abs(x - 10.0)
        score_goal_angle(p, d)
        assert abs(d.costs.sum()) < 1e-6
    d.local_path_length = abs(9.7 - 10.0)
    score_goal_angle(p, d)
    assert d.costs[0] == pytest.approx(9.42, abs=0.02)   # 3.14 * 3.0


def test_goal_angle_critic_symmetric_nav2_numbers():
    p = GoalAngleCriticParams(symmetric_yaw_tolerance=True)
    for yaw, expected in ((3.14, 0.0), (0.0, 0.0), (1.57, 4.71)):
        d = data(length=0.3)
        d.path_x[9], d.path_yaw[9] = 10.0, yaw
        score_goal_angle(p, d)
        assert d.costs[0] == pytest.approx(expected, abs=0.02)


def test_goal_critic_nav2_numbers():
    d = data(length=9.0)
    d.path_x[9] = 10.0
    score_goal(GoalCriticParams(), d)
    assert abs(d.costs.sum()) < 1e-6
    d = data(length=0.5)
    d.path_x[9] = 0.5
    score_goal(GoalCriticParams(), d)
    assert d.costs[2] == pytest.approx(2.5, abs=1e-6)          # 0.5 m * 5.0
    assert d.costs.sum() == pytest.approx(2500.0, abs=1e-2)


def test_path_angle_critic_nav2_numbers_in_every_mode():
    p = PathAngleCriticParams()
    d = data(length=0.15)
    d.path_x[9] = 0.15
    score_path_angle(p, d)                                       # within threshold: nothing
    assert abs(d.costs.sum()) < 1e-6

    def case(mode, x6, y6):
        d = data(length=0.95, furthest_reached=2)                # 2 + offset 4 = the 6th point
        d.path_x[9] = 0.95
        d.path_x[6], d.path_y[6] = x6, y6
        score_path_angle(p, d, mode=mode)
        return d.costs

    assert abs(case(0, 1.0, 0.0).sum()) < 1e-6
    assert case(0, -1.0, 4.0)[0] == pytest.approx(3.9947, abs=1e-2)   # atan2(4, -1) * 2.2
    assert abs(case(1, 1.0, 0.0).sum()) < 1e-6
    assert abs(case(1, -1.0, 0.0).sum()) < 1e-6
    assert case(1, -1.0, 4.0)[0] == pytest.approx(2.9167, abs=1e-2)   # the reversed heading is closer
    assert abs(case(2, 1.0, 0.0).sum()) < 1e-6
    assert abs(case(2, -1.0, 0.0).sum()) < 1e-6
    assert case(2, -1.0, 4.0)[0] == pytest.approx(2.9167, abs=1e-2)


def test_prefer_forward_critic_nav2_numbers():
    p = PreferForwardCriticParams()
    d2 = data(length=abs(1.0 - 0.15))
    d2.vx[:] = 1.0
    score_prefer_forward(p, d2)
    assert abs(d2.costs.sum()) < 1e-6
    d2.vx[:] = -1.0
    score_prefer_forward(p, d2)
    assert d2.costs[0] == pytest.approx(15.0, abs=1e-3)        # 1.0 * 0.1 dt * 5.0 * 30
    d3 = data(length=0.2)                                       # below threshold_to_consider 0.5
    d3.vx[:] = -1.0
    score_prefer_forward(p, d3)
    assert abs(d3.costs.sum()) < 1e-6


def test_twirling_critic_nav2_numbers_and_noise_expectation():
    p = TwirlingCriticParams()
    d = data(length=abs(1.0 - 0.15), goal_xy_tolerance=0.25)
    score_twirling(p, d)
    assert abs(d.costs.sum()) < 1e-6
    d.wz[0] = 10.0
    score_twirling(p, d)
    assert d.costs[0] == pytest.approx(100.0, abs=1e-6)        # mean(10) * 10
    d = data(length=0.1, goal_xy_tolerance=0.25)                # inside the goal tolerance: off
    d.wz[:] = 10.0
    score_twirling(p, d)
    assert abs(d.costs.sum()) < 1e-6
    # Nav2 feeds one row of N(0, 0.5) noise (its own engine); here the expectation over a
    # batch: E|N(0, s)| = s sqrt(2 / pi), times the weight
    d = data(length=1.0)
    d.wz[:] = np.random.default_rng(1).normal(0.0, 0.5, d.wz.shape)
    score_twirling(p, d)
    assert d.costs.mean() == pytest.approx(10.0 * 0.5 * math.sqrt(2.0 / math.pi), rel=0.01)


def test_path_follow_critic_nav2_numbers():
    p = PathFollowCriticParams()
    d = data(path_n=6, length=abs(2.0 - 1.8), pose=(2.0, 0.0, 0.0))
    d.path_x[5] = 1.8
    score_path_follow(p, d)
    assert abs(d.costs.sum()) < 1e-6
    d = data(path_n=6, length=abs(2.0 - 0.15), pose=(2.0, 0.0, 0.0))
    d.path_x[5] = 0.15
    score_path_follow(p, d)
    assert d.costs.sum() == pytest.approx(750.0, abs=1e-2)     # 0.15 * 5 * 1000


def test_path_align_critic_nav2_numbers():
    p = PathAlignCriticParams()
    d = data(path_n=10, length=abs(1.0 - 0.85), pose=(1.0, 0.0, 0.0))
    d.path_x[9] = 0.85
    score_path_align(p, d)                                       # within threshold_to_consider
    assert abs(d.costs.sum()) < 1e-6
    d.path_x[9] = 0.15
    d.local_path_length = abs(1.0 - 0.15)
    score_path_align(p, d)                                       # furthest point 0 < offset 20
    assert abs(d.costs.sum()) < 1e-6
    d.furthest_reached = 21
    score_path_align(p, d)                                       # zero trajectories on a zero path
    assert abs(d.costs.sum()) < 1e-6

    px = [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9] + [0.9] * 12
    d = data(path_n=22, length=0.9, furthest_reached=21)
    d.path_x[:] = px
    d.traj_x[:] = 0.66
    score_path_align(p, d)
    assert d.costs.sum() == pytest.approx(6600.0, abs=1e-2)    # 0.66 * 1000 * 10

    cost = nav2_costmap()
    cost[11:31, 11:31] = LETHAL                                  # 1.1 - 3 m, the path inside it
    d = data(path_n=22, length=1.5, furthest_reached=21, cost=cost)
    d.path_x[:], d.path_y[:] = 1.5, 1.5
    d.traj_x[:] = 0.66
    score_path_align(p, d)
    assert abs(d.costs.sum()) < 1e-6


def test_velocity_deadband_critic_nav2_numbers_diff_drive():
    p = VelocityDeadbandCriticParams(deadband_velocities=(0.08, 0.08, 0.08))
    d = data()
    d.vx[:], d.wz[:] = 0.80, 0.80
    score_velocity_deadband(p, d)
    assert abs(d.costs.sum()) < 1e-6
    d.vx[:], d.wz[:] = 0.01, 0.021
    score_velocity_deadband(p, d)
    # Nav2's case is omnidirectional (19.845 with vy 0.02); without vy: 35 * 0.1 * (0.07 + 0.059) * 30
    assert d.costs[1] == pytest.approx(35.0 * 0.1 * (0.07 + 0.059) * 30, abs=0.01)


def test_cost_and_obstacles_critics_refuse_a_footprint_they_do_not_have():
    """Nav2's CostCriticMisAlignedParams / ObstacleCriticMisalignedParams: consider_footprint with a
    cost map that has a robot radius only."""
    cm = Costmap(nav2_costmap(), GridFrame(50, 50, 0.1), CostmapParams(robot_radius=0.1))
    plan = np.column_stack([np.linspace(1.0, 3.0, 21), np.full(21, 2.5), np.zeros(21)])
    for field in ("CostCritic", "ObstaclesCritic"):
        crit = getattr(MPPIParams(), field).__class__(consider_footprint=True)
        c = MPPIController(MPPIParams(batch_size=8, critics=(field,), **{field: crit}))
        c.reset(plan, cm)
        with pytest.raises(ConfigError, match="consider_footprint"):
            c.command((1.0, 2.5, 0.0), (0.0, 0.0), 0.0)


# ---------------------------------------------------------------- CostCritic / ObstaclesCritic formulas

def test_cost_critic_sums_strided_costs_and_collides_as_the_source():
    cost = nav2_costmap()
    cost[5, 10] = 100         # cell (x 1.0-1.1, y 0.5-0.6)
    cost[5, 20] = INSCRIBED
    cost[5, 30] = LETHAL
    d = data(b=4, t=5, length=5.0)
    d.cost = cost
    d.traj_y[:] = 0.55
    d.traj_x[0] = [0.05, 0.55, 1.05, 2.05, 0.45]   # strided points 0, 2, 4: 0.05, 1.05 (100), 0.45
    d.traj_x[1] = [0.05, 1.05, 0.25, 3.05, 0.35]   # strided: 0.05, 0.25, 0.35: free
    d.traj_x[2] = [0.05, 0.15, 3.05, 0.25, 0.35]   # lethal at stride 1
    d.traj_x[3] = [2.05, 2.05, 2.05, 2.05, 2.05]   # INSCRIBED: a collision for a circular robot
    p = CostCriticParams()
    score_cost(p, d)
    w = 3.81 / 254.0 / 3                             # weight / 254 / points evaluated
    assert d.costs[0] == pytest.approx(100 * w, rel=1e-5)
    assert d.costs[1] == 0.0
    assert d.costs[2] == pytest.approx(1e6 * w, rel=1e-5)
    assert d.costs[3] == pytest.approx(1e6 * w, rel=1e-5)
    assert not d.fail_flag
    d = data(b=1, t=5, length=0.2)                   # near the goal (< near_goal_distance 0.5): only critical costs
    d.cost = cost
    d.traj_y[:] = 0.55
    d.traj_x[0] = [0.05, 0.55, 1.05, 1.55, 3.05]
    score_cost(p, d)
    assert d.costs[0] == pytest.approx(1e6 * w, rel=1e-5) and d.fail_flag   # every trajectory collides
    d = data(b=1, t=5, length=0.2)
    d.cost = cost
    d.traj_y[:] = 0.55
    d.traj_x[0] = [0.05, 0.55, 1.05, 1.55, 0.45]
    score_cost(p, d)
    assert d.costs[0] == 0.0                           # the 100 is not counted near the goal


def test_cost_critic_with_footprint_counts_inscribed_as_critical():
    cost = nav2_costmap()
    cost[25, 25] = INSCRIBED
    fp = np.array([[-0.05, -0.05], [-0.05, 0.05], [0.05, 0.05], [0.05, -0.05]])
    d = data(b=1, t=1, length=5.0, footprint=fp, inscribed_radius=0.05, circumscribed_radius=0.0707,
             inflation_radius=0.55, cost_scaling_factor=10.0)
    d.cost = cost
    d.traj_x[:], d.traj_y[:] = 2.55, 2.55
    score_cost(CostCriticParams(consider_footprint=True), d)
    # the footprint's edges lie on cells 24 and 26: cost 0 there, not a collision; the
    # centre cell's 253 >= near_collision_cost adds critical_cost
    assert d.costs[0] == pytest.approx(300.0 * 3.81 / 254.0, rel=1e-5)


def test_obstacles_critic_distance_terms_from_the_inflation_formula():
    scale, inscribed, radius = 10.0, 0.1, 0.55
    c = 100
    cost = nav2_costmap()
    cost[5, 10] = c
    d = data(b=2, t=3, length=5.0, inscribed_radius=inscribed, inflation_radius=radius, cost_scaling_factor=scale)
    d.cost = cost
    d.traj_y[:] = 0.55
    d.traj_x[0] = [0.05, 1.05, 0.05]          # one point on the cost-100 cell
    d.traj_x[1] = [0.05, 0.05, 0.05]          # free
    p = ObstaclesCriticParams(collision_margin_distance=0.2)
    score_obstacles(p, d)
    dist = (scale * inscribed - math.log(c) + math.log(253.0)) / scale - inscribed
    raw = max(0.2 - dist, 0.0)
    rep = (radius - dist) / 3                   # minus the batch minimum (0), over the length
    assert d.costs[0] == pytest.approx(20.0 * raw + 1.5 * rep, rel=1e-4)
    assert d.costs[1] == 0.0


# ------------------------------------------------------------------------- motion_model_tests.cpp

def _opt(**kw) -> MPPIOptimizer:
    kw.setdefault("batch_size", 8)
    kw.setdefault("time_steps", 20)
    return MPPIOptimizer(MPPIParams(**kw))


def test_diff_drive_predict_follows_the_controls_within_the_limits():
    o = _opt(batch_size=1000, time_steps=50, ax_max=1000.0, ax_min=-1000.0, az_max=1000.0)
    o.cvx[:], o.cwz[:] = 10.0, 1.0
    o.vx[:, 0], o.wz[:, 0] = 10.0, 1.0
    o.predict()
    assert np.allclose(o.vx, o.cvx) and np.allclose(o.wz, o.cwz)
    o = _opt(batch_size=2, time_steps=5)                 # ax 3 / az 3.5 at model_dt 0.05
    o.cvx[:], o.cwz[:] = 1.0, -1.0
    o.vx[:, 0], o.wz[:, 0] = 0.0, 0.0
    o.predict()
    assert np.allclose(o.vx[0], [0.0, 0.15, 0.30, 0.45, 0.60], atol=1e-6)
    assert np.allclose(o.wz[0], [0.0, -0.175, -0.35, -0.525, -0.70], atol=1e-6)


def _push(o: MPPIOptimizer, v: float, w: float) -> None:
    for hist, val in zip(o.cmd_history, (v, w)):
        if hist.size:
            hist[:-1] = hist[1:].copy()
            hist[-1] = val


def test_delay_replay_nav2_numbers():
    o = _opt(model_delay_vx=0.10, model_delay_wz=0.15, ax_max=1000.0, ax_min=-1000.0, az_max=1000.0)
    for v, w in ((1.0, 3.0), (5.0, 7.0), (9.0, 4.0)):
        _push(o, v, w)
    o.predict()
    assert np.all(o.vx[:, 0] == 0) and np.all(o.wz[:, 0] == 0)
    assert np.all(o.vx[:, 1] == 9.0) and np.all(o.wz[:, 1] == 7.0) and np.all(o.wz[:, 2] == 4.0)
    assert np.all(o.vx[:, 2:4] == 0) and np.all(o.wz[:, 3] == 0)


def test_delay_history_cleared_by_reset_and_zero_delay_skips_the_shift():
    o = _opt(model_delay_vx=0.10, model_delay_wz=0.15)
    _push(o, 7.0, 7.0)
    o.reset()
    o.predict()
    assert np.all(o.vx[:, 1] == 0) and np.all(o.wz[:, 1:3] == 0)
    o = _opt(ax_max=1000.0, ax_min=-1000.0)
    o.vx[:, 0], o.cvx[:] = 2.0, 2.0
    o.predict()
    assert np.all(o.vx == 2.0)


def test_clamp_raw_controls_rewrites_the_raw_command_nav2_numbers():
    o = _opt(batch_size=1, time_steps=3, model_dt=1.0, ax_max=1.0, ax_min=-1.0, az_max=1.0, clamp_raw_controls=True)
    o.cvx[:, :2], o.cwz[:, :2] = 5.0, 5.0
    o.predict()
    assert o.vx[0, 1] == 1.0 and o.vx[0, 2] == 2.0 and o.wz[0, 1] == 1.0 and o.wz[0, 2] == 2.0
    assert o.cvx[0, 0] == 1.0 and o.cvx[0, 1] == 2.0 and o.cwz[0, 0] == 1.0 and o.cwz[0, 1] == 2.0


# ------------------------------------------------------------------------- noise_generator_test.cpp

@pytest.mark.parametrize("regenerate", [True, False])
def test_noise_generator_nav2_cases_and_statistics(regenerate):
    o = _opt(batch_size=100, time_steps=25, vx_std=0.1, wz_std=0.1, regenerate_noises=regenerate,
             controller_frequency=30.0)
    ramp = np.arange(25, dtype=np.float32)

    def noised():
        o.seq_vx[:], o.seq_wz[:] = ramp, ramp
        o.speed = (0.0, 0.0)
        o.generate_noised_trajectories((0.0, 0.0, 0.0))
        return o.cvx.copy(), o.cwz.copy()

    vx1, wz1 = noised()
    assert vx1[0, 0] != 0 and wz1[0, 0] != 0 and vx1[0, 9] != 9 and wz1[0, 9] != 9
    assert abs(vx1[0, 0]) < 0.3 and abs(wz1[0, 0]) < 0.3 and abs(vx1[0, 9] - 9) < 0.3 and abs(wz1[0, 9] - 9) < 0.3
    noise = np.concatenate([(vx1 - ramp).ravel(), (wz1 - ramp).ravel()])   # 5000 draws of N(0, 0.1)
    assert abs(noise.mean()) < 5 * 0.1 / math.sqrt(noise.size)
    assert noise.std() == pytest.approx(0.1, rel=0.05)
    assert abs(np.corrcoef((vx1 - ramp).ravel(), (wz1 - ramp).ravel())[0, 1]) < 0.1
    vx2, wz2 = noised()
    if regenerate:
        assert vx2[0, 0] != vx1[0, 0] and wz2[0, 0] != wz1[0, 0] and vx2[0, 9] != vx1[0, 9]
    else:
        assert np.array_equal(vx2, vx1) and np.array_equal(wz2, wz1)


def _normal_cdf(x: np.ndarray, std: float) -> np.ndarray:
    return 0.5 * (1.0 + np.vectorize(math.erf)(np.asarray(x, np.float64) / (std * math.sqrt(2.0))))


def test_noise_draws_follow_the_normal_law_in_the_body_and_the_tails():
    # the oracle is the normal distribution itself: Kolmogorov-Smirnov distance to N(0, std)'s
    # CDF (erf), and the share of draws beyond the ziggurat's base (r = 3.654, the tail branch)
    # and beyond 4.5 std against 2 (1 - Phi), within 4 binomial standard deviations
    std, n = 0.4, 400_000
    x = np.empty(n, np.float32)
    fill_normal(rng_state(11), x, np.float32(std))
    xs = np.sort(x.astype(np.float64))
    cdf = _normal_cdf(xs, std)
    i = np.arange(1, n + 1)
    ks = max(np.max(i / n - cdf), np.max(cdf - (i - 1) / n))
    assert ks < 1.63 / math.sqrt(n)                  # the 1 % critical value
    assert abs(x.mean()) < 4 * std / math.sqrt(n)
    assert x.std() == pytest.approx(std, rel=4 * math.sqrt(0.5 / n))
    for z in (1.0, 3.6541528853610088, 4.5):
        p = 2.0 * (1.0 - _normal_cdf(np.array([z * std]), std)[0])
        assert abs(np.mean(np.abs(x) > z * std) - p) < 4 * math.sqrt(p * (1 - p) / n) + 1.0 / n
    # one layer of 256 leaves no gap: each of 16 equal-probability bins near the centre filled as expected
    edges = np.linspace(-0.1, 0.1, 17) * std
    counts = np.histogram(x, edges)[0]
    expect = n * np.diff(_normal_cdf(edges, std))
    assert np.all(np.abs(counts - expect) < 5 * np.sqrt(expect))


def test_noise_draws_repeat_with_the_seed_and_advance_the_state():
    a, b, c = (np.empty((50, 7), np.float32) for _ in range(3))
    s1, s2 = rng_state(3), rng_state(3)
    fill_normal(s1, a, np.float32(0.2))
    fill_normal(s2, b, np.float32(0.2))
    assert np.array_equal(a, b) and np.array_equal(s1, s2)
    fill_normal(s1, c, np.float32(0.2))
    assert not np.array_equal(a, c)
    assert not np.array_equal(rng_state(3), rng_state(4))
    odd = np.empty(7, np.float32)                   # an odd count uses half of the last 64 bits
    fill_normal(rng_state(3), odd, np.float32(0.2))
    assert np.array_equal(odd, a.reshape(-1)[:7])


# ------------------------------------------------------------------------- optimizer_unit_tests.cpp

def test_set_offset_nav2_cases():
    with pytest.raises(ConfigError, match="model_dt"):
        MPPIParams(model_dt=0.1, controller_frequency=1.0)     # period >> model_dt
    with pytest.warns(UserWarning, match="less than model_dt"):
        assert not MPPIOptimizer(MPPIParams(model_dt=0.1, controller_frequency=30.0, batch_size=4)).shift
    assert MPPIOptimizer(MPPIParams(model_dt=0.1, controller_frequency=10.0, batch_size=4)).shift


def test_reset_zeroes_everything():
    o = _opt(batch_size=100, time_steps=10, controller_frequency=20.0)
    o.vx[:] = 0.43432
    o.seq_vx[:] = 342.0
    o.history[0] = (43, 5646)
    o.costs[:] = 5.32
    o.traj_x[:] = 432.234
    o.reset()
    assert not o.vx.any() and not o.seq_vx.any() and not o.history.any() and not o.costs.any() and not o.traj_x.any()


def test_fallback_nav2_case():
    o = _opt(retry_attempt_limit=2)
    assert o.fallback(False) is False
    assert o.fallback(True) is True
    assert o.fallback(True) is True
    with pytest.raises(MPPIFailure):
        o.fallback(True)


def test_prepare_predicts_the_speed_one_period_towards_the_last_command():
    o = _opt(controller_frequency=30.0, model_dt=0.05)
    dt = float(np.float32(1 / 30))
    o.prepare((0.5, 1.0))                                    # last command (0, 0): decelerate by one period
    assert o.speed == pytest.approx((0.5 - 3.0 * dt, 1.0 - 3.5 * dt))
    o.last_cmd = (0.52, 1.05)
    o.prepare((0.5, 1.0))
    assert o.speed == pytest.approx((0.52, 1.05))
    o = _opt(open_loop=True)
    o.last_cmd = (0.3, 0.2)
    o.prepare((0.0, 0.0))
    assert o.speed == (0.3, 0.2)


def test_shift_control_sequence_nav2_case():
    o = _opt(time_steps=100)
    o.seq_vx[:3] = (9999, 6, 888)
    o.seq_wz[:3] = (9999, 6, 888)
    o.shift_control_sequence()
    for s in (o.seq_vx, o.seq_wz):
        assert (s[0], s[1], s[2]) == (6, 888, 0)


def test_apply_control_sequence_constraints_nav2_cases():
    o = _opt(time_steps=50, controller_frequency=30.0, vx_max=1.0, vx_min=-1.0, wz_max=2.0)
    for speed, value, expected in (((1.0, 2.0), (1.0, 2.0), (1.0, 2.0)), ((1.0, 2.0), (5.0, 5.0), (1.0, 2.0)),
                                   ((-1.0, -2.0), (-5.0, -5.0), (-1.0, -2.0))):
        o.speed = speed
        o.seq_vx[:], o.seq_wz[:] = value
        o.apply_constraints()
        assert np.allclose(o.seq_vx, expected[0]) and np.allclose(o.seq_wz, expected[1])


def test_update_state_velocities_nav2_cases():
    o = _opt(batch_size=1000, time_steps=50, vx_max=1.0, vx_min=-1.0, wz_max=2.0)
    dvx, dwz = 3.0 * 0.05, 3.5 * 0.05
    for s in (1.0, -1.0):
        o.cvx[:], o.cwz[:] = 0.75 * s, 0.1 * s
        o.vx[:, 0], o.wz[:, 0] = 5.0 * s, 6.0 * s
        o.predict()
        assert o.vx[0, 0] == 5.0 * s and o.wz[0, 0] == 6.0 * s
        lo_v, hi_v = (5.0 - dvx, 5.0 + dvx) if s > 0 else (-5.0 - dvx, -5.0 + dvx)
        assert o.vx[0, 1] == pytest.approx(min(max(0.75 * s, lo_v), hi_v), abs=1e-6)
        assert o.wz[0, 1] == pytest.approx(min(max(0.1 * s, 6.0 * s - dwz), 6.0 * s + dwz), abs=1e-6)


def test_control_from_sequence_nav2_case():
    o = _opt(time_steps=10, controller_frequency=30.0)
    o.seq_vx[:], o.seq_wz[:] = 0.25, 0.1
    assert o.control() == pytest.approx((0.25, 0.1), abs=1e-6)


def test_integrate_state_velocities_nav2_cases():
    vx = np.full((1000, 50), 0.1, np.float32)
    vx[:, 0] = 0.0
    wz = np.zeros_like(vx)
    x, y, yaw = integrate(vx, wz, (0.0, 0.0, 0.0), 0.1)
    assert not y.any() and not yaw.any()
    assert np.allclose(x[1], np.arange(50) * 0.1 * 0.1, atol=1e-3)
    wz[:] = 0.2
    wz[:, 0] = 0.0
    x, y, yaw = integrate(vx, wz, (0.0, 0.0, 0.0), 0.1)
    ex = ey = 0.0
    for i in range(1, 50):
        ex += 0.1 * math.cos(0.2 * 0.1 * (i - 1)) * 0.1
        ey += 0.1 * math.sin(0.2 * 0.1 * (i - 1)) * 0.1
        assert x[1, i] == pytest.approx(ex, abs=1e-6) and y[1, i] == pytest.approx(ey, abs=1e-6)


def test_inter_iteration_constraints_nav2_cases():
    kw = dict(model_dt=0.05, batch_size=100, time_steps=10, ax_max=2.0, ax_min=-1.0, az_max=2.0)
    o = MPPIOptimizer(MPPIParams(controller_frequency=20.0, open_loop=True, **kw))
    assert o.shift
    o.speed = (0.1, 0.2)
    o.seq_vx[0] = o.seq_wz[0] = 5.0
    o.inter_iteration_constraints()
    assert (o.seq_vx[0], o.seq_wz[0]) == pytest.approx((0.1, 0.2))
    with pytest.warns(UserWarning):
        o = MPPIOptimizer(MPPIParams(controller_frequency=40.0, open_loop=True, **kw))   # period 0.025
    for speed, value, expected in (((0.0, 0.0), 5.0, 0.05), ((0.5, 0.0), -5.0, 0.475), ((0.5, 0.0), 5.0, 0.55)):
        o.speed = speed
        o.seq_vx[0] = value
        o.seq_wz[0] = 5.0
        o.inter_iteration_constraints()
        assert o.seq_vx[0] == pytest.approx(expected, abs=1e-6)
        assert o.seq_wz[0] == pytest.approx(0.05, abs=1e-6)


def test_clamp_velocity_by_accel_both_directions():
    assert clamp_velocity_by_accel(0.5, 5.0, -0.025, 0.05) == pytest.approx(0.55)
    assert clamp_velocity_by_accel(0.5, -5.0, -0.025, 0.05) == pytest.approx(0.475)
    assert clamp_velocity_by_accel(-0.5, -5.0, -0.025, 0.05) == pytest.approx(-0.55)
    assert clamp_velocity_by_accel(-0.5, 5.0, -0.025, 0.05) == pytest.approx(-0.475)


# ------------------------------------------------------------------------- utils_test.cpp

def test_angles_nav2_cases():
    a = np.where(np.arange(100) % 2 == 0, -np.arange(100.0) ** 2, np.arange(100.0) ** 2).astype(np.float32)
    n = normalize_angles(a)
    assert np.all((n >= -math.pi) & (n <= math.pi))
    d = shortest_angular_distance(a, np.zeros(100))
    assert np.all((d >= -math.pi) & (d <= math.pi))
    pose = (0.0, 0.0, 0.0)
    assert pose_point_angle(pose, 1.0, 0.0, True) == pytest.approx(0.0, abs=1e-6)
    assert pose_point_angle(pose, 1.0, 0.0, False) == pytest.approx(0.0, abs=1e-6)
    assert pose_point_angle(pose, -1.0, 0.0, False) == pytest.approx(0.0, abs=1e-6)
    assert pose_point_angle(pose, -1.0, 0.0, True) == pytest.approx(math.pi, abs=1e-6)
    for yaw, expected, tol in ((0.0, 0.0, 1e-6), (math.pi, math.pi, 1e-6), (0.1, 0.0, 1e-3), (3.04159, math.pi, 1e-3)):
        assert pose_point_angle(pose, 1.0, 0.0, point_yaw=yaw) == pytest.approx(expected, abs=tol)


def test_furthest_reached_point_nav2_cases():
    d = data(b=100, t=2, path_n=10, furthest_reached=99999)
    assert furthest_reached_path_point(d) == 99999
    d = data(b=100, t=2, path_n=10)
    assert furthest_reached_path_point(d) == 0
    d = data(b=100, t=2, path_n=10)
    d.traj_x[:, 1] = 1.0
    d.path_x[:] = 0.2 * np.arange(10)
    assert furthest_reached_path_point(d) == 5
    # U-turn: (0, 0) .. (8, 0), (8, 1) .. (0, 1); trajectories (0, 0) -> (5, 1), arc length ~5.1 m
    px = np.array([0, 1, 2, 3, 4, 5, 6, 7, 8, 8, 7, 6, 5, 4, 3, 2, 1, 0], float)
    py = np.array([0] * 9 + [1] * 9, float)
    d = data(b=10, t=4, path_n=18)
    d.path_x[:], d.path_y[:] = px, py
    d.traj_x[:] = (0.0, 5 / 3, 10 / 3, 5.0)
    d.traj_y[:] = (0.0, 1 / 3, 2 / 3, 1.0)
    assert furthest_reached_path_point(d) <= 6


def test_find_path_costs_nav2_case():
    cost = nav2_costmap()
    cost[10:31, 10:31] = LETHAL
    cost[45, 40:46] = INSCRIBED
    d = data(path_n=50, cost=cost)
    d.path_x[1] = d.path_y[1] = 9999999       # off the cost map
    d.path_x[10] = d.path_y[10] = 1.5         # lethal
    d.path_x[20] = d.path_y[20] = 4.2         # next to the inflated row, free
    valid = path_points_valid(d)
    assert valid.size == 49
    assert [i for i in range(49) if not valid[i]] == [1, 10]
    d2 = data(path_n=50, cost=cost, path_pts_valid=np.zeros(10, bool))
    assert path_points_valid(d2).size == 10   # already set: kept


def test_savitzky_golay_keeps_quadratics_and_propagates_history():
    hist = np.array([-4.0, -3.0, -2.0, -1.0], np.float32)
    ramp = np.arange(30, dtype=np.float32)
    out = savitzky_golay(ramp, hist, 2)
    assert np.allclose(out[:25], ramp[:25], atol=1e-4)       # the quadratic window reproduces a line
    assert out[-1] == ramp[-1]                                 # the last point is left alone
    quad = ramp ** 2 / 10
    out = savitzky_golay(quad, (np.arange(-4, 0, dtype=np.float32) ** 2 / 10), 2)
    assert np.allclose(out[:25], quad[:25], atol=1e-3)
    short = np.arange(20, dtype=np.float32)                    # fewer than 21 points: untouched
    assert np.array_equal(savitzky_golay(short, hist, 2), short)
    noisy = 0.2 + np.random.default_rng(3).normal(0, 0.2, 30).astype(np.float32)
    out = savitzky_golay(noisy, np.full(4, 0.2, np.float32), 2)
    assert np.abs(out[1:-1] - 0.2).sum() < np.abs(noisy[1:-1] - 0.2).sum()
    o = _opt(time_steps=30, controller_frequency=30.0)        # history: shifted back, newest = the sent control
    o.history[:] = [[0.0, 0.0], [0.1, 0.3], [0.1, 0.3], [0.1, 0.3]]
    o.cvx[:] = 0.2
    o.cwz[:] = 0.3
    o.speed = (0.2, 0.3)
    o.update_control_sequence()
    assert np.allclose(o.history[:3], [[0.1, 0.3]] * 3)
    assert np.allclose(o.history[3], (o.seq_vx[0], o.seq_wz[0]), atol=0.05)


def test_normalize_yaws_between_points_via_path_angle_modes():
    """utils' normalize_yaws_between_points: bearings more than pi / 2 from the reference flip by pi."""
    d = data(b=4, t=2, length=1.0, furthest_reached=0, pose=(0.0, 0.0, math.pi / 2))
    d.path_x[4], d.path_y[4] = 1.0, 0.0                          # beside the robot: bearing 0
    d.traj_yaw[:, -1] = (math.pi, 0.0, 1.0, 2.0)
    score_path_angle(PathAngleCriticParams(cost_weight=1.0), d, mode=1)
    assert d.costs == pytest.approx([0.0, 0.0, 1.0, math.pi - 2.0], abs=1e-5)


# ------------------------------------------------------------------------- path handler (nav2_controller)

def test_path_pruner_nav2_bounds_cases():
    plan = np.column_stack([np.arange(100.0), np.zeros(100), np.zeros(100)])
    lo, hi = PathPruner(plan, 2.0, 99999.9).prune(25.0, 0.0)
    assert lo == 25 and len(plan) - lo == 75 and hi == 28      # [25, first pose beyond 2 m of path)
    plan = np.column_stack([np.arange(3.0), np.zeros(3), np.zeros(3)])
    assert PathPruner(plan, 2.0, 0.5).prune(0.9, 0.0) == (0, 3)   # search window smaller than the spacing


def test_path_pruner_never_jumps_back_across_a_loop():
    t = np.linspace(0.0, 2 * math.pi, 200)
    plan = np.column_stack([np.cos(t), np.sin(t), t])           # the goal sits at the start
    pr = PathPruner(plan, 2.0, 1.0)
    assert pr.prune(1.0, 0.0)[0] == 0
    for k in range(20, 200, 20):
        pr.prune(*plan[k, :2])
    assert pr.closest == 180


# ------------------------------------------------------------------------- parameters

@pytest.mark.parametrize("kw, key", [
    ({"temperature": 0.0}, "temperature"), ({"batch_size": 0}, "batch_size"), ({"time_steps": 1}, "time_steps"),
    ({"iteration_count": 0}, "iteration_count"), ({"vx_std": -0.1}, "vx_std"), ({"model_dt": 0.0}, "model_dt"),
    ({"gamma": -1.0}, "gamma"), ({"critics": ("CostCritic", "NoCritic")}, "NoCritic"),
    ({"vx_max": 0.1, "vx_min": 0.2}, "vx_max")])
def test_params_range_checks_name_key_and_value(kw, key):
    with pytest.raises(ConfigError, match=key):
        MPPIParams(**kw)


def test_params_from_mapping_nested_namespaces_and_errors():
    p = MPPIParams.from_mapping({"batch_size": 64, "CostCritic": {"cost_weight": 2.0, "near_goal_distance": 1.0},
                                 "diff_drive": {"plugin": "mppi::DiffDriveMotionModel"},
                                 "TrajectoryValidator": {"plugin": "mppi::DefaultOptimalTrajectoryValidator",
                                                         "collision_lookahead_time": 1.0}})
    assert p.batch_size == 64 and p.CostCritic.cost_weight == 2.0 and p.TrajectoryValidator.collision_lookahead_time == 1.0
    with pytest.raises(ConfigError, match=r"CostCritic.*cost_weight.*-1"):
        MPPIParams.from_mapping({"CostCritic": {"cost_weight": -1.0}}, source="f.yaml")
    with pytest.raises(ConfigError, match="cost_power"):
        MPPIParams.from_mapping({"GoalCritic": {"cost_power": 0}})
    with pytest.raises(ConfigError, match="unknown parameter 'weight'"):
        MPPIParams.from_mapping({"GoalCritic": {"weight": 1.0}})
    with pytest.raises(ConfigError, match="DiffDrive"):
        MPPIParams.from_mapping({"motion_model": "omni", "omni": {"plugin": "mppi::OmniMotionModel"}})
    c = make_controller("mppi", {"batch_size": 16, "xy_goal_tolerance": 0.2})
    assert CONTROLLERS["mppi"] is MPPIController and c.params.batch_size == 16


def test_nav2_bringup_file_runs_mppi_with_the_burgers_limits():
    if not BRINGUP.is_file():
        pytest.skip(f"Nav2 bringup file not found at {BRINGUP} (../shared/anchors)")
    from gpp_sim.nav.nav2_params import load_config
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        c = load_config(BRINGUP)
    msgs = [str(w.message) for w in caught]
    assert c.controller.name == "mppi" and c.sim.controller == "mppi"
    p = c.controller.params
    assert (p.batch_size, p.time_steps, p.vx_max, p.vx_min, p.wz_max, p.regenerate_noises) == (2000, 56, 0.22, -0.22,
                                                                                              1.9, True)
    assert p.CostCritic.near_goal_distance == 1.0 and p.PathAlignCritic.cost_weight == 14.0
    assert p.PathAngleCritic.max_angle_to_furthest == 1.0 and p.PathFollowCritic.offset_from_furthest == 5
    assert any("FollowPath.vx_max" in m and "clamped to 0.22" in m for m in msgs)
    assert not any("not available here" in m and "MPPI" in m for m in msgs)


# ------------------------------------------------------------------------- the controller

def _corridor():
    occ = np.zeros((40, 80), np.int8)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = 100
    cm = Costmap.from_occupancy(occ, CostmapParams(inflation_radius=0.55, cost_scaling_factor=3.0),
                                GridFrame(80, 40, 0.05))
    xs = np.linspace(0.5, 3.5, 61)
    return cm, np.column_stack([xs, np.full_like(xs, 1.0), np.zeros_like(xs)])


def _drive(c, n=12, pose=(0.5, 1.0, 0.4)):
    x, y, th = pose
    v = w = 0.0
    out = []
    for k in range(n):
        v, w = c.command((x, y, th), (v, w), 0.05 * k)
        out.append((v, w, c.candidates[0].copy(), c.candidates[1].copy()))
        x, y, th = x + v * math.cos(th) * 0.05, y + v * math.sin(th) * 0.05, th + w * 0.05
    return out


def test_seeded_runs_are_bit_identical_and_seeds_differ():
    cm, plan = _corridor()
    runs = []
    for seed in (7, 7, 8):
        c = MPPIController(MPPIParams(batch_size=200, regenerate_noises=True, seed=seed))
        assert c.candidates is None
        c.reset(plan, cm)
        runs.append(_drive(c))
    for a, b in zip(runs[0], runs[1]):
        assert a[0] == b[0] and a[1] == b[1] and np.array_equal(a[2], b[2]) and np.array_equal(a[3], b[3])
    assert any(a[0] != b[0] or a[1] != b[1] for a, b in zip(runs[0], runs[2]))


def test_candidates_and_the_tracking_it_produces():
    cm, plan = _corridor()
    c = MPPIController(MPPIParams(batch_size=300))
    c.reset(plan, cm)
    out = _drive(c, n=30)
    rollouts, chosen = out[-1][2], out[-1][3]
    assert rollouts.shape == (32, 56, 2) and chosen.shape == (56, 2)
    assert c.carrot == pytest.approx(tuple(chosen[-1]))
    assert all(abs(v) <= 0.22 + 1e-6 and abs(w) <= 1.9 + 1e-6 for v, w, _, _ in out)
    assert all(abs(out[k + 1][0] - out[k][0]) <= 3.0 * 0.05 + 1e-5 for k in range(len(out) - 1))   # ax_max
    assert out[-1][0] > 0.15                                   # under way along the corridor
    assert c.cross_track_error < 0.15 and c.failure is None


def test_optimal_trajectory_validator_cells():
    cost = nav2_costmap()
    cost[5, 12] = INSCRIBED
    frame = GridFrame(50, 50, 0.1)
    traj = np.column_stack([np.linspace(0.05, 2.0, 40), np.full(40, 0.55), np.zeros(40)])
    assert not trajectory_valid(traj, 40, cost, frame, None, False)     # crosses the INSCRIBED cell
    assert trajectory_valid(traj, 20, cost, frame, None, False)         # not within the look-ahead
    off = traj.copy()
    off[:, 1] = -1.0
    assert trajectory_valid(off, 40, cost, frame, None, False)          # off the map: skipped


def test_every_rollout_in_collision_fails_after_the_retries():
    occ = np.full((40, 80), 100, np.int8)
    cm = Costmap.from_occupancy(occ, CostmapParams(), GridFrame(80, 40, 0.05))
    c = MPPIController(MPPIParams(batch_size=50, retry_attempt_limit=1))
    c.reset(np.column_stack([np.linspace(0.5, 3.5, 61), np.full(61, 1.0), np.zeros(61)]), cm)
    assert c.command((0.5, 1.0, 0.0), (0.0, 0.0), 0.0) == (0.0, 0.0)
    assert c.failure and "fail" in c.failure


# ------------------------------------------------------------------------- closed loop

def test_mppi_drives_round_an_unmapped_box_without_contact():
    sys.path.insert(0, str(Path(__file__).parent))
    from test_perception import _room

    from gpp_sim.world.obstacles import Obstacle
    from gpp_sim.sim import SimParams, SimWorld, run
    box = Obstacle("box", (2.4, 1.5), size=(0.3, 0.3))
    w = SimWorld(_room(4.6, 3.0)).with_scene([box])
    sp = SimParams.from_mapping({"controller": "mppi", "xy_goal_tolerance": 0.25, "yaw_goal_tolerance": 0.25})
    r = run(w, (0.6, 1.5, 0.0), (4.0, 1.5, 0.0), params=sp,
            controller_params=MPPIParams(batch_size=300, regenerate_noises=True))
    assert r.status == "arrived", r.message
    assert r.collisions == 0 and r.collided_with is None
    traj = r.trajectory
    assert np.hypot(traj[-1, 1] - 4.0, traj[-1, 2] - 1.5) <= 0.25
    near = np.abs(traj[:, 1] - 2.4) < 0.15 + 0.11
    assert np.all(np.abs(traj[near, 2] - 1.5) > 0.15 + 0.07)   # passed beside the box, not through it


def test_burger_clamp_warns_for_speeds_and_for_a_std_beyond_the_clamped_range():
    from gpp_sim.nav.mppi import drive_limits_clamped
    said = []
    out = drive_limits_clamped({"vx_max": 0.5, "vx_min": -0.35, "wz_max": 3.0, "vx_std": 0.3, "wz_std": 0.4},
                               0.22, 2.84, lambda key, text: said.append((key, text)))
    assert (out["vx_max"], out["vx_min"], out["wz_max"]) == (0.22, -0.22, 2.84)
    assert out["vx_std"] == 0.3 and out["wz_std"] == 0.4                 # kept as given
    assert [k for k, _ in said] == ["vx_max", "vx_min", "wz_max", "vx_std"]
    assert "0.3" in said[-1][1] and "0.22" in said[-1][1]


def test_a_followpath_goal_that_ends_resets_the_optimizer_as_nav2s_controller_server():
    # ControllerServer::onGoalExit calls MPPIController::reset -> Optimizer::reset on every FollowPath
    # exit (failure, cancel): the control sequence, its history and the last command start from zero
    from types import SimpleNamespace

    from gpp_sim.nav import bt
    from gpp_sim.nav.checkers import ProgressChecker
    from gpp_sim.nav.navigator import ControllerServer, FollowPath, NavigatorParams

    cm, plan = _corridor()
    c = MPPIController(MPPIParams(batch_size=200, regenerate_noises=True, seed=1))
    c.reset(plan, cm)
    server = ControllerServer(c, ProgressChecker((0.5, 1.0), radius=0.5, allowance=10.0), NavigatorParams())
    nav = SimpleNamespace(controller_server=server, costmap=cm, message="", on_event=lambda *a: None)
    node = FollowPath(nav, path="{path}")
    bb = {"path": plan, "clock": 0.0, "pose": (0.5, 1.0, 0.0), "meas": (0.0, 0.0), "dist_to_goal": 3.0}
    for k in range(5):
        bb["clock"] = 0.05 * k
        assert node.tick(bb) is bt.RUNNING
    o = c.optimizer
    assert o.seq_vx.any() and o.history.any() and o.last_cmd != (0.0, 0.0)
    node.halt()                                           # cancelled by the tree
    assert not o.seq_vx.any() and not o.seq_wz.any() and not o.history.any() and o.last_cmd == (0.0, 0.0)
    for k in range(5, 10):                                # running again, then failing (no progress)
        bb["clock"] = 0.05 * k
        node.tick(bb)
    assert o.seq_vx.any()
    bb["clock"] = 20.0
    assert node.tick(bb) is bt.FAILURE
    assert not o.seq_vx.any() and o.last_cmd == (0.0, 0.0)


@pytest.mark.parametrize("clamp", [False, True])
def test_control_cost_is_gammas_term_of_the_noised_controls(clamp):
    # Optimizer::updateControlSequence: costs += gamma / std^2 * sum_t (cvx - vx) * vx (and wz),
    # whether the rollout summed it (the fused kernel) or the update does (clamp_raw_controls)
    o = _opt(batch_size=300, time_steps=30, gamma=0.015, vx_std=0.2, wz_std=0.4, regenerate_noises=True,
             clamp_raw_controls=clamp)
    rng = np.random.default_rng(5)
    o.seq_vx[:] = rng.uniform(-0.2, 0.2, 30).astype(np.float32)
    o.seq_wz[:] = rng.uniform(-1.0, 1.0, 30).astype(np.float32)
    o.speed = (float(o.seq_vx[0]), float(o.seq_wz[0]))
    o.generate_noised_trajectories((0.0, 0.0, 0.0))
    seq_vx, seq_wz = o.seq_vx.astype(np.float64), o.seq_wz.astype(np.float64)
    cvx, cwz = o.cvx.astype(np.float64), o.cwz.astype(np.float64)
    expect = (0.015 / 0.2 ** 2 * ((cvx - seq_vx) * seq_vx).sum(axis=1)
              + 0.015 / 0.4 ** 2 * ((cwz - seq_wz) * seq_wz).sum(axis=1))
    o.costs[:] = 0.0
    o.update_control_sequence()
    assert np.allclose(o.costs, expect, rtol=1e-4, atol=1e-5)
