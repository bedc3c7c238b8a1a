#include "emtc/ros/robot_model_check.h"

#include <urdf_parser/urdf_parser.h>

#include "emtc/core/error.hpp"
#include "emtc/stream/tf_corrector.hpp"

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

std::optional<Posed> fixedTransformFromUrdf(const std::string& urdf_xml, const std::string& source_name,
                                            const std::string& target, const std::string& source) {
  const urdf::ModelInterfaceSharedPtr model = urdf::parseURDF(urdf_xml);
  if (!model) throw InputError(source_name + ": not a valid URDF robot model (urdfdom could not parse it)");
  // Pose of a link in its highest ancestor reached through fixed joints only.
  auto inAncestor = [&](const std::string& name, std::string* ancestor) -> std::optional<Posed> {
    urdf::LinkConstSharedPtr link = model->getLink(name);
    if (!link) return std::nullopt;
    Posed pose;  // identity
    // urdfdom accepts a joint whose parent is its own child: a chain longer than the model's
    // links has gone round a cycle (found by fuzz_urdf_check: it looped for ever).
    std::size_t steps = 0;
    while (link->parent_joint && link->parent_joint->type == urdf::Joint::FIXED) {
      if (++steps > model->links_.size()) {
        throw InputError(source_name + ": the fixed joints above link '" + name + "' form a cycle (through joint '" +
                         link->parent_joint->name + "')");
      }
      const urdf::Pose& o = link->parent_joint->parent_to_joint_origin_transform;
      Posed joint;
      joint.position = {o.position.x, o.position.y, o.position.z};
      joint.orientation = Eigen::Quaterniond(o.rotation.w, o.rotation.x, o.rotation.y, o.rotation.z).normalized();
      pose = joint * pose;
      pose.orientation.normalize();
      link = model->getLink(link->parent_joint->parent_link_name);
      if (!link) return std::nullopt;
    }
    *ancestor = link->name;
    return pose;
  };
  std::string a_target, a_source;
  const auto t = inAncestor(target, &a_target);
  const auto s = inAncestor(source, &a_source);
  if (!t || !s || a_target != a_source) return std::nullopt;
  Posed target_from_source = t->inverse() * *s;
  target_from_source.orientation.normalize();
  return target_from_source;
}

}  // namespace emtc
