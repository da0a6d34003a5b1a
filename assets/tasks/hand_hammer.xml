<!-- hand_hammer: a hammer (free body: square handle raised on a head and a pommel, so fingers fit under it)
     and a nail on a slide joint in a board. The nail resists with dry friction and damping on its joint.
     The task randomises the hammer's x, y, yaw and the board's x, y. -->
<mujoco model="hand_hammer">
  <include file="../common/scene.xml"/>
  <asset>
    <material name="wood_mat" rgba="0.55 0.35 0.2 1"/>
    <material name="steel_mat" rgba="0.6 0.62 0.66 1"/>
  </asset>
  <worldbody>
    <body name="hammer" pos="0 -0.15 0.045">
      <freejoint name="hammer"/>
      <geom name="hammer_handle" type="box" size="0.015 0.09 0.015" mass="0.1" material="wood_mat" friction="1.5 0.02 0.0005" condim="4"/>
      <geom name="hammer_head" type="box" size="0.04 0.022 0.0275" pos="0 0.112 -0.0175" mass="0.25" material="steel_mat" friction="0.8 0.01 0.0001"/>
      <geom name="hammer_pommel" type="box" size="0.015 0.012 0.015" pos="0 -0.078 -0.03" mass="0.03" material="wood_mat"/>
      <site name="hammer_face" pos="0 0.112 -0.045" size="0.004" rgba="0 1 0 1"/>
    </body>
    <body name="board" pos="0 0.12 0">
      <geom name="board" type="box" size="0.06 0.06 0.015" pos="0 0 0.015" material="wood_mat"/>
      <!-- gravcomp: the board holds the nail up; without it MuJoCo's soft dry friction lets it creep down -->
      <body name="nail" pos="0 0 0.03" gravcomp="1">
        <!-- depth [m] below the start (negative down); dry friction 6 N and damping 30 N s/m resist driving -->
        <joint name="nail" type="slide" axis="0 0 1" range="-0.035 0" damping="30" frictionloss="6" armature="0.01"/>
        <geom name="nail_head" type="cylinder" size="0.012 0.003" pos="0 0 0.04" mass="0.01" material="steel_mat"/>
        <geom name="nail_shank" type="cylinder" size="0.003 0.02" pos="0 0 0.017" mass="0.005" material="steel_mat" contype="0" conaffinity="0"/>
        <site name="nail_top" pos="0 0 0.043" size="0.003"/>
      </body>
    </body>
  </worldbody>
</mujoco>
