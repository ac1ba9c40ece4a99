"""The project's global-planner against ROS global_planner: its cost translation, its quirks, and the
C++ code itself (../shared/anchors/ros_planners, built with g++) on the same cells."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gpp_sim.map.costmap import Costmap, CostmapParams
from gpp_sim.errors import NoPathError
from gpp_sim.map.grid import GridFrame
from gpp_sim.map.maps import OccupancyMap
from gpp_sim.planner import anchor, make_planner
from gpp_sim.planner.global_planner import gp_cost, precise_start

from test_planner_navfn import pairs_on


def test_get_cost_is_global_planners():
    got = [float(gp_cost(v, 50, 3.0, 253, True)) for v in (0, 1, 60, 67, 68, 251, 252, 253, 254, 255)]
    # 50 + 3 v capped at 252; 252 and above lethal (253) except unknown, which costs 252
    assert got == [50, 53, 230, 251, 252, 252, 253, 253, 253, 252]
    assert float(gp_cost(255, 50, 3.0, 253, False)) == 253
    assert float(gp_cost(10, 50, 0.8, 253, True)) == pytest.approx(58.0)


def test_precise_start_seeds():
    """The four cells round the start point get 2 * neutral * {dx dy, (1-dx) dy, dx (1-dy),
    (1-dx)(1-dy)} (as ROS writes it, the weights of the far corners), offsets rounded to 0.01."""
    seeds, pots, first = precise_start(10.254, 20.75, 100, 50)
    k = 10 + 100 * 20
    assert seeds.tolist() == [k, k + 1, k + 100, k + 101]
    assert np.allclose(pots, [100 * 0.25 * 0.75, 100 * 0.75 * 0.75, 100 * 0.25 * 0.25, 100 * 0.75 * 0.25])
    assert first.tolist() == [k + 2, k - 1, k + 99, k + 102, k - 100, k - 99, k + 200, k + 201]


def cluttered_map():
    """Inflated blocks, an unknown patch, and a closed box (a goal inside it has no path)."""
    rng = np.random.default_rng(5)
    occ = np.zeros((90, 120), np.int8)
    for _ in range(30):
        r, c = rng.integers(3, 85), rng.integers(3, 115)
        occ[r:r + rng.integers(2, 8), c:c + rng.integers(2, 8)] = 100
    occ[40:55, 10:30] = -1
    occ[70:80, 95:105] = 100
    occ[72:78, 97:103] = 0
    params = CostmapParams(robot_radius=0.1, inflation_radius=0.4, cost_scaling_factor=5.0)
    return Costmap.from_occupancy(occ, params, frame=GridFrame(120, 90, 0.05, origin_x=-1.3, origin_y=0.7))


def assert_same_plans(cm, pairs, harness, folder, expect_fail=()):
    anchor.write_inputs(folder, cm, pairs)
    rows = {r.pair: r for r in anchor.run_harness(harness, folder, ["gp-dijkstra"], 1)}
    planner = make_planner("global-planner")
    for i, (s, g) in enumerate(pairs):
        cpp = rows[i]
        if i in expect_fail:
            assert not cpp.ok
            with pytest.raises(NoPathError):
                planner.plan(cm, s, g)
            continue
        plan = planner.plan(cm, s, g)
        assert cpp.ok and plan.ok
        assert plan.path_size == cpp.poses
        assert anchor.agreement_cells(plan.poses, cpp.path, cm.resolution) < 1e-3
        assert plan.path_length_m == pytest.approx(cpp.length_m, abs=6e-5)   # the harness prints 4 decimals


def test_global_planner_matches_cpp(harness, extmaps, tmp_path):
    """Same poses as the C++ GlobalPlanner::makePlan (to float rounding) on a ROS map (cell
    centres) and on a cluttered map with unknown space, off-centre poses, goals beside
    obstacles (clearEndpoint) and an unreachable goal."""
    path = extmaps / "ros" / "aws_small_house" / "map.yaml"
    if not path.exists():
        pytest.skip(f"{path} is absent")
    house = Costmap.from_occupancy(OccupancyMap.load(path), CostmapParams())
    assert_same_plans(house, pairs_on(house, 3, seed=4, min_dist=8.0), harness, tmp_path / "house")
    cm = cluttered_map()
    rng = np.random.default_rng(2)
    free = np.argwhere(cm.cost[3:-3, 3:-3] < 200) + 3
    near_wall = np.argwhere((cm.cost[3:-3, 3:-3] > 150) & (cm.cost[3:-3, 3:-3] < 252)) + 3
    pairs = []
    for k in range(5):
        a = free[rng.integers(len(free))]
        b = (near_wall if k % 2 else free)[rng.integers(len(near_wall if k % 2 else free))]
        jitter = rng.uniform(-0.45, 0.45, 4) * cm.resolution
        sa, sb = cm.frame.cell_to_world(*a), cm.frame.cell_to_world(*b)
        pairs.append(((sa[0] + jitter[0], sa[1] + jitter[1]), (sb[0] + jitter[2], sb[1] + jitter[3])))
    pairs.append((cm.frame.cell_to_world(10, 10), cm.frame.cell_to_world(75, 100)))     # inside the box
    assert_same_plans(cm, pairs, harness, tmp_path / "clutter", expect_fail={5})


def test_grid_path_walks_cell_centres():
    """``use_grid_path``: global_planner's GridPath, a walk to the lowest 8-neighbour from the goal
    to the start's cell, between cell centres."""
    cm = cluttered_map()
    s, g = cm.frame.cell_to_world(10, 10), cm.frame.cell_to_world(60, 110)
    plan = make_planner("global-planner", use_grid_path=True).plan(cm, s, g)
    cells = (plan.poses[:-1, :2] - (cm.frame.origin_x, cm.frame.origin_y)) / cm.resolution - 0.5
    assert np.allclose(cells[:-1], np.round(cells[:-1]), atol=1e-6)       # all but the goal point
    steps = np.abs(np.diff(np.round(cells[:-1]), axis=0))
    assert steps.max() == 1 and (steps.sum(axis=1) > 0).all()
    assert math.dist(plan.poses[0, :2], s) <= cm.resolution and plan.poses[-1, :2].tolist() == list(g)
    assert plan.path_length_m > math.dist(s, g)
