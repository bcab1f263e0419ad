<?xml version="1.0"?>
<!-- written by scripts/make_hexapod_urdf.py -->
<robot name="hexapod">
  <link name="base"/>
  <link name="u1_cross"/>
  <link name="leg1_body"/>
  <link name="leg1_tip"/>
  <joint name="u1_x" type="revolute">
    <parent link="base"/>
    <child link="u1_cross"/>
    <origin xyz="0.48907380036690284 -0.10395584540887967 0.0" rpy="0.41919042175947213 -0.0 -1.1794138311848554"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1" upper="1" effort="1000" velocity="1"/>
  </joint>
  <joint name="u1_y" type="revolute">
    <parent link="u1_cross"/>
    <child link="leg1_body"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="1000" velocity="1"/>
  </joint>
  <joint name="leg1" type="prismatic">
    <parent link="leg1_body"/>
    <child link="leg1_tip"/>
    <origin xyz="0.0 0.0 0.7663516827720258" rpy="0.0 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.15" upper="0.15" effort="1000" velocity="1"/>
  </joint>
  <link name="u2_cross"/>
  <link name="leg2_body"/>
  <link name="leg2_tip"/>
  <joint name="u2_x" type="revolute">
    <parent link="base"/>
    <child link="u2_cross"/>
    <origin xyz="0.48907380036690284 0.10395584540887967 0.0" rpy="0.41919042175947213 -0.0 -1.962178822404938"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1" upper="1" effort="1000" velocity="1"/>
  </joint>
  <joint name="u2_y" type="revolute">
    <parent link="u2_cross"/>
    <child link="leg2_body"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="1000" velocity="1"/>
  </joint>
  <joint name="leg2" type="prismatic">
    <parent link="leg2_body"/>
    <child link="leg2_tip"/>
    <origin xyz="0.0 0.0 0.7663516827720258" rpy="0.0 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.15" upper="0.15" effort="1000" velocity="1"/>
  </joint>
  <link name="u3_cross"/>
  <link name="leg3_body"/>
  <link name="leg3_tip"/>
  <joint name="u3_x" type="revolute">
    <parent link="base"/>
    <child link="u3_cross"/>
    <origin xyz="-0.15450849718747356 0.4755282581475768 0.0" rpy="0.4191904217594721 0.0 0.9149812712083397"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1" upper="1" effort="1000" velocity="1"/>
  </joint>
  <joint name="u3_y" type="revolute">
    <parent link="u3_cross"/>
    <child link="leg3_body"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="1000" velocity="1"/>
  </joint>
  <joint name="leg3" type="prismatic">
    <parent link="leg3_body"/>
    <child link="leg3_tip"/>
    <origin xyz="0.0 0.0 0.7663516827720258" rpy="0.0 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.15" upper="0.15" effort="1000" velocity="1"/>
  </joint>
  <link name="u4_cross"/>
  <link name="leg4_body"/>
  <link name="leg4_tip"/>
  <joint name="u4_x" type="revolute">
    <parent link="base"/>
    <child link="u4_cross"/>
    <origin xyz="-0.33456530317942895 0.37157241273869723 0.0" rpy="0.41919042175947213 0.0 0.13221627998825702"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1" upper="1" effort="1000" velocity="1"/>
  </joint>
  <joint name="u4_y" type="revolute">
    <parent link="u4_cross"/>
    <child link="leg4_body"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="1000" velocity="1"/>
  </joint>
  <joint name="leg4" type="prismatic">
    <parent link="leg4_body"/>
    <child link="leg4_tip"/>
    <origin xyz="0.0 0.0 0.7663516827720258" rpy="0.0 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.15" upper="0.15" effort="1000" velocity="1"/>
  </joint>
  <link name="u5_cross"/>
  <link name="leg5_body"/>
  <link name="leg5_tip"/>
  <joint name="u5_x" type="revolute">
    <parent link="base"/>
    <child link="u5_cross"/>
    <origin xyz="-0.33456530317942923 -0.371572412738697 0.0" rpy="0.41919042175947213 -0.0 3.0093763736015355"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1" upper="1" effort="1000" velocity="1"/>
  </joint>
  <joint name="u5_y" type="revolute">
    <parent link="u5_cross"/>
    <child link="leg5_body"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="1000" velocity="1"/>
  </joint>
  <joint name="leg5" type="prismatic">
    <parent link="leg5_body"/>
    <child link="leg5_tip"/>
    <origin xyz="0.0 0.0 0.7663516827720258" rpy="0.0 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.15" upper="0.15" effort="1000" velocity="1"/>
  </joint>
  <link name="u6_cross"/>
  <link name="leg6_body"/>
  <link name="leg6_tip"/>
  <joint name="u6_x" type="revolute">
    <parent link="base"/>
    <child link="u6_cross"/>
    <origin xyz="-0.15450849718747378 -0.47552825814757677 0.0" rpy="0.41919042175947213 -0.0 2.226611382381453"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1" upper="1" effort="1000" velocity="1"/>
  </joint>
  <joint name="u6_y" type="revolute">
    <parent link="u6_cross"/>
    <child link="leg6_body"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="1000" velocity="1"/>
  </joint>
  <joint name="leg6" type="prismatic">
    <parent link="leg6_body"/>
    <child link="leg6_tip"/>
    <origin xyz="0.0 0.0 0.7663516827720258" rpy="0.0 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.15" upper="0.15" effort="1000" velocity="1"/>
  </joint>
  <link name="s1_a"/>
  <link name="s1_b"/>
  <link name="s1_c"/>
  <link name="platform"/>
  <link name="tool"/>
  <joint name="s1_x" type="revolute">
    <parent link="leg1_tip"/>
    <child link="s1_a"/>
    <origin xyz="0.0 0.0 0.0" rpy="-0.1683729434769801 0.3857382159673764 1.1464562271560064"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.2" upper="1.2" effort="1000" velocity="1"/>
  </joint>
  <joint name="s1_y" type="revolute">
    <parent link="s1_a"/>
    <child link="s1_b"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.2" upper="1.2" effort="1000" velocity="1"/>
  </joint>
  <joint name="s1_z" type="revolute">
    <parent link="s1_b"/>
    <child link="s1_c"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.2" upper="1.2" effort="1000" velocity="1"/>
  </joint>
  <joint name="platform_joint" type="fixed">
    <parent link="s1_c"/>
    <child link="platform"/>
    <origin xyz="-0.2007391819076575 0.22294344764321825 -0.0" rpy="0.0 0.0 0.0"/>
  </joint>
  <joint name="tool_joint" type="fixed">
    <parent link="platform"/>
    <child link="tool"/>
    <origin xyz="0.0 0.0 0.1" rpy="0.0 0.0 0.0"/>
  </joint>
  <link name="platform_anchor2"/>
  <joint name="anchor2" type="fixed">
    <parent link="platform"/>
    <child link="platform_anchor2"/>
    <origin xyz="0.2007391819076575 0.22294344764321825 0.0" rpy="0.0 0.0 0.0"/>
  </joint>
  <link name="platform_anchor3"/>
  <joint name="anchor3" type="fixed">
    <parent link="platform"/>
    <child link="platform_anchor3"/>
    <origin xyz="0.09270509831248423 0.285316954888546 0.0" rpy="0.0 0.0 0.0"/>
  </joint>
  <link name="platform_anchor4"/>
  <joint name="anchor4" type="fixed">
    <parent link="platform"/>
    <child link="platform_anchor4"/>
    <origin xyz="-0.2934442802201417 0.06237350724532792 0.0" rpy="0.0 0.0 0.0"/>
  </joint>
  <link name="platform_anchor5"/>
  <joint name="anchor5" type="fixed">
    <parent link="platform"/>
    <child link="platform_anchor5"/>
    <origin xyz="-0.2934442802201417 -0.06237350724532772 0.0" rpy="0.0 0.0 0.0"/>
  </joint>
  <link name="platform_anchor6"/>
  <joint name="anchor6" type="fixed">
    <parent link="platform"/>
    <child link="platform_anchor6"/>
    <origin xyz="0.09270509831248416 -0.2853169548885461 0.0" rpy="0.0 0.0 0.0"/>
  </joint>
</robot>
