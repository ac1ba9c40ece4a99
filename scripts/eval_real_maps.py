"""The real-map closed-loop suite (issue 11): every shared ROS map and the project maps.

    .venv/bin/python scripts/eval_real_maps.py [--pairs 40] [--seed 1] [--planners gpp,navfn]
        [--workers 2] [--out real_maps.jsonl] [--resume] [--no-shared] [--max-distance M]

N seeded random pairs per map (>= 0.3 m clearance, >= 5 m apart where the map allows),
run closed loop with each planner in parallel worker processes; each run is written to
--out as it finishes (--resume skips what is there). Prints per map and planner:
arrived / collision (by robot part) / stuck / timeout / no plan, the time factor
(sim time / (plan length / 0.22 m/s)) and the minimum whole-body clearance.
Each map runs with Nav2's defaults except what its users set (``map_settings``: willow_2010,
whose walls are grey pixels map_server reads as unknown, with ``allow_unknown: false``, as the
CI test runs it).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from gpp_sim.errors import GppSimError
from gpp_sim.experiments.real_maps import jobs_for, run_suite, suite_maps, summarise
from gpp_sim.resources import extmaps_dir


def label(map_path: str) -> str:
    p = Path(map_path)
    return f"{p.parent.name}/{p.stem}"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=40)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--planners", default="gpp,navfn")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", default="real_maps.jsonl")
    ap.add_argument("--resume", action="store_true")
    ap.add_argument("--no-shared", action="store_true", help="project maps only (no ../shared/extmaps)")
    ap.add_argument("--max-distance", type=float, default=math.inf)
    ap.add_argument("--maps", help="comma list of map-name substrings to keep")
    ap.add_argument("--perception", choices=("on", "off"), default="on",
                    help="off: the ground-truth loop (the planner sees the static map only)")
    args = ap.parse_args()
    try:
        maps = suite_maps(None if args.no_shared else extmaps_dir())
        if args.maps:
            keep = args.maps.split(",")
            maps = [m for m in maps if any(k in str(m) for k in keep)]
        jobs = jobs_for(maps, args.planners.split(","), args.pairs, seed=args.seed, max_distance=args.max_distance,
                        params={"perception": args.perception == "on"})
        rows = []
        for row in run_suite(jobs, workers=args.workers, out=Path(args.out), resume=args.resume):
            rows.append(row)
            print(f"{len(rows):4d}/{len(jobs)} {label(row['map']):28s} {row['planner']:14s} #{row['index']:<3d} "
                  f"{row['status']:9s} {row.get('collision_part') or '':14s} {row['message']}", flush=True)
    except GppSimError as exc:
        print(f"eval_real_maps: error: {exc}", file=sys.stderr)
        return 2
    print(f"\n{'map':28s} {'planner':14s} {'arrived':>9s} {'collision':>10s} {'stuck':>5s} {'timeout':>7s} "
          f"{'no_plan':>7s} {'time x':>7s} {'min clear':>9s}")
    total = arrived = 0
    for s in sorted(summarise(rows), key=lambda s: (s["map"], s["planner"])):
        total += s["runs"]
        arrived += s["arrived"]
        parts = ",".join(f"{k}:{v}" for k, v in s["collision_parts"].items())
        tf = f"{s['time_factor_median']:.2f}" if s["time_factor_median"] else "-"
        mc = f"{s['min_clearance_m'] * 100:.1f} cm" if s["min_clearance_m"] is not None else "-"
        print(f"{label(s['map']):28s} {s['planner']:14s} {s['arrived']:4d}/{s['runs']:<4d} "
              f"{s['collision']:4d} {parts:5s} {s['stuck']:5d} {s['timeout']:7d} {s['no_plan']:7d} {tf:>7s} {mc:>9s}")
    print(f"\ncollision-free arrivals {arrived}/{total}")
    return 0 if arrived == total else 1


if __name__ == "__main__":
    sys.exit(main())
