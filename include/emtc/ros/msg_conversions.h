// emtc ROS layer: poses to and from geometry_msgs, in one place for every node.
#pragma once

#include <geometry_msgs/Pose.h>
#include <geometry_msgs/Transform.h>
#include <geometry_msgs/TransformStamped.h>

#include <string>

#include "emtc/core/calibration_table.hpp"

namespace emtc {

inline Posed poseFromMsg(const geometry_msgs::Transform& t) {
  Posed p;
  p.position = {t.translation.x, t.translation.y, t.translation.z};
  p.orientation = Eigen::Quaterniond(t.rotation.w, t.rotation.x, t.rotation.y, t.rotation.z);
  return p;
}

inline Posed poseFromMsg(const geometry_msgs::Pose& m) {
  Posed p;
  p.position = {m.position.x, m.position.y, m.position.z};
  p.orientation = Eigen::Quaterniond(m.orientation.w, m.orientation.x, m.orientation.y, m.orientation.z);
  return p;
}

/// Writes a pose into a message's translation (or position) and rotation (or orientation).
template <typename Xyz>
void poseToMsg(const Posed& p, Xyz* xyz, geometry_msgs::Quaternion* q) {
  xyz->x = p.position.x();
  xyz->y = p.position.y();
  xyz->z = p.position.z();
  q->w = p.orientation.w();
  q->x = p.orientation.x();
  q->y = p.orientation.y();
  q->z = p.orientation.z();
}

inline geometry_msgs::TransformStamped transformToMsg(const Posed& p, const std::string& parent, const std::string& child,
                                                      const ros::Time& stamp) {
  geometry_msgs::TransformStamped t;
  t.header.stamp = stamp;
  t.header.frame_id = parent;
  t.child_frame_id = child;
  poseToMsg(p, &t.transform.translation, &t.transform.rotation);
  return t;
}

}  // namespace emtc
