// emtc/SelfCalibrationNodelet: self-calibration from a reference tracker, in a nodelet manager
// (load it into the correction nodelet's manager: its calibrations are swapped in directly).
#include <nodelet/nodelet.h>
#include <pluginlib/class_list_macros.hpp>

#include <memory>

#include "emtc/ros/self_calibration_node.h"

namespace emtc {

class SelfCalibrationNodelet : public nodelet::Nodelet {
  void onInit() override {
    try {
      node_ = std::make_unique<SelfCalibrationNode>(getMTNodeHandle(), getMTPrivateNodeHandle());
    } catch (const std::exception& e) {
      NODELET_FATAL("emtc self-calibration: %s", e.what());
      throw;
    }
  }
  std::unique_ptr<SelfCalibrationNode> node_;
};

}  // namespace emtc

PLUGINLIB_EXPORT_CLASS(emtc::SelfCalibrationNodelet, nodelet::Nodelet)
