<!--
  Tigrillo, the compliant quadruped of Vandesompele et al. (2019), as our own MJCF in SI units:
  the robot alone (no floor, sky or world light). scene.xml beside it includes it and adds them;
  tigrillo_lib.body.make_model() composes the two the same way and edits the result for a body
  variant. README.md beside it is the model card: where every number comes from.

  Geometry, masses, poses and joint axes follow SPEC section 1, read from the authors'
  Gazebo model (reference/tigrillo_model_14052018.sdf); this file is written from those
  numbers, not converted. Frames: forward is +x, left is +y, up is +z (dm_control's
  convention; the SDF had forward +y, so SDF (x, y, z) = ours (-y, x, z)).

  Every body is a uniform solid: each geom carries its SPEC mass and MuJoCo derives the
  inertia from its shape, which reproduces the SDF inertia tensors. The fixed links of the
  SDF (front, middle, hind boxes and the four servo boxes) are one rigid body, `torso`.

  Joints (leg order FL, FR, HL, HR everywhere):
  - hips/shoulders `*_hip`: hinge about -y (the SDF's +x), so a positive angle swings the
    foot forward, as in the authors' model. Range [-1.57516, 1.56643] rad (the femur, which
    rests 0.25 deg forward, stays within +-90 deg of vertical). Driven by `position`
    actuators (kp, force limit and damping ratio are set by make_model()).
  - knees/elbows `*_knee`: passive hinge about -y with a torsional spring. Angle 0 is the
    SDF's rest pose (tibia 33.807 deg from vertical, the offset the authors' sensor adds),
    which is also the spring reference (springref 0). The SDF's lower limits (0.270 to
    0.395 rad) lie above that rest angle, so the unloaded knee sits on its lower stop with
    a spring preload k * lower. The tibia bodies are therefore built at their lower stop
    and `ref` says which angle that is: qpos0 (and keyframe `home`) puts each knee on its
    stop, and the joint angle keeps the SDF convention.

  Contacts: only robot-floor contacts (contype 1 / conaffinity 0 on the robot, the floor
  has both); the SDF had self_collide false. Feet are spheres r 6 mm at 55 mm along the
  tibia with a high sliding friction (Gazebo used mu 15000; make_model sets it, default 1.5).

  The robot carries its cameras `side` (tracks the centre of mass) and `back` (tracks the
  torso) and its shadow-casting light `sun` (tracks the centre of mass, so the shadow map
  stays sharp wherever it walks).
-->
<mujoco model="tigrillo">
  <compiler angle="radian" autolimits="true"/>

  <option timestep="0.001" gravity="0 0 -9.81" integrator="implicitfast"/>

  <size memory="2M"/>

  <asset>
    <material name="self" rgba="0.93 0.47 0.12 1"/>
    <material name="plate" rgba="0.12 0.12 0.12 1"/>
    <material name="servo" rgba="0.2 0.2 0.22 1"/>
    <material name="leg" rgba="0.15 0.75 0.75 1"/>
    <material name="foot" rgba="0.1 0.1 0.1 1"/>
    <material name="site" rgba="1 0.2 0.2 0.3"/>
  </asset>

  <default>
    <default class="tigrillo">
      <!-- Stiffer than MuJoCo's default softness (which is mass-normalised and let the light
           real-robot tibias sink 7 deg through their stops): timeconst 5 ms, impedance 0.95. -->
      <geom contype="1" conaffinity="0" condim="3" friction="0.8 0.005 0.0001" material="self"
            solref="0.005 1" solimp="0.95 0.99 0.001"/>
      <joint solreflimit="0.005 1" solimplimit="0.95 0.99 0.001"/>
      <site group="4" material="site"/>
      <default class="hip">
        <joint type="hinge" axis="0 -1 0" range="-1.57515964992 1.56643300366" damping="0"/>
        <position kp="50" forcerange="-5 5" ctrlrange="-1.57515964992 1.56643300366"/>
      </default>
      <default class="knee">
        <joint type="hinge" axis="0 -1 0" springref="0"/>
      </default>
      <default class="femur">
        <geom type="cylinder" size="0.004" fromto="0 0 0 0 0 -0.07" mass="0.351858377202"
              material="leg"/>
      </default>
      <default class="tibia">
        <geom type="cylinder" size="0.004" fromto="0 0 0.035 0 0 -0.055" mass="0.452389342117"
              material="leg"/>
      </default>
      <default class="foot">
        <!-- priority 1: the feet's friction wins every contact (make_model sets both) -->
        <geom type="sphere" size="0.006" pos="0 0 -0.055" mass="0" friction="1.5 0.005 0.0001"
              priority="1" material="foot"/>
      </default>
      <default class="servo">
        <geom type="box" size="0.018 0.018 0.0253" mass="0.067" material="servo"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="torso" pos="0 0 0.14614" childclass="tigrillo">
      <freejoint name="root"/>
      <!-- The shadow-casting light follows the robot so its shadow map stays sharp. -->
      <light name="sun" mode="trackcom" pos="0.3 -0.3 1.5" dir="-0.2 0.2 -1" cutoff="35"
             exponent="1" castshadow="true" diffuse="0.7 0.7 0.7" specular="0.2 0.2 0.2"/>
      <camera name="side" mode="trackcom" pos="0 -0.45 0.07" xyaxes="1 0 0 0 0.15 1"/>
      <camera name="back" mode="track" pos="-0.55 0 0.22" xyaxes="0 -1 0 0.4 0 1"/>
      <site name="imu" pos="0 0 0" size="0.005"/>
      <!-- SPEC: middle plate 0.05 x 0.08 x 0.0025 (w x l x h), 0.03 kg: the torso's origin -->
      <geom name="middle_plate" type="box" size="0.04 0.025 0.00125" mass="0.03" material="plate"/>
      <!-- front box 0.14 x 0.08 x 0.03, 0.30 kg, 0.08 m ahead; hind box 0.09 x 0.06 x 0.025,
           0.10 kg, 0.07 m behind (centres 13.75 mm and 11.25 mm above the plate) -->
      <geom name="front_box" type="box" pos="0.08 0 0.01375" size="0.04 0.07 0.015" mass="0.3"/>
      <geom name="hind_box" type="box" pos="-0.07 0 0.01125" size="0.03 0.045 0.0125" mass="0.1"/>
      <!-- servo boxes 0.036 x 0.036 x 0.0506, 0.067 kg each, below the front/hind boxes -->
      <geom name="FL_servo" class="servo" pos="0.08 0.052 -0.02655"/>
      <geom name="FR_servo" class="servo" pos="0.08 -0.052 -0.02655"/>
      <geom name="HL_servo" class="servo" pos="-0.07 0.027 -0.02655"/>
      <geom name="HR_servo" class="servo" pos="-0.07 -0.027 -0.02655"/>

      <!-- Legs. Femur rests 0.00436 rad forward; tibia body rotation = (0.590049 - 0.004363)
           + lower knee limit, so the body is built on its stop (joint ref = lower limit). -->
      <body name="FL_femur" pos="0.08 0.0745 -0.03425" axisangle="0 -1 0 0.00436332313">
        <joint name="FL_hip" class="hip"/>
        <geom name="FL_femur" class="femur"/>
        <body name="FL_tibia" pos="0 0 -0.07" axisangle="0 -1 0 0.855636677">
          <joint name="FL_knee" class="knee" ref="0.269951133413" range="0.269951133413 1.57079632679"
                 stiffness="0.350902387071" damping="0.01"/>
          <geom name="FL_tibia" class="tibia"/>
          <geom name="FL_foot" class="foot"/>
          <site name="FL_foot" pos="0 0 -0.055" size="0.0085"/>
        </body>
      </body>
      <body name="FR_femur" pos="0.08 -0.0745 -0.03425" axisangle="0 -1 0 0.00436332313">
        <joint name="FR_hip" class="hip"/>
        <geom name="FR_femur" class="femur"/>
        <body name="FR_tibia" pos="0 0 -0.07" axisangle="0 -1 0 0.980636677">
          <joint name="FR_knee" class="knee" ref="0.394951133413" range="0.394951133413 1.57079632679"
                 stiffness="0.701804774142" damping="0.01"/>
          <geom name="FR_tibia" class="tibia"/>
          <geom name="FR_foot" class="foot"/>
          <site name="FR_foot" pos="0 0 -0.055" size="0.0085"/>
        </body>
      </body>
      <body name="HL_femur" pos="-0.07 0.0495 -0.03425" axisangle="0 -1 0 0.00436332313">
        <joint name="HL_hip" class="hip"/>
        <geom name="HL_femur" class="femur"/>
        <body name="HL_tibia" pos="0 0 -0.07" axisangle="0 -1 0 0.858636677">
          <joint name="HL_knee" class="knee" ref="0.272951133413" range="0.272951133413 1.57079632679"
                 stiffness="0.590685684903" damping="0.08"/>
          <geom name="HL_tibia" class="tibia"/>
          <geom name="HL_foot" class="foot"/>
          <site name="HL_foot" pos="0 0 -0.055" size="0.0085"/>
        </body>
      </body>
      <body name="HR_femur" pos="-0.07 -0.0495 -0.03425" axisangle="0 -1 0 0.00436332313">
        <joint name="HR_hip" class="hip"/>
        <geom name="HR_femur" class="femur"/>
        <body name="HR_tibia" pos="0 0 -0.07" axisangle="0 -1 0 0.935636677">
          <joint name="HR_knee" class="knee" ref="0.349951133413" range="0.349951133413 1.57079632679"
                 stiffness="0.649169416081" damping="0.12"/>
          <geom name="HR_tibia" class="tibia"/>
          <geom name="HR_foot" class="foot"/>
          <site name="HR_foot" pos="0 0 -0.055" size="0.0085"/>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <position name="FL_hip" joint="FL_hip" class="hip" dampratio="1"/>
    <position name="FR_hip" joint="FR_hip" class="hip" dampratio="1"/>
    <position name="HL_hip" joint="HL_hip" class="hip" dampratio="1"/>
    <position name="HR_hip" joint="HR_hip" class="hip" dampratio="1"/>
  </actuator>

  <sensor>
    <jointpos name="FL_knee" joint="FL_knee"/>
    <jointpos name="FR_knee" joint="FR_knee"/>
    <jointpos name="HL_knee" joint="HL_knee"/>
    <jointpos name="HR_knee" joint="HR_knee"/>
    <jointpos name="FL_hip" joint="FL_hip"/>
    <jointpos name="FR_hip" joint="FR_hip"/>
    <jointpos name="HL_hip" joint="HL_hip"/>
    <jointpos name="HR_hip" joint="HR_hip"/>
    <framepos name="torso_pos" objtype="site" objname="imu"/>
    <framequat name="torso_quat" objtype="site" objname="imu"/>
    <framelinvel name="torso_vel" objtype="site" objname="imu"/>
    <touch name="FL_touch" site="FL_foot"/>
    <touch name="FR_touch" site="FR_foot"/>
    <touch name="HL_touch" site="HL_foot"/>
    <touch name="HR_touch" site="HR_foot"/>
  </sensor>

  <keyframe>
    <!-- Standing rest pose: hips 0, knees on their lower stops, feet on the floor. -->
    <key name="home"
         qpos="0 0 0.14614 1 0 0 0
               0 0.269951133413  0 0.394951133413  0 0.272951133413  0 0.349951133413"
         ctrl="0 0 0 0"/>
  </keyframe>
</mujoco>
