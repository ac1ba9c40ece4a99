"""Where the perception loop's control period goes, against bare ``mj_step`` of the same world.

    python scripts/bench_period_budget.py [--pairs 5] [--actors 2] [--seed 7]

The AWS hospital routes of ``bench_sim.py`` (random pairs >= 10 m, seed 7; ``--actors`` people
crossing each route who wait 0.4 m short of the robot) run closed loop with perception, each
after a warm-up run of the same route. Each control period is split into its phases
(:class:`gpp_sim.episode.Episode`'s ``begin_step``, ``physics`` and ``end_step``, timed in a
subclass):

- decision: the tree, the controller server, the smoother, the people's move and the pool's
  refill (``begin_step``), the planner's own calls taken out (timed apart, as run.json's
  ``planning_time_total_s``); the cost maps' folds run here, when the controller first reads them;
- physics: the one-call periods' ``mj_step`` of ``n_sub`` steps, and their contact check;
  the periods stepped one step at a time near a solid or a person, whole;
- sensing: pose, speeds, clearance, actor distance, the trajectory record, the scan when due
  (``end_step``);
- the rest: the episode's own loop and bookkeeping (the run's wall time less all of the above).

Each is printed in microseconds per period and as a multiple of bare ``mj_step`` of one
period (the robot spinning in place at the route's start in the same world, measured just
before the route). A second run of each route also steps a copy of the state before every
one-call period right after the real step: the same physics with MuJoCo's data and code in
cache, against the real step after the period's other work (the ``hot`` and ``cold`` columns).
Medians over the routes.

``--replay``: each route is also driven by the commands its closed-loop run sent to the wheels
(recorded in the warm-up run, sent through ``Episode.step(command=...)``), with both cost maps
read before every period as the controller's first read would (so their folds still run, timed
apart as ``folds``): what the period costs when the Nav2 stack's own work (the tree, the
controller server and RPP, the smoother, the planner and the plans' bookkeeping) costs nothing.
The replay ends at the goal checker's first acceptance, so a few hundred steps earlier.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

import mujoco

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_sim import AWS, bare_step_rate  # noqa: E402

from gpp_sim.episode import Episode  # noqa: E402
from gpp_sim.experiments.real_maps import scene_on_route  # noqa: E402
from gpp_sim.experiments.scenarios import random_pairs  # noqa: E402
from gpp_sim.nav.navigator import NavigatorParams  # noqa: E402
from gpp_sim.resources import map_for_script  # noqa: E402
from gpp_sim.sim import SimParams, SimWorld  # noqa: E402

clock = time.perf_counter


class TimedEpisode(Episode):
    """An episode whose phases add their wall time to ``spent`` (``hot``: also step a copy of
    each one-call period's state right after the real step, timing both)."""

    def __init__(self, *a, hot: bool = False, **k):
        super().__init__(*a, **k)
        self.spent = dict.fromkeys(("decision", "one_call", "contacts", "stepped", "sensing"), 0.0)
        self.one_calls = 0
        self.hot, self.cold_s, self.hot_s, self._copy = hot, [], [], None

    def begin_step(self, command=None):
        t0 = clock()
        try:
            return super().begin_step(command)
        finally:
            self.spent["decision"] += clock() - t0

    def physics(self):
        t0 = clock()
        if not self.one_call():
            super().physics()
            self.spent["stepped"] += clock() - t0
            return
        m, d = self.world.model, self.data
        if self.hot:
            if self._copy is None:
                self._copy = mujoco.MjData(m)
            mujoco.mj_copyData(self._copy, m, d)
            t0 = clock()
        mujoco.mj_step(m, d, self.n_sub)
        t1 = clock()
        if self.hot:
            mujoco.mj_step(m, self._copy, self.n_sub)
            self.cold_s.append(t1 - t0)
            self.hot_s.append(clock() - t1)
            t1 = clock()
        self.spent["one_call"] += t1 - t0
        self.one_calls += 1
        self.stepped_one_call()
        self.spent["contacts"] += clock() - t1

    def end_step(self):
        t0 = clock()
        try:
            return super().end_step()
        finally:
            self.spent["sensing"] += clock() - t0


class CommandLog:
    """An observer keeping every period's command to the wheels."""

    wants_scans = False

    def __init__(self):
        self.commands: list[tuple[float, float]] = []

    def start(self, episode) -> None:
        pass

    def period(self, snap) -> None:
        self.commands.append(snap.cmd)

    def event(self, t, text, level) -> None:
        pass

    def finish(self, episode, result) -> None:
        pass


class ReplayEpisode(TimedEpisode):
    """A :class:`TimedEpisode` driven by outside commands that reads both cost maps first each
    period (their queued folds run, timed as ``folds``)."""

    def begin_step(self, command=None):
        t0 = clock()
        maps = self.costmaps
        maps.local.cost, maps.global_cm.cost    # noqa: B018 (the reads run the folds)
        self.spent["folds"] = self.spent.get("folds", 0.0) + clock() - t0
        return super().begin_step(command)


def replay(scene, params, start, goal, commands) -> tuple[dict, float]:
    """Drive ``commands`` (then standstill) from ``start``; the phases' seconds (the reset's plan
    taken out) and the number of periods. The outside command's progress check is given the
    whole run (where the closed loop held still for a person, the replay must not end)."""
    ep = ReplayEpisode(scene, params=replace(params, movement_time_allowance=1e9))
    ep.reset(start, goal)
    k = 0
    while not ep.step(commands[k] if k < len(commands) else (0.0, 0.0)):
        k += 1
    r = ep.result()
    spent = dict(ep.spent)
    spent["rest"] = r.wall_time_s - r.planning_time_total_s - sum(spent.values())   # the first plan out
    return spent, r.physics_steps / ep.n_sub


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--map", default=str(AWS))
    ap.add_argument("--pairs", type=int, default=5)
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--actors", type=int, default=2)
    ap.add_argument("--replay", action="store_true",
                    help="also replay each run's commands with the Nav2 stack left out (the module docstring)")
    args = ap.parse_args()
    world = SimWorld.from_map(map_for_script(args.map))
    pairs = random_pairs(world.occ, args.pairs, seed=args.seed, min_clearance=0.3, min_distance=10.0,
                         costmap=world.costmap)
    rng = np.random.default_rng(args.seed)
    params = SimParams(lidar=True, navigator=NavigatorParams())
    rows = []
    for k, (start, goal) in enumerate(pairs):
        actors = (scene_on_route(world, start, goal, boxes=0, actors=args.actors, rng=rng, yield_distance=0.4)[1]
                  if args.actors else ())
        scene = world.with_scene(actors=actors)
        log = CommandLog()
        TimedEpisode(scene, params=params, observers=[log] if args.replay else ()).run(start, goal)  # warm-up
        ep = TimedEpisode(scene, params=params)
        bare = ep.n_sub / bare_step_rate(world, start, n_sub=ep.n_sub)     # s per period
        r = ep.run(start, goal)
        periods = r.physics_steps / ep.n_sub
        s = ep.spent
        plan = r.planning_time_total_s
        parts = {"decision": s["decision"] - plan, "planning": plan, "physics, one call": s["one_call"],
                 "contact check": s["contacts"], "stepped periods": s["stepped"], "sensing": s["sensing"]}
        parts["rest"] = r.wall_time_s - sum(parts.values())
        hot = TimedEpisode(scene, params=params, hot=True)
        hot.run(start, goal)
        cold_hot = statistics.median(hot.cold_s) / statistics.median(hot.hot_s)
        row = {name: v / periods / bare for name, v in parts.items()}
        row["total, planning out"] = (r.wall_time_s - plan) / periods / bare
        if args.replay:
            spent, n = replay(scene, params, start, goal, log.commands)
            names = {"decision": "replay: outside command", "folds": "replay: cost-map folds",
                     "one_call": "replay: physics, one call", "contacts": "replay: contact check",
                     "stepped": "replay: stepped periods", "sensing": "replay: sensing", "rest": "replay: rest"}
            row.update({label: spent[key] / n / bare for key, label in names.items()})
            row["replay: total"] = sum(spent.values()) / n / bare
        rows.append((bare, row, cold_hot))
        print(f"route {k}: {r.status}, {periods:.0f} periods ({100 * ep.one_calls / periods:.1f} % in one call), "
              f"bare {1e6 * bare:.0f} us a period; " + ", ".join(f"{n} {v:.2f}" for n, v in row.items())
              + f"; one-call physics cold / hot {cold_hot:.2f}", flush=True)
    med = statistics.median
    bare = med([b for b, *_ in rows])
    print(f"\n{len(rows)} AWS hospital routes, perception, {args.actors} people each: median over the routes, "
          f"in bare mj_step periods (median bare period {1e6 * bare:.0f} us)")
    for name in rows[0][1]:
        vals = [row[name] for _, row, *_ in rows]
        print(f"  {name:26s} {med(vals):5.2f} x  ({min(vals):.2f}-{max(vals):.2f})  = {1e6 * med(vals) * bare:6.1f} us")
    ch = [c for *_, c in rows]
    print(f"  one-call physics after the period's other work over the same step hot: {med(ch):.2f} x "
          f"({min(ch):.2f}-{max(ch):.2f})")


if __name__ == "__main__":
    main()
