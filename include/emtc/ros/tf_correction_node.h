// emtc ROS 1 layer: the tf correction, as one class taking (nh, pnh); a nodelet and a node wrap it.
//
// Subscribes `tf_raw` and publishes `tf` (both remappable, relative to nh). With the usual set-up
// (driver remapped to tf_raw) every transform is republished on tf, the configured sensor frames
// corrected; when tf_raw and tf resolve to the same topic, the node publishes only the corrected
// frames under new names and ignores its own output. Every number comes from emtc::TfCorrector
// and the header library.
#pragma once

#include <diagnostic_updater/diagnostic_updater.h>
#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/PoseWithCovarianceStamped.h>
#include <ros/ros.h>
#include <std_srvs/Trigger.h>
#include <tf2_msgs/TFMessage.h>
#include <tf2_ros/static_transform_broadcaster.h>

#include <memory>
#include <optional>
#include <atomic>
#include <mutex>
#include <string>
#include <vector>

#include "emtc/ros/node_config.h"
#include "emtc/stream/frame_mappings.hpp"
#include "emtc/stream/rigid_pairs.hpp"
#include "emtc/stream/tf_corrector.hpp"

namespace emtc {

/// Reads a calibration file; `location` is a path or a package:// URL. Without `exact`, a model
/// worth compiling (compile.hpp) that the file has no compiled form of is compiled here, once;
/// with it, any compiled form is set aside and the model is evaluated exactly.
std::shared_ptr<const Calibrationd> loadCalibration(const std::string& location, bool exact = false);

/// The calibration as the node corrects with it: without `exact` compiled (when worth it and not
/// already), with `exact` the model itself. `what` names it in the log.
std::shared_ptr<const Calibrationd> asCorrected(std::shared_ptr<const Calibrationd> c, bool exact, const std::string& what);

/// The node's configuration from the parameter server: pnh's whole namespace, read by
/// readNodeConfig (node_config.h).
NodeConfig readNodeConfig(const ros::NodeHandle& pnh);

class TfCorrectionNode {
 public:
  /// Reads the private parameters; throws emtc::InputError naming the parameter when one is wrong.
  TfCorrectionNode(ros::NodeHandle nh, ros::NodeHandle pnh);
  /// Wires a node for a configuration already read (loads its calibration files, subscribes).
  TfCorrectionNode(ros::NodeHandle nh, ros::NodeHandle pnh, const NodeConfig& config);

  ~TfCorrectionNode();
  TfCorrectionNode(const TfCorrectionNode&) = delete;
  TfCorrectionNode& operator=(const TfCorrectionNode&) = delete;

  /// The tf corrector (null when only pose topics are configured).
  const TfCorrector* corrector() const { return corrector_.get(); }

 private:
  void checkRobotModel();
  void subscribeExchange();
  std::optional<Posed> calibrationFrameTransform(const std::string& tracker_frame);
  void onTf(const tf2_msgs::TFMessage::ConstPtr& msg);
  void onStaticTf(const tf2_msgs::TFMessage::ConstPtr& msg);
  bool onReload(std_srvs::Trigger::Request& req, std_srvs::Trigger::Response& res);
  void diagnose(diagnostic_updater::DiagnosticStatusWrapper& stat);
  /// ros::Time::now() in ns (0 while sim time has no clock yet); re-arms on a jump back.
  std::int64_t clockNowNs();
  void rearmAll();
  std::int64_t last_clock_ns_ = 0;
  /// Makes the handles the master knows of (tf and pose topics, tf_static, ~reload, /diagnostics).
  void advertiseAndSubscribe();
  std::atomic<bool> first_corrected_{false};  ///< the first corrected transform has gone out

  ros::NodeHandle nh_, pnh_;
  ros::Subscriber sub_;
  ros::Publisher pub_;
  ros::ServiceServer reload_srv_;
  ros::Timer diag_timer_;
  /// /diagnostics, for the tf sensors (none for a node of pose topics only): made with them.
  std::unique_ptr<diagnostic_updater::Updater> updater_;
  NodeConfig node_;
  std::mutex mutex_;
  std::unique_ptr<TfCorrector> corrector_;
  FrameMappings mappings_;             ///< ~mappings, for the frames not corrected
  std::unique_ptr<RigidPairMonitor> rigid_pairs_;  ///< ~rigid_pairs (null: none)
  std::unique_ptr<StaticTransforms> static_;  ///< tf_static_raw seen so far, mapped
  ros::Subscriber static_sub_;
  ros::Publisher static_pub_;
  /// ~registration_frame: the calibration's registration as a static tf, reference -> tracker.
  std::unique_ptr<tf2_ros::StaticTransformBroadcaster> registration_broadcaster_;
  /// geometry_msgs/PoseStamped topics (vrpn-style drivers): one single-sensor corrector each,
  /// keyed by the input topic, so the same rules apply as for tf.
  struct PoseTopic {
    std::unique_ptr<TfCorrector> corrector;
    std::string input, output, covariance_output;  ///< topic names, as configured
    ros::Subscriber sub;
    ros::Publisher pub;
    ros::Publisher covariance_pub;  ///< PoseWithCovarianceStamped, when covariance_output is set
    long without_error_model = 0;   ///< corrected poses whose calibration had no error model
  };
  std::vector<std::unique_ptr<PoseTopic>> pose_topics_;
  void onPose(PoseTopic& topic, const geometry_msgs::PoseStamped::ConstPtr& msg);
  std::vector<std::string> calibration_locations_;  ///< per sensor, for ~reload
  std::vector<std::string> pose_locations_;         ///< per pose topic, for ~reload
  std::vector<SensorCounters> last_counters_;       ///< at the previous diagnostics update
  ros::WallTime last_diag_;
  std::vector<long> exchange_ids_;  ///< CalibrationExchange subscriptions, one per file
  long swaps_ = 0;                  ///< calibrations swapped in from the exchange
};

}  // namespace emtc
