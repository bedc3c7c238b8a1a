// emtc: the calibrated volume: bounding box and convex hull of the measured station positions,
// grown by a margin, and the largest correction the calibration table itself asked for.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <vector>

namespace emtc {

/// Where a calibration may be trusted. Lengths in the calibration's unit, tracker frame.
template <typename Scalar>
struct CalibratedVolume {
  using Vector3 = Eigen::Matrix<Scalar, 3, 1>;

  Eigen::AlignedBox<Scalar, 3> box;       ///< bounding box of the measured station positions
  std::vector<Eigen::Vector4d> hull;      ///< convex hull facets n . p <= d; empty: the box only
  Vector3 hull_center = Vector3::Zero();  ///< a point well inside the hull (centroid of the stations)
  double margin = 0;                      ///< a reading this far outside box and hull still counts as inside
  /// Largest corrections the calibration table asked for, with headroom: under `clamp`, no
  /// correction outside the volume is larger. Infinity: no cap.
  double max_position_correction = std::numeric_limits<double>::infinity();
  double max_rotation_correction = std::numeric_limits<double>::infinity();  ///< radians

  /// The facets' tolerance, margin + 1e-9 of the box diagonal; computed once by finish() (which
  /// Calibration's constructor calls), so that contains() has no square root on the hot path.
  double facet_slack = -1;
  /// The squared radius of a ball about hull_center inside every facet (-1: none known): a reading
  /// in it is inside without testing the facets one by one (a hull of 500 scattered stations has
  /// a few hundred), which was most of a correction's time. Computed by finish().
  double inner_radius2 = -1;

  void finish() {
    facet_slack = slack();
    inner_radius2 = -1;
    if (hull.empty()) return;
    double r = std::numeric_limits<double>::infinity();
    const Eigen::Vector3d c = hull_center.template cast<double>();
    for (const auto& h : hull) {  // distances to the facets (a file's normals need not be unit)
      const double n = h.template head<3>().norm();
      r = n > 0 ? std::min(r, (h[3] - h.template head<3>().dot(c)) / n) : -1;
    }
    // Shrunk by a millionth: rounding of the dot products in contains() must not matter.
    if (r > 0) inner_radius2 = (r * (1 - 1e-6)) * (r * (1 - 1e-6));
  }

  /// A station on a facet is inside: facets are tested with a tolerance of 1e-9 of the box.
  bool contains(const Vector3& p) const {
    const Scalar m = Scalar(margin);
    if (!((p.array() >= box.min().array() - m).all() && (p.array() <= box.max().array() + m).all())) return false;
    if (inner_radius2 > 0 && (p.template cast<double>() - hull_center.template cast<double>()).squaredNorm() <= inner_radius2) return true;
    const double slack = facet_slack >= 0 ? facet_slack : this->slack();
    for (const auto& h : hull) {
      if (h[0] * double(p.x()) + h[1] * double(p.y()) + h[2] * double(p.z()) > h[3] + slack) return false;
    }
    return true;
  }

  /// A point of the volume near p: p clamped into the grown box, then moved toward hull_center
  /// until it is inside every grown facet (along the ray, so O(facets), no heap use).
  Vector3 nearestInside(const Vector3& p) const {
    const Scalar m = Scalar(margin);
    const Vector3 lo = box.min().array() - m, hi = box.max().array() + m;
    const Vector3 q = p.cwiseMax(lo).cwiseMin(hi);
    double t = 1;  // q(t) = c + t (q - c)
    const Eigen::Vector3d c = hull_center.template cast<double>(), dq = q.template cast<double>() - c;
    for (const auto& h : hull) {
      const double num = h[3] + margin - h.template head<3>().dot(c), den = h.template head<3>().dot(dq);
      if (den > 0 && num < t * den) t = std::max(0.0, num / den);
    }
    return (c + t * dq).template cast<Scalar>();
  }

  double slack() const { return margin + 1e-9 * double(box.diagonal().norm()); }

  template <typename Other>
  CalibratedVolume<Other> cast() const {
    CalibratedVolume<Other> v;
    v.box = box.template cast<Other>();
    v.hull = hull;
    v.hull_center = hull_center.template cast<Other>();
    v.margin = margin;
    v.max_position_correction = max_position_correction;
    v.max_rotation_correction = max_rotation_correction;
    return v;
  }
};

}  // namespace emtc
