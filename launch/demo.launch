<!-- The main job: the simulated CAVE tracker (tf remapped to tf_raw), the correction nodelet in a
     nodelet manager with the bundled calibration (data/cave_auto.yaml: emtc_fit's automatic model choice), and an error monitor printing raw and
     corrected error against the simulated truth every second. -->
<launch>
  <arg name="calibration" default="$(find emtc)/data/cave_auto.yaml"/>
  <arg name="rate" default="240"/>

  <node pkg="emtc" type="simulated_tracker" name="simulated_tracker" output="screen">
    <remap from="tf" to="tf_raw"/>
    <param name="scenario" value="cave"/>
    <param name="tracker_frame" value="tracker"/>
    <param name="sensors" value="2"/>
    <param name="rate" value="$(arg rate)"/>
  </node>

  <node pkg="nodelet" type="nodelet" name="emtc_manager" args="manager" output="screen"/>
  <node pkg="nodelet" type="nodelet" name="emtc_correction" args="load emtc/CorrectionNodelet emtc_manager"
        output="screen" required="true">
    <param name="calibration" value="$(arg calibration)"/>
    <param name="tracker_frame" value="tracker"/>
    <rosparam param="sensors">[sensor_1, sensor_2]</rosparam>
  </node>

  <node pkg="emtc" type="error_monitor" name="error_monitor" output="screen">
    <rosparam param="sensors">[sensor_1, sensor_2]</rosparam>
  </node>
</launch>
