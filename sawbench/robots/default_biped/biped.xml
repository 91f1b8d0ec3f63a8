<!--
  The sawbench default biped: a Digit-scale robot built from geometric primitives.

  47.2 kg, 1.62 m to the top of the head, rope attachment 1.22 m above the ground when
  standing (keyframe "stand"). Each leg has hip roll, yaw and pitch (axes through one
  point), knee, ankle pitch and ankle roll, and a flat box foot. Joints are driven by
  torque motors (gear 1, ctrlrange = torque limit in N m).

  Collision: during normal operation only the feet touch the floor. Other links also
  collide with the floor (never with each other) so that a fall is visible as a
  non-foot contact; the small hip and ankle links never collide.
-->
<mujoco model="sawbench_default_biped">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast" cone="pyramidal" gravity="0 0 -9.81"/>

  <default>
    <joint armature="0.05" damping="0.5" limited="true"/>
    <geom contype="0" conaffinity="0" condim="3" friction="1.0 0.005 0.0001" rgba="0.55 0.6 0.68 1"/>
    <default class="body_link">
      <!-- collides with the floor only (floor conaffinity has bit 2) -->
      <geom contype="2" conaffinity="0"/>
    </default>
    <default class="foot">
      <geom contype="1" conaffinity="0" rgba="0.2 0.22 0.25 1"/>
    </default>
    <motor ctrllimited="true"/>
  </default>

  <visual>
    <global offwidth="1280" offheight="720"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.82 0.84 0.86" rgb2="0.72 0.74 0.76" width="512" height="512"/>
    <material name="grid" texture="grid" texrepeat="8 8" reflectance="0.05"/>
  </asset>

  <worldbody>
    <light name="sun" pos="0 0 4" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="grid" contype="0" conaffinity="3" friction="1.0 0.005 0.0001"/>

    <body name="pelvis" pos="0 0 0.96">
      <freejoint name="root"/>
      <geom name="pelvis" class="body_link" type="box" size="0.08 0.14 0.06" mass="8"/>
      <geom name="chest" class="body_link" type="box" pos="0 0 0.30" size="0.10 0.15 0.20" mass="17"/>
      <geom name="head" class="body_link" type="sphere" pos="0 0 0.58" size="0.08" mass="2"/>
      <site name="rope" pos="0 0 0.26" size="0.02" rgba="1 0.3 0.1 1"/>
      <site name="imu" pos="0 0 0" size="0.01"/>

      <body name="left_hip_roll_link" pos="0 0.10 -0.05">
        <joint name="left_hip_roll" axis="1 0 0" range="-0.6 0.8"/>
        <geom type="sphere" size="0.05" mass="1.0"/>
        <body name="left_hip_yaw_link">
          <joint name="left_hip_yaw" axis="0 0 1" range="-0.7 0.7"/>
          <geom type="cylinder" fromto="0 0 0.02 0 0 -0.02" size="0.045" mass="0.5"/>
          <body name="left_thigh">
            <joint name="left_hip_pitch" axis="0 1 0" range="-1.9 1.0"/>
            <geom name="left_thigh" class="body_link" type="capsule" fromto="0 0 -0.04 0 0 -0.40" size="0.055" mass="5.0"/>
            <body name="left_shin" pos="0 0 -0.44">
              <joint name="left_knee" axis="0 1 0" range="0 2.5"/>
              <geom name="left_shin" class="body_link" type="capsule" fromto="0 0 -0.02 0 0 -0.40" size="0.035" mass="2.5"/>
              <body name="left_ankle_pitch_link" pos="0 0 -0.44">
                <joint name="left_ankle_pitch" axis="0 1 0" range="-1.0 0.9"/>
                <geom type="sphere" size="0.025" mass="0.2"/>
                <body name="left_foot">
                  <joint name="left_ankle_roll" axis="1 0 0" range="-0.5 0.5"/>
                  <geom name="left_foot" class="foot" type="box" pos="0.03 0 -0.045" size="0.11 0.05 0.025" mass="0.9"/>
                  <site name="left_sole" pos="0.03 0 -0.07" size="0.01"/>
                  <site name="left_touch" type="box" pos="0.03 0 -0.065" size="0.115 0.055 0.01" rgba="0 0 0 0"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>

      <body name="right_hip_roll_link" pos="0 -0.10 -0.05">
        <joint name="right_hip_roll" axis="1 0 0" range="-0.8 0.6"/>
        <geom type="sphere" size="0.05" mass="1.0"/>
        <body name="right_hip_yaw_link">
          <joint name="right_hip_yaw" axis="0 0 1" range="-0.7 0.7"/>
          <geom type="cylinder" fromto="0 0 0.02 0 0 -0.02" size="0.045" mass="0.5"/>
          <body name="right_thigh">
            <joint name="right_hip_pitch" axis="0 1 0" range="-1.9 1.0"/>
            <geom name="right_thigh" class="body_link" type="capsule" fromto="0 0 -0.04 0 0 -0.40" size="0.055" mass="5.0"/>
            <body name="right_shin" pos="0 0 -0.44">
              <joint name="right_knee" axis="0 1 0" range="0 2.5"/>
              <geom name="right_shin" class="body_link" type="capsule" fromto="0 0 -0.02 0 0 -0.40" size="0.035" mass="2.5"/>
              <body name="right_ankle_pitch_link" pos="0 0 -0.44">
                <joint name="right_ankle_pitch" axis="0 1 0" range="-1.0 0.9"/>
                <geom type="sphere" size="0.025" mass="0.2"/>
                <body name="right_foot">
                  <joint name="right_ankle_roll" axis="1 0 0" range="-0.5 0.5"/>
                  <geom name="right_foot" class="foot" type="box" pos="0.03 0 -0.045" size="0.11 0.05 0.025" mass="0.9"/>
                  <site name="right_sole" pos="0.03 0 -0.07" size="0.01"/>
                  <site name="right_touch" type="box" pos="0.03 0 -0.065" size="0.115 0.055 0.01" rgba="0 0 0 0"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="left_hip_roll" joint="left_hip_roll" ctrlrange="-150 150"/>
    <motor name="left_hip_yaw" joint="left_hip_yaw" ctrlrange="-80 80"/>
    <motor name="left_hip_pitch" joint="left_hip_pitch" ctrlrange="-200 200"/>
    <motor name="left_knee" joint="left_knee" ctrlrange="-250 250"/>
    <motor name="left_ankle_pitch" joint="left_ankle_pitch" ctrlrange="-120 120"/>
    <motor name="left_ankle_roll" joint="left_ankle_roll" ctrlrange="-60 60"/>
    <motor name="right_hip_roll" joint="right_hip_roll" ctrlrange="-150 150"/>
    <motor name="right_hip_yaw" joint="right_hip_yaw" ctrlrange="-80 80"/>
    <motor name="right_hip_pitch" joint="right_hip_pitch" ctrlrange="-200 200"/>
    <motor name="right_knee" joint="right_knee" ctrlrange="-250 250"/>
    <motor name="right_ankle_pitch" joint="right_ankle_pitch" ctrlrange="-120 120"/>
    <motor name="right_ankle_roll" joint="right_ankle_roll" ctrlrange="-60 60"/>
  </actuator>

  <sensor>
    <framequat name="imu_quat" objtype="site" objname="imu"/>
    <gyro name="imu_gyro" site="imu"/>
    <accelerometer name="imu_accel" site="imu"/>
    <touch name="left_foot_touch" site="left_touch"/>
    <touch name="right_foot_touch" site="right_touch"/>
  </sensor>

  <keyframe>
    <key name="stand" qpos="0 0 0.96 1 0 0 0 0 0 -0.291294 0.604931 -0.313637 0 0 0 -0.291294 0.604931 -0.313637 0"/>
  </keyframe>
</mujoco>
