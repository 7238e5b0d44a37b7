<?xml version="1.0"?>
<!-- One inertial slider (docs/model.md section 1), as slider_sim publishes it:
     joints named as in slider/joint_states ("slider", "piezo"), both prismatic along x
     and measured from the fixed frame "slider_base" (the joint states' frame_id).
     The "piezo" joint is the top face of the shear plate (the contact), x_a; the "slider"
     joint is the slider (the steel balls), x_s. Sizes from the paper: a 5 x 5 x 0.75 mm
     PZT-5A plate between 5 x 6 x 0.25 mm Cu-Be electrodes, two 2 mm balls; the 5 mm
     travel between the end stops is config/paper.yaml's slider.travel. -->
<robot name="inertial_slider">
  <material name="ceramic"><color rgba="0.85 0.80 0.60 1.0"/></material>
  <material name="copper"><color rgba="0.80 0.50 0.20 1.0"/></material>
  <material name="steel"><color rgba="0.70 0.70 0.75 1.0"/></material>

  <link name="slider_base">
    <visual>
      <!-- bottom electrode, fixed to the mounting block -->
      <origin xyz="0 0 0.000125"/>
      <geometry><box size="0.005 0.006 0.00025"/></geometry>
      <material name="copper"/>
    </visual>
  </link>

  <link name="piezo_top">
    <visual>
      <!-- the shear plate drawn below its top face, and the top electrode on it -->
      <origin xyz="0 0 -0.000375"/>
      <geometry><box size="0.005 0.005 0.00075"/></geometry>
      <material name="ceramic"/>
    </visual>
    <visual>
      <origin xyz="0 0 0.000125"/>
      <geometry><box size="0.005 0.006 0.00025"/></geometry>
      <material name="copper"/>
    </visual>
    <inertial>
      <!-- lumped actuator mass of config/paper.yaml (the FEM's one-mode reduction) -->
      <mass value="2.8355e-4"/>
      <inertia ixx="1e-12" ixy="0" ixz="0" iyy="1e-12" iyz="0" izz="1e-12"/>
    </inertial>
  </link>

  <joint name="piezo" type="prismatic">
    <!-- x_a: the plate's top face moves along x by d15 V (584 pm/V) -->
    <parent link="slider_base"/>
    <child link="piezo_top"/>
    <origin xyz="0 0 0.001"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.7e-7" upper="2.7e-7" effort="200" velocity="1.0"/>
  </joint>

  <link name="slider">
    <visual>
      <origin xyz="0 -0.00125 0.00125"/>
      <geometry><sphere radius="0.001"/></geometry>
      <material name="steel"/>
    </visual>
    <visual>
      <origin xyz="0 0.00125 0.00125"/>
      <geometry><sphere radius="0.001"/></geometry>
      <material name="steel"/>
    </visual>
    <inertial>
      <!-- two AISI 52100 balls of 2 mm (config/paper.yaml slider.mass) -->
      <mass value="6.54e-5"/>
      <inertia ixx="2.6e-11" ixy="0" ixz="0" iyy="2.6e-11" iyz="0" izz="2.6e-11"/>
    </inertial>
  </link>

  <joint name="slider" type="prismatic">
    <!-- x_s: the slider, between the end stops at +-2.5 mm -->
    <parent link="slider_base"/>
    <child link="slider"/>
    <origin xyz="0 0 0.00125"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.0025" upper="0.0025" effort="1" velocity="0.01"/>
  </joint>
</robot>
