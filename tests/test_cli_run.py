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
def test_bad_input_exits_2_with_one_line(argv, word, capsys):
    assert main(["run", *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and word in err and "Traceback" not in err


def test_timeout_exits_1_and_still_writes_the_result(tmp_path, capsys):
    out = tmp_path / "t.json"
    code = main(["run", "--scenario", "maps/scenarios.yaml", "--id", "small-back", "--max-time", "3",
                 "--json", str(out)])
    assert code == 1
    assert json.loads(out.read_text())["status"] == "timeout"
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "timeout" in err


def test_unreachable_goal_is_no_plan_exit_1(tmp_path, capsys):
    import numpy as np

    from gpp_sim.maps import OccupancyMap

    data = np.zeros((60, 100), np.int8)
    data[:, 48:52] = 100
    yaml_path = OccupancyMap.from_array(data, resolution=0.05).save(tmp_path / "split.yaml")
    out = tmp_path / "n.json"
    code = main(["run", "--map", str(yaml_path), "--start", "1", "1.5", "0", "--goal", "4", "1.5", "0",
                 "--json", str(out)])
    assert code == 1
    assert json.loads(out.read_text())["status"] == "no_plan"
    assert "no_plan" in capsys.readouterr().err


def test_bad_video_camera_is_reported_after_the_run_and_other_outputs_are_kept(tmp_path, capsys):
    out, rrd = tmp_path / "r.json", tmp_path / "r.rrd"
    code = main(["run", "--scenario", "maps/scenarios.yaml", "--id", "small-around-the-box", "--json", str(out),
                 "--rrd", str(rrd), "--video", str(tmp_path / "v.mp4"), "--camera", "fisheye"])
    assert code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "fisheye" in err
    assert json.loads(out.read_text())["status"] == "arrived"
    assert rrd.stat().st_size > 0 and not (tmp_path / "v.mp4").exists()


def test_unwritable_rrd_path_is_reported_and_the_result_is_kept(tmp_path, capsys):
    out = tmp_path / "r.json"
    code = main(["run", "--scenario", "maps/scenarios.yaml", "--id", "small-around-the-box", "--json", str(out),
                 "--rrd", str(tmp_path / "missing" / "r.rrd")])
    assert code == 2
    assert "missing" in capsys.readouterr().err
    assert json.loads(out.read_text())["status"] == "arrived"
