"""``gpp-sim world``: extrude a map into a MuJoCo world (wall boxes, floor, lights, cameras, robot)."""

from __future__ import annotations

import math
import time
from pathlib import Path

from ..errors import ConfigError
from ..map.maps import OccupancyMap
from ..resources import worlds_dir
from ..world.scene import UNKNOWN_POLICIES, WorldParams, load_world, write_world
from .common import resolve_map_arg

HELP = "build a MuJoCo world (MJCF: wall boxes, floor, lights, cameras, robot) from a map"
#: Default folder when ./worlds is the project's own (tracked) worlds folder.
OWN_WORLDS_FALLBACK = Path("gpp_sim_worlds")


def add_parser(sub) -> None:
    p = sub.add_parser("world", help=HELP, description=HELP)
    p.add_argument("--map", required=True, help="ROS map YAML, MovingAI .map, or a project map name")
    p.add_argument("--out", help="output MJCF (default worlds/<map name>.xml in the current folder; "
                                 f"{OWN_WORLDS_FALLBACK}/ when ./worlds is the project's own, tracked folder)")
    p.add_argument("--wall-height", type=float, default=WorldParams.wall_height, help="metres (default 0.5)")
    p.add_argument("--unknown", choices=UNKNOWN_POLICIES, default=WorldParams.unknown,
                   help="what unknown cells become (default wall)")
    p.add_argument("--wall-tolerance", type=float, default=WorldParams.wall_tolerance,
                   help="metres a wall box may reach past the wall cells into free ones to merge ragged "
                        "edges (default 0.05; 0 = exact cells)")
    p.add_argument("--resolution", type=float, help="cell size for MovingAI maps (default 1 m)")
    p.set_defaults(execute=execute)


def default_out(stem: str) -> Path:
    """``worlds/<stem>.xml`` here, unless ./worlds is the project's own folder (its files are tracked)."""
    here = Path("worlds")
    try:
        own = here.resolve() == worlds_dir().resolve()
    except OSError:
        own = False
    return (OWN_WORLDS_FALLBACK if own else here) / f"{stem}.xml"


def execute(args) -> int:
    if not math.isfinite(args.wall_height) or args.wall_height <= 0:
        raise ConfigError(f"--wall-height must be > 0 metres, got {args.wall_height}")
    params = WorldParams(wall_height=args.wall_height, unknown=args.unknown, wall_tolerance=args.wall_tolerance)
    map_path = resolve_map_arg(args.map)
    occ = OccupancyMap.load(map_path, resolution=args.resolution)
    out = Path(args.out) if args.out else default_out(Path(map_path).stem)
    if out.exists() and out.is_dir():
        raise ConfigError(f"--out {out}: is a folder; give a file name such as {out / 'world.xml'}")
    t0 = time.perf_counter()
    write_world(occ, out, params)
    model = load_world(out)  # proves the file compiles with its relative include
    dt = time.perf_counter() - t0
    walls = sum(1 for g in range(model.ngeom) if model.geom(g).name.startswith("wall_"))
    print(f"wrote {out}: {walls} wall boxes, {model.ngeom} geoms, built and compiled in {dt:.2f} s")
    return 0
