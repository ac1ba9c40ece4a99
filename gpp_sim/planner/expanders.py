"""Search kernels (numba): potential propagation and graph searches on a padded flat grid.

All kernels work on the padded flat layout of :mod:`gpp_sim.planner.costs`
(``cost`` float64, ``inf`` = blocked, a blocked border, ``stride = W + 2``) and
on caller-owned buffers, so that a planner reuses one set of arrays for every
call on maps of the same size. Before it starts, a kernel resets only the cells
that the previous call touched (``touched[:ntouched_prev]``); nothing is
reallocated or cleared in full.

Priority queues are array-based binary heaps with lazy deletion: a decreased
key is pushed again and stale entries are skipped when popped (a cell is closed
the first time it is popped; later entries of a closed cell are stale). A
kernel returns ``OVERFLOW`` when a heap is full; the caller grows the heap and
runs it again.

Kernels
-------
``potential_search``     one direction: Dijkstra (navfn) or A* (astar-pf) over the
                         quadratic (or simple) potential, 4-connected.
``bidirectional_search`` the paper's Bidirectional A*: forward from the start
                         and backward from the goal, each with its own potential.
``octile_astar``         relaxed A*: binary map, 8-connected, octile costs, parents.
``wavefront_search``     Player wavefront: 8-connected Dijkstra from the goal with
                         an obstacle-distance penalty, parents.

Every 8-connected kernel forbids corner cutting: a diagonal move needs both
orthogonal neighbours passable.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .potential import quadratic_potential, simple_potential

INF = np.inf
OK = 0
NOT_FOUND = 1
OVERFLOW = -1

H_NONE = 0
H_EUCLIDEAN = 1
H_MANHATTAN = 2
HEURISTIC_CODES = {"none": H_NONE, "euclidean": H_EUCLIDEAN, "manhattan": H_MANHATTAN}

STOP_PROOF = 0
STOP_MEET = 1
STOP_CODES = {"proof": STOP_PROOF, "meet": STOP_MEET}

#: diagnostics written to ``out`` (float64[8]) by the potential kernels
D_EXPANDED_F, D_EXPANDED_B, D_TOUCHED, D_MEET, D_MU, D_PUSHES, D_DEFERRED = range(7)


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


# ------------------------------------------------------------------ one direction
@njit(cache=True)
def potential_search(cost, stride, src, dst, quadratic, hmode, hweight, margin,
                     pot, state, hk, hv, touched, ntouched_prev, out):
    """Propagate the potential from ``src`` (potential 0) in order of ``P + h``.

    ``h = hweight * distance(cell, dst)`` (``hmode``); ``hmode = H_NONE`` is
    Dijkstra. With ``dst >= 0`` the search stops once the popped key exceeds
    the key at which ``dst`` was closed by ``margin`` (so the cells around
    ``dst`` have potentials for the gradient); ``dst < 0`` propagates over
    everything reachable. Returns OK, NOT_FOUND (dst never reached) or OVERFLOW.
    """
    for k in range(ntouched_prev):
        j = touched[k]
        pot[j] = INF
        state[j] = 0
    nt = 0
    cap = hk.shape[0]
    tr = 0
    tcol = 0
    if dst >= 0:
        tr = dst // stride
        tcol = dst - tr * stride
    else:
        hmode = H_NONE
    pot[src] = 0.0
    state[src] = 1
    touched[nt] = src
    nt += 1
    size = heap_push(hk, hv, 0, hweight * _dist(src, stride, tr, tcol, hmode), src)
    pushes = 1
    expanded = 0
    stop_key = INF
    status = OK
    while size > 0:
        key = hk[0]
        i = hv[0]
        size = heap_pop(hk, hv, size)
        if state[i] == 2:
            continue
        if key > stop_key:
            break
        state[i] = 2
        expanded += 1
        if i == dst:
            stop_key = key + margin
        for k in range(4):
            if k == 0:
                n = i - 1
            elif k == 1:
                n = i + 1
            elif k == 2:
                n = i - stride
            else:
                n = i + stride
            if state[n] == 2:
                continue
            hf = cost[n]
            if hf == INF:
                continue
            if quadratic:
                p = quadratic_potential(pot, n, stride, hf)
            else:
                p = simple_potential(pot, n, stride, hf)
            if p < pot[n]:
                if state[n] == 0:
                    state[n] = 1
                    touched[nt] = n
                    nt += 1
                pot[n] = p
                if size >= cap:
                    status = OVERFLOW
                    break
                size = heap_push(hk, hv, size, p + hweight * _dist(n, stride, tr, tcol, hmode), n)
                pushes += 1
        if status == OVERFLOW:
            break
    out[D_EXPANDED_F] = expanded
    out[D_EXPANDED_B] = 0
    out[D_TOUCHED] = nt
    out[D_MEET] = -1
    out[D_MU] = pot[dst] if dst >= 0 else INF
    out[D_PUSHES] = pushes
    if status == OVERFLOW:
        return OVERFLOW
    if dst >= 0 and state[dst] != 2:
        return NOT_FOUND
    return OK


# --------------------------------------------------------------- two directions
@njit(cache=True)
def _avg_potential(n, stride, half, hmode, gr, gc, sr, sc):
    r = n // stride
    c = n - r * stride
    if hmode == H_EUCLIDEAN:
        return half * (math.sqrt((r - gr) * (r - gr) + (c - gc) * (c - gc))
                       - math.sqrt((r - sr) * (r - sr) + (c - sc) * (c - sc)))
    if hmode == H_MANHATTAN:
        return half * (abs(r - gr) + abs(c - gc) - abs(r - sr) - abs(c - sc))
    return 0.0


@njit(cache=True)
def _deferral(pot, st, i, stride, key, half, hmode, gr, gc, sr, sc, sign):
    """Key after which cell i may be closed: the largest key of an *open* 4-neighbour
    whose potential is already below pot[i] (it would still lower pot[i]); ``key`` if none."""
    pi = pot[i]
    later = key
    for k in range(4):
        if k == 0:
            m = i - 1
        elif k == 1:
            m = i + 1
        elif k == 2:
            m = i - stride
        else:
            m = i + stride
        if st[m] == 1:
            pm = pot[m]
            if pm < pi:
                km = pm + sign * _avg_potential(m, stride, half, hmode, gr, gc, sr, sc)
                if km > later:
                    later = km
    if later > key:
        later = later + 1e-9 * (1.0 + abs(later))
    return later


@njit(cache=True)
def bidirectional_search(cost, stride, s, g, quadratic, hmode, hweight, stop_rule, tolerance, defer,
                         potF, stF, hkF, hvF, potB, stB, hkB, hvB, touched, ntouched_prev, out):
    """The paper's Bidirectional A* over the quadratic potential.

    Forward search from ``s`` (potential ``Pf``, ``Pf(s) = 0``) and backward
    search from ``g`` (``Pb``, ``Pb(g) = 0``), each a label-setting A* over the
    same cell costs. Keys use the *average* potential of Ikeda et al. /
    Goldberg & Harrelson so that both searches are consistent with each other:
    ``p(v) = w * (d(v, g) - d(v, s)) / 2``; forward key ``Pf + p``, backward key
    ``Pb - p``. Each step expands the side with the smaller top key.

    Meeting: every time a cell's potential drops in one direction and it has a
    potential in the other, ``Pf(v) + Pb(v)`` is a candidate; ``mu`` is the
    smallest one and ``meet`` its cell.

    Stop rules
    ``STOP_PROOF``: stop when ``topF + topB >= mu - w * d(s, g) - tolerance * mu``
        (the reduced-cost form of bidirectional Dijkstra's rule: with
        ``tolerance = 0`` no unexpanded cell can give a smaller ``mu``, up to
        the heuristic's consistency with the quadratic update; with
        ``tolerance > 0``, ``mu`` is within ``1 / (1 - tolerance)`` of that).
    ``STOP_MEET``: stop as soon as the frontiers have met and the best sum
        ``mu`` has not improved during the last ``tolerance * d(s, g)``
        expansions (a stall window proportional to the straight-line length).
    Returns OK, NOT_FOUND or OVERFLOW; diagnostics in ``out``.
    """
    for k in range(ntouched_prev):
        j = touched[k]
        potF[j] = INF
        potB[j] = INF
        stF[j] = 0
        stB[j] = 0
    nt = 0
    capF = hkF.shape[0]
    capB = hkB.shape[0]
    sr = s // stride
    sc = s - sr * stride
    gr = g // stride
    gc = g - gr * stride
    dsg = _dist(s, stride, gr, gc, hmode)
    half = 0.5 * hweight
    potF[s] = 0.0
    stF[s] = 1
    potB[g] = 0.0
    stB[g] = 1
    touched[nt] = s
    nt += 1
    if g != s:
        touched[nt] = g
        nt += 1
    sizeF = heap_push(hkF, hvF, 0, half * dsg, s)
    sizeB = heap_push(hkB, hvB, 0, half * dsg, g)
    pushes = 2
    mu = INF
    meet = -1
    if s == g:
        mu = 0.0
        meet = s
    expF = 0
    expB = 0
    deferred = 0
    last_improve = 0
    window = tolerance * dsg
    bound_shift = 0.0
    status = OK
    while True:
        # drop stale tops so that the stop test sees real keys
        while sizeF > 0 and stF[hvF[0]] == 2:
            sizeF = heap_pop(hkF, hvF, sizeF)
        while sizeB > 0 and stB[hvB[0]] == 2:
            sizeB = heap_pop(hkB, hvB, sizeB)
        if sizeF == 0 or sizeB == 0:
            break
        topF = hkF[0]
        topB = hkB[0]
        if mu < INF:
            if stop_rule == STOP_PROOF:
                if topF + topB >= mu - bound_shift - tolerance * mu:
                    break
            elif expF + expB - last_improve > window:
                break
        forward = topF <= topB
        if forward:
            i = hvF[0]
            sizeF = heap_pop(hkF, hvF, sizeF)
            if defer:
                later = _deferral(potF, stF, i, stride, topF, half, hmode, gr, gc, sr, sc, 1.0)
                if later > topF:
                    if sizeF >= capF:
                        status = OVERFLOW
                        break
                    sizeF = heap_push(hkF, hvF, sizeF, later, i)
                    deferred += 1
                    continue
            stF[i] = 2
            expF += 1
        else:
            i = hvB[0]
            sizeB = heap_pop(hkB, hvB, sizeB)
            if defer:
                later = _deferral(potB, stB, i, stride, topB, half, hmode, gr, gc, sr, sc, -1.0)
                if later > topB:
                    if sizeB >= capB:
                        status = OVERFLOW
                        break
                    sizeB = heap_push(hkB, hvB, sizeB, later, i)
                    deferred += 1
                    continue
            stB[i] = 2
            expB += 1
        for k in range(4):
            if k == 0:
                n = i - 1
            elif k == 1:
                n = i + 1
            elif k == 2:
                n = i - stride
            else:
                n = i + stride
            hf = cost[n]
            if hf == INF:
                continue
            if forward:
                if stF[n] == 2:
                    continue
                if quadratic:
                    p = quadratic_potential(potF, n, stride, hf)
                else:
                    p = simple_potential(potF, n, stride, hf)
                if p < potF[n]:
                    if stF[n] == 0:
                        if stB[n] == 0:
                            touched[nt] = n
                            nt += 1
                        stF[n] = 1
                    potF[n] = p
                    if sizeF >= capF:
                        status = OVERFLOW
                        break
                    r = n // stride
                    c = n - r * stride
                    if hmode == H_EUCLIDEAN:
                        pf = half * (math.sqrt((r - gr) * (r - gr) + (c - gc) * (c - gc))
                                     - math.sqrt((r - sr) * (r - sr) + (c - sc) * (c - sc)))
                    elif hmode == H_MANHATTAN:
                        pf = half * (abs(r - gr) + abs(c - gc) - abs(r - sr) - abs(c - sc))
                    else:
                        pf = 0.0
                    sizeF = heap_push(hkF, hvF, sizeF, p + pf, n)
                    pushes += 1
                    q = potB[n]
                    if q < INF and p + q < mu:
                        mu = p + q
                        meet = n
                        last_improve = expF + expB
            else:
                if stB[n] == 2:
                    continue
                if quadratic:
                    p = quadratic_potential(potB, n, stride, hf)
                else:
                    p = simple_potential(potB, n, stride, hf)
                if p < potB[n]:
                    if stB[n] == 0:
                        if stF[n] == 0:
                            touched[nt] = n
                            nt += 1
                        stB[n] = 1
                    potB[n] = p
                    if sizeB >= capB:
                        status = OVERFLOW
                        break
                    r = n // stride
                    c = n - r * stride
                    if hmode == H_EUCLIDEAN:
                        pf = half * (math.sqrt((r - gr) * (r - gr) + (c - gc) * (c - gc))
                                     - math.sqrt((r - sr) * (r - sr) + (c - sc) * (c - sc)))
                    elif hmode == H_MANHATTAN:
                        pf = half * (abs(r - gr) + abs(c - gc) - abs(r - sr) - abs(c - sc))
                    else:
                        pf = 0.0
                    sizeB = heap_push(hkB, hvB, sizeB, p - pf, n)
                    pushes += 1
                    q = potF[n]
                    if q < INF and p + q < mu:
                        mu = p + q
                        meet = n
                        last_improve = expF + expB
        if status == OVERFLOW:
            break
    out[D_EXPANDED_F] = expF
    out[D_EXPANDED_B] = expB
    out[D_TOUCHED] = nt
    out[D_MEET] = meet
    out[D_MU] = mu
    out[D_PUSHES] = pushes
    out[D_DEFERRED] = deferred
    if status == OVERFLOW:
        return OVERFLOW
    if meet < 0:
        return NOT_FOUND
    return OK


# ------------------------------------------------------------ 8-connected graphs
@njit(cache=True)
def octile_astar(passable, stride, s, g, dist, state, parent, hk, hv, touched, ntouched_prev, out):
    """A* on the binary map: 8-connected, step 1 or sqrt(2), no corner cutting.

    ``passable`` is a uint8 flat padded mask. The octile heuristic is admissible
    and consistent, so the path is optimal on this graph. Parents in ``parent``.
    """
    for k in range(ntouched_prev):
        j = touched[k]
        dist[j] = INF
        state[j] = 0
        parent[j] = -1
    nt = 0
    cap = hk.shape[0]
    gr = g // stride
    gc = g - gr * stride
    s2m1 = math.sqrt(2.0) - 1.0
    dist[s] = 0.0
    state[s] = 1
    parent[s] = -1
    touched[nt] = s
    nt += 1
    r = s // stride
    c = s - r * stride
    ar = abs(r - gr)
    ac = abs(c - gc)
    size = heap_push(hk, hv, 0, max(ar, ac) + s2m1 * min(ar, ac), s)
    expanded = 0
    status = NOT_FOUND
    while size > 0:
        i = hv[0]
        size = heap_pop(hk, hv, size)
        if state[i] == 2:
            continue
        state[i] = 2
        expanded += 1
        if i == g:
            status = OK
            break
        di = dist[i]
        for k in range(8):
            if k == 0:
                n = i - 1
                w = 1.0
            elif k == 1:
                n = i + 1
                w = 1.0
            elif k == 2:
                n = i - stride
                w = 1.0
            elif k == 3:
                n = i + stride
                w = 1.0
            elif k == 4:
                n = i - stride - 1
                w = math.sqrt(2.0)
                if passable[i - 1] == 0 or passable[i - stride] == 0:
                    continue
            elif k == 5:
                n = i - stride + 1
                w = math.sqrt(2.0)
                if passable[i + 1] == 0 or passable[i - stride] == 0:
                    continue
            elif k == 6:
                n = i + stride - 1
                w = math.sqrt(2.0)
                if passable[i - 1] == 0 or passable[i + stride] == 0:
                    continue
            else:
                n = i + stride + 1
                w = math.sqrt(2.0)
                if passable[i + 1] == 0 or passable[i + stride] == 0:
                    continue
            if passable[n] == 0 or state[n] == 2:
                continue
            nd = di + w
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
                r = n // stride
                c = n - r * stride
                ar = abs(r - gr)
                ac = abs(c - gc)
                size = heap_push(hk, hv, size, nd + max(ar, ac) + s2m1 * min(ar, ac), n)
        if status == OVERFLOW:
            break
    out[D_EXPANDED_F] = expanded
    out[D_TOUCHED] = nt
    out[D_MU] = dist[g]
    return status


@njit(cache=True)
def wavefront_search(passable, penalty, stride, src, dst, resolution, dist, state, parent,
                     hk, hv, touched, ntouched_prev, out):
    """Player wavefront: 8-connected Dijkstra from ``src`` (the goal) until ``dst``.

    Entering cell n costs the step length (resolution or resolution * sqrt 2)
    plus ``penalty[n]`` (``dist_penalty * (max_radius - obstacle distance)``
    near obstacles). No corner cutting. Parents point back towards ``src``.
    """
    for k in range(ntouched_prev):
        j = touched[k]
        dist[j] = INF
        state[j] = 0
        parent[j] = -1
    nt = 0
    cap = hk.shape[0]
    dist[src] = 0.0
    state[src] = 1
    parent[src] = -1
    touched[nt] = src
    nt += 1
    size = heap_push(hk, hv, 0, 0.0, src)
    expanded = 0
    status = NOT_FOUND
    diag = resolution * math.sqrt(2.0)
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
                w = resolution
            elif k == 1:
                n = i + 1
                w = resolution
            elif k == 2:
                n = i - stride
                w = resolution
            elif k == 3:
                n = i + stride
                w = resolution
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
                size = heap_push(hk, hv, size, nd, n)
        if status == OVERFLOW:
            break
    out[D_EXPANDED_F] = expanded
    out[D_TOUCHED] = nt
    out[D_MU] = dist[dst]
    return status
