#!/usr/bin/env python3
"""gpp's fine search against gpp at another revision: thread time per settled cell, in one process.

    python scripts/bench_gpp_kernel.py --baseline 9ab93e1                 # both maps, both sets
    python scripts/bench_gpp_kernel.py --baseline 9ab93e1 --variant try=/tmp/pkg/gpp_sim --reps 8

The pairs of ``bench_vs_ros.py`` (AWS hospital and Nav2 warehouse, sets ``script`` and ``long``).
Per pair, this checkout's gpp, gpp at ``--baseline`` (its ``gpp_sim`` exported with git archive) and
each ``--variant`` (a ``gpp_sim`` package folder, copied under another name) plan in turn, call
by call, ``--reps`` times each (the first planner rotating), each call after ``forget_costmap`` (the
cost translation and the coarse graph included, as ``bench_vs_ros.py`` times them). Recorded per
call: the thread CPU time of ``bidirectional_search`` (the fine search: every kernel call of the
plan, lifts included) and of the whole plan (without its clearance). Printed per set: today's (and
each variant's) / the baseline's median time per pair as median (range), both for the fine search
and the plan, the fine search's nanoseconds per settled cell, and whether every plan (poses and
diagnostics) is the baseline's.
"""

from __future__ import annotations

import argparse
import importlib
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "scripts"))

import bench_vs_ros as bvr  # noqa: E402


def timed_kernel(expanders) -> list[int]:
    """Wrap ``expanders.bidirectional_search`` to add its thread time (ns) to the returned cell."""
    kernel = expanders.bidirectional_search
    spent = [0]

    def timed(*args):
        t0 = time.thread_time_ns()
        out = kernel(*args)
        spent[0] += time.thread_time_ns() - t0
        return out

    expanders.bidirectional_search = timed
    return spent


def variant(name: str, folder: str):
    """gpp of the ``gpp_sim`` package in ``folder``, imported as ``gpp_sim_<name>``."""
    src = Path(folder)
    if not (src / "planner" / "expanders.py").is_file():
        raise SystemExit(f"bench_gpp_kernel: --variant {name}={folder}: not a gpp_sim package folder "
                         f"(no planner/expanders.py in it)")
    tmp = Path(tempfile.mkdtemp(prefix="bench_gpp_kernel_"))
    shutil.copytree(src, tmp / f"gpp_sim_{name}", ignore=shutil.ignore_patterns("__pycache__"))
    sys.path.insert(0, str(tmp))
    return importlib.import_module(f"gpp_sim_{name}.planner")


def same(a, b) -> bool:
    return a.poses.shape == b.poses.shape and bool((a.poses == b.poses).all()) and a.diagnostics == b.diagnostics


def run_set(cm, pairs, planners: dict, reps: int) -> dict:
    """Per planner other than "base": kernel and plan ratios per pair, ns per cell, identical plans."""
    names = list(planners)
    for p, _ in planners.values():
        p.plan(cm, *pairs[0], clearance=False)
    out = {n: {"kernel": [], "plan": [], "ns": [], "same": True} for n in names}
    for s, g in pairs:
        kt = {n: [] for n in names}
        pt = {n: [] for n in names}
        plans = {}
        for rep in range(reps):
            for n in names[rep % len(names):] + names[:rep % len(names)]:
                p, spent = planners[n]
                p.forget_costmap()
                spent[0] = 0
                t0 = time.thread_time_ns()
                plans[n] = p.plan(cm, s, g, clearance=False)
                pt[n].append(time.thread_time_ns() - t0)
                kt[n].append(spent[0])
        for n in names:
            k = statistics.median(kt[n])
            out[n]["ns"].append(k / max(bvr.settled(plans[n]), 1))
            out[n]["kernel"].append(k / statistics.median(kt["base"]))
            out[n]["plan"].append(statistics.median(pt[n]) / statistics.median(pt["base"]))
            out[n]["same"] &= same(plans[n], plans["base"])
    return out


def spread(v) -> str:
    return f"{statistics.median(v):.3f} ({min(v):.3f}-{max(v):.3f})"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", metavar="REV", required=True, help="git revision whose gpp is the reference")
    ap.add_argument("--variant", action="append", default=[], metavar="NAME=FOLDER",
                    help="also time the gpp of this gpp_sim package folder")
    ap.add_argument("--maps", default="hospital,warehouse")
    ap.add_argument("--sets", default="script,long")
    ap.add_argument("--reps", type=int, default=6, help="calls per planner and pair (default 6)")
    args = ap.parse_args(argv)
    if args.reps < 1:
        print(f"bench_gpp_kernel: --reps {args.reps}: must be at least 1", file=sys.stderr)
        return 2
    for option, names, known in (("--maps", args.maps, bvr.MAPS), ("--sets", args.sets, bvr.SETS)):
        for name in names.split(","):
            if name not in known:
                print(f"bench_gpp_kernel: {option}: unknown {option[2:-1]} {name!r}; use {', '.join(known)}",
                      file=sys.stderr)
                return 2
    for item in args.variant:
        name, sep, folder = item.partition("=")
        if not sep or not name.isidentifier():
            print(f"bench_gpp_kernel: --variant {item!r}: give NAME=FOLDER (NAME a Python identifier)",
                  file=sys.stderr)
            return 2
    from gpp_sim.map.costmap import CostmapParams
    from gpp_sim.map.maps import OccupancyMap
    from gpp_sim.planner import expanders, make_planner
    from gpp_sim.resources import extmaps_dir
    from gpp_sim.world.scene import WorldParams, planning_costmap

    planners = {"base": (bvr.baseline_planner(args.baseline),
                         timed_kernel(importlib.import_module("gpp_sim_base.planner.expanders")))}
    planners["today"] = (make_planner("gpp"), timed_kernel(expanders))
    for item in args.variant:
        name, _, folder = item.partition("=")
        pkg = variant(name, folder)
        planners[name] = (pkg.make_planner("gpp"), timed_kernel(importlib.import_module(pkg.__name__ + ".expanders")))
    for name in args.maps.split(","):
        rel, min_dist = bvr.MAPS[name]
        cm = planning_costmap(OccupancyMap.load(extmaps_dir() / rel), WorldParams(), CostmapParams())
        for set_name in args.sets.split(","):
            if set_name == "script":
                pairs = bvr.long_pairs(cm, 10, 1, min_dist)
            else:
                pairs = bvr.long_pairs(cm, 10, 2, bvr.LONG)
            res = run_set(cm, pairs, planners, args.reps)
            print(f"{name} {set_name}: gpp at {args.baseline} {statistics.median(res['base']['ns']):.1f} ns per settled "
                  f"cell (median over {len(pairs)} pairs)")
            for n in list(planners)[1:]:
                r = res[n]
                print(f"  {n} / {args.baseline}: fine search {spread(r['kernel'])}, plan {spread(r['plan'])}; "
                      f"{statistics.median(r['ns']):.1f} ns per cell; plans identical: {'yes' if r['same'] else 'no'}",
                      flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
