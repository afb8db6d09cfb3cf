<?xml version="1.0"?>
<!-- A chain with offset origins, tilted axes, fixed joints folded in and a continuous joint. -->
<robot name="tilted">
  <link name="world"/>
  <link name="mount">
    <collision><origin xyz="0 0 0.05"/><geometry><box size="0.1 0.1 0.1"/></geometry></collision>
  </link>
  <joint name="mount_fixed" type="fixed">
    <parent link="world"/><child link="mount"/>
    <origin xyz="0.1 -0.2 0.3" rpy="0.1 0.2 0.3"/>
  </joint>
  <link name="a">
    <collision><origin xyz="0 0 0.1" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.2"/></geometry></collision>
  </link>
  <joint name="j1" type="revolute">
    <parent link="mount"/><child link="a"/>
    <origin xyz="0 0 0.1" rpy="0 0 0.5"/>
    <axis xyz="0.3 -0.2 0.9"/>
    <limit lower="-2.0" upper="2.5" effort="1" velocity="2.0"/>
  </joint>
  <link name="b">
    <collision><geometry><sphere radius="0.04"/></geometry></collision>
  </link>
  <joint name="j2" type="continuous">
    <parent link="a"/><child link="b"/>
    <origin xyz="0.05 0.02 0.2" rpy="-0.4 0.3 1.1"/>
    <axis xyz="1 1 0"/>
  </joint>
  <link name="b2"/>
  <joint name="b_fixed" type="fixed">
    <parent link="b"/><child link="b2"/>
    <origin xyz="0.0 0.15 0.0" rpy="0.7 0 0"/>
  </joint>
  <link name="c">
    <collision><origin xyz="0.1 0 0" rpy="0 1.5707963 0"/><geometry><cylinder radius="0.02" length="0.2"/></geometry></collision>
  </link>
  <joint name="j3" type="revolute">
    <parent link="b2"/><child link="c"/>
    <origin xyz="0.02 0.01 0.12" rpy="0 -0.6 0"/>
    <axis xyz="0 0.6 -0.8"/>
    <limit lower="-1.0" upper="1.0" effort="1" velocity="0"/>
  </joint>
  <link name="d"/>
  <joint name="j4" type="revolute">
    <parent link="c"/><child link="d"/>
    <origin xyz="0.2 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-1.5" upper="1.5" effort="1" velocity="1"/>
  </joint>
  <link name="tool"/>
  <joint name="tool_fixed" type="fixed">
    <parent link="d"/><child link="tool"/>
    <origin xyz="0.1 0.05 -0.03" rpy="0.2 0.1 0"/>
  </joint>
</robot>
