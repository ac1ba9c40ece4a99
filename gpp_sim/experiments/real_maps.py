"""The real-map closed-loop suite: random pairs on every shared ROS map and the project maps.

Each map gets N seeded pairs (>= 0.3 m clearance, >= 5 m apart where the map allows,
less on small maps) generated on the simulator's own cost map, run closed loop with
each planner; results are written one JSON line per run as they come (a rerun with
``resume`` skips what is done) and summarised per map and planner: arrivals,
collisions by robot part, stuck, timeout, no plan, time factor, minimum clearance.
``scripts/eval_real_maps.py`` is the command; the test suite runs a small subset.
"""

from __future__ import annotations

import json
import math
import os
import statistics
from collections import Counter, defaultdict
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Iterator

import numpy as np

from ..errors import ConfigError

MIN_CLEARANCE = 0.3


def map_settings(map_path: Path | str) -> dict:
    """The parameters a user of this map sets beyond Nav2's defaults, so that the suite measures
    the stack and not a map defect: willow_2010's walls are antialiased grey pixels that
    map_server reads as unknown (shared/extmaps/SOURCES.md: about 9,850 wall pixels), so a
    planner allowed into unknown space (Nav2's ``allow_unknown: true``) plans through its walls;
    that map runs with ``allow_unknown: false``. Every other map keeps Nav2's defaults."""
    return {"allow_unknown": False} if Path(map_path).parent.name == "willow_2010" else {}


@dataclass(frozen=True)
class Job:
    """One closed-loop run of the suite."""

    map: str
    planner: str
    index: int
    start: tuple[float, float, float]
    goal: tuple[float, float, float]
    obstacles: tuple = ()      # gpp_sim.world.obstacles.Obstacle, not in the map
    actors: tuple = ()         # gpp_sim.world.obstacles.Actor
    params: tuple = ()         # (name, value) pairs for SimParams.from_mapping
    params_file: str | None = None   # a parameter file (Nav2 or flat) read under ``params``

    @property
    def key(self) -> str:
        tail = f"|{self.params_file}" if self.params_file else ""
        return f"{self.map}|{self.planner}|{self.index}{tail}"

    def config(self):
        """The run's SimConfig: the parameter file (if any), then ``params`` and the planner."""
        from ..nav.param_tree import config_from_mapping, load_config

        values = {**dict(self.params), "planner": self.planner}
        if self.params_file:
            return load_config(self.params_file, overrides=values, source=self.params_file)
        return config_from_mapping(values, source=self.key)


def suite_maps(extmaps: Path | None) -> list[Path]:
    """Every ROS map YAML under ``extmaps/ros`` (if given) and the project's own maps."""
    from ..resources import maps_dir
    from ..world.scene import map_yaml_files

    out: list[Path] = []
    if extmaps is not None:
        ros = Path(extmaps) / "ros"
        if not ros.is_dir():
            raise ConfigError(f"{ros}: folder of shared ROS maps not found (it lives beside the repository "
                              "as ../shared/extmaps/ros); pass --no-shared to run the project maps only")
        for d in sorted(p for p in ros.iterdir() if p.is_dir()):
            out += map_yaml_files(d)
    return out + map_yaml_files(maps_dir())


def map_pairs(world, n: int, *, seed: int, min_distance: float = 5.0, max_distance: float = math.inf):
    """``n`` seeded pairs on the world's own cost map; ``min_distance`` shrinks on small maps
    (to a third of the map's free-space diagonal) so that every map gets its pairs."""
    from .scenarios import random_pairs

    w, h = world.occ.frame.size_m
    min_d = min(min_distance, math.hypot(w, h) / 3.0)
    return random_pairs(world.occ, n, seed=seed, min_clearance=MIN_CLEARANCE, min_distance=min_d,
                        max_distance=max(max_distance, min_d), costmap=world.costmap)


def jobs_for(maps: Iterable[Path], planners: Iterable[str], n: int, *, seed: int,
             max_distance: float = math.inf, params: dict | None = None) -> list[Job]:
    """``n`` pairs per map, one job per planner; each job's parameters are the map's own
    settings (:func:`map_settings`) updated with ``params``."""
    from ..sim import SimWorld

    jobs = []
    planners = list(planners)
    for mp in maps:
        world = SimWorld.from_map(mp)
        for k, (s, g) in enumerate(map_pairs(world, n, seed=seed, max_distance=max_distance)):
            values = {**map_settings(mp), **(params or {})}
            jobs += [Job(str(mp), p, k, s, g, params=tuple(sorted(values.items()))) for p in planners]
    return jobs


def run_chunk(jobs: list[Job]) -> list[dict]:
    """Run jobs of one map (its SimWorld built once, with the first job's parameter file's cost
    map and world settings); each row is the run JSON plus the job's identity."""
    from ..episode import setup
    from .scenarios import Scenario
    from ..sim import SimWorld

    os.environ.setdefault("MUJOCO_GL", "egl")
    world = SimWorld.from_map(jobs[0].map)
    if jobs[0].params_file:
        c = jobs[0].config()
        world = SimWorld(world.occ, costmap_params=c.global_costmap, world_params=c.world,
                         physics_timestep=c.sim.physics_timestep, pool_params=c.pool)
    rows = []
    for job in jobs:
        config = job.config()
        s = Scenario(job.key, job.map, job.start, job.goal, job.planner, dict(job.params),
                     obstacles=job.obstacles, actors=job.actors)
        run_setup = setup(s, config, world=world)
        r = run_setup.episode().run(job.start, run_setup.goal)
        row = r.to_json()
        row.update(config=dict(config.config), parameter_warnings=list(config.parameter_warnings))
        row.update(key=job.key, map=job.map, planner=job.planner, index=job.index,
                   start=list(job.start), goal=list(job.goal))
        rows.append(row)
    return rows


def chunks(jobs: list[Job], size: int) -> list[list[Job]]:
    """Consecutive jobs of the same map and parameter file, at most ``size`` a chunk."""
    out: list[list[Job]] = []
    for j in jobs:
        if out and (out[-1][0].map, out[-1][0].params_file) == (j.map, j.params_file) and len(out[-1]) < size:
            out[-1].append(j)
        else:
            out.append([j])
    return out


def run_suite(jobs: list[Job], *, workers: int = 2, out: Path | None = None, resume: bool = False,
              chunk: int = 6) -> Iterator[dict]:
    """Yield result rows as runs finish (done ones read back from ``out`` first when resuming);
    each finished chunk is appended to ``out`` at once, so an interrupted suite loses little."""
    done: dict[str, dict] = {}
    if out is not None and resume and out.is_file():
        for line in out.read_text(encoding="utf-8").splitlines():
            if line.strip():
                row = json.loads(line)
                done[row["key"]] = row
    todo = [j for j in jobs if j.key not in done]
    yield from (done[j.key] for j in jobs if j.key in done)
    fh = None
    if out is not None:
        out.parent.mkdir(parents=True, exist_ok=True)
        fh = open(out, "a" if resume else "w", encoding="utf-8")
    try:
        parts = chunks(todo, chunk)
        if workers <= 1:
            results = map(run_chunk, parts)
        else:
            pool = ProcessPoolExecutor(max_workers=workers)
            results = (f.result() for f in as_completed([pool.submit(run_chunk, c) for c in parts]))
        for rows in results:
            for row in rows:
                if fh:
                    fh.write(json.dumps(row) + "\n")
                yield row
            if fh:
                fh.flush()
        if workers > 1:
            pool.shutdown()
    finally:
        if fh:
            fh.close()


def summarise(rows: Iterable[dict]) -> list[dict]:
    """Per (map, planner): counts by status, collisions by part, time factor, clearance."""
    groups: dict[tuple[str, str], list[dict]] = defaultdict(list)
    for r in rows:
        groups[(r["map"], r["planner"])].append(r)
    out = []
    for (mp, planner), rs in groups.items():
        status = Counter(r["status"] for r in rs)
        parts = Counter(r.get("collision_part") for r in rs if r["status"] == "collision")
        factors = [r["sim_time_s"] / (r["path_length_m"] / 0.22) for r in rs
                   if r["status"] == "arrived" and r["path_length_m"] > 0]
        clear = [r["min_clearance_m"] for r in rs if r.get("min_clearance_m") is not None]
        out.append({
            "map": mp, "planner": planner, "runs": len(rs), "arrived": status.get("arrived", 0),
            "collision": status.get("collision", 0), "collision_parts": dict(parts),
            "stuck": status.get("stuck", 0), "timeout": status.get("timeout", 0), "no_plan": status.get("no_plan", 0),
            "time_factor_median": statistics.median(factors) if factors else None,
            "time_factor_max": max(factors) if factors else None,
            "min_clearance_m": min(clear) if clear else None,
        })
    return out


def scene_on_route(world, start, goal, *, boxes: int, actors: int, rng,
                   yield_distance: float = 0.0, behavior: str = "waypoints") -> tuple[tuple, tuple]:
    """Unmapped boxes and people for a pair (the perception suite's scenes): ``boxes`` 0.3 m
    boxes centred on the first gpp plan where it has >= 0.7 m of clearance (20-80 % of its
    length), ``actors`` people (radius 0.25 m) walking back and forth across the corridor at
    plan points with >= 0.6 m of clearance, at 0.5-0.8 m/s, waiting ``yield_distance`` short
    of the robot when it is in their way (0: they walk on regardless).

    ``behavior`` other than ``waypoints``: people who react (their model's defaults, no
    yielding), who cannot walk through a box or stand in a wall as a scripted walker may:
    each crosses at the plan point nearest its place whose crossing line keeps its disc
    ``PEOPLE_MARGIN_M`` clear of the walls and boxes (the people's own solid geometry), its
    ends pulled in as far as needed; the random draws are the same, so the boxes, speeds and
    start times are those of the ``waypoints`` scene."""
    from ..world.obstacles import Actor, Obstacle
    from ..planner import make_planner
    from ..planner.plan import lethal_distance

    plan = make_planner("gpp").plan(world.costmap, start, goal)
    p = plan.poses[:, :2]
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(p, axis=0).T))])
    dist = lethal_distance(world.costmap.cost, world.costmap.resolution)
    f = world.costmap.frame
    rows = np.clip(np.floor((p[:, 1] - f.origin_y) / f.resolution).astype(int), 0, f.height - 1)
    cols = np.clip(np.floor((p[:, 0] - f.origin_x) / f.resolution).astype(int), 0, f.width - 1)
    clear = dist[rows, cols]
    far_ends = (np.hypot(*(p - np.asarray(start[:2])).T) > 1.0) & (np.hypot(*(p - np.asarray(goal[:2])).T) > 1.0)
    out_b = []
    for k in range(boxes):
        target = s[-1] * (0.2 + 0.6 * (k + 0.5) / boxes)
        ok = np.flatnonzero((clear >= 0.7) & far_ends)
        if ok.size == 0:
            break
        i = ok[np.argmin(np.abs(s[ok] - target))]
        out_b.append(Obstacle("box", (float(p[i, 0]), float(p[i, 1])), size=(0.3, 0.3),
                              yaw=float(rng.uniform(0, math.pi))))
    out_a = []
    cross = np.flatnonzero((clear >= 0.6) & far_ends)
    reacts = behavior != "waypoints"
    solid = world.with_scene(tuple(out_b), ()).solid_field() if reacts and cross.size else None
    for k in range(actors):
        if cross.size == 0:
            break
        target = s[-1] * (0.3 + 0.5 * k / max(actors - 1, 1))
        line = None
        for i in cross[np.argsort(np.abs(s[cross] - target), kind="stable")]:
            j = min(i + 1, len(p) - 1) if i + 1 < len(p) else i - 1
            tx, ty = (p[j] - p[i]) / max(np.hypot(*(p[j] - p[i])), 1e-9)
            half = float(clear[i]) - 0.3           # walk across the corridor, 0.3 m short of either side
            line = (p[i], np.array([-ty, tx]), half, half)
            if solid is None:
                break
            line = _clear_crossing(solid, p[i], np.array([-ty, tx]), half, 0.25 + PEOPLE_MARGIN_M)
            if line is not None:
                break
        if line is None:
            break
        c, n, ha, hb = line
        a, b = c + ha * n, c - hb * n
        speed, start_time = float(rng.uniform(0.5, 0.8)), float(rng.uniform(0.0, 10.0))
        actor = Actor(radius=0.25, speed=speed, waypoints=((float(a[0]), float(a[1])), (float(b[0]), float(b[1]))),
                      mode="pingpong", start_time=start_time, yield_distance=0.0 if reacts else yield_distance,
                      behavior=behavior)
        out_a.append(actor)
    return tuple(out_b), tuple(out_a)


#: a reacting person's crossing line keeps its disc this far from walls and boxes (m)
PEOPLE_MARGIN_M = 0.05


def _clear_crossing(solid, centre, normal, half: float, need: float, *, step: float = 0.025,
                    shortest: float = 0.3):
    """(centre, normal, a, b): the crossing ``centre + [-b, a] x normal`` pulled in from
    ``half`` each side to where every point keeps ``need`` from ``solid`` (a SolidField), or
    None when the centre itself is not clear or a side is left shorter than ``shortest``."""
    if solid.clearance(*centre) < need:
        return None
    ends = []
    for sign in (1.0, -1.0):
        reach = 0.0
        while reach + step <= half and solid.clearance(*(centre + sign * (reach + step) * normal)) >= need:
            reach += step
        if reach < shortest:
            return None
        ends.append(reach)
    return centre, normal, ends[0], ends[1]
