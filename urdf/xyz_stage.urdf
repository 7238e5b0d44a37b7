<?xml version="1.0"?>
<!-- The XYZ stack of config/xyz_stage.yaml as slider_sim publishes it for a stage file:
     joints named as in slider/joint_states (the sliders under their axis names "x",
     "y", "z", the plates' top faces as "x_piezo", "y_piezo", "z_piezo"), all prismatic.
     The root link "slider_base" is the joint states' frame_id. Axis x is mounted on the
     base; y's base rides on x's slider; z's base on y's slider, turned so that its
     sliding direction is +z (up, slider.incline 90). Each axis is the paper's device
     (docs/model.md section 1): a 5 x 5 x 0.75 mm PZT-5A plate between 5 x 6 x 0.25 mm
     Cu-Be electrodes on a 6 x 6 x 2 mm aluminium block, two 2 mm balls; the holder on
     top is 5 x 5 x 1 mm copper. Travel +-2.5 mm (slider.travel 5 mm). Masses are
     config/xyz_stage.yaml's. urdf/lab_stage.urdf links here: config/lab_stage.yaml is the
     same stack with a laboratory's non-idealities (its joints and limits are these). -->
<robot name="xyz_stage">
  <material name="ceramic"><color rgba="0.85 0.80 0.60 1.0"/></material>
  <material name="copper"><color rgba="0.80 0.50 0.20 1.0"/></material>
  <material name="steel"><color rgba="0.70 0.70 0.75 1.0"/></material>
  <material name="aluminium"><color rgba="0.75 0.78 0.80 1.0"/></material>

  <link name="slider_base">
    <visual>
      <!-- x's mounting block and bottom electrode, fixed -->
      <origin xyz="0 0 -0.001"/>
      <geometry><box size="0.006 0.006 0.002"/></geometry>
      <material name="aluminium"/>
    </visual>
  </link>

  <!-- ===== axis x: along +x, on the base ===== -->
  <link name="x_piezo_top">
    <visual>
      <origin xyz="0 0 -0.000375"/>
      <geometry><box size="0.005 0.005 0.00075"/></geometry>
      <material name="ceramic"/>
    </visual>
    <inertial>
      <mass value="2.8355e-4"/>
      <inertia ixx="1e-12" ixy="0" ixz="0" iyy="1e-12" iyz="0" izz="1e-12"/>
    </inertial>
  </link>
  <joint name="x_piezo" type="prismatic">
    <parent link="slider_base"/>
    <child link="x_piezo_top"/>
    <origin xyz="0 0 0.001"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.7e-7" upper="2.7e-7" effort="200" velocity="1.0"/>
  </joint>
  <link name="x">
    <visual>
      <origin xyz="0 0 0.00125"/>
      <geometry><sphere radius="0.001"/></geometry>
      <material name="steel"/>
    </visual>
    <inertial>
      <!-- the balls; the payload (upper axes, holder) are the links above -->
      <mass value="6.54e-5"/>
      <inertia ixx="2.6e-11" ixy="0" ixz="0" iyy="2.6e-11" iyz="0" izz="2.6e-11"/>
    </inertial>
  </link>
  <joint name="x" type="prismatic">
    <parent link="slider_base"/>
    <child link="x"/>
    <origin xyz="0 0 0.00125"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.0025" upper="0.0025" effort="1" velocity="0.01"/>
  </joint>

  <!-- ===== axis y: along +y, its block on x's balls ===== -->
  <link name="y_base">
    <visual>
      <origin xyz="0 0 0.001"/>
      <geometry><box size="0.006 0.006 0.002"/></geometry>
      <material name="aluminium"/>
    </visual>
    <inertial>
      <!-- block, plate and electrodes of one axis module: 4.635e-4 kg -->
      <mass value="4.635e-4"/>
      <inertia ixx="3e-12" ixy="0" ixz="0" iyy="3e-12" iyz="0" izz="3e-12"/>
    </inertial>
  </link>
  <joint name="x_to_y" type="fixed">
    <parent link="x"/>
    <child link="y_base"/>
    <origin xyz="0 0 0.001"/>
  </joint>
  <link name="y_piezo_top">
    <visual>
      <origin xyz="0 0 -0.000375"/>
      <geometry><box size="0.005 0.005 0.00075"/></geometry>
      <material name="ceramic"/>
    </visual>
  </link>
  <joint name="y_piezo" type="prismatic">
    <parent link="y_base"/>
    <child link="y_piezo_top"/>
    <origin xyz="0 0 0.003"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.7e-7" upper="2.7e-7" effort="200" velocity="1.0"/>
  </joint>
  <link name="y">
    <visual>
      <origin xyz="0 0 0.00125"/>
      <geometry><sphere radius="0.001"/></geometry>
      <material name="steel"/>
    </visual>
    <inertial>
      <mass value="6.54e-5"/>
      <inertia ixx="2.6e-11" ixy="0" ixz="0" iyy="2.6e-11" iyz="0" izz="2.6e-11"/>
    </inertial>
  </link>
  <joint name="y" type="prismatic">
    <parent link="y_base"/>
    <child link="y"/>
    <origin xyz="0 0 0.00325"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.0025" upper="0.0025" effort="1" velocity="0.01"/>
  </joint>

  <!-- ===== axis z: along +z (up), its block on y's balls, stood on its side ===== -->
  <link name="z_base">
    <visual>
      <origin xyz="0 0 0.003"/>
      <geometry><box size="0.002 0.006 0.006"/></geometry>
      <material name="aluminium"/>
    </visual>
    <inertial>
      <mass value="4.635e-4"/>
      <inertia ixx="3e-12" ixy="0" ixz="0" iyy="3e-12" iyz="0" izz="3e-12"/>
    </inertial>
  </link>
  <joint name="y_to_z" type="fixed">
    <parent link="y"/>
    <child link="z_base"/>
    <origin xyz="0 0 0.001"/>
  </joint>
  <link name="z_piezo_top">
    <visual>
      <origin xyz="-0.000375 0 0"/>
      <geometry><box size="0.00075 0.005 0.005"/></geometry>
      <material name="ceramic"/>
    </visual>
  </link>
  <joint name="z_piezo" type="prismatic">
    <parent link="z_base"/>
    <child link="z_piezo_top"/>
    <origin xyz="0.002 0 0.003"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.7e-7" upper="2.7e-7" effort="200" velocity="1.0"/>
  </joint>
  <link name="z">
    <visual>
      <origin xyz="0.00125 0 0"/>
      <geometry><sphere radius="0.001"/></geometry>
      <material name="steel"/>
    </visual>
    <visual>
      <!-- the sample holder, 5 x 5 x 1 mm copper -->
      <origin xyz="0.003 0 0"/>
      <geometry><box size="0.001 0.005 0.005"/></geometry>
      <material name="copper"/>
    </visual>
    <inertial>
      <!-- balls 6.54e-5 kg + holder 2.24e-4 kg -->
      <mass value="2.894e-4"/>
      <inertia ixx="1e-10" ixy="0" ixz="0" iyy="1e-10" iyz="0" izz="1e-10"/>
    </inertial>
  </link>
  <joint name="z" type="prismatic">
    <parent link="z_base"/>
    <child link="z"/>
    <origin xyz="0.002 0 0.003"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.0025" upper="0.0025" effort="1" velocity="0.01"/>
  </joint>
</robot>
