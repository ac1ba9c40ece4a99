"""Deterministic generator of the project's own maps (``maps/*.yaml``).

Floors are drawn in metres on a raster canvas with a few primitives (straight
walls, arcs, boxes, round columns, door openings), then saved in the ROS
map_server format. ``python -m gpp_sim.map.mapgen maps/`` rewrites every map; a
test checks that the committed maps equal the generator's output.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
from scipy import ndimage

from .maps import FREE, OCCUPIED, OccupancyMap

RESOLUTION = 0.05
WALL = 0.15  # wall thickness, metres


class Canvas:
    """A free canvas of width x height metres at RESOLUTION; draw obstacles in metres."""

    def __init__(self, width_m: float, height_m: float, resolution: float = RESOLUTION, *, fill: bool = False):
        self.res = resolution
        self.w = int(round(width_m / resolution))
        self.h = int(round(height_m / resolution))
        self.occ = np.full((self.h, self.w), fill, dtype=bool)
        self.cx = (np.arange(self.w) + 0.5) * resolution
        self.cy = (np.arange(self.h) + 0.5) * resolution

    def _window(self, x0, y0, x1, y1, pad):
        c0 = max(0, int((min(x0, x1) - pad) / self.res) - 1)
        c1 = min(self.w, int((max(x0, x1) + pad) / self.res) + 2)
        r0 = max(0, int((min(y0, y1) - pad) / self.res) - 1)
        r1 = min(self.h, int((max(y0, y1) + pad) / self.res) + 2)
        return (slice(r0, r1), slice(c0, c1)), np.meshgrid(self.cx[c0:c1], self.cy[r0:r1])

    def wall(self, x0, y0, x1, y1, t: float = WALL, value: bool = True) -> None:
        """A straight wall of thickness t between two points (square ends)."""
        (sl, (X, Y)) = self._window(x0, y0, x1, y1, t)
        dx, dy = x1 - x0, y1 - y0
        L = math.hypot(dx, dy)
        ux, uy = (dx / L, dy / L) if L > 0 else (1.0, 0.0)
        along = (X - x0) * ux + (Y - y0) * uy
        across = -(X - x0) * uy + (Y - y0) * ux
        m = (along >= -t / 2) & (along <= L + t / 2) & (np.abs(across) <= t / 2)
        self.occ[sl] = np.where(m, value, self.occ[sl])

    def box(self, x0, y0, x1, y1, value: bool = True) -> None:
        """An axis-aligned filled rectangle (furniture), or a cleared one with value=False."""
        (sl, (X, Y)) = self._window(x0, y0, x1, y1, 0.0)
        m = (X >= min(x0, x1)) & (X <= max(x0, x1)) & (Y >= min(y0, y1)) & (Y <= max(y0, y1))
        self.occ[sl] = np.where(m, value, self.occ[sl])

    def door(self, x0, y0, x1, y1) -> None:
        """Clear an opening (a rectangle) through walls."""
        self.box(x0, y0, x1, y1, value=False)

    def column(self, x, y, r) -> None:
        (sl, (X, Y)) = self._window(x - r, y - r, x + r, y + r, 0.0)
        self.occ[sl] |= (X - x) ** 2 + (Y - y) ** 2 <= r * r

    def arc(self, x, y, r, a0_deg, a1_deg, t: float = WALL) -> None:
        """A curved wall: the ring of radius r (centre line) between two angles (degrees, CCW)."""
        (sl, (X, Y)) = self._window(x - r, y - r, x + r, y + r, t)
        d = np.hypot(X - x, Y - y)
        ang = np.degrees(np.arctan2(Y - y, X - x))
        span = (a1_deg - a0_deg) % 360 or 360
        rel = (ang - a0_deg) % 360
        m = (np.abs(d - r) <= t / 2) & (rel <= span)
        self.occ[sl] |= m

    def carve_line(self, x0, y0, x1, y1, width) -> None:
        """Cut a straight corridor of the given width (round ends) between two points."""
        (sl, (X, Y)) = self._window(x0, y0, x1, y1, width)
        dx, dy = x1 - x0, y1 - y0
        L2 = dx * dx + dy * dy or 1.0
        t = np.clip(((X - x0) * dx + (Y - y0) * dy) / L2, 0.0, 1.0)
        d = np.hypot(X - (x0 + t * dx), Y - (y0 + t * dy))
        self.occ[sl] &= ~(d <= width / 2)

    def carve_arc(self, x, y, r, a0_deg, a1_deg, width) -> None:
        """Cut a curved corridor whose centre line is an arc of radius r (degrees, CCW)."""
        (sl, (X, Y)) = self._window(x - r, y - r, x + r, y + r, width)
        ang = np.degrees(np.arctan2(Y - y, X - x))
        span = (a1_deg - a0_deg) % 360 or 360
        rel = (ang - a0_deg) % 360
        m = (np.abs(np.hypot(X - x, Y - y) - r) <= width / 2) & (rel <= span)
        self.occ[sl] &= ~m

    def carve_room(self, x0, y0, x1, y1, *, door: str, door_x: float = 0.0, door_y: float = 0.0,
                   door_width: float = 1.0) -> None:
        """Cut a rectangular room and a door of door_width through the wall on one side."""
        self.box(x0, y0, x1, y1, value=False)
        t = WALL + 0.1
        if door == "south":
            self.door(door_x, y0 - t, door_x + door_width, y0)
        elif door == "north":
            self.door(door_x, y1, door_x + door_width, y1 + t)
        elif door == "west":
            self.door(x0 - t, door_y - door_width / 2, x0, door_y + door_width / 2)
        else:
            self.door(x1, door_y - door_width / 2, x1 + t, door_y + door_width / 2)

    def to_map(self, source: str) -> OccupancyMap:
        data = np.where(self.occ, OCCUPIED, FREE).astype(np.int8)
        return OccupancyMap.from_array(data, resolution=self.res, origin=(0.0, 0.0), source=source)


def _frame(c: Canvas) -> None:
    """Outer walls along the canvas border."""
    w, h, e = c.w * c.res, c.h * c.res, WALL / 2
    c.wall(e, e, w - e, e)
    c.wall(w - e, e, w - e, h - e)
    c.wall(w - e, h - e, e, h - e)
    c.wall(e, h - e, e, e)


def hospital() -> Canvas:
    """A 55 x 24 m hospital-like floor: wards off a main corridor, a lobby with a curved
    reception desk and columns, a rounded east wing, beds and cabinets in the rooms."""
    c = Canvas(55.0, 24.0)
    _frame(c)
    # main east-west corridor between y = 10.5 and y = 13
    ys, yn = 10.5, 13.0
    c.wall(12.0, ys, 47.0, ys)
    c.wall(12.0, yn, 47.0, yn)
    # south wards: varied widths, doors 1.1 m on the corridor
    xs = [12.0, 17.0, 20.5, 26.5, 31.0, 35.0, 41.0, 47.0]
    for x in xs:
        c.wall(x, 0.0, x, ys)
    for a, b in zip(xs[:-1], xs[1:]):
        mid = a + 0.35 * (b - a)
        c.door(mid - 0.55, ys - 0.2, mid + 0.55, ys + 0.2)
        # beds along the south wall, a cabinet in the corner
        n_beds = max(1, int((b - a - 1.0) // 2.4))
        for k in range(n_beds):
            bx = a + 0.9 + k * 2.4
            c.box(bx, 0.6, bx + 0.9, 2.6)
        c.box(b - 0.9, ys - 1.3, b - 0.35, ys - 0.5)
    # north rooms: a partition wall at y = 17.5 splits some into two rows
    xn = [12.0, 18.5, 23.0, 29.5, 34.0, 40.5, 47.0]
    for x in xn:
        c.wall(x, yn, x, 24.0)
    for i, (a, b) in enumerate(zip(xn[:-1], xn[1:])):
        mid = a + 0.6 * (b - a)
        c.door(mid - 0.55, yn - 0.2, mid + 0.55, yn + 0.2)
        if i % 2 == 0:  # a back room reached through an inner door
            c.wall(a, 18.5, b, 18.5)
            c.door(a + 0.8, 18.3, a + 1.9, 18.7)
            c.box(b - 2.2, 20.0, b - 0.6, 22.8)
        else:
            c.column(a + 0.5 * (b - a), 19.5, 0.35)
            c.box(a + 0.5, 22.6, a + 2.5, 23.5)
    # west lobby (x < 12): curved reception desk, columns, an entrance gap
    c.door(11.8, ys + 0.15, 12.2, yn - 0.15)  # corridor opens to the lobby
    c.wall(12.0, 0.0, 12.0, 4.0)
    c.arc(6.0, 12.0, 2.6, 300, 60, t=0.5)      # reception desk, open to the west
    for (px, py) in ((3.0, 5.0), (3.0, 19.0), (8.5, 5.0), (8.5, 19.0)):
        c.column(px, py, 0.3)
    c.box(1.0, 21.0, 4.0, 22.0)                 # benches
    c.box(1.0, 2.0, 4.0, 3.0)
    # east wing (x > 47): a rounded ward with a curved outer wall and a nurses' station
    c.wall(47.0, 0.0, 47.0, ys)
    c.wall(47.0, yn, 47.0, 24.0)
    c.door(46.8, ys + 0.15, 47.2, yn - 0.15)
    c.arc(47.0, 11.75, 7.0, 280, 80, t=WALL)
    for ang in (300, 330, 30, 60):
        a = math.radians(ang)
        c.box(47.0 + 5.6 * math.cos(a) - 0.4, 11.75 + 5.6 * math.sin(a) - 0.4,
              47.0 + 5.6 * math.cos(a) + 0.4, 11.75 + 5.6 * math.sin(a) + 0.4)
    c.arc(47.0, 11.75, 2.5, 290, 70, t=0.4)      # curved nurses' station
    # a service corridor behind the east wing, reached through the curved wall
    c.door(47.0 + 7.0 * math.cos(math.radians(0)) - 0.3, 11.2, 47.0 + 7.0 + 0.3, 12.3)
    # carts and stretchers in the corridor (leave >= 1.4 m)
    c.box(22.0, yn - 0.6, 23.6, yn - 0.15)
    c.box(37.0, ys + 0.15, 38.2, ys + 0.6)
    return c


def _corridor_floor(variant: int) -> Canvas:
    """A 60 x 17 m floor of long winding corridors with offices, like the CSE-UOT floors.

    Drawn by carving: the floor starts solid, corridors (straight runs and arcs of
    constant width) and rooms are cut out, and doors join rooms to corridors, so
    every room is reachable by construction and what is left are the walls.
    """
    c = Canvas(60.0, 17.0, fill=True)
    cw = 1.8 if variant == 1 else 1.6
    e = WALL
    ys, yb, yn = 3.0, 10.0, 14.0          # south, back and north corridor centre lines
    x_east = 50.0 if variant == 1 else 48.0
    r_u = (yb - ys) / 2
    c.carve_line(3.0, ys, x_east, ys, cw)                  # south corridor
    c.carve_arc(x_east, ys + r_u, r_u, -90, 90, cw)        # east U-turn
    xb = 30.0 if variant == 1 else 33.0
    c.carve_line(x_east, yb, xb, yb, cw)                   # back corridor, westward
    rs = (yn - yb) / 2                                      # S-bend up to the north corridor
    c.carve_arc(xb, yb + rs, rs, 180, 270, cw)
    c.carve_arc(xb - 2 * rs, yb + rs, rs, 0, 90, cw)
    xn = xb - 2 * rs
    c.carve_line(xn, yn, 3.0, yn, cw)                      # north corridor, westward
    c.carve_line(3.0, ys, 3.0, yn, cw)                     # west corridor closes the loop
    if variant == 2:                                        # a bend in the back corridor
        c.carve_arc(40.0, yb - 1.5, 1.5, 0, 90, cw)
    h = cw / 2
    # offices between the south and north corridors, west of the S-bend
    width = 4.0 if variant == 1 else 3.4
    x = 3.0 + h + e
    y_mid = (ys + yn) / 2
    k = 0
    while x + width <= xn - 2.2:
        c.carve_room(x, ys + h + e, x + width, y_mid - e / 2, door="south", door_x=x + 0.8)
        c.carve_room(x, y_mid + e / 2, x + width, yn - h - e, door="north", door_x=x + width - 1.9)
        if k % 2 == 0:
            c.box(x + width - 1.4, ys + h + e + 0.3, x + width - 0.3, ys + h + e + 1.0)   # desks
            c.box(x + 0.3, yn - h - e - 1.0, x + 1.4, yn - h - e - 0.3)
        x += width + e
        k += 1
    # labs between the south and back corridors
    width = 4.5 if variant == 1 else 5.0
    x = xb - 1.0
    while x + width <= x_east - 0.5:
        c.carve_room(x, ys + h + e, x + width, yb - h - e, door="south", door_x=x + 1.0)
        if k % 3 == 0:
            c.door(x + width - 2.0, yb - h - e - 0.01, x + width - 1.0, yb - h + 0.01)
        c.column(x + width / 2, (ys + yb) / 2, 0.25)
        x += width + e
        k += 1
    # offices north of the back corridor and of the north corridor
    x = xb + rs + 0.5
    while x + 3.8 <= x_east + 1.0:
        c.carve_room(x, yb + h + e, x + 3.8, 16.85, door="south", door_x=x + 1.2)
        x += 3.8 + e
    x = 3.0 + h + e
    while x + 3.6 <= xn - 0.5:
        c.carve_room(x, yn + h + e, x + 3.6, 16.85, door="south", door_x=x + 1.3)
        x += 3.6 + e
    # store rooms south of the south corridor, a lab east of the U-turn
    x = 3.0 + h + e
    while x + 5.0 <= x_east:
        c.carve_room(x, 0.15, x + 5.0, ys - h - e, door="north", door_x=x + 2.0)
        x += 5.0 + e
    c.carve_room(x_east + r_u + h + e, 0.15, 59.85, yb - h - e, door="west", door_y=ys + r_u)
    c.box(56.0, 2.0, 58.5, 3.0)
    return c


def corridors_1() -> Canvas:
    return _corridor_floor(1)


def corridors_2() -> Canvas:
    return _corridor_floor(2)


def small() -> Canvas:
    """An 8 x 6 m room pair for fast tests: a dividing wall with a 1 m door, a box, a column."""
    c = Canvas(8.0, 6.0)
    _frame(c)
    c.wall(4.0, 0.0, 4.0, 6.0)
    c.door(3.8, 2.5, 4.2, 3.5)
    c.box(1.5, 4.0, 2.5, 4.8)
    c.column(6.0, 1.8, 0.3)
    c.arc(6.0, 4.5, 1.0, 90, 180)
    return c


@dataclass(frozen=True)
class MapSpec:
    name: str
    build: Callable[[], Canvas]
    description: str


MAPS = (
    MapSpec("hospital", hospital, "55 x 24 m hospital-like floor (the default map)"),
    MapSpec("corridors_1", corridors_1, "60 x 17 m winding corridors, first floor"),
    MapSpec("corridors_2", corridors_2, "60 x 17 m winding corridors, second floor"),
    MapSpec("small", small, "8 x 6 m two rooms and a door, for fast tests"),
)


def reachable_fraction(occ: OccupancyMap, clearance_m: float = 0.11) -> float:
    """Fraction of the cells farther than clearance from obstacles that lie in the largest
    4-connected region (the planners' connectivity): the share of the floor a robot can reach
    from anywhere."""
    far = ndimage.distance_transform_edt(occ.data != OCCUPIED) * occ.resolution > clearance_m
    labels, n = ndimage.label(far, structure=ndimage.generate_binary_structure(2, 1))
    if n == 0:
        return 0.0
    sizes = np.bincount(labels.ravel())[1:]
    return float(sizes.max() / far.sum())


def write_all(out_dir: Path) -> list[Path]:
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for spec in MAPS:
        occ = spec.build().to_map(spec.name)
        written.append(occ.save(out_dir / f"{spec.name}.yaml"))
    return written


if __name__ == "__main__":
    target = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).resolve().parents[2] / "maps"
    for p in write_all(target):
        occ = OccupancyMap.load(p)
        print(f"{p}: {occ.width} x {occ.height}, reachable {reachable_fraction(occ):.3f}")
