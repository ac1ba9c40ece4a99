"""Wall time of the README's default job (``gpp-sim run``: run.json, run.rrd and run.mp4) against
the same run with ``--json -`` only, measured alternately in one invocation on the same machine.

    python scripts/bench_default_job.py [--repeat 3] [--max-time S] [-- extra gpp-sim run options]

Each repeat runs the headless job, the same run writing only the .rrd, and the default job into a
temporary folder (order reversed on every other repeat, so a load that drifts weighs on all
alike). Prints per repeat the wall and CPU seconds (the child processes' user + system time,
ffmpeg included) and the ratios to the headless run, then their median, min and max. Issue 25's
target: default job / headless wall ratio <= 4. On a loaded machine wall time follows the load
more than the job; the CPU ratio is the cost a fully busy machine would see.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def timed(cmd: list[str]) -> tuple[float, float]:
    """(wall s, CPU s of the process and its children) of one command; exits on failure."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    res = subprocess.run(cmd, cwd=ROOT, env=dict(os.environ, PYTHONPATH=str(ROOT)),
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if res.returncode not in (0, 1):       # 1: the job ran but did not arrive (e.g. --max-time)
        sys.exit(f"{' '.join(cmd)} failed ({res.returncode}): {res.stderr.strip().splitlines()[-1:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def spread(name: str, xs: list[float]) -> str:
    return f"{name}: median {statistics.median(xs):.2f}, min {min(xs):.2f}, max {max(xs):.2f}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--max-time", type=float, help="simulated-time limit passed to both runs")
    ap.add_argument("extra", nargs="*", help="more gpp-sim run options for both runs")
    args = ap.parse_args()
    base = [sys.executable, "-m", "gpp_sim", "run", *args.extra]
    if args.max_time:
        base += ["--max-time", str(args.max_time)]
    ratios: dict[str, list[float]] = {"rrd wall": [], "rrd CPU": [], "default wall": [], "default CPU": []}
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(args.repeat):
            jobs = {"json": base + ["--json", "-"],
                    "rrd": base + ["--json", "-", "--rrd", str(Path(tmp) / f"r{k}.rrd")],
                    "default": base + ["--out-dir", str(Path(tmp) / f"r{k}")]}
            order = list(jobs) if k % 2 == 0 else list(reversed(jobs))
            got = {name: timed(jobs[name]) for name in order}
            wj, cj = got["json"]
            line = [f"repeat {k}: --json - {wj:5.1f} s wall {cj:5.1f} s CPU"]
            for name, label in (("rrd", ".rrd only"), ("default", "default job (video + rrd)")):
                w, c = got[name]
                ratios[f"{name} wall"].append(w / wj)
                ratios[f"{name} CPU"].append(c / cj)
                line.append(f"{label} {w:5.1f} s wall {c:5.1f} s CPU (x {w / wj:.2f} wall, x {c / cj:.2f} CPU)")
            print(" | ".join(line), flush=True)
    for key, xs in ratios.items():
        print(spread(f"{key} ratio to --json -", xs))
    print(f"load average now: {' '.join(f'{v:.1f}' for v in os.getloadavg())} on {os.cpu_count()} CPUs")


if __name__ == "__main__":
    main()
