<!-- Self-calibration while in use: the simulated CAVE tracker with an optical reference on each
     sensor, starting with no calibration; the correction nodelet waits for one (readings pass as
     measured) and the self-calibration nodelet, in the same manager, learns it from the
     reference and swaps it in. The error monitor prints raw and corrected error every second.
     add_metal_at:=S adds a steel cart beside the volume after S seconds (0: never). -->
<launch>
  <arg name="work" default="/tmp/emtc_self_calibration"/>
  <arg name="model" default="auto"/>
  <arg name="add_metal_at" default="0"/>
  <arg name="summary" default=""/>
  <arg name="seed" default="1"/>

  <node pkg="emtc" type="simulated_tracker" name="simulated_tracker" output="screen">
    <remap from="tf" to="tf_raw"/>
    <remap from="reference_tf" to="tf"/>
    <param name="scenario" value="cave"/>
    <param name="tracker_frame" value="tracker"/>
    <param name="sensors" value="1"/>
    <param name="seed" value="$(arg seed)"/>
    <param name="reference" value="true"/>
    <!-- a brisk user: short pauses, quick moves -->
    <param name="pause_min" value="0.6"/>
    <param name="pause_max" value="1.2"/>
    <param name="move_min" value="0.5"/>
    <param name="move_max" value="1.2"/>
  </node>

  <node pkg="nodelet" type="nodelet" name="emtc_manager" args="manager" output="screen"/>
  <node pkg="nodelet" type="nodelet" name="emtc_correction" args="load emtc/CorrectionNodelet emtc_manager"
        output="screen" required="true">
    <param name="calibration" value="$(arg work)/calibration.yaml"/>
    <param name="tracker_frame" value="tracker"/>
    <param name="wait_for_calibration" value="true"/>
    <rosparam param="sensors">[sensor_1]</rosparam>
  </node>
  <node pkg="nodelet" type="nodelet" name="emtc_self_calibration" args="load emtc/SelfCalibrationNodelet emtc_manager"
        output="screen" required="true">
    <param name="tracker_frame" value="tracker"/>
    <param name="sensor_frame" value="sensor_1"/>
    <param name="reference_frame" value="optical"/>
    <param name="marker_frame" value="marker_1"/>
    <param name="table" value="$(arg work)/table.csv"/>
    <param name="calibration" value="$(arg work)/calibration.yaml"/>
    <param name="model" value="$(arg model)"/>
    <param name="length_unit" value="ft"/>
    <param name="voxel" value="0.5"/>
    <param name="min_stations" value="15"/>
    <!-- A refit on this walk's 15-60 stations takes about 0.1 s: every second station keeps
         the calibration in use within a few seconds of the stations. -->
    <param name="refit_every" value="2"/>
  </node>

  <node pkg="emtc" type="error_monitor" name="error_monitor" output="screen">
    <rosparam param="sensors">[sensor_1]</rosparam>
    <param name="add_metal_at" value="$(arg add_metal_at)"/>
    <param name="summary" value="$(arg summary)"/>
  </node>
</launch>
