// emtc ROS layer: the correction node's private parameters, read and checked before any wiring.
//
// readNodeConfig takes the private namespace's parameters as one XmlRpc dictionary (what the
// parameter server returns for the namespace), so it runs, and is tested, without a roscore;
// every error names the parameter by its full name.
#pragma once

#include <xmlrpcpp/XmlRpcValue.h>

#include <string>
#include <vector>

#include "emtc/calibration/policies.hpp"
#include "emtc/stream/frame_mappings.hpp"
#include "emtc/stream/rigid_pairs.hpp"

namespace emtc {

struct NodeConfig {
  std::string tracker_frame;                 ///< ~tracker_frame: the parent of the sensor transforms
  OutOfVolume out_of_volume = OutOfVolume::Clamp;
  std::string calibration;                   ///< ~calibration: the default calibration file or package:// URL
  /// ~sensors: tf frames to correct; `calibration` is the file for this sensor (the default if unset).
  struct Sensor {
    std::string frame, output_frame, calibration;
  };
  std::vector<Sensor> sensors;
  /// ~poses: geometry_msgs/PoseStamped topics to correct (names as given; the node resolves them).
  /// `covariance_output`: also publish geometry_msgs/PoseWithCovarianceStamped there, with the
  /// calibration's error model at that place (an estimate; none without an error model).
  struct PoseTopic {
    std::string input, output, calibration, covariance_output;
  };
  std::vector<PoseTopic> poses;
  std::string calibration_frame;             ///< ~calibration_frame (empty: the tracker frame)
  double calibration_frame_timeout = 5.0;    ///< seconds to wait for its transform in tf
  /// ~max_future_stamp: a sensor transform stamped more than this (s) after ros::Time::now() is
  /// dropped (published, it would block tf2 listeners' real data); 0: no check.
  double max_future_stamp = 1.0;
  /// ~time_jump_back: a sensor's stamp this much (s) older than its last one means time went
  /// back (a looping bag, a restarted /clock): the node starts again from it.
  double time_jump_back = 1.0;
  std::string registration_frame;            ///< ~registration_frame (empty: none)
  std::string urdf;                          ///< ~urdf: a URDF file to check output frames against
  /// ~mappings: tf_remapper_cpp's [{old: a, new: b}] for the frames not corrected (empty new:
  /// delete); with ~mappings or ~static_tf, tf_static_raw is republished, mapped, on tf_static.
  std::vector<FrameMappings::Mapping> mappings;
  bool static_tf = false;                    ///< ~static_tf: republish tf_static_raw on tf_static
  /// ~wait_for_calibration: a calibration file that does not exist yet (a self-calibration in the
  /// same manager will write it) is waited for: the sensors pass as measured until it arrives.
  bool wait_for_calibration = false;
  /// ~exact: correct with the exact model even where the calibration has a compiled form (by
  /// default a compiled form is used, and a model worth compiling that has none is compiled at load).
  bool exact = false;
  /// ~rigid_pairs: [{a, b, distance, tolerance}] (sensor frames of ~sensors, metres): sensors on one rigid
  /// body whose corrected distance must stay `distance`; a pair that disagrees turns the
  /// diagnostics WARN, naming it and where (a check that needs no reference tracker).
  std::vector<RigidPair> rigid_pairs;
};

/// The node's configuration from its private parameters `params` (a dictionary; missing keys take
/// their defaults) in namespace `ns` (e.g. "/correction_node", for messages). Throws InputError
/// naming the parameter when one is missing or has the wrong type or value.
NodeConfig readNodeConfig(const XmlRpc::XmlRpcValue& params, const std::string& ns);

}  // namespace emtc
