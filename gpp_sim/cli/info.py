"""``gpp-sim info``: map size, resolution, origin, occupancy fractions and cost-map statistics."""

from __future__ import annotations

import json
import sys

from ..map.costmap import Costmap, CostmapParams
from ..map.maps import OccupancyMap
from .common import load_cli_config, resolve_map_arg

HELP = ("describe a map: size, resolution, origin, free / occupied / unknown fractions, cost-map statistics, "
        "what the planner sees and what the world builds")


def add_parser(sub) -> None:
    p = sub.add_parser("info", help=HELP, description=HELP)
    p.add_argument("--map", required=True, help="ROS map YAML, MovingAI .map, or a project map name")
    p.add_argument("--params", help="parameter YAML (Nav2 or flat): prints every parameter used, by its path in "
                                    "the file, with the value used, and every key reported with the reason")
    p.add_argument("--resolution", type=float, help="cell size for MovingAI maps (default 1 m)")
    p.add_argument("--json", action="store_true", help="print JSON instead of text")
    p.set_defaults(execute=execute)


def describe(occ: OccupancyMap, params: CostmapParams) -> dict:
    cm = Costmap.from_occupancy(occ, params)
    fr = occ.fractions()
    return {
        "map": occ.source,
        "width": occ.width,
        "height": occ.height,
        "resolution": occ.resolution,
        "origin": list(occ.origin),
        "size_m": list(occ.frame.size_m),
        "free": fr["free"],
        "occupied": fr["occupied"],
        "unknown": fr["unknown"],
        "costmap": cm.stats(),
    }


def describe_sim(occ: OccupancyMap, config) -> dict:
    """What ``plan`` / ``run`` plan on (``planner``: the cost map of the first plan, with the
    parameters' ``perception``) and what the world builds (``world``: its cells and its truth's
    cost-map statistics), from one wall cover."""
    from ..world.scene import planning_costmap, sim_costmap, wall_rects, world_cells

    w, cp = config.world, config.global_costmap
    rects = wall_rects(occ, w, cp)
    perception = config.sim.navigator.perception
    planner = planning_costmap(occ, w, cp, perception=perception, rects=rects)
    return {"planner": {"perception": perception, "allow_unknown": config.planner.params.allow_unknown,
                        "costmap": planner.stats()},
            "world": {**world_cells(occ, w, cp, rects=rects), "costmap": sim_costmap(occ, w, cp, rects=rects).stats()}}


def _costs(c: dict) -> str:
    return (f"lethal {c['lethal']:.4f}  inscribed {c['inscribed']:.4f}  inflated {c['inflated']:.4f}  "
            f"free {c['free']:.4f}  no-information {c['no_information']:.4f}")


def execute(args) -> int:
    from .plan import point_robot_if_movingai

    config = load_cli_config(args.params)
    path = resolve_map_arg(args.map)
    occ = OccupancyMap.load(path, resolution=args.resolution)
    info = describe(occ, point_robot_if_movingai(path, config))
    if path.suffix.lower() != ".map":          # a MovingAI map is a grid benchmark: no world of its own here
        info.update(describe_sim(occ, config))
    info.update(footprints=config.footprints(), config=dict(config.config),
                parameter_warnings=list(config.parameter_warnings))
    if args.json:
        json.dump(info, sys.stdout, indent=2)
        print()
        return 0
    c = info["costmap"]
    print(f"map         {info['map']}")
    print(f"size        {info['width']} x {info['height']} cells, {info['size_m'][0]:.2f} x {info['size_m'][1]:.2f} m")
    print(f"resolution  {info['resolution']} m/cell")
    print(f"origin      [{', '.join(f'{v:g}' for v in info['origin'])}]")
    print(f"cells       free {info['free']:.4f}  occupied {info['occupied']:.4f}  unknown {info['unknown']:.4f}")
    print(f"cost map    {_costs(c)}")
    if "world" in info:
        pl, wd = info["planner"], info["world"]
        print(f"planner map {_costs(pl['costmap'])}  (perception {str(pl['perception']).lower()}, "
              f"allow_unknown {str(pl['allow_unknown']).lower()})")
        print(f"world map   {_costs(wd['costmap'])}")
        print(f"world       {wd['wall_boxes']} wall boxes over {wd['solid_cells']} cells; unknown {wd['unknown']}: "
              f"{wd['unknown_cells']} unknown cells, {wd['unknown_built_wall']} built as walls, "
              f"{wd['unknown_built_free']} built free, of them {wd['unknown_specks_cells']} cells in "
              f"{wd['unknown_specks_clusters']} unknown specks (<= {wd['unknown_speck_max_area']:g} m^2, "
              f"free within {wd['unknown_speck_clearance']:g} m)")
    print(f"radii       inscribed {c['inscribed_radius_m']:.3f} m, circumscribed {c['circumscribed_radius_m']:.3f} m "
          f"(cost {c['circumscribed_cost']})")
    print(f"planner     {info['footprints']['planner']}")
    print(f"controller  {info['footprints']['controller']}")
    print(f"parameters  {len(info['config'])} used, {len(info['parameter_warnings'])} reported "
          f"({args.params or 'no file: the defaults, under the paths of Nav2 bringup nav2_params.yaml'})")
    for path, value in info["config"].items():
        print(f"  {path}: {json.dumps(value)}")
    for w in info["parameter_warnings"]:
        print(f"  ! {w['path']}: {w['message']}")
    return 0
