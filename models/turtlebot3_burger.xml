<!--
  ROBOTIS TurtleBot3 Burger, written for gpp_sim from published dimensions (see models/README.md).
  Robot only: no floor, no light. Load alone (it falls under gravity with nothing below it) or
  <include> it from a scene that adds a floor, as worlds/*.xml do.

  Frames (REP-103): x forward, y left, z up. The base body's origin is on the floor under the
  middle of the wheel axle (ROS base_footprint), so its x, y and yaw are the robot pose a
  planner uses. Geom groups: 2 visual, 3 collision (menagerie convention); scenes keep groups
  0 and 1 for their own geoms, so a ray cast over groups 0-1 never sees the robot.
-->
<mujoco model="turtlebot3_burger">
  <compiler angle="radian" autolimits="true"/>

  <option integrator="implicitfast" timestep="0.005"/>

  <default>
    <default class="turtlebot3_burger">
      <default class="visual">
        <geom type="box" contype="0" conaffinity="0" group="2" density="0"/>
      </default>
      <default class="collision">
        <geom type="box" group="3" density="0" friction="0.6 0.005 0.0001" rgba="0.5 0.5 0.5 0.3"/>
      </default>
      <!-- Wheel speed servo: force = kv (filtered ctrl - qvel), ctrl low-pass filtered with a
           0.15 s time constant (bounds reversal deceleration), torque limit 1.4 N m. -->
      <default class="wheel">
        <joint type="hinge" axis="0 1 0" damping="0.0" armature="0.0001" actuatorfrcrange="-1.4 1.4"/>
        <geom type="cylinder" size="0.033 0.005" euler="1.5707963 0 0" group="3" condim="3"
              friction="1.0 0.005 0.0001" rgba="0.1 0.1 0.1 1" mass="0.0285"/>
        <general dyntype="filterexact" dynprm="0.15" gaintype="fixed" gainprm="0.1" biastype="affine"
                 biasprm="0 0 -0.1" ctrlrange="-6.885 6.885" forcerange="-1.4 1.4"/>
      </default>
      <default class="caster">
        <geom type="sphere" size="0.005" group="3" condim="1" friction="0.0 0.0 0.0" priority="1"
              rgba="0.8 0.8 0.8 1" density="0"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="plate" rgba="0.18 0.18 0.18 1"/>
    <material name="board" rgba="0.05 0.35 0.15 1"/>
    <material name="motor" rgba="0.12 0.12 0.14 1"/>
    <material name="battery" rgba="0.55 0.1 0.1 1"/>
    <material name="metal" rgba="0.7 0.7 0.72 1"/>
    <material name="lidar" rgba="0.08 0.08 0.08 1"/>
    <material name="lidar_top" rgba="0.3 0.3 0.32 1"/>
    <material name="tyre" rgba="0.05 0.05 0.05 1"/>
    <material name="hub" rgba="0.85 0.85 0.85 1"/>
  </asset>

  <worldbody>
    <body name="base_link" childclass="turtlebot3_burger">
      <freejoint name="base_free"/>
      <!-- 0.94 kg for everything but the wheels; centre of mass behind the axle, low (batteries and
           motors sit on the bottom plate); inertia of a uniform 0.14 x 0.14 x 0.143 m box. -->
      <inertial pos="-0.032 0 0.065" mass="0.943" diaginertia="0.00314 0.00314 0.00307"/>

      <!-- Collision: the ROS description's body box, the LDS-01 turret, the ball caster. -->
      <geom name="base_collision" class="collision" size="0.070 0.070 0.0715" pos="-0.032 0 0.080"/>
      <geom name="lidar_collision" class="collision" type="cylinder" size="0.035 0.0155" pos="-0.032 0 0.1705"/>
      <geom name="caster" class="caster" pos="-0.081 0 0.005"/>

      <!-- Visual: four waffle plates on standoffs, motors, battery, boards, LDS-01 turret. -->
      <geom name="plate_0" class="visual" size="0.070 0.070 0.0015" pos="-0.032 0 0.0115" material="plate"/>
      <geom name="plate_1" class="visual" size="0.070 0.070 0.0015" pos="-0.032 0 0.0525" material="plate"/>
      <geom name="plate_2" class="visual" size="0.070 0.070 0.0015" pos="-0.032 0 0.0935" material="plate"/>
      <geom name="plate_3" class="visual" size="0.070 0.070 0.0015" pos="-0.032 0 0.1345" material="plate"/>
      <geom name="standoff_fl" class="visual" type="cylinder" size="0.003 0.0615" pos="0.030 0.055 0.0730" material="metal"/>
      <geom name="standoff_fr" class="visual" type="cylinder" size="0.003 0.0615" pos="0.030 -0.055 0.0730" material="metal"/>
      <geom name="standoff_rl" class="visual" type="cylinder" size="0.003 0.0615" pos="-0.094 0.055 0.0730" material="metal"/>
      <geom name="standoff_rr" class="visual" type="cylinder" size="0.003 0.0615" pos="-0.094 -0.055 0.0730" material="metal"/>
      <geom name="motor_left" class="visual" size="0.017 0.023 0.014" pos="0 0.045 0.033" material="motor"/>
      <geom name="motor_right" class="visual" size="0.017 0.023 0.014" pos="0 -0.045 0.033" material="motor"/>
      <geom name="battery" class="visual" size="0.045 0.017 0.013" pos="-0.060 0 0.027" material="battery"/>
      <geom name="opencr" class="visual" size="0.052 0.050 0.004" pos="-0.032 0 0.060" material="board"/>
      <geom name="sbc" class="visual" size="0.043 0.028 0.008" pos="-0.032 0 0.103" material="board"/>
      <geom name="lidar_base" class="visual" size="0.045 0.034 0.011" pos="-0.032 0 0.147" material="lidar"/>
      <geom name="lidar_turret" class="visual" type="cylinder" size="0.035 0.0125" pos="-0.032 0 0.1725" material="lidar"/>
      <geom name="lidar_cap" class="visual" type="cylinder" size="0.030 0.004" pos="-0.032 0 0.188" material="lidar_top"/>

      <site name="imu" pos="-0.032 0 0.078" size="0.005" group="4"/>
      <site name="lidar" pos="-0.032 0 0.182" size="0.005" group="4"/>

      <!-- Follows the robot's centre of mass from behind-right and above, fixed world orientation. -->
      <camera name="tracking" mode="trackcom" pos="-0.8 -0.8 0.75" xyaxes="0.7205 -0.6935 0 0.3583 0.3722 0.8562"/>

      <body name="left_wheel" pos="0 0.080 0.033">
        <joint name="left_wheel_joint" class="wheel"/>
        <geom name="left_wheel" class="wheel"/>
        <geom name="left_wheel_visual" class="visual" type="cylinder" size="0.033 0.009" euler="1.5707963 0 0" material="tyre"/>
        <geom name="left_hub_visual" class="visual" type="cylinder" size="0.018 0.0095" euler="1.5707963 0 0" material="hub"/>
      </body>
      <body name="right_wheel" pos="0 -0.080 0.033">
        <joint name="right_wheel_joint" class="wheel"/>
        <geom name="right_wheel" class="wheel"/>
        <geom name="right_wheel_visual" class="visual" type="cylinder" size="0.033 0.009" euler="1.5707963 0 0" material="tyre"/>
        <geom name="right_hub_visual" class="visual" type="cylinder" size="0.018 0.0095" euler="1.5707963 0 0" material="hub"/>
      </body>
    </body>
  </worldbody>

  <contact>
    <exclude body1="base_link" body2="left_wheel"/>
    <exclude body1="base_link" body2="right_wheel"/>
  </contact>

  <actuator>
    <general name="left_wheel_vel" class="wheel" joint="left_wheel_joint"/>
    <general name="right_wheel_vel" class="wheel" joint="right_wheel_joint"/>
  </actuator>

  <sensor>
    <jointpos name="left_wheel_pos" joint="left_wheel_joint"/>
    <jointpos name="right_wheel_pos" joint="right_wheel_joint"/>
    <jointvel name="left_wheel_speed" joint="left_wheel_joint"/>
    <jointvel name="right_wheel_speed" joint="right_wheel_joint"/>
    <gyro name="imu_gyro" site="imu"/>
    <accelerometer name="imu_accel" site="imu"/>
  </sensor>
</mujoco>
