// The calibrated volume: convex hull facets, inside/outside with margin, the nearest point inside.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <thread>

#include "emtc/calibration/volume.hpp"
#include "emtc/numerics/convex_hull.hpp"
#include "test_support.hpp"

using namespace emtc;
using test::RawPolynomial;

namespace {

const Eigen::Vector3d kLo(-4, 2, -4), kHi(4, 8, 4);

}  // namespace

TEST(Volume, ConvexHullOfACubeIsTheCubeAndHoldsEveryStation) {
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j)
      for (int k = 0; k < 4; ++k) pts.emplace_back(i, j, k);  // a grid: many coplanar points
  const auto planes = convexHullPlanes(pts);
  EXPECT_EQ(planes.size(), 6u);
  for (const auto& p : planes) {
    EXPECT_NEAR(p.head<3>().cwiseAbs().maxCoeff(), 1.0, 1e-12);
    EXPECT_TRUE(std::abs(p[3] - 3) < 1e-12 || std::abs(p[3]) < 1e-12) << p.transpose();
  }
  // Random points: every point inside, hull vertices on it, points beyond a facet outside.
  std::mt19937 rng(7);
  std::vector<Eigen::Vector3d> cloud;
  for (int i = 0; i < 500; ++i) cloud.push_back(test::randomPoint(rng, kLo, kHi));
  CalibratedVolume<double> v;
  for (const auto& p : cloud) v.box.extend(p);
  v.hull = convexHullPlanes(cloud);
  v.hull_center = v.box.center();
  ASSERT_GE(v.hull.size(), 4u);
  for (const auto& p : cloud) {
    for (const auto& h : v.hull) EXPECT_LE(h.head<3>().dot(p), h[3] + 1e-9);
  }
  for (const auto& h : v.hull) {
    int on = 0;
    for (const auto& p : cloud) on += std::abs(h.head<3>().dot(p) - h[3]) < 1e-9 ? 1 : 0;
    EXPECT_GE(on, 3);  // a facet is spanned by stations
    // A point just beyond a facet's centre of stations is outside, and nearestInside is inside.
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (const auto& p : cloud)
      if (std::abs(h.head<3>().dot(p) - h[3]) < 1e-9) c += p / on;
    const Eigen::Vector3d out = c + 0.01 * h.head<3>();
    EXPECT_FALSE(v.contains(out));
    const Eigen::Vector3d in = v.nearestInside(out);
    EXPECT_TRUE(v.contains(in + 1e-9 * (v.hull_center - in)));
    v.margin = 0.02;
    EXPECT_TRUE(v.contains(out));  // within the margin
    v.margin = 0;
  }
  // Points in a plane have no hull: the volume is the box alone.
  std::vector<Eigen::Vector3d> flat;
  for (int i = 0; i < 20; ++i) flat.emplace_back(i, i * i % 7, 0);
  EXPECT_TRUE(convexHullPlanes(flat).empty());
}

// finish() adds a shortcut (a ball about hull_center inside every facet); contains() must give
// exactly what the facet-by-facet test gives, for unit normals and for a file's scaled ones.
TEST(Volume, TheInscribedBallShortcutGivesWhatEveryFacetGives) {
  std::mt19937 rng(11);
  std::vector<Eigen::Vector3d> cloud;
  for (int i = 0; i < 500; ++i) cloud.push_back(test::randomPoint(rng, kLo, kHi));
  for (double scale : {1.0, 3.5}) {
    CalibratedVolume<double> v;
    for (const auto& p : cloud) v.box.extend(p);
    v.hull = convexHullPlanes(cloud);
    for (auto& h : v.hull) h *= scale;  // n . p <= d scaled: the same facet
    v.hull_center = v.box.center();
    CalibratedVolume<double> facets_only = v;  // never finished: no ball
    v.finish();
    ASSERT_GT(v.inner_radius2, 0.5);  // a ball of at least 0.7 in a 8 x 6 x 8 box of 500 points
    EXPECT_LT(v.inner_radius2, 9.0);  // and inside the box's half height, 3
    int inside = 0, in_ball = 0;
    for (int i = 0; i < 20000; ++i) {
      const Eigen::Vector3d p = test::randomPoint(rng, kLo - Eigen::Vector3d::Constant(0.5), kHi + Eigen::Vector3d::Constant(0.5));
      const bool expected = facets_only.contains(p);
      ASSERT_EQ(v.contains(p), expected) << p.transpose();
      inside += expected;
      in_ball += (p - v.hull_center).squaredNorm() <= v.inner_radius2;
    }
    EXPECT_GT(in_ball, 1000);  // the shortcut is taken, and all of those were inside
    EXPECT_GT(inside, in_ball);
  }
  // A hull centre outside a facet (a hand-edited file): no ball, every facet tested.
  CalibratedVolume<double> v;
  v.box = Eigen::AlignedBox3d(kLo, kHi);
  v.hull = {Eigen::Vector4d(1, 0, 0, -1)};  // x <= -1
  v.hull_center = Eigen::Vector3d(0, 5, 0);
  v.finish();
  EXPECT_LT(v.inner_radius2, 0);
  EXPECT_FALSE(v.contains(Eigen::Vector3d(0, 5, 0)));
  EXPECT_TRUE(v.contains(Eigen::Vector3d(-2, 5, 0)));
}

// The hull cache that selection shares over its candidates' fold fits: each distinct point set's
// hull is made once, is exactly convexHullPlanes' for those points, and a point set that differs
// in one coordinate's last bit, in order or in count is another set, with its own hull.
TEST(Volume, TheHullCacheGivesEachPointSetExactlyItsOwnHullAndMakesItOnce) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<Eigen::Vector3d> a(300);
  for (auto& p : a) p = Eigen::Vector3d(u(rng), u(rng), u(rng));
  std::vector<Eigen::Vector3d> nudged = a, reordered = a, fewer(a.begin(), a.end() - 1);
  nudged[17].x() = std::nextafter(nudged[17].x(), 2.0);
  std::swap(reordered[0], reordered[1]);
  // A point moved out: its hull differs from a's, so a stale hit would show.
  std::vector<Eigen::Vector3d> moved = a;
  moved[5] = Eigen::Vector3d(3, 0, 0);
  HullCache cache;
  std::vector<std::vector<Eigen::Vector4d>> got(8);
  std::vector<std::thread> threads;
  for (int t = 0; t < 8; ++t) threads.emplace_back([&, t] { got[std::size_t(t)] = cache.planes(a); });
  for (auto& t : threads) t.join();
  const std::vector<Eigen::Vector4d> want = convexHullPlanes(a);
  ASSERT_FALSE(want.empty());
  for (const auto& g : got) EXPECT_EQ(g, want);
  EXPECT_EQ(cache.size(), 1u);
  for (const auto* other : {&nudged, &reordered, &fewer, &moved}) EXPECT_EQ(cache.planes(*other), convexHullPlanes(*other));
  EXPECT_EQ(cache.size(), 5u);
  EXPECT_NE(cache.planes(moved), want);
  EXPECT_EQ(cache.planes(a), want);
  EXPECT_EQ(cache.size(), 5u);
}
