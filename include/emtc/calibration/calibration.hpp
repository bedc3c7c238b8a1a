// emtc: a fitted calibration, and the correction of measured poses with it.
//
// Every model is a polynomial part plus an optional field added to it (ModelType): the seed's
// polynomial (and ridge) alone; a trilinear grid, Bryson's look-up or polyharmonic RBFs (whose
// low-order polynomial tail is the polynomial part); the physics model's tabulated inverse.
// The error values e(u) = sum_j c_j phi_j(u) + field(u) are then applied as below.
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
#include <type_traits>
#include <variant>

#include "emtc/core/calibration_table.hpp"
#include "emtc/models/grid/field.hpp"
#include "emtc/models/lookup/field.hpp"
#include "emtc/models/rbf/field.hpp"
#include "emtc/models/physics/parameters.hpp"
#include "emtc/calibration/registration.hpp"
#include "emtc/calibration/volume.hpp"
#include "emtc/numerics/least_squares.hpp"
#include "emtc/numerics/polynomial_basis.hpp"
#include "emtc/core/rotation.hpp"
#include "emtc/core/statistics.hpp"
#include "emtc/core/units.hpp"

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

/// Which model a calibration is (its `model` key in the file).
enum class ModelType { Polynomial, Grid, Lookup, Rbf, Physics };

inline std::string_view toString(ModelType m) {
  switch (m) {
    case ModelType::Polynomial: return "polynomial";
    case ModelType::Grid: return "grid";
    case ModelType::Lookup: return "lookup";
    case ModelType::Rbf: return "rbf";
    case ModelType::Physics: return "physics";
  }
  return "polynomial";
}

inline std::optional<ModelType> parseModelType(std::string_view s) {
  for (ModelType m : {ModelType::Polynomial, ModelType::Grid, ModelType::Lookup, ModelType::Rbf, ModelType::Physics}) {
    if (s == toString(m)) return m;
  }
  return std::nullopt;
}

/// What a correction does with a reading outside the calibrated volume (bounding box and convex
/// hull of the measured stations, grown by the margin), where a fit can run wild.
enum class OutOfVolume {
  Clamp,        ///< the correction of a near point of the volume, capped at the table's largest (default)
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
  /// --order auto: cross-validated RMS error (k-fold under clamp, or leave-one-out by PRESS: see
  /// order_cv) per candidate order (rows, from order 0) and
  /// output (columns); NaN where the order could not be fitted.
  std::vector<std::array<double, 6>> loo_rms;
  std::string order_cv;  ///< "10-fold" or "press"
  /// Ridge: the penalty lambda (per station, on the normalised basis); 0 for plain least squares.
  double ridge = 0;
  /// Model selection by k-fold cross-validation (--model auto, or a model whose settings were
  /// chosen): one row per candidate, in the order tried.
  struct Candidate {
    std::string label;         ///< model and settings, e.g. "rbf r3 smoothing 0.001"
    double cv_mean_d = 0;      ///< mean |dd| of the held-out stations (NaN: could not be fitted)
    double cv_rms_d = 0;
    double cv_p95_d = 0;
    double cv_mean_angle = 0;  ///< mean rotation error of the held-out stations (rad; NaN without orientation)
  };
  std::vector<Candidate> candidates;
  int chosen = -1;   ///< index into candidates
  int folds = 0;     ///< k of the k-fold cross-validation
  /// The model's settings as text (kernel, radius, nodes, ...), for the report.
  std::string settings;
};

template <typename Scalar>
class Calibration {
 public:
  using Vector3 = Eigen::Matrix<Scalar, 3, 1>;
  using Quaternion = Eigen::Quaternion<Scalar>;
  /// Row j: coefficients of term j for (dx, dy, dz, r0, r1, r2); r = seed angles (rad) or
  /// rotation vector (rad) by mode. Row-major so one pass over the terms feeds all six.
  using Coefficients = Eigen::Matrix<Scalar, Eigen::Dynamic, 6, Eigen::RowMajor>;
  /// The part added to the polynomial; monostate for a pure polynomial.
  using Field = std::variant<std::monostate, GridField<Scalar>, LookupField<Scalar>, RbfField<Scalar>>;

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

  ModelType modelType() const { return model_type_; }
  const Field& field() const { return field_; }
  /// Adds a field to the polynomial part; `type` names the model (Grid for a GridField, ...).
  void setField(ModelType type, Field field) {
    model_type_ = type;
    field_ = std::move(field);
  }

  /// The physics model's fitted metal (ModelType::Physics; the field is its tabulated inverse).
  const std::optional<PhysicsParameters>& physics() const { return physics_; }
  void setPhysics(const std::optional<PhysicsParameters>& p) { physics_ = p; }

  /// Calibrated volume: box and hull of the measured stations, margin, largest corrections.
  const CalibratedVolume<Scalar>& volume() const { return volume_; }
  void setVolume(const CalibratedVolume<Scalar>& v) { volume_ = v; }
  /// A box only (no hull, no margin, no cap).
  void setVolume(const Eigen::AlignedBox<Scalar, 3>& box) {
    volume_ = CalibratedVolume<Scalar>();
    volume_.box = box;
    volume_.hull_center = box.center();
  }
  bool inVolume(const Vector3& measured_position) const { return volume_.contains(measured_position); }

  /// Reference frame registration (emtc_fit --register rigid), when the table's true poses were
  /// in another frame; the correction itself always maps tracker readings to tracker frame.
  const std::optional<Registration<Scalar>>& registration() const { return registration_; }
  void setRegistration(const std::optional<Registration<Scalar>>& r) { registration_ = r; }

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
    Scalar e[6] = {a0, a1, a2, a3, a4, a5};
    if (field_.index() != 0) {
      const Vector3 u = normalization_.normalise(measured_position);
      std::visit([&](const auto& f) {
        if constexpr (!std::is_same_v<std::decay_t<decltype(f)>, std::monostate>) f.addTo(u, e);
      }, field_);
    }
    Eigen::Matrix<Scalar, 6, 1> out;
    out << e[0], e[1], e[2], e[3], e[4], e[5];
    return out;
  }

  /// Corrected pose for a measured one (tracker frame, calibration length unit). No heap use.
  Pose<Scalar> correct(const Pose<Scalar>& measured) const { return applyError(measured, errorAt(measured.position)); }

  /// The six error values applied to a reading under an out-of-volume policy: inside (or
  /// Extrapolate), the fitted errors there; outside under Clamp, those of a near point of the
  /// volume, capped at the table's largest; under Passthrough zero. False under Drop outside.
  bool errorFor(const Vector3& measured_position, OutOfVolume policy, Eigen::Matrix<Scalar, 6, 1>* e, bool* inside = nullptr) const {
    const bool in = volume_.contains(measured_position);
    if (inside) *inside = in;
    if (in || policy == OutOfVolume::Extrapolate) {
      *e = errorAt(measured_position);
      return true;
    }
    switch (policy) {
      case OutOfVolume::Drop: return false;
      case OutOfVolume::Passthrough: e->setZero(); return true;
      default: break;
    }
    *e = errorAt(volume_.nearestInside(measured_position));
    const Scalar dp = e->template head<3>().norm(), dr = e->template tail<3>().norm();
    if (double(dp) > volume_.max_position_correction) e->template head<3>() *= Scalar(volume_.max_position_correction) / dp;
    if (double(dr) > volume_.max_rotation_correction) e->template tail<3>() *= Scalar(volume_.max_rotation_correction) / dr;
    return true;
  }

  /// Correction under an out-of-volume policy: false when the reading was outside the volume and
  /// the policy is Drop (then `corrected` is untouched). `inside` tells where the reading was.
  bool correct(const Pose<Scalar>& measured, OutOfVolume policy, Pose<Scalar>* corrected, bool* inside = nullptr) const {
    Eigen::Matrix<Scalar, 6, 1> e;
    bool in = false;
    const bool kept = errorFor(measured.position, policy, &e, &in);
    if (inside) *inside = in;
    if (!kept) return false;
    if (policy == OutOfVolume::Passthrough && !in) {
      *corrected = measured;  // bit for bit, not through the orientation code
      return true;
    }
    *corrected = applyError(measured, e);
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
    std::visit([&](const auto& f) {
      using F = std::decay_t<decltype(f)>;
      if constexpr (!std::is_same_v<F, std::monostate>) c.setField(model_type_, f.template cast<Other>());
    }, field_);
    if (registration_) c.setRegistration(registration_->template cast<Other>());
    c.setPhysics(physics_);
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
  ModelType model_type_ = ModelType::Polynomial;
  Field field_;
  CalibratedVolume<Scalar> volume_;
  std::optional<Registration<Scalar>> registration_;
  std::optional<PhysicsParameters> physics_;
  FitSummary fit_;
  std::string provenance_;
};

using Calibrationd = Calibration<double>;
using Calibrationf = Calibration<float>;

}  // namespace emtc
