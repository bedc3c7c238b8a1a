// error_monitor: prints, every second, how far the raw and the corrected sensor frames are from
// the simulated tracker's <frame>_truth frames, and a summary at the end.
//
// Subscribes `tf_raw` (raw readings with their truth) and `tf` (corrected readings with their
// truth, passed through by the correction node). Parameters: ~sensors (list of frame names),
// ~corrected_suffix (name of the corrected frame after the sensor's, default "").
#include <ros/ros.h>
#include <tf2_msgs/TFMessage.h>

#include <Eigen/Geometry>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include "emtc/ros/msg_conversions.h"

namespace {

struct Accumulator {
  double sum_d = 0, max_d = 0, sum_a = 0, max_a = 0;
  long n = 0;
  void add(double d, double a) {
    sum_d += d;
    sum_a += a;
    max_d = std::max(max_d, d);
    max_a = std::max(max_a, a);
    ++n;
  }
};

class Monitor {
 public:
  Monitor(ros::NodeHandle nh, ros::NodeHandle pnh) {
    pnh.getParam("sensors", sensors_);
    pnh.param<std::string>("corrected_suffix", suffix_, "");
    raw_sub_ = nh.subscribe<tf2_msgs::TFMessage>("tf_raw", 100, [this](const tf2_msgs::TFMessage::ConstPtr& m) { take(*m, "", raw_, raw_all_); });
    cor_sub_ = nh.subscribe<tf2_msgs::TFMessage>("tf", 100, [this](const tf2_msgs::TFMessage::ConstPtr& m) { take(*m, suffix_, cor_, cor_all_); });
    timer_ = nh.createWallTimer(ros::WallDuration(1.0), [this](const ros::WallTimerEvent&) { report(); });
  }

  void summary() {
    std::printf("emtc demo summary over %d s: %ld raw and %ld corrected poses against truth\n", seconds_, raw_all_.n, cor_all_.n);
    line("  raw      ", raw_all_);
    line("  corrected", cor_all_);
    if (raw_all_.n && cor_all_.n) {
      std::printf("  mean position error %.1f mm -> %.1f mm (%.1fx smaller), mean rotation error %.2f -> %.2f deg\n",
                  1e3 * raw_all_.sum_d / raw_all_.n, 1e3 * cor_all_.sum_d / cor_all_.n,
                  (raw_all_.sum_d / raw_all_.n) / (cor_all_.sum_d / cor_all_.n), raw_all_.sum_a / raw_all_.n,
                  cor_all_.sum_a / cor_all_.n);
    }
    std::fflush(stdout);
  }

 private:
  void take(const tf2_msgs::TFMessage& m, const std::string& suffix, Accumulator& now, Accumulator& all) {
    std::map<std::string, emtc::Posed> by_child;
    for (const auto& t : m.transforms) by_child[t.child_frame_id] = emtc::poseFromMsg(t.transform);
    for (const std::string& s : sensors_) {
      const auto est = by_child.find(s + suffix);
      const auto truth = by_child.find(s + "_truth");
      if (est == by_child.end() || truth == by_child.end()) continue;
      const double d = (est->second.position - truth->second.position).norm();
      const double a = est->second.orientation.angularDistance(truth->second.orientation) * 180 / EIGEN_PI;
      now.add(d, a);
      all.add(d, a);
    }
  }
  static void line(const char* label, const Accumulator& a) {
    if (a.n == 0) {
      std::printf("%s: no poses yet\n", label);
      return;
    }
    std::printf("%s: position mean %7.1f mm max %7.1f mm | rotation mean %5.2f deg max %5.2f deg (%ld poses)\n", label,
                1e3 * a.sum_d / a.n, 1e3 * a.max_d, a.sum_a / a.n, a.max_a, a.n);
  }
  void report() {
    ++seconds_;
    std::printf("t=%2d s\n", seconds_);
    line("  raw      ", raw_);
    line("  corrected", cor_);
    std::fflush(stdout);
    raw_ = cor_ = Accumulator();
  }

  std::vector<std::string> sensors_;
  std::string suffix_;
  ros::Subscriber raw_sub_, cor_sub_;
  ros::WallTimer timer_;
  Accumulator raw_, cor_, raw_all_, cor_all_;
  int seconds_ = 0;
};

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "error_monitor");
  Monitor m{ros::NodeHandle(), ros::NodeHandle("~")};
  ros::spin();
  m.summary();
  return 0;
}
