"""Scenarios: start/goal pairs on a map, from the project's scenario YAML, a MovingAI
``.scen`` file, or reproducible random generation.

Scenario YAML (paths relative to the file)::

    scenarios:
      - id: hospital-long-1
        map: ../maps/hospital.yaml
        start: [11.6, 3.1, 1.57]
        goal: [49.0, 20.0, 0.0]
        planner: gpp            # optional
        params: {inflation_radius: 0.55}   # optional overrides
        obstacles: [{shape: box, pos: [20.0, 3.0], size: [0.6, 0.4]}]       # optional, not in the map
        actors: [{radius: 0.25, speed: 0.6, waypoints: [[18, 2], [18, 6]]}]  # optional movers
        map_edit: {pad: {x_min: 0, x_max: 60, y_min: 0, y_max: 30}, blank: false}  # optional (gpp_sim.map.map_edit)
        metric: {name: barn, path_length: 10.6, max_speed: 0.22}   # optional: the BARN score per run (gpp_sim.experiments.barn)
    generate:
      - map: ../maps/hospital.yaml
        pairs: 50
        seed: 1
        min_clearance: 0.3      # metres from the nearest obstacle or unknown cell
        min_distance: 5.0       # metres between start and goal
        max_distance: 40.0      # optional

A ``.scen`` row's x, y are the column and row of a cell counted from the top-left
(MovingAI's convention, also used for ROS maps); start and goal are cell centres.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable

import numpy as np
from scipy import ndimage

from .barn import BarnMetric
from ..config import read_yaml
from ..map.costmap import INSCRIBED, TB3_BURGER_FOOTPRINT, Costmap, CostmapParams
from ..errors import ConfigError
from ..map.map_edit import MapEdit, load_map
from ..map.maps import OccupancyMap
from ..world.obstacles import Actor, Obstacle, check_scene, parse_scene
from ..resources import resolve_map

Pose = tuple[float, float, float]


@dataclass(frozen=True)
class Scenario:
    """One navigation or planning job: a map, a start and a goal pose."""

    id: str
    map: str
    start: Pose
    goal: Pose
    planner: str = "gpp"
    params: dict[str, Any] = field(default_factory=dict)
    optimal_length: float | None = None  # MovingAI rows: published optimal length (metres)
    obstacles: tuple[Obstacle, ...] = ()  # things not in the map (gpp_sim.world.obstacles)
    actors: tuple[Actor, ...] = ()
    map_edit: MapEdit | None = None       # padding, blank map, finer grid, walls (gpp_sim.map.map_edit)
    metric: BarnMetric | None = None      # the BARN challenge's score of each run (gpp_sim.experiments.barn)

    def load_map(self) -> OccupancyMap:
        """The scenario's map as its runs see it (the file with ``map_edit`` applied)."""
        return load_map(self.map, self.map_edit, where=f"scenario {self.id!r}: map_edit")

    def to_json(self) -> dict[str, Any]:
        out = {"id": self.id, "map": self.map, "start": list(self.start), "goal": list(self.goal),
               "planner": self.planner, "params": dict(self.params), "optimal_length": self.optimal_length}
        if self.obstacles:
            out["obstacles"] = [o.to_json() for o in self.obstacles]
        if self.actors:
            out["actors"] = [a.to_json() for a in self.actors]
        if self.map_edit is not None:
            out["map_edit"] = self.map_edit.to_json()
        if self.metric is not None:
            out["metric"] = self.metric.to_json()
        return out


def _pose(value: Any, where: str, key: str, *, need_yaw: bool = False) -> Pose:
    if not isinstance(value, (list, tuple)) or len(value) not in ((3,) if need_yaw else (2, 3)):
        raise ConfigError(f"{where}: '{key}' must be [x, y, yaw] in metres and radians, got {value!r}")
    try:
        vals = [float(v) for v in value]
    except (TypeError, ValueError):
        raise ConfigError(f"{where}: '{key}' must hold numbers, got {value!r}") from None
    if any(isinstance(v, bool) for v in value) or not all(math.isfinite(v) for v in vals):
        raise ConfigError(f"{where}: '{key}' must hold finite numbers, got {value!r}")
    return (vals[0], vals[1], vals[2] if len(vals) == 3 else 0.0)


def _map_path(value: Any, base: Path, where: str) -> str:
    if not isinstance(value, str) or not value:
        raise ConfigError(f"{where}: 'map' must be a path to a map YAML or .map file, got {value!r}")
    p = Path(value)
    if not p.is_absolute():
        rel = base / p
        p = rel if rel.exists() or p.suffix else resolve_map(value)
    return str(p)


def load_scenarios(path: str | os.PathLike) -> list[Scenario]:
    """Read a scenario YAML (explicit entries, then ``generate`` entries expanded)."""
    p = Path(path)
    if p.suffix.lower() == ".scen":
        return load_movingai_scen(p)
    doc = read_yaml(p, what="scenario file")
    if not isinstance(doc, dict) or not (set(doc) & {"scenarios", "generate"}):
        raise ConfigError(f"{p}: a scenario file is a mapping with 'scenarios' and/or 'generate' lists")
    unknown = set(doc) - {"scenarios", "generate"}
    if unknown:
        raise ConfigError(f"{p}: unknown top-level key {sorted(unknown)[0]!r} (use 'scenarios' or 'generate')")
    base = p.parent
    out: list[Scenario] = []
    frames: dict[str, Any] = {}
    entries = doc.get("scenarios") or []
    if not isinstance(entries, list):
        raise ConfigError(f"{p}: 'scenarios' must be a list")
    for i, e in enumerate(entries):
        where = f"{p}: scenarios[{i}]"
        if not isinstance(e, dict):
            raise ConfigError(f"{where}: each scenario is a mapping with id, map, start, goal")
        bad = set(e) - {"id", "map", "start", "goal", "planner", "params", "optimal_length", "obstacles", "actors",
                        "map_edit", "metric", "pedestrians"}
        if bad:
            raise ConfigError(f"{where}: unknown key {sorted(bad)[0]!r}")
        for key in ("map", "start", "goal"):
            if key not in e:
                raise ConfigError(f"{where}: missing key '{key}'")
        params = e.get("params") or {}
        if not isinstance(params, dict):
            raise ConfigError(f"{where}: 'params' must be a mapping of parameter: value")
        planner = e.get("planner", "gpp")
        if not isinstance(planner, str):
            raise ConfigError(f"{where}: 'planner' must be a planner name")
        sid = str(e.get("id", f"{p.stem}-{i}"))
        map_path = _map_path(e["map"], base, where)
        start, goal = _pose(e["start"], where, "start"), _pose(e["goal"], where, "goal")
        obstacles, actors = parse_scene(e.get("obstacles"), e.get("actors"), f"{p}: scenario {sid!r}",
                                        e.get("pedestrians"))
        edit = MapEdit.from_entry(e.get("map_edit"), f"{p}: scenario {sid!r}")
        metric = BarnMetric.from_entry(e.get("metric"), f"{p}: scenario {sid!r}")
        if obstacles or actors or edit is not None:
            if (map_path, edit) not in frames:  # the edit's own errors (resolution, walls) surface here
                frames[map_path, edit] = load_map(map_path, edit, where=f"{p}: scenario {sid!r}: map_edit")
            fp = CostmapParams.from_mapping(params, source=where).footprint or TB3_BURGER_FOOTPRINT
            occ = frames[map_path, edit]
            check_scene(obstacles, actors, frame=occ.frame, footprint=fp, start=start, goal=goal,
                        where=f"{p}: scenario {sid!r}", occupancy=occ)
        out.append(Scenario(sid, map_path, start, goal, planner, dict(params), obstacles=obstacles, actors=actors,
                            map_edit=edit, metric=metric))
    gens = doc.get("generate") or []
    if not isinstance(gens, list):
        raise ConfigError(f"{p}: 'generate' must be a list")
    for i, g in enumerate(gens):
        where = f"{p}: generate[{i}]"
        if not isinstance(g, dict) or "map" not in g:
            raise ConfigError(f"{where}: each generate entry needs at least 'map' and 'pairs'")
        bad = set(g) - {"map", "pairs", "seed", "min_clearance", "min_distance", "max_distance", "planner", "params",
                        "id_prefix"}
        if bad:
            raise ConfigError(f"{where}: unknown key {sorted(bad)[0]!r}")
        try:
            pairs = int(g.get("pairs", 10))
            seed = int(g.get("seed", 0))
            min_c = float(g.get("min_clearance", 0.3))
            min_d = float(g.get("min_distance", 5.0))
            max_d = float(g["max_distance"]) if g.get("max_distance") is not None else math.inf
        except (TypeError, ValueError):
            raise ConfigError(f"{where}: pairs/seed must be integers and distances numbers") from None
        if pairs < 1 or seed < 0 or min_c < 0 or min_d < 0 or max_d < min_d:
            raise ConfigError(f"{where}: need pairs >= 1, seed >= 0, min_clearance >= 0, "
                              "0 <= min_distance <= max_distance")
        gparams = g.get("params") or {}
        if not isinstance(gparams, dict):
            raise ConfigError(f"{where}: 'params' must be a mapping of parameter: value")
        map_path = _map_path(g["map"], base, where)
        occ = OccupancyMap.load(map_path)
        prefix = str(g.get("id_prefix", f"{Path(map_path).stem}-s{seed}"))
        from ..world.scene import WorldParams, sim_costmap

        # pairs connected in the cost map of the run (the simulator's: unknown policy, solid cells)
        cm = sim_costmap(occ, WorldParams.from_mapping(gparams, source=where),
                         CostmapParams.from_mapping(gparams, source=where))
        for k, (s, t) in enumerate(random_pairs(occ, pairs, seed=seed, min_clearance=min_c, min_distance=min_d,
                                                max_distance=max_d, costmap=cm)):
            out.append(Scenario(f"{prefix}-{k:03d}", map_path, s, t, str(g.get("planner", "gpp")), dict(gparams)))
    ids = [s.id for s in out]
    if len(set(ids)) != len(ids):
        dup = next(i for i in ids if ids.count(i) > 1)
        raise ConfigError(f"{p}: scenario id {dup!r} appears more than once")
    return out


def load_movingai_scen(path: Path, *, map_path: str | None = None, resolution: float = 1.0) -> list[Scenario]:
    """Parse a MovingAI ``.scen`` (version 1). The map is the ``map_path`` given, or the
    map named in each row looked up beside the ``.scen`` file."""
    try:
        lines = path.read_text(encoding="ascii").splitlines()
    except FileNotFoundError:
        raise ConfigError(f"{path}: scenario file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: cannot read .scen file ({exc})") from None
    out = []
    sizes: dict[str, tuple[int, int, float, float, float]] = {}
    for n, line in enumerate(lines, 1):
        if not line.strip() or line.lower().startswith("version"):
            continue
        parts = line.split("\t") if "\t" in line else line.split()
        if len(parts) != 9:
            raise ConfigError(f"{path}: line {n}: expected 9 fields (bucket map width height sx sy gx gy optimal), "
                              f"got {len(parts)}")
        try:
            bucket = int(parts[0])
            w, h, sx, sy, gx, gy = (int(v) for v in parts[2:8])
            opt = float(parts[8])
        except ValueError:
            raise ConfigError(f"{path}: line {n}: malformed number in {line.strip()[:60]!r}") from None
        mp = map_path or str(path.parent / parts[1])
        if mp not in sizes:
            occ = OccupancyMap.load(mp, resolution=resolution)
            sizes[mp] = (occ.width, occ.height, occ.resolution, occ.frame.origin_x, occ.frame.origin_y)
        W, H, res, ox, oy = sizes[mp]
        for name, x, y in (("start", sx, sy), ("goal", gx, gy)):
            if not (0 <= x < W and 0 <= y < H):
                raise ConfigError(f"{path}: line {n}: {name} cell ({x}, {y}) lies outside the {W} x {H} map {mp}")
        to_w = lambda x, y: (ox + (x + 0.5) * res, oy + (H - 1 - y + 0.5) * res, 0.0)
        out.append(Scenario(f"{path.stem}-{n}-b{bucket}", mp, to_w(sx, sy), to_w(gx, gy),
                            optimal_length=(opt * res if opt > 0 else None)))
    return out


def random_pairs(occ: OccupancyMap, n: int, *, seed: int, min_clearance: float = 0.3, min_distance: float = 5.0,
                 max_distance: float = math.inf, params: CostmapParams = CostmapParams(),
                 costmap: Costmap | None = None, max_tries: int = 200_000) -> list[tuple[Pose, Pose]]:
    """Reproducible random (start, goal) pairs that every planner can solve.

    Both poses lie at least ``min_clearance`` from any occupied or unknown cell, with the
    robot footprint clear of lethal cells at the sampled yaw, and
    ``min_distance <= |goal - start| <= max_distance``. Start and goal are connected
    4-connectedly through cells below INSCRIBED of ``costmap`` (default: the plain cost map
    of ``params``): the potential planners expand 4 neighbours and the grid planners never
    cut corners, so an 8-connected diagonal squeeze is no path for them. Yaws are uniform
    in [-pi, pi)."""
    from ..map.costmap import LETHAL
    from ..map.footprint import footprint_hits

    res = occ.resolution
    # Distance from a cell centre to the nearest face of an occupied or unknown cell (half a
    # cell nearer than its centre); the map's edge counts as a wall.
    open_ = np.pad(~occ.occupied_mask() & ~occ.unknown_mask(), 1, constant_values=False)
    clear = (ndimage.distance_transform_edt(open_)[1:-1, 1:-1] - 0.5) * res
    ok = clear >= max(min_clearance, res)
    cm = costmap if costmap is not None else Costmap.from_occupancy(occ, params)
    labels, _ = ndimage.label(cm.cost < INSCRIBED, structure=ndimage.generate_binary_structure(2, 1))
    polygon = cm.params.footprint or TB3_BURGER_FOOTPRINT
    check_yaw = min_clearance < max(math.hypot(x, y) for x, y in polygon)
    lethal = cm.cost == LETHAL
    cand = np.flatnonzero(ok & (labels > 0))
    if cand.size < 2:
        raise ConfigError(f"{occ.source}: no free cells with clearance >= {min_clearance} m for random pairs")
    rng = np.random.default_rng(seed)
    lab = labels.ravel()
    out = []
    tries = 0
    while len(out) < n:
        tries += 1
        if tries > max_tries:
            raise ConfigError(f"{occ.source}: found only {len(out)} of {n} pairs with distance in "
                              f"[{min_distance}, {max_distance}] m; relax min_distance or min_clearance")
        a, b = cand[rng.integers(cand.size, size=2)]
        if lab[a] != lab[b]:
            continue
        ra, ca = divmod(int(a), occ.width)
        rb, cb = divmod(int(b), occ.width)
        xa, ya = occ.cell_to_world(ra, ca)
        xb, yb = occ.cell_to_world(rb, cb)
        d = math.hypot(xb - xa, yb - ya)
        if not (min_distance <= d <= max_distance):
            continue
        yaw_a, yaw_b = rng.uniform(-math.pi, math.pi, size=2)
        if check_yaw and any(footprint_hits(cm.frame, lethal, polygon, p)[0]
                             for p in ((xa, ya, yaw_a), (xb, yb, yaw_b))):
            continue
        out.append(((xa, ya, float(yaw_a)), (xb, yb, float(yaw_b))))
    return out


def scenario_set_key(scenarios: Iterable[Scenario]) -> str:
    """A short hash identifying a scenario set (used to refuse resuming a foreign results file)."""
    import hashlib

    h = hashlib.sha256()
    for s in scenarios:
        key = (s.id, s.map, s.start, s.goal, s.planner, sorted(s.params.items()))
        if s.obstacles or s.actors:
            key += (s.obstacles, s.actors)
        if s.map_edit is not None or s.metric is not None:
            key += (s.map_edit, s.metric)
        h.update(repr(key).encode())
    return h.hexdigest()[:16]
