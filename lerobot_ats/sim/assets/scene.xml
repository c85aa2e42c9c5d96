<!--
  The lerobot-ats tabletop: the RM65-B on a table, a basket, and every task's objects.

  World frame: origin at the robot base on the table top, x forward, z up; the table top is z = 0.
  Object and basket poses here are only the defaults; the environment samples them per episode
  (lerobot_ats/sim/tasks.py documents the region).
  Collision bits: world and objects contype 1 / conaffinity 1; the robot contype 2 / conaffinity 1.
  No light casts shadows: on a CPU (Mesa EGL) a shadow map triples the cost of a frame.
-->
<mujoco model="rm65b_tabletop">
  <include file="rm65b.xml"/>

  <option timestep="0.002" integrator="implicitfast" cone="elliptic" impratio="10"/>

  <statistic center="0.3 0 0.15" extent="0.8"/>

  <visual>
    <global offwidth="1280" offheight="960" azimuth="150" elevation="-25"/>
    <headlight diffuse="0.3 0.3 0.3" ambient="0.2 0.2 0.2" specular="0 0 0"/>
      </visual>

  <default>
    <default class="object">
      <geom contype="1" conaffinity="1" condim="4" friction="1 0.01 0.001" solref="0.004 1"/>
      <default class="object_visual">
        <geom contype="0" conaffinity="0" density="0" group="2"/>
      </default>
    </default>
    <default class="basket">
      <geom type="box" contype="1" conaffinity="1" rgba="0.62 0.45 0.26 1" friction="1 0.01 0.001"/>
    </default>
  </default>

  <asset>
    <texture name="floor" type="2d" builtin="checker" rgb1="0.32 0.34 0.36" rgb2="0.26 0.28 0.3" width="256"
             height="256"/>
    <material name="floor" texture="floor" texrepeat="6 6" reflectance="0.05"/>
    <texture name="table" type="2d" builtin="flat" rgb1="0.78 0.7 0.58" width="512" height="512"
             mark="random" markrgb="0.72 0.64 0.52" random="0.05"/>
    <material name="table" texture="table" texrepeat="4 4" specular="0" shininess="0"/>
    <material name="banana" rgba="0.95 0.82 0.18 1"/>
    <material name="banana_tip" rgba="0.35 0.28 0.12 1"/>
    <material name="corn" rgba="0.98 0.75 0.12 1"/>
    <material name="husk" rgba="0.42 0.62 0.22 1"/>
    <material name="cube" rgba="0.72 0.5 0.28 1"/>
    <material name="can_red" rgba="0.8 0.1 0.1 1" specular="0.6" shininess="0.8"/>
    <material name="can_blue" rgba="0.12 0.3 0.8 1" specular="0.6" shininess="0.8"/>
    <material name="can_lid" rgba="0.75 0.75 0.78 1" specular="0.8"/>
    <material name="die" rgba="0.96 0.96 0.94 1"/>
    <material name="pip" rgba="0.05 0.05 0.05 1"/>
  </asset>

  <worldbody>
    <light name="top" pos="0.3 0 1.5" dir="0 0 -1" cutoff="40" exponent="1" diffuse="0.45 0.45 0.45" specular="0.1 0.1 0.1"
           castshadow="false"/>
    <light name="fill" pos="1.2 -1 1.2" dir="-0.6 0.5 -0.6" diffuse="0.2 0.2 0.2" castshadow="false"/>
    <geom name="floor" type="plane" size="0 0 0.05" pos="0 0 -0.75" material="floor" contype="1" conaffinity="1"/>
    <geom name="table" type="box" size="0.5 0.65 0.02" pos="0.3 0 -0.02" material="table" contype="1"
          conaffinity="1" friction="1 0.01 0.001"/>
    <geom name="table_leg" type="box" size="0.45 0.6 0.365" pos="0.3 0 -0.405" rgba="0.3 0.26 0.22 1"
          contype="0" conaffinity="0"/>

    <!-- D435i on a fixed mount, in front of and to the right of the robot, looking at the workspace -->
    <body name="exterior_mount" pos="1.0 -0.5 0.72">
      <geom name="exterior_camera_visual" type="box" size="0.0125 0.045 0.0125" rgba="0.2 0.2 0.22 1"
            contype="0" conaffinity="0" group="2"/>
      <camera name="exterior" xyaxes="0.5692 0.8222 0 -0.4289 0.2969 0.8532" fovy="42.5"/>
    </body>

    <!-- basket: an open box, 250 x 210 mm inside, 60 mm walls, fixed to the table; the environment moves it -->
    <body name="basket" pos="0.12 0.3 0">
      <geom name="basket_floor" class="basket" size="0.135 0.115 0.004" pos="0 0 0.004"/>
      <geom name="basket_wall_px" class="basket" size="0.005 0.115 0.03" pos="0.13 0 0.03"/>
      <geom name="basket_wall_nx" class="basket" size="0.005 0.115 0.03" pos="-0.13 0 0.03"/>
      <geom name="basket_wall_py" class="basket" size="0.135 0.005 0.03" pos="0 0.11 0.03"/>
      <geom name="basket_wall_ny" class="basket" size="0.135 0.005 0.03" pos="0 -0.11 0.03"/>
      <site name="basket_center" pos="0 0 0.008" size="0.005" group="4"/>
    </body>

    <!-- banana: three capsules curving in the table plane; origin at the middle of the centre piece -->
    <body name="banana" pos="0.3 -0.1 0.017">
      <freejoint name="banana_joint"/>
      <geom name="banana_mid" class="object" type="capsule" fromto="-0.04 0 0 0.04 0 0" size="0.017"
            material="banana" mass="0.06"/>
      <geom name="banana_end_a" class="object" type="capsule" fromto="0.04 0 0 0.088 0.028 0" size="0.015"
            material="banana" mass="0.03"/>
      <geom name="banana_end_b" class="object" type="capsule" fromto="-0.04 0 0 -0.088 0.028 0" size="0.015"
            material="banana" mass="0.03"/>
      <geom name="banana_tip_a" class="object_visual" type="sphere" size="0.008" pos="0.098 0.034 0"
            material="banana_tip"/>
      <geom name="banana_tip_b" class="object_visual" type="sphere" size="0.008" pos="-0.098 0.034 0"
            material="banana_tip"/>
    </body>

    <!-- corn: a 180 mm cob (capsule) with a husk at one end -->
    <body name="corn" pos="0.35 0.1 0.022">
      <freejoint name="corn_joint"/>
      <geom name="corn_cob" class="object" type="capsule" fromto="-0.065 0 0 0.065 0 0" size="0.022"
            material="corn" mass="0.18"/>
      <geom name="corn_husk" class="object_visual" type="ellipsoid" size="0.04 0.02 0.018" pos="-0.075 0 0.002"
            material="husk"/>
    </body>

    <!-- wooden cube, 40 mm -->
    <body name="cube" pos="0.4 -0.05 0.02">
      <freejoint name="cube_joint"/>
      <geom name="cube" class="object" type="box" size="0.02 0.02 0.02" material="cube" mass="0.05"/>
    </body>

    <!-- two cans, 50 mm diameter, 90 mm tall -->
    <body name="can_red" pos="0.22 -0.12 0.045">
      <freejoint name="can_red_joint"/>
      <geom name="can_red" class="object" type="cylinder" size="0.025 0.045" material="can_red" mass="0.08"/>
      <geom name="can_red_lid" class="object_visual" type="cylinder" size="0.022 0.001" pos="0 0 0.0452"
            material="can_lid"/>
    </body>
    <body name="can_blue" pos="0.45 0.05 0.045">
      <freejoint name="can_blue_joint"/>
      <geom name="can_blue" class="object" type="cylinder" size="0.025 0.045" material="can_blue" mass="0.08"/>
      <geom name="can_blue_lid" class="object_visual" type="cylinder" size="0.022 0.001" pos="0 0 0.0452"
            material="can_lid"/>
    </body>
    <!-- a 25 mm die, pips as flat discs (opposite faces sum to seven) -->
    <body name="die" pos="0.3 0.08 0.0125">
      <freejoint name="die_joint"/>
      <geom name="die" class="object" type="box" size="0.0125 0.0125 0.0125" material="die" mass="0.012"/>
      <geom name="die_pip_1_0" class="object_visual" type="cylinder" size="0.0023 0.0004"
            pos="0 0 0.0125" zaxis="0 0 1" material="pip"/>
      <geom name="die_pip_6_0" class="object_visual" type="cylinder" size="0.0023 0.0004"
            pos="-0.006 -0.006 -0.0125" zaxis="0 0 1" material="pip"/>
      <geom name="die_pip_6_1" class="object_visual" type="cylinder" size="0.0023 0.0004"
            pos="-0.006 0 -0.0125" zaxis="0 0 1" material="pip"/>
      <geom name="die_pip_6_2" class="object_visual" type="cylinder" size="0.0023 0.0004"
            pos="-0.006 0.006 -0.0125" zaxis="0 0 1" material="pip"/>
      <geom name="die_pip_6_3" class="object_visual" type="cylinder" size="0.0023 0.0004"
            pos="0.006 -0.006 -0.0125" zaxis="0 0 1" material="pip"/>
      <geom name="die_pip_6_4" class="object_visual" type="cylinder" size="0.0023 0.0004"
            pos="0.006 0 -0.0125" zaxis="0 0 1" material="pip"/>
      <geom name="die_pip_6_5" class="object_visual" type="cylinder" size="0.0023 0.0004"
            pos="0.006 0.006 -0.0125" zaxis="0 0 1" material="pip"/>
      <geom name="die_pip_2_0" class="object_visual" type="cylinder" size="0.0023 0.0004"
            pos="0.0125 -0.006 -0.006" zaxis="1 0 0" material="pip"/>
      <geom name="die_pip_2_1" class="object_visual" type="cylinder" size="0.0023 0.0004"
            pos="0.0125 0.006 0.006" zaxis="1 0 0" material="pip"/>
      <geom name="die_pip_5_0" class="object_visual" type="cylinder" size="0.0023 0.0004"
            pos="-0.0125 -0.006 -0.006" zaxis="1 0 0" material="pip"/>
      <geom name="die_pip_5_1" class="object_visual" type="cylinder" size="0.0023 0.0004"
            pos="-0.0125 -0.006 0.006" zaxis="1 0 0" material="pip"/>
      <geom name="die_pip_5_2" class="object_visual" type="cylinder" size="0.0023 0.0004"
            pos="-0.0125 0 0" zaxis="1 0 0" material="pip"/>
      <geom name="die_pip_5_3" class="object_visual" type="cylinder" size="0.0023 0.0004"
            pos="-0.0125 0.006 -0.006" zaxis="1 0 0" material="pip"/>
      <geom name="die_pip_5_4" class="object_visual" type="cylinder" size="0.0023 0.0004"
            pos="-0.0125 0.006 0.006" zaxis="1 0 0" material="pip"/>
      <geom name="die_pip_3_0" class="object_visual" type="cylinder" size="0.0023 0.0004"
            pos="-0.006 0.0125 -0.006" zaxis="0 1 0" material="pip"/>
      <geom name="die_pip_3_1" class="object_visual" type="cylinder" size="0.0023 0.0004"
            pos="0 0.0125 0" zaxis="0 1 0" material="pip"/>
      <geom name="die_pip_3_2" class="object_visual" type="cylinder" size="0.0023 0.0004"
            pos="0.006 0.0125 0.006" zaxis="0 1 0" material="pip"/>
      <geom name="die_pip_4_0" class="object_visual" type="cylinder" size="0.0023 0.0004"
            pos="-0.006 -0.0125 -0.006" zaxis="0 1 0" material="pip"/>
      <geom name="die_pip_4_1" class="object_visual" type="cylinder" size="0.0023 0.0004"
            pos="-0.006 -0.0125 0.006" zaxis="0 1 0" material="pip"/>
      <geom name="die_pip_4_2" class="object_visual" type="cylinder" size="0.0023 0.0004"
            pos="0.006 -0.0125 -0.006" zaxis="0 1 0" material="pip"/>
      <geom name="die_pip_4_3" class="object_visual" type="cylinder" size="0.0023 0.0004"
            pos="0.006 -0.0125 0.006" zaxis="0 1 0" material="pip"/>
    </body>
  </worldbody>
</mujoco>
