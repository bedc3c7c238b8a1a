<library path="lib/libemtc_nodelets">
  <class name="emtc/CorrectionNodelet" type="emtc::CorrectionNodelet" base_class_type="nodelet::Nodelet">
    <description>Corrects an electromagnetic tracker's tf frames with an emtc calibration and republishes them.</description>
  </class>
  <class name="emtc/SelfCalibrationNodelet" type="emtc::SelfCalibrationNodelet" base_class_type="nodelet::Nodelet">
    <description>Learns an emtc calibration live from a reference tracker (hand-eye, clock offset, still stations), refits in the background and swaps better calibrations into the correction nodelet of the same manager.</description>
  </class>
</library>
