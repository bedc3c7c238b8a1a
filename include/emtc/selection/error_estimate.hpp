// emtc: a fitted calibration's error model (calibration/error_model.hpp) from held-out errors.
#pragma once

#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include "emtc/calibration/error_model.hpp"
#include "emtc/selection/cross_validation.hpp"

namespace emtc {

/// rms of |rotation error| from its mean, for an isotropic Gaussian error in 3-D (a Maxwell
/// distribution: rms / mean = sqrt(3 pi / 8)); the cross-validation reports the mean angle.
inline double rmsFromMeanAngle(double mean) { return mean * std::sqrt(3 * EIGEN_PI / 8); }

/// The spec of the model a fit chose among `candidates`: by its label in the report (whose rows
/// may hold more than the candidates: a stacked ensemble, a robust refit); none when the chosen
/// row is not one of the candidates.
inline std::optional<ModelSpec> chosenSpec(const std::vector<ModelSpec>& candidates, const FitReport& report) {
  if (candidates.size() == 1) return candidates[0];
  if (report.chosen < 0 || std::size_t(report.chosen) >= report.candidates.size()) return std::nullopt;
  const std::string& want = report.candidates[std::size_t(report.chosen)].label;
  for (const ModelSpec& m : candidates)
    if (label(m) == want) return m;
  return std::nullopt;
}

/// `cal` (`spec` fitted to `table`, whose true poses are in the tracker frame) with its error
/// model, from a 5-fold cross-validation over single stations (not the selection's spatial
/// blocks: those hold out whole regions, which is how far a model extrapolates, not how wrong it
/// is between its stations). Five more fits of the one model. Without a usable cross-validation
/// (too few stations for the folds) `cal` comes back as it was.
/// Without `spec` (a stacked ensemble the selection built) the chosen row of `report` gives one
/// error for everywhere: its spatial-fold cross-validation, pessimistic between stations.
inline Calibrationd withHeldOutErrorModel(const Calibrationd& cal, const CalibrationTabled& table, const std::optional<ModelSpec>& spec,
                                          const FitOptions& options, const SelectionOptions& sel, const FitReport* report = nullptr) {
  if (!spec) {
    if (!report || report->chosen < 0 || std::size_t(report->chosen) >= report->candidates.size()) return cal;
    const FitReport::Candidate& row = report->candidates[std::size_t(report->chosen)];
    if (!std::isfinite(row.cv_rms_d)) return cal;
    ErrorModel m = errorModelFor(table, row.cv_rms_d, std::isfinite(row.cv_mean_angle) ? rmsFromMeanAngle(row.cv_mean_angle) : NAN,
                                 "the model selection's cross-validation (" + report->cv_scheme + ")");
    return m.valid() ? cal.withErrorModel(std::move(m)) : cal;
  }
  SelectionOptions cv = sel;
  cv.spatial = false;
  cv.folds = 5;
  cv.repeats = 1;
  const HeldOut h = heldOutErrors(table, foldSpec(*spec, cal), options, selectionFolds(table, cv), true);
  const FitReport::Candidate row = candidateRow(label(*spec), h);
  if (!std::isfinite(row.cv_rms_d)) return cal;
  const double rot = std::isfinite(row.cv_mean_angle) ? rmsFromMeanAngle(row.cv_mean_angle) : NAN;
  // Per station: a station a fold could not fit takes the table's rms (there is no better guess).
  std::vector<double> dp = h.d, dr = table.hasOrientation() ? h.angle : std::vector<double>{};
  for (double& v : dp) v = std::isfinite(v) ? v : row.cv_rms_d;
  for (double& v : dr) v = std::isfinite(v) ? v : rot;
  if (dr.size() != dp.size() || !std::isfinite(rot)) dr.clear();
  ErrorModel m = errorModelFor(table, row.cv_rms_d, rot, "5-fold cross-validation over stations", std::move(dp), std::move(dr));
  if (!m.valid()) return cal;
  return cal.withErrorModel(std::move(m));
}

}  // namespace emtc
