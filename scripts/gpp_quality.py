#!/usr/bin/env python3
"""gpp against the exact-potential path (gpp ``heuristic: none``) on random cluttered maps.

    python scripts/gpp_quality.py                                  # the set: seeds 100-118
    python scripts/gpp_quality.py --seeds 100-399                  # 300 maps, 1,200 pairs
    python scripts/gpp_quality.py --seeds 100-399 --variant heuristic=coarse --variant heuristic_weight=0.7
    python scripts/gpp_quality.py heuristic_weight=0.7             # one variant as bare overrides
    python scripts/gpp_quality.py --seeds 100-399 --variant default --variant search=astar,heuristic=euclidean
                                   # gpp's default (the pruned exact search) and the A* default before issue 23

Maps from gpp_sim.map.clutter, 4 reachable pairs each, map seed ``s`` drawn at the size of the
set: seeds 100..118 are 12 x 120 x 160, 4 x 300 x 400, 2 x 600 x 600, 1 x 1000 x 1000 cells;
with ``--sizes cycle`` (default) seed ``s`` takes the set's size ``(s - 100) % 19`` (seeds 100-399:
192 maps of 120 x 160, 63 of 300 x 400, 30 of 600 x 600, 15 of 1000 x 1000), with ``--sizes
small`` every seed outside the set is 120 x 160 (as the CI test's seed 323 and the earlier
out-of-set studies). The exact plan of
each pair is made once and every variant (``--variant k=v,k=v``; ``default`` is gpp's
defaults) is compared with it: every pair over the bounds (length 1.05x, integrated traversal
cost 1.02x) is printed, then per variant the pairs over, the worst ratios and the variant's
planning time over the exact one's.
"""
from __future__ import annotations

import argparse
import sys

import numpy as np

from gpp_sim.map.clutter import cluttered_map, reachable_pairs
from gpp_sim.map.costmap import Costmap, CostmapParams
from gpp_sim.map.grid import GridFrame
from gpp_sim.planner import make_planner, traversal_cost_of_path
from gpp_sim.planner.costs import traversal_cost

SET = [(120, 160)] * 12 + [(300, 400)] * 4 + [(600, 600)] * 2 + [(1000, 1000)]
LENGTH_BOUND, COST_BOUND = 1.05, 1.02


def overrides(items) -> dict:
    """``name=value`` items as planner overrides (numbers, true/false, or text)."""
    out = {}
    for item in items:
        k, sep, v = item.partition("=")
        if not sep:
            raise SystemExit(f"{item!r} is not NAME=VALUE (a planner parameter and its value)")
        try:
            out[k] = float(v)
        except ValueError:
            out[k] = {"true": True, "false": False}.get(v, v)
    return out


def map_size(seed: int, sizes: str) -> tuple[int, int]:
    """(height, width) of map seed ``seed`` (module docstring)."""
    k = seed - 100
    if 0 <= k < len(SET):
        return SET[k]
    return SET[k % len(SET)] if sizes == "cycle" else SET[0]


def seed_range(text: str) -> range:
    lo, sep, hi = text.partition("-")
    try:
        a, b = int(lo), int(hi) if sep else int(lo)
    except ValueError:
        raise SystemExit(f"gpp_quality: --seeds {text!r}: expected FIRST-LAST, e.g. 100-399") from None
    if b < a:
        raise SystemExit(f"gpp_quality: --seeds {text!r}: LAST is below FIRST")
    return range(a, b + 1)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("overrides", nargs="*", metavar="NAME=VALUE", help="one variant's overrides")
    ap.add_argument("--seeds", default="100-118", help="map seeds FIRST-LAST (default: the set, 100-118)")
    ap.add_argument("--sizes", choices=("small", "cycle"), default="cycle")
    ap.add_argument("--variant", action="append", default=[], metavar="K=V[,K=V]",
                    help="a gpp variant (repeatable; 'default' = gpp's defaults)")
    args = ap.parse_args(argv)
    specs = list(args.variant) or [",".join(args.overrides) or "default"]
    variants = {v: overrides([] if v == "default" else v.split(",")) for v in specs}
    exact = make_planner("gpp", heuristic="none")
    planners = {v: make_planner("gpp", **kw) for v, kw in variants.items()}
    worst = {v: [0.0, 0.0, 0, 0.0] for v in variants}       # length, cost, pairs over, time
    t_exact = 0.0
    npairs = 0
    for seed in seed_range(args.seeds):
        h, w = map_size(seed, args.sizes)
        rng = np.random.default_rng(seed)
        occ = cluttered_map(rng, h, w)
        cm = Costmap.from_occupancy(occ, CostmapParams(), frame=GridFrame(w, h, 0.05))
        hf = traversal_cost(cm.cost)
        for s, g in reachable_pairs(cm, np.isfinite(hf), rng, 4):
            e = exact.plan(cm, s, g)
            ce = traversal_cost_of_path(e.poses, hf, cm.frame)
            t_exact += e.planning_time_s
            npairs += 1
            for v, planner in planners.items():
                p = planner.plan(cm, s, g)
                L = p.path_length_m / e.path_length_m
                C = traversal_cost_of_path(p.poses, hf, cm.frame) / ce
                acc = worst[v]
                if L > LENGTH_BOUND or C > COST_BOUND:
                    print(f"over: {v}: map seed {seed} ({h} x {w}) {s} -> {g}: length {L:.3f}x, cost {C:.3f}x",
                          flush=True)
                    acc[2] += 1
                acc[0], acc[1] = max(acc[0], L), max(acc[1], C)
                acc[3] += p.planning_time_s
    print(f"{npairs} pairs, map seeds {args.seeds} ({args.sizes} sizes)")
    for v, (L, C, n, t) in worst.items():
        print(f"gpp {v}: pairs over {n}, worst length {L:.4f}x, worst cost {C:.4f}x; time gpp / exact {t / t_exact:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
