// emtc: how a calibration corrects orientation, and what it does outside its volume.
#pragma once

#include <optional>
#include <string_view>

namespace emtc {

/// The orientation model (the `rotation` key of a calibration file).
enum class RotationMode { None, Euler, RotVec };

inline std::string_view toString(RotationMode m) {
  switch (m) {
    case RotationMode::None: return "none";
    case RotationMode::Euler: return "euler";
    case RotationMode::RotVec: return "rotvec";
  }
  return "none";
}

inline std::optional<RotationMode> parseRotationMode(std::string_view s) {
  for (RotationMode m : {RotationMode::None, RotationMode::Euler, RotationMode::RotVec}) {
    if (s == toString(m)) return m;
  }
  return std::nullopt;
}

/// What a correction does with a reading outside the calibrated volume (bounding box and convex
/// hull of the measured stations, grown by the margin), where a fit can run wild.
enum class OutOfVolume {
  Clamp,        ///< the correction of a near point of the volume, capped at the table's largest (default)
  Extrapolate,  ///< evaluate the model where the reading is
  Passthrough,  ///< leave the reading uncorrected
  Drop,         ///< report no pose
};

inline std::string_view toString(OutOfVolume p) {
  switch (p) {
    case OutOfVolume::Clamp: return "clamp";
    case OutOfVolume::Extrapolate: return "extrapolate";
    case OutOfVolume::Passthrough: return "passthrough";
    case OutOfVolume::Drop: return "drop";
  }
  return "clamp";
}

inline std::optional<OutOfVolume> parseOutOfVolume(std::string_view s) {
  for (OutOfVolume p : {OutOfVolume::Clamp, OutOfVolume::Extrapolate, OutOfVolume::Passthrough, OutOfVolume::Drop}) {
    if (s == toString(p)) return p;
  }
  return std::nullopt;
}

}  // namespace emtc
