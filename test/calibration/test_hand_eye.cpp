// Hand-eye registration (AX = YB with the lever arm): exact recovery, the refusals of what
// cannot determine X and Y, robustness to outliers, honest standard deviations, and the gain
// over rigid registration with a lever arm.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "emtc/core/random.hpp"
#include "emtc/fitting.hpp"
#include "emtc/io/calibration_yaml.hpp"
#include "test_support.hpp"

using namespace emtc;

namespace {

struct Truth {
  Posed y, x;  // reference in tracker, sensor in marker
};

Truth truth(std::mt19937& rng) {
  Truth t;
  t.y = Posed(test::randomRotation(rng), Eigen::Vector3d(0.8, -0.3, 1.2));
  t.x = Posed(test::angleAxis(Eigen::Vector3d(0.4, -0.9, 0.3)), Eigen::Vector3d(0.012, -0.048, 0.021));  // a 55 mm lever arm
  return t;
}

/// Marker poses in the reference frame; the tracker (undistorted) reports Y A X, with noise.
CalibrationTabled pairs(const Truth& t, int n, std::mt19937& rng, double noise_m = 0, double noise_rad = 0) {
  CalibrationTabled table;
  table.source = "pairs.csv";
  table.orientation = OrientationColumns::Quaternion;
  std::normal_distribution<double> g(0, 1);
  for (int i = 0; i < n; ++i) {
    Stationd s;
    s.true_pose.position = test::randomPoint(rng, Eigen::Vector3d(-0.3, -0.3, 0.2), Eigen::Vector3d(0.3, 0.3, 0.6));
    s.true_pose.orientation = test::randomRotation(rng);
    s.measured = t.y * s.true_pose * t.x;
    s.measured.position += noise_m * emtc::drawVector3(g, rng);
    s.measured.orientation = (expRotation(Eigen::Vector3d(noise_rad * emtc::drawVector3(g, rng))) * s.measured.orientation).normalized();
    s.line = i + 2;
    table.stations.push_back(s);
  }
  return table;
}

std::string refusal(const CalibrationTabled& t) {
  try {
    estimateHandEye(t);
  } catch (const FitError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(HandEye, RecoversXAndYExactlyFromTenNoiseFreeStations) {
  std::mt19937 rng(1);
  const Truth t = truth(rng);
  const CalibrationTabled table = pairs(t, 10, rng);
  const HandEyeResult closed = handEyeClosedForm(table);
  EXPECT_LT(rotationAngle(closed.tracker_from_reference.orientation, t.y.orientation), 1e-9);
  EXPECT_LT((closed.marker_from_sensor.position - t.x.position).norm(), 1e-9);
  const HandEyeResult h = estimateHandEye(table);
  EXPECT_LT(rotationAngle(h.tracker_from_reference.orientation, t.y.orientation), 1e-6);
  EXPECT_LT((h.tracker_from_reference.position - t.y.position).norm(), 1e-6);
  EXPECT_LT(rotationAngle(h.marker_from_sensor.orientation, t.x.orientation), 1e-6);
  EXPECT_LT((h.marker_from_sensor.position - t.x.position).norm(), 1e-6);
  for (double r : h.position_residual) EXPECT_LT(r, 1e-9);
  // As a registration: the table's true poses carried into the tracker frame are the readings.
  const Registrationd reg = h.registration();
  for (const auto& s : table.stations) EXPECT_LT((reg.toTracker(s.true_pose).position - s.measured.position).norm(), 1e-9);
  // The calibration file keeps X (with its lever arm) and Y.
  PolynomialSpec p1;
  p1.order = 1;
  const Calibrationd cal = fitPolynomial(registeredTable(table, reg), p1, FitOptions{}).calibration.withRegistration(reg);
  const Calibrationd back = io::calibrationFromYaml(io::calibrationToYaml(cal), "he.yaml");
  ASSERT_TRUE(back.registration());
  EXPECT_EQ(back.registration()->type, RegistrationType::HandEye);
  EXPECT_EQ(back.registration()->sensor_translation, reg.sensor_translation);
  EXPECT_EQ(back.registration()->translation, reg.translation);
}

TEST(HandEye, RefusesWhatCannotDetermineTheUnknownsNamingTheReason) {
  std::mt19937 rng(2);
  const Truth t = truth(rng);
  CalibrationTabled held = pairs(t, 12, rng);
  for (auto& s : held.stations) {
    s.true_pose.orientation = test::angleAxis(Eigen::Vector3d(0, 0.5, 0));
    s.measured = t.y * s.true_pose * t.x;
  }
  EXPECT_NE(refusal(held).find("at least 2 distinct marker orientations; the table has 1 (the orientation was held: register rigidly"),
            std::string::npos)
      << refusal(held);
  CalibrationTabled line = pairs(t, 12, rng);
  for (std::size_t i = 0; i < line.size(); ++i) {
    line.stations[i].true_pose.position = Eigen::Vector3d(0.05 * double(i), 0, 0.3);
    line.stations[i].measured = t.y * line.stations[i].true_pose * t.x;
  }
  EXPECT_NE(refusal(line).find("every marker position lies on a line"), std::string::npos) << refusal(line);
  CalibrationTabled no_orientation = pairs(t, 12, rng);
  no_orientation.orientation = OrientationColumns::None;
  EXPECT_NE(refusal(no_orientation).find("pairs.csv: hand-eye registration needs orientation columns"), std::string::npos);
}

TEST(HandEye, RotationsAboutOneAxisDetermineAllButTheLeverArmAlongIt) {
  // A SCARA robot (or a turntable) turns the tool about one axis only, here the marker's z. The
  // lever arm along it moves every reading by one vector, as Y's translation does: it is folded
  // into Y, and every prediction at such orientations, held-out ones too, is exact.
  std::mt19937 rng(6);
  const Truth t = truth(rng);
  const Eigen::Quaterniond base = test::randomRotation(rng);
  auto scara = [&](int n, double noise_m, double noise_rad, const Eigen::Vector3d& axis) {
    CalibrationTabled table = pairs(t, n, rng);
    std::uniform_real_distribution<double> turn(-1.5, 1.5);
    std::normal_distribution<double> g(0, 1);
    for (auto& s : table.stations) {
      s.true_pose.orientation = base * test::angleAxis(turn(rng) * axis);
      s.measured = t.y * s.true_pose * t.x;
      s.measured.position += noise_m * emtc::drawVector3(g, rng);
      s.measured.orientation = (expRotation(Eigen::Vector3d(noise_rad * emtc::drawVector3(g, rng))) * s.measured.orientation).normalized();
    }
    return table;
  };
  const Eigen::Vector3d z = Eigen::Vector3d::UnitZ();
  const CalibrationTabled table = scara(20, 0, 0, z), elsewhere = scara(20, 0, 0, z);
  const HandEyeResult h = estimateHandEye(table);
  EXPECT_LT((h.unobservable_axis - z).norm(), 1e-9) << h.unobservable_axis.transpose();
  EXPECT_LT(rotationAngle(h.tracker_from_reference.orientation, t.y.orientation), 1e-7);
  EXPECT_LT(rotationAngle(h.marker_from_sensor.orientation, t.x.orientation), 1e-7);
  EXPECT_LT((h.marker_from_sensor.position.head<2>() - t.x.position.head<2>()).norm(), 1e-7);
  EXPECT_NEAR(h.unobservable_axis.dot(h.marker_from_sensor.position), 0.0, 1e-15) << "the undetermined part is reported in Y";
  auto worst = [](const HandEyeResult& r, const CalibrationTabled& on) {
    double e = 0;
    for (const auto& s : on.stations) {
      const Posed p = r.registration().toTracker(s.true_pose);
      e = std::max({e, (p.position - s.measured.position).norm(), rotationAngle(p.orientation, s.measured.orientation)});
    }
    return e;
  };
  EXPECT_LT(worst(h, table), 1e-9);
  EXPECT_LT(worst(h, elsewhere), 1e-9) << "held-out stations turned about the same axis";
  for (int k = 0; k < 12; ++k) EXPECT_TRUE(std::isfinite(h.sd[k])) << k;
  // Two orientations are rotations about one axis too (the relative rotation's).
  CalibrationTabled two = pairs(t, 12, rng);
  for (std::size_t i = 0; i < two.size(); ++i) {
    two.stations[i].true_pose.orientation = i % 2 ? Eigen::Quaterniond::Identity() : test::angleAxis(Eigen::Vector3d(0, 0.5, 0));
    two.stations[i].measured = t.y * two.stations[i].true_pose * t.x;
  }
  const HandEyeResult h2 = estimateHandEye(two);
  EXPECT_LT((h2.unobservable_axis - Eigen::Vector3d::UnitY()).norm(), 1e-9) << h2.unobservable_axis.transpose();
  EXPECT_LT(worst(h2, two), 1e-9);
  // With noise, held-out stations miss by the noise, where a rigid registration misses by the
  // lever arm across the axis.
  const Eigen::Vector3d tilted = Eigen::Vector3d(0.3, -0.2, 1).normalized();
  const CalibrationTabled noisy = scara(60, 0.0002, 0.002, tilted), noisy_held = scara(60, 0.0002, 0.002, tilted);
  auto mean_error = [&](const Registrationd& r) {
    double e = 0;
    for (const auto& s : noisy_held.stations) e += (r.toTracker(s.true_pose).position - s.measured.position).norm();
    return e / double(noisy_held.size());
  };
  const HandEyeResult hn = estimateHandEye(noisy);
  EXPECT_LT((hn.unobservable_axis - tilted).norm(), 1e-9);
  const double rigid = mean_error(estimateRegistration(noisy)), hand_eye = mean_error(hn.registration());
  EXPECT_GT(rigid, 0.01) << rigid;
  EXPECT_LT(hand_eye, 0.0006) << hand_eye;
  std::printf("one axis: held-out mean error %.3f mm by hand-eye, %.1f mm by a rigid registration\n", 1e3 * hand_eye, 1e3 * rigid);
}

TEST(HandEye, OutliersAreDownWeightedAndTheStandardDeviationsAreHonest) {
  std::mt19937 rng(3);
  const Truth t = truth(rng);
  CalibrationTabled table = pairs(t, 200, rng, 0.0002, 0.002);  // 0.2 mm, 0.11 deg
  for (int i = 0; i < 20; ++i) table.stations[std::size_t(i * 10)].measured.position += Eigen::Vector3d(0.03, -0.02, 0.05);  // EM jumps
  const HandEyeResult h = estimateHandEye(table);
  const double lever_error = (h.marker_from_sensor.position - t.x.position).norm();
  EXPECT_LT(lever_error, 0.0001) << lever_error;
  int flagged = 0;
  for (int i = 0; i < 20; ++i) flagged += h.downweighted[std::size_t(i * 10)];
  EXPECT_EQ(flagged, 20);
  // Without the jumps: each error within 4 of its standard deviations, and the deviations not
  // wildly pessimistic (the largest error at least a tenth of its deviation on some axis).
  CalibrationTabled clean = pairs(t, 200, rng, 0.0002, 0.002);
  const HandEyeResult c = estimateHandEye(clean);
  Eigen::Matrix<double, 12, 1> err;
  err.segment<3>(0) = logRotation(Eigen::Quaterniond(c.tracker_from_reference.orientation * t.y.orientation.conjugate()));
  err.segment<3>(3) = c.tracker_from_reference.position - t.y.position;
  err.segment<3>(6) = logRotation(Eigen::Quaterniond(c.marker_from_sensor.orientation * t.x.orientation.conjugate()));
  err.segment<3>(9) = c.marker_from_sensor.position - t.x.position;
  double largest_ratio = 0;
  for (int k = 0; k < 12; ++k) {
    ASSERT_TRUE(std::isfinite(c.sd[k]) && c.sd[k] > 0) << k;
    EXPECT_LT(std::abs(err[k]), 4 * c.sd[k] + 1e-12) << "parameter " << k << " error " << err[k] << " sd " << c.sd[k];
    largest_ratio = std::max(largest_ratio, std::abs(err[k]) / c.sd[k]);
  }
  EXPECT_GT(largest_ratio, 0.1);
}

TEST(HandEye, BeatsRigidRegistrationByTheLeverArm) {
  std::mt19937 rng(4);
  const Truth t = truth(rng);
  const CalibrationTabled table = pairs(t, 60, rng, 0.0002, 0.002);
  const CalibrationTabled held = pairs(t, 60, rng, 0.0002, 0.002);
  auto mean_error = [&](const Registrationd& r) {
    double e = 0;
    for (const auto& s : held.stations) e += (r.toTracker(s.true_pose).position - s.measured.position).norm();
    return e / double(held.size());
  };
  const double rigid = mean_error(estimateRegistration(table)), hand_eye = mean_error(estimateHandEye(table).registration());
  EXPECT_GT(rigid, 0.02) << rigid;         // of the order of the 55 mm lever arm
  EXPECT_LT(hand_eye, 0.0006) << hand_eye;  // the noise
}

TEST(HandEye, JointlyWithTheCorrectionItRecoversTheLeverArmUnderDistortion) {
  // A smooth position-dependent distortion on top of Y A X: registration on raw readings is
  // biased; alternating with the order-3 correction removes most of it.
  std::mt19937 rng(5);
  const Truth t = truth(rng);
  CalibrationTabled table = pairs(t, 300, rng);
  auto distort = [](const Eigen::Vector3d& p) {
    return Eigen::Vector3d(0.02 * p.x() * p.y() + 0.01 * p.z() * p.z(), 0.015 * p.x() * p.x() - 0.01 * p.y() * p.z(), 0.02 * p.x() * p.z());
  };
  auto rotate = [](const Eigen::Vector3d& p) { return Eigen::Vector3d(0.1 * p.x() * p.y(), 0.08 * p.z() * p.z(), -0.1 * p.x()); };
  for (auto& s : table.stations) {
    const Eigen::Vector3d p = s.measured.position;
    s.measured.position += 10 * distort(p);
    s.measured.orientation = (expRotation(Eigen::Vector3d(rotate(p))) * s.measured.orientation).normalized();
  }
  const double raw = (estimateHandEye(table).marker_from_sensor.position - t.x.position).norm();
  const JointHandEye j = jointHandEye(table, FitOptions{RotationMode::RotVec});
  const double joint = (j.hand_eye.marker_from_sensor.position - t.x.position).norm();
  EXPECT_LT(joint, 0.2 * raw) << "lever-arm error: raw " << raw << ", joint " << joint;
  EXPECT_LT(j.pass_rms.back(), 0.2 * j.pass_rms.front());
}
