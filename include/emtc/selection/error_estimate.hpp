// emtc: a fitted calibration's error model (calibration/error_model.hpp) from held-out errors:
// the chosen candidate's cross-validation when the fit chose among several, else a k-fold
// cross-validation of the one model fitted (one more fit per fold).
#pragma once

#include <cmath>

#include "emtc/calibration/error_model.hpp"
#include "emtc/selection/cross_validation.hpp"

namespace emtc {

/// rms of |rotation error| from its mean, for an isotropic Gaussian error in 3-D (a Maxwell
/// distribution: rms / mean = sqrt(3 pi / 8)); the cross-validation reports the mean angle.
inline double rmsFromMeanAngle(double mean) { return mean * std::sqrt(3 * EIGEN_PI / 8); }

/// `cal` (fitted to `table`, whose true poses are in the tracker frame) with its error model.
/// Without a usable cross-validation (too few stations for the folds) `cal` comes back as it was.
inline Calibrationd withHeldOutErrorModel(const Calibrationd& cal, const FitReport& report, const CalibrationTabled& table,
                                          const ModelSpec& spec, const FitOptions& options, const SelectionOptions& sel) {
  FitReport::Candidate row;
  std::string source;
  if (report.chosen >= 0 && std::size_t(report.chosen) < report.candidates.size()) {
    row = report.candidates[std::size_t(report.chosen)];
    source = "cross-validation of the model chosen (" + (report.cv_scheme.empty() ? std::string("k-fold") : report.cv_scheme) + ")";
  } else {
    row = crossValidate(table, spec, options, sel);
    source = std::to_string(std::max(2, std::min<int>(sel.folds, int(table.size())))) + "-fold cross-validation";
  }
  if (!std::isfinite(row.cv_rms_d)) return cal;
  const double rot = std::isfinite(row.cv_mean_angle) ? rmsFromMeanAngle(row.cv_mean_angle) : NAN;
  ErrorModel m = errorModelFor(table, row.cv_rms_d, rot, source);
  if (!m.valid()) return cal;
  return cal.withErrorModel(std::move(m));
}

}  // namespace emtc
