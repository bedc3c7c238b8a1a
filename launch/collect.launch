<!-- Recording a calibration table with the tracker driver running (its tf on tf_raw, or set input:=tf).
     roslaunch emtc collect.launch table:=$HOME/cave_table.csv stations:=$HOME/stations.csv \
       tracker_frame:=polhemus_base sensor_frame:=polhemus_station_1
     At each station: rosservice call /collect/capture (roslaunch gives nodes no terminal input; for
     Enter on stdin run it with rosrun emtc collect_node _table:=... instead). Started
     again with the same table, it resumes after the last recorded station. -->
<launch>
  <arg name="table"/>
  <arg name="stations"/>
  <arg name="tracker_frame"/>
  <arg name="sensor_frame"/>
  <arg name="samples" default="60"/>
  <arg name="max_scatter" default="0.002"/>
  <arg name="max_scatter_angle" default="0.5"/>
  <arg name="input" default="tf_raw"/>
  <node pkg="emtc" type="collect_node" name="collect" output="screen" required="true">
    <remap from="tf_raw" to="$(arg input)"/>
    <param name="table" value="$(arg table)"/>
    <param name="stations" value="$(arg stations)"/>
    <param name="tracker_frame" value="$(arg tracker_frame)"/>
    <param name="sensor_frame" value="$(arg sensor_frame)"/>
    <param name="samples" value="$(arg samples)"/>
    <param name="max_scatter" value="$(arg max_scatter)"/>
    <param name="max_scatter_angle" value="$(arg max_scatter_angle)"/>
  </node>
</launch>
