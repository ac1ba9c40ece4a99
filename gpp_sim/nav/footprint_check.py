"""The footprint's cost at a pose on a cost map, as nav2_costmap_2d's FootprintCollisionChecker computes it.

Nav2's controllers and behaviours ask one question of a cost map: what does the robot's
footprint cost at (x, y, theta)? For a polygon the answer is the maximum cost over the cells
of its edges, each edge rasterised by nav2_util's LineIterator (Bresenham between the
vertices' cells, both ends included) and the closing edge last to first: cells inside the
polygon are not looked at (the inflation of the cost map stands in for them). A vertex off
the map makes the footprint LETHAL; a LETHAL cell ends the walk. NO_INFORMATION (255) is
numerically above LETHAL, so by default an unknown cell makes the cost 255; with
``unknown_is_valid`` unknown cells are skipped instead (they then neither count nor hide a
lethal one).

A circular robot (``robot_radius``, no ``footprint``) is checked on its centre cell, which
the inflation layer marks INSCRIBED once a lethal cell lies within the radius.

:func:`in_collision` is what RPP's collision checker and the behaviours decide from that
cost: a centre off the map is not a collision (Nav2 warns and proceeds), an unknown cost is
free when the cost map tracks unknown space, otherwise a polygon collides at >= LETHAL and
a circle at >= INSCRIBED.
"""

from __future__ import annotations

import math

import numpy as np

from ..map.costmap import INSCRIBED, LETHAL, NO_INFORMATION, CostmapParams
from ..kernels import njit

__all__ = ["footprint_cost", "in_collision", "line_cost", "robot_footprint", "world_to_map"]

#: The polygon of a circular robot: no vertices (the centre cell is checked instead).
CIRCLE = np.zeros((0, 2), dtype=np.float64)


def robot_footprint(params: CostmapParams) -> np.ndarray:
    """The footprint a cost map's parameters give the robot: the polygon ((n, 2), base frame, metres)
    when ``footprint`` is set, else :data:`CIRCLE` (``robot_radius``, centre-cell check), as
    costmap_2d chooses between the two."""
    if params.footprint is None:
        return CIRCLE
    return np.asarray(params.footprint, dtype=np.float64)


@njit(cache=True)
def world_to_map(ox, oy, res, width, height, wx, wy):
    """Costmap2D::worldToMap: (on the map?, mx, my); cells truncate towards the origin."""
    if wx < ox or wy < oy:
        return False, -1, -1
    mx = int((wx - ox) / res)
    my = int((wy - oy) / res)
    if mx < width and my < height:
        return True, mx, my
    return False, mx, my


@njit(cache=True)
def line_cost(cost, x0, x1, y0, y1, unknown_is_valid):
    """Highest cost on the cells from (x0, y0) to (x1, y1) (column, row) as LineIterator visits them;
    LETHAL as soon as one is lethal."""
    dx, dy = abs(x1 - x0), abs(y1 - y0)
    sx = 1 if x1 >= x0 else -1
    sy = 1 if y1 >= y0 else -1
    # The major axis advances every step, the minor one when the accumulated fraction overflows.
    if dx >= dy:
        den, num, add, n = dx, dx // 2, dy, dx
        mx1, my1, mx2, my2 = 0, sy, sx, 0
    else:
        den, num, add, n = dy, dy // 2, dx, dy
        mx1, my1, mx2, my2 = sx, 0, 0, sy
    x, y = x0, y0
    best = 0.0
    for _ in range(n + 1):
        c = float(cost[y, x])
        if c == LETHAL:
            return c
        if not (unknown_is_valid and c == NO_INFORMATION) and c > best:
            best = c
        num += add
        if num >= den:
            num -= den
            x += mx1
            y += my1
        x += mx2
        y += my2
    return best


@njit(cache=True)
def _footprint_cost(cost, ox, oy, res, poly, x, y, th, unknown_is_valid):
    h, w = cost.shape
    c, s = math.cos(th), math.sin(th)
    n = poly.shape[0]
    xs = np.empty(n, np.int64)
    ys = np.empty(n, np.int64)
    for i in range(n):
        ok, mx, my = world_to_map(ox, oy, res, w, h, x + poly[i, 0] * c - poly[i, 1] * s,
                                  y + poly[i, 0] * s + poly[i, 1] * c)
        if not ok:
            return float(LETHAL)
        xs[i], ys[i] = mx, my
    best = 0.0
    for i in range(n):
        j = (i + 1) % n
        lc = line_cost(cost, xs[i], xs[j], ys[i], ys[j], unknown_is_valid)
        if lc > best:
            best = lc
        if best == LETHAL:
            return best
    return best


@njit(cache=True)
def pose_cost(cost, ox, oy, res, poly, x, y, th, unknown_is_valid):
    """The footprint's cost at (x, y, th): the polygon's edge cells, or the centre cell of a circle
    (empty ``poly``); LETHAL when any of them lies off the map."""
    if poly.shape[0] == 0:
        h, w = cost.shape
        ok, mx, my = world_to_map(ox, oy, res, w, h, x, y)
        return float(cost[my, mx]) if ok else float(LETHAL)
    return _footprint_cost(cost, ox, oy, res, poly, x, y, th, unknown_is_valid)


@njit(cache=True)
def pose_collides(cost, ox, oy, res, poly, x, y, th, track_unknown):
    """RPP's inCollision on raw arrays (see :func:`in_collision`)."""
    h, w = cost.shape
    ok, _, _ = world_to_map(ox, oy, res, w, h, x, y)
    if not ok:
        return False
    fc = pose_cost(cost, ox, oy, res, poly, x, y, th, False)
    if fc == NO_INFORMATION and track_unknown:
        return False
    return fc >= (INSCRIBED if poly.shape[0] == 0 else LETHAL)


def footprint_cost(costmap, pose, polygon, *, unknown_is_valid: bool = False) -> float:
    """footprintCostAtPose: the cost of ``polygon`` ((n, 2) base frame; :data:`CIRCLE` for the centre
    cell) placed at ``pose`` (x, y, theta) on ``costmap`` (a ``Costmap``)."""
    f = costmap.frame
    return float(pose_cost(costmap.cost, float(f.origin_x), float(f.origin_y), float(f.resolution),
                           np.asarray(polygon, dtype=np.float64), float(pose[0]), float(pose[1]), float(pose[2]),
                           bool(unknown_is_valid)))


def in_collision(costmap, pose, polygon, *, track_unknown: bool | None = None) -> bool:
    """Whether the robot at ``pose`` collides on ``costmap``: False with the centre off the map or an
    unknown cost while unknown space is tracked (``track_unknown`` None: the cost map's
    ``track_unknown_space``); else the cost >= LETHAL (polygon) or >= INSCRIBED (circle)."""
    if track_unknown is None:
        track_unknown = costmap.params.track_unknown_space
    f = costmap.frame
    return bool(pose_collides(costmap.cost, float(f.origin_x), float(f.origin_y), float(f.resolution),
                              np.asarray(polygon, dtype=np.float64), float(pose[0]), float(pose[1]),
                              float(pose[2]), bool(track_unknown)))
