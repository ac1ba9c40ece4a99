"""One parameter tree (issue 21): every leaf of a Nav2 file used or reported, parts by namespace,
cost-map layers as Nav2 loads them, types and ranges, the run / info contract."""

from __future__ import annotations

import json
import textwrap
import warnings
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import yaml

from gpp_sim.cli import main
from gpp_sim.config import ParameterWarning
from gpp_sim.map.costmap import LETHAL, CostmapParams, Costmap
from gpp_sim.map.grid import GridFrame
from gpp_sim.nav.layers import GlobalCostmap, LayeredCostmapParams
from gpp_sim.world.lidar import LidarScan
from gpp_sim.nav.param_tree import config_from_mapping, flat_values, load_config
from gpp_sim.sim import Costmaps

MAIN_FILE = Path("../shared/anchors/nav2/nav2_bringup/params/nav2_params.yaml")


def _write(tmp_path, text: str, name: str = "p.yaml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


@pytest.fixture()
def nav2_dir(extmaps):
    return extmaps / "nav2_params"


@pytest.fixture()
def main_file(root):
    path = root / MAIN_FILE
    if not path.exists():
        pytest.skip(f"Nav2 main's bringup file {path} is absent (it lives beside the repository as ../shared/anchors)")
    return path


def _leaves(node, prefix=""):
    """Every leaf of a YAML tree by dotted path (a list is one leaf, as a ROS parameter)."""
    if isinstance(node, dict) and node:
        for k, v in node.items():
            yield from _leaves(v, f"{prefix}.{k}" if prefix else str(k))
    else:
        yield prefix, node


def _quiet_load(path):
    with pytest.warns(ParameterWarning):
        return load_config(path)


def _assert_every_leaf_accounted_for(path):
    c = _quiet_load(path)
    covers = [w["path"] for w in c.parameter_warnings]
    missing = [p for p, _ in _leaves(yaml.safe_load(path.read_text()))
               if p not in c.config and not any(p == w or p.startswith(w + ".") for w in covers)]
    assert not missing, missing[:10]
    # the leaves read carry the value the file gives (a clamped one says so in its warning; under a
    # plugin that is not available, config holds the values of what runs in its place)
    clamped = {w["path"] for w in c.parameter_warnings if "clamped" in w["message"]}
    doc = dict(_leaves(yaml.safe_load(path.read_text())))
    for p, v in c.config.items():
        if p in doc and p not in clamped and not any(p.startswith(w + ".") for w in covers):
            assert v == doc[p] or (isinstance(v, float) and v == float(doc[p])), p
    return c


def test_every_leaf_of_the_humble_file_is_used_or_reported(nav2_dir):
    c = _assert_every_leaf_accounted_for(nav2_dir / "nav2_params_humble.yaml")
    cfg = c.config
    assert cfg["global_costmap.global_costmap.ros__parameters.robot_radius"] == 0.22
    assert cfg["global_costmap.global_costmap.ros__parameters.update_frequency"] == 1.0
    assert cfg["local_costmap.local_costmap.ros__parameters.voxel_layer.scan.obstacle_max_range"] == 2.5
    assert cfg["planner_server.ros__parameters.GridBased.tolerance"] == 0.5
    assert cfg["behavior_server.ros__parameters.max_rotational_vel"] == 1.0
    assert c.planner.name == "navfn" and c.planner.tolerance == 0.5
    assert (c.goal_checker.xy_goal_tolerance, c.sim.xy_goal_tolerance) == (0.25, 0.25)
    # Humble's FollowPath is DWB: it runs, with its own keys (RotateToGoal's tolerance from FollowPath)
    assert c.controller.name == "dwb" and c.controller.plugin == "dwb_core::DWBLocalPlanner"
    assert c.controller.params.kinematics.max_vel_x == 0.22 and c.controller.params.xy_goal_tolerance == 0.25
    assert cfg["controller_server.ros__parameters.FollowPath.max_vel_x"] == 0.22          # clamped, as used
    assert cfg["controller_server.ros__parameters.FollowPath.critics"][0] == "RotateToGoal"
    # nodes the project does not model: one warning each, by the node's own path
    paths = [w["path"] for w in c.parameter_warnings]
    for node in ("amcl", "map_server", "smoother_server", "waypoint_follower"):
        assert paths.count(node) == 1 and not any(p.startswith(node + ".") for p in paths)
    # the velocity smoother is modelled: the file's limits reach the loop
    vs = c.sim.velocity_smoother
    assert (vs.max_velocity, vs.min_velocity, vs.max_accel, vs.max_decel) == (
        (0.26, 0.0, 1.0), (-0.26, 0.0, -1.0), (2.5, 0.0, 3.2), (-2.5, 0.0, -3.2))
    assert vs.feedback == "OPEN_LOOP" and c.config["velocity_smoother.ros__parameters.max_velocity"] == [0.26, 0.0, 1.0]
    # the local cost map's static_layer is not in its plugins: not run, reported as such
    static = [w for w in c.parameter_warnings if w["path"] == "local_costmap.local_costmap.ros__parameters.static_layer"]
    assert len(static) == 1 and "not listed" in static[0]["message"]
    assert c.sim.local_costmap.layers == ("obstacle", "inflation")
    assert c.sim.global_costmap.layers == ("static", "obstacle", "inflation")
    # FollowPath is DWB and runs: no fallback warning, its speeds clamped with a warning each
    fp = "controller_server.ros__parameters.FollowPath"
    assert not [w for w in c.parameter_warnings if w["path"] == fp]
    clamped = {w["path"] for w in c.parameter_warnings if "clamped" in w["message"]}
    assert {f"{fp}.max_vel_x", f"{fp}.max_speed_xy"} <= clamped


def test_every_leaf_of_nav2_mains_bringup_file_is_used_or_reported(main_file):
    c = _assert_every_leaf_accounted_for(main_file)
    assert c.local_costmap.inflation_radius == 0.70 and c.global_costmap.inflation_radius == 0.7
    assert c.config["local_costmap.local_costmap.ros__parameters.inflation_layer.inflation_radius"] == 0.70
    voxel = [w for w in c.parameter_warnings
             if w["path"] == "local_costmap.local_costmap.ros__parameters.voxel_layer.plugin"]
    assert "read as an ObstacleLayer" in voxel[0]["message"] and "one height" in voxel[0]["message"]
    # main's FollowPath is MPPI and runs, its namespaces read; speeds clamped to the Burger, as used
    fp = "controller_server.ros__parameters.FollowPath"
    assert c.controller.name == "mppi" and c.controller.params.vx_max == 0.22
    assert c.config[f"{fp}.vx_max"] == 0.22 and c.config[f"{fp}.batch_size"] == c.controller.params.batch_size
    assert c.config[f"{fp}.CostCritic.cost_weight"] == c.controller.params.CostCritic.cost_weight
    assert not [w for w in c.parameter_warnings if w["path"] == fp]


def test_no_file_gives_the_defaults_under_the_bringup_files_paths(main_file):
    c = load_config(None)
    assert c.parameter_warnings == ()
    cfg = c.config
    assert cfg["controller_server.ros__parameters.FollowPath.desired_linear_vel"] == 0.22
    assert cfg["controller_server.ros__parameters.FollowPath.use_collision_detection"] is True
    assert cfg["global_costmap.global_costmap.ros__parameters.update_frequency"] == 1.0
    assert cfg["local_costmap.local_costmap.ros__parameters.update_frequency"] == 5.0
    assert cfg["global_costmap.global_costmap.ros__parameters.obstacle_layer.scan.raytrace_max_range"] == 3.0
    assert cfg["behavior_server.ros__parameters.min_rotational_vel"] == 0.4
    assert cfg["controller_server.ros__parameters.general_goal_checker.xy_goal_tolerance"] == 0.05
    # every path outside the project's own gpp_sim node is one of the bringup file's nodes
    nodes = set(yaml.safe_load(main_file.read_text()))
    assert {p.split(".")[0] for p in cfg} - {"gpp_sim"} <= nodes
    assert all(".ros__parameters." in p for p in cfg)


def test_behavior_server_values_land_in_the_behaviour_params(tmp_path):
    path = _write(tmp_path, """
        behavior_server:
          ros__parameters:
            max_rotational_vel: 0.8
            min_rotational_vel: 0.3
    """)
    c = load_config(path)
    bs = c.sim.navigator.behavior_server
    assert (bs.max_rotational_vel, bs.min_rotational_vel) == (0.8, 0.3)
    assert c.config["behavior_server.ros__parameters.max_rotational_vel"] == 0.8
    assert c.parameter_warnings == ()


def test_inf_is_valid_is_read_per_cost_map_source(tmp_path):
    path = _write(tmp_path, """
        local_costmap:
          local_costmap:
            ros__parameters:
              plugins: ["voxel_layer", "inflation_layer"]
              voxel_layer:
                plugin: "nav2_costmap_2d::VoxelLayer"
                observation_sources: scan
                scan:
                  data_type: "LaserScan"
                  inf_is_valid: true
              inflation_layer:
                plugin: "nav2_costmap_2d::InflationLayer"
    """)
    c = load_config(path)
    assert c.sim.local_costmap.obstacle_layer.inf_is_valid is True
    assert c.sim.global_costmap.obstacle_layer.inf_is_valid is False       # Nav2's default
    assert c.config["local_costmap.local_costmap.ros__parameters.voxel_layer.scan.inf_is_valid"] is True
    assert not [w for w in c.parameter_warnings if w["path"].endswith("inf_is_valid")]


def _fake_world():
    static = np.zeros((60, 60), np.uint8)
    static[0, :] = LETHAL
    frame = GridFrame(60, 60, 0.05)
    params = CostmapParams()
    from gpp_sim.map.costmap import inflate

    cm = Costmap(inflate(static, 0.05, params), frame, params)
    fp = ((-0.1, -0.1), (-0.1, 0.1), (0.05, 0.1), (0.05, -0.1))
    # a map without unknown cells: the planner's cost map is the truth
    return SimpleNamespace(costmap=cm, static_layer=static, planner_costmap=cm, planner_static_layer=static,
                           drive=SimpleNamespace(footprint=fp), footprint=np.asarray(fp, dtype=np.float64))


@pytest.mark.parametrize("frequency,expected", [(1.0, 10), (2.0, 20), (0.5, 5)])
def test_global_update_frequency_sets_the_global_updates_rate(tmp_path, frequency, expected):
    path = _write(tmp_path, f"""
        global_costmap:
          global_costmap:
            ros__parameters:
              update_frequency: {frequency}
    """)
    c = load_config(path)
    assert c.sim.global_costmap.update_frequency == frequency
    maps = Costmaps(_fake_world(), c.sim)
    for k in range(200):                      # 10 s at the 20 Hz control rate, a 5 Hz scan every 4th period
        t = 0.05 * k
        if k % 4 == 0:
            maps.add_scan(LidarScan(t, np.array([0.0]), np.array([0.5]), np.array([1.5, 1.5, 0.18]), np.eye(3)))
        maps.update(t, (1.5, 1.5, 0.0))
    assert maps.global_cm.updates == expected
    assert maps.local.updates == 50           # local 5 Hz, unchanged


@pytest.mark.parametrize("text,needle", [
    ("""
     global_costmap:
       global_costmap:
         ros__parameters:
           plugins: ["inflation_layer"]
           inflation_layer:
             plugin: "nav2_costmap_2d::InflationLayer"
             inflation_radius: big
     """, "global_costmap.global_costmap.ros__parameters.inflation_layer.inflation_radius: expected a number, "
          "got a string ('big')"),
    ("global_costmap:\n  global_costmap:\n    ros__parameters:\n      robot_radius: -1\n",
     "global_costmap.global_costmap.ros__parameters.robot_radius: robot_radius must be a finite number >= 0 m, got -1"),
    ("local_costmap:\n  local_costmap:\n    ros__parameters:\n      update_frequency: 0\n",
     "local_costmap.local_costmap.ros__parameters.update_frequency: cost map: update_frequency must be a number > 0, "
     "got 0.0"),
    ("""
     global_costmap:
       global_costmap:
         ros__parameters:
           plugins: ["obstacle_layer"]
           obstacle_layer:
             plugin: "nav2_costmap_2d::ObstacleLayer"
             observation_sources: scan
             scan: {obstacle_max_range: -2.0}
     """, "global_costmap.global_costmap.ros__parameters.obstacle_layer.scan.obstacle_max_range: obstacle layer: "
          "obstacle_max_range must be a number > 0, got -2.0"),
    ("behavior_server:\n  ros__parameters:\n    max_rotational_vel: -1.0\n",
     "behavior_server.ros__parameters.max_rotational_vel: behavior_server.max_rotational_vel must be a number > 0, "
     "got -1.0"),
    ("""
     controller_server:
       ros__parameters:
         goal_checker_plugins: ["goal_checker"]
         goal_checker:
           plugin: "nav2_controller::SimpleGoalChecker"
           stateful: "yes"
     """, "controller_server.ros__parameters.goal_checker.stateful: expected true or false, got a string ('yes')"),
    ("inflation_radius: [1, 2]\n", "inflation_radius: expected a number, got a list"),
    ("- inflation_radius: 0.3\n", "a parameter file must be a mapping"),
    ("""
     planner_server:
       ros__parameters:
         planner_plugins: ["GridBased"]
         GridBased:
           tolerance: 0.5
     """, "planner_server.ros__parameters.GridBased: plugin block has no 'plugin:' key"),
])
def test_bad_values_in_modelled_parts_exit_2_naming_path_value_and_range(tmp_path, capsys, text, needle):
    path = _write(tmp_path, text)
    assert main(["info", "--map", "small", "--params", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and needle in err and str(path) in err and "Traceback" not in err


def test_unmodelled_nodes_are_never_type_checked(tmp_path):
    path = _write(tmp_path, """
        docking_server:
          ros__parameters:
            controller_frequency: $(find-pkg-share opennav_docking)
        global_costmap:
          global_costmap:
            ros__parameters:
              robot_radius: 0.2
    """)
    with pytest.warns(ParameterWarning, match="docking_server: node not modelled"):
        c = load_config(path)
    assert c.global_costmap.robot_radius == 0.2 and c.sim.controller_frequency == 20.0


@pytest.mark.parametrize("block,path,needles", [
    ("""
     global_costmap:
       global_costmap:
         ros__parameters:
           plugins: ["static_layer", "denoise_layer", "inflation_layer"]
           denoise_layer: {plugin: "nav2_costmap_2d::DenoiseLayer"}
     """, "global_costmap.global_costmap.ros__parameters.denoise_layer",
     ("nav2_costmap_2d::DenoiseLayer", "runs without it")),
    ("""
     planner_server:
       ros__parameters:
         planner_plugins: ["GridBased"]
         GridBased:
           plugin: "nav2_smac_planner/SmacPlannerHybrid"
           tolerance: 0.25
     """, "planner_server.ros__parameters.GridBased",
     ("nav2_smac_planner/SmacPlannerHybrid", "the project's default planner (gpp) runs instead")),
    ("""
     controller_server:
       ros__parameters:
         controller_plugins: ["FollowPath"]
         FollowPath: {plugin: "teb_local_planner::TebLocalPlannerROS", max_vel_x: 0.26}
     """, "controller_server.ros__parameters.FollowPath",
     ("teb_local_planner::TebLocalPlannerROS", "Regulated Pure Pursuit with the Burger's defaults runs instead")),
])
def test_an_unknown_plugin_type_warns_naming_it_and_what_runs_instead(tmp_path, block, path, needles):
    with pytest.warns(ParameterWarning) as caught:
        c = load_config(_write(tmp_path, block))
    hits = [w["message"] for w in c.parameter_warnings if w["path"] == path]
    assert len(hits) == 1 and all(n in hits[0] for n in needles), c.parameter_warnings
    assert any(path in str(w.message) for w in caught)
    assert c.planner.name == "gpp" and c.planner.tolerance == 0.0 and c.controller.name == "regulated_pure_pursuit"


def test_a_behaviour_tree_other_than_the_default_warns_that_the_default_runs(tmp_path):
    custom = _write(tmp_path, "bt_navigator:\n  ros__parameters:\n    default_nav_to_pose_bt_xml: /x/my_tree.xml\n")
    with pytest.warns(ParameterWarning, match=r"bt_navigator.ros__parameters.default_nav_to_pose_bt_xml: /x/my_tree.xml "
                                              r"is not the default tree; the default tree"):
        load_config(custom)
    same = _write(tmp_path, "bt_navigator:\n  ros__parameters:\n    default_nav_to_pose_bt_xml: "
                            "/opt/nav2_bt_navigator/behavior_trees/navigate_to_pose_w_replanning_and_recovery.xml\n",
                  "same.yaml")
    c = load_config(same)
    assert c.parameter_warnings == ()


def test_a_layer_runs_only_when_its_cost_maps_plugins_list_it(tmp_path):
    path = _write(tmp_path, """
        global_costmap:
          global_costmap:
            ros__parameters:
              plugins: ["static_layer", "inflation_layer"]
              obstacle_layer:
                plugin: "nav2_costmap_2d::ObstacleLayer"
                observation_sources: scan
                scan: {obstacle_max_range: 1.0}
        local_costmap:
          local_costmap:
            ros__parameters:
              plugins: ["static_layer", "obstacle_layer"]
              static_layer: {plugin: "nav2_costmap_2d::StaticLayer"}
              obstacle_layer:
                plugin: "nav2_costmap_2d::ObstacleLayer"
                enabled: false
    """)
    with pytest.warns(ParameterWarning):
        c = load_config(path)
    g, loc = c.sim.global_costmap, c.sim.local_costmap
    assert g.layers == ("static", "inflation") and not g.runs("obstacle")
    assert g.obstacle_layer.obstacle_max_range == 2.5          # the unlisted block is not read
    assert loc.layers == ("obstacle",) and not loc.runs("obstacle") and not loc.runs("inflation")
    msgs = {w["path"]: w["message"] for w in c.parameter_warnings}
    assert "not listed" in msgs["global_costmap.global_costmap.ros__parameters.obstacle_layer"]
    assert "not simulated" in msgs["local_costmap.local_costmap.ros__parameters.static_layer"]
    # and the loop's global cost map then marks nothing
    static = np.zeros((40, 40), np.uint8)
    frame = GridFrame(40, 40, 0.05)
    gcm = GlobalCostmap(static, frame, CostmapParams(), g)
    scan = LidarScan(0.0, np.array([0.0]), np.array([0.5]), np.array([0.5, 0.5, 0.18]), np.eye(3))
    assert gcm.update([scan]) is False and not (gcm.cost == LETHAL).any()
    on = GlobalCostmap(static, frame, CostmapParams(), LayeredCostmapParams())
    assert on.update([scan]) is True and (on.cost == LETHAL).sum() == 1


def test_rpp_speeds_are_clamped_to_the_burger_and_say_so(nav2_dir):
    with pytest.warns(ParameterWarning):
        c = load_config(nav2_dir / "rpp_readme_controller_server.yaml")
    rpp = c.controller.params
    assert rpp.desired_linear_vel == 0.22 and rpp.regulated_linear_scaling_min_speed == 0.22
    assert (rpp.lookahead_dist, rpp.max_robot_pose_search_dist, rpp.inflation_cost_scaling_factor) == (0.6, 10.0, 3.0)
    path = "controller_server.ros__parameters.FollowPath.desired_linear_vel"
    assert c.config[path] == 0.22
    msg = [w["message"] for w in c.parameter_warnings if w["path"] == path][0]
    assert "0.5 m/s is beyond the TurtleBot3 Burger's 0.22 m/s; clamped to 0.22" == msg
    assert c.sim.navigator.use_collision_detection is True
    assert c.config["controller_server.ros__parameters.FollowPath.max_allowed_time_to_collision_up_to_carrot"] == 1.0


NAMESPACED = """
    global_costmap:
      global_costmap:
        ros__parameters:
          robot_radius: 0.105
          plugins: ["static_layer", "inflation_layer"]
          static_layer: {plugin: "nav2_costmap_2d::StaticLayer"}
          inflation_layer:
            plugin: "nav2_costmap_2d::InflationLayer"
            inflation_radius: 0.3
            cost_scaling_factor: 10.0
    local_costmap:
      local_costmap:
        ros__parameters:
          robot_radius: 0.3
          plugins: ["inflation_layer"]
          inflation_layer:
            plugin: "nav2_costmap_2d::InflationLayer"
            inflation_radius: 1.0
"""


def test_each_cost_map_keeps_its_own_values(tmp_path, capsys):
    nested = _write(tmp_path, NAMESPACED)
    flat = _write(tmp_path, "robot_radius: 0.105\ninflation_radius: 0.3\ncost_scaling_factor: 10.0\n", "flat.yaml")
    assert main(["info", "--map", "small", "--params", str(nested), "--json"]) == 0
    a = json.loads(capsys.readouterr().out)
    assert main(["info", "--map", "small", "--params", str(flat), "--json"]) == 0
    b = json.loads(capsys.readouterr().out)
    assert a["costmap"] == b["costmap"]
    assert flat_values(nested)["inflation_radius"] == 0.3
    c = load_config(nested)
    assert (c.local_costmap.inflation_radius, c.local_costmap.robot_radius) == (1.0, 0.3)
    assert c.sim.local_costmap_costs == c.local_costmap and c.global_costmap.inflation_radius == 0.3
    assert "global cost map robot_radius 0.105 m" in a["footprints"]["planner"]
    assert "local cost map robot_radius 0.3 m" in a["footprints"]["controller"]
    assert a["config"]["local_costmap.local_costmap.ros__parameters.robot_radius"] == 0.3


def test_typo_is_warned_with_its_path_and_the_close_name(tmp_path, capsys):
    path = _write(tmp_path, NAMESPACED.replace("inflation_radius: 0.3", "inflaton_radius: 1.5"))
    assert main(["info", "--map", "small", "--params", str(path)]) == 0
    err = capsys.readouterr().err
    assert ("global_costmap.global_costmap.ros__parameters.inflation_layer.inflaton_radius: unknown parameter, "
            "ignored (did you mean inflation_radius?)") in err
    flat = _write(tmp_path, "inflaton_radius: 1.5\n", "flat.yaml")
    assert main(["info", "--map", "small", "--params", str(flat)]) == 0
    assert "inflaton_radius: unknown parameter, ignored (did you mean inflation_radius?)" in capsys.readouterr().err


def test_flat_keys_reach_every_part_that_has_them_and_are_recorded_by_path():
    c = load_config(None, defaults={"inflation_radius": 0.3, "desired_linear_vel": 0.2, "xy_goal_tolerance": 0.1,
                                    "planner": "wavefront", "wall_height": 0.7, "max_replans": 3,
                                    "obstacle_max_range": 2.0})
    assert c.global_costmap.inflation_radius == 0.3 and c.local_costmap.inflation_radius == 0.3
    assert c.controller.params.desired_linear_vel == 0.2
    assert c.goal_checker.xy_goal_tolerance == 0.1 and c.sim.xy_goal_tolerance == 0.1
    assert c.planner.name == "wavefront" and c.sim.planner == "wavefront"
    assert c.world.wall_height == 0.7 and c.replan.max_replans == 3 and c.sim.max_replans == 3
    assert c.sim.global_costmap.obstacle_layer.obstacle_max_range == 2.0 == \
        c.sim.local_costmap.obstacle_layer.obstacle_max_range
    assert c.given("global_costmap", "inflation_radius") and not c.given("global_costmap", "robot_radius")
    assert c.config["global_costmap.global_costmap.ros__parameters.inflation_layer.inflation_radius"] == 0.3
    assert c.config["gpp_sim.ros__parameters.wall_height"] == 0.7


def test_a_value_given_twice_reports_the_one_replaced(tmp_path):
    path = _write(tmp_path, "global_costmap:\n  global_costmap:\n    ros__parameters:\n      robot_radius: 0.2\n")
    with pytest.warns(ParameterWarning, match="robot_radius: replaced by options: robot_radius"):
        c = load_config(path, overrides={"robot_radius": 0.15})
    assert c.global_costmap.robot_radius == 0.15


def test_scenario_params_give_config_and_warnings_to_batch_rows():
    with pytest.warns(ParameterWarning, match="no_such_key: unknown parameter"):
        c = config_from_mapping({"no_such_key": 1, "inflation_radius": 0.4}, source="scenario s params")
    assert c.parameter_warnings == ({"path": "no_such_key", "message": "unknown parameter, ignored"},)
    assert c.config["local_costmap.local_costmap.ros__parameters.inflation_layer.inflation_radius"] == 0.4


def test_did_you_mean_for_planner_and_map_names(capsys):
    assert main(["plan", "--map", "small", "--start", "1", "1", "--goal", "6.5", "4", "--planner", "gppp"]) == 2
    assert "did you mean gpp?" in capsys.readouterr().err
    assert main(["plan", "--map", "hospitl", "--start", "1", "1", "--goal", "6.5", "4"]) == 2
    err = capsys.readouterr().err
    assert "map file not found" in err and "did you mean hospital?" in err


def _split_map(tmp_path):
    from gpp_sim.map.maps import OccupancyMap

    data = np.zeros((60, 100), np.int8)
    data[:, 48:52] = 100                  # a wall across: no plan, so the run ends at once
    return OccupancyMap.from_array(data, resolution=0.05).save(tmp_path / "split.yaml")


def test_run_json_and_batch_rows_carry_config_and_parameter_warnings(tmp_path, capsys):
    from gpp_sim.experiments.batch import run_scenario
    from gpp_sim.experiments.scenarios import Scenario

    split = _split_map(tmp_path)
    params = _write(tmp_path, """
        global_costmap:
          global_costmap:
            ros__parameters:
              update_frequency: 2.0
              not_a_key: 1
    """)
    out = tmp_path / "r.json"
    assert main(["run", "--map", str(split), "--start", "1", "1.5", "0", "--goal", "4", "1.5", "0",
                 "--params", str(params), "--json", str(out)]) == 1
    doc = json.loads(out.read_text())
    assert doc["status"] == "no_plan"
    assert doc["config"]["global_costmap.global_costmap.ros__parameters.update_frequency"] == 2.0
    assert doc["parameter_warnings"] == [{"path": "global_costmap.global_costmap.ros__parameters.not_a_key",
                                          "message": "unknown parameter, ignored"}]
    capsys.readouterr()
    row = run_scenario(Scenario("s", str(split), (1.0, 1.5, 0.0), (4.0, 1.5, 0.0), "gpp",
                                {"update_frequency": 2.0, "not_a_key": 1}))
    err = [line for line in capsys.readouterr().err.splitlines() if "not_a_key" in line]
    assert len(err) == 1 and "unknown parameter" in err[0]     # a batch worker's warning: one line
    assert row["status"] == "no_plan"
    assert row["config"]["global_costmap.global_costmap.ros__parameters.update_frequency"] == 2.0
    assert row["parameter_warnings"] == [{"path": "not_a_key", "message": "unknown parameter, ignored"}]


def test_a_part_declared_once_is_filled_recorded_and_its_other_keys_reported():
    """The declaration contract other parts wire in by: a node-level source and a plugin chosen
    by type from a list; the reader fills the dataclass, records used leaves, reports the rest."""
    from dataclasses import dataclass

    from gpp_sim.nav.param_tree import Part, Source, clamp

    @dataclass(frozen=True)
    class Spinning:
        cycle_frequency: float = 10.0
        simulate_ahead_time: float = 2.0

    @dataclass(frozen=True)
    class Backing:
        minimum_speed: float = 0.1
        acceleration_limit: float = 2.5

    extra = (Part("spinning", Spinning, (Source("demo_server"),),
                  rules=(clamp("cycle_frequency", 20.0, "Hz", "controller"),)),
             Part("backing", Backing, (Source("demo_server", "backup", ("demo_plugins",),
                                              {"BackUp": "backup"}, by_type=True),)))
    doc = {"demo_server": {"ros__parameters": {
        "cycle_frequency": 50.0, "demo_plugins": ["spin", "backup"],
        "spin": {"plugin": "demo::Spin"},
        "backup": {"plugin": "demo::BackUp", "minimum_speed": 0.05, "odd": 1}}}}
    with pytest.warns(ParameterWarning):
        c = config_from_mapping(doc, extra_parts=extra)
    base = "demo_server.ros__parameters"
    assert c.parts["spinning"] == Spinning(cycle_frequency=20.0) and c.parts["backing"] == Backing(minimum_speed=0.05)
    assert c.config[f"{base}.cycle_frequency"] == 20.0 and c.config[f"{base}.simulate_ahead_time"] == 2.0
    assert c.config[f"{base}.backup.minimum_speed"] == 0.05 and c.config[f"{base}.backup.plugin"] == \
        "demo::BackUp"
    msgs = {w["path"]: w["message"] for w in c.parameter_warnings}
    assert msgs[f"{base}.cycle_frequency"] == "50 Hz is beyond the controller's 20 Hz; clamped to 20"
    assert msgs[f"{base}.backup.odd"] == "unknown parameter, ignored"
    assert msgs[f"{base}.spin"] == "plugin demo::Spin is not modelled; not run"


def test_a_disabled_inflation_layer_does_not_run_in_the_local_cost_map(tmp_path):
    from gpp_sim.nav.layers import LocalCostmap

    path = _write(tmp_path, """
        local_costmap:
          local_costmap:
            ros__parameters:
              plugins: ["obstacle_layer", "inflation_layer"]
              obstacle_layer: {plugin: "nav2_costmap_2d::ObstacleLayer"}
              inflation_layer: {plugin: "nav2_costmap_2d::InflationLayer", enabled: false, inflation_radius: 0.4}
    """)
    with pytest.warns(ParameterWarning, match="inflation_layer: the inflation layer is disabled"):
        c = load_config(path)
    assert c.sim.local_costmap.layers == ("obstacle",)
    local = LocalCostmap(c.local_costmap, c.sim.local_costmap)
    local.update([LidarScan(0.0, np.array([0.0]), np.array([1.0]), np.array([1.0, 1.0, 0.18]), np.eye(3))],
                 (1.0, 1.0, 0.0))
    assert (local.cost == LETHAL).sum() == 1 and set(np.unique(local.cost)) == {0, LETHAL}


def test_a_command_line_controller_overrides_the_files_plugin_and_a_scenario_key_does_not(nav2_dir):
    f = nav2_dir / "nav2_params_humble.yaml"
    with pytest.warns(ParameterWarning):
        assert load_config(f).controller.name == "dwb"
        assert load_config(f, overrides={"controller": "regulated_pure_pursuit"}).controller.name == \
            "regulated_pure_pursuit"
        assert load_config(f, defaults={"controller": "mppi"}).controller.name == "dwb"   # the file wins
    assert load_config(None, overrides={"controller": "mppi"}).controller.name == "mppi"


def test_the_files_checker_plugins_and_their_keys_run_in_the_episode(tmp_path):
    """A file's goal and progress checker plugins run with their own keys (StoppedGoalChecker's
    stopped velocities, PoseProgressChecker's angle, ``stateful``, ``path_length_tolerance``); keys the
    selected plugin does not declare are reported as not read, not listed as used."""
    from gpp_sim.episode import Episode
    from gpp_sim.map.maps import OccupancyMap
    from gpp_sim.nav.goal_checkers import SimpleGoalChecker, StoppedGoalChecker
    from gpp_sim.nav.progress_checkers import PoseProgressChecker, SimpleProgressChecker
    from gpp_sim.sim import SimWorld

    base = """
        controller_server:
          ros__parameters:
            progress_checker_plugins: ["progress_checker"]
            goal_checker_plugins: ["general_goal_checker"]
            progress_checker:
              plugin: "nav2_controller::{progress}"
              required_movement_radius: 0.4
              movement_time_allowance: 8.0
              required_movement_angle: 0.7
            general_goal_checker:
              plugin: "nav2_controller::{goal}"
              stateful: false
              xy_goal_tolerance: 0.2
              yaw_goal_tolerance: 0.3
              path_length_tolerance: 0.6
              trans_stopped_velocity: 0.05
              rot_stopped_velocity: 0.07
        """
    data = np.zeros((40, 80), np.int8)
    data[0, :] = data[-1, :] = data[:, 0] = data[:, -1] = 100
    world = SimWorld(OccupancyMap.from_array(data, resolution=0.05, source="box"))
    cs = "controller_server.ros__parameters"
    for goal, progress in (("StoppedGoalChecker", "PoseProgressChecker"), ("SimpleGoalChecker", "SimpleProgressChecker")):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ParameterWarning)
            c = load_config(_write(tmp_path, base.format(goal=goal, progress=progress)))
        ep = Episode(world, params=c.sim)
        ep.reset((1.0, 1.0, 0.0), (3.0, 1.0, 0.0))
        gc, pc = ep.goal_checker, ep.navigator.progress.checker
        assert type(gc) is {"StoppedGoalChecker": StoppedGoalChecker, "SimpleGoalChecker": SimpleGoalChecker}[goal]
        assert type(pc) is {"PoseProgressChecker": PoseProgressChecker, "SimpleProgressChecker": SimpleProgressChecker}[progress]
        assert ep.controller.goal_checker is gc and type(ep._progress.checker) is type(pc)
        g, p = gc.params, pc.params
        assert (g.stateful, g.xy_goal_tolerance, g.yaw_goal_tolerance, g.path_length_tolerance) == (False, 0.2, 0.3, 0.6)
        assert (p.required_movement_radius, p.movement_time_allowance) == (0.4, 8.0)
        not_read = {w["path"] for w in c.parameter_warnings if w["message"].startswith("not read")}
        if goal == "StoppedGoalChecker":
            assert (g.trans_stopped_velocity, g.rot_stopped_velocity, p.required_movement_angle) == (0.05, 0.07, 0.7)
            assert not not_read and c.config[f"{cs}.general_goal_checker.trans_stopped_velocity"] == 0.05
            # the stopped checker refuses a robot at the goal that still moves; the pose checker counts a turn
            assert gc.is_goal_reached((3.0, 1.0, 0.0), (3.0, 1.0, 0.0), (0.0, 0.0), 0.0)
            assert not gc.is_goal_reached((3.0, 1.0, 0.0), (3.0, 1.0, 0.0), (0.1, 0.0), 0.0)
            pc.reset()
            assert pc.check((0.0, 0.0, 0.0), 0.0) and pc.check((0.0, 0.0, 0.8), 9.0)
        else:
            assert not_read == {f"{cs}.general_goal_checker.trans_stopped_velocity",
                                f"{cs}.general_goal_checker.rot_stopped_velocity",
                                f"{cs}.progress_checker.required_movement_angle"}
            assert not_read.isdisjoint(c.config)
            pc.reset()
            assert pc.check((0.0, 0.0, 0.0), 0.0) and not pc.check((0.0, 0.0, 0.8), 9.0)
        assert not gc.is_goal_reached((3.0, 1.0, 0.0), (3.0, 1.0, 0.0), (0.0, 0.0), 0.7)   # path left > 0.6 m
