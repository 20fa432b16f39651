<!-- A Gazelle-like biped written for dcmpc (not derived from any downloaded model).
     Frames: x forward, y left, z up; SI units (m, kg, s, rad, N, N m).
     Pelvis (free joint) + torso on a pitch/roll waist (the LIPFM flywheel); two 6-DoF legs
     (hip yaw-roll-pitch intersecting, knee pitch, ankle pitch-roll intersecting); flat feet
     0.18 x 0.13 m. Thigh = shank = 0.38 m, ankle 0.08 m above the sole, hips 0.22 m apart.
     Total mass 44.0 kg. Position servos with torque limits (hip/knee 250 N m, ankle 150 N m,
     waist 150 N m). The whole-body layer (dcmpc.fullbody) relies on the joint names and the
     leg dimensions, which it reads from this file (it checks them). -->
<mujoco model="gazelle_like">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast" gravity="0 0 -9.81"/>
  <size memory="8M"/>
  <visual>
    <global offwidth="960" offheight="540"/>
    <quality shadowsize="2048"/>
  </visual>
  <default>
    <joint armature="0.05" damping="1.0"/>
    <geom contype="1" conaffinity="1" condim="3" friction="1.0 0.005 0.0001" solref="0.004 1"/>
    <position kp="8000" kv="300" forcerange="-250 250"/>
    <default class="ankle"><position kp="5000" kv="150" forcerange="-150 150"/></default>
    <default class="waist"><position kp="1500" kv="100" forcerange="-150 150"/></default>
    <default class="link"><geom contype="0" conaffinity="0"/></default>
  </default>
  <asset>
    <texture name="grid" type="2d" builtin="checker" width="512" height="512" rgb1="0.82 0.84 0.86" rgb2="0.7 0.72 0.75"/>
    <material name="grid" texture="grid" texrepeat="2 2" texuniform="true"/>
    <material name="body" rgba="0.25 0.42 0.7 1"/>
    <material name="limb" rgba="0.75 0.76 0.8 1"/>
    <material name="foot" rgba="0.2 0.2 0.22 1"/>
  </asset>
  <worldbody>
    <light pos="0 -2 4" dir="0 0.5 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="grid"/>
    <body name="pelvis" pos="0 0 0.80">
      <freejoint name="root"/>
      <inertial pos="0 0 0" mass="8.0" diaginertia="0.07 0.05 0.08"/>
      <geom name="pelvis" type="box" size="0.07 0.14 0.05" material="body"/>
      <body name="waist_link" pos="0 0 0.06">
        <joint name="waist_pitch" axis="0 1 0" range="-0.52 0.26"/>
        <inertial pos="0 0 0" mass="0.4" diaginertia="0.001 0.001 0.001"/>
        <body name="torso" pos="0 0 0">
          <!-- roll axis -x: positive roll moves the CMP to +y, as in the LIPFM (robot.hpp) -->
          <joint name="waist_roll" axis="-1 0 0" range="-0.7 0.7"/>
          <inertial pos="0 0 0.30" mass="13.6" diaginertia="0.52 0.46 0.21"/>
          <geom name="torso" type="box" pos="0 0 0.22" size="0.09 0.16 0.17" material="body"/>
          <geom name="waist" type="cylinder" fromto="0 -0.06 0.03 0 0.06 0.03" size="0.04" material="limb"/>
          <geom name="head" type="sphere" pos="0 0 0.49" size="0.08" material="limb"/>
          <geom name="l_arm" type="capsule" fromto="0 0.2 0.36 0 0.21 0.08" size="0.035" material="limb"/>
          <geom name="r_arm" type="capsule" fromto="0 -0.2 0.36 0 -0.21 0.08" size="0.035" material="limb"/>
        </body>
      </body>
      <!-- left leg -->
      <body name="l_hip_yaw_link" pos="0 0.11 -0.06">
        <joint name="l_hip_yaw" axis="0 0 1" range="-0.6 0.6"/>
        <inertial pos="0 0 0" mass="0.5" diaginertia="0.001 0.001 0.001"/>
        <body name="l_hip_roll_link">
          <joint name="l_hip_roll" axis="1 0 0" range="-0.6 0.6"/>
          <inertial pos="0 0 0" mass="0.5" diaginertia="0.001 0.001 0.001"/>
          <body name="l_thigh">
            <joint name="l_hip_pitch" axis="0 1 0" range="-1.8 1.0"/>
            <inertial pos="0 0 -0.15" mass="5.5" diaginertia="0.07 0.07 0.01"/>
            <geom name="l_thigh" class="link" type="capsule" fromto="0 0 0 0 0 -0.38" size="0.045" material="limb"/>
            <body name="l_shank" pos="0 0 -0.38">
              <joint name="l_knee" axis="0 1 0" range="-0.05 2.4"/>
              <inertial pos="0 0 -0.15" mass="3.0" diaginertia="0.04 0.04 0.005"/>
              <geom name="l_shank" type="capsule" fromto="0 0 -0.02 0 0 -0.33" size="0.04" material="limb"/>
              <body name="l_ankle_link" pos="0 0 -0.38">
                <joint name="l_ankle_pitch" axis="0 1 0" range="-1.0 1.0"/>
                <inertial pos="0 0 0" mass="0.3" diaginertia="0.0005 0.0005 0.0005"/>
                <body name="l_foot">
                  <joint name="l_ankle_roll" axis="1 0 0" range="-0.6 0.6"/>
                  <inertial pos="0 0 -0.05" mass="1.2" diaginertia="0.002 0.004 0.005"/>
                  <geom name="l_foot" type="box" pos="0 0 -0.065" size="0.09 0.065 0.015" material="foot"/>
                  <site name="l_sole" pos="0 0 -0.08"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
      <!-- right leg -->
      <body name="r_hip_yaw_link" pos="0 -0.11 -0.06">
        <joint name="r_hip_yaw" axis="0 0 1" range="-0.6 0.6"/>
        <inertial pos="0 0 0" mass="0.5" diaginertia="0.001 0.001 0.001"/>
        <body name="r_hip_roll_link">
          <joint name="r_hip_roll" axis="1 0 0" range="-0.6 0.6"/>
          <inertial pos="0 0 0" mass="0.5" diaginertia="0.001 0.001 0.001"/>
          <body name="r_thigh">
            <joint name="r_hip_pitch" axis="0 1 0" range="-1.8 1.0"/>
            <inertial pos="0 0 -0.15" mass="5.5" diaginertia="0.07 0.07 0.01"/>
            <geom name="r_thigh" class="link" type="capsule" fromto="0 0 0 0 0 -0.38" size="0.045" material="limb"/>
            <body name="r_shank" pos="0 0 -0.38">
              <joint name="r_knee" axis="0 1 0" range="-0.05 2.4"/>
              <inertial pos="0 0 -0.15" mass="3.0" diaginertia="0.04 0.04 0.005"/>
              <geom name="r_shank" type="capsule" fromto="0 0 -0.02 0 0 -0.33" size="0.04" material="limb"/>
              <body name="r_ankle_link" pos="0 0 -0.38">
                <joint name="r_ankle_pitch" axis="0 1 0" range="-1.0 1.0"/>
                <inertial pos="0 0 0" mass="0.3" diaginertia="0.0005 0.0005 0.0005"/>
                <body name="r_foot">
                  <joint name="r_ankle_roll" axis="1 0 0" range="-0.6 0.6"/>
                  <inertial pos="0 0 -0.05" mass="1.2" diaginertia="0.002 0.004 0.005"/>
                  <geom name="r_foot" type="box" pos="0 0 -0.065" size="0.09 0.065 0.015" material="foot"/>
                  <site name="r_sole" pos="0 0 -0.08"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <contact>
    <exclude body1="l_shank" body2="r_shank"/>
    <exclude body1="l_foot" body2="r_foot"/>
    <exclude body1="pelvis" body2="torso"/>
  </contact>
  <actuator>
    <position name="waist_pitch" joint="waist_pitch" class="waist"/>
    <position name="waist_roll" joint="waist_roll" class="waist"/>
    <position name="l_hip_yaw" joint="l_hip_yaw"/>
    <position name="l_hip_roll" joint="l_hip_roll"/>
    <position name="l_hip_pitch" joint="l_hip_pitch"/>
    <position name="l_knee" joint="l_knee"/>
    <position name="l_ankle_pitch" joint="l_ankle_pitch" class="ankle"/>
    <position name="l_ankle_roll" joint="l_ankle_roll" class="ankle"/>
    <position name="r_hip_yaw" joint="r_hip_yaw"/>
    <position name="r_hip_roll" joint="r_hip_roll"/>
    <position name="r_hip_pitch" joint="r_hip_pitch"/>
    <position name="r_knee" joint="r_knee"/>
    <position name="r_ankle_pitch" joint="r_ankle_pitch" class="ankle"/>
    <position name="r_ankle_roll" joint="r_ankle_roll" class="ankle"/>
  </actuator>
</mujoco>
