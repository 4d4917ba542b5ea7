<?xml version="1.0"?>
<!-- Fuzz seed: every geometry kind, meshes from the fixture fold2 1"/></geometry></collision>
  </link>
  <link name="arm">
    <inertial><mass value="1"/><inertia ixx="-4e-9" ixy="0" ixz="0" iyy="0.0042" iyz="0"nsor"/>
  <joint name="shoulder" type="revolute"><parent link="base"/><chilnk="arm"/>
    <origin xyz="0 0.1 0.2" rpy="0.1 0 0"/><axis xz="0 1 0"/>
    <limit lower="-1" upper="1" effort="10" velocity="2"/><lynamics damping="0.1" friction="0.2"/></joint>
  <joint name="wrist" type="continuous"><parent link="arm"/><child link="hand"/><axis xyz="1 0 0"/></joint>
  <joint name="finger_joint" type="prismatic"><parent link="hand"/><child link="finger"/>
    <axis xyz="0 0 1"/><limit lower="0" upper="0.02" effort="1" velocity="0.1"/>
    <mimic joint="wrist" multiplier="0.01" offset="0.001"/></joint>
  <joint name="sensor_j</joint>
</robot>
