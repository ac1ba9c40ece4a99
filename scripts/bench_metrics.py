"""Cost of the crowd-navigation metrics: per control period (recording) and once per run (computing).

    python scripts/bench_metrics.py [--actors N] [--periods P] [--repeat K]

Measured in one process, alternately, K times (median and min-max printed):

- per period: ``MetricsRecorder.record`` with the actors' positions read from MjData
  (what the loop adds), beside the baseline the loop did before (a trajectory tuple
  appended and the travelled distance summed), both over P periods;
- per run: ``MetricsRecorder.compute`` on P recorded periods with N people;
- the closed loop itself: one ground-truth run in a 6 x 4 m room with N people walking,
  its wall time per control period and in all, so the two costs above read as shares of it.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import numpy as np

from gpp_sim.map.maps import OccupancyMap
from gpp_sim.metrics import MetricsRecorder
from gpp_sim.world.obstacles import Actor
from gpp_sim.sim import SimParams, SimWorld, run


def room_world(n_actors: int) -> SimWorld:
    data = np.zeros((80, 120), np.int8)
    data[0, :] = data[-1, :] = data[:, 0] = data[:, -1] = 100
    world = SimWorld(OccupancyMap.from_array(data, resolution=0.05, source="bench room"))
    actors = [Actor(radius=0.25, speed=0.5, waypoints=((0.8 + 0.45 * k, 3.4), (0.8 + 0.45 * k, 2.6)))
              for k in range(n_actors)]
    return world.with_scene(actors=actors)


def time_record(world: SimWorld, data, periods: int) -> float:
    rec = MetricsRecorder([a.radius for a in world.actors], world.footprint, 0.05, actor_rows=world.actor_mocap_ids)
    pose, twist = (1.0, 2.0, 0.3), (0.2, 0.1)
    t0 = time.perf_counter()
    for k in range(periods):
        rec.record(k * 0.05, pose, twist, data.mocap_pos.copy())
    return (time.perf_counter() - t0) / periods


def time_baseline(periods: int) -> float:
    """The loop's per-period bookkeeping before the metrics: trajectory tuple and travelled sum."""
    traj, travelled, last = [], 0.0, (1.0, 2.0)
    pose = (1.0, 2.0, 0.3)
    t0 = time.perf_counter()
    for k in range(periods):
        traj.append((k * 0.05, *pose))
        travelled += math.hypot(pose[0] - last[0], pose[1] - last[1])
        last = pose[:2]
    return (time.perf_counter() - t0) / periods


def time_compute(world: SimWorld, periods: int) -> float:
    rng = np.random.default_rng(0)
    rec = MetricsRecorder([a.radius for a in world.actors], world.footprint, 0.05)
    for k in range(periods):
        rec.record(k * 0.05, tuple(rng.uniform(0, 5, 3)), tuple(rng.uniform(-0.2, 0.2, 2)),
                   rng.uniform(0, 5, (len(world.actors), 2)))
    rec.finish(periods * 0.05, (1.0, 1.0, 0.0), (0.0, 0.0), rng.uniform(0, 5, (len(world.actors), 2)))
    t0 = time.perf_counter()
    rec.compute(status="collision", plan_length_m=5.0, contact_actor=0)
    return time.perf_counter() - t0


def spread(values: list[float], scale: float, unit: str) -> str:
    v = [x * scale for x in values]
    return f"median {statistics.median(v):.3g} {unit} (min {min(v):.3g}, max {max(v):.3g})"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--actors", type=int, default=10)
    ap.add_argument("--periods", type=int, default=20000, help="periods per timing (20 Hz: 1000 s of run)")
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    import mujoco

    world = room_world(args.actors)
    data = mujoco.MjData(world.model)
    mujoco.mj_forward(world.model, data)
    run(world, (0.5, 1.0, 0.0), (5.5, 1.0, 0.0), params=SimParams.from_mapping({"perception": False}))  # warm-up
    rec, base, comp, loop_period, loop_run = [], [], [], [], []
    for _ in range(args.repeat):
        base.append(time_baseline(args.periods))
        rec.append(time_record(world, data, args.periods))
        comp.append(time_compute(world, args.periods))
        r = run(world, (0.5, 1.0, 0.0), (5.5, 1.0, 0.0), params=SimParams.from_mapping({"perception": False}))
        n = len(r.trajectory) - 1
        loop_period.append(r.wall_time_s / n)
        loop_run.append(r.wall_time_s)
    print(f"{args.actors} people, {args.periods} periods per timing, {args.repeat} repeats")
    print(f"per period, recording:            {spread(rec, 1e6, 'us')}")
    print(f"per period, baseline bookkeeping: {spread(base, 1e6, 'us')}")
    print(f"per period, the closed loop:      {spread(loop_period, 1e6, 'us')} "
          f"(run of {n} periods, {r.status}: {spread(loop_run, 1.0, 's')})")
    print(f"recording / loop period: {statistics.median(rec) / statistics.median(loop_period):.4f}; "
          f"recording - baseline: {1e6 * (statistics.median(rec) - statistics.median(base)):.2f} us")
    print(f"compute once per run ({args.periods} periods): {spread(comp, 1e3, 'ms')}; per period "
          f"{1e6 * statistics.median(comp) / args.periods:.2f} us = "
          f"{statistics.median(comp) / args.periods / statistics.median(loop_period):.4f} of a loop period")


if __name__ == "__main__":
    main()
