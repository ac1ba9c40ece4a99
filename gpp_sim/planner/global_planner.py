"""ROS global_planner (noetic-devel) as ``GlobalPlanner::makePlan`` runs it with its defaults, in numba.

Defaults: ``use_dijkstra`` (DijkstraExpansion), ``use_quadratic`` (QuadraticCalculator),
``use_grid_path: false`` (GradientPath), ``old_navfn_behavior: false``, ``outline_map``,
``allow_unknown``, ``lethal_cost`` 253, ``neutral_cost`` 50, ``cost_factor`` 3.

- poses to cells: ``worldToMap`` with ``convert_offset_ = 0.5`` (``mx = (x - origin) / res - 0.5``,
  a double); the propagation and the descent take the integer cell of that (C's truncation), the
  costmap checks the plain cell ``(int)((x - origin) / res)``. The robot's cell is cleared
  (``clearRobotCell``: cost 0), then ``outlineMap`` writes 254 into the outermost rows and columns.
- cost (``DijkstraExpansion::getCost``): a value ``v < lethal - 1`` (note: 252 is already lethal)
  or unknown (255, with ``allow_unknown``) costs ``float(v) * factor + neutral``, capped at
  ``lethal - 1``; anything else costs ``lethal`` and is never entered or queued. The calculator
  receives the cost as ``unsigned char`` (truncated); the push threshold ``INVSQRT2 * cost`` uses
  the float.
- propagation (``calculatePotentials(..., cycles = nx * ny * 2)``) from the robot: precise start
  (``old_navfn_behavior`` false sets ``setPreciseStart(true)``): the four cells around the start
  point get ``2 * neutral * {dx dy, (1-dx) dy, dx (1-dy), (1-dx)(1-dy)}`` (offsets rounded to
  0.01, in float) and the eight cells around those four are queued; then navfn's priority
  buffers (:func:`.navfn.propagate`: three buffers of 10,000 cells, a push into a full buffer
  dropped, threshold from ``lethal`` rising by 100: ``priorityIncrement_`` is set in the
  constructor from the default neutral cost 50 and never updated, because ``setNeutralCost`` is
  called through the ``Expander`` pointer), stopping after the cycle in which the goal cell got a
  potential. ``clearEndpoint`` then gives the unreached cells of the 5 x 5 block around the goal a
  potential from ``cost + neutral`` (as ``unsigned char``: it wraps past 255).
- path (``GradientPath::getPath``) from the goal point: 0.5-cell steps along the interpolated
  normalised gradient (navfn's ``gradCell`` with ``lethal`` as the obstacle slope), grid steps to
  the lowest 8-neighbour near cells without potential or on oscillation, success when the point
  is within half a cell of the start point (in both axes; the start point ends the path), at
  most ``4 * nx * ny`` steps; ``use_grid_path`` takes ``GridPath`` (lowest 8-neighbour walk
  between cell centres) instead.
- plan: the path reversed, each point ``origin + (m + 0.5) * res``, then the goal pose appended.
  The yaws come from the project's orientation filter (``orientation_mode``; global_planner's
  default, mode 1, is ``forward``).

Arrays use costmap_2d's layout (index ``my * nx + mx``). Per-call resets touch only the cells
the previous call changed (ROS refills whole arrays; the result is the same). Cells on the map's
outermost two rows and columns as start or goal make ROS read and write outside its arrays; here
those reads and writes are skipped.
"""

from __future__ import annotations

import math

import numpy as np
from ..kernels import njit

from . import navfn as nv

LETHAL_OBSTACLE = 254
FREE_SPACE = 0
COST_UNKNOWN = 255
PRIORITY_INCREMENT = 100         # 2 * the constructor's neutral cost (see the module docstring)
PATH_STEP = 0.5
CONVERT_OFFSET = 0.5

BUFFER_FULL = 5
DESCENT_STATUS = dict(nv.DESCENT_STATUS)
DESCENT_STATUS[BUFFER_FULL] = "buffer_full"


def gp_cost(v: int, neutral: int, factor: float, lethal: int, allow_unknown: bool) -> np.float32:
    """``DijkstraExpansion::getCost`` of one cost map value, in float32 as ROS computes it."""
    if v < lethal - 1 or (allow_unknown and v == COST_UNKNOWN):
        c = np.float32(np.float32(v) * np.float32(factor) + np.float32(neutral))
        return np.float32(lethal - 1) if c >= lethal else c
    return np.float32(lethal)


def cost_codes(neutral: int, factor: float, lethal: int, allow_unknown: bool):
    """(code per cost map value, update cost per code, edge cost per code, the blocked code).

    :func:`.navfn.propagate` blocks codes ``>= obs`` by one compare; the codes keep a value's
    own number where it is passable, and put every blocked value on ``obs = 255`` (or, for
    ``allow_unknown``, unknown on a free code when 255 itself is passable)."""
    costs = [gp_cost(v, neutral, factor, lethal, allow_unknown) for v in range(256)]
    passable = [float(c) < lethal for c in costs]
    obs = 255
    code = np.full(256, obs, np.uint8)
    hf = np.zeros(256, np.float64)
    edge = np.full(256, float(np.float32(lethal)), np.float64)
    for v in range(255):
        if passable[v]:
            code[v] = v
    if passable[COST_UNKNOWN]:
        spare = next(v for v in range(255) if not passable[v])   # 252 at least is blocked (v >= lethal - 1)
        code[COST_UNKNOWN] = spare
    for v in range(256):
        if passable[v]:
            k = code[v]
            hf[k] = float(int(costs[v]) & 255)      # the calculator's unsigned char
            edge[k] = float(costs[v])
    return code, hf, edge, obs


def outlined(cost: np.ndarray) -> np.ndarray:
    """The cost map values (uint8, flat, costmap_2d layout) with ``outlineMap``'s 254 border."""
    c = np.array(cost, dtype=np.uint8, copy=True)
    c[0, :] = LETHAL_OBSTACLE
    c[-1, :] = LETHAL_OBSTACLE
    c[:, 0] = LETHAL_OBSTACLE
    c[:, -1] = LETHAL_OBSTACLE
    return c.ravel()


def precise_start(start_x: float, start_y: float, nx: int, neutral: int):
    """DijkstraExpansion's precise start: (seed cells, their potentials, the cells queued first)."""
    k = int(start_x) + nx * int(start_y)
    dx = start_x - int(start_x)
    dy = start_y - int(start_y)
    dx = float(np.float32(np.float32(math.floor(np.float32(dx * 100 + 0.5))) / np.float32(100)))
    dy = float(np.float32(np.float32(math.floor(np.float32(dy * 100 + 0.5))) / np.float32(100)))
    n2 = neutral * 2
    seeds = np.array([k, k + 1, k + nx, k + nx + 1], np.int64)
    pots = np.array([n2 * dx * dy, n2 * (1 - dx) * dy, n2 * dx * (1 - dy), n2 * (1 - dx) * (1 - dy)], np.float32)
    first = np.array([k + 2, k - 1, k + nx - 1, k + nx + 2, k - nx, k - nx + 1, k + nx * 2, k + nx * 2 + 1],
                     np.int64)
    return seeds, pots, first


@njit(cache=True)
def clear_endpoint(raw, potarr, nx, ny, gx, gy, neutral, quadratic, touched, nt):
    """``Expander::clearEndpoint(costs, potential, gx, gy, 2)``: cells of the 5 x 5 block around the
    goal cell without a potential get one from ``raw + neutral`` (as unsigned char). Returns the new
    count of touched cells."""
    ns = nx * ny
    g = gx + nx * gy
    for i in range(-2, 3):
        for j in range(-2, 3):
            n = g + i + nx * j
            if n - nx < 0 or n + nx >= ns:
                continue
            if potarr[n] < nv.POT_HIGH:
                continue
            hf = np.float32((int(raw[n]) + neutral) & 255)
            potarr[n] = nv.update_value(potarr[n - 1], potarr[n + 1], potarr[n - nx], potarr[n + nx], hf,
                                        quadratic)
            touched[nt] = n
            nt += 1
    return nt


@njit(cache=True)
def _c_divmod(a, b):
    """C's ``/`` and ``%`` (truncation towards zero)."""
    q = a // b if a >= 0 else -((-a) // b)
    return q, a - q * b


@njit(cache=True)
def gradient_path(potarr, gradx, grady, nx, ny, start_x, start_y, goal_x, goal_y, lethal,
                  pathx, pathy, gtouched, ngt_prev, out):
    """``GradientPath::getPath`` from the goal point (cell units, after the 0.5 offset) down to the
    start point. ``gradx`` / ``grady`` must be zero except at ``gtouched[:ngt_prev]`` (reset
    first). Writes the points to ``pathx`` / ``pathy`` (float32, goal first) and returns their
    count; ``out[0]`` the outcome (REACHED or why it failed; BUFFER_FULL: call again with larger
    ``pathx`` / ``pathy``), ``out[1]`` the gradient cells touched."""
    nv.reset_gradients(gradx, grady, gtouched, ngt_prev)
    ng = 0
    ns = nx * ny
    stc = int(goal_x) + int(goal_y) * nx
    dx = np.float32(goal_x - int(goal_x))
    dy = np.float32(goal_y - int(goal_y))
    cap = pathx.shape[0]
    npath = 0
    step = np.float32(PATH_STEP)
    status = nv.STEP_LIMIT
    c = 0
    while c < ns * 4:
        c += 1
        q, r = _c_divmod(stc, nx)
        px = np.float32(np.float32(r) + dx)
        py = np.float32(np.float32(q) + dy)
        if abs(float(px) - start_x) < 0.5 and abs(float(py) - start_y) < 0.5:
            if npath >= cap:
                status = BUFFER_FULL
                break
            pathx[npath] = np.float32(start_x)
            pathy[npath] = np.float32(start_y)
            npath += 1
            status = nv.REACHED
            break
        if stc < nx or stc >= ns - nx:      # ROS: stc > ns - nx (reads past the map at ns - nx)
            status = nv.OUT_OF_BOUNDS
            break
        if npath >= cap:
            status = BUFFER_FULL
            break
        pathx[npath] = px
        pathy[npath] = py
        npath += 1
        osc = npath > 2 and pathx[npath - 1] == pathx[npath - 3] and pathy[npath - 1] == pathy[npath - 3]
        if osc or nv.near_unknown(potarr, stc, nx):
            stc = nv.grid_step(potarr, stc, nx)
            dx = np.float32(0.0)
            dy = np.float32(0.0)
            if potarr[stc] >= nv.POT_HIGH:
                status = nv.HIGH_POTENTIAL
                break
        else:
            stc, dx, dy, zero, ng = nv.gradient_step(potarr, gradx, grady, stc, dx, dy, nx, ns, lethal, step,
                                                     gtouched, ng)
            if zero:
                status = nv.ZERO_GRADIENT
                break
    out[0] = status
    out[1] = ng
    return npath


@njit(cache=True)
def grid_path(potarr, nx, ny, start_x, start_y, goal_x, goal_y, pathx, pathy, out):
    """``GridPath::getPath``: from the goal point to the lowest of the 8 neighbours, cell by cell,
    until the start's cell; points in cell units (goal first)."""
    ns = nx * ny
    cap = pathx.shape[0]
    cx = np.float32(goal_x)
    cy = np.float32(goal_y)
    target = int(start_x) + int(start_y) * nx
    pathx[0] = cx
    pathy[0] = cy
    npath = 1
    status = nv.REACHED
    c = 0
    while int(cx) + int(cy) * nx != target:
        min_val = np.float32(1e10)
        min_x = 0
        min_y = 0
        for xd in range(-1, 2):
            for yd in range(-1, 2):
                if xd == 0 and yd == 0:
                    continue
                x = int(cx + np.float32(xd))
                y = int(cy + np.float32(yd))
                idx = x + y * nx
                if idx < 0 or idx >= ns:
                    continue
                if potarr[idx] < min_val:
                    min_val = potarr[idx]
                    min_x = x
                    min_y = y
        if min_x == 0 and min_y == 0:
            status = nv.HIGH_POTENTIAL
            break
        if npath >= cap:
            status = BUFFER_FULL
            break
        cx = np.float32(min_x)
        cy = np.float32(min_y)
        pathx[npath] = cx
        pathy[npath] = cy
        npath += 1
        if c > ns * 4:
            status = nv.STEP_LIMIT
            break
        c += 1
    out[0] = status
    out[1] = 0
    return npath


class GlobalPlannerState:
    """global_planner's arrays for one map size and one parameter set, reused across calls."""

    def __init__(self, nx: int, ny: int, *, neutral: int, factor: float, lethal: int, allow_unknown: bool,
                 quadratic: bool, grid_path: bool):
        self.nx, self.ny = int(nx), int(ny)
        ns = self.nx * self.ny
        self.neutral, self.lethal = int(neutral), int(lethal)
        self.quadratic, self.use_grid_path = bool(quadratic), bool(grid_path)
        self.code, hf, edge, self.obs = cost_codes(self.neutral, factor, self.lethal, allow_unknown)
        self.hft, self.etab = nv.cost_tables(hf, edge)
        self.potarr = np.full(ns, nv.POT_HIGH, np.float32)
        self.pending = np.zeros(ns, np.bool_)
        self.gradx = np.zeros(ns, np.float32)
        self.grady = np.zeros(ns, np.float32)
        self.pb = [np.empty(nv.PRIORITYBUFSIZE, np.int32) for _ in range(3)]
        self.touched = np.empty(ns, np.int32)
        self.ntouched = 0
        self.gtouched = np.empty(ns, np.int32)
        self.ngt = 0
        self.pathx = np.empty(4096, np.float32)
        self.pathy = np.empty(4096, np.float32)
        self.pout = np.zeros(8, np.int64)
        self.cout = np.zeros(2, np.int64)

    def make_plan(self, raw: np.ndarray, codes: np.ndarray, start_xy, goal_xy, goal_cell):
        """Propagate from the start point and descend from the goal point (cell units after the 0.5
        offset); ``raw`` / ``codes``: the outlined cost map values and their codes, robot cell
        cleared; ``goal_cell`` the goal's (mx, my). Returns (ok, path [M, 2] in cell units from
        the start towards the goal, diagnostics)."""
        nx, ny = self.nx, self.ny
        sx, sy = start_xy
        gx, gy = goal_xy
        seeds, pots, first = precise_start(sx, sy, nx, self.neutral)
        dst = int(gx) + nx * int(gy)
        nv.propagate(codes, nx, ny, self.obs, self.hft, self.etab, seeds, pots, first, dst, nx * ny * 2,
                     float(self.lethal), self.quadratic, self.potarr, self.pending, self.pb[0], self.pb[1],
                     self.pb[2], self.touched, self.ntouched, self.pout)
        stopped = bool(self.pout[nv.P_STOPPED])
        self.ntouched = clear_endpoint(raw, self.potarr, nx, ny, goal_cell[0], goal_cell[1], self.neutral,
                                       self.quadratic, self.touched, int(self.pout[nv.P_TOUCHED]))
        diag = {"cycles": int(self.pout[nv.P_CYCLES]), "updates": int(self.pout[nv.P_UPDATES]),
                "max_buffer": int(self.pout[nv.P_MAXBUF]), "touched": self.ntouched,
                "dropped_pushes": int(self.pout[nv.P_DROPPED])}
        if not stopped:
            return False, np.zeros((0, 2)), diag
        while True:
            if self.use_grid_path:
                npath = grid_path(self.potarr, nx, ny, sx, sy, gx, gy, self.pathx, self.pathy, self.cout)
            else:
                npath = gradient_path(self.potarr, self.gradx, self.grady, nx, ny, sx, sy, gx, gy,
                                      np.float32(self.lethal), self.pathx, self.pathy, self.gtouched, self.ngt,
                                      self.cout)
                self.ngt = int(self.cout[1])
            if int(self.cout[0]) != BUFFER_FULL:
                break
            self.pathx = np.empty(2 * self.pathx.shape[0], np.float32)
            self.pathy = np.empty(2 * self.pathy.shape[0], np.float32)
        status = int(self.cout[0])
        diag["descent_steps"] = int(npath)
        diag["descent_status"] = DESCENT_STATUS[status]
        if status != nv.REACHED or npath == 0:
            return False, np.zeros((0, 2)), diag
        xy = np.empty((npath, 2))
        xy[:, 0] = self.pathx[:npath][::-1]
        xy[:, 1] = self.pathy[:npath][::-1]
        return True, xy, diag
