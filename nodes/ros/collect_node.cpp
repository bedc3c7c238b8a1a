// collect_node: records a calibration table, station by station.
//
// For each station of a list (~stations: a CSV with true_x,true_y,true_z[,true_qw,true_qx,true_qy,
// true_qz], metres; or ~grid_start, ~grid_step, ~grid_count), waits for the user (Enter on stdin
// when ~interactive, or the ~capture service), averages ~samples readings of the raw sensor tf
// (~sensor_frame in ~tracker_frame, from tf_raw), refuses the station when they scatter more than
// ~max_scatter metres or ~max_scatter_angle degrees (the sensor moved), and appends the row to
// ~table, synced to disk at once. Started again, it resumes after the last recorded station.
#include <ros/ros.h>
#include <std_srvs/Trigger.h>
#include <tf2_msgs/TFMessage.h>
#include <unistd.h>

#include <condition_variable>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <mutex>
#include <thread>

#include "emtc/io/atomic_file.hpp"
#include "emtc/io/table_csv.hpp"
#include "emtc/ros/msg_conversions.h"

namespace {

using emtc::InputError;
using emtc::Posed;

class Collector {
 public:
  Collector(ros::NodeHandle nh, ros::NodeHandle pnh) {
    pnh.param<std::string>("tracker_frame", tracker_frame_, "");
    pnh.param<std::string>("sensor_frame", sensor_frame_, "");
    pnh.param<std::string>("table", table_, "");
    pnh.param("samples", samples_, 60);
    pnh.param("max_scatter", max_scatter_, 0.002);
    pnh.param("max_scatter_angle", max_scatter_deg_, 0.5);
    if (tracker_frame_.empty() || sensor_frame_.empty() || table_.empty()) {
      throw InputError("parameters '~tracker_frame', '~sensor_frame' and '~table' must be set");
    }
    if (samples_ < 1) throw InputError("parameter '~samples' must be positive");
    std::string list;
    if (pnh.getParam("stations", list)) {
      stations_ = emtc::io::readStationList(list);
    } else {
      std::vector<double> start, step;
      std::vector<int> count;
      if (!pnh.getParam("grid_start", start) || !pnh.getParam("grid_step", step) || !pnh.getParam("grid_count", count) ||
          start.size() != 3 || step.size() != 3 || count.size() != 3) {
        throw InputError("parameter '~stations' (a CSV of true poses) or '~grid_start', '~grid_step', '~grid_count' (3 numbers each) must be set");
      }
      for (int i = 0; i < count[0]; ++i)
        for (int j = 0; j < count[1]; ++j)
          for (int k = 0; k < count[2]; ++k) {
            Posed p;
            p.position = {start[0] + i * step[0], start[1] + j * step[1], start[2] + k * step[2]};
            stations_.push_back(p);
          }
    }
    resume();
    sub_ = nh.subscribe("tf_raw", 1000, &Collector::onTf, this);
    capture_ = pnh.advertiseService("capture", &Collector::onCapture, this);
    announce();
  }

  bool done() const { return next_ >= stations_.size(); }

  /// Records the current station; returns a message and whether it was recorded.
  std::pair<bool, std::string> capture() {
    std::unique_lock<std::mutex> lock(mutex_);
    if (done()) return {false, "all stations are recorded"};
    samples_seen_.clear();
    collecting_ = true;
    const bool got = cv_.wait_for(lock, std::chrono::seconds(10), [&] { return int(samples_seen_.size()) >= samples_; });
    collecting_ = false;
    if (!got) return {false, "no readings of '" + sensor_frame_ + "' in '" + tracker_frame_ + "' on tf_raw for 10 s"};
    // Mean position; mean rotation as the normalised sum of sign-aligned quaternions.
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    Eigen::Vector4d qsum = Eigen::Vector4d::Zero();
    const Eigen::Quaterniond ref = samples_seen_.front().orientation;
    for (const Posed& s : samples_seen_) {
      mean += s.position;
      qsum += (s.orientation.dot(ref) < 0 ? -1.0 : 1.0) * s.orientation.coeffs();
    }
    mean /= double(samples_seen_.size());
    Posed avg;
    avg.position = mean;
    avg.orientation = Eigen::Quaterniond(qsum).normalized();
    double scatter = 0, scatter_deg = 0;
    for (const Posed& s : samples_seen_) {
      scatter = std::max(scatter, (s.position - mean).norm());
      scatter_deg = std::max(scatter_deg, s.orientation.angularDistance(avg.orientation) * 180.0 / double(EIGEN_PI));
    }
    if (scatter > max_scatter_ || scatter_deg > max_scatter_deg_) {
      return {false, "station " + std::to_string(next_ + 1) + " refused: readings scatter " + std::to_string(scatter) + " m / " +
                         std::to_string(scatter_deg) + " deg (limits " + std::to_string(max_scatter_) + " m / " +
                         std::to_string(max_scatter_deg_) + " deg); is the sensor moving? Capture again"};
    }
    emtc::Stationd station;
    station.true_pose = stations_[next_];
    station.measured = avg;
    emtc::io::appendDurably(table_, emtc::io::tableRow(station, emtc::OrientationColumns::Quaternion));
    ++next_;
    const std::string msg = "station " + std::to_string(next_) + " of " + std::to_string(stations_.size()) + " recorded in " + table_;
    lock.unlock();
    ROS_INFO("collect: %s", msg.c_str());
    announce();
    return {true, msg};
  }

 private:
  void resume() {
    if (!std::filesystem::exists(table_) || std::filesystem::file_size(table_) == 0) {
      emtc::io::appendDurably(table_, "# recorded by emtc collect_node; lengths in m, orientation as quaternions\n" +
                                emtc::io::tableHeader(emtc::OrientationColumns::Quaternion));
      return;
    }
    std::ifstream in(table_);
    std::size_t rows = 0;
    try {
      rows = emtc::io::parseCalibrationTable<double>(in, table_).size();
    } catch (const InputError& e) {
      if (std::string(e.what()).find("header but no stations") == std::string::npos) throw;
    }
    const auto table = rows ? emtc::io::readCalibrationTable<double>(table_) : emtc::CalibrationTabled{};
    for (std::size_t i = 0; i < rows; ++i) {
      if (i >= stations_.size() || (table.stations[i].true_pose.position - stations_[i].position).norm() > 1e-9) {
        throw InputError(table_ + ": row " + std::to_string(i + 1) + " is not station " + std::to_string(i + 1) +
                         " of this station list; use a new ~table or the list it was recorded with");
      }
    }
    next_ = rows;
    if (rows) ROS_INFO("collect: %s holds %zu stations; resuming at station %zu", table_.c_str(), rows, rows + 1);
  }

  void announce() const {
    if (done()) {
      ROS_INFO("collect: all %zu stations are recorded in %s", stations_.size(), table_.c_str());
      return;
    }
    const Eigen::Vector3d p = stations_[next_].position;
    ROS_INFO("collect: station %zu of %zu at (%.4f, %.4f, %.4f) m: place the sensor, then press Enter or call ~capture",
             next_ + 1, stations_.size(), p.x(), p.y(), p.z());
  }

  void onTf(const tf2_msgs::TFMessage::ConstPtr& msg) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!collecting_) return;
    for (const auto& t : msg->transforms) {
      if (t.child_frame_id != sensor_frame_ || t.header.frame_id != tracker_frame_) continue;
      Posed p = emtc::poseFromMsg(t.transform);
      if (!p.position.allFinite() || !p.orientation.coeffs().allFinite()) continue;
      p.orientation.normalize();
      samples_seen_.push_back(p);
    }
    if (int(samples_seen_.size()) >= samples_) cv_.notify_all();
  }

  bool onCapture(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
    std::tie(res.success, res.message) = capture();
    if (!res.success) ROS_WARN("collect: %s", res.message.c_str());
    return true;
  }

  std::string tracker_frame_, sensor_frame_, table_;
  int samples_ = 60;
  double max_scatter_ = 0.002, max_scatter_deg_ = 0.5;
  std::vector<Posed> stations_;
  std::size_t next_ = 0;
  std::mutex mutex_;
  std::condition_variable cv_;
  bool collecting_ = false;
  std::vector<Posed> samples_seen_;
  ros::Subscriber sub_;
  ros::ServiceServer capture_;
};

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "collect");
  ros::NodeHandle nh, pnh("~");
  try {
    Collector c(nh, pnh);
    ros::AsyncSpinner spinner(2);  // readings keep arriving while a capture waits for them
    spinner.start();
    bool interactive = true;
    pnh.param("interactive", interactive, true);
    if (interactive) {
      std::thread([&c] {
        for (std::string line; ros::ok() && std::getline(std::cin, line);) {
          const auto r = c.capture();
          std::cout << r.second << std::endl;
        }
      }).detach();
    }
    ros::waitForShutdown();
  } catch (const std::exception& e) {
    ROS_FATAL("collect: %s", e.what());
    return 2;
  }
  return 0;
}
