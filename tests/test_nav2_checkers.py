"""Goal and progress checkers: the cases of Nav2's nav2_controller/plugins/test/goal_checker.cpp and
progress_checker.cpp (same poses, velocities, parameters and expected answers; the C++ tests' sleeps
become simulated times)."""

from __future__ import annotations

import math
from dataclasses import replace
import sys

import pytest

from gpp_sim.errors import ConfigError
from gpp_sim.nav.goal_checkers import (SimpleGoalChecker, SimpleGoalCheckerParams, StoppedGoalChecker,
                                   StoppedGoalCheckerParams, make_goal_checker, path_length)
from gpp_sim.nav.progress_checkers import (PoseProgressChecker, PoseProgressCheckerParams, SimpleProgressChecker,
                                       SimpleProgressCheckerParams, make_progress_checker)

EPS = sys.float_info.epsilon
FLT_EPS = 1.1920928955078125e-07


def check(gc, x0, y0, th0, x1, y1, th1, xv, yv, thv, plan=()):
    """goal_checker.cpp's checkMacro: reset, then isGoalReached(pose0, goal pose1, twist)."""
    gc.reset()
    return gc.is_goal_reached((x0, y0, th0), (x1, y1, th1), (xv, yv, thv), plan)


def test_nav2_two_checks():
    gc, sgc = SimpleGoalChecker(), StoppedGoalChecker()
    for args, expected in [((0, 0, 0, 0, 0, 0, 0, 0, 0), True), ((0, 0, 0, 1, 0, 0, 0, 0, 0), False),
                           ((0, 0, 0, 0, 1, 0, 0, 0, 0), False), ((0, 0, 0, 0, 0, 1, 0, 0, 0), False),
                           ((0, 0, 3.14, 0, 0, -3.14, 0, 0, 0), True)]:
        assert check(gc, *args) is expected and check(sgc, *args) is expected, args
    for args in [(0, 0, 3.14, 0, 0, -3.14, 1, 0, 0), (0, 0, 0, 0, 0, 0, 1, 0, 0), (0, 0, 0, 0, 0, 0, 0, 1, 0),
                 (0, 0, 0, 0, 0, 0, 0, 0, 1)]:
        assert check(gc, *args) and not check(sgc, *args), args


def test_nav2_stopped_tolerances():
    tol = StoppedGoalChecker().tolerances()
    assert (tol["trans_stopped_velocity"], tol["rot_stopped_velocity"], tol["path_length"]) == (0.25, 0.25, 1.0)
    sgc = StoppedGoalChecker(StoppedGoalCheckerParams(rot_stopped_velocity=100.0, trans_stopped_velocity=100.0))
    assert sgc.tolerances()["trans_stopped_velocity"] == 100.0 and sgc.tolerances()["path_length"] == 1.0
    gc = SimpleGoalChecker(SimpleGoalCheckerParams(xy_goal_tolerance=200.0, xy_goal_tolerance_buffer=20.0,
                                                   yaw_goal_tolerance=200.0, path_length_tolerance=200.0))
    assert gc.tolerances() == {"xy": 200.0, "yaw": 200.0, "path_length": 200.0}
    for bad in ({"rot_stopped_velocity": -1.0}, {"xy_goal_tolerance": -1.0}, {"xy_goal_tolerance_buffer": -1.0}):
        with pytest.raises(ConfigError, match=next(iter(bad))):
            StoppedGoalCheckerParams.from_mapping(bad, source="test")


def test_nav2_is_reached():
    """goal_checker.cpp's StoppedGoalChecker.is_reached, statement for statement: one pose and one
    twist changed field by field (what the C++ does not reset carries over, e.g. y after the
    diagonal cases), the checkers reset where the C++ resets them and nowhere else (the stateful
    latch included). Its PositionGoalChecker column is not ported: the project has no such checker."""
    sgc, gc = StoppedGoalChecker(), SimpleGoalChecker()
    goal = (0.0, 0.0, 0.0)
    pose = {"x": 0.0, "y": 0.0, "yaw": 0.0}
    vel = {"x": 0.0, "y": 0.0, "z": 0.0}

    def check(s_expected, g_expected, plan=(), at=None, goal_pose=goal):
        p = (pose["x"], pose["y"], pose["yaw"]) if at is None else at
        v = (vel["x"], vel["y"], vel["z"])
        assert sgc.is_goal_reached(p, goal_pose, v, plan) is s_expected, (p, v)
        assert gc.is_goal_reached(p, goal_pose, v, plan) is g_expected, (p, v)

    def reset(*checkers):
        for c in checkers:
            c.reset()

    a = 0.25 / math.sqrt(2)
    pose["x"], vel["x"] = 0.25, 0.25
    check(True, True)
    reset(sgc, gc)
    vel["x"] = 0.25 + EPS
    check(False, True)
    reset(sgc, gc)
    pose["x"], vel["x"] = 0.25 + EPS, 0.25
    check(False, False)
    reset(sgc)                                     # the C++ resets sgc and pgc here, not gc
    pose["x"], vel["x"] = 0.0, 0.0
    pose["x"] = pose["y"] = vel["x"] = vel["y"] = a
    check(True, True)
    reset(sgc, gc)
    vel["x"] = vel["y"] = a + EPS
    check(False, True)
    reset(sgc, gc)
    pose["x"] = pose["y"] = a + EPS
    vel["x"] = vel["y"] = a
    check(False, False)
    reset(sgc, gc)
    pose["x"], vel["x"] = 0.0, 0.0                 # y and its speed stay (a + EPS, a)
    pose["yaw"], vel["z"] = 0.25, 0.25
    check(True, True)
    reset(sgc, gc)
    vel["z"] = 0.25 + EPS
    check(False, True)
    reset(sgc, gc)
    pose["yaw"], vel["z"] = 0.25 + 1e-15, 0.25
    check(False, False)
    reset(sgc, gc)
    pose["yaw"] = 0.25
    loop = [(9.55, 7.77), (13.7, 7.84), (9.54, 7.77)]       # xy and yaw reached, plan longer than 1 m
    check(False, False, plan=loop, at=(9.55, 7.77, 0.0), goal_pose=(9.54, 7.77, 0.0))
    pose["yaw"] = 0.25 + math.pi
    check(False, False)
    # the C++ sets symmetric_yaw_tolerance at run time; new checkers with it (xy is within either way)
    sgc = StoppedGoalChecker(replace(sgc.params, symmetric_yaw_tolerance=True))
    gc = SimpleGoalChecker(replace(gc.params, symmetric_yaw_tolerance=True))
    check(True, True)


def test_nav2_xy_goal_tolerance_buffer():
    gc = SimpleGoalChecker(SimpleGoalCheckerParams(xy_goal_tolerance=0.25, xy_goal_tolerance_buffer=0.10,
                                                   yaw_goal_tolerance=0.25, stateful=True))
    goal = (0.0, 0.0, 0.0)
    assert not gc.is_goal_reached((0.0, 0.0, 0.25 + FLT_EPS), goal)     # xy latched, yaw outside
    assert gc.is_goal_reached((0.25 + 0.10, 0.0, 0.25), goal)            # inside the buffer, latched
    assert not gc.is_goal_reached((0.25 + 0.10 + EPS, 0.0, 0.25), goal)  # leaving it clears the latch
    assert not gc.is_goal_reached((0.25 + 0.10, 0.0, 0.25), goal)
    assert gc.is_goal_reached((0.25, 0.0, 0.25), goal)


def test_rpp_rotate_tests_goal_heading_latch():
    """test_regulated_pp.cpp rotateTests' shouldRotateToGoalHeading: goal at (0, 0.24) / (0, 0.26)."""
    plain = SimpleGoalChecker(SimpleGoalCheckerParams(stateful=False))
    robot = (0.0, 0.0, 0.0)
    assert plain.is_goal_xy_reached(robot, (0.0, 0.24, 1.0), (0, 0), [(0.0, 0.24)])
    assert not plain.is_goal_xy_reached(robot, (0.0, 0.26, 1.0), (0, 0), [(0.0, 0.26)])
    stateful = SimpleGoalChecker(SimpleGoalCheckerParams(stateful=True))
    stateful.reset()
    assert not stateful.is_goal_xy_reached(robot, (0.0, 0.26, 1.0), (0, 0), [(0.0, 0.26)])
    assert stateful.is_goal_xy_reached(robot, (0.0, 0.24, 1.0), (0, 0), [(0.0, 0.24)])
    assert stateful.is_goal_xy_reached(robot, (0.0, 0.26, 1.0), (0, 0), [(0.0, 0.26)])   # latched


def progress(pc, x0, y0, th0, x1, y1, th1, delay):
    """progress_checker.cpp's checkMacro: reset, check pose0 at t = 0, then pose1 after ``delay`` s."""
    pc.reset()
    assert pc.check((x0, y0, th0), 0.0)
    return pc.check((x1, y1, th1), delay)


def test_nav2_simple_progress_checker_unit():
    pc = SimpleProgressChecker(SimpleProgressCheckerParams(movement_time_allowance=0.1))
    half, twice = 0.05, 0.2
    for pose, ok_half, ok_twice in [((0, 0, 0), True, False), ((0.25, 0, 0), True, False),
                                    ((0, 0.25, 0), True, False), ((1, 0, 0), True, True), ((0, 1, 0), True, True)]:
        assert progress(pc, 0, 0, 0, *pose, half) is ok_half, pose
        assert progress(pc, 0, 0, 0, *pose, twice) is ok_twice, pose


def test_nav2_required_movement_radius():
    r = 0.25
    pc = SimpleProgressChecker(SimpleProgressCheckerParams(required_movement_radius=r, movement_time_allowance=0.05))
    with pytest.raises(ConfigError, match="required_movement_radius"):
        SimpleProgressCheckerParams(required_movement_radius=-1.0)
    twice = 0.1
    axis = r / math.sqrt(2)
    for pose in [(0, 0, 0), (r, 0, 0), (0, r, 0), (axis, axis, 0)]:
        assert not progress(pc, 0, 0, 0, *pose, twice), pose
    for pose in [(r + EPS, 0, 0), (0, r + EPS, 0), (axis + EPS, axis + EPS, 0)]:
        assert progress(pc, 0, 0, 0, *pose, twice), pose


def test_nav2_pose_progress_checker_unit():
    pc = PoseProgressChecker(PoseProgressCheckerParams(movement_time_allowance=0.1))
    assert pc.params.required_movement_angle == 0.5
    with pytest.raises(ConfigError, match="required_movement_angle"):
        PoseProgressCheckerParams.from_mapping({"required_movement_angle": -1.0})
    cases = [((0, 0, 0), False), ((0.25, 0, 0), False), ((0, 0.25, 0), False), ((0, 0, 0.25), False),
             ((0, 0, -0.25), False), ((1, 0, 0), True), ((0, 1, 0), True), ((0, 0, 1), True), ((0, 0, -1), True)]
    for pose, ok_twice in cases:
        assert progress(pc, 0, 0, 0, *pose, 0.05), pose
        assert progress(pc, 0, 0, 0, *pose, 0.2) is ok_twice, pose


def test_progress_checker_has_no_goal_exemption():
    """A robot standing still 0.1 m from its goal fails after the allowance (main's old checker did not)."""
    pc = SimpleProgressChecker()
    assert pc.check((9.9, 0.0, 0.0), 0.0)
    assert pc.check((9.9, 0.0, 0.0), 10.0)
    assert not pc.check((9.9, 0.0, 0.0), 10.05)


def test_factories_and_path_length():
    assert isinstance(make_goal_checker("nav2_controller::StoppedGoalChecker", {"xy_goal_tolerance": 0.1}),
                      StoppedGoalChecker)
    assert isinstance(make_progress_checker("PoseProgressChecker"), PoseProgressChecker)
    with pytest.raises(ConfigError, match="unknown goal checker"):
        make_goal_checker("AxisGoalChecker")
    with pytest.raises(ConfigError, match="stateful must be true or false"):
        make_goal_checker("SimpleGoalChecker", {"stateful": "yes"})
    assert path_length([(0, 0), (3, 4), (3, 5)]) == 6.0 and path_length([(1, 1)]) == 0.0
