<!--
  diffbot: a small indoor differential-drive robot (Kobuki / TurtleBot 2 class).

  Frame: x forward, y left, z up; the body origin is on the floor below the wheel axle
  midpoint. Units: metres, kilograms, seconds, radians.

  Geom groups (the scene and the lidar rely on them):
    1  collision geoms of the robot (chassis, wheels, casters): seen by other robots' lidars
    2  decoration (lidar housing, bumper stripe): visual only, ignored by lidars
    4  top-down marker (disc + heading bar): visual only, shown only in whole-map views
  Collision layers (contype/conaffinity bits): 1 = walls and chassis, 2 = floor, wheels and
  casters. The chassis never touches the floor and the wheels never touch walls (the chassis,
  wider than the wheel base, meets a wall first), which halves the narrow-phase work.
  The chassis spans z = 0.040 .. 0.130 m; the wheels reach z = 0.070 m; the lidar site sits at
  z = 0.100 m, above the wheels and inside the chassis, so horizontal rays cast from it never
  meet the robot's own wheels, and excluding the base body excludes everything else.
-->
<mujoco model="diffbot">
  <compiler angle="radian" autolimits="true"/>

  <default>
    <default class="diffbot">
      <joint damping="0.002" armature="0.0005"/>
      <geom group="1" friction="0.6 0.005 0.0001" solref="0.01 1" solimp="0.95 0.99 0.001"/>
      <site group="5" rgba="1 0.3 0.3 1"/>
      <default class="chassis">
        <geom type="cylinder" size="0.17 0.045" mass="2.6" contype="1" conaffinity="1"
              rgba="0.22 0.24 0.28 1"/>
      </default>
      <default class="wheel">
        <joint type="hinge" axis="0 1 0"/>
        <geom type="sphere" size="0.035" mass="0.15" friction="1.0 0.005 0.0001" condim="3"
              contype="2" conaffinity="2" rgba="0.08 0.08 0.08 1"/>
        <velocity kv="1.0" ctrlrange="-20 20" forcerange="-0.35 0.35"/>
      </default>
      <default class="caster">
        <geom type="sphere" size="0.015" mass="0.02" condim="1" priority="1" friction="0 0 0"
              contype="2" conaffinity="2" rgba="0.6 0.6 0.6 1"/>
      </default>
      <default class="visual">
        <geom group="2" contype="0" conaffinity="0" mass="0" density="0"/>
      </default>
      <default class="marker">
        <geom group="4" contype="0" conaffinity="0" mass="0" density="0"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="base" childclass="diffbot">
      <freejoint name="root"/>
      <geom name="chassis" class="chassis" pos="0 0 0.085"/>
      <geom name="caster_front" class="caster" pos="0.12 0 0.015"/>
      <geom name="caster_rear" class="caster" pos="-0.12 0 0.015"/>
      <geom name="lidar_housing" class="visual" type="cylinder" size="0.035 0.02" pos="0 0 0.15"
            rgba="0.1 0.1 0.12 1"/>
      <geom name="bumper_stripe" class="visual" type="cylinder" size="0.172 0.006" pos="0 0 0.06"
            rgba="0.9 0.9 0.9 1"/>
      <geom name="heading" class="visual" type="box" size="0.04 0.02 0.004" pos="0.11 0 0.132"
            rgba="0.95 0.75 0.1 1"/>
      <geom name="marker_disc" class="marker" type="cylinder" size="0.17 0.005" pos="0 0 0.40"
            rgba="0.9 0.2 0.2 1"/>
      <geom name="marker_heading" class="marker" type="box" size="0.12 0.03 0.006"
            pos="0.12 0 0.41" rgba="1 1 1 1"/>
      <site name="lidar" pos="0 0 0.1" size="0.01"/>
      <site name="imu" pos="0 0 0.085" size="0.01"/>
      <camera name="chase" pos="-0.9 0 0.6" xyaxes="0 -1 0 0.5 0 0.866" fovy="70"/>
      <body name="left_wheel" pos="0 0.115 0.035">
        <joint name="left_wheel" class="wheel"/>
        <geom name="left_wheel" class="wheel"/>
      </body>
      <body name="right_wheel" pos="0 -0.115 0.035">
        <joint name="right_wheel" class="wheel"/>
        <geom name="right_wheel" class="wheel"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <velocity name="left_wheel" class="wheel" joint="left_wheel"/>
    <velocity name="right_wheel" class="wheel" joint="right_wheel"/>
  </actuator>

  <sensor>
    <velocimeter name="base_linvel" site="imu"/>
    <gyro name="base_gyro" site="imu"/>
    <framepos name="base_pos" objtype="site" objname="imu"/>
    <framequat name="base_quat" objtype="site" objname="imu"/>
    <jointvel name="left_wheel_vel" joint="left_wheel"/>
    <jointvel name="right_wheel_vel" joint="right_wheel"/>
  </sensor>
</mujoco>
