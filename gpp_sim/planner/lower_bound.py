"""Coarse-grid lower bound of the potential: gpp's ``heuristic: coarse``.

A distance heuristic knows nothing of walls or of the inflated cells a route must cross, so in
a warehouse of inflated aisles Bidirectional A* settles most of the map. This heuristic solves
the same quadratic potential on a grid of ``block x block`` cells first (a few thousand cells,
about 1 ms), and the fine search then uses it as its estimate of the remaining cost:

* a block costs ``block`` times the *cheapest* traversal cost of its cells (``inf`` when all are
  blocked), so along any route the coarse cost is not above the fine one;
* two side-by-side blocks are joined only where some cell of one touches a passable cell of the
  other across their common edge, so a wall at least a block thick (after inflation: on the
  project's maps, walls with the Burger's inscribed band) cannot be crossed by the coarse
  potential either;
* the coarse potential starts from the source block and its eight neighbours, each at 0.98 x
  the cheapest cost x the straight distance from the source cell to its centre (a lower bound
  of the fine potential there; from the source block's centre at 0 instead, cells beside the
  source were overestimated up to 2 x);
* a cell's estimate is the coarse potential interpolated bilinearly between the four nearest
  block centres, less ``block / 2`` cells at the cheapest cost (the way from a cell to its
  block's centre), never below 0.

It is an estimate, not a proven bound. A wall thinner than a block, crossed diagonally inside
one block, lets the coarse potential through (the estimate is then lower: time, not quality).
Where clutter closes a block's edges, the coarse potential goes block by block without the
quadratic update's diagonal, and beside a wall the interpolation mixes in the block beyond it:
both overestimate locally. And the thin band the estimate makes the fine search settle leaves
the fine quadratic update without its second-axis neighbour along diagonal routes, so their
potentials come out a few per cent high and gpp can take the worse of two routes that close:
on one of 120 small cluttered-map pairs it misses gpp's quality bound. So as A* keys
(``search: astar``) this is an option; gpp's default, ``search: pruned``, takes the estimates as the
lower bound of its exact search (docs/planner.md, docs/benchmarks.md). A block split by a lethal
band thinner than itself joins both sides: the estimate beyond such a wall is low (15 % on four
AWS hospital pairs: time, not quality). The per-map
part (pooling, edge masks) is built once per cost map, the two coarse potentials (from the
goal's and from the start's neighbourhood) once per plan.
"""

from __future__ import annotations

import numpy as np

from ..kernels import njit
from . import expanders as ex
from .costs import PaddedGrid

#: cells per block side of the coarse grid (8 x 8 cells; at 0.05 m, 0.4 m blocks)
BLOCK = 8
#: the seeds' lower bound of the quadratic potential per cell of straight distance at the
#: cheapest cost (the quadratic update gives 0.996 along a diagonal, 1 along an axis)
SEED_FACTOR = 0.98
#: coarse cells joined to each other: their common edge is open (see module docstring)
_OPEN_RIGHT, _OPEN_DOWN = 1, 2


@njit(cache=True)
def pool(cost, stride, rows, k, ccost, opened):
    """Coarse costs and edge masks of a padded fine grid (``cost``, ``rows x stride``).

    ``ccost`` (padded coarse grid, ``(hc + 2) x (wc + 2)``, filled with inf by the caller) gets
    ``k x`` the cheapest cost of each block; ``opened`` (zeros) bit ``_OPEN_RIGHT`` / ``_OPEN_DOWN``
    where a passable cell of the block touches a passable one of the block to its right / below.
    Returns the coarse stride ``wc + 2``."""
    wc = (stride + k - 1) // k
    cs = wc + 2
    # block by block along each row: no division per cell (that took 5 ns per cell, 3 ms on the
    # AWS hospital, redone per cost map)
    for r in range(rows):
        row = (r // k + 1) * cs + 1
        base = r * stride
        last_row = (r + 1) % k == 0 and r + 1 < rows
        for jb in range(wc):
            c0 = jb * k
            c1 = min(c0 + k, stride)
            j = row + jb
            m = ccost[j]
            for c in range(c0, c1):
                v = cost[base + c]
                if v < m:
                    m = v
            ccost[j] = m
            if c1 < stride and cost[base + c1 - 1] < np.inf and cost[base + c1] < np.inf:
                opened[j] |= _OPEN_RIGHT
            if last_row:
                for c in range(c0, c1):
                    if cost[base + c] < np.inf and cost[base + stride + c] < np.inf:
                        opened[j] |= _OPEN_DOWN
                        break
    for j in range(ccost.shape[0]):
        ccost[j] *= k
    return cs


@njit(cache=True, error_model="numpy")
def coarse_potential(ccost, opened, cs, src, dst, width, top, pot, state, heads, pcell, pnext, src_r, src_c, k,
                     neutral):
    """The quadratic potential over the coarse grid from fine cell (``src_r``, ``src_c``) (padded
    row and column; in coarse cell ``src``; ``k`` cells per block), through open
    edges only, in Dijkstra order on a bucket queue of ``width`` (label-correcting like the fine
    kernels: exact). It stops once every bucket below ``pot[dst] + 2 top`` (``top``: the largest
    cell cost) is swept (the cells a search between the two blocks expands stay below that), and every
    passable cell not settled by then gets that bound (a lower bound of its potential). Then every cell left at
    inf (blocked or unreached) takes the least value of its eight neighbours, so that the
    interpolation beside a blocked block stays finite. Returns OK, NOT_FOUND (``dst`` not
    reached) or OVERFLOW (pool full)."""
    n = pot.shape[0]
    pot[:] = np.inf
    state[:] = 0
    heads[:] = -1
    mask = heads.shape[0] - 1
    cap = pcell.shape[0]
    inv_w = 1.0 / width
    # seeds: the source block and its eight neighbours start at a lower bound of their centre's
    # potential from the source cell itself (not from its block's centre, which may be up to
    # 0.7 blocks away): ``SEED_FACTOR`` x the cheapest cost x the straight distance
    npool = 0
    queued = 0
    cur = 0
    for dr in range(-1, 2):
        for dc in range(-1, 2):
            j = src + dr * cs + dc
            if not ccost[j] < np.inf:
                continue
            jr = j // cs
            jc = j - jr * cs
            yr = (jr - 1) * k + 0.5 * (k - 1) - src_r
            yc = (jc - 1) * k + 0.5 * (k - 1) - src_c
            seed = SEED_FACTOR * neutral * np.sqrt(yr * yr + yc * yc)
            pot[j] = seed
            state[j] = 1
            sl = int(seed * inv_w) & mask
            pcell[npool] = j
            pnext[npool] = heads[sl]
            heads[sl] = npool
            npool += 1
            queued += 1
    stop = np.inf
    status = ex.NOT_FOUND
    while queued > 0:
        while heads[cur & mask] < 0:
            cur += 1
        if cur * width > stop:
            break
        slot = cur & mask
        while True:
            e = heads[slot]
            if e < 0:
                break
            heads[slot] = pnext[e]
            queued -= 1
            i = pcell[e]
            if state[i] != 1:
                continue
            state[i] = 2
            pi = pot[i]
            for d in range(4):
                if d == 0:
                    m = i - 1
                    ok = opened[m] & _OPEN_RIGHT
                elif d == 1:
                    m = i + 1
                    ok = opened[i] & _OPEN_RIGHT
                elif d == 2:
                    m = i - cs
                    ok = opened[m] & _OPEN_DOWN
                else:
                    m = i + cs
                    ok = opened[i] & _OPEN_DOWN
                if ok == 0 or pot[m] <= pi:
                    continue
                # the quadratic update of m over its neighbours that open onto it
                pl = pot[m - 1] if opened[m - 1] & _OPEN_RIGHT else np.inf
                pr = pot[m + 1] if opened[m] & _OPEN_RIGHT else np.inf
                pd = pot[m - cs] if opened[m - cs] & _OPEN_DOWN else np.inf
                pu = pot[m + cs] if opened[m] & _OPEN_DOWN else np.inf
                p = ex.update(pl, pr, pd, pu, ccost[m], True)
                old = pot[m]
                if not p < old:
                    continue
                if state[m] == 2 and p > old - ex.REOPEN_TOL * (1.0 + old):
                    continue
                pot[m] = p
                bn = int(p * inv_w)
                if bn < cur:
                    bn = cur
                if state[m] == 1 and max(int(old * inv_w), cur) == bn:
                    continue                    # its entry is in that bucket already
                state[m] = 1
                if npool >= cap:
                    return ex.OVERFLOW
                sl = bn & mask
                pcell[npool] = m
                pnext[npool] = heads[sl]
                heads[sl] = npool
                npool += 1
                queued += 1
        if stop == np.inf and state[dst] == 2:
            stop = pot[dst] + 2.0 * top
            status = ex.OK
    if status != ex.OK:
        return status
    for j in range(n):            # not settled: the potential is above the last bucket swept
        if state[j] != 2 and ccost[j] < np.inf:
            pot[j] = stop
    rows = n // cs
    for r in range(rows):
        for c in range(cs):
            j = r * cs + c
            if pot[j] < np.inf:
                continue
            low = np.inf
            for dr in range(-1, 2):
                for dc2 in range(-1, 2):
                    rr = r + dr
                    cc = c + dc2
                    if 0 <= rr < rows and 0 <= cc < cs:
                        v = pot[rr * cs + cc]
                        if v < low and ccost[rr * cs + cc] < np.inf:
                            low = v
            if low < np.inf:
                pot[j] = low
    return ex.OK


class CoarseBound:
    """The coarse grid of one padded fine grid, and buffers for its potentials."""

    def __init__(self, grid: PaddedGrid, neutral_cost: float, block: int = BLOCK):
        rows = grid.height + 2
        self.block = block
        self.neutral = float(neutral_cost)
        self.stride = grid.stride
        hc = (rows + block - 1) // block
        wc = (grid.stride + block - 1) // block
        n = (hc + 2) * (wc + 2)
        self.cost = np.full(n, np.inf, np.float32)
        self.opened = np.zeros(n, np.uint8)
        self.cs = int(pool(grid.cost, grid.stride, rows, block, self.cost, self.opened))
        self._state = np.zeros(n, np.uint8)
        finite = self.cost[np.isfinite(self.cost)]
        self.top = float(finite.max()) if finite.size else 1.0     # the dearest block
        # Dijkstra order over the coarse costs: buckets as the fine search's, ``block`` times wider
        self.width = ex.bucket_width(float(finite.min()) / block if finite.size else 1.0) * block
        self._heads = np.full(ex.bucket_count(self.width, self.top), -1, np.int32)
        # entries: a cell per queueing (grown when re-opened cells need more)
        self._pcell = np.empty(5 * n + 1, np.int32)
        self._pnext = np.empty(5 * n + 1, np.int32)

    def coarse_cell(self, fine_index: int) -> int:
        r, c = divmod(int(fine_index), self.stride)
        return (r // self.block + 1) * self.cs + c // self.block + 1

    def _estimates(self, goal_index: int, start_index: int):
        """The coarse estimates to the goal and to the start at the block centres, less a cell's
        way to its block centre (never below 0), as new arrays; None when the coarse grid does not
        join the two blocks (a field missing from either side)."""
        to_goal = self.field(goal_index, start_index)
        if to_goal is None:
            return None
        to_start = self.field(start_index, goal_index)
        if to_start is None:
            return None
        slack = 0.5 * self.block * self.neutral       # a cell to its block's centre, at the cheapest cost
        for t in (to_goal, to_start):
            np.subtract(t, slack, out=t)
            np.maximum(t, 0.0, out=t)
        return to_goal, to_start

    def table(self, goal_index: int, start_index: int) -> np.ndarray | None:
        """The bidirectional search's table: at each block centre, half the difference of the
        estimates to the goal and to the start (``bidirectional_search``'s ``p(v)``, ``H_COARSE``);
        None when the coarse grid does not join the start's block to the goal's (then no fine
        path does either)."""
        est = self._estimates(goal_index, start_index)
        if est is None:
            return None
        to_goal, to_start = est
        with np.errstate(invalid="ignore"):
            np.subtract(to_goal, to_start, out=to_goal)
        to_goal *= 0.5
        # blocked blocks amid blocked blocks (inf - inf): no cell there or beside them is passable
        np.nan_to_num(to_goal, copy=False, nan=0.0, posinf=0.0, neginf=0.0)
        return to_goal

    def lower_bounds(self, goal_index: int, start_index: int, factor: float):
        """The pruned search's tables: ``factor`` x :meth:`_estimates` (to the goal, to the start);
        None when the coarse grid does not join the two blocks."""
        est = self._estimates(goal_index, start_index)
        if est is None:
            return None
        for t in est:
            t *= factor
            np.nan_to_num(t, copy=False, nan=0.0, posinf=0.0, neginf=0.0)
        return est

    def at(self, tab: np.ndarray, fine_index: int) -> float:
        """``tab`` interpolated at padded fine cell ``fine_index`` as the kernels do
        (``expanders._htab``), in Python: no numba for one value."""
        r, c = divmod(int(fine_index), self.stride)
        off, inv, cs = 0.5 * (self.block - 1), 1.0 / self.block, self.cs
        fr, fc = (r - off) * inv + 1.0, (c - off) * inv + 1.0
        i, j = int(fr), int(fc)
        u, v = fr - i, fc - j
        q = i * cs + j
        top = tab[q] + v * (tab[q + 1] - tab[q])
        bot = tab[q + cs] + v * (tab[q + cs + 1] - tab[q + cs])
        return float(top + u * (bot - top))

    def field(self, fine_index: int, other_index: int) -> np.ndarray | None:
        """The coarse potential from the block of padded fine cell ``fine_index``, as far as the
        block of ``other_index`` needs it (new array); None when it does not reach that block."""
        pot = np.empty(self.cost.shape[0])
        r, c = divmod(int(fine_index), self.stride)
        src, dst = self.coarse_cell(fine_index), self.coarse_cell(other_index)
        while True:
            status = coarse_potential(self.cost, self.opened, self.cs, src, dst, self.width, self.top, pot,
                                      self._state, self._heads, self._pcell, self._pnext, float(r), float(c),
                                      self.block, self.neutral)
            if status != ex.OVERFLOW:
                return pot if status == ex.OK else None
            self._pcell = np.empty(2 * self._pcell.shape[0], np.int32)     # re-opened cells filled it
            self._pnext = np.empty(2 * self._pnext.shape[0], np.int32)
