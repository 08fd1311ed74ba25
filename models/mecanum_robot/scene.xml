<!-- Small mecanum robot on a floor, for viewing alone (python -m mujoco.viewer models/mecanum_robot/scene.xml).
     The floor follows the terrain convention of models/wheelchair/README.md: group 0,
     contype=1 conaffinity=1 (MuJoCo's defaults). -->
<mujoco model="mecanum_robot scene">
  <include file="mecanum_robot.xml"/>

  <statistic center="0 0 0.06" extent="0.6"/>

  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <rgba haze="0.15 0.25 0.35 1"/>
    <global azimuth="150" elevation="-20" offwidth="640" offheight="480"/>
    <quality shadowsize="0" offsamples="0"/>
  </visual>

  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.3 0.5 0.7" rgb2="0 0 0" width="512" height="3072"/>
    <texture type="2d" name="groundplane" builtin="checker" mark="edge" rgb1="0.2 0.3 0.4" rgb2="0.1 0.2 0.3"
             markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="groundplane" texture="groundplane" texuniform="true" texrepeat="5 5" reflectance="0"/>
  </asset>

  <worldbody>
    <light pos="0 0 3" dir="0 0 -1" directional="true" castshadow="false"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="groundplane" group="0"
          contype="1" conaffinity="1" friction="1.0 0.005 0.0001"/>
  </worldbody>
</mujoco>
