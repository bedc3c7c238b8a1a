// emtc: a fitted calibration, and the correction of measured poses with it. What the node runs.
//
// A calibration is a polynomial part plus one model field added to it (Field: the variant's
// index is the ModelType): the paper's polynomial (and ridge) alone; a trilinear grid, Bryson's
// look-up or polyharmonic RBFs (whose low-order polynomial tail is the polynomial part); the
// physics model's tabulated inverse. The error values e(u) = sum_j c_j phi_j(u) + field(u) are
// then applied as below.
//
// Position (paper, "Position correction"): p~ = p + sum_j c_j phi_j(u), u the measured position
// normalised to the calibration box, phi_j the terms of PolynomialBasis.
// Orientation, by RotationMode:
//   Euler  (paper, "Orientation correction"): (alpha*, beta*, gamma*) = sum_j c_j phi_j(u) and
//          M~ = M M*, with M = R_meas^T and M* the paper's matrix of the fitted angles.
//   RotVec (default): w = sum_j c_j phi_j(u), R~ = exp(w) R_meas; w fits log(R_true R_meas^T).
//   None:  orientation passes through unchanged.
//
// Immutable: built once from CalibrationParts, whose invariants the constructor checks; the
// training record (FitReport) is not part of it.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <type_traits>
#include <variant>
#include <vector>

#include "emtc/calibration/batch.hpp"
#include "emtc/calibration/error_model.hpp"
#include "emtc/calibration/lattice.hpp"
#include "emtc/calibration/policies.hpp"
#include "emtc/calibration/registration.hpp"
#include "emtc/calibration/volume.hpp"
#include "emtc/core/error.hpp"
#include "emtc/core/pose.hpp"
#include "emtc/core/rotation.hpp"
#include "emtc/core/units.hpp"
#include "emtc/models/gp/field.hpp"
#include "emtc/models/grid/field.hpp"
#include "emtc/models/lookup/field.hpp"
#include "emtc/models/physics/field.hpp"
#include "emtc/models/rbf/field.hpp"
#include "emtc/numerics/polynomial_basis.hpp"

namespace emtc {

/// The polynomial part alone: nothing added (the paper's model, ridge).
template <typename Scalar>
struct NoField {
  template <typename Other>
  NoField<Other> cast() const { return {}; }
};

template <typename Scalar>
class Calibration;

/// Stacked generalisation: a convex combination of other calibrations of the same table (their
/// six error values weighted, the weights fitted to their cross-validated predictions); the
/// members are not ensembles themselves.
template <typename Scalar>
class EnsembleField {
 public:
  using Vector3 = Eigen::Matrix<Scalar, 3, 1>;

  EnsembleField() = default;
  /// normalization: the calibration's own (the members may have theirs).
  EnsembleField(std::vector<Calibration<Scalar>> members, std::vector<double> weights, const BoxNormalization<Scalar>& normalization)
      : members_(std::move(members)), weights_(std::move(weights)), normalization_(normalization) {
    if (members_.empty() || members_.size() != weights_.size()) throw InputError("ensemble: needs one weight per member");
    for (std::size_t k = 0; k < members_.size(); ++k) {
      if (!(weights_[k] >= 0) || !std::isfinite(weights_[k])) throw InputError("ensemble: weights must be finite and not negative");
      if (members_[k].field().index() == 6) throw InputError("ensemble: a member cannot be an ensemble");
    }
  }

  const std::vector<Calibration<Scalar>>& members() const { return members_; }
  const std::vector<double>& weights() const { return weights_; }

  /// Adds w_k e_k(p) to e[0..6) for member k, p a measured position. No heap use.
  void addMemberTo(std::size_t k, const Vector3& p, Scalar* e) const {
    const auto ek = members_[k].errorAt(p);
    for (int o = 0; o < 6; ++o) e[o] += Scalar(weights_[k]) * ek[o];
  }

  /// Adds sum_k w_k e_k(p) to e[0..6), p the measured position of u. No heap use.
  void addTo(const Vector3& u, Scalar* e) const {
    const Vector3 p = normalization_.denormalise(u);
    for (std::size_t k = 0; k < members_.size(); ++k) {
      const auto ek = members_[k].errorAt(p);
      for (int o = 0; o < 6; ++o) e[o] += Scalar(weights_[k]) * ek[o];
    }
  }

  template <typename Other>
  EnsembleField<Other> cast() const {
    std::vector<Calibration<Other>> m;
    for (const auto& c : members_) m.push_back(c.template cast<Other>());
    return EnsembleField<Other>(std::move(m), weights_, normalization_.template cast<Other>());
  }

 private:
  std::vector<Calibration<Scalar>> members_;
  std::vector<double> weights_;
  BoxNormalization<Scalar> normalization_;
};

/// The model field a calibration adds to its polynomial part. Its index is the ModelType.
template <typename Scalar>
using Field = std::variant<NoField<Scalar>, GridField<Scalar>, LookupField<Scalar>, RbfField<Scalar>, PhysicsField<Scalar>, GpField<Scalar>,
                           EnsembleField<Scalar>>;

/// Which model a calibration is (its `model` key in the file): the index of its Field.
enum class ModelType { Polynomial, Grid, Lookup, Rbf, Physics, Gp, Ensemble };
static_assert(std::variant_size_v<Field<double>> == 7, "one ModelType per Field alternative");

inline std::string_view toString(ModelType m) {
  switch (m) {
    case ModelType::Polynomial: return "polynomial";
    case ModelType::Grid: return "grid";
    case ModelType::Lookup: return "lookup";
    case ModelType::Rbf: return "rbf";
    case ModelType::Physics: return "physics";
    case ModelType::Gp: return "gp";
    case ModelType::Ensemble: return "ensemble";
  }
  return "polynomial";
}

inline std::optional<ModelType> parseModelType(std::string_view s) {
  for (ModelType m : {ModelType::Polynomial, ModelType::Grid, ModelType::Lookup, ModelType::Rbf, ModelType::Physics, ModelType::Gp, ModelType::Ensemble}) {
    if (s == toString(m)) return m;
  }
  return std::nullopt;
}

/// Everything a calibration is made of; Calibration's constructor checks it once.
template <typename Scalar>
struct CalibrationParts {
  /// Row j: coefficients of term j for (dx, dy, dz, r0, r1, r2); r = the paper's angles (rad) or
  /// a rotation vector (rad) by mode. Row-major so one pass over the terms feeds all six.
  using Coefficients = Eigen::Matrix<Scalar, Eigen::Dynamic, 6, Eigen::RowMajor>;

  int order = 0;                                 ///< total degree of the polynomial part
  BasisType basis = BasisType::Monomial;
  RotationMode rotation = RotationMode::RotVec;
  LengthUnit length_unit = LengthUnit::Metre;    ///< of every length below and of corrected poses
  BoxNormalization<Scalar> normalization;        ///< measured position -> u in [-1, 1]^3
  Coefficients coefficients = Coefficients::Zero(1, 6);
  Field<Scalar> field;
  CalibratedVolume<Scalar> volume;               ///< where the calibration may be trusted
  /// Reference frame registration (emtc_fit --register rigid), when the table's true poses were
  /// in another frame; the correction itself always maps tracker readings to the tracker frame.
  std::optional<Registration<Scalar>> registration;
  std::string provenance;                        ///< free text: rig, table, who, when
  /// How wrong a corrected pose may be, by place (error_model.hpp): from the fit's held-out errors.
  std::optional<ErrorModel> error_model;
  /// The compiled form (lattice.hpp, built by compile.hpp): where it covers a reading, errorAt
  /// interpolates it instead of evaluating the model. Shared: copies of a calibration share it.
  std::shared_ptr<const TricubicLattice<Scalar>> compiled;
  /// The ensemble members the compiled form leaves out (kinked fields a cubic cannot follow:
  /// grids, physics, look-ups, linear-kernel RBFs; compile.hpp), evaluated exactly and added to
  /// it; ascending member indices. Empty for any other model.
  std::vector<int> compiled_exact_members;
  /// Why compiling this calibration was tried and given up (compile.hpp), so that whoever loads
  /// it does not try again; empty when not tried, or compiled.
  std::string not_compiled;
};

/// The result of correcting one reading under an out-of-volume policy.
template <typename Scalar>
struct Correction {
  Pose<Scalar> pose;   ///< the corrected pose (the reading itself when !kept)
  bool inside = true;  ///< the reading was inside the calibrated volume
  bool kept = true;    ///< false: outside under OutOfVolume::Drop, no pose to report
};

/// The six error values (dx, dy, dz, r0, r1, r2) applied to one reading.
template <typename Scalar>
struct ErrorValues {
  Eigen::Matrix<Scalar, 6, 1> e = Eigen::Matrix<Scalar, 6, 1>::Zero();
  bool inside = true;
  bool kept = true;
};

template <typename Scalar>
class Calibration {
 public:
  using Vector3 = Eigen::Matrix<Scalar, 3, 1>;
  using Quaternion = Eigen::Quaternion<Scalar>;
  using Parts = CalibrationParts<Scalar>;
  using Coefficients = typename Parts::Coefficients;

  /// The identity correction in metres (order 0, zero coefficients).
  Calibration() : Calibration(Parts{}) {}

  /// Checks the invariants (coefficient rows for the order, a rotation mode the model supports);
  /// throws InputError naming what is wrong.
  explicit Calibration(Parts parts) : p_(std::move(parts)), basis_(p_.order, p_.basis) {
    if (p_.coefficients.rows() != basis_.size()) {
      throw InputError("calibration: order " + std::to_string(p_.order) + " needs " + std::to_string(basis_.size()) +
                       " coefficient rows, got " + std::to_string(p_.coefficients.rows()));
    }
    if (modelType() == ModelType::Physics && p_.rotation == RotationMode::Euler) {
      throw InputError("calibration: the physics model corrects orientation the rotvec way (rotvec or none)");
    }
    if (!p_.compiled_exact_members.empty()) {
      const auto* ensemble = std::get_if<EnsembleField<Scalar>>(&p_.field);
      if (!ensemble || !p_.compiled) throw InputError("calibration: compiled.exact_members: only the compiled form of an ensemble leaves members out");
      for (std::size_t i = 0; i < p_.compiled_exact_members.size(); ++i) {
        const int k = p_.compiled_exact_members[i];
        if (k < 0 || std::size_t(k) >= ensemble->members().size() || (i > 0 && k <= p_.compiled_exact_members[i - 1])) {
          throw InputError("calibration: compiled.exact_members: must be ascending indices of the " +
                           std::to_string(ensemble->members().size()) + " ensemble members");
        }
      }
    }
    if (!p_.provenance.empty() && p_.provenance.back() != '\n') p_.provenance += '\n';  // round-trips through YAML
    p_.volume.finish();
    inverse_half_extent_ = p_.normalization.half_extent.cwiseInverse();
    // The single-reading kernel's coefficients: each term's six padded to eight lanes.
    if ((sum_kernel_ = detail::polynomialSumKernel<Scalar>(p_.order))) {
      padded_coefficients_.assign(std::size_t(basis_.size()), detail::PaddedTerm<Scalar>{});
      for (int j = 0; j < basis_.size(); ++j)
        for (int k = 0; k < 6; ++k) padded_coefficients_[std::size_t(j)].c[k] = p_.coefficients(j, k);
      // A polynomial alone (no field, no compiled form) is corrected whole by one kernel.
      if (p_.field.index() == 0 && !p_.compiled && p_.rotation != RotationMode::Euler) pose_kernel_ = detail::polynomialPoseKernel<Scalar>(p_.order);
    }
    // A compiled form without exact members is corrected whole by one kernel where it covers the reading.
    if (p_.compiled && p_.compiled_exact_members.empty() && p_.rotation != RotationMode::Euler) compiled_kernel_ = detail::compiledPoseKernel<Scalar>();
  }

  /// A polynomial calibration from its coefficients (rows in PolynomialBasis order), with the
  /// normalisation's box as its volume.
  static Calibration polynomial(int order, RotationMode rotation, LengthUnit unit, const BoxNormalization<Scalar>& normalization,
                                const Coefficients& coefficients, BasisType basis = BasisType::Monomial) {
    Parts p;
    p.order = order;
    p.basis = basis;
    p.rotation = rotation;
    p.length_unit = unit;
    p.normalization = normalization;
    p.coefficients = coefficients;
    p.volume.box = Eigen::AlignedBox<Scalar, 3>(normalization.center - normalization.half_extent,
                                                normalization.center + normalization.half_extent);
    p.volume.hull_center = normalization.center;
    return Calibration(std::move(p));
  }

  const Parts& parts() const { return p_; }
  int order() const { return p_.order; }
  const PolynomialBasis& basis() const { return basis_; }
  RotationMode rotationMode() const { return p_.rotation; }
  LengthUnit lengthUnit() const { return p_.length_unit; }
  const BoxNormalization<Scalar>& normalization() const { return p_.normalization; }
  const Coefficients& coefficients() const { return p_.coefficients; }
  ModelType modelType() const { return ModelType(p_.field.index()); }
  const Field<Scalar>& field() const { return p_.field; }
  const CalibratedVolume<Scalar>& volume() const { return p_.volume; }
  const std::optional<Registration<Scalar>>& registration() const { return p_.registration; }
  const std::string& provenance() const { return p_.provenance; }
  bool inVolume(const Vector3& measured_position) const { return p_.volume.contains(measured_position); }

  /// The same calibration with another registration / provenance.
  Calibration withRegistration(std::optional<Registration<Scalar>> r) const {
    Parts q = p_;
    q.registration = std::move(r);
    return Calibration(std::move(q));
  }
  Calibration withProvenance(std::string text) const {
    Parts q = p_;
    q.provenance = std::move(text);
    return Calibration(std::move(q));
  }
  Calibration withErrorModel(std::optional<ErrorModel> m) const {
    Parts q = p_;
    q.error_model = std::move(m);
    return Calibration(std::move(q));
  }
  const std::optional<ErrorModel>& errorModel() const { return p_.error_model; }

  /// The compiled form, or null: the model is evaluated exactly everywhere.
  const TricubicLattice<Scalar>* compiled() const { return p_.compiled.get(); }
  /// The ensemble members the compiled form leaves out (evaluated exactly, added to it).
  const std::vector<int>& compiledExactMembers() const { return p_.compiled_exact_members; }
  /// The same calibration with a compiled form (null: none) that leaves out exact_members.
  Calibration withCompiled(std::shared_ptr<const TricubicLattice<Scalar>> lattice, std::vector<int> exact_members = {}) const {
    Parts q = p_;
    q.compiled = std::move(lattice);
    q.compiled_exact_members = q.compiled ? std::move(exact_members) : std::vector<int>{};
    if (q.compiled) q.not_compiled.clear();
    return Calibration(std::move(q));
  }
  /// The exact model: the same calibration without its compiled form.
  Calibration exact() const { return withCompiled(nullptr); }
  /// Why compiling was given up (empty: not tried, or compiled).
  const std::string& notCompiled() const { return p_.not_compiled; }
  /// The exact calibration, marked as not worth trying to compile again, and why.
  Calibration withNotCompiled(std::string reason) const {
    Parts q = p_;  // the compiled form cleared in place: no intermediate calibration built and checked
    q.compiled = nullptr;
    q.compiled_exact_members.clear();
    q.not_compiled = std::move(reason);
    return Calibration(std::move(q));
  }

  /// The six fitted error values (dx, dy, dz, r0, r1, r2) at a measured position: from the
  /// compiled form where it covers the reading, else the model itself. No heap use.
  Eigen::Matrix<Scalar, 6, 1> errorAt(const Vector3& measured_position) const {
    // (A product by the inverse, not three divisions: the batch path normalises the same way.)
    const Vector3 u = (measured_position - p_.normalization.center).cwiseProduct(inverse_half_extent_);
    if (p_.compiled && p_.compiled->covers(u)) {
      Eigen::Matrix<Scalar, 6, 1> e;
      p_.compiled->evaluate(u, e.data());
      if (!p_.compiled_exact_members.empty()) {
        const EnsembleField<Scalar>& ensemble = *std::get_if<EnsembleField<Scalar>>(&p_.field);  // checked when made
        for (const int k : p_.compiled_exact_members) ensemble.addMemberTo(std::size_t(k), measured_position, e.data());
      }
      return e;
    }
    return modelErrorAt(u);
  }

  /// The six error values of the model itself (never the compiled form). No heap use.
  Eigen::Matrix<Scalar, 6, 1> exactErrorAt(const Vector3& measured_position) const {
    return modelErrorAt(Vector3((measured_position - p_.normalization.center).cwiseProduct(inverse_half_extent_)));
  }

 private:
  /// The single-reading kernels (the polynomial's, or the compiled form alone): true when one
  /// corrected `measured` as the model evaluated at it would (false: the generic code decides).
  bool kernelCorrect(const Pose<Scalar>& measured, Pose<Scalar>& out) const {
    if (pose_kernel_ && pose_kernel_(poseView(), measured, out)) return true;
    return compiled_kernel_ && compiled_kernel_(*p_.compiled, p_.normalization.center, inverse_half_extent_, p_.rotation, measured, out);
  }

  /// The model at normalised point u.
  Eigen::Matrix<Scalar, 6, 1> modelErrorAt(const Vector3& u) const {
    using Vector6 = Eigen::Matrix<Scalar, 6, 1>;
    Scalar px[kMaxOrder + 1], py[kMaxOrder + 1], pz[kMaxOrder + 1];
    basis_.axisValues(u, px, py, pz);
    if (sum_kernel_) {
      alignas(32) Scalar e8[8];
      sum_kernel_(paddedCoefficients(), px, py, pz, e8);
      Vector6 s = Eigen::Map<const Vector6>(e8);
      if (p_.field.index() != 0) addField(u, s.data());
      return s;
    }
    const int n = basis_.size();
    const Exponents* x = basis_.exponents().data();
    const Scalar* c = p_.coefficients.data();
    // Each term's value times its six coefficients (vectors of the outputs); even and odd terms
    // summed apart, two short chains of additions instead of one long.
    Vector6 a = Vector6::Zero(), b = Vector6::Zero();
    int j = 0;
    for (; j + 1 < n; j += 2) {
      a += (px[x[j][0]] * py[x[j][1]] * pz[x[j][2]]) * Eigen::Map<const Vector6>(c + 6 * j);
      b += (px[x[j + 1][0]] * py[x[j + 1][1]] * pz[x[j + 1][2]]) * Eigen::Map<const Vector6>(c + 6 * j + 6);
    }
    if (j < n) a += (px[x[j][0]] * py[x[j][1]] * pz[x[j][2]]) * Eigen::Map<const Vector6>(c + 6 * j);
    a += b;
    if (p_.field.index() != 0) addField(u, a.data());
    return a;
  }

  /// Adds the model field's six values at normalised point u to e.
  void addField(const Vector3& u, Scalar* e) const {
    std::visit([&](const auto& f) {
      if constexpr (!std::is_same_v<std::decay_t<decltype(f)>, NoField<Scalar>>) f.addTo(u, e);
    }, p_.field);
  }

 public:
  /// The six error values applied to a reading under an out-of-volume policy: inside (or
  /// Extrapolate), the fitted errors there; outside under Clamp, those of a near point of the
  /// volume, capped at the table's largest; under Passthrough zero; under Drop none (kept false).
  ErrorValues<Scalar> errorFor(const Vector3& measured_position, OutOfVolume policy) const {
    return errorFor(measured_position, policy, p_.volume.contains(measured_position));
  }
  /// The same, with whether the reading is inside the volume already known (the batch path
  /// decides that once per reading).
  ErrorValues<Scalar> errorFor(const Vector3& measured_position, OutOfVolume policy, bool inside) const {
    ErrorValues<Scalar> r;
    r.inside = inside;
    if (r.inside || policy == OutOfVolume::Extrapolate) {
      r.e = errorAt(measured_position);
      return r;
    }
    switch (policy) {
      case OutOfVolume::Drop: r.kept = false; return r;
      case OutOfVolume::Passthrough: return r;
      default: break;
    }
    r.e = errorAt(p_.volume.nearestInside(measured_position));
    const Scalar dp = r.e.template head<3>().norm(), dr = r.e.template tail<3>().norm();
    const CalibratedVolume<Scalar>& v = p_.volume;
    if (double(dp) > v.max_position_correction) r.e.template head<3>() *= Scalar(v.max_position_correction) / dp;
    if (double(dr) > v.max_rotation_correction) r.e.template tail<3>() *= Scalar(v.max_rotation_correction) / dr;
    return r;
  }

  /// Corrected pose for a measured one (tracker frame, calibration length unit), the model
  /// evaluated wherever the reading is (as fitted, = OutOfVolume::Extrapolate). No heap use.
  Pose<Scalar> correct(const Pose<Scalar>& measured) const {
    Pose<Scalar> out;
    if (kernelCorrect(measured, out)) return out;
    return applyError(measured, errorAt(measured.position));
  }

  /// Correction under an out-of-volume policy. No heap use.
  Correction<Scalar> correct(const Pose<Scalar>& measured, OutOfVolume policy) const {
    return correct(measured, policy, p_.volume.contains(measured.position));
  }
  /// The same, with whether the reading is inside the volume already known.
  Correction<Scalar> correct(const Pose<Scalar>& measured, OutOfVolume policy, bool inside) const {
    if (inside || policy == OutOfVolume::Extrapolate) {
      Correction<Scalar> out;
      out.inside = inside;
      if (kernelCorrect(measured, out.pose)) return out;
    }
    const ErrorValues<Scalar> ev = errorFor(measured.position, policy, inside);
    Correction<Scalar> out;
    out.inside = ev.inside;
    out.kept = ev.kept;
    if (!ev.kept || (policy == OutOfVolume::Passthrough && !ev.inside)) {
      out.pose = measured;  // bit for bit, not through the orientation code
      return out;
    }
    out.pose = applyError(measured, ev.e);
    return out;
  }

  /// Predictive standard deviation of the six error values at a measured position (the model's
  /// own estimate of how wrong its correction may be there, noise included): the Gaussian
  /// process's; none for models without one. Allocates.
  std::optional<Eigen::Matrix<Scalar, 6, 1>> uncertaintyAt(const Vector3& measured_position) const {
    if (const auto* gp = std::get_if<GpField<Scalar>>(&p_.field)) return gp->stddevAt(p_.normalization.normalise(measured_position));
    return std::nullopt;
  }

  Vector3 correctPosition(const Vector3& measured_position) const {
    return measured_position + errorAt(measured_position).template head<3>();
  }

  /// Batch correction of n poses, as fitted (in and out may alias). A polynomial calibration
  /// runs block by block in structure-of-arrays form (batch.hpp);
  /// the same numbers as correct() one by one, to rounding. No heap use.
  void correct(const Pose<Scalar>* measured, Pose<Scalar>* corrected, std::size_t n) const {
    if (!batchable()) {
      for (std::size_t i = 0; i < n; ++i) corrected[i] = correct(measured[i]);
      return;
    }
    const detail::PolynomialBatchView<Scalar> v = batchView();
    for (std::size_t i = 0; i < n; i += detail::kBatchBlock) {
      detail::correctPolynomialBlock(v, measured + i, corrected + i, int(std::min<std::size_t>(detail::kBatchBlock, n - i)));
    }
  }

  /// Batch correction under an out-of-volume policy: out[i] as correct(measured[i], policy) gives.
  /// The readings inside (all of them, under Extrapolate) take the batch path; the others the
  /// policy's own, one by one (a block with one reading outside is still batched: sensors of a
  /// message often straddle the volume's edge).
  void correct(const Pose<Scalar>* measured, Correction<Scalar>* out, std::size_t n, OutOfVolume policy) const {
    constexpr int B = detail::kBatchBlock;
    const bool batch = batchable();
    const detail::PolynomialBatchView<Scalar> v = batchView();
    Pose<Scalar> block[B];
    for (std::size_t i0 = 0; i0 < n; i0 += B) {
      const int m = int(std::min<std::size_t>(B, n - i0));
      int batched = 0;
      for (int i = 0; i < m; ++i) {
        out[i0 + i].inside = p_.volume.contains(measured[i0 + i].position);
        out[i0 + i].kept = true;
        batched += out[i0 + i].inside || policy == OutOfVolume::Extrapolate;
      }
      // (Worth the block's fixed cost from two readings on; one alone goes the single way.)
      if (batch && batched >= 2) detail::correctPolynomialBlock(v, measured + i0, block, m);
      for (int i = 0; i < m; ++i) {
        Correction<Scalar>& o = out[i0 + i];
        if (batch && batched >= 2 && (o.inside || policy == OutOfVolume::Extrapolate)) {
          o.pose = block[i];
        } else {
          o = correct(measured[i0 + i], policy, o.inside);
        }
      }
    }
  }

  /// The paper's orientation correction on angles (radians): measured (alpha, beta, gamma) at a
  /// measured position to corrected angles via M~ = M M*. Euler mode only.
  Vector3 correctPaperAngles(const Vector3& measured_position, const Vector3& measured_angles) const {
    const Vector3 r = errorAt(measured_position).template tail<3>();
    return anglesFromPaperMatrix(paperMatrix(measured_angles[0], measured_angles[1], measured_angles[2]) *
                                 paperMatrix(r[0], r[1], r[2]));
  }

  template <typename Other>
  Calibration<Other> cast() const {
    CalibrationParts<Other> q;
    q.order = p_.order;
    q.basis = p_.basis;
    q.rotation = p_.rotation;
    q.length_unit = p_.length_unit;
    q.normalization = p_.normalization.template cast<Other>();
    q.coefficients = p_.coefficients.template cast<Other>();
    q.field = std::visit([](const auto& f) -> Field<Other> { return f.template cast<Other>(); }, p_.field);
    q.volume = p_.volume.template cast<Other>();
    if (p_.registration) q.registration = p_.registration->template cast<Other>();
    q.provenance = p_.provenance;
    q.error_model = p_.error_model;
    if (p_.compiled) q.compiled = std::make_shared<const TricubicLattice<Other>>(p_.compiled->template cast<Other>());
    q.compiled_exact_members = p_.compiled_exact_members;
    q.not_compiled = p_.not_compiled;
    return Calibration<Other>(std::move(q));
  }

 private:
  /// The batch path covers the polynomial part alone (other models: their own correction per reading).
  bool batchable() const { return p_.field.index() == 0; }
  detail::PolynomialBatchView<Scalar> batchView() const {
    return {p_.coefficients.data(), basis_.exponents().data(), basis_.size(), p_.order, p_.basis, p_.rotation,
            p_.normalization.center, inverse_half_extent_};
  }

  /// The reading with the six error values e applied.
  Pose<Scalar> applyError(const Pose<Scalar>& measured, const Eigen::Matrix<Scalar, 6, 1>& e) const {
    Pose<Scalar> out;
    out.position = measured.position + e.template head<3>();
    out.orientation = correctOrientation(measured.orientation, e.template tail<3>());
    return out;
  }

  Quaternion correctOrientation(const Quaternion& measured, const Vector3& r) const {
    switch (p_.rotation) {
      case RotationMode::RotVec: {
        Quaternion q = expRotation(r) * measured;
        // A unit reading stays unit to rounding: one Newton step for 1/|q| from 1 is exact then
        // (error (3/8) d^2 for |q|^2 = 1 + d); any other reading is normalised exactly.
        const Scalar n2 = q.squaredNorm(), d = n2 - Scalar(1);
        if (d * d < Scalar(2) * Eigen::NumTraits<Scalar>::epsilon()) q.coeffs() *= Scalar(1.5) - Scalar(0.5) * n2;
        else q.normalize();
        return q;
      }
      case RotationMode::Euler: {
        // M~ = M M* with M = R^T, so R~ = M*^T R: the error rotation acts on the tracker side.
        const Eigen::Matrix<Scalar, 3, 3> r_corr = paperMatrix(r[0], r[1], r[2]).transpose() * measured.toRotationMatrix();
        return Quaternion(r_corr).normalized();
      }
      case RotationMode::None: break;
    }
    return measured;
  }

  Parts p_;
  PolynomialBasis basis_;
  Vector3 inverse_half_extent_;  ///< of the normalisation, so that errorAt multiplies
  /// The single-reading AVX2 + FMA kernel for this order (null: the generic loop) and the
  /// coefficients it reads, 8 lanes a term.
  detail::PolynomialSumKernel sum_kernel_ = nullptr;
  detail::PolynomialPoseKernel<Scalar> pose_kernel_ = nullptr;  ///< the whole correction, for a polynomial alone
  detail::CompiledPoseKernel<Scalar> compiled_kernel_ = nullptr;  ///< the whole correction, for a compiled form alone
  detail::PolynomialPoseView<Scalar> poseView() const {
    return {paddedCoefficients(), p_.basis, p_.rotation, p_.normalization.center, inverse_half_extent_};
  }
  /// (A vector of an over-aligned type: C++17's allocator keeps every copy on 32 bytes.)
  std::vector<detail::PaddedTerm<Scalar>> padded_coefficients_;
  const Scalar* paddedCoefficients() const { return padded_coefficients_.empty() ? nullptr : padded_coefficients_.front().c; }
};

using Calibrationd = Calibration<double>;
using Calibrationf = Calibration<float>;

}  // namespace emtc
