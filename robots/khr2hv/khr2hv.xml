<!--
  Kondo KHR-2HV (17 DOF, 1.624 kg, 0.347 m) for MuJoCo.

  Kinematics, masses, centres of mass, inertias and collision boxes come from the Webots model
  cyberbotics/webots projects/robots/kondo/khr-2hv/protos/Khr2hv.proto (Apache-2.0, modelled by
  Laurent Lessieux), as summarised in the project's KHR2HV.md and KHR2HV_links.txt; see README.md here
  for the source of every number and for what was tuned.

  Frame: x forward, y left, z up; metres, kilograms, radians. The zero pose is Kondo's HomePos (arms hanging,
  legs straight). Hinge order is the Webots controller's joint order (#0 Head ... #16 Left_Foot); each body is
  named after the joint that moves it. Webots Box sizes are full extents, MuJoCo's are half extents (halved).
  All tunable servo and contact parameters live in the default classes below: a tuning change is one line.
-->
<mujoco model="khr2hv">
  <compiler angle="radian" autolimits="true"/>

  <custom>
    <!-- servo speed limit (rad/s): Webots sets every motor to 60 deg / 0.14 s; imitate's simulator enforces it -->
    <numeric name="max_joint_velocity" data="7.48"/>
  </custom>

  <default>
    <default class="khr2hv">
      <!-- servo gearbox: reflected rotor inertia (armature) and viscous loss; tuned, see README.md -->
      <joint type="hinge" armature="0.003" damping="0.1" frictionloss="0"/>
      <!-- KRS-788HV-like position servo: 2 N.m stall torque (Webots maxTorque); kp, kv tuned -->
      <position kp="28" kv="0.4" forcerange="-2 2" inheritrange="1"/>
      <!-- collision boxes: robot against the floor only (contype 1, conaffinity 0), as Webots' default
           selfCollision FALSE; mass comes from the explicit <inertial> of each body, not from geoms -->
      <geom type="box" contype="1" conaffinity="0" condim="3" friction="0.995 0.005 0.0001" density="0"
            group="0" rgba="0.75 0.75 0.78 1"/>
      <site group="5" rgba="1 0.2 0.2 1"/>
      <default class="sole">
        <geom rgba="0.2 0.2 0.25 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="torso" pos="0 0 0.209" childclass="khr2hv">
      <inertial pos="0.002944 0 0.038" mass="0.52" fullinertia="0.000973016 0.000994242 0.00088622 -1.50411e-07 0.000138619 -1.94996e-07"/>
      <freejoint name="root"/>
      <geom pos="0.0062 0 0.0196" size="0.02925 0.0355 0.0196355"/>
      <geom pos="-0.039 0 0.0687" size="0.02205 0.049339 0.0304015"/>
      <geom pos="0.0309 0 0.065" size="0.0154535 0.04955 0.029421"/>
      <geom pos="-0.0038 -0.0488 0.1001" size="0.02225 0.0007495 0.007552"/>
      <geom pos="-0.0037 0.0488 0.1005" size="0.02225 0.0007995 0.007205"/>
      <geom pos="0.0014 0 0.0688" size="0.01905 0.0583 0.026813"/>
      <!-- neck yaw -->
      <body name="Head" pos="0.008 0 0.0802">
        <inertial pos="0.0126 0.0001 0.0381" mass="0.09" fullinertia="1.3769e-05 2.54171e-05 1.82631e-05 0 3.6432e-07 0"/>
        <joint name="Head" axis="0 0 -1" range="-1.191733 1.191733"/>  <!-- observed -63.28..63.28 deg + 5 deg -->
        <geom pos="0.0104 0.0001 0.0399" size="0.022 0.0105 0.0184"/>
        <site name="head" pos="0.0104 0.0001 0.0583" size="0.004"/>  <!-- top of the head box -->
      </body>
      <!-- right arm: shoulder pitch, shoulder roll, elbow -->
      <body name="Right_Shoulder" pos="0 -0.0606 0.08">
        <inertial pos="-0.008527 -0.006719 0.00034" mass="0.01" fullinertia="1.0658e-06 4.2864e-06 4.70437e-06 -2.8544e-07 3.04706e-08 1.07954e-08"/>
        <joint name="Right_Shoulder" axis="0 1 0" range="-3.327034 0.08726646"/>  <!-- observed -185.62..0.00 deg + 5 deg -->
        <geom pos="0.0178 -0.0122 0.0002" size="0.0031045 0.0155 0.008"/>
        <geom pos="-0.0304 -0.0144 0.0007" size="0.00525 0.01325 0.0085"/>
        <geom pos="-0.0061 -0.0009 0.0002" size="0.027 0.003842 0.011"/>
        <body name="Right_Arm1" pos="0 -0.0217 0">
          <inertial pos="-0.00738 -4e-05 -0.020941" mass="0.059" fullinertia="2.45053e-05 3.34757e-05 1.42917e-05 -5.43654e-08 1.81175e-06 7.36287e-08"/>
          <joint name="Right_Arm1" axis="1 0 0" range="-3.290218 0.08726646"/>  <!-- observed -183.52..0.00 deg + 5 deg -->
          <geom pos="-0.0304 -0.0005 -0.052" size="0.00525 0.0085 0.01325"/>
          <geom pos="0.0187 0 -0.0498" size="0.0022385 0.008 0.0155"/>
          <geom pos="-0.0061 0 -0.038" size="0.027 0.012 0.004902"/>
          <geom pos="-0.0065 0 -0.01" size="0.0184 0.012 0.02225"/>
          <body name="Right_Hand" pos="0 0 -0.0593">
            <inertial pos="-0.005629 -0.000675 -0.017378" mass="0.06" fullinertia="2.03338e-05 2.39518e-05 9.66407e-06 9.85891e-08 -1.31239e-06 -1.0281e-06"/>
            <joint name="Right_Hand" axis="1 0 0" range="-1.688742 2.17348"/>  <!-- observed -91.76..119.53 deg + 5 deg -->
            <geom pos="-0.0044 -0.0079 -0.07" axisangle="0.362875 -0.362875 0.85828 1.72303" size="0.001 0.0125 0.004284"/>
            <geom pos="0.0111 -0.0015 -0.0448" size="0.000762 0.0105 0.01035"/>
            <geom pos="-0.0024 0 -0.0369" size="0.01445 0.012 0.0036"/>
            <geom pos="-0.0065 0 -0.0107" size="0.0184 0.012 0.02275"/>
            <geom pos="-0.0025 -0.0111 -0.0492" size="0.01445 0.0008885 0.0152015"/>
          </body>
        </body>
      </body>
      <!-- left arm: shoulder pitch, shoulder roll, elbow -->
      <body name="Left_Shoulder" pos="0 0.0606 0.08">
        <inertial pos="-0.008527 0.006719 0.00034" mass="0.01" fullinertia="1.0658e-06 4.2864e-06 4.70437e-06 2.8544e-07 3.04706e-08 -1.07954e-08"/>
        <joint name="Left_Shoulder" axis="0 -1 0" range="-0.08726646 3.327034"/>  <!-- observed 0.00..185.62 deg + 5 deg -->
        <geom pos="0.0178 0.0122 0.0002" size="0.0031045 0.0155 0.008"/>
        <geom pos="-0.0304 0.0144 0.0007" size="0.00525 0.01325 0.0085"/>
        <geom pos="-0.0061 0.0009 0.0002" size="0.027 0.003842 0.011"/>
        <body name="Left_Arm1" pos="0 0.0217 0">
          <inertial pos="-0.007386 4e-05 -0.021023" mass="0.059" fullinertia="2.43977e-05 3.34066e-05 1.43276e-05 5.47598e-08 -1.82113e-06 7.39883e-08"/>
          <joint name="Left_Arm1" axis="1 0 0" range="-0.08726646 3.290218"/>  <!-- observed 0.00..183.52 deg + 5 deg -->
          <geom pos="-0.0304 0.0005 -0.052" size="0.00525 0.0085 0.01325"/>
          <geom pos="0.0187 0 -0.0498" size="0.0022385 0.008 0.0155"/>
          <geom pos="-0.0061 0 -0.038" size="0.027 0.012 0.004902"/>
          <geom pos="-0.0065 0 -0.01" size="0.0184 0.012 0.022"/>
          <body name="Left_Hand" pos="0 0 -0.0593">
            <inertial pos="-0.005644 0.000663 -0.017259" mass="0.06" fullinertia="2.05986e-05 2.42223e-05 9.66478e-06 -9.71938e-08 1.2928e-06 1.0114e-06"/>
            <joint name="Left_Hand" axis="1 0 0" range="-2.17348 1.688742"/>  <!-- observed -119.53..91.76 deg + 5 deg -->
            <geom pos="-0.0044 0.0079 -0.07" axisangle="-0.362875 0.362875 0.85828 1.72303" size="0.001 0.0125 0.004284"/>
            <geom pos="0.0111 0.0015 -0.0448" size="0.000762 0.0105 0.01035"/>
            <geom pos="-0.0024 0 -0.0369" size="0.01445 0.012 0.0036"/>
            <geom pos="-0.0065 0 -0.0107" size="0.0184 0.012 0.02275"/>
            <geom pos="-0.0024 0.0111 -0.0492" size="0.01445 0.0008885 0.0152015"/>
          </body>
        </body>
      </body>
      <!-- right leg: hip roll, hip pitch, knee, ankle pitch, ankle roll -->
      <body name="Right_Hip" pos="0 -0.023 0.014">
        <inertial pos="0.002342 -0.004949 -0.021901" mass="0.01" fullinertia="3.56787e-06 3.55807e-06 4.66035e-06 2.61591e-07 4.93299e-07 -5.42561e-07"/>
        <joint name="Right_Hip" axis="-1 0 0" range="-0.3327034 1.688742"/>  <!-- observed -14.06..91.76 deg + 5 deg -->
        <geom pos="0.0064 0.0187 -0.0345" size="0.008 0.0022385 0.0155"/>
        <geom pos="0.0069 -0.0304 -0.0368" size="0.0085 0.00525 0.01325"/>
        <geom pos="0.0003 0 -0.0207" size="0.027 0.009 0.0040495"/>
        <geom pos="0.0073 -0.0061 -0.0235" size="0.009868 0.027 0.0045475"/>
        <geom pos="0.0241 0 -0.0095" size="0.0028775 0.008 0.0155"/>
        <geom pos="-0.024 0.0005 -0.0072" size="0.00525 0.0085 0.01325"/>
        <body name="Right_Leg1" pos="0.0064 0 -0.045">
          <inertial pos="0 -0.0089 -0.021" mass="0.096" fullinertia="5.61397e-05 4.03198e-05 2.44378e-05 8.39696e-08 1.08804e-07 -1.77151e-06"/>
          <joint name="Right_Leg1" axis="0 1 0" range="-1.688742 1.964859"/>  <!-- observed -91.76..107.58 deg + 5 deg -->
          <geom pos="0.0005 -0.0304 -0.0512" size="0.0085 0.00525 0.01325"/>
          <geom pos="0 0.0177 -0.049" size="0.008 0.0032 0.0155"/>
          <geom pos="0 -0.0061 -0.0373" size="0.012 0.027 0.005735"/>
          <geom pos="0 -0.0065 -0.0092" size="0.012 0.0189 0.02225"/>
          <body name="Right_leg3" pos="0 0 -0.059">
            <inertial pos="0.007016 -0.00835 -0.03388" mass="0.17" fullinertia="0.000130273 0.000143687 5.3366e-05 -7.52284e-07 -1.76766e-06 -1.36713e-06"/>
            <joint name="Right_leg3" axis="0 1 0" range="-0.9462957 2.296199"/>  <!-- observed -49.22..126.56 deg + 5 deg -->
            <geom pos="0.0094 -0.0065 -0.0295" size="0.023918 0.0185 0.043471"/>
            <body name="Right_Ankle" pos="0 0 -0.0583">
              <inertial pos="0.002661 -0.005324 -0.019955" mass="0.012" fullinertia="5.29755e-06 4.53765e-06 5.86413e-06 -1.22323e-07 2.99327e-07 8.70152e-07"/>
              <joint name="Right_Ankle" axis="0 -1 0" range="-1.743966 1.40649"/>  <!-- observed -94.92..75.59 deg + 5 deg -->
              <geom pos="0 0.0177 -0.0097" size="0.008 0.0027 0.0155"/>
              <geom pos="0.0046 0 -0.0228" size="0.0255 0.008662 0.0036205"/>
              <geom pos="-0.018 0 -0.0347" size="0.0022385 0.008 0.0155"/>
              <geom pos="0.0276 0 -0.0375" size="0.0025 0.008 0.0127195"/>
              <geom pos="0.0005 -0.0304 -0.0074" size="0.0085 0.00525 0.01325"/>
              <body name="Right_Foot" pos="-0.0064 0 -0.0442">
                <inertial pos="0.011881 -0.016436 -0.002142" mass="0.09" fullinertia="3.66769e-05 4.9611e-05 7.16245e-05 -1.69478e-07 4.49318e-07 1.90379e-06"/>
                <joint name="Right_Foot" axis="-1 0 0" range="-0.5781403 0.4554219"/>  <!-- observed -28.12..21.09 deg + 5 deg -->
                <geom name="right_sole" class="sole" pos="0.0128 -0.01 -0.0125" size="0.05 0.0305 0.0039055"/>
                <geom pos="0.0116 -0.01 0.001" size="0.028 0.0202 0.0115"/>
              </body>
            </body>
          </body>
        </body>
      </body>
      <!-- left leg: hip roll, hip pitch, knee, ankle pitch, ankle roll -->
      <body name="Left_Hip" pos="0 0.023 0.014">
        <inertial pos="0.002342 0.004949 -0.021901" mass="0.01" fullinertia="3.56787e-06 3.55807e-06 4.66035e-06 -2.61591e-07 4.93299e-07 5.42561e-07"/>
        <joint name="Left_Hip" axis="-1 0 0" range="-1.688742 0.3327034"/>  <!-- observed -91.76..14.06 deg + 5 deg -->
        <geom pos="0.0064 -0.0187 -0.0345" size="0.008 0.0022385 0.0155"/>
        <geom pos="0.0069 0.0304 -0.0368" size="0.0085 0.00525 0.01325"/>
        <geom pos="0.0003 0 -0.0207" size="0.027 0.009 0.0040495"/>
        <geom pos="0.0073 0.0061 -0.0235" size="0.009868 0.027 0.0045475"/>
        <geom pos="0.0241 0 -0.0095" size="0.0028775 0.008 0.0155"/>
        <geom pos="-0.024 -0.0005 -0.0072" size="0.00525 0.0085 0.01325"/>
        <body name="Left_Leg1" pos="0.0064 0 -0.045">
          <inertial pos="3.7e-05 0.008875 -0.020866" mass="0.096" fullinertia="5.57465e-05 3.99267e-05 2.44378e-05 -8.39696e-08 1.09262e-07 1.78229e-06"/>
          <joint name="Left_Leg1" axis="0 -1 0" range="-1.964859 1.688742"/>  <!-- observed -107.58..91.76 deg + 5 deg -->
          <geom pos="0.0005 0.0304 -0.0512" size="0.0085 0.00525 0.01325"/>
          <geom pos="0 -0.0177 -0.049" size="0.008 0.0032 0.0155"/>
          <geom pos="0 0.0061 -0.0367" size="0.012 0.027 0.005735"/>
          <geom pos="0 0.0065 -0.0092" size="0.012 0.0189 0.02225"/>
          <body name="Left_Leg3" pos="0 0 -0.059">
            <inertial pos="0.007016 0.00834 -0.03388" mass="0.17" fullinertia="0.000130058 0.000143687 5.31506e-05 7.48218e-07 -1.76766e-06 1.35974e-06"/>
            <joint name="Left_Leg3" axis="0 -1 0" range="-2.296199 0.9462957"/>  <!-- observed -126.56..49.22 deg + 5 deg -->
            <geom pos="0.0094 0.0065 -0.0295" size="0.023918 0.0184 0.043471"/>
            <body name="Left_Ankle" pos="0 0 -0.0583">
              <inertial pos="0.00259 0.004257 -0.019681" mass="0.012" fullinertia="5.11243e-06 4.48398e-06 5.61436e-06 8.8618e-08 2.99851e-07 -7.06933e-07"/>
              <joint name="Left_Ankle" axis="0 1 0" range="-1.40649 1.743966"/>  <!-- observed -75.59..94.92 deg + 5 deg -->
              <geom pos="0 -0.0177 -0.0097" size="0.008 0.0032 0.0155"/>
              <geom pos="0.0046 0 -0.0228" size="0.0255 0.008662 0.0036205"/>
              <geom pos="-0.018 0 -0.0347" size="0.0022385 0.008 0.0155"/>
              <geom pos="0.0276 0 -0.0375" size="0.0025 0.008 0.0127195"/>
              <geom pos="0.0005 0.0286 -0.0074" size="0.0085 0.00525 0.01325"/>
              <body name="Left_Foot" pos="-0.0064 0 -0.0442">
                <inertial pos="0.011881 0.016436 -0.002142" mass="0.09" fullinertia="3.66769e-05 4.9611e-05 7.16245e-05 1.69478e-07 4.49318e-07 -1.90379e-06"/>
                <joint name="Left_Foot" axis="-1 0 0" range="-0.4554219 0.5781403"/>  <!-- observed -21.09..28.12 deg + 5 deg -->
                <geom name="left_sole" class="sole" pos="0.0128 0.01 -0.0125" size="0.05 0.0305 0.0039055"/>
                <geom pos="0.0116 0.01 0.001006" size="0.028 0.0202 0.0115"/>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>

  </worldbody>

  <actuator>
    <!-- one position servo per hinge, named after it, in hinge order; gains in the khr2hv default class -->
    <position class="khr2hv" name="Head" joint="Head"/>
    <position class="khr2hv" name="Right_Shoulder" joint="Right_Shoulder"/>
    <position class="khr2hv" name="Right_Arm1" joint="Right_Arm1"/>
    <position class="khr2hv" name="Right_Hand" joint="Right_Hand"/>
    <position class="khr2hv" name="Left_Shoulder" joint="Left_Shoulder"/>
    <position class="khr2hv" name="Left_Arm1" joint="Left_Arm1"/>
    <position class="khr2hv" name="Left_Hand" joint="Left_Hand"/>
    <position class="khr2hv" name="Right_Hip" joint="Right_Hip"/>
    <position class="khr2hv" name="Right_Leg1" joint="Right_Leg1"/>
    <position class="khr2hv" name="Right_leg3" joint="Right_leg3"/>
    <position class="khr2hv" name="Right_Ankle" joint="Right_Ankle"/>
    <position class="khr2hv" name="Right_Foot" joint="Right_Foot"/>
    <position class="khr2hv" name="Left_Hip" joint="Left_Hip"/>
    <position class="khr2hv" name="Left_Leg1" joint="Left_Leg1"/>
    <position class="khr2hv" name="Left_Leg3" joint="Left_Leg3"/>
    <position class="khr2hv" name="Left_Ankle" joint="Left_Ankle"/>
    <position class="khr2hv" name="Left_Foot" joint="Left_Foot"/>
  </actuator>

  <sensor>
    <!-- the simulator reads head height (z, m) from here: the paper's fall measure -->
    <framepos name="head_pos" objtype="site" objname="head"/>
  </sensor>

  <keyframe>
    <!-- Kondo's HomePos (every channel 16384 = 0 rad); soles 0.1 mm above the floor -->
    <key name="home" qpos="0 0 0.209 1 0 0 0  0  0 0 0  0 0 0  0 0 0 0 0  0 0 0 0 0" ctrl="0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0"/>
  </keyframe>
</mujoco>
