<?xml version="1.0"?>
<!-- The two-link elastic-joint arm (ul_inverse's built-in elastic_arm, links 2; Spong's
     reduced model) as a URDF. The arm moves in the vertical x-z plane (z up): the link
     joints q1, q2 turn about -y, so q1 is the angle of link 1 from the horizontal x axis
     and q2 that of link 2 relative to link 1. Two uniform rods, 1 kg and 0.5 m each, their
     centres at mid-length, inertia m l^2/12 about the joint axis. The motors are the
     joints theta1, theta2 of massless rotor links on the base: the model file gives their
     rotor inertia (reflected_inertia) and the elastic coupling K (theta_i - q_i) (springs),
     as Spong's reduced model does (rotor kinetic energy 1/2 J theta_i'^2). -->
<robot name="elastic_arm">
  <link name="base"/>

  <link name="link1">
    <inertial>
      <origin xyz="0.25 0 0" rpy="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0.020833333333333332" iyz="0" izz="0.020833333333333332"/>
    </inertial>
  </link>

  <link name="link2">
    <inertial>
      <origin xyz="0.25 0 0" rpy="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0.020833333333333332" iyz="0" izz="0.020833333333333332"/>
    </inertial>
  </link>

  <link name="rotor1"/>
  <link name="rotor2"/>

  <joint name="q1" type="continuous">
    <parent link="base"/>
    <child link="link1"/>
    <axis xyz="0 -1 0"/>
  </joint>

  <joint name="q2" type="continuous">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
  </joint>

  <joint name="theta1" type="continuous">
    <parent link="base"/>
    <child link="rotor1"/>
    <axis xyz="0 -1 0"/>
  </joint>

  <joint name="theta2" type="continuous">
    <parent link="base"/>
    <child link="rotor2"/>
    <origin xyz="0 0.1 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
  </joint>
</robot>
