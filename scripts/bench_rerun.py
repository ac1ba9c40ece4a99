"""Wall-time overhead of rerun logging on a headless closed-loop-shaped run, and the .rrd size.

    python scripts/bench_rerun.py [--sim-time 120] [--repeat 5] [--no-lidar] [--size-minutes 10] [--real]

The stand-in loop has the closed loop's call pattern: the small world, physics at
the model's timestep, wheel commands at 20 Hz, a 360-ray ``mj_multiRay`` lidar scan at
5 Hz (``--no-lidar`` drops it for a stricter baseline), and at every control tick
``log_state`` (plus ``log_scan`` after each scan), as gpp_sim.sim.run calls them.
Runs without and with logging alternate in one process; prints median, min and max
of each and of the ratio (target: logging adds <= 20 %), and the ratio of process CPU
time (all threads, so rerun's writer thread counts), which a busy shared machine
disturbs less than wall time. Then a synthetic
``--size-minutes`` run (calls at 20 Hz) is logged to report the file size.
``--real`` also times gpp_sim.sim.run itself on the small map (a start-to-goal run)
without and with a RerunLogger.
"""

from __future__ import annotations

import argparse
import math
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
FOOTPRINT = [[-0.105, -0.105], [-0.105, 0.105], [0.041, 0.105], [0.041, -0.105]]


def setup():
    import mujoco

    from gpp_sim.map.costmap import Costmap
    from gpp_sim.map.maps import OccupancyMap
    from gpp_sim.world.scene import build_world_model

    occ = OccupancyMap.load(ROOT / "maps" / "small.yaml")
    cm = Costmap.from_occupancy(occ)
    model = build_world_model(occ, start=(1.0, 1.0, 0.0))
    return mujoco, occ, cm, model


def loop(mujoco, model, occ, cm, sim_time: float, *, lidar: bool, rrd: Path | None) -> tuple[float, float]:
    """One run; returns (wall s, process CPU s, all threads). The robot drives a slow circle in the free room."""
    from gpp_sim.observers.rerun_log import RerunLogger
    from gpp_sim.world.robot import RobotHandles

    data = mujoco.MjData(model)
    h = RobotHandles.from_model(model)
    h.set_pose(model, data, 1.0, 1.0, 0.0)
    n_sub = int(round(0.05 / model.opt.timestep))
    n = 360
    angles = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    vec = np.empty(3 * n)
    dist = np.empty(n)
    gid = np.empty(n, dtype=np.int32)
    groups = np.array([1, 1, 0, 0, 0, 0], dtype=np.uint8)
    plan = np.column_stack([np.linspace(1.0, 3.0, 200), np.full(200, 1.0), np.zeros(200)])
    t0 = time.perf_counter()
    c0 = time.process_time()
    logger = RerunLogger(rrd_path=rrd) if rrd is not None else None
    if logger is not None:
        logger.log_static(occ, cm, FOOTPRINT)
        logger.log_event(0.0, "start")
        logger.log_plan(0.0, plan, replan_index=0)
    next_scan = 0.0
    while data.time < sim_time:
        t = float(data.time)
        pose = h.pose(data)
        left, right = (float(data.sensordata[a]) for a in h.encoder_vel_adr)
        meas = (0.5 * 0.033 * (left + right), 0.033 * (right - left) / 0.16)
        cmd = (0.1, 0.3)
        data.ctrl[h.wheel_actuators[0]] = (0.1 - 0.3 * 0.08) / 0.033
        data.ctrl[h.wheel_actuators[1]] = (0.1 + 0.3 * 0.08) / 0.033
        if logger is not None:
            logger.log_state(t, pose=pose, cmd=cmd, meas=meas, cross_track_error=0.01, clearance=0.4,
                             carrot=(pose[0] + 0.3, pose[1]))
        if lidar and t >= next_scan - 1e-9:
            next_scan += 0.2
            origin = data.site_xpos[h.lidar_site].copy()
            rot = data.site_xmat[h.lidar_site].reshape(3, 3)
            vec[:] = (np.column_stack([np.cos(angles), np.sin(angles), np.zeros(n)]) @ rot.T).ravel()
            mujoco.mj_multiRay(model, data, origin, vec, groups, 1, h.base_body, gid, dist, None, n, 4.5)
            ranges = np.where(gid >= 0, dist, np.inf)
            if logger is not None:
                logger.log_scan(t, pose=pose, angles=angles, ranges=ranges)
        mujoco.mj_step(model, data, n_sub)
    if logger is not None:
        logger.log_event(float(data.time), "run ended")
        logger.close()
    return time.perf_counter() - t0, time.process_time() - c0


def synthetic_size(minutes: float, path: Path) -> tuple[float, float]:
    """Log a synthetic run of ``minutes`` with calls at 20 Hz; returns (bytes, wall s)."""
    from gpp_sim.map.costmap import Costmap
    from gpp_sim.map.maps import OccupancyMap
    from gpp_sim.observers.rerun_log import RerunLogger

    occ = OccupancyMap.load(ROOT / "maps" / "small.yaml")
    cm = Costmap.from_occupancy(occ)
    rng = np.random.default_rng(0)
    angles = np.linspace(0.0, 2 * math.pi, 360, endpoint=False)
    t0 = time.perf_counter()
    with RerunLogger(rrd_path=path) as lg:
        lg.log_static(occ, cm, FOOTPRINT)
        lg.log_plan(0.0, np.column_stack([np.linspace(1, 7, 2000), np.full(2000, 1.0), np.zeros(2000)]),
                    replan_index=0)
        steps = int(minutes * 60 * 20)
        for i in range(steps):
            t = i * 0.05
            # 0.2 m/s around a 2 m circle
            a = 0.1 * t
            pose = (4.0 + 2.0 * math.cos(a), 3.0 + 2.0 * math.sin(a), a + math.pi / 2)
            lg.log_state(t, pose=pose, cmd=(0.2, 0.1), meas=(0.2, 0.1), cross_track_error=0.01,
                         clearance=0.5, carrot=(pose[0], pose[1]))
            if i % 4 == 0:
                r = 1.0 + 2.0 * rng.random(360)
                r[rng.random(360) < 0.2] = np.inf
                lg.log_scan(t, pose=pose, angles=angles, ranges=r)
    return path.stat().st_size, time.perf_counter() - t0


def real_runs(repeat: int, tmp: Path) -> tuple[list[float], list[float], float]:
    """gpp_sim.sim.run on maps/small.yaml without and with logging; (ratios, cpu ratios, sim time)."""
    from gpp_sim.observers.rerun_log import RerunLogger
    from gpp_sim.sim import SimWorld, run

    world = SimWorld.from_map(ROOT / "maps" / "small.yaml")
    start, goal = (1.0, 1.0, 0.0), (6.5, 4.5, 1.57)
    run(world, start, goal)  # warm up
    ratios, cpu = [], []
    sim_time = 0.0
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        res = run(world, start, goal)
        t1, c1 = time.perf_counter(), time.process_time()
        logger = RerunLogger(rrd_path=tmp / "real.rrd")
        run(world, start, goal, logger=logger)
        logger.close()
        t2, c2 = time.perf_counter(), time.process_time()
        ratios.append((t2 - t1) / (t1 - t0))
        cpu.append((c2 - c1) / (c1 - c0))
        sim_time = res.sim_time_s
    return ratios, cpu, sim_time


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sim-time", type=float, default=120.0, help="simulated seconds per run")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--no-lidar", action="store_true", help="baseline without the 5 Hz lidar cast")
    ap.add_argument("--size-minutes", type=float, default=10.0)
    ap.add_argument("--real", action="store_true", help="also time gpp_sim.sim.run with and without logging")
    args = ap.parse_args()
    mujoco, occ, cm, model = setup()
    lidar = not args.no_lidar
    with tempfile.TemporaryDirectory() as tmp:
        rrd = Path(tmp) / "bench.rrd"
        loop(mujoco, model, occ, cm, 2.0, lidar=lidar, rrd=rrd)  # warm up (imports, first file)
        base, logged, ratio, cpu_ratio = [], [], [], []
        for _ in range(args.repeat):
            b, bc = loop(mujoco, model, occ, cm, args.sim_time, lidar=lidar, rrd=None)
            w, wc = loop(mujoco, model, occ, cm, args.sim_time, lidar=lidar, rrd=rrd)
            base.append(b)
            logged.append(w)
            ratio.append(w / b)
            cpu_ratio.append(wc / bc)
        size_run = rrd.stat().st_size
        size, wall = synthetic_size(args.size_minutes, Path(tmp) / "size.rrd")
        cli = Path(sys.executable).parent / "rerun"
        verify = "rerun CLI not found"
        if cli.exists():
            res = subprocess.run([str(cli), "rrd", "verify", str(Path(tmp) / "size.rrd")], capture_output=True,
                                 text=True, timeout=300)
            verify = "rrd verify ok" if res.returncode == 0 else f"rrd verify FAILED: {res.stderr.strip()[-200:]}"
        real = real_runs(args.repeat, Path(tmp)) if args.real else None
    fmt = lambda xs: f"median {statistics.median(xs):7.3f} s  min {min(xs):7.3f}  max {max(xs):7.3f}"
    print(f"stand-in loop: small world, {args.sim_time:g} s simulated, physics at {1 / model.opt.timestep:g} Hz, "
          f"20 Hz control, "
          f"lidar {'5 Hz' if lidar else 'off'}; {args.repeat} alternating runs")
    print(f"without logging  {fmt(base)}")
    print(f"with rerun .rrd  {fmt(logged)}   ({size_run / 1e6:.2f} MB)")
    print(f"ratio logged / baseline  median {statistics.median(ratio):.3f}  min {min(ratio):.3f}  "
          f"max {max(ratio):.3f}  (target <= 1.20)")
    print(f"ratio of process CPU time (steadier on a shared machine)  median {statistics.median(cpu_ratio):.3f}  "
          f"min {min(cpu_ratio):.3f}  max {max(cpu_ratio):.3f}")
    print(f"synthetic {args.size_minutes:g}-minute run (20 Hz calls, 5 Hz scans): {size / 1e6:.2f} MB, "
          f"logged in {wall:.2f} s; {verify}")
    if real is not None:
        r, c, st = real
        print(f"gpp_sim.sim.run, small map, {st:.1f} s simulated: ratio logged / plain wall median "
              f"{statistics.median(r):.3f} (min {min(r):.3f}, max {max(r):.3f}); CPU median {statistics.median(c):.3f}")


if __name__ == "__main__":
    main()
