"""Per-frame cost of the default ``gpp-sim run`` video against the former default (chase view only).

    .venv/bin/python scripts/bench_video_views.py [--map maps/hospital.yaml] [--frames 30] [--repeat 3]

Renders frames of the map's world (robot at a fixed pose, a 300-point plan, a growing
trail) with: the former default (tracking camera, 640 x 480), both views every frame
(480 x 360 each), and the current default (both views, overlay, the overview's static scene
rendered once, the chase view every 2nd frame at half size, as ``gpp-sim run`` builds it). The variants alternate within each repeat, so each ratio
compares frames rendered under the same load. Prints median, min and max per frame and
the ratio of medians (and of means, since the overview's frames are the slow ones) to
the former default.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np

from gpp_sim.cli.run import _video_settings
from gpp_sim.resources import map_for_script
from gpp_sim.sim import SimWorld
from gpp_sim.observers.video import VideoParams, VideoRecorder

ROOT = Path(__file__).resolve().parents[1]
VARIANTS = {
    "former default: tracking 640x480": dict(camera="tracking"),
    "both 480x360, every frame": dict(camera="both", width=480, height=360),
    "run default: both + overlay, chase every 2nd": dict(camera="both", overlay=True, **_video_settings("both")),
}


def frame_times(world, params: VideoParams, frames: int, folder: Path) -> list[float]:
    """Seconds per frame of the scene model (every wall: what a run's video draws)."""
    data = mujoco.MjData(world.scene_model)
    x0, y0 = world.occ.frame.cell_to_world(world.occ.height // 2, world.occ.width // 2)
    plan = np.column_stack([np.linspace(x0, x0 + 8, 300), np.linspace(y0, y0 + 3, 300)])
    video = VideoRecorder(world.scene_model, folder / "v.mp4", params=params)
    out = []
    for k in range(frames + 1):
        world.handles.set_pose(world.scene_model, data, x0 + 0.02 * k, y0, 0.0)
        mujoco.mj_forward(world.scene_model, data)
        t0 = time.perf_counter()
        video.render(data, plan_xy=plan, trail_xy=plan[:20 + k])
        if k:                       # the first frame builds the plan geometry: left out
            out.append(time.perf_counter() - t0)
    video.close()
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--map", default=str(ROOT / "maps" / "hospital.yaml"))
    ap.add_argument("--frames", type=int, default=30)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    args.map = map_for_script(args.map)
    world = SimWorld.from_map(args.map)
    times = {name: [] for name in VARIANTS}
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(args.repeat):
            for name, kw in VARIANTS.items():
                times[name] += frame_times(world, VideoParams(**kw), args.frames, Path(tmp))
    base = list(VARIANTS)[0]
    b_med, b_mean = statistics.median(times[base]), statistics.fmean(times[base])
    print(f"map {args.map}: {args.repeat} x {args.frames} frames per variant (ms per frame)")
    for name, ts in times.items():
        med, mean = statistics.median(ts), statistics.fmean(ts)
        print(f"{name:<50} median {1e3 * med:6.1f}  min {1e3 * min(ts):6.1f}  max {1e3 * max(ts):6.1f}  "
              f"mean {1e3 * mean:6.1f}   x former: median {med / b_med:4.2f}, mean {mean / b_mean:4.2f}")


if __name__ == "__main__":
    main()
