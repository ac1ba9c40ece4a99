"""Cost maps fed by the scan: costmap_2d's ObstacleLayer, a layered global cost map and a
rolling local cost map (Nav2's semantics and parameter names).

ObstacleLayer: an update uses the scans in the observation buffer: with
``observation_persistence`` 0 (the default) only the newest one, else every scan that
came within that many seconds of the newest (costmap_2d's ObservationBuffer, so a
cost map updated at 1 Hz marks from one scan, not from the five a 5 Hz lidar took
since). Each update first clears, for every scan ray with a return, the cells
from the sensor to the hit point (ray traced, at most ``raytrace_max_range``), then
marks LETHAL the hit cells nearer than ``obstacle_max_range``. The cell marked is the one
the ray enters at the hit (half a cell past the hit point): a surface is the boundary of
the solid behind it, and where a wall face lies on a cell boundary (as every wall the
map extrudes does) the hit point itself falls in front of it for half the rays under
1 cm range noise, which would thicken every wall by a cell; rays without a return
neither clear nor mark (``inf_is_valid`` false, Nav2's default), or with ``inf_is_valid`` they
read ``range_max`` less 0.1 mm, as ObstacleLayer's laserScanValidInfCallback rewrites them (so
they clear out to ``raytrace_max_range`` and mark only where ``obstacle_max_range`` exceeds
``range_max``); cells under the footprint are cleared
(``footprint_clearing_enabled``). The layer is combined with the static layer by
maximum (costmap_2d's updateWithMax: a mark or a cleared cell overwrites the static layer's
unknown, clearing never lowers a known static cost; ``combination_method`` 2 leaves unknown
cells alone), and the inflation layer runs on top. The global cost map re-inflates
only the window round the cells that changed (inflation is local), so an update costs
about as much as the scans' ray tracing; the local cost map is a small rolling window
(obstacle + inflation, no static layer, as in Nav2's default local cost map).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, Iterable, Mapping

import numpy as np
from ..kernels import njit

from ..map.costmap import (FREE_SPACE, INSCRIBED, LETHAL, NO_INFORMATION, STAMP_PER_CELL, Costmap, CostmapParams,
                            InflationKernel, _combine, _edge_cells, _stamp, inflate)
from ..errors import ConfigError
from ..param_reader import read_dataclass
from ..map.grid import GridFrame


def _positive(owner: str, name: str, v: Any, *, allow_zero: bool = False) -> None:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0 or (
            v == 0 and not allow_zero):
        raise ConfigError(f"{owner}: {name} must be a number {'>=' if allow_zero else '>'} 0, got {v!r}")


@dataclass(frozen=True)
class ObstacleLayerParams:
    """Nav2 ObstacleLayer parameters (layer keys and its one observation source, the scan).

    ``enabled`` false: the layer neither marks nor clears. ``clearing`` / ``marking``:
    the source's flags. ``combination_method``: 1 maximum (Nav2's default), 2 maximum
    without overwriting cells the static layer has as unknown. ``inf_is_valid``: the source's
    flag; a ray without a return is then a reading of the scan's ``range_max`` less
    :data:`INF_EPSILON`."""

    enabled: bool = True
    obstacle_max_range: float = 2.5
    obstacle_min_range: float = 0.0
    raytrace_max_range: float = 3.0
    raytrace_min_range: float = 0.0
    footprint_clearing_enabled: bool = True
    combination_method: int = 1
    observation_persistence: float = 0.0   # s a scan stays in the buffer; 0: only the newest one
    clearing: bool = True
    marking: bool = True
    inf_is_valid: bool = False

    def __post_init__(self) -> None:
        for f in ("obstacle_max_range", "raytrace_max_range"):
            _positive("obstacle layer", f, getattr(self, f))
        for f in ("obstacle_min_range", "raytrace_min_range", "observation_persistence"):
            _positive("obstacle layer", f, getattr(self, f), allow_zero=True)
        if self.combination_method not in COMBINATION_METHODS:
            raise ConfigError(f"combination_method must be one of {sorted(COMBINATION_METHODS)} "
                              f"({', '.join(COMBINATION_METHODS.values())}), got {self.combination_method!r}")

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any], *, source: str = "parameters") -> "ObstacleLayerParams":
        return read_dataclass(cls, values, source=source)


#: m below ``range_max`` that an ``inf_is_valid`` source reads a no-return ray as (laserScanValidInfCallback's epsilon)
INF_EPSILON = 0.0001
#: costmap_2d's CombinationMethod values simulated here (0, Overwrite, is not).
COMBINATION_METHODS = {1: "maximum", 2: "maximum without overwriting unknown"}
#: The layer kinds a cost map can run, by Nav2 plugin class.
LAYER_KINDS = {"StaticLayer": "static", "ObstacleLayer": "obstacle", "VoxelLayer": "obstacle",
               "InflationLayer": "inflation"}


@dataclass(frozen=True)
class LayeredCostmapParams:
    """One cost map: update rate, rolling-window size (Nav2 names; local defaults 3 x 3 m, 0.05 m,
    5 Hz), the layers its ``plugins`` list loads (kinds of :data:`LAYER_KINDS`, in order) and
    its own obstacle layer's parameters."""

    update_frequency: float = 1.0
    rolling_window: bool = False
    width: float = 3.0
    height: float = 3.0
    resolution: float = 0.05
    layers: tuple[str, ...] = ("static", "obstacle", "inflation")
    obstacle_layer: ObstacleLayerParams = ObstacleLayerParams()

    def __post_init__(self) -> None:
        for f in ("update_frequency", "width", "height", "resolution"):
            _positive("cost map", f, getattr(self, f))
        bad = [k for k in self.layers if k not in LAYER_KINDS.values()]
        if bad:
            raise ConfigError(f"layers must be among {sorted(set(LAYER_KINDS.values()))}, got {bad[0]!r}")

    def runs(self, kind: str) -> bool:
        """Whether the layer of ``kind`` is loaded (and, for the obstacle layer, enabled)."""
        return kind in self.layers and (kind != "obstacle" or self.obstacle_layer.enabled)

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any], *, source: str = "parameters",
                     base: "LayeredCostmapParams | None" = None) -> "LayeredCostmapParams":
        """Update settings from ``values`` over ``base``; the obstacle layer's keys from the same mapping."""
        base = base or cls()
        fixed = {"layers": base.layers,
                 "obstacle_layer": read_dataclass(ObstacleLayerParams, {**base.obstacle_layer.__dict__, **values},
                                                  source=source)}
        return read_dataclass(cls, {**{k: v for k, v in base.__dict__.items() if k not in fixed}, **values},
                              source=source, fixed=fixed)


GLOBAL_COSTMAP = LayeredCostmapParams(update_frequency=1.0)
LOCAL_COSTMAP = LayeredCostmapParams(update_frequency=5.0, rolling_window=True, layers=("obstacle", "inflation"))


@njit(cache=True)
def _grow(bbox, r, c):
    """Grow the bounds ``(r0, c0, r1, c1)`` (ends exclusive) over cell (r, c)."""
    bbox[0] = min(bbox[0], r)
    bbox[1] = min(bbox[1], c)
    bbox[2] = max(bbox[2], r + 1)
    bbox[3] = max(bbox[3], c + 1)


#: Cells a point is snapped by before flooring: a hit rebuilt from (angle, range) lies some 1e-16 m
#: off where it was, which moves a point on a cell boundary into the cell before it.
_SNAP = 1e-9


@njit(cache=True)
def _cos_sin(angles):
    """``math.cos`` and ``math.sin`` of each angle (what :func:`_trace` would compute per ray)."""
    c = np.empty(angles.shape[0])
    s = np.empty(angles.shape[0])
    for i in range(angles.shape[0]):
        c[i] = math.cos(angles[i])
        s[i] = math.sin(angles[i])
    return c, s


@njit(cache=True)
def _trace(grid, frame_x0, frame_y0, res, origin, rot, cos_a, sin_a, ranges, clear_max, clear_min, mark_max, mark_min,
           mark_depth, do_clear, do_mark, bbox):
    """One scan: clear along every ray with a return, then mark the hits; grow ``bbox``
    (r0, c0, r1, c1) over changed cells. A hit is the reading along its ray in the sensor
    frame (``rot``: sensor to world), taken to the floor plane. Clearing runs from
    ``clear_min`` to ``clear_max`` along the ray (a hit nearer than ``clear_min`` clears
    nothing), marking takes hits in [``mark_min``, ``mark_max``), as costmap_2d's
    raytraceLine and ObstacleLayer do; a hit at the sensor itself marks the sensor's cell.
    ``cos_a``, ``sin_a``: the cosines and sines of the rays' angles (:func:`_cos_sin`)."""
    h, w = grid.shape
    ox, oy = origin[0], origin[1]
    oc = int(math.floor((ox - frame_x0) / res))
    orow = int(math.floor((oy - frame_y0) / res))
    n = ranges.shape[0]
    ex = np.empty(n)
    ey = np.empty(n)
    for i in range(n):
        lx = ranges[i] * cos_a[i]
        ly = ranges[i] * sin_a[i]
        ex[i] = ox + (lx * rot[0, 0] + ly * rot[0, 1])
        ey[i] = oy + (lx * rot[1, 0] + ly * rot[1, 1])
    for i in range(n):
        if not do_clear or not math.isfinite(ranges[i]):
            continue
        dx, dy = ex[i] - ox, ey[i] - oy
        d = math.hypot(dx, dy)
        if d <= clear_min or d <= 0:
            continue
        s = min(1.0, clear_max / d)
        tx, ty = ox + dx * s, oy + dy * s
        c1 = int(math.floor((tx - frame_x0) / res + _SNAP))
        r1 = int(math.floor((ty - frame_y0) / res + _SNAP))
        # Bresenham from the cell clear_min along the ray to the clipped end cell, end cell included
        c = int(math.floor((ox + dx * (clear_min / d) - frame_x0) / res)) if clear_min > 0 else oc
        r = int(math.floor((oy + dy * (clear_min / d) - frame_y0) / res)) if clear_min > 0 else orow
        dc, dr = abs(c1 - c), abs(r1 - r)
        sc = 1 if c1 >= c else -1
        sr = 1 if r1 >= r else -1
        err = dc - dr
        entered = False
        while True:
            if 0 <= r < h and 0 <= c < w:
                entered = True
                if grid[r, c] != FREE_SPACE:
                    grid[r, c] = FREE_SPACE
                    _grow(bbox, r, c)
            elif entered:
                break  # row and column only move one way: a line that left the grid never comes back
            if c == c1 and r == r1:
                break
            e2 = 2 * err
            if e2 > -dr:
                err -= dr
                c += sc
            if e2 < dc:
                err += dc
                r += sr
    for i in range(n):
        if not do_mark or not math.isfinite(ranges[i]):
            continue
        d = math.hypot(ex[i] - ox, ey[i] - oy)
        if d >= mark_max or d < mark_min:
            continue
        # the cell the ray enters at the hit: half a cell past the hit point (the sensor's own cell at d = 0)
        f = 1.0 + mark_depth / d if d > 0 else 1.0
        c = int(math.floor((ox + (ex[i] - ox) * f - frame_x0) / res + _SNAP))
        r = int(math.floor((oy + (ey[i] - oy) * f - frame_y0) / res + _SNAP))
        if 0 <= r < h and 0 <= c < w and grid[r, c] != LETHAL:
            grid[r, c] = LETHAL
            _grow(bbox, r, c)


@njit(cache=True)
def _clear_cells(grid, rows, cols, bbox):
    """Make the listed cells (those on the grid) FREE; grow ``bbox`` over the ones that change."""
    h, w = grid.shape
    for k in range(rows.size):
        r, c = rows[k], cols[k]
        if 0 <= r < h and 0 <= c < w and grid[r, c] != FREE_SPACE:
            grid[r, c] = FREE_SPACE
            _grow(bbox, r, c)


@njit(cache=True)
def _marks_window(static, grid, a0, a1, b0, b1, overwrite):
    """The window's scan marks off the static layer's lethal cells (and, without ``overwrite``, off
    its unknown cells) as LETHAL on FREE, and whether there is any."""
    win = np.zeros((a1 - a0, b1 - b0), np.uint8)
    found = False
    for r in range(a0, a1):
        for c in range(b0, b1):
            st = static[r, c]
            if grid[r, c] == LETHAL and st != LETHAL and (overwrite or st != NO_INFORMATION):
                win[r - a0, c - b0] = LETHAL
                found = True
    return win, found


@njit(cache=True)
def _fold_window(cost, base, seen_base, static, grid, nm, i0, i1, j0, j1, a0, b0, overwrite, any_marks, unknown_min):
    """The window's costs: the static layer's inflation (``seen_base`` where the scans saw a static
    unknown cell, with ``overwrite``), combined by maximum with the marks' inflation ``nm`` (its
    window's origin at (a0, b0)); a cell still unknown stays unknown unless that reaches ``unknown_min``.
    False, the window part-written, when a cell needs ``seen_base`` and it is empty (0 x 0)."""
    for r in range(i0, i1):
        for c in range(j0, j1):
            unknown = static[r, c] == NO_INFORMATION
            b = base[r, c]
            if overwrite and unknown and grid[r, c] != NO_INFORMATION:
                if seen_base.shape[0] == 0:
                    return False
                b = seen_base[r, c]
                unknown = False
            if not any_marks:
                cost[r, c] = b
                continue
            o = max(FREE_SPACE if b == NO_INFORMATION else b, nm[r - a0, c - b0])
            cost[r, c] = NO_INFORMATION if unknown and o < unknown_min else o
    return True


#: what :func:`_reinflate_window` returns
_DONE, _NEEDS_SEEN, _TOO_MANY_MARKS = 0, 1, 2


@njit(cache=True)
def _reinflate_window(cost, base, seen_base, static, grid, kernel, solid, a0, a1, b0, b1, i0, i1, j0, j1,
                      overwrite, unknown_min, per_cell):
    """:meth:`GlobalCostmap._reinflate` in one call, when the window's marks are few enough to
    stamp (:func:`gpp_sim.map.costmap.inflate`'s own rule, ``per_cell``): the marks window, its
    inflation (edge cells, stamp, combine: the same kernels) and the fold. ``_NEEDS_SEEN`` when a
    cell needs ``seen_base`` and it is empty; ``_TOO_MANY_MARKS`` (nothing written) when the
    marks are many (the caller inflates them by the envelope)."""
    win, any_marks = _marks_window(static, grid, a0, a1, b0, b1, overwrite)
    nm = win
    if any_marks:
        rows, cols = _edge_cells(win)
        k = kernel.shape[0] // 2
        if rows.size * (2 * k + 1) ** 2 >= per_cell * win.size:
            return _TOO_MANY_MARKS
        nm = _combine(win, _stamp(win, rows, cols, kernel, solid), unknown_min)
    if not _fold_window(cost, base, seen_base, static, grid, nm, i0, i1, j0, j1, a0, b0, overwrite, any_marks,
                        unknown_min):
        return _NEEDS_SEEN
    return _DONE


_NO_SEEN = np.zeros((0, 0), np.uint8)


class ObstacleLayer:
    """Marks and clears from scans on a grid of ``frame`` (LETHAL / FREE / NO_INFORMATION)."""

    def __init__(self, frame: GridFrame, params: ObstacleLayerParams = ObstacleLayerParams(), *,
                 default: int = NO_INFORMATION):
        self.frame = frame
        self.params = params
        self.default = default
        self.grid = np.full(frame.shape, default, dtype=np.uint8)
        self._trig: tuple = (np.zeros(0), None, None)   # (a copy of the angles, their cosines, their sines)
        self._trig_source = None       # the array they were last taken from

    def _trig_of(self, angles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The rays' cosines and sines, computed again only when the angles differ from the last
        scan's (a lidar's scans share theirs: one read-only array, known by identity); in the
        angles' own precision, as ``_trace`` had them."""
        src, c, s = self._trig
        if angles is self._trig_source and not angles.flags.writeable:
            return c, s
        if src.shape != angles.shape or src.dtype != angles.dtype or not np.array_equal(src, angles):
            c, s = _cos_sin(np.ascontiguousarray(angles))
            self._trig = (angles.copy(), c, s)
        self._trig_source = angles
        return c, s

    def reset(self) -> None:
        self.grid.fill(self.default)

    def update(self, scans: Iterable, footprint_cells: tuple[np.ndarray, np.ndarray] | None = None
               ) -> tuple[int, int, int, int] | None:
        """Apply scans (and footprint clearing); the changed cells' bounds ``(r0, c0, r1, c1)`` or None."""
        f, p = self.frame, self.params
        bbox = np.array([f.height, f.width, 0, 0], dtype=np.int64)
        if not p.enabled:
            return None
        for scan in scans:
            cos_a, sin_a = self._trig_of(scan.angles)
            ranges = scan.ranges
            if p.inf_is_valid and math.isfinite(scan.range_max):
                ranges = np.where(ranges == math.inf, np.float64(scan.range_max - INF_EPSILON), ranges)
            _trace(self.grid, f.origin_x, f.origin_y, f.resolution, scan.origin, scan.rotation, cos_a, sin_a,
                   ranges, p.raytrace_max_range, p.raytrace_min_range, p.obstacle_max_range,
                   p.obstacle_min_range, 0.5 * f.resolution, p.clearing, p.marking, bbox)
        if footprint_cells is not None and p.footprint_clearing_enabled:
            _clear_cells(self.grid, footprint_cells[0], footprint_cells[1], bbox)
        if bbox[0] >= bbox[2]:
            return None
        return int(bbox[0]), int(bbox[1]), int(bbox[2]), int(bbox[3])

    def shift_to(self, frame: GridFrame) -> None:
        """Move a rolling window to ``frame`` (same size and resolution), keeping the overlap."""
        old, res = self.frame, self.frame.resolution
        dc = int(round((frame.origin_x - old.origin_x) / res))
        dr = int(round((frame.origin_y - old.origin_y) / res))
        if dc == 0 and dr == 0:
            self.frame = frame
            return
        new = np.full(frame.shape, self.default, dtype=np.uint8)
        h, w = frame.shape
        r0, r1 = max(dr, 0), min(h + dr, h)
        c0, c1 = max(dc, 0), min(w + dc, w)
        if r0 < r1 and c0 < c1:
            new[r0 - dr:r1 - dr, c0 - dc:c1 - dc] = self.grid[r0:r1, c0:c1]
        self.grid = new
        self.frame = frame


def _inflation_cells(params: CostmapParams, resolution: float) -> int:
    """How far (cells) a lethal cell's inflation or inscribed zone reaches."""
    reach = max(params.inflation_radius, params.inscribed_radius + resolution * math.sqrt(0.5))
    return int(math.ceil(reach / resolution)) + 1


def _flushed(name: str) -> property:
    """An attribute read after the queued updates have run (:class:`_Deferred`)."""
    key = "_" + name

    def get(self):
        if self._pending:
            self._flush()
        return self.__dict__[key]

    def set(self, value):
        self.__dict__[key] = value

    return property(get, set, doc=f"``{name}`` once every queued update has run")


class _Deferred:
    """A cost map whose updates may be queued (``defer``) and run, in order, when something first
    reads the map (its cost, snapshot, obstacle layer, ``current`` or update count), so a loop
    whose readers skip a period (a learning agent's own commands, no cost-map observation)
    computes nothing for it; each queued update keeps its own inputs (scans, pose), so the map
    read is the one the updates would have made one by one. ``update`` runs at once. The
    queue holds at most :data:`MAX_PENDING` updates (their scans), then runs: the memory stays
    bounded; an episode that ends before its maps are read drops what is queued."""

    #: updates queued before the queue runs anyway (at 5 Hz about 50 s of scans, some 0.8 MB)
    MAX_PENDING = 256

    def defer(self, *args) -> None:
        """Queue ``update(*args)``."""
        if len(self._pending) >= self.MAX_PENDING:
            self._flush()
        self._pending.append(args)

    def _flush(self) -> None:
        pending, self._pending = self._pending, []
        for args in pending:
            self._update(*args)

    def update(self, *args):
        """Run the queue, then this update."""
        if self._pending:
            self._flush()
        return self._update(*args)


class GlobalCostmap(_Deferred):
    """Static + obstacle + inflation layers on the map's frame; ``costmap`` is the latest snapshot.

    The obstacle layer runs only when ``update`` loads it (its ``layers``) and it is enabled;
    the static and inflation layers are the map's own cost map (the MuJoCo world is built
    from it), so they always run here."""

    def __init__(self, static: np.ndarray, frame: GridFrame, params: CostmapParams,
                 update: LayeredCostmapParams = GLOBAL_COSTMAP, *, inflated: np.ndarray | None = None):
        """``inflated``: ``static`` already inflated with ``params`` (saves inflating the map again)."""
        self._pending: list = []
        self.static = static
        self.frame = frame
        self.params = params
        self.update_params = update
        self.obstacles = ObstacleLayer(frame, update.obstacle_layer)
        self._marks_run = update.runs("obstacle")
        self.cost = (inflate(static, frame.resolution, params) if inflated is None
                     else np.array(inflated, dtype=np.uint8, copy=True))
        self._base = self.cost.copy()  # static + inflation: what clearing the layer returns to
        self.costmap = Costmap(self.cost.copy(), frame, params)
        self._reach = _inflation_cells(params, frame.resolution)
        self._kernel = InflationKernel(frame.resolution, params)
        self._seen_base: np.ndarray | None = None
        self.updates = 0

    def _base_seen(self) -> np.ndarray:
        """The static layer's inflation with its unknown cells taken as FREE: what a cell the scans
        have seen (cleared or marked) over static unknown gets from the static walls."""
        if self._seen_base is None:
            known = np.where(self.static == NO_INFORMATION, np.uint8(FREE_SPACE), self.static)
            self._seen_base = inflate(known, self.frame.resolution, self.params, kernel=self._kernel)
        return self._seen_base

    def _reinflate(self, bbox) -> None:
        """Re-inflate the window round ``bbox``. Inflation is a maximum over lethal cells of a
        cost falling with distance, so static + marks inflated equals the static layer's
        inflation (kept in ``_base``) and the marks' own inflation, combined by maximum with
        costmap_2d's unknown-cell rule: only the few marks are inflated here, and of those only
        the ones off the static layer's lethal cells (the rest lie inside what ``_base`` inflates)."""
        r0, c0, r1, c1 = bbox
        h, w = self.frame.shape
        R = self._reach
        a0, b0, a1, b1 = max(r0 - 2 * R, 0), max(c0 - 2 * R, 0), min(r1 + 2 * R, h), min(c1 + 2 * R, w)
        i0, j0, i1, j1 = max(r0 - R, 0), max(c0 - R, 0), min(r1 + R, h), min(c1 + R, w)
        overwrite = self._obstacles.params.combination_method == 1    # 2: MaxWithoutUnknownOverwrite
        grid, p, k = self._obstacles.grid, self.params, self._kernel
        unknown_min = 1 if p.inflate_unknown else INSCRIBED
        # scan-seen cells over static unknown: no longer unknown, the static walls' inflation applies
        # there (``_base_seen``, built when a window first needs it)
        def fold(seen) -> int:
            code = _reinflate_window(self._cost, self._base, seen, self.static, grid, k.kernel, k.solid, a0, a1, b0,
                                     b1, i0, i1, j0, j1, overwrite, unknown_min, STAMP_PER_CELL[p.solid_cells])
            if code == _TOO_MANY_MARKS:       # the envelope inflates the many marks
                win, _ = _marks_window(self.static, grid, a0, a1, b0, b1, overwrite)
                nm = inflate(win, self.frame.resolution, p, kernel=k)
                code = _DONE if _fold_window(self._cost, self._base, seen, self.static, grid, nm, i0, i1, j0, j1,
                                             a0, b0, overwrite, True, unknown_min) else _NEEDS_SEEN
            return code

        if fold(_NO_SEEN if self._seen_base is None else self._seen_base) == _NEEDS_SEEN:
            fold(self._base_seen())

    cost = _flushed("cost")
    costmap = _flushed("costmap")
    obstacles = _flushed("obstacles")
    updates = _flushed("updates")

    def _update(self, scans, footprint_cells=None) -> bool:
        """Fold ``scans`` in (and clear ``footprint_cells``: (rows, cols), or a function of the
        frame giving them) and publish a new snapshot; whether any cost changed."""
        self._updates += 1
        if callable(footprint_cells):
            footprint_cells = footprint_cells(self.frame)
        bbox = self._obstacles.update(scans, footprint_cells) if self._marks_run else None
        if bbox is None:
            return False
        self._reinflate(bbox)
        self._costmap = Costmap(self._cost.copy(), self.frame, self.params)
        return True

    def clear(self) -> None:
        """ClearEntireCostmap: forget every mark (back to the static layer)."""
        self._flush()
        self._obstacles.reset()
        self._cost[:] = self._base
        self._costmap = Costmap(self._cost.copy(), self.frame, self.params)


class LocalCostmap(_Deferred):
    """Rolling window round the robot: obstacle + inflation layers (Nav2's default local cost map),
    each run only when ``update`` loads it (a static layer is never run here)."""

    cost = _flushed("cost")
    obstacles = _flushed("obstacles")
    updates = _flushed("updates")
    current = _flushed("current")

    def __init__(self, params: CostmapParams, update: LayeredCostmapParams = LOCAL_COSTMAP):
        self._pending: list = []
        self.params = replace(params, solid_cells=False)
        self.update_params = update
        layer = update.obstacle_layer if update.runs("obstacle") else replace(update.obstacle_layer, enabled=False)
        res = update.resolution
        self._w = max(int(round(update.width / res)), 1)
        self._h = max(int(round(update.height / res)), 1)
        self.obstacles = ObstacleLayer(self._frame_at(0.0, 0.0), layer, default=FREE_SPACE)
        self.cost = np.zeros((self._h, self._w), dtype=np.uint8)
        self._kernel = InflationKernel(res, self.params)
        self.updates = 0
        self.current = True   # costmap_2d's isCurrent: false from a clear until the next update

    @property
    def frame(self) -> GridFrame:
        return self.obstacles.frame

    def _frame_at(self, x: float, y: float) -> GridFrame:
        res = self.update_params.resolution
        ox = math.floor((x - 0.5 * self._w * res) / res) * res
        oy = math.floor((y - 0.5 * self._h * res) / res) * res
        return GridFrame(self._w, self._h, res, ox, oy)

    def _update(self, scans, pose, footprint_cells_fn=None) -> None:
        """Roll to ``pose``, fold ``scans`` in, re-inflate (the window is small)."""
        self._updates += 1
        self._obstacles.shift_to(self._frame_at(pose[0], pose[1]))
        cells = footprint_cells_fn(self._obstacles.frame) if footprint_cells_fn is not None else None
        self._obstacles.update(scans, cells)
        self._cost = (self._kernel.inflate(self._obstacles.grid)
                     if self.update_params.runs("inflation") else self._obstacles.grid.copy())
        self._current = True

    def clear(self) -> None:
        """ClearEntireCostmap: the obstacle layer's reset, which also makes the map not current
        until its next update (re-marked there from the observation buffer, which a clear keeps)."""
        self._flush()
        self._obstacles.reset()
        self._cost.fill(FREE_SPACE)
        self._current = False

    def cost_at(self, x: float, y: float) -> int:
        """Cost under (x, y); FREE outside the window."""
        r, c = self.frame.world_to_cell(x, y)
        if 0 <= r < self._h and 0 <= c < self._w:
            return int(self.cost[r, c])
        return FREE_SPACE

    def in_collision(self, x: float, y: float) -> bool:
        """Nav2's check for a circular robot: the centre cell at INSCRIBED or above (unknown is free here)."""
        c = self.cost_at(x, y)
        return INSCRIBED <= c < NO_INFORMATION
