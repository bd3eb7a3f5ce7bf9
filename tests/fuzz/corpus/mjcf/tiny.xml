<mujoco model="m">
  <worldbody>
    <body name="torso" pos="0 0 1">
      <joint name="rootx" type="slide" axis="1 0 0"/>
      <geom name="g" type="capsule" fromto="0 0 0 0 0 0.4" size="0.05"/>
    </body>
  </worldbody>
  <actuator><motor joint="rootx" gear="100"/></actuator>
</mujoco>
