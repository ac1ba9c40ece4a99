"""How many cells the unknown-speck rule builds free, on every shared map and the project maps (issue 23).

    .venv/bin/python scripts/unknown_specks.py [--max-area M2] [--clearance M] [--json OUT]

For each map (../shared/extmaps: ros/, barn/, movingai/; maps/): its unknown cells, the cells
and clusters the rule (gpp_sim.world.scene.unknown_specks) makes free under ``unknown: wall``,
and the unknown cells still built as walls.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from gpp_sim.errors import GppSimError
from gpp_sim.map.maps import OccupancyMap
from gpp_sim.resources import extmaps_dir, maps_dir
from gpp_sim.world.scene import WorldParams, map_yaml_files, unknown_specks


def all_maps() -> list[Path]:
    out: list[Path] = []
    ext = extmaps_dir()
    if ext is not None and Path(ext).is_dir():
        for d in sorted(p for p in (Path(ext) / "ros").iterdir() if p.is_dir()):
            out += map_yaml_files(d)
        out += map_yaml_files(Path(ext) / "barn")
        out += sorted((Path(ext) / "movingai").glob("*.map"))
    return out + map_yaml_files(maps_dir())


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--max-area", type=float, default=WorldParams.unknown_speck_max_area)
    ap.add_argument("--clearance", type=float, default=WorldParams.unknown_speck_clearance)
    ap.add_argument("--json")
    args = ap.parse_args()
    rows = []
    try:
        params = WorldParams(unknown_speck_max_area=args.max_area, unknown_speck_clearance=args.clearance)
        for path in all_maps():
            occ = OccupancyMap.load(path)
            specks = unknown_specks(occ, params)
            clusters = 0
            if specks.any():
                from scipy import ndimage

                clusters = int(ndimage.label(specks, structure=np.ones((3, 3), dtype=bool))[1])
            unknown = int(np.count_nonzero(occ.unknown_mask()))
            rows.append({"map": f"{path.parent.name}/{path.name}", "cells": int(occ.data.size), "unknown": unknown,
                         "speck_cells": int(np.count_nonzero(specks)), "speck_clusters": clusters,
                         "unknown_built_wall": unknown - int(np.count_nonzero(specks))})
    except GppSimError as exc:
        print(f"unknown_specks: error: {exc}", file=sys.stderr)
        return 2
    print(f"rule: clusters <= {args.max_area:g} m^2, free within {args.clearance:g} m")
    print(f"{'map':44s} {'cells':>9s} {'unknown':>9s} {'specks':>7s} {'clusters':>8s} {'wall':>9s}")
    for r in rows:
        print(f"{r['map']:44s} {r['cells']:9d} {r['unknown']:9d} {r['speck_cells']:7d} {r['speck_clusters']:8d} "
              f"{r['unknown_built_wall']:9d}")
    changed = [r for r in rows if r["speck_cells"]]
    print(f"\n{len(rows)} maps; the rule changes {sum(r['speck_cells'] for r in rows)} cells on {len(changed)} of them")
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
