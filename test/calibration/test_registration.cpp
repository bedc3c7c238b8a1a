// Rigid registration of a reference frame: recovered exactly, and a distorted table recorded in
// another frame corrected exactly in the tracker frame.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "emtc/fitting.hpp"
#include "test_support.hpp"

using namespace emtc;
using test::RawPolynomial;

namespace {

const Eigen::Vector3d kLo(-4, 2, -4), kHi(4, 8, 4);

}  // namespace

TEST(Registration, RecoversTheRigidTransformAndTheSensorOffset) {
  std::mt19937 rng(9);
  Registrationd truth;
  truth.rotation = test::randomRotation(rng);
  truth.translation = Eigen::Vector3d(1.5, -2, 0.25);
  truth.sensor_offset = test::angleAxis(Eigen::Vector3d(0.1, -0.2, 0.05));
  // Reference-frame poses; the tracker (undistorted) reports them in its own frame.
  CalibrationTabled t;
  t.source = "robot.csv";
  t.orientation = OrientationColumns::Quaternion;
  for (int i = 0; i < 30; ++i) {
    Stationd s;
    s.true_pose.position = test::randomPoint(rng, kLo, kHi);
    s.true_pose.orientation = test::randomRotation(rng);
    s.measured = truth.toTracker(s.true_pose);
    t.stations.push_back(s);
  }
  const Registrationd r = estimateRegistration(t);
  EXPECT_LT(rotationAngle(r.rotation, truth.rotation), 1e-9);
  EXPECT_LT((r.translation - truth.translation).norm(), 1e-9);
  EXPECT_LT(rotationAngle(r.sensor_offset, truth.sensor_offset), 1e-9);
  // Collinear stations are refused by name.
  CalibrationTabled line = t;
  for (std::size_t i = 0; i < line.size(); ++i) line.stations[i].true_pose.position = Eigen::Vector3d(double(i), 0, 0);
  EXPECT_THROW(estimateRegistration(line), FitError);
}

TEST(Registration, ADistortedTableInAnotherFrameIsCorrectedExactlyInTheTrackerFrame) {
  std::mt19937 rng(10);
  const RawPolynomial px(2, 0.3, rng), py(2, 0.3, rng), pz(2, 0.3, rng);
  const test::Affine w(0.05, rng);
  Registrationd frame;
  frame.rotation = test::randomRotation(rng);
  frame.translation = Eigen::Vector3d(-3, 1, 2);
  frame.sensor_offset = test::angleAxis(Eigen::Vector3d(0.3, 0, -0.1));
  // The tracker frame's truth p, R; the tracker reports p - d(p) with a polynomial d, and
  // exp(-w) R; the table holds the reference frame's pose.
  CalibrationTabled t;
  t.source = "robot.csv";
  t.orientation = OrientationColumns::Quaternion;
  for (int i = 0; i < 120; ++i) {
    Stationd s;
    s.measured.position = test::randomPoint(rng, kLo, kHi);
    s.measured.orientation = test::randomRotation(rng);
    const Eigen::Vector3d m = s.measured.position;
    Posed tracker_truth;
    tracker_truth.position = m + Eigen::Vector3d(px(m), py(m), pz(m));
    tracker_truth.orientation = test::angleAxis(w(m)) * s.measured.orientation;
    // reference pose = T^-1 tracker_truth S^-1
    s.true_pose.position = frame.rotation.conjugate() * (tracker_truth.position - frame.translation);
    s.true_pose.orientation = frame.rotation.conjugate() * tracker_truth.orientation * frame.sensor_offset.conjugate();
    t.stations.push_back(s);
  }
  const Registrationd r = estimateRegistration(t);
  const CalibrationTabled registered = registeredTable(t, r);
  const Calibrationd cal = fitPolynomial(registered, {2}, {RotationMode::RotVec}).calibration;
  // Whatever rigid part of the distortion Umeyama took, an order-2 correction absorbs the rest:
  // corrected readings equal the registered truth exactly.
  for (const auto& s : registered.stations) {
    EXPECT_LT((cal.correct(s.measured).position - s.true_pose.position).norm(), 1e-9);
  }
  // The orientation: exact up to the sensor offset's estimate, which the correction's left error
  // rotation cannot absorb; small here.
  double worst = 0;
  for (const auto& s : registered.stations) worst = std::max(worst, rotationAngle(cal.correct(s.measured).orientation, s.true_pose.orientation));
  EXPECT_LT(worst, 0.05);
}
