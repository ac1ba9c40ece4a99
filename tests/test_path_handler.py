"""FeasiblePathHandler: the cases of Nav2's nav2_controller/plugins/test/path_handler.cpp (same plans,
robot poses, parameters and expected indices / sizes) and the constraint search of nav2_util."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gpp_sim.errors import ConfigError
from gpp_sim.map.grid import GridFrame
from gpp_sim.nav.path_handler import (InvalidPathError, PathHandler, PathHandlerParams, first_after_integrated_distance,
                                  first_path_constraint)


class DummyCostmap:
    """Costmap2DROS("dummy_costmap") as configured by default: 5 x 5 m at 0.05 m, origin (0, 0)."""

    frame = GridFrame(100, 100, 0.05)


def line(xs):
    return np.array([[x, 0.0, 0.0] for x in xs])


def yaw_of(z, w):
    return 2.0 * math.atan2(z, w)


def test_nav2_get_and_prune_path():
    h = PathHandler(costmap_extent=2.5)
    h.set_plan(np.zeros((11, 3)))
    assert len(h.plan) == 11
    h.plan_up_to_constraint = h.plan_up_to_constraint[5:]       # prunePlan(path, begin + 5)
    assert len(h.plan_up_to_constraint) == 6


def test_nav2_bounds():
    h = PathHandler(PathHandlerParams(max_robot_pose_search_dist=99999.9), costmap_extent=2.5)
    assert h.search_dist == 99999.9
    assert PathHandler(costmap_extent=2.5).search_dist == 2.5          # getCostmapMaxExtent
    h.set_plan(line(range(100)))
    closest, end = h.find_plan_segment((25.0, 0.0, 0.0))
    assert (closest, end) == (25, 28)
    with pytest.raises(InvalidPathError):
        h.transform_local_plan(closest, end, DummyCostmap())          # x >= 25 lies off the 5 m map
    assert len(h.plan_up_to_constraint) == 75


def test_nav2_search_distance_smaller_than_pose_spacing():
    h = PathHandler(PathHandlerParams(max_robot_pose_search_dist=0.5))
    h.set_plan(line(range(3)))
    assert h.find_plan_segment((0.9, 0.0, 0.0)) == (0, 3)


def test_nav2_bounds_with_constraint_check():
    h = PathHandler(PathHandlerParams(max_robot_pose_search_dist=99999.9, enforce_path_inversion=True,
                                      enforce_path_rotation=True))
    h.set_plan(line(list(range(50)) + [50 - i for i in range(50)]))
    assert h.constraint_locale == 51 and len(h.plan_up_to_constraint) == 51
    closest, end = h.find_plan_segment((50.0, 0.0, 0.0))
    assert closest == 49
    with pytest.raises(InvalidPathError):
        h.transform_local_plan(closest, end, DummyCostmap())
    assert len(h.plan_up_to_constraint) == 49                          # past the cusp: x = 49 .. 1
    assert h.plan_up_to_constraint[0, 0] == 49.0 and h.constraint_locale == 0


def test_nav2_transforms_reject_unit_path():
    h = PathHandler(PathHandlerParams(max_robot_pose_search_dist=99999.9, reject_unit_path=True))
    with pytest.raises(InvalidPathError):
        h.find_plan_segment((2.5, 0.0, 0.0))                           # no plan yet
    h.set_plan(line(range(100)))
    h.find_plan_segment((2.5, 0.0, 0.0))
    h.set_plan(line([0.0]))
    with pytest.raises(InvalidPathError, match="length of one"):
        h.find_plan_segment((2.5, 0.0, 0.0))


def test_nav2_inversion_tolerance_checks():
    h = PathHandler()
    h.plan_up_to_constraint = line(range(10))
    assert not h.within_inversion_tolerances((0.0, 0.0, 0.0))
    assert h.within_inversion_tolerances((9.0, 0.0, 0.0))
    assert not h.within_inversion_tolerances((9.0, 9.0, 0.0))
    assert not h.within_inversion_tolerances((9.0, 0.0, yaw_of(0.8509035, 0.525322)))
    assert h.within_inversion_tolerances((9.0, 0.0, yaw_of(0.0871558, 0.9961947)))
    assert h.within_inversion_tolerances((9.10, 0.0, yaw_of(0.0871558, 0.9961947)))


def test_nav2_transformed_goal_needs_a_plan_and_dynamic_params_ranges():
    with pytest.raises(InvalidPathError):
        PathHandler().goal
    p = PathHandlerParams.from_mapping({"max_robot_pose_search_dist": 100.0, "inversion_xy_tolerance": 200.0,
                                        "inversion_yaw_tolerance": 300.0, "prune_distance": 400.0,
                                        "minimum_rotation_angle": 500.0, "enforce_path_inversion": True,
                                        "enforce_path_rotation": True})
    assert (p.max_robot_pose_search_dist, p.prune_distance, p.minimum_rotation_angle) == (100.0, 400.0, 500.0)
    with pytest.raises(ConfigError, match="inversion_xy_tolerance"):
        PathHandlerParams.from_mapping({"inversion_xy_tolerance": -1.0})
    assert PathHandler(PathHandlerParams(max_robot_pose_search_dist=-1.0)).search_dist == math.inf


def test_prune_keeps_two_poses_and_drops_passed_ones():
    h = PathHandler(PathHandlerParams(max_robot_pose_search_dist=1.0, prune_distance=0.25))
    h.set_plan(line(np.arange(0.0, 2.01, 0.1)))
    local = h.prune((0.52, 0.03, 0.0))
    # from the closest pose (0.5) up to, not including, the first pose past 0.25 m of path (0.8)
    assert local[0, 0] == pytest.approx(0.5) and local[-1, 0] == pytest.approx(0.7)
    assert h.plan_up_to_constraint[0, 0] == pytest.approx(0.5)
    local = h.prune((5.0, 0.0, 0.0))             # the search stops 1 m of path after the plan's start (0.5)
    assert local[:, 0] == pytest.approx([1.5, 1.6, 1.7])
    whole = PathHandler(PathHandlerParams(max_robot_pose_search_dist=-1.0, prune_distance=0.25))
    whole.set_plan(line(np.arange(0.0, 2.01, 0.1)))
    local = whole.prune((5.0, 0.0, 0.0))         # closest is the last pose: the last two remain
    assert local[:, 0] == pytest.approx([1.9, 2.0])
    assert first_after_integrated_distance(line([0, 1, 2]), 0, 3, 0.5) == 1


def test_constraint_search_rotation_in_place():
    # forward, a 90 deg turn on the spot in three 30 deg steps, then on: the plan is cut before pose 3,
    # where the turn accumulated since pose 1 (60 deg) first exceeds 0.785 rad
    poses = np.array([[0, 0, 0], [1, 0, 0], [1, 0, math.pi / 6], [1, 0, math.pi / 3], [1, 0, math.pi / 2],
                      [1, 1, math.pi / 2]], float)
    assert first_path_constraint(poses, False, 0.785) == 3
    assert first_path_constraint(poses, False, 1.5) == 4
    assert first_path_constraint(poses, False, 0.0) == 6
    cusp = line([0, 1, 2, 1, 0])
    assert first_path_constraint(cusp, True, 0.0) == 3


def test_path_length_below_answers_as_the_full_sum_compared_with_the_limit():
    from gpp_sim.nav.path_handler import path_length_below, path_length_from

    rng = np.random.default_rng(3)
    for _ in range(200):
        xy = np.cumsum(rng.normal(0.0, 0.05, (int(rng.integers(1, 120)), 2)), axis=0)
        begin = int(rng.integers(0, len(xy)))
        total = path_length_from(xy, begin)
        # limits on both sides of the total, the total itself (not below it) and the next float above it
        for limit in (0.5 * total, total, float(np.nextafter(total, np.inf)), 2.0 * total + 1e-3, 0.0):
            assert path_length_below(xy, begin, limit) is (total < limit), (begin, limit, total)
