"""RPP's isCollisionImminent: Nav2's testObstacleBeyondGoal case and the projection rules of
collision_checker.cpp on hand-made cost maps (exact cells reached, horizon, carrot bound,
reversing, turning in place, the current pose)."""

from __future__ import annotations

import numpy as np

from gpp_sim.map.costmap import INSCRIBED, LETHAL, Costmap, CostmapParams
from gpp_sim.map.grid import GridFrame
from gpp_sim.nav.rpp_collision import RppCollisionParams, is_collision_imminent, simulation_limits

BURGER = ((-0.105, -0.105), (-0.105, 0.105), (0.041, 0.105), (0.041, -0.105))


def grid(n=100, res=0.05, **params) -> Costmap:
    return Costmap(np.zeros((n, n), np.uint8), GridFrame(n, n, res), CostmapParams(**params))


def test_nav2_obstacle_beyond_goal():
    # fake_costmap: 10 x 10 m at 0.1 m, robot_radius 0.1, robot in the middle, lethal 2 x 2 cells 1 m ahead
    cm = grid(100, 0.1, robot_radius=0.1)
    x, y = 5.0, 5.0
    mx, my = int((x + 1.0) / 0.1), int(y / 0.1)
    cm.cost[my:my + 2, mx:mx + 2] = LETHAL
    base = dict(use_velocity_scaled_lookahead_dist=True, max_lookahead_dist=2.0, min_distance_to_obstacle=1.5)
    off = RppCollisionParams(**base, allow_obstacle_checking_beyond_goal=False)
    on = RppCollisionParams(**base, allow_obstacle_checking_beyond_goal=True)
    assert not is_collision_imminent(cm, (x, y, 0.0), 0.5, 0.0, 0.15, 0.15, off)
    assert is_collision_imminent(cm, (x, y, 0.0), 0.5, 0.0, 0.15, 0.15, on)
    assert simulation_limits(off, 0.5, 0.15, 0.15) == (3.0, 0.15)
    assert simulation_limits(on, 0.5, 0.15, 0.15) == (3.0, 1.5)


def test_projected_poses_end_at_the_time_horizon():
    # res 0.05, v 0.25: one cell per 0.2 s; horizon 0.9 s projects poses k = 1..4 (k * 0.2 < 0.9)
    p = RppCollisionParams(max_allowed_time_to_collision_up_to_carrot=0.9)
    for cell, hit in ((24, True), (25, False)):
        cm = grid()
        cm.cost[20, cell] = INSCRIBED                  # the circle's centre cell
        assert is_collision_imminent(cm, (1.025, 1.025, 0.0), 0.25, 0.0, 10.0, 10.0, p) is hit, cell


def test_projected_poses_end_at_the_carrot():
    p = RppCollisionParams(max_allowed_time_to_collision_up_to_carrot=5.0)
    for cell, hit in ((23, True), (24, False)):
        cm = grid()
        cm.cost[20, cell] = INSCRIBED
        assert is_collision_imminent(cm, (1.025, 1.025, 0.0), 0.25, 0.0, 0.16, 10.0, p) is hit, cell


def test_reversing_is_checked_behind():
    cm = grid()
    cm.cost[20, 17] = INSCRIBED                        # 0.15 m behind the robot
    assert is_collision_imminent(cm, (1.025, 1.025, 0.0), -0.2, 0.0, 1.0, 1.0)
    assert not is_collision_imminent(cm, (1.025, 1.025, 0.0), 0.2, 0.0, 1.0, 1.0)


def test_current_pose_is_checked_even_when_stopped():
    cm = grid()
    cm.cost[20, 20] = INSCRIBED
    assert is_collision_imminent(cm, (1.025, 1.025, 0.0), 0.0, 0.0, 1.0, 1.0)
    cm.cost[20, 20] = INSCRIBED - 1
    assert not is_collision_imminent(cm, (1.025, 1.025, 0.0), 0.0, 0.0, 1.0, 1.0)


def test_turn_in_place_sweeps_the_polygon_corners():
    # A lethal cell 0.14 m straight to the right of the axle: a left turn swings the Burger's rear-right
    # corner (0.148 m out, at -135 deg) through -90 deg onto it; a circle's centre cell never changes.
    cm = grid(60, 0.05, footprint=BURGER)
    x, y = 1.525, 1.525
    r, c = int((y - 0.14 - 0.0) / 0.05), int(x / 0.05)
    cm.cost[r, c] = LETHAL
    start = (x, y, 0.0)
    assert not is_collision_imminent(cm, start, 0.0, 0.0, 1.0, 1.0)          # no motion: current pose clear
    assert is_collision_imminent(cm, start, 0.0, 1.0, 1.0, 1.0,
                                 RppCollisionParams(max_allowed_time_to_collision_up_to_carrot=3.0))
    circle = grid(60, 0.05, robot_radius=0.105)
    circle.cost[r, c] = LETHAL
    assert not is_collision_imminent(circle, start, 0.0, 1.0, 1.0, 1.0,
                                     RppCollisionParams(max_allowed_time_to_collision_up_to_carrot=3.0))


def test_unknown_is_free_when_tracked_and_off_map_is_not_checked():
    cm = grid()
    cm.cost[20, 22] = 255
    assert not is_collision_imminent(cm, (1.025, 1.025, 0.0), 0.25, 0.0, 1.0, 1.0)
    untracked = grid(track_unknown_space=False)
    untracked.cost[20, 22] = 255
    assert is_collision_imminent(untracked, (1.025, 1.025, 0.0), 0.25, 0.0, 1.0, 1.0)
    assert not is_collision_imminent(cm, (-1.0, 1.0, 0.0), 0.25, 0.0, 1.0, 1.0)
