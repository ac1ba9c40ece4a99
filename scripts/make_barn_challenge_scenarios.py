"""Make maps/barn_challenge_scenarios.yaml and maps/dynabarn_scenarios.yaml from the BARN worlds in
../shared/extmaps/barn, and print the challenge's scores of a batch results file.

    python scripts/make_barn_challenge_scenarios.py            # writes the scenario files
    python scripts/make_barn_challenge_scenarios.py --score results.jsonl [--markdown OUT]

The BARN challenge as run.py runs it (gpp_sim.experiments.barn has the sources): start (-2.25, 3, 1.57),
goal (-2.25, 13), and no map: the robot knows only what its lidar sees. So each scenario's map
is the world's own barn_N.yaml, padded with free space to hold the start area and the goal,
blanked (every cell free) and re-gridded to 0.05 m (``map_edit``); every cylinder of the Gazebo
world (the containment U round the start area and the field's cylinders) is a scenario
``obstacle``: in the MuJoCo world, seen by the lidar, not in the robot's map. The metric
(``metric``) is run.py's with the Burger's top speed 0.22 m/s in place of the Jackal's 2 m/s.

DynaBARN-style: the same worlds plus moving cylinders as the-barn-challenge's
end_to_end/scripts/generate_dynamic_BARN.py makes them: randint(2, 6) (2 to 5) cylinders of
radius 0.075 m per world (0.4 m above the ground), each crossing the obstacle field's box
x in [-4.5, 0], y in [5, 9.5] in one of four directions (left to right, right to left, bottom to
top, top to bottom) between two uniformly drawn points on opposite sides, at a speed drawn
uniformly from [0.1, 1.0] m/s scaled by 0.22 / 2 (the Burger's top speed over the Jackal's: the
movers keep their speed relative to the robot). Gazebo's animation starts each pass again from
the first point; the project's actors walk back instead (``pingpong``). Seeded per world.

A comparison, maps/barn_challenge_mapped_scenarios.yaml: the same start, goal and metric with the
world known: barn_N.yaml's cells padded and re-gridded, the containment U burned in as walls.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import statistics
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from gpp_sim.experiments import barn  # noqa: E402

BARN = (ROOT / ".." / "shared" / "extmaps" / "barn").resolve()
REL = "../../shared/extmaps/barn"
OUT_CHALLENGE = ROOT / "maps" / "barn_challenge_scenarios.yaml"
OUT_DYNABARN = ROOT / "maps" / "dynabarn_scenarios.yaml"
OUT_MAPPED = ROOT / "maps" / "barn_challenge_mapped_scenarios.yaml"
# the containment U as map rectangles (the cylinders' extents): back wall, left and right sides
CONTAINMENT_WALLS = ({"x_min": -4.5, "x_max": 0.0, "y_min": 0.0, "y_max": 0.15},
                     {"x_min": -4.5, "x_max": -4.35, "y_min": 0.15, "y_max": 5.1},
                     {"x_min": -0.15, "x_max": 0.0, "y_min": 0.15, "y_max": 5.1})
PLANNERS = ("gpp", "navfn")
PAD = {"x_min": -5.5, "x_max": 1.0, "y_min": -1.0, "y_max": 14.5}   # start area, field and goal, 1 m round
RESOLUTION = 0.05
CYLINDER_HEIGHT = 0.5      # world_N.world: length 1 m centred at z = 0, so 0.5 m stand above the ground
MOVER_HEIGHT = 0.4         # generate_dynamic_BARN.py: length 0.8 m centred at z = 0
FIELD_BOX = ((-4.5, 5.0), (0.0, 9.5))   # generate_dynamic_BARN.py BOTTOM_LEFT, TOP_RIGHT
MOVER_SPEED = (0.1, 1.0)   # its --min_speed / --max_speed defaults (m/s, for the Jackal)
MOVER_COUNT = (2, 6)       # its --min_object / --max_object (numpy randint: 2..5)
SPEED_SCALE = barn.BURGER_MAX_SPEED / barn.JACKAL_MAX_SPEED
SEED = 11                  # its --seed default
FIRST_SET = barn.FIRST_SET  # the committed sets; ``--sweep`` writes every world of the folder


def worlds(folder: Path, subset: tuple[int, ...] | None = FIRST_SET) -> list[int]:
    """The worlds of ``folder`` with their grid, path and map files; those of ``subset`` only, unless None."""
    ids = sorted(int(m.group(1)) for p in folder.glob("grid_*.npy") if (m := re.fullmatch(r"grid_(\d+)\.npy", p.name)))
    ids = [i for i in ids if (folder / f"path_{i}.npy").exists() and (folder / f"barn_{i}.yaml").exists()]
    return ids if subset is None else [i for i in ids if i in subset]


def movers(world: int, seed: int = SEED) -> list[dict]:
    """DynaBARN-style moving cylinders of one world (reproducible from ``seed`` and the world index)."""
    rng = np.random.default_rng([seed, world])
    (x1, y1), (x2, y2) = FIELD_BOX
    out = []
    for _ in range(int(rng.integers(*MOVER_COUNT))):
        direction = ("L2R", "R2L", "B2T", "T2B")[int(rng.integers(4))]
        a, b = rng.uniform(0.0, 1.0, size=2)
        if direction in ("L2R", "R2L"):
            p, q = (x1, y1 + a * (y2 - y1)), (x2, y1 + b * (y2 - y1))
        else:
            p, q = (x1 + a * (x2 - x1), y1), (x1 + b * (x2 - x1), y2)
        if direction in ("R2L", "T2B"):
            p, q = q, p
        speed = float(rng.uniform(*MOVER_SPEED)) * SPEED_SCALE
        out.append({"direction": direction, "waypoints": [p, q], "speed": speed})
    return out


def _box(b: dict) -> str:
    return "{" + ", ".join(f"{k}: {v}" for k, v in b.items()) + "}"


def _mapped_lines(i: int, planner: str, folder: Path) -> list[str]:
    """The challenge with the world known: barn_N.yaml's cells and the containment U in the map."""
    length = barn.challenge_path_length(np.load(folder / f"path_{i}.npy"))
    metric = barn.BarnMetric(length)
    sx, sy, syaw = barn.START
    gx, gy = barn.goal_position()
    walls = ", ".join(_box(w) for w in CONTAINMENT_WALLS)
    return [f"  - id: barn-mapped-{i}-{planner}",
            f"    map: {REL}/barn_{i}.yaml",
            f"    map_edit: {{pad: {_box(PAD)}, resolution: {RESOLUTION}, walls: [{walls}]}}",
            f"    start: [{sx}, {sy}, {syaw}]",
            f"    goal: [{gx}, {gy}, {math.pi / 2:.6f}]",
            f"    planner: {planner}",
            f"    metric: {{name: barn, path_length: {length:.4f}, max_speed: {metric.max_speed}}}",
            f"    params: {{max_time: {metric.timeout + 30.0:.1f}}}"]


def make_mapped(folder: Path, out: Path) -> int:
    """Write the known-map variant of the challenge set; returns the number of worlds."""
    ids = worlds(folder)
    lines = ["# BARN challenge with the world known (a comparison for barn_challenge_scenarios.yaml), made by",
             "# scripts/make_barn_challenge_scenarios.py: run.py's start, goal and metric (0.22 m/s), but the map is",
             "# barn_N.yaml's grid (0.15 m obstacle squares, re-gridded to 0.05 m) padded with free space, with the",
             "# containment U round the start area burned in as three wall rectangles (the cylinders' extents).",
             "scenarios:"]
    for i in ids:
        for planner in PLANNERS:
            lines += _mapped_lines(i, planner, folder)
    out.write_text("\n".join(lines) + "\n")
    return len(ids)


def _scenario_lines(i: int, planner: str, folder: Path, *, dynamic: bool, rel: str = REL) -> list[str]:
    path = np.load(folder / f"path_{i}.npy")
    length = barn.challenge_path_length(path)
    metric = barn.BarnMetric(length)
    sx, sy, syaw = barn.START
    gx, gy = barn.goal_position()
    anchor = f"w{i}"
    lines = [f"  - id: {'dynabarn' if dynamic else 'barn-challenge'}-{i}-{planner}",
             f"    map: {rel}/barn_{i}.yaml",
             f"    map_edit: {{pad: {_box(PAD)}, blank: true, resolution: {RESOLUTION}}}",
             f"    start: [{sx}, {sy}, {syaw}]",
             f"    goal: [{gx}, {gy}, {math.pi / 2:.6f}]",
             f"    planner: {planner}",
             f"    metric: {{name: barn, path_length: {length:.4f}, max_speed: {metric.max_speed}}}",
             f"    params: {{max_time: {metric.timeout + 30.0:.1f}}}"]
    if planner != PLANNERS[0]:
        lines.append(f"    obstacles: *{anchor}")
        if dynamic:
            lines.append(f"    actors: *{anchor}a")
        return lines
    lines.append(f"    obstacles: &{anchor}")
    for x, y in barn.world_cylinders(np.load(folder / f"grid_{i}.npy")):
        lines.append(f"      - {{shape: cylinder, pos: [{x:.3f}, {y:.3f}], radius: {barn.CYLINDER_RADIUS}, "
                     f"height: {CYLINDER_HEIGHT}}}")
    if dynamic:
        lines.append(f"    actors: &{anchor}a")
        for m in movers(i):
            (ax, ay), (bx, by) = m["waypoints"]
            lines.append(f"      - {{radius: {barn.CYLINDER_RADIUS}, speed: {m['speed']:.4f}, "
                         f"waypoints: [[{ax:.3f}, {ay:.3f}], [{bx:.3f}, {by:.3f}]], mode: pingpong, "
                         f"height: {MOVER_HEIGHT}}}   # {m['direction']}")
    return lines


def make(folder: Path, out: Path, *, dynamic: bool, subset: tuple[int, ...] | None = FIRST_SET,
         rel: str = REL) -> int:
    """Write one scenario file (the worlds of ``subset``, or every world); returns the number of worlds.
    ``rel``: the BARN folder as the file names it (relative to the file)."""
    ids = worlds(folder, subset)
    timeout = barn.BarnMetric(1.0).timeout
    head = [f"# {'DynaBARN-style' if dynamic else 'BARN challenge'} scenarios, made by "
            "scripts/make_barn_challenge_scenarios.py from ../shared/extmaps/barn (SOURCES.md there).",
            "# As the-barn-challenge run.py runs them: start (-2.25, 3, 1.57), goal (-2.25, 13); no map (map_edit",
            "# blank: the padded 0.05 m map is all free); every Gazebo cylinder (containment U round the start, the",
            "# field) is an obstacle the lidar must find. metric: run.py's score = success x optimal / clip(time,",
            "# 2 optimal, 8 optimal); success = within 1 m of the goal before a collision and the timeout;",
            "# optimal = path_length / max_speed with the TurtleBot3 Burger's top speed 0.22 m/s (run.py: the",
            f"# Jackal's 2 m/s); timeout = run.py's 100 s x 2 / 0.22 = {timeout:.1f} s; path_length = run.py's",
            "# (start, path_N.npy cells at x = 0.15 r - 4.575, y = 0.15 c + 5.075, goal)."]
    if dynamic:
        head += ["# Moving cylinders as generate_dynamic_BARN.py makes them (2 to 5 per world, r 0.075 m, crossing",
                 "# x [-4.5, 0] x y [5, 9.5] in one of four directions at U(0.1, 1.0) m/s x 0.22 / 2), walking back",
                 f"# and forth (pingpong); seed {SEED} and the world index."]
    lines = head + ["scenarios:"]
    for i in ids:
        for planner in PLANNERS:
            lines += _scenario_lines(i, planner, folder, dynamic=dynamic, rel=rel)
    out.write_text("\n".join(lines) + "\n")
    return len(ids)


def score_table(results: Path) -> str:
    """Per-world challenge outcome, time, score (0.22 m/s) and run.py's own score (2 m/s, 100 s), and
    the means per planner, from batch rows."""
    rows = [json.loads(x) for x in results.read_text().splitlines()[1:] if x.strip()]
    num = lambda r: int(re.search(r"-(\d+)-", r["scenario_id"]).group(1))
    f = lambda v, d: "-" if v is None else f"{v:.{d}f}"
    own = lambda m: m.get("run_py") or {}
    out = ["| planner | world | sim status | challenge | time s | optimal s | score | run.py status | run.py score "
           "| collided with | replans |",
           "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in sorted(rows, key=lambda r: (r["planner"], num(r))):
        m = r.get("metric") or {}
        out.append(f"| {r['planner']} | {num(r)} | {r['status']} | {m.get('status', '-')} | {f(m.get('time_s'), 1)} | "
                   f"{f(m.get('optimal_time_s'), 1)} | {f(m.get('score', 0.0), 4)} | {own(m).get('status', '-')} | "
                   f"{f(own(m).get('score', 0.0), 4)} | {r.get('collided_with') or '-'} | {r.get('replans', '-')} |")
    out += ["", "| planner | worlds | challenge success | mean score (0.22 m/s) | run.py: success | run.py: mean score |",
            "|---|---|---|---|---|---|"]
    for p in sorted({r["planner"] for r in rows}):
        ms = [r.get("metric") or {} for r in rows if r["planner"] == p]
        out.append(f"| {p} | {len(ms)} | {sum(bool(m.get('success')) for m in ms)}/{len(ms)} | "
                   f"{statistics.fmean(m.get('score', 0.0) for m in ms):.4f} | "
                   f"{sum(bool(own(m).get('success')) for m in ms)}/{len(ms)} | "
                   f"{statistics.fmean(own(m).get('score', 0.0) for m in ms):.4f} |")
    out += ["", "A success scores optimal / clip(time, 2 optimal, 8 optimal). With the Burger's 0.22 m/s optimum "
            "its time is always under 2x that optimum, so that score is 1/2 for every arrival: it counts "
            "successes and cannot rank them. run.py's own score (the Jackal's 2 m/s optimum, 100 s timeout) puts "
            "the Burger's times between 2x and 8x, so it ranks how fast each arrival was (at most 1/2, at "
            "least 1/8 for an arrival within 8x)."]
    return "\n".join(out) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--barn", type=Path, default=BARN, help="BARN folder (default ../shared/extmaps/barn)")
    ap.add_argument("--score", type=Path, metavar="RESULTS", help="print the challenge scores of a batch JSONL")
    ap.add_argument("--markdown", type=Path, help="with --score: write the tables here too")
    ap.add_argument("--sweep", type=Path, metavar="OUT",
                    help="write the challenge set of EVERY world in the BARN folder here (the 252-world sweep)")
    a = ap.parse_args(argv)
    if a.sweep:
        a.sweep.parent.mkdir(parents=True, exist_ok=True)
        rel = os.path.relpath(a.barn.resolve(), a.sweep.resolve().parent)
        n = make(a.barn, a.sweep, dynamic=False, subset=None, rel=Path(rel).as_posix())
        print(f"wrote {a.sweep} ({n} worlds x {len(PLANNERS)} planners)")
        return 0
    if a.score:
        text = score_table(a.score)
        print(text)
        if a.markdown:
            a.markdown.write_text(text)
        return 0
    if not a.barn.is_dir():
        print(f"BARN folder {a.barn} is absent; nothing to do", file=sys.stderr)
        return 0
    for out, dynamic in ((OUT_CHALLENGE, False), (OUT_DYNABARN, True)):
        n = make(a.barn, out, dynamic=dynamic)
        print(f"wrote {out} ({n} worlds x {len(PLANNERS)} planners)")
    n = make_mapped(a.barn, OUT_MAPPED)
    print(f"wrote {OUT_MAPPED} ({n} worlds x {len(PLANNERS)} planners)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
