"""Cost per control tick of the controller-server parts, beside main's collision check in the same process.

    python scripts/bench_controller_server.py [MAP.yaml] [--poses 2000] [--repeat 15]

Times, on the AWS hospital cost map (inflation 0.55 m, robot_radius 0.105, the Burger's polygon),
RPP's collision check of Nav2 (``gpp_sim.nav.navigator.collision_ahead``: the footprint's edge cells at
the current and every projected pose) against main's check before it (the centre cell of each
projected pose, forward commands only; reproduced below as the baseline) on the same random free
poses and commands (v 0.22 m/s, |w| <= 1 rad/s, 1 s, carrot 0.3 m), then one goal-checker,
progress-checker, velocity-smoother and path-handler call each. Prints microseconds per call and
the new / old ratio: median, min and max over the repeats.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import numpy as np

from gpp_sim.nav.checkers import ProgressChecker
from gpp_sim.map.costmap import INSCRIBED, NO_INFORMATION, Costmap, CostmapParams, TB3_BURGER_FOOTPRINT
from gpp_sim.nav.goal_checkers import SimpleGoalChecker
from gpp_sim.kernels import njit
from gpp_sim.map.maps import OccupancyMap
from gpp_sim.nav.navigator import collision_ahead
from gpp_sim.nav.path_handler import PathHandler
from gpp_sim.resources import aws_hospital_map, map_for_script
from gpp_sim.nav.velocity_smoother import VelocitySmoother


@njit(cache=True)
def _main_centre_cell_check(cost, ox, oy, res, x, y, th, v, w, horizon_m, max_time):
    """Main's (bd2200a) forward check: the centre cell of each cell-sized step, INSCRIBED or LETHAL."""
    h, wd = cost.shape
    dt = res / abs(v)
    t = 0.0
    while True:
        t += dt
        if t > max_time or abs(v) * t > horizon_m + 1e-9:
            return False
        x += v * math.cos(th) * dt
        y += v * math.sin(th) * dt
        th += w * dt
        c = int(math.floor((x - ox) / res))
        r = int(math.floor((y - oy) / res))
        if 0 <= r < h and 0 <= c < wd and INSCRIBED <= cost[r, c] < NO_INFORMATION:
            return True


def per_call_us(fn, n: int) -> float:
    t0 = time.perf_counter()
    fn()
    return (time.perf_counter() - t0) / n * 1e6


def spread(xs) -> str:
    return f"median {statistics.median(xs):8.2f}  min {min(xs):8.2f}  max {max(xs):8.2f}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("map", nargs="?", default=str(aws_hospital_map()))
    ap.add_argument("--poses", type=int, default=2000)
    ap.add_argument("--repeat", type=int, default=15)
    args = ap.parse_args()
    occ = OccupancyMap.load(map_for_script(args.map))
    cm = Costmap.from_occupancy(occ, CostmapParams(robot_radius=0.105, inflation_radius=0.55))
    f = cm.frame
    rng = np.random.default_rng(1)
    free_r, free_c = np.nonzero(cm.cost < 128)
    pick = rng.choice(len(free_r), args.poses)
    xs, ys = f.cell_to_world(free_r[pick], free_c[pick])
    poses = np.column_stack([xs, ys, rng.uniform(-math.pi, math.pi, args.poses)])
    ws = rng.uniform(-1.0, 1.0, args.poses)
    fp = np.asarray(TB3_BURGER_FOOTPRINT, dtype=np.float64)
    cost, ox, oy, res = cm.cost, float(f.origin_x), float(f.origin_y), float(f.resolution)

    def old():
        for p, w in zip(poses, ws):
            _main_centre_cell_check(cost, ox, oy, res, p[0], p[1], p[2], 0.22, w, 0.3, 1.0)

    def new():
        for p, w in zip(poses, ws):
            collision_ahead(cm, p, 0.22, w, 0.3, 1.0, fp)

    gc, pc, sm = SimpleGoalChecker(), ProgressChecker((0.0, 0.0), radius=0.5, allowance=10.0), VelocitySmoother()
    ph = PathHandler(costmap_extent=1.5)
    plan = np.column_stack([np.arange(0.0, 30.0, 0.05), np.zeros(600), np.zeros(600)])

    def checkers():
        for i, p in enumerate(poses):
            gc.is_goal_reached(p, (0.0, 0.0, 0.0), (0.2, 0.1), 5.0)
            pc.update(i * 0.05, p)

    def smoother():
        for i in range(len(poses)):
            sm.command((0.2, ws[i]), i * 0.05)
            sm.update(i * 0.05, (0.2, ws[i]))

    def handler():
        ph.set_plan(plan)
        for i in range(len(poses)):
            ph.prune((i * 0.01, 0.02, 0.0))

    old(), new(), checkers(), smoother(), handler()      # compile and warm
    n = len(poses)
    t_old, t_new, ratio, t_chk, t_sm, t_ph = [], [], [], [], [], []
    for _ in range(args.repeat):
        a, b = per_call_us(old, n), per_call_us(new, n)
        t_old.append(a)
        t_new.append(b)
        ratio.append(b / a)
        t_chk.append(per_call_us(checkers, n))
        t_sm.append(per_call_us(smoother, n))
        t_ph.append(per_call_us(handler, n))
    print(f"map {args.map}, {n} poses x {args.repeat} repeats; microseconds per call")
    print(f"main's centre-cell check        {spread(t_old)}")
    print(f"Nav2 RPP footprint check        {spread(t_new)}")
    print(f"ratio new / main                {spread(ratio)}")
    print(f"goal + progress checker         {spread(t_chk)}")
    print(f"velocity smoother (command+tick) {spread(t_sm)}")
    print(f"path handler prune (600 poses)  {spread(t_ph)}")


if __name__ == "__main__":
    main()
