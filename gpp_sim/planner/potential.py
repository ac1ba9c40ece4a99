"""The quadratic potential update (paper Eq. 5-6; ROS global_planner quadratic_calculator).

The search kernels inline it (``expanders._sweep``); this scalar form is its
specification and the tests' oracle. navfn's own copy (float32, no clamp) is in
:mod:`.navfn`. The update interpolates between the two axes:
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


def quadratic_update(ta: float, tc: float, hf: float) -> float:
    """Scalar form of the quadratic update (for documentation and tests)."""
    a, c = min(ta, tc), max(ta, tc)
    dc = c - a
    if dc >= hf:
        return a + hf
    x = dc / hf
    return a + hf * min(1.0, -0.2301 * x * x + 0.5307 * x + 0.7040)
