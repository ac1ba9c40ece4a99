"""Perception in the loop: things that are not in the map, the scan-fed cost maps, replanning
and Nav2's recoveries, moving actors, and the scenario contract for them."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gpp_sim.cli import main
from gpp_sim.map.costmap import INSCRIBED, LETHAL, Costmap, CostmapParams
from gpp_sim.errors import ConfigError
from gpp_sim.map.grid import GridFrame
from gpp_sim.nav.layers import GlobalCostmap, LocalCostmap, ObstacleLayer, ObstacleLayerParams
from gpp_sim.world.lidar import LidarScan
from gpp_sim.map.maps import OccupancyMap
from gpp_sim.world.obstacles import Actor, Obstacle
from gpp_sim.planner import make_planner
from gpp_sim.experiments.scenarios import load_scenarios
from gpp_sim.sim import SimParams, SimWorld, run


def _room(width_m: float, height_m: float, island=None) -> OccupancyMap:
    """A walled room at 0.05 m; ``island`` (x0, y0, x1, y1) is a block inside it."""
    res = 0.05
    data = np.zeros((int(round(height_m / res)), int(round(width_m / res))), np.int8)
    data[0, :] = data[-1, :] = data[:, 0] = data[:, -1] = 100
    if island is not None:
        x0, y0, x1, y1 = (int(round(v / res)) for v in island)
        data[y0:y1, x0:x1] = 100
    return OccupancyMap.from_array(data, resolution=res, source="room")


@pytest.fixture(scope="module")
def two_corridors():
    """8 x 4 m with a block in the middle: a lower and an upper corridor, 1.35 m each."""
    return SimWorld(_room(8.0, 4.0, island=(2.0, 1.4, 6.0, 2.6)))


START, GOAL = (1.0, 0.7, 0.0), (7.0, 0.7, 0.0)
BLOCK = Obstacle("box", (4.0, 0.72), size=(0.4, 1.3))


def _inside_box(traj, o: Obstacle, margin: float = 0.0) -> bool:
    hx, hy = 0.5 * o.size[0] + margin, 0.5 * o.size[1] + margin
    return bool(np.any((np.abs(traj[:, 1] - o.pos[0]) < hx) & (np.abs(traj[:, 2] - o.pos[1]) < hy)))


# ---------------------------------------------------------------- the closed loop
def test_an_unmapped_box_on_the_plan_is_seen_and_avoided(two_corridors):
    w = two_corridors
    plan = make_planner("gpp").plan(w.costmap, START, GOAL)
    box = Obstacle("box", tuple(plan.poses[len(plan.poses) // 2, :2]), size=(0.35, 0.35))
    assert _inside_box(np.column_stack([np.zeros(len(plan.poses)), plan.poses[:, :2]]), box)  # on the first plan
    r = run(w.with_scene([box]), START, GOAL)
    assert r.status == "arrived", r.message
    assert r.collisions == 0 and r.collided_with is None
    assert r.replans >= 1
    assert not _inside_box(r.trajectory, box, margin=0.07)   # the body box's half width never entered it


def test_a_blocked_corridor_is_left_for_the_detour(two_corridors):
    r = run(two_corridors.with_scene([BLOCK]), START, GOAL)
    assert r.status == "arrived", r.message
    assert r.collisions == 0
    assert r.trajectory[:, 2].max() > 2.6          # went round the block through the upper corridor
    assert not _inside_box(r.trajectory, BLOCK, margin=0.07)


def test_a_corridor_blocked_with_no_detour_ends_after_the_recoveries():
    w = SimWorld(_room(8.0, 1.4)).with_scene([Obstacle("box", (4.0, 0.7), size=(0.4, 1.3))])
    r = run(w, START, GOAL, params=SimParams(max_time=600.0))
    # the last failure names the server: each recovery clears the cost maps, so the planner finds the
    # corridor free again and the controller, seeing the box on the local cost map, fails FollowPath
    # (it waits for the cleared local map to refill first, as Nav2's waitForCostmap does, so the 1 Hz
    # replanning on the refilled global map may fail in the last round too: the abort is then no_plan)
    assert "collision ahead" in r.message, r.message
    last_round = [e[1] for e in r.events[max(i for i, e in enumerate(r.events) if e[1] == "recovery"):]]
    assert r.status == ("no_plan" if "planner_failed" in last_round else "stuck"), (r.status, last_round)
    assert r.collisions == 0
    assert set(r.recovery_kinds) <= {"clear_costmaps", "spin", "wait", "backup"} and "wait" in r.recovery_kinds
    assert r.sim_time_s < 150.0                    # bounded: six recoveries, not the 600 s limit
    kinds = [e[1] for e in r.events]
    # six recovery rounds: a behaviour that fails (collision ahead) hands on to the next in its round
    assert kinds.count("recovery") == r.recoveries == sum(r.recovery_kinds.values())
    assert r.recoveries - kinds.count("recovery_failed") == 6 and kinds[-1] == "aborted"
    assert r.trajectory[:, 1].max() < 4.0 - 0.2 - 0.04   # never pushed into the box (face at 3.8 m)


@pytest.mark.parametrize("tree", ["main", "humble"])
def test_the_steady_tick_is_the_full_tick(monkeypatch, two_corridors, tree):
    """The tree's shortened tick (bt.SteadyTick) against ticking every node: the same trajectory,
    events and result bit for bit, through a detour and through recoveries to an abort, and the
    short tick was the one that ran on most control periods."""
    from gpp_sim.nav import bt
    from gpp_sim.nav.navigator import NavigatorParams

    blocked = SimWorld(_room(8.0, 1.4)).with_scene([Obstacle("box", (4.0, 0.7), size=(0.4, 1.3))])
    params = SimParams(max_time=600.0, navigator=NavigatorParams(bt=tree))
    cases = [(two_corridors.with_scene([BLOCK]), ("arrived",)), (blocked, ("stuck", "no_plan"))]
    steady = bt.SteadyTick._steady
    taken = []
    monkeypatch.setattr(bt.SteadyTick, "_steady", lambda self, bb: taken.append(steady(self, bb)) or taken[-1])
    short = [run(w, START, GOAL, params=params) for w, _ in cases]
    monkeypatch.setattr(bt.SteadyTick, "tick", lambda self, bb: self.root.tick(bb))
    full = [run(w, START, GOAL, params=params) for w, _ in cases]
    for a, b, (_, status) in zip(short, full, cases):
        assert a.status == b.status and a.status in status
        assert np.array_equal(a.trajectory, b.trajectory) and a.events == b.events
        assert (a.plans, a.recoveries, a.physics_steps) == (b.plans, b.recoveries, b.physics_steps)
    assert sum(taken) > 0.6 * len(taken)           # the rest: plans due, recoveries, behaviours


def test_an_actor_crossing_the_path_at_walking_speed_is_waited_for():
    w = SimWorld(_room(8.0, 4.0))
    start, goal = (1.0, 2.0, 0.0), (7.0, 2.0, 0.0)
    free = run(w, start, goal)
    t_cross = free.trajectory[np.argmax(free.trajectory[:, 1] > 3.3), 0]   # when the robot would pass x = 3.3
    actor = Actor(radius=0.25, speed=0.8, waypoints=((4.0, 0.4), (4.0, 3.6)), mode="once",
                  start_time=max(0.0, t_cross - 1.6 / 0.8))
    r = run(w.with_scene(actors=[actor]), start, goal)
    assert r.status == "arrived", r.message
    assert r.collisions == 0 and r.collided_with is None
    assert 0.0 < r.min_actor_distance_m < 0.8      # it came close and the robot did not touch it
    assert r.sim_time_s > free.sim_time_s          # the robot yielded


def test_perception_false_is_the_ground_truth_loop(two_corridors):
    """Planner-only studies: the unmapped box is not seen, the robot drives into it."""
    r = run(two_corridors.with_scene([BLOCK]), START, GOAL, params=SimParams.from_mapping({"perception": False}))
    assert r.status == "collision" and r.collided_with == "obstacle" and r.collision_geom == "obstacle_0"
    assert r.replans == 0 and r.recoveries == 0


def test_an_actor_walking_into_the_robot_is_an_actor_collision():
    w = SimWorld(_room(4.0, 3.0))
    actor = Actor(radius=0.25, speed=0.6, waypoints=((3.6, 1.5), (0.4, 1.5)), mode="once")   # head-on
    r = run(w.with_scene(actors=[actor]), (0.8, 1.5, 0.0), (3.0, 1.5, 0.0),
            params=SimParams.from_mapping({"perception": False}))
    assert r.status == "collision" and r.collided_with == "actor" and r.collision_geom == "actor_0"


# ---------------------------------------------------------------- the layers alone
def _scan(origin, angles, ranges):
    return LidarScan(0.0, np.asarray(angles, float), np.asarray(ranges, float), np.array([*origin, 0.18]),
                     np.eye(3))


def test_obstacle_layer_rays_follow_angles_changed_in_place_and_keep_their_precision():
    """The layer computes its rays' cosines once per angles array: angles changed in place trace
    as fresh arrays of the same values do, and float32 angles keep their own precision (as the
    per-ray math.cos had them)."""
    rng = np.random.default_rng(5)
    angles = rng.uniform(-math.pi, math.pi, 50)
    shared = ObstacleLayer(GridFrame(200, 200, 0.05), ObstacleLayerParams())
    fresh = ObstacleLayer(GridFrame(200, 200, 0.05), ObstacleLayerParams())
    origin = np.array([5.0, 5.0, 0.18])
    for _ in range(4):
        ranges = rng.uniform(0.3, 2.4, 50)
        box = shared.update([LidarScan(0.0, angles, ranges, origin, np.eye(3))])
        assert fresh.update([LidarScan(0.0, angles.copy(), ranges, origin, np.eye(3))]) == box
        np.testing.assert_array_equal(fresh.grid, shared.grid)
        angles += rng.uniform(-0.5, 0.5, 50)        # in place: the same array object next time
    frozen = angles.copy()                           # read-only (as a lidar's own angles): known by identity
    frozen.flags.writeable = False
    for _ in range(2):
        ranges = rng.uniform(0.3, 2.4, 50)
        box = shared.update([LidarScan(0.0, frozen, ranges, origin, np.eye(3))])
        assert fresh.update([LidarScan(0.0, frozen.copy(), ranges, origin, np.eye(3))]) == box
        np.testing.assert_array_equal(fresh.grid, shared.grid)
    a32 = rng.uniform(-math.pi, math.pi, 200).astype(np.float32)
    shared.update([LidarScan(0.0, a32, rng.uniform(0.3, 2.4, 200), origin, np.eye(3))])
    cos_a, sin_a = shared._trig_of(a32)
    assert (cos_a.astype(np.float32) == cos_a).all() and (sin_a.astype(np.float32) == sin_a).all()
    assert not (np.cos(a32.astype(np.float64)).astype(np.float32) == np.cos(a32.astype(np.float64))).all()


def test_obstacle_layer_marks_hits_and_clears_the_ray():
    frame = GridFrame(100, 100, 0.05)
    layer = ObstacleLayer(frame, ObstacleLayerParams())
    layer.grid[50, 60:70] = LETHAL                      # an old mark the ray now passes through
    layer.update([_scan((2.5, 2.525), [0.0], [1.0])])   # a hit at x = 3.5 on row 50
    assert layer.grid[50, 70] == LETHAL                 # the cell the ray enters at the hit
    assert (layer.grid[50, 50:70] == 0).all()           # cleared up to it
    layer.update([_scan((2.5, 2.525), [0.0], [2.7])])   # beyond obstacle_max_range 2.5: clears, no mark
    assert layer.grid[50, 70] == 0 and (layer.grid[50, 50:] != LETHAL).all()
    layer.grid[50, 60:70] = LETHAL
    before = layer.grid.copy()
    assert layer.update([_scan((2.5, 2.525), [0.0], [np.inf])]) is None   # no return: neither clears nor marks
    np.testing.assert_array_equal(layer.grid, before)


def test_inf_is_valid_reads_a_no_return_ray_as_range_max_as_nav2_rewrites_it():
    """Nav2's ``inf_is_valid`` source flag (laserScanValidInfCallback): a +inf reading becomes
    range_max - 0.1 mm. With the LDS's 3.5 m the ray then clears out to raytrace_max_range
    (3.0 m: x = 4.0, column 80, end cell included) and marks nothing (3.4999 m is past
    obstacle_max_range 2.5); with obstacle_max_range 4 it marks the cell the ray enters at
    3.4999 m (x = 4.5249: column 90). Without the flag (Nav2's default) the ray does nothing."""
    frame = GridFrame(200, 100, 0.05)
    ray = LidarScan(0.0, np.array([0.0]), np.array([np.inf]), np.array([1.0, 2.525, 0.18]), np.eye(3), 3.5)
    old = np.zeros(frame.shape, np.uint8)
    old[50, 30:100] = LETHAL                                    # marks along the ray from x = 1.5 to 5.0
    default = ObstacleLayer(frame, ObstacleLayerParams())
    default.grid[:] = old
    assert default.update([ray]) is None
    np.testing.assert_array_equal(default.grid, old)
    valid = ObstacleLayer(frame, ObstacleLayerParams(inf_is_valid=True))
    valid.grid[:] = old
    assert valid.update([ray]) == (50, 30, 51, 81)
    assert (valid.grid[50, 30:81] == 0).all() and (valid.grid[50, 81:100] == LETHAL).all()
    far = ObstacleLayer(frame, ObstacleLayerParams(inf_is_valid=True, obstacle_max_range=4.0), default=0)
    far.update([ray])
    assert list(zip(*np.nonzero(far.grid == LETHAL))) == [(50, 90)]
    # a scan that does not know its range_max (hand-made) keeps its inf: nothing to rewrite it as
    unknown = ObstacleLayer(frame, ObstacleLayerParams(inf_is_valid=True))
    unknown.grid[:] = old
    assert unknown.update([_scan((1.0, 2.525), [0.0], [np.inf])]) is None


def test_global_costmap_reinflates_only_round_the_change_and_matches_a_full_inflation():
    from gpp_sim.map.costmap import inflate

    static = np.zeros((120, 160), np.uint8)
    static[0, :] = static[:, 0] = LETHAL
    frame = GridFrame(160, 120, 0.05)
    params = CostmapParams(solid_cells=True)
    g = GlobalCostmap(static, frame, params)
    g.update([_scan((4.0, 3.0), np.linspace(0, 1.0, 20), np.full(20, 1.2))])
    full = inflate(np.where(g.obstacles.grid == LETHAL, np.uint8(LETHAL), static), 0.05, params)
    np.testing.assert_array_equal(g.costmap.cost, full)
    g.clear()
    np.testing.assert_array_equal(g.costmap.cost, inflate(static, 0.05, params))


@pytest.mark.parametrize("inflate_unknown", [False, True])
def test_global_costmap_marks_inflated_alone_equal_static_and_marks_inflated_together(inflate_unknown):
    """The windowed update inflates only the marks and takes the maximum with the static
    inflation; oracle: costmap_2d's updateWithMax in one grid (a mark or a cleared cell
    overwrites static unknown), then inflating it, with unknown patches, marks and cleared
    cells on unknown cells and marks next to walls."""
    from gpp_sim.map.costmap import NO_INFORMATION, inflate

    rng = np.random.default_rng(4)
    static = np.zeros((140, 180), np.uint8)
    static[0, :] = static[:, 0] = static[70, 20:120] = LETHAL
    for _ in range(25):
        a, b = rng.integers(0, 130), rng.integers(0, 170)
        static[a:a + 9, b:b + 9] = np.where(static[a:a + 9, b:b + 9] == LETHAL, LETHAL, NO_INFORMATION)
    frame = GridFrame(180, 140, 0.05)
    params = CostmapParams(solid_cells=True, track_unknown_space=True, inflate_unknown=inflate_unknown)
    g = GlobalCostmap(static, frame, params)
    for trial in range(12):
        r, c = rng.integers(5, 135), rng.integers(5, 175)
        n = rng.integers(1, 30)
        rows = np.clip(r + rng.integers(-15, 15, n), 0, 139)
        cols = np.clip(c + rng.integers(-15, 15, n), 0, 179)
        g.obstacles.grid[rows, cols] = LETHAL if trial % 3 else 0       # every third trial clears
        g._reinflate((int(rows.min()), int(cols.min()), int(rows.max()) + 1, int(cols.max()) + 1))
        grid = g.obstacles.grid
        master = np.where(grid == LETHAL, np.uint8(LETHAL), static)
        master = np.where((grid == 0) & (static == NO_INFORMATION), np.uint8(0), master)
        np.testing.assert_array_equal(g.cost, inflate(master, 0.05, params))
    assert (g.cost == NO_INFORMATION).any() and (g.cost == INSCRIBED).any()
    cleared = (g.obstacles.grid == 0) & (static == NO_INFORMATION)
    assert cleared.any() and (g.cost[cleared] != NO_INFORMATION).all()


def test_global_costmap_window_with_too_many_marks_to_stamp_matches_a_full_inflation(monkeypatch):
    """A window whose marks are too many to stamp (a checkerboard: every mark an edge cell) goes
    through inflate's envelope, over static unknown the scans saw; oracle as above."""
    from gpp_sim.map.costmap import NO_INFORMATION, inflate
    import gpp_sim.nav.layers as layers

    static = np.zeros((140, 180), np.uint8)
    static[0, :] = static[:, 0] = LETHAL
    static[30:60, 40:90] = NO_INFORMATION
    params = CostmapParams(solid_cells=True, track_unknown_space=True)
    g = GlobalCostmap(static, GridFrame(180, 140, 0.05), params)
    calls = []
    monkeypatch.setattr(layers, "inflate", lambda *a, **k: calls.append(a[0].shape) or inflate(*a, **k))
    rr, cc = np.mgrid[20:120, 30:130]
    board = (rr + cc) % 2 == 0
    g.obstacles.grid[rr[board], cc[board]] = LETHAL
    g.obstacles.grid[rr[~board], cc[~board]] = 0
    g._reinflate((20, 30, 120, 130))
    assert (140, 148) in calls, "the window was stamped, not inflated by the envelope"   # rows clamped, cols 30 - 2R..
    grid = g.obstacles.grid
    master = np.where(grid == LETHAL, np.uint8(LETHAL), static)
    master = np.where((grid == 0) & (static == NO_INFORMATION), np.uint8(0), master)
    np.testing.assert_array_equal(g.cost, inflate(master, 0.05, params))


def test_local_costmap_rolls_with_the_robot_and_keeps_what_it_saw():
    local = LocalCostmap(CostmapParams())
    local.update([_scan((1.0, 1.0), [0.0], [1.0])], (1.0, 1.0, 0.0))
    assert local.cost_at(2.01, 1.01) == LETHAL
    local.update([], (1.5, 1.0, 0.0))                   # moved 0.5 m: the mark stays where it is in the world
    assert local.cost_at(2.01, 1.01) == LETHAL and local.in_collision(2.01, 1.01)
    local.update([], (5.0, 5.0, 0.0))                   # far away: it rolled out of the window
    assert not local.obstacles.grid.any()


def test_deferred_cost_map_updates_give_the_maps_of_updates_run_one_by_one():
    """Queued updates (``defer``) run when the map is first read: the same local and global maps
    as running each update at once, and nothing computed while nobody reads."""
    from gpp_sim.map.footprint import convex_fill_cells, footprint_from_radius

    rng = np.random.default_rng(3)
    static = np.zeros((120, 160), np.uint8)
    static[0, :] = static[:, 0] = static[60, 30:100] = LETHAL
    frame, params = GridFrame(160, 120, 0.05), CostmapParams()
    circle = footprint_from_radius(0.105)
    now_l, now_g = LocalCostmap(params), GlobalCostmap(static, frame, params)
    later_l, later_g = LocalCostmap(params), GlobalCostmap(static, frame, params)
    for step in range(12):
        pose = (2.0 + 0.15 * step, 1.5 + 0.05 * step, 0.3 * step)
        scan = _scan(pose[:2], rng.uniform(-math.pi, math.pi, 40), rng.uniform(0.3, 2.5, 40))
        clear = lambda f, pose=pose: convex_fill_cells(f, circle, pose)   # noqa: E731
        now_l.update([scan], pose, clear)
        now_g.update([scan], clear(frame))
        later_l.defer([scan], pose, clear)
        later_g.defer([scan], clear)
        if step == 5:                                # a reader in between: the queue runs up to here
            np.testing.assert_array_equal(later_l.cost, now_l.cost)
    assert len(later_l._pending) == 6 and len(later_g._pending) == 12 and later_g.__dict__["_updates"] == 0
    np.testing.assert_array_equal(later_l.cost, now_l.cost)
    assert later_l.frame == now_l.frame and later_l.updates == now_l.updates == 12
    np.testing.assert_array_equal(later_l.obstacles.grid, now_l.obstacles.grid)
    np.testing.assert_array_equal(later_g.costmap.cost, now_g.costmap.cost)
    np.testing.assert_array_equal(later_g.obstacles.grid, now_g.obstacles.grid)
    assert (now_g.costmap.cost != now_g._base).any()     # the scans did change the global map
    later_l.defer([], (9.0, 5.0, 0.0))
    later_l.clear()                                  # a clear runs the queue first, then clears
    assert later_l.frame != now_l.frame and not later_l.current and not later_l.obstacles.grid.any()
    for _ in range(LocalCostmap.MAX_PENDING + 3):    # a long queue runs by itself (bounded memory)
        later_l.defer([], (9.0, 5.0, 0.0))
    assert len(later_l._pending) == 3 and later_l.__dict__["_updates"] == 13 + LocalCostmap.MAX_PENDING


def test_actor_positions_follow_their_mode():
    a = Actor(radius=0.2, speed=1.0, waypoints=((0.0, 0.0), (2.0, 0.0)), mode="pingpong")
    assert a.position(1.0) == pytest.approx((1.0, 0.0)) and a.position(3.0) == pytest.approx((1.0, 0.0))
    loop = Actor(radius=0.2, speed=1.0, waypoints=((0.0, 0.0), (2.0, 0.0), (2.0, 2.0)), mode="loop")
    back = 4.0 + math.sqrt(8)  # the closing leg (2, 2) -> (0, 0) included
    assert loop.position(back) == pytest.approx((0.0, 0.0)) and loop.position(back + 1.0) == pytest.approx((1.0, 0.0))
    assert loop.position(4.0 + 0.5 * math.sqrt(8)) == pytest.approx((1.0, 1.0))
    once = Actor(radius=0.2, speed=1.0, waypoints=((0.0, 0.0), (2.0, 0.0)), mode="once", start_time=1.0)
    assert once.position(0.5) == (0.0, 0.0) and once.position(10.0) == (2.0, 0.0)


def test_the_compiled_walk_places_every_actor_where_actor_at_puts_it():
    """ActorDriver.positions_array (one compiled call for all actors) against Actor.at, bit for
    bit: every mode, repeated and zero-length legs, one waypoint, distances on waypoints and
    beyond a whole cycle; and the next period's start is the kept end."""
    from gpp_sim.world.obstacles import ActorDriver

    rng = np.random.default_rng(3)
    actors = [Actor(radius=0.2, speed=float(rng.uniform(0.2, 1.5)), mode=mode,
                    waypoints=tuple(map(tuple, rng.uniform(-5, 5, (k, 2)).tolist())))
              for mode in ("once", "loop", "pingpong") for k in (2, 3, 6)]
    actors += [Actor(radius=0.2, speed=0.5, waypoints=((1.0, 2.0),), mode="once"),
               Actor(radius=0.2, speed=0.5, waypoints=((0.0, 0.0), (0.0, 0.0), (1.0, 0.0), (1.0, 0.0)), mode="pingpong")]
    d = ActorDriver(actors, robot_reach=0.15)
    for t in np.concatenate([rng.uniform(0.0, 200.0, 300), [0.0, 1.0, 2.0]]):
        d.walked = [float(v) for v in rng.uniform(0.0, 60.0, len(actors))]
        d.rate = [a.speed for a in actors]
        got = d.positions_array(float(t))
        want = [a.at(w + r * (float(t) - d.t0)) for a, w, r in zip(actors, d.walked, d.rate)]
        assert got.tolist() == [list(p) for p in want]
        assert [d._at(i, d.walked[i] + d.rate[i] * (float(t) - d.t0)) for i in range(len(actors))] == want
    for a in actors:            # waypoints and arc lengths exactly
        for s in a._cum:
            dd = ActorDriver([a], robot_reach=0.15)
            dd.walked, dd.rate = [s], [0.0]
            assert dd.positions_array(0.0).tolist() == [list(a.at(s))]

# ---------------------------------------------------------------- the scenario contract
def _scenario_file(tmp_path, entry: str) -> str:
    (tmp_path / "s.yaml").write_text(
        "scenarios:\n  - id: walk\n    map: small\n    start: [1.0, 1.0, 0.0]\n    goal: [6.5, 4.0, 1.57]\n" + entry)
    return str(tmp_path / "s.yaml")


def test_scenario_obstacles_and_actors_are_read_and_reach_the_world(tmp_path):
    path = _scenario_file(tmp_path, "    obstacles:\n      - {shape: box, pos: [2.5, 1.0], size: [0.4, 0.3], yaw: 0.5}\n"
                                    "      - {shape: cylinder, pos: [5.5, 2.0], radius: 0.2}\n"
                                    "    actors:\n      - {radius: 0.25, speed: 0.6, waypoints: [[5, 1], [5, 5]]}\n")
    (s,) = load_scenarios(path)
    assert [o.shape for o in s.obstacles] == ["box", "cylinder"] and s.actors[0].mode == "pingpong"
    assert s.to_json()["obstacles"][0] == {"shape": "box", "pos": [2.5, 1.0], "size": [0.4, 0.3], "yaw": 0.5,
                                           "height": 0.5}
    import mujoco

    w = SimWorld.from_map(s.map).with_scene(s.obstacles, s.actors)
    m = w.model
    g = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "obstacle_0")
    assert list(m.geom_size[g, :2]) == pytest.approx([0.2, 0.15])
    assert m.nmocap == 1 and mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "actor_0") >= 0


@pytest.mark.parametrize("entry,words", [
    ("    obstacles:\n      - {shape: box, pos: [20.0, 1.0], size: [0.4, 0.3]}\n", ["obstacles[0]", "'pos'", "outside"]),
    ("    obstacles:\n      - {shape: box, pos: [1.05, 1.0], size: [0.4, 0.3]}\n", ["obstacles[0]", "start"]),
    ("    obstacles:\n      - {shape: cone, pos: [2.0, 1.0]}\n", ["obstacles[0]", "'shape'"]),
    ("    obstacles:\n      - {shape: cylinder, pos: [2.0, 1.0], radius: -0.2}\n", ["obstacles[0]", "'radius'"]),
    ("    obstacles:\n      - {shape: box, pos: [2.0, 1.0], size: [0.4, -1]}\n", ["obstacles[0]", "'size'"]),
    ("    actors:\n      - {radius: 0.25, speed: 0.6, waypoints: [[5, 1]], mode: loop}\n",
     ["actors[0]", "two waypoints"]),
    ("    actors:\n      - {radius: 0.25, speed: -1, waypoints: [[5, 1], [5, 2]]}\n", ["actors[0]", "'speed'"]),
    ("    actors:\n      - {radius: 0.25, speed: 1, waypoints: [[5, 1], [5, 2]], mode: jog}\n",
     ["actors[0]", "'mode'"]),
])
def test_bad_obstacles_and_actors_exit_2_naming_scenario_entry_and_field(tmp_path, capsys, entry, words):
    path = _scenario_file(tmp_path, entry)
    with pytest.raises(ConfigError) as exc:
        load_scenarios(path)
    assert "'walk'" in str(exc.value) and all(w in str(exc.value) for w in words), str(exc.value)
    assert main(["run", "--scenario", path, "--json", str(tmp_path / "r.json")]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and all(w in err.strip().splitlines()[-1] for w in words)


def test_an_actor_with_a_yield_distance_waits_for_the_robot(monkeypatch):
    """Head-on towards a robot that stands still: a kinematic actor walks into it, one with a
    yield distance stops that far before the robot's reach."""
    from mujoco_checks import ConstantController

    from gpp_sim.nav.navigator import NavigatorParams

    monkeypatch.setattr("gpp_sim.episode.make_controller", lambda name, params: ConstantController(0.0, 0.0))
    w = SimWorld(_room(4.0, 3.0))
    params = SimParams(movement_time_allowance=8.0, navigator=NavigatorParams(perception=False))
    out = {}
    for y in (0.0, 0.3):
        actor = Actor(radius=0.25, speed=0.6, waypoints=((3.6, 1.5), (0.4, 1.5)), mode="once", yield_distance=y)
        out[y] = run(w.with_scene(actors=[actor]), (1.5, 1.5, 0.0), (1.5, 2.5, 1.57), params=params)
    assert out[0.0].status == "collision" and out[0.0].collided_with == "actor"
    assert out[0.3].status == "stuck" and out[0.3].collisions == 0
    # it stopped about yield_distance short of the robot's reach (one 20 Hz period of walking at most)
    assert 0.3 - 0.6 * 0.05 - 0.13 <= out[0.3].min_actor_distance_m <= 0.3 + 0.13


@pytest.mark.parametrize("perception", [False, True])
def test_no_progress_failure_once_the_goal_checker_accepts(monkeypatch, perception):
    """Nav2's controller server asks its goal checker before its progress checker each cycle and
    succeeds when the goal checker accepts, so a robot at rest within tolerance arrives (after
    the settle timeout here: the stub controller never says it is done) instead of failing to
    make progress, however short the progress checker's allowance."""
    from mujoco_checks import ConstantController

    from gpp_sim.nav.navigator import NavigatorParams

    monkeypatch.setattr("gpp_sim.episode.make_controller", lambda name, params: ConstantController(0.0, 0.0))
    params = SimParams(movement_time_allowance=0.5, goal_settle_timeout=2.0,
                       navigator=NavigatorParams(perception=perception))
    r = run(SimWorld(_room(4.0, 3.0)), (1.5, 1.5, 0.0), (1.55, 1.5, 0.1), params=params)
    assert r.status == "arrived", r.message
    assert 2.0 <= r.sim_time_s <= 2.0 + params.settle_time + 0.2


def test_rerun_shows_the_cost_maps_as_they_change_marks_obstacles_and_actors(tmp_path, two_corridors):
    from test_rerun_log import read_rows

    from gpp_sim.observers.rerun_log import RerunLogger

    actor = Actor(radius=0.25, speed=0.5, waypoints=((3.0, 3.2), (5.0, 3.2)), yield_distance=0.4)
    world = two_corridors.with_scene([BLOCK], [actor])
    path = tmp_path / "p.rrd"
    with RerunLogger(rrd_path=path) as lg:
        r = run(world, START, GOAL, logger=lg)
    assert r.status == "arrived"
    rows = read_rows(path)
    local = [x for x in rows["/world/local_costmap"] if x.get("sim_time") is not None]
    marks = [x for x in rows["/world/marks"] if x.get("sim_time") is not None]
    assert len(local) >= r.sim_time_s * 0.9 - 1 and len(marks) == len(local)   # 1 Hz over the run
    assert any(len(x["Points3D:positions"] or []) > 0 for x in marks)         # the box and the actor were marked
    assert len([x for x in rows["/world/costmap"] if x.get("sim_time") is not None]) >= 2  # global, as it changed
    assert rows["/world/obstacles"] and len([x for x in rows["/world/actors"] if x.get("sim_time")]) > 10
    assert any(e[1] == "replan" for e in r.events)


def test_a_yielding_pingpong_walker_kept_waiting_turns_back():
    from gpp_sim.world.obstacles import ActorDriver

    a = Actor(radius=0.25, speed=0.6, waypoints=((3.6, 1.5), (0.4, 1.5)), mode="pingpong", yield_distance=0.3)
    d = ActorDriver([a], robot_reach=0.124, patience=3.0)
    robot = (1.5, 1.5)
    xs = []
    for k in range(200):                     # 10 s at 20 Hz, the robot standing still in its way
        d.period(k * 0.05, robot)
        xs.append(d.positions(k * 0.05)[0][0])
    stop = min(xs)
    assert stop > robot[0] + 0.25 + 0.124      # never reached the robot
    first = xs.index(stop)
    assert max(xs[first:]) > stop + 1.0        # and after waiting it walked back the way it came
    held = [x for x in xs if abs(x - stop) < 1e-9]
    assert 2.9 <= 0.05 * len(held) <= 3.2      # for its 3 s of patience


def test_footprint_clearing_fills_the_cells_whose_centre_lies_inside_the_footprint():
    """Oracle: a cell centre is inside the (convex) Burger footprint iff it lies left of every
    edge of the counter-clockwise polygon; checked over a window of cells round random poses."""
    from gpp_sim.map.footprint import footprint_at, footprint_fill_cells
    from gpp_sim.world.robot import BURGER

    frame = GridFrame(80, 80, 0.05, -2.0, -2.0)
    rng = np.random.default_rng(9)
    for _ in range(200):
        pose = (rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), rng.uniform(-math.pi, math.pi))
        poly = footprint_at(BURGER.footprint, pose)
        area = 0.5 * np.sum(poly[:, 0] * np.roll(poly[:, 1], -1) - np.roll(poly[:, 0], -1) * poly[:, 1])
        if area < 0:
            poly = poly[::-1]
        rows, cols = footprint_fill_cells(frame, BURGER.footprint, pose)
        got = set(zip(rows.tolist(), cols.tolist()))
        rr, cc = np.mgrid[0:80, 0:80]
        px, py = -2.0 + (cc + 0.5) * 0.05, -2.0 + (rr + 0.5) * 0.05
        inside = np.ones(px.shape, bool)
        for (ax, ay), (bx, by) in zip(poly, np.roll(poly, -1, axis=0)):
            inside &= (bx - ax) * (py - ay) - (by - ay) * (px - ax) > 1e-12
        want = set(zip(rr[inside].tolist(), cc[inside].tolist()))
        assert want <= got and len(got - want) <= 2   # centres exactly on an edge may go either way
        assert len(want) >= 8             # the 0.146 x 0.21 m footprint covers about 12 cells


def test_the_observation_buffer_keeps_the_newest_scan_or_those_within_the_persistence():
    """costmap_2d's ObservationBuffer: with observation_persistence 0 an update marks from the
    newest scan only (not from every scan since the last update), else from those that came
    within the persistence of the newest."""
    from gpp_sim.sim import Costmaps

    w = SimWorld(_room(4.0, 3.0))
    east = LidarScan(0.0, np.array([0.0]), np.array([1.0]), np.array([2.0, 1.5, 0.18]), np.eye(3))
    north = LidarScan(0.2, np.array([math.pi / 2]), np.array([1.0]), np.array([2.0, 1.5, 0.18]), np.eye(3))
    f = w.costmap.frame
    cell = lambda x, y: f.world_to_cell(x, y)
    for persistence, want_east in ((0.0, False), (0.1, False), (0.3, True)):
        cms = Costmaps(w, SimParams.from_mapping({"observation_persistence": persistence}))
        cms.add_scan(east)
        cms.add_scan(north)
        assert cms.observations == ([east, north] if want_east else [north])
        cms.update(0.0, (1.0, 1.0, 0.0))        # queued: the reads below run it
        grid = cms.global_cm.obstacles.grid
        assert grid[cell(2.0, 2.5 + 0.025)] == LETHAL                 # the newest scan's hit
        assert (grid[cell(3.0 + 0.025, 1.5)] == LETHAL) == want_east
    with pytest.raises(ConfigError, match="observation_persistence"):
        SimParams.from_mapping({"observation_persistence": -1.0})


def test_actor_distance_with_a_floor_is_exact_below_it():
    """The loop passes the smallest distance so far (and its guard) as ``floor``: below it the
    answer is the exact one, from it up it may be any lower bound that is not below the floor."""
    import mujoco

    w = SimWorld(_room(6.0, 3.0))
    actors = [Actor(radius=0.25, speed=0.0, waypoints=((x, 1.5),), mode="once") for x in (2.0, 4.5)]
    w = w.with_scene(actors=actors)
    for x in (1.2, 1.45, 3.0, 3.9):
        d = mujoco.MjData(w.model)
        w.handles.set_pose(w.model, d, x, 1.5, 0.0)
        mujoco.mj_forward(w.model, d)
        exact = w.actor_distance(d)
        oracle = min(mujoco.mj_geomDistance(w.model, d, g, int(a), 1.0, None)
                     for g in sorted(w.handles.collision_geoms) for a in w.actor_geoms)
        if oracle < 1.0:
            assert exact == pytest.approx(oracle, abs=1e-12)
        for floor in (-1.0, 0.0, 0.5 * exact, exact, 2.0 * exact, 5.0):
            got = w.actor_distance(d, floor=floor)
            assert min(got, floor) == min(exact, floor) and got <= exact


def test_actors_placed_from_an_array_land_where_the_list_puts_them():
    """place_actors writes an (n, 2) array in one indexed assignment: the same mocap rows and values
    as the per-actor list, and the drivers' positions_array holds the values of positions."""
    import mujoco

    from gpp_sim.world.pedestrians import make_driver

    actors = [Actor(radius=0.2, speed=0.5, waypoints=((1.0 + k, 1.0), (1.0 + k, 2.0)), behavior=b)
              for k, b in enumerate(("waypoints", "social_force", "waypoints", "orca"))]
    w = SimWorld(_room(6.0, 3.0)).with_scene(actors=actors)
    drv = make_driver(w.actors, w.reach_m, period=0.05, world=w)
    drv.period(0.0, (0.5, 0.5))
    for t in (0.0, 0.02, 0.05):
        arr = drv.positions_array(t)
        assert arr.tolist() == [list(p) for p in drv.positions(t)]
        a, b = mujoco.MjData(w.model), mujoco.MjData(w.model)
        w.place_actors(a, arr)
        w.place_actors(b, drv.positions(t))
        assert np.array_equal(a.mocap_pos, b.mocap_pos) and a.mocap_pos[w.actor_mocap_ids, :2].tolist() == arr.tolist()


def test_a_turn_in_place_is_checked_with_the_footprint_corners():
    """RPP projects a turn in place by the angle that moves the footprint's farthest point half
    a cell and checks the footprint's cost at each pose: a lethal cell beyond the robot_radius
    circle (never under the centre, never under the standing footprint's edges) holds a turn
    towards it, not the opposite turn; the cost map's own circular footprint (robot_radius, no
    polygon) is judged on its centre cell, which a turn never moves."""
    from gpp_sim.nav.footprint_check import footprint_cost
    from gpp_sim.nav.navigator import collision_ahead
    from gpp_sim.world.robot import BURGER

    fp = np.asarray(BURGER.footprint, float)
    f = GridFrame(60, 60, 0.05, -1.5, -1.5)
    pose = (0.013, 0.021, 0.4)
    cost = np.zeros((60, 60), np.uint8)
    cost[29, 32] = LETHAL                                            # centre (0.125, -0.025)
    local = Costmap(cost, f, CostmapParams())
    cx, cy = f.cell_to_world(29, 32)
    assert math.hypot(cx - pose[0], cy - pose[1]) > CostmapParams().robot_radius
    assert footprint_cost(local, pose, fp) < LETHAL
    assert collision_ahead(local, pose, 0.0, 1.0, math.inf, 1.0, fp)       # counter-clockwise: the corner sweeps it
    assert not collision_ahead(local, pose, 0.0, -1.0, math.inf, 1.0, fp)  # clockwise: away from it
    assert not collision_ahead(local, pose, 0.0, 1.0, math.inf, 1.0, None)
    assert not collision_ahead(local, pose, 0.0, 1.0, math.inf, 0.3, fp)   # one step is past the time allowed
    cost[29, 32] = 0
    cost[29, 34] = LETHAL                                            # 0.22 m away: out of the sweep
    assert not collision_ahead(local, pose, 0.0, 1.0, math.inf, 1.0, fp)


def test_after_a_clear_the_controller_waits_for_the_local_costmap_to_refill_from_the_buffer():
    """Nav2: ClearEntireCostmap resets the obstacle layer, which leaves the cost map not current
    (ObstacleLayer::reset), and the controller server's waitForCostmap computes no command until
    the next update, which re-marks what the observation buffer (kept by the clear) still holds;
    so the robot is never driven on a map that has forgotten what the lidar still sees."""
    from gpp_sim.nav.checkers import ProgressChecker
    from gpp_sim.nav.navigator import ControllerServer, NavigatorParams

    class Straight:
        cross_track_error, carrot, calls = 0.0, None, 0
        collision_ahead_check = True     # RPP's isCollisionImminent on its commands

        def command(self, pose, meas, t):
            self.calls += 1
            return (0.2, 0.0)

    pose, ahead = (1.0, 1.0, 0.0), _scan((1.0, 1.0), [0.0], [0.25])   # a person 0.25 m ahead
    local = LocalCostmap(CostmapParams())
    local.update([ahead], pose)
    ctl = Straight()
    cs = ControllerServer(ctl, ProgressChecker(pose[:2], radius=0.5, allowance=100.0),
                          NavigatorParams(failure_tolerance=-1.0), local=local)
    cs.start(0.0, pose)
    assert cs.compute(0.05, pose, (0.0, 0.0), 5.0)[:2] == ((0.0, 0.0), 0) and ctl.calls == 1   # collision ahead: held
    local.clear()
    assert not local.current and local.cost_at(1.26, 1.0) == 0
    assert cs.compute(0.10, pose, (0.0, 0.0), 5.0)[:2] == ((0.0, 0.0), 0) and ctl.calls == 1   # waits, computes nothing
    local.update([ahead], pose)                         # the next update: the same scan from the buffer
    assert local.current and local.cost_at(1.26, 1.0) == LETHAL
    assert cs.compute(0.15, pose, (0.0, 0.0), 5.0)[:2] == ((0.0, 0.0), 0) and ctl.calls == 2   # held again
    local.update([_scan((1.0, 1.0), [0.0], [3.0])], pose)   # the person has gone: the ray clears the cell
    assert cs.compute(0.20, pose, (0.0, 0.0), 5.0)[:2] == ((0.2, 0.0), 0)
