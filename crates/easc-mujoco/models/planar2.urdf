<?xml version="1.0"?>
<!-- A planar 2-link arm for tests (easc-mujoco, Robot::Planar2): links along x, joints about -y,
     so the arm moves in the vertical x-z plane. Parameters = Robot::PLANAR2 (m, l, lc, I about y). -->
<robot name="planar2">
  <link name="base" />
  <link name="link1">
    <inertial>
      <origin xyz="0.22 0 0" rpy="0 0 0" />
      <mass value="1.5" />
      <inertia ixx="0.04" ixy="0" ixz="0" iyy="0.04" iyz="0" izz="0.002" />
    </inertial>
    <collision>
      <origin xyz="0.22 0 0" rpy="0 0 0" />
      <geometry>
        <sphere radius="0.04" />
      </geometry>
    </collision>
  </link>
  <link name="link2">
    <inertial>
      <origin xyz="0.18 0 0" rpy="0 0 0" />
      <mass value="0.8" />
      <inertia ixx="0.015" ixy="0" ixz="0" iyy="0.015" iyz="0" izz="0.001" />
    </inertial>
    <collision>
      <origin xyz="0.18 0 0" rpy="0 0 0" />
      <geometry>
        <sphere radius="0.04" />
      </geometry>
    </collision>
  </link>
  <joint name="joint1" type="continuous">
    <parent link="base" />
    <child link="link1" />
    <origin xyz="0 0 0" rpy="0 0 0" />
    <axis xyz="0 -1 0" />
  </joint>
  <joint name="joint2" type="continuous">
    <parent link="link1" />
    <child link="link2" />
    <origin xyz="0.5 0 0" rpy="0 0 0" />
    <axis xyz="0 -1 0" />
  </joint>
  <link name="obstacle">
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <geometry>
        <box size="0.1 0.1 0.1" />
      </geometry>
    </collision>
  </link>
  <joint name="obstacle_joint" type="fixed">
    <parent link="base" />
    <child link="obstacle" />
    <origin xyz="2 0 0" rpy="0 0 0" />
  </joint>
</robot>
