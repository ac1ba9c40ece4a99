"""Regenerate worlds/<name>.xml for every map YAML maps/<name>.yaml with the default WorldParams.

    .venv/bin/python scripts/make_worlds.py          # write the worlds
    .venv/bin/python scripts/make_worlds.py --check  # exit 1 if any world is missing or stale

tests/test_world.py checks that the committed worlds equal what this writes.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from gpp_sim.map.maps import OccupancyMap  # noqa: E402
from gpp_sim.resources import maps_dir, worlds_dir  # noqa: E402
from gpp_sim.world.scene import WorldParams, load_world, map_yaml_files, world_file_text, write_world  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="only compare, write nothing")
    args = ap.parse_args(argv)
    params = WorldParams()
    try:
        out_dir = worlds_dir()
    except Exception:
        out_dir = maps_dir().parent / "worlds"
    stale = []
    for yaml_path in map_yaml_files(maps_dir()):
        occ = OccupancyMap.load(yaml_path)
        out = out_dir / f"{yaml_path.stem}.xml"
        if args.check:
            if not out.is_file() or out.read_text(encoding="utf-8") != world_file_text(occ, out, params):
                stale.append(out)
            continue
        t0 = time.perf_counter()
        write_world(occ, out, params)
        model = load_world(out)
        walls = sum(1 for g in range(model.ngeom) if model.geom(g).name.startswith("wall_"))
        print(f"{out}: {walls} wall boxes ({time.perf_counter() - t0:.2f} s)")
    if stale:
        print("stale or missing worlds (run scripts/make_worlds.py):", *map(str, stale), sep="\n  ")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
