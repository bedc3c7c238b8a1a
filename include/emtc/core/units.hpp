// emtc: length units of calibration tables and calibrations.
#pragma once

#include <optional>
#include <string_view>

namespace emtc {

/// The one length unit of a calibration table; stored in the calibration. ROS uses metres.
enum class LengthUnit { Metre, Millimetre, Centimetre, Foot, Inch };

/// Metres in one `unit`.
constexpr double metresPer(LengthUnit unit) {
  switch (unit) {
    case LengthUnit::Metre: return 1.0;
    case LengthUnit::Millimetre: return 1e-3;
    case LengthUnit::Centimetre: return 1e-2;
    case LengthUnit::Foot: return 0.3048;
    case LengthUnit::Inch: return 0.0254;
  }
  return 1.0;
}

/// Short name as used on the command line and in calibration files: m, mm, cm, ft, in.
constexpr std::string_view toString(LengthUnit unit) {
  switch (unit) {
    case LengthUnit::Metre: return "m";
    case LengthUnit::Millimetre: return "mm";
    case LengthUnit::Centimetre: return "cm";
    case LengthUnit::Foot: return "ft";
    case LengthUnit::Inch: return "in";
  }
  return "m";
}

/// Parses m, mm, cm, ft, in; nullopt for anything else.
inline std::optional<LengthUnit> parseLengthUnit(std::string_view text) {
  for (LengthUnit u : {LengthUnit::Metre, LengthUnit::Millimetre, LengthUnit::Centimetre,
                       LengthUnit::Foot, LengthUnit::Inch}) {
    if (text == toString(u)) return u;
  }
  return std::nullopt;
}

}  // namespace emtc
