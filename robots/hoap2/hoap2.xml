<!--
  Fujitsu HOAP-2 (25 hinge joints, 7.16 kg, 0.50 m) for imitate.

  Built from ../shared/reference/HOAP2.md, a fact sheet paraphrasing the Webots model
  (cyberbotics/webots projects/robots/fujitsu/hoap2, Apache-2.0): frames, joint axes, anchors, limits,
  masses, centres of mass, inertias and collision boxes are the Webots proto's numbers. README.md gives the
  source of every number and what was tuned; LICENSE carries the attribution.

  Frame: x forward, y left, z up; lengths m, angles rad, masses kg, inertias kg·m² about the CoM.
  The free base is the upper torso (Webots' Robot node); the pelvis and legs hang from body_joint_1.
  Hinge order (depth-first over the tree, which here equals the fact sheet's table order):
    0 body_joint_1
    1-6  lleg_joint_1 3 2 4 5 6   (hip yaw, hip pitch, hip roll, knee, ankle pitch, ankle roll)
    7-12 rleg_joint_1 3 2 4 5 6
    13-17 larm_joint_1..5         (shoulder pitch, abduction, twist, elbow, hand)
    18-22 rarm_joint_1..5
    23-24 head_joint_1 2          (neck pan, tilt)
-->
<mujoco model="hoap2">
  <compiler angle="radian" autolimits="true"/>

  <custom>
    <!-- Webots maxVelocity of every HOAP-2 motor (rad/s); MuJoCo does not enforce it. -->
    <numeric name="max_joint_velocity" data="5"/>
  </custom>

  <default>
    <default class="hoap2">
      <!-- Servo: Webots maxTorque 9 N·m; kp/kv/armature/damping tuned (README.md, "Tuning"). -->
      <joint type="hinge" armature="0.01" damping="0.05" frictionloss="0"/>
      <position kp="100" kv="2" forcerange="-9 9" inheritrange="1"/>
      <geom type="box" material="shell" friction="1 0.005 0.0001"/>
      <default class="pitch">
        <joint axis="0 1 0"/>
      </default>
      <default class="roll">
        <joint axis="1 0 0"/>
      </default>
      <default class="yaw">
        <joint axis="0 0 1"/>
      </default>
      <default class="sole">
        <geom material="rubber"/>
      </default>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" material="frame"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="shell" rgba="0.82 0.84 0.88 1"/>
    <material name="frame" rgba="0.35 0.37 0.42 1"/>
    <material name="rubber" rgba="0.12 0.12 0.12 1"/>
    <material name="visor" rgba="0.15 0.25 0.45 1"/>
  </asset>

  <worldbody>
    <body name="torso" pos="0 0 0.282" childclass="hoap2">
      <freejoint name="root"/>
      <inertial pos="-0.03 0.000279815 0.0671529" mass="2.37622"
                fullinertia="0.008602 0.011272 0.009781 -0.000016 0.000478 -0.000003"/>
      <geom name="torso_front" pos="-0.021 0 0.056" size="0.05 0.067 0.0675"/>
      <geom name="torso_back" pos="-0.099 0 0.09" size="0.0315 0.067 0.0665"/>
      <geom name="torso_low" pos="-0.089 0 -0.005" size="0.0215 0.067 0.0265"/>

      <body name="pelvis">
        <joint name="body_joint_1" axis="0 -1 0" range="-0.017453 1.5708"/>
        <inertial pos="-0.025737 0.000362732 0.00556017" mass="0.49768"
                  fullinertia="0.000016 0.000345 0.000330 0.000005 0.000071 -0.000001"/>
        <!-- Webots gives the pelvis no collision shape (a 1 mm FAKE_BOX); these are its visual blocks. -->
        <geom class="visual" pos="-0.034 0 0" size="0.0185 0.06675 0.02325"/>
        <geom class="visual" pos="-0.034 0.039 -0.0235" size="0.0175 0.0125 0.04"/>
        <geom class="visual" pos="-0.034 -0.039 -0.0235" size="0.0175 0.0125 0.04"/>

        <!-- Left leg: hip yaw -> hip pitch -> hip roll -> knee -> ankle pitch -> ankle roll. -->
        <body name="left_hip_yaw" pos="-0.034 0.039 -0.055">
          <joint name="lleg_joint_1" class="yaw" range="-0.541052 1.58825"/>
          <inertial pos="0 0 0" mass="0.039388" diaginertia="3.5e-6 3.5e-6 3.5e-6"/>
          <body name="left_hip_pitch">
            <joint name="lleg_joint_3" class="pitch" range="-1.43117 1.23918"/>
            <inertial pos="0 0 0" mass="0.438537" diaginertia="3.9e-5 3.9e-5 3.9e-5"/>
            <body name="left_thigh">
              <joint name="lleg_joint_2" class="roll" range="-0.36652 0.541052"/>
              <inertial pos="0.0035 0.0006 -0.0033" mass="0.172696"
                        fullinertia="0.000532 0.000529 0.000112 0.000001 0.000069 -0.000005"/>
              <geom name="left_thigh" pos="0.013 0 -0.045" size="0.026 0.0315 0.055"/>
              <body name="left_shank" pos="0 0 -0.1">
                <joint name="lleg_joint_4" class="pitch" range="-0.017453 2.26893"/>
                <inertial pos="0.0117225 0.00297242 -0.0429459" mass="0.285827"
                          fullinertia="0.000532 0.000529 0.000112 0.000001 0.000069 -0.000005"/>
                <geom name="left_shank" pos="0.008 0 -0.05" size="0.0275 0.0315 0.05"/>
                <body name="left_ankle" pos="0 0 -0.1">
                  <joint name="lleg_joint_5" class="pitch" range="-1.06465 1.06465"/>
                  <inertial pos="0.00465209 0.000781354 0.0032429" mass="0.171128"
                            diaginertia="0.000002 0.000006 0.000004"/>
                  <body name="left_foot">
                    <joint name="lleg_joint_6" class="roll" range="-0.43633 0.43633"/>
                    <inertial pos="0.00382498 -7.8506e-05 -0.0248732" mass="0.136753"
                              fullinertia="0.000079 0.000139 0.000156 0 -0.000008 0"/>
                    <geom name="left_foot" pos="0.01 0 -0.015" size="0.0475 0.0325 0.0195"/>
                    <!-- Sole plate (Webots TouchSensor), in its own frame rotated 90 deg about y. -->
                    <body name="left_sole" pos="0.0112 0 -0.033" axisangle="0 1 0 1.5708">
                      <inertial pos="0 0 0" mass="0.02" diaginertia="0.000021 0.000015 0.000007"/>
                      <geom name="left_sole" class="sole" size="0.0075 0.031 0.047"/>
                      <site name="left_sole" type="box" size="0.0076 0.0311 0.0471" group="4"/>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>

        <!-- Right leg: the mirror of the left, with its own Webots masses and limits. -->
        <body name="right_hip_yaw" pos="-0.034 -0.039 -0.055">
          <joint name="rleg_joint_1" class="yaw" range="-1.58825 0.541052"/>
          <inertial pos="0 0 0" mass="0.039388" diaginertia="3.5e-6 3.5e-6 3.5e-6"/>
          <body name="right_hip_pitch">
            <joint name="rleg_joint_3" class="pitch" range="-1.43117 1.23918"/>
            <inertial pos="0 0 0" mass="0.438575" diaginertia="3.9e-5 3.9e-5 3.9e-5"/>
            <body name="right_thigh">
              <joint name="rleg_joint_2" class="roll" range="-0.541052 0.36652"/>
              <inertial pos="0.0034717 -0.000501018 -0.00328966" mass="0.172696"
                        fullinertia="0.000532 0.000529 0.000112 -0.000001 0.000069 0.000004"/>
              <geom name="right_thigh" pos="0.013 0 -0.045" size="0.026 0.0315 0.055"/>
              <body name="right_shank" pos="0 0 -0.1">
                <joint name="rleg_joint_4" class="pitch" range="-0.017453 2.26893"/>
                <!-- Webots shares LLEG_JOINT4_PHYSICS between both shanks (CoM y not mirrored). -->
                <inertial pos="0.0117225 0.00297242 -0.0429459" mass="0.285827"
                          fullinertia="0.000532 0.000529 0.000112 0.000001 0.000069 -0.000005"/>
                <geom name="right_shank" pos="0.008 0 -0.05" size="0.0275 0.0315 0.05"/>
                <body name="right_ankle" pos="0 0 -0.1">
                  <joint name="rleg_joint_5" class="pitch" range="-1.06465 1.06465"/>
                  <inertial pos="0.00465209 0.000781354 0.0032429" mass="0.171128"
                            diaginertia="0.000002 0.000006 0.000004"/>
                  <body name="right_foot">
                    <joint name="rleg_joint_6" class="roll" range="-0.43633 0.43633"/>
                    <inertial pos="0.00382498 -7.8506e-05 -0.0248732" mass="0.136753"
                              fullinertia="0.000079 0.000139 0.000156 0 -0.000008 0"/>
                    <geom name="right_foot" pos="0.01 0 -0.015" size="0.0475 0.0325 0.0195"/>
                    <body name="right_sole" pos="0.0112 0 -0.033" axisangle="0 1 0 1.5708">
                      <!-- Webots gives this plate no inertia: the box's, about the sensor frame's axes. -->
                      <inertial pos="0 0 0" mass="0.02" diaginertia="0.0000211 0.0000151 0.0000068"/>
                      <geom name="right_sole" class="sole" size="0.0075 0.031 0.047"/>
                      <site name="right_sole" type="box" size="0.0076 0.0311 0.0471" group="4"/>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>

      <!-- Left arm: at zero pose it points forward (+x); shoulder pitch +90 deg brings it down. -->
      <body name="left_shoulder_pitch" pos="-0.034 0.0995 0.09">
        <joint name="larm_joint_1" class="pitch" range="-1.5882 2.6354"/>
        <inertial pos="0 0 0" mass="0.199031" diaginertia="1.8e-5 1.8e-5 1.8e-5"/>
        <body name="left_shoulder">
          <joint name="larm_joint_2" class="yaw" range="-0.0175 1.6755"/>
          <inertial pos="0.00991179 -0.00010261 -0.00228301" mass="0.201439"
                    fullinertia="0.000258 0.000278 0.000086 0 -0.00002 0"/>
          <geom name="left_shoulder" pos="0.0045 0 -0.021" size="0.0265 0.022 0.048"/>
          <body name="left_upper_arm">
            <joint name="larm_joint_3" class="roll" range="-1.5882 1.5882"/>
            <inertial pos="0.0683622 -0.00294852 -2.62609e-05" mass="0.218287"
                      fullinertia="0.000056 0.000105 0.000117 0.000002 0 0"/>
            <geom name="left_upper_arm" pos="0.066 0 0" size="0.0335 0.021 0.0175"/>
            <body name="left_forearm" pos="0.101 0 0">
              <joint name="larm_joint_4" class="pitch" range="-2.0071 0.01745"/>
              <inertial pos="0.0462509 -0.00506704 -0.00529933" mass="0.167592"
                        fullinertia="0.000043 0.000105 0.000120 0.000004 0.000009 -0.000003"/>
              <geom name="left_elbow" pos="0.008 0 0.003" size="0.01 0.0205 0.011"/>
              <geom name="left_forearm" pos="0.05 0 -0.003" size="0.03 0.021 0.015"/>
              <body name="left_hand" pos="0.1 0 0">
                <joint name="larm_joint_5" class="roll" range="-1.0472 1.0472"/>
                <inertial pos="0 0 0" mass="0.0472" fullinertia="0.000006 0.000027 0.000031 -0.000007 0 0"/>
                <geom name="left_hand" pos="0.015 0.01 0" size="0.0311 0.0025 0.01" material="frame"/>
              </body>
            </body>
          </body>
        </body>
      </body>

      <body name="right_shoulder_pitch" pos="-0.034 -0.0995 0.09">
        <joint name="rarm_joint_1" class="pitch" range="-1.5882 2.6354"/>
        <inertial pos="0 0 0" mass="0.199031" diaginertia="1.8e-5 1.8e-5 1.8e-5"/>
        <body name="right_shoulder">
          <joint name="rarm_joint_2" class="yaw" range="-1.6755 0.0175"/>
          <inertial pos="0.00991179 -1.0018e-05 -0.00228428" mass="0.201439"
                    fullinertia="0.000258 0.000278 0.000086 0 -0.00002 0"/>
          <geom name="right_shoulder" pos="0.0045 0 -0.021" size="0.0265 0.022 0.048"/>
          <body name="right_upper_arm">
            <joint name="rarm_joint_3" class="roll" range="-1.5882 1.5882"/>
            <inertial pos="0.0686287 0.00296507 7.84781e-05" mass="0.220645"
                      fullinertia="0.000057 0.000107 0.000118 -0.000002 0 0"/>
            <geom name="right_upper_arm" pos="0.066 0 0" size="0.0335 0.021 0.0175"/>
            <body name="right_forearm" pos="0.101 0 0">
              <joint name="rarm_joint_4" class="pitch" range="-2.0071 0.01745"/>
              <inertial pos="0.0462381 0.00506243 -0.00529577" mass="0.167552"
                        fullinertia="0.000043 0.000105 0.000119 -0.000004 0.000009 0.000003"/>
              <geom name="right_elbow" pos="0.008 0 0.003" size="0.01 0.0205 0.011"/>
              <geom name="right_forearm" pos="0.05 0 -0.003" size="0.03 0.021 0.015"/>
              <body name="right_hand" pos="0.1 0 0">
                <joint name="rarm_joint_5" class="roll" range="-1.0472 1.0472"/>
                <inertial pos="0 0 0" mass="0.0472" fullinertia="0.000006 0.000027 0.000031 -0.000007 0 0"/>
                <geom name="right_hand" pos="0.015 -0.01 0" size="0.0311 0.0025 0.01" material="frame"/>
              </body>
            </body>
          </body>
        </body>
      </body>

      <body name="neck" pos="-0.034 0 0.09">
        <joint name="head_joint_1" class="yaw" range="-1.0472 1.0472"/>
        <inertial pos="0 0 0" mass="0.0208892" diaginertia="1.9e-6 1.9e-6 1.9e-6"/>
        <body name="head" pos="0.008 0 0.081">
          <joint name="head_joint_2" class="pitch" range="-0.2618 1.0472"/>
          <inertial pos="0.000529511 -0.000235569 0.00394438" mass="0.0669886"
                    diaginertia="0.000047 0.000047 0.000039"/>
          <geom name="head" type="sphere" pos="0 0 -0.007" size="0.038"/>
          <geom class="visual" type="box" pos="0.03 0 -0.007" size="0.012 0.028 0.012" material="visor"/>
          <!-- Top of the head sphere: 0.202 m above the torso origin at zero pose. -->
          <site name="head" pos="0 0 0.031" size="0.005"/>
        </body>
      </body>
    </body>
  </worldbody>

  <contact>
    <!-- Not parent and child, yet overlapping at home and at zero pose (README.md, "Collision"). -->
    <exclude body1="left_shank" body2="left_foot"/>
    <exclude body1="right_shank" body2="right_foot"/>
  </contact>

  <actuator>
    <position class="hoap2" name="body_joint_1" joint="body_joint_1"/>
    <position class="hoap2" name="lleg_joint_1" joint="lleg_joint_1"/>
    <position class="hoap2" name="lleg_joint_3" joint="lleg_joint_3"/>
    <position class="hoap2" name="lleg_joint_2" joint="lleg_joint_2"/>
    <position class="hoap2" name="lleg_joint_4" joint="lleg_joint_4"/>
    <position class="hoap2" name="lleg_joint_5" joint="lleg_joint_5"/>
    <position class="hoap2" name="lleg_joint_6" joint="lleg_joint_6"/>
    <position class="hoap2" name="rleg_joint_1" joint="rleg_joint_1"/>
    <position class="hoap2" name="rleg_joint_3" joint="rleg_joint_3"/>
    <position class="hoap2" name="rleg_joint_2" joint="rleg_joint_2"/>
    <position class="hoap2" name="rleg_joint_4" joint="rleg_joint_4"/>
    <position class="hoap2" name="rleg_joint_5" joint="rleg_joint_5"/>
    <position class="hoap2" name="rleg_joint_6" joint="rleg_joint_6"/>
    <position class="hoap2" name="larm_joint_1" joint="larm_joint_1"/>
    <position class="hoap2" name="larm_joint_2" joint="larm_joint_2"/>
    <position class="hoap2" name="larm_joint_3" joint="larm_joint_3"/>
    <position class="hoap2" name="larm_joint_4" joint="larm_joint_4"/>
    <position class="hoap2" name="larm_joint_5" joint="larm_joint_5"/>
    <position class="hoap2" name="rarm_joint_1" joint="rarm_joint_1"/>
    <position class="hoap2" name="rarm_joint_2" joint="rarm_joint_2"/>
    <position class="hoap2" name="rarm_joint_3" joint="rarm_joint_3"/>
    <position class="hoap2" name="rarm_joint_4" joint="rarm_joint_4"/>
    <position class="hoap2" name="rarm_joint_5" joint="rarm_joint_5"/>
    <position class="hoap2" name="head_joint_1" joint="head_joint_1"/>
    <position class="hoap2" name="head_joint_2" joint="head_joint_2"/>
  </actuator>

  <sensor>
    <!-- The simulator reads head height from this sensor (sensordata, z component). -->
    <framepos name="head_pos" objtype="site" objname="head"/>
    <!-- HOAP-2's two sole force sensors (Webots TouchSensors "left touch"/"right touch"), N. -->
    <touch name="left_touch" site="left_sole"/>
    <touch name="right_touch" site="right_sole"/>
  </sensor>

  <keyframe>
    <!-- Fujitsu's standing posture: the first row of walk.csv read with motions/hoap2_csv.py (hip pitch
         -20 deg, knee +40, ankle pitch -22, shoulder pitch +90, abduction +-10, twist -+10, elbow -25).
         Torso pitched 2.009 deg forward and at 0.28212 m so both soles lie flat on the floor. -->
    <key name="home"
         qpos="0 0 0.28212489 0.99984627 0 0.017534056 0
               0.00025052573
               -0.00016701715 -0.34906585 -0.00025052573 0.6981317 -0.38372191 0
               -0.00016701715 -0.34889883 -0.00025052573 0.69788118 -0.38397244 0.00025052573
               1.5708798 0.1742824 -0.1742824 -0.43658284 0
               1.5705458 -0.17461643 0.17453293 -0.43608179 0
               0 0"
         ctrl="0.00025052573
               -0.00016701715 -0.34906585 -0.00025052573 0.6981317 -0.38372191 0
               -0.00016701715 -0.34889883 -0.00025052573 0.69788118 -0.38397244 0.00025052573
               1.5708798 0.1742824 -0.1742824 -0.43658284 0
               1.5705458 -0.17461643 0.17453293 -0.43608179 0
               0 0"/>
  </keyframe>
</mujoco>
