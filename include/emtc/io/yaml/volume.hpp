// emtc calibration files: the calibrated volume (key `volume`) and the registration (key
// `registration`).
#pragma once

#include <cmath>
#include <optional>

#include "emtc/calibration/error_model.hpp"
#include "emtc/calibration/registration.hpp"
#include "emtc/calibration/volume.hpp"
#include "emtc/io/yaml/reader.hpp"

namespace emtc::io::yaml {

inline void emitVolume(YAML::Emitter& out, const CalibratedVolume<double>& vol) {
  out << YAML::Key << "volume" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "min" << YAML::Value;
  emitNumbers(out, vol.box.min().data(), 3);
  out << YAML::Key << "max" << YAML::Value;
  emitNumbers(out, vol.box.max().data(), 3);
  out << YAML::Key << "margin" << YAML::Value << ExactNumber{vol.margin};
  if (std::isfinite(vol.max_position_correction)) {
    out << YAML::Key << "max_position_correction" << YAML::Value << ExactNumber{vol.max_position_correction};
  }
  if (std::isfinite(vol.max_rotation_correction)) {
    out << YAML::Key << "max_rotation_correction" << YAML::Value << ExactNumber{vol.max_rotation_correction};
  }
  out << YAML::Key << "hull_center" << YAML::Value;
  emitNumbers(out, vol.hull_center.data(), 3);
  out << YAML::Key << "hull" << YAML::Value << YAML::Flow << YAML::BeginSeq;
  for (const auto& h : vol.hull) emitNumbers(out, h.data(), 4);
  out << YAML::EndSeq;
  out << YAML::EndMap;
}

inline CalibratedVolume<double> readVolume(const Reader& r, const YAML::Node& root) {
  const YAML::Node vol = r.child(root, "", "volume");
  CalibratedVolume<double> v;
  v.box = Eigen::AlignedBox3d(r.vector3(vol, "volume", "min"), r.vector3(vol, "volume", "max"));
  v.hull_center = v.box.center();
  const YAML::Node margin = r.optional(vol, "margin");
  if (margin.IsDefined()) v.margin = r.number(margin, "volume.margin");
  const YAML::Node mp = r.optional(vol, "max_position_correction"), mr = r.optional(vol, "max_rotation_correction");
  if (mp.IsDefined()) v.max_position_correction = r.number(mp, "volume.max_position_correction");
  if (mr.IsDefined()) v.max_rotation_correction = r.number(mr, "volume.max_rotation_correction");
  if (r.optional(vol, "hull_center").IsDefined()) v.hull_center = r.vector3(vol, "volume", "hull_center");
  const YAML::Node h = r.optional(vol, "hull");
  if (h.IsDefined()) {
    if (!h.IsSequence()) r.fail("volume.hull", h, "expected a list of facets [nx, ny, nz, d]");
    // Every reading is tested against every facet: a bounded number (a hull of n stations has at most 2n - 4).
    if (h.size() > Reader::kMaxRows) r.fail("volume.hull", h, std::to_string(h.size()) + " facets, more than the " + std::to_string(Reader::kMaxRows) + " emtc reads");
    for (std::size_t i = 0; i < h.size(); ++i) {
      const auto f = r.numbers(h[i], "volume.hull[" + std::to_string(i) + "]", 4);
      v.hull.emplace_back(f[0], f[1], f[2], f[3]);
    }
    if (!v.hull.empty() && !v.contains(v.hull_center)) r.fail("volume.hull_center", vol, "is not inside the hull");
  }
  return v;
}

inline void emitRegistration(YAML::Emitter& out, const Registrationd& reg) {
  out << YAML::Key << "registration" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "type" << YAML::Value << toString(reg.type);
  out << YAML::Key << "rotation" << YAML::Value;
  emitQuaternion(out, reg.rotation);
  out << YAML::Key << "translation" << YAML::Value;
  emitNumbers(out, reg.translation.data(), 3);
  out << YAML::Key << "sensor_offset" << YAML::Value;
  emitQuaternion(out, reg.sensor_offset);
  if (reg.type == RegistrationType::HandEye) {
    out << YAML::Key << "sensor_translation" << YAML::Value;
    emitNumbers(out, reg.sensor_translation.data(), 3);
  }
  out << YAML::EndMap;
}

inline std::optional<Registrationd> readRegistration(const Reader& r, const YAML::Node& root) {
  const YAML::Node rg = r.optional(root, "registration");
  if (!rg.IsDefined()) return std::nullopt;
  const std::string type = r.text(r.child(rg, "registration", "type"), "registration.type");
  if (type != "rigid" && type != "hand-eye") r.fail("registration.type", rg["type"], "unknown registration '" + type + "' (rigid, hand-eye)");
  Registrationd reg;
  reg.type = type == "hand-eye" ? RegistrationType::HandEye : RegistrationType::Rigid;
  // The lever arm: required for hand-eye (it is what hand-eye estimates), absent for rigid.
  if (reg.type == RegistrationType::HandEye) reg.sensor_translation = r.vector3(rg, "registration", "sensor_translation");
  reg.rotation = r.quaternion(rg, "registration", "rotation");
  reg.translation = r.vector3(rg, "registration", "translation");
  reg.sensor_offset = r.quaternion(rg, "registration", "sensor_offset");
  return reg;
}

/// The error model (calibration/error_model.hpp): how wrong a corrected pose may be, by place.
inline void emitErrorModel(YAML::Emitter& out, const ErrorModel& m) {
  out << YAML::Key << "error_model" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "source" << YAML::Value << m.source;
  out << YAML::Key << "position_rms" << YAML::Value << ExactNumber{m.position_rms};
  out << YAML::Key << "rotation_rms" << YAML::Value << (std::isfinite(m.rotation_rms) ? formatExact(m.rotation_rms) : std::string("nan"));
  out << YAML::Key << "spacing" << YAML::Value << ExactNumber{m.spacing};
  out << YAML::Key << "position_gradient" << YAML::Value << ExactNumber{m.position_gradient};
  out << YAML::Key << "rotation_gradient" << YAML::Value << ExactNumber{m.rotation_gradient};
  out << YAML::Key << "stations" << YAML::Value << YAML::Flow << YAML::BeginSeq;
  for (const Eigen::Vector3d& p : m.stations) emitNumbers(out, p.data(), 3);
  out << YAML::EndSeq;
  if (!m.station_position_error.empty()) {
    out << YAML::Key << "station_position_error" << YAML::Value;
    emitNumbers(out, m.station_position_error.data(), int(m.station_position_error.size()));
  }
  if (!m.station_rotation_error.empty()) {
    out << YAML::Key << "station_rotation_error" << YAML::Value;
    emitNumbers(out, m.station_rotation_error.data(), int(m.station_rotation_error.size()));
  }
  out << YAML::EndMap;
}

inline std::optional<ErrorModel> readErrorModel(const Reader& r, const YAML::Node& root) {
  const YAML::Node e = r.optional(root, "error_model");
  if (!e.IsDefined()) return std::nullopt;
  ErrorModel m;
  const YAML::Node source = r.optional(e, "source");
  if (source.IsDefined() && !source.IsNull()) m.source = r.text(source, "error_model.source");
  m.position_rms = r.number(r.child(e, "error_model", "position_rms"), "error_model.position_rms");
  m.rotation_rms = r.numberOrNan(r.child(e, "error_model", "rotation_rms"), "error_model.rotation_rms");
  m.spacing = r.number(r.child(e, "error_model", "spacing"), "error_model.spacing");
  m.position_gradient = r.number(r.child(e, "error_model", "position_gradient"), "error_model.position_gradient");
  m.rotation_gradient = r.number(r.child(e, "error_model", "rotation_gradient"), "error_model.rotation_gradient");
  if (m.position_rms < 0) r.fail("error_model.position_rms", e["position_rms"], "must not be negative");
  if (!(m.spacing > 0)) r.fail("error_model.spacing", e["spacing"], "must be positive");
  if (m.position_gradient < 0 || m.rotation_gradient < 0) r.fail("error_model", e, "gradients must not be negative");
  const auto rows = r.rows3(r.child(e, "error_model", "stations"), "error_model.stations");
  for (long i = 0; i < rows.rows(); ++i) m.stations.emplace_back(rows(i, 0), rows(i, 1), rows(i, 2));
  for (const auto& [key, list] : {std::pair<const char*, std::vector<double>*>{"station_position_error", &m.station_position_error},
                                  {"station_rotation_error", &m.station_rotation_error}}) {
    const YAML::Node n = r.optional(e, key);
    if (!n.IsDefined()) continue;
    *list = r.numbers(n, std::string("error_model.") + key, m.stations.size());
    for (double v : *list) {
      if (v < 0) r.fail(std::string("error_model.") + key, n, "errors must not be negative");
    }
  }
  return m;
}

}  // namespace emtc::io::yaml
