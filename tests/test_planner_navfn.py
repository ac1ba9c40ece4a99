"""The project's navfn against ROS navfn: its cost translation, its step limit, and the C++ code
itself (../shared/anchors/ros_planners, built with g++) on the same cells of real maps."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gpp_sim.map.costmap import Costmap, CostmapParams
from gpp_sim.map.grid import GridFrame
from gpp_sim.map.maps import OccupancyMap
from gpp_sim.planner import anchor, make_planner
from gpp_sim.planner.navfn import navfn_costs

POINT = CostmapParams(robot_radius=0.0, inflation_radius=0.0)


def corridor_map():
    """A 12-cell-wide, 300-cell-long map: descents from end to end need far more than 4 * nx steps."""
    occ = np.zeros((300, 12), np.int8)
    return Costmap.from_occupancy(occ, POINT, frame=GridFrame(12, 300, 0.1))


def test_cost_translation_is_navfns():
    c = np.array([[0, 1, 5, 100, 252, 253, 254, 255, 0]] * 3, np.uint8)
    got = navfn_costs(c, allow_unknown=True).reshape(3, 9)
    # int(50 + 0.8 v) below 253; unknown 253 when allowed; else 254; border rows / columns 254
    assert got[1].tolist() == [254, 50, 54, 130, 251, 254, 254, 253, 254]
    assert (got[0] == 254).all() and (got[2] == 254).all()
    assert navfn_costs(c, allow_unknown=False).reshape(3, 9)[1, 7] == 254


def test_step_limit_truncates_and_is_reported():
    cm = corridor_map()
    start, goal = cm.frame.cell_to_world(5, 6), cm.frame.cell_to_world(290, 6)
    plan = make_planner("navfn").plan(cm, start, goal)
    d = plan.diagnostics
    assert d["truncated"] and d["descent_status"] == "step_limit" and d["descent_steps"] == 4 * 12
    # navfn_ros keeps the truncated descent: the plan starts 48 half-cell steps short of the goal
    assert math.dist(plan.poses[0, :2], start) > 20.0
    assert math.dist(plan.poses[0, :2], goal) == pytest.approx(48 * 0.5 * 0.1, abs=0.06)
    full = make_planner("navfn", navfn_step_limit=False).plan(cm, start, goal)
    assert not full.diagnostics["truncated"] and full.diagnostics["descent_status"] == "reached"
    assert np.allclose(full.poses[0, :2], (start[0] - 0.05, start[1] - 0.05))    # start cell's corner
    assert full.path_length_m == pytest.approx(math.dist(start, goal), rel=0.01)


def test_nav2_navfn_counts_cycles_on_the_larger_side_and_fails_when_they_run_out():
    """Nav2's NavfnPlanner: max_cycles_factor x max(nx, ny) path extraction cycles (the corridor
    is 12 x 300 cells: 1,200 cycles where navfn_ros allows 48), and a descent that runs out of
    them is no path, never a plan that starts away from the robot."""
    from gpp_sim.errors import NoPathError

    cm = corridor_map()
    start, goal = cm.frame.cell_to_world(5, 6), cm.frame.cell_to_world(290, 6)
    full = make_planner("navfn", navfn_step_limit=False).plan(cm, start, goal)
    nav2 = make_planner("navfn", max_cycles_factor=4).plan(cm, start, goal)
    assert nav2.diagnostics["step_limit"] == 4 * 300 and not nav2.diagnostics["truncated"]
    assert np.array_equal(nav2.poses, full.poses)          # the same descent, all of it
    with pytest.raises(NoPathError, match="max_cycles_factor 1 x the larger map side, 300 cells"):
        make_planner("navfn", max_cycles_factor=1).plan(cm, start, goal)   # 570 half-cell steps > 300


def test_the_closed_loop_plans_with_nav2s_navfn_by_default():
    """The planner server is Nav2's: its NavfnPlanner's cycle limit (4 x the larger side) unless set."""
    from gpp_sim.errors import ConfigError
    from gpp_sim.nav.param_tree import config_from_mapping
    from gpp_sim.planner import PlannerParams

    assert config_from_mapping({"planner": "navfn"}, source="t").planner.params.max_cycles_factor == 4
    assert PlannerParams().max_cycles_factor is None                    # make_planner: navfn_ros as ROS ships it
    with pytest.raises(ConfigError, match="max_cycles_factor must be an integer >= 1"):
        PlannerParams(max_cycles_factor=0)


def pairs_on(cm, n, seed, min_dist):
    rng = np.random.default_rng(seed)
    inner = np.zeros(cm.cost.shape, bool)
    inner[2:-2, 2:-2] = True
    free = np.argwhere((cm.cost == 0) & inner)
    out = []
    while len(out) < n:
        a, b = free[rng.integers(len(free))], free[rng.integers(len(free))]
        pa, pb = cm.frame.cell_to_world(*a), cm.frame.cell_to_world(*b)
        if math.dist(pa, pb) >= min_dist:
            out.append((pa, pb))
    return out


def test_navfn_matches_cpp_navfn(harness, extmaps, tmp_path):
    """Same poses as the C++ NavfnROS::makePlan (to float rounding), same truncation."""
    path = extmaps / "ros" / "aws_small_house" / "map.yaml"
    if not path.exists():
        pytest.skip(f"{path} is absent")
    cases = [(Costmap.from_occupancy(OccupancyMap.load(path), CostmapParams()), 3),
             (corridor_map(), 1)]
    for k, (cm, n) in enumerate(cases):
        pairs = pairs_on(cm, n, seed=3, min_dist=8.0 if k == 0 else 25.0)
        folder = tmp_path / f"case{k}"
        anchor.write_inputs(folder, cm, pairs)
        rows = {r.pair: r for r in anchor.run_harness(harness, folder, ["navfn"], 1)}
        planner = make_planner("navfn")
        for i, (s, g) in enumerate(pairs):
            cpp = rows[i]
            plan = planner.plan(cm, s, g)
            assert cpp.ok and plan.ok
            assert plan.path_size == cpp.poses
            assert anchor.agreement_cells(plan.poses, cpp.path, cm.resolution) < 1e-3
            assert plan.path_length_m == pytest.approx(cpp.length_m, rel=1e-4)
            cpp_truncated = int(cpp.extra["ros_steps"]) >= 4 * cm.frame.width
            assert plan.diagnostics["truncated"] == cpp_truncated
        if k == 1:
            assert plan.diagnostics["truncated"]
