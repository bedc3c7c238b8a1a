// emtc_ros_bench: the correction nodelet beside a plain relay (topic_tools relay) of the same
// messages, in the same run. Publishes identical tf2_msgs/TFMessage streams to /bench/tf_raw (into
// the nodelet) and /bench/relay_in (into the relay), receives /bench/tf and /bench/relay_out, and
// reports per path the latency from publish to arrival (p50, p99) at 16 sensors x 240 Hz, then the
// highest message rate each path held without dropping a transform. Run by bench/run_ros_bench.sh.
//
// With ~refit_service (bench/run_ros_bench.sh refit): the self-calibration nodelet sits in the
// same manager, restored from a table of 300 stations, and its ~refit is called every 0.3 s
// during the B phases, so that refits run back to back in the background; phases A (no refits)
// and B alternate 5 times and the medians are compared. With ~cpu_node, that node's CPU time
// per second (from /proc, over the whole run) is reported too.
//
// With ~compare_rounds (bench/run_ros_bench.sh compare): the standalone correction_node beside
// emtc_tf_relay (bench/tf_relay.cpp, a minimal roscpp relay), each in its own process and driven
// alone, A B A B for that many rounds; per round and path the latency, the CPU time of the
// path's process per 1,000 transforms (all its threads, /proc/PID/task/*/schedstat, ns) and the
// highest rate held without a drop; medians over the rounds. ~compare_auto adds a third path, a
// correction_node with the default calibration of a 1331-station table.
//
// With ~soak_minutes (bench/soak.sh): the soak, see soak() below; with ~abuse_seconds
// (bench/soak.sh abuse): the abuse run, see abuse().
#include <ros/ros.h>
#include <std_srvs/Trigger.h>
#include <tf2_msgs/TFMessage.h>
#include <dirent.h>
#include <unistd.h>
#include <xmlrpcpp/XmlRpcClient.h>

#include <algorithm>
#include <cmath>
#include <atomic>
#include <cstdio>
#include <fstream>
#include <memory>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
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

// The process id of ROS node `name` (the master's lookupNode, then the node's getPid), or -1.
int nodePid(const std::string& name) {
  XmlRpc::XmlRpcValue args, result, payload;
  args[0] = ros::this_node::getName();
  args[1] = name;
  if (!ros::master::execute("lookupNode", args, result, payload, true)) return -1;
  const std::string uri = payload;  // http://host:port/
  const std::size_t h = uri.find("//"), c = uri.rfind(':');
  if (h == std::string::npos || c == std::string::npos || c < h) return -1;
  const std::string host = uri.substr(h + 2, c - h - 2);
  const int port = std::atoi(uri.c_str() + c + 1);
  XmlRpc::XmlRpcClient client(host.c_str(), port, "/");
  XmlRpc::XmlRpcValue a, r;
  a[0] = ros::this_node::getName();
  if (!client.execute("getPid", a, r) || r.getType() != XmlRpc::XmlRpcValue::TypeArray || r.size() < 3) return -1;
  return int(r[2]);
}

// User + system CPU seconds of process `pid` so far (/proc/PID/stat, fields 14 and 15).
double cpuSeconds(int pid) {
  std::ifstream f("/proc/" + std::to_string(pid) + "/stat");
  std::string text((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  const std::size_t close = text.rfind(')');  // the command name may hold spaces
  if (close == std::string::npos) return -1;
  std::istringstream rest(text.substr(close + 2));
  std::string field;
  double ticks = 0;
  for (int i = 3; rest >> field; ++i) {
    if (i == 14 || i == 15) ticks += std::stod(field);
    if (i == 15) break;
  }
  return ticks / double(sysconf(_SC_CLK_TCK));
}

// CPU nanoseconds of every thread of process `pid` so far (the first field of each
// /proc/PID/task/TID/schedstat: time on a CPU, in ns, where /proc/PID/stat counts 10 ms ticks).
double cpuNs(int pid) {
  const std::string dir = "/proc/" + std::to_string(pid) + "/task";
  std::unique_ptr<DIR, int (*)(DIR*)> d(opendir(dir.c_str()), closedir);
  if (!d) return -1;
  double ns = 0;
  while (const dirent* e = readdir(d.get())) {
    if (e->d_name[0] == '.') continue;
    std::ifstream f(dir + "/" + e->d_name + "/schedstat");
    double t = 0;
    if (f >> t) ns += t;
  }
  return ns;
}

// Resident memory of process `pid` (kB, VmRSS of /proc/PID/status), or -1.
long residentKb(int pid) {
  std::ifstream f("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(f, line)) {
    if (line.rfind("VmRSS:", 0) == 0) return std::atol(line.c_str() + 6);
  }
  return -1;
}

// The soak (bench/soak.sh): `sensors` x `rate` Hz into the nodelet for `minutes`, paced (no busy
// wait), `reload_service` called every `reload_period` s (~reload_period, default 10); per minute the latency p50/p99, the transforms that
// did not arrive and the manager's resident memory.
int soak(ros::Publisher& pub, Path& corrected, int sensors, double rate, double minutes, const std::string& reload_service,
         const std::string& rss_node, double reload_period) {
  const int pid = rss_node.empty() ? -1 : nodePid(rss_node);
  std::atomic<bool> stop{false};
  std::atomic<long> reloads{0}, reload_failures{0};
  std::thread reloader([&] {
    ros::WallTime next = ros::WallTime::now() + ros::WallDuration(reload_period);
    while (!stop) {
      if (ros::WallTime::now() >= next) {
        std_srvs::Trigger t;
        if (ros::service::call(reload_service, t) && t.response.success) ++reloads; else ++reload_failures;
        next += ros::WallDuration(reload_period);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  });
  std::printf("emtc soak: %d sensors x %.0f Hz through the CorrectionNodelet for %.0f min, %s every %g s\n", sensors, rate, minutes,
              reload_service.c_str(), reload_period);
  std::printf("%6s %10s %10s %12s %8s %12s\n", "minute", "p50 (us)", "p99 (us)", "transforms", "drops", "RSS (kB)");
  long total_drops = 0, rss_warm = -1, rss_last = -1;
  const auto period = std::chrono::duration<double>(1.0 / rate);
  for (int minute = 1; minute <= int(minutes) && ros::ok(); ++minute) {
    corrected.reset();
    long sent = 0;
    auto next = std::chrono::steady_clock::now();
    const auto end = next + std::chrono::seconds(60);
    while (ros::ok() && next < end) {
      pub.publish(message(sensors, ros::Time::now()));
      ++sent;
      next += std::chrono::duration_cast<std::chrono::steady_clock::duration>(period);
      std::this_thread::sleep_until(next);
    }
    ros::WallDuration(0.5).sleep();  // the last messages arrive
    const long want = sent * sensors, got = corrected.transforms.load(), drops = std::max(0L, want - got);
    total_drops += drops;
    rss_last = pid > 0 ? residentKb(pid) : -1;
    if (minute == 1) rss_warm = rss_last;
    std::printf("%6d %10.1f %10.1f %12ld %8ld %12ld\n", minute, corrected.percentile(0.5), corrected.percentile(0.99), got, drops, rss_last);
    std::fflush(stdout);  // a whole row at once: roslaunch --screen interleaves the nodes' output
  }
  stop = true;
  reloader.join();
  std::printf("soak: %ld transforms dropped in all; %ld reloads (%ld failed); resident memory after the first minute %ld kB, at the end %ld kB (%+ld kB)\n",
              total_drops, reloads.load(), reload_failures.load(), rss_warm, rss_last, rss_last - rss_warm);
  std::fflush(stdout);
  // The verdict bench/soak.sh passes on: no drop, every reload served, memory flat after warm-up.
  const bool flat = rss_warm < 0 || rss_last - rss_warm < 1024;
  return total_drops == 0 && reload_failures == 0 && flat ? 0 : 1;
}

// The abuse run (bench/soak.sh abuse): for `seconds`, messages of the 16 sensors that are bad in
// every way a driver or an attacker can make them (NaN, inf, denormals, 1e300, DBL_MAX, zero and
// non-unit quaternions, empty and 1 MB frame names, stamps an hour ahead and a minute back,
// 10,000 transforms in one message, a flood of unique frame names), interleaved with good ones.
// Every corrected sensor transform that comes out must be finite with a unit quaternion; the
// good readings must keep coming out; the manager's memory must stay flat.
int abuse(ros::Publisher& pub, double seconds, const std::string& rss_node) {
  std::atomic<long> invalid{0}, good_out{0};
  ros::NodeHandle nh;
  ros::Subscriber sub = nh.subscribe<tf2_msgs::TFMessage>("/bench/tf", 10000, [&](const tf2_msgs::TFMessage::ConstPtr& m) {
    for (const auto& t : m->transforms) {
      if (t.child_frame_id.size() > 3 || t.child_frame_id.rfind("s", 0) != 0) continue;  // the sensors s1..s16
      const auto& p = t.transform.translation;
      const auto& q = t.transform.rotation;
      const double n = std::sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
      if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z) || !(std::abs(n - 1) < 1e-6)) ++invalid;
      else ++good_out;
    }
  }, ros::VoidConstPtr(), ros::TransportHints().tcpNoDelay());
  for (int i = 0; i < 100 && sub.getNumPublishers() == 0; ++i) ros::WallDuration(0.05).sleep();
  const int pid = rss_node.empty() ? -1 : nodePid(rss_node);
  const double bad[] = {std::nan(""), INFINITY, -INFINITY, 5e-324, 1e300, -1e300, 1.7976931348623157e308, 1e-310};
  const std::string huge(1 << 20, 'x');
  long sent = 0, good_in = 0, flood = 0, rss_first = -1, rss_last = -1;
  const ros::WallTime start = ros::WallTime::now();
  ros::WallTime next_rss = start + ros::WallDuration(10.0);
  std::printf("emtc abuse: bad sensor transforms into the CorrectionNodelet for %.0f s\n", seconds);
  std::printf("%8s %12s %12s %12s\n", "s", "messages", "invalid out", "RSS (kB)");
  while (ros::ok() && (ros::WallTime::now() - start).toSec() < seconds) {
    tf2_msgs::TFMessage m = message(16, ros::Time::now());
    const long k = sent++;
    for (std::size_t i = 0; i < m.transforms.size(); ++i) {
      auto& t = m.transforms[i];
      switch ((k + long(i)) % 12) {
        case 0: t.transform.translation.x = bad[(k / 12 + long(i)) % 8]; break;
        case 1: t.transform.translation.y = bad[(k / 7 + long(i)) % 8]; t.transform.translation.z = bad[(k / 5) % 8]; break;
        case 2: t.transform.rotation.w = 0; break;  // zero quaternion
        case 3: t.transform.rotation.w = 0.5; break;  // not unit
        case 4: t.transform.rotation.x = std::nan(""); break;
        case 5: t.header.stamp += ros::Duration(3600); break;  // an hour ahead
        case 6: t.header.stamp -= ros::Duration(60); break;   // a minute back
        case 7: t.child_frame_id = ""; break;
        case 8: t.child_frame_id = "flood_" + std::to_string(flood++); break;  // a new frame name every time
        case 9: t.header.frame_id = "not_the_tracker"; break;
        default: ++good_in; break;  // two in twelve stay good
      }
    }
    if (k % 500 == 0) {  // now and then: a 1 MB frame name, and a message of 10,000 transforms
      geometry_msgs::TransformStamped t = m.transforms[0];
      t.child_frame_id = huge;
      m.transforms.push_back(t);
      tf2_msgs::TFMessage big = message(16, ros::Time::now());
      while (big.transforms.size() < 10000) big.transforms.push_back(big.transforms[big.transforms.size() % 16]);
      pub.publish(big);
    }
    pub.publish(m);
    if (ros::WallTime::now() >= next_rss) {
      rss_last = pid > 0 ? residentKb(pid) : -1;
      if (rss_first < 0) rss_first = rss_last;
      std::printf("%8.0f %12ld %12ld %12ld\n", (ros::WallTime::now() - start).toSec(), sent, invalid.load(), rss_last);
      std::fflush(stdout);
      next_rss += ros::WallDuration(10.0);
    }
    std::this_thread::sleep_for(std::chrono::microseconds(500));  // about 2000 messages/s, 32,000 transforms/s
  }
  ros::WallDuration(1.0).sleep();
  std::printf("abuse: %ld messages (%ld sensor readings left unmodified among them), %ld corrected sensor transforms out, %ld of them invalid; "
              "%ld unique frame names; resident memory after 10 s %ld kB, at the end %ld kB (%+ld kB)\n",
              sent, good_in, good_out.load(), invalid.load(), flood, rss_first, rss_last, rss_last - rss_first);
  std::fflush(stdout);
  return invalid == 0 && good_out > 0 ? 0 : 1;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace


// One path of the comparison: its topics, the node that forwards them, and what it measured.
struct ComparedPath {
  std::string name, node;
  ros::Publisher pub;
  ros::Subscriber sub;
  std::unique_ptr<Path> path = std::make_unique<Path>();
  int pid = -1;
  std::vector<double> p50, p99, cpu_us_per_1000, held;
};

// The comparison (see the top of the file): paths[0] is the baseline.
int compare(std::vector<ComparedPath>& paths, int rounds, int sensors, double rate, double seconds) {
  for (ComparedPath& c : paths) {
    c.pid = nodePid(c.node);
    if (c.pid <= 0) {
      std::fprintf(stderr, "emtc_ros_bench: no process id for node %s\n", c.node.c_str());
      return 2;
    }
  }
  std::printf("emtc node beside a minimal C++ relay: %d sensors x %.0f Hz, %.0f s a run, each path alone, %d rounds of %zu paths in turn\n",
              sensors, rate, seconds, rounds, paths.size());
  for (int round = 0; round < rounds; ++round) {
    for (ComparedPath& c : paths) {
      c.path->reset();
      const double cpu0 = cpuNs(c.pid);
      const long n = drive(&c.pub, nullptr, sensors, rate, seconds);
      ros::WallDuration(0.5).sleep();
      const double cpu = cpuNs(c.pid) - cpu0;
      const long got = c.path->transforms.load();
      c.p50.push_back(c.path->percentile(0.5));
      c.p99.push_back(c.path->percentile(0.99));
      c.cpu_us_per_1000.push_back(got > 0 ? 1e-3 * cpu / (double(got) / 1000.0) : 0);
      // The highest rate held: rising steps of 2 s, the last one at which every transform arrived.
      double held = 0;
      for (double r : {2000.0, 4000.0, 6000.0, 8000.0, 10000.0, 12000.0, 16000.0}) {
        c.path->reset();
        const long m = drive(&c.pub, nullptr, sensors, r, 2.0);
        ros::WallDuration(1.0).sleep();
        if (c.path->transforms.load() < m * sensors) break;
        held = double(m * sensors) / 2.0;
      }
      c.held.push_back(held);
      std::printf("  round %d %-28s p50 %7.1f us  p99 %7.1f us  CPU %6.1f us per 1000 transforms (%ld of %ld arrived)  held %.0f /s\n",
                  round + 1, c.name.c_str(), c.p50.back(), c.p99.back(), c.cpu_us_per_1000.back(), got, n * sensors, held);
      std::fflush(stdout);
    }
  }
  const ComparedPath& base = paths[0];
  std::printf("medians of %d rounds:\n", rounds);
  for (const ComparedPath& c : paths) {
    std::printf("  %-28s p50 %7.1f us  p99 %7.1f us  CPU %6.1f us per 1000 transforms  held %.0f transforms/s\n", c.name.c_str(),
                median(c.p50), median(c.p99), median(c.cpu_us_per_1000), median(c.held));
  }
  for (std::size_t k = 1; k < paths.size(); ++k) {
    const ComparedPath& c = paths[k];
    std::printf("  %s against %s: added latency p50 %+.1f us, p99 %+.1f us; CPU per transform %.3fx; highest rate held %.3fx\n",
                c.name.c_str(), base.name.c_str(), median(c.p50) - median(base.p50), median(c.p99) - median(base.p99),
                median(c.cpu_us_per_1000) / median(base.cpu_us_per_1000), median(c.held) / std::max(1.0, median(base.held)));
  }
  std::fflush(stdout);
  return 0;
}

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
  int compare_rounds = 0;
  pnh.param("compare_rounds", compare_rounds, 0);
  if (compare_rounds > 0) {
    bool compare_auto = false;
    pnh.param("compare_auto", compare_auto, false);
    std::vector<ComparedPath> paths(compare_auto ? 3 : 2);
    const char* names[3] = {"emtc_tf_relay", "emtc correction_node", "emtc correction_node, 1331"};
    const char* nodes[3] = {"/bench_cxx_relay", "/bench_emtc_node", "/bench_emtc_auto_node"};
    const char* topics[3] = {"/bench/cxx_relay", "/bench/emtc_node", "/bench/emtc_auto_node"};
    for (std::size_t k = 0; k < paths.size(); ++k) {
      ComparedPath& c = paths[k];
      c.name = names[k];
      c.node = nodes[k];
      Path* path = c.path.get();
      c.sub = nh.subscribe<tf2_msgs::TFMessage>(std::string(topics[k]) + "/tf", 10000, [path](const tf2_msgs::TFMessage::ConstPtr& m) { path->take(m); },
                                                ros::VoidConstPtr(), hints);
      c.pub = nh.advertise<tf2_msgs::TFMessage>(std::string(topics[k]) + "/tf_raw", 10000);
    }
    for (int i = 0; i < 400; ++i) {
      bool ready = true;
      for (const ComparedPath& c : paths) ready = ready && c.pub.getNumSubscribers() > 0 && c.sub.getNumPublishers() > 0;
      if (ready) break;
      ros::WallDuration(0.05).sleep();
    }
    for (ComparedPath& c : paths) drive(&c.pub, nullptr, sensors, rate, 1.0);  // warm-up
    ros::WallDuration(0.5).sleep();
    const int status = compare(paths, compare_rounds, sensors, rate, seconds);
    ros::shutdown();
    return status;
  }
  drive(&p1, &p2, sensors, rate, 1.0);  // warm-up
  ros::WallDuration(0.5).sleep();

  double abuse_seconds = 0;
  pnh.param("abuse_seconds", abuse_seconds, 0.0);
  if (abuse_seconds > 0) {
    std::string rss_node;
    pnh.param<std::string>("rss_node", rss_node, "/bench_manager");
    const int status = abuse(p1, abuse_seconds, rss_node);
    ros::shutdown();
    return status;
  }
  double soak_minutes = 0;
  pnh.param("soak_minutes", soak_minutes, 0.0);
  if (soak_minutes > 0) {
    std::string reload_service, rss_node;
    pnh.param<std::string>("reload_service", reload_service, "/bench_correction/reload");
    pnh.param<std::string>("rss_node", rss_node, "/bench_manager");
    double reload_period = 10;
    pnh.param("reload_period", reload_period, 10.0);
    if (!(reload_period >= 0.05)) {
      ROS_ERROR("emtc_ros_bench: parameter '%s' must be at least 0.05 s (got %g)", pnh.resolveName("reload_period").c_str(), reload_period);
      ros::shutdown();
      return 2;
    }
    const int status = soak(p1, corrected, sensors, rate, soak_minutes, reload_service, rss_node, reload_period);
    ros::shutdown();
    return status;
  }

  std::string refit_service, cpu_node;
  pnh.param<std::string>("refit_service", refit_service, "");
  pnh.param<std::string>("cpu_node", cpu_node, "");
  if (!refit_service.empty()) {
    const int pid = cpu_node.empty() ? -1 : nodePid(cpu_node);
    const double cpu0 = pid > 0 ? cpuSeconds(pid) : -1;
    const ros::WallTime wall0 = ros::WallTime::now();
    std::atomic<bool> refitting{false}, stop{false};
    std::atomic<long> refit_calls{0};
    std::thread caller([&] {
      while (!stop) {
        if (refitting) {
          std_srvs::Trigger t;
          if (ros::service::call(refit_service, t) && t.response.success) ++refit_calls;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(300));
      }
    });
    std::vector<double> p50[2], p99[2], got[2];
    for (int run = 0; run < 5; ++run) {
      for (int phase = 0; phase < 2; ++phase) {  // A: no refits, B: refits running
        refitting = phase == 1;
        ros::WallDuration(phase == 1 ? 1.0 : 0.5).sleep();  // B: let the first refit start
        corrected.reset();
        const long n = drive(&p1, nullptr, sensors, rate, seconds);
        ros::WallDuration(0.5).sleep();
        p50[phase].push_back(corrected.percentile(0.5));
        p99[phase].push_back(corrected.percentile(0.99));
        got[phase].push_back(double(corrected.transforms.load()) / double(std::max(1L, n * sensors)));
        std::printf("  run %d %s: p50 %.1f us, p99 %.1f us, %.4f of the transforms arrived\n", run + 1, phase ? "B (refitting)" : "A (idle)     ",
                    p50[phase].back(), p99[phase].back(), got[phase].back());
      }
    }
    refitting = false;
    // Throughput under refits: the nodelet alone at rising rates, A then B.
    double held[2] = {0, 0};
    for (int phase = 0; phase < 2; ++phase) {
      refitting = phase == 1;
      ros::WallDuration(1.0).sleep();
      for (double r : {1000.0, 2000.0, 4000.0, 6000.0, 8000.0, 10000.0, 12000.0, 16000.0}) {
        corrected.reset();
        const long n = drive(&p1, nullptr, sensors, r, 2.0);
        ros::WallDuration(1.0).sleep();
        if (corrected.transforms.load() < n * sensors) break;
        held[phase] = double(n * sensors) / 2.0;
      }
    }
    stop = true;
    caller.join();
    std::printf("emtc CorrectionNodelet with the self-calibration refitting in the same manager (%ld refits requested), medians of 5:\n",
                refit_calls.load());
    std::printf("  latency p50: idle %.1f us, refitting %.1f us (%+.1f%%)\n", median(p50[0]), median(p50[1]),
                100 * (median(p50[1]) / median(p50[0]) - 1));
    std::printf("  latency p99: idle %.1f us, refitting %.1f us (%+.1f%%)\n", median(p99[0]), median(p99[1]),
                100 * (median(p99[1]) / median(p99[0]) - 1));
    std::printf("  highest rate held without drops: idle %.0f, refitting %.0f transforms/s\n", held[0], held[1]);
    if (pid > 0) {
      const double cpu = cpuSeconds(pid) - cpu0, wall = (ros::WallTime::now() - wall0).toSec();
      std::printf("  %s (pid %d): %.1f ms of CPU per second over %.0f s\n", cpu_node.c_str(), pid, 1000 * cpu / wall, wall);
    }
    std::fflush(stdout);
    ros::shutdown();
    return 0;
  }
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
