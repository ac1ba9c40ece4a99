"""The controller server's failure_tolerance clock and velocity thresholds, as controller_server.cpp
computeAndPublishVelocity / getThresholdedTwist define them, on hand-made timelines."""

from __future__ import annotations

import pytest

from gpp_sim.nav.controller_server import ControllerPatience, ControllerServerParams, thresholded_twist
from gpp_sim.errors import ConfigError


def test_patience_counts_from_the_last_valid_command():
    p = ControllerPatience(0.3)
    p.start(0.0)
    p.valid(1.0)
    assert not p.exceeded(1.05) and not p.exceeded(1.25)       # within 0.3 s of the last valid command
    assert p.exceeded(1.35)                                    # 0.35 s > 0.3: FollowPath fails
    assert not p.exceeded(2.0)                                 # the clock restarted with the failure
    p.valid(2.1)
    assert not p.exceeded(2.4) and p.exceeded(2.45)


def test_patience_zero_and_minus_one():
    zero = ControllerPatience(0.0)
    zero.start(0.0)
    assert zero.exceeded(0.05)                                 # no patience: the first invalid command fails
    forever = ControllerPatience(-1.0)
    forever.start(0.0)
    assert not forever.exceeded(1e6)


def test_params_and_thresholds():
    p = ControllerServerParams()
    assert (p.controller_frequency, p.failure_tolerance, p.min_x_velocity_threshold) == (20.0, 0.0, 0.0001)
    with pytest.raises(ConfigError, match="failure_tolerance"):
        ControllerServerParams(failure_tolerance=-0.5)
    ControllerServerParams(failure_tolerance=-1.0)
    t = ControllerServerParams(min_x_velocity_threshold=0.001, min_theta_velocity_threshold=0.01)
    assert thresholded_twist((0.001, 0.0101), t) == (0.0, 0.0101)
    assert thresholded_twist((0.0011, 0.5, -0.01), t) == (0.0011, 0.5, 0.0)


def test_collision_check_uses_the_cost_maps_footprint_and_the_robot_polygon_for_turns_in_place():
    """RPP's check as Nav2 runs it with ``robot_radius``: the cost map's own footprint (here its centre
    cell) for a moving command; a turn in place with the robot's polygon, whose corners reach past
    robot_radius. A lethal cell 0.14 m behind-left of the axle: driving on is free (the centre cell is
    not inscribed), turning in place sweeps the rear corner through it."""
    import numpy as np

    from gpp_sim.map.costmap import Costmap, CostmapParams
    from gpp_sim.map.grid import GridFrame
    from gpp_sim.nav.checkers import ProgressChecker
    from gpp_sim.nav.navigator import ControllerServer, NavigatorParams
    from gpp_sim.map.costmap import TB3_BURGER_FOOTPRINT

    frame = GridFrame(40, 40, 0.05, -1.0, -1.0)
    cost = np.zeros((40, 40), np.uint8)
    r, c = frame.world_to_cell(-0.1, 0.1)
    cost[r, c] = 254
    local = Costmap(cost, frame, CostmapParams(robot_radius=0.105))
    polygon = np.asarray(TB3_BURGER_FOOTPRINT, dtype=np.float64)
    assert max(np.hypot(polygon[:, 0], polygon[:, 1])) > 0.14 > 0.105

    class Fixed:
        cross_track_error, failure = 0.0, None
        carrot = (1.0, 0.0)
        collision_ahead_check = True       # as RPP

        def __init__(self, cmd):
            self.cmd = cmd

        def command(self, pose, meas, t):
            return self.cmd

    events = []
    for cmd, held in (((0.2, 0.0), False), ((0.0, 0.8), True)):
        server = ControllerServer(Fixed(cmd), ProgressChecker((0.0, 0.0), radius=0.5, allowance=10.0),
                                  NavigatorParams(), local, polygon, on_event=lambda *e: events.append(e))
        server.start(0.0, (0.0, 0.0, 0.0))
        out, code, _ = server.compute(0.05, (0.0, 0.0, 0.0), (0.0, 0.0), 1.0)
        assert (out == (0.0, 0.0)) is held, (cmd, out)
        assert code == 0 or (held and code == 106), code      # failure_tolerance 0: NO_VALID_CONTROL
    assert [e[1] for e in events] == ["collision_ahead"]


def test_only_rpp_gets_the_collision_hold():
    """isCollisionImminent is RPP's own check: a controller without it (DWB, MPPI: their critics and the
    collision monitor judge obstacles) is not held in front of a lethal cell, RPP is."""
    import numpy as np

    from gpp_sim.map.costmap import Costmap, CostmapParams
    from gpp_sim.map.grid import GridFrame
    from gpp_sim.nav.checkers import ProgressChecker
    from gpp_sim.nav.control import RegulatedPurePursuit
    from gpp_sim.nav.navigator import ControllerServer, NavigatorParams

    frame = GridFrame(40, 40, 0.05, -1.0, -1.0)
    cost = np.zeros((40, 40), np.uint8)
    cost[frame.world_to_cell(0.1, 0.0)] = 254
    local = Costmap(cost, frame, CostmapParams(robot_radius=0.105))
    assert RegulatedPurePursuit.collision_ahead_check

    class Sampler:
        cross_track_error, failure, carrot = 0.0, None, (1.0, 0.0)

        def __init__(self, rpp: bool):
            self.collision_ahead_check = rpp

        def command(self, pose, meas, t):
            return (0.2, 0.0)

    for rpp in (False, True):
        server = ControllerServer(Sampler(rpp), ProgressChecker((0.0, 0.0), radius=0.5, allowance=10.0),
                                  NavigatorParams(failure_tolerance=1.0), local)
        server.start(0.0, (0.0, 0.0, 0.0))
        cmd, code, _ = server.compute(0.05, (0.0, 0.0, 0.0), (0.0, 0.0), 1.0)
        assert (cmd == (0.0, 0.0)) is rpp and code == 0
