// emtc: cross-validation of a model on the calibration table alone, and choosing among
// candidates by it in a way a few extreme stations, one lucky fold split or a costly model
// cannot decide:
//   * folds: spatial blocks matched to the volume (spatial_folds.hpp), repeated over several
//     seeded splits, each station's held-out error averaged over the repeats;
//   * criterion: the mean held-out |dd| without the stations every candidate misses most (the
//     `trim` share with the largest median-over-candidates error; the same stations for all);
//   * one-standard-error rule: among the candidates whose score is within one paired standard
//     error of the best, those of the cheapest cost tier (calibration/cost.hpp; tiers of 4x
//     above 256 ns: below that a correction is negligible next to the node's per-transform
//     work, and 59 against 77 ns must not decide), then the best scored;
//   * cost: candidates whose estimated correction cost exceeds max_correction_ns are not chosen.
#pragma once

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <optional>
#include <string>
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
  bool ensemble = true;    ///< stacking of the best few as one more candidate
  /// Candidates estimated to cost more per correction are not chosen (ns; default: about the
  /// node's own work per transform, README "Performance"); <= 0: no limit.
  double max_correction_ns = 5000;
  int max_order = 7;       ///< polynomial and ridge candidates up to this order
  int auto_max_order = 7;  ///< the "polynomial auto" candidate's highest order (--max-order)
  /// The physics model as a candidate, with the transmitter's pose in the table's frame (the
  /// default: the origin, a table recorded in the tracker's own frame); none: not a candidate.
  /// A table whose stations straddle that transmitter cannot be fitted and is left out.
  std::optional<PhysicsSpec> physics = PhysicsSpec{};
  /// The chosen model refitted without the suspect stations when that cross-validates better.
  bool robust_refit = true;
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
/// fitted without its fold, under out_of_volume clamp as the node would. `parallel_folds`: the
/// folds are fitted on all cores (for a lone call; the same sums, split by split in order).
template <typename Scalar>
HeldOut heldOutErrors(const CalibrationTable<Scalar>& table, const ModelSpec& spec, const FitOptions& options,
                      const std::vector<std::vector<int>>& splits, bool parallel_folds = false) {
  HeldOut h;
  const std::size_t m = table.size();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  FitOptions fold_options = options;
  fold_options.full_report = false;
  // One task per (split, fold); each split's errors kept apart and added in split order.
  struct Task {
    std::size_t split;
    int fold;
  };
  std::vector<Task> tasks;
  for (std::size_t r = 0; r < splits.size(); ++r)
    for (const int f : nonEmptyFolds(splits[r])) tasks.push_back({r, f});
  std::vector<std::vector<double>> d(splits.size(), std::vector<double>(m, 0)), angle(d);
  std::vector<Eigen::Matrix<double, Eigen::Dynamic, 6>> e(splits.size(), Eigen::Matrix<double, Eigen::Dynamic, 6>::Zero(long(m), 6));
  std::vector<char> failed(tasks.size(), 0);
  auto run = [&](std::size_t t) {
    const std::vector<int>& fold = splits[tasks[t].split];
    const int f = tasks[t].fold;
    const std::size_t r = tasks[t].split;
    try {
      const Calibration<Scalar> cal = fitModel(stationsOutsideFold(table, fold, f), spec, fold_options).calibration;
      for (std::size_t i = 0; i < m; ++i) {
        if (fold[i] != f) continue;
        const Station<Scalar>& s = table.stations[i];
        const ErrorValues<Scalar> ev = cal.errorFor(s.measured.position, OutOfVolume::Clamp);
        const Pose<Scalar> c = cal.correct(s.measured, OutOfVolume::Clamp).pose;
        d[r][i] = double((c.position - s.true_pose.position).norm());
        if (table.hasOrientation()) angle[r][i] = double(rotationAngle(c.orientation, s.true_pose.orientation));
        e[r].row(long(i)) = ev.e.template cast<double>().transpose();
      }
    } catch (const FitError&) {  // too few stations for the model, a rank-deficient fold, ...
      failed[t] = 1;
    }
  };
  if (parallel_folds) {
    parallelFor(tasks.size(), run);
  } else {
    for (std::size_t t = 0; t < tasks.size(); ++t) {
      run(t);
      if (failed[t]) break;
    }
  }
  h.angle.assign(m, table.hasOrientation() ? 0 : nan);
  h.e = Eigen::Matrix<double, Eigen::Dynamic, 6>::Zero(long(m), 6);
  if (std::any_of(failed.begin(), failed.end(), [](char c) { return c != 0; })) {
    h.d.assign(m, nan);
    return h;
  }
  h.d.assign(m, 0);
  for (std::size_t r = 0; r < splits.size(); ++r) {
    for (std::size_t i = 0; i < m; ++i) {
      h.d[i] += d[r][i];
      if (table.hasOrientation()) h.angle[i] += angle[r][i];
    }
    h.e += e[r];
  }
  const double rs = double(splits.size());
  for (std::size_t i = 0; i < m; ++i) {
    h.d[i] /= rs;
    h.angle[i] /= rs;
    if (!std::isfinite(h.d[i])) h.d[i] = nan;
  }
  h.e /= rs;
  h.fitted = std::all_of(h.d.begin(), h.d.end(), [](double v) { return std::isfinite(v); });
  return h;
}

/// 0..n-1 by decreasing `work` (ties in index order): the order to hand tasks of that work to
/// parallelFor, longest first, so that no long task starts last.
inline std::vector<std::size_t> longestFirst(const std::vector<double>& work) {
  std::vector<std::size_t> order(work.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return work[a] > work[b] || (work[a] == work[b] && a < b); });
  return order;
}

/// Cost tier of an estimated correction cost: 0 below 256 ns, then one per factor of 4.
inline int costTier(double ns) { return ns < 256 ? 0 : 1 + int(std::floor(std::log(ns / 256) / std::log(4.0))); }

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
  const double limit = folds_detail::logOutlierLimit(e);
  for (std::size_t i = 0; i < m; ++i)
    if (m >= 8 && e[i] > limit) r.suspects.push_back(i);
  return r;
}

/// Convex weights (w >= 0, sum 1) of the members' predictions p[k] (rows: stations in `rows`,
/// columns: dx, dy, dz) that best fit the targets t in least squares: every subset of members
/// solved with the sum constraint by QR, the best one whose weights are all non-negative.
inline std::vector<double> simplexWeights(const std::vector<Eigen::MatrixXd>& p, const Eigen::MatrixXd& t, const std::vector<std::size_t>& rows) {
  const std::size_t k = p.size();
  std::vector<double> best_w(k, 0.0);
  double best = std::numeric_limits<double>::infinity();
  const long n = long(rows.size()) * 3;
  for (unsigned mask = 1; mask < (1u << k); ++mask) {
    std::vector<std::size_t> s;
    for (std::size_t j = 0; j < k; ++j)
      if (mask & (1u << j)) s.push_back(j);
    const std::size_t last = s.back();
    Eigen::MatrixXd a(n, long(s.size()) - 1);
    Eigen::VectorXd b(n);
    for (std::size_t r = 0; r < rows.size(); ++r)
      for (int c = 0; c < 3; ++c) {
        const long row = long(r) * 3 + c;
        b[row] = t(long(rows[r]), c) - p[last](long(rows[r]), c);
        for (std::size_t j = 0; j + 1 < s.size(); ++j) a(row, long(j)) = p[s[j]](long(rows[r]), c) - p[last](long(rows[r]), c);
      }
    std::vector<double> w(k, 0.0);
    double sum = 0;
    if (s.size() > 1) {
      const Eigen::VectorXd x = a.colPivHouseholderQr().solve(b);
      for (std::size_t j = 0; j + 1 < s.size(); ++j) w[s[j]] = x[long(j)], sum += x[long(j)];
    }
    w[last] = 1 - sum;
    if (std::any_of(w.begin(), w.end(), [](double v) { return v < 0 || !std::isfinite(v); })) continue;
    double cost = 0;
    for (std::size_t r : rows)
      for (int c = 0; c < 3; ++c) {
        double e = t(long(r), c);
        for (std::size_t j = 0; j < k; ++j) e -= w[j] * p[j](long(r), c);
        cost += e * e;
      }
    if (cost < best) best = cost, best_w = w;
  }
  return best_w;
}

/// Cross-validates every candidate (see the file comment), fits the one chosen to the whole
/// table, and records the table it chose from, the fold scheme and the suspect stations.
/// `fitted`, when given, receives every candidate's fit to the whole table (in the report's
/// order; none where it could not be fitted), so that a comparison need not refit them.
template <typename Scalar>
FitResult<Scalar> fitSelected(const CalibrationTable<Scalar>& table, const std::vector<ModelSpec>& candidates,
                              const FitOptions& given, const SelectionOptions& sel,
                              std::vector<std::optional<Calibration<Scalar>>>* fitted = nullptr) {
  checkTable(table, given.rotation);
  // Every candidate is fitted to the same folds: their stations' hulls, and the grids' QR of their
  // stations' rows, are made once.
  FitOptions options = given;
  if (!options.hulls) options.hulls = std::make_shared<HullCache>();
  if (!options.factors) options.factors = std::make_shared<FactorCache>();
  if (candidates.empty()) throw FitError(table.source + ": no model can be fitted to " + std::to_string(table.size()) + " stations");
  const std::size_t n = candidates.size();
  // Every candidate on the whole table first: its cost decides whether it is cross-validated.
  // The slowest families start first (the physics search, the Gaussian process's
  // hyperparameters, the RBFs' factorisations), and the cross-validation below takes the
  // candidates in the order of their measured fit times, so that no long fit starts last while
  // the other cores idle. Only the schedule: every candidate's result is its own.
  std::vector<std::optional<FitResult<Scalar>>> full(n);
  std::vector<double> fit_seconds(n, 0), guess(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    const std::string f = family(candidates[i]);
    guess[i] = f == "physics" ? 3 : f == "gp" ? 2 : f == "rbf" ? 1 : 0;
  }
  const std::vector<std::size_t> first = longestFirst(guess);
  parallelFor(n, [&](std::size_t t) {
    const std::size_t i = first[t];
    const auto start = std::chrono::steady_clock::now();
    try {
      full[i] = fitModel(table, candidates[i], options);
    } catch (const FitError&) {
    }
    fit_seconds[i] = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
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
  const std::vector<std::size_t> slowest = longestFirst(fit_seconds);
  parallelFor(n, [&](std::size_t t) {
    const std::size_t i = slowest[t];
    if (eligible[i]) held[i] = heldOutErrors(table, foldSpec(candidates[i], full[i]->calibration), options, splits);
  });
  RobustScores scores = robustScores(held, sel.trim);
  // Stacking: the best-scored candidate of up to four families, combined with convex weights
  // fitted to their held-out predictions; its own held-out errors cross-fitted (the weights of
  // each fold from the other folds' stations), so that it competes on equal terms.
  std::vector<ModelSpec> all = candidates;
  if (sel.ensemble && scores.best >= 0) {
    std::vector<std::size_t> pool;
    std::vector<std::string> families;
    std::vector<std::size_t> by_score;
    for (std::size_t i = 0; i < n; ++i)
      if (held[i].fitted) by_score.push_back(i);
    std::sort(by_score.begin(), by_score.end(), [&](std::size_t a, std::size_t b) { return scores.score[a] < scores.score[b]; });
    for (std::size_t i : by_score) {
      const std::string fam = family(candidates[i]);
      if (std::find(families.begin(), families.end(), fam) != families.end()) continue;
      families.push_back(fam);
      pool.push_back(i);
      if (pool.size() == 4) break;
    }
    if (pool.size() >= 2) {
      const std::size_t m = table.size();
      Eigen::MatrixXd t(long(m), 6);
      Scalar b6[6];
      for (std::size_t i = 0; i < m; ++i) {
        stationTargets(table, table.stations[i], options.rotation, options, b6);
        for (int c = 0; c < 6; ++c) t(long(i), c) = double(b6[c]);
      }
      std::vector<Eigen::MatrixXd> p;
      for (std::size_t i : pool) p.push_back(held[i].e);
      std::vector<std::size_t> kept;
      for (std::size_t i = 0; i < m; ++i)
        if (scores.kept[i]) kept.push_back(i);
      const std::vector<int>& fold = splits[0];
      HeldOut h;
      h.e = Eigen::Matrix<double, Eigen::Dynamic, 6>::Zero(long(m), 6);
      h.d.assign(m, 0);
      h.angle.assign(m, std::numeric_limits<double>::quiet_NaN());
      for (const int f : nonEmptyFolds(fold)) {
        std::vector<std::size_t> train;
        for (std::size_t i : kept)
          if (fold[i] != f) train.push_back(i);
        const std::vector<double> w = simplexWeights(p, t, train);
        for (std::size_t i = 0; i < m; ++i)
          if (fold[i] == f)
            for (std::size_t j = 0; j < pool.size(); ++j) h.e.row(long(i)) += w[j] * p[j].row(long(i));
      }
      for (std::size_t i = 0; i < m; ++i) {
        const Station<Scalar>& s = table.stations[i];
        h.d[i] = (t.row(long(i)).head<3>() - h.e.row(long(i)).head<3>()).norm();
        if (table.hasOrientation()) {
          const Eigen::Quaterniond corrected = options.rotation == RotationMode::None
                                                   ? s.measured.orientation.template cast<double>()
                                                   : (expRotation(Eigen::Vector3d(h.e.row(long(i)).tail<3>().transpose())) *
                                                      s.measured.orientation.template cast<double>());
          h.angle[i] = rotationAngle(corrected, s.true_pose.orientation.template cast<double>());
        }
      }
      h.fitted = true;
      const std::vector<double> w = simplexWeights(p, t, kept);
      EnsembleSpec spec;
      std::vector<Calibration<Scalar>> members;
      for (std::size_t j = 0; j < pool.size(); ++j) {
        if (w[j] <= 0) continue;
        spec.members.push_back(candidates[pool[j]]);
        spec.weights.push_back(w[j]);
        members.push_back(full[pool[j]]->calibration);
      }
      if (members.size() >= 2 && options.rotation != RotationMode::Euler) {
        const ScatteredData<Scalar> d(table, options.rotation, options);
        FitReport report;
        report.design.rows = long(m);
        full.push_back(scatteredFit(table, d, options, EnsembleField<Scalar>(std::move(members), spec.weights, d.normalization),
                                    std::move(report), spec.label()));
        all.push_back(spec);
        held.push_back(h);
        FitReport::Candidate row = candidateRow(spec.label(), HeldOut{});
        row.correction_ns = estimatedCorrectionNs(full.back()->calibration);
        eligible.push_back(1);
        if (sel.max_correction_ns > 0 && row.correction_ns > sel.max_correction_ns) {
          row.note = "too slow";
          eligible.back() = 0;
          held.back() = HeldOut{};
        }
        rows.push_back(row);
        scores = robustScores(held, sel.trim);
      }
    }
  }
  const std::size_t n_all = all.size();
  if (scores.best < 0) throw FitError(table.source + ": no candidate model could be cross-validated on " + std::to_string(table.size()) + " stations");
  int chosen = scores.best;
  for (std::size_t i = 0; i < n_all; ++i) {
    if (!held[i].fitted) {
      if (eligible[i]) rows[i].note = "a fold cannot be fitted";
      continue;
    }
    const double ns = rows[i].correction_ns;
    rows[i] = [&] { auto r = candidateRow(label(all[i]), held[i]); r.correction_ns = ns; return r; }();
    rows[i].cv_score = scores.score[i];
    rows[i].cv_se = scores.se[i];
    if (!sel.one_se || int(i) == chosen) continue;
    const std::size_t b = std::size_t(scores.best), c = std::size_t(chosen);
    const bool within = scores.score[i] <= scores.score[b] + scores.se[i];
    const int tier = costTier(ns), chosen_tier = costTier(rows[c].correction_ns);
    if (within && (tier < chosen_tier || (tier == chosen_tier && scores.score[i] < scores.score[c]))) chosen = int(i);
  }
  if (fitted) {
    fitted->clear();
    for (const auto& f : full) fitted->push_back(f ? std::optional<Calibration<Scalar>>(f->calibration) : std::nullopt);
  }
  // Robust refit: the chosen model fitted without the suspect stations (a redescending weight:
  // zero beyond the outlier limit), cross-validated on the same folds, and kept only when its
  // held-out error on the other stations is lower by more than its paired standard error. A
  // station that disagrees with its neighbours because it was mis-surveyed drags the fit; one
  // that sits next to metal is real distortion, and then leaving it out does not help.
  std::optional<FitResult<Scalar>> robust;
  if (sel.robust_refit && !scores.suspects.empty() && scores.suspects.size() * 4 < table.size()) {
    std::vector<char> suspect(table.size(), 0);
    for (std::size_t i : scores.suspects) suspect[i] = 1;
    const CalibrationTable<Scalar> trimmed = selectStations(table, [&](std::size_t i) { return !suspect[i]; });
    std::vector<std::vector<int>> trimmed_splits;
    for (const auto& fold : splits) {
      std::vector<int> f;
      for (std::size_t i = 0; i < table.size(); ++i)
        if (!suspect[i]) f.push_back(fold[i]);
      trimmed_splits.push_back(f);
    }
    const std::size_t c = std::size_t(chosen);
    const HeldOut h = heldOutErrors(trimmed, foldSpec(all[c], full[c]->calibration), options, trimmed_splits, true);
    if (h.fitted) {
      std::vector<double> diff;
      for (std::size_t i = 0, j = 0; i < table.size(); ++i) {
        if (suspect[i]) continue;
        if (scores.kept[i]) diff.push_back(h.d[j] - held[c].d[i]);
        ++j;
      }
      const Summary sd = summarise(diff);
      const double n_kept = double(diff.size());
      const double se = n_kept > 1 ? sd.std / std::sqrt(n_kept) : std::numeric_limits<double>::infinity();
      if (sd.mean < -se) {
        try {
          robust = fitModel(trimmed, all[c], options);
        } catch (const FitError&) {
        }
      }
    }
  }
  FitResult<Scalar> out = robust ? std::move(*robust) : std::move(*full[std::size_t(chosen)]);
  if (robust) {  // the report's residuals on the whole table, the suspects included
    out.report.residuals_before = uncorrectedStatistics(table);
    out.report.residuals_after = correctedStatistics(out.calibration, table);
  }
  out.report.candidates = rows;
  out.report.chosen = chosen;
  out.report.folds = std::max(2, std::min<int>(sel.folds, int(table.size())));
  out.report.cv_scheme = std::to_string(out.report.folds) + "-fold x " + std::to_string(std::max(1, sel.repeats)) + ", " +
                         plan.describe();
  const double typical = scores.station_error.empty() ? 0 : folds_detail::median(scores.station_error);
  for (std::size_t i : scores.suspects) {
    FitReport::SuspectStation s;
    s.index = i;
    s.line = table.stations[i].line;
    s.error = scores.station_error[i];
    s.typical = typical;
    s.excluded = bool(robust);
    out.report.suspects.push_back(s);
  }
  return out;
}

// The double instantiation, compiled once in emtc::fitting (src/fitting/selection.cpp): extern in
// every translation unit that links it, whichever header brought the template in.
#define EMTC_CROSS_VALIDATION_INSTANTIATIONS(EXTERN) \
  EXTERN template FitResult<double> fitSelected<double>(const CalibrationTable<double>&, const std::vector<ModelSpec>&, \
                                                        const FitOptions&, const SelectionOptions&, \
                                                        std::vector<std::optional<Calibration<double>>>*); \
  EXTERN template FitReport::Candidate crossValidate<double>(const CalibrationTable<double>&, const ModelSpec&, \
                                                             const FitOptions&, const SelectionOptions&); \
  EXTERN template HeldOut heldOutErrors<double>(const CalibrationTable<double>&, const ModelSpec&, const FitOptions&, \
                                                const std::vector<std::vector<int>>&, bool);
#ifdef EMTC_FITTING_COMPILED
EMTC_CROSS_VALIDATION_INSTANTIATIONS(extern)
#endif

}  // namespace emtc
