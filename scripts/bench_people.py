"""People who react, cost in the loop: real-time factor of a run with N people against the same
run with none (issue 24's target: ratio >= 0.6 with 20 people in the AWS hospital).

    .venv/bin/python scripts/bench_people.py [--id corridor-flow-20-social_force] [--repeat 3]
        [--max-time 30] [--scenarios maps/people_scenarios.yaml]

The scenario's run (perception on, lidar 5 Hz, logging and video off) is timed with its people,
with its actors removed, and with the same actors as today's walkers (``behavior: waypoints``,
same waypoints and speeds: what the loop's own per-actor work costs without any model),
alternately in this one process, ``--repeat`` times each, over the same ``--max-time``
simulated seconds at most (a run that ends earlier, e.g. a walker's collision, counts its own
time). Prints each run's RTF, the median RTF and spread (min-max) of each, and the ratios of medians.
"""

from __future__ import annotations

import argparse
import statistics
import sys
from dataclasses import replace

from gpp_sim.errors import GppSimError
from gpp_sim.resources import maps_dir
from gpp_sim.experiments.scenarios import load_scenarios
from gpp_sim.sim import SimParams, SimWorld, run


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", default=str(maps_dir() / "people_scenarios.yaml"))
    ap.add_argument("--id", default="corridor-flow-20-social_force")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--max-time", type=float, default=30.0, help="simulated seconds per run at most")
    args = ap.parse_args()
    try:
        found = [s for s in load_scenarios(args.scenarios) if s.id == args.id]
        if not found:
            print(f"bench_people: error: no scenario {args.id!r} in {args.scenarios}", file=sys.stderr)
            return 2
        s = found[0]
        world = SimWorld.from_map(s.map)
        with_people = world.with_scene(s.obstacles, s.actors)
        without = world.with_scene(s.obstacles, ())
        walkers = world.with_scene(s.obstacles, tuple(replace(a, behavior="waypoints", model=None, group=None)
                                                      for a in s.actors))
        params = SimParams.from_mapping({**s.params, "max_time": args.max_time})
        run(with_people, s.start, s.goal, params=SimParams.from_mapping({**s.params, "max_time": 2.0}))  # warm-up
        rtf = {"none": [], "walkers": [], "people": []}
        for k in range(args.repeat):
            for name, w in (("none", without), ("walkers", walkers), ("people", with_people)):
                r = run(w, s.start, s.goal, params=params)
                rtf[name].append(r.real_time_factor)
                print(f"{k + 1}/{args.repeat} {name:7s} {r.status:9s} sim {r.sim_time_s:6.1f} s  wall "
                      f"{r.wall_time_s:6.2f} s  RTF {r.real_time_factor:6.2f}  physics steps {r.physics_steps}",
                      flush=True)
    except GppSimError as exc:
        print(f"bench_people: error: {exc}", file=sys.stderr)
        return 2
    med = {k: statistics.median(v) for k, v in rtf.items()}
    n_people = sum(a.behavior != "waypoints" for a in s.actors)
    print(f"\n{s.id}: {n_people} people ({', '.join(sorted({a.behavior for a in s.actors}))}), "
          f"{args.repeat} runs each of <= {args.max_time:g} s simulated")
    for k in rtf:
        print(f"RTF {k:7s}: median {med[k]:.2f} (min {min(rtf[k]):.2f}, max {max(rtf[k]):.2f})")
    print(f"ratio people / none: {med['people'] / med['none']:.2f} (target >= 0.6); "
          f"walkers / none: {med['walkers'] / med['none']:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
