<!--
  Small four-wheel mecanum robot of seed paper 001 (Table 1, Fig. 9) (wheelsim).

  Sources: models/mecanum_robot/README.md ("Physical values").  Short form:
    [T1]   paper Table 1: 300 x 250 x 120 mm, 80 mm wheels, wheelbase 200 mm, track 180 mm,
           4.5 kg, 1.5 m/s, max incline 15 deg.
    [paper] paper Fig. 1 / Fig. 6: line laser below the monocular camera; diagonal stair laser.
    [est]  engineering estimate, chosen here; see README.

  Frames (ROS REP-103): base x forward, y left, z up.  The base origin lies on the ground plane,
  midway between the four axles: qpos z = 0 puts every wheel on a floor at z = 0 (home keyframe).
  Wheel order: FL, FR, RL, RR; every axle turns about +y (positive = rolling forward).
  Collision bits as models/wheelchair: robot geoms contype=2 conaffinity=1; groups 2 (visual) and 3
  (collision).

  Mecanum rollers: same construction as models/wheelchair, scaled.  12 capsules per wheel on a
  circle Rc = 0.0255 m, 45 deg to the axle, half-length hl = Rc tan(7.5 deg) / cos(45 deg)
  = 0.00475 m, radius rr = 0.01435 m; the roller axes project on the wheel plane as every other
  edge of a regular 24-gon circumscribed about Rc.  Rolling radius = 24 Rc tan(7.5 deg) / pi + rr
  = 1.00575 * 0.0255 + 0.01435 = 0.0400 m [T1: 80 mm diameter].  Hub height at home = Rc + rr
  = 0.03985 m (ripple 0.2 mm).  Contact rollers point along (1,-1,0) on FL, RR and (1,1,0) on FR,
  RL: X configuration seen from above.
-->
<mujoco model="mecanum_robot">
  <compiler angle="degree" autolimits="true"/>

  <option timestep="0.002" integrator="implicitfast" cone="elliptic" impratio="10"/>

  <custom>
    <numeric name="wheel_radius" data="0.040"/>
  </custom>

  <default>
    <default class="mecanum_robot">
      <default class="visual">
        <geom group="2" contype="0" conaffinity="0" density="0" material="mr_body"/>
      </default>
      <default class="roller_visual">
        <geom type="capsule" size="0.01435 0.00475" group="2" contype="0" conaffinity="0" density="0" material="mr_roller"/>
      </default>
      <default class="collision">
        <geom group="3" contype="2" conaffinity="1" density="0" condim="3" friction="0.6 0.005 0.0001"/>
        <default class="roller">
          <!-- [est] rubber roller, mu 1.0, 4 g. -->
          <geom type="capsule" size="0.01435 0.00475" mass="0.004" friction="1.0 0.005 0.0001" material="mr_roller"/>
        </default>
      </default>
      <default class="axle">
        <!-- [est] gearmotor reflected inertia 2e-4 kg m^2. -->
        <joint type="hinge" axis="0 1 0" armature="0.0002" damping="0.001"/>
      </default>
      <default class="roller_hinge">
        <joint type="hinge" axis="0 0 1" armature="0.000001" damping="0.00001"/>
      </default>
      <default class="drive">
        <!-- [est] speed servo; 40 rad/s = 1.6 m/s rim speed [T1: 1.5 m/s max]; 1 N m stall torque. -->
        <velocity kv="20" ctrlrange="-40 40" forcerange="-1 1"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="mr_body" rgba="0.75 0.75 0.78 1"/>
    <material name="mr_plastic" rgba="0.1 0.1 0.1 1"/>
    <material name="mr_hub" rgba="0.85 0.7 0.2 1"/>
    <material name="mr_roller" rgba="0.15 0.15 0.15 1"/>
  </asset>

  <worldbody>
    <body name="base" childclass="mecanum_robot">
      <freejoint name="root"/>
      <!-- [T1] 4.5 kg total: base 3.988 kg + 4 wheels x 0.128 kg; inertia of a 0.30 x 0.25 x 0.12 m
           box of the base mass [est]. -->
      <inertial pos="0 0 0.06" mass="3.988" diaginertia="0.02556 0.0347 0.05068"/>

      <!-- Lower chassis between the wheels (2 cm ground clearance) and top deck above them [est]. -->
      <geom name="chassis_col" class="collision" type="box" pos="0 0 0.0525" size="0.13 0.065 0.0325"/>
      <geom name="deck_col" class="collision" type="box" pos="0 0 0.09" size="0.15 0.125 0.005"/>
      <geom name="sensor_col" class="collision" type="box" pos="0.135 0 0.1075" size="0.015 0.03 0.0125"/>
      <geom name="bumper_col" class="collision" type="box" pos="0.14 0 0.06" size="0.01 0.04 0.02"/>

      <geom name="chassis_vis" class="visual" type="box" pos="0 0 0.0525" size="0.13 0.065 0.0325"/>
      <geom name="deck_vis" class="visual" type="box" pos="0 0 0.09" size="0.15 0.125 0.005" material="mr_plastic"/>
      <geom name="battery_vis" class="visual" type="box" pos="-0.06 0 0.105" size="0.05 0.035 0.01" material="mr_hub"/>
      <geom name="board_vis" class="visual" type="box" pos="0.02 0 0.098" size="0.05 0.04 0.003"/>
      <geom name="sensor_vis" class="visual" type="box" pos="0.135 0 0.1075" size="0.015 0.03 0.0125" material="mr_plastic"/>
      <geom name="bumper_vis" class="visual" type="box" pos="0.14 0 0.06" size="0.01 0.04 0.02" material="mr_plastic"/>

      <!-- Monocular camera [paper Fig. 9, height est.]: 0.11 m high at the front, 10 deg down. -->
      <camera name="laser_cam" pos="0.151 0 0.11" fovy="45" resolution="640 480"
              xyaxes="0 -1 0 0.173648 0 0.984808"/>
      <!-- Line laser [paper Fig. 1]: 0.05 m below the camera (H = 0.06 m), +z = propagation,
           pitched atan(0.06 / 0.5) = 6.84 deg down (beam centre meets flat ground L = 0.5 m
           ahead of the emitter); fan in the site's x-z plane, x = +y_base. -->
      <site name="laser_emitter" pos="0.151 0 0.06" size="0.004" group="4" type="sphere"
            xyaxes="0 1 0 0.119145 0 0.992877"/>
      <!-- Stair laser [paper Fig. 6]: top-left of the camera (0.02 m left, 0.115 m high), pitched
           atan(0.115 / 0.4) = 16.04 deg down, fan rolled 45 deg about the propagation axis. -->
      <site name="stair_laser_emitter" pos="0.151 0.02 0.115" size="0.004" group="4" type="sphere"
            xyaxes="0.195379 0.707107 0.679579 0.195379 -0.707107 0.679579"/>
      <site name="imu" pos="0 0 0.05" size="0.004" group="4"/>

      <!-- Wheels [T1]: hubs at (+-0.100, +-0.090, Rc + rr = 0.03985). -->
      <body name="fl_wheel" pos="0.100 0.090 0.03985">
        <joint name="fl_axle" class="axle"/>
        <!-- [est] hub 0.08 kg (+12 x 4 g rollers = 0.128 kg per wheel). -->
        <inertial pos="0 0 0" mass="0.08" diaginertia="8e-6 1.6e-5 8e-6"/>
        <geom name="fl_hub_vis" class="visual" type="cylinder" size="0.022 0.012" euler="90 0 0" material="mr_hub"/>
        <replicate count="12" euler="0 30 0">
          <body name="fl_roller" pos="0 0 -0.0255" zaxis="1 -1 0">
            <joint name="fl_roller" class="roller_hinge"/>
            <geom name="fl_roller" class="roller"/>
            <geom name="fl_roller_vis" class="roller_visual"/>
          </body>
        </replicate>
      </body>
      <body name="fr_wheel" pos="0.100 -0.090 0.03985">
        <joint name="fr_axle" class="axle"/>
        <inertial pos="0 0 0" mass="0.08" diaginertia="8e-6 1.6e-5 8e-6"/>
        <geom name="fr_hub_vis" class="visual" type="cylinder" size="0.022 0.012" euler="90 0 0" material="mr_hub"/>
        <replicate count="12" euler="0 30 0">
          <body name="fr_roller" pos="0 0 -0.0255" zaxis="1 1 0">
            <joint name="fr_roller" class="roller_hinge"/>
            <geom name="fr_roller" class="roller"/>
            <geom name="fr_roller_vis" class="roller_visual"/>
          </body>
        </replicate>
      </body>
      <body name="rl_wheel" pos="-0.100 0.090 0.03985">
        <joint name="rl_axle" class="axle"/>
        <inertial pos="0 0 0" mass="0.08" diaginertia="8e-6 1.6e-5 8e-6"/>
        <geom name="rl_hub_vis" class="visual" type="cylinder" size="0.022 0.012" euler="90 0 0" material="mr_hub"/>
        <replicate count="12" euler="0 30 0">
          <body name="rl_roller" pos="0 0 -0.0255" zaxis="1 1 0">
            <joint name="rl_roller" class="roller_hinge"/>
            <geom name="rl_roller" class="roller"/>
            <geom name="rl_roller_vis" class="roller_visual"/>
          </body>
        </replicate>
      </body>
      <body name="rr_wheel" pos="-0.100 -0.090 0.03985">
        <joint name="rr_axle" class="axle"/>
        <inertial pos="0 0 0" mass="0.08" diaginertia="8e-6 1.6e-5 8e-6"/>
        <geom name="rr_hub_vis" class="visual" type="cylinder" size="0.022 0.012" euler="90 0 0" material="mr_hub"/>
        <replicate count="12" euler="0 30 0">
          <body name="rr_roller" pos="0 0 -0.0255" zaxis="1 -1 0">
            <joint name="rr_roller" class="roller_hinge"/>
            <geom name="rr_roller" class="roller"/>
            <geom name="rr_roller_vis" class="roller_visual"/>
          </body>
        </replicate>
      </body>
    </body>
  </worldbody>

  <actuator>
    <velocity name="fl_drive" class="drive" joint="fl_axle"/>
    <velocity name="fr_drive" class="drive" joint="fr_axle"/>
    <velocity name="rl_drive" class="drive" joint="rl_axle"/>
    <velocity name="rr_drive" class="drive" joint="rr_axle"/>
  </actuator>

  <sensor>
    <jointvel name="fl_wheel_vel" joint="fl_axle"/>
    <jointvel name="fr_wheel_vel" joint="fr_axle"/>
    <jointvel name="rl_wheel_vel" joint="rl_axle"/>
    <jointvel name="rr_wheel_vel" joint="rr_axle"/>
    <gyro name="imu_gyro" site="imu"/>
    <accelerometer name="imu_accel" site="imu"/>
    <velocimeter name="imu_vel" site="imu"/>
  </sensor>

  <keyframe>
    <key name="home" qpos="0 0 0 1 0 0 0
                            0 0 0 0 0 0 0 0 0 0 0 0 0
                            0 0 0 0 0 0 0 0 0 0 0 0 0
                            0 0 0 0 0 0 0 0 0 0 0 0 0
                            0 0 0 0 0 0 0 0 0 0 0 0 0" ctrl="0 0 0 0"/>
  </keyframe>
</mujoco>
