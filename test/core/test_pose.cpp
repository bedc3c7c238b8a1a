// The pose algebra every layer uses, against Eigen's Isometry3d as an independent oracle.
#include <gtest/gtest.h>

#include <random>

#include "emtc/core/pose.hpp"
#include "test_support.hpp"

using namespace emtc;

namespace {
Eigen::Isometry3d iso(const Posed& p) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = p.orientation.toRotationMatrix();
  t.translation() = p.position;
  return t;
}
Posed randomPose(std::mt19937& rng) {
  const Eigen::Vector3d at = test::randomPoint(rng, {-3, -3, -3}, {3, 3, 3});  // (before the rotation: core/random.hpp)
  return Posed(test::randomRotation(rng), at);
}
}  // namespace

TEST(Pose, ComposesInvertsAndActsAsIsometries) {
  std::mt19937 rng(1);
  for (int i = 0; i < 100; ++i) {
    const Posed a = randomPose(rng), b = randomPose(rng);
    const Eigen::Vector3d v = test::randomPoint(rng, {-1, -1, -1}, {1, 1, 1});
    EXPECT_LT((iso(a * b).matrix() - (iso(a) * iso(b)).matrix()).norm(), 1e-12);
    EXPECT_LT((iso(a.inverse()).matrix() - iso(a).inverse().matrix()).norm(), 1e-12);
    EXPECT_LT((iso(a.inverseTimes(b)).matrix() - (iso(a).inverse() * iso(b)).matrix()).norm(), 1e-12);
    EXPECT_LT((a.act(v) - iso(a) * v).norm(), 1e-12);
    const Posed one = a * a.inverse();
    EXPECT_LT(one.position.norm(), 1e-12);
    EXPECT_LT(one.orientation.angularDistance(Eigen::Quaterniond::Identity()), 1e-12);
    EXPECT_LT((a.cast<float>().cast<double>().position - a.position).norm(), 1e-5);
  }
}
