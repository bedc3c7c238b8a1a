// error_monitor: prints, every second, how far the raw and the corrected sensor frames are from
// the simulated tracker's <frame>_truth frames, and a summary at the end.
//
// Subscribes `tf_raw` (raw readings with their truth) and `tf` (corrected readings with their
// truth, passed through by the correction node). Parameters: ~sensors (list of frame names),
// ~corrected_suffix (name of the corrected frame after the sensor's, default "").
// For the self-calibration demo: ~add_metal_at (s, 0: never) calls /simulated_tracker/add_metal
// then; ~events (default /emtc_self_calibration/events) are recorded with their time; ~summary
// (a file) receives, at the end, one JSON object: `windows` (per 10 s: t0, t1, raw_mm,
// corrected_mm, raw_deg, corrected_deg), `swaps` (times of the calibration swaps), `change`
// (the metal's time, the first change event after it, the corrected error within ~change_radius
// of the metal (/simulated_tracker/added_metal_at_m) before it, when that error came back
// within 20%, and the change events).
#include <ros/ros.h>
#include <std_msgs/String.h>
#include <std_srvs/Trigger.h>
#include <tf2_msgs/TFMessage.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "emtc/io/atomic_file.hpp"
#include "emtc/io/text.hpp"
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
    pnh.param("add_metal_at", add_metal_at_, 0.0);
    pnh.param("change_radius", change_radius_, 0.6);

    pnh.param<std::string>("summary", summary_path_, "");
    std::string events;
    pnh.param<std::string>("events", events, "/emtc_self_calibration/events");
    events_sub_ = nh.subscribe<std_msgs::String>(events, 100, [this](const std_msgs::String::ConstPtr& m) {
      events_.push_back({double(seconds_), m->data});
      std::printf("event at t=%d s: %s\n", seconds_, m->data.c_str());
      std::fflush(stdout);
    });
  }

  /// The JSON summary (~summary), written atomically.
  void writeSummary() const {
    if (summary_path_.empty()) return;
    using emtc::io::formatExact;
    auto num = [](double v) { return std::isfinite(v) ? formatExact(v) : std::string("null"); };
    std::string j = "{\"windows\": [";
    for (std::size_t i = 0; i < windows_.size(); ++i) {
      const Window& w = windows_[i];
      const Accumulator &r = w.raw, &c = w.cor;
      j += std::string(i ? ", " : "") + "{\"t0\": " + num(w.t0) + ", \"t1\": " + num(w.t0 + 10) + ", \"raw_mm\": " +
           num(r.n ? 1e3 * r.sum_d / r.n : NAN) + ", \"corrected_mm\": " + num(c.n ? 1e3 * c.sum_d / c.n : NAN) + ", \"raw_deg\": " +
           num(r.n ? r.sum_a / r.n : NAN) + ", \"corrected_deg\": " + num(c.n ? c.sum_a / c.n : NAN) + "}";
    }
    j += "], \"swaps\": [";
    bool first = true;
    for (const auto& [t, text] : events_) {
      if (text.rfind("swap", 0) != 0) continue;
      j += std::string(first ? "" : ", ") + num(t);
      first = false;
    }
    j += "], \"change\": ";
    if (metal_added_at_ < 0) {
      j += "null";
    } else {
      // The region: corrected poses within change_radius of the metal. Before: its mean over
      // the 30 s before the change; recovered: the end of the first 5 s after the detection whose
      // mean is within 20% of it.
      double detected = NAN;
      for (const auto& [t, text] : events_) {
        if (t >= metal_added_at_ && text.rfind("change", 0) == 0) {
          detected = t;
          break;
        }
      }
      Accumulator before;
      for (const auto& [sec, acc] : region_) {
        if (sec > metal_added_at_ - 30 && sec <= metal_added_at_) {
          before.sum_d += acc.sum_d;
          before.n += acc.n;
        }
      }
      const double before_mm = before.n ? 1e3 * before.sum_d / double(before.n) : NAN;
      double recovered = NAN;
      for (int t0 = int(std::isfinite(detected) ? detected : metal_added_at_); std::isfinite(before_mm) && t0 <= seconds_; ++t0) {
        Accumulator w;
        for (int k = t0; k < t0 + 5; ++k) {
          const auto it = region_.find(k);
          if (it != region_.end()) w.sum_d += it->second.sum_d, w.n += it->second.n;
        }
        if (w.n > 100 && 1e3 * w.sum_d / double(w.n) <= 1.2 * before_mm) {
          recovered = t0 + 5;
          break;
        }
      }
      j += "{\"time\": " + num(metal_added_at_) + ", \"detected\": " + num(detected) + ", \"region_before_mm\": " + num(before_mm) +
           ", \"recovered\": " + num(recovered) + ", \"events\": [";
      first = true;
      for (const auto& [t, text] : events_) {
        if (t < metal_added_at_ || text.rfind("change", 0) != 0) continue;
        std::string quoted;
        for (char ch : text) quoted += ch == '"' || ch == '\\' ? std::string("\\") + ch : std::string(1, ch);
        j += std::string(first ? "" : ", ") + "{\"time\": " + num(t) + ", \"text\": \"" + quoted + "\"}";
        first = false;
      }
      j += "]}";
    }
    j += "}\n";
    emtc::io::writeFileAtomically(summary_path_, j);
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
      if (&all == &cor_all_ && have_metal_ && (truth->second.position - metal_m_).norm() <= change_radius_) region_[seconds_].add(d, a);
      const double t0 = 10.0 * std::floor(seconds_ / 10.0);
      if (windows_.empty() || windows_.back().t0 != t0) windows_.push_back({t0, {}, {}});
      (&all == &raw_all_ ? windows_.back().raw : windows_.back().cor).add(d, a);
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
    std::vector<double> at;
    if (!have_metal_ && add_metal_at_ > 0 && ros::param::get("/simulated_tracker/added_metal_at_m", at) && at.size() == 3) {
      metal_m_ = Eigen::Vector3d(at[0], at[1], at[2]);  // the region the summary follows
      have_metal_ = true;
    }
    if (add_metal_at_ > 0 && metal_added_at_ < 0 && seconds_ >= add_metal_at_) {
      std_srvs::Trigger call;
      const bool ok = ros::service::call("/simulated_tracker/add_metal", call) && call.response.success;
      metal_added_at_ = seconds_;

      std::printf("metal added at t=%d s: %s\n", seconds_, ok ? call.response.message.c_str() : "the call failed");
    }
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
  struct Window {
    double t0;
    Accumulator raw, cor;
  };
  std::vector<Window> windows_;
  double add_metal_at_ = 0, metal_added_at_ = -1;
  std::string summary_path_;
  ros::Subscriber events_sub_;
  std::vector<std::pair<double, std::string>> events_;
  double change_radius_ = 0.6;      ///< m around the added metal: the region the summary follows
  Eigen::Vector3d metal_m_ = Eigen::Vector3d::Zero();
  bool have_metal_ = false;
  std::map<int, Accumulator> region_;  ///< corrected error near the metal, per second
};

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "error_monitor");
  Monitor m{ros::NodeHandle(), ros::NodeHandle("~")};
  ros::spin();
  m.summary();
  m.writeSummary();
  return 0;
}
