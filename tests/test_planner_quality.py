"""gpp's quality bound on random cluttered maps (gpp_sim.map.clutter): no gpp path costs more than
1.02x, nor is more than 1.05x longer than, the path over the exact potential (``heuristic: none``).
A CI-sized subset of the set scripts/gpp_quality.py measures (120 x 160 and 300 x 400 cells), and two
a map outside it."""

from __future__ import annotations

import numpy as np
import pytest

from gpp_sim.map.clutter import cluttered_map, reachable_pairs
from gpp_sim.map.costmap import Costmap, CostmapParams
from gpp_sim.map.grid import GridFrame
from gpp_sim.planner import make_planner, traversal_cost_of_path
from gpp_sim.planner.costs import traversal_cost

#: 8 maps of the script's set (seed 104 was over: the descent, docs/planner.md) and one of
#: 300 x 400, plus one from outside it where gpp met on the wrong one of two routes whose
#: potential sums are 0.2 % apart (seed 323: 1.081 x the cost, 1.31 x the length) until the plan
#: compared the paths through both (``meeting_routes``)
CASES = [(100 + k, 120, 160) for k in range(8)] + [(112, 300, 400), (323, 120, 160)]


def case_map(seed, h, w):
    rng = np.random.default_rng(seed)
    occ = cluttered_map(rng, h, w)
    cm = Costmap.from_occupancy(occ, CostmapParams(), frame=GridFrame(w, h, 0.05))
    hf = traversal_cost(cm.cost)
    return cm, hf, reachable_pairs(cm, np.isfinite(hf), rng, 4)


def test_cluttered_maps_have_walls_and_reachable_pairs():
    cm, hf, pairs = case_map(100, 120, 160)
    assert (cm.cost == 254).mean() > 0.05 and len(pairs) == 4
    exact = make_planner("gpp", heuristic="none")
    for s, g in pairs:
        assert exact.plan(cm, s, g).ok


@pytest.mark.parametrize("seed, h, w", CASES)
def test_gpp_within_bounds_of_exact_potential_path(seed, h, w):
    cm, hf, pairs = case_map(seed, h, w)
    exact, gpp = make_planner("gpp", heuristic="none"), make_planner("gpp")
    for s, g in pairs:
        e, p = exact.plan(cm, s, g), gpp.plan(cm, s, g)
        assert p.path_length_m <= 1.05 * e.path_length_m, (s, g)
        assert traversal_cost_of_path(p.poses, hf, cm.frame) <= 1.02 * traversal_cost_of_path(e.poses, hf, cm.frame), (s, g)


def _script(name):
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "scripts" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_quality_script_sizes_seeds_and_a_variant_equal_to_the_reference(capsys):
    """gpp_quality.py: the set's sizes for seeds 100-118, the cycle through them beyond (seeds
    100-399: 192 / 63 / 30 / 15 maps of each size), and the exact planner as a variant is the
    reference itself: no pair over, ratios exactly 1."""
    q = _script("gpp_quality")
    assert [q.map_size(s, "cycle") for s in (100, 111, 112, 116, 118, 119, 131, 135, 323)] == [
        (120, 160), (120, 160), (300, 400), (600, 600), (1000, 1000), (120, 160), (300, 400), (600, 600), (300, 400)]
    assert q.map_size(323, "small") == (120, 160)
    from collections import Counter
    assert Counter(q.map_size(s, "cycle") for s in q.seed_range("100-399")) == {
        (120, 160): 192, (300, 400): 63, (600, 600): 30, (1000, 1000): 15}
    with pytest.raises(SystemExit, match="LAST is below FIRST"):
        q.seed_range("399-100")
    assert q.main(["--seeds", "100-101", "--variant", "heuristic=none"]) == 0
    out = capsys.readouterr().out
    assert "8 pairs, map seeds 100-101" in out
    assert "gpp heuristic=none: pairs over 0, worst length 1.0000x, worst cost 1.0000x" in out


def test_bench_vs_ros_spread_and_a_bad_set_name(capsys):
    """bench_vs_ros.py's per-set summary (median, quartiles, range) and its bad input (exit 2,
    one line naming the value and the choices; before any C++ build or map is touched)."""
    b = _script("bench_vs_ros")
    assert b.spread([0.5, 0.1, 0.3, 0.2, 0.4]) == "0.300 (quartiles 0.150-0.450, range 0.100-0.500)"
    assert b.main(["--sets", "short"]) == 2
    assert "--sets: unknown set 'short'; use script, long" in capsys.readouterr().err
    assert b.main(["--maps", "hospital,house"]) == 2
    assert "--maps: unknown map 'house'; use hospital, warehouse, willow" in capsys.readouterr().err


def test_bench_plan_lifts_totals_and_bad_pairs(capsys):
    """bench_plan_lifts.py: its totals are the routes' sums, and a route count below 1 is bad input
    (exit 2, one line naming the option and the range) before any run starts."""
    s = _script("bench_plan_lifts")
    rows = [{"status": "arrived", "plans": 3, "kernel_calls": 5, "lifted": 1, "settled": 100, "plan_cpu_s": 0.25},
            {"status": "arrived", "plans": 2, "kernel_calls": 2, "lifted": 0, "settled": 40, "plan_cpu_s": 0.5}]
    s.report("x", rows)
    out = capsys.readouterr().out.splitlines()
    assert out[-1] == ('x total: {"plans": 5, "kernel_calls": 7, "lifted": 1, "settled": 140, '
                       '"plan_cpu_s": 0.75}')
    assert s.main(["--pairs", "0"]) == 2
    assert capsys.readouterr().err.strip() == "bench_plan_lifts: --pairs 0: must be at least 1"
    assert s.same_plans([{"plans_sha1": "a"}, {"plans_sha1": "b"}], [{"plans_sha1": "a"}, {"plans_sha1": "c"}]) == [
        True, False]


def test_bench_gpp_kernel_pairs_and_bad_input(capsys, monkeypatch):
    """bench_gpp_kernel.py: two planners of the same code plan the same plans, the timed wrapper
    sees every kernel call (nonzero time per settled cell); bad options exit 2 with one line."""
    import numpy as np

    from gpp_sim.map.costmap import Costmap, CostmapParams, LETHAL
    from gpp_sim.map.grid import GridFrame
    from gpp_sim.planner import expanders, make_planner

    s = _script("bench_gpp_kernel")
    cost = np.zeros((40, 60), np.uint8)
    cost[5:35, 30] = LETHAL
    cm = Costmap(cost, GridFrame(60, 40, 0.05), CostmapParams(robot_radius=0.0, inflation_radius=0.0))
    monkeypatch.setattr(expanders, "bidirectional_search", expanders.bidirectional_search)    # restored after
    spent = s.timed_kernel(expanders)
    planners = {"base": (make_planner("gpp"), spent), "today": (make_planner("gpp"), spent)}
    res = s.run_set(cm, [((0.3, 0.3), (2.8, 1.7)), ((2.8, 0.3), (0.4, 1.8))], planners, 2)
    assert res["today"]["same"] and len(res["today"]["kernel"]) == 2
    assert min(res["today"]["ns"]) > 0.0
    for argv, err in ((["--baseline", "HEAD", "--reps", "0"], "bench_gpp_kernel: --reps 0: must be at least 1"),
                      (["--baseline", "HEAD", "--sets", "short"],
                       "bench_gpp_kernel: --sets: unknown set 'short'; use script, long"),
                      (["--baseline", "HEAD", "--variant", "x"],
                       "bench_gpp_kernel: --variant 'x': give NAME=FOLDER (NAME a Python identifier)")):
        assert s.main(argv) == 2
        assert capsys.readouterr().err.strip() == err


def test_bench_gpp_phases_splits_a_plan_and_refuses_bad_input(capsys, monkeypatch):
    """bench_gpp_phases.py: every phase of a gpp plan is timed (each wrapped function ran) and the
    phases together are within the plan's own thread time; bad options exit 2 with one line."""
    import collections
    import time

    import numpy as np

    from gpp_sim.map.costmap import Costmap, CostmapParams, LETHAL
    from gpp_sim.map.grid import GridFrame
    from gpp_sim.planner import make_planner

    s = _script("bench_gpp_phases")
    for _, owner, attr in s.PHASES:             # restored after the test
        monkeypatch.setattr(owner, attr, getattr(owner, attr))
    spent = collections.defaultdict(int)
    s.wrap_phases(spent)
    cost = np.zeros((80, 120), np.uint8)
    cost[10:70, 60] = LETHAL
    cm = Costmap(cost, GridFrame(120, 80, 0.05), CostmapParams(robot_radius=0.0, inflation_radius=0.0))
    planner = make_planner("gpp")
    planner.plan(cm, (0.3, 0.3), (5.7, 3.7), clearance=False)
    spent.clear()
    planner.forget_costmap()
    t0 = time.thread_time_ns()
    planner.plan(cm, (0.3, 0.3), (5.7, 3.7), clearance=False)
    total = time.thread_time_ns() - t0
    assert set(spent) == {name for name, _, _ in s.PHASES} and min(spent.values()) > 0
    assert sum(spent.values()) <= total
    assert s.main(["--maps", "house"]) == 2
    assert capsys.readouterr().err.strip() == ("bench_gpp_phases: --maps: unknown map 'house'; "
                                               "use hospital, warehouse, willow")
    assert s.main(["--rounds", "0"]) == 2
    assert capsys.readouterr().err.strip() == "bench_gpp_phases: --pairs and --rounds must be at least 1"
