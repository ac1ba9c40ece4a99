"""Collision truth: the world, the cost map and the planner agree on what is solid; any robot
part touching anything but the floor is a collision; poses are checked with the whole body."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mujoco_checks import ConstantController

from gpp_sim.cli import main
from gpp_sim.map.costmap import INSCRIBED, LETHAL, NO_INFORMATION, Costmap, CostmapParams
from gpp_sim.errors import ConfigError, InvalidPoseError, MapError
from gpp_sim.map.maps import OccupancyMap
from gpp_sim.nav.navigator import NavigatorParams
from gpp_sim.planner import PLANNERS, make_planner
from gpp_sim.resources import maps_dir
from gpp_sim.world.obstacles import Obstacle
from gpp_sim.world.robot import BURGER, RobotHandles
from gpp_sim.experiments.scenarios import random_pairs
from gpp_sim.sim import SimParams, SimWorld, contact_guard, run
from gpp_sim.nav.velocity_smoother import VelocitySmootherParams
from gpp_sim.world.scene import WorldParams, build_world_model, map_yaml_files, wall_geom_ids, world_agreement

SMALL = str(maps_dir() / "small.yaml")
GROUND_TRUTH = NavigatorParams(perception=False)  # stand-in controllers drive blind: no recoveries


def _ros_maps(extmaps):
    return [p for d in sorted((extmaps / "ros").iterdir()) if d.is_dir() for p in map_yaml_files(d)]


@pytest.fixture(scope="module")
def small():
    return SimWorld.from_map(SMALL)


# ---------------------------------------------------------------- one truth for what is solid
@pytest.mark.parametrize("unknown", ["wall", "free"])
def test_no_wall_face_within_the_inscribed_radius_of_a_usable_cell(extmaps, unknown):
    maps = _ros_maps(extmaps) + map_yaml_files(maps_dir())
    assert len(maps) >= 8 and any("willow" in str(m) for m in maps) and any("warehouse" in str(m) for m in maps)
    for mp in maps:
        world = SimWorld.from_map(mp, {"unknown": unknown})
        cm = world.costmap
        assert world_agreement(world.model, cm.cost, cm.frame, cm.params.inscribed_radius) == [], mp
        # and the check is not vacuous: the world has walls and the map has usable cells
        assert len(world.wall_ids) > 0 and (cm.cost < INSCRIBED).any()


def test_the_agreement_check_finds_costmap_2d_centre_distances_too_close(extmaps):
    """costmap_2d measures between cell centres: on its own cost map a 0.05 m cell at
    sqrt(5) cells from a wall cell is usable though the wall face is 0.079 m away."""
    occ = OccupancyMap.load(extmaps / "ros" / "aws_hospital" / "hospital.yaml")
    model = build_world_model(occ, WorldParams(wall_tolerance=0.0))
    plain = Costmap.from_occupancy(occ, CostmapParams())
    bad = world_agreement(model, plain.cost, plain.frame, 0.105)
    assert any(v.distance_m == pytest.approx(math.hypot(1.5, 0.5) * 0.05, abs=1e-9) for v in bad)


def _patchy_map():
    """Free 4 x 3 m room with an unknown 1 x 1 m patch in the middle and walls round it."""
    data = np.zeros((60, 80), np.int8)
    data[0, :] = data[-1, :] = data[:, 0] = data[:, -1] = 100
    data[25:45, 30:50] = -1
    return OccupancyMap.from_array(data, resolution=0.05, source="patchy")


def _box_cells(world):
    """Cells whose centres lie inside some wall box of the compiled model."""
    f = world.occ.frame
    cx, cy = f.cell_to_world(*np.indices(f.shape))
    inside = np.zeros(f.shape, bool)
    for g in wall_geom_ids(world.scene_model):   # the scene holds every wall (the stepped model: a pool)
        (x, y), (hx, hy) = world.scene_model.geom_pos[g, :2], world.scene_model.geom_size[g, :2]
        inside |= (np.abs(cx - x) < hx) & (np.abs(cy - y) < hy)
    return inside


def test_unknown_as_wall_is_lethal_inflated_and_built():
    world = SimWorld(_patchy_map(), world_params=WorldParams(unknown="wall"))
    cost = world.costmap.cost
    assert (cost[25:45, 30:50] == LETHAL).all()
    assert (cost[23:47, 30:50] >= INSCRIBED).all() and (cost[25:45, 28:52] >= INSCRIBED).all()  # inflated round it
    assert 0 < cost[25:45, 53].min() < INSCRIBED         # and decaying beyond
    assert _box_cells(world)[25:45, 30:50].all()


def test_unknown_as_free_is_no_wall_and_no_information():
    world = SimWorld(_patchy_map(), world_params=WorldParams(unknown="free"))
    cost = world.costmap.cost
    assert (cost[25:45, 30:50] == NO_INFORMATION).all()
    assert not _box_cells(world)[25:45, 30:50].any()
    world2 = SimWorld(_patchy_map(), costmap_params=CostmapParams(track_unknown_space=False),
                      world_params=WorldParams(unknown="free"))
    assert (world2.costmap.cost[25:45, 30:50] == 0).all()


def test_bad_unknown_policy_and_a_map_with_nothing_plannable_exit_2(tmp_path, capsys):
    params = tmp_path / "p.yaml"
    params.write_text("unknown: lava\n")
    assert main(["run", "--map", "small", "--start", "1", "1", "0", "--goal", "6.5", "4", "0",
                 "--params", str(params), "--out-dir", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "unknown must be one of wall, free" in err.strip().splitlines()[-1] and "Traceback" not in err

    data = np.full((40, 40), 100, np.int8)
    data[5:35, 10:14] = 0                   # a 0.2 m wide slot: every cell within 0.105 m of a wall
    OccupancyMap.from_array(data, resolution=0.05, source="slot").save(tmp_path / "slot.yaml")
    with pytest.raises(MapError, match="nothing is plannable"):
        SimWorld.from_map(tmp_path / "slot.yaml")
    assert main(["run", "--map", str(tmp_path / "slot.yaml"), "--start", "0.6", "1", "1.57",
                 "--goal", "0.6", "1.5", "1.57", "--out-dir", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err  # progress lines may come first; the error is one line, no traceback
    last = err.strip().splitlines()[-1]
    assert "nothing is plannable" in last and "slot.yaml" in last and "Traceback" not in err


# ---------------------------------------------------------------- poses checked with the whole body
def _wall_face_x(world, y: float) -> float:
    """x of the west face of the first lethal cell east of x = 3 m on the row through y."""
    f = world.occ.frame
    r, c = f.world_to_cell(3.0, y)
    row = world.costmap.cost[r]
    k = c + int(np.argmax(row[c:] == LETHAL))
    return f.origin_x + k * f.resolution


def test_a_pose_whose_footprint_overlaps_a_wall_is_rejected_at_its_yaw(small):
    face = _wall_face_x(small, 1.0)
    x = face - 0.09                     # centre cell free, but the footprint's half width is 0.105
    with pytest.raises(InvalidPoseError, match=r"start pose .*footprint overlaps .*wall"):
        run(small, (x, 1.0, math.pi / 2), (1.0, 4.0, 0.0))
    with pytest.raises(InvalidPoseError, match=r"goal pose .*footprint overlaps"):
        run(small, (1.0, 1.0, 0.0), (x, 1.0, -math.pi / 2))
    # facing the wall, only the 0.041 m nose points at it: the pose is valid
    from gpp_sim.sim import check_pose_on_map

    check_pose_on_map(small, (x, 1.0, 0.0), "start")


# ---------------------------------------------------------------- every robot part collides
def test_only_a_wheel_touching_a_wall_is_a_collision_named_by_part(small, monkeypatch):
    """Beside the wall, heading along it, then curving into it: the right wheel (|y| 0.085 m)
    reaches the wall before the 0.070 m wide body box does."""
    face = _wall_face_x(small, 1.0)
    x = face - 0.115
    monkeypatch.setattr("gpp_sim.episode.make_controller", lambda name, params: ConstantController(0.1, -0.3))
    result = run(small, (x, 1.0, math.pi / 2), (1.0, 4.0, 0.0), params=SimParams(replan_distance=100.0, navigator=GROUND_TRUTH))
    assert result.status == "collision"
    assert result.collision_part == "right_wheel"
    assert result.collision_geom.startswith("wall_")
    assert "right_wheel" in result.message
    js = result.to_json()
    assert js["collision_part"] == "right_wheel" and js["collision_geom"] == result.collision_geom


def test_clearance_is_measured_from_the_whole_robot(small):
    import mujoco

    face = _wall_face_x(small, 1.0)
    x = face - 0.115
    d = mujoco.MjData(small.model)
    small.handles.set_pose(small.model, d, x, 1.0, math.pi / 2)
    # the wheel's outer face is 0.085 m from the centre line, the body box's side 0.070 m
    assert small.clearance(d) == pytest.approx(0.115 - 0.085, abs=1e-6)


@pytest.mark.parametrize("pool", [True, False])
def test_clearance_visits_nearest_walls_first_and_equals_measuring_every_wall(pool):
    """Oracle: the minimum of mj_geomDistance between every robot collision geom and every wall
    and obstacle of the scene model (no pruning), at poses near walls, tilted ones included."""
    import mujoco

    w = SimWorld.from_map(maps_dir() / "hospital.yaml", {"collision_pool": pool})
    pairs = random_pairs(w.occ, 6, seed=2, min_clearance=0.12, min_distance=1.0, costmap=w.costmap)
    w = w.with_scene(obstacles=(Obstacle(shape="cylinder", pos=(pairs[0][0][0] + 0.35, pairs[0][0][1]),
                                         radius=0.1),))
    sm = w.scene_model
    solids = np.concatenate([wall_geom_ids(sm), w.obstacle_ids]).tolist()
    robot = sorted(RobotHandles.from_model(sm).collision_geoms)
    reach = 0.6
    seen = []
    for k, (start, _) in enumerate(pairs):
        d = mujoco.MjData(w.model)
        w.handles.set_pose(w.model, d, *start)
        if k % 2:
            d.qpos[3:7] = [math.cos(0.2), math.sin(0.2), 0.0, 0.0]   # rolled 0.4 rad
        mujoco.mj_forward(w.model, d)
        got = w.clearance(d, reach=reach)
        sd = mujoco.MjData(sm)
        sd.qpos[:] = d.qpos
        sd.mocap_pos[:] = d.mocap_pos
        mujoco.mj_forward(sm, sd)
        want = min([reach] + [mujoco.mj_geomDistance(sm, sd, g, s, reach, None) for g in robot for s in solids])
        assert got == want
        for floor in (0.0, 0.5 * want, want, 1.5 * want, 0.05, 10.0):  # the loop's floor: min(distance, floor)
            assert w.clearance(d, reach=reach, floor=floor) == min(want, floor)
        seen.append(got)
    assert min(seen) < 0.3 < reach   # near walls: the pruning had something to prune


@pytest.mark.parametrize("pool", [True, False])
def test_a_clearance_memo_skips_queries_and_gives_every_answer_of_measuring(pool):
    """Along straight drives at 1 cm a step into walls and an obstacle, with the loop's floor (the
    least so far, at least a guard), the memo's answers equal those measured without it, while
    it skips most of the box queries."""
    import mujoco
    from gpp_sim.world.sim_world import ClearanceMemo

    w = SimWorld.from_map(maps_dir() / "hospital.yaml", {"collision_pool": pool})
    pairs = random_pairs(w.occ, 4, seed=5, min_clearance=0.3, min_distance=1.0, costmap=w.costmap)
    w = w.with_scene(obstacles=(Obstacle(shape="box", pos=(pairs[0][0][0] + 0.45, pairs[0][0][1]),
                                         size=(0.1, 0.1)),))
    queries = {"n": 0, "memo": 0}
    if pool:
        index = w.pool.walls.index
        nearest = index.nearest

        def counted(*a, **k):
            queries["n"] += 1
            return nearest(*a, **k)
        index.nearest = counted
    steps = 0
    for (x0, y0, _), _ in pairs:
        for heading in (0.0, 0.5 * math.pi, math.pi, 1.5 * math.pi):
            memo, least = ClearanceMemo(), math.inf
            d = mujoco.MjData(w.model)
            for k in range(80):
                x, y = x0 + 0.01 * k * math.cos(heading), y0 + 0.01 * k * math.sin(heading)
                w.handles.set_pose(w.model, d, x, y, heading)
                mujoco.mj_forward(w.model, d)
                floor = max(least, 0.04)
                want = w.clearance(d, reach=0.6, floor=floor)
                before = queries["n"]
                assert w.clearance(d, reach=0.6, floor=floor, memo=memo) == want, (x, y)
                queries["memo"] += queries["n"] - before
                least = min(least, want)
                steps += 1
    if pool:
        assert queries["memo"] < 0.85 * steps     # without the memo: one query a step (here 77 %)
    assert steps == 4 * 4 * 80


def test_wheels_and_caster_on_the_floor_are_not_collisions_but_a_tipped_body_is(small):
    import mujoco

    m = small.model
    d = mujoco.MjData(m)
    small.handles.set_pose(m, d, 1.0, 1.0, 0.0)
    mujoco.mj_step(m, d, 50)
    assert d.ncon >= 3 and small.contacts(d) == (0, None)  # resting on wheels and caster
    # lying on its side on the floor (rolled 90 deg about x), wheels off the ground
    a = small.handles.free_qpos
    d.qpos[a:a + 3] = (1.0, 1.0, 0.068)  # the body box's side (0.070 m) 2 mm into the floor
    d.qpos[a + 3:a + 7] = (math.cos(math.pi / 4), math.sin(math.pi / 4), 0.0, 0.0)
    d.qvel[:] = 0
    mujoco.mj_forward(m, d)
    n, (part, other) = small.contacts(d)
    assert n >= 1 and small.geom_name(other) == "floor"
    assert small.geom_name(part) in {"base_collision", "lidar_collision"}


# ---------------------------------------------------------------- contact guard
def test_contact_guard_is_derived_from_speed_reach_and_period(small):
    assert small.reach_m == pytest.approx(math.hypot(0.102, 0.070), abs=1e-4)  # the body box's rear corners
    spin = BURGER.wheel_radius * BURGER.max_wheel_speed * 2 * small.reach_m / BURGER.wheel_separation
    assert contact_guard(small.drive, small.reach_m, 0.2) == pytest.approx(2 * spin * 0.2 + 0.005)
    assert contact_guard(small.drive, small.reach_m, 0.2) > 0.07  # a corner moves ~7 cm in a 5 Hz period


def test_a_low_control_rate_detects_contact_at_the_same_physics_step(monkeypatch):
    """At 2 Hz a control period is 100 physics steps (11 cm at full speed): the collision
    must still be seen at the step it happens, exactly as at 20 Hz. (The collision pool
    must cover the longer period's travel: radius 0.5 m, the smallest safe being 0.49 m.)"""
    world = SimWorld.from_map(SMALL, {"collision_pool_radius": 0.5})
    monkeypatch.setattr("gpp_sim.episode.make_controller", lambda name, params: ConstantController(0.22, 0.0))
    out = {}
    # the velocity smoother's ramp would differ with the rate: let it pass the command as it is
    free = VelocitySmootherParams(max_accel=(1e3, 0.0, 1e3), max_decel=(-1e3, 0.0, -1e3))
    for hz in (20.0, 2.0):
        r = run(world, (3.0, 1.0, 0.0), (6.5, 1.0, 0.0),
                params=SimParams(controller_frequency=hz, replan_distance=100.0, navigator=GROUND_TRUTH,
                                 velocity_smoother=free))
        assert r.status == "collision" and r.collision_part == "base_collision"
        out[hz] = (r.physics_steps, r.trajectory[-1, 1])
    assert out[2.0] == out[20.0]


# ---------------------------------------------------------------- pairs every planner solves
def test_random_pairs_use_the_planners_4_connectivity():
    """Two usable squares touching at one corner are one 8-connected region but two for
    4-connected planners: no pair may join them."""
    occ = OccupancyMap.from_array(np.zeros((100, 100), np.int8), resolution=0.05, source="corner")
    cost = np.full((100, 100), LETHAL, np.uint8)
    cost[10:45, 10:45] = 0
    cost[45:80, 45:80] = 0
    cm = Costmap(cost, occ.frame, CostmapParams())
    pairs = random_pairs(occ, 200, seed=3, min_clearance=0.0, min_distance=0.2, costmap=cm)
    for s, g in pairs:
        rs, rg = occ.world_to_cell(*s[:2]), occ.world_to_cell(*g[:2])
        assert (rs[0] < 45) == (rg[0] < 45), (s, g)


def test_hospital_pairs_are_solved_by_every_planner(extmaps):
    world = SimWorld.from_map(extmaps / "ros" / "aws_hospital" / "hospital.yaml")
    pairs = random_pairs(world.occ, 25, seed=11, min_clearance=0.3, min_distance=5.0, costmap=world.costmap)
    for name in sorted(PLANNERS):
        planner = make_planner(name)
        for s, g in pairs:
            plan = planner.plan(world.costmap, start=s, goal=g)  # raises NoPathError on failure
            assert len(plan.poses) >= 2, name


def test_random_pair_poses_fit_the_footprint_at_their_yaw(small):
    from gpp_sim.map.footprint import footprint_hits

    pairs = random_pairs(small.occ, 40, seed=5, min_clearance=0.11, min_distance=1.0, costmap=small.costmap)
    polygon = BURGER.footprint
    for s, g in pairs:
        for p in (s, g):
            assert footprint_hits(small.occ.frame, small.costmap.cost == LETHAL, polygon, p) == ([], False)


def test_bad_world_params_are_config_errors():
    with pytest.raises(ConfigError, match="unknown must be one of"):
        WorldParams(unknown="maybe")
