<?xml version="1.0" encoding="utf-8"?>
<!--
  Franka Emika Panda + Panda gripper on the Rethink pedestal, as LIBERO simulates it (robosuite
  1.4.1 MountedPanda = robots/panda/robot.xml + grippers/panda_gripper.xml +
  mounts/rethink_mount.xml): the PhaseLoRA workbench twin. Written for this project from those
  MJCF files (numbers only; see README.md next to this file for the source of every value).
  MuJoCo body quaternions are converted to URDF rpy after normalisation, as MuJoCo normalises
  them (right_hand's "0.924 0 0 -0.383" is a -45.028 deg yaw, not -45).

  Root link `base` = robosuite's `robot0_base` (place it with the scene's base pose; LIBERO puts
  it at world (-0.66, 0, 0.912) on its tables). Links and joints keep the MJCF names without the
  `robot0_` / `gripper0_` prefixes.
  Workbench frames (fixed joints, no inertial):
    grasp_site  : robosuite's `gripper0_grip_site` (body `eef`, right_gripper + (0, 0, 0.097)),
                  the point OSC_POSE drives. +z = approach direction, +-x = finger closing axis
                  (the fingers slide along right_hand's y = grasp_site's -x).
    eye_in_hand : robosuite's `robot0_eye_in_hand` camera on right_hand, pos (0.05, 0, 0),
                  quat (0, 0.707108, 0.707108, 0), fovy 75 deg. MuJoCo cameras look along -z with
                  +y up, the workbench's (OpenGL) camera convention, so the frame is used as is.
  Fingers: finger_joint1 in [0, 0.04] m (leftfinger), finger_joint2 in [-0.04, 0] m mimics it with
  multiplier -1 (robosuite drives the two actuators with mirrored commands).
  <dynamics damping> = MuJoCo joint damping (LIBERO's MountedPanda values), <dynamics friction> =
  MuJoCo frictionloss; joint armature is not expressible in URDF and lives in panda.sim.toml.
  <limit effort> = the MuJoCo actuator ctrlrange (arm torque motors) / forcerange (finger servos).
  <limit velocity>: none in the MuJoCo model (MuJoCo enforces none), written as inf.
  Collision: convex hulls of robosuite's collision STLs (meshes/, MIT, see meshes/LICENSE; MuJoCo
  also collides with the convex hull of a mesh), the gripper's pad boxes, the mount's boxes and
  cylinder.
-->
<robot name="panda">
  <link name="base"/>

  <!-- RethinkMount: its root body sits at base + (0, 0, 0.01) (robosuite add_mount:
       base_offset - top_offset = 0 - (0, 0, -0.01)). -->
  <joint name="mount_joint" type="fixed">
    <origin xyz="0 0 0.01" rpy="0 0 0"/>
    <parent link="base"/>
    <child link="mount"/>
  </joint>
  <link name="mount"/>
  <joint name="mount_controller_box_joint" type="fixed">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="mount"/>
    <child link="mount_controller_box"/>
  </joint>
  <link name="mount_controller_box">
    <inertial>
      <origin xyz="-0.325 0 -0.38" rpy="0 0 0"/>
      <mass value="46.64"/>
      <inertia ixx="1.71363" ixy="0" ixz="0" iyy="1.27988" iyz="0" izz="0.809981"/>
    </inertial>
    <collision name="controller_box_col">
      <origin xyz="-0.325 0 -0.38" rpy="0 0 0"/>
      <geometry><box size="0.22 0.4 0.53"/></geometry>
    </collision>
  </link>
  <joint name="mount_pedestal_feet_joint" type="fixed">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="mount"/>
    <child link="mount_pedestal_feet"/>
  </joint>
  <link name="mount_pedestal_feet">
    <inertial>
      <origin xyz="-0.1225 0 -0.758" rpy="0 0 0"/>
      <mass value="167.09"/>
      <inertia ixx="8.16095" ixy="0" ixz="0" iyy="9.59375" iyz="0" izz="15.0785"/>
    </inertial>
    <collision name="pedestal_feet_col">
      <origin xyz="-0.1225 0 -0.758" rpy="0 0 0"/>
      <geometry><box size="0.77 0.7 0.31"/></geometry>
    </collision>
  </link>
  <joint name="mount_pedestal_joint" type="fixed">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="mount"/>
    <child link="mount_pedestal"/>
  </joint>
  <link name="mount_pedestal">
    <inertial>
      <origin xyz="0 0 0" rpy="-0.75373932148 -0.0037541581 1.566844758691"/>
      <mass value="60.864"/>
      <inertia ixx="6.0869" ixy="0" ixz="0" iyy="5.81635" iyz="0" izz="4.20915"/>
    </inertial>
    <collision name="pedestal_col">
      <origin xyz="-0.02 0 -0.29" rpy="0 0 0"/>
      <geometry><cylinder radius="0.18" length="0.62"/></geometry>
    </collision>
  </link>

  <!-- The arm (robots/panda/robot.xml). -->
  <joint name="link0_joint" type="fixed">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="base"/>
    <child link="link0"/>
  </joint>
  <link name="link0">
    <inertial>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <mass value="4"/>
      <inertia ixx="0.4" ixy="0" ixz="0" iyy="0.4" iyz="0" izz="0.4"/>
    </inertial>
    <collision name="link0_collision">
      <geometry><mesh filename="meshes/link0.stl"/></geometry>
    </collision>
  </link>
  <joint name="joint1" type="revolute">
    <origin xyz="0 0 0.333" rpy="0 0 0"/>
    <parent link="link0"/>
    <child link="link1"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="80" velocity="inf"/>
    <dynamics damping="0.1" friction="0.1"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0 0 -0.07" rpy="0 0 0"/>
      <mass value="3"/>
      <inertia ixx="0.3" ixy="0" ixz="0" iyy="0.3" iyz="0" izz="0.3"/>
    </inertial>
    <collision name="link1_collision">
      <geometry><mesh filename="meshes/link1.stl"/></geometry>
    </collision>
  </link>
  <joint name="joint2" type="revolute">
    <origin xyz="0 0 0" rpy="-1.570796326795 0 0"/>
    <parent link="link1"/>
    <child link="link2"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.7628" upper="1.7628" effort="80" velocity="inf"/>
    <dynamics damping="0.1" friction="0.1"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0 -0.1 0" rpy="0 0 0"/>
      <mass value="3"/>
      <inertia ixx="0.3" ixy="0" ixz="0" iyy="0.3" iyz="0" izz="0.3"/>
    </inertial>
    <collision name="link2_collision">
      <geometry><mesh filename="meshes/link2.stl"/></geometry>
    </collision>
  </link>
  <joint name="joint3" type="revolute">
    <origin xyz="0 -0.316 0" rpy="1.570796326795 0 0"/>
    <parent link="link2"/>
    <child link="link3"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="80" velocity="inf"/>
    <dynamics damping="0.1" friction="0.1"/>
  </joint>
  <link name="link3">
    <inertial>
      <origin xyz="0.04 0 -0.05" rpy="0 0 0"/>
      <mass value="2"/>
      <inertia ixx="0.2" ixy="0" ixz="0" iyy="0.2" iyz="0" izz="0.2"/>
    </inertial>
    <collision name="link3_collision">
      <geometry><mesh filename="meshes/link3.stl"/></geometry>
    </collision>
  </link>
  <joint name="joint4" type="revolute">
    <origin xyz="0.0825 0 0" rpy="1.570796326795 0 0"/>
    <parent link="link3"/>
    <child link="link4"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0718" upper="-0.0698" effort="80" velocity="inf"/>
    <dynamics damping="0.1" friction="0.1"/>
  </joint>
  <link name="link4">
    <inertial>
      <origin xyz="-0.04 0.05 0" rpy="0 0 0"/>
      <mass value="2"/>
      <inertia ixx="0.2" ixy="0" ixz="0" iyy="0.2" iyz="0" izz="0.2"/>
    </inertial>
    <collision name="link4_collision">
      <geometry><mesh filename="meshes/link4.stl"/></geometry>
    </collision>
  </link>
  <joint name="joint5" type="revolute">
    <origin xyz="-0.0825 0.384 0" rpy="-1.570796326795 0 0"/>
    <parent link="link4"/>
    <child link="link5"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="80" velocity="inf"/>
    <dynamics damping="0.1" friction="0.1"/>
  </joint>
  <link name="link5">
    <inertial>
      <origin xyz="0 0 -0.15" rpy="0 0 0"/>
      <mass value="2"/>
      <inertia ixx="0.2" ixy="0" ixz="0" iyy="0.2" iyz="0" izz="0.2"/>
    </inertial>
    <collision name="link5_collision">
      <geometry><mesh filename="meshes/link5.stl"/></geometry>
    </collision>
  </link>
  <joint name="joint6" type="revolute">
    <origin xyz="0 0 0" rpy="1.570796326795 0 0"/>
    <parent link="link5"/>
    <child link="link6"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.0175" upper="3.7525" effort="12" velocity="inf"/>
    <dynamics damping="0.01" friction="0.1"/>
  </joint>
  <link name="link6">
    <inertial>
      <origin xyz="0.06 0 0" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>
    </inertial>
    <collision name="link6_collision">
      <geometry><mesh filename="meshes/link6.stl"/></geometry>
    </collision>
  </link>
  <joint name="joint7" type="revolute">
    <origin xyz="0.088 0 0" rpy="1.570796326795 0 0"/>
    <parent link="link6"/>
    <child link="link7"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="12" velocity="inf"/>
    <dynamics damping="0.01" friction="0.1"/>
  </joint>
  <link name="link7">
    <inertial>
      <origin xyz="0 0 0.08" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.05" ixy="0" ixz="0" iyy="0.05" iyz="0" izz="0.05"/>
    </inertial>
    <collision name="link7_collision">
      <geometry><mesh filename="meshes/link7.stl"/></geometry>
    </collision>
  </link>
  <joint name="right_hand_joint" type="fixed">
    <origin xyz="0 0 0.1065" rpy="0 0 -0.785890787774"/>
    <parent link="link7"/>
    <child link="right_hand"/>
  </joint>
  <link name="right_hand">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.05" ixy="0" ixz="0" iyy="0.05" iyz="0" izz="0.05"/>
    </inertial>
  </link>
  <joint name="eye_in_hand_joint" type="fixed">
    <origin xyz="0.05 0 0" rpy="3.14159265359 0 1.570796326795"/>
    <parent link="right_hand"/>
    <child link="eye_in_hand"/>
  </joint>
  <link name="eye_in_hand"/>

  <!-- The gripper (grippers/panda_gripper.xml), merged under right_hand. -->
  <joint name="right_gripper_joint" type="fixed">
    <origin xyz="0 0 0" rpy="0 0 -1.570796326795"/>
    <parent link="right_hand"/>
    <child link="right_gripper"/>
  </joint>
  <link name="right_gripper">
    <inertial>
      <origin xyz="0 0 0.17" rpy="1.570796326795 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.09" ixy="0" ixz="0" iyy="0.07" iyz="0" izz="0.05"/>
    </inertial>
    <collision name="hand_collision">
      <origin xyz="0 0 0" rpy="0 0 1.570796326795"/>
      <geometry><mesh filename="meshes/hand.stl"/></geometry>
    </collision>
  </link>
  <joint name="grasp_site_joint" type="fixed">
    <origin xyz="0 0 0.097" rpy="0 0 0"/>
    <parent link="right_gripper"/>
    <child link="grasp_site"/>
  </joint>
  <link name="grasp_site"/>

  <joint name="finger_joint1" type="prismatic">
    <origin xyz="0 0 0.0524" rpy="0 0 1.570796326795"/>
    <parent link="right_gripper"/>
    <child link="leftfinger"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" effort="20" velocity="inf"/>
    <dynamics damping="100" friction="1"/>
  </joint>
  <link name="leftfinger">
    <inertial>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.005"/>
    </inertial>
    <collision name="finger1_collision">
      <geometry><mesh filename="meshes/finger.stl"/></geometry>
    </collision>
  </link>
  <joint name="finger_joint1_tip_joint" type="fixed">
    <origin xyz="0 0.0085 0.056" rpy="0 0 0"/>
    <parent link="leftfinger"/>
    <child link="finger_joint1_tip"/>
  </joint>
  <link name="finger_joint1_tip">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 3.14159265359"/>
      <mass value="0.01"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
    <collision name="finger1_pad_collision">
      <origin xyz="0 -0.005 -0.015" rpy="0 0 3.14159265359"/>
      <geometry><box size="0.016 0.008 0.016"/></geometry>
    </collision>
  </link>

  <joint name="finger_joint2" type="prismatic">
    <origin xyz="0 0 0.0524" rpy="0 0 1.570796326795"/>
    <parent link="right_gripper"/>
    <child link="rightfinger"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.04" upper="0" effort="20" velocity="inf"/>
    <dynamics damping="100" friction="1"/>
    <mimic joint="finger_joint1" multiplier="-1" offset="0"/>
  </joint>
  <link name="rightfinger">
    <inertial>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.005"/>
    </inertial>
    <collision name="finger2_collision">
      <origin xyz="0 0 0" rpy="0 0 3.14159265359"/>
      <geometry><mesh filename="meshes/finger.stl"/></geometry>
    </collision>
  </link>
  <joint name="finger_joint2_tip_joint" type="fixed">
    <origin xyz="0 -0.0085 0.056" rpy="0 0 0"/>
    <parent link="rightfinger"/>
    <child link="finger_joint2_tip"/>
  </joint>
  <link name="finger_joint2_tip">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 3.14159265359"/>
      <mass value="0.01"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
    <collision name="finger2_pad_collision">
      <origin xyz="0 0.005 -0.015" rpy="0 0 3.14159265359"/>
      <geometry><box size="0.016 0.008 0.016"/></geometry>
    </collision>
  </link>
</robot>
