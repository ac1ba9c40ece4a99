"""NavFn's goal ``tolerance``: the goal the planner is asked for when the given one cannot be reached.

Nav2's NavfnPlanner (``navfn_planner.cpp``, ``makePlan``) propagates the potential
from the robot over the cost map; if the goal cell got no potential it walks a
square lattice around the goal, ``x, y`` from ``goal - tolerance`` to ``goal +
tolerance`` in steps of one cell size (accumulated, as the C++ does), and takes the
lattice point with a potential that is nearest to the goal (strictly nearer wins,
so the first in row order among equals). The path is then planned to that point;
the goal's yaw is kept.

A cell gets a potential when it is 4-connected to the robot's cell through cells
NavFn expands: cost below INSCRIBED (253), or NO_INFORMATION (255) when
``allow_unknown``; navfn's one-cell border never does. :func:`navfn_goal` computes
that set with a connected-component labelling instead of running the propagation,
so it can sit in front of any planner (``gpp-sim plan`` and ``run`` call it at the
planner-call boundary when the planner configuration has ``tolerance > 0``); a
planner that implements NavFn itself can call it with its own potential instead.
"""

from __future__ import annotations

import math

import numpy as np

from ..map.costmap import INSCRIBED, NO_INFORMATION, Costmap


def reachable_cells(costmap: Costmap, start_cell: tuple[int, int], *, allow_unknown: bool = True) -> np.ndarray:
    """Boolean grid of the cells NavFn's propagation from ``start_cell`` (row, col) gives a potential."""
    cost = costmap.cost
    passable = cost < INSCRIBED
    if allow_unknown:
        passable |= cost == NO_INFORMATION
    passable[0, :] = passable[-1, :] = False       # navfn's border of obstacle cells
    passable[:, 0] = passable[:, -1] = False
    r, c = start_cell
    passable[r, c] = True                          # the robot's cell is seeded whatever its cost
    from scipy import ndimage                      # only a goal tolerance needs it

    labels, _ = ndimage.label(passable)            # 4-connected: navfn updates the 4 neighbours
    return labels == labels[r, c]


def navfn_goal(costmap: Costmap, start, goal, tolerance: float, *,
               allow_unknown: bool = True) -> tuple[float, float, float] | None:
    """The goal NavFn plans to: ``goal`` itself when reachable, else the nearest reachable lattice
    point within ``tolerance`` (metres, a square as in navfn_planner.cpp), else None.

    ``start`` and ``goal`` are (x, y[, yaw]) in the map frame; None also when the start is off the map.
    """
    f = costmap.frame
    sr, sc = f.world_to_cell(float(start[0]), float(start[1]))
    if not f.contains(sr, sc):
        return None
    reach = reachable_cells(costmap, (sr, sc), allow_unknown=allow_unknown)
    gx, gy = float(goal[0]), float(goal[1])
    yaw = float(goal[2]) if len(goal) > 2 else 0.0

    def ok(x: float, y: float) -> bool:
        r, c = f.world_to_cell(x, y)
        return f.contains(r, c) and bool(reach[r, c])

    if ok(gx, gy):
        return gx, gy, yaw
    best, best_d2 = None, math.inf
    res = f.resolution
    y = gy - tolerance
    while y <= gy + tolerance:
        x = gx - tolerance
        while x <= gx + tolerance:
            d2 = (x - gx) ** 2 + (y - gy) ** 2
            if d2 < best_d2 and ok(x, y):
                best, best_d2 = (x, y, yaw), d2
            x += res
        y += res
    return best


def planner_goal(costmap: Costmap, planner, start, goal) -> tuple[float, ...]:
    """The goal handed to the planner configured by ``planner`` (a ``nav2_params.PlannerConfig``):
    ``goal`` itself without a tolerance or when nothing within it is reachable (the planner then
    reports the goal as it stands), else :func:`navfn_goal`'s point."""
    if planner.tolerance <= 0:
        return tuple(goal)
    used = navfn_goal(costmap, start, goal, planner.tolerance, allow_unknown=planner.params.allow_unknown)
    return tuple(goal) if used is None else used
