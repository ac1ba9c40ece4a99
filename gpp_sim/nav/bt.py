"""A small behaviour-tree engine with the node types of Nav2's default navigation tree.

Semantics are BehaviorTree.CPP v4's (Sequence, Fallback, ReactiveSequence, ReactiveFallback,
Inverter) and nav2_behavior_tree's (RecoveryNode, PipelineSequence, RateController,
RoundRobin, the selectors, GlobalUpdatedGoal, GoalUpdated, IsGoalNearby, TruncatePathLocal,
ValidatePath and the Would*RecoveryHelp conditions on error codes). Nodes share a
``Blackboard`` (a dict: ``goal``, ``path``, error codes, ...). A node's status stays what its
last tick returned until its parent resets it (IDLE); ``halt`` stops a RUNNING node.

The tree is ticked once per control period; ``clock`` on the blackboard is the simulated time
(RateController measures its period with it). The actions that talk to Nav2's servers
(ComputePathToPose, FollowPath, ClearEntireCostmap, Spin, Wait, BackUp) live in
``navigator.py``: they subclass :class:`ActionNode` and return RUNNING / SUCCESS / FAILURE
with the servers' error codes on the blackboard.
"""

from __future__ import annotations

import enum
import math
import xml.etree.ElementTree as ET
from typing import Any, Callable, Iterable

from .path_handler import closest_point, first_after_integrated_distance, path_length_below


class Status(enum.Enum):
    IDLE = "IDLE"
    RUNNING = "RUNNING"
    SUCCESS = "SUCCESS"
    FAILURE = "FAILURE"


IDLE, RUNNING, SUCCESS, FAILURE = Status.IDLE, Status.RUNNING, Status.SUCCESS, Status.FAILURE

# nav2_msgs error codes (ComputePathToPose.action, FollowPath.action)
COMPUTE_PATH = {"NONE": 0, "UNKNOWN": 200, "INVALID_PLANNER": 201, "TF_ERROR": 202, "START_OUTSIDE_MAP": 203,
                "GOAL_OUTSIDE_MAP": 204, "START_OCCUPIED": 205, "GOAL_OCCUPIED": 206, "TIMEOUT": 207,
                "NO_VALID_PATH": 208}
FOLLOW_PATH = {"NONE": 0, "UNKNOWN": 100, "INVALID_CONTROLLER": 101, "TF_ERROR": 102, "INVALID_PATH": 103,
               "PATIENCE_EXCEEDED": 104, "FAILED_TO_MAKE_PROGRESS": 105, "NO_VALID_CONTROL": 106,
               "CONTROLLER_TIMED_OUT": 107}
#: the codes WouldAPlannerRecoveryHelp / WouldAControllerRecoveryHelp accept
PLANNER_RECOVERY_CODES = frozenset({COMPUTE_PATH["UNKNOWN"], COMPUTE_PATH["NO_VALID_PATH"], COMPUTE_PATH["TIMEOUT"]})
CONTROLLER_RECOVERY_CODES = frozenset({FOLLOW_PATH["UNKNOWN"], FOLLOW_PATH["PATIENCE_EXCEEDED"],
                                       FOLLOW_PATH["FAILED_TO_MAKE_PROGRESS"], FOLLOW_PATH["NO_VALID_CONTROL"]})


class Blackboard(dict):
    """Keys shared by the nodes of one tree (``{path}`` in the XML is ``bb["path"]``)."""


class Node:
    """A tree node: ``tick`` runs ``_tick`` and records its status."""

    children: tuple["Node", ...] = ()

    def __init__(self, name: str = ""):
        self.name = name or type(self).__name__
        self.status = IDLE

    def tick(self, bb: Blackboard) -> Status:
        self.status = self._tick(bb)
        return self.status

    def _tick(self, bb: Blackboard) -> Status:
        raise NotImplementedError

    def halt(self) -> None:
        """Stop a RUNNING node (and its running children) and reset it to IDLE."""
        for c in self.children:
            halt_child(c)
        self.status = IDLE

    def attributes(self) -> dict[str, str]:
        """The XML attributes this node stands for (compared with a parsed tree)."""
        return {}

    def shape(self):
        """(tag, attributes, children's shapes): what the XML nesting says."""
        return (type(self).__name__, self.attributes(), tuple(c.shape() for c in self.children))


def halt_child(c: Node) -> None:
    """BehaviorTree.CPP's haltChild: halt a RUNNING child, then reset its status to IDLE."""
    if c.status is RUNNING:
        c.halt()
    c.status = IDLE


class Control(Node):
    def __init__(self, children: Iterable[Node], name: str = ""):
        super().__init__(name)
        self.children = tuple(children)

    def reset_children(self) -> None:
        for c in self.children:
            halt_child(c)

    def halt_from(self, i: int) -> None:
        for c in self.children[i:]:
            halt_child(c)


class _WithMemory(Control):
    """A control node with memory: a RUNNING child is resumed on the next tick; the first child
    that returns ``decides`` ends the node with it, and all children done give ``otherwise``."""

    decides, otherwise = FAILURE, SUCCESS

    def __init__(self, children, name=""):
        super().__init__(children, name)
        self.index = 0

    def _tick(self, bb):
        while self.index < len(self.children):
            s = self.children[self.index].tick(bb)
            if s is RUNNING:
                return RUNNING
            if s is self.decides:
                self.reset_children()
                self.index = 0
                return s
            self.index += 1
        self.reset_children()
        self.index = 0
        return self.otherwise

    def halt(self):
        super().halt()
        self.index = 0


class Sequence(_WithMemory):
    """Sequence with memory: a RUNNING child is resumed on the next tick; FAILURE restarts from
    the first child."""

    decides, otherwise = FAILURE, SUCCESS


class Fallback(_WithMemory):
    """Fallback with memory: the first child that does not fail decides."""

    decides, otherwise = SUCCESS, FAILURE


class _Reactive(Control):
    """Every tick from the first child: a RUNNING child halts the others; the first child that
    returns ``decides`` ends the node with it, and all children done give ``otherwise``."""

    decides, otherwise = FAILURE, SUCCESS

    def _tick(self, bb):
        for i, c in enumerate(self.children):
            s = c.tick(bb)
            if s is RUNNING:
                for j, o in enumerate(self.children):
                    if j != i:
                        halt_child(o)
                return RUNNING
            if s is self.decides:
                self.reset_children()
                return s
        self.reset_children()
        return self.otherwise


class ReactiveSequence(_Reactive):
    """Every tick from the first child: a failure anywhere fails it at once."""

    decides, otherwise = FAILURE, SUCCESS


class ReactiveFallback(_Reactive):
    """Every tick from the first child: a success anywhere (e.g. GoalUpdated) halts the rest."""

    decides, otherwise = SUCCESS, FAILURE


class PipelineSequence(Control):
    """nav2's PipelineSequence: every tick from the first child; a child still RUNNING before the
    last one that ran is passed over (the planner's RateController while FollowPath runs); any
    failure halts all and fails."""

    def __init__(self, children, name=""):
        super().__init__(children, name)
        self.last = 0

    def _tick(self, bb):
        for i, c in enumerate(self.children):
            s = c.tick(bb)
            if s is FAILURE:
                self.reset_children()
                self.last = 0
                return FAILURE
            if s is RUNNING and i >= self.last:
                self.last = i
                return RUNNING
        self.reset_children()
        self.last = 0
        return SUCCESS

    def halt(self):
        super().halt()
        self.last = 0


class RecoveryNode(Control):
    """nav2's RecoveryNode: tick the first child; when it fails tick the second (the recovery)
    and, if that succeeds, the first again in the same tick, up to ``number_of_retries`` times."""

    def __init__(self, children, number_of_retries: int = 1, name=""):
        super().__init__(children, name)
        if len(self.children) != 2:
            raise ValueError("RecoveryNode takes exactly two children")
        self.number_of_retries = int(number_of_retries)
        self.retry_count = 0
        self.index = 0

    def attributes(self):
        return {"number_of_retries": str(self.number_of_retries), "name": self.name}

    def _tick(self, bb):
        while self.retry_count <= self.number_of_retries:
            s = self.children[self.index].tick(bb)
            if s is RUNNING:
                return RUNNING
            if self.index == 0:
                if s is SUCCESS:
                    self.halt()
                    return SUCCESS
                if self.retry_count < self.number_of_retries:
                    halt_child(self.children[0])
                    self.index = 1
                    continue
                self.halt()
                return FAILURE
            if s is SUCCESS:
                halt_child(self.children[1])
                self.retry_count += 1
                self.index = 0
                continue
            self.halt()
            return FAILURE
        self.halt()
        return FAILURE

    def halt(self):
        super().halt()
        self.retry_count = 0
        self.index = 0


class RoundRobin(Control):
    """nav2's RoundRobin: tick the current child; on success move on (wrapping) and succeed; on
    failure try the next, failing when every child failed in a row. ``on_start(child)`` is told
    when a child is ticked while not running (the navigator counts recoveries with it)."""

    def __init__(self, children, name="", on_start: Callable[[Node], None] | None = None):
        super().__init__(children, name)
        self.index = 0
        self.failed = 0
        self.on_start = on_start

    def attributes(self):
        return {"name": self.name}

    def _tick(self, bb):
        n = len(self.children)
        while self.failed < n:
            child = self.children[self.index]
            if child.status is not RUNNING and self.on_start is not None:
                self.on_start(child)
            s = child.tick(bb)
            if s is not RUNNING:
                self.index = (self.index + 1) % n
            if s is SUCCESS:
                self.failed = 0
                self.reset_children()
                return SUCCESS
            if s is RUNNING:
                return RUNNING
            self.failed += 1
        self.halt()
        return FAILURE

    def halt(self):
        super().halt()
        self.index = 0
        self.failed = 0


class Decorator(Node):
    def __init__(self, child: Node, name: str = ""):
        super().__init__(name)
        self.children = (child,)

    @property
    def child(self) -> Node:
        return self.children[0]


class Inverter(Decorator):
    def _tick(self, bb):
        s = self.child.tick(bb)
        if s is RUNNING:
            return RUNNING
        halt_child(self.child)
        return FAILURE if s is SUCCESS else SUCCESS


class RateController(Decorator):
    """nav2's RateController: tick the child on the first tick after starting from IDLE, while it
    runs, and once ``1 / hz`` seconds (blackboard ``clock``) passed since it last succeeded;
    RUNNING in between."""

    def __init__(self, child, hz: float = 10.0, name=""):
        super().__init__(child, name)
        self.hz = float(hz)
        self.start = 0.0
        self.first_time = True

    def attributes(self):
        return {"hz": str(self.hz)}

    def _tick(self, bb):
        now = float(bb["clock"])
        if self.status in (IDLE,):
            self.start = now
            self.first_time = True
        self.status = RUNNING
        if self.first_time or self.child.status is RUNNING or now - self.start >= 1.0 / self.hz - 1e-9:
            self.first_time = False
            s = self.child.tick(bb)
            if s is SUCCESS:
                self.start = now
            return s
        return RUNNING


class Leaf(Node):
    """Condition or action; ``ports`` are its XML attributes (blackboard keys in braces)."""

    def __init__(self, name: str = "", **ports: Any):
        super().__init__(name)
        self.ports = ports
        #: port -> blackboard key, for the ports written ``{key}``
        self._keys = {k: v[1:-1] for k, v in ports.items() if isinstance(v, str) and v.startswith("{")
                      and v.endswith("}")}

    def attributes(self):
        out = {k: str(v) for k, v in self.ports.items()}
        if self.name != type(self).__name__:
            out["name"] = self.name
        return out

    def get(self, bb: Blackboard, port: str, default: Any = None) -> Any:
        """A port's value: ``{key}`` reads the blackboard, anything else is the literal."""
        key = self._keys.get(port)
        if key is not None:
            return bb.get(key, default)
        return self.ports.get(port, default)

    def set(self, bb: Blackboard, port: str, value: Any) -> None:
        key = self._keys.get(port)
        if key is not None:
            bb[key] = value


class Selector(Leaf):
    """PlannerSelector, ControllerSelector, ...: write the default plugin name to the output key
    (no topic selects another in a simulation) and succeed."""

    key = ""

    def __init__(self, name="", **ports):
        super().__init__(name, **ports)
        self._out = self._keys.get(f"selected_{self.key}")
        self._default = self.ports.get(f"default_{self.key}")

    def _tick(self, bb):
        if self._out is not None:
            bb[self._out] = self._default
        return SUCCESS


class ProgressCheckerSelector(Selector):
    key = "progress_checker"


class GoalCheckerSelector(Selector):
    key = "goal_checker"


class PathHandlerSelector(Selector):
    key = "path_handler"


class ControllerSelector(Selector):
    key = "controller"


class PlannerSelector(Selector):
    key = "planner"


class GlobalUpdatedGoal(Leaf):
    """SUCCESS on its first tick ever and whenever ``goal`` changed since it last looked."""

    def __init__(self, name="", **ports):
        super().__init__(name, **ports)
        self.first_time = True
        self.goal = None

    def _tick(self, bb):
        goal = bb.get("goal")
        if self.first_time:
            self.first_time = False
            self.goal = goal
            return SUCCESS
        if goal != self.goal:
            self.goal = goal
            return SUCCESS
        return FAILURE


class GoalUpdated(Leaf):
    """FAILURE on the tick it starts (latching the goal), then SUCCESS when ``goal`` changed."""

    def __init__(self, name="", **ports):
        super().__init__(name, **ports)
        self.goal = None

    def _tick(self, bb):
        goal = bb.get("goal")
        if self.status is IDLE:
            self.goal = goal
            return FAILURE
        if goal != self.goal:
            self.goal = goal
            return SUCCESS
        return FAILURE


class _ClosestPose:
    """The closest-pose search IsGoalNearby and TruncatePathLocal share: from the last closest
    pose, bounded by ``max_robot_pose_search_dist`` of path (pruning) when it is finite and >= 0."""

    def __init__(self):
        self.path_id = None
        self.begin = 0

    def find(self, path, pose, search_dist: float) -> int:
        xy = path[:, :2]
        pruning = math.isfinite(search_dist) and search_dist >= 0.0
        if not pruning or id(path) != self.path_id:
            self.path_id, self.begin = id(path), 0
        end = first_after_integrated_distance(xy, self.begin, len(xy), search_dist) if pruning else len(xy)
        i = closest_point(xy, self.begin, end, pose[0], pose[1])
        if pruning:
            self.begin = i
        return i


class IsGoalNearby(Leaf):
    """SUCCESS when the path left from the pose closest to the robot is shorter than
    ``proximity_threshold`` (the closest pose is searched ``max_robot_pose_search_dist`` ahead of
    the last one)."""

    def __init__(self, name="", **ports):
        super().__init__(name, **ports)
        self.closest = _ClosestPose()

    def _tick(self, bb):
        path = self.get(bb, "path")
        if path is None or len(path) == 0:
            return FAILURE
        i = self.closest.find(path, bb["pose"], float(self.get(bb, "max_robot_pose_search_dist", -1.0)))
        return SUCCESS if path_length_below(path, i, float(self.get(bb, "proximity_threshold"))) else FAILURE


class TruncatePathLocal(Leaf):
    """The part of ``input_path`` from ``distance_backward`` behind the pose closest to the robot to
    ``distance_forward`` ahead of it; a negative ``distance_forward`` keeps the path to its end."""

    def __init__(self, name="", **ports):
        super().__init__(name, **ports)
        self.closest = _ClosestPose()

    def _tick(self, bb):
        path = self.get(bb, "input_path")
        if path is None or len(path) == 0:
            self.set(bb, "output_path", path)
            return SUCCESS
        i = self.closest.find(path, bb["pose"], float(self.get(bb, "max_robot_pose_search_dist", math.inf)))
        fwd = float(self.get(bb, "distance_forward", 8.0))
        end = first_after_integrated_distance(path, i, len(path), fwd) if fwd >= 0 else len(path)
        back = float(self.get(bb, "distance_backward", 4.0))
        rev = path[i::-1]
        start = i + 1 - first_after_integrated_distance(rev, 0, len(rev), back)
        self.set(bb, "output_path", path[start:end])
        return SUCCESS


class ValidatePath(Leaf):
    """IsPathValid: asks the planner server (blackboard ``planner_server``) whether ``path`` is
    still free on the global cost map."""

    def _tick(self, bb):
        path = self.get(bb, "path")
        if path is None or len(path) == 0:
            return FAILURE
        return SUCCESS if bb["planner_server"].is_path_valid(path) else FAILURE


class AreErrorCodesPresent(Leaf):
    codes: frozenset = frozenset()

    def _tick(self, bb):
        return SUCCESS if self.get(bb, "error_code") in self.codes else FAILURE


class WouldAPlannerRecoveryHelp(AreErrorCodesPresent):
    codes = PLANNER_RECOVERY_CODES


class WouldAControllerRecoveryHelp(AreErrorCodesPresent):
    codes = CONTROLLER_RECOVERY_CODES


class ActionNode(Leaf):
    """An action on a server: ``on_start`` when ticked from IDLE (FAILURE refuses), ``on_running``
    every tick after, ``on_halt`` when halted while RUNNING."""

    _pending: Status | None = None    # on_running's result, already computed this tick (SteadyTick)

    def _tick(self, bb):
        if self._pending is not None:
            s, self._pending = self._pending, None
            return s
        if self.status is not RUNNING:
            s = self.on_start(bb)
            if s is not RUNNING:
                return s
        return self.on_running(bb)

    def on_start(self, bb) -> Status:
        return RUNNING

    def on_running(self, bb) -> Status:
        raise NotImplementedError

    def halt(self):
        if self.status is RUNNING:
            self.on_halt()
        self.status = IDLE

    def on_halt(self) -> None:
        pass


class SteadyTick:
    """``root.tick(bb)``, shortened while the tree only waits on its follow action.

    Both default trees are RecoveryNode[PipelineSequence[selectors..., RateController(s), RecoveryNode[
    action, ...]], ...]. While the pipeline runs its last child, every selector has written its
    constant, no RateController is due and the follow action runs, a full tick changes no node's
    state and its only effect is the action's ``on_running``: that is called alone. When it does
    not return RUNNING the full tick follows, with the action answering the result it already
    computed (the selectors and the rate controllers it ticks first have no effect then either),
    so the outcome is the full tick's in every case. Another shape ticks in full."""

    def __init__(self, root: Node):
        self.root = root
        self._parts = None
        pipe = root.children[0] if isinstance(root, RecoveryNode) else None
        if isinstance(pipe, PipelineSequence) and len(pipe.children) >= 2:
            *before, follow = pipe.children
            if (isinstance(follow, RecoveryNode) and isinstance(follow.children[0], ActionNode)
                    and all(isinstance(c, (Selector, RateController)) for c in before)):
                self._parts = (pipe, follow, follow.children[0], [c for c in before if isinstance(c, Selector)],
                               [c for c in before if isinstance(c, RateController)])

    def _steady(self, bb) -> bool:
        root = self.root
        pipe, follow, action, selectors, rates = self._parts
        if not (root.status is RUNNING and root.index == 0 and root.retry_count <= root.number_of_retries
                and pipe.status is RUNNING and pipe.last == len(pipe.children) - 1
                and follow.status is RUNNING and follow.index == 0
                and follow.retry_count <= follow.number_of_retries and action.status is RUNNING):
            return False
        for sel in selectors:
            if sel.status is not SUCCESS or (sel._out is not None and bb.get(sel._out) != sel._default):
                return False
        now = float(bb["clock"])
        for rc in rates:
            if (rc.status is not RUNNING or rc.first_time or rc.child.status is RUNNING
                    or now - rc.start >= 1.0 / rc.hz - 1e-9):
                return False
        return True

    def tick(self, bb) -> Status:
        if self._parts is not None and self._steady(bb):
            action = self._parts[2]
            s = action.on_running(bb)
            if s is RUNNING:
                return RUNNING
            action._pending = s
            try:
                return self.root.tick(bb)
            finally:
                action._pending = None
        return self.root.tick(bb)


# --------------------------------------------------------------------------- the default tree

def navigate_to_pose_w_replanning_and_recovery(actions: dict[str, Callable[..., Node]], *,
                                               number_of_retries: int = 6, replan_hz: float = 1.0,
                                               spin_dist: float = 1.57, wait_duration: float = 5.0,
                                               backup_dist: float = 0.30, backup_speed: float = 0.15,
                                               on_recovery: Callable[[Node], None] | None = None) -> Node:
    """nav2_bt_navigator/behavior_trees/navigate_to_pose_w_replanning_and_recovery.xml, node for
    node. ``actions`` builds the server actions by tag (ComputePathToPose, FollowPath,
    ClearEntireCostmap, Spin, Wait, BackUp) from (name, ports); the numbers are the XML's."""
    def act(tag, name="", **ports):
        return actions[tag](name, **ports)

    compute = RecoveryNode([
        Fallback([
            ReactiveSequence([
                Inverter(GlobalUpdatedGoal()),
                IsGoalNearby(path="{path}", proximity_threshold="4.0", max_robot_pose_search_dist="1.5"),
                TruncatePathLocal(input_path="{path}", output_path="{remaining_path}", distance_forward="-1",
                                  distance_backward="0.0"),
                ValidatePath(path="{remaining_path}"),
            ], name="CheckIfNewPathNeeded"),
            act("ComputePathToPose", goal="{goal}", path="{path}", planner_id="{selected_planner}",
                error_code_id="{compute_path_error_code}", error_msg="{compute_path_error_msg}"),
        ], name="FallbackComputePathToPose"),
        Sequence([
            WouldAPlannerRecoveryHelp(error_code="{compute_path_error_code}"),
            act("ClearEntireCostmap", "ClearGlobalCostmap-Context",
                service_name="global_costmap/clear_entirely_global_costmap"),
        ]),
    ], number_of_retries=1, name="ComputePathToPose")
    follow = RecoveryNode([
        act("FollowPath", path="{path}", controller_id="{selected_controller}",
            error_code_id="{follow_path_error_code}", error_msg="{follow_path_error_msg}",
            tracking_feedback="{tracking_feedback}"),
        Sequence([
            WouldAControllerRecoveryHelp(error_code="{follow_path_error_code}"),
            act("ClearEntireCostmap", "ClearLocalCostmap-Context",
                service_name="local_costmap/clear_entirely_local_costmap"),
        ]),
    ], number_of_retries=1, name="FollowPath")
    pipeline = PipelineSequence([
        ProgressCheckerSelector(selected_progress_checker="{selected_progress_checker}",
                                default_progress_checker="progress_checker", topic_name="progress_checker_selector"),
        GoalCheckerSelector(selected_goal_checker="{selected_goal_checker}",
                            default_goal_checker="general_goal_checker", topic_name="goal_checker_selector"),
        PathHandlerSelector(selected_path_handler="{selected_path_handler}", default_path_handler="PathHandler",
                            topic_name="path_handler_selector"),
        ControllerSelector(selected_controller="{selected_controller}", default_controller="FollowPath",
                           topic_name="controller_selector"),
        PlannerSelector(selected_planner="{selected_planner}", default_planner="GridBased",
                        topic_name="planner_selector"),
        RateController(compute, hz=replan_hz),
        follow,
    ], name="NavigateWithReplanning")
    recovery = Sequence([
        Fallback([
            WouldAControllerRecoveryHelp(error_code="{follow_path_error_code}"),
            WouldAPlannerRecoveryHelp(error_code="{compute_path_error_code}"),
        ]),
        ReactiveFallback([
            GoalUpdated(),
            _recovery_actions(act, spin_dist, wait_duration, backup_dist, backup_speed, on_recovery, codes=True),
        ], name="RecoveryFallback"),
    ])
    return RecoveryNode([pipeline, recovery], number_of_retries=number_of_retries, name="NavigateRecovery")


def _recovery_actions(act, spin_dist, wait_duration, backup_dist, backup_speed, on_recovery, *, codes: bool):
    """The RoundRobin both trees end with: clear both cost maps, Spin, Wait, BackUp (``codes``:
    main's error code outputs)."""
    def out(name):
        return {"error_code_id": f"{{{name}_error_code}}", "error_msg": f"{{{name}_error_msg}}"} if codes else {}

    return RoundRobin([
        Sequence([
            act("ClearEntireCostmap", "ClearLocalCostmap-Subtree", service_name="local_costmap/clear_entirely_local_costmap"),
            act("ClearEntireCostmap", "ClearGlobalCostmap-Subtree",
                service_name="global_costmap/clear_entirely_global_costmap"),
        ], name="ClearingActions"),
        act("Spin", spin_dist=_num(spin_dist), **out("spin")),
        act("Wait", wait_duration=_num(wait_duration), **out("wait")),
        act("BackUp", backup_dist=_num(backup_dist), backup_speed=_num(backup_speed), **out("backup")),
    ], name="RecoveryActions", on_start=on_recovery)


def navigate_to_pose_humble(actions: dict[str, Callable[..., Node]], *, number_of_retries: int = 6,
                            replan_hz: float = 1.0, spin_dist: float = 1.57, wait_duration: float = 5.0,
                            backup_dist: float = 0.30, backup_speed: float = 0.05,
                            on_recovery: Callable[[Node], None] | None = None) -> Node:
    """Nav2 Humble's navigate_to_pose_w_replanning_and_recovery.xml: ComputePathToPose every
    second whatever the path (no IsGoalNearby / ValidatePath), no selectors, recoveries on any
    failure (no error-code conditions), each context recovery behind GoalUpdated, BackUp at
    0.05 m/s."""
    def act(tag, name="", **ports):
        return actions[tag](name, **ports)

    def context(fallback, name, service):
        return ReactiveFallback([GoalUpdated(), act("ClearEntireCostmap", name, service_name=service)], name=fallback)

    pipeline = PipelineSequence([
        RateController(RecoveryNode([
            act("ComputePathToPose", goal="{goal}", path="{path}", planner_id="GridBased"),
            context("ComputePathToPoseRecoveryFallback", "ClearGlobalCostmap-Context",
                    "global_costmap/clear_entirely_global_costmap"),
        ], number_of_retries=1, name="ComputePathToPose"), hz=replan_hz),
        RecoveryNode([
            act("FollowPath", path="{path}", controller_id="FollowPath"),
            context("FollowPathRecoveryFallback", "ClearLocalCostmap-Context",
                    "local_costmap/clear_entirely_local_costmap"),
        ], number_of_retries=1, name="FollowPath"),
    ], name="NavigateWithReplanning")
    recovery = ReactiveFallback([
        GoalUpdated(),
        _recovery_actions(act, spin_dist, wait_duration, backup_dist, backup_speed, on_recovery, codes=False),
    ], name="RecoveryFallback")
    return RecoveryNode([pipeline, recovery], number_of_retries=number_of_retries, name="NavigateRecovery")


#: the trees ``bt:`` chooses from, and their BackUp speed (Nav2 main 0.15 m/s, Humble 0.05)
TREES = {"main": (navigate_to_pose_w_replanning_and_recovery, 0.15), "humble": (navigate_to_pose_humble, 0.05)}


def _num(v: float) -> str:
    """A number as the XML writes it (1.57, 5.0, 0.30 -> '0.3')."""
    return repr(float(v))


# --------------------------------------------------------------------------- XML (for comparison)

def xml_shape(path) -> tuple:
    """The nesting of a BehaviorTree.CPP XML file's main tree as (tag, attributes, children),
    in the form :meth:`Node.shape` gives (numbers normalised, names of unnamed nodes dropped)."""
    root = ET.parse(path).getroot()
    main = root.get("main_tree_to_execute")
    tree = next(t for t in root.iter("BehaviorTree") if t.get("ID") == main)
    return _elem_shape(tree[0])


def _elem_shape(e) -> tuple:
    tag = e.tag
    attrs = dict(e.attrib)
    for k, v in attrs.items():
        try:
            attrs[k] = repr(float(v)) if k in ("spin_dist", "wait_duration", "backup_dist", "backup_speed",
                                               "hz") else v
        except ValueError:
            pass
    if e.tag in ("Sequence", "Fallback", "ReactiveSequence", "ReactiveFallback", "PipelineSequence",
                 "Inverter"):
        attrs = {}          # control nodes' names are labels only
    if e.tag == "RateController":
        attrs = {"hz": attrs["hz"]}
    return (tag, attrs, tuple(_elem_shape(c) for c in e))
