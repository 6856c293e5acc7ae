<?xml version="1.0"?>
<robot name="dual_z1">
  <!-- Composed by reactionless_pin.compose: z1 and z1 from example-robot-data on a 0.6 x 0.6 x 0.6 m, 60 kg solid box bus (link base), mounted on its +y / -y faces. End-effector frames arm1_ee / arm2_ee at the flanges gripperStator / gripperStator. Frozen at 0: arm1_jointGripper, arm2_jointGripper. -->
  <link name="base">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <mass value="60.0" />
      <inertia ixx="3.5999999999999996" iyy="3.5999999999999996" izz="3.5999999999999996" ixy="0" ixz="0" iyz="0" />
    </inertial>
    <visual>
      <geometry>
        <box size="0.6 0.6 0.6" />
      </geometry>
    </visual>
    <collision>
      <geometry>
        <box size="0.6 0.6 0.6" />
      </geometry>
    </collision>
  </link>
  <material name="arm1_light_blue">
    <color rgba="0.6980 0.7529 0.8392 1" />
  </material>
  <material name="arm1_dark_blue">
    <color rgba="0.5569 0.6313 0.7479 1" />
  </material>
  <link name="arm1_link00">
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0" />
      <geometry>
        <mesh filename="package://z1_description/meshes/visual/z1_Link00.dae" scale="1 1 1" />
      </geometry>
      <material name="arm1_light_blue" />
    </visual>
    <collision>
      <geometry>
        <cylinder length="0.051" radius="0.0325" />
      </geometry>
      <origin rpy="0 0 0" xyz="0 0 0.0255" />
    </collision>
    <inertial>
      <origin rpy="0 0 0" xyz="-0.00334984 -0.00013615 0.02495843" />
      <mass value="0.47247481" />
      <inertia ixx="0.00037937" ixy="-3.5e-07" ixz="-1.037e-05" iyy="0.00041521" iyz="-9.9e-07" izz="0.00053066" />
    </inertial>
  </link>
  <link name="arm1_link01">
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0" />
      <geometry>
        <mesh filename="package://z1_description/meshes/visual/z1_Link01.dae" scale="1 1 1" />
      </geometry>
      <material name="arm1_light_blue" />
    </visual>
    <inertial>
      <origin rpy="0 0 0" xyz="2.47e-06 -0.00025198 0.02317169" />
      <mass value="0.67332551" />
      <inertia ixx="0.00128328" ixy="-6e-08" ixz="-4e-07" iyy="0.00071931" iyz="5e-07" izz="0.00083936" />
    </inertial>
  </link>
  <link name="arm1_link02">
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0" />
      <geometry>
        <mesh filename="package://z1_description/meshes/visual/z1_Link02.dae" scale="1 1 1" />
      </geometry>
      <material name="arm1_light_blue" />
    </visual>
    <collision>
      <geometry>
        <cylinder length="0.102" radius="0.0325" />
      </geometry>
      <origin rpy="1.5707963267948966 0 0" xyz="0 0 0" />
    </collision>
    <collision>
      <geometry>
        <cylinder length="0.235" radius="0.0225" />
      </geometry>
      <origin rpy="0 1.5707963267948966 0" xyz="-0.16249999999999998 0 0" />
    </collision>
    <collision>
      <geometry>
        <cylinder length="0.051" radius="0.0325" />
      </geometry>
      <origin rpy="1.5707963267948966 0 0" xyz="-0.35 0 0" />
    </collision>
    <inertial>
      <origin rpy="0 0 0" xyz="-0.11012601 0.00240029 0.00158266" />
      <mass value="1.19132258" />
      <inertia ixx="0.00102138" ixy="0.00062358" ixz="5.13e-06" iyy="0.02429457" iyz="-2.1e-06" izz="0.02466114" />
    </inertial>
  </link>
  <link name="arm1_link03">
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0" />
      <geometry>
        <mesh filename="package://z1_description/meshes/visual/z1_Link03.dae" scale="1 1 1" />
      </geometry>
      <material name="arm1_light_blue" />
    </visual>
    <collision>
      <geometry>
        <cylinder length="0.116" radius="0.02" />
      </geometry>
      <origin rpy="0 1.5707963267948966 0" xyz="0.128 0 0.055" />
    </collision>
    <collision>
      <geometry>
        <cylinder length="0.059" radius="0.0325" />
      </geometry>
      <origin rpy="0 1.5707963267948966 1.5707963267948966" xyz="0.2205 0 0.055" />
    </collision>
    <inertial>
      <origin rpy="0 0 0" xyz="0.10609208 -0.00541815 0.03476383" />
      <mass value="0.83940874" />
      <inertia ixx="0.00108061" ixy="-8.669e-05" ixz="-0.00208102" iyy="0.00954238" iyz="-1.332e-05" izz="0.00886621" />
    </inertial>
  </link>
  <link name="arm1_link04">
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0" />
      <geometry>
        <mesh filename="package://z1_description/meshes/visual/z1_Link04.dae" scale="1 1 1" />
      </geometry>
      <material name="arm1_light_blue" />
    </visual>
    <collision>
      <geometry>
        <cylinder length="0.067" radius="0.0325" />
      </geometry>
      <origin rpy="0 0 0" xyz="0.072 0 0" />
    </collision>
    <inertial>
      <origin rpy="0 0 0" xyz="0.04366681 0.00364738 -0.00170192" />
      <mass value="0.56404563" />
      <inertia ixx="0.00031576" ixy="8.13e-05" ixz="4.091e-05" iyy="0.00092996" iyz="-5.96e-06" izz="0.00097912" />
    </inertial>
  </link>
  <link name="arm1_link05">
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0" />
      <geometry>
        <mesh filename="package://z1_description/meshes/visual/z1_Link05.dae" scale="1 1 1" />
      </geometry>
      <material name="arm1_light_blue" />
    </visual>
    <inertial>
      <origin rpy="0 0 0" xyz="0.03121533 0.0 0.00646316" />
      <mass value="0.38938492" />
      <inertia ixx="0.00017605" ixy="4e-07" ixz="5.689e-05" iyy="0.00055896" iyz="-1.3e-07" izz="0.0005386" />
    </inertial>
  </link>
  <link name="arm1_link06">
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0" />
      <geometry>
        <mesh filename="package://z1_description/meshes/visual/z1_Link06.dae" scale="1 1 1" />
      </geometry>
      <material name="arm1_light_blue" />
    </visual>
    <collision>
      <geometry>
        <cylinder length="0.051" radius="0.0325" />
      </geometry>
      <origin rpy="0 1.5707963267948966 0" xyz="0.0255 0 0" />
    </collision>
    <inertial>
      <origin rpy="0 0 0" xyz="0.0241569 -0.00017355 -0.00143876" />
      <mass value="0.28875807" />
      <inertia ixx="0.00018328" ixy="1.22e-06" ixz="5.4e-07" iyy="0.0001475" iyz="8e-08" izz="0.0001468" />
    </inertial>
  </link>
  <link name="arm1_gripperStator">
    <visual>
      <geometry>
        <mesh filename="package://z1_description/meshes/visual/z1_GripperStator.dae" scale="1 1 1" />
      </geometry>
      <material name="arm1_dark_blue" />
    </visual>
    <collision>
      <geometry>
        <mesh filename="package://z1_description/meshes/collision/z1_GripperStator.STL" scale="1 1 1" />
      </geometry>
    </collision>
    <inertial>
      <origin rpy="0 0 0" xyz="0.04764427 -0.00035819 -0.00249162" />
      <mass value="0.52603655" />
      <inertia ixx="0.00038683" ixy="-0.00000359" ixz="0.00007662" iyy="0.00068614" iyz="0.00000209" izz="0.00066293" />
    </inertial>
  </link>
  <link name="arm1_gripperMover">
    <visual>
      <geometry>
        <mesh filename="package://z1_description/meshes/visual/z1_GripperMover.dae" scale="1 1 1" />
      </geometry>
      <material name="arm1_dark_blue" />
    </visual>
    <collision>
      <geometry>
        <mesh filename="package://z1_description/meshes/collision/z1_GripperMover.STL" scale="1 1 1" />
      </geometry>
    </collision>
    <inertial>
      <origin rpy="0 0 0" xyz="0.01320633 0.00476708 0.00380534" />
      <mass value="0.27621302" />
      <inertia ixx="0.00017716" ixy="0.00001683" ixz="-0.00001786" iyy="0.00026787" iyz="0.00000262" izz="0.00035728" />
    </inertial>
  </link>
  <joint name="arm1_joint1" type="revolute">
    <origin rpy="0 0 0" xyz="0 0 0.0585" />
    <parent link="arm1_link00" />
    <child link="arm1_link01" />
    <axis xyz="0 0 1" />
    <dynamics damping="1.0" friction="1.0" />
    <limit effort="30.0" lower="-2.6179938779914944" upper="2.6179938779914944" velocity="3.1415" />
  </joint>
  <joint name="arm1_joint2" type="revolute">
    <origin rpy="0 0 0" xyz="0 0 0.045" />
    <parent link="arm1_link01" />
    <child link="arm1_link02" />
    <axis xyz="0 1 0" />
    <dynamics damping="2.0" friction="2.0" />
    <limit effort="60.0" lower="0.0" upper="2.9670597283903604" velocity="3.1415" />
  </joint>
  <joint name="arm1_joint3" type="revolute">
    <origin rpy="0 0 0" xyz="-0.35 0 0" />
    <parent link="arm1_link02" />
    <child link="arm1_link03" />
    <axis xyz="0 1 0" />
    <dynamics damping="1.0" friction="1.0" />
    <limit effort="30.0" lower="-2.8797932657906435" upper="0.0" velocity="3.1415" />
  </joint>
  <joint name="arm1_joint4" type="revolute">
    <origin rpy="0 0 0" xyz="0.218 0 0.057" />
    <parent link="arm1_link03" />
    <child link="arm1_link04" />
    <axis xyz="0 1 0" />
    <dynamics damping="1.0" friction="1.0" />
    <limit effort="30.0" lower="-1.5184364492350666" upper="1.5184364492350666" velocity="3.1415" />
  </joint>
  <joint name="arm1_joint5" type="revolute">
    <origin rpy="0 0 0" xyz="0.07 0.0 0.0" />
    <parent link="arm1_link04" />
    <child link="arm1_link05" />
    <axis xyz="0 0 1" />
    <dynamics damping="1.0" friction="1.0" />
    <limit effort="30.0" lower="-1.3439035240356338" upper="1.3439035240356338" velocity="3.1415" />
  </joint>
  <joint name="arm1_joint6" type="revolute">
    <origin rpy="0 0 0" xyz="0.0492 0.0 0.0" />
    <parent link="arm1_link05" />
    <child link="arm1_link06" />
    <axis xyz="1 0 0" />
    <dynamics damping="1.0" friction="1.0" />
    <limit effort="30.0" lower="-2.792526803190927" upper="2.792526803190927" velocity="3.1415" />
  </joint>
  <joint name="arm1_gripperStator_joint" type="fixed">
    <origin rpy="0 0 0" xyz="0.051 0.0 0.0" />
    <parent link="arm1_link06" />
    <child link="arm1_gripperStator" />
  </joint>
  <joint name="arm1_jointGripper" type="fixed">
    <origin rpy="0 0 0" xyz="0.049 0.0 0" />
    <parent link="arm1_gripperStator" />
    <child link="arm1_gripperMover" />
  </joint>
  <joint name="arm1_mount" type="fixed">
    <parent link="base" />
    <child link="arm1_link00" />
    <origin xyz="0.0 0.3 0.0" rpy="-1.5707963267948966 0.0 0.0" />
  </joint>
  <link name="arm1_ee" />
  <joint name="arm1_ee_joint" type="fixed">
    <parent link="arm1_gripperStator" />
    <child link="arm1_ee" />
    <origin xyz="0 0 0" rpy="0 0 0" />
  </joint>
  <material name="arm2_light_blue">
    <color rgba="0.6980 0.7529 0.8392 1" />
  </material>
  <material name="arm2_dark_blue">
    <color rgba="0.5569 0.6313 0.7479 1" />
  </material>
  <link name="arm2_link00">
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0" />
      <geometry>
        <mesh filename="package://z1_description/meshes/visual/z1_Link00.dae" scale="1 1 1" />
      </geometry>
      <material name="arm2_light_blue" />
    </visual>
    <collision>
      <geometry>
        <cylinder length="0.051" radius="0.0325" />
      </geometry>
      <origin rpy="0 0 0" xyz="0 0 0.0255" />
    </collision>
    <inertial>
      <origin rpy="0 0 0" xyz="-0.00334984 -0.00013615 0.02495843" />
      <mass value="0.47247481" />
      <inertia ixx="0.00037937" ixy="-3.5e-07" ixz="-1.037e-05" iyy="0.00041521" iyz="-9.9e-07" izz="0.00053066" />
    </inertial>
  </link>
  <link name="arm2_link01">
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0" />
      <geometry>
        <mesh filename="package://z1_description/meshes/visual/z1_Link01.dae" scale="1 1 1" />
      </geometry>
      <material name="arm2_light_blue" />
    </visual>
    <inertial>
      <origin rpy="0 0 0" xyz="2.47e-06 -0.00025198 0.02317169" />
      <mass value="0.67332551" />
      <inertia ixx="0.00128328" ixy="-6e-08" ixz="-4e-07" iyy="0.00071931" iyz="5e-07" izz="0.00083936" />
    </inertial>
  </link>
  <link name="arm2_link02">
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0" />
      <geometry>
        <mesh filename="package://z1_description/meshes/visual/z1_Link02.dae" scale="1 1 1" />
      </geometry>
      <material name="arm2_light_blue" />
    </visual>
    <collision>
      <geometry>
        <cylinder length="0.102" radius="0.0325" />
      </geometry>
      <origin rpy="1.5707963267948966 0 0" xyz="0 0 0" />
    </collision>
    <collision>
      <geometry>
        <cylinder length="0.235" radius="0.0225" />
      </geometry>
      <origin rpy="0 1.5707963267948966 0" xyz="-0.16249999999999998 0 0" />
    </collision>
    <collision>
      <geometry>
        <cylinder length="0.051" radius="0.0325" />
      </geometry>
      <origin rpy="1.5707963267948966 0 0" xyz="-0.35 0 0" />
    </collision>
    <inertial>
      <origin rpy="0 0 0" xyz="-0.11012601 0.00240029 0.00158266" />
      <mass value="1.19132258" />
      <inertia ixx="0.00102138" ixy="0.00062358" ixz="5.13e-06" iyy="0.02429457" iyz="-2.1e-06" izz="0.02466114" />
    </inertial>
  </link>
  <link name="arm2_link03">
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0" />
      <geometry>
        <mesh filename="package://z1_description/meshes/visual/z1_Link03.dae" scale="1 1 1" />
      </geometry>
      <material name="arm2_light_blue" />
    </visual>
    <collision>
      <geometry>
        <cylinder length="0.116" radius="0.02" />
      </geometry>
      <origin rpy="0 1.5707963267948966 0" xyz="0.128 0 0.055" />
    </collision>
    <collision>
      <geometry>
        <cylinder length="0.059" radius="0.0325" />
      </geometry>
      <origin rpy="0 1.5707963267948966 1.5707963267948966" xyz="0.2205 0 0.055" />
    </collision>
    <inertial>
      <origin rpy="0 0 0" xyz="0.10609208 -0.00541815 0.03476383" />
      <mass value="0.83940874" />
      <inertia ixx="0.00108061" ixy="-8.669e-05" ixz="-0.00208102" iyy="0.00954238" iyz="-1.332e-05" izz="0.00886621" />
    </inertial>
  </link>
  <link name="arm2_link04">
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0" />
      <geometry>
        <mesh filename="package://z1_description/meshes/visual/z1_Link04.dae" scale="1 1 1" />
      </geometry>
      <material name="arm2_light_blue" />
    </visual>
    <collision>
      <geometry>
        <cylinder length="0.067" radius="0.0325" />
      </geometry>
      <origin rpy="0 0 0" xyz="0.072 0 0" />
    </collision>
    <inertial>
      <origin rpy="0 0 0" xyz="0.04366681 0.00364738 -0.00170192" />
      <mass value="0.56404563" />
      <inertia ixx="0.00031576" ixy="8.13e-05" ixz="4.091e-05" iyy="0.00092996" iyz="-5.96e-06" izz="0.00097912" />
    </inertial>
  </link>
  <link name="arm2_link05">
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0" />
      <geometry>
        <mesh filename="package://z1_description/meshes/visual/z1_Link05.dae" scale="1 1 1" />
      </geometry>
      <material name="arm2_light_blue" />
    </visual>
    <inertial>
      <origin rpy="0 0 0" xyz="0.03121533 0.0 0.00646316" />
      <mass value="0.38938492" />
      <inertia ixx="0.00017605" ixy="4e-07" ixz="5.689e-05" iyy="0.00055896" iyz="-1.3e-07" izz="0.0005386" />
    </inertial>
  </link>
  <link name="arm2_link06">
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0" />
      <geometry>
        <mesh filename="package://z1_description/meshes/visual/z1_Link06.dae" scale="1 1 1" />
      </geometry>
      <material name="arm2_light_blue" />
    </visual>
    <collision>
      <geometry>
        <cylinder length="0.051" radius="0.0325" />
      </geometry>
      <origin rpy="0 1.5707963267948966 0" xyz="0.0255 0 0" />
    </collision>
    <inertial>
      <origin rpy="0 0 0" xyz="0.0241569 -0.00017355 -0.00143876" />
      <mass value="0.28875807" />
      <inertia ixx="0.00018328" ixy="1.22e-06" ixz="5.4e-07" iyy="0.0001475" iyz="8e-08" izz="0.0001468" />
    </inertial>
  </link>
  <link name="arm2_gripperStator">
    <visual>
      <geometry>
        <mesh filename="package://z1_description/meshes/visual/z1_GripperStator.dae" scale="1 1 1" />
      </geometry>
      <material name="arm2_dark_blue" />
    </visual>
    <collision>
      <geometry>
        <mesh filename="package://z1_description/meshes/collision/z1_GripperStator.STL" scale="1 1 1" />
      </geometry>
    </collision>
    <inertial>
      <origin rpy="0 0 0" xyz="0.04764427 -0.00035819 -0.00249162" />
      <mass value="0.52603655" />
      <inertia ixx="0.00038683" ixy="-0.00000359" ixz="0.00007662" iyy="0.00068614" iyz="0.00000209" izz="0.00066293" />
    </inertial>
  </link>
  <link name="arm2_gripperMover">
    <visual>
      <geometry>
        <mesh filename="package://z1_description/meshes/visual/z1_GripperMover.dae" scale="1 1 1" />
      </geometry>
      <material name="arm2_dark_blue" />
    </visual>
    <collision>
      <geometry>
        <mesh filename="package://z1_description/meshes/collision/z1_GripperMover.STL" scale="1 1 1" />
      </geometry>
    </collision>
    <inertial>
      <origin rpy="0 0 0" xyz="0.01320633 0.00476708 0.00380534" />
      <mass value="0.27621302" />
      <inertia ixx="0.00017716" ixy="0.00001683" ixz="-0.00001786" iyy="0.00026787" iyz="0.00000262" izz="0.00035728" />
    </inertial>
  </link>
  <joint name="arm2_joint1" type="revolute">
    <origin rpy="0 0 0" xyz="0 0 0.0585" />
    <parent link="arm2_link00" />
    <child link="arm2_link01" />
    <axis xyz="0 0 1" />
    <dynamics damping="1.0" friction="1.0" />
    <limit effort="30.0" lower="-2.6179938779914944" upper="2.6179938779914944" velocity="3.1415" />
  </joint>
  <joint name="arm2_joint2" type="revolute">
    <origin rpy="0 0 0" xyz="0 0 0.045" />
    <parent link="arm2_link01" />
    <child link="arm2_link02" />
    <axis xyz="0 1 0" />
    <dynamics damping="2.0" friction="2.0" />
    <limit effort="60.0" lower="0.0" upper="2.9670597283903604" velocity="3.1415" />
  </joint>
  <joint name="arm2_joint3" type="revolute">
    <origin rpy="0 0 0" xyz="-0.35 0 0" />
    <parent link="arm2_link02" />
    <child link="arm2_link03" />
    <axis xyz="0 1 0" />
    <dynamics damping="1.0" friction="1.0" />
    <limit effort="30.0" lower="-2.8797932657906435" upper="0.0" velocity="3.1415" />
  </joint>
  <joint name="arm2_joint4" type="revolute">
    <origin rpy="0 0 0" xyz="0.218 0 0.057" />
    <parent link="arm2_link03" />
    <child link="arm2_link04" />
    <axis xyz="0 1 0" />
    <dynamics damping="1.0" friction="1.0" />
    <limit effort="30.0" lower="-1.5184364492350666" upper="1.5184364492350666" velocity="3.1415" />
  </joint>
  <joint name="arm2_joint5" type="revolute">
    <origin rpy="0 0 0" xyz="0.07 0.0 0.0" />
    <parent link="arm2_link04" />
    <child link="arm2_link05" />
    <axis xyz="0 0 1" />
    <dynamics damping="1.0" friction="1.0" />
    <limit effort="30.0" lower="-1.3439035240356338" upper="1.3439035240356338" velocity="3.1415" />
  </joint>
  <joint name="arm2_joint6" type="revolute">
    <origin rpy="0 0 0" xyz="0.0492 0.0 0.0" />
    <parent link="arm2_link05" />
    <child link="arm2_link06" />
    <axis xyz="1 0 0" />
    <dynamics damping="1.0" friction="1.0" />
    <limit effort="30.0" lower="-2.792526803190927" upper="2.792526803190927" velocity="3.1415" />
  </joint>
  <joint name="arm2_gripperStator_joint" type="fixed">
    <origin rpy="0 0 0" xyz="0.051 0.0 0.0" />
    <parent link="arm2_link06" />
    <child link="arm2_gripperStator" />
  </joint>
  <joint name="arm2_jointGripper" type="fixed">
    <origin rpy="0 0 0" xyz="0.049 0.0 0" />
    <parent link="arm2_gripperStator" />
    <child link="arm2_gripperMover" />
  </joint>
  <joint name="arm2_mount" type="fixed">
    <parent link="base" />
    <child link="arm2_link00" />
    <origin xyz="0.0 -0.3 0.0" rpy="1.5707963267948966 0.0 0.0" />
  </joint>
  <link name="arm2_ee" />
  <joint name="arm2_ee_joint" type="fixed">
    <parent link="arm2_gripperStator" />
    <child link="arm2_ee" />
    <origin xyz="0 0 0" rpy="0 0 0" />
  </joint>
</robot>
