// emtc ROS layer: reading the correction node's private parameters (no roscore needed).
#include "emtc/ros/node_config.h"

#include <algorithm>

#include "emtc/core/error.hpp"

namespace emtc {

namespace {

class Params {
 public:
  Params(const XmlRpc::XmlRpcValue& p, std::string ns) : p_(const_cast<XmlRpc::XmlRpcValue&>(p)), ns_(std::move(ns)) {}

  std::string name(const std::string& key) const { return ns_ + "/" + key; }
  bool has(const std::string& key) const { return p_.getType() == XmlRpc::XmlRpcValue::TypeStruct && p_.hasMember(key); }
  XmlRpc::XmlRpcValue& at(const std::string& key) const { return p_[key]; }

  std::string text(const std::string& key, const std::string& fallback) const {
    if (!has(key)) return fallback;
    if (p_[key].getType() != XmlRpc::XmlRpcValue::TypeString) throw InputError("parameter '" + name(key) + "' must be a string");
    return static_cast<std::string>(p_[key]);
  }
  double number(const std::string& key, double fallback) const {
    if (!has(key)) return fallback;
    XmlRpc::XmlRpcValue& v = p_[key];
    if (v.getType() == XmlRpc::XmlRpcValue::TypeDouble) return static_cast<double>(v);
    if (v.getType() == XmlRpc::XmlRpcValue::TypeInt) return double(static_cast<int>(v));
    throw InputError("parameter '" + name(key) + "' must be a number");
  }

 private:
  XmlRpc::XmlRpcValue& p_;  // XmlRpcValue's accessors are not const
  std::string ns_;
};

std::string stringField(XmlRpc::XmlRpcValue& entry, const char* key, const std::string& where) {
  if (!entry.hasMember(key)) return "";
  if (entry[key].getType() != XmlRpc::XmlRpcValue::TypeString) throw InputError(where + ": '" + key + "' must be a string");
  return static_cast<std::string>(entry[key]);
}

}  // namespace

NodeConfig readNodeConfig(const XmlRpc::XmlRpcValue& params, const std::string& ns) {
  const Params p(params, ns);
  NodeConfig c;
  if (!p.has("tracker_frame")) {
    throw InputError("parameter '" + p.name("tracker_frame") + "' is not set (the parent frame of the tracker's sensor transforms)");
  }
  c.tracker_frame = p.text("tracker_frame", "");
  const std::string policy = p.text("out_of_volume", "clamp");
  const auto o = parseOutOfVolume(policy);
  if (!o) throw InputError("parameter '" + p.name("out_of_volume") + "': '" + policy + "' is not one of clamp, extrapolate, passthrough, drop");
  c.out_of_volume = *o;
  c.calibration = p.text("calibration", "");
  c.calibration_frame = p.text("calibration_frame", "");
  c.calibration_frame_timeout = p.number("calibration_frame_timeout", 5.0);
  c.max_future_stamp = p.number("max_future_stamp", c.max_future_stamp);
  if (!(c.max_future_stamp >= 0 && c.max_future_stamp <= 1e9)) {
    throw InputError("parameter '" + p.name("max_future_stamp") + "': must be seconds >= 0 (0: no check)");
  }
  c.time_jump_back = p.number("time_jump_back", c.time_jump_back);
  if (!(c.time_jump_back > 0 && c.time_jump_back <= 1e9)) throw InputError("parameter '" + p.name("time_jump_back") + "': must be seconds > 0");
  c.registration_frame = p.text("registration_frame", "");
  c.urdf = p.text("urdf", "");
  if (!p.has("sensors") && !p.has("poses")) {
    throw InputError("parameter '" + p.name("sensors") + "' must be a list of {frame, output_frame, calibration} (or set '" + p.name("poses") + "')");
  }
  auto calibrationOr = [&](const std::string& own, const std::string& where) {
    const std::string location = own.empty() ? c.calibration : own;
    if (location.empty()) throw InputError(where + ": no calibration (set '" + p.name("calibration") + "' or the entry's 'calibration')");
    return location;
  };
  if (p.has("sensors")) {
    XmlRpc::XmlRpcValue& sensors = p.at("sensors");
    if (sensors.getType() != XmlRpc::XmlRpcValue::TypeArray) {
      throw InputError("parameter '" + p.name("sensors") + "' must be a list of {frame, output_frame, calibration}");
    }
    for (int i = 0; i < sensors.size(); ++i) {
      const std::string where = "parameter '" + p.name("sensors") + "[" + std::to_string(i) + "]'";
      NodeConfig::Sensor s;
      std::string own;
      if (sensors[i].getType() == XmlRpc::XmlRpcValue::TypeString) {
        s.frame = static_cast<std::string>(sensors[i]);
      } else if (sensors[i].getType() == XmlRpc::XmlRpcValue::TypeStruct) {
        s.frame = stringField(sensors[i], "frame", where);
        s.output_frame = stringField(sensors[i], "output_frame", where);
        own = stringField(sensors[i], "calibration", where);
      } else {
        throw InputError(where + ": expected {frame, output_frame, calibration} or a frame name");
      }
      s.calibration = calibrationOr(own, where);
      c.sensors.push_back(s);
    }
  }
  if (p.has("poses")) {
    XmlRpc::XmlRpcValue& poses = p.at("poses");
    if (poses.getType() != XmlRpc::XmlRpcValue::TypeArray) {
      throw InputError("parameter '" + p.name("poses") + "' must be a list of {input, output, calibration}");
    }
    for (int i = 0; i < poses.size(); ++i) {
      const std::string where = "parameter '" + p.name("poses") + "[" + std::to_string(i) + "]'";
      if (poses[i].getType() != XmlRpc::XmlRpcValue::TypeStruct) throw InputError(where + ": expected {input, output, calibration}");
      NodeConfig::PoseTopic t;
      t.input = stringField(poses[i], "input", where);
      if (t.input.empty()) throw InputError(where + ": 'input' (a geometry_msgs/PoseStamped topic) is not set");
      t.output = stringField(poses[i], "output", where);
      if (t.output.empty()) t.output = t.input + "_corrected";
      t.calibration = calibrationOr(stringField(poses[i], "calibration", where), where);
      t.covariance_output = stringField(poses[i], "covariance_output", where);
      if (!t.covariance_output.empty() && (t.covariance_output == t.output || t.covariance_output == t.input)) {
        throw InputError(where + ": 'covariance_output' must differ from 'input' and 'output' (it carries another message type)");
      }
      c.poses.push_back(t);
    }
  }
  if (p.has("mappings")) {
    XmlRpc::XmlRpcValue& m = p.at("mappings");
    if (m.getType() != XmlRpc::XmlRpcValue::TypeArray) throw InputError("parameter '" + p.name("mappings") + "' must be a list of {old, new}");
    for (int i = 0; i < m.size(); ++i) {
      const std::string where = "parameter '" + p.name("mappings") + "[" + std::to_string(i) + "]'";
      if (m[i].getType() != XmlRpc::XmlRpcValue::TypeStruct) throw InputError(where + ": expected {old, new}");
      c.mappings.push_back({stringField(m[i], "old", where), stringField(m[i], "new", where)});
    }
    FrameMappings check(c.mappings, p.name("mappings"));  // empty 'old', a frame mapped twice
  }
  if (p.has("wait_for_calibration")) {
    if (p.at("wait_for_calibration").getType() != XmlRpc::XmlRpcValue::TypeBoolean) {
      throw InputError("parameter '" + p.name("wait_for_calibration") + "' must be true or false");
    }
    c.wait_for_calibration = static_cast<bool>(p.at("wait_for_calibration"));
  }
  if (p.has("exact")) {
    if (p.at("exact").getType() != XmlRpc::XmlRpcValue::TypeBoolean) throw InputError("parameter '" + p.name("exact") + "' must be true or false");
    c.exact = static_cast<bool>(p.at("exact"));
  }
  if (p.has("rigid_pairs")) {
    XmlRpc::XmlRpcValue& r = p.at("rigid_pairs");
    if (r.getType() != XmlRpc::XmlRpcValue::TypeArray) {
      throw InputError("parameter '" + p.name("rigid_pairs") + "' must be a list of {a, b, distance, tolerance}");
    }
    for (int i = 0; i < r.size(); ++i) {
      const std::string where = "parameter '" + p.name("rigid_pairs") + "[" + std::to_string(i) + "]'";
      if (r[i].getType() != XmlRpc::XmlRpcValue::TypeStruct) throw InputError(where + ": expected {a, b, distance, tolerance}");
      auto length = [&](const char* key) {
        if (!r[i].hasMember(key)) throw InputError(where + ": '" + key + "' is not set (metres)");
        XmlRpc::XmlRpcValue& v = r[i][key];
        if (v.getType() == XmlRpc::XmlRpcValue::TypeDouble) return static_cast<double>(v);
        if (v.getType() == XmlRpc::XmlRpcValue::TypeInt) return double(static_cast<int>(v));
        throw InputError(where + ": '" + key + "' must be a number (metres)");
      };
      c.rigid_pairs.push_back({stringField(r[i], "a", where), stringField(r[i], "b", where), length("distance"), length("tolerance")});
    }
    RigidPairMonitor check(c.rigid_pairs, 1, 1, p.name("rigid_pairs"));  // distances, tolerances, two frames
    for (std::size_t i = 0; i < c.rigid_pairs.size(); ++i) {
      for (const std::string* f : {&c.rigid_pairs[i].a, &c.rigid_pairs[i].b}) {
        const bool known = std::any_of(c.sensors.begin(), c.sensors.end(), [&](const NodeConfig::Sensor& s) { return s.frame == *f; });
        if (!known) {
          throw InputError("parameter '" + p.name("rigid_pairs") + "[" + std::to_string(i) + "]': '" + *f +
                           "' is not a sensor frame of '" + p.name("sensors") + "'");
        }
      }
    }
  }
  if (p.has("static_tf")) {
    if (p.at("static_tf").getType() != XmlRpc::XmlRpcValue::TypeBoolean) throw InputError("parameter '" + p.name("static_tf") + "' must be true or false");
    c.static_tf = static_cast<bool>(p.at("static_tf"));
  }
  return c;
}

}  // namespace emtc
