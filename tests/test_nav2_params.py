"""Parameter files read as Nav2 reads them (issue 15): namespaces, plugins, clamping, typos, bad input."""

from __future__ import annotations

import json
import textwrap

import pytest

from gpp_sim.cli import main
from gpp_sim.config import ParameterWarning, load_params
from gpp_sim.nav2_params import load_config


def _write(tmp_path, text: str, name: str = "p.yaml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


@pytest.fixture()
def nav2_dir(extmaps):
    return extmaps / "nav2_params"


def test_humble_nav2_params_reach_each_component(nav2_dir):
    with pytest.warns(ParameterWarning) as caught:
        c = load_config(nav2_dir / "nav2_params_humble.yaml")
    # global_costmap / inflation_layer and static_layer
    g = c.global_costmap
    assert (g.robot_radius, g.inflation_radius, g.cost_scaling_factor, g.track_unknown_space) == (0.22, 0.55, 3.0, True)
    # local_costmap: its own object (rolling window, voxel layer's scan source)
    loc = c.local_costmap
    assert (loc.width, loc.height, loc.resolution, loc.update_frequency, loc.rolling_window) == (3.0, 3.0, 0.05, 5.0, True)
    assert (loc.obstacle_layer.obstacle_max_range, loc.obstacle_layer.raytrace_max_range) == (2.5, 3.0)
    assert (loc.costmap.inflation_radius, loc.costmap.cost_scaling_factor, loc.costmap.robot_radius) == (0.55, 3.0, 0.22)
    # planner_server / GridBased: NavfnPlanner
    assert c.planner.name == "navfn" and c.planner.tolerance == 0.5 and c.planner.use_astar is False
    assert c.planner.params.allow_unknown is True and c.planner.plugin == "nav2_navfn_planner/NavfnPlanner"
    # controller_server: checkers and frequency; FollowPath is DWB (its speeds clamped to the Burger's)
    assert (c.goal_checker.xy_goal_tolerance, c.goal_checker.yaw_goal_tolerance, c.goal_checker.stateful) == \
        (0.25, 0.25, True)
    assert (c.progress_checker.required_movement_radius, c.progress_checker.movement_time_allowance) == (0.5, 10.0)
    assert c.sim.controller_frequency == 20.0 and c.sim.planner == "navfn"
    assert (c.sim.xy_goal_tolerance, c.sim.yaw_goal_tolerance) == (0.25, 0.25)
    dwb = c.controller.params
    assert c.controller.name == c.sim.controller == "dwb" and c.controller.plugin == "dwb_core::DWBLocalPlanner"
    assert (dwb.kinematics.max_vel_x, dwb.kinematics.max_speed_xy, dwb.kinematics.max_vel_theta) == (0.22, 0.22, 1.0)
    assert (dwb.xy_goal_tolerance, dwb.yaw_goal_tolerance, dwb.controller_frequency) == (0.25, 0.25, 20.0)
    texts = [str(w.message) for w in caught]
    follow = "controller_server.ros__parameters.FollowPath"
    assert texts == [f"{nav2_dir / 'nav2_params_humble.yaml'}: {follow}.max_vel_x: 0.26 m/s is beyond the "
                     "TurtleBot3 Burger's 0.22 m/s; clamped to 0.22",
                     f"{nav2_dir / 'nav2_params_humble.yaml'}: {follow}.max_speed_xy: 0.26 m/s is beyond the "
                     "TurtleBot3 Burger's 0.22 m/s; clamped to 0.22",
                     f"{nav2_dir / 'nav2_params_humble.yaml'}: {follow}: stateful: unknown DWB parameter, ignored"]


def test_rpp_readme_controller_server_is_read_and_clamped_to_the_burger(nav2_dir):
    with pytest.warns(ParameterWarning) as caught:
        c = load_config(nav2_dir / "rpp_readme_controller_server.yaml")
    rpp = c.controller.params
    assert c.controller.name == "regulated_pure_pursuit"
    assert rpp.desired_linear_vel == 0.22                       # 0.5 in the file
    assert (rpp.lookahead_dist, rpp.min_lookahead_dist, rpp.max_lookahead_dist) == (0.6, 0.3, 0.9)
    assert (rpp.regulated_linear_scaling_min_radius, rpp.approach_velocity_scaling_dist) == (0.9, 1.0)
    assert (rpp.max_robot_pose_search_dist, rpp.inflation_cost_scaling_factor, rpp.cost_scaling_dist) == (10.0, 3.0, 0.3)
    assert (rpp.xy_goal_tolerance, rpp.yaw_goal_tolerance) == (0.25, 0.25)      # from goal_checker
    texts = [str(w.message) for w in caught]
    assert any("FollowPath.desired_linear_vel" in t and "0.5" in t and "clamped to 0.22" in t for t in texts)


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


def test_local_costmap_values_never_become_the_global_ones(tmp_path, capsys):
    """Issue 15: flattening let local_costmap's inflation_radius (last in the file) become the planner's."""
    nested = _write(tmp_path, NAMESPACED)
    flat = _write(tmp_path, "robot_radius: 0.105\ninflation_radius: 0.3\ncost_scaling_factor: 10.0\n", "flat.yaml")
    assert main(["info", "--map", "small", "--params", str(nested), "--json"]) == 0
    a = json.loads(capsys.readouterr().out)
    assert main(["info", "--map", "small", "--params", str(flat), "--json"]) == 0
    b = json.loads(capsys.readouterr().out)
    assert a["costmap"] == b["costmap"]
    assert load_params(nested)["inflation_radius"] == 0.3
    c = load_config(nested)
    assert c.local_costmap.costmap.inflation_radius == 1.0 and c.local_costmap.costmap.robot_radius == 0.3


def test_typo_is_warned_with_its_path_and_the_close_name(tmp_path, capsys):
    path = _write(tmp_path, NAMESPACED.replace("inflation_radius: 0.3", "inflaton_radius: 1.5"))
    assert main(["info", "--map", "small", "--params", str(path)]) == 0
    err = capsys.readouterr().err
    assert ("global_costmap.global_costmap.ros__parameters.inflation_layer.inflaton_radius: unknown parameter, "
            "ignored (did you mean inflation_radius?)") in err
    flat = _write(tmp_path, "inflaton_radius: 1.5\n", "flat.yaml")
    assert main(["info", "--map", "small", "--params", str(flat)]) == 0
    assert "inflaton_radius: unknown parameter, ignored (did you mean inflation_radius?)" in capsys.readouterr().err


def test_flat_files_keep_working():
    c = load_config(None, defaults={"inflation_radius": 0.3, "desired_linear_vel": 0.2, "xy_goal_tolerance": 0.1,
                                    "planner": "wavefront", "wall_height": 0.7, "max_replans": 3})
    assert c.global_costmap.inflation_radius == 0.3 and c.local_costmap.costmap.inflation_radius == 0.3
    assert c.controller.params.desired_linear_vel == 0.2 and c.controller.params.xy_goal_tolerance == 0.1
    assert c.goal_checker.xy_goal_tolerance == 0.1 and c.sim.xy_goal_tolerance == 0.1
    assert c.planner.name == "wavefront" and c.sim.planner == "wavefront"
    assert c.world.wall_height == 0.7 and c.navigator.max_replans == 3 and c.sim.max_replans == 3
    assert c.given("global_costmap", "inflation_radius") and not c.given("global_costmap", "robot_radius")


def test_unsupported_planner_plugin_warns_and_names_the_replacement(tmp_path):
    path = _write(tmp_path, """
        planner_server:
          ros__parameters:
            planner_plugins: ["GridBased"]
            GridBased:
              plugin: "nav2_smac_planner/SmacPlannerHybrid"
              tolerance: 0.25
    """)
    with pytest.warns(ParameterWarning, match=r"planner_server.ros__parameters.GridBased.plugin: planner plugin "
                                              r"nav2_smac_planner/SmacPlannerHybrid is not available here; "
                                              r"the project's default planner \(gpp\) is used instead"):
        c = load_config(path)
    assert c.planner.name == "gpp" and c.planner.tolerance == 0.0


@pytest.mark.parametrize("text,needle", [
    ("- inflation_radius: 0.3\n", "a parameter file must be a mapping"),
    ("""
     planner_server:
       ros__parameters:
         planner_plugins: ["GridBased"]
         GridBased:
           tolerance: 0.5
     """, "planner_server.ros__parameters.GridBased: plugin block has no 'plugin:' key"),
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
    ("""
     controller_server:
       ros__parameters:
         goal_checker_plugins: ["goal_checker"]
         goal_checker:
           plugin: "nav2_controller::SimpleGoalChecker"
           stateful: "yes"
     """, "controller_server.ros__parameters.goal_checker.stateful: expected true or false"),
    ("inflation_radius: [1, 2]\n", "inflation_radius: expected a number, got a list"),
    ("global_costmap:\n  global_costmap:\n    ros__parameters:\n      robot_radius: -1\n",
     "global_costmap.global_costmap.ros__parameters.robot_radius: robot_radius must be a finite number >= 0"),
])
def test_bad_parameter_files_exit_2_naming_the_key_path_and_type(tmp_path, capsys, text, needle):
    path = _write(tmp_path, text)
    assert main(["plan", "--map", "small", "--start", "1", "1", "--goal", "6.5", "4", "--params", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and needle in err and str(path) in err and "Traceback" not in err


def test_did_you_mean_for_planner_and_map_names(capsys):
    assert main(["plan", "--map", "small", "--start", "1", "1", "--goal", "6.5", "4", "--planner", "gppp"]) == 2
    assert "did you mean gpp?" in capsys.readouterr().err
    assert main(["plan", "--map", "hospitl", "--start", "1", "1", "--goal", "6.5", "4"]) == 2
    err = capsys.readouterr().err
    assert "map file not found" in err and "did you mean hospital?" in err
