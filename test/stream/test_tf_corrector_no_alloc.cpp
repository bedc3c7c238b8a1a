// The tf hot path touches no heap: 16 configured sensors and 16 pass-through frames per message,
// every transform through TfCorrector::process as the node calls it (frame names as views,
// integer nanosecond stamps), under every out-of-volume policy.
#include <gtest/gtest.h>

#include <random>

#include "alloc_counter.hpp"
#include "emtc/fitting.hpp"
#include "emtc/stream/tf_corrector.hpp"
#include "test_support.hpp"

using namespace emtc;
using test::g_allocations;

TEST(TfCorrectorNoAllocation, SixteenSensorsAndSixteenPassThroughFramesPerMessage) {
  std::mt19937 rng(2);
  const test::Affine dp(0.05, rng), w(0.02, rng);
  // A fitted RBF (the bundled default model) in feet over [-1.5, 1.5]^3 ft, frames named past
  // the short-string buffer.
  const auto table = test::poseTable(dp, w, 80, rng, Eigen::Vector3d::Constant(-1.5), Eigen::Vector3d::Constant(1.5));
  const auto cal = std::make_shared<const Calibrationd>(fitModel(table, RbfSpec{}, FitOptions{}).calibration);
  std::vector<std::string> sensors, others;
  for (int i = 0; i < 16; ++i) {
    sensors.push_back("polhemus_liberty_station_" + std::to_string(i));
    others.push_back("robot_arm_link_number_" + std::to_string(i));
  }
  for (OutOfVolume policy : {OutOfVolume::Clamp, OutOfVolume::Extrapolate, OutOfVolume::Passthrough, OutOfVolume::Drop}) {
    TfCorrector::Config config;
    config.tracker_frame = "polhemus_liberty_transmitter";
    config.out_of_volume = policy;
    config.calibration_from_tracker = Posed(test::randomRotation(rng), Eigen::Vector3d(0.01, 0.02, 0.03));
    for (const std::string& s : sensors) config.sensors.push_back({s, s + "_corrected_output", cal});
    TfCorrector tc(config);
    std::vector<Posed> poses;
    for (int i = 0; i < 32; ++i) poses.emplace_back(test::randomRotation(rng), test::randomPoint(rng, {-0.6, -0.6, -0.6}, {0.6, 0.6, 0.6}));
    long corrected = 0, passed = 0;
    const long before = g_allocations.load();
    for (std::int64_t message = 1; message <= 200; ++message) {
      for (int i = 0; i < 16; ++i) {
        const TfCorrector::Result r = tc.process(config.tracker_frame, sensors[std::size_t(i)], message * 1000000, poses[std::size_t(i)]);
        corrected += r.outcome == TfCorrector::Outcome::Corrected;
        const TfCorrector::Result o = tc.process("world", others[std::size_t(i)], message * 1000000, [&] { return poses[std::size_t(16 + i)]; });
        passed += o.outcome == TfCorrector::Outcome::PassedThrough;
      }
    }
    EXPECT_EQ(g_allocations.load() - before, 0) << toString(policy);
    EXPECT_EQ(passed, 200 * 16);
    if (policy != OutOfVolume::Drop) EXPECT_EQ(corrected, 200 * 16) << toString(policy);
    EXPECT_GT(corrected, 0) << toString(policy);  // the readings are mostly inside
  }
}
