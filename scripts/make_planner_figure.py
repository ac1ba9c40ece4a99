#!/usr/bin/env python3
"""Make docs/img/planner_hospital.png with the tool itself: the AWS hospital cost map, the cells
settled by gpp's forward (green) and backward (purple) searches, the meeting cell, and the gpp
and navfn paths.  Usage: python scripts/make_planner_figure.py [--out docs/img/planner_hospital.png]"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from gpp_sim.resources import aws_hospital_map

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def main() -> int:
    from gpp_sim.cli.plan import draw_plan
    from gpp_sim.map.costmap import Costmap, CostmapParams
    from gpp_sim.map.maps import OccupancyMap
    from gpp_sim.planner import make_planner

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--map", default=str(aws_hospital_map()))
    ap.add_argument("--start", nargs=2, type=float, default=(2.0, -28.0))
    ap.add_argument("--goal", nargs=2, type=float, default=(-5.0, 18.0))
    ap.add_argument("--out", default=str(ROOT / "docs" / "img" / "planner_hospital.png"))
    args = ap.parse_args()
    cm = Costmap.from_occupancy(OccupancyMap.load(args.map), CostmapParams())
    gpp, navfn = make_planner("gpp"), make_planner("navfn")
    start, goal = tuple(args.start) + (1.57,), tuple(args.goal) + (0.0,)
    gpp.plan(cm, start, goal)
    navfn.plan(cm, start, goal)                      # warm: compile + cost-map cache
    plans = [gpp.plan(cm, start, goal)]
    pots = gpp.last_potentials()
    fwd = np.where(pots["forward_settled"], 1.0, np.nan)
    bwd = np.where(pots["backward_settled"], 1.0, np.nan)
    plans.append(navfn.plan(cm, start, goal))
    d = plans[0].diagnostics
    title = (f"gpp: forward {d['expanded_forward']} + backward {d['expanded_backward']} cells settled "
             f"(green / purple), meeting cell o;\nnavfn settled {plans[1].diagnostics['expanded_backward']} cells")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    draw_plan(cm, plans, out, start=start, goal=goal, potentials=[(fwd, "Greens"), (bwd, "Purples")], title=title)
    print(out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
