"""The RPP port against Nav2's test_regulated_pp.cpp and test/path_utils: the same inputs and expected
numbers for the lookahead, the carrot's rotate-to-path decision, rotate to heading, the curvature /
approach regulations (applyConstraints) and the goal-heading decision through the goal checker."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gpp_sim.nav.control import RegulatedPurePursuit, RegulatedPurePursuitParams
from gpp_sim.nav.goal_checkers import SimpleGoalChecker, SimpleGoalCheckerParams
from gpp_sim.nav.rpp_functions import (apply_constraints, approach_velocity_scaling_factor, calculate_curvature,
                                   cost_constraint, curvature_constraint, lookahead_distance, rotate_to_heading,
                                   should_rotate_to_goal_heading, should_rotate_to_path)

#: Nav2 main's RPP defaults (parameter_handler.cpp); the project's Burger defaults differ.
NAV2 = RegulatedPurePursuitParams(desired_linear_vel=0.5, lookahead_dist=0.6, min_lookahead_dist=0.3,
                                  max_lookahead_dist=0.9, lookahead_time=1.5, rotate_to_heading_angular_vel=1.8,
                                  regulated_linear_scaling_min_radius=0.9, regulated_linear_scaling_min_speed=0.25,
                                  min_approach_linear_velocity=0.05, approach_velocity_scaling_dist=0.6,
                                  rotate_to_heading_min_angle=0.785, max_angular_accel=3.2,
                                  inflation_cost_scaling_factor=3.0, cost_scaling_dist=0.6, cost_scaling_gain=1.0)
DT = 1.0 / 20.0          # control_duration_ at controller_frequency 20


def straight(length, spacing=0.1):
    """path_utils::generate_path(origin, spacing, Straight(length)): poses every ``spacing`` m along x."""
    n = int(length / spacing) if length > 0 else 0
    return np.array([[i * spacing, 0.0] for i in range(n + 1)])


def test_nav2_lookahead_api():
    assert lookahead_distance(NAV2, 0.0) == 0.6
    assert lookahead_distance(NAV2, 10.0) == 0.6
    scaled = RegulatedPurePursuitParams(**{**NAV2.__dict__, "use_velocity_scaled_lookahead_dist": True})
    assert lookahead_distance(scaled, 10.0) == 0.9
    assert lookahead_distance(scaled, 0.35) == pytest.approx(0.525, abs=1e-4)
    assert lookahead_distance(scaled, 0.0) == 0.3


def test_nav2_rotate_tests_should_rotate_to_path():
    assert should_rotate_to_path(NAV2, (0.0, 0.0))[0] is False
    assert should_rotate_to_path(NAV2, (0.5, 0.25))[0] is False
    assert should_rotate_to_path(NAV2, (0.5, 1.0))[0] is True
    rotate, angle = should_rotate_to_path(NAV2, (-0.5, 0.1), x_vel_sign=-1.0)   # reversing: seen from behind
    assert rotate is False and angle == pytest.approx(math.atan2(0.1, -0.5) - math.pi)


def test_nav2_rotate_tests_goal_heading():
    goal_yaw = 1.0
    plain = SimpleGoalChecker(SimpleGoalCheckerParams(stateful=False))
    robot = (0.0, 0.0, 0.0)
    assert should_rotate_to_goal_heading(NAV2, plain, robot, (0.0, 0.24, goal_yaw), (0, 0), [(0.0, 0.24)])
    assert not should_rotate_to_goal_heading(NAV2, plain, robot, (0.0, 0.26, goal_yaw), (0, 0), [(0.0, 0.26)])
    stateful = SimpleGoalChecker(SimpleGoalCheckerParams(stateful=True))
    assert not should_rotate_to_goal_heading(NAV2, stateful, robot, (0.0, 0.26, goal_yaw), (0, 0), [(0.0, 0.26)])
    assert should_rotate_to_goal_heading(NAV2, stateful, robot, (0.0, 0.24, goal_yaw), (0, 0), [(0.0, 0.24)])
    assert should_rotate_to_goal_heading(NAV2, stateful, robot, (0.0, 0.26, goal_yaw), (0, 0), [(0.0, 0.26)])


def test_nav2_rotate_tests_rotate_to_heading():
    v, w = rotate_to_heading(NAV2, 0.4, 1.75, DT)
    assert v == 0.0 and w == 1.6                                   # hit the slow-down limit
    assert rotate_to_heading(NAV2, -0.4, -1.75, DT)[1] == -1.6
    assert rotate_to_heading(NAV2, 0.4, 0.0, DT)[1] == pytest.approx(0.16, abs=0.01)
    assert rotate_to_heading(NAV2, 0.4, 1.0, DT)[1] == pytest.approx(1.16, abs=0.01)
    assert rotate_to_heading(NAV2, -0.4, 1.0, DT)[1] == pytest.approx(0.84, abs=0.01)


def test_nav2_apply_constraints():
    no_approach = straight(0.6 + 1.0)
    assert apply_constraints(NAV2, 0.5, 0.0, no_approach, 0.0) == 0.25                 # min set speed
    assert apply_constraints(NAV2, 0.7407, 0.0, no_approach, 1.0) == pytest.approx(0.5, abs=0.01)
    assert apply_constraints(NAV2, 1000.0, 0.0, no_approach, 1.0) == pytest.approx(0.25, abs=0.01)
    approach = straight(0.0)
    assert apply_constraints(NAV2, 0.0, 0.0, approach, 1.0) == pytest.approx(0.05, abs=0.01)


def test_nav2_path_utils_straight():
    path = straight(2.0, 1.0)
    assert len(path) == 3 and tuple(path[0]) == (0.0, 0.0)
    assert path[1, 0] == pytest.approx(1.0, abs=0.1) and path[2, 0] == pytest.approx(2.0, abs=0.1)


def test_regulation_formulas_on_hand_made_cases():
    assert calculate_curvature(1.0, 1.0) == 1.0 and calculate_curvature(0.01, 0.01) == 0.0
    assert curvature_constraint(0.4, 2.0, 0.9) == pytest.approx(0.4 * 0.5 / 0.9)       # r = 0.5 < 0.9
    assert curvature_constraint(0.4, 0.0, 0.9) == 0.4
    # cost 100 at inscribed 0.1, factor 3: d = (3 * 0.1 - ln 100 + ln 253) / 3
    d = (0.3 - math.log(100.0) + math.log(253.0)) / 3.0
    p = RegulatedPurePursuitParams(**{**NAV2.__dict__, "cost_scaling_dist": 0.6})
    assert d < 0.6 and cost_constraint(0.5, 100.0, 0.1, p) == pytest.approx(0.5 * d / 0.6)
    assert cost_constraint(0.5, 0.0, 0.1, p) == 0.5 and cost_constraint(0.5, 255.0, 0.1, p) == 0.5
    # 0.4 m of path left, its end 0.3 m away in a straight line: 0.3 / 0.6
    assert approach_velocity_scaling_factor([(0.0, 0.0), (0.0, 0.1), (0.3, 0.1), (0.3, 0.0)], 0.6) == \
        pytest.approx(0.5)
    assert apply_constraints(NAV2, 0.0, 0.0, straight(1.0), 0.4, -1.0) == -0.4          # reversing keeps the sign


def test_controller_reads_the_goal_checker_tolerances():
    """The controller rotates to the goal heading once within the goal checker's xy tolerance: a
    wide checker makes it rotate where a tight one keeps tracking."""
    plan = np.array([[x, 0.0, math.pi / 2] for x in np.arange(0.0, 1.01, 0.05)])
    for xy, mode in ((0.3, "rotate_to_goal"), (0.05, "track")):
        ctrl = RegulatedPurePursuit(RegulatedPurePursuitParams(approach_goal_within_tolerance=False),
                                    SimpleGoalChecker(SimpleGoalCheckerParams(xy_goal_tolerance=xy)))
        ctrl.reset(plan)
        ctrl.command((0.8, 0.0, 0.0), (0.1, 0.0), 0.0)
        assert ctrl.mode == mode, xy
