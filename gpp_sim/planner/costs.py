"""Cost mapping: cost map value (0..255) -> traversal cost of entering a cell.

ROS global_planner's rule: a value ``c < lethal_cost`` costs
``neutral_cost + cost_factor * c``, capped at ``lethal_cost - 1``; unknown
(255) costs ``lethal_cost - 1`` when ``allow_unknown`` (as navfn does); every
other value (inscribed 253, lethal 254, unknown when not allowed) is blocked and
gets ``inf``.

The planners work on a *padded, flat* copy: one blocked cell of border on each
side, so that the 4/8 neighbours of any interior cell exist and no bounds checks
are needed. Cell (row, col) of the cost map is flat index ``(row+1)*(W+2) + col+1``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..kernels import njit
from ..map.costmap import NO_INFORMATION
from .params import PlannerParams


def traversal_cost(cost: np.ndarray, params: PlannerParams = PlannerParams()) -> np.ndarray:
    """float64 [H, W] traversal cost per cell, ``inf`` where the planner must not go."""
    c = np.asarray(cost)
    lethal = params.lethal_cost
    out = np.minimum(params.neutral_cost + params.cost_factor * c.astype(np.float64), float(lethal - 1))
    blocked = c >= lethal
    if params.allow_unknown and lethal <= NO_INFORMATION:
        out[c == NO_INFORMATION] = float(lethal - 1)
        blocked &= c != NO_INFORMATION
    out[blocked] = np.inf
    return out


@dataclass(frozen=True, eq=False)
class PaddedGrid:
    """Flat padded traversal costs of one cost map (see module docstring)."""

    cost: np.ndarray          # float32 [(H+2)*(W+2)], inf = blocked (half the memory traffic of float64)
    height: int
    width: int
    #: the value tables of the parameters this grid was translated with (one per parameter set)
    _tables: dict = field(default_factory=dict, repr=False)

    def table(self, params: PlannerParams) -> np.ndarray:
        """float32 traversal cost of each of the 256 cost map values under ``params`` (made once
        per parameter set: 25 us, a few per cent of a plan that translates its cost map)."""
        t = self._tables.get(params)
        if t is None:
            t = self._tables[params] = _value_table(params)
        return t

    @property
    def stride(self) -> int:
        return self.width + 2

    @property
    def size(self) -> int:
        return (self.height + 2) * (self.width + 2)

    def index(self, row: int, col: int) -> int:
        return (row + 1) * (self.width + 2) + col + 1

    def cell(self, index: int) -> tuple[int, int]:
        r, c = divmod(int(index), self.width + 2)
        return r - 1, c - 1

    def unpad(self, flat: np.ndarray) -> np.ndarray:
        """[H, W] view of a flat padded array."""
        return flat.reshape(self.height + 2, self.width + 2)[1:-1, 1:-1]

    @classmethod
    def from_costmap_values(cls, cost: np.ndarray, params: PlannerParams) -> "PaddedGrid":
        h, w = cost.shape
        pad = np.full((h + 2, w + 2), np.inf, np.float32)
        grid = cls(pad.ravel(), h, w)
        grid.translate(cost, params)
        return grid

    def translate(self, cost: np.ndarray, params: PlannerParams) -> None:
        """Write the traversal costs of cost map values ``cost`` (this grid's shape) into the
        interior, in place (the blocked border stays): the whole translation of a cost map,
        which ROS's ``makePlan`` redoes on every call. uint8 values go through a table of the
        256 values in one pass (a numba kernel: 1-2 ns per cell)."""
        c = np.asarray(cost)
        if c.shape != (self.height, self.width):
            raise ValueError(f"cost map of shape {c.shape} for a grid of {(self.height, self.width)}")
        if c.dtype == np.uint8 and c.flags.c_contiguous:
            _translate(c, self.table(params), self.cost, self.stride)
        else:
            self.unpad(self.cost)[:] = traversal_cost(c, params)

    def refresh(self, old: np.ndarray, new: np.ndarray, params: PlannerParams) -> bool:
        """Bring the costs from cost map values ``old`` (what this grid was built from) to ``new``
        by rewriting only the cells that differ (replanning on a cost map that scan marks changed
        in a few windows). False, and nothing changed, when a rebuild is the better way (another
        shape or dtype, or more than an eighth of the cells differ)."""
        if (old.shape != new.shape or new.shape != (self.height, self.width) or old.dtype != np.uint8
                or new.dtype != np.uint8):
            return False
        changed = np.flatnonzero(old.ravel() != new.ravel())
        if changed.size > new.size // 8:
            return False
        if changed.size:
            rows, cols = np.divmod(changed, self.width)
            self.cost[(rows + 1) * self.stride + cols + 1] = self.table(params)[new.ravel()[changed]]
        return True


@njit(cache=True)
def _translate(cost, table, out, stride):
    """``out[(r + 1) * stride + c + 1] = table[cost[r, c]]`` for every cell (the padded interior).
    Unsigned indices: numba then emits no negative-index wraparound test per access (0.45 x the
    time of signed ones on the AWS hospital and the Nav2 warehouse)."""
    h, w = cost.shape
    flat = cost.ravel()
    for r in range(h):
        base = np.uintp((r + 1) * stride + 1)
        src = np.uintp(r * w)
        for c in range(w):
            out[base + np.uintp(c)] = table[flat[src + np.uintp(c)]]
    return 0


def _value_table(params: PlannerParams) -> np.ndarray:
    """float32 traversal cost of each of the 256 cost map values."""
    return traversal_cost(np.arange(256, dtype=np.uint8), params).astype(np.float32)
