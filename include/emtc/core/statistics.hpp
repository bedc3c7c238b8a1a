// emtc: error statistics of estimated poses against true poses (the paper's Table 2 rows, and more).
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

#include "emtc/core/calibration_table.hpp"
#include "emtc/core/parallel.hpp"
#include "emtc/core/rotation.hpp"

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
  const auto [lo_it, hi_it] = std::minmax_element(v.begin(), v.end());
  s.min = *lo_it;
  s.max = *hi_it;
  // p95 from two order statistics: nth_element keeps this O(n) for million-station tables.
  const double rank = 0.95 * (n - 1);
  const std::size_t lo = std::size_t(std::floor(rank));
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  std::nth_element(v.begin(), v.begin() + long(lo), v.end());
  const double v_lo = v[lo];
  const double v_hi = hi == lo ? v_lo : *std::min_element(v.begin() + long(lo) + 1, v.end());
  s.p95 = v_lo + (rank - double(lo)) * (v_hi - v_lo);
  return s;
}

/// Absolute errors of one estimate: lengths in the table unit, angles in degrees.
struct PoseError {
  double x = 0, y = 0, z = 0, d = 0;                   ///< |dx|, |dy|, |dz|, distance
  double azimuth = 0, elevation = 0, roll = 0, angle = 0;  ///< |d paper angle|, geodesic angle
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
    const Eigen::Vector3d at = paperAnglesFromRotation(qt), ae = paperAnglesFromRotation(qe);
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

/// Statistics of n estimates against their truths, `pair(i)` giving (truth, estimate) of point i.
/// Errors go straight into one column per kind (no copies of the poses), filled and summarised
/// on all cores for large n.
template <typename PairOf>
ErrorStatistics errorStatistics(std::size_t n, bool orientation, PairOf&& pair) {
  ErrorStatistics s;
  s.points = n;
  s.has_orientation = orientation;
  std::vector<std::pair<Summary*, double PoseError::*>> kinds{
      {&s.x, &PoseError::x}, {&s.y, &PoseError::y}, {&s.z, &PoseError::z}, {&s.d, &PoseError::d}};
  if (orientation) {
    kinds.insert(kinds.end(), {{&s.azimuth, &PoseError::azimuth}, {&s.elevation, &PoseError::elevation},
                               {&s.roll, &PoseError::roll}, {&s.angle, &PoseError::angle}});
  }
  std::vector<std::vector<double>> columns(kinds.size(), std::vector<double>(n));
  auto fill = [&](std::size_t task) {
    const std::size_t end = std::min(n, (task + 1) * kRowsPerTask);
    for (std::size_t i = task * kRowsPerTask; i < end; ++i) {
      const auto [truth, estimate] = pair(i);
      const PoseError e = poseError(truth, estimate, orientation);
      for (std::size_t c = 0; c < kinds.size(); ++c) columns[c][i] = e.*kinds[c].second;
    }
  };
  auto summariseColumn = [&](std::size_t c) { *kinds[c].first = summarise(std::move(columns[c])); };
  if (n >= kRowsPerTask) {
    parallelFor(taskCount(n), fill);
    parallelFor(kinds.size(), summariseColumn);
  } else {
    fill(0);
    for (std::size_t c = 0; c < kinds.size(); ++c) summariseColumn(c);
  }
  return s;
}

}  // namespace emtc
