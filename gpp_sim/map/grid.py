"""Grid geometry shared by occupancy maps and cost maps (REP-103 map frame).

Arrays are indexed ``[row, col]`` with row 0 at the *bottom* of the map (the
lowest y), as in a ROS ``nav_msgs/OccupancyGrid`` (``data[row * width + col]``).
``origin`` is the world pose of the lower-left corner of cell (0, 0).
Cell (row, col) covers x in [ox + col*res, ox + (col+1)*res) and likewise y.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class GridFrame:
    """Size, resolution and origin of a grid; converts world metres <-> cells."""

    width: int
    height: int
    resolution: float
    origin_x: float = 0.0
    origin_y: float = 0.0

    @property
    def shape(self) -> tuple[int, int]:
        return (self.height, self.width)

    @property
    def size_m(self) -> tuple[float, float]:
        return (self.width * self.resolution, self.height * self.resolution)

    def world_to_cell(self, x: float, y: float) -> tuple[int, int]:
        """Return the (row, col) of the cell containing (x, y); may lie off the grid."""
        col = math.floor((x - self.origin_x) / self.resolution)
        row = math.floor((y - self.origin_y) / self.resolution)
        return row, col

    def world_to_grid(self, x, y):
        """Continuous grid coordinates (col, row) in cell units; cell centres at k + 0.5."""
        return ((np.asarray(x) - self.origin_x) / self.resolution,
                (np.asarray(y) - self.origin_y) / self.resolution)

    def cell_to_world(self, row, col):
        """World (x, y) of the centre of cell (row, col); works on arrays too."""
        x = self.origin_x + (np.asarray(col) + 0.5) * self.resolution
        y = self.origin_y + (np.asarray(row) + 0.5) * self.resolution
        if np.ndim(x) == 0:
            return float(x), float(y)
        return x, y

    def grid_to_world(self, gc, gr):
        """World (x, y) of continuous grid coordinates (col, row) in cell units."""
        return (self.origin_x + np.asarray(gc) * self.resolution,
                self.origin_y + np.asarray(gr) * self.resolution)

    def contains(self, row: int, col: int) -> bool:
        return 0 <= row < self.height and 0 <= col < self.width
