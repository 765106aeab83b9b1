<!-- The gist-sim Shadow hand alone on a floor, for `python -m mujoco.viewer --mjcf` and quick checks. -->
<mujoco model="gist_sim shadow hand scene">
  <include file="right_hand.xml"/>

  <statistic center="0.3 0 0.05" extent="0.35"/>

  <visual>
    <headlight diffuse="0.5 0.5 0.5" ambient="0.25 0.25 0.25" specular="0 0 0"/>
    <global azimuth="150" elevation="-25" offwidth="1280" offheight="960"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.85 0.86 0.88" rgb2="0.75 0.77 0.8"
             width="300" height="300" mark="edge" markrgb="0.6 0.6 0.65"/>
    <material name="floor" texture="grid" texrepeat="8 8" reflectance="0.05"/>
    <texture name="skybox" type="skybox" builtin="gradient" rgb1="0.95 0.96 0.98" rgb2="0.7 0.74 0.8"
             width="256" height="256"/>
  </asset>

  <worldbody>
    <light name="key" pos="0.3 -0.4 0.8" dir="0 0.4 -0.8" diffuse="0.7 0.7 0.7"/>
    <light name="fill" pos="0.3 0.5 0.6" dir="0 -0.5 -0.6" diffuse="0.3 0.3 0.3" castshadow="false"/>
    <geom name="floor" type="plane" size="0 0 0.05" pos="0 0 -0.1" material="floor"/>
    <camera name="hand_view" pos="0.62 -0.28 0.3" xyaxes="0.45 0.89 0 -0.55 0.28 0.79" fovy="45"/>
  </worldbody>
</mujoco>
