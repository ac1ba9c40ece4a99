"""Coarse-grid lower bound of the potential: gpp's ``heuristic: coarse``.

A distance heuristic knows nothing of walls or of the inflated cells a route must cross, so in
a warehouse of inflated aisles Bidirectional A* settles most of the map. This heuristic solves
the same quadratic potential on a grid of ``block x block`` cells first (a few thousand cells,
about 1 ms), and the fine search then uses it as its estimate of the remaining cost:

* a node is one 4-connected part of the passable cells of an 8 x 8 block (most blocks have one
  part or none; a wall thinner than a block splits it); it costs 8 times its *cheapest* cell, so
  along any route the coarse cost is not above the fine one;
* two parts of side-by-side blocks are joined only where a passable cell of one touches one of
  the other across their common edge, so neither a wall at a block edge nor a wall inside a block
  (its parts on either side are two nodes) can be crossed by the coarse potential;
* the coarse potential starts from the nodes of the 3 x 3 blocks round the source that join the
  source's part among themselves, each at 0.98 x the cheapest cost x the straight distance from
  the source cell to its block's centre (a lower bound of the fine potential there; from the
  source block's centre at 0 instead, cells beside the source were overestimated up to 2 x);
* a block's value is the least of its parts' potentials;
* a cell's estimate is the coarse potential interpolated bilinearly between the four nearest
  block centres, less ``block / 2`` cells at the cheapest cost (the way from a cell to its
  block's centre), never below 0.

It is an estimate, not a proven bound. Where clutter closes a block's edges, the coarse potential goes block by block without the
quadratic update's diagonal, and beside a wall the interpolation mixes in the block beyond it:
both overestimate locally. And the thin band the estimate makes the fine search settle leaves
the fine quadratic update without its second-axis neighbour along diagonal routes, so their
potentials come out a few per cent high and gpp can take the worse of two routes that close:
on one of 120 small cluttered-map pairs it misses gpp's quality bound. So as A* keys
(``search: astar``) this is an option; gpp's default, ``search: pruned``, takes the estimates as the
lower bound of its exact search (docs/planner.md, docs/benchmarks.md). Before issue 23's parts a block was one
node, and a lethal band thinner than a block joined both sides inside it: the estimate beyond such
a wall was 15 % low on four AWS hospital pairs (1.3-1.7 % with the parts). The per-map
part (the parts as bit masks, their costs and links) is built once per cost map, the two coarse potentials (from the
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
#: bit masks of an 8 x 8 block's cells (bit ``8 r + c``): column 0, all but column 0 / 7, row 0
_COL0 = np.uint64(0x0101010101010101)
_NOT_COL0 = np.uint64(0xFEFEFEFEFEFEFEFE)
_NOT_COL7 = np.uint64(0x7F7F7F7F7F7F7F7F)
_ROW0 = np.uint64(0xFF)
_ZERO = np.uint64(0)
_FULL = np.uint64(0xFFFFFFFFFFFFFFFF)
#: ``components``' flag of a node whose neighbours are not just the blocks beside it
_IRREGULAR = 16
_ONE = np.uint64(1)


@njit(cache=True)
def _part(seed, mask):
    """The 4-connected part of the cells of ``mask`` (an 8 x 8 block's bits) holding ``seed``'s."""
    x = seed
    while True:
        y = (x | ((x << _ONE) & _NOT_COL0) | ((x >> _ONE) & _NOT_COL7) | (x << np.uint64(8)) | (x >> np.uint64(8))) & mask
        if y == x:
            return x
        x = y


@njit(cache=True)
def _part_cost(cost, stride, r0, c0, part):
    """The cheapest cost of the cells of ``part`` in the block at fine (``r0``, ``c0``)."""
    low = np.inf
    for q in range(64):
        if (part >> np.uint64(q)) & _ONE:
            v = cost[(r0 + q // 8) * stride + c0 + q % 8]
            if v < low:
                low = v
    return low


@njit(cache=True)
def components(cost, stride, rows, ncost, nblock, pmask, extra0, nparts, nbr4, ohead, onext, onbr, oside, flags, out,
               span):
    """The coarse graph of a padded fine grid (``cost``, ``rows x stride``): one node per
    4-connected part of the passable cells of each 8 x 8 block (bit masks: ``pmask``).

    Node ``j`` (padded coarse index, stride ``wc + 2``) is block ``j``'s first part; its
    ``nparts[j] - 1`` other parts are nodes ``extra0[j]``, ``extra0[j] + 1``, ... after the blocks
    (``nblock`` gets their block; the caller fills it 0, 1, ...). ``ncost`` (inf-filled) gets 8 x
    each part's cheapest cell cost. Two parts of side-by-side blocks are joined when a passable cell
    of one touches a passable one of the other across their common edge: ``nbr4[4 m + s]`` is node
    m's neighbour on side ``s`` (0 left, 1 right, 2 above, 3 below; the caller fills the sentinel
    node, whose potential stays inf), further neighbours on a side (beside a split block) are
    linked from ``ohead[m]`` (``onext`` / ``onbr`` / ``oside``; -1 ends). ``flags[m]`` (zeros):
    ``_IRREGULAR`` where a neighbour is not the block beside on its side or there are links, else
    bit ``s`` set where side ``s`` has its neighbour (the block beside), so that the potential takes
    most nodes by offsets (``nbr4`` is 16 bytes a node: on the Nav2 warehouse 0.43 MB against the
    flags' 27 kB, and the potential over ``nbr4`` alone took 1.2-1.5 x the time). The sentinel's
    slots (``ncost.shape[0] - 1``) are renumbered to the node after the last. ``out`` = (nodes,
    split blocks), ``span`` = the least and largest finite node cost (inf, -inf: none); returns 0,
    or -1 when the node or link arrays are too small."""
    k = 8
    wc = (stride + k - 1) // k
    cs = wc + 2
    hc = (rows + k - 1) // k
    nb = (hc + 2) * cs
    bmin = np.full(nb, np.inf, np.float32)
    whole = stride // k                 # blocks of 8 full columns (the last may be narrower)
    # masks and cheapest costs, row by row (sequential reads; branch-free, 8 cells at a time: 0.7 x
    # the time of a loop with branches over each block's columns; unsigned indices, so that numba
    # emits no negative-index wraparound test per access and LLVM vectorises: 0.15-0.4 x signed)
    inf = np.float32(np.inf)
    for r in range(rows):
        row = np.uintp((r // k + 1) * cs + 1)
        base = np.uintp(r * stride)
        sh = np.uint64((r % k) * k)
        for jb in range(whole):
            c0 = base + np.uintp(jb * k)
            j = row + np.uintp(jb)
            m = bmin[j]
            bits = _ZERO
            for c in range(8):
                v = cost[c0 + np.uintp(c)]
                m = min(m, v)
                bits |= np.uint64(v < inf) << np.uint64(c)
            bmin[j] = m
            pmask[j] |= bits << sh
        for jb in range(whole, wc):         # the last, narrower block
            c0 = base + np.uintp(jb * k)
            j = row + np.uintp(jb)
            m = bmin[j]
            bits = _ZERO
            for c in range(stride - jb * k):
                v = cost[c0 + np.uintp(c)]
                m = min(m, v)
                bits |= np.uint64(v < inf) << np.uint64(c)
            bmin[j] = m
            pmask[j] |= bits << sh
    # parts
    nodes = nb
    nsplit = 0
    cap_n = ncost.shape[0] - 1
    for j in range(nb):
        mask = pmask[j]
        if mask == _ZERO:
            continue
        first = mask if mask == _FULL else _part(mask & (_ZERO - mask), mask)
        nparts[j] = 1
        if first == mask:
            ncost[j] = k * bmin[j]
            continue
        r0 = (j // cs - 1) * k
        c0 = (j % cs - 1) * k
        pmask[j] = first
        ncost[j] = k * _part_cost(cost, stride, r0, c0, first)
        rest = mask ^ first
        extra0[j] = nodes
        nsplit += 1
        while rest != _ZERO:
            if nodes >= cap_n:
                return -1
            part = _part(rest & (_ZERO - rest), rest)
            pmask[nodes] = part
            ncost[nodes] = k * _part_cost(cost, stride, r0, c0, part)
            nblock[nodes] = j
            nodes += 1
            nparts[j] += 1
            rest ^= part
    # edges: to the block on the right (sides 1 / 0) and to the one below (3 / 2)
    nl = 0
    cap_l = onbr.shape[0]
    for j in range(nb):
        if nparts[j] == 0:
            continue
        for d in range(2):
            o = j + 1 if d == 0 else j + cs
            if o >= nb or nparts[o] == 0:
                continue
            if d == 0:
                touch = (pmask[j] >> np.uint64(7)) & pmask[o] & _COL0 if nparts[j] == 1 and nparts[o] == 1 else _ONE
            else:
                touch = (pmask[j] >> np.uint64(56)) & pmask[o] & _ROW0 if nparts[j] == 1 and nparts[o] == 1 else _ONE
            if touch == _ZERO:
                continue
            if nparts[j] == 1 and nparts[o] == 1:   # each of these two slots has this one writer
                nbr4[np.uintp(4 * j + 2 * d + 1)] = o
                nbr4[np.uintp(4 * o + 2 * d)] = j
                continue
            for pa in range(nparts[j]):
                a = j if pa == 0 else extra0[j] + pa - 1
                for pb in range(nparts[o]):
                    b = o if pb == 0 else extra0[o] + pb - 1
                    if d == 0:
                        t = (pmask[a] >> np.uint64(7)) & pmask[b] & _COL0
                    else:
                        t = (pmask[a] >> np.uint64(56)) & pmask[b] & _ROW0
                    if t == _ZERO:
                        continue
                    for end in range(2):        # b on a's side 1 / 3, a on b's side 0 / 2
                        x, y, sd = (a, b, 2 * d + 1) if end == 0 else (b, a, 2 * d)
                        if nbr4[4 * x + sd] == cap_n:
                            nbr4[4 * x + sd] = y
                        else:
                            if nl >= cap_l:
                                return -1
                            onbr[nl] = y
                            oside[nl] = sd
                            onext[nl] = ohead[x]
                            ohead[x] = nl
                            nl += 1
    for m in range(nodes):
        if ohead[m] >= 0 or m >= nb:
            flags[m] = _IRREGULAR
            continue
        f = 0
        for sd in range(4):
            x = nbr4[4 * m + sd]
            if x == cap_n:
                continue
            d = 1 if sd < 2 else cs
            if x != (m - d if sd % 2 == 0 else m + d):
                f = _IRREGULAR
                break
            f |= 1 << sd
        flags[m] = f
    for q in range(4 * (nodes + 1)):        # the sentinel (no neighbour) becomes node ``nodes``
        if nbr4[q] == cap_n:
            nbr4[q] = nodes
    lo = np.inf
    hi = -np.inf
    for m in range(nodes):
        v = ncost[m]
        if v < np.inf:
            lo = min(lo, v)
            hi = max(hi, v)
    out[0] = nodes
    out[1] = nsplit
    span[0] = lo
    span[1] = hi
    return 0
@njit(cache=True, error_model="numpy")
def _node_update(m, pot, nbr4, ohead, onext, onbr, oside, hf):
    """The quadratic update of node ``m`` (cost ``hf``) over its neighbours (``nbr4`` and the links):
    the least potential on each side (left, right, above, below), as a fine cell's update takes its
    four neighbours. (A node with ``components``' regular flags is updated inline, by offsets.)"""
    q = 4 * m
    pl = pot[nbr4[q]]
    pr = pot[nbr4[q + 1]]
    pd = pot[nbr4[q + 2]]
    pu = pot[nbr4[q + 3]]
    e = ohead[m]
    while e >= 0:
        v = pot[onbr[e]]
        sd = oside[e]
        if sd == 0:
            pl = min(pl, v)
        elif sd == 1:
            pr = min(pr, v)
        elif sd == 2:
            pd = min(pd, v)
        else:
            pu = min(pu, v)
        e = onext[e]
    return ex.update(pl, pr, pd, pu, hf, True)


@njit(cache=True)
def _seed_visit(m, state, nblock, cs, br0, bc0, found, nfound):
    """``coarse_potential``'s seed search: list node ``m`` (``found``, ``nfound`` of them) when it
    is new and its block is one of the 3 x 3 round block (``br0``, ``bc0``); returns the count."""
    if state[m] != 0:
        return nfound
    b = nblock[m]
    jr = b // cs - 1
    jc = b - (jr + 1) * cs - 1
    if abs(jr - br0) > 1 or abs(jc - bc0) > 1:
        return nfound
    state[m] = 1
    found[nfound] = m
    return nfound + 1


@njit(cache=True, error_model="numpy")
def coarse_potential(ncost, nbr4, ohead, onext, onbr, oside, flags, nblock, cs, src, dst, width, top, pot, state,
                     heads, pcell, pnext, src_r, src_c, k, neutral, tab):
    """The quadratic potential over the coarse graph (:func:`components`; its last node is the
    sentinel, whose potential stays inf; ``nblock[m]`` is node m's block) from fine cell
    (``src_r``, ``src_c``) (padded row and column; in node ``src``), in Dijkstra order on a bucket
    queue of ``width`` (label-correcting like the fine kernels: exact). Seeds: every node of the
    3 x 3 blocks round the source's block that a path of nodes among those blocks joins to ``src``
    (not a part beyond a thin wall), at ``SEED_FACTOR`` x the cheapest cost x the straight distance
    from the source cell to its block's centre (a lower bound of the fine potential there). It stops
    once every bucket below ``pot[dst] + 2 top`` (``top``: the dearest node) is swept (the nodes a
    search between the two expands stay below that), and every node not settled by then gets that
    bound. ``tab`` (one value per block, the padded coarse layout of stride ``cs``) gets the least
    potential of each block's nodes, and every block left at inf (blocked or unreached) the least
    value of its eight passable neighbours, so that the interpolation beside a blocked block stays
    finite. A node's neighbours are visited by the inner ``visit``, inlined by numba: for a regular
    node once per side it has, as straight code (0.95 x the two fields' time, tables identical).
    Returns OK, NOT_FOUND (``dst`` not reached) or OVERFLOW (pool full)."""
    n = pot.shape[0]
    sentinel = n - 1
    pot[:] = np.inf
    state[:] = 0
    heads[:] = -1
    mask = heads.shape[0] - 1
    cap = pcell.shape[0]
    inv_w = 1.0 / width
    br0 = int(src_r) // k
    bc0 = int(src_c) // k
    found = np.empty(9 * k * k + 9, np.int32)
    found[0] = src
    state[src] = 1
    state[sentinel] = 2
    nfound = 1
    head = 0
    while head < nfound:
        i = found[head]
        head += 1
        for f in range(4):
            nfound = _seed_visit(nbr4[4 * i + f], state, nblock, cs, br0, bc0, found, nfound)
        g = ohead[i]
        while g >= 0:
            nfound = _seed_visit(onbr[g], state, nblock, cs, br0, bc0, found, nfound)
            g = onext[g]
    npool = 0
    pops = 0
    cur = 0
    for q in range(nfound):
        j = found[q]
        b = nblock[j]
        jr = b // cs
        jc = b - jr * cs
        yr = (jr - 1) * k + 0.5 * (k - 1) - src_r
        yc = (jc - 1) * k + 0.5 * (k - 1) - src_c
        seed = SEED_FACTOR * neutral * np.sqrt(yr * yr + yc * yc)
        pot[j] = seed
        sl = int(seed * inv_w) & mask
        pcell[npool] = j
        pnext[npool] = heads[sl]
        heads[sl] = npool
        npool += 1
    stop = np.inf
    status = ex.NOT_FOUND
    # unsigned node indices in the loop below: no negative-index wraparound test per access
    one = np.uintp(1)
    ucs = np.uintp(cs)
    usentinel = np.uintp(sentinel)

    def visit(m, pi, cur, npool):
        """Neighbour node ``m`` of the node expanded (potential ``pi``) in bucket ``cur``: its
        update and entry; the pool count in and out (-1: the pool is full)."""
        m = np.uintp(m)
        old = pot[m]
        if old <= pi:
            return npool            # (the sentinel's inf too: it is never updated, being settled)
        if m == usentinel:
            return npool
        fm = flags[m]
        if fm == _IRREGULAR:
            p = _node_update(m, pot, nbr4, ohead, onext, onbr, oside, ncost[m])
        else:
            p = ex.update(pot[m - one] if fm & 1 else np.inf, pot[m + one] if fm & 2 else np.inf,
                          pot[m - ucs] if fm & 4 else np.inf, pot[m + ucs] if fm & 8 else np.inf, ncost[m], True)
        if not p < old:
            return npool
        if state[m] == 2 and p > old - ex.REOPEN_TOL * (1.0 + old):
            return npool
        pot[m] = p
        bn = int(p * inv_w)
        if bn < cur:
            bn = cur
        if state[m] == 1 and max(int(old * inv_w), cur) == bn:
            return npool                # its entry is in that bucket already
        state[m] = 1
        if npool >= cap:
            return -1
        sl = bn & mask
        pcell[npool] = m
        pnext[npool] = heads[sl]
        heads[sl] = npool
        return npool + 1

    while npool > pops:             # entries queued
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
            pops += 1
            i = np.uintp(pcell[e])
            if state[i] != 1:
                continue
            state[i] = 2
            pi = pot[i]
            fl = flags[i]
            if fl == _IRREGULAR:        # its sides' neighbours, then its links, in that order
                for sd in range(4):
                    if npool >= 0:
                        npool = visit(nbr4[4 * i + sd], pi, cur, npool)
                g = ohead[i]
                while g >= 0 and npool >= 0:
                    npool = visit(onbr[g], pi, cur, npool)
                    g = onext[g]
            else:                       # a regular node: the blocks beside it (the four calls inlined)
                if fl & 1:
                    npool = visit(i - one, pi, cur, npool)
                if fl & 2 and npool >= 0:
                    npool = visit(i + one, pi, cur, npool)
                if fl & 4 and npool >= 0:
                    npool = visit(i - ucs, pi, cur, npool)
                if fl & 8 and npool >= 0:
                    npool = visit(i + ucs, pi, cur, npool)
            if npool < 0:
                return ex.OVERFLOW
        if stop == np.inf and state[dst] == 2:
            stop = pot[dst] + 2.0 * top
            status = ex.OK
    if status != ex.OK:
        return status
    tab[:] = np.inf
    for j in range(sentinel):     # not settled: the potential is above the last bucket swept
        v = pot[j] if state[j] == 2 else (stop if ncost[j] < np.inf else np.inf)
        b = nblock[j]
        if v < tab[b]:
            tab[b] = v
    nb = tab.shape[0]
    rows = nb // cs
    for r in range(rows):
        for c in range(cs):
            j = r * cs + c
            if tab[j] < np.inf:
                continue
            low = np.inf
            for dr in range(-1, 2):
                for dc2 in range(-1, 2):
                    rr = r + dr
                    cc = c + dc2
                    if 0 <= rr < rows and 0 <= cc < cs:
                        v = tab[rr * cs + cc]
                        if v < low and ncost[rr * cs + cc] < np.inf:
                            low = v
            if low < np.inf:
                tab[j] = low
    return ex.OK


@njit(cache=True)
def _bound_table(t, slack, factor):
    """In place: ``max(t - slack, 0) * factor``, and 0 where that is not finite (inf, nan): the
    pruned search's table from a coarse field (``CoarseBound.lower_bounds``)."""
    for i in range(t.shape[0]):
        v = t[i] - slack
        if v < 0.0:
            v = 0.0
        v *= factor
        t[i] = v if np.isfinite(v) else 0.0
    return 0


class CoarseBound:
    """The coarse graph of one padded fine grid (:func:`components`), and buffers for its
    potentials."""

    def __init__(self, grid: PaddedGrid, neutral_cost: float, block: int = BLOCK):
        if block != BLOCK:
            raise ValueError(f"the coarse grid's blocks are {BLOCK} x {BLOCK} cells (bit masks), not {block}")
        rows = grid.height + 2
        k = self.block = block
        self.neutral = float(neutral_cost)
        self.stride = grid.stride
        hc = (rows + k - 1) // k
        self.cs = (grid.stride + k - 1) // k + 2
        nb = self.nblocks = (hc + 2) * self.cs
        spare = nb // 16 + 64                 # room for extra parts and side links (doubled when short)
        out = np.zeros(2, np.int64)
        span = np.zeros(2)
        while True:
            cap = nb + spare
            cost = np.full(cap + 1, np.inf, np.float32)
            nblock = np.arange(cap + 1, dtype=np.int32)
            pmask = np.zeros(cap, np.uint64)
            self.extra0 = np.full(nb, -1, np.int32)
            self.nparts = np.zeros(nb, np.uint8)
            nbr4 = np.full(4 * (cap + 1), cap, np.int32)
            ohead = np.full(cap + 1, -1, np.int32)
            onext = np.empty(spare, np.int32)
            onbr = np.empty(spare, np.int32)
            oside = np.empty(spare, np.uint8)
            flags = np.zeros(cap + 1, np.uint8)
            if components(grid.cost, grid.stride, rows, cost, nblock, pmask, self.extra0, self.nparts, nbr4, ohead,
                          onext, onbr, oside, flags, out, span) == 0:
                break
            spare *= 2
        n = int(out[0])
        self.nsplit = int(out[1])
        # the sentinel (no neighbour; potential inf) is node n
        self.cost = cost[:n + 1]
        self.nblock, self.pmask = nblock[:n + 1], pmask[:n]
        self.nbr4, self.ohead, self.onext, self.onbr, self.oside = nbr4[:4 * (n + 1)], ohead[:n + 1], onext, onbr, oside
        self.flags = flags[:n + 1]
        self.flags[n] = _IRREGULAR           # the sentinel: its four slots are itself
        self._state = np.zeros(n + 1, np.uint8)
        lo, hi = float(span[0]), float(span[1])
        some = hi >= lo                     # a finite node cost
        self.top = hi if some else 1.0      # the dearest node
        # Dijkstra order over the coarse costs: buckets as the fine search's, ``block`` times wider
        self.width = ex.bucket_width(lo / block if some else 1.0) * block
        self._heads = np.full(ex.bucket_count(self.width, self.top), -1, np.int32)
        # entries: a node per queueing (grown when re-opened nodes need more)
        self._pcell = np.empty(5 * n + 1, np.int32)
        self._pnext = np.empty(5 * n + 1, np.int32)

    def coarse_cell(self, fine_index: int) -> int:
        """The block (padded coarse index) of padded fine cell ``fine_index``."""
        r, c = divmod(int(fine_index), self.stride)
        return (r // self.block + 1) * self.cs + c // self.block + 1

    def node(self, fine_index: int) -> int:
        """The node (the part of its block) of passable padded fine cell ``fine_index``."""
        j = self.coarse_cell(fine_index)
        if self.nparts[j] < 2:
            return j
        r, c = divmod(int(fine_index), self.stride)
        bit = np.uint64(1) << np.uint64((r % self.block) * self.block + c % self.block)
        for part in range(1, int(self.nparts[j])):
            m = int(self.extra0[j]) + part - 1
            if self.pmask[m] & bit:
                return m
        return j

    def _fields(self, goal_index: int, start_index: int):
        """The coarse fields to the goal and to the start (new arrays) and a cell's way to its
        block's centre at the cheapest cost (what the estimates subtract); None when the coarse
        grid does not join the two blocks (a field missing from either side)."""
        to_goal = self.field(goal_index, start_index)
        if to_goal is None:
            return None
        to_start = self.field(start_index, goal_index)
        if to_start is None:
            return None
        return to_goal, to_start, 0.5 * self.block * self.neutral

    def _estimates(self, goal_index: int, start_index: int):
        """The coarse estimates to the goal and to the start at the block centres, less a cell's
        way to its block centre (never below 0), as new arrays; None when the coarse grid does not
        join the two blocks."""
        fields = self._fields(goal_index, start_index)
        if fields is None:
            return None
        to_goal, to_start, slack = fields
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
        """The pruned search's tables: ``factor`` x :meth:`_estimates` (to the goal, to the start),
        0 where that is not finite; None when the coarse grid does not join the two blocks. (The
        same arithmetic as :meth:`_estimates` and the scaling, in one compiled pass per table:
        numpy's five passes and ``nan_to_num`` cost 0.1 ms a plan.)"""
        fields = self._fields(goal_index, start_index)
        if fields is None:
            return None
        to_goal, to_start, slack = fields
        _bound_table(to_goal, slack, factor)
        _bound_table(to_start, slack, factor)
        return to_goal, to_start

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
        """The coarse potential from the part of padded fine cell ``fine_index``, per block (the
        least of its parts), as far as the part of ``other_index`` needs it (new array); None when
        it does not reach that part."""
        tab = np.empty(self.nblocks)
        pot = np.empty(self.cost.shape[0])
        r, c = divmod(int(fine_index), self.stride)
        src, dst = self.node(fine_index), self.node(other_index)
        while True:
            status = coarse_potential(self.cost, self.nbr4, self.ohead, self.onext, self.onbr, self.oside, self.flags,
                                      self.nblock, self.cs, src, dst, self.width, self.top, pot, self._state,
                                      self._heads, self._pcell, self._pnext, float(r), float(c), self.block,
                                      self.neutral, tab)
            if status != ex.OVERFLOW:
                return tab if status == ex.OK else None
            self._pcell = np.empty(2 * self._pcell.shape[0], np.int32)     # re-opened nodes filled it
            self._pnext = np.empty(2 * self._pnext.shape[0], np.int32)
