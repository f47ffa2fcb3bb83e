<?xml version="1.0"?>
<!-- LM-OBJ built-in robot: a 6-axis arm (revolute z y y z y z), a wrist force/torque sensor joint
     (ft_sensor_joint, fixed) and a two-finger parallel gripper. Tool centre point: link tool0, between
     the finger tips, z pointing out of the flange. Units: metres, kilograms, radians. -->
<robot name="lmobj_arm6">
  <material name="grey"><color rgba="0.6 0.6 0.65 1"/></material>
  <material name="orange"><color rgba="0.95 0.5 0.1 1"/></material>
  <material name="dark"><color rgba="0.2 0.2 0.25 1"/></material>
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.0500"/>
      <mass value="4.0"/>
      <inertia ixx="0.00973333" ixy="0" ixz="0" iyy="0.00973333" iyz="0" izz="0.0128"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.0500"/>
      <geometry><cylinder radius="0.08" length="0.1"/></geometry>
      <material name="dark"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.0500"/>
      <geometry><cylinder radius="0.08" length="0.1"/></geometry>
    </collision>
  </link>
  <link name="link_1">
    <inertial>
      <origin xyz="0 0 0.1000"/>
      <mass value="3.7"/>
      <inertia ixx="0.0168658" ixy="0" ixz="0" iyy="0.0168658" iyz="0" izz="0.009065"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.1000"/>
      <geometry><cylinder radius="0.07" length="0.2"/></geometry>
      <material name="orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.1000"/>
      <geometry><cylinder radius="0.07" length="0.2"/></geometry>
    </collision>
  </link>
  <link name="link_2">
    <inertial>
      <origin xyz="0 0 0.2000"/>
      <mass value="8.0"/>
      <inertia ixx="0.111667" ixy="0" ixz="0" iyy="0.111667" iyz="0" izz="0.01"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.2000"/>
      <geometry><cylinder radius="0.05" length="0.4"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.2000"/>
      <geometry><cylinder radius="0.05" length="0.4"/></geometry>
    </collision>
  </link>
  <link name="link_3">
    <inertial>
      <origin xyz="0 0 0.1000"/>
      <mass value="2.5"/>
      <inertia ixx="0.00959896" ixy="0" ixz="0" iyy="0.00959896" iyz="0" izz="0.00253125"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.1000"/>
      <geometry><cylinder radius="0.045" length="0.2"/></geometry>
      <material name="orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.1000"/>
      <geometry><cylinder radius="0.045" length="0.2"/></geometry>
    </collision>
  </link>
  <link name="link_4">
    <inertial>
      <origin xyz="0 0 0.1000"/>
      <mass value="1.5"/>
      <inertia ixx="0.0056" ixy="0" ixz="0" iyy="0.0056" iyz="0" izz="0.0012"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.1000"/>
      <geometry><cylinder radius="0.04" length="0.2"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.1000"/>
      <geometry><cylinder radius="0.04" length="0.2"/></geometry>
    </collision>
  </link>
  <link name="link_5">
    <inertial>
      <origin xyz="0 0 0.0400"/>
      <mass value="1.0"/>
      <inertia ixx="0.000839583" ixy="0" ixz="0" iyy="0.000839583" iyz="0" izz="0.0006125"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.0400"/>
      <geometry><cylinder radius="0.035" length="0.08"/></geometry>
      <material name="orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.0400"/>
      <geometry><cylinder radius="0.035" length="0.08"/></geometry>
    </collision>
  </link>
  <link name="link_6">
    <inertial>
      <origin xyz="0 0 0.0100"/>
      <mass value="0.2"/>
      <inertia ixx="6.79167e-05" ixy="0" ixz="0" iyy="6.79167e-05" iyz="0" izz="0.0001225"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.0100"/>
      <geometry><cylinder radius="0.035" length="0.02"/></geometry>
      <material name="dark"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.0100"/>
      <geometry><cylinder radius="0.035" length="0.02"/></geometry>
    </collision>
  </link>
  <joint name="joint_1" type="revolute">
    <parent link="base_link"/>
    <child link="link_1"/>
    <origin xyz="0 0 0.1"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597283903604" upper="2.9670597283903604" velocity="2.0" effort="200"/>
    <dynamics damping="0.5" friction="0.0"/>
  </joint>
  <joint name="joint_2" type="revolute">
    <parent link="link_1"/>
    <child link="link_2"/>
    <origin xyz="0 0 0.2"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0943951023931953" upper="2.0943951023931953" velocity="2.0" effort="200"/>
    <dynamics damping="0.5" friction="0.0"/>
  </joint>
  <joint name="joint_3" type="revolute">
    <parent link="link_2"/>
    <child link="link_3"/>
    <origin xyz="0 0 0.4"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.6179938779914944" upper="2.6179938779914944" velocity="2.5" effort="150"/>
    <dynamics damping="0.5" friction="0.0"/>
  </joint>
  <joint name="joint_4" type="revolute">
    <parent link="link_3"/>
    <child link="link_4"/>
    <origin xyz="0 0 0.2"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" velocity="3.0" effort="40"/>
    <dynamics damping="0.5" friction="0.0"/>
  </joint>
  <joint name="joint_5" type="revolute">
    <parent link="link_4"/>
    <child link="link_5"/>
    <origin xyz="0 0 0.2"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.181661564992912" upper="2.181661564992912" velocity="3.0" effort="40"/>
    <dynamics damping="0.5" friction="0.0"/>
  </joint>
  <joint name="joint_6" type="revolute">
    <parent link="link_5"/>
    <child link="link_6"/>
    <origin xyz="0 0 0.08"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.1086523819801535" upper="6.1086523819801535" velocity="4.0" effort="20"/>
    <dynamics damping="0.5" friction="0.0"/>
  </joint>
  <link name="ft_sensor">
    <inertial>
      <origin xyz="0 0 0.0150"/>
      <mass value="0.3"/>
      <inertia ixx="0.000114375" ixy="0" ixz="0" iyy="0.000114375" iyz="0" izz="0.00018375"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.0150"/>
      <geometry><cylinder radius="0.035" length="0.03"/></geometry>
      <material name="dark"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.0150"/>
      <geometry><cylinder radius="0.035" length="0.03"/></geometry>
    </collision>
  </link>
  <joint name="ft_sensor_joint" type="fixed">
    <parent link="link_6"/>
    <child link="ft_sensor"/>
    <origin xyz="0 0 0.02"/>
  </joint>
  <link name="gripper_base">
    <inertial>
      <origin xyz="0 0 0.0150"/>
      <mass value="0.4"/>
      <inertia ixx="0.00051" ixy="0" ixz="0" iyy="8.33333e-05" iyz="0" izz="0.000533333"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.015"/>
      <geometry><box size="0.04 0.12 0.03"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.015"/>
      <geometry><box size="0.04 0.12 0.03"/></geometry>
    </collision>
  </link>
  <joint name="gripper_joint" type="fixed">
    <parent link="ft_sensor"/>
    <child link="gripper_base"/>
    <origin xyz="0 0 0.03"/>
  </joint>
  <link name="finger_left">
    <inertial>
      <origin xyz="0 0.005 0.03"/>
      <mass value="0.05"/>
      <inertia ixx="1.54167e-05" ixy="0" ixz="0" iyy="1.66667e-05" iyz="0" izz="2.08333e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 0.005 0.03"/>
      <geometry><box size="0.02 0.01 0.06"/></geometry>
      <material name="dark"/>
    </visual>
    <collision>
      <origin xyz="0 0.005 0.03"/>
      <geometry><box size="0.02 0.01 0.06"/></geometry>
    </collision>
  </link>
  <joint name="finger_left_joint" type="prismatic">
    <parent link="gripper_base"/>
    <child link="finger_left"/>
    <origin xyz="0 0 0.03"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="0.045" velocity="0.1" effort="60"/>
  </joint>
  <link name="finger_right">
    <inertial>
      <origin xyz="0 -0.005 0.03"/>
      <mass value="0.05"/>
      <inertia ixx="1.54167e-05" ixy="0" ixz="0" iyy="1.66667e-05" iyz="0" izz="2.08333e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.005 0.03"/>
      <geometry><box size="0.02 0.01 0.06"/></geometry>
      <material name="dark"/>
    </visual>
    <collision>
      <origin xyz="0 -0.005 0.03"/>
      <geometry><box size="0.02 0.01 0.06"/></geometry>
    </collision>
  </link>
  <joint name="finger_right_joint" type="prismatic">
    <parent link="gripper_base"/>
    <child link="finger_right"/>
    <origin xyz="0 0 0.03"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.045" velocity="0.1" effort="60"/>
  </joint>
  <link name="tool0">
    <inertial>
      <mass value="0.001"/>
      <inertia ixx="1e-9" ixy="0" ixz="0" iyy="1e-9" iyz="0" izz="1e-9"/>
    </inertial>
  </link>
  <joint name="tool0_joint" type="fixed">
    <parent link="gripper_base"/>
    <child link="tool0"/>
    <origin xyz="0 0 0.09"/>
  </joint>
</robot>
