<!--
  BCPO CartPole for MuJoCo: a cart on a frictionless rail and a uniform rod on an unactuated,
  undamped hinge, with the classic CartPole's constants (cart 1 kg, pole 0.1 kg, pole half-length
  0.5 m, gravity 9.8, force 10 N per unit of action). The pole's inertia about its centre of mass
  is that of a thin rod, m (2l)^2 / 12, so the equations of motion are those the classic CartPole
  integrates; MuJoCo integrates them with its semi-implicit Euler at 0.01 s, two steps per
  control step (tau = 0.02 s).

  The context (pole_mass, pole_length, cart_mass) is applied by the plugin to the compiled model:
  it rewrites the masses, the pole's geom size and position, centre of mass and inertia, so the
  numbers below must stay consistent with plugins/mujoco/src/mujoco_env.cpp (the plugin checks
  them when it loads the model).
-->
<mujoco model="bcpo_cartpole">
  <compiler angle="radian" inertiafromgeom="false"/>
  <option timestep="0.01" integrator="Euler" gravity="0 0 -9.8">
    <!-- Nothing touches: the cart rides a rail, the pole swings through it. -->
    <flag contact="disable"/>
  </option>

  <default>
    <joint limited="false" damping="0" armature="0" frictionloss="0"/>
    <geom contype="0" conaffinity="0"/>
  </default>

  <worldbody>
    <geom name="rail" type="box" pos="0 0 0" size="3 0.01 0.01" rgba="0.3 0.3 0.3 1"/>
    <body name="cart" pos="0 0 0">
      <joint name="slider" type="slide" axis="1 0 0"/>
      <inertial pos="0 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>
      <geom name="cart_geom" type="box" size="0.2 0.1 0.05" rgba="0.2 0.4 0.8 1"/>
      <body name="pole" pos="0 0 0">
        <!-- theta = 0 is upright; a positive angle tilts the tip towards +x. -->
        <joint name="hinge" type="hinge" axis="0 1 0"/>
        <!-- Thin rod of radius 0.02: Ixx = Iyy = 0.1 * 1^2 / 12, Izz = 0.1 * 0.02^2 / 2. -->
        <inertial pos="0 0 0.5" mass="0.1" diaginertia="0.008333333333333333 0.008333333333333333 2e-05"/>
        <geom name="pole_geom" type="capsule" pos="0 0 0.5" size="0.02 0.5" rgba="0.8 0.5 0.2 1"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="push" joint="slider" gear="10" ctrllimited="true" ctrlrange="-1 1"/>
  </actuator>
</mujoco>
