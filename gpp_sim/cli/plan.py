"""``gpp-sim plan``: plan one path on a map and report it (text, JSON, PNG)."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from ..errors import ConfigError, InputError, JobFailedError

HELP = "plan a global path from a start to a goal pose on a map"


def add_parser(subparsers) -> None:
    p = subparsers.add_parser("plan", help=HELP, description=HELP)
    p.add_argument("--map", required=True, help="ROS map YAML or MovingAI .map")
    p.add_argument("--start", required=True, nargs="+", type=float, metavar="V", help="X Y [YAW] (m, rad)")
    p.add_argument("--goal", required=True, nargs="+", type=float, metavar="V", help="X Y [YAW] (m, rad)")
    p.add_argument("--planner", default="gpp", help="gpp, astar-pf, relaxed-astar, navfn, global-planner or wavefront")
    p.add_argument("--params", help="parameter YAML (cost map and planner names, flat or nested)")
    p.add_argument("--resolution", type=float, help="cell size for MovingAI maps (default 1 m)")
    p.add_argument("--json", dest="json_out", help="write the plan JSON here ('-' for stdout)")
    p.add_argument("--png", dest="png_out", help="draw the path over the cost map into this PNG")
    p.set_defaults(execute=execute)


def _pose(values: list[float], what: str) -> tuple[float, ...]:
    if len(values) not in (2, 3):
        raise ConfigError(f"--{what} takes X Y [YAW], got {len(values)} numbers")
    return tuple(values) if len(values) == 3 else (values[0], values[1], 0.0)


def build(args) -> tuple:
    """Load the map, cost map and planner the arguments name."""
    from ..config import load_params
    from ..costmap import Costmap, CostmapParams
    from ..maps import OccupancyMap
    from ..planner import PlannerParams, make_planner
    from ..resources import resolve_map

    values = load_params(args.params)
    src = args.params or "parameters"
    path = resolve_map(args.map)
    occ = OccupancyMap.load(path, resolution=args.resolution)
    if path.suffix.lower() == ".map" and not any(k in values for k in ("robot_radius", "footprint",
                                                                        "inflation_radius")):
        values = {**values, "robot_radius": 0.0, "inflation_radius": 0.0}   # MovingAI: point robot
    costmap = Costmap.from_occupancy(occ, CostmapParams.from_mapping(values, source=src))
    planner = make_planner(args.planner, PlannerParams.from_mapping(values, source=src))
    return occ, costmap, planner


def execute(args) -> int:
    start, goal = _pose(args.start, "start"), _pose(args.goal, "goal")
    _, costmap, planner = build(args)
    from ..planner import Plan

    try:
        plan = planner.plan(costmap, start, goal)
    except JobFailedError as exc:
        _write(args, Plan.failed(args.planner, str(exc)), costmap, start, goal, planner.startup_s)
        raise
    _write(args, plan, costmap, start, goal, planner.startup_s)
    clearance = "n/a" if plan.min_clearance_m is None or not math.isfinite(plan.min_clearance_m) \
        else f"{plan.min_clearance_m:.3f} m"
    print(f"{plan.planner}: {plan.path_size} poses, {plan.path_length_m:.3f} m, "
          f"{plan.planning_time_s * 1e3:.2f} ms (kernel start-up {planner.startup_s * 1e3:.0f} ms, not included), "
          f"min clearance {clearance}", file=sys.stderr if args.json_out == "-" else sys.stdout)
    return 0


def _write(args, plan, costmap, start, goal, startup_s: float) -> None:
    if args.json_out:
        doc = plan.to_dict()
        doc["startup_s"] = float(startup_s)        # numba compile / cache load, outside planning_time_s
        text = json.dumps(doc, indent=1)
        if args.json_out == "-":
            print(text)
        else:
            _checked_path(args.json_out, "--json").write_text(text + "\n", encoding="utf-8")
    if args.png_out:
        draw_plan(costmap, [plan], _checked_path(args.png_out, "--png"), start=start, goal=goal)


def _checked_path(value: str, option: str) -> Path:
    p = Path(value)
    if p.parent and not p.parent.exists():
        try:
            p.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise InputError(f"{option} {value}: cannot create folder ({exc.strerror or exc})") from None
    return p


def draw_plan(costmap, plans, out: Path, *, start=None, goal=None, potentials=None, title=None) -> Path:
    """PNG of the cost map (grey levels), optional potential overlay, and the plans' paths."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    f = costmap.frame
    extent = (f.origin_x, f.origin_x + f.width * f.resolution, f.origin_y, f.origin_y + f.height * f.resolution)
    aspect = f.height / max(f.width, 1)
    fig, ax = plt.subplots(figsize=(8, max(3.0, min(12.0, 8 * aspect))), dpi=110)
    shown = costmap.cost.astype(float)
    shown[costmap.cost == 255] = 60        # unknown in light grey
    ax.imshow(shown, origin="lower", cmap="gray_r", vmin=0, vmax=260, extent=extent, interpolation="nearest")
    if potentials is not None:
        for key, cmap in potentials:
            data = np.ma.masked_invalid(np.where(np.isfinite(key), key, np.nan))
            ax.imshow(data, origin="lower", cmap=cmap, alpha=0.35, vmin=0.0, vmax=1.6, extent=extent,
                      interpolation="nearest")
    colours = ["tab:red", "tab:blue", "tab:green", "tab:orange", "tab:purple"]
    for k, plan in enumerate(plans):
        if len(plan.poses):
            ax.plot(plan.poses[:, 0], plan.poses[:, 1], "-", color=colours[k % len(colours)], lw=1.4,
                    label=f"{plan.planner}: {plan.path_length_m:.2f} m, {plan.planning_time_s * 1e3:.1f} ms")
            mc = plan.diagnostics.get("meeting_cell")
            if mc is not None and plan.planner == "gpp" and len(plan.poses) > 2:
                mx, my = f.cell_to_world(*mc)
                ax.plot([mx], [my], "o", ms=6, mfc="none", mec=colours[k % len(colours)])
    if start is not None:
        ax.plot([start[0]], [start[1]], "g^", ms=8, label="start")
    if goal is not None:
        ax.plot([goal[0]], [goal[1]], "r*", ms=10, label="goal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    if title:
        ax.set_title(title)
    ax.legend(loc="upper right", fontsize=7)
    fig.tight_layout()
    try:
        fig.savefig(out)
    except OSError as exc:
        raise InputError(f"--png {out}: cannot write ({exc.strerror or exc})") from None
    finally:
        plt.close(fig)
    return out
