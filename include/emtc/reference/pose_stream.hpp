// emtc: a timestamped pose stream (an EM sensor in the tracker frame, or a reference marker in
// the reference frame) and its CSV form: header columns t,x,y,z,qw,qx,qy,qz (t in seconds, any
// origin; other columns ignored; '#' comments), optionally a `tool` or `id` column to pick one
// tool of a recording that holds several.
//
// A sample whose pose fields are empty, "nan" or a tracker's missing-value marker (NDI writes
// -3.697314E28 for a tool out of view) is a dropout: counted, not an error. A field that is not a
// number at all, or a row with too few fields, is malformed: an InputError naming file and line.
//
// NDI Track's tool-tracking export (.csv or .tsv, header "Tools, <tool>, Frame, Time [sec], Face,
// State, Q0, Qx, Qy, Qz, Tx, Ty, Tz, Error, ..." per tool) is read as well: a tool by its name
// (or part of it, e.g. its serial number), a State other than OK a dropout.
#pragma once

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "emtc/core/error.hpp"
#include "emtc/core/pose.hpp"
#include "emtc/core/rotation.hpp"
#include "emtc/io/table_csv.hpp"
#include "emtc/io/text.hpp"

namespace emtc {

struct StampedPose {
  double t = 0;  ///< seconds, the stream's own clock
  Posed pose;
  long line = 0;  ///< of its file (0: not from a file)
};

/// Samples in time order.
struct PoseStream {
  std::string source;
  std::vector<StampedPose> samples;
  long dropouts = 0;   ///< rows without a pose (missing values, non-unit quaternions)
  long reordered = 0;  ///< rows whose stamp was earlier than the row before (sorted in)
  long duplicates = 0; ///< rows with the stamp of the row before (the first kept)
  long other_tools = 0;  ///< rows of tools not selected

  double start() const { return samples.empty() ? 0 : samples.front().t; }
  double end() const { return samples.empty() ? 0 : samples.back().t; }

  /// The pose at time t: linear in position, slerp in rotation between the samples around t;
  /// none outside the samples or across a gap longer than max_gap (never extrapolated).
  std::optional<Posed> at(double t, double max_gap) const {
    if (samples.empty() || t < samples.front().t || t > samples.back().t) return std::nullopt;
    const auto hi = std::lower_bound(samples.begin(), samples.end(), t, [](const StampedPose& s, double v) { return s.t < v; });
    if (hi->t == t) return hi->pose;
    const auto lo = hi - 1;
    const double dt = hi->t - lo->t;
    if (!(dt <= max_gap)) return std::nullopt;
    const double a = (t - lo->t) / dt;
    Posed p;
    p.position = (1 - a) * lo->pose.position + a * hi->pose.position;
    p.orientation = lo->pose.orientation.slerp(a, hi->pose.orientation).normalized();
    return p;
  }
};

namespace stream_detail {

/// A missing value: empty, nan, or a tracker's out-of-view marker (|v| >= 1e20).
inline bool missing(std::string_view f) {
  const std::string_view t = io::trim(f);
  if (t.empty()) return true;
  std::string low(t);
  std::transform(low.begin(), low.end(), low.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  if (low == "nan" || low == "-nan" || low == "missing") return true;
  char* end = nullptr;
  const double v = std::strtod(low.c_str(), &end);
  return end == low.c_str() + low.size() && std::abs(v) >= 1e20;
}

/// The samples as read, into `s` in time order: rows out of order sorted in (counted), a repeated
/// stamp kept once (the first, counted).
inline void putInTimeOrder(std::vector<StampedPose> out, PoseStream* s) {
  for (std::size_t i = 1; i < out.size(); ++i) s->reordered += out[i].t < out[i - 1].t;
  std::stable_sort(out.begin(), out.end(), [](const StampedPose& a, const StampedPose& b) { return a.t < b.t; });
  for (const StampedPose& p : out) {
    if (!s->samples.empty() && p.t == s->samples.back().t) {
      ++s->duplicates;
      continue;
    }
    s->samples.push_back(p);
  }
}

/// Splits on tabs when the line has one (a .tsv), else on commas.
inline std::vector<std::string_view> splitFields(std::string_view line) {
  if (line.find('\t') == std::string_view::npos) return io::detail::splitCsv(line);
  std::vector<std::string_view> out;
  std::size_t start = 0;
  while (true) {
    const std::size_t tab = line.find('\t', start);
    out.push_back(io::trim(line.substr(start, tab == std::string_view::npos ? line.npos : tab - start)));
    if (tab == std::string_view::npos) break;
    start = tab + 1;
  }
  return out;
}

/// NDI Track's tool-tracking export (.csv or .tsv): a header starting "Tools" with, per tool, a
/// block "<tool name or Tool Info>, Frame, Time [sec], Face, State, Q0, Qx, Qy, Qz, Tx, Ty, Tz,
/// Error, Markers, ..."; each row holds the tool's name in the first column of its block.
inline bool isNdiHeader(std::string_view header) {
  const auto f = splitFields(header);
  if (f.empty()) return false;
  std::string first(f[0]);
  std::transform(first.begin(), first.end(), first.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return first == "tools" && std::find(f.begin(), f.end(), "Q0") != f.end();
}

inline PoseStream parseNdiStream(std::istream& in, const std::string& source, const std::string& tool, std::string_view header_text,
                                 long header_line) {
  auto fail = [&](long ln, const std::string& what) { return InputError(source + ":" + std::to_string(ln) + ": " + what); };
  const std::vector<std::string> header = [&] {
    std::vector<std::string> h;
    for (std::string_view f : splitFields(header_text)) h.emplace_back(f);
    return h;
  }();
  // One block per Q0 column: its name column is the one before its "Frame" (or "Frame#").
  struct Block {
    std::size_t name = 0, time = 0, state = 0, q0 = 0, tx = 0;
    bool has_time = false, has_state = false;
    std::string header_name;
  };
  std::vector<Block> blocks;
  for (std::size_t q = 0; q < header.size(); ++q) {
    if (header[q] != "Q0") continue;
    Block b;
    b.q0 = q;
    std::size_t frame = q;
    while (frame > 0 && header[frame] != "Frame" && header[frame] != "Frame#" && header[frame] != "Frame Number") --frame;
    if (frame == 0) throw fail(header_line, "NDI export: no 'Frame' column before column " + std::to_string(q + 1) + " (Q0)");
    b.name = frame - 1;
    b.header_name = header[b.name];
    for (std::size_t k = frame; k < q; ++k) {
      if (header[k].rfind("Time", 0) == 0) b.time = k, b.has_time = true;
      if (header[k] == "State") b.state = k, b.has_state = true;
    }
    if (!b.has_time) throw fail(header_line, "NDI export: the block of '" + b.header_name + "' has no 'Time [sec]' column (export with time stamps)");
    b.tx = q + 4;
    if (b.tx + 2 >= header.size() || header[q + 1] != "Qx" || header[q + 2] != "Qy" || header[q + 3] != "Qz" || header[b.tx] != "Tx" ||
        header[b.tx + 1] != "Ty" || header[b.tx + 2] != "Tz") {
      throw fail(header_line, "NDI export: expected Q0,Qx,Qy,Qz,Tx,Ty,Tz from column " + std::to_string(q + 1));
    }
    blocks.push_back(b);
  }
  PoseStream s;
  s.source = source;
  std::string line;
  long line_no = header_line;
  std::vector<StampedPose> out;
  std::vector<std::string> names;  // tool names seen
  int chosen = -1;                 // the block of the tool asked for
  auto matches = [&](const std::string& name) { return tool.empty() || name == tool || name.find(tool) != std::string::npos; };
  while (std::getline(in, line)) {
    ++line_no;
    const std::string_view t = io::trim(line);
    if (t.empty() || t.front() == '#') continue;
    const std::vector<std::string_view> f = splitFields(t);
    for (std::size_t k = 0; k < blocks.size(); ++k) {
      const Block& b = blocks[k];
      if (b.tx + 2 >= f.size()) break;  // fewer tools in this row
      const std::string name(f[b.name]);
      if (std::find(names.begin(), names.end(), name) == names.end()) names.push_back(name);
      if (chosen >= 0 ? int(k) != chosen : !matches(name)) {
        ++s.other_tools;
        continue;
      }
      if (chosen < 0) chosen = int(k);
      const auto stamp = io::parseFinite(f[b.time]);
      if (!stamp) throw fail(line_no, "'" + header[b.time] + "': '" + std::string(f[b.time]) + "' is not a finite number of seconds");
      bool dropout = b.has_state && f[b.state] != "OK" && f[b.state] != "Enabled";
      double v[7];
      for (int j = 0; j < 7 && !dropout; ++j) {
        const std::string_view field = f[b.q0 + std::size_t(j)];
        if (missing(field)) {
          dropout = true;
          break;
        }
        const auto x = io::parseFinite(field);
        if (!x) throw fail(line_no, "'" + header[b.q0 + std::size_t(j)] + "': '" + std::string(field) + "' is not a number");
        v[j] = *x;
      }
      if (!dropout) {
        const Eigen::Quaterniond q(v[0], v[1], v[2], v[3]);
        if (std::abs(q.norm() - 1) > io::detail::kQuaternionNormTolerance) dropout = true;
        else out.push_back({*stamp, Posed(q.normalized(), Eigen::Vector3d(v[4], v[5], v[6])), line_no});
      }
      if (dropout) ++s.dropouts;
    }
  }
  if (in.bad()) throw InputError(source + ": read error");
  std::string list;
  for (const std::string& n : names) list += (list.empty() ? "'" : ", '") + n + "'";
  if (tool.empty() && names.size() > 1) throw InputError(source + ": the NDI export holds several tools (" + list + "); choose one (--em-tool / --ref-tool)");
  if (chosen < 0) throw InputError(source + ": no tool " + (tool.empty() ? std::string("rows") : "matching '" + tool + "'") + " (tools: " + (list.empty() ? "none" : list) + ")");
  stream_detail::putInTimeOrder(std::move(out), &s);
  if (s.samples.size() < 2) throw InputError(source + ": " + std::to_string(s.samples.size()) + " valid samples; a stream needs at least 2");
  return s;
}

}  // namespace stream_detail

/// Parses a pose stream; `tool`: keep only rows whose `tool` (or `id`) column equals it (empty:
/// all rows; a file with such a column and several tools then needs one).
inline PoseStream parsePoseStream(std::istream& in, const std::string& source, const std::string& tool = "") {
  PoseStream s;
  s.source = source;
  std::string line;
  long line_no = 0, header_line = 0;
  std::map<std::string, int> column;
  std::size_t fields_needed = 0;
  auto fail = [&](long ln, const std::string& what) { return InputError(source + ":" + std::to_string(ln) + ": " + what); };
  while (std::getline(in, line)) {
    ++line_no;
    if (line_no == 1 && line.rfind("\xEF\xBB\xBF", 0) == 0) line.erase(0, 3);
    const std::string_view t = io::trim(line);
    if (t.empty() || t.front() == '#') continue;
    header_line = line_no;
    if (stream_detail::isNdiHeader(t)) return stream_detail::parseNdiStream(in, source, tool, t, line_no);
    int i = 0;
    for (std::string_view f : io::detail::splitCsv(t)) column[std::string(io::trim(f))] = i++;
    break;
  }
  if (header_line == 0) throw InputError(source + ": no header row (need columns t,x,y,z,qw,qx,qy,qz)");
  static const char* kColumns[8] = {"t", "x", "y", "z", "qw", "qx", "qy", "qz"};
  int idx[8];
  for (int k = 0; k < 8; ++k) {
    const auto it = column.find(kColumns[k]);
    if (it == column.end()) throw fail(header_line, std::string("missing column '") + kColumns[k] + "' (need t,x,y,z,qw,qx,qy,qz)");
    idx[k] = it->second;
    fields_needed = std::max(fields_needed, std::size_t(it->second) + 1);
  }
  int tool_col = -1;
  if (column.count("tool")) tool_col = column["tool"];
  else if (column.count("id")) tool_col = column["id"];
  if (!tool.empty() && tool_col < 0) throw fail(header_line, "a tool '" + tool + "' was asked for, but the header has no 'tool' or 'id' column");
  if (tool_col >= 0) fields_needed = std::max(fields_needed, std::size_t(tool_col) + 1);
  std::string first_tool;
  bool several_tools = false;
  std::vector<StampedPose> out;
  while (std::getline(in, line)) {
    ++line_no;
    const std::string_view t = io::trim(line);
    if (t.empty() || t.front() == '#') continue;
    const std::vector<std::string_view> f = io::detail::splitCsv(t);
    if (f.size() < fields_needed) {
      throw fail(line_no, "expected at least " + std::to_string(fields_needed) + " fields, found " + std::to_string(f.size()));
    }
    if (tool_col >= 0) {
      const std::string name(io::trim(f[std::size_t(tool_col)]));
      if (first_tool.empty()) first_tool = name;
      several_tools = several_tools || name != first_tool;
      if (!tool.empty() && name != tool) {
        ++s.other_tools;
        continue;
      }
    }
    const auto stamp = io::parseFinite(f[std::size_t(idx[0])]);
    if (!stamp) throw fail(line_no, "column 't': '" + std::string(f[std::size_t(idx[0])]) + "' is not a finite number of seconds");
    double v[7];
    bool dropout = false;
    for (int k = 1; k < 8; ++k) {
      const std::string_view field = f[std::size_t(idx[k])];
      if (stream_detail::missing(field)) {
        dropout = true;
        continue;
      }
      const auto x = io::parseFinite(field);
      if (!x) throw fail(line_no, std::string("column '") + kColumns[k] + "': '" + std::string(field) + "' is not a number");
      v[k - 1] = *x;
    }
    if (!dropout) {
      Eigen::Quaterniond q(v[3], v[4], v[5], v[6]);  // negative w is as valid as positive
      if (std::abs(q.norm() - 1) > io::detail::kQuaternionNormTolerance) dropout = true;
      else out.push_back({*stamp, Posed(q.normalized(), Eigen::Vector3d(v[0], v[1], v[2])), line_no});
    }
    if (dropout) ++s.dropouts;
  }
  if (in.bad()) throw InputError(source + ": read error");
  if (tool.empty() && several_tools) {
    throw InputError(source + ": the recording holds several tools (first '" + first_tool + "'); choose one (--em-tool / --ref-tool)");
  }
  stream_detail::putInTimeOrder(std::move(out), &s);
  if (s.samples.size() < 2) {
    throw InputError(source + ": " + std::to_string(s.samples.size()) + " valid samples" + (tool.empty() ? "" : " of tool '" + tool + "'") +
                     "; a stream needs at least 2");
  }
  return s;
}

inline PoseStream readPoseStream(const std::string& path, const std::string& tool = "") {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot open");
  return parsePoseStream(in, path, tool);
}

/// Writes a stream as CSV (t,x,y,z,qw,qx,qy,qz), atomically.
inline void writePoseStream(const std::string& path, const PoseStream& s, const std::string& comment = "") {
  std::string out;
  if (!comment.empty()) {
    std::string c = comment;
    std::size_t at = 0;
    while (at <= c.size()) {
      const std::size_t nl = c.find('\n', at);
      out += "# " + c.substr(at, nl == std::string::npos ? std::string::npos : nl - at) + "\n";
      if (nl == std::string::npos) break;
      at = nl + 1;
    }
  }
  out += "t,x,y,z,qw,qx,qy,qz\n";
  for (const StampedPose& p : s.samples) {
    const Eigen::Quaterniond& q = p.pose.orientation;
    out += io::formatExact(p.t) + "," + io::formatExact(p.pose.position.x()) + "," + io::formatExact(p.pose.position.y()) + "," +
           io::formatExact(p.pose.position.z()) + "," + io::formatExact(q.w()) + "," + io::formatExact(q.x()) + "," +
           io::formatExact(q.y()) + "," + io::formatExact(q.z()) + "\n";
  }
  io::writeFileAtomically(path, out);
}

}  // namespace emtc
