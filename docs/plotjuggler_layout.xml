<?xml version='1.0' encoding='UTF-8'?>
<root>
 <tabbed_widget name="Main Window" parent="main_window">
  <Tab tab_name="Figs. 3-6" containers="1">
   <Container>
    <DockSplitter orientation="-" sizes="0.200000;0.200000;0.200000;0.200000;0.200000" count="5">
     <DockArea name="Fig. 3: master and slave position (wall at x_w = 1.5 rad)">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0" right="1" bottom="0" top="1"/>
       <limitY/>
       <curve name="/teleop/view/master/desired/master_joint/position" color="#1f77b4"/>
       <curve name="/teleop/view/master/joint_states/master_joint/position" color="#d62728"/>
       <curve name="/teleop/view/slave/joint_states/slave_joint/position" color="#2ca02c"/>
      </plot>
     </DockArea>
     <DockArea name="Figs. 4-5: slave position and the delayed master it tracks (one Table 2 case per bag)">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0" right="1" bottom="0" top="1"/>
       <limitY/>
       <curve name="/teleop/view/slave/joint_states/slave_joint/position" color="#1f77b4"/>
       <curve name="/teleop/view/slave/master_delayed/master_joint/position" color="#d62728"/>
       <curve name="/teleop/view/master/desired/master_joint/position" color="#2ca02c"/>
      </plot>
     </DockArea>
     <DockArea name="Fig. 6: operator force and its estimate">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0" right="1" bottom="0" top="1"/>
       <limitY/>
       <curve name="/teleop/view/master/operator_force/wrench/torque/z" color="#1f77b4"/>
       <curve name="/teleop/view/master/operator_force_estimate/wrench/torque/z" color="#d62728"/>
      </plot>
     </DockArea>
     <DockArea name="Fig. 6: environment force and its estimate">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0" right="1" bottom="0" top="1"/>
       <limitY/>
       <curve name="/teleop/view/slave/environment_force/wrench/torque/z" color="#1f77b4"/>
       <curve name="/teleop/view/slave/environment_force_estimate/wrench/torque/z" color="#d62728"/>
      </plot>
     </DockArea>
     <DockArea name="Control torques">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0" right="1" bottom="0" top="1"/>
       <limitY/>
       <curve name="/teleop/view/master/joint_states/master_joint/effort" color="#1f77b4"/>
       <curve name="/teleop/view/slave/joint_states/slave_joint/effort" color="#d62728"/>
      </plot>
     </DockArea>
    </DockSplitter>
   </Container>
  </Tab>
  <currentTabIndex index="0"/>
 </tabbed_widget>
 <use_relative_time_offset enabled="1"/>
 <Plugins/>
 <customMathEquations/>
 <snippets/>
</root>
