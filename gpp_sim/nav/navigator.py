"""The BT navigator: Nav2's default behaviour tree (navigate_to_pose_w_replanning_and_recovery,
built in ``bt.py``) over the planner, controller and behaviour servers.

Perception mode (the default), Nav2 main's semantics, one tree tick per control period:

- ComputePathToPose under a RateController at ``replan_frequency`` (1 Hz) on the latest global
  cost map with the robot's cell cleared; skipped only while the goal is unchanged, the path
  left is shorter than 4 m (IsGoalNearby) and valid on the cost map (ValidatePath). A failure
  whose error code WouldAPlannerRecoveryHelp accepts clears the global cost map and retries once;
- FollowPath: the controller with RPP's collision detection (the command projected ahead on
  the local cost map by :func:`collision_ahead`); a collision ahead holds the robot and
  ``failure_tolerance`` after the last valid command fails with PATIENCE_EXCEEDED
  (NO_VALID_CONTROL at once with 0), the progress checker with FAILED_TO_MAKE_PROGRESS; WouldAControllerRecoveryHelp then clears the local cost
  map and retries once;
- when the pipeline fails with a code either condition accepts, the recovery round robin runs
  its next child: clear both cost maps, Spin ``spin_dist``, Wait ``wait_duration``, BackUp
  ``backup_dist`` at ``backup_speed`` (behaviours of ``behaviors.py``, with their own
  look-ahead collision checks; one that fails hands on to the next). After
  ``number_of_retries`` recoveries, or on a code no recovery helps with, the run ends:
  ``no_plan`` when the planner failed since the last recovery (a clear of the global cost map
  may have let a retry through, onto a path the controller cannot follow), ``stuck`` otherwise.

Humble's tree (``bt: humble``) replans every second whatever the path, runs the recoveries on
any failure (no error-code conditions), has no selectors and backs up at 0.05 m/s; the
behaviours stay main's.

Ground-truth mode (``perception: false``) is the planner-only loop: one plan on the static map,
a replan when the robot strays ``replan_distance`` from it, and the progress checker ends the
run as ``stuck``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any, Callable, Mapping

import numpy as np

from . import bt
from .behaviors import BehaviorServer, BehaviorServerParams, BehaviorStatus
from .footprint_check import CIRCLE, footprint_cost
from .checkers import ProgressChecker
from ..map.costmap import FREE_SPACE, INSCRIBED, LETHAL, NO_INFORMATION, Costmap
from ..errors import ConfigError, InvalidPoseError, NoPathError, NoValidControl
from ..param_reader import read_dataclass
from .path_handler import path_length_from
from .rpp_collision import projected_collision

RECOVERIES = ("clear_costmaps", "spin", "wait", "backup")


@dataclass(frozen=True)
class NavigatorParams:
    """bt_navigator's tree (the XML's numbers), controller_server's collision hold and
    ``behavior_server`` settings (Nav2 names, main's defaults)."""

    perception: bool = True
    bt: str = "main"                  # the tree: Nav2 main's default, or Humble's ("humble")
    replan_frequency: float = 1.0
    number_of_retries: int = 6
    use_collision_detection: bool = True
    max_allowed_time_to_collision_up_to_carrot: float = 1.0
    failure_tolerance: float = 0.3
    spin_dist: float = 1.57
    wait_duration: float = 5.0
    backup_dist: float = 0.30
    backup_speed: float | None = None    # None: the tree's own (main 0.15 m/s, Humble 0.05)
    time_allowance: float = 10.0
    behavior_server: BehaviorServerParams = field(default_factory=BehaviorServerParams)

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "behavior_server":
                if not isinstance(v, BehaviorServerParams):
                    raise ConfigError(f"behavior_server must be a mapping of its settings, got {v!r}")
            elif f.name == "bt":
                if v not in bt.TREES:
                    raise ConfigError(f"bt must be one of {', '.join(bt.TREES)}, got {v!r}")
            elif f.name == "backup_speed" and v is None:
                continue
            elif f.type in ("bool", bool):
                if not isinstance(v, bool):
                    raise ConfigError(f"{f.name} must be true or false, got {v!r}")
            elif f.name == "number_of_retries":
                if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                    raise ConfigError(f"number_of_retries must be an integer >= 0, got {v!r}")
            elif f.name == "failure_tolerance" and v == -1.0 and not isinstance(v, bool):
                continue          # Nav2: -1 waits for ever
            elif isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0 or (
                    v == 0 and f.name not in ("failure_tolerance", "wait_duration", "time_allowance")):
                raise ConfigError(f"{f.name} must be a number > 0, got {v!r}")

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any], *, source: str = "parameters") -> "NavigatorParams":
        """Flat keys; the behaviour server's from the same mapping (flat) or a ``behavior_server``
        mapping."""
        sub = values.get("behavior_server")
        if sub is not None and not isinstance(sub, Mapping):
            raise ConfigError(f"{source}: behavior_server must be a mapping of its settings")
        behavior = BehaviorServerParams.from_mapping({**values, **(sub or {})}, source=source)
        own = {k: v for k, v in values.items() if k != "behavior_server"}
        return read_dataclass(cls, own, source=source, fixed={"behavior_server": behavior})


def collision_ahead(local, pose, v: float, w: float, horizon_m: float, max_time: float,
                    footprint: np.ndarray | None = None) -> bool:
    """RPP's isCollisionImminent on the local cost map (:mod:`gpp_sim.nav.rpp_collision`): the current
    pose, then the command (v, w) projected for up to ``max_time`` s and no farther than
    ``horizon_m`` (the carrot), reversing and turning in place included, each pose judged by the
    ``footprint`` polygon's cost (base frame, (n, 2); None: the cost map's own footprint)."""
    return projected_collision(local, pose, v, w, max_time, horizon_m, footprint)


class PlannerServer:
    """ComputePathToPose and IsPathValid on the latest global cost map (``costmap()``)."""

    def __init__(self, planner, costmap: Callable[[], Costmap], footprint=None):
        self.planner = planner
        self.costmap = costmap
        self.footprint = None if footprint is None else np.asarray(footprint, dtype=np.float64)
        self._last = None      # ((t, pose, goal), cost map, plan): the same request answered once

    def compute(self, t: float, pose, goal):
        """(plan, error code, message): NavFn's clearRobotCell, then the planner; its errors as
        nav2_msgs' ComputePathToPose codes."""
        codes = bt.COMPUTE_PATH
        cm = self.costmap()
        key = (t, tuple(float(v) for v in pose), tuple(goal))
        if self._last is not None and self._last[0] == key and self._last[1] is cm:
            return self._last[2], codes["NONE"], ""
        try:
            plan = self.planner.plan(robot_cell_cleared(cm, pose), start=pose, goal=goal, clearance=False)
        except NoPathError as exc:
            return None, codes["NO_VALID_PATH"], str(exc)
        except InvalidPoseError as exc:
            text = str(exc)
            end = "GOAL" if text.startswith("goal") else "START"
            what = "OUTSIDE_MAP" if "off the map" in text else "OCCUPIED"
            return None, codes[f"{end}_{what}"], text
        self._last = (key, cm, plan)
        return plan, codes["NONE"], ""

    def is_path_valid(self, path) -> bool:
        """IsPathValid with its defaults (max_cost 254, unknown not an obstacle): no pose whose
        footprint (the robot's polygon, else its centre cell) touches a LETHAL cell."""
        cm = self.costmap()
        polygon = CIRCLE if self.footprint is None else self.footprint
        for pose in np.asarray(path, dtype=np.float64)[:, :3]:
            if footprint_cost(cm, pose, polygon, unknown_is_valid=True) >= LETHAL:
                return False
        return True


def robot_cell_cleared(cm: Costmap, pose) -> Costmap:
    """The cost map with the robot's own cell made free, as navfn_ros and global_planner do
    (clearRobotCell) before they plan: scan marks may have reached into it."""
    r, c = cm.frame.world_to_cell(pose[0], pose[1])
    if not cm.frame.contains(r, c) or cm.cost[r, c] < INSCRIBED or cm.cost[r, c] == NO_INFORMATION:
        return cm
    cost = cm.cost.copy()
    cost[r, c] = FREE_SPACE
    return Costmap(cost, cm.frame, cm.params)


class ControllerServer:
    """FollowPath: the controller's command with RPP's collision hold (``failure_tolerance``)
    and the progress checker, failing with nav2_msgs' FollowPath codes."""

    def __init__(self, controller, progress: ProgressChecker, params: NavigatorParams, local=None,
                 footprint=None, on_event: Callable[[float, str, str], None] = lambda *a: None):
        self.controller, self.progress, self.params = controller, progress, params
        self.local, self.footprint, self.on_event = local, footprint, on_event
        self._last_valid = 0.0
        self._blocked = False
        self.cross_track: list[float] = []

    def start(self, t: float, pose) -> None:
        """A new FollowPath goal: the progress checker starts over, and so does the patience."""
        self.progress.reset(pose[:2], t)
        self._last_valid = t
        self._blocked = False

    def set_path(self, poses, costmap) -> None:
        self.controller.reset(poses, costmap)

    def goal_exit(self) -> None:
        """ControllerServer::onGoalExit: a FollowPath goal ends (failed or cancelled); the
        controller's own reset (nav2_core::Controller::reset), where it has one."""
        exit_hook = getattr(self.controller, "on_goal_exit", None)
        if exit_hook is not None:
            exit_hook()

    def compute(self, t: float, pose, meas, dist_to_goal: float):
        """(command, error code, message); code NONE while following. No valid control (the
        controller has no legal command: DWB's NoValidControl, MPPI's failure, or RPP's collision
        ahead) holds the robot: with ``failure_tolerance`` > 0 (or -1, for ever) a zero command
        until that long has passed since the last valid one, then PATIENCE_EXCEEDED; with 0
        NO_VALID_CONTROL at once."""
        codes = bt.FOLLOW_PATH
        if self.local is not None and not getattr(self.local, "current", True):
            # waitForCostmap: no command is computed on a just-cleared local cost map (the robot
            # holds still) until its next update has re-marked what the sensors still see
            return (0.0, 0.0), codes["NONE"], ""
        if self.progress.update(t, pose, dist_to_goal):
            return (0.0, 0.0), codes["FAILED_TO_MAKE_PROGRESS"], (
                f"no progress: moved less than {self.progress.radius} m in {self.progress.allowance} s")
        try:
            cmd = self.controller.command(pose, meas, t)
        except NoValidControl as exc:
            return self._hold(t, "no_valid_control", f"no valid control: {exc}")
        self.cross_track.append(float(self.controller.cross_track_error))
        failure = getattr(self.controller, "failure", None)
        if failure:
            return self._hold(t, "no_valid_control", f"no valid control: {failure}")
        p = self.params
        # RPP's isCollisionImminent, every command (DWB and MPPI have none: their critics and the
        # collision monitor judge obstacles, as in Nav2)
        if p.use_collision_detection and self.local is not None and getattr(self.controller, "collision_ahead_check",
                                                                            False):
            carrot = getattr(self.controller, "carrot", None)
            horizon = math.hypot(carrot[0] - pose[0], carrot[1] - pose[1]) if carrot is not None else math.inf
            # the cost map's footprint (robot_radius: its centre cell) as Nav2 checks it; a turn in place
            # (Nav2's own turning branch) with the robot's polygon, whose corners sweep past robot_radius
            turning = abs(cmd[0]) < 0.01 and abs(cmd[1]) > 0.01
            if collision_ahead(self.local, pose, cmd[0], cmd[1], horizon, p.max_allowed_time_to_collision_up_to_carrot,
                               self.footprint if turning else None):
                return self._hold(t, "collision_ahead", "collision ahead")
        self._blocked = False
        self._last_valid = t
        return cmd, codes["NONE"], ""

    def _hold(self, t: float, kind: str, why: str):
        """A zero command while the controller server's patience lasts, then its failure code."""
        codes = bt.FOLLOW_PATH
        if not self._blocked:
            self._blocked = True
            self.on_event(t, kind, f"{why} on the local cost map: holding" if kind == "collision_ahead"
                          else f"{why}: holding")
        tol = self.params.failure_tolerance
        if tol == 0.0:
            return (0.0, 0.0), codes["NO_VALID_CONTROL"], why
        if tol != -1.0 and t - self._last_valid > tol:
            return (0.0, 0.0), codes["PATIENCE_EXCEEDED"], f"{why}: controller patience exceeded"
        return (0.0, 0.0), codes["NONE"], ""


# --------------------------------------------------------------------------- the tree's actions

class ComputePathToPose(bt.ActionNode):
    def __init__(self, nav: "Navigator", name="", **ports):
        super().__init__(name, **ports)
        self.nav = nav

    def on_running(self, bb):
        nav = self.nav
        plan, code, msg = nav.planner_server.compute(bb["clock"], bb["pose"], self.get(bb, "goal"))
        self.set(bb, "error_code_id", code)
        self.set(bb, "error_msg", msg)
        if plan is None:
            nav.planner_failed = True
            nav.message = msg
            nav.on_event(bb["clock"], "planner_failed", f"planning failed (code {code}): {msg}")
            return bt.FAILURE
        nav.accept_plan(bb["clock"], plan)
        self.set(bb, "path", nav.poses)
        return bt.SUCCESS


class FollowPath(bt.ActionNode):
    def __init__(self, nav: "Navigator", name="", **ports):
        super().__init__(name, **ports)
        self.nav = nav
        self.path = None

    def on_start(self, bb):
        self.nav.controller_server.start(bb["clock"], bb["pose"])
        self.path = None
        return bt.RUNNING

    def on_running(self, bb):
        nav = self.nav
        path = self.get(bb, "path")
        if path is not self.path:      # a new plan: the controller server's updateGlobalPath
            self.path = path
            nav.controller_server.set_path(path, nav.costmap)
        cmd, code, msg = nav.controller_server.compute(bb["clock"], bb["pose"], bb["meas"], bb["dist_to_goal"])
        bb["cmd_vel"] = cmd
        if code != bt.FOLLOW_PATH["NONE"]:
            self.set(bb, "error_code_id", code)
            self.set(bb, "error_msg", msg)
            nav.message = msg
            nav.on_event(bb["clock"], "controller_failed", f"FollowPath failed (code {code}): {msg}")
            nav.controller_server.goal_exit()
            return bt.FAILURE
        return bt.RUNNING

    def on_halt(self):
        self.nav.controller_server.goal_exit()


class ClearEntireCostmap(bt.ActionNode):
    def __init__(self, nav: "Navigator", name="", **ports):
        super().__init__(name, **ports)
        self.nav = nav

    def on_running(self, bb):
        which = str(self.ports.get("service_name", ""))
        cm = self.nav.global_cm if which.startswith("global") else self.nav.local
        if cm is not None:
            cm.clear()
        return bt.SUCCESS


class _BehaviorAction(bt.ActionNode):
    """A behaviour server action: the goal from the ports, one server step per tick."""

    behavior = ""

    def __init__(self, nav: "Navigator", name="", **ports):
        super().__init__(name, **ports)
        self.nav = nav

    def goal(self, bb) -> dict:
        raise NotImplementedError

    def on_start(self, bb):
        result = self.nav.behavior_server.start(self.behavior, self.goal(bb), bb["clock"], bb["pose"])
        if result.status is BehaviorStatus.FAILED:
            return self._finish(bb, result)
        return bt.RUNNING

    def on_running(self, bb):
        result, cmd = self.nav.behavior_server.step(bb["clock"], bb["pose"])
        bb["cmd_vel"] = cmd
        if result.status is BehaviorStatus.RUNNING:
            return bt.RUNNING
        return self._finish(bb, result)

    def _finish(self, bb, result):
        self.set(bb, "error_code_id", result.error_code)
        self.set(bb, "error_msg", result.error_msg)
        ok = result.status is BehaviorStatus.SUCCEEDED
        self.nav.on_event(bb["clock"], "recovery_done" if ok else "recovery_failed",
                          f"{self.behavior} {'finished' if ok else 'failed: ' + result.error_msg}")
        return bt.SUCCESS if ok else bt.FAILURE

    def on_halt(self):
        self.nav.behavior_server.cancel()


class Spin(_BehaviorAction):
    behavior = "spin"

    def goal(self, bb):
        return {"target_yaw": float(self.get(bb, "spin_dist")), "time_allowance": self.nav.params.time_allowance}


class Wait(_BehaviorAction):
    behavior = "wait"

    def goal(self, bb):
        return {"time": float(self.get(bb, "wait_duration"))}


class BackUp(_BehaviorAction):
    behavior = "backup"

    def goal(self, bb):
        return {"target_x": float(self.get(bb, "backup_dist")), "speed": float(self.get(bb, "backup_speed")),
                "time_allowance": self.nav.params.time_allowance}


_ACTIONS = {c.__name__: c for c in (ComputePathToPose, FollowPath, ClearEntireCostmap, Spin, Wait, BackUp)}
_RECOVERY_KIND = {"ClearingActions": "clear_costmaps", "Spin": "spin", "Wait": "wait", "BackUp": "backup"}


class Navigator:
    """Turns poses into commands by ticking the tree; reports replans, recoveries and the status
    that ends a run (``no_plan`` or ``stuck``), through ``on_event(t, kind, text)``."""

    def __init__(self, *, planner, controller, goal, params: NavigatorParams, global_costmap, local=None,
                 static_costmap=None, progress: ProgressChecker, replan_distance: float, max_replans: int,
                 reach_m: float, on_event: Callable[[float, str, str], None], footprint=None):
        """``footprint``: the robot's polygon (base frame, (n, 2)) for the collision checks of turns
        in place and of the behaviours; None checks forward motion only."""
        self.planner, self.controller, self.goal = planner, controller, tuple(goal)
        self.footprint = None if footprint is None else np.asarray(footprint, dtype=np.float64)
        self.params = params
        self.global_cm = global_costmap   # GlobalCostmap (perception) or None
        self.static_costmap = static_costmap
        self.local = local
        self.progress = progress
        self.replan_distance, self.max_replans = replan_distance, max_replans
        self.reach_m = reach_m
        self.on_event = on_event
        self.poses = np.zeros((0, 3))
        self.plan = None
        self.replans = 0
        self.plans = 0
        self.planning_time_total_s = 0.0
        self.recoveries: list[str] = []
        self.status: str | None = None
        self.message = ""
        self.planner_server = PlannerServer(planner, lambda: self.costmap, self.footprint)
        if local is not None and hasattr(controller, "set_local_costmap"):   # DWB's critics read it
            controller.set_local_costmap(local, self.footprint)
        if local is not None and hasattr(controller, "bind_local_costmap"):  # MPPI's critics read it
            controller.bind_local_costmap(local)
        self.controller_server = ControllerServer(controller, progress, params, local, self.footprint, on_event)
        self.behavior_server = BehaviorServer(params.behavior_server, local=local, footprint=self.footprint)
        self.bb = bt.Blackboard(goal=self.goal, planner_server=self.planner_server, clock=0.0)
        self.planner_failed = False     # since the last recovery: an abort is then no_plan
        self._tree = self._tick = None

    @property
    def tree(self) -> bt.Node:
        """The behaviour tree (``params.bt``), built at its first use: an episode driven by outside
        commands never ticks it."""
        if self._tree is None:
            self._build_tree()
        return self._tree

    def _build_tree(self):
        """Build the tree; its steady tick."""
        p = self.params
        build, backup_speed = bt.TREES[p.bt]
        self._tree = build(
            {tag: (lambda cls: lambda name="", **ports: cls(self, name, **ports))(cls) for tag, cls in _ACTIONS.items()},
            number_of_retries=p.number_of_retries, replan_hz=p.replan_frequency,
            spin_dist=p.spin_dist, wait_duration=p.wait_duration, backup_dist=p.backup_dist,
            backup_speed=backup_speed if p.backup_speed is None else p.backup_speed,
            on_recovery=self._recovery_started)
        self._tick = bt.SteadyTick(self._tree).tick
        return self._tick

    @property
    def costmap(self):
        return self.global_cm.costmap if self.global_cm is not None else self.static_costmap

    @property
    def cross_track(self) -> list[float]:
        return self.controller_server.cross_track

    def accept_plan(self, t: float, plan) -> None:
        """A plan from the planner server becomes the path (counted once, however often reused)."""
        if plan is self.plan:
            return
        self.plans += 1
        self.planning_time_total_s += float(plan.planning_time_s)
        first = self.plan is None
        self.plan = plan
        self.poses = np.asarray(plan.poses, dtype=np.float64)
        if not first:
            self.replans += 1
            # nav2_util's calculate_path_length (the plan's own length sums by numpy: the same to ~1e-13 m)
            self.on_event(t, "replan", f"replan {self.replans}: {len(self.poses)} poses, "
                                       f"{path_length_from(self.poses):.2f} m")

    def _recovery_started(self, node: bt.Node) -> None:
        self.planner_failed = False
        kind = _RECOVERY_KIND.get(node.name, node.name)
        self.recoveries.append(kind)
        self.on_event(self.bb["clock"], "recovery", f"recovery {len(self.recoveries)}: {kind}")

    def start(self, t: float, pose):
        """The first plan (NoPathError propagates: the run is ``no_plan``); the tree's first tick
        at the same instant and pose gets this plan from the planner server."""
        if not self.params.perception:
            plan = self.planner.plan(self.costmap, start=pose, goal=self.goal, clearance=False)
            self._set_ground_truth_plan(plan)
            self.plans, self.planning_time_total_s = 1, float(plan.planning_time_s)
            return plan
        plan, code, msg = self.planner_server.compute(t, pose, self.goal)
        if plan is None:
            raise NoPathError(msg) if code == bt.COMPUTE_PATH["NO_VALID_PATH"] else InvalidPoseError(msg)
        self.accept_plan(t, plan)
        return plan

    def clear_costmaps(self) -> None:
        if self.global_cm is not None:
            self.global_cm.clear()
        if self.local is not None:
            self.local.clear()

    def command(self, t: float, pose, meas, dist_to_goal: float) -> tuple[float, float]:
        """The command for this control tick; sets ``status`` when the run must end."""
        if not self.params.perception:
            return self._ground_truth(t, pose, meas, dist_to_goal)
        bb = self.bb
        bb.update(clock=float(t), pose=(float(pose[0]), float(pose[1]), float(pose[2])), meas=meas,
                  dist_to_goal=float(dist_to_goal), cmd_vel=(0.0, 0.0))
        s = (self._tick or self._build_tree())(bb)
        if s is bt.FAILURE:
            self.status = "no_plan" if self.planner_failed else "stuck"
            self.on_event(t, "aborted", f"navigation aborted after {len(self.recoveries)} recoveries: {self.message}")
            return (0.0, 0.0)
        return bb["cmd_vel"]

    # ------------------------------------------------------------ ground truth
    def _set_ground_truth_plan(self, plan) -> None:
        self.plan = plan
        self.poses = np.asarray(plan.poses, dtype=np.float64)
        self.controller.reset(self.poses, self.costmap)

    def _ground_truth(self, t, pose, meas, dist_to_goal) -> tuple[float, float]:
        cmd = self._command_or_stop(t, pose, meas)
        err = float(self.controller.cross_track_error)
        self.cross_track.append(err)
        if err > self.replan_distance and self.replans < self.max_replans:
            self.replans += 1
            try:
                plan = self.planner.plan(self.costmap, start=pose, goal=self.goal, clearance=False)
            except (NoPathError, InvalidPoseError) as exc:
                self.on_event(t, "replan_failed", f"replan {self.replans} failed: {exc}")
            else:
                self._set_ground_truth_plan(plan)
                self.plans += 1
                self.planning_time_total_s += float(plan.planning_time_s)
                cmd = self._command_or_stop(t, pose, meas)
                self.on_event(t, "replan", f"replan {self.replans}: {err:.2f} m off the plan")
        if self.progress.update(t, pose, dist_to_goal):
            self.status = "stuck"
            self.message = (f"moved less than {self.progress.radius} m in {self.progress.allowance} s at "
                            f"({pose[0]:.2f}, {pose[1]:.2f})")
        return cmd

    def settle_command(self, t, pose, meas) -> tuple[float, float]:
        """The controller's command once the goal checker accepts the pose (Nav2's FollowPath has
        succeeded then: no tree, no progress checker), while the robot comes to rest at the goal."""
        return self._command_or_stop(t, pose, meas)

    def _command_or_stop(self, t, pose, meas) -> tuple[float, float]:
        """Without recoveries (ground truth) a controller with no legal command stops the robot;
        the progress checker decides."""
        try:
            cmd = self.controller.command(pose, meas, t)
        except NoValidControl:
            return (0.0, 0.0)
        return (0.0, 0.0) if getattr(self.controller, "failure", None) else cmd
