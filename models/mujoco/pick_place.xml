<!-- drift-rt pick-and-place scene (written for this project; no third-party assets).
     A 6-joint arm with a parallel gripper on a table, a 4 cm cube and a target region.
     The actuators are PD position servos: gainprm = kp, biasprm = "0 -kp -kd" (force =
     kp*(ctrl - q) - kd*qd), forcerange = effort limit; hal.mujoco checks them, the joint
     ranges and the joint names against the robot: section of the config at start.
     The HAL sets the timestep (motor period / substeps); the value here is for viewers. -->
<mujoco model="drift_pick_place">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.0005" gravity="0 0 -9.81" integrator="Euler"/>
  <visual>
    <global offwidth="640" offheight="480"/>
    <!-- Software rendering (Mesa llvmpipe) pays for every sample and shadow pass: no MSAA, no
         shadow map; the task needs shapes and colours, not soft edges. -->
    <quality shadowsize="0" offsamples="0"/>
  </visual>
  <default>
    <geom contype="1" conaffinity="1" friction="1 0.005 0.0001" solref="0.004 1"/>
    <!-- Gearbox friction and reflected rotor inertia of the arm's joints only: on the cube's
         free joint they would be a drag and a fake rotational inertia. -->
    <default class="arm">
      <joint damping="0.5" armature="0.02"/>
    </default>
    <default class="link">
      <geom type="capsule" rgba="0.75 0.75 0.8 1" contype="0" conaffinity="0"/>
    </default>
  </default>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.25 0.3 0.35" rgb2="0.3 0.35 0.4"
             width="256" height="256"/>
    <material name="grid" texture="grid" texrepeat="8 8"/>
  </asset>
  <worldbody>
    <light name="top" pos="0.3 0 2.0" dir="0 0 -1" diffuse="0.8 0.8 0.8"/>
    <light name="side" pos="1.2 -1.0 1.5" dir="-1 1 -1" diffuse="0.3 0.3 0.3"/>
    <geom name="floor" type="plane" size="2 2 0.1" material="grid"/>
    <!-- The table is drawn as a box but collides as the plane of its top: MuJoCo 2.2's box-box
         collider lets a yawed cube resting on a box gain energy and jump off; box-plane
         contacts are exact. The plane is infinite: a cube pushed over the edge stays at table
         height (and is not in the target either). Group 3: not drawn. -->
    <geom name="table" type="box" pos="0.45 0 0.2" size="0.45 0.45 0.2" rgba="0.55 0.4 0.3 1"
          contype="0" conaffinity="0"/>
    <geom name="table_top" type="plane" pos="0.45 0 0.4" size="0.45 0.45 0.01" group="3"/>
    <site name="target" type="box" pos="0.45 -0.2 0.401" size="0.05 0.05 0.001"
          rgba="0.1 0.8 0.2 0.6"/>
    <camera name="scene" pos="1.25 0 1.05" xyaxes="0 1 0 -0.6 0 0.8" fovy="50"/>

    <body name="base" pos="0.05 0 0.4" childclass="arm">
      <geom type="cylinder" size="0.06 0.03" pos="0 0 0.03" rgba="0.3 0.3 0.35 1"
            contype="0" conaffinity="0"/>
      <body name="link1" pos="0 0 0.06">
        <joint name="shoulder_pan" axis="0 0 1" range="-2.9 2.9"/>
        <inertial pos="0 0 0.04" mass="1.0" diaginertia="0.003 0.003 0.002"/>
        <geom class="link" fromto="0 0 0 0 0 0.08" size="0.045"/>
        <body name="link2" pos="0 0 0.08">
          <joint name="shoulder_lift" axis="0 1 0" range="-2.0 2.0"/>
          <inertial pos="0 0 0.15" mass="1.0" diaginertia="0.008 0.008 0.001"/>
          <geom class="link" fromto="0 0 0 0 0 0.3" size="0.04"/>
          <body name="link3" pos="0 0 0.3">
            <joint name="elbow" axis="0 1 0" range="-1.6 2.6"/>
            <inertial pos="0.14 0 0" mass="0.7" diaginertia="0.001 0.005 0.005"/>
            <geom class="link" fromto="0 0 0 0.28 0 0" size="0.035"/>
            <body name="link4" pos="0.28 0 0">
              <joint name="wrist_1" axis="0 1 0" range="-2.8 2.8"/>
              <inertial pos="0.03 0 0" mass="0.3" diaginertia="0.0003 0.0003 0.0003"/>
              <geom class="link" fromto="0 0 0 0.06 0 0" size="0.03"/>
              <body name="link5" pos="0.06 0 0">
                <joint name="wrist_2" axis="0 0 1" range="-2.8 2.8"/>
                <inertial pos="0.02 0 0" mass="0.2" diaginertia="0.0002 0.0002 0.0002"/>
                <geom class="link" fromto="0 0 0 0.04 0 0" size="0.028"/>
                <body name="hand" pos="0.04 0 0">
                  <joint name="wrist_3" axis="1 0 0" range="-3.0 3.0"/>
                  <inertial pos="0.03 0 0" mass="0.3" diaginertia="0.0003 0.0003 0.0003"/>
                  <geom type="box" pos="0.02 0 0" size="0.02 0.05 0.02" rgba="0.3 0.3 0.35 1"
                        contype="0" conaffinity="0"/>
                  <camera name="wrist" pos="0.0 0 0.045" xyaxes="0 -1 0 0 0 1" fovy="75"/>
                  <site name="tcp" pos="0.085 0 0" size="0.005"/>
                  <body name="finger_left" pos="0.04 0 0">
                    <joint name="finger_left" type="slide" axis="0 1 0" range="0 0.045"
                           damping="5" armature="0.01"/>
                    <inertial pos="0.035 0.008 0" mass="0.05" diaginertia="1e-5 1e-5 1e-5"/>
                    <geom name="finger_left" type="box" pos="0.035 0.008 0" size="0.025 0.008 0.012"
                          rgba="0.2 0.2 0.25 1" friction="1.5 0.01 0.001" condim="4"/>
                  </body>
                  <body name="finger_right" pos="0.04 0 0">
                    <joint name="finger_right" type="slide" axis="0 -1 0" range="0 0.045"
                           damping="5" armature="0.01"/>
                    <inertial pos="0.035 -0.008 0" mass="0.05" diaginertia="1e-5 1e-5 1e-5"/>
                    <geom name="finger_right" type="box" pos="0.035 -0.008 0"
                          size="0.025 0.008 0.012" rgba="0.2 0.2 0.25 1" friction="1.5 0.01 0.001"
                          condim="4"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>

    <body name="cube" pos="0.45 0.15 0.42">
      <freejoint name="cube"/>
      <inertial pos="0 0 0" mass="0.1" diaginertia="2.7e-5 2.7e-5 2.7e-5"/>
      <geom name="cube" type="box" size="0.02 0.02 0.02" rgba="0.85 0.15 0.1 1"
            friction="1.5 0.01 0.001" condim="4"/>
    </body>
  </worldbody>

  <equality>
    <!-- the parallel gripper: the right finger mirrors the left (one action coordinate) -->
    <joint joint1="finger_right" joint2="finger_left" polycoef="0 1 0 0 0"/>
  </equality>

  <actuator>
    <general name="shoulder_pan" joint="shoulder_pan" gainprm="300" biasprm="0 -300 -20"
             biastype="affine" forcerange="-60 60"/>
    <general name="shoulder_lift" joint="shoulder_lift" gainprm="300" biasprm="0 -300 -20"
             biastype="affine" forcerange="-60 60"/>
    <general name="elbow" joint="elbow" gainprm="250" biasprm="0 -250 -15" biastype="affine"
             forcerange="-40 40"/>
    <general name="wrist_1" joint="wrist_1" gainprm="80" biasprm="0 -80 -4" biastype="affine"
             forcerange="-20 20"/>
    <general name="wrist_2" joint="wrist_2" gainprm="80" biasprm="0 -80 -4" biastype="affine"
             forcerange="-20 20"/>
    <general name="wrist_3" joint="wrist_3" gainprm="40" biasprm="0 -40 -2" biastype="affine"
             forcerange="-10 10"/>
    <general name="gripper" joint="finger_left" gainprm="800" biasprm="0 -800 -20"
             biastype="affine" forcerange="-15 15"/>
  </actuator>
</mujoco>
