// rostest: a bag corrected by emtc_correct_bag equals the correction node's live output for the
// same messages (tf with sensors, renamed and deleted frames, bad values, a stale stamp, a pose
// topic), transform for transform.
#include <gtest/gtest.h>
#include <unistd.h>
#include <geometry_msgs/PoseStamped.h>
#include <ros/ros.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <tf2_msgs/TFMessage.h>

#include <cstdlib>
#include <fstream>
#include <sys/wait.h>
#include <mutex>
#include <random>

#include "emtc/core/random.hpp"
#include "emtc/io/calibration_yaml.hpp"
#include "emtc/ros/msg_conversions.h"

namespace {

const std::string kIn = "/tmp/emtc_correct_bag_in_" + std::to_string(::getpid()) + ".bag";
const std::string kBadIn = "/tmp/emtc_correct_bag_bad_" + std::to_string(::getpid()) + ".bag";
const std::string kBadOut = "/tmp/emtc_correct_bag_bad_out_" + std::to_string(::getpid()) + ".bag";
const std::string kOut = "/tmp/emtc_correct_bag_out_" + std::to_string(::getpid()) + ".bag";

std::string bundledCalibration() {
  std::string path;
  ros::param::get("/test_calibration", path);
  return path;
}

// Transforms equal: names and stamps exactly, values to 1e-12 (both come from one TfCorrector).
void expectSame(const geometry_msgs::TransformStamped& a, const geometry_msgs::TransformStamped& b, const std::string& where) {
  EXPECT_EQ(a.header.frame_id, b.header.frame_id) << where;
  EXPECT_EQ(a.child_frame_id, b.child_frame_id) << where;
  EXPECT_EQ(a.header.stamp, b.header.stamp) << where;
  const emtc::Posed p = emtc::poseFromMsg(a.transform), q = emtc::poseFromMsg(b.transform);
  EXPECT_LE((p.position - q.position).norm(), 1e-12) << where;
  EXPECT_LE((p.orientation.coeffs() - q.orientation.coeffs()).norm(), 1e-12) << where;
}

TEST(CorrectBagRos, OutputBagEqualsWhatTheNodePublishesForTheSameMessages) {
  ros::NodeHandle nh;
  const emtc::Calibrationd cal = emtc::io::readCalibration(bundledCalibration());
  const double m = emtc::metresPer(cal.lengthUnit());
  // IN.bag: 80 tf messages of two sensors (in the volume's box, often outside its hull, so `drop`
  // matters), a frame renamed, one deleted, one untouched; NaN, a wrong parent, a stale stamp;
  // and a PoseStamped topic.
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-0.1, 1.1);
  const Eigen::AlignedBox3d box = cal.volume().box;
  auto somewhere = [&]() -> Eigen::Vector3d {  // a value, not an Eigen expression of a temporary
    const Eigen::Vector3d s = emtc::drawVector3(u, rng);
    return Eigen::Vector3d(box.min() + s.cwiseProduct(box.sizes())) * m;
  };
  auto pose = [&](int k) { return emtc::Posed(Eigen::Quaterniond(Eigen::AngleAxisd(0.02 * k, Eigen::Vector3d(1, 2, 3).normalized())), somewhere()); };
  const ros::Time t0(1765800000, 0);
  {
    rosbag::Bag bag(kIn, rosbag::bagmode::Write);
    for (int k = 0; k < 80; ++k) {
      const ros::Time t = t0 + ros::Duration(0.01 * k);
      tf2_msgs::TFMessage msg;
      emtc::Posed s1 = pose(k);
      if (k % 17 == 5) s1.position.x() = std::nan("");
      msg.transforms.push_back(emtc::transformToMsg(s1, k % 23 == 7 ? "world" : "tracker", "sensor_1", t));
      // sensor_2 goes back in time once (stale: dropped by both).
      msg.transforms.push_back(emtc::transformToMsg(pose(k), "tracker", "sensor_2", k == 40 ? t0 : t));
      msg.transforms.push_back(emtc::transformToMsg(pose(k), "camera", "marker", t));
      if (k % 2 == 0) msg.transforms.push_back(emtc::transformToMsg(pose(k), "world", "junk", t));
      msg.transforms.push_back(emtc::transformToMsg(pose(k), "world", "tracker", t));
      bag.write("/tf", t, msg);
      geometry_msgs::PoseStamped ps;
      ps.header.stamp = t;
      ps.header.frame_id = "tracker";
      emtc::poseToMsg(pose(k), &ps.pose.position, &ps.pose.orientation);
      bag.write("/vrpn/pose", t, ps);
    }
  }
  const std::string cmd = std::string(EMTC_CORRECT_BAG_EXE) + " " + bundledCalibration() + " " + kIn + " " + kOut +
                          " --tracker-frame tracker --sensor sensor_1 --sensor sensor_2:hand --out-of-volume drop --poses /vrpn/pose"
                          " --mapping camera:optical --mapping junk: > " + kOut + ".txt";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;

  // The same messages through the node, in order.
  std::mutex mutex;
  std::vector<tf2_msgs::TFMessage> node_tf;
  std::vector<geometry_msgs::PoseStamped> node_poses;
  ros::Subscriber tf_sub = nh.subscribe<tf2_msgs::TFMessage>("/tf", 1000, [&](const tf2_msgs::TFMessage::ConstPtr& msg) {
    std::lock_guard<std::mutex> lock(mutex);
    node_tf.push_back(*msg);
  });
  ros::Subscriber pose_sub = nh.subscribe<geometry_msgs::PoseStamped>("/vrpn/pose_corrected", 1000, [&](const geometry_msgs::PoseStamped::ConstPtr& msg) {
    std::lock_guard<std::mutex> lock(mutex);
    node_poses.push_back(*msg);
  });
  ros::Publisher tf_pub = nh.advertise<tf2_msgs::TFMessage>("/tf_raw", 1000);
  ros::Publisher pose_pub = nh.advertise<geometry_msgs::PoseStamped>("/vrpn/pose", 1000);
  ros::AsyncSpinner spinner(1);
  spinner.start();
  for (int i = 0; i < 200 && (tf_pub.getNumSubscribers() == 0 || pose_pub.getNumSubscribers() == 0 || tf_sub.getNumPublishers() == 0 ||
                              pose_sub.getNumPublishers() == 0); ++i)
    ros::WallDuration(0.05).sleep();
  ASSERT_GT(tf_pub.getNumSubscribers(), 0u);
  ASSERT_GT(pose_sub.getNumPublishers(), 0u);
  {
    rosbag::Bag bag(kIn, rosbag::bagmode::Read);
    for (const rosbag::MessageInstance& mi : rosbag::View(bag)) {
      if (mi.getTopic() == "/tf") tf_pub.publish(*mi.instantiate<tf2_msgs::TFMessage>());
      else pose_pub.publish(*mi.instantiate<geometry_msgs::PoseStamped>());
      ros::WallDuration(0.005).sleep();
    }
  }

  std::vector<tf2_msgs::TFMessage> bag_tf;
  std::vector<geometry_msgs::PoseStamped> bag_poses;
  long copied_inputs = 0;
  {
    rosbag::Bag bag(kOut, rosbag::bagmode::Read);
    for (const rosbag::MessageInstance& mi : rosbag::View(bag)) {
      if (mi.getTopic() == "/tf") bag_tf.push_back(*mi.instantiate<tf2_msgs::TFMessage>());
      else if (mi.getTopic() == "/vrpn/pose_corrected") bag_poses.push_back(*mi.instantiate<geometry_msgs::PoseStamped>());
      else if (mi.getTopic() == "/vrpn/pose") ++copied_inputs;
    }
  }
  EXPECT_EQ(copied_inputs, 80);  // the input topic kept
  for (int i = 0; i < 500; ++i) {
    {
      std::lock_guard<std::mutex> lock(mutex);
      if (node_tf.size() >= bag_tf.size() && node_poses.size() >= bag_poses.size()) break;
    }
    ros::WallDuration(0.01).sleep();
  }
  std::lock_guard<std::mutex> lock(mutex);
  ASSERT_EQ(node_tf.size(), bag_tf.size());
  ASSERT_EQ(node_poses.size(), bag_poses.size());
  long corrected = 0, renamed = 0;
  for (std::size_t i = 0; i < bag_tf.size(); ++i) {
    ASSERT_EQ(node_tf[i].transforms.size(), bag_tf[i].transforms.size()) << "message " << i;
    for (std::size_t j = 0; j < bag_tf[i].transforms.size(); ++j) {
      const auto& b = bag_tf[i].transforms[j];
      expectSame(node_tf[i].transforms[j], b, "message " + std::to_string(i) + " transform " + std::to_string(j));
      EXPECT_NE(b.child_frame_id, "junk");
      EXPECT_NE(b.child_frame_id, "sensor_2");
      corrected += b.child_frame_id == "sensor_1" || b.child_frame_id == "hand";
      renamed += b.header.frame_id == "optical";
    }
  }
  for (std::size_t i = 0; i < bag_poses.size(); ++i) {
    geometry_msgs::TransformStamped a, b;
    a.header = node_poses[i].header;
    b.header = bag_poses[i].header;
    a.transform.translation.x = node_poses[i].pose.position.x;
    b.transform.translation.x = bag_poses[i].pose.position.x;
    a.transform.rotation = node_poses[i].pose.orientation;
    b.transform.rotation = bag_poses[i].pose.orientation;
    expectSame(a, b, "pose " + std::to_string(i));
    EXPECT_EQ(node_poses[i].pose.position.y, bag_poses[i].pose.position.y);
    EXPECT_EQ(node_poses[i].pose.position.z, bag_poses[i].pose.position.z);
  }
  // The test means something: sensor transforms corrected and dropped (out of the hull), every
  // marker renamed, poses corrected and dropped.
  EXPECT_GT(corrected, 40);
  EXPECT_LT(corrected, 150);
  EXPECT_EQ(renamed, 80);
  EXPECT_GT(bag_poses.size(), 20u);
  EXPECT_LT(bag_poses.size(), 75u);
  if (!HasFailure()) {
    std::remove(kIn.c_str());
    std::remove(kOut.c_str());
    std::remove((kOut + ".txt").c_str());
  }
}

TEST(CorrectBagRos, ABagWithoutTheNamedFramesIsRefusedNamingTheFrameAndNothingIsWritten) {
  {
    rosbag::Bag bag(kBadIn, rosbag::bagmode::Write);
    tf2_msgs::TFMessage msg;
    msg.transforms.push_back(emtc::transformToMsg(emtc::Posed(), "tracker", "sensor_1", ros::Time(1765800000, 0)));
    bag.write("/tf", ros::Time(1765800000, 0), msg);
  }
  const std::string err = "/tmp/emtc_correct_bag_err_" + std::to_string(::getpid());
  const std::string cmd = std::string(EMTC_CORRECT_BAG_EXE) + " " + bundledCalibration() + " " + kBadIn + " " + kBadOut +
                          " --tracker-frame tracker --sensor sensor_9 > /dev/null 2> " + err;
  const int rc = std::system(cmd.c_str());
  ASSERT_TRUE(WIFEXITED(rc));
  EXPECT_EQ(WEXITSTATUS(rc), 2);
  std::ifstream in(err);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("'sensor_9' is not in /tf"), std::string::npos) << text;
  EXPECT_FALSE(std::ifstream(kBadOut).good());
  std::remove(kBadIn.c_str());
  std::remove(err.c_str());
}

}  // namespace

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_correct_bag_ros");
  ros::NodeHandle nh;
  return RUN_ALL_TESTS();
}
