"""Path extraction from a potential field (numba): gradient descent and grid descent.

Coordinates are continuous *padded grid* coordinates (x = padded column, y =
padded row, cell centres at k + 0.5), see :mod:`gpp_sim.planner.costs`.

``gradient_descent`` (paper Eq. 11-14, ROS navfn / global_planner
GradientPath): from a point, step ``step`` cells along the negative,
normalised, bilinearly interpolated gradient of the potential, until the point
is within half a cell of the target cell's centre. The gradient at a cell
centre is the central difference of its 4-neighbours (one-sided where a
neighbour has no potential). The known navfn failure modes are handled by
falling back to one *grid step* (to the 8-neighbour with the steepest potential
drop per unit distance, no corner cutting) whenever

- one of the four cells around the point that has a positive interpolation
  weight has no potential (near obstacles or unexplored cells: the interpolated
  gradient is meaningless there; a cell of weight 0, as when the point is on a line
  through cell centres, is not needed),
- the gradient vanishes,
- the step would land in a cell without potential or squeeze diagonally
  between two blocked cells, or
- the walk oscillates: the potential of the cell under the point has not
  dropped for ``STALL_STEPS`` steps.

Every reached cell except the source has a 4-neighbour with a strictly lower
potential (the quadratic update exceeds the neighbour it uses), so grid steps
always make progress and the walk ends; there is no step cap that makes long
paths fail (the output buffer grows instead: ``BUFFER_FULL``).

The grid step takes the steepest drop, not navfn's lowest neighbour: the lowest
neighbour favours diagonal steps (they are sqrt 2 long), so a walk of grid steps
along a wall hugs it diagonally through its inflation; the drop per unit distance is
the discrete gradient's direction.
"""

from __future__ import annotations

import math

import numpy as np
from ..kernels import njit

from ..errors import JobFailedError

INF = np.inf
BUFFER_FULL = -2
STUCK = -1
STALL_STEPS = 6


@njit(cache=True)
def _grad(pot, i, stride):
    p = pot[i]
    l = pot[i - 1]
    r = pot[i + 1]
    d = pot[i - stride]
    u = pot[i + stride]
    if l < INF and r < INF:
        gx = 0.5 * (r - l)
    elif r < INF:
        gx = r - p
    elif l < INF:
        gx = p - l
    else:
        gx = 0.0
    if d < INF and u < INF:
        gy = 0.5 * (u - d)
    elif u < INF:
        gy = u - p
    elif d < INF:
        gy = p - d
    else:
        gy = 0.0
    return gx, gy


@njit(cache=True)
def _diag_ok(cost, a, b, stride):
    """Moving from cell a to neighbouring cell b does not squeeze between blocked cells."""
    ra = a // stride
    ca = a - ra * stride
    rb = b // stride
    cb = b - rb * stride
    if ra != rb and ca != cb:
        if cost[ra * stride + cb] == INF or cost[rb * stride + ca] == INF:
            return False
    return True


@njit(cache=True)
def _grid_step(pot, cost, i, stride):
    """8-neighbour of i with the steepest potential drop per unit distance, no corner cutting; -1 if none."""
    p0 = pot[i]
    best = 0.0
    bi = -1
    for dr in range(-1, 2):
        for dc in range(-1, 2):
            if dr == 0 and dc == 0:
                continue
            n = i + dr * stride + dc
            pn = pot[n]
            if pn < p0 and cost[n] < INF:
                drop = p0 - pn
                if dr != 0 and dc != 0:
                    if cost[i + dc] == INF or cost[i + dr * stride] == INF:
                        continue
                    drop *= 0.7071067811865476
                if drop > best:
                    best = drop
                    bi = n
    return bi


@njit(cache=True)
def gradient_descent(pot, cost, stride, x0, y0, target, step, out, grid_only):
    """Descend ``pot`` from (x0, y0) to the centre of cell ``target``.

    Writes points to ``out`` (float64 [M, 2], padded grid coordinates) starting
    with (x0, y0) and ending with the target centre; returns the number of
    points, ``STUCK`` (no lower neighbour: the field does not lead to the
    target) or ``BUFFER_FULL``. ``grid_only`` gives the grid path (cell centres).
    """
    cap = out.shape[0]
    tr = target // stride
    tc = target - tr * stride
    tx = tc + 0.5
    ty = tr + 0.5
    x = x0
    y = y0
    n = 0
    out[n, 0] = x
    out[n, 1] = y
    n += 1
    ci = int(math.floor(y)) * stride + int(math.floor(x))
    best = pot[ci]
    stall = 0
    while True:
        if (x - tx) * (x - tx) + (y - ty) * (y - ty) <= 0.25 or ci == target:
            break
        if n + 2 >= cap:
            return BUFFER_FULL
        use_grid = grid_only or stall >= STALL_STEPS
        nx = x
        ny = y
        ni = ci
        if not use_grid:
            # bilinear interpolation of the gradients at the 4 surrounding centres; a centre of
            # weight 0 (the point on a line through centres: after a grid step, at the meeting
            # cell) does not enter it, so it need not have a potential
            c0 = int(math.floor(x - 0.5))
            r0 = int(math.floor(y - 0.5))
            fx = x - 0.5 - c0
            fy = y - 0.5 - r0
            i00 = r0 * stride + c0
            gx = 0.0
            gy = 0.0
            for q in range(4):
                wq = (fx if q & 1 else 1.0 - fx) * (fy if q >> 1 else 1.0 - fy)
                if wq > 0.0:
                    iq = i00 + (q >> 1) * stride + (q & 1)
                    if pot[iq] == INF:
                        use_grid = True
                        break
                    qx, qy = _grad(pot, iq, stride)
                    gx += wq * qx
                    gy += wq * qy
            if not use_grid:
                norm = math.sqrt(gx * gx + gy * gy)
                if not norm > 1e-12:
                    use_grid = True
                else:
                    nx = x - step * gx / norm
                    ny = y - step * gy / norm
                    ni = int(math.floor(ny)) * stride + int(math.floor(nx))
                    if pot[ni] == INF or (ni != ci and not _diag_ok(cost, ci, ni, stride)):
                        use_grid = True
        if use_grid:
            ni = _grid_step(pot, cost, ci, stride)
            if ni < 0:
                return STUCK
            r = ni // stride
            nx = ni - r * stride + 0.5
            ny = r + 0.5
            stall = 0
            best = pot[ni]
        else:
            if pot[ni] < best:
                best = pot[ni]
                stall = 0
            else:
                stall += 1
        x = nx
        y = ny
        ci = ni
        out[n, 0] = x
        out[n, 1] = y
        n += 1
    out[n, 0] = tx
    out[n, 1] = ty
    n += 1
    return n


@njit(cache=True)
def parent_path(parent, src, out):
    """Follow parent pointers from ``src`` to the root; returns the number of cells."""
    n = 0
    i = src
    cap = out.shape[0]
    while i >= 0:
        if n >= cap:
            return BUFFER_FULL
        out[n] = i
        n += 1
        i = parent[i]
    return n


def descend(pot: np.ndarray, cost: np.ndarray, stride: int, start_xy: tuple[float, float], target: int,
            *, step: float = 0.5, grid_only: bool = False, buffer: np.ndarray | None = None) -> np.ndarray:
    """Python wrapper: gradient/grid descent returning an [M, 2] array (padded grid coords).

    If the gradient descent cycles (a path longer than two points per cell) or
    gets stuck, the path is traced again by grid steps to the lowest neighbour,
    which always reaches the target of a field that covers the start. Raises
    ``JobFailedError`` only if that fails too (a field that does not reach it).
    """
    n_cells = pot.shape[0]
    buf = buffer if buffer is not None else np.empty((1024, 2))
    while True:
        n = gradient_descent(pot, cost, stride, float(start_xy[0]), float(start_xy[1]), int(target),
                             float(step), buf, bool(grid_only))
        if n == BUFFER_FULL:
            if buf.shape[0] <= 2 * n_cells + 64:
                buf = np.empty((buf.shape[0] * 4, 2))
                continue
        if n >= 0:
            return buf[:n].copy()
        if grid_only:
            raise JobFailedError("path extraction failed: the potential does not lead from "
                                 f"({start_xy[0]:.1f}, {start_xy[1]:.1f}) to the target cell")
        grid_only = True
