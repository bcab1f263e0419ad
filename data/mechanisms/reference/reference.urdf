<?xml version="1.0"?>
<!-- written by scripts/make_reference_urdf.py -->
<robot name="reference">
  <link name="base"/>
  <link name="model"/>
  <joint name="model_frame" type="fixed">
    <parent link="base"/>
    <child link="model"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
  </joint>
  <link name="rail1"/>
  <link name="slider1"/>
  <joint name="rail1" type="fixed">
    <parent link="model"/>
    <child link="rail1"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 1.5707963267948966"/>
  </joint>
  <joint name="g1" type="prismatic">
    <parent link="rail1"/>
    <child link="slider1"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0.0" upper="0.46" effort="1000" velocity="1"/>
  </joint>
  <link name="u1_cross"/>
  <link name="rod1"/>
  <link name="u1_cross2"/>
  <link name="u1_end"/>
  <link name="platform"/>
  <link name="tool"/>
  <link name="platform_anchor2"/>
  <link name="platform_anchor3"/>
  <joint name="u1_x" type="continuous">
    <parent link="slider1"/>
    <child link="u1_cross"/>
    <origin xyz="0.0 0.0 0.1" rpy="0.0 0.0 0.0"/>
    <axis xyz="1 0 0"/>
  </joint>
  <joint name="u1_y" type="continuous">
    <parent link="u1_cross"/>
    <child link="rod1"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <joint name="u1_c" type="continuous">
    <parent link="rod1"/>
    <child link="u1_cross2"/>
    <origin xyz="0.0 0.0 0.6" rpy="0.0 0.0 0.0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <joint name="u1_d" type="continuous">
    <parent link="u1_cross2"/>
    <child link="u1_end"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="1 0 0"/>
  </joint>
  <joint name="platform_joint" type="fixed">
    <parent link="u1_end"/>
    <child link="platform"/>
    <origin xyz="-0.1 -6.123233995736766e-18 -0.0" rpy="0.0 0.0 -1.5707963267948966"/>
  </joint>
  <joint name="tool_joint" type="fixed">
    <parent link="platform"/>
    <child link="tool"/>
    <origin xyz="0.0 0.0 0.08" rpy="0.0 0.0 0.0"/>
  </joint>
  <joint name="anchor2" type="fixed">
    <parent link="platform"/>
    <child link="platform_anchor2"/>
    <origin xyz="0.15 -0.05 0.0" rpy="0.0 0.0 0.0"/>
  </joint>
  <joint name="anchor3" type="fixed">
    <parent link="platform"/>
    <child link="platform_anchor3"/>
    <origin xyz="-0.15 -0.05 0.0" rpy="0.0 0.0 0.0"/>
  </joint>
  <link name="rail2"/>
  <link name="slider2"/>
  <joint name="rail2" type="fixed">
    <parent link="model"/>
    <child link="rail2"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.7853981633974483"/>
  </joint>
  <joint name="g2" type="prismatic">
    <parent link="rail2"/>
    <child link="slider2"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0.28" upper="0.64" effort="1000" velocity="1"/>
  </joint>
  <link name="link2_bd"/>
  <link name="link2_dc"/>
  <link name="limb2_f_anchor"/>
  <link name="limb2_c"/>
  <link name="link2_e"/>
  <link name="limb2_f"/>
  <joint name="r2" type="continuous">
    <parent link="slider2"/>
    <child link="link2_bd"/>
    <origin xyz="0.0 0.0 0.1" rpy="0.0 0.0 0.0"/>
    <axis xyz="1 0 0"/>
  </joint>
  <joint name="d2" type="continuous">
    <parent link="link2_bd"/>
    <child link="link2_dc"/>
    <origin xyz="0.0 0.0 0.442" rpy="0.0 0.0 0.0"/>
    <axis xyz="1 0 0"/>
  </joint>
  <joint name="c2tip" type="fixed">
    <parent link="link2_dc"/>
    <child link="limb2_c"/>
    <origin xyz="0.0 0.0 0.245" rpy="0.0 0.0 0.0"/>
  </joint>
  <joint name="f2" type="fixed">
    <parent link="link2_dc"/>
    <child link="limb2_f_anchor"/>
    <origin xyz="0.0 0.0 -0.1" rpy="0.0 0.0 0.0"/>
  </joint>
  <joint name="e2" type="continuous">
    <parent link="link2_bd"/>
    <child link="link2_e"/>
    <origin xyz="0.0 0.0 0.242" rpy="0.0 0.0 0.0"/>
    <axis xyz="1 0 0"/>
  </joint>
  <joint name="g4" type="prismatic">
    <parent link="link2_e"/>
    <child link="limb2_f"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.14" upper="0.3" effort="1000" velocity="1"/>
  </joint>
  <link name="rail3"/>
  <link name="slider3"/>
  <joint name="rail3" type="fixed">
    <parent link="model"/>
    <child link="rail3"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 2.356194490192345"/>
  </joint>
  <joint name="g3" type="prismatic">
    <parent link="rail3"/>
    <child link="slider3"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0.28" upper="0.64" effort="1000" velocity="1"/>
  </joint>
  <link name="link3_bd"/>
  <link name="link3_dc"/>
  <link name="limb3_f_anchor"/>
  <link name="limb3_c"/>
  <link name="link3_e"/>
  <link name="limb3_f"/>
  <joint name="r3" type="continuous">
    <parent link="slider3"/>
    <child link="link3_bd"/>
    <origin xyz="0.0 0.0 0.1" rpy="0.0 0.0 0.0"/>
    <axis xyz="1 0 0"/>
  </joint>
  <joint name="d3" type="continuous">
    <parent link="link3_bd"/>
    <child link="link3_dc"/>
    <origin xyz="0.0 0.0 0.442" rpy="0.0 0.0 0.0"/>
    <axis xyz="1 0 0"/>
  </joint>
  <joint name="c3tip" type="fixed">
    <parent link="link3_dc"/>
    <child link="limb3_c"/>
    <origin xyz="0.0 0.0 0.245" rpy="0.0 0.0 0.0"/>
  </joint>
  <joint name="f3" type="fixed">
    <parent link="link3_dc"/>
    <child link="limb3_f_anchor"/>
    <origin xyz="0.0 0.0 -0.1" rpy="0.0 0.0 0.0"/>
  </joint>
  <joint name="e3" type="continuous">
    <parent link="link3_bd"/>
    <child link="link3_e"/>
    <origin xyz="0.0 0.0 0.242" rpy="0.0 0.0 0.0"/>
    <axis xyz="1 0 0"/>
  </joint>
  <joint name="g5" type="prismatic">
    <parent link="link3_e"/>
    <child link="limb3_f"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.14" upper="0.3" effort="1000" velocity="1"/>
  </joint>
</robot>
