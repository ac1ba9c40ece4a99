"""The behaviour-tree engine against BehaviorTree.CPP's and nav2_behavior_tree's node sources
(tick semantics on scripted children), the default tree against its XML, and the navigator's
tree replanning through a corridor that reopens."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gpp_sim.nav import bt
from gpp_sim.nav.bt import FAILURE, IDLE, RUNNING, SUCCESS

XML = Path(__file__).resolve().parents[1] / ".." / "shared" / "anchors" / "nav2" / "nav2_bt_navigator" / \
    "behavior_trees" / "navigate_to_pose_w_replanning_and_recovery.xml"


class Script(bt.ActionNode):
    """Returns its statuses in turn (the last one repeats); logs ticks and halts."""

    def __init__(self, name, *statuses, log=None):
        super().__init__(name)
        self.statuses, self.log, self.k = list(statuses), log if log is not None else [], 0

    def _tick(self, bb):
        s = self.statuses[min(self.k, len(self.statuses) - 1)]
        self.k += 1
        self.log.append(self.name)
        return s

    def on_halt(self):
        self.log.append(f"halt {self.name}")


def bb(**kw):
    return bt.Blackboard(clock=0.0, **kw)


# ---------------------------------------------------------------- control nodes
def test_recovery_node_retries_the_first_child_after_each_successful_recovery_in_the_same_tick():
    log = []
    r = bt.RecoveryNode([Script("a", FAILURE, log=log), Script("rec", SUCCESS, log=log)], number_of_retries=2)
    assert r.tick(bb()) is FAILURE
    assert log == ["a", "rec", "a", "rec", "a"]            # two retries, then the failure stands
    log.clear()
    assert r.tick(bb()) is FAILURE and log == ["a", "rec", "a", "rec", "a"]   # the count starts over
    log = []
    r = bt.RecoveryNode([Script("a", FAILURE, SUCCESS, log=log), Script("rec", SUCCESS, log=log)], number_of_retries=1)
    assert r.tick(bb()) is SUCCESS and log == ["a", "rec", "a"]
    log = []
    r = bt.RecoveryNode([Script("a", FAILURE, log=log), Script("rec", FAILURE, log=log)], number_of_retries=5)
    assert r.tick(bb()) is FAILURE and log == ["a", "rec"]  # a failed recovery ends it
    log = []
    r = bt.RecoveryNode([Script("a", FAILURE, SUCCESS, log=log), Script("rec", RUNNING, RUNNING, SUCCESS, log=log)],
                        number_of_retries=1)
    assert [r.tick(bb()) for _ in range(3)] == [RUNNING, RUNNING, SUCCESS]
    assert log == ["a", "rec", "rec", "rec", "a"]           # the running recovery is resumed, not a


def test_pipeline_sequence_reticks_earlier_children_and_passes_over_one_still_running():
    log = []
    a, b = Script("a", RUNNING, SUCCESS, RUNNING, FAILURE, log=log), Script("b", RUNNING, log=log)
    p = bt.PipelineSequence([a, b])
    assert p.tick(bb()) is RUNNING and log == ["a"]                  # a runs: b waits
    assert p.tick(bb()) is RUNNING and log[1:] == ["a", "b"]         # a done: b runs
    assert p.tick(bb()) is RUNNING and log[3:] == ["a", "b"]         # a running again before b: b still ticked
    assert p.tick(bb()) is FAILURE and log[5:] == ["a", "halt b"]    # a fails: b halted
    assert b.status is IDLE and p.last == 0


def test_reactive_fallback_halts_the_running_child_when_an_earlier_one_succeeds():
    log = []
    cond, act = Script("goal_updated", FAILURE, FAILURE, SUCCESS, log=log), Script("act", RUNNING, log=log)
    f = bt.ReactiveFallback([cond, act])
    assert [f.tick(bb()) for _ in range(3)] == [RUNNING, RUNNING, SUCCESS]
    assert log == ["goal_updated", "act", "goal_updated", "act", "goal_updated", "halt act"]


def test_reactive_sequence_fails_at_once_and_sequence_resumes_the_running_child():
    log = []
    s = bt.ReactiveSequence([Script("c", SUCCESS, FAILURE, log=log), Script("x", RUNNING, log=log)])
    assert [s.tick(bb()), s.tick(bb())] == [RUNNING, FAILURE]
    assert log == ["c", "x", "c", "halt x"]
    log = []
    s = bt.Sequence([Script("c", SUCCESS, log=log), Script("x", RUNNING, SUCCESS, log=log)])
    assert [s.tick(bb()), s.tick(bb())] == [RUNNING, SUCCESS] and log == ["c", "x", "x"]


def test_round_robin_moves_on_after_each_child_and_fails_when_all_failed_in_a_row():
    log = []
    kids = [Script(n, SUCCESS, log=log) for n in "abc"]
    rr = bt.RoundRobin(kids)
    assert [rr.tick(bb()) for _ in range(4)] == [SUCCESS] * 4 and log == ["a", "b", "c", "a"]
    log = []
    rr = bt.RoundRobin([Script("a", SUCCESS, log=log), Script("b", FAILURE, log=log), Script("c", SUCCESS, log=log)])
    assert rr.tick(bb()) is SUCCESS and rr.tick(bb()) is SUCCESS and log == ["a", "b", "c"]   # b failed: c
    log = []
    rr = bt.RoundRobin([Script(n, FAILURE, log=log) for n in "abc"])
    rr.index = 1
    assert rr.tick(bb()) is FAILURE and log == ["b", "c", "a"] and rr.index == 0
    started = []
    rr = bt.RoundRobin([Script("a", RUNNING, SUCCESS), Script("b", SUCCESS)], on_start=lambda n: started.append(n.name))
    [rr.tick(bb()) for _ in range(3)]
    assert started == ["a", "b"]                             # a running child is not started again


def test_rate_controller_ticks_its_child_at_1_hz_and_at_once_after_a_reset():
    log = []
    rc = bt.RateController(Script("plan", SUCCESS, log=log), hz=1.0)
    b = bb()
    times = []
    for k in range(61):                                      # 3 s at 20 Hz
        b["clock"] = 0.05 * k
        if rc.tick(b) is SUCCESS:
            times.append(round(b["clock"], 6))
    assert times == [0.0, 1.0, 2.0, 3.0] and len(log) == 4
    bt.halt_child(rc)
    b["clock"] = 3.2
    assert rc.tick(b) is SUCCESS                             # from IDLE: the first tick runs the child
    b["clock"] = 3.25
    assert rc.tick(b) is RUNNING


def test_inverter_and_the_goal_conditions():
    b = bb(goal=(1.0, 2.0, 0.0))
    g = bt.GlobalUpdatedGoal()
    assert bt.Inverter(g).tick(b) is FAILURE                 # first tick: "updated" -> plan
    assert g.tick(b) is FAILURE
    b["goal"] = (3.0, 2.0, 0.0)
    assert g.tick(b) is SUCCESS and g.tick(b) is FAILURE
    u = bt.GoalUpdated()
    assert u.tick(b) is FAILURE                              # latches the goal when it starts
    b["goal"] = (4.0, 2.0, 0.0)
    assert u.tick(b) is SUCCESS


@pytest.mark.parametrize("code", sorted(set(bt.COMPUTE_PATH.values()) | set(bt.FOLLOW_PATH.values())))
def test_would_a_recovery_help_accepts_only_its_error_codes(code):
    b = bb(c=code)
    planner = bt.WouldAPlannerRecoveryHelp(error_code="{c}").tick(b)
    controller = bt.WouldAControllerRecoveryHelp(error_code="{c}").tick(b)
    assert (planner is SUCCESS) == (code in (200, 207, 208))          # UNKNOWN, TIMEOUT, NO_VALID_PATH
    assert (controller is SUCCESS) == (code in (100, 104, 105, 106))  # UNKNOWN, PATIENCE_EXCEEDED, NO_PROGRESS, NO_VALID_CONTROL


# ---------------------------------------------------------------- path conditions
def _line(n=101, step=0.1):
    x = np.arange(n) * step
    return np.column_stack([x, np.zeros(n), np.zeros(n)])


def test_is_goal_nearby_within_4_m_of_path_left_searching_1_5_m_ahead_of_the_last_closest_pose():
    path = _line()                                           # 10 m along x
    node = bt.IsGoalNearby(path="{path}", proximity_threshold="4.0", max_robot_pose_search_dist="1.5")
    b = bb(path=path)
    for x, expected in ((0.0, FAILURE), (1.4, FAILURE), (2.8, FAILURE), (4.2, FAILURE), (5.6, FAILURE),
                        (6.1, SUCCESS)):                     # 6.1: 3.9 m left
        b["pose"] = (x, 0.3, 0.0)
        assert node.tick(b) is expected, x
    far = bt.IsGoalNearby(path="{path}", proximity_threshold="4.0", max_robot_pose_search_dist="1.5")
    b["pose"] = (6.1, 0.0, 0.0)
    assert far.tick(b) is FAILURE       # a jump: the closest pose is sought within 1.5 m of the start
    every = bt.IsGoalNearby(path="{path}", proximity_threshold="4.0", max_robot_pose_search_dist="-1")
    assert every.tick(b) is SUCCESS     # negative: the whole path


def test_truncate_path_local_keeps_the_path_from_the_closest_pose_and_validate_path_sees_a_block():
    from gpp_sim.map.costmap import Costmap, CostmapParams, LETHAL
    from gpp_sim.map.grid import GridFrame
    from gpp_sim.nav.navigator import PlannerServer

    path = _line()
    frame = GridFrame(240, 60, 0.05, -1.0, -1.5)
    cost = np.zeros((60, 240), np.uint8)
    cm = {"now": Costmap(cost, frame, CostmapParams())}
    server = PlannerServer(None, lambda: cm["now"], footprint=None)
    b = bb(path=path, pose=(3.02, 0.1, 0.0), planner_server=server)
    check = bt.ReactiveSequence([
        bt.TruncatePathLocal(input_path="{path}", output_path="{remaining_path}", distance_forward="-1",
                             distance_backward="0.0"),
        bt.ValidatePath(path="{remaining_path}")])
    assert check.tick(b) is SUCCESS
    np.testing.assert_array_equal(b["remaining_path"], path[30:])
    blocked = cost.copy()
    blocked[frame.world_to_cell(6.0, 0.0)] = LETHAL
    cm["now"] = Costmap(blocked, frame, CostmapParams())
    assert check.tick(b) is FAILURE                         # ahead of the robot: the path is invalid
    behind = cost.copy()
    behind[frame.world_to_cell(1.0, 0.0)] = LETHAL
    cm["now"] = Costmap(behind, frame, CostmapParams())
    assert check.tick(b) is SUCCESS                         # already driven past: only the rest counts
    short = bt.TruncatePathLocal(input_path="{path}", output_path="{p}", distance_forward="1.0",
                                 distance_backward="0.5")
    short.tick(b)
    np.testing.assert_array_equal(b["p"], path[25:41])     # 0.5 m back, 1 m ahead (first pose past it excluded)


# ---------------------------------------------------------------- the default tree
def test_the_hand_built_default_tree_has_the_xml_nesting():
    if not XML.is_file():
        pytest.skip(f"{XML} absent: the Nav2 anchors live in ../shared/anchors beside the checkout")
    acts = {tag: (lambda tag: lambda name="", **ports: type(tag, (bt.ActionNode,), {})(name, **ports))(tag)
            for tag in ("ComputePathToPose", "FollowPath", "ClearEntireCostmap", "Spin", "Wait", "BackUp")}
    tree = bt.navigate_to_pose_w_replanning_and_recovery(acts)
    assert tree.shape() == bt.xml_shape(XML)
    other = bt.navigate_to_pose_w_replanning_and_recovery(acts, backup_speed=0.05)   # Humble's speed
    assert other.shape() != bt.xml_shape(XML)


def _navigator(world, gcm, goal, **params):
    from gpp_sim.nav.checkers import ProgressChecker
    from gpp_sim.nav.control import make_controller
    from gpp_sim.nav.navigator import Navigator, NavigatorParams
    from gpp_sim.planner import make_planner

    events = []
    nav = Navigator(planner=make_planner("gpp"), controller=make_controller("regulated_pure_pursuit", {}),
                    goal=goal, params=NavigatorParams(**params), global_costmap=gcm, local=None,
                    static_costmap=world.costmap, progress=ProgressChecker((0.0, 0.0), radius=0.5, allowance=100.0),
                    replan_distance=0.5, max_replans=20, reach_m=world.reach_m,
                    on_event=lambda t, k, s: events.append((t, k)))
    return nav, events


@pytest.fixture(scope="module")
def two_corridors():
    """8 x 4 m at 0.05 m with an island in the middle: a lower and an upper corridor."""
    from gpp_sim.map.maps import OccupancyMap
    from gpp_sim.sim import SimWorld

    data = np.zeros((80, 160), np.int8)
    data[0, :] = data[-1, :] = data[:, 0] = data[:, -1] = 100
    data[28:52, 40:120] = 100
    return SimWorld(OccupancyMap.from_array(data, resolution=0.05, source="two corridors"))


def _global(world):
    from gpp_sim.nav.layers import GlobalCostmap

    return GlobalCostmap(world.static_layer, world.costmap.frame, world.costmap.params, inflated=world.costmap.cost)


def _tick_until(nav, t0, t1, pose, dist):
    """Tick the navigator from t0 to t1 at 20 Hz, the robot standing at ``pose``; the times a new
    plan came."""
    out, first = [], nav.plan
    for k in range(int(round((t1 - t0) / 0.05)) + 1):
        t = t0 + 0.05 * k
        nav.command(t, pose, (0.0, 0.0), dist)
        if nav.plan is not first:
            out.append(round(t, 6))
            first = nav.plan
    return out


def test_a_blocked_corridor_that_reopens_is_replanned_through(two_corridors):
    """The lower corridor is blocked when the first plan is made (the plan takes the upper one);
    the block goes: only cells off the plan got cheaper, and the 1 Hz replan takes the lower,
    shorter corridor (replan_on_change_only kept the detour here)."""
    from gpp_sim.map.costmap import LETHAL, Costmap

    world = two_corridors
    gcm = _global(world)
    start, goal = (1.0, 0.7, 0.0), (7.0, 0.7, 0.0)
    blocked = gcm.costmap.cost.copy()
    blocked[:28, 78:82] = LETHAL                             # a wall across the lower corridor
    gcm.costmap = Costmap(blocked, gcm.frame, gcm.params)
    nav, events = _navigator(world, gcm, goal)
    nav.start(0.0, start)
    assert nav.poses[:, 1].max() > 2.6                       # round the island through the upper corridor
    first = nav.plan
    nav.command(0.0, start, (0.0, 0.0), 6.0)                 # the first tick takes the start's plan
    assert nav.plan is first and nav.plans == 1
    gcm.costmap = Costmap(world.costmap.cost.copy(), gcm.frame, gcm.params)   # the corridor reopens
    assert _tick_until(nav, 0.05, 1.0, start, 6.0) == [1.0]
    assert nav.poses[:, 1].max() < 1.4 and nav.plan.path_length_m < first.path_length_m - 1.0
    assert nav.replans == 1 and nav.plans == 2
    assert nav.planning_time_total_s == pytest.approx(first.planning_time_s + nav.plan.planning_time_s)
    assert nav.status is None and ("replan" in {k for _, k in events})


def test_bt_navigator_blocks_are_read_and_another_tree_file_is_reported(tmp_path):
    from gpp_sim.config import ParameterWarning
    from gpp_sim.nav.nav2_params import load_config

    p = tmp_path / "nav2.yaml"
    p.write_text("bt_navigator:\n  ros__parameters:\n    bt_loop_duration: 10\n"
                 "    default_nav_to_pose_bt_xml: /opt/trees/navigate_to_pose_w_replanning_and_recovery.xml\n")
    (w,) = load_config(p).parameter_warnings          # the default tree file: only the loop duration is reported
    assert w["path"] == "bt_navigator.ros__parameters.bt_loop_duration" and "ROS plumbing" in w["message"]
    p.write_text("bt_navigator:\n  ros__parameters:\n    default_nav_to_pose_bt_xml: /opt/trees/my_tree.xml\n")
    with pytest.warns(ParameterWarning):
        (w,) = load_config(p).warnings
    assert "bt_navigator.ros__parameters.default_nav_to_pose_bt_xml" in w and "my_tree.xml" in w


class _Straight:
    """A controller that always drives straight on at 0.2 m/s."""

    cross_track_error = 0.0
    carrot = None
    collision_ahead_check = True       # as RPP

    def command(self, pose, meas, t):
        return (0.2, 0.0)

    def reset(self, poses, costmap):
        pass


@pytest.mark.parametrize("tolerance, ticks, code", [
    (0.3, [(0.05, 0), (0.3, 0), (0.35, 104)], "PATIENCE_EXCEEDED"),   # 0.3 s after the last valid command
    (0.0, [(0.05, 106)], "NO_VALID_CONTROL"),                          # no patience: at once
    (-1.0, [(0.05, 0), (50.0, 0)], None),                              # -1: for ever
])
def test_controller_server_holds_on_a_collision_ahead_for_failure_tolerance(tolerance, ticks, code):
    from gpp_sim.nav.checkers import ProgressChecker
    from gpp_sim.map.costmap import LETHAL, Costmap, CostmapParams
    from gpp_sim.map.grid import GridFrame
    from gpp_sim.nav.navigator import ControllerServer, NavigatorParams

    f = GridFrame(60, 60, 0.05, -1.5, -1.5)
    cost = np.zeros((60, 60), np.uint8)
    cost[f.world_to_cell(0.15, 0.0)] = LETHAL
    progress = ProgressChecker((0.0, 0.0), radius=0.5, allowance=100.0)
    cs = ControllerServer(_Straight(), progress, NavigatorParams(failure_tolerance=tolerance),
                          local=Costmap(cost, f, CostmapParams()))
    cs.start(0.0, (0.0, 0.0, 0.0))
    for t, want in ticks:
        cmd, got, _ = cs.compute(t, (0.0, 0.0, 0.0), (0.0, 0.0), 5.0)
        assert cmd == (0.0, 0.0) and got == want
    if code is not None:
        assert ticks[-1][1] == bt.FOLLOW_PATH[code]
    cost[:] = 0                                              # the way clears: valid commands again
    assert cs.compute(60.0, (0.0, 0.0, 0.0), (0.0, 0.0), 5.0)[:2] == ((0.2, 0.0), 0)


def test_controller_server_fails_without_progress_with_its_code():
    from gpp_sim.nav.checkers import ProgressChecker
    from gpp_sim.nav.navigator import ControllerServer, NavigatorParams

    cs = ControllerServer(_Straight(), ProgressChecker((0.0, 0.0), radius=0.5, allowance=10.0), NavigatorParams())
    cs.start(2.0, (0.0, 0.0, 0.0))                           # the goal's start resets the checker
    assert cs.compute(12.0, (0.1, 0.0, 0.0), (0.0, 0.0), 5.0)[1] == 0
    assert cs.compute(12.05, (0.1, 0.0, 0.0), (0.0, 0.0), 5.0)[1] == bt.FOLLOW_PATH["FAILED_TO_MAKE_PROGRESS"]


@pytest.mark.parametrize("tree, replans", [("main", []), ("humble", [1.0, 2.0])])
def test_near_the_goal_main_keeps_a_valid_path_and_humble_replans_every_second(two_corridors, tree, replans):
    """Within 4 m of the goal on a path still free, main's CheckIfNewPathNeeded skips the planner;
    Humble's tree plans every second whatever."""
    nav, _ = _navigator(two_corridors, _global(two_corridors), (7.0, 0.7, 0.0), bt=tree)
    start = (4.0, 0.7, 0.0)
    nav.start(0.0, start)
    assert _tick_until(nav, 0.0, 2.0, start, 3.0) == replans


def test_the_humble_tree_has_no_selectors_nor_error_code_conditions():
    acts = {tag: (lambda tag: lambda name="", **ports: type(tag, (bt.ActionNode,), {})(name, **ports))(tag)
            for tag in ("ComputePathToPose", "FollowPath", "ClearEntireCostmap", "Spin", "Wait", "BackUp")}
    build, speed = bt.TREES["humble"]
    tags = set()

    def walk(shape):
        tags.add(shape[0])
        for c in shape[2]:
            walk(c)
        if shape[0] == "BackUp":
            assert shape[1]["backup_speed"] == "0.05" == repr(speed)

    walk(build(acts).shape())
    assert not tags & {"PlannerSelector", "IsGoalNearby", "ValidatePath", "WouldAPlannerRecoveryHelp",
                       "WouldAControllerRecoveryHelp", "GlobalUpdatedGoal"}
    assert {"RateController", "PipelineSequence", "RoundRobin", "GoalUpdated", "BackUp"} <= tags


def test_the_planner_server_answers_the_same_request_once_and_a_new_cost_map_anew(two_corridors):
    """start() and the tree's first tick ask at the same instant from the same pose: one plan.
    Another cost map (an update), instant or pose is planned again."""
    from gpp_sim.map.costmap import Costmap
    from gpp_sim.nav.navigator import PlannerServer
    from gpp_sim.planner import make_planner

    cm = {"now": two_corridors.costmap}
    server = PlannerServer(make_planner("gpp"), lambda: cm["now"])
    start, goal = (1.0, 0.7, 0.0), (7.0, 0.7, 0.0)
    p1, code, _ = server.compute(0.0, start, goal)
    assert code == 0 and server.compute(0.0, start, goal)[0] is p1
    assert server.compute(0.05, start, goal)[0] is not p1
    p2 = server.compute(0.05, start, goal)[0]
    cm["now"] = Costmap(two_corridors.costmap.cost.copy(), two_corridors.costmap.frame, two_corridors.costmap.params)
    p3 = server.compute(0.05, start, goal)[0]
    assert p3 is not p2
    np.testing.assert_array_equal(p3.poses, p2.poses)        # same inputs, same path
