<!-- gripper_drawer: a cabinet (fixed) with a drawer on a slide joint and a vertical bar handle.
     Cabinet frame: +x into the cabinet, the drawer opens along -x. The task randomises the cabinet's x, y, yaw. -->
<mujoco model="gripper_drawer">
  <include file="../common/scene.xml"/>
  <worldbody>
    <body name="cabinet" pos="0.15 0 0">
      <geom name="cab_bottom" type="box" size="0.1 0.13 0.005" pos="0 0 0.005" material="fixture_mat"/>
      <geom name="cab_top" type="box" size="0.1 0.13 0.005" pos="0 0 0.125" material="fixture_mat"/>
      <geom name="cab_left" type="box" size="0.1 0.005 0.065" pos="0 0.125 0.065" material="fixture_mat"/>
      <geom name="cab_right" type="box" size="0.1 0.005 0.065" pos="0 -0.125 0.065" material="fixture_mat"/>
      <geom name="cab_back" type="box" size="0.005 0.13 0.065" pos="0.095 0 0.065" material="fixture_mat"/>
      <body name="drawer" pos="0 0 0">
        <!-- opening [m] along -x; damping and dry friction make it a real drawer, the range is its stop -->
        <joint name="drawer" type="slide" axis="-1 0 0" range="0 0.18" damping="3" frictionloss="1" armature="0.05"/>
        <geom name="drawer_front" type="box" size="0.006 0.118 0.055" pos="-0.094 0 0.067" material="object_mat" mass="0.3"/>
        <geom name="drawer_floor" type="box" size="0.09 0.115 0.004" pos="0 0 0.016" material="fixture_mat" mass="0.2"/>
        <geom name="drawer_side_l" type="box" size="0.09 0.004 0.03" pos="0 0.11 0.045" material="fixture_mat" mass="0.05"/>
        <geom name="drawer_side_r" type="box" size="0.09 0.004 0.03" pos="0 -0.11 0.045" material="fixture_mat" mass="0.05"/>
        <geom name="drawer_back" type="box" size="0.004 0.115 0.03" pos="0.086 0 0.045" material="fixture_mat" mass="0.05"/>
        <geom name="handle_post_top" type="box" size="0.025 0.006 0.006" pos="-0.125 0 0.1" material="fixture_mat" mass="0.01"/>
        <geom name="handle_post_bottom" type="box" size="0.025 0.006 0.006" pos="-0.125 0 0.034" material="fixture_mat" mass="0.01"/>
        <geom name="handle" type="capsule" size="0.008 0.036" pos="-0.152 0 0.067" material="fixture_mat" mass="0.02" friction="1.2 0.01 0.0001"/>
        <site name="handle" pos="-0.152 0 0.067" size="0.005" rgba="0 1 0 1"/>
      </body>
    </body>
  </worldbody>
  <contact>
    <exclude body1="cabinet" body2="drawer"/>
  </contact>
</mujoco>
