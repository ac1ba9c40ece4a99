"""gpp's quality bound on random cluttered maps (gpp_sim.map.clutter): no gpp path costs more than
1.02x, nor is more than 1.05x longer than, the path over the exact potential (``heuristic: none``).
A CI-sized subset of the set scripts/gpp_quality.py measures (120 x 160 and 300 x 400 cells), and two
a map outside it."""

from __future__ import annotations

import numpy as np
import pytest

from gpp_sim.map.clutter import cluttered_map, reachable_pairs
from gpp_sim.map.costmap import Costmap, CostmapParams
from gpp_sim.map.grid import GridFrame
from gpp_sim.planner import make_planner, traversal_cost_of_path
from gpp_sim.planner.costs import traversal_cost

#: 8 maps of the script's set (seed 104 was over: the descent, docs/planner.md) and one of
#: 300 x 400, plus one from outside it where gpp met on the wrong one of two routes whose
#: potential sums are 0.2 % apart (seed 323: 1.081 x the cost, 1.31 x the length) until the plan
#: compared the paths through both (``meeting_routes``)
CASES = [(100 + k, 120, 160) for k in range(8)] + [(112, 300, 400), (323, 120, 160)]


def case_map(seed, h, w):
    rng = np.random.default_rng(seed)
    occ = cluttered_map(rng, h, w)
    cm = Costmap.from_occupancy(occ, CostmapParams(), frame=GridFrame(w, h, 0.05))
    hf = traversal_cost(cm.cost)
    return cm, hf, reachable_pairs(cm, np.isfinite(hf), rng, 4)


def test_cluttered_maps_have_walls_and_reachable_pairs():
    cm, hf, pairs = case_map(100, 120, 160)
    assert (cm.cost == 254).mean() > 0.05 and len(pairs) == 4
    exact = make_planner("gpp", heuristic="none")
    for s, g in pairs:
        assert exact.plan(cm, s, g).ok


@pytest.mark.parametrize("seed, h, w", CASES)
def test_gpp_within_bounds_of_exact_potential_path(seed, h, w):
    cm, hf, pairs = case_map(seed, h, w)
    exact, gpp = make_planner("gpp", heuristic="none"), make_planner("gpp")
    for s, g in pairs:
        e, p = exact.plan(cm, s, g), gpp.plan(cm, s, g)
        assert p.path_length_m <= 1.05 * e.path_length_m, (s, g)
        assert traversal_cost_of_path(p.poses, hf, cm.frame) <= 1.02 * traversal_cost_of_path(e.poses, hf, cm.frame), (s, g)
