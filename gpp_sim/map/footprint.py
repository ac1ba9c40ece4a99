"""Robot footprint polygons on the grid: which cells a pose's footprint covers.

Used to check start and goal poses with the whole body (not only the centre cell)
and to keep random scenario poses clear at their sampled yaw.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np
from ..kernels import njit

from .grid import GridFrame


def footprint_at(polygon: Sequence[Sequence[float]], pose) -> np.ndarray:
    """Polygon vertices (base frame) moved to ``pose`` (x, y, yaw): an (n, 2) array in metres."""
    x, y, yaw = (float(v) for v in pose)
    return _placed(np.asarray(polygon, dtype=np.float64), x, y, math.cos(yaw), math.sin(yaw))


@njit(cache=True)
def _placed(p, x, y, c, s):
    """``p`` rotated by (cos, sin) = (``c``, ``s``) and moved by (``x``, ``y``)."""
    out = np.empty_like(p)
    for i in range(p.shape[0]):
        out[i, 0] = x + c * p[i, 0] - s * p[i, 1]
        out[i, 1] = y + s * p[i, 0] + c * p[i, 1]
    return out


@njit(cache=True)
def _fill_cells(poly, ox, oy, res):
    """Rows and columns of the cells of the polygon's bounding box whose centre lies inside it
    (even-odd rule)."""
    n = poly.shape[0]
    x0, y0, x1, y1 = poly[0, 0], poly[0, 1], poly[0, 0], poly[0, 1]
    for i in range(1, n):
        x0, x1 = min(x0, poly[i, 0]), max(x1, poly[i, 0])
        y0, y1 = min(y0, poly[i, 1]), max(y1, poly[i, 1])
    c0, c1 = int(math.floor((x0 - ox) / res)), int(math.floor((x1 - ox) / res))
    r0, r1 = int(math.floor((y0 - oy) / res)), int(math.floor((y1 - oy) / res))
    rows = np.empty((r1 - r0 + 1) * (c1 - c0 + 1), np.int64)
    cols = np.empty_like(rows)
    m = 0
    for r in range(r0, r1 + 1):
        py = oy + (r + 0.5) * res
        for c in range(c0, c1 + 1):
            px = ox + (c + 0.5) * res
            inside = False
            for i in range(n):
                ax, ay = poly[i, 0], poly[i, 1]
                bx, by = poly[(i + 1) % n, 0], poly[(i + 1) % n, 1]
                if (ay > py) != (by > py):
                    if px < ax + (py - ay) * (bx - ax) / (by - ay):
                        inside = not inside
            if inside:
                rows[m] = r
                cols[m] = c
                m += 1
    return rows[:m], cols[:m]


def footprint_fill_cells(frame: GridFrame, polygon: Sequence[Sequence[float]], pose) -> tuple[np.ndarray, np.ndarray]:
    """Cells whose centre lies inside the footprint at ``pose`` (the cost maps' footprint
    clearing takes :func:`convex_fill_cells`, which adds the cells the edges pass through)."""
    poly = footprint_at(polygon, pose)
    return _fill_cells(poly, float(frame.origin_x), float(frame.origin_y), float(frame.resolution))


def footprint_cells(frame: GridFrame, polygon: Sequence[Sequence[float]], pose) -> tuple[np.ndarray, np.ndarray]:
    """Rows and columns (possibly off the map) of every cell whose square meets the footprint
    at ``pose``: cells holding a vertex, crossed by an edge, or whose centre lies inside."""
    poly = footprint_at(polygon, pose)
    res = frame.resolution
    step = res / 4.0
    pts = [poly]
    n = len(poly)
    for i in range(n):  # edges sampled finer than a cell, so every crossed cell is hit
        a, b = poly[i], poly[(i + 1) % n]
        k = max(int(math.ceil(np.hypot(*(b - a)) / step)), 1)
        t = np.linspace(0.0, 1.0, k + 1)[:, None]
        pts.append(a + t * (b - a))
    ir, ic = _fill_cells(poly, float(frame.origin_x), float(frame.origin_y), float(res))
    edge = np.concatenate(pts)
    ec = np.floor((edge[:, 0] - frame.origin_x) / res).astype(np.int64)
    er = np.floor((edge[:, 1] - frame.origin_y) / res).astype(np.int64)
    cells = np.unique(np.concatenate([np.column_stack([er, ec]),
                                      np.column_stack([ir, ic])]), axis=0)
    return cells[:, 0], cells[:, 1]


def footprint_hits(frame: GridFrame, mask: np.ndarray, polygon, pose, *,
                   value=None) -> tuple[list[tuple[int, int]], bool]:
    """(cells of ``mask`` under the footprint at ``pose``, whether part of it lies off the map);
    ``value``: the cells of ``mask`` equal to it (no whole-map mask made for one footprint)."""
    rows, cols = footprint_cells(frame, polygon, pose)
    on = (rows >= 0) & (rows < frame.height) & (cols >= 0) & (cols < frame.width)
    r, c = rows[on], cols[on]
    hit = mask[r, c] if value is None else mask[r, c] == value
    return list(zip(r[hit].tolist(), c[hit].tolist())), bool((~on).any())


def footprint_from_radius(radius: float, points: int = 16) -> np.ndarray:
    """costmap_2d's makeFootprintFromRadius: ``points`` (16) vertices on the circle of ``radius``,
    the first on the +x axis, counter-clockwise (the footprint a cost map with ``robot_radius``
    and no ``footprint`` clears and publishes)."""
    a = np.arange(points) * (2.0 * math.pi / points)
    return np.column_stack([radius * np.cos(a), radius * np.sin(a)])


@njit(cache=True)
def _outline_and_fill(mx, my):
    """Costmap2D::convexFillCells on map vertices (mx, my): the outline from Bresenham lines
    (raytraceLine, both ends included) between consecutive vertices and back to the first,
    then every cell of each column between the outline's lowest and highest cell there."""
    n = mx.size
    cap = 4 * n
    for i in range(n):
        j = (i + 1) % n
        cap += abs(mx[j] - mx[i]) + abs(my[j] - my[i]) + 1
    ox = np.empty(cap, np.int64)
    oy = np.empty(cap, np.int64)
    m = 0
    for i in range(n):
        j = (i + 1) % n
        x, y = mx[i], my[i]
        dx, dy = mx[j] - x, my[j] - y
        adx, ady = abs(dx), abs(dy)
        sx = 1 if dx > 0 else (-1 if dx < 0 else 0)
        sy = 1 if dy > 0 else (-1 if dy < 0 else 0)
        # raytraceLine: one cell per step along the dominant axis, the other axis moved when the
        # error (starting at half the dominant span) reaches that span
        if adx >= ady:
            big, small, ax, ay, bx, by = adx, ady, sx, 0, 0, sy
        else:
            big, small, ax, ay, bx, by = ady, adx, 0, sy, sx, 0
        err = big // 2
        for _ in range(big):
            ox[m], oy[m] = x, y
            m += 1
            x += ax
            y += ay
            err += small
            if err >= big:
                x += bx
                y += by
                err -= big
        ox[m], oy[m] = x, y
        m += 1
    x0, x1 = ox[:m].min(), ox[:m].max()
    lo = np.full(x1 - x0 + 1, np.iinfo(np.int64).max, np.int64)
    hi = np.full(x1 - x0 + 1, np.iinfo(np.int64).min, np.int64)
    for k in range(m):
        c = ox[k] - x0
        lo[c] = min(lo[c], oy[k])
        hi[c] = max(hi[c], oy[k])
    total = 0
    for c in range(lo.size):
        if hi[c] >= lo[c]:
            total += hi[c] - lo[c] + 1
    rows = np.empty(total, np.int64)
    cols = np.empty(total, np.int64)
    k = 0
    for c in range(lo.size):
        for r in range(lo[c], hi[c] + 1):
            rows[k], cols[k] = r, x0 + c
            k += 1
    return rows, cols


def convex_fill_cells(frame: GridFrame, polygon: Sequence[Sequence[float]], pose) -> tuple[np.ndarray, np.ndarray]:
    """The cells costmap_2d's ``setConvexPolygonCost`` sets (footprint clearing): the footprint at
    ``pose`` rasterised as Costmap2D::convexFillCells does (its Bresenham outline and every cell
    between in each column), so the cells its edges pass through are cleared too, not only those
    whose centre lies inside. Nothing when a vertex is off the map (worldToMap fails: Nav2 then
    clears nothing)."""
    poly = polygon if type(polygon) is np.ndarray and polygon.dtype == np.float64 else \
        np.asarray(polygon, dtype=np.float64)
    yaw = float(pose[2])
    return _convex_fill(poly, float(pose[0]), float(pose[1]), math.cos(yaw), math.sin(yaw),
                        float(frame.origin_x), float(frame.origin_y), float(frame.resolution),
                        int(frame.width), int(frame.height))


@njit(cache=True)
def _convex_fill(p, x, y, c, s, ox, oy, res, w, h):
    """:func:`convex_fill_cells` on the base-frame polygon ``p`` at (x, y, cos, sin): its
    vertices on the map (worldToMap), then :func:`_outline_and_fill`; nothing off the map."""
    placed = _placed(p, x, y, c, s)
    n = placed.shape[0]
    mx = np.empty(n, np.int64)
    my = np.empty(n, np.int64)
    for i in range(n):
        fx = (placed[i, 0] - ox) / res
        fy = (placed[i, 1] - oy) / res
        if fx < 0 or fy < 0:
            return np.zeros(0, np.int64), np.zeros(0, np.int64)
        mx[i], my[i] = int(fx), int(fy)
    for i in range(n):
        if mx[i] >= w or my[i] >= h:
            return np.zeros(0, np.int64), np.zeros(0, np.int64)
    return _outline_and_fill(mx, my)
