"""Unknown space: Nav2's StaticLayer values in the planner's cost map, unknown specks built free in
the world, ``plan`` returning ``run``'s first plan, and a robot that finds a wall hidden in
unknown space with its lidar and replans (issue 23)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from gpp_sim.cli import main
from gpp_sim.cli.common import load_cli_config
from gpp_sim.errors import ConfigError
from gpp_sim.map.costmap import INSCRIBED, LETHAL, NO_INFORMATION, CostmapParams, static_layer
from gpp_sim.map.maps import OccupancyMap
from gpp_sim.world.scene import (WorldParams, planner_costmap, rects_mask, sim_costmap, unknown_specks,
                                 wall_rects, world_cells)

RES = 0.05
BAND = (slice(0, 70), slice(80, 86))              # unknown, x 4.0-4.3 m, y 0-3.5 m: built as a wall
CORNER = (slice(85, 95), slice(140, 150))         # an unknown region, 0.5 x 0.5 m
SPECKS = ((60, 20), (80, 60), (30, 120), (31, 121), (75, 30))   # 5 cells in 4 clusters, all in open floor
START, GOAL = (1.0, 1.0, 0.0), (6.5, 1.0, 0.0)


def unknown_grid() -> np.ndarray:
    """8 x 5 m at 0.05 m: walls round the edge, an unknown band between start and goal with a gap
    above it (y 3.5-5 m), an unknown corner region and unknown specks in open floor."""
    d = np.zeros((100, 160), np.int8)
    d[0, :] = d[-1, :] = d[:, 0] = d[:, -1] = 100
    d[BAND] = -1
    d[CORNER] = -1
    for r, c in SPECKS:
        d[r, c] = -1
    return d


@pytest.fixture(scope="module")
def unknown_map(tmp_path_factory):
    return OccupancyMap.from_array(unknown_grid(), resolution=RES).save(tmp_path_factory.mktemp("unk") / "unk.yaml")


def nav2_interpret(value: int, track: bool, unknown_value: int, lethal: int) -> int:
    """costmap_2d StaticLayer::interpretValue (trinary), its rule order as Nav2 writes it."""
    if value == unknown_value:
        return NO_INFORMATION if track else 0
    if value >= lethal:
        return LETHAL
    return 0


@pytest.mark.parametrize("track", [True, False])
@pytest.mark.parametrize("unknown_value", [-1, 255, 0, 50])
@pytest.mark.parametrize("lethal", [100, 40])
def test_static_layer_is_nav2s_interpret_value_for_every_byte(track, unknown_value, lethal):
    data = np.arange(256, dtype=np.uint8).view(np.int8).reshape(16, 16)
    params = CostmapParams(track_unknown_space=track, unknown_cost_value=unknown_value, lethal_cost_threshold=lethal)
    want = [nav2_interpret(v, track, unknown_value & 0xFF, lethal) for v in range(256)]
    assert static_layer(data, params).ravel().tolist() == want


def test_unknown_cost_value_is_read_from_the_cost_map_node_and_range_checked(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("global_costmap:\n  global_costmap:\n    ros__parameters:\n      unknown_cost_value: 50\n")
    assert load_cli_config(str(f)).global_costmap.unknown_cost_value == 50
    with pytest.raises(ConfigError, match="unknown_cost_value must be in -1..255"):
        CostmapParams(unknown_cost_value=256)


def test_unknown_specks_by_area_and_free_surroundings():
    """Oracle: the clusters placed by hand, each with the reason it is or is not a speck."""
    d = np.zeros((40, 40), np.int8)
    d[5, 5] = -1                          # speck: one cell, free all round
    d[5, 20:22] = -1                      # speck: two cells (0.005 m^2)
    d[20:23, 5:7] = -1                    # 6 cells = 0.015 m^2 > 0.01: not a speck
    d[20, 20] = -1
    d[20, 21] = 100                       # touches an occupied cell: not a speck
    d[30, 30] = -1
    d[33, 30] = -1                        # two singletons 3 cells apart, inside each other's 4-cell ring
    d[12, 0] = -1                         # on the map edge: its ring leaves the map
    occ = OccupancyMap.from_array(d, resolution=RES)
    want = np.zeros(d.shape, bool)
    want[5, 5] = want[5, 20] = want[5, 21] = True
    assert (unknown_specks(occ) == want).all()
    # a smaller clearance (2 cells) lets the two singletons 3 cells apart through
    near = unknown_specks(occ, WorldParams(unknown_speck_clearance=0.1))
    assert near[30, 30] and near[33, 30]
    assert not unknown_specks(occ, WorldParams(unknown_speck_max_area=0.0)).any()
    assert not unknown_specks(occ, WorldParams(unknown="free")).any()     # every unknown cell is free there


def test_world_builds_specks_free_and_regions_as_walls_while_the_planner_keeps_nav2s_values(unknown_map):
    occ = OccupancyMap.load(unknown_map)
    wp, cp = WorldParams(), CostmapParams()
    rects = wall_rects(occ, wp, cp)
    solid = rects_mask(rects, occ.data.shape)
    truth, planner = sim_costmap(occ, wp, cp, rects=rects), planner_costmap(occ, wp, cp, rects=rects)
    for r, c in SPECKS:
        assert not solid[r, c] and truth.cost[r, c] < INSCRIBED        # built free, and the truth says so
        assert planner.cost[r, c] == NO_INFORMATION                     # the planner keeps Nav2's value
    assert solid[BAND].all() and solid[CORNER].all()
    assert (truth.cost[BAND] == LETHAL).all()
    assert (planner.cost[40:60, 81:85] == NO_INFORMATION).all()         # the band's inside, far from known walls
    # without track_unknown_space the unknown cells are FREE to the planner: nothing inflates them
    free = planner_costmap(occ, wp, CostmapParams(track_unknown_space=False), rects=rects)
    assert (free.cost[40:60, 81:85] == 0).all() and free.cost[SPECKS[0]] == 0
    cells = world_cells(occ, wp, cp, rects=rects)
    assert (cells["unknown_cells"], cells["unknown_specks_cells"], cells["unknown_specks_clusters"]) == (525, 5, 4)
    assert cells["unknown_built_wall"] == 520 and cells["unknown_built_free"] == 5


def test_planner_costmap_is_the_truth_on_a_map_without_unknown_cells():
    d = unknown_grid()
    d[d == -1] = 100
    occ = OccupancyMap.from_array(d, resolution=RES)
    assert np.array_equal(planner_costmap(occ).cost, sim_costmap(occ).cost)


def _plan_json(tmp_path, map_path, params_text: str) -> dict:
    pf = tmp_path / "p.yaml"
    pf.write_text(params_text)
    out = tmp_path / "plan.json"
    assert main(["plan", "--map", str(map_path), "--start", *map(str, START), "--goal", *map(str, GOAL),
                 "--params", str(pf), "--json", str(out)]) == 0
    return json.loads(out.read_text())


@pytest.mark.parametrize("perception", [True, False])
def test_plan_returns_runs_first_plan_exactly(tmp_path, unknown_map, perception):
    """``gpp-sim plan`` and the closed loop's first plan (after the start pose's scan) are the same
    poses; with perception the plan crosses the unknown band (Nav2's allow_unknown), in the
    ground-truth loop it takes the gap above it."""
    from gpp_sim.episode import setup
    from gpp_sim.experiments.scenarios import Scenario

    text = f"perception: {str(perception).lower()}\n"
    doc = _plan_json(tmp_path, unknown_map, text)
    (tmp_path / "p.yaml").write_text(text)
    config = load_cli_config(str(tmp_path / "p.yaml"))
    run = setup(Scenario("unk", str(unknown_map), START, GOAL), config)
    episode = run.episode()
    episode.reset(START, GOAL)
    assert np.array_equal(np.asarray(episode.navigator.poses), np.asarray(doc["poses"]))
    f = run.world.occ.frame
    in_band = [80 <= f.world_to_cell(x, y)[1] < 86 and f.world_to_cell(x, y)[0] < 70 for x, y, _ in doc["poses"]]
    assert any(in_band) == perception


def test_robot_planning_through_unknown_finds_the_wall_with_its_lidar_and_replans(tmp_path, unknown_map):
    out = tmp_path / "run.json"
    assert main(["run", "--map", str(unknown_map), "--start", *map(str, START), "--goal", *map(str, GOAL),
                 "--json", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert doc["status"] == "arrived" and doc["collisions"] == 0
    assert doc["replans"] >= 1
    assert doc["travelled_m"] > 7.5          # round the band through the gap (straight across: 5.5 m)
    assert doc["world"]["unknown_specks_cells"] == 5 and doc["world"]["unknown_built_wall"] == 520


@pytest.mark.parametrize("option, value, needle", [
    ("unknown_speck_max_area", "-1.0", "unknown_speck_max_area must be a number >= 0"),
    ("unknown_speck_max_area", "500.0", "unknown_speck_max_area 500 m^2 is out of range for"),
    ("unknown_speck_clearance", "9.0", "unknown_speck_clearance 9 m is out of range for"),
])
def test_speck_rule_parameter_out_of_range_exits_2_naming_it(tmp_path, capsys, unknown_map, option, value, needle):
    pf = tmp_path / "p.yaml"
    pf.write_text(f"{option}: {value}\n")
    for cmd in (["plan", "--start", "1", "1", "--goal", "2", "2"], ["info"]):
        assert main([*cmd, "--map", str(unknown_map), "--params", str(pf)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and needle in err[0]
        if "out of range" in needle:
            assert "give a value from 0 to" in err[0]


def test_info_reports_what_the_planner_sees_and_what_the_world_builds(capsys, unknown_map):
    assert main(["info", "--map", str(unknown_map), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    n = 100 * 160
    assert doc["unknown"] == pytest.approx(525 / n)                         # map_server's fractions kept
    assert doc["world"]["unknown_specks_cells"] == 5 and doc["world"]["unknown_specks_clusters"] == 4
    assert doc["world"]["costmap"]["no_information"] == 0.0                  # the truth has no unknown cell
    occ = OccupancyMap.load(unknown_map)
    planner = planner_costmap(occ)
    assert doc["planner"]["costmap"]["no_information"] == pytest.approx(np.count_nonzero(planner.cost == 255) / n)
    assert doc["planner"]["perception"] is True and doc["planner"]["allow_unknown"] is True
