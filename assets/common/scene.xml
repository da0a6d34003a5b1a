<!-- dexshare: the shared part of every task scene (physics options, table, lights, cameras).
     World frame: +z up, table top at z = 0, the robot works from above; the "front" camera looks along +x. -->
<mujoco model="dexshare_scene">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast" cone="elliptic" impratio="10" gravity="0 0 -9.81"/>
  <size memory="20M"/>
  <visual>
    <global offwidth="1280" offheight="720"/>
    <quality shadowsize="2048"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.5 0.5 0.5" specular="0.1 0.1 0.1"/>
  </visual>
  <asset>
    <texture name="floor_tex" type="2d" builtin="checker" rgb1="0.25 0.27 0.3" rgb2="0.3 0.32 0.35" width="256" height="256"/>
    <material name="floor_mat" texture="floor_tex" texrepeat="8 8"/>
    <material name="table_mat" rgba="0.62 0.5 0.38 1"/>
    <material name="fixture_mat" rgba="0.75 0.75 0.78 1"/>
    <material name="object_mat" rgba="0.85 0.2 0.2 1"/>
    <material name="target_mat" rgba="0.2 0.8 0.3 0.35"/>
  </asset>
  <worldbody>
    <light name="key" pos="0.3 -0.5 1.5" dir="-0.2 0.4 -1" diffuse="0.6 0.6 0.6" castshadow="true"/>
    <geom name="floor" type="plane" size="2 2 0.05" pos="0 0 -0.75" material="floor_mat"/>
    <geom name="table" type="box" size="0.45 0.5 0.025" pos="0 0 -0.025" material="table_mat" friction="0.8 0.005 0.0001"/>
    <camera name="front" pos="-0.75 0 0.45" xyaxes="0 -1 0 0.45 0 0.89"/>
    <camera name="side" pos="0 -0.8 0.45" xyaxes="1 0 0 0 0.45 0.89"/>
    <camera name="top" pos="0 0 1.0" xyaxes="1 0 0 0 1 0"/>
  </worldbody>
</mujoco>
