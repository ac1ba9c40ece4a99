"""Planner benchmark: the paper's Tables 2-5 (planning time PT, path size PS) plus path metrics.

Every planner named runs on every (start, goal) pair: one warm-up plan (numba
compilation, caches; its path is the one measured), then ``repeat`` timed plans
whose wall time (``time.perf_counter`` around ``planner.plan``) gives the median,
min and max PT. A timed plan skips the plan's own clearance measurement
(``clearance=False``): PT is the time spent making the path, as ``gpp-sim plan``'s
``planning_time_s`` is, and the clearance is one of the metrics below, measured apart
(timed with it, PT counted 2.5 ms of measuring on a 9 ms gpp plan of the AWS hospital's
40 m pairs, 1.4 ms on navfn's 22 ms: the longer the path, the more). Per row the path metrics are

- ``path_size`` (PS): number of poses (waypoints);
- ``path_length_m``: sum of the straight segments between poses;
- ``min_clearance_m``: smallest distance from the centre of a cell under the
  path to the centre of the nearest lethal cell (EDT computed once per cost
  map), over the poses (what ``gpp-sim plan`` reports) and points every quarter
  cell along the segments, so that sparse waypoints (wavefront) are judged
  along the straight lines between them;
- ``traversal_cost``: integral of ROS global_planner's traversal cost
  (``neutral_cost + cost_factor * c``, capped, the planners' own mapping) along
  the polyline, segment length counted in cells, sampled 4 times per cell, so it
  compares with the planners' potential; samples in cells a planner must never
  enter count at ``lethal_cost - 1`` and their length is ``blocked_length_m``;
- ``heading_change_rad_per_m``: sum of absolute heading changes between
  consecutive non-zero-length segments divided by the path length, and
  ``turns_over_45deg``: how many of those changes exceed 45 degrees;
- ``cells_expanded``: cells closed by the search (forward + backward);
- for rows with a published optimum (MovingAI ``.scen``): ``optimal_length``
  and ``length_ratio = path_length_m / optimal_length``.

A planner that fails on a pair gives a row with ``ok: false`` and the error; the
benchmark goes on. :func:`improvement` computes the paper's relative
improvement: the mean over pairs of ``(baseline - gpp) / baseline``.
"""

from __future__ import annotations

import math
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from contextlib import contextmanager
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator, Mapping, Sequence

import numpy as np

from ..map.costmap import LETHAL, NO_INFORMATION, Costmap, CostmapParams
from ..errors import ConfigError, GppSimError, NoPathError
from ..map.maps import OccupancyMap
from ..planner import PlannerParams, make_planner
from ..planner.costs import traversal_cost as cell_traversal_cost
from ..planner.plan import SAMPLES_PER_CELL, lethal_distance, min_clearance, segment_samples
from .scenarios import Scenario

DEFAULT_PLANNERS = ("gpp", "astar-pf", "relaxed-astar", "navfn", "global-planner", "wavefront")
REFERENCE = "gpp"
#: The paper's two evaluation phases (Tables 2 and 3): name, caption, planners. global-planner
#: (ROS global_planner defaults) is not in the paper: an extra row, outside the phases' headline.
PHASES = (
    ("phase1", "Phase 1: without smoothing (paper Table 2)", ("gpp", "astar-pf", "relaxed-astar")),
    ("phase2", "Phase 2: with smoothing (paper Tables 3-5)", ("gpp", "wavefront", "navfn")),
)
PAPER_LABELS = {
    "gpp": "Bidirectional A* + cost map + PF (proposed)",
    "astar-pf": "A* + cost map + PF",
    "relaxed-astar": "Relaxed A* (no cost map, no PF)",
    "navfn": "ROS default (navfn)",
    "global-planner": "ROS global_planner (defaults)",
    "wavefront": "Wavefront",
}
#: Published numbers on the AWS hospital map (paper Tables 2 and 3): PT s, PS waypoints.
PAPER_HOSPITAL = {
    "phase1": {"gpp": (0.101448, 1323), "astar-pf": (0.376148, 1391), "relaxed-astar": (2.789501, 1731)},
    "phase2": {"gpp": (0.065486, 2165), "wavefront": (0.103634, 2859), "navfn": (0.236587, 2928)},
}
SHARP_TURN_RAD = math.radians(45.0)
POINT_ROBOT = {"robot_radius": 0.0, "inflation_radius": 0.0}

#: ``factory(name, **overrides)``: a planner with ``plan(costmap, start, goal, *, clearance)``
#: (``clearance=False``: skip measuring the plan's clearance; the timed calls pass it)
PlannerFactory = Callable[..., Any]


# --------------------------------------------------------------------------- cost map context
@dataclass(frozen=True, eq=False)
class MapContext:
    """One cost map with what the metrics need, computed once: lethal distances, traversal costs."""

    path: str
    occupancy: OccupancyMap
    costmap: Costmap
    planner_params: PlannerParams
    lethal_dist: np.ndarray = field(repr=False)
    cell_cost: np.ndarray = field(repr=False)     # float64 [H, W], inf where a planner never enters

    @classmethod
    def build(cls, path: str, occupancy: OccupancyMap, costmap_params: CostmapParams,
              planner_params: PlannerParams, world_params=None, *, perception: bool = True) -> "MapContext":
        """The cost map ``gpp-sim run`` plans its first plan on (:func:`bench_costmap`)."""
        cm = bench_costmap(path, occupancy, costmap_params, world_params, perception=perception)
        return cls(path, occupancy, cm, planner_params, lethal_distance(cm.cost, cm.resolution),
                   cell_traversal_cost(cm.cost, planner_params))


def bench_costmap(path: str, occupancy: OccupancyMap, costmap_params: CostmapParams, world_params=None, *,
                  perception: bool = True) -> Costmap:
    """:func:`gpp_sim.world.scene.planning_costmap` of a ROS map (what ``run`` and ``plan`` plan on);
    a MovingAI ``.map`` keeps its own cells (a grid benchmark against published optimal lengths)."""
    if str(path).lower().endswith(".map"):
        return Costmap.from_occupancy(occupancy, costmap_params)
    from ..world.scene import WorldParams, planning_costmap

    return planning_costmap(occupancy, world_params or WorldParams(), costmap_params, perception=perception)


def world_settings(values: Mapping[str, Any], source: str):
    """(WorldParams, perception) from a flat parameter dict, as ``run`` reads them."""
    from ..world.scene import WorldParams

    perception = values.get("perception", True)
    if not isinstance(perception, bool):
        raise ConfigError(f"{source}: perception: expected true or false, got {perception!r}")
    return WorldParams.from_mapping(values, source=source), perception


def default_costmap_values(map_path: str) -> dict[str, Any]:
    """Cost map defaults: a point robot on MovingAI ``.map`` files, Nav2's defaults otherwise."""
    return dict(POINT_ROBOT) if str(map_path).lower().endswith(".map") else {}


def split_params(values: Mapping[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """Split a flat parameter dict into (cost map keys, planner keys); other keys are dropped."""
    cm_names = {f.name for f in fields(CostmapParams)}
    pl_names = {f.name for f in fields(PlannerParams)}
    return ({k: v for k, v in values.items() if k in cm_names},
            {k: v for k, v in values.items() if k in pl_names})


# --------------------------------------------------------------------------- metrics
def path_metrics(poses: np.ndarray, ctx: MapContext) -> dict[str, Any]:
    """Length, clearance, traversal cost and smoothness of one path (see module docstring)."""
    p = np.asarray(poses, dtype=np.float64)
    n = len(p)
    out: dict[str, Any] = {"path_size": int(n)}
    if n == 0:
        out.update(path_length_m=0.0, min_clearance_m=None, traversal_cost=0.0, blocked_length_m=0.0,
                   heading_change_rad=0.0, heading_change_rad_per_m=None, turns_over_45deg=0)
        return out
    frame = ctx.costmap.frame
    dx, dy = np.diff(p[:, 0]), np.diff(p[:, 1])
    seg = np.hypot(dx, dy)
    length = float(seg.sum())
    clear = path_clearance(p[:, :2], ctx.lethal_dist, frame)
    cost, blocked = integrated_cost(p[:, :2], ctx.cell_cost, frame,
                                    blocked_value=float(ctx.planner_params.lethal_cost - 1))
    turn_total, turns = heading_changes(p[:, :2], eps=1e-9 * frame.resolution)
    out.update(path_length_m=length,
               min_clearance_m=float(clear) if math.isfinite(clear) else None,
               traversal_cost=cost, blocked_length_m=blocked,
               heading_change_rad=turn_total,
               heading_change_rad_per_m=turn_total / length if length > 0 else None,
               turns_over_45deg=turns)
    return out


def integrated_cost(xy: np.ndarray, cell_cost: np.ndarray, frame, *, blocked_value: float,
                    samples_per_cell: int = SAMPLES_PER_CELL) -> tuple[float, float]:
    """(sum of piece length in cells x traversal cost of the cell under its midpoint,
    metres of path in cells a planner never enters, which count at ``blocked_value``)."""
    if len(xy) < 2:
        return 0.0, 0.0
    rows, cols, piece = segment_samples(xy, frame, samples_per_cell=samples_per_cell)
    c = cell_cost[rows, cols]
    bad = ~np.isfinite(c)
    c = np.where(bad, blocked_value, c)
    return float((c * piece).sum()), float(piece[bad].sum() * frame.resolution)


def path_clearance(xy: np.ndarray, lethal_dist: np.ndarray, frame) -> float:
    """Smallest lethal distance of the cells under the poses and under points every quarter
    cell along the segments (so sparse waypoint paths are judged along their segments)."""
    best = min_clearance(xy, lethal_dist, frame)
    if len(xy) >= 2:
        rows, cols, _ = segment_samples(xy, frame)
        best = min(best, float(lethal_dist[rows, cols].min()))
    return best


def heading_changes(xy: np.ndarray, *, eps: float = 1e-12) -> tuple[float, int]:
    """(sum of |heading change| in radians, count of changes > 45 deg) along a polyline.

    Segments shorter than ``eps`` have no heading and are skipped, so repeated
    poses do not count as turns; each change is wrapped to [-pi, pi].
    """
    d = np.diff(np.asarray(xy, dtype=np.float64)[:, :2], axis=0)
    keep = np.hypot(d[:, 0], d[:, 1]) > eps
    h = np.arctan2(d[keep, 1], d[keep, 0])
    if h.size < 2:
        return 0.0, 0
    dh = np.abs((np.diff(h) + math.pi) % (2 * math.pi) - math.pi)
    return float(dh.sum()), int(np.count_nonzero(dh > SHARP_TURN_RAD + 1e-9))


def cells_expanded(plan: Any) -> int | None:
    """Cells closed by the search, from the plan's diagnostics (forward + backward)."""
    d = getattr(plan, "diagnostics", None) or {}
    keys = [k for k in ("expanded_forward", "expanded_backward") if d.get(k) is not None]
    if keys:
        return int(sum(int(d[k]) for k in keys))
    v = d.get("cells_expanded", d.get("expanded"))
    return None if v is None else int(v)


# --------------------------------------------------------------------------- one row
def _timing(samples: Sequence[float] | None) -> dict[str, Any]:
    if not samples:
        return {"median": None, "min": None, "max": None, "samples": []}
    return {"median": float(statistics.median(samples)), "min": float(min(samples)),
            "max": float(max(samples)), "samples": [float(s) for s in samples]}


def run_row(planner: Any, name: str, ctx: MapContext, scenario: Scenario, pair: int, *, repeat: int) -> dict[str, Any]:
    """Warm-up plan + ``repeat`` timed plans of one planner on one pair; never raises GppSimError."""
    row: dict[str, Any] = {"planner": name, "pair": pair, "scenario_id": scenario.id, "map": ctx.path,
                           "start": list(scenario.start), "goal": list(scenario.goal), "ok": False, "error": None,
                           "error_type": None, "repeat": repeat}
    times: list[float] = []
    poses = None
    plan = None
    try:
        plan = planner.plan(ctx.costmap, start=scenario.start, goal=scenario.goal)
        if getattr(plan, "ok", True) is False:     # a planner that reports failure instead of raising
            raise NoPathError(getattr(plan, "error", None) or f"{name}: planning failed")
        poses = np.asarray(plan.poses, dtype=np.float64)
        for _ in range(repeat):
            t0 = time.perf_counter()
            planner.plan(ctx.costmap, start=scenario.start, goal=scenario.goal, clearance=False)
            times.append(time.perf_counter() - t0)
    except GppSimError as exc:
        row.update(error=str(exc), error_type=type(exc).__name__)
    except Exception as exc:  # noqa: BLE001 - a planner bug is one failed row, not an aborted benchmark
        row.update(error=f"internal error: {type(exc).__name__}: {exc}", error_type=type(exc).__name__)
    row["planning_time_s"] = _timing(times if row["error"] is None else None)
    ok = row["error"] is None
    metrics = path_metrics(poses, ctx) if ok else {}
    for key in ("path_size", "path_length_m", "min_clearance_m", "traversal_cost", "blocked_length_m",
                "heading_change_rad", "heading_change_rad_per_m", "turns_over_45deg"):
        row[key] = metrics.get(key)
    row["cells_expanded"] = cells_expanded(plan) if ok else None
    row["optimal_length"] = scenario.optimal_length
    row["length_ratio"] = (metrics["path_length_m"] / scenario.optimal_length
                           if ok and scenario.optimal_length else None)
    row["ok"] = ok
    row["_poses"] = poses if ok else None      # kept in memory for the figure, dropped from JSON
    return row


# --------------------------------------------------------------------------- whole benchmark
@dataclass(eq=False)
class BenchResult:
    """The JSON document (``doc``) plus in-memory paths and cost maps for the figure."""

    doc: dict[str, Any]
    paths: dict[tuple[str, int], np.ndarray]
    contexts: dict[str, MapContext]
    scenarios: list[Scenario]


def machine_info() -> dict[str, Any]:
    return {"platform": platform.platform(), "python": platform.python_version(),
            "processor": platform.processor() or platform.machine(), "cpu_count": os.cpu_count()}


def check_scenarios_on_maps(scenarios: Iterable[Scenario], maps: Mapping[str, OccupancyMap], *,
                            source: str) -> None:
    """Refuse pairs whose start or goal cell is off their map (ConfigError, exit 2)."""
    for s in scenarios:
        occ = maps[s.map]
        for what, pose in (("start", s.start), ("goal", s.goal)):
            r, c = occ.world_to_cell(pose[0], pose[1])
            if not occ.frame.contains(r, c):
                f = occ.frame
                raise ConfigError(
                    f"{source}: scenario {s.id!r}: {what} ({pose[0]:g}, {pose[1]:g}) lies outside the map "
                    f"{s.map} (x in [{f.origin_x:g}, {f.origin_x + f.size_m[0]:g}), "
                    f"y in [{f.origin_y:g}, {f.origin_y + f.size_m[1]:g}))")


def run_benchmark(scenarios: Sequence[Scenario], *, planners: Sequence[str] = DEFAULT_PLANNERS, repeat: int = 5,
                  params: Mapping[str, Any] | None = None, maps: Mapping[str, OccupancyMap] | None = None,
                  factory: PlannerFactory = make_planner, source: str = "scenarios",
                  on_row: Callable[[dict[str, Any]], None] | None = None) -> BenchResult:
    """Run every planner on every scenario; return the bench document (DESIGN.md keys).

    ``params``: flat parameter dict (cost map and planner keys, Nav2 names) applied to
    every pair, under each scenario's own ``params``. ``maps``: already loaded maps by
    path (others are loaded). ``factory(name, **planner_overrides)`` builds planners.
    """
    if repeat < 1:
        raise ConfigError(f"--repeat must be >= 1, got {repeat}")
    if not planners:
        raise ConfigError("no planners given")
    if len(set(planners)) != len(planners):
        raise ConfigError(f"planner listed twice in {','.join(planners)}")
    if not scenarios:
        raise ConfigError(f"{source}: no scenarios to run")
    params = dict(params or {})
    base_cm, base_pl = split_params(params)
    for name in planners:                         # unknown names / bad overrides fail before any work
        factory(name, **base_pl)
    loaded: dict[str, OccupancyMap] = dict(maps or {})
    for s in scenarios:
        if s.map not in loaded:
            loaded[s.map] = OccupancyMap.load(s.map)
    check_scenarios_on_maps(scenarios, loaded, source=source)

    contexts: dict[tuple, MapContext] = {}
    instances: dict[tuple, Any] = {}
    rows: list[dict[str, Any]] = []
    paths: dict[tuple[str, int], np.ndarray] = {}
    t_start = time.perf_counter()
    for pair, s in enumerate(scenarios):
        sc_cm, sc_pl = split_params(s.params)
        cm_values = {**default_costmap_values(s.map), **base_cm, **sc_cm}
        pl_values = {**base_pl, **sc_pl}
        ckey = (s.map, tuple(sorted((k, repr(v)) for k, v in {**params, **s.params, **cm_values}.items()
                                 if k not in pl_values)),
                tuple(sorted((k, repr(v)) for k, v in pl_values.items())))
        ctx = contexts.get(ckey)
        if ctx is None:
            cmp = CostmapParams.from_mapping(cm_values, source=f"{source}: parameters for {s.map}")
            plp = PlannerParams.from_mapping(pl_values, source=f"{source}: planner parameters")
            wp, perception = world_settings({**params, **s.params}, f"{source}: parameters for {s.map}")
            ctx = contexts[ckey] = MapContext.build(s.map, loaded[s.map], cmp, plp, wp, perception=perception)
        for name in planners:
            pkey = (name, ckey[2])
            planner = instances.get(pkey)
            if planner is None:
                planner = instances[pkey] = factory(name, **pl_values)
            row = run_row(planner, name, ctx, s, pair, repeat=repeat)
            poses = row.pop("_poses")
            if poses is not None:
                paths[(name, pair)] = poses
            rows.append(row)
            if on_row is not None:
                on_row(row)
    wall = time.perf_counter() - t_start
    map_paths = list(dict.fromkeys(s.map for s in scenarios))
    doc = {
        "map": map_paths[0] if len(map_paths) == 1 else map_paths,
        "maps": map_paths,
        "planners": list(planners),
        "repeat": repeat,
        "warmup": 1,
        "pairs": len(scenarios),
        "scenarios": [s.to_json() for s in scenarios],
        "params": {k: (list(v) if isinstance(v, tuple) else v) for k, v in params.items()},
        "costmap_params": {ctx.path: _params_dict(ctx.costmap.params) for ctx in contexts.values()},
        "machine": machine_info(),
        "wall_time_s": wall,
        "results": rows,
        "summary": summarize(rows, planners),
        "improvement": improvement(rows, planners),
        "improvement_rule": "mean over pairs where both succeed of (baseline - gpp) / baseline, in percent; "
                            "PT per pair is the median over the repeats",
    }
    by_path = {ctx.path: ctx for ctx in contexts.values()}
    return BenchResult(doc, paths, by_path, list(scenarios))


def _params_dict(p: CostmapParams) -> dict[str, Any]:
    out = {}
    for f in fields(p):
        v = getattr(p, f.name)
        out[f.name] = [list(x) for x in v] if f.name == "footprint" and v is not None else v
    return out


def _mean(values: Iterable[float | None]) -> float | None:
    v = [float(x) for x in values if x is not None]
    return float(sum(v) / len(v)) if v else None


def summarize(rows: Sequence[Mapping[str, Any]], planners: Sequence[str]) -> dict[str, dict[str, Any]]:
    """Per planner: PT median over the pairs' medians, PS / length means, success rate and more."""
    out = {}
    for name in planners:
        mine = [r for r in rows if r["planner"] == name]
        ok = [r for r in mine if r["ok"]]
        pts = [r["planning_time_s"]["median"] for r in ok]
        clear = [r["min_clearance_m"] for r in ok if r["min_clearance_m"] is not None]
        out[name] = {
            "pairs": len(mine),
            "ok": len(ok),
            "success_rate": len(ok) / len(mine) if mine else None,
            "pt_median_s": float(statistics.median(pts)) if pts else None,
            "pt_mean_s": _mean(pts),
            "ps_mean": _mean(r["path_size"] for r in ok),
            "length_mean_m": _mean(r["path_length_m"] for r in ok),
            "min_clearance_m": min(clear) if clear else None,
            "clearance_mean_m": _mean(clear),
            "traversal_cost_mean": _mean(r["traversal_cost"] for r in ok),
            "heading_change_rad_per_m_mean": _mean(r["heading_change_rad_per_m"] for r in ok),
            "turns_over_45deg_mean": _mean(r["turns_over_45deg"] for r in ok),
            "cells_expanded_mean": _mean(r["cells_expanded"] for r in ok),
            "length_ratio_mean": _mean(r["length_ratio"] for r in ok),
        }
    return out


def relative_improvement(reference: Sequence[float], baseline: Sequence[float]) -> float:
    """The paper's rule: mean of (baseline - reference) / baseline, in percent."""
    terms = [(b - r) / b for r, b in zip(reference, baseline) if b]
    return 100.0 * sum(terms) / len(terms) if terms else math.nan


def improvement(rows: Sequence[Mapping[str, Any]], planners: Sequence[str], *,
                reference: str = REFERENCE) -> dict[str, Any]:
    """Relative improvement of ``reference`` over every other planner, in percent, per-pair mean
    over the pairs where both succeeded; plus each phase's mean over its baselines' terms (the
    paper's headline 60.3 % / 9.0 % is this mean over environments x {wavefront, ROS default})."""
    if reference not in planners:
        return {}
    by = {(r["planner"], r["pair"]): r for r in rows if r["ok"]}
    pairs = sorted({r["pair"] for r in rows})
    out: dict[str, Any] = {"reference": reference, "baselines": {}, "phases": {}}
    terms: dict[str, tuple[list[float], list[float]]] = {}
    for base in planners:
        if base == reference:
            continue
        pt, ps, g_t, b_t = [], [], [], []
        for k in pairs:
            g, b = by.get((reference, k)), by.get((base, k))
            if g is None or b is None:
                continue
            bt, gt = b["planning_time_s"]["median"], g["planning_time_s"]["median"]
            g_t.append(gt)
            b_t.append(bt)
            if bt:
                pt.append((bt - gt) / bt)
            if b["path_size"]:
                ps.append((b["path_size"] - g["path_size"]) / b["path_size"])
        terms[base] = (pt, ps)
        b_med = statistics.median(b_t) if b_t else 0.0
        out["baselines"][base] = {
            "pairs": len(g_t), "pt_percent": 100 * _mean(pt) if pt else None,
            "ps_percent": 100 * _mean(ps) if ps else None,
            # a robust companion (not the paper's rule): 1 - median(gpp PT) / median(baseline PT)
            "pt_percent_of_medians": 100 * (1 - statistics.median(g_t) / b_med) if b_med else None}
    for key, _, members in PHASES:
        bases = [b for b in members if b != reference and b in terms]
        pt = [t for b in bases for t in terms[b][0]]
        ps = [t for b in bases for t in terms[b][1]]
        if bases:
            out["phases"][key] = {"baselines": bases, "terms": len(pt),
                                  "pt_percent": 100 * _mean(pt) if pt else None,
                                  "ps_percent": 100 * _mean(ps) if ps else None}
    return out


# --------------------------------------------------------------------------- reports
def fmt(value: Any, digits: int) -> str:
    """Table cell text: ``-`` for missing values, fixed decimals for floats."""
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float) and not math.isfinite(value):
        return "-"
    return f"{value:.{digits}f}"


ROW_COLUMNS = (  # header, row key (or callable), decimals
    ("PT median (s)", lambda r: r["planning_time_s"]["median"], 6),
    ("PT min (s)", lambda r: r["planning_time_s"]["min"], 6),
    ("PT max (s)", lambda r: r["planning_time_s"]["max"], 6),
    ("PS (waypoints)", "path_size", 0),
    ("Length (m)", "path_length_m", 3),
    ("Optimal (m)", "optimal_length", 3),
    ("Ratio", "length_ratio", 4),
    ("Clearance (m)", "min_clearance_m", 3),
    ("Traversal cost", "traversal_cost", 1),
    ("Heading change (rad/m)", "heading_change_rad_per_m", 3),
    ("Turns > 45 deg", "turns_over_45deg", 0),
    ("Cells expanded", "cells_expanded", 0),
    ("ok", "ok", 0),
)
SUMMARY_COLUMNS = (
    ("PT median (s)", "pt_median_s", 6),
    ("PS mean (waypoints)", "ps_mean", 1),
    ("Length mean (m)", "length_mean_m", 3),
    ("Length ratio mean", "length_ratio_mean", 4),
    ("Min clearance (m)", "min_clearance_m", 3),
    ("Traversal cost mean", "traversal_cost_mean", 1),
    ("Heading change mean (rad/m)", "heading_change_rad_per_m_mean", 3),
    ("Turns > 45 deg mean", "turns_over_45deg_mean", 2),
    ("Cells expanded mean", "cells_expanded_mean", 0),
    ("Success rate", "success_rate", 3),
)


def _cell(row: Mapping[str, Any], key, digits: int) -> str:
    v = key(row) if callable(key) else row.get(key)
    return fmt(v, digits)


def _table(header: Sequence[str], lines: Iterable[Sequence[str]]) -> list[str]:
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    out += ["| " + " | ".join(line) + " |" for line in lines]
    return out


def to_markdown(doc: Mapping[str, Any], *, command: str | None = None) -> str:
    """The paper's two phase tables (summary + per pair) and the relative improvements."""
    planners = list(doc["planners"])
    rows = doc["results"]
    has_opt = any(r.get("optimal_length") for r in rows)
    row_cols = [c for c in ROW_COLUMNS if has_opt or c[1] not in ("optimal_length", "length_ratio")]
    sum_cols = [c for c in SUMMARY_COLUMNS if has_opt or c[1] != "length_ratio_mean"]
    m = doc["machine"]
    maps = ", ".join(f"`{p}`" for p in doc["maps"])
    lines = [f"# Planner benchmark: {maps}", ""]
    if command:
        lines += ["Command:", "", "```", command, "```", ""]
    lines += [f"{doc['pairs']} pairs x {len(planners)} planners x {doc['repeat']} timed repeats after 1 warm-up; "
              f"PT = wall time of `plan()`, median over the repeats. Machine: {m['processor']}, "
              f"{m['cpu_count']} CPUs, {m['platform']}, Python {m['python']}. "
              f"Benchmark wall time {doc['wall_time_s']:.1f} s.", ""]
    groups = [(key, title, [p for p in members if p in planners]) for key, title, members in PHASES]
    rest = [p for p in planners if not any(p in g[2] for g in groups)]
    if rest:
        groups.append(("other", "Other planners", rest))
    imp = doc.get("improvement") or {}
    for key, title, members in groups:
        if not members:
            continue
        lines += [f"## {title}", "", "Summary over all pairs (PT: median of the per-pair medians; means over "
                  "successful pairs):", ""]
        lines += _table(["Planner"] + [h for h, _, _ in sum_cols],
                        ([p] + [_cell(doc["summary"][p], k, d) for _, k, d in sum_cols] for p in members))
        lines += ["", "Per pair:", ""]
        sel = sorted((r for r in rows if r["planner"] in members),
                     key=lambda r: (r["pair"], members.index(r["planner"])))
        lines += _table(["Pair", "Planner"] + [h for h, _, _ in row_cols],
                        ([str(r["pair"]), r["planner"]] + [_cell(r, k, d) for _, k, d in row_cols] for r in sel))
        failed = [r for r in sel if not r["ok"]]
        if failed:
            lines += ["", "Failures:", ""] + [f"- pair {r['pair']} {r['planner']}: {r['error']}" for r in failed]
        bases = [b for b in members if b != imp.get("reference") and b in imp.get("baselines", {})]
        if bases:
            lines += ["", "Relative improvement of gpp (mean over pairs where both succeed of "
                      "(baseline - gpp) / baseline; positive = gpp better):", ""]
            lines += _table(["Baseline", "Pairs", "PT improvement (%)", "PS improvement (%)",
                             "PT, 1 - median ratio (%)"],
                            ([b, str(imp["baselines"][b]["pairs"]), fmt(imp["baselines"][b]["pt_percent"], 1),
                              _ps_text(b, imp["baselines"][b]["ps_percent"], unit=""),
                              fmt(imp["baselines"][b].get("pt_percent_of_medians"), 1)] for b in bases))
            lines += ["", "(The last column, 1 - median gpp PT / median baseline PT over the same pairs, is not "
                      "the paper's rule; it is less sensitive to pairs where the baseline is very fast.)"]
            ph = imp.get("phases", {}).get(key)
            if ph and len(ph["baselines"]) > 1:
                lines += ["", f"Mean over the {ph['terms']} (pair, baseline) terms of this phase: "
                          f"PT {fmt(ph['pt_percent'], 1)} %, PS {fmt(ph['ps_percent'], 1)} %."]
        lines.append("")
    return "\n".join(lines)


#: planners whose poses are waypoints of straight segments, not a pose per cell: PS not comparable
WAYPOINT_PLANNERS = frozenset({"wavefront"})


def _ps_text(baseline: str, percent, *, unit: str = " %") -> str:
    if baseline in WAYPOINT_PLANNERS:
        return "n/a (its poses are segment waypoints, not comparable)"
    return f"{fmt(percent, 1)}{unit}"


def text_summary(doc: Mapping[str, Any]) -> str:
    """A short plain-text table for the terminal."""
    head = f"{'planner':<14} {'PT median s':>12} {'PS mean':>9} {'length m':>9} {'clear m':>8} {'success':>8}"
    out = [head]
    for p in doc["planners"]:
        s = doc["summary"][p]
        out.append(f"{p:<14} {fmt(s['pt_median_s'], 6):>12} {fmt(s['ps_mean'], 1):>9} "
                   f"{fmt(s['length_mean_m'], 3):>9} {fmt(s['min_clearance_m'], 3):>8} "
                   f"{s['ok']:>3}/{s['pairs']:<4}")
    imp = doc.get("improvement") or {}
    for b, v in imp.get("baselines", {}).items():
        out.append(f"gpp vs {b}: PT {fmt(v['pt_percent'], 1)} %, PS {_ps_text(b, v['ps_percent'])} "
                   f"(mean over {v['pairs']} pairs of (baseline - gpp) / baseline)")
    out.append(f"wall time {doc['wall_time_s']:.1f} s")
    return "\n".join(out)


def _cost_image(cost: np.ndarray) -> np.ndarray:
    """RGB image of a cost map: lethal black, inscribed dark grey, inflation ramp, unknown blue-grey."""
    c = cost.astype(np.float64)
    grey = 1.0 - 0.55 * np.clip(c, 0, 252) / 252.0
    img = np.stack([grey, grey, grey], axis=-1)
    img[cost == 253] = (0.35, 0.35, 0.35)
    img[cost == LETHAL] = (0.0, 0.0, 0.0)
    img[cost == NO_INFORMATION] = (0.72, 0.78, 0.86)
    return img


PLANNER_COLOURS = {"gpp": "#d62728", "astar-pf": "#1f77b4", "relaxed-astar": "#2ca02c", "navfn": "#9467bd",
                   "global-planner": "#8c564b", "wavefront": "#ff7f0e"}


def plot_paths(result: BenchResult, out: str | os.PathLike, *, title: str | None = None) -> Path:
    """Every planner's paths over the cost map, one panel per map, one legend entry per planner."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    doc = result.doc
    maps = doc["maps"]
    panels = []
    for mp in maps:
        ctx = result.contexts[mp]
        f = ctx.costmap.frame
        panels.append((mp, ctx, (f.origin_x, f.origin_x + f.size_m[0], f.origin_y, f.origin_y + f.size_m[1])))
    aspect = max((e[3] - e[2]) / max(e[1] - e[0], 1e-9) for _, _, e in panels)
    panel_w = 6.0 if aspect >= 1.0 else 11.0            # wide maps get a wide panel
    ncols = min(2, len(panels))
    nrows = math.ceil(len(panels) / ncols)
    w = panel_w * ncols
    h = float(np.clip(panel_w * aspect, 3.0, 14.0)) * nrows
    fig, grid = plt.subplots(nrows, ncols, figsize=(w, h + 0.8), squeeze=False)
    axes = [list(grid.ravel()[:len(panels)])]
    for extra in grid.ravel()[len(panels):]:
        extra.set_axis_off()
    fallback = iter(plt.rcParams["axes.prop_cycle"].by_key()["color"])
    colours = {p: PLANNER_COLOURS.get(p) or next(fallback) for p in doc["planners"]}
    for ax, (mp, ctx, extent) in zip(axes[0], panels):
        ax.imshow(_cost_image(ctx.costmap.cost), origin="lower", extent=extent, interpolation="nearest")
        labelled: set[str] = set()
        for pair, s in enumerate(result.scenarios):
            if s.map != mp:
                continue
            for name in doc["planners"]:
                poses = result.paths.get((name, pair))
                if poses is None or len(poses) == 0:
                    continue
                label = None if name in labelled else f"{name}: {PAPER_LABELS.get(name, name)}"
                labelled.add(name)
                ax.plot(poses[:, 0], poses[:, 1], color=colours[name], lw=1.3, alpha=0.9, label=label)
            ax.plot(*s.start[:2], "o", ms=5, mfc="#2ca02c", mec="k", mew=0.5)
            ax.plot(*s.goal[:2], "*", ms=8, mfc="#ffdd00", mec="k", mew=0.5)
        ax.set_title(Path(mp).name if len(panels) > 1 or title is None else title, fontsize=10)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_aspect("equal")
    handles, labels = [], []
    for ax in axes[0]:
        for hnd, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in labels:
                handles.append(hnd)
                labels.append(lab)
    from matplotlib.lines import Line2D

    handles += [Line2D([], [], ls="", marker="o", mfc="#2ca02c", mec="k", label="start"),
                Line2D([], [], ls="", marker="*", ms=9, mfc="#ffdd00", mec="k", label="goal")]
    labels += ["start", "goal"]
    ncol = 2 if len(panels) == 1 else min(4, len(labels))
    rows_needed = math.ceil(len(labels) / ncol)
    legend_h = 0.2 * rows_needed + 0.1
    fig.set_size_inches(w, h + legend_h + 0.6)
    fig.legend(handles, labels, loc="lower center", ncol=ncol, fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, legend_h / (h + legend_h + 0.6), 1, 1))
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=130)
    plt.close(fig)
    return out


def json_ready(doc: Mapping[str, Any]) -> dict[str, Any]:
    """A copy with non-finite floats turned into None (JSON has no inf / nan)."""
    def clean(v):
        if isinstance(v, float):
            return v if math.isfinite(v) else None
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [clean(x) for x in v]
        if isinstance(v, (np.integer,)):
            return int(v)
        if isinstance(v, (np.floating,)):
            return clean(float(v))
        return v
    return clean(dict(doc))


#: Prepended to a child's code by :func:`run_in_checkout`: an editable install's import finder
#: would answer for a package the checkout lacks (``gpp_sim.nav`` in a commit from before it).
_OWN_MODULES_ONLY = ('import sys\n'
                     'sys.meta_path[:] = [f for f in sys.meta_path\n'
                     '                    if "_EditableFinder" not in getattr(f, "__name__", type(f).__name__)]\n')


def run_in_checkout(checkout: Path | str, code: str, *args: str) -> str:
    """Run Python ``code`` (with ``args`` in ``sys.argv``) in a fresh process on the modules of
    ``checkout`` only, from its folder; its standard output. A failing child raises
    ``subprocess.CalledProcessError``."""
    env = {**os.environ, "PYTHONPATH": str(checkout)}
    return subprocess.run([sys.executable, "-c", _OWN_MODULES_ONLY + code, *args], env=env, capture_output=True,
                          text=True, cwd=str(checkout), check=True).stdout


@contextmanager
def git_checkout(root: Path | str, rev: str) -> Iterator[Path]:
    """A detached git worktree of revision ``rev`` of the repository at ``root``, in a temporary
    folder with ``../shared`` beside it as the repository has it (the benchmarks' baseline
    commits run there); removed afterwards."""
    root = Path(root)
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(tmp) / "baseline"
        subprocess.run(["git", "-C", str(root), "worktree", "add", "--detach", str(base), rev],
                       check=True, capture_output=True)
        try:
            (Path(tmp) / "shared").symlink_to(root.parent / "shared")
            yield base
        finally:
            subprocess.run(["git", "-C", str(root), "worktree", "remove", "--force", str(base)], capture_output=True)
