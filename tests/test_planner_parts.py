"""Planner parts on small synthetic grids: cost mapping, potential, orientation, Plan, errors."""

from __future__ import annotations

import heapq
import json
import math

import numpy as np
import pytest

from gpp_sim.map.costmap import Costmap, CostmapParams
from gpp_sim.errors import ConfigError, InvalidPoseError, NoPathError
from gpp_sim.map.grid import GridFrame
from gpp_sim.planner import PLANNERS, PlannerParams, make_planner, path_length, traversal_cost_of_path
from gpp_sim.planner import expanders as ex
from gpp_sim.planner.costs import traversal_cost
from gpp_sim.planner.orientation import apply_orientation
from gpp_sim.planner.potential import quadratic_update

POINT = CostmapParams(robot_radius=0.0, inflation_radius=0.0)
NAMES = tuple(PLANNERS)


def grid_costmap(occ, params=POINT, res=1.0):
    occ = np.asarray(occ, dtype=np.int8)
    return Costmap.from_occupancy(occ, params, frame=GridFrame(occ.shape[1], occ.shape[0], res))


def centre(cm, r, c):
    return cm.frame.cell_to_world(r, c)


@pytest.fixture(scope="module")
def wall_map():
    occ = np.zeros((40, 50), np.int8)
    occ[5:35, 25] = 100          # a wall with gaps at both ends
    occ[20, 5:20] = 100
    return grid_costmap(occ)


# ----------------------------------------------------------------- cost mapping
def test_cost_mapping_matches_global_planner():
    c = np.array([[0, 1, 67, 68, 100, 252, 253, 254, 255]], np.uint8)
    got = traversal_cost(c, PlannerParams())
    want = [50, 53, 50 + 3 * 67, 252, 252, 252, np.inf, np.inf, 252]
    assert got[0].tolist() == want
    no_unknown = traversal_cost(c, PlannerParams(allow_unknown=False))
    assert no_unknown[0, -1] == np.inf
    other = traversal_cost(c, PlannerParams(neutral_cost=10, cost_factor=0.5, lethal_cost=200))
    assert other[0, :4].tolist() == [10, 10.5, 43.5, 44]
    assert other[0, 5] == np.inf          # 252 >= lethal_cost 200


def test_quadratic_update_values():
    hf = 50.0
    assert quadratic_update(100.0, math.inf, hf) == 150.0                  # one-sided: Eq. 5
    assert quadratic_update(100.0, 160.0, hf) == 150.0                      # dc >= hf: Eq. 5
    assert quadratic_update(100.0, 100.0, hf) == pytest.approx(100 + 0.704 * hf)
    d = 20.0 / hf                                                            # Eq. 6
    assert quadratic_update(120.0, 100.0, hf) == pytest.approx(100 + hf * (-0.2301 * d * d + 0.5307 * d + 0.704))


def test_quadratic_update_is_monotone_and_causal():
    """min(1, v(d)): never above the one-sided value, non-decreasing in both neighbours,
    above every neighbour it uses (so the discrete equations have one solution)."""
    hf, ta = 50.0, 100.0
    tcs = np.linspace(ta, ta + 1.2 * hf, 2001)
    vals = np.array([quadratic_update(ta, tc, hf) for tc in tcs])
    assert np.all(vals <= ta + hf) and np.all(np.diff(vals) >= 0)
    assert np.all(vals[tcs < ta + hf] > tcs[tcs < ta + hf])
    assert quadratic_update(ta, ta + 0.97 * hf, hf) == ta + hf      # ROS's polynomial gives 1.0021 hf
    tas = np.linspace(50.0, 100.0, 501)
    assert np.all(np.diff([quadratic_update(t, 100.0, hf) for t in tas]) >= 0)


# --------------------------------------------------------------- orientation
@pytest.mark.parametrize("mode", ["none", "forward", "interpolate", "forward_then_interpolate",
                                  "backward", "leftward", "rightward"])
def test_orientation_modes(mode):
    # an L-shaped path: 5 poses east, then 5 north
    xy = [(i, 0.0) for i in range(5)] + [(4.0, j) for j in range(1, 6)]
    poses = np.array([(x, y, 0.0) for x, y in xy])
    out = apply_orientation(poses, mode, start_yaw=0.3, goal_yaw=1.2, window_size=1)
    assert out[-1, 2] == pytest.approx(1.2)
    assert np.allclose(out[:, :2], poses[:, :2])
    n = len(poses)
    if mode == "interpolate":
        assert np.allclose(out[:, 2], 0.3 + np.arange(n) * 0.9 / (n - 1))
    elif mode == "none":
        assert np.all(out[:-1, 2] == 0)
    elif mode in ("forward", "backward", "leftward", "rightward"):
        shift = {"forward": 0, "backward": math.pi, "leftward": -math.pi / 2, "rightward": math.pi / 2}[mode]
        fwd = np.array([0, 0, 0, 0, math.pi / 4, math.pi / 2, math.pi / 2, math.pi / 2,
                        math.pi / 2])
        diff = (out[:-1, 2] - (fwd + shift) + math.pi) % (2 * math.pi) - math.pi
        assert np.allclose(diff, 0, atol=1e-12)
    else:  # forward_then_interpolate: forward until the last turn, then interpolate to the goal
        # forward yaws up to the last turn (pose 4 faces diagonally), start yaw at pose 0,
        # then a linear blend from pose 5's forward yaw (pi/2) to the goal yaw
        assert out[0, 2] == pytest.approx(0.3)
        assert np.allclose(out[1:5, 2], [0, 0, 0, math.pi / 4])
        assert np.allclose(out[5:, 2], math.pi / 2 + np.arange(5) * (1.2 - math.pi / 2) / 4)


def test_orientation_fixes_global_planner_bugs():
    one = apply_orientation(np.array([[1.0, 2.0, 0.0]]), "interpolate", start_yaw=0.5, goal_yaw=2.0)
    assert one.tolist() == [[1.0, 2.0, 2.0]]                      # no division by zero
    two = apply_orientation(np.array([[0.0, 0, 0], [1, 0, 0]]), "forward_then_interpolate",
                            start_yaw=0.0, goal_yaw=1.0)
    assert two[-1, 2] == 1.0 and two[0, 2] == 0.0
    # interpolation over [i0, n-1] starts at path[i0]'s yaw, not at i0 * increment
    xy = [(i, 0.0) for i in range(8)] + [(7.0, j) for j in range(1, 3)]
    poses = np.array([(x, y, 0.0) for x, y in xy])
    out = apply_orientation(poses, "forward_then_interpolate", start_yaw=0.0, goal_yaw=math.pi / 2)
    assert np.all(np.abs(out[:5, 2]) < 1e-12)      # straight stretch keeps its forward yaw
    assert np.all(np.diff(out[:, 2]) >= -1e-12) and out[-1, 2] == pytest.approx(math.pi / 2)


def test_orientation_window():
    xy = np.array([(0, 0, 0), (1, 0, 0), (2, 1, 0), (3, 1, 0), (4, 1, 0)], float)
    out = apply_orientation(xy, "forward", start_yaw=0, goal_yaw=0, window_size=2)
    assert out[1, 2] == pytest.approx(math.atan2(1 - 0, 3 - 0))   # poses 0 and 3


# --------------------------------------------------------------- plans
@pytest.mark.parametrize("name", NAMES)
def test_plan_endpoints_and_obstacles(name, wall_map):
    cm = wall_map
    start, goal = centre(cm, 10, 10) + (0.0,), centre(cm, 30, 40) + (1.0,)
    plan = make_planner(name).plan(cm, start, goal)
    assert plan.ok and plan.planner == name
    first = start[:2]
    if name == "navfn":     # navfn_ros: the start cell's corner (mapToWorld without the half cell)
        first = (start[0] - 0.5 * cm.resolution, start[1] - 0.5 * cm.resolution)
    assert np.allclose(plan.poses[0, :2], first) and np.allclose(plan.poses[-1, :2], goal[:2])
    if name in ROS_DESCENTS:
        # the descent points (navfn: shifted back by the half cell navfn_ros drops) lie in free
        # cells; the segments may cut corners (the ROS descents have no squeeze check)
        assert_points_free(cm, plan.poses[:-1, :2] + (0.5 * cm.resolution if name == "navfn" else 0.0))
    else:
        assert_path_clear(cm, plan.poses)
    assert plan.planning_time_s > 0
    # the wall forces a detour: longer than the straight line
    assert plan.path_length_m > math.dist(start[:2], goal[:2]) + 1.0


#: planners whose paths are ROS's own gradient descents (navfn's calcPath, global_planner's GradientPath)
ROS_DESCENTS = ("navfn", "global-planner")


def assert_points_free(cm, xy):
    """Every point lies in a cell of cost < 253."""
    f = cm.frame
    rows = np.floor((xy[:, 1] - f.origin_y) / f.resolution).astype(int)
    cols = np.floor((xy[:, 0] - f.origin_x) / f.resolution).astype(int)
    assert (cm.cost[rows, cols] < 253).all()


def assert_path_clear(cm, poses, samples_per_cell=16):
    """No point of any segment lies in a cell of cost 253 or 254, and no segment passes
    through a cell corner beside such a cell (no diagonal squeeze). Segments are sampled
    densely; where two samples are in diagonal cells, the exact crossing order of the
    two grid lines decides which side cell the segment passes through."""
    f = cm.frame
    blocked = (cm.cost == 253) | (cm.cost == 254)
    for a, b in zip(poses[:-1], poses[1:]):
        ga = np.array([(a[0] - f.origin_x) / f.resolution, (a[1] - f.origin_y) / f.resolution])
        gb = np.array([(b[0] - f.origin_x) / f.resolution, (b[1] - f.origin_y) / f.resolution])
        k = max(2, int(math.ceil(np.hypot(*(gb - ga)) * samples_per_cell)))
        t = np.linspace(0, 1, k + 1)
        xs, ys = ga[0] + (gb[0] - ga[0]) * t, ga[1] + (gb[1] - ga[1]) * t
        cols, rows = np.floor(xs).astype(int), np.floor(ys).astype(int)
        assert not blocked[rows, cols].any(), f"segment {a[:2]} -> {b[:2]} touches a cell of cost >= 253"
        dr, dc = np.diff(rows), np.diff(cols)
        for i in np.flatnonzero((dr != 0) & (dc != 0)):
            r0, c0 = rows[i], cols[i]
            X, Y = c0 + (dc[i] > 0), r0 + (dr[i] > 0)
            tx = (X - xs[i]) / (xs[i + 1] - xs[i])
            ty = (Y - ys[i]) / (ys[i + 1] - ys[i])
            if abs(tx - ty) < 1e-9:      # through the corner: both side cells must be free
                assert not (blocked[r0, c0 + dc[i]] or blocked[r0 + dr[i], c0]), "diagonal squeeze"
            else:
                side = (r0, c0 + dc[i]) if tx < ty else (r0 + dr[i], c0)
                assert not blocked[side], f"segment {a[:2]} -> {b[:2]} clips a blocked cell"


def test_start_equals_goal_gives_one_pose(wall_map):
    p = centre(wall_map, 3, 3)
    for name in NAMES:
        plan = make_planner(name).plan(wall_map, p + (0.2,), p + (0.7,))
        assert plan.poses.shape == (1, 3) and plan.poses[0].tolist() == [p[0], p[1], 0.7]
        assert plan.path_length_m == 0.0


@pytest.mark.parametrize("name", NAMES)
def test_bad_input_errors(name, wall_map):
    planner = make_planner(name)
    ok = centre(wall_map, 3, 3)
    wall = centre(wall_map, 10, 25)
    for bad, words in [((-5.0, 3.0), "off the map"), ((3.0, 1e9), "off the map"),
                       ((math.nan, 3.0), "not finite"), ((math.inf, 3.0), "not finite"),
                       (wall, "cost 254")]:
        with pytest.raises(InvalidPoseError, match=words):
            planner.plan(wall_map, bad, ok)
        with pytest.raises(InvalidPoseError, match="goal"):
            planner.plan(wall_map, ok, bad)
    # an enclosed goal: NoPathError
    occ = np.zeros((20, 20), np.int8)
    occ[8:13, 8] = occ[8:13, 12] = occ[8, 8:13] = occ[12, 8:13] = 100
    cm = grid_costmap(occ)
    with pytest.raises(NoPathError, match="no path"):
        planner.plan(cm, centre(cm, 2, 2), centre(cm, 10, 10))


def test_inscribed_and_unknown_start_rejected():
    occ = np.zeros((30, 30), np.int8)
    occ[:, 15] = 100
    occ[0:5, 0:5] = -1
    cm = grid_costmap(occ, CostmapParams(robot_radius=0.2, inflation_radius=0.5), res=0.1)
    planner = make_planner("gpp")
    inscribed = centre(cm, 10, 14)
    assert cm.cost[10, 14] == 253
    with pytest.raises(InvalidPoseError, match="inscribed.*cost 253"):
        planner.plan(cm, inscribed, centre(cm, 10, 5))
    unknown = centre(cm, 1, 1)
    strict = make_planner("gpp", allow_unknown=False)
    with pytest.raises(InvalidPoseError, match="unknown.*cost 255"):
        strict.plan(cm, unknown, centre(cm, 10, 5))
    planner.plan(cm, unknown, centre(cm, 10, 5))        # allowed by default


def test_plan_json_keys(wall_map):
    plan = make_planner("gpp").plan(wall_map, centre(wall_map, 10, 10), centre(wall_map, 30, 40))
    doc = json.loads(plan.to_json())
    for key in ("planner", "ok", "error", "planning_time_s", "path_size", "path_length_m",
                "min_clearance_m", "poses"):
        assert key in doc
    assert doc["path_size"] == len(doc["poses"]) == len(plan.poses)
    assert doc["path_length_m"] == pytest.approx(path_length(np.array(doc["poses"])))
    d = plan.diagnostics
    assert d["expanded_forward"] > 0 and d["expanded_backward"] > 0 and len(d["meeting_cell"]) == 2
    # clearance: exact distance (cells) from the poses' cells to the nearest wall cell
    walls = np.argwhere(wall_map.cost == 254)
    rows = np.floor(plan.poses[:, 1]).astype(int)
    cols = np.floor(plan.poses[:, 0]).astype(int)
    brute = min(np.hypot(walls[:, 0] - r, walls[:, 1] - c).min() for r, c in zip(rows, cols))
    assert doc["min_clearance_m"] == pytest.approx(brute)


def test_registry_and_params():
    assert set(PLANNERS) == {"gpp", "astar-pf", "relaxed-astar", "navfn", "global-planner", "wavefront"}
    with pytest.raises(ConfigError, match="unknown planner"):
        make_planner("dwa")
    with pytest.raises(ConfigError, match="orientation_mode"):
        make_planner("gpp", orientation_mode="sideways")
    assert make_planner("gpp", orientation_mode=2).params.orientation_mode == "interpolate"
    p = PlannerParams.from_mapping({"neutral_cost": 40, "allow_unknown": False, "heuristic": "manhattan",
                                    "inflation_radius": 0.5})
    assert (p.neutral_cost, p.allow_unknown, p.heuristic) == (40.0, False, "manhattan")
    with pytest.raises(ConfigError, match="allow_unknown"):
        PlannerParams.from_mapping({"allow_unknown": "yes"})


def test_buffers_reused_and_results_repeat(wall_map):
    planner = make_planner("gpp")
    a = planner.plan(wall_map, centre(wall_map, 10, 10), centre(wall_map, 30, 40))
    buf = planner._buf
    b = planner.plan(wall_map, centre(wall_map, 30, 40), centre(wall_map, 2, 48))
    c = planner.plan(wall_map, centre(wall_map, 10, 10), centre(wall_map, 30, 40))
    assert planner._buf is buf
    assert np.array_equal(a.poses, c.poses)
    assert not np.array_equal(a.poses, b.poses)



@pytest.mark.parametrize("name", ["gpp", "astar-pf"])
def test_reset_between_calls_both_ways(name):
    """A kernel resets the previous call's cells one by one when they are few and the whole
    array when they are many (> 1/8 of the grid): after either, a reused planner gives the
    plan and potentials of a fresh one."""
    occ = np.zeros((120, 150), np.int8)
    occ[10:110, 70] = 100
    cm = grid_costmap(occ)
    pairs = [((5, 5), (115, 140)), ((60, 20), (62, 24)), ((115, 140), (5, 10)), ((30, 100), (33, 104))]
    reused = make_planner(name)
    n = (120 + 2) * (150 + 2)
    big = []
    for (r0, c0), (r1, c1) in pairs:
        s, g = centre(cm, r0, c0), centre(cm, r1, c1)
        a, b = reused.plan(cm, s, g), (fresh := make_planner(name)).plan(cm, s, g)
        big.append(reused._buf.ntouched * 8 > n)
        assert np.array_equal(a.poses, b.poses) and a.diagnostics == b.diagnostics
        for key, arr in reused.last_potentials().items():
            assert np.array_equal(arr, fresh.last_potentials()[key]), key
    assert big == [True, False, True, False]          # both reset paths ran, each after the other


# ------------------------------------------------------ potential vs oracle
def fmm_oracle(hf: np.ndarray, src: tuple[int, int], seeds: dict | None = None) -> np.ndarray:
    """Independent pure-Python Dijkstra of the quadratic potential (label-setting), from
    ``src`` at 0 or from the cells of ``seeds`` at their values."""
    h, w = hf.shape
    pot = np.full((h, w), np.inf)
    done = np.zeros((h, w), bool)
    seeds = seeds or {src: 0.0}
    heap = []
    for cell, value in seeds.items():
        pot[cell] = value
        heap.append((value, cell))
    heapq.heapify(heap)

    def get(r, c):
        return pot[r, c] if 0 <= r < h and 0 <= c < w else math.inf

    while heap:
        p, (r, c) = heapq.heappop(heap)
        if done[r, c]:
            continue
        done[r, c] = True
        for rr, cc in ((r, c - 1), (r, c + 1), (r - 1, c), (r + 1, c)):
            if not (0 <= rr < h and 0 <= cc < w) or done[rr, cc] or not np.isfinite(hf[rr, cc]):
                continue
            new = quadratic_update(min(get(rr - 1, cc), get(rr + 1, cc)), min(get(rr, cc - 1), get(rr, cc + 1)),
                                   float(hf[rr, cc]))
            if new < pot[rr, cc]:
                pot[rr, cc] = new
                heapq.heappush(heap, (new, (rr, cc)))
    return pot


def inflated_test_map():
    rng = np.random.default_rng(7)
    occ = np.zeros((70, 90), np.int8)
    for _ in range(25):
        r, c = rng.integers(0, 66), rng.integers(0, 86)
        occ[r:r + rng.integers(1, 5), c:c + rng.integers(1, 5)] = 100
    occ[10:60, 45] = 100
    return grid_costmap(occ, CostmapParams(robot_radius=0.1, inflation_radius=0.6, cost_scaling_factor=3.0), 0.1)


def test_bidirectional_dijkstra_potentials_equal_full_dijkstra():
    """With heuristic 'none' both searches settle in potential order, so every settled
    cell's potential equals a full-map Dijkstra of the same quadratic update."""
    cm = inflated_test_map()
    hf = traversal_cost(cm.cost)
    planner = make_planner("gpp", heuristic="none")
    s, g = (5, 5), (60, 85)
    assert np.isfinite(hf[s]) and np.isfinite(hf[g])
    planner.plan(cm, centre(cm, *s), centre(cm, *g))
    pots = planner.last_potentials()
    for key, src in (("forward", s), ("backward", g)):
        settled = pots[key + "_settled"]
        assert settled.sum() > 500
        oracle = fmm_oracle(hf, src)
        assert np.max(np.abs(pots[key][settled] - oracle[settled])) <= 1e-6


def test_one_way_dijkstra_potential_equals_full_dijkstra():
    """astar-pf with ``heuristic: none``: the exact one-way (label-correcting) potential."""
    cm = inflated_test_map()
    hf = traversal_cost(cm.cost)
    planner = make_planner("astar-pf", heuristic="none")
    plan = planner.plan(cm, centre(cm, 5, 5), centre(cm, 60, 85))
    assert plan.diagnostics["reexpanded"] > 0        # the bucket order needed label-correcting
    pots = planner.last_potentials()
    oracle = fmm_oracle(hf, (5, 5))
    settled = pots["settled"]
    assert settled.sum() > 1000
    assert np.max(np.abs(pots["potential"][settled] - oracle[settled])) <= 1e-6


@pytest.mark.parametrize("heuristic, bound", [("euclidean", 0.05), ("coarse", 0.08)])
def test_astar_ordering_potential_error_is_bounded(heuristic, bound):
    """With a heuristic the A* order can settle a cell before a neighbour on its second
    axis; the quadratic update then misses that neighbour. Measured bound: a few percent
    (more with the better-informed coarse estimate, whose order departs further from
    Dijkstra's: 7 % here; the paths' own bound is tests/test_planner_quality.py's)."""
    cm = inflated_test_map()
    hf = traversal_cost(cm.cost)
    planner = make_planner("gpp", heuristic=heuristic, search="astar")
    planner.plan(cm, centre(cm, 5, 5), centre(cm, 60, 85))
    pots = planner.last_potentials()
    oracle = fmm_oracle(hf, (5, 5))
    settled = pots["forward_settled"]
    rel = np.abs(pots["forward"][settled] - oracle[settled]) / np.maximum(oracle[settled], 1.0)
    assert rel.max() <= bound


@pytest.mark.parametrize("name", [n for n in NAMES if n not in ROS_DESCENTS])   # ROS ports: fixed buffers
def test_queue_overflow_grows_and_repeats(name, wall_map):
    """A full queue (heap or bucket pool) makes the kernel stop; the planner grows it and
    gets the same plan."""
    planner = make_planner(name)
    s, g = centre(wall_map, 10, 10), centre(wall_map, 30, 40)
    first = planner.plan(wall_map, s, g)
    b = planner._buf
    if hasattr(b, "hk"):
        b.hk, b.hv = np.empty(4), np.empty(4, np.int32)
        arr = "hk"
    else:
        b.pcell, b.pnext = np.empty(4, np.int32), np.empty(4, np.int32)
        if hasattr(b, "pcell_b"):
            b.pcell_b, b.pnext_b = np.empty(4, np.int32), np.empty(4, np.int32)
        arr = "pcell"
    again = planner.plan(wall_map, s, g)
    assert getattr(b, arr).shape[0] > 4 and np.array_equal(first.poses, again.poses)


def test_reopen_under_astar_order_completes_and_corrects():
    """``reopen: true`` re-opens settled cells whose potential drops by more than 0.1 %: the
    A*-order errors shrink (measured 4.6 % -> 1.0 %; what remains sits at the edge of the settled
    region, whose outer neighbours have no potential), and the re-expansions stay bounded."""
    cm = inflated_test_map()
    hf = traversal_cost(cm.cost)
    errors = {}
    for reopen in (False, True):
        planner = make_planner("gpp", reopen=reopen, search="astar", heuristic="euclidean")
        plan = planner.plan(cm, centre(cm, 5, 5), centre(cm, 60, 85))
        pots = planner.last_potentials()
        settled = pots["forward_settled"]
        oracle = fmm_oracle(hf, (5, 5))
        errors[reopen] = np.max(np.abs(pots["forward"][settled] - oracle[settled]) / np.maximum(oracle[settled], 1.0))
        assert (plan.diagnostics["reexpanded"] > 0) == reopen
        assert plan.diagnostics["reexpanded"] < 2 * cm.cost.size
    assert errors[True] <= 0.015 and errors[True] < 0.5 * errors[False]


def test_path_min_clearance_equals_the_distance_transform_minimum():
    """The ring search along the path gives what the full-map EDT gives, on random maps and paths."""
    from gpp_sim.map.grid import GridFrame
    from gpp_sim.planner.plan import lethal_distance, min_clearance, path_min_clearance

    rng = np.random.default_rng(4)
    for density in (0.0005, 0.01, 0.1):
        cost = np.zeros((80, 120), np.uint8)
        cost[rng.random(cost.shape) < density] = 254
        frame = GridFrame(120, 80, 0.05, -1.0, 2.0)
        poses = np.column_stack([rng.uniform(-1.0, 5.0, 30), rng.uniform(2.0, 6.0, 30), np.zeros(30)])
        want = min_clearance(poses, lethal_distance(cost, 0.05), frame)
        assert path_min_clearance(poses, cost, frame) == pytest.approx(want, rel=1e-12)


@pytest.mark.parametrize("name", ["gpp", "astar-pf"])
def test_a_changed_cost_map_is_planned_on_as_if_new(name, wall_map):
    """The padded grid is refreshed cell by cell when the next cost map differs in a few cells;
    oracle: a fresh planner on the same cost map. A caller that writes new walls into the
    previous cost map's array in place and passes a copy must get them planned round too."""
    start, goal = (2.5, 30.5, 0.0), (45.5, 30.5, 0.0)     # either side of the long wall
    a = Costmap(wall_map.cost.copy(), wall_map.frame, wall_map.params)
    planner = make_planner(name)
    first = planner.plan(a, start, goal)
    a.cost[34:40, 25] = 254                                # close the wall's upper gap, in place
    b = Costmap(a.cost.copy(), a.frame, a.params)
    got = planner.plan(b, start, goal)
    want = make_planner(name).plan(b, start, goal)
    np.testing.assert_array_equal(got.poses, want.poses)
    assert got.path_length_m > 1.2 * first.path_length_m   # round by the lower gap now
    again = planner.plan(wall_map, start, goal)            # and back
    np.testing.assert_array_equal(again.poses, make_planner(name).plan(wall_map, start, goal).poses)


def test_translation_in_place_gives_global_planners_costs_with_a_blocked_border():
    """The padded grid's one-pass translation (a table of the 256 values) against the array
    formula of ``traversal_cost``; a second cost map rewrites the same array, border untouched."""
    from gpp_sim.planner.costs import PaddedGrid

    rng = np.random.default_rng(3)
    params = PlannerParams(cost_factor=0.8, neutral_cost=40, lethal_cost=250)
    first, second = (rng.integers(0, 256, (13, 17)).astype(np.uint8) for _ in range(2))
    grid = PaddedGrid.from_costmap_values(first, params)
    array = grid.cost
    np.testing.assert_array_equal(grid.unpad(grid.cost), traversal_cost(first, params).astype(np.float32))
    grid.translate(second, params)
    assert grid.cost is array
    np.testing.assert_array_equal(grid.unpad(grid.cost), traversal_cost(second, params).astype(np.float32))
    border = np.ones((15, 19), bool)
    border[1:-1, 1:-1] = False
    assert np.isinf(grid.cost.reshape(15, 19)[border]).all()


@pytest.mark.parametrize("name", NAMES)
def test_forget_costmap_translates_again_and_changes_no_plan(name, wall_map):
    """After ``forget_costmap`` the next plan reads the cost map's values anew (a wall written
    into the same cost map object in place is planned round; without it the cached translation
    is used), and on an unchanged map it gives the cached plan's poses exactly."""
    start, goal = (2.5, 30.5, 0.0), (45.5, 30.5, 0.0)
    cm = Costmap(wall_map.cost.copy(), wall_map.frame, wall_map.params)
    planner = make_planner(name)
    first = planner.plan(cm, start, goal)
    planner.forget_costmap()
    np.testing.assert_array_equal(planner.plan(cm, start, goal).poses, first.poses)
    if name == "navfn":         # its cycle cap max(nx ny / 20, nx + ny) ends the detour's propagation here, as in ROS
        return
    cm.cost[34:40, 25] = 254                               # close the wall's upper gap, in place
    cached = planner.plan(cm, start, goal)                 # same object: the cached translation
    np.testing.assert_array_equal(cached.poses, first.poses)
    planner.forget_costmap()
    fresh = planner.plan(cm, start, goal)
    np.testing.assert_array_equal(fresh.poses, make_planner(name).plan(cm, start, goal).poses)
    assert fresh.path_length_m > 1.2 * first.path_length_m


def test_descent_from_a_cell_centre_next_to_a_blocked_cell_steps_along_the_gradient():
    """At a cell centre (where gpp's two descents start, and where every grid step lands)
    the bilinear gradient is that cell's own: a blocked neighbour of interpolation weight 0
    must not force a grid step. (It did, and near a wall end a chain of such grid steps went
    to the lowest 8-neighbour along the wall: seed 104 of the cluttered set, 1.027 x the
    exact path's cost.) Oracle: a cone potential, whose descent is the straight line."""
    from gpp_sim.planner.traceback import gradient_descent

    h, w = 30, 30
    stride = w
    rr, cc = np.mgrid[0:h, 0:w]
    target = (5, 12)
    pot = (50.0 * np.hypot(rr - target[0], cc - target[1])).ravel()
    cost = np.full(h * w, 50.0, np.float32)
    start = (20, 20)
    for r, c in ((21, 20), (21, 21), (20, 21)):      # the three weight-0 cells of the start centre
        pot[r * stride + c] = np.inf
        cost[r * stride + c] = np.inf
    out = np.empty((400, 2))
    x0, y0 = start[1] + 0.5, start[0] + 0.5
    n = gradient_descent(pot, cost, stride, x0, y0, target[0] * stride + target[1], 0.5, out, False)
    assert n > 2
    first = out[1] - out[0]
    want = np.array([target[1] - start[1], target[0] - start[0]], float)
    assert np.hypot(*first) == pytest.approx(0.5)               # a gradient step, not a grid step
    assert first @ want / (0.5 * np.hypot(*want)) > 0.999        # along the straight line
    pts = out[:n - 1]
    seg = np.hypot(*np.diff(pts, axis=0).T)
    assert np.allclose(seg, 0.5)                                 # gradient steps all the way
    # every point within 0.1 cell of the straight line (central differences bend it near the apex)
    d = want / np.hypot(*want)
    rel = pts - pts[0]
    assert np.max(np.abs(rel[:, 0] * d[1] - rel[:, 1] * d[0])) < 0.1


@pytest.mark.parametrize("heuristic, weight", [("euclidean", 1.0), ("manhattan", 2.0)])
def test_reopen_plans_on_small_maps(heuristic, weight):
    """``reopen: true`` on 300 small random maps (2-24 cells a side, scattered obstacles, with and
    without inflation): a plan exactly where the cells are connected (oracle: scipy's
    4-connected labelling of the passable cells), clear of blocked cells, ending at the goal;
    never a queue failure (re-opening cascades; its pool once grew past its limit)."""
    from scipy import ndimage

    rng = np.random.default_rng(12)
    planner = make_planner("gpp", reopen=True, heuristic=heuristic, heuristic_weight=weight, search="astar")
    planned = 0
    for _ in range(300):
        h, w = int(rng.integers(2, 25)), int(rng.integers(2, 25))
        occ = np.where(rng.random((h, w)) < rng.uniform(0.0, 0.4), 100, 0).astype(np.int8)
        params = POINT if rng.random() < 0.5 else CostmapParams(
            robot_radius=0.1, inflation_radius=float(rng.uniform(0.2, 1.0)), cost_scaling_factor=float(rng.uniform(1, 10)))
        cm = grid_costmap(occ, params, 0.1)
        passable = np.isfinite(traversal_cost(cm.cost))
        free = np.argwhere(passable)
        if len(free) < 2:
            continue
        a, b = free[rng.integers(len(free))], free[rng.integers(len(free))]
        labels, _ = ndimage.label(passable)
        s, g = centre(cm, *a), centre(cm, *b)
        if labels[tuple(a)] != labels[tuple(b)]:
            with pytest.raises(NoPathError):
                planner.plan(cm, s, g)
            continue
        plan = planner.plan(cm, s, g)
        planned += 1
        assert np.allclose(plan.poses[-1, :2], g) and np.allclose(plan.poses[0, :2], s)
        assert_path_clear(cm, plan.poses)
    assert planned > 150


def test_grid_step_takes_the_steepest_drop_per_unit_distance():
    """The grid step goes where the potential falls fastest per cell of distance (the discrete
    gradient), not to the lowest 8-neighbour, which prefers the sqrt 2 longer diagonal steps and
    made walks of grid steps hug walls diagonally through their inflation."""
    from gpp_sim.planner.traceback import _grid_step

    stride = 5
    pot = np.full(25, 200.0)
    cost = np.full(25, 50.0, np.float32)
    i = 2 * stride + 2
    pot[i] = 100.0
    pot[i + 1] = 60.0                  # east: drop 40 per cell
    pot[i + stride + 1] = 50.0         # north-east: the lowest, but drop 50 / sqrt 2 = 35.4 per cell
    assert _grid_step(pot, cost, i, stride) == i + 1
    pot[i + stride + 1] = 40.0         # drop 60 / sqrt 2 = 42.4 per cell: now the diagonal
    assert _grid_step(pot, cost, i, stride) == i + stride + 1
    cost[i + stride] = np.inf          # ... unless it squeezes past a blocked cell
    assert _grid_step(pot, cost, i, stride) == i + 1
    pot[:] = 200.0
    pot[i] = 100.0
    assert _grid_step(pot, cost, i, stride) == -1      # no lower neighbour


def test_meeting_routes_are_one_per_side_of_an_obstacle():
    """``meeting_routes``: the meeting cell first, then candidates within the limit in increasing
    sum, each taken only if no cell already taken sees it along a straight line clear of blocked
    cells; so two candidates in one open room are one route, and one behind a wall is another."""
    from gpp_sim.planner.planners import meeting_routes

    h, w = 12, 20
    stride = w
    cost = np.full(h * w, 50.0, np.float32)
    for r in range(0, 9):
        cost[r * stride + 10] = np.inf                    # a wall at column 10 from row 0 to 8
    pot_f = np.full(h * w, 100.0)
    pot_b = np.full(h * w, 100.0)
    idx = lambda r, c: r * stride + c                      # noqa: E731
    meet, same_room, behind, beyond = idx(4, 7), idx(2, 5), idx(4, 13), idx(5, 16)
    pot_f[behind] += 1.0
    pot_f[beyond] += 50.0                                  # sum 250: above the limit
    cand = np.array([behind, same_room, meet, behind, beyond, same_room], np.int32)
    routes = np.empty(4, np.int64)
    n = meeting_routes(cand, len(cand), pot_f, pot_b, 204.0, cost, stride, meet, routes)
    assert routes[:n].tolist() == [meet, behind]
    n = meeting_routes(cand, len(cand), pot_f, pot_b, 300.0, cost, stride, meet, routes)
    assert routes[:n].tolist() == [meet, behind]          # 'beyond' sees 'behind': the same route
    cost[:] = 50.0                                         # no wall: one route
    assert meeting_routes(cand, len(cand), pot_f, pot_b, 300.0, cost, stride, meet, routes) == 1
    assert meeting_routes(cand, 0, pot_f, pot_b, 300.0, cost, stride, meet, routes) == 1


def assert_exact_meeting(plan, exact, of, ob, cm):
    """The pruned search's mu is a meeting sum of exact potentials: never below the full-map
    oracle's least sum ``min(of + ob)`` (its potentials are never below the oracle's) and never above
    the exact search's mu (a search that was lifted and went on can meet on a cell the exact
    search's stop never reached: lower, by less than a cell's cost); its path costs what the exact
    search's does (integrated traversal cost within 0.1 %)."""
    hf = traversal_cost(cm.cost)
    mu = plan.diagnostics["cost"]
    assert np.nanmin(of + ob) - 1e-6 <= mu <= exact.diagnostics["cost"] * (1 + 1e-9)
    assert exact.diagnostics["cost"] - mu < float(np.nanmax(hf[np.isfinite(hf)]))
    cost = traversal_cost_of_path(plan.poses, hf, cm.frame)
    assert cost == pytest.approx(traversal_cost_of_path(exact.poses, hf, cm.frame), rel=1e-3)


@pytest.mark.parametrize("heuristic", ["coarse", "euclidean"])
def test_pruned_search_is_exact_on_the_routes_and_settles_fewer_cells(heuristic):
    """gpp's default ``search: pruned``: the exact search pruned by a lower bound. Its mu is a
    meeting sum of exact potentials (``assert_exact_meeting``), every cell it settles on a route
    within 0.1 % of the exact search's mu (the sum of the full-map oracle's potentials from both
    ends) has the oracle's potential, and its plan is the exact search's."""
    cm = inflated_test_map()
    hf = traversal_cost(cm.cost)
    s, g = (5, 5), (60, 85)
    planner = make_planner("gpp", heuristic=heuristic)
    assert planner.params.search == "pruned"
    plan = planner.plan(cm, centre(cm, *s), centre(cm, *g))
    exact = make_planner("gpp", heuristic="none").plan(cm, centre(cm, *s), centre(cm, *g))
    of, ob = fmm_oracle(hf, s), fmm_oracle(hf, g)
    mu = exact.diagnostics["cost"]
    assert_exact_meeting(plan, exact, of, ob, cm)
    pots = planner.last_potentials()
    route = of + ob <= 1.001 * mu
    covered = np.zeros_like(route)
    for key, oracle in (("forward", of), ("backward", ob)):
        cells = route & pots[key + "_settled"]
        covered |= cells
        # a lifted bound re-admits cells whose chains lower settled ones; a drop under the kernels'
        # re-opening tolerance (1e-9 relative) is not propagated, so allow a few times that
        assert np.all(np.abs(pots[key][cells] - oracle[cells]) <= 1e-6 + 1e-8 * oracle[cells])
    assert covered.sum() >= 0.9 * route.sum()
    assert plan.path_length_m == pytest.approx(exact.path_length_m, rel=1e-3)


def test_pruned_search_settles_a_band_in_open_space():
    """Across an open room the pruned search settles a band round the straight route, counting
    every rerun: under half of the exact search's two disks, and the same mu."""
    occ = np.zeros((200, 240), np.int8)
    occ[90:110, 100:110] = 100
    cm = grid_costmap(occ, CostmapParams(robot_radius=0.1, inflation_radius=0.5, cost_scaling_factor=3.0), 0.05)
    a, b = centre(cm, 100, 10), centre(cm, 100, 230)
    settled = lambda p: p.diagnostics["expanded_forward"] + p.diagnostics["expanded_backward"]  # noqa: E731
    exact = make_planner("gpp", heuristic="none").plan(cm, a, b)
    for heuristic in ("coarse", "euclidean"):
        plan = make_planner("gpp", heuristic=heuristic).plan(cm, a, b)
        # a lifted bound re-admits cells whose chains lower settled ones by less than the kernels'
        # re-opening tolerance (1e-9 relative), which is then not propagated: a few times that
        assert plan.diagnostics["cost"] == pytest.approx(exact.diagnostics["cost"], rel=1e-8)
        assert settled(plan) < settled(exact) / 2, heuristic


@pytest.mark.parametrize("slack", [-0.5, -0.05])
def test_pruned_search_lifts_its_bound_when_it_is_low(monkeypatch, slack):
    """A first bound below the route's cost prunes the route (-0.5: nothing meets; -0.05: the
    fronts meet on a dearer route); the search lifts its bound and goes on (``bound_retries``)
    and ends with the exact search's route."""
    from gpp_sim.planner import planners

    cm = inflated_test_map()
    hf = traversal_cost(cm.cost)
    a, b = centre(cm, 5, 5), centre(cm, 60, 85)
    exact = make_planner("gpp", heuristic="none").plan(cm, a, b)
    monkeypatch.setattr(planners, "BOUND_SLACK", slack)
    plan = make_planner("gpp").plan(cm, a, b)
    assert plan.diagnostics["bound_retries"] >= 1
    assert_exact_meeting(plan, exact, fmm_oracle(hf, (5, 5)), fmm_oracle(hf, (60, 85)), cm)


def test_search_parameter_errors():
    with pytest.raises(ConfigError, match="search must be one of astar, pruned"):
        PlannerParams(search="exhaustive")
    with pytest.raises(ConfigError, match="manhattan"):
        make_planner("gpp", heuristic="manhattan")
    assert make_planner("gpp", heuristic="manhattan", search="astar").params.heuristic == "manhattan"


def test_pruned_search_without_coarse_tables_keeps_the_exact_path(monkeypatch):
    """When the coarse grid does not join the start's block to the goal's (as a robot cell cleared
    amid marks can pool; a perception run of Humble's file crashed here), the pruned search takes
    the straight-line bound and still plans the exact search's route, and a coarse field missing on
    either side gives no table at all (no arithmetic on None)."""
    from gpp_sim.planner.lower_bound import CoarseBound

    cm = inflated_test_map()
    a, b = centre(cm, 5, 5), centre(cm, 60, 85)
    exact = make_planner("gpp", heuristic="none").plan(cm, a, b)
    calls = []
    real = CoarseBound.field

    def one_sided(self, fine_index, other_index):
        calls.append(fine_index)
        return real(self, fine_index, other_index) if len(calls) % 2 else None   # the second field is missing

    pruned, astar = make_planner("gpp"), make_planner("gpp", search="astar", heuristic="coarse")
    monkeypatch.setattr(CoarseBound, "field", one_sided)
    plan = pruned.plan(cm, a, b)
    assert len(calls) == 2                                   # the pruned search asked once for both fields
    hf = traversal_cost(cm.cost)
    assert_exact_meeting(plan, exact, fmm_oracle(hf, (5, 5)), fmm_oracle(hf, (60, 85)), cm)
    with pytest.raises(NoPathError):                         # the A* option's table: None, its no-path rule
        astar.plan(cm, a, b)


def test_meeting_candidates_are_never_touched_cells_listed_over_them():
    """The bidirectional kernel lists its meeting candidates backwards from the end of the
    touched array; when the touched cells later reach them they are dropped, not read as
    candidates (before, a cell touched later took a candidate's slot and became a 'route'). The
    planner's array has room for both (n + MEET_CANDIDATES)."""
    cm = inflated_test_map()
    s, g = centre(cm, 5, 5), centre(cm, 60, 85)
    for heuristic in ("none", "coarse"):
        p = make_planner("gpp", heuristic=heuristic)
        p.plan(cm, s, g)
        b = p._buf
        assert b.touched.shape[0] == b.n + ex.MEET_CANDIDATES
        ncand, nt = int(b.out[ex.D_NCAND]), int(b.out[ex.D_TOUCHED])
        listed = b.touched[b.touched.shape[0] - ncand:][::-1].copy()       # in the order found
        assert ncand >= 2
        # again with room for one candidate past the touched cells (fresh buffers)
        b.touched = np.empty(nt + 1, np.int32)
        b.ntouched = 0
        for a in (b.pot, b.pot_b):
            a[:] = np.inf
        for a in (b.state, b.state_b):
            a[:] = 0
        p.plan(cm, s, g)
        n2 = int(b.out[ex.D_NCAND])
        again = b.touched[b.touched.shape[0] - n2:][::-1]
        assert 1 <= n2 < ncand and (again == listed[:n2]).all()
