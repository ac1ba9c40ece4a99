"""DWB's control cycle at Humble's settings beside one control period of MuJoCo physics.

    python scripts/bench_dwb.py [--params nav2_params_humble.yaml] [--map MAP] [--pairs 2] [--seed 3] [--repeat 3]

Drives the Burger with DWB (perception on) between random pairs of the map, recording every
``reset`` and ``command`` the navigator makes with the local cost map of that moment; then
replays the recorded calls on a fresh controller ``--repeat`` times, timing each command and,
right after it in the same process, one control period of ``mj_step`` (1 / controller_frequency
of physics) of the same world. Prints median and spread (p10-p90, min, max) of both and the
ratio of the medians.
"""

from __future__ import annotations

import argparse
import statistics
import time
import warnings
from types import SimpleNamespace

import numpy as np

from gpp_sim.config import ParameterWarning
from gpp_sim.nav.control import make_controller
from gpp_sim.nav.dwb import DWBLocalPlanner
from gpp_sim.nav.nav2_params import load_config
from gpp_sim.resources import aws_hospital_map, extmaps_dir, map_for_script
from gpp_sim.experiments.scenarios import random_pairs
from gpp_sim.sim import SimWorld, run


def record(world, config, pairs):
    """The calls the closed loop makes to DWB: ("reset", plan) and ("command", pose, vel, t, cost, frame)."""
    calls = []
    cmd, reset = DWBLocalPlanner.command, DWBLocalPlanner.reset

    def rec_command(self, pose, velocity, t):
        calls.append(("command", tuple(pose), tuple(velocity), float(t), self._local.cost.copy(), self._local.frame))
        return cmd(self, pose, velocity, t)

    def rec_reset(self, plan_poses, costmap=None):
        calls.append(("reset", np.array(plan_poses, dtype=np.float64)))
        return reset(self, plan_poses, costmap)

    DWBLocalPlanner.command, DWBLocalPlanner.reset = rec_command, rec_reset
    results = []
    try:
        for start, goal in pairs:
            results.append(run(world, start, goal, params=config.sim, controller_params=config.controller.params,
                               planner_params=config.closed_loop_planner_params()))
    finally:
        DWBLocalPlanner.command, DWBLocalPlanner.reset = cmd, reset
    return calls, results


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--params", default=str(extmaps_dir() / "nav2_params" / "nav2_params_humble.yaml"))
    ap.add_argument("--map", default=str(aws_hospital_map()))
    ap.add_argument("--pairs", type=int, default=2)
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--planner", default="gpp")
    args = ap.parse_args()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ParameterWarning)
        config = load_config(args.params, overrides={"planner": args.planner})
    if config.controller.name != "dwb":
        raise SystemExit(f"{args.params}: FollowPath is {config.controller.name}, not DWB")
    world = SimWorld.from_map(map_for_script(args.map))
    pairs = random_pairs(world.occ, args.pairs, seed=args.seed, min_clearance=0.3, min_distance=5.0,
                         costmap=world.costmap)
    calls, results = record(world, config, pairs)
    for r in results:
        print(f"recorded run: {r.status}, plan {r.path_length_m:.1f} m, {r.sim_time_s:.1f} s simulated, "
              f"collisions {r.collisions}")

    import mujoco

    m = world.model
    data = mujoco.MjData(m)
    n_sub = int(round(1.0 / (config.sim.controller_frequency * m.opt.timestep)))
    dwb_t, phys_t, dwb_c, phys_c = [], [], [], []
    for _ in range(args.repeat):
        ctrl = make_controller("dwb", config.controller.params)
        local = SimpleNamespace(cost=None, frame=None)
        ctrl.set_local_costmap(local)
        mujoco.mj_resetData(m, data)
        for call in calls:
            if call[0] == "reset":
                ctrl.reset(call[1])
                continue
            _, pose, vel, t, local.cost, local.frame = call
            c0, t0 = time.thread_time(), time.perf_counter()
            try:
                ctrl.command(pose, vel, t)
            except Exception:       # a recorded cycle without a legal trajectory: timed as well
                pass
            c1, t1 = time.thread_time(), time.perf_counter()
            mujoco.mj_step(m, data, n_sub)
            c2, t2 = time.thread_time(), time.perf_counter()
            dwb_t.append(t1 - t0)
            phys_t.append(t2 - t1)
            dwb_c.append(c1 - c0)
            phys_c.append(c2 - c1)

    def fmt(xs) -> str:
        q = np.percentile(xs, [10, 90]) * 1e3
        return (f"median {statistics.median(xs) * 1e3:6.3f} ms  p10-p90 {q[0]:6.3f}-{q[1]:6.3f}  "
                f"min {min(xs) * 1e3:6.3f}  max {max(xs) * 1e3:7.3f}")

    cycles = sum(1 for c in calls if c[0] == "command")
    print(f"map {args.map}, {len(pairs)} pairs (seed {args.seed}), {cycles} control cycles x {args.repeat}; "
          f"params {args.params}")
    print(f"DWB command ({len(config.controller.params.critics)} critics)      {fmt(dwb_t)}")
    print(f"mj_step x {n_sub} (one control period)  {fmt(phys_t)}")
    print("on the thread's CPU time (time.thread_time, which the load of a shared machine moves far less):")
    print(f"DWB command                  {fmt(dwb_c)}")
    print(f"mj_step x {n_sub}                 {fmt(phys_c)}   ratio of medians "
          f"{statistics.median(dwb_c) / statistics.median(phys_c):.2f}")
    ratio = np.asarray(dwb_t) / np.asarray(phys_t)
    print(f"ratio DWB / physics period   median of medians {statistics.median(dwb_t) / statistics.median(phys_t):.2f}"
          f"  per-cycle median {np.median(ratio):.2f}  (target: DWB median <= 3 ms)")


if __name__ == "__main__":
    main()
