// emtc: Bryson's weighted look-up: the correction at a reading is the weighted mean of the
// corrections measured at the stations around it (S. Bryson, "Measurement and calibration of
// static distortion of position data from 3D trackers", 1992), normalised coordinates.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <limits>
#include <optional>
#include <string_view>

#include "emtc/core/error.hpp"

namespace emtc {

/// Weight of a station at distance d from the reading, for radius h.
enum class LookupWeight {
  Linear,  ///< max(0, 1 - d/h)
  Bump,    ///< exp(1 - 1 / (1 - (d/h)^2)) for d < h, else 0: smooth, compact
};

inline std::string_view toString(LookupWeight w) { return w == LookupWeight::Linear ? "linear" : "bump"; }
inline std::optional<LookupWeight> parseLookupWeight(std::string_view s) {
  if (s == "linear") return LookupWeight::Linear;
  if (s == "bump") return LookupWeight::Bump;
  return std::nullopt;
}

template <typename Scalar>
class LookupField {
 public:
  using Centers = Eigen::Matrix<Scalar, Eigen::Dynamic, 3, Eigen::RowMajor>;
  using Values = Eigen::Matrix<Scalar, Eigen::Dynamic, 6, Eigen::RowMajor>;
  using Vector3 = Eigen::Matrix<Scalar, 3, 1>;

  LookupField() = default;
  /// centers: normalised measured station positions; values: their six errors; radius in
  /// normalised units.
  LookupField(const Centers& centers, const Values& values, LookupWeight weight, Scalar radius)
      : centers_(centers), values_(values), weight_(weight), radius_(radius) {
    if (centers_.rows() != values_.rows() || centers_.rows() == 0) throw InputError("look-up: needs one value row per station");
    if (!(radius_ > 0)) throw InputError("look-up: radius must be positive");
  }

  const Centers& centers() const { return centers_; }
  const Values& values() const { return values_; }
  LookupWeight weight() const { return weight_; }
  Scalar radius() const { return radius_; }

  static Scalar weightAt(LookupWeight kind, Scalar d, Scalar h) {
    const Scalar t = d / h;
    if (t >= Scalar(1)) return Scalar(0);
    if (kind == LookupWeight::Linear) return Scalar(1) - t;
    return std::exp(Scalar(1) - Scalar(1) / (Scalar(1) - t * t));
  }

  /// Adds the weighted mean of the station values at u to e[0..6); with no station within the
  /// radius, the nearest station's values. No heap use.
  void addTo(const Vector3& u, Scalar* e) const {
    Scalar acc[6] = {0, 0, 0, 0, 0, 0}, wsum = 0, best = std::numeric_limits<Scalar>::infinity();
    long nearest = 0;
    for (long i = 0; i < centers_.rows(); ++i) {
      const Scalar d2 = (centers_.row(i).transpose() - u).squaredNorm();
      if (d2 < best) {
        best = d2;
        nearest = i;
      }
      const Scalar w = weightAt(weight_, std::sqrt(d2), radius_);
      if (w <= 0) continue;
      wsum += w;
      for (int o = 0; o < 6; ++o) acc[o] += w * values_(i, o);
    }
    if (wsum > 0) {
      for (int o = 0; o < 6; ++o) e[o] += acc[o] / wsum;
    } else {
      for (int o = 0; o < 6; ++o) e[o] += values_(nearest, o);
    }
  }

  template <typename Other>
  LookupField<Other> cast() const {
    return LookupField<Other>(centers_.template cast<Other>(), values_.template cast<Other>(), weight_, Other(radius_));
  }

 private:
  Centers centers_ = Centers::Zero(1, 3);
  Values values_ = Values::Zero(1, 6);
  LookupWeight weight_ = LookupWeight::Bump;
  Scalar radius_ = 1;
};

}  // namespace emtc
