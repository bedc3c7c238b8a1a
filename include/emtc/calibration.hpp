// emtc: a fitted polynomial calibration, and the correction of measured poses with it.
//
// Position (seed, "Position correction"): p~ = p + sum_j c_j phi_j(u), u the measured position
// normalised to the calibration box, phi_j the monomials of MonomialBasis.
// Orientation, by RotationMode:
//   Euler  (seed, "Orientation correction"): (alpha*, beta*, gamma*) = sum_j c_j phi_j(u) and
//          M~ = M M*, with M = R_meas^T and M* the seed matrix of the fitted angles.
//   RotVec (default): w = sum_j c_j phi_j(u), R~ = exp(w) R_meas; w fits log(R_true R_meas^T).
//   None:  orientation passes through unchanged.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <optional>
#include <string>
#include <vector>
#include <string_view>

#include "emtc/calibration_table.hpp"
#include "emtc/least_squares.hpp"
#include "emtc/monomial_basis.hpp"
#include "emtc/rotation.hpp"
#include "emtc/statistics.hpp"
#include "emtc/units.hpp"

namespace emtc {

enum class RotationMode { None, Euler, RotVec };

inline std::string_view toString(RotationMode m) {
  switch (m) {
    case RotationMode::None: return "none";
    case RotationMode::Euler: return "euler";
    case RotationMode::RotVec: return "rotvec";
  }
  return "none";
}

inline std::optional<RotationMode> parseRotationMode(std::string_view s) {
  for (RotationMode m : {RotationMode::None, RotationMode::Euler, RotationMode::RotVec}) {
    if (s == toString(m)) return m;
  }
  return std::nullopt;
}

/// What a correction does with a reading outside the calibrated volume (bounding box of the
/// measured stations), where a polynomial can run wild.
enum class OutOfVolume {
  Clamp,        ///< evaluate the correction at the nearest point of the box (default)
  Extrapolate,  ///< evaluate the polynomials where the reading is
  Passthrough,  ///< leave the reading uncorrected
  Drop,         ///< report no pose
};

inline std::string_view toString(OutOfVolume p) {
  switch (p) {
    case OutOfVolume::Clamp: return "clamp";
    case OutOfVolume::Extrapolate: return "extrapolate";
    case OutOfVolume::Passthrough: return "passthrough";
    case OutOfVolume::Drop: return "drop";
  }
  return "clamp";
}

inline std::optional<OutOfVolume> parseOutOfVolume(std::string_view s) {
  for (OutOfVolume p : {OutOfVolume::Clamp, OutOfVolume::Extrapolate, OutOfVolume::Passthrough, OutOfVolume::Drop}) {
    if (s == toString(p)) return p;
  }
  return std::nullopt;
}

/// What fitting learned: design matrix facts and residuals on the calibration table itself.
struct FitSummary {
  LeastSquaresReport design;
  ErrorStatistics residuals_before;  ///< measured vs true on the table
  ErrorStatistics residuals_after;   ///< corrected vs true on the table (training residuals)
  /// --order auto: the order chosen per output (dx, dy, dz, r0, r1, r2); empty for a fixed order.
  /// Output k uses the first termCount(order[k]) terms (the basis is graded); the rest are zero.
  std::vector<int> output_orders;
  /// --order auto: leave-one-out RMS error (PRESS) per candidate order (rows, from order 0) and
  /// output (columns); NaN where the order could not be fitted.
  std::vector<std::array<double, 6>> loo_rms;
};

template <typename Scalar>
class Calibration {
 public:
  using Vector3 = Eigen::Matrix<Scalar, 3, 1>;
  using Quaternion = Eigen::Quaternion<Scalar>;
  /// Row j: coefficients of term j for (dx, dy, dz, r0, r1, r2); r = seed angles (rad) or
  /// rotation vector (rad) by mode. Row-major so one pass over the terms feeds all six.
  using Coefficients = Eigen::Matrix<Scalar, Eigen::Dynamic, 6, Eigen::RowMajor>;

  Calibration() = default;
  Calibration(int order, RotationMode rotation, LengthUnit unit,
              const BoxNormalization<Scalar>& normalization, const Coefficients& coefficients,
              BasisType basis_type = BasisType::Monomial)
      : basis_(order, basis_type), rotation_(rotation), length_unit_(unit), normalization_(normalization),
        coefficients_(coefficients) {
    if (coefficients_.rows() != basis_.size()) {
      throw InputError("calibration: order " + std::to_string(order) + " needs " +
                       std::to_string(basis_.size()) + " coefficient rows, got " +
                       std::to_string(coefficients_.rows()));
    }
  }

  int order() const { return basis_.order(); }
  const MonomialBasis& basis() const { return basis_; }
  RotationMode rotationMode() const { return rotation_; }
  LengthUnit lengthUnit() const { return length_unit_; }
  const BoxNormalization<Scalar>& normalization() const { return normalization_; }
  const Coefficients& coefficients() const { return coefficients_; }

  /// Calibrated volume: bounding box of the measured station positions.
  const Eigen::AlignedBox<Scalar, 3>& volume() const { return volume_; }
  void setVolume(const Eigen::AlignedBox<Scalar, 3>& v) { volume_ = v; }
  bool inVolume(const Vector3& measured_position) const { return volume_.contains(measured_position); }

  const FitSummary& fitSummary() const { return fit_; }
  void setFitSummary(const FitSummary& f) { fit_ = f; }
  const std::string& provenance() const { return provenance_; }
  /// Free text (rig, table, who, when); kept with a final newline so it round-trips through YAML.
  void setProvenance(std::string p) {
    if (!p.empty() && p.back() != '\n') p += '\n';
    provenance_ = std::move(p);
  }

  /// The six fitted error values (dx, dy, dz, r0, r1, r2) at a measured position. No heap use.
  Eigen::Matrix<Scalar, 6, 1> errorAt(const Vector3& measured_position) const {
    Scalar phi[kMaxTerms];
    basis_.evaluate(normalization_.normalise(measured_position), phi);
    const int n = basis_.size();
    const Scalar* c = coefficients_.data();
    Scalar a0 = 0, a1 = 0, a2 = 0, a3 = 0, a4 = 0, a5 = 0;
    for (int j = 0; j < n; ++j, c += 6) {
      const Scalar f = phi[j];
      a0 += f * c[0];
      a1 += f * c[1];
      a2 += f * c[2];
      a3 += f * c[3];
      a4 += f * c[4];
      a5 += f * c[5];
    }
    Eigen::Matrix<Scalar, 6, 1> e;
    e << a0, a1, a2, a3, a4, a5;
    return e;
  }

  /// Corrected pose for a measured one (tracker frame, calibration length unit). No heap use.
  Pose<Scalar> correct(const Pose<Scalar>& measured) const { return applyError(measured, errorAt(measured.position)); }

  /// Correction under an out-of-volume policy: false when the reading was outside the volume and
  /// the policy is Drop (then `corrected` is untouched). `inside` tells where the reading was.
  bool correct(const Pose<Scalar>& measured, OutOfVolume policy, Pose<Scalar>* corrected, bool* inside = nullptr) const {
    const bool in = volume_.contains(measured.position);
    if (inside) *inside = in;
    if (in || policy == OutOfVolume::Extrapolate) {
      *corrected = correct(measured);
      return true;
    }
    switch (policy) {
      case OutOfVolume::Drop: return false;
      case OutOfVolume::Passthrough: *corrected = measured; return true;
      default: break;
    }
    // Clamp: the error of the nearest calibrated point, applied to the reading itself.
    const Vector3 nearest = measured.position.cwiseMax(volume_.min()).cwiseMin(volume_.max());
    *corrected = applyError(measured, errorAt(nearest));
    return true;
  }

  Vector3 correctPosition(const Vector3& measured_position) const {
    return measured_position + errorAt(measured_position).template head<3>();
  }

  /// Batch correction of n poses (in and out may alias).
  void correct(const Pose<Scalar>* measured, Pose<Scalar>* corrected, std::size_t n) const {
    for (std::size_t i = 0; i < n; ++i) corrected[i] = correct(measured[i]);
  }

  /// The seed's orientation correction on angles (radians): measured (alpha, beta, gamma) at a
  /// measured position to corrected angles via M~ = M M*. Euler mode only.
  Vector3 correctSeedAngles(const Vector3& measured_position, const Vector3& measured_angles) const {
    const Vector3 r = errorAt(measured_position).template tail<3>();
    return anglesFromSeedMatrix(seedMatrix(measured_angles[0], measured_angles[1], measured_angles[2]) *
                                seedMatrix(r[0], r[1], r[2]));
  }

  template <typename Other>
  Calibration<Other> cast() const {
    Calibration<Other> c(order(), rotation_, length_unit_, normalization_.template cast<Other>(),
                         coefficients_.template cast<Other>(), basis_.type());
    c.setVolume(volume_.template cast<Other>());
    c.setFitSummary(fit_);
    c.setProvenance(provenance_);
    return c;
  }

 private:
  /// The reading with the six fitted errors e applied.
  Pose<Scalar> applyError(const Pose<Scalar>& measured, const Eigen::Matrix<Scalar, 6, 1>& e) const {
    Pose<Scalar> out;
    out.position = measured.position + e.template head<3>();
    out.orientation = correctOrientation(measured.orientation, e.template tail<3>());
    return out;
  }

  Quaternion correctOrientation(const Quaternion& measured, const Vector3& r) const {
    switch (rotation_) {
      case RotationMode::RotVec: return (expRotation(r) * measured).normalized();
      case RotationMode::Euler: {
        // M~ = M M* with M = R^T, so R~ = M*^T R: the error rotation acts on the tracker side.
        const Eigen::Matrix<Scalar, 3, 3> r_corr =
            seedMatrix(r[0], r[1], r[2]).transpose() * measured.toRotationMatrix();
        return Quaternion(r_corr).normalized();
      }
      case RotationMode::None: break;
    }
    return measured;
  }

  MonomialBasis basis_;
  RotationMode rotation_ = RotationMode::RotVec;
  LengthUnit length_unit_ = LengthUnit::Metre;
  BoxNormalization<Scalar> normalization_;
  Coefficients coefficients_;
  Eigen::AlignedBox<Scalar, 3> volume_;
  FitSummary fit_;
  std::string provenance_;
};

using Calibrationd = Calibration<double>;
using Calibrationf = Calibration<float>;

}  // namespace emtc
