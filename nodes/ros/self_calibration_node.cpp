// self_calibration_node: self-calibration as a standalone node (rosrun emtc self_calibration_node);
// set ~correction_node to the correction node whose ~reload it calls after each swap.
#include <ros/ros.h>

#include <iostream>

#include "emtc/ros/self_calibration_node.h"

int main(int argc, char** argv) {
  ros::init(argc, argv, "emtc_self_calibration");
  try {
    emtc::SelfCalibrationNode node(ros::NodeHandle(), ros::NodeHandle("~"));
    ros::AsyncSpinner spinner(2);  // tf callbacks keep flowing while a service call waits
    spinner.start();
    ros::waitForShutdown();
  } catch (const std::exception& e) {
    // On stderr as well: rosconsole may not have printed anything yet when the parameters fail.
    std::cerr << "self_calibration_node: error: " << e.what() << std::endl;
    ROS_FATAL("emtc self-calibration: %s", e.what());
    return 2;
  }
  return 0;
}
