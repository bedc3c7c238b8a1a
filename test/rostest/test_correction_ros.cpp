// rostest: the correction node against a real roscore, real tf2 broadcasters and listeners.
#include <gtest/gtest.h>
#include <unistd.h>
#include <ros/ros.h>
#include <geometry_msgs/PoseStamped.h>
#include <diagnostic_msgs/DiagnosticArray.h>
#include <geometry_msgs/PoseWithCovarianceStamped.h>
#include <rosgraph_msgs/Clock.h>
#include <std_srvs/Trigger.h>
#include <tf2_msgs/TFMessage.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/static_transform_broadcaster.h>
#include <tf2_ros/transform_listener.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>

#include "emtc/calibration/compile.hpp"
#include "emtc/io/calibration_yaml.hpp"
#include "emtc/ros/msg_conversions.h"
#include "emtc/ros/tf_correction_node.h"

namespace {

// The reload test's node reads its calibration from here, so the test can break it without
// touching the package's file (one per process: the rostests may run side by side).
const std::string kCalibrationPath = "/tmp/emtc_rostest_calibration_" + std::to_string(::getpid()) + ".yaml";
const std::string kBadPath = "/tmp/emtc_rostest_bad_" + std::to_string(::getpid()) + ".yaml";

std::string bundledCalibration() {
  std::string path;
  ros::param::get("/test_calibration", path);
  return path;
}

geometry_msgs::TransformStamped transform(const std::string& parent, const std::string& child, const ros::Time& stamp,
                                          const Eigen::Vector3d& p, const Eigen::Quaterniond& q) {
  return emtc::transformToMsg(emtc::Posed(q, p), parent, child, stamp);
}

// Polls `done` (under `m`) every 10 ms for up to 5 s.
template <typename Done>
bool waitUntil(std::mutex& m, Done done) {
  for (int i = 0; i < 500; ++i) {
    {
      std::lock_guard<std::mutex> lock(m);
      if (done()) return true;
    }
    ros::WallDuration(0.01).sleep();
  }
  return false;
}

class CorrectionRos : public ::testing::Test {
 protected:
  void SetUp() override {
    raw_ = nh_.advertise<tf2_msgs::TFMessage>("tf_raw", 100);
    out_ = nh_.subscribe<tf2_msgs::TFMessage>("tf", 100, [this](const tf2_msgs::TFMessage::ConstPtr& m) {
      std::lock_guard<std::mutex> lock(mutex_);
      for (const auto& t : m->transforms) received_[t.child_frame_id].push_back(t);
    });
    // What the node corrects with: the file's model compiled when it is worth it (compile.hpp).
    calibration_ = emtc::forCorrection(emtc::io::readCalibration(bundledCalibration()), false);
    spinner_.start();
    // Wait for the node on both topics.
    for (int i = 0; i < 100 && (raw_.getNumSubscribers() == 0 || out_.getNumPublishers() == 0); ++i) ros::WallDuration(0.05).sleep();
    ASSERT_GT(raw_.getNumSubscribers(), 0u);
  }

  void publish(const std::vector<geometry_msgs::TransformStamped>& ts) {
    tf2_msgs::TFMessage m;
    m.transforms = ts;
    raw_.publish(m);
  }

  // Waits until `child` has arrived `count` times on tf.
  bool waitFor(const std::string& child, std::size_t count) {
    return waitUntil(mutex_, [&] { return received_[child].size() >= count; });
  }

  std::size_t count(const std::string& child) {
    std::lock_guard<std::mutex> lock(mutex_);
    return received_[child].size();
  }

  // What the library makes of a reading in metres (the calibration is in feet).
  emtc::Posed libraryCorrection(const emtc::Posed& measured_m) const {
    const double ft = emtc::metresPer(calibration_.lengthUnit());
    emtc::Posed in = measured_m;
    in.position /= ft;
    emtc::Posed out = calibration_.correct(in, emtc::OutOfVolume::Clamp).pose;
    out.position *= ft;
    return out;
  }

  ros::NodeHandle nh_;
  ros::AsyncSpinner spinner_{2};
  ros::Publisher raw_;
  ros::Subscriber out_;
  std::mutex mutex_;
  std::map<std::string, std::vector<geometry_msgs::TransformStamped>> received_;
  emtc::Calibrationd calibration_;
};

const Eigen::Vector3d kReading(0.3, 1.6, -0.4);  // metres, inside the CAVE calibration
const Eigen::Quaterniond kRotation(Eigen::AngleAxisd(0.4, Eigen::Vector3d(0.2, 1, 0.1).normalized()));

TEST_F(CorrectionRos, CorrectedTfEqualsTheLibraryRenamesAndPassesOthers) {
  tf2_ros::Buffer buffer;
  tf2_ros::TransformListener listener(buffer);
  const ros::Time stamp = ros::Time::now();
  publish({transform("tracker", "sensor_1", stamp, kReading, kRotation),
           transform("tracker", "sensor_2", stamp, kReading + Eigen::Vector3d(0.1, 0, 0), kRotation),
           transform("odom", "base_link", stamp, {1, 2, 3}, Eigen::Quaterniond(0, 1, 0, 0))});
  std::string err;
  ASSERT_TRUE(buffer.canTransform("tracker", "sensor_1", stamp, ros::Duration(5.0), &err)) << err;
  ASSERT_TRUE(buffer.canTransform("tracker", "hand", stamp, ros::Duration(5.0), &err)) << err;
  ASSERT_TRUE(buffer.canTransform("odom", "base_link", stamp, ros::Duration(5.0), &err)) << err;

  const auto t1 = buffer.lookupTransform("tracker", "sensor_1", stamp);
  const emtc::Posed want = libraryCorrection(emtc::Posed(kRotation, kReading));
  EXPECT_NEAR(t1.transform.translation.x, want.position.x(), 1e-9);
  EXPECT_NEAR(t1.transform.translation.y, want.position.y(), 1e-9);
  EXPECT_NEAR(t1.transform.translation.z, want.position.z(), 1e-9);
  const Eigen::Quaterniond q(t1.transform.rotation.w, t1.transform.rotation.x, t1.transform.rotation.y, t1.transform.rotation.z);
  EXPECT_LT(q.angularDistance(want.orientation), 1e-9);
  EXPECT_GT((want.position - kReading).norm(), 1e-3);  // and it did correct something
  EXPECT_EQ(t1.header.stamp, stamp);                  // input stamp kept

  const auto hand = buffer.lookupTransform("tracker", "hand", stamp);
  EXPECT_NEAR(hand.transform.translation.x, libraryCorrection(emtc::Posed(kRotation, kReading + Eigen::Vector3d(0.1, 0, 0))).position.x(), 1e-9);
  EXPECT_FALSE(buffer._frameExists("sensor_2"));  // renamed, not republished under its raw name

  const auto other = buffer.lookupTransform("odom", "base_link", stamp);
  EXPECT_EQ(other.transform.translation.y, 2.0);  // passed through unchanged
  EXPECT_EQ(other.transform.rotation.x, 1.0);
}

TEST_F(CorrectionRos, NaNAndStaleStampsAreNeverPublished) {
  const ros::Time t0 = ros::Time::now();
  publish({transform("tracker", "sensor_1", t0, kReading, kRotation)});
  ASSERT_TRUE(waitFor("sensor_1", 1));
  const std::size_t before = count("sensor_1");
  // NaN position, non-unit quaternion, the same stamp again, an older stamp, a wrong parent.
  publish({transform("tracker", "sensor_1", t0 + ros::Duration(0.01), {std::nan(""), 0, 0}, kRotation)});
  publish({transform("tracker", "sensor_1", t0 + ros::Duration(0.02), kReading, Eigen::Quaterniond(0.5, 0, 0, 0))});
  publish({transform("tracker", "sensor_1", t0, kReading, kRotation)});
  publish({transform("tracker", "sensor_1", t0 - ros::Duration(0.5), kReading, kRotation)});  // within ~time_jump_back
  publish({transform("map", "sensor_1", t0 + ros::Duration(0.03), kReading, kRotation)});
  // A good one after them all arrives; none of the bad ones did.
  publish({transform("tracker", "sensor_1", t0 + ros::Duration(0.05), kReading, kRotation)});
  ASSERT_TRUE(waitFor("sensor_1", before + 1));
  ros::WallDuration(0.3).sleep();
  EXPECT_EQ(count("sensor_1"), before + 1);
  std::lock_guard<std::mutex> lock(mutex_);
  for (const auto& t : received_["sensor_1"]) {
    EXPECT_TRUE(std::isfinite(t.transform.translation.x));
  }
  EXPECT_EQ(received_["sensor_1"].back().header.stamp, t0 + ros::Duration(0.05));
}

TEST_F(CorrectionRos, TimeGoingBackAndAFutureStampDoNotSilenceASensor) {
  // Issue 13: one stamp an hour ahead used to silence the sensor for an hour, and stamps 60 s
  // back (a looping bag) dropped everything for 60 s.
  const ros::Time t0 = ros::Time::now();
  publish({transform("tracker", "sensor_1", t0, kReading, kRotation)});
  ASSERT_TRUE(waitFor("sensor_1", 1));
  std::size_t n = count("sensor_1");
  publish({transform("tracker", "sensor_1", t0 + ros::Duration(3600), kReading, kRotation)});  // ahead of the clock: dropped
  for (int i = 1; i <= 5; ++i) publish({transform("tracker", "sensor_1", t0 + ros::Duration(0.01 * i), kReading, kRotation)});
  ASSERT_TRUE(waitFor("sensor_1", n + 5));
  ros::WallDuration(0.2).sleep();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    EXPECT_EQ(received_["sensor_1"].size(), n + 5);  // the five real ones, not the future one
    EXPECT_EQ(received_["sensor_1"].back().header.stamp, t0 + ros::Duration(0.05));
  }
  // 60 s back, as `rosbag play --loop` starts over: published at once, and onwards from there.
  n = count("sensor_1");
  for (int i = 0; i < 3; ++i) publish({transform("tracker", "sensor_1", t0 - ros::Duration(60 - 0.01 * i), kReading, kRotation)});
  ASSERT_TRUE(waitFor("sensor_1", n + 3));
  std::lock_guard<std::mutex> lock(mutex_);
  EXPECT_EQ(received_["sensor_1"].back().header.stamp, t0 - ros::Duration(60 - 0.02));
}

TEST_F(CorrectionRos, DiagnosticsWarnWhenASensorArrivesButNothingIsPublished) {
  std::mutex m;
  std::vector<diagnostic_msgs::DiagnosticStatus> statuses;
  ros::Subscriber diag = nh_.subscribe<diagnostic_msgs::DiagnosticArray>("/diagnostics", 10, [&](const diagnostic_msgs::DiagnosticArray::ConstPtr& a) {
    std::lock_guard<std::mutex> lock(m);
    for (const auto& s : a->status) {
      if (s.name.find("tf correction") != std::string::npos && s.hardware_id == "emtc:tracker") statuses.push_back(s);
    }
  });
  const ros::Time t0 = ros::Time::now();
  publish({transform("tracker", "sensor_1", t0, kReading, kRotation)});
  ASSERT_TRUE(waitFor("sensor_1", 1));
  // For 5 s only repeats of that stamp: received, none published (the updater reports every
  // 1-2 s; a window holding the good one above is OK).
  const std::size_t n = count("sensor_1");
  for (int i = 0; i < 250; ++i) {
    publish({transform("tracker", "sensor_1", t0, kReading, kRotation)});
    ros::WallDuration(0.02).sleep();
  }
  EXPECT_EQ(count("sensor_1"), n);
  std::lock_guard<std::mutex> lock(m);
  bool warned = false;
  long stale = 0;
  for (const auto& s : statuses) {
    if (s.level == diagnostic_msgs::DiagnosticStatus::WARN && s.message.find("publishing nothing for: sensor_1") != std::string::npos) warned = true;
    for (const auto& kv : s.values) {
      if (kv.key == "sensor_1 dropped (stale stamp)") stale = std::max(stale, std::stol(kv.value));
    }
  }
  EXPECT_TRUE(warned) << statuses.size() << " statuses seen";
  EXPECT_GE(stale, 50);  // the drops are counted where a user looks
}

TEST_F(CorrectionRos, PoseStampedTopicsAreCorrectedLikeTf) {
  // vrpn_client_ros style: geometry_msgs/PoseStamped in, corrected PoseStamped out.
  ros::Publisher in = nh_.advertise<geometry_msgs::PoseStamped>("/vrpn/tracker/pose", 10);
  std::vector<geometry_msgs::PoseStamped> got;
  std::vector<geometry_msgs::PoseWithCovarianceStamped> got_cov;
  std::mutex m;
  ros::Subscriber out = nh_.subscribe<geometry_msgs::PoseStamped>("/vrpn/tracker/pose_corrected", 10,
                                                                  [&](const geometry_msgs::PoseStamped::ConstPtr& p) {
                                                                    std::lock_guard<std::mutex> lock(m);
                                                                    got.push_back(*p);
                                                                  });
  ros::Subscriber out_cov = nh_.subscribe<geometry_msgs::PoseWithCovarianceStamped>(
      "/vrpn/tracker/pose_with_covariance", 10, [&](const geometry_msgs::PoseWithCovarianceStamped::ConstPtr& p) {
        std::lock_guard<std::mutex> lock(m);
        got_cov.push_back(*p);
      });
  for (int i = 0; i < 100 && (in.getNumSubscribers() == 0 || out.getNumPublishers() == 0 || out_cov.getNumPublishers() == 0); ++i) {
    ros::WallDuration(0.05).sleep();
  }
  geometry_msgs::PoseStamped p;
  p.header.stamp = ros::Time::now();
  p.header.frame_id = "tracker";
  emtc::poseToMsg(emtc::Posed(kRotation, kReading), &p.pose.position, &p.pose.orientation);
  in.publish(p);
  geometry_msgs::PoseStamped nan = p;
  nan.header.stamp += ros::Duration(0.01);
  nan.pose.position.y = std::nan("");
  in.publish(nan);
  ASSERT_TRUE(waitUntil(m, [&] { return !got.empty(); }));
  ros::WallDuration(0.2).sleep();
  std::lock_guard<std::mutex> lock(m);
  ASSERT_EQ(got.size(), 1u);  // the NaN pose was dropped
  const emtc::Posed want = libraryCorrection(emtc::Posed(kRotation, kReading));
  EXPECT_NEAR(got[0].pose.position.x, want.position.x(), 1e-9);
  EXPECT_NEAR(got[0].pose.position.y, want.position.y(), 1e-9);
  EXPECT_NEAR(got[0].pose.position.z, want.position.z(), 1e-9);
  const Eigen::Quaterniond q(got[0].pose.orientation.w, got[0].pose.orientation.x, got[0].pose.orientation.y, got[0].pose.orientation.z);
  EXPECT_LT(q.angularDistance(want.orientation), 1e-9);
  EXPECT_EQ(got[0].header.stamp, p.header.stamp);
  EXPECT_EQ(got[0].header.frame_id, "tracker");
  // The same pose with the covariance of the calibration's error model at the reading (feet to
  // metres), as the library computes it; a calibration without one (an older file) gives none.
  bool expect_error_model = false;
  ros::param::get("/expect_error_model", expect_error_model);
  EXPECT_EQ(bool(calibration_.errorModel()), expect_error_model);
  if (!calibration_.errorModel()) {
    EXPECT_TRUE(got_cov.empty());
    return;
  }
  ASSERT_EQ(got_cov.size(), 1u);
  EXPECT_EQ(got_cov[0].header.stamp, p.header.stamp);
  EXPECT_EQ(got_cov[0].pose.pose.position.x, got[0].pose.position.x);
  const double ft = emtc::metresPer(calibration_.lengthUnit());
  const Eigen::Matrix<double, 6, 6> want_cov = calibration_.errorModel()->covarianceAt(kReading / ft, calibration_.volume(), ft);
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 6; ++j) EXPECT_NEAR(got_cov[0].pose.covariance[std::size_t(6 * i + j)], want_cov(i, j), 1e-15) << i << "," << j;
  EXPECT_GT(got_cov[0].pose.covariance[0], 0);
}

// Runs a node of the class in `ns` with calibration_frame set, feeds one reading, returns the output.
geometry_msgs::TransformStamped throughCalibrationFrame(ros::NodeHandle& nh, const std::string& ns, const std::string& tracker,
                                                        const std::string& calibration_frame, const Eigen::Vector3d& p,
                                                        const Eigen::Quaterniond& q) {
  nh.setParam(ns + "/private/tracker_frame", tracker);
  nh.setParam(ns + "/private/calibration_frame", calibration_frame);
  nh.setParam(ns + "/private/calibration_frame_timeout", 1.0);
  nh.setParam(ns + "/private/calibration", bundledCalibration());
  XmlRpc::XmlRpcValue sensors;
  sensors[0] = "sensor_1";
  nh.setParam(ns + "/private/sensors", sensors);
  emtc::TfCorrectionNode node(ros::NodeHandle(ns), ros::NodeHandle(ns + "/private"));
  ros::Publisher raw = nh.advertise<tf2_msgs::TFMessage>(ns + "/tf_raw", 10);
  std::vector<geometry_msgs::TransformStamped> got;
  std::mutex m;
  ros::Subscriber sub = nh.subscribe<tf2_msgs::TFMessage>(ns + "/tf", 10, [&](const tf2_msgs::TFMessage::ConstPtr& msg) {
    std::lock_guard<std::mutex> lock(m);
    got.insert(got.end(), msg->transforms.begin(), msg->transforms.end());
  });
  for (int i = 0; i < 100 && (raw.getNumSubscribers() == 0 || sub.getNumPublishers() == 0); ++i) ros::WallDuration(0.05).sleep();
  tf2_msgs::TFMessage msg;
  msg.transforms.push_back(transform(tracker, "sensor_1", ros::Time::now(), p, q));
  raw.publish(msg);
  if (waitUntil(m, [&] { return !got.empty(); })) return got.back();
  ADD_FAILURE() << "no output in " << ns;
  return {};
}

TEST_F(CorrectionRos, CalibrationFrameFromTfAndFromTheUrdf) {
  // The table was recorded in a room frame; the tracker frame sits in it at x_room_tracker.
  emtc::Posed x;
  x.position = {0.1, 1.5, -0.2};
  x.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitY()));
  const Eigen::Vector3d p(0.2, 0.1, 0.3);
  // Expected: into the room, correct there (metres <-> feet), back into the tracker frame.
  const emtc::Posed in_room = x * emtc::Posed(kRotation, p);
  const emtc::Posed want = x.inverse() * libraryCorrection(in_room);
  auto check = [&](const geometry_msgs::TransformStamped& t) {
    EXPECT_NEAR(t.transform.translation.x, want.position.x(), 1e-9);
    EXPECT_NEAR(t.transform.translation.y, want.position.y(), 1e-9);
    EXPECT_NEAR(t.transform.translation.z, want.position.z(), 1e-9);
    const Eigen::Quaterniond q(t.transform.rotation.w, t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z);
    EXPECT_LT(q.angularDistance(want.orientation), 1e-9);
    EXPECT_EQ(t.header.frame_id.empty(), false);
  };
  EXPECT_GT((want.position - libraryCorrection(emtc::Posed(kRotation, p)).position).norm(), 1e-4);  // the frame matters

  // From tf: a real static broadcaster publishes room -> tracker.
  tf2_ros::StaticTransformBroadcaster broadcaster;
  broadcaster.sendTransform(transform("room", "tracker_in_room", ros::Time::now(), x.position, x.orientation));
  check(throughCalibrationFrame(nh_, "/calframe_tf", "tracker_in_room", "room", p, kRotation));

  // From the URDF's fixed joints (no tf for these frames): room2 -> mount -> tracker2.
  const Eigen::Vector3d rpy = x.orientation.toRotationMatrix().eulerAngles(2, 1, 0);  // yaw, pitch, roll
  std::ostringstream urdf;
  urdf.precision(17);
  urdf << "<robot name='cave'><link name='room2'/><link name='mount'/><link name='tracker2'/>"
       << "<joint name='a' type='fixed'><parent link='room2'/><child link='mount'/><origin xyz='" << x.position.x() << " "
       << x.position.y() << " " << x.position.z() << "' rpy='0 0 0'/></joint>"
       << "<joint name='b' type='fixed'><parent link='mount'/><child link='tracker2'/><origin xyz='0 0 0' rpy='" << rpy[2] << " "
       << rpy[1] << " " << rpy[0] << "'/></joint></robot>";
  nh_.setParam("/calframe_urdf/robot_description", urdf.str());
  check(throughCalibrationFrame(nh_, "/calframe_urdf", "tracker2", "room2", p, kRotation));

  // Neither: refused, naming the parameter.
  const std::string err = [&] {
    try {
      nh_.setParam("/calframe_none/private/tracker_frame", "tracker3");
      nh_.setParam("/calframe_none/private/calibration_frame", "nowhere");
      nh_.setParam("/calframe_none/private/calibration_frame_timeout", 0.2);
      nh_.setParam("/calframe_none/private/calibration", bundledCalibration());
      XmlRpc::XmlRpcValue sensors;
      sensors[0] = "sensor_1";
      nh_.setParam("/calframe_none/private/sensors", sensors);
      emtc::TfCorrectionNode node(ros::NodeHandle("/calframe_none"), ros::NodeHandle("/calframe_none/private"));
    } catch (const emtc::InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  }();
  EXPECT_NE(err.find("'/calframe_none/private/calibration_frame': no fixed transform from 'tracker3' to 'nowhere'"), std::string::npos) << err;
}

TEST_F(CorrectionRos, ReloadWithABadFileKeepsTheOldCalibration) {
  // A second node of the same class in namespace /reload, reading a copy of the calibration.
  std::filesystem::copy_file(bundledCalibration(), kCalibrationPath, std::filesystem::copy_options::overwrite_existing);
  nh_.setParam("/reload/private/tracker_frame", "tracker");
  nh_.setParam("/reload/private/calibration", kCalibrationPath);
  XmlRpc::XmlRpcValue sensors;
  sensors[0] = "sensor_1";
  nh_.setParam("/reload/private/sensors", sensors);
  emtc::TfCorrectionNode node(ros::NodeHandle("/reload"), ros::NodeHandle("/reload/private"));
  ros::Publisher raw = nh_.advertise<tf2_msgs::TFMessage>("/reload/tf_raw", 10);
  std::vector<geometry_msgs::TransformStamped> got;
  std::mutex m;
  ros::Subscriber sub = nh_.subscribe<tf2_msgs::TFMessage>("/reload/tf", 10, [&](const tf2_msgs::TFMessage::ConstPtr& msg) {
    std::lock_guard<std::mutex> lock(m);
    got.insert(got.end(), msg->transforms.begin(), msg->transforms.end());
  });
  ros::ServiceClient reload = nh_.serviceClient<std_srvs::Trigger>("/reload/private/reload");
  ASSERT_TRUE(reload.waitForExistence(ros::Duration(5.0)));
  { std::ofstream(kCalibrationPath) << "format_version: 1\nmodel: polynomial\n"; }
  std_srvs::Trigger call;
  ASSERT_TRUE(reload.call(call));
  EXPECT_FALSE(call.response.success);
  EXPECT_NE(call.response.message.find("kept the previous calibration"), std::string::npos) << call.response.message;
  EXPECT_NE(call.response.message.find("key 'length_unit': missing"), std::string::npos) << call.response.message;
  // Still corrects, with the old calibration.
  for (int i = 0; i < 100 && (raw.getNumSubscribers() == 0 || sub.getNumPublishers() == 0); ++i) ros::WallDuration(0.05).sleep();
  tf2_msgs::TFMessage msg;
  msg.transforms.push_back(transform("tracker", "sensor_1", ros::Time::now(), kReading, kRotation));
  raw.publish(msg);
  ASSERT_TRUE(waitUntil(m, [&] { return !got.empty(); }));
  EXPECT_NEAR(got.back().transform.translation.x, libraryCorrection(emtc::Posed(kRotation, kReading)).position.x(), 1e-9);
  // A good file again: reload succeeds.
  std::filesystem::copy_file(bundledCalibration(), kCalibrationPath, std::filesystem::copy_options::overwrite_existing);
  ASSERT_TRUE(reload.call(call));
  EXPECT_TRUE(call.response.success) << call.response.message;
}

TEST_F(CorrectionRos, RegistrationIsPublishedAsAStaticTransform) {
  // The bundled calibration with a registration (as emtc_fit --register rigid stores it, feet).
  emtc::Registrationd reg;
  reg.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()));
  reg.translation = {3.0, -1.0, 2.0};  // ft
  const emtc::Calibrationd cal = emtc::forCorrection(emtc::io::readCalibration(bundledCalibration()), false).withRegistration(reg);
  const std::string path = "/tmp/emtc_rostest_registered_" + std::to_string(::getpid()) + ".yaml";
  emtc::io::writeCalibration(path, cal);
  nh_.setParam("/registered/private/tracker_frame", "tracker_r");
  nh_.setParam("/registered/private/calibration", path);
  nh_.setParam("/registered/private/registration_frame", "robot_base");
  XmlRpc::XmlRpcValue one;
  one[0] = "sensor_r";
  nh_.setParam("/registered/private/sensors", one);
  emtc::TfCorrectionNode node(ros::NodeHandle("/registered"), ros::NodeHandle("/registered/private"));
  // Looked up through a real tf2 listener on /tf_static: robot_base -> tracker_r is the inverse
  // of the registration (tracker_from_reference), in metres.
  tf2_ros::Buffer buffer;
  tf2_ros::TransformListener listener(buffer);
  std::string err;
  ASSERT_TRUE(buffer.canTransform("robot_base", "tracker_r", ros::Time(0), ros::Duration(5.0), &err)) << err;
  const auto t = buffer.lookupTransform("robot_base", "tracker_r", ros::Time(0));
  const Eigen::Quaterniond want_q = reg.rotation.conjugate();
  const Eigen::Vector3d want_t = -(want_q * reg.translation) * emtc::metresPer(emtc::LengthUnit::Foot);
  EXPECT_NEAR(t.transform.translation.x, want_t.x(), 1e-9);
  EXPECT_NEAR(t.transform.translation.y, want_t.y(), 1e-9);
  EXPECT_NEAR(t.transform.translation.z, want_t.z(), 1e-9);
  const Eigen::Quaterniond q(t.transform.rotation.w, t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z);
  EXPECT_LT(q.angularDistance(want_q), 1e-9);
}

TEST_F(CorrectionRos, MappingsRenameAndDeleteOtherFramesAndStaticTfIsRepublishedMapped) {
  // tf_remapper_cpp's mappings on the frames not corrected (parents and children), and
  // tf_static_raw republished latched on tf_static with every static transform seen, mapped.
  nh_.setParam("/mapped/private/tracker_frame", "tracker");
  nh_.setParam("/mapped/private/calibration", bundledCalibration());
  XmlRpc::XmlRpcValue sensors, mappings;
  sensors[0] = "sensor_1";
  const char* pairs[][2] = {{"cam_raw", "camera"}, {"old_base", "base"}, {"junk", ""}};
  for (int i = 0; i < 3; ++i) {
    mappings[i]["old"] = pairs[i][0];
    mappings[i]["new"] = pairs[i][1];
  }
  nh_.setParam("/mapped/private/sensors", sensors);
  nh_.setParam("/mapped/private/mappings", mappings);
  emtc::TfCorrectionNode node(ros::NodeHandle("/mapped"), ros::NodeHandle("/mapped/private"));
  ros::Publisher raw = nh_.advertise<tf2_msgs::TFMessage>("/mapped/tf_raw", 10);
  ros::Publisher static_raw = nh_.advertise<tf2_msgs::TFMessage>("/mapped/tf_static_raw", 10, true);
  std::vector<geometry_msgs::TransformStamped> got, got_static;
  std::mutex m;
  ros::Subscriber sub = nh_.subscribe<tf2_msgs::TFMessage>("/mapped/tf", 10, [&](const tf2_msgs::TFMessage::ConstPtr& msg) {
    std::lock_guard<std::mutex> lock(m);
    got.insert(got.end(), msg->transforms.begin(), msg->transforms.end());
  });
  for (int i = 0; i < 100 && (raw.getNumSubscribers() == 0 || sub.getNumPublishers() == 0); ++i) ros::WallDuration(0.05).sleep();
  const ros::Time now = ros::Time::now();
  tf2_msgs::TFMessage msg;
  msg.transforms = {transform("world", "cam_raw", now, {1, 2, 3}, kRotation), transform("old_base", "tool", now, {0, 0, 1}, kRotation),
                    transform("world", "junk", now, {0, 0, 0}, kRotation), transform("junk", "child_of_junk", now, {0, 0, 0}, kRotation),
                    transform("world", "other", now, {4, 5, 6}, kRotation), transform("tracker", "sensor_1", now, kReading, kRotation)};
  raw.publish(msg);
  ASSERT_TRUE(waitUntil(m, [&] { return got.size() >= 4; }));
  ros::WallDuration(0.2).sleep();
  {
    std::lock_guard<std::mutex> lock(m);
    ASSERT_EQ(got.size(), 4u);  // junk and child_of_junk deleted
    EXPECT_EQ(got[0].header.frame_id, "world");
    EXPECT_EQ(got[0].child_frame_id, "camera");
    EXPECT_EQ(got[0].transform.translation.x, 1);
    EXPECT_EQ(got[1].header.frame_id, "base");  // a parent renamed
    EXPECT_EQ(got[1].child_frame_id, "tool");
    EXPECT_EQ(got[2].child_frame_id, "other");
    EXPECT_EQ(got[3].child_frame_id, "sensor_1");
    EXPECT_NEAR(got[3].transform.translation.x, libraryCorrection(emtc::Posed(kRotation, kReading)).position.x(), 1e-9);
  }
  // Static: two messages on tf_static_raw; a late subscriber to tf_static gets both, mapped.
  tf2_msgs::TFMessage s1, s2;
  s1.transforms = {transform("world", "cam_raw", now, {1, 0, 0}, kRotation), transform("world", "junk", now, {0, 0, 0}, kRotation)};
  s2.transforms = {transform("old_base", "mount", now, {0, 1, 0}, kRotation)};
  for (int i = 0; i < 100 && static_raw.getNumSubscribers() == 0; ++i) ros::WallDuration(0.05).sleep();
  static_raw.publish(s1);
  ros::WallDuration(0.3).sleep();
  static_raw.publish(s2);
  ros::WallDuration(0.5).sleep();
  ros::Subscriber late = nh_.subscribe<tf2_msgs::TFMessage>("/mapped/tf_static", 10, [&](const tf2_msgs::TFMessage::ConstPtr& msg) {
    std::lock_guard<std::mutex> lock(m);
    got_static = msg->transforms;
  });
  ASSERT_TRUE(waitUntil(m, [&] { return got_static.size() == 2; }));
  std::lock_guard<std::mutex> lock(m);
  EXPECT_EQ(got_static[0].child_frame_id, "camera");
  EXPECT_EQ(got_static[1].header.frame_id, "base");
  EXPECT_EQ(got_static[1].child_frame_id, "mount");
}

// Start-up refusals: the same class the node runs, constructed here against the real parameter server.
std::string startupError(const std::string& ns) {
  try {
    emtc::TfCorrectionNode node(ros::NodeHandle(ns), ros::NodeHandle(ns + "/private"));
  } catch (const emtc::InputError& e) {
    return e.what();
  }
  return "";
}

TEST(CorrectionStartup, RefusesBadParametersAndNamesThem) {
  ros::NodeHandle nh;
  const std::string bundled = bundledCalibration();
  // A bad calibration file.
  { std::ofstream(kBadPath) << "format_version: 1\n"; }
  nh.setParam("/bad_file/private/tracker_frame", "tracker");
  nh.setParam("/bad_file/private/calibration", kBadPath);
  XmlRpc::XmlRpcValue one;
  one[0] = "sensor_1";
  nh.setParam("/bad_file/private/sensors", one);
  const std::string bad_file = startupError("/bad_file");
  EXPECT_NE(bad_file.find("/bad_file/private/sensors[0]"), std::string::npos) << bad_file;
  EXPECT_NE(bad_file.find(kBadPath + ":1: key 'model': missing"), std::string::npos) << bad_file;
  // No tracker frame.
  nh.setParam("/no_frame/private/calibration", bundled);
  nh.setParam("/no_frame/private/sensors", one);
  EXPECT_NE(startupError("/no_frame").find("'/no_frame/private/tracker_frame' is not set"), std::string::npos);
  // An unknown out_of_volume policy.
  nh.setParam("/bad_policy/private/tracker_frame", "tracker");
  nh.setParam("/bad_policy/private/calibration", bundled);
  nh.setParam("/bad_policy/private/sensors", one);
  nh.setParam("/bad_policy/private/out_of_volume", "wrap");
  EXPECT_NE(startupError("/bad_policy").find("'/bad_policy/private/out_of_volume': 'wrap'"), std::string::npos);
  // A registration frame for a calibration that has no registration.
  nh.setParam("/no_registration/private/tracker_frame", "tracker");
  nh.setParam("/no_registration/private/calibration", bundled);
  nh.setParam("/no_registration/private/sensors", one);
  nh.setParam("/no_registration/private/registration_frame", "robot_base");
  const std::string no_reg = startupError("/no_registration");
  EXPECT_NE(no_reg.find("parameter '/no_registration/private/registration_frame': the calibration"), std::string::npos) << no_reg;
  EXPECT_NE(no_reg.find("has no registration (fit it with emtc_fit --register rigid)"), std::string::npos) << no_reg;
}

TEST(CorrectionStartup, RobotModelConflictIsRefusedNamingBothFrames) {
  // A URDF where the sensor's output frame hangs off the robot by a fixed joint.
  const std::string urdf =
      "<robot name='rig'><link name='base_link'/><link name='hand'/><link name='tool'/>"
      "<joint name='hand_mount' type='fixed'><parent link='base_link'/><child link='hand'/></joint>"
      "<joint name='tool_joint' type='floating'><parent link='base_link'/><child link='tool'/></joint></robot>";
  ros::NodeHandle nh;
  const std::string bundled = bundledCalibration();
  nh.setParam("/urdf_conflict/robot_description", urdf);
  nh.setParam("/urdf_conflict/private/tracker_frame", "tracker");
  nh.setParam("/urdf_conflict/private/calibration", bundled);
  XmlRpc::XmlRpcValue sensors;
  sensors[0]["frame"] = "sensor_1";
  sensors[0]["output_frame"] = "hand";
  nh.setParam("/urdf_conflict/private/sensors", sensors);
  const std::string err = startupError("/urdf_conflict");
  EXPECT_NE(err.find("output frame 'hand' already has parent 'base_link' through the fixed joint 'hand_mount'"), std::string::npos) << err;
  EXPECT_NE(err.find("two parents"), std::string::npos) << err;
  // A floating joint is what a tracked link should have: accepted.
  sensors[0]["output_frame"] = "tool";
  nh.setParam("/urdf_conflict/private/sensors", sensors);
  EXPECT_EQ(startupError("/urdf_conflict"), "");
  // A model that does not parse is refused too.
  nh.setParam("/urdf_conflict/robot_description", "<robot name='broken'><link name='a'/>");
  EXPECT_NE(startupError("/urdf_conflict").find("not a valid URDF"), std::string::npos);
}

TEST(CorrectionStartup, LoopGuardRefusesReadingItsOwnOutput) {
  // tf_raw remapped onto tf (listening on its own output) with a corrected frame keeping its
  // input name would correct its own output forever: refused.
  ros::NodeHandle nh;
  const std::string bundled = bundledCalibration();
  nh.setParam("/loop/private/tracker_frame", "tracker");
  nh.setParam("/loop/private/calibration", bundled);
  XmlRpc::XmlRpcValue sensors;
  sensors[0]["frame"] = "sensor_1";
  sensors[0]["output_frame"] = "sensor_1";
  nh.setParam("/loop/private/sensors", sensors);
  ros::M_string remap{{"/loop/tf_raw", "/loop/tf"}};
  ros::NodeHandle loop_nh("/loop", remap);
  try {
    emtc::TfCorrectionNode node(loop_nh, ros::NodeHandle("/loop/private"));
    FAIL() << "expected the loop guard to refuse";
  } catch (const emtc::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("is also an input frame"), std::string::npos) << e.what();
  }
  // The same set-up with new names is accepted, and publishes only corrected frames.
  sensors[0]["output_frame"] = "sensor_1_corrected";
  nh.setParam("/loop/private/sensors", sensors);
  emtc::TfCorrectionNode ok(loop_nh, ros::NodeHandle("/loop/private"));
  ASSERT_NE(ok.corrector(), nullptr);
  EXPECT_FALSE(ok.corrector()->config().republish_others);
}

// Under /use_sim_time (correction_sim_time.test): a restarted /clock re-arms the node, as tf2's
// listener clears its buffer, even for a jump back smaller than ~time_jump_back; a stamp far
// ahead of the simulated clock is dropped.
TEST(CorrectionSimTime, ARestartedClockReArmsTheNode) {
  if (!ros::Time::isSimTime()) GTEST_SKIP() << "needs /use_sim_time (correction_sim_time.test)";
  ros::NodeHandle nh;
  ros::Publisher clock = nh.advertise<rosgraph_msgs::Clock>("/clock", 10);
  ros::Publisher raw = nh.advertise<tf2_msgs::TFMessage>("tf_raw", 100);
  std::mutex m;
  std::vector<geometry_msgs::TransformStamped> got;
  ros::Subscriber sub = nh.subscribe<tf2_msgs::TFMessage>("tf", 100, [&](const tf2_msgs::TFMessage::ConstPtr& msg) {
    std::lock_guard<std::mutex> lock(m);
    for (const auto& t : msg->transforms) {
      if (t.child_frame_id == "sensor_1") got.push_back(t);
    }
  });
  ros::AsyncSpinner spinner(2);
  spinner.start();
  for (int i = 0; i < 100 && (raw.getNumSubscribers() == 0 || clock.getNumSubscribers() < 2); ++i) ros::WallDuration(0.05).sleep();
  ASSERT_GT(raw.getNumSubscribers(), 0u);
  const auto setClock = [&](double s) {
    rosgraph_msgs::Clock c;
    c.clock = ros::Time(s);
    clock.publish(c);
    ros::WallDuration(0.2).sleep();  // the node has it before the next transform
  };
  const auto send = [&](double stamp) {
    tf2_msgs::TFMessage msg;
    msg.transforms.push_back(transform("tracker", "sensor_1", ros::Time(stamp), kReading, kRotation));
    raw.publish(msg);
  };
  const auto waitCount = [&](std::size_t k) { return waitUntil(m, [&] { return got.size() >= k; }); };
  setClock(1000.0);
  send(1000.0);
  ASSERT_TRUE(waitCount(1));
  setClock(1000.4);
  send(1000.4);
  ASSERT_TRUE(waitCount(2));
  setClock(1000.0);  // the simulation restarted: 0.4 s back, which the stamps alone would call out of order
  send(1000.0);
  ASSERT_TRUE(waitCount(3));
  send(4600.0);  // an hour ahead of the simulated clock: dropped
  send(1000.05);
  ASSERT_TRUE(waitCount(4));
  ros::WallDuration(0.2).sleep();
  std::lock_guard<std::mutex> lock(m);
  ASSERT_EQ(got.size(), 4u);
  EXPECT_EQ(got[2].header.stamp, ros::Time(1000.0));
  EXPECT_EQ(got[3].header.stamp, ros::Time(1000.05));
}

}  // namespace

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_correction_ros");
  ros::NodeHandle nh;  // keeps the node alive for the whole run
  return RUN_ALL_TESTS();
}
