"""Closed-loop speed: real-time factor and cost relative to bare mj_step on the same world.

    python scripts/bench_sim.py [--map MAP] [--pairs N] [--seed S]

Bare stepping (the robot driving with constant wheel commands, nothing else) and
closed-loop runs (planner, controller, lidar at 5 Hz, clearance and contact
checks; logging and video off) are measured alternately in one process.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import mujoco

from gpp_sim.scenarios import random_pairs
from gpp_sim.real_maps import scene_on_route
from gpp_sim.sim import SimParams, SimWorld, run
from gpp_sim.resources import aws_hospital_map, map_for_script

AWS = aws_hospital_map()


def bare_step_rate(world: SimWorld, start, steps: int = 20000) -> float:
    data = mujoco.MjData(world.model)
    world.handles.set_pose(world.model, data, *start)
    data.ctrl[list(world.handles.wheel_actuators)] = (3.0, 3.2)
    t0 = time.perf_counter()
    for _ in range(steps):
        mujoco.mj_step(world.model, data)
    return steps / (time.perf_counter() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--map", default=str(AWS))
    ap.add_argument("--pairs", type=int, default=5)
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--perception", choices=("on", "off"), default="off",
                    help="on: scan-fed cost maps, 1 Hz replanning, recoveries (off: the ground-truth loop)")
    ap.add_argument("--actors", type=int, default=0, help="people crossing each route (perception suite's scenes)")
    args = ap.parse_args()
    args.map = map_for_script(args.map)
    world = SimWorld.from_map(args.map)
    pairs = random_pairs(world.occ, args.pairs, seed=args.seed, min_clearance=0.3, min_distance=10.0,
                         costmap=world.costmap)
    params = SimParams.from_mapping({"lidar": True, "perception": args.perception == "on"})
    run(world, *pairs[0], params=SimParams.from_mapping({"max_time": 2.0, "perception": args.perception == "on"}))
    dt = world.model.opt.timestep
    rng = np.random.default_rng(args.seed)
    rtf, ratio, bare = [], [], []
    for start, goal in pairs:
        rate = bare_step_rate(world, start)
        scene = world.with_scene(actors=scene_on_route(world, start, goal, boxes=0, actors=args.actors, rng=rng)[1]) \
            if args.actors else world
        r = run(scene, start, goal, params=params)
        loop_rate = r.physics_steps / r.wall_time_s
        bare.append(rate)
        rtf.append(r.real_time_factor)
        ratio.append(rate / loop_rate)
        print(f"  {r.status:8s} {r.path_length_m:5.1f} m  sim {r.sim_time_s:6.1f} s  wall {r.wall_time_s:5.2f} s  "
              f"RTF {r.real_time_factor:6.1f}  loop/bare cost {rate / loop_rate:4.2f}")
    s = lambda xs, f="{:.1f}": f"median {f.format(statistics.median(xs))}  min {f.format(min(xs))}  max {f.format(max(xs))}"
    print(f"map {args.map}: {world.model.ngeom} geoms, timestep {dt} s, {len(pairs)} runs, lidar 5 Hz, logging off, "
          f"perception {args.perception}, {args.actors} actors")
    print(f"bare mj_step rate        {s(bare, '{:.0f}')} steps/s (= {statistics.median(bare) * dt:.0f}x real time)")
    print(f"closed-loop RTF          {s(rtf)}  (target >= 100)")
    print(f"closed loop / bare step  {s(ratio, '{:.2f}')}  (wall time per physics step)")


if __name__ == "__main__":
    main()
