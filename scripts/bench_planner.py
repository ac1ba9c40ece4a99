#!/usr/bin/env python3
"""Benchmark the planners against navfn measured in the same run.

    python scripts/bench_planner.py                       # AWS hospital, 20 long pairs
    python scripts/bench_planner.py --map ../shared/extmaps/ros/nav2_warehouse/warehouse.yaml
    python scripts/bench_planner.py --startup             # first plan in fresh processes + peak RSS
    python scripts/bench_planner.py --variant gpp:heuristic=none \
        --variant gpp:heuristic=euclidean,heuristic_weight=1   # extra configurations, same run

For every pair, each planner plans ``--repeat`` times on the cached cost map
(warm: numba compiled, buffers allocated) and the median is kept. Printed per
planner: median planning time, its ratio to navfn's (median, min, max over
pairs), path length and integrated traversal cost ratios to navfn's (max and
mean), and the cells expanded. ``--startup`` times ``import gpp_sim.planner``
+ load + one plan in fresh processes, with the numba cache warm and with an
empty cache directory (cold), and reports their peak RSS.

Last figures (docs/planner.md, 2-core shared machine, 3 runs, bucket-queue kernels): navfn
33 ms; gpp (default, euclidean 0.7) 14-18 ms, 0.47-0.52 x navfn, length <= 1.0016 x and
traversal cost <= 1.0019 x navfn's; gpp euclidean 1.0: 7.5-11 ms, 0.23-0.32 x, <= 1.0065 /
1.0076; gpp heuristic none (exact potentials): 0.87-0.92 x.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from gpp_sim.resources import aws_hospital_map, extmaps_dir

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
DEFAULT_MAP = aws_hospital_map()


def long_pairs(cm, n: int, seed: int, min_dist: float, hf, *, margin: int = 0):
    """``n`` random pairs of free cell centres (cost 0, the largest region passable in ``hf``,
    ``margin`` cells off the map's edge) at least ``min_dist`` apart."""
    from scipy import ndimage
    labels, _ = ndimage.label(np.isfinite(hf))
    inner = np.zeros(cm.cost.shape, bool)
    inner[margin:cm.cost.shape[0] - margin, margin:cm.cost.shape[1] - margin] = True
    free = np.argwhere((cm.cost == 0) & (labels > 0) & inner)
    big = np.argmax(np.bincount(labels[free[:, 0], free[:, 1]]))
    free = free[labels[free[:, 0], free[:, 1]] == big]
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        a, b = free[rng.integers(len(free))], free[rng.integers(len(free))]
        pa, pb = cm.frame.cell_to_world(*a), cm.frame.cell_to_world(*b)
        if math.dist(pa, pb) >= min_dist:
            out.append((pa + (0.0,), pb + (0.0,)))
    return out


def bench(args) -> dict:
    from gpp_sim.map.costmap import Costmap, CostmapParams
    from gpp_sim.map.maps import OccupancyMap
    from gpp_sim.planner import make_planner, traversal_cost_of_path
    from gpp_sim.planner.costs import traversal_cost

    cm = Costmap.from_occupancy(OccupancyMap.load(args.map), CostmapParams())
    names = args.planners.split(",")
    if "navfn" not in names:
        names.insert(0, "navfn")
    planners = {n: make_planner(n) for n in names}
    for spec in args.variants:                      # gpp:heuristic=none,heuristic_weight=1
        label = spec
        base_name, _, opts = spec.partition(":")
        kw = {}
        for item in filter(None, opts.split(",")):
            k, _, v = item.partition("=")
            kw[k] = float(v) if v.replace(".", "", 1).isdigit() else (v == "true" if v in ("true", "false") else v)
        planners[label] = make_planner(base_name, **kw)
        names.append(label)
    hf = traversal_cost(cm.cost, planners["navfn"].params)
    pairs = long_pairs(cm, args.pairs, args.seed, args.min_distance, hf)
    for p in planners.values():                     # compile + cache the cost map
        p.plan(cm, *pairs[0])
    rows = {n: [] for n in names}
    for k, (s, g) in enumerate(pairs):
        for n, p in planners.items():
            times = []
            for _ in range(args.repeat):
                plan = p.plan(cm, s, g)
                times.append(plan.planning_time_s)
            d = plan.diagnostics
            rows[n].append({"pair": k, "time": statistics.median(times), "length": plan.path_length_m,
                            "cost": traversal_cost_of_path(plan.poses, hf, cm.frame),
                            "expanded": d.get("expanded_forward", 0) + d.get("expanded_backward", 0),
                            "size": plan.path_size})
    base = rows["navfn"]
    print(f"map {args.map}  {cm.frame.height}x{cm.frame.width}  pairs {len(pairs)} (>= {args.min_distance} m, "
          f"seed {args.seed})  repeat {args.repeat}")
    print(f"{'planner':40s} {'t_med ms':>9s} {'t/navfn med':>11s} {'min':>6s} {'max':>6s} "
          f"{'L/navfn max':>11s} {'mean':>7s} {'C/navfn max':>11s} {'mean':>7s} {'expanded med':>12s}")
    summary = {}
    for n in names:
        r = rows[n]
        t = np.array([x["time"] for x in r])
        tr = t / np.array([x["time"] for x in base])
        lr = np.array([x["length"] for x in r]) / np.array([x["length"] for x in base])
        cr = np.array([x["cost"] for x in r]) / np.array([x["cost"] for x in base])
        e = np.median([x["expanded"] for x in r])
        summary[n] = {"t_median_s": float(np.median(t)), "t_ratio_median": float(np.median(tr)),
                      "t_ratio_min": float(tr.min()), "t_ratio_max": float(tr.max()),
                      "length_ratio_max": float(lr.max()), "length_ratio_mean": float(lr.mean()),
                      "cost_ratio_max": float(cr.max()), "cost_ratio_mean": float(cr.mean()),
                      "expanded_median": float(e)}
        print(f"{n:40s} {np.median(t) * 1e3:9.2f} {np.median(tr):11.3f} {tr.min():6.3f} {tr.max():6.3f} "
              f"{lr.max():11.4f} {lr.mean():7.4f} {cr.max():11.4f} {cr.mean():7.4f} {e:12.0f}")
    return {"map": str(args.map), "pairs": len(pairs), "summary": summary, "rows": rows}


STARTUP_CODE = r"""
import resource, sys, time
t0 = time.perf_counter()
from gpp_sim.map.costmap import Costmap, CostmapParams
from gpp_sim.map.maps import OccupancyMap
from gpp_sim.planner import make_planner
cm = Costmap.from_occupancy(OccupancyMap.load(sys.argv[1]), CostmapParams())
t1 = time.perf_counter()
import numpy as np
free = np.argwhere(cm.cost == 0)
a, b = free[len(free) // 7], free[(len(free) * 5) // 7]
planner = make_planner(sys.argv[2])
try:
    plan = planner.plan(cm, cm.frame.cell_to_world(*a), cm.frame.cell_to_world(*b))
except Exception as exc:
    print("plan failed:", exc)
t2 = time.perf_counter()
print(f"{t2 - t0:.3f} {t1 - t0:.3f} {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f}")
"""


def startup(args) -> None:
    maps = [Path(args.map), extmaps_dir() / "ros" / "nav2_warehouse" / "warehouse.yaml"]

    def run(m: Path, env: dict) -> list[str]:
        out = subprocess.run([sys.executable, "-c", STARTUP_CODE, str(m), "gpp"], env=env,
                             capture_output=True, text=True, check=True)
        return out.stdout.split()[-3:]

    for m in maps:
        if not m.exists():
            continue
        run(m, dict(os.environ))                                     # make sure the cache is warm
        for label, env in (("warm cache", dict(os.environ)),
                           ("cold cache", dict(os.environ, NUMBA_CACHE_DIR=tempfile.mkdtemp(prefix="numba-")))):
            total, load, rss = run(m, env)
            print(f"{m.name:16s} {label}: import + load + first gpp plan {float(total):.2f} s "
                  f"(import + map + cost map {float(load):.2f} s), peak RSS {rss} MB")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--map", default=str(DEFAULT_MAP))
    ap.add_argument("--pairs", type=int, default=20)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--min-distance", type=float, default=35.0)
    ap.add_argument("--planners", default="navfn,gpp,astar-pf,relaxed-astar,wavefront")
    ap.add_argument("--variant", dest="variants", action="append", default=[],
                    help="extra planner with overrides, e.g. gpp:heuristic=euclidean,heuristic_weight=0.7")
    ap.add_argument("--json", help="write the figures here")
    ap.add_argument("--startup", action="store_true", help="also time first plans in fresh processes")
    args = ap.parse_args()
    if not Path(args.map).exists():
        print(f"map {args.map} not found (the external maps live in ../shared/extmaps)", file=sys.stderr)
        return 2
    result = bench(args)
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=1))
    if args.startup:
        startup(args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
