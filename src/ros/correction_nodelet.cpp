// emtc/CorrectionNodelet: the tf correction in a nodelet manager.
#include <nodelet/nodelet.h>
#include <pluginlib/class_list_macros.hpp>

#include <memory>

#include "emtc/ros/tf_correction_node.h"

namespace emtc {

class CorrectionNodelet : public nodelet::Nodelet {
  void onInit() override {
    try {
      node_ = std::make_unique<TfCorrectionNode>(getMTNodeHandle(), getMTPrivateNodeHandle());
    } catch (const std::exception& e) {
      NODELET_FATAL("emtc: %s", e.what());
      throw;  // the manager reports the failed load
    }
  }
  std::unique_ptr<TfCorrectionNode> node_;
};

}  // namespace emtc

PLUGINLIB_EXPORT_CLASS(emtc::CorrectionNodelet, nodelet::Nodelet)
