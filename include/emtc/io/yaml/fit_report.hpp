// emtc calibration files: the record of the fit (key `fit`): design facts, training residuals,
// the per-output orders of --order auto and the cross-validation table of a model choice.
#pragma once

#include <string>
#include <vector>

#include "emtc/io/yaml/reader.hpp"
#include "emtc/models/common.hpp"

namespace emtc::io::yaml {

inline void emitFitReport(YAML::Emitter& out, const FitReport& fit, RotationMode mode) {
  const auto keys = outputKeys(mode);
  out << YAML::Key << "fit" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "stations" << YAML::Value << fit.design.rows;
  out << YAML::Key << "terms" << YAML::Value << fit.design.terms;
  out << YAML::Key << "rank" << YAML::Value << fit.design.rank;
  out << YAML::Key << "condition" << YAML::Value << ExactNumber{fit.design.condition};
  out << YAML::Key << "residuals_before" << YAML::Value;
  emitStatistics(out, fit.residuals_before);
  out << YAML::Key << "residuals_after" << YAML::Value;
  emitStatistics(out, fit.residuals_after);
  if (!fit.output_orders.empty()) {
    // --order auto: the order of each output, and the cross-validation table it was chosen from.
    out << YAML::Key << "output_orders" << YAML::Value << YAML::Flow << YAML::BeginMap;
    for (std::size_t c = 0; c < fit.output_orders.size(); ++c) out << YAML::Key << keys[c] << YAML::Value << fit.output_orders[c];
    out << YAML::EndMap;
    out << YAML::Key << "order_cv" << YAML::Value << fit.order_cv;
    out << YAML::Key << "cross_validated_rms" << YAML::Value << YAML::BeginSeq;
    for (const auto& row : fit.cv_rms) emitNumbers(out, row.data(), int(fit.output_orders.size()));
    out << YAML::EndSeq;
  }
  if (fit.ridge > 0) out << YAML::Key << "ridge" << YAML::Value << ExactNumber{fit.ridge};
  if (!fit.settings.empty()) out << YAML::Key << "settings" << YAML::Value << fit.settings;
  if (!fit.candidates.empty()) {
    // The cross-validation table the model was chosen from.
    out << YAML::Key << "model_selection" << YAML::Value << YAML::BeginMap;
    out << YAML::Key << "folds" << YAML::Value << fit.folds;
    out << YAML::Key << "chosen" << YAML::Value << fit.chosen;
    if (!fit.cv_scheme.empty()) out << YAML::Key << "scheme" << YAML::Value << fit.cv_scheme;
    out << YAML::Key << "candidates" << YAML::Value << YAML::BeginSeq;
    for (const auto& c : fit.candidates) {
      out << YAML::Flow << YAML::BeginMap << YAML::Key << "model" << YAML::Value << c.label;
      out << YAML::Key << "cv_mean_d" << YAML::Value << ExactNumber{c.cv_mean_d};
      out << YAML::Key << "cv_rms_d" << YAML::Value << ExactNumber{c.cv_rms_d};
      out << YAML::Key << "cv_p95_d" << YAML::Value << ExactNumber{c.cv_p95_d};
      out << YAML::Key << "cv_mean_angle" << YAML::Value << ExactNumber{c.cv_mean_angle};
      out << YAML::Key << "cv_score" << YAML::Value << ExactNumber{c.cv_score};
      out << YAML::Key << "cv_se" << YAML::Value << ExactNumber{c.cv_se};
      out << YAML::Key << "correction_ns" << YAML::Value << ExactNumber{c.correction_ns};
      if (!c.note.empty()) out << YAML::Key << "note" << YAML::Value << c.note;
      out << YAML::EndMap;
    }
    out << YAML::EndSeq;
    if (!fit.suspects.empty()) {
      out << YAML::Key << "suspect_stations" << YAML::Value << YAML::BeginSeq;
      for (const auto& s : fit.suspects) {
        out << YAML::Flow << YAML::BeginMap << YAML::Key << "station" << YAML::Value << s.index << YAML::Key << "line" << YAML::Value
            << s.line << YAML::Key << "error" << YAML::Value << ExactNumber{s.error} << YAML::Key << "typical" << YAML::Value
            << ExactNumber{s.typical};
        if (s.excluded) out << YAML::Key << "excluded" << YAML::Value << true;
        out << YAML::EndMap;
      }
      out << YAML::EndSeq;
    }
    out << YAML::EndMap;
  }
  out << YAML::EndMap;
}

/// The `fit` section; `coefficients` (of the calibration read) checks that outputs beyond
/// their --order auto order are zero.
template <typename Coefficients>
FitReport readFitReport(const Reader& r, const YAML::Node& root, RotationMode mode, int order, const Coefficients& c) {
  const auto keys = outputKeys(mode);
  const int k = outputCount(mode);
  const YAML::Node fit = r.child(root, "", "fit");
  FitReport f;
  f.design.rows = r.integer(r.child(fit, "fit", "stations"), "fit.stations");
  f.design.terms = int(r.integer(r.child(fit, "fit", "terms"), "fit.terms"));
  f.design.rank = int(r.integer(r.child(fit, "fit", "rank"), "fit.rank"));
  f.design.condition = r.numberOrNan(r.child(fit, "fit", "condition"), "fit.condition");  // NaN: not estimated (sparse fits, look-up, physics)
  // Orientation statistics are there when the table had orientation (even if mode is none).
  const YAML::Node before = r.child(fit, "fit", "residuals_before");
  const bool orientation = before.IsMap() && before["angle"].IsDefined();
  f.residuals_before = r.statistics(before, "fit.residuals_before", orientation);
  f.residuals_after = r.statistics(r.child(fit, "fit", "residuals_after"), "fit.residuals_after", orientation);
  const YAML::Node oo = r.optional(fit, "output_orders");
  if (oo.IsDefined()) {
    for (int col = 0; col < k; ++col) {
      const std::string key = std::string("fit.output_orders.") + keys[std::size_t(col)];
      const long o = r.integer(r.child(oo, "fit.output_orders", keys[std::size_t(col)]), key);
      if (o < 0 || o > order) r.fail(key, oo, "order " + std::to_string(o) + " is outside 0.." + std::to_string(order));
      for (long j = termCount(int(o)); j < c.rows(); ++j) {
        if (c(j, col) != 0) r.fail(key, oo, "coefficients beyond order " + std::to_string(o) + " are not zero");
      }
      f.output_orders.push_back(int(o));
    }
    // (Files written before k-fold order selection call it leave_one_out_rms.)
    const bool old_key = !r.optional(fit, "cross_validated_rms").IsDefined() && r.optional(fit, "leave_one_out_rms").IsDefined();
    const std::string cv_key = old_key ? "leave_one_out_rms" : "cross_validated_rms";
    f.order_cv = old_key ? "press" : r.text(r.child(fit, "fit", "order_cv"), "fit.order_cv");
    const YAML::Node cv = r.child(fit, "fit", cv_key);
    if (!cv.IsSequence()) r.fail("fit." + cv_key, cv, "expected a list of rows");
    for (std::size_t i = 0; i < cv.size(); ++i) {
      const std::string key = "fit." + cv_key + "[" + std::to_string(i) + "]";
      if (!cv[i].IsSequence() || cv[i].size() != std::size_t(k)) r.fail(key, cv[i], "expected " + std::to_string(k) + " numbers");
      std::array<double, 6> row;
      row.fill(std::numeric_limits<double>::quiet_NaN());
      for (int col = 0; col < k; ++col) row[std::size_t(col)] = r.numberOrNan(cv[i][col], key + "[" + std::to_string(col) + "]");  // nan: order not fittable
      f.cv_rms.push_back(row);
    }
  }
  const YAML::Node ridge = r.optional(fit, "ridge"), settings = r.optional(fit, "settings");
  if (ridge.IsDefined()) f.ridge = r.number(ridge, "fit.ridge");
  if (settings.IsDefined()) f.settings = r.text(settings, "fit.settings");
  const YAML::Node ms = r.optional(fit, "model_selection");
  if (ms.IsDefined()) {
    f.folds = int(r.integer(r.child(ms, "fit.model_selection", "folds"), "fit.model_selection.folds"));
    f.chosen = int(r.integer(r.child(ms, "fit.model_selection", "chosen"), "fit.model_selection.chosen"));
    const YAML::Node cs = r.child(ms, "fit.model_selection", "candidates");
    if (!cs.IsSequence()) r.fail("fit.model_selection.candidates", cs, "expected a list");
    for (std::size_t i = 0; i < cs.size(); ++i) {
      const std::string key = "fit.model_selection.candidates[" + std::to_string(i) + "]";
      FitReport::Candidate c;
      c.label = r.text(r.child(cs[i], key, "model"), key + ".model");
      c.cv_mean_d = r.numberOrNan(r.child(cs[i], key, "cv_mean_d"), key + ".cv_mean_d");  // nan: not fittable
      c.cv_rms_d = r.numberOrNan(r.child(cs[i], key, "cv_rms_d"), key + ".cv_rms_d");
      c.cv_p95_d = r.numberOrNan(r.child(cs[i], key, "cv_p95_d"), key + ".cv_p95_d");
      c.cv_mean_angle = r.numberOrNan(r.child(cs[i], key, "cv_mean_angle"), key + ".cv_mean_angle");
      // (Files before robust selection have none of these.)
      for (auto [name, v] : {std::pair<const char*, double*>{"cv_score", &c.cv_score}, {"cv_se", &c.cv_se}, {"correction_ns", &c.correction_ns}}) {
        const YAML::Node x = r.optional(cs[i], name);
        if (x.IsDefined()) *v = r.numberOrNan(x, key + "." + name);
      }
      const YAML::Node note = r.optional(cs[i], "note");
      if (note.IsDefined()) c.note = r.text(note, key + ".note");
      f.candidates.push_back(c);
    }
    if (f.chosen < 0 || f.chosen >= int(f.candidates.size())) r.fail("fit.model_selection.chosen", ms, "is not a candidate's index");
    const YAML::Node scheme = r.optional(ms, "scheme");
    if (scheme.IsDefined()) f.cv_scheme = r.text(scheme, "fit.model_selection.scheme");
    const YAML::Node sus = r.optional(ms, "suspect_stations");
    if (sus.IsDefined()) {
      if (!sus.IsSequence()) r.fail("fit.model_selection.suspect_stations", sus, "expected a list");
      for (std::size_t i = 0; i < sus.size(); ++i) {
        const std::string key = "fit.model_selection.suspect_stations[" + std::to_string(i) + "]";
        FitReport::SuspectStation s;
        const long station = r.integer(r.child(sus[i], key, "station"), key + ".station");
        if (station < 0) r.fail(key + ".station", sus[i], "must not be negative");
        s.index = std::size_t(station);
        s.line = r.integer(r.child(sus[i], key, "line"), key + ".line");
        s.error = r.number(r.child(sus[i], key, "error"), key + ".error");
        s.typical = r.number(r.child(sus[i], key, "typical"), key + ".typical");
        const YAML::Node excluded = r.optional(sus[i], "excluded");
        if (excluded.IsDefined()) {
          const std::string v = r.text(excluded, key + ".excluded");
          if (v != "true" && v != "false") r.fail(key + ".excluded", excluded, "expected true or false");
          s.excluded = v == "true";
        }
        f.suspects.push_back(s);
      }
    }
  }
  return f;
}

}  // namespace emtc::io::yaml
