<?xml version="1.0"?>
<!-- The simulated 3DR Iris for rviz's RobotModel (robot_description; launch/rviz.launch loads it).

     One link, base_link (FLU: x forward, y left, z up; origin at the centre of gravity, REP-103), which the bridge
     moves with tf map -> base_link; its tf_static publishes base_link -> the camera optical frames, so there are no
     camera links here and no robot_state_publisher is needed. Values, checked by test/test_iris_urdf.py:
       inertial    uav_sim_bridge.vehicle.IrisParams mass (kg) and inertia (kg m^2), about the centre of gravity
       collision   IrisParams.body_size (m), the box the physics engine collides
       body        the pybullet visual body of world/iris.py (IRIS_VISUAL_BODY_HALF_M, IRIS_VISUAL_BODY_CENTRE_M)
       arm_i       from the centre to rotor i's hub, IrisParams.rotor_positions (PX4 motor order: 0 front-right,
                   1 rear-left, 2 front-left, 3 rear-right); length = |hub|, yaw = atan2(y, x)
       motor_i     at the hub, up to the disc
       rotor_i     disc of radius IRIS_ROTOR_DISC_RADIUS_M at height IRIS_ROTOR_DISC_Z_M over the hub (world/iris.py);
                   the front pair light blue, the rear pair black, as the PX4 Gazebo Iris shows its heading -->
<robot name="iris">
  <material name="iris_body"><color rgba="0.12 0.12 0.13 1.0"/></material>
  <material name="iris_arm"><color rgba="0.25 0.25 0.27 1.0"/></material>
  <material name="iris_front_rotor"><color rgba="0.25 0.55 0.95 0.75"/></material>
  <material name="iris_rear_rotor"><color rgba="0.05 0.05 0.05 0.75"/></material>

  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.029125" ixy="0" ixz="0" iyy="0.029125" iyz="0" izz="0.055225"/>
    </inertial>
    <collision name="hull">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.47 0.47 0.11"/></geometry>
    </collision>

    <visual name="body">
      <origin xyz="-0.02 0 0.015" rpy="0 0 0"/>
      <geometry><box size="0.16 0.12 0.07"/></geometry>
      <material name="iris_body"/>
    </visual>

    <visual name="arm_0">
      <origin xyz="0.065 -0.11 0.03" rpy="0 0 -1.037088"/>
      <geometry><box size="0.255539 0.02 0.015"/></geometry>
      <material name="iris_arm"/>
    </visual>
    <visual name="arm_1">
      <origin xyz="-0.065 0.1 0.03" rpy="0 0 2.147172"/>
      <geometry><box size="0.238537 0.02 0.015"/></geometry>
      <material name="iris_arm"/>
    </visual>
    <visual name="arm_2">
      <origin xyz="0.065 0.11 0.03" rpy="0 0 1.037088"/>
      <geometry><box size="0.255539 0.02 0.015"/></geometry>
      <material name="iris_arm"/>
    </visual>
    <visual name="arm_3">
      <origin xyz="-0.065 -0.1 0.03" rpy="0 0 -2.147172"/>
      <geometry><box size="0.238537 0.02 0.015"/></geometry>
      <material name="iris_arm"/>
    </visual>

    <visual name="motor_0">
      <origin xyz="0.13 -0.22 0.05" rpy="0 0 0"/>
      <geometry><cylinder radius="0.014" length="0.04"/></geometry>
      <material name="iris_body"/>
    </visual>
    <visual name="motor_1">
      <origin xyz="-0.13 0.2 0.05" rpy="0 0 0"/>
      <geometry><cylinder radius="0.014" length="0.04"/></geometry>
      <material name="iris_body"/>
    </visual>
    <visual name="motor_2">
      <origin xyz="0.13 0.22 0.05" rpy="0 0 0"/>
      <geometry><cylinder radius="0.014" length="0.04"/></geometry>
      <material name="iris_body"/>
    </visual>
    <visual name="motor_3">
      <origin xyz="-0.13 -0.2 0.05" rpy="0 0 0"/>
      <geometry><cylinder radius="0.014" length="0.04"/></geometry>
      <material name="iris_body"/>
    </visual>

    <visual name="rotor_0">
      <origin xyz="0.13 -0.22 0.07" rpy="0 0 0"/>
      <geometry><cylinder radius="0.1" length="0.005"/></geometry>
      <material name="iris_front_rotor"/>
    </visual>
    <visual name="rotor_1">
      <origin xyz="-0.13 0.2 0.07" rpy="0 0 0"/>
      <geometry><cylinder radius="0.1" length="0.005"/></geometry>
      <material name="iris_rear_rotor"/>
    </visual>
    <visual name="rotor_2">
      <origin xyz="0.13 0.22 0.07" rpy="0 0 0"/>
      <geometry><cylinder radius="0.1" length="0.005"/></geometry>
      <material name="iris_front_rotor"/>
    </visual>
    <visual name="rotor_3">
      <origin xyz="-0.13 -0.2 0.07" rpy="0 0 0"/>
      <geometry><cylinder radius="0.1" length="0.005"/></geometry>
      <material name="iris_rear_rotor"/>
    </visual>
  </link>
</robot>
