// Test helpers: deterministic random poses and distortions that are known in closed form.
#pragma once

#include <Eigen/Geometry>
#include <cmath>
#include <random>
#include <vector>

#include "emtc/core/calibration_table.hpp"
#include "emtc/core/random.hpp"

namespace emtc::test {

/// A polynomial of total degree <= order in raw (unnormalised) coordinates, evaluated with
/// std::pow the way the paper writes it; independent of the library's basis and normalisation.
struct RawPolynomial {
  int order = 0;
  std::vector<std::array<int, 3>> powers;
  std::vector<double> coefficients;

  /// Each term is at most `scale` in magnitude where all |coordinates| <= reach.
  RawPolynomial(int order_, double scale, std::mt19937& rng, double reach = 8) : order(order_) {
    std::uniform_real_distribution<double> u(-1, 1);
    for (int p = 0; p <= order; ++p)
      for (int q = 0; p + q <= order; ++q)
        for (int r = 0; p + q + r <= order; ++r) {
          powers.push_back({p, q, r});
          coefficients.push_back(scale * u(rng) / std::pow(reach, p + q + r));
        }
  }
  double operator()(const Eigen::Vector3d& x) const {
    double s = 0;
    for (std::size_t j = 0; j < powers.size(); ++j) {
      s += coefficients[j] * std::pow(x.x(), powers[j][0]) * std::pow(x.y(), powers[j][1]) *
           std::pow(x.z(), powers[j][2]);
    }
    return s;
  }
};

inline Eigen::Vector3d randomPoint(std::mt19937& rng, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  std::uniform_real_distribution<double> u(0, 1);
  return lo + emtc::drawVector3(u, rng).cwiseProduct(hi - lo);
}

inline Eigen::Quaterniond randomRotation(std::mt19937& rng) {
  std::normal_distribution<double> n(0, 1);
  return emtc::drawQuaternion(n, rng).normalized();
}

/// Rotation vector to quaternion via Eigen's AngleAxis (independent of emtc::expRotation).
inline Eigen::Quaterniond angleAxis(const Eigen::Vector3d& w) {
  const double a = w.norm();
  if (a == 0) return Eigen::Quaterniond::Identity();
  return Eigen::Quaterniond(Eigen::AngleAxisd(a, w / a));
}

/// Seed convention straight from Eigen: R = Rz(az) Ry(el) Rx(roll).
inline Eigen::Matrix3d rotationZYX(double az, double el, double roll) {
  return (Eigen::AngleAxisd(az, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(el, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

/// A table in feet over [lo, hi] whose true pose is measured + dp(m) and exp(w(m)) R_meas, at
/// random measured orientations.
template <typename Dp, typename W>
CalibrationTabled poseTable(const Dp& dp, const W& w, int n, std::mt19937& rng, const Eigen::Vector3d& lo = {-4, 2, -4},
                            const Eigen::Vector3d& hi = {4, 8, 4}) {
  CalibrationTabled t;
  t.source = "test.csv";
  t.length_unit = LengthUnit::Foot;
  t.orientation = OrientationColumns::Quaternion;
  for (int i = 0; i < n; ++i) {
    Stationd s;
    s.measured.position = randomPoint(rng, lo, hi);
    s.measured.orientation = randomRotation(rng);
    s.true_pose.position = s.measured.position + dp(s.measured.position);
    s.true_pose.orientation = (angleAxis(w(s.measured.position)) * s.measured.orientation).normalized();
    s.line = i + 2;
    t.stations.push_back(s);
  }
  return t;
}

/// An affine field (zero second differences: the grid's smoothing does not bias it).
struct Affine {
  Eigen::Matrix3d a;
  Eigen::Vector3d c;
  Affine(double scale, std::mt19937& rng) {
    std::uniform_real_distribution<double> u(-1, 1);
    for (int i = 0; i < 9; ++i) a.data()[i] = scale * u(rng) / 8;
    c = scale * emtc::drawVector3(u, rng);
  }
  Eigen::Vector3d operator()(const Eigen::Vector3d& x) const { return a * x + c; }
};

}  // namespace emtc::test
