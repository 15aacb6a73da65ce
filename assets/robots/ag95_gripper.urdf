<?xml version="1.0"?>
<!--
  A two-finger parallel gripper of the DH-Robotics AG-95 kind, with an Intel RealSense D435i on its
  body, for graspbench. Written by hand from shared/FACTS.md section 2 (and section 3 for the camera).

  Frames. gripper_base is the mount face (it bolts to the arm's tool0, see kr5_ag95.toml); its +z is
  the approach axis (out of the flange, like tool0's z); the fingers move apart along -y / +y.
  tcp is the grasp centre between the fingertips, the point a grasp pose refers to.
  camera_color_optical_frame follows the optical convention: z forward (along the approach),
  x right (along the gripper's +y), y down (towards the gripper body and the fingers, which therefore
  lie at the bottom edge of the image at most).

  Numbers from FACTS [V, vendor docs]: grip force 45-160 N, stroke 95 mm, 0.7 s to open or close,
  mass 1 kg, body about 93 x 67 x 138 mm, fingertip about 34 x 29 x 53 mm, length from the flange
  about 200 mm closed [D] (187 mm at 95 mm open: the real fingers move on a linkage; here they are
  ideal prismatic joints and the length stays 200 mm [U simplification]).

  [U] choices:
  - body axes: 67 mm along x, 93 mm along y (the finger motion), 138 mm along z (the approach);
    fingertips 34 mm along x, 29 mm thick along y, 53 mm long along z; a 9 mm finger root between
    the body (z = 0.138) and the fingertip (z = 0.147 .. 0.200).
  - finger joints: 0 = closed (the inner pad faces touch at y = 0), 0.0475 m each = 95 mm open.
    effort 160 N per finger: the top of the AG-95's 45-160 N grip-force range (a parallel gripper's
    grip force is the normal force each jaw presses with); the controller sets the force used, within
    45-160 N. velocity 0.068 m/s: 0.0475 m in 0.7 s.
  - tcp at z = 0.190, 10 mm inside the fingertip ends, centred between the pads (x = y = 0), so
    that a grasp 10 mm deep (GraspNet's smallest depth) puts the fingertip ends 10 mm past it.
  - masses: body 0.850 kg and two fingers of 0.075 kg (AG-95 total 1.0 kg [V]), plus about 0.072 kg
    for the D435i on the body (not in FACTS); the camera bracket's mass is
    neglected. Inertias are those of the boxes.
  - camera: a D435i-sized box (90 x 25 x 25 mm, long side along y) on a 20 mm bracket on the
    body's +x face, its front face (the optical origin, at the middle of the front for simplicity)
    at x = 0.066, z = 0.1225. From there the fingertips (inner edge x = 0.017, ends at z = 0.200)
    lie 0.049 m off-axis at 0.0775 m ahead, a ratio of 0.632: below the bottom edge of the 640x480
    colour image ((480 - 248.8) / 613.9 = 0.377) and of the wider depth-native image
    ((480 - 246.3) / 382.6 = 0.611), intrinsics of FACTS section 3.
  - colours: body and camera dark grey 0.098 (as the arm's), fingertip pads light grey 0.6.
-->
<robot name="dh_ag95_gripper">
  <material name="gripper_dark_grey">
    <color rgba="0.098 0.098 0.098 1.0"/>
  </material>
  <material name="pad_grey">
    <color rgba="0.6 0.6 0.6 1.0"/>
  </material>

  <link name="gripper_base">
    <inertial>
      <origin xyz="0.00515401 0 0.0722017" rpy="0 0 0"/>
      <mass value="0.922"/>
      <inertia ixx="0.00212552" ixy="0" ixz="-0.000179617" iyy="0.00207514" iyz="0" izz="0.0012721"/>
    </inertial>
    <visual name="body">
      <origin xyz="0 0 0.069" rpy="0 0 0"/>
      <geometry><box size="0.067 0.093 0.138"/></geometry>
      <material name="gripper_dark_grey"/>
    </visual>
    <visual name="camera_bracket">
      <origin xyz="0.0435 0 0.11" rpy="0 0 0"/>
      <geometry><box size="0.02 0.04 0.04"/></geometry>
      <material name="gripper_dark_grey"/>
    </visual>
    <visual name="camera">
      <origin xyz="0.066 0 0.11" rpy="0 0 0"/>
      <geometry><box size="0.025 0.09 0.025"/></geometry>
      <material name="gripper_dark_grey"/>
    </visual>
    <collision name="body">
      <origin xyz="0 0 0.069" rpy="0 0 0"/>
      <geometry><box size="0.067 0.093 0.138"/></geometry>
    </collision>
    <collision name="camera_bracket">
      <origin xyz="0.0435 0 0.11" rpy="0 0 0"/>
      <geometry><box size="0.02 0.04 0.04"/></geometry>
    </collision>
    <collision name="camera">
      <origin xyz="0.066 0 0.11" rpy="0 0 0"/>
      <geometry><box size="0.025 0.09 0.025"/></geometry>
    </collision>
  </link>

  <!-- The fingers' frames sit at the body's bottom face (z = 0.138); the left finger occupies
       y = q .. q + 0.029 of the gripper frame, the right one -q - 0.029 .. -q. -->
  <link name="finger_left">
    <inertial>
      <origin xyz="0 0.0145 0.031" rpy="0 0 0"/>
      <mass value="0.075"/>
      <inertia ixx="2.92812e-05" ixy="0" ixz="0" iyy="3.125e-05" iyz="0" izz="1.24812e-05"/>
    </inertial>
    <visual name="left_finger_root">
      <origin xyz="0 0.0145 0.0045" rpy="0 0 0"/>
      <geometry><box size="0.034 0.029 0.009"/></geometry>
      <material name="gripper_dark_grey"/>
    </visual>
    <visual name="left_pad">
      <origin xyz="0 0.0145 0.0355" rpy="0 0 0"/>
      <geometry><box size="0.034 0.029 0.053"/></geometry>
      <material name="pad_grey"/>
    </visual>
    <collision name="left_finger_root">
      <origin xyz="0 0.0145 0.0045" rpy="0 0 0"/>
      <geometry><box size="0.034 0.029 0.009"/></geometry>
    </collision>
    <!-- The fingertip pad: its inner face is the plane y = 0 of this link, facing -y. -->
    <collision name="left_pad">
      <origin xyz="0 0.0145 0.0355" rpy="0 0 0"/>
      <geometry><box size="0.034 0.029 0.053"/></geometry>
    </collision>
  </link>

  <link name="finger_right">
    <inertial>
      <origin xyz="0 -0.0145 0.031" rpy="0 0 0"/>
      <mass value="0.075"/>
      <inertia ixx="2.92812e-05" ixy="0" ixz="0" iyy="3.125e-05" iyz="0" izz="1.24812e-05"/>
    </inertial>
    <visual name="right_finger_root">
      <origin xyz="0 -0.0145 0.0045" rpy="0 0 0"/>
      <geometry><box size="0.034 0.029 0.009"/></geometry>
      <material name="gripper_dark_grey"/>
    </visual>
    <visual name="right_pad">
      <origin xyz="0 -0.0145 0.0355" rpy="0 0 0"/>
      <geometry><box size="0.034 0.029 0.053"/></geometry>
      <material name="pad_grey"/>
    </visual>
    <collision name="right_finger_root">
      <origin xyz="0 -0.0145 0.0045" rpy="0 0 0"/>
      <geometry><box size="0.034 0.029 0.009"/></geometry>
    </collision>
    <!-- The fingertip pad: its inner face is the plane y = 0 of this link, facing +y. -->
    <collision name="right_pad">
      <origin xyz="0 -0.0145 0.0355" rpy="0 0 0"/>
      <geometry><box size="0.034 0.029 0.053"/></geometry>
    </collision>
  </link>

  <link name="tcp"/>
  <link name="camera_color_optical_frame"/>

  <joint name="finger_left_joint" type="prismatic">
    <origin xyz="0 0 0.138" rpy="0 0 0"/>
    <parent link="gripper_base"/>
    <child link="finger_left"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="0.0475" effort="160" velocity="0.068"/>
  </joint>
  <joint name="finger_right_joint" type="prismatic">
    <origin xyz="0 0 0.138" rpy="0 0 0"/>
    <parent link="gripper_base"/>
    <child link="finger_right"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.0475" effort="160" velocity="0.068"/>
  </joint>
  <joint name="gripper_base-tcp" type="fixed">
    <origin xyz="0 0 0.190" rpy="0 0 0"/>
    <parent link="gripper_base"/>
    <child link="tcp"/>
  </joint>
  <!-- rpy (0, 0, pi/2): optical x = gripper +y, optical y = gripper -x, optical z = gripper +z. -->
  <joint name="gripper_base-camera_color_optical_frame" type="fixed">
    <origin xyz="0.066 0 0.1225" rpy="0 0 1.5707963267948966"/>
    <parent link="gripper_base"/>
    <child link="camera_color_optical_frame"/>
  </joint>
</robot>
