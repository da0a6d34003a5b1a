<!-- gripper_pick_place: a 4 cm cube (free body) and an open-top container (fixed walls).
     The task randomises the cube's x, y, yaw and the container's x, y. -->
<mujoco model="gripper_pick_place">
  <include file="../common/scene.xml"/>
  <worldbody>
    <body name="cube" pos="0 -0.1 0.02">
      <freejoint name="cube"/>
      <geom name="cube" type="box" size="0.02 0.02 0.02" mass="0.08" material="object_mat" friction="1.2 0.01 0.0001" condim="4"/>
    </body>
    <body name="container" pos="0 0.15 0">
      <geom name="container_floor" type="box" size="0.08 0.08 0.004" pos="0 0 0.004" material="fixture_mat"/>
      <geom name="container_wall_px" type="box" size="0.005 0.08 0.025" pos="0.075 0 0.025" material="fixture_mat"/>
      <geom name="container_wall_nx" type="box" size="0.005 0.08 0.025" pos="-0.075 0 0.025" material="fixture_mat"/>
      <geom name="container_wall_py" type="box" size="0.08 0.005 0.025" pos="0 0.075 0.025" material="fixture_mat"/>
      <geom name="container_wall_ny" type="box" size="0.08 0.005 0.025" pos="0 -0.075 0.025" material="fixture_mat"/>
    </body>
  </worldbody>
</mujoco>
