// emtc ROS layer: checking the frames the node publishes against the robot model (urdfdom).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "emtc/core/calibration_table.hpp"

namespace emtc {

/// Parses `urdf_xml` (`source` names it in messages) and checks every output frame: a frame the
/// model already gives a parent through a non-floating joint would get two parents in tf, which
/// throws InputError naming both; frames the model does not know are returned, for a warning.
std::vector<std::string> checkOutputFramesAgainstUrdf(const std::string& urdf_xml, const std::string& source,
                                                      const std::vector<std::string>& output_frames,
                                                      const std::string& tracker_frame);

/// The fixed transform taking `source` coordinates to `target` coordinates, from the model's fixed
/// joints alone; nullopt when the two links are not joined by fixed joints.
std::optional<Posed> fixedTransformFromUrdf(const std::string& urdf_xml, const std::string& source_name,
                                            const std::string& target, const std::string& source);

}  // namespace emtc
