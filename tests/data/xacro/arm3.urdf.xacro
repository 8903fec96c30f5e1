<?xml version="1.0"?>
<!-- A three-joint test arm (revolute, revolute, prismatic) and a tool, in xacro:
     properties, a macro from an included file, a block parameter, a conditional, an
     argument with a default, joint limits from a YAML file. arm3.urdf is the same arm
     written out by hand; tests/model/test_urdf_xacro.py checks that both read the same. -->
<robot name="arm3" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:arg name="tool_mass" default="0.5"/>
  <xacro:arg name="with_tool" default="true"/>
  <xacro:include filename="parts/box_link.xacro"/>
  <xacro:property name="limits" value="${xacro.load_yaml('parts/limits.yaml')}"/>
  <xacro:property name="upper_length" value="0.4"/>

  <link name="base_link"/>

  <xacro:box_link name="link1" mass="2.0" x="0.1" y="0.1" z="${upper_length}">
    <origin xyz="0 0 ${upper_length / 2}" rpy="0 0 0"/>
  </xacro:box_link>
  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="${limits.joint1.lower}" upper="${limits.joint1.upper}" effort="80" velocity="3"/>
  </joint>

  <xacro:box_link name="link2" mass="1.5" x="0.4" y="0.08" z="0.08">
    <origin xyz="0.2 0 0" rpy="0 0 0"/>
  </xacro:box_link>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 ${upper_length}" rpy="${pi / 2} 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="${limits.joint2.lower}" upper="${limits.joint2.upper}" effort="60" velocity="3"/>
  </joint>

  <xacro:box_link name="link3" mass="0.8" x="0.3" y="0.06" z="0.06">
    <origin xyz="0.15 0 0" rpy="0 0 0"/>
  </xacro:box_link>
  <joint name="joint3" type="prismatic">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.4 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="0.2" effort="100" velocity="0.5"/>
  </joint>

  <xacro:if value="$(arg with_tool)">
    <xacro:box_link name="tool" mass="$(arg tool_mass)" x="0.05" y="0.05" z="0.05">
      <origin xyz="0.025 0 0" rpy="0 0 0"/>
    </xacro:box_link>
    <joint name="tool_joint" type="fixed">
      <parent link="link3"/>
      <child link="tool"/>
      <origin xyz="0.3 0 0" rpy="0 0 0"/>
    </joint>
  </xacro:if>
</robot>
