#!/usr/bin/env python3
"""The project's planners against the ROS C++ planners, same cost map, same cells, one run.

    python scripts/bench_vs_ros.py                    # AWS hospital + Nav2 warehouse, 2 rounds
    python scripts/bench_vs_ros.py --rounds 2 --repeat 5 --maps hospital
    python scripts/bench_vs_ros.py --maps willow       # willow_2010 (0.10 m): gpp's length against navfn's
    python scripts/bench_vs_ros.py --maps willow --unknown lethal   # its grey walls not entered, as its users plan

Builds ../shared/anchors/ros_planners with its build.sh into ~/.cache/gpp_sim/ros_planners
(skips with one line where g++ is missing), writes the project's cost map and the pairs in
the harness format, and alternates, round by round, the C++ harness (navfn as
NavfnROS::makePlan, global_planner defaults) and the project's gpp / navfn / global-planner
(warm: numba loaded before timing). Every timed call translates the cost map again on both
sides, as C++ ``makePlan`` does (``setCostmap`` on each call): the project's planners drop what
they derived from the cost map before each timed call (``Planner.forget_costmap``), since in
closed loop the global cost map changes every second. Each timing is the median of
``--repeat`` calls; per pair the median over rounds is kept.

Two sets of pairs per map (``--sets``): ``script``, the script's own random pairs
(``--pairs`` at ``--seed``, at least 40 m apart on the hospital and 35 m on the warehouse), and
``long``, another draw of long pairs (``--long-pairs`` at ``--long-seed``, at least 35 m apart
on both). Per set it prints the median, the spread (quartiles and range) and the worst pair of
gpp / C++ navfn time.

Printed per pair and as medians per map:
- time ratios: gpp / C++ navfn, navfn / C++ navfn, global-planner / C++ global_planner;
- length ratios: navfn / C++ navfn, global-planner / C++ global_planner, gpp / C++ navfn's
  full descent (the descent without the nx*4 limit, ``long_limit_len``);
- agreement (cells): every pose of one plan within this distance of the other plan and
  vice versa (navfn vs C++ navfn; global-planner vs C++ global_planner; both are ports, so
  0.00 is the expected value);
- truncation: whether each navfn stopped at the nx*4 step limit (C++ / project);
- cells settled and nanoseconds per settled cell (navfn / global-planner: buffer updates,
  counted by the ports, which do the same updates as the C++ code; gpp: expansions).

A pair where a planner finds no plan (ROS global_planner's gradient path can fail) prints
which side failed; its ratios are left out of the medians.

``--baseline REV`` also times the gpp of git revision REV (its ``gpp_sim`` exported with
``git archive`` into a temporary package), interleaved with today's gpp, and prints
today's / REV's planning time per pair (wall, and thread CPU time, which other jobs on a
loaded machine disturb much less) and whether the two plans are identical: how a kernel
change is shown to be faster in one run.
"""

from __future__ import annotations

import argparse
import importlib
import math
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path


ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from gpp_sim.map.costmap import LETHAL, NO_INFORMATION, Costmap, CostmapParams  # noqa: E402
from gpp_sim.world.scene import WorldParams, planning_costmap  # noqa: E402
from gpp_sim.errors import NoPathError  # noqa: E402
from gpp_sim.map.maps import OccupancyMap  # noqa: E402
from gpp_sim.planner import anchor, make_planner  # noqa: E402
from gpp_sim.planner.costs import traversal_cost  # noqa: E402
from gpp_sim.planner.params import HEURISTICS  # noqa: E402
from gpp_sim.planner.plan import traversal_cost_of_path  # noqa: E402
from gpp_sim.resources import extmaps_dir  # noqa: E402

MAPS = {"hospital": ("ros/aws_hospital/hospital.yaml", 40.0), "warehouse": ("ros/nav2_warehouse/warehouse.yaml", 35.0),
        "willow": ("ros/willow_2010/willow-2010-02-18-0.10.yaml", 35.0)}
#: the ``long`` set's distance (both maps)
LONG = 35.0
SETS = ("script", "long")
PROJECT = ("gpp", "navfn", "global-planner")
BASE = "gpp-base"
CPP = ("navfn", "gp-dijkstra")


def long_pairs(cm, n: int, seed: int, min_dist: float):
    """``n`` random pairs of free cell centres off the map's two outermost rows and columns
    (global_planner writes out of bounds for cells on the map edge), ``min_dist`` apart."""
    from bench_planner import long_pairs as pairs

    return pairs(cm, n, seed, min_dist, traversal_cost(cm.cost), margin=2)


def export_revision(rev: str, prog: str = "bench_vs_ros") -> Path:
    """A new temporary folder holding git revision ``rev``'s ``gpp_sim`` package."""
    folder = Path(tempfile.mkdtemp(prefix=f"{prog}_base_"))
    archive = folder / "src.tar"
    done = subprocess.run(["git", "-C", str(ROOT), "archive", "-o", str(archive), rev, "gpp_sim"],
                          capture_output=True, text=True)
    if done.returncode != 0:
        raise SystemExit(f"{prog}: --baseline {rev}: git archive failed: {done.stderr.strip()}")
    with tarfile.open(archive) as tar:
        tar.extractall(folder, filter="data")
    archive.unlink()
    return folder


def baseline_planner(rev: str):
    """gpp of git revision ``rev``: its ``gpp_sim`` package exported as ``gpp_sim_base``."""
    folder = export_revision(rev)
    (folder / "gpp_sim").rename(folder / "gpp_sim_base")
    sys.path.insert(0, str(folder))
    return importlib.import_module("gpp_sim_base.planner").make_planner("gpp")


def gpp_overrides(args) -> dict:
    """gpp's parameter overrides from ``--gpp-heuristic`` and ``--gpp NAME=VALUE ...``."""
    sys.path.insert(0, str(ROOT / "scripts"))
    from gpp_quality import overrides

    kw = {"heuristic": args.gpp_heuristic} if args.gpp_heuristic else {}
    kw.update(overrides(args.gpp))
    return kw


def timed_plan(planner, cm, s, g):
    """(plan, thread CPU seconds of the call)."""
    t0 = time.thread_time()
    plan = planner.plan(cm, s, g)
    return plan, time.thread_time() - t0


def settled(plan) -> int:
    d = plan.diagnostics
    return int(d.get("expanded_forward", 0) + d.get("expanded_backward", 0))


def forget(planner) -> None:
    """Drop the planner's cost-map caches (a baseline revision without ``forget_costmap``: by hand)."""
    if hasattr(planner, "forget_costmap"):
        planner.forget_costmap()
        return
    planner._cm = planner._grid = planner._dist = None
    planner._extra = {k: v for k, v in planner._extra.items() if k == "state"}


def run_map(name: str, args, binary: Path) -> list[dict]:
    rel, min_dist = MAPS[name]
    # the cost map `gpp-sim run` plans its first plan on (and `plan` and `bench`): both sides get its cells
    cm = planning_costmap(OccupancyMap.load(extmaps_dir() / rel), WorldParams(), CostmapParams())
    if args.unknown == "lethal":                # allow_unknown: false on every side, as cells
        cost = cm.cost.copy()
        cost[cost == NO_INFORMATION] = LETHAL
        cm = Costmap(cost, cm.frame, cm.params)
    planners = {n: make_planner(n) for n in PROJECT}
    if args.gpp_heuristic or args.gpp:
        planners["gpp"] = make_planner("gpp", **gpp_overrides(args))
    if args.baseline:
        planners[BASE] = baseline_planner(args.baseline)
    out = []
    for set_name in args.sets.split(","):
        if set_name == "script":
            pairs, dist = long_pairs(cm, args.pairs, args.seed, min_dist), min_dist
        else:
            pairs, dist = long_pairs(cm, args.long_pairs, args.long_seed, LONG), LONG
        out.append(run_set(name, set_name, cm, pairs, dist, planners, args, binary))
    return out


def run_set(name: str, set_name: str, cm, pairs, min_dist: float, planners, args, binary: Path) -> dict:
    folder = Path(tempfile.mkdtemp(prefix=f"bench_vs_ros_{name}_"))
    anchor.write_inputs(folder, cm, pairs)
    for p in planners.values():
        try:
            p.plan(cm, *pairs[0])                  # numba is warm at construction; this loads the rest
        except NoPathError:
            pass
    cpp_t = {c: [[] for _ in pairs] for c in CPP}
    proj_t = {n: [[] for _ in pairs] for n in planners}
    cpu_t = {n: [[] for _ in pairs] for n in planners}
    cpp_rows, plans = {}, {}
    for rnd in range(args.rounds):
        for row in anchor.run_harness(binary, folder, CPP, args.repeat):
            cpp_t[row.planner][row.pair].append(row.median_ms / 1e3)
            cpp_rows[(row.planner, row.pair)] = row
        for k, (s, g) in enumerate(pairs):
            for n, p in planners.items():
                times, cpu = [], []
                for _ in range(args.repeat):
                    forget(p)                      # the cost translation is timed, as in C++ makePlan
                    try:
                        plan, c = timed_plan(p, cm, s, g)
                    except NoPathError:
                        plan = None
                        break
                    times.append(plan.planning_time_s)
                    cpu.append(c)
                if plan is not None:
                    proj_t[n][k].append(statistics.median(times))
                    cpu_t[n][k].append(statistics.median(cpu))
                plans[(n, k)] = plan
    res = cm.frame.resolution
    limit = 4 * cm.frame.width
    cell_cost = traversal_cost(cm.cost)      # inf where the planners may not go (gpp's parameters)
    print(f"\n== {name}, set {set_name}: {cm.frame.width} x {cm.frame.height} cells at {res} m, {len(pairs)} pairs "
          f">= {min_dist} m, {args.rounds} rounds x {args.repeat} repeats, cost translation timed per call")
    hdr = ("pair", "Cnavfn ms", "Cgp ms", "gpp/Cn", "nf/Cn", "gp/Cgp", "Lnf/Cn", "Lgp/Cgp", "Lgpp/Cfull",
           "agr nf", "agr gp", "trunc C/P", "nf ns/cell", "Cn ns/cell", "gp ns/cell", "Cgp ns/cell",
           "gpp ns/cell")
    print(" ".join(f"{h:>11s}" for h in hdr))
    rows = []
    for k in range(len(pairs)):
        cn, cg = cpp_rows[("navfn", k)], cpp_rows[("gp-dijkstra", k)]
        tc = {c: statistics.median(cpp_t[c][k]) for c in CPP}
        pn, pg, pp = plans[("navfn", k)], plans[("global-planner", k)], plans[("gpp", k)]
        failed = [f"{n} ({'project' if plans[(n, k)] is None else 'C++'})" for n, ok in
                  (("navfn", cn.ok and pn is not None), ("global-planner", cg.ok and pg is not None))
                  if not ok] + (["gpp"] if pp is None else [])
        if failed:
            print(f"{k:>11d} no plan: {', '.join(failed)}; C++ global_planner {cg.extra.get('status')}")
            continue
        t = {n: statistics.median(proj_t[n][k]) for n in PROJECT}
        c_trunc = int(cn.extra.get("ros_steps", 0)) >= limit
        r = {
            "t_cnavfn": tc["navfn"], "gpp_t": t["gpp"] / tc["navfn"], "navfn_t": t["navfn"] / tc["navfn"],
            "gp_t": t["global-planner"] / tc["gp-dijkstra"],
            "navfn_L": pn.path_length_m / cn.length_m, "gp_L": pg.path_length_m / cg.length_m,
            # C++ navfn's descent without the step limit can fail (length 0): no ratio for that pair
            "gpp_L": pp.path_length_m / full if (full := float(cn.extra.get("long_limit_len", 0.0))) > 0 else math.nan,
            "navfn_agree": anchor.agreement_cells(pn.poses, cn.path, res),
            "gp_agree": anchor.agreement_cells(pg.poses, cg.path, res),
            "trunc": (c_trunc, bool(pn.diagnostics.get("truncated"))),
            "navfn_ns": t["navfn"] / max(settled(pn), 1) * 1e9, "cnavfn_ns": tc["navfn"] / max(settled(pn), 1) * 1e9,
            "gpp_ns": t["gpp"] / max(settled(pp), 1) * 1e9, "gp_ns": t["global-planner"] / max(settled(pg), 1) * 1e9,
            "cgp_ns": tc["gp-dijkstra"] / max(settled(pg), 1) * 1e9, "t_cgp": tc["gp-dijkstra"],
            "cpp_ok": (cn.ok, cg.ok), "pair": k,
            # C++ navfn's full descent can cut through a blocked cell (its interpolated gradient
            # crosses a corner): no length criterion against such a path
            "full_valid": cn.long_path is not None and len(cn.long_path) > 1
            and math.isfinite(traversal_cost_of_path(cn.long_path, cell_cost, cm.frame)),
        }
        rows.append(r)
        vals = (f"{k}", f"{tc['navfn'] * 1e3:.1f}", f"{tc['gp-dijkstra'] * 1e3:.1f}", f"{r['gpp_t']:.3f}",
                f"{r['navfn_t']:.3f}", f"{r['gp_t']:.3f}", f"{r['navfn_L']:.4f}", f"{r['gp_L']:.4f}",
                f"{r['gpp_L']:.4f}", f"{r['navfn_agree']:.2f}", f"{r['gp_agree']:.2f}",
                f"{'YN'[not c_trunc]}/{'YN'[not r['trunc'][1]]}", f"{r['navfn_ns']:.1f}", f"{r['cnavfn_ns']:.1f}",
                f"{r['gp_ns']:.1f}", f"{r['cgp_ns']:.1f}", f"{r['gpp_ns']:.1f}")
        print(" ".join(f"{v:>11s}" for v in vals))
    if not rows:
        print("no pair with plans on every side")
        return {"map": name, "set": set_name, "rows": rows, "median": {}}
    med = {key: _median(r[key] for r in rows) for key in
           ("t_cnavfn", "t_cgp", "gpp_t", "navfn_t", "gp_t", "navfn_L", "gp_L", "gpp_L", "navfn_agree", "gp_agree",
            "navfn_ns", "cnavfn_ns", "gp_ns", "cgp_ns", "gpp_ns")}
    vals = ("median", f"{med['t_cnavfn'] * 1e3:.1f}", f"{med['t_cgp'] * 1e3:.1f}", f"{med['gpp_t']:.3f}",
            f"{med['navfn_t']:.3f}", f"{med['gp_t']:.3f}", f"{med['navfn_L']:.4f}", f"{med['gp_L']:.4f}",
            f"{med['gpp_L']:.4f}", f"{med['navfn_agree']:.2f}", f"{med['gp_agree']:.2f}", "",
            f"{med['navfn_ns']:.1f}", f"{med['cnavfn_ns']:.1f}", f"{med['gp_ns']:.1f}", f"{med['cgp_ns']:.1f}",
            f"{med['gpp_ns']:.1f}")
    print(" ".join(f"{v:>11s}" for v in vals))
    worst = lambda key: _max(r[key] for r in rows)  # noqa: E731
    dev = lambda key: max(abs(r[key] - 1.0) for r in rows)  # noqa: E731
    same_trunc = sum(r["trunc"][0] == r["trunc"][1] for r in rows)
    print(f"max: gpp/Cnavfn time {worst('gpp_t'):.3f}; gpp length / C++ full descent {worst('gpp_L'):.4f}; "
          f"navfn agreement {worst('navfn_agree'):.2f} cells, |length - 1| {dev('navfn_L'):.4f}; "
          f"global-planner agreement {worst('gp_agree'):.2f} cells, |length - 1| {dev('gp_L'):.4f}, "
          f"time / C++ {min(r['gp_t'] for r in rows):.3f}-{worst('gp_t'):.3f}; "
          f"truncation agrees on {same_trunc}/{len(rows)} pairs ({sum(r['trunc'][0] for r in rows)} truncated by ROS)")
    if args.baseline:
        print_baseline(name, args.baseline, pairs, proj_t, cpu_t, plans)
    return {"map": name, "set": set_name, "rows": rows, "median": med}


def _finite(values) -> list[float]:
    """The values that are not nan (a pair whose C++ full descent failed has no length ratio)."""
    return [v for v in values if not math.isnan(v)]


def _median(values) -> float:
    v = _finite(values)
    return statistics.median(v) if v else math.nan


def _max(values) -> float:
    v = _finite(values)
    return max(v) if v else math.nan


def spread(values) -> str:
    """``median (quartiles q1-q3, range lo-hi)`` of a list of ratios."""
    v = sorted(values)
    q = statistics.quantiles(v, n=4) if len(v) > 1 else [v[0]] * 3
    return f"{statistics.median(v):.3f} (quartiles {q[0]:.3f}-{q[2]:.3f}, range {v[0]:.3f}-{v[-1]:.3f})"


def print_summary(results) -> None:
    """Per map and set: gpp / C++ navfn time (median, spread, worst pair) and gpp's worst length."""
    print("\n== gpp / C++ navfn, cost translation timed per call on both sides")
    for r in results:
        rows = r["rows"]
        if not rows:
            print(f"{r['map']:>9s} {r['set']:>6s}: no pair with plans on every side")
            continue
        t = [x["gpp_t"] for x in rows]
        k = max(range(len(rows)), key=lambda i: t[i])
        crossing = [f"{x['pair']} ({x['gpp_L']:.4f})" for x in rows if not x["full_valid"] and not math.isnan(x["gpp_L"])]
        print(f"{r['map']:>9s} {r['set']:>6s}: time {spread(t)}, worst pair {rows[k]['pair']} ({t[k]:.3f}); "
              f"length / C++ full descent max {_max(x['gpp_L'] for x in rows):.4f}, "
              f"{_max(x['gpp_L'] for x in rows if x['full_valid']):.4f} where that descent stays on passable cells"
              f"{'' if not crossing else ' (it crosses a blocked cell on pair ' + ', '.join(crossing) + ')'}; "
              f"C++ navfn median {r['median']['t_cnavfn'] * 1e3:.1f} ms")


def print_baseline(name, rev, pairs, proj_t, cpu_t, plans) -> None:
    """Today's gpp against gpp at ``rev``, same run: time ratios per pair and their median / range."""
    wall, cpu = [], []
    print(f"-- {name}: gpp / gpp at {rev} (planning time, same run)")
    print(" ".join(f"{h:>11s}" for h in ("pair", "wall", "cpu", "same plan")))
    for k in range(len(pairs)):
        w = statistics.median(proj_t["gpp"][k]) / statistics.median(proj_t[BASE][k])
        c = statistics.median(cpu_t["gpp"][k]) / statistics.median(cpu_t[BASE][k])
        a, b = plans[("gpp", k)], plans[(BASE, k)]
        same = a.poses.shape == b.poses.shape and bool((a.poses == b.poses).all()) and a.diagnostics == b.diagnostics
        wall.append(w)
        cpu.append(c)
        print(" ".join(f"{v:>11s}" for v in (f"{k}", f"{w:.3f}", f"{c:.3f}", "yes" if same else "no")))
    print(f"median wall {statistics.median(wall):.3f} ({min(wall):.3f}-{max(wall):.3f}), "
          f"cpu {statistics.median(cpu):.3f} ({min(cpu):.3f}-{max(cpu):.3f})")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--maps", default="hospital,warehouse")
    ap.add_argument("--pairs", type=int, default=10)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--baseline", metavar="REV", help="also time gpp at this git revision (same run)")
    ap.add_argument("--gpp-heuristic", choices=HEURISTICS, help="gpp's heuristic (default: PlannerParams'); "
                    "the gpp columns and --baseline's 'today' then use it")
    ap.add_argument("--gpp", nargs="*", default=[], metavar="NAME=VALUE",
                    help="further gpp parameter overrides (PlannerParams names), e.g. heuristic_weight=0.8")
    ap.add_argument("--sets", default="script,long", help="pair sets: script (--pairs at --seed), long")
    ap.add_argument("--long-pairs", type=int, default=10)
    ap.add_argument("--long-seed", type=int, default=2)
    ap.add_argument("--unknown", choices=("passable", "lethal"), default="passable",
                    help="unknown cells as Nav2's default planners take them (passable: allow_unknown true, "
                         "the default) or given to every planner as lethal (allow_unknown false on every side; "
                         "the setting the real-map suite runs willow_2010 with, whose walls are grey pixels)")
    args = ap.parse_args(argv)
    for option, names, known in (("--maps", args.maps, MAPS), ("--sets", args.sets, SETS)):
        for name in names.split(","):
            if name not in known:
                print(f"bench_vs_ros: {option}: unknown {option[2:-1]} {name!r}; use {', '.join(known)}",
                      file=sys.stderr)
                return 2
    gpp_overrides(args)                         # NAME=VALUE checked before anything is built
    reason = anchor.missing_reason()
    if reason:
        print(f"bench_vs_ros: skipped: {reason}")
        return 0
    binary = anchor.build_harness()
    print(f"harness: {binary}")
    results = []
    for name in args.maps.split(","):
        results += run_map(name, args, binary)
    print_summary(results)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
