<mujoco model="paper_humanoid">
  <!--
  The humanoid of Choi, Lee, Jin & Lee, "Trajectory-Free Reactive Stepping of Humanoid Robots
  Using Momentum Control": 56 kg, 1.50 m (top of the head above the sole, all joints at zero),
  16 anatomical joints with 33 hinge DoFs, plus the free joint "root" on the pelvis
  (nq = 40, nv = 39). Written for both MuJoCo and pinocchio.buildModelFromMJCF.

  Frames and axes. In the zero pose every body frame is aligned with the world: x forward, y left,
  z up, and every hinge axis is a world axis. Positive angles follow the right-hand rule about
  that axis, the same for both sides, so left/right limits of roll and yaw joints are mirrored.
  Consequences: hip pitch < 0 and shoulder pitch < 0 swing the limb forward; knee > 0 flexes the
  knee; elbow < 0 flexes the elbow; ankle pitch < 0 lifts the toes; left hip/shoulder roll > 0
  moves the left limb outward (right: < 0). Angles are radians (compiler angle="radian").

  The 16 anatomical joints. Several hinges of one anatomical joint share one MuJoCo body; they
  are applied in the order written (Pinocchio parses such a body as one JointModelComposite named
  "Composite_<first hinge>", which is why its frame list holds only the first hinge's name).
    joint            body              hinges (in order)                    torque limit (N·m)
    left/right hip   <side>_thigh      hip_yaw, hip_roll, hip_pitch         80, 150, 150
    left/right knee  <side>_shank      knee                                 200
    left/right ankle <side>_foot       ankle_pitch, ankle_roll              120, 80
    waist            trunk             waist_yaw, waist_roll, waist_pitch   150, 150, 150
    neck             head              neck_yaw, neck_pitch                 20, 20
    left/right clav. <side>_clavicle   clavicle_yaw, clavicle_roll          40, 40
    left/right sh.   <side>_upper_arm  shoulder_pitch, shoulder_roll, shoulder_yaw   60 each
    left/right elbow <side>_forearm    elbow                                40
    left/right wrist <side>_hand       wrist_yaw, wrist_pitch               10, 10
  Each hinge is driven by one ideal torque motor (gear 1, ctrlrange = ±limit). Joint ranges are
  limited (values on each joint). Armature (reflected rotor inertia, kg·m²): 0.05 on leg and
  waist hinges, 0.02 on clavicle, shoulder and elbow, 0.01 on neck and wrist; Pinocchio reads it
  into model.armature and adds it to M. No joint damping, stiffness or frictionloss.

  Masses (kg; each body's inertia is that of a solid box/cylinder/sphere of that mass and of the
  size of its geometry, principal axes along the body axes; compiler inertiafromgeom="false", so
  geoms carry no mass in either engine):
    pelvis 8.0, trunk 17.1, head (with neck) 4.0,
    per leg: thigh 5.0, shank 3.0, foot 1.2, sole plate 0.05,
    per arm: clavicle 0.5, upper arm 2.0, forearm 1.2, hand 0.5;      total 56.0.
  Segment lengths (m): pelvis-to-hip 0.065 down, hip spacing 0.18, thigh 0.36, shank 0.36, ankle
  axis 0.075 above the sole, waist 0.10 above the pelvis origin, neck 0.32 above the waist,
  shoulders 0.19 from the mid-plane at 0.27 above the waist, upper arm 0.27, forearm 0.24,
  hand 0.17.

  Feet. Flat rectangular soles 0.22 m x 0.11 m, centred 0.025 m ahead of the ankle axis, feet
  centres at y = ±0.09 m. Each <side>_foot body has a rigidly attached child body
  <side>_sole_plate (no joint) carrying the thin box geom "<side>_sole" that touches the ground
  and the site "<side>_sole" at the centre of the sole's bottom face (x forward, z up). The
  sensors <side>_sole_force / <side>_sole_torque on that site form a 6-axis force/torque sensor
  between foot and sole plate (MuJoCo convention: the force the sole plate receives from its parent, the
  foot, expressed in the site frame; the ground reaction is its opposite in static contact, up to the plate's
  0.05 kg weight).

  Collision filtering (MuJoCo collides two geoms when contype(a) & conaffinity(b) or
  contype(b) & conaffinity(a) is non-zero):
    bit 0 (1)  floor and thrown boxes        floor: contype 1, conaffinity 1
    bit 1 (2)  left leg (thigh, shank, foot, sole)   contype 2, conaffinity 1|4 = 5
    bit 2 (4)  right leg                             contype 4, conaffinity 1|2 = 3
    bit 3 (8)  rest of the body                      contype 8, conaffinity 1
  Result: every robot geom touches the floor; left-leg geoms collide with right-leg geoms (feet
  stepping on or kicking the other leg are real, detectable contacts); no other self-collision.
  A thrown box should use contype 1, conaffinity 15: it then hits the floor and every robot geom.
  Exception: the foot boxes (left_foot, right_foot) do not touch the floor (conaffinity without
  bit 0): the 2 cm sole plate under each is the foot's contact surface, as on a real robot; a
  foot box touching the floor would only mean the sole had sunk 2 cm into the soft contact at a
  hard touchdown, not a fall. They still collide with the other leg and with thrown boxes.
  Friction coefficient 1.0 on the floor and on every robot geom.

  Camera "track" (mode trackcom, attached to the pelvis) looks at the robot from its front-left.
  -->

  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option timestep="0.001" gravity="0 0 -9.81" integrator="implicitfast"/>

  <visual>
    <global offwidth="1280" offheight="720" azimuth="-140" elevation="-15"/>
    <quality shadowsize="4096"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.5 0.5 0.5" specular="0.1 0.1 0.1"/>
  </visual>

  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.55 0.7 0.9" rgb2="0.1 0.15 0.25" width="512" height="512"/>
    <texture name="checker" type="2d" builtin="checker" rgb1="0.82 0.82 0.78" rgb2="0.62 0.64 0.62" width="512" height="512" mark="edge" markrgb="0.4 0.4 0.4"/>
    <material name="floor" texture="checker" texrepeat="10 10" texuniform="true" reflectance="0.05"/>
    <material name="shell" rgba="0.3 0.45 0.7 1"/>
    <material name="left_leg" rgba="0.75 0.35 0.3 1"/>
    <material name="right_leg" rgba="0.3 0.6 0.35 1"/>
    <material name="sole" rgba="0.15 0.15 0.15 1"/>
  </asset>

  <default>
    <!-- Collision bits: see the header. Geoms without a class get the "body" class below. -->
    <default class="body">
      <geom contype="8" conaffinity="1" friction="1.0 0.005 0.0001" material="shell" condim="3"/>
      <site group="3" rgba="1 0.2 0.2 1"/>
    </default>
    <default class="left_leg">
      <geom contype="2" conaffinity="5" friction="1.0 0.005 0.0001" material="left_leg" condim="3"/>
    </default>
    <default class="right_leg">
      <geom contype="4" conaffinity="3" friction="1.0 0.005 0.0001" material="right_leg" condim="3"/>
    </default>
  </default>

  <worldbody>
    <light name="key" pos="1.5 2.0 4.0" dir="-0.3 -0.4 -1" directional="true" castshadow="true" diffuse="0.6 0.6 0.6"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="floor" contype="1" conaffinity="1" friction="1.0 0.005 0.0001" solref="0.01 1"/>
    <body name="pelvis" pos="0 0 0.86" childclass="body">
      <freejoint name="root"/>
      <camera name="track" mode="trackcom" pos="2.0 1.5 0.15" xyaxes="-0.6 0.8 0 -0.05 -0.0375 1" fovy="45"/>
      <inertial pos="0 0 0" mass="8" diaginertia="0.0581333 0.0346667 0.0666667"/>
      <geom name="pelvis" type="box" size="0.09 0.13 0.07"/>
      <body name="left_thigh" pos="0 0.09 -0.065">
        <joint name="left_hip_yaw" axis="0 0 1" range="-0.5 0.8" armature="0.05"/>
        <joint name="left_hip_roll" axis="1 0 0" range="-0.4 0.8" armature="0.05"/>
        <joint name="left_hip_pitch" axis="0 1 0" range="-2 0.6" armature="0.05"/>
        <inertial pos="0 0 -0.16" mass="5" diaginertia="0.0585 0.0585 0.009"/>
        <geom name="left_thigh" class="left_leg" type="capsule" size="0.06" fromto="0 0 -0.03 0 0 -0.33"/>
        <body name="left_shank" pos="0 0 -0.36">
          <joint name="left_knee" axis="0 1 0" range="0 2.4" armature="0.05"/>
          <inertial pos="0 0 -0.16" mass="3" diaginertia="0.0339187 0.0339187 0.0030375"/>
          <geom name="left_shank" class="left_leg" type="capsule" size="0.045" fromto="0 0 -0.02 0 0 -0.31"/>
          <body name="left_foot" pos="0 0 -0.36">
            <joint name="left_ankle_pitch" axis="0 1 0" range="-0.9 0.9" armature="0.05"/>
            <joint name="left_ankle_roll" axis="1 0 0" range="-0.4 0.4" armature="0.05"/>
            <inertial pos="0.025 0 -0.045" mass="1.2" diaginertia="0.00137 0.005 0.00605"/>
            <geom name="left_foot" class="left_leg" contype="2" conaffinity="4" type="box" size="0.095 0.045 0.02" pos="0.025 0 -0.045"/>
            <body name="left_sole_plate" pos="0.025 0 -0.075">
              <inertial pos="0 0 0.005" mass="0.05" diaginertia="5.08333e-05 0.000202083 0.000252083"/>
              <geom name="left_sole" class="left_leg" type="box" size="0.11 0.055 0.01" pos="0 0 0.01" material="sole"/>
              <site name="left_sole" pos="0 0 0" size="0.01"/>
            </body>
          </body>
        </body>
      </body>
      <body name="right_thigh" pos="0 -0.09 -0.065">
        <joint name="right_hip_yaw" axis="0 0 1" range="-0.8 0.5" armature="0.05"/>
        <joint name="right_hip_roll" axis="1 0 0" range="-0.8 0.4" armature="0.05"/>
        <joint name="right_hip_pitch" axis="0 1 0" range="-2 0.6" armature="0.05"/>
        <inertial pos="0 0 -0.16" mass="5" diaginertia="0.0585 0.0585 0.009"/>
        <geom name="right_thigh" class="right_leg" type="capsule" size="0.06" fromto="0 0 -0.03 0 0 -0.33"/>
        <body name="right_shank" pos="0 0 -0.36">
          <joint name="right_knee" axis="0 1 0" range="0 2.4" armature="0.05"/>
          <inertial pos="0 0 -0.16" mass="3" diaginertia="0.0339187 0.0339187 0.0030375"/>
          <geom name="right_shank" class="right_leg" type="capsule" size="0.045" fromto="0 0 -0.02 0 0 -0.31"/>
          <body name="right_foot" pos="0 0 -0.36">
            <joint name="right_ankle_pitch" axis="0 1 0" range="-0.9 0.9" armature="0.05"/>
            <joint name="right_ankle_roll" axis="1 0 0" range="-0.4 0.4" armature="0.05"/>
            <inertial pos="0.025 0 -0.045" mass="1.2" diaginertia="0.00137 0.005 0.00605"/>
            <geom name="right_foot" class="right_leg" contype="4" conaffinity="2" type="box" size="0.095 0.045 0.02" pos="0.025 0 -0.045"/>
            <body name="right_sole_plate" pos="0.025 0 -0.075">
              <inertial pos="0 0 0.005" mass="0.05" diaginertia="5.08333e-05 0.000202083 0.000252083"/>
              <geom name="right_sole" class="right_leg" type="box" size="0.11 0.055 0.01" pos="0 0 0.01" material="sole"/>
              <site name="right_sole" pos="0 0 0" size="0.01"/>
            </body>
          </body>
        </body>
      </body>
      <body name="trunk" pos="0 0 0.1">
        <joint name="waist_yaw" axis="0 0 1" range="-0.8 0.8" armature="0.05"/>
        <joint name="waist_roll" axis="1 0 0" range="-0.4 0.4" armature="0.05"/>
        <joint name="waist_pitch" axis="0 1 0" range="-0.3 0.9" armature="0.05"/>
        <inertial pos="0 0 0.16" mass="17.1" diaginertia="0.23997 0.18525 0.16872"/>
        <geom name="trunk" type="box" size="0.1 0.14 0.15" pos="0 0 0.16"/>
        <body name="head" pos="0 0 0.32">
          <joint name="neck_yaw" axis="0 0 1" range="-1.2 1.2" armature="0.01"/>
          <joint name="neck_pitch" axis="0 1 0" range="-0.6 0.8" armature="0.01"/>
          <inertial pos="0.01 0 0.11" mass="4" diaginertia="0.016 0.016 0.016"/>
          <geom name="neck" type="capsule" size="0.04" fromto="0 0 -0.03 0 0 0.04"/>
          <geom name="head" type="sphere" size="0.1" pos="0.01 0 0.12"/>
        </body>
        <body name="left_clavicle" pos="0 0.03 0.27">
          <joint name="left_clavicle_yaw" axis="0 0 1" range="-0.3 0.3" armature="0.02"/>
          <joint name="left_clavicle_roll" axis="1 0 0" range="-0.15 0.5" armature="0.02"/>
          <inertial pos="0 0.08 0" mass="0.5" diaginertia="0.00117917 0.000225 0.00117917"/>
          <geom name="left_clavicle" type="capsule" size="0.03" fromto="0 0 0 0 0.12 0"/>
          <body name="left_upper_arm" pos="0 0.16 0">
            <joint name="left_shoulder_pitch" axis="0 1 0" range="-3 1" armature="0.02"/>
            <joint name="left_shoulder_roll" axis="1 0 0" range="-0.3 2.8" armature="0.02"/>
            <joint name="left_shoulder_yaw" axis="0 0 1" range="-1.4 1.4" armature="0.02"/>
            <inertial pos="0 0 -0.12" mass="2" diaginertia="0.01295 0.01295 0.0016"/>
            <geom name="left_upper_arm" type="capsule" size="0.04" fromto="0 0 -0.02 0 0 -0.24"/>
            <body name="left_forearm" pos="0 0 -0.27">
              <joint name="left_elbow" axis="0 1 0" range="-2.5 0" armature="0.02"/>
              <inertial pos="0 0 -0.1" mass="1.2" diaginertia="0.0061275 0.0061275 0.000735"/>
              <geom name="left_forearm" type="capsule" size="0.035" fromto="0 0 -0.01 0 0 -0.22"/>
              <body name="left_hand" pos="0 0 -0.24">
                <joint name="left_wrist_yaw" axis="0 0 1" range="-1.2 1.2" armature="0.01"/>
                <joint name="left_wrist_pitch" axis="0 1 0" range="-1 1" armature="0.01"/>
                <inertial pos="0 0 -0.08" mass="0.5" diaginertia="0.00124167 0.00147083 0.000304167"/>
                <geom name="left_hand" type="box" size="0.04 0.015 0.085" pos="0 0 -0.09"/>
              </body>
            </body>
          </body>
        </body>
        <body name="right_clavicle" pos="0 -0.03 0.27">
          <joint name="right_clavicle_yaw" axis="0 0 1" range="-0.3 0.3" armature="0.02"/>
          <joint name="right_clavicle_roll" axis="1 0 0" range="-0.5 0.15" armature="0.02"/>
          <inertial pos="0 -0.08 0" mass="0.5" diaginertia="0.00117917 0.000225 0.00117917"/>
          <geom name="right_clavicle" type="capsule" size="0.03" fromto="0 0 0 0 -0.12 0"/>
          <body name="right_upper_arm" pos="0 -0.16 0">
            <joint name="right_shoulder_pitch" axis="0 1 0" range="-3 1" armature="0.02"/>
            <joint name="right_shoulder_roll" axis="1 0 0" range="-2.8 0.3" armature="0.02"/>
            <joint name="right_shoulder_yaw" axis="0 0 1" range="-1.4 1.4" armature="0.02"/>
            <inertial pos="0 0 -0.12" mass="2" diaginertia="0.01295 0.01295 0.0016"/>
            <geom name="right_upper_arm" type="capsule" size="0.04" fromto="0 0 -0.02 0 0 -0.24"/>
            <body name="right_forearm" pos="0 0 -0.27">
              <joint name="right_elbow" axis="0 1 0" range="-2.5 0" armature="0.02"/>
              <inertial pos="0 0 -0.1" mass="1.2" diaginertia="0.0061275 0.0061275 0.000735"/>
              <geom name="right_forearm" type="capsule" size="0.035" fromto="0 0 -0.01 0 0 -0.22"/>
              <body name="right_hand" pos="0 0 -0.24">
                <joint name="right_wrist_yaw" axis="0 0 1" range="-1.2 1.2" armature="0.01"/>
                <joint name="right_wrist_pitch" axis="0 1 0" range="-1 1" armature="0.01"/>
                <inertial pos="0 0 -0.08" mass="0.5" diaginertia="0.00124167 0.00147083 0.000304167"/>
                <geom name="right_hand" type="box" size="0.04 0.015 0.085" pos="0 0 -0.09"/>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <!-- One torque motor per hinge, limits in N·m (see the header). -->
    <motor name="left_hip_yaw" joint="left_hip_yaw" ctrlrange="-80 80" ctrllimited="true" gear="1"/>
    <motor name="left_hip_roll" joint="left_hip_roll" ctrlrange="-150 150" ctrllimited="true" gear="1"/>
    <motor name="left_hip_pitch" joint="left_hip_pitch" ctrlrange="-150 150" ctrllimited="true" gear="1"/>
    <motor name="left_knee" joint="left_knee" ctrlrange="-200 200" ctrllimited="true" gear="1"/>
    <motor name="left_ankle_pitch" joint="left_ankle_pitch" ctrlrange="-120 120" ctrllimited="true" gear="1"/>
    <motor name="left_ankle_roll" joint="left_ankle_roll" ctrlrange="-80 80" ctrllimited="true" gear="1"/>
    <motor name="right_hip_yaw" joint="right_hip_yaw" ctrlrange="-80 80" ctrllimited="true" gear="1"/>
    <motor name="right_hip_roll" joint="right_hip_roll" ctrlrange="-150 150" ctrllimited="true" gear="1"/>
    <motor name="right_hip_pitch" joint="right_hip_pitch" ctrlrange="-150 150" ctrllimited="true" gear="1"/>
    <motor name="right_knee" joint="right_knee" ctrlrange="-200 200" ctrllimited="true" gear="1"/>
    <motor name="right_ankle_pitch" joint="right_ankle_pitch" ctrlrange="-120 120" ctrllimited="true" gear="1"/>
    <motor name="right_ankle_roll" joint="right_ankle_roll" ctrlrange="-80 80" ctrllimited="true" gear="1"/>
    <motor name="waist_yaw" joint="waist_yaw" ctrlrange="-150 150" ctrllimited="true" gear="1"/>
    <motor name="waist_roll" joint="waist_roll" ctrlrange="-150 150" ctrllimited="true" gear="1"/>
    <motor name="waist_pitch" joint="waist_pitch" ctrlrange="-150 150" ctrllimited="true" gear="1"/>
    <motor name="neck_yaw" joint="neck_yaw" ctrlrange="-20 20" ctrllimited="true" gear="1"/>
    <motor name="neck_pitch" joint="neck_pitch" ctrlrange="-20 20" ctrllimited="true" gear="1"/>
    <motor name="left_clavicle_yaw" joint="left_clavicle_yaw" ctrlrange="-40 40" ctrllimited="true" gear="1"/>
    <motor name="left_clavicle_roll" joint="left_clavicle_roll" ctrlrange="-40 40" ctrllimited="true" gear="1"/>
    <motor name="left_shoulder_pitch" joint="left_shoulder_pitch" ctrlrange="-60 60" ctrllimited="true" gear="1"/>
    <motor name="left_shoulder_roll" joint="left_shoulder_roll" ctrlrange="-60 60" ctrllimited="true" gear="1"/>
    <motor name="left_shoulder_yaw" joint="left_shoulder_yaw" ctrlrange="-60 60" ctrllimited="true" gear="1"/>
    <motor name="left_elbow" joint="left_elbow" ctrlrange="-40 40" ctrllimited="true" gear="1"/>
    <motor name="left_wrist_yaw" joint="left_wrist_yaw" ctrlrange="-10 10" ctrllimited="true" gear="1"/>
    <motor name="left_wrist_pitch" joint="left_wrist_pitch" ctrlrange="-10 10" ctrllimited="true" gear="1"/>
    <motor name="right_clavicle_yaw" joint="right_clavicle_yaw" ctrlrange="-40 40" ctrllimited="true" gear="1"/>
    <motor name="right_clavicle_roll" joint="right_clavicle_roll" ctrlrange="-40 40" ctrllimited="true" gear="1"/>
    <motor name="right_shoulder_pitch" joint="right_shoulder_pitch" ctrlrange="-60 60" ctrllimited="true" gear="1"/>
    <motor name="right_shoulder_roll" joint="right_shoulder_roll" ctrlrange="-60 60" ctrllimited="true" gear="1"/>
    <motor name="right_shoulder_yaw" joint="right_shoulder_yaw" ctrlrange="-60 60" ctrllimited="true" gear="1"/>
    <motor name="right_elbow" joint="right_elbow" ctrlrange="-40 40" ctrllimited="true" gear="1"/>
    <motor name="right_wrist_yaw" joint="right_wrist_yaw" ctrlrange="-10 10" ctrllimited="true" gear="1"/>
    <motor name="right_wrist_pitch" joint="right_wrist_pitch" ctrlrange="-10 10" ctrllimited="true" gear="1"/>
  </actuator>

  <sensor>
    <!-- 6-axis F/T sensors between each foot and its sole plate (site frame: x forward, z up). -->
    <force name="left_sole_force" site="left_sole"/>
    <torque name="left_sole_torque" site="left_sole"/>
    <force name="right_sole_force" site="right_sole"/>
    <torque name="right_sole_torque" site="right_sole"/>
  </sensor>
</mujoco>
