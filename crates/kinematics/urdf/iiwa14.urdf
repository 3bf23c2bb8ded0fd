<?xml version="1.0"?>
<!--
  KUKA LBR iiwa 14 R820: kinematic model (no meshes, no inertia).
  Joint origins, axes, position/velocity/effort limits and the flange frame with its name are
  Drake's, with the digits Drake prints (RobotLocomotion/drake, commit 007f5fc9,
  manipulation/models/iiwa_description/urdf/iiwa14_no_collision.urdf); acceleration limits are
  Drake's drake:acceleration, written as URDF 1.2's acceleration attribute (hence
  version="1.2": parsers of URDF 1.0 ignore it). Drake's root link "base" and its fixed
  iiwa_base_joint (identity) are left out: the chain starts at iiwa_link_0.
  iiwa_link_ee_kuka is the media flange, 0.045 m beyond iiwa_link_7 and oriented as it (rpy
  pi pi pi is the identity); at q = 0 it is at (0, 0, 1.306) m. robots::iiwa14() ends here.
  IFL-CAMP/iiwa_stack calls this frame iiwa_link_ee. Drake's iiwa_link_ee (its tool0_joint) is
  the same point rotated by Ry(-pi/2) (x axis along the flange's z); it is left out so that the
  file stays one serial chain (tools such as k's SerialChain::new_unchecked take the last link).
  Written for the kinematics crate from Drake's file; docs/kinematics.md has the table.
-->
<robot name="iiwa14" version="1.2">
  <link name="iiwa_link_0"/>
  <link name="iiwa_link_1"/>
  <link name="iiwa_link_2"/>
  <link name="iiwa_link_3"/>
  <link name="iiwa_link_4"/>
  <link name="iiwa_link_5"/>
  <link name="iiwa_link_6"/>
  <link name="iiwa_link_7"/>
  <link name="iiwa_link_ee_kuka"/>
  <joint name="iiwa_joint_1" type="revolute">
    <parent link="iiwa_link_0"/>
    <child link="iiwa_link_1"/>
    <origin xyz="0 0 0.1575" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.96705972839" upper="2.96705972839" effort="320" velocity="1.4835298641951802" acceleration="8.57"/>
  </joint>
  <joint name="iiwa_joint_2" type="revolute">
    <parent link="iiwa_link_1"/>
    <child link="iiwa_link_2"/>
    <origin xyz="0 0 0.2025" rpy="1.570796326794897 0 3.141592653589793"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.09439510239" upper="2.09439510239" effort="320" velocity="1.4835298641951802" acceleration="8.57"/>
  </joint>
  <joint name="iiwa_joint_3" type="revolute">
    <parent link="iiwa_link_2"/>
    <child link="iiwa_link_3"/>
    <origin xyz="0 0.2045 0" rpy="1.570796326794897 0 3.141592653589793"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.96705972839" upper="2.96705972839" effort="176" velocity="1.7453292519943295" acceleration="8.74"/>
  </joint>
  <joint name="iiwa_joint_4" type="revolute">
    <parent link="iiwa_link_3"/>
    <child link="iiwa_link_4"/>
    <origin xyz="0 0 0.2155" rpy="1.570796326794897 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.09439510239" upper="2.09439510239" effort="176" velocity="1.3089969389957472" acceleration="11.36"/>
  </joint>
  <joint name="iiwa_joint_5" type="revolute">
    <parent link="iiwa_link_4"/>
    <child link="iiwa_link_5"/>
    <origin xyz="0 0.1845 0" rpy="-1.570796326794897 3.141592653589793 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.96705972839" upper="2.96705972839" effort="110" velocity="2.2689280275926285" acceleration="12.23"/>
  </joint>
  <joint name="iiwa_joint_6" type="revolute">
    <parent link="iiwa_link_5"/>
    <child link="iiwa_link_6"/>
    <origin xyz="0 0 0.2155" rpy="1.570796326794897 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.09439510239" upper="2.09439510239" effort="40" velocity="2.356194490192345" acceleration="15.72"/>
  </joint>
  <joint name="iiwa_joint_7" type="revolute">
    <parent link="iiwa_link_6"/>
    <child link="iiwa_link_7"/>
    <origin xyz="0 0.081 0" rpy="-1.570796326794897 3.141592653589793 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.05432619099" upper="3.05432619099" effort="40" velocity="2.356194490192345" acceleration="15.72"/>
  </joint>
  <joint name="iiwa_joint_ee" type="fixed">
    <parent link="iiwa_link_7"/>
    <child link="iiwa_link_ee_kuka"/>
    <origin xyz="0 0 0.045" rpy="3.141592653589793 3.141592653589793 3.141592653589793"/>
  </joint>
</robot>
