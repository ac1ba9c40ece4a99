"""Potential calculators (paper Eq. 5-6; ROS global_planner quadratic / simple).

Both compute the potential of flat cell ``n`` from its 4 neighbours'
potentials in ``pot`` (``inf`` = not reached) and the cell's traversal cost
``hf``. The quadratic one interpolates between the two axes:
tc = min(left, right), ta = min(up, down), dc = |tc - ta|, ta = min of both;
dc >= hf -> ta + hf, else ta + hf * (-0.2301 d^2 + 0.5307 d + 0.7040), d = dc / hf.

It is *monotone* (lower neighbours never raise P) and *causal* (P exceeds every
neighbour it uses: v(d) - d >= 0.0046 on [0, 1)), so a Dijkstra order that
settles cells by increasing P computes the unique solution of the discrete
equations, like the fast marching method.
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
    return ta + hf * ((-0.2301 * x + 0.5307) * x + 0.7040)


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
    return a + hf * (-0.2301 * x * x + 0.5307 * x + 0.7040)


def potential_grid(pot_flat: np.ndarray, height: int, width: int) -> np.ndarray:
    """[H, W] view of a flat padded potential array."""
    return pot_flat.reshape(height + 2, width + 2)[1:-1, 1:-1]
