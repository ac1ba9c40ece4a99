"""Potential calculators (paper Eq. 5-6; ROS global_planner quadratic / simple).

Both compute the potential of flat cell ``n`` from its 4 neighbours'
potentials in ``pot`` (``inf`` = not reached) and the cell's traversal cost
``hf``. The quadratic one interpolates between the two axes:
tc = min(left, right), ta = min(up, down), dc = |tc - ta|, ta = min of both;
dc >= hf -> ta + hf, else ta + hf * min(1, -0.2301 d^2 + 0.5307 d + 0.7040), d = dc / hf.

The ``min(1, .)`` is ours: ROS's polynomial exceeds 1 for 0.945 < d < 1 (by up
to 0.36 %), so there the two-sided value is *above* the one-sided ``ta + hf``
and a lower neighbour on the second axis would *raise* P; the discrete
equations then have no order-independent solution (the value depends on which
neighbour arrived first). Taking the smaller of the two candidates makes the
update *monotone* (lower neighbours never raise P); it is also *causal* (P
exceeds every neighbour it uses: v(d) - d >= 0.0046 on [0, 1)), so any
Dijkstra-like order that re-expands cells whose P dropped (label-correcting)
reaches the same unique solution as the fast marching method.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def quadratic_potential(pot, n, stride, hf):
    l = pot[n - 1]
    r = pot[n + 1]
    u = pot[n - stride]
    d = pot[n + stride]
    tc = l if l < r else r
    ta = u if u < d else d
    if tc < ta:
        ta, tc = tc, ta
    dc = tc - ta
    if dc >= hf:
        return ta + hf
    x = dc / hf
    v = (-0.2301 * x + 0.5307) * x + 0.7040
    return ta + hf * (v if v < 1.0 else 1.0)


@njit(cache=True)
def simple_potential(pot, n, stride, hf):
    l = pot[n - 1]
    r = pot[n + 1]
    u = pot[n - stride]
    d = pot[n + stride]
    m = l if l < r else r
    m2 = u if u < d else d
    return (m if m < m2 else m2) + hf


def quadratic_update(ta: float, tc: float, hf: float) -> float:
    """Scalar form of the quadratic update (for documentation and tests)."""
    a, c = min(ta, tc), max(ta, tc)
    dc = c - a
    if dc >= hf:
        return a + hf
    x = dc / hf
    return a + hf * min(1.0, -0.2301 * x * x + 0.5307 * x + 0.7040)


def potential_grid(pot_flat: np.ndarray, height: int, width: int) -> np.ndarray:
    """[H, W] view of a flat padded potential array."""
    return pot_flat.reshape(height + 2, width + 2)[1:-1, 1:-1]
