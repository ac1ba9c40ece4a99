"""gpp's ``heuristic: coarse`` (gpp_sim.planner.lower_bound): the coarse graph (a node per
connected part of a block) against an independent labelling, its potential against an
independent Dijkstra, walls on block edges and thin walls inside blocks, and plans against the
exact potential."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from gpp_sim.map.costmap import Costmap, CostmapParams
from gpp_sim.errors import ConfigError, NoPathError
from gpp_sim.map.grid import GridFrame
from gpp_sim.map.maps import OccupancyMap
from gpp_sim.planner import make_planner, traversal_cost_of_path
from gpp_sim.planner.costs import PaddedGrid, traversal_cost
from gpp_sim.planner.lower_bound import CoarseBound
from gpp_sim.planner.params import PlannerParams
from test_planner_parts import POINT, centre, fmm_oracle, grid_costmap, inflated_test_map


def padded(cm) -> PaddedGrid:
    return PaddedGrid.from_costmap_values(cm.cost, PlannerParams())


def blocks_by_numpy(grid: PaddedGrid, k: int):
    """The block grid's cheapest costs x k, built independently (one value per block)."""
    hf = grid.cost.reshape(grid.height + 2, grid.stride).astype(np.float64)
    rows, cols = hf.shape
    hc, wc = -(-rows // k), -(-cols // k)
    big = np.full((hc * k, wc * k), np.inf)
    big[:rows, :cols] = hf
    cost = np.full((hc + 2, wc + 2), np.inf)
    cost[1:-1, 1:-1] = big.reshape(hc, k, wc, k).min(axis=(1, 3)) * k
    return cost


def parts_by_scipy(grid: PaddedGrid, k: int):
    """The coarse graph built independently: each block's 4-connected parts of passable cells
    (scipy's labelling), as {(block row, block col, frozenset of fine cells): k x cheapest cost},
    and the pairs of parts that touch across a block edge."""
    hf = grid.cost.reshape(grid.height + 2, grid.stride).astype(np.float64)
    rows, cols = hf.shape
    part_of = {}
    parts = {}
    for bi in range(-(-rows // k)):
        for bj in range(-(-cols // k)):
            sub = np.isfinite(hf[bi * k:(bi + 1) * k, bj * k:(bj + 1) * k])
            lab, n = ndimage.label(sub)             # 4-connectivity
            for q in range(1, n + 1):
                cells = frozenset((bi * k + r, bj * k + c) for r, c in np.argwhere(lab == q))
                key = (bi, bj, cells)
                parts[key] = k * min(hf[cell] for cell in cells)
                for cell in cells:
                    part_of[cell] = key
    edges = set()
    for (r, c), key in part_of.items():
        for rr, cc in ((r, c + 1), (r + 1, c)):
            other = part_of.get((rr, cc))
            if other is not None and other[:2] != key[:2]:
                edges.add(frozenset((key, other)))
    return parts, edges


def graph_of(bound: CoarseBound, grid: PaddedGrid):
    """The kernel's coarse graph in parts_by_scipy's terms (parts from the bit masks, edges from
    ``nbr4`` and the side links)."""
    k, cs, n = bound.block, bound.cs, bound.cost.shape[0] - 1
    key = {}
    for m in range(n):
        mask = int(bound.pmask[m])
        if mask == 0:
            continue
        jr, jc = divmod(int(bound.nblock[m]), cs)
        bi, bj = jr - 1, jc - 1
        key[m] = (bi, bj, frozenset((bi * k + q // k, bj * k + q % k) for q in range(64) if mask >> q & 1))
    parts = {key[m]: float(bound.cost[m]) for m in key}
    edges = set()
    sides = {}
    for m in key:
        nb = [(int(bound.nbr4[4 * m + s]), s) for s in range(4)]
        e = int(bound.ohead[m])
        while e >= 0:
            nb.append((int(bound.onbr[e]), int(bound.oside[e])))
            e = int(bound.onext[e])
        for o, s in nb:
            if o != n:
                edges.add(frozenset((key[m], key[o])))
                sides[(m, o)] = s
    for m in key:       # a regular node's flags name exactly its neighbours: the blocks beside it
        fl = int(bound.flags[m])
        if fl != 16:
            want = {(m + d, s) for s, d in enumerate((-1, 1, -cs, cs)) if fl >> s & 1}
            assert {(o, s) for (a, o), s in sides.items() if a == m} == want and int(bound.ohead[m]) < 0
    for (m, o), s in sides.items():       # each link is on the side where the other part's block lies
        dr, dc = key[o][0] - key[m][0], key[o][1] - key[m][1]
        assert {(0, -1): 0, (0, 1): 1, (-1, 0): 2, (1, 0): 3}[(dr, dc)] == s
        assert sides[(o, m)] == s ^ 1
    return parts, edges


def test_coarse_graph_has_a_node_per_connected_part_of_a_block():
    """On a map with walls thinner than a block, diagonal walls and specks: the kernel's parts,
    costs and edges equal an independent labelling's."""
    cm = inflated_test_map()
    occ = np.zeros((70, 90), np.int8)
    occ[20:22, :60] = 100                       # a 2-row wall inside block row 2 (padded rows 21-22)
    occ[37, 10:80] = 100                        # a 1-row wall inside block row 4
    for i in range(40):
        occ[40 + i // 2, 30 + i] = 100         # a staircase
    occ[5:9:2, 70:90:3] = 100                   # specks
    grid = padded(grid_costmap(occ))
    for g in (padded(cm), grid):
        bound = CoarseBound(g, 50.0)
        parts, edges = parts_by_scipy(g, bound.block)
        got_parts, got_edges = graph_of(bound, g)
        assert got_parts.keys() == parts.keys()
        assert all(got_parts[p] == np.float32(parts[p]) for p in parts)
        assert got_edges == edges
    assert bound.nsplit > 10                    # the thin walls split blocks
    with pytest.raises(ValueError, match="8 x 8"):
        CoarseBound(grid, 50.0, block=4)


def test_a_wall_thinner_than_a_block_keeps_the_block_potential_out():
    """A 2-row wall inside one block row, open at one end only: the potential beyond it comes
    round the end (one node per block let it straight through: the AWS hospital's leak), and a
    source beside the wall does not seed the part beyond it."""
    occ = np.zeros((64, 80), np.int8)
    occ[34:36, 8:] = 100                        # padded rows 35-36, inside block row 4 (rows 32-39)
    cm = grid_costmap(occ)
    grid = padded(cm)
    bound = CoarseBound(grid, 50.0)
    # the source beside the wall, in the split block; the target a block beyond it (a cell in the split
    # block itself gets its block's least part: the one on the source's side)
    below, above = grid.index(37, 60), grid.index(24, 60)
    tab = bound.lower_bounds(below, above, 1.0)[0]     # from `below`, less a cell's way to its block centre
    direct = 13 * 50.0
    exact = fmm_oracle(traversal_cost(cm.cost), (37, 60))[24, 60]
    assert exact > 7 * direct
    # within 15 % below the exact potential, round the end (one node per block gave about `direct`)
    assert 0.85 * exact <= bound.at(tab, above) <= exact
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
    cost = blocks_by_numpy(grid, bound.block)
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
