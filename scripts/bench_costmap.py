"""Cost map build time as a ratio to one scipy Euclidean distance transform of the same grid.

    python scripts/bench_costmap.py [MAP.yaml] [--repeat N]

Both are timed alternately in the same process; prints median, min and max.
"""

from __future__ import annotations

import argparse
import statistics
import time

from scipy import ndimage

from gpp_sim.map.costmap import Costmap, CostmapParams
from gpp_sim.map.maps import OccupancyMap
from gpp_sim.resources import aws_hospital_map, map_for_script

DEFAULT = aws_hospital_map()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("map", nargs="?", default=str(DEFAULT))
    ap.add_argument("--repeat", type=int, default=21)
    args = ap.parse_args()
    args.map = map_for_script(args.map)
    occ = OccupancyMap.load(args.map)
    params = CostmapParams(robot_radius=0.105, inflation_radius=0.55, cost_scaling_factor=10.0)
    free = occ.data != 100
    edt, cm, ratio = [], [], []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        ndimage.distance_transform_edt(free)
        t1 = time.perf_counter()
        Costmap.from_occupancy(occ, params)
        t2 = time.perf_counter()
        edt.append(t1 - t0)
        cm.append(t2 - t1)
        ratio.append((t2 - t1) / (t1 - t0))
    fmt = lambda xs: f"median {statistics.median(xs) * 1e3:7.2f} ms  min {min(xs) * 1e3:7.2f}  max {max(xs) * 1e3:7.2f}"
    print(f"map {args.map}: {occ.width} x {occ.height} cells, {args.repeat} runs")
    print(f"scipy distance_transform_edt  {fmt(edt)}")
    print(f"Costmap.from_occupancy        {fmt(cm)}")
    print(f"ratio costmap / EDT           median {statistics.median(ratio):.2f}  min {min(ratio):.2f}  "
          f"max {max(ratio):.2f}  (target <= 2.0)")


if __name__ == "__main__":
    main()
