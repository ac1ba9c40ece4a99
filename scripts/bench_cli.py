#!/usr/bin/env python3
"""Time the whole ``gpp-sim plan`` process (AOT build; JIT with a warm numba cache) next to baselines, same rounds.

    .venv/bin/python scripts/bench_cli.py                      # AWS hospital, 9 rounds
    .venv/bin/python scripts/bench_cli.py --runs 15 --baseline main --stages

Each round runs, one after the other in fresh processes: ``python -c pass``,
``python -c "import numpy"``, a numba floor (import numpy and numba, call one
``cache=True`` kernel loaded from its cache: what any process that runs a cached
kernel pays, BLAS check and target set-up included), this tree's ``gpp-sim plan``
with the ahead-of-time build of its kernels (``gpp-sim compile``, made first if it is
missing; skipped with a line where no C compiler is found) and with ``GPP_SIM_AOT=0``
(numba's JIT, cache warm), and, with ``--baseline REV``, the ``gpp-sim plan`` of git revision REV (its
``gpp_sim`` exported with ``git archive`` and put first on PYTHONPATH). Interleaving
the commands makes the figures comparable on a loaded machine: read the plan's wall
time against the floors, not alone. Every command runs once before the rounds so that
the numba and bytecode caches are warm (``PYTHONDONTWRITEBYTECODE`` is dropped from the
commands' environment: a normal install keeps ``__pycache__``).

Printed: median, min and max wall time per command and the plan's excess over the
numba floor; the ``planning_time_s`` each of this tree's plan commands reported (median)
against a warm in-process plan of the same pair (same planner, JIT kernels, cost map
cached, ``--repeat`` plans in every round, median). ``--stages`` times each step of the
plan command (AOT build where there is one) in one fresh process (imports, map, cost map,
planner with its kernel warm-up, plan, JSON).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
os.environ["GPP_SIM_AOT"] = "0"            # this process's warm plan: numba's JIT (the reference)

from gpp_sim import kernels  # noqa: E402
from gpp_sim.resources import aws_hospital_map  # noqa: E402

sys.path.insert(0, str(ROOT / "scripts"))
from bench_vs_ros import export_revision  # noqa: E402

#: a long hospital pair (52 m of path) from ``bench_vs_ros.long_pairs(cm, 3, 0, 40.0)``
START = (3.175, 5.725)
GOAL = (6.575, -34.425)

FLOOR_KERNEL = """
from numba import njit


@njit(cache=True)
def total(a):
    s = 0.0
    for i in range(a.size):
        s += a[i]
    return s
"""

STAGES = r"""
import json, sys, time
t = [time.perf_counter()]
from gpp_sim.cli.common import load_cli_config, resolve_map_arg
from gpp_sim.map.costmap import Costmap
from gpp_sim.map.maps import OccupancyMap
from gpp_sim.planner import make_planner
from gpp_sim.nav.goal_tolerance import planner_goal
from gpp_sim.cli.plan import plan_document, point_robot_if_movingai
t.append(time.perf_counter())
config = load_cli_config(None)
path = resolve_map_arg(sys.argv[1])
occ = OccupancyMap.load(path)
t.append(time.perf_counter())
cm = Costmap.from_occupancy(occ, point_robot_if_movingai(path, config))
t.append(time.perf_counter())
planner = make_planner(sys.argv[2], config.planner.params)
t.append(time.perf_counter())
start, goal = tuple(map(float, sys.argv[3:6])), tuple(map(float, sys.argv[6:9]))
plan = planner.plan(cm, start, planner_goal(cm, config.planner, start, goal))
t.append(time.perf_counter())
text = json.dumps(plan_document(plan, goal, goal, planner.startup_s), indent=1)
t.append(time.perf_counter())
names = ["imports", "config + map", "cost map", "planner (kernel warm-up)", "plan", "JSON"]
print(json.dumps({n: t[k + 1] - t[k] for k, n in enumerate(names)} | {"startup_s": planner.startup_s}))
"""


def timed(cmd: list[str], env: dict | None = None) -> tuple[float, float]:
    """(wall seconds, CPU seconds: user + system) of one run of ``cmd``, started in the system's
    temporary folder: ``python -m`` puts its working folder first on sys.path, which from the
    repository would shadow a baseline's PYTHONPATH."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    done = subprocess.run(cmd, env=env, capture_output=True, text=True, cwd=tempfile.gettempdir())
    elapsed = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        raise SystemExit(f"bench_cli: {' '.join(cmd[:4])} ... exited {done.returncode}: {done.stderr.strip()[-400:]}")
    return elapsed, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def warm_planner(args):
    """A function timing the same plan in this process, kernels and cost map warm."""
    from gpp_sim.map.costmap import Costmap
    from gpp_sim.map.maps import OccupancyMap
    from gpp_sim.nav.param_tree import load_config
    from gpp_sim.planner import make_planner

    config = load_config(None)
    cm = Costmap.from_occupancy(OccupancyMap.load(args.map), config.global_costmap)
    planner = make_planner(args.planner, config.planner.params)
    start, goal = (*args.start, 0.0), (*args.goal, 0.0)
    planner.plan(cm, start, goal)
    return lambda: planner.plan(cm, start, goal).planning_time_s


def spread(values: list[float]) -> str:
    return f"{statistics.median(values):7.3f} s  (min {min(values):.3f}, max {max(values):.3f})"


def main(argv=None) -> int:
    folders: list[Path] = []
    try:
        return run(argv, folders)
    finally:
        for folder in folders:                 # the plan JSONs, the floor kernel, a baseline's package
            shutil.rmtree(folder, ignore_errors=True)


def run(argv, folders: list[Path]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--map", default=str(aws_hospital_map()))
    ap.add_argument("--start", nargs=2, type=float, default=START, metavar=("X", "Y"))
    ap.add_argument("--goal", nargs=2, type=float, default=GOAL, metavar=("X", "Y"))
    ap.add_argument("--planner", default="gpp")
    ap.add_argument("--runs", type=int, default=9, help="rounds (each runs every command once)")
    ap.add_argument("--repeat", type=int, default=3, help="warm in-process plans per round (planning-time ratio)")
    ap.add_argument("--baseline", metavar="REV", help="also time gpp-sim plan of this git revision")
    ap.add_argument("--stages", action="store_true", help="time each step of the plan command in a fresh process")
    args = ap.parse_args(argv)
    if not Path(args.map).exists():
        print(f"bench_cli: map {args.map} not found (the external maps live in ../shared/extmaps)", file=sys.stderr)
        return 2
    py = sys.executable
    out = Path(tempfile.mkdtemp(prefix="bench_cli_"))
    folders.append(out)
    kernel_dir = out / "floor"
    kernel_dir.mkdir()
    (kernel_dir / "floor_kernel.py").write_text(FLOOR_KERNEL)
    plan_args = ["plan", "--map", str(Path(args.map).resolve()), "--start", *map(str, args.start),
                 "--goal", *map(str, args.goal), "--planner", args.planner]
    # bytecode caches are written and read as in a normal install (an environment that sets
    # PYTHONDONTWRITEBYTECODE would otherwise compile every gpp_sim module in every run)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONDONTWRITEBYTECODE", "GPP_SIM_AOT")}
    tree = dict(env, PYTHONPATH=str(ROOT))
    commands = {
        "python -c pass": ([py, "-c", "pass"], env),
        "python -c 'import numpy'": ([py, "-c", "import numpy"], env),
        "numba floor (one cached kernel)": ([py, "-c", "import numpy, floor_kernel; floor_kernel.total(numpy.zeros(3))"],
                                            dict(env, PYTHONPATH=str(kernel_dir))),
    }
    ours = {}                                           # this tree's plan commands -> their JSON
    missing = kernels.compiler_missing()
    if missing:
        print(f"bench_cli: {missing}: no ahead-of-time build, the JIT plan only")
    else:
        if kernels.current_build() is None:
            print(f"bench_cli: building the ahead-of-time kernels into {kernels.aot_dir()} (once, about 20 s)")
        kernels.build()
        ours["gpp-sim plan (this tree, AOT build)"] = out / "plan_aot.json"
        commands["gpp-sim plan (this tree, AOT build)"] = ([py, "-m", "gpp_sim", *plan_args, "--json",
                                                             str(out / "plan_aot.json")], dict(tree, GPP_SIM_AOT="1"))
    ours["gpp-sim plan (this tree, JIT)"] = out / "plan_jit.json"
    commands["gpp-sim plan (this tree, JIT)"] = ([py, "-m", "gpp_sim", *plan_args, "--json", str(out / "plan_jit.json")],
                                                 dict(tree, GPP_SIM_AOT="0"))
    if args.baseline:
        base = export_revision(args.baseline, "bench_cli")
        folders.append(base)
        commands[f"gpp-sim plan ({args.baseline})"] = ([py, "-m", "gpp_sim", *plan_args, "--json",
                                                        str(out / "base.json")], dict(env, PYTHONPATH=str(base)))
    for cmd, e in commands.values():                       # warm every numba cache
        timed(cmd, e)
    times = {name: [] for name in commands}
    cpu = {name: [] for name in commands}
    reported, warm = {name: [] for name in ours}, []
    warm_plan = warm_planner(args)
    for _ in range(args.runs):
        for name, (cmd, e) in commands.items():
            w, c = timed(cmd, e)
            times[name].append(w)
            cpu[name].append(c)
        for name, doc in ours.items():
            reported[name].append(json.loads(doc.read_text())["planning_time_s"])
        warm.extend(warm_plan() for _ in range(args.repeat))     # in the same round: the same load
    print(f"map {args.map}, {args.planner} from {tuple(args.start)} to {tuple(args.goal)}, {args.runs} rounds, "
          f"load {os.getloadavg()[0]:.2f} at the end; wall time, then CPU time (user + system)")
    floor = statistics.median(times["numba floor (one cached kernel)"])
    cpu_floor = statistics.median(cpu["numba floor (one cached kernel)"])
    for name, values in times.items():
        extra = "" if "plan" not in name else (f"   vs floor {statistics.median(values) - floor:+.3f} s wall, "
                                               f"{statistics.median(cpu[name]) - cpu_floor:+.3f} s CPU")
        print(f"  {name:36s} {spread(values)}   CPU {statistics.median(cpu[name]):.3f} s{extra}")
    hot = statistics.median(warm)
    print(f"  warm in-process plan (JIT kernels, {args.repeat} in each round): median {hot * 1e3:.1f} ms "
          f"(min {min(warm) * 1e3:.1f}, max {max(warm) * 1e3:.1f})")
    for name, values in reported.items():
        rep = statistics.median(values)
        print(f"  reported planning_time_s, {name}: median {rep * 1e3:.1f} ms (min {min(values) * 1e3:.1f}, "
              f"max {max(values) * 1e3:.1f}); ratio to the warm in-process plan {rep / hot:.2f}")
    if args.stages:
        stage_cmd = [py, "-c", STAGES, str(Path(args.map).resolve()), args.planner, *map(str, args.start), "0",
                     *map(str, args.goal), "0"]
        done = subprocess.run(stage_cmd, env=tree, capture_output=True, text=True,
                              check=True, cwd=tempfile.gettempdir())
        stages = json.loads(done.stdout.strip().splitlines()[-1])
        print(f"  stages of one plan process (this tree, {'JIT' if missing else 'AOT build'}): " +
              ", ".join(f"{k} {v * 1e3:.0f} ms" for k, v in stages.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
