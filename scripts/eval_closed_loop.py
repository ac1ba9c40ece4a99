"""Closed-loop evaluation on reproducible random scenarios (issue 6's 50-scenario target).

    python scripts/eval_closed_loop.py [--map MAP] [--pairs 50] [--seed 1] [--planner gpp] [--compare-full] [--ground-truth]
                                       [--params nav2_params.yaml] [--controller NAME] [--out runs.jsonl [--resume]]

Start and goal at least 0.3 m from walls and 5 m apart. Prints every run, the
share of collision-free arrivals with each failure's reason, traversal time
against plan length / 0.22 m/s, and the cross-track error over all control steps.
``--compare-full`` runs every scenario again in the full-wall world (``collision_pool:
false``) and reports whether status, physics steps and trajectory agree (largest
position difference), and both real-time factors. ``--params`` reads a parameter file (Nav2's or
flat) for the cost maps, checkers and controller (Humble's file: DWB); ``--controller`` then
swaps the controller (e.g. ``regulated_pure_pursuit`` on the same pairs). ``--out`` writes each
run's JSON (with its cross-track errors) as one line as it finishes; ``--resume`` reads the runs
already there (same map, seed, planner, controller and file) and runs only the others.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from gpp_sim.cli.common import controller_arg
from gpp_sim.experiments.scenarios import random_pairs
from gpp_sim.sim import SimParams, SimWorld, run
from gpp_sim.resources import aws_hospital_map, map_for_script

AWS = aws_hospital_map()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--map", default=str(AWS))
    ap.add_argument("--pairs", type=int, default=50)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--planner", default="gpp")
    ap.add_argument("--perception", choices=("on", "off"), default="on",
                    help="off: the ground-truth loop (the planner sees the static map only)")
    ap.add_argument("--compare-full", action="store_true", help="also run each scenario in the full-wall world")
    ap.add_argument("--params", help="a parameter file (Nav2 or flat): cost maps, checkers, controller")
    ap.add_argument("--controller", type=controller_arg,
                    help="the controller to use instead of the file's (or the default): rpp, dwb or mppi")
    ap.add_argument("--out", type=Path, help="append each run's JSON line here as it finishes")
    ap.add_argument("--resume", action="store_true", help="with --out: keep the runs already there, run the rest")
    args = ap.parse_args()
    if args.resume and (args.out is None or args.compare_full):
        ap.error("--resume needs --out FILE (and no --compare-full: it compares trajectories)")
    args.map = map_for_script(args.map)
    world = SimWorld.from_map(args.map)
    full = SimWorld.from_map(args.map, {"collision_pool": False}) if args.compare_full else None
    same, diffs, rtf_full = 0, [], []
    pairs = random_pairs(world.occ, args.pairs, seed=args.seed, min_clearance=0.3, min_distance=5.0,
                         costmap=world.costmap)
    chosen = {"planner": args.planner, "perception": args.perception == "on",
              **({"controller": args.controller} if args.controller else {})}
    extra = {}
    if args.params:
        from gpp_sim.nav.nav2_params import load_config

        config = load_config(args.params, overrides=chosen)
        world = SimWorld(world.occ, costmap_params=config.global_costmap, world_params=config.world,
                         physics_timestep=config.sim.physics_timestep, pool_params=config.pool)
        params = config.sim
        extra = {"planner_params": config.closed_loop_planner_params(), "controller_params": config.controller.params}
    else:
        params = SimParams.from_mapping(chosen)
    rows, cte, ratios = [], [], []
    ident = {"map": str(args.map), "seed": args.seed, "planner": params.planner, "controller": params.controller,
             "params": args.params}
    done = read_done(args.out, ident) if args.resume else {}
    fh = open(args.out, "a" if args.resume else "w", encoding="utf-8") if args.out is not None else None
    for k, (start, goal) in enumerate(pairs):
        if k in done:
            r = done[k]
        else:
            c0 = time.process_time()
            r = run(world, start, goal, params=params, **extra)
            r.cpu_time_s = time.process_time() - c0
            if fh is not None:
                fh.write(json.dumps({**r.to_json(), **ident, "index": k, "cpu_time_s": r.cpu_time_s,
                                     "cross_track": r.cross_track.tolist()}) + "\n")
                fh.flush()
        rows.append(r)
        ratio = r.sim_time_s / (r.path_length_m / 0.22) if r.path_length_m > 0 else float("nan")
        if r.ok:
            ratios.append(ratio)
            cte.append(r.cross_track)
        print(f"{k:3d} {r.status:9s} plan {r.path_length_m:5.1f} m  time {r.sim_time_s:6.1f} s ({ratio:4.2f}x)  "
              f"clear {r.min_clearance_m * 100:5.1f} cm  err {r.final_position_error_m * 100:4.1f} cm  "
              f"replans {r.replans}  RTF {r.real_time_factor:5.1f} (CPU {r.sim_time_s / r.cpu_time_s:5.1f})  {r.message}",
              flush=True)
        if full is not None:
            f = run(full, start, goal, params=params, **extra)
            rtf_full.append(f.real_time_factor)
            n = min(len(f.trajectory), len(r.trajectory))
            d = float(np.abs(f.trajectory[:n, 1:3] - r.trajectory[:n, 1:3]).max()) if n else 0.0
            agree = f.status == r.status and f.physics_steps == r.physics_steps and len(f.trajectory) == len(r.trajectory)
            same += agree
            diffs.append(d)
            print(f"    full-wall world: {f.status:9s} steps {f.physics_steps} ({'same' if agree else 'DIFFERENT'}), "
                  f"largest position difference {d:.3g} m, RTF {f.real_time_factor:5.0f}", flush=True)
    if fh is not None:
        fh.close()
    ok = [r for r in rows if r.ok and r.collisions == 0]
    allcte = np.concatenate(cte) if cte else np.zeros(1)
    print(f"\nmap {args.map}, {len(rows)} scenarios (seed {args.seed}), planner {params.planner}, "
          f"controller {params.controller}, perception {args.perception}"
          + (f", params {args.params}" if args.params else ""))
    print(f"collision-free arrival   {len(ok)}/{len(rows)} ({100 * len(ok) / len(rows):.0f} %)")
    for k, r in enumerate(rows):
        if not r.ok:
            print(f"  failure {k}: {r.status}: {r.message}")
    print(f"traversal time / (plan length / 0.22 m/s)   mean {statistics.fmean(ratios):.3f}  "
          f"median {statistics.median(ratios):.3f}  max {max(ratios):.3f}  (target mean <= 1.3)")
    print(f"cross-track error over {allcte.size} control steps   median {np.median(allcte) * 100:.2f} cm  "
          f"p95 {np.percentile(allcte, 95) * 100:.2f} cm  max {allcte.max() * 100:.2f} cm")
    clear = [r.min_clearance_m for r in rows if math.isfinite(r.min_clearance_m)]
    print(f"min clearance over all runs {min(clear, default=math.nan) * 100:.1f} cm; "
          f"RTF median {statistics.median(r.real_time_factor for r in rows):.1f} (on CPU time: "
          f"{statistics.median(r.sim_time_s / r.cpu_time_s for r in rows):.1f})")
    if full is not None:
        print(f"full-wall world: same status and step count in {same}/{len(rows)} scenarios; largest position "
              f"difference over all trajectories {max(diffs):.3g} m; RTF median {statistics.median(rtf_full):.0f} "
              f"(collision pool {statistics.median(r.real_time_factor for r in rows):.0f})")


def read_done(path: Path, ident: dict) -> dict:
    """Runs already in ``path`` with the same identity, by pair index (each a result-like namespace)."""
    done = {}
    if path is None or not path.is_file():
        return done
    for line in path.read_text(encoding="utf-8").splitlines():
        row = json.loads(line) if line.strip() else None
        if row and all(row.get(k) == v for k, v in ident.items()):
            row["cross_track"] = np.asarray(row["cross_track"], dtype=float)
            row["trajectory"] = np.zeros((0, 4))
            row["ok"] = row["status"] == "arrived"
            done[int(row["index"])] = SimpleNamespace(**{k: (math.nan if v is None else v) for k, v in row.items()})
    return done


if __name__ == "__main__":
    main()
