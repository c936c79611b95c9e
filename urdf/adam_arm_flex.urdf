<?xml version='1.0' encoding='utf-8'?>
<robot name="adam_arm">
  <link name="base_link"/>
  <link name="link3">
    <visual>
      <geometry>
        <cylinder radius="0.0065" length="0.5"/>
      </geometry>
      <origin xyz="0.25 0.0 0.0" rpy="-0.0 1.5707963267948966 0.0"/>
    </visual>
  </link>
  <link name="link5">
    <visual>
      <geometry>
        <cylinder radius="0.005" length="0.5"/>
      </geometry>
      <origin xyz="0.25 0.0 0.0" rpy="-0.0 1.5707963267948966 0.0"/>
    </visual>
  </link>
  <link name="hand">
    <inertial>
      <origin xyz="0.05 0.0 0.0" rpy="0.0 -0.0 0.0"/>
      <mass value="0.3"/>
      <inertia ixx="6e-05" ixy="0.0" ixz="0.0" iyy="0.00028000000000000003" iyz="0.0" izz="0.00028000000000000003"/>
    </inertial>
    <visual>
      <geometry>
        <cylinder radius="0.02" length="0.1"/>
      </geometry>
      <origin xyz="0.05 0.0 0.0" rpy="-0.0 1.5707963267948966 0.0"/>
    </visual>
  </link>
  <link name="grasp"/>
  <link name="link3_flex_y_link"/>
  <link name="link3_tip">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
      <mass value="0.7"/>
      <inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="0.0" iyz="0.0" izz="0.0"/>
    </inertial>
  </link>
  <link name="link5_flex_y_link"/>
  <link name="link5_tip">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
      <mass value="0.5"/>
      <inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="0.0" iyz="0.0" izz="0.0"/>
    </inertial>
  </link>
  <joint name="joint2" type="revolute">
    <parent link="base_link"/>
    <child link="link3"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit effort="50.0" velocity="3.0" lower="-3.141592653589793" upper="3.141592653589793"/>
  </joint>
  <joint name="joint4" type="revolute">
    <parent link="link3_tip"/>
    <child link="link5"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit effort="50.0" velocity="3.0" lower="-3.141592653589793" upper="3.141592653589793"/>
  </joint>
  <joint name="joint6" type="revolute">
    <parent link="link5_tip"/>
    <child link="hand"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit effort="50.0" velocity="3.0" lower="-3.141592653589793" upper="3.141592653589793"/>
  </joint>
  <joint name="grasp_joint" type="fixed">
    <parent link="hand"/>
    <child link="grasp"/>
    <origin xyz="0.1 0.0 0.0" rpy="0.0 -0.0 0.0"/>
    <axis xyz="1.0 0.0 0.0"/>
  </joint>
  <joint name="link3_flex_y" type="prismatic">
    <parent link="link3"/>
    <child link="link3_flex_y_link"/>
    <origin xyz="0.5 0.0 0.0" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit effort="1000000.0" velocity="1000.0" lower="-0.359" upper="0.359"/>
  </joint>
  <joint name="link3_flex_z" type="prismatic">
    <parent link="link3_flex_y_link"/>
    <child link="link3_tip"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit effort="1000000.0" velocity="1000.0" lower="-0.359" upper="0.359"/>
  </joint>
  <joint name="link5_flex_y" type="prismatic">
    <parent link="link5"/>
    <child link="link5_flex_y_link"/>
    <origin xyz="0.5 0.0 0.0" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit effort="1000000.0" velocity="1000.0" lower="-0.394" upper="0.394"/>
  </joint>
  <joint name="link5_flex_z" type="prismatic">
    <parent link="link5_flex_y_link"/>
    <child link="link5_tip"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit effort="1000000.0" velocity="1000.0" lower="-0.394" upper="0.394"/>
  </joint>
  <flexarm version="1">
    <!-- Lumped-parameter springs written by flexarm; SI units. -->
    <flexible_link link="link3" length="0.359" EI_y="288.1" EI_z="288.1" mass="0.7" axes="y z" damping_ratio="0.02" GJ="224.32"/>
    <flexible_link link="link5" length="0.394" EI_y="100.8" EI_z="100.8" mass="0.5" axes="y z" damping_ratio="0.02" GJ="78.54"/>
    <spring joint="link3_flex_y" link="link3" axis="y" stiffness="18680.184754656642" damping="4.574036174454181" rest="0.0"/>
    <spring joint="link3_flex_z" link="link3" axis="z" stiffness="18680.184754656642" damping="4.574036174454181" rest="0.0"/>
    <spring joint="link5_flex_y" link="link5" axis="y" stiffness="4944.1668836824565" damping="1.9888020280927827" rest="0.0"/>
    <spring joint="link5_flex_z" link="link5" axis="z" stiffness="4944.1668836824565" damping="1.9888020280927827" rest="0.0"/>
  </flexarm>
</robot>
