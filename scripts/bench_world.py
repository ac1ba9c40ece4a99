"""World benchmark on the AWS hospital map: wall geoms, build time, step rate and lidar scan cost.

    .venv/bin/python scripts/bench_world.py [--map ../shared/extmaps/ros/aws_hospital/hospital.yaml]
                                            [--repeat 7] [--steps 2000] [--scans 300]

Baselines are measured in the same run: the step rate is compared with the robot
alone on a plane, the scan time with a scan on that plane. Prints medians with
the spread (min-max) over the repeats. Targets (issue 5): at most 1,500 wall
geoms, build under 1 s, world step rate at least 30 % of the plane's, a scan
under 2 ms.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from gpp_sim.lidar import Lidar, LidarParams  # noqa: E402
from gpp_sim.maps import OccupancyMap  # noqa: E402
from gpp_sim.robot import BURGER, RobotHandles  # noqa: E402
from gpp_sim.world import (WorldParams, allowed_mask, build_plane_model, build_world_model, cover_rectangles,  # noqa: E402
                           home_pose, tolerance_cells, wall_geom_ids, wall_mask)
from gpp_sim.resources import aws_hospital_map

DEFAULT_MAP = aws_hospital_map()


def spread(xs):
    return f"median {statistics.median(xs):.4g} (min {min(xs):.4g}, max {max(xs):.4g}, n {len(xs)})"


def step_rate(model, steps: int) -> float:
    data = mujoco.MjData(model)
    h = RobotHandles.from_model(model)
    mujoco.mj_forward(model, data)
    h.set_wheel_speeds(data, *BURGER.wheel_speeds(0.2, 0.3))
    for _ in range(50):
        mujoco.mj_step(model, data)
    t0 = time.perf_counter()
    for _ in range(steps):
        mujoco.mj_step(model, data)
    return steps / (time.perf_counter() - t0)


def scan_times(model, scans: int) -> list[float]:
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    lidar = Lidar(model, LidarParams())
    lidar.scan(data)
    out = []
    for _ in range(scans):
        t0 = time.perf_counter()
        lidar.scan(data)
        out.append(time.perf_counter() - t0)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--map", type=Path, default=DEFAULT_MAP)
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--scans", type=int, default=300)
    args = ap.parse_args(argv)
    if not args.map.is_file():
        print(f"map {args.map} not found (the AWS hospital map lives in ../shared/extmaps)", file=sys.stderr)
        return 2
    occ = OccupancyMap.load(args.map)
    params = WorldParams()
    start = home_pose(occ, params)

    t0 = time.perf_counter()
    world = build_world_model(occ, params, start=start)
    cold = time.perf_counter() - t0
    builds = []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        build_world_model(occ, params, start=start)
        builds.append(time.perf_counter() - t0)
    exact = build_world_model(occ, WorldParams(wall_tolerance=0.0), start=start)
    plane = build_plane_model(start=start)

    walls = len(wall_geom_ids(world))
    wall = wall_mask(occ, params)
    covered = np.zeros_like(wall)
    for r0, c0, r1, c1 in cover_rectangles(wall, allowed_mask(wall, tolerance_cells(occ.resolution, params))):
        covered[r0:r1, c0:c1] = True
    print(f"map           {args.map.name}: {occ.width} x {occ.height} cells at {occ.resolution} m, "
          f"{int(occ.occupied_mask().sum())} occupied cells")
    print(f"wall geoms    {walls} (wall_tolerance {params.wall_tolerance} m); exact-cell cover "
          f"{len(wall_geom_ids(exact))}; target <= 1500: {'PASS' if walls <= 1500 else 'FAIL'}")
    print(f"              free cells walled over {int((covered & ~wall).sum())} of {int((~wall).sum())} "
          f"(all within {tolerance_cells(occ.resolution, params)} cell of a wall cell)")
    print(f"build (s)     first in process {cold:.3f} (numba cache load, imports); then {spread(builds)}; "
          f"target < 1 s: {'PASS' if statistics.median(builds) < 1.0 else 'FAIL'}")

    world_rates, plane_rates, exact_rates, ratios, exact_ratios = [], [], [], [], []
    for _ in range(args.repeat):  # interleaved so machine load hits all alike
        p = step_rate(plane, args.steps)
        w = step_rate(world, args.steps)
        e = step_rate(exact, args.steps)
        plane_rates.append(p)
        world_rates.append(w)
        exact_rates.append(e)
        ratios.append(w / p)
        exact_ratios.append(e / p)
    print(f"steps/s plane {spread(plane_rates)}")
    print(f"steps/s world {spread(world_rates)}")
    print(f"steps/s exact-cell world {spread(exact_rates)}")
    print(f"ratio world/plane {spread(ratios)}; target >= 0.30: "
          f"{'PASS' if statistics.median(ratios) >= 0.30 else 'FAIL'}")
    print(f"ratio exact-cell world/plane {spread(exact_ratios)}")

    ws = [1e3 * t for t in scan_times(world, args.scans)]
    ps = [1e3 * t for t in scan_times(plane, args.scans)]
    print(f"scan ms world {spread(ws)}")
    print(f"scan ms plane {spread(ps)}; ratio world/plane {statistics.median(ws) / statistics.median(ps):.3g}; "
          f"target < 2 ms: {'PASS' if statistics.median(ws) < 2.0 else 'FAIL'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
