"""Collision pool: the physics model holds every wall the robot can reach, the ray model every wall the
lidar can see, at every step of a run; runs match the full-wall world; bad settings are typed errors."""

from __future__ import annotations

import json
import math

import imageio.v3 as iio

import mujoco
import numpy as np
import pytest
from mujoco_checks import ConstantController

from gpp_sim.cli import main
from gpp_sim.errors import ConfigError
from gpp_sim.world.lidar import Lidar, LidarParams
from gpp_sim.map.maps import OccupancyMap
from gpp_sim.nav.navigator import NavigatorParams
from gpp_sim.world.obstacles import Actor, Obstacle
from gpp_sim.map.costmap import LETHAL
from gpp_sim.world.physics_pool import PoolParams, WallIndex, _capacity
from gpp_sim.resources import maps_dir
from gpp_sim.experiments.scenarios import load_scenarios
from gpp_sim.sim import SimParams, SimWorld, contact_guard, run

SCENARIOS = {s.id: s for s in load_scenarios(maps_dir() / "scenarios.yaml")}
GROUND_TRUTH = NavigatorParams(perception=False)


@pytest.fixture(scope="module")
def worlds():
    cache: dict = {}

    def get(name: str, pooled: bool = True) -> SimWorld:
        key = (name, pooled)
        if key not in cache:
            path = maps_dir() / f"{name}.yaml"
            cache[key] = SimWorld.from_map(path, None if pooled else {"collision_pool": False})
        return cache[key]

    return get


# ---------------------------------------------------------------- the audit (independent oracle)
def missing_contact_walls(world: SimWorld, data, audit: float, log: dict) -> list[int]:
    """Scene walls within ``audit`` m of a robot collision geom (MuJoCo's own distance, in the
    full-wall scene) that no slot of the physics model holds with the wall's exact pose and size."""
    pool, m = world.pool, world.model
    collide = [g for g in world.handles.robot_geoms if m.geom_contype[g] or m.geom_conaffinity[g]]
    scene_ids = pool.sync_robot_geoms(data, np.array(collide))
    held = {}
    for s in pool.contact.slot_ids:
        w = pool.wall_of(int(s))
        if w >= 0:
            held[w] = int(s)
    missing = []
    for w in pool.walls.ids:
        if min(mujoco.mj_geomDistance(pool.scene_model, pool.scene_data, int(g), int(w), audit, None)
               for g in scene_ids) >= audit:
            continue
        log["near"] += 1
        s = held.get(int(w))
        sm = pool.scene_model
        if (s is None or m.geom_contype[s] == 0 or not np.array_equal(m.geom_pos[s], sm.geom_pos[w])
                or not np.array_equal(m.geom_size[s], sm.geom_size[w])
                or not np.array_equal(data.geom_xpos[s], sm.geom_pos[w])):
            missing.append(int(w))
    return missing


def missing_ray_walls(world: SimWorld, origin) -> list[int]:
    """Scene walls within the lidar's cutoff of ``origin`` that the ray model does not hold."""
    pool = world.pool
    cutoff = LidarParams().cutoff
    w = pool.walls
    dx = np.maximum.reduce([w.lo[:, 0] - origin[0], np.zeros(len(w)), origin[0] - w.hi[:, 0]])
    dy = np.maximum.reduce([w.lo[:, 1] - origin[1], np.zeros(len(w)), origin[1] - w.hi[:, 1]])
    seen = set(w.ids[np.hypot(dx, dy) <= cutoff].tolist())
    held = set(pool.rays.held_walls().tolist())
    return sorted(seen - held)


def audited_run(world: SimWorld, monkeypatch, scenario, params: SimParams):
    """``run`` with every physics step taken one at a time and audited; returns result and counts."""
    real_step, real_scan = mujoco.mj_step, Lidar.scan
    log = {"steps": 0, "scans": 0, "missing": [], "ray_missing": [], "near": 0}
    # what the robot can reach before the next refill: its farthest point's travel in one control period
    audit = contact_guard(world.drive, world.reach_m, 1.0 / params.controller_frequency)

    def step(m, d, nstep=1):
        for _ in range(nstep):
            real_step(m, d)
            log["steps"] += 1
            miss = missing_contact_walls(world, d, audit, log)
            log["missing"] += miss
        return None

    def scan(self, data):
        out = real_scan(self, data)
        log["scans"] += 1
        log["ray_missing"] += missing_ray_walls(world, data.site_xpos[world.handles.lidar_site])
        return out

    monkeypatch.setattr(mujoco, "mj_step", step)
    monkeypatch.setattr(Lidar, "scan", scan)
    result = run(world, scenario.start, scenario.goal, params=params)
    monkeypatch.undo()
    return result, log


def narrow_door_world() -> SimWorld:
    """8 x 4 m room split by a wall with a 0.45 m door: the wheels pass within 0.14 m of the jambs."""
    data = np.zeros((80, 160), np.int8)
    data[[0, -1], :] = 100
    data[:, [0, -1]] = 100
    data[:, 78:82] = 100
    data[36:45, 78:82] = 0
    return SimWorld(OccupancyMap.from_array(data, resolution=0.05))


def test_every_reachable_and_visible_wall_is_in_the_models_at_every_step(monkeypatch):
    """Audit a run at 5 Hz control (the longest travel between refills) through a narrow door."""
    world = narrow_door_world()
    scenario = type("S", (), {"start": (1.0, 0.8, 0.0), "goal": (7.0, 3.2, 0.0)})
    result, log = audited_run(world, monkeypatch, scenario, SimParams(controller_frequency=5.0))
    assert result.status == "arrived", result.message
    assert log["steps"] == result.physics_steps and log["scans"] > 10
    assert log["missing"] == [] and log["ray_missing"] == []
    assert log["near"] > 100  # wall-steps within reach were audited
    assert world.pool.contact.refills > 3 and world.pool.contact.overflows == 0
    assert world.pool.contact.max_held > 0  # the run did pass walls


def test_the_audit_fails_when_the_pool_drops_a_wall(worlds, monkeypatch):
    """The same audit catches a pool that leaves out the nearest wall it should hold."""
    world = narrow_door_world()
    real_fill = type(world.pool.contact).fill

    def lossy_fill(self, x, y):
        real_fill(self, x, y)
        if self is world.pool.contact and self.held[0] >= 0:  # drop the wall in the first slot
            self.model.geom_contype[self.slot_ids[0]] = 0

    monkeypatch.setattr(type(world.pool.contact), "fill", lossy_fill)
    scenario = type("S", (), {"start": (1.0, 0.8, 0.0), "goal": (7.0, 3.2, 0.0)})
    _, log = audited_run(world, monkeypatch, scenario, SimParams(controller_frequency=5.0, max_time=40.0))
    assert log["missing"], "the audit must report the dropped wall"


@pytest.mark.parametrize("sid", ["small-around-the-box", "hospital-lobby-to-east-wing"])
def test_pooled_runs_match_the_full_wall_world_bit_for_bit(worlds, sid):
    s = SCENARIOS[sid]
    name = s.map.rsplit("/", 1)[-1].removesuffix(".yaml")
    a = run(worlds(name), s.start, s.goal)
    b = run(worlds(name, pooled=False), s.start, s.goal)
    assert a.status == b.status == "arrived"
    assert a.physics_steps == b.physics_steps
    assert np.array_equal(a.trajectory, b.trajectory)
    assert a.min_clearance_m == b.min_clearance_m and a.collisions == b.collisions == 0


def test_collision_against_a_pooled_wall_matches_the_full_wall_world(worlds, monkeypatch):
    """Driving into a wall: the contact with the slot gives the same stop as with the wall itself,
    reported with the scene's wall name (not the slot's)."""
    monkeypatch.setattr("gpp_sim.episode.make_controller", lambda name, params: ConstantController(0.22, 0.0))
    out = []
    for pooled in (True, False):
        r = run(worlds("small", pooled), (3.0, 1.0, 0.0), (6.5, 1.0, 0.0),
                params=SimParams(replan_distance=100.0, navigator=GROUND_TRUTH))
        out.append(r)
    assert out[0].status == out[1].status == "collision"
    assert out[0].collision_geom == out[1].collision_geom and out[0].collision_geom.startswith("wall_")
    assert out[0].collided_with == out[1].collided_with == "map"
    assert out[0].collision_part == out[1].collision_part
    assert np.array_equal(out[0].trajectory, out[1].trajectory)


def test_obstacles_and_actors_run_in_the_pooled_world_exactly_as_in_the_full_wall_world():
    """Perception on both sides: an unmapped box on the way (a stepped-model geom, seen through the
    ray model) and an actor crossing later (its pose copied into the ray model for each scan)."""
    data = np.zeros((80, 160), np.int8)
    data[[0, -1], :] = 100
    data[:, [0, -1]] = 100
    occ = OccupancyMap.from_array(data, resolution=0.05)
    box = Obstacle("box", (3.0, 2.0), size=(0.35, 0.35))
    free = run(SimWorld(occ).with_scene([box]), (1.0, 2.0, 0.0), (7.0, 2.0, 0.0))
    t_cross = free.trajectory[np.argmax(free.trajectory[:, 1] > 4.8), 0]   # when the robot would pass x = 4.8
    actor = Actor(radius=0.25, speed=0.8, waypoints=((5.5, 0.4), (5.5, 3.6)), mode="once",
                  start_time=max(0.0, t_cross - 1.6 / 0.8))
    out = []
    for pool in (PoolParams(), PoolParams(collision_pool=False)):
        w = SimWorld(occ, pool_params=pool).with_scene([box], [actor])
        out.append(run(w, (1.0, 2.0, 0.0), (7.0, 2.0, 0.0)))
    a, b = out
    assert a.status == b.status == "arrived", a.message
    assert a.replans >= 1 and a.collisions == 0
    assert a.min_actor_distance_m < 1.0                   # the actor came near: seen and avoided alike
    assert a.physics_steps == b.physics_steps and np.array_equal(a.trajectory, b.trajectory)
    assert a.min_clearance_m == b.min_clearance_m and a.min_actor_distance_m == b.min_actor_distance_m


def test_scans_from_the_ray_model_equal_scans_of_the_full_walls(worlds):
    """Along a path across the hospital (ray pool refilled on the way), every scan is identical."""
    pooled, full = worlds("hospital"), worlds("hospital", pooled=False)
    pooled.pool.prepare(pooled.reach_m, contact_guard(pooled.drive, pooled.reach_m, 0.05), 0.05,
                        ray_cutoff=LidarParams().cutoff)
    dp, df = mujoco.MjData(pooled.model), mujoco.MjData(full.model)
    lp = Lidar(pooled.model, LidarParams(noise_std=0.0), scene=pooled.ray_scene)
    lf = Lidar(full.model, LidarParams(noise_std=0.0))
    s = SCENARIOS["hospital-south-ward-to-north-room"]
    compared = 0
    for f in np.linspace(0.0, 1.0, 60):
        x = s.start[0] + f * (s.goal[0] - s.start[0])
        y = s.start[1] + f * (s.goal[1] - s.start[1])
        r, c = pooled.occ.world_to_cell(x, y)
        if pooled.static_layer[r, c] == LETHAL:
            continue
        pooled.handles.set_pose(pooled.model, dp, x, y, 3.0 * f)
        full.handles.set_pose(full.model, df, x, y, 3.0 * f)
        a, b = lp.scan(dp).ranges, lf.scan(df).ranges
        assert np.array_equal(a, b)
        compared += 1
    assert compared > 30 and pooled.pool.rays.refills > 3 and np.isfinite(a).any()


def test_video_of_a_pooled_run_is_the_video_of_the_full_wall_run(worlds, tmp_path):
    """The renderer draws the scene (every wall) at the physics state: same MP4 bytes as the full world."""
    from gpp_sim.observers.video import VideoParams, VideoRecorder

    s = SCENARIOS["small-back"]
    out = []
    for pooled in (True, False):
        w = worlds("small", pooled)
        path = tmp_path / f"v{int(pooled)}.mp4"
        video = VideoRecorder(w.scene_model, path, params=VideoParams(camera="overview", width=160, height=120))
        r = run(w, s.start, s.goal, video=video, params=SimParams(max_time=4.0))
        assert video.frames > 10 and not r.output_errors
        out.append(np.stack(list(iio.imiter(path))))
    assert out[0].shape == out[1].shape and out[0].shape[0] == video.frames
    assert np.array_equal(out[0], out[1])


# ---------------------------------------------------------------- index and sizes against brute force
def test_wall_index_queries_match_brute_force():
    rng = np.random.default_rng(1)
    lo = rng.uniform(-10, 10, (400, 2))
    hi = lo + rng.uniform(0.05, 3.0, (400, 2))
    index = WallIndex(lo, hi)
    for _ in range(200):
        x, y = rng.uniform(-12, 14, 2)
        r = rng.uniform(0.05, 4.0)
        dx = np.maximum.reduce([lo[:, 0] - x, np.zeros(400), x - hi[:, 0]])
        dy = np.maximum.reduce([lo[:, 1] - y, np.zeros(400), y - hi[:, 1]])
        ids, dist = index.query(x, y, r)
        expect = np.flatnonzero(np.hypot(dx, dy) <= r)
        assert np.array_equal(ids, expect)
        assert np.allclose(dist, np.hypot(dx, dy)[expect])
        sq, _ = index.query(x, y, r, square=True)
        expect = np.flatnonzero((lo[:, 0] < x + r) & (hi[:, 0] > x - r) & (lo[:, 1] < y + r) & (hi[:, 1] > y - r))
        assert np.array_equal(sq, expect)


def test_automatic_pool_size_is_the_most_walls_near_a_free_cell(worlds):
    w = worlds("small")
    pool, occ = w.pool, w.occ
    free = w.static_layer != LETHAL   # where the robot's centre may be: off the world's wall boxes
    rr, cc = np.nonzero(free)
    f = occ.frame
    xs, ys = f.origin_x + (cc + 0.5) * f.resolution, f.origin_y + (rr + 0.5) * f.resolution
    r = pool.contact.radius + f.resolution * math.sqrt(0.5)
    lo, hi = pool.walls.lo, pool.walls.hi
    best = 0
    for x, y in zip(xs, ys):
        dx = np.maximum(np.maximum(lo[:, 0] - x, 0), x - hi[:, 0])
        dy = np.maximum(np.maximum(lo[:, 1] - y, 0), y - hi[:, 1])
        best = max(best, int((dx * dx + dy * dy <= r * r).sum()))
    assert pool.needed_size == best == pool.contact.size
    assert _capacity(w.scene_model, pool.walls.ids, pool.contact.radius, free, f) == best


# ---------------------------------------------------------------- bad input
def test_pool_size_too_small_names_the_setting_and_the_smallest_safe_value(worlds):
    need = worlds("small").pool.needed_size
    with pytest.raises(ConfigError, match=rf"collision_pool_size 1 .*collision_pool_size >= {need}"):
        SimWorld.from_map(maps_dir() / "small.yaml", {"collision_pool_size": 1})
    with pytest.raises(ConfigError, match=r"lidar_pool_size 2 .*lidar_pool_size >= \d+"):
        SimWorld.from_map(maps_dir() / "small.yaml", {"lidar_pool_size": 2})
    with pytest.raises(ConfigError, match="collision_pool_radius must be a number > 0"):
        PoolParams(collision_pool_radius=-1.0)


def test_radii_too_small_for_the_control_period_or_the_lidar_are_config_errors():
    w = SimWorld.from_map(maps_dir() / "small.yaml", {"collision_pool_radius": 0.25, "lidar_pool_radius": 4.0})
    s = SCENARIOS["small-back"]
    with pytest.raises(ConfigError, match=r"collision_pool_radius 0.25 m is below the smallest safe value .*"
                                          r"collision_pool_radius >= 0\.\d+"):
        run(w, s.start, s.goal, params=SimParams(controller_frequency=5.0))
    with pytest.raises(ConfigError, match=r"lidar_pool_radius 4 m is below the lidar's ray cutoff 4.5 m"):
        run(w, s.start, s.goal)
    r = run(w, s.start, s.goal, params=SimParams(lidar=False, navigator=GROUND_TRUTH))  # no lidar: the ray radius does not matter
    assert r.status == "arrived"


def test_cli_reports_a_too_small_pool_in_one_line_and_exits_2(tmp_path, capsys):
    params = tmp_path / "p.yaml"
    params.write_text("collision_pool_radius: 0.1\n")
    code = main(["run", "--scenario", "maps/scenarios.yaml", "--id", "small-back", "--params", str(params),
                 "--json", str(tmp_path / "r.json")])
    assert code == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and "collision_pool_radius >= 0." in err.strip().splitlines()[-1]
    assert not (tmp_path / "r.json").exists() or json.loads((tmp_path / "r.json").read_text())


def test_sweeps_cache_worlds_by_pool_settings_too():
    from gpp_sim.experiments.batch import world_key

    m = str(maps_dir() / "small.yaml")
    assert world_key(m, {"collision_pool_radius": 0.5}, None) != world_key(m, {}, None)
    assert world_key(m, {"collision_pool": False}, None) != world_key(m, {}, None)
    assert world_key(m, {"desired_linear_vel": 0.1}, None) == world_key(m, {}, None)


def test_pool_settings_are_read_from_flat_and_nav2_parameter_files():
    from gpp_sim.nav.param_tree import config_from_mapping

    assert config_from_mapping({"collision_pool_radius": 0.5}).pool == PoolParams(collision_pool_radius=0.5)
    nav2 = {"gpp_sim": {"ros__parameters": {"collision_pool": False, "lidar_pool_size": 300}}}
    assert config_from_mapping(nav2).pool == PoolParams(collision_pool=False, lidar_pool_size=300)
    with pytest.raises(ConfigError, match="collision_pool.*true or false"):
        config_from_mapping({"collision_pool": 3})
    with pytest.raises(ConfigError, match="collision_pool_size must be an integer >= 1"):
        config_from_mapping({"collision_pool_size": 0})
