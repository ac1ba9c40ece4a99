"""The BARN challenge as run.py runs it: scenario-level map edits (padding, blank map, finer grid,
walls), the worlds' cylinders against the grids, run.py's metric by hand, bad input, and closed-loop
runs of one challenge world and its DynaBARN-style twin."""

from __future__ import annotations

import importlib.util
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from gpp_sim.experiments import barn
from gpp_sim.map.costmap import TB3_BURGER_FOOTPRINT
from gpp_sim.errors import ConfigError
from gpp_sim.map.footprint import footprint_at
from gpp_sim.map.map_edit import MapEdit
from gpp_sim.map.maps import FREE, OCCUPIED, OccupancyMap
from gpp_sim.resources import maps_dir
from gpp_sim.experiments.scenarios import load_scenarios

ROOT = Path(__file__).resolve().parents[1]
SMALL = maps_dir() / "small.yaml"
CHALLENGE = ROOT / "maps" / "barn_challenge_scenarios.yaml"
DYNABARN = ROOT / "maps" / "dynabarn_scenarios.yaml"
MAPPED = ROOT / "maps" / "barn_challenge_mapped_scenarios.yaml"


def _script():
    spec = importlib.util.spec_from_file_location("make_barn_challenge", ROOT / "scripts" / "make_barn_challenge_scenarios.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


# --------------------------------------------------------------------------- map_edit

def test_map_edit_pads_with_free_cells_keeping_every_cell_in_place_and_burns_walls():
    occ = OccupancyMap.load(SMALL)
    res, (ox, oy) = occ.resolution, occ.origin[:2]
    w, h = occ.frame.size_m
    edit = MapEdit.from_entry({"pad": {"x_min": ox - 0.12, "x_max": ox + w + 0.3, "y_min": oy, "y_max": oy + h + 0.05},
                               "walls": [{"x_min": ox - 0.1, "x_max": ox - 0.01, "y_min": oy, "y_max": oy + 0.5}]}, "t")
    out = edit.apply(occ)
    # 0.12 m -> 3 whole cells on the left, 0.3 m -> 6 on the right, one on top, none below
    assert out.width == occ.width + 9 and out.height == occ.height + 1
    assert out.origin[0] == pytest.approx(ox - 3 * res) and out.origin[1] == pytest.approx(oy)
    inner = out.data[:occ.height, 3:3 + occ.width]
    assert np.array_equal(inner, occ.data)            # every old cell at the same world place
    ring = out.data.copy()
    ring[:occ.height, 3:3 + occ.width] = 99
    walls = np.zeros_like(ring, dtype=bool)
    walls[:10, 1:3] = True                            # centres x in [ox - 0.1, ox - 0.01]: cols 1, 2; y < 0.5: rows 0..9
    assert np.all(ring[walls] == OCCUPIED)
    assert np.all((ring[~walls] == FREE) | (ring[~walls] == 99))
    assert out.data.dtype == occ.data.dtype and occ.width == OccupancyMap.load(SMALL).width   # source left as is


@pytest.mark.parametrize("entry, field", [
    ({"pad": {"x_min": 1, "x_max": 0, "y_min": 0, "y_max": 1}}, "x_min < x_max"),
    ({"pad": {"x_min": 0, "x_max": 1, "y_min": 0}}, "exactly x_min, x_max, y_min, y_max"),
    ({"pad": {"x_min": 0, "x_max": "a", "y_min": 0, "y_max": 1}}, "'pad.x_max' must be a finite number"),
    ({"blank": "yes"}, "'blank' must be true or false"),
    ({"resolution": -0.05}, "'resolution' must be a cell size > 0"),
    ({"resolution": 0.03}, "'resolution' 0.03 must divide the map's cell size 0.05"),
    ({"walls": [{"x_min": 50, "x_max": 51, "y_min": 50, "y_max": 51}]}, "covers no cell centre"),
    ({"grow": 1}, "unknown key 'grow'"),
])
def test_bad_map_edit_is_a_config_error_naming_the_scenario_and_field_and_the_cli_exits_2(tmp_path, entry, field):
    import yaml

    doc = {"scenarios": [{"id": "bad-edit", "map": str(SMALL), "start": [0.5, 0.5, 0], "goal": [1.0, 1.0, 0],
                          "map_edit": entry}]}
    f = tmp_path / "s.yaml"
    f.write_text(yaml.safe_dump(doc))
    with pytest.raises(ConfigError) as exc:
        load_scenarios(f)
    assert "'bad-edit'" in str(exc.value) and field in str(exc.value)
    if entry.get("resolution") == 0.03:   # one CLI check: one line, exit 2, no traceback
        p = subprocess.run([sys.executable, "-m", "gpp_sim", "run", "--scenario", str(f), "--json", "-"],
                           capture_output=True, text=True)
        assert p.returncode == 2 and "Traceback" not in p.stderr
        assert len(p.stderr.strip().splitlines()) == 1 and field in p.stderr


def test_bench_refuses_an_edited_map_with_exit_2(tmp_path):
    import yaml

    f = tmp_path / "s.yaml"
    f.write_text(yaml.safe_dump({"scenarios": [{"id": "padded", "map": str(SMALL), "start": [0.5, 0.5, 0],
                                                "goal": [1.0, 1.0, 0], "map_edit": {"blank": True}}]}))
    p = subprocess.run([sys.executable, "-m", "gpp_sim", "bench", "--scenarios", str(f)], capture_output=True, text=True)
    assert p.returncode == 2 and "Traceback" not in p.stderr and "'padded' has a map_edit" in p.stderr


def test_bad_metric_is_a_config_error(tmp_path):
    import yaml

    for metric, field in (({"name": "barn"}, "missing key 'path_length'"),
                          ({"name": "barn", "path_length": 10, "max_speed": 0}, "'max_speed' must be a number > 0"),
                          ({"name": "spl", "path_length": 10}, "'metric' must be a mapping {name: barn")):
        f = tmp_path / "m.yaml"
        f.write_text(yaml.safe_dump({"scenarios": [{"id": "bad-metric", "map": str(SMALL), "start": [0.5, 0.5, 0],
                                                    "goal": [1, 1, 0], "metric": metric}]}))
        with pytest.raises(ConfigError, match=field) as exc:
            load_scenarios(f)
        assert "'bad-metric'" in str(exc.value)


# --------------------------------------------------------------------------- metric

def _run_py_path_length(path) -> float:
    """run.py, literally: path_coord_to_gazebo_coord, the start and goal inserted, segment sum."""
    RADIUS = 0.075
    r_shift = -RADIUS - (30 * RADIUS * 2)
    c_shift = RADIUS + 5
    pts = [(x * (RADIUS * 2) + r_shift, y * (RADIUS * 2) + c_shift) for x, y in path]
    pts = [(-2.25, 3.0)] + pts + [(-2.25 + 0, 3 + 10)]
    return sum(((a[0] - b[0]) ** 2 + (a[1] - b[1]) ** 2) ** 0.5 for a, b in zip(pts[:-1], pts[1:]))


def test_path_length_and_score_are_run_py_s():
    # by hand: (-2.25, 3) -> cell (13, 0) = (-2.625, 5.075) -> (13, 1) = (-2.625, 5.225) -> (-2.25, 13)
    hand = math.hypot(0.375, 2.075) + 0.15 + math.hypot(0.375, 7.775)
    assert barn.challenge_path_length(np.array([[13, 0], [13, 1]])) == pytest.approx(hand, abs=1e-12)
    rng = np.random.default_rng(3)
    path = np.column_stack([rng.integers(1, 29, 40), np.arange(40) % 30])
    assert barn.challenge_path_length(path) == pytest.approx(_run_py_path_length(path.tolist()), abs=1e-9)
    # nav_metric = success * optimal / clip(actual, 2 optimal, 8 optimal)
    assert barn.barn_score(True, 30.0, 10.0) == pytest.approx(10.0 / 30.0)
    assert barn.barn_score(True, 5.0, 10.0) == 0.5 and barn.barn_score(True, 100.0, 10.0) == 0.125
    assert barn.barn_score(False, 30.0, 10.0) == 0.0


def _straight(wait: float, speed: float, stop_at: float | None = None, t_end: float = 120.0, dt: float = 0.05):
    t = 0.013 + dt * np.arange(int(t_end / dt))
    s = np.clip((t - wait) * speed, 0.0, None)
    if stop_at is not None:
        s = np.minimum(s, stop_at)
    return np.column_stack([t, np.full_like(t, -2.25), 3.0 + s, np.full_like(t, 1.57)])


def test_metric_episode_is_run_py_s_on_a_trajectory():
    m = barn.BarnMetric(path_length=2.0, max_speed=0.2)      # optimal 10 s
    start, goal = barn.START, barn.goal_position()
    # waits 2 s, then 0.2 m/s straight at the goal: the clock starts at the first sample >= 0.1 m
    # (t = 2.513), the goal is within 1 m once 9 m are driven (t = 47.0), seen at the next poll
    tr = _straight(2.0, 0.2)
    t0 = 2.513
    polls = t0 + 0.1 * np.arange(1000)
    first = next(tp for tp in polls if 3.0 + 0.2 * (tr[tr[:, 0] <= tp + 1e-12][-1, 0] - 2.0) >= 12.0)
    r = m.evaluate(tr, start, goal, None)
    assert r["status"] == "succeeded" and r["success"]
    assert r["time_s"] == pytest.approx(first - t0, abs=1e-9) and r["time_s"] == pytest.approx(44.5, abs=0.11)
    assert r["score"] == pytest.approx(10.0 / r["time_s"])
    # a collision before the goal: 0; a robot that stops short: a timeout at the timeout
    r = m.evaluate(tr, start, goal, 20.0)
    assert r["status"] == "collided" and r["score"] == 0.0 and r["time_s"] == pytest.approx(20.0 - t0, abs=0.1)
    cut = tr[tr[:, 0] <= 20.02]                     # a run ends at its collision: the last row is the contact
    r = m.evaluate(cut, start, goal, float(cut[-1, 0]))
    assert r["status"] == "collided" and r["score"] == 0.0
    assert m.evaluate(cut, start, goal, None)["status"] == "unfinished"   # stopped (stuck) before the episode ended
    short = barn.BarnMetric(path_length=2.0, max_speed=0.2, timeout_s=30.0)
    r = short.evaluate(_straight(2.0, 0.2, stop_at=5.0), start, goal, None)
    assert r["status"] == "timeout" and r["score"] == 0.0 and r["time_s"] == pytest.approx(30.0, abs=1e-9)
    assert barn.BarnMetric(10.0).timeout == pytest.approx(100.0 * 2.0 / 0.22)   # run.py's 100 s at the Burger's speed
    assert m.evaluate(_straight(500.0, 0.2), start, goal, None)["status"] == "not_started"


# --------------------------------------------------------------------------- the scenario sets

def test_challenge_and_dynabarn_sets_are_in_step_with_their_script(extmaps, tmp_path):
    mod = _script()
    for out, dynamic in ((CHALLENGE, False), (DYNABARN, True)):
        fresh = tmp_path / out.name
        mod.make(extmaps / "barn", fresh, dynamic=dynamic)
        assert fresh.read_text() == out.read_text(), f"{out.name} is stale: run scripts/{Path(mod.__file__).name}"
    fresh = tmp_path / MAPPED.name
    mod.make_mapped(extmaps / "barn", fresh)
    assert fresh.read_text() == MAPPED.read_text()


def test_mapped_variant_holds_the_grid_and_the_containment_walls_in_its_padded_map(extmaps):
    scenarios = load_scenarios(MAPPED)
    assert len(scenarios) == 20 and all(not s.obstacles and s.metric.max_speed == 0.22 for s in scenarios)
    for s in scenarios[::2]:
        n = int(s.id.split("-")[2])
        grid = np.load(extmaps / "barn" / f"grid_{n}.npy")
        occ = s.load_map()
        assert occ.resolution == 0.05
        rows, cols = np.indices(occ.data.shape)
        x, y = occ.frame.cell_to_world(rows, cols)
        # oracle: a cell centre in the 4.5 m field square is occupied iff its BARN grid cell (r = x, c = y) is;
        # in the U's three rectangles it is a wall; everything else is the padding's free space
        in_field = (x > -4.5) & (x < 0.0) & (y > 5.1) & (y < 9.6)
        r = np.clip(np.floor((x + 4.5) / 0.15).astype(int), 0, 29)
        c = np.clip(np.floor((y - 5.1) / 0.15).astype(int), 0, 29)
        in_u = (((y <= 0.15) & (y >= 0)) | ((y <= 5.1) & (y >= 0.15) & ((x <= -4.35) | (x >= -0.15)))) \
            & (x >= -4.5) & (x <= 0.0)
        want = np.where(in_field, grid[r, c] == 1, in_u)
        assert np.array_equal(occ.data == OCCUPIED, want)
        for pose in (s.start, s.goal):
            rr, cc = occ.world_to_cell(*pose[:2])
            assert occ.data[rr, cc] == FREE


def test_the_sweep_holds_every_world_and_the_committed_set_is_its_first_ten(extmaps, tmp_path):
    mod = _script()
    folder = extmaps / "barn"
    sweep = tmp_path / "sweep" / "barn_all.yaml"
    assert mod.main(["--sweep", str(sweep)]) == 0
    everything = load_scenarios(sweep)
    ids = sorted({int(s.id.split("-")[2]) for s in everything})
    assert ids == sorted(int(p.stem.split("_")[1]) for p in folder.glob("path_*.npy")) and len(ids) == 252
    assert {s.planner for s in everything} == {"gpp", "navfn"} and len(everything) == 2 * len(ids)
    committed = load_scenarios(CHALLENGE)
    assert sorted({int(s.id.split("-")[2]) for s in committed}) == list(mod.FIRST_SET)
    by_id = {s.id: s for s in everything}
    for s in committed:
        t = by_id[s.id]
        assert (Path(t.map).resolve(), t.start, t.goal, t.obstacles, t.metric, t.map_edit, t.params) == (
            Path(s.map).resolve(), s.start, s.goal, s.obstacles, s.metric, s.map_edit, s.params)


def test_challenge_worlds_geometry_against_the_grids_and_run_py(extmaps, tmp_path):
    folder = extmaps / "barn"
    sweep = tmp_path / "barn_all.yaml"
    _script().main(["--sweep", str(sweep)])
    scenarios = load_scenarios(sweep)      # every shared world
    reach = max(math.hypot(x, y) for x, y in TB3_BURGER_FOOTPRINT)
    for s in scenarios[::2]:
        n = int(s.id.split("-")[2])
        assert Path(s.map).resolve() == (folder / f"barn_{n}.yaml").resolve()
        assert s.start == pytest.approx((-2.25, 3.0, 1.57)) and s.goal[:2] == pytest.approx((-2.25, 13.0))
        grid = np.load(folder / f"grid_{n}.npy")
        assert s.metric.path_length == pytest.approx(_run_py_path_length(np.load(folder / f"path_{n}.npy").tolist()),
                                                     abs=1e-4)
        assert s.metric.max_speed == 0.22
        # the robot's map: all free, 0.05 m, covering both footprints with room to spare
        occ = s.load_map()
        assert occ.resolution == 0.05 and not occ.data.any()
        (x0, y0), (w, h) = occ.origin[:2], occ.frame.size_m
        for pose in (s.start, s.goal):
            poly = footprint_at(TB3_BURGER_FOOTPRINT, pose)
            assert (poly[:, 0] > x0 + 0.5).all() and (poly[:, 0] < x0 + w - 0.5).all()
            assert (poly[:, 1] > y0 + 0.5).all() and (poly[:, 1] < y0 + h - 0.5).all()
        # every cylinder is a radius-0.075 obstacle; no map cell holds it
        c = np.array([o.pos for o in s.obstacles])
        assert all(o.shape == "cylinder" and o.radius == 0.075 for o in s.obstacles)
        field = c[c[:, 1] > 5.1]
        u = c[c[:, 1] < 5.1]
        # containment U: 30 cylinders along y = 0.075 and 33 a side at x = -0.075 and -4.425, up to the field
        assert len(u) == 96
        back = u[np.isclose(u[:, 1], 0.075)]
        assert len(back) == 30 and np.allclose(np.sort(back[:, 0]), -4.425 + 0.15 * np.arange(30))
        for x in (-0.075, -4.425):
            side = np.sort(u[np.isclose(u[:, 0], x) & ~np.isclose(u[:, 1], 0.075), 1])
            assert np.allclose(side, 0.225 + 0.15 * np.arange(33))
        # the start lies inside the U, its only way out through the field
        assert -4.425 + 0.075 + reach < s.start[0] < -0.075 - 0.075 - reach and 0.15 + reach < s.start[1] < 5.1
        # field cylinders sit on grid cell centres of obstacle cells; every obstacle cell with a free
        # 8-neighbour (or on the grid's edge) has one
        rc = np.round((field - [-4.425, 5.175]) / 0.15).astype(int)
        assert np.allclose(field, np.column_stack([-4.425 + 0.15 * rc[:, 0], 5.175 + 0.15 * rc[:, 1]]), atol=1e-9)
        assert grid[rc[:, 0], rc[:, 1]].all() and len({tuple(x) for x in rc}) == len(rc)
        have = np.zeros_like(grid, dtype=bool)
        have[rc[:, 0], rc[:, 1]] = True
        for r, cc in np.argwhere(grid == 1):
            nb = grid[max(r - 1, 0):r + 2, max(cc - 1, 0):cc + 2]
            edge = r in (0, 29) or cc in (0, 29)
            if edge or (nb == 0).any():
                assert have[r, cc], (n, r, cc)
        # start and goal footprints are clear of every cylinder
        for pose in (s.start, s.goal):
            assert np.hypot(*(c - pose[:2]).T).min() > reach + 0.075
    w0 = next(s for s in scenarios if s.id == "barn-challenge-0-gpp")
    assert len(w0.obstacles) == 209        # world_0.world holds unit_cylinder_0 .. unit_cylinder_208
    assert len(scenarios) == 504


def test_dynabarn_movers_are_generate_dynamic_barn_s(extmaps):
    mod = _script()
    dyn = {s.id: s for s in load_scenarios(DYNABARN)}
    still = {s.id.replace("barn-challenge", "dynabarn"): s for s in load_scenarios(CHALLENGE)}
    assert set(dyn) == set(still)
    counts = []
    for sid, s in dyn.items():
        assert s.obstacles == still[sid].obstacles and s.map_edit == still[sid].map_edit
        assert s.metric == still[sid].metric
        counts.append(len(s.actors))
        for a in s.actors:
            assert a.radius == 0.075 and a.mode == "pingpong" and len(a.waypoints) == 2
            assert 0.1 * 0.11 - 1e-4 <= a.speed <= 1.0 * 0.11 + 1e-4
            (ax, ay), (bx, by) = a.waypoints
            assert -4.5 <= min(ax, bx) and max(ax, bx) <= 0 and 5 <= min(ay, by) and max(ay, by) <= 9.5
            # from one side of the field's box to the opposite one
            assert {ax, bx} == {-4.5, 0.0} or {ay, by} == {5.0, 9.5}
    assert 2 <= min(counts) and max(counts) <= 5
    assert mod.movers(20) == mod.movers(20) and mod.movers(20) != mod.movers(0)


# --------------------------------------------------------------------------- closed loop

@pytest.mark.parametrize("sid", ["barn-challenge-20-gpp", "dynabarn-20-gpp"])
def test_closed_loop_barn_world_arrives_without_contact_and_scores(extmaps, sid):
    from gpp_sim.experiments.batch import WorldCache, run_scenario

    s = next(x for x in load_scenarios(DYNABARN if sid.startswith("dyna") else CHALLENGE) if x.id == sid)
    row = run_scenario(s, cache=WorldCache(max_worlds=1))
    assert row["error"] is None, row["error"]
    assert row["status"] == "arrived" and row["collisions"] == 0, row["message"]
    m = row["metric"]
    assert m["status"] == "succeeded" and m["success"] and 0.0 < m["time_s"] < row["sim_time_s"]
    assert m["score"] == pytest.approx(barn.barn_score(True, m["time_s"], s.metric.path_length / 0.22))
    assert row["collided_with"] is None
    # run.py's own score: the Jackal's 2 m/s optimum and 100 s timeout
    own = m["run_py"]
    assert own["status"] == "succeeded" and own["time_s"] == m["time_s"]
    assert own["optimal_time_s"] == pytest.approx(s.metric.path_length / 2.0)
    assert own["score"] == pytest.approx(barn.barn_score(True, m["time_s"], s.metric.path_length / 2.0))
    assert 0.125 < own["score"] < 0.5 and m["score"] == 0.5   # the 0.22 m/s version saturates; run.py's does not

    # the batch summary carries the challenge's mean score, counting a run that errored as 0
    from gpp_sim.experiments.batch import error_row, summarize_rows, summary_markdown

    failed = error_row(s, "boom", "exception")
    assert failed["metric"]["score"] == 0.0 and failed["metric"]["status"] == "error"
    summary = summarize_rows([row, failed])
    assert summary["overall"]["barn_score"]["mean"] == pytest.approx(m["score"] / 2)
    assert f"| {m['score'] / 2:.4f} |" in summary_markdown(summary)
    assert "BARN score" not in summary_markdown(summarize_rows([{k: v for k, v in row.items() if k != "metric"}]))

def test_run_py_own_score_uses_the_jackals_speed_and_timeout():
    m = barn.BarnMetric(path_length=12.0)                    # 0.22 m/s: optimal 54.5 s
    own = m.challenge_own()
    assert (own.max_speed, own.timeout, own.optimal_time_s) == (2.0, 100.0, 6.0)
    tr = _straight(1.0, 0.2, t_end=150.0)                    # 9 m (to within 1 m of the goal) at 0.2 m/s: 45 s
    a = m.evaluate(tr, (-2.25, 3.0), (-2.25, 13.0), None)
    b = own.evaluate(tr, (-2.25, 3.0), (-2.25, 13.0), None)
    assert a["success"] and b["success"] and a["time_s"] == b["time_s"]
    assert a["score"] == pytest.approx(0.5)                                    # clipped at 2 x optimal
    assert b["score"] == pytest.approx(6.0 / b["time_s"]) and 0.125 < b["score"] < 0.5   # within 2x-8x: it ranks time
    slow = _straight(1.0, 0.05, t_end=400.0)                 # 9 m (within 1 m of the goal) at 0.05 m/s: 180 s
    assert m.evaluate(slow, (-2.25, 3.0), (-2.25, 13.0), None)["success"]
    assert own.evaluate(slow, (-2.25, 3.0), (-2.25, 13.0), None)["status"] == "timeout"   # run.py's 100 s
