// Pose streams from rosbags (emtc_pair --bag, emtc_simulate --bag): chains through /tf_static,
// refusals naming the bag and the frame, and the whole chain on a simulated recording. No roscore.
#include <gtest/gtest.h>
#include <rosbag/bag.h>
#include <sys/wait.h>
#include <tf2_msgs/TFMessage.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "emtc/io/table_csv.hpp"
#include "emtc/ros/bag_streams.h"
#include "emtc/ros/msg_conversions.h"

namespace fs = std::filesystem;

namespace {

struct TempDir {
  fs::path path = fs::temp_directory_path() / ("emtc_bag_test_" + std::to_string(::getpid()));
  TempDir() { fs::create_directories(path); }
  ~TempDir() { fs::remove_all(path); }
};

struct ToolRun {
  int code;
  std::string out, err;
};

ToolRun run(const std::string& cmd, const fs::path& dir) {
  const std::string o = (dir / "stdout").string(), e = (dir / "stderr").string();
  const int rc = std::system((cmd + " > " + o + " 2> " + e).c_str());
  auto slurp = [](const std::string& p) {
    std::ifstream in(p);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  };
  return {WIFEXITED(rc) ? WEXITSTATUS(rc) : -1, slurp(o), slurp(e)};
}

emtc::Posed somePose(int k) {
  return emtc::Posed(Eigen::Quaterniond(Eigen::AngleAxisd(0.1 * k, Eigen::Vector3d(1, -2, 0.5).normalized())),
                     Eigen::Vector3d(0.1 * k, -0.05 * k, 0.3 + 0.01 * k));
}

TEST(BagStreams, AStreamIsComposedThroughStaticFramesAtTheStampsOfItsOwnTransforms) {
  TempDir dir;
  const std::string path = (dir.path / "chain.bag").string();
  const emtc::Posed mount(Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ())), Eigen::Vector3d(0.02, 0.0, -0.01));
  const ros::Time t0(1765800000, 500);
  {
    rosbag::Bag bag(path, rosbag::bagmode::Write);
    tf2_msgs::TFMessage st;
    st.transforms.push_back(emtc::transformToMsg(mount, "tracker", "mount", t0));
    bag.write("/tf_static", t0, st);
    for (int k = 0; k < 20; ++k) {
      const ros::Time t = t0 + ros::Duration(0.004 * k);
      tf2_msgs::TFMessage m;
      m.transforms.push_back(emtc::transformToMsg(somePose(k), "mount", "sensor", t));
      m.transforms.push_back(emtc::transformToMsg(somePose(k), "world", "other", t + ros::Duration(0.001)));
      bag.write("/tf", t, m);
    }
  }
  const auto streams = emtc::readBagStreams(path, {{"tracker", "sensor"}});
  ASSERT_EQ(streams.size(), 1u);
  const emtc::PoseStream& s = streams[0];
  ASSERT_EQ(s.samples.size(), 20u);
  for (int k = 0; k < 20; ++k) {
    const emtc::Posed expected = mount * somePose(k);
    EXPECT_NEAR(s.samples[k].t, (t0 + ros::Duration(0.004 * k)).toSec(), 1e-9);
    EXPECT_LE((s.samples[k].pose.position - expected.position).norm(), 1e-12) << k;
    EXPECT_LE(s.samples[k].pose.orientation.angularDistance(expected.orientation), 1e-9) << k;
  }
  // Refusals name the bag and the frame.
  try {
    emtc::readBagStreams(path, {{"tracker", "nope"}});
    FAIL() << "no error";
  } catch (const emtc::InputError& e) {
    EXPECT_NE(std::string(e.what()).find(path + ": frame 'nope' is not in /tf"), std::string::npos) << e.what();
  }
  try {
    emtc::readBagStreams(path, {{"sensor", "mount"}});  // mount only ever static
    FAIL() << "no error";
  } catch (const emtc::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("'mount' is never the child of a transform on /tf"), std::string::npos) << e.what();
  }
  try {
    emtc::readBagStreams(path, {{"tracker", "other"}});  // not connected
    FAIL() << "no error";
  } catch (const emtc::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("no transform from 'tracker' to 'other'"), std::string::npos) << e.what();
  }
  const std::string not_a_bag = (dir.path / "table.bag").string();
  std::ofstream(not_a_bag) << "t,x,y,z\n";
  EXPECT_THROW(emtc::readBagStreams(not_a_bag, {{"tracker", "sensor"}}), emtc::InputError);
}

TEST(BagStreams, SimulatedBagPairsWithTheClockOffsetWithin1msAndABadFrameWritesNothing) {
  TempDir dir;
  const std::string d = dir.path.string();
  ToolRun sim = run(std::string(EMTC_SIMULATE_EXE) + " cave --reference optical --places 30 --bag -o " + d, dir.path);
  ASSERT_EQ(sim.code, 0) << sim.err;
  ASSERT_TRUE(fs::exists(dir.path / "cave_reference.bag"));
  const std::string pair = std::string(EMTC_PAIR_EXE) + " --bag " + d + "/cave_reference.bag --tracker-frame tracker --sensor-frame sensor_1" +
                           " --reference-frame optical --length-unit ft --json -o " + d + "/table.csv";
  ToolRun ok = run(pair + " --marker-frame marker_1", dir.path);
  ASSERT_EQ(ok.code, 0) << ok.err;
  const auto at = ok.out.find("\"time_offset_s\": ");
  ASSERT_NE(at, std::string::npos) << ok.out;
  const double offset = std::strtod(ok.out.c_str() + at + 17, nullptr);
  EXPECT_NEAR(offset, -0.035, 0.001);  // the simulator's latency of the optical driver
  const emtc::CalibrationTabled table = emtc::io::readCalibrationTable<double>(d + "/table.csv", emtc::LengthUnit::Foot);
  EXPECT_GE(table.size(), 20u);
  EXPECT_EQ(table.orientation, emtc::OrientationColumns::Quaternion);

  ToolRun bad = run(pair + " --marker-frame nope -o " + d + "/bad.csv", dir.path);
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("frame 'nope' is not in /tf or /tf_static"), std::string::npos) << bad.err;
  EXPECT_FALSE(fs::exists(dir.path / "bad.csv"));
}

}  // namespace
