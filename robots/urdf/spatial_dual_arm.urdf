<?xml version="1.0"?>
<!--
  Spatial dual-arm servicing spacecraft (paper Section V-C, Fig. 7): a cubic bus
  with two 3-link revolute arms mounted on opposite faces (+y and -y). Within an
  arm the three joint axes are mutually perpendicular, so the robot is spatial:
  all three base rotations are constrained and the reactionless null space has
  dimension 6 - 3 = 3.

  Arm kinematics (each arm is an orthogonal 3R chain: every link is 1.0 m long
  and perpendicular to the axes of both of its joints, every twist 90 deg). At
  theta = 0, in the bus frame, arm 1 is
      joint1 at (0, 0.75, 0)  axis +z   link1 along +x
      joint2 at (1, 0.75, 0)  axis +y   link2 along +z
      joint3 at (1, 0.75, 1)  axis -x   link3 along +y   tip arm1_ee at (1, 1.75, 1)
  Arm 2 is the same arm mounted on the -y face (joint4 at (0, -0.75, 0)) and
  turned by pi about the bus z axis, so equal joint angles give the C2-rotated
  pose; the mirror image of arm 1 (y -> -y) is
      (theta4, theta5, theta6) = (pi - theta1, theta2, pi - theta3)  (mod 2 pi).
  Joint1/joint4 turn link 1 in the bus x-y plane; at pi/2 it points straight out
  of its face. Their limits [0.4, pi - 0.4] rad are the shoulder's hard stops:
  below 0.4 rad (tan = 0.4: 0.15 m stand-off, 0.06 m half-width) link 1 would
  swing into the bus. The other joints have +-pi (cable wrap).

  Mass properties (those of a small servicing spacecraft; the paper gives none):
    bus      : 1.5 m cube, 400 kg, COM at its geometric centre,
               Ixx = Iyy = Izz = m (1.5^2 + 1.5^2) / 12 = 150 kg m^2
    each link: 1.0 m boom (0.12 m x 0.12 m section) along its local x, 12 kg,
               COM at mid-length, Ixx = m (0.12^2 + 0.12^2) / 12 = 0.0288,
               Iyy = Izz = m (1.0^2 + 0.12^2) / 12 = 1.0144 kg m^2
    total 472 kg.
  Collision: the bus box; per link a 0.8 m x 0.12 m x 0.12 m box from 0.15 m to
  0.95 m along the link, so that links joined by a joint do not touch at 90 deg.
  Joints: velocity 1.0 rad/s, effort 60 N m.

  A good start (rest) configuration, arms raised above the bus and mirror
  symmetric (all pairs of non-adjacent bodies >= 0.47 m apart, every arm
  Jacobian well conditioned):
      theta = (3pi/4, -pi/12, -11pi/12, pi/4, -pi/12, -pi/12)
            = (2.3562, -0.2618, -2.8798, 0.7854, -0.2618, -0.2618) rad
-->
<robot name="spatial_dual_arm">
  <link name="base">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="400.0"/>
      <inertia ixx="150.0" ixy="0" ixz="0" iyy="150.0" iyz="0" izz="150.0"/>
    </inertial>
    <visual><geometry><box size="1.5 1.5 1.5"/></geometry></visual>
    <collision><geometry><box size="1.5 1.5 1.5"/></geometry></collision>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="base"/>
    <child link="arm1_link1"/>
    <origin xyz="0 0.75 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.4" upper="2.7415926535897931" velocity="1.0" effort="60"/>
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
    <origin xyz="1.0 0 0" rpy="0 -1.5707963267948966 0"/>
    <axis xyz="0 1 0"/>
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
    <origin xyz="1.0 0 0" rpy="0 0 1.5707963267948966"/>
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
    <origin xyz="0 -0.75 0" rpy="0 0 3.141592653589793"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.4" upper="2.7415926535897931" velocity="1.0" effort="60"/>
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
    <origin xyz="1.0 0 0" rpy="0 -1.5707963267948966 0"/>
    <axis xyz="0 1 0"/>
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
    <origin xyz="1.0 0 0" rpy="0 0 1.5707963267948966"/>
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
