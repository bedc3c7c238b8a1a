// emtc: reading and writing calibration tables as CSV.
//
// A header row names the columns, in any order; '#' starts a comment line; blank lines are
// skipped. Required: true_x,true_y,true_z,meas_x,meas_y,meas_z. Optional orientation, one of
//   true_qw,true_qx,true_qy,true_qz,meas_qw,meas_qx,meas_qy,meas_qz   (R in the tracker frame)
//   [true_azimuth,true_elevation,true_roll,]meas_azimuth,meas_elevation,meas_roll  (degrees;
//   true angles default to (0,0,0), as in the seed)
// Other columns (a station name, a time stamp) are ignored, except unknown true_*/meas_* names,
// which are refused as likely typos.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "emtc/core/calibration_table.hpp"
#include "emtc/core/error.hpp"
#include "emtc/io/atomic_file.hpp"
#include "emtc/io/text.hpp"
#include "emtc/core/rotation.hpp"

namespace emtc::io {

namespace detail {

inline std::vector<std::string_view> splitCsv(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = line.find(',', start);
    out.push_back(trim(line.substr(start, comma == std::string_view::npos ? line.npos : comma - start)));
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return out;
}

inline const std::array<const char*, 6>& positionColumns() {
  static const std::array<const char*, 6> c{"true_x", "true_y", "true_z", "meas_x", "meas_y", "meas_z"};
  return c;
}
inline const std::array<const char*, 8>& quaternionColumns() {
  static const std::array<const char*, 8> c{"true_qw", "true_qx", "true_qy", "true_qz",
                                            "meas_qw", "meas_qx", "meas_qy", "meas_qz"};
  return c;
}
inline const std::array<const char*, 6>& angleColumns() {
  static const std::array<const char*, 6> c{"true_azimuth", "true_elevation", "true_roll",
                                            "meas_azimuth", "meas_elevation", "meas_roll"};
  return c;
}

/// A quaternion read from a file may be rounded; farther than this from unit norm it is refused.
inline constexpr double kQuaternionNormTolerance = 1e-3;

}  // namespace detail

/// Parses a calibration table from `in`; `source` names it in messages ("FILE:LINE:COLUMN: ...").
template <typename Scalar = double>
CalibrationTable<Scalar> parseCalibrationTable(std::istream& in, const std::string& source,
                                               LengthUnit unit = LengthUnit::Metre) {
  using namespace detail;
  CalibrationTable<Scalar> table;
  table.source = source;
  table.length_unit = unit;
  std::string line;
  int line_no = 0;
  std::map<std::string, int> column;  // name -> index
  std::vector<std::string> names;
  auto fail = [&](int ln, const std::string& what) -> InputError {
    return InputError(source + ":" + std::to_string(ln) + ": " + what);
  };
  // Header: first line that is neither blank nor a comment.
  int header_line = 0;
  while (std::getline(in, line)) {
    ++line_no;
    // Spreadsheets often start a CSV file with a UTF-8 byte order mark.
    if (line_no == 1 && line.rfind("\xEF\xBB\xBF", 0) == 0) line.erase(0, 3);
    const std::string_view t = trim(line);
    if (t.empty() || t.front() == '#') continue;
    header_line = line_no;
    for (std::string_view f : splitCsv(t)) {
      const std::string name(f);
      if (name.empty()) throw fail(line_no, "empty column name in header (column " + std::to_string(names.size() + 1) + ")");
      if (column.count(name)) throw fail(line_no, "column '" + name + "' appears twice in the header");
      column[name] = int(names.size());
      names.push_back(name);
    }
    break;
  }
  if (header_line == 0) throw InputError(source + ": no header row (need columns true_x,true_y,true_z,meas_x,meas_y,meas_z)");

  auto has = [&](const char* c) { return column.count(c) > 0; };
  for (const char* c : positionColumns()) {
    if (!has(c)) throw fail(header_line, std::string("missing required column '") + c + "'");
  }
  int nq = 0, na = 0, nmeas_a = 0;
  for (const char* c : quaternionColumns()) nq += has(c);
  for (const char* c : angleColumns()) na += has(c);
  for (int i = 3; i < 6; ++i) nmeas_a += has(angleColumns()[i]);
  for (const std::string& name : names) {
    const bool prefixed = name.rfind("true_", 0) == 0 || name.rfind("meas_", 0) == 0;
    bool known = false;
    for (const char* c : positionColumns()) known |= name == c;
    for (const char* c : quaternionColumns()) known |= name == c;
    for (const char* c : angleColumns()) known |= name == c;
    if (prefixed && !known) throw fail(header_line, "unknown column '" + name + "'");
  }
  if (nq > 0 && na > 0) throw fail(header_line, "both quaternion and angle columns given; use one orientation form");
  if (nq > 0 && nq < 8) {
    for (const char* c : quaternionColumns()) {
      if (!has(c)) throw fail(header_line, std::string("missing column '") + c + "' (quaternion orientation needs all eight)");
    }
  }
  if (na > 0) {
    if (nmeas_a < 3) {
      for (int i = 3; i < 6; ++i) {
        if (!has(angleColumns()[i])) throw fail(header_line, std::string("missing column '") + angleColumns()[i] + "'");
      }
    }
    if (na != 3 && na != 6) {
      for (int i = 0; i < 3; ++i) {
        if (!has(angleColumns()[i])) throw fail(header_line, std::string("missing column '") + angleColumns()[i] + "' (give all three true angles or none)");
      }
    }
  }
  table.orientation = nq == 8 ? OrientationColumns::Quaternion
                              : (na > 0 ? OrientationColumns::PaperAngles : OrientationColumns::None);

  std::vector<std::string_view> fields;
  while (std::getline(in, line)) {
    ++line_no;
    const std::string_view t = trim(line);
    if (t.empty() || t.front() == '#') continue;
    fields = splitCsv(t);
    if (fields.size() != names.size()) {
      throw fail(line_no, "expected " + std::to_string(names.size()) + " fields as in the header, found " +
                              std::to_string(fields.size()));
    }
    auto value = [&](const char* name) -> Scalar {
      const int idx = column.at(name);
      const auto v = parseFinite(fields[idx]);
      if (!v) {
        throw fail(line_no, "column " + std::to_string(idx + 1) + " '" + name + "': '" + std::string(fields[idx]) +
                                "' is not a finite number");
      }
      return Scalar(*v);
    };
    auto quaternion = [&](int first) {
      const auto& c = quaternionColumns();
      Eigen::Quaternion<Scalar> q(value(c[first]), value(c[first + 1]), value(c[first + 2]), value(c[first + 3]));
      const double norm = double(q.norm());
      if (std::abs(norm - 1.0) > kQuaternionNormTolerance) {
        throw fail(line_no, std::string("columns ") + c[first] + ".." + c[first + 3] + ": quaternion norm " +
                                formatExact(norm) + " is not 1");
      }
      return q.normalized();
    };
    Station<Scalar> s;
    s.line = line_no;
    s.true_pose.position = {value("true_x"), value("true_y"), value("true_z")};
    s.measured.position = {value("meas_x"), value("meas_y"), value("meas_z")};
    if (table.orientation == OrientationColumns::Quaternion) {
      s.true_pose.orientation = quaternion(0);
      s.measured.orientation = quaternion(4);
    } else if (table.orientation == OrientationColumns::PaperAngles) {
      const Scalar rad = Scalar(EIGEN_PI / 180.0);
      if (na == 6) {
        s.true_pose.orientation = rotationFromPaperAngles<Scalar>(
            value("true_azimuth") * rad, value("true_elevation") * rad, value("true_roll") * rad);
      }
      s.measured.orientation = rotationFromPaperAngles<Scalar>(
          value("meas_azimuth") * rad, value("meas_elevation") * rad, value("meas_roll") * rad);
    }
    table.stations.push_back(s);
  }
  if (in.bad()) throw InputError(source + ": read error");
  if (table.stations.empty()) throw fail(header_line, "the table has a header but no stations");
  return table;
}

/// Reads a calibration table file; see parseCalibrationTable.
template <typename Scalar = double>
CalibrationTable<Scalar> readCalibrationTable(const std::string& path, LengthUnit unit = LengthUnit::Metre) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot open file");
  return parseCalibrationTable<Scalar>(in, path, unit);
}

/// The header line of a table with `orientation` columns (quaternions, or paper angles).
inline std::string tableHeader(OrientationColumns orientation) {
  std::string h = "true_x,true_y,true_z,meas_x,meas_y,meas_z";
  if (orientation == OrientationColumns::Quaternion) h += ",true_qw,true_qx,true_qy,true_qz,meas_qw,meas_qx,meas_qy,meas_qz";
  if (orientation == OrientationColumns::PaperAngles) h += ",true_azimuth,true_elevation,true_roll,meas_azimuth,meas_elevation,meas_roll";
  return h + "\n";
}

/// One station as a line under tableHeader(orientation); numbers exact to the bit, angles in degrees.
template <typename Scalar>
std::string tableRow(const Station<Scalar>& s, OrientationColumns orientation) {
  constexpr double kDeg = 180.0 / EIGEN_PI;
  std::string out;
  for (const auto* p : {&s.true_pose.position, &s.measured.position}) {
    for (int k = 0; k < 3; ++k) out += formatExact(double((*p)[k])) + ",";
  }
  for (const auto* o : {&s.true_pose.orientation, &s.measured.orientation}) {
    if (orientation == OrientationColumns::Quaternion) {
      out += formatExact(o->w()) + "," + formatExact(o->x()) + "," + formatExact(o->y()) + "," + formatExact(o->z()) + ",";
    } else if (orientation == OrientationColumns::PaperAngles) {
      const Eigen::Vector3d ang = paperAnglesFromRotation(*o).template cast<double>() * kDeg +
                                  Eigen::Vector3d::Zero();  // + 0 turns -0 into 0
      out += formatExact(ang.x()) + "," + formatExact(ang.y()) + "," + formatExact(ang.z()) + ",";
    }
  }
  out.back() = '\n';
  return out;
}

/// Writes a table atomically: orientation as quaternions, or as paper angles in degrees when the
/// table's orientation came from paper angles; numbers exact to the bit.
template <typename Scalar>
void writeCalibrationTable(const std::string& path, const CalibrationTable<Scalar>& table,
                           const std::string& comment = {}) {
  std::ostringstream out;
  if (!comment.empty()) {
    std::istringstream lines(comment);
    for (std::string l; std::getline(lines, l);) out << "# " << l << "\n";
  }
  out << tableHeader(table.orientation);
  for (const auto& s : table.stations) out << tableRow(s, table.orientation);
  writeFileAtomically(path, out.str());
}

/// A station list: the true poses a collection visits, one per line under a header naming
/// true_x, true_y, true_z and optionally true_qw, true_qx, true_qy, true_qz (identity if absent).
inline std::vector<Posed> readStationList(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot open station list");
  std::string line;
  int line_no = 0;
  std::vector<std::string> names;
  std::vector<Posed> out;
  while (std::getline(in, line)) {
    ++line_no;
    const auto t = trim(line);
    if (t.empty() || t.front() == '#') continue;
    const auto fields = detail::splitCsv(t);
    if (names.empty()) {
      for (auto f : fields) names.emplace_back(f);
      for (const char* c : {"true_x", "true_y", "true_z"}) {
        if (std::find(names.begin(), names.end(), c) == names.end()) throw InputError(path + ":" + std::to_string(line_no) + ": missing column '" + c + "'");
      }
      continue;
    }
    if (fields.size() != names.size()) throw InputError(path + ":" + std::to_string(line_no) + ": expected " + std::to_string(names.size()) + " fields");
    auto value = [&](const std::string& c, double fallback, bool required) {
      const auto it = std::find(names.begin(), names.end(), c);
      if (it == names.end()) {
        if (required) throw InputError(path + ": missing column '" + c + "'");
        return fallback;
      }
      const auto v = parseFinite(fields[std::size_t(it - names.begin())]);
      if (!v) throw InputError(path + ":" + std::to_string(line_no) + ": column '" + c + "' is not a finite number");
      return *v;
    };
    Posed p;
    p.position = {value("true_x", 0, true), value("true_y", 0, true), value("true_z", 0, true)};
    p.orientation = Eigen::Quaterniond(value("true_qw", 1, false), value("true_qx", 0, false), value("true_qy", 0, false),
                                       value("true_qz", 0, false)).normalized();
    out.push_back(p);
  }
  if (out.empty()) throw InputError(path + ": no stations");
  return out;
}

}  // namespace emtc::io
