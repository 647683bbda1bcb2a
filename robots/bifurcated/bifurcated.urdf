<?xml version="1.0"?>
<!-- Bifurcated arm of Platt, Abdallah, Wampler, "Multi-Priority Cartesian Impedance Control"
     (Section V, Table I). 10 revolute joints: 3R shoulder (intersecting axes), 1R elbow,
     2R wrist (intersecting axes), two planar 2R fingers branching at the palm.
     Every link is built along its own +z axis, so Izz of Table I is about the link axis.
     All four finger axes are parallel to the palm frame y axis (normal of the palm plane).
     Primitives only, no meshes. See README.md. -->
<robot name="bifurcated">
  <material name="grey"><color rgba="0.6 0.6 0.62 1"/></material>
  <material name="dark_grey"><color rgba="0.25 0.25 0.27 1"/></material>
  <material name="blue"><color rgba="0.15 0.35 0.85 1"/></material>
  <material name="orange"><color rgba="0.95 0.5 0.1 1"/></material>
  <material name="red"><color rgba="0.9 0.1 0.1 1"/></material>

  <link name="world"/>
  <joint name="base_mount" type="fixed">
    <parent link="world"/>
    <child link="base_link"/>
    <origin xyz="1.2 0.6 0.5" rpy="0 0 1.5707963267948966"/>
  </joint>
  <!-- pedestal; its origin is the mounting point, the shoulder centre is 0.1 m above it -->
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <mass value="5"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <geometry><cylinder radius="0.08" length="0.1"/></geometry>
      <material name="dark_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <geometry><cylinder radius="0.08" length="0.1"/></geometry>
    </collision>
  </link>
  <joint name="shoulder_yaw" type="revolute">
    <parent link="base_link"/>
    <child link="shoulder_yaw_link"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="150" velocity="3"/>
  </joint>
  <!-- massless-ish intermediate link of the 3R shoulder -->
  <link name="shoulder_yaw_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="1e-06" ixy="0" ixz="0" iyy="1e-06" iyz="0" izz="1e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.07"/></geometry>
      <material name="dark_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.07"/></geometry>
    </collision>
  </link>
  <joint name="shoulder_pitch" type="revolute">
    <parent link="shoulder_yaw_link"/>
    <child link="shoulder_pitch_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.9" upper="2.9" effort="150" velocity="3"/>
  </joint>
  <!-- massless-ish intermediate link of the 3R shoulder -->
  <link name="shoulder_pitch_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="1e-06" ixy="0" ixz="0" iyy="1e-06" iyz="0" izz="1e-06"/>
    </inertial>
  </link>
  <joint name="shoulder_roll" type="revolute">
    <parent link="shoulder_pitch_link"/>
    <child link="upper_arm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="150" velocity="3"/>
  </joint>
  <!-- upper arm: 0.38 m, 6.8 kg (Table I) -->
  <link name="upper_arm">
    <inertial>
      <origin xyz="0 0 0.19" rpy="0 0 0"/>
      <mass value="6.8"/>
      <inertia ixx="0.082" ixy="0" ixz="0" iyy="0.082" iyz="0" izz="0.0082"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.19" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.38"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0 0 0.38" rpy="0 0 0"/>
      <geometry><sphere radius="0.055"/></geometry>
      <material name="dark_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.19" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.38"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0.38" rpy="0 0 0"/>
      <geometry><sphere radius="0.055"/></geometry>
    </collision>
  </link>
  <joint name="elbow" type="revolute">
    <parent link="upper_arm"/>
    <child link="forearm"/>
    <origin xyz="0 0 0.38" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.1" upper="2.8" effort="80" velocity="3"/>
  </joint>
  <!-- forearm: 0.35 m, 5.5 kg (Table I) -->
  <link name="forearm">
    <inertial>
      <origin xyz="0 0 0.175" rpy="0 0 0"/>
      <mass value="5.5"/>
      <inertia ixx="0.056" ixy="0" ixz="0" iyy="0.056" iyz="0" izz="0.0056"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.175" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.35"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.175" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.35"/></geometry>
    </collision>
  </link>
  <joint name="wrist_pitch" type="revolute">
    <parent link="forearm"/>
    <child link="wrist_link"/>
    <origin xyz="0 0 0.35" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.9" upper="2.9" effort="30" velocity="3"/>
  </joint>
  <!-- massless-ish intermediate link of the 2R wrist -->
  <link name="wrist_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="1e-06" ixy="0" ixz="0" iyy="1e-06" iyz="0" izz="1e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.045"/></geometry>
      <material name="dark_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.045"/></geometry>
    </collision>
  </link>
  <joint name="wrist_yaw" type="revolute">
    <parent link="wrist_link"/>
    <child link="palm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.9" upper="2.9" effort="30" velocity="3"/>
  </joint>
  <!-- palm: 0.1 m, 2 kg (Table I); the palm plane is its x-z plane, its normal is y -->
  <link name="palm">
    <inertial>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <mass value="2"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.001"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <geometry><box size="0.08 0.025 0.1"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <geometry><box size="0.08 0.025 0.1"/></geometry>
    </collision>
  </link>
  <joint name="finger1_joint1" type="revolute">
    <parent link="palm"/>
    <child link="finger1_link1"/>
    <origin xyz="0.025 0 0.1" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.6" upper="1.6" effort="15" velocity="5"/>
  </joint>
  <!-- finger 1, proximal link: 0.1 m, 1 kg (Table I) -->
  <link name="finger1_link1">
    <inertial>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="0.005" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.0005"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <geometry><cylinder radius="0.012" length="0.1"/></geometry>
      <material name="blue"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.016"/></geometry>
      <material name="blue"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <geometry><cylinder radius="0.012" length="0.1"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.016"/></geometry>
    </collision>
  </link>
  <joint name="finger1_joint2" type="revolute">
    <parent link="finger1_link1"/>
    <child link="finger1_link2"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.6" upper="1.6" effort="15" velocity="5"/>
  </joint>
  <!-- finger 1, distal link: 0.1 m, 1 kg (Table I) -->
  <link name="finger1_link2">
    <inertial>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="0.005" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.0005"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <geometry><cylinder radius="0.01" length="0.1"/></geometry>
      <material name="blue"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.014"/></geometry>
      <material name="blue"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <geometry><cylinder radius="0.01" length="0.1"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.014"/></geometry>
    </collision>
  </link>
  <joint name="por1_joint" type="fixed">
    <parent link="finger1_link2"/>
    <child link="por1"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
  </joint>
  <!-- point of reference 1: fingertip, z along the finger link axis -->
  <link name="por1">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.012"/></geometry>
      <material name="red"/>
    </visual>
  </link>
  <joint name="finger2_joint1" type="revolute">
    <parent link="palm"/>
    <child link="finger2_link1"/>
    <origin xyz="-0.025 0 0.1" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.6" upper="1.6" effort="15" velocity="5"/>
  </joint>
  <!-- finger 2, proximal link: 0.1 m, 1 kg (Table I) -->
  <link name="finger2_link1">
    <inertial>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="0.005" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.0005"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <geometry><cylinder radius="0.012" length="0.1"/></geometry>
      <material name="orange"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.016"/></geometry>
      <material name="orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <geometry><cylinder radius="0.012" length="0.1"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.016"/></geometry>
    </collision>
  </link>
  <joint name="finger2_joint2" type="revolute">
    <parent link="finger2_link1"/>
    <child link="finger2_link2"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.6" upper="1.6" effort="15" velocity="5"/>
  </joint>
  <!-- finger 2, distal link: 0.1 m, 1 kg (Table I) -->
  <link name="finger2_link2">
    <inertial>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="0.005" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.0005"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <geometry><cylinder radius="0.01" length="0.1"/></geometry>
      <material name="orange"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.014"/></geometry>
      <material name="orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <geometry><cylinder radius="0.01" length="0.1"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.014"/></geometry>
    </collision>
  </link>
  <joint name="por2_joint" type="fixed">
    <parent link="finger2_link2"/>
    <child link="por2"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
  </joint>
  <!-- point of reference 2: fingertip, z along the finger link axis -->
  <link name="por2">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.012"/></geometry>
      <material name="red"/>
    </visual>
  </link>
</robot>
