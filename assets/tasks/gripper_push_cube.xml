<!-- gripper_push_cube: a 5 cm cube (free body) to push across the line x = 0 into the target disc (visual only).
     The task randomises the cube's x, y, yaw and the target's x, y. -->
<mujoco model="gripper_push_cube">
  <include file="../common/scene.xml"/>
  <worldbody>
    <geom name="line" type="box" size="0.003 0.3 0.0005" pos="0 0 0.0005" rgba="0.1 0.1 0.1 1" contype="0" conaffinity="0"/>
    <body name="target" pos="0.15 0 0">
      <geom name="target" type="cylinder" size="0.05 0.0008" pos="0 0 0.0008" material="target_mat" contype="0" conaffinity="0"/>
    </body>
    <body name="cube" pos="-0.12 0 0.025">
      <freejoint name="cube"/>
      <geom name="cube" type="box" size="0.025 0.025 0.025" mass="0.15" material="object_mat" friction="0.6 0.005 0.0001"/>
    </body>
  </worldbody>
</mujoco>
