<library path="lib/libemtc_nodelets">
  <class name="emtc/CorrectionNodelet" type="emtc::CorrectionNodelet" base_class_type="nodelet::Nodelet">
    <description>Corrects an electromagnetic tracker's tf frames with an emtc calibration and republishes them.</description>
  </class>
</library>
