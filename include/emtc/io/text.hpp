// emtc: number formatting and parsing that round-trips doubles exactly and ignores the locale.
#pragma once

#include <array>
#include <charconv>
#include <cmath>
#include <optional>
#include <string>
#include <string_view>

namespace emtc::io {

/// Room for any double's shortest round-trip text (the longest, "-2.2250738585072014e-308", is 24).
using ExactBuffer = std::array<char, 32>;

/// Shortest decimal text that reads back to the same double, bit for bit, written into `buf`:
/// formatExact and the calibration files' ExactNumber both write through it.
inline std::string_view writeExact(double v, ExactBuffer& buf) {
  const auto r = std::to_chars(buf.data(), buf.data() + buf.size(), v);
  return {buf.data(), std::size_t(r.ptr - buf.data())};
}

/// writeExact as a string.
inline std::string formatExact(double v) {
  ExactBuffer buf;
  return std::string(writeExact(v, buf));
}

/// Fixed notation with `digits` decimals, for reports.
inline std::string formatFixed(double v, int digits) {
  char buf[64];
  auto r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::fixed, digits);
  return std::string(buf, r.ptr);
}

inline std::string_view trim(std::string_view s) {
  const auto ws = " \t\r\n";
  const auto b = s.find_first_not_of(ws);
  if (b == std::string_view::npos) return {};
  return s.substr(b, s.find_last_not_of(ws) - b + 1);
}

/// Whole-field parse of a finite double; nullopt on anything else (empty, trailing text, nan, inf).
inline std::optional<double> parseFinite(std::string_view s) {
  s = trim(s);
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  if (s.empty()) return std::nullopt;
  double v = 0;
  auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  if (r.ec != std::errc() || r.ptr != s.data() + s.size() || !std::isfinite(v)) return std::nullopt;
  return v;
}

/// `s` padded with spaces to width w, right-aligned (or left), for report columns.
inline std::string pad(const std::string& s, std::size_t w, bool left = false) {
  if (s.size() >= w) return s;
  return left ? s + std::string(w - s.size(), ' ') : std::string(w - s.size(), ' ') + s;
}

}  // namespace emtc::io
