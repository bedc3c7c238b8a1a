// emtc: error statistics of estimated poses against true poses (the seed's Table 2 rows, and more).
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

#include "emtc/calibration_table.hpp"
#include "emtc/rotation.hpp"

namespace emtc {

/// Summary of absolute errors. std is the population standard deviation; p95 interpolates
/// linearly between order statistics at rank 0.95 (n - 1), as numpy.percentile does.
struct Summary {
  double mean = 0, std = 0, min = 0, max = 0, rms = 0, p95 = 0;
};

inline Summary summarise(std::vector<double> v) {
  Summary s;
  if (v.empty()) return s;
  const double n = double(v.size());
  double sum = 0, sum2 = 0;
  for (double x : v) {
    sum += x;
    sum2 += x * x;
  }
  s.mean = sum / n;
  double var = 0;
  for (double x : v) var += (x - s.mean) * (x - s.mean);
  s.std = std::sqrt(var / n);
  s.rms = std::sqrt(sum2 / n);
  std::sort(v.begin(), v.end());
  s.min = v.front();
  s.max = v.back();
  const double rank = 0.95 * (n - 1);
  const std::size_t lo = std::size_t(std::floor(rank));
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  s.p95 = v[lo] + (rank - double(lo)) * (v[hi] - v[lo]);
  return s;
}

/// Absolute errors of one estimate: lengths in the table unit, angles in degrees.
struct PoseError {
  double x = 0, y = 0, z = 0, d = 0;                   ///< |dx|, |dy|, |dz|, distance
  double azimuth = 0, elevation = 0, roll = 0, angle = 0;  ///< |d seed angle|, geodesic angle
};

template <typename Scalar>
PoseError poseError(const Pose<Scalar>& truth, const Pose<Scalar>& estimate, bool orientation) {
  constexpr double kDeg = 180.0 / EIGEN_PI;
  PoseError e;
  const Eigen::Vector3d dp = (estimate.position - truth.position).template cast<double>();
  e.x = std::abs(dp.x());
  e.y = std::abs(dp.y());
  e.z = std::abs(dp.z());
  e.d = dp.norm();
  if (orientation) {
    const Eigen::Quaterniond qt = truth.orientation.template cast<double>();
    const Eigen::Quaterniond qe = estimate.orientation.template cast<double>();
    const Eigen::Vector3d at = seedAnglesFromRotation(qt), ae = seedAnglesFromRotation(qe);
    e.azimuth = std::abs(wrapAngle(at.x() - ae.x())) * kDeg;
    e.elevation = std::abs(wrapAngle(at.y() - ae.y())) * kDeg;
    e.roll = std::abs(wrapAngle(at.z() - ae.z())) * kDeg;
    e.angle = rotationAngle(qt, qe) * kDeg;
  }
  return e;
}

/// Table 2 of the seed, and more: one Summary per error kind over a set of points.
struct ErrorStatistics {
  std::size_t points = 0;
  bool has_orientation = false;
  Summary x, y, z, d, azimuth, elevation, roll, angle;
};

inline ErrorStatistics summarise(const std::vector<PoseError>& errors, bool orientation) {
  ErrorStatistics s;
  s.points = errors.size();
  s.has_orientation = orientation;
  auto column = [&](double PoseError::*field) {
    std::vector<double> v;
    v.reserve(errors.size());
    for (const PoseError& e : errors) v.push_back(e.*field);
    return summarise(std::move(v));
  };
  s.x = column(&PoseError::x);
  s.y = column(&PoseError::y);
  s.z = column(&PoseError::z);
  s.d = column(&PoseError::d);
  if (orientation) {
    s.azimuth = column(&PoseError::azimuth);
    s.elevation = column(&PoseError::elevation);
    s.roll = column(&PoseError::roll);
    s.angle = column(&PoseError::angle);
  }
  return s;
}

}  // namespace emtc
