// emtc ROS 1 layer: self-calibration while in use, as one class taking (nh, pnh); the
// emtc/SelfCalibrationNodelet and self_calibration_node wrap it.
//
// Reads the EM sensor (~sensor_frame in ~tracker_frame) from `tf_raw`, the driver's raw output
// before the correction, and the reference marker (~marker_frame in ~reference_frame) from `tf`;
// the emtc::SelfCalibrator (include/emtc/online/self_calibrator.hpp) turns still moments into
// stations, appended to ~table at once, and refits in a background thread. A candidate better on
// the held-out stations than the active calibration is written to ~calibration (atomically) and
// handed to the correction nodelet of the same manager (CalibrationExchange), or, for a
// standalone correction node, by calling its ~reload (~correction_node).
#pragma once

#include <diagnostic_updater/diagnostic_updater.h>
#include <ros/ros.h>
#include <std_srvs/Trigger.h>
#include <tf2_msgs/TFMessage.h>

#include <atomic>
#include <condition_variable>
#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "emtc/online/self_calibrator.hpp"

namespace emtc {

class SelfCalibrationNode {
 public:
  /// Reads and checks the private parameters; throws InputError naming the parameter.
  SelfCalibrationNode(ros::NodeHandle nh, ros::NodeHandle pnh);
  ~SelfCalibrationNode();
  SelfCalibrationNode(const SelfCalibrationNode&) = delete;
  SelfCalibrationNode& operator=(const SelfCalibrationNode&) = delete;

 private:
  void onTf(const tf2_msgs::TFMessage::ConstPtr& msg, bool raw);
  void work();
  void appendRecords(const std::vector<EnvironmentChange>& changes, const std::vector<LiveStation>& stations);
  std::string describe(const EnvironmentChange& c) const;
  void refit();
  bool onRefit(std_srvs::Trigger::Request& req, std_srvs::Trigger::Response& res);
  bool onReset(std_srvs::Trigger::Request& req, std_srvs::Trigger::Response& res);
  void diagnose(diagnostic_updater::DiagnosticStatusWrapper& stat);
  void publishMarkers();

  ros::NodeHandle nh_, pnh_;
  std::string tracker_frame_, sensor_frame_, reference_frame_, marker_frame_, table_path_, calibration_path_, correction_node_;
  LengthUnit unit_ = LengthUnit::Metre;
  std::unique_ptr<SelfCalibrator> calibrator_;
  ros::Subscriber raw_sub_, tf_sub_;
  ros::Publisher markers_pub_, events_pub_;
  ros::ServiceServer refit_srv_, reset_srv_;
  diagnostic_updater::Updater updater_;
  ros::Timer diag_timer_, marker_timer_;

  std::thread worker_;
  std::mutex work_mutex_;
  std::condition_variable wake_;
  bool stop_ = false;
  std::atomic<bool> refit_requested_{false}, reset_requested_{false};

  // For diagnostics and markers (under status_mutex_).
  std::mutex status_mutex_;
  std::optional<CalibrationCandidate> last_candidate_;
  std::string last_fit_error_;
  ros::WallTime last_swap_;
  long swaps_ = 0, refits_ = 0, rows_written_ = 0;
  bool table_stamped_ = true;  ///< the table file has the t and kind columns (one begun without them keeps its columns)
  bool table_has_header_ = false;  ///< the table file has its column header (one holding only comments has not)
  std::deque<Eigen::Vector3d> recent_path_;  ///< the sensor's recent positions, unit
};

}  // namespace emtc
