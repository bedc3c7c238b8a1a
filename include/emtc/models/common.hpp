// emtc: what every model's fit shares: the options that do not depend on the model, the
// training record (FitReport), the station errors all models fit, the calibrated volume of a
// table, and statistics of a calibration on a table.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "emtc/calibration/calibration.hpp"
#include "emtc/core/calibration_table.hpp"
#include "emtc/core/error.hpp"
#include "emtc/core/parallel.hpp"
#include "emtc/core/rotation.hpp"
#include "emtc/core/statistics.hpp"
#include "emtc/numerics/convex_hull.hpp"
#include "emtc/numerics/factor_cache.hpp"
#include "emtc/numerics/least_squares.hpp"
#include "emtc/numerics/polynomial_basis.hpp"

namespace emtc {

/// Settings of a fit that do not depend on the model (those are in the model's spec).
struct FitOptions {
  RotationMode rotation = RotationMode::RotVec;  ///< orientation model
  /// The calibrated volume is the stations' box and hull grown by this (length unit).
  double volume_margin = 0;
  /// Under `clamp`, corrections outside the volume are capped at the table's largest times
  /// (1 + this).
  double correction_headroom = 0.1;
  /// Euler mode: the paper assumes true orientation (0, 0, 0) at every station; a station whose
  /// true orientation is further than this from identity (radians) is refused.
  double euler_identity_tolerance = 1e-9;
  /// The whole report: residuals on the table it was fitted to, and a polynomial design's
  /// singular values (its condition). Cross-validation's fold fits leave them out: nothing reads
  /// them, and they cost a correction per training station and an SVD (the rank test stays).
  bool full_report = true;
  /// Hulls already made (selection shares one cache over every candidate's fold fits, whose
  /// stations are the same folds); null: each fit makes its own. The same planes either way.
  std::shared_ptr<HullCache> hulls = nullptr;
  /// Factorisations of the stations' rows already made (selection shares one cache over every
  /// candidate's fold fits: a grid size's smoothings all reduce the same stations); null: each fit
  /// makes its own. The same numbers either way.
  std::shared_ptr<FactorCache> factors = nullptr;
};

/// Farthest-point sampling: `count` of the rows of u, the first nearest the centroid, each next
/// the farthest from those taken. Deterministic.
inline std::vector<long> spreadSubset(const Eigen::Matrix<double, Eigen::Dynamic, 3>& u, long count) {
  const long m = u.rows();
  std::vector<long> out;
  if (count >= m) {
    for (long i = 0; i < m; ++i) out.push_back(i);
    return out;
  }
  const Eigen::RowVector3d mean = u.colwise().mean();
  long first = 0;
  (u.rowwise() - mean).rowwise().squaredNorm().minCoeff(&first);
  Eigen::VectorXd d = (u.rowwise() - u.row(first)).rowwise().squaredNorm();
  out.push_back(first);
  while (long(out.size()) < count) {
    long next = 0;
    d.maxCoeff(&next);
    out.push_back(next);
    d = d.cwiseMin((u.rowwise() - u.row(next)).rowwise().squaredNorm());
  }
  std::sort(out.begin(), out.end());
  return out;
}

/// What fitting learned, kept beside the calibration (and in its file), never inside it: design
/// facts, residuals on the calibration table, and the cross-validation a choice was made from.
struct FitReport {
  LeastSquaresReport design;
  ErrorStatistics residuals_before;  ///< measured vs true on the table
  ErrorStatistics residuals_after;   ///< corrected vs true on the table (training residuals)
  /// --order auto: the order chosen per output (dx, dy, dz, r0, r1, r2); empty for a fixed order.
  /// Output k uses the first termCount(order[k]) terms (the basis is graded); the rest are zero.
  std::vector<int> output_orders;
  /// --order auto: cross-validated RMS error (k-fold under clamp, or leave-one-out by PRESS: see
  /// order_cv) per candidate order (rows, from order 0) and output (columns); NaN where the
  /// order could not be fitted.
  std::vector<std::array<double, 6>> cv_rms;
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
    /// The selection criterion: mean |dd| of the held-out stations without the few that every
    /// model misses most (the same stations for every candidate; NaN: not cross-validated).
    double cv_score = std::numeric_limits<double>::quiet_NaN();
    /// Standard error of this candidate's score minus the best's (paired over the stations).
    double cv_se = std::numeric_limits<double>::quiet_NaN();
    /// Estimated cost of one correction (ns; calibration/cost.hpp), NaN when not fitted.
    double correction_ns = std::numeric_limits<double>::quiet_NaN();
    std::string note;  ///< why it was not chosen from: "too slow", "cannot be fitted", ...
  };
  /// A station that disagrees with its neighbours: every candidate's held-out error there is far
  /// above the table's typical one (a misplaced station, a reading near metal, a typo).
  struct SuspectStation {
    std::size_t index = 0;  ///< in the table
    long line = 0;          ///< line of the table's file (0: not from a file)
    double error = 0;       ///< median over candidates of its held-out |dd|
    double typical = 0;     ///< median over stations of that
    bool excluded = false;  ///< left out of the fit (the robust refit, see fitSelected)
  };
  std::vector<SuspectStation> suspects;
  std::string cv_scheme;  ///< e.g. "5-fold x 2, stations; held-out distance ..."
  std::vector<Candidate> candidates;
  int chosen = -1;   ///< index into candidates
  int folds = 0;     ///< k of the k-fold cross-validation
  /// The model and its settings as text (kernel, radius, nodes, ...), for the report.
  std::string settings;
};

/// A fit: the calibration the node will run, and the record of how it was made.
template <typename Scalar>
struct FitResult {
  Calibration<Scalar> calibration;
  FitReport report;
};

/// Applies `calibration` (as fitted) to every measured pose of `table`.
template <typename Scalar>
std::vector<Pose<Scalar>> correctTable(const Calibration<Scalar>& calibration, const CalibrationTable<Scalar>& table) {
  std::vector<Pose<Scalar>> out(table.size());
  parallelFor(taskCount(table.size()), [&](std::size_t task) {
    const std::size_t end = std::min(table.size(), (task + 1) * kRowsPerTask);
    for (std::size_t i = task * kRowsPerTask; i < end; ++i) out[i] = calibration.correct(table.stations[i].measured);
  });
  return out;
}

/// Errors of `estimates` against the table's true poses.
template <typename Scalar>
ErrorStatistics tableStatistics(const CalibrationTable<Scalar>& table, const std::vector<Pose<Scalar>>& estimates) {
  return errorStatistics(table.size(), table.hasOrientation(), [&](std::size_t i) {
    return std::pair<const Pose<Scalar>&, const Pose<Scalar>&>(table.stations[i].true_pose, estimates[i]);
  });
}

/// Measured-vs-true statistics of the table (no correction).
template <typename Scalar>
ErrorStatistics uncorrectedStatistics(const CalibrationTable<Scalar>& table) {
  return errorStatistics(table.size(), table.hasOrientation(), [&](std::size_t i) {
    const Station<Scalar>& s = table.stations[i];
    return std::pair<const Pose<Scalar>&, const Pose<Scalar>&>(s.true_pose, s.measured);
  });
}

/// Corrected-vs-true statistics of the table under `calibration` (as fitted).
template <typename Scalar>
ErrorStatistics correctedStatistics(const Calibration<Scalar>& calibration, const CalibrationTable<Scalar>& table) {
  return errorStatistics(table.size(), table.hasOrientation(), [&](std::size_t i) {
    const Station<Scalar>& s = table.stations[i];
    return std::pair<const Pose<Scalar>&, Pose<Scalar>>(s.true_pose, calibration.correct(s.measured));
  });
}

/// The report's training residuals (before and after) of `calibration` fitted to `table`,
/// unless options.full_report is off.
template <typename Scalar>
void addTrainingResiduals(FitReport& report, const Calibration<Scalar>& calibration, const CalibrationTable<Scalar>& table,
                          const FitOptions& options) {
  if (!options.full_report) return;
  report.residuals_before = uncorrectedStatistics(table);
  report.residuals_after = correctedStatistics(calibration, table);
}

/// How well a calibration's own uncertainty (Calibration::uncertaintyAt) describes its errors on
/// a table: the share of per-axis errors (true minus corrected error values: dx, dy, dz and the
/// rotation-vector components) within one and two predicted standard deviations. A calibrated
/// Gaussian uncertainty gives about 68% and 95%.
struct UncertaintyCoverage {
  std::size_t points = 0;  ///< with an uncertainty (0: the model has none)
  double position_1sigma = 0, position_2sigma = 0;
  double rotation_1sigma = 0, rotation_2sigma = 0;  ///< NaN without orientation
};

template <typename Scalar>
UncertaintyCoverage uncertaintyCoverage(const Calibration<Scalar>& cal, const CalibrationTable<Scalar>& table, OutOfVolume policy,
                                        const FitOptions& options = {}) {
  UncertaintyCoverage c;
  const bool rot = table.hasOrientation() && cal.rotationMode() != RotationMode::None;
  std::size_t p1 = 0, p2 = 0, r1 = 0, r2 = 0;
  Scalar b[6];
  for (const auto& s : table.stations) {
    const auto sd = cal.uncertaintyAt(s.measured.position);
    const ErrorValues<Scalar> ev = cal.errorFor(s.measured.position, policy);
    if (!sd || !ev.kept) continue;
    ++c.points;
    stationTargets(table, s, rot ? RotationMode::RotVec : RotationMode::None, options, b);
    for (int a = 0; a < (rot ? 6 : 3); ++a) {
      const double z = std::abs(double(b[a] - ev.e[a])) / std::max(double((*sd)[a]), 1e-300);
      (a < 3 ? p1 : r1) += z <= 1 ? 1 : 0;
      (a < 3 ? p2 : r2) += z <= 2 ? 1 : 0;
    }
  }
  const double n = double(std::max<std::size_t>(1, c.points));
  c.position_1sigma = double(p1) / (3 * n);
  c.position_2sigma = double(p2) / (3 * n);
  c.rotation_1sigma = rot ? double(r1) / (3 * n) : std::numeric_limits<double>::quiet_NaN();
  c.rotation_2sigma = rot ? double(r2) / (3 * n) : std::numeric_limits<double>::quiet_NaN();
  return c;
}

/// Refuses a table that no fit in `mode` can use.
template <typename Scalar>
void checkTable(const CalibrationTable<Scalar>& table, RotationMode mode) {
  if (mode != RotationMode::None && !table.hasOrientation()) {
    throw FitError(table.source + ": rotation mode '" + std::string(toString(mode)) +
                   "' needs orientation columns (quaternions or seed angles); use --rotation none");
  }
  if (table.size() == 0) throw FitError(table.source + ": the calibration table has no stations");
}

/// Bounding box of the measured station positions (the calibration box).
template <typename Scalar>
Eigen::AlignedBox<Scalar, 3> measuredBox(const CalibrationTable<Scalar>& table) {
  Eigen::AlignedBox<Scalar, 3> box;
  for (const auto& s : table.stations) box.extend(s.measured.position);
  return box;
}

/// The calibration box's normalisation to [-1, 1]^3.
template <typename Scalar>
BoxNormalization<Scalar> boxNormalization(const CalibrationTable<Scalar>& table) {
  const Eigen::AlignedBox<Scalar, 3> box = measuredBox(table);
  return BoxNormalization<Scalar>::fromBox(box.min(), box.max());
}

/// The six fitted quantities of one station, into b[0..6): true - measured position, and the
/// orientation error (rotation vector of R_true R_meas^T, or the paper's negated measured angles).
template <typename Scalar>
void stationTargets(const CalibrationTable<Scalar>& table, const Station<Scalar>& s, RotationMode mode,
                    const FitOptions& options, Scalar* b) {
  using Vector3 = Eigen::Matrix<Scalar, 3, 1>;
  const Vector3 dp = s.true_pose.position - s.measured.position;
  b[0] = dp.x();
  b[1] = dp.y();
  b[2] = dp.z();
  if (mode == RotationMode::RotVec) {
    // Error rotation on the tracker side: R_true = E R_meas.
    const Vector3 w = logRotation(Eigen::Quaternion<Scalar>(s.true_pose.orientation * s.measured.orientation.conjugate()));
    b[3] = w.x();
    b[4] = w.y();
    b[5] = w.z();
  } else if (mode == RotationMode::Euler) {
    if (double(rotationAngle(s.true_pose.orientation, Eigen::Quaternion<Scalar>::Identity())) >
        options.euler_identity_tolerance) {
      throw FitError(table.source + ":" + std::to_string(s.line) +
                     ": rotation mode 'euler' is the seed's method and needs true orientation (0,0,0) "
                     "at every station; use --rotation rotvec for other true orientations");
    }
    // Paper: fit the angle errors true - measured = -measured angles.
    const Vector3 a = paperAnglesFromRotation(s.measured.orientation);
    b[3] = -a.x();
    b[4] = -a.y();
    b[5] = -a.z();
  }
}

/// The calibrated volume of a table: box and hull of the measured positions, the margin, and the
/// largest corrections its stations ask for (with options.correction_headroom).
template <typename Scalar>
CalibratedVolume<Scalar> calibratedVolume(const CalibrationTable<Scalar>& table, RotationMode mode, const FitOptions& options) {
  CalibratedVolume<Scalar> v;
  v.box = measuredBox(table);
  std::vector<Eigen::Vector3d> points;
  points.reserve(table.size());
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  double max_dp = 0, max_dr = 0;
  Scalar b[6] = {0, 0, 0, 0, 0, 0};
  for (const auto& s : table.stations) {
    points.push_back(s.measured.position.template cast<double>());
    center += points.back();
    stationTargets(table, s, mode, options, b);
    max_dp = std::max(max_dp, std::sqrt(double(b[0] * b[0] + b[1] * b[1] + b[2] * b[2])));
    max_dr = std::max(max_dr, std::sqrt(double(b[3] * b[3] + b[4] * b[4] + b[5] * b[5])));
  }
  v.hull = options.hulls ? options.hulls->planes(points) : convexHullPlanes(points);
  v.hull_center = (center / double(std::max<std::size_t>(1, table.size()))).template cast<Scalar>();
  v.margin = options.volume_margin;
  v.max_position_correction = max_dp * (1 + options.correction_headroom);
  v.max_rotation_correction = max_dr * (1 + options.correction_headroom);
  return v;
}

/// The stations as the scattered-data fits (grid, look-up, RBF) use them: normalised measured
/// positions u and the six station errors b.
template <typename Scalar>
struct ScatteredData {
  BoxNormalization<Scalar> normalization;
  Eigen::Matrix<Scalar, Eigen::Dynamic, 3, Eigen::RowMajor> u;
  Eigen::Matrix<Scalar, Eigen::Dynamic, 6, Eigen::RowMajor> b;

  ScatteredData(const CalibrationTable<Scalar>& table, RotationMode mode, const FitOptions& options)
      : normalization(boxNormalization(table)) {
    const long m = long(table.size());
    u.resize(m, 3);
    b.setZero(m, 6);
    for (long i = 0; i < m; ++i) {
      const Station<Scalar>& s = table.stations[std::size_t(i)];
      u.row(i) = normalization.normalise(s.measured.position).transpose();
      stationTargets(table, s, mode, options, b.row(i).data());
    }
  }
};

/// The calibration of a scattered-data model: its field over a polynomial part of `order` (zero
/// coefficients unless given: an RBF's tail), the table's volume; and the report's residuals.
template <typename Scalar, typename F>
FitResult<Scalar> scatteredFit(const CalibrationTable<Scalar>& table, const ScatteredData<Scalar>& d, const FitOptions& options,
                               F field, FitReport report, const std::string& label, int order = 0,
                               const typename Calibration<Scalar>::Coefficients* c = nullptr,
                               BasisType basis = BasisType::Monomial) {
  CalibrationParts<Scalar> parts;
  parts.order = order;
  parts.basis = basis;
  parts.rotation = options.rotation;
  parts.length_unit = table.length_unit;
  parts.normalization = d.normalization;
  parts.coefficients = c ? *c : Calibration<Scalar>::Coefficients::Zero(termCount(order), 6);
  parts.field = std::move(field);
  parts.volume = calibratedVolume(table, options.rotation, options);
  FitResult<Scalar> out{Calibration<Scalar>(std::move(parts)), std::move(report)};
  addTrainingResiduals(out.report, out.calibration, table, options);
  out.report.settings = label;
  return out;
}

}  // namespace emtc
