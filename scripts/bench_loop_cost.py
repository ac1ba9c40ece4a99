"""The perception loop's cost per simulated second, planning taken out, against another commit.

    python scripts/bench_loop_cost.py [--baseline bd2200a] [--pairs 5] [--actors 2] [--rounds 2]

The same AWS hospital routes (random pairs >= 10 m, seed 7, as bench_sim.py takes them; with
``--actors`` people crossing each route who wait 0.4 m short of the robot) run closed loop with
perception, alternately with this checkout and with the baseline commit (a git worktree made in
a temporary folder), each run in a fresh process with its numba cache warm, after a warm-up run
(``--warm-up route``, the default: the same route first, so that the loop is measured in its
steady state and numba's one-time loading of the kernels the route calls stays out; ``short``:
2 s of the route without people first, so that the measured run also loads every kernel the
warm-up did not call, a one-time cost per process that grows with the number of kernels). Every planner call
of a run is timed (``make_planner`` wrapped, the same way for both codes), and the loop's cost is
(wall time - planning time) / simulated time. Prints per route and the median ratio this /
baseline (issue 21's target: <= 1.05) on wall time and on the process's CPU time (the planner
calls' CPU time taken out the same way; on a shared machine wall time moves with the other
load), with the plans per simulated minute and their total time apart. Then where a difference
lies: each control period is timed from the physics steps (``mujoco.mj_step`` wrapped, the same
way for both codes), split into periods with a planner call (its time taken out) and without;
printed are the ratio of the periods without a plan and what a period with one costs beyond
them, as a share of each code's loop cost; and each code's median time of one lidar scan in the
loop (``Lidar.scan`` wrapped, the same way for both).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CHILD = r"""
import json, statistics, sys, time
import gpp_sim.planner as pl
spent = {"t": 0.0, "n": 0, "cpu": 0.0}
make = pl.make_planner
def timed(*a, **k):
    p = make(*a, **k)
    plan = p.plan
    def wrapped(*aa, **kk):
        t0, c0 = time.perf_counter(), time.process_time()
        try:
            return plan(*aa, **kk)
        finally:
            t1 = time.perf_counter()
            spent["t"] += t1 - t0
            spent["cpu"] += time.process_time() - c0
            spent["n"] += 1
            plan_calls.append((t0, t1))
    p.plan = wrapped
    return p
pl.make_planner = timed
# control periods, by the physics steps (both codes step through mujoco.mj_step): a period ends
# when the steps reach a whole number of periods (10 steps a period at 20 Hz)
import mujoco
_mj_step = mujoco.mj_step
ends, plan_calls, steps = [], [], [0]
def counted_step(m, d, nstep=1):
    _mj_step(m, d, nstep)
    steps[0] += nstep
    if steps[0] % 10 == 0:
        ends.append(time.perf_counter())
mujoco.mj_step = counted_step
# the global cost map's update (gpp_sim.nav.layers from issue 21 on, gpp_sim.layers before it)
try:
    import gpp_sim.nav.layers as _layers
    _gname = "_update"
except ImportError:
    import gpp_sim.layers as _layers
    _gname = "update"
global_calls = []
_gupdate = getattr(_layers.GlobalCostmap, _gname)
def timed_global(self, *a, **k):
    t0 = time.perf_counter()
    try:
        return _gupdate(self, *a, **k)
    finally:
        global_calls.append(t0)
setattr(_layers.GlobalCostmap, _gname, timed_global)
# each lidar scan (gpp_sim.world.lidar from issue 14 on, gpp_sim.lidar before it), timed in the loop
try:
    import gpp_sim.world.lidar as _lidar
except ImportError:
    import gpp_sim.lidar as _lidar
scan_times = []
_scan = _lidar.Lidar.scan
def timed_scan(self, data):
    t0 = time.perf_counter()
    try:
        return _scan(self, data)
    finally:
        scan_times.append(time.perf_counter() - t0)
_lidar.Lidar.scan = timed_scan
from gpp_sim.sim import SimParams, SimWorld, run
try:
    from gpp_sim.world.obstacles import Actor
except ImportError:
    from gpp_sim.obstacles import Actor
job = json.loads(sys.argv[1])
world = SimWorld.from_map(job["map"])
actors = tuple(Actor.from_entry(a, "bench") for a in job["actors"])
if job["warm_up"] == "route":   # the same run first: every kernel the route calls is loaded
    run(world.with_scene(actors=actors), job["start"], job["goal"], params=SimParams())
else:                           # 2 s of the route without people: what is still unloaded loads in the measured run
    run(world, job["start"], job["goal"], params=SimParams(max_time=2.0))
spent.update(t=0.0, n=0, cpu=0.0)
del ends[:], plan_calls[:], global_calls[:], scan_times[:]
steps[0] = 0
scene = world.with_scene(actors=actors)   # built before the clock: the world's compilation is not the loop
c0 = time.process_time()
r = run(scene, job["start"], job["goal"], params=SimParams())
cpu = time.process_time() - c0
# each period from the end of the one before (the first has none), its planning taken out: with a
# plan call ("plan"), else with a global cost-map update ("global"), else "plain"
kinds = {"plain": [], "global": [], "plan": []}
k = g = 0
for a, b in zip(ends, ends[1:]):
    inside, planned, updated = 0.0, False, False
    while k < len(plan_calls) and plan_calls[k][0] < b:
        if plan_calls[k][0] >= a:
            inside += plan_calls[k][1] - plan_calls[k][0]
            planned = True
        k += 1
    while g < len(global_calls) and global_calls[g] < b:
        updated = updated or global_calls[g] >= a
        g += 1
    kinds["plan" if planned else "global" if updated else "plain"].append(b - a - inside)
print(json.dumps({"status": r.status, "sim": r.sim_time_s, "wall": r.wall_time_s, "plan": spent["t"],
                  "plans": spent["n"], "cpu": cpu, "plan_cpu": spent["cpu"],
                  "scan_us": statistics.median(scan_times) * 1e6 if scan_times else None,
                  "periods": {name: [len(v) / r.sim_time_s, sum(v) / max(len(v), 1) * 1e6]
                              for name, v in kinds.items()}}))
"""


def child(checkout: Path, job: dict) -> dict:
    from gpp_sim.experiments.bench import run_in_checkout

    return json.loads(run_in_checkout(checkout, CHILD, json.dumps(job)).strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", default="bd2200a")
    ap.add_argument("--pairs", type=int, default=5)
    ap.add_argument("--actors", type=int, default=2)
    ap.add_argument("--rounds", type=int, default=1)
    ap.add_argument("--warm-up", choices=("route", "short"), default="route",
                    help="route: the measured run is the process's second run of the route (steady state); "
                         "short: its first, after 2 s without people (one-time kernel loading included)")
    args = ap.parse_args()
    sys.path.insert(0, str(ROOT))
    import numpy as np

    from gpp_sim.experiments.bench import git_checkout
    from gpp_sim.experiments.real_maps import scene_on_route
    from gpp_sim.experiments.scenarios import random_pairs
    from gpp_sim.resources import aws_hospital_map, map_for_script
    from gpp_sim.sim import SimWorld

    aws = map_for_script(str(aws_hospital_map()))
    world = SimWorld.from_map(aws)
    pairs = random_pairs(world.occ, args.pairs, seed=7, min_clearance=0.3, min_distance=10.0, costmap=world.costmap)
    rng = np.random.default_rng(7)
    jobs = []
    for s, g in pairs:
        actors = scene_on_route(world, s, g, boxes=0, actors=args.actors, rng=rng, yield_distance=0.4)[1] \
            if args.actors else ()
        jobs.append({"map": str(aws), "start": list(s), "goal": list(g), "actors": [a.to_json() for a in actors],
                     "warm_up": args.warm_up})
    ratios, cpu_ratios, rows = [], [], []
    with git_checkout(ROOT, args.baseline) as base:
        for rnd in range(args.rounds):
            for k, job in enumerate(jobs):
                a = child(ROOT, job)
                b = child(base, job)
                ca = (a["wall"] - a["plan"]) / a["sim"]
                cb = (b["wall"] - b["plan"]) / b["sim"]
                ratios.append(ca / cb)
                ua = (a["cpu"] - a["plan_cpu"]) / a["sim"]
                ub = (b["cpu"] - b["plan_cpu"]) / b["sim"]
                cpu_ratios.append(ua / ub)
                rows.append((a, b))
                print(f"  round {rnd} route {k}: this {a['status']:8s} {ca * 1e3:6.2f} ms/sim-s "
                      f"({a['plans'] / a['sim'] * 60:5.1f} plans/min, {a['plan']:5.2f} s)  baseline "
                      f"{b['status']:8s} {cb * 1e3:6.2f} ms/sim-s ({b['plans'] / b['sim'] * 60:5.1f} plans/min, "
                      f"{b['plan']:5.2f} s)  ratio {ca / cb:4.2f}; on CPU time {ua * 1e3:6.2f} / {ub * 1e3:6.2f} ms/sim-s, "
                      f"ratio {ua / ub:4.2f}", flush=True)
    print(f"loop cost per simulated second, planning taken out, this / {args.baseline}: median "
          f"{statistics.median(ratios):.2f} (min {min(ratios):.2f}, max {max(ratios):.2f}) on wall time, "
          f"{statistics.median(cpu_ratios):.2f} (min {min(cpu_ratios):.2f}, max {max(cpu_ratios):.2f}) on the "
          "process's CPU time (less moved by other load on the machine); target <= 1.05")
    pa = [a["plans"] / a["sim"] * 60 for a, _ in rows]
    pb = [b["plans"] / b["sim"] * 60 for _, b in rows]
    print(f"plans per simulated minute: this median {statistics.median(pa):.1f}, baseline {statistics.median(pb):.1f}")
    # where the difference is: periods without a plan or a global update (the same work in both), and
    # what a period with either costs beyond those, times how often it comes
    plain = [a["periods"]["plain"][1] / b["periods"]["plain"][1] for a, b in rows]
    print(f"a control period without a plan or a global cost-map update, this / baseline: median "
          f"{statistics.median(plain):.2f} (min {min(plain):.2f}, max {max(plain):.2f})")
    sa = [a["scan_us"] for a, b in rows if a["scan_us"] and b["scan_us"]]
    sb = [b["scan_us"] for a, b in rows if a["scan_us"] and b["scan_us"]]
    if sa:
        sr = [x / y for x, y in zip(sa, sb)]
        print(f"a lidar scan in the loop (median per run): this {statistics.median(sa):.1f} us, baseline "
              f"{statistics.median(sb):.1f} us; this / baseline median {statistics.median(sr):.2f} "
              f"(min {min(sr):.2f}, max {max(sr):.2f})")
    for name, side in (("this", 0), ("baseline", 1)):
        parts = []
        for kind in ("plain", "global", "plan"):
            per_s = statistics.median(r[side]["periods"][kind][0] for r in rows)
            us = statistics.median(r[side]["periods"][kind][1] for r in rows)
            share = statistics.median(r[side]["periods"][kind][0] * r[side]["periods"][kind][1] * 1e-6
                                      / ((r[side]["wall"] - r[side]["plan"]) / r[side]["sim"]) for r in rows)
            parts.append(f"{kind} {per_s * 60:6.1f}/min x {us:5.0f} us = {share * 100:4.1f} %")
        print(f"  {name:8s} periods (planning out; medians over the runs): " + ", ".join(parts))

if __name__ == "__main__":
    main()
