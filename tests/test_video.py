"""VideoRecorder: frames at the video rate, plan and trail drawn, the robot seen moving, physics untouched."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # before mujoco is imported (MuJoCo reads it at import)

import math
import subprocess
import sys
from pathlib import Path

import imageio.v3 as iio
import mujoco
import numpy as np
import pytest

from gpp_sim.errors import ConfigError
from gpp_sim.map.maps import OccupancyMap
from gpp_sim.world.robot import RobotHandles
from gpp_sim.observers.video import (VideoParams, VideoRecorder, ensure_gl_backend, simplify_polyline, thin_polyline,
                           thin_trail)
from gpp_sim.world.scene import OVERVIEW_CAMERA, build_plane_model, build_world_model

ROOT = Path(__file__).resolve().parents[1]
START = (1.0, 1.0, 0.0)
SMALL = dict(width=320, height=240)


@pytest.fixture(scope="module")
def model():
    occ = OccupancyMap.load(ROOT / "maps" / "small.yaml")
    return build_world_model(occ, start=START)


def fresh(model):
    data = mujoco.MjData(model)
    RobotHandles.from_model(model).set_pose(model, data, *START)
    return data


def drive(model, data, seconds, *, video=None, every=1, plan=None):
    """Wheels forward at 5 rad/s (~0.165 m/s); due/capture every ``every`` physics steps."""
    h = RobotHandles.from_model(model)
    trail = [h.pose(data)[:2]]
    steps = int(round(seconds / model.opt.timestep))
    trace = []
    for k in range(steps):
        h.set_wheel_speeds(data, 5.0, 5.0 + 0.5 * math.sin(0.01 * k))
        if video is not None and k % every == 0 and video.due(data.time):
            trail.append(h.pose(data)[:2])
            video.capture(data, plan_xy=plan, trail_xy=np.asarray(trail))
        mujoco.mj_step(model, data)
        trace.append(np.concatenate([data.qpos, data.qvel, data.act, data.sensordata, [data.time]]))
    return np.asarray(trace)


def project(model, data, cam_name, xyz, width, height):
    """Pixel (col, row) of a world point in a camera's image (pinhole, MuJoCo camera looks along -z)."""
    cid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, cam_name)
    pos, rot = data.cam_xpos[cid], data.cam_xmat[cid].reshape(3, 3)
    pc = rot.T @ (np.asarray(xyz, dtype=float) - pos)
    f = 0.5 * height / math.tan(math.radians(model.cam_fovy[cid]) / 2)
    return int(round(0.5 * width + f * pc[0] / -pc[2])), int(round(0.5 * height - f * pc[1] / -pc[2]))


def patch(img, col, row, r=6):
    return img[max(row - r, 0):row + r + 1, max(col - r, 0):col + r + 1].astype(np.float64)


def test_frames_count_and_robot_moves_in_both_views(model, tmp_path):
    path = tmp_path / "run.mp4"
    video = VideoRecorder(model, path, params=VideoParams(camera="both", **SMALL))
    data = fresh(model)
    h = RobotHandles.from_model(model)
    p0 = h.pose(data)
    mujoco.mj_forward(model, data)
    cams0 = data.cam_xpos.copy()
    drive(model, data, 2.0, video=video)
    p1 = h.pose(data)
    assert video.close(final_data=data) == 60
    frames = np.stack(list(iio.imiter(path)))
    assert frames.shape == (60, 240, 640, 3)          # simulated 2 s x 30 fps; "both" = two views side by side
    assert math.hypot(p1[0] - p0[0], p1[1] - p0[1]) > 0.25
    w = SMALL["width"]
    track, over = frames[:, :, :w], frames[:, :, w:]
    # overview (fixed camera): the robot's pixels leave its start and appear at its end position
    z = 0.1
    c0 = project(model, data, OVERVIEW_CAMERA, (p0[0], p0[1], z), w, 240)
    c1 = project(model, data, OVERVIEW_CAMERA, (p1[0], p1[1], z), w, 240)
    assert abs(c1[0] - c0[0]) >= 8                     # moved at least 8 pixels in the overview
    far = project(model, data, OVERVIEW_CAMERA, (6.0, 4.5, 0.0), w, 240)
    d_start = np.abs(patch(over[0], *c0) - patch(over[-1], *c0)).mean()
    d_end = np.abs(patch(over[0], *c1) - patch(over[-1], *c1)).mean()
    d_far = np.abs(patch(over[0], *far) - patch(over[-1], *far)).mean()
    assert d_start > 15 and d_end > 15, (d_start, d_end)
    assert d_far < 3, d_far
    # tracking camera follows the robot: the view moves with it, so the frames change throughout
    diffs = [np.abs(track[i].astype(int) - track[i - 10].astype(int)).mean() for i in range(10, 60, 10)]
    assert min(diffs) > 1.0, diffs
    assert not np.allclose(cams0[1:], data.cam_xpos[1:])


def test_rendering_never_changes_physics(model, tmp_path):
    plain = drive(model, fresh(model), 1.0)
    video = VideoRecorder(model, tmp_path / "v.mp4", params=VideoParams(camera="both", width=160, height=120))
    plan = np.column_stack([np.linspace(1, 3, 500), np.full(500, 1.2)])
    recorded = drive(model, fresh(model), 1.0, video=video, plan=plan)
    assert video.close() == 30
    assert plain.shape == recorded.shape
    assert np.array_equal(plain, recorded)          # bit for bit: qpos, qvel, act, sensors, time


def test_slow_caller_gets_repeated_frames_and_final_frames(model, tmp_path):
    """Control-rate calls (20 Hz, slower than 30 fps) still give fps x simulated time frames."""
    path = tmp_path / "slow.mp4"
    video = VideoRecorder(model, path, params=VideoParams(camera="tracking", **SMALL))
    data = fresh(model)
    every = round(0.05 / model.opt.timestep)
    assert abs(every * model.opt.timestep - 0.05) < 1e-12
    drive(model, data, 2.0, video=video, every=every)
    assert video.frames == 59                        # last call at t = 1.95 s covers frames up to 1.9333 s
    assert video.close(final_data=data) == 60        # the run's end state fills frame 59 (1.9667 s)
    assert sum(1 for _ in iio.imiter(path)) == 60


def test_chase_view_draws_plan_and_trail_as_scene_geoms(model, tmp_path):
    video = VideoRecorder(model, tmp_path / "p.mp4", params=VideoParams(camera="tracking", **SMALL))
    data = fresh(model)
    mujoco.mj_forward(model, data)
    plan = np.column_stack([np.linspace(0.5, 3.5, 2000), np.full(2000, 1.0)])
    trail = np.column_stack([np.linspace(0.5, 1.0, 50), np.full(50, 0.9)])
    bare = video.render(data).copy()
    n_bare = video._scene.ngeom
    drawn = video.render(data, plan_xy=plan).copy()
    n_plan = video._scene.ngeom
    video.render(data, plan_xy=plan, trail_xy=trail)
    assert n_plan - n_bare == 1                                          # a straight plan simplifies to one segment
    assert video._scene.ngeom - n_plan == 49                             # trail: 49 segments, not thinned
    assert video.chase_renders == 3 and not np.array_equal(bare, drawn)
    video.close()


def pixel(proj_or_args, xyz):
    """Pixel (col, row) that holds the projection of ``xyz``: pixel i covers [i, i + 1)."""
    model, data, w, h = proj_or_args
    cid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, OVERVIEW_CAMERA)
    pos, rot = data.cam_xpos[cid], data.cam_xmat[cid].reshape(3, 3)
    pc = rot.T @ (np.asarray(xyz, dtype=float) - pos)
    f = 0.5 * h / math.tan(math.radians(model.cam_fovy[cid]) / 2)
    return int(math.floor(0.5 * w + f * pc[0] / -pc[2])), int(math.floor(0.5 * h - f * pc[1] / -pc[2]))


def test_overview_overlays_at_the_projected_pixels_in_the_written_video(model, tmp_path):
    """Issue 25: the overview is a static image plus numpy overlays; read back from the MP4, the plan's
    colour lies at the pixels the camera's pinhole puts a plan point on, the robot marker on the robot."""
    w, h = SMALL["width"], SMALL["height"]
    params = VideoParams(camera="overview", line_width=7.0, crf=8, robot_marker_px=6.0, **SMALL)
    path = tmp_path / "o.mp4"
    video = VideoRecorder(model, path, params=params)
    data = fresh(model)
    RobotHandles.from_model(model).set_pose(model, data, 3.0, 3.5, 0.0)
    mujoco.mj_forward(model, data)
    plan = np.array([[0.8, 2.0], [3.6, 2.0]])
    trail = np.array([[0.8, 0.8], [3.6, 0.8]])
    frame = video.render(data, plan_xy=plan, trail_xy=trail).copy()
    video._write(frame, 3)
    video._next = 3
    video.close()
    back = np.stack(list(iio.imiter(path)))
    assert back.shape == (3, h, w, 3)
    args = (model, data, w, h)
    c, r = pixel(args, (2.0, 2.0, 0.0))
    assert tuple(frame[r, c]) == tuple(int(round(255 * v)) for v in params.plan_rgba[:3])   # exact before encoding
    plan_rgb = np.array(params.plan_rgba[:3]) * 255
    trail_rgb = np.array(params.trail_rgba[:3]) * 255
    robot_rgb = np.array(params.robot_rgba[:3]) * 255
    assert np.abs(back[1, r, c] - plan_rgb).max() < 40
    c2, r2 = pixel(args, (2.0, 2.6, 0.0))                    # 0.6 m off the line: the floor, not the plan
    assert np.abs(back[1, r2, c2] - plan_rgb).max() > 80
    ct, rt = pixel(args, (2.0, 0.8, 0.0))
    assert np.abs(back[1, rt, ct] - trail_rgb).max() < 40
    cr, rr = pixel(args, (3.0, 3.5, 0.0))
    rr += 3                                                  # beside the heading tick drawn from the centre
    assert np.abs(back[1, rr, cr] - robot_rgb).max() < 40
    cf, rf = pixel(args, (1.5, 3.5, 0.0))                    # where the robot is not
    assert np.abs(back[1, rf, cf] - robot_rgb).max() > 80


def test_overview_background_matches_a_full_render_away_from_the_robot(model, tmp_path):
    """The static scene rendered once equals MuJoCo's full render of the overview but for the robot."""
    w, h = SMALL["width"], SMALL["height"]
    video = VideoRecorder(model, tmp_path / "b.mp4", params=VideoParams(camera="overview", **SMALL))
    data = fresh(model)
    mujoco.mj_forward(model, data)
    video.render(data)
    background = video._background
    samples = model.vis.quality.offsamples
    model.vis.quality.offsamples = video.params.multisamples      # as the video renders (no MSAA)
    try:
        with mujoco.Renderer(model, height=h, width=w) as r:
            r.update_scene(data, camera=OVERVIEW_CAMERA)
            full = r.render()
    finally:
        model.vis.quality.offsamples = samples
    x, y = data.xpos[RobotHandles.from_model(model).base_body, :2]
    c, rr = pixel((model, data, w, h), (x, y, 0.0))
    away = np.ones((h, w), dtype=bool)
    away[max(rr - 12, 0):rr + 13, max(c - 12, 0):c + 13] = False
    diff = np.abs(background.astype(int) - full.astype(int)).max(axis=2)
    assert diff[away].max() <= 2 and diff[away].mean() < 0.05
    assert diff[~away].max() > 40                            # the robot is in the full render, not in the background
    video.close()


def test_chase_view_renders_every_kth_frame_and_the_overview_every_frame(model, tmp_path):
    video = VideoRecorder(model, tmp_path / "e.mp4",
                          params=VideoParams(camera="both", chase_every=3, chase_scale=2, **SMALL))
    data = fresh(model)
    h = RobotHandles.from_model(model)
    w = SMALL["width"]
    frames = []
    for k in range(4):
        h.set_pose(model, data, 1.0 + 0.3 * k, 1.0, 0.0)
        mujoco.mj_forward(model, data)
        data.time = k / 30
        frames.append(video.render(data).copy())
        video._next += 1
    chase = [f[:, :w] for f in frames]
    assert video.chase_renders == 2
    assert np.array_equal(chase[0], chase[1]) and np.array_equal(chase[0], chase[2])
    assert not np.array_equal(chase[2], chase[3])
    assert np.array_equal(chase[3][0::2, 0::2], chase[3][1::2, 1::2])   # rendered at half size, pixels repeated
    over = [f[:, w:] for f in frames]
    assert all(not np.array_equal(over[k], over[k + 1]) for k in range(3))  # the robot marker moves each frame
    video.close()


def test_people_drawn_in_their_colour_and_named_in_the_legend(tmp_path):
    """A person was a cyan dot with no legend entry; now the overview marks each in the people's colour."""
    from gpp_sim.world.obstacles import Actor
    from gpp_sim.world.scene import PERSON_RGBA

    occ = OccupancyMap.load(ROOT / "maps" / "small.yaml")
    m = build_world_model(occ, start=START, actors=[Actor(radius=0.25, speed=0.5, waypoints=((2.5, 3.0), (3.5, 3.0)))])
    params = VideoParams(camera="overview", overlay=True, **SMALL)
    video = VideoRecorder(m, tmp_path / "a.mp4", params=params)
    data = fresh(m)
    mujoco.mj_forward(m, data)
    frame = video.render(data).copy()
    purple = tuple(int(round(255 * v)) for v in PERSON_RGBA[:3])
    assert params.person_rgba == PERSON_RGBA
    c, r = pixel((m, data, SMALL["width"], SMALL["height"]), (2.5, 3.0, 0.0))
    assert tuple(frame[r, c]) == purple
    labels = [e[0] for e in video._hud.legend()]
    assert labels == ["plan", "trail", "robot", "person", "obstacle"]
    box = frame[:video._hud.line_h * 8, :SMALL["width"]]
    assert (box == purple).all(axis=2).sum() > 20           # the legend's person swatch
    video.close()


def test_an_encoder_failure_surfaces_at_close_not_during_the_run(model, tmp_path):
    path = tmp_path / "bad.mp4"
    video = VideoRecorder(model, path, params=VideoParams(camera="tracking", codec="no_such_codec", width=64, height=48))
    data = fresh(model)
    drive(model, data, 0.5, video=video)                     # the loop is never stopped by the encoder
    assert video.frames == 15
    with pytest.raises(ConfigError, match=r"bad.mp4: the video encoder failed \(.*no_such_codec.*\)$"):
        video.close()
    assert video.close() == 15                               # idempotent after the failure


def test_thin_polyline():
    xy = np.column_stack([np.arange(1001.0), np.zeros(1001)])
    out = thin_polyline(xy, 100)
    assert len(out) == 101 and out[0, 0] == 0 and out[-1, 0] == 1000
    assert np.all(np.diff(out[:, 0]) > 0)
    assert len(thin_polyline(xy[:50], 100)) == 50
    xy[3] = np.nan
    assert len(thin_polyline(xy[:10], 100)) == 9
    assert len(thin_polyline(None, 100)) == 0 and len(thin_polyline(xy, 0)) == 0


def _dist_to_polyline(p, line):
    a, b = line[:-1], line[1:]
    d = b - a
    u = np.clip(((p - a) * d).sum(axis=1) / np.maximum((d * d).sum(axis=1), 1e-300), 0, 1)
    return np.hypot(*(a + u[:, None] * d - p).T).min()


def test_simplify_polyline_stays_within_tolerance():
    s = np.linspace(0, 6 * math.pi, 3000)
    xy = np.column_stack([s, np.sin(s)])
    out = simplify_polyline(xy, 0.01)
    assert 20 < len(out) < 300
    assert np.array_equal(out[0], xy[0]) and np.array_equal(out[-1], xy[-1])
    assert max(_dist_to_polyline(p, out) for p in xy[::7]) <= 0.01 + 1e-12
    straight = np.column_stack([np.linspace(0, 5, 100), np.linspace(1, 2, 100)])
    assert len(simplify_polyline(straight, 1e-6)) == 2
    assert len(simplify_polyline(xy, 0.0)) == len(xy)


def test_trail_simplified_incrementally_matches_its_input(model, tmp_path):
    video = VideoRecorder(model, tmp_path / "t.mp4", params=VideoParams(camera="overview", **SMALL))
    s = np.linspace(0, 4 * math.pi, 1500)
    xy = np.column_stack([1 + 0.2 * s, 3 + np.sin(s)])
    for n in range(2, 1500, 37):                       # the trail grows frame by frame
        pts = video._trail_points(xy[:n])[:, :2]
        assert np.array_equal(pts[0], xy[0]) and np.array_equal(pts[-1], xy[n - 1])
        assert len(pts) <= video.params.max_trail_segments + 1
    assert max(_dist_to_polyline(p, pts) for p in xy[:n:5]) <= video.params.simplify_tolerance_m + 1e-9
    other = xy[::-1]                                   # a different trail resets the cache
    assert np.array_equal(video._trail_points(other[:10])[:, :2], other[:10])
    video.close()


def test_thin_trail_keeps_the_newest_points():
    xy = np.column_stack([np.arange(5000.0), np.zeros(5000)])
    out = thin_trail(xy, 200)
    assert len(out) == 201 and out[0, 0] == 0
    assert np.array_equal(out[-101:], xy[-101:])                  # last 100 segments at full resolution
    assert np.all(np.diff(out[:, 0]) > 0)
    assert np.array_equal(thin_trail(xy[:150], 200), xy[:150])


def test_resolution_over_offscreen_buffer_is_raised(tmp_path):
    occ = OccupancyMap.load(ROOT / "maps" / "small.yaml")
    m = build_world_model(occ, start=START)
    assert (m.vis.global_.offwidth, m.vis.global_.offheight) == (640, 480)
    video = VideoRecorder(m, tmp_path / "big.mp4", params=VideoParams(camera="overview", width=800, height=608))
    assert video.buffer_raised and (m.vis.global_.offwidth, m.vis.global_.offheight) == (800, 608)
    data = fresh(m)
    mujoco.mj_forward(m, data)
    img = video.render(data)
    assert img.shape == (608, 800, 3)
    assert img[:, 650:].std() > 5 and img[500:].std() > 5      # content beyond the old 640 x 480 buffer
    video.close()


def test_bad_input_raises_config_error(model, tmp_path):
    with pytest.raises(ConfigError, match="unknown video camera"):
        VideoParams(camera="top")
    with pytest.raises(ConfigError, match="even"):
        VideoParams(width=641)
    with pytest.raises(ConfigError, match="fps"):
        VideoParams(fps=0)
    with pytest.raises(ConfigError, match="does not exist"):
        VideoRecorder(model, tmp_path / "missing" / "v.mp4")
    with pytest.raises(ConfigError, match="must end in"):
        VideoRecorder(model, tmp_path / "v.gif")
    folder = tmp_path / "d.mp4"
    folder.mkdir()
    with pytest.raises(ConfigError, match="directory"):
        VideoRecorder(model, folder)
    plane = build_plane_model(start=START)            # has the robot's tracking camera, no overview
    with pytest.raises(ConfigError, match="'overview' is not in the model"):
        VideoRecorder(plane, tmp_path / "v.mp4", params=VideoParams(camera="overview"))
    with pytest.raises(ConfigError, match="not in the model"):
        VideoRecorder(plane, tmp_path / "v.mp4", params=VideoParams(camera="both"))
    video = VideoRecorder(plane, tmp_path / "t.mp4", params=VideoParams(camera="tracking", width=64, height=48))
    assert video.close() == 0 and not (tmp_path / "t.mp4").exists()


def test_ensure_gl_backend_keeps_a_set_value_and_renders_from_a_fresh_process(monkeypatch):
    monkeypatch.setenv("MUJOCO_GL", "osmesa")
    assert ensure_gl_backend() == "osmesa"
    monkeypatch.delenv("MUJOCO_GL")
    assert ensure_gl_backend() == ""             # mujoco is already imported here: too late to choose
    assert "MUJOCO_GL" not in os.environ
    code = ("import os\n"
            "from gpp_sim.observers.video import ensure_gl_backend\n"
            "name = ensure_gl_backend()\n"
            "assert os.environ['MUJOCO_GL'] == name\n"
            "import mujoco\n"
            "from gpp_sim.world.scene import build_plane_model\n"
            "m = build_plane_model()\n"
            "r = mujoco.Renderer(m, 48, 64)\n"
            "d = mujoco.MjData(m); mujoco.mj_forward(m, d); r.update_scene(d, 'tracking')\n"
            "print(name, r.render().std() > 0)\n")
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    res = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert res.stdout.split() in (["egl", "True"], ["osmesa", "True"])


def test_overlay_writes_the_run_state_and_counts_replans(model, tmp_path):
    """Issue 15: the default video had no legend or text; the overlay shows time, speed, distance, replans."""
    video = VideoRecorder(model, tmp_path / "o.mp4", params=VideoParams(camera="both", overlay=True, **SMALL))
    plain = VideoRecorder(model, tmp_path / "p.mp4", params=VideoParams(camera="both", **SMALL))
    goal = (3.0, 1.0)
    video.set_goal(goal, 0.25)
    data = fresh(model)
    mujoco.mj_forward(model, data)
    plan_a = np.array([[1.0, 1.0], [3.0, 1.0]])
    plan_b = np.array([[1.0, 1.0], [2.0, 1.5], [3.0, 1.0]])
    lines = video._hud.lines(data)
    x, y = data.xpos[RobotHandles.from_model(model).base_body, :2]
    assert lines[0] == f"t {0.0:6.1f} s" and f"to goal {math.hypot(goal[0] - x, goal[1] - y):5.2f} m" in lines
    assert lines[-1] == "replans 0"
    with_text = video.render(data, plan_xy=plan_a).copy()
    without = plain.render(data, plan_xy=plan_a).copy()
    box = with_text[:40, :100].astype(int)
    assert (np.abs(box - 20) <= 2).all(axis=2).mean() > 0.5          # dark box behind the text
    assert (box > 200).all(axis=2).any()                             # white text in it
    assert np.array_equal(with_text[100:220, 160:310], without[100:220, 160:310])   # the scene itself untouched
    video.render(data, plan_xy=plan_b)
    video.render(data, plan_xy=plan_b)
    assert video._hud.lines(data)[-1] == "replans 1"
    video.close()
    plain.close()


def test_yuv420_conversion_matches_ffmpegs_own():
    """The encoder thread converts frames itself; ffmpeg's swscale (rgb24 -> yuv420p) is the oracle."""
    import imageio_ffmpeg

    from gpp_sim.observers.video import _rgb_to_yuv420

    rng = np.random.default_rng(3)
    h, w = 48, 64
    rgb = rng.integers(0, 256, (h, w, 3), dtype=np.uint8)
    rgb[:16, :16] = (26, 115, 255)                              # flat patches: the plan's blue, white, black
    rgb[16:32, :16] = 255
    rgb[32:, :16] = 0
    ours = np.empty(w * h * 3 // 2, dtype=np.uint8)
    prev = np.empty_like(rgb)
    _rgb_to_yuv420(rgb, ours, prev, True)
    assert np.array_equal(prev, rgb)
    # the next frame differs in rows 20-21 only: those are converted again, the rest kept
    nxt = rgb.copy()
    nxt[21, 40] = (255, 0, 0)
    again = ours.copy()
    _rgb_to_yuv420(nxt, again, prev, False)
    full = np.empty_like(ours)
    _rgb_to_yuv420(nxt, full, np.empty_like(rgb), True)
    assert np.array_equal(again, full) and not np.array_equal(again, ours) and np.array_equal(prev, nxt)
    # a width that is no multiple of 8 (compared byte by byte) and changes in several tiles, one a partial last tile
    w7 = 70
    a = rng.integers(0, 256, (h, w7, 3), dtype=np.uint8)
    b = a.copy()
    b[5, 3] += 1
    b[30, 69] += 1
    b[47, 40:45] = 0
    inc, prev7 = np.empty(w7 * h * 3 // 2, dtype=np.uint8), np.empty_like(a)
    _rgb_to_yuv420(a, inc, prev7, True)
    before = inc.copy()
    _rgb_to_yuv420(b, inc, prev7, False)
    ref = np.empty_like(inc)
    _rgb_to_yuv420(b, ref, np.empty_like(a), True)
    assert np.array_equal(inc, ref) and not np.array_equal(inc, before) and np.array_equal(prev7, b)
    res = subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-v", "error", "-f", "rawvideo", "-pix_fmt", "rgb24",
                          "-s", f"{w}x{h}", "-i", "-", "-f", "rawvideo", "-pix_fmt", "yuv420p", "-"],
                         input=rgb.tobytes(), capture_output=True, check=True)
    theirs = np.frombuffer(res.stdout, dtype=np.uint8)
    assert theirs.shape == ours.shape
    diff = np.abs(ours.astype(int) - theirs.astype(int))
    assert diff[:h * w].max() <= 1                               # luma
    flat = np.zeros((h, w), dtype=bool)
    flat[:, :16] = True
    assert diff[:h * w][flat.ravel()].max() == 0                 # flat colours exactly as ffmpeg has them
    flat_c = np.zeros((h // 2, w // 2), dtype=bool)
    flat_c[1:7, 1:7] = flat_c[9:15, 1:7] = flat_c[17:23, 1:7] = True   # chroma samples inside the patches
    u, v = diff[h * w:h * w + flat_c.size], diff[h * w + flat_c.size:]
    assert u[flat_c.ravel()].max() <= 1 and v[flat_c.ravel()].max() <= 1
    # on noise the two chroma filters differ (ffmpeg's is not a 2 x 2 mean), but not on average
    assert abs(float(ours[h * w:].astype(int).mean() - theirs[h * w:].astype(int).mean())) < 1.0


def test_video_params_from_mapping_name_the_key_value_and_range():
    p = VideoParams.from_mapping({"chase_every": 3, "chase_scale": 2, "width": 480, "height": 360, "other": 1},
                                 source="run video")
    assert (p.chase_every, p.chase_scale, p.width) == (3, 2, 480)
    with pytest.raises(ConfigError, match=r"run video: chase_every: video chase_every must be an integer in 1\.\.240, got 0"):
        VideoParams.from_mapping({"chase_every": 0}, source="run video")
    with pytest.raises(ConfigError, match=r"chase_scale 3 must divide width 640 and height 480"):
        VideoParams(chase_scale=3)
    with pytest.raises(ConfigError, match=r"encoder_threads must be an integer in 0\.\.64, got -1"):
        VideoParams(encoder_threads=-1)
    with pytest.raises(ConfigError, match=r"person_rgba must be four numbers in \[0, 1\]"):
        VideoParams(person_rgba=(1.0, 0.0, 0.0))


def test_chase_view_culls_unseen_walls_and_draws_the_same_pixels(tmp_path):
    """The chase view leaves out the walls outside its view frustum: the image is the full scene's, pixel for pixel."""
    from gpp_sim.sim import SimWorld

    world = SimWorld.from_map(ROOT / "maps" / "hospital.yaml")
    m = world.scene_model
    params = VideoParams(camera="tracking", **SMALL)
    culled = VideoRecorder(m, tmp_path / "c.mp4", params=params)
    full = VideoRecorder(m, tmp_path / "f.mp4", params=params)
    full._cull.enabled = False
    data = mujoco.MjData(m)
    free = np.argwhere(world.costmap.cost == 0)
    rng = np.random.default_rng(5)
    walls = int(np.sum(m.geom_bodyid == 0)) - 1          # world-body geoms less the floor
    for k, cell in enumerate(free[rng.choice(len(free), 6, replace=False)]):
        x, y = world.costmap.frame.cell_to_world(*cell)
        world.handles.set_pose(m, data, float(x), float(y), k * 1.1)
        mujoco.mj_forward(m, data)
        a = culled.render(data).copy()
        b = full.render(data)
        assert np.array_equal(a, b), f"pose {k}: {int((a != b).any(axis=2).sum())} pixels differ"
        assert culled._cull.culled > walls // 2 and full._cull.culled == 0
    culled.close()
    full.close()


def test_overlay_text_set_from_glyphs_matches_pillows_own_drawing(model):
    """The box's text is set from glyphs drawn once; Pillow drawing each whole line is the oracle."""
    from PIL import Image, ImageDraw

    from gpp_sim.observers.video import OUTLINE_RGB, _Hud

    for height in (240, 360, 480):
        hud = _Hud(model, VideoParams(width=480, height=height, overlay=True))
        for text in ("t  123.4 s", "speed 0.22 m/s", "to goal 12.34 m", "status turning / stopped", "replans 17",
                     "chase", "overview", "Wavy jfx/K,;"):
            ours = hud._text(text, 240, hud.line_h).astype(int)
            img = Image.new("RGB", (240, hud.line_h), OUTLINE_RGB)
            ImageDraw.Draw(img).text((6, 0), text, fill=(255, 255, 255), font=hud.font)
            ref = np.asarray(img).astype(int)
            assert np.array_equal(ours > 128, ref > 128), (height, text)
            diff = np.abs(ours - ref).max(axis=2)      # where two glyphs' margins overlap, max vs. blending
            assert diff.max() <= 40 and (diff > 8).mean() < 0.005, (height, text)


def test_overview_drawn_incrementally_equals_a_frame_drawn_from_scratch(model, tmp_path):
    """The overview keeps plan and trail drawn between frames; each frame equals a fresh recorder's single frame."""
    params = VideoParams(camera="overview", **SMALL)
    video = VideoRecorder(model, tmp_path / "i.mp4", params=params)
    data = fresh(model)
    h = RobotHandles.from_model(model)
    plan_a = np.column_stack([np.linspace(1.0, 4.0, 60), 1.0 + 0.3 * np.sin(np.linspace(0, 3, 60))])
    plan_b = np.column_stack([np.linspace(1.5, 4.0, 40), np.linspace(1.2, 2.5, 40)])
    trail = [(1.0, 1.0)]
    for k in range(12):
        x, y = 1.0 + 0.12 * k, 1.0 + 0.05 * k * k / 10
        trail.append((x, y))
        h.set_pose(model, data, x, y, 0.2 * k)
        mujoco.mj_forward(model, data)
        plan = plan_a if k < 6 else plan_b
        got = video.render(data, plan_xy=plan, trail_xy=trail).copy()
        once = VideoRecorder(model, tmp_path / f"o{k}.mp4", params=params)
        want = once.render(data, plan_xy=plan, trail_xy=list(trail))
        assert np.array_equal(got, want), f"frame {k}: {int((got != want).any(axis=2).sum())} pixels differ"
        once.close()
    trail_rgb = np.array(_rgb_of(params.trail_rgba))
    assert (got == trail_rgb).all(axis=2).sum() > 20       # the trail is there
    video.close()


def _rgb_of(rgba):
    return tuple(int(round(255 * c)) for c in rgba[:3])


def test_default_job_video_reads_back_with_its_frames_size_and_legend(tmp_path):
    """``gpp-sim run``'s video as written: ceil(T * fps) frames of both views side by side, and in them
    the legend as the overlay draws it (each entry's swatch in its colour, the labels in white)."""
    import json

    from gpp_sim.cli import main
    from gpp_sim.cli.run import _video_settings
    from gpp_sim.observers.video import _Hud

    d = np.zeros((60, 60), np.int8)
    d[0, :] = d[-1, :] = d[:, 0] = d[:, -1] = 100
    room = OccupancyMap.from_array(d, resolution=0.05).save(tmp_path / "room.yaml")
    out = tmp_path / "out"
    assert main(["run", "--map", str(room), "--start", "0.6", "0.6", "0", "--goal", "1.6", "0.8", "0",
                 "--out-dir", str(out)]) == 0
    t = json.loads((out / "run.json").read_text())["sim_time_s"]
    params = VideoParams(camera="both", overlay=True, **_video_settings("both"))
    frames = list(iio.imiter(out / "run.mp4"))
    assert len(frames) == math.ceil(t * params.fps - 1e-6)
    assert frames[0].shape == (params.height, 2 * params.width, 3)
    hud = _Hud(build_plane_model(), params)
    n_lines = 5                                          # time, speed, to goal, status, replans
    box = hud._box(n_lines).astype(int)
    legend_rows = slice(3 + n_lines * hud.line_h, box.shape[0])
    got = np.mean([f[:box.shape[0], :box.shape[1]].astype(int) for f in frames[-3:]], axis=0)
    labels = [label for label, _, _ in hud.legend()]
    assert labels == ["plan", "trail", "robot", "person", "obstacle"]
    for label, rgb, _ in hud.legend():
        swatch = (box[legend_rows] == rgb).all(axis=2)
        assert swatch.sum() >= 20, label
        mean = got[legend_rows][swatch].mean(axis=0)
        assert np.abs(mean - rgb).max() < 40, (label, mean, rgb)
    text = (box[legend_rows] > 200).all(axis=2)          # the white labels
    assert text.sum() > 100 and got[legend_rows][text].mean() > 150
