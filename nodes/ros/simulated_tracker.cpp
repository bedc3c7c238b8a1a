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
#include <ros/ros.h>
#include <tf2_msgs/TFMessage.h>

#include <cmath>
#include <random>

#include "emtc/ros/msg_conversions.h"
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

// ~metal: extra distorters, in room coordinates, converted into the transmitter frame.
void addMetal(ros::NodeHandle& pnh, emtc::sim::Scenario* sc) {
  bool replace = false;
  pnh.param("metal_replace", replace, false);
  if (replace) sc->tracker.metal = {};
  XmlRpc::XmlRpcValue metal;
  if (!pnh.getParam("metal", metal)) return;
  if (metal.getType() != XmlRpc::XmlRpcValue::TypeArray) throw std::runtime_error("parameter '~metal' must be a list");
  const Eigen::Quaterniond to_tx = sc->transmitter.orientation.conjugate();
  for (int i = 0; i < metal.size(); ++i) {
    const std::string where = "parameter '~metal[" + std::to_string(i) + "]'";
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

int main(int argc, char** argv) {
  ros::init(argc, argv, "simulated_tracker");
  ros::NodeHandle nh, pnh("~");
  std::string scenario_name, tracker_frame, prefix;
  int sensors = 2, seed = 1;
  double rate = 240;
  pnh.param<std::string>("scenario", scenario_name, "cave");
  pnh.param<std::string>("tracker_frame", tracker_frame, "tracker");
  pnh.param<std::string>("frame_prefix", prefix, "sensor_");
  pnh.param("sensors", sensors, 2);
  pnh.param("rate", rate, 240.0);
  pnh.param("seed", seed, 1);
  if (scenario_name != "cave" && scenario_name != "aurora") {
    ROS_FATAL("simulated_tracker: parameter '~scenario': '%s' is not cave or aurora", scenario_name.c_str());
    return 2;
  }
  if (sensors < 1 || rate <= 0) {
    ROS_FATAL("simulated_tracker: parameters '~sensors' and '~rate' must be positive");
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
  struct Path {
    Eigen::Vector3d w, phase;
    Eigen::Vector3d axis;
    double spin;
  };
  std::vector<Path> paths(static_cast<std::size_t>(sensors));
  for (auto& p : paths) {
    p.w = 2 * EIGEN_PI * Eigen::Vector3d(0.05 + 0.1 * u(rng), 0.05 + 0.1 * u(rng), 0.05 + 0.1 * u(rng));
    p.phase = 2 * EIGEN_PI * Eigen::Vector3d(u(rng), u(rng), u(rng));
    p.axis = Eigen::Vector3d(u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5).normalized();
    p.spin = 0.2 + 0.3 * u(rng);
  }
  ros::Publisher pub = nh.advertise<tf2_msgs::TFMessage>("tf", 100);
  ROS_INFO("simulated_tracker: %s scene, %d sensors at %.0f Hz in frame '%s'", scenario_name.c_str(), sensors, rate,
           tracker_frame.c_str());
  ros::Rate loop(rate);
  const ros::Time start = ros::Time::now();
  while (ros::ok()) {
    const ros::Time stamp = ros::Time::now();
    const double t = (stamp - start).toSec();
    tf2_msgs::TFMessage msg;
    for (int i = 0; i < sensors; ++i) {
      const Path& p = paths[std::size_t(i)];
      emtc::Posed truth;  // room coordinates, scenario unit
      truth.position = centre + half.cwiseProduct(Eigen::Vector3d(std::sin(p.w.x() * t + p.phase.x()),
                                                                  std::sin(p.w.y() * t + p.phase.y()),
                                                                  std::sin(p.w.z() * t + p.phase.z())));
      truth.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(0.5 * std::sin(p.spin * t), p.axis));
      emtc::Posed reported = sc.toRoom(sc.tracker.measure(sc.toTransmitter(truth), rng));
      truth.position *= to_m;
      reported.position *= to_m;
      const std::string frame = prefix + std::to_string(i + 1);
      msg.transforms.push_back(emtc::transformToMsg(reported, tracker_frame, frame, stamp));
      msg.transforms.push_back(emtc::transformToMsg(truth, tracker_frame, frame + "_truth", stamp));
    }
    pub.publish(msg);
    ros::spinOnce();
    loop.sleep();
  }
  return 0;
}
