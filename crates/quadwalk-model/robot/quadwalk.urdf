<?xml version="1.0"?>
<!--
  quadwalk: the seed robot (a 12-servo quadruped), described once.

  Frames follow ROS REP-103: x forward, y left, z up; SI units (metres, kilograms, radians).
  base_link's origin is the centre of the rectangle of the four coax axes.

  quadwalk-model reads from this file (and only from this file) the robot's geometry and masses:
    body length = 2 * |x| of the {leg}_coax origins     (282 mm)
    body width  = 2 * |y| of the {leg}_coax origins     ( 78 mm)
    coax  = |y| of the {leg}_femur origins              ( 70 mm)
    femur = -z  of the {leg}_tibia origins              (106.5 mm)
    tibia = -z  of the {leg}_foot_joint origins         (136 mm)
    masses: base_link's inertial is the body (at its centre of mass, 20 mm behind the centre);
            each leg link's mass sits at the middle of its segment; the feet have none.
  All four legs must be alike (right legs are mirror images), joint origins are not rotated,
  and joint angle 0 is the zero pose: every leg straight down.

  The <collision> elements are the shapes a physics simulation (quadwalk-physics) uses: the
  body's box, a cylinder along each segment (the tibia's from the knee to the foot sphere's
  centre) and each foot's sphere (12 mm), resting on the foot point: its centre is one radius
  above it, so with the tibia upright the ground touches the foot point, as the core assumes.

  The joint limits below are derived from calibration.toml (the servos' min/max degrees); the
  calibration is what the robot obeys. After changing it, regenerate this file with the
  quadwalk-model tool's export-urdf command (see crates/quadwalk-model/README.md), which writes
  the same tree without these comments.
-->
<robot name="quadwalk">
  <link name="base_link">
    <inertial>
      <origin xyz="-0.02 0 0" rpy="0 0 0"/>
      <mass value="0.63"/>
      <inertia ixx="0.0006767" ixy="0" ixz="0" iyy="0.005175" iyz="0" izz="0.005723"/>
    </inertial>
    <visual name="body">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <box size="0.312 0.108 0.035"/>
      </geometry>
      <material name="body">
        <color rgba="0.3 0.32 0.36 1"/>
      </material>
    </visual>
    <collision name="body">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <box size="0.312 0.108 0.035"/>
      </geometry>
    </collision>
  </link>
  <!-- left front leg (lf) -->
  <link name="lf_coax_link">
    <inertial>
      <origin xyz="0 0.035 0" rpy="0 0 0"/>
      <mass value="0.08"/>
      <inertia ixx="0.00003659" ixy="0" ixz="0" iyy="0.00000784" iyz="0" izz="0.00003659"/>
    </inertial>
    <visual name="coax_servo">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <sphere radius="0.018"/>
      </geometry>
      <material name="joint">
        <color rgba="0.15 0.15 0.15 1"/>
      </material>
    </visual>
    <visual name="coax">
      <origin xyz="0 0.035 0" rpy="1.5707963267948966 0 0"/>
      <geometry>
        <cylinder radius="0.014" length="0.07"/>
      </geometry>
      <material name="coax">
        <color rgba="0.95 0.55 0.1 1"/>
      </material>
    </visual>
    <collision name="coax">
      <origin xyz="0 0.035 0" rpy="1.5707963267948966 0 0"/>
      <geometry>
        <cylinder radius="0.014" length="0.07"/>
      </geometry>
    </collision>
  </link>
  <link name="lf_femur_link">
    <inertial>
      <origin xyz="0 0 -0.05325" rpy="0 0 0"/>
      <mass value="0.09"/>
      <inertia ixx="0.00008831" ixy="0" ixz="0" iyy="0.00008831" iyz="0" izz="0.00000648"/>
    </inertial>
    <visual name="hip">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <sphere radius="0.018"/>
      </geometry>
      <material name="joint">
        <color rgba="0.15 0.15 0.15 1"/>
      </material>
    </visual>
    <visual name="femur">
      <origin xyz="0 0 -0.05325" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.012" length="0.1065"/>
      </geometry>
      <material name="femur">
        <color rgba="0.2 0.45 0.85 1"/>
      </material>
    </visual>
    <collision name="femur">
      <origin xyz="0 0 -0.05325" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.012" length="0.1065"/>
      </geometry>
    </collision>
  </link>
  <link name="lf_tibia_link">
    <inertial>
      <origin xyz="0 0 -0.068" rpy="0 0 0"/>
      <mass value="0.02"/>
      <inertia ixx="0.00003115" ixy="0" ixz="0" iyy="0.00003115" iyz="0" izz="0.00000064"/>
    </inertial>
    <visual name="knee">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <sphere radius="0.015"/>
      </geometry>
      <material name="joint">
        <color rgba="0.15 0.15 0.15 1"/>
      </material>
    </visual>
    <visual name="tibia">
      <origin xyz="0 0 -0.068" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.008" length="0.136"/>
      </geometry>
      <material name="tibia">
        <color rgba="0.85 0.85 0.85 1"/>
      </material>
    </visual>
    <collision name="tibia">
      <origin xyz="0 0 -0.062" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.008" length="0.124"/>
      </geometry>
    </collision>
  </link>
  <link name="lf_foot">
    <visual name="foot">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <sphere radius="0.012"/>
      </geometry>
      <material name="foot">
        <color rgba="0.05 0.05 0.05 1"/>
      </material>
    </visual>
    <collision name="foot">
      <origin xyz="0 0 0.012" rpy="0 0 0"/>
      <geometry>
        <sphere radius="0.012"/>
      </geometry>
    </collision>
  </link>
  <!-- right front leg (rf) -->
  <link name="rf_coax_link">
    <inertial>
      <origin xyz="0 -0.035 0" rpy="0 0 0"/>
      <mass value="0.08"/>
      <inertia ixx="0.00003659" ixy="0" ixz="0" iyy="0.00000784" iyz="0" izz="0.00003659"/>
    </inertial>
    <visual name="coax_servo">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <sphere radius="0.018"/>
      </geometry>
      <material name="joint">
        <color rgba="0.15 0.15 0.15 1"/>
      </material>
    </visual>
    <visual name="coax">
      <origin xyz="0 -0.035 0" rpy="1.5707963267948966 0 0"/>
      <geometry>
        <cylinder radius="0.014" length="0.07"/>
      </geometry>
      <material name="coax">
        <color rgba="0.95 0.55 0.1 1"/>
      </material>
    </visual>
    <collision name="coax">
      <origin xyz="0 -0.035 0" rpy="1.5707963267948966 0 0"/>
      <geometry>
        <cylinder radius="0.014" length="0.07"/>
      </geometry>
    </collision>
  </link>
  <link name="rf_femur_link">
    <inertial>
      <origin xyz="0 0 -0.05325" rpy="0 0 0"/>
      <mass value="0.09"/>
      <inertia ixx="0.00008831" ixy="0" ixz="0" iyy="0.00008831" iyz="0" izz="0.00000648"/>
    </inertial>
    <visual name="hip">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <sphere radius="0.018"/>
      </geometry>
      <material name="joint">
        <color rgba="0.15 0.15 0.15 1"/>
      </material>
    </visual>
    <visual name="femur">
      <origin xyz="0 0 -0.05325" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.012" length="0.1065"/>
      </geometry>
      <material name="femur">
        <color rgba="0.2 0.45 0.85 1"/>
      </material>
    </visual>
    <collision name="femur">
      <origin xyz="0 0 -0.05325" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.012" length="0.1065"/>
      </geometry>
    </collision>
  </link>
  <link name="rf_tibia_link">
    <inertial>
      <origin xyz="0 0 -0.068" rpy="0 0 0"/>
      <mass value="0.02"/>
      <inertia ixx="0.00003115" ixy="0" ixz="0" iyy="0.00003115" iyz="0" izz="0.00000064"/>
    </inertial>
    <visual name="knee">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <sphere radius="0.015"/>
      </geometry>
      <material name="joint">
        <color rgba="0.15 0.15 0.15 1"/>
      </material>
    </visual>
    <visual name="tibia">
      <origin xyz="0 0 -0.068" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.008" length="0.136"/>
      </geometry>
      <material name="tibia">
        <color rgba="0.85 0.85 0.85 1"/>
      </material>
    </visual>
    <collision name="tibia">
      <origin xyz="0 0 -0.062" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.008" length="0.124"/>
      </geometry>
    </collision>
  </link>
  <link name="rf_foot">
    <visual name="foot">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <sphere radius="0.012"/>
      </geometry>
      <material name="foot">
        <color rgba="0.05 0.05 0.05 1"/>
      </material>
    </visual>
    <collision name="foot">
      <origin xyz="0 0 0.012" rpy="0 0 0"/>
      <geometry>
        <sphere radius="0.012"/>
      </geometry>
    </collision>
  </link>
  <!-- left rear leg (lr) -->
  <link name="lr_coax_link">
    <inertial>
      <origin xyz="0 0.035 0" rpy="0 0 0"/>
      <mass value="0.08"/>
      <inertia ixx="0.00003659" ixy="0" ixz="0" iyy="0.00000784" iyz="0" izz="0.00003659"/>
    </inertial>
    <visual name="coax_servo">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <sphere radius="0.018"/>
      </geometry>
      <material name="joint">
        <color rgba="0.15 0.15 0.15 1"/>
      </material>
    </visual>
    <visual name="coax">
      <origin xyz="0 0.035 0" rpy="1.5707963267948966 0 0"/>
      <geometry>
        <cylinder radius="0.014" length="0.07"/>
      </geometry>
      <material name="coax">
        <color rgba="0.95 0.55 0.1 1"/>
      </material>
    </visual>
    <collision name="coax">
      <origin xyz="0 0.035 0" rpy="1.5707963267948966 0 0"/>
      <geometry>
        <cylinder radius="0.014" length="0.07"/>
      </geometry>
    </collision>
  </link>
  <link name="lr_femur_link">
    <inertial>
      <origin xyz="0 0 -0.05325" rpy="0 0 0"/>
      <mass value="0.09"/>
      <inertia ixx="0.00008831" ixy="0" ixz="0" iyy="0.00008831" iyz="0" izz="0.00000648"/>
    </inertial>
    <visual name="hip">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <sphere radius="0.018"/>
      </geometry>
      <material name="joint">
        <color rgba="0.15 0.15 0.15 1"/>
      </material>
    </visual>
    <visual name="femur">
      <origin xyz="0 0 -0.05325" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.012" length="0.1065"/>
      </geometry>
      <material name="femur">
        <color rgba="0.2 0.45 0.85 1"/>
      </material>
    </visual>
    <collision name="femur">
      <origin xyz="0 0 -0.05325" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.012" length="0.1065"/>
      </geometry>
    </collision>
  </link>
  <link name="lr_tibia_link">
    <inertial>
      <origin xyz="0 0 -0.068" rpy="0 0 0"/>
      <mass value="0.02"/>
      <inertia ixx="0.00003115" ixy="0" ixz="0" iyy="0.00003115" iyz="0" izz="0.00000064"/>
    </inertial>
    <visual name="knee">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <sphere radius="0.015"/>
      </geometry>
      <material name="joint">
        <color rgba="0.15 0.15 0.15 1"/>
      </material>
    </visual>
    <visual name="tibia">
      <origin xyz="0 0 -0.068" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.008" length="0.136"/>
      </geometry>
      <material name="tibia">
        <color rgba="0.85 0.85 0.85 1"/>
      </material>
    </visual>
    <collision name="tibia">
      <origin xyz="0 0 -0.062" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.008" length="0.124"/>
      </geometry>
    </collision>
  </link>
  <link name="lr_foot">
    <visual name="foot">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <sphere radius="0.012"/>
      </geometry>
      <material name="foot">
        <color rgba="0.05 0.05 0.05 1"/>
      </material>
    </visual>
    <collision name="foot">
      <origin xyz="0 0 0.012" rpy="0 0 0"/>
      <geometry>
        <sphere radius="0.012"/>
      </geometry>
    </collision>
  </link>
  <!-- right rear leg (rr) -->
  <link name="rr_coax_link">
    <inertial>
      <origin xyz="0 -0.035 0" rpy="0 0 0"/>
      <mass value="0.08"/>
      <inertia ixx="0.00003659" ixy="0" ixz="0" iyy="0.00000784" iyz="0" izz="0.00003659"/>
    </inertial>
    <visual name="coax_servo">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <sphere radius="0.018"/>
      </geometry>
      <material name="joint">
        <color rgba="0.15 0.15 0.15 1"/>
      </material>
    </visual>
    <visual name="coax">
      <origin xyz="0 -0.035 0" rpy="1.5707963267948966 0 0"/>
      <geometry>
        <cylinder radius="0.014" length="0.07"/>
      </geometry>
      <material name="coax">
        <color rgba="0.95 0.55 0.1 1"/>
      </material>
    </visual>
    <collision name="coax">
      <origin xyz="0 -0.035 0" rpy="1.5707963267948966 0 0"/>
      <geometry>
        <cylinder radius="0.014" length="0.07"/>
      </geometry>
    </collision>
  </link>
  <link name="rr_femur_link">
    <inertial>
      <origin xyz="0 0 -0.05325" rpy="0 0 0"/>
      <mass value="0.09"/>
      <inertia ixx="0.00008831" ixy="0" ixz="0" iyy="0.00008831" iyz="0" izz="0.00000648"/>
    </inertial>
    <visual name="hip">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <sphere radius="0.018"/>
      </geometry>
      <material name="joint">
        <color rgba="0.15 0.15 0.15 1"/>
      </material>
    </visual>
    <visual name="femur">
      <origin xyz="0 0 -0.05325" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.012" length="0.1065"/>
      </geometry>
      <material name="femur">
        <color rgba="0.2 0.45 0.85 1"/>
      </material>
    </visual>
    <collision name="femur">
      <origin xyz="0 0 -0.05325" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.012" length="0.1065"/>
      </geometry>
    </collision>
  </link>
  <link name="rr_tibia_link">
    <inertial>
      <origin xyz="0 0 -0.068" rpy="0 0 0"/>
      <mass value="0.02"/>
      <inertia ixx="0.00003115" ixy="0" ixz="0" iyy="0.00003115" iyz="0" izz="0.00000064"/>
    </inertial>
    <visual name="knee">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <sphere radius="0.015"/>
      </geometry>
      <material name="joint">
        <color rgba="0.15 0.15 0.15 1"/>
      </material>
    </visual>
    <visual name="tibia">
      <origin xyz="0 0 -0.068" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.008" length="0.136"/>
      </geometry>
      <material name="tibia">
        <color rgba="0.85 0.85 0.85 1"/>
      </material>
    </visual>
    <collision name="tibia">
      <origin xyz="0 0 -0.062" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.008" length="0.124"/>
      </geometry>
    </collision>
  </link>
  <link name="rr_foot">
    <visual name="foot">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <sphere radius="0.012"/>
      </geometry>
      <material name="foot">
        <color rgba="0.05 0.05 0.05 1"/>
      </material>
    </visual>
    <collision name="foot">
      <origin xyz="0 0 0.012" rpy="0 0 0"/>
      <geometry>
        <sphere radius="0.012"/>
      </geometry>
    </collision>
  </link>
  <!-- Joints. Revolute: coax about x (abduction), femur and tibia about y (hip and knee
       pitch), positive by the right-hand rule. Effort: 20 kg·cm servos 1.96 N·m, 35 kg·cm
       servos 3.43 N·m. -->
  <joint name="lf_coax" type="revolute">
    <origin xyz="0.141 0.039 0" rpy="0 0 0"/>
    <parent link="base_link"/>
    <child link="lf_coax_link"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.4835298" upper="0.61086524" effort="2.1084297" velocity="6.544985"/>
  </joint>
  <joint name="lf_femur" type="revolute">
    <origin xyz="0 0.07 0" rpy="0 0 0"/>
    <parent link="lf_coax_link"/>
    <child link="lf_femur_link"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.6580628" upper="3.054326" effort="2.1084297" velocity="6.544985"/>
  </joint>
  <joint name="lf_tibia" type="revolute">
    <origin xyz="0 0 -0.1065" rpy="0 0 0"/>
    <parent link="lf_femur_link"/>
    <child link="lf_tibia_link"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.1415927" upper="0.17453292" effort="3.4323275" velocity="8.0553665"/>
  </joint>
  <joint name="lf_foot_joint" type="fixed">
    <origin xyz="0 0 -0.136" rpy="0 0 0"/>
    <parent link="lf_tibia_link"/>
    <child link="lf_foot"/>
  </joint>
  <joint name="rf_coax" type="revolute">
    <origin xyz="0.141 -0.039 0" rpy="0 0 0"/>
    <parent link="base_link"/>
    <child link="rf_coax_link"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.61086524" upper="1.4835298" effort="2.1084297" velocity="6.544985"/>
  </joint>
  <joint name="rf_femur" type="revolute">
    <origin xyz="0 -0.07 0" rpy="0 0 0"/>
    <parent link="rf_coax_link"/>
    <child link="rf_femur_link"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.6580628" upper="3.054326" effort="2.1084297" velocity="6.544985"/>
  </joint>
  <joint name="rf_tibia" type="revolute">
    <origin xyz="0 0 -0.1065" rpy="0 0 0"/>
    <parent link="rf_femur_link"/>
    <child link="rf_tibia_link"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.1415927" upper="0.17453292" effort="3.4323275" velocity="8.0553665"/>
  </joint>
  <joint name="rf_foot_joint" type="fixed">
    <origin xyz="0 0 -0.136" rpy="0 0 0"/>
    <parent link="rf_tibia_link"/>
    <child link="rf_foot"/>
  </joint>
  <joint name="lr_coax" type="revolute">
    <origin xyz="-0.141 0.039 0" rpy="0 0 0"/>
    <parent link="base_link"/>
    <child link="lr_coax_link"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.4835298" upper="0.61086524" effort="2.1084297" velocity="6.544985"/>
  </joint>
  <joint name="lr_femur" type="revolute">
    <origin xyz="0 0.07 0" rpy="0 0 0"/>
    <parent link="lr_coax_link"/>
    <child link="lr_femur_link"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.6580628" upper="3.054326" effort="2.1084297" velocity="6.544985"/>
  </joint>
  <joint name="lr_tibia" type="revolute">
    <origin xyz="0 0 -0.1065" rpy="0 0 0"/>
    <parent link="lr_femur_link"/>
    <child link="lr_tibia_link"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.1415927" upper="0.17453292" effort="3.4323275" velocity="8.0553665"/>
  </joint>
  <joint name="lr_foot_joint" type="fixed">
    <origin xyz="0 0 -0.136" rpy="0 0 0"/>
    <parent link="lr_tibia_link"/>
    <child link="lr_foot"/>
  </joint>
  <joint name="rr_coax" type="revolute">
    <origin xyz="-0.141 -0.039 0" rpy="0 0 0"/>
    <parent link="base_link"/>
    <child link="rr_coax_link"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.61086524" upper="1.4835298" effort="2.1084297" velocity="6.544985"/>
  </joint>
  <joint name="rr_femur" type="revolute">
    <origin xyz="0 -0.07 0" rpy="0 0 0"/>
    <parent link="rr_coax_link"/>
    <child link="rr_femur_link"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.6580628" upper="3.054326" effort="2.1084297" velocity="6.544985"/>
  </joint>
  <joint name="rr_tibia" type="revolute">
    <origin xyz="0 0 -0.1065" rpy="0 0 0"/>
    <parent link="rr_femur_link"/>
    <child link="rr_tibia_link"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.1415927" upper="0.17453292" effort="3.4323275" velocity="8.0553665"/>
  </joint>
  <joint name="rr_foot_joint" type="fixed">
    <origin xyz="0 0 -0.136" rpy="0 0 0"/>
    <parent link="rr_tibia_link"/>
    <child link="rr_foot"/>
  </joint>
</robot>
