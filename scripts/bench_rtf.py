"""Headless closed-loop real-time factor of Nav2 files' controllers beside bare mj_step, in one process.

    python scripts/bench_rtf.py [--params FILE ...] [--map MAP] [--pairs 3] [--seed 7] [--max-time 60]

For each parameter file (default: Humble's, whose FollowPath is DWB, and Nav2 main's, MPPI with
its collision monitor), the AWS hospital routes of bench_sim.py (random pairs >= 10 m, seed 7)
run closed loop with perception, the file's parts as ``eval_closed_loop.py --params`` builds
them, each cut at ``--max-time`` simulated seconds; right before each run, bare ``mj_step`` of
the same world (bench_sim.bare_step_rate) is timed. Every figure is given on wall time and on
the process's CPU time (``time.process_time``: every thread, MPPI's noise worker included),
which a machine shared with other work moves far less. Prints per run and median / min / max.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import sys
import time
import warnings
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_sim import bare_step_rate  # noqa: E402

from gpp_sim.config import ParameterWarning  # noqa: E402
from gpp_sim.experiments.scenarios import random_pairs  # noqa: E402
from gpp_sim.nav.nav2_params import load_config  # noqa: E402
from gpp_sim.resources import aws_hospital_map, map_for_script  # noqa: E402
from gpp_sim.sim import SimWorld, run  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
FILES = (ROOT / ".." / "shared" / "extmaps" / "nav2_params" / "nav2_params_humble.yaml",
         ROOT / ".." / "shared" / "anchors" / "nav2" / "nav2_bringup" / "params" / "nav2_params.yaml")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--params", nargs="+", default=[str(f) for f in FILES])
    ap.add_argument("--map", default=str(aws_hospital_map()))
    ap.add_argument("--pairs", type=int, default=3)
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--max-time", type=float, default=60.0, help="simulated seconds per run at most")
    args = ap.parse_args()
    args.map = map_for_script(args.map)
    base = SimWorld.from_map(args.map)
    pairs = random_pairs(base.occ, args.pairs, seed=args.seed, min_clearance=0.3, min_distance=10.0,
                         costmap=base.costmap)
    for path in args.params:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ParameterWarning)
            config = load_config(path, overrides={"planner": "gpp", "perception": True})
        world = SimWorld(base.occ, costmap_params=config.global_costmap, world_params=config.world,
                         physics_timestep=config.sim.physics_timestep, pool_params=config.pool)
        kw = dict(planner_params=config.closed_loop_planner_params(), controller_params=config.controller.params)
        run(world, *pairs[0], params=dataclasses.replace(config.sim, max_time=2.0), **kw)   # warm-up: kernels, caches
        dt = world.model.opt.timestep
        rows = []
        for start, goal in pairs:
            c0 = time.process_time()
            bare_wall = bare_step_rate(world, start) * dt
            bare_cpu = 20000 / (time.process_time() - c0) * dt       # bare_step_rate's 20000 steps
            c0 = time.process_time()
            r = run(world, start, goal, params=dataclasses.replace(config.sim, max_time=args.max_time), **kw)
            cpu = time.process_time() - c0
            rows.append((r.real_time_factor, r.sim_time_s / cpu, bare_wall, bare_cpu))
            print(f"  {r.controller:22s} {r.status:8s} sim {r.sim_time_s:6.1f} s  RTF wall {r.real_time_factor:6.1f}  "
                  f"cpu {r.sim_time_s / cpu:6.1f}   bare mj_step wall {bare_wall:7.0f}x  cpu {bare_cpu:7.0f}x",
                  flush=True)
        s = lambda xs: f"median {statistics.median(xs):7.1f}  min {min(xs):7.1f}  max {max(xs):7.1f}"
        names = ("closed-loop RTF (wall)", "closed-loop RTF (CPU)", "bare mj_step x real time (wall)",
                 "bare mj_step x real time (CPU)")
        print(f"{path}: controller {config.sim.controller}, {len(rows)} runs of <= {args.max_time:g} s, perception on, "
              f"timestep {dt} s")
        for k, name in enumerate(names):
            print(f"  {name:32s} {s([row[k] for row in rows])}")
        print(f"  closed loop / bare (CPU)         {s([row[3] / row[1] for row in rows])}  (cost per simulated second)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
