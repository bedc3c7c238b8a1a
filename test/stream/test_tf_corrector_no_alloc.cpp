// The tf hot path touches no heap: 16 configured sensors and 16 pass-through frames per message,
// every transform through TfCorrector::process, and each message through processMessage as the
// node calls it (frame names as views, integer nanosecond stamps, the sensors of a calibration
// as one batch), under every out-of-volume policy.
#include <gtest/gtest.h>

#include <random>
#include <string_view>

#include "alloc_counter.hpp"
#include "emtc/fitting.hpp"
#include "emtc/stream/tf_corrector.hpp"
#include "test_support.hpp"

using namespace emtc;
using test::g_allocations;

TEST(TfCorrectorNoAllocation, SixteenSensorsAndSixteenPassThroughFramesPerMessage) {
  std::mt19937 rng(2);
  const test::Affine dp(0.05, rng), w(0.02, rng);
  // A fitted RBF (the bundled default model) and an order-3 polynomial in feet over [-1.5, 1.5]^3 ft, frames named past
  // the short-string buffer.
  const auto table = test::poseTable(dp, w, 80, rng, Eigen::Vector3d::Constant(-1.5), Eigen::Vector3d::Constant(1.5));
  const auto cal = std::make_shared<const Calibrationd>(fitModel(table, RbfSpec{}, FitOptions{}).calibration);
  // Every other sensor on the seed's order-3 polynomial: the calibration the batch path takes.
  const auto polynomial = std::make_shared<const Calibrationd>(fitModel(table, PolynomialSpec{}, FitOptions{}).calibration);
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
    for (std::size_t i = 0; i < sensors.size(); ++i) config.sensors.push_back({sensors[i], sensors[i] + "_corrected_output", i % 2 ? polynomial : cal});
    TfCorrector tc(config);
    std::vector<Posed> poses;
    for (int i = 0; i < 32; ++i) {
      const Eigen::Vector3d at = test::randomPoint(rng, {-0.6, -0.6, -0.6}, {0.6, 0.6, 0.6});  // (before the rotation: core/random.hpp)
      poses.emplace_back(test::randomRotation(rng), at);
    }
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
    // The same messages as the node corrects them: the whole message at once, its sensors as a batch.
    struct In {
      std::string_view parent, child;
      const Posed* pose;
    };
    std::vector<In> message_in;
    for (int i = 0; i < 16; ++i) {
      message_in.push_back({config.tracker_frame, sensors[std::size_t(i)], &poses[std::size_t(i)]});
      message_in.push_back({"world", others[std::size_t(i)], &poses[std::size_t(16 + i)]});
    }
    long batch_corrected = 0;
    const long before_batch = g_allocations.load();
    for (std::int64_t message = 201; message <= 400; ++message) {
      const auto& results = tc.processMessage(
          message_in.size(), [&](std::size_t k) { return TfCorrector::Header{message_in[k].parent, message_in[k].child, message * 1000000}; },
          [&](std::size_t k) { return *message_in[k].pose; });
      for (const TfCorrector::Result& r : results) batch_corrected += r.outcome == TfCorrector::Outcome::Corrected;
    }
    EXPECT_EQ(g_allocations.load() - before_batch, 0) << toString(policy) << " (processMessage)";
    if (policy != OutOfVolume::Drop) EXPECT_EQ(batch_corrected, 200 * 16) << toString(policy);
    if (policy != OutOfVolume::Drop) EXPECT_EQ(corrected, 200 * 16) << toString(policy);
    EXPECT_GT(corrected, 0) << toString(policy);  // the readings are mostly inside
  }
}
