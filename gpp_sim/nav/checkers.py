"""The closed loop's checkers: arrival (on Nav2's goal checker, :mod:`gpp_sim.nav.goal_checkers`),
progress (Nav2's progress checker, :mod:`gpp_sim.nav.progress_checkers`), and the collision checker
that decides what a contact means.

Each is a small stateful object the closed loop ticks at the control rate; none reads
MuJoCo state itself except the collision checker, which reads contacts and distances
through the ``SimWorld``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..world.obstacles import ACTOR_PREFIX, OBSTACLE_PREFIX
from .progress_checkers import SimpleProgressChecker, SimpleProgressCheckerParams


def angle_diff(a: float, b: float) -> float:
    """Shortest signed angle a - b in [-pi, pi)."""
    return (a - b + math.pi) % (2.0 * math.pi) - math.pi


class GoalChecker:
    """The run's arrival on top of the controller server's goal checker (``checker``, a
    :class:`gpp_sim.nav.goal_checkers.SimpleGoalChecker` or stopped one, the one owner of the goal
    tolerances): once the checker accepts the pose, the measured velocity and the remaining plan,
    the run is arrived when the controller says it has stopped at the goal, or after
    ``settle_timeout``; then the robot is held still for ``settle_time`` before the final errors
    are taken."""

    def __init__(self, goal, checker, *, settle_timeout: float, settle_time: float):
        self.goal = goal
        self.checker = checker
        self.settle_timeout, self.settle_time = settle_timeout, settle_time
        self.within_since: float | None = None
        self.arrived_at: float | None = None

    def errors(self, pose) -> tuple[float, float]:
        g = self.goal
        return math.hypot(g[0] - pose[0], g[1] - pose[1]), abs(angle_diff(g[2], pose[2]))

    def update(self, t: float, pose, controller_done: bool, velocity=(0.0, 0.0), remaining_m: float = 0.0) -> bool:
        """Whether the goal was reached at this tick (once)."""
        within = self.checker.is_goal_reached(pose, self.goal, velocity, remaining_m)
        self.within_since = (self.within_since if self.within_since is not None else t) if within else None
        if within and (controller_done or t - self.within_since >= self.settle_timeout):
            self.arrived_at = t
            return True
        return False

    def settled(self, t: float) -> bool:
        return self.arrived_at is not None and t - self.arrived_at >= self.settle_time - 1e-9


class ProgressChecker:
    """The navigator's progress checker: Nav2's SimpleProgressChecker or PoseProgressChecker (:mod:`gpp_sim.nav.progress_checkers`)
    behind the loop's ``update`` / ``reset`` calls. It fails when the robot stayed within ``radius`` of
    its baseline for more than ``allowance`` seconds, near the goal too, as Nav2's does."""

    def __init__(self, start_xy, *, radius: float | None = None, allowance: float | None = None, checker=None):
        """``checker``: a Nav2 progress checker (:mod:`gpp_sim.nav.progress_checkers`), else a
        SimpleProgressChecker of ``radius`` and ``allowance``."""
        if checker is None:
            checker = SimpleProgressChecker(SimpleProgressCheckerParams(required_movement_radius=radius,
                                                                        movement_time_allowance=allowance))
        self.checker = checker
        self.reset(start_xy, 0.0)

    @property
    def radius(self) -> float:
        return self.checker.radius

    @property
    def allowance(self) -> float:
        return self.checker.allowance

    def reset(self, xy, t: float) -> None:
        """Nav2's reset (a new goal or plan): the baseline is the pose at ``t``."""
        self.checker.reset()
        self.checker.check((float(xy[0]), float(xy[1]), 0.0), t)

    def update(self, t: float, pose, dist_to_goal: float | None = None) -> bool:
        """Whether progress failed at this tick (``dist_to_goal`` is not consulted: Nav2 has no exemption)."""
        return not self.checker.check(pose, t)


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
