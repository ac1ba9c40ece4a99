"""The TurtleBot3 Burger MJCF model: structure, numbers, sensors, and stepping without warnings."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gpp_sim.world.robot import (WHEEL_ACTUATORS, BASE_BODY, BURGER,
                           COLLISION_GROUP, VISUAL_GROUP, WHEEL_JOINTS, DiffDriveSpec, RobotHandles,
                           load_model, model_path)
from gpp_sim.world.scene import build_plane_model

from mujoco_checks import step_random_controls, warning_count


@pytest.fixture(scope="module")
def model():
    return load_model()


def test_model_file_is_robot_only(model):
    assert model_path().name == "turtlebot3_burger.xml"
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert model.nlight == 0
    assert not any(model.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE for g in range(model.ngeom))
    assert model.nq == 9 and model.nv == 8 and model.nu == 2  # free joint + two wheels


def test_mass_and_geometry(model):
    base = model.body(BASE_BODY).id
    assert model.body_subtreemass[base] == pytest.approx(1.0, abs=0.05)
    left, right = model.body("left_wheel"), model.body("right_wheel")
    assert left.pos == pytest.approx([0.0, 0.080, 0.033])
    assert right.pos == pytest.approx([0.0, -0.080, 0.033])
    assert model.geom("left_wheel").size[0] == pytest.approx(0.033)
    assert model.geom("left_wheel").type[0] == mujoco.mjtGeom.mjGEOM_CYLINDER
    caster = model.geom("caster")
    assert caster.type[0] == mujoco.mjtGeom.mjGEOM_SPHERE and caster.condim[0] == 1
    assert caster.pos[0] == pytest.approx(-0.081)
    # the caster and the wheels touch z = 0 when the base sits at z = 0
    assert caster.pos[2] - caster.size[0] == pytest.approx(0.0, abs=1e-9)
    lidar = model.site("lidar")
    assert lidar.pos == pytest.approx([-0.032, 0.0, 0.18], abs=0.005)
    box = model.geom("base_collision")
    assert 2 * box.size == pytest.approx([0.140, 0.140, 0.143])
    assert box.pos[0] == pytest.approx(-0.032)
    # centre of mass between the caster and the axle, so the robot stands on three points
    com_x = model.body_ipos[base][0]
    assert -0.081 < com_x < 0.0


def test_groups_and_contacts(model):
    h = RobotHandles.from_model(model)
    for g in h.robot_geoms:
        grp = int(model.geom_group[g])
        assert grp in (VISUAL_GROUP, COLLISION_GROUP)
        if grp == VISUAL_GROUP:
            assert model.geom_contype[g] == 0 and model.geom_conaffinity[g] == 0
    names = {model.geom(g).name for g in h.chassis_geoms}
    assert names == {"base_collision", "lidar_collision"}
    assert {model.geom(g).name for g in h.wheel_geoms} == {"left_wheel", "right_wheel"}
    excluded = {frozenset((model.body(int(a)).name, model.body(int(b)).name))
                for a, b in zip(model.exclude_signature >> 16, model.exclude_signature & 0xFFFF)}
    assert frozenset(("base_link", "left_wheel")) in excluded
    assert frozenset(("base_link", "right_wheel")) in excluded


def test_spec_matches_model(model):
    spec = DiffDriveSpec.from_model(model)
    assert spec.wheel_radius == pytest.approx(BURGER.wheel_radius)
    assert spec.wheel_separation == pytest.approx(BURGER.wheel_separation)
    assert spec.max_wheel_speed == pytest.approx(BURGER.max_wheel_speed)
    assert spec.wheel_torque_limit == pytest.approx(1.4)
    # the Burger's published limits are reachable: 0.22 m/s straight, 2.84 rad/s in place
    assert BURGER.max_wheel_speed * BURGER.wheel_radius >= 0.22 - 1e-9
    assert BURGER.max_wheel_speed * BURGER.wheel_radius / (BURGER.wheel_separation / 2) >= 2.84 - 1e-3
    for a in WHEEL_ACTUATORS:
        lo, hi = model.actuator(a).ctrlrange
        assert lo == -hi == -spec.max_wheel_speed
        assert model.actuator(a).trntype[0] == mujoco.mjtTrn.mjTRN_JOINT
    assert {model.joint(model.actuator(a).trnid[0]).name for a in WHEEL_ACTUATORS} == set(WHEEL_JOINTS)


@settings(max_examples=200, deadline=None)
@given(st.floats(-0.5, 0.5), st.floats(-4.0, 4.0))
def test_wheel_speeds_within_limits_and_keep_curvature(v, w):
    s = BURGER
    left, right = s.wheel_speeds(v, w)
    assert abs(left) <= s.max_wheel_speed + 1e-9 and abs(right) <= s.max_wheel_speed + 1e-9
    v2, w2 = s.twist(left, right)
    vc = min(max(v, -s.max_linear_speed), s.max_linear_speed)
    wc = min(max(w, -s.max_angular_speed), s.max_angular_speed)
    # v2, w2 is (vc, wc) scaled by one factor in (0, 1]
    if abs(vc) > 1e-9 or abs(wc) > 1e-9:
        k = math.hypot(v2, w2) / math.hypot(vc, wc)
        assert 0.0 < k <= 1.0 + 1e-9
        assert v2 == pytest.approx(k * vc, abs=1e-9) and w2 == pytest.approx(k * wc, abs=1e-9)


def test_wheel_speeds_exact_inverse_inside_limits():
    left, right = BURGER.wheel_speeds(0.1, 0.5)
    assert left == pytest.approx((0.1 - 0.5 * 0.08) / 0.033)
    assert right == pytest.approx((0.1 + 0.5 * 0.08) / 0.033)
    assert BURGER.twist(left, right) == pytest.approx((0.1, 0.5))


def test_alone_steps_without_warnings(model):
    data = mujoco.MjData(model)
    step_random_controls(model, data)
    assert warning_count(data) == 0
    assert np.isfinite(data.qpos).all()


def test_on_plane_random_commands_no_warnings_and_sensors_read_back():
    model = build_plane_model(start=(1.0, -2.0, 0.5))
    data = mujoco.MjData(model)
    h = RobotHandles.from_model(model)
    assert h.pose(data) == pytest.approx((1.0, -2.0, 0.5))
    rng = np.random.default_rng(1)
    lo, hi = model.actuator_ctrlrange.T
    for i in range(int(1.0 / model.opt.timestep)):
        if i % 50 == 0:
            data.ctrl[:] = rng.uniform(lo, hi)
        mujoco.mj_step(model, data)
    assert warning_count(data) == 0
    assert h.tilt(data) < math.radians(10)
    mujoco.mj_forward(model, data)
    lp, rp, lv, rv = h.encoders(data)
    assert lp == pytest.approx(data.qpos[h.wheel_qpos[0]]) and rp == pytest.approx(data.qpos[h.wheel_qpos[1]])
    assert lv == pytest.approx(data.qvel[h.wheel_qvel[0]]) and rv == pytest.approx(data.qvel[h.wheel_qvel[1]])


def test_at_rest_imu_reads_gravity_and_set_pose():
    model = build_plane_model()
    data = mujoco.MjData(model)
    h = RobotHandles.from_model(model)
    h.set_pose(model, data, 3.0, 4.0, -2.0)
    assert h.pose(data) == pytest.approx((3.0, 4.0, -2.0))
    for _ in range(250):
        mujoco.mj_step(model, data)
    acc = data.sensordata[h.accel_adr:h.accel_adr + 3]
    gyro = data.sensordata[h.gyro_adr:h.gyro_adr + 3]
    assert acc == pytest.approx([0.0, 0.0, 9.81], abs=0.05)
    assert np.abs(gyro).max() < 1e-3
    x, y, yaw = h.pose(data)
    assert (x, y) == pytest.approx((3.0, 4.0), abs=1e-3) and yaw == pytest.approx(-2.0, abs=1e-3)


def test_forward_command_drives_forward():
    model = build_plane_model(start=(0.0, 0.0, math.pi / 2))
    data = mujoco.MjData(model)
    h = RobotHandles.from_model(model)
    h.set_wheel_speeds(data, *BURGER.wheel_speeds(0.2, 0.0))
    for _ in range(int(2.0 / model.opt.timestep)):
        mujoco.mj_step(model, data)
    x, y, _ = h.pose(data)
    v, lateral, w = h.body_twist(data)
    assert y > 0.3 and abs(x) < 0.01  # heading +y
    assert v == pytest.approx(0.2, rel=0.03) and abs(lateral) < 1e-3 and abs(w) < 1e-2
