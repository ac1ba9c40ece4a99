"""ROS costmap_2d-compatible global cost map: static layer plus inflation layer.

Values follow costmap_2d: FREE 0, INSCRIBED 253, LETHAL 254, NO_INFORMATION 255.
A cell at Euclidean distance d (metres, between cell centres) from the nearest
lethal cell gets 254 at d = 0, 253 for d <= inscribed radius,
floor(252 * exp(-cost_scaling_factor * (d - inscribed))) for d <= inflation_radius,
and keeps the larger of that and its static cost. Unknown cells are overwritten
only by costs >= 253, or by any non-zero cost with ``inflate_unknown``.

``solid_cells`` (off by default, on in the simulator) adds what costmap_2d leaves out:
it measures between cell centres, so a cell whose centre is 0.079 m from the face of a
lethal 0.05 m cell still gets a cost below INSCRIBED. A world that builds lethal cells
as solid squares needs INSCRIBED wherever the inscribed circle would reach into one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np
from ..kernels import njit

from ..param_reader import read_dataclass
from ..errors import ConfigError
from .grid import GridFrame

FREE_SPACE = 0
INSCRIBED = 253
LETHAL = 254
NO_INFORMATION = 255

#: ROS footprint of the TurtleBot3 Burger (metres, base_link frame).
TB3_BURGER_FOOTPRINT = ((-0.105, -0.105), (-0.105, 0.105), (0.041, 0.105), (0.041, -0.105))


@dataclass(frozen=True)
class CostmapParams:
    """Nav2 global cost map parameters (names as in nav2_params.yaml).

    ``footprint`` (a polygon) takes precedence over ``robot_radius`` for the
    inscribed and circumscribed radii, as in costmap_2d. ``track_unknown_space``,
    ``unknown_cost_value`` (the map value read as unknown, 0..255 as the byte is read
    unsigned; -1 is 255) and ``lethal_cost_threshold`` are the cost map node's keys the
    StaticLayer reads (:func:`static_layer`).
    """

    robot_radius: float = 0.105
    footprint: tuple[tuple[float, float], ...] | None = None
    inflation_radius: float = 0.55
    cost_scaling_factor: float = 10.0
    inflate_unknown: bool = False
    track_unknown_space: bool = True
    lethal_cost_threshold: int = 100
    unknown_cost_value: int = NO_INFORMATION
    solid_cells: bool = False

    def __post_init__(self) -> None:
        if not (math.isfinite(self.robot_radius) and self.robot_radius >= 0):
            raise ConfigError(f"robot_radius must be a finite number >= 0 m, got {self.robot_radius!r}")
        if not (math.isfinite(self.inflation_radius) and self.inflation_radius >= 0):
            raise ConfigError(f"inflation_radius must be a finite number >= 0 m, got {self.inflation_radius!r}")
        if not (math.isfinite(self.cost_scaling_factor) and self.cost_scaling_factor >= 0):
            raise ConfigError(f"cost_scaling_factor must be finite and >= 0, got {self.cost_scaling_factor!r}")
        if not 1 <= int(self.lethal_cost_threshold) <= 100:
            raise ConfigError(f"lethal_cost_threshold must be in 1..100, got {self.lethal_cost_threshold!r}")
        if not -1 <= int(self.unknown_cost_value) <= 255:
            raise ConfigError(f"unknown_cost_value must be in -1..255 (a map byte; -1 is 255), "
                              f"got {self.unknown_cost_value!r}")
        object.__setattr__(self, "unknown_cost_value", int(self.unknown_cost_value) & 0xFF)
        if self.footprint is not None:
            try:
                pts = tuple((float(x), float(y)) for x, y in self.footprint)
            except (TypeError, ValueError):
                raise ConfigError(f"footprint must be a list of [x, y] points in metres, got {self.footprint!r}") from None
            if not all(math.isfinite(v) for p in pts for v in p):
                raise ConfigError(f"footprint points must be finite, got {self.footprint!r}")
            if len(pts) < 3:
                raise ConfigError(f"footprint needs at least 3 points [[x, y], ...], got {self.footprint!r}")
            object.__setattr__(self, "footprint", pts)

    @property
    def inscribed_radius(self) -> float:
        if self.footprint is None:
            return self.robot_radius
        pts = np.asarray(self.footprint + (self.footprint[0],))
        best = math.inf
        for (x0, y0), (x1, y1) in zip(pts[:-1], pts[1:]):
            dx, dy = x1 - x0, y1 - y0
            t = 0.0 if dx == dy == 0 else max(0.0, min(1.0, -(x0 * dx + y0 * dy) / (dx * dx + dy * dy)))
            best = min(best, math.hypot(x0 + t * dx, y0 + t * dy))
        return best

    @property
    def circumscribed_radius(self) -> float:
        if self.footprint is None:
            return self.robot_radius
        return max(math.hypot(x, y) for x, y in self.footprint)

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any], *, source: str = "parameters") -> "CostmapParams":
        """Build from a flat dict (e.g. YAML), ignoring keys of other components (types and ranges checked)."""
        return read_dataclass(cls, values, source=source)


def cost_of_distance(d_m, inscribed: float, inflation_radius: float, scaling: float):
    """costmap_2d's computeCost for distances in metres (scalar or array); 0 beyond the radius."""
    d = np.asarray(d_m, dtype=np.float64)
    factor = np.exp(-scaling * (d - inscribed))
    out = np.floor((INSCRIBED - 1) * factor).astype(np.int64)
    out = np.where(d <= inscribed + 1e-9, INSCRIBED, out)
    out = np.where(d == 0, LETHAL, out)
    out = np.where(d > inflation_radius + 1e-9, 0, out)
    return out.astype(np.uint8) if out.ndim else int(out)


@dataclass(frozen=True, eq=False)
class Costmap:
    """A 2-D uint8 cost grid in costmap_2d values, with its frame and parameters."""

    cost: np.ndarray = field(repr=False)
    frame: GridFrame
    params: CostmapParams = CostmapParams()

    @property
    def resolution(self) -> float:
        return self.frame.resolution

    @property
    def circumscribed_cost(self) -> int:
        """Cost at the circumscribed radius: the paper's 128 'circumscribed' category."""
        p = self.params
        return int(cost_of_distance(p.circumscribed_radius, p.inscribed_radius,
                                    max(p.inflation_radius, p.circumscribed_radius), p.cost_scaling_factor))

    @classmethod
    def from_occupancy(cls, occupancy, params: CostmapParams = CostmapParams(), frame: GridFrame | None = None) -> "Costmap":
        """Build from an ``OccupancyMap`` or a raw int8 grid (-1 unknown, 0..100)."""
        data = getattr(occupancy, "data", occupancy)
        frame = frame or getattr(occupancy, "frame", None) or GridFrame(data.shape[1], data.shape[0], 1.0)
        return cls(inflate(static_layer(data, params), frame.resolution, params), frame, params)

    def stats(self) -> dict[str, Any]:
        c = self.cost
        n = c.size
        inflated = (c > 0) & (c < INSCRIBED)
        return {
            "lethal": float(np.count_nonzero(c == LETHAL) / n),
            "inscribed": float(np.count_nonzero(c == INSCRIBED) / n),
            "inflated": float(np.count_nonzero(inflated) / n),
            "free": float(np.count_nonzero(c == FREE_SPACE) / n),
            "no_information": float(np.count_nonzero(c == NO_INFORMATION) / n),
            "circumscribed_cost": self.circumscribed_cost,
            "inscribed_radius_m": self.params.inscribed_radius,
            "circumscribed_radius_m": self.params.circumscribed_radius,
        }


def static_layer(data: np.ndarray, params: CostmapParams = CostmapParams()) -> np.ndarray:
    """costmap_2d StaticLayer::interpretValue (trinary) for an occupancy grid (-1, 0..100).

    The byte is read unsigned, as costmap_2d does: the value ``unknown_cost_value`` (255, the
    map's -1, by default) is NO_INFORMATION with ``track_unknown_space`` and FREE without;
    any other value >= ``lethal_cost_threshold`` is LETHAL (so with another
    ``unknown_cost_value`` the map's unknown 255 is lethal, and raw-mode values 101..254 are);
    the rest is FREE.
    """
    u = np.asarray(data).astype(np.int8, copy=False).view(np.uint8)
    out = np.zeros(u.shape, dtype=np.uint8)
    unknown = u == params.unknown_cost_value
    out[(u >= params.lethal_cost_threshold) & ~unknown] = LETHAL
    if params.track_unknown_space:
        out[unknown] = NO_INFORMATION
    return out


def square_reach(radius_m: float, resolution: float) -> np.ndarray:
    """Cell offsets whose square (side ``resolution``) comes within ``radius_m`` of the centre
    cell's centre: the structuring element that dilates solid cells by a radius."""
    k = int(math.ceil(radius_m / resolution + 0.5))
    d = np.maximum(np.abs(np.arange(-k, k + 1, dtype=np.float64)) - 0.5, 0.0) * resolution
    return np.hypot(d[:, None], d[None, :]) <= radius_m + 1e-9


def near_solid(solid: np.ndarray, radius_m: float, resolution: float) -> np.ndarray:
    """Cells whose centre lies within ``radius_m`` of some point of a ``solid`` cell's square."""
    if radius_m <= 0 or not solid.any():
        return solid.copy()
    from scipy import ndimage          # imported where used: plain cost maps never need it

    return ndimage.binary_dilation(solid, structure=square_reach(radius_m, resolution))


@njit(cache=True)
def _stamp(static, rows, cols, kernel, solid):
    """Max of ``kernel`` (costs by offset, centred) over every listed lethal cell; ``solid``:
    a 0/1 kernel of the offsets that get INSCRIBED (solid cells), or an empty one.

    Each kernel row is maxed in as ``span`` bytes (the kernel zero-padded to a multiple of 32
    and read from the first column on the grid), a loop LLVM turns into vector maxima; the grid
    lives in a buffer ``span`` bytes longer, so a span may run past its row (it adds zeros
    there). A cell off the grid, or whose kernel crosses the right border, is stamped byte by byte."""
    h, w = static.shape
    kh, kw = kernel.shape
    ch, cw = kh // 2, kw // 2
    span = 32
    while span < kw:
        span += 32
    padded = np.zeros((kh, span + cw), np.uint8)
    padded[:, :kw] = kernel
    flat = np.zeros(h * w + span, np.uint8)
    new = flat[:h * w].reshape(h, w)
    for n in range(rows.size):
        r, c = rows[n], cols[n]
        i0, i1 = max(0, r - ch), min(h, r + ch + 1)
        if c < 0 or c + cw >= w:
            for i in range(i0, i1):
                ki = i - r + ch
                for k in range(max(0, c - cw), min(w, c + cw + 1)):
                    v = kernel[ki, k - c + cw]
                    if v > new[i, k]:
                        new[i, k] = v
            continue
        j0 = max(0, c - cw)
        skip = j0 - (c - cw)            # kernel columns left of the grid
        for i in range(i0, i1):
            out = flat[i * w + j0:i * w + j0 + span]
            krow = padded[i - r + ch, skip:skip + span]
            for j in range(span):
                out[j] = max(out[j], krow[j])
    sh, sw = solid.shape
    sch, scw = sh // 2, sw // 2
    for n in range(rows.size):
        r, c = rows[n], cols[n]
        for i in range(max(0, r - sch), min(h, r + sch + 1)):
            for k in range(max(0, c - scw), min(w, c + scw + 1)):
                if solid[i - r + sch, k - c + scw] and new[i, k] < 253:
                    new[i, k] = 253
    return new


@njit(cache=True)
def _edge_cells(static):
    """Rows and columns of the LETHAL cells with a non-LETHAL 4-neighbour (or on the border):
    only they can be the nearest lethal cell to a cell outside (one step towards that cell from
    any other lethal cell gets nearer), so only they are stamped."""
    h, w = static.shape
    n = 0
    rows = np.empty(16, np.int64)
    cols = np.empty(16, np.int64)
    for r in range(h):
        for c in range(w):
            if static[r, c] != LETHAL:
                continue
            if (0 < r < h - 1 and 0 < c < w - 1 and static[r - 1, c] == LETHAL and static[r + 1, c] == LETHAL
                    and static[r, c - 1] == LETHAL and static[r, c + 1] == LETHAL):
                continue
            if n == rows.size:
                rows = np.concatenate((rows, np.empty(n, np.int64)))
                cols = np.concatenate((cols, np.empty(n, np.int64)))
            rows[n] = r
            cols[n] = c
            n += 1
    return rows[:n], cols[:n]


@njit(cache=True)
def _combine(static, new, unknown_min):
    """Max of ``static`` and the inflated costs ``new``; an unknown cell takes a cost only from
    ``unknown_min`` up (INSCRIBED, or 1 with ``inflate_unknown``)."""
    h, w = static.shape
    out = np.empty((h, w), np.uint8)
    for r in range(h):
        for c in range(w):
            s, v = static[r, c], new[r, c]
            if s == NO_INFORMATION:
                out[r, c] = v if v >= unknown_min else s
            else:
                out[r, c] = v if v > s else s
    return out


@njit(cache=True)
def _lower_envelope(static, table, d2_max):
    """``table[d2]`` where ``d2`` (squared centre distance in cells to the nearest lethal cell)
    is at most ``d2_max``, else 0: an exact separable distance transform (Felzenszwalb &
    Huttenlocher): per column the distance ``g`` to the nearest lethal cell above or below, per
    row the lower envelope of the parabolas ``(c - k)^2 + g_k^2``. Columns with ``g`` beyond
    the radius cannot reach ``d2_max`` and are left out. Linear in the cells, so it beats
    stamping a kernel round every edge cell once there are many of them. ``static``'s LETHAL
    cells are the sources."""
    h, w = static.shape
    far = 1
    while far * far <= d2_max:
        far += 1                       # first distance whose square exceeds d2_max
    g = np.empty((h, w), np.int32)
    for r in range(h):                 # row by row (memory order): down, then up
        for c in range(w):
            if static[r, c] == LETHAL:
                g[r, c] = 0
            elif r == 0:
                g[r, c] = far
            else:
                g[r, c] = min(g[r - 1, c] + 1, far)
    for r in range(h - 2, -1, -1):
        for c in range(w):
            if g[r + 1, c] + 1 < g[r, c]:
                g[r, c] = g[r + 1, c] + 1
    new = np.zeros((h, w), dtype=np.uint8)
    v = np.empty(w, np.int64)
    z = np.empty(w + 1, np.float64)
    for r in range(h):
        k = -1
        for q in range(w):
            gq = g[r, q]
            if gq >= far:
                continue
            fq = gq * gq + q * q
            if k < 0:
                k = 0
                v[0] = q
                z[0] = -np.inf
                z[1] = np.inf
                continue
            while True:        # exact: numerators and denominators are small integers
                p = v[k]
                s = (fq - (g[r, p] * g[r, p] + p * p)) / (2.0 * (q - p))
                if s > z[k]:
                    break
                k -= 1
            k += 1
            v[k] = q
            z[k] = s
            z[k + 1] = np.inf
        if k < 0:
            continue
        k = 0
        for q in range(w):
            while z[k + 1] < q:
                k += 1
            p = v[k]
            d2 = (q - p) * (q - p) + g[r, p] * g[r, p]
            if d2 <= d2_max:
                new[r, q] = table[d2]
    return new


#: inflate's choice: stamp while edge cells x kernel cells stay under this many steps per grid
#: cell, keyed by ``solid_cells``. Stamping costs about one step per kernel cell and edge cell,
#: the envelope about ten per cell (measured on the ROS maps); solid cells add a dilation to
#: the envelope, not the stamp.
STAMP_PER_CELL = {False: 10, True: 100}


@njit(cache=True)
def _inflate_auto(static, kernel, solid, table, d2_max, per_cell, unknown_min):
    """:func:`inflate` with ``method="auto"`` and no solid cells in one call
    (:meth:`InflationKernel.inflate`): edge cells, then the stamp or the envelope by the same
    rule, then the combination; the same kernels, so the same grid."""
    rows, cols = _edge_cells(static)
    if rows.size == 0:
        return static.copy()
    k = kernel.shape[0] // 2
    if rows.size * (2 * k + 1) ** 2 < per_cell * static.size:
        return _combine(static, _stamp(static, rows, cols, kernel, solid), unknown_min)
    return _combine(static, _lower_envelope(static, table, d2_max), unknown_min)


@dataclass(frozen=True, eq=False)
class InflationKernel:
    """What inflating with ``params`` at ``resolution`` needs besides the grid: the cost by squared
    centre distance, the stamp of costs by offset and the solid-cells INSCRIBED stamp. Built once
    per cost map that inflates repeatedly (the scan-fed layers), not at every update."""

    resolution: float
    params: CostmapParams
    d2_max: int = field(init=False)
    table: np.ndarray = field(init=False, repr=False)
    kernel: np.ndarray = field(init=False, repr=False)
    solid: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        params, resolution = self.params, self.resolution
        radius_m = max(params.inflation_radius, params.inscribed_radius)
        # Squared distances between cell centres are integers: a lookup table on d^2
        # replaces exp() over the grid.
        d2_max = int(math.floor((radius_m / resolution) ** 2 * (1 + 1e-12) + 1e-9))
        table = cost_of_distance(np.sqrt(np.arange(d2_max + 1, dtype=np.float64)) * resolution,
                                 params.inscribed_radius, radius_m, params.cost_scaling_factor)
        k = int(math.isqrt(d2_max))
        off = np.arange(-k, k + 1)
        d2 = off[:, None] ** 2 + off[None, :] ** 2
        kernel = np.where(d2 <= d2_max, table[np.minimum(d2, d2_max)], 0).astype(np.uint8)
        solid = (square_reach(params.inscribed_radius, resolution) if params.solid_cells
                 else np.zeros((1, 1), dtype=np.bool_))
        for name, value in (("d2_max", d2_max), ("table", table), ("kernel", kernel), ("solid", solid)):
            object.__setattr__(self, name, value)

    def inflate(self, static: np.ndarray) -> np.ndarray:
        """``inflate(static, resolution, params, kernel=self)``: without solid cells one compiled
        call (a scan-fed window is inflated several times a second), else :func:`inflate` itself."""
        p = self.params
        if p.solid_cells or static.dtype != np.uint8 or not static.flags.c_contiguous:
            return inflate(static, self.resolution, p, kernel=self)
        return _inflate_auto(static, self.kernel, self.solid, self.table, self.d2_max, STAMP_PER_CELL[False],
                             1 if p.inflate_unknown else INSCRIBED)


def inflate(static: np.ndarray, resolution: float, params: CostmapParams = CostmapParams(), *,
            method: str = "auto", kernel: InflationKernel | None = None) -> np.ndarray:
    """Apply the inflation layer to a static cost grid (exact Euclidean distances between centres).

    Few lethal cells (scan marks, small windows) are stamped with a kernel of costs by offset;
    many go through an exact distance transform linear in the cells (:func:`_lower_envelope`).
    ``method`` ``"stamp"``, ``"envelope"`` or ``"edt"`` (scipy's Euclidean distance transform,
    the independent check) forces one; all give the same grid. ``kernel``: an
    :class:`InflationKernel` of the same ``resolution`` and ``params``, reused across calls."""
    rows, cols = _edge_cells(static)
    if rows.size == 0:
        return static.copy()
    if kernel is None or kernel.params is not params or kernel.resolution != resolution:
        kernel = InflationKernel(resolution, params)
    unknown_min = 1 if params.inflate_unknown else INSCRIBED
    d2_max, table = kernel.d2_max, kernel.table
    k = kernel.kernel.shape[0] // 2
    if method == "auto":
        method = ("stamp" if rows.size * (2 * k + 1) ** 2 < STAMP_PER_CELL[params.solid_cells] * static.size
                  else "envelope")
    if method == "stamp":
        return _combine(static, _stamp(static, rows, cols, kernel.kernel, kernel.solid), unknown_min)
    if method == "envelope":
        new = _lower_envelope(static, table, d2_max)
    else:
        from scipy import ndimage

        dist = ndimage.distance_transform_edt(static != LETHAL)
        d2 = np.rint(dist * dist)
        near = d2 <= d2_max
        new = np.zeros(static.shape, dtype=np.uint8)
        new[near] = table[d2[near].astype(np.int64)]
    if params.solid_cells:  # INSCRIBED overwrites unknown cells too, as any cost >= 253 does
        inscribed = near_solid(static == LETHAL, params.inscribed_radius, resolution)
        new[inscribed] = np.maximum(new[inscribed], INSCRIBED)
    return _combine(static, new, unknown_min)
