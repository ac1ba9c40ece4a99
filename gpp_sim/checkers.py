"""Nav2's goal and progress checkers, and the collision checker that decides what a contact means.

Each is a small stateful object the closed loop ticks at the control rate; none reads
MuJoCo state itself except the collision checker, which reads contacts and distances
through the ``SimWorld``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .obstacles import ACTOR_PREFIX, OBSTACLE_PREFIX


def angle_diff(a: float, b: float) -> float:
    """Shortest signed angle a - b in [-pi, pi)."""
    return (a - b + math.pi) % (2.0 * math.pi) - math.pi


class GoalChecker:
    """SimpleGoalChecker with a settle phase: within ``xy``/``yaw`` tolerance the run is
    arrived once the controller says it has stopped at the goal, or after ``settle_timeout``;
    then the robot is held still for ``settle_time`` before the final errors are taken."""

    def __init__(self, goal, *, xy_tolerance: float, yaw_tolerance: float, settle_timeout: float,
                 settle_time: float):
        self.goal = goal
        self.xy, self.yaw = xy_tolerance, yaw_tolerance
        self.settle_timeout, self.settle_time = settle_timeout, settle_time
        self.within_since: float | None = None
        self.arrived_at: float | None = None

    def errors(self, pose) -> tuple[float, float]:
        g = self.goal
        return math.hypot(g[0] - pose[0], g[1] - pose[1]), abs(angle_diff(g[2], pose[2]))

    def update(self, t: float, pose, controller_done: bool) -> bool:
        """Whether the goal was reached at this tick (once)."""
        dxy, dyaw = self.errors(pose)
        within = dxy <= self.xy and dyaw <= self.yaw
        self.within_since = (self.within_since if self.within_since is not None else t) if within else None
        if within and (controller_done or t - self.within_since >= self.settle_timeout):
            self.arrived_at = t
            return True
        return False

    def settled(self, t: float) -> bool:
        return self.arrived_at is not None and t - self.arrived_at >= self.settle_time - 1e-9


class ProgressChecker:
    """SimpleProgressChecker: fails when the robot moved less than ``radius`` in ``allowance``
    seconds (away from the goal: the slow final approach is left to the timeout)."""

    def __init__(self, start_xy, *, radius: float, allowance: float):
        self.radius, self.allowance = radius, allowance
        self.reset(start_xy, 0.0)

    def reset(self, xy, t: float) -> None:
        self.ref_xy, self.ref_t = (float(xy[0]), float(xy[1])), t

    def update(self, t: float, pose, dist_to_goal: float) -> bool:
        """Whether progress failed at this tick."""
        if math.hypot(pose[0] - self.ref_xy[0], pose[1] - self.ref_xy[1]) >= self.radius:
            self.reset(pose[:2], t)
            return False
        return t - self.ref_t > self.allowance and dist_to_goal > self.radius


def collided_with(geom_name: str) -> str:
    """What a robot touched: ``obstacle``, ``actor`` or ``map`` (walls and the floor)."""
    if geom_name.startswith(OBSTACLE_PREFIX):
        return "obstacle"
    if geom_name.startswith(ACTOR_PREFIX):
        return "actor"
    return "map"


@dataclass
class Collision:
    """The first collision of a run."""

    count: int
    part: str
    geom: str
    kind: str


class CollisionChecker:
    """Any robot collision geom on any non-robot geom (wheels and caster on the floor excepted)."""

    def __init__(self, world):
        self.world = world

    def check(self, data) -> Collision | None:
        n, first = self.world.contacts(data)
        if not n:
            return None
        geom = self.world.geom_name(first[1])
        return Collision(n, self.world.geom_name(first[0]), geom, collided_with(geom))
