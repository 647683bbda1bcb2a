<?xml version="1.0"?>
<!-- Humanoid of primitives (boxes, cylinders, spheres; no meshes), about 1.65 m and 62.3 kg.
     Root link pelvis: load it with pin.buildModelFromUrdf(path, pin.JointModelFreeFlyer());
     there is no world link, the free flyer is added by pinocchio.
     24 revolute joints: 2 x 6 leg (hip yaw, roll, pitch meeting at the hip; knee; ankle pitch, roll
     meeting at the ankle), 2 waist (yaw, pitch), 2 x 5 arm (shoulder pitch, roll, yaw meeting at the
     shoulder; elbow; wrist yaw). Head fixed to the torso.
     At q = 0 every link frame is parallel to the pelvis frame (x forward, y left, z up); legs and
     arms hang along -z. Every link's centre of mass is at its primitive's centre and its inertia is
     the primitive's (box, cylinder or solid sphere formula) for the link's mass.
     Fixed frames: left_sole, right_sole (centre of each foot's bottom face, z = sole normal, x forward),
     left_hand, right_hand (palm centre); the sole corners {left,right}_sole_{front,back}_{left,right}
     (frames for the simulator's ground contacts). See README.md. -->
<robot name="humanoid">
  <material name="grey"><color rgba="0.6 0.6 0.62 1"/></material>
  <material name="dark_grey"><color rgba="0.25 0.25 0.27 1"/></material>
  <material name="blue"><color rgba="0.15 0.35 0.85 1"/></material>
  <material name="orange"><color rgba="0.95 0.5 0.1 1"/></material>
  <material name="skin"><color rgba="0.85 0.75 0.65 1"/></material>
  <material name="red"><color rgba="0.9 0.1 0.1 1"/></material>

  <!-- root link: pelvis box 0.20 x 0.28 x 0.12, 7 kg; its origin is the box centre -->
  <link name="pelvis">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="7"/>
      <inertia ixx="0.054133333" ixy="0" ixz="0" iyy="0.031733333" iyz="0" izz="0.069066667"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.2 0.28 0.12"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.2 0.28 0.12"/></geometry>
    </collision>
  </link>
  <joint name="left_hip_yaw" type="revolute">
    <parent link="pelvis"/>
    <child link="left_hip_yaw_link"/>
    <origin xyz="0 0.09 -0.1" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.5" upper="0.9" effort="120" velocity="10"/>
  </joint>
  <!-- left hip housing: 0.5 kg sphere r 0.06 (yaw, roll, pitch axes meet here) -->
  <link name="left_hip_yaw_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.00072" ixy="0" ixz="0" iyy="0.00072" iyz="0" izz="0.00072"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.06"/></geometry>
      <material name="dark_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.06"/></geometry>
    </collision>
  </link>
  <joint name="left_hip_roll" type="revolute">
    <parent link="left_hip_yaw_link"/>
    <child link="left_hip_roll_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.4" upper="0.8" effort="200" velocity="10"/>
  </joint>
  <!-- small link between coincident hip axes: 0.5 kg sphere r 0.05, no visual -->
  <link name="left_hip_roll_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.0005" iyz="0" izz="0.0005"/>
    </inertial>
  </link>
  <joint name="left_hip_pitch" type="revolute">
    <parent link="left_hip_roll_link"/>
    <child link="left_thigh"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2" upper="0.6" effort="250" velocity="10"/>
  </joint>
  <!-- left thigh: cylinder r 0.06, 0.38 m along -z, 6.5 kg -->
  <link name="left_thigh">
    <inertial>
      <origin xyz="0 0 -0.19" rpy="0 0 0"/>
      <mass value="6.5"/>
      <inertia ixx="0.084066667" ixy="0" ixz="0" iyy="0.084066667" iyz="0" izz="0.0117"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.19" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.38"/></geometry>
      <material name="blue"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.19" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.38"/></geometry>
    </collision>
  </link>
  <joint name="left_knee" type="revolute">
    <parent link="left_thigh"/>
    <child link="left_shank"/>
    <origin xyz="0 0 -0.38" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.05" upper="2.4" effort="300" velocity="10"/>
  </joint>
  <!-- left shank: cylinder r 0.045, 0.38 m along -z, 3.5 kg -->
  <link name="left_shank">
    <inertial>
      <origin xyz="0 0 -0.19" rpy="0 0 0"/>
      <mass value="3.5"/>
      <inertia ixx="0.043888542" ixy="0" ixz="0" iyy="0.043888542" iyz="0" izz="0.00354375"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.19" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.38"/></geometry>
      <material name="blue"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.19" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.38"/></geometry>
    </collision>
  </link>
  <joint name="left_ankle_pitch" type="revolute">
    <parent link="left_shank"/>
    <child link="left_ankle_link"/>
    <origin xyz="0 0 -0.38" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.9" upper="0.7" effort="150" velocity="10"/>
  </joint>
  <!-- left ankle housing: 0.5 kg sphere r 0.04 (pitch and roll axes meet here) -->
  <link name="left_ankle_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.00032" ixy="0" ixz="0" iyy="0.00032" iyz="0" izz="0.00032"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.04"/></geometry>
      <material name="dark_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.04"/></geometry>
    </collision>
  </link>
  <joint name="left_ankle_roll" type="revolute">
    <parent link="left_ankle_link"/>
    <child link="left_foot"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.4" upper="0.4" effort="100" velocity="10"/>
  </joint>
  <!-- left foot: box 0.22 x 0.12 x 0.05, 1.2 kg; sole (bottom face) 0.08 below the ankle -->
  <link name="left_foot">
    <inertial>
      <origin xyz="0.03 0 -0.055" rpy="0 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="0.00169" ixy="0" ixz="0" iyy="0.00509" iyz="0" izz="0.00628"/>
    </inertial>
    <visual>
      <origin xyz="0.03 0 -0.055" rpy="0 0 0"/>
      <geometry><box size="0.22 0.12 0.05"/></geometry>
      <material name="dark_grey"/>
    </visual>
    <collision>
      <origin xyz="0.03 0 -0.055" rpy="0 0 0"/>
      <geometry><box size="0.22 0.12 0.05"/></geometry>
    </collision>
  </link>
  <joint name="left_sole_joint" type="fixed">
    <parent link="left_foot"/>
    <child link="left_sole"/>
    <origin xyz="0.03 0 -0.08" rpy="0 0 0"/>
  </joint>
  <!-- left sole frame: centre of the foot's bottom face, z up (sole normal), x forward -->
  <link name="left_sole">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.012"/></geometry>
      <material name="red"/>
    </visual>
  </link>
  <!-- left sole corners (frames for the simulator's compliant ground contacts) -->
  <joint name="left_sole_front_left_joint" type="fixed">
    <parent link="left_sole"/>
    <child link="left_sole_front_left"/>
    <origin xyz="0.11 0.06 0" rpy="0 0 0"/>
  </joint>
  <link name="left_sole_front_left"/>
  <joint name="left_sole_front_right_joint" type="fixed">
    <parent link="left_sole"/>
    <child link="left_sole_front_right"/>
    <origin xyz="0.11 -0.06 0" rpy="0 0 0"/>
  </joint>
  <link name="left_sole_front_right"/>
  <joint name="left_sole_back_right_joint" type="fixed">
    <parent link="left_sole"/>
    <child link="left_sole_back_right"/>
    <origin xyz="-0.11 -0.06 0" rpy="0 0 0"/>
  </joint>
  <link name="left_sole_back_right"/>
  <joint name="left_sole_back_left_joint" type="fixed">
    <parent link="left_sole"/>
    <child link="left_sole_back_left"/>
    <origin xyz="-0.11 0.06 0" rpy="0 0 0"/>
  </joint>
  <link name="left_sole_back_left"/>
  <joint name="right_hip_yaw" type="revolute">
    <parent link="pelvis"/>
    <child link="right_hip_yaw_link"/>
    <origin xyz="0 -0.09 -0.1" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.9" upper="0.5" effort="120" velocity="10"/>
  </joint>
  <!-- right hip housing: 0.5 kg sphere r 0.06 (yaw, roll, pitch axes meet here) -->
  <link name="right_hip_yaw_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.00072" ixy="0" ixz="0" iyy="0.00072" iyz="0" izz="0.00072"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.06"/></geometry>
      <material name="dark_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.06"/></geometry>
    </collision>
  </link>
  <joint name="right_hip_roll" type="revolute">
    <parent link="right_hip_yaw_link"/>
    <child link="right_hip_roll_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.8" upper="0.4" effort="200" velocity="10"/>
  </joint>
  <!-- small link between coincident hip axes: 0.5 kg sphere r 0.05, no visual -->
  <link name="right_hip_roll_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.0005" iyz="0" izz="0.0005"/>
    </inertial>
  </link>
  <joint name="right_hip_pitch" type="revolute">
    <parent link="right_hip_roll_link"/>
    <child link="right_thigh"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2" upper="0.6" effort="250" velocity="10"/>
  </joint>
  <!-- right thigh: cylinder r 0.06, 0.38 m along -z, 6.5 kg -->
  <link name="right_thigh">
    <inertial>
      <origin xyz="0 0 -0.19" rpy="0 0 0"/>
      <mass value="6.5"/>
      <inertia ixx="0.084066667" ixy="0" ixz="0" iyy="0.084066667" iyz="0" izz="0.0117"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.19" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.38"/></geometry>
      <material name="orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.19" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.38"/></geometry>
    </collision>
  </link>
  <joint name="right_knee" type="revolute">
    <parent link="right_thigh"/>
    <child link="right_shank"/>
    <origin xyz="0 0 -0.38" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.05" upper="2.4" effort="300" velocity="10"/>
  </joint>
  <!-- right shank: cylinder r 0.045, 0.38 m along -z, 3.5 kg -->
  <link name="right_shank">
    <inertial>
      <origin xyz="0 0 -0.19" rpy="0 0 0"/>
      <mass value="3.5"/>
      <inertia ixx="0.043888542" ixy="0" ixz="0" iyy="0.043888542" iyz="0" izz="0.00354375"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.19" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.38"/></geometry>
      <material name="orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.19" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.38"/></geometry>
    </collision>
  </link>
  <joint name="right_ankle_pitch" type="revolute">
    <parent link="right_shank"/>
    <child link="right_ankle_link"/>
    <origin xyz="0 0 -0.38" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.9" upper="0.7" effort="150" velocity="10"/>
  </joint>
  <!-- right ankle housing: 0.5 kg sphere r 0.04 (pitch and roll axes meet here) -->
  <link name="right_ankle_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.00032" ixy="0" ixz="0" iyy="0.00032" iyz="0" izz="0.00032"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.04"/></geometry>
      <material name="dark_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.04"/></geometry>
    </collision>
  </link>
  <joint name="right_ankle_roll" type="revolute">
    <parent link="right_ankle_link"/>
    <child link="right_foot"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.4" upper="0.4" effort="100" velocity="10"/>
  </joint>
  <!-- right foot: box 0.22 x 0.12 x 0.05, 1.2 kg; sole (bottom face) 0.08 below the ankle -->
  <link name="right_foot">
    <inertial>
      <origin xyz="0.03 0 -0.055" rpy="0 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="0.00169" ixy="0" ixz="0" iyy="0.00509" iyz="0" izz="0.00628"/>
    </inertial>
    <visual>
      <origin xyz="0.03 0 -0.055" rpy="0 0 0"/>
      <geometry><box size="0.22 0.12 0.05"/></geometry>
      <material name="dark_grey"/>
    </visual>
    <collision>
      <origin xyz="0.03 0 -0.055" rpy="0 0 0"/>
      <geometry><box size="0.22 0.12 0.05"/></geometry>
    </collision>
  </link>
  <joint name="right_sole_joint" type="fixed">
    <parent link="right_foot"/>
    <child link="right_sole"/>
    <origin xyz="0.03 0 -0.08" rpy="0 0 0"/>
  </joint>
  <!-- right sole frame: centre of the foot's bottom face, z up (sole normal), x forward -->
  <link name="right_sole">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.012"/></geometry>
      <material name="red"/>
    </visual>
  </link>
  <!-- right sole corners (frames for the simulator's compliant ground contacts) -->
  <joint name="right_sole_front_left_joint" type="fixed">
    <parent link="right_sole"/>
    <child link="right_sole_front_left"/>
    <origin xyz="0.11 0.06 0" rpy="0 0 0"/>
  </joint>
  <link name="right_sole_front_left"/>
  <joint name="right_sole_front_right_joint" type="fixed">
    <parent link="right_sole"/>
    <child link="right_sole_front_right"/>
    <origin xyz="0.11 -0.06 0" rpy="0 0 0"/>
  </joint>
  <link name="right_sole_front_right"/>
  <joint name="right_sole_back_right_joint" type="fixed">
    <parent link="right_sole"/>
    <child link="right_sole_back_right"/>
    <origin xyz="-0.11 -0.06 0" rpy="0 0 0"/>
  </joint>
  <link name="right_sole_back_right"/>
  <joint name="right_sole_back_left_joint" type="fixed">
    <parent link="right_sole"/>
    <child link="right_sole_back_left"/>
    <origin xyz="-0.11 0.06 0" rpy="0 0 0"/>
  </joint>
  <link name="right_sole_back_left"/>
  <joint name="waist_yaw" type="revolute">
    <parent link="pelvis"/>
    <child link="waist_link"/>
    <origin xyz="0 0 0.06" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="150" velocity="8"/>
  </joint>
  <!-- waist housing: 0.5 kg sphere r 0.05 (yaw and pitch axes meet here) -->
  <link name="waist_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.0005" iyz="0" izz="0.0005"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.05"/></geometry>
      <material name="dark_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.05"/></geometry>
    </collision>
  </link>
  <joint name="waist_pitch" type="revolute">
    <parent link="waist_link"/>
    <child link="torso"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.3" upper="0.9" effort="200" velocity="8"/>
  </joint>
  <!-- torso box 0.20 x 0.32 x 0.40, 16 kg, centre 0.24 above the waist -->
  <link name="torso">
    <inertial>
      <origin xyz="0 0 0.24" rpy="0 0 0"/>
      <mass value="16"/>
      <inertia ixx="0.34986667" ixy="0" ixz="0" iyy="0.26666667" iyz="0" izz="0.18986667"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.24" rpy="0 0 0"/>
      <geometry><box size="0.2 0.32 0.4"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.24" rpy="0 0 0"/>
      <geometry><box size="0.2 0.32 0.4"/></geometry>
    </collision>
  </link>
  <joint name="head_joint" type="fixed">
    <parent link="torso"/>
    <child link="head"/>
    <origin xyz="0 0 0.44" rpy="0 0 0"/>
  </joint>
  <!-- head: sphere r 0.10, 4 kg, centre 0.13 above the torso top (neck cylinder visual only) -->
  <link name="head">
    <inertial>
      <origin xyz="0 0 0.13" rpy="0 0 0"/>
      <mass value="4"/>
      <inertia ixx="0.016" ixy="0" ixz="0" iyy="0.016" iyz="0" izz="0.016"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.13" rpy="0 0 0"/>
      <geometry><sphere radius="0.1"/></geometry>
      <material name="skin"/>
    </visual>
    <visual>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.04"/></geometry>
      <material name="dark_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.13" rpy="0 0 0"/>
      <geometry><sphere radius="0.1"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.04"/></geometry>
    </collision>
  </link>
  <joint name="left_shoulder_pitch" type="revolute">
    <parent link="torso"/>
    <child link="left_shoulder_pitch_link"/>
    <origin xyz="0 0.21 0.4" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3" upper="1" effort="80" velocity="10"/>
  </joint>
  <!-- left shoulder housing: 0.5 kg sphere r 0.05 (pitch, roll, yaw axes meet here) -->
  <link name="left_shoulder_pitch_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.0005" iyz="0" izz="0.0005"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.05"/></geometry>
      <material name="dark_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.05"/></geometry>
    </collision>
  </link>
  <joint name="left_shoulder_roll" type="revolute">
    <parent link="left_shoulder_pitch_link"/>
    <child link="left_shoulder_roll_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.5" upper="2.6" effort="80" velocity="10"/>
  </joint>
  <!-- small link between coincident shoulder axes: 0.5 kg sphere r 0.05, no visual -->
  <link name="left_shoulder_roll_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.0005" iyz="0" izz="0.0005"/>
    </inertial>
  </link>
  <joint name="left_shoulder_yaw" type="revolute">
    <parent link="left_shoulder_roll_link"/>
    <child link="left_upper_arm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5" upper="1.5" effort="40" velocity="10"/>
  </joint>
  <!-- left upper arm: cylinder r 0.04, 0.28 m along -z, 2 kg -->
  <link name="left_upper_arm">
    <inertial>
      <origin xyz="0 0 -0.14" rpy="0 0 0"/>
      <mass value="2"/>
      <inertia ixx="0.013866667" ixy="0" ixz="0" iyy="0.013866667" iyz="0" izz="0.0016"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.14" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.28"/></geometry>
      <material name="blue"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.14" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.28"/></geometry>
    </collision>
  </link>
  <joint name="left_elbow" type="revolute">
    <parent link="left_upper_arm"/>
    <child link="left_forearm"/>
    <origin xyz="0 0 -0.28" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="0.1" effort="60" velocity="10"/>
  </joint>
  <!-- left forearm: cylinder r 0.035, 0.24 m along -z, 1.3 kg -->
  <link name="left_forearm">
    <inertial>
      <origin xyz="0 0 -0.12" rpy="0 0 0"/>
      <mass value="1.3"/>
      <inertia ixx="0.006638125" ixy="0" ixz="0" iyy="0.006638125" iyz="0" izz="0.00079625"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.12" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.24"/></geometry>
      <material name="blue"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.12" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.24"/></geometry>
    </collision>
  </link>
  <joint name="left_wrist_yaw" type="revolute">
    <parent link="left_forearm"/>
    <child link="left_hand_link"/>
    <origin xyz="0 0 -0.24" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5" upper="1.5" effort="20" velocity="10"/>
  </joint>
  <!-- left hand: box 0.08 x 0.03 x 0.10 (palm normal = y), 0.4 kg -->
  <link name="left_hand_link">
    <inertial>
      <origin xyz="0 0 -0.07" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.00036333333" ixy="0" ixz="0" iyy="0.00054666667" iyz="0" izz="0.00024333333"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.07" rpy="0 0 0"/>
      <geometry><box size="0.08 0.03 0.1"/></geometry>
      <material name="dark_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.07" rpy="0 0 0"/>
      <geometry><box size="0.08 0.03 0.1"/></geometry>
    </collision>
  </link>
  <joint name="left_hand_joint" type="fixed">
    <parent link="left_hand_link"/>
    <child link="left_hand"/>
    <origin xyz="0 0 -0.07" rpy="0 0 0"/>
  </joint>
  <!-- left hand frame: palm centre, axes of the hand link -->
  <link name="left_hand">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.012"/></geometry>
      <material name="red"/>
    </visual>
  </link>
  <joint name="right_shoulder_pitch" type="revolute">
    <parent link="torso"/>
    <child link="right_shoulder_pitch_link"/>
    <origin xyz="0 -0.21 0.4" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3" upper="1" effort="80" velocity="10"/>
  </joint>
  <!-- right shoulder housing: 0.5 kg sphere r 0.05 (pitch, roll, yaw axes meet here) -->
  <link name="right_shoulder_pitch_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.0005" iyz="0" izz="0.0005"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.05"/></geometry>
      <material name="dark_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.05"/></geometry>
    </collision>
  </link>
  <joint name="right_shoulder_roll" type="revolute">
    <parent link="right_shoulder_pitch_link"/>
    <child link="right_shoulder_roll_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.6" upper="0.5" effort="80" velocity="10"/>
  </joint>
  <!-- small link between coincident shoulder axes: 0.5 kg sphere r 0.05, no visual -->
  <link name="right_shoulder_roll_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.0005" iyz="0" izz="0.0005"/>
    </inertial>
  </link>
  <joint name="right_shoulder_yaw" type="revolute">
    <parent link="right_shoulder_roll_link"/>
    <child link="right_upper_arm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5" upper="1.5" effort="40" velocity="10"/>
  </joint>
  <!-- right upper arm: cylinder r 0.04, 0.28 m along -z, 2 kg -->
  <link name="right_upper_arm">
    <inertial>
      <origin xyz="0 0 -0.14" rpy="0 0 0"/>
      <mass value="2"/>
      <inertia ixx="0.013866667" ixy="0" ixz="0" iyy="0.013866667" iyz="0" izz="0.0016"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.14" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.28"/></geometry>
      <material name="orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.14" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.28"/></geometry>
    </collision>
  </link>
  <joint name="right_elbow" type="revolute">
    <parent link="right_upper_arm"/>
    <child link="right_forearm"/>
    <origin xyz="0 0 -0.28" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="0.1" effort="60" velocity="10"/>
  </joint>
  <!-- right forearm: cylinder r 0.035, 0.24 m along -z, 1.3 kg -->
  <link name="right_forearm">
    <inertial>
      <origin xyz="0 0 -0.12" rpy="0 0 0"/>
      <mass value="1.3"/>
      <inertia ixx="0.006638125" ixy="0" ixz="0" iyy="0.006638125" iyz="0" izz="0.00079625"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.12" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.24"/></geometry>
      <material name="orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.12" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.24"/></geometry>
    </collision>
  </link>
  <joint name="right_wrist_yaw" type="revolute">
    <parent link="right_forearm"/>
    <child link="right_hand_link"/>
    <origin xyz="0 0 -0.24" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5" upper="1.5" effort="20" velocity="10"/>
  </joint>
  <!-- right hand: box 0.08 x 0.03 x 0.10 (palm normal = y), 0.4 kg -->
  <link name="right_hand_link">
    <inertial>
      <origin xyz="0 0 -0.07" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.00036333333" ixy="0" ixz="0" iyy="0.00054666667" iyz="0" izz="0.00024333333"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.07" rpy="0 0 0"/>
      <geometry><box size="0.08 0.03 0.1"/></geometry>
      <material name="dark_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.07" rpy="0 0 0"/>
      <geometry><box size="0.08 0.03 0.1"/></geometry>
    </collision>
  </link>
  <joint name="right_hand_joint" type="fixed">
    <parent link="right_hand_link"/>
    <child link="right_hand"/>
    <origin xyz="0 0 -0.07" rpy="0 0 0"/>
  </joint>
  <!-- right hand frame: palm centre, axes of the hand link -->
  <link name="right_hand">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.012"/></geometry>
      <material name="red"/>
    </visual>
  </link>
</robot>
