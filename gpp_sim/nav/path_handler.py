"""The controller server's path handler (nav2_controller::FeasiblePathHandler): what part of the
global plan the controller sees each cycle.

* :meth:`PathHandler.set_plan` keeps the plan and, with ``enforce_path_inversion`` /
  ``enforce_path_rotation``, the part of it up to the first constraint (a cusp: consecutive
  steps with a negative dot product; an in-place rotation: poses that stay within 1e-4 m
  while turning more than ``minimum_rotation_angle`` in all), so a controller finishes one
  direction before the next begins.
* :meth:`PathHandler.find_plan_segment`: the pose of that plan closest to the robot among the
  poses within ``max_robot_pose_search_dist`` of path length from its start (default half the
  local cost map's larger side; negative: the whole plan), never the last pose while two
  remain (the end direction needs two), and the end of the segment: the first pose after
  ``prune_distance`` of path length from it.
* :meth:`PathHandler.transform_local_plan`: the poses of that segment up to the first one
  outside the local cost map, then the passed poses are dropped (pruning). Once the robot is
  within ``inversion_xy_tolerance`` / ``inversion_yaw_tolerance`` of the constraint pose the
  plan continues past it. An empty result raises :class:`InvalidPathError`.

The project keeps plan, cost maps and robot in the one map frame (ground-truth localisation),
so Nav2's frame transforms are the identity here; the controller turns poses into the robot
frame itself. :meth:`PathHandler.prune` does one cycle (segment + local plan) for DWB, MPPI
and RPP alike.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from ..errors import ConfigError, JobFailedError
from .goal_checkers import shortest_angular_distance
from ..kernels import njit
from .nav2_plugin_params import PluginParams

__all__ = ["InvalidPathError", "PathHandler", "PathHandlerParams", "first_after_integrated_distance",
           "path_length_below", "path_length_from", "first_path_constraint"]


class InvalidPathError(JobFailedError):
    """The plan handed to the controller is unusable (empty, a single pose when rejected, or no pose
    of it inside the local cost map): Nav2's InvalidPath."""


@dataclass(frozen=True)
class PathHandlerParams(PluginParams):
    """FeasiblePathHandler parameters (Nav2 names, Nav2 main's defaults). ``max_robot_pose_search_dist``
    None takes half the local cost map's larger side, as Nav2 does when the file is silent."""

    max_robot_pose_search_dist: float | None = None
    prune_distance: float = 2.0
    enforce_path_inversion: bool = False
    enforce_path_rotation: bool = False
    inversion_xy_tolerance: float = 0.2
    inversion_yaw_tolerance: float = 0.4
    minimum_rotation_angle: float = 0.785
    reject_unit_path: bool = False

    _RANGES: ClassVar = {"prune_distance": (0.0, True, None), "inversion_xy_tolerance": (0.0, True, None),
                         "inversion_yaw_tolerance": (0.0, True, None), "minimum_rotation_angle": (0.0, True, None)}

    def __post_init__(self) -> None:
        super().__post_init__()
        v = self.max_robot_pose_search_dist
        if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float)) or math.isnan(v)):
            raise ConfigError(f"max_robot_pose_search_dist must be a number (negative: the whole plan) "
                              f"or null, got {v!r}")


def first_after_integrated_distance(xy: np.ndarray, begin: int, end: int, dist: float) -> int:
    """geometry_utils first_after_integrated_distance: the index of the first pose in [begin, end)
    after which the path length from ``begin`` exceeds ``dist``; ``end`` if none does."""
    return int(_first_after(np.asarray(xy, dtype=np.float64), int(begin), int(end), float(dist)))


@njit(cache=True)
def _first_after(xy, begin, end, dist):
    if begin >= end:
        return end
    d = 0.0
    for i in range(begin, end - 1):
        d += math.hypot(xy[i + 1, 0] - xy[i, 0], xy[i + 1, 1] - xy[i, 1])
        if d > dist:
            return i + 1
    return end


def closest_point(xy: np.ndarray, begin: int, end: int, x: float, y: float) -> int:
    """The index in [begin, end) of the pose of ``xy`` nearest (x, y), the first of equals
    (``begin`` if the range is empty): argmin of the hypot distances without the arrays."""
    return int(_closest(np.asarray(xy, dtype=np.float64), int(begin), int(end), float(x), float(y)))


@njit(cache=True)
def _closest(xy, begin, end, x, y):
    best, k = np.inf, begin
    for i in range(begin, end):
        d = math.hypot(xy[i, 0] - x, xy[i, 1] - y)
        if d < best:
            best, k = d, i
    return k


def path_length_from(xy: np.ndarray, begin: int = 0) -> float:
    """nav2_util calculate_path_length from pose ``begin``: the segment lengths summed in order."""
    return float(_length_from(np.asarray(xy, dtype=np.float64), int(begin), np.inf))


def path_length_below(xy: np.ndarray, begin: int, limit: float) -> bool:
    """``path_length_from(xy, begin) < limit``, summing only until the sum reaches ``limit``: the
    partial sums are those of the full sum and never decrease, so the answer is the same."""
    return bool(_length_from(np.asarray(xy, dtype=np.float64), int(begin), float(limit)) < limit)


@njit(cache=True)
def _length_from(xy, begin, limit):
    """The segment lengths from pose ``begin`` summed in order, stopped once the sum reaches ``limit``."""
    d = 0.0
    for i in range(max(begin, 0), xy.shape[0] - 1):
        d += math.hypot(xy[i + 1, 0] - xy[i, 0], xy[i + 1, 1] - xy[i, 1])
        if d >= limit:
            break
    return d


def first_path_constraint(poses: np.ndarray, enforce_path_inversion: bool, rotation_threshold: float) -> int:
    """nav2_util findFirstPathConstraint: the index of the first pose after the first cusp or in-place
    rotation of more than ``rotation_threshold`` (0: not checked); ``len(poses)`` if none."""
    n = len(poses)
    if n < 3:
        return n
    check_rotation = abs(rotation_threshold) >= 1e-6
    rotation_idx = inversion_idx = n
    pdx = pdy = 0.0
    for i in range(n - 1):
        dx, dy = poses[i + 1, 0] - poses[i, 0], poses[i + 1, 1] - poses[i, 1]
        trans = math.hypot(dx, dy)
        if rotation_idx <= i + 1:
            break
        if enforce_path_inversion and trans > 1e-4:
            if i >= 1 and pdx * dx + pdy * dy < 0.0:
                inversion_idx = i + 1
                break
            pdx, pdy = dx, dy
        if check_rotation and trans < 1e-4 and rotation_idx == n:
            turned, j = 0.0, i
            while j < n - 1:
                turned += abs(shortest_angular_distance(poses[j, 2], poses[j + 1, 2]))
                if turned > rotation_threshold:
                    rotation_idx = j + 1
                    break
                if j + 2 >= n or math.hypot(poses[j + 2, 0] - poses[j + 1, 0], poses[j + 2, 1] - poses[j + 1, 1]) > 1e-4:
                    break
                j += 1
    return min(rotation_idx, inversion_idx)


class PathHandler:
    """One FollowPath's plan, pruned as the robot advances (see the module docstring)."""

    def __init__(self, params: PathHandlerParams | None = None, *, costmap_extent: float | None = None):
        """``costmap_extent``: half the local cost map's larger side in metres (the default search distance)."""
        self.params = params if params is not None else PathHandlerParams()
        d = self.params.max_robot_pose_search_dist
        if d is None:
            d = costmap_extent if costmap_extent is not None else math.inf
        self.search_dist = math.inf if d < 0 else float(d)
        self.rotation_threshold = self.params.minimum_rotation_angle if self.params.enforce_path_rotation else 0.0
        self.plan = np.zeros((0, 3))
        self.plan_up_to_constraint = self.plan
        self.constraint_locale = 0
        self.robot_pose: tuple[float, float, float] | None = None   # as of the last find_plan_segment

    @property
    def _constrained(self) -> bool:
        return self.params.enforce_path_inversion or self.params.enforce_path_rotation

    def _cut_at_constraint(self) -> None:
        k = first_path_constraint(self.plan, self.params.enforce_path_inversion, self.rotation_threshold)
        self.constraint_locale = 0 if k == len(self.plan) else k
        self.plan_up_to_constraint = self.plan[:k] if self.constraint_locale else self.plan

    def set_plan(self, poses) -> None:
        """A new global plan: (N, 3) x, y, yaw (yaw 0 where only (N, 2) positions are given)."""
        p = np.asarray(poses, dtype=np.float64)
        if p.ndim == 2 and p.shape[1] == 2:
            p = np.column_stack([p, np.zeros(len(p))])
        self.plan = p.reshape(-1, 3).copy()
        self.plan_up_to_constraint = self.plan
        self.constraint_locale = 0
        if self._constrained:
            self._cut_at_constraint()

    @property
    def goal(self) -> np.ndarray:
        """getTransformedGoal: the last pose of the whole plan."""
        if not len(self.plan):
            raise InvalidPathError("no plan: the path handler has no goal")
        return self.plan[-1].copy()

    def _check_plan(self) -> None:
        if not len(self.plan_up_to_constraint):
            raise InvalidPathError("received plan with zero length")
        if self.params.reject_unit_path and len(self.plan_up_to_constraint) == 1:
            raise InvalidPathError("received plan with length of one")

    def find_plan_segment(self, robot_pose) -> tuple[int, int]:
        """(closest, end) indices into :attr:`plan_up_to_constraint` for the robot at ``robot_pose``."""
        self._check_plan()
        self.robot_pose = tuple(float(q) for q in robot_pose[:3])
        plan = self.plan_up_to_constraint
        n = len(plan)
        upper = first_after_integrated_distance(plan, 0, n, self.search_dist)
        closest = upper
        if upper > 0:
            closest = closest_point(plan, 0, upper, *self.robot_pose[:2])
        if n > 1 and closest == n - 1:
            closest = n - 2
        return closest, first_after_integrated_distance(plan, closest, n, self.params.prune_distance)

    def within_inversion_tolerances(self, robot_pose) -> bool:
        """Whether the robot is at the constraint pose (the last of the plan up to it), within the tolerances."""
        last = self.plan_up_to_constraint[-1]
        dist = math.hypot(float(robot_pose[0]) - last[0], float(robot_pose[1]) - last[1])
        return (dist <= self.params.inversion_xy_tolerance
                and abs(shortest_angular_distance(float(robot_pose[2]), last[2])) <= self.params.inversion_yaw_tolerance)

    def transform_local_plan(self, closest: int, end: int, costmap=None) -> np.ndarray:
        """The poses [closest, end) up to the first one outside ``costmap`` (anything with a ``frame``;
        None: no bound), and prune the passed poses. Follows :meth:`find_plan_segment`."""
        if self.robot_pose is None:
            raise RuntimeError("PathHandler.transform_local_plan() called before find_plan_segment()")
        seg = self.plan_up_to_constraint[closest:end]
        if costmap is not None and len(seg):
            f = costmap.frame
            gx, gy = (seg[:, 0] - f.origin_x) / f.resolution, (seg[:, 1] - f.origin_y) / f.resolution
            outside = (seg[:, 0] < f.origin_x) | (seg[:, 1] < f.origin_y) | (gx.astype(np.int64) >= f.width) | (
                gy.astype(np.int64) >= f.height)
            if outside.any():
                seg = seg[:int(np.argmax(outside))]
        local = seg.copy()
        self.plan_up_to_constraint = self.plan_up_to_constraint[closest:]
        if self._constrained and self.constraint_locale and self.within_inversion_tolerances(self.robot_pose):
            self.plan = self.plan[self.constraint_locale:]
            self._cut_at_constraint()
        if not len(local):
            raise InvalidPathError("the pruned plan has no pose inside the local cost map")
        return local

    def prune(self, robot_pose, costmap=None) -> np.ndarray:
        """One control cycle: the local plan the controller follows from ``robot_pose``."""
        closest, end = self.find_plan_segment(robot_pose)
        return self.transform_local_plan(closest, end, costmap)
