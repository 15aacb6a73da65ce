<?xml version="1.0"?>
<!--
  KUKA KR 5 arc (KR5 R1400, reach 1411 mm) for graspbench, written by hand from shared/FACTS.md section 1.

  Kinematics [V] (FACTS 1, from ROS-Industrial kuka_kr5_support): joint origins, axes (local z),
  position limits and speeds of a1..a6, and the fixed frames link_6 -> flange -> tool0. Degrees and
  degrees per second of the datasheet are converted to radians here (e.g. 155 deg = 2.705260340591211).
  At q = 0 the arm is horizontal along +x: wrist centre (1.400, 0, 0.520), flange (1.515, 0, 0.520).
  Positive a1 turns the arm clockwise seen from above (a1's origin is rpy (pi, 0, 0)); negative a2
  raises the upper arm (a2 = -90 deg points it straight up); positive a3 folds the forearm down;
  positive a5 tilts the tool down.

  Efforts [U]: not in FACTS. Chosen above the static gravity torques of these link masses with a 5 kg
  payload at full reach (about 400 N m at a2, 100 N m at a3, 15 N m at the wrist), with margin.

  Geometry [D from FACTS link sizes, shapes U]: convex primitives (boxes and cylinders) sized so that
  each link's bounding box is close to the collision-mesh sizes listed in FACTS, in the link's own
  frame (base 0.532 x 0.376 x 0.225; link_1 0.483 x 0.466 x 0.333; link_2 0.78 x 0.208 x 0.472 for
  0.751; link_3 0.627 x 0.285 x 0.440; link_4 0.155 x 0.132 x 0.313; link_5 0.146 x 0.097 x 0.101
  for 0.157; flange disc 0.050 x 0.006). Primitives of adjacent links overlap at their common joint,
  as the meshes do: collisions between adjacent links must be filtered by whoever builds the scene.
  Visuals are the same primitives in KUKA orange (1.0, 0.498, 0.0) and dark grey (0.098) [V colours].

  Masses [D]: the package's own link masses are marked invalid there, so the robot mass of about
  127 kg [V, secondary] is split over the links in proportion to the volume of each link's
  primitives (sum of primitive volumes, concentric hubs counted twice; total 0.15096 m^3, so a
  uniform density of 841.3 kg/m^3):
    base_link 0.03780 m^3 -> 31.801 kg      link_4 0.00505 m^3 ->  4.248 kg
    link_1    0.04452 m^3 -> 37.458 kg      link_5 0.00153 m^3 ->  1.289 kg
    link_2    0.03477 m^3 -> 29.256 kg      link_6 0.00005 m^3 ->  0.041 kg
    link_3    0.02723 m^3 -> 22.907 kg      total                127.000 kg
  Each link's inertial origin is the mass-weighted centre of its primitives and its inertia the sum
  of the primitives' solid inertias moved there (parallel-axis theorem), in the link frame.
-->
<robot name="kuka_kr5_arc">
  <material name="kuka_orange">
    <color rgba="1.0 0.498 0.0 1.0"/>
  </material>
  <material name="kuka_dark_grey">
    <color rgba="0.098 0.098 0.098 1.0"/>
  </material>
  <link name="base_link">
    <inertial>
      <origin xyz="-0.062155 0 0.10735" rpy="0 0 0"/>
      <mass value="31.801"/>
      <inertia ixx="0.467606" ixy="0" ixz="-0.0366638" iyy="0.753715" iyz="0" izz="0.96506"/>
    </inertial>
    <visual name="base_plate">
      <origin xyz="-0.02 0 0.1125" rpy="0 0 0"/>
      <geometry><box size="0.376 0.376 0.225"/></geometry>
      <material name="kuka_orange"/>
    </visual>
    <visual name="base_connector">
      <origin xyz="-0.286 0 0.08" rpy="0 0 0"/>
      <geometry><box size="0.156 0.24 0.16"/></geometry>
      <material name="kuka_dark_grey"/>
    </visual>
    <collision name="base_plate">
      <origin xyz="-0.02 0 0.1125" rpy="0 0 0"/>
      <geometry><box size="0.376 0.376 0.225"/></geometry>
    </collision>
    <collision name="base_connector">
      <origin xyz="-0.286 0 0.08" rpy="0 0 0"/>
      <geometry><box size="0.156 0.24 0.16"/></geometry>
    </collision>
  </link>

  <link name="link_1">
    <inertial>
      <origin xyz="0.066236 0.008342 0.021365" rpy="0 0 0"/>
      <mass value="37.458"/>
      <inertia ixx="0.686655" ixy="0.0300715" ixz="0.123111" iyy="0.793481" iyz="0.0285493" izz="0.845675"/>
    </inertial>
    <visual name="carousel">
      <origin xyz="0 0 0.1075" rpy="0 0 0"/>
      <geometry><cylinder radius="0.2" length="0.135"/></geometry>
      <material name="kuka_orange"/>
    </visual>
    <visual name="shoulder">
      <origin xyz="0.1165 0 -0.029" rpy="0 0 0"/>
      <geometry><box size="0.333 0.3 0.258"/></geometry>
      <material name="kuka_orange"/>
    </visual>
    <visual name="a2_motor">
      <origin xyz="-0.03 0.208 -0.07" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.07" length="0.116"/></geometry>
      <material name="kuka_dark_grey"/>
    </visual>
    <collision name="carousel">
      <origin xyz="0 0 0.1075" rpy="0 0 0"/>
      <geometry><cylinder radius="0.2" length="0.135"/></geometry>
    </collision>
    <collision name="shoulder">
      <origin xyz="0.1165 0 -0.029" rpy="0 0 0"/>
      <geometry><box size="0.333 0.3 0.258"/></geometry>
    </collision>
    <collision name="a2_motor">
      <origin xyz="-0.03 0.208 -0.07" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.07" length="0.116"/></geometry>
    </collision>
  </link>

  <link name="link_2">
    <inertial>
      <origin xyz="0.179083 0 0" rpy="0 0 0"/>
      <mass value="29.256"/>
      <inertia ixx="0.269661" ixy="0" ixz="0" iyy="1.77218" iyz="0" izz="1.61658"/>
    </inertial>
    <visual name="a2_hub">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.104" length="0.24"/></geometry>
      <material name="kuka_orange"/>
    </visual>
    <visual name="a2_gear">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.08" length="0.472"/></geometry>
      <material name="kuka_dark_grey"/>
    </visual>
    <visual name="upper_arm">
      <origin xyz="0.3 0 0" rpy="0 0 0"/>
      <geometry><box size="0.6 0.15 0.15"/></geometry>
      <material name="kuka_orange"/>
    </visual>
    <visual name="a3_hub">
      <origin xyz="0.6 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.076" length="0.2"/></geometry>
      <material name="kuka_orange"/>
    </visual>
    <collision name="a2_hub">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.104" length="0.24"/></geometry>
    </collision>
    <collision name="a2_gear">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.08" length="0.472"/></geometry>
    </collision>
    <collision name="upper_arm">
      <origin xyz="0.3 0 0" rpy="0 0 0"/>
      <geometry><box size="0.6 0.15 0.15"/></geometry>
    </collision>
    <collision name="a3_hub">
      <origin xyz="0.6 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.076" length="0.2"/></geometry>
    </collision>
  </link>

  <link name="link_3">
    <inertial>
      <origin xyz="0.052243 -0.080855 0.00257" rpy="0 0 0"/>
      <mass value="22.907"/>
      <inertia ixx="0.251285" ixy="0.0457583" ixz="-0.0085337" iyy="0.647306" iyz="-0.0192706" izz="0.602435"/>
    </inertial>
    <visual name="elbow_hub">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.09" length="0.26"/></geometry>
      <material name="kuka_orange"/>
    </visual>
    <visual name="forearm_housing">
      <origin xyz="0.035 -0.1145 0" rpy="0 0 0"/>
      <geometry><box size="0.47 0.149 0.22"/></geometry>
      <material name="kuka_orange"/>
    </visual>
    <visual name="a4_collar">
      <origin xyz="0.3485 -0.12 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.075" length="0.157"/></geometry>
      <material name="kuka_orange"/>
    </visual>
    <visual name="a3_motor">
      <origin xyz="-0.08 -0.1 -0.165" rpy="0 0 0"/>
      <geometry><cylinder radius="0.055" length="0.11"/></geometry>
      <material name="kuka_dark_grey"/>
    </visual>
    <visual name="a3_gear_cover">
      <origin xyz="0 0 0.175" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.09"/></geometry>
      <material name="kuka_dark_grey"/>
    </visual>
    <collision name="elbow_hub">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.09" length="0.26"/></geometry>
    </collision>
    <collision name="forearm_housing">
      <origin xyz="0.035 -0.1145 0" rpy="0 0 0"/>
      <geometry><box size="0.47 0.149 0.22"/></geometry>
    </collision>
    <collision name="a4_collar">
      <origin xyz="0.3485 -0.12 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.075" length="0.157"/></geometry>
    </collision>
    <collision name="a3_motor">
      <origin xyz="-0.08 -0.1 -0.165" rpy="0 0 0"/>
      <geometry><cylinder radius="0.055" length="0.11"/></geometry>
    </collision>
    <collision name="a3_gear_cover">
      <origin xyz="0 0 0.175" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.09"/></geometry>
    </collision>
  </link>

  <link name="link_4">
    <inertial>
      <origin xyz="0 0 -0.531664" rpy="0 0 0"/>
      <mass value="4.248"/>
      <inertia ixx="0.0409012" ixy="0" ixz="0" iyy="0.0419712" iyz="0" izz="0.0117335"/>
    </inertial>
    <visual name="forearm_tube">
      <origin xyz="0 0 -0.46" rpy="0 0 0"/>
      <geometry><cylinder radius="0.066" length="0.2"/></geometry>
      <material name="kuka_orange"/>
    </visual>
    <visual name="wrist_fork">
      <origin xyz="0 0 -0.6165" rpy="0 0 0"/>
      <geometry><box size="0.155 0.132 0.113"/></geometry>
      <material name="kuka_orange"/>
    </visual>
    <collision name="forearm_tube">
      <origin xyz="0 0 -0.46" rpy="0 0 0"/>
      <geometry><cylinder radius="0.066" length="0.2"/></geometry>
    </collision>
    <collision name="wrist_fork">
      <origin xyz="0 0 -0.6165" rpy="0 0 0"/>
      <geometry><box size="0.155 0.132 0.113"/></geometry>
    </collision>
  </link>

  <link name="link_5">
    <inertial>
      <origin xyz="0.024873 0 0" rpy="0 0 0"/>
      <mass value="1.289"/>
      <inertia ixx="0.0017954" ixy="0" ixz="0" iyy="0.00262498" iyz="0" izz="0.00246045"/>
    </inertial>
    <visual name="a5_hub">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0485" length="0.101"/></geometry>
      <material name="kuka_orange"/>
    </visual>
    <visual name="wrist_nose">
      <origin xyz="0.0485 0 0" rpy="0 0 0"/>
      <geometry><box size="0.097 0.09 0.09"/></geometry>
      <material name="kuka_orange"/>
    </visual>
    <collision name="a5_hub">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0485" length="0.101"/></geometry>
    </collision>
    <collision name="wrist_nose">
      <origin xyz="0.0485 0 0" rpy="0 0 0"/>
      <geometry><box size="0.097 0.09 0.09"/></geometry>
    </collision>
  </link>

  <link name="link_6">
    <inertial>
      <origin xyz="0 0 -0.105156" rpy="0 0 0"/>
      <mass value="0.041"/>
      <inertia ixx="1.03732e-05" ixy="0" ixz="0" iyy="1.03732e-05" iyz="0" izz="1.87105e-05"/>
    </inertial>
    <visual name="a6_collar">
      <origin xyz="0 0 -0.103" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0315" length="0.012"/></geometry>
      <material name="kuka_dark_grey"/>
    </visual>
    <visual name="flange_disc">
      <origin xyz="0 0 -0.112" rpy="0 0 0"/>
      <geometry><cylinder radius="0.025" length="0.006"/></geometry>
      <material name="kuka_dark_grey"/>
    </visual>
    <collision name="a6_collar">
      <origin xyz="0 0 -0.103" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0315" length="0.012"/></geometry>
    </collision>
    <collision name="flange_disc">
      <origin xyz="0 0 -0.112" rpy="0 0 0"/>
      <geometry><cylinder radius="0.025" length="0.006"/></geometry>
    </collision>
  </link>

  <!-- Fixed frames [V]: the flange face (x out of the flange, ROS-Industrial convention) and tool0
       (z out of the flange: the frame the OPW inverse kinematics solves for, and the gripper mount). -->
  <link name="flange"/>
  <link name="tool0"/>

  <!-- Joints [V]: origins, axes and limits of FACTS 1; velocity in rad/s; effort [U] in N m. -->
  <joint name="a1" type="revolute">
    <origin xyz="0 0 0.400" rpy="3.141592653589793 0 0"/>
    <parent link="base_link"/>
    <child link="link_1"/>
    <axis xyz="0 0 1"/>
    <!-- -155..155 deg, 154 deg/s -->
    <limit lower="-2.705260340591211" upper="2.705260340591211" effort="600" velocity="2.6878070480712677"/>
  </joint>
  <joint name="a2" type="revolute">
    <origin xyz="0.180 0 0" rpy="1.5707963267948966 0 0"/>
    <parent link="link_1"/>
    <child link="link_2"/>
    <axis xyz="0 0 1"/>
    <!-- -180..65 deg, 154 deg/s -->
    <limit lower="-3.141592653589793" upper="1.1344640137963142" effort="800" velocity="2.6878070480712677"/>
  </joint>
  <joint name="a3" type="revolute">
    <origin xyz="0.600 0 0" rpy="0 0 0"/>
    <parent link="link_2"/>
    <child link="link_3"/>
    <axis xyz="0 0 1"/>
    <!-- -15..158 deg, 228 deg/s -->
    <limit lower="-0.2617993877991494" upper="2.7576202181510405" effort="400" velocity="3.9793506945470716"/>
  </joint>
  <joint name="a4" type="revolute">
    <origin xyz="0 -0.120 0" rpy="0 -1.5707963267948966 0"/>
    <parent link="link_3"/>
    <child link="link_4"/>
    <axis xyz="0 0 1"/>
    <!-- -350..350 deg, 343 deg/s -->
    <limit lower="-6.1086523819801535" upper="6.1086523819801535" effort="60" velocity="5.98647933434055"/>
  </joint>
  <joint name="a5" type="revolute">
    <origin xyz="0 0 -0.620" rpy="0 1.5707963267948966 0"/>
    <parent link="link_4"/>
    <child link="link_5"/>
    <axis xyz="0 0 1"/>
    <!-- -130..130 deg, 384 deg/s -->
    <limit lower="-2.2689280275926285" upper="2.2689280275926285" effort="60" velocity="6.702064327658226"/>
  </joint>
  <joint name="a6" type="revolute">
    <origin xyz="0 0 0" rpy="0 -1.5707963267948966 0"/>
    <parent link="link_5"/>
    <child link="link_6"/>
    <axis xyz="0 0 1"/>
    <!-- -350..350 deg, 721 deg/s -->
    <limit lower="-6.1086523819801535" upper="6.1086523819801535" effort="30" velocity="12.583823906879116"/>
  </joint>
  <joint name="link_6-flange" type="fixed">
    <origin xyz="0 0 -0.115" rpy="0 1.5707963267948966 -1.5707963267948966"/>
    <parent link="link_6"/>
    <child link="flange"/>
  </joint>
  <joint name="flange-tool0" type="fixed">
    <origin xyz="0 0 0" rpy="0 1.5707963267948966 0"/>
    <parent link="flange"/>
    <child link="tool0"/>
  </joint>
</robot>
