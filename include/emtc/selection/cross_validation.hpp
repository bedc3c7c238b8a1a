// emtc: k-fold cross-validation of a model on the calibration table alone, and choosing the
// best of a list of candidates by it.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "emtc/models/model_spec.hpp"
#include "emtc/selection/folds.hpp"

namespace emtc {

struct SelectionOptions {
  int folds = 10;          ///< k of k-fold (capped at the number of stations)
  unsigned seed = 1;       ///< fold assignment: a fixed shuffle, so a table always gives the same choice
  int max_order = 7;       ///< polynomial and ridge candidates up to this order
  int auto_max_order = 7;  ///< the "polynomial auto" candidate's highest order (--max-order)
};

/// k-fold cross-validated errors of `spec`: each station corrected by the model fitted without
/// its fold, under out_of_volume clamp as the node would. NaN statistics when a fold cannot be
/// fitted (too few stations for the model, ...).
template <typename Scalar>
FitReport::Candidate crossValidate(const CalibrationTable<Scalar>& table, const ModelSpec& spec, const FitOptions& options,
                                   const SelectionOptions& sel) {
  FitReport::Candidate out;
  out.label = label(spec);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  out.cv_mean_d = out.cv_rms_d = out.cv_p95_d = out.cv_mean_angle = nan;
  const int k = std::max(2, std::min<int>(sel.folds, int(table.size())));
  std::vector<double> d(table.size(), nan), angle(table.size(), nan);
  const bool fitted = forEachHeldOut(
      table, k, sel.seed, [&](const CalibrationTable<Scalar>& train) { return fitModel(train, spec, options).calibration; },
      [&](const Calibration<Scalar>& cal, std::size_t i) {
        const Station<Scalar>& s = table.stations[i];
        const Pose<Scalar> c = cal.correct(s.measured, OutOfVolume::Clamp).pose;
        d[i] = double((c.position - s.true_pose.position).norm());
        if (table.hasOrientation()) angle[i] = double(rotationAngle(c.orientation, s.true_pose.orientation));
      });
  if (!fitted) return out;
  const Summary sd = summarise(d);
  out.cv_mean_d = sd.mean;
  out.cv_rms_d = sd.rms;
  out.cv_p95_d = sd.p95;
  if (table.hasOrientation()) out.cv_mean_angle = summarise(angle).mean;
  if (!std::isfinite(out.cv_mean_d)) out.cv_mean_d = nan;
  return out;
}

/// Cross-validates every candidate, fits the one with the lowest held-out mean |dd| to the
/// whole table, and records the table it chose from in the report.
template <typename Scalar>
FitResult<Scalar> fitSelected(const CalibrationTable<Scalar>& table, const std::vector<ModelSpec>& candidates,
                              const FitOptions& options, const SelectionOptions& sel) {
  checkTable(table, options.rotation);
  if (candidates.empty()) throw FitError(table.source + ": no model can be fitted to " + std::to_string(table.size()) + " stations");
  std::vector<FitReport::Candidate> rows(candidates.size());
  parallelFor(candidates.size(), [&](std::size_t i) { rows[i] = crossValidate(table, candidates[i], options, sel); });
  int best = -1;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    if (std::isfinite(rows[i].cv_mean_d) && (best < 0 || rows[i].cv_mean_d < rows[std::size_t(best)].cv_mean_d)) best = int(i);
  }
  if (best < 0) throw FitError(table.source + ": no candidate model could be cross-validated on " + std::to_string(table.size()) + " stations");
  FitResult<Scalar> out = fitModel(table, candidates[std::size_t(best)], options);
  out.report.candidates = rows;
  out.report.chosen = best;
  out.report.folds = std::max(2, std::min<int>(sel.folds, int(table.size())));
  return out;
}

}  // namespace emtc
