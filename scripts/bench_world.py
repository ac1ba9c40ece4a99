"""World benchmark: physics step rate and lidar scan cost of each world, full walls vs collision pool.

    .venv/bin/python scripts/bench_world.py [--maps aws_hospital nav2_warehouse willow_2010 hospital ...]
                                            [--repeat 5] [--steps 2000] [--poses 3] [--tiles 1 2 4]
                                            [--no-series]

Everything is measured in one process, interleaved per repeat so machine load hits
every variant alike. The baseline is the robot alone on a plane (models/turtlebot3_burger.xml
and a plane, visual geoms included). The pool's physics model holds no robot visual geoms
(they take part in nothing), so it is also compared with the robot's collision geoms
alone on a plane (``bare``): that ratio is the pool's own per-step cost. For each world the
robot drives an arc (0.2 m/s, 0.3 rad/s) from the map's home pose and spins in place
(1.5 rad/s) at ``--poses`` random poses 0.25-0.40 m from walls (within the pool radius,
out of reach) for ``--steps`` physics steps each, the same commands in every model:

- ``full``: the full-wall world (``collision_pool: false``), every wall box a geom;
- ``pool``: the collision-pool physics model (physics_pool.py), ``CollisionPool.update``
  called every control period (20 Hz) as the closed loop does, its cost included.

The size series tiles the AWS hospital map 1x1, 2x2 and 4x4 (1x, 4x, 16x the area).
Scans: one 360-ray ``Lidar.scan`` at the same poses against the full walls and
against the pool's ray model. Prints medians with the spread (min-max) over the
repeats and ratios to the plane. Targets (issue 14): pool step rate >= 0.9x the
plane on the AWS hospital, the Nav2 warehouse and willow_2010, and flat (within
10 %) across the size series.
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

from gpp_sim.map.grid import GridFrame  # noqa: E402
from gpp_sim.world.lidar import Lidar, LidarParams  # noqa: E402
from gpp_sim.map.maps import OccupancyMap  # noqa: E402
from gpp_sim.resources import extmaps_dir, maps_dir  # noqa: E402
from gpp_sim.world.robot import BURGER, RobotHandles  # noqa: E402
from gpp_sim.sim import SimWorld  # noqa: E402
from gpp_sim.world.scene import WorldParams, build_plane_model, home_pose, wall_mask  # noqa: E402

ROS = extmaps_dir() / "ros"
MAPS = {
    "aws_hospital": ROS / "aws_hospital" / "hospital.yaml",
    "nav2_warehouse": ROS / "nav2_warehouse" / "warehouse.yaml",
    "willow_2010": ROS / "willow_2010" / "willow-2010-02-18-0.10.yaml",
    "aws_small_house": ROS / "aws_small_house" / "map.yaml",
    "hospital": maps_dir() / "hospital.yaml",
    "corridors_1": maps_dir() / "corridors_1.yaml",
    "corridors_2": maps_dir() / "corridors_2.yaml",
    "small": maps_dir() / "small.yaml",
}
CONTROL_HZ = 20.0


def spread(xs, f="{:.4g}"):
    return (f"median {f.format(statistics.median(xs))} (min {f.format(min(xs))}, max {f.format(max(xs))}, "
            f"n {len(xs)})")


def tiled(occ: OccupancyMap, k: int) -> OccupancyMap:
    """The same building repeated k x k times (k^2 the area), side by side."""
    if k == 1:
        return occ
    data = np.tile(occ.data, (k, k))
    f = occ.frame
    frame = GridFrame(width=f.width * k, height=f.height * k, resolution=f.resolution,
                      origin_x=f.origin_x, origin_y=f.origin_y)
    return OccupancyMap(data=data, frame=frame, source=f"{occ.source} tiled {k}x{k}", mode=occ.mode,
                        occupied_thresh=occ.occupied_thresh, free_thresh=occ.free_thresh)


def drive_rate(model, pose, steps: int, world=None, cmd=(0.2, 0.3)) -> float:
    """Physics steps per second of the robot driving ``cmd`` (v, w) from ``pose`` (``world``'s pool
    refilled at 20 Hz)."""
    pool = None if world is None else world.pool
    data = mujoco.MjData(model)
    h = RobotHandles.from_model(model)
    h.set_pose(model, data, *pose)
    h.set_wheel_speeds(data, *BURGER.wheel_speeds(*cmd))
    n_sub = int(round(1.0 / (CONTROL_HZ * model.opt.timestep)))
    if pool is not None:
        world.prepare_pool(n_sub * model.opt.timestep)
        pool.update(data)
    mujoco.mj_step(model, data, 50)
    t0 = time.perf_counter()
    for _ in range(steps // n_sub):
        if pool is not None:
            pool.update(data)
        mujoco.mj_step(model, data, n_sub)
    return (steps // n_sub) * n_sub / (time.perf_counter() - t0)


def scan_ms(model, pose, scene, scans: int = 30) -> float:
    data = mujoco.MjData(model)
    RobotHandles.from_model(model).set_pose(model, data, *pose)
    lidar = Lidar(model, LidarParams(), scene=scene)
    lidar.scan(data)
    t0 = time.perf_counter()
    for _ in range(scans):
        lidar.scan(data)
    return 1e3 * (time.perf_counter() - t0) / scans


def poses_for(occ: OccupancyMap, n: int) -> list:
    """(pose, (v, w)): an arc from the home pose, and spins in place at ``n`` seeded poses 0.25-0.40 m
    from the nearest wall cell (near walls, no contact: the robot's reach is 0.124 m)."""
    from scipy import ndimage

    free = ~wall_mask(occ, WorldParams())
    dist = ndimage.distance_transform_edt(free) * occ.resolution
    rr, cc = np.nonzero((dist >= 0.25) & (dist <= 0.40))
    rng = np.random.default_rng(3)
    out = [(home_pose(occ), (0.2, 0.3))]
    for k in rng.choice(len(rr), size=min(n, len(rr)), replace=False):
        x, y = occ.frame.cell_to_world(int(rr[k]), int(cc[k]))
        out.append(((float(x), float(y), float(rng.uniform(-np.pi, np.pi))), (0.0, 1.5)))
    return out


def bench(label: str, occ: OccupancyMap, plane, args, rows: list) -> None:
    plane, bare = plane
    t0 = time.perf_counter()
    pooled = SimWorld(occ)
    t_pool = time.perf_counter() - t0
    full = SimWorld(occ, pool_params=_no_pool())
    poses = poses_for(occ, args.poses)
    pool = pooled.pool
    rates = {(case, kind): [] for case in ("home", "near") for kind in ("plane", "bare", "full", "pool")}
    for _ in range(args.repeat):
        for case, sel in (("home", poses[:1]), ("near", poses[1:])):
            if not sel:
                continue
            for kind, model, p in (("plane", plane, None), ("bare", bare, None), ("full", full.model, None),
                                   ("pool", pooled.model, pooled)):
                rates[case, kind].append(statistics.mean(drive_rate(model, q, args.steps, p, cmd=c) for q, c in sel))
    sf = [scan_ms(full.model, q, None) for q, _ in poses]
    sp = [scan_ms(pooled.model, q, pool.ray_target) for q, _ in poses]
    walls = len(pool.walls)
    print(f"{label}: {occ.width} x {occ.height} cells at {occ.resolution} m; {walls} wall boxes; "
          f"SimWorld build with pool {t_pool:.2f} s; physics model {pooled.model.ngeom} geoms "
          f"({pool.contact.size} contact slots, radius {pool.contact.radius:g} m), ray model "
          f"{pool.rays.size} slots (radius {pool.rays.radius:g} m); full world {full.model.ngeom} geoms")
    out = [label, walls]
    for case, what in (("home", "arc from the home pose"), ("near", f"spins {len(poses) - 1} poses near walls")):
        if not rates[case, "plane"]:
            out += [float("nan")] * 3
            continue
        pl = rates[case, "plane"]
        rf = [f / p for f, p in zip(rates[case, "full"], pl)]
        rp = [g / p for g, p in zip(rates[case, "pool"], pl)]
        pf = [g / f for g, f in zip(rates[case, "pool"], rates[case, "full"])]
        pb = [g / b for g, b in zip(rates[case, "pool"], rates[case, "bare"])]
        print(f"  {what}: steps/s plane {spread(pl, '{:.0f}')}; robot collision geoms alone "
              f"{spread(rates[case, 'bare'], '{:.0f}')}")
        print(f"    full {spread(rates[case, 'full'], '{:.0f}')}  ratio to plane {spread(rf, '{:.3f}')}")
        print(f"    pool {spread(rates[case, 'pool'], '{:.0f}')}  ratio to plane {spread(rp, '{:.3f}')}  "
              f"pool/full {statistics.median(pf):.2f}  pool/bare robot {statistics.median(pb):.3f}")
        out += [statistics.median(rf), statistics.median(rp), statistics.median(pf)]
    print(f"  scan ms full {statistics.median(sf):.3f}  pool {statistics.median(sp):.3f}  "
          f"(median over {len(poses)} poses)")
    rows.append((*out, statistics.median(sf), statistics.median(sp)))


def _bare_plane_model():
    """The robot's collision geoms alone on a plane (the pool's physics model drops the visuals too)."""
    from gpp_sim.world.physics_pool import _drop_visual_geoms
    from gpp_sim.world.scene import plane_world_xml

    spec = mujoco.MjSpec.from_string(plane_world_xml())
    _drop_visual_geoms(spec)
    return spec.compile()


def _no_pool():
    from gpp_sim.world.physics_pool import PoolParams

    return PoolParams(collision_pool=False)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--maps", nargs="+", default=list(MAPS), help=f"map names ({', '.join(MAPS)}) or YAML paths")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--poses", type=int, default=3, help="random free start poses besides the home pose")
    ap.add_argument("--tiles", nargs="+", type=int, default=[1, 2, 4], help="size series: k x k copies of AWS hospital")
    ap.add_argument("--no-series", action="store_true")
    args = ap.parse_args(argv)
    plane = (build_plane_model(), _bare_plane_model())
    rows: list = []
    for name in args.maps:
        path = MAPS.get(name, Path(name))
        if not path.is_file():
            print(f"{name}: map {path} not found, skipped (the ROS maps live in ../shared/extmaps)")
            continue
        bench(name, OccupancyMap.load(path), plane, args, rows)
    series: list = []
    if not args.no_series and MAPS["aws_hospital"].is_file():
        base = OccupancyMap.load(MAPS["aws_hospital"])
        for k in args.tiles:
            bench(f"aws_hospital x{k * k} ({k}x{k})", tiled(base, k), plane, args, series)
    print("\nsummary: median ratio of steps/s to the robot alone on a plane (same commands), scan ms")
    print(f"  {'world':28s} {'walls':>6s} {'home full':>9s} {'home pool':>9s} {'near full':>9s} {'near pool':>9s} "
          f"{'near pool/full':>14s} {'scan full':>9s} {'scan pool':>9s}")
    for label, walls, hf, hp, _, nf, np_, npf, sf, sp in rows + series:
        print(f"  {label:28s} {walls:6d} {hf:9.3f} {hp:9.3f} {nf:9.3f} {np_:9.3f} {npf:14.2f} {sf:9.3f} {sp:9.3f}")
    targets = [r for r in rows if r[0] in ("aws_hospital", "nav2_warehouse", "willow_2010")]
    if targets:
        ok = all(r[3] >= 0.9 for r in targets)
        print(f"target: pool >= 0.9x plane (arc from the home pose) on AWS hospital, Nav2 warehouse, willow_2010: "
              f"{'PASS' if ok else 'FAIL'} ({', '.join(f'{r[0]} {r[3]:.3f}' for r in targets)})")
    if len(series) > 1:
        for col, what in ((3, "home arc"), (6, "near-wall spins")):
            vals = [r[col] for r in series]
            flat = (max(vals) - min(vals)) / max(vals)
            print(f"size series ({what}) pool ratios {', '.join(f'{v:.3f}' for v in vals)}: spread "
                  f"{100 * flat:.1f} % (target <= 10 %: {'PASS' if flat <= 0.10 else 'FAIL'}); full-wall ratios "
                  f"{', '.join(f'{r[col - 1]:.3f}' for r in series)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
