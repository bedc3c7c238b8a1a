// simulated_tracker: an EM tracker in a room with metal (emtc::sim), publishing raw tf for N sensors
// moving on smooth paths through the calibrated volume, and their true poses as <frame>_truth.
//
// Parameters (private): scenario (cave | aurora, default cave), sensors (default 2), rate (Hz,
// default 240), tracker_frame (default "tracker"), frame_prefix (default "sensor_"), seed, and
// metal: a list of extra distorters in room coordinates (scenario units), each either
// {type: dipole, position: [x, y, z], polarisability: chi or [9 numbers]} or
// {type: plane, normal: [x, y, z], offset: c, strength: s, material: permeable | conductive};
// metal_replace: true drops the scenario's own metal first.
// Publishes tf2_msgs/TFMessage on `tf` (remap it to tf_raw to put the correction node in between).
//
// An optical reference tracker for self-calibration (~reference: true): each sensor carries a
// marker (~marker_prefix, default "marker_", with a 50 mm lever arm and a rotation: X), seen in
// ~reference_frame (default "optical", a camera 2.5 m from the volume: Y) at ~reference_rate
// (120 Hz) with 0.2 mm and 0.05 deg noise, dropouts (0.1-0.6 s every 20 s on average) and
// ~reference_latency (0.02 s: each marker pose is stamped that much after the moment it shows),
// published on `reference_tf` (remap it to tf). The sensors then walk as a person would (pauses
// of ~pause_min..~pause_max s, 1-3, at random places and orientations, moves of ~move_min..
// ~move_max s, 0.8-2.5, between; ~motion: walk, or sine), and
// the true X and Y are set as the parameters ~true_marker_from_sensor and
// ~true_tracker_from_reference ([x, y, z, qw, qx, qy, qz], metres). The ~add_metal service
// (std_srvs/Trigger) adds ~added_metal (the format of ~metal; default: a steel cart beside the
// volume) while running: the room's static distortion changes.
#include <ros/ros.h>
#include <std_srvs/Trigger.h>
#include <tf2_msgs/TFMessage.h>

#include <cmath>
#include <mutex>
#include <random>

#include "emtc/core/random.hpp"
#include "emtc/ros/msg_conversions.h"
#include "emtc/sim/reference_streams.hpp"
#include "emtc/sim/scenarios.hpp"

namespace {

std::vector<double> numbers(XmlRpc::XmlRpcValue& v, const std::string& where) {
  std::vector<double> out;
  if (v.getType() == XmlRpc::XmlRpcValue::TypeDouble || v.getType() == XmlRpc::XmlRpcValue::TypeInt) {
    out.push_back(v.getType() == XmlRpc::XmlRpcValue::TypeInt ? double(int(v)) : double(v));
    return out;
  }
  if (v.getType() != XmlRpc::XmlRpcValue::TypeArray) throw std::runtime_error(where + ": expected a number or a list of numbers");
  for (int i = 0; i < v.size(); ++i) {
    if (v[i].getType() == XmlRpc::XmlRpcValue::TypeInt) out.push_back(double(int(v[i])));
    else if (v[i].getType() == XmlRpc::XmlRpcValue::TypeDouble) out.push_back(double(v[i]));
    else throw std::runtime_error(where + "[" + std::to_string(i) + "]: not a number");
  }
  return out;
}

// ~metal (or `param`): extra distorters, in room coordinates, converted into the transmitter frame.
void addMetal(ros::NodeHandle& pnh, emtc::sim::Scenario* sc, const std::string& param = "metal") {
  if (param == "metal") {
    bool replace = false;
    pnh.param("metal_replace", replace, false);
    if (replace) sc->tracker.metal = {};
  }
  XmlRpc::XmlRpcValue metal;
  if (!pnh.getParam(param, metal)) return;
  if (metal.getType() != XmlRpc::XmlRpcValue::TypeArray) throw std::runtime_error("parameter '~" + param + "' must be a list");
  const Eigen::Quaterniond to_tx = sc->transmitter.orientation.conjugate();
  for (int i = 0; i < metal.size(); ++i) {
    const std::string where = "parameter '~" + param + "[" + std::to_string(i) + "]'";
    XmlRpc::XmlRpcValue& m = metal[i];
    if (m.getType() != XmlRpc::XmlRpcValue::TypeStruct || !m.hasMember("type")) throw std::runtime_error(where + ": needs a 'type'");
    const std::string type = static_cast<std::string>(m["type"]);
    auto vec3 = [&](const char* key) {
      if (!m.hasMember(key)) throw std::runtime_error(where + ": missing '" + key + "'");
      const auto v = numbers(m[key], where + "." + key);
      if (v.size() != 3) throw std::runtime_error(where + "." + key + ": expected 3 numbers");
      return Eigen::Vector3d(v[0], v[1], v[2]);
    };
    auto scalar = [&](const char* key) {
      if (!m.hasMember(key)) throw std::runtime_error(where + ": missing '" + key + "'");
      const auto v = numbers(m[key], where + "." + key);
      if (v.size() != 1) throw std::runtime_error(where + "." + key + ": expected a number");
      return v[0];
    };
    if (type == "dipole") {
      emtc::sim::InducedDipole<double> d;
      d.position = to_tx * (vec3("position") - sc->transmitter.position);
      if (!m.hasMember("polarisability")) throw std::runtime_error(where + ": missing 'polarisability'");
      const auto chi = numbers(m["polarisability"], where + ".polarisability");
      Eigen::Matrix3d c;
      if (chi.size() == 1) c = chi[0] * Eigen::Matrix3d::Identity();
      else if (chi.size() == 9) c = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(chi.data());
      else throw std::runtime_error(where + ".polarisability: expected 1 or 9 numbers");
      const Eigen::Matrix3d r = to_tx.toRotationMatrix();
      d.polarisability = r * c * r.transpose();
      sc->tracker.metal.dipoles.push_back(d);
    } else if (type == "plane") {
      emtc::sim::ImagePlane<double> p;
      const Eigen::Vector3d n_room = vec3("normal").normalized();
      // n.x = c in the room is n_tx.x_tx = c - n.t in the transmitter frame.
      p.normal = to_tx * n_room;
      p.offset = scalar("offset") - n_room.dot(sc->transmitter.position);
      p.strength = scalar("strength");
      const std::string material = m.hasMember("material") ? static_cast<std::string>(m["material"]) : "permeable";
      if (material == "conductive") p.material = emtc::sim::ImagePlane<double>::Material::Conductive;
      else if (material != "permeable") throw std::runtime_error(where + ".material: '" + material + "' is not permeable or conductive");
      sc->tracker.metal.planes.push_back(p);
    } else {
      throw std::runtime_error(where + ".type: '" + type + "' is not dipole or plane");
    }
  }
  ROS_INFO("simulated_tracker: %zu induced dipoles and %zu image planes", sc->tracker.metal.dipoles.size(), sc->tracker.metal.planes.size());
}

}  // namespace

std::vector<double> poseParam(const emtc::Posed& p) {
  const Eigen::Quaterniond& q = p.orientation;
  return {p.position.x(), p.position.y(), p.position.z(), q.w(), q.x(), q.y(), q.z()};
}

int main(int argc, char** argv) {
  ros::init(argc, argv, "simulated_tracker");
  ros::NodeHandle nh, pnh("~");
  std::string scenario_name, tracker_frame, prefix, motion, reference_frame, marker_prefix;
  int sensors = 2, seed = 1;
  double rate = 240, reference_rate = 120, latency = 0.02;
  bool reference = false;
  pnh.param<std::string>("scenario", scenario_name, "cave");
  pnh.param<std::string>("tracker_frame", tracker_frame, "tracker");
  pnh.param<std::string>("frame_prefix", prefix, "sensor_");
  pnh.param("sensors", sensors, 2);
  pnh.param("rate", rate, 240.0);
  pnh.param("seed", seed, 1);
  pnh.param("reference", reference, false);
  pnh.param<std::string>("motion", motion, reference ? "walk" : "sine");
  pnh.param<std::string>("reference_frame", reference_frame, "optical");
  pnh.param<std::string>("marker_prefix", marker_prefix, "marker_");
  pnh.param("reference_rate", reference_rate, 120.0);
  pnh.param("reference_latency", latency, 0.02);
  if (scenario_name != "cave" && scenario_name != "aurora") {
    ROS_FATAL("simulated_tracker: parameter '~scenario': '%s' is not cave or aurora", scenario_name.c_str());
    return 2;
  }
  if (sensors < 1 || rate <= 0 || reference_rate <= 0 || latency < 0) {
    ROS_FATAL("simulated_tracker: parameters '~sensors', '~rate', '~reference_rate' must be positive, '~reference_latency' not negative");
    return 2;
  }
  if (motion != "walk" && motion != "sine") {
    ROS_FATAL("simulated_tracker: parameter '~motion': '%s' is not walk or sine", motion.c_str());
    return 2;
  }
  emtc::sim::Scenario sc = emtc::sim::makeScenario(scenario_name, unsigned(seed));
  try {
    addMetal(pnh, &sc);
  } catch (const std::exception& e) {
    ROS_FATAL("simulated_tracker: %s", e.what());
    return 2;
  }
  const double to_m = emtc::metresPer(sc.unit);
  // The calibrated volume: the box of the calibration stations, shrunk by 15% so paths stay inside.
  Eigen::AlignedBox3d box;
  for (const auto& s : sc.calibration) box.extend(s.position);
  const Eigen::Vector3d centre = box.center(), half = 0.85 * box.sizes() / 2;
  std::mt19937 rng{unsigned(seed)};
  std::uniform_real_distribution<double> u(0, 1);
  std::normal_distribution<double> g(0, 1);
  struct Path {
    Eigen::Vector3d w, phase;
    Eigen::Vector3d axis;
    double spin;
    emtc::sim::WalkPath walk;
    emtc::Posed x, x_inv;  // the marker on this sensor
  };
  std::vector<Path> paths(static_cast<std::size_t>(sensors));
  for (auto& p : paths) {
    p.w = 2 * EIGEN_PI * (0.05 + 0.1 * emtc::drawVector3(u, rng).array()).matrix();
    p.phase = 2 * EIGEN_PI * emtc::drawVector3(u, rng);
    p.axis = (emtc::drawVector3(u, rng).array() - 0.5).matrix().normalized();
    p.spin = 0.2 + 0.3 * u(rng);
    p.walk.lo = centre - half;
    p.walk.hi = centre + half;
    pnh.param("pause_min", p.walk.pause_min, p.walk.pause_min);
    pnh.param("pause_max", p.walk.pause_max, p.walk.pause_max);
    pnh.param("move_min", p.walk.move_min, p.walk.move_min);
    pnh.param("move_max", p.walk.move_max, p.walk.move_max);
  }
  // The reference tracker's unknowns (scene units), one camera, a marker per sensor.
  emtc::Posed y, y_inv;
  if (reference) {
    std::mt19937 ref_rng{unsigned(seed) * 7 + 5};
    const double m = 1.0 / to_m;
    for (std::size_t i = 0; i < paths.size(); ++i) {
      std::tie(y, paths[i].x) = emtc::sim::referenceUnknowns(box, m, 0.05, ref_rng, g);
      paths[i].x_inv = paths[i].x.inverse();
      emtc::Posed x_m = paths[i].x;
      x_m.position *= to_m;
      pnh.setParam("true_marker_from_sensor/" + prefix + std::to_string(i + 1), poseParam(x_m));
    }
    y_inv = y.inverse();
    emtc::Posed y_m = y;
    y_m.position *= to_m;
    pnh.setParam("true_tracker_from_reference", poseParam(y_m));
  }
  // ~add_metal: the room changes while running (the tracker is shared with the loop below).
  std::mutex scene_mutex;
  if (!pnh.hasParam("added_metal")) {
    // A steel cart beside the volume: one induced dipole at a corner of the walked box.
    const double r = 0.12 * box.diagonal().norm();
    XmlRpc::XmlRpcValue cart, d, pos;
    d["type"] = std::string("dipole");
    const Eigen::Vector3d at = centre + Eigen::Vector3d(1.05, -0.6, 1.05).cwiseProduct(half);
    for (int k = 0; k < 3; ++k) pos[k] = at[k];
    d["position"] = pos;
    d["polarisability"] = r * r * r;
    cart[0] = d;
    pnh.setParam("added_metal", cart);
  }
  {
    // Where ~add_metal will put it (the first distorter's room position, metres), for the monitor.
    XmlRpc::XmlRpcValue added;
    if (pnh.getParam("added_metal", added) && added.getType() == XmlRpc::XmlRpcValue::TypeArray && added.size() > 0 &&
        added[0].getType() == XmlRpc::XmlRpcValue::TypeStruct && added[0].hasMember("position")) {
      try {
        const auto p = numbers(added[0]["position"], "added_metal[0].position");
        if (p.size() == 3) pnh.setParam("added_metal_at_m", std::vector<double>{p[0] * to_m, p[1] * to_m, p[2] * to_m});
      } catch (const std::exception&) {
      }
    }
  }
  ros::ServiceServer add_metal = pnh.advertiseService<std_srvs::Trigger::Request, std_srvs::Trigger::Response>(
      "add_metal", [&](std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
        std::lock_guard<std::mutex> lock(scene_mutex);
        const std::size_t before = sc.tracker.metal.dipoles.size() + sc.tracker.metal.planes.size();
        try {
          addMetal(pnh, &sc, "added_metal");
        } catch (const std::exception& e) {
          res.success = false;
          res.message = e.what();
          return true;
        }
        res.success = true;
        res.message = "added " + std::to_string(sc.tracker.metal.dipoles.size() + sc.tracker.metal.planes.size() - before) + " distorters (~added_metal)";

        ROS_INFO("simulated_tracker: %s", res.message.c_str());
        return true;
      });
  ros::Publisher pub = nh.advertise<tf2_msgs::TFMessage>("tf", 100);
  ros::Publisher ref_pub;
  if (reference) ref_pub = nh.advertise<tf2_msgs::TFMessage>("reference_tf", 100);
  ROS_INFO("simulated_tracker: %s scene, %d sensors at %.0f Hz in frame '%s', %s motion%s", scenario_name.c_str(), sensors, rate,
           tracker_frame.c_str(), motion.c_str(), reference ? ", with an optical reference" : "");
  auto truthAt = [&](Path& p, double t) {
    emtc::Posed truth;  // room coordinates, scenario unit
    if (motion == "walk") {
      p.walk.extendTo(t, rng);
      return p.walk.at(t);
    }
    truth.position = centre + half.cwiseProduct(Eigen::Vector3d(std::sin(p.w.x() * t + p.phase.x()), std::sin(p.w.y() * t + p.phase.y()),
                                                                std::sin(p.w.z() * t + p.phase.z())));
    truth.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(0.5 * std::sin(p.spin * t), p.axis));
    return truth;
  };
  ros::Rate loop(rate);
  const ros::Time start = ros::Time::now();
  double next_reference = 0, dropout_until = -1, next_dropout = reference ? 20 * -std::log(1 - u(rng)) : 0;
  const double noise_rad = 0.05 * EIGEN_PI / 180;
  while (ros::ok()) {
    const ros::Time stamp = ros::Time::now();
    const double t = (stamp - start).toSec();
    tf2_msgs::TFMessage msg, ref_msg;
    const bool reference_now = reference && t >= next_reference;
    if (reference_now) {
      next_reference += 1.0 / reference_rate;
      if (t >= next_dropout) {
        dropout_until = t + 0.1 + 0.5 * u(rng);
        next_dropout = dropout_until + 20 * -std::log(1 - u(rng));
      }
    }
    {
      std::lock_guard<std::mutex> lock(scene_mutex);
      for (int i = 0; i < sensors; ++i) {
        Path& p = paths[std::size_t(i)];
        emtc::Posed truth = truthAt(p, t);
        emtc::Posed reported = sc.toRoom(sc.tracker.measure(sc.toTransmitter(truth), rng));
        const std::string frame = prefix + std::to_string(i + 1);
        if (reference_now && t >= dropout_until) {
          // The marker as the camera saw it `latency` ago, stamped now (drivers stamp on arrival).
          emtc::Posed a = y_inv * truthAt(p, std::max(0.0, t - latency)) * p.x_inv;
          a.position += 0.0002 / to_m * emtc::drawVector3(g, rng);
          a.orientation = (emtc::expRotation(Eigen::Vector3d(noise_rad * emtc::drawVector3(g, rng))) * a.orientation).normalized();
          a.position *= to_m;
          ref_msg.transforms.push_back(emtc::transformToMsg(a, reference_frame, marker_prefix + std::to_string(i + 1), stamp));
        }
        truth.position *= to_m;
        reported.position *= to_m;
        msg.transforms.push_back(emtc::transformToMsg(reported, tracker_frame, frame, stamp));
        msg.transforms.push_back(emtc::transformToMsg(truth, tracker_frame, frame + "_truth", stamp));
      }
    }
    pub.publish(msg);
    if (!ref_msg.transforms.empty()) ref_pub.publish(ref_msg);
    ros::spinOnce();
    loop.sleep();
  }
  return 0;
}
