"""``gpp-sim bench``: planning time, path size and path metrics of several planners on many pairs.

Pairs come from a scenario YAML, a MovingAI ``.scen`` file, or ``--pairs N --seed S``
(reproducible random pairs). Reports: ``--json`` (``-`` = stdout, nothing else
printed), ``--markdown`` (the paper's phase tables), ``--png`` (all paths over the
cost map). A progress bar is shown on a terminal.
"""

from __future__ import annotations

import dataclasses
import json
import shlex
import sys
from pathlib import Path

from ..experiments.bench import (DEFAULT_PLANNERS, bench_costmap, default_costmap_values, json_ready, plot_paths,
                                 run_benchmark, split_params, text_summary, to_markdown, world_settings)
from ..nav.param_tree import flat_values
from ..map.costmap import CostmapParams
from ..errors import ConfigError
from ..map.maps import OccupancyMap
from ..planner import PlannerParams, make_planner
from ..resources import resolve_map
from ..experiments.scenarios import Scenario, load_movingai_scen, load_scenarios, random_pairs


def add_parser(sub) -> None:
    p = sub.add_parser("bench", help="benchmark planners (PT, PS, length, clearance, smoothness)",
                       description=__doc__.splitlines()[0])
    p.add_argument("--map", help="ROS map YAML, MovingAI .map or a project map name; with --scenarios it "
                                 "replaces the scenarios' maps")
    src = p.add_mutually_exclusive_group()
    src.add_argument("--scenarios", metavar="FILE", help="scenario YAML or MovingAI .scen")
    src.add_argument("--pairs", type=int, metavar="N", help="N random pairs on --map (default 20)")
    p.add_argument("--seed", type=int, default=0, help="random pair seed (default 0)")
    p.add_argument("--min-clearance", type=float, default=0.3, help="random pairs: metres from obstacles (0.3)")
    p.add_argument("--min-distance", type=float, default=5.0, help="random pairs: metres start-goal (5.0)")
    p.add_argument("--max-distance", type=float, help="random pairs: largest start-goal distance (m)")
    p.add_argument("--planners", default=",".join(DEFAULT_PLANNERS),
                   help=f"comma-separated planner names (default {','.join(DEFAULT_PLANNERS)})")
    p.add_argument("--repeat", type=int, default=5, metavar="K", help="timed plans per row after 1 warm-up (5)")
    p.add_argument("--params", metavar="FILE", help="parameter YAML (Nav2 names: cost map and planner)")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="override one parameter (YAML value), e.g. --set use_grid_path=true; repeatable")
    p.add_argument("--resolution", type=float, help="cell size (m) of MovingAI maps (default 1)")
    p.add_argument("--rows", metavar="START:STOP[:STEP]", help="use a slice of the scenario list, e.g. 0:1000:100")
    p.add_argument("--json", metavar="OUT", help="write the bench JSON ('-' = stdout, quiet)")
    p.add_argument("--markdown", metavar="OUT", help="write the phase tables as Markdown")
    p.add_argument("--png", metavar="OUT", help="draw every planner's paths over the cost map")
    p.set_defaults(execute=execute)


def parse_planners(text: str) -> list[str]:
    names = [n.strip() for n in text.split(",") if n.strip()]
    if not names:
        raise ConfigError("--planners: give at least one planner name")
    return names


def parse_rows(text: str | None) -> slice | None:
    if text is None:
        return None
    parts = text.split(":")
    try:
        if len(parts) > 3:
            raise ValueError
        vals = [int(v) if v.strip() else None for v in parts]
    except ValueError:
        raise ConfigError(f"--rows: expected START:STOP[:STEP] integers, got {text!r}") from None
    if len(vals) == 1:
        return slice(vals[0], vals[0] + 1 if vals[0] is not None else None)
    if len(vals) == 3 and vals[2] is not None and vals[2] < 1:
        raise ConfigError(f"--rows: STEP must be >= 1, got {text!r}")
    return slice(*vals)


def parse_sets(items: list[str]) -> dict:
    """``NAME=VALUE`` overrides; values are read as YAML scalars (true, 0.5, interpolate)."""
    import yaml

    out = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name.strip():
            raise ConfigError(f"--set: expected NAME=VALUE, got {item!r}")
        try:
            out[name.strip()] = yaml.safe_load(value) if value.strip() else None
        except yaml.YAMLError:
            raise ConfigError(f"--set {name.strip()}: cannot read value {value!r}") from None
    return out


def command_line(args) -> str:
    """The command that reproduces this run (the options given, in a fixed order)."""
    out = ["gpp-sim", "bench"]
    for opt in ("map", "scenarios", "pairs", "seed", "min_clearance", "min_distance", "max_distance", "planners",
                "repeat", "params", "set", "resolution", "rows", "json", "markdown", "png"):
        v = getattr(args, opt, None)
        if opt == "set":
            for item in v or ():
                out += ["--set", item]
            continue
        if v is None or (opt in ("seed", "min_clearance", "min_distance") and args.scenarios):
            continue
        out += [f"--{opt.replace('_', '-')}", str(v)]
    return shlex.join(out)


def build_scenarios(args, params: dict) -> tuple[list[Scenario], dict[str, OccupancyMap], str]:
    """The pairs to run, the maps they need (loaded with --resolution) and a source label."""
    map_path = str(resolve_map(args.map)) if args.map else None
    maps: dict[str, OccupancyMap] = {}

    def load(path: str) -> OccupancyMap:
        if path not in maps:
            maps[path] = OccupancyMap.load(path, resolution=args.resolution)
        return maps[path]

    if args.scenarios:
        src = Path(args.scenarios)
        if src.suffix.lower() == ".scen":
            scen = load_movingai_scen(src, map_path=map_path, resolution=args.resolution or 1.0)
        else:
            scen = load_scenarios(src)
            if map_path:
                scen = [dataclasses.replace(s, map=map_path) for s in scen]
        source = str(src)
    else:
        if not map_path:
            raise ConfigError("--map is required with --pairs (or give --scenarios FILE)")
        n = 20 if args.pairs is None else args.pairs
        if n < 1:
            raise ConfigError(f"--pairs must be >= 1, got {n}")
        occ = load(map_path)
        cm_values = {**default_costmap_values(map_path), **split_params(params)[0]}
        cmp = CostmapParams.from_mapping(cm_values, source=args.params or "defaults")
        kwargs = {} if args.max_distance is None else {"max_distance": args.max_distance}
        wp, perception = world_settings(params, args.params or "defaults")
        pairs = random_pairs(occ, n, seed=args.seed, min_clearance=args.min_clearance,
                             min_distance=args.min_distance, params=cmp,
                             costmap=bench_costmap(map_path, occ, cmp, wp, perception=perception), **kwargs)
        stem = Path(map_path).stem
        scen = [Scenario(f"{stem}-s{args.seed}-{k:03d}", map_path, s, g) for k, (s, g) in enumerate(pairs)]
        source = map_path
    rows = parse_rows(args.rows)
    if rows is not None:
        scen = scen[rows]
    if not scen:
        raise ConfigError(f"{source}: no scenarios to run" + (f" in --rows {args.rows}" if args.rows else ""))
    for s in scen:
        if s.map_edit is not None:  # bench indexes its maps by file; an edited map is not that file
            raise ConfigError(f"{source}: scenario {s.id!r} has a map_edit, which gpp-sim bench does not apply; "
                              "run it with gpp-sim run --scenario or gpp-sim batch")
        load(s.map)
    return scen, maps, source


def execute(args) -> int:
    planners = parse_planners(args.planners)
    sets = parse_sets(args.set)
    cm_sets, pl_sets = split_params(sets)
    unknown = sorted(set(sets) - set(cm_sets) - set(pl_sets))
    if unknown:
        raise ConfigError(f"--set {unknown[0]}: not a cost map or planner parameter")
    params = {**flat_values(args.params), **sets}
    where = " / ".join(x for x in (args.params, "--set" if sets else None) if x) or "defaults"
    cm_values, planner_overrides = split_params(params)
    CostmapParams.from_mapping(cm_values, source=where)        # type and range checks, exit 2
    PlannerParams.from_mapping(planner_overrides, source=where)
    for name in planners:                      # unknown names fail before any map is loaded
        make_planner(name, **planner_overrides)
    if args.repeat < 1:
        raise ConfigError(f"--repeat must be >= 1, got {args.repeat}")
    scenarios, maps, source = build_scenarios(args, params)
    quiet = args.json == "-"
    from ..observers.progress import Progress, eta_text, rate_eta

    total = len(scenarios) * len(planners)
    progress = Progress("bench", total=total, quiet=quiet)
    done = [0]

    def on_row(row) -> None:
        done[0] += 1
        per_min, left = rate_eta(done[0], total, progress.elapsed())
        progress.update(done[0], lambda: f"{done[0]} / {total} rows (pair {row['pair']} {row['planner']}), "
                                         f"ETA {eta_text(left)}")

    try:
        result = run_benchmark(scenarios, planners=planners, repeat=args.repeat, params=params, maps=maps,
                               source=source, on_row=on_row)
    finally:
        progress.close()
    cmd = command_line(args)
    result.doc["command"] = cmd
    doc = json_ready(result.doc)
    written = []
    if args.json:
        text = json.dumps(doc, indent=1)
        if quiet:
            sys.stdout.write(text + "\n")
        else:
            _write(args.json, text + "\n")
            written.append(args.json)
    if args.markdown:
        _write(args.markdown, to_markdown(doc, command=cmd))
        written.append(args.markdown)
    if args.png:
        try:
            plot_paths(result, args.png)
        except OSError as exc:
            raise ConfigError(f"--png {args.png}: cannot write ({exc.strerror or exc})") from None
        written.append(args.png)
    if not quiet:
        print(text_summary(doc))
        for w in written:
            print(f"wrote {w}")
    return 0


def _write(path: str, text: str) -> None:
    p = Path(path)
    try:
        if p.parent != Path(""):
            p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"{path}: cannot write ({exc.strerror or exc})") from None
