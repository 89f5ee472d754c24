<?xml version="1.0" encoding="utf-8"?>
<!--
  AgileX PiPER 6-DoF arm with the standard 70 mm parallel gripper: the PhaseLoRA workbench twin.

  Written for this project from published facts (see README.md next to this file for the source
  of every number). Kinematics: current "new DH" parameterisation (piper_sdk dh_is_offset=1, arm
  firmware >= S-V1.6-3), identical to agilexrobotics/agx_arm_urdf @ 1ee5659d. Joint limits: SDK.
  Masses / centres of mass: the official hand-edited values. Inertia tensors: NOT the official ones
  (those are inconsistent with the link sizes, several look like they are about the joint frame,
  link6's needs a 0.46 m radius); ours are solid cuboids of each link's mesh bounding box (or a
  disk for link6) with the official mass, about the official COM. Collision: primitives only.

  Frames added for the workbench (no inertial, attached by fixed joints, merged into link6's body):
    grasp_site   : link6 + (0, 0, 0.1058), same axes as link6: midway between the centres of the
                   two finger pads (the pad centre is 30 mm back from the fingertip at 0.1358).
                   +z = approach direction, +-y = finger closing axis.
    camera_mount : wrist camera optical frame, OpenGL convention: the camera looks along its local
                   -z, +y is image up, +x image right. At link6 (-0.075, 0, 0.03), viewing
                   direction tilted 0.3 rad from link6 +z towards the gripper axis (+x).
  Fingers: gripper_joint1 in [0, 0.035] m (opening = 2 q, q = 0 closed), gripper_joint2 mimics it
  with multiplier -1.
-->
<robot name="piper">
  <link name="base_link">
    <inertial>
      <origin xyz="-0.0047364 2.568e-05 0.0414515" rpy="0 0 0"/>
      <mass value="1.02"/>
      <inertia ixx="1.1727e-03" ixy="0" ixz="0" iyy="1.4617e-03" iyz="0" izz="1.3771e-03"/>
    </inertial>
    <collision name="base_box">
      <origin xyz="-0.009 0 0.043" rpy="0 0 0"/>
      <geometry><box size="0.098 0.080 0.086"/></geometry>
    </collision>
  </link>

  <joint name="joint1" type="revolute">
    <origin xyz="0 0 0.123" rpy="0 0 0"/>
    <parent link="base_link"/>
    <child link="link1"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.6179938" upper="2.6179938" effort="32" velocity="3"/>
    <dynamics damping="0.1" friction="0.1"/>
  </joint>

  <link name="link1">
    <inertial>
      <origin xyz="0.00032 -0.00041 -0.00348" rpy="0 0 0"/>
      <mass value="0.71"/>
      <inertia ixx="6.7527e-04" ixy="0" ixz="0" iyy="6.2202e-04" iyz="0" izz="6.6669e-04"/>
    </inertial>
    <collision name="link1_ball">
      <origin xyz="0 0.002 -0.007" rpy="0 0 0"/>
      <geometry><sphere radius="0.04"/></geometry>
    </collision>
  </link>

  <joint name="joint2" type="revolute">
    <origin xyz="0 0 0" rpy="1.5707963 -0.1357866 -3.1415926"/>
    <parent link="link1"/>
    <child link="link2"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="3.1415926" effort="32" velocity="3"/>
    <dynamics damping="0.1" friction="0.1"/>
  </joint>

  <link name="link2">
    <inertial>
      <origin xyz="0.21852 -0.00861 0.00126" rpy="0 0 0"/>
      <mass value="1.16"/>
      <inertia ixx="1.8191e-03" ixy="0" ixz="0" iyy="1.2616e-02" iyz="0" izz="1.2616e-02"/>
    </inertial>
    <collision name="upper_arm">
      <origin xyz="0.14 -0.012 0" rpy="0 1.5707963 0"/>
      <geometry><capsule radius="0.05" length="0.24"/></geometry>
    </collision>
  </link>

  <joint name="joint3" type="revolute">
    <origin xyz="0.28503 0 0" rpy="0 0 -1.7938494"/>
    <parent link="link2"/>
    <child link="link3"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597" upper="0" effort="32" velocity="3"/>
    <dynamics damping="0.1" friction="0.1"/>
  </joint>

  <link name="link3">
    <inertial>
      <origin xyz="-0.01999 -0.14808 -0.00053" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="2.7744e-03" ixy="0" ixz="0" iyy="5.8154e-04" iyz="0" izz="2.8092e-03"/>
    </inertial>
    <collision name="forearm">
      <origin xyz="-0.02 -0.095 0" rpy="1.5707963 0 0"/>
      <geometry><capsule radius="0.04" length="0.17"/></geometry>
    </collision>
  </link>

  <joint name="joint4" type="revolute">
    <origin xyz="-0.02198 -0.25075 0" rpy="1.5707963 0 0"/>
    <parent link="link3"/>
    <child link="link4"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.7453292" upper="1.7453292" effort="8" velocity="3"/>
    <dynamics damping="0.1" friction="0.1"/>
  </joint>

  <link name="link4">
    <inertial>
      <origin xyz="0.00013 -0.00076 -0.00394" rpy="0 0 0"/>
      <mass value="0.38"/>
      <inertia ixx="2.4754e-04" ixy="0" ixz="0" iyy="2.5539e-04" iyz="0" izz="2.4352e-04"/>
    </inertial>
    <collision name="wrist1_ball">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.033"/></geometry>
    </collision>
  </link>

  <joint name="joint5" type="revolute">
    <origin xyz="0 0 0" rpy="-1.5707963 0 0"/>
    <parent link="link4"/>
    <child link="link5"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.2217304" upper="1.2217304" effort="8" velocity="3"/>
    <dynamics damping="0.1" friction="0.1"/>
  </joint>

  <link name="link5">
    <inertial>
      <origin xyz="0.00018 -0.06104 -0.00227" rpy="0 0 0"/>
      <mass value="0.383"/>
      <inertia ixx="5.3355e-04" ixy="0" ixz="0" iyy="2.3366e-04" iyz="0" izz="5.2969e-04"/>
    </inertial>
    <collision name="wrist2">
      <origin xyz="0 -0.035 0" rpy="1.5707963 0 0"/>
      <geometry><capsule radius="0.03" length="0.05"/></geometry>
    </collision>
  </link>

  <joint name="joint6" type="revolute">
    <origin xyz="8.8259e-05 -0.091 0" rpy="1.5707963 0 0"/>
    <parent link="link5"/>
    <child link="link6"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0943951" upper="2.0943951" effort="8" velocity="3"/>
    <dynamics damping="0.1" friction="0.1"/>
  </joint>

  <!-- link6 is the flange (J6 output, the SDK's end-pose frame). -->
  <link name="link6">
    <inertial>
      <origin xyz="-0.00003 0.00006 -0.002" rpy="0 0 0"/>
      <mass value="0.007"/>
      <inertia ixx="5.4527e-07" ixy="0" ixz="0" iyy="5.4527e-07" iyz="0" izz="1.0719e-06"/>
    </inertial>
    <collision name="flange">
      <origin xyz="0 0 -0.002" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0175" length="0.004"/></geometry>
    </collision>
  </link>

  <joint name="gripper_base_joint" type="fixed">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="link6"/>
    <child link="gripper_base"/>
  </joint>

  <link name="gripper_base">
    <inertial>
      <origin xyz="-0.0001838 8.05e-05 0.0321437" rpy="0 0 0"/>
      <mass value="0.45"/>
      <inertia ixx="1.1769e-03" ixy="0" ixz="0" iyy="3.7928e-04" iyz="0" izz="1.2195e-03"/>
    </inertial>
    <collision name="gripper_body">
      <origin xyz="-0.0045 0 0.0335" rpy="0 0 0"/>
      <geometry><box size="0.075 0.164 0.067"/></geometry>
    </collision>
  </link>

  <!-- Finger frames: origin on the inner (contact) face at the fingertip; local +z is the slide
       axis pointing outwards (finger 1: link6 -y, finger 2: link6 +y), local -y runs from the tip
       back towards the palm (link6 -z). -->
  <joint name="gripper_joint1" type="prismatic">
    <origin xyz="0 0 0.1358" rpy="1.5707963 0 0"/>
    <parent link="gripper_base"/>
    <child link="gripper_link1"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="0.035" effort="10" velocity="1"/>
    <dynamics damping="0.1" friction="0"/>
  </joint>

  <link name="gripper_link1">
    <inertial>
      <origin xyz="0.00065 -0.04919 0.00972" rpy="0 0 0"/>
      <mass value="0.025"/>
      <inertia ixx="1.3655e-05" ixy="0" ixz="0" iyy="7.9964e-06" iyz="0" izz="1.8726e-05"/>
    </inertial>
    <collision name="finger1_pad">
      <origin xyz="0 -0.030 0.0025" rpy="0 0 0"/>
      <geometry><box size="0.028 0.060 0.005"/></geometry>
    </collision>
    <collision name="finger1_body">
      <origin xyz="0 -0.03825 0.01575" rpy="0 0 0"/>
      <geometry><box size="0.040 0.0765 0.0215"/></geometry>
    </collision>
  </link>

  <joint name="gripper_joint2" type="prismatic">
    <origin xyz="0 0 0.1358" rpy="1.5707963 0 -3.1415926"/>
    <parent link="gripper_base"/>
    <child link="gripper_link2"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-0.035" upper="0" effort="10" velocity="1"/>
    <dynamics damping="0.1" friction="0"/>
    <mimic joint="gripper_joint1" multiplier="-1" offset="0"/>
  </joint>

  <link name="gripper_link2">
    <inertial>
      <origin xyz="0.00065 -0.04919 0.00972" rpy="0 0 0"/>
      <mass value="0.025"/>
      <inertia ixx="1.3655e-05" ixy="0" ixz="0" iyy="7.9964e-06" iyz="0" izz="1.8726e-05"/>
    </inertial>
    <collision name="finger2_pad">
      <origin xyz="0 -0.030 0.0025" rpy="0 0 0"/>
      <geometry><box size="0.028 0.060 0.005"/></geometry>
    </collision>
    <collision name="finger2_body">
      <origin xyz="0 -0.03825 0.01575" rpy="0 0 0"/>
      <geometry><box size="0.040 0.0765 0.0215"/></geometry>
    </collision>
  </link>

  <joint name="grasp_site_joint" type="fixed">
    <origin xyz="0 0 0.1058" rpy="0 0 0"/>
    <parent link="link6"/>
    <child link="grasp_site"/>
  </joint>
  <link name="grasp_site"/>

  <joint name="camera_mount_joint" type="fixed">
    <origin xyz="-0.075 0 0.03" rpy="2.8415927 0 -1.5707963"/>
    <parent link="link6"/>
    <child link="camera_mount"/>
  </joint>
  <link name="camera_mount"/>
</robot>
