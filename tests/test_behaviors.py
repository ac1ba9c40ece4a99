"""The behavior server's timed behaviours against spin.cpp, drive_on_heading.hpp, back_up.cpp and
wait.cpp: speeds and their limits, the look-ahead collision check each cycle, time allowance,
error codes, and the behavior_server values of a Nav2 file reaching them."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from gpp_sim.nav.behaviors import (BACKUP_CODES, DRIVE_ON_HEADING_CODES, SPIN_CODES, BehaviorServer, ResultStatus,
                               BehaviorServerParams, BehaviorStatus, DriveOnHeadingParams)
from gpp_sim.map.costmap import LETHAL
from gpp_sim.errors import ConfigError
from gpp_sim.nav.footprint_check import footprint_cost
from gpp_sim.map.grid import GridFrame
from gpp_sim.world.robot import BURGER

RUN, OK, FAIL = BehaviorStatus.RUNNING, BehaviorStatus.SUCCEEDED, BehaviorStatus.FAILED
FP = np.asarray(BURGER.footprint, float)


def _local(cells=(), res=0.05):
    """A 3 x 3 m local cost map round the origin with LETHAL ``cells`` (x, y)."""
    n = int(round(3.0 / res))
    f = GridFrame(n, n, res, -1.5, -1.5)
    cost = np.zeros((n, n), np.uint8)
    for x, y in cells:
        r, c = f.world_to_cell(x, y)
        cost[r, c] = LETHAL
    return SimpleNamespace(frame=f, cost=cost)


def _server(local=None, **params):
    return BehaviorServer(BehaviorServerParams(**params), local=local, footprint=FP if local is not None else None)


# ---------------------------------------------------------------- Spin
def _spin_speed(server, remaining, target=1.57):
    server.start("spin", {"target_yaw": target}, 0.0, (0.0, 0.0, 0.0))
    yaw = math.copysign(abs(target) - remaining, target)
    result, cmd = server.step(0.0, (0.0, 0.0, yaw))
    assert result.status is RUN
    return cmd


@pytest.mark.parametrize("remaining, expected", [
    (1.5, 1.0),                                # sqrt(2 * 3.2 * 1.5) = 3.10 -> max_rotational_vel
    (0.1, math.sqrt(2 * 3.2 * 0.1)),           # 0.80: the deceleration ramp
    (0.01, 0.4),                               # 0.25 -> min_rotational_vel
])
def test_spin_speed_is_sqrt_of_twice_the_acceleration_times_the_yaw_left_clamped(remaining, expected):
    v, w = _spin_speed(_server(), remaining)
    assert v == 0.0 and w == pytest.approx(expected, abs=1e-12)
    assert _spin_speed(_server(), remaining, target=-1.57)[1] == pytest.approx(-expected, abs=1e-12)


def test_spin_speed_follows_the_behavior_server_values():
    assert _spin_speed(_server(max_rotational_vel=0.5), 1.5)[1] == 0.5
    assert _spin_speed(_server(rotational_acc_lim=1.0), 0.1)[1] == pytest.approx(math.sqrt(0.2), abs=1e-12)
    assert _spin_speed(_server(min_rotational_vel=0.3), 0.01)[1] == pytest.approx(0.3)


def test_spin_succeeds_at_its_target_and_runs_cycles_at_cycle_frequency():
    s = _server()
    s.start("spin", {"target_yaw": 1.0}, 0.0, (0.0, 0.0, 3.0))
    r, cmd = s.step(0.0, (0.0, 0.0, 3.0))
    assert r.status is RUN and cmd == (0.0, 1.0)
    # between two 10 Hz cycles the published velocity stands and the pose is not read
    r, cmd = s.step(0.05, (0.0, 0.0, 3.0 + 0.99999))
    assert r.status is RUN and cmd == (0.0, 1.0)
    # across +-pi the yaw travelled keeps adding up: 3.0 -> 4.0 - 2 pi is 1.0 turned
    r, cmd = s.step(0.1, (0.0, 0.0, 4.0 - 2 * math.pi))
    assert r.status is OK and cmd == (0.0, 0.0)


def test_spin_fails_on_time_allowance_with_timeout():
    s = _server()
    s.start("spin", {"target_yaw": 1.57, "time_allowance": 1.0}, 0.0, (0.0, 0.0, 0.0))
    for k in range(11):                         # a robot that never turns: cycles at 0.0 ... 1.0 s
        r, _ = s.step(0.1 * k, (0.0, 0.0, 0.0))
        assert r.status is RUN
    r, cmd = s.step(1.1, (0.0, 0.0, 0.0))
    assert r.status is FAIL and r.error_code == SPIN_CODES["TIMEOUT"] == 701 and cmd == (0.0, 0.0)


def _corner_cell(yaw):
    """Where the rear-left footprint corner (-0.105, 0.105) lies after turning to ``yaw``."""
    c, s = math.cos(yaw), math.sin(yaw)
    return (-0.105 * c - 0.105 * s, -0.105 * s + 0.105 * c)


def test_spin_checks_ahead_as_far_as_it_has_turned_within_simulate_ahead_time():
    """spin.cpp simulates w * k / cycle_frequency for k < cycle_frequency * simulate_ahead_time,
    stopping once that reaches the yaw already turned: a lethal cell (1 cm grid) the corner meets
    at 0.6 - 0.65 rad is seen from 0.4 rad turned (0.4 + 0.2), not from 0.3 (0.3 + 0.2 < 0.6)."""
    local = _local([_corner_cell(0.65)], res=0.01)
    cost = [footprint_cost(local, (0.0, 0.0, y), FP) for y in np.arange(0.0, 0.56, 0.05)]
    assert max(cost) < LETHAL and footprint_cost(local, (0.0, 0.0, 0.6), FP) == LETHAL
    s = _server(local)
    s.start("spin", {"target_yaw": 3.0}, 0.0, (0.0, 0.0, 0.0))
    for k, yaw in enumerate((0.0, 0.1, 0.2, 0.3)):
        r, cmd = s.step(0.1 * k, (0.0, 0.0, yaw))
        assert r.status is RUN and cmd == (0.0, 1.0)
    r, cmd = s.step(0.4, (0.0, 0.0, 0.4))
    assert r.status is FAIL and r.error_code == SPIN_CODES["COLLISION_AHEAD"] and cmd == (0.0, 0.0)
    # two cycles ahead (0.2 s) see only 0.4 and 0.5 rad: the spin goes on
    s = _server(local, simulate_ahead_time=0.2)
    s.start("spin", {"target_yaw": 3.0}, 0.0, (0.0, 0.0, 0.0))
    for k, yaw in enumerate((0.0, 0.1, 0.2, 0.3, 0.4)):
        assert s.step(0.1 * k, (0.0, 0.0, yaw))[0].status is RUN
    # without collision checks nothing is refused
    s = _server(local)
    s.start("spin", {"target_yaw": 3.0, "disable_collision_checks": True}, 0.0, (0.0, 0.0, 0.0))
    for k, yaw in enumerate((0.0, 0.1, 0.2, 0.3, 0.4, 0.5)):
        assert s.step(0.1 * k, (0.0, 0.0, yaw))[0].status is RUN


# ---------------------------------------------------------------- BackUp / DriveOnHeading
def _drive(s, name, goal, distances, heading=0.0):
    s.start(name, goal, 0.0, (0.0, 0.0, heading))
    out = []
    for k, d in enumerate(distances):
        r, cmd = s.step(0.1 * k, (-d * math.cos(heading), -d * math.sin(heading), heading))
        out.append((r.status, r.error_code, cmd))
    return out


def test_backup_speed_distance_and_slow_down_to_stop():
    """0.30 m at 0.15 m/s (main's tree): -0.15 while the stopping speed sqrt(2 * 2.5 * left) is
    higher, then that speed (but never under minimum_speed 0.10), success at 0.30 m."""
    out = _drive(_server(), "backup", {"target_x": 0.30, "speed": 0.15}, [0.0, 0.29, 0.296, 0.2995, 0.30])
    assert out[0] == (RUN, 0, (-0.15, 0.0))
    assert out[1] == (RUN, 0, (-0.15, 0.0))                                      # sqrt(0.05) = 0.22
    assert out[2][2][0] == pytest.approx(-math.sqrt(5 * 0.004), abs=1e-12)      # 0.141
    assert out[3] == (RUN, 0, (-0.10, 0.0))                                      # 0.05 -> minimum_speed
    assert out[4] == (OK, 0, (0.0, 0.0))
    # the target's and the speed's signs do not matter: BackUp goes backwards
    assert _drive(_server(), "backup", {"target_x": -0.30, "speed": -0.15}, [0.0])[0] == (RUN, 0, (-0.15, 0.0))


def test_drive_on_heading_ramps_by_its_acceleration_limit_from_the_last_command():
    backup = DriveOnHeadingParams(acceleration_limit=0.5, minimum_speed=0.0)
    out = _drive(_server(backup=backup), "backup", {"target_x": 1.0, "speed": 0.15}, [0.0, 0.0, 0.0, 0.0])
    assert [o[2][0] for o in out] == pytest.approx([-0.05, -0.10, -0.15, -0.15])
    fwd = DriveOnHeadingParams(acceleration_limit=1.0, minimum_speed=0.0)
    s = _server(drive_on_heading=fwd)
    s.start("drive_on_heading", {"target_x": 1.0, "speed": 0.3}, 0.0, (0.0, 0.0, 0.0))
    vs = [s.step(0.1 * k, (0.0, 0.0, 0.0))[1][0] for k in range(4)]
    assert vs == pytest.approx([0.1, 0.2, 0.3, 0.3])


def test_drive_on_heading_refuses_mismatched_signs_and_sideways_targets():
    s = _server()
    r = s.start("drive_on_heading", {"target_x": 1.0, "speed": -0.1}, 0.0, (0.0, 0.0, 0.0))
    assert r.status is FAIL and r.error_code == DRIVE_ON_HEADING_CODES["INVALID_INPUT"] == 724
    r = s.start("backup", {"target_x": 0.3, "target_y": 0.1, "speed": 0.1}, 0.0, (0.0, 0.0, 0.0))
    assert r.status is FAIL and r.error_code == BACKUP_CODES["INVALID_INPUT"] == 713


def test_backup_stops_on_a_collision_ahead_within_simulate_ahead_time():
    """Behind the rear edge (x = -0.105): poses 0.015 m apart (0.15 m/s at 10 Hz) are checked up
    to 2 s ahead while short of the 0.30 m left; a lethal cell at x = -0.33 is met at about
    0.23 m back. Half a second ahead (0.06 m) does not reach it."""
    cell = (-0.33, 0.0)
    out = _drive(_server(_local([cell])), "backup", {"target_x": 0.30, "speed": 0.15}, [0.0])
    assert out[0] == (FAIL, BACKUP_CODES["COLLISION_AHEAD"], (0.0, 0.0))
    out = _drive(_server(_local([cell]), simulate_ahead_time=0.5), "backup", {"target_x": 0.30, "speed": 0.15},
                 [0.0, 0.1])
    assert [o[0] for o in out] == [RUN, RUN]
    out = _drive(_server(_local([(-0.33 * math.cos(2.0), -0.33 * math.sin(2.0))])), "backup",
                 {"target_x": 0.30, "speed": 0.15}, [0.0], heading=2.0)
    assert out[0][1] == BACKUP_CODES["COLLISION_AHEAD"]                 # along the heading, whatever it is


def test_backup_fails_on_time_allowance():
    out = _drive(_server(), "backup", {"target_x": 0.3, "speed": 0.15, "time_allowance": 0.5}, [0.0] * 7)
    assert [o[0] for o in out[:6]] == [RUN] * 6
    assert out[6] == (FAIL, BACKUP_CODES["TIMEOUT"], (0.0, 0.0))


def test_wait_runs_for_its_time():
    s = _server()
    s.start("wait", {"time": 0.5}, 1.0, (0.0, 0.0, 0.0))
    out = [s.step(1.0 + 0.1 * k, (0.0, 0.0, 0.0)) for k in range(6)]
    assert [r.status for r, _ in out] == [RUN] * 5 + [OK]
    assert all(cmd == (0.0, 0.0) for _, cmd in out)


def test_cancel_stops_the_behaviour():
    s = _server()
    s.start("spin", {"target_yaw": 1.0}, 0.0, (0.0, 0.0, 0.0))
    assert s.step(0.0, (0.0, 0.0, 0.0))[1] == (0.0, 1.0)
    s.cancel()
    r, cmd = s.step(0.1, (0.0, 0.0, 0.0))
    assert r.status is FAIL and cmd == (0.0, 0.0)


# ---------------------------------------------------------------- parameters
@pytest.mark.parametrize("values, words", [
    ({"min_rotational_vel": 2.0}, "min_rotational_vel"),
    ({"cycle_frequency": 0}, "cycle_frequency must be a number > 0"),
    ({"simulate_ahead_time": -1.0}, "simulate_ahead_time"),
    ({"backup": {"deceleration_limit": 2.5}}, "deceleration_limit"),
    ({"backup": {"acceleration_limit": "fast"}}, "acceleration_limit"),
])
def test_bad_behavior_server_values_name_the_key_and_range(values, words):
    with pytest.raises(ConfigError, match=words):
        BehaviorServerParams.from_mapping(values, source="f.yaml")


def test_behavior_server_values_of_a_nav2_file_reach_the_behaviours(tmp_path):
    from gpp_sim.nav.nav2_params import load_config

    p = tmp_path / "nav2.yaml"
    p.write_text("""
behavior_server:
  ros__parameters:
    local_costmap_topic: local_costmap/costmap_raw
    cycle_frequency: 20.0
    simulate_ahead_time: 0.2
    max_rotational_vel: 0.5
    rotational_acc_lim: 1.0
    behavior_plugins: ["spin", "backup", "wait"]
    spin:
      plugin: "nav2_behaviors::Spin"
    backup:
      plugin: "nav2_behaviors::BackUp"
      acceleration_limit: 0.5
      minimum_speed: 0.0
    wait:
      plugin: "nav2_behaviors::Wait"
""")
    c = load_config(p)
    assert [w["path"] for w in c.parameter_warnings] == ["behavior_server.ros__parameters.local_costmap_topic"]
    assert "ROS plumbing" in c.parameter_warnings[0]["message"]     # Spin, BackUp and Wait all modelled
    b = c.sim.navigator.behavior_server
    assert (b.cycle_frequency, b.simulate_ahead_time, b.max_rotational_vel, b.rotational_acc_lim) == (20.0, 0.2, 0.5, 1.0)
    assert b.backup == DriveOnHeadingParams(acceleration_limit=0.5, minimum_speed=0.0)
    assert b.drive_on_heading == DriveOnHeadingParams()
    assert _spin_speed(BehaviorServer(b), 1.5)[1] == 0.5
    assert _spin_speed(BehaviorServer(b), 0.1)[1] == pytest.approx(math.sqrt(0.2))
    s = BehaviorServer(b)
    assert [o[2][0] for o in _drive(s, "backup", {"target_x": 1.0, "speed": 0.15}, [0.0, 0.0])] == \
        pytest.approx([-0.025, -0.05])                                  # 0.5 m/s^2 at 20 Hz
    # simulate_ahead_time 0.2 at 20 Hz: four poses ahead, so the cell of the default test is not seen
    local = _local([(-0.33, 0.0)])
    s = BehaviorServer(b, local=local, footprint=FP)
    assert _drive(s, "backup", {"target_x": 0.3, "speed": 0.15}, [0.0])[0][0] is RUN
    s = BehaviorServer(BehaviorServerParams(), local=local, footprint=FP)
    assert _drive(s, "backup", {"target_x": 0.3, "speed": 0.15}, [0.0])[0][0] is FAIL


# ---------------------------------------------------------------- test_behaviors.cpp's DummyBehavior
class _Dummy:
    """test_behaviors.cpp's DummyBehavior: on_run accepts "Testing success" and "Testing failure
    on run"; a cycle fails unless the command is "Testing success", which succeeds 1 s in."""

    def __init__(self):
        self.cmd = (0.0, 0.0)

    def on_run(self, goal, t, pose):
        self.command, self.t0 = goal["command"], t
        if self.command in ("Testing success", "Testing failure on run"):
            return ResultStatus(BehaviorStatus.SUCCEEDED)
        return ResultStatus(BehaviorStatus.FAILED, 0, "failed")

    def on_cycle_update(self, t, pose):
        if self.command != "Testing success":
            return ResultStatus(BehaviorStatus.FAILED, 0, "failed")
        return ResultStatus(BehaviorStatus.SUCCEEDED if t - self.t0 >= 1.0 else BehaviorStatus.RUNNING)

    def stop(self):
        self.cmd = (0.0, 0.0)


def _outcome(server, command):
    """Send ``command`` and run the server's cycles until the behaviour ends: (status, elapsed)."""
    server.plugins["dummy"] = _Dummy()
    r = server.start("dummy", {"command": command}, 0.0, (0.0, 0.0, 0.0))
    t = 0.0
    while r.status is RUN:
        r, _ = server.step(t, (0.0, 0.0, 0.0))
        t += 0.05
    return r.status, server.total_elapsed_time


@pytest.mark.parametrize("commands, outcomes", [
    (["Testing success"], [OK]),                                         # testingSuccess
    (["Testing failure on run"], [FAIL]),                                # testingFailureOnRun
    (["Testing failure on init"], [FAIL]),                               # testingFailureOnInit
    (["Testing failure on run", "Testing failure on run"], [FAIL, FAIL]),  # testingSequentialFailures
])
def test_timed_behavior_outcomes_as_test_behaviors_cpp(commands, outcomes):
    s = _server()
    assert [_outcome(s, c)[0] for c in commands] == outcomes


def test_total_elapsed_time_is_positive_once_started_and_zero_when_refused():
    s = _server()
    assert _outcome(s, "Testing success")[1] > 0.0                      # ...GratherThanZeroIfStarted
    assert _outcome(s, "Testing failure on init")[1] == 0.0             # ...IsZeroIfFailureOnInit
    assert _outcome(s, "Testing failure on run")[1] == 0.0              # ...IsZeroIfFailureOnRun: fails on its first cycle


def test_flat_scenario_params_and_the_navigator_take_the_behavior_server_values(tmp_path):
    from gpp_sim.nav.checkers import ProgressChecker
    from gpp_sim.nav.navigator import Navigator
    from gpp_sim.sim import SimParams

    p = SimParams.from_mapping({"max_rotational_vel": 0.5, "simulate_ahead_time": 1.0,
                                "behavior_server": {"backup": {"minimum_speed": 0.05}}})
    b = p.navigator.behavior_server
    assert (b.max_rotational_vel, b.simulate_ahead_time, b.backup.minimum_speed) == (0.5, 1.0, 0.05)
    nav = Navigator(planner=None, controller=None, goal=(1.0, 0.0, 0.0), params=p.navigator, global_costmap=None,
                    progress=ProgressChecker((0.0, 0.0), radius=0.5, allowance=10.0), replan_distance=0.5,
                    max_replans=1, reach_m=0.2, on_event=lambda *a: None)
    assert nav.behavior_server.params is b
    assert _spin_speed(nav.behavior_server, 1.5)[1] == 0.5
