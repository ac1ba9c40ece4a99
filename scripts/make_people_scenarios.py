"""Write maps/people_scenarios.yaml: people who react (social force, ORCA) around the robot in
the AWS hospital (issue 24).

    .venv/bin/python scripts/make_people_scenarios.py [OUT] [--seed 24]

Each case is written once per behaviour (ids end in ``-social_force`` / ``-orca``):

- ``corridor-flow-{5,10,20}``: the robot drives 17 m up the hospital's west corridor
  (x in [-6.4, -3.6], 2.85 m wide) while N people walk it back and forth, half along the
  robot's direction and half against it, at 0.5-1.2 m/s on lanes spread across the corridor;
- ``junction-crossing``: the robot crosses the junction of the west corridor and the south
  cross corridor (y in [-25.9, -23.1]) while 8 people stream across its path both ways;
- ``narrow-head-on``: the west corridor narrowed by a 10 m long box to 1.3 m, barely two
  wide: one person walks the length of it against the robot;
- ``hall-standing-group``: a group of 4 standing (one waypoint each, ``group: 1``) in the
  north hall on the robot's straight line across it.

Fixed seed: the same seed writes the same file; every scenario is checked by
``load_scenarios`` (people's first waypoints clear of walls and obstacles) before writing.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
import yaml

from gpp_sim.experiments.scenarios import load_scenarios

ROOT = Path(__file__).resolve().parents[1]
MAP = "../../shared/extmaps/ros/aws_hospital/hospital.yaml"     # relative to maps/
BEHAVIORS = ("social_force", "orca")
CORRIDOR_X = (-6.4, -3.6)        # the west corridor's free width at x (m)
RADIUS = 0.25


def _r(v: float) -> float:
    return round(float(v), 3)


def _person(p0, p1, speed, behavior, **extra):
    return {"radius": RADIUS, "speed": _r(speed), "waypoints": [[_r(p0[0]), _r(p0[1])], [_r(p1[0]), _r(p1[1])]],
            "mode": "pingpong", "behavior": behavior, **extra}


def corridor_flow(n: int, rng, behavior: str) -> dict:
    lanes = np.linspace(CORRIDOR_X[0] + 0.55, CORRIDOR_X[1] - 0.55, 4)
    people = []
    for k in range(n):
        x = float(rng.choice(lanes) + rng.uniform(-0.1, 0.1))
        y0 = float(rng.uniform(-18.5, -5.0))   # clear of the robot's start
        ends = (-22.0, -4.0) if k % 2 == 0 else (-4.0, -22.0)    # along the robot, then against it
        start = (x, y0)
        people.append(_person(start, (x, ends[1]), rng.uniform(0.5, 1.2), behavior,
                              start_time=_r(rng.uniform(0.0, 2.0))))
    # two people starting at one spot would overlap: spread those that do along the corridor
    return {"id": f"corridor-flow-{n}-{behavior}", "map": MAP, "start": [-5.0, -21.0, 1.5708],
            "goal": [-5.0, -4.0, 1.5708], "actors": _spread(people)}


def _spread(people: list[dict]) -> list[dict]:
    placed: list[tuple[float, float]] = []
    for p in people:
        x, y = p["waypoints"][0]
        while any(math.hypot(x - a, y - b) < 2.5 * RADIUS for a, b in placed):
            y = _r(y + 0.7)
        p["waypoints"][0] = [x, y]
        placed.append((x, y))
    return people


def junction_crossing(rng, behavior: str) -> dict:
    people = []
    for k in range(8):
        y = float(rng.uniform(-25.3, -23.7))
        xs = (-11.0, 3.0) if k % 2 == 0 else (3.0, -11.0)
        x0 = float(rng.uniform(-11.0, 3.0))
        people.append(_person((x0, y), (xs[1], y), rng.uniform(0.6, 1.1), behavior))
    return {"id": f"junction-crossing-{behavior}", "map": MAP, "start": [-5.0, -32.0, 1.5708],
            "goal": [-5.0, -17.0, 1.5708], "actors": _spread(people)}


def narrow_head_on(behavior: str) -> dict:
    box = {"shape": "box", "pos": [-5.625, -14.0], "size": [1.55, 10.0], "yaw": 0.0, "height": 1.0}
    free_x = -6.4 + 1.55     # the passage: x in [-4.85, -3.6], 1.25 m
    person = _person((0.5 * (free_x + CORRIDOR_X[1]), -8.5), (0.5 * (free_x + CORRIDOR_X[1]), -20.0), 0.8,
                     behavior)
    person["mode"] = "once"
    return {"id": f"narrow-head-on-{behavior}", "map": MAP, "start": [-4.2, -21.0, 1.5708],
            "goal": [-4.2, -7.0, 1.5708], "obstacles": [box], "actors": [person]}


def hall_standing_group(behavior: str) -> dict:
    people = []
    for k in range(4):
        a = 2 * math.pi * k / 4 + 0.3
        p = (0.6 * math.cos(a), 10.0 + 0.6 * math.sin(a))
        people.append({"radius": RADIUS, "speed": 0.8, "waypoints": [[_r(p[0]), _r(p[1])]], "mode": "once",
                       "behavior": behavior, "group": 1})
    return {"id": f"hall-standing-group-{behavior}", "map": MAP, "start": [-6.5, 10.0, 0.0],
            "goal": [6.5, 10.0, 0.0], "actors": people}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", nargs="?", default=str(ROOT / "maps" / "people_scenarios.yaml"))
    ap.add_argument("--seed", type=int, default=24)
    args = ap.parse_args()
    entries = []
    for behavior in BEHAVIORS:
        rng = np.random.default_rng(args.seed)
        entries += [corridor_flow(n, rng, behavior) for n in (5, 10, 20)]
        entries += [junction_crossing(rng, behavior), narrow_head_on(behavior), hall_standing_group(behavior)]
    out = Path(args.out)
    text = ("# People who react (social force, ORCA) around the robot in the AWS hospital (issue 24).\n"
            f"# Generated by scripts/make_people_scenarios.py --seed {args.seed}; do not edit by hand.\n"
            + yaml.safe_dump({"scenarios": entries}, sort_keys=False, default_flow_style=None, width=110))
    out.write_text(text, encoding="utf-8")
    load_scenarios(out)   # every person clear of walls and obstacles, every field valid
    print(f"{out}: {len(entries)} scenarios")


if __name__ == "__main__":
    main()
