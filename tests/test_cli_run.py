"""``gpp-sim run``: contract keys, exit codes, one-line errors, result written on failure."""

from __future__ import annotations

import json

import pytest

from gpp_sim.cli import main

RUN_KEYS = {"status", "collisions", "sim_time_s", "wall_time_s", "real_time_factor", "planning_time_s",
            "path_length_m", "travelled_m", "final_position_error_m", "final_yaw_error_rad", "min_clearance_m"}


def test_run_writes_the_contract_json_and_exits_0(tmp_path, capsys):
    out = tmp_path / "r.json"
    code = main(["run", "--map", "small", "--start", "1.0", "1.0", "0.0", "--goal", "6.5", "4.0", "1.57",
                 "--json", str(out)])
    assert code == 0
    doc = json.loads(out.read_text())
    assert RUN_KEYS <= set(doc)
    assert doc["status"] == "arrived" and doc["collisions"] == 0
    assert doc["final_position_error_m"] <= 0.05 and doc["min_clearance_m"] > 0
    assert "arrived" in capsys.readouterr().out


def test_json_to_stdout_is_the_only_output(capsys):
    assert main(["run", "--scenario", "maps/scenarios.yaml", "--id", "small-around-the-box", "--json", "-"]) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out)["scenario_id"] == "small-around-the-box"
    assert captured.err == ""


@pytest.mark.parametrize("argv,word", [
    (["--map", "small", "--start", "4.0", "1.0", "0", "--goal", "6.5", "4.0", "0"], "start pose (4, 1) is inside a wall"),
    (["--map", "small", "--start", "1.0", "1.0", "0", "--goal", "90", "4.0", "0"], "goal pose (90, 4) is off the map"),
    (["--map", "small", "--start", "1.0", "1.0", "0"], "go together"),
    (["--map", "nowhere.yaml", "--start", "1", "1", "0", "--goal", "2", "2", "0"], "map file not found"),
    (["--scenario", "maps/scenarios.yaml", "--id", "nope"], "no scenario with id 'nope'"),
    (["--map", "small", "--start", "1", "1", "0", "--goal", "6.5", "4", "0", "--planner", "dijkstra9"], "unknown planner"),
])
def test_bad_input_exits_2_with_one_line(argv, word, capsys, tmp_path):
    assert main(["run", *argv, "--out-dir", str(tmp_path / "out")]) == 2   # not gpp_sim_runs/ in the working folder
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and word in err and "Traceback" not in err


def test_timeout_exits_1_and_still_writes_the_result(tmp_path, capsys):
    out = tmp_path / "t.json"
    code = main(["run", "--scenario", "maps/scenarios.yaml", "--id", "small-back", "--max-time", "3",
                 "--json", str(out)])
    assert code == 1
    assert json.loads(out.read_text())["status"] == "timeout"
    err = capsys.readouterr().err.splitlines()   # progress lines (stderr is not a terminal), then the failure
    assert [line for line in err if line.startswith("gpp-sim")] == [err[-1]] and "timeout" in err[-1]
    assert not any("Traceback" in line for line in err)


def test_unreachable_goal_is_no_plan_exit_1(tmp_path, capsys):
    import numpy as np

    from gpp_sim.map.maps import OccupancyMap

    data = np.zeros((60, 100), np.int8)
    data[:, 48:52] = 100
    yaml_path = OccupancyMap.from_array(data, resolution=0.05).save(tmp_path / "split.yaml")
    out = tmp_path / "n.json"
    code = main(["run", "--map", str(yaml_path), "--start", "1", "1.5", "0", "--goal", "4", "1.5", "0",
                 "--json", str(out)])
    assert code == 1
    assert json.loads(out.read_text())["status"] == "no_plan"
    assert "no_plan" in capsys.readouterr().err


def test_bad_video_camera_and_missing_folders_fail_before_the_run(tmp_path, capsys):
    """Issue 15: options were checked only after the whole simulation; now nothing runs."""
    out, rrd = tmp_path / "r.json", tmp_path / "r.rrd"
    base = ["run", "--scenario", "maps/scenarios.yaml", "--id", "small-around-the-box", "--json", str(out)]
    for extra, word in ((["--rrd", str(rrd), "--video", str(tmp_path / "v.mp4"), "--camera", "fisheye"], "fisheye"),
                        (["--rrd", str(tmp_path / "missing" / "r.rrd")], "missing"),
                        (["--video", str(tmp_path / "nowhere" / "v.mp4")], "nowhere"),
                        (["--video", str(tmp_path / "v.avi")], ".mp4")):
        assert main(base + extra) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and word in err
        assert not out.exists() and not rrd.exists() and not (tmp_path / "v.mp4").exists()
    assert main(["run", "--scenario", "maps/scenarios.yaml", "--json", str(tmp_path / "no" / "r.json")]) == 2
    assert "mkdir -p" in capsys.readouterr().err


@pytest.mark.parametrize("name, full", [("dwb", "dwb"), ("rpp", "regulated_pure_pursuit")])
def test_controller_option_selects_the_controller_and_run_json_names_it(tmp_path, capsys, name, full):
    """--controller picks the FollowPath controller over the file's (Humble's is DWB) and run.json
    says which ran; an unknown name exits 2 in one line."""
    from gpp_sim.resources import maps_dir

    out = tmp_path / "r.json"
    code = main(["run", "--map", str(maps_dir() / "small.yaml"), "--start", "1", "1", "0", "--goal", "2.5", "1", "0",
                 "--controller", name, "--json", str(out)])
    doc = json.loads(out.read_text())
    assert code == 0 and doc["status"] == "arrived" and doc["controller"] == full and doc["collisions"] == 0
    assert main(["run", "--map", str(maps_dir() / "small.yaml"), "--start", "1", "1", "0", "--goal", "2.5", "1", "0",
                 "--controller", "teb", "--json", str(tmp_path / "x.json")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert "--controller teb" in err[-1] and "rpp" in err[-1]
