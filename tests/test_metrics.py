"""Crowd-navigation metrics: hand-made trajectories with known values, the blame rule, and the
run.json ``metrics`` of short closed-loop runs checked against the runs' own fields."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from gpp_sim.errors import ConfigError
from gpp_sim.map.maps import OccupancyMap
from gpp_sim.metrics import (METRIC_NAMES, MetricsParams, MetricsRecorder, actor_velocities, compute_metrics,
                             contact_is_robot_on_person, footprint_distances, polyline_length)
from gpp_sim.world.obstacles import Actor
from gpp_sim.sim import RunResult, SimParams, SimWorld, run

BURGER = ((-0.105, -0.105), (-0.105, 0.105), (0.041, 0.105), (0.041, -0.105))
H = 0.05   # control period (s)


def straight(n: int, speed: float, *, y: float = 0.0, x0: float = 0.0):
    """n control periods along +x at ``speed`` from (x0, y), and the end state one period on."""
    t = np.arange(n + 1) * H
    pose = np.column_stack([x0 + speed * t, np.full(n + 1, y), np.zeros(n + 1)])
    twist = np.column_stack([np.full(n + 1, speed), np.zeros(n + 1)])
    return t, pose, twist


def metrics(t, pose, twist, people=(), radii=(), **kw):
    xy = np.broadcast_to(np.asarray(people, float).reshape(1, -1, 2), (len(t), len(radii), 2))
    kw.setdefault("status", "arrived")
    kw.setdefault("plan_length_m", 1.0)
    return compute_metrics(t, pose, twist, xy, radii, footprint=BURGER, control_period_s=H, **kw)


# ---------------------------------------------------------------- hand-made trajectories
def test_straight_line_at_constant_speed_jerk_zero_travelled_and_spl_exact():
    t, pose, twist = straight(100, 0.2)                       # 5 s at 0.2 m/s: 1.0 m
    m = metrics(t, pose, twist, plan_length_m=0.8, time_to_goal_s=5.0)
    assert list(m) == list(METRIC_NAMES)
    assert m["travelled_m"] == pytest.approx(1.0, abs=1e-12)
    assert m["spl"] == pytest.approx(0.8, abs=1e-12)          # 0.8 / max(0.8, 1.0)
    assert m["jerk_linear_mean"] == 0.0 and m["jerk_angular_mean"] == 0.0
    assert m["time_not_moving_s"] == 0.0
    assert (m["success"], m["collision"], m["timeout"], m["time_to_goal_s"]) == (True, False, False, 5.0)
    assert m["plan_length_m"] == 0.8
    for k in ("min_person_distance_m", "mean_person_distance_m", "intimate_space_time_fraction",
              "personal_space_time_fraction"):
        assert math.isnan(m[k]), k                            # no person: none (null in JSON)
    assert m["robot_on_person_collisions"] == m["person_on_robot_collisions"] == 0
    # a plan longer than the drive: spl 1; no success: spl 0 and no time to goal
    assert metrics(t, pose, twist, plan_length_m=1.25)["spl"] == 1.0
    failed = metrics(t, pose, twist, status="timeout", plan_length_m=0.8, time_to_goal_s=5.0)
    assert failed["spl"] == 0.0 and math.isnan(failed["time_to_goal_s"]) and failed["timeout"]
    assert metrics(t, pose, twist, status="no_plan", plan_length_m=None)["spl"] == 0.0


def test_a_stop_counts_its_periods_as_not_moving_and_the_step_its_jerk_by_the_forward_stencil():
    # 20 periods at 0.2 m/s, 10 standing, 20 at 0.2 m/s (poses integrate the speeds)
    v = np.r_[np.full(20, 0.2), np.zeros(10), np.full(20, 0.2), 0.2]
    t = np.arange(len(v)) * H
    x = np.r_[0.0, np.cumsum(v[:-1] * H)]
    pose = np.column_stack([x, np.zeros_like(x), np.zeros_like(x)])
    m = metrics(t, pose, np.column_stack([v, np.zeros_like(v)]))
    assert m["time_not_moving_s"] == pytest.approx(10 * H, abs=1e-12)
    # a step of size d in a series gives third differences d, -2d, d: the two steps 8 |d| in all
    n = len(v) - 1                                             # the period rows (the end state is left out)
    assert m["jerk_linear_mean"] == pytest.approx(8 * 0.2 / ((n - 3) * H ** 3), rel=1e-12)
    assert m["jerk_angular_mean"] == 0.0
    assert m["travelled_m"] == pytest.approx(0.2 * 40 * H, abs=1e-12)
    # a cubic turn rate: its third difference is exact, w''' = 6 x 0.3 rad/s^3 at every period
    cubic = metrics(t, pose, np.column_stack([np.full_like(t, 0.2), 0.3 * t ** 3]))
    assert cubic["jerk_angular_mean"] == pytest.approx(1.8, rel=1e-9) and cubic["jerk_linear_mean"] == 0.0
    assert cubic["time_not_moving_s"] == 0.0


def test_turning_on_the_spot_is_moving_and_tiny_speeds_are_not():
    t = np.arange(11) * H
    pose = np.zeros((11, 3))
    spin = metrics(t, pose, np.column_stack([np.zeros(11), np.full(11, 0.5)]))
    creep = metrics(t, pose, np.column_stack([np.full(11, 0.009), np.full(11, -0.009)]))
    assert spin["time_not_moving_s"] == 0.0 and creep["time_not_moving_s"] == pytest.approx(10 * H, abs=1e-12)
    fewer = metrics(t[:4], pose[:4], np.zeros((4, 2)))          # three periods: no third difference
    assert math.isnan(fewer["jerk_linear_mean"]) and math.isnan(fewer["jerk_angular_mean"])


def test_footprint_distance_is_to_the_polygon_not_the_centre_and_follows_the_yaw():
    pose = np.array([[1.0, 1.0, math.pi / 2]])                 # facing +y: the front edge (x = 0.041) at y = 1.041
    pts = np.array([[[1.0, 2.0], [1.2, 1.0], [1.0, 1.0], [0.0, 1.0 - 0.105 - 0.3]]])
    d, near = footprint_distances(BURGER, pose, pts)
    assert d[0, :3] == pytest.approx([0.959, 0.095, 0.0], abs=1e-12)
    # behind the rear corner (-0.105, +0.105) in the base frame, i.e. (0.895, 0.895) in the world
    assert d[0, 3] == pytest.approx(math.hypot(0.895, 0.3), abs=1e-12)
    assert near[0, 0] == pytest.approx([1.0, 1.041], abs=1e-12) and near[0, 3] == pytest.approx([0.895, 0.895])


def _box_distance(px, py, x, y):
    """Point to the Burger footprint at (x, y, yaw 0), written out for the axis-aligned box."""
    dx = np.maximum(np.maximum((x - 0.105) - px, px - (x + 0.041)), 0.0)
    dy = np.maximum(np.maximum((y - 0.105) - py, py - (y + 0.105)), 0.0)
    return np.hypot(dx, dy)


def test_a_pass_at_known_distance_min_mean_and_time_fractions_exact():
    t, pose, twist = straight(400, 0.2, x0=-2.0)              # x from -2 to 2 m along y = 0, 20 s
    person, r = (0.0, 0.6), 0.2                                # nearest: 0.6 - 0.105 - 0.2 = 0.295 m
    far, r_far = (0.0, -3.0), 0.3                              # always farther than the first
    m = metrics(t, pose, twist, people=[person, far], radii=[r, r_far])
    d = np.minimum(_box_distance(*person, pose[:, 0], 0.0) - r, _box_distance(*far, pose[:, 0], 0.0) - r_far)
    assert m["min_person_distance_m"] == pytest.approx(0.295, abs=1e-12) and d.min() == pytest.approx(0.295)
    assert m["mean_person_distance_m"] == pytest.approx(d[:-1].mean(), abs=1e-12)   # equal periods
    n = len(t) - 1
    assert m["intimate_space_time_fraction"] == pytest.approx(np.count_nonzero(d[:-1] < 0.45) / n, abs=1e-12)
    assert m["personal_space_time_fraction"] == pytest.approx(
        np.count_nonzero((d[:-1] >= 0.45) & (d[:-1] < 1.2)) / n, abs=1e-12)
    # and against the continuous pass: d < 0.45 while |x offset beyond the box| < sqrt(0.65^2 - 0.495^2)
    half = math.sqrt(0.65 ** 2 - 0.495 ** 2)
    assert m["intimate_space_time_fraction"] == pytest.approx((2 * half + 0.146) / 0.2 / 20.0, abs=0.003)
    half_p = math.sqrt(1.4 ** 2 - 0.495 ** 2)
    assert m["personal_space_time_fraction"] == pytest.approx((2 * half_p - 2 * half) / 0.2 / 20.0, abs=0.003)


def test_periods_weigh_by_their_duration_and_the_end_state_counts_for_the_minimum():
    # two periods of 0.05 s at 1.1 and 0.3 m from the disc, then a short one (0.01 s) ending in contact
    t = np.array([0.0, 0.05, 0.10, 0.11])
    xs = np.array([0.0, 0.8, 0.9, 1.1])
    pose = np.column_stack([xs, np.zeros(4), np.zeros(4)])
    person, r = (1.1 + 0.041 + 0.25, 0.0), 0.25                # touches the front edge at the end state
    m = metrics(t, pose, np.zeros((4, 2)), people=[person], radii=[r], status="collision")
    d = person[0] - (xs + 0.041) - r                           # 1.1, 0.3, 0.2, 0 m
    assert m["min_person_distance_m"] == pytest.approx(0.0, abs=1e-12)
    assert m["mean_person_distance_m"] == pytest.approx((0.05 * d[0] + 0.05 * d[1] + 0.01 * d[2]) / 0.11, abs=1e-12)
    assert m["personal_space_time_fraction"] == pytest.approx(0.05 / 0.11, abs=1e-12)   # d[0] = 1.1 -> personal
    assert m["intimate_space_time_fraction"] == pytest.approx(0.06 / 0.11, abs=1e-12)
    one = metrics(t[:1], pose[:1], np.zeros((1, 2)), people=[person], radii=[r], status="no_plan")
    assert one["mean_person_distance_m"] == pytest.approx(d[0]) and one["intimate_space_time_fraction"] == 0.0


# ---------------------------------------------------------------- the blame rule
def test_blame_the_robot_driving_into_a_person_who_stands_or_walks_slower_toward_it():
    robot, q, person = (0.0, 0.0, 0.0), (0.041, 0.0), (0.291, 0.0)     # contact on the front edge
    assert contact_is_robot_on_person(robot, (0.2, 0.0), q, person, (0.0, 0.0))
    assert contact_is_robot_on_person(robot, (0.3, 0.0), q, person, (-0.2, 0.0))
    assert contact_is_robot_on_person(robot, (0.2, 0.0), q, person, (0.5, 0.0))   # it walks away, the robot catches up


def test_blame_the_person_walking_into_the_robot_faster_than_it_drives_or_when_equal():
    robot, q, person = (0.0, 0.0, 0.0), (0.041, 0.0), (0.291, 0.0)
    assert not contact_is_robot_on_person(robot, (0.2, 0.0), q, person, (-0.6, 0.0))
    assert not contact_is_robot_on_person(robot, (0.2, 0.0), q, person, (-0.2, 0.0))   # a tie: the person's
    assert not contact_is_robot_on_person(robot, (0.0, 0.0), q, person, (-0.1, 0.0))
    # from the side: a robot driving past (its velocity across u) while the person steps in
    assert not contact_is_robot_on_person(robot, (0.2, 0.0), (0.0, 0.105), (0.0, 0.355), (0.0, -0.1))


def test_blame_uses_the_contact_point_velocity_of_a_spinning_robot():
    # turning on the spot (w = 2 rad/s) with the rear-left corner (-0.105, 0.105) into a person beside it:
    # the corner moves at w x r = 2 * (-0.105, -0.105) = (-0.21, -0.21), toward a person at (-0.105 - 0.25, 0.105)
    robot, q, person = (0.0, 0.0, 0.0), (-0.105, 0.105), (-0.355, 0.105)
    assert contact_is_robot_on_person(robot, (0.0, 2.0), q, person, (0.0, 0.0))
    assert not contact_is_robot_on_person(robot, (0.0, -2.0), q, person, (0.0, 0.0))   # turning away


def test_collision_counts_follow_the_rule_with_finite_difference_person_velocities():
    t = np.arange(6) * H
    pose = np.column_stack([0.2 * t, np.zeros(6), np.zeros(6)])
    twist = np.tile([0.2, 0.0], (6, 1))
    end_gap = 0.2 * t[-1] + 0.041 + 0.25                      # the person's centre touching the front edge at the end

    def ending(person_speed):
        xy = np.column_stack([end_gap - person_speed * (t - t[-1]), np.zeros(6)])[:, None, :]
        return compute_metrics(t, pose, twist, xy, [0.25], footprint=BURGER, control_period_s=H,
                               status="collision", plan_length_m=1.0, contact_actor=0)

    walking_in, standing = ending(0.6), ending(0.0)
    assert (walking_in["person_on_robot_collisions"], walking_in["robot_on_person_collisions"]) == (1, 0)
    assert (standing["person_on_robot_collisions"], standing["robot_on_person_collisions"]) == (0, 1)
    assert walking_in["collision"] and not walking_in["success"] and walking_in["min_person_distance_m"] < 1e-9
    v = actor_velocities(t, np.column_stack([end_gap - 0.6 * t, np.zeros(6)])[:, None, :])
    assert v[:, 0, 0] == pytest.approx(np.full(6, -0.6)) and not v[:, 0, 1].any()
    # the end state at the time of the last period's start (the run ended there): the difference before it
    v = actor_velocities(np.r_[t, t[-1]], np.r_[0.3 * t, 9.0][:, None, None] * [1.0, 0.0])
    assert v[-2:, 0, 0] == pytest.approx([0.3, (9.0 - 0.3 * t[-2]) / H])


# ---------------------------------------------------------------- recorder, params, JSON
def test_recorder_rows_give_the_same_metrics_as_the_arrays():
    t, pose, twist = straight(30, 0.1, y=0.4)
    rec = MetricsRecorder([0.2], BURGER, H)
    for k in range(30):
        rec.record(float(t[k]), tuple(pose[k]), tuple(twist[k]), np.array([[1.0, 1.0]]))
    rec.finish(float(t[30]), tuple(pose[30]), tuple(twist[30]), np.array([[1.0, 1.0]]))
    with pytest.raises(RuntimeError):
        rec.finish(1.0, (0, 0, 0), (0, 0))
    got = rec.compute(status="arrived", plan_length_m=0.3, time_to_goal_s=1.5)
    assert got == metrics(t, pose, twist, people=[(1.0, 1.0)], radii=[0.2], plan_length_m=0.3, time_to_goal_s=1.5)
    assert polyline_length(rec.table()[:, 1:3]) == got["travelled_m"]


@pytest.mark.parametrize("values, words", [
    ({"intimate_space_m": -0.1}, ["intimate_space_m", "-0.1", "> 0"]),
    ({"not_moving_linear_mps": "x"}, ["not_moving_linear_mps", "'x'", "> 0"]),
    ({"intimate_space_m": 1.5}, ["personal_space_m", "1.2", "exceed intimate_space_m", "1.5"]),
])
def test_metrics_params_refuse_values_naming_key_value_and_range(values, words):
    with pytest.raises(ConfigError) as err:
        MetricsParams.from_mapping(values, source="scenario x params")
    assert str(err.value).startswith("scenario x params: ") and all(w in str(err.value) for w in words)
    assert MetricsParams.from_mapping({"personal_space_m": 2.0, "other": 1}).personal_space_m == 2.0


def test_run_json_writes_nan_metrics_as_null():
    m = metrics(*straight(5, 0.1), status="no_plan", plan_length_m=None)
    doc = json.loads(json.dumps(RunResult(status="no_plan", metrics=m).to_json(), allow_nan=False))
    assert doc["metrics"]["plan_length_m"] is None and doc["metrics"]["min_person_distance_m"] is None
    assert doc["metrics"]["success"] is False and doc["metrics"]["spl"] == 0.0


# ---------------------------------------------------------------- the closed loop
@pytest.fixture(scope="module")
def room():
    """4 x 3 m walled room at 0.05 m."""
    res = 0.05
    data = np.zeros((60, 80), np.int8)
    data[0, :] = data[-1, :] = data[:, 0] = data[:, -1] = 100
    return SimWorld(OccupancyMap.from_array(data, resolution=res, source="room"))


GROUND_TRUTH = SimParams.from_mapping({"perception": False})


def test_closed_loop_metrics_agree_with_the_runs_own_fields(room):
    person = Actor(radius=0.25, speed=0.0, waypoints=((1.2, 2.4),), mode="once")   # standing beside the way
    params = GROUND_TRUTH
    r = run(room.with_scene(actors=[person]), (0.8, 1.5, 0.0), (3.0, 1.5, 0.0), params=params)
    assert r.status == "arrived", r.message
    m = r.to_json()["metrics"]
    assert list(m) == list(METRIC_NAMES)
    assert m["success"] is True and m["collision"] is False and m["timeout"] is False
    assert m["travelled_m"] == r.travelled_m == polyline_length(r.trajectory[:, 1:3])
    assert m["plan_length_m"] == r.path_length_m
    assert m["spl"] == pytest.approx(r.path_length_m / max(r.path_length_m, r.travelled_m), abs=1e-15)
    # the goal was accepted settle_time before the run ended (to the control period)
    assert r.sim_time_s - params.settle_time - 0.05 - 1e-9 <= m["time_to_goal_s"] <= r.sim_time_s - params.settle_time + 1e-9
    # the footprint holds the body: its distance is no more than the body's, and close to it (the
    # body box's side is 0.035 m inside the footprint's, the wheels' 0.016 m)
    assert r.min_actor_distance_m - 0.04 < m["min_person_distance_m"] <= r.min_actor_distance_m + 1e-9
    traj = r.trajectory
    d = _box_distance(1.2, 2.4, traj[:, 1], traj[:, 2]) - 0.25   # the yaw stays near 0 on this drive
    assert m["min_person_distance_m"] == pytest.approx(d.min(), abs=0.01)
    dur = np.diff(traj[:, 0])
    personal = dur[(d[:-1] >= 0.45) & (d[:-1] < 1.2)].sum() / dur.sum()
    assert 0.1 < m["personal_space_time_fraction"] < 0.9 and m["intimate_space_time_fraction"] == 0.0
    assert m["personal_space_time_fraction"] == pytest.approx(personal, abs=0.02)
    assert m["mean_person_distance_m"] == pytest.approx(np.dot(dur, d[:-1]) / dur.sum(), abs=0.01)
    assert m["robot_on_person_collisions"] == m["person_on_robot_collisions"] == 0
    # it starts at rest (the first period), then drives or turns (settling, it still turns at > 0.01 rad/s)
    assert 0.05 - 1e-12 <= m["time_not_moving_s"] <= 0.5
    assert m["jerk_linear_mean"] > 0.0 and m["jerk_angular_mean"] > 0.0


def test_closed_loop_contacts_are_blamed_both_ways(room):
    head_on = Actor(radius=0.25, speed=0.6, waypoints=((3.6, 1.5), (0.4, 1.5)), mode="once")
    r = run(room.with_scene(actors=[head_on]), (0.8, 1.5, 0.0), (3.0, 1.5, 0.0), params=GROUND_TRUTH)
    assert r.status == "collision" and r.collided_with == "actor", r.message
    m = r.metrics
    assert (m["person_on_robot_collisions"], m["robot_on_person_collisions"]) == (1, 0)
    assert m["collision"] and not m["success"] and math.isnan(m["time_to_goal_s"]) and m["spl"] == 0.0
    assert m["min_person_distance_m"] < 0.01
    standing = Actor(radius=0.25, speed=0.0, waypoints=((2.0, 1.5),), mode="once")   # in the way, unmapped
    r = run(room.with_scene(actors=[standing]), (0.8, 1.5, 0.0), (3.0, 1.5, 0.0), params=GROUND_TRUTH)
    assert r.status == "collision" and r.collision_geom == "actor_0", r.message
    assert (r.metrics["robot_on_person_collisions"], r.metrics["person_on_robot_collisions"]) == (1, 0)


# ---------------------------------------------------------------- batch summary
def _row(planner, status, **metric_values):
    m = {k: None for k in METRIC_NAMES}
    m.update(success=status == "arrived", collision=status == "collision", timeout=status == "timeout",
             robot_on_person_collisions=0, person_on_robot_collisions=0)
    m.update(metric_values)
    return {"scenario_id": f"{planner}-{status}", "map": "/m/room.yaml", "planner": planner, "status": status,
            "metrics": m}


def test_batch_summary_means_metrics_over_runs_and_successes_as_stated():
    from gpp_sim.experiments.batch import summarize_rows, summary_markdown

    rows = [_row("gpp", "arrived", time_to_goal_s=10.0, travelled_m=2.0, spl=0.9, min_person_distance_m=0.3,
                 time_not_moving_s=1.0),
            _row("gpp", "arrived", time_to_goal_s=20.0, travelled_m=4.0, spl=0.7, time_not_moving_s=3.0),
            _row("navfn", "collision", travelled_m=1.0, spl=0.0, min_person_distance_m=0.0, time_not_moving_s=2.0,
                 person_on_robot_collisions=1),
            {"scenario_id": "err", "map": "/m/room.yaml", "planner": "navfn", "status": "error", "metrics": None}]
    s = summarize_rows(rows)
    m = s["overall"]["metrics"]
    assert m["success"] == {"mean": 2 / 3, "n": 3, "over": "runs"}            # the error row did not run
    assert m["time_to_goal_s"] == {"mean": 15.0, "n": 2, "over": "successes"}
    assert m["travelled_m"] == {"mean": 3.0, "n": 2, "over": "successes"}    # not (2 + 4 + 1) / 3
    assert m["spl"]["mean"] == pytest.approx(1.6 / 3) and m["time_not_moving_s"]["mean"] == 2.0
    assert m["min_person_distance_m"] == {"mean": 0.15, "n": 2, "over": "runs"}   # runs with a person
    assert m["person_on_robot_collisions"]["mean"] == pytest.approx(1 / 3)
    assert m["jerk_linear_mean"] == {"mean": None, "n": 0, "over": "runs"}
    assert s["per_planner"]["navfn"]["metrics"]["collision"]["mean"] == 1.0
    md = summary_markdown(s)
    assert "#### Crowd-navigation metrics (means)" in md
    assert "| all | all | 3 | 66.7% | 33.3% | 0.0% | 15.0 | 3.00 | 0.533 | 0.150 | - |" in md
    assert "| planner | navfn | 1 | 0.0% | 100.0% |" in md
    assert "Crowd-navigation" not in summary_markdown(summarize_rows([{"status": "error", "metrics": None}]))


def test_a_tiny_batch_carries_the_metrics_into_rows_summary_and_markdown():
    from gpp_sim.experiments.batch import WorldCache, error_row, run_scenario, summarize_rows, summary_markdown
    from gpp_sim.resources import maps_dir
    from gpp_sim.experiments.scenarios import Scenario

    small = str(maps_dir() / "small.yaml")
    person = Actor(radius=0.2, speed=0.0, waypoints=((1.75, 1.7),), mode="once")
    cache = WorldCache(max_worlds=1)
    cache.warmed.add("gpp")   # no warm-up plan: nothing here is timed
    plain = Scenario("plain", small, (1.0, 1.0, 0.0), (2.5, 1.0, 0.0), params={"perception": False})
    crowd = Scenario("crowd", small, (1.0, 1.0, 0.0), (2.5, 1.0, 0.0), params={"perception": False}, actors=(person,))
    rows = [run_scenario(plain, cache=cache), run_scenario(crowd, cache=cache), error_row(plain, "x", "exception")]
    assert [r["status"] for r in rows] == ["arrived", "arrived", "error"], [r["message"] for r in rows]
    assert rows[2]["metrics"] is None
    for r in rows[:2]:
        assert list(r["metrics"]) == list(METRIC_NAMES) and r["metrics"]["travelled_m"] == r["travelled_m"]
    assert rows[0]["metrics"]["min_person_distance_m"] is None and rows[1]["metrics"]["min_person_distance_m"] > 0
    s = summarize_rows(rows)["overall"]["metrics"]
    assert s["success"]["mean"] == 1.0 and s["success"]["n"] == 2
    assert s["time_to_goal_s"]["mean"] == pytest.approx((rows[0]["metrics"]["time_to_goal_s"]
                                                         + rows[1]["metrics"]["time_to_goal_s"]) / 2)
    assert s["min_person_distance_m"] == {"mean": rows[1]["metrics"]["min_person_distance_m"], "n": 1, "over": "runs"}
    json.dumps(rows[:2], allow_nan=False)
    assert "| all | all | 2 | 100.0% | 0.0% | 0.0% |" in summary_markdown(summarize_rows(rows))


# ---------------------------------------------------------------- rerun
def test_rerun_draws_each_persons_space_rings_following_it(tmp_path):
    from rerun.chunk import RrdReader

    from gpp_sim.observers import rerun_log as rl

    path = tmp_path / "rings.rrd"
    radii = [0.25, 0.3]
    walk = {0.0: [(1.0, 2.0), (3.0, 1.0)], 0.1: [(1.1, 2.0), (3.0, 1.1)]}
    with rl.RerunLogger(rrd_path=path, params=rl.RerunParams(state_rate_hz=10.0)) as lg:
        for t, xy in walk.items():
            lg.log_actors(t, xy, radii)
    rows = [r for c in RrdReader(path).store().stream().to_chunks() if str(c.entity_path) == f"/{rl.ACTOR_SPACE}"
            for r in c.to_record_batch().to_pylist()]
    assert sorted(r["sim_time"].total_seconds() for r in rows) == [0.0, 0.1]
    rgba = [(r << 24) | (g << 16) | (b << 8) | 255 for r, g, b in rl.SPACE_RGB]
    for row in rows:
        strips = [np.asarray(s) for s in row["LineStrips3D:strips"]]
        assert len(strips) == 4 and row["LineStrips3D:colors"] == rgba * 2
        for k, strip in enumerate(strips):   # per actor: the intimate ring, then the personal one
            (cx, cy), r = walk[row["sim_time"].total_seconds()][k // 2], radii[k // 2]
            ring = r + (0.45, 1.2)[k % 2]
            assert len(strip) == rl.RING_SEGMENTS + 1 and np.array_equal(strip[0], strip[-1])   # closed
            assert np.hypot(strip[:, 0] - cx, strip[:, 1] - cy) == pytest.approx(np.full(len(strip), ring), abs=1e-5)
