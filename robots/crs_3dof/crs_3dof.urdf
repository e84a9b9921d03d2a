<?xml version="1.0"?>
<!--
  The thesis's 3-DOF articulated arm ("CRS Robot", Chapter 4.3; armguard SPEC 1.2, 2.2, 4.3).
  World frame = the floor frame of Fig 4.12, in metres; gravity along world -z.
  Joint frames are Craig's modified D-H frames of Table 4.2 with alpha1 = -90 deg, so a
  positive shoulder angle q2 swings the arm down. The shoulder (D-H frame 0) is
  l1 = 10 in = 0.254 m above the floor.
  Links are uniform slender rods: 10 in, 1 kg, centre of mass at 5 in, inertia
  m l^2 / 12 = 5.37633e-3 kg m^2 perpendicular to the rod, 0 about it.
  The motor inertia (200e-6 kg m^2 per joint, direct drive) is the model's armature,
  which URDF cannot hold: robots.load sets it (see README.md).
-->
<robot name="crs_3dof">
  <material name="base_grey"><color rgba="0.35 0.35 0.38 1"/></material>
  <material name="link_blue"><color rgba="0.20 0.45 0.80 1"/></material>
  <material name="link_orange"><color rgba="0.90 0.55 0.15 1"/></material>
  <material name="joint_dark"><color rgba="0.15 0.15 0.15 1"/></material>

  <link name="base_link">
    <visual>
      <origin xyz="0 0 0.0125" rpy="0 0 0"/>
      <geometry><box size="0.16 0.16 0.025"/></geometry>
      <material name="base_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.0125" rpy="0 0 0"/>
      <geometry><box size="0.16 0.16 0.025"/></geometry>
    </collision>
  </link>

  <!-- Waist: D-H row 1 (alpha0 = 0, a0 = 0, d1 = 0), placed at the shoulder height. -->
  <joint name="waist" type="revolute">
    <parent link="base_link"/>
    <child link="column"/>
    <origin xyz="0 0 0.254" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="5" velocity="6.283185307179586"/>
  </joint>

  <link name="column">
    <inertial>
      <origin xyz="0 0 -0.127" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.005376333333333333" ixy="0" ixz="0" iyy="0.005376333333333333" iyz="0" izz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.127" rpy="0 0 0"/>
      <geometry><cylinder radius="0.02" length="0.254"/></geometry>
      <material name="base_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.127" rpy="0 0 0"/>
      <geometry><cylinder radius="0.02" length="0.254"/></geometry>
    </collision>
  </link>

  <!-- Shoulder: D-H row 2 (alpha1 = -90 deg, a1 = 0, d2 = 0). -->
  <joint name="shoulder" type="revolute">
    <parent link="column"/>
    <child link="upper_arm"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="15" velocity="6.283185307179586"/>
  </joint>

  <link name="upper_arm">
    <inertial>
      <origin xyz="0.127 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0.005376333333333333" iyz="0" izz="0.005376333333333333"/>
    </inertial>
    <visual>
      <origin xyz="0.127 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.015" length="0.254"/></geometry>
      <material name="link_blue"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.025"/></geometry>
      <material name="joint_dark"/>
    </visual>
    <collision>
      <origin xyz="0.127 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.015" length="0.254"/></geometry>
    </collision>
  </link>

  <!-- Elbow: D-H row 3 (alpha2 = 0, a2 = l2, d3 = 0). -->
  <joint name="elbow" type="revolute">
    <parent link="upper_arm"/>
    <child link="forearm"/>
    <origin xyz="0.254 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597283903604" upper="2.9670597283903604" effort="6" velocity="6.283185307179586"/>
  </joint>

  <link name="forearm">
    <inertial>
      <origin xyz="0.127 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0.005376333333333333" iyz="0" izz="0.005376333333333333"/>
    </inertial>
    <visual>
      <origin xyz="0.127 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.012" length="0.254"/></geometry>
      <material name="link_orange"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.02"/></geometry>
      <material name="joint_dark"/>
    </visual>
    <collision>
      <origin xyz="0.127 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.012" length="0.254"/></geometry>
    </collision>
  </link>

  <!-- Tool frame {4}: D-H row 4 (a3 = l3), same orientation as the forearm. -->
  <joint name="tool_joint" type="fixed">
    <parent link="forearm"/>
    <child link="tool"/>
    <origin xyz="0.254 0 0" rpy="0 0 0"/>
  </joint>

  <link name="tool">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.015"/></geometry>
      <material name="joint_dark"/>
    </visual>
  </link>
</robot>
