// emtc: an estimate of how wrong a corrected pose is at a place, from the calibration's own
// held-out errors. An estimate, not a guarantee: isotropic, and only as good as the held-out
// stations are typical of the place.
//
//   sigma(p) = rms_held_out * sqrt((1 + (d_near / spacing)^2) / 2) + gradient * d_outside
//
// d_near is the distance from p to the nearest station: a held-out station is about one spacing
// from the stations its fold was fitted to, so at d_near = spacing the estimate is the held-out
// rms, next to a station it is 1/sqrt(2) of it, and in a sparse region it grows linearly.
// d_outside is how far p lies outside the calibrated volume, where under `clamp` the correction
// is that of the volume's edge and the error grows as fast as the distortion changes: the
// table's own gradient (the median over stations of the change of the measured distortion to the
// nearest station, per unit of distance). Lengths in the calibration's unit, angles in radians.
#pragma once

#include <Eigen/Core>
#include <algorithm>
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
  std::string source;                     ///< where position_rms came from, e.g. "5-fold cross-validation"

  bool valid() const { return std::isfinite(position_rms) && position_rms >= 0 && std::isfinite(spacing) && spacing > 0 && !stations.empty(); }

  /// One standard deviation of the position error (unit) and of the rotation error (rad, NaN
  /// without orientation) of a reading corrected at measured position p. O(stations).
  std::pair<double, double> sigmaAt(const Eigen::Vector3d& p, const CalibratedVolume<double>& volume) const {
    double near2 = std::numeric_limits<double>::infinity();
    for (const Eigen::Vector3d& s : stations) near2 = std::min(near2, (s - p).squaredNorm());
    const double f = std::sqrt((1 + near2 / (spacing * spacing)) / 2);
    const double outside = volume.contains(p) ? 0.0 : (p - volume.nearestInside(p)).norm();
    return {position_rms * f + position_gradient * outside, rotation_rms * f + rotation_gradient * outside};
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
/// after registration) whose held-out errors had rms `position_rms` and `rotation_rms`.
inline ErrorModel errorModelFor(const CalibrationTabled& table, double position_rms, double rotation_rms, std::string source) {
  ErrorModel m;
  m.position_rms = position_rms;
  m.rotation_rms = rotation_rms;
  m.source = std::move(source);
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
