"""Offscreen rendering rate at 640 x 480 and the wall-time cost of recording a run's video.

    python scripts/bench_video.py [--frames 90] [--sim-time 20] [--repeat 3] [--camera tracking]
                                  [--preset veryfast] [--multisamples 0]

1. Rendering rate: ``update_scene`` + ``render`` of the small world from each camera
   (shadows off): bare, with a smooth plan and trail (simplified to a few segments),
   and with a zig-zag plan no simplification shortens (the 2 x 200 segment caps).
2. Cost of video in a run: a stand-in of the closed loop (physics at the model's timestep, 20 Hz
   control, ``due``/``capture`` at the control rate as gpp_sim.sim.run calls them,
   H.264 encoding included) timed without and with video, alternately in one
   process. Prints the extra wall time per frame against the target budget of
   1/40 s per frame (``frames / 40`` seconds per run), and the ratio of wall times.
Prints median, min and max of each measurement.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import argparse
import math
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
START = (1.0, 1.0, 0.0)


def setup():
    from gpp_sim.map.maps import OccupancyMap
    from gpp_sim.world.scene import build_world_model

    occ = OccupancyMap.load(ROOT / "maps" / "small.yaml")
    return build_world_model(occ, start=START)


def plan_xy() -> np.ndarray:
    s = np.linspace(0.0, 1.0, 2000)
    return np.column_stack([1.0 + 2.5 * s, 1.0 + 1.5 * np.sin(3.0 * s)])


def zigzag_xy() -> np.ndarray:
    """A plan no simplification can shorten (5 cm zig-zag): the segment caps' worst case."""
    s = np.linspace(0.0, 1.0, 2000)
    return np.column_stack([1.0 + 2.5 * s, 1.0 + 1.5 * s + 0.05 * (np.arange(2000) % 2)])


def render_rate(model, camera: str, frames: int, *, geoms: bool | str, multisamples: int) -> tuple[float, int]:
    """(frames per second of VideoRecorder.render without encoding, user geoms drawn) for one camera."""
    import mujoco

    from gpp_sim.world.robot import RobotHandles
    from gpp_sim.observers.video import VideoParams, VideoRecorder

    data = mujoco.MjData(model)
    RobotHandles.from_model(model).set_pose(model, data, *START)
    with tempfile.TemporaryDirectory() as tmp:
        video = VideoRecorder(model, Path(tmp) / "x.mp4", params=VideoParams(camera=camera, multisamples=multisamples))
        plan = (zigzag_xy() if geoms == "worst" else plan_xy()) if geoms else None
        trail = plan[:800:2] if geoms else None
        video.render(data)
        scene = video._scene          # the chase view's scene; the overview draws in numpy (no user geoms)
        bare = scene.ngeom if scene is not None else 0
        video.render(data, plan_xy=plan, trail_xy=trail)  # warm up
        user = scene.ngeom - bare if scene is not None else 0
        t0 = time.perf_counter()
        for _ in range(frames):
            video.render(data, plan_xy=plan, trail_xy=trail)
        dt = time.perf_counter() - t0
        video.close()
    return frames / dt, user


def run(model, sim_time: float, video_path: Path | None, params) -> tuple[float, int]:
    """Stand-in closed loop; returns (wall s, frames)."""
    import mujoco

    from gpp_sim.world.robot import RobotHandles
    from gpp_sim.observers.video import VideoRecorder

    data = mujoco.MjData(model)
    h = RobotHandles.from_model(model)
    h.set_pose(model, data, *START)
    n_sub = int(round(0.05 / model.opt.timestep))
    plan = plan_xy()
    t0 = time.perf_counter()
    video = VideoRecorder(model, video_path, params=params) if video_path is not None else None
    trail = [START[:2]]
    while data.time < sim_time - 1e-9:
        t = float(data.time)
        pose = h.pose(data)
        h.set_wheel_speeds(data, 1.6, 2.4)       # a slow left-hand circle
        if video is not None and video.due(t):
            if math.hypot(pose[0] - trail[-1][0], pose[1] - trail[-1][1]) > 0.02:
                trail.append(pose[:2])
            video.capture(data, plan_xy=plan, trail_xy=np.asarray(trail))
        mujoco.mj_step(model, data, n_sub)
    frames = video.close(final_data=data) if video is not None else 0
    return time.perf_counter() - t0, frames


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=90, help="frames per rendering-rate measurement")
    ap.add_argument("--sim-time", type=float, default=20.0, help="simulated seconds per run")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--camera", default="tracking", help="camera of the run measurement")
    ap.add_argument("--preset", default="veryfast", help="x264 preset")
    ap.add_argument("--multisamples", type=int, default=0)
    args = ap.parse_args()

    from gpp_sim.observers.video import VideoParams

    model = setup()
    fmt = lambda xs, unit="": f"median {statistics.median(xs):7.1f}{unit}  min {min(xs):7.1f}  max {max(xs):7.1f}"
    print(f"MUJOCO_GL={os.environ.get('MUJOCO_GL')}, 640 x 480, shadows off, multisamples {args.multisamples}, "
          f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs")
    for camera in ("tracking", "overview"):
        for geoms in (False, True, "worst"):
            got = [render_rate(model, camera, args.frames, geoms=geoms, multisamples=args.multisamples)
                   for _ in range(args.repeat)]
            rates = [g[0] for g in got]
            drawn = f"{got[0][1]} line geoms" if camera == "tracking" else "numpy overlays"
            label = f"{camera:8s} {drawn if geoms else 'bare':15s}"
            print(f"render fps  {label}  {fmt(rates)}   (target >= 40)")

    params = VideoParams(camera=args.camera, preset=args.preset, multisamples=args.multisamples)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run.mp4"
        run(model, 1.0, out, params)  # warm up
        base, with_video, per_frame, ratio = [], [], [], []
        frames = 0
        for _ in range(args.repeat):
            b, _ = run(model, args.sim_time, None, params)
            v, frames = run(model, args.sim_time, out, params)
            base.append(b)
            with_video.append(v)
            per_frame.append((v - b) / frames * 1e3)
            ratio.append(v / b)
        size = out.stat().st_size
    print(f"run: {args.sim_time:g} s simulated at {1 / model.opt.timestep:g} Hz physics, camera {args.camera}, "
          f"preset {args.preset}, {frames} frames ({size / 1e6:.2f} MB); {args.repeat} alternating runs")
    print(f"wall without video  {fmt([x * 1e3 for x in base], ' ms')}")
    print(f"wall with video     {fmt([x * 1e3 for x in with_video], ' ms')}")
    print(f"extra per frame     {fmt(per_frame, ' ms')}   (budget 25.0 ms = frames / 40 s)")
    print(f"extra / budget      median {statistics.median(per_frame) / 25.0:.2f}  min {min(per_frame) / 25.0:.2f}  "
          f"max {max(per_frame) / 25.0:.2f}  (target <= 1.00)")
    print(f"ratio with / without video  median {statistics.median(ratio):.1f}")


if __name__ == "__main__":
    main()
