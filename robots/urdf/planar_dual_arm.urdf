<?xml version="1.0"?>
<!--
  Planar dual-arm servicing spacecraft (paper Fig. 2): a cubic bus with two
  3-link revolute arms mounted on opposite faces (+y and -y). All joint axes are
  parallel to the bus z axis, so the robot is planar in the x-y plane.

  Mass properties (the paper's figure gives none; these are those of a small
  servicing spacecraft):
    bus      : 1.5 m x 1.5 m x 0.5 m, 400 kg, COM at its geometric centre,
               Ixx = Iyy = m(1.5^2 + 0.5^2)/12 = 83.33, Izz = m(1.5^2 + 1.5^2)/12 = 150 kg m^2
    each link: 1.0 m boom (0.12 m x 0.12 m section), 12 kg, COM at mid-length,
               Ixx = m(0.12^2 + 0.12^2)/12 = 0.0288,
               Iyy = Izz = m(1.0^2 + 0.12^2)/12 = 1.0144 kg m^2
  All link COMs lie in the plane z = 0 and the principal axes are aligned with
  the joint axes, so the out-of-plane angular momentum is identically zero.
  Joint limits +-pi rad, 1.0 rad/s, 60 N m.
-->
<robot name="planar_dual_arm">
  <link name="base">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="400.0"/>
      <inertia ixx="83.3333" ixy="0" ixz="0" iyy="83.3333" iyz="0" izz="150.0"/>
    </inertial>
    <visual><geometry><box size="1.5 1.5 0.5"/></geometry></visual>
    <collision><geometry><box size="1.5 1.5 0.5"/></geometry></collision>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="base"/>
    <child link="arm1_link1"/>
    <origin xyz="0 0.75 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14159265" upper="3.14159265" velocity="1.0" effort="60"/>
  </joint>
  <link name="arm1_link1">
    <inertial>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="12.0"/>
      <inertia ixx="0.0288" ixy="0" ixz="0" iyy="1.0144" iyz="0" izz="1.0144"/>
    </inertial>
    <visual><origin xyz="0.5 0 0" rpy="0 0 0"/><geometry><box size="1.0 0.12 0.12"/></geometry></visual>
    <collision><origin xyz="0.55 0 0" rpy="0 0 0"/><geometry><box size="0.8 0.12 0.12"/></geometry></collision>
  </link>
  <joint name="joint2" type="revolute">
    <parent link="arm1_link1"/>
    <child link="arm1_link2"/>
    <origin xyz="1.0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14159265" upper="3.14159265" velocity="1.0" effort="60"/>
  </joint>
  <link name="arm1_link2">
    <inertial>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="12.0"/>
      <inertia ixx="0.0288" ixy="0" ixz="0" iyy="1.0144" iyz="0" izz="1.0144"/>
    </inertial>
    <visual><origin xyz="0.5 0 0" rpy="0 0 0"/><geometry><box size="1.0 0.12 0.12"/></geometry></visual>
    <collision><origin xyz="0.55 0 0" rpy="0 0 0"/><geometry><box size="0.8 0.12 0.12"/></geometry></collision>
  </link>
  <joint name="joint3" type="revolute">
    <parent link="arm1_link2"/>
    <child link="arm1_link3"/>
    <origin xyz="1.0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14159265" upper="3.14159265" velocity="1.0" effort="60"/>
  </joint>
  <link name="arm1_link3">
    <inertial>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="12.0"/>
      <inertia ixx="0.0288" ixy="0" ixz="0" iyy="1.0144" iyz="0" izz="1.0144"/>
    </inertial>
    <visual><origin xyz="0.5 0 0" rpy="0 0 0"/><geometry><box size="1.0 0.12 0.12"/></geometry></visual>
    <collision><origin xyz="0.55 0 0" rpy="0 0 0"/><geometry><box size="0.8 0.12 0.12"/></geometry></collision>
  </link>
  <joint name="arm1_ee_joint" type="fixed">
    <parent link="arm1_link3"/>
    <child link="arm1_ee"/>
    <origin xyz="1.0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="arm1_ee"/>
  <joint name="joint4" type="revolute">
    <parent link="base"/>
    <child link="arm2_link1"/>
    <origin xyz="0 -0.75 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14159265" upper="3.14159265" velocity="1.0" effort="60"/>
  </joint>
  <link name="arm2_link1">
    <inertial>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="12.0"/>
      <inertia ixx="0.0288" ixy="0" ixz="0" iyy="1.0144" iyz="0" izz="1.0144"/>
    </inertial>
    <visual><origin xyz="0.5 0 0" rpy="0 0 0"/><geometry><box size="1.0 0.12 0.12"/></geometry></visual>
    <collision><origin xyz="0.55 0 0" rpy="0 0 0"/><geometry><box size="0.8 0.12 0.12"/></geometry></collision>
  </link>
  <joint name="joint5" type="revolute">
    <parent link="arm2_link1"/>
    <child link="arm2_link2"/>
    <origin xyz="1.0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14159265" upper="3.14159265" velocity="1.0" effort="60"/>
  </joint>
  <link name="arm2_link2">
    <inertial>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="12.0"/>
      <inertia ixx="0.0288" ixy="0" ixz="0" iyy="1.0144" iyz="0" izz="1.0144"/>
    </inertial>
    <visual><origin xyz="0.5 0 0" rpy="0 0 0"/><geometry><box size="1.0 0.12 0.12"/></geometry></visual>
    <collision><origin xyz="0.55 0 0" rpy="0 0 0"/><geometry><box size="0.8 0.12 0.12"/></geometry></collision>
  </link>
  <joint name="joint6" type="revolute">
    <parent link="arm2_link2"/>
    <child link="arm2_link3"/>
    <origin xyz="1.0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14159265" upper="3.14159265" velocity="1.0" effort="60"/>
  </joint>
  <link name="arm2_link3">
    <inertial>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="12.0"/>
      <inertia ixx="0.0288" ixy="0" ixz="0" iyy="1.0144" iyz="0" izz="1.0144"/>
    </inertial>
    <visual><origin xyz="0.5 0 0" rpy="0 0 0"/><geometry><box size="1.0 0.12 0.12"/></geometry></visual>
    <collision><origin xyz="0.55 0 0" rpy="0 0 0"/><geometry><box size="0.8 0.12 0.12"/></geometry></collision>
  </link>
  <joint name="arm2_ee_joint" type="fixed">
    <parent link="arm2_link3"/>
    <child link="arm2_ee"/>
    <origin xyz="1.0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="arm2_ee"/>
</robot>
