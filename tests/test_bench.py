"""Planner benchmark (``gpp_sim.experiments.bench`` and ``gpp-sim bench``).

Engine tests use small stand-in planners defined here (an exact octile Dijkstra,
a straight line, planners that fail) so that the figures have independent,
hand-checkable values; CLI tests run the real registry on small inputs.
"""

from __future__ import annotations

import heapq
import json
import math
from pathlib import Path

import numpy as np
import pytest

from gpp_sim.experiments import bench
from gpp_sim.cli import main
from gpp_sim.map.costmap import INSCRIBED, Costmap, CostmapParams
from gpp_sim.planner import make_planner
from gpp_sim.errors import ConfigError, InvalidPoseError, NoPathError
from gpp_sim.map.maps import OccupancyMap
from gpp_sim.planner import PlannerParams
from gpp_sim.planner.plan import traversal_cost_of_path
from gpp_sim.experiments.scenarios import Scenario, load_movingai_scen

ROOT = Path(__file__).resolve().parents[1]


# --------------------------------------------------------------------------- stand-in planners
class _Plan:
    def __init__(self, poses, expanded):
        self.poses = np.asarray(poses, dtype=np.float64)
        self.planning_time_s = 0.0
        self.diagnostics = {"expanded_forward": expanded, "expanded_backward": 0}


class OctileDijkstra:
    """Exact 8-connected shortest path through cell centres (no corner cutting), cost < INSCRIBED."""

    def plan(self, costmap, start, goal, *, clearance=True):
        f = costmap.frame
        free = costmap.cost < INSCRIBED
        s = f.world_to_cell(*start[:2])
        g = f.world_to_cell(*goal[:2])
        for what, (r, c) in (("start", s), ("goal", g)):
            if not (f.contains(r, c) and free[r, c]):
                raise InvalidPoseError(f"{what} blocked")
        dist = {s: 0.0}
        parent = {s: None}
        heap = [(0.0, s)]
        done = set()
        while heap:
            d, u = heapq.heappop(heap)
            if u in done:
                continue
            done.add(u)
            if u == g:
                break
            for dr in (-1, 0, 1):
                for dc in (-1, 0, 1):
                    if dr == dc == 0:
                        continue
                    v = (u[0] + dr, u[1] + dc)
                    if not (f.contains(*v) and free[v]):
                        continue
                    if dr and dc and not (free[u[0] + dr, u[1]] and free[u[0], u[1] + dc]):
                        continue
                    nd = d + (math.sqrt(2) if dr and dc else 1.0)
                    if nd < dist.get(v, math.inf):
                        dist[v] = nd
                        parent[v] = u
                        heapq.heappush(heap, (nd, v))
        if g not in done:
            raise NoPathError("unreachable")
        cells = []
        u = g
        while u is not None:
            cells.append(u)
            u = parent[u]
        cells.reverse()
        xy = [f.cell_to_world(r, c) for r, c in cells]
        return _Plan([(x, y, 0.0) for x, y in xy], len(done))


class Straight:
    """Two poses, start and goal (ignores obstacles)."""

    def plan(self, costmap, start, goal, *, clearance=True):
        return _Plan([tuple(start), tuple(goal)], 0)


class Failing:
    def __init__(self, exc):
        self.exc = exc

    def plan(self, costmap, start, goal, *, clearance=True):
        raise self.exc


class SoftFail:
    """Reports failure in the plan (ok False) instead of raising."""

    def plan(self, costmap, start, goal, *, clearance=True):
        p = _Plan([], 0)
        p.ok, p.error = False, "soft: gave up"
        return p


def factory(name, **overrides):
    table = {"octile": OctileDijkstra, "straight": Straight, "soft": SoftFail,
             "nopath": lambda: Failing(NoPathError("nopath: goal unreachable")),
             "buggy": lambda: Failing(RuntimeError("kernel exploded"))}
    if name not in table:
        raise ConfigError(f"unknown planner {name!r}")
    return table[name]()


def paper_factory(name, **overrides):
    """Maps the registry names onto stand-ins so the phase tables can be checked."""
    return {"gpp": OctileDijkstra, "astar-pf": OctileDijkstra, "relaxed-astar": Straight,
            "navfn": Straight, "global-planner": Straight, "wavefront": OctileDijkstra}[name]()


@pytest.fixture(scope="module")
def den312d(extmaps):
    return extmaps / "movingai" / "den312d.map", extmaps / "movingai" / "den312d.scen"


def box_map(tmp_path=None) -> OccupancyMap:
    """40 x 30 cells at 0.1 m: a border wall and one interior wall with a gap."""
    data = np.zeros((30, 40), np.int8)
    data[0, :] = data[-1, :] = data[:, 0] = data[:, -1] = 100
    data[5:30, 20] = 100
    return OccupancyMap.from_array(data, resolution=0.1, origin=(-1.0, 2.0), source="box")


# --------------------------------------------------------------------------- MovingAI rows
def test_movingai_ratio_rows_hand_checked(den312d):
    map_path, scen_path = den312d
    scen = load_movingai_scen(scen_path)[:3]
    res = bench.run_benchmark(scen, planners=["octile", "straight"], repeat=2, factory=factory)
    rows = {(r["planner"], r["pair"]): r for r in res.doc["results"]}
    # den312d.scen lines 2-4 (x = column, y = row from the top, 81 rows): optimal octile lengths,
    # straight-line start-goal distances computed by hand, and their ratios.
    hand = [((61, 40), (8, 14), 66.69848480, math.sqrt(53 ** 2 + 26 ** 2), 0.8850859),
            ((7, 75), (60, 38), 78.52691193, math.sqrt(53 ** 2 + 37 ** 2), 0.8231248),
            ((3, 10), (51, 28), 56.04163055, math.sqrt(48 ** 2 + 18 ** 2), 0.9147489)]
    for k, ((sx, sy), (gx, gy), opt, straight, ratio) in enumerate(hand):
        r = rows[("straight", k)]
        assert r["start"][:2] == [sx + 0.5, 81 - 1 - sy + 0.5]
        assert r["goal"][:2] == [gx + 0.5, 81 - 1 - gy + 0.5]
        assert r["optimal_length"] == pytest.approx(opt, abs=1e-9)
        assert r["path_length_m"] == pytest.approx(straight, abs=1e-9)
        assert r["length_ratio"] == pytest.approx(ratio, abs=1e-7)
        # an exact octile planner through cell centres reproduces the published optimum
        o = rows[("octile", k)]
        assert o["ok"] and o["length_ratio"] == pytest.approx(1.0, abs=1e-7)
        assert o["min_clearance_m"] >= 1.0          # point robot: cell centres never on lethal cells
    assert res.doc["costmap_params"][str(map_path)]["inflation_radius"] == 0.0


def test_movingai_with_real_planners(den312d):
    """The registry's planners on den312d: every ratio is path length / published optimum."""
    _, scen_path = den312d
    scen = load_movingai_scen(scen_path)[10:13]
    res = bench.run_benchmark(scen, planners=list(bench.DEFAULT_PLANNERS), repeat=1)
    for r in res.doc["results"]:
        assert r["ok"], r
        assert r["length_ratio"] == pytest.approx(r["path_length_m"] / r["optimal_length"], rel=1e-12)
        # continuous paths may cut the octile optimum a little; none is wildly longer
        assert 0.9 < r["length_ratio"] < 1.5, r


# --------------------------------------------------------------------------- metrics
def test_heading_changes_skip_zero_length_and_count_sharp_turns():
    xy = np.array([[0, 0], [1, 0], [1, 0], [2, 0], [2, 1], [3, 2], [3, 2]], float)
    total, sharp = bench.heading_changes(xy)
    assert total == pytest.approx(math.pi / 2 + math.pi / 4)
    assert sharp == 1                                  # the 90 deg turn; exactly 45 deg does not count
    back = np.array([[0, 0], [1, 0], [0, 0]], float)   # reversal: pi, wrapped correctly
    assert bench.heading_changes(back) == (pytest.approx(math.pi), 1)
    assert bench.heading_changes(np.array([[0, 0], [0, 0]], float)) == (0.0, 0)


def test_path_metrics_against_independent_oracles():
    occ = box_map()
    cm = Costmap.from_occupancy(occ, CostmapParams())
    ctx = bench.MapContext.build("box", occ, CostmapParams(), PlannerParams())
    plan = OctileDijkstra().plan(cm, (0.05, 2.45, 0.0), (2.55, 2.45, 0.0))
    m = bench.path_metrics(plan.poses, ctx)
    p = plan.poses
    assert m["path_size"] == len(p)
    assert m["path_length_m"] == pytest.approx(np.hypot(*np.diff(p[:, :2], axis=0).T).sum())
    # clearance: brute force over every lethal cell centre, taken at the cells under the poses
    lr, lc = np.nonzero(cm.cost == 254)
    lx, ly = cm.frame.cell_to_world(lr, lc)
    cells = [cm.frame.world_to_cell(x, y) for x, y in p[:, :2]]
    centres = np.array([cm.frame.cell_to_world(r, c) for r, c in cells])
    brute = min(np.hypot(lx - cx, ly - cy).min() for cx, cy in centres)
    assert m["min_clearance_m"] == pytest.approx(brute, abs=1e-12)
    # traversal cost, exactly: a centre-to-centre grid move spends half its length in each cell,
    # costed by ROS global_planner's mapping (neutral 50 + 3 * value, capped at 252)
    hand = 0.0
    for (r0, c0), (r1, c1) in zip(cells[:-1], cells[1:]):
        c_a, c_b = (min(50 + 3.0 * int(cm.cost[r, c]), 252.0) for r, c in ((r0, c0), (r1, c1)))
        hand += math.hypot(r1 - r0, c1 - c0) * (c_a + c_b) / 2
    assert m["blocked_length_m"] == 0.0
    assert m["traversal_cost"] == pytest.approx(hand, rel=1e-12)
    # the planner package's function is the same integration (one definition)
    cell_cost = np.minimum(50 + 3.0 * cm.cost.astype(float), 252.0)
    assert traversal_cost_of_path(p, cell_cost, cm.frame) == pytest.approx(hand, rel=1e-12)
    # a straight segment through the wall (row 6): the lethal cell and the two inscribed cells beside it
    m2 = bench.path_metrics(np.array([[0.05, 2.65, 0], [2.55, 2.65, 0]]), ctx)
    assert m2["blocked_length_m"] == pytest.approx(0.3, abs=1e-9)
    assert m2["min_clearance_m"] == 0.0


# --------------------------------------------------------------------------- engine contract
def _scen_on_box(n=3):
    occ = box_map()
    pts = [((0.05, 2.45, 0.0), (2.55, 2.45, 1.0)), ((-0.45, 4.45, 0.0), (0.55, 3.05, 0.0)),
           ((1.55, 3.55, 0.0), (2.45, 4.45, 0.0))]
    return occ, [Scenario(f"box-{k}", "box", s, g) for k, (s, g) in enumerate(pts[:n])]


def test_json_contract_keys_and_failed_rows():
    occ, scen = _scen_on_box()
    res = bench.run_benchmark(scen, planners=["octile", "nopath", "buggy", "straight", "soft"], repeat=3,
                              maps={"box": occ}, factory=factory)
    doc = json.loads(json.dumps(bench.json_ready(res.doc), allow_nan=False))
    assert {"map", "planners", "results", "summary"} <= set(doc)
    assert doc["map"] == "box" and doc["planners"] == ["octile", "nopath", "buggy", "straight", "soft"]
    assert len(doc["results"]) == 3 * 5
    for r in doc["results"]:
        assert {"planner", "pair", "ok", "planning_time_s", "path_size", "path_length_m", "min_clearance_m",
                "traversal_cost", "heading_change_rad_per_m", "turns_over_45deg", "cells_expanded",
                "optimal_length", "length_ratio", "error"} <= set(r)
        assert set(r["planning_time_s"]) >= {"median", "min", "max"}
        if r["planner"] in ("octile", "straight"):
            t = r["planning_time_s"]
            assert r["ok"] and r["error"] is None and len(t["samples"]) == 3
            assert t["min"] <= t["median"] <= t["max"]
            assert r["optimal_length"] is None and r["length_ratio"] is None
        else:
            assert r["ok"] is False and r["path_size"] is None and r["planning_time_s"]["median"] is None
    errs = {r["planner"]: r["error"] for r in doc["results"] if not r["ok"]}
    assert errs["nopath"] == "nopath: goal unreachable"
    assert "RuntimeError" in errs["buggy"] and "kernel exploded" in errs["buggy"]
    assert errs["soft"] == "soft: gave up"
    s = doc["summary"]
    for name in doc["planners"]:
        assert {"pt_median_s", "ps_mean", "length_mean_m", "success_rate"} <= set(s[name])
    assert s["octile"]["success_rate"] == 1.0 and s["nopath"]["success_rate"] == 0.0
    oct_rows = [r for r in doc["results"] if r["planner"] == "octile"]
    assert s["octile"]["ps_mean"] == pytest.approx(np.mean([r["path_size"] for r in oct_rows]))
    assert s["octile"]["pt_median_s"] == pytest.approx(np.median([r["planning_time_s"]["median"] for r in oct_rows]))
    # the octile path around the wall: expansions come from the plan's diagnostics
    assert all(r["cells_expanded"] > 0 for r in oct_rows)


def test_relative_improvement_reproduces_the_papers_headline():
    """Tables 3-5 as three 'pairs': the per-term mean of (baseline - gpp) / baseline is 60.3 % / 9.0 %."""
    tables = [{"gpp": (0.065486, 2165), "wavefront": (0.103634, 2859), "navfn": (0.236587, 2928)},
              {"gpp": (0.107653, 4351), "wavefront": (0.192431, 4373), "navfn": (0.806832, 4480)},
              {"gpp": (0.124785, 5088), "wavefront": (0.192135, 5097), "navfn": (0.937977, 5100)}]
    rows = [{"planner": p, "pair": k, "ok": True, "planning_time_s": {"median": pt}, "path_size": ps}
            for k, t in enumerate(tables) for p, (pt, ps) in t.items()]
    imp = bench.improvement(rows, ["gpp", "wavefront", "navfn"])
    assert imp["phases"]["phase2"]["pt_percent"] == pytest.approx(60.3, abs=0.05)
    assert imp["phases"]["phase2"]["ps_percent"] == pytest.approx(9.0, abs=0.05)
    wf = [(t["wavefront"][0] - t["gpp"][0]) / t["wavefront"][0] for t in tables]
    assert imp["baselines"]["wavefront"]["pt_percent"] == pytest.approx(100 * sum(wf) / 3)
    assert imp["baselines"]["wavefront"]["pt_percent_of_medians"] == pytest.approx(100 * (1 - 0.107653 / 0.192135))
    # a pair where one side failed is left out of that baseline's mean
    rows[3]["ok"] = False
    assert bench.improvement(rows, ["gpp", "wavefront", "navfn"])["baselines"]["wavefront"]["pairs"] == 2


def _tables(md: str) -> dict[str, list[dict[str, str]]]:
    """Markdown tables by the nearest '## ' heading plus a running index."""
    out: dict[str, list] = {}
    heading, k, lines = "", 0, md.splitlines()
    i = 0
    while i < len(lines):
        if lines[i].startswith("## "):
            heading, k = lines[i][3:], 0
        if lines[i].startswith("| ") and i + 1 < len(lines) and lines[i + 1].startswith("|---"):
            head = [c.strip() for c in lines[i].strip("|").split("|")]
            body = []
            i += 2
            while i < len(lines) and lines[i].startswith("| "):
                body.append(dict(zip(head, (c.strip() for c in lines[i].strip("|").split("|")))))
                i += 1
            out[f"{heading}#{k}"] = body
            k += 1
            continue
        i += 1
    return out


def test_markdown_phase_tables_read_back_from_json():
    occ, scen = _scen_on_box()
    res = bench.run_benchmark(scen, planners=list(bench.DEFAULT_PLANNERS), repeat=2, maps={"box": occ},
                              factory=paper_factory)
    doc = bench.json_ready(res.doc)
    md = bench.to_markdown(doc, command="gpp-sim bench --map box")
    t = _tables(md)
    p1, p2 = bench.PHASES[0][1], bench.PHASES[1][1]
    assert [r["Planner"] for r in t[f"{p1}#0"]] == ["gpp", "astar-pf", "relaxed-astar"]
    assert [r["Planner"] for r in t[f"{p2}#0"]] == ["gpp", "wavefront", "navfn"]
    for title, members in ((p1, ("gpp", "astar-pf", "relaxed-astar")), (p2, ("gpp", "wavefront", "navfn"))):
        for line in t[f"{title}#0"]:
            s = doc["summary"][line["Planner"]]
            assert line["PT median (s)"] == f"{s['pt_median_s']:.6f}"
            assert float(line["PS mean (waypoints)"]) == pytest.approx(s["ps_mean"], abs=0.05)
            assert line["Success rate"] == "1.000"
        per_pair = t[f"{title}#1"]
        assert len(per_pair) == 3 * len(members)
        by = {(r["pair"], r["planner"]): r for r in doc["results"]}
        for line in per_pair:
            r = by[(int(line["Pair"]), line["Planner"])]
            assert line["PT median (s)"] == f"{r['planning_time_s']['median']:.6f}"
            assert int(line["PS (waypoints)"]) == r["path_size"]
            assert float(line["Length (m)"]) == pytest.approx(r["path_length_m"], abs=5e-4)
            assert line["Turns > 45 deg"] == str(r["turns_over_45deg"])
        imp = t[f"{title}#2"]
        for line in imp:
            v = doc["improvement"]["baselines"][line["Baseline"]]
            assert float(line["PT improvement (%)"]) == pytest.approx(v["pt_percent"], abs=0.05)
            if line["Baseline"] == "wavefront":  # segment waypoints: a PS ratio would mean nothing
                assert line["PS improvement (%)"].startswith("n/a")
            else:
                assert float(line["PS improvement (%)"]) == pytest.approx(v["ps_percent"], abs=0.05)
            assert float(line["PT, 1 - median ratio (%)"]) == pytest.approx(v["pt_percent_of_medians"], abs=0.05)
    # the stand-ins make gpp (octile) and straight-line "navfn" differ in PS by a known amount
    ps = {(r["planner"], r["pair"]): r["path_size"] for r in doc["results"]}
    want = 100 * np.mean([(2 - ps[("gpp", k)]) / 2 for k in range(3)])
    assert doc["improvement"]["baselines"]["navfn"]["ps_percent"] == pytest.approx(want)
    assert "(baseline - gpp) / baseline" in md


def test_pt_times_the_planning_not_the_plans_own_clearance_measurement(monkeypatch):
    """PT is the time making the path (``gpp-sim plan``'s planning_time_s): the timed calls skip the
    plan's clearance measurement, which only the warm-up plan (whose path is measured) makes; the
    row's clearance is still the metric's."""
    from gpp_sim.planner import planners as planner_module

    calls = []
    real = planner_module.path_min_clearance

    def counted(*args, **kwargs):
        calls.append(1)
        return real(*args, **kwargs)

    def built(name, **overrides):       # a planner's construction warms its kernels with a plan: not counted
        before = len(calls)
        planner = make_planner(name, **overrides)
        del calls[before:]
        return planner

    monkeypatch.setattr(planner_module, "path_min_clearance", counted)
    occ, scen = _scen_on_box(2)
    res = bench.run_benchmark(scen, planners=["gpp", "navfn"], repeat=3, maps={"box": occ}, factory=built)
    rows = res.doc["results"]
    assert len(rows) == 4 and all(r["ok"] for r in rows)
    assert len(calls) == 4          # one warm-up per row, none of the 12 timed plans
    assert all(r["min_clearance_m"] is not None and r["min_clearance_m"] > 0 for r in rows)


def test_png_draws_every_planner(tmp_path):
    import matplotlib.image as mpimg

    occ, scen = _scen_on_box(2)
    res = bench.run_benchmark(scen, planners=["gpp", "navfn"], repeat=1, maps={"box": occ}, factory=paper_factory)
    out = bench.plot_paths(res, tmp_path / "paths.png")
    img = mpimg.imread(out)[..., :3]
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    for hexcol in (bench.PLANNER_COLOURS["gpp"], bench.PLANNER_COLOURS["navfn"]):
        rgb = np.array([int(hexcol[i:i + 2], 16) / 255 for i in (1, 3, 5)])
        assert (np.abs(img - rgb).max(axis=-1) < 0.15).sum() > 100, hexcol


# --------------------------------------------------------------------------- CLI
def _one_line_error(capsys, argv) -> str:
    rc = main(argv)
    err = capsys.readouterr().err
    assert rc == 2, err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    return err


def test_cli_bad_inputs_exit_2_with_one_line(tmp_path, capsys, den312d):
    map_path, _ = den312d
    small = str(ROOT / "maps" / "small.yaml")
    err = _one_line_error(capsys, ["bench", "--map", small, "--pairs", "1", "--planners", "gpp,dijkstra9"])
    assert "dijkstra9" in err
    bad = tmp_path / "bad.scen"
    bad.write_text("version 1\n0\tden312d.map\t65\t81\t1\t1\t2\t2\t1.4\n0\tden312d.map\t65\t81\t1\t1\t2\n")
    err = _one_line_error(capsys, ["bench", "--map", str(map_path), "--scenarios", str(bad)])
    assert "line 3" in err
    nan = tmp_path / "nan.scen"
    nan.write_text("version 1\n0\tden312d.map\t65\t81\t1\tx\t2\t2\t1.4\n")
    assert "line 2" in _one_line_error(capsys, ["bench", "--map", str(map_path), "--scenarios", str(nan)])
    off = tmp_path / "off.scen"
    off.write_text("version 1\n0\tden312d.map\t65\t81\t1\t1\t70\t2\t1.4\n")
    assert "outside" in _one_line_error(capsys, ["bench", "--map", str(map_path), "--scenarios", str(off)])
    y = tmp_path / "s.yaml"
    y.write_text(f"scenarios:\n  - id: a\n    map: {small}\n    start: [1.0, 1.0]\n")
    assert "'goal'" in _one_line_error(capsys, ["bench", "--scenarios", str(y)])
    y.write_text("scenarios:\n  - id: a\n    start: [1, 1\n")
    assert "line" in _one_line_error(capsys, ["bench", "--scenarios", str(y)])
    y.write_text(f"scenarios:\n  - id: far\n    map: {small}\n    start: [1.0, 1.0]\n    goal: [500.0, 1.0]\n")
    err = _one_line_error(capsys, ["bench", "--scenarios", str(y)])
    assert "far" in err and "outside" in err
    assert "--map" in _one_line_error(capsys, ["bench", "--pairs", "2"])
    assert "repeat" in _one_line_error(capsys, ["bench", "--map", small, "--pairs", "1", "--repeat", "0"])
    assert "use_grid_pth" in _one_line_error(capsys, ["bench", "--map", small, "--set", "use_grid_pth=true"])
    assert "use_grid_path" in _one_line_error(capsys, ["bench", "--map", small, "--set", "use_grid_path=3"])
    assert "--rows" in _one_line_error(capsys, ["bench", "--map", small, "--pairs", "2", "--rows", "a:b"])


def test_cli_failing_pair_is_an_ok_false_row(tmp_path, capsys):
    small = ROOT / "maps" / "small.yaml"
    occ = OccupancyMap.load(small)
    r, c = np.argwhere(occ.data == 100)[0]
    wx, wy = occ.cell_to_world(int(r), int(c))
    free = np.argwhere(Costmap.from_occupancy(occ).cost == 0)
    (fr, fc), (gr, gc) = free[len(free) // 3], free[2 * len(free) // 3]
    s = occ.cell_to_world(int(fr), int(fc))
    g = occ.cell_to_world(int(gr), int(gc))
    y = tmp_path / "s.yaml"
    y.write_text("scenarios:\n"
                 f"  - {{id: wall, map: {small}, start: [{wx}, {wy}], goal: [{g[0]}, {g[1]}]}}\n"
                 f"  - {{id: fine, map: {small}, start: [{s[0]}, {s[1]}], goal: [{g[0]}, {g[1]}]}}\n")
    rc = main(["bench", "--scenarios", str(y), "--planners", "gpp,relaxed-astar", "--repeat", "1", "--json", "-"])
    out = capsys.readouterr()
    assert rc == 0, out.err
    doc = json.loads(out.out)                       # --json -: stdout is the JSON document only
    rows = {(r["scenario_id"], r["planner"]): r for r in doc["results"]}
    for p in ("gpp", "relaxed-astar"):
        assert rows[("wall", p)]["ok"] is False and "lethal" in rows[("wall", p)]["error"]
        assert rows[("wall", p)]["error_type"] == "InvalidPoseError"
        assert rows[("fine", p)]["ok"] is True
    assert doc["summary"]["gpp"]["success_rate"] == 0.5


def test_cli_end_to_end_reports(tmp_path, capsys):
    small = str(ROOT / "maps" / "small.yaml")
    js, md, png = tmp_path / "b.json", tmp_path / "b.md", tmp_path / "b.png"
    rc = main(["bench", "--map", small, "--pairs", "2", "--seed", "3", "--min-distance", "2", "--repeat", "2",
               "--json", str(js), "--markdown", str(md), "--png", str(png)])
    out = capsys.readouterr().out
    assert rc == 0
    doc = json.loads(js.read_text())
    assert doc["planners"] == list(bench.DEFAULT_PLANNERS) and doc["pairs"] == 2
    assert all(r["ok"] for r in doc["results"]), [r["error"] for r in doc["results"]]
    assert doc["command"].startswith("gpp-sim bench --map ") and "--seed 3" in doc["command"]
    text = md.read_text()
    assert bench.PHASES[0][1] in text and bench.PHASES[1][1] in text and doc["command"] in text
    assert png.read_bytes()[:4] == b"\x89PNG"
    assert "gpp vs navfn" in out and f"wrote {md}" in out
    # same seed, same pairs
    rc = main(["bench", "--map", small, "--pairs", "2", "--seed", "3", "--min-distance", "2", "--repeat", "1",
               "--planners", "gpp", "--json", "-"])
    again = json.loads(capsys.readouterr().out)
    assert [r["start"] for r in again["results"]] == [r["start"] for r in doc["results"] if r["planner"] == "gpp"]


def test_cli_scen_file_on_a_ros_map_uses_pixel_centres(tmp_path, capsys):
    """A .scen on a ROS map: x, y are image column and row (row 0 at the top); optimal 0 = unknown."""
    small = ROOT / "maps" / "small.yaml"
    occ = OccupancyMap.load(small)
    cm = Costmap.from_occupancy(occ)
    free = np.argwhere(cm.cost == 0)                     # data rows, bottom-up
    (r0, c0), (r1, c1) = free[len(free) // 4], free[3 * len(free) // 4]
    H = occ.height
    lines = ["version 1",
             f"0\tsmall.pgm\t{occ.width}\t{H}\t{c0}\t{H - 1 - r0}\t{c1}\t{H - 1 - r1}\t0",
             f"1\tsmall.pgm\t{occ.width}\t{H}\t{c1}\t{H - 1 - r1}\t{c0}\t{H - 1 - r0}\t0"]
    scen = tmp_path / "small.scen"
    scen.write_text("\n".join(lines) + "\n")
    rc = main(["bench", "--map", str(small), "--scenarios", str(scen), "--planners", "gpp", "--repeat", "1",
               "--rows", "1:", "--json", "-"])
    out = capsys.readouterr()
    assert rc == 0, out.err
    doc = json.loads(out.out)
    assert doc["pairs"] == 1                            # --rows 1: keeps the second line only
    (row,) = doc["results"]
    assert row["ok"] and row["optimal_length"] is None and row["length_ratio"] is None
    assert row["start"][:2] == pytest.approx([(c1 + 0.5) * 0.05, (r1 + 0.5) * 0.05], abs=1e-12)
    assert row["goal"][:2] == pytest.approx([(c0 + 0.5) * 0.05, (r0 + 0.5) * 0.05], abs=1e-12)


def test_text_summary_gives_no_ps_percentage_against_the_waypoint_planner():
    from gpp_sim.experiments.bench import text_summary

    row = {"pt_median_s": 0.01, "ps_mean": 10.0, "length_mean_m": 5.0, "min_clearance_m": 0.2, "ok": 1, "pairs": 1}
    doc = {"planners": ["gpp", "wavefront", "navfn"], "summary": {p: row for p in ("gpp", "wavefront", "navfn")},
           "improvement": {"baselines": {"wavefront": {"pt_percent": 80.0, "ps_percent": -25081.7, "pairs": 1},
                                         "navfn": {"pt_percent": 20.0, "ps_percent": 5.0, "pairs": 1}}},
           "wall_time_s": 1.0}
    text = text_summary(doc)
    assert "-25081.7" not in text and "gpp vs wavefront: PT 80.0 %, PS n/a" in text
    assert "gpp vs navfn: PT 20.0 %, PS 5.0 %" in text


def test_run_in_checkout_uses_the_checkouts_own_modules_only(tmp_path):
    """A child on a checkout that lacks a package (an old commit without gpp_sim.nav) must not get
    this tree's through the editable install's finder, and imports the checkout's gpp_sim."""
    import subprocess

    from gpp_sim.experiments.bench import run_in_checkout

    (tmp_path / "gpp_sim").mkdir()
    (tmp_path / "gpp_sim" / "__init__.py").write_text("")
    out = run_in_checkout(tmp_path, "import sys, gpp_sim; print(gpp_sim.__file__, sys.argv[1])", "arg")
    assert out.split() == [str(tmp_path / "gpp_sim" / "__init__.py"), "arg"]
    with pytest.raises(subprocess.CalledProcessError) as exc:
        run_in_checkout(tmp_path, "import gpp_sim.nav")
    assert "No module named 'gpp_sim.nav'" in exc.value.stderr
