// rostest: collect_node against a real roscore, driven through its ~capture service, killed with
// SIGKILL between stations and started again.
#include <gtest/gtest.h>
#include <ros/ros.h>
#include <signal.h>
#include <std_srvs/Trigger.h>
#include <sys/wait.h>
#include <tf2_msgs/TFMessage.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <thread>

#include "emtc/core/random.hpp"
#include "emtc/io/table_csv.hpp"

namespace {

const std::string kDir = "/tmp/emtc_collect_rostest";
const Eigen::Vector3d kOffset(0.01, -0.005, 0.002);  // what the "tracker" adds to every reading

std::string slurp(const std::string& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

pid_t startCollector(const std::string& dir = kDir, int samples = 20) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::execl(EMTC_COLLECT_NODE_EXE, EMTC_COLLECT_NODE_EXE, "__name:=collect", "_tracker_frame:=tracker",
            "_sensor_frame:=sensor_1", ("_table:=" + dir + "/table.csv").c_str(),
            ("_stations:=" + dir + "/stations.csv").c_str(), "_interactive:=false", ("_samples:=" + std::to_string(samples)).c_str(), nullptr);
    ::_exit(127);
  }
  return pid;
}

TEST(Collect, RecordsRefusesMovingAndResumesAfterAKill) {
  std::filesystem::remove_all(kDir);
  std::filesystem::create_directories(kDir);
  { std::ofstream(kDir + "/stations.csv") << "# three stations\ntrue_x,true_y,true_z\n0,0,0.5\n0.1,0,0.5\n0.2,0,0.5\n"; }
  ros::NodeHandle nh;
  ros::Publisher raw = nh.advertise<tf2_msgs::TFMessage>("tf_raw", 100);
  std::atomic<int> station{0};
  std::atomic<bool> moving{false}, stop{false};
  std::thread tracker([&] {
    std::mt19937 rng(1);
    std::normal_distribution<double> n(0, 1);
    const Eigen::Vector3d stations[] = {{0, 0, 0.5}, {0.1, 0, 0.5}, {0.2, 0, 0.5}};
    while (!stop) {
      tf2_msgs::TFMessage m;
      geometry_msgs::TransformStamped t;
      t.header.stamp = ros::Time::now();
      t.header.frame_id = "tracker";
      t.child_frame_id = "sensor_1";
      const double jitter = moving ? 0.02 : 1e-5;
      const Eigen::Vector3d p = stations[station] + kOffset + jitter * emtc::drawVector3(n, rng);
      t.transform.translation.x = p.x();
      t.transform.translation.y = p.y();
      t.transform.translation.z = p.z();
      t.transform.rotation.w = 1;
      m.transforms.push_back(t);
      raw.publish(m);
      ros::WallDuration(0.005).sleep();
    }
  });
  auto capture = [&](std_srvs::Trigger& call) {
    ros::ServiceClient c = nh.serviceClient<std_srvs::Trigger>("/collect/capture");
    EXPECT_TRUE(c.waitForExistence(ros::Duration(10.0)));
    return c.call(call);
  };
  const std::string table = kDir + "/table.csv";

  pid_t pid = startCollector();
  std_srvs::Trigger call;
  ASSERT_TRUE(capture(call));
  EXPECT_TRUE(call.response.success) << call.response.message;
  const std::string after_first = slurp(table);

  moving = true;
  ASSERT_TRUE(capture(call));
  EXPECT_FALSE(call.response.success);
  EXPECT_NE(call.response.message.find("is the sensor moving"), std::string::npos) << call.response.message;
  EXPECT_EQ(slurp(table), after_first);  // nothing written for a refused station
  moving = false;

  // Kill -9: nothing recorded may be lost; started again, it resumes at station 2.
  ::kill(pid, SIGKILL);
  ::waitpid(pid, nullptr, 0);
  EXPECT_EQ(slurp(table), after_first);
  station = 1;
  pid = startCollector();
  ros::WallDuration(1.0).sleep();  // let the old service registration go
  ASSERT_TRUE(capture(call));
  EXPECT_TRUE(call.response.success) << call.response.message;
  EXPECT_NE(call.response.message.find("station 2 of 3"), std::string::npos) << call.response.message;
  ::kill(pid, SIGINT);
  ::waitpid(pid, nullptr, 0);
  stop = true;
  tracker.join();

  const std::string all = slurp(table);
  EXPECT_EQ(all.substr(0, after_first.size()), after_first);  // the first row untouched
  const auto t = emtc::io::readCalibrationTable<double>(table);
  ASSERT_EQ(t.size(), 2u);
  EXPECT_LT((t.stations[0].true_pose.position - Eigen::Vector3d(0, 0, 0.5)).norm(), 1e-12);
  EXPECT_LT((t.stations[1].true_pose.position - Eigen::Vector3d(0.1, 0, 0.5)).norm(), 1e-12);
  EXPECT_LT((t.stations[1].measured.position - (Eigen::Vector3d(0.1, 0, 0.5) + kOffset)).norm(), 1e-4);
}

// Kill -9 at random times while stations are captured back to back: after every kill the table
// parses, ends with a whole row, keeps every byte it had, holds the stations in list order, and
// holds every station whose capture was answered (at most one more per kill: written, not yet
// answered). (A write() of one row to a regular file is not interrupted by a signal, and the
// node appends each row with one write and syncs it; this checks that nothing else can tear it.)
TEST(Collect, KillsAtRandomTimesWhileRecordingNeverTearOrLoseTheTable) {
  const std::string dir = kDir + "_random_kills";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const int kStations = 2000;
  {
    std::ofstream list(dir + "/stations.csv");
    list << "true_x,true_y,true_z\n";
    for (int i = 0; i < kStations; ++i) list << 0.001 * i << ",0,0.5\n";
  }
  ros::NodeHandle nh;
  ros::Publisher raw = nh.advertise<tf2_msgs::TFMessage>("tf_raw", 100);
  std::atomic<bool> stop_tracker{false};
  std::thread tracker([&] {
    while (!stop_tracker) {  // a still sensor: every capture is accepted
      tf2_msgs::TFMessage m;
      geometry_msgs::TransformStamped t;
      t.header.stamp = ros::Time::now();
      t.header.frame_id = "tracker";
      t.child_frame_id = "sensor_1";
      t.transform.translation.z = 0.5;
      t.transform.rotation.w = 1;
      m.transforms.push_back(t);
      raw.publish(m);
      ros::WallDuration(0.002).sleep();
    }
  });
  const std::string table = dir + "/table.csv";
  std::mt19937 rng(20261218);
  std::uniform_real_distribution<double> after(0.0, 0.25);
  std::string before;
  long answered = 0;
  const int kKills = 15;
  for (int life = 0; life < kKills; ++life) {
    const pid_t pid = startCollector(dir, 3);
    std::atomic<bool> stop{false};
    std::atomic<long> answered_here{0};
    std::thread capturer([&] {
      while (!stop) {
        std_srvs::Trigger call;
        if (ros::service::call("/collect/capture", call) && call.response.success) ++answered_here;
        else ros::WallDuration(0.01).sleep();  // not up yet, or the old registration of a killed one
      }
    });
    const ros::WallTime give_up = ros::WallTime::now() + ros::WallDuration(20.0);
    while (answered_here == 0 && ros::WallTime::now() < give_up) ros::WallDuration(0.005).sleep();
    ros::WallDuration(after(rng)).sleep();  // a random moment in the stream of captures
    ::kill(pid, SIGKILL);
    ::waitpid(pid, nullptr, 0);
    stop = true;
    capturer.join();
    ASSERT_GT(answered_here.load(), 0) << "life " << life << ": no capture answered in 20 s";
    answered += answered_here;
    const std::string now = slurp(table);
    ASSERT_FALSE(now.empty());
    EXPECT_EQ(now.back(), '\n') << "life " << life << ": a torn last row";
    EXPECT_EQ(now.substr(0, before.size()), before) << "life " << life << ": bytes recorded before were changed";
    const auto t = emtc::io::readCalibrationTable<double>(table);
    EXPECT_GE(long(t.size()), answered) << "life " << life << ": an answered station is not on disk";
    EXPECT_LE(long(t.size()), answered + life + 1) << "life " << life;
    for (std::size_t i = 0; i < t.size(); ++i) {
      ASSERT_LT((t.stations[i].true_pose.position - Eigen::Vector3d(0.001 * double(i), 0, 0.5)).norm(), 1e-12) << "row " << i + 1;
    }
    before = now;
  }
  stop_tracker = true;
  tracker.join();
  std::printf("collect_node: %d kills at random times, %ld captures answered, %zu rows on disk, none torn\n", kKills, answered,
              emtc::io::readCalibrationTable<double>(table).size());
}

}  // namespace

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_collect_ros");
  ros::NodeHandle nh;
  ros::AsyncSpinner spinner(1);
  spinner.start();
  return RUN_ALL_TESTS();
}
