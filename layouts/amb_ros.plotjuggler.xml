<?xml version='1.0' encoding='UTF-8'?>
<root>
 <tabbed_widget name="Main Window" parent="main_window">
  <Tab tab_name="run" containers="1">
   <Container>
    <DockSplitter orientation="-" count="4" sizes="0.250000;0.250000;0.250000;0.250000">
     <DockSplitter orientation="|" count="2" sizes="0.500000;0.500000">
      <DockArea name="orbit A: ya against xa [m]">
       <plot mode="XYPlot" style="Lines" flip_x="false" flip_y="false">
        <limitY />
        <curve name="truth xa-ya" color="#1f77b4" curve_x="/amb/rotor/state/xa/position" curve_y="/amb/rotor/state/ya/position" />
        <curve name="measured xa-ya" color="#ff7f0e" curve_x="/amb/sensor/position/xa/position" curve_y="/amb/sensor/position/ya/position" />
       </plot>
      </DockArea>
      <DockArea name="orbit B: yb against xb [m]">
       <plot mode="XYPlot" style="Lines" flip_x="false" flip_y="false">
        <limitY />
        <curve name="truth xb-yb" color="#1f77b4" curve_x="/amb/rotor/state/xb/position" curve_y="/amb/rotor/state/yb/position" />
        <curve name="measured xb-yb" color="#ff7f0e" curve_x="/amb/sensor/position/xb/position" curve_y="/amb/sensor/position/yb/position" />
       </plot>
      </DockArea>
     </DockSplitter>
     <DockSplitter orientation="|" count="2" sizes="0.500000;0.500000">
      <DockArea name="axial position z [m]">
       <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
        <limitY />
        <curve name="/amb/rotor/state/z/position" color="#1f77b4" />
        <curve name="/amb/sensor/position/z/position" color="#ff7f0e" />
       </plot>
      </DockArea>
      <DockArea name="coil currents [A]">
       <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
        <limitY />
        <curve name="/amb/coil/current/z+/effort" color="#1f77b4" />
        <curve name="/amb/coil/current/z-/effort" color="#ff7f0e" />
        <curve name="/amb/coil/current/xa+/effort" color="#2ca02c" />
        <curve name="/amb/coil/current/xa-/effort" color="#d62728" />
        <curve name="/amb/coil/current/ya+/effort" color="#9467bd" />
        <curve name="/amb/coil/current/ya-/effort" color="#8c564b" />
        <curve name="/amb/coil/current/xb+/effort" color="#e377c2" />
        <curve name="/amb/coil/current/xb-/effort" color="#7f7f7f" />
        <curve name="/amb/coil/current/yb+/effort" color="#bcbd22" />
        <curve name="/amb/coil/current/yb-/effort" color="#17becf" />
       </plot>
      </DockArea>
     </DockSplitter>
     <DockSplitter orientation="|" count="2" sizes="0.500000;0.500000">
      <DockArea name="axial voltages [V], limits -100 .. 100 V">
       <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
        <limitY min="-100.0" max="100.0" />
        <curve name="/amb/axial/voltage/z+/effort" color="#1f77b4" />
        <curve name="/amb/axial/voltage/z-/effort" color="#ff7f0e" />
       </plot>
      </DockArea>
      <DockArea name="radial voltages [V], limits -100 .. 100 V">
       <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
        <limitY min="-100.0" max="100.0" />
        <curve name="/amb/radial/voltage/xa+/effort" color="#1f77b4" />
        <curve name="/amb/radial/voltage/xa-/effort" color="#ff7f0e" />
        <curve name="/amb/radial/voltage/ya+/effort" color="#2ca02c" />
        <curve name="/amb/radial/voltage/ya-/effort" color="#d62728" />
        <curve name="/amb/radial/voltage/xb+/effort" color="#9467bd" />
        <curve name="/amb/radial/voltage/xb-/effort" color="#8c564b" />
        <curve name="/amb/radial/voltage/yb+/effort" color="#e377c2" />
        <curve name="/amb/radial/voltage/yb-/effort" color="#7f7f7f" />
       </plot>
      </DockArea>
     </DockSplitter>
     <DockSplitter orientation="|" count="2" sizes="0.500000;0.500000">
      <DockArea name="shaft speed [rad/s]: keyphasor and truth">
       <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
        <limitY />
        <curve name="/amb/sensor/keyphasor/shaft/velocity" color="#1f77b4" />
        <curve name="/amb/rotor/state/spin/velocity" color="#ff7f0e" />
       </plot>
      </DockArea>
      <DockArea name="diagnostics: levitation, orbit zone (ISO 14839-2), margin, protection">
       <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
        <limitY />
        <curve name="/diagnostics/amb_ros/amb_ros/levitation/level" color="#1f77b4" />
        <curve name="/diagnostics/amb_ros/amb_ros/orbit/level" color="#ff7f0e" />
        <curve name="/diagnostics/amb_ros/amb_ros/margin/level" color="#2ca02c" />
        <curve name="/diagnostics/amb_ros/amb_ros/protection/level" color="#d62728" />
       </plot>
      </DockArea>
     </DockSplitter>
    </DockSplitter>
   </Container>
  </Tab>
  <Tab tab_name="commissioning" containers="1">
   <Container>
    <DockSplitter orientation="-" count="1" sizes="1.000000">
     <DockSplitter orientation="|" count="2" sizes="0.500000;0.500000">
      <DockArea name="injection d [m] and e = measured + d [m]">
       <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
        <limitY />
        <curve name="/amb/injection/xa/position" color="#1f77b4" />
        <curve name="/amb/injection/xa/effort" color="#ff7f0e" />
       </plot>
      </DockArea>
      <DockArea name="injection frequency [Hz]">
       <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
        <limitY />
        <curve name="/amb/injection/xa/velocity" color="#1f77b4" />
       </plot>
      </DockArea>
     </DockSplitter>
    </DockSplitter>
   </Container>
  </Tab>
  <currentTabIndex index="0" />
 </tabbed_widget>
 <use_relative_time_offset enabled="1" />
</root>
