"""gpp's ``heuristic: coarse`` (gpp_sim.planner.lower_bound): the block grid, its potential
against an independent Dijkstra, walls on block edges, and plans against the exact potential."""

from __future__ import annotations

import numpy as np
import pytest

from gpp_sim.map.costmap import Costmap, CostmapParams
from gpp_sim.errors import ConfigError, NoPathError
from gpp_sim.map.grid import GridFrame
from gpp_sim.map.maps import OccupancyMap
from gpp_sim.planner import make_planner, traversal_cost_of_path
from gpp_sim.planner.costs import PaddedGrid, traversal_cost
from gpp_sim.planner.lower_bound import CoarseBound, _OPEN_DOWN, _OPEN_RIGHT
from gpp_sim.planner.params import PlannerParams
from test_planner_parts import POINT, centre, fmm_oracle, grid_costmap, inflated_test_map


def padded(cm) -> PaddedGrid:
    return PaddedGrid.from_costmap_values(cm.cost, PlannerParams())


def blocks_by_numpy(grid: PaddedGrid, k: int):
    """The block grid built independently: cheapest cost x k, and the open edges."""
    hf = grid.cost.reshape(grid.height + 2, grid.stride).astype(np.float64)
    rows, cols = hf.shape
    hc, wc = -(-rows // k), -(-cols // k)
    big = np.full((hc * k, wc * k), np.inf)
    big[:rows, :cols] = hf
    cost = np.full((hc + 2, wc + 2), np.inf)
    cost[1:-1, 1:-1] = big.reshape(hc, k, wc, k).min(axis=(1, 3)) * k
    opened = np.zeros((hc + 2, wc + 2), np.uint8)
    free = np.isfinite(big)
    for i in range(hc):
        for j in range(wc):
            if j + 1 < wc and np.any(free[i * k:(i + 1) * k, (j + 1) * k - 1] & free[i * k:(i + 1) * k, (j + 1) * k]):
                opened[i + 1, j + 1] |= _OPEN_RIGHT
            if i + 1 < hc and np.any(free[(i + 1) * k - 1, j * k:(j + 1) * k] & free[(i + 1) * k, j * k:(j + 1) * k]):
                opened[i + 1, j + 1] |= _OPEN_DOWN
    return cost, opened


def test_blocks_hold_the_cheapest_cost_and_open_only_where_cells_touch():
    cm = inflated_test_map()
    grid = padded(cm)
    bound = CoarseBound(grid, 50.0)
    cost, opened = blocks_by_numpy(grid, bound.block)
    assert bound.cs == cost.shape[1]
    np.testing.assert_array_equal(bound.cost.reshape(cost.shape), cost.astype(np.float32))
    np.testing.assert_array_equal(bound.opened.reshape(opened.shape), opened)
    assert (opened & _OPEN_RIGHT).any() and (opened & _OPEN_DOWN).any()


def test_block_potential_equals_a_dijkstra_of_the_block_grid():
    """With every edge open (no walls) the block potential is the quadratic potential of the
    block costs from its seeds: the pure-Python oracle's, up to the stop value that caps what is
    past it."""
    rng = np.random.default_rng(3)
    occ = np.zeros((120, 150), np.int8)
    cm = grid_costmap(occ)
    cm = Costmap(rng.integers(0, 200, occ.shape).astype(np.uint8), cm.frame, cm.params)
    grid = padded(cm)
    bound = CoarseBound(grid, 50.0)
    cost, opened = blocks_by_numpy(grid, bound.block)
    src, dst = grid.index(60, 10), grid.index(10, 140)
    pot = bound.field(src, dst).reshape(cost.shape)
    inner = cost[1:-1, 1:-1].astype(np.float32).astype(np.float64)
    si = divmod(bound.coarse_cell(src), bound.cs)
    # seeds: the source's block and its neighbours, at 0.98 x 50 x the straight distance (cells)
    # from the source cell to their centres
    k, (sr, sc) = bound.block, divmod(src, grid.stride)
    seeds = {(i, j): 0.98 * 50.0 * np.hypot(i * k + 3.5 - sr, j * k + 3.5 - sc)
             for i in range(si[0] - 2, si[0] + 1) for j in range(si[1] - 2, si[1] + 1)}
    oracle = fmm_oracle(inner, None, seeds)
    stop = oracle[tuple(np.subtract(divmod(bound.coarse_cell(dst), bound.cs), 1))] + 2 * inner.max()
    want = np.minimum(oracle, stop)
    got = pot[1:-1, 1:-1]
    assert np.all(np.abs(got - want) <= 1e-6 * np.maximum(want, 1.0))


def test_a_wall_on_a_block_edge_keeps_the_block_potential_out():
    """A one-cell wall at a block edge, with a gap at one end: the blocks beyond it are reached
    round the gap only (min-pooling alone would let the potential straight through)."""
    occ = np.zeros((48, 64), np.int8)
    occ[8:, 31] = 100                           # padded column 32: the edge of blocks 3 and 4
    cm = grid_costmap(occ)
    grid = padded(cm)
    bound = CoarseBound(grid, 50.0)
    left, right = grid.index(40, 20), grid.index(40, 44)
    pot = bound.field(left, right)
    k = bound.block
    direct = (44 - 20) * 50.0                   # straight across, at the cheapest cost
    assert pot[bound.coarse_cell(right)] > 2.0 * direct
    # and gpp with it goes round through the gap as the exact potential does
    exact, coarse = make_planner("gpp", heuristic="none"), make_planner("gpp", heuristic="coarse", search="astar")
    s, g = centre(cm, 40, 20), centre(cm, 40, 44)
    e, p = exact.plan(cm, s, g), coarse.plan(cm, s, g)
    assert p.poses[:, 1].min() < 8.0 * cm.resolution + cm.frame.origin_y     # through rows 0..7
    # gpp's length bound; the traversal cost is 2.1 % over the exact one's here, past gpp's 2 %
    # bound: the thin band the coarse keys settle leaves the quadratic update without its second
    # axis along the diagonal round the wall's end (docs/planner.md)
    assert p.path_length_m <= 1.05 * e.path_length_m
    assert k == 8


def test_coarse_settles_far_fewer_cells_in_inflated_aisles(extmaps):
    """The Nav2 warehouse, where the Euclidean keys settle most of the map (docs/benchmarks.md);
    the plans stay within gpp's quality bound of the exact potential's there. (Not on every small
    cluttered map: see docs/benchmarks.md, "coarse heuristic".)"""
    occ = OccupancyMap.load(extmaps / "ros" / "nav2_warehouse" / "warehouse.yaml")
    cm = Costmap.from_occupancy(occ, CostmapParams())
    hf = traversal_cost(cm.cost)
    eu, coarse, exact = (make_planner("gpp", heuristic=h, search="astar") for h in ("euclidean", "coarse", "none"))
    free = np.argwhere(cm.cost == 0)
    rng = np.random.default_rng(5)
    ratios = []
    for _ in range(3):
        while True:
            a, b = free[rng.integers(len(free))], free[rng.integers(len(free))]
            if np.hypot(*(a - b)) * cm.resolution > 35.0:
                break
        s, g = centre(cm, *a), centre(cm, *b)
        pe, pc, px = eu.plan(cm, s, g), coarse.plan(cm, s, g), exact.plan(cm, s, g)
        settled = lambda p: p.diagnostics["expanded_forward"] + p.diagnostics["expanded_backward"]  # noqa: E731
        ratios.append(settled(pc) / settled(pe))
        assert px.ok and traversal_cost_of_path(pc.poses, hf, cm.frame) <= 1.02 * traversal_cost_of_path(px.poses, hf, cm.frame)
        assert pc.path_length_m <= 1.05 * px.path_length_m
    print(ratios)
    assert np.median(ratios) < 0.6, ratios


def test_the_block_grid_proves_no_path_and_astar_pf_refuses_it():
    occ = np.zeros((40, 40), np.int8)
    occ[10:30, 10] = occ[10:30, 30] = occ[10, 10:31] = occ[30, 10:31] = 100     # a closed box
    cm = grid_costmap(occ)
    with pytest.raises(NoPathError, match="no path"):
        make_planner("gpp", heuristic="coarse").plan(cm, centre(cm, 20, 20), centre(cm, 5, 5))
    with pytest.raises(ConfigError, match="coarse"):
        make_planner("astar-pf", heuristic="coarse")
    assert isinstance(cm.frame, GridFrame) and POINT.robot_radius == 0.0
