#!/usr/bin/env python3
"""Where gpp's plan time goes: thread CPU per plan, split into its phases, in one process.

    python scripts/bench_gpp_phases.py                       # hospital and warehouse, 3 rounds
    python scripts/bench_gpp_phases.py --maps willow --rounds 5

The pairs of ``bench_vs_ros.py`` (``--pairs`` at seed 1 at the map's distance and ten long pairs at
seed 2), each plan after ``forget_costmap`` (the cost translation and the coarse graph included, as
``bench_vs_ros.py`` times them), without the clearance. Each phase's function is wrapped with a
thread-time counter: the translation (``Planner._prepare``), the coarse graph (``CoarseBound``'s
construction), the two coarse fields (``CoarseBound.lower_bounds``), the fine search (every
``bidirectional_search`` call, lifts included), the meeting routes, the descent and the orientation;
"rest" is the plan's time outside them (Python). Printed: milliseconds per plan, per phase.
"""

from __future__ import annotations

import argparse
import collections
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))

import bench_vs_ros as bvr  # noqa: E402
from gpp_sim.planner import expanders, lower_bound, make_planner, planners  # noqa: E402

PHASES = (("translation", planners.Planner, "_prepare"), ("coarse graph", lower_bound.CoarseBound, "__init__"),
          ("coarse fields", lower_bound.CoarseBound, "lower_bounds"),
          ("fine search", expanders, "bidirectional_search"), ("routes", planners, "meeting_routes"),
          ("descent", planners, "descend"), ("orientation", planners, "apply_orientation"))


def wrap_phases(spent: dict) -> None:
    """Replace each phase's function by one that adds its thread time (ns) to ``spent[phase]``."""
    for name, owner, attr in PHASES:
        fn = getattr(owner, attr)

        def timed(*args, _fn=fn, _name=name, **kwargs):
            t0 = time.thread_time_ns()
            try:
                return _fn(*args, **kwargs)
            finally:
                spent[_name] += time.thread_time_ns() - t0
        setattr(owner, attr, timed)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--maps", default="hospital,warehouse")
    ap.add_argument("--pairs", type=int, default=20)
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args(argv)
    for name in args.maps.split(","):
        if name not in bvr.MAPS:
            print(f"bench_gpp_phases: --maps: unknown map {name!r}; use {', '.join(bvr.MAPS)}", file=sys.stderr)
            return 2
    if args.pairs < 1 or args.rounds < 1:
        print("bench_gpp_phases: --pairs and --rounds must be at least 1", file=sys.stderr)
        return 2
    spent: dict = collections.defaultdict(int)
    wrap_phases(spent)
    for name in args.maps.split(","):
        rel, min_dist = bvr.MAPS[name]
        cm = bvr.planning_costmap(bvr.OccupancyMap.load(bvr.extmaps_dir() / rel), bvr.WorldParams(),
                                  bvr.CostmapParams())
        pairs = bvr.long_pairs(cm, args.pairs, 1, min_dist) + bvr.long_pairs(cm, 10, 2, bvr.LONG)
        planner = make_planner("gpp")
        for s, g in pairs:                      # numba loaded, caches warm
            planner.forget_costmap()
            planner.plan(cm, s, g, clearance=False)
        spent.clear()
        total = 0
        for _ in range(args.rounds):
            for s, g in pairs:
                planner.forget_costmap()
                t0 = time.thread_time_ns()
                planner.plan(cm, s, g, clearance=False)
                total += time.thread_time_ns() - t0
        n = args.rounds * len(pairs)
        parts = ", ".join(f"{k} {spent[k] / n / 1e6:.2f}" for k, _, _ in PHASES)
        print(f"{name}: {len(pairs)} pairs x {args.rounds} rounds, plan {total / n / 1e6:.2f} ms: {parts}, "
              f"rest {(total - sum(spent.values())) / n / 1e6:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
