<!-- The node benchmark: the correction nodelet in a manager and topic_tools relay side by side. -->
<launch>
  <node pkg="nodelet" type="nodelet" name="bench_manager" args="manager" output="screen"/>
  <node pkg="nodelet" type="nodelet" name="bench_correction" args="load emtc/CorrectionNodelet bench_manager" output="screen">
    <remap from="tf_raw" to="/bench/tf_raw"/>
    <remap from="tf" to="/bench/tf"/>
    <param name="calibration" value="$(find emtc)/data/cave_order3.yaml"/>
    <param name="tracker_frame" value="tracker"/>
    <rosparam param="sensors">[s1, s2, s3, s4, s5, s6, s7, s8, s9, s10, s11, s12, s13, s14, s15, s16]</rosparam>
  </node>
  <node pkg="topic_tools" type="relay" name="bench_relay" args="/bench/relay_in /bench/relay_out"/>
  <node pkg="emtc" type="emtc_ros_bench" name="emtc_ros_bench" output="screen" required="true"/>
</launch>
