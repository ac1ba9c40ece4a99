"""ROS navfn (navfn.cpp, noetic-devel) as ``NavfnROS::makePlan`` runs it, in numba.

This is the planner the paper calls "ROS default GPP", reproduced step by step so
that its plans, truncations and failures are those ROS users get:

- cost translation (``NavFn::setCostmap``, ROS mode): a cost map value ``v < 253``
  becomes ``int(50 + 0.8 v)``; unknown (255) becomes 253 when ``allow_unknown``;
  everything else 254 (``COST_OBS``, never entered). ``setupNavFn`` then overwrites
  the outermost rows and columns of the map with 254. Before that navfn_ros clears
  the robot's cell (``clearRobotCell``: cost 0, i.e. 50 after translation).
- propagation (``propNavFnDijkstra(max(nx*ny/20, nx+ny), atStart=true)``) from the
  robot's cell (navfn_ros swaps start and goal): three priority *buffers* of
  ``PRIORITYBUFSIZE`` cells (current, next, overflow; a push into a full buffer is
  dropped), a threshold ``curT`` that starts at 254 and rises by ``priInc = 100``
  whenever the current buffer empties, the quadratic update in float32 with
  navfn's own polynomial (no clamp), and a stop as soon as the goal cell has a
  potential.
- path (``calcPath``) from the goal cell down to the robot: 0.5-cell steps along
  the bilinearly interpolated normalised gradient (``gradCell``), a step to the
  lowest 8-neighbour (potential compared after truncation to ``int``, as navfn
  does) when one of the 9 cells around has no potential or the path oscillates,
  and success when the cell nearest the point has a potential below 50.
- navfn_ros calls ``calcPath(nx * 4)`` and keeps what it got even when the step
  limit ran out, so long plans start metres away from the robot. Here that limit is
  ``navfn_step_limit`` (on by default, as ROS ships it); off, the limit is
  ``nx * ny / 2`` (``calcNavFnDijkstra``'s own). The plan is the descent reversed,
  each point converted to metres as navfn_ros does (``origin + m * resolution``,
  no half-cell offset), with the goal pose appended.

Arrays use costmap_2d's layout (index ``my * nx + mx``, ``my = 0`` at the lowest y),
which is the project's ``Costmap.cost.ravel()``. Per-call resets touch only the
cells the previous call changed (navfn clears whole arrays; the result is the
same). The first ``calcPath(nx*ny/2)`` inside ``calcNavFnDijkstra`` is skipped: its
result is ignored by navfn_ros and the gradients it caches are recomputed to the
same values.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

COST_UNKNOWN_ROS = 255
COST_OBS = 254
COST_OBS_ROS = 253
COST_NEUTRAL = 50
COST_FACTOR = 0.8
POT_HIGH = np.float32(1.0e10)
PRIORITYBUFSIZE = 10000
PRI_INC = 2 * COST_NEUTRAL
INVSQRT2 = 0.707106781

# calcPath outcomes
REACHED = 0
STEP_LIMIT = 1
OUT_OF_BOUNDS = 2
HIGH_POTENTIAL = 3
ZERO_GRADIENT = 4
DESCENT_STATUS = {REACHED: "reached", STEP_LIMIT: "step_limit", OUT_OF_BOUNDS: "out_of_bounds",
                  HIGH_POTENTIAL: "high_potential", ZERO_GRADIENT: "zero_gradient"}

# propagation diagnostics written to ``out`` (int64[8])
P_CYCLES, P_UPDATES, P_MAXBUF, P_TOUCHED, P_DROPPED, P_FINISHED = range(6)


def edge_table() -> np.ndarray:
    """navfn's push threshold ``INVSQRT2 * (float)cost`` for every cost value: the product in
    double, stored as float32 (``float le = INVSQRT2 * (float)costarr[n-1]``)."""
    return np.array([np.float32(INVSQRT2 * float(c)) for c in range(256)], np.float32)


def navfn_costs(cost: np.ndarray, allow_unknown: bool = True) -> np.ndarray:
    """``NavFn::setCostmap`` (ROS mode) plus ``setupNavFn``'s border: uint8, flat, costmap_2d layout."""
    c = np.asarray(cost)
    out = np.full(c.shape, COST_OBS, np.uint8)
    free = c < COST_OBS_ROS
    v = np.trunc(COST_NEUTRAL + COST_FACTOR * c[free].astype(np.float64)).astype(np.int64)
    out[free] = np.minimum(v, COST_OBS - 1).astype(np.uint8)
    if allow_unknown:
        out[c == COST_UNKNOWN_ROS] = COST_OBS - 1
    out[0, :] = COST_OBS
    out[-1, :] = COST_OBS
    out[:, 0] = COST_OBS
    out[:, -1] = COST_OBS
    return out.ravel()


@njit(cache=True)
def propagate(costarr, nx, ny, src, dst, potarr, pending, pb1, pb2, pb3, touched, ntouched_prev, out, etab):
    """``setupNavFn`` + ``propNavFnDijkstra(max(nx*ny/20, nx+ny), True)`` from ``src`` until ``dst``
    has a potential. ``potarr`` (float32) must hold POT_HIGH except at ``touched[:ntouched_prev]``
    (reset first) and ``pending`` (bool) be all false; both hold again for the next call.
    A push into a full buffer is dropped (and counted), as navfn's push macros do. ``etab[c]`` is
    navfn's ``INVSQRT2 * c`` as float32 (:func:`edge_table`). Returns True when ``dst`` got a
    potential."""
    for k in range(ntouched_prev):
        potarr[touched[k]] = POT_HIGH
    ns = nx * ny
    nt = 0
    dropped = 0
    cycles = max(ns // 20, nx + ny)
    cap = pb1.shape[0]
    curT = np.float32(COST_OBS)
    curP = pb1
    nextP = pb2
    overP = pb3
    curPe = 0
    nextPe = 0
    overPe = 0
    # initCost(src, 0): push_cur of the 4 neighbours
    potarr[src] = np.float32(0.0)
    touched[nt] = src
    nt += 1
    for n in (src + 1, src - 1, src - nx, src + nx):
        if n >= 0 and n < ns and not pending[n] and costarr[n] < COST_OBS:
            if curPe < cap:
                curP[curPe] = n
                curPe += 1
                pending[n] = True
            else:
                dropped += 1
    nwv = 0
    nc = 0
    cycle = 0
    one = np.uintp(1)
    unx = np.uintp(nx)
    while cycle < cycles:
        if curPe == 0 and nextPe == 0:
            break
        nc += curPe
        if curPe > nwv:
            nwv = curPe
        for k in range(curPe):
            pending[curP[k]] = False
        for k in range(curPe):
            # updateCell(n); unsigned indices (no negative-index wraparound checks): the border
            # is blocked, so n +- 1 and n +- nx exist
            n = np.uintp(curP[k])
            c = costarr[n]
            if c >= COST_OBS:
                continue
            l = potarr[n - one]
            r = potarr[n + one]
            u = potarr[n - unx]
            d = potarr[n + unx]
            tc = l if l < r else r
            ta = u if u < d else d
            hf = np.float32(c)
            dc = tc - ta
            if dc < 0:
                dc = -dc
                ta = tc
            if dc >= hf:
                pot = ta + hf
            else:
                dd = dc / hf
                v = np.float32(-0.2301 * dd * dd + 0.5307 * dd + 0.7040)
                pot = ta + hf * v
            old = potarr[n]
            if not pot < old:
                continue
            if old == POT_HIGH:
                touched[nt] = n
                nt += 1
            potarr[n] = pot
            over = not pot < curT          # below curT: next buffer, else overflow buffer
            for j in range(4):
                if j == 0:
                    m = n - one
                    pm = l
                elif j == 1:
                    m = n + one
                    pm = r
                elif j == 2:
                    m = n - unx
                    pm = u
                else:
                    m = n + unx
                    pm = d
                cm = costarr[m]
                if pm > pot + etab[cm] and not pending[m] and cm < COST_OBS:
                    if over:
                        if overPe < cap:
                            overP[overPe] = m
                            overPe += 1
                            pending[m] = True
                        else:
                            dropped += 1
                    elif nextPe < cap:
                        nextP[nextPe] = m
                        nextPe += 1
                        pending[m] = True
                    else:
                        dropped += 1
        # swap buffers; an empty current buffer takes the overflow and raises the threshold
        curPe = nextPe
        nextPe = 0
        tmp = curP
        curP = nextP
        nextP = tmp
        if curPe == 0:
            curT += np.float32(PRI_INC)
            curPe = overPe
            overPe = 0
            tmp = curP
            curP = overP
            overP = tmp
        cycle += 1
        if potarr[dst] < POT_HIGH:
            break
    # the cells still queued are the only pending ones: clear them for the next call
    for k in range(curPe):
        pending[curP[k]] = False
    for k in range(overPe):
        pending[overP[k]] = False
    out[:] = 0
    out[P_CYCLES] = cycle
    out[P_UPDATES] = nc
    out[P_MAXBUF] = nwv
    out[P_TOUCHED] = nt
    out[P_DROPPED] = dropped
    out[P_FINISHED] = 1 if cycle < cycles else 0
    return potarr[dst] < POT_HIGH


@njit(cache=True)
def _grad_cell(potarr, gradx, grady, n, nx, ns, gtouched, ng):
    """``NavFn::gradCell``: cache the normalised gradient of cell n; returns the new ``ng``."""
    if gradx[n] + grady[n] > 0.0:
        return ng
    if n < nx or n > ns - nx:
        return ng
    cv = potarr[n]
    dx = np.float32(0.0)
    dy = np.float32(0.0)
    if cv >= POT_HIGH:
        if potarr[n - 1] < POT_HIGH:
            dx = np.float32(-COST_OBS)
        elif potarr[n + 1] < POT_HIGH:
            dx = np.float32(COST_OBS)
        if potarr[n - nx] < POT_HIGH:
            dy = np.float32(-COST_OBS)
        elif potarr[n + nx] < POT_HIGH:
            dy = np.float32(COST_OBS)
    else:
        if potarr[n - 1] < POT_HIGH:
            dx += potarr[n - 1] - cv
        if potarr[n + 1] < POT_HIGH:
            dx += cv - potarr[n + 1]
        if potarr[n - nx] < POT_HIGH:
            dy += potarr[n - nx] - cv
        if potarr[n + nx] < POT_HIGH:
            dy += cv - potarr[n + nx]
    norm = np.float32(math.hypot(dx, dy))
    if norm > 0:
        norm = np.float32(1.0 / norm)
        gradx[n] = norm * dx
        grady[n] = norm * dy
        if ng < gtouched.shape[0]:
            gtouched[ng] = n
            ng += 1
    return ng


@njit(cache=True)
def _cround(x):
    """C ``round``: halves away from zero."""
    if x >= 0.0:
        return math.floor(x + 0.5)
    return -math.floor(-x + 0.5)


@njit(cache=True)
def calc_path(potarr, gradx, grady, nx, ny, start, end, nsteps, pathx, pathy, gtouched, ngt_prev, out):
    """``NavFn::calcPath(nsteps)`` from cell ``start`` down to the propagation source ``end``.

    ``gradx`` / ``grady`` must be zero except at ``gtouched[:ngt_prev]`` (reset first). Writes the
    points (cell units, ``mx + dx``) to ``pathx`` / ``pathy`` and returns ``npath`` (the points
    navfn keeps, whatever the outcome); ``out[0]`` the outcome (REACHED, STEP_LIMIT, ...),
    ``out[1]`` the gradient cells touched."""
    for k in range(ngt_prev):
        j = gtouched[k]
        gradx[j] = 0.0
        grady[j] = 0.0
    ng = 0
    ns = nx * ny
    stc = start
    dx = np.float32(0.0)
    dy = np.float32(0.0)
    npath = 0
    step = np.float32(0.5)
    status = STEP_LIMIT
    for _ in range(nsteps):
        near = stc + int(_cround(dx)) + int(nx * _cround(dy))
        if near > ns - 1:
            near = ns - 1
        if near < 0:
            near = 0
        if potarr[near] < COST_NEUTRAL:
            pathx[npath] = np.float32(end % nx)
            pathy[npath] = np.float32(end // nx)
            npath += 1
            status = REACHED
            break
        if stc < nx or stc > ns - nx:
            status = OUT_OF_BOUNDS
            break
        pathx[npath] = np.float32(stc % nx) + dx
        pathy[npath] = np.float32(stc // nx) + dy
        npath += 1
        osc = npath > 2 and pathx[npath - 1] == pathx[npath - 3] and pathy[npath - 1] == pathy[npath - 3]
        stcnx = stc + nx
        stcpx = stc - nx
        if (potarr[stc] >= POT_HIGH or potarr[stc + 1] >= POT_HIGH or potarr[stc - 1] >= POT_HIGH
                or potarr[stcnx] >= POT_HIGH or potarr[stcnx + 1] >= POT_HIGH or potarr[stcnx - 1] >= POT_HIGH
                or potarr[stcpx] >= POT_HIGH or potarr[stcpx + 1] >= POT_HIGH or potarr[stcpx - 1] >= POT_HIGH
                or osc):
            # grid step to the lowest 8-neighbour; navfn keeps the minimum in an int
            minc = stc
            pc = potarr[stc]
            minp = np.float32(-2147483648.0) if pc >= 2147483648.0 else np.float32(int(pc))
            for st in (stcpx - 1, stcpx, stcpx + 1, stc - 1, stc + 1, stcnx - 1, stcnx, stcnx + 1):
                if potarr[st] < minp:
                    minp = np.float32(int(potarr[st]))
                    minc = st
            stc = minc
            dx = np.float32(0.0)
            dy = np.float32(0.0)
            if potarr[stc] >= POT_HIGH:
                status = HIGH_POTENTIAL
                break
        else:
            ng = _grad_cell(potarr, gradx, grady, stc, nx, ns, gtouched, ng)
            ng = _grad_cell(potarr, gradx, grady, stc + 1, nx, ns, gtouched, ng)
            ng = _grad_cell(potarr, gradx, grady, stcnx, nx, ns, gtouched, ng)
            ng = _grad_cell(potarr, gradx, grady, stcnx + 1, nx, ns, gtouched, ng)
            x1 = np.float32((1.0 - dx) * gradx[stc] + dx * gradx[stc + 1])
            x2 = np.float32((1.0 - dx) * gradx[stcnx] + dx * gradx[stcnx + 1])
            x = np.float32((1.0 - dy) * x1 + dy * x2)
            y1 = np.float32((1.0 - dx) * grady[stc] + dx * grady[stc + 1])
            y2 = np.float32((1.0 - dx) * grady[stcnx] + dx * grady[stcnx + 1])
            y = np.float32((1.0 - dy) * y1 + dy * y2)
            if x == 0.0 and y == 0.0:
                status = ZERO_GRADIENT
                break
            ss = np.float32(step / np.float32(math.hypot(x, y)))
            dx += x * ss
            dy += y * ss
            if dx > 1.0:
                stc += 1
                dx -= np.float32(1.0)
            if dx < -1.0:
                stc -= 1
                dx += np.float32(1.0)
            if dy > 1.0:
                stc += nx
                dy -= np.float32(1.0)
            if dy < -1.0:
                stc -= nx
                dy += np.float32(1.0)
    out[0] = status
    out[1] = ng
    return npath


class NavfnState:
    """navfn's arrays for one map size, reused across calls (lazy resets; see the module docstring)."""

    def __init__(self, nx: int, ny: int):
        self.nx, self.ny = int(nx), int(ny)
        ns = self.nx * self.ny
        self.potarr = np.full(ns, POT_HIGH, np.float32)
        self.pending = np.zeros(ns, np.bool_)
        self.gradx = np.zeros(ns, np.float32)
        self.grady = np.zeros(ns, np.float32)
        self.pb = [np.empty(PRIORITYBUFSIZE, np.int32) for _ in range(3)]
        self.touched = np.empty(ns, np.int32)
        self.ntouched = 0
        self.gtouched = np.empty(0, np.int32)
        self.ngt = 0
        self.pathx = np.empty(0, np.float32)
        self.pathy = np.empty(0, np.float32)
        self.pout = np.zeros(8, np.int64)
        self.etab = edge_table()
        self.cout = np.zeros(2, np.int64)

    def ensure_path(self, nsteps: int) -> None:
        if self.pathx.shape[0] < nsteps:
            self.pathx = np.empty(nsteps, np.float32)
            self.pathy = np.empty(nsteps, np.float32)
            g = np.empty(4 * nsteps + 8, np.int32)
            g[:self.ngt] = self.gtouched[:self.ngt]
            self.gtouched = g

    def make_plan(self, costarr: np.ndarray, start_cell: int, goal_cell: int, nsteps: int):
        """Propagate from ``start_cell`` (robot) and descend from ``goal_cell``; returns
        (found, path [M, 2] in cell units from the robot towards the goal, diagnostics)."""
        found = propagate(costarr, self.nx, self.ny, start_cell, goal_cell, self.potarr, self.pending,
                          self.pb[0], self.pb[1], self.pb[2], self.touched, self.ntouched, self.pout, self.etab)
        self.ntouched = int(self.pout[P_TOUCHED])
        diag = {"cycles": int(self.pout[P_CYCLES]), "updates": int(self.pout[P_UPDATES]),
                "max_buffer": int(self.pout[P_MAXBUF]), "touched": self.ntouched,
                "dropped_pushes": int(self.pout[P_DROPPED])}
        if not found:
            return False, np.zeros((0, 2)), diag
        self.ensure_path(nsteps)
        npath = calc_path(self.potarr, self.gradx, self.grady, self.nx, self.ny, goal_cell, start_cell, nsteps,
                          self.pathx, self.pathy, self.gtouched, self.ngt, self.cout)
        self.ngt = int(self.cout[1])
        diag["descent_steps"] = int(npath)
        diag["descent_status"] = DESCENT_STATUS[int(self.cout[0])]
        xy = np.empty((npath, 2))
        xy[:, 0] = self.pathx[:npath][::-1]
        xy[:, 1] = self.pathy[:npath][::-1]
        return True, xy, diag
