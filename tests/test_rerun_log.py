"""RerunLogger: what a run writes to a .rrd, read back with rerun.chunk.RrdReader and `rerun rrd verify`."""

from __future__ import annotations

import math
import os
import signal
import socket
import subprocess
import sys
import time
import warnings
from collections import defaultdict
from datetime import timedelta
from pathlib import Path

import numpy as np
import pytest

from gpp_sim.observers import rerun_log as rl
from gpp_sim.map.costmap import Costmap
from gpp_sim.errors import ConfigError
from gpp_sim.map.maps import OccupancyMap
from gpp_sim.observers.rerun_log import RerunLogger, RerunParams

ROOT = Path(__file__).resolve().parents[1]
RERUN_CLI = Path(sys.executable).parent / "rerun"
FOOTPRINT = [[-0.105, -0.105], [-0.105, 0.105], [0.041, 0.105], [0.041, -0.105]]
ANGLES = np.linspace(0.0, 2.0 * math.pi, 360, endpoint=False)


@pytest.fixture(scope="module")
def small():
    occ = OccupancyMap.load(ROOT / "maps" / "small.yaml")
    return occ, Costmap.from_occupancy(occ)


def pose_at(t: float) -> tuple[float, float, float]:
    """A 2 m circle at 0.2 m/s around (4, 3)."""
    a = 0.1 * t
    return 4.0 + 2.0 * math.cos(a), 3.0 + 2.0 * math.sin(a), a + math.pi / 2


def ranges_at(i: int) -> np.ndarray:
    r = 0.5 + (np.arange(360) % 30) * 0.1 + 0.001 * i
    r[::7] = np.inf
    r[::11] = np.nan
    return r


def synthetic_run(path: Path, occ, cm, *, seconds: float = 30.0, params: RerunParams = RerunParams()):
    """Calls in the closed loop's pattern: state and scan every 50 ms, a replan at 10 s, events."""
    with RerunLogger(rrd_path=path, params=params, recording_name="test run") as lg:
        lg.log_static(occ, cm, FOOTPRINT)
        lg.log_event(0.0, "start")
        plan0 = np.column_stack([np.linspace(1, 7, 50), np.full(50, 1.0), np.zeros(50)])
        lg.log_plan(0.0, plan0, replan_index=0)
        n = int(round(seconds * 20))
        for i in range(n):
            t = i * 0.05
            if i == 200:
                lg.log_event(t, "replan 1", level="warning")
                lg.log_plan(t, plan0[::-1], replan_index=1)
            p = pose_at(t)
            lg.log_state(t, pose=p, cmd=(0.2, 0.1), meas=(0.19 + 1e-4 * i, 0.09), cross_track_error=0.001 * i,
                         clearance=math.inf if i == 5 else 0.5, carrot=None if i % 3 == 0 else (p[0] + 0.3, p[1]))
            lg.log_scan(t, pose=p, angles=ANGLES, ranges=ranges_at(i))
        lg.log_event(n * 0.05, "goal reached", level="INFO")


def read_rows(path: Path) -> dict[str, list[dict]]:
    """Entity path -> rows (dicts of column name -> python value): static rows first, then by sim_time."""
    from rerun.chunk import RrdReader

    out: dict[str, list[dict]] = defaultdict(list)
    for chunk in RrdReader(path).store().stream().to_chunks():
        out[str(chunk.entity_path)].extend(chunk.to_record_batch().to_pylist())
    zero = timedelta(0)
    for rows in out.values():
        rows.sort(key=lambda r: (r.get("sim_time") is not None, r.get("sim_time") or zero))
    return out


def secs(td) -> float:
    return td.total_seconds()


def timed(rows: list[dict]) -> list[dict]:
    """The rows on the sim_time timeline (drops static ones such as styles)."""
    return [r for r in rows if r.get("sim_time") is not None]


@pytest.fixture(scope="module")
def run30(tmp_path_factory, small):
    occ, cm = small
    path = tmp_path_factory.mktemp("rrd") / "run.rrd"
    synthetic_run(path, occ, cm, params=RerunParams(trajectory_chunk_points=16))
    return path, read_rows(path)


def test_entities_counts_and_time_range(run30):
    _, rows = run30
    for entity in (rl.MAP, rl.COSTMAP, rl.PLAN, f"{rl.PLANS}/0", f"{rl.PLANS}/1", rl.ROBOT, rl.FOOTPRINT,
                   rl.SCAN, rl.CARROT, rl.LINEAR_VELOCITY, rl.ANGULAR_VELOCITY, rl.CROSS_TRACK_ERROR,
                   rl.CLEARANCE, rl.EVENTS, f"{rl.TRAJECTORY}/0"):
        assert f"/{entity}" in rows, entity
    # 30 s of calls every 50 ms, thinned to 10 Hz state rows and 5 Hz scans
    robot = rows[f"/{rl.ROBOT}"]
    assert len(robot) == 300
    t = [secs(r["sim_time"]) for r in robot]
    assert t[0] == 0.0 and t[-1] == pytest.approx(29.9)
    assert np.allclose(np.diff(t), 0.1)
    scans = timed(rows[f"/{rl.SCAN}"])
    assert len(scans) == 150
    assert [secs(r["sim_time"]) for r in scans[:3]] == pytest.approx([0.0, 0.2, 0.4])
    for entity in (rl.LINEAR_VELOCITY, rl.CLEARANCE, rl.CARROT):
        assert len(timed(rows[f"/{entity}"])) == 300, entity
    events = rows[f"/{rl.EVENTS}"]
    assert [r["TextLog:text"][0] for r in events] == ["start", "replan 1", "goal reached"]
    assert [r["TextLog:level"][0] for r in events] == ["INFO", "WARN", "INFO"]
    assert secs(events[-1]["sim_time"]) == pytest.approx(30.0)
    plans = rows[f"/{rl.PLAN}"]
    assert [secs(r["sim_time"]) for r in plans] == [0.0, 10.0]
    assert len(rows[f"/{rl.PLANS}/1"]) == 1
    # only the sim_time timeline (log_time is off)
    assert all(set(k for k in r if k.endswith("_time")) <= {"sim_time"} for r in robot)


def test_state_values(run30):
    _, rows = run30
    robot = rows[f"/{rl.ROBOT}"]
    for r in robot[::37]:
        t = secs(r["sim_time"])
        x, y, yaw = pose_at(t)
        assert r["Transform3D:translation"][0] == pytest.approx([x, y, 0.0], abs=1e-5)
        q = r["Transform3D:quaternion"][0]
        assert q == pytest.approx([0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)], abs=1e-6)
    lin = rows[f"/{rl.LINEAR_VELOCITY}"]
    lin = timed(lin)
    i = 40  # row 40 is t = 4.0 s, call index 80
    assert secs(lin[i]["sim_time"]) == pytest.approx(4.0)
    assert lin[i]["Scalars:scalars"] == pytest.approx([0.2, 0.19 + 1e-4 * 80])
    cte = [r for r in rows[f"/{rl.CROSS_TRACK_ERROR}"] if r.get("sim_time") is not None]
    assert cte[10]["Scalars:scalars"] == pytest.approx([0.001 * 20])
    # the carrot is empty on the rows whose call had carrot=None (call index divisible by 3)
    carrot = [r for r in rows[f"/{rl.CARROT}"] if r.get("sim_time") is not None]
    for k, r in enumerate(carrot[:12]):
        pts = r["Points3D:positions"]
        call = 2 * k
        assert len(pts) == (0 if call % 3 == 0 else 1)


def test_scan_points_in_world_frame(run30):
    _, rows = run30
    scans = timed(rows[f"/{rl.SCAN}"])
    k = 17                       # the 17th kept scan: t = 3.4 s, call index 68
    t = secs(scans[k]["sim_time"])
    i = int(round(t / 0.05))
    x, y, yaw = pose_at(t)
    r = ranges_at(i)
    ok = np.isfinite(r)
    ox, oy, oz = RerunParams().lidar_offset
    lx, ly = ox + r[ok] * np.cos(ANGLES[ok]), oy + r[ok] * np.sin(ANGLES[ok])
    expect = np.column_stack([x + math.cos(yaw) * lx - math.sin(yaw) * ly,
                              y + math.sin(yaw) * lx + math.cos(yaw) * ly, np.full(ok.sum(), oz)])
    got = np.asarray(scans[k]["Points3D:positions"])
    assert got.shape == expect.shape and ok.sum() < 360
    assert np.allclose(got, expect, atol=1e-5)


def test_grid_layers_placed_in_world_frame(run30, small):
    occ, cm = small
    _, rows = run30
    (m,) = rows[f"/{rl.MAP}"]
    fmt = m["GridMap:format"][0]
    assert (fmt["width"], fmt["height"]) == (occ.width, occ.height)
    data = np.frombuffer(bytes(m["GridMap:data"][0]), dtype=np.uint8).reshape(occ.height, occ.width)
    # the viewer draws row 0 at the top: the logged image is the map flipped, -1 (unknown) as 255
    assert np.array_equal(data[::-1].view(np.int8), occ.data)
    assert m["GridMap:cell_size"][0] == pytest.approx(occ.resolution)
    assert m["GridMap:translation"][0] == pytest.approx([occ.frame.origin_x, occ.frame.origin_y, 0.0])
    (c,) = rows[f"/{rl.COSTMAP}"]
    cost = np.frombuffer(bytes(c["GridMap:data"][0]), dtype=np.uint8).reshape(cm.frame.height, cm.frame.width)
    assert np.array_equal(cost[::-1], cm.cost)
    (fp,) = rows[f"/{rl.FOOTPRINT}"]
    ring = np.asarray(fp["LineStrips3D:strips"][0])
    assert np.allclose(ring[:-1, :2], FOOTPRINT) and np.allclose(ring[-1], ring[0])


def test_trajectory_chunks_join_up_and_are_thinned(run30):
    _, rows = run30
    chunks = sorted((int(p.rsplit("/", 1)[1]), v) for p, v in rows.items() if p.startswith(f"/{rl.TRAJECTORY}/"))
    assert len(chunks) > 3
    strips = [np.asarray(v[-1]["LineStrips3D:strips"][0])[:, :2] for _, v in chunks]
    assert all(len(s) <= 16 for s in strips)
    # within a chunk the rows grow with time, each a prefix of the next (the trail follows the cursor)
    rows0 = chunks[1][1]
    assert len(rows0) >= 2
    t = [secs(r["sim_time"]) for r in rows0]
    assert all(a < b for a, b in zip(t, t[1:]))
    pre = [np.asarray(r["LineStrips3D:strips"][0]) for r in rows0]
    for a, b in zip(pre, pre[1:]):
        assert len(a) < len(b) and np.array_equal(a, b[:len(a)])
    # a row's newest point is the robot's position at the row's time
    x, y, _ = pose_at(t[0])
    assert np.hypot(pre[0][-1, 0] - x, pre[0][-1, 1] - y) < 1e-5
    for a, b in zip(strips, strips[1:]):
        assert np.allclose(a[-1], b[0])           # each chunk starts where the previous ended
    path = np.vstack([strips[0]] + [s[1:] for s in strips[1:]])
    step = np.hypot(*np.diff(path, axis=0).T)
    assert step.min() >= RerunParams().trajectory_min_step_m - 1e-6
    # the points lie on the logged circle and cover the run (0.2 m/s x 29.95 s)
    assert np.allclose(np.hypot(path[:, 0] - 4.0, path[:, 1] - 3.0), 2.0, atol=1e-4)
    assert step.sum() == pytest.approx(0.2 * 29.95, abs=0.03)


def test_rrd_verify_and_blueprint(run30):
    from rerun.chunk import RrdReader

    path, _ = run30
    assert RrdReader(path).blueprints(), "the blueprint store is in the file"
    if not RERUN_CLI.exists():
        pytest.skip(f"rerun CLI not found at {RERUN_CLI}")
    res = subprocess.run([str(RERUN_CLI), "rrd", "verify", str(path)], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stdout + res.stderr


def test_thinning_rates(tmp_path, small):
    occ, cm = small
    path = tmp_path / "fast.rrd"
    synthetic_run(path, occ, cm, seconds=3.0,
                  params=RerunParams(state_rate_hz=math.inf, scan_rate_hz=2.0, flush_period_s=0.0, scan_stride=3))
    rows = read_rows(path)
    assert len(rows[f"/{rl.ROBOT}"]) == 60
    scans = timed(rows[f"/{rl.SCAN}"])
    assert [secs(r["sim_time"]) for r in scans] == pytest.approx([0.0, 0.5, 1.0, 1.5, 2.0, 2.5])
    r = ranges_at(0)[::3]
    assert len(scans[0]["Points3D:positions"]) == int(np.isfinite(r).sum())


def test_bad_outputs_raise_config_error(tmp_path):
    with pytest.raises(ConfigError, match="does not exist"):
        RerunLogger(rrd_path=tmp_path / "missing" / "run.rrd")
    folder = tmp_path / "dir.rrd"
    folder.mkdir()
    with pytest.raises(ConfigError, match="directory"):
        RerunLogger(rrd_path=folder)
    with pytest.raises(ConfigError, match=r"\.rrd"):
        RerunLogger(rrd_path=tmp_path / "run.txt")
    with pytest.raises(ConfigError, match="needs an output"):
        RerunLogger()
    with pytest.raises(ConfigError, match="viewer address"):
        RerunLogger(connect="ftp://host/x")
    if os.geteuid() != 0:
        locked = tmp_path / "locked"
        locked.mkdir(mode=0o500)
        with pytest.raises(ConfigError, match="cannot write"):
            RerunLogger(rrd_path=locked / "run.rrd")
    for bad in (dict(state_rate_hz=0), dict(scan_stride=0), dict(flush_period_s=-1), dict(costmap_opacity=2.0),
                dict(lidar_offset=(0.0, 0.0))):
        with pytest.raises(ConfigError):
            RerunParams(**bad)
    assert rl.grpc_url("9876") == "rerun+http://127.0.0.1:9876/proxy"
    assert rl.grpc_url("host:1") == "rerun+http://host:1/proxy"


def test_no_viewer_at_the_address_is_a_config_error(tmp_path):
    port = _free_port()                        # nothing listens there
    with pytest.raises(ConfigError, match="no rerun viewer is listening"):
        RerunLogger(connect=str(port), rrd_path=tmp_path / "x.rrd")


def test_log_event_rejects_unknown_level(tmp_path):
    with RerunLogger(rrd_path=tmp_path / "e.rrd") as lg:
        with pytest.raises(ConfigError, match="log level"):
            lg.log_event(0.0, "x", level="LOUD")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_listening(port: int, server: subprocess.Popen) -> None:
    deadline = time.monotonic() + 30
    while True:
        try:
            socket.create_connection(("127.0.0.1", port), timeout=0.5).close()
            return
        except OSError:
            if time.monotonic() > deadline or server.poll() is not None:
                pytest.skip("could not start a rerun gRPC server")
            time.sleep(0.1)


@pytest.mark.filterwarnings("ignore:RRD file has no footer")
def test_connect_streams_to_a_running_viewer(tmp_path, small):
    """`rerun --save FILE` is a gRPC server that writes what it receives: a stand-in viewer."""
    if not RERUN_CLI.exists():
        pytest.skip(f"rerun CLI not found at {RERUN_CLI}")
    occ, cm = small
    port = _free_port()
    out = tmp_path / "received.rrd"
    server = subprocess.Popen([str(RERUN_CLI), "--port", str(port), "--save", str(out)],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        _wait_listening(port, server)
        with RerunLogger(connect=str(port), params=RerunParams(flush_period_s=0.0)) as lg:
            lg.log_static(occ, cm, FOOTPRINT)
            for i in range(20):
                lg.log_state(i * 0.05, pose=pose_at(i * 0.05), cmd=(0.2, 0.0), meas=(0.2, 0.0),
                             cross_track_error=0.0, clearance=0.5, carrot=None)
            lg.log_event(1.0, "arrived")
        from rerun.chunk import RrdReader

        deadline = time.monotonic() + 20
        n = 0
        while time.monotonic() < deadline:
            time.sleep(0.3)
            try:
                store = RrdReader(out).stream().collect()
            except Exception:  # file not there yet / mid-write
                continue
            n = store.summary().count(rl.EVENTS)
            if n and f"/{rl.ROBOT} rows=10" in store.summary():
                break
        assert f"/{rl.ROBOT} rows=10" in store.summary()
        assert f"/{rl.MAP}" in store.summary()
        # a viewer that goes away during the run: close() warns, the .rrd beside it is still complete
        server2 = subprocess.Popen([str(RERUN_CLI), "--port", str(port2 := _free_port()), "--save",
                                    str(tmp_path / "gone.rrd")], stdout=subprocess.DEVNULL,
                                   stderr=subprocess.DEVNULL, start_new_session=True)
        try:
            _wait_listening(port2, server2)
            lg = RerunLogger(connect=str(port2), rrd_path=tmp_path / "kept.rrd")
            lg.log_static(occ, cm, FOOTPRINT)
        finally:
            os.killpg(server2.pid, signal.SIGKILL)
            server2.wait()
        for i in range(20):
            lg.log_state(i * 0.05, pose=pose_at(i * 0.05), cmd=(0.2, 0.0), meas=(0.2, 0.0),
                         cross_track_error=0.0, clearance=0.5, carrot=None)
        with warnings.catch_warnings(record=True):
            warnings.simplefilter("always")
            lg.close()
        rows = read_rows(tmp_path / "kept.rrd")
        assert len(rows[f"/{rl.ROBOT}"]) == 10
    finally:
        os.killpg(server.pid, signal.SIGINT)
        try:
            server.wait(timeout=10)
        except subprocess.TimeoutExpired:
            os.killpg(server.pid, signal.SIGKILL)
            server.wait()


def test_marks_follow_the_global_cost_map_as_it_changes(tmp_path):
    """``world/marks`` at each 1 Hz row holds the obstacle layer's marks off static walls then: found again
    only when the global cost map published a new snapshot, and the same points while it did not."""
    from dataclasses import replace
    from types import SimpleNamespace

    from gpp_sim.map.costmap import CostmapParams
    from gpp_sim.map.grid import GridFrame
    from gpp_sim.nav.layers import GlobalCostmap, LayeredCostmapParams, ObstacleLayerParams
    from gpp_sim.world.lidar import LidarScan

    far = ObstacleLayerParams(obstacle_max_range=100.0, raytrace_max_range=100.0, footprint_clearing_enabled=False)
    static = np.zeros((20, 20), np.uint8)
    static[0, :] = 254                                   # a wall row: hits on it are not marks
    g = GlobalCostmap(static, GridFrame(20, 20, 1.0), CostmapParams(robot_radius=0.0, inflation_radius=0.0),
                      replace(LayeredCostmapParams(), obstacle_layer=far))
    local = SimpleNamespace(cost=np.zeros((5, 5), np.uint8), frame=GridFrame(5, 5, 1.0))

    def hit(x, y, origin=(10.5, 10.5)):
        d = np.array([x - origin[0], y - origin[1]])
        return LidarScan(0.0, np.array([math.atan2(d[1], d[0])]), np.array([math.hypot(*d)]),
                         np.array([*origin, 0.18]), np.eye(3))

    path = tmp_path / "m.rrd"
    with RerunLogger(rrd_path=path) as lg:
        lg.log_costmaps(0.0, g, local)
        assert g.update([hit(5.5, 7.5), hit(10.5, 0.5)])   # one mark, one hit on the wall
        lg.log_costmaps(1.0, g, local)
        lg.log_costmaps(2.0, g, local)                     # nothing changed
        assert g.update([hit(14.5, 3.5)])
        lg.log_costmaps(3.0, g, local)
    marks = {secs(r["sim_time"]): sorted(tuple(np.round(p[:2], 3)) for p in (r["Points3D:positions"] or []))
             for r in timed(read_rows(path)[f"/{rl.MARKS}"])}
    assert marks == {0.0: [], 1.0: [(5.5, 7.5)], 2.0: [(5.5, 7.5)], 3.0: [(5.5, 7.5), (14.5, 3.5)]}
