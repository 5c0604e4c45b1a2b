<?xml version="1.0"?>
<!--
  Geometry and inertia helpers for the bushing replacement manipulator.
  All lengths in metres, masses in kilograms, inertias in kg m^2.
-->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">

  <!-- Solid box: visual, collision and inertial about the box centre. -->
  <xacro:macro name="box_body" params="size_x size_y size_z mass xyz:='0 0 0' material">
    <visual>
      <origin xyz="${xyz}" rpy="0 0 0"/>
      <geometry><box size="${size_x} ${size_y} ${size_z}"/></geometry>
      <material name="${material}"/>
    </visual>
    <collision>
      <origin xyz="${xyz}" rpy="0 0 0"/>
      <geometry><box size="${size_x} ${size_y} ${size_z}"/></geometry>
    </collision>
  </xacro:macro>

  <!-- Inertial of a solid box of the given mass about its centre. -->
  <xacro:macro name="box_inertial" params="size_x size_y size_z mass xyz:='0 0 0'">
    <inertial>
      <origin xyz="${xyz}" rpy="0 0 0"/>
      <mass value="${mass}"/>
      <inertia ixx="${mass * (size_y**2 + size_z**2) / 12.0}" ixy="0" ixz="0"
               iyy="${mass * (size_x**2 + size_z**2) / 12.0}" iyz="0"
               izz="${mass * (size_x**2 + size_y**2) / 12.0}"/>
    </inertial>
  </xacro:macro>

  <!-- Solid cylinder; rpy turns its z axis into the wanted direction. -->
  <xacro:macro name="cylinder_body" params="radius length xyz:='0 0 0' rpy:='0 0 0' material">
    <visual>
      <origin xyz="${xyz}" rpy="${rpy}"/>
      <geometry><cylinder radius="${radius}" length="${length}"/></geometry>
      <material name="${material}"/>
    </visual>
    <collision>
      <origin xyz="${xyz}" rpy="${rpy}"/>
      <geometry><cylinder radius="${radius}" length="${length}"/></geometry>
    </collision>
  </xacro:macro>

  <!-- Inertial of a solid cylinder (axis along the local z after rpy). -->
  <xacro:macro name="cylinder_inertial" params="radius length mass xyz:='0 0 0' rpy:='0 0 0'">
    <inertial>
      <origin xyz="${xyz}" rpy="${rpy}"/>
      <mass value="${mass}"/>
      <inertia ixx="${mass * (3 * radius**2 + length**2) / 12.0}" ixy="0" ixz="0"
               iyy="${mass * (3 * radius**2 + length**2) / 12.0}" iyz="0"
               izz="${mass * radius**2 / 2.0}"/>
    </inertial>
  </xacro:macro>

  <!-- A joint of the arm; its limits come from xacro arguments NAME_lower, ... -->
  <xacro:macro name="arm_joint" params="name type parent child xyz axis">
    <joint name="${name}" type="${type}">
      <parent link="${parent}"/>
      <child link="${child}"/>
      <origin xyz="${xyz}" rpy="0 0 0"/>
      <axis xyz="${axis}"/>
      <limit lower="$(arg ${name}_lower)" upper="$(arg ${name}_upper)"
             velocity="$(arg ${name}_velocity)" effort="$(arg ${name}_effort)"/>
    </joint>
  </xacro:macro>

  <!-- A fixed frame (no geometry): a massless link on a fixed joint. -->
  <xacro:macro name="fixed_frame" params="name parent xyz rpy:='0 0 0'">
    <joint name="${name}_joint" type="fixed">
      <parent link="${parent}"/>
      <child link="${name}"/>
      <origin xyz="${xyz}" rpy="${rpy}"/>
    </joint>
    <link name="${name}"/>
  </xacro:macro>

  <!-- A balance leg (outrigger) of the chassis, reaching the floor. -->
  <xacro:macro name="balance_leg" params="name x y length">
    <link name="${name}">
      <xacro:cylinder_body radius="0.09" length="${length}" xyz="0 0 ${-length / 2}" material="steel_dark"/>
      <xacro:cylinder_inertial radius="0.09" length="${length}" mass="80" xyz="0 0 ${-length / 2}"/>
    </link>
    <joint name="${name}_mount" type="fixed">
      <parent link="base_link"/>
      <child link="${name}"/>
      <origin xyz="${x} ${y} 0" rpy="0 0 0"/>
    </joint>
  </xacro:macro>

</robot>
