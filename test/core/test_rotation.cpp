#include <gtest/gtest.h>

#include <random>

#include "emtc/core/random.hpp"
#include "emtc/core/rotation.hpp"
#include "test_support.hpp"

using namespace emtc;

TEST(SeedMatrix, IsTheTransposeOfRzRyRx) {
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> a(-3, 3), e(-1.5, 1.5);
  for (int i = 0; i < 100; ++i) {
    const double az = a(rng), el = e(rng), roll = a(rng);
    const Eigen::Matrix3d m = paperMatrix(az, el, roll);
    EXPECT_TRUE(m.isApprox(test::rotationZYX(az, el, roll).transpose(), 1e-14));
    const Eigen::Vector3d back = anglesFromPaperMatrix(m);
    EXPECT_NEAR(back.x(), az, 1e-12);
    EXPECT_NEAR(back.y(), el, 1e-12);
    EXPECT_NEAR(back.z(), roll, 1e-12);
    const Eigen::Vector3d via_q = paperAnglesFromRotation(rotationFromPaperAngles(az, el, roll));
    EXPECT_NEAR(via_q.x(), az, 1e-12);
    EXPECT_NEAR(via_q.y(), el, 1e-12);
    EXPECT_NEAR(via_q.z(), roll, 1e-12);
  }
}

TEST(SeedMatrix, HandWorkedComposition) {
  // M(0, 0, 90 deg) M(90 deg, 0, 0): rows (0,1,0), (0,0,1), (1,0,0) by hand, so the paper's
  // extraction gives azimuth atan(1/0) = 90, elevation -asin(0) = 0, roll atan(1/0) = 90 deg.
  const double h = EIGEN_PI / 2;
  const Eigen::Matrix3d m = paperMatrix(0.0, 0.0, h) * paperMatrix(h, 0.0, 0.0);
  Eigen::Matrix3d hand;
  hand << 0, 1, 0, 0, 0, 1, 1, 0, 0;
  EXPECT_TRUE(m.isApprox(hand, 1e-15)) << m;
  const Eigen::Vector3d a = anglesFromPaperMatrix(m);
  EXPECT_NEAR(a.x(), h, 1e-15);
  EXPECT_NEAR(a.y(), 0, 1e-15);
  EXPECT_NEAR(a.z(), h, 1e-15);
}

TEST(RotationVector, ExpAndLogAgreeWithAngleAxis) {
  std::mt19937 rng(2);
  std::normal_distribution<double> n(0, 1);
  for (double scale : {1e-9, 1e-5, 1e-3, 0.5, 2.0, 3.1}) {
    for (int i = 0; i < 50; ++i) {
      Eigen::Vector3d w = emtc::drawVector3(n, rng);
      w *= scale / w.norm();
      const Eigen::Quaterniond q = expRotation(w);
      EXPECT_NEAR(q.norm(), 1.0, 1e-15);
      EXPECT_LT(q.angularDistance(test::angleAxis(w)), 1e-15 + 1e-15 * scale);
      EXPECT_LT((logRotation(q) - w).norm(), 1e-14 * std::max(1.0, scale));
      EXPECT_LT((logRotation(Eigen::Quaterniond(-q.coeffs())) - w).norm(), 1e-14 * std::max(1.0, scale));
    }
  }
  EXPECT_EQ(logRotation(Eigen::Quaterniond::Identity()).norm(), 0.0);
}

TEST(RotationVector, ExpIsFiniteAndUnitForEveryFiniteVectorEvenWhereItsSquareOverflows) {
  // Found by fuzz_calibration_yaml in session 34: a calibration normalised far from its volume
  // corrected to a rotation vector near 1e203, whose squared norm is inf (a NaN quaternion).
  for (const Eigen::Vector3d& w : {Eigen::Vector3d(-5.3e203, 4.4e203, -1.8e203), Eigen::Vector3d(1.7e308, -1.7e308, 1e308),
                                   Eigen::Vector3d(1e160, 0, 0), Eigen::Vector3d(0, 0, 2e154)}) {
    const Eigen::Quaterniond q = expRotation(w);
    ASSERT_TRUE(q.coeffs().allFinite()) << w.transpose();
    EXPECT_NEAR(q.norm(), 1.0, 1e-15) << w.transpose();
    // The axis is w's direction: the vector part is parallel to w (the angle itself is |w| mod 4 pi).
    if (q.vec().norm() > 1e-6) EXPECT_NEAR(std::abs(q.vec().normalized().dot((w / w.cwiseAbs().maxCoeff()).normalized())), 1.0, 1e-12);
  }
  const Eigen::Quaternionf qf = expRotation(Eigen::Vector3f(3e19f, -2e19f, 1e19f));  // float overflows at 1.8e19
  ASSERT_TRUE(qf.coeffs().allFinite());
  EXPECT_NEAR(qf.norm(), 1.0f, 1e-6f);
  // Below the overflow the result is bit for bit what sqrt of the square gives.
  const Eigen::Vector3d w(1e100, -2e100, 3e100);
  const double theta = std::sqrt(w.squaredNorm());
  EXPECT_EQ(expRotation(w).w(), std::cos(theta / 2));
}

TEST(WrapAngle, IntoMinusPiPi) {
  EXPECT_NEAR(wrapAngle(3 * EIGEN_PI / 2), -EIGEN_PI / 2, 1e-15);
  EXPECT_NEAR(wrapAngle(-3 * EIGEN_PI / 2), EIGEN_PI / 2, 1e-15);
  EXPECT_DOUBLE_EQ(wrapAngle(-EIGEN_PI), EIGEN_PI);
  EXPECT_DOUBLE_EQ(wrapAngle(0.25), 0.25);
}
