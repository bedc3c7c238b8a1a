// emtc: an estimate of how wrong a corrected pose is at a place, from the calibration's own
// cross-validated errors there. An estimate, not a guarantee: isotropic, and only as good as the
// held-out stations around a place are typical of it.
//
//   sigma(p)^2 = sum_k w_k e_k^2 / sum_k w_k   over the 4 stations nearest p, w_k = 1 / (d_k^2 + (s/4)^2)
//   sigma(p)  *= sqrt((1 + (d_near / s)^2) / 2);  sigma(p) += gradient * d_outside
//
// e_k is station k's held-out error (the model fitted without it, by cross-validation over
// stations), so the estimate is local: small among well-fitted stations, large at the edge of
// the volume where held-out stations were extrapolated. s is the station spacing: a held-out
// station is about one spacing from the stations its fold was fitted to, so at d_near = s the
// estimate is the neighbours' held-out error, next to a station 1/sqrt(2) of it, and in a sparse
// region it grows linearly. d_outside is how far p lies outside the calibrated volume, where
// under `clamp` the correction is that of the volume's edge and the error grows as fast as the
// distortion changes: the table's own gradient (the median over stations of the change of the
// measured distortion to the nearest station, per unit of distance). Lengths in the
// calibration's unit, angles in radians.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "emtc/calibration/volume.hpp"
#include "emtc/core/calibration_table.hpp"

namespace emtc {

struct ErrorModel {
  double position_rms = std::numeric_limits<double>::quiet_NaN();  ///< held-out rms |corrected - true|, unit
  double rotation_rms = std::numeric_limits<double>::quiet_NaN();  ///< held-out rms rotation error, rad (NaN: none)
  double spacing = std::numeric_limits<double>::quiet_NaN();       ///< median distance station to nearest station, unit
  double position_gradient = 0;  ///< unit of position error per unit outside the volume
  double rotation_gradient = 0;  ///< rad per unit outside the volume
  std::vector<Eigen::Vector3d> stations;  ///< measured station positions (unit, tracker frame)
  /// Each station's held-out position error (unit) and rotation error (rad; empty without
  /// orientation), parallel to `stations`; empty: position_rms and rotation_rms everywhere.
  std::vector<double> station_position_error, station_rotation_error;
  std::string source;                     ///< where the errors came from, e.g. "5-fold cross-validation"

  bool valid() const {
    return std::isfinite(position_rms) && position_rms >= 0 && std::isfinite(spacing) && spacing > 0 && !stations.empty() &&
           (station_position_error.empty() || station_position_error.size() == stations.size()) &&
           (station_rotation_error.empty() || station_rotation_error.size() == stations.size());
  }

  /// One standard deviation of the position error (unit) and of the rotation error (rad, NaN
  /// without orientation) of a reading corrected at measured position p. O(stations), no heap.
  std::pair<double, double> sigmaAt(const Eigen::Vector3d& p, const CalibratedVolume<double>& volume) const {
    constexpr int kNear = 4;
    std::array<double, kNear> d2;
    std::array<std::size_t, kNear> at;
    d2.fill(std::numeric_limits<double>::infinity());
    at.fill(0);
    for (std::size_t i = 0; i < stations.size(); ++i) {  // the kNear nearest, by insertion
      double d = (stations[i] - p).squaredNorm();
      std::size_t k = i;
      for (int j = 0; j < kNear; ++j) {
        if (d < d2[std::size_t(j)]) std::swap(d, d2[std::size_t(j)]), std::swap(k, at[std::size_t(j)]);
      }
    }
    double ep = position_rms, er = rotation_rms;
    if (!station_position_error.empty()) {
      double w_sum = 0, p2 = 0, r2 = 0;
      const double soft = spacing * spacing / 16;
      for (int j = 0; j < kNear && std::isfinite(d2[std::size_t(j)]); ++j) {
        const double w = 1 / (d2[std::size_t(j)] + soft);
        const std::size_t i = at[std::size_t(j)];
        w_sum += w;
        p2 += w * station_position_error[i] * station_position_error[i];
        if (!station_rotation_error.empty()) r2 += w * station_rotation_error[i] * station_rotation_error[i];
      }
      if (w_sum > 0) {
        ep = std::sqrt(p2 / w_sum);
        if (!station_rotation_error.empty()) er = std::sqrt(r2 / w_sum);
      }
    }
    const double f = std::sqrt((1 + d2[0] / (spacing * spacing)) / 2);
    const double outside = volume.contains(p) ? 0.0 : (p - volume.nearestInside(p)).norm();
    return {ep * f + position_gradient * outside, er * f + rotation_gradient * outside};
  }

  /// A 6x6 covariance in ROS's order (x, y, z, then rotation about x, y, z), lengths converted
  /// by `metres_per_unit`: |error|'s variance split equally over the three axes. NaN rotation
  /// (no orientation in the table) gives rotation variances of -1, ROS's "unknown".
  Eigen::Matrix<double, 6, 6> covarianceAt(const Eigen::Vector3d& p, const CalibratedVolume<double>& volume, double metres_per_unit) const {
    const auto [sp, sr] = sigmaAt(p, volume);
    Eigen::Matrix<double, 6, 6> c = Eigen::Matrix<double, 6, 6>::Zero();
    const double vp = sp * metres_per_unit * sp * metres_per_unit / 3, vr = std::isfinite(sr) ? sr * sr / 3 : -1.0;
    for (int k = 0; k < 3; ++k) c(k, k) = vp, c(k + 3, k + 3) = vr;
    return c;
  }
};

/// An error model for a calibration fitted to `table` (its true poses in the tracker frame, e.g.
/// after registration) whose held-out errors had rms `position_rms` and `rotation_rms`; with
/// per-station held-out errors (parallel to the table's stations) the estimate is local.
inline ErrorModel errorModelFor(const CalibrationTabled& table, double position_rms, double rotation_rms, std::string source,
                                std::vector<double> station_position_error = {}, std::vector<double> station_rotation_error = {}) {
  ErrorModel m;
  m.position_rms = position_rms;
  m.rotation_rms = rotation_rms;
  m.source = std::move(source);
  m.station_position_error = std::move(station_position_error);
  m.station_rotation_error = std::move(station_rotation_error);
  const std::size_t n = table.size();
  for (const Stationd& s : table.stations) m.stations.push_back(s.measured.position);
  if (n < 2) return m;
  std::vector<double> spacing, grad_p, grad_r;
  for (std::size_t i = 0; i < n; ++i) {
    std::size_t j_near = i;
    double d2 = std::numeric_limits<double>::infinity();
    for (std::size_t j = 0; j < n; ++j) {
      const double d = (m.stations[j] - m.stations[i]).squaredNorm();
      if (j != i && d > 0 && d < d2) d2 = d, j_near = j;
    }
    if (j_near == i) continue;
    const double d = std::sqrt(d2);
    spacing.push_back(d);
    const Stationd &a = table.stations[i], &b = table.stations[j_near];
    const Eigen::Vector3d ea = a.true_pose.position - a.measured.position, eb = b.true_pose.position - b.measured.position;
    grad_p.push_back((ea - eb).norm() / d);
    if (table.hasOrientation()) {
      const Eigen::Quaterniond ra = a.true_pose.orientation * a.measured.orientation.inverse();
      const Eigen::Quaterniond rb = b.true_pose.orientation * b.measured.orientation.inverse();
      grad_r.push_back(ra.angularDistance(rb) / d);
    }
  }
  auto median = [](std::vector<double> v) {
    if (v.empty()) return 0.0;
    std::nth_element(v.begin(), v.begin() + long(v.size() / 2), v.end());
    return v[v.size() / 2];
  };
  m.spacing = spacing.empty() ? std::numeric_limits<double>::quiet_NaN() : median(spacing);
  m.position_gradient = median(grad_p);
  m.rotation_gradient = median(grad_r);
  return m;
}

}  // namespace emtc
