// emtc calibration files: the compiled form (key `compiled`, lattice.hpp): its box in normalised
// coordinates, cells, the deviation it was measured to have, and its node values as base64 of
// little-endian IEEE doubles (node-major, six per node), which read back bit for bit and ten
// times faster than decimal text: a lattice of 140,000 nodes is 6.7 MB of doubles.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "emtc/calibration/lattice.hpp"
#include "emtc/io/yaml/reader.hpp"

namespace emtc::io::yaml {

/// Strict base64 (RFC 4648, whitespace skipped as YAML's !!binary allows): false on any other
/// character, data after padding, or a length that is not whole quads. Written here because
/// yaml-cpp 0.7's DecodeBase64 indexes its table with signed chars and reads out of bounds on a
/// byte >= 0x80 (found by fuzz_calibration_yaml; the input is in its corpus).
inline bool decodeBase64(const std::string& text, std::vector<unsigned char>& out) {
  out.clear();
  out.reserve(text.size() / 4 * 3);
  std::uint32_t acc = 0;
  int bits = 0, pad = 0;
  std::size_t symbols = 0;
  for (const char c : text) {
    const unsigned char ch = static_cast<unsigned char>(c);
    if (ch == ' ' || ch == '\n' || ch == '\r' || ch == '\t') continue;
    ++symbols;
    if (ch == '=') {
      if (++pad > 2) return false;
      continue;
    }
    if (pad) return false;
    std::uint32_t v;
    if (ch >= 'A' && ch <= 'Z') v = ch - 'A';
    else if (ch >= 'a' && ch <= 'z') v = ch - 'a' + 26;
    else if (ch >= '0' && ch <= '9') v = ch - '0' + 52;
    else if (ch == '+') v = 62;
    else if (ch == '/') v = 63;
    else return false;
    acc = ((acc << 6) | v) & 0xFFFFFFu;
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out.push_back(static_cast<unsigned char>((acc >> bits) & 0xFFu));
    }
  }
  return symbols % 4 == 0;
}

/// At most this many nodes are read (a 64^3 lattice; compile.hpp makes at most about 140,000).
inline constexpr std::size_t kMaxCompiledNodes = 300000;

inline bool littleEndianHost() {
  const std::uint16_t one = 1;
  unsigned char b;
  std::memcpy(&b, &one, 1);
  return b == 1;
}

/// The forms: a lattice of the whole correction, or of all but some ensemble members, which are
/// added exactly (a form of its own, so that a reader that does not know it refuses the file
/// instead of correcting without those members).
inline constexpr const char* kTricubic = "tricubic";
inline constexpr const char* kTricubicPlusExactMembers = "tricubic_plus_exact_members";

inline void emitCompiled(YAML::Emitter& out, const TricubicLattice<double>& l, const std::vector<int>& exact_members) {
  out << YAML::Key << "compiled" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "form" << YAML::Value << (exact_members.empty() ? kTricubic : kTricubicPlusExactMembers);
  if (!exact_members.empty()) {
    out << YAML::Key << "exact_members" << YAML::Value << YAML::Flow << YAML::BeginSeq;
    for (const int k : exact_members) out << k;
    out << YAML::EndSeq;
  }
  out << YAML::Key << "lower" << YAML::Value;
  emitNumbers(out, l.lower().data(), 3);
  out << YAML::Key << "upper" << YAML::Value;
  emitNumbers(out, l.upper().data(), 3);
  out << YAML::Key << "cells" << YAML::Value << YAML::Flow << YAML::BeginSeq << l.cells()[0] << l.cells()[1] << l.cells()[2] << YAML::EndSeq;
  const CompiledDeviation& d = l.deviation();
  out << YAML::Key << "max_position_deviation" << YAML::Value << ExactNumber{d.max_position};
  out << YAML::Key << "max_rotation_deviation" << YAML::Value << ExactNumber{d.max_rotation};
  // (A tolerance is left out when infinite: no rotation, or nothing to hold it to.)
  if (std::isfinite(d.position_tolerance)) out << YAML::Key << "position_tolerance" << YAML::Value << ExactNumber{d.position_tolerance};
  if (std::isfinite(d.rotation_tolerance)) out << YAML::Key << "rotation_tolerance" << YAML::Value << ExactNumber{d.rotation_tolerance};
  out << YAML::Key << "check_points" << YAML::Value << d.check_points;
  std::vector<unsigned char> bytes(std::size_t(l.values().size()) * 8);
  std::memcpy(bytes.data(), l.values().data(), bytes.size());
  if (!littleEndianHost()) {
    for (std::size_t i = 0; i < bytes.size(); i += 8) std::reverse(bytes.begin() + long(i), bytes.begin() + long(i) + 8);
  }
  out << YAML::Key << "values" << YAML::Value << YAML::Binary(bytes.data(), bytes.size());
  out << YAML::EndMap;
}

struct CompiledSection {
  std::shared_ptr<const TricubicLattice<double>> lattice;  ///< null: the file has none
  std::vector<int> exact_members;                          ///< ensemble members added exactly
};

/// The compiled form when the file has one (null when not); refuses a malformed one by key.
/// (Whether the exact members name members of the ensemble is the Calibration's check.)
inline CompiledSection readCompiled(const Reader& r, const YAML::Node& root) {
  CompiledSection out;
  const YAML::Node c = r.optional(root, "compiled");
  if (!c.IsDefined() || c.IsNull()) return out;
  const std::string form = r.text(r.child(c, "compiled", "form"), "compiled.form");
  if (form != kTricubic && form != kTricubicPlusExactMembers) {
    r.fail("compiled.form", c["form"], "unknown form '" + form + "' (" + kTricubic + ", " + kTricubicPlusExactMembers + ")");
  }
  if (form == kTricubicPlusExactMembers) {
    const YAML::Node m = r.child(c, "compiled", "exact_members");
    if (!m.IsSequence() || m.size() == 0 || m.size() > 16) r.fail("compiled.exact_members", m, "expected a list of 1 to 16 member indices");
    for (std::size_t i = 0; i < m.size(); ++i) {
      const long k = r.integer(m[i], "compiled.exact_members[" + std::to_string(i) + "]");
      if (k < 0 || k >= 16) r.fail("compiled.exact_members", m, "member indices are 0..15");
      out.exact_members.push_back(int(k));
    }
  } else if (r.optional(c, "exact_members").IsDefined()) {
    r.fail("compiled.exact_members", c["exact_members"], std::string("only the form ") + kTricubicPlusExactMembers + " has exact members");
  }
  const Eigen::Vector3d lower = r.vector3(c, "compiled", "lower"), upper = r.vector3(c, "compiled", "upper");
  const auto cells_v = r.numbers(r.child(c, "compiled", "cells"), "compiled.cells", 3);
  std::array<int, 3> cells{};
  for (int a = 0; a < 3; ++a) {
    const double n = cells_v[std::size_t(a)];
    if (!(n >= 1 && n <= 4096) || n != double(int(n))) r.fail("compiled.cells", c["cells"], "every entry must be an integer 1..4096");
    cells[std::size_t(a)] = int(n);
  }
  const std::size_t nodes = TricubicLattice<double>::nodeCount(cells);
  if (nodes > kMaxCompiledNodes) {
    r.fail("compiled.cells", c["cells"], std::to_string(nodes) + " nodes, more than the " + std::to_string(kMaxCompiledNodes) + " emtc reads");
  }
  CompiledDeviation d;
  d.max_position = r.number(r.child(c, "compiled", "max_position_deviation"), "compiled.max_position_deviation");
  d.max_rotation = r.number(r.child(c, "compiled", "max_rotation_deviation"), "compiled.max_rotation_deviation");
  const YAML::Node pt = r.optional(c, "position_tolerance"), rt = r.optional(c, "rotation_tolerance");
  auto tolerance = [&](const YAML::Node& n, const std::string& key) {
    return n.IsDefined() ? r.number(n, key) : std::numeric_limits<double>::infinity();
  };
  d.position_tolerance = tolerance(pt, "compiled.position_tolerance");
  d.rotation_tolerance = tolerance(rt, "compiled.rotation_tolerance");
  const YAML::Node cp = r.optional(c, "check_points");
  if (cp.IsDefined()) d.check_points = r.integer(cp, "compiled.check_points");
  const YAML::Node v = r.child(c, "compiled", "values");
  if (!v.IsScalar()) r.fail("compiled.values", v, "expected base64 of the node values");
  std::vector<unsigned char> bytes;
  if (!decodeBase64(v.Scalar(), bytes)) r.fail("compiled.values", v, "is not base64");
  if (bytes.size() != nodes * 6 * 8) {
    r.fail("compiled.values", v, std::to_string(bytes.size()) + " bytes of base64 doubles, " + std::to_string(nodes * 6 * 8) + " expected for " +
                                     std::to_string(nodes) + " nodes");
  }
  TricubicLattice<double>::Values values(long(nodes), 6);
  std::vector<unsigned char> b = bytes;
  if (!littleEndianHost()) {
    for (std::size_t i = 0; i < b.size(); i += 8) std::reverse(b.begin() + long(i), b.begin() + long(i) + 8);
  }
  std::memcpy(values.data(), b.data(), b.size());
  try {
    out.lattice = std::make_shared<const TricubicLattice<double>>(lower, upper, cells, std::move(values), d);
    return out;
  } catch (const InputError& e) {
    r.fail("compiled", c, e.what());
  }
}

/// Why compiling was given up (root key `not_compiled`), so that no reader tries again.
inline void emitNotCompiled(YAML::Emitter& out, const std::string& reason) {
  out << YAML::Key << "not_compiled" << YAML::Value << reason;
}

inline std::string readNotCompiled(const Reader& r, const YAML::Node& root) {
  const YAML::Node n = r.optional(root, "not_compiled");
  if (!n.IsDefined() || n.IsNull()) return {};
  std::string reason = r.text(n, "not_compiled");
  if (reason.empty()) reason = "not compiled";  // present means tried
  return reason;
}

}  // namespace emtc::io::yaml
