#include "emtc/ros/robot_model_check.h"

#include <urdf_parser/urdf_parser.h>

#include "emtc/error.hpp"

namespace emtc {

namespace {
const char* jointType(int type) {
  switch (type) {
    case urdf::Joint::REVOLUTE: return "revolute";
    case urdf::Joint::CONTINUOUS: return "continuous";
    case urdf::Joint::PRISMATIC: return "prismatic";
    case urdf::Joint::PLANAR: return "planar";
    case urdf::Joint::FIXED: return "fixed";
    default: return "unknown";
  }
}
}  // namespace

std::vector<std::string> checkOutputFramesAgainstUrdf(const std::string& urdf_xml, const std::string& source,
                                                      const std::vector<std::string>& output_frames,
                                                      const std::string& tracker_frame) {
  const urdf::ModelInterfaceSharedPtr model = urdf::parseURDF(urdf_xml);
  if (!model) throw InputError(source + ": not a valid URDF robot model (urdfdom could not parse it)");
  std::vector<std::string> unknown;
  for (const std::string& frame : output_frames) {
    const urdf::LinkConstSharedPtr link = model->getLink(frame);
    if (!link) {
      unknown.push_back(frame);
      continue;
    }
    const urdf::JointConstSharedPtr joint = link->parent_joint;
    if (joint && joint->type != urdf::Joint::FLOATING) {
      throw InputError(source + ": output frame '" + frame + "' already has parent '" + joint->parent_link_name +
                       "' through the " + jointType(joint->type) + " joint '" + joint->name +
                       "'; publishing it under '" + tracker_frame +
                       "' would give it two parents in tf (rename it with output_frame, or make that joint floating)");
    }
  }
  return unknown;
}

}  // namespace emtc
