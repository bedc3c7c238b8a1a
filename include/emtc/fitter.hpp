// emtc: fitting a polynomial calibration to a calibration table.
#pragma once

#include <cmath>
#include <string>
#include <vector>

#include "emtc/calibration.hpp"
#include "emtc/calibration_table.hpp"
#include "emtc/error.hpp"
#include "emtc/least_squares.hpp"
#include "emtc/monomial_basis.hpp"
#include "emtc/parallel.hpp"
#include "emtc/rotation.hpp"
#include "emtc/statistics.hpp"

namespace emtc {

struct FitOptions {
  int order = 3;                                 ///< total degree r of the polynomials
  RotationMode rotation = RotationMode::RotVec;  ///< orientation model
  /// Euler mode: the seed assumes true orientation (0, 0, 0) at every station; a station whose
  /// true orientation is further than this from identity (radians) is refused.
  double euler_identity_tolerance = 1e-9;
};

/// Applies `calibration` to every measured pose of `table`.
template <typename Scalar>
std::vector<Pose<Scalar>> correctTable(const Calibration<Scalar>& calibration,
                                       const CalibrationTable<Scalar>& table) {
  std::vector<Pose<Scalar>> out(table.size());
  parallelFor(taskCount(table.size()), [&](std::size_t task) {
    const std::size_t end = std::min(table.size(), (task + 1) * kRowsPerTask);
    for (std::size_t i = task * kRowsPerTask; i < end; ++i) out[i] = calibration.correct(table.stations[i].measured);
  });
  return out;
}

/// Errors of `estimates` against the table's true poses.
template <typename Scalar>
ErrorStatistics tableStatistics(const CalibrationTable<Scalar>& table,
                                const std::vector<Pose<Scalar>>& estimates) {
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

/// Corrected-vs-true statistics of the table under `calibration`.
template <typename Scalar>
ErrorStatistics correctedStatistics(const Calibration<Scalar>& calibration, const CalibrationTable<Scalar>& table) {
  return errorStatistics(table.size(), table.hasOrientation(), [&](std::size_t i) {
    const Station<Scalar>& s = table.stations[i];
    return std::pair<const Pose<Scalar>&, Pose<Scalar>>(s.true_pose, calibration.correct(s.measured));
  });
}

/// Fits position and orientation correction polynomials of options.order to the table.
/// Throws FitError for a table the order cannot be fitted to (too few stations, rank-deficient,
/// orientation asked for but absent, non-identity true orientation in Euler mode).
template <typename Scalar>
Calibration<Scalar> fitCalibration(const CalibrationTable<Scalar>& table, const FitOptions& options = {}) {
  using Vector3 = Eigen::Matrix<Scalar, 3, 1>;
  const MonomialBasis basis(options.order);
  const RotationMode mode = options.rotation;
  const std::string model = "a polynomial of order " + std::to_string(options.order);
  if (mode != RotationMode::None && !table.hasOrientation()) {
    throw FitError(table.source + ": rotation mode '" + std::string(toString(mode)) +
                   "' needs orientation columns (quaternions or seed angles); use --rotation none");
  }
  if (table.size() == 0) throw FitError(table.source + ": the calibration table has no stations");

  Eigen::AlignedBox<Scalar, 3> box;
  for (const auto& s : table.stations) box.extend(s.measured.position);
  const auto normalization = BoxNormalization<Scalar>::fromBox(box.min(), box.max());

  const int n = basis.size();
  const int k = mode == RotationMode::None ? 3 : 6;
  // Each chunk of stations has its own accumulator; merged in chunk order, so the result is the
  // same on any number of cores.
  const std::size_t tasks = taskCount(table.size());
  std::vector<StreamingLeastSquares<Scalar>> parts(tasks, StreamingLeastSquares<Scalar>(n, k));
  parallelFor(tasks, [&](std::size_t task) {
    BasisVector<Scalar> phi(n);
    Scalar b[6];
    const std::size_t end = std::min(table.size(), (task + 1) * kRowsPerTask);
    for (std::size_t i = task * kRowsPerTask; i < end; ++i) {
      const Station<Scalar>& s = table.stations[i];
      basis.evaluate(normalization.normalise(s.measured.position), phi.data());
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
        // Seed: fit the angle errors true - measured = -measured angles.
        const Vector3 a = seedAnglesFromRotation(s.measured.orientation);
        b[3] = -a.x();
        b[4] = -a.y();
        b[5] = -a.z();
      }
      parts[task].addRow(phi.data(), b);
    }
  });
  StreamingLeastSquares<Scalar>& ls = parts[0];
  for (std::size_t t = 1; t < tasks; ++t) ls.merge(parts[t]);

  FitSummary summary;
  const auto solution = ls.solve(&summary.design, model);
  typename Calibration<Scalar>::Coefficients c = Calibration<Scalar>::Coefficients::Zero(n, 6);
  c.leftCols(k) = solution;
  Calibration<Scalar> cal(options.order, mode, table.length_unit, normalization, c);
  cal.setVolume(box);
  summary.residuals_before = uncorrectedStatistics(table);
  summary.residuals_after = correctedStatistics(cal, table);
  cal.setFitSummary(summary);
  return cal;
}

}  // namespace emtc
