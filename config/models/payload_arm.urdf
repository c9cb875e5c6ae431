<?xml version="1.0"?>
<!-- A small industrial-style arm (4 revolute joints, 14 kg moving) carrying a payload on a
     rope: a hook block hangs 0.6 m under the tool flange on a two-axis passive pendulum.
     z up. j1 turns the turret about z; j2 (shoulder), j3 (elbow) and j4 (wrist) pitch about
     -y, so a positive angle raises the next link; at zero the arm points along +x. The
     pendulum: swing_a about -y of the tool flange, swing_b about the swung x, massless
     gimbal and rope links; the payload (2 kg) is a point mass at the rope's end. Link
     inertias: boxes and a cylinder of the given masses (about their centres). The joint
     damping is viscous friction of the gears; the motors' rotor inertia is in the model
     file (reflected_inertia). -->
<robot name="payload_arm">
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.1"/>
      <mass value="8"/>
      <inertia ixx="0.053333333333333344" ixy="0" ixz="0" iyy="0.053333333333333344" iyz="0" izz="0.053333333333333344"/>
    </inertial>
  </link>

  <link name="turret">
    <inertial>
      <origin xyz="0 0 0.05"/>
      <mass value="4"/>
      <inertia ixx="0.0175" ixy="0" ixz="0" iyy="0.0175" iyz="0" izz="0.02"/>
    </inertial>
  </link>

  <link name="upper_arm">
    <inertial>
      <origin xyz="0.225 0 0"/>
      <mass value="4.5"/>
      <inertia ixx="0.0048" ixy="0" ixz="0" iyy="0.0783375" iyz="0" izz="0.0783375"/>
    </inertial>
  </link>

  <link name="forearm">
    <inertial>
      <origin xyz="0.175 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="0.0015" ixy="0" ixz="0" iyy="0.02627083333333333" iyz="0" izz="0.02627083333333333"/>
    </inertial>
  </link>

  <link name="tool">
    <inertial>
      <origin xyz="0.05 0 0"/>
      <mass value="1"/>
      <inertia ixx="0.0006" ixy="0" ixz="0" iyy="0.0011333333333333334" iyz="0" izz="0.0011333333333333334"/>
    </inertial>
  </link>

  <link name="gimbal"/>
  <link name="rope"/>

  <link name="payload">
    <inertial>
      <mass value="2"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>

  <joint name="j1" type="revolute">
    <parent link="base_link"/>
    <child link="turret"/>
    <origin xyz="0 0 0.2"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1" upper="3.1" effort="80" velocity="2.5"/>
    <dynamics damping="1.0"/>
  </joint>

  <joint name="j2" type="revolute">
    <parent link="turret"/>
    <child link="upper_arm"/>
    <origin xyz="0 0 0.15"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.5" upper="2.5" effort="120" velocity="2.5"/>
    <dynamics damping="1.0"/>
  </joint>

  <joint name="j3" type="revolute">
    <parent link="upper_arm"/>
    <child link="forearm"/>
    <origin xyz="0.45 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.8" upper="2.8" effort="60" velocity="3"/>
    <dynamics damping="0.5"/>
  </joint>

  <joint name="j4" type="revolute">
    <parent link="forearm"/>
    <child link="tool"/>
    <origin xyz="0.35 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.5" upper="2.5" effort="20" velocity="4"/>
    <dynamics damping="0.1"/>
  </joint>

  <joint name="swing_a" type="continuous">
    <parent link="tool"/>
    <child link="gimbal"/>
    <origin xyz="0.1 0 0"/>
    <axis xyz="0 -1 0"/>
  </joint>

  <joint name="swing_b" type="continuous">
    <parent link="gimbal"/>
    <child link="rope"/>
    <axis xyz="1 0 0"/>
  </joint>

  <joint name="rope_end" type="fixed">
    <parent link="rope"/>
    <child link="payload"/>
    <origin xyz="0 0 -0.6"/>
  </joint>
</robot>
