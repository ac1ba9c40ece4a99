"""``gpp-sim plan``: exit codes, JSON keys read back, PNG written."""

from __future__ import annotations

import json

import numpy as np
import pytest

from gpp_sim.cli import main
from gpp_sim.map.maps import OccupancyMap


@pytest.fixture()
def map_yaml(tmp_path):
    occ = np.zeros((60, 80), np.int8)
    occ[10:50, 40] = 100
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = 100
    occ[25:35, 60] = occ[25:35, 70] = occ[25, 60:71] = occ[35, 60:71] = 100     # closed room
    path = tmp_path / "m.yaml"
    OccupancyMap.from_array(occ, resolution=0.1, origin=(-1.0, -2.0)).save(path)
    return path


def test_plan_json_and_png(map_yaml, tmp_path, capsys):
    out, png = tmp_path / "plan.json", tmp_path / "plan.png"
    rc = main(["plan", "--map", str(map_yaml), "--start", "0.0", "0.5", "0.3", "--goal", "5.0", "-1.0",
               "--json", str(out), "--png", str(png)])
    assert rc == 0
    doc = json.loads(out.read_text())
    assert doc["planner"] == "gpp" and doc["ok"] is True and doc["error"] is None
    assert doc["path_size"] == len(doc["poses"]) > 10
    assert doc["poses"][0][:2] == [0.0, 0.5] and doc["poses"][-1] == [5.0, -1.0, 0.0]
    assert doc["path_length_m"] > 5.0 and doc["min_clearance_m"] > 0.1
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "poses" in capsys.readouterr().out


@pytest.mark.parametrize("planner", ["navfn", "wavefront", "relaxed-astar", "astar-pf"])
def test_plan_other_planners(map_yaml, tmp_path, planner):
    out = tmp_path / "p.json"
    assert main(["plan", "--map", str(map_yaml), "--start", "0", "0.5", "--goal", "5", "-1.0",
                 "--planner", planner, "--json", str(out)]) == 0
    assert json.loads(out.read_text())["planner"] == planner


def test_plan_exit_codes(map_yaml, tmp_path, capsys):
    base = ["plan", "--map", str(map_yaml)]
    assert main(base + ["--start", "0", "0.5", "--goal", "99", "0.5"]) == 2          # off the map
    err = capsys.readouterr().err
    assert "goal" in err and "off the map" in err and "Traceback" not in err
    assert main(base + ["--start", "3.0", "0.5", "--goal", "0", "0.5"]) == 2         # in the wall
    assert "cost 254" in capsys.readouterr().err
    out = tmp_path / "fail.json"
    assert main(base + ["--start", "0", "0.5", "--goal", "5.5", "1.0", "--json", str(out)]) == 1
    assert "no path" in capsys.readouterr().err
    doc = json.loads(out.read_text())
    assert doc["ok"] is False and "no path" in doc["error"] and doc["poses"] == []
    assert main(base + ["--start", "0", "0.5", "--goal", "5", "-1.0", "--planner", "nope"]) == 2
    assert main(base + ["--start", "0", "--goal", "5", "0.5"]) == 2


@pytest.mark.parametrize("line, names", [
    ("heuristic: bogus", ("heuristic", "euclidean, manhattan, none", "bogus")),
    ("stop_rule: fast", ("stop_rule", "proof", "fast")),
    ("stop_rule: meet", ("stop_rule", "proof", "meet")),      # gone in issue 12 (its window had no unit)
    ("stop_tolerance: -0.5", ("stop_tolerance", "[0, 100]", "-0.5")),
])
def test_bad_planner_parameters_exit_2(map_yaml, tmp_path, capsys, line, names):
    params = tmp_path / "p.yaml"
    params.write_text(line + "\n")
    rc = main(["plan", "--map", str(map_yaml), "--start", "0.0", "0.5", "--goal", "5.0", "-1.0",
               "--params", str(params)])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1
    assert all(n in err[0] for n in names), err[0]


def test_plan_json_reports_startup_apart(map_yaml, tmp_path):
    out = tmp_path / "plan.json"
    assert main(["plan", "--map", str(map_yaml), "--start", "0.0", "0.5", "--goal", "5.0", "-1.0",
                 "--planner", "navfn", "--json", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert doc["startup_s"] >= 0.0 and doc["planning_time_s"] > 0.0 and doc["planner"] == "navfn"
