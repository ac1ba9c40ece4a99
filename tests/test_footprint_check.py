"""The footprint cost at a pose: Nav2's footprint_collision_checker_test cases (same maps, poses and
expected costs) and the rasterisation and collision rules on hand-made maps."""

from __future__ import annotations

import numpy as np
import pytest

from gpp_sim.map.costmap import INSCRIBED, LETHAL, NO_INFORMATION, Costmap, CostmapParams
from gpp_sim.nav.footprint_check import (CIRCLE, footprint_cost, in_collision, line_cost, robot_footprint,
                                     world_to_map)
from gpp_sim.map.grid import GridFrame

SQUARE_1 = np.array([[-1.0, 1.0], [1.0, 1.0], [1.0, -1.0], [-1.0, -1.0]])


def nav2_map(value=0, size=100, res=0.1, **params) -> Costmap:
    """Costmap2D(size, size, res, 0, 0, value); set(mx, my, c) below writes cost[my, mx]."""
    return Costmap(np.full((size, size), value, np.uint8), GridFrame(size, size, res), CostmapParams(**params))


def square(half):
    return np.array([[-half, -half], [-half, half], [half, half], [half, -half]])


def test_nav2_basic_diamond_on_free_map():
    diamond = np.array([[-0.5, 0.0], [0.0, 0.5], [0.5, 0.0], [0.0, -0.5]])
    assert footprint_cost(nav2_map(), (5.0, 5.0, 0.0), diamond) == 0.0


def test_nav2_world_to_map_and_point_cost():
    cm = nav2_map()
    cm.cost[50, 50] = 200
    ok, mx, my = world_to_map(0.0, 0.0, 0.1, 100, 100, 5.0, 5.0)
    assert ok and cm.cost[my, mx] == 200
    assert world_to_map(0.0, 0.0, 0.1, 100, 100, 1.0, 1.0)[1:] == (10, 10)
    assert not world_to_map(0.0, 0.0, 0.1, 100, 100, -0.01, 5.0)[0]
    assert not world_to_map(0.0, 0.0, 0.1, 100, 100, 5.0, 10.0)[0]


def test_nav2_footprint_at_pose_with_movement():
    cm = nav2_map(254)
    cm.cost[40:61, 40:61] = 0
    assert footprint_cost(cm, (5.0, 5.0, 0.0), SQUARE_1) == 0.0
    assert footprint_cost(cm, (5.0, 4.9, 0.0), SQUARE_1) == 254.0
    assert footprint_cost(cm, (5.0, 5.2, 0.0), SQUARE_1) == 254.0


def test_nav2_point_and_line_cost():
    cm = nav2_map()
    cm.cost[50, 62] = 254     # setCost(62, 50)
    cm.cost[60, 39] = 254     # setCost(39, 60)
    assert footprint_cost(cm, (5.0, 5.0, 0.0), SQUARE_1) == 0.0
    assert footprint_cost(cm, (4.9, 5.0, 0.0), SQUARE_1) == 254.0
    assert footprint_cost(cm, (5.2, 5.0, 0.0), SQUARE_1) == 254.0


def test_nav2_unknown_is_valid_does_not_hide_lethal():
    cm = nav2_map()
    cm.cost[48:53, 44:46] = NO_INFORMATION          # setCost(44..45, 48..52)
    cm.cost[54:57, 48:53] = LETHAL                  # setCost(48..52, 54..56)
    assert footprint_cost(cm, (5.0, 5.0, 0.0), square(0.5)) == float(NO_INFORMATION)
    assert footprint_cost(cm, (5.0, 5.0, 0.0), square(0.5), unknown_is_valid=True) == float(LETHAL)


def test_nav2_unknown_is_valid_ignores_unknown_only_footprint():
    cm = nav2_map(NO_INFORMATION)
    assert footprint_cost(cm, (5.0, 5.0, 0.0), square(0.5)) == float(NO_INFORMATION)
    assert footprint_cost(cm, (5.0, 5.0, 0.0), square(0.5), unknown_is_valid=True) == 0.0


def line_cells(x0, y0, x1, y1, size=20):
    """The cells line_cost visits, found by marking each cell in turn as the one costly cell."""
    hit = set()
    for y in range(size):
        for x in range(size):
            cost = np.zeros((size, size), np.uint8)
            cost[y, x] = 100
            if line_cost(cost, x0, x1, y0, y1, False) == 100.0:
                hit.add((x, y))
    return hit


def test_line_iterator_cells_are_bresenham_with_both_ends():
    # 5 across, 2 up: one cell per column; the minor axis steps when the half-cell fraction overflows.
    assert line_cells(1, 1, 6, 3) == {(1, 1), (2, 1), (3, 2), (4, 2), (5, 3), (6, 3)}
    assert line_cells(6, 3, 1, 1) == {(6, 3), (5, 3), (4, 2), (3, 2), (2, 1), (1, 1)}
    assert line_cells(2, 2, 2, 7) == {(2, y) for y in range(2, 8)}
    assert line_cells(4, 4, 4, 4) == {(4, 4)}


def test_cells_inside_the_polygon_do_not_count():
    cm = nav2_map()
    cm.cost[50, 50] = LETHAL                        # under the centre, 0.5 m inside every edge
    assert footprint_cost(cm, (5.05, 5.05, 0.0), SQUARE_1) == 0.0
    cm.cost[50, 50] = 0
    cm.cost[60, 55] = 180                           # on the top edge y = 6.05
    assert footprint_cost(cm, (5.05, 5.05, 0.0), SQUARE_1) == 180.0


def test_rotation_moves_the_edges():
    cm = nav2_map()
    cm.cost[50, 64] = LETHAL                        # 1.4 m right of (5.05, 5.05): only a corner reaches it
    assert footprint_cost(cm, (5.05, 5.05, 0.0), SQUARE_1) == 0.0
    assert footprint_cost(cm, (5.05, 5.05, np.pi / 4), SQUARE_1) == float(LETHAL)


def test_vertex_off_the_map_is_lethal_and_circle_uses_centre():
    cm = nav2_map()
    assert footprint_cost(cm, (0.5, 5.0, 0.0), SQUARE_1) == float(LETHAL)
    cm.cost[50, 50] = 200
    assert footprint_cost(cm, (5.05, 5.05, 1.0), CIRCLE) == 200.0
    assert footprint_cost(cm, (5.15, 5.05, 1.0), CIRCLE) == 0.0


def test_in_collision_thresholds_and_unknown():
    cm = nav2_map()
    cm.cost[50, 50] = INSCRIBED
    assert in_collision(cm, (5.05, 5.05, 0.0), CIRCLE)                 # circle: >= INSCRIBED
    cm.cost[50, 50] = INSCRIBED - 1
    assert not in_collision(cm, (5.05, 5.05, 0.0), CIRCLE)
    cm.cost[60, 50] = INSCRIBED                                       # on the polygon's top edge
    assert not in_collision(cm, (5.05, 5.05, 0.0), SQUARE_1)          # polygon: >= LETHAL only
    cm.cost[60, 50] = LETHAL
    assert in_collision(cm, (5.05, 5.05, 0.0), SQUARE_1)
    unknown = nav2_map(NO_INFORMATION)
    assert not in_collision(unknown, (5.0, 5.0, 0.0), SQUARE_1)       # tracked unknown space is free
    assert in_collision(unknown, (5.0, 5.0, 0.0), SQUARE_1, track_unknown=False)
    assert in_collision(nav2_map(NO_INFORMATION, track_unknown_space=False), (5.0, 5.0, 0.0), CIRCLE)
    assert not in_collision(cm, (-1.0, 5.0, 0.0), SQUARE_1)           # centre off the map: not checked


def test_robot_footprint_from_costmap_params():
    assert robot_footprint(CostmapParams(robot_radius=0.2)).shape == (0, 2)
    fp = robot_footprint(CostmapParams(footprint=((-0.1, -0.1), (-0.1, 0.1), (0.05, 0.1), (0.05, -0.1))))
    assert fp.shape == (4, 2) and fp[2, 0] == pytest.approx(0.05)
