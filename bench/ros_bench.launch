<!-- The node benchmark: the correction nodelet in a manager and topic_tools relay side by side.
     refit:=true (bench/run_ros_bench.sh refit): the self-calibration nodelet in the same manager,
     restored from `table`, refitting while the correction nodelet is measured; and a standalone
     self_calibration_node reading the same 16-sensor stream, whose CPU time is reported. -->
<launch>
  <arg name="refit" default="false"/>
  <arg name="table" default=""/>
  <arg name="work" default="/tmp/emtc_ros_bench"/>
  <!-- soak_minutes:=N (bench/soak.sh): N minutes at 16 x 240 Hz, ~reload every 10 s. -->
  <arg name="soak_minutes" default="0"/>
  <!-- abuse_seconds:=N (bench/soak.sh abuse): N s of bad sensor transforms. -->
  <arg name="abuse_seconds" default="0"/>
  <!-- bench/tsan_node.sh: the manager under ThreadSanitizer (a launch prefix that preloads its
       runtime), with more worker threads, ~reload every reload_period s. -->
  <arg name="manager_prefix" default=""/>
  <arg name="manager_threads" default="0"/>
  <arg name="reload_period" default="10"/>
  <node pkg="nodelet" type="nodelet" name="bench_manager" args="manager" output="screen" launch-prefix="$(arg manager_prefix)">
    <param if="$(eval int(arg('manager_threads')) > 0)" name="num_worker_threads" value="$(arg manager_threads)"/>
  </node>
  <node pkg="nodelet" type="nodelet" name="bench_correction" args="load emtc/CorrectionNodelet bench_manager" output="screen">
    <remap from="tf_raw" to="/bench/tf_raw"/>
    <remap from="tf" to="/bench/tf"/>
    <param name="calibration" value="$(find emtc)/data/cave_order3.yaml"/>
    <param name="tracker_frame" value="tracker"/>
    <rosparam param="sensors">[s1, s2, s3, s4, s5, s6, s7, s8, s9, s10, s11, s12, s13, s14, s15, s16]</rosparam>
  </node>
  <group if="$(arg refit)">
    <node pkg="nodelet" type="nodelet" name="bench_self_calibration" args="load emtc/SelfCalibrationNodelet bench_manager" output="screen">
      <remap from="tf_raw" to="/bench/tf_raw"/>
      <remap from="tf" to="/bench/reference_tf"/>
      <param name="tracker_frame" value="tracker"/>
      <param name="sensor_frame" value="s1"/>
      <param name="reference_frame" value="optical"/>
      <param name="marker_frame" value="marker_1"/>
      <param name="table" value="$(arg table)"/>
      <param name="calibration" value="$(arg work)/refit_calibration.yaml"/>
      <param name="length_unit" value="ft"/>
      <param name="voxel" value="0.25"/>
      <param name="min_stations" value="15"/>
    </node>
    <node pkg="emtc" type="self_calibration_node" name="bench_self_calibration_cpu" output="screen">
      <remap from="tf_raw" to="/bench/tf_raw"/>
      <remap from="tf" to="/bench/reference_tf"/>
      <param name="tracker_frame" value="tracker"/>
      <param name="sensor_frame" value="s1"/>
      <param name="reference_frame" value="optical"/>
      <param name="marker_frame" value="marker_1"/>
      <param name="table" value="$(arg work)/cpu_table.csv"/>
      <param name="calibration" value="$(arg work)/cpu_calibration.yaml"/>
    </node>
  </group>
  <node pkg="topic_tools" type="relay" name="bench_relay" args="/bench/relay_in /bench/relay_out"/>
  <node pkg="emtc" type="emtc_ros_bench" name="emtc_ros_bench" output="screen" required="true">
    <param if="$(arg refit)" name="refit_service" value="/bench_self_calibration/refit"/>
    <param if="$(arg refit)" name="cpu_node" value="/bench_self_calibration_cpu"/>
    <param name="soak_minutes" value="$(arg soak_minutes)"/>
    <param name="reload_period" value="$(arg reload_period)"/>
    <param name="abuse_seconds" value="$(arg abuse_seconds)"/>
  </node>
</launch>
