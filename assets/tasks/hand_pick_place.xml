<!-- hand_pick_place: a 6 x 10 x 7 cm block (free body) sized for an Allegro power grasp, and a low open container.
     The task randomises the block's x, y, yaw and the container's x, y. -->
<mujoco model="hand_pick_place">
  <include file="../common/scene.xml"/>
  <worldbody>
    <body name="block" pos="0 -0.12 0.035">
      <freejoint name="block"/>
      <geom name="block" type="box" size="0.03 0.05 0.035" mass="0.12" material="object_mat" friction="1.5 0.02 0.0005" condim="4"/>
    </body>
    <body name="container" pos="0 0.16 0">
      <geom name="container_floor" type="box" size="0.12 0.1 0.004" pos="0 0 0.004" material="fixture_mat"/>
      <geom name="container_wall_px" type="box" size="0.005 0.1 0.015" pos="0.115 0 0.015" material="fixture_mat"/>
      <geom name="container_wall_nx" type="box" size="0.005 0.1 0.015" pos="-0.115 0 0.015" material="fixture_mat"/>
      <geom name="container_wall_py" type="box" size="0.12 0.005 0.015" pos="0 0.095 0.015" material="fixture_mat"/>
      <geom name="container_wall_ny" type="box" size="0.12 0.005 0.015" pos="0 -0.095 0.015" material="fixture_mat"/>
    </body>
  </worldbody>
</mujoco>
