<?xml version="1.0"?>
<!--
  KUKA LBR iiwa 7 R800 with a straight needle / trocar tool: the one robot description of rcm-planner.
  Pinocchio, coal and MuJoCo all load this file; every kinematic number lives here.

  Kinematics: standard DH with a = 0 (KUKA data, as used by the seed code),
    alpha = -90, 90, 90, -90, -90, 90, 0 deg;  d = 0.34, 0, 0.40, 0, 0.40, 0, 0.126 m.
  Each link frame iiwa_link_k has its z axis on joint k; joint k+1 sits at (0, 0, d_k) in it, rotated
  by alpha_k about x, so the URDF chain equals the DH product Rz(q1) Tz(d1) Rx(a1) ... Rz(q7) Tz(d7).
  Limits: position +-170/120/170/120/170/120/175 deg, velocity 98/98/100/130/140/180/180 deg/s,
  torque 176/176/110/110/110/40/40 Nm.

  Collision geometry: every <cylinder> below is read as a CAPSULE of that radius whose cap centres are
  the cylinder's end faces (URDF has no capsule element). Masses and inertias are approximations
  (solid cylinders) used only by the simulator.

  Tool: flange frame iiwa_link_ee; the needle runs 0.519 m along its +z axis to frame needle_tip.
  The tool base is the flange origin. Trocar housing radius 0.06 m up to 0.16 m, then a 4.2 mm shaft.
-->
<robot name="iiwa7_r800_needle">
  <link name="world"/>
  <joint name="world_to_base" type="fixed">
    <parent link="world"/>
    <child link="iiwa_link_0"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>

  <link name="iiwa_link_0">
    <inertial>
      <origin xyz="0 0 0.05"/>
      <mass value="5.0"/>
      <inertia ixx="0.0167" ixy="0" ixz="0" iyy="0.0167" iyz="0" izz="0.025"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.04"/>
      <geometry><cylinder radius="0.10" length="0.08"/></geometry>
    </collision>
  </link>

  <joint name="iiwa_joint_1" type="revolute">
    <parent link="iiwa_link_0"/>
    <child link="iiwa_link_1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.96705972839" upper="2.96705972839" effort="176" velocity="1.71042266695"/>
  </joint>
  <link name="iiwa_link_1">
    <inertial>
      <origin xyz="0 0 0.17"/>
      <mass value="3.45"/>
      <inertia ixx="0.03809" ixy="0" ixz="0" iyy="0.03809" iyz="0" izz="0.00970"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.20"/>
      <geometry><cylinder radius="0.075" length="0.10"/></geometry>
    </collision>
  </link>

  <joint name="iiwa_joint_2" type="revolute">
    <parent link="iiwa_link_1"/>
    <child link="iiwa_link_2"/>
    <origin xyz="0 0 0.34" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.09439510239" upper="2.09439510239" effort="176" velocity="1.71042266695"/>
  </joint>
  <link name="iiwa_link_2">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="3.48"/>
      <inertia ixx="0.00907" ixy="0" ixz="0" iyy="0.00907" iyz="0" izz="0.00979"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0"/>
      <geometry><cylinder radius="0.075" length="0.12"/></geometry>
    </collision>
  </link>

  <joint name="iiwa_joint_3" type="revolute">
    <parent link="iiwa_link_2"/>
    <child link="iiwa_link_3"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.96705972839" upper="2.96705972839" effort="110" velocity="1.74532925199"/>
  </joint>
  <link name="iiwa_link_3">
    <inertial>
      <origin xyz="0 0 0.20"/>
      <mass value="4.06"/>
      <inertia ixx="0.05911" ixy="0" ixz="0" iyy="0.05911" iyz="0" izz="0.00995"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.20"/>
      <geometry><cylinder radius="0.07" length="0.20"/></geometry>
    </collision>
  </link>

  <joint name="iiwa_joint_4" type="revolute">
    <parent link="iiwa_link_3"/>
    <child link="iiwa_link_4"/>
    <origin xyz="0 0 0.40" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.09439510239" upper="2.09439510239" effort="110" velocity="2.26892802759"/>
  </joint>
  <link name="iiwa_link_4">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="3.48"/>
      <inertia ixx="0.00844" ixy="0" ixz="0" iyy="0.00844" iyz="0" izz="0.00853"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.12"/></geometry>
    </collision>
  </link>

  <joint name="iiwa_joint_5" type="revolute">
    <parent link="iiwa_link_4"/>
    <child link="iiwa_link_5"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.96705972839" upper="2.96705972839" effort="110" velocity="2.44346095279"/>
  </joint>
  <link name="iiwa_link_5">
    <inertial>
      <origin xyz="0 0 0.20"/>
      <mass value="2.16"/>
      <inertia ixx="0.03108" ixy="0" ixz="0" iyy="0.03108" iyz="0" izz="0.00456"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.20"/>
      <geometry><cylinder radius="0.065" length="0.20"/></geometry>
    </collision>
  </link>

  <joint name="iiwa_joint_6" type="revolute">
    <parent link="iiwa_link_5"/>
    <child link="iiwa_link_6"/>
    <origin xyz="0 0 0.40" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.09439510239" upper="2.09439510239" effort="40" velocity="3.14159265359"/>
  </joint>
  <link name="iiwa_link_6">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="2.35"/>
      <inertia ixx="0.00444" ixy="0" ixz="0" iyy="0.00444" iyz="0" izz="0.00496"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0"/>
      <geometry><cylinder radius="0.065" length="0.10"/></geometry>
    </collision>
  </link>

  <joint name="iiwa_joint_7" type="revolute">
    <parent link="iiwa_link_6"/>
    <child link="iiwa_link_7"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.05432619099" upper="3.05432619099" effort="40" velocity="3.14159265359"/>
  </joint>
  <link name="iiwa_link_7">
    <inertial>
      <origin xyz="0 0 0.063"/>
      <mass value="0.65"/>
      <inertia ixx="0.00127" ixy="0" ixz="0" iyy="0.00127" iyz="0" izz="0.00081"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.06"/>
      <geometry><cylinder radius="0.05" length="0.08"/></geometry>
    </collision>
  </link>

  <joint name="iiwa_joint_ee" type="fixed">
    <parent link="iiwa_link_7"/>
    <child link="iiwa_link_ee"/>
    <origin xyz="0 0 0.126" rpy="0 0 0"/>
  </joint>
  <link name="iiwa_link_ee"/>

  <joint name="needle_mount" type="fixed">
    <parent link="iiwa_link_ee"/>
    <child link="needle"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="needle">
    <inertial>
      <origin xyz="0 0 0.08"/>
      <mass value="0.25"/>
      <inertia ixx="0.00063" ixy="0" ixz="0" iyy="0.00063" iyz="0" izz="0.00020"/>
    </inertial>
    <!-- trocar housing: capsule r 0.06 from 0 to 0.16 m -->
    <collision name="needle_housing">
      <origin xyz="0 0 0.05"/>
      <geometry><cylinder radius="0.06" length="0.10"/></geometry>
    </collision>
    <!-- shaft: capsule r 4.2 mm from 0.16 m to the tip at 0.519 m -->
    <collision name="needle_shaft">
      <origin xyz="0 0 0.3395"/>
      <geometry><cylinder radius="0.0042" length="0.3506"/></geometry>
    </collision>
  </link>

  <joint name="needle_tip_joint" type="fixed">
    <parent link="needle"/>
    <child link="needle_tip"/>
    <origin xyz="0 0 0.519" rpy="0 0 0"/>
  </joint>
  <link name="needle_tip"/>
</robot>
