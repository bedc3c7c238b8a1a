// emtc_ros_bench: the correction nodelet beside a plain relay (topic_tools relay) of the same
// messages, in the same run. Publishes identical tf2_msgs/TFMessage streams to /bench/tf_raw (into
// the nodelet) and /bench/relay_in (into the relay), receives /bench/tf and /bench/relay_out, and
// reports per path the latency from publish to arrival (p50, p99) at 16 sensors x 240 Hz, then the
// highest message rate each path held without dropping a transform. Run by bench/run_ros_bench.sh.
#include <ros/ros.h>
#include <tf2_msgs/TFMessage.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <mutex>
#include <vector>

namespace {

struct Path {
  std::mutex m;
  std::vector<double> latency_us;
  std::atomic<long> transforms{0};
  void take(const tf2_msgs::TFMessage::ConstPtr& msg) {
    const double now = ros::WallTime::now().toSec();
    long n = 0;
    for (const auto& t : msg->transforms) n += t.child_frame_id.rfind("s", 0) == 0 ? 1 : 0;
    transforms += n;
    if (msg->transforms.empty()) return;
    std::lock_guard<std::mutex> lock(m);
    latency_us.push_back(1e6 * (now - msg->transforms[0].header.stamp.toSec()));
  }
  void reset() {
    std::lock_guard<std::mutex> lock(m);
    latency_us.clear();
    transforms = 0;
  }
  double percentile(double p) {
    std::lock_guard<std::mutex> lock(m);
    if (latency_us.empty()) return 0;
    std::vector<double> v = latency_us;
    std::sort(v.begin(), v.end());
    return v[std::size_t(p * double(v.size() - 1))];
  }
};

tf2_msgs::TFMessage message(int sensors, const ros::Time& stamp) {
  tf2_msgs::TFMessage m;
  for (int i = 0; i < sensors; ++i) {
    geometry_msgs::TransformStamped t;
    t.header.stamp = stamp;
    t.header.frame_id = "tracker";
    t.child_frame_id = "s" + std::to_string(i + 1);
    t.transform.translation.x = 0.05 * (i % 4) - 0.1;  // inside the CAVE calibration, metres
    t.transform.translation.y = 1.2 + 0.05 * (i / 4);
    t.transform.translation.z = 0.1;
    t.transform.rotation.w = 1;
    m.transforms.push_back(t);
  }
  return m;
}

// Publishes `rate` messages per second for `seconds` to a and b (b may be null); returns messages sent.
long drive(ros::Publisher* a, ros::Publisher* b, int sensors, double rate, double seconds) {
  const ros::WallTime start = ros::WallTime::now();
  long sent = 0;
  while (ros::ok()) {
    const double t = (ros::WallTime::now() - start).toSec();
    if (t >= seconds) break;
    if (sent < long(t * rate)) {
      const tf2_msgs::TFMessage m = message(sensors, ros::Time::now());
      if (a) a->publish(m);
      if (b) b->publish(m);
      ++sent;
    }
  }
  return sent;
}

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "emtc_ros_bench");
  ros::NodeHandle nh, pnh("~");
  int sensors = 16;
  double rate = 240, seconds = 5;
  pnh.param("sensors", sensors, 16);
  pnh.param("rate", rate, 240.0);
  pnh.param("seconds", seconds, 5.0);
  Path corrected, relayed;
  auto hints = ros::TransportHints().tcpNoDelay();
  ros::Subscriber s1 = nh.subscribe<tf2_msgs::TFMessage>("/bench/tf", 10000, [&](const tf2_msgs::TFMessage::ConstPtr& m) { corrected.take(m); }, ros::VoidConstPtr(), hints);
  ros::Subscriber s2 = nh.subscribe<tf2_msgs::TFMessage>("/bench/relay_out", 10000, [&](const tf2_msgs::TFMessage::ConstPtr& m) { relayed.take(m); }, ros::VoidConstPtr(), hints);
  ros::Publisher p1 = nh.advertise<tf2_msgs::TFMessage>("/bench/tf_raw", 10000);
  ros::Publisher p2 = nh.advertise<tf2_msgs::TFMessage>("/bench/relay_in", 10000);
  ros::AsyncSpinner spinner(2);
  spinner.start();
  for (int i = 0; i < 200 && (p1.getNumSubscribers() == 0 || p2.getNumSubscribers() == 0 || s1.getNumPublishers() == 0 ||
                              s2.getNumPublishers() == 0); ++i) {
    ros::WallDuration(0.05).sleep();
  }
  drive(&p1, &p2, sensors, rate, 1.0);  // warm-up
  ros::WallDuration(0.5).sleep();
  corrected.reset();
  relayed.reset();
  const long sent = drive(&p1, &p2, sensors, rate, seconds);
  ros::WallDuration(0.5).sleep();
  std::printf("emtc node benchmark: %d sensors x %.0f Hz for %.0f s (%ld messages, %ld transforms per path)\n", sensors, rate,
              seconds, sent, sent * sensors);
  std::printf("%-32s %10s %10s %12s\n", "path", "p50 (us)", "p99 (us)", "transforms");
  std::printf("%-32s %10.1f %10.1f %12ld\n", "topic_tools relay", relayed.percentile(0.5), relayed.percentile(0.99), relayed.transforms.load());
  std::printf("%-32s %10.1f %10.1f %12ld\n", "emtc CorrectionNodelet", corrected.percentile(0.5), corrected.percentile(0.99), corrected.transforms.load());
  std::printf("%-32s %10.1f %10.1f\n", "added by emtc", corrected.percentile(0.5) - relayed.percentile(0.5),
              corrected.percentile(0.99) - relayed.percentile(0.99));

  // Throughput: the highest rate at which every transform arrives, each path driven alone (two
  // cores: driving both at once would measure the machine, not the path).
  std::printf("\nrate sweep, each path alone (%d transforms per message, 2 s per step): transforms/s sent, received\n", sensors);
  double held[2] = {0, 0};
  const char* names[2] = {"topic_tools relay", "emtc CorrectionNodelet"};
  ros::Publisher* pubs[2] = {&p2, &p1};
  Path* paths[2] = {&relayed, &corrected};
  for (int k = 0; k < 2; ++k) {
    for (double r : {1000.0, 2000.0, 4000.0, 6000.0, 8000.0, 10000.0, 12000.0, 16000.0}) {
      paths[k]->reset();
      const long n = drive(pubs[k], nullptr, sensors, r, 2.0);
      ros::WallDuration(1.0).sleep();
      const long want = n * sensors;
      const bool ok = paths[k]->transforms.load() >= want;
      std::printf("  %-24s %8.0f /s: %8ld of %8ld %s\n", names[k], double(want) / 2.0, paths[k]->transforms.load(), want,
                  ok ? "ok" : "DROPS");
      if (!ok) break;
      held[k] = double(want) / 2.0;
    }
  }
  std::printf("highest rate held without drops: relay %.0f transforms/s, emtc %.0f transforms/s\n", held[0], held[1]);
  std::fflush(stdout);
  ros::shutdown();
  return 0;
}
