<!-- hand_door: a door on a vertical hinge in a fixed frame, with a lever handle on a hinge about the door normal.
     Latch: the handle body carries a tongue that reaches past the door's free edge behind a fixed strike post;
     while the handle is up the tongue hits the post and the door cannot open. Pressing the lever down (about
     0.55 rad) lifts the tongue over the post. A spring returns the lever up.
     Door frame: the door faces -x (towards the robot) and opens towards -x. The task randomises x, y, yaw. -->
<mujoco model="hand_door">
  <include file="../common/scene.xml"/>
  <worldbody>
    <body name="frame" pos="0.15 0 0">
      <geom name="frame_hinge_post" type="box" size="0.015 0.015 0.17" pos="0.0 0.17 0.17" material="fixture_mat"/>
      <geom name="strike_post" type="box" size="0.01 0.015 0.089" pos="-0.051 -0.128 0.089" material="fixture_mat"/>
      <geom name="frame_base" type="box" size="0.03 0.16 0.004" pos="0.04 0.0 0.004" material="fixture_mat"/>
      <body name="door" pos="0 0.15 0">
        <!-- opening angle [rad]; the door swings towards -x -->
        <joint name="door" type="hinge" axis="0 0 -1" range="0 1.3" damping="0.3" frictionloss="0.1" armature="0.01"/>
        <geom name="door_panel" type="box" size="0.01 0.125 0.15" pos="0 -0.13 0.165" material="object_mat" mass="0.8"/>
        <geom name="handle_post" type="box" size="0.03 0.008 0.008" pos="-0.04 -0.215 0.16" material="fixture_mat" mass="0.02"/>
        <body name="handle" pos="-0.07 -0.215 0.16">
          <!-- lever angle [rad], positive = lever end down; the spring returns it up -->
          <joint name="handle" type="hinge" axis="-1 0 0" range="0 1.0" stiffness="0.3" springref="0" damping="0.02" armature="0.001"/>
          <geom name="lever" type="capsule" fromto="0 0 0 0 0.11 0" size="0.011" material="fixture_mat" mass="0.05" friction="1.5 0.02 0.0005" condim="4"/>
          <geom name="hub" type="cylinder" fromto="0.012 0 0 -0.012 0 0" size="0.014" material="fixture_mat" mass="0.02"/>
          <geom name="tongue" type="box" size="0.01 0.04 0.006" pos="0.04 -0.035 0" material="fixture_mat" mass="0.02"/>
          <site name="lever_mid" pos="0 0.065 0" size="0.004" rgba="0 1 0 1"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
