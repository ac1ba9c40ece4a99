"""Nav2's own obstacle and inflation layer cases (nav2_costmap_2d/test/integration/obstacle_tests.cpp,
inflation_tests.cpp): same inputs (10 x 10 cells of 1 m at the origin, points observed from a
sensor at (0, 0)), same expected numbers. Nav2 indexes ``getCost(x, y)``; the grids here are
``[row = y, col = x]``."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from gpp_sim.map.costmap import FREE_SPACE, INSCRIBED, LETHAL, NO_INFORMATION, CostmapParams
from gpp_sim.map.grid import GridFrame
from gpp_sim.nav.layers import GlobalCostmap, LayeredCostmapParams, LocalCostmap, ObstacleLayer, ObstacleLayerParams
from gpp_sim.world.lidar import LidarScan

#: The test helper's addObservation: ranges 100 m, minimum ranges 0.
FAR = ObstacleLayerParams(obstacle_max_range=100.0, raytrace_max_range=100.0, footprint_clearing_enabled=False)


def _points(points, origin=(0.0, 0.0)):
    """One scan whose rays hit ``points`` from ``origin`` (a point cloud seen by a 2-D scan)."""
    d = np.array([(x - origin[0], y - origin[1]) for x, y in points], float)
    return LidarScan(0.0, np.arctan2(d[:, 1], d[:, 0]), np.hypot(d[:, 0], d[:, 1]),
                     np.array([origin[0], origin[1], 0.18]), np.eye(3))


def _count(grid, value):
    return int((np.asarray(grid) == value).sum())


def _nav2_cost(distance_cells, resolution, inscribed, scaling):
    """InflationLayer::computeCost (inflation_layer.hpp) for a distance in cells."""
    if distance_cells == 0:
        return LETHAL
    if distance_cells * resolution <= inscribed:
        return INSCRIBED
    return int((INSCRIBED - 1) * math.exp(-scaling * (distance_cells * resolution - inscribed)))


def _footprint(length, width):
    """The test's setRadii(length, width): a rectangle, inscribed radius min(length, width)."""
    return ((width, length), (width, -length), (-width, -length), (-width, length))


def _local(size, radius, scaling, footprint):
    """Obstacle + inflation layers on ``size`` x ``size`` cells of 1 m from the origin (the local
    cost map's window centred at size / 2)."""
    update = LayeredCostmapParams(update_frequency=5.0, rolling_window=True, width=size, height=size, resolution=1.0,
                                  layers=("obstacle", "inflation"), obstacle_layer=FAR)
    params = CostmapParams(footprint=footprint, inflation_radius=radius, cost_scaling_factor=scaling)
    return LocalCostmap(params, update)


# ---------------------------------------------------------------- obstacle_tests.cpp


def test_raytracing_marks_a_point_and_min_ranges_drop_a_nearer_one():
    """testRaytracing: a point at the sensor gives 1 lethal cell; a point at (1, 1) with
    obstacle / raytrace min ranges 5 is neither marked nor cleared (still 1)."""
    layer = ObstacleLayer(GridFrame(10, 10, 1.0), FAR, default=FREE_SPACE)
    layer.update([_points([(0.0, 0.0)])])
    assert _count(layer.grid, LETHAL) == 1 and layer.grid[0, 0] == LETHAL
    layer.params = replace(FAR, obstacle_min_range=5.0, raytrace_min_range=5.0)
    layer.update([_points([(1.0, 1.0)])])
    assert _count(layer.grid, LETHAL) == 1


def test_max_combination_overwrites_unknown():
    """testMaxCombinationMethod: all unknown, a point at the sensor: 99 cells stay unknown."""
    static = np.full((10, 10), NO_INFORMATION, np.uint8)
    params = CostmapParams(robot_radius=0.0, inflation_radius=0.0, track_unknown_space=True)
    g = GlobalCostmap(static, GridFrame(10, 10, 1.0), params, replace(LayeredCostmapParams(), obstacle_layer=FAR))
    g.update([_points([(0.0, 0.0)])])
    assert _count(g.cost, NO_INFORMATION) == 99 and g.cost[0, 0] == LETHAL


def test_max_without_unknown_overwrite_keeps_unknown():
    """testMaxWithoutUnknownOverwriteCombinationMethod (combination_method 2): 100 stay unknown."""
    static = np.full((10, 10), NO_INFORMATION, np.uint8)
    params = CostmapParams(robot_radius=0.0, inflation_radius=0.0, track_unknown_space=True)
    layer = replace(FAR, combination_method=2)
    g = GlobalCostmap(static, GridFrame(10, 10, 1.0), params, replace(LayeredCostmapParams(), obstacle_layer=layer))
    g.update([_points([(0.0, 0.0)])])
    assert _count(g.cost, NO_INFORMATION) == 100


def test_wave_interference_clears_between_marks():
    """testWaveInterference (in Nav2's disabled block, numbers well defined): an unknown map, points
    at (3, 3), (5, 5), (7, 7): 3 lethal, 92 unknown, 5 free (the diagonal cells between them)."""
    layer = ObstacleLayer(GridFrame(10, 10, 1.0), FAR)
    layer.update([_points([(3.0, 3.0), (5.0, 5.0), (7.0, 7.0)])])
    assert (_count(layer.grid, LETHAL), _count(layer.grid, NO_INFORMATION), _count(layer.grid, FREE_SPACE)) == \
        (3, 92, 5)
    assert all(layer.grid[i, i] == FREE_SPACE for i in (0, 1, 2, 4, 6))


# ---------------------------------------------------------------- inflation_tests.cpp


def test_adjacent_to_obstacle_can_still_move():
    """testAdjacentToObstacleCanStillMove: radius 4.1, scaling 1, footprint inscribed 2.1."""
    local = _local(10, 4.1, 1.0, _footprint(2.1, 2.3))
    local.update([_points([(0.0, 0.0)])], (5.0, 5.0, 0.0))
    cost = lambda x, y: int(local.cost[y, x])
    assert cost(0, 0) == LETHAL
    assert cost(1, 0) == INSCRIBED and cost(2, 0) == INSCRIBED and cost(1, 1) == INSCRIBED
    assert cost(3, 0) < INSCRIBED and cost(2, 1) < INSCRIBED


def test_inflation_should_not_create_unknowns():
    """testInflationShouldNotCreateUnknowns: no NO_INFORMATION cell after inflating a free map."""
    local = _local(10, 4.1, 1.0, _footprint(2.1, 2.3))
    local.update([_points([(0.0, 0.0)])], (5.0, 5.0, 0.0))
    assert _count(local.cost, NO_INFORMATION) == 0


def test_cost_function_correctness():
    """testCostFunctionCorrectness: 100 x 100, point (50, 50), inscribed 5, radius 10.5, scaling 1:
    cells 0..5 away along each axis are >= INSCRIBED, cells 6..11 away cost computeCost(i)."""
    local = _local(100, 10.5, 1.0, _footprint(5.0, 6.25))
    local.update([_points([(50.0, 50.0)])], (50.0, 50.0, 0.0))
    cost = lambda x, y: int(local.cost[y, x])
    for i in range(0, 6):
        assert min(cost(50 + i, 50), cost(50 - i, 50), cost(50, 50 + i), cost(50, 50 - i)) >= INSCRIBED
    for i in range(6, 12):
        assert cost(50 + i, 50) == _nav2_cost(i, 1.0, 5.0, 1.0)
    assert [cost(50 + i, 50) for i in range(6, 12)] == [92, 34, 12, 4, 1, 0]


def test_inflation_order_correctness():
    """testInflationOrderCorrectness: two diagonal points (4, 4) and (5, 5), radius 4.1; every cell
    within the radius of each costs at least computeCost(distance), and is inflated within radius - 0.5."""
    local = _local(10, 4.1, 1.0, _footprint(2.1, 2.3))
    local.update([_points([(4.0, 4.0), (5.0, 5.0)])], (5.0, 5.0, 0.0))
    for mx, my in ((4, 4), (5, 5)):
        for dy in range(-5, 6):
            for dx in range(-5, 6):
                x, y = mx + dx, my + dy
                if not (0 <= x < 10 and 0 <= y < 10):
                    continue
                dist = math.hypot(dx, dy)
                if dist <= 4.1:
                    assert local.cost[y, x] >= _nav2_cost(dist, 1.0, 2.1, 1.0)
                    if dist < 4.1 - 0.5:
                        assert local.cost[y, x] > FREE_SPACE


def test_inflation3_counts_round_one_point():
    """testInflation3: radius 3, scaling 1, inscribed 1; nothing before, then a point at (5, 5):
    29 non-free cells, 1 lethal, 4 inscribed; updating again changes nothing."""
    local = _local(10, 3.0, 1.0, _footprint(1.0, 1.75))
    assert _count(local.cost, LETHAL) == 0 and _count(local.cost, INSCRIBED) == 0
    for _ in range(2):
        local.update([_points([(5.0, 5.0)])], (5.0, 5.0, 0.0))
        assert (100 - _count(local.cost, FREE_SPACE), _count(local.cost, LETHAL), _count(local.cost, INSCRIBED)) == \
            (29, 1, 4)


@pytest.mark.xfail(strict=True, reason="Nav2 inflates every cell within ceil(inflation_radius / resolution) cells "
                                       "(cellDistance rounds up), with computeCost(d) beyond the radius; this project "
                                       "cuts at the radius itself (DESIGN.md section 4), so 32 cells stay unknown here")
def test_inflation_in_unknown_leaves_only_the_corners_unknown():
    """testInflationInUnknown: 9 x 9 unknown, inflate_unknown, radius 4.1, scaling 1, a point at (4, 4)
    marked without clearing: only the 4 corners stay unknown."""
    static = np.full((9, 9), NO_INFORMATION, np.uint8)
    params = CostmapParams(footprint=_footprint(2.1, 2.3), inflation_radius=4.1, cost_scaling_factor=1.0,
                           inflate_unknown=True, track_unknown_space=True)
    layer = replace(FAR, clearing=False)
    g = GlobalCostmap(static, GridFrame(9, 9, 1.0), params, replace(LayeredCostmapParams(), obstacle_layer=layer))
    g.update([_points([(4.0, 4.0)])])
    assert _count(g.cost, NO_INFORMATION) == 4
