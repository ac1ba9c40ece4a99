"""Search kernels (numba): potential propagation and graph searches on a padded flat grid.

All kernels work on the padded flat layout of :mod:`gpp_sim.planner.costs`
(``cost`` float32, ``inf`` = blocked, a blocked border, ``stride = W + 2``) and
on caller-owned buffers, so that a planner reuses one set of arrays for every
call on maps of the same size. Before it starts, a kernel resets the cells
that the previous call touched (``touched[:ntouched_prev]``; the whole array in
one fill when they are more than an eighth of it); nothing is reallocated.

Queues. The potential kernels (navfn, astar-pf, gpp) use *bucket queues*
(Dial's algorithm, like the priority buffers of ROS navfn): keys are quantised
to buckets of width ``0.352 * neutral_cost`` (half the quadratic update's
smallest increase over its lowest neighbour), a circular array of bucket heads
points to singly linked entries in a preallocated pool, and a bucket is swept
whole (LIFO) before the next. Cells of one bucket are out of order by less
than a bucket width, so with Dijkstra order the kernels are
*label-correcting*: an expanded cell whose potential drops again (by more than
``REOPEN_TOL`` relative; only a neighbour in the same bucket can do that) is
queued and expanded again, and at the end every expanded cell holds the unique
solution of the (monotone) quadratic equations, i.e. the full-map Dijkstra
potential. With A* order re-opening cascades, so it is off unless asked
(``reopen``). The graph kernels (relaxed A*, wavefront) use array binary heaps
with lazy deletion. A kernel returns ``OVERFLOW`` when its pool / heap is full;
the caller grows it and runs it again.

Kernels
-------
``potential_search``     one direction: Dijkstra (navfn) or A* (astar-pf) over the
                         quadratic (or simple) potential, 4-connected.
``bidirectional_search`` the paper's Bidirectional A*: forward from the start
                         and backward from the goal, each with its own potential.
``grid_search``          8-connected search with parents: relaxed A* (binary map,
                         octile costs and heuristic) and Player wavefront (Dijkstra
                         from the goal with an obstacle-distance penalty).

Every 8-connected kernel forbids corner cutting: a diagonal move needs both
orthogonal neighbours passable.
"""

from __future__ import annotations

import math

import numpy as np
from ..kernels import njit, prefetch

INF = np.inf
OK = 0
NOT_FOUND = 1
OVERFLOW = -1

H_NONE = 0
H_EUCLIDEAN = 1
H_MANHATTAN = 2
H_COARSE = 3
HEURISTIC_CODES = {"none": H_NONE, "euclidean": H_EUCLIDEAN, "manhattan": H_MANHATTAN, "coarse": H_COARSE}
#: the tables argument of the kernels when ``hmode`` is not ``H_COARSE``
NO_TABLE = np.zeros(1)

STOP_PROOF = 0
STOP_CODES = {"proof": STOP_PROOF}

#: diagnostics written to ``out`` (float64[9]) by the potential kernels
D_EXPANDED_F, D_EXPANDED_B, D_TOUCHED, D_MEET, D_MU, D_PUSHES, D_REEXPANDED, D_NCAND, D_PRUNED = range(9)
#: meeting candidates whose sum ``Pf + Pb`` is within this fraction of ``mu``: the A*-order
#: potentials are off by a few per cent, so they cannot rank routes closer than that; the planner
#: compares the paths through them (see ``GppPlanner``)
MEET_RANGE = 0.02
#: at most this many candidates are listed (the best meeting cell after each bucket sweep; a list
#: of every cell within MEET_RANGE, kept per lowered neighbour in ``_sweep``, made the kernel
#: 7-12 % slower, even as a store in a rare branch)
MEET_CANDIDATES = 4096


# ----------------------------------------------------------------------------- heap
@njit(cache=True)
def heap_push(hk, hv, size, key, val):
    """Insert (key, val) into the binary min-heap of ``size`` entries; returns the new size."""
    i = size
    while i > 0:
        p = (i - 1) >> 1
        kp = hk[p]
        if kp <= key:
            break
        hk[i] = kp
        hv[i] = hv[p]
        i = p
    hk[i] = key
    hv[i] = val
    return size + 1


@njit(cache=True)
def heap_pop(hk, hv, size):
    """Remove the top entry (read ``hk[0], hv[0]`` first); returns the new size."""
    size -= 1
    key = hk[size]
    val = hv[size]
    i = 0
    while True:
        c = 2 * i + 1
        if c >= size:
            break
        kc = hk[c]
        if c + 1 < size:
            k2 = hk[c + 1]
            if k2 < kc:
                c += 1
                kc = k2
        if kc >= key:
            break
        hk[i] = kc
        hv[i] = hv[c]
        i = c
    hk[i] = key
    hv[i] = val
    return size


@njit(cache=True)
def _dist(i, stride, tr, tc, hmode):
    r = i // stride
    c = i - r * stride
    dr = r - tr
    dc = c - tc
    if hmode == H_EUCLIDEAN:
        return math.sqrt(dr * dr + dc * dc)
    if hmode == H_MANHATTAN:
        return abs(dr) + abs(dc)
    return 0.0


# ------------------------------------------------------------------ bucket queue
# A bucket queue (Dial) for the potential searches: a key k goes to bucket
# floor(k / width) (never below the bucket being swept); buckets are a circular
# array ``heads`` (power-of-two size, longer than the largest key increase of
# one update) of singly linked lists of entries in a pool (``pcell`` cell,
# ``pnext`` next entry), filled from 0 on every call. A cell has at most one
# live entry: ``state`` 1 = queued, 2 = expanded; an entry whose cell is not in
# state 1 is stale and skipped (``PRUNED``: no potential, listed for re-admission). Counters of
# one side live in ``ctr`` (int64); the bidirectional search keeps its own in the forward side's:
C_CUR, C_QN, C_NPOOL, C_EXP, C_PUSH, C_REEXP, C_NT, C_MEET, C_NPR, C_NCAND, C_LAST = range(11)
#: length of a ``ctr`` array
N_CTR = 11
#: ``state`` of a cell the pruned search did not enter (no potential; listed in its side's ``plist``)
PRUNED = 3
#: a decrease smaller than this (relative) does not re-open an expanded cell
REOPEN_TOL = 1e-9
#: the same under A* order (``reopen: true``): there every correction of a settled cell ripples
#: through all the cells settled after it, so only decreases above 0.1 % re-open a cell
REOPEN_TOL_ASTAR = 1e-3
#: ``reopen`` argument of the kernels that turns re-opening off
NO_REOPEN = -1.0


def reopen_tolerance(reopen: bool, dijkstra_order: bool) -> float:
    """The kernels' ``reopen`` argument: the relative decrease that re-opens a settled cell."""
    if dijkstra_order:
        return REOPEN_TOL
    return REOPEN_TOL_ASTAR if reopen else NO_REOPEN


def bucket_width(neutral_cost: float) -> float:
    """Half the quadratic update's smallest increase over its lowest neighbour (0.704 hf)."""
    return 0.5 * 0.704 * neutral_cost


def bucket_count(width: float, max_increase: float) -> int:
    """Power-of-two number of buckets spanning more than ``max_increase`` (+ margin)."""
    need = int(math.ceil(max_increase / width)) + 8
    nb = 16
    while nb < need:
        nb *= 2
    return nb


@njit(cache=True)
def _hdist(r, c, tr, tc, hmode):
    dr = r - tr
    dc = c - tc
    if hmode == H_EUCLIDEAN:
        return math.sqrt(dr * dr + dc * dc)
    return abs(dr) + abs(dc)


@njit(cache=True)
def _htab(r, c, tab, cs, off, inv):
    """``H_COARSE``'s heuristic term of cell (r, c) (padded row / column): the table ``tab`` of
    ``lower_bound`` (values at block centres, coarse stride ``cs``; ``off = (block - 1) / 2``,
    ``inv = 1 / block``) interpolated bilinearly."""
    fr = (r - off) * inv + 1.0         # coarse padded coordinates, > 0: int() is floor()
    fc = (c - off) * inv + 1.0
    i = int(fr)
    j = int(fc)
    u = fr - i
    v = fc - j
    q = i * cs + j
    top = tab[q] + v * (tab[q + 1] - tab[q])
    bot = tab[q + cs] + v * (tab[q + cs + 1] - tab[q + cs])
    return top + u * (bot - top)


@njit(cache=True)
def _htab_low(r, c, tab, cs, off, inv):
    """The least of the four block-centre values of ``tab`` that ``_htab`` interpolates between
    at cell (r, c): the pruned search's lower bound (an interpolation beside a wall mixes in the
    block beyond it, which can exceed the cell's own potential)."""
    i = int((r - off) * inv + 1.0)
    j = int((c - off) * inv + 1.0)
    q = np.uintp(i * cs + j)            # unsigned: no wraparound test per access (i, j >= 1)
    ucs = np.uintp(cs)
    one = np.uintp(1)
    a = min(tab[q], tab[q + one])
    b = min(tab[q + ucs], tab[q + ucs + one])
    return a if a < b else b


@njit(cache=True, inline="always")
def _lower_bound(r, c, use_lbtab, lbtab, cs, off, inv, lbw, lr, lc):
    """The pruned search's lower bound of cell (r, c)'s potential from the other end: ``lbtab``'s
    least value round it (``_htab_low``) when it has more than one value, else ``lbw`` x its
    straight distance to (``lr``, ``lc``)."""
    if use_lbtab:
        return _htab_low(r, c, lbtab, cs, off, inv)
    dr = r - lr
    dc = c - lc
    return lbw * math.sqrt(dr * dr + dc * dc)


@njit(cache=True, error_model="numpy")
def update(pl, pr, pd, pu, hf, quadratic):
    """The potential of a cell of cost ``hf`` from its four neighbours' (left, right, down, up):
    global_planner's QuadraticCalculator (``quadratic``) or the simple ``lowest + hf``."""
    tc = pl if pl < pr else pr
    ta = pd if pd < pu else pu
    if tc < ta:
        ta, tc = tc, ta
    if not quadratic:
        return ta + hf
    dc = tc - ta
    if dc >= hf:
        return ta + hf
    x = dc / hf
    v = (-0.2301 * x + 0.5307) * x + 0.7040
    return ta + hf * (v if v < 1.0 else 1.0)


@njit(cache=True, inline="always")
def _bucket(key, inv_w, cur, clamp, top):
    """The bucket of ``key`` (buckets of width ``1 / inv_w``): never below the current bucket
    ``cur``, and with ``clamp`` never above ``top``."""
    bk = int(key * inv_w)
    if bk < cur:
        return cur
    return top if clamp and bk > top else bk


# error_model='numpy': no zero-divisor test before ``dc / hf`` (hf >= neutral_cost >= 1; measured
# 0.97 x the time with numba's default Python error model, same plans)
@njit(cache=True, error_model="numpy")
def _sweep(cost, stride, quadratic, reopen, hmode, a, t1r, t1c, b, t2r, t2c, inv_w,
           pot, state, heads, pcell, pnext, ctr, other_pot, other_state, two_sided, touched, acc,
           tab, cs, blk, bound, lbw, lr, lc, lbtab, plist):
    """Expand every entry of bucket ``ctr[C_CUR]``, including those pushed into it meanwhile.

    Key of cell n: ``pot[n] + a * d(n, t1) - b * d(n, t2)`` (``hmode`` distance;
    ``H_NONE``: the potential). ``tab`` not None (``H_COARSE``): ``a * tab(n)``, the table
    interpolated (``_htab``; ``b`` unused), and a key more buckets ahead than the circular array
    holds goes to its last bucket (expanded early: only the table's jump across a wall does
    that); numba compiles the kernel apart for ``tab=None``, so the distance modes run without
    the table's code. ``reopen`` (>= 0): an expanded cell whose potential drops by more than
    this (relative) is queued again (label-correcting); < 0: never.
    ``two_sided``: track the meeting sum ``acc[0] = min(pot + other_pot)`` and
    its cell ``ctr[C_MEET]``; touched cells are those new to both sides.
    ``bound`` < inf prunes: a neighbour whose new potential plus a lower bound of its potential
    from the other end (``lbtab``'s least value round it, ``_htab_low``, when it has more than one value,
    else ``lbw`` x its straight distance to (``lr``, ``lc``)) exceeds ``bound`` gets neither
    potential nor entry: its state becomes ``PRUNED`` and it is listed once in ``plist``
    (``ctr[C_NPR]`` entries) for ``_readmit``; it is tested again whenever a neighbour is
    expanded; ``acc[1]`` keeps the least such sum.
    The four neighbours are four calls of the inner ``relax``, which numba inlines: straight code
    for each neighbour instead of a loop that picks it by a branch (LLVM left that loop rolled),
    with only the pool and touched counts in registers. While it expands a cell, the sweep asks
    for the cost lines of the rows beside the next entry's cell (``prefetch``), whose loads
    otherwise stall the sweep. Both change no arithmetic and no order: 0.83-0.94 x the kernel time
    on the bench_vs_ros.py pairs, plans bit-identical (docs/benchmarks.md).
    Returns OK or OVERFLOW (pool full).
    """
    mask = heads.shape[0] - 1
    umask = np.uintp(mask)
    cap = pcell.shape[0]
    cur = ctr[C_CUR]
    slot = np.uintp(cur) & umask
    npool0 = npool = ctr[C_NPOOL]
    nt = ctr[C_NT]
    pops = 0
    expanded = ctr[C_EXP]
    status = OK
    # unsigned cell indices: numba then emits no negative-index wraparound check per access (the
    # blocked border guarantees n +- 1 and n +- stride exist); the row of a cell by one multiply
    # ((i + 0.5) / stride is exact to far more than the 0.5 / stride it needs) instead of a division
    one = np.uintp(1)
    ust = np.uintp(stride)
    inv_stride = 1.0 / stride
    useh = hmode != H_NONE
    prune = bound < INF
    use_lbtab = lbtab.shape[0] > 1
    off = 0.5 * (blk - 1)
    inv = 1.0 / blk
    clamp = tab is not None
    top = cur + mask

    def relax(n, r, c, pi, npool, nt):
        """Neighbour ``n`` (padded row ``r``, column ``c``) of the expanded cell (potential
        ``pi``): its update, pruning test, entry and meeting sum; the pool and touched counts in
        and out (-1 for the pool: it is full). The rarer counters live in ``ctr`` / ``acc``."""
        old = pot[n]
        if old <= pi:
            return npool, nt            # the update exceeds pot[i]: i cannot lower n
        hf = cost[n]
        if hf == INF:
            return npool, nt
        sn = state[n]
        if sn == 2 and reopen < 0.0:
            return npool, nt
        p = update(pot[n - one], pot[n + one], pot[n - ust], pot[n + ust], hf, quadratic)
        if not p < old:
            return npool, nt
        if sn == 2:
            if p > old - reopen * (1.0 + old):
                return npool, nt
            ctr[C_REEXP] += 1
        if prune and (sn == 0 or sn == PRUNED):     # a queued / settled cell passed at a higher potential
            lb = _lower_bound(r, c, use_lbtab, lbtab, cs, off, inv, lbw, lr, lc)
            if p + lb > bound:
                if p + lb < acc[1]:
                    acc[1] = p + lb
                if sn == 0:
                    state[n] = PRUNED
                    plist[np.uintp(ctr[C_NPR])] = np.int32(n)
                    ctr[C_NPR] += 1
                    if other_state[n] == 0:
                        touched[np.uintp(nt)] = np.int32(n)
                        nt += 1
                return npool, nt
        h = 0.0
        if tab is not None:
            h = a * _htab(r, c, tab, cs, off, inv)
        elif useh:
            h = a * _hdist(r, c, t1r, t1c, hmode)
            if b != 0.0:
                h -= b * _hdist(r, c, t2r, t2c, hmode)
        bn = _bucket(p + h, inv_w, cur, clamp, top)
        push = True
        so = other_state[n]     # 1 byte per cell: far likelier cached than the other side's potential
        if sn == 1:
            push = _bucket(old + h, inv_w, cur, clamp, top) != bn
        elif sn == 0:
            if so == 0:
                touched[np.uintp(nt)] = np.int32(n)
                nt += 1
        pot[n] = p
        state[n] = 1
        if push:
            if npool >= cap:
                return -1, nt
            sl = np.uintp(bn) & umask
            up = np.uintp(npool)
            pcell[up] = np.int32(n)
            pnext[up] = heads[sl]
            heads[sl] = npool
            npool += 1
        if two_sided and so != 0:   # the other side may have a potential at n (0: inf; PRUNED: inf)
            q = other_pot[n]
            if p + q < acc[0]:
                acc[0] = p + q
                ctr[C_MEET] = np.int64(n)
        return npool, nt

    while True:
        e = heads[slot]
        if e < 0:
            break
        ue = np.uintp(e)
        e2 = pnext[ue]
        heads[slot] = e2
        pops += 1
        if e2 >= 0:             # the next entry's cells: the rows beside and beyond it
            j = np.uintp(pcell[np.uintp(e2)])
            prefetch(cost, j + ust)
            prefetch(cost, j - ust)
        i = np.uintp(pcell[ue])
        if state[i] != 1:
            continue
        state[i] = 2
        expanded += 1
        pi = pot[i]
        ri = int((np.int64(i) + 0.5) * inv_stride)
        ci = np.int64(i) - ri * stride
        npool, nt = relax(i - one, ri, ci - 1, pi, npool, nt)
        if npool >= 0:
            npool, nt = relax(i + one, ri, ci + 1, pi, npool, nt)
        if npool >= 0:
            npool, nt = relax(i - ust, ri - 1, ci, pi, npool, nt)
        if npool >= 0:
            npool, nt = relax(i + ust, ri + 1, ci, pi, npool, nt)
        if npool < 0:
            status = OVERFLOW
            npool = cap
            break
    ctr[C_QN] += npool - npool0 - pops
    ctr[C_PUSH] += npool - npool0
    ctr[C_NPOOL] = npool
    ctr[C_EXP] = expanded
    ctr[C_NT] = nt
    return status


@njit(cache=True, error_model="numpy")
def _readmit(cost, stride, quadratic, inv_w, pot, state, heads, pcell, pnext, ctr, other_pot, other_state,
             plist, acc, bound, lbw, lr, lc, lbtab, cs, blk, meet):
    """Lift one side's pruning to ``bound``: every listed ``PRUNED`` cell whose update from its
    neighbours' current potentials plus its lower bound (as ``_sweep`` tests it) is within
    ``bound`` gets that potential and an entry in its bucket; the others stay listed and
    ``acc[1]`` takes the least of their sums. A cell entered meets the other side as in
    ``_sweep`` (``acc[0]``). Moves ``ctr[C_CUR]`` down to the lowest bucket entered (no cell
    below it can change: an update exceeds each neighbour it uses). Returns (status, meet)."""
    mask = heads.shape[0] - 1
    cap = pcell.shape[0]
    use_lbtab = lbtab.shape[0] > 1
    off = 0.5 * (blk - 1)
    inv = 1.0 / blk
    npool = ctr[C_NPOOL]
    low = ctr[C_CUR]
    kept = 0
    for k in range(ctr[C_NPR]):
        n = plist[k]
        if state[n] != PRUNED:          # entered by a later sweep
            continue
        p = update(pot[n - 1], pot[n + 1], pot[n - stride], pot[n + stride], cost[n], quadratic)
        r = n // stride
        c = n - r * stride
        lb = _lower_bound(r, c, use_lbtab, lbtab, cs, off, inv, lbw, lr, lc)
        if p + lb > bound:
            plist[kept] = n
            kept += 1
            if p + lb < acc[1]:
                acc[1] = p + lb
            continue
        if npool >= cap:
            ctr[C_NPOOL] = npool
            return OVERFLOW, meet
        bn = int(p * inv_w)
        if bn < low:
            low = bn
        pot[n] = p
        state[n] = 1
        sl = bn & mask
        pcell[npool] = n
        pnext[npool] = heads[sl]
        heads[sl] = npool
        npool += 1
        ctr[C_QN] += 1
        ctr[C_PUSH] += 1
        if other_state[n] == 1 or other_state[n] == 2:
            q = other_pot[n]
            if p + q < acc[0]:
                acc[0] = p + q
                meet = n
    ctr[C_NPOOL] = npool
    ctr[C_NPR] = kept
    ctr[C_CUR] = low
    return OK, meet


@njit(cache=True)
def _reset_cells(touched, ntouched_prev, pot, state):
    """Give the cells of the previous call back their initial values (``inf`` / 0).

    Only those cells are written when they are few; when they are more than an eighth of the
    grid, one sequential fill of both arrays is cheaper (measured on the Nav2 warehouse: 4-5 ms
    for the whole 1.7 M-cell grid against 19 ms for 0.69 M scattered cells)."""
    if ntouched_prev * 8 > pot.shape[0]:
        pot[:] = INF
        state[:] = 0
        return
    for k in range(ntouched_prev):
        j = np.uintp(touched[k])        # unsigned: no wraparound test per access
        pot[j] = INF
        state[j] = 0


@njit(cache=True)
def _start_side(src, key, inv_w, pot, state, heads, pcell, pnext, ctr):
    heads[:] = -1
    ctr[:] = 0
    ctr[C_MEET] = -1
    if pcell.shape[0] < 1:
        return OVERFLOW
    b0 = int(key * inv_w)
    if b0 < 0:
        b0 = 0
    ctr[C_CUR] = b0
    pot[src] = 0.0
    state[src] = 1
    pcell[0] = src
    pnext[0] = -1
    heads[b0 & (heads.shape[0] - 1)] = 0
    ctr[C_NPOOL] = 1
    ctr[C_QN] = 1
    ctr[C_PUSH] = 1
    return OK


@njit(cache=True)
def _advance(heads, ctr):
    """Move ``ctr[C_CUR]`` to the first non-empty bucket; False if the queue is empty."""
    if ctr[C_QN] <= 0:
        return False
    mask = heads.shape[0] - 1
    cur = ctr[C_CUR]
    while heads[cur & mask] < 0:
        cur += 1
    ctr[C_CUR] = cur
    return True


# ------------------------------------------------------------------ one direction
@njit(cache=True)
def potential_search(cost, stride, src, dst, quadratic, hmode, hweight, margin, width, reopen,
                     pot, state, heads, pcell, pnext, touched, ntouched_prev, out):
    """Propagate the potential from ``src`` (potential 0) in bucket order of ``P + h``.

    ``h = hweight * distance(cell, dst)`` (``hmode``); ``hmode = H_NONE`` is
    Dijkstra. Buckets of ``width`` are swept whole; ``reopen`` makes the search
    label-correcting (exact fixed point on the expanded cells with Dijkstra
    order). With ``dst >= 0`` the search stops at the first bucket whose lower
    bound exceeds ``P(dst) + margin`` once ``dst`` is expanded (so the cells
    around ``dst`` have potentials for the gradient); ``dst < 0`` propagates
    over everything reachable. Returns OK, NOT_FOUND or OVERFLOW.
    """
    _reset_cells(touched, ntouched_prev, pot, state)
    inv_w = 1.0 / width
    ctr = np.zeros(8, np.int64)
    acc = np.full(1, INF)
    tr = 0
    tcol = 0
    if dst >= 0:
        tr = dst // stride
        tcol = dst - tr * stride
    else:
        hmode = H_NONE
    key0 = 0.0
    if hmode != H_NONE:
        key0 = hweight * _hdist(src // stride, src % stride, tr, tcol, hmode)
    status = _start_side(src, key0, inv_w, pot, state, heads, pcell, pnext, ctr)
    touched[0] = src
    ctr[C_NT] = 1
    stop_key = INF
    while status == OK:
        if not _advance(heads, ctr):
            break
        if ctr[C_CUR] * width > stop_key:
            break
        status = _sweep(cost, stride, quadratic, reopen, hmode, hweight, tr, tcol, 0.0, 0, 0, inv_w,
                        pot, state, heads, pcell, pnext, ctr, pot, state, False, touched, acc,
                        None, 0, 1, INF, 0.0, 0, 0, NO_TABLE, touched)
        if dst >= 0 and stop_key == INF and state[dst] == 2:
            stop_key = pot[dst] + margin
    out[:] = 0.0
    out[D_EXPANDED_F] = ctr[C_EXP]
    out[D_TOUCHED] = ctr[C_NT]
    out[D_MEET] = -1
    out[D_MU] = pot[dst] if dst >= 0 else INF
    out[D_PUSHES] = ctr[C_PUSH]
    out[D_REEXPANDED] = ctr[C_REEXP]
    if status == OVERFLOW:
        return OVERFLOW
    if dst >= 0 and state[dst] != 2:
        return NOT_FOUND
    return OK


@njit(cache=True)
def _bidir_loop(cost, touched, acc, scalars, fwd, bwd, tab, quadratic, hmode):
    """``bidirectional_search``'s sweeps until its stop rule, one bucket of one side at a time
    (its scalars and each side's arrays as tuples); ``tab`` is the table or None (the sweep
    compiled without it: one call per search, so one call level per bucket); ``quadratic`` and
    ``hmode`` as constants for gpp's default (the sweep is then compiled without the other modes'
    code: 0.94-0.99 x the fine search's time, same arithmetic). Leaves nt, meet,
    ncand, last in ``ctrF``; returns the status. Each side's arrays are unpacked once and each
    side has its own call: picking a side's tuple per bucket made numba count references to
    every array of both tuples on every bucket (3 % of a plan's samples)."""
    (stride, reopen, tolerance, width, inv_w, s, g, a_f, a_b, b_f, b_b, cs, blk, bound,
     lbw, nt, meet, ncand, last) = scalars
    potF, stF, headsF, pcellF, pnextF, ctrF, plistF, lbtabF = fwd
    potB, stB, headsB, pcellB, pnextB, ctrB, plistB, lbtabB = bwd
    sr = s // stride
    sc = s - sr * stride
    gr = g // stride
    gc = g - gr * stride
    status = OK
    while status == OK:
        if not _advance(headsF, ctrF) or not _advance(headsB, ctrB):
            break
        lbF = ctrF[C_CUR] * width
        lbB = ctrB[C_CUR] * width
        mu = acc[0]
        if mu < INF and lbF + lbB >= mu - tolerance * mu:
            break
        if lbF <= lbB:      # this side's arrays, the other's, and key terms (toward g, away from s)
            ctrF[C_NT] = nt
            ctrF[C_MEET] = meet
            status = _sweep(cost, stride, quadratic, reopen, hmode, a_f, gr, gc, b_f, sr, sc, inv_w,
                            potF, stF, headsF, pcellF, pnextF, ctrF, potB, stB, True, touched, acc, tab, cs, blk,
                            bound, lbw, gr, gc, lbtabF, plistF)
            nt = ctrF[C_NT]
            meet = ctrF[C_MEET]
        else:
            ctrB[C_NT] = nt
            ctrB[C_MEET] = meet
            status = _sweep(cost, stride, quadratic, reopen, hmode, a_b, sr, sc, b_b, gr, gc, inv_w,
                            potB, stB, headsB, pcellB, pnextB, ctrB, potF, stF, True, touched, acc, tab, cs, blk,
                            bound, lbw, sr, sc, lbtabB, plistB)
            nt = ctrB[C_NT]
            meet = ctrB[C_MEET]
        if ncand > touched.shape[0] - nt:       # the sweep listed touched cells over the newest candidates
            ncand = touched.shape[0] - nt
        if meet >= 0 and meet != last and ncand < MEET_CANDIDATES and touched.shape[0] - 1 - ncand > nt:
            touched[touched.shape[0] - 1 - ncand] = np.int32(meet)      # listed backwards at the end
            ncand += 1
            last = meet
    ctrF[C_NT] = nt
    ctrF[C_MEET] = meet
    ctrF[C_NCAND] = ncand
    ctrF[C_LAST] = last
    return status


# --------------------------------------------------------------- two directions
@njit(cache=True)
def bidirectional_search(cost, stride, s, g, quadratic, hmode, hweight, stop_rule, tolerance, width, reopen,
                         potF, stF, headsF, pcellF, pnextF, potB, stB, headsB, pcellB, pnextB,
                         touched, ntouched_prev, out, tab, cs, blk, bound, lbw, lbtabF, lbtabB,
                         ctrF, ctrB, acc, plistF, plistB, resume):
    """The paper's Bidirectional A* over the quadratic potential, on bucket queues.

    Forward search from ``s`` (``Pf``, ``Pf(s) = 0``) and backward from ``g``
    (``Pb``, ``Pb(g) = 0``). Keys use the *average* potential of Ikeda et al. /
    Goldberg & Harrelson, ``p(v) = w (d(v, g) - d(v, s)) / 2`` (``w = hweight``;
    zero for ``H_NONE``): forward key ``Pf + p``, backward key ``Pb - p``; the
    two are consistent with each other. With ``H_COARSE``, ``p(v)`` is ``hweight`` times the
    table ``tab`` interpolated (``lower_bound.CoarseBound.table``: half the difference of the
    coarse potentials from the goal and from the start, in cost units; coarse stride ``cs``,
    ``blk`` cells per block). Each step sweeps the whole current
    bucket of the side whose bucket lower bound ``lb`` is smaller.

    Meeting: whenever a cell's potential drops in one direction and it has a
    potential in the other, ``Pf + Pb`` is a candidate; ``mu`` is the smallest
    and ``meet`` its cell. Every cell that was ``meet`` after some bucket sweep is
    listed, backwards from the end of ``touched`` (``out[D_NCAND]`` entries, at most
    ``MEET_CANDIDATES``, never over the touched cells; those the touched cells reach later are
    dropped: the planner's array has room for both): the meeting cells of the routes the search
    ranked first on its way (see ``GppPlanner``).

    Stop rule (tested between bucket sweeps), ``STOP_PROOF``:
    ``lbF + lbB >= (1 - tolerance) mu``: with tolerance 0 no unexpanded cell can
    give a smaller sum (bidirectional Dijkstra's rule in reduced costs; exact for
    ``H_NONE``).

    Pruning (``bound`` < inf; gpp's ``search: pruned``): a forward cell whose ``Pf`` plus a lower
    bound of its ``Pb`` (``lbtabF``'s least value round it when it has more than one, else ``lbw`` x
    its straight distance to ``g``) exceeds ``bound`` is not entered, nor a backward one by
    ``lbtabB`` / its distance to ``s``; ``out[D_PRUNED]`` is the least sum pruned (inf: none).
    The pruned cells are listed (``plistF`` / ``plistB``, one entry per cell); ``resume`` (the
    buffers, ``ctrF`` / ``ctrB`` (``N_CTR``) and ``acc`` (2) as the previous call on the same
    pair left them) lifts the pruning to the new ``bound`` instead of starting again: the listed
    cells are re-admitted (``_readmit``), each side's current bucket moves down to the lowest one
    re-admitted, and the search goes on from there, label-correcting, so the settled cells keep
    their work (docs/planner.md says why this is the same search as one run at ``bound`` from the
    start). Returns OK, NOT_FOUND or OVERFLOW (then start again: the state is not resumable);
    diagnostics in ``out``, counting every call on the pair.
    """
    inv_w = 1.0 / width
    sr = s // stride
    sc = s - sr * stride
    gr = g // stride
    gc = g - gr * stride
    half = 0.5 * hweight
    a_f = a_b = b_f = b_b = half        # forward key Pf + a_f d(v, g) - b_f d(v, s); backward mirrored
    if hmode == H_COARSE:
        a_f = hweight
        a_b = -hweight
        b_f = b_b = 0.0
    off = 0.5 * (blk - 1)
    inv = 1.0 / blk
    key0 = 0.0
    key1 = 0.0
    if hmode != H_NONE:
        if hmode == H_COARSE:
            key0 = a_f * _htab(sr, sc, tab, cs, off, inv)
            key1 = a_b * _htab(gr, gc, tab, cs, off, inv)
        else:
            key0 = a_f * _hdist(sr, sc, gr, gc, hmode)
            key1 = a_b * _hdist(gr, gc, sr, sc, hmode)
    if resume:
        nt = ctrF[C_NT]
        meet = ctrF[C_MEET]
        ncand = ctrF[C_NCAND]
        last = ctrF[C_LAST]
        acc[1] = INF
        status, meet = _readmit(cost, stride, quadratic, inv_w, potF, stF, headsF, pcellF, pnextF, ctrF, potB, stB,
                                plistF, acc, bound, lbw, gr, gc, lbtabF, cs, blk, meet)
        if status == OK:
            status, meet = _readmit(cost, stride, quadratic, inv_w, potB, stB, headsB, pcellB, pnextB, ctrB, potF,
                                    stF, plistB, acc, bound, lbw, sr, sc, lbtabB, cs, blk, meet)
    else:
        _reset_cells(touched, ntouched_prev, potF, stF)
        _reset_cells(touched, ntouched_prev, potB, stB)
        acc[:] = INF
        status = _start_side(s, key0, inv_w, potF, stF, headsF, pcellF, pnextF, ctrF)
        if status == OK:
            status = _start_side(g, key1, inv_w, potB, stB, headsB, pcellB, pnextB, ctrB)
        touched[0] = s
        nt = 1
        if g != s:
            touched[1] = g
            nt = 2
        meet = -1
        if s == g:
            acc[0] = 0.0
            meet = s
        ncand = 0
        last = meet
    if status == OK:                    # the sweeps compiled with the table (H_COARSE) or without it
        scalars = (stride, reopen, tolerance, width, inv_w, s, g, a_f, a_b, b_f, b_b, cs, blk, bound,
                   lbw, nt, meet, ncand, last)
        fwd = (potF, stF, headsF, pcellF, pnextF, ctrF, plistF, lbtabF)
        bwd = (potB, stB, headsB, pcellB, pnextB, ctrB, plistB, lbtabB)
        if hmode == H_COARSE:
            status = _bidir_loop(cost, touched, acc, scalars, fwd, bwd, tab, quadratic, hmode)
        elif quadratic and hmode == H_NONE:     # gpp's default: a sweep compiled with these two as constants
            status = _bidir_loop(cost, touched, acc, scalars, fwd, bwd, None, True, H_NONE)
        else:
            status = _bidir_loop(cost, touched, acc, scalars, fwd, bwd, None, quadratic, hmode)
    else:
        ctrF[C_NT] = nt
        ctrF[C_MEET] = meet
        ctrF[C_NCAND] = ncand
        ctrF[C_LAST] = last
    nt = ctrF[C_NT]
    meet = ctrF[C_MEET]
    ncand = ctrF[C_NCAND]
    out[:] = 0.0
    out[D_EXPANDED_F] = ctrF[C_EXP]
    out[D_EXPANDED_B] = ctrB[C_EXP]
    out[D_TOUCHED] = nt
    out[D_MEET] = meet
    out[D_MU] = acc[0]
    out[D_PUSHES] = ctrF[C_PUSH] + ctrB[C_PUSH]
    out[D_REEXPANDED] = ctrF[C_REEXP] + ctrB[C_REEXP]
    out[D_NCAND] = ncand
    out[D_PRUNED] = acc[1]
    if status == OVERFLOW:
        return OVERFLOW
    if meet < 0:
        return NOT_FOUND
    return OK



# ------------------------------------------------------------ 8-connected graphs
@njit(cache=True)
def grid_search(passable, penalty, stride, src, dst, step, octile, dist, state, parent,
                hk, hv, touched, ntouched_prev, out):
    """8-connected search from ``src`` to ``dst`` with parent pointers, no corner cutting.

    Entering cell n costs ``step`` (``step * sqrt 2`` diagonally) plus ``penalty[n]``;
    with ``octile`` the key adds the octile distance to ``dst`` times ``step`` (A*,
    admissible since penalties are >= 0), otherwise it is Dijkstra. Parents point
    back towards ``src``. Returns OK, NOT_FOUND or OVERFLOW.
    """
    for k in range(ntouched_prev):
        j = touched[k]
        dist[j] = INF
        state[j] = 0
        parent[j] = -1
    nt = 0
    cap = hk.shape[0]
    gr = dst // stride
    gc = dst - gr * stride
    s2m1 = math.sqrt(2.0) - 1.0
    diag = step * math.sqrt(2.0)
    dist[src] = 0.0
    state[src] = 1
    parent[src] = -1
    touched[nt] = src
    nt += 1
    h = 0.0
    if octile:
        r = src // stride
        ar = abs(r - gr)
        ac = abs(src - r * stride - gc)
        h = step * (max(ar, ac) + s2m1 * min(ar, ac))
    size = heap_push(hk, hv, 0, h, src)
    expanded = 0
    status = NOT_FOUND
    while size > 0:
        i = hv[0]
        size = heap_pop(hk, hv, size)
        if state[i] == 2:
            continue
        state[i] = 2
        expanded += 1
        if i == dst:
            status = OK
            break
        di = dist[i]
        for k in range(8):
            if k == 0:
                n = i - 1
                w = step
            elif k == 1:
                n = i + 1
                w = step
            elif k == 2:
                n = i - stride
                w = step
            elif k == 3:
                n = i + stride
                w = step
            elif k == 4:
                n = i - stride - 1
                w = diag
                if passable[i - 1] == 0 or passable[i - stride] == 0:
                    continue
            elif k == 5:
                n = i - stride + 1
                w = diag
                if passable[i + 1] == 0 or passable[i - stride] == 0:
                    continue
            elif k == 6:
                n = i + stride - 1
                w = diag
                if passable[i - 1] == 0 or passable[i + stride] == 0:
                    continue
            else:
                n = i + stride + 1
                w = diag
                if passable[i + 1] == 0 or passable[i + stride] == 0:
                    continue
            if passable[n] == 0 or state[n] == 2:
                continue
            nd = di + w + penalty[n]
            if nd < dist[n]:
                if state[n] == 0:
                    state[n] = 1
                    touched[nt] = n
                    nt += 1
                dist[n] = nd
                parent[n] = i
                if size >= cap:
                    status = OVERFLOW
                    break
                h = 0.0
                if octile:
                    r = n // stride
                    ar = abs(r - gr)
                    ac = abs(n - r * stride - gc)
                    h = step * (max(ar, ac) + s2m1 * min(ar, ac))
                size = heap_push(hk, hv, size, nd + h, n)
        if status == OVERFLOW:
            break
    out[D_EXPANDED_F] = expanded
    out[D_TOUCHED] = nt
    out[D_MU] = dist[dst]
    return status