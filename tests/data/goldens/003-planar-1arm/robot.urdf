<?xml version="1.0"?>
<robot name="generated_2613022947">
<link name="bus"><inertial><origin xyz="0.0 0.0 0.0"/><mass value="175.9"/><inertia ixx="51.133499691666664" ixy="0" ixz="0" iyy="36.19677529166666" iyz="0" izz="43.26509691666667"/></inertial><collision><origin xyz="0.0 0.0 0.0"/><geometry><box size="0.983 1.409 1.226"/></geometry></collision></link>
<joint name="fore_joint0" type="revolute"><parent link="bus"/><child link="fore_seg0"/><origin xyz="0.3396413786524077 0.7045 0.0" rpy="0.0 -0.0 1.2465818061935738"/><axis xyz="0 0 1"/><limit lower="-2.048" upper="2.452" velocity="1.26" effort="5.3"/></joint>
<link name="fore_seg0"><inertial><origin xyz="0.436 0.0 0.0"/><mass value="2.97"/><inertia ixx="0.0063206550000000005" ixy="0" ixz="0" iyy="0.1913553675" iyz="0" izz="0.1913553675"/></inertial><collision><origin xyz="0.436 0.0 0.0"/><geometry><box size="0.7025 0.113 0.113"/></geometry></collision></link>
<joint name="fore_joint1" type="revolute"><parent link="fore_seg0"/><child link="fore_seg1"/><origin xyz="0.872 0 0"/><axis xyz="0 0 1"/><limit lower="-2.838" upper="2.971" velocity="1.1" effort="8.9"/></joint>
<link name="fore_seg1"><inertial><origin xyz="0.329 0.0 0.0"/><mass value="3.33"/><inertia ixx="0.0067155" ixy="0" ixz="0" iyy="0.12350526" iyz="0" izz="0.12350526"/></inertial><collision><origin xyz="0.329 0.0 0.0"/><geometry><box size="0.493 0.11 0.11"/></geometry></collision></link>
<joint name="fore_joint2" type="revolute"><parent link="fore_seg1"/><child link="fore_seg2"/><origin xyz="0.658 0 0"/><axis xyz="0 0 1"/><limit lower="-2.953" upper="2.081" velocity="1.21" effort="4.0"/></joint>
<link name="fore_seg2"><inertial><origin xyz="0.403 0.0 0.0"/><mass value="2.6"/><inertia ixx="0.0056316000000000005" ixy="0" ixz="0" iyy="0.1435702666666667" iyz="0" izz="0.1435702666666667"/></inertial><collision><origin xyz="0.403 0.0 0.0"/><geometry><box size="0.635 0.114 0.114"/></geometry></collision></link>
<joint name="fore_joint3" type="revolute"><parent link="fore_seg2"/><child link="fore_seg3"/><origin xyz="0.806 0 0"/><axis xyz="0 0 1"/><limit lower="-2.58" upper="2.754" velocity="1.48" effort="1.9"/></joint>
<link name="fore_seg3"><inertial><origin xyz="0.336 0.0 0.0"/><mass value="12.64"/><inertia ixx="0.01281696" ixy="0" ixz="0" iyy="0.48207696000000005" iyz="0" izz="0.48207696000000005"/></inertial><collision><origin xyz="0.336 0.0 0.0"/><geometry><box size="0.555 0.078 0.078"/></geometry></collision></link>
<joint name="fore_effector_mount" type="fixed"><parent link="fore_seg3"/><child link="fore_effector"/><origin xyz="0.672 0 0"/></joint>
<link name="fore_effector"/>
</robot>
