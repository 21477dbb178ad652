<!--
  KHR-2HV on a flat floor. The physics options live here (not in khr2hv.xml) so that another scene can
  change them; the values are the ones the realism gates were tuned with (README.md "Tuning").
-->
<mujoco model="khr2hv scene">
  <include file="khr2hv.xml"/>

  <!-- 2 ms steps; implicitfast integrates the servo damping (kv, joint damping) implicitly, which keeps the
       light links (10 g) stable; pyramidal friction cone (elliptic loses the PushUps get-up, SIM_NOTES) -->
  <option timestep="0.002" integrator="implicitfast" cone="pyramidal"/>

  <statistic center="0 0 0.17" extent="0.45"/>

  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global azimuth="150" elevation="-20"/>
  </visual>

  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.3 0.5 0.7" rgb2="0 0 0" width="512" height="3072"/>
    <texture type="2d" name="groundplane" builtin="checker" mark="edge" rgb1="0.2 0.3 0.4" rgb2="0.1 0.2 0.3"
             markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="groundplane" texture="groundplane" texuniform="true" texrepeat="5 5" reflectance="0.2"/>
  </asset>

  <worldbody>
    <light name="key" pos="0 0 1.5" dir="0 0 -1" directional="true"/>
    <!-- floor: Webots floor/khr2 contact pair coulombFriction 0.995, plus small torsional and rolling friction
         (used only with condim 4 / 6); priority 1 makes the floor's friction the contact's friction -->
    <geom name="floor" size="0 0 0.05" type="plane" material="groundplane" priority="1"
          friction="0.995 0.005 0.0001" condim="3" contype="1" conaffinity="1"/>
  </worldbody>
</mujoco>
