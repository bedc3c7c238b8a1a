// emtc: the self-calibration's table file, which it appends to as it records and resumes from
// after a restart. It is a calibration table (quaternion columns, `unit`) that emtc_fit reads as
// it is, with two more columns and one kind of comment line that the resume needs:
//   - `t`: the EM clock (s) of the station (the end of its still segment, or a moving sample's
//     stamp), and `kind`: `still`, or `moving` (a moving sample taken while a changed region is
//     relearnt, one per relearn voxel beside the still ones);
//   - `# emtc change: t=T region=X0,Y0,Z0,X1,Y1,Z1 residual=R threshold=H retired=N`, written
//     before the rows of the same step: where the environment changed, which retires the
//     stations recorded before it around the region (emtc_fit, reading a comment, keeps them).
// Rows are in recording order; a later row supersedes an earlier one of its kind in its voxel.
// Replayed in order, the records give back the stations (ids, held-out ones, kinds, times) the
// recording had. A table without `t` and `kind` (a plain one, or one written before they
// existed) resumes as still stations at t = 0, without its changes' retirements unless they
// were written.
#pragma once

#include <Eigen/Geometry>
#include <filesystem>
#include <fstream>
#include <istream>
#include <sstream>
#include <string>
#include <vector>

#include "emtc/core/calibration_table.hpp"
#include "emtc/core/error.hpp"
#include "emtc/io/table_csv.hpp"
#include "emtc/io/text.hpp"

namespace emtc {

/// A station of the live table: `id` counts stations in the order they were recorded.
struct LiveStation {
  Stationd station;
  double t = 0;  ///< EM clock, s: the end of its still segment (a moving one: its stamp)
  long id = 0;
  bool held_out = false;
  bool moving = false;  ///< a moving sample in a region being relearnt (relearn_moving), not a still segment
};

/// A changed environment: where the active calibration stopped fitting the reference.
struct EnvironmentChange {
  double t = 0;                ///< EM clock, s
  Eigen::AlignedBox3d region;  ///< unit, tracker frame
  double residual = 0;         ///< of the probe that confirmed it, unit
  double threshold = 0;        ///< unit
  std::size_t retired = 0;     ///< stations of the region (and its neighbours) recorded before it
};

/// One record of a live table, in file order: a station row or a change line.
struct LiveTableRecord {
  bool is_change = false;
  LiveStation station;  ///< (id and held_out are the recorder's to assign when replayed)
  EnvironmentChange change;
  int line = 0;  ///< in the file
};

/// A live table as read: its records in file order.
struct LiveTable {
  std::string source;
  LengthUnit length_unit = LengthUnit::Metre;
  bool stamped = false;  ///< it has the `t` and `kind` columns (rows appended to it must too)
  bool has_header = false;
  std::vector<LiveTableRecord> records;
  std::size_t stationRows() const {
    std::size_t n = 0;
    for (const LiveTableRecord& r : records) n += r.is_change ? 0 : 1;
    return n;
  }
};

namespace io {

/// The column header of a live table (quaternion columns, then t and kind).
inline std::string liveTableHeader() {
  std::string h = tableHeader(OrientationColumns::Quaternion);
  h.pop_back();
  return h + ",t,kind\n";
}

/// The line of a change (a comment to a plain table reader), exact to the bit.
inline std::string liveTableChangeLine(const EnvironmentChange& c) {
  std::string r;
  for (const Eigen::Vector3d* p : {&c.region.min(), &c.region.max()}) {
    for (int k = 0; k < 3; ++k) r += (r.empty() ? "" : ",") + formatExact((*p)[k]);
  }
  return "# emtc change: t=" + formatExact(c.t) + " region=" + r + " residual=" + formatExact(c.residual) +
         " threshold=" + formatExact(c.threshold) + " retired=" + std::to_string(c.retired) + "\n";
}

/// What one step of the recorder appends: its changes, then its stations. `stamped`: the file's
/// header has t and kind (a table begun without them keeps its columns).
inline std::string liveTableRecords(const std::vector<EnvironmentChange>& changes, const std::vector<LiveStation>& stations,
                                    bool stamped = true) {
  std::string out;
  for (const EnvironmentChange& c : changes) out += liveTableChangeLine(c);
  for (const LiveStation& s : stations) {
    std::string row = tableRow(s.station, OrientationColumns::Quaternion);
    if (stamped) {
      row.pop_back();
      row += "," + formatExact(s.t) + (s.moving ? ",moving\n" : ",still\n");
    }
    out += row;
  }
  return out;
}

namespace detail {
inline constexpr std::string_view kChangePrefix = "# emtc change:";

inline EnvironmentChange parseChangeLine(std::string_view text, const std::string& where) {
  EnvironmentChange c;
  bool t = false, region = false, residual = false, threshold = false, retired = false;
  std::istringstream in{std::string(text.substr(kChangePrefix.size()))};
  for (std::string field; in >> field;) {
    const std::size_t eq = field.find('=');
    if (eq == std::string::npos) throw InputError(where + ": change line: '" + field + "' is not key=value");
    const std::string key = field.substr(0, eq), value = field.substr(eq + 1);
    auto number = [&](const std::string& v) {
      const auto x = parseFinite(v);
      if (!x) throw InputError(where + ": change line: " + key + " '" + v + "' is not a finite number");
      return *x;
    };
    if (key == "t") {
      c.t = number(value), t = true;
    } else if (key == "residual") {
      c.residual = number(value), residual = true;
    } else if (key == "threshold") {
      c.threshold = number(value), threshold = true;
    } else if (key == "retired") {
      const double n = number(value);
      if (n < 0 || n != std::floor(n) || n > 1e15) throw InputError(where + ": change line: retired '" + value + "' is not a count");
      c.retired = std::size_t(n), retired = true;
    } else if (key == "region") {
      const std::vector<std::string_view> v = splitCsv(value);
      if (v.size() != 6) throw InputError(where + ": change line: region needs 6 numbers (min x,y,z, max x,y,z), has " + std::to_string(v.size()));
      Eigen::Vector3d lo, hi;
      for (int k = 0; k < 3; ++k) lo[k] = number(std::string(v[std::size_t(k)])), hi[k] = number(std::string(v[std::size_t(k) + 3]));
      if (!(lo.array() <= hi.array()).all()) throw InputError(where + ": change line: region's minimum is above its maximum");
      c.region = Eigen::AlignedBox3d(lo, hi);
      region = true;
    } else {
      throw InputError(where + ": change line: unknown key '" + key + "'");
    }
  }
  for (auto [have, key] : {std::pair{t, "t"}, {region, "region"}, {residual, "residual"}, {threshold, "threshold"}, {retired, "retired"}}) {
    if (!have) throw InputError(where + ": change line: missing " + key);
  }
  return c;
}
}  // namespace detail

/// Reads a live table; `source` names it in messages ("FILE:LINE: ..."). A header without rows
/// (or an empty file) is an empty table. Throws InputError naming the line and column of a bad
/// row, a bad `t` or `kind`, or a bad change line.
inline LiveTable parseLiveTable(std::istream& in, const std::string& source, LengthUnit unit = LengthUnit::Metre) {
  LiveTable out;
  out.source = source;
  out.length_unit = unit;
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(std::move(l));
  if (in.bad()) throw InputError(source + ": read error");
  if (!lines.empty() && lines[0].rfind("\xEF\xBB\xBF", 0) == 0) lines[0].erase(0, 3);
  int t_col = -1, kind_col = -1;
  std::size_t header = lines.size(), rows = 0;
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const std::string_view s = trim(lines[i]);
    if (s.empty() || s.front() == '#') continue;
    if (header == lines.size()) {
      header = i;
      const std::vector<std::string_view> names = detail::splitCsv(s);
      for (std::size_t k = 0; k < names.size(); ++k) {
        if (names[k] == "t") t_col = int(k);
        if (names[k] == "kind") kind_col = int(k);
      }
      if ((t_col < 0) != (kind_col < 0)) {
        throw InputError(source + ":" + std::to_string(i + 1) + ": a live table has both columns 't' and 'kind' or neither");
      }
    } else {
      ++rows;
    }
  }
  out.has_header = header < lines.size();
  out.stamped = t_col >= 0;
  // The stations as a calibration table (every check and message of the table reader).
  CalibrationTabled table;
  if (rows > 0) {
    std::string text;
    for (const std::string& l : lines) text += l + "\n";
    std::istringstream table_in(text);
    table = parseCalibrationTable<double>(table_in, source, unit);
  }
  std::size_t next = 0;
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const std::string_view s = trim(lines[i]);
    const std::string where = source + ":" + std::to_string(i + 1);
    LiveTableRecord r;
    r.line = int(i + 1);
    if (s.rfind(detail::kChangePrefix, 0) == 0) {
      if (i < header) continue;  // (before the header: a comment of whoever began the file)
      r.is_change = true;
      r.change = detail::parseChangeLine(s, where);
      out.records.push_back(r);
      continue;
    }
    if (s.empty() || s.front() == '#' || i == header) continue;
    r.station.station = table.stations.at(next++);
    if (out.stamped) {
      const std::vector<std::string_view> f = detail::splitCsv(s);  // (as many fields as the header: checked by the table reader)
      const auto t = parseFinite(f[std::size_t(t_col)]);
      if (!t) throw InputError(where + ": column " + std::to_string(t_col + 1) + " 't': '" + std::string(f[std::size_t(t_col)]) + "' is not a finite number");
      const std::string_view kind = f[std::size_t(kind_col)];
      if (kind != "still" && kind != "moving") {
        throw InputError(where + ": column " + std::to_string(kind_col + 1) + " 'kind': '" + std::string(kind) + "' is neither still nor moving");
      }
      r.station.t = *t;
      r.station.moving = kind == "moving";
    }
    out.records.push_back(r);
  }
  return out;
}

/// Reads a live table file; see parseLiveTable. A missing file is an empty table.
inline LiveTable readLiveTable(const std::string& path, LengthUnit unit = LengthUnit::Metre) {
  if (!std::filesystem::exists(path)) {
    LiveTable empty;
    empty.source = path;
    empty.length_unit = unit;
    return empty;
  }
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot open file");
  return parseLiveTable(in, path, unit);
}

}  // namespace io
}  // namespace emtc
