<!-- The node benchmark's comparison (bench/run_ros_bench.sh compare): the standalone
     correction_node beside emtc_tf_relay, a minimal roscpp relay, each in its own process, driven
     alone in turn by emtc_ros_bench. auto_calibration:=FILE adds a correction_node with that
     calibration (the default one of a 1331-station table). -->
<launch>
  <arg name="rounds" default="5"/>
  <arg name="auto_calibration" default=""/>
  <node pkg="emtc" type="emtc_tf_relay" name="bench_cxx_relay">
    <remap from="tf_raw" to="/bench/cxx_relay/tf_raw"/>
    <remap from="tf" to="/bench/cxx_relay/tf"/>
  </node>
  <node pkg="emtc" type="correction_node" name="bench_emtc_node" output="screen">
    <remap from="tf_raw" to="/bench/emtc_node/tf_raw"/>
    <remap from="tf" to="/bench/emtc_node/tf"/>
    <param name="calibration" value="$(find emtc)/data/cave_order3.yaml"/>
    <param name="tracker_frame" value="tracker"/>
    <rosparam param="sensors">[s1, s2, s3, s4, s5, s6, s7, s8, s9, s10, s11, s12, s13, s14, s15, s16]</rosparam>
  </node>
  <node if="$(eval auto_calibration != '')" pkg="emtc" type="correction_node" name="bench_emtc_auto_node" output="screen">
    <remap from="tf_raw" to="/bench/emtc_auto_node/tf_raw"/>
    <remap from="tf" to="/bench/emtc_auto_node/tf"/>
    <param name="calibration" value="$(arg auto_calibration)"/>
    <param name="tracker_frame" value="tracker"/>
    <rosparam param="sensors">[s1, s2, s3, s4, s5, s6, s7, s8, s9, s10, s11, s12, s13, s14, s15, s16]</rosparam>
  </node>
  <node pkg="emtc" type="emtc_ros_bench" name="emtc_ros_bench" output="screen" required="true">
    <param name="compare_rounds" value="$(arg rounds)"/>
    <param name="compare_auto" value="$(eval auto_calibration != '')"/>
  </node>
</launch>
