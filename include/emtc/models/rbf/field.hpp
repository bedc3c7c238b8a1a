// emtc: polyharmonic radial basis functions (the thin-plate spline family; Zachmann's scattered
// data interpolation), normalised coordinates. The low-order polynomial tail lives in the
// calibration's polynomial part, so this is only the sum of the radial terms.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <optional>
#include <string_view>

#include "emtc/core/error.hpp"

namespace emtc {

/// phi(r): r is the 3-D biharmonic spline (the thin-plate spline of 3-D space), r^3 the
/// triharmonic one (smoother; C^2).
enum class RbfKernel { Linear, Cubic };

inline std::string_view toString(RbfKernel k) { return k == RbfKernel::Linear ? "r" : "r3"; }
inline std::optional<RbfKernel> parseRbfKernel(std::string_view s) {
  if (s == "r") return RbfKernel::Linear;
  if (s == "r3") return RbfKernel::Cubic;
  return std::nullopt;
}

template <typename Scalar>
class RbfField {
 public:
  using Centers = Eigen::Matrix<Scalar, Eigen::Dynamic, 3, Eigen::RowMajor>;
  using Weights = Eigen::Matrix<Scalar, Eigen::Dynamic, 6, Eigen::RowMajor>;
  using Vector3 = Eigen::Matrix<Scalar, 3, 1>;

  RbfField() = default;
  /// smoothing: the lambda the weights were fitted with (kept for the record; 0 interpolates).
  RbfField(const Centers& centers, const Weights& weights, RbfKernel kernel, double smoothing)
      : centers_(centers), weights_(weights), kernel_(kernel), smoothing_(smoothing) {
    if (centers_.rows() != weights_.rows() || centers_.rows() == 0) throw InputError("rbf: needs one weight row per centre");
  }

  const Centers& centers() const { return centers_; }
  const Weights& weights() const { return weights_; }
  RbfKernel kernel() const { return kernel_; }
  double smoothing() const { return smoothing_; }

  static Scalar phi(RbfKernel k, Scalar r) { return k == RbfKernel::Linear ? r : r * r * r; }

  /// Adds sum_i w_i phi(|u - c_i|) to e[0..6). No heap use.
  void addTo(const Vector3& u, Scalar* e) const {
    Scalar a0 = 0, a1 = 0, a2 = 0, a3 = 0, a4 = 0, a5 = 0;
    const Scalar* c = centers_.data();
    const Scalar* w = weights_.data();
    for (long i = 0; i < centers_.rows(); ++i, c += 3, w += 6) {
      const Scalar dx = u[0] - c[0], dy = u[1] - c[1], dz = u[2] - c[2];
      const Scalar f = phi(kernel_, std::sqrt(dx * dx + dy * dy + dz * dz));
      a0 += f * w[0];
      a1 += f * w[1];
      a2 += f * w[2];
      a3 += f * w[3];
      a4 += f * w[4];
      a5 += f * w[5];
    }
    e[0] += a0;
    e[1] += a1;
    e[2] += a2;
    e[3] += a3;
    e[4] += a4;
    e[5] += a5;
  }

  template <typename Other>
  RbfField<Other> cast() const {
    return RbfField<Other>(centers_.template cast<Other>(), weights_.template cast<Other>(), kernel_, smoothing_);
  }

 private:
  Centers centers_ = Centers::Zero(1, 3);
  Weights weights_ = Weights::Zero(1, 6);
  RbfKernel kernel_ = RbfKernel::Cubic;
  double smoothing_ = 0;
};

}  // namespace emtc
