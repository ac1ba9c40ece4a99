"""Occupancy map -> MuJoCo world: wall boxes, floor, lights, cameras and the included Burger.

One truth for what is solid: the walls are exactly the LETHAL cells of the cost
map's static layer (:func:`solid_occupancy` maps unknown cells to occupied under
``unknown='wall'``, the default, except the unknown specks, and leaves them to the cost
map's ``track_unknown_space`` under ``unknown='free'``). They are merged into a few large
boxes by a greedy maximal-rectangle cover: every wall cell lies in at least one box,
boxes may overlap, and a box covers only wall cells plus, up to ``wall_tolerance``
(default 0.05 m, one cell of a 0.05 m map), the non-wall cells bordering them. The
simulator's cost map (:func:`sim_costmap`, the world's truth) is built from what the boxes
fill, so no wall face lies within the robot's inscribed radius of a cell the planner may use
(:func:`check_world_agreement` proves it on a compiled model). Wall geoms cost simulation time every step even when nothing
touches them (DESIGN.md section 4): on the AWS hospital map the exact cover
needs 3,648 boxes and steps at about 0.2 x the robot-alone rate, the default
1,024 boxes at about 0.45 x (scripts/bench_world.py). ``wall_tolerance=0``
gives the exact cover. With the collision pool (the default) the closed loop does not
step this model: it renders it and measures clearance against it, and steps a model
holding the robot, the floor, the obstacles, the actors and wall slots refilled near
the robot (physics_pool.py, docs/physics.md).

Two cost maps come from one map: the world's truth (:func:`sim_costmap`), which the
ground-truth loop (``perception: false``) plans on, and the planner's
(:func:`planner_costmap`), which a robot with perception starts from: Nav2's StaticLayer
values where the map says unknown (NO_INFORMATION or FREE as ``track_unknown_space`` says,
whatever the world builds there), the truth everywhere else. ``gpp-sim plan``, ``bench`` and
``run`` plan on the one :func:`planning_costmap` chooses.

Unknown specks (:func:`unknown_specks`): an 8-connected cluster of unknown cells of at most
``unknown_speck_max_area`` m^2 with nothing but free cells within ``unknown_speck_clearance``
of it (every cell of the square ring ``max(1, ceil(clearance / resolution))`` cells wide round
the cluster is free and on the map) is what a SLAM map's antialiasing leaves in open floor: it
is built free under ``unknown='wall'`` (and the truth says FREE there); the planner's cost map
keeps Nav2's value for it.

World geoms the closed loop can tell apart from the robot: walls are named
``wall_<k>``, use default class ``"wall"`` and geom group ``WALL_GROUP`` (1); the
floor is ``"floor"`` in group 0. The robot's geoms are in groups 2 and 3.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Mapping, Sequence

import numpy as np
from ..kernels import njit

from ..map.costmap import INSCRIBED, LETHAL, NO_INFORMATION, CostmapParams, static_layer
from ..param_reader import read_dataclass
from ..errors import ConfigError, MapError
from .robot import BASE_BODY, MODEL_FILENAME, yaw_to_quat

if TYPE_CHECKING:  # pragma: no cover
    import mujoco

    from ..map.maps import OccupancyMap
    from .obstacles import Actor, Obstacle

WALL_CLASS = "wall"
WALL_GROUP = 1
WALL_PREFIX = "wall_"
FLOOR_GEOM = "floor"
OVERVIEW_CAMERA = "overview"
#: materials of the things a map does not hold (the video's legend uses the same colours);
#: people are purple, apart from the plan's blue and the walls' blue-grey
OBSTACLE_RGBA = (0.85, 0.45, 0.1, 1.0)
PERSON_RGBA = (0.7, 0.2, 0.8, 1.0)
UNKNOWN_POLICIES = ("wall", "free")
GENERATOR_VERSION = 2


def models_dir() -> Path:
    """The project's models/ folder (installed copy or checkout)."""
    from ..resources import models_dir as _models_dir

    return _models_dir()


@dataclass(frozen=True)
class WorldParams:
    """How a map becomes a world.

    ``wall_height`` in metres; ``unknown`` is ``'wall'`` (unknown cells become walls and
    the cost map marks them lethal and inflates round them, the default: in a saved SLAM
    map unknown cells are what the lidar never saw, behind walls, inside furniture, or, on
    the Willow map, the antialiased wall pixels themselves) or ``'free'`` (no wall; the
    cost map gives NO_INFORMATION or FREE as ``track_unknown_space`` says, and the
    planner's ``allow_unknown`` decides); ``wall_tolerance`` (metres, rounded down to whole
    cells) lets a box also cover non-wall cells that many 8-neighbour rings from a wall
    cell, which merges the ragged edges of scanned maps into far fewer boxes (0 gives
    the exact cover); ``floor_margin`` is floor beyond the map edge;
    ``image_width``/``image_height`` size the offscreen buffer and frame the overview
    camera (its aspect ratio); ``overview_fovy`` in degrees. ``unknown_speck_max_area`` (m^2,
    0 turns the rule off) and ``unknown_speck_clearance`` (m) are the unknown-speck rule
    (:func:`unknown_specks`); each must lie between 0 and the map's area / its longer side.
    """

    wall_height: float = 0.5
    unknown: str = "wall"
    wall_tolerance: float = 0.05
    floor_margin: float = 2.0
    image_width: int = 640
    image_height: int = 480
    overview_fovy: float = 45.0
    unknown_speck_max_area: float = 0.01
    unknown_speck_clearance: float = 0.2

    def __post_init__(self) -> None:
        h = self.wall_height
        if isinstance(h, bool) or not isinstance(h, (int, float)) or not math.isfinite(h) or h <= 0:
            raise ConfigError(f"wall_height must be a number > 0 (metres), got {h!r}")
        if self.unknown not in UNKNOWN_POLICIES:
            raise ConfigError(f"unknown must be one of {', '.join(UNKNOWN_POLICIES)}, got {self.unknown!r}")
        t = self.wall_tolerance
        if isinstance(t, bool) or not isinstance(t, (int, float)) or not math.isfinite(t) or t < 0:
            raise ConfigError(f"wall_tolerance must be a number >= 0 (metres), got {t!r}")
        if not (math.isfinite(self.floor_margin) and self.floor_margin >= 0):
            raise ConfigError(f"floor_margin must be >= 0, got {self.floor_margin!r}")
        for key in ("image_width", "image_height"):
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, int) or v < 16:
                raise ConfigError(f"{key} must be an integer >= 16 pixels, got {v!r}")
        if not 1.0 <= self.overview_fovy <= 170.0:
            raise ConfigError(f"overview_fovy must lie in [1, 170] degrees, got {self.overview_fovy!r}")
        for key, unit in (("unknown_speck_max_area", "m^2"), ("unknown_speck_clearance", "m")):
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
                raise ConfigError(f"{key} must be a number >= 0 ({unit}), got {v!r}")


    @classmethod
    def from_mapping(cls, values: Mapping[str, Any], *, source: str = "parameters") -> "WorldParams":
        """Build from a flat dict (e.g. YAML), ignoring keys of other components (types and ranges checked)."""
        return read_dataclass(cls, values, source=source)


# ---------------------------------------------------------------- wall cells -> boxes
def check_speck_params(occ: "OccupancyMap", params: WorldParams) -> None:
    """``unknown_speck_max_area`` within [0, the map's area] and ``unknown_speck_clearance`` within
    [0, the map's longer side], else a ConfigError naming the parameter, the value and the range."""
    w, h = occ.frame.size_m
    where = occ.source or "map"
    for key, value, top, unit in (("unknown_speck_max_area", params.unknown_speck_max_area, w * h, "m^2"),
                                  ("unknown_speck_clearance", params.unknown_speck_clearance, max(w, h), "m")):
        if value > top:
            raise ConfigError(f"{key} {value:g} {unit} is out of range for {where}: give a value from 0 to "
                              f"{top:g} {unit} (the map's {'area' if unit == 'm^2' else 'longer side'})")


def unknown_specks(occ: "OccupancyMap", params: WorldParams = WorldParams()) -> np.ndarray:
    """The unknown cells the world builds free under ``unknown='wall'``: 8-connected clusters of
    the map's unknown cells of at most ``unknown_speck_max_area`` whose surrounding square ring
    of ``max(1, ceil(unknown_speck_clearance / resolution))`` cells lies on the map and holds
    only free (0) cells. All False under ``unknown='free'`` (every unknown cell is free there)."""
    check_speck_params(occ, params)
    unknown = occ.unknown_mask()
    out = np.zeros(unknown.shape, dtype=np.bool_)
    res = occ.resolution
    max_cells = int(math.floor(params.unknown_speck_max_area / (res * res) + 1e-9))
    if params.unknown != "wall" or max_cells < 1 or not unknown.any():
        return out
    from scipy import ndimage

    ring = max(1, int(math.ceil(params.unknown_speck_clearance / res - 1e-9)))
    labels, n = ndimage.label(unknown, structure=np.ones((3, 3), dtype=bool))
    sizes = np.bincount(labels.ravel(), minlength=n + 1)
    # non-free cells in any rectangle from a summed-area table: the square of side 2 ring + 1 round
    # each cell of a cluster may hold no non-free cell but the cluster's own
    if not (sizes[1:] <= max_cells).any():
        return out
    sat = np.zeros((unknown.shape[0] + 1, unknown.shape[1] + 1), dtype=np.int32)
    np.cumsum(np.cumsum(~occ.free_mask(), axis=0, dtype=np.int32), axis=1, out=sat[1:, 1:])
    h, w = unknown.shape
    for k, box in enumerate(ndimage.find_objects(labels), start=1):
        if box is None or sizes[k] > max_cells:
            continue
        rr, cc = np.nonzero(labels[box] == k)
        rr, cc = rr + box[0].start, cc + box[1].start
        if rr.min() < ring or cc.min() < ring or rr.max() + ring >= h or cc.max() + ring >= w:
            continue                                   # the ring would leave the map
        r0, r1, c0, c1 = rr - ring, rr + ring + 1, cc - ring, cc + ring + 1
        nonfree = sat[r1, c1] - sat[r0, c1] - sat[r1, c0] + sat[r0, c0]
        own = (np.abs(rr[:, None] - rr[None, :]) <= ring) & (np.abs(cc[:, None] - cc[None, :]) <= ring)
        if np.array_equal(nonfree, own.sum(axis=1)):
            out[rr, cc] = True
    return out


def solid_occupancy(occ: "OccupancyMap", params: WorldParams) -> np.ndarray:
    """The occupancy grid the simulator's cost map is built from: ``occ.data`` with unknown
    cells made occupied (100) under ``unknown='wall'``, except the unknown specks (made free, 0),
    unchanged under ``'free'``."""
    if params.unknown != "wall":
        return occ.data
    out = occ.data.copy()
    out[occ.unknown_mask()] = 100
    out[unknown_specks(occ, params)] = 0
    return out


def wall_mask(occ: "OccupancyMap", params: WorldParams,
              costmap_params: CostmapParams = CostmapParams()) -> np.ndarray:
    """Cells that become walls: the LETHAL cells of the static layer of :func:`solid_occupancy`,
    and the map's outermost ring of cells (as navfn borders its grid), so that no robot drives
    off the edge of a map whose free space reaches it (the AWS hospital's grey exterior)."""
    lethal = _static_walls(occ, params, costmap_params)
    lethal[0, :] = lethal[-1, :] = lethal[:, 0] = lethal[:, -1] = True
    return lethal


def _static_walls(occ: "OccupancyMap", params: WorldParams, costmap_params: CostmapParams) -> np.ndarray:
    """The LETHAL cells of the static layer of :func:`solid_occupancy` (without the outer ring)."""
    lethal = static_layer(solid_occupancy(occ, params), costmap_params) == LETHAL
    return np.ascontiguousarray(lethal, dtype=np.bool_)


def _border_rects(shape: tuple[int, int]) -> np.ndarray:
    """The map's outer ring of cells as four rectangles."""
    h, w = shape
    return np.array([[0, 0, 1, w], [h - 1, 0, h, w], [0, 0, h, 1], [0, w - 1, h, w]], dtype=np.int32)


def sim_static_layer(occ: "OccupancyMap", params: WorldParams = WorldParams(),
                     costmap_params: CostmapParams = CostmapParams(), *, rects: np.ndarray | None = None) -> np.ndarray:
    """The static layer that agrees with the world built by :func:`world_xml` for the same
    parameters: LETHAL in every cell a wall box fills (unknown cells too under
    ``unknown='wall'``), otherwise as costmap_2d's StaticLayer reads the map."""
    if rects is None:
        rects = wall_rects(occ, params, costmap_params)
    grid = solid_occupancy(occ, params).copy()
    grid[rects_mask(rects, grid.shape)] = 100
    return static_layer(grid, costmap_params)


def sim_costmap(occ: "OccupancyMap", params: WorldParams = WorldParams(),
                costmap_params: CostmapParams = CostmapParams(), *, rects: np.ndarray | None = None):
    """The cost map of :func:`sim_static_layer` with lethal cells counted as solid squares for the
    inscribed zone (``solid_cells``): no wall face within the inscribed radius of a usable cell."""
    from dataclasses import replace

    from ..map.costmap import Costmap, inflate

    cp = replace(costmap_params, solid_cells=True)
    static = sim_static_layer(occ, params, costmap_params, rects=rects)
    return Costmap(inflate(static, occ.resolution, cp), occ.frame, cp)


def planner_static_layer(occ: "OccupancyMap", params: WorldParams = WorldParams(),
                         costmap_params: CostmapParams = CostmapParams(), *,
                         rects: np.ndarray | None = None) -> np.ndarray:
    """The static layer a robot with perception starts from: costmap_2d's StaticLayer of the map
    (unknown cells NO_INFORMATION with ``track_unknown_space``, else FREE, whatever the world
    builds there: walls, or free for specks), plus what the world builds round the walls the map
    knows: the outer ring and the free cells that wall boxes cover within ``wall_tolerance`` of a
    known wall (those next to unknown cells built as walls stay free: the lidar finds them)."""
    if rects is None:
        rects = wall_rects(occ, params, costmap_params)
    grid = occ.data.copy()
    known = static_layer(grid, costmap_params) == LETHAL
    known[0, :] = known[-1, :] = known[:, 0] = known[:, -1] = True
    solid = rects_mask(rects, grid.shape) & allowed_mask(known, tolerance_cells(occ.resolution, params))
    solid[1:-1, 1:-1] &= ~occ.unknown_mask()[1:-1, 1:-1]        # the outer ring is solid throughout
    grid[solid] = 100
    return static_layer(grid, costmap_params)


def planner_costmap(occ: "OccupancyMap", params: WorldParams = WorldParams(),
                    costmap_params: CostmapParams = CostmapParams(), *, rects: np.ndarray | None = None,
                    static: np.ndarray | None = None):
    """:func:`planner_static_layer` (or ``static``, one computed before) inflated as
    :func:`sim_costmap` inflates (lethal cells as solid squares): where the map knows, the same
    cells as the truth."""
    from dataclasses import replace

    from ..map.costmap import Costmap, inflate

    cp = replace(costmap_params, solid_cells=True)
    if static is None:
        static = planner_static_layer(occ, params, costmap_params, rects=rects)
    return Costmap(inflate(static, occ.resolution, cp), occ.frame, cp)


def planning_costmap(occ: "OccupancyMap", params: WorldParams = WorldParams(),
                     costmap_params: CostmapParams = CostmapParams(), *, perception: bool = True,
                     rects: np.ndarray | None = None):
    """The cost map ``gpp-sim run`` makes its first plan on (before the first scan's marks), so also
    ``plan``'s and ``bench``'s: :func:`planner_costmap` with perception, the world's truth
    (:func:`sim_costmap`) in the ground-truth loop."""
    if rects is None:
        rects = wall_rects(occ, params, costmap_params)
    build = planner_costmap if perception else sim_costmap
    return build(occ, params, costmap_params, rects=rects)


def world_cells(occ: "OccupancyMap", params: WorldParams = WorldParams(),
                costmap_params: CostmapParams = CostmapParams(), *, rects: np.ndarray | None = None) -> dict:
    """What the world builds of the map's cells (for ``info`` and run.json): the unknown cells
    built as walls and built free, the unknown specks among the latter (cells and clusters, with
    the rule's parameters), the cells wall boxes fill and the number of boxes."""
    if rects is None:
        rects = wall_rects(occ, params, costmap_params)
    unknown = occ.unknown_mask()
    specks = unknown_specks(occ, params)
    solid = rects_mask(rects, unknown.shape)
    n_clusters = 0
    if specks.any():
        from scipy import ndimage

        n_clusters = int(ndimage.label(specks, structure=np.ones((3, 3), dtype=bool))[1])
    return {"unknown": params.unknown, "unknown_cells": int(np.count_nonzero(unknown)),
            "unknown_built_wall": int(np.count_nonzero(unknown & solid)),
            "unknown_built_free": int(np.count_nonzero(unknown & ~solid)),
            "unknown_specks_cells": int(np.count_nonzero(specks)), "unknown_specks_clusters": n_clusters,
            "unknown_speck_max_area": float(params.unknown_speck_max_area),
            "unknown_speck_clearance": float(params.unknown_speck_clearance),
            "solid_cells": int(np.count_nonzero(solid)), "wall_boxes": int(len(rects))}


def usable_cells(cost: np.ndarray) -> np.ndarray:
    """Cells a planner may put the robot's centre on: cost below INSCRIBED, or unknown."""
    return (cost < INSCRIBED) | (cost == NO_INFORMATION)


def tolerance_cells(resolution: float, params: WorldParams) -> int:
    """``wall_tolerance`` in whole cells (rounded down)."""
    return int(math.floor(params.wall_tolerance / resolution + 1e-9))


def allowed_mask(wall: np.ndarray, cells: int) -> np.ndarray:
    """Cells a wall box may cover: wall cells and those within ``cells`` 8-neighbour rings."""
    if cells <= 0:
        return wall
    from scipy import ndimage

    return ndimage.binary_dilation(wall, structure=np.ones((3, 3), dtype=bool), iterations=cells)


@njit(cache=True)
def _full_row(may, r, c0, c1):
    for k in range(c0, c1):
        if not may[r, k]:
            return False
    return True

@njit(cache=True)
def _full_col(may, c, r0, r1):
    for k in range(r0, r1):
        if not may[k, c]:
            return False
    return True

@njit(cache=True)
def _cover_kernel(must, may):
    h, w = must.shape
    covered = np.zeros((h, w), dtype=np.bool_)
    out = np.empty((h * w // 2 + 1, 4), dtype=np.int32)
    n = 0
    for r in range(h):
        for c in range(w):
            if not must[r, c] or covered[r, c]:
                continue
            best_gain = -1
            br0 = bc0 = br1 = bc1 = 0
            for order in range(2):
                if order == 0:
                    c0 = c
                    while c0 > 0 and may[r, c0 - 1]:
                        c0 -= 1
                    c1 = c + 1
                    while c1 < w and may[r, c1]:
                        c1 += 1
                    r0 = r
                    while r0 > 0 and _full_row(may, r0 - 1, c0, c1):
                        r0 -= 1
                    r1 = r + 1
                    while r1 < h and _full_row(may, r1, c0, c1):
                        r1 += 1
                else:
                    r0 = r
                    while r0 > 0 and may[r0 - 1, c]:
                        r0 -= 1
                    r1 = r + 1
                    while r1 < h and may[r1, c]:
                        r1 += 1
                    c0 = c
                    while c0 > 0 and _full_col(may, c0 - 1, r0, r1):
                        c0 -= 1
                    c1 = c + 1
                    while c1 < w and _full_col(may, c1, r0, r1):
                        c1 += 1
                # trim to the bounding box of the must cells inside, count new ones
                gain = 0
                tr0 = h; tr1 = -1; tc0 = w; tc1 = -1
                for i in range(r0, r1):
                    for k in range(c0, c1):
                        if must[i, k]:
                            if i < tr0: tr0 = i
                            if i > tr1: tr1 = i
                            if k < tc0: tc0 = k
                            if k > tc1: tc1 = k
                            if not covered[i, k]:
                                gain += 1
                if gain > best_gain:
                    best_gain = gain
                    br0, bc0, br1, bc1 = tr0, tc0, tr1 + 1, tc1 + 1
            for i in range(br0, br1):
                for k in range(bc0, bc1):
                    covered[i, k] = True
            out[n, 0] = br0; out[n, 1] = bc0; out[n, 2] = br1; out[n, 3] = bc1
            n += 1
    return out[:n].copy()


def cover_rectangles(must: np.ndarray, may: np.ndarray | None = None) -> np.ndarray:
    """Rectangles ``[row0, col0, row1, col1)`` (int32, ends exclusive) covering every ``must``
    cell and lying inside ``may`` (default: ``must``, an exact cover).

    Greedy: for each ``must`` cell not yet covered (rows bottom-up, columns left to
    right) grow a maximal horizontal-first and a maximal vertical-first rectangle of
    ``may`` cells through it, trim each to the bounding box of the ``must`` cells it
    holds, and keep the one covering more new ``must`` cells. Boxes may overlap.
    """
    m = np.ascontiguousarray(must, dtype=np.bool_)
    if m.ndim != 2:
        raise ValueError("mask must be 2-D")
    a = m if may is None else np.ascontiguousarray(may, dtype=np.bool_) | m
    if a.shape != m.shape:
        raise ValueError("must and may masks differ in shape")
    if m.size == 0 or not m.any():
        return np.zeros((0, 4), dtype=np.int32)
    return _cover_kernel(m, a)


def wall_rects(occ: "OccupancyMap", params: WorldParams,
               costmap_params: CostmapParams = CostmapParams()) -> np.ndarray:
    """The wall cover as cell rectangles ``[row0, col0, row1, col1)``: every wall cell, plus up to
    ``wall_tolerance`` of the non-wall cells bordering them, and the map's outer ring."""
    wall = _static_walls(occ, params, costmap_params)
    # the outer ring goes in as boxes of its own: in the cover it would stretch every box that
    # reaches it by the tolerance along its whole length
    return np.vstack([cover_rectangles(wall, allowed_mask(wall, tolerance_cells(occ.resolution, params))),
                      _border_rects(wall.shape)])


def rects_mask(rects: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """Cells covered by the rectangles: what the world builds as solid."""
    out = np.zeros(shape, dtype=np.bool_)
    for r0, c0, r1, c1 in rects.tolist():
        out[r0:r1, c0:c1] = True
    return out


def solid_mask(occ: "OccupancyMap", params: WorldParams, costmap_params: CostmapParams = CostmapParams()) -> np.ndarray:
    """Cells the world fills with wall boxes (the wall cells and the tolerance cells boxes cover)."""
    return rects_mask(wall_rects(occ, params, costmap_params), occ.data.shape)


def wall_boxes(occ: "OccupancyMap", params: WorldParams, costmap_params: CostmapParams = CostmapParams(), *,
               rects: np.ndarray | None = None) -> np.ndarray:
    """Wall boxes as rows ``[cx, cy, half_x, half_y]`` in metres (map frame)."""
    if rects is None:
        rects = wall_rects(occ, params, costmap_params)
    f = occ.frame
    res = f.resolution
    x0 = f.origin_x + rects[:, 1] * res
    x1 = f.origin_x + rects[:, 3] * res
    y0 = f.origin_y + rects[:, 0] * res
    y1 = f.origin_y + rects[:, 2] * res
    return np.column_stack([0.5 * (x0 + x1), 0.5 * (y0 + y1), 0.5 * (x1 - x0), 0.5 * (y1 - y0)])


# ---------------------------------------------------------------- MJCF text
def _f(v: float) -> str:
    """Short exact-enough decimal (12 significant digits, no trailing zeros)."""
    s = f"{float(v):.12g}"
    return "0" if s == "-0" else s


def home_pose(occ: "OccupancyMap", params: WorldParams = WorldParams(),
              costmap_params: CostmapParams = CostmapParams()) -> tuple[float, float, float]:
    """(x, y, 0) at the centre of the non-wall cell farthest from any wall cell or the map edge.

    Worlds carry it as keyframe ``"home"`` so a viewer can drop the robot somewhere free.
    """
    from scipy import ndimage

    open_ = ~wall_mask(occ, params, costmap_params)
    padded = np.pad(open_, 1, constant_values=False)
    dist = ndimage.distance_transform_edt(padded)[1:-1, 1:-1]
    r, c = np.unravel_index(int(np.argmax(dist)), dist.shape)
    x, y = occ.frame.cell_to_world(int(r), int(c))
    return float(x), float(y), 0.0


def _source_name(occ: "OccupancyMap") -> str:
    return Path(occ.source).name if occ.source else "an in-memory map"


def _check_map(occ: "OccupancyMap", params: WorldParams) -> None:
    free = occ.free_mask()
    if params.unknown == "free":
        free = free | occ.unknown_mask()
    if not free.any():
        where = occ.source or "map"
        raise MapError(f"{where}: the map has no free cell, so a world built from it has no room for the robot")


def _overview_camera(occ: "OccupancyMap", params: WorldParams) -> str:
    f = occ.frame
    wx, wy = f.size_m
    cx, cy = f.origin_x + 0.5 * wx, f.origin_y + 0.5 * wy
    aspect = params.image_width / params.image_height
    # put the map's long side along the image's long side
    if (wx >= wy) == (aspect >= 1.0):
        xyaxes = "1 0 0 0 1 0"
        img_w, img_h = wx, wy
    else:
        xyaxes = "0 1 0 -1 0 0"
        img_w, img_h = wy, wx
    t = math.tan(math.radians(params.overview_fovy) / 2.0)
    half = max(0.5 * img_h, 0.5 * img_w / aspect) * 1.04
    z = half / t + params.wall_height
    return (f'<camera name="{OVERVIEW_CAMERA}" pos="{_f(cx)} {_f(cy)} {_f(z)}" xyaxes="{xyaxes}" '
            f'fovy="{_f(params.overview_fovy)}"/>')


def world_xml(occ: "OccupancyMap", params: WorldParams = WorldParams(), *, robot_include: str,
              name: str = "world", source: str | None = None,
              costmap_params: CostmapParams = CostmapParams(), rects: np.ndarray | None = None,
              obstacles: Sequence["Obstacle"] = (), actors: Sequence["Actor"] = (), walls: bool = True) -> str:
    """MJCF text of a world for ``occ``; ``robot_include`` is the include path of the robot file.

    ``costmap_params`` are those of the cost map the robot plans on: their lethal threshold
    says which cells are walls; ``rects`` a precomputed :func:`wall_rects`. ``obstacles`` and
    ``actors`` (:mod:`gpp_sim.world.obstacles`) are things the map does not hold. ``walls=False`` leaves
    the wall boxes out (keeping their default class): the base of a collision-pool physics model.
    """
    _check_map(occ, params)
    boxes = wall_boxes(occ, params, costmap_params, rects=rects) if walls else np.zeros((0, 4))
    f = occ.frame
    wx, wy = f.size_m
    cx, cy = f.origin_x + 0.5 * wx, f.origin_y + 0.5 * wy
    hz = 0.5 * params.wall_height
    fx, fy = 0.5 * wx + params.floor_margin, 0.5 * wy + params.floor_margin
    extent = math.hypot(wx, wy)
    lines = [
        f"<!-- Generated by gpp_sim.world.scene (generator {GENERATOR_VERSION}) from {source or _source_name(occ)}:",
        f"     {f.width} x {f.height} cells at {_f(f.resolution)} m, origin {_f(f.origin_x)} {_f(f.origin_y)};",
        f"     wall_height {_f(params.wall_height)}, unknown {params.unknown}, wall_tolerance "
        f"{_f(params.wall_tolerance)} m; {len(boxes)} wall boxes.",
        "     Regenerate with scripts/make_worlds.py (or gpp-sim world); do not edit by hand. -->",
        f'<mujoco model="{name}">',
        f'  <include file="{robot_include}"/>',
        f'  <statistic center="{_f(cx)} {_f(cy)} 0" extent="{_f(extent)}"/>',
        "  <visual>",
        f'    <global offwidth="{params.image_width}" offheight="{params.image_height}"/>',
        '    <headlight diffuse="0.5 0.5 0.5" ambient="0.3 0.3 0.3" specular="0 0 0"/>',
        '    <quality shadowsize="0"/>',
        "  </visual>",
        "  <default>",
        f'    <default class="{WALL_CLASS}">',
        f'      <geom type="box" group="{WALL_GROUP}" material="wall" friction="0.6 0.005 0.0001"/>',
        "    </default>",
        "  </default>",
        "  <asset>",
        '    <texture name="grid" type="2d" builtin="checker" rgb1="0.85 0.85 0.82" rgb2="0.75 0.75 0.72"'
        ' width="512" height="512"/>',
        '    <material name="floor" texture="grid" texrepeat="1 1" texuniform="true"/>',
        '    <material name="wall" rgba="0.45 0.5 0.6 1"/>',
        f'    <material name="obstacle" rgba="{" ".join(_f(c) for c in OBSTACLE_RGBA)}"/>',
        f'    <material name="actor" rgba="{" ".join(_f(c) for c in PERSON_RGBA)}"/>',
        "  </asset>",
        "  <worldbody>",
        '    <light name="sun" directional="true" castshadow="false" pos="0 0 10" dir="0.3 0.2 -1"'
        ' diffuse="0.6 0.6 0.6"/>',
        f'    <geom name="{FLOOR_GEOM}" type="plane" group="0" material="floor" '
        f'pos="{_f(cx)} {_f(cy)} 0" size="{_f(fx)} {_f(fy)} 0.05"/>',
        "    " + _overview_camera(occ, params),
    ]
    for k, (bx, by, sx, sy) in enumerate(boxes):
        lines.append(f'    <geom name="{WALL_PREFIX}{k}" class="{WALL_CLASS}" pos="{_f(bx)} {_f(by)} {_f(hz)}" '
                     f'size="{_f(sx)} {_f(sy)} {_f(hz)}"/>')
    lines += ["    " + o.mjcf(k) for k, o in enumerate(obstacles)]
    lines += ["    " + a.mjcf(k) for k, a in enumerate(actors)]
    hx, hy, hyaw = home_pose(occ, params, costmap_params)
    q = yaw_to_quat(hyaw)
    # qpos layout of the included robot: free joint (x y z qw qx qy qz), left and right wheel angles
    lines += ["  </worldbody>", "  <keyframe>",
              f'    <key name="home" qpos="{_f(hx)} {_f(hy)} 0 {_f(q[0])} 0 0 {_f(q[3])} 0 0"/>',
              "  </keyframe>", "</mujoco>", ""]
    return "\n".join(lines)


def _include_path(out_dir: Path) -> str:
    robot = models_dir() / MODEL_FILENAME
    try:
        return Path(os.path.relpath(robot, out_dir.resolve())).as_posix()
    except ValueError:  # different drive on Windows
        return robot.as_posix()


def world_file_text(occ: "OccupancyMap", out: str | os.PathLike, params: WorldParams = WorldParams(), *,
                    source: str | None = None) -> str:
    """The exact text :func:`write_world` writes to ``out`` (compare to check a file is up to date)."""
    out = Path(out)
    return world_xml(occ, params, robot_include=_include_path(out.parent), name=out.stem, source=source)


def write_world(occ: "OccupancyMap", out: str | os.PathLike, params: WorldParams = WorldParams(), *,
                source: str | None = None) -> Path:
    """Write the world MJCF to ``out``; the robot is included by a path relative to it."""
    out = Path(out)
    text = world_file_text(occ, out, params, source=source)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"{out}: cannot write the world file ({exc.strerror or exc})") from None
    return out


def map_yaml_files(folder: str | os.PathLike) -> list[Path]:
    """The ROS map YAMLs in ``folder`` (YAML files with an ``image`` key; scenario files are skipped)."""
    import yaml

    out = []
    for p in sorted(Path(folder).glob("*.yaml")):
        try:
            doc = yaml.safe_load(p.read_text(encoding="utf-8"))
        except (OSError, yaml.YAMLError, UnicodeDecodeError):
            continue
        if isinstance(doc, dict) and isinstance(doc.get("image"), str):
            out.append(p)
    return out


# ---------------------------------------------------------------- compiled models
def _place(spec, start) -> None:
    if start is None:
        return
    x, y, yaw = (float(v) for v in start)
    if not all(math.isfinite(v) for v in (x, y, yaw)):
        raise ConfigError(f"start pose must be finite numbers, got {start!r}")
    body = spec.body(BASE_BODY)
    body.pos = [x, y, 0.0]
    body.quat = yaw_to_quat(yaw)


def world_spec(occ: "OccupancyMap", params: WorldParams = WorldParams(), *,
               start: tuple[float, float, float] | None = None, name: str = "world",
               costmap_params: CostmapParams = CostmapParams(), rects: np.ndarray | None = None,
               obstacles: Sequence["Obstacle"] = (), actors: Sequence["Actor"] = (),
               walls: bool = True) -> "mujoco.MjSpec":
    """The world for ``occ`` as an uncompiled ``MjSpec`` (``walls=False``: without the wall boxes)."""
    import mujoco

    xml = world_xml(occ, params, robot_include=(models_dir() / MODEL_FILENAME).as_posix(), name=name,
                    costmap_params=costmap_params, rects=rects, obstacles=obstacles, actors=actors, walls=walls)
    spec = mujoco.MjSpec.from_string(xml)
    _place(spec, start)
    return spec


def build_world_model(occ: "OccupancyMap", params: WorldParams = WorldParams(), *,
                      start: tuple[float, float, float] | None = None,
                      name: str = "world", costmap_params: CostmapParams = CostmapParams(),
                      rects: np.ndarray | None = None, obstacles: Sequence["Obstacle"] = (),
                      actors: Sequence["Actor"] = ()) -> "mujoco.MjModel":
    """Compiled world for ``occ`` with the robot's initial pose (qpos0) at ``start`` (x, y, yaw)."""
    return world_spec(occ, params, start=start, name=name, costmap_params=costmap_params, rects=rects,
                      obstacles=obstacles, actors=actors).compile()


def load_world(path: str | os.PathLike, *, start: tuple[float, float, float] | None = None) -> "mujoco.MjModel":
    """Compile a world file (e.g. worlds/hospital.xml), optionally moving the robot's qpos0 to ``start``."""
    import mujoco

    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"{p}: world file not found (make one with gpp-sim world --map MAP --out {p})")
    try:
        spec = mujoco.MjSpec.from_file(str(p))
        _place(spec, start)
        return spec.compile()
    except ValueError as exc:
        raise ConfigError(f"{p}: not a loadable MuJoCo world ({str(exc).splitlines()[0]})") from None


def plane_world_xml(*, size: float = 50.0) -> str:
    """The robot alone on a floor plane (the baseline of world benchmarks and drive checks)."""
    robot = (models_dir() / MODEL_FILENAME).as_posix()
    return (f'<mujoco model="plane"><include file="{robot}"/>'
            '<worldbody><light name="sun" directional="true" castshadow="false" pos="0 0 10" dir="0 0 -1"/>'
            f'<geom name="{FLOOR_GEOM}" type="plane" size="{_f(size)} {_f(size)} 0.05"/></worldbody></mujoco>')


def build_plane_model(*, start: tuple[float, float, float] | None = None) -> "mujoco.MjModel":
    import mujoco

    spec = mujoco.MjSpec.from_string(plane_world_xml())
    _place(spec, start)
    return spec.compile()


def wall_geom_ids(model) -> np.ndarray:
    """Ids of the wall geoms (static world geoms in the wall group, named ``wall_<k>``)."""
    ids = np.flatnonzero((model.geom_bodyid == 0) & (model.geom_group == WALL_GROUP))
    return ids.astype(np.int32)


# ---------------------------------------------------------------- world <-> cost map agreement
@dataclass(frozen=True)
class AgreementViolation:
    """A wall box face nearer than the inscribed radius to the centre of a usable cell."""

    geom: str
    row: int
    col: int
    cost: int
    distance_m: float


def world_agreement(model, cost: np.ndarray, frame, inscribed_radius: float) -> list[AgreementViolation]:
    """Every (wall geom, usable cell) pair whose box face lies within ``inscribed_radius`` of the
    cell's centre, measured on the compiled model's boxes (any yaw-free box, merged or not)
    against the cost map the planner uses. Empty when the world and the cost map agree."""
    ids = wall_geom_ids(model)
    usable = usable_cells(cost)
    res = frame.resolution
    out: list[AgreementViolation] = []
    r = float(inscribed_radius)
    for g in ids:
        cx, cy = model.geom_pos[g, :2]
        hx, hy = model.geom_size[g, :2]
        # cells whose centres can lie within r of the box
        c0 = max(int(math.floor((cx - hx - r - frame.origin_x) / res)), 0)
        c1 = min(int(math.ceil((cx + hx + r - frame.origin_x) / res)), frame.width)
        r0 = max(int(math.floor((cy - hy - r - frame.origin_y) / res)), 0)
        r1 = min(int(math.ceil((cy + hy + r - frame.origin_y) / res)), frame.height)
        if c0 >= c1 or r0 >= r1:
            continue
        win = usable[r0:r1, c0:c1]
        if not win.any():
            continue
        xs = frame.origin_x + (np.arange(c0, c1) + 0.5) * res
        ys = frame.origin_y + (np.arange(r0, r1) + 0.5) * res
        dx = np.maximum(np.abs(xs - cx) - hx, 0.0)
        dy = np.maximum(np.abs(ys - cy) - hy, 0.0)
        d = np.hypot(dy[:, None], dx[None, :])
        bad = win & (d < r - 1e-9)
        for i, k in zip(*np.nonzero(bad)):
            out.append(AgreementViolation(model.geom(int(g)).name, r0 + int(i), c0 + int(k),
                                          int(cost[r0 + i, c0 + k]), float(d[i, k])))
    return out


def check_world_agreement(model, cost: np.ndarray, frame, inscribed_radius: float, *, where: str = "map") -> None:
    """Raise ``MapError`` naming the first violation of :func:`world_agreement`."""
    bad = world_agreement(model, cost, frame, inscribed_radius)
    if bad:
        v = min(bad, key=lambda b: b.distance_m)
        raise MapError(f"{where}: {len(bad)} usable cost-map cells lie nearer than the inscribed radius "
                       f"{inscribed_radius:g} m to a wall face (nearest: {v.geom} at {v.distance_m:.3f} m from "
                       f"cell row {v.row}, col {v.col}, cost {v.cost}); the world and the cost map disagree")
