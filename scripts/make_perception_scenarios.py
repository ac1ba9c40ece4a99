"""Write maps/perception_scenarios.yaml: closed-loop scenarios on the project's maps with things
the maps do not hold (issue 13).

    .venv/bin/python scripts/make_perception_scenarios.py [OUT]

- ``*-boxes-on-route``: three 0.35 m boxes centred on the first gpp plan of a long scenario;
- ``*-blocked-detour``: a box spanning the corridor wall to wall across the first plan, where
  the map still has another way round at least 1.2x as long (checked by planning with the
  box as lethal cells): found on the loops of corridors_1 and corridors_2, the hospital
  routes have none;
- ``*-people``: two people walking along the route and two crossing it, back and forth.
Deterministic: the same maps give the same file.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import yaml

from gpp_sim.map.costmap import LETHAL, Costmap, inflate
from gpp_sim.errors import NoPathError
from gpp_sim.world.obstacles import Actor, Obstacle
from gpp_sim.planner import make_planner
from gpp_sim.planner.plan import lethal_distance
from gpp_sim.resources import maps_dir
from gpp_sim.experiments.scenarios import load_scenarios
from gpp_sim.sim import SimWorld

ROOT = Path(__file__).resolve().parents[1]


def _plan(world, s, g):
    plan = make_planner("gpp").plan(world.costmap, s, g)
    p = plan.poses[:, :2]
    along = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(p, axis=0).T))])
    f = world.costmap.frame
    d = lethal_distance(world.costmap.cost, f.resolution)
    rows = np.clip(np.floor((p[:, 1] - f.origin_y) / f.resolution).astype(int), 0, f.height - 1)
    cols = np.clip(np.floor((p[:, 0] - f.origin_x) / f.resolution).astype(int), 0, f.width - 1)
    return p, along, d[rows, cols]


def _with_box(world, box: Obstacle) -> Costmap:
    """The world's cost map with the box's cells lethal (to test whether a detour exists)."""
    from gpp_sim.map.footprint import footprint_fill_cells

    cm = world.costmap
    static = world.static_layer.copy()
    r, c = footprint_fill_cells(cm.frame, box.polygon(), (0.0, 0.0, 0.0))
    static[r, c] = LETHAL
    return Costmap(inflate(static, cm.resolution, cm.params), cm.frame, cm.params)


def _span(static, frame, x, y, nx, ny, limit=3.0):
    """Distances (m) from (x, y) along +-(nx, ny) to the first lethal cell of ``static``."""
    out = []
    for sign in (1.0, -1.0):
        d = 0.0
        while d < limit:
            d += 0.5 * frame.resolution
            r, c = frame.world_to_cell(x + sign * d * nx, y + sign * d * ny)
            if not (0 <= r < frame.height and 0 <= c < frame.width) or static[r, c] == LETHAL:
                break
        out.append(d)
    return out


def _blocking_box(world, s, p, along, ends, *, min_detour: float = 1.2):
    """A 0.3 m deep box spanning the corridor (wall to wall along the plan's normal) across the
    first plan, at the first place along it where the map still has another way round that is
    at least ``min_detour`` times as long; None if there is no such place."""
    f = world.costmap.frame
    for frac in np.linspace(0.2, 0.8, 25):
        ok = np.flatnonzero(ends)
        i = ok[np.argmin(np.abs(along[ok] - frac * along[-1]))]
        j = min(i + 3, len(p) - 1)
        yaw = math.atan2(p[j, 1] - p[i, 1], p[j, 0] - p[i, 0])
        nx, ny = -math.sin(yaw), math.cos(yaw)
        a, b = _span(world.static_layer, f, float(p[i, 0]), float(p[i, 1]), nx, ny)
        if a + b > 2.5:          # open space, not a corridor
            continue
        mid = 0.5 * (a - b)
        centre = (round(float(p[i, 0]) + mid * nx, 3), round(float(p[i, 1]) + mid * ny, 3))
        box = Obstacle("box", centre, size=(0.3, round(a + b + 0.1, 3)), yaw=round(yaw, 4))
        try:
            detour = make_planner("gpp").plan(_with_box(world, box), s.start, s.goal)
        except NoPathError:
            continue
        if detour.path_length_m >= min_detour * along[-1]:
            return box
    return None


def _entry(sid, s, obstacles=(), actors=()):
    e = {"id": sid, "map": Path(s.map).name, "start": [round(v, 3) for v in s.start],
         "goal": [round(v, 3) for v in s.goal]}
    if obstacles:
        e["obstacles"] = [{k: (list(v) if isinstance(v, tuple) else v) for k, v in o.to_json().items()}
                          for o in obstacles]
    if actors:
        e["actors"] = [a.to_json() for a in actors]
    return e


def main(out: Path) -> None:
    base = {s.id: s for s in load_scenarios(maps_dir() / "scenarios.yaml")}
    entries = []
    for sid in ("hospital-south-ward-to-north-room", "hospital-lobby-to-east-wing", "corridors_1-west-to-east-lab"):
        s = base[sid]
        world = SimWorld.from_map(s.map)
        p, along, clear = _plan(world, s.start, s.goal)
        ends = (np.hypot(*(p - np.asarray(s.start[:2])).T) > 1.5) & (np.hypot(*(p - np.asarray(s.goal[:2])).T) > 1.5)
        boxes = []
        for frac in (0.3, 0.5, 0.7):
            ok = np.flatnonzero(ends & (clear >= 0.7))
            i = ok[np.argmin(np.abs(along[ok] - frac * along[-1]))]
            boxes.append(Obstacle("box", (round(float(p[i, 0]), 3), round(float(p[i, 1]), 3)), size=(0.35, 0.35)))
        entries.append(_entry(f"{sid}-boxes-on-route", s, boxes))
        # a corridor blocked across its width, where another way round exists
        box = _blocking_box(world, s, p, along, ends)
        if box is not None:
            entries.append(_entry(f"{sid}-blocked-detour", s, [box]))
        # people: two walking along the route, two crossing it
        actors = []
        for k, frac in enumerate((0.35, 0.6)):
            ok = np.flatnonzero(ends & (clear >= 0.45))
            i = ok[np.argmin(np.abs(along[ok] - frac * along[-1]))]
            j = ok[np.argmin(np.abs(along[ok] - min(along[i] + 5.0, along[-1])))]
            actors.append(Actor(radius=0.25, speed=0.6, waypoints=(tuple(np.round(p[i], 3)), tuple(np.round(p[j], 3))),
                                mode="pingpong", start_time=5.0 * k))
        for k, frac in enumerate((0.45, 0.8)):
            ok = np.flatnonzero(ends & (clear >= 0.7))
            i = ok[np.argmin(np.abs(along[ok] - frac * along[-1]))]
            j = min(i + 3, len(p) - 1)
            t = (p[j] - p[i]) / max(np.hypot(*(p[j] - p[i])), 1e-9)
            n = np.array([-t[1], t[0]]) * (float(clear[i]) - 0.3)
            actors.append(Actor(radius=0.25, speed=0.8, waypoints=(tuple(np.round(p[i] + n, 3)),
                                                                   tuple(np.round(p[i] - n, 3))),
                                mode="pingpong", start_time=2.0 + 3.0 * k))
        entries.append(_entry(f"{sid}-people", s, actors=[Actor(a.radius, a.speed,
                                                                tuple(tuple(float(v) for v in w) for w in a.waypoints),
                                                                a.mode, a.start_time) for a in actors]))
    # the corridors maps have loops: there a corridor blocked across its width leaves a way round
    for sid in ("corridors_1-store-to-north-office", "corridors_2-north-office-to-store"):
        s = base[sid]
        world = SimWorld.from_map(s.map)
        p, along, _ = _plan(world, s.start, s.goal)
        ends = (np.hypot(*(p - np.asarray(s.start[:2])).T) > 1.5) & (np.hypot(*(p - np.asarray(s.goal[:2])).T) > 1.5)
        box = _blocking_box(world, s, p, along, ends)
        if box is None:
            raise SystemExit(f"{sid}: no corridor across the first plan has a way round any more")
        entries.append(_entry(f"{sid}-blocked-detour", s, [box]))
    text = ("# Closed-loop scenarios with things the maps do not hold (unmapped boxes, a blocked corridor,\n"
            "# people walking). Generated by scripts/make_perception_scenarios.py; do not edit by hand.\n"
            + yaml.safe_dump({"scenarios": entries}, sort_keys=False, default_flow_style=None, width=110))
    out.write_text(text, encoding="utf-8")
    print(f"{out}: {len(entries)} scenarios")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "maps" / "perception_scenarios.yaml")
