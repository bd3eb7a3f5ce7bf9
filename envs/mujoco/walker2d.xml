<!--
  BCPO Walker2d: the planar biped of Gymnasium's Walker2d-v4 (torso and two legs of thigh, leg
  and foot; capsules of density 1000). Written for this project in body-local coordinates with
  fromto capsules; world positions, masses, joints, ranges, gears, friction (feet 0.9 and 1.9)
  and solver settings are those of the published task.

  qpos = (rootx, rootz, rooty, thigh, leg, foot, thigh_left, leg_left, foot_left).
-->
<mujoco model="bcpo_walker2d">
  <compiler angle="degree" inertiafromgeom="true"/>
  <option timestep="0.002" integrator="RK4"/>

  <default>
    <joint limited="true" armature="0.01" damping="0.1"/>
    <geom type="capsule" density="1000" friction="0.7 0.1 0.1" contype="1" conaffinity="0"
          condim="3" rgba="0.8 0.6 0.4 1"/>
    <motor ctrllimited="true" ctrlrange="-1 1" gear="100"/>
    <default class="root">
      <joint limited="false" armature="0" damping="0" stiffness="0"/>
    </default>
    <default class="limb">
      <geom friction="0.9"/>
    </default>
  </default>

  <worldbody>
    <!-- The floor keeps the default friction (0.7). -->
    <geom name="floor" type="plane" size="40 40 40" conaffinity="1" rgba="0.8 0.9 0.8 1"/>

    <body name="torso" pos="0 0 1.25">
      <joint name="rootx" class="root" type="slide" axis="1 0 0" pos="0 0 -1.25"/>
      <joint name="rootz" class="root" type="slide" axis="0 0 1" pos="0 0 -1.25" ref="1.25"/>
      <joint name="rooty" class="root" type="hinge" axis="0 1 0" pos="0 0 0"/>
      <geom name="torso_geom" class="limb" fromto="0 0 0.2  0 0 -0.2" size="0.05"/>

      <!-- right leg: hip at z = 1.05, knee at 0.6, ankle at 0.1 -->
      <body name="thigh" pos="0 0 -0.2">
        <joint name="thigh_joint" type="hinge" axis="0 -1 0" range="-150 0"/>
        <geom name="thigh_geom" class="limb" fromto="0 0 0  0 0 -0.45" size="0.05"/>
        <body name="leg" pos="0 0 -0.45">
          <joint name="leg_joint" type="hinge" axis="0 -1 0" range="-150 0"/>
          <geom name="leg_geom" class="limb" fromto="0 0 0  0 0 -0.5" size="0.04"/>
          <body name="foot" pos="0 0 -0.5">
            <joint name="foot_joint" type="hinge" axis="0 -1 0" range="-45 45"/>
            <geom name="foot_geom" class="limb" fromto="0 0 0  0.2 0 0" size="0.06"/>
          </body>
        </body>
      </body>

      <!-- left leg: the same, with a grippier foot -->
      <body name="thigh_left" pos="0 0 -0.2">
        <joint name="thigh_left_joint" type="hinge" axis="0 -1 0" range="-150 0"/>
        <geom name="thigh_left_geom" class="limb" fromto="0 0 0  0 0 -0.45" size="0.05"
              rgba="0.7 0.3 0.6 1"/>
        <body name="leg_left" pos="0 0 -0.45">
          <joint name="leg_left_joint" type="hinge" axis="0 -1 0" range="-150 0"/>
          <geom name="leg_left_geom" class="limb" fromto="0 0 0  0 0 -0.5" size="0.04"
                rgba="0.7 0.3 0.6 1"/>
          <body name="foot_left" pos="0 0 -0.5">
            <joint name="foot_left_joint" type="hinge" axis="0 -1 0" range="-45 45"/>
            <geom name="foot_left_geom" class="limb" fromto="0 0 0  0.2 0 0" size="0.06"
                  friction="1.9" rgba="0.7 0.3 0.6 1"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="thigh" joint="thigh_joint"/>
    <motor name="leg" joint="leg_joint"/>
    <motor name="foot" joint="foot_joint"/>
    <motor name="thigh_left" joint="thigh_left_joint"/>
    <motor name="leg_left" joint="leg_left_joint"/>
    <motor name="foot_left" joint="foot_left_joint"/>
  </actuator>
</mujoco>
