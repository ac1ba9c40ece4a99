"""Wall-time cost of rerun logging and of video on real closed-loop runs, against the same
runs headless, alternated in one process.

    python scripts/bench_closed_loop_outputs.py [--map MAP] [--pairs 3] [--video]

Prints per run the headless wall time, with --rrd, and (with --video) with a 640 x 480
tracking video, plus the ratios (target: rerun <= 1.20x) and the video's extra wall time
per frame (target <= 1/40 s).
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

from gpp_sim.observers.rerun_log import RerunLogger  # noqa: E402
from gpp_sim.experiments.scenarios import random_pairs  # noqa: E402
from gpp_sim.sim import SimWorld, run  # noqa: E402
from gpp_sim.observers.video import VideoRecorder  # noqa: E402
from gpp_sim.resources import aws_hospital_map, map_for_script

AWS = aws_hospital_map()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--map", default=str(AWS))
    ap.add_argument("--pairs", type=int, default=3)
    ap.add_argument("--seed", type=int, default=5)
    ap.add_argument("--video", action="store_true")
    args = ap.parse_args()
    args.map = map_for_script(args.map)
    world = SimWorld.from_map(args.map)
    pairs = random_pairs(world.occ, args.pairs, seed=args.seed, min_clearance=0.3, min_distance=15.0,
                         costmap=world.costmap)
    run(world, *pairs[0])  # warm-up
    tmp = Path(tempfile.mkdtemp())
    rr_ratio, per_frame = [], []
    for k, (s, g) in enumerate(pairs):
        base = run(world, s, g).wall_time_s
        logger = RerunLogger(rrd_path=tmp / f"r{k}.rrd")
        logged = run(world, s, g, logger=logger).wall_time_s
        logger.close()
        size = (tmp / f"r{k}.rrd").stat().st_size
        rr_ratio.append(logged / base)
        line = f"run {k}: headless {base:.2f} s, with rerun {logged:.2f} s ({logged / base:.2f}x, {size / 1e6:.1f} MB)"
        if args.video:
            video = VideoRecorder(world.scene_model, tmp / f"v{k}.mp4")
            r = run(world, s, g, video=video)
            frames = video.frames
            extra = (r.wall_time_s - base) / max(frames, 1)
            per_frame.append(extra)
            line += f", with video {r.wall_time_s:.2f} s ({frames} frames, {extra * 1e3:.1f} ms extra per frame)"
        print(line, flush=True)
    print(f"rerun overhead: median {statistics.median(rr_ratio):.2f}x  min {min(rr_ratio):.2f}  "
          f"max {max(rr_ratio):.2f}  (target <= 1.20)")
    if per_frame:
        print(f"video extra wall time per frame: median {statistics.median(per_frame) * 1e3:.1f} ms  "
              f"min {min(per_frame) * 1e3:.1f}  max {max(per_frame) * 1e3:.1f}  (target <= 25 ms = 1/40 s)")


if __name__ == "__main__":
    main()
