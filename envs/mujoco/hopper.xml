<!--
  BCPO Hopper: the planar one-legged hopper of Gymnasium's Hopper-v4 (torso, thigh, leg, foot;
  capsules of density 1000, so about 15.8 kg). Written for this project in body-local
  coordinates with fromto capsules; positions in the world, masses, joints, ranges, gears,
  contact and solver settings are those of the published task.

  qpos = (rootx, rootz, rooty, thigh, leg, foot); rootz starts at 1.25 (ref), so qpos[1] is the
  torso height.
-->
<mujoco model="bcpo_hopper">
  <compiler angle="degree" inertiafromgeom="true"/>
  <option timestep="0.002" integrator="RK4"/>

  <default>
    <joint limited="true" armature="1" damping="1"/>
    <geom type="capsule" density="1000" friction="0.9" contype="1" conaffinity="1" condim="1"
          margin="0.001" solref=".02 1" solimp=".8 .8 .01" rgba="0.8 0.6 0.4 1"/>
    <motor ctrllimited="true" ctrlrange="-1 1" gear="200"/>
    <default class="root">
      <joint limited="false" armature="0" damping="0" stiffness="0"/>
    </default>
  </default>

  <worldbody>
    <geom name="floor" type="plane" size="20 20 0.125" friction="1" condim="3"
          rgba="0.8 0.9 0.8 1"/>

    <body name="torso" pos="0 0 1.25">
      <joint name="rootx" class="root" type="slide" axis="1 0 0" pos="0 0 -1.25"/>
      <joint name="rootz" class="root" type="slide" axis="0 0 1" pos="0 0 -1.25" ref="1.25"/>
      <joint name="rooty" class="root" type="hinge" axis="0 1 0" pos="0 0 0"/>
      <geom name="torso_geom" fromto="0 0 0.2  0 0 -0.2" size="0.05"/>

      <!-- hip at z = 1.05 -->
      <body name="thigh" pos="0 0 -0.2">
        <joint name="thigh_joint" type="hinge" axis="0 -1 0" range="-150 0"/>
        <geom name="thigh_geom" fromto="0 0 0  0 0 -0.45" size="0.05"/>

        <!-- knee at z = 0.6 -->
        <body name="leg" pos="0 0 -0.45">
          <joint name="leg_joint" type="hinge" axis="0 -1 0" range="-150 0"/>
          <geom name="leg_geom" fromto="0 0 0  0 0 -0.5" size="0.04"/>

          <!-- ankle at z = 0.1; the foot reaches from 0.13 behind to 0.26 ahead of it -->
          <body name="foot" pos="0 0 -0.5">
            <joint name="foot_joint" type="hinge" axis="0 -1 0" range="-45 45"/>
            <geom name="foot_geom" fromto="-0.13 0 0  0.26 0 0" size="0.06" friction="2"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="thigh" joint="thigh_joint"/>
    <motor name="leg" joint="leg_joint"/>
    <motor name="foot" joint="foot_joint"/>
  </actuator>
</mujoco>
