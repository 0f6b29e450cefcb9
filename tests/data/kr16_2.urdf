<?xml version="1.0"?>
<!-- KUKA KR 16-2, written for this project (not copied) in the structure of ROS-Industrial
     kuka_experimental/kuka_kr16_support/urdf/kr16_2_macro.xacro. Joint origins, axes and
     limits: the published numbers transcribed in kinematics/robots/kr16_2.toml. The
     <inertial> blocks are NOT the package's (placeholders there): they are the ESTIMATED
     model of kinematics/robots/kr16_2.toml converted into these link frames. See
     tests/data/README.md for the source of every number. No meshes. -->
<robot name="kuka_kr16_2">
  <link name="base_link"/>
  <link name="link_1">  <!-- turret (A1 gear, A2/A3 motors) -->
    <inertial>
      <origin xyz="0.1 0 -0.175" rpy="0 0 0"/>
      <mass value="70.0"/>
      <inertia ixx="2.64" ixy="0" ixz="0" iyy="2.64" iyz="0" izz="2.917"/>
    </inertial>
  </link>
  <link name="link_2">  <!-- upper arm -->
    <inertial>
      <origin xyz="0.3 0 0" rpy="0 0 0"/>
      <mass value="40.0"/>
      <inertia ixx="0.324" ixy="0" ixz="0" iyy="2.037" iyz="0" izz="2.037"/>
    </inertial>
  </link>
  <link name="link_3">  <!-- elbow housing, A4-A6 motors -->
    <inertial>
      <origin xyz="-0.04 0 0.025" rpy="0 0 0"/>
      <mass value="35.0"/>
      <inertia ixx="0.525" ixy="0" ixz="0" iyy="0.525" iyz="0" izz="0.525"/>
    </inertial>
  </link>
  <link name="link_4">  <!-- forearm -->
    <inertial>
      <origin xyz="-0.36 0 0" rpy="0 0 0"/>
      <mass value="20.0"/>
      <inertia ixx="0.098" ixy="0" ixz="0" iyy="0.649" iyz="0" izz="0.649"/>
    </inertial>
  </link>
  <link name="link_5">  <!-- wrist housing -->
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="5.0"/>
      <inertia ixx="0.0098" ixy="0" ixz="0" iyy="0.0098" iyz="0" izz="0.0098"/>
    </inertial>
  </link>
  <link name="link_6">  <!-- flange -->
    <inertial>
      <origin xyz="0.148 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.000625" ixy="0" ixz="0" iyy="0.0003292" iyz="0" izz="0.0003292"/>
    </inertial>
  </link>
  <!-- $FLANGE of the KUKA controller: z out of the flange -->
  <link name="tool0"/>
  <joint name="joint_a1" type="revolute">
    <origin xyz="0 0 0.675" rpy="0 0 0"/>
    <parent link="base_link"/>
    <child link="link_1"/>
    <axis xyz="0 0 -1"/>
    <limit effort="0" lower="-3.2288591161895095" upper="3.2288591161895095" velocity="2.722713633111154"/>
  </joint>
  <joint name="joint_a2" type="revolute">
    <origin xyz="0.26 0 0" rpy="0 0 0"/>
    <parent link="link_1"/>
    <child link="link_2"/>
    <axis xyz="0 1 0"/>
    <limit effort="0" lower="-2.705260340591211" upper="0.6108652381980153" velocity="2.722713633111154"/>
  </joint>
  <joint name="joint_a3" type="revolute">
    <origin xyz="0.68 0 0" rpy="0 0 0"/>
    <parent link="link_2"/>
    <child link="link_3"/>
    <axis xyz="0 1 0"/>
    <limit effort="0" lower="-2.2689280275926285" upper="2.6878070480712677" velocity="2.722713633111154"/>
  </joint>
  <joint name="joint_a4" type="revolute">
    <origin xyz="0.67 0 -0.035" rpy="0 0 0"/>
    <parent link="link_3"/>
    <child link="link_4"/>
    <axis xyz="-1 0 0"/>
    <limit effort="0" lower="-6.1086523819801535" upper="6.1086523819801535" velocity="5.759586531581287"/>
  </joint>
  <joint name="joint_a5" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="link_4"/>
    <child link="link_5"/>
    <axis xyz="0 1 0"/>
    <limit effort="0" lower="-2.2689280275926285" upper="2.2689280275926285" velocity="5.759586531581287"/>
  </joint>
  <joint name="joint_a6" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="link_5"/>
    <child link="link_6"/>
    <axis xyz="-1 0 0"/>
    <limit effort="0" lower="-6.1086523819801535" upper="6.1086523819801535" velocity="10.733774899765127"/>
  </joint>
  <joint name="joint_a6-tool0" type="fixed">
    <parent link="link_6"/>
    <child link="tool0"/>
    <origin xyz="0.158 0 0" rpy="0 1.5707963267948966 0"/>
  </joint>
  <!-- ROS base_link to the KUKA $ROBROOT frame: identity -->
  <link name="base"/>
  <joint name="base_link-base" type="fixed">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="base_link"/>
    <child link="base"/>
  </joint>
</robot>
