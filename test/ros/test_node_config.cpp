// The correction node's parameters, read without a roscore: defaults, per-sensor calibrations,
// pose topics, and a refusal naming the parameter for every kind of bad value.
#include <gtest/gtest.h>

#include "emtc/core/error.hpp"
#include "emtc/ros/calibration_exchange.h"
#include "emtc/ros/node_config.h"
#include "emtc/ros/robot_model_check.h"

#include <atomic>
#include <cmath>
#include <chrono>
#include <thread>

using emtc::InputError;
using emtc::NodeConfig;
using emtc::readNodeConfig;

namespace {
XmlRpc::XmlRpcValue base() {
  XmlRpc::XmlRpcValue p;
  p["tracker_frame"] = std::string("polhemus_base");
  p["calibration"] = std::string("cave.yaml");
  XmlRpc::XmlRpcValue sensors;
  sensors[0] = std::string("station_1");
  sensors[1]["frame"] = std::string("station_2");
  sensors[1]["output_frame"] = std::string("hand");
  sensors[1]["calibration"] = std::string("hand.yaml");
  p["sensors"] = sensors;
  return p;
}
std::string error(const XmlRpc::XmlRpcValue& p) {
  try {
    readNodeConfig(p, "/correction");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(NodeConfig, ReadsSensorsWithTheirCalibrationsAndDefaults) {
  XmlRpc::XmlRpcValue p = base();
  p["calibration_frame_timeout"] = 2;  // an int is a number too
  XmlRpc::XmlRpcValue poses;
  poses[0]["input"] = std::string("/vrpn/rigid_body/pose");
  p["poses"] = poses;
  const NodeConfig c = readNodeConfig(p, "/correction");
  EXPECT_EQ(c.tracker_frame, "polhemus_base");
  EXPECT_EQ(c.out_of_volume, emtc::OutOfVolume::Clamp);
  ASSERT_EQ(c.sensors.size(), 2u);
  EXPECT_EQ(c.sensors[0].frame, "station_1");
  EXPECT_EQ(c.sensors[0].output_frame, "");  // the corrector names it
  EXPECT_EQ(c.sensors[0].calibration, "cave.yaml");
  EXPECT_EQ(c.sensors[1].output_frame, "hand");
  EXPECT_EQ(c.sensors[1].calibration, "hand.yaml");
  ASSERT_EQ(c.poses.size(), 1u);
  EXPECT_EQ(c.poses[0].output, "/vrpn/rigid_body/pose_corrected");
  EXPECT_EQ(c.poses[0].calibration, "cave.yaml");
  EXPECT_EQ(c.calibration_frame_timeout, 2.0);
  EXPECT_EQ(c.calibration_frame, "");
  EXPECT_EQ(c.max_future_stamp, 1.0);
  EXPECT_EQ(c.time_jump_back, 1.0);
  EXPECT_FALSE(c.exact);  // a compiled form is used by default
  p["exact"] = true;
  EXPECT_TRUE(readNodeConfig(p, "/correction").exact);
}

TEST(NodeConfig, EveryBadValueIsRefusedNamingTheParameter) {
  XmlRpc::XmlRpcValue p = base();
  p["out_of_volume"] = std::string("wrap");
  EXPECT_EQ(error(p), "parameter '/correction/out_of_volume': 'wrap' is not one of clamp, extrapolate, passthrough, drop");
  p = base();
  p["tracker_frame"] = 3;
  EXPECT_EQ(error(p), "parameter '/correction/tracker_frame' must be a string");
  XmlRpc::XmlRpcValue none;
  EXPECT_EQ(error(none), "parameter '/correction/tracker_frame' is not set (the parent frame of the tracker's sensor transforms)");
  p = base();
  p["sensors"] = std::string("station_1");
  EXPECT_EQ(error(p), "parameter '/correction/sensors' must be a list of {frame, output_frame, calibration}");
  p = base();
  p["sensors"][0] = 7;
  EXPECT_EQ(error(p), "parameter '/correction/sensors[0]': expected {frame, output_frame, calibration} or a frame name");
  p = base();
  p["calibration"] = std::string("");
  EXPECT_EQ(error(p), "parameter '/correction/sensors[0]': no calibration (set '/correction/calibration' or the entry's 'calibration')");
  p = base();
  p["calibration_frame_timeout"] = std::string("soon");
  EXPECT_EQ(error(p), "parameter '/correction/calibration_frame_timeout' must be a number");
  p = base();
  p["max_future_stamp"] = -1.0;
  EXPECT_EQ(error(p), "parameter '/correction/max_future_stamp': must be seconds >= 0 (0: no check)");
  p = base();
  p["time_jump_back"] = 0;
  EXPECT_EQ(error(p), "parameter '/correction/time_jump_back': must be seconds > 0");
  p = base();
  p["exact"] = std::string("yes");
  EXPECT_EQ(error(p), "parameter '/correction/exact' must be true or false");
  p = base();
  XmlRpc::XmlRpcValue poses;
  poses[0]["output"] = std::string("/x");
  p["poses"] = poses;
  EXPECT_EQ(error(p), "parameter '/correction/poses[0]': 'input' (a geometry_msgs/PoseStamped topic) is not set");
}

TEST(NodeConfig, ReadsTfRemapperStyleMappingsAndRefusesBadOnes) {
  XmlRpc::XmlRpcValue p = base();
  XmlRpc::XmlRpcValue m;
  m[0]["old"] = std::string("cam_raw");
  m[0]["new"] = std::string("camera");
  m[1]["old"] = std::string("junk");
  m[1]["new"] = std::string("");
  p["mappings"] = m;
  const NodeConfig c = readNodeConfig(p, "/correction");
  ASSERT_EQ(c.mappings.size(), 2u);
  EXPECT_EQ(c.mappings[0].old_frame, "cam_raw");
  EXPECT_EQ(c.mappings[1].new_frame, "");
  EXPECT_FALSE(c.static_tf);
  m[1]["old"] = std::string("cam_raw");
  p["mappings"] = m;
  EXPECT_EQ(error(p), "parameter '/correction/mappings[1]': frame 'cam_raw' is mapped twice");
  p["mappings"] = std::string("cam_raw:camera");
  EXPECT_EQ(error(p), "parameter '/correction/mappings' must be a list of {old, new}");
  XmlRpc::XmlRpcValue ok = base();
  ok["static_tf"] = std::string("yes");
  EXPECT_EQ(error(ok), "parameter '/correction/static_tf' must be true or false");
}

TEST(NodeConfig, ReadsRigidPairsAndCovarianceOutputsAndRefusesBadOnes) {
  XmlRpc::XmlRpcValue p = base();
  XmlRpc::XmlRpcValue pairs;
  pairs[0]["a"] = std::string("station_1");
  pairs[0]["b"] = std::string("station_2");
  pairs[0]["distance"] = 0.15;
  pairs[0]["tolerance"] = 0.005;
  p["rigid_pairs"] = pairs;
  XmlRpc::XmlRpcValue poses;
  poses[0]["input"] = std::string("/vrpn/rigid_body/pose");
  poses[0]["covariance_output"] = std::string("/vrpn/rigid_body/pose_with_covariance");
  p["poses"] = poses;
  const NodeConfig c = readNodeConfig(p, "/correction");
  ASSERT_EQ(c.rigid_pairs.size(), 1u);
  EXPECT_EQ(c.rigid_pairs[0].b, "station_2");
  EXPECT_EQ(c.rigid_pairs[0].distance, 0.15);
  EXPECT_EQ(c.poses[0].covariance_output, "/vrpn/rigid_body/pose_with_covariance");
  XmlRpc::XmlRpcValue bad = p;
  bad["rigid_pairs"][0]["b"] = std::string("hand");  // an output frame, not a sensor frame
  EXPECT_EQ(error(bad), "parameter '/correction/rigid_pairs[0]': 'hand' is not a sensor frame of '/correction/sensors'");
  bad = p;
  bad["rigid_pairs"][0]["tolerance"] = std::string("5 mm");
  EXPECT_EQ(error(bad), "parameter '/correction/rigid_pairs[0]': 'tolerance' must be a number (metres)");
  bad = p;
  bad["rigid_pairs"][0]["distance"] = -1;
  EXPECT_EQ(error(bad), "parameter '/correction/rigid_pairs[0]': 'distance' must be a length in metres, not negative");
  bad = p;
  bad["poses"][0]["covariance_output"] = std::string("/vrpn/rigid_body/pose");
  EXPECT_NE(error(bad).find("'covariance_output' must differ"), std::string::npos) << error(bad);
}

// The exchange hands calibrations between nodelets of one manager. A nodelet that unsubscribes
// while a publish is calling it (the self-calibration swapping in as the correction nodelet is
// unloaded) must not be called once unsubscribe() returns, or its destroyed self is.
TEST(CalibrationExchange, UnsubscribeWaitsForACallInFlightAndNoneComesAfter) {
  emtc::CalibrationExchange& x = emtc::CalibrationExchange::instance();
  const std::string where = "/tmp/emtc_exchange_test/calibration.yaml";
  std::atomic<bool> in_call{false}, owner_alive{true};
  std::atomic<int> calls_on_a_dead_owner{0}, calls{0};
  const long id = x.subscribe(where, [&](const std::shared_ptr<const emtc::Calibrationd>&) {
    in_call = true;
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    if (!owner_alive) ++calls_on_a_dead_owner;
    ++calls;
    in_call = false;
  });
  std::thread publisher([&] { x.publish(where, nullptr); });
  while (!in_call) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  x.unsubscribe(id);
  EXPECT_FALSE(in_call.load());  // it waited for the call in flight
  owner_alive = false;           // the owner goes
  publisher.join();
  EXPECT_EQ(x.publish(where, nullptr), 0u);
  EXPECT_EQ(calls.load(), 1);
  EXPECT_EQ(calls_on_a_dead_owner.load(), 0);
  // A listener may unsubscribe itself from inside its call (no deadlock), and is not called again.
  long self = 0;
  int self_calls = 0;
  self = x.subscribe(where, [&](const std::shared_ptr<const emtc::Calibrationd>&) {
    ++self_calls;
    x.unsubscribe(self);
  });
  EXPECT_EQ(x.publish(where, nullptr), 1u);
  EXPECT_EQ(x.publish(where, nullptr), 0u);
  EXPECT_EQ(self_calls, 1);
}

// The robot model's fixed joints compose into the calibration-frame transform; a cycle of fixed
// joints (which urdfdom accepts) is refused naming the source and the joint, not walked for ever.
TEST(RobotModel, FixedJointsComposeAndACycleIsRefusedByName) {
  const std::string chain =
      "<robot name='cave'><link name='room'/><link name='mount'/><link name='tracker'/>"
      "<joint name='room_to_mount' type='fixed'><parent link='room'/><child link='mount'/>"
      "<origin xyz='1 0 0' rpy='0 0 1.5707963267948966'/></joint>"
      "<joint name='mount_to_tracker' type='fixed'><parent link='mount'/><child link='tracker'/>"
      "<origin xyz='0 2 0' rpy='0 0 0'/></joint></robot>";
  const auto room_from_tracker = emtc::fixedTransformFromUrdf(chain, "chain.urdf", "room", "tracker");
  ASSERT_TRUE(room_from_tracker.has_value());
  // mount's +y is room's -x after the quarter turn: tracker origin at (1 - 2, 0, 0) in room.
  EXPECT_NEAR(room_from_tracker->position.x(), -1.0, 1e-12);
  EXPECT_NEAR(room_from_tracker->position.y(), 0.0, 1e-12);
  EXPECT_NEAR(room_from_tracker->position.z(), 0.0, 1e-12);
  EXPECT_NEAR(std::abs(room_from_tracker->orientation.z()), std::sqrt(0.5), 1e-12);
  EXPECT_FALSE(emtc::fixedTransformFromUrdf(chain, "chain.urdf", "room", "no_such_link").has_value());

  const std::string cycle =
      "<robot name='arm'><link name='world'/><link name='link1'/>"
      "<joint name='j2' type='fixed'><parent link='world'/><child link='world'/></joint></robot>";
  std::string error;
  try {
    (void)emtc::fixedTransformFromUrdf(cycle, "cycle.urdf", "world", "link1");
  } catch (const InputError& e) {
    error = e.what();
  }
  EXPECT_NE(error.find("cycle.urdf"), std::string::npos) << error;
  EXPECT_NE(error.find("'j2'"), std::string::npos) << error;
  EXPECT_NE(error.find("cycle"), std::string::npos) << error;
}
