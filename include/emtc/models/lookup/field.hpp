// emtc: Bryson's weighted look-up: the correction at a reading is the weighted mean of the
// corrections measured at the stations around it (S. Bryson, "Measurement and calibration of
// static distortion of position data from 3D trackers", 1992), normalised coordinates.
//
// The stations within the radius are found through a uniform grid of cells at least a radius
// wide (built once), so a correction visits the 27 cells around the reading instead of every
// station; they are then summed in station order, so the result is the full scan's, bit for bit.
// Only a reading with no station within the radius (the nearest station's values) scans them all.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <string_view>
#include <vector>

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
    buildCells();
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
    // The stations of the cells around u, in station order: at most kNear of them, else all.
    std::int32_t near[kNear];
    int count = 0;
    bool all = cell_start_.empty();
    if (!all) {
      long lo[3], hi[3];
      for (int a = 0; a < 3; ++a) {
        const Scalar t = (u[a] - origin_[a]) * inverse_cell_;
        // (Clamped before the conversion: a reading far out, or NaN, must not overflow an int.)
        const long c = t >= Scalar(-2) ? (t <= Scalar(cells_[a] + 1) ? long(std::floor(t)) : long(cells_[a] + 1)) : -2;
        lo[a] = std::max(0L, c - 1);
        hi[a] = std::min(long(cells_[a]) - 1, c + 1);
      }
      for (long k = lo[2]; k <= hi[2] && !all; ++k)
        for (long j = lo[1]; j <= hi[1] && !all; ++j)
          for (long i = lo[0]; i <= hi[0] && !all; ++i) {
            const std::size_t cell = std::size_t(i + cells_[0] * (j + long(cells_[1]) * k));
            for (std::int32_t s = cell_start_[cell]; s < cell_start_[cell + 1]; ++s) {
              if (count == kNear) {
                all = true;
                break;
              }
              near[count++] = cell_station_[std::size_t(s)];
            }
          }
      if (!all) std::sort(near, near + count);
    }
    Scalar acc[6] = {0, 0, 0, 0, 0, 0}, wsum = 0;
    auto add = [&](long i, Scalar d2) {
      const Scalar w = weightAt(weight_, std::sqrt(d2), radius_);
      if (w <= 0) return;
      wsum += w;
      for (int o = 0; o < 6; ++o) acc[o] += w * values_(i, o);
    };
    if (!all) {
      for (int n = 0; n < count; ++n) add(near[n], (centers_.row(near[n]).transpose() - u).squaredNorm());
    }
    if (all || !(wsum > 0)) {
      // Every station: the nearest one's values when none is within the radius.
      for (int o = 0; o < 6; ++o) acc[o] = 0;
      wsum = 0;
      Scalar best = std::numeric_limits<Scalar>::infinity();
      long nearest = 0;
      for (long i = 0; i < centers_.rows(); ++i) {
        const Scalar d2 = (centers_.row(i).transpose() - u).squaredNorm();
        if (d2 < best) {
          best = d2;
          nearest = i;
        }
        add(i, d2);
      }
      if (!(wsum > 0)) {
        for (int o = 0; o < 6; ++o) e[o] += values_(nearest, o);
        return;
      }
    }
    for (int o = 0; o < 6; ++o) e[o] += acc[o] / wsum;
  }

  template <typename Other>
  LookupField<Other> cast() const {
    return LookupField<Other>(centers_.template cast<Other>(), values_.template cast<Other>(), weight_, Other(radius_));
  }

 private:
  static constexpr int kNear = 512;  ///< candidates summed from the cells; more: every station

  /// The cell grid: cells at least a radius wide over the stations' box (at most about 8 a station,
  /// so that a file's tiny radius cannot make it huge); no grid when the stations are few.
  void buildCells() {
    const long n = centers_.rows();
    if (n < 32 || n > std::numeric_limits<std::int32_t>::max() / 2 || !centers_.allFinite()) return;
    const Vector3 lo = centers_.colwise().minCoeff().transpose(), hi = centers_.colwise().maxCoeff().transpose();
    const Vector3 extent = (hi - lo).cwiseMax(Vector3::Constant(radius_));
    const double max_cells = 8.0 * double(n);
    // (A hair wider than the radius: a station just inside it is never two cells away by rounding.)
    double cell = std::max(double(radius_) * (1 + 1e-6), std::cbrt(double(extent.prod()) / max_cells));
    for (int a = 0; a < 3; ++a) cells_[a] = int(std::min(1e6, std::floor(double(extent[a]) / cell) + 1));
    while (double(cells_[0]) * cells_[1] * cells_[2] > max_cells) {
      cell *= 1.25;
      for (int a = 0; a < 3; ++a) cells_[a] = int(std::floor(double(extent[a]) / cell) + 1);
    }
    origin_ = lo;
    inverse_cell_ = Scalar(1.0 / cell);
    const std::size_t total = std::size_t(cells_[0]) * std::size_t(cells_[1]) * std::size_t(cells_[2]);
    std::vector<std::int32_t> cell_of(static_cast<std::size_t>(n));
    cell_start_.assign(total + 1, 0);
    for (long i = 0; i < n; ++i) {
      long c[3];
      for (int a = 0; a < 3; ++a) {
        c[a] = std::min(long(cells_[a]) - 1, std::max(0L, long(std::floor((centers_(i, a) - origin_[a]) * inverse_cell_))));
      }
      cell_of[std::size_t(i)] = std::int32_t(c[0] + cells_[0] * (c[1] + long(cells_[1]) * c[2]));
      ++cell_start_[std::size_t(cell_of[std::size_t(i)]) + 1];
    }
    for (std::size_t c = 0; c < total; ++c) cell_start_[c + 1] += cell_start_[c];
    cell_station_.assign(std::size_t(n), 0);
    std::vector<std::int32_t> fill(cell_start_.begin(), cell_start_.end() - 1);
    for (long i = 0; i < n; ++i) cell_station_[std::size_t(fill[std::size_t(cell_of[std::size_t(i)])]++)] = std::int32_t(i);
  }

  Centers centers_ = Centers::Zero(1, 3);
  Values values_ = Values::Zero(1, 6);
  LookupWeight weight_ = LookupWeight::Bump;
  Scalar radius_ = 1;
  Vector3 origin_ = Vector3::Zero();
  Scalar inverse_cell_ = 1;
  int cells_[3] = {0, 0, 0};
  std::vector<std::int32_t> cell_start_;    ///< stations of cell c: cell_station_[cell_start_[c] .. cell_start_[c + 1])
  std::vector<std::int32_t> cell_station_;  ///< station indices by cell, in station order within each cell
};

}  // namespace emtc
