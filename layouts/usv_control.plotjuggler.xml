<?xml version='1.0' encoding='UTF-8'?>
<root>
 <tabbed_widget name="Main Window" parent="main_window">
  <Tab tab_name="tracking" containers="1">
   <Container>
    <DockSplitter orientation="-" count="3" sizes="0.333333;0.333333;0.333333">
     <DockArea name="position error [m] (world)">
      <plot mode="TimeSeries" style="Lines">
       <range left="0" right="1" bottom="0" top="1" />
       <limitY />
       <curve name="/controller/tracking_error/vector/x" color="#1f77b4" />
       <curve name="/controller/tracking_error/vector/y" color="#d62728" />
      </plot>
     </DockArea>
     <DockArea name="heading error [rad]">
      <plot mode="TimeSeries" style="Lines">
       <range left="0" right="1" bottom="0" top="1" />
       <limitY />
       <curve name="/controller/tracking_error/vector/z" color="#1f77b4" />
      </plot>
     </DockArea>
     <DockArea name="sliding variable s">
      <plot mode="TimeSeries" style="Lines">
       <range left="0" right="1" bottom="0" top="1" />
       <limitY />
       <curve name="/controller/sliding_surface/vector/x" color="#1f77b4" />
       <curve name="/controller/sliding_surface/vector/y" color="#d62728" />
       <curve name="/controller/sliding_surface/vector/z" color="#2ca02c" />
      </plot>
     </DockArea>
    </DockSplitter>
   </Container>
  </Tab>
  <Tab tab_name="forces" containers="1">
   <Container>
    <DockSplitter orientation="-" count="3" sizes="0.333333;0.333333;0.333333">
     <DockArea name="surge force X [N] (body)">
      <plot mode="TimeSeries" style="Lines">
       <range left="0" right="1" bottom="0" top="1" />
       <limitY />
       <curve name="/controller/command/wrench/force/x" color="#1f77b4" />
       <curve name="/ground_truth/applied_wrench/wrench/force/x" color="#d62728" />
      </plot>
     </DockArea>
     <DockArea name="sway force Y [N] (body)">
      <plot mode="TimeSeries" style="Lines">
       <range left="0" right="1" bottom="0" top="1" />
       <limitY />
       <curve name="/controller/command/wrench/force/y" color="#1f77b4" />
       <curve name="/ground_truth/applied_wrench/wrench/force/y" color="#d62728" />
      </plot>
     </DockArea>
     <DockArea name="yaw moment N [N m] (body)">
      <plot mode="TimeSeries" style="Lines">
       <range left="0" right="1" bottom="0" top="1" />
       <limitY />
       <curve name="/controller/command/wrench/torque/z" color="#1f77b4" />
       <curve name="/ground_truth/applied_wrench/wrench/torque/z" color="#d62728" />
      </plot>
     </DockArea>
    </DockSplitter>
   </Container>
  </Tab>
  <Tab tab_name="uncertainty" containers="1">
   <Container>
    <DockSplitter orientation="-" count="1" sizes="1.000000">
     <DockArea name="f̂ (RBF estimate) vs f_u (simulator)">
      <plot mode="TimeSeries" style="Lines">
       <range left="0" right="1" bottom="0" top="1" />
       <limitY />
       <curve name="/controller/uncertainty_estimate/vector/x" color="#1f77b4" />
       <curve name="/controller/uncertainty_estimate/vector/y" color="#d62728" />
       <curve name="/controller/uncertainty_estimate/vector/z" color="#2ca02c" />
       <curve name="/ground_truth/lumped_uncertainty/vector/x" color="#ff7f0e" />
       <curve name="/ground_truth/lumped_uncertainty/vector/y" color="#9467bd" />
       <curve name="/ground_truth/lumped_uncertainty/vector/z" color="#8c564b" />
      </plot>
     </DockArea>
    </DockSplitter>
   </Container>
  </Tab>
  <Tab tab_name="actuators" containers="1">
   <Container>
    <DockSplitter orientation="-" count="2" sizes="0.500000;0.500000">
     <DockArea name="propeller speeds [rad/s]">
      <plot mode="TimeSeries" style="Lines">
       <range left="0" right="1" bottom="0" top="1" />
       <limitY />
       <curve name="/actuator_commands/port_propeller/velocity" color="#1f77b4" />
       <curve name="/actuator_commands/starboard_propeller/velocity" color="#d62728" />
       <curve name="/actuator_commands/bow_thruster/velocity" color="#2ca02c" />
      </plot>
     </DockArea>
     <DockArea name="rudder angles [rad]">
      <plot mode="TimeSeries" style="Lines">
       <range left="0" right="1" bottom="0" top="1" />
       <limitY />
       <curve name="/actuator_commands/port_rudder/position" color="#1f77b4" />
       <curve name="/actuator_commands/starboard_rudder/position" color="#d62728" />
      </plot>
     </DockArea>
    </DockSplitter>
   </Container>
  </Tab>
  <currentTabIndex index="0" />
 </tabbed_widget>
 <use_relative_time_offset enabled="1" />
 <Plugins>
  <plugin ID="DataLoad MCAP" />
  <plugin ID="ROS2 Topic Subscriber" />
 </Plugins>
 <previouslyLoaded_Datafiles />
</root>
