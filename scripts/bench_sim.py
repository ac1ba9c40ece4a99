"""Closed-loop speed: real-time factor and cost relative to bare mj_step on the same world.

    python scripts/bench_sim.py [--map MAP] [--pairs N] [--seed S] [--no-full]

Bare stepping (the robot spinning in place at the start pose, nothing else; in the
collision-pool world with the pool refilled at the control rate) and closed-loop
runs (ground-truth localisation, planner, controller, lidar at 5 Hz, clearance and
contact checks; logging and video off), each with ``perception: false`` (the
ground-truth loop: one plan, no cost-map updates) and with perception (scan-fed cost
maps, replanning), are measured alternately in one process,
in the collision-pool world (the default) and, unless ``--no-full``, in the
full-wall world (``collision_pool: false``).
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import mujoco

from gpp_sim.nav.navigator import NavigatorParams
from gpp_sim.experiments.scenarios import random_pairs
from gpp_sim.experiments.real_maps import scene_on_route
from gpp_sim.sim import SimParams, SimWorld, run
from gpp_sim.resources import aws_hospital_map, map_for_script

AWS = aws_hospital_map()


class PlannerClock:
    """Every planner call's CPU time (``make_planner`` wrapped): run.json's planning time is wall
    time, which other load on a shared machine stretches."""

    def __init__(self):
        import gpp_sim.planner as pl

        self.cpu = 0.0
        make = pl.make_planner

        def timed(*a, **k):
            planner = make(*a, **k)
            plan = planner.plan

            def wrapped(*aa, **kk):
                c0 = time.process_time()
                try:
                    return plan(*aa, **kk)
                finally:
                    self.cpu += time.process_time() - c0
            planner.plan = wrapped
            return planner
        pl.make_planner = timed


def bare_step_rate(world: SimWorld, start, steps: int = 20000, n_sub: int = 10, clock=time.perf_counter) -> float:
    """Steps/s of the robot spinning in place at the start pose (1.5 rad/s: the wheels turn and the
    solver works as when driving, but nothing is touched) in the world's stepped model."""
    data = mujoco.MjData(world.model)
    world.handles.set_pose(world.model, data, *start)
    world.handles.set_wheel_speeds(data, *world.drive.wheel_speeds(0.0, 1.5))
    pool = world.pool
    if pool is not None:
        world.prepare_pool(n_sub * world.model.opt.timestep)
    t0 = clock()
    for _ in range(steps // n_sub):
        if pool is not None:
            pool.update(data)
        mujoco.mj_step(world.model, data, n_sub)
    return (steps // n_sub) * n_sub / (clock() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--map", default=str(AWS))
    ap.add_argument("--pairs", type=int, default=5)
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--no-full", action="store_true", help="skip the full-wall world")
    ap.add_argument("--actors", type=int, default=0,
                    help="people crossing each route, waiting 0.4 m short of the robot (the perception suite's scenes; "
                         "perception runs only)")
    args = ap.parse_args()
    args.map = map_for_script(args.map)
    worlds = {"collision pool": SimWorld.from_map(args.map)}
    if not args.no_full:
        worlds["full walls"] = SimWorld.from_map(args.map, {"collision_pool": False})
    first = next(iter(worlds.values()))
    pairs = random_pairs(first.occ, args.pairs, seed=args.seed, min_clearance=0.3, min_distance=10.0,
                         costmap=first.costmap)
    for world in worlds.values():
        run(world, *pairs[0], params=SimParams(max_time=2.0))  # warm-up: numba kernels, caches
    dt = first.model.opt.timestep
    modes = {"ground truth": NavigatorParams(perception=False), "perception": NavigatorParams()}
    rng = np.random.default_rng(args.seed)
    stats = {(mode, name): ([], [], [], [], []) for mode in modes for name in worlds}
    planner_clock = PlannerClock()
    for start, goal in pairs:
        actors = (scene_on_route(first, start, goal, boxes=0, actors=args.actors, rng=rng, yield_distance=0.4)[1]
                  if args.actors else ())
        for mode, nav in modes.items():
            for name, world in worlds.items():  # alternately, so machine load hits both alike
                rtf, ratio, bare, net, net_cpu = stats[mode, name]
                rate = bare_step_rate(world, start)
                rate_cpu = bare_step_rate(world, start, clock=time.process_time)
                # people only where the robot can see them (the ground-truth loop would drive into them);
                # the scene is built before the CPU clock starts, as the run's wall time starts at its reset
                scene = world.with_scene(actors=actors if nav.perception else ())
                c0, p0 = time.process_time(), planner_clock.cpu
                r = run(scene, start, goal, params=SimParams(lidar=True, navigator=nav))
                cpu = time.process_time() - c0 - (planner_clock.cpu - p0)
                net_cpu.append(rate_cpu * cpu / r.physics_steps)
                loop_rate = r.physics_steps / r.wall_time_s
                bare.append(rate)
                rtf.append(r.real_time_factor)
                ratio.append(rate / loop_rate)
                net.append(rate * (r.wall_time_s - r.planning_time_total_s) / r.physics_steps)
                print(f"  {mode:12s} {name:15s} {r.status:8s} {r.path_length_m:5.1f} m  sim {r.sim_time_s:6.1f} s  "
                      f"wall {r.wall_time_s:5.2f} s  RTF {r.real_time_factor:6.1f}  loop/bare cost "
                      f"{rate / loop_rate:4.2f}  planning out {net[-1]:4.2f} ({r.planning_time_total_s:.2f} s planning), "
                      f"on CPU time {net_cpu[-1]:4.2f}", flush=True)
    s = lambda xs, f="{:.1f}": f"median {f.format(statistics.median(xs))}  min {f.format(min(xs))}  max {f.format(max(xs))}"
    print(f"map {args.map}: timestep {dt} s, {len(pairs)} runs, control 20 Hz, ground-truth localisation, "
          f"lidar 5 Hz, logging off, {args.actors} actors crossing each route (perception runs)")
    for (mode, name), (rtf, ratio, bare, net, net_cpu) in stats.items():
        world = worlds[name]
        print(f"{mode}, {name} ({world.model.ngeom} geoms stepped):")
        print(f"  bare mj_step rate        {s(bare, '{:.0f}')} steps/s (= {statistics.median(bare) * dt:.0f}x real time)")
        target = ("300" if mode == "ground truth" else "100 with --actors 2" if args.actors else "none")
        print(f"  closed-loop RTF          {s(rtf)}  (target >= {target})")
        print(f"  closed loop / bare step  {s(ratio, '{:.2f}')}  (wall time per physics step)")
        print(f"  the same, planning out   {s(net, '{:.2f}')}  (run.json planning_time_total_s taken out; "
              f"issue 25's target <= {'1.4' if mode == 'ground truth' else '1.8'})")
        print(f"  the same on CPU time     {s(net_cpu, '{:.2f}')}  (the process's CPU time, the planner calls' "
              "taken out, over bare mj_step's; less moved by other load)")

if __name__ == "__main__":
    main()
