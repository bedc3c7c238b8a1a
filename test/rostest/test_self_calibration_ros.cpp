// rostest: the self-calibration nodelet learns a calibration from the simulated optical reference
// and swaps it into the correction nodelet of the same manager; every corrected transform on tf
// equals the library's correction of the raw reading by the calibration in use at that moment
// (none yet: as measured; then each one written, in order), never a mixture; the table on disk
// survives kill -9 of a standalone self_calibration_node and is resumed; bad parameters are
// refused naming the parameter.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <ros/ros.h>
#include <tf2_msgs/TFMessage.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>

#include "emtc/io/calibration_yaml.hpp"
#include "emtc/io/table_csv.hpp"
#include "emtc/online/live_table.hpp"
#include "emtc/ros/msg_conversions.h"

namespace fs = std::filesystem;

namespace {

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

std::size_t rows(const std::string& table) {
  std::size_t n = 0;
  std::istringstream in(slurp(table));
  for (std::string line; std::getline(in, line);) n += !line.empty() && line[0] != '#' && line.rfind("true_x", 0) != 0;
  return n;
}

TEST(SelfCalibrationRos, EveryCorrectedTransformIsTheLibrarysCorrectionByTheCalibrationInUseAndSwapsOnlyMoveForward) {
  ros::NodeHandle nh;
  std::string work;
  ASSERT_TRUE(ros::param::get("/test_work", work));
  const std::string cal_path = work + "/calibration.yaml";
  std::mutex m;
  std::map<std::int64_t, emtc::Posed> raw;            // sensor_1 by stamp
  std::vector<std::pair<std::int64_t, emtc::Posed>> corrected;
  ros::Subscriber raw_sub = nh.subscribe<tf2_msgs::TFMessage>("/tf_raw", 1000, [&](const tf2_msgs::TFMessage::ConstPtr& msg) {
    std::lock_guard<std::mutex> lock(m);
    for (const auto& t : msg->transforms)
      if (t.child_frame_id == "sensor_1") raw[std::int64_t(t.header.stamp.toNSec())] = emtc::poseFromMsg(t.transform);
  });
  ros::Subscriber tf_sub = nh.subscribe<tf2_msgs::TFMessage>("/tf", 1000, [&](const tf2_msgs::TFMessage::ConstPtr& msg) {
    std::lock_guard<std::mutex> lock(m);
    for (const auto& t : msg->transforms)
      if (t.child_frame_id == "sensor_1") corrected.push_back({std::int64_t(t.header.stamp.toNSec()), emtc::poseFromMsg(t.transform)});
  });
  ros::AsyncSpinner spinner(2);
  spinner.start();
  // Each calibration written, read as soon as it appears (the file is replaced by rename).
  std::vector<emtc::Calibrationd> versions;
  struct timespec last{};
  const ros::WallTime start = ros::WallTime::now();
  // Until three versions, then 2 s more (transforms corrected by the last ones), still watching.
  double stop_at = 150;
  while ((ros::WallTime::now() - start).toSec() < stop_at) {
    struct stat st{};
    if (::stat(cal_path.c_str(), &st) == 0 && (st.st_mtim.tv_sec != last.tv_sec || st.st_mtim.tv_nsec != last.tv_nsec)) {
      last = st.st_mtim;
      versions.push_back(emtc::io::readCalibration(cal_path));
      if (versions.size() == 3) stop_at = (ros::WallTime::now() - start).toSec() + 2.0;
    }
    ros::WallDuration(0.005).sleep();
  }
  raw_sub.shutdown();
  tf_sub.shutdown();
  ASSERT_GE(versions.size(), 2u) << "fewer than two calibrations swapped in within 150 s";
  std::lock_guard<std::mutex> lock(m);
  ASSERT_GT(corrected.size(), 1000u);
  // Which version (0: none yet, k: versions[k-1]) explains each corrected transform, to 1e-9 m.
  int in_use = 0, matched = 0, uncorrected = 0;
  for (const auto& [stamp, c] : corrected) {
    const auto r = raw.find(stamp);
    if (r == raw.end()) continue;  // its raw message not received (queue)
    auto explains = [&](int k) {
      emtc::Posed expected = r->second;
      if (k > 0) {
        const emtc::Calibrationd& cal = versions[std::size_t(k - 1)];
        const double to_cal = 1.0 / emtc::metresPer(cal.lengthUnit());
        emtc::Posed m_cal = r->second;
        m_cal.orientation.normalize();
        m_cal.position *= to_cal;
        expected = cal.correct(m_cal, emtc::OutOfVolume::Clamp).pose;
        expected.position /= to_cal;
      }
      return (expected.position - c.position).norm() <= 1e-9 && expected.orientation.angularDistance(c.orientation) <= 1e-9;
    };
    int k = in_use;
    while (k <= int(versions.size()) && !explains(k)) ++k;  // never back to an older one
    ASSERT_LE(k, int(versions.size())) << "a corrected transform at stamp " << stamp << " is no calibration's correction (torn or stale)";
    in_use = k;
    ++matched;
    uncorrected += k == 0;
  }
  EXPECT_GT(matched, 1000);
  EXPECT_GT(uncorrected, 0);                     // it started without a calibration
  EXPECT_EQ(in_use, int(versions.size()));       // and ended with the last one written
}

// A standalone self_calibration_node, killed with SIGKILL and started again on the same table.
pid_t startNode(const std::string& name, const std::string& work, const std::string& extra = "") {
  const pid_t pid = ::fork();
  if (pid == 0) {
    const std::string cmd = std::string(EMTC_SELF_CALIBRATION_NODE_EXE) + " __name:=" + name + " _tracker_frame:=tracker _sensor_frame:=sensor_1" +
                            " _reference_frame:=optical _marker_frame:=marker_1 _table:=" + work + "/table.csv _calibration:=" + work +
                            "/calibration.yaml _length_unit:=ft _voxel:=0.5 _min_stations:=1000 " + extra + " > " + work + "/" + name + ".log 2>&1";
    ::execl("/bin/sh", "sh", "-c", ("exec " + cmd).c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  return pid;
}

TEST(SelfCalibrationRos, TheTableSurvivesKill9ByteForByteAndIsResumed) {
  std::string work;
  ASSERT_TRUE(ros::param::get("/test_work", work));
  work += "_kill";
  fs::create_directories(work);
  const std::string table = work + "/table.csv";
  // A table begun by hand with only a note: the node must still write its column header.
  std::ofstream(table) << "# rig 3, transmitter under the desk\n";
  // The simulator's reference latency as the offset: no 30 s of estimation at each start.
  const std::string offset = "_time_offset:=-0.02";
  pid_t pid = startNode("selfcal_kill", work, offset);
  for (int i = 0; i < 900 && rows(table) < 4; ++i) ros::WallDuration(0.1).sleep();
  ASSERT_GE(rows(table), 4u) << slurp(work + "/selfcal_kill.log");
  ::kill(pid, SIGKILL);
  ::waitpid(pid, nullptr, 0);
  const std::string before = slurp(table);
  const std::size_t n = rows(table);
  pid = startNode("selfcal_kill", work, offset);
  for (int i = 0; i < 900 && rows(table) < n + 3; ++i) ros::WallDuration(0.1).sleep();
  ::kill(pid, SIGINT);
  ::waitpid(pid, nullptr, 0);
  const std::string after = slurp(table);
  EXPECT_GE(rows(table), n + 3);
  ASSERT_GE(after.size(), before.size());
  EXPECT_EQ(after.substr(0, before.size()), before);  // nothing recorded was lost or rewritten
  EXPECT_NE(slurp(work + "/selfcal_kill.log").find("holds " + std::to_string(n) + " stations"), std::string::npos)
      << slurp(work + "/selfcal_kill.log");
  emtc::io::readCalibrationTable<double>(table, emtc::LengthUnit::Foot);  // every row parses
  EXPECT_EQ(after.rfind("# rig 3, transmitter under the desk\n", 0), 0u);  // the user's note kept, first
  const emtc::LiveTable live = emtc::io::readLiveTable(table, emtc::LengthUnit::Foot);
  EXPECT_TRUE(live.has_header && live.stamped);  // its rows under their columns, with t and kind
  EXPECT_EQ(live.stationRows(), rows(table));
}

TEST(SelfCalibrationRos, BadParametersAreRefusedNamingTheParameter) {
  std::string work;
  ASSERT_TRUE(ros::param::get("/test_work", work));
  work += "_bad";
  fs::create_directories(work);
  for (const auto& [extra, expected] : std::vector<std::pair<std::string, std::string>>{
           {"_model:=banana", "parameter '/selfcal_bad/model': unknown model 'banana'"},
           {"_voxel:=-1", "parameter '/selfcal_bad/voxel' must be greater than 0"},
           {"_length_unit:=furlong", "parameter '/selfcal_bad/length_unit': 'furlong'"},
           {"_refit_growth:=-0.5", "parameter '/selfcal_bad/refit_growth' must be 0..10"}}) {
    const pid_t pid = startNode("selfcal_bad", work, extra);
    int status = 0;
    ::waitpid(pid, &status, 0);
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 2) << extra;
    EXPECT_NE(slurp(work + "/selfcal_bad.log").find(expected), std::string::npos) << extra << ": " << slurp(work + "/selfcal_bad.log");
  }
}

}  // namespace

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_self_calibration_ros");
  ros::NodeHandle nh;
  return RUN_ALL_TESTS();
}
