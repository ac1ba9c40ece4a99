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
from ..kernels import njit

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
# (P_CYCLES counts as ROS's loop variable: the cycle that reached dst is not counted; P_STOPPED: the
# loop stopped at dst, which is what ROS's propagation returns)
P_CYCLES, P_UPDATES, P_MAXBUF, P_TOUCHED, P_DROPPED, P_STOPPED = range(6)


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


def cost_tables(hf: np.ndarray, edge: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The two per-value tables :func:`propagate` reads: ``hf[v]`` the float32 cost the quadratic
    update uses, ``edge[v]`` the float32 push threshold ``INVSQRT2 * cost`` (the product in double,
    stored as float32, as ``float le = INVSQRT2 * (float)cost`` does)."""
    return (np.asarray(hf, np.float32),
            np.array([np.float32(INVSQRT2 * float(c)) for c in np.asarray(edge, np.float64)], np.float32))


def navfn_tables() -> tuple[np.ndarray, np.ndarray]:
    """navfn's tables: its translated cost is the update's cost and the threshold's."""
    c = np.arange(256, dtype=np.float64)
    return cost_tables(c, c)


@njit(cache=True)
def update_value(l, r, u, d, hf, quadratic):
    """One cell's new potential from its four neighbours and its cost ``hf`` (float32), as the ROS
    calculators compute it: navfn's / global_planner's QuadraticCalculator (float32, the polynomial
    in double, no clamp) or global_planner's PotentialCalculator (lowest neighbour + cost)."""
    tc = l if l < r else r
    ta = u if u < d else d
    if not quadratic:
        return (tc if tc < ta else ta) + hf
    dc = tc - ta
    if dc < 0:
        dc = -dc
        ta = tc
    if dc >= hf:
        return ta + hf
    dd = dc / hf
    v = np.float32(-0.2301 * dd * dd + 0.5307 * dd + 0.7040)
    return ta + hf * v


@njit(cache=True)
def propagate(costarr, nx, ny, obs, hft, etab, seeds, seed_pot, first, dst, cycles, threshold, quadratic,
              potarr, pending, pb1, pb2, pb3, touched, ntouched_prev, out):
    """navfn's ``propNavFnDijkstra`` (global_planner's ``DijkstraExpansion::calculatePotentials``
    is the same loop) until ``dst`` has a potential or ``cycles`` cycles ran.

    ``costarr`` (uint8, flat) holds one code per cell: a code ``>= obs`` is never entered (nor
    pushed); ``hft[code]`` is the cost the update uses and ``etab[code]`` the push threshold
    (:func:`cost_tables`). The source: ``seeds`` get ``seed_pot`` (out-of-map ones skipped), then
    the ``first`` cells are pushed into the current buffer. Three buffers of ``pb1.shape[0]``
    cells (a push into a full one is dropped and counted); ``threshold`` (curT) rises by
    ``PRI_INC`` whenever the current buffer empties. ``potarr`` (float32) must hold POT_HIGH except
    at ``touched[:ntouched_prev]`` (reset first) and ``pending`` be all false; both hold again
    after the call. Returns True when ``dst`` has a potential (``out[P_STOPPED]``: the loop stopped
    there, ROS's own return value)."""
    for k in range(ntouched_prev):
        potarr[touched[k]] = POT_HIGH
    ns = nx * ny
    nt = 0
    dropped = 0
    cap = pb1.shape[0]
    curT = np.float32(threshold)
    curP = pb1
    nextP = pb2
    overP = pb3
    curPe = 0
    nextPe = 0
    overPe = 0
    for k in range(seeds.shape[0]):
        n = seeds[k]
        if n >= 0 and n < ns:
            if potarr[n] == POT_HIGH:
                touched[nt] = n
                nt += 1
            potarr[n] = seed_pot[k]
    for k in range(first.shape[0]):
        n = first[k]
        if n >= 0 and n < ns and not pending[n] and costarr[n] < obs:
            if curPe < cap:
                curP[curPe] = n
                curPe += 1
                pending[n] = True
            else:
                dropped += 1
    nwv = 0
    nc = 0
    cycle = 0
    stopped = False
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
            if c >= obs:
                continue
            l = potarr[n - one]
            r = potarr[n + one]
            u = potarr[n - unx]
            d = potarr[n + unx]
            pot = update_value(l, r, u, d, hft[c], quadratic)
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
                if pm > pot + etab[cm] and not pending[m] and cm < obs:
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
        if potarr[dst] < POT_HIGH:
            stopped = True
            break
        cycle += 1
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
    out[P_STOPPED] = 1 if stopped else 0
    return potarr[dst] < POT_HIGH


@njit(cache=True)
def grad_cell(potarr, gradx, grady, n, nx, ns, obs, gtouched, ng):
    """``gradCell`` (navfn; global_planner's GradientPath has the same, ``obs`` its lethal cost):
    cache the normalised gradient of cell n; a cell first given a gradient is listed in
    ``gtouched`` (for the next call's reset). Returns the new ``ng``."""
    if gradx[n] + grady[n] > 0.0:
        return ng
    if n < nx or n >= ns - nx:        # ROS: n > ns - nx (it reads one row past the map at ns - nx)
        return ng
    cv = potarr[n]
    dx = np.float32(0.0)
    dy = np.float32(0.0)
    if cv >= POT_HIGH:
        if potarr[n - 1] < POT_HIGH:
            dx = np.float32(-obs)
        elif potarr[n + 1] < POT_HIGH:
            dx = np.float32(obs)
        if potarr[n - nx] < POT_HIGH:
            dy = np.float32(-obs)
        elif potarr[n + nx] < POT_HIGH:
            dy = np.float32(obs)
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
        if gradx[n] == 0.0 and grady[n] == 0.0 and ng < gtouched.shape[0]:
            gtouched[ng] = n
            ng += 1
        gradx[n] = norm * dx
        grady[n] = norm * dy
    return ng


@njit(cache=True)
def _cround(x):
    """C ``round``: halves away from zero."""
    if x >= 0.0:
        return math.floor(x + 0.5)
    return -math.floor(-x + 0.5)


@njit(cache=True)
def near_unknown(potarr, stc, nx):
    """One of the 9 cells around ``stc`` has no potential (the descent then takes a grid step)."""
    a = stc - nx
    b = stc + nx
    return (potarr[stc] >= POT_HIGH or potarr[stc + 1] >= POT_HIGH or potarr[stc - 1] >= POT_HIGH
            or potarr[b] >= POT_HIGH or potarr[b + 1] >= POT_HIGH or potarr[b - 1] >= POT_HIGH
            or potarr[a] >= POT_HIGH or potarr[a + 1] >= POT_HIGH or potarr[a - 1] >= POT_HIGH)


@njit(cache=True)
def grid_step(potarr, stc, nx):
    """The descent's grid step: the lowest of the 8 neighbours of ``stc`` (``stc`` itself when none
    is lower). ROS keeps the minimum in an ``int`` (potentials truncated; POT_HIGH becomes INT_MIN
    on x86, so nothing is lower)."""
    minc = stc
    pc = potarr[stc]
    minp = np.float32(-2147483648.0) if pc >= 2147483648.0 else np.float32(int(pc))
    a = stc - nx
    b = stc + nx
    for st in (a - 1, a, a + 1, stc - 1, stc + 1, b - 1, b, b + 1):
        if potarr[st] < minp:
            minp = np.float32(int(potarr[st]))
            minc = st
    return minc


@njit(cache=True)
def gradient_step(potarr, gradx, grady, stc, dx, dy, nx, ns, obs, step, gtouched, ng):
    """One step of ``step`` cells along the bilinearly interpolated normalised gradient from
    (``stc``, ``dx``, ``dy``), carried into the neighbouring cell when an offset passes 1.
    Returns (stc, dx, dy, zero_gradient, ng)."""
    b = stc + nx
    ng = grad_cell(potarr, gradx, grady, stc, nx, ns, obs, gtouched, ng)
    ng = grad_cell(potarr, gradx, grady, stc + 1, nx, ns, obs, gtouched, ng)
    ng = grad_cell(potarr, gradx, grady, b, nx, ns, obs, gtouched, ng)
    ng = grad_cell(potarr, gradx, grady, b + 1, nx, ns, obs, gtouched, ng)
    x1 = np.float32((1.0 - dx) * gradx[stc] + dx * gradx[stc + 1])
    x2 = np.float32((1.0 - dx) * gradx[b] + dx * gradx[b + 1])
    x = np.float32((1.0 - dy) * x1 + dy * x2)
    y1 = np.float32((1.0 - dx) * grady[stc] + dx * grady[stc + 1])
    y2 = np.float32((1.0 - dx) * grady[b] + dx * grady[b + 1])
    y = np.float32((1.0 - dy) * y1 + dy * y2)
    if x == 0.0 and y == 0.0:
        return stc, dx, dy, True, ng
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
    return stc, dx, dy, False, ng


@njit(cache=True)
def reset_gradients(gradx, grady, gtouched, ngt):
    """Zero the gradients a previous descent cached (``gtouched[:ngt]``): ROS clears the whole arrays."""
    for k in range(ngt):
        j = gtouched[k]
        gradx[j] = 0.0
        grady[j] = 0.0


@njit(cache=True)
def calc_path(potarr, gradx, grady, nx, ny, start, end, nsteps, pathx, pathy, gtouched, ngt_prev, out):
    """``NavFn::calcPath(nsteps)`` from cell ``start`` down to the propagation source ``end``.

    ``gradx`` / ``grady`` must be zero except at ``gtouched[:ngt_prev]`` (reset first). Writes the
    points (cell units, ``mx + dx``) to ``pathx`` / ``pathy`` and returns ``npath`` (the points
    navfn keeps, whatever the outcome); ``out[0]`` the outcome (REACHED, STEP_LIMIT, ...),
    ``out[1]`` the gradient cells touched."""
    reset_gradients(gradx, grady, gtouched, ngt_prev)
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
        if osc or near_unknown(potarr, stc, nx):
            stc = grid_step(potarr, stc, nx)
            dx = np.float32(0.0)
            dy = np.float32(0.0)
            if potarr[stc] >= POT_HIGH:
                status = HIGH_POTENTIAL
                break
        else:
            stc, dx, dy, zero, ng = gradient_step(potarr, gradx, grady, stc, dx, dy, nx, ns, np.float32(COST_OBS), step,
                                                  gtouched, ng)
            if zero:
                status = ZERO_GRADIENT
                break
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
        self.hft, self.etab = navfn_tables()
        self.seed_pot = np.zeros(1, np.float32)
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
        nx, ns = self.nx, self.nx * self.ny
        # initCost(start, 0): the start's potential, its 4 neighbours into the current buffer
        first = np.array([start_cell + 1, start_cell - 1, start_cell - nx, start_cell + nx], np.int64)
        found = propagate(costarr, nx, self.ny, COST_OBS, self.hft, self.etab, np.array([start_cell], np.int64),
                          self.seed_pot, first, goal_cell, max(ns // 20, nx + self.ny), float(COST_OBS), True,
                          self.potarr, self.pending, self.pb[0], self.pb[1], self.pb[2], self.touched,
                          self.ntouched, self.pout)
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
