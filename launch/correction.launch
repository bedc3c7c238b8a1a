<!-- The tf correction for a tracker driver whose tf is remapped to tf_raw.
     roslaunch emtc correction.launch calibration:=/path/cal.yaml sensors:=/path/sensors.yaml tracker_frame:=polhemus_base
     sensors.yaml holds `sensors: [{frame: polhemus_station_1}, {frame: polhemus_station_2, output_frame: hand}]`.
     manager:=NAME loads the nodelet into an existing nodelet manager; standalone:=true runs correction_node. -->
<launch>
  <arg name="calibration"/>
  <arg name="sensors"/>
  <arg name="tracker_frame"/>
  <arg name="out_of_volume" default="clamp"/>
  <arg name="manager" default=""/>
  <arg name="standalone" default="false"/>
  <arg name="input" default="tf_raw"/>
  <arg name="output" default="tf"/>
  <!-- $(eval) must be a whole attribute in this roslaunch -->
  <arg name="manager_name" value="$(eval 'emtc_manager' if manager == '' else manager)"/>

  <group if="$(arg standalone)">
    <node pkg="emtc" type="correction_node" name="emtc_correction" output="screen" required="true">
      <remap from="tf_raw" to="$(arg input)"/>
      <remap from="tf" to="$(arg output)"/>
      <param name="calibration" value="$(arg calibration)"/>
      <param name="tracker_frame" value="$(arg tracker_frame)"/>
      <param name="out_of_volume" value="$(arg out_of_volume)"/>
      <rosparam command="load" file="$(arg sensors)"/>
    </node>
  </group>
  <group unless="$(arg standalone)">
    <node if="$(eval manager == '')" pkg="nodelet" type="nodelet" name="emtc_manager" args="manager" output="screen"/>
    <node pkg="nodelet" type="nodelet" name="emtc_correction" output="screen" required="true"
          args="load emtc/CorrectionNodelet $(arg manager_name)">
      <remap from="tf_raw" to="$(arg input)"/>
      <remap from="tf" to="$(arg output)"/>
      <param name="calibration" value="$(arg calibration)"/>
      <param name="tracker_frame" value="$(arg tracker_frame)"/>
      <param name="out_of_volume" value="$(arg out_of_volume)"/>
      <rosparam command="load" file="$(arg sensors)"/>
    </node>
  </group>
</launch>
