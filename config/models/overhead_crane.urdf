<?xml version="1.0"?>
<!-- The overhead crane of doc/models.md, overhead_crane (ul_inverse's built-in overhead_crane) as a
     URDF. World frame x, y horizontal, z up. The girder runs along x on rails at height 0,
     the trolley along the girder in y; the rope hangs from the trolley through two rope
     angles (revolute joints with massless intermediate links) and its length is a prismatic
     joint. The drum is not a link: the model file gives its inertia as the reflected
     inertia J_w/rho^2 of the rope joint and its torque Mw as the force -Mw/rho on it.
     Joint order (q): s1, s2, l, theta1, theta2 (as the built-in). -->
<robot name="overhead_crane">
  <link name="rails"/>

  <link name="girder">
    <!-- a 100 kg box girder, 6 m x 0.3 m x 0.4 m (its rotation inertia never counts: it only translates) -->
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="100"/>
      <inertia ixx="302.0833333333333" ixy="0" ixz="0" iyy="2.0833333333333335" iyz="0" izz="300.75"/>
    </inertial>
  </link>

  <link name="trolley">
    <inertial>
      <mass value="10"/>
      <inertia ixx="0.10833333333333334" ixy="0" ixz="0" iyy="0.10833333333333334" iyz="0" izz="0.16666666666666669"/>
    </inertial>
  </link>

  <!-- the rope's two angles: massless links -->
  <link name="rope_swing_x"/>
  <link name="rope"/>

  <!-- the payload: a 100 kg point mass at the end of the rope -->
  <link name="payload">
    <inertial>
      <mass value="100"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>

  <joint name="s1" type="prismatic">
    <parent link="rails"/>
    <child link="girder"/>
    <axis xyz="1 0 0"/>
    <limit lower="-20" upper="20" effort="5000" velocity="2"/>
  </joint>

  <joint name="s2" type="prismatic">
    <parent link="girder"/>
    <child link="trolley"/>
    <axis xyz="0 1 0"/>
    <limit lower="-10" upper="10" effort="2000" velocity="2"/>
  </joint>

  <!-- the rope length: positive l lowers the payload (along -z of the swung rope frame) -->
  <joint name="l" type="prismatic">
    <parent link="rope"/>
    <child link="payload"/>
    <axis xyz="0 0 -1"/>
    <limit lower="0" upper="20" effort="20000" velocity="1"/>
  </joint>

  <!-- theta1 about -y: x = s1 + l sin(theta1) cos(theta2) -->
  <joint name="theta1" type="revolute">
    <parent link="trolley"/>
    <child link="rope_swing_x"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1.5" upper="1.5" effort="0" velocity="10"/>
  </joint>

  <!-- theta2 about the swung x: y = s2 + l sin(theta2) -->
  <joint name="theta2" type="revolute">
    <parent link="rope_swing_x"/>
    <child link="rope"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.5" upper="1.5" effort="0" velocity="10"/>
  </joint>
</robot>
