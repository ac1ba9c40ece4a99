"""Perception suite (issue 13): random AWS hospital scenarios with unmapped boxes on the first
plan and people walking the route.

    .venv/bin/python scripts/eval_perception.py [--pairs 50] [--seed 1] [--boxes 3] [--actors 2]
        [--planner gpp] [--workers 2] [--out perception.jsonl] [--resume] [--map MAP] [--yield-distance 0.4]
        [--behavior waypoints|social_force|orca] [--params nav2_params.yaml] [--controller NAME]

Each scenario: a random pair (>= 0.3 m clearance, >= 5 m apart), the first gpp plan on the
static map, ``--boxes`` 0.3 x 0.3 m boxes centred on that plan where it has >= 0.7 m of
clearance (evenly spread between 20 % and 80 % of its length), and ``--actors`` people
(radius 0.25 m) walking back and forth across the corridor at points of the plan with
>= 0.6 m of clearance (30 % to 80 % of its length), at 0.5-0.8 m/s. They wait
``--yield-distance`` (0.4 m) short of the robot when it stands in their way, as people do;
with 0 they walk on regardless, and one that walks into the robot is an actor collision.
``--behavior`` makes them people who react (gpp_sim/world/pedestrians.py: social force or ORCA with
their default parameters; ``--yield-distance`` is then unused): the same boxes, speeds and start
times, each person crossing where its line keeps clear of the boxes and walls, since it cannot
walk through them as a scripted walker does (experiments.real_maps.scene_on_route).
``--params`` reads a parameter file (Nav2's or flat) for every part (Humble's file: DWB; Nav2
main's: MPPI); ``--controller`` then swaps the controller (e.g. ``rpp`` on the same scenes).
Prints every run, then arrived / collisions by what was hit
(map, obstacle, actor) / stuck / no plan / timeout, recoveries, the real-time factor,
and the actor collisions one by one.
"""

from __future__ import annotations

import argparse
import statistics
import sys
from collections import Counter
from pathlib import Path

import numpy as np

from gpp_sim.errors import GppSimError
from gpp_sim.world.pedestrians import BEHAVIORS
from gpp_sim.cli.common import controller_arg
from gpp_sim.experiments.real_maps import Job, map_pairs, run_suite, scene_on_route
from gpp_sim.resources import aws_hospital_map
from gpp_sim.sim import SimWorld


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--map", default=str(aws_hospital_map()))
    ap.add_argument("--pairs", type=int, default=50)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--boxes", type=int, default=3)
    ap.add_argument("--actors", type=int, default=2)
    ap.add_argument("--planner", default="gpp")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", default="perception.jsonl")
    ap.add_argument("--resume", action="store_true")
    ap.add_argument("--yield-distance", type=float, default=0.4,
                    help="people wait this far short of the robot in their way (0: they walk into it)")
    ap.add_argument("--behavior", choices=BEHAVIORS, default="waypoints",
                    help="how the people move: walk their waypoints (default), or react (social_force, orca)")
    ap.add_argument("--params", help="a parameter file (Nav2 or flat): cost maps, checkers, controller")
    ap.add_argument("--controller", type=controller_arg,
                    help="the controller to use instead of the file's (or the default): rpp, dwb or mppi")
    args = ap.parse_args()
    if args.params and not Path(args.params).is_file():
        print(f"eval_perception: error: {args.params}: parameter file not found", file=sys.stderr)
        return 2
    if not Path(args.map).is_file():
        print(f"eval_perception: error: {args.map}: map not found (the AWS hospital lives in ../shared/extmaps; "
              "pass --map maps/hospital.yaml to use the project's own)", file=sys.stderr)
        return 2
    try:
        world = SimWorld.from_map(args.map)
        rng = np.random.default_rng(args.seed)
        jobs = []
        for k, (s, g) in enumerate(map_pairs(world, args.pairs, seed=args.seed)):
            obstacles, actors = scene_on_route(world, s, g, boxes=args.boxes, actors=args.actors, rng=rng,
                                                 yield_distance=args.yield_distance, behavior=args.behavior)
            jobs.append(Job(args.map, args.planner, k, s, g, obstacles, actors,
                            params=(("controller", args.controller),) if args.controller else (),
                            params_file=args.params))
        rows = []
        for row in run_suite(jobs, workers=args.workers, out=Path(args.out), resume=args.resume):
            rows.append(row)
            print(f"{len(rows):3d}/{len(jobs)} #{row['index']:<3d} {row['status']:9s} {row.get('collided_with') or '':8s} "
                  f"time {row['sim_time_s']:6.1f} s  replans {row['replans']:3d}  recoveries {row['recoveries']} "
                  f"{row.get('recovery_kinds') or ''}  actor {row.get('min_actor_distance_m') or float('nan'):.2f} m  "
                  f"RTF {row['real_time_factor']:5.0f}  {row['message']}", flush=True)
    except GppSimError as exc:
        print(f"eval_perception: error: {exc}", file=sys.stderr)
        return 2
    status = Counter(r["status"] for r in rows)
    hit = Counter(r.get("collided_with") for r in rows if r["status"] == "collision")
    n = len(rows)
    who = (f"yield distance {args.yield_distance:g} m" if args.behavior == "waypoints"
           else f"behavior {args.behavior}")
    print(f"\n{n} scenarios on {args.map} ({args.boxes} boxes on the first plan, {args.actors} actors on the route, "
          f"{who}), planner {args.planner}, controller {rows[0].get('controller') if rows else '?'}"
          + (f", params {args.params}" if args.params else ""))
    print(f"arrived {status['arrived']}/{n} ({100 * status['arrived'] / n:.0f} %); collisions with the map "
          f"{hit.get('map', 0)}, boxes {hit.get('obstacle', 0)}, actors {hit.get('actor', 0)}; stuck "
          f"{status['stuck']}, no plan {status['no_plan']}, timeout {status['timeout']}")
    rec = [r["recoveries"] for r in rows]
    print(f"recoveries: {sum(rec)} in {sum(1 for x in rec if x)} runs; replans median "
          f"{statistics.median(r['replans'] for r in rows):.0f}; RTF median "
          f"{statistics.median(r['real_time_factor'] for r in rows):.0f} (min {min(r['real_time_factor'] for r in rows):.0f})")
    for r in rows:
        if r["status"] != "arrived":
            print(f"  #{r['index']}: {r['status']} {r.get('collided_with') or ''}: {r['message']}")
    return 0 if status["arrived"] == n else 1


if __name__ == "__main__":
    sys.exit(main())
