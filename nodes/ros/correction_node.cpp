// correction_node: the tf correction as a standalone node (rosrun emtc correction_node).
#include <ros/ros.h>

#include <iostream>

#include "emtc/ros/tf_correction_node.h"

int main(int argc, char** argv) {
  ros::init(argc, argv, "emtc_correction");
  try {
    emtc::TfCorrectionNode node(ros::NodeHandle(), ros::NodeHandle("~"));
    ros::spin();
  } catch (const std::exception& e) {
    // On stderr as well: rosconsole may not have printed anything yet when the parameters fail.
    std::cerr << "correction_node: error: " << e.what() << std::endl;
    ROS_FATAL("emtc: %s", e.what());
    return 2;
  }
  return 0;
}
