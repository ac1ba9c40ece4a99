#!/usr/bin/env python3
"""gpp's pruned search in the closed loop: bound lifts (reruns before issue 23's lifts) per plan.

    python scripts/bench_plan_lifts.py [--pairs 3] [--baseline b00c160]

The AWS hospital routes of bench_loop_cost.py (random pairs >= 10 m, seed 7, 2 people crossing
each route who wait 0.4 m short of the robot) run closed loop with perception (1 Hz replans),
with this checkout and, with ``--baseline``, with that commit (a git worktree in a temporary
folder), each in a fresh process. Every gpp plan's ``bound_retries`` and thread CPU time are
recorded; printed per route and in total: plans, kernel calls (plans + lifts), plans that lifted,
cells settled, the plans' CPU time; per route also a digest of every plan's poses in order
(``plans_sha1``), and with ``--baseline`` whether each route's plans are those of that commit.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CHILD = r"""
import hashlib, json, sys, time
import numpy as np
import gpp_sim.planner as pl
rec = []
digest = [hashlib.sha1()]
make = pl.make_planner
def recorded(*a, **k):
    p = make(*a, **k)
    plan = p.plan
    def wrapped(*aa, **kk):
        c0 = time.thread_time()
        out = plan(*aa, **kk)
        d = out.diagnostics
        digest[0].update(np.ascontiguousarray(out.poses).tobytes())
        rec.append((d.get("bound_retries", 0), time.thread_time() - c0,
                    d.get("expanded_forward", 0) + d.get("expanded_backward", 0)))
        return out
    p.plan = wrapped
    return p
pl.make_planner = recorded
from gpp_sim.sim import SimParams, SimWorld, run
from gpp_sim.experiments.real_maps import scene_on_route
from gpp_sim.experiments.scenarios import random_pairs
from gpp_sim.resources import aws_hospital_map, map_for_script
world = SimWorld.from_map(map_for_script(str(aws_hospital_map())))
pairs = random_pairs(world.occ, int(sys.argv[1]), seed=7, min_clearance=0.3, min_distance=10.0, costmap=world.costmap)
rng = np.random.default_rng(7)
run(world, pairs[0][0], pairs[0][1], params=SimParams(max_time=2.0))      # warm-up
for s, g in pairs:
    actors = scene_on_route(world, s, g, boxes=0, actors=2, rng=rng, yield_distance=0.4)[1]
    rec.clear()
    digest[0] = hashlib.sha1()
    r = run(world.with_scene(actors=actors), s, g, params=SimParams())
    print(json.dumps({"status": r.status, "plans": len(rec), "kernel_calls": sum(x[0] + 1 for x in rec),
                      "lifted": sum(x[0] > 0 for x in rec), "settled": sum(x[2] for x in rec),
                      "plan_cpu_s": round(sum(x[1] for x in rec), 4), "plans_sha1": digest[0].hexdigest()}),
          flush=True)
"""


def routes(checkout: Path, pairs: int) -> list[dict]:
    from gpp_sim.experiments.bench import run_in_checkout

    return [json.loads(line) for line in run_in_checkout(checkout, CHILD, str(pairs)).splitlines()
            if line.startswith("{")]


def report(name: str, rows: list[dict]) -> None:
    for k, r in enumerate(rows):
        print(f"{name} route {k}: {json.dumps(r)}")
    total = {key: round(sum(r[key] for r in rows), 4) for key in ("plans", "kernel_calls", "lifted", "settled",
                                                                  "plan_cpu_s")}
    print(f"{name} total: {json.dumps(total)}")


def same_plans(base: list[dict], rows: list[dict]) -> list[bool]:
    """Per route: whether its plans (``plans_sha1``: every plan's poses, in order) are the baseline's."""
    return [a.get("plans_sha1") == b.get("plans_sha1") for a, b in zip(base, rows)]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=3)
    ap.add_argument("--baseline", metavar="REV", help="also run gpp at this git revision")
    args = ap.parse_args(argv)
    if args.pairs < 1:
        print(f"bench_plan_lifts: --pairs {args.pairs}: must be at least 1", file=sys.stderr)
        return 2
    base_rows = None
    if args.baseline:
        from gpp_sim.experiments.bench import git_checkout

        with git_checkout(ROOT, args.baseline) as base:
            base_rows = routes(base, args.pairs)
        report(args.baseline, base_rows)
    rows = routes(ROOT, args.pairs)
    report("this checkout", rows)
    if base_rows is not None:
        same = same_plans(base_rows, rows)
        print(f"plans identical to {args.baseline}: " + ", ".join(
            f"route {k} {'yes' if ok else 'no'}" for k, ok in enumerate(same)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
