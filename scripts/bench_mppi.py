"""One MPPI control cycle at main's FollowPath settings, beside baselines timed in the same process.

    python scripts/bench_mppi.py [--params NAV2.yaml] [--cycles N] [--batch-size B]

The controller (batch_size 2000, time_steps 56, iteration_count 1, regenerate_noises true, main's
eight critics; read from Nav2 main's bringup file when it is there) follows a plan down a 3 x 3 m
local cost map with walls and a box in it, its rollouts integrated by the commands it gives.
Each round times, alternately: one ``command`` call, which includes the cycle's noise draw
(2 x batch_size x time_steps float32 normals, the ziggurat of ``fill_normal``, on the calling
thread); one 50 ms control period of ``mj_step`` of the robot in a walled room (what the closed
loop spends on physics per cycle in a small world); the same noise draw alone ("noise draw",
its share of the cycle) and numpy's ``Generator.standard_normal`` drawing as much ("numpy draw",
the generator the controller used before). Prints median, p10-p90 and ratios. On a machine
shared with other work the wall-clock medians move with the load; "mppi cpu" is the calling
thread's CPU time in the cycle (``time.thread_time``), which the load moves far less.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from gpp_sim.map.costmap import Costmap, CostmapParams
from gpp_sim.map.grid import GridFrame
from gpp_sim.map.maps import OccupancyMap
from gpp_sim.nav.mppi import MPPIController, MPPIParams, fill_normal, rng_state

BRINGUP = Path(__file__).resolve().parents[1] / "../shared/anchors/nav2/nav2_bringup/params/nav2_params.yaml"


def main_params(path: Path | None) -> MPPIParams:
    """main's FollowPath block (clamped to the Burger) or, without the file, its values by hand."""
    if path is not None and path.is_file():
        import warnings

        from gpp_sim.nav.nav2_params import load_config
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            p = load_config(path).controller.params
        if isinstance(p, MPPIParams):
            return p
    return MPPIParams(batch_size=2000, time_steps=56, iteration_count=1, regenerate_noises=True)


def local_costmap() -> Costmap:
    """3 x 3 m at 0.05 m: two walls along x and a box, inflated as main's local cost map (0.70 m, 3.0)."""
    occ = np.zeros((60, 60), np.int8)
    occ[2, :] = occ[57, :] = 100
    occ[36:42, 36:42] = 100
    params = CostmapParams(robot_radius=0.22, inflation_radius=0.70, cost_scaling_factor=3.0)
    return Costmap.from_occupancy(occ, params, GridFrame(60, 60, 0.05, -1.5, -1.5))


def physics_period():
    """A function stepping the robot world by one 50 ms control period (and the world)."""
    import mujoco

    from gpp_sim.sim import SimWorld
    res = 0.05
    data = np.zeros((60, 100), np.int8)
    data[0, :] = data[-1, :] = data[:, 0] = data[:, -1] = 100
    world = SimWorld(OccupancyMap.from_array(data, resolution=res, source="bench room"))
    m = world.model
    d = mujoco.MjData(m)
    world.handles.set_pose(m, d, 1.0, 1.5, 0.0)
    n = int(round(0.05 / m.opt.timestep))
    return lambda: mujoco.mj_step(m, d, n)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--params", type=Path, default=BRINGUP, help="a Nav2 file whose FollowPath is MPPI")
    ap.add_argument("--cycles", type=int, default=200)
    ap.add_argument("--batch-size", type=int, default=None)
    args = ap.parse_args()
    p = main_params(args.params)
    if args.batch_size:
        p = replace(p, batch_size=args.batch_size)
    cm = local_costmap()
    xs = np.linspace(-1.2, 1.4, 53)
    plan = np.column_stack([xs, 0.15 * np.sin(2.0 * xs), np.zeros_like(xs)])
    ctrl = MPPIController(p)
    ctrl.reset(plan, cm)
    step = physics_period()
    rng = np.random.default_rng(0)
    state = rng_state(1)
    bufs = (np.empty((p.batch_size, p.time_steps), np.float32), np.empty((p.batch_size, p.time_steps), np.float32))

    def draw():     # the cycle's noise, as the controller draws it
        for b, std in zip(bufs, (p.vx_std, p.wz_std)):
            fill_normal(state, b, np.float32(std))

    def numpy_draw():
        for b, std in zip(bufs, (p.vx_std, p.wz_std)):
            rng.standard_normal(dtype=np.float32, out=b)
            b *= np.float32(std)

    def drive(n: int, record: bool):
        x, y, th, v, w = -1.2, 0.0, 0.0, 0.0, 0.0
        names = ("mppi", "physics", "noise draw", "numpy draw")
        ts = {k: [] for name in names for k in (name, name + " cpu")}
        for k in range(n):
            if x > 1.2:
                x, y, th = -1.2, 0.0, 0.0
            marks = [(time.perf_counter(), time.thread_time())]
            v, w = ctrl.command((x, y, th), (v, w), 0.05 * k)
            marks.append((time.perf_counter(), time.thread_time()))
            step()
            marks.append((time.perf_counter(), time.thread_time()))
            draw()
            marks.append((time.perf_counter(), time.thread_time()))
            numpy_draw()
            marks.append((time.perf_counter(), time.thread_time()))
            x, y, th = x + v * math.cos(th) * 0.05, y + v * math.sin(th) * 0.05, th + w * 0.05
            if record:
                for name, a, b in zip(names, marks, marks[1:]):
                    ts[name].append(b[0] - a[0])
                    ts[name + " cpu"].append(b[1] - a[1])
        return ts

    drive(5, False)                                   # compile / warm up
    ts = drive(args.cycles, True)

    def fmt(xs):
        q = np.percentile(np.asarray(xs) * 1e3, [10, 50, 90])
        return f"median {q[1]:7.2f} ms  p10 {q[0]:7.2f}  p90 {q[2]:7.2f}"

    print(f"MPPI batch_size {p.batch_size}, time_steps {p.time_steps}, iteration_count {p.iteration_count}, "
          f"regenerate_noises {p.regenerate_noises}, critics {len(p.critics)}; {args.cycles} cycles")
    for k, xs in ts.items():
        print(f"  {k:15s} {fmt(xs)}")
    for clock in ("", " cpu"):
        for k in ("physics", "noise draw", "numpy draw"):
            r = [a / b for a, b in zip(ts["mppi" + clock], ts[k + clock])]
            print(f"  ratio mppi{clock} / {k}{clock}: median {statistics.median(r):.2f}  "
                  f"p10 {np.percentile(r, 10):.2f}  p90 {np.percentile(r, 90):.2f}")


if __name__ == "__main__":
    main()
