// emtc: cross-validation of a model on the calibration table alone, and choosing among
// candidates by it in a way a few extreme stations, one lucky fold split or a costly model
// cannot decide:
//   * folds: spatial blocks matched to the volume (spatial_folds.hpp), repeated over several
//     seeded splits, each station's held-out error averaged over the repeats;
//   * criterion: the mean held-out |dd| without the stations every candidate misses most (the
//     `trim` share with the largest median-over-candidates error; the same stations for all);
//   * one-standard-error rule: among the candidates whose score is within one paired standard
//     error of the best, the cheapest to run (calibration/cost.hpp), then the best scored;
//   * cost: candidates whose estimated correction cost exceeds max_correction_ns are not chosen.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <vector>

#include "emtc/calibration/cost.hpp"
#include "emtc/models/model_spec.hpp"
#include "emtc/selection/folds.hpp"
#include "emtc/selection/spatial_folds.hpp"

namespace emtc {

struct SelectionOptions {
  int folds = 5;           ///< k of k-fold (capped at the number of stations or blocks)
  int repeats = 2;         ///< fold splits averaged (each a fresh seeded split)
  unsigned seed = 1;       ///< fold assignment: seeded, so a table always gives the same choice
  bool spatial = true;     ///< blocks matched to the volume (false: single stations)
  double trim = 0.1;       ///< share of stations left out of the criterion (see the file comment)
  bool one_se = true;      ///< the cheapest candidate within one standard error of the best
  /// Candidates estimated to cost more per correction are not chosen (ns; default: the node keeps
  /// more than 100,000 transforms/s, README "Performance"); <= 0: no limit.
  double max_correction_ns = 5000;
  int max_order = 7;       ///< polynomial and ridge candidates up to this order
  int auto_max_order = 7;  ///< the "polynomial auto" candidate's highest order (--max-order)
};

/// One candidate's cross-validation: each station's held-out errors (averaged over the repeats)
/// and its held-out predicted error values (the six outputs; averaged too), for stacking.
struct HeldOut {
  std::vector<double> d, angle;               ///< |dd| and rotation error per station (NaN: not fitted)
  Eigen::Matrix<double, Eigen::Dynamic, 6> e;  ///< predicted (dx, dy, dz, r0, r1, r2) per station
  bool fitted = false;
};

/// The folds of each repeat under `sel`.
template <typename Scalar>
std::vector<std::vector<int>> selectionFolds(const CalibrationTable<Scalar>& table, const SelectionOptions& sel, FoldPlan* plan_out = nullptr) {
  const int k = std::max(2, std::min<int>(sel.folds, int(table.size())));
  FoldPlan plan;
  if (sel.spatial) plan = planFolds(table, k, sel.seed);
  if (plan_out) *plan_out = plan;
  std::vector<std::vector<int>> out;
  for (int r = 0; r < std::max(1, sel.repeats); ++r) out.push_back(plannedFolds(table, plan, k, sel.seed + 7919u * unsigned(r)));
  return out;
}

/// Held-out errors of `spec` over the given fold splits: each station corrected by the model
/// fitted without its fold, under out_of_volume clamp as the node would.
template <typename Scalar>
HeldOut heldOutErrors(const CalibrationTable<Scalar>& table, const ModelSpec& spec, const FitOptions& options,
                      const std::vector<std::vector<int>>& splits) {
  HeldOut h;
  const std::size_t m = table.size();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  h.d.assign(m, 0);
  h.angle.assign(m, table.hasOrientation() ? 0 : nan);
  h.e = Eigen::Matrix<double, Eigen::Dynamic, 6>::Zero(long(m), 6);
  for (const auto& fold : splits) {
    const bool fitted = forEachHeldOut(
        table, fold, [&](const CalibrationTable<Scalar>& train) { return fitModel(train, spec, options).calibration; },
        [&](const Calibration<Scalar>& cal, std::size_t i) {
          const Station<Scalar>& s = table.stations[i];
          const ErrorValues<Scalar> ev = cal.errorFor(s.measured.position, OutOfVolume::Clamp);
          const Pose<Scalar> c = cal.correct(s.measured, OutOfVolume::Clamp).pose;
          h.d[i] += double((c.position - s.true_pose.position).norm());
          if (table.hasOrientation()) h.angle[i] += double(rotationAngle(c.orientation, s.true_pose.orientation));
          h.e.row(long(i)) += ev.e.template cast<double>().transpose();
        });
    if (!fitted) {
      h.d.assign(m, nan);
      return h;
    }
  }
  const double r = double(splits.size());
  for (std::size_t i = 0; i < m; ++i) {
    h.d[i] /= r;
    h.angle[i] /= r;
    if (!std::isfinite(h.d[i])) h.d[i] = nan;
  }
  h.e /= r;
  h.fitted = std::all_of(h.d.begin(), h.d.end(), [](double v) { return std::isfinite(v); });
  return h;
}

/// The report row of held-out errors.
inline FitReport::Candidate candidateRow(const std::string& label, const HeldOut& h) {
  FitReport::Candidate out;
  out.label = label;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  out.cv_mean_d = out.cv_rms_d = out.cv_p95_d = out.cv_mean_angle = nan;
  if (!h.fitted) return out;
  const Summary sd = summarise(h.d);
  out.cv_mean_d = sd.mean;
  out.cv_rms_d = sd.rms;
  out.cv_p95_d = sd.p95;
  if (std::isfinite(h.angle.empty() ? nan : h.angle[0])) out.cv_mean_angle = summarise(h.angle).mean;
  return out;
}

/// Cross-validated errors of `spec` under `sel` (its folds, repeats); NaN statistics when a fold
/// cannot be fitted (too few stations for the model, ...).
template <typename Scalar>
FitReport::Candidate crossValidate(const CalibrationTable<Scalar>& table, const ModelSpec& spec, const FitOptions& options,
                                   const SelectionOptions& sel) {
  return candidateRow(label(spec), heldOutErrors(table, spec, options, selectionFolds(table, sel)));
}

/// What the robust criterion makes of the candidates' held-out errors: each one's score and
/// paired standard error against the best, the stations left out, and the suspect stations.
struct RobustScores {
  std::vector<double> score, se;
  std::vector<char> kept;               ///< stations the score uses
  std::vector<double> station_error;    ///< median over candidates of each station's held-out |dd|
  std::vector<std::size_t> suspects;    ///< stations far above the typical error
  int best = -1;
};

inline RobustScores robustScores(const std::vector<HeldOut>& h, double trim) {
  RobustScores r;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  r.score.assign(h.size(), nan);
  r.se.assign(h.size(), nan);
  std::vector<std::size_t> ok;
  for (std::size_t c = 0; c < h.size(); ++c)
    if (h[c].fitted) ok.push_back(c);
  if (ok.empty()) return r;
  const std::size_t m = h[ok[0]].d.size();
  r.station_error.resize(m);
  std::vector<double> v(ok.size());
  for (std::size_t i = 0; i < m; ++i) {
    for (std::size_t c = 0; c < ok.size(); ++c) v[c] = h[ok[c]].d[i];
    std::nth_element(v.begin(), v.begin() + long(v.size() / 2), v.end());
    r.station_error[i] = v[v.size() / 2];
  }
  // Leave out the ceil(trim m) stations with the largest median error (the same for everyone).
  std::vector<std::size_t> order(m);
  for (std::size_t i = 0; i < m; ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return r.station_error[a] > r.station_error[b]; });
  const std::size_t drop = std::min<std::size_t>(m - 1, std::size_t(std::ceil(std::max(0.0, trim) * double(m))));
  r.kept.assign(m, 1);
  for (std::size_t j = 0; j < drop; ++j) r.kept[order[j]] = 0;
  const double kept_n = double(m - drop);
  for (std::size_t c : ok) {
    double s = 0;
    for (std::size_t i = 0; i < m; ++i)
      if (r.kept[i]) s += h[c].d[i];
    r.score[c] = s / kept_n;
    if (r.best < 0 || r.score[c] < r.score[std::size_t(r.best)]) r.best = int(c);
  }
  for (std::size_t c : ok) {
    // Paired: the spread of this candidate's minus the best's error, station by station.
    double mean = 0, sq = 0;
    for (std::size_t i = 0; i < m; ++i)
      if (r.kept[i]) mean += h[c].d[i] - h[std::size_t(r.best)].d[i];
    mean /= kept_n;
    for (std::size_t i = 0; i < m; ++i)
      if (r.kept[i]) sq += std::pow(h[c].d[i] - h[std::size_t(r.best)].d[i] - mean, 2);
    r.se[c] = kept_n > 1 ? std::sqrt(sq / (kept_n - 1) / kept_n) : 0;
  }
  // Suspects: a robust outlier rule on the log station errors (errors are positive and heavy
  // tailed): more than 3.5 MAD-sigmas above the median.
  std::vector<double> e(m);
  for (std::size_t i = 0; i < m; ++i) e[i] = std::log(std::max(r.station_error[i], 1e-300));
  std::vector<double> w = e;
  std::nth_element(w.begin(), w.begin() + long(m / 2), w.end());
  const double med = w[m / 2];
  for (auto& x : w) x = std::abs(x - med);
  std::nth_element(w.begin(), w.begin() + long(m / 2), w.end());
  const double sigma = 1.4826 * w[m / 2];
  for (std::size_t i = 0; i < m; ++i)
    if (m >= 8 && e[i] > med + 3.5 * sigma) r.suspects.push_back(i);
  return r;
}

/// Cross-validates every candidate (see the file comment), fits the one chosen to the whole
/// table, and records the table it chose from, the fold scheme and the suspect stations.
template <typename Scalar>
FitResult<Scalar> fitSelected(const CalibrationTable<Scalar>& table, const std::vector<ModelSpec>& candidates,
                              const FitOptions& options, const SelectionOptions& sel) {
  checkTable(table, options.rotation);
  if (candidates.empty()) throw FitError(table.source + ": no model can be fitted to " + std::to_string(table.size()) + " stations");
  const std::size_t n = candidates.size();
  // Every candidate on the whole table first: its cost decides whether it is cross-validated.
  std::vector<std::optional<FitResult<Scalar>>> full(n);
  parallelFor(n, [&](std::size_t i) {
    try {
      full[i] = fitModel(table, candidates[i], options);
    } catch (const FitError&) {
    }
  });
  std::vector<FitReport::Candidate> rows(n);
  std::vector<char> eligible(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    rows[i] = candidateRow(label(candidates[i]), HeldOut{});
    if (!full[i]) {
      rows[i].note = "cannot be fitted";
      continue;
    }
    rows[i].correction_ns = estimatedCorrectionNs(full[i]->calibration);
    if (sel.max_correction_ns > 0 && rows[i].correction_ns > sel.max_correction_ns) rows[i].note = "too slow";
    else eligible[i] = 1;
  }
  FoldPlan plan;
  const std::vector<std::vector<int>> splits = selectionFolds(table, sel, &plan);
  std::vector<HeldOut> held(n);
  parallelFor(n, [&](std::size_t i) {
    if (eligible[i]) held[i] = heldOutErrors(table, foldSpec(candidates[i], full[i]->calibration), options, splits);
  });
  const RobustScores scores = robustScores(held, sel.trim);
  if (scores.best < 0) throw FitError(table.source + ": no candidate model could be cross-validated on " + std::to_string(table.size()) + " stations");
  int chosen = scores.best;
  for (std::size_t i = 0; i < n; ++i) {
    if (!held[i].fitted) {
      if (eligible[i]) rows[i].note = "a fold cannot be fitted";
      continue;
    }
    const double ns = rows[i].correction_ns;
    rows[i] = [&] { auto r = candidateRow(label(candidates[i]), held[i]); r.correction_ns = ns; return r; }();
    rows[i].cv_score = scores.score[i];
    rows[i].cv_se = scores.se[i];
    if (!sel.one_se || int(i) == chosen) continue;
    const std::size_t b = std::size_t(scores.best), c = std::size_t(chosen);
    const bool within = scores.score[i] <= scores.score[b] + scores.se[i];
    if (within && (ns < rows[c].correction_ns || (ns == rows[c].correction_ns && scores.score[i] < scores.score[c]))) chosen = int(i);
  }
  FitResult<Scalar> out = std::move(*full[std::size_t(chosen)]);
  out.report.candidates = rows;
  out.report.chosen = chosen;
  out.report.folds = std::max(2, std::min<int>(sel.folds, int(table.size())));
  out.report.cv_scheme = std::to_string(out.report.folds) + "-fold x " + std::to_string(std::max(1, sel.repeats)) + ", " +
                         plan.describe();
  for (std::size_t i : scores.suspects) {
    FitReport::SuspectStation s;
    s.index = i;
    s.line = table.stations[i].line;
    s.error = scores.station_error[i];
    std::vector<double> e = scores.station_error;
    std::nth_element(e.begin(), e.begin() + long(e.size() / 2), e.end());
    s.typical = e[e.size() / 2];
    out.report.suspects.push_back(s);
  }
  return out;
}

}  // namespace emtc
