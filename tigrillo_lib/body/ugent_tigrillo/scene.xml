<!--
  The Tigrillo scene: a floor, a sky, a fill light and a fixed camera, with the robot
  (tigrillo.xml) included. Load it with mujoco.MjModel.from_xml_path("scene.xml"), or use
  tigrillo_lib.body.make_model(), which composes the two files the same way (the include's
  place taken by the robot file's elements) and applies a body variant.

  The robot is included after the scene's own assets and world elements, so the compiled
  model's element ids (textures, materials, lights, geoms, cameras) are those of the single
  file the model was before the split (CHANGELOG.md): the floor is geom 0, `overview` is
  camera 0, `fill` is light 0.
-->
<mujoco model="tigrillo">
  <!-- Scale hints for rendering (default free camera, shadow-map extent): a 30 cm robot. -->
  <statistic center="0 0 0.1" extent="0.4"/>

  <visual>
    <global offwidth="1280" offheight="960"/>
    <quality shadowsize="4096"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.5 0.5 0.5" specular="0.1 0.1 0.1"/>
    <map znear="0.01" zfar="50" shadowclip="1"/>
  </visual>

  <asset>
    <texture name="skybox" type="skybox" builtin="gradient" rgb1="0.45 0.6 0.75" rgb2="0.05 0.08 0.12"
             width="256" height="256"/>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.22 0.27 0.33" rgb2="0.32 0.38 0.45"
             width="512" height="512" mark="edge" markrgb="0.6 0.65 0.7"/>
    <material name="grid" texture="grid" texrepeat="20 20" texuniform="true" reflectance="0.05"/>
  </asset>

  <worldbody>
    <light name="fill" pos="-1 -1 1.5" dir="1 1 -1" diffuse="0.25 0.25 0.25" castshadow="false"/>
    <!-- The floor: foot friction wins every contact (the feet have priority 1). -->
    <geom name="floor" type="plane" size="30 30 0.1" material="grid" contype="1" conaffinity="1"
          condim="3" friction="1.5 0.005 0.0001"/>
    <camera name="overview" mode="targetbody" target="torso" pos="0.7 -0.7 0.45"/>
  </worldbody>

  <include file="tigrillo.xml"/>
</mujoco>
