"""People who react (gpp_sim/world/pedestrians.py): the social-force and ORCA models on hand-made
cases, their parameters and bad input, and one short closed-loop run."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from gpp_sim.errors import ConfigError
from gpp_sim.map.grid import GridFrame
from gpp_sim.world.obstacles import Actor, ActorDriver, Obstacle
from gpp_sim.world.pedestrians import (SF_NEGLIGIBLE, OrcaParams, PeopleDriver, SocialForceParams, SolidField,
                                 interaction_force, make_driver)
from gpp_sim.experiments.scenarios import load_scenarios
from gpp_sim.sim import SimParams, SimWorld, run
from test_perception import _room

FAR = (1e3, 1e3)   # the robot, out of everyone's way
MODELS = ("social_force", "orca")


def _open_field(width=20.0, height=10.0, res=0.05) -> SolidField:
    frame = GridFrame(int(width / res), int(height / res), res, -width / 2, -height / 2)
    return SolidField.build(np.zeros(frame.shape, bool), frame)


def _walk(driver, seconds, period=0.05, robot=FAR, robot_v=(0.0, 0.0)):
    """Positions (steps x actors x 2) at the end of each period."""
    out, t = [], 0.0
    for _ in range(int(round(seconds / period))):
        driver.period(t, robot, robot_v)
        t += period
        out.append(driver.positions(t))
    return np.asarray(out)


@pytest.mark.parametrize("behavior", MODELS)
def test_two_people_head_on_pass_each_other_sideways(behavior):
    people = [Actor(0.25, 1.0, ((-4.0, 0.0), (4.0, 0.0)), mode="once", behavior=behavior),
              Actor(0.25, 1.0, ((4.0, 0.0), (-4.0, 0.0)), mode="once", behavior=behavior)]
    traj = _walk(PeopleDriver(people, 0.1, period=0.05, geometry=_open_field(), seed=3), 14.0)
    gap = np.hypot(*(traj[:, 0] - traj[:, 1]).T)
    assert gap.min() > 0.5                                   # never closer than the sum of the radii
    assert np.abs(traj[:, :, 1]).max() > 0.1                 # they left the line to pass
    assert traj[-1, 0, 0] > 3.5 and traj[-1, 1, 0] < -3.5    # and went on to the other end


def test_orca_circle_of_eight_swap_to_the_antipodes_without_overlap():
    """RVO2's Circle example, 8 agents: each walks to the point opposite on the circle."""
    n, r_circle, radius = 8, 6.0, 0.25
    people = []
    for k in range(n):
        a = 2 * math.pi * k / n
        p = (r_circle * math.cos(a), r_circle * math.sin(a))
        people.append(Actor(radius, 1.0, (p, (-p[0], -p[1])), mode="once", behavior="orca"))
    traj = _walk(PeopleDriver(people, 0.1, period=0.05, geometry=_open_field(16.0, 16.0), seed=1), 18.0)
    d = traj[:, :, None, :] - traj[:, None, :, :]
    dist = np.hypot(d[..., 0], d[..., 1]) + np.eye(n) * 1e9
    assert dist.min() >= 2 * radius - 1e-6
    goals = -np.array([a.waypoints[0] for a in people])
    assert np.hypot(*(traj[-1] - goals).T).max() < 0.25     # within goal_threshold (0.2 m) and a step


def test_social_force_relaxation_to_the_desired_speed_at_the_integration_step():
    """Free walking: v_{k+1} = v_k + h (v0 - v_k) / tau, i.e. v_k = v0 (1 - (1 - h/tau)^k)
    (semi-implicit Euler at h = 0.05 s), within 1 % of v0 (1 - exp(-t/tau)) sampled alike."""
    p = SocialForceParams(perturbation=0.0)
    v0, tau, h = 1.0, p.relaxation_time, p.time_step   # walls > obstacle_threshold away: no wall force
    d = PeopleDriver([Actor(0.25, v0, ((-5.0, 0.0), (9.0, 0.0)), mode="once", behavior="social_force", model=p)],
                     0.1, period=h, geometry=_open_field(), seed=0)
    speeds, t = [], 0.0
    for _ in range(40):
        d.period(t, FAR)
        speeds.append(d.velocities()[0][0])
        t += h
    k = np.arange(1, 41)
    discrete = v0 * (1 - (1 - h / tau) ** k)
    assert np.allclose(speeds, discrete, rtol=1e-9, atol=1e-12)
    continuous = v0 * (1 - np.exp(-k * h / tau))
    assert np.abs(discrete - continuous).max() < 0.05 * v0    # Euler's error at h / tau = 0.1
    assert abs(speeds[-1] - continuous[-1]) < 0.01 * v0


def test_the_period_is_cut_into_equal_sub_steps():
    d = PeopleDriver([Actor(0.25, 1.0, ((0.0, 0.0), (5.0, 0.0)), behavior="social_force")], 0.1, period=0.12,
                     geometry=_open_field(), seed=0)
    assert d.substeps == 3 and d.step == pytest.approx(0.04)


def _moussaid(pi, vi, pj, vj, A=5.1, lam=2.0, gamma=0.35, n=2.0, n_prime=3.0):
    """Moussaid et al. (2009), eqs. for f_ij, transcribed directly."""
    e = (pj - pi) / np.linalg.norm(pj - pi)
    D = lam * (vi - vj) + e
    t = D / np.linalg.norm(D)
    nrm = np.array([-t[1], t[0]])
    B = gamma * np.linalg.norm(D)
    theta = np.angle(complex(*e) / complex(*t))               # from t to e, in (-pi, pi]
    d = np.linalg.norm(pj - pi)
    return -A * np.exp(-d / B) * (np.exp(-(n_prime * B * theta) ** 2) * t
                                  + np.sign(theta) * np.exp(-(n * B * theta) ** 2) * nrm)


def test_interaction_force_matches_moussaid_2009_at_sampled_cases():
    rng = np.random.default_rng(7)
    strong = 0
    for _ in range(300):
        d, bearing = rng.uniform(0.3, 4.0), rng.uniform(-math.pi, math.pi)
        pi = rng.uniform(-1, 1, 2)
        pj = pi + d * np.array([math.cos(bearing), math.sin(bearing)])
        vi, vj = rng.uniform(-1.5, 1.5, 2), rng.uniform(-1.5, 1.5, 2)
        got = interaction_force(*pi, *vi, *pj, *vj, 5.1, 2.0, 0.35, 2.0, 3.0)
        # the kernel drops pairs whose force is below A x SF_NEGLIGIBLE (5.1e-9)
        assert np.allclose(got, _moussaid(pi, vi, pj, vj), rtol=1e-9, atol=5.1 * SF_NEGLIGIBLE)
        strong += np.hypot(*got) > 1e-3
    assert strong > 100                                       # most samples exert a real force
    # one slightly left of i's line, coming head-on: i is slowed and turned right
    fx, fy = interaction_force(0.0, 0.0, 1.0, 0.0, 2.0, 0.05, -1.0, 0.0, 5.1, 2.0, 0.35, 2.0, 3.0)
    assert fx < 0 and fy < 0


def _corridor_field():
    """A 6 x 2 m corridor (walls 0.05 m thick all round) with a box in it, on a 0.05 m grid."""
    res = 0.05
    frame = GridFrame(int(6 / res), int(2 / res), res, 0.0, 0.0)
    solid = np.zeros(frame.shape, bool)
    solid[0, :] = solid[-1, :] = solid[:, 0] = solid[:, -1] = True
    box = Obstacle("box", (3.0, 1.0), size=(0.4, 0.4))
    return frame, solid, box, SolidField.build(solid, frame, [box])


@pytest.mark.parametrize("behavior", MODELS)
def test_people_never_enter_walls_or_obstacles(behavior):
    frame, solid, box, field = _corridor_field()
    # a person aimed through the box, one aimed through the wall, and the robot coming at a third
    people = [Actor(0.25, 1.2, ((0.5, 1.0), (5.5, 1.0)), mode="pingpong", behavior=behavior),
              Actor(0.25, 1.2, ((2.0, 1.4), (2.0, 5.0)), mode="once", behavior=behavior),
              Actor(0.25, 1.2, ((4.5, 0.5), (4.5, 0.3)), mode="once", behavior=behavior),
              Actor(0.25, 1.2, ((3.6, 1.0), (2.4, 1.0)), mode="once", behavior=behavior)]
    traj = _walk(PeopleDriver(people, 0.2, period=0.05, geometry=field, seed=2), 8.0, robot=(4.5, 0.95),
                 robot_v=(0.0, -0.5))
    cx, cy = frame.cell_to_world(*np.nonzero(solid))
    for k in range(2):
        p = traj[:, k]
        wall = np.hypot(p[:, None, 0] - cx[None], p[:, None, 1] - cy[None]) - 0.5 * math.sqrt(2) * frame.resolution
        assert wall.min() >= 0.25 - 1e-9                     # clear of every wall cell (its circumscribed disc)
        to_box = np.hypot(np.maximum(np.abs(p[:, 0] - 3.0) - 0.2, 0.0), np.maximum(np.abs(p[:, 1] - 1.0) - 0.2, 0.0))
        assert to_box.min() >= 0.25 - 1e-9                   # the disc never overlaps the box
    assert traj[:, 0, 0].max() > 2.0 and traj[:, 1, 1].max() > 1.45   # they did walk at the box and the wall


@pytest.mark.parametrize("behavior", MODELS)
def test_same_seed_same_walk(behavior):
    people = [Actor(0.25, 0.8, ((-3.0, 0.0), (3.0, 0.0)), behavior=behavior),
              Actor(0.25, 0.8, ((3.0, 0.0), (-3.0, 0.0)), behavior=behavior)]
    a, b = (_walk(PeopleDriver(people, 0.1, period=0.05, geometry=_open_field(), seed=5), 3.0) for _ in range(2))
    c = _walk(PeopleDriver(people, 0.1, period=0.05, geometry=_open_field(), seed=6), 3.0)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)        # the seed is what perturbs them


def test_group_members_keep_together():
    """Two of one group walking to waypoints 3 m apart side by side stay nearer than two strangers."""
    def spread(group):
        people = [Actor(0.25, 1.0, ((-6.0, -1.5), (6.0, -1.5)), mode="once", behavior="social_force", group=group),
                  Actor(0.25, 1.0, ((-6.0, 1.5), (6.0, 1.5)), mode="once", behavior="social_force", group=group)]
        traj = _walk(PeopleDriver(people, 0.1, period=0.05, geometry=_open_field(), seed=0), 8.0)
        return np.hypot(*(traj[-40:, 0] - traj[-40:, 1]).T).mean()
    assert spread(1) < spread(None) - 0.5


def test_waypoint_actors_keep_the_actor_driver():
    a = Actor(0.25, 0.6, ((0.0, 0.0), (1.0, 0.0)))
    assert type(make_driver([a], 0.2, period=0.05)) is ActorDriver
    assert a.max_speed == 0.6
    assert Actor(0.25, 0.6, ((0.0, 0.0), (1.0, 0.0)), behavior="orca").max_speed == pytest.approx(0.78)


# ---------------------------------------------------------------- parameters and bad input
def test_params_from_mapping_names_key_value_and_range():
    assert SocialForceParams.from_mapping({"gamma": 0.4}, source="s").gamma == 0.4
    assert OrcaParams.from_mapping({"time_horizon": 2.0, "gamma": 0.4}, source="s").time_horizon == 2.0
    with pytest.raises(ConfigError, match=r"src: social_force: 'relaxation_time' must be in \(0, 10\], got -1"):
        SocialForceParams.from_mapping({"relaxation_time": -1}, source="src")
    with pytest.raises(ConfigError, match=r"'max_neighbors' must be an integer in \[0, 1000\], got 2.5"):
        OrcaParams.from_mapping({"max_neighbors": 2.5}, source="src")
    with pytest.raises(ConfigError, match="unknown pedestrian parameter 'tau'"):
        OrcaParams.from_mapping({"tau": 1}, source="src")


def _scenario_file(tmp_path, actor: str, extra: str = "") -> str:
    p = tmp_path / "s.yaml"
    p.write_text(f"""scenarios:
  - id: corridor-people
    map: {_map_file(tmp_path)}
    start: [0.5, 1.5, 0.0]
    goal: [3.5, 1.5, 0.0]
{extra}    actors:
      - {{radius: 0.25, speed: 0.6, waypoints: [[3.0, 1.0], [1.0, 1.0]]}}
      - {actor}
""")
    return str(p)


def _map_file(tmp_path) -> str:
    """A 4 x 3 m walled room as a map_server YAML + PGM."""
    data = np.full((60, 80), 254, np.uint8)
    data[0, :] = data[-1, :] = data[:, 0] = data[:, -1] = 0
    (tmp_path / "room.pgm").write_bytes(b"P5\n80 60\n255\n" + data.tobytes())
    (tmp_path / "room.yaml").write_text("image: room.pgm\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\nnegate: 0\n"
                                        "occupied_thresh: 0.65\nfree_thresh: 0.196\n")
    return str(tmp_path / "room.yaml")


@pytest.mark.parametrize("actor, field", [
    ("{radius: 0.25, speed: 0.6, waypoints: [[2, 2], [3, 2]], behavior: crowd}", "'behavior' must be one of"),
    ("{radius: 0.25, speed: 0.0, waypoints: [[2, 2], [3, 2]], behavior: orca}", "'speed' must be > 0 and <= 3"),
    ("{radius: 0.25, speed: 3.5, waypoints: [[2, 2], [3, 2]], behavior: orca}", "'speed' must be > 0 and <= 3"),
    ("{radius: 0.25, speed: 0.6, waypoints: [[2, 2], [3, 2]], behavior: social_force, group: a}",
     "'group' must be an integer"),
    ("{radius: 0.25, speed: 0.6, waypoints: [[0.1, 2], [3, 2]], behavior: social_force}",
     r"'waypoints'\[0\] \[0.1, 2.0\] puts the person \(radius 0.25 m\) inside a wall"),
    ("{radius: 0.25, speed: 0.6, waypoints: [[2, 2], [3, 2]], behavior: orca, time_horizon: -1}",
     r"'time_horizon' must be in \(0, 100\]"),
])
def test_bad_people_name_the_scenario_the_actor_and_the_field(tmp_path, actor, field):
    with pytest.raises(ConfigError, match=r"scenario 'corridor-people': actors\[1\].*" + field):
        load_scenarios(_scenario_file(tmp_path, actor))


def test_scenario_defaults_and_actor_overrides(tmp_path):
    f = _scenario_file(tmp_path, "{radius: 0.25, speed: 0.6, waypoints: [[2, 2], [3, 2]], behavior: orca, "
                                 "time_horizon: 3.0}", extra="    pedestrians: {time_horizon: 2.0, gamma: 0.3}\n")
    s = load_scenarios(f)[0]
    assert s.actors[0].behavior == "waypoints" and s.actors[0].model is None
    assert s.actors[1].model == OrcaParams(time_horizon=3.0)
    assert s.to_json()["actors"][1] == {"radius": 0.25, "speed": 0.6, "waypoints": [[2.0, 2.0], [3.0, 2.0]],
                                        "mode": "pingpong", "start_time": 0.0, "height": 1.7, "behavior": "orca",
                                        "time_horizon": 3.0}


def test_cli_exits_2_with_one_line_on_a_bad_person(tmp_path):
    f = _scenario_file(tmp_path, "{radius: 0.25, speed: 0.6, waypoints: [[2, 2], [3, 2]], behavior: crowd}")
    p = subprocess.run([sys.executable, "-m", "gpp_sim", "run", "--scenario", f], capture_output=True, text=True,
                       timeout=120)
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "actors[1]" in lines[0] and "'behavior'" in lines[0]


# ---------------------------------------------------------------- the closed loop
@pytest.mark.parametrize("behavior", MODELS)
def test_a_person_walking_at_the_robot_steps_aside_and_the_robot_arrives(behavior):
    """As test_perception's head-on actor collision, but the person reacts: no contact."""
    w = SimWorld(_room(4.0, 3.0))
    actor = Actor(radius=0.25, speed=0.6, waypoints=((3.6, 1.5), (0.4, 1.5)), mode="once", behavior=behavior)
    scene = w.with_scene(actors=[actor])
    r = run(scene, (0.8, 1.5, 0.0), (3.0, 1.5, 0.0), params=SimParams.from_mapping({"perception": False}))
    assert r.status == "arrived" and r.collisions == 0
    assert r.min_actor_distance_m > 0.0
    if behavior == "orca":   # the same seed: the same run, bit for bit
        again = run(scene, (0.8, 1.5, 0.0), (3.0, 1.5, 0.0), params=SimParams.from_mapping({"perception": False}))
        assert np.array_equal(again.trajectory, r.trajectory)


def test_a_walkers_repr_is_unchanged_so_scenario_set_keys_stay():
    """scenario_set_key hashes reprs: a waypoints actor prints the fields it always had."""
    a = Actor(0.25, 0.6, ((0.0, 0.0), (1.0, 0.0)))
    assert repr(a) == ("Actor(radius=0.25, speed=0.6, waypoints=((0.0, 0.0), (1.0, 0.0)), mode='pingpong', "
                       "start_time=0.0, height=1.7, yield_distance=0.0)")
    assert "behavior='orca'" in repr(Actor(0.25, 0.6, ((0.0, 0.0), (1.0, 0.0)), behavior="orca"))


def test_a_person_inside_an_obstacle_is_the_batch_rows_error():
    """Past load_scenarios' check (a Scenario built in code), the driver refuses and batch reports it."""
    from gpp_sim.experiments.batch import run_scenario
    from gpp_sim.resources import maps_dir
    from gpp_sim.experiments.scenarios import Scenario

    s0 = next(s for s in load_scenarios(maps_dir() / "scenarios.yaml") if s.id == "small-across-the-door")
    box = Obstacle("box", (s0.start[0] + 1.0, s0.start[1]), size=(0.6, 0.6))
    person = Actor(0.25, 0.6, ((box.pos[0], box.pos[1]), (box.pos[0], box.pos[1] + 1.0)), behavior="orca")
    s = Scenario("person-in-box", s0.map, s0.start, s0.goal, obstacles=(box,), actors=(person,))
    row = run_scenario(s)
    assert row["scenario_id"] == "person-in-box"
    assert "actors[0]" in row["error"] and "inside a wall or obstacle" in row["error"]


def test_perception_scenes_give_reacting_people_crossings_clear_of_boxes_and_walls():
    """eval_perception --behavior: the same boxes, speeds and start times as the walkers' scene,
    and each person's crossing line keeps its disc clear of every box (distance to the box's
    outline) and of every occupied map cell (distance to the cell's square), so nobody starts
    inside a box as a scripted walker may."""
    from gpp_sim.experiments.real_maps import PEOPLE_MARGIN_M, map_pairs, scene_on_route

    world = SimWorld(_room(8.0, 4.0, island=(2.0, 1.4, 6.0, 2.6)))
    occ = world.occ
    f = occ.frame
    rows, cols = np.nonzero(occ.occupied_mask())
    lo = np.column_stack([f.origin_x + cols * f.resolution, f.origin_y + rows * f.resolution])

    def gap_to_cells(p):
        d = np.maximum(np.maximum(lo - p, p - (lo + f.resolution)), 0.0)
        return float(np.hypot(d[:, 0], d[:, 1]).min())

    def gap_to_box(p, o):
        c, s = math.cos(o.yaw), math.sin(o.yaw)
        q = np.array([c * (p[0] - o.pos[0]) + s * (p[1] - o.pos[1]), -s * (p[0] - o.pos[0]) + c * (p[1] - o.pos[1])])
        return float(np.hypot(*np.maximum(np.abs(q) - 0.5 * np.array(o.size), 0.0)))

    walker_in_box = 0
    for k, (s, g) in enumerate(map_pairs(world, 4, seed=3)):
        walk = scene_on_route(world, s, g, boxes=3, actors=2, rng=np.random.default_rng(k), yield_distance=0.4)
        react = scene_on_route(world, s, g, boxes=3, actors=2, rng=np.random.default_rng(k), behavior="orca")
        assert react[0] == walk[0] and len(react[1]) == len(walk[1])
        for a, b in zip(react[1], walk[1]):
            assert (a.speed, a.start_time, a.behavior, a.yield_distance) == (b.speed, b.start_time, "orca", 0.0)
            p, q = np.array(a.waypoints)
            for t in np.linspace(0.0, 1.0, 41):
                x = p + t * (q - p)
                assert gap_to_cells(x) >= a.radius + PEOPLE_MARGIN_M - 1e-9
                assert min((gap_to_box(x, o) for o in react[0]), default=math.inf) >= a.radius
            walker_in_box += min((gap_to_box(w, o) for w in b.waypoints for o in walk[0]), default=math.inf) < b.radius
    assert walker_in_box      # the case this guards against: a walker's scene has one standing in a box


def test_social_forces_sum_the_pair_formula_exactly_with_each_symmetric_pair_evaluated_once():
    """The people's mutual forces are evaluated once per pair when both share their interaction
    parameters (f_ji = -f_ij exactly) and twice otherwise; either way each person's total is, bit
    for bit, the desired force plus Moussaid's force from every other person and every source
    (the robot) summed in order, as ``interaction_force`` gives them one by one."""
    from gpp_sim.world.pedestrians import SF_A, SF_DESIRED, SF_TAU, _sf_forces, _sf_row, interaction_force

    rng = np.random.default_rng(5)
    n = 9
    pos = rng.uniform(0.0, 4.0, (n, 2))
    vel = rng.normal(0.0, 0.6, (n, 2))
    goal = rng.normal(0.0, 1.0, (n, 2))
    goal /= np.hypot(goal[:, 0], goal[:, 1])[:, None]
    v0 = rng.uniform(0.5, 1.2, n)
    rows = [_sf_row(SocialForceParams(social_factor=3.0 if k % 3 == 0 else 5.1, gamma=0.5 if k == 4 else 0.35))
            for k in range(n)]
    P = np.array(rows)
    src_pos, src_vel = np.array([[2.0, 2.0]]), np.array([[0.2, -0.1]])
    wall = np.zeros((n, 3))
    wall[:, 0] = 10.0                               # far from any wall: no obstacle term
    got = _sf_forces(pos, vel, goal, v0, np.ones(n, np.bool_), -np.ones(n, np.int64), P, src_pos, src_vel, wall)
    for i in range(n):
        p = P[i]
        fx = (v0[i] * goal[i, 0] - vel[i, 0]) / p[SF_TAU] * p[SF_DESIRED]
        fy = (v0[i] * goal[i, 1] - vel[i, 1]) / p[SF_TAU] * p[SF_DESIRED]
        others = [(pos[j], vel[j]) for j in range(n) if j != i] + [(src_pos[0], src_vel[0])]
        for (xj, yj), (vxj, vyj) in others:
            gx, gy = interaction_force(pos[i, 0], pos[i, 1], vel[i, 0], vel[i, 1], xj, yj, vxj, vyj,
                                       *p[SF_A:SF_A + 5])
            fx += gx
            fy += gy
        assert (got[i, 0], got[i, 1]) == (fx, fy)
