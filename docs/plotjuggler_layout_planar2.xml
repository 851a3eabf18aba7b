<?xml version='1.0' encoding='UTF-8'?>
<root>
 <tabbed_widget name="Main Window" parent="main_window">
  <Tab tab_name="2-DOF arms" containers="1">
   <Container>
    <DockSplitter orientation="-" sizes="0.200000;0.200000;0.200000;0.200000;0.200000" count="5">
     <DockArea name="Joint angles, master and slave">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0" right="1" bottom="0" top="1"/>
       <limitY/>
       <curve name="/teleop/view/master/joint_states/shoulder/position" color="#1f77b4"/>
       <curve name="/teleop/view/master/joint_states/elbow/position" color="#d62728"/>
       <curve name="/teleop/view/slave/joint_states/shoulder/position" color="#2ca02c"/>
       <curve name="/teleop/view/slave/joint_states/elbow/position" color="#ff7f0e"/>
      </plot>
     </DockArea>
     <DockArea name="Slave joints and the delayed master they track">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0" right="1" bottom="0" top="1"/>
       <limitY/>
       <curve name="/teleop/view/slave/joint_states/shoulder/position" color="#1f77b4"/>
       <curve name="/teleop/view/slave/joint_states/elbow/position" color="#d62728"/>
       <curve name="/teleop/view/slave/master_delayed/shoulder/position" color="#2ca02c"/>
       <curve name="/teleop/view/slave/master_delayed/elbow/position" color="#ff7f0e"/>
      </plot>
     </DockArea>
     <DockArea name="Contact force at the slave's tip: MuJoCo and the observer">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0" right="1" bottom="0" top="1"/>
       <limitY/>
       <curve name="/teleop/view/slave/environment_force/wrench/force/x" color="#1f77b4"/>
       <curve name="/teleop/view/slave/environment_force/wrench/force/y" color="#d62728"/>
       <curve name="/teleop/view/slave/environment_force_estimate/wrench/force/x" color="#2ca02c"/>
       <curve name="/teleop/view/slave/environment_force_estimate/wrench/force/y" color="#ff7f0e"/>
      </plot>
     </DockArea>
     <DockArea name="Hand force at the master's tip: true and estimated">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0" right="1" bottom="0" top="1"/>
       <limitY/>
       <curve name="/teleop/view/master/operator_force/wrench/force/x" color="#1f77b4"/>
       <curve name="/teleop/view/master/operator_force/wrench/force/y" color="#d62728"/>
       <curve name="/teleop/view/master/operator_force_estimate/wrench/force/x" color="#2ca02c"/>
       <curve name="/teleop/view/master/operator_force_estimate/wrench/force/y" color="#ff7f0e"/>
      </plot>
     </DockArea>
     <DockArea name="Tips and target over time">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0" right="1" bottom="0" top="1"/>
       <limitY/>
       <curve name="/teleop/view/master/target/point/x" color="#1f77b4"/>
       <curve name="/teleop/view/master/tip/point/x" color="#d62728"/>
       <curve name="/teleop/view/slave/tip/point/x" color="#2ca02c"/>
       <curve name="/teleop/view/master/tip/point/y" color="#ff7f0e"/>
       <curve name="/teleop/view/slave/tip/point/y" color="#9467bd"/>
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
