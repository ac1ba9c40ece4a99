"""TurtleBot3 Burger: the drive description, read back from models/turtlebot3_burger.xml.

Names in the MJCF model that the closed loop relies on (kept here as constants):

- ``BASE_BODY`` ``"base_link"``: the robot's root body; free joint ``FREE_JOINT``
  ``"base_free"``. Its origin lies on the floor under the middle of the wheel axle
  (ROS ``base_footprint``), so body x, y, yaw is the planner's robot pose.
- wheel joints ``"left_wheel_joint"``, ``"right_wheel_joint"`` (hinges about +y,
  positive = forward); wheel speed servos ``"left_wheel_vel"``, ``"right_wheel_vel"``
  (ctrl in rad/s, ctrlrange = max wheel speed; the command passes a 0.15 s low-pass
  filter held in ``data.act``, so reset ``act`` with the pose, as ``set_pose`` does).
- sensors ``"left_wheel_pos"``, ``"right_wheel_pos"`` (encoder angle, rad),
  ``"left_wheel_speed"``, ``"right_wheel_speed"`` (rad/s), ``"imu_gyro"``,
  ``"imu_accel"`` (at site ``"imu"``).
- sites ``"lidar"`` (LDS-01 scan origin) and ``"imu"``; camera ``"tracking"``.
- geoms: wheels ``"left_wheel"``, ``"right_wheel"``, caster ``"caster"``; the other
  collision geoms (``"base_collision"``, ``"lidar_collision"``) are the chassis. Any
  collision geom touching anything but the floor is a collision, and so is the chassis
  on the floor (tipped over). Robot geoms use groups 2 (visual) and 3 (collision) only.

:class:`RobotHandles` resolves all of these to ids once per compiled model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import ConfigError

MODEL_FILENAME = "turtlebot3_burger.xml"
BASE_BODY = "base_link"
FREE_JOINT = "base_free"
WHEEL_JOINTS = ("left_wheel_joint", "right_wheel_joint")
WHEEL_ACTUATORS = ("left_wheel_vel", "right_wheel_vel")
WHEEL_GEOMS = ("left_wheel", "right_wheel")
WHEEL_BODIES = ("left_wheel", "right_wheel")
CASTER_GEOMS = ("caster",)
ENCODER_POS_SENSORS = ("left_wheel_pos", "right_wheel_pos")
ENCODER_VEL_SENSORS = ("left_wheel_speed", "right_wheel_speed")
GYRO_SENSOR = "imu_gyro"
ACCEL_SENSOR = "imu_accel"
LIDAR_SITE = "lidar"
IMU_SITE = "imu"
TRACKING_CAMERA = "tracking"
VISUAL_GROUP = 2
COLLISION_GROUP = 3


def model_path() -> Path:
    """Path of models/turtlebot3_burger.xml in a checkout or an installed copy."""
    from ..resources import models_dir

    return models_dir() / MODEL_FILENAME


def load_model():
    """The robot alone as a compiled ``mujoco.MjModel`` (no floor: it falls)."""
    import mujoco

    return mujoco.MjModel.from_xml_path(str(model_path()))


@dataclass(frozen=True)
class DiffDriveSpec:
    """Differential-drive limits and geometry (ROS turtlebot3 / ROBOTIS e-manual figures).

    ``BURGER`` holds the published figures; ``from_model`` reads radius, separation and
    the wheel speed and torque limits back from a compiled model (tests check they agree).
    """

    wheel_radius: float = 0.033
    wheel_separation: float = 0.160
    max_wheel_speed: float = 6.885         # rad/s: 2.84 rad/s * 0.080 m / 0.033 m (0.22 m/s needs 6.67)
    max_linear_speed: float = 0.22         # m/s
    max_angular_speed: float = 2.84        # rad/s
    wheel_torque_limit: float = 1.4        # N m, XL430-W250 stall torque at 11.1 V
    robot_radius: float = 0.105            # m, ROS costmap robot_radius
    footprint: tuple[tuple[float, float], ...] = ((-0.105, -0.105), (-0.105, 0.105),
                                                  (0.041, 0.105), (0.041, -0.105))

    @classmethod
    def from_model(cls, model) -> "DiffDriveSpec":
        """Read radius, separation, speed and torque limits from a compiled model."""
        import mujoco

        def gid(kind, name):
            i = mujoco.mj_name2id(model, kind, name)
            if i < 0:
                raise ConfigError(f"robot model lacks {kind.name[5:].lower()} '{name}'")
            return i

        lg, rg = (gid(mujoco.mjtObj.mjOBJ_GEOM, n) for n in WHEEL_GEOMS)
        lb, rb = (gid(mujoco.mjtObj.mjOBJ_BODY, n) for n in WHEEL_BODIES)
        la = gid(mujoco.mjtObj.mjOBJ_ACTUATOR, WHEEL_ACTUATORS[0])
        radius = float(model.geom_size[lg, 0])
        separation = float(model.body_pos[lb, 1] - model.body_pos[rb, 1])
        max_w = float(model.actuator_ctrlrange[la, 1])
        torque = float(model.actuator_forcerange[la, 1])
        return cls(wheel_radius=radius, wheel_separation=separation, max_wheel_speed=max_w,
                   wheel_torque_limit=torque)

    def wheel_speeds(self, v: float, w: float) -> tuple[float, float]:
        """(v m/s, w rad/s) -> (left, right) wheel speeds in rad/s within the limits.

        v and w are first clipped to the Burger's limits; if a wheel would still
        exceed ``max_wheel_speed`` both are scaled down together, which keeps the
        commanded curvature w / v.
        """
        v = min(max(float(v), -self.max_linear_speed), self.max_linear_speed)
        w = min(max(float(w), -self.max_angular_speed), self.max_angular_speed)
        half = 0.5 * self.wheel_separation
        left = (v - w * half) / self.wheel_radius
        right = (v + w * half) / self.wheel_radius
        peak = max(abs(left), abs(right))
        if peak > self.max_wheel_speed:
            s = self.max_wheel_speed / peak
            left, right = left * s, right * s
        return left, right

    def twist(self, left: float, right: float) -> tuple[float, float]:
        """(left, right) wheel speeds in rad/s -> (v m/s, w rad/s)."""
        v = 0.5 * self.wheel_radius * (left + right)
        w = self.wheel_radius * (right - left) / self.wheel_separation
        return v, w


BURGER = DiffDriveSpec()


def yaw_to_quat(yaw: float) -> np.ndarray:
    """MuJoCo quaternion (w, x, y, z) of a rotation by ``yaw`` about +z."""
    return np.array([math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw)])


@dataclass(frozen=True, eq=False)
class RobotHandles:
    """Ids and addresses of the robot's parts in one compiled model (robot alone or a world)."""

    base_body: int
    free_qpos: int                   # qpos address of the free joint (x y z qw qx qy qz)
    free_qvel: int                   # qvel address (vx vy vz wx wy wz, world frame linear)
    wheel_joints: tuple[int, int]
    wheel_qpos: tuple[int, int]
    wheel_qvel: tuple[int, int]
    wheel_actuators: tuple[int, int]
    wheel_geoms: frozenset[int]
    caster_geoms: frozenset[int]
    chassis_geoms: frozenset[int]    # robot collision geoms that are neither wheel nor caster
    collision_geoms: frozenset[int]  # every robot geom that takes part in contacts
    robot_geoms: frozenset[int]      # every geom of the robot, visual ones included
    lidar_site: int
    imu_site: int
    encoder_pos_adr: tuple[int, int]
    encoder_vel_adr: tuple[int, int]
    gyro_adr: int
    accel_adr: int

    @classmethod
    def from_model(cls, model) -> "RobotHandles":
        import mujoco

        obj = mujoco.mjtObj

        def gid(kind, name):
            i = mujoco.mj_name2id(model, kind, name)
            if i < 0:
                raise ConfigError(f"model lacks the TurtleBot3 {kind.name[5:].lower()} '{name}'")
            return i

        base = gid(obj.mjOBJ_BODY, BASE_BODY)
        fj = gid(obj.mjOBJ_JOINT, FREE_JOINT)
        joints = tuple(gid(obj.mjOBJ_JOINT, n) for n in WHEEL_JOINTS)
        acts = tuple(gid(obj.mjOBJ_ACTUATOR, n) for n in WHEEL_ACTUATORS)
        wheels = frozenset(gid(obj.mjOBJ_GEOM, n) for n in WHEEL_GEOMS)
        casters = frozenset(gid(obj.mjOBJ_GEOM, n) for n in CASTER_GEOMS)
        robot = frozenset(int(g) for g in np.flatnonzero(model.body_rootid[model.geom_bodyid] == base))
        collide = frozenset(g for g in robot if model.geom_contype[g] or model.geom_conaffinity[g])
        chassis = collide - wheels - casters

        def sadr(name):
            return int(model.sensor_adr[gid(obj.mjOBJ_SENSOR, name)])

        return cls(
            base_body=base,
            free_qpos=int(model.jnt_qposadr[fj]),
            free_qvel=int(model.jnt_dofadr[fj]),
            wheel_joints=joints,
            wheel_qpos=tuple(int(model.jnt_qposadr[j]) for j in joints),
            wheel_qvel=tuple(int(model.jnt_dofadr[j]) for j in joints),
            wheel_actuators=acts,
            wheel_geoms=wheels,
            caster_geoms=casters,
            chassis_geoms=chassis,
            collision_geoms=collide,
            robot_geoms=robot,
            lidar_site=gid(obj.mjOBJ_SITE, LIDAR_SITE),
            imu_site=gid(obj.mjOBJ_SITE, IMU_SITE),
            encoder_pos_adr=tuple(sadr(n) for n in ENCODER_POS_SENSORS),
            encoder_vel_adr=tuple(sadr(n) for n in ENCODER_VEL_SENSORS),
            gyro_adr=sadr(GYRO_SENSOR),
            accel_adr=sadr(ACCEL_SENSOR),
        )

    # ------------------------------------------------------------ state access
    def set_pose(self, model, data, x: float, y: float, yaw: float, *, z: float = 0.0) -> None:
        """Put the robot at (x, y, yaw) at rest (wheel angles kept) and recompute kinematics."""
        import mujoco

        a, v = self.free_qpos, self.free_qvel
        data.qpos[a:a + 3] = (x, y, z)
        data.qpos[a + 3:a + 7] = yaw_to_quat(yaw)
        data.qvel[v:v + 6] = 0.0
        for dof in self.wheel_qvel:
            data.qvel[dof] = 0.0
        for act in self.wheel_actuators:  # the filtered wheel commands, if the servo has a filter
            adr = int(model.actuator_actadr[act])
            if adr >= 0:
                data.act[adr] = 0.0
        mujoco.mj_forward(model, data)

    def pose(self, data) -> tuple[float, float, float]:
        """Planar pose (x, y, yaw) of the base body."""
        a = self.free_qpos
        x, y, _, w, qx, qy, qz = data.qpos[a:a + 7].tolist()   # Python floats: scalar numpy arithmetic is slow
        yaw = math.atan2(2.0 * (w * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
        return x, y, yaw

    def body_twist(self, data) -> tuple[float, float, float]:
        """(forward speed, lateral speed, yaw rate) of the base origin in its own frame."""
        x, y, yaw = self.pose(data)
        v = self.free_qvel
        c, s = math.cos(yaw), math.sin(yaw)
        vx, vy = float(data.qvel[v]), float(data.qvel[v + 1])
        # free-joint velocity: linear of the body origin in world axes, angular in body axes
        rot = data.xmat[self.base_body].reshape(3, 3)
        wz = float(rot[2] @ data.qvel[v + 3:v + 6])
        return c * vx + s * vy, -s * vx + c * vy, wz

    def set_wheel_speeds(self, data, left: float, right: float) -> None:
        """Write wheel speed commands (rad/s) to the two velocity actuators."""
        data.ctrl[self.wheel_actuators[0]] = left
        data.ctrl[self.wheel_actuators[1]] = right

    def encoders(self, data) -> tuple[float, float, float, float]:
        """(left angle, right angle, left speed, right speed) from the encoder sensors."""
        p, q = self.encoder_pos_adr, self.encoder_vel_adr
        s = data.sensordata
        return float(s[p[0]]), float(s[p[1]]), float(s[q[0]]), float(s[q[1]])

    def tilt(self, data) -> float:
        """Angle (rad) between the base's z axis and the world's vertical."""
        zz = float(data.xmat[self.base_body][8])
        return math.acos(max(-1.0, min(1.0, zz)))
