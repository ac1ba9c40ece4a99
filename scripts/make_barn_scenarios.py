"""Make maps/barn_scenarios.yaml from the BARN worlds in ../shared/extmaps/barn, and score a sweep.

    python scripts/make_barn_scenarios.py                 # writes maps/barn_scenarios.yaml
    python scripts/make_barn_scenarios.py --score results.jsonl [--markdown OUT]

Start and goal are the two ends of each world's reference path ``path_N.npy``
(cells (row, col) of the 30 x 30 grid), converted with the frame of the rebuilt
grids (SOURCES.md): cell (r, c) has its centre at x = -4.425 + 0.15 r,
y = 5.175 + 0.15 c, which is also the frame of ``barn_N.yaml`` (origin
[-4.5, 5.1], 0.15 m cells). The path runs from column 0 to column 29, so the
robot drives along +y, as in the challenge; both yaws are +pi/2.

Why not the challenge's own (-2.25, 3) -> (-2.25, 13): those points lie outside
the 30 x 30 grid (y in [5.1, 9.6]), so they need the grid padded with free space,
i.e. a modified copy of every map. The path ends keep the shared maps as they
are (referenced, never copied), and the reference path is then exactly the
path between start and goal, so its length gives the optimal time without the
challenge's two extra straight legs to points outside the obstacle field.

BARN score per run: success x optimal_time / clip(actual_time, 2 optimal_time,
8 optimal_time), optimal_time = reference path length / 0.22 m/s (the Burger's
top speed), actual_time = the run's simulated time to arrival (``sim_time_s``).
"""

from __future__ import annotations

import argparse
import json
import math
import re
import statistics
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from gpp_sim.experiments.barn import FIRST_SET, barn_score  # noqa: E402,F401 - the challenge's formula, one copy in the package
BARN = (ROOT / ".." / "shared" / "extmaps" / "barn").resolve()
OUT = ROOT / "maps" / "barn_scenarios.yaml"
CELL = 0.15
X0, Y0 = -4.425, 5.175           # centre of grid cell (0, 0) in the world (and map) frame
MAX_SPEED = 0.22                 # TurtleBot3 Burger top speed, m/s
PLANNERS = ("gpp", "navfn")


def cell_to_world(r: int, c: int) -> tuple[float, float]:
    return X0 + CELL * r, Y0 + CELL * c


def reference_length(path: np.ndarray) -> float:
    """Length (m) of the 8-connected reference path through the cell centres."""
    d = np.diff(path.astype(np.float64), axis=0)
    return float(np.hypot(d[:, 0], d[:, 1]).sum() * CELL)


def worlds(barn: Path) -> list[int]:
    """The first ten shared worlds (gpp_sim.experiments.barn.FIRST_SET) that the folder holds."""
    ids = sorted(int(m.group(1)) for p in barn.glob("barn_*.yaml") if (m := re.fullmatch(r"barn_(\d+)\.yaml", p.name)))
    return [i for i in ids if (barn / f"path_{i}.npy").exists() and i in FIRST_SET]


def make(barn: Path, out: Path) -> int:
    lines = ["# BARN worlds (../shared/extmaps/barn, see SOURCES.md there), made by scripts/make_barn_scenarios.py.",
             "# Start and goal: the ends of each world's reference path path_N.npy, cell (r, c) -> ",
             "# (x, y) = (-4.425 + 0.15 r, 5.175 + 0.15 c); driving along +y (yaw pi/2).",
             "# optimal_length = reference path length (m); optimal time = optimal_length / 0.22 m/s.",
             "scenarios:"]
    rel = Path("..") / ".." / "shared" / "extmaps" / "barn"
    for i in worlds(barn):
        path = np.load(barn / f"path_{i}.npy")
        grid = np.load(barn / f"grid_{i}.npy")
        (r0, c0), (r1, c1) = path[0], path[-1]
        if grid[r0, c0] or grid[r1, c1]:
            raise SystemExit(f"world {i}: reference path ends on an obstacle cell")
        if c1 < c0:  # drive along +y as in the challenge
            (r0, c0), (r1, c1) = (r1, c1), (r0, c0)
        sx, sy = cell_to_world(int(r0), int(c0))
        gx, gy = cell_to_world(int(r1), int(c1))
        length = reference_length(path)
        for planner in PLANNERS:
            lines.append(f"  - id: barn-{i}-{planner}")
            lines.append(f"    map: {rel.as_posix()}/barn_{i}.yaml")
            lines.append(f"    start: [{sx:.4f}, {sy:.4f}, {math.pi / 2:.6f}]")
            lines.append(f"    goal: [{gx:.4f}, {gy:.4f}, {math.pi / 2:.6f}]")
            lines.append(f"    planner: {planner}")
            lines.append(f"    optimal_length: {length:.4f}")
    out.write_text("\n".join(lines) + "\n")
    return len(worlds(barn))


def score(results: Path, barn: Path) -> str:
    rows = [json.loads(x) for x in results.read_text().splitlines()[1:] if x.strip()]
    table = []
    for r in sorted(rows, key=lambda r: (r["planner"], int(re.search(r"barn_(\d+)", r["map"]).group(1)))):
        i = int(re.search(r"barn_(\d+)", r["map"]).group(1))
        length = reference_length(np.load(barn / f"path_{i}.npy"))
        opt = length / MAX_SPEED
        ok = r["status"] == "arrived"
        table.append((r["planner"], i, length, opt, r["status"], r.get("sim_time_s"), r.get("path_length_m"),
                      r.get("min_clearance_m"), barn_score(ok, r.get("sim_time_s"), opt)))
    out = ["| planner | world | ref. path m | optimal s | status | time s | plan m | min clearance m | score |",
           "|---|---|---|---|---|---|---|---|---|"]
    f = lambda v, d: "-" if v is None else f"{v:.{d}f}"
    for p, i, L, opt, st, t, plan, clear, sc in table:
        out.append(f"| {p} | {i} | {L:.2f} | {opt:.1f} | {st} | {f(t, 1)} | {f(plan, 2)} | {f(clear, 3)} | {sc:.3f} |")
    out.append("")
    out.append("| planner | worlds | success | mean score | mean time / optimal |")
    out.append("|---|---|---|---|---|")
    for p in sorted({t[0] for t in table}):
        ts = [t for t in table if t[0] == p]
        ratios = [t[5] / t[3] for t in ts if t[4] == "arrived" and t[5] is not None]
        out.append(f"| {p} | {len(ts)} | {sum(t[4] == 'arrived' for t in ts)}/{len(ts)} | "
                   f"{statistics.fmean(t[8] for t in ts):.3f} | "
                   f"{(statistics.fmean(ratios) if ratios else float('nan')):.2f} |")
    return "\n".join(out) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--barn", type=Path, default=BARN, help="BARN folder (default ../shared/extmaps/barn)")
    ap.add_argument("--out", type=Path, default=OUT, help="scenario YAML to write")
    ap.add_argument("--score", type=Path, metavar="RESULTS", help="score a batch results JSONL instead")
    ap.add_argument("--markdown", type=Path, help="with --score: write the tables here too")
    a = ap.parse_args(argv)
    if not a.barn.is_dir():
        print(f"BARN folder {a.barn} is absent; nothing to do", file=sys.stderr)
        return 0
    if a.score:
        text = score(a.score, a.barn)
        print(text)
        if a.markdown:
            a.markdown.write_text(text)
        return 0
    n = make(a.barn, a.out)
    print(f"wrote {a.out} ({n} worlds x {len(PLANNERS)} planners)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
