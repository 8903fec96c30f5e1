<?xml version="1.0"?>
<!-- A two-link arm, a wrist joint coupled to the elbow, and a two-finger gripper whose
     second finger mimics the first: smcarm's test of mimic joints as coupled joints
     (tests/model/test_mimic.py). Numbers chosen to be generic: oblique axes, rpy
     everywhere, off-diagonal inertias, nonzero mimic offsets. -->
<robot name="mimic_gripper">
  <link name="base"/>
  <link name="link1">
    <inertial><origin xyz="0.02 -0.01 0.15" rpy="0.1 0.2 -0.3"/><mass value="2.1"/>
      <inertia ixx="0.031" iyy="0.027" izz="0.012" ixy="0.001" ixz="-0.002" iyz="0.0015"/></inertial>
  </link>
  <link name="link2">
    <inertial><origin xyz="0.18 0.01 -0.02" rpy="-0.2 0.1 0.4"/><mass value="1.3"/>
      <inertia ixx="0.004" iyy="0.021" izz="0.019" ixy="-0.0007" ixz="0.0003" iyz="0.0002"/></inertial>
  </link>
  <link name="link3">
    <inertial><origin xyz="0.03 0.0 0.04" rpy="0 0.3 0"/><mass value="0.6"/>
      <inertia ixx="0.0016" iyy="0.0014" izz="0.0009" ixy="0.0001" ixz="0" iyz="-0.0001"/></inertial>
  </link>
  <link name="hand">
    <inertial><origin xyz="0 0 0.03"/><mass value="0.4"/>
      <inertia ixx="0.0007" iyy="0.0005" izz="0.0006" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="left_finger">
    <inertial><origin xyz="0.002 0.01 0.025" rpy="0.3 0 0.1"/><mass value="0.05"/>
      <inertia ixx="2.1e-5" iyy="1.9e-5" izz="0.6e-5" ixy="1e-6" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="right_finger">
    <inertial><origin xyz="-0.001 -0.01 0.024" rpy="-0.2 0.1 0"/><mass value="0.07"/>
      <inertia ixx="2.3e-5" iyy="2.0e-5" izz="0.7e-5" ixy="0" ixz="1e-6" iyz="0"/></inertial>
  </link>
  <joint name="shoulder" type="revolute">
    <parent link="base"/><child link="link1"/>
    <origin xyz="0 0 0.1" rpy="0 0 0.2"/><axis xyz="0 0 1"/>
    <limit lower="-2.8" upper="2.8" effort="80" velocity="2.0"/>
  </joint>
  <joint name="elbow" type="revolute">
    <parent link="link1"/><child link="link2"/>
    <origin xyz="0.01 0 0.3" rpy="0.3 -0.1 0.05"/><axis xyz="0 1 0.2"/>
    <limit lower="-1.9" upper="1.9" effort="40" velocity="2.5"/>
  </joint>
  <!-- a wrist driven from the elbow (a belt): q = -0.5 q_elbow + 0.1 -->
  <joint name="wrist" type="revolute">
    <parent link="link2"/><child link="link3"/>
    <origin xyz="0.35 0.02 0" rpy="-0.4 0.2 0.1"/><axis xyz="0.3 0 1"/>
    <limit lower="-0.7" upper="1.2" effort="10" velocity="1.0"/>
    <mimic joint="elbow" multiplier="-0.5" offset="0.1"/>
  </joint>
  <joint name="hand_mount" type="fixed">
    <parent link="link3"/><child link="hand"/>
    <origin xyz="0.05 0 0.06" rpy="0 0.1 0"/>
  </joint>
  <joint name="finger1" type="prismatic">
    <parent link="hand"/><child link="left_finger"/>
    <origin xyz="0 0.01 0.06" rpy="0.05 0 0"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" effort="20" velocity="0.2"/>
  </joint>
  <joint name="finger2" type="prismatic">
    <parent link="hand"/><child link="right_finger"/>
    <origin xyz="0 -0.01 0.06" rpy="-0.05 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.04" effort="20" velocity="0.2"/>
    <mimic joint="finger1" multiplier="1" offset="0.003"/>
  </joint>
</robot>
