<?xml version="1.0"?>
<!-- A link that is a solid box of mass `mass` and sides x, y, z, its centre where the
     block `origin` puts it. -->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:macro name="box_link" params="name mass x y z *origin">
    <link name="${name}">
      <inertial>
        <xacro:insert_block name="origin"/>
        <mass value="${mass}"/>
        <inertia ixx="${mass * (y * y + z * z) / 12}" ixy="0" ixz="0"
                 iyy="${mass * (x * x + z * z) / 12}" iyz="0"
                 izz="${mass * (x * x + y * y) / 12}"/>
      </inertial>
      <collision>
        <xacro:insert_block name="origin"/>
        <geometry><box size="${x} ${y} ${z}"/></geometry>
      </collision>
    </link>
  </xacro:macro>
</robot>
