<?xml version="1.0"?>
<!-- A test tree of our own: a prismatic rail carrying a 7-joint arm with a two-finger hand and
     a sensor branch. Exercises prismatic and continuous joints, unaligned and negative axes,
     rpy on joint and inertial origins, fixed joints in the middle of a chain, and sibling
     joints declared out of name order. Not a real robot. -->
<robot name="rail_arm">
  <link name="world_anchor">
    <!-- Ignored with a fixed base; the floating-base variant needs a massive root. -->
    <inertial>
      <origin xyz="0 0 -0.05" rpy="0 0 0"/>
      <mass value="3.0"/>
      <inertia ixx="0.03" ixy="0" ixz="0" iyy="0.04" iyz="0" izz="0.05"/>
    </inertial>
  </link>
  <joint name="rail" type="prismatic">
    <origin xyz="0.1 -0.2 0.3" rpy="0 0 0.3"/>
    <parent link="world_anchor"/>
    <child link="carriage"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.5" upper="0.7" effort="200" velocity="1.5"/>
  </joint>
  <link name="carriage">
    <inertial>
      <origin xyz="0.01 0.02 -0.03" rpy="0.1 -0.2 0.3"/>
      <mass value="2.5"/>
      <inertia ixx="0.02" ixy="0.001" ixz="-0.002" iyy="0.03" iyz="0.0005" izz="0.025"/>
    </inertial>
  </link>
  <joint name="shoulder_yaw" type="revolute">
    <origin xyz="0 0 0.12" rpy="0.2 0 0"/>
    <parent link="carriage"/>
    <child link="shoulder"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="2.5" effort="80" velocity="3"/>
  </joint>
  <link name="shoulder">
    <inertial>
      <origin xyz="0 0.01 0.05" rpy="0 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="0.004" ixy="0" ixz="0" iyy="0.005" iyz="0.0002" izz="0.003"/>
    </inertial>
  </link>
  <joint name="shoulder_pitch" type="revolute">
    <origin xyz="0 0 0.08" rpy="0 0 0"/>
    <parent link="shoulder"/>
    <child link="upper_arm"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1.8" upper="1.8" effort="80" velocity="3"/>
  </joint>
  <link name="upper_arm">
    <inertial>
      <origin xyz="0.15 0 0.01" rpy="0 0.4 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.002" ixy="0.0001" ixz="0" iyy="0.012" iyz="0" izz="0.0125"/>
    </inertial>
  </link>
  <joint name="upper_arm_to_elbow_housing" type="fixed">
    <origin xyz="0.3 0.01 0" rpy="0.3 -0.1 0.2"/>
    <parent link="upper_arm"/>
    <child link="elbow_housing"/>
  </joint>
  <link name="elbow_housing">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.0004" ixy="0" ixz="0" iyy="0.0004" iyz="0" izz="0.0003"/>
    </inertial>
  </link>
  <joint name="elbow" type="revolute">
    <origin xyz="0.02 0 0" rpy="0 0 0"/>
    <parent link="elbow_housing"/>
    <child link="forearm"/>
    <axis xyz="0 0.6 0.8"/>
    <limit lower="-2.6" upper="0.1" effort="40" velocity="4"/>
  </joint>
  <link name="forearm">
    <inertial>
      <origin xyz="0.12 0.005 0" rpy="0 0 0"/>
      <mass value="0.9"/>
      <inertia ixx="0.001" ixy="0" ixz="0.00005" iyy="0.006" iyz="0" izz="0.006"/>
    </inertial>
  </link>
  <joint name="wrist_roll" type="continuous">
    <origin xyz="0.25 0 0" rpy="0 0 0"/>
    <parent link="forearm"/>
    <child link="wrist_1"/>
    <axis xyz="-1 0 0"/>
    <limit effort="10" velocity="6"/>
  </joint>
  <link name="wrist_1">
    <inertial>
      <origin xyz="0.02 0 0" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.0002" ixy="0" ixz="0" iyy="0.0003" iyz="0" izz="0.0003"/>
    </inertial>
  </link>
  <joint name="wrist_pitch" type="revolute">
    <origin xyz="0.05 0 0" rpy="0 0 -0.5"/>
    <parent link="wrist_1"/>
    <child link="wrist_2"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.5" upper="1.5" effort="10" velocity="6"/>
  </joint>
  <link name="wrist_2">
    <inertial>
      <origin xyz="0.02 0.001 0.002" rpy="0.5 0.5 0.5"/>
      <mass value="0.25"/>
      <inertia ixx="0.00015" ixy="0.00001" ixz="0" iyy="0.0002" iyz="0" izz="0.00018"/>
    </inertial>
  </link>
  <joint name="wrist_yaw" type="revolute">
    <origin xyz="0.04 0 0" rpy="0 0 0"/>
    <parent link="wrist_2"/>
    <child link="palm"/>
    <axis xyz="0.3 -0.4 0.866"/>
    <limit lower="-3" upper="3" effort="10" velocity="6"/>
  </joint>
  <link name="palm">
    <inertial>
      <origin xyz="0.03 0 0" rpy="0 0 0"/>
      <mass value="0.35"/>
      <inertia ixx="0.0003" ixy="0" ixz="0" iyy="0.0002" iyz="0" izz="0.00025"/>
    </inertial>
  </link>
  <joint name="z_finger_joint" type="prismatic">
    <origin xyz="0.06 -0.02 0" rpy="0 0 0"/>
    <parent link="palm"/>
    <child link="finger_right"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.04" effort="20" velocity="0.2"/>
  </joint>
  <link name="finger_right">
    <inertial>
      <origin xyz="0.02 0 0" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00002" iyz="0" izz="0.00002"/>
    </inertial>
  </link>
  <joint name="a_finger_joint" type="prismatic">
    <origin xyz="0.06 0.02 0" rpy="0 0 0"/>
    <parent link="palm"/>
    <child link="finger_left"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" effort="20" velocity="0.2"/>
  </joint>
  <link name="finger_left">
    <inertial>
      <origin xyz="0.02 0 0" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00002" iyz="0" izz="0.00002"/>
    </inertial>
  </link>
  <joint name="palm_to_tool" type="fixed">
    <origin xyz="0.1 0 0" rpy="0 1.5707963267948966 0"/>
    <parent link="palm"/>
    <child link="tool_tip"/>
  </joint>
  <link name="tool_tip"/>
  <joint name="camera_mount" type="fixed">
    <origin xyz="0.05 0.05 0.1" rpy="0 0.3 0"/>
    <parent link="shoulder"/>
    <child link="camera"/>
  </joint>
  <link name="camera">
    <inertial>
      <origin xyz="0.01 0 0" rpy="0 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0001"/>
    </inertial>
  </link>
  <joint name="camera_tilt" type="revolute">
    <origin xyz="0.03 0 0" rpy="0 0 0"/>
    <parent link="camera"/>
    <child link="camera_head"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="2" velocity="2"/>
  </joint>
  <link name="camera_head">
    <inertial>
      <origin xyz="0.01 0 0.01" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="0.00005" ixy="0" ixz="0" iyy="0.00006" iyz="0" izz="0.00004"/>
    </inertial>
  </link>
</robot>
