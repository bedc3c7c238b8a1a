// emtc: before/after error reports, as a text table (the paper's Table 2 rows, and more) and as JSON.
#pragma once

#include <ostream>
#include <sstream>
#include <string>

#include "emtc/io/text.hpp"
#include "emtc/core/statistics.hpp"
#include "emtc/core/units.hpp"

namespace emtc::io {

namespace detail {
struct ReportRow {
  const char* key;    ///< JSON key
  const char* label;  ///< table label
  Summary ErrorStatistics::*member;
  bool angle;
};
inline const ReportRow kReportRows[] = {
    {"x", "|dx|", &ErrorStatistics::x, false},
    {"y", "|dy|", &ErrorStatistics::y, false},
    {"z", "|dz|", &ErrorStatistics::z, false},
    {"d", "|dd|", &ErrorStatistics::d, false},
    {"azimuth", "|d azimuth|", &ErrorStatistics::azimuth, true},
    {"elevation", "|d elevation|", &ErrorStatistics::elevation, true},
    {"roll", "|d roll|", &ErrorStatistics::roll, true},
    {"angle", "rotation angle", &ErrorStatistics::angle, true},
};

}  // namespace detail

/// One JSON object {"mean":..,"std":..,"min":..,"max":..,"rms":..,"p95":..}; numbers exact.
inline std::string summaryJson(const Summary& s) {
  return "{\"mean\":" + formatExact(s.mean) + ",\"std\":" + formatExact(s.std) + ",\"min\":" + formatExact(s.min) +
         ",\"max\":" + formatExact(s.max) + ",\"rms\":" + formatExact(s.rms) + ",\"p95\":" + formatExact(s.p95) + "}";
}

inline std::string statisticsJson(const ErrorStatistics& s) {
  std::string out = "{";
  bool first = true;
  for (const auto& row : detail::kReportRows) {
    if (row.angle && !s.has_orientation) continue;
    out += (first ? "\"" : ",\"") + std::string(row.key) + "\":" + summaryJson(s.*row.member);
    first = false;
  }
  return out + "}";
}

/// {"points": N, "length_unit": "...", "angle_unit": "deg", "before": {...}, "after": {...}}
inline std::string beforeAfterJson(const ErrorStatistics& before, const ErrorStatistics& after, LengthUnit unit) {
  return "{\"points\":" + std::to_string(before.points) + ",\"length_unit\":\"" + std::string(toString(unit)) +
         "\",\"angle_unit\":\"deg\",\"before\":" + statisticsJson(before) + ",\"after\":" + statisticsJson(after) + "}";
}

/// Text table: one row per error kind, mean +- std, min - max, rms and p95 before and after.
inline void printBeforeAfter(std::ostream& out, const ErrorStatistics& before, const ErrorStatistics& after,
                             LengthUnit unit, const std::string& after_label = "corrected") {
  const std::string u(toString(unit));
  auto cells = [&](const Summary& s, bool angle) {
    const int dig = angle ? 2 : 3;
    return pad(formatFixed(s.mean, dig) + " +- " + formatFixed(s.std, dig), 17) + " " +
           pad(formatFixed(s.min, dig) + " - " + formatFixed(s.max, dig), 17) + " " + pad(formatFixed(s.rms, dig), 7) +
           " " + pad(formatFixed(s.p95, dig), 7);
  };
  const std::string head = pad("mean +- std", 17) + " " + pad("min - max", 17) + " " + pad("rms", 7) + " " + pad("p95", 7);
  out << pad("", 20) << "   " << pad("measured", 51, true) << " | " << after_label << "\n";
  out << pad("variable", 20, true) << "   " << head << " | " << head << "\n";
  for (const auto& row : detail::kReportRows) {
    if (row.angle && !before.has_orientation) continue;
    const std::string label = std::string(row.label) + " (" + (row.angle ? "deg" : u) + ")";
    out << pad(label, 20, true) << "   " << cells(before.*row.member, row.angle) << " | "
        << cells(after.*row.member, row.angle) << "\n";
  }
}

}  // namespace emtc::io
