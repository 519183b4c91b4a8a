<?xml version="1.0"?>
<!--
  The 3-axis arm of Ozguney & Burkan, "Determination of adaptive control parameter
  using fuzzy logic controller": Eq. 11-12 and Table 2 (unloaded arm).

  Table 2 -> URDF:
    I_1 = 0.02 kg m^2  base (turntable) inertia about the vertical axis  -> turntable izz
    m_1 = 5 kg, L_1 = 1 m, l_c1 = 0.5 m, I_2 = 5/12 kg m^2               -> link1
    m_2 = 15 kg, L_2 = 1 m, l_c2 = 0.5 m, I_3 = 15/12 kg m^2             -> link2
  (Table 2 prints the inertias as l_0, l_1, l_2; they are the I_1, I_2, I_3 of Eq. 12.)

  Conventions that make G(q) equal Eq. 12:
    joint1 turns the turntable about the vertical z axis;
    joint2 and joint3 pitch about -y, so q2 is the elevation of link1 above the
    horizontal and q2 + q3 that of link2; gravity is 9.81 m/s^2 along -z.
  Each link is a slender rod along its own x axis: inertia m L^2 / 12 about the two
  axes through its centre of mass normal to the rod, zero about the rod's axis
  (this is what gives the I_2 cos^2 q2 term of M11).
-->
<robot name="arm3">
  <link name="world"/>

  <joint name="joint1" type="revolute">
    <parent link="world"/>
    <child link="turntable"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14159265" upper="3.14159265" effort="500" velocity="5"/>
  </joint>

  <!--
    The turntable: only I_1 = 0.02 about the vertical axis is given by Table 2. Its centre
    of mass is on the axis of joint1, so its mass and its inertia about horizontal axes
    never enter the dynamics (their regressor columns are zero). They are chosen as a thin
    disk of 1 kg (radius 0.2 m: izz = m R^2 / 2 = 0.02, ixx = iyy = izz / 2) so that the
    inertia is physically consistent.
  -->
  <link name="turntable">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.02"/>
    </inertial>
  </link>

  <!-- The shoulder sits on the axis of joint1; its height does not enter the dynamics. -->
  <joint name="joint2" type="revolute">
    <parent link="turntable"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.14159265" upper="3.14159265" effort="500" velocity="5"/>
  </joint>

  <!-- link1: m_1 = 5, L_1 = 1 (the origin of joint3), l_c1 = 0.5, I_2 = m_1 L_1^2 / 12 = 5/12. -->
  <link name="link1">
    <inertial>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="5.0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0.4166666666666667" iyz="0" izz="0.4166666666666667"/>
    </inertial>
  </link>

  <joint name="joint3" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="1.0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.14159265" upper="3.14159265" effort="500" velocity="5"/>
  </joint>

  <!-- link2: m_2 = 15, L_2 = 1 (the tip), l_c2 = 0.5, I_3 = m_2 L_2^2 / 12 = 15/12. -->
  <link name="link2">
    <inertial>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="15.0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="1.25" iyz="0" izz="1.25"/>
    </inertial>
  </link>

  <!-- The tip, where the simulator's payload is carried (a massless frame). -->
  <joint name="tip_joint" type="fixed">
    <parent link="link2"/>
    <child link="tip"/>
    <origin xyz="1.0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tip"/>
</robot>
