"""The BARN challenge: its metric as the-barn-challenge ``run.py`` computes it, and its worlds
as its Gazebo files build them (cylinders only), for scenarios in which the robot has no map.

Sources (Daffan/the-barn-challenge, MIT): ``run.py`` (start (-2.25, 3, 1.57), goal 10 m ahead in
+y, the episode ends when the robot is within 1 m of the goal, collides, or 100 s have passed
since it first moved 0.1 m from the start; polled every 0.1 s; path length = start -> the
reference path ``path_N.npy`` converted with ``path_coord_to_gazebo_coord`` (x = 0.15 r - 4.575,
y = 0.15 c + 5.075) -> goal; ``optimal_time = path_length / 2`` (the Jackal's 2 m/s);
``nav_metric = success * optimal_time / clip(actual_time, 2 optimal_time, 8 optimal_time)``) and
``jackal_helper/worlds/BARN/world_N.world`` (radius-0.075 cylinders: one per obstacle cell of the
30 x 30 grid at x = -4.425 + 0.15 r, y = 5.175 + 0.15 c, except cells whose 8 neighbours are all
obstacles, as dperille/jackal-map-creation ``world_writer.py`` leaves them out; and a containment
U of 96 cylinders round the start area: 30 at y = 0.075, x = -0.075 ... -4.425, and 33 on each side
at x = -0.075 and x = -4.425, y = 0.225 ... 5.025, read from world_0.world's state block).

Here the robot is the TurtleBot3 Burger: optimal time uses its top speed 0.22 m/s, and the
timeout is run.py's 100 s scaled by the same ratio (2 / 0.22: the same 200 m of travel at top
speed), unless a scenario gives its own.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import ConfigError

CELL = 0.15                       # BARN grid cell and cylinder pitch (m)
CYLINDER_RADIUS = 0.075
GRID_X0, GRID_Y0 = -4.425, 5.175  # centre of grid cell (0, 0) in the Gazebo world frame
PATH_X0, PATH_Y0 = -4.575, 5.075  # run.py's path_coord_to_gazebo_coord offsets (one cell off the grid)
START = (-2.25, 3.0, 1.57)        # run.py INIT_POSITION
GOAL_OFFSET = (0.0, 10.0)         # run.py GOAL_POSITION, relative to the start
JACKAL_MAX_SPEED = 2.0            # run.py's optimal_time = path_length / 2
JACKAL_TIMEOUT_S = 100.0
GOAL_RADIUS = 1.0
START_RADIUS = 0.1
POLL_S = 0.1
BURGER_MAX_SPEED = 0.22
#: The first ten shared worlds (../shared/extmaps/barn/SOURCES.md's table): the committed scenario sets.
FIRST_SET = (0, 20, 50, 100, 115, 150, 200, 250, 268, 299)


def goal_position() -> tuple[float, float]:
    return START[0] + GOAL_OFFSET[0], START[1] + GOAL_OFFSET[1]


def path_to_world(path: np.ndarray) -> np.ndarray:
    """run.py's ``path_coord_to_gazebo_coord`` on every (row, col) of a path file."""
    p = np.asarray(path, dtype=np.float64)
    return np.column_stack([p[:, 0] * CELL + PATH_X0, p[:, 1] * CELL + PATH_Y0])


def challenge_path_length(path: np.ndarray, start=START[:2], goal=None) -> float:
    """run.py's path length: start, the converted path cells in file order, goal."""
    goal = goal_position() if goal is None else goal
    pts = np.vstack([np.asarray(start[:2], float), path_to_world(path), np.asarray(goal[:2], float)])
    return float(np.hypot(*np.diff(pts, axis=0).T).sum())


def barn_score(success: bool, actual_s: float | None, optimal_s: float) -> float:
    """success x optimal_time / clip(actual_time, 2 optimal_time, 8 optimal_time)."""
    if not success or actual_s is None:
        return 0.0
    return optimal_s / min(max(actual_s, 2.0 * optimal_s), 8.0 * optimal_s)


@dataclass(frozen=True)
class BarnMetric:
    """The challenge's metric for one scenario: the path length run.py computes (m), the robot's
    top speed, and run.py's success conditions (goal radius, start radius, timeout)."""

    path_length: float
    max_speed: float = BURGER_MAX_SPEED
    goal_radius: float = GOAL_RADIUS
    start_radius: float = START_RADIUS
    timeout_s: float | None = None      # None: run.py's 100 s x (2 m/s / max_speed)

    @property
    def optimal_time_s(self) -> float:
        return self.path_length / self.max_speed

    @property
    def timeout(self) -> float:
        return JACKAL_TIMEOUT_S * JACKAL_MAX_SPEED / self.max_speed if self.timeout_s is None else self.timeout_s

    @classmethod
    def from_entry(cls, e: Any, where: str) -> "BarnMetric | None":
        if e is None:
            return None
        if not isinstance(e, dict) or e.get("name") != "barn":
            raise ConfigError(f"{where}: 'metric' must be a mapping {{name: barn, path_length: m, max_speed: m/s}}, "
                              f"got {e!r}")
        bad = set(e) - {"name", "path_length", "max_speed", "goal_radius", "start_radius", "timeout"}
        if bad:
            raise ConfigError(f"{where}: metric: unknown key {sorted(bad)[0]!r} "
                              "(use name, path_length, max_speed, goal_radius, start_radius, timeout)")
        if "path_length" not in e:
            raise ConfigError(f"{where}: metric: missing key 'path_length' (run.py's path length in metres)")
        vals = {}
        for key, default in (("path_length", None), ("max_speed", BURGER_MAX_SPEED), ("goal_radius", GOAL_RADIUS),
                             ("start_radius", START_RADIUS), ("timeout", None)):
            v = e.get(key, default)
            if v is None:
                vals[key] = None
                continue
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
                raise ConfigError(f"{where}: metric: '{key}' must be a number > 0, got {v!r}")
            vals[key] = float(v)
        return cls(vals["path_length"], vals["max_speed"], vals["goal_radius"], vals["start_radius"], vals["timeout"])

    def to_json(self) -> dict[str, Any]:
        out = {"name": "barn", "path_length": self.path_length, "max_speed": self.max_speed,
               "goal_radius": self.goal_radius, "start_radius": self.start_radius}
        if self.timeout_s is not None:
            out["timeout"] = self.timeout_s
        return out

    def failed(self, status: str) -> dict[str, Any]:
        """The metric of a run that never produced a trajectory (e.g. ``error``): a failure."""
        return {"name": "barn", "success": False, "status": status, "time_s": None,
                "optimal_time_s": self.optimal_time_s, "score": 0.0}

    def challenge_own(self) -> "BarnMetric":
        """The metric with run.py's own numbers: the Jackal's 2 m/s in the optimal time and the 100 s
        timeout. With the Burger's 0.22 m/s optimum a success always takes less than 2 x it and
        scores 1/2 (saturated: it counts successes only); against the Jackal's optimum its time
        falls between 2 and 8 x, so this score ranks how fast the robot got there."""
        return BarnMetric(self.path_length, JACKAL_MAX_SPEED, self.goal_radius, self.start_radius, JACKAL_TIMEOUT_S)

    def of_run(self, result, start, goal) -> dict[str, Any]:
        """:meth:`evaluate` on a :class:`gpp_sim.sim.RunResult` (a run ends at its first collision),
        with run.py's own score beside it as ``run_py`` (:meth:`challenge_own`)."""
        collided = result.sim_time_s if result.status == "collision" else None
        out = self.evaluate(result.trajectory, start, goal, collided)
        out["run_py"] = self.challenge_own().evaluate(result.trajectory, start, goal, collided)
        return out

    def evaluate(self, trajectory: np.ndarray, start, goal, collision_time: float | None) -> dict[str, Any]:
        """run.py's episode on a simulated trajectory (rows t, x, y, ...): the clock starts at the
        first sample 0.1 m from the start; every 0.1 s after it the robot is checked, and the episode
        ends within ``goal_radius`` of the goal (success), at a collision, or at the timeout.
        Samples are taken at the last trajectory row at or before each poll. ``status``: succeeded,
        collided, timeout, ``unfinished`` (the run stopped, stuck or without a plan, before run.py's
        episode would have ended: a failure) or ``not_started`` (never moved 0.1 m)."""
        tr = np.asarray(trajectory, dtype=np.float64)
        out = self.failed("not_started")
        if tr.size == 0:
            return out
        t, xy = tr[:, 0], tr[:, 1:3]
        moved = np.flatnonzero(np.hypot(*(xy - np.asarray(start[:2])).T) >= self.start_radius)
        if not moved.size:
            return out
        t0 = float(t[moved[0]])
        t_end = float(t[-1])
        d_goal = np.hypot(*(xy - np.asarray(goal[:2])).T)
        n_polls = int(math.floor((min(t_end, t0 + self.timeout) - t0) / POLL_S + 1e-9)) + 1
        polls = t0 + POLL_S * np.arange(n_polls)
        idx = np.searchsorted(t, polls, side="right") - 1
        status, when = "unfinished", None
        for tp, i in zip(polls, idx):
            if collision_time is not None and tp >= collision_time:
                status, when = "collided", tp
                break
            if d_goal[i] <= self.goal_radius:
                status, when = "succeeded", tp
                break
            if tp - t0 >= self.timeout:
                status, when = "timeout", tp
                break
        else:  # the run ended before a poll decided: at its collision (seen at the next poll), or it stopped
            if collision_time is not None and collision_time - t0 < self.timeout:
                status = "collided"
                when = t0 + POLL_S * math.ceil((collision_time - t0) / POLL_S - 1e-9)
            elif t_end - t0 >= self.timeout:
                status, when = "timeout", t0 + self.timeout
        out["status"] = status
        out["time_s"] = None if when is None else float(when - t0)
        out["success"] = status == "succeeded"
        out["score"] = barn_score(out["success"], out["time_s"], self.optimal_time_s)
        return out


def cylinder_cells(grid: np.ndarray) -> np.ndarray:
    """(row, col) of the grid's obstacle cells that get a cylinder: all but those whose 8
    neighbours (inside the grid) are all obstacles, world_writer.py's rule."""
    g = np.asarray(grid).astype(bool)
    p = np.pad(g, 1, constant_values=False)   # off the grid counts as free, as world_writer does
    h, w = g.shape
    ring = np.ones_like(g)
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            if dr or dc:
                ring &= p[1 + dr:1 + dr + h, 1 + dc:1 + dc + w]
    return np.argwhere(g & ~ring)


def containment_centres() -> np.ndarray:
    """The 96 cylinder centres of the U round the start area (world_N.world)."""
    back = [(-0.075 - CELL * k, 0.075) for k in range(30)]
    sides = [(x, 0.225 + CELL * k) for k in range(33) for x in (-0.075, -4.425)]
    return np.round(np.array(back + sides), 6)


def world_cylinders(grid: np.ndarray) -> np.ndarray:
    """Every cylinder centre of a BARN world: the containment U, then the grid's cylinders."""
    cells = cylinder_cells(grid)
    field = np.column_stack([GRID_X0 + CELL * cells[:, 0], GRID_Y0 + CELL * cells[:, 1]])
    return np.vstack([containment_centres(), np.round(field, 6)])

