// The tf rewriting rules, without ROS: which frames, names, units, policies, stamps, bad values.
#include <gtest/gtest.h>

#include <cfloat>
#include <limits>
#include <random>

#include "emtc/core/random.hpp"
#include "emtc/io/calibration_yaml.hpp"
#include "emtc/stream/rigid_pairs.hpp"
#include "emtc/stream/tf_corrector.hpp"

using namespace emtc;

namespace {

// A calibration in feet whose correction is a constant offset (dx, dy, dz) = (0.1, -0.2, 0.3) ft
// and a constant rotation of 0.05 rad about z, over the box [-5, 5]^3 ft.
std::shared_ptr<const Calibrationd> offsetCalibration() {
  Calibrationd::Coefficients c = Calibrationd::Coefficients::Zero(1, 6);
  c(0, 0) = 0.1;
  c(0, 1) = -0.2;
  c(0, 2) = 0.3;
  c(0, 5) = 0.05;
  BoxNormalization<double> box;  // the volume: [-5, 5]^3 ft
  box.half_extent.setConstant(5);
  return std::make_shared<const Calibrationd>(Calibrationd::polynomial(0, RotationMode::RotVec, LengthUnit::Foot, box, c));
}

TfCorrector::Config filterConfig() {
  TfCorrector::Config c;
  c.tracker_frame = "polhemus_base";
  c.sensors = {{"polhemus_station_1", "", offsetCalibration()}, {"polhemus_station_2", "hand", offsetCalibration()}};
  return c;
}

// A reading at `stamp` seconds (stamps are integer nanoseconds).
FrameTransform reading(const std::string& child, double stamp, const Eigen::Vector3d& p_m = {0.3, 0.2, 0.1}) {
  FrameTransform t;
  t.parent = "polhemus_base";
  t.child = child;
  t.stamp_ns = std::int64_t(std::llround(stamp * 1e9));
  t.pose.position = p_m;
  t.pose.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitX()));
  return t;
}

}  // namespace

TEST(TfCorrector, CorrectsSensorFramesInMetresWithTheLibrary) {
  TfCorrector tc(filterConfig());
  const FrameTransform in = reading("polhemus_station_1", 1.0);
  FrameTransform out;
  ASSERT_EQ(tc.process(in, &out), TfCorrector::Outcome::Corrected);
  EXPECT_EQ(out.child, "polhemus_station_1");  // filter mode: same name by default
  EXPECT_EQ(out.parent, "polhemus_base");
  EXPECT_EQ(out.stamp_ns, 1000000000);
  // Same as the library in the calibration's unit, converted: + (0.1, -0.2, 0.3) ft.
  const Eigen::Vector3d want = in.pose.position + 0.3048 * Eigen::Vector3d(0.1, -0.2, 0.3);
  EXPECT_LT((out.pose.position - want).norm(), 1e-12);
  const Eigen::Quaterniond q_want = Eigen::Quaterniond(Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitZ())) * in.pose.orientation;
  EXPECT_LT(out.pose.orientation.angularDistance(q_want), 1e-12);
  EXPECT_EQ(tc.counters()[0].published, 1);
}

TEST(TfCorrector, RenamesAndPassesOtherFramesUnchanged) {
  TfCorrector tc(filterConfig());
  FrameTransform out;
  ASSERT_EQ(tc.process(reading("polhemus_station_2", 1.0), &out), TfCorrector::Outcome::Corrected);
  EXPECT_EQ(out.child, "hand");
  FrameTransform other = reading("base_link", 1.0);
  other.parent = "odom";
  ASSERT_EQ(tc.process(other, &out), TfCorrector::Outcome::PassedThrough);
  EXPECT_EQ(out.child, "base_link");
  EXPECT_EQ(out.parent, "odom");
  EXPECT_EQ(out.pose.position, other.pose.position);
  EXPECT_EQ(out.pose.orientation.coeffs(), other.pose.orientation.coeffs());
}

TEST(TfCorrector, DropsNaNNonUnitQuaternionsStaleStampsAndWrongParents) {
  TfCorrector tc(filterConfig());
  FrameTransform out;
  FrameTransform nan = reading("polhemus_station_1", 1.0);
  nan.pose.position.x() = std::nan("");
  EXPECT_EQ(tc.process(nan, &out), TfCorrector::Outcome::DroppedInvalid);
  FrameTransform squashed = reading("polhemus_station_1", 1.0);
  squashed.pose.orientation.coeffs() *= 0.5;
  EXPECT_EQ(tc.process(squashed, &out), TfCorrector::Outcome::DroppedInvalid);
  EXPECT_EQ(tc.process(reading("polhemus_station_1", 2.0), &out), TfCorrector::Outcome::Corrected);
  EXPECT_EQ(tc.process(reading("polhemus_station_1", 2.0), &out), TfCorrector::Outcome::DroppedStale);
  EXPECT_EQ(tc.process(reading("polhemus_station_1", 1.5), &out), TfCorrector::Outcome::DroppedStale);
  EXPECT_EQ(tc.process(reading("polhemus_station_1", 2.5), &out), TfCorrector::Outcome::Corrected);
  FrameTransform wrong = reading("polhemus_station_1", 3.0);
  wrong.parent = "map";
  EXPECT_EQ(tc.process(wrong, &out), TfCorrector::Outcome::WrongParent);
  const SensorCounters& c = tc.counters()[0];
  EXPECT_EQ(c.received, 7);
  EXPECT_EQ(c.dropped_invalid, 2);
  EXPECT_EQ(c.dropped_stale, 2);
  EXPECT_EQ(c.wrong_parent, 1);
  EXPECT_EQ(c.published, 2);
}

TEST(TfCorrector, TimeGoingBackRestartsTheStampOrderAndFutureStampsAreDropped) {
  TfCorrector tc(filterConfig());  // defaults: a jump back of more than 1 s, 1 s ahead of the clock
  FrameTransform out;
  const auto at = [&](double stamp, double now = 0) {
    const FrameTransform t = reading("polhemus_station_1", stamp);
    return tc.process(t.parent, t.child, t.stamp_ns, t.pose, std::int64_t(std::llround(now * 1e9))).outcome;
  };
  EXPECT_EQ(at(100.0), TfCorrector::Outcome::Corrected);
  EXPECT_EQ(at(99.5), TfCorrector::Outcome::DroppedStale);   // a step back within a second: out of order
  EXPECT_EQ(at(40.0), TfCorrector::Outcome::Corrected);      // 60 s back (a looping bag): starts again
  EXPECT_EQ(at(40.1), TfCorrector::Outcome::Corrected);      // and goes on from there
  EXPECT_EQ(tc.counters()[0].time_jumps_back, 1);
  // A stamp an hour ahead of the clock is dropped; the next real ones are not held back by it.
  EXPECT_EQ(at(3640.1, 40.15), TfCorrector::Outcome::DroppedFuture);
  EXPECT_EQ(at(40.2, 40.2), TfCorrector::Outcome::Corrected);
  EXPECT_EQ(at(40.9, 40.2), TfCorrector::Outcome::Corrected);  // within the 1 s allowed
  EXPECT_EQ(tc.counters()[0].dropped_future, 1);
  // Without a clock the future stamp goes out, and the next real reading starts the order again.
  EXPECT_EQ(at(3641.0), TfCorrector::Outcome::Corrected);
  EXPECT_EQ(at(41.0), TfCorrector::Outcome::Corrected);
  EXPECT_EQ(tc.counters()[0].time_jumps_back, 2);
  // rearm(): the next reading goes out whatever its stamp (a reload, a clock reset).
  EXPECT_EQ(at(41.0), TfCorrector::Outcome::DroppedStale);
  tc.rearm();
  EXPECT_EQ(at(41.0), TfCorrector::Outcome::Corrected);
  // Extreme stamps do not overflow the comparisons: from the largest stamp to the smallest is a
  // jump back (the difference taken without overflow), from the smallest to 0 a step forward.
  TfCorrector extreme(filterConfig());
  const FrameTransform t = reading("polhemus_station_1", 1.0);
  constexpr std::int64_t kMax = std::numeric_limits<std::int64_t>::max(), kMin = std::numeric_limits<std::int64_t>::min();
  EXPECT_EQ(extreme.process(t.parent, t.child, kMax, t.pose).outcome, TfCorrector::Outcome::Corrected);
  EXPECT_EQ(extreme.process(t.parent, t.child, kMin, t.pose).outcome, TfCorrector::Outcome::Corrected);
  EXPECT_EQ(extreme.counters()[0].time_jumps_back, 1);
  EXPECT_EQ(extreme.process(t.parent, t.child, 0, t.pose).outcome, TfCorrector::Outcome::Corrected);
  EXPECT_EQ(extreme.process(t.parent, t.child, kMin + 1, t.pose).outcome, TfCorrector::Outcome::Corrected);
  EXPECT_EQ(extreme.counters()[0].time_jumps_back, 2);
  // The largest stamp against a clock at 1 ns is far in the future; against the largest clock it is not.
  EXPECT_EQ(extreme.process(t.parent, t.child, kMax, t.pose, 1).outcome, TfCorrector::Outcome::DroppedFuture);
  EXPECT_EQ(extreme.process(t.parent, t.child, kMax, t.pose, kMax).outcome, TfCorrector::Outcome::Corrected);
  EXPECT_EQ(extreme.process(t.parent, t.child, kMax, t.pose, kMax).outcome, TfCorrector::Outcome::DroppedStale);
}

// An order-3 calibration (the bundled CAVE one) fed readings at the edge of double range: every
// configured sensor's output is finite with a unit quaternion, or it is dropped (issue 13: x =
// DBL_MAX used to come out as inf under clamp and passthrough, 1e300 as NaN under extrapolate).
TEST(TfCorrector, AbsurdlyFarReadingsGiveAFiniteOutputOrADrop) {
  const auto cave = std::make_shared<const Calibrationd>(io::readCalibration("../data/cave_order3.yaml"));
  for (OutOfVolume policy : {OutOfVolume::Clamp, OutOfVolume::Extrapolate, OutOfVolume::Passthrough, OutOfVolume::Drop}) {
    TfCorrector::Config cfg = filterConfig();
    cfg.sensors = {{"polhemus_station_1", "", cave}};
    cfg.out_of_volume = policy;
    TfCorrector tc(cfg);
    int n = 0, published = 0;
    for (const double x : {DBL_MAX, -DBL_MAX, 1e300, -1e300, 1e154, 1e100, 1e20, DBL_MIN, 5e-324, -0.0}) {
      for (int axis = 0; axis < 3; ++axis) {
        FrameTransform in = reading("polhemus_station_1", 1.0 + 0.001 * ++n);
        in.pose.position = Eigen::Vector3d(0.3, 1.6, -0.4);
        in.pose.position[axis] = x;
        FrameTransform out;
        const auto o = tc.process(in, &out);
        if (o != TfCorrector::Outcome::Corrected) {
          EXPECT_TRUE(o == TfCorrector::Outcome::DroppedInvalid || o == TfCorrector::Outcome::DroppedOutOfVolume)
              << toString(policy) << " x = " << x;
          continue;
        }
        ++published;
        EXPECT_TRUE(out.pose.position.allFinite()) << toString(policy) << " x = " << x << " axis " << axis;
        EXPECT_NEAR(out.pose.orientation.norm(), 1.0, 1e-12) << toString(policy) << " x = " << x;
        if (policy == OutOfVolume::Passthrough && std::abs(x) > 100) EXPECT_EQ(out.pose.position, in.pose.position);
      }
    }
    // The tiny values (12 readings) go out under every policy but drop (some are outside the
    // volume's hull); passthrough keeps all 30 readings, clamp all but the six at +-DBL_MAX m,
    // which overflow in feet (dropped as invalid, not published as inf).
    std::printf("%s: %d of 30 published\n", std::string(toString(policy)).c_str(), published);
    EXPECT_GE(published, policy == OutOfVolume::Drop ? 1 : 12) << toString(policy);
    if (policy == OutOfVolume::Passthrough) EXPECT_EQ(published, 30);
    if (policy == OutOfVolume::Clamp) EXPECT_EQ(published, 24);
  }
}

TEST(TfCorrector, OutOfVolumePolicies) {
  const Eigen::Vector3d outside(0.3048 * 7, 0, 0);  // 7 ft: outside the 5 ft box
  for (OutOfVolume policy : {OutOfVolume::Clamp, OutOfVolume::Extrapolate, OutOfVolume::Passthrough, OutOfVolume::Drop}) {
    TfCorrector::Config cfg = filterConfig();
    cfg.out_of_volume = policy;
    TfCorrector tc(cfg);
    FrameTransform out;
    const auto outcome = tc.process(reading("polhemus_station_1", 1.0, outside), &out);
    EXPECT_EQ(tc.counters()[0].out_of_volume, 1);
    if (policy == OutOfVolume::Drop) {
      EXPECT_EQ(outcome, TfCorrector::Outcome::DroppedOutOfVolume);
    } else if (policy == OutOfVolume::Passthrough) {
      EXPECT_EQ(out.pose.position, outside);
    } else {
      // A constant correction is the same clamped or extrapolated.
      EXPECT_LT((out.pose.position - (outside + 0.3048 * Eigen::Vector3d(0.1, -0.2, 0.3))).norm(), 1e-12);
    }
  }
}

TEST(Calibration, ClampEvaluatesTheCorrectionAtTheNearestPointOfTheBox) {
  // Linear correction dx = x (normalised, box [-1, 1] ft): inside it is x, beyond x = 1 it stays 1.
  Calibrationd::Coefficients c = Calibrationd::Coefficients::Zero(4, 6);
  c(1, 0) = 1.0;
  // The normalisation's box [-1, 1]^3 ft is the volume.
  const Calibrationd cal = Calibrationd::polynomial(1, RotationMode::None, LengthUnit::Foot, BoxNormalization<double>{}, c);
  Posed p;
  p.position = {3, 0.5, 0};
  const Correction<double> clamped = cal.correct(p, OutOfVolume::Clamp);
  ASSERT_TRUE(clamped.kept);
  EXPECT_FALSE(clamped.inside);
  EXPECT_DOUBLE_EQ(clamped.pose.position.x(), 4.0);  // 3 + correction at x = 1
  const Correction<double> extrapolated = cal.correct(p, OutOfVolume::Extrapolate);
  ASSERT_TRUE(extrapolated.kept);
  EXPECT_DOUBLE_EQ(extrapolated.pose.position.x(), 6.0);  // 3 + 3
  EXPECT_FALSE(cal.correct(p, OutOfVolume::Drop).kept);
  p.position = {0.5, 0.5, 0};
  const Correction<double> inside = cal.correct(p, OutOfVolume::Drop);
  EXPECT_TRUE(inside.kept && inside.inside);
  EXPECT_DOUBLE_EQ(inside.pose.position.x(), 1.0);  // 0.5 + 0.5
  EXPECT_EQ(parseOutOfVolume("passthrough"), OutOfVolume::Passthrough);
  EXPECT_FALSE(parseOutOfVolume("wrap"));
}

TEST(TfCorrector, ListeningOnItsOwnOutputNeverReadsItBack) {
  TfCorrector::Config cfg = filterConfig();
  cfg.republish_others = false;
  cfg.sensors[1].output_frame = "";
  TfCorrector tc(cfg);
  EXPECT_EQ(tc.config().sensors[0].output_frame, "polhemus_station_1_corrected");
  FrameTransform out;
  ASSERT_EQ(tc.process(reading("polhemus_station_1", 1.0), &out), TfCorrector::Outcome::Corrected);
  EXPECT_EQ(out.child, "polhemus_station_1_corrected");
  // Our own output arriving back, and unrelated frames: nothing is published for them.
  EXPECT_EQ(tc.process(out, &out), TfCorrector::Outcome::Ignored);
  EXPECT_EQ(tc.process(reading("base_link", 1.0), &out), TfCorrector::Outcome::Ignored);
}

TEST(TfCorrector, RefusesConfigurationsThatWouldLoopOrCollide) {
  auto error = [](TfCorrector::Config cfg) -> std::string {
    try {
      TfCorrector tc(std::move(cfg));
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  };
  TfCorrector::Config loop = filterConfig();
  loop.republish_others = false;
  loop.sensors[0].output_frame = "polhemus_station_1";
  EXPECT_NE(error(loop).find("output_frame 'polhemus_station_1' is also an input frame"), std::string::npos) << error(loop);
  TfCorrector::Config twice = filterConfig();
  twice.sensors[1].output_frame = "polhemus_station_1";
  EXPECT_NE(error(twice).find("used by two sensors"), std::string::npos) << error(twice);
  TfCorrector::Config none = filterConfig();
  none.sensors.clear();
  EXPECT_EQ(error(none), "parameter '~sensors': no sensor frames to correct");
  TfCorrector::Config no_tracker = filterConfig();
  no_tracker.tracker_frame = "";
  EXPECT_EQ(error(no_tracker), "parameter '~tracker_frame': must name the tracker's frame");
  TfCorrector::Config no_cal = filterConfig();
  no_cal.sensors[0].calibration = nullptr;
  EXPECT_NE(error(no_cal).find("'~sensors[0]': no calibration"), std::string::npos);
}

// ~wait_for_calibration: a sensor without a calibration goes out as measured, under its output
// frame, until one is set; without allow_uncalibrated it is refused.
TEST(TfCorrector, AnUncalibratedSensorPassesAsMeasuredUntilItsCalibrationArrives) {
  TfCorrector::Config c = filterConfig();
  c.sensors[1].calibration = nullptr;
  EXPECT_THROW(TfCorrector{c}, InputError);
  c.allow_uncalibrated = true;
  TfCorrector tc(c);
  const FrameTransform in = reading("polhemus_station_2", 1.0);
  FrameTransform out;
  ASSERT_EQ(tc.process(in, &out), TfCorrector::Outcome::Corrected);
  EXPECT_EQ(out.child, "hand");
  EXPECT_EQ((out.pose.position - in.pose.position).norm(), 0.0);
  EXPECT_EQ(tc.counters()[1].uncalibrated, 1);
  tc.setCalibration(1, offsetCalibration());
  ASSERT_EQ(tc.process(reading("polhemus_station_2", 2.0), &out), TfCorrector::Outcome::Corrected);
  EXPECT_LT((out.pose.position - (in.pose.position + 0.3048 * Eigen::Vector3d(0.1, -0.2, 0.3))).norm(), 1e-12);
  EXPECT_EQ(tc.counters()[1].uncalibrated, 1);
}

// Two sensors on one rigid body, 0.2 m apart: corrected readings that keep the distance pass;
// a stretch where they disagree by more than the tolerance is reported once, at its place,
// after `persist` checks in a row; readings far apart in time are not compared.
TEST(RigidPairMonitor, ReportsAPairThatStopsAgreeingWhereItHappens) {
  emtc::RigidPairMonitor m({{"hand_a", "hand_b", 0.2, 0.005}}, 10'000'000, 5);
  const Eigen::Vector3d offset(0.2, 0, 0);
  std::int64_t t = 1'000'000'000;
  for (int i = 0; i < 50; ++i, t += 4'000'000) {
    const Eigen::Vector3d p(0.001 * i, 0.5, 0);  // 0.25 m/s: 0.75 mm in the 3 ms between the two
    EXPECT_EQ(m.observe("hand_a", t, p), -1);
    EXPECT_EQ(m.observe("hand_b", t + 1'000'000, p + offset + Eigen::Vector3d(0, 0.001, 0)), -1);  // 1 mm off: within
  }
  auto s = m.status()[0];
  EXPECT_EQ(s.checks, 99);  // every reading after the first has a partner within 10 ms
  EXPECT_EQ(s.disagreements, 0);
  EXPECT_FALSE(s.disagreeing);
  // Near new metal: b reads 2 cm too far.
  int started = -1, at = -1;
  for (int i = 0; i < 10; ++i, t += 4'000'000) {
    const Eigen::Vector3d p(1.0, 0.5, 0.3);
    for (const int r : {m.observe("hand_a", t, p), m.observe("hand_b", t + 1'000'000, p + offset * 1.1)}) {
      if (r >= 0 && started < 0) started = r, at = i;
    }
  }
  EXPECT_EQ(started, 0);
  EXPECT_EQ(at, 2);  // the 5th disagreeing check in a row: a's first check against b's old place, then both each step
  s = m.status()[0];
  EXPECT_TRUE(s.disagreeing);
  EXPECT_NEAR(s.last_error, 0.02, 1e-12);
  EXPECT_NEAR((s.where - Eigen::Vector3d(1.11, 0.5, 0.3)).norm(), 0, 1e-12);
  // A reading of b 50 ms after a's: not compared.
  const long checks = s.checks;
  m.observe("hand_a", t + 100'000'000, Eigen::Vector3d::Zero());
  m.observe("hand_b", t + 150'000'000, Eigen::Vector3d::Zero());
  EXPECT_EQ(m.status()[0].checks, checks);
  // Bad settings name the parameter.
  EXPECT_THROW(emtc::RigidPairMonitor({{"a", "a", 0.1, 0.01}}), emtc::InputError);
  try {
    emtc::RigidPairMonitor({{"a", "b", 0.1, 0}});
    ADD_FAILURE();
  } catch (const emtc::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("~rigid_pairs[0]': 'tolerance'"), std::string::npos) << e.what();
  }
}

namespace {

// An order-3 polynomial in feet with random coefficients (about 0.1 ft and 0.05 rad of error)
// over [-5, 5]^3 ft: a calibration the batch path takes.
std::shared_ptr<const Calibrationd> randomCubicCalibration(std::mt19937& rng, LengthUnit unit) {
  std::normal_distribution<double> n(0, 1);
  Calibrationd::Coefficients c(long(termCount(3)), 6);
  for (long i = 0; i < c.rows(); ++i)
    for (long j = 0; j < 6; ++j) c(i, j) = (j < 3 ? 0.1 : 0.05) * n(rng) / double(1 + i);
  BoxNormalization<double> box;
  box.half_extent.setConstant(5);
  return std::make_shared<const Calibrationd>(Calibrationd::polynomial(3, RotationMode::RotVec, unit, box, c));
}

}  // namespace

// The node corrects a message's sensors as one batch per calibration (processMessage); every
// decision, counter and pose must be what process() gives transform by transform: messages of
// random sensors (some twice in one message), other frames, wrong parents, NaN, stale and
// jumped-back stamps, readings outside the volume and absurdly far, two calibrations and an
// uncalibrated sensor, under every out-of-volume policy.
TEST(TfCorrector, AMessageCorrectedAsABatchGivesWhatEachTransformGivesAlone) {
  std::mt19937 rng(11);
  const auto a = randomCubicCalibration(rng, LengthUnit::Foot), b = randomCubicCalibration(rng, LengthUnit::Metre);
  std::uniform_real_distribution<double> u(0, 1);
  for (OutOfVolume policy : {OutOfVolume::Clamp, OutOfVolume::Extrapolate, OutOfVolume::Passthrough, OutOfVolume::Drop}) {
    TfCorrector::Config cfg;
    cfg.tracker_frame = "polhemus_base";
    cfg.out_of_volume = policy;
    cfg.allow_uncalibrated = true;
    for (int i = 0; i < 6; ++i) cfg.sensors.push_back({"station_" + std::to_string(i), "", i < 4 ? a : i == 4 ? b : nullptr});
    cfg.calibration_from_tracker = Posed(Eigen::Quaterniond(Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitY())), Eigen::Vector3d(0.01, 0.02, 0.03));
    TfCorrector one_by_one(cfg), batched(cfg);
    long corrected = 0, transforms = 0;
    std::int64_t clock_ns = 1'000'000'000;
    for (int message = 0; message < 400; ++message) {
      std::vector<FrameTransform> in(std::size_t(u(rng) * 40));
      for (FrameTransform& t : in) {
        const double kind = u(rng);
        t.parent = kind < 0.05 ? "world" : "polhemus_base";
        t.child = kind < 0.15 ? "robot_link" : "station_" + std::to_string(int(u(rng) * 6));
        clock_ns += std::int64_t(u(rng) * 4e6);
        t.stamp_ns = u(rng) < 0.05 ? clock_ns - 2'000'000 : u(rng) < 0.01 ? clock_ns - 5'000'000'000 : clock_ns;
        const double reach = u(rng) < 0.1 ? 4.0 : 1.4;  // metres; the box is 1.524 m
        t.pose.position = reach * (2 * emtc::drawVector3(u, rng).array() - 1).matrix();
        if (u(rng) < 0.01) t.pose.position.x() = 1e300;
        if (u(rng) < 0.02) t.pose.position.y() = std::numeric_limits<double>::quiet_NaN();
        const double axis_y = u(rng), axis_x = u(rng), angle = 3 * u(rng);  // (the order GCC drew them in)
        t.pose.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(angle, Eigen::Vector3d(axis_x, axis_y, 1).normalized()));
      }
      std::vector<TfCorrector::Result> want;
      for (const FrameTransform& t : in) want.push_back(one_by_one.process(t.parent, t.child, t.stamp_ns, t.pose));
      const std::vector<TfCorrector::Result>& got = batched.processMessage(
          in.size(), [&](std::size_t k) { return TfCorrector::Header{in[k].parent, in[k].child, in[k].stamp_ns}; },
          [&](std::size_t k) { return in[k].pose; });
      ASSERT_EQ(got.size(), in.size());
      for (std::size_t k = 0; k < in.size(); ++k) {
        ++transforms;
        ASSERT_EQ(int(got[k].outcome), int(want[k].outcome)) << toString(policy) << " message " << message << " transform " << k;
        ASSERT_EQ(got[k].sensor, want[k].sensor);
        ASSERT_EQ(got[k].child, want[k].child);
        if (want[k].outcome != TfCorrector::Outcome::Corrected) continue;
        ++corrected;
        EXPECT_LE((got[k].pose.position - want[k].pose.position).norm(), 1e-12 * (1 + want[k].pose.position.norm()));
        EXPECT_LE(got[k].pose.orientation.angularDistance(want[k].pose.orientation), 1e-12);
      }
    }
    for (std::size_t i = 0; i < cfg.sensors.size(); ++i) {
      const SensorCounters &x = one_by_one.counters()[i], &y = batched.counters()[i];
      EXPECT_EQ(x.received, y.received);
      EXPECT_EQ(x.published, y.published);
      EXPECT_EQ(x.dropped_invalid, y.dropped_invalid);
      EXPECT_EQ(x.dropped_stale, y.dropped_stale);
      EXPECT_EQ(x.time_jumps_back, y.time_jumps_back);
      EXPECT_EQ(x.wrong_parent, y.wrong_parent);
      EXPECT_EQ(x.out_of_volume, y.out_of_volume);
      EXPECT_EQ(x.dropped_out_of_volume, y.dropped_out_of_volume);
      EXPECT_EQ(x.uncalibrated, y.uncalibrated);
      EXPECT_EQ(x.corrected_inside, y.corrected_inside);
      EXPECT_TRUE(std::isfinite(x.correction_sum));  // readings at 1e300 m among them
      EXPECT_NEAR(x.correction_sum, y.correction_sum, 1e-9 * (1 + x.correction_sum));
      EXPECT_GT(x.dropped_stale, 0);
      EXPECT_GT(x.time_jumps_back, 0);
    }
    EXPECT_GT(corrected, transforms / 2) << toString(policy);
  }
}
