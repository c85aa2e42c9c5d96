<!--
  RealMan RM65-B six-axis arm with a parallel two-finger gripper modelled on the INSPIRE EG2-4C2.

  Written for lerobot-ats from the published facts (see shared/robots/rm65b/SPEC.md); no meshes.
  - Joint frames, axes, limits, efforts and link inertials are those of RealMan's RM65-B URDF
    (Apache-2.0): each body's pos/quat is the URDF joint origin (xyz, rpy as a quaternion), each
    hinge turns about its local z axis.
  - Link shapes are primitives sized to the published envelopes (base r 55 mm x 140 mm, links 1-2
    r 40 mm, link 3 r 34 mm, links 4-5 r 29 mm, flange disc r 35 mm).
  - The gripper is two slide fingers coupled by an equality constraint and driven through one
    tendon ("gripper_opening" = the jaw opening in metres, 0-66 mm). Adapter plate 15 mm, body
    90 x 26 x 97 mm, jaw pads 18 x 21 x 34 mm (travel x width x length).
  - Joint position actuators, gravity compensation on every moving body (gravcomp="1").
  - The flange (tool mount) is the link_6 origin, tools along +z; the site "tcp" is the centre of
    the jaw pads, 129 mm along the tool axis.
-->
<mujoco model="rm65b">
  <compiler angle="radian" autolimits="true"/>

  <option integrator="implicitfast"/>

  <default>
    <default class="rm65b">
      <joint axis="0 0 1" damping="1" armature="0.1" frictionloss="0.05"/>
      <position kp="4000" kv="80" forcelimited="true"/>
      <site group="4" rgba="1 0 0 1" size="0.005"/>
      <default class="wrist">
        <joint armature="0.05" damping="0.5"/>
        <position kp="800" kv="15"/>
      </default>
      <default class="visual">
        <geom type="capsule" contype="0" conaffinity="0" group="2" density="0" material="rm_white"/>
      </default>
      <default class="collision">
        <!-- contype 2 / conaffinity 1: collides with the world and the objects, never with itself -->
        <geom type="capsule" contype="2" conaffinity="1" group="3" density="0" friction="1 0.005 0.0001"/>
      </default>
      <default class="finger">
        <joint type="slide" axis="1 0 0" range="0 0.033" armature="0.005" damping="2" frictionloss="0"/>
        <default class="pad">
          <geom type="box" size="0.009 0.0105 0.017" contype="2" conaffinity="1" group="3" density="0"
                condim="4" friction="1.5 0.02 0.001" solref="0.004 1" solimp="0.95 0.99 0.001"
                priority="1"/>
        </default>
      </default>
    </default>
  </default>

  <asset>
    <material name="rm_white" rgba="0.92 0.92 0.92 1"/>
    <material name="rm_grey" rgba="0.35 0.36 0.38 1"/>
    <material name="rm_dark" rgba="0.12 0.12 0.13 1"/>
    <material name="rm_blue" rgba="0.16 0.36 0.72 1"/>
  </asset>

  <worldbody>
    <body name="base_link" childclass="rm65b">
      <inertial pos="-0.00049987 -5.2709e-05 0.060019" mass="1.862"
                fullinertia="0.0017232 0.0017051 0.00090158 -3.1058e-06 3.7924e-05 -1.3691e-06"/>
      <geom name="base_visual" class="visual" type="cylinder" size="0.055 0.07" pos="0 0 0.07"/>
      <geom name="base_ring" class="visual" type="cylinder" size="0.056 0.004" pos="0 0 0.136"
            material="rm_blue"/>
      <geom name="base_collision" class="collision" type="cylinder" size="0.055 0.07" pos="0 0 0.07"/>

      <body name="link_1" pos="0 0 0.2405" gravcomp="1">
        <inertial pos="0.000941 0.007803 -0.10744" mass="1.51"
                  fullinertia="0.002662223 0.002331685 0.001663712 -0.000026849 -0.000013775 -0.000078667"/>
        <joint name="joint_1" range="-3.106 3.106" actuatorfrcrange="-60 60"/>
        <geom name="link_1_visual" class="visual" type="cylinder" fromto="0 0 -0.1005 0 0 -0.02" size="0.04"/>
        <geom name="link_1_shoulder_visual" class="visual" type="cylinder" fromto="0 -0.05 0 0 0.05 0"
              size="0.042"/>
        <geom name="link_1_collision" class="collision" fromto="0 0 -0.1 0 0 0" size="0.04"/>
        <geom name="link_1_shoulder_collision" class="collision" type="cylinder" fromto="0 -0.05 0 0 0.05 0"
              size="0.042"/>

        <body name="link_2" quat="0.499998163 0.5 -0.5 0.500001837" gravcomp="1">
          <inertial pos="0.183722 0.000103 -0.001665" mass="1.653"
                    fullinertia="0.001706953 0.014713776 0.014239805 -0.000006995 0.001809254 0.000006223"/>
          <joint name="joint_2" range="-2.2689 2.2689" actuatorfrcrange="-60 60"/>
          <geom name="link_2_visual" class="visual" fromto="0 0 0 0.256 0 0" size="0.04"/>
          <geom name="link_2_collision" class="collision" fromto="0.03 0 0 0.226 0 0" size="0.04"/>

          <body name="link_3" pos="0.256 0 0" quat="0.707105483 0 0 0.70710808" gravcomp="1">
            <inertial pos="0.000029 -0.090105 0.004039" mass="0.726"
                      fullinertia="0.001350874 0.000360021 0.001331598 0.000001069 -0.000000228 -0.000219904"/>
            <joint name="joint_3" range="-2.356 2.356" actuatorfrcrange="-30 30"/>
            <geom name="link_3_elbow_visual" class="visual" type="cylinder" fromto="0 0 -0.045 0 0 0.045"
                  size="0.041" material="rm_grey"/>
            <geom name="link_3_visual" class="visual" fromto="0 0 0 0 -0.13 0" size="0.034"/>
            <geom name="link_3_elbow_collision" class="collision" type="cylinder"
                  fromto="0 0 -0.045 0 0 0.045" size="0.041"/>
            <geom name="link_3_collision" class="collision" fromto="0 -0.03 0 0 -0.13 0" size="0.034"/>

            <body name="link_4" pos="0 -0.21 0" quat="0.707105483 0.70710808 0 0" gravcomp="1">
              <inertial pos="0.000007 -0.009486 -0.008041" mass="0.671"
                        fullinertia="0.000690221 0.000552834 0.000425835 -0.000000865 -0.000000692 0.000016411"/>
              <joint name="joint_4" class="wrist" range="-3.106 3.106" actuatorfrcrange="-10 10"/>
              <geom name="link_4_visual" class="visual" fromto="0 0 -0.08 0 0 -0.03" size="0.029"/>
              <geom name="link_4_ring" class="visual" type="cylinder" fromto="0 0 -0.085 0 0 -0.079"
                    size="0.0345" material="rm_blue"/>
              <geom name="link_4_collision" class="collision" fromto="0 0 -0.08 0 0 -0.035" size="0.029"/>

              <body name="link_5" quat="0.707105483 -0.70710808 0 0" gravcomp="1">
                <inertial pos="0.000032 -0.083769 0.002326" mass="0.647"
                          fullinertia="0.000834052 0.000281767 0.000821714 0.000000952 -0.000000257 -0.00011175"/>
                <joint name="joint_5" class="wrist" range="-2.234 2.234" actuatorfrcrange="-10 10"/>
                <geom name="link_5_wrist_visual" class="visual" type="cylinder" fromto="0 0 -0.036 0 0 0.036"
                      size="0.033" material="rm_grey"/>
                <geom name="link_5_visual" class="visual" fromto="0 0 0 0 -0.124 0" size="0.029"/>
                <geom name="link_5_wrist_collision" class="collision" type="cylinder"
                      fromto="0 0 -0.036 0 0 0.036" size="0.033"/>
                <geom name="link_5_collision" class="collision" fromto="0 -0.03 0 0 -0.114 0" size="0.029"/>

                <body name="link_6" pos="0 -0.144 0" quat="0.707105483 0.70710808 0 0" gravcomp="1">
                  <inertial pos="-0.000569 0.00029 -0.010569" mass="0.104"
                            fullinertia="3.043e-05 3.604e-05 5.52e-05 2.622e-09 2.199e-08 1.195e-08"/>
                  <joint name="joint_6" class="wrist" range="-6.28 6.28" actuatorfrcrange="-10 10"/>
                  <geom name="flange_visual" class="visual" type="cylinder" fromto="0 0 -0.02 0 0 0" size="0.035"
                        material="rm_grey"/>
                  <geom name="flange_collision" class="collision" type="cylinder" fromto="0 0 -0.02 0 0 0"
                        size="0.035"/>
                  <site name="flange" pos="0 0 0"/>

                  <!-- EG2-4C2 gripper (simplified), fixed to the flange -->
                  <body name="gripper_base" gravcomp="1">
                    <inertial pos="0 0 0.038" mass="0.072633" diaginertia="5.095e-05 6.0883e-05 1.933e-05"/>
                    <geom name="adapter_visual" class="visual" type="cylinder" fromto="0 0 0 0 0 0.015"
                          size="0.035" material="rm_dark"/>
                    <geom name="gripper_body_visual" class="visual" type="box" size="0.045 0.013 0.0485"
                          pos="0 0 0.0635" material="rm_dark"/>
                    <geom name="gripper_body_collision" class="collision" type="box" size="0.045 0.013 0.0485"
                          pos="0 0 0.0635"/>
                    <!-- wrist D435 on a bracket beside the gripper body, tilted towards the jaws -->
                    <geom name="wrist_camera_bracket_visual" class="visual" type="box" size="0.012 0.012 0.004"
                          pos="0 -0.025 0.05" material="rm_grey"/>
                    <geom name="wrist_camera_visual" class="visual" type="box" size="0.045 0.0125 0.0125"
                          pos="0 -0.0495 0.06" material="rm_grey"/>
                    <camera name="wrist" pos="0 -0.06 0.07" xyaxes="1 0 0 0 -0.928 0.371" fovy="42.5"/>
                    <site name="tcp" pos="0 0 0.129"/>

                    <body name="finger_left" pos="0 0 0.112" gravcomp="1">
                      <inertial pos="0.009 0 0.017" mass="0.0108" diaginertia="1.6e-06 1.7e-06 7.8e-07"/>
                      <joint name="finger_left" class="finger" axis="1 0 0"/>
                      <geom name="finger_left_visual" class="visual" type="box" size="0.009 0.0105 0.017"
                            pos="0.009 0 0.017" material="rm_grey"/>
                      <geom name="finger_left_pad" class="pad" pos="0.009 0 0.017"/>
                    </body>
                    <body name="finger_right" pos="0 0 0.112" gravcomp="1">
                      <inertial pos="-0.009 0 0.017" mass="0.0108" diaginertia="1.6e-06 1.7e-06 7.8e-07"/>
                      <joint name="finger_right" class="finger" axis="-1 0 0"/>
                      <geom name="finger_right_visual" class="visual" type="box" size="0.009 0.0105 0.017"
                            pos="-0.009 0 0.017" material="rm_grey"/>
                      <geom name="finger_right_pad" class="pad" pos="-0.009 0 0.017"/>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <tendon>
    <!-- the jaw opening in metres: the sum of the two finger travels (0 closed, 0.066 open) -->
    <fixed name="gripper_opening">
      <joint joint="finger_left" coef="1"/>
      <joint joint="finger_right" coef="1"/>
    </fixed>
  </tendon>

  <equality>
    <joint name="finger_coupling" joint1="finger_left" joint2="finger_right" polycoef="0 1 0 0 0"
           solref="0.005 1"/>
  </equality>

  <actuator>
    <position name="joint_1" class="rm65b" joint="joint_1" ctrlrange="-3.106 3.106" forcerange="-60 60"/>
    <position name="joint_2" class="rm65b" joint="joint_2" ctrlrange="-2.2689 2.2689" forcerange="-60 60"/>
    <position name="joint_3" class="rm65b" joint="joint_3" ctrlrange="-2.356 2.356" forcerange="-30 30"/>
    <position name="joint_4" class="wrist" joint="joint_4" ctrlrange="-3.106 3.106" forcerange="-10 10"/>
    <position name="joint_5" class="wrist" joint="joint_5" ctrlrange="-2.234 2.234" forcerange="-10 10"/>
    <position name="joint_6" class="wrist" joint="joint_6" ctrlrange="-6.28 6.28" forcerange="-10 10"/>
    <position name="gripper" class="rm65b" tendon="gripper_opening" kp="400" kv="10" ctrlrange="0 0.066"
              forcerange="-20 20"/>
  </actuator>

  <keyframe>
    <!-- q = [0, -30, -90, 0, -60, 0] deg, jaws open: flange near (0.31, 0, 0.21), tool pointing down -->
    <key name="home" qpos="0 -0.5235988 -1.5707963 0 -1.0471976 0 0.033 0.033"
         ctrl="0 -0.5235988 -1.5707963 0 -1.0471976 0 0.066"/>
  </keyframe>
</mujoco>
