"""``gpp-sim plan``: plan one path on a map and report it (text, JSON, PNG)."""

from __future__ import annotations

import json
import math
from pathlib import Path

from ..errors import ConfigError, JobFailedError

HELP = "plan a global path from a start to a goal pose on a map"


def add_parser(subparsers) -> None:
    from .common import planner_names

    p = subparsers.add_parser("plan", help=HELP, description=HELP)
    p.add_argument("--map", required=True, help="ROS map YAML, MovingAI .map, or a project map name")
    p.add_argument("--start", required=True, nargs="+", type=float, metavar="V", help="X Y [YAW] (m, rad)")
    p.add_argument("--goal", required=True, nargs="+", type=float, metavar="V", help="X Y [YAW] (m, rad)")
    p.add_argument("--planner", help=f"{planner_names()} (default: the parameter file's planner, else gpp)")
    p.add_argument("--params", help="parameter YAML: a Nav2 nav2_params.yaml (planner_server, global_costmap) "
                                    "or a flat mapping of parameter names")
    p.add_argument("--resolution", type=float, help="cell size for MovingAI maps (default 1 m)")
    p.add_argument("--json", dest="json_out", help="write the plan JSON here ('-' for stdout)")
    p.add_argument("--png", dest="png_out", help="draw the path over the cost map into this PNG")
    p.set_defaults(execute=execute)


def _pose(values: list[float], what: str) -> tuple[float, ...]:
    if len(values) not in (2, 3):
        raise ConfigError(f"--{what} takes X Y [YAW], got {len(values)} numbers")
    if not all(math.isfinite(v) for v in values):
        raise ConfigError(f"--{what} {' '.join(f'{v:g}' for v in values)}: must be finite numbers")
    return tuple(values) if len(values) == 3 else (values[0], values[1], 0.0)


def point_robot_if_movingai(path: Path, config):
    """On a MovingAI ``.map`` the default cost map is a point robot's, unless the parameters size it."""
    import dataclasses

    cm = config.global_costmap
    if path.suffix.lower() == ".map" and not any(config.given("global_costmap", k)
                                                 for k in ("robot_radius", "footprint", "inflation_radius")):
        cm = dataclasses.replace(cm, robot_radius=0.0, inflation_radius=0.0)
    return cm


def costmap_for(path: Path, occ, config):
    """The cost map ``gpp-sim run`` makes its first plan on for these parameters (``plan``, ``bench``
    and ``info`` use it): :func:`gpp_sim.world.scene.planning_costmap` with ``perception`` from the
    parameters. A MovingAI ``.map`` is a grid benchmark: its own cells, a point robot by default."""
    from ..map.costmap import Costmap
    from ..world.scene import planning_costmap

    if path.suffix.lower() == ".map":
        return Costmap.from_occupancy(occ, point_robot_if_movingai(path, config))
    return planning_costmap(occ, config.world, config.global_costmap, perception=config.sim.navigator.perception)


def build(args) -> tuple:
    """Load the parameters, map, cost map and planner the arguments name (parameters read once)."""
    from ..map.maps import OccupancyMap
    from ..planner import make_planner
    from .common import check_planner_name, load_cli_config, resolve_map_arg

    config = load_cli_config(args.params)
    name = check_planner_name(args.planner) if args.planner else config.planner.name
    path = resolve_map_arg(args.map)
    occ = OccupancyMap.load(path, resolution=args.resolution)
    costmap = costmap_for(path, occ, config)
    planner = make_planner(name, config.planner.params)
    return occ, costmap, planner, config, name


def execute(args) -> int:
    from .common import output_path, say

    start, goal = _pose(args.start, "start"), _pose(args.goal, "goal")
    to_stdout = args.json_out == "-"
    json_path = output_path(args.json_out, "--json", example="plan.json", stdout_ok=True)
    png_path = output_path(args.png_out, "--png", suffixes=(".png",), example="plan.png")
    _, costmap, planner, config, name = build(args)
    from ..planner import Plan

    from ..nav.goal_tolerance import planner_goal

    used = planner_goal(costmap, config.planner, start, goal)
    if used != tuple(goal):
        say(f"goal ({goal[0]:g}, {goal[1]:g}) cannot be reached; planning to ({used[0]:.3f}, {used[1]:.3f}), "
            f"{math.hypot(used[0] - goal[0], used[1] - goal[1]):.3f} m away, within the planner's tolerance "
            f"{config.planner.tolerance:g} m", json_to_stdout=True)
    try:
        plan = planner.plan(costmap, start, used)
    except JobFailedError as exc:
        _write(args, json_path, png_path, Plan.failed(name, str(exc)), costmap, start, goal, used, planner.startup_s)
        raise
    _write(args, json_path, png_path, plan, costmap, start, goal, used, planner.startup_s)
    clearance = "n/a" if plan.min_clearance_m is None or not math.isfinite(plan.min_clearance_m) \
        else f"{plan.min_clearance_m:.3f} m"
    say(f"{plan.planner}: {plan.path_size} poses, {plan.path_length_m:.3f} m, "
        f"{plan.planning_time_s * 1e3:.2f} ms (kernel start-up {planner.startup_s * 1e3:.0f} ms, not included), "
        f"path clearance {clearance}", json_to_stdout=to_stdout)
    return 0


def plan_document(plan, goal, used, startup_s: float = 0.0) -> dict:
    """The plan JSON: ``path_clearance_m`` is the path's distance to the nearest lethal cell
    (``min_clearance_m`` is kept with the same value for readers of the first format);
    ``startup_s`` is numba compilation / cache loading, outside ``planning_time_s``."""
    doc = plan.to_dict()
    doc["path_clearance_m"] = doc.get("min_clearance_m")
    doc["goal"] = list(goal)
    doc["planned_goal"] = list(used)
    doc["startup_s"] = float(startup_s)
    return doc


def _write(args, json_path, png_path, plan, costmap, start, goal, used, startup_s: float) -> None:
    if args.json_out:
        text = json.dumps(plan_document(plan, goal, used, startup_s), indent=1)
        if args.json_out == "-":
            print(text)
        else:
            json_path.write_text(text + "\n", encoding="utf-8")
    if png_path is not None:
        draw_plan(costmap, [plan], png_path, start=start, goal=goal)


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
    from ..experiments.figures import save_figure

    return save_figure(fig, out)
