"""Random cluttered occupancy maps (rooms, rectangles, blobs) with reachable start / goal pairs.

A test and benchmark set for planner quality: every map is drawn from a seed, so a failure
names its map. ``cluttered_map(rng, height, width)`` draws an occupancy grid (0 free,
100 occupied, row 0 at the lowest y): an outer wall, a few rooms (axis-aligned walls with
door gaps), rectangles and round blobs. ``reachable_pairs`` picks free cells of one connected
region of the cost map's passable cells, far enough apart.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage


def cluttered_map(rng: np.random.Generator, height: int, width: int, *, density: float = 1.0) -> np.ndarray:
    """int8 [height, width] occupancy: walls with doors, rectangles and blobs (``density`` scales counts)."""
    occ = np.zeros((height, width), np.int8)
    occ[0, :] = occ[-1, :] = 100
    occ[:, 0] = occ[:, -1] = 100
    scale = height * width / (120 * 160)
    # rooms: a few full-length walls, each with 1-3 door gaps
    for _ in range(int(rng.integers(1, 4 + int(2 * math.sqrt(scale))))):
        door = int(rng.integers(8, 16))
        if rng.random() < 0.5:
            r = int(rng.integers(10, height - 10))
            occ[r, :] = 100
            for _ in range(int(rng.integers(1, 4))):
                c = int(rng.integers(1, width - door - 1))
                occ[r, c:c + door] = 0
        else:
            c = int(rng.integers(10, width - 10))
            occ[:, c] = 100
            for _ in range(int(rng.integers(1, 4))):
                r = int(rng.integers(1, height - door - 1))
                occ[r:r + door, c] = 0
    # rectangles
    for _ in range(int(density * scale * rng.integers(8, 20))):
        h, w = int(rng.integers(2, 14)), int(rng.integers(2, 14))
        r, c = int(rng.integers(1, height - h)), int(rng.integers(1, width - w))
        occ[r:r + h, c:c + w] = 100
    # blobs: discs of radius 2-7 cells
    yy, xx = np.mgrid[0:height, 0:width]
    for _ in range(int(density * scale * rng.integers(5, 15))):
        rad = float(rng.uniform(2, 7))
        r, c = float(rng.uniform(0, height)), float(rng.uniform(0, width))
        r0, r1 = max(0, int(r - rad - 1)), min(height, int(r + rad + 2))
        c0, c1 = max(0, int(c - rad - 1)), min(width, int(c + rad + 2))
        disc = (yy[r0:r1, c0:c1] - r) ** 2 + (xx[r0:r1, c0:c1] - c) ** 2 <= rad * rad
        occ[r0:r1, c0:c1][disc] = 100
    return occ


def reachable_pairs(costmap, passable: np.ndarray, rng: np.random.Generator, n: int, *,
                    min_fraction: float = 0.3) -> list[tuple[tuple[float, float], tuple[float, float]]]:
    """``n`` pairs of free (cost 0) cell centres in the largest 4-connected region of ``passable``,
    at least ``min_fraction`` of the map diagonal apart (fewer if the region is too small)."""
    labels, count = ndimage.label(passable)
    if count == 0:
        return []
    free = np.argwhere((costmap.cost == 0) & (labels > 0))
    if len(free) < 2:
        return []
    big = np.argmax(np.bincount(labels[free[:, 0], free[:, 1]]))
    free = free[labels[free[:, 0], free[:, 1]] == big]
    f = costmap.frame
    need = min_fraction * math.hypot(f.width, f.height) * f.resolution
    out = []
    for _ in range(200 * n):
        if len(out) >= n:
            break
        a, b = free[rng.integers(len(free))], free[rng.integers(len(free))]
        pa, pb = f.cell_to_world(*a), f.cell_to_world(*b)
        if math.dist(pa, pb) >= need:
            out.append((pa, pb))
    return out
