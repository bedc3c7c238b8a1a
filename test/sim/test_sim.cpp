// The simulator's physics against dipole equations written out here, and the tracker's solver.
#include <gtest/gtest.h>

#include <random>

#include "emtc/core/random.hpp"
#include "emtc/fitting.hpp"
#include "emtc/sim/scenarios.hpp"
#include "test_support.hpp"

using namespace emtc;
using sim::DipoleTrackerd;

namespace {

// Field at p of a magnetic dipole m at q: B = (3 (m.u) u - m) / |r|^3, r = p - q (unit constant 1).
Eigen::Vector3d dipoleField(const Eigen::Vector3d& m, const Eigen::Vector3d& q, const Eigen::Vector3d& p) {
  const Eigen::Vector3d r = p - q;
  const double d = r.norm();
  const Eigen::Vector3d u = r / d;
  return (3 * m.dot(u) * u - m) / (d * d * d);
}

Posed randomPoseInHemisphere(std::mt19937& rng, const Eigen::Vector3d& h, double rmin, double rmax) {
  std::normal_distribution<double> n(0, 1);
  std::uniform_real_distribution<double> u(rmin, rmax);
  Eigen::Vector3d dir = emtc::drawVector3(n, rng);
  dir.normalize();
  if (dir.dot(h) < 0.05) dir = (dir - 2 * dir.dot(h) * h + 0.1 * h).normalized();
  Posed p;
  p.position = u(rng) * dir;
  p.orientation = test::randomRotation(rng);
  return p;
}

}  // namespace

TEST(DipoleTracker, NoMetalNoNoiseGivesThePoseBack) {
  std::mt19937 rng(1);
  for (const Eigen::Vector3d h : {Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(0, -1, 0), Eigen::Vector3d(1, 1, 0).normalized()}) {
    DipoleTrackerd t;
    t.k = 2.5;
    t.hemisphere = h;
    for (int i = 0; i < 200; ++i) {
      const Posed truth = randomPoseInHemisphere(rng, h, 0.2, 12.0);
      const Posed m = t.measure(truth);
      EXPECT_LT((m.position - truth.position).norm(), 1e-12 * truth.position.norm());
      EXPECT_LT(m.orientation.angularDistance(truth.orientation), 1e-12);
    }
  }
}

TEST(DipoleTracker, TheHemisphereResolvesTheSign) {
  // The dipole field is the same at p and -p: the tracker reports the one in its hemisphere.
  DipoleTrackerd t;
  t.hemisphere = Eigen::Vector3d::UnitZ();
  Posed below;
  below.position = {0.3, -0.2, -1.0};
  below.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 2, 3).normalized()));
  const Posed m = t.measure(below);
  EXPECT_LT((m.position + below.position).norm(), 1e-12);       // mirrored into z > 0
  EXPECT_LT(m.orientation.angularDistance(below.orientation), 1e-12);  // orientation unaffected
  t.hemisphere = -Eigen::Vector3d::UnitZ();
  EXPECT_LT((t.measure(below).position - below.position).norm(), 1e-12);
}

TEST(DipoleTracker, CouplingMatchesTheDipoleEquations) {
  // Transmitter coil j is a unit dipole k e_j at the origin; an induced dipole at q carries
  // chi B_j(q); a permeable plane n.x = c mirrors the transmitter with moments -s P e_j.
  std::mt19937 rng(2);
  DipoleTrackerd t;
  t.k = 1.7;
  sim::InducedDipole<double> d;
  d.position = {2.0, -1.0, 3.0};
  d.polarisability << 0.9, 0.1, 0.0, 0.1, 0.5, -0.2, 0.0, -0.2, 0.7;
  t.metal.dipoles.push_back(d);
  sim::ImagePlane<double> plane;
  plane.normal = Eigen::Vector3d(0.2, 0.3, -1.0).normalized();
  plane.offset = 1.5;
  plane.strength = 0.6;
  t.metal.planes.push_back(plane);
  sim::ImagePlane<double> eddy = plane;
  eddy.normal = Eigen::Vector3d::UnitX();
  eddy.offset = -4.0;
  eddy.strength = 0.3;
  eddy.material = sim::ImagePlane<double>::Material::Conductive;
  t.metal.planes.push_back(eddy);
  for (int i = 0; i < 50; ++i) {
    const Eigen::Vector3d p = test::randomPoint(rng, {-3, -3, -1}, {3, 3, 1});
    Eigen::Matrix3d want;
    for (int j = 0; j < 3; ++j) {
      const Eigen::Vector3d m = t.k * Eigen::Vector3d::Unit(j);
      Eigen::Vector3d b = dipoleField(m, Eigen::Vector3d::Zero(), p);
      b += dipoleField(d.polarisability * dipoleField(m, Eigen::Vector3d::Zero(), d.position), d.position, p);
      for (const auto* pl : {&plane, &eddy}) {
        const Eigen::Vector3d n = pl->normal;
        const Eigen::Vector3d mirrored = m - 2 * m.dot(n) * n;
        const double sign = pl->material == sim::ImagePlane<double>::Material::Permeable ? -1 : 1;
        b += dipoleField(sign * pl->strength * mirrored, 2 * pl->offset * n, p);
      }
      want.col(j) = b;
    }
    EXPECT_LT((t.coupling(p) - want).norm(), 1e-12 * want.norm());
  }
}

TEST(DipoleTracker, ADistortersEffectFallsOffAsTheDipoleLaw) {
  // The change a distorter makes to the signal falls as 1/distance^3 from it.
  DipoleTrackerd clean, dirty;
  const Eigen::Vector3d q(1.0, 1.0, 4.0);
  dirty.metal.dipoles.push_back({q, 0.5 * Eigen::Matrix3d::Identity()});
  const Eigen::Quaterniond r(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitY()));
  const Eigen::Vector3d dir = Eigen::Vector3d(-0.3, -0.2, -1.0).normalized();
  for (double d : {0.5, 1.0, 1.5}) {
    auto delta = [&](double dist) {
      const Eigen::Vector3d p = q + dist * dir;
      return (dirty.signal(p, r) - clean.signal(p, r)).norm();
    };
    EXPECT_NEAR(delta(d) / delta(2 * d), 8.0, 1e-9);
  }
  // And the position error it causes shrinks with it.
  Posed near, far;
  near.position = q + 0.8 * dir;
  far.position = q + 2.4 * dir;
  const double e_near = (dirty.measure(near).position - near.position).norm();
  const double e_far = (dirty.measure(far).position - far.position).norm();
  EXPECT_GT(e_near, 5 * e_far);
}

TEST(DipoleTracker, NewtonsPolarIterationIsTheSvdsNearestRotationAndRefusesAReflection) {
  // The fast solve's nearest rotation (X <- (X + X^-T)/2) against U V^T of an SVD, on matrices
  // from a rotation times a symmetric positive stretch with condition up to 1e3.
  std::mt19937 rng(7);
  std::normal_distribution<double> n(0, 1);
  std::uniform_real_distribution<double> logc(0, 3);
  for (int i = 0; i < 500; ++i) {
    const Eigen::Matrix3d r = emtc::drawQuaternion(n, rng).normalized().toRotationMatrix();
    const Eigen::Matrix3d q = emtc::drawQuaternion(n, rng).normalized().toRotationMatrix();
    const Eigen::Vector3d stretch(1.0, std::pow(10.0, logc(rng) / 2), std::pow(10.0, logc(rng)));
    const Eigen::Matrix3d a = 0.01 * r * q * stretch.asDiagonal() * q.transpose();
    Eigen::Matrix3d polar;
    ASSERT_TRUE(DipoleTrackerd::polarByNewton(a, &polar)) << a;
    Eigen::JacobiSVD<Eigen::Matrix3d> svd(a, Eigen::ComputeFullU | Eigen::ComputeFullV);
    const Eigen::Matrix3d nearest = svd.matrixU() * svd.matrixV().transpose();
    EXPECT_LT((polar - nearest).cwiseAbs().maxCoeff(), 1e-12) << a;
    EXPECT_LT((polar - r).cwiseAbs().maxCoeff(), 1e-12);  // the rotation the matrix was made from
  }
  // det <= 0: the nearest rotation is not the polar factor, so the solve must take the SVD.
  Eigen::Matrix3d polar = Eigen::Matrix3d::Zero();
  EXPECT_FALSE(DipoleTrackerd::polarByNewton(Eigen::Vector3d(1, 2, -3).asDiagonal().toDenseMatrix(), &polar));
  EXPECT_FALSE(DipoleTrackerd::polarByNewton(Eigen::Vector3d(1, 2, 0).asDiagonal().toDenseMatrix(), &polar));
  EXPECT_TRUE(polar.isZero());  // untouched when refused
}

TEST(DipoleTracker, TheFastSolveReportsTheExactSolvesPoseTo1e12) {
  DipoleTrackerd exact;
  exact.k = 2.5;
  exact.metal.dipoles.push_back({Eigen::Vector3d(0.8, -0.5, 1.5), 0.4 * Eigen::Matrix3d::Identity()});
  exact.metal.planes.push_back({Eigen::Vector3d::UnitZ(), -1.2, 0.15, sim::ImagePlane<double>::Material::Conductive});
  DipoleTrackerd fast = exact;
  fast.fast_solve = true;
  std::mt19937 rng(8);
  for (int i = 0; i < 500; ++i) {
    const Posed truth = randomPoseInHemisphere(rng, Eigen::Vector3d::UnitZ(), 0.3, 4.0);
    const Posed a = exact.measure(truth), b = fast.measure(truth);
    EXPECT_LT((a.position - b.position).norm(), 1e-12 * std::max(1.0, a.position.norm()));
    EXPECT_LT(a.orientation.angularDistance(b.orientation), 1e-12);
  }
}

TEST(DipoleTracker, NoiseGivesTheExpectedRangeJitter) {
  // For noise sigma on each element of S, the range jitter is sigma r^4 / (3 sqrt(6) k).
  DipoleTrackerd t;
  t.k = 1;
  t.hemisphere = Eigen::Vector3d::UnitZ();
  t.signal_noise = 1e-5;
  std::mt19937 rng(3);
  for (double r : {2.0, 4.0}) {
    Posed truth;
    truth.position = r * Eigen::Vector3d(0.3, 0.4, 0.866).normalized();
    truth.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(1.0, Eigen::Vector3d(1, 0, 1).normalized()));
    const int n = 20000;
    double sum = 0, sum2 = 0;
    for (int i = 0; i < n; ++i) {
      const double range = t.measure(truth, rng).position.norm();
      sum += range;
      sum2 += range * range;
    }
    const double mean = sum / n, sd = std::sqrt(sum2 / n - mean * mean);
    const double expected = t.signal_noise * std::pow(r, 4) / (3 * std::sqrt(6.0) * t.k);
    EXPECT_NEAR(sd / expected, 1.0, 0.03) << "r " << r;
    EXPECT_NEAR(mean, r, 5 * expected / std::sqrt(double(n)) + 1e-3 * expected);
  }
}

TEST(DipoleTracker, OrientationErrorSitsOnTheTransmitterSide) {
  // R_meas = polar(G^T) R_true with G = F F0^-1: the error rotation R_meas R_true^T is the same
  // however the sensor is turned, which is what the rotvec model assumes.
  const sim::Scenario sc = sim::caveScene();
  std::mt19937 rng(4);
  for (int i = 0; i < 20; ++i) {
    const Eigen::Vector3d at = test::randomPoint(rng, {-4, 2, -4}, {4, 7, 4});  // (before the rotation: core/random.hpp)
    Posed a = sc.toTransmitter(Posed(test::randomRotation(rng), at));
    Posed b = a;
    b.orientation = test::randomRotation(rng);
    const Eigen::Quaterniond ea = sc.tracker.measure(a).orientation * a.orientation.conjugate();
    const Eigen::Quaterniond eb = sc.tracker.measure(b).orientation * b.orientation.conjugate();
    EXPECT_LT(ea.angularDistance(eb), 1e-6);  // limited by the position estimate's own error
    EXPECT_GT(ea.angularDistance(Eigen::Quaterniond::Identity()), 1e-3);  // and there is an error
  }
}

TEST(Scenarios, CaveIsOfThePapersMagnitude) {
  const sim::Scenario sc = sim::makeScenario("cave", 1);
  std::mt19937 cal_rng(3), val_rng(4);
  const auto cal = sim::recordTable(sc, sc.calibration, cal_rng, true, "cave_calibration");
  const auto val = sim::recordTable(sc, sc.validation, val_rng, true, "cave_validation");
  EXPECT_EQ(sc.calibration.size(), 100u);
  EXPECT_NEAR(double(cal.size()), 88.0, 2.0);  // the seed dropped 12 out-of-range stations
  EXPECT_EQ(val.size(), 64u);
  const ErrorStatistics before = uncorrectedStatistics(val);
  // The paper's Table 2, non-fitted: mean |dd| 0.421 ft, max 1.563 ft, max elevation 13.7 deg.
  EXPECT_GT(before.d.mean, 0.3);
  EXPECT_LT(before.d.mean, 0.55);
  EXPECT_GT(before.d.max, 1.0);
  EXPECT_LT(before.d.max, 2.0);
  EXPECT_GT(before.elevation.max, 7.0);
  EXPECT_LT(before.elevation.max, 20.0);
  // An order-3 fit helps, as in the paper (0.194 ft mean after).
  const ErrorStatistics after = correctedStatistics(fitPolynomial(cal, {3}, {RotationMode::Euler}).calibration, val);
  EXPECT_LT(after.d.mean, 0.6 * before.d.mean);
}

TEST(Scenarios, UnknownScenarioIsNamed) {
  try {
    sim::makeScenario("moon", 1);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "unknown scenario 'moon' (cave, aurora, random-orientation, dense, random)");
  }
}
