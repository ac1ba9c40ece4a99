"""Collision monitor against Nav2's rules (nav2_collision_monitor: polygon.cpp, circle.cpp,
collision_monitor_node.cpp, kinematics.cpp) on hand-made scans."""

import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from matplotlib.path import Path as MplPath

from gpp_sim.nav.collision_monitor import (CollisionMonitor, CollisionMonitorParams, ZoneParams, points_in_polygon,
                                       radius_footprint, unmodelled)
from gpp_sim.errors import ConfigError

ROOT = Path(__file__).resolve().parents[1]
MAIN_FILE = ROOT / ".." / "shared" / "anchors" / "nav2" / "nav2_bringup" / "params" / "nav2_params.yaml"
EXAMPLE_FILE = ROOT / ".." / "shared" / "anchors" / "nav2" / "nav2_collision_monitor" / "params" / "collision_monitor_params.yaml"
STOP_BOX = ((0.3, 0.3), (0.3, -0.3), (0.0, -0.3), (0.0, 0.3))
SQUARE = np.array([[0.2, 0.2], [0.2, -0.2], [-0.2, -0.2], [-0.2, 0.2]])


def monitor(*zones, footprint=SQUARE, **kw):
    return CollisionMonitor(CollisionMonitorParams(polygons=tuple(zones), **kw), footprint)


def scan(mon, pts, t=0.0, pose=(0.0, 0.0, 0.0)):
    mon.add_scan(t, np.asarray(pts, dtype=float), pose)


def test_point_in_polygon_matches_an_independent_test():
    rng = np.random.default_rng(3)
    poly = np.array([[0.0, 0.0], [1.0, 0.2], [0.7, 1.0], [0.3, 0.4], [-0.2, 0.9]])
    p = rng.uniform(-0.5, 1.5, size=(4000, 2))
    ours = points_in_polygon(p[:, 0], p[:, 1], poly)
    ref = MplPath(poly).contains_points(p)
    assert (ours == ref).mean() == 1.0


def _approach_reference(px, py, poly, radius, v, w, dt, horizon, min_points):
    """The approach simulation step by step with points_in_polygon or the circle (Nav2's loop in numpy)."""
    inside = (lambda qx, qy: qx * qx + qy * qy < radius * radius) if len(poly) == 0 else \
        (lambda qx, qy: points_in_polygon(qx, qy, poly))
    if inside(px, py).sum() >= min_points:
        return 0.0
    x = y = th = t = 0.0
    vx, vy = v, 0.0
    while t <= horizon:
        dth = w * dt
        x, y, th = x + vx * dt, y + vy * dt, th + dth
        vx, vy = vx * math.cos(dth) - vy * math.sin(dth), vx * math.sin(dth) + vy * math.cos(dth)
        dx, dy = px - x, py - y
        c, s = math.cos(th), math.sin(th)
        if inside(dx * c + dy * s, -dx * s + dy * c).sum() >= min_points:
            return t
        t += dt
    return -1.0


def test_approach_kernel_gives_the_step_by_step_times_exactly():
    from gpp_sim.nav.collision_monitor import _approach_time

    rng = np.random.default_rng(11)
    for poly in (radius_footprint(0.22), np.zeros((0, 2))):     # main's footprint polygon; a circle
        seen = set()
        for _ in range(300):
            pts = rng.uniform(-1.5, 1.5, size=(int(rng.integers(1, 200)), 2))
            v, w = float(rng.uniform(-0.3, 0.3)), float(rng.uniform(-1.5, 1.5))
            args = (pts[:, 0].copy(), pts[:, 1].copy(), poly, 0.25, v, w, 0.1, 1.2, int(rng.integers(1, 8)))
            t = _approach_time(*args)
            assert t == _approach_reference(*args)
            seen.add(t > 0.0 if t >= 0.0 else None)
        assert seen == {True, False, None}      # collisions later, at once, and none within the horizon


def test_stop_needs_min_points_inside():
    z = ZoneParams(name="PolygonStop", action_type="stop", points=STOP_BOX, min_points=4)
    m = monitor(z)
    scan(m, [[0.1, 0.0], [0.2, 0.1], [0.25, -0.2], [0.5, 0.0]])   # 3 inside
    assert m.process(0.0, (0, 0, 0), 0.2, 0.1).action == "none"
    scan(m, [[0.1, 0.0], [0.2, 0.1], [0.25, -0.2], [0.05, 0.05]])  # 4 inside
    a = m.process(0.0, (0, 0, 0), 0.2, 0.1)
    assert (a.action, a.v, a.w) == ("stop", 0.0, 0.0) and a.zone == "PolygonStop"


def test_slowdown_and_limit_ratios():
    pts = [[0.1, 0.0]] * 4
    slow = ZoneParams(name="S", action_type="slowdown", points=STOP_BOX, slowdown_ratio=0.3)
    m = monitor(slow)
    scan(m, pts)
    a = m.process(0.0, (0, 0, 0), 0.2, -1.0)
    assert a.action == "slowdown" and a.v == pytest.approx(0.06) and a.w == pytest.approx(-0.3)
    lim = ZoneParams(name="L", action_type="limit", points=STOP_BOX, linear_limit=0.4, angular_limit=0.5)
    m = monitor(lim)
    scan(m, pts)
    a = m.process(0.0, (0, 0, 0), 0.5, 1.0)           # ratios 0.8 and 0.5: the smaller keeps curvature
    assert a.action == "limit" and (a.v, a.w) == pytest.approx((0.25, 0.5))
    a = m.process(0.0, (0, 0, 0), 0.1, 0.2)           # already within both limits: ratio 1, not slower
    assert a.action == "none" and (a.v, a.w) == (0.1, 0.2)


def test_the_slowest_zone_wins_and_stop_ends_the_search():
    pts = [[0.1, 0.0]] * 4
    a_slow = ZoneParams(name="A", action_type="slowdown", points=STOP_BOX, slowdown_ratio=0.8)
    b_slow = ZoneParams(name="B", action_type="slowdown", points=STOP_BOX, slowdown_ratio=0.3)
    m = monitor(a_slow, b_slow)
    scan(m, pts)
    a = m.process(0.0, (0, 0, 0), 0.2, 0.0)
    assert a.zone == "B" and a.v == pytest.approx(0.06)
    m = monitor(b_slow, a_slow)                        # order does not matter for the slowest
    scan(m, pts)
    assert m.process(0.0, (0, 0, 0), 0.2, 0.0).zone == "B"
    stop = ZoneParams(name="Stop", action_type="stop", points=STOP_BOX)
    m = monitor(stop, b_slow)
    scan(m, pts)
    assert m.process(0.0, (0, 0, 0), 0.2, 0.0).zone == "Stop"


def test_approach_keeps_the_time_to_collision():
    # a wall of points at x = 1.03; the square's front edge is at 0.2, so the robot may move
    # 0.83 m: at 0.5 m/s the first inside step is the one whose pose is 0.85 m (loop time 1.6 s)
    wall = np.column_stack([np.full(9, 1.03), np.linspace(-0.15, 0.15, 9)])
    z = ZoneParams(name="Approach", action_type="approach", min_points=6, time_before_collision=2.0,
                   simulation_time_step=0.1)
    m = monitor(z)
    scan(m, wall)
    a = m.process(0.0, (0, 0, 0), 0.5, 0.0)
    t_coll = sum([0.1] * 16)  # the loop's own accumulated time
    assert a.action == "approach" and a.v == pytest.approx(0.5 * t_coll / 2.0, rel=1e-12)
    # beyond the horizon: nothing to do
    z2 = ZoneParams(name="Approach", action_type="approach", min_points=6, time_before_collision=1.0)
    m = monitor(z2)
    scan(m, wall)
    assert m.process(0.0, (0, 0, 0), 0.5, 0.0).action == "none"
    # points inside the footprint already: stop
    m = monitor(z)
    scan(m, np.column_stack([np.full(9, 0.1), np.linspace(-0.15, 0.15, 9)]))
    a = m.process(0.0, (0, 0, 0), 0.5, 0.3)
    assert a.action == "approach" and (a.v, a.w) == (0.0, 0.0)


def test_approach_while_turning_sweeps_the_corners():
    # points just outside the square's corner circle: a turn in place sweeps them in
    r = 0.2 * math.sqrt(2.0)
    pts = np.array([[(r - 0.01) * math.cos(a), (r - 0.01) * math.sin(a)] for a in np.linspace(0.5, 0.52, 8)])
    z = ZoneParams(name="Approach", action_type="approach", min_points=6, time_before_collision=2.0)
    m = monitor(z)
    scan(m, pts)
    a = m.process(0.0, (0, 0, 0), 0.0, 1.0)
    assert a.action == "approach" and 0.0 <= a.w < 1.0 and a.v == 0.0
    # the brute-force oracle: rotate the points by -w * (k + 1) dt and count those in the square
    for k in range(21):
        th = 1.0 * 0.1 * (k + 1)
        c, s = math.cos(th), math.sin(th)
        q = np.column_stack([pts[:, 0] * c + pts[:, 1] * s, -pts[:, 0] * s + pts[:, 1] * c])
        if (np.abs(q) < 0.2).all(axis=1).sum() >= 6:
            break
    assert a.w == pytest.approx(sum([0.1] * k) / 2.0, abs=1e-9)


def test_invalid_source_stops_and_zero_timeout_never_does():
    z = ZoneParams(name="S", action_type="slowdown", points=STOP_BOX)
    m = monitor(z, source_timeout=1.0)
    assert m.process(0.0, (0, 0, 0), 0.2, 0.0).zone == "invalid source"   # no scan yet
    scan(m, [[2.0, 2.0]], t=0.0)
    assert m.process(1.0, (0, 0, 0), 0.2, 0.0).action == "none"
    a = m.process(1.01, (0, 0, 0), 0.2, 0.0)
    assert (a.action, a.zone, a.v) == ("stop", "invalid source", 0.0)
    m = monitor(z, source_timeout=0.0)
    scan(m, [[2.0, 2.0]], t=0.0)
    assert m.process(100.0, (0, 0, 0), 0.2, 0.0).action == "none"


def test_base_shift_correction_moves_old_points_with_the_robot():
    z = ZoneParams(name="Stop", action_type="stop", points=STOP_BOX, min_points=1)
    m = monitor(z)
    scan(m, [[0.5, 0.0]], pose=(0.0, 0.0, 0.0))
    assert m.process(0.1, (0.3, 0.0, 0.0), 0.2, 0.0).action == "stop"      # 0.2 m ahead now
    m = monitor(z, base_shift_correction=False)
    scan(m, [[0.5, 0.0]], pose=(0.0, 0.0, 0.0))
    assert m.process(0.1, (0.3, 0.0, 0.0), 0.2, 0.0).action == "none"      # 0.5 m ahead when seen
    # a rotated robot: the point at world (0, 0.2) from pose (0, 0, pi/2) is 0.2 m ahead
    m = monitor(z)
    scan(m, [[0.0, 0.2]], pose=(0.0, 0.0, math.pi / 2))
    assert m.process(0.0, (0.0, 0.0, math.pi / 2), 0.1, 0.0).action == "stop"


def test_trigger_and_release_debounce():
    z = ZoneParams(name="Stop", action_type="stop", points=STOP_BOX, min_points=1,
                   trigger_consecutive_points=2, release_consecutive_points=3)
    m = monitor(z)
    inside, outside = [[0.1, 0.0]], [[1.0, 0.0]]
    seq = [inside, inside, outside, outside, outside, inside]
    want = ["none", "stop", "stop", "stop", "none", "none"]
    got = []
    for pts in seq:
        scan(m, pts)
        got.append(m.process(0.0, (0, 0, 0), 0.2, 0.0).action)
    assert got == want


def test_circle_zone_is_strictly_inside_the_radius():
    z = ZoneParams(name="C", type="circle", radius=0.5, action_type="stop", min_points=1)
    m = monitor(z)
    scan(m, [[0.5, 0.0]])
    assert m.process(0.0, (0, 0, 0), 0.1, 0.0).action == "none"
    scan(m, [[0.499, 0.0]])
    assert m.process(0.0, (0, 0, 0), 0.1, 0.0).action == "stop"


def test_radius_footprint_is_costmaps_16_gon():
    fp = radius_footprint(0.22)
    assert fp.shape == (16, 2)
    assert fp[0] == pytest.approx([0.22, 0.0]) and fp[4] == pytest.approx([0.0, 0.22], abs=1e-12)
    assert np.hypot(fp[:, 0], fp[:, 1]) == pytest.approx(np.full(16, 0.22))


def test_bad_zone_values_name_the_path():
    with pytest.raises(ConfigError, match=r"collision_monitor.ros__parameters.Z.slowdown_ratio.*1.5"):
        CollisionMonitorParams.from_mapping({"polygons": ["Z"], "Z": {"action_type": "slowdown",
                                             "points": str([list(p) for p in STOP_BOX]), "slowdown_ratio": 1.5}})
    with pytest.raises(ConfigError, match=r"Z.action_type"):
        CollisionMonitorParams.from_mapping({"polygons": ["Z"], "Z": {"action_type": "brake",
                                             "points": str([list(p) for p in STOP_BOX])}})
    with pytest.raises(ConfigError, match=r"Z: points must be at least 4"):
        CollisionMonitorParams.from_mapping({"polygons": ["Z"], "Z": {"action_type": "stop",
                                                                      "points": "[[0, 0], [1, 0], [1, 1]]"}})
    with pytest.raises(ConfigError, match=r"min_points"):
        CollisionMonitorParams.from_mapping({"polygons": ["Z"], "Z": {"action_type": "stop", "min_points": 0,
                                             "points": str([list(p) for p in STOP_BOX])}})


def _node(path: Path) -> dict:
    if not path.exists():
        pytest.skip(f"{path} is absent (Nav2's sources live in ../shared/anchors/nav2 beside the repository)")
    return yaml.safe_load(path.read_text())["collision_monitor"]["ros__parameters"]


def test_mains_bringup_block_reads_as_one_footprint_approach_zone():
    p = CollisionMonitorParams.from_mapping(_node(MAIN_FILE))
    (z,) = p.polygons
    assert (z.action_type, z.points, z.min_points, z.time_before_collision, z.simulation_time_step) == (
        "approach", None, 6, 1.2, 0.1)
    assert p.source_timeout == 1.0 and p.base_shift_correction and p.observation_sources == ("scan",)


def test_the_example_file_reads_listed_zones_and_reports_the_rest():
    values = _node(EXAMPLE_FILE)
    p = CollisionMonitorParams.from_mapping(values)
    assert [z.name.rsplit(".", 1)[1] for z in p.polygons] == ["PolygonStop"]   # only what polygons lists
    values = dict(values, polygons=["PolygonStop", "PolygonSlow", "PolygonLimit", "FootprintApproach",
                                    "VelocityPolygonStop"],
                  observation_sources=["scan", "pointcloud"])
    p = CollisionMonitorParams.from_mapping(values)
    assert [z.action_type for z in p.polygons] == ["stop", "slowdown", "limit", "approach"]
    assert p.polygons[1].slowdown_ratio == 0.3 and p.polygons[2].angular_limit == 0.5
    paths = [path for path, _ in unmodelled(values)]
    assert paths == ["collision_monitor.ros__parameters.VelocityPolygonStop",
                     "collision_monitor.ros__parameters.pointcloud"]


# --------------------------------------------------------------------------- in the closed loop

def _box_ahead_run(monkeypatch, monitor):
    from dataclasses import replace

    from mujoco_checks import ConstantController

    from gpp_sim.nav.navigator import NavigatorParams
    from gpp_sim.world.obstacles import Obstacle
    from gpp_sim.resources import maps_dir
    from gpp_sim.sim import SimParams, SimWorld, run

    world = SimWorld.from_map(maps_dir() / "small.yaml")
    box = Obstacle.from_entry({"shape": "box", "pos": [2.2, 1.0], "size": [0.3, 0.6]}, "test")
    world = world.with_scene([box])
    monkeypatch.setattr("gpp_sim.episode.make_controller", lambda name, params: ConstantController(0.22, 0.0))
    params = replace(SimParams(replan_distance=100.0, navigator=NavigatorParams(perception=False),
                               movement_time_allowance=3.0), collision_monitor=monitor)
    return run(world, (1.0, 1.0, 0.0), (3.0, 1.0, 0.0), params=params)


def test_a_stop_zone_holds_the_robot_short_of_an_unmapped_box(monkeypatch):
    """A blind constant command drives into a box the map does not hold; Nav2's stop zone (0.3 m
    ahead of the base) on the scan keeps it off, so the run ends stuck, not in a collision."""
    blind = _box_ahead_run(monkeypatch, None)
    assert blind.status == "collision" and blind.collided_with == "obstacle"
    zone = ZoneParams(name="collision_monitor.ros__parameters.PolygonStop", action_type="stop",
                      points=((0.3, 0.3), (0.3, -0.3), (0.0, -0.3), (0.0, 0.3)), min_points=4)
    r = _box_ahead_run(monkeypatch, CollisionMonitorParams(polygons=(zone,), source_timeout=1.0))
    assert r.status == "stuck" and r.collisions == 0
    x = r.trajectory[-1, 1]
    assert 2.05 - 0.3 - 0.05 < x < 2.05 - 0.041      # stopped with the box face inside the zone, nose clear
    assert any(kind == "collision_monitor" and "stop (PolygonStop)" in text for _, kind, text in r.events)


def test_mains_approach_zone_keeps_time_to_the_box(monkeypatch):
    """main's bringup zone (the footprint's approach at 1.2 s): the robot slows as it closes in and
    never touches the box."""
    values = _node(MAIN_FILE)
    r = _box_ahead_run(monkeypatch, CollisionMonitorParams.from_mapping(values))
    assert r.status == "stuck" and r.collisions == 0 and r.min_clearance_m > 0.0
    # the start pose's scan reaches the monitor before the first command: no invalid-source stop
    assert not any("invalid source" in text for _, _, text in r.events)


def test_the_reader_runs_the_monitor_only_when_the_file_enables_it(tmp_path):
    from gpp_sim.nav.nav2_params import load_config

    _node(MAIN_FILE)
    c = load_config(MAIN_FILE)
    (z,) = c.sim.collision_monitor.polygons
    assert z.action_type == "approach" and z.time_before_collision == 1.2
    base = "collision_monitor.ros__parameters"
    assert c.config[f"{base}.FootprintApproach.time_before_collision"] == 1.2
    warned = {w["path"]: w["message"] for w in c.parameter_warnings}
    assert "height filter" in warned[f"{base}.scan.min_height"]
    assert load_config(None).sim.collision_monitor is None
    f = tmp_path / "off.yaml"
    f.write_text("collision_monitor:\n  ros__parameters:\n    enabled: false\n    polygons: []\n")
    assert load_config(f).sim.collision_monitor is None
    f.write_text("collision_monitor:\n  ros__parameters:\n    polygons: [Z]\n    Z: {action_type: slowdown, "
                 "points: '[[0.3, 0.3], [0.3, -0.3], [0.0, -0.3], [0.0, 0.3]]', slowdown_ratio: 2.0}\n")
    with pytest.raises(ConfigError, match=r"Z.slowdown_ratio.*2.0"):
        load_config(f)
