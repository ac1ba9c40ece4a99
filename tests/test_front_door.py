"""Issue 15, the first-use path: NavFn goal tolerance, JSON-only stdout, progress when piped, world output."""

from __future__ import annotations

import io
import json
import math
import textwrap
from collections import deque

import numpy as np
import pytest

from gpp_sim.cli import main
from gpp_sim.map.costmap import INSCRIBED, Costmap, CostmapParams
from gpp_sim.nav.goal_tolerance import navfn_goal
from gpp_sim.map.maps import OccupancyMap
from gpp_sim.observers.progress import Progress, eta_text

NAV2_PLANNER = """
    global_costmap:
      global_costmap:
        ros__parameters:
          robot_radius: 0.22
          plugins: ["static_layer", "inflation_layer"]
          static_layer: {plugin: "nav2_costmap_2d::StaticLayer"}
          inflation_layer: {plugin: "nav2_costmap_2d::InflationLayer", inflation_radius: 0.55, cost_scaling_factor: 3.0}
    planner_server:
      ros__parameters:
        planner_plugins: ["GridBased"]
        GridBased:
          plugin: "nav2_navfn_planner/NavfnPlanner"
          tolerance: TOL
          use_astar: false
          allow_unknown: true
"""


@pytest.fixture()
def wall_map(tmp_path):
    """5 x 3 m at 0.05 m, a wall at x in [2.4, 2.6) across the whole height (so the far side is unreachable)."""
    data = np.zeros((60, 100), np.int8)
    data[:, 48:52] = 100
    return OccupancyMap.from_array(data, resolution=0.05).save(tmp_path / "wall.yaml")


def _oracle_goal(cost: np.ndarray, res: float, start, goal, tol: float):
    """Breadth-first flood over 4-neighbours of cells below INSCRIBED (no border), then the nearest lattice point."""
    h, w = cost.shape
    s = (int(start[1] // res), int(start[0] // res))
    seen = np.zeros_like(cost, dtype=bool)
    seen[s] = True
    todo = deque([s])
    while todo:
        r, c = todo.popleft()
        for rr, cc in ((r + 1, c), (r - 1, c), (r, c + 1), (r, c - 1)):
            if 0 < rr < h - 1 and 0 < cc < w - 1 and not seen[rr, cc] and cost[rr, cc] < INSCRIBED:
                seen[rr, cc] = True
                todo.append((rr, cc))
    best, bd = None, math.inf
    ys = [goal[1] - tol]
    while ys[-1] + res <= goal[1] + tol:
        ys.append(ys[-1] + res)
    xs = [goal[0] - tol]
    while xs[-1] + res <= goal[0] + tol:
        xs.append(xs[-1] + res)
    for y in ys:
        for x in xs:
            d = math.hypot(x - goal[0], y - goal[1])
            if d < bd and seen[int(y // res), int(x // res)]:
                best, bd = (x, y), d
    return best


def test_navfn_tolerance_plans_to_the_nearest_reachable_point(wall_map, tmp_path, capsys):
    """Issue 15: a goal 0.14 m from a wall (inside the inscribed radius 0.22) was refused despite tolerance 0.5."""
    start, goal = (1.0, 1.5), (2.26, 1.5)
    strict = tmp_path / "strict.yaml"
    strict.write_text(textwrap.dedent(NAV2_PLANNER.replace("TOL", "0.0")))
    assert main(["plan", "--map", str(wall_map), "--start", *map(str, start), "--goal", *map(str, goal),
                 "--params", str(strict)]) == 2
    assert "inscribed" in capsys.readouterr().err

    nav2 = tmp_path / "nav2.yaml"
    nav2.write_text(textwrap.dedent(NAV2_PLANNER.replace("TOL", "0.5")))
    out = tmp_path / "p.json"
    assert main(["plan", "--map", str(wall_map), "--start", *map(str, start), "--goal", *map(str, goal),
                 "--params", str(nav2), "--json", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert doc["planner"] == "navfn" and doc["ok"] is True and doc["goal"][:2] == list(goal)
    cm = Costmap.from_occupancy(OccupancyMap.load(wall_map), CostmapParams(robot_radius=0.22, cost_scaling_factor=3.0))
    expected = _oracle_goal(cm.cost, 0.05, start, goal, 0.5)
    assert doc["planned_goal"][:2] == pytest.approx(expected, abs=1e-9)
    assert expected == pytest.approx((2.16, 1.5), abs=1e-9)     # first lattice x whose cell is beyond 0.22 m
    assert doc["poses"][-1][:2] == pytest.approx(expected, abs=0.05)
    assert "within the planner's tolerance 0.5 m" in capsys.readouterr().err


def test_navfn_goal_unknown_allowed_or_not_and_out_of_reach():
    data = np.zeros((40, 40), np.int8)
    data[:, 20:] = -1                                  # right half unknown
    cm = Costmap.from_occupancy(data, CostmapParams(robot_radius=0.0, inflation_radius=0.0))
    goal = (30.5, 20.5, 0.3)                           # 1 m cells
    assert navfn_goal(cm, (5.5, 20.5), goal, 2.0, allow_unknown=True) == goal
    assert navfn_goal(cm, (5.5, 20.5), goal, 2.0, allow_unknown=False) is None   # 10 cells away, tolerance 2
    near = navfn_goal(cm, (5.5, 20.5), (20.5, 20.5, 0.0), 2.0, allow_unknown=False)
    assert near == pytest.approx((19.5, 20.5, 0.0))


def test_plan_json_to_stdout_is_only_json(capsys):
    """Issue 15: the summary line followed the document on stdout."""
    assert main(["plan", "--map", "small", "--start", "1", "1", "--goal", "6.5", "4", "--json", "-"]) == 0
    captured = capsys.readouterr()
    doc = json.loads(captured.out)
    assert doc["ok"] is True and doc["path_clearance_m"] == doc["min_clearance_m"] > 0
    assert "poses" in captured.err                      # the human line went to stderr


def test_piped_progress_prints_a_line_every_interval():
    now = [0.0]
    stream = io.StringIO()
    p = Progress("job", stream=stream, tty=False, clock=lambda: now[0])
    p.stage("building")
    for k in range(351):                    # 35 s in 0.1 s steps
        now[0] = k * 0.1
        p.update(k, lambda: f"sim {now[0]:.1f} s")
    p.close()
    assert stream.getvalue().splitlines() == ["job: building", "job: sim 10.0 s", "job: sim 20.0 s", "job: sim 30.0 s"]
    assert Progress("q", quiet=True, stream=stream).lines == 0
    assert (eta_text(42), eta_text(185), eta_text(3725), eta_text(None)) == ("42 s", "3 min 05 s", "1 h 02 min", "?")


def test_terminal_bar_text_is_not_garbled():
    """Issue 15: tqdm's postfix put ', ' inside the custom format ('sim , 33.5 s')."""
    now = [0.0]
    stream = io.StringIO()
    p = Progress("run", total=10.0, stream=stream, tty=True, clock=lambda: now[0])
    now[0] = 1.0
    p.update(4.0, "sim 33.5 s, route 4.0 / 10.0 m")
    p.close()
    text = stream.getvalue()
    assert "run: sim 33.5 s, route 4.0 / 10.0 m" in text and " 40%" in text and "sim ," not in text


def test_run_reports_progress_on_stderr_before_building_when_piped(tmp_path, capsys):
    out = tmp_path / "r.json"
    assert main(["run", "--scenario", "maps/scenarios.yaml", "--id", "small-around-the-box", "--json", str(out)]) == 0
    err = capsys.readouterr().err.splitlines()
    assert err and "building the MuJoCo world" in err[0]
    doc = json.loads(out.read_text())
    assert doc["min_clearance_m"] is None or 0 < doc["min_clearance_m"] < 0.6


def test_world_from_the_repository_root_does_not_overwrite_tracked_worlds(root, monkeypatch, capsys):
    tracked = root / "worlds" / "small.xml"
    before = tracked.read_bytes()
    monkeypatch.chdir(root)
    written = root / "gpp_sim_worlds" / "small.xml"
    try:
        assert main(["world", "--map", "small"]) == 0
        assert tracked.read_bytes() == before and written.is_file()
        assert "gpp_sim_worlds/small.xml" in capsys.readouterr().out
    finally:
        if written.exists():
            written.unlink()
            written.parent.rmdir()


def test_help_describes_every_command():
    from gpp_sim.cli import build_parser

    sub = next(a for a in build_parser()._actions if a.dest == "command")
    for name, parser in sub.choices.items():
        assert parser.description, f"gpp-sim {name} --help has no description"


def _has_colour(png, hex_colour: str, tol: int = 12) -> int:
    from PIL import Image

    img = np.asarray(Image.open(png).convert("RGB")).astype(int)
    rgb = np.array([int(hex_colour[i:i + 2], 16) for i in (1, 3, 5)])
    return int(np.count_nonzero(np.all(np.abs(img - rgb) <= tol, axis=2)))


def test_batch_png_draws_runs_by_status_beside_a_table(tmp_path):
    from gpp_sim.experiments.batch_plot import STATUS_COLOURS, draw_batch, status_counts
    from gpp_sim.resources import maps_dir

    small = str(maps_dir() / "small.yaml")
    rows = [{"scenario_id": "a", "map": small, "start": [1, 1, 0], "goal": [6.5, 4, 0], "status": "arrived"},
            {"scenario_id": "b", "map": small, "start": [1, 5, 0], "goal": [7, 1, 0], "status": "collision"},
            {"scenario_id": "c", "map": small, "start": [1, 1, 0], "goal": [2, 1, 0], "status": "error"}]
    assert status_counts(rows) == {"arrived": 1, "collision": 1, "timeout": 0, "no_plan": 0, "stuck": 0, "error": 1}
    png = draw_batch(rows, tmp_path / "b.png")
    for status in ("arrived", "collision"):
        assert _has_colour(png, STATUS_COLOURS[status]) > 50, status
    assert _has_colour(png, STATUS_COLOURS["timeout"]) == 0


def test_batch_png_draws_each_run_along_its_trajectory_with_the_obstacles():
    """Issue 25: runs were straight start-to-goal lines through walls and obstacles were left out."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon

    from gpp_sim.experiments.batch_plot import draw_runs
    from gpp_sim.world.obstacles import Obstacle

    box = {"shape": "box", "pos": [3.0, 2.0], "size": [0.6, 0.4], "yaw": 0.5, "height": 0.5}
    traj = [[1.0, 1.0], [1.0, 4.0], [6.5, 4.0]]
    rows = [{"scenario_id": "a", "start": [1, 1, 0], "goal": [6.5, 4, 0], "status": "arrived", "trajectory": traj,
             "obstacles": [box]},
            {"scenario_id": "b", "start": [1, 1, 0], "goal": [6.5, 4, 0], "status": "arrived", "trajectory": traj,
             "obstacles": [box]},
            {"scenario_id": "c", "start": [1, 5, 0], "goal": [7, 1, 0], "status": "error", "obstacles": []}]
    fig, ax = plt.subplots()
    draw_runs(ax, rows)
    paths = [ln.get_xydata().tolist() for ln in ax.lines if len(ln.get_xydata()) > 1]
    assert paths == [traj, traj]                              # the trajectories, and no start-goal line for "c"
    patches = [p for p in ax.patches if isinstance(p, Polygon)]
    assert len(patches) == 1                                  # the same obstacle of two rows drawn once
    expect = Obstacle.from_entry(box, "test").polygon()
    assert np.allclose(patches[0].get_xy()[:len(expect)], expect)
    plt.close(fig)


def test_batch_cli_png_and_piped_progress(tmp_path, capsys):
    from gpp_sim.resources import maps_dir

    scen = tmp_path / "s.yaml"
    scen.write_text("scenarios:\n  - {id: one, map: %s, start: [1.0, 1.0, 0.0], goal: [2.5, 1.0, 0.0]}\n"
                    % (maps_dir() / "small.yaml"))
    out = tmp_path / "r.jsonl"
    assert main(["batch", str(scen), "--out", str(out), "--png", str(tmp_path / "no" / "b.png")]) == 2
    assert not out.exists()                                   # checked before any work
    capsys.readouterr()
    assert main(["batch", str(scen), "--workers", "1", "--out", str(out), "--png", str(tmp_path / "b.png")]) == 0
    captured = capsys.readouterr()
    assert captured.err.splitlines()[0] == "batch: running 1 scenarios on 1 workers"
    assert _has_colour(tmp_path / "b.png", "#009E73") > 50
    row = json.loads(out.read_text().splitlines()[1])
    traj = np.asarray(row["trajectory"])
    assert np.allclose(traj[0], [1.0, 1.0], atol=1e-3) and row["obstacles"] == []
    length = float(np.hypot(*np.diff(traj, axis=0).T).sum())
    # simplified within 2 cm of the run's path: a little shorter than what the robot travelled, never longer
    assert row["travelled_m"] - 0.05 <= length <= row["travelled_m"] + 1e-6


def test_result_scripts_exit_2_with_one_line_when_the_map_is_missing(root, tmp_path):
    import subprocess
    import sys

    res = subprocess.run([sys.executable, str(root / "scripts" / "bench_costmap.py"), str(tmp_path / "gone.yaml")],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 2 and res.stdout == ""
    assert res.stderr.count("\n") == 1 and "gone.yaml not found" in res.stderr and "../shared/extmaps" in res.stderr


def test_run_body_clearance_is_null_when_nothing_came_near(tmp_path, capsys):
    """Issue 15: a timed-out run far from walls printed the query's 0.6 m cap as '60.0 cm'."""
    out = tmp_path / "r.json"
    assert main(["run", "--map", "small", "--start", "1.5", "1.5", "0", "--goal", "6.5", "4", "0",
                 "--max-time", "1", "--json", str(out)]) == 1
    doc = json.loads(out.read_text())
    assert doc["status"] == "timeout" and doc["min_clearance_m"] is None
    assert "body clearance n/a" in capsys.readouterr().out


def test_run_start_and_goal_yaw_are_optional(tmp_path):
    out = tmp_path / "r.json"
    assert main(["run", "--map", "small", "--start", "1.0", "1.0", "--goal", "6.5", "4.0", "--json", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert doc["start"] == [1.0, 1.0, 0.0] and doc["goal"] == [6.5, 4.0, 0.0] and doc["status"] == "arrived"


def test_batch_applies_the_scenario_planner_tolerance(wall_map):
    """A scenario's NavFn tolerance reaches the closed loop in batch as in run (the goal is 0.14 m from a wall)."""
    from gpp_sim.experiments.batch import WorldCache, run_scenario
    from gpp_sim.experiments.scenarios import Scenario

    params = {"robot_radius": 0.22, "cost_scaling_factor": 3.0, "tolerance": 0.5, "planner": "navfn"}
    row = run_scenario(Scenario("tol", str(wall_map), (1.0, 1.5, 0.0), (2.26, 1.5, 0.0), "gpp", params),
                       cache=WorldCache(max_worlds=1))
    assert row["error"] is None and row["status"] == "arrived" and row["planner"] == "navfn"
    assert row["planned_goal"][:2] == pytest.approx((2.16, 1.5), abs=1e-9)
