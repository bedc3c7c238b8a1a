// emtc ROS layer: pose streams from and to rosbags' /tf and /tf_static (through rosbag_storage and
// tf2's BufferCore), for emtc_pair --bag and emtc_simulate --bag.
//
// A stream is one frame in another at the stamps of the /tf transforms whose child is that frame
// (the driver's own rate); frames between the two (a static mount, a robot's links) are composed
// by tf2 at each stamp. Lengths are metres, as in ROS; stamps are the headers' (the drivers'
// clocks), not the bag's record times.
#pragma once

#include <string>
#include <vector>

#include "emtc/reference/pose_stream.hpp"

namespace emtc {

struct BagStreamRequest {
  std::string parent;  ///< e.g. the tracker frame
  std::string child;   ///< e.g. the sensor frame
};

/// Reads the streams asked for from `path`'s tf topics. Throws InputError naming the bag and the
/// frame when the bag cannot be read, a child frame never appears in /tf, or no transform from a
/// parent to its child can be formed (listing the frames the bag has).
std::vector<PoseStream> readBagStreams(const std::string& path, const std::vector<BagStreamRequest>& requests,
                                       const std::string& tf_topic = "/tf", const std::string& tf_static_topic = "/tf_static");

/// One stream to write: `child` in `parent`, positions multiplied by `to_metres`, stamps plus
/// `stamp_offset_s` (ROS time cannot be negative).
struct BagStreamOut {
  std::string parent, child;
  const PoseStream* stream = nullptr;
  double to_metres = 1;
  double stamp_offset_s = 0;
};

/// Writes the streams as one TFMessage per sample on `tf_topic`, recorded at its stamp, written to
/// a temporary name and renamed (a failed write leaves any old file as it was).
void writeBagStreams(const std::string& path, const std::vector<BagStreamOut>& streams, const std::string& tf_topic = "/tf");

}  // namespace emtc
