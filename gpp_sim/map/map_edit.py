"""Scenario-level edits of a map made at load time: padding with free space, forgetting the
map's cells (a robot without a prior map), a finer grid, and extra wall rectangles.

Scenario entry (all keys optional; metres in the map frame)::

    map_edit:
      pad: {x_min: -6.0, x_max: 1.5, y_min: -0.5, y_max: 15.0}   # grow with free cells to cover this box
      blank: true            # every map cell free: the robot starts without a map (BARN challenge)
      resolution: 0.05       # re-grid to this cell size (the map's cell size divided by a whole number)
      walls: [{x_min: 0, x_max: 0.2, y_min: 0, y_max: 3}]         # occupied rectangles burned in

The map file itself is only read, never copied or changed. The steps run in this order:
``resolution`` (each cell becomes k x k cells), ``pad`` (whole cells added on each side until the
box is covered; the existing cells keep their place, so the origin moves by whole cells), ``blank``,
then ``walls`` (every cell whose centre lies inside a rectangle becomes occupied). What the edited
map holds is what the robot's static layer and the MuJoCo walls are built from; things the robot
should only find with its lidar belong in the scenario's ``obstacles``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import ConfigError
from .maps import FREE, OCCUPIED, OccupancyMap

_BOX_KEYS = ("x_min", "x_max", "y_min", "y_max")


def _box(value: Any, where: str, key: str) -> tuple[float, float, float, float]:
    if not isinstance(value, dict) or set(value) != set(_BOX_KEYS):
        raise ConfigError(f"{where}: '{key}' must be a mapping with exactly x_min, x_max, y_min, y_max "
                          f"(metres), got {value!r}")
    vals = []
    for k in _BOX_KEYS:
        v = value[k]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ConfigError(f"{where}: '{key}.{k}' must be a finite number (metres), got {v!r}")
        vals.append(float(v))
    x0, x1, y0, y1 = vals
    if not (x0 < x1 and y0 < y1):
        raise ConfigError(f"{where}: '{key}' needs x_min < x_max and y_min < y_max, got {value!r}")
    return x0, x1, y0, y1


@dataclass(frozen=True)
class MapEdit:
    """What a scenario changes in its map when it is loaded (see the module docstring)."""

    pad: tuple[float, float, float, float] | None = None      # x_min, x_max, y_min, y_max
    blank: bool = False
    resolution: float | None = None
    walls: tuple[tuple[float, float, float, float], ...] = ()

    @classmethod
    def from_entry(cls, e: Any, where: str) -> "MapEdit | None":
        """The typed edit of a scenario's ``map_edit`` entry (None when absent or empty)."""
        if e is None:
            return None
        if not isinstance(e, dict):
            raise ConfigError(f"{where}: 'map_edit' must be a mapping with pad, blank, resolution and/or walls")
        bad = set(e) - {"pad", "blank", "resolution", "walls"}
        if bad:
            raise ConfigError(f"{where}: map_edit: unknown key {sorted(bad)[0]!r} (use pad, blank, resolution, walls)")
        pad = _box(e["pad"], f"{where}: map_edit", "pad") if "pad" in e else None
        blank = e.get("blank", False)
        if not isinstance(blank, bool):
            raise ConfigError(f"{where}: map_edit: 'blank' must be true or false, got {blank!r}")
        res = e.get("resolution")
        if res is not None and (isinstance(res, bool) or not isinstance(res, (int, float))
                                or not math.isfinite(res) or res <= 0):
            raise ConfigError(f"{where}: map_edit: 'resolution' must be a cell size > 0 in metres, got {res!r}")
        walls = e.get("walls") or []
        if not isinstance(walls, list):
            raise ConfigError(f"{where}: map_edit: 'walls' must be a list of {{x_min, x_max, y_min, y_max}}")
        rects = tuple(_box(w, f"{where}: map_edit", f"walls[{i}]") for i, w in enumerate(walls))
        edit = cls(pad, blank, None if res is None else float(res), rects)
        return None if edit == cls() else edit

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {}
        if self.pad is not None:
            out["pad"] = dict(zip(_BOX_KEYS, self.pad))
        if self.blank:
            out["blank"] = True
        if self.resolution is not None:
            out["resolution"] = self.resolution
        if self.walls:
            out["walls"] = [dict(zip(_BOX_KEYS, w)) for w in self.walls]
        return out

    def apply(self, occ: OccupancyMap, *, where: str = "map_edit") -> OccupancyMap:
        """The edited map (a new OccupancyMap; ``occ`` is left as it is)."""
        data, f = occ.data, occ.frame
        res, ox, oy = f.resolution, f.origin_x, f.origin_y
        if self.resolution is not None and not math.isclose(self.resolution, res, rel_tol=1e-9):
            k = res / self.resolution
            if k < 1.0 or abs(k - round(k)) > 1e-6:
                raise ConfigError(f"{where}: 'resolution' {self.resolution:g} must divide the map's cell size "
                                  f"{res:g} a whole number of times (e.g. {res / max(1, round(k)):g})")
            k = int(round(k))
            data = np.repeat(np.repeat(data, k, axis=0), k, axis=1)
            res = self.resolution
        if self.pad is not None:
            x0, x1, y0, y1 = self.pad
            h, w = data.shape
            # whole cells on each side until the box is covered (tolerance for the float grid)
            grow = lambda d: max(0, int(math.ceil(d / res - 1e-9)))
            left, right = grow(ox - x0), grow(x1 - (ox + w * res))
            bottom, top = grow(oy - y0), grow(y1 - (oy + h * res))
            data = np.pad(data, ((bottom, top), (left, right)), constant_values=FREE)
            ox, oy = ox - left * res, oy - bottom * res
        if self.blank:
            data = np.zeros_like(data)
        if self.walls:
            data = np.array(data, copy=True)
            h, w = data.shape
            xs = ox + (np.arange(w) + 0.5) * res
            ys = oy + (np.arange(h) + 0.5) * res
            for x0, x1, y0, y1 in self.walls:
                cols = (xs >= x0) & (xs <= x1)
                rows = (ys >= y0) & (ys <= y1)
                if not cols.any() or not rows.any():
                    raise ConfigError(f"{where}: wall x [{x0:g}, {x1:g}], y [{y0:g}, {y1:g}] covers no cell "
                                      f"centre of the map; make it larger or move it onto the map")
                data[np.ix_(rows, cols)] = OCCUPIED
        out = OccupancyMap.from_array(data, resolution=res, origin=(ox, oy), source=occ.source)
        return OccupancyMap(out.data, out.frame, occ.source, occ.mode, occ.occupied_thresh, occ.free_thresh)


def load_map(path: str, edit: MapEdit | None = None, *, resolution: float | None = None,
             where: str = "map_edit") -> OccupancyMap:
    """Load a map file and apply a scenario's edit (if any)."""
    occ = OccupancyMap.load(path, resolution=resolution)
    return occ if edit is None else edit.apply(occ, where=where)
