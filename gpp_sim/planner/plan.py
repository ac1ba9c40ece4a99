"""The planner's output: poses in metres plus timing and search diagnostics."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from ..kernels import njit

from ..map.costmap import LETHAL

#: pieces per cell of path length when a path's cost is integrated
SAMPLES_PER_CELL = 4


@dataclass(frozen=True, eq=False)
class Plan:
    """A global plan: ``poses`` float64 [N, 3] of (x, y, yaw) in the map frame.

    ``diagnostics`` holds search figures: ``expanded_forward``,
    ``expanded_backward``, ``meeting_cell`` ([row, col] or None),
    ``touched`` (cells given a potential), ``cost`` (potential sum at the meeting
    cell or at the target), and others per planner.
    """

    poses: np.ndarray = field(repr=False)
    planner: str
    planning_time_s: float
    diagnostics: dict[str, Any] = field(default_factory=dict)
    ok: bool = True
    error: str | None = None
    min_clearance_m: float | None = None

    @property
    def path_size(self) -> int:
        return int(len(self.poses))

    @property
    def path_length_m(self) -> float:
        return path_length(self.poses)

    def to_dict(self) -> dict[str, Any]:
        """The DESIGN.md plan JSON object."""
        diag = {k: _jsonable(v) for k, v in self.diagnostics.items()}
        return {
            "planner": self.planner,
            "ok": bool(self.ok),
            "error": self.error,
            "planning_time_s": float(self.planning_time_s),
            "path_size": self.path_size,
            "path_length_m": self.path_length_m,
            "min_clearance_m": None if self.min_clearance_m is None or not math.isfinite(self.min_clearance_m)
            else float(self.min_clearance_m),
            "poses": [[float(x), float(y), float(t)] for x, y, t in self.poses],
            "diagnostics": diag,
        }

    def to_json(self, **kwargs: Any) -> str:
        return json.dumps(self.to_dict(), **kwargs)

    @classmethod
    def failed(cls, planner: str, error: str, planning_time_s: float = 0.0) -> "Plan":
        return cls(np.zeros((0, 3)), planner, planning_time_s, {}, ok=False, error=error)


def _jsonable(v: Any) -> Any:
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, (np.floating, float)):
        f = float(v)
        return f if math.isfinite(f) else None
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    return v


def path_length(poses: np.ndarray) -> float:
    """Sum of the straight segments between consecutive poses (metres)."""
    p = np.asarray(poses, dtype=np.float64)
    if len(p) < 2:
        return 0.0
    return float(np.hypot(np.diff(p[:, 0]), np.diff(p[:, 1])).sum())


def lethal_distance(cost: np.ndarray, resolution: float) -> np.ndarray:
    """Distance (m) from each cell centre to the nearest lethal cell centre; inf without any."""
    lethal = np.asarray(cost) == LETHAL
    if not lethal.any():
        return np.full(lethal.shape, np.inf)
    from scipy import ndimage          # imported where used: planning itself never needs it

    return ndimage.distance_transform_edt(~lethal) * resolution


def min_clearance(poses: np.ndarray, distance: np.ndarray, frame) -> float:
    """Smallest ``distance`` (from :func:`lethal_distance`) at the cells under the poses."""
    p = np.asarray(poses, dtype=np.float64)
    if len(p) == 0:
        return math.inf
    cols = np.floor((p[:, 0] - frame.origin_x) / frame.resolution).astype(np.int64)
    rows = np.floor((p[:, 1] - frame.origin_y) / frame.resolution).astype(np.int64)
    rows = np.clip(rows, 0, frame.height - 1)
    cols = np.clip(cols, 0, frame.width - 1)
    return float(distance[rows, cols].min())


@njit(cache=True)
def _path_min_clearance(rows, cols, cost):
    """Smallest squared centre distance (cells) from a listed cell to a LETHAL cell of ``cost``."""
    h, w = cost.shape
    best2 = np.inf
    for n in range(rows.size):
        r0, c0 = rows[n], cols[n]
        k = 0
        while True:
            if k * k >= best2 or k > h + w:
                break  # ring k is at least k cells away: it cannot hold a nearer lethal cell
            for dr in range(-k, k + 1):
                r = r0 + dr
                if r < 0 or r >= h:
                    continue
                step = 1 if abs(dr) == k else 2 * k
                dc = -k
                while dc <= k:
                    c = c0 + dc
                    if 0 <= c < w and cost[r, c] == LETHAL:
                        d2 = dr * dr + dc * dc
                        if d2 < best2:
                            best2 = d2
                    dc += step if step > 0 else 1
            k += 1
    return best2


def path_min_clearance(poses: np.ndarray, cost: np.ndarray, frame) -> float:
    """Smallest distance (m) from the centre of a cell under the poses to the nearest lethal cell
    centre (what :func:`min_clearance` of :func:`lethal_distance` gives), by a ring search round
    the path's cells that stops at the best found so far: no distance transform of the map."""
    p = np.asarray(poses, dtype=np.float64)
    if len(p) == 0:
        return math.inf
    cols = np.clip(np.floor((p[:, 0] - frame.origin_x) / frame.resolution).astype(np.int64), 0, frame.width - 1)
    rows = np.clip(np.floor((p[:, 1] - frame.origin_y) / frame.resolution).astype(np.int64), 0, frame.height - 1)
    best2 = _path_min_clearance(rows, cols, np.asarray(cost))
    return math.sqrt(best2) * frame.resolution if math.isfinite(best2) else math.inf


def segment_samples(xy: np.ndarray, frame, *, samples_per_cell: int = SAMPLES_PER_CELL):
    """Cells under the midpoints of equal pieces of every segment, and the pieces' lengths (cells).

    Each segment is cut into ``ceil(length_cells * samples_per_cell)`` pieces (at least one).
    """
    res = frame.resolution
    a, b = xy[:-1], xy[1:]
    seg_cells = np.hypot(b[:, 0] - a[:, 0], b[:, 1] - a[:, 1]) / res
    k = np.maximum(1, np.ceil(seg_cells * samples_per_cell - 1e-9).astype(np.int64))
    which = np.repeat(np.arange(len(k)), k)
    starts = np.cumsum(k) - k
    t = (np.arange(which.size) - starts[which] + 0.5) / k[which]
    xs = a[which, 0] + (b[which, 0] - a[which, 0]) * t
    ys = a[which, 1] + (b[which, 1] - a[which, 1]) * t
    cols = np.clip(np.floor((xs - frame.origin_x) / res).astype(np.int64), 0, frame.width - 1)
    rows = np.clip(np.floor((ys - frame.origin_y) / res).astype(np.int64), 0, frame.height - 1)
    return rows, cols, seg_cells[which] / k[which]


def traversal_cost_of_path(poses: np.ndarray, cell_cost: np.ndarray, frame, *,
                           samples_per_cell: int = SAMPLES_PER_CELL) -> float:
    """Integral of the traversal cost along the path (cost x cells travelled), sampled by
    :func:`segment_samples`; ``inf`` if it crosses a cell of infinite cost."""
    p = np.asarray(poses, dtype=np.float64)
    if len(p) < 2:
        return 0.0
    rows, cols, piece = segment_samples(p[:, :2], frame, samples_per_cell=samples_per_cell)
    return float((cell_cost[rows, cols] * piece).sum())
