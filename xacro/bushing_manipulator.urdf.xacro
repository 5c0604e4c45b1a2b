<?xml version="1.0"?>
<!--
  Replacement manipulator for the UHV converter-transformer valve-side bushing.

  Reference: "Parameter Calibration on Replacement Manipulator for UHV Valve-Side
  Bushing Based on Spinor Theory", Sec. 3-4, with the corrections of docs/errata.md.

  Frames (REP-103): base_link is the paper's base frame S, on the chassis deck;
  x across the machine (2.75 m wide), y along it (6.8 m long, the boom points +y
  at zero), z up. At q = 0 every joint frame is aligned with S and sits on its
  joint axis at the paper's points q_i (Eq. 11), so the screw axes of the
  product-of-exponentials model can be read off the Pinocchio model.

  Every dimension (metres) and every joint limit (m, rad, m/s, rad/s, N, N m)
  is a xacro argument. The defaults equal bushing_pin.dimensions (a test checks
  it); the CLI `bushing-pin urdf` (option set NAME=VALUE) overrides them.
-->
<robot name="bushing_replacement_manipulator" xmlns:xacro="http://www.ros.org/wiki/xacro"
       xmlns:bushing_pin="https://bushing-pin.invalid/urdf/equipment">

  <xacro:include filename="macros.xacro"/>

  <!--
    Link dimensions of the paper, Sec. 4.1 (metres):
    h1 joint-2/3/4 axis point above S; h5 luffing axis above the turntable point;
    d5 luffing axis behind the turntable axis (-y); d6 luffing axis to the boom
    head (+y); a7 hook-distance boom beside the luffing boom (-x); d7 boom head
    to the lower hook (-y).
  -->
  <xacro:arg name="h1" default="0.12"/>
  <xacro:arg name="h5" default="1.6"/>
  <xacro:arg name="d5" default="0.45"/>
  <xacro:arg name="d6" default="2.3"/>
  <xacro:arg name="a7" default="0.7"/>
  <xacro:arg name="d7" default="1.5"/>

  <!--
    Joint limits (SI). Chosen for the 6.8 m x 2.75 m x 3.0 m machine of Sec. 3.1
    so that the Table 1 bushing is reachable from the closed state:
    - longitudinal_slide: 2.5 m of travel on the 6.8 m chassis; slow hydraulic
      positioning speed 0.05 m/s; 20 kN drive force.
    - horizontal_slide: 2.0 m of travel across the 2.75 m chassis, towards the
      bushing side (the balance legs keep the centre of gravity inside).
    - vertical_lift: two-stage lifting cylinder (Sec. 6), 1.2 m stroke, lifts
      the upper structure plus 25.5 kN of factored payload: 100 kN.
    - turntable: slewing ring, +-170 deg (hoses), 0.05 rad/s, 50 kN m (angles in rad, exact).
    - luffing: luffing cylinder, -10 deg .. +60 deg, 0.03 rad/s; 25.5 kN at
      up to ~5 m plus the boom's own weight: 300 kN m.
    - boom_translation: luffing boom translation cylinder, 2.0 m stroke inside
      the 2.3 m boom, 0.1 m/s, 50 kN.
    - hook_telescope: hook-distance telescope, hook spacing d7 + theta7 from
      1.5 m to 2.7 m (hoisting-hole spacing), 0.05 m/s, 30 kN.
  -->
  <xacro:arg name="longitudinal_slide_lower" default="-1.0"/>
  <xacro:arg name="longitudinal_slide_upper" default="1.5"/>
  <xacro:arg name="longitudinal_slide_velocity" default="0.05"/>
  <xacro:arg name="longitudinal_slide_effort" default="20000.0"/>
  <xacro:arg name="horizontal_slide_lower" default="-0.25"/>
  <xacro:arg name="horizontal_slide_upper" default="1.75"/>
  <xacro:arg name="horizontal_slide_velocity" default="0.05"/>
  <xacro:arg name="horizontal_slide_effort" default="20000.0"/>
  <xacro:arg name="vertical_lift_lower" default="0.0"/>
  <xacro:arg name="vertical_lift_upper" default="1.2"/>
  <xacro:arg name="vertical_lift_velocity" default="0.05"/>
  <xacro:arg name="vertical_lift_effort" default="100000.0"/>
  <xacro:arg name="turntable_lower" default="-2.9670597283903604"/>
  <xacro:arg name="turntable_upper" default="2.9670597283903604"/>
  <xacro:arg name="turntable_velocity" default="0.05"/>
  <xacro:arg name="turntable_effort" default="50000.0"/>
  <xacro:arg name="luffing_lower" default="-0.17453292519943295"/>
  <xacro:arg name="luffing_upper" default="1.0471975511965976"/>
  <xacro:arg name="luffing_velocity" default="0.03"/>
  <xacro:arg name="luffing_effort" default="300000.0"/>
  <xacro:arg name="boom_translation_lower" default="0.0"/>
  <xacro:arg name="boom_translation_upper" default="2.0"/>
  <xacro:arg name="boom_translation_velocity" default="0.1"/>
  <xacro:arg name="boom_translation_effort" default="50000.0"/>
  <xacro:arg name="hook_telescope_lower" default="0.0"/>
  <xacro:arg name="hook_telescope_upper" default="1.2"/>
  <xacro:arg name="hook_telescope_velocity" default="0.05"/>
  <xacro:arg name="hook_telescope_effort" default="30000.0"/>

  <!--
    Supports (metres; bushing_pin.dimensions.Supports): four balance legs 12 with square pads on
    the floor (propped up during operation, Sec. 3.2) and four wheels (the support when the legs
    are retracted). Legs and wheels sit symmetrically about the chassis centre; the paper gives
    no numbers: leg axes 0.12 m inside the chassis corners, 0.45 m pads, 0.25 m wheels on a
    2.2 m x 4.6 m track x wheelbase. Frames `*_pad` (pad contact centre) and
    `*_wheel_contact` lie on the floor.
  -->
  <xacro:arg name="leg_track" default="2.51"/>
  <xacro:arg name="leg_base" default="6.56"/>
  <xacro:arg name="pad_size" default="0.45"/>
  <xacro:arg name="pad_thickness" default="0.05"/>
  <xacro:arg name="wheel_track" default="2.2"/>
  <xacro:arg name="wheel_base" default="4.6"/>
  <xacro:arg name="wheel_radius" default="0.25"/>
  <xacro:arg name="wheel_width" default="0.2"/>
  <xacro:arg name="tyre_contact_length" default="0.1"/>

  <!--
    Hydraulics (bushing_pin.dimensions.Hydraulics): the luffing cylinder's pins (m) - base pin on
    the mast ahead of / below the luffing axis (turntable axes), rod-end pin along / below the
    boom (luffing-boom axes) - and, per joint, cylinder bore and rod diameter (m) and how many
    cylinders share the load; rated pressure (Pa). Written to the bushing_pin:equipment block
    (read back by bushing_pin.equipment) and to the ros2_control block at the end.
  -->
  <xacro:arg name="pressure_rating" default="25000000.0"/>
  <xacro:arg name="luffing_base_y" default="0.2"/>
  <xacro:arg name="luffing_base_z" default="-0.6"/>
  <xacro:arg name="luffing_rod_end_y" default="1.8"/>
  <xacro:arg name="luffing_rod_end_z" default="-0.2"/>
  <xacro:arg name="longitudinal_slide_bore" default="0.063"/>
  <xacro:arg name="longitudinal_slide_rod" default="0.036"/>
  <xacro:arg name="longitudinal_slide_count" default="1"/>
  <xacro:arg name="horizontal_slide_bore" default="0.063"/>
  <xacro:arg name="horizontal_slide_rod" default="0.036"/>
  <xacro:arg name="horizontal_slide_count" default="1"/>
  <xacro:arg name="vertical_lift_bore" default="0.125"/>
  <xacro:arg name="vertical_lift_rod" default="0.09"/>
  <xacro:arg name="vertical_lift_count" default="1"/>
  <xacro:arg name="luffing_bore" default="0.2"/>
  <xacro:arg name="luffing_rod" default="0.14"/>
  <xacro:arg name="luffing_count" default="1"/>
  <xacro:arg name="boom_translation_bore" default="0.1"/>
  <xacro:arg name="boom_translation_rod" default="0.07"/>
  <xacro:arg name="boom_translation_count" default="1"/>
  <xacro:arg name="hook_telescope_bore" default="0.063"/>
  <xacro:arg name="hook_telescope_rod" default="0.045"/>
  <xacro:arg name="hook_telescope_count" default="2"/>

  <xacro:property name="h1" value="$(arg h1)"/>
  <xacro:property name="h5" value="$(arg h5)"/>
  <xacro:property name="d5" value="$(arg d5)"/>
  <xacro:property name="d6" value="$(arg d6)"/>
  <xacro:property name="a7" value="$(arg a7)"/>
  <xacro:property name="d7" value="$(arg d7)"/>

  <!-- Body sizes (m), drawn after Fig. 3; they carry no kinematics.
       deck_height: the deck (frame S) above the valve-hall floor. Masses (kg) of the
       chassis, legs, pads and wheels make a machine of 15.0 t. -->
  <xacro:property name="deck_height" value="0.85"/>
  <xacro:property name="chassis_x" value="2.75"/>
  <xacro:property name="chassis_y" value="6.8"/>
  <xacro:property name="chassis_cx" value="0.375"/>
  <xacro:property name="chassis_cy" value="0.4"/>
  <xacro:property name="boom_section" value="0.40"/>

  <material name="chassis_yellow"><color rgba="0.95 0.75 0.10 1"/></material>
  <material name="steel_dark"><color rgba="0.25 0.25 0.28 1"/></material>
  <material name="steel_light"><color rgba="0.65 0.67 0.70 1"/></material>
  <material name="boom_orange"><color rgba="0.95 0.45 0.08 1"/></material>
  <material name="hook_red"><color rgba="0.80 0.08 0.08 1"/></material>
  <material name="scanner_blue"><color rgba="0.10 0.35 0.90 1"/></material>

  <!-- 1 mobile chassis with the longitudinal sliding groove 2 (base frame S). -->
  <link name="base_link">
    <xacro:box_body size_x="${chassis_x}" size_y="${chassis_y}" size_z="0.60" mass="8230"
                    xyz="${chassis_cx} ${chassis_cy} -0.30" material="chassis_yellow"/>
    <xacro:box_inertial size_x="${chassis_x}" size_y="${chassis_y}" size_z="0.60" mass="8230"
                        xyz="${chassis_cx} ${chassis_cy} -0.30"/>
    <visual>  <!-- longitudinal sliding groove rails -->
      <origin xyz="${chassis_cx} 0.25 0.015" rpy="0 0 0"/>
      <geometry><box size="2.2 4.6 0.03"/></geometry>
      <material name="steel_dark"/>
    </visual>
  </link>
  <xacro:fixed_frame name="ground" parent="base_link" xyz="0 0 ${-deck_height}"/>

  <!-- 12 balance legs at the chassis corners, deployed: jacks through the chassis frame down to
       their pads on the floor. -->
  <xacro:property name="leg_x" value="${$(arg leg_track) / 2}"/>
  <xacro:property name="leg_y" value="${$(arg leg_base) / 2}"/>
  <xacro:balance_leg name="balance_leg_front_left" x="${chassis_cx - leg_x}" y="${chassis_cy + leg_y}"
                     deck_height="${deck_height}"/>
  <xacro:balance_leg name="balance_leg_front_right" x="${chassis_cx + leg_x}" y="${chassis_cy + leg_y}"
                     deck_height="${deck_height}"/>
  <xacro:balance_leg name="balance_leg_rear_left" x="${chassis_cx - leg_x}" y="${chassis_cy - leg_y}"
                     deck_height="${deck_height}"/>
  <xacro:balance_leg name="balance_leg_rear_right" x="${chassis_cx + leg_x}" y="${chassis_cy - leg_y}"
                     deck_height="${deck_height}"/>

  <!-- Wheels of the mobile chassis, on the floor (the supports when the legs are retracted). -->
  <xacro:property name="wheel_x" value="${$(arg wheel_track) / 2}"/>
  <xacro:property name="wheel_y" value="${$(arg wheel_base) / 2}"/>
  <xacro:wheel name="front_left_wheel" x="${chassis_cx - wheel_x}" y="${chassis_cy + wheel_y}"
               deck_height="${deck_height}"/>
  <xacro:wheel name="front_right_wheel" x="${chassis_cx + wheel_x}" y="${chassis_cy + wheel_y}"
               deck_height="${deck_height}"/>
  <xacro:wheel name="rear_left_wheel" x="${chassis_cx - wheel_x}" y="${chassis_cy - wheel_y}"
               deck_height="${deck_height}"/>
  <xacro:wheel name="rear_right_wheel" x="${chassis_cx + wheel_x}" y="${chassis_cy - wheel_y}"
               deck_height="${deck_height}"/>

  <!-- Joint 1: longitudinal sliding groove, prismatic +y through S. -->
  <xacro:arm_joint name="longitudinal_slide" type="prismatic" parent="base_link"
                   child="longitudinal_carriage" xyz="0 0 0" axis="0 1 0"/>
  <!-- Carriage on groove 2; it carries the horizontal sliding groove 4. -->
  <link name="longitudinal_carriage">
    <xacro:box_body size_x="${chassis_x - 0.1}" size_y="1.2" size_z="${h1}" mass="800"
                    xyz="${chassis_cx} 0 ${h1 / 2}" material="steel_light"/>
    <xacro:box_inertial size_x="${chassis_x - 0.1}" size_y="1.2" size_z="${h1}" mass="800"
                        xyz="${chassis_cx} 0 ${h1 / 2}"/>
  </link>

  <!-- Joint 2: horizontal sliding groove, prismatic +x through (0, 0, h1). -->
  <xacro:arm_joint name="horizontal_slide" type="prismatic" parent="longitudinal_carriage"
                   child="horizontal_carriage" xyz="0 0 ${h1}" axis="1 0 0"/>
  <!-- Carriage on groove 4 with the outer sleeve of the vertical support 3. -->
  <link name="horizontal_carriage">
    <xacro:box_body size_x="1.0" size_y="1.0" size_z="0.08" mass="300"
                    xyz="0 0 0.04" material="steel_light"/>
    <xacro:box_body size_x="0.8" size_y="0.8" size_z="0.40" mass="300"
                    xyz="0 0 0.28" material="chassis_yellow"/>
    <xacro:box_inertial size_x="1.0" size_y="1.0" size_z="0.48" mass="600" xyz="0 0 0.24"/>
  </link>

  <!-- Joint 3: vertical telescopic support frame, prismatic +z. -->
  <xacro:arm_joint name="vertical_lift" type="prismatic" parent="horizontal_carriage"
                   child="lift_frame" xyz="0 0 0" axis="0 0 1"/>
  <!-- Inner stage of the vertical support with its top plate. -->
  <link name="lift_frame">
    <xacro:box_body size_x="0.6" size_y="0.6" size_z="0.40" mass="350"
                    xyz="0 0 0.30" material="steel_light"/>
    <xacro:box_body size_x="0.9" size_y="0.9" size_z="0.06" mass="150"
                    xyz="0 0 0.53" material="chassis_yellow"/>
    <xacro:box_inertial size_x="0.9" size_y="0.9" size_z="0.46" mass="500" xyz="0 0 0.33"/>
  </link>

  <!-- Joint 4: rotating turntable 5, revolute z through (0, 0, h1). -->
  <xacro:arm_joint name="turntable" type="revolute" parent="lift_frame"
                   child="turntable" xyz="0 0 0" axis="0 0 1"/>
  <!-- Turntable 5 with the luffing boom chassis 6 (mast up to the luffing pivot). The slewing
       ring radius 0.45 m lets the equalising cap clear it during the extraction (54 mm). -->
  <link name="turntable">
    <xacro:cylinder_body radius="0.45" length="0.12" xyz="0 0 0.62" material="steel_dark"/>
    <xacro:box_body size_x="0.45" size_y="0.45" size_z="${h5 - 0.68 - 0.22}" mass="900"
                    xyz="0 ${-d5} ${(0.68 + h5 - 0.22) / 2}" material="chassis_yellow"/>
    <xacro:box_inertial size_x="0.6" size_y="${d5 + 0.6}" size_z="${h5 - 0.56}" mass="1500"
                        xyz="0 ${-d5 / 2} ${(0.56 + h5) / 2}"/>
  </link>

  <!-- Joint 5: luffing boom 11, revolute x through (0, -d5, h1 + h5). -->
  <xacro:arm_joint name="luffing" type="revolute" parent="turntable"
                   child="luffing_boom" xyz="0 ${-d5} ${h5}" axis="1 0 0"/>
  <link name="luffing_boom">
    <xacro:box_body size_x="${boom_section}" size_y="${d6 + 0.45}" size_z="${boom_section}" mass="1200"
                    xyz="0 ${(d6 - 0.45) / 2} 0" material="boom_orange"/>
    <xacro:box_inertial size_x="${boom_section}" size_y="${d6 + 0.45}" size_z="${boom_section}" mass="1200"
                        xyz="0 ${(d6 - 0.45) / 2} 0"/>
  </link>

  <!-- Joint 6: luffing boom translation cylinder 7, prismatic +y; frame at q6. -->
  <xacro:arm_joint name="boom_translation" type="prismatic" parent="luffing_boom"
                   child="boom_translation_cylinder" xyz="0 ${d6} 0" axis="0 1 0"/>
  <!-- Inner cylinder 7, boom head, cross arm and hook-distance telescopic boom 10. -->
  <link name="boom_translation_cylinder">
    <xacro:cylinder_body radius="0.13" length="2.1" xyz="0 -1.05 0" rpy="${pi / 2} 0 0"
                         material="steel_light"/>
    <xacro:box_body size_x="0.45" size_y="0.30" size_z="0.45" mass="150"
                    xyz="0 0.15 0" material="boom_orange"/>
    <xacro:box_body size_x="${a7}" size_y="0.25" size_z="0.25" mass="100"
                    xyz="${-a7 / 2} 0.15 0" material="boom_orange"/>
    <xacro:box_body size_x="0.25" size_y="${d7 + 0.30}" size_z="0.30" mass="500"
                    xyz="${-a7} ${-d7 / 2} 0" material="boom_orange"/>
    <xacro:box_body size_x="0.12" size_y="0.12" size_z="0.30" mass="40"
                    xyz="${-a7} 0 -0.30" material="hook_red"/>  <!-- upper hook 8 -->
    <xacro:box_body size_x="0.12" size_y="0.12" size_z="0.10" mass="5"
                    xyz="${-a7} 0.25 -0.20" material="scanner_blue"/>  <!-- upper scanner 9 -->
    <xacro:box_inertial size_x="${a7 + 0.3}" size_y="${d7 + 2.4}" size_z="0.45" mass="900"
                        xyz="${-a7 / 2} ${-d7 / 2} 0"/>
  </link>

  <!-- Joint 7: hook-distance telescopic boom 10, prismatic -y; frame at q7. -->
  <xacro:arm_joint name="hook_telescope" type="prismatic" parent="boom_translation_cylinder"
                   child="hook_telescope_rod" xyz="${-a7} ${-d7} 0" axis="0 -1 0"/>
  <!-- Secondary cylinder with the lower hook 14 and the lower scanner 13. -->
  <link name="hook_telescope_rod">
    <xacro:cylinder_body radius="0.08" length="1.3" xyz="0 0.60 0" rpy="${pi / 2} 0 0"
                         material="steel_light"/>
    <xacro:box_body size_x="0.12" size_y="0.12" size_z="0.30" mass="40"
                    xyz="0 0 -0.30" material="hook_red"/>  <!-- lower hook 14 -->
    <xacro:box_body size_x="0.12" size_y="0.12" size_z="0.10" mass="5"
                    xyz="0 -0.25 -0.20" material="scanner_blue"/>  <!-- lower scanner 13 -->
    <xacro:cylinder_inertial radius="0.1" length="1.3" mass="150" xyz="0 0.60 0" rpy="${pi / 2} 0 0"/>
  </link>

  <!--
    Tool and sensor frames. hook_tcp is the rope mouth of the lower hook, the
    paper's tool frame T: at q = 0 it is at (-a7, -d5 + d6 - d7, h1 + h5) with
    the orientation of S (Eq. 8). upper_hook is the rope mouth of the upper
    hook, d7 + theta7 ahead of hook_tcp along the boom. The scanners look along
    their +z (down at q = 0); their laser fan is their x-z plane, across the
    boom, and the boom's travel sweeps it along their y.
  -->
  <xacro:fixed_frame name="hook_tcp" parent="hook_telescope_rod" xyz="0 0 0"/>
  <xacro:fixed_frame name="upper_hook" parent="boom_translation_cylinder" xyz="${-a7} 0 0"/>
  <xacro:fixed_frame name="lower_scanner" parent="hook_telescope_rod" xyz="0 -0.25 -0.25"
                     rpy="${pi} 0 0"/>
  <xacro:fixed_frame name="upper_scanner" parent="boom_translation_cylinder" xyz="${-a7} 0.25 -0.25"
                     rpy="${pi} 0 0"/>

  <!-- Pins of the luffing cylinder: base on the mast (turntable), rod end under the boom. -->
  <xacro:fixed_frame name="luffing_cylinder_base" parent="turntable"
                     xyz="0 ${-d5 + $(arg luffing_base_y)} ${h5 + $(arg luffing_base_z)}"/>
  <xacro:fixed_frame name="luffing_cylinder_rod_end" parent="luffing_boom"
                     xyz="0 $(arg luffing_rod_end_y) $(arg luffing_rod_end_z)"/>

  <!--
    Equipment the geometry cannot hold, for bushing-pin (bushing_pin.equipment reads it back; URDF
    parsers ignore it): the supports (m: leg and wheel layout, pad size, tyre width and contact
    length), the rated pressure (Pa) and per joint the hydraulic cylinders (bore, rod diameter in m;
    count). The statics take them from here, never from defaults.
  -->
  <bushing_pin:equipment version="1">
    <bushing_pin:supports leg_track="$(arg leg_track)"
                          leg_base="$(arg leg_base)"
                          pad_size="$(arg pad_size)"
                          pad_thickness="$(arg pad_thickness)"
                          wheel_track="$(arg wheel_track)"
                          wheel_base="$(arg wheel_base)"
                          wheel_radius="$(arg wheel_radius)"
                          wheel_width="$(arg wheel_width)"
                          tyre_contact_length="$(arg tyre_contact_length)"/>
    <bushing_pin:hydraulics pressure_rating="$(arg pressure_rating)">
      <bushing_pin:cylinder joint="longitudinal_slide" bore="$(arg longitudinal_slide_bore)" rod="$(arg longitudinal_slide_rod)"
                            count="$(arg longitudinal_slide_count)"/>
      <bushing_pin:cylinder joint="horizontal_slide" bore="$(arg horizontal_slide_bore)" rod="$(arg horizontal_slide_rod)"
                            count="$(arg horizontal_slide_count)"/>
      <bushing_pin:cylinder joint="vertical_lift" bore="$(arg vertical_lift_bore)" rod="$(arg vertical_lift_rod)"
                            count="$(arg vertical_lift_count)"/>
      <bushing_pin:cylinder joint="luffing" bore="$(arg luffing_bore)" rod="$(arg luffing_rod)"
                            count="$(arg luffing_count)"/>
      <bushing_pin:cylinder joint="boom_translation" bore="$(arg boom_translation_bore)" rod="$(arg boom_translation_rod)"
                            count="$(arg boom_translation_count)"/>
      <bushing_pin:cylinder joint="hook_telescope" bore="$(arg hook_telescope_bore)" rod="$(arg hook_telescope_rod)"
                            count="$(arg hook_telescope_count)"/>
    </bushing_pin:hydraulics>
  </bushing_pin:equipment>

  <!--
    Actuators for ros2_control users: effort-driven joints; hydraulic cylinder bore and rod
    diameter (m) and count per joint, rated pressure (Pa). The turntable has a slewing drive.
  -->
  <ros2_control name="hydraulics" type="system">
    <hardware>
      <plugin>mock_components/GenericSystem</plugin>
      <param name="pressure_rating">$(arg pressure_rating)</param>
    </hardware>
    <xacro:hydraulic_joint name="longitudinal_slide"/>
    <xacro:hydraulic_joint name="horizontal_slide"/>
    <xacro:hydraulic_joint name="vertical_lift"/>
    <joint name="turntable">
      <command_interface name="effort"/>
      <state_interface name="position"/>
      <state_interface name="velocity"/>
    </joint>
    <xacro:hydraulic_joint name="luffing"/>
    <xacro:hydraulic_joint name="boom_translation"/>
    <xacro:hydraulic_joint name="hook_telescope"/>
  </ros2_control>

</robot>
