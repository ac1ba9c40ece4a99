"""Closed loop in MuJoCo: collision-free arrival on every map, determinism, failure statuses."""

from __future__ import annotations

import math
from collections import defaultdict

import numpy as np
import pytest

from gpp_sim.errors import ConfigError, InvalidPoseError
from gpp_sim.map.maps import OccupancyMap
from gpp_sim.resources import maps_dir
from gpp_sim.experiments.scenarios import load_scenarios, random_pairs
from mujoco_checks import ConstantController

from gpp_sim.nav.navigator import NavigatorParams
from gpp_sim.sim import SimParams, SimWorld, run

SCENARIOS = load_scenarios(maps_dir() / "scenarios.yaml")
GROUND_TRUTH = NavigatorParams(perception=False)  # stand-in controllers drive blind: no recoveries


@pytest.fixture(scope="module")
def worlds():
    cache: dict[str, SimWorld] = {}

    def get(path: str) -> SimWorld:
        if path not in cache:
            cache[path] = SimWorld.from_map(path)
        return cache[path]

    return get


def assert_collision_free_arrival(result, goal, params=SimParams()):
    assert result.status == "arrived", result.message
    assert result.collisions == 0
    assert result.final_position_error_m <= params.xy_goal_tolerance
    assert result.final_yaw_error_rad <= params.yaw_goal_tolerance
    assert result.min_clearance_m > 0.0
    # the recorded trajectory really ends at the goal
    t, x, y, yaw = result.trajectory[-1]
    assert math.hypot(x - goal[0], y - goal[1]) == pytest.approx(result.final_position_error_m)


def test_every_project_map_has_three_long_scenarios():
    per_map = defaultdict(list)
    for s in SCENARIOS:
        per_map[s.map].append(s)
    names = {p.rsplit("/", 1)[-1] for p in per_map}
    assert names == {"hospital.yaml", "corridors_1.yaml", "corridors_2.yaml", "small.yaml"}
    for path, scenarios in per_map.items():
        assert len(scenarios) >= 3, path
        if "small" not in path:
            assert all(math.dist(s.start[:2], s.goal[:2]) > 15.0 for s in scenarios), path


@pytest.mark.parametrize("scenario", SCENARIOS, ids=lambda s: s.id)
def test_project_scenarios_arrive_without_contact(worlds, scenario):
    result = run(worlds(scenario.map), scenario.start, scenario.goal)
    assert_collision_free_arrival(result, scenario.goal)
    # the robot drove the plan, not a shortcut through walls: travelled ~ plan length
    assert result.travelled_m == pytest.approx(result.path_length_m, rel=0.1)
    assert result.sim_time_s <= 1.5 * result.path_length_m / 0.22 + 10.0


def test_aws_hospital_random_scenarios_arrive_without_contact(extmaps):
    world = SimWorld.from_map(extmaps / "ros" / "aws_hospital" / "hospital.yaml")
    pairs = random_pairs(world.occ, 10, seed=2024, min_clearance=0.3, min_distance=5.0, costmap=world.costmap)
    for start, goal in pairs:
        result = run(world, start, goal)
        assert_collision_free_arrival(result, goal)


def test_same_scenario_and_seed_give_the_same_trajectory_bit_for_bit(worlds):
    s = next(x for x in SCENARIOS if x.id == "small-across-the-door")
    world = worlds(s.map)
    a = run(world, s.start, s.goal, params=SimParams(seed=3))
    b = run(world, s.start, s.goal, params=SimParams(seed=3))
    assert a.trajectory.shape == b.trajectory.shape
    assert np.array_equal(a.trajectory, b.trajectory)
    timing = {"wall_time_s": 0, "real_time_factor": 0, "planning_time_s": 0, "planning_time_total_s": 0}
    assert a.to_json() | timing == b.to_json() | timing


def test_control_period_must_be_a_whole_number_of_physics_steps(worlds):
    s = SCENARIOS[-1]
    with pytest.raises(ConfigError, match="whole number"):
        run(worlds(s.map), s.start, s.goal, params=SimParams(controller_frequency=30.0))


def test_start_in_a_wall_or_off_the_map_is_rejected(worlds):
    world = worlds(str(maps_dir() / "small.yaml"))
    with pytest.raises(InvalidPoseError, match="wall"):
        run(world, (4.0, 1.0, 0.0), (6.5, 4.0, 0.0))
    with pytest.raises(InvalidPoseError, match="off the map"):
        run(world, (1.0, 1.0, 0.0), (60.0, 4.0, 0.0))


def test_driving_into_a_wall_ends_as_collision(worlds, monkeypatch):
    world = worlds(str(maps_dir() / "small.yaml"))
    monkeypatch.setattr("gpp_sim.episode.make_controller", lambda name, params: ConstantController(0.22, 0.0))
    # facing the dividing wall at x = 4 from 1 m away; the goal is behind it
    result = run(world, (3.0, 1.0, 0.0), (6.5, 1.0, 0.0), params=SimParams(replan_distance=100.0, navigator=GROUND_TRUTH))
    assert result.status == "collision"
    assert result.collisions >= 1
    x = result.trajectory[-1, 1]
    assert 3.7 < x < 4.0  # stopped at the wall face (x = 3.925) minus the nose (0.038 m)


def test_a_robot_that_does_not_move_is_stuck(worlds, monkeypatch):
    world = worlds(str(maps_dir() / "small.yaml"))
    monkeypatch.setattr("gpp_sim.episode.make_controller", lambda name, params: ConstantController(0.0, 0.0))
    result = run(world, (1.0, 1.0, 0.0), (2.0, 3.0, 0.0), params=SimParams(movement_time_allowance=2.0, navigator=GROUND_TRUTH))
    assert result.status == "stuck" and 2.0 < result.sim_time_s < 2.2


def test_timeout(worlds):
    s = next(x for x in SCENARIOS if x.id == "small-back")
    result = run(worlds(s.map), s.start, s.goal, params=SimParams(max_time=5.0))
    assert result.status == "timeout"
    assert result.sim_time_s == pytest.approx(5.0, abs=0.06)
    assert result.collisions == 0


def test_unreachable_goal_is_no_plan():
    data = np.zeros((60, 100), np.int8)
    data[:, 48:52] = 100  # a wall splitting the map in two
    occ = OccupancyMap.from_array(data, resolution=0.05, source="split")
    result = run(SimWorld(occ), (1.0, 1.5, 0.0), (4.0, 1.5, 0.0))
    assert result.status == "no_plan" and result.message
    assert result.sim_time_s == 0.0


def test_wheel_odometry_localisation_arrives_close_to_the_goal(worlds):
    s = next(x for x in SCENARIOS if x.id == "small-across-the-door")
    result = run(worlds(s.map), s.start, s.goal, params=SimParams(localization="odometry"))
    assert result.status == "arrived" and result.collisions == 0
    # the goal checker saw the odometry pose; the true pose drifted a little from it
    assert result.final_position_error_m < 0.15
