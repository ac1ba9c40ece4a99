#!/usr/bin/env python3
"""gpp against the exact-potential path (gpp ``heuristic: none``) on the random cluttered-map set.

    python scripts/gpp_quality.py                        # default gpp
    python scripts/gpp_quality.py heuristic_weight=0.7   # planner overrides

19 maps from gpp_sim.map.clutter (12 x 120 x 160, 4 x 300 x 400, 2 x 600 x 600, 1 x 1000 x 1000; seeds
100..118), 4 reachable pairs each. Prints every pair over the issue-12 bounds (length 1.05x,
traversal cost 1.02x) and the worst ratios, and gpp's total planning time over the exact one's.
"""
from __future__ import annotations

import sys

import numpy as np

from gpp_sim.map.clutter import cluttered_map, reachable_pairs
from gpp_sim.map.costmap import Costmap, CostmapParams
from gpp_sim.map.grid import GridFrame
from gpp_sim.planner import make_planner, traversal_cost_of_path
from gpp_sim.planner.costs import traversal_cost


def overrides(args):
    """``name=value`` arguments as planner overrides (numbers, true/false, or text)."""
    out = {}
    for item in args:
        k, _, v = item.partition("=")
        try:
            out[k] = float(v)
        except ValueError:
            out[k] = {"true": True, "false": False}.get(v, v)
    return out


kw = overrides(sys.argv[1:])
sizes = [(120, 160)] * 12 + [(300, 400)] * 4 + [(600, 600)] * 2 + [(1000, 1000)]
exact = make_planner("gpp", heuristic="none")
gpp = make_planner("gpp", **kw)
worstL = worstC = 0
t_g = t_e = 0
for k, (h, w) in enumerate(sizes):
    rng = np.random.default_rng(100 + k)
    occ = cluttered_map(rng, h, w)
    cm = Costmap.from_occupancy(occ, CostmapParams(), frame=GridFrame(w, h, 0.05))
    hf = traversal_cost(cm.cost)
    for s, g in reachable_pairs(cm, np.isfinite(hf), rng, 4):
        e = exact.plan(cm, s, g)
        p = gpp.plan(cm, s, g)
        t_e += e.planning_time_s
        t_g += p.planning_time_s
        L = p.path_length_m / e.path_length_m
        C = traversal_cost_of_path(p.poses, hf, cm.frame) / traversal_cost_of_path(e.poses, hf, cm.frame)
        if L > 1.05 or C > 1.02:
            print(f"over: map seed {100 + k} ({h} x {w}) {s} -> {g}: length {L:.3f}x, cost {C:.3f}x")
        worstL = max(worstL, L)
        worstC = max(worstC, C)
print(f"gpp {kw}: worst length {worstL:.4f}x, worst cost {worstC:.4f}x; time gpp / exact {t_g / t_e:.3f}")
